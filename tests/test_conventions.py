"""The two reward conventions side by side: the paper's and the authors' (SSP) one.

The paper: 1 at a desired goal, 0 elsewhere, γ < 1, wrong goals pay 0 in the extended
reward. The earlier Boolean task algebra paper and the authors' code: a step penalty,
r_MAX = 2, γ = 1, and a wrong-goal penalty N. Theorem 3 must hold exactly in both when
the world is deterministic.
"""

import numpy as np
import pytest

from boolrl import STAY, FourRooms, Task, WorldError, base_tasks, compose, evaluate, solve_evf, solve_q, sop
from boolrl.planning import extended_reward
from boolrl.world import PAPER_REWARDS, Rewards, authors_rewards, diameter

FOUR_ROOMS = FourRooms()
SSP = authors_rewards(FOUR_ROOMS)


def _world(convention: str, slip: float = 0.0) -> FourRooms:
    if convention == "paper":
        return FourRooms(slip_prob=slip)
    return FourRooms(slip_prob=slip, gamma=1.0, rewards=SSP)


def test_the_authors_convention_on_four_rooms():
    assert diameter(FOUR_ROOMS) == 20  # corner to opposite corner through two hallways
    # the authors' code takes D = rows + columns - 4 = 22, so N = -46.2
    assert SSP == Rewards(step=-0.1, desired=2.0, undesired=-0.1, wrong_goal=(-0.1 - 2.0) * 22)
    assert authors_rewards(FOUR_ROOMS, exact_diameter=True).wrong_goal == pytest.approx(-42.0)


@pytest.mark.parametrize("convention", ["paper", "ssp"])
def test_theorem_3_is_exact_in_a_deterministic_world_under_both_conventions(convention):
    env = _world(convention)
    bases = {f"M{i}": solve_evf(env, t) for i, t in enumerate(base_tasks(env.n_goals))}
    learned = {name: Task(evf_task) for name, evf_task in zip(bases, base_tasks(env.n_goals))}
    rng = np.random.default_rng(11)
    for _ in range(8):
        target = Task(rng.random(env.n_goals) < 0.5)
        expr = sop(target, learned)
        assert expr is not None
        composed = compose(expr, bases)
        exact = solve_evf(env, target)
        assert np.abs(composed.values - exact.values).max() < 1e-9
        # and the composed greedy policy is optimal: its exact return is V*
        v_star = solve_q(env, target).max(axis=1)
        assert np.abs(evaluate(env, target, composed.policy()) - v_star).max() < 1e-9


def test_negation_and_the_bounds_under_the_ssp_convention():
    env = _world("ssp")
    t = Task.from_goals(env.goals, [(1, 1), (3, 9), (11, 11)])
    evf = solve_evf(env, t)
    assert np.abs((~evf).values - solve_evf(env, ~t).values).max() < 1e-9
    assert evf.lower.min() == pytest.approx(SSP.wrong_goal)  # Q̄_MIN is not 0 here
    assert (evf.upper >= evf.values - 1e-12).all() and (evf.lower <= evf.values + 1e-12).all()


@pytest.mark.parametrize("slip", [0.0, 0.2])
def test_the_ssp_planner_agrees_with_independent_value_iteration(slip):
    env = _world("ssp", slip)
    t = Task.from_goals(env.goals, [(1, 11), (9, 3)])
    m = env.model
    P = m.P
    rbar = extended_reward(m, t)  # (S, G, A)
    Q = np.zeros_like(rbar)
    for _ in range(20000):  # undiscounted: values converge because every step costs 0.1
        V = Q.max(axis=2)  # (S, G)
        nxt = np.einsum("sat,tg->sga", P, V)
        Q_new = rbar + (~m.terminal)[:, None, :] * nxt
        if np.abs(Q_new - Q).max() < 1e-13:
            break
        Q = Q_new
    assert np.abs(solve_evf(env, t).values - Q_new).max() < 1e-9


