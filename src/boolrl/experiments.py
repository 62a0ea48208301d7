"""The paper's experiments, run headless: JSON results, CSV tables and PNG figures.

``python -m boolrl lifelong | zeroshot | reproduce`` are thin wrappers over these
functions (see :mod:`boolrl.cli`); a notebook can call them too.

* :func:`lifelong_result` — Algorithm 1 (or the MaxQInit baseline) over a distribution.
* :func:`zeroshot_experiment` — Figure 2: composed vs optimal returns after the base tasks,
  as a :class:`ZeroShotResult` read by attribute; :func:`zeroshot_result` is its JSON.
* :func:`reproduce` — both figures at the paper's scale (25 runs × 50 tasks, three
  distributions and the baseline, which also meets D_worst's tasks; 50 zero-shot tasks
  at slips 0, 0.1, 0.2, 0.3).
"""

from __future__ import annotations

import csv
import ctypes
import dataclasses
import io
import json
import os
import signal
import stat
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .learning import goql
from .checks import Checks
from .conventions import CONVENTIONS, four_rooms_in
from .errors import ExperimentError
from .library import SkillLibrary, skill_name
from .lifelong import (DEFAULT_ALPHA, DEFAULT_EPSILON, MAXQINIT_OPTIMISTIC_TASKS, MAXQINIT_STARTS, SOLVED_WHEN, STARTS,
                       default_stop, run_lifelong, run_maxqinit, seed_sequence, values_tol)
from .minimise import products_text
from .outputs import OutputError, claim_out_dir, output_set, write_file
from .planning import evaluate, solve_evf, solve_q
from .tasks import Task, base_tasks
from .world import FourRooms

__all__ = [
    "lifelong_result",
    "zeroshot_experiment",
    "zeroshot_result",
    "ZeroShotResult",
    "ZeroShotTask",
    "rollout_returns",
    "read_lifelong_csv",
    "reproduce",
    "summarise_lifelong",
    "FIGURE2_SLIPS",
]

_check = Checks(ExperimentError)

#: The lifelong agents: Algorithm 1 with the paper's test, with the coverage test, and the baseline.
AGENTS = ("compose", "mask", "maxqinit")

#: Slip probabilities of Figure 2 (the paper's is 0; the others go beyond it).
FIGURE2_SLIPS = (0.0, 0.1, 0.2, 0.3)


