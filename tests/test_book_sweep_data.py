"""The sweeps the book reads (book/_data/sweep/: the verdict map of chapter 6, and the variants the ledger and
chapters 6 and 7 set beside it) are whole and are what the code computes."""

from pathlib import Path

import numpy as np
import pytest

from boolrl import sweep

DATA = Path(__file__).resolve().parents[1] / "book" / "_data" / "sweep"

#: The verdict's series: D_worst and the two baselines (a sweep may hold more).
VERDICT = ("D_worst", "MaxQInit", "MaxQInit on D_worst")

#: Each committed sweep of the verdict map: its grid, its lifetimes, and one job (setting, series) rerun here, chosen cheap.
SWEEPS = {
    "values25": ({"epsilon": (0.1, 0.25, 0.5, 0.75, 1.0), "solved_when": ("values",), "slip": (0.0,), "tasks": (50,)},
                 25, (sweep.Setting(1.0, "values", 0.0, 50), "D_worst")),
    "policy25": ({"epsilon": (0.1, 0.25, 0.5, 0.75, 1.0), "solved_when": ("policy",), "slip": (0.0,), "tasks": (50,)},
                 25, (sweep.Setting(0.75, "policy", 0.0, 50), "MaxQInit")),
    "tasks100": ({"epsilon": (0.1, 0.25, 0.5, 0.75, 1.0), "solved_when": ("values", "policy"), "slip": (0.0,),
                  "tasks": (100,)}, 5, (sweep.Setting(1.0, "policy", 0.0, 100), "D_worst")),
    "slip01-all": ({"epsilon": (0.1, 0.25, 0.5, 0.75, 1.0), "solved_when": ("values",), "slip": (0.1,), "tasks": (50,)},
                   5, (sweep.Setting(1.0, "values", 0.1, 50), "MaxQInit")),
}


#: The sweeps that vary the baseline, the start or the convention on the verdict map's lifetimes: grid, lifetimes,
#: convention, series, and one cheap job rerun here.
BOTH = ("values", "policy")
VARIANTS = {
    "published25": ({"epsilon": (0.1, 0.25, 0.5, 0.75, 1.0), "solved_when": BOTH, "slip": (0.0,), "tasks": (50,)}, 25,
                    "paper", ("MaxQInit (published)", "MaxQInit (published) on D_worst"),
                    (sweep.Setting(1.0, "policy", 0.0, 50), "MaxQInit (published)")),
    "starts10": ({"epsilon": (0.5, 1.0), "solved_when": BOTH, "slip": (0.0,), "tasks": (50,)}, 10, "paper",
                 ("D_worst, MaxQInit start", "D_sampled, MaxQInit start", "D_worst, optimistic start"),
                 (sweep.Setting(1.0, "policy", 0.0, 50), "D_sampled, MaxQInit start")),
    "authors25": ({"epsilon": (0.1, 0.25, 0.5, 0.75, 1.0), "solved_when": BOTH, "slip": (0.0,), "tasks": (50,)}, 25,
                  "authors", ("D_worst", "D_sampled", "D_best", "MaxQInit", "MaxQInit on D_worst"),
                  (sweep.Setting(1.0, "policy", 0.0, 50), "MaxQInit on D_worst")),
}


def test_every_committed_sweep_is_one_the_book_reads():
    assert sorted(p.name for p in DATA.iterdir() if p.is_dir()) == sorted([*SWEEPS, *VARIANTS])


@pytest.mark.parametrize("name", VARIANTS)
def test_a_variant_sweep_is_finished_with_its_plan_and_is_what_the_code_computes_today(name):
    grid, runs, convention, series, (setting, rerun) = VARIANTS[name]
    result = sweep.read_sweep(DATA / name)
    assert {key: getattr(result.plan, key) for key in grid} == grid
    assert (result.plan.runs, result.plan.convention, result.plan.series, result.plan.seed) == (runs, convention,
                                                                                                  series, 0)
    fresh = sweep.run_job(sweep.Job(setting, rerun, 0, 0, result.plan.tol, convention))
    assert list(fresh.samples) == result.samples[setting, rerun][0].tolist(), \
        f"rerun the command in book/_data/sweep/{name}/sweep.json's plan"


