"""The book: its self-checks accept right answers and explain wrong ones; its chapters are
complete (objectives, exercises, summary), listed in the toc, and committed executed.

The notebooks themselves are re-executed by nbval (``pytest`` collects ``book/*.ipynb``);
these tests read the committed files only, so they are fast.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

import boolrl
from boolrl import exercises as ex
from boolrl import RIGHT, STAY, UP, FourRooms, Task, base_tasks, solve_evf, solve_q, table1_base_tasks

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"

# The chapters in reading order (COORDINATION.md fixes the file names).
CHAPTER_ORDER = [
    "book/index",
    "book/01_four_rooms",
    "book/02_task_algebra",
    "book/03_extended_value_functions",
    "book/04_zero_shot_composition",
    "book/05_sum_of_products",
    "book/06_lifelong_transfer",
    "book/07_beyond_the_paper",
    "book/notation",
    "book/teaching",
    "book/bibliography",
]


# ------------------------------------------------------------------------ the self-checks
def _wrong(verdict: ex.Verdict, *words: str) -> None:
    """A rejection that explains itself: falsy, and its message names the problem."""
    assert not verdict
    assert isinstance(verdict, ex.Verdict)
    for w in words:
        assert w.lower() in verdict.message.lower(), (w, verdict.message)


def test_verdict_is_truthy_only_when_right_and_prints_a_sentence():
    right = ex.check_shortest_path(20, (1, 1), (11, 11))
    assert right and str(right).startswith("✔")
    wrong = ex.check_shortest_path(19, (1, 1), (11, 11))
    assert not wrong and str(wrong).startswith("✘")


def test_unanswered_says_so_and_strict_mode_raises(monkeypatch):
    _wrong(ex.check_shortest_path(..., (1, 1), (11, 11)), "not answered")
    monkeypatch.setenv("BOOLRL_EXERCISES", "strict")
    with pytest.raises(ex.ExerciseFailed, match="Not answered"):
        ex.check_shortest_path(..., (1, 1), (11, 11))
    with pytest.raises(AssertionError):
        ex.check_shortest_path(3, (1, 1), (11, 11))
    assert ex.check_shortest_path(20, (1, 1), (11, 11))  # right answers never raise


def test_check_transition():
    p = 0.2 / 3
    # From (1, 1) RIGHT: (1, 2) as meant; slips UP and LEFT hit walls; DOWN reaches (2, 1).
    assert ex.check_transition({(1, 2): 0.8, (1, 1): 2 * p, (2, 1): p}, (1, 1), RIGHT, 0.2)
    _wrong(ex.check_transition({(1, 2): 0.8, (2, 1): 0.2}, (1, 1), RIGHT, 0.2), "(1, 1)", "wall")
    _wrong(ex.check_transition({(1, 2): 0.8, (2, 1): p}, (1, 1), RIGHT, 0.2), "add up")
    _wrong(ex.check_transition({(1, 2): 0.8, (0, 1): 2 * p, (2, 1): p}, (1, 1), RIGHT, 0.2), "not a free cell")
    assert ex.check_transition({(5, 5): 1.0}, (5, 5), STAY, 0.3)
    _wrong(ex.check_transition({(4, 5): 0.7, (5, 5): 0.3}, (5, 5), STAY, 0.3), "stay never slips")
    _wrong(ex.check_transition([0.8, 0.2], (1, 1), RIGHT, 0.2), "dict")
    with pytest.raises(ex.ExerciseSetupError, match="wall"):
        ex.check_transition({}, (0, 0), UP, 0.0)


def test_check_shortest_path_matches_the_planner_and_explains_off_by_one():
    env = FourRooms()
    # Ground truth from the planner: V* = γ^d for the task desiring only the goal.
    v = solve_q(env, Task.from_goals(env.goals, [(9, 9)])).max(axis=1)[env.state_of((1, 1))]
    d = round(np.log(v) / np.log(env.gamma))
    assert ex.check_shortest_path(d, (1, 1), (9, 9))
    _wrong(ex.check_shortest_path(d + 1, (1, 1), (9, 9)), "STAY")
    _wrong(ex.check_shortest_path(d - 4, (1, 1), (9, 9)), "too few")
    _wrong(ex.check_shortest_path(2.5, (1, 1), (9, 9)), "whole number")
    with pytest.raises(ex.ExerciseSetupError, match="not one of the world's goals"):
        ex.check_shortest_path(3, (1, 1), (4, 4))


def test_check_q_star_reports_where_the_error_is():
    env = FourRooms()
    task = Task.from_goals(env.goals, [(3, 3)])
    q = solve_q(env, task)
    assert ex.check_q_star(q, task)
    bad = q.copy()
    bad[env.state_of((1, 1)), UP] += 0.1
    _wrong(ex.check_q_star(bad, task), "(1, 1)", "UP", "1 of 520")
    _wrong(ex.check_q_star(q[:, :4], task), "shape")
    # Forgetting that STAY on a goal ends the episode: the goal's value keeps accruing.
    no_end = q.copy()
    s = env.state_of((3, 3))
    no_end[s, STAY] = 1 / (1 - env.gamma)
    _wrong(ex.check_q_star(no_end, task), "terminal")


def test_check_table1():
    columns = [Task([(i >> j) & 1 for j in range(4)]) for i in range(16)]
    assert ex.check_table1(columns)
    assert ex.check_table1(np.array([c.bits for c in columns]).T)
    flipped = [Task(c.bits[::-1]) for c in columns]
    _wrong(ex.check_table1(flipped), "upside down")
    _wrong(ex.check_table1(columns[:15]), "16")
    # The paper's bases are themselves columns of the table: M_a = 0011 = M_12, M_b = 0101 = M_10.
    m_a, m_b = table1_base_tasks(4)
    assert m_a == columns[12] and m_b == columns[10]


@pytest.mark.parametrize("i, expr", [
    (0, lambda a, b: a & ~a),
    (1, lambda a, b: ~a & ~b),
    (6, lambda a, b: (a & ~b) | (~a & b)),
    (9, lambda a, b: (a & b) | (~a & ~b)),
    (15, lambda a, b: a | ~a),
])
def test_check_table1_expression_accepts_expressions(i, expr):
    assert ex.check_table1_expression(i, expr)


def test_check_table1_expression_rejects_wrong_and_constant_answers():
    _wrong(ex.check_table1_expression(6, lambda a, b: a & b), "g_1", "g_2")
    constant = lambda a, b: Task([0, 1, 1, 0])  # noqa: E731 - right bits, but not an expression
    _wrong(ex.check_table1_expression(6, constant), "~, & and |")
    _wrong(ex.check_table1_expression(6, "a ^ b"), "function")
    _wrong(ex.check_table1_expression(6, lambda a, b: a ^ b), "TypeError")
    with pytest.raises(ex.ExerciseSetupError):
        ex.check_table1_expression(16, lambda a, b: a)


def test_check_base_tasks():
    assert ex.check_base_tasks(base_tasks(40))
    _wrong(ex.check_base_tasks(table1_base_tasks(40)), "labels 1")
    _wrong(ex.check_base_tasks(base_tasks(40)[::-1]), "order")
    _wrong(ex.check_base_tasks(base_tasks(40)[:5]), "6 base tasks")
    wrong = base_tasks(40)
    wrong[2] = ~wrong[2]
    _wrong(ex.check_base_tasks(wrong), "base task 2")
    assert ex.check_base_tasks(base_tasks(7), n_goals=7)


def test_check_base_task_counts():
    assert ex.check_base_task_counts([2, 4, 8, 16, 32, 64])
    _wrong(ex.check_base_task_counts([2, 4, 8, 16, 32]), "missed", "64")
    _wrong(ex.check_base_task_counts([2, 3, 4, 8, 16, 32, 64]), "|G| = 3", "both")


def test_check_extended_reward():
    env = FourRooms()
    task = Task.from_goals(env.goals, [(1, 1), (11, 11)])
    queries = [((1, 1), (11, 11), STAY), ((11, 11), (11, 11), STAY), ((1, 1), (1, 1), RIGHT), ((1, 1), (1, 1), STAY)]
    assert ex.check_extended_reward([0, 1, 0, 1], task, queries)
    _wrong(ex.check_extended_reward([1, 1, 0, 1], task, queries), "query 0", "other than")
    _wrong(ex.check_extended_reward([0, 1, 1, 1], task, queries), "query 2", "only stay")
    _wrong(ex.check_extended_reward([0, 1, 0], task, queries), "4 queries")


def test_check_evf_from_max():
    env = FourRooms()
    task = Task.from_goals(env.goals, [(1, 1), (6, 2), (11, 11)])
    evf = solve_evf(env, task)
    right = task.bits[None, :, None] * evf.upper
    assert ex.check_evf_from_max(right, task)
    assert ex.check_evf_from_max(evf, task)
    _wrong(ex.check_evf_from_max(evf.upper, task), "not desired", "0")
    _wrong(ex.check_evf_from_max(right[:, :, 0], task), "shape")


def test_check_greedy_optimal():
    env = FourRooms(slip_prob=0.1)
    task = Task.from_goals(env.goals, [(9, 9)])
    assert ex.check_greedy_optimal(solve_evf(env, task), task, env=env)
    assert ex.check_greedy_optimal(solve_q(env, task), task, env=env)
    always_up = np.zeros(env.n_states, dtype=int)
    _wrong(ex.check_greedy_optimal(always_up, task, env=env), "suboptimal", "optimal")
    _wrong(ex.check_greedy_optimal(solve_evf(FourRooms(), task), task, env=env), "another world")


# ------------------------------------------------------------------------ the book's structure
def _toc_files() -> list[str]:
    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())
    files = [toc["root"]]
    for part in toc.get("parts", []):
        files += [c["file"] for c in part.get("chapters", [])]
    return files


def _path(entry: str) -> Path:
    for ext in (".ipynb", ".md"):
        p = ROOT / (entry + ext)
        if p.exists():
            return p
    raise AssertionError(f"_toc.yml lists {entry}, but neither {entry}.ipynb nor {entry}.md exists")


def _chapters() -> list[Path]:
    """The chapter notebooks the toc lists (missing ones are reported by the toc test)."""
    paths = [ROOT / (e + ".ipynb") for e in _toc_files()]
    return [p for p in paths if re.match(r"\d\d_", p.name) and p.exists()]


def _cells(nb: dict, kind: str) -> list[str]:
    return ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == kind]


def test_toc_lists_existing_files_in_the_books_order():
    files = _toc_files()
    for f in files:
        _path(f)
    assert files == [f for f in CHAPTER_ORDER if f in files], "chapters out of order in _toc.yml"
    assert files[0] == "book/index" and {"book/notation", "book/teaching", "book/bibliography"} <= set(files)


def test_every_chapter_notebook_in_book_is_in_the_toc():
    listed = set(_toc_files())
    for nb in BOOK.glob("*.ipynb"):
        assert f"book/{nb.stem}" in listed, f"{nb.name} exists but is not in _toc.yml"
    assert not (BOOK / "index.md").exists(), "book/index.md and book/index.ipynb would both be 'book/index'"


def test_bibliography_directive_and_bib_entries():
    assert "```{bibliography}" in (BOOK / "bibliography.md").read_text()
    bib = (BOOK / "references.bib").read_text()
    for key in ("nanguetasse2020logical", "nanguetasse2020boolean", "terrescaballero2026goalset",
                "sutton1999between", "abel2018policy", "watkins1989learning"):
        assert "{" + key + "," in bib
    cited = set()
    for p in BOOK.glob("*"):
        if p.suffix in (".md", ".ipynb"):
            cited |= set(re.findall(r"\{cite(?::[pt])?\}`([^`]+)`", p.read_text()))
    keys = {k.strip() for c in cited for k in c.split(",")}
    missing = {k for k in keys if "{" + k + "," not in bib}
    assert not missing, f"cited but not in references.bib: {missing}"


def test_index_says_how_to_run_the_book():
    nb = json.loads((BOOK / "index.ipynb").read_text())
    text = "\n".join(_cells(nb, "markdown"))
    assert "pip install -r requirements.txt && jupyter lab book/" in text
    assert "prerequisite" in text.lower()


@pytest.mark.parametrize("path", _chapters(), ids=lambda p: p.stem)
def test_chapter_is_complete(path: Path):
    nb = json.loads(path.read_text())
    md = _cells(nb, "markdown")
    code = _cells(nb, "code")
    text = "\n".join(md)
    assert nb["metadata"]["kernelspec"]["name"] == "python3"
    assert re.search(r"^#{2,3} Learning objectives", text, re.M), "no 'Learning objectives' section"
    assert re.search(r"reading time", md[0] + md[1] if len(md) > 1 else md[0], re.I), "no reading time at the top"
    exercises = re.findall(r"^#{2,3} Exercise (\d+\.\d+)", text, re.M)
    assert len(exercises) >= 2, f"only {len(exercises)} exercises"
    assert re.search(r"^#{2,3} Summary", text, re.M), "no 'Summary' section"
    assert any("nbval-check-output" in c["metadata"].get("tags", []) for c in nb["cells"] if c["cell_type"] == "code"), \
        "no cell tagged nbval-check-output"
    # Every exercise has a cell to fill in, a self-check from boolrl.exercises, and a folded solution.
    fill_ins = [c for c in code if re.search(r"^\w+ = \.\.\.", c, re.M)]
    checks = [c for c in code if re.search(r"\bex\.check_\w+\(", c)]
    hidden = {"source_hidden": True, "outputs_hidden": True}
    solutions = [c for c in nb["cells"] if c["cell_type"] == "code" and "hide-cell" in c["metadata"].get("tags", [])
                 and hidden.items() <= c["metadata"].get("jupyter", {}).items()]
    assert len(fill_ins) >= len(exercises), "an exercise lacks a cell to fill in (`answer = ...`)"
    assert len(checks) >= 2 * len(exercises), "an exercise lacks a self-check (on the reader's answer and the solution)"
    assert len(solutions) >= len(exercises), \
        "an exercise lacks a hidden solution (tag hide-cell + jupyter source_hidden and outputs_hidden)"


@pytest.mark.parametrize("path", _chapters() + [BOOK / "index.ipynb"], ids=lambda p: p.stem)
def test_chapter_was_committed_executed(path: Path):
    nb = json.loads(path.read_text())
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    for c in code:
        assert c.get("execution_count") is not None, f"a code cell was not executed: {''.join(c['source'])[:60]!r}"
        for out in c.get("outputs", []):
            assert out["output_type"] != "error", f"error output in: {''.join(c['source'])[:60]!r}"
            if out["output_type"] == "stream":
                assert out["name"] != "stderr" or "Warning" not in "".join(out["text"]), "a warning was printed"
    counts = [c["execution_count"] for c in code]
    assert counts == sorted(counts), "cells were not run top to bottom"
    if code:
        assert sum(bool(c.get("outputs")) for c in code) >= len(code) // 2, "too few cells have outputs"


def test_notebooks_import_boolrl_and_not_private_helpers():
    for path in _chapters():
        code = "\n".join(_cells(json.loads(path.read_text()), "code"))
        assert "import boolrl" in code or "from boolrl" in code
        assert "boolrl._" not in code and not re.search(r"from boolrl\.\w+ import _", code)


def test_library_exports_the_book_relies_on():
    # The chapters call these; a rename in the library must break here, not in the book.
    for name in ("FourRooms", "Task", "base_tasks", "table1_base_tasks", "solve_q", "solve_evf", "evaluate",
                 "extended_reward", "EVF"):
        assert hasattr(boolrl, name), name
