"""The learners against the exact planner (``solve_evf`` / ``solve_q`` / ``evaluate``)."""

import numpy as np
from learning_worlds import random_task

import boolrl
from boolrl import Budget, UntilClose, UntilGreedyOptimal, evaluate, goql, q_learning, solve_evf, solve_q

def test_goql_converges_exactly_in_the_deterministic_world(big):
    task = random_task(big, 1)
    res = goql(big, task, runs=2, seed=3, epsilon=1.0, alpha=1.0, stop=UntilClose(tol=1e-9, every=200))
    exact = solve_evf(big, task).values
    assert res.converged.all() and res.stopped_by == ("UntilClose", "UntilClose")
    assert (res.samples % 200 == 0).all() and (res.samples > 0).all()
    for evf in res.evfs:
        assert isinstance(evf, boolrl.EVF) and evf.spec == big.spec_key and evf.upper is None
        assert np.abs(evf.values - exact).max() <= 1e-9
    assert res.goals_seen.all()
    assert [len(r) for r in res.returns] == list(res.episodes)


def test_q_learning_converges_exactly_in_the_deterministic_world(big):
    task = random_task(big, 2)
    res = q_learning(big, task, runs=2, seed=4, epsilon=0.5, stop=UntilClose(tol=1e-9, every=100))
    assert res.converged.all()
    assert np.abs(res.q - solve_q(big, task)[None]).max() <= 1e-9


def test_each_run_gets_its_own_task_and_stops_on_its_own(small):
    tasks = [random_task(small, i) for i in range(3)]
    res = goql(small, tasks, runs=3, seed=5, epsilon=1.0, stop=UntilClose(1e-9, every=10))
    for i, task in enumerate(tasks):
        assert np.abs(res.values[i] - solve_evf(small, task).values).max() <= 1e-9
    assert len(set(res.samples.tolist())) > 1  # independent stopping times


def test_error_decreases_with_slips_and_decaying_alpha(small_slip):
    task = random_task(small_slip, 3)
    res = goql(small_slip, task, runs=2, seed=6, epsilon=1.0, alpha=1.0, alpha_decay=0.7,
               stop=Budget(samples=40_000), record_every=4000)
    err = res.curve_error.mean(axis=0)  # max |Q̄ − Q̄*| against the exact planner, per checkpoint
    assert res.curve_samples[0] == 0 and res.curve_samples[-1] == 40_000
    assert err[-1] < 0.1 * err[0]
    assert err[-1] < err[len(err) // 2] < err[0]


def test_until_greedy_optimal(small):
    task = random_task(small, 4)
    greedy = goql(small, task, runs=3, seed=7, epsilon=1.0, stop=UntilGreedyOptimal(every=10))
    close = goql(small, task, runs=3, seed=7, epsilon=1.0, stop=UntilClose(1e-9, every=10))
    v_star = solve_q(small, task).max(axis=1)
    assert greedy.converged.all()
    for evf in greedy.evfs:
        assert (evaluate(small, task, evf.policy()) >= v_star - 1e-9).all()
    assert (greedy.samples <= close.samples).all()  # exact values imply an optimal greedy policy
