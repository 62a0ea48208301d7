"""The verdict-map sweep: lifelong series over a grid of learner settings, one resumable command.

``python -m boolrl sweep`` is a thin wrapper over :func:`sweep`. A *setting* is one point of the
grid (:class:`Setting`: GOQL's and Q-learning's ε, the device for "solved", the slip probability
and the lifetime's length); a *series* is an agent meeting a distribution's tasks (:data:`SERIES`);
a *job* (:class:`Job`) is one lifetime of one series in one setting, and depends on nothing else.

Seeds. Lifetime ``r`` of a sweep with seed ``S`` is run alone as
``agent(env, distribution, runs=1, seed=lifetime_seed(S, r), ...)`` (:func:`lifetime_seed`, made
with :func:`boolrl.lifelong.seed_sequence`). The seed does not depend on the setting or the series,
so every series and every setting meets the same tasks in lifetime ``r`` of a distribution: MaxQInit
on D_worst learns exactly D_worst's tasks, and two settings are compared on the same lifetimes.

Resuming. The ``--out`` folder is a boolrl output set from the start (:mod:`boolrl.outputs`).
While the sweep runs it holds ``sweep.json`` (the plan: every flag that changes a number,
``"complete": false``) and ``jobs/``, where each job's result (samples per task, tasks learned)
is written the moment it arrives (to a temporary name, then renamed, so a file is whole or
absent). A rerun to the same folder runs only the jobs that have no file, and refuses (an
:class:`~boolrl.errors.ExperimentError`) if its flags differ from the plan. When every job is
done the folder is replaced, as one set, by the finished one: ``sweep.json`` (the plan, totals
per series, the verdict table), ``sweep.csv`` (one row per setting, series, lifetime and task)
and the manifest. The run holds the folder's lock throughout, so two runs never write one folder.

Engines. The jobs go to any :class:`concurrent.futures.Executor`: none (in this process, one
after the other), local processes (:func:`local_executor`) or an existing Dask ``distributed``
scheduler through Dask's own futures-compatible executor (:func:`dask_executor`; the extra
``boolrl[sweep]``). A job's result depends only on the job, so every engine writes the same
files, byte for byte.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import os
import re
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Executor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .checks import Checks
from .conventions import CONVENTIONS, four_rooms_in
from .errors import ExperimentError, LifelongError, OutputError
from .lifelong import (SOLVED_WHEN, VALUES_TOL, LifelongRun, default_stop, run_lifelong, run_maxqinit,
                       seed_sequence)
from .outputs import MANIFEST, check_out_dir, claim_out_dir, output_set, write_file
from .world import FourRooms

__all__ = ["Series", "SERIES", "FIGURE3_SERIES", "CONVENTIONS", "REFERENCE", "sweep_world", "Setting", "SweepPlan",
           "Job", "JobResult", "SweepResult", "make_plan", "resolve_plan", "lifetime_seed", "run_job", "computed_as", "sweep", "read_sweep", "report",
           "local_executor", "dask_executor"]

_check = Checks(ExperimentError)


# ---------------------------------------------------------------------------------------
# The series
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Series:
    """One curve of the verdict map: an agent of :mod:`boolrl.lifelong` on a distribution's tasks.

    Attributes
    ----------
    distribution : "best", "sampled" or "worst"
    agent : callable
        Called as ``agent(env, distribution, runs=1, tasks=n, seed=s, epsilon=e, solved_when=w,
        progress=False, **options)`` and returns a list of one :class:`~boolrl.lifelong.LifelongRun`
        (:func:`~boolrl.lifelong.run_lifelong` and :func:`~boolrl.lifelong.run_maxqinit` are such).
    options : mapping
        Further keyword arguments of ``agent`` (a variant of an agent is one more entry here).
    baseline : bool
        True for the series :data:`REFERENCE` is judged against in the verdict table.
    """

    distribution: str
    agent: Callable[..., list[LifelongRun]]
    options: Mapping[str, Any] = field(default_factory=dict)
    baseline: bool = False


#: Every series a sweep can run, by name (the names of Figure 3's series). One more series is one
#: more line, e.g. ``"MaxQInit (optimistic)": Series("sampled", run_maxqinit, {"start": "optimistic"},
#: baseline=True)``.
SERIES: dict[str, Series] = {
    "D_worst": Series("worst", run_lifelong),
    "D_sampled": Series("sampled", run_lifelong),
    "D_best": Series("best", run_lifelong),
    "MaxQInit": Series("sampled", run_maxqinit, baseline=True),  # the paper's baseline, on D_sampled
    "MaxQInit on D_worst": Series("worst", run_maxqinit, baseline=True),  # on D_worst's very tasks
    # MaxQInit as Abel et al. (2018) publish it: the first 20 tasks from r_MAX, then the max
    "MaxQInit (published)": Series("sampled", run_maxqinit, {"start": "optimistic"}, baseline=True),
    "MaxQInit (published) on D_worst": Series("worst", run_maxqinit, {"start": "optimistic"}, baseline=True),
    # composition together with MaxQInit (the paper's conclusion): compose when it can, else
    # learn from the max over the library's EVFs
    "D_worst, MaxQInit start": Series("worst", run_lifelong, {"start": "max"}),
    "D_sampled, MaxQInit start": Series("sampled", run_lifelong, {"start": "max"}),
    # the optimism ablation: Algorithm 1 learning every task from the constant r_MAX
    "D_worst, optimistic start": Series("worst", run_lifelong, {"start": "optimistic"}),
}

#: The series of the paper's Figure 3 (and the baseline on D_worst's tasks): a sweep's default.
FIGURE3_SERIES = ("D_worst", "D_sampled", "D_best", "MaxQInit", "MaxQInit on D_worst")

#: The series the paper's worst-case claim is about: the verdict table sets it against every baseline.
REFERENCE = "D_worst"


# ---------------------------------------------------------------------------------------
# The plan: settings, series, lifetimes
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True, order=True)
class Setting:
    """One point of the grid: the learners' ε, the device for "solved", the slip, the lifetime's length."""

    epsilon: float
    solved_when: str
    slip: float
    tasks: int

    @property
    def title(self) -> str:
        """``"ε 0.5, values, slip 0, 50 tasks"``: the setting in a table or a panel title."""
        return f"ε {_number(self.epsilon)}, {self.solved_when}, slip {_number(self.slip)}, {self.tasks} tasks"


def _number(x: float | int) -> str:
    """``x`` short (``0.5``, ``1``, ``0``) where that is still exactly ``x``, else in full."""
    short = f"{x:g}"
    return short if float(short) == x else repr(x)


#: The plan's fields and the flags that set them (for the message when a rerun's flags differ).
_FLAGS = {"epsilon": "--epsilon", "solved_when": "--solved-when", "slip": "--slip", "tasks": "--tasks",
          "runs": "--runs", "series": "--series", "seed": "--seed", "tol": "--tol", "convention": "--convention"}

#: What a new sweep runs when a flag is not given.
DEFAULTS = {"epsilon": (0.5,), "solved_when": ("values",), "slip": (0.0,), "tasks": (50,), "runs": 25,
            "series": FIGURE3_SERIES, "seed": 0, "tol": VALUES_TOL, "convention": "paper"}


@dataclass(frozen=True)
class SweepPlan:
    """Everything that changes a number of a sweep: the grid, the series, the lifetimes, the seed.

    Made by :func:`make_plan`, which checks and orders every value (numbers ascending, devices
    and series in the library's order), so two plans with the same grid are equal. ``tol`` is
    the values criterion's tolerance (:func:`boolrl.lifelong.values_tol`), one for the whole
    plan; a plan whose ``tol`` is not the default has only settings where it applies.
    """

    epsilon: tuple[float, ...]
    solved_when: tuple[str, ...]
    slip: tuple[float, ...]
    tasks: tuple[int, ...]
    runs: int
    series: tuple[str, ...]
    seed: int
    tol: float = VALUES_TOL
    convention: str = "paper"

    def settings(self) -> list[Setting]:
        """Every point of the grid, in the plan's order."""
        return [Setting(*point) for point in itertools.product(self.epsilon, self.solved_when, self.slip,
                                                               self.tasks)]

    def jobs(self) -> list["Job"]:
        """Every job: each setting × series × lifetime."""
        return [Job(setting, name, lifetime, self.seed, self.tol, self.convention) for setting in self.settings()
                for name in self.series for lifetime in range(self.runs)]

    def to_json(self) -> dict:
        """The plan as JSON; ``tol`` and ``convention`` only when not the default, so a default
        plan reads as it did before the options existed (and a plan without them is read as
        the default)."""
        out = {f.name: list(v) if isinstance(v := getattr(self, f.name), tuple) else v for f in fields(self)}
        if self.tol == VALUES_TOL:
            del out["tol"]
        if self.convention == "paper":
            del out["convention"]
        return out

    def flags(self, names: Sequence[str] | None = None) -> str:
        """The command-line flags that make this plan (``names``: only these fields; without
        ``names`` the paper's convention, the default, goes without saying)."""
        parts = []
        for name in names or [n for n in _FLAGS if n != "convention" or self.convention != "paper"]:
            value = getattr(self, name)
            values = value if isinstance(value, tuple) else (value,)
            parts.append(" ".join([_FLAGS[name], *(_quote(v) if isinstance(v, str) else _number(v) for v in values)]))
        return " ".join(parts)


def _quote(text: str) -> str:
    return f"'{text}'" if " " in text else text


def make_plan(*, epsilon: Sequence[float] = DEFAULTS["epsilon"], solved_when: Sequence[str] = DEFAULTS["solved_when"],
              slip: Sequence[float] = DEFAULTS["slip"], tasks: Sequence[int] = DEFAULTS["tasks"],
              runs: int = DEFAULTS["runs"], series: Sequence[str] = DEFAULTS["series"],
              seed: int = DEFAULTS["seed"], tol: float | None = None,
              convention: str = DEFAULTS["convention"]) -> SweepPlan:
    """A checked :class:`SweepPlan`.

    Parameters
    ----------
    epsilon : sequence of float
        Exploration rates, each a probability in [0, 1].
    solved_when : sequence of {"values", "policy"}
        Devices for "solved" (:func:`boolrl.lifelong.default_stop`).
    slip : sequence of float
        Slip probabilities, each in [0, 1).
    tasks : sequence of int
        Lifetime lengths (tasks per lifetime), each >= 1.
    runs : int
        Lifetimes per setting and series, >= 1.
    series : sequence of str
        Names of :data:`SERIES`.
    seed : int
        A non-negative integer (:func:`lifetime_seed`).
    tol : float in (0, 1) or None
        The values criterion's tolerance in a deterministic world (None: 1e-3, ours; the
        authors' code uses 1e-5). Another than the default needs every setting to be the
        values criterion without slips: the only one with a table tolerance.
    convention : {"paper", "authors"}
        The reward convention every job runs in (:func:`sweep_world`): the paper's (default)
        or the authors' code's (step −0.1, γ = 1, wrong-goal penalty, every goal terminal).

    Raises
    ------
    ExperimentError
        A bad value, an empty list, or a value listed twice; a ``tol`` other than the default
        with a setting it does not apply to; each message names the flag.
    """
    eps = _values(epsilon, "epsilon", lambda v, n: _check.probability(v, n))
    devices = _values(solved_when, "solved_when", lambda v, n: _check.choice(v, n, SOLVED_WHEN))
    slips = _values(slip, "slip", lambda v, n: _check.probability(v, n, open_high=True))  # slip 1: no move as meant
    lengths = _values(tasks, "tasks", lambda v, n: _check.integer(v, n, minimum=1))
    names = _values(series, "series", _series_name)
    tol = VALUES_TOL if tol is None else _check.real(tol, "tol", minimum=0, maximum=1, open_low=True, open_high=True)
    if tol != VALUES_TOL and (set(devices) != {"values"} or set(slips) != {0.0}):
        raise ExperimentError(f"tol {_number(tol)} (--tol, the values criterion's tolerance) applies only when every "
                              "setting is --solved-when values at --slip 0: the policy criterion and the criterion "
                              "with slips have no table tolerance")
    return SweepPlan(tuple(sorted(eps)), tuple(sorted(devices, key=SOLVED_WHEN.index)), tuple(sorted(slips)),
                     tuple(sorted(lengths)), _check.integer(runs, "runs", minimum=1),
                     tuple(sorted(names, key=list(SERIES).index)), _check.seed(seed, "seed", allow_none=False), tol,
                     _check.choice(convention, "convention", CONVENTIONS))


def _series_name(name: Any, what: str) -> str:
    if not isinstance(name, str) or name not in SERIES:
        _check.unknown_names([name], SERIES, "series")
    return name


def _values(values: Any, name: str, check: Callable[[Any, str], Any]) -> list:
    """Each of ``values`` checked (named ``each of name``), at least one, none twice."""
    if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
        raise ExperimentError(f"{name} must be a list of values, got {values!r:.80}")
    if not values:
        raise ExperimentError(f"{name} needs at least one value")
    out = [check(v, f"each of {name}") for v in values]
    for i, v in enumerate(out):
        if v in out[:i]:
            raise ExperimentError(f"{name} lists {v!r} twice")
    return out


def resolve_plan(out: str | os.PathLike, **given: Any) -> SweepPlan:
    """The plan a command line asks for: the flags given, the rest from ``out``'s sweep or the defaults.

    ``given`` holds :func:`make_plan`'s keywords, ``None`` for a flag not given. When ``out``
    holds a sweep (running or finished), a flag not given takes the folder's value, so a bare
    ``sweep --out DIR`` resumes it; :func:`sweep` refuses a given flag that differs from it.
    Otherwise a flag not given takes its default (:data:`DEFAULTS`).
    """
    unknown = set(given) - set(_FLAGS)
    if unknown:
        raise TypeError(f"resolve_plan() got unexpected keywords {sorted(unknown)}")
    started = _started_plan(check_out_dir(out))  # a file, or a folder boolrl did not write, is refused now
    base = {**DEFAULTS, **started.to_json()} if started is not None else DEFAULTS
    return make_plan(**{name: base[name] if given.get(name) is None else given[name] for name in _FLAGS})


# ---------------------------------------------------------------------------------------
# One job
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True, order=True)
class Job:
    """One lifetime of one series in one setting: the unit a sweep runs, writes and resumes."""

    setting: Setting
    series: str
    lifetime: int
    seed: int
    tol: float = VALUES_TOL  # the values criterion's tolerance (the plan's)
    convention: str = "paper"  # the reward convention (the plan's)

    @property
    def file_name(self) -> str:
        """Its result's file in ``jobs/``, e.g. ``d_worst_eps0.5_values_slip0.0_tasks50_run3.json``."""
        s = self.setting
        return (f"{_slug(self.series)}_eps{s.epsilon!r}_{s.solved_when}_slip{s.slip!r}_tasks{s.tasks}"
                f"_run{self.lifetime}.json")

    def to_json(self) -> dict:
        """The job as its file records it (``tol`` and ``convention`` only when not the default, as in the plan)."""
        out = {"epsilon": self.setting.epsilon, "solved_when": self.setting.solved_when, "slip": self.setting.slip,
               "tasks": self.setting.tasks, "series": self.series, "lifetime": self.lifetime, "seed": self.seed}
        if self.tol != VALUES_TOL:
            out["tol"] = self.tol
        if self.convention != "paper":
            out["convention"] = self.convention
        return out


