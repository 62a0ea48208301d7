"""Lifelong transfer through composition (paper §4.2, Algorithm 1).

A lifelong agent meets tasks one after another. It keeps a :class:`SkillLibrary` of the
tasks it has learned (their vectors, names and learned EVFs). For each new task ``T`` it
asks the sum-of-products method for an expression over the library; if the expression
evaluates to ``T`` and every desired goal of ``T`` is desired by some learned task (so the
library knows ``Q̄_MAX`` there, GUIDE §2), the task is solved zero-shot by composing
EVFs. Otherwise it is learned with goal-oriented Q-learning and added to the library.

This module holds the library (with safe save/load), the paper's three task
distributions, Algorithm 1 (:func:`run_lifelong`) and the MaxQInit baseline
(:func:`run_maxqinit`).
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import tempfile
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .evf import EVF
from .learning import UntilClose, UntilGreedyOptimal, goql, maxq_init, q_learning
from .logic import compose_products, library_evfs, products_text, solvable
from .planning import evaluate, solve_evf, solve_q
from .tasks import Task, base_tasks
from .world import FourRooms, WorldSpec

__all__ = [
    "LibraryError",
    "SkillLibrary",
    "TaskDistribution",
    "d_sampled",
    "d_best",
    "d_worst",
    "make_distribution",
    "DISTRIBUTIONS",
    "LifelongRun",
    "Decision",
    "MASK",
    "plan_lifelong",
    "run_lifelong",
    "run_maxqinit",
    "few_shot_init",
    "default_stop",
    "zeroshot_experiment",
    "rollout_returns",
]

FORMAT = "boolrl-skill-library"
FORMAT_VERSION = 1


class LibraryError(ValueError):
    """A skill library that cannot be built, saved or loaded as asked."""


# ---------------------------------------------------------------------------------------
# Task distributions (paper §4.2)
# ---------------------------------------------------------------------------------------
class TaskDistribution:
    """A seeded, endless stream of tasks: a fixed ``prefix``, then ``D_sampled``.

    ``D_sampled`` desires each goal independently with probability ½, i.e. the task is
    uniform over all ``2^|G|`` tasks. Iterating twice over the same distribution gives
    the same tasks (each iteration restarts the stream from the seed).

    Parameters
    ----------
    n_goals : int
    prefix : sequence of Task
        Tasks served first (the base tasks for ``D_best``, single-goal tasks for ``D_worst``).
    seed : int or numpy.random.SeedSequence
        Seeds the sampled part.
    name : str
    """

    def __init__(self, n_goals: int, prefix: list[Task], seed: int | np.random.SeedSequence | None, name: str):
        self.n_goals = int(n_goals)
        self.prefix = list(prefix)
        self.seed = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        self.name = name

    def __iter__(self) -> Iterator[Task]:
        yield from self.prefix
        rng = np.random.default_rng(self.seed)
        while True:
            yield Task(rng.random(self.n_goals) < 0.5)

    def take(self, n: int) -> list[Task]:
        """The first ``n`` tasks."""
        if n < 0:
            raise LibraryError(f"cannot take a negative number of tasks ({n})")
        it = iter(self)
        return [next(it) for _ in range(n)]

    def __repr__(self) -> str:
        return f"TaskDistribution({self.name!r}, n_goals={self.n_goals}, prefix={len(self.prefix)})"


def d_sampled(n_goals: int, seed: int | np.random.SeedSequence | None = None) -> TaskDistribution:
    """``D_sampled``: every task's goals chosen uniformly at random (each with probability ½)."""
    return TaskDistribution(n_goals, [], seed, "sampled")


def d_best(n_goals: int, seed: int | np.random.SeedSequence | None = None) -> TaskDistribution:
    """``D_best``: first the ``⌈log2(|G|+1)⌉`` base tasks (:func:`boolrl.base_tasks`), then ``D_sampled``."""
    return TaskDistribution(n_goals, base_tasks(n_goals), seed, "best")