def test_rewards_the_simulator_pays_under_each_convention():
    for env, step, desired, undesired in ((_world("paper"), 0.0, 1.0, 0.0), (_world("ssp"), -0.1, 2.0, -0.1)):
        env.task = Task.from_goals(env.goals, [(1, 1)])
        env.reset(options={"start": (1, 2)})
        assert env.step(3)[1] == step  # LEFT to (1, 1)
        assert env.step(4)[1:3] == (desired, True)
        env.reset(options={"start": (11, 11)})
        assert env.step(4)[1:3] == (undesired, True)


def test_gamma_one_needs_a_step_penalty():
    with pytest.raises(WorldError, match="gamma = 1"):
        FourRooms(gamma=1.0)
    with pytest.raises(WorldError, match="gamma = 1"):
        FourRooms(gamma=1.0, slip_prob=1.0, rewards=SSP)
    with pytest.raises(WorldError, match="desired"):
        Rewards(desired=0.0, undesired=0.0)
    with pytest.raises(WorldError, match="wrong_goal"):
        Rewards(wrong_goal=0.5)
    with pytest.raises(WorldError, match="finite"):
        Rewards(step=float("nan"))
    assert FourRooms().rewards == PAPER_REWARDS


def test_a_policy_that_never_ends_is_worth_minus_infinity_under_gamma_one():
    env = _world("ssp", 0.1)
    t = Task.from_goals(env.goals, [(1, 1)])
    up = np.zeros(env.n_states, dtype=int)  # UP forever: never STAYs, never ends
    assert np.isneginf(evaluate(env, t, up)).all()
    pol = solve_q(env, t).argmax(axis=1)
    s = env.state_of((5, 5))
    pol[s] = 0  # one state walks UP into... (4, 5), which then heads home: still ends
    assert np.isfinite(evaluate(env, t, pol)).all()


def test_the_two_conventions_are_different_worlds_for_the_algebra():
    a, b = solve_evf(_world("paper"), Task.full(40)), solve_evf(_world("ssp"), Task.full(40))
    with pytest.raises(ValueError, match="different worlds"):
        a | b


def test_without_slips_the_conventions_agree_everywhere():
    from boolrl.conventions import compare_conventions

    env = FourRooms()
    for cells in ([(1, 1)], [(3, 9), (11, 1)], [(6, 2), (10, 6), (1, 11)]):
        gap = compare_conventions(env, Task.from_goals(env.goals, cells))
        assert not gap.disagree.any()
        assert gap.lost_paper.max() < 1e-12 and gap.lost_ssp.max() < 1e-12


def test_with_slips_they_disagree_and_a_policy_loses_return_under_the_other():
    from boolrl.conventions import compare_conventions

    env = FourRooms(slip_prob=0.1)
    task = Task.from_goals(env.goals, [(1, 1)])
    gap = compare_conventions(env, task)
    far = env.state_of((11, 11))  # an undesired goal 20 moves from the desired one
    assert gap.disagree[far]
    # SSP: quitting there pays r_MIN = -0.1, more than the expected 2 - 0.1·E[τ] of the walk;
    # the paper: quitting pays 0, the walk γ^τ > 0. Each optimal policy loses under the other.
    ssp = FourRooms(slip_prob=0.1, gamma=1.0, rewards=SSP)
    assert solve_q(ssp, task)[far].argmax() == STAY and solve_q(env, task)[far].argmax() != STAY
    assert gap.lost_paper[far] > 0.1 and gap.lost_ssp[far] > 0.1
    assert (gap.lost_paper >= 0).all() and (gap.lost_ssp >= 0).all()
    # (a state where both agree can still lose: its walk may pass through a disagreeing one)