def _slug(name: str) -> str:
    """A series name as part of a file name: ``"MaxQInit on D_worst"`` → ``"maxqinit_on_d_worst"``."""
    return re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_")


class JobResult(NamedTuple):
    """What one job yields: per task, the samples spent and whether the task was learned."""

    samples: tuple[int, ...]
    learned: tuple[bool, ...]


def lifetime_seed(seed: int, lifetime: int) -> int:
    """The seed lifetime ``lifetime`` of a sweep is run with: 64 bits of ``seed_sequence(seed, lifetime)``.

    The same for every setting and series, so they all meet the same tasks in that lifetime.
    """
    lifetime = _check.integer(lifetime, "lifetime", minimum=0)
    return int(seed_sequence(seed, lifetime).generate_state(1, np.uint64)[0])


def run_job(job: Job) -> JobResult:
    """Run one job: its series' agent for one lifetime, in its setting (a pure function of ``job``)."""
    if job.series not in SERIES:
        _check.unknown_names([job.series], SERIES, "series")
    series, setting = SERIES[job.series], job.setting
    (run,) = series.agent(sweep_world(setting.slip, job.convention), series.distribution, runs=1, tasks=setting.tasks,
                          seed=lifetime_seed(job.seed, job.lifetime), epsilon=setting.epsilon,
                          solved_when=setting.solved_when, tol=_given_tol(job.tol), progress=False, **series.options)
    return JobResult(tuple(int(n) for n in run.samples), tuple(bool(x) for x in run.learned))


