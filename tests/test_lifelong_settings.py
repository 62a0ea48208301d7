"""The lifelong learners' settings (ε, α), MaxQInit as Abel et al. (2018) publish it, and
composition with a MaxQInit start over the library's EVFs (issue 18, items 1, 4, 5)."""

import json

import numpy as np
import pytest

import boolrl.lifelong as lifelong
from boolrl import Task, solve_q
from boolrl.cli import main
from boolrl.errors import ExperimentError, LifelongError
from boolrl.experiments import SETTINGS_FILE, lifelong_result, reproduce
from boolrl.learning import UntilClose, goql, q_learning
from boolrl.lifelong import (
    default_stop,
    max_init,
    maxqinit_task_bound,
    plan_lifelong,
    run_lifelong,
    run_maxqinit,
    seed_sequence,
)

# ``small``: the small lifelong world of tests/conftest.py.


class Recorder:
    """Wraps a learner (goql or q_learning) and keeps every call's ``init``/``known_goals`` and result."""

    def __init__(self, learner):
        self.learner, self.calls = learner, []

    def __call__(self, *args, **kwargs):
        result = self.learner(*args, **kwargs)
        self.calls.append((kwargs.get("init"), kwargs.get("known_goals"), result))
        return result


# ---------------------------------------------------------------------------------------
# ε and α reach the learners, are checked, and are recorded
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("epsilon, alpha", [(1.0, 1.0), (0.25, 0.5)])
def test_epsilon_and_alpha_reach_goql_as_a_direct_call_would(small, epsilon, alpha):
    (run,) = run_lifelong(small, "worst", runs=1, tasks=2, seed=3, epsilon=epsilon, alpha=alpha)
    stop, decay = default_stop(small)
    direct = goql(small, run.tasks[0], seed=[seed_sequence(3, 0, 1, 0)], epsilon=epsilon, alpha=alpha, stop=stop,
                  alpha_decay=decay)
    assert run.samples[0] == int(direct.samples[0])
    (default,) = run_lifelong(small, "worst", runs=1, tasks=2, seed=3)
    assert default.samples != run.samples  # the setting changes what is learned


def test_epsilon_and_alpha_reach_the_baselines_q_learning(small):
    (run,) = run_maxqinit(small, "sampled", runs=1, tasks=1, seed=2, epsilon=1.0, alpha=0.5)
    stop, decay = default_stop(small)
    direct = q_learning(small, run.tasks[0], seed=[seed_sequence(2, 0, 1, 0)], epsilon=1.0, alpha=0.5, stop=stop,
                        alpha_decay=decay, init=np.zeros((small.n_states, small.model.n_actions)))
    assert run.samples[0] == int(direct.samples[0])


@pytest.mark.parametrize("call", [run_lifelong, run_maxqinit])
@pytest.mark.parametrize("kwargs, name", [({"epsilon": 1.5}, "epsilon"), ({"epsilon": True}, "epsilon"),
                                          ({"alpha": 0}, "alpha"), ({"alpha": 1.01}, "alpha"),
                                          ({"start": "later"}, "start")])
def test_bad_learner_settings_are_named(small, call, kwargs, name):
    with pytest.raises(LifelongError, match=name):
        call(small, "best", runs=1, tasks=1, **kwargs)


def test_lifelong_result_records_the_settings_only_when_not_the_defaults():
    default = lifelong_result(distribution="best", runs=1, tasks=1)
    assert set(default) == {"distribution", "agent", "slip_prob", "few_shot", "seed", "runs"}
    authors = lifelong_result(distribution="best", runs=1, tasks=1, epsilon=1.0)
    assert authors["epsilon"] == 1.0 and "alpha" not in authors
    assert authors["runs"][0]["samples"] != default["runs"][0]["samples"]
    few = lifelong_result(distribution="best", runs=1, tasks=1, few_shot=True)
    assert few["few_shot"] is True and "start" not in few
    maxq = lifelong_result(distribution="best", runs=1, tasks=1, agent="maxqinit", start="optimistic",
                           optimistic_tasks=3)
    assert (maxq["start"], maxq["optimistic_tasks"], maxq["vmax"]) == ("optimistic", 3, 1.0)


def test_a_start_the_agent_does_not_have_is_named():
    with pytest.raises(ExperimentError, match="start .for the compose agent"):
        lifelong_result(runs=1, tasks=1, start="published")
    with pytest.raises(ExperimentError, match="start .for the maxqinit agent"):
        lifelong_result(runs=1, tasks=1, agent="maxqinit", start="max")


