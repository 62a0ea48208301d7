"""Devices for "solved" (issue: which measuring device Figure 3 needs).

``values``: every entry of the learned table within 1e-3 of the planner's (our default);
``policy``: the greedy policy picks an optimal action in every state. The paper states no
rule; Figure 3's totals depend on the choice, so both are offered and compared here.
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from boolrl import FourRooms, Task, UntilClose, UntilPolicyOptimal, evaluate, goql, q_learning, solve_q
from boolrl.experiments import reproduce
from boolrl.lifelong import default_stop, run_lifelong, run_maxqinit

ENV = FourRooms()


@pytest.mark.parametrize("learner", [goql, q_learning])
def test_policy_device_stops_at_an_optimal_policy_and_no_later_than_values(learner):
    rng = np.random.default_rng(4)
    for k in range(3):
        task = Task(rng.random(40) < 0.3)
        values = learner(ENV, task, runs=3, seed=k, stop=UntilClose(tol=1e-3, every=100))
        policy = learner(ENV, task, runs=3, seed=k, stop=UntilPolicyOptimal(every=100))
        assert policy.converged.all() and (policy.samples <= values.samples).all()
        tables = policy.values.max(axis=2) if learner is goql else policy.q
        v_star = solve_q(ENV, task).max(axis=1)
        for q in tables:  # optimal from every start state, by exact evaluation
            assert np.abs(evaluate(ENV, task, q.argmax(axis=1)) - v_star).max() < 1e-9
        # ... and one check earlier it was not yet (the rule fired as soon as it could)
        early = learner(ENV, task, runs=3, seed=k, stop=UntilPolicyOptimal(every=100,
                                                                             max_samples=int(policy.samples.min()) - 100))
        assert not early.converged[int(np.argmin(policy.samples))]


def test_with_slips_both_devices_are_the_policys_exact_return():
    env = FourRooms(slip_prob=0.1)
    assert default_stop(env, "policy") == default_stop(env, "values")
    rule, decay = default_stop(env, "policy")
    assert rule.reference == "planner" and rule.tol == 0.01 and decay == 0.5


def test_under_the_policy_device_the_lifelong_agents_keep_their_decisions_and_learn_faster():
    for dist, n_learned, tasks in (("best", 6, 10), ("worst", 40, 42)):
        v = run_lifelong(ENV, dist, runs=2, tasks=tasks, seed=3)
        p = run_lifelong(ENV, dist, runs=2, tasks=tasks, seed=3, solved_when="policy")
        for rv, rp in zip(v, p):
            assert rp.learned == rv.learned and sum(rp.learned) == n_learned
            for learned, sv, sp in zip(rp.learned, rv.samples, rp.samples):
                assert (sp == 0) if not learned else (0 < sp <= sv)
    # MaxQInit: the first task of a lifetime starts from zeros under both devices, so the same
    # seed gives the same run up to the earlier stop. Later tasks start from the max of the
    # earlier tables, which differ between the devices, so their runs differ too (at the
    # paper's scale 11 of 2,500 MaxQInit tasks cost more under "policy"; none of the
    # composing agent's, whose learned tasks always start from zeros).
    m_v = run_maxqinit(ENV, "worst", runs=3, tasks=6, seed=3)
    m_p = run_maxqinit(ENV, "worst", runs=3, tasks=6, seed=3, solved_when="policy")
    for rv, rp in zip(m_v, m_p):
        assert 0 < rp.samples[0] <= rv.samples[0] and all(s > 0 for s in rp.samples)


def test_default_stop_names_the_devices():
    assert isinstance(default_stop(ENV)[0], UntilClose)
    assert isinstance(default_stop(ENV, "policy")[0], UntilPolicyOptimal)
    with pytest.raises(ValueError, match="solved_when"):
        default_stop(ENV, "returns")


def test_cli_solved_when_and_the_default_json_is_unchanged():
    def run(*extra):
        out = subprocess.run([sys.executable, "-m", "boolrl", "lifelong", "--distribution", "best", "--runs", "1",
                              "--tasks", "7", "--json", "--quiet", *extra], capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout)

    default, values, policy = run(), run("--solved-when", "values"), run("--solved-when", "policy")
    assert default == values and "solved_when" not in default
    assert policy["solved_when"] == "policy"
    assert sum(policy["runs"][0]["samples"]) < sum(default["runs"][0]["samples"])


def test_reproduce_in_parallel_gives_the_serial_results_bit_for_bit(tmp_path):
    kw = dict(runs=2, tasks=8, zeroshot_tasks=3, episodes=20, seed=2, progress=False)
    serial = reproduce(tmp_path / "serial", jobs=1, **kw)
    parallel = reproduce(tmp_path / "parallel", jobs=2, **kw)
    for name in ("figure3_values.csv", "figure3_policy.csv", "figure2.csv"):
        assert (tmp_path / "serial" / name).read_bytes() == (tmp_path / "parallel" / name).read_bytes()
    assert serial["figure3"] == parallel["figure3"] and set(serial["figure3"]) == {"values", "policy"}
    for device in ("values", "policy"):
        assert isinstance(serial["figure3"][device]["D_worst_beats_MaxQInit"], bool)


def test_the_books_committed_figure3_data_is_what_the_code_computes():
    """book/_data/reproduce holds the full 25 x 50 run; runs 0 and 1 must come out the same
    today (each run has its own random stream, so a 2-run batch reproduces them)."""
    import csv
    from pathlib import Path

    from boolrl.experiments import lifelong_result

    data = Path(__file__).resolve().parents[1] / "book" / "_data" / "reproduce"
    for device in ("values", "policy"):
        rows = list(csv.DictReader(open(data / f"figure3_{device}.csv")))
        for label, dist, agent in (("D_best", "best", "compose"), ("MaxQInit", "sampled", "maxqinit")):
            fresh = lifelong_result(distribution=dist, agent=agent, runs=2, tasks=50, solved_when=device)
            for r, run in enumerate(fresh["runs"]):
                stored = [int(x["samples"]) for x in rows if x["series"] == label and int(x["run"]) == r]
                assert stored == run["samples"], f"{device} {label} run {r}: rerun python -m boolrl reproduce"