def sweep_world(slip: float, convention: str = "paper") -> FourRooms:
    """The world a sweep's job runs in: Four Rooms at ``slip`` in ``convention``
    (:func:`boolrl.conventions.four_rooms_in`)."""
    return four_rooms_in(_check.choice(convention, "convention", CONVENTIONS), slip)


def _given_tol(tol: float) -> float | None:
    """``tol`` as the agents take it: None for the default (which the policy and slip criteria accept)."""
    return None if tol == VALUES_TOL else tol


def computed_as(job: Job) -> Job:
    """The job whose run gives ``job``'s result: the same job under the first device of
    :data:`~boolrl.lifelong.SOLVED_WHEN` whose stopping rule and step-size decay are ``job``'s.

    An agent reads its device only through :func:`boolrl.lifelong.default_stop`, so two jobs
    that differ only in a device with the same rule give the same numbers. With slips both
    devices are one rule (the greedy policy's exact return): a sweep of both devices at a slip
    runs each such lifetime once and writes it under both (:func:`sweep`).
    """
    setting = job.setting
    mine = _rule(setting.slip, setting.solved_when, job.tol, job.convention)
    device = next(d for d in SOLVED_WHEN if _rule(setting.slip, d, job.tol, job.convention) == mine)
    return job if device == setting.solved_when else Job(Setting(setting.epsilon, device, setting.slip, setting.tasks),
                                                         job.series, job.lifetime, job.seed, job.tol, job.convention)