def test_the_variant_sweeps_share_the_verdict_maps_lifetimes():
    # the ledger and chapters 6 and 7 set the variants beside values25/policy25 lifetime by lifetime: the same
    # tasks (seed 0), so Algorithm 1's decisions with a MaxQInit start are those from zeros, task by task
    ours = {criterion: sweep.read_sweep(DATA / f"{criterion}25") for criterion in BOTH}
    starts = sweep.read_sweep(DATA / "starts10")
    from boolrl.lifelong import make_distribution, plan_lifelong, seed_sequence

    planned = np.array([[d.learn for d in plan_lifelong(make_distribution(   # Algorithm 1's D_sampled decisions in
        "sampled", 40, seed_sequence(sweep.lifetime_seed(0, r), 0, 0)).take(50))]  # the sweep's lifetime r
        for r in range(starts.plan.runs)])
    for setting in starts.plan.settings():
        assert (starts.learned[setting, "D_worst, MaxQInit start"]
                == ours[setting.solved_when].learned[setting, "D_worst"][:starts.plan.runs]).all()
        assert (starts.learned[setting, "D_sampled, MaxQInit start"] == planned).all()
    # MaxQInit's variants learn every task; the published one meets D_worst's tasks on D_worst
    published = sweep.read_sweep(DATA / "published25")
    assert all(published.learned[key].all() for key in published.learned)


@pytest.mark.parametrize("name", SWEEPS)
def test_a_committed_sweep_is_finished_with_the_plan_chapter_6_describes(name):
    grid, runs, _ = SWEEPS[name]
    result = sweep.read_sweep(DATA / name)  # checks every row against the plan
    assert {key: getattr(result.plan, key) for key in grid} == grid
    assert result.plan.runs == runs and set(VERDICT) <= set(result.plan.series)
    assert sweep.report(DATA / name).count("\n") == 2 + 2 * len(result.plan.settings())  # header + 2 rows a setting


@pytest.mark.parametrize("name", SWEEPS)
def test_a_committed_sweeps_lifetime_is_what_the_code_computes_today(name):
    _, _, (setting, series) = SWEEPS[name]
    result = sweep.read_sweep(DATA / name)
    fresh = sweep.run_job(sweep.Job(setting, series, 0, result.plan.seed))
    assert list(fresh.samples) == result.samples[setting, series][0].tolist(), \
        f"rerun the command in book/_data/sweep/{name}/sweep.json's plan"
    assert list(fresh.learned) == result.learned[setting, series][0].tolist()


def test_the_sweeps_agree_with_chapter_6s_25_lifetimes_and_slips_make_the_criteria_one():
    # chapter 6 says so: at ε 0.5 and 1 every series' mean total in a sweep lies within one standard
    # deviation of the reproduce sets' (other seeds, so other lifetimes); with slips the criteria are one rule
    from boolrl.experiments import read_lifelong_csv

    results = [sweep.read_sweep(DATA / name) for name in SWEEPS]
    for epsilon, folder in ((0.5, "reproduce"), (1.0, "reproduce-epsilon-1")):
        for criterion in ("values", "policy"):
            sets = read_lifelong_csv(DATA.parent / folder / f"figure3_{criterion}.csv")
            setting = sweep.Setting(epsilon, criterion, 0.0, 50)
            (result,) = [r for r in results if setting in r.plan.settings()]
            for name in result.plan.series:
                theirs = sets[name]["samples"].sum(axis=1)
                assert abs(result.samples[setting, name].sum(axis=1).mean() - theirs.mean()) < theirs.std(), (setting, name)
    # with slips default_stop gives both criteria one rule, so the sweeps with slips run the values criterion only
    from boolrl import FourRooms
    from boolrl.lifelong import default_stop

    slippery = FourRooms(slip_prob=0.1)
    assert default_stop(slippery, "policy") == default_stop(slippery, "values")
    assert all(s.solved_when == "values" for r in results for s in r.plan.settings() if s.slip > 0)
