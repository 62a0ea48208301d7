"""Lifelong transfer through composition (paper §4.2, Algorithm 1).

A lifelong agent meets tasks one after another. It keeps a :class:`~boolrl.SkillLibrary`
of the tasks it has learned (their vectors, names and learned EVFs). For each new task
``T`` it asks the library whether ``T`` is solvable zero-shot
(:meth:`~boolrl.SkillLibrary.solvable`: the sum of products over the library evaluates to
``T`` and every desired goal of ``T`` is desired by some learned task, so the library
knows ``Q̄_MAX`` there; see book/notation.md); if so the task is solved by composing
EVFs, otherwise it is learned with goal-oriented Q-learning and added to the library.

Reading order:

1. the paper's three task distributions (:func:`d_best`, :func:`d_sampled`, :func:`d_worst`);
2. **Algorithm 1**: :func:`run_lifelong`, whose loop over a lifetime's tasks is
   :func:`_algorithm_1` — one screen, the paper's loop line by line;
3. below it, the machinery that makes it fast without changing a number: the *waves*
   (:func:`_in_waves`) that learn the tasks of many lifetimes in one lockstep GOQL batch
   (from zeros, every lesson of every lifetime ahead of time: :func:`_learned_ahead`),
   and the stopping rules (:func:`default_stop`);
4. Algorithm 1's decisions alone (:func:`plan_lifelong`, one :class:`Decision` per task),
   which read only task vectors and so can be made before any learning;
5. the MaxQInit baseline (:func:`run_maxqinit`): ours, and Abel et al.'s (2018) as published.

The learners' settings are named once, here: ``epsilon`` (ε-greedy exploration, default
0.5, ours) and ``alpha`` (the step size, default 1; with slips the first of a decaying
sequence). The paper states neither; the authors' public learners use ε = 1 and α = 1.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Iterator
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, NamedTuple

import numpy as np

from .checks import Checks, is_real
from .errors import LifelongError
from .evf import EVF
from .learning import UntilClose, UntilGreedyOptimal, UntilPolicyOptimal, goql, maxq_init, q_learning
from .library import TESTS, SkillLibrary, Solvability, skill_name, solvable
from .minimise import products_text
from .planning import evaluate, solve_q
from .tasks import Task, base_tasks
from .world import FourRooms

__all__ = [
    "TaskDistribution",
    "d_sampled",
    "d_best",
    "d_worst",
    "make_distribution",
    "DISTRIBUTIONS",
    "LifelongRun",
    "Decision",
    "DecisionKind",
    "MASK_TEXT",
    "SOLVED_WHEN",
    "VALUES_TOL",
    "values_tol",
    "plan_lifelong",
    "run_lifelong",
    "run_maxqinit",
    "few_shot_init",
    "max_init",
    "maxqinit_task_bound",
    "STARTS",
    "MAXQINIT_STARTS",
    "MAXQINIT_OPTIMISTIC_TASKS",
    "DEFAULT_EPSILON",
    "DEFAULT_ALPHA",
    "default_stop",
    "seed_sequence",
    "LifelongError",
]

_check = Checks(LifelongError)

#: The learners' defaults (ours; the paper states none, the authors' code uses ε = α = 1).
DEFAULT_EPSILON = 0.5
DEFAULT_ALPHA = 1.0

#: Where Algorithm 1 starts learning a task it cannot compose (``run_lifelong(start=...)``).
STARTS = ("zeros", "few_shot", "max", "optimistic")

def _as_seed_sequence(seed: int | np.random.SeedSequence | None) -> np.random.SeedSequence:
    """``seed`` as a SeedSequence: one given is used as is, else a checked integer (or None)."""
    if isinstance(seed, np.random.SeedSequence):
        return seed
    return np.random.SeedSequence(_check.seed(seed, "seed"))


def seed_sequence(seed: int, run: int, *key: int) -> np.random.SeedSequence:
    """The SeedSequence of run ``run``'s stream ``key``: ``SeedSequence(seed, spawn_key=(run, *key))``.

    :func:`run_lifelong` and :func:`run_maxqinit` draw run ``r``'s tasks from
    ``seed_sequence(seed, r, 0)`` and learn its ``t``-th task with ``seed_sequence(seed, r, 1, t)``.
    ``seed=None`` draws fresh entropy. (Not to be confused with :func:`boolrl.run_seeds`, which makes
    the learners' Generators.)
    """
    return np.random.SeedSequence(_check.seed(seed, "seed"), spawn_key=(run, *key))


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
    seed : int, numpy.random.SeedSequence or None
        Seeds the sampled part (a non-negative integer; ``None`` draws fresh entropy).
    name : str
    """

    def __init__(self, n_goals: int, prefix: list[Task], seed: int | np.random.SeedSequence | None, name: str):
        self.n_goals = _check.integer(n_goals, "n_goals", minimum=1)
        self.prefix = list(prefix)
        self.seed = _as_seed_sequence(seed)
        self.name = name

    def __iter__(self) -> Iterator[Task]:
        yield from self.prefix
        rng = np.random.default_rng(self.seed)
        while True:
            yield Task(rng.random(self.n_goals) < 0.5)

    def take(self, n: int) -> list[Task]:
        """The first ``n`` tasks."""
        n = _check.integer(n, "n", minimum=0)
        it = iter(self)
        return [next(it) for _ in range(n)]

    def __repr__(self) -> str:
        return f"TaskDistribution({self.name!r}, n_goals={self.n_goals}, prefix={len(self.prefix)})"


def d_sampled(n_goals: int, seed: int | np.random.SeedSequence | None = None) -> TaskDistribution:
    """``D_sampled``: every task's goals chosen uniformly at random (each with probability ½)."""
    return TaskDistribution(n_goals, [], seed, "sampled")


def d_best(n_goals: int, seed: int | np.random.SeedSequence | None = None) -> TaskDistribution:
    """``D_best``: first the ``⌈log2(|G|+1)⌉`` base tasks (:func:`boolrl.base_tasks`), then ``D_sampled``."""
    seed = _as_seed_sequence(seed)  # checked before the base tasks are built
    return TaskDistribution(n_goals, base_tasks(_check.integer(n_goals, "n_goals", minimum=1)), seed, "best")


def d_worst(n_goals: int, seed: int | np.random.SeedSequence | None = None) -> TaskDistribution:
    """``D_worst``: first ``|G|`` single-goal tasks, each a goal not used before (in a seeded
    random order), then ``D_sampled``. None of the first ``|G| - 1`` tasks is a Boolean
    combination of the earlier ones; the ``|G|``-th is (the negation of their OR), but it
    desires a goal no earlier task desires, so with the coverage condition of
    :func:`plan_lifelong` the agent must learn every one of the ``|G|``."""
    n_goals = _check.integer(n_goals, "n_goals", minimum=1)
    order_seed, rest_seed = _as_seed_sequence(seed).spawn(2)
    order = np.random.default_rng(order_seed).permutation(n_goals)
    prefix = [Task(np.arange(n_goals) == g) for g in order]
    return TaskDistribution(n_goals, prefix, rest_seed, "worst")


DISTRIBUTIONS = {"best": d_best, "sampled": d_sampled, "worst": d_worst}


def make_distribution(name: str, n_goals: int, seed: int | np.random.SeedSequence | None = None) -> TaskDistribution:
    """The distribution called ``name`` (``"best"``, ``"sampled"`` or ``"worst"``)."""
    return DISTRIBUTIONS[_distribution_name(name)](n_goals, seed)


def _distribution_name(name: Any) -> str:
    if not isinstance(name, str) or name not in DISTRIBUTIONS:
        _check.unknown_names([name], DISTRIBUTIONS, "distribution")
    return name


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


def run_lifelong(
    env: FourRooms,
    distribution: str = "sampled",
    *,
    runs: int = 1,
    tasks: int = 50,
    seed: int = 0,
    few_shot: bool = False,
    test: str = "sop",
    epsilon: float = DEFAULT_EPSILON,
    alpha: float = DEFAULT_ALPHA,
    start: str | float = "zeros",
    stop=None,
    alpha_decay: float | None = None,
    solved_when: str = "values",
    tol: float | None = None,
    progress: bool | None = None,
) -> list[LifelongRun]:
    """Algorithm 1 of the paper, ``runs`` independent lifetimes of ``tasks`` tasks each.

    For each task ``T`` of the distribution: if :func:`boolrl.solvable` says the library
    solves it (sum of products evaluates to ``T`` and every desired goal is covered), its
    EVF is composed from the library with no samples; otherwise it is learned with
    goal-oriented Q-learning until the stopping rule fires, and added to the library.
    That loop is :func:`_algorithm_1`; the lifetimes learn their tasks together, in
    lockstep batches (:func:`_in_waves`; without ``few_shot``, every task of every
    lifetime in one batch ahead of time, :func:`_learned_ahead`), which changes no number.

    Parameters
    ----------
    env : FourRooms
    distribution : "best", "sampled" or "worst"
    runs, tasks : int
        Lifetimes, and tasks per lifetime.
    seed : int
        A non-negative integer. Run ``r`` draws its tasks from ``seed_sequence(seed, r, 0)`` and
        learns its ``t``-th task with ``seed_sequence(seed, r, 1, t)`` (:func:`seed_sequence`);
        the MaxQInit baseline (:func:`run_maxqinit`) uses the same seeds, so both meet the same tasks.
    few_shot : bool
        The same as ``start="few_shot"`` (kept as the older spelling).
    test : "sop" or "coverage"
        When a task counts as composable (see :func:`plan_lifelong`): the paper's Boolean
        test together with our coverage condition, or the goal-set view's coverage test
        alone (beyond the paper).
    epsilon : float in [0, 1]
        GOQL's exploration rate (default 0.5, ours; the authors' code uses 1).
    alpha : float in (0, 1]
        GOQL's step size (default 1, as in the authors' code; with slips the first step of
        the decaying sequence ``α_n = alpha · n^(-alpha_decay)``).
    start : "zeros", "few_shot", "max", "optimistic" or float
        Where learning a task the library cannot compose starts. ``"zeros"`` (default): the
        paper's Algorithm 1. ``"few_shot"``: :func:`few_shot_init` (beyond the paper).
        ``"max"``: :func:`max_init`, the element-wise max over the library's EVFs — MaxQInit
        (Abel et al. 2018) for EVFs, which the paper's conclusion suggests combining with
        composition (beyond the paper). Composition decides exactly as with ``"zeros"``:
        the test reads only task vectors, never the learned values. A number: every learned
        table starts at this constant (0 is ``"zeros"``; beyond the paper), with every goal's
        column updated from the first step (``known_goals`` all goals), so a start at an upper
        bound of the values is an optimistic initialisation everywhere. ``"optimistic"`` is
        that number at ``r_MAX`` (the world's ``rewards.desired``: 1 in the paper's convention,
        2 in the authors'), which no value exceeds. Not with ``few_shot``.
    stop, alpha_decay :
        Stopping rule and step-size decay; default :func:`default_stop` for ``solved_when``.
    solved_when : {"values", "policy"}
        The device that says when a learned task is solved (when ``stop`` is not given):
        every value within ``tol`` of the planner (our default), or the greedy policy optimal
        in every state. See :func:`default_stop`.
    tol : float in (0, 1) or None
        The values criterion's tolerance in a deterministic world (default
        :data:`VALUES_TOL`, 1e-3; the authors' code uses 1e-5); refused with
        ``solved_when="policy"``, with slips and with ``stop`` (:func:`values_tol`).
    progress : bool or None
        GOQL's progress bar (see :func:`boolrl.goql`).
    """
    stop, alpha_decay, task_lists = _lifetimes(env, distribution, runs, tasks, seed, stop, alpha_decay, solved_when,
                                               tol)
    test = _check.choice(test, "test", TESTS)
    epsilon, alpha = _learner_settings(epsilon, alpha)
    start = _start(start, few_shot)
    if start == "optimistic":  # a constant start at r_MAX: no value of any task exceeds it
        start = float(env.model.rewards.desired)
    constant = 0.0 if isinstance(start, str) else start
    lifetimes = [_algorithm_1(env, task_list, test=test, start=start if isinstance(start, str) else "zeros")
                 for task_list in task_lists]

    def learn(wave: list[tuple[int, _Lesson]]) -> list[tuple[EVF, int]]:
        return _goql_wave(env, wave, seed=seed, epsilon=epsilon, alpha=alpha, stop=stop, alpha_decay=alpha_decay,
                          progress=progress, start=constant)

    if start == "zeros" or not isinstance(start, str):  # no lesson's start depends on the library,
        # so all of them can be learned at once
        learn = _learned_ahead(learn, [plan_lifelong(task_list, test=test) for task_list in task_lists], task_lists)
    optimal_cache: dict = {}
    return [LifelongRun(task_list, [d.learn for d in decisions], samples, [d.text for d in decisions], returns,
                        [_optimal_return(env, task, optimal_cache) for task in task_list], library)
            for task_list, (decisions, samples, returns, library) in zip(task_lists, _in_waves(lifetimes, learn))]


class _Lesson(NamedTuple):
    """A task Algorithm 1 must learn: the ``index``-th of its lifetime, and where learning starts."""

    index: int
    task: Task
    init: np.ndarray | None  # (S, G, A) starting Q̄, or None for zeros
    known: np.ndarray | None  # (G,) bool: goals treated as already seen, or None for none


#: What one lifetime of :func:`_algorithm_1` ends with: its decisions, samples per task,
#: exact returns per task, and its library.
_Lifetime = tuple[list["Decision"], list[int], list[float], SkillLibrary]


def _start(start: Any, few_shot: Any) -> str | float:
    """``start`` checked, with the older ``few_shot=True`` folded in (the two must agree).

    One of :data:`STARTS`, or a real number: a constant start of every learned table (0 is ``"zeros"``).
    """
    if not isinstance(start, str) and is_real(start):
        value = _check.real(start, "start")
        if value != 0 and few_shot:
            raise LifelongError("start and few_shot cannot be combined: few_shot sets the start itself")
        return "few_shot" if few_shot else ("zeros" if value == 0 else value)
    start = _check.choice(start, "start", STARTS, otherwise="a real number")
    if few_shot:
        if start not in ("zeros", "few_shot"):
            raise LifelongError(f"few_shot=True and start={start!r} ask for two different starts; give one")
        return "few_shot"
    return start


def _learner_settings(epsilon: Any, alpha: Any) -> tuple[float, float]:
    """ε in [0, 1] and α in (0, 1], checked here so that the error names the lifelong call."""
    return _check.probability(epsilon, "epsilon"), _check.probability(alpha, "alpha", open_low=True)


def _algorithm_1(env: FourRooms, tasks: list[Task], *, test: str, start: str = "zeros"
                 ) -> Generator[_Lesson, tuple[EVF, int], _Lifetime]:
    """Algorithm 1 for one lifetime, as in the paper (book chapter 6, section 6.1).

    Where the paper learns a task, this generator yields a :class:`_Lesson` and is sent back
    the learned EVF and the samples it cost: :func:`_in_waves` learns the lessons of many
    lifetimes in one batch. Everything else happens here, in the paper's order.
    """
    library = SkillLibrary(env)
    decisions, samples, returns = [], [], []
    for t, task in enumerate(tasks):
        check = library.solvable(task, test=test, minimise=False, symbolic=False)
        if check.ok:  # the library solves T: compose its EVF zero-shot, with the library's bounds
            decision, n = _composed(check, test), 0
            if decision.kind is DecisionKind.MASK:
                evf = EVF(library.masked(task), env.spec_key)
            else:
                evf = library.compose(decision.products)
        else:  # it does not: learn T with goal-oriented Q-learning ...
            init, known = _learning_start(library, task, start)
            evf, n = yield _Lesson(t, task, init, known)
            decision = Decision(DecisionKind.LEARN, skill=library.add(task, evf))  # ... and add it to the library
        decisions.append(decision)
        samples.append(n)
        returns.append(_mean_return(env, task, evf.policy()))  # act greedily: argmax_a max_g Q̄(s, g, a)
    return decisions, samples, returns, library


# ---------------------------------------------------------------------------------------
# Batching: many lifetimes learn together (changes no number)
# ---------------------------------------------------------------------------------------
def _in_waves(lifetimes: list[Generator[_Lesson, tuple[EVF, int], _Lifetime]],
              learn: Callable[[list[tuple[int, _Lesson]]], list[tuple[EVF, int]]]) -> list[_Lifetime]:
    """Run every lifetime of :func:`_algorithm_1` to its end, learning their lessons in waves.

    A wave advances every unfinished lifetime to its next lesson (the next task it must
    learn) and learns all those lessons at once: ``learn([(run, lesson), ...])`` returns
    ``(evf, samples)`` for each. GOQL's tables do not depend on the batch they are learned
    in (each run has its own random stream; same seed ⇒ same table, batched or not), so
    waves change the speed only. A lifetime's k-th lesson is in wave k: with few-shot
    learning it starts from the k skills learned before it, so it cannot be learned earlier.
    """
    ended: dict[int, _Lifetime] = {}
    lessons: dict[int, _Lesson] = {}

    def advance(run: int, reply: tuple[EVF, int] | None) -> None:
        try:
            lessons[run] = lifetimes[run].send(reply)
        except StopIteration as end:
            ended[run] = end.value

    for run in range(len(lifetimes)):
        advance(run, None)
    while lessons:
        wave = sorted(lessons.items())
        lessons.clear()
        for (run, _), reply in zip(wave, learn(wave)):
            advance(run, reply)
    return [ended[run] for run in range(len(lifetimes))]


#: Most lessons :func:`_learned_ahead` learns in one GOQL batch (a GOQL run's tables take
#: about 0.5 MB in the 40-goal world, so a batch stays under 50 MB).
AHEAD_BATCH = 96


def _learned_ahead(learn: Callable[[list[tuple[int, _Lesson]]], list[tuple[EVF, int]]],
                   plans: list[list["Decision"]], task_lists: list[list[Task]]
                   ) -> Callable[[list[tuple[int, _Lesson]]], list[tuple[EVF, int]]]:
    """``learn``, answering from lessons learned ahead of time, in batches of :data:`AHEAD_BATCH`.

    Learning from zeros, a lesson's table depends only on its task and its seed, never on
    what was learned before it; and Algorithm 1's decisions read only task vectors
    (:func:`plan_lifelong`, one plan per lifetime). So every lesson of every lifetime can be
    learned before the lifetimes run: a few large lockstep batches instead of one small batch
    per wave, whose per-step bookkeeping dominated (in the 40-goal world, ``D_worst``'s forty
    lessons per lifetime were forty waves). A lesson the plan did not foresee (none should be)
    is learned when it is asked for, as before.
    """
    planned = [(run, _Lesson(t, task, None, None)) for run, (plan, tasks) in enumerate(zip(plans, task_lists))
               for t, (decision, task) in enumerate(zip(plan, tasks)) if decision.learn]
    ready: dict[tuple[int, int], tuple[EVF, int]] = {}
    for start in range(0, len(planned), AHEAD_BATCH):
        batch = planned[start:start + AHEAD_BATCH]
        ready.update(((run, lesson.index), reply) for (run, lesson), reply in zip(batch, learn(batch)))

    def answer(wave: list[tuple[int, _Lesson]]) -> list[tuple[EVF, int]]:
        unforeseen = [(run, lesson) for run, lesson in wave if (run, lesson.index) not in ready]
        if unforeseen:
            ready.update(((run, lesson.index), reply) for (run, lesson), reply in zip(unforeseen, learn(unforeseen)))
        return [ready.pop((run, lesson.index)) for run, lesson in wave]

    return answer


def _goql_wave(env: FourRooms, wave: list[tuple[int, _Lesson]], *, seed: int, epsilon: float, alpha: float,
               stop: Any, alpha_decay: float, progress: bool | None, start: float = 0.0) -> list[tuple[EVF, int]]:
    """Learn one wave's lessons with GOQL, one lockstep run per lesson: ``(evf, samples)`` each.

    Lesson ``t`` of run ``r`` is learned with ``seed_sequence(seed, r, 1, t)``. A non-zero
    ``start`` starts every table there, with every goal's column updated from the first step.
    """
    lessons = [lesson for _, lesson in wave]
    from_zeros = all(lesson.init is None for lesson in lessons)
    if from_zeros and start != 0:  # a constant start: every goal's column is updated from the first step
        init, known = start, np.ones(env.n_goals, dtype=bool)
    elif from_zeros:
        init = known = None
    else:  # a wave may mix lessons with a start (few-shot, max) and lessons from zeros
        shape = (env.n_states, env.n_goals, env.model.n_actions)
        init = np.stack([np.zeros(shape) if x.init is None else x.init for x in lessons])
        known = np.stack([np.zeros(env.n_goals, dtype=bool) if x.known is None else x.known for x in lessons])
    result = goql(
        env, [lesson.task for lesson in lessons], runs=len(lessons),
        seed=[seed_sequence(seed, run, 1, lesson.index) for run, lesson in wave], epsilon=epsilon, alpha=alpha,
        stop=stop, alpha_decay=alpha_decay, init=init, known_goals=known, progress=progress,
    )
    return [(result.evfs[i], int(result.samples[i])) for i in range(len(lessons))]


def _learning_start(library: SkillLibrary, task: Task, start: str) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Where learning ``task`` starts: ``(init (S, G, A), known (G,))``, or ``(None, None)`` for zeros."""
    if start == "few_shot":
        return few_shot_init(library, task)
    if start == "max" and len(library):
        return max_init(library)
    return None, None  # "zeros", and "max" over an empty library (the max of nothing is the zero start)


def few_shot_init(library: SkillLibrary, task: Task) -> tuple[np.ndarray, np.ndarray]:
    """The best start the library allows for learning a task it cannot compose (beyond the paper).

    For every goal some learned task desires, the library knows ``Q̄_MAX(·, g, ·)`` (the
    OR of the library), and the task's EVF there is exactly ``r_T(g) · Q̄_MAX(·, g, ·)``
    (see book/notation.md) — the composition restricted to the goals the library can
    express (:meth:`SkillLibrary.masked`). Goals no learned task desires start at 0 and
    are learned.

    Returns
    -------
    init : ndarray (S, G, A)
    known : ndarray of bool (G,)
        The covered goals, which the learner treats as already seen.
    """
    return library.masked(task), library.covered()


def max_init(library: SkillLibrary) -> tuple[np.ndarray, np.ndarray]:
    """MaxQInit for EVFs: the element-wise max over the library's learned EVFs (beyond the paper).

    Abel et al. (2018) start Q-learning of a new task from ``max_i Q_i(s, a)`` over the
    tasks learned before; this is the same for GOQL, ``max_i Q̄_i(s, g, a)``. In the
    paper's convention an EVF is 0 at every goal its task does not desire, so the max is
    ``Q̄_MAX`` at the covered goals and 0 elsewhere (the library's OR): at a covered goal the
    new task does not desire it overestimates, as MaxQInit does. The covered goals are
    treated as already seen, so that those columns are corrected from the first step (as
    in :func:`few_shot_init`).

    A start that costs more than it saves, in this convention: the zero start is already
    exact in the column of every goal the new task does not desire (its value there is 0),
    and the max puts ``Q̄_MAX`` there. In a deterministic world with cycles such an
    overestimate shrinks only by a factor γ per round of backups, each round revisiting
    every state-action (the max over actions keeps the old value alive until all of them
    are updated), so reaching 1e-3 of the exact table (the "values" device) takes about
    ``ln(1e-3 / Q̄_MAX) / ln γ`` rounds (over 100 at γ = 0.95); with ε < 1 the greedy part
    of the behaviour also chases the phantom value. :func:`few_shot_init`, which knows
    the task's reward at each covered goal, has neither cost.

    Returns
    -------
    init : ndarray (S, G, A)
        ``max`` over the library's EVFs (zeros for an empty library).
    known : ndarray of bool (G,)
        The covered goals.
    """
    if not len(library):
        return library.upper().copy(), library.covered()
    return np.max(np.stack([evf.values for evf in library.evfs.values()]), axis=0), library.covered()


def _mean_return(env: FourRooms, task: Task, policy: np.ndarray) -> float:
    return float(evaluate(env, task, policy).mean())


def _optimal_return(env: FourRooms, task: Task, cache: dict) -> float:
    key = task.bits.tobytes()
    if key not in cache:
        cache[key] = float(solve_q(env, task).max(axis=1).mean())
    return cache[key]


def _lifetimes(env: FourRooms, distribution: str, runs: int, tasks: int, seed: int, stop, alpha_decay,
               solved_when: str = "values", tol: float | None = None):
    """Checked arguments, the stopping rule and step-size decay, and each run's tasks."""
    runs = _check.integer(runs, "runs", minimum=1)
    tasks = _check.integer(tasks, "tasks", minimum=0)
    seed = _check.seed(seed, "seed", allow_none=False)  # None would give each stream fresh entropy
    _distribution_name(distribution)
    d_stop, d_decay = default_stop(env, solved_when, tol)
    if stop is not None and tol is not None:
        raise LifelongError("tol sets the default stopping rule's tolerance; with stop=... give the tolerance "
                            "in that rule instead")
    stop = d_stop if stop is None else stop
    alpha_decay = d_decay if alpha_decay is None else alpha_decay
    task_lists = [make_distribution(distribution, env.n_goals, seed_sequence(seed, r, 0)).take(tasks)
                  for r in range(runs)]
    return stop, alpha_decay, task_lists


#: The devices that decide when a learned task counts as solved (``solved_when``).
SOLVED_WHEN = ("values", "policy")

#: The values criterion's tolerance in a deterministic world (ours; the authors' code uses 1e-5).
VALUES_TOL = 1e-3


def values_tol(tol: Any, solved_when: str = "values", slip_prob: float = 0.0) -> float:
    """``tol`` checked as the values criterion's tolerance (``None``: :data:`VALUES_TOL`).

    A real number in (0, 1): the learned table's largest error that still counts as solved
    (a tolerance is a small fraction of the reward for reaching a desired goal). Only the
    values criterion in a deterministic world has this tolerance (:func:`default_stop`), so a
    ``tol`` other than ``None`` is refused with ``solved_when="policy"`` or with slips.

    Raises
    ------
    LifelongError
        ``tol`` out of range or not a number, or given where it does not apply.
    """
    if tol is None:
        return VALUES_TOL
    tol = _check.real(tol, "tol", minimum=0, maximum=1, open_low=True, open_high=True)
    if solved_when != "values" or slip_prob != 0:
        where = f"solved_when={solved_when!r}" if solved_when != "values" else f"slip {slip_prob:g}"
        raise LifelongError(f"tol (the values criterion's tolerance, default {VALUES_TOL:g}) applies to "
                            f"solved_when='values' in a deterministic world only, not with {where}: "
                            "there no table tolerance decides when a task is solved (see default_stop)")
    return tol


def default_stop(env: FourRooms, solved_when: str = "values", tol: float | None = None) -> tuple:
    """The stopping rule used to count samples-to-solve, and the matching step-size decay.

    The paper states no rule for "solved"; these are ours, and Figure 3 depends on them.

    ``solved_when="values"`` (the default). Deterministic world: :class:`UntilClose` with
    ``tol`` (default :data:`VALUES_TOL`, 1e-3) checked every 100 samples (with α = 1 the
    learned table is then exactly the planner's: in this world table entries are powers of
    γ and the nearest distinct ones differ by far more than 1e-3). The authors' sample
    counts use 1e-5 (``Q_equal`` in their ``exp1.py``): ``tol=1e-5``. ``tol`` applies to
    this rule only: it is refused with ``solved_when="policy"`` and with slips. With slips a sampled table never gets within 1e-3
    in reasonable time, so a task counts as solved once its greedy policy does as well as
    the exact ``Q̄*``'s greedy policy from every start (within 0.01;
    ``UntilGreedyOptimal(reference="planner")`` — with slips no greedy-over-goals policy
    reaches ``V*``), with a decaying step size ``α_n = n^(-0.5)``. (Measured on the base
    tasks at slip 0.1: about 15–20 thousand samples with ε = 1; a tolerance of 1e-3 is
    rarely met within a million samples, because sampling noise keeps near-tied actions
    flipping.)

    ``solved_when="policy"``: in a deterministic world, :class:`UntilPolicyOptimal` — the
    greedy policy picks an optimal action in every state (checked against the planner's
    table, no evaluation needed), every 100 samples. A policy can be optimal long before
    every value has converged, so this counts fewer samples; but the values of goals the
    policy does not need may still be far off, and the skill may compose less well later.
    With slips the two devices coincide: the "values" device is then already the policy's
    exact return within 0.01 (an exact match of greedy actions never happens there:
    sampling noise keeps near-tied actions, 1e-4 apart, flipping).
    """
    solved_when = _check.choice(solved_when, "solved_when", SOLVED_WHEN)
    tol = values_tol(tol, solved_when, env.slip_prob)
    if solved_when == "policy" and env.slip_prob == 0:
        return UntilPolicyOptimal(every=100, max_samples=1_000_000), 0.0
    if env.slip_prob == 0:
        return UntilClose(tol=tol, every=100, max_samples=1_000_000), 0.0
    return UntilGreedyOptimal(every=500, tol=1e-2, max_samples=1_000_000, reference="planner"), 0.5


# ---------------------------------------------------------------------------------------
# Algorithm 1's decisions alone
# ---------------------------------------------------------------------------------------
class DecisionKind(Enum):
    """What Algorithm 1 does with a task."""

    LEARN = "learn"  #: learn it with GOQL and add it to the library
    COMPOSE = "compose"  #: compose it zero-shot by a sum of products over the library
    MASK = "mask"  #: compose it zero-shot as ``T[g] · Q̄_MAX(·, g, ·)`` (the coverage test)


#: How the CLI's JSON shows a task composed by masking Q̄_MAX (``test="coverage"``).
MASK_TEXT = "mask: Q̄_MAX at the desired goals"


@dataclass(frozen=True)
class Decision:
    """Algorithm 1's decision for one task.

    Attributes
    ----------
    kind : DecisionKind
    skill : str or None
        For ``LEARN``: the name the learned skill is stored under.
    expression : str or None
        For ``COMPOSE``: the sum of products over the library, as text :func:`boolrl.parse` reads.
    products : list of products or None
        For ``COMPOSE``: the same sum of products as data (``[(name, positive), ...]`` per product).
    """

    kind: DecisionKind
    skill: str | None = None
    expression: str | None = None
    products: Any = field(default=None, compare=False)

    @property
    def learn(self) -> bool:
        """True when the task is learned (and added to the library)."""
        return self.kind is DecisionKind.LEARN

    @property
    def text(self) -> str:
        """One line for the CLI's JSON: the skill name, the expression, or :data:`MASK_TEXT`."""
        if self.kind is DecisionKind.LEARN:
            return self.skill  # type: ignore[return-value]
        return self.expression if self.kind is DecisionKind.COMPOSE else MASK_TEXT  # type: ignore[return-value]


def _composed(check: Solvability, test: str) -> Decision:
    """The decision for a task the library solves (``check.ok``) under ``test``."""
    if test == "coverage":
        return Decision(DecisionKind.MASK)
    return Decision(DecisionKind.COMPOSE, expression=products_text(check.products), products=check.products)


def plan_lifelong(tasks: list[Task], names: list[str] | None = None, *,
                  minimise: bool = False, test: str = "sop") -> list[Decision]:
    """Algorithm 1's decisions for a sequence of tasks, one :class:`Decision` each.

    Each task is put to :func:`boolrl.solvable` over the tasks learned before it.
    ``test="sop"`` (default): compose when the sum of products over the learned tasks
    evaluates to the task (the paper's test, section 4.2: "if evaluating the Boolean
    expression returns the new task") *and* every desired goal is covered (our condition,
    not the paper's: without an oracle for ``Q̄*_MAX`` the library knows it only at the goals
    some learned task desires). The Boolean test alone would compose, for instance, the
    last single-goal task of ``D_worst`` as the negation of all the others, with a value
    of 0 at its goal.
    ``test="coverage"`` is the goal-set view (beyond the paper; Terrés-Caballero & van
    Hoof 2026): since every task's EVF is ``Q̄_MAX`` masked goal by goal, coverage alone
    suffices, and the task is composed as ``T[g] · Q̄_MAX(·, g, ·)`` (kind ``MASK``).

    ``minimise=False`` (default) writes each composed task's sum of products with the
    fast greedy grouping: correct, though a few products longer than the minimum that
    :func:`boolrl.sop` finds by default, and many times cheaper over a lifetime.

    These are the decisions :func:`run_lifelong` makes (its loop puts each task to the same
    test): the test reads only the task vectors already learned, never the learned values,
    so a whole lifetime's decisions are known before any learning. Skills are named
    ``names[k]`` for the k-th task (default ``M_a``, ``M_b``, … in the order learned, as
    :meth:`SkillLibrary.next_name` does).
    """
    test = _check.choice(test, "test", TESTS)
    learned: dict[str, Task] = {}
    out = []
    for i, task in enumerate(tasks):
        check = solvable(task, learned, minimise=minimise, symbolic=False, test=test)
        if check.ok:
            out.append(_composed(check, test))
        else:
            name = names[i] if names else skill_name(len(learned))
            learned[name] = task
            out.append(Decision(DecisionKind.LEARN, skill=name))
    return out


# ---------------------------------------------------------------------------------------
# The paper's baseline
# ---------------------------------------------------------------------------------------
#: How :func:`run_maxqinit` starts each task: ours (``"zeros"``) or Abel et al.'s (``"optimistic"``).
MAXQINIT_STARTS = ("zeros", "optimistic")

#: Tasks Abel et al.'s public code learns from the optimistic start before it takes the max
#: (``num_sample_tasks=20`` in ``agents/UpdatingQLearnerAgentClass.py`` of
#: ``david-abel/transfer_rl_icml_2018``; their Figure 4 also tries 40 and 60).
MAXQINIT_OPTIMISTIC_TASKS = 20


def maxqinit_task_bound(delta: float, p_min: float) -> int:
    """The number of tasks ``m`` after which MaxQInit may take the max (Abel et al. 2018).

    After ``m ≥ ln δ / ln(1 − p_min)`` tasks drawn i.i.d. from a distribution whose least
    likely task has probability ``p_min``, any given task has been drawn at least once with
    probability at least ``1 − δ``; the max over the tables learned so far (each an upper
    bound on its task's ``Q*``, having been learned from an optimistic start) then bounds
    that task's ``Q*`` too. Returns ``⌈ln δ / ln(1 − p_min)⌉`` (the form in which later
    work by three of the authors, Lecarpentier et al. 2021, computes it).

    For ``D_sampled`` over 40 goals every task has probability ``2^-40``, so with δ = 0.1
    the bound is about 2.5 · 10^12 tasks: within a lifetime of 50 tasks the published
    variant would never leave the optimistic start. :func:`run_maxqinit` therefore takes
    the threshold as a parameter (default :data:`MAXQINIT_OPTIMISTIC_TASKS`, the authors' code).
    """
    delta = _check.probability(delta, "delta", open_low=True, open_high=True)
    p_min = _check.probability(p_min, "p_min", open_low=True)
    if p_min == 1:
        return 1  # one task only: seen after the first draw
    return int(np.ceil(np.log(delta) / np.log1p(-p_min)))


def run_maxqinit(
    env: FourRooms,
    distribution: str = "sampled",
    *,
    runs: int = 1,
    tasks: int = 50,
    seed: int = 0,
    epsilon: float = DEFAULT_EPSILON,
    alpha: float = DEFAULT_ALPHA,
    start: str = "zeros",
    optimistic_tasks: int = MAXQINIT_OPTIMISTIC_TASKS,
    vmax: float | None = None,
    stop=None,
    alpha_decay: float | None = None,
    solved_when: str = "values",
    tol: float | None = None,
    progress: bool | None = None,
) -> list[LifelongRun]:
    """The paper's baseline: Q-learning with MaxQInit (Abel et al. 2018) on the same tasks.

    Two variants, by ``start``:

    * ``"zeros"`` (default, **ours**, and the one behind every committed result): task 0
      starts from zeros, every later task from the element-wise max of the Q-tables
      learned for all earlier tasks of the lifetime (:func:`boolrl.maxq_init`).
    * ``"optimistic"`` (**as Abel et al. 2018 publish it**): the first ``optimistic_tasks``
      tasks (their ``m``) start from the optimistic value ``vmax`` in every state-action;
      from task ``m`` on, each task starts from the element-wise max of the tables learned
      for all earlier tasks. Because those tables were learned from ``vmax``, a
      state-action that learning never updated still holds ``vmax`` in them, and so in the
      max: unvisited state-actions stay optimistic (the authors' code sets any it never
      met to ``vmax`` explicitly). Their sample-complexity argument needs ``m`` large
      enough that every task of the distribution has been seen (:func:`maxqinit_task_bound`,
      astronomically many for 2^40 tasks); their code uses 20, our default. (Their code
      also stops adding tables to the max after task ``m``; we keep adding, as with
      ``"zeros"``.)

    Same distribution, seeds and stopping rule as :func:`run_lifelong` (the rule compares
    with the exact ``Q*`` instead of ``Q̄*``; ``solved_when`` and ``tol`` choose the same device).

    Parameters
    ----------
    epsilon, alpha : float
        Q-learning's exploration rate in [0, 1] and step size in (0, 1]; see :func:`run_lifelong`.
    start : "zeros" or "optimistic"
    optimistic_tasks : int >= 0
        ``m``: how many tasks start from ``vmax`` (``start="optimistic"`` only).
    vmax : float or None
        The optimistic value. Default: the largest return any task can pay, ``r_MAX``
        (the world's ``rewards.desired``; a goal pays once and nothing else pays), the
        value the authors' code computes as the max of the optimal Q over the tasks.
        The textbook bound ``r_MAX / (1 − γ)`` is looser (20 at γ = 0.95) and also valid.

    Raises
    ------
    LifelongError
        A bad ``start``, ``optimistic_tasks`` or ``vmax`` (a finite number >= ``r_MAX``, or
        the start would not be optimistic), ``epsilon`` or ``alpha``, or the checks of
        :func:`run_lifelong`.
    """
    stop, alpha_decay, task_lists = _lifetimes(env, distribution, runs, tasks, seed, stop, alpha_decay, solved_when,
                                               tol)
    epsilon, alpha = _learner_settings(epsilon, alpha)
    optimistic = _maxqinit_optimism(env, start, optimistic_tasks, vmax)
    qs: list[list[np.ndarray]] = [[] for _ in range(runs)]
    samples = [[0] * tasks for _ in range(runs)]
    for t in range(tasks):
        inits = [_maxqinit_start(env, qs[r], optimistic, t) for r in range(runs)]
        result = q_learning(
            env, [task_lists[r][t] for r in range(runs)], runs=runs,
            seed=[seed_sequence(seed, r, 1, t) for r in range(runs)], epsilon=epsilon, alpha=alpha, stop=stop,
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


def _maxqinit_optimism(env: FourRooms, start: Any, optimistic_tasks: Any, vmax: Any) -> tuple[int, float] | None:
    """``(m, vmax)`` for the published variant, None for ours; each argument checked."""
    start = _check.choice(start, "start", MAXQINIT_STARTS)
    optimistic_tasks = _check.integer(optimistic_tasks, "optimistic_tasks", minimum=0)
    r_max = env.model.rewards.desired
    if vmax is not None:
        vmax = _check.real(vmax, "vmax", minimum=r_max)
    if start == "zeros":
        if vmax is not None:
            raise LifelongError("vmax applies to start='optimistic' only (the zeros start has no optimistic value)")
        return None
    return optimistic_tasks, r_max if vmax is None else vmax


def _maxqinit_start(env: FourRooms, earlier: list[np.ndarray], optimistic: tuple[int, float] | None,
                    t: int) -> np.ndarray:
    """Task ``t``'s starting Q (S, A): ``vmax`` while optimistic, else the max over ``earlier`` (zeros if none)."""
    shape = (env.n_states, env.model.n_actions)
    if optimistic is not None and t < optimistic[0]:
        return np.full(shape, optimistic[1])
    return maxq_init(earlier) if earlier else np.zeros(shape)
