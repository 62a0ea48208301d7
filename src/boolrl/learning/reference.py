"""Reference learners: one run, one screen each, written to be read.

The same algorithms as :func:`~boolrl.goql` and :func:`~boolrl.q_learning` (paper §4.1,
eq. 2; Watkins' Q-learning), with the same random numbers (see :mod:`.randoms`), so the
fast learners' tables equal these bit for bit (``tests/learning/test_reference.py``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..evf import EVF
from ..tasks import as_bits
from ..world import FourRooms
from .randoms import SeedLike, run_seeds


def goql_reference(env: FourRooms, task: Any, *, samples: int, seed: SeedLike = None, alpha: float = 1.0,
                   alpha_decay: float = 0.0, epsilon: float = 0.5, init: np.ndarray | None = None) -> EVF:
    """Goal-oriented Q-learning for one run and a fixed number of samples, in plain Python.

    The same algorithm as :func:`goql` — and the same random numbers: ``goql(env, task,
    seed=seed, stop=Budget(samples=n)).values[0]`` is exactly this table. The table is a
    dict of numpy rows over actions, and the update loops over the goals seen so far, in
    the style of typical research code; ``python -m boolrl bench`` times it against
    :func:`goql`.
    """
    model, bits = env.model, as_bits(task, env.n_goals)
    S, A, G, gamma = model.n_states, model.n_actions, model.n_goals, model.gamma
    succ, cum = model.successors()
    rng = run_seeds(seed, 1)[0]
    init = np.zeros((S, G, A)) if init is None else np.asarray(init, dtype=float)
    Q = {(s, g): init[s, g].copy() for s in range(S) for g in range(G)}  # Q̄[s, g] = row over actions
    visits = np.zeros((S, A), dtype=np.int64)
    seen: list[int] = []  # goals where an episode has ended, in order of discovery
    s, steps = None, 0
    for _ in range(samples):
        u_explore, u_action, u_next, u_start = rng.random(4)
        if s is None:  # a new episode starts uniformly over the free cells
            s, steps = int(u_start * S), 0
        if u_explore < epsilon:
            a = int(u_action * A)
        else:  # greedy on max over goals (GPI), ties broken uniformly
            q = np.max([Q[s, g] for g in range(G)], axis=0)
            best = np.flatnonzero(q == q.max())
            a = int(best[int(u_action * len(best))])
        s2 = int(succ[s, a, np.searchsorted(cum[s, a], u_next, side="right")])
        done = bool(model.terminal[s, a])
        if done and model.goal_of_state[s] not in seen:
            seen.append(int(model.goal_of_state[s]))
        visits[s, a] += 1
        step = alpha * int(visits[s, a]) ** -alpha_decay if alpha_decay else alpha
        for g in seen:
            if done:  # extended reward: the task's reward at g itself, 0 at any other goal
                target = float(bits[g]) if model.goal_of_state[s] == g else 0.0
            else:
                target = gamma * Q[s2, g].max()
            Q[s, g][a] = (1 - step) * Q[s, g][a] + step * target
        steps += 1
        s = None if done or steps >= env.max_steps else s2
    return EVF(np.array([[Q[s, g] for g in range(G)] for s in range(S)]), env.spec_key)


def q_learning_reference(env: FourRooms, task: Any, *, samples: int, seed: SeedLike = None, alpha: float = 1.0,
                         alpha_decay: float = 0.0, epsilon: float = 0.5, init: np.ndarray | None = None) -> np.ndarray:
    """Q-learning for one run, in plain Python: ``q_learning(env, task, seed=seed,
    stop=Budget(samples=n)).q[0]`` is exactly this table, shape (S, A)."""
    model, bits = env.model, as_bits(task, env.n_goals)
    S, A, gamma = model.n_states, model.n_actions, model.gamma
    succ, cum = model.successors()
    rng = run_seeds(seed, 1)[0]
    init = np.zeros((S, A)) if init is None else np.asarray(init, dtype=float)
    Q = {s: init[s].copy() for s in range(S)}
    visits = np.zeros((S, A), dtype=np.int64)
    s, steps = None, 0
    for _ in range(samples):
        u_explore, u_action, u_next, u_start = rng.random(4)
        if s is None:
            s, steps = int(u_start * S), 0
        if u_explore < epsilon:
            a = int(u_action * A)
        else:
            best = np.flatnonzero(Q[s] == Q[s].max())
            a = int(best[int(u_action * len(best))])
        s2 = int(succ[s, a, np.searchsorted(cum[s, a], u_next, side="right")])
        done = bool(model.terminal[s, a])
        r = float(bits[model.goal_of_state[s]]) if done else 0.0
        target = r if done else gamma * Q[s2].max()
        visits[s, a] += 1
        step = alpha * int(visits[s, a]) ** -alpha_decay if alpha_decay else alpha
        Q[s][a] = (1 - step) * Q[s][a] + step * target
        steps += 1
        s = None if done or steps >= env.max_steps else s2
    return np.array([Q[s] for s in range(S)])