def d_worst(n_goals: int, seed: int | np.random.SeedSequence | None = None) -> TaskDistribution:
    """``D_worst``: first ``|G|`` single-goal tasks, each a goal not used before (in a seeded
    random order), then ``D_sampled``. None of the first ``|G|`` tasks is a Boolean
    combination of the earlier ones, so the agent must learn every one of them."""
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    order_seed, rest_seed = ss.spawn(2)
    order = np.random.default_rng(order_seed).permutation(n_goals)
    prefix = [Task(np.arange(n_goals) == g) for g in order]
    return TaskDistribution(n_goals, prefix, rest_seed, "worst")


DISTRIBUTIONS = {"best": d_best, "sampled": d_sampled, "worst": d_worst}


def make_distribution(name: str, n_goals: int, seed: int | np.random.SeedSequence | None = None) -> TaskDistribution:
    """The distribution called ``name`` (``"best"``, ``"sampled"`` or ``"worst"``)."""
    if name not in DISTRIBUTIONS:
        raise LibraryError(f"unknown distribution {name!r}; choose one of {sorted(DISTRIBUTIONS)}")
    return DISTRIBUTIONS[name](n_goals, seed)


# ---------------------------------------------------------------------------------------
# The skill library
# ---------------------------------------------------------------------------------------
def _spec_to_json(spec: WorldSpec) -> dict:
    return {"layout": spec.layout, "goals": [list(g) for g in spec.goals],
            "slip_prob": spec.slip_prob, "gamma": spec.gamma}


def _digest(bits: np.ndarray, values: np.ndarray) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(bits, dtype=np.uint8).tobytes())
    h.update(np.ascontiguousarray(values, dtype="<f8").tobytes())
    return h.hexdigest()


