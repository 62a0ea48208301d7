"""Worlds and tasks shared by the learning tests (fixtures are in conftest.py)."""

import numpy as np

from boolrl import Task
from boolrl.learning import numba_available

SMALL = """\
#######
#.....#
#.#.#.#
#.....#
#######"""
SMALL_GOALS = [(1, 1), (1, 5), (3, 1), (3, 3), (3, 5), (2, 3)]
ENGINES = ["numpy"] + (["numba"] if numba_available() else [])


def random_task(env, seed):
    bits = np.random.default_rng(seed).random(env.n_goals) < 0.5
    bits[0] = True  # never the empty task
    return Task(bits)
