"""The exercise number each check carries is the one the book calls it from.

A check cell is recognised by its notebook metadata ``"boolrl": {"role": "check"}`` when the
chapter has it, else (older chapters) by a call ``ex.check_*(answer_N_k…)``.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from boolrl import exercises as ex

BOOK = Path(__file__).resolve().parents[2] / "book"
CHAPTERS = sorted(BOOK.glob("0*.ipynb"))
CALL = re.compile(r"\bex\.(check_\w+)\([^()]*?\banswer_(\d+)_(\d+)")


def _calls(path: Path) -> list[tuple[str, str]]:
    """(check name, exercise number) for every check cell of a chapter."""
    out = []
    for cell in json.loads(path.read_text())["cells"]:
        if cell["cell_type"] != "code":
            continue
        source = "".join(cell["source"])
        meta = cell.get("metadata", {}).get("boolrl", {})
        if meta:
            if meta.get("role") == "check":
                out += [(name, meta["exercise"]) for name in re.findall(r"\bex\.(check_\w+)\(", source)]
        else:
            out += [(name, f"{n}.{k}") for name, n, k in CALL.findall(source)]
    return out


@pytest.mark.parametrize("path", CHAPTERS, ids=lambda p: p.stem)
def test_checks_carry_the_number_of_the_exercise_that_calls_them(path):
    calls = _calls(path)
    assert calls, f"{path.name} calls no self-check"
    for name, number in calls:
        assert getattr(ex, name).exercise == number, (path.name, name, number)


def test_every_numbered_check_is_called_by_the_book():
    called = {name for path in CHAPTERS for name, _ in _calls(path)}
    numbered = {name for name in ex.CHECKS if getattr(ex, name).exercise is not None}
    assert numbered <= called, sorted(numbered - called)
