"""The verdict-map sweep (boolrl.sweep, ``python -m boolrl sweep``): engines, resuming, flags, the table."""

import csv
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from boolrl import sweep as sw
from boolrl.cli import main
from boolrl.errors import ExperimentError, OutputError
from boolrl.lifelong import run_lifelong, run_maxqinit
from boolrl.outputs import MANIFEST, check_out_dir
from boolrl.plotting import crossover_task, verdict_map, verdict_markdown
from boolrl.world import FourRooms

#: The tiny grid of the engine and resume tests: 2 ε × 1 device × 1 slip, 3 tasks, 2 lifetimes, every series.
TINY = dict(epsilon=[0.5, 1.0], solved_when=["values"], slip=[0.0], tasks=[3], runs=2)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The tiny grid run in this process, one job after the other: the files every engine must give."""
    out = tmp_path_factory.mktemp("reference") / "sweep"
    summary = sw.sweep(out, sw.make_plan(**TINY), progress=False)
    assert summary["ran"] == summary["jobs"] == 2 * 5 * 2 and summary["done_before"] == 0
    return out


def _status(argv: list[str]) -> int:
    """``main``'s exit status, argparse's refusals (SystemExit) included."""
    try:
        return main(argv)
    except SystemExit as exit_:
        return exit_.code


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_a_finished_sweep_is_one_set_whose_rows_are_the_library_agents_own(reference):
    assert sorted(_files(reference)) == sorted([MANIFEST, "sweep.csv", "sweep.json"])
    assert json.loads((reference / MANIFEST).read_text())["files"] == ["sweep.csv", "sweep.json"]
    result = sw.read_sweep(reference)
    plan = result.plan
    assert plan.epsilon == (0.5, 1.0) and plan.series == sw.FIGURE3_SERIES  # the default series
    # one lifetime, straight from the library with the lifetime's seed: the sweep's rows are its numbers
    setting = sw.Setting(1.0, "values", 0.0, 3)
    for name, agent, dist in (("D_worst", run_lifelong, "worst"), ("MaxQInit on D_worst", run_maxqinit, "worst")):
        (run,) = agent(FourRooms(), dist, runs=1, tasks=3, seed=sw.lifetime_seed(0, 1), epsilon=1.0, progress=False)
        assert result.samples[setting, name][1].tolist() == run.samples
        assert result.learned[setting, name][1].tolist() == run.learned
    # D_worst's first tasks are single-goal tasks none of which composes: all learned, at a cost
    assert result.learned[setting, "D_worst"].all() and (result.samples[setting, "D_worst"] > 0).all()
    with open(reference / "sweep.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * 5 * 2 * 3


def test_dask_local_cluster_gives_the_local_files_byte_for_byte(reference, tmp_path):
    distributed = pytest.importorskip("distributed")
    plan = sw.make_plan(**TINY)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with sw.dask_executor(cluster.scheduler_address) as executor:
            summary = sw.sweep(tmp_path / "dask", plan, executor=executor, progress=False)
    assert summary["ran"] == 20
    assert _files(tmp_path / "dask") == _files(reference)


def test_an_interrupted_sweep_resumes_with_only_the_missing_jobs(reference, tmp_path, monkeypatch):
    out, plan = tmp_path / "resumed", sw.make_plan(**TINY)
    real, calls = sw.run_job, []

    def interrupted_after_seven(job):
        if len(calls) == 7:
            raise KeyboardInterrupt  # Ctrl-C during the eighth job
        calls.append(job)
        return real(job)

    monkeypatch.setattr(sw, "run_job", interrupted_after_seven)
    with pytest.raises(KeyboardInterrupt):
        sw.sweep(out, plan, progress=False)
    # the folder is a boolrl set, not finished, with the seven jobs that ended
    assert check_out_dir(out) == out.absolute()
    assert json.loads((out / "sweep.json").read_text())["complete"] is False
    assert sorted(p.name for p in (out / "jobs").iterdir()) == sorted(j.file_name for j in calls)
    with pytest.raises(ExperimentError, match=r"not finished \(7 of 20 jobs done\)"):
        sw.read_sweep(out)

    ran = []
    monkeypatch.setattr(sw, "run_job", lambda job: ran.append(job) or real(job))
    summary = sw.sweep(out, plan, progress=False)
    assert (summary["done_before"], summary["ran"]) == (7, 13)
    assert set(ran).isdisjoint(calls) and len(set(ran) | set(calls)) == 20
    assert _files(out) == _files(reference)
    # a finished sweep run again does nothing
    assert sw.sweep(out, plan, progress=False)["ran"] == 0 and len(ran) == 13


def test_a_rerun_with_other_flags_is_refused_and_changes_nothing(reference, capsys):
    before = _files(reference)
    with pytest.raises(ExperimentError, match=r"started with --epsilon 0.5 1 --runs 2, not --epsilon 0.5 --runs 3"):
        sw.sweep(reference, sw.make_plan(**{**TINY, "epsilon": [0.5], "runs": 3}), progress=False)
    assert main(["sweep", "--out", str(reference), "--slip", "0.1", "--quiet"]) == 2
    assert "started with --slip 0, not --slip 0.1" in capsys.readouterr().err
    assert _files(reference) == before


def test_flags_not_given_are_the_folders_and_report_prints_the_verdict_table(reference, capsys):
    assert main(["sweep", "--out", str(reference), "--json", "--quiet"]) == 0  # resumes: nothing left to do
    assert json.loads(capsys.readouterr().out)["ran"] == 0
    assert main(["sweep", "--out", str(reference), "--report"]) == 0
    table = capsys.readouterr().out.splitlines()
    result = sw.read_sweep(reference)
    assert table[0].startswith("| setting | baseline | D_worst samples |") and len(table) == 2 + 2 * 2
    for line, row in zip(table[2:], result.verdict()):
        assert line.startswith(f"| ε {row['epsilon']:g}, values, slip 0, 3 tasks | {row['baseline']} | ")
        assert f"{row['reference_mean']:,.0f} ± " in line and f"{row['baseline_mean']:,.0f} ± " in line
    totals = {(t["epsilon"], t["series"]): t["samples_mean"] for t in result.totals()}
    assert totals[1.0, "D_worst"] == result.samples[sw.Setting(1.0, "values", 0.0, 3), "D_worst"].sum(1).mean()


def test_a_job_does_not_depend_on_the_plan_or_on_local_processes(reference, tmp_path, capsys):
    """Two worker processes, a plan of one series: the same rows as in the tiny grid (same lifetime seeds)."""
    out = tmp_path / "one"
    assert main(["sweep", "--out", str(out), "--epsilon", "1", "--tasks", "3", "--runs", "2", "--series", "D_worst",
                 "--jobs", "2", "--quiet", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["ran"] == 2
    key = (sw.Setting(1.0, "values", 0.0, 3), "D_worst")
    assert np.array_equal(sw.read_sweep(out).samples[key], sw.read_sweep(reference).samples[key])


@pytest.mark.parametrize("args, words", [
    (["--epsilon", "1.5"], "argument --epsilon: the value must be a probability in [0, 1], got 1.5"),
    (["--slip", "1"], "argument --slip: the value must be a probability in [0, 1), got 1.0"),
    (["--tasks", "0"], "argument --tasks: the value must be an integer in [1, 2000], got 0"),
    (["--runs", "x"], "argument --runs: the value must be an integer in [1, 1000], got 'x'"),
    (["--solved-when", "soon"], "invalid choice: 'soon'"),
    (["--series", "D_median"], "invalid choice: 'D_median'"),
    (["--jobs", "2", "--scheduler", "tcp://127.0.0.1:8786"], "not allowed with argument --jobs"),
    (["--epsilon", "0.5", "0.5"], "epsilon lists 0.5 twice"),
    (["--scheduler", "localhost"], "scheduler must be a Dask scheduler address such as tcp://HOST:PORT, got 'localhost'"),
    (["--report"], "holds no sweep"),
    (["--report", "--jobs", "2"], "--report computes nothing: it takes no --jobs or --scheduler"),
])
def test_bad_flags_are_named(args, words, tmp_path, capsys):
    assert _status(["sweep", "--out", str(tmp_path / "new"), "--quiet", *args]) == 2
    assert words in capsys.readouterr().err
    assert not (tmp_path / "new").exists()


def test_bad_plans_and_folders_are_named(tmp_path):
    for kwargs, words in [({"runs": 0}, "runs must be an integer >= 1, got 0"),
                          ({"tasks": []}, "tasks needs at least one value"),
                          ({"epsilon": 0.5}, "epsilon must be a list of values, got 0.5"),
                          ({"series": ["D_worst", "nope"]}, "unknown series 'nope'; known: D_best"),
                          ({"seed": -1}, "seed must be a non-negative integer, got -1"),
                          ({"solved_when": ["values", True]}, "each of solved_when must be one of 'values', 'policy'")]:
        with pytest.raises(ExperimentError, match=None) as err:
            sw.make_plan(**{**TINY, **kwargs})
        assert words in str(err.value)
    # another command's set, and a job file that is not its job's, are refused by name
    other = tmp_path / "other"
    other.mkdir()
    (other / MANIFEST).write_text('{"files": []}\n')
    with pytest.raises(ExperimentError, match="another command's result set, not a sweep"):
        sw.sweep(other, sw.make_plan(**TINY), progress=False)
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match="holds files boolrl did not write"):
        sw.resolve_plan(foreign)


def test_a_tampered_job_file_is_named(tmp_path):
    plan = sw.make_plan(**{**TINY, "epsilon": [1.0], "series": ["D_worst"], "runs": 1})
    out = tmp_path / "s"
    sw._write_started(out, plan)
    (job,) = plan.jobs()
    (out / "jobs" / job.file_name).write_text(json.dumps({"job": {**job.to_json(), "lifetime": 5},
                                                          "samples": [1, 2, 3], "learned": [True] * 3}))
    with pytest.raises(ExperimentError, match="not the result of the job its name says"):
        sw.sweep(out, plan, progress=False)


def test_without_dask_the_scheduler_flag_says_what_to_install(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed now raises ImportError
    assert main(["sweep", "--out", str(tmp_path / "s"), "--scheduler", "tcp://127.0.0.1:8786", "--quiet"]) == 2
    assert "needs the packages dask and distributed: pip install 'boolrl[sweep]'" in capsys.readouterr().err


# ----------------------------------------------------------------------------- the values criterion's tolerance
def test_a_tolerance_is_recorded_in_the_plan_and_job_files_and_a_default_plan_reads_as_before(tmp_path, capsys):
    plan = sw.make_plan(epsilon=[1.0], tasks=[2], runs=1, series=["D_worst"], tol=0.9)
    assert plan.to_json()["tol"] == 0.9 and "tol" not in sw.make_plan(**TINY).to_json()
    out = tmp_path / "loose"
    assert main(["sweep", "--out", str(out), "--epsilon", "1", "--tasks", "2", "--runs", "1", "--series", "D_worst",
                 "--tol", "0.9", "--quiet", "--json"]) == 0
    capsys.readouterr()
    result = sw.read_sweep(out)
    assert result.plan == plan and json.loads((out / "sweep.json").read_text())["plan"]["tol"] == 0.9
    # the rows are the library's own at that tolerance, and a loose one stops learning earlier
    (run,) = run_lifelong(FourRooms(), "worst", runs=1, tasks=2, seed=sw.lifetime_seed(0, 0), epsilon=1.0, tol=0.9)
    (default,) = run_lifelong(FourRooms(), "worst", runs=1, tasks=2, seed=sw.lifetime_seed(0, 0), epsilon=1.0)
    setting = sw.Setting(1.0, "values", 0.0, 2)
    assert result.samples[setting, "D_worst"][0].tolist() == run.samples and run.samples < default.samples
    (job,) = plan.jobs()
    assert job.to_json()["tol"] == 0.9 and "tol" not in sw.make_plan(**TINY).jobs()[0].to_json()
    # a rerun with another tolerance is refused by name; without the flag it is the folder's
    assert _status(["sweep", "--out", str(out), "--tol", "1e-5", "--quiet"]) == 2
    assert "started with --tol 0.9, not --tol 1e-05" in capsys.readouterr().err
    assert sw.resolve_plan(out).tol == 0.9


@pytest.mark.parametrize("args, words", [
    (["--tol", "0"], "argument --tol: the value must be a finite number in (0, 1), got 0.0"),
    (["--tol", "1e-5", "--slip", "0", "0.1"], "tol 1e-05 (--tol, the values criterion's tolerance) applies only when "
                                             "every setting is --solved-when values at --slip 0"),
    (["--tol", "1e-5", "--solved-when", "policy"], "applies only when every setting is --solved-when values"),
])
def test_a_bad_tolerance_is_named(args, words, tmp_path, capsys):
    assert _status(["sweep", "--out", str(tmp_path / "new"), "--quiet", *args]) == 2
    assert words in capsys.readouterr().err
    assert not (tmp_path / "new").exists()


# ----------------------------------------------------------------------------- jobs that coincide
#: Both devices at a slip: one stopping rule (the greedy policy's exact return), so one run per lifetime.
SLIPPED = dict(epsilon=[1.0], solved_when=["values", "policy"], slip=[0.1], tasks=[1], runs=2, series=["D_best"])


def test_with_slips_both_devices_run_once_and_write_the_files_of_running_both(tmp_path, monkeypatch):
    plan, real = sw.make_plan(**SLIPPED), sw.run_job
    policy_job = next(j for j in plan.jobs() if j.setting.solved_when == "policy")
    assert sw.computed_as(policy_job).setting.solved_when == "values"
    deterministic = sw.Job(sw.Setting(1.0, "policy", 0.0, 1), "D_best", 0, 0)
    assert sw.computed_as(deterministic) is deterministic  # without slips the devices differ
    ran = []
    monkeypatch.setattr(sw, "run_job", lambda job: ran.append(job) or real(job))
    summary = sw.sweep(tmp_path / "shared", plan, progress=False)
    assert (summary["ran"], summary["shared"], len(ran)) == (4, 2, 2)
    assert {j.setting.solved_when for j in ran} == {"values"}
    # the same files as a sweep that runs every job (today's behaviour before the sharing)
    every = []
    monkeypatch.setattr(sw, "computed_as", lambda job: job)
    monkeypatch.setattr(sw, "run_job", lambda job: every.append(job) or real(job))
    assert sw.sweep(tmp_path / "every", plan, progress=False)["shared"] == 0 and len(every) == 4
    assert _files(tmp_path / "shared") == _files(tmp_path / "every")


def test_a_shared_result_is_taken_from_the_job_files_when_resuming(tmp_path, monkeypatch):
    """Interrupted between the two devices' files: the resumed sweep copies, it does not run again."""
    plan = sw.make_plan(**{**SLIPPED, "runs": 1})
    values_job, policy_job = sorted(plan.jobs(), key=lambda j: j.setting.solved_when != "values")
    out = tmp_path / "s"
    sw._write_started(out, plan)
    result = sw.run_job(values_job)
    sw._write_job(out, out, values_job, result)
    monkeypatch.setattr(sw, "run_job", lambda job: pytest.fail(f"ran {job}"))
    summary = sw.sweep(out, plan, progress=False)
    assert (summary["done_before"], summary["ran"], summary["shared"]) == (1, 1, 1)
    finished = sw.read_sweep(out)
    assert [finished.samples[policy_job.setting, "D_best"][0].tolist()] == [list(result.samples)]


