"""What the learners return."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class _Result:
    samples: np.ndarray  # (runs,) int: transitions used by each run
    episodes: np.ndarray  # (runs,) int: completed (terminated or truncated) episodes
    converged: np.ndarray  # (runs,) bool: an UntilClose/UntilGreedyOptimal rule fired
    stopped_by: tuple[str, ...]  # (runs,) name of the rule that stopped each run
    returns: tuple[np.ndarray, ...]  # per run: discounted return of each completed episode
    curve_samples: np.ndarray  # (K,) sample counts of the error curve (empty unless record_every)
    curve_error: np.ndarray  # (runs, K) max |learned − exact| there; NaN once a run stopped
    seconds: float  # wall-clock time of the learning loop
    cpu_seconds: float  # CPU time of this process in the learning loop

    @property
    def runs(self) -> int:
        return int(self.samples.shape[0])


@dataclass(frozen=True, eq=False)
class GOQLResult(_Result):
    """What :func:`~boolrl.goql` returns.

    Attributes
    ----------
    evfs : list of EVF, length runs
        The learned ``Q̄`` of each run (``bounds`` are ``None``; a lifelong library sets them).
    values : ndarray, shape (runs, S, G, A)
        The same tables stacked.
    goals_seen : ndarray of bool, shape (runs, G)
        Goals at which each run has ended an episode (plus any ``known_goals``).
    samples, episodes : ndarray of int, shape (runs,)
    converged : ndarray of bool, shape (runs,)
    stopped_by : tuple of str, length runs
        ``"UntilClose"``, ``"UntilGreedyOptimal"``, ``"Budget"`` or ``"max_samples"``.
    returns : tuple of ndarray
        Per run, the discounted return of every completed episode, in order.
    curve_samples : ndarray, shape (K,); curve_error : ndarray, shape (runs, K)
        The error curve ``max |Q̄ − Q̄*|`` every ``record_every`` samples.
    seconds, cpu_seconds : float
        Wall-clock and CPU time of the learning loop.
    """

    evfs: list = field(default_factory=list)
    values: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0, 0)))
    goals_seen: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), bool))


@dataclass(frozen=True, eq=False)
class QResult(_Result):
    """What :func:`~boolrl.q_learning` returns: ``q`` (runs, S, A) plus the fields of
    :class:`GOQLResult` that make sense for a standard Q (``samples``, ``episodes``,
    ``converged``, ``stopped_by``, ``returns``, ``curve_samples``, ``curve_error``,
    ``seconds``, ``cpu_seconds``)."""

    q: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))
