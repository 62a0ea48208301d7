"""The paper's experiments, run headless: JSON results, CSV tables and PNG figures.

``python -m boolrl lifelong | zeroshot | reproduce`` are thin wrappers over these
functions (see :mod:`boolrl.cli`); a notebook can call them too.

* :func:`lifelong_result` — Algorithm 1 (or the MaxQInit baseline) over a distribution.
* :func:`zeroshot_result` — Figure 2: composed vs optimal returns after the base tasks.
* :func:`reproduce` — both figures at the paper's scale (25 runs × 50 tasks, three
  distributions and the baseline, which also meets D_worst's tasks; 50 zero-shot tasks
  at slips 0, 0.1, 0.2, 0.3).
"""

from __future__ import annotations

import csv
import time
from pathlib import Path
from typing import Any

import numpy as np

from .lifelong import run_lifelong, run_maxqinit, zeroshot_experiment
from .outputs import check_out_dir, output_set
from .world import FourRooms

__all__ = ["lifelong_result", "zeroshot_result", "reproduce", "summarise_lifelong", "FIGURE2_SLIPS"]

#: Slip probabilities of Figure 2 (the paper's is 0; the others go beyond it).
FIGURE2_SLIPS = (0.0, 0.1, 0.2, 0.3)


def lifelong_result(*, distribution: str = "sampled", runs: int = 25, tasks: int = 50, agent: str = "compose",
                    slip: float = 0.0, few_shot: bool = False, seed: int = 0, progress: bool | None = None) -> dict:
    """Run lifelong agents and return the JSON-ready result.

    Returns ``{"distribution", "agent", "slip_prob", "few_shot", "seed",
    "runs": [{"learned", "samples", "expressions", "returns", "optimal"}, ...]}``.
    """
    env = FourRooms(slip_prob=slip)
    if agent in ("compose", "mask"):
        out = run_lifelong(env, distribution, runs=runs, tasks=tasks, seed=seed, few_shot=few_shot,
                           test="sop" if agent == "compose" else "coverage", progress=progress)
    elif agent == "maxqinit":
        if few_shot:
            raise ValueError("--few-shot applies to the compose and mask agents only")
        out = run_maxqinit(env, distribution, runs=runs, tasks=tasks, seed=seed, progress=progress)
    else:
        raise ValueError(f"agent must be 'compose', 'mask' or 'maxqinit', got {agent!r}")
    return {"distribution": distribution, "agent": agent, "slip_prob": env.slip_prob, "few_shot": few_shot,
            "seed": seed, "runs": [r.to_json() for r in out]}


def summarise_lifelong(result: dict) -> dict:
    """Tasks learned and samples per lifetime: mean and standard deviation over runs."""
    learned = np.array([sum(r["learned"]) for r in result["runs"]], dtype=float)
    total = np.array([sum(r["samples"]) for r in result["runs"]], dtype=float)
    return {"learned_mean": float(learned.mean()), "learned_std": float(learned.std()),
            "samples_mean": float(total.mean()), "samples_std": float(total.std())}


def zeroshot_result(*, tasks: int = 50, slip: float = 0.0, seed: int = 0, episodes: int = 1000,
                    progress: bool | None = None) -> dict:
    """Figure 2's data for one slip probability (see :func:`boolrl.lifelong.zeroshot_experiment`)."""
    return zeroshot_experiment(FourRooms(slip_prob=slip), tasks=tasks, seed=seed, episodes=episodes,
                               progress=progress)