def test_reproduce_refuses_bad_settings_before_any_work(tmp_path):
    for kwargs, name in (({"epsilon": -0.1}, "epsilon"), ({"alpha": 0.0}, "alpha")):
        with pytest.raises(ExperimentError, match=name):
            reproduce(tmp_path / "out", runs=1, tasks=1, **kwargs)
    assert not (tmp_path / "out").exists()


def test_a_reproduce_set_says_which_settings_made_it(tmp_path, monkeypatch):
    import boolrl.experiments as experiments

    # Figure 2 does not take the learner settings; a stand-in keeps this test to Figure 3's few seconds
    def figure2(*, slip, **kwargs):
        return {"slip_prob": slip, "base_samples": [], "tasks": [
            {"task": "1", "expression": "A", "optimal": 0.5, "composed": 0.5, "optimal_mc": 0.5, "composed_mc": 0.5}]}

    monkeypatch.setattr(experiments, "zeroshot_result", figure2)
    small = dict(runs=1, tasks=1, zeroshot_tasks=1, episodes=1, devices=("policy",), jobs=1, progress=False)
    default = reproduce(tmp_path / "default", **small)
    assert "epsilon" not in default and not (tmp_path / "default" / SETTINGS_FILE).exists()
    authors = reproduce(tmp_path / "authors", epsilon=1.0, **small)
    settings = json.loads((tmp_path / "authors" / SETTINGS_FILE).read_text())
    assert settings == {"epsilon": 1.0, "alpha": 1.0, "seed": 0, "runs": 1, "tasks": 1}
    assert authors["epsilon"] == 1.0 and authors["alpha"] == 1.0
    assert SETTINGS_FILE in json.loads((tmp_path / "authors" / "boolrl-manifest.json").read_text())["files"]
    # the series were learned with ε = 1: the CSV differs from the default set's
    assert (tmp_path / "authors" / "figure3_policy.csv").read_bytes() != \
        (tmp_path / "default" / "figure3_policy.csv").read_bytes()


@pytest.mark.parametrize("args, words", [
    (["lifelong", "--epsilon", "1.5"], "argument --epsilon: the value must be a probability in [0, 1], got 1.5"),
    (["lifelong", "--alpha", "0"], "argument --alpha: the value must be a probability in (0, 1], got 0.0"),
    (["reproduce", "--epsilon", "much"], "argument --epsilon: the value must be a probability (a real number), "
                                         "got 'much'"),
    (["lifelong", "--optimistic-tasks", "-1"], "argument --optimistic-tasks: the value must be an integer in "
                                               "[0, 2000], got -1"),
])
def test_bad_cli_settings_exit_2_naming_the_option(args, words, capsys):
    with pytest.raises(SystemExit) as stop:
        main(args)
    assert stop.value.code == 2 and words in capsys.readouterr().err


def test_cli_refuses_a_start_the_agent_does_not_have(capsys):
    assert main(["lifelong", "--agent", "maxqinit", "--start", "max", "--runs", "1", "--tasks", "1", "--quiet"]) == 2
    assert "start (for the maxqinit agent) must be one of 'zeros', 'optimistic', got 'max'" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------
# The values criterion's tolerance (the authors' code counts samples at 1e-5)
# ---------------------------------------------------------------------------------------
def test_tol_reaches_both_agents_stopping_rule_as_a_direct_call_would(small):
    """A loose tolerance (0.9) stops learning early: each agent's count is its learner's with that rule."""
    rule = UntilClose(tol=0.9, every=100, max_samples=1_000_000)
    assert default_stop(small, "values", 0.9) == (rule, 0.0) and default_stop(small)[0].tol == lifelong.VALUES_TOL
    (run,) = run_lifelong(small, "worst", runs=1, tasks=2, seed=3, epsilon=1.0, tol=0.9)
    direct = goql(small, run.tasks[0], seed=[seed_sequence(3, 0, 1, 0)], epsilon=1.0, stop=rule, alpha_decay=0.0)
    assert run.samples[0] == int(direct.samples[0])
    (default,) = run_lifelong(small, "worst", runs=1, tasks=2, seed=3, epsilon=1.0)
    assert run.samples[0] < default.samples[0]
    (base,) = run_maxqinit(small, "worst", runs=1, tasks=1, seed=3, epsilon=1.0, tol=0.9)
    direct = q_learning(small, base.tasks[0], seed=[seed_sequence(3, 0, 1, 0)], epsilon=1.0, stop=rule,
                        alpha_decay=0.0, init=np.zeros((small.n_states, small.model.n_actions)))
    assert base.samples[0] == int(direct.samples[0])
    assert base.samples[0] < run_maxqinit(small, "worst", runs=1, tasks=1, seed=3, epsilon=1.0)[0].samples[0]