class SkillLibrary:
    """The tasks a lifelong agent has learned: names, task vectors and learned EVFs.

    Parameters
    ----------
    env : FourRooms
        The world every skill belongs to; EVFs of other worlds are refused.
    """

    def __init__(self, env: FourRooms):
        self.env = env
        self.spec = env.spec_key
        self._names: list[str] = []
        self._tasks: list[Task] = []
        self._evfs: list[EVF] = []

    # contents -----------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self._names)

    @property
    def names(self) -> list[str]:
        return list(self._names)

    @property
    def tasks(self) -> dict[str, Task]:
        """name → Task, in the order learned."""
        return dict(zip(self._names, self._tasks))

    @property
    def evfs(self) -> dict[str, EVF]:
        """name → learned EVF (as stored, without library bounds)."""
        return dict(zip(self._names, self._evfs))

    def next_name(self) -> str:
        """``M0``, ``M1``, … — the default name of the next skill."""
        return f"M{len(self)}"

    def add(self, task: Task, evf: EVF, name: str | None = None) -> str:
        """Add a learned skill; returns its name."""
        name = self.next_name() if name is None else name
        if not isinstance(name, str) or not name.isidentifier() or name.startswith("__"):
            raise LibraryError(f"skill name {name!r} must be an identifier (letters, digits, _), not a dunder")
        if name in self._names:
            raise LibraryError(f"the library already has a skill called {name!r}")
        if not isinstance(task, Task) or task.n_goals != len(self.spec.goals):
            raise LibraryError(f"task must be a Task over the world's {len(self.spec.goals)} goals")
        if not isinstance(evf, EVF) or evf.spec != self.spec:
            raise LibraryError("the EVF belongs to a different world (map, goals, slips or γ)")
        self._names.append(name)
        self._tasks.append(task)
        self._evfs.append(evf)
        return name

    def covered(self) -> np.ndarray:
        """Bool (G,): the goals some learned task desires (where the library knows Q̄_MAX)."""
        out = np.zeros(len(self.spec.goals), dtype=bool)
        for t in self._tasks:
            out |= t.bits
        return out

    # persistence --------------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> Path:
        """Write the library to ``path`` (a ``.npz`` holding the arrays and JSON metadata).

        The file is written to a temporary name in the same folder and renamed over
        ``path`` only when complete, so a crash never leaves a half-written library and
        an existing file is replaced atomically. No pickles are used.
        """
        path = Path(path)
        S, G, A = self.env.n_states, len(self.spec.goals), 5
        values = np.stack([e.values for e in self._evfs]) if self._evfs else np.zeros((0, S, G, A))
        bits = np.stack([t.bits for t in self._tasks]) if self._tasks else np.zeros((0, G), dtype=bool)
        meta = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "world": _spec_to_json(self.spec),
            "names": self._names,
            "shape": list(values.shape),
            "sha256": _digest(bits, values),
        }
        buf = io.BytesIO()
        np.savez_compressed(buf, values=values.astype("<f8"), bits=bits.astype(np.uint8),
                            meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8))
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(buf.getvalue())
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        return path

    @classmethod
    def load(cls, path: str | os.PathLike, env: FourRooms) -> "SkillLibrary":
        """Read a library saved by :meth:`save` for the world ``env``.

        A truncated or corrupt file, a tampered array, an unknown format version or a
        library of another world raises :class:`LibraryError`; nothing is changed.
        """
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                names_in = set(z.files)
                if not {"values", "bits", "meta"} <= names_in:
                    raise LibraryError(f"{path} is not a boolrl skill library (missing arrays)")
                meta = json.loads(bytes(z["meta"]).decode())
                values = z["values"]
                bits = z["bits"]
        except LibraryError:
            raise
        except FileNotFoundError:
            raise LibraryError(f"no library file at {path}") from None
        except (OSError, ValueError, zipfile.BadZipFile, EOFError, KeyError, UnicodeDecodeError) as exc:
            raise LibraryError(f"{path} is truncated or corrupt ({type(exc).__name__}: {exc})") from None

        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise LibraryError(f"{path} is not a boolrl skill library")
        if meta.get("version") != FORMAT_VERSION:
            raise LibraryError(f"{path} has format version {meta.get('version')!r}; this boolrl reads {FORMAT_VERSION}")
        if meta.get("world") != _spec_to_json(env.spec_key):
            raise LibraryError(f"{path} was saved for a different world (map, goals, slips or γ differ)")
        names = meta.get("names")
        K = len(names) if isinstance(names, list) else -1
        S, G = env.n_states, env.n_goals
        if values.shape != (K, S, G, 5) or bits.shape != (K, G) or list(values.shape) != meta.get("shape"):
            raise LibraryError(f"{path} has arrays of the wrong shape for this world")
        if _digest(bits, values) != meta.get("sha256"):
            raise LibraryError(f"{path} has been modified: its checksum does not match")
        if bits.dtype != np.uint8 or not np.isin(bits, (0, 1)).all():
            raise LibraryError(f"{path} has a malformed task table")

        lib = cls(env)
        spec = env.spec_key
        for name, b, v in zip(names, bits, values):
            lib.add(Task(b.astype(bool)), EVF(v, spec), name=name)
        return lib

    def __repr__(self) -> str:
        return f"SkillLibrary({len(self)} skills: {', '.join(self._names)})"





# ---------------------------------------------------------------------------------------
# Algorithm 1
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class LifelongRun:
    """One lifetime of a lifelong agent: what happened at each task, in order.

    Attributes
    ----------
    tasks : list of Task
    learned : list of bool
        True when the task was learned (and added to the library), False when composed.
    samples : list of int
        Environment transitions spent on the task (0 when composed).
    expressions : list of str
        For a composed task, the expression over the library (``products_text``); for a learned
        one, the name it was stored under.
    returns : list of float
        Exact expected discounted return of the greedy policy used for the task, averaged
        over start states (:func:`boolrl.evaluate`).
    optimal : list of float
        The optimal return, averaged over start states.
    library : SkillLibrary or None
        The library at the end of the lifetime (None for the MaxQInit baseline).
    """

    tasks: list
    learned: list
    samples: list
    expressions: list
    returns: list
    optimal: list
    library: "SkillLibrary | None"

    def to_json(self) -> dict:
        return {
            "learned": [bool(x) for x in self.learned],
            "samples": [int(x) for x in self.samples],
            "expressions": list(self.expressions),
            "returns": [round(float(x), 12) for x in self.returns],
            "optimal": [round(float(x), 12) for x in self.optimal],
        }