def lifelong_result(*, distribution: str = "sampled", runs: int = 25, tasks: int = 50, agent: str = "compose",
                    slip: float = 0.0, few_shot: bool = False, seed: int = 0, solved_when: str = "values",
                    epsilon: float = DEFAULT_EPSILON, alpha: float = DEFAULT_ALPHA, start: str = "zeros",
                    optimistic_tasks: int = MAXQINIT_OPTIMISTIC_TASKS, vmax: float | None = None,
                    tol: float | None = None, convention: str = "paper", progress: bool | None = None) -> dict:
    """Run lifelong agents and return the JSON-ready result.

    Returns ``{"distribution", "agent", "slip_prob", "few_shot", "seed",
    "runs": [{"learned", "samples", "expressions", "returns", "optimal"}, ...]}``, plus each
    setting that is not its default — ``"solved_when"`` (default ``"values"``), ``"epsilon"``
    (0.5), ``"alpha"`` (1), ``"start"`` (``"zeros"``; ``few_shot`` has its own key), ``"tol"``
    (the values criterion's tolerance, 1e-3; :func:`boolrl.lifelong.values_tol`),
    ``"convention"`` (``"paper"``; ``"authors"``: :func:`boolrl.conventions.four_rooms_in`) and, for
    the optimistic MaxQInit start, ``"optimistic_tasks"`` and ``"vmax"`` — so that default
    results read exactly as before the options existed, and a result says which settings
    made it.

    ``start`` is where learning starts (:func:`boolrl.run_lifelong`'s ``"zeros"``,
    ``"few_shot"``, ``"max"`` for the compose and mask agents; :func:`boolrl.run_maxqinit`'s
    ``"zeros"`` or ``"optimistic"`` for the baseline).

    Raises
    ------
    ExperimentError
        An unknown ``agent``, a ``start`` the agent does not have, ``few_shot`` with the
        baseline, or a bad ``seed``. (A bad ``tol``, or one given where it does not apply, is
        the agents' :class:`~boolrl.errors.LifelongError`.)
    """
    _check.choice(agent, "agent", AGENTS)
    seed = _check.seed(seed, "seed")
    env = four_rooms_in(_check.choice(convention, "convention", CONVENTIONS), slip)
    if agent in ("compose", "mask"):
        start = _check.choice(start, f"start (for the {agent} agent)", STARTS)
        start = "few_shot" if few_shot and start == "zeros" else start  # run_lifelong refuses a conflict
        out = run_lifelong(env, distribution, runs=runs, tasks=tasks, seed=seed, few_shot=few_shot,
                           test="sop" if agent == "compose" else "coverage", solved_when=solved_when,
                           epsilon=epsilon, alpha=alpha, start=start, tol=tol, progress=progress)
    else:  # "maxqinit"
        if few_shot:
            raise ExperimentError("few_shot (--few-shot) applies to the compose and mask agents only")
        start = _check.choice(start, "start (for the maxqinit agent)", MAXQINIT_STARTS)
        out = run_maxqinit(env, distribution, runs=runs, tasks=tasks, seed=seed, solved_when=solved_when,
                           epsilon=epsilon, alpha=alpha, start=start, optimistic_tasks=optimistic_tasks, vmax=vmax,
                           tol=tol, progress=progress)
    result = {"distribution": distribution, "agent": agent, "slip_prob": env.slip_prob, "few_shot": few_shot,
              "seed": seed, "runs": [r.to_json() for r in out]}
    settings = {"solved_when": (solved_when, "values"), "epsilon": (float(epsilon), DEFAULT_EPSILON),
                "alpha": (float(alpha), DEFAULT_ALPHA), "start": (start, "few_shot" if few_shot else "zeros"),
                "convention": (convention, "paper")}
    result.update({key: value for key, (value, default) in settings.items() if value != default})
    if tol is not None:  # checked by the agent: a number where it applies
        result["tol"] = float(tol)
    if agent == "maxqinit" and start == "optimistic":
        result["optimistic_tasks"] = optimistic_tasks
        result["vmax"] = float(env.model.rewards.desired if vmax is None else vmax)
    return result


def summarise_lifelong(result: dict) -> dict:
    """Tasks learned and samples per lifetime: mean and standard deviation over runs."""
    learned = np.array([sum(r["learned"]) for r in result["runs"]], dtype=float)
    total = np.array([sum(r["samples"]) for r in result["runs"]], dtype=float)
    return {"learned_mean": float(learned.mean()), "learned_std": float(learned.std()),
            "samples_mean": float(total.mean()), "samples_std": float(total.std())}


# ---------------------------------------------------------------------------------------
# Zero-shot composition after the base tasks (the paper's Figure 2)
# ---------------------------------------------------------------------------------------
def rollout_returns(env: FourRooms, task: Task, policy: np.ndarray, episodes: int,
                    rng: np.random.Generator) -> np.ndarray:
    """Discounted returns of ``episodes`` simulated episodes from uniform random starts, shape (episodes,).

    All episodes advance together, sampled from the exact tabular model; an episode ends
    when the policy chooses STAY on a goal or after ``env.max_steps`` steps.
    """
    episodes = _check.integer(episodes, "episodes", minimum=1)
    model = env.model
    policy = np.asarray(policy)
    s = rng.integers(env.n_states, size=episodes)
    ret = np.zeros(episodes)
    alive = np.ones(episodes, dtype=bool)
    reward = model.reward(task)
    for step in range(env.max_steps):
        a = policy[s]
        ret += alive * (env.gamma ** step) * reward[s, a]
        alive &= ~model.terminal[s, a]
        if not alive.any():
            break
        s = np.where(alive, model.sample_next(s, a, rng.random(episodes)), s)
    return ret


@dataclass(frozen=True)
class ZeroShotTask:
    """One random task of Figure 2, composed zero-shot and compared with the optimal policy.

    Attributes
    ----------
    task : str
        The goal bits, ``"0"``/``"1"`` per goal.
    expression : str
        Its sum of products over the base tasks ``A``, ``B``, ….
    optimal, composed : float
        Exact expected discounted return of the optimal and the composed greedy policy,
        averaged over start states.
    optimal_mc, composed_mc : float
        The same measured as the paper did: mean return of simulated episodes from random starts.
    """

    task: str
    expression: str
    optimal: float
    composed: float
    optimal_mc: float
    composed_mc: float