@pytest.mark.parametrize("kwargs, words", [
    ({"tol": 0}, "tol must be a finite number in (0, 1), got 0"),
    ({"tol": 1.0}, "tol must be a finite number in (0, 1), got 1.0"),
    ({"tol": float("nan")}, "tol must be a finite number in (0, 1), got nan"),
    ({"tol": "1e-5"}, "tol must be a real number, got '1e-5'"),
    ({"tol": 1e-5, "solved_when": "policy"}, "applies to solved_when='values' in a deterministic world only, not "
                                             "with solved_when='policy'"),
    ({"tol": 1e-5, "stop": UntilClose()}, "with stop=... give the tolerance in that rule instead"),
])
@pytest.mark.parametrize("call", [run_lifelong, run_maxqinit])
def test_a_tol_out_of_range_or_where_it_does_not_apply_is_named(small, call, kwargs, words):
    with pytest.raises(LifelongError) as err:
        call(small, "best", runs=1, tasks=1, **kwargs)
    assert words in str(err.value)


def test_tol_is_refused_with_slips(small_world):
    with pytest.raises(LifelongError, match="not with slip 0.1"):
        run_lifelong(small_world(slip_prob=0.1), "best", runs=1, tasks=1, tol=1e-5)


def test_tol_is_recorded_when_given_and_refused_by_reproduce_with_the_policy_criterion(tmp_path):
    given = lifelong_result(distribution="best", runs=1, tasks=1, tol=1e-5)
    assert given["tol"] == 1e-5 and "tol" not in lifelong_result(distribution="best", runs=1, tasks=1)
    with pytest.raises(ExperimentError, match=r"tol .* needs devices=\('values',\)"):
        reproduce(tmp_path / "out", runs=1, tasks=1, tol=1e-5)  # the default devices are both criteria
    assert not (tmp_path / "out").exists()


def test_a_reproduce_set_made_with_tol_records_it(tmp_path, monkeypatch):
    import boolrl.experiments as experiments

    def figure2(*, slip, **kwargs):  # Figure 2 takes no tolerance; a stand-in keeps this test short
        return {"slip_prob": slip, "base_samples": [], "tasks": [
            {"task": "1", "expression": "A", "optimal": 0.5, "composed": 0.5, "optimal_mc": 0.5, "composed_mc": 0.5}]}

    monkeypatch.setattr(experiments, "zeroshot_result", figure2)
    summary = reproduce(tmp_path / "tol", runs=1, tasks=1, zeroshot_tasks=1, episodes=1, devices=("values",), jobs=1,
                        progress=False, tol=1e-5)
    settings = json.loads((tmp_path / "tol" / SETTINGS_FILE).read_text())
    assert settings == {"epsilon": 0.5, "alpha": 1.0, "seed": 0, "runs": 1, "tasks": 1, "tol": 1e-5}
    assert summary["tol"] == 1e-5


@pytest.mark.parametrize("args, words", [
    (["lifelong", "--tol", "0"], "argument --tol: the value must be a finite number in (0, 1), got 0.0"),
    (["reproduce", "--tol", "big"], "argument --tol: the value must be a real number, got 'big'"),
    (["lifelong", "--tol", "1e-5", "--solved-when", "policy"], "not with solved_when='policy'"),
    (["lifelong", "--tol", "1e-5", "--slip", "0.1"], "not with slip 0.1"),
    (["reproduce", "--tol", "1e-5"], "needs devices=('values',) (--solved-when values)"),
])
def test_bad_tol_on_the_command_line_exits_2_naming_it(args, words, capsys, tmp_path):
    try:
        status = main([*args, "--runs", "1", "--tasks", "1", "--quiet",
                       *(["--out", str(tmp_path / "out")] if args[0] == "reproduce" else [])])
    except SystemExit as stop:
        status = stop.code
    assert status == 2 and words in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------------------
# MaxQInit: ours and as published
# ---------------------------------------------------------------------------------------
def _maxqinit_starts(monkeypatch, small, **kwargs):
    recorder = Recorder(q_learning)
    monkeypatch.setattr(lifelong, "q_learning", recorder)
    runs = run_maxqinit(small, "sampled", runs=2, tasks=5, seed=1, **kwargs)
    inits = [np.asarray(init) for init, _, _ in recorder.calls]  # per task: (runs, S, A)
    learned = [result.q for _, _, result in recorder.calls]  # per task: (runs, S, A)
    return runs, inits, learned


def test_our_maxqinit_starts_from_zeros_then_the_max_of_every_earlier_table(monkeypatch, small):
    _, inits, learned = _maxqinit_starts(monkeypatch, small)
    assert not inits[0].any()
    for t in range(1, 5):
        assert np.array_equal(inits[t], np.max(np.stack(learned[:t]), axis=0))