def test_series_file_names_are_distinct():
    assert len({sw._slug(name) for name in sw.SERIES}) == len(sw.SERIES)


# ----------------------------------------------------------------------------- the verdict map
def test_crossover_is_where_the_reference_stays_at_or_below_to_the_end():
    # reference pays 30 then 0; baseline pays 10 per task: cumulative 30,30,30,30 against 10,20,30,40
    ref, base = np.array([[30, 0, 0, 0]]), np.array([[10, 10, 10, 10]])
    assert crossover_task(ref, base) == 2
    assert crossover_task(base, ref) is None  # the baseline ends above: never
    assert crossover_task(np.array([[1, 1]]), np.array([[2, 2]])) == 0  # never behind
    # behind, ahead, behind again at the end: never; ahead again at the end: the last crossing
    assert crossover_task(np.array([[5, 0, 9]]), np.array([[1, 5, 1]])) is None
    assert crossover_task(np.array([[5, 0, 9, 0]]), np.array([[1, 5, 1, 9]])) == 3
    # means over lifetimes, not lifetime by lifetime
    assert crossover_task(np.array([[20, 0], [0, 0]]), np.array([[6, 6], [6, 6]])) == 1


def test_verdict_map_draws_each_setting_and_marks_the_crossovers(reference):
    result = sw.read_sweep(reference)
    fig = verdict_map(result.panels(), baselines=["MaxQInit", "MaxQInit on D_worst"])
    assert len([ax for ax in fig.axes if ax.get_visible()]) == 2
    assert list(fig.crossovers) == [s.title for s in result.plan.settings()]
    rows = result.verdict()
    assert [fig.crossovers[sw.Setting(r["epsilon"], "values", 0.0, 3).title][r["baseline"]] for r in rows] == \
        [r["crossover"] for r in rows]
    ax = fig.axes[0]
    ref = np.cumsum(result.samples[result.plan.settings()[0], "D_worst"], axis=1).mean(0)
    assert np.allclose(ax.containers[0].lines[0].get_ydata(), ref)  # the first curve is D_worst's mean
    assert "never" in verdict_markdown([{**rows[0], "setting": "s", "crossover": None}])


