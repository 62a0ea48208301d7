"""The paper's reward convention against the authors' one: where optimal actions differ.

The paper pays 1 at a desired goal and discounts (γ = 0.95); the earlier Boolean task
algebra paper and the authors' code pay a step penalty, 2 at a desired goal and do not
discount (γ = 1; :func:`boolrl.world.authors_rewards`). In a deterministic world both
rank actions by the distance to the nearest desired goal, so they agree. With slips the
time to a goal is random, and the two weigh it differently: discounting values
``E[γ^τ]`` (convex in τ: it prefers a gamble on a short walk), a step penalty values
``−0.1·E[τ]`` (linear: only the mean counts). Where two routes trade mean against
spread, the optimal actions differ, and a policy optimal under one convention loses
return under the other. :func:`compare_conventions` measures where and how much.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import WorldError
from .planning import PlanningError, evaluate, one_blas_thread, solve_q
from .tasks import Task, as_bits
from .world import FourRooms, GridMap, HasModel, authors_rewards, check_world

__all__ = ["CONVENTIONS", "four_rooms_in", "ConventionGap", "compare_conventions", "optimal_actions", "ends_at_desired"]

#: The two reward conventions an experiment can run in (``--convention`` of ``lifelong`` and ``sweep``).
CONVENTIONS = ("paper", "authors")


def four_rooms_in(convention: str = "paper", slip_prob: float = 0.0) -> FourRooms:
    """The Four Rooms world of the experiments in a reward convention.

    ``"paper"``: :class:`FourRooms` as it is (1 at a desired goal, 0 elsewhere, γ = 0.95).
    ``"authors"``: the authors' code's setting — :func:`boolrl.world.authors_rewards` (step
    −0.1, 2 at a desired goal, r_MIN = −0.1 at an undesired one, the wrong-goal penalty N of
    the extended reward) with γ = 1. Every goal ends an episode in both (the authors' "same
    terminal states" setting, that of their main experiments).

    Raises
    ------
    WorldError
        ``convention`` is not one of :data:`CONVENTIONS` (or a bad ``slip_prob``).
    """
    if convention not in CONVENTIONS:
        raise WorldError(f"convention must be one of {', '.join(map(repr, CONVENTIONS))}, got {convention!r:.80}")
    if convention == "paper":
        return FourRooms(slip_prob=slip_prob)
    return FourRooms(slip_prob=slip_prob, gamma=1.0, rewards=authors_rewards(FourRooms()))

#: Actions within this of the best are all optimal (ties are real: e.g. two equal routes).
TIE_TOL = 1e-9


def optimal_actions(q: np.ndarray, tol: float = TIE_TOL) -> np.ndarray:
    """Bool (S, A): the actions within ``tol`` of the best in each state."""
    return q >= q.max(axis=1, keepdims=True) - tol


@dataclass(frozen=True)
class ConventionGap:
    """One task compared under both conventions (values in each convention's own units).

    Attributes
    ----------
    task : Task
    disagree : ndarray of bool, shape (S,)
        States where no action is optimal under both conventions.
    lost_paper : ndarray, shape (S,)
        ``V*_paper − V^{π_ssp}_paper``: what the SSP-optimal greedy policy loses when it is
        scored by the paper's convention (≥ 0).
    lost_ssp : ndarray, shape (S,)
        ``V*_ssp − V^{π_paper}_ssp``: what the paper-optimal policy loses under the SSP one
        (``inf`` where it never ends the episode).
    v_paper, v_ssp : ndarray, shape (S,)
        The optimal values under each convention (for scale).
    """

    task: Task
    disagree: np.ndarray
    lost_paper: np.ndarray
    lost_ssp: np.ndarray
    v_paper: np.ndarray
    v_ssp: np.ndarray


def compare_conventions(env: HasModel, task: Task) -> ConventionGap:
    """Solve ``task`` exactly under the paper's convention (``env`` as given) and under the
    authors' (same map, goals and slips; γ = 1), and cross-evaluate the optimal policies."""
    paper = check_world(env)
    grid = getattr(paper, "map", None)
    if not isinstance(grid, GridMap):  # the authors' twin is rebuilt from the map
        raise WorldError(f"compare_conventions needs a world with a map (.map, a GridMap), got {type(env).__name__}")
    spec = paper.spec_key
    ssp = FourRooms(layout=grid, goals=spec.goals, slip_prob=spec.slip_prob, gamma=1.0, rewards=authors_rewards(grid))
    q_paper, q_ssp = solve_q(paper, task), solve_q(ssp, task)
    best_paper, best_ssp = optimal_actions(q_paper), optimal_actions(q_ssp)
    disagree = ~(best_paper & best_ssp).any(axis=1)
    v_paper, v_ssp = q_paper.max(axis=1), q_ssp.max(axis=1)
    lost_paper = v_paper - evaluate(paper, task, q_ssp.argmax(axis=1))
    lost_ssp = v_ssp - evaluate(ssp, task, q_paper.argmax(axis=1))
    return ConventionGap(task, disagree, np.maximum(lost_paper, 0.0), np.maximum(lost_ssp, 0.0), v_paper, v_ssp)


@one_blas_thread
def ends_at_desired(env: HasModel, task: Task, policy: np.ndarray) -> np.ndarray:
    """P(an episode that follows ``policy`` ends at a goal ``task`` desires), from each start state.

    The probabilities ``p`` (S,) solve ``p = paid + P_moves p``: ``paid[s]`` is 1 where the
    policy's action ends the episode at a desired goal, ``P_moves`` (S, S) the policy's
    transitions that do not end it. Chapter 7 uses it to tell an agent that may quit at
    an undesired goal from one sure to reach a desired one. Like the planners it solves
    with one BLAS thread (a 100-state solve with a reader's default threads took 20 times
    the CPU on two busy cores).

    Parameters
    ----------
    env : HasModel
        The world (dynamics and goals; γ plays no part).
    task : Task
        Which goals are desired.
    policy : ndarray of int, shape (S,)
        A deterministic policy, one action per state.

    Returns
    -------
    ndarray, shape (S,)

    Raises
    ------
    PlanningError
        A policy of the wrong shape or type, or one that never ends the episode from
        some state (the system is singular).
    """
    world = check_world(env)
    m, s = world.model, np.arange(world.n_states)
    pol = np.asarray(policy)
    if pol.shape != (world.n_states,) or not np.issubdtype(pol.dtype, np.integer) \
            or pol.min() < 0 or pol.max() >= m.n_actions:
        raise PlanningError(f"policy must hold one integer action in 0..{m.n_actions - 1} per state, shape "
                            f"({world.n_states},); got shape {pol.shape}")
    ends = m.terminal[s, pol]
    moves = m.P[s, pol] * ~ends[:, None]  # (S, S): the transitions that do not end the episode
    paid = ends & np.isin(s, m.goal_states[as_bits(task, m.n_goals)])
    try:
        return np.linalg.solve(np.eye(world.n_states) - moves, paid.astype(float))
    except np.linalg.LinAlgError:  # a closed loop that never ends (e.g. STAY off the goals)
        raise PlanningError("the policy never ends the episode from some state, so its probability of "
                            "ending at a desired goal is not defined by this system") from None