@pytest.mark.parametrize("k, vmax", [(2, None), (3, 20.0)])
def test_published_maxqinit_is_optimistic_for_k_tasks_then_takes_the_max(monkeypatch, small, k, vmax):
    runs, inits, learned = _maxqinit_starts(monkeypatch, small, start="optimistic", optimistic_tasks=k, vmax=vmax)
    value = 1.0 if vmax is None else vmax  # default: r_MAX, the largest return a task pays
    for t in range(k):
        assert (inits[t] == value).all()
    for t in range(k, 5):
        assert np.array_equal(inits[t], np.max(np.stack(learned[:t]), axis=0))
    # learned from an optimistic start (α = 1, deterministic), a table stays above its task's Q*,
    # which is what makes the max an optimistic start; and every task is solved (values device)
    for t in range(5):
        for r, run in enumerate(runs):
            q_star = solve_q(small, run.tasks[t])
            if t < k:
                assert (learned[t][r] >= q_star - 1e-12).all()
            assert np.abs(learned[t][r] - q_star).max() <= 1e-3


def test_published_maxqinit_keeps_unvisited_state_actions_optimistic(monkeypatch, small):
    """A state-action no task updated keeps vmax in every table, and so in the max."""
    recorder = Recorder(q_learning)
    monkeypatch.setattr(lifelong, "q_learning", recorder)
    from boolrl.learning import Budget

    run_maxqinit(small, "sampled", runs=1, tasks=3, seed=0, start="optimistic", optimistic_tasks=2, vmax=5.0,
                 stop=Budget(samples=20))
    untouched = (recorder.calls[0][2].q[0] == 5.0) & (recorder.calls[1][2].q[0] == 5.0)
    assert untouched.any() and (~untouched).any()
    assert (np.asarray(recorder.calls[2][0])[0][untouched] == 5.0).all()


@pytest.mark.parametrize("kwargs, name", [
    ({"start": "optimistic", "optimistic_tasks": -1}, "optimistic_tasks"),
    ({"start": "optimistic", "optimistic_tasks": 2.0}, "optimistic_tasks"),
    ({"start": "optimistic", "vmax": 0.5}, "vmax"),  # below r_MAX: not optimistic
    ({"start": "optimistic", "vmax": float("inf")}, "vmax"),
    ({"start": "zeros", "vmax": 2.0}, "vmax"),
    ({"start": "max"}, "start"),
])
def test_bad_maxqinit_settings_are_named(small, kwargs, name):
    with pytest.raises(LifelongError, match=name):
        run_maxqinit(small, "best", runs=1, tasks=1, **kwargs)


def test_maxqinit_task_bound():
    # (1 - p)^m <= delta at the bound and not one task before it
    for delta, p in ((0.1, 0.5), (0.05, 1 / 7), (0.1, 2.0**-40)):
        m = maxqinit_task_bound(delta, p)
        assert (1 - p) ** m <= delta < (1 - p) ** (m - 1)
    assert maxqinit_task_bound(0.1, 2.0**-40) > 2 * 10**12  # D_sampled over 40 goals: never within a lifetime
    for delta, p, name in ((0.0, 0.5, "delta"), (1.0, 0.5, "delta"), (0.1, 0.0, "p_min"), (0.1, "half", "p_min")):
        with pytest.raises(LifelongError, match=name):
            maxqinit_task_bound(delta, p)


# ---------------------------------------------------------------------------------------
# Composition together with MaxQInit
# ---------------------------------------------------------------------------------------
def test_max_init_is_the_elementwise_max_over_the_library(small):
    from boolrl import SkillLibrary, solve_evf

    lib = SkillLibrary(small)
    init, known = max_init(lib)
    assert not init.any() and not known.any()
    tasks = [Task(np.array(b, dtype=bool)) for b in ([1, 0, 0, 0, 0, 0], [0, 1, 1, 0, 0, 0])]
    evfs = [solve_evf(small, t) for t in tasks]
    for t, e in zip(tasks, evfs):
        lib.add(t, e)
    init, known = max_init(lib)
    assert np.array_equal(init, np.maximum(evfs[0].values, evfs[1].values))
    assert known.tolist() == [True, True, True, False, False, False]


