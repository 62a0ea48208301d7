"""The fast learners produce exactly the tables of the one-screen reference learners."""

import numpy as np
import pytest
from learning_worlds import ENGINES, SMALL, SMALL_GOALS, random_task

from boolrl import Budget, FourRooms, goql, goql_reference, q_learning, q_learning_reference

SETTINGS = [
    dict(slip=0.0, epsilon=1.0, alpha=1.0, alpha_decay=0.0, init=False),
    dict(slip=0.3, epsilon=0.3, alpha=1.0, alpha_decay=0.8, init=False),
    dict(slip=0.3, epsilon=0.5, alpha=0.4, alpha_decay=0.0, init=True),
    dict(slip=0.0, epsilon=0.0, alpha=0.7, alpha_decay=0.5, init=True),
]


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("setting", SETTINGS)
def test_fast_learners_equal_the_reference_learners(setting, engine):
    env = FourRooms(layout=SMALL, goals=SMALL_GOALS, slip_prob=setting["slip"], max_steps=20)
    task = random_task(env, 8)
    S, G, A = env.n_states, env.n_goals, env.model.n_actions
    rng = np.random.default_rng(9)
    evf_init = rng.random((S, G, A)) if setting["init"] else None
    q_init = rng.random((S, A)) if setting["init"] else None
    kw = {k: setting[k] for k in ("epsilon", "alpha", "alpha_decay")}
    n = 1500
    ref = goql_reference(env, task, samples=n, seed=21, init=evf_init, **kw)
    fast = goql(env, task, seed=21, init=evf_init, stop=Budget(samples=n), engine=engine, **kw)
    assert np.array_equal(fast.values[0], ref.values)
    qref = q_learning_reference(env, task, samples=n, seed=21, init=q_init, **kw)
    qfast = q_learning(env, task, seed=21, init=q_init, stop=Budget(samples=n), engine=engine, **kw)
    assert np.array_equal(qfast.q[0], qref)
