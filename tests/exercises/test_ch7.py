"""Chapter 7's self-checks: the return gap under slips against exact evaluation, and the
find-the-bug error bound against the library's :func:`boolrl.approx.error_bound`."""

from __future__ import annotations

import numpy as np
from exercise_asserts import wrong
from wrong_answers import error_bound_with

from boolrl import FourRooms, Task, solve_evf
from boolrl.book import exercises as ex

ENV = FourRooms()


def test_check_slip_gap_against_exact_evaluation():
    from boolrl import evaluate, solve_q

    slippery = FourRooms(slip_prob=0.3)
    pair = Task.from_goals(slippery.goals, [(1, 1), (1, 5)])
    v_star = solve_q(slippery, pair).max(axis=1)
    v_pi = evaluate(slippery, pair, solve_evf(slippery, pair).policy())
    gap = float((v_star - v_pi).mean())
    assert gap > 1e-4  # two nearby goals: the committed policy really is worse with slips
    assert ex.check_slip_gap(gap, pair, 0.3)
    wrong(ex.check_slip_gap(-gap, pair, 0.3), "cannot be negative")
    wrong(ex.check_slip_gap(float(v_star.mean()), pair, 0.3), "mean return")
    wrong(ex.check_slip_gap(2 * gap, pair, 0.3), "too large")
    # Deterministic world: no gap at all.
    assert ex.check_slip_gap(0.0, Task.from_goals(ENV.goals, [(1, 1), (1, 5)]), 0.0)


def test_check_error_bound_accepts_the_fix_and_names_each_bug():
    assert ex.check_error_bound(error_bound_with(lambda m, e: m + e))
    # the exercise's bug
    wrong(ex.check_error_bound(error_bound_with(lambda m, e: m - e)), "do not subtract", "ε_MAX + ε")
    wrong(ex.check_error_bound(error_bound_with(lambda m, e: abs(m - e))), "even in absolute value")
    wrong(ex.check_error_bound(error_bound_with(lambda m, e: e)), "reads Q̂_MAX as well")
    wrong(ex.check_error_bound(error_bound_with(lambda m, e: m)), "reads its argument as well")
    wrong(ex.check_error_bound(error_bound_with(lambda m, e: m + e, join=sum)), "valid bound, but not the best")
    wrong(ex.check_error_bound(error_bound_with(lambda m, e: m + e, join=min)), "keep the worst error")
    wrong(ex.check_error_bound(lambda expr, errors, eps_max: "0.1"), "must return a number")
    wrong(ex.check_error_bound(lambda expr, errors, eps_max: errors[expr]), "raised")
    wrong(ex.check_error_bound(3), "should be a function")
    wrong(ex.check_error_bound(...), "Not answered yet")


def test_the_error_bound_cases_hold_for_measured_errors():
    """The bound the check wants is a true bound: perturb exact EVFs by the stated errors, in the
    worst direction for ¬, and no composed error exceeds it."""
    from boolrl import EVF, base_tasks, compose
    from boolrl.book.exercises.ch7_beyond_the_paper import BOUND_CASES, BOUND_EPS_MAX, BOUND_ERRORS, _as_sympy
    from boolrl.approx import error_bound

    rng = np.random.default_rng(0)
    exact = {n: solve_evf(ENV, t) for n, t in zip(BOUND_ERRORS, base_tasks(40))}
    upper = exact["M_a"].upper
    for _ in range(3):
        up = upper + BOUND_EPS_MAX * rng.uniform(-1, 1, upper.shape)
        noisy = {n: EVF(e.values + BOUND_ERRORS[n] * rng.uniform(-1, 1, upper.shape), e.spec, up, np.zeros(upper.shape))
                 for n, e in exact.items()}
        for case in BOUND_CASES:
            expr = _as_sympy(case)
            err = np.abs(compose(expr, noisy).values - compose(expr, exact).values).max()
            assert err <= error_bound(expr, BOUND_ERRORS, BOUND_EPS_MAX) + 1e-12