def test_no_scheduler_at_the_address_is_named():
    pytest.importorskip("distributed")
    with pytest.raises(ExperimentError, match=r"scheduler tcp://127.0.0.1:9: no Dask scheduler answered there"):
        with sw.dask_executor("tcp://127.0.0.1:9", timeout=1):
            pass


def test_a_finished_sweep_with_a_bad_row_is_named_by_line(reference, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(reference, copy)
    lines = (copy / "sweep.csv").read_text().splitlines()
    for line, words in [(lines[1].replace(",D_worst,", ",D_median,"), "line 2: a setting, series or run the plan"),
                        (lines[1].rsplit(",", 1)[0] + ",-5", "line 2: samples must be a non-negative integer, got '-5'"),
                        (lines[1].replace(",0,1,", ",7,1,"), "line 2: task 7 is beyond the lifetime's 3 tasks"),
                        (lines[2], "line 3: D_worst, ε 0.5, values, slip 0, 3 tasks, lifetime 0, task 1 appears twice")]:
        (copy / "sweep.csv").write_text("\n".join([lines[0], line, *lines[2:]]) + "\n")
        with pytest.raises(ExperimentError, match=None) as err:
            sw.read_sweep(copy)
        assert words in str(err.value)


# ----------------------------------------------------------------------------- the authors' convention
def test_the_authors_convention_is_recorded_and_its_rows_are_the_library_agents_in_that_world(tmp_path, capsys):
    series = ["D_worst", "MaxQInit on D_worst"]
    plan = sw.make_plan(epsilon=[1.0], tasks=[2], runs=1, series=series, convention="authors")
    assert plan.to_json()["convention"] == "authors" and "convention" not in sw.make_plan(**TINY).to_json()
    out = tmp_path / "authors"
    assert main(["sweep", "--out", str(out), "--epsilon", "1", "--tasks", "2", "--runs", "1", "--series", *series,
                 "--convention", "authors", "--quiet", "--json"]) == 0
    capsys.readouterr()
    result = sw.read_sweep(out)
    assert result.plan == plan and json.loads((out / "sweep.json").read_text())["plan"]["convention"] == "authors"
    world = sw.sweep_world(0.0, "authors")
    assert (world.gamma, world.model.rewards.step, world.model.rewards.desired) == (1.0, -0.1, 2.0)
    setting = sw.Setting(1.0, "values", 0.0, 2)
    for name, agent in zip(series, (run_lifelong, run_maxqinit)):
        (run,) = agent(world, "worst", runs=1, tasks=2, seed=sw.lifetime_seed(0, 0), epsilon=1.0, progress=False)
        assert result.samples[setting, name][0].tolist() == run.samples
    # the world is the authors': GOQL must learn every goal's walking costs there, so D_worst pays more
    (paper,) = run_lifelong(FourRooms(), "worst", runs=1, tasks=2, seed=sw.lifetime_seed(0, 0), epsilon=1.0)
    assert result.samples[setting, "D_worst"][0].sum() > sum(paper.samples)
    assert all(job.to_json()["convention"] == "authors" for job in plan.jobs())
    assert "convention" not in sw.make_plan(**TINY).jobs()[0].to_json()
    # a rerun in the other convention is refused by name; without the flag it is the folder's
    assert _status(["sweep", "--out", str(out), "--convention", "paper", "--quiet"]) == 2
    assert "started with --convention authors, not --convention paper" in capsys.readouterr().err
    assert sw.resolve_plan(out).convention == "authors"


def test_a_bad_convention_is_named(tmp_path, capsys):
    with pytest.raises(ExperimentError, match="convention must be one of 'paper', 'authors', got 'ours'"):
        sw.make_plan(convention="ours")
    assert _status(["sweep", "--out", str(tmp_path / "new"), "--convention", "ours", "--quiet"]) == 2
    assert "argument --convention: invalid choice: 'ours'" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()


@pytest.mark.parametrize("name, agent, distribution, options", [
    ("MaxQInit (published)", run_maxqinit, "sampled", {"start": "optimistic"}),
    ("MaxQInit (published) on D_worst", run_maxqinit, "worst", {"start": "optimistic"}),
    ("D_worst, MaxQInit start", run_lifelong, "worst", {"start": "max"}),
    ("D_sampled, MaxQInit start", run_lifelong, "sampled", {"start": "max"}),
    ("D_worst, optimistic start", run_lifelong, "worst", {"start": 1.0}),  # r_MAX of the paper's convention
])
def test_each_variant_series_is_its_agent_with_its_option(small, name, agent, distribution, options, monkeypatch):
    """A job of the series gives the agent's own numbers with that option, and differs from the plain agent's
    (so the option reaches it). Run on the small world of tests/conftest.py to stay fast."""
    monkeypatch.setattr(sw, "sweep_world", lambda slip, convention="paper": small)
    job = sw.Job(sw.Setting(1.0, "values", 0.0, 6), name, 0, 0)
    result = sw.run_job(job)
    kw = dict(runs=1, tasks=6, seed=sw.lifetime_seed(0, 0), epsilon=1.0, progress=False)
    (run,) = agent(small, distribution, **options, **kw)
    (plain,) = agent(small, distribution, **kw)
    assert list(result.samples) == run.samples != plain.samples
    assert list(result.learned) == run.learned
