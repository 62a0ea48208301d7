"""Helpers for the book's notebooks.

The book never types a measured number into its prose: a code cell prints it as a
Markdown sentence, so it reads the same in JupyterLab and in the HTML build, and it can
never drift from what the code computes.
"""

from __future__ import annotations

from IPython.display import Markdown, display

__all__ = ["say"]


def say(template: str, **values: object) -> Markdown:
    """Display ``template.format(**values)`` as Markdown, and return it.

    Parameters
    ----------
    template
        A Markdown sentence with ``str.format`` fields, e.g. ``"GOQL needed {n:,} samples."``.
    **values
        The values of the fields.

    Returns
    -------
    IPython.display.Markdown
        The sentence that was displayed (end the cell with ``;`` to show it only once).
    """
    sentence = Markdown(template.format(**values))
    display(sentence)
    return sentence