def default_stop(env: FourRooms) -> tuple:
    """The stopping rule used to count samples-to-solve, and the matching step-size decay.

    Deterministic world: :class:`UntilClose` with ``tol = 1e-3`` checked every 100 samples
    (with α = 1 the learned table is then exactly the planner's: in this world table
    entries are powers of γ and the nearest distinct ones differ by far more than 1e-3).
    With slips a sampled table never gets within 1e-3 in reasonable time, so a task counts
    as solved once its greedy policy does as well as the exact ``Q̄*``'s greedy policy from
    every start (within 0.01; ``UntilGreedyOptimal(reference="planner")`` — with slips no
    greedy-over-goals policy reaches ``V*``), with a decaying step size ``α_n = n^(-0.5)``.
    (Measured on the base tasks at slip 0.1: about 15–20 thousand samples with ε = 1; a
    tolerance of 1e-3 is rarely met within a million samples, because sampling noise keeps
    near-tied actions flipping.)
    """
    if env.slip_prob == 0:
        return UntilClose(tol=1e-3, every=100, max_samples=1_000_000), 0.0
    return UntilGreedyOptimal(every=500, tol=1e-2, max_samples=1_000_000, reference="planner"), 0.5


class Decision(NamedTuple):
    """Algorithm 1's decision for one task."""

    learn: bool  #: True: learn the task and add it to the library; False: compose it
    label: str  #: the skill name it is stored under, or the expression it is composed by
    products: Any = None  #: the sum of products it is composed by (composed tasks only)


#: The label of a task composed by masking Q̄_MAX (``test="coverage"``).
MASK = "mask: Q̄_MAX at the desired goals"


def plan_lifelong(tasks: list[Task], names: list[str] | None = None, *,
                  minimise: bool = False, test: str = "sop") -> list[Decision]:
    """Algorithm 1's decisions for a sequence of tasks, one :class:`Decision` each.

    ``test="sop"`` (default) is the paper's: compose when the sum of products over the
    learned tasks evaluates to the task *and* every desired goal is covered
    (:func:`boolrl.solvable`). ``test="coverage"`` is the goal-set view (beyond the
    paper; Terrés-Caballero & van Hoof 2026): since every task's EVF is ``Q̄_MAX`` masked
    goal by goal, coverage alone suffices, and the task is composed as
    ``T[g] · Q̄_MAX(·, g, ·)`` (label :data:`MASK`).

    ``minimise=False`` (default) writes each composed task's sum of products with the
    fast greedy grouping: correct, though a few products longer than the minimum that
    :func:`boolrl.sop` finds by default, and many times cheaper over a lifetime.

    Whether a task can be composed depends only on the task vectors already learned (the
    sum of products and the coverage check of :func:`boolrl.solvable`), never on the
    learned values, so the whole lifetime's decisions are known before any learning —
    which lets :func:`run_lifelong` learn all of a batch of lifetimes' tasks in one
    lockstep batch.
    """
    if test not in ("sop", "coverage"):
        raise LibraryError(f"test must be 'sop' or 'coverage', got {test!r}")
    learned: dict[str, Task] = {}
    covered = None
    out = []
    for i, task in enumerate(tasks):
        if test == "coverage":
            if covered is not None and not (task.bits & ~covered).any():
                out.append(Decision(False, MASK))
                continue
            name = names[i] if names else f"M{len(learned)}"
            learned[name] = task
            covered = task.bits.copy() if covered is None else covered | task.bits
            out.append(Decision(True, name))
            continue
        check = solvable(task, learned, minimise=minimise, symbolic=False)
        if check.ok:
            out.append(Decision(False, products_text(check.products), check.products))
        else:
            name = names[i] if names else f"M{len(learned)}"
            learned[name] = task
            out.append(Decision(True, name))
    return out


