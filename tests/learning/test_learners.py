"""The learners' arguments: warm starts (MaxQInit, initial tables, unseen goals) and bad input."""

import numpy as np
import pytest
from learning_worlds import SMALL, SMALL_GOALS, random_task

from boolrl import Budget, FourRooms, LearningError, Task, UntilClose, goql, maxq_init, q_learning, run_seeds, solve_evf, solve_q

def test_unseen_goals_keep_their_initial_values(small):
    task = Task.full(small.n_goals)
    res = goql(small, task, runs=3, seed=1, epsilon=1.0, stop=Budget(samples=25))
    for i in range(3):
        unseen = ~res.goals_seen[i]
        assert (res.values[i][:, unseen, :] == 0).all()
    init = np.full((small.n_states, small.n_goals, small.model.n_actions), 0.25)
    res = goql(small, task, runs=3, seed=1, epsilon=1.0, stop=Budget(samples=25), init=init)
    for i in range(3):
        assert (res.values[i][:, ~res.goals_seen[i], :] == 0.25).all()


def test_maxq_init_is_the_elementwise_max_and_checks_shapes(small):
    tasks = [random_task(small, i) for i in range(3)]
    qs = [solve_q(small, t) for t in tasks]
    init = maxq_init(qs)
    assert np.array_equal(init, np.maximum(np.maximum(qs[0], qs[1]), qs[2]))
    evfs = [solve_evf(small, t) for t in tasks]
    assert np.array_equal(maxq_init(evfs), np.max([e.values.max(axis=1) for e in evfs], axis=0))
    with pytest.raises(ValueError, match="shape"):
        maxq_init([qs[0], qs[1][:-1]])
    with pytest.raises(ValueError, match="at least one"):
        maxq_init([])
    with pytest.raises(ValueError, match="sequence"):
        maxq_init(qs[0])
    res = q_learning(small, tasks[0], runs=2, seed=0, init=init, stop=Budget(samples=0))
    assert np.array_equal(res.q[0], init)
    with pytest.raises(ValueError, match="init must have shape"):
        q_learning(small, tasks[0], init=np.zeros((3, 5)))


def test_maxq_init_needs_fewer_samples_than_scratch_on_a_related_task(big):
    # The library's Q's are the tasks of single goals; the new task desires two of them.
    goals = [3, 30]
    library = [solve_q(big, Task(np.arange(big.n_goals) == g)) for g in goals]
    task = Task(np.isin(np.arange(big.n_goals), goals))
    kw = dict(runs=5, seed=1, epsilon=0.5, stop=UntilClose(1e-9, every=100))
    scratch = q_learning(big, task, **kw)
    warm = q_learning(big, task, init=maxq_init(library), **kw)
    assert warm.converged.all() and scratch.converged.all()
    assert np.median(warm.samples) < np.median(scratch.samples)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(alpha=0.0), "alpha"),
        (dict(alpha=1.5), "alpha"),
        (dict(alpha=True), "alpha"),
        (dict(epsilon=-0.1), "epsilon"),
        (dict(epsilon=1.01), "epsilon"),
        (dict(epsilon=float("nan")), "epsilon"),
        (dict(alpha_decay=2.0), "alpha_decay"),
        (dict(runs=0), "runs"),
        (dict(runs=2.5), "runs"),
        (dict(task=np.ones(5, dtype=bool)), "length 5"),
        (dict(task=[Task.full(6), Task.full(6)], runs=3), "runs=3"),
        (dict(stop="forever"), "stop rules"),
        (dict(seed=[1, 2], runs=3), "seeds"),
        (dict(init=np.zeros((2, 6, 5))), "init"),
        (dict(init="nan"), "NaN"),
        (dict(known_goals=np.ones(4, dtype=bool)), "known_goals"),
        (dict(record_every=0), "record_every"),
        (dict(engine="cuda"), "engine"),
    ],
)
def test_bad_parameters_raise_value_errors(small, kwargs, message):
    kwargs = {"task": Task.full(6), "stop": Budget(samples=10), **kwargs}
    if isinstance(kwargs.get("init"), str):
        kwargs["init"] = np.full((small.n_states, 6, 5), np.nan)
    with pytest.raises(ValueError, match=message):
        goql(small, **kwargs)


def test_bad_env_and_seed(small):
    with pytest.raises(LearningError, match="FourRooms"):
        q_learning("four rooms", None, stop=Budget(samples=1))
    with pytest.raises(LearningError, match="seed"):
        run_seeds("abc", 2)
    with pytest.raises(ValueError, match="different world"):
        goql(small, Task.full(6), init=solve_evf(FourRooms(layout=SMALL, goals=SMALL_GOALS, gamma=0.9), Task.full(6)),
             stop=Budget(samples=1))
