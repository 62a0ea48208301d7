"""Runs last (file order): nothing that the browser tests started is still running, and no
screenshot was left behind unless asked for.

Every JupyterLab server, kernel, Playwright driver and Chromium process the earlier modules
started carries a mark in its environment (see browserkit); their module fixtures have been
torn down by now, so any live marked process is a leak.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

import browserkit

pytestmark = pytest.mark.browser


def test_no_browser_or_jupyterlab_process_left(chromium_executable):
    marks = browserkit.all_marks()
    if not marks:
        pytest.skip("no JupyterLab or Chromium was started in this session, nothing to check")
    left = {mark: procs for mark in marks if (procs := browserkit.wait_gone(mark, 10))}
    for mark in left:
        browserkit.kill_marked(mark)
    assert not left, f"processes left running by the browser tests (now killed): {left}"


def test_no_screenshots_left_unless_asked(chromium_executable, tmp_path_factory):
    """Without BOOLRL_SCREENSHOTS no screenshot is written: none by the harness, no
    screenshot folder in the system's temporary folder, no PNG in pytest's temporary
    folders except the figures of a book this session built (``book-build*``)."""
    if os.environ.get("BOOLRL_SCREENSHOTS"):
        pytest.skip("BOOLRL_SCREENSHOTS is set: screenshots were asked for")
    assert not browserkit.SCREENSHOTS_TAKEN, f"screenshots taken without being asked: {browserkit.SCREENSHOTS_TAKEN[:5]}"
    folders = [p for p in Path(tempfile.gettempdir()).glob("boolrl-screenshots-*")
               if p.stat().st_mtime >= browserkit.SESSION_START]
    assert not folders, f"screenshot folders created in {tempfile.gettempdir()}: {folders}"
    basetemp = tmp_path_factory.getbasetemp()
    repo = Path(__file__).resolve().parents[2]

    def copied_from_repo(p: Path) -> bool:  # e.g. the book's own figure data, copied into a lab root
        rel = p.relative_to(basetemp).parts
        return any((repo.joinpath(*rel[i:])).is_file() for i in range(1, len(rel)))

    pngs = [p for p in basetemp.rglob("*.png")
            if not any(part.startswith("book-build") for part in p.relative_to(basetemp).parts)
            and not copied_from_repo(p)]
    assert not pngs, f"PNG files left in {basetemp}: {pngs[:5]}"
