"""What every self-check shares: truthy verdicts, 'not answered', strict mode naming the exercise."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from exercise_asserts import wrong

from boolrl import RIGHT
from boolrl.book import exercises as ex
from boolrl.book.notebooks import book_exercises, cell_source, chapter_paths, read_notebook

SURE = {(1, 2): 1.0}  # RIGHT from (1, 1) without slips: Exercise 1.1's question at slip 0


def test_verdict_is_truthy_only_when_right_and_prints_a_sentence():
    right = ex.check_transition(SURE, (1, 1), RIGHT, 0.0)
    assert right and str(right).startswith("✔")
    wrong = ex.check_transition({(2, 1): 1.0}, (1, 1), RIGHT, 0.0)
    assert not wrong and str(wrong).startswith("✘")


def test_unanswered_says_so_and_strict_mode_raises(monkeypatch):
    wrong(ex.check_transition(..., (1, 1), RIGHT, 0.0), "not answered")
    monkeypatch.setenv("BOOLRL_EXERCISES", "strict")
    with pytest.raises(ex.ExerciseFailed, match="Not answered"):
        ex.check_transition(..., (1, 1), RIGHT, 0.0)
    with pytest.raises(AssertionError):
        ex.check_transition({(1, 2): 0.5}, (1, 1), RIGHT, 0.0)
    assert ex.check_transition(SURE, (1, 1), RIGHT, 0.0)  # right answers never raise


def test_strict_mode_names_the_exercise_not_a_cell(monkeypatch):
    monkeypatch.setenv(ex.STRICT_ENV, "strict")
    with pytest.raises(ex.ExerciseFailed, match=r"^Exercise 1\.1: ✘ Not yet\. Not answered yet"):
        ex.check_transition(..., (1, 1), RIGHT, 0.0)
    with pytest.raises(ex.ExerciseFailed, match=r"^Exercise 5\.3: ✘ Not yet\. The task desiring"):
        ex.check_two_goal_product([(1, 1), (1, 5)])
    # A check that serves no numbered exercise is named by its function.
    with pytest.raises(ex.ExerciseFailed, match=r"^check_table1: ✘"):
        ex.check_table1([])


def test_require_is_strict_mode_for_one_verdict():
    right = ex.check_transition(SURE, (1, 1), RIGHT, 0.0)
    assert right.require() is right and right.exercise == "1.1" and right.check == "check_transition"
    with pytest.raises(ex.ExerciseFailed, match=r"^Exercise 1\.1: ✘ Not yet\. Your probabilities add up to"):
        ex.check_transition({(1, 2): 0.5}, (1, 1), RIGHT, 0.0).require()


def test_every_check_is_exported_documented_and_numbered():
    assert len(ex.CHECKS) == len(set(ex.CHECKS)), "a check is listed twice"
    served = [getattr(ex, name).exercise for name in ex.CHECKS if getattr(ex, name).exercise is not None]
    assert len(served) == len(set(served)), "two checks claim the same exercise"
    for name in ex.CHECKS:
        fn = getattr(ex, name)
        assert fn.__name__ == name and fn.__doc__ and name in ex.__all__


def _calls(name: str, text: str) -> bool:
    """Whether ``text`` calls ``ex.<name>(`` (the ``(`` keeps check_table1 apart from check_table1_expression)."""
    return re.search(rf"\bex\.{name}\(", text) is not None


def test_the_checks_are_the_ones_the_chapters_call():
    """The checks are compared with the book, not counted: each exercise's check cell calls the
    check that claims its number, every numbered check is called by its exercise, and a check that
    serves no exercise (check_table1: Table 1 is shown, not asked) is still called by a chapter."""
    called = {e.number: [c for c in e.checks if c != "check_choice"] for e in book_exercises()}
    for number, names in called.items():
        assert [getattr(ex, name).exercise for name in names] == [number] * len(names), number
    numbered = {name for name in ex.CHECKS if getattr(ex, name).exercise is not None}
    assert numbered == {name for names in called.values() for name in names}
    code = "\n".join(cell_source(cell) for path in chapter_paths() for cell in read_notebook(path)["cells"]
                     if cell["cell_type"] == "code")
    for name in sorted(set(ex.CHECKS) - numbered):
        assert _calls(name, code), f"{name} serves no exercise and no chapter calls it"


def test_every_check_has_its_chapter_test():
    """A new check fails here until a chapter's test (test_chN.py) calls it."""
    tests = "\n".join(p.read_text(encoding="utf-8") for p in Path(__file__).parent.glob("test_ch*.py"))
    assert [name for name in ex.CHECKS if not _calls(name, tests)] == []