@dataclass(frozen=True)
class ZeroShotResult:
    """Figure 2's data for one slip probability.

    Attributes
    ----------
    slip_prob : float
    base_samples : tuple of int
        Samples spent learning each base task (0 when planned exactly).
    tasks : tuple of ZeroShotTask
    """

    slip_prob: float
    base_samples: tuple[int, ...]
    tasks: tuple[ZeroShotTask, ...]

    def to_json(self) -> dict:
        """``{"slip_prob", "base_samples", "tasks": [{"task", "expression", "optimal", ...}, ...]}``."""
        return {"slip_prob": self.slip_prob, "base_samples": list(self.base_samples),
                "tasks": [dataclasses.asdict(row) for row in self.tasks]}


def zeroshot_experiment(
    env: FourRooms,
    *,
    tasks: int = 50,
    seed: int = 0,
    episodes: int = 1000,
    learn: bool | None = None,
    epsilon: float = 0.5,
    progress: bool | None = None,
) -> ZeroShotResult:
    """The paper's Figure 2: compose random tasks from the base tasks; compare with optimal.

    The base tasks' EVFs are learned with GOQL (``learn=True``, the default in the
    deterministic world) or taken from the exact planner (``learn=False``, the default
    with slips, so that the gap measured is composition's alone and not learning error).
    Each random task (uniform over all ``2^|G|`` tasks) is written as a sum of products
    of the bases, named ``M_a`` … ``M_f`` (:func:`boolrl.library.skill_name`, the paper's
    Figure 1 names), and composed zero-shot from their :class:`~boolrl.SkillLibrary`.
    Monte Carlo returns use ``episodes`` simulated episodes per policy.

    Raises
    ------
    ExperimentError
        A ``seed`` that is not a non-negative integer (or None), or ``tasks`` or ``episodes``
        that is not a count (``tasks`` >= 0, ``episodes`` >= 1).
    """
    seed = _check.seed(seed, "seed")
    tasks = _check.integer(tasks, "tasks", minimum=0)
    episodes = _check.integer(episodes, "episodes", minimum=1)
    learn = env.slip_prob == 0 if learn is None else learn
    bases = base_tasks(env.n_goals)
    # the bases carry the book's and the paper's names, M_a … M_f (Figure 1), in the JSON's expressions too
    names = [skill_name(i) for i in range(len(bases))]
    if learn:
        stop, decay = default_stop(env)
        res = goql(env, bases, runs=len(bases), seed=[seed_sequence(seed, i, 2) for i in range(len(bases))],
                   epsilon=epsilon, stop=stop, alpha_decay=decay, progress=progress)
        evfs, base_samples = res.evfs, [int(x) for x in res.samples]
    else:
        evfs, base_samples = [solve_evf(env, b) for b in bases], [0] * len(bases)
    library = SkillLibrary.from_evfs(dict(zip(names, evfs)), env, dict(zip(names, bases)))
    # The tasks have a stream of their own and each task's rollouts another: task k is the same
    # task however many draws the rollouts before it used (a tie between two equally good
    # actions, broken differently by a last-bit change in a planner, changes episode lengths).
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(10**6,)))
    rows = []
    for k in range(tasks):
        task = Task(rng.random(env.n_goals) < 0.5)
        rollouts = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(10**6, 1, k)))
        check = library.solvable(task, symbolic=False)
        if not check.ok:  # pragma: no cover — the base tasks span every task
            raise ExperimentError(f"the base tasks failed to express a task: {check.reason}")
        composed = library.compose(check.products)
        q_opt = solve_q(env, task)
        opt_pol, comp_pol = q_opt.argmax(axis=1), composed.policy()
        rows.append(ZeroShotTask(
            task="".join("1" if b else "0" for b in task.bits),
            expression=products_text(check.products),
            optimal=float(evaluate(env, task, opt_pol).mean()),
            composed=float(evaluate(env, task, comp_pol).mean()),
            optimal_mc=float(rollout_returns(env, task, opt_pol, episodes, rollouts).mean()),
            composed_mc=float(rollout_returns(env, task, comp_pol, episodes, rollouts).mean()),
        ))
    return ZeroShotResult(env.slip_prob, tuple(base_samples), tuple(rows))