def _rule(slip: float, device: str, tol: float, convention: str = "paper") -> tuple | None:
    """``default_stop``'s (rule, decay) for this slip, device and convention; None where ``tol``
    does not apply to it."""
    key = (slip, device, tol, convention)
    if key not in _RULES:
        try:
            _RULES[key] = default_stop(sweep_world(slip, convention), device, _given_tol(tol))
        except LifelongError:  # a tolerance the device does not take: no job of a plan has it
            _RULES[key] = None
    return _RULES[key]


_RULES: dict[tuple, tuple | None] = {}


# ---------------------------------------------------------------------------------------
# Engines: one futures interface
# ---------------------------------------------------------------------------------------
@contextmanager
def local_executor(jobs: int | None = None) -> Iterator[Executor | None]:
    """Local worker processes for :func:`sweep`: ``jobs`` of them (default one per core).

    Yields ``None`` for one job at a time (the sweep then runs in this process). The workers are
    fresh interpreters ("spawn") that end with this process; on any exception here (Ctrl-C
    included) they are ended at once.
    """
    n = min(os.cpu_count() or 1, 64) if jobs is None else _check.integer(jobs, "jobs", minimum=1, maximum=64)
    if n == 1:
        yield None
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from .experiments import _end_pool, _end_with_parent  # reproduce's worker handling, shared

    pool = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_end_with_parent, initargs=(os.getpid(),))
    try:
        yield pool
    except BaseException:
        _end_pool(pool)
        raise
    pool.shutdown()