def test_the_learners_learn_the_authors_values_not_the_papers():
    """They once refused this world (before, the reference learners learned the paper's 1 / 0
    here: max 1.0, range [0, 1]); now both learn its own range, [N, r_MAX] = [−46.2, 2]."""
    from boolrl import Budget, goql, q_learning

    env = _world("ssp")
    task = Task.from_goals(env.goals, [(8, 9)])
    evf = goql(env, task, epsilon=1.0, seed=0, stop=Budget(samples=60_000)).values[0]
    assert evf.max() == SSP.desired and evf.min() == pytest.approx(SSP.wrong_goal)
    q = q_learning(env, task, epsilon=1.0, seed=0, stop=Budget(samples=20_000)).q[0]
    assert q.max() == SSP.desired and q.min() < 0


def test_ends_at_desired_matches_iterating_the_absorbing_chain_and_names_a_bad_policy():
    from boolrl import PlanningError, solve_q
    from boolrl.conventions import ends_at_desired
    from boolrl.world import authors_rewards

    world = FourRooms(slip_prob=0.2)
    task = Task.from_goals(world.goals, [(8, 9)])
    ssp = FourRooms(slip_prob=0.2, gamma=1.0, rewards=authors_rewards(world))
    policy = solve_q(ssp, task).argmax(axis=1)
    p = ends_at_desired(ssp, task, policy)
    # independently: p_{k+1} = paid + P_moves p_k from p_0 = 0, on the model's sparse transitions
    m, s = ssp.model, np.arange(ssp.n_states)
    ends = m.terminal[s, policy]
    paid = (ends & np.isin(s, m.goal_states[task.bits])).astype(float)
    q = np.zeros(ssp.n_states)
    for _ in range(5000):
        q = paid + np.where(ends, 0.0, (m.probs[s, policy] * q[m.next_states[s, policy]]).sum(axis=1))
    assert np.abs(p - q).max() < 1e-9 and p.min() >= -1e-12 and p.max() <= 1 + 1e-12
    assert ((p > 1e-9) & (p < 1 - 1e-9)).any(), "with slips some starts quit at an undesired goal now and then"
    assert np.allclose(ends_at_desired(FourRooms(), task, solve_q(FourRooms(), task).argmax(axis=1)), 1.0), \
        "without slips the optimal agent always reaches the desired goal"
    with pytest.raises(PlanningError, match="policy"):
        ends_at_desired(ssp, task, policy[:-1])
    with pytest.raises(PlanningError, match="policy"):
        ends_at_desired(ssp, task, policy.astype(float))
    stay = np.zeros(ssp.n_states, dtype=np.int64)  # action 0 everywhere: some states loop for ever
    from boolrl import STAY
    stay[:] = STAY
    with pytest.raises(PlanningError, match="never ends"):
        ends_at_desired(ssp, task, stay)


def test_four_rooms_in_builds_each_convention_and_names_a_bad_one():
    from boolrl.conventions import four_rooms_in
    from boolrl.errors import WorldError

    paper, authors = four_rooms_in("paper", 0.1), four_rooms_in("authors", 0.1)
    assert (paper.gamma, paper.slip_prob) == (0.95, 0.1) and (authors.gamma, authors.slip_prob) == (1.0, 0.1)
    # the planner in each world, against values known by hand: STAY on a goal ends the episode and pays the goal's
    # reward: 1 (paper) or 2 (authors) where desired, 0 or r_MIN = −0.1 where not; the authors' N is (−0.1 − 2)·22
    one_goal = Task(np.arange(paper.n_goals) == 7)
    desired, other = paper.state_of(paper.goals[7]), paper.state_of(paper.goals[8])
    for world, (r_max, r_min) in ((paper, (1.0, 0.0)), (authors, (2.0, -0.1))):
        q = solve_q(world, one_goal)
        assert q[desired, STAY] == pytest.approx(r_max, abs=1e-12) and q[other, STAY] == pytest.approx(r_min, abs=1e-12)
    assert authors.model.rewards.wrong_goal == pytest.approx(-46.2)
    with pytest.raises(WorldError, match="convention must be one of 'paper', 'authors', got 'ssp'"):
        four_rooms_in("ssp")