def zeroshot_result(*, tasks: int = 50, slip: float = 0.0, seed: int = 0, episodes: int = 1000,
                    progress: bool | None = None) -> dict:
    """Figure 2's data for one slip probability as JSON (:meth:`ZeroShotResult.to_json`)."""
    return zeroshot_experiment(FourRooms(slip_prob=slip), tasks=tasks, seed=seed, episodes=episodes,
                               progress=progress).to_json()


def _write_csv(path: Path, header: list[str], rows: list[list[Any]]) -> None:
    text = io.StringIO(newline="")
    w = csv.writer(text)
    w.writerow(header)
    w.writerows(rows)
    write_file(path, text.getvalue())  # a failed write names the file


def write_lifelong_csv(path: Path, series: dict[str, dict]) -> None:
    """One row per (series, run, task): learned?, samples."""
    rows = []
    for name, res in series.items():
        for r, run in enumerate(res["runs"]):
            for t, (learned, samples) in enumerate(zip(run["learned"], run["samples"])):
                rows.append([name, r, t, int(learned), samples])
    _write_csv(path, ["series", "run", "task", "learned", "samples"], rows)


_LIFELONG_HEADER = ["series", "run", "task", "learned", "samples"]


def read_lifelong_csv(path: str | os.PathLike) -> dict[str, dict[str, np.ndarray]]:
    """Read back what :func:`write_lifelong_csv` wrote (e.g. ``figure3_values.csv``).

    Every row is checked as it is read: five fields, ``run`` and ``task`` non-negative
    integers, ``learned`` 0 or 1, ``samples`` a non-negative integer, and no (series, run,
    task) twice; each message names the file and the line.

    Returns
    -------
    dict
        ``{series: {"samples": int array (runs, tasks), "learned": bool array (runs, tasks)}}``,
        series in the file's order.

    Raises
    ------
    ExperimentError
        A path that is not a regular file (a folder or a FIFO is refused without opening
        it, so nothing blocks), a file that is not UTF-8 text, a header other than
        ``series,run,task,learned,samples``, a bad row, or a series whose (run, task) rows
        do not fill a table.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise ExperimentError(f"read_lifelong_csv needs a file path, got {path!r:.80}")
    try:
        st = os.stat(path)
    except OSError as exc:
        raise ExperimentError(f"{path}: cannot read it: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):  # a FIFO would block open(); a folder raises IsADirectoryError
        raise ExperimentError(f"{path}: not a regular file (a folder, FIFO or device), so not a lifelong CSV")
    rows: dict[str, dict[tuple[int, int], tuple[int, int]]] = {}
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header != _LIFELONG_HEADER:
                raise ExperimentError(f"{path}: not a lifelong CSV (header {header}, expected "
                                      f"{','.join(_LIFELONG_HEADER)})")
            for row in reader:
                where = f"{path}, line {reader.line_num}"
                if len(row) != 5:
                    raise ExperimentError(f"{where}: expected 5 fields ({','.join(_LIFELONG_HEADER)}), "
                                          f"got {len(row)}")
                name = row[0]
                run, task, learned, samples = (_csv_count(text, field, where)
                                               for text, field in zip(row[1:], _LIFELONG_HEADER[1:]))
                if learned not in (0, 1):
                    raise ExperimentError(f"{where}: learned must be 0 or 1, got {row[3]!r}")
                cells = rows.setdefault(name, {})
                if (run, task) in cells:
                    raise ExperimentError(f"{where}: series {name!r} run {run} task {task} appears twice")
                cells[(run, task)] = (learned, samples)
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ExperimentError(f"{path}: not a lifelong CSV ({exc})") from None
    except OSError as exc:
        raise ExperimentError(f"{path}: cannot read it: {exc.strerror or exc}") from None
    out = {}
    for name, cells in rows.items():
        runs, tasks = 1 + max(r for r, _ in cells), 1 + max(t for _, t in cells)
        if len(cells) != runs * tasks:
            raise ExperimentError(f"{path}: series {name!r} does not have one row per (run, task): "
                                  f"{len(cells)} rows for {runs} runs x {tasks} tasks")
        samples, learned = np.zeros((runs, tasks), dtype=np.int64), np.zeros((runs, tasks), dtype=bool)
        for (r, t), (l, n) in cells.items():
            samples[r, t], learned[r, t] = n, bool(l)
        out[name] = {"samples": samples, "learned": learned}
    return out


def _csv_count(text: str, field: str, where: str) -> int:
    """A CSV field that must be a non-negative integer (int64, as the table stores it)."""
    if not text.isascii() or not text.isdigit() or len(text) > 18:
        raise ExperimentError(f"{where}: {field} must be a non-negative integer, got {text!r:.40}")
    return int(text)


def write_zeroshot_csv(path: Path, results: list[dict]) -> None:
    """One row per (slip, task): expression and the four returns."""
    rows = [[res["slip_prob"], i, row["expression"], row["optimal"], row["composed"], row["optimal_mc"],
             row["composed_mc"]] for res in results for i, row in enumerate(res["tasks"])]
    _write_csv(path, ["slip_prob", "task", "expression", "optimal", "composed", "optimal_mc", "composed_mc"], rows)


#: Figure 3's series: (label, distribution, agent). The paper's baseline meets D_sampled's
#: tasks; on D_worst's it shows what the same single-goal tasks cost Q-learning with
#: MaxQInit (a like-for-like comparison).
FIGURE3_SERIES = (("D_best", "best", "compose"), ("D_sampled", "sampled", "compose"),
                  ("D_worst", "worst", "compose"), ("MaxQInit", "sampled", "maxqinit"),
                  ("MaxQInit on D_worst", "worst", "maxqinit"))


def _reproduce_job(job: tuple) -> tuple[tuple, dict]:
    """One independent piece of :func:`reproduce` (a process-pool task): it depends only on
    its arguments, so a parallel run gives the serial run's results bit for bit."""
    kind, *args = job
    if kind == "figure3":
        label, dist, agent, device, runs, tasks, seed, epsilon, alpha, tol = args
        return job, lifelong_result(distribution=dist, runs=runs, tasks=tasks, agent=agent, seed=seed,
                                    solved_when=device, epsilon=epsilon, alpha=alpha, tol=tol, progress=False)
    slip, zeroshot_tasks, episodes, seed = args
    return job, zeroshot_result(tasks=zeroshot_tasks, slip=slip, seed=seed, episodes=episodes, progress=False)