#: A scheduler's address: one of Dask's network schemes (``distributed.comm``), then HOST:PORT
#: (an IPv6 host in brackets).
_SCHEDULER = re.compile(r"(tcp|tls|ws|wss|ucx)://([^\s/:\[\]]+|\[[0-9A-Fa-f:.]+\]):\d{1,5}")


@contextmanager
def dask_executor(address: str, *, timeout: float = 30.0) -> Iterator[Executor]:
    """Dask's own :class:`concurrent.futures.Executor` on the existing scheduler at ``address``.

    ``distributed.Client(address).get_executor()``: the jobs run on that scheduler's workers,
    which must have this boolrl installed. The client is closed at the end; on any exception
    here (Ctrl-C included) the jobs not yet done are cancelled.

    Raises
    ------
    ExperimentError
        ``address`` is not a scheduler address (``tcp://HOST:PORT``), Dask's ``distributed`` is
        not installed, or no scheduler answers there within ``timeout`` seconds.
    """
    if not isinstance(address, str) or not _SCHEDULER.fullmatch(address):
        raise ExperimentError(f"scheduler must be a Dask scheduler address such as tcp://HOST:PORT, got {address!r:.80}")
    try:
        from distributed import Client
    except ImportError:
        raise ExperimentError("a Dask scheduler needs the packages dask and distributed: "
                              "pip install 'boolrl[sweep]' (or pip install dask distributed)") from None
    try:
        client = Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ExperimentError(f"scheduler {address}: no Dask scheduler answered there ({exc})") from None
    try:
        executor = client.get_executor(pure=False)  # every job is submitted once; nothing to deduplicate
        try:
            yield executor
        except BaseException:
            executor.shutdown(wait=False)
            raise
        executor.shutdown()
    finally:
        client.close()


# ---------------------------------------------------------------------------------------
# The sweep
# ---------------------------------------------------------------------------------------
_PLAN_FILE = "sweep.json"
_CSV_FILE = "sweep.csv"
_JOBS = "jobs"
_FORMAT = 1
_CSV_HEADER = ["epsilon", "solved_when", "slip", "tasks", "series", "run", "task", "learned", "samples"]


def sweep(out: str | os.PathLike, plan: SweepPlan, *, executor: Executor | None = None,
          progress: bool | None = None, started: Callable[[int, int], None] | None = None) -> dict:
    """Run every job of ``plan`` that ``out`` does not hold yet, then write ``out`` as one finished set.

    Parameters
    ----------
    out : path
        The sweep's folder: new or empty (a new sweep), or a sweep started with the same plan.
    plan : SweepPlan
    executor : concurrent.futures.Executor, optional
        Where the jobs run (:func:`local_executor`, :func:`dask_executor`, or any other);
        ``None``: in this process, one after the other. The files do not depend on it.
    progress : bool or None
        A progress bar over the jobs (None: on stderr when it is a terminal).
    started : callable, optional
        Called as ``started(to_run, done_before)`` once the folder is claimed and read.

    Jobs that give the same numbers (:func:`computed_as`: with slips both devices are one
    stopping rule) are run once and written under each of them: the files are those of a
    run of every job.

    Returns
    -------
    dict
        ``{"out", "jobs", "done_before", "ran", "complete", "seconds"}`` (``ran``: jobs
        finished by this call), and, when there was work, ``"shared"``: how many of them took
        the result of a coinciding job's run instead of running.

    Raises
    ------
    ExperimentError
        ``out`` holds a sweep started with another plan, or another command's set, or a job
        file that is not one; a worker process that died.
    OutputError
        ``out`` cannot be written, or another run holds it.
    """
    if not isinstance(plan, SweepPlan):
        raise ExperimentError(f"plan must be a SweepPlan (boolrl.sweep.make_plan), got {type(plan).__name__}")
    from tqdm.auto import tqdm

    start = time.perf_counter()
    jobs = plan.jobs()
    with claim_out_dir(out) as folder:
        started_plan = _started_plan(folder)
        if started_plan is None:
            _write_started(folder, plan)
        else:
            _same_plan(out, started_plan, plan)
        if _is_complete(folder):
            if started is not None:
                started(0, len(jobs))
            return _summary(folder, jobs, len(jobs), 0, start)
        done = _read_jobs(folder, jobs)
        done_before = len(done)
        # the longest first (D_worst's lifetimes learn 40 tasks; long lifetimes), so the workers end together
        pending = sorted((j for j in jobs if j not in done),
                         key=lambda j: (-j.setting.tasks, SERIES[j.series].distribution != "worst", j))
        # jobs that coincide (computed_as: with slips both devices are one rule) run once, as their computed_as job
        groups: dict[Job, list[Job]] = {}
        for job in pending:
            groups.setdefault(computed_as(job), []).append(job)
        known = {computed_as(job): result for job, result in done.items()}  # a group half done when interrupted
        if started is not None:
            started(len(pending), done_before)
        bar = tqdm(total=len(pending), desc="sweep", unit="job", disable=progress is False)
        try:
            for key in [key for key in groups if key in known]:
                for job in groups.pop(key):
                    _write_job(out, folder, job, known[key])
                    done[job] = known[key]
                    bar.update()
            for key, result in _results(list(groups), executor):
                for job in groups[key]:
                    _write_job(out, folder, job, result)
                    done[job] = result
                    bar.update()
        finally:
            bar.close()
        _write_finished(out, plan, done)
        summary = _summary(folder, jobs, done_before, len(pending), start)
        return {**summary, "shared": len(pending) - len(groups)}