def _write_csv(path: Path, header: list[str], rows: list[list[Any]]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def write_lifelong_csv(path: Path, series: dict[str, dict]) -> None:
    """One row per (series, run, task): learned?, samples."""
    rows = []
    for name, res in series.items():
        for r, run in enumerate(res["runs"]):
            for t, (learned, samples) in enumerate(zip(run["learned"], run["samples"])):
                rows.append([name, r, t, int(learned), samples])
    _write_csv(path, ["series", "run", "task", "learned", "samples"], rows)


def write_zeroshot_csv(path: Path, results: list[dict]) -> None:
    """One row per (slip, task): expression and the four returns."""
    rows = [[res["slip_prob"], i, row["expression"], row["optimal"], row["composed"], row["optimal_mc"],
             row["composed_mc"]] for res in results for i, row in enumerate(res["tasks"])]
    _write_csv(path, ["slip_prob", "task", "expression", "optimal", "composed", "optimal_mc", "composed_mc"], rows)


def reproduce(out: str | Path, *, runs: int = 25, tasks: int = 50, zeroshot_tasks: int = 50,
              episodes: int = 1000, seed: int = 0, progress: bool | None = None) -> dict:
    """Both of the paper's experiments at its scale; writes CSV and PNG files into ``out``.

    Files: ``figure2.csv``, ``figure2.png`` (one panel per slip probability),
    ``figure3.csv``, ``figure3.png`` (samples per task, and cumulative samples).

    Returns a summary: per series the tasks learned and total samples (mean ± std over
    runs), per slip the largest and mean composed-vs-optimal gap, and the wall time.
    """
    from tqdm.auto import tqdm

    from . import plotting

    out = check_out_dir(out)  # before any work: a file, an unwritable or a foreign folder is refused
    start = time.perf_counter()
    # The paper's baseline meets D_sampled's tasks; on D_worst's it shows what the same
    # single-goal tasks cost Q-learning with MaxQInit (a like-for-like comparison).
    stages = [("D_best", "best", "compose"), ("D_sampled", "sampled", "compose"),
              ("D_worst", "worst", "compose"), ("MaxQInit", "sampled", "maxqinit"),
              ("MaxQInit on D_worst", "worst", "maxqinit")]
    bar = tqdm(total=len(stages) + len(FIGURE2_SLIPS), desc="reproduce", unit="stage", disable=progress is False)
    series: dict[str, dict] = {}
    for label, dist, agent in stages:
        bar.set_postfix_str(label)
        series[label] = lifelong_result(distribution=dist, runs=runs, tasks=tasks, agent=agent, seed=seed,
                                        progress=False)
        bar.update()
    zs = []
    for slip in FIGURE2_SLIPS:
        bar.set_postfix_str(f"zero-shot, slip {slip}")
        zs.append(zeroshot_result(tasks=zeroshot_tasks, slip=slip, seed=seed, episodes=episodes, progress=False))
        bar.update()
    bar.close()

    with output_set(out) as tmp:  # all four files appear together, or none do
        write_lifelong_csv(tmp / "figure3.csv", series)
        write_zeroshot_csv(tmp / "figure2.csv", zs)
        samples = {k: np.array([r["samples"] for r in v["runs"]]) for k, v in series.items()}
        (tmp / "figure3.png").write_bytes(plotting.to_png(plotting.figure3(samples), dpi=120))
        (tmp / "figure2.png").write_bytes(plotting.to_png(_figure2_panels(zs), dpi=120))

    gaps = {}
    for res in zs:
        opt = np.array([r["optimal"] for r in res["tasks"]])
        comp = np.array([r["composed"] for r in res["tasks"]])
        gaps[str(res["slip_prob"])] = {"max_gap": float((opt - comp).max()), "mean_gap": float((opt - comp).mean())}
    return {
        "out": str(out),
        "runs": runs,
        "tasks": tasks,
        "figure3": {k: summarise_lifelong(v) for k, v in series.items()},
        "figure2": gaps,
        "seconds": round(time.perf_counter() - start, 1),
    }


def _figure2_panels(results: list[dict]):
    from . import plotting

    fig = plotting.NotebookFigure(figsize=(3.2 * len(results), 3.4), layout="constrained")
    axes = fig.subplots(1, len(results), sharey=True, squeeze=False)[0]
    for ax, res in zip(axes, results):
        plotting.figure2([r["optimal"] for r in res["tasks"]], [r["composed"] for r in res["tasks"]], ax=ax,
                         title=f"slip {res['slip_prob']:g}")
    return fig