def _end_with_parent(parent: int) -> None:
    """Pool initializer: make this worker end when the process that started it ends.

    Without it a worker whose parent is killed (SIGTERM, SIGKILL) waits forever on its job
    pipe, holding its memory. On Linux the kernel sends SIGKILL at the parent's death
    (``prctl(PR_SET_PDEATHSIG)``); everywhere, a thread polls the parent's id (a process
    whose parent died is re-parented). Ctrl-C is left to the parent, which ends the pool,
    so that one keypress gives one message rather than a traceback per worker.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
        except (OSError, AttributeError):  # pragma: no cover — no prctl: the thread below suffices
            pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), name="boolrl-parent-watch", daemon=True).start()


_PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>


def _watch_parent(parent: int, interval: float = 0.5) -> None:
    while os.getppid() == parent:
        time.sleep(interval)
    os._exit(1)


def _run_jobs(jobs: list[tuple], n_procs: int, bar, started=None) -> dict[tuple, dict]:
    """Run ``jobs`` with :func:`_reproduce_job`, in ``n_procs`` worker processes if more than one.

    ``started`` (if given) is called with the workers' process ids once they are running.
    Any exception in the parent (Ctrl-C, SIGTERM as :class:`KeyboardInterrupt`) ends the
    workers before it propagates; a worker that dies becomes one :class:`ExperimentError`.
    """
    if n_procs <= 1:
        results = {}
        if started is not None:
            started([])
        for job in jobs:
            results[job] = _reproduce_job(job)[1]
            bar.update()
        return results
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    # "spawn": fresh interpreters, no state shared with the parent (numba and BLAS threads
    # do not survive a fork safely); the planners limit BLAS to one thread in each.
    results = {}
    pool = ProcessPoolExecutor(max_workers=n_procs, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_end_with_parent, initargs=(os.getpid(),))
    try:
        futures = [pool.submit(_reproduce_job, job) for job in jobs]
        if started is not None:
            started(sorted(_pool_processes(pool)))
        for done in as_completed(futures):
            job, result = done.result()
            results[job] = result
            bar.update()
    except BrokenProcessPool:
        _end_pool(pool)
        raise ExperimentError("a worker process of reproduce ended unexpectedly (killed, or out of memory?); "
                              "no output was written") from None
    except BaseException:
        _end_pool(pool)
        raise
    pool.shutdown()
    return results


def _pool_processes(pool) -> dict:
    # ProcessPoolExecutor has no public way to end its workers at once (shutdown waits for the
    # running jobs, minutes here); its process table is the one handle there is.
    return getattr(pool, "_processes", None) or {}


def _end_pool(pool) -> None:
    """End a pool now: cancel what has not started, terminate what runs, reap the workers."""
    processes = list(_pool_processes(pool).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        if proc.is_alive():
            proc.terminate()
    for proc in processes:
        proc.join(timeout=5)
        if proc.is_alive():  # pragma: no cover — SIGTERM ignored
            proc.kill()
            proc.join(timeout=5)


#: Written into a :func:`reproduce` set made with learner settings other than the defaults.
SETTINGS_FILE = "settings.json"


def reproduce(out: str | Path, *, runs: int = 25, tasks: int = 50, zeroshot_tasks: int = 50,
              episodes: int = 1000, seed: int = 0, devices: tuple[str, ...] = SOLVED_WHEN,
              epsilon: float = DEFAULT_EPSILON, alpha: float = DEFAULT_ALPHA, tol: float | None = None,
              jobs: int | None = None, progress: bool | None = None,
              started: Callable[[list[int]], None] | None = None) -> dict:
    """Both of the paper's experiments at its scale; writes CSV and PNG files into ``out``.

    Figure 3 is computed once per device for "solved" (``devices``, see
    :func:`boolrl.lifelong.default_stop`). Files: ``figure2.csv``, ``figure2.png`` (one
    panel per slip probability) and, per device, ``figure3_<device>.csv`` and
    ``figure3_<device>.png`` (samples per task, and cumulative samples).

    ``epsilon`` and ``alpha`` are Figure 3's learner settings (every series, the agents'
    GOQL and the baseline's Q-learning; see :func:`boolrl.run_lifelong`); Figure 2's base
    tasks are learned with the defaults, so its files do not depend on them. With settings
    other than the defaults (ε = 0.5, α = 1) the set also holds :data:`SETTINGS_FILE`
    (``{"epsilon", "alpha", "seed", "runs", "tasks"}``) and the summary has ``"epsilon"``
    and ``"alpha"``; a set without the file was made with the defaults, so that default
    results read exactly as before the options existed.

    ``tol`` is the values criterion's tolerance (default 1e-3; the authors' code uses
    1e-5; :func:`boolrl.lifelong.values_tol`): it needs ``devices=("values",)``, since the
    policy criterion has none. When given, :data:`SETTINGS_FILE` and the summary also
    hold ``"tol"``.

    The series are independent, so they run in ``jobs`` processes (default: one per
    core); the results are the same as a serial run's (``jobs=1``), bit for bit. The
    workers end with this process (see :func:`_end_with_parent`); ``started``, if given,
    is called with their process ids once they run (an empty list when ``jobs`` is 1).
    ``out`` is claimed for the whole run (:func:`boolrl.outputs.claim_out_dir`): a second
    run to the same folder is refused before it starts work.

    Returns a summary: per device and series the tasks learned and total samples (mean ±
    std over runs) and whether D_worst cost fewer samples than MaxQInit on the same tasks;
    per slip the largest and mean composed-vs-optimal gap; the wall time.

    Raises
    ------
    ExperimentError
        A bad parameter, or a worker process that died.
    OutputError
        ``out`` cannot be written (or another run holds it); when the files could not be
        written after the work was done, the summary is in the error's ``result``.
    """
    for device in devices:
        _check.choice(device, "each of devices", SOLVED_WHEN)
    seed = _check.seed(seed, "seed")
    epsilon = _check.probability(epsilon, "epsilon")
    alpha = _check.probability(alpha, "alpha", open_low=True)
    if tol is not None:
        if tuple(devices) != ("values",):
            raise ExperimentError(f"tol (the values criterion's tolerance) needs devices=('values',) (--solved-when "
                                  f"values), not {tuple(devices)!r}: the policy criterion has no tolerance")
        tol = values_tol(tol)
    for name, value, least in (("runs", runs, 1), ("tasks", tasks, 0), ("zeroshot_tasks", zeroshot_tasks, 0),
                               ("episodes", episodes, 1)):
        _check.integer(value, name, minimum=least)  # before the workers start, not inside them
    n_procs = min(os.cpu_count() or 1, 64) if jobs is None else _check.integer(jobs, "jobs", minimum=1, maximum=64)
    # before any work: a file, an unwritable or a foreign folder, or one another run writes, is refused
    with claim_out_dir(out) as out:
        return _reproduce(out, runs, tasks, zeroshot_tasks, episodes, seed, devices, (epsilon, alpha, tol), n_procs,
                          progress, started)


def _reproduce(out: Path, runs: int, tasks: int, zeroshot_tasks: int, episodes: int, seed: int,
               devices: tuple[str, ...], learner: tuple[float, float, float | None], n_procs: int,
               progress: bool | None,
               started) -> dict:
    from tqdm.auto import tqdm

    from . import plotting

    start = time.perf_counter()
    epsilon, alpha, tol = learner
    fig3_jobs = [("figure3", label, dist, agent, device, runs, tasks, seed, epsilon, alpha, tol)
                 for device in devices for label, dist, agent in FIGURE3_SERIES]
    fig2_jobs = [("figure2", slip, zeroshot_tasks, episodes, seed) for slip in FIGURE2_SLIPS]
    # the longest series (D_worst's forty learned tasks) first, so the processes finish together
    order = sorted(fig3_jobs, key=lambda j: j[2] != "worst") + fig2_jobs
    bar = tqdm(total=len(order), desc="reproduce", unit="series", disable=progress is False)
    try:
        results = _run_jobs(order, n_procs, bar, started)
    finally:
        bar.close()  # now, not at exit: after the error message it would look like a second line
    series = {device: {job[1]: results[job] for job in fig3_jobs if job[4] == device} for device in devices}
    zs = [results[job] for job in fig2_jobs]

    gaps = {}
    for res in zs:
        opt = np.array([r["optimal"] for r in res["tasks"]])
        comp = np.array([r["composed"] for r in res["tasks"]])
        gaps[str(res["slip_prob"])] = {"max_gap": float((opt - comp).max()), "mean_gap": float((opt - comp).mean())}
    figure3 = {}
    for device, by_label in series.items():
        summary = {k: summarise_lifelong(v) for k, v in by_label.items()}
        if "D_worst" in summary and "MaxQInit on D_worst" in summary:
            summary["D_worst_beats_MaxQInit"] = bool(
                summary["D_worst"]["samples_mean"] < summary["MaxQInit on D_worst"]["samples_mean"])
        figure3[device] = summary
    result = {"out": str(out), "runs": runs, "tasks": tasks, "jobs": n_procs, "figure3": figure3, "figure2": gaps}
    settings = None
    if (epsilon, alpha) != (DEFAULT_EPSILON, DEFAULT_ALPHA) or tol is not None:
        result["epsilon"], result["alpha"] = epsilon, alpha
        settings = {"epsilon": epsilon, "alpha": alpha, "seed": seed, "runs": runs, "tasks": tasks}
        if tol is not None:
            result["tol"] = settings["tol"] = tol

    try:
        with output_set(out) as tmp:  # every file appears together, or none does
            for device, by_label in series.items():
                write_lifelong_csv(tmp / f"figure3_{device}.csv", by_label)
                samples = {k: np.array([r["samples"] for r in v["runs"]]) for k, v in by_label.items()}
                write_file(tmp / f"figure3_{device}.png", plotting.to_png(plotting.figure3(samples), dpi=120))
            write_zeroshot_csv(tmp / "figure2.csv", zs)
            write_file(tmp / "figure2.png", plotting.to_png(_figure2_panels(zs), dpi=120))
            if settings is not None:
                write_file(tmp / SETTINGS_FILE, json.dumps(settings, indent=1) + "\n")
    except OutputError as err:
        err.result = {**result, "seconds": round(time.perf_counter() - start, 1)}  # the work is not lost
        raise
    result["seconds"] = round(time.perf_counter() - start, 1)
    return result


def _figure2_panels(results: list[dict]):
    from . import plotting

    fig = plotting.NotebookFigure(figsize=(3.2 * len(results), 3.4), layout="constrained")
    axes = fig.subplots(1, len(results), sharey=True, squeeze=False)[0]
    for ax, res in zip(axes, results):
        plotting.figure2([r["optimal"] for r in res["tasks"]], [r["composed"] for r in res["tasks"]], ax=ax,
                         title=f"slip {res['slip_prob']:g}")
    return fig
