"""Accessibility fixes for the HTML book that no theme or Sphinx option provides.

Found by the axe-core audit in tests/browser/test_built_book.py:

* **Bibliography entries** (``aria-required-children``, critical; ``aria-deprecated-role``):
  docutils' HTML5 writer puts each citation, ``role="doc-biblioentry"``, inside a
  ``<div role="list">``. DPUB-ARIA 1.1 deprecates ``doc-biblioentry``, so a screen reader
  (and axe) sees a list whose children are not list items. The entries are list items, so
  we say so: ``role="listitem"``. The HTML is otherwise unchanged.
"""

from __future__ import annotations

from sphinx.application import Sphinx

_REPLACEMENTS = (
    ('role="doc-biblioentry"', 'role="listitem"'),
)


def _fix_body(app: Sphinx, pagename: str, templatename: str, context: dict, doctree) -> None:
    body = context.get("body")
    if not body:
        return
    for old, new in _REPLACEMENTS:
        body = body.replace(old, new)
    context["body"] = body


def setup(app: Sphinx) -> dict:
    app.connect("html-page-context", _fix_body)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