def few_shot_init(library: SkillLibrary, task: Task) -> tuple[np.ndarray, np.ndarray]:
    """The best start the library allows for learning a task it cannot compose (beyond the paper).

    For every goal some learned task desires, the library knows ``Q̄_MAX(·, g, ·)`` (the
    OR of the library), and the task's EVF there is exactly ``r_T(g) · Q̄_MAX(·, g, ·)``
    (GUIDE §2) — the composition restricted to the goals the library can express. Goals
    no learned task desires start at 0 and are learned.

    Returns
    -------
    init : ndarray (S, G, A)
    known : ndarray of bool (G,)
        The covered goals, which the learner treats as already seen.
    """
    if len(library) == 0:
        S, G = library.env.n_states, library.env.n_goals
        return np.zeros((S, G, 5)), np.zeros(G, dtype=bool)
    upper = np.max(np.stack([e.values for e in library.evfs.values()]), axis=0)
    covered = library.covered()
    init = upper * (task.bits & covered)[None, :, None]
    return init, covered


def _run_seed(seed: int, run: int, *key: int) -> np.random.SeedSequence:
    return np.random.SeedSequence(seed, spawn_key=(run, *key))


def _mean_return(env: FourRooms, task: Task, policy: np.ndarray) -> float:
    return float(evaluate(env, task, policy).mean())


def _optimal_return(env: FourRooms, task: Task, cache: dict) -> float:
    key = task.bits.tobytes()
    if key not in cache:
        cache[key] = float(solve_q(env, task).max(axis=1).mean())
    return cache[key]


def _lifetimes(env: FourRooms, distribution: str, runs: int, tasks: int, seed: int, stop, alpha_decay):
    """Checked arguments, the stopping rule and step-size decay, and each run's tasks."""
    if runs < 1 or tasks < 0:
        raise LibraryError(f"runs must be ≥ 1 and tasks ≥ 0, got runs={runs}, tasks={tasks}")
    d_stop, d_decay = default_stop(env)
    stop = d_stop if stop is None else stop
    alpha_decay = d_decay if alpha_decay is None else alpha_decay
    task_lists = [make_distribution(distribution, env.n_goals, _run_seed(seed, r, 0)).take(tasks) for r in range(runs)]
    return stop, alpha_decay, task_lists