@pytest.mark.parametrize("distribution", ["sampled", "worst"])
def test_compose_with_max_start_composes_where_algorithm_1_does_and_learns_from_the_max(monkeypatch, small,
                                                                                        distribution):
    recorder = Recorder(goql)
    monkeypatch.setattr(lifelong, "goql", recorder)
    runs = run_lifelong(small, distribution, runs=2, tasks=9, seed=5, start="max")
    calls = recorder.calls
    monkeypatch.setattr(lifelong, "goql", goql)
    plain = run_lifelong(small, distribution, runs=2, tasks=9, seed=5)
    for run, base in zip(runs, plain):
        assert run.learned == base.learned and run.expressions == base.expressions
        assert [d.learn for d in plan_lifelong(run.tasks)] == run.learned
        # composed tasks are optimal, learned ones too (values device)
        assert np.allclose(run.returns, run.optimal, atol=1e-9, rtol=0)
    # wave k learns each run's k-th lesson; its start is the max over the EVFs learned before it
    learned_evfs = [[] for _ in runs]
    lessons = [[t for t, l in enumerate(run.learned) if l] for run in runs]
    for k, (init, known, result) in enumerate(calls):
        in_wave = [r for r in range(len(runs)) if len(lessons[r]) > k]
        if k == 0:
            assert init is None and known is None  # the max over an empty library: zeros
        for i, r in enumerate(in_wave):
            if k > 0:
                expect = np.max(np.stack([e.values for e in learned_evfs[r]]), axis=0)
                assert np.array_equal(np.asarray(init)[i], expect)
                covered = np.any([runs[r].tasks[t].bits for t in lessons[r][:k]], axis=0)
                assert np.array_equal(np.asarray(known)[i], covered)
            learned_evfs[r].append(result.evfs[i])
    assert sum(run.samples != base.samples for run, base in zip(runs, plain))  # the start changes the cost


def test_few_shot_and_another_start_conflict(small):
    with pytest.raises(LifelongError, match="few_shot"):
        run_lifelong(small, "best", runs=1, tasks=1, few_shot=True, start="max")


def test_the_books_epsilon_1_data_is_what_the_code_computes():
    """book/_data/reproduce-epsilon-1 holds Figure 3 at 25 x 50 with ε = 1; runs 0 and 1 of
    D_worst and of MaxQInit on D_sampled must come out the same today (values device)."""
    import csv
    from pathlib import Path

    data = Path(__file__).resolve().parents[1] / "book" / "_data" / "reproduce-epsilon-1"
    assert json.loads((data / SETTINGS_FILE).read_text())["epsilon"] == 1.0
    rows = list(csv.DictReader(open(data / "figure3_values.csv")))
    for label, dist, agent in (("D_worst", "worst", "compose"), ("MaxQInit", "sampled", "maxqinit")):
        fresh = lifelong_result(distribution=dist, agent=agent, runs=2, tasks=50, epsilon=1.0)
        for r, run in enumerate(fresh["runs"]):
            stored = [int(x["samples"]) for x in rows if x["series"] == label and int(x["run"]) == r]
            assert stored == run["samples"], f"{label} run {r}: rerun python -m boolrl reproduce --epsilon 1"


def test_the_optimistic_start_is_the_constant_r_max_of_the_world(small):
    """``start="optimistic"`` is ``start=r_MAX``: 1 in the paper's convention, 2 in the authors'."""
    kw = dict(runs=2, tasks=5, seed=3, epsilon=1.0)
    named = run_lifelong(small, "sampled", start="optimistic", **kw)
    assert [r.to_json() for r in named] == [r.to_json() for r in run_lifelong(small, "sampled", start=1.0, **kw)]
    assert [r.to_json() for r in named] != [r.to_json() for r in run_lifelong(small, "sampled", **kw)]
    with pytest.raises(LifelongError, match="few_shot"):
        run_lifelong(small, "best", runs=1, tasks=1, few_shot=True, start="optimistic")


def test_lifelong_runs_in_the_authors_convention_and_says_so(capsys):
    from boolrl.conventions import four_rooms_in

    result = lifelong_result(runs=1, tasks=2, epsilon=1.0, convention="authors", progress=False)
    (run,) = run_lifelong(four_rooms_in("authors"), "sampled", runs=1, tasks=2, seed=0, epsilon=1.0)
    assert result["convention"] == "authors" and result["runs"][0]["samples"] == run.samples
    assert "convention" not in lifelong_result(runs=1, tasks=1, progress=False)
    with pytest.raises(ExperimentError, match="convention must be one of 'paper', 'authors', got 'theirs'"):
        lifelong_result(runs=1, tasks=1, convention="theirs")
    assert main(["lifelong", "--convention", "authors", "--runs", "1", "--tasks", "2", "--epsilon", "1", "--json",
                 "--quiet"]) == 0
    assert json.loads(capsys.readouterr().out)["convention"] == "authors"