def _results(pending: list[Job], executor: Executor | None) -> Iterator[tuple[Job, JobResult]]:
    """Each pending job with its result, as each finishes (in this process if ``executor`` is None)."""
    if executor is None:
        for job in pending:
            yield job, run_job(job)
        return
    from concurrent.futures.process import BrokenProcessPool

    futures = {executor.submit(run_job, job): job for job in pending}
    try:
        for done in as_completed(futures):
            yield futures[done], JobResult(*done.result())
    except BrokenProcessPool:
        raise ExperimentError("a worker process of the sweep ended unexpectedly (killed, or out of memory?); "
                              "the jobs that finished are kept: rerun the same command to resume") from None


def _summary(folder: Path, jobs: list[Job], done_before: int, ran: int, start: float) -> dict:
    return {"out": str(folder), "jobs": len(jobs), "done_before": done_before, "ran": ran, "complete": True,
            "seconds": round(time.perf_counter() - start, 1)}


# ---------------------------------------------------------------------------------------
# The folder: started, jobs, finished
# ---------------------------------------------------------------------------------------
def _read_json(path: Path) -> Any:
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ExperimentError(f"{path}: cannot be read as a sweep's JSON ({exc})") from None


def _started_plan(folder: Path) -> SweepPlan | None:
    """The plan the sweep in ``folder`` was started with; None for a folder without a boolrl set.

    Raises :class:`ExperimentError` for another command's set or a malformed ``sweep.json``.
    """
    if not (folder / MANIFEST).is_file():
        return None  # new or empty (check_out_dir refuses anything else)
    path = folder / _PLAN_FILE
    if not path.is_file():
        raise ExperimentError(f"--out {folder}: holds another command's result set, not a sweep; "
                              "choose another folder (nothing was changed)")
    data = _read_json(path)
    if not isinstance(data, dict) or data.get("command") != "sweep" or data.get("format") != _FORMAT:
        raise ExperimentError(f"{path}: not a sweep's plan (format {_FORMAT})")
    try:
        plan = data["plan"]
        return make_plan(**{name: plan[name] for name in _FLAGS if name not in ("tol", "convention")},
                         tol=plan.get("tol"), convention=plan.get("convention", "paper"))
    except (KeyError, TypeError, ExperimentError) as exc:
        raise ExperimentError(f"{path}: not a sweep's plan ({exc})") from None


def _same_plan(out: Any, started: SweepPlan, plan: SweepPlan) -> None:
    differ = [name for name in _FLAGS if getattr(started, name) != getattr(plan, name)]
    if differ:
        raise ExperimentError(
            f"--out {out}: this sweep was started with {started.flags(differ)}, not {plan.flags(differ)}; "
            "rerun with the folder's flags (or without them) to resume it, or choose another --out "
            "(nothing was changed)")


def _is_complete(folder: Path) -> bool:
    data = _read_json(folder / _PLAN_FILE)
    return data.get("complete") is True


def _write_started(folder: Path, plan: SweepPlan) -> None:
    """A new sweep's folder: the plan, not complete, and an empty ``jobs/``."""
    with output_set(folder) as tmp:
        write_file(tmp / _PLAN_FILE, _dumps({"command": "sweep", "format": _FORMAT, "complete": False,
                                             "plan": plan.to_json()}))
        (tmp / _JOBS).mkdir()


def _dumps(data: Any) -> str:
    return json.dumps(data, indent=1, ensure_ascii=False) + "\n"