def run_lifelong(
    env: FourRooms,
    distribution: str = "sampled",
    *,
    runs: int = 1,
    tasks: int = 50,
    seed: int = 0,
    few_shot: bool = False,
    test: str = "sop",
    epsilon: float = 0.5,
    stop=None,
    alpha_decay: float | None = None,
    progress: bool | None = None,
) -> list[LifelongRun]:
    """Algorithm 1 of the paper, ``runs`` independent lifetimes of ``tasks`` tasks each.

    For each task ``T`` of the distribution: if :func:`boolrl.solvable` says the library
    solves it (sum of products evaluates to ``T`` and every desired goal is covered), its
    EVF is composed from the library with no samples; otherwise it is learned with
    goal-oriented Q-learning until the stopping rule fires, and added to the library.

    Parameters
    ----------
    env : FourRooms
    distribution : "best", "sampled" or "worst"
    runs, tasks : int
        Lifetimes, and tasks per lifetime.
    seed : int
        Run ``r`` draws its tasks from ``SeedSequence(seed, spawn_key=(r, 0))`` and learns its
        ``t``-th task with ``SeedSequence(seed, spawn_key=(r, 1, t))``; the MaxQInit baseline
        (:func:`run_maxqinit`) uses the same seeds, so both meet the same tasks.
    few_shot : bool
        Start learning from :func:`few_shot_init` instead of zeros (beyond the paper).
    test : "sop" or "coverage"
        When a task counts as composable (see :func:`plan_lifelong`): the paper's test,
        or the goal-set view's coverage test (beyond the paper).
    epsilon : float
        GOQL's exploration rate.
    stop, alpha_decay :
        Stopping rule and step-size decay; default :func:`default_stop`.
    """
    stop, alpha_decay, task_lists = _lifetimes(env, distribution, runs, tasks, seed, stop, alpha_decay)
    plans = [plan_lifelong(tl, test=test) for tl in task_lists]
    libraries = [SkillLibrary(env) for _ in range(runs)]
    samples = [[0] * tasks for _ in range(runs)]
    learned_evf: dict[tuple[int, int], EVF] = {}

    # Learning phase. Without few-shot every learning job is independent of the others,
    # so all of them run as one lockstep batch; with few-shot the k-th learned task of a
    # lifetime starts from the k earlier ones, so jobs are batched by k.
    jobs = [(r, t) for r in range(runs) for t in range(tasks) if plans[r][t].learn]
    waves: list[list[tuple[int, int]]] = []
    if few_shot:
        by_rank: dict[int, list] = {}
        for r in range(runs):
            for k, t in enumerate(t for t in range(tasks) if plans[r][t].learn):
                by_rank.setdefault(k, []).append((r, t))
        waves = [by_rank[k] for k in sorted(by_rank)]
    elif jobs:
        waves = [jobs]
    for wave in waves:
        inits, knowns = [], []
        for r, t in wave:
            if few_shot:
                init, known = few_shot_init(libraries[r], task_lists[r][t])
            else:
                init, known = np.zeros((env.n_states, env.n_goals, 5)), np.zeros(env.n_goals, dtype=bool)
            inits.append(init)
            knowns.append(known)
        result = goql(
            env, [task_lists[r][t] for r, t in wave], runs=len(wave),
            seed=[_run_seed(seed, r, 1, t) for r, t in wave], epsilon=epsilon, stop=stop,
            alpha_decay=alpha_decay, init=np.stack(inits), known_goals=np.stack(knowns), progress=progress,
        )
        for i, (r, t) in enumerate(wave):
            samples[r][t] = int(result.samples[i])
            learned_evf[(r, t)] = result.evfs[i]
            if few_shot:
                libraries[r].add(task_lists[r][t], result.evfs[i], name=plans[r][t].label)
    if not few_shot:
        for r, t in jobs:
            libraries[r].add(task_lists[r][t], learned_evf[(r, t)], name=plans[r][t].label)

    # Composition and evaluation phase: replay each lifetime with its final library; a
    # composed task only ever uses skills learned before it.
    out, opt_cache = [], {}
    for r in range(runs):
        lib, rets, opts = libraries[r], [], []
        for t, task in enumerate(task_lists[r]):
            decision = plans[r][t]
            if decision.learn:
                evf = learned_evf[(r, t)]
            else:
                so_far = library_evfs({n: e for n, e in lib.evfs.items() if n in _names_before(plans[r], t)})
                if decision.label == MASK:
                    upper = next(iter(so_far.values())).upper
                    evf = EVF(upper * task.bits[None, :, None], env.spec_key)
                else:
                    evf = compose_products(decision.products, so_far)
            rets.append(_mean_return(env, task, evf.policy()))
            opts.append(_optimal_return(env, task, opt_cache))
        out.append(LifelongRun(task_lists[r], [d.learn for d in plans[r]], samples[r], [d.label for d in plans[r]],
                               rets, opts, lib))
    return out


def _names_before(plan: list[Decision], t: int) -> set[str]:
    return {d.label for d in plan[:t] if d.learn}


def run_maxqinit(
    env: FourRooms,
    distribution: str = "sampled",
    *,
    runs: int = 1,
    tasks: int = 50,
    seed: int = 0,
    epsilon: float = 0.5,
    stop=None,
    alpha_decay: float | None = None,
    progress: bool | None = None,
) -> list[LifelongRun]:
    """The paper's baseline: Q-learning with MaxQInit (Abel et al. 2018) on the same tasks.

    Every task is learned with Q-learning, starting from the element-wise max of the
    Q-tables learned for the earlier tasks of the lifetime (zeros for the first). Same
    distribution, seeds and stopping rule as :func:`run_lifelong` (the rule compares with
    the exact ``Q*`` instead of ``Q̄*``).
    """
    stop, alpha_decay, task_lists = _lifetimes(env, distribution, runs, tasks, seed, stop, alpha_decay)
    qs: list[list[np.ndarray]] = [[] for _ in range(runs)]
    samples = [[0] * tasks for _ in range(runs)]
    for t in range(tasks):
        inits = [maxq_init(qs[r]) if qs[r] else np.zeros((env.n_states, 5)) for r in range(runs)]
        result = q_learning(
            env, [task_lists[r][t] for r in range(runs)], runs=runs,
            seed=[_run_seed(seed, r, 1, t) for r in range(runs)], epsilon=epsilon, stop=stop,
            alpha_decay=alpha_decay, init=np.stack(inits), progress=progress,
        )
        for r in range(runs):
            samples[r][t] = int(result.samples[r])
            qs[r].append(result.q[r])
    out, opt_cache = [], {}
    for r in range(runs):
        rets = [_mean_return(env, task, q.argmax(axis=1)) for task, q in zip(task_lists[r], qs[r])]
        opts = [_optimal_return(env, task, opt_cache) for task in task_lists[r]]
        out.append(LifelongRun(task_lists[r], [True] * tasks, samples[r], [""] * tasks, rets, opts, None))
    return out


