"""The lifelong agent's zero-shot test: solvable (boolrl.logic)."""

import sympy

from boolrl import Solvability, Task, compose, solvable


def test_solvable_coverage_and_both_failures():
    bases = {"M_a": Task([0, 0, 1, 1]), "M_b": Task([0, 1, 0, 1])}
    s = solvable(Task([1, 0, 0, 0]), bases)  # Boolean fine (~M_a & ~M_b), but g0 is uncovered
    assert not s.ok and s.failure == "coverage" and s.expression is not None
    assert compose(s.expression, bases) == Task([1, 0, 0, 0])
    assert "g0" in s.reason and s.reason.endswith(".")
    assert solvable(Task([0, 1, 1, 0]), bases).ok
    one = {"x": Task([0, 1, 1, 0])}
    s = solvable(Task([1, 0, 0, 1]), one)  # g0 and g3 both unseen: Boolean fine, g0/g3 uncovered
    assert s.failure == "coverage"
    s = solvable(Task([1, 0, 0, 0]), one)  # g0 desired, g3 not, same (empty) signature; g0 uncovered
    assert s.failure == "boolean" and "g0 and g3" in s.reason and "no learned task desires" in s.reason
    s = solvable(Task([0, 1, 0, 0]), one)
    assert s.failure == "boolean" and "no learned task desires" not in s.reason
    assert solvable(Task.empty(4), {}) == Solvability(True, sympy.false, None, None)
    s = solvable(Task.full(4), {})
    assert s.failure == "coverage" and s.expression is sympy.true