def _write_job(out: Any, folder: Path, job: Job, result: JobResult) -> None:
    """One job's result, whole or not at all: written to a hidden name in ``jobs/``, then renamed."""
    final = folder / _JOBS / job.file_name
    tmp = final.with_name(f".{final.name}.partial")
    try:
        write_file(tmp, _dumps({"job": job.to_json(), "samples": list(result.samples),
                                "learned": list(result.learned)}))
        os.replace(tmp, final)
    except OSError as exc:
        raise OutputError(f"--out {out}: could not write {_JOBS}/{final.name}: {exc.strerror or exc} "
                          "(the jobs written before it are kept)") from None


def _read_jobs(folder: Path, jobs: list[Job]) -> dict[Job, JobResult]:
    """The results ``folder/jobs`` holds for ``jobs`` (a file of another job is an error)."""
    done = {}
    for job in jobs:
        path = folder / _JOBS / job.file_name
        if not path.is_file():
            continue
        data = _read_json(path)
        result = _job_result(data, job) if isinstance(data, dict) and data.get("job") == job.to_json() else None
        if result is None:
            raise ExperimentError(f"{path}: not the result of the job its name says; delete it and rerun "
                                  "to run that job again")
        done[job] = result
    return done


def _job_result(data: dict, job: Job) -> JobResult | None:
    samples, learned = data.get("samples"), data.get("learned")
    n = job.setting.tasks
    if not (isinstance(samples, list) and isinstance(learned, list) and len(samples) == len(learned) == n):
        return None
    if not all(type(x) is int and x >= 0 for x in samples) or not all(type(x) is bool for x in learned):
        return None
    return JobResult(tuple(samples), tuple(learned))


def _write_finished(out: Any, plan: SweepPlan, done: dict[Job, JobResult]) -> None:
    """Replace the running sweep's folder by the finished set: JSON (plan, totals, verdict) and CSV."""
    result = SweepResult.from_jobs(plan, done)
    rows = []
    for job in plan.jobs():
        s, r = job.setting, done[job]
        rows += [[repr(s.epsilon), s.solved_when, repr(s.slip), s.tasks, job.series, job.lifetime, t, int(learned),
                  samples] for t, (samples, learned) in enumerate(zip(r.samples, r.learned))]
    text = io.StringIO(newline="")
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(_CSV_HEADER)
    writer.writerows(rows)
    with output_set(out) as tmp:  # out is claimed by sweep(): this reuses the claim
        write_file(tmp / _CSV_FILE, text.getvalue())
        write_file(tmp / _PLAN_FILE, _dumps({"command": "sweep", "format": _FORMAT, "complete": True,
                                             "plan": plan.to_json(), "totals": result.totals(),
                                             "verdict": result.verdict()}))


# ---------------------------------------------------------------------------------------
# A finished sweep, read back
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SweepResult:
    """A finished sweep's numbers.

    Attributes
    ----------
    plan : SweepPlan
    samples : dict
        ``{(setting, series): int array (runs, tasks)}``: samples spent on each task.
    learned : dict
        ``{(setting, series): bool array (runs, tasks)}``: whether each task was learned.
    """

    plan: SweepPlan
    samples: dict
    learned: dict

    @classmethod
    def from_jobs(cls, plan: SweepPlan, done: Mapping[Job, JobResult]) -> "SweepResult":
        samples, learned = {}, {}
        for setting in plan.settings():
            for name in plan.series:
                results = [done[Job(setting, name, r, plan.seed, plan.tol, plan.convention)] for r in range(plan.runs)]
                samples[setting, name] = np.array([x.samples for x in results], dtype=np.int64)
                learned[setting, name] = np.array([x.learned for x in results], dtype=bool)
        return cls(plan, samples, learned)

    def panels(self) -> dict[str, dict[str, np.ndarray]]:
        """``{setting title: {series: samples (runs, tasks)}}``, for :func:`boolrl.plotting.verdict_map`."""
        return {s.title: {name: self.samples[s, name] for name in self.plan.series} for s in self.plan.settings()}

    def totals(self) -> list[dict]:
        """Per setting and series: samples per lifetime and tasks learned, mean and std over lifetimes."""
        out = []
        for (setting, name), samples in self.samples.items():
            total, learned = samples.sum(axis=1), self.learned[setting, name].sum(axis=1)
            out.append({**_setting_json(setting), "series": name, "samples_mean": float(total.mean()),
                        "samples_std": float(total.std()), "learned_mean": float(learned.mean())})
        return out

    def verdict(self) -> list[dict]:
        """The verdict table: per setting, :data:`REFERENCE` against each baseline series.

        Each row: the setting, ``baseline``, the mean and std over lifetimes of both series'
        total samples, and ``crossover`` (:func:`boolrl.plotting.crossover_task`: the first task
        from which the reference's mean cumulative samples stay at or below the baseline's to
        the lifetime's end; None: never). Empty unless the plan has the reference and a baseline.
        """
        from .plotting import verdict_rows

        rows = []
        for setting, panel in zip(self.plan.settings(), self.panels().values()):
            rows += [{**_setting_json(setting), **row} for row in verdict_rows(panel, REFERENCE, self._baselines())]
        return rows

    def _baselines(self) -> list[str]:
        return [name for name in self.plan.series if SERIES[name].baseline]


