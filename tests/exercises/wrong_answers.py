"""Wrong answers that more than one self-check test asks: a chapter's own test (which message each
bug gets) and the graded-mode test (that no message leaks the answer)."""

from __future__ import annotations

from boolrl import Task


def forgetful_negate(task, known):
    """Chapter 2's buggy negation: with respect to the goals the known tasks desire."""
    goals = Task.empty(task.n_goals)
    for t in known:
        goals = goals | t
    return goals & ~task


def error_bound_with(not_rule, join=max):
    """Exercise 7.2's composed_error, with the given rules for ¬ (``not_rule(eps_max, eps)``) and
    for ∨/∧ (``join(errors)``); ``m + e`` and ``max`` is the fix, ``m - e`` the exercise's bug."""
    def composed_error(expr, errors, eps_max):
        if isinstance(expr, str):
            return errors[expr]
        op, *args = expr
        inner = [composed_error(a, errors, eps_max) for a in args]
        return not_rule(eps_max, inner[0]) if op == "not" else join(inner)
    return composed_error
