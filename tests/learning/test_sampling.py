"""Sampling from the tabular model (``TabularModel.successors`` / ``sample_next``), which the learners use."""

import numpy as np
import pytest

from boolrl import FourRooms

def test_vectorised_sampler_matches_P():
    # tests/test_world.py checks the gymnasium simulator against P; here the learners'
    # sampler is checked against P, for every (s, a) of the slippery 40-goal world.
    env = FourRooms(slip_prob=0.3)
    P = env.model.P
    S, A, _ = P.shape
    n = 3000
    rng = np.random.default_rng(0)
    s = np.repeat(np.arange(S), A * n)
    a = np.tile(np.repeat(np.arange(A), n), S)
    nxt = env.model.sample_next(s, a, rng.random(s.size))
    freq = np.zeros((S, A, S))
    np.add.at(freq, (s, a, nxt), 1.0 / n)
    sigma = np.sqrt(P * (1 - P) / n)
    assert (freq[P == 0] == 0).all()
    assert (np.abs(freq - P) <= 5 * sigma + 1e-12).all()


def test_sampler_agrees_with_the_simulator_step():
    env = FourRooms(slip_prob=0.3)
    start = (2, 6)  # a hallway: the four moves lead to four different cells
    s = env.state_of(start)
    n = 4000
    for a in range(4):
        env.reset(seed=a, options={"start": start})
        sim = np.zeros(env.n_states)
        for _ in range(n):
            env.reset(options={"start": start})
            nxt, *_ = env.step(a)
            sim[nxt] += 1
        ours = np.bincount(env.model.sample_next(np.full(n, s), np.full(n, a), np.random.default_rng(a).random(n)),
                           minlength=env.n_states)
        assert np.abs(sim - ours).max() / n < 0.05
        assert set(np.flatnonzero(sim)) == set(np.flatnonzero(ours))


def test_successors_are_computed_once_and_read_only():
    model = FourRooms(slip_prob=0.3).model
    succ, cum = model.successors()
    assert model.successors()[0] is succ and model.successors()[1] is cum
    S, A, _ = model.P.shape
    assert succ.shape[:2] == (S, A) == cum.shape[:2] and succ.shape[2] == 4  # a slip reaches up to 4 cells
    assert (cum[:, :, -1] == 1.0).all() and (np.diff(cum, axis=2) >= 0).all()
    # every successor listed with its probability: P is recovered from the table
    prob = np.diff(np.concatenate([np.zeros((S, A, 1)), cum], axis=2), axis=2)
    P = np.zeros_like(model.P)
    np.add.at(P, (np.arange(S)[:, None, None], np.arange(A)[None, :, None], succ), prob)
    assert np.allclose(P, model.P, atol=1e-12)
    with pytest.raises(ValueError):
        succ[0, 0, 0] = 1
