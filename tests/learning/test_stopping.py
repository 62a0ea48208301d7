"""Stopping rules: budgets, the first check, bad rules; and the episode statistics they stop on."""

import numpy as np
import pytest
from learning_worlds import random_task

from boolrl import Budget, LearningError, UntilClose, UntilGreedyOptimal, goql, q_learning, solve_evf, solve_q, Task

def test_budgets_and_statistics(small):
    task = random_task(small, 6)
    res = goql(small, task, runs=3, seed=2, epsilon=1.0, stop=Budget(episodes=5))
    assert (res.episodes == 5).all() and res.stopped_by == ("Budget",) * 3
    gamma = small.gamma
    for rets in res.returns:
        assert len(rets) == 5
        k = np.log(rets[rets > 0]) / np.log(gamma)  # a paid episode returns γ^(steps − 1)
        assert np.allclose(k, np.round(k)) and (rets <= 1).all()
    res = q_learning(small, task, runs=2, seed=2, stop=Budget(samples=123))
    assert (res.samples == 123).all()
    zero = q_learning(small, task, runs=2, seed=2, stop=Budget(samples=0), init=np.ones((small.n_states, small.model.n_actions)))
    assert (zero.q == 1).all() and (zero.samples == 0).all()


def test_exact_initialisation_stops_at_the_first_check(small):
    task = random_task(small, 7)
    res = goql(small, task, runs=2, seed=0, init=solve_evf(small, task), known_goals=Task.full(small.n_goals),
               stop=UntilClose(1e-9, every=10))
    assert (res.samples == 10).all() and res.converged.all()
    res = q_learning(small, task, runs=2, seed=0, init=solve_q(small, task), stop=UntilClose(1e-9, every=10))
    assert (res.samples == 10).all()


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: Budget(samples=-1), "samples"),
        (lambda: Budget(episodes=-3), "episodes"),
        (lambda: Budget(), "samples=... or episodes="),
        (lambda: UntilClose(tol=-1.0), "tol"),
        (lambda: UntilClose(every=0), "every"),
        (lambda: UntilGreedyOptimal(max_samples=-5), "max_samples"),
    ],
)
def test_bad_stop_rules_raise_value_errors(make, message):
    with pytest.raises(LearningError, match=message):
        make()


def test_the_schedule_looks_at_the_rules_exactly_when_they_are_due():
    from boolrl.learning.stopping import Schedule

    rules = (UntilClose(every=100, max_samples=5000), UntilGreedyOptimal(every=250), Budget(samples=1000, episodes=9))
    sch = Schedule.of(rules, record_every=300)
    assert (sch.budget_samples, sch.budget_episodes, sch.max_samples, sch.horizon) == (1000, 9, 5000, 1000)
    assert [sch.next_due(t) for t in (0, 99, 100, 200, 250, 290, 999, 1000)] == [100, 100, 200, 250, 300, 300, 1000, 1100]
    assert Schedule.of((Budget(episodes=3),), None).next_due(10) == np.iinfo(np.int64).max
