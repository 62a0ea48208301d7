"""Fixtures of the learning tests: one instance per world, so the planner's cache is shared."""

import pytest
from learning_worlds import SMALL, SMALL_GOALS

from boolrl import FourRooms


@pytest.fixture(scope="module")
def big():
    return FourRooms()  # the 40-goal world; one instance so the planner's cache is shared


@pytest.fixture(scope="module")
def small():
    return FourRooms(layout=SMALL, goals=SMALL_GOALS, max_steps=30)


@pytest.fixture(scope="module")
def small_slip():
    return FourRooms(layout=SMALL, goals=SMALL_GOALS, slip_prob=0.3, max_steps=30)