# ---------------------------------------------------------------------------------------
# Zero-shot composition after the base tasks (the paper's Figure 2)
# ---------------------------------------------------------------------------------------
def rollout_returns(env: FourRooms, task: Task, policy: np.ndarray, episodes: int,
                    rng: np.random.Generator) -> np.ndarray:
    """Discounted returns of ``episodes`` simulated episodes from uniform random starts, shape (episodes,).

    All episodes advance together, sampled from the exact tabular model; an episode ends
    when the policy chooses STAY on a goal or after ``env.max_steps`` steps.
    """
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


def zeroshot_experiment(
    env: FourRooms,
    *,
    tasks: int = 50,
    seed: int = 0,
    episodes: int = 1000,
    learn: bool | None = None,
    epsilon: float = 0.5,
    progress: bool | None = None,
) -> dict:
    """The paper's Figure 2: compose 50 random tasks from the six base tasks; compare with optimal.

    The base tasks' EVFs are learned with GOQL (``learn=True``, the default in the
    deterministic world) or taken from the exact planner (``learn=False``, the default
    with slips, so that the gap measured is composition's alone and not learning error).
    Each random task (uniform over all ``2^|G|`` tasks) is written as a sum of products
    of the bases and composed zero-shot.

    Returns
    -------
    dict with ``"tasks"``: a list of ``{"expression", "optimal", "composed"}`` (exact
    expected discounted returns averaged over start states) plus ``"optimal_mc"`` and
    ``"composed_mc"`` (mean return over ``episodes`` simulated episodes from random
    starts, as the paper measured), and ``"base_samples"`` (samples spent learning the
    bases, 0 when planned).
    """
    learn = env.slip_prob == 0 if learn is None else learn
    bases = base_tasks(env.n_goals)
    names = [chr(ord("A") + i) for i in range(len(bases))]
    if learn:
        stop, decay = default_stop(env)
        res = goql(env, bases, runs=len(bases), seed=[_run_seed(seed, i, 2) for i in range(len(bases))],
                   epsilon=epsilon, stop=stop, alpha_decay=decay, progress=progress)
        evfs, base_samples = res.evfs, [int(x) for x in res.samples]
    else:
        evfs, base_samples = [solve_evf(env, b) for b in bases], [0] * len(bases)
    library = library_evfs(dict(zip(names, evfs)))
    learned_tasks = dict(zip(names, bases))
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(10**6,)))
    rows = []
    for _ in range(tasks):
        task = Task(rng.random(env.n_goals) < 0.5)
        check = solvable(task, learned_tasks, symbolic=False)
        if not check.ok:  # pragma: no cover — the base tasks span every task
            raise LibraryError(f"the base tasks failed to express a task: {check.reason}")
        composed = compose_products(check.products, library)
        q_opt = solve_q(env, task)
        opt_pol, comp_pol = q_opt.argmax(axis=1), composed.policy()
        rows.append({
            "task": "".join("1" if b else "0" for b in task.bits),
            "expression": products_text(check.products),
            "optimal": float(evaluate(env, task, opt_pol).mean()),
            "composed": float(evaluate(env, task, comp_pol).mean()),
            "optimal_mc": float(rollout_returns(env, task, opt_pol, episodes, rng).mean()),
            "composed_mc": float(rollout_returns(env, task, comp_pol, episodes, rng).mean()),
        })
    return {"slip_prob": env.slip_prob, "base_samples": base_samples, "tasks": rows}