def _setting_json(setting: Setting) -> dict:
    return {"epsilon": setting.epsilon, "solved_when": setting.solved_when, "slip": setting.slip,
            "tasks": setting.tasks}


def read_sweep(folder: str | os.PathLike) -> SweepResult:
    """Read a finished sweep's folder (``sweep.json`` and ``sweep.csv``), checking every row.

    Raises
    ------
    ExperimentError
        The folder holds no sweep, an unfinished one (the message says how many jobs are
        done), or a CSV whose rows do not fill the plan exactly (the message names the line).
    """
    folder = Path(folder)
    plan = _started_plan(folder) if folder.is_dir() else None
    if plan is None:
        raise ExperimentError(f"{folder}: holds no sweep (no {_PLAN_FILE} in a boolrl result set)")
    if not _is_complete(folder):
        done = len(_read_jobs(folder, plan.jobs()))
        raise ExperimentError(f"{folder}: the sweep is not finished ({done} of {len(plan.jobs())} jobs done); "
                              "rerun the sweep command to finish it")
    return SweepResult.from_jobs(plan, _read_csv(folder / _CSV_FILE, plan))


def _read_csv(path: Path, plan: SweepPlan) -> dict[Job, JobResult]:
    jobs = {(repr(j.setting.epsilon), j.setting.solved_when, repr(j.setting.slip), str(j.setting.tasks), j.series,
             str(j.lifetime)): j for j in plan.jobs()}
    cells: dict[Job, dict[int, tuple[bool, int]]] = {}
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.reader(f)
            if next(reader, None) != _CSV_HEADER:
                raise ExperimentError(f"{path}: not a sweep's CSV (expected the header {','.join(_CSV_HEADER)})")
            for row in reader:
                where = f"{path}, line {reader.line_num}"
                if len(row) != len(_CSV_HEADER):
                    raise ExperimentError(f"{where}: expected {len(_CSV_HEADER)} fields, got {len(row)}")
                job = jobs.get(tuple(row[:6]))
                if job is None:
                    raise ExperimentError(f"{where}: a setting, series or run the plan does not have")
                task, learned, samples = (_count(text, name, where) for text, name in zip(row[6:], _CSV_HEADER[6:]))
                if learned > 1:
                    raise ExperimentError(f"{where}: learned must be 0 or 1, got {learned}")
                if task >= job.setting.tasks:
                    raise ExperimentError(f"{where}: task {task} is beyond the lifetime's {job.setting.tasks} tasks")
                if task in cells.setdefault(job, {}):
                    raise ExperimentError(f"{where}: {job.series}, {job.setting.title}, lifetime {job.lifetime}, "
                                          f"task {task} appears twice")
                cells[job][task] = (bool(learned), samples)
    except OSError as exc:
        raise ExperimentError(f"{path}: cannot read it: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ExperimentError(f"{path}: not a sweep's CSV ({exc})") from None
    out = {}
    for job in plan.jobs():
        rows = cells.get(job, {})
        if len(rows) != job.setting.tasks:
            raise ExperimentError(f"{path}: {job.series}, {job.setting.title}, lifetime {job.lifetime} has "
                                  f"{len(rows)} of its {job.setting.tasks} tasks")
        out[job] = JobResult(tuple(rows[t][1] for t in range(len(rows))), tuple(rows[t][0] for t in range(len(rows))))
    return out


def _count(text: str, name: str, where: str) -> int:
    if not text.isascii() or not text.isdigit() or len(text) > 18:
        raise ExperimentError(f"{where}: {name} must be a non-negative integer, got {text!r:.40}")
    return int(text)


def report(folder: str | os.PathLike, plan: SweepPlan | None = None) -> str:
    """The verdict table of the finished sweep in ``folder``, as Markdown (:func:`boolrl.plotting.verdict_markdown`).

    With ``plan``, the folder's sweep must have been made with it (else :class:`ExperimentError`).
    """
    from .plotting import verdict_markdown

    result = read_sweep(folder)
    if plan is not None:
        _same_plan(folder, result.plan, plan)
    rows = result.verdict()
    if not rows:
        raise ExperimentError(f"{folder}: the sweep has no verdict table: it needs the series {REFERENCE!r} and "
                              f"a baseline ({', '.join(n for n, s in SERIES.items() if s.baseline)})")
    return verdict_markdown([{**row, "setting": Setting(row["epsilon"], row["solved_when"], row["slip"],
                                                        row["tasks"]).title} for row in rows], REFERENCE)
