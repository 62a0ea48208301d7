"""Self-checks for the book's exercises.

Each ``check_*`` function compares a reader's answer with the exact result computed by
the library (the planner, the task algebra) and returns a :class:`Verdict`: it is truthy
when the answer is right, and its text says *what* is wrong when it is not (which cell,
which goal, by how much), without printing the solution.

An unanswered exercise is written ``answer = ...`` (Python's ``Ellipsis``); the checks
say "not answered yet" for it.

Strict mode, for students checking their work with ``pytest --nbval-lax``: with the
environment variable ``BOOLRL_EXERCISES=strict``, a wrong or unanswered exercise raises
:class:`ExerciseFailed` (an ``AssertionError``), so the notebook fails under nbval::

    BOOLRL_EXERCISES=strict pytest --nbval-lax my_copy_of_02_task_algebra.ipynb

Without it (the default), checks only report, so a notebook with unanswered exercises
still runs top to bottom.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .evf import EVF
from .planning import evaluate, extended_reward, solve_evf, solve_q
from .tasks import Task, base_tasks, table1_base_tasks
from .world import ACTIONS, STAY, FourRooms

__all__ = [
    "Verdict",
    "ExerciseFailed",
    "ExerciseSetupError",
    "check_transition",
    "check_shortest_path",
    "check_q_star",
    "check_table1",
    "check_table1_expression",
    "check_base_tasks",
    "check_base_task_counts",
    "check_extended_reward",
    "check_evf_from_max",
    "check_greedy_optimal",
]

_STRICT_ENV = "BOOLRL_EXERCISES"


class ExerciseFailed(AssertionError):
    """Raised in strict mode (``BOOLRL_EXERCISES=strict``) when an answer is wrong or missing."""


class ExerciseSetupError(ValueError):
    """A check was called with a bad *question* (not a bad answer): e.g. a cell that is a wall."""


@dataclass(frozen=True)
class Verdict:
    """The outcome of a self-check.

    Attributes
    ----------
    ok : bool
        True when the answer is right.
    message : str
        A sentence for the reader: confirmation, or what is wrong.
    exercise : str
        Which check produced it (the function's name).
    """

    ok: bool
    message: str
    exercise: str

    def __bool__(self) -> bool:
        return self.ok

    def __str__(self) -> str:
        return ("✔ Right. " if self.ok else "✘ Not yet. ") + self.message

    __repr__ = __str__


def _verdict(ok: bool, message: str, exercise: str) -> Verdict:
    v = Verdict(bool(ok), message, exercise)
    if not v.ok and os.environ.get(_STRICT_ENV, "").strip().lower() == "strict":
        raise ExerciseFailed(f"{exercise}: {v}")
    return v


def _unanswered(answer: Any, exercise: str, what: str) -> Verdict | None:
    if answer is Ellipsis:
        return _verdict(False, f"Not answered yet: replace `...` with {what}.", exercise)
    return None


def _world(env: FourRooms | None, slip_prob: float | None = None) -> FourRooms:
    if env is None:
        return FourRooms(slip_prob=0.0 if slip_prob is None else slip_prob)
    if not isinstance(env, FourRooms):
        raise ExerciseSetupError(f"env must be a FourRooms world, got {type(env).__name__}")
    return env


def _cell(env: FourRooms, cell: Any, what: str) -> int:
    try:
        return env.state_of(cell)
    except ValueError as err:
        raise ExerciseSetupError(f"{what}: {err}") from None


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def _sentence(parts: list[str]) -> str:
    """Join clauses into one sentence: first letter upper-case, one final full stop."""
    text = "; ".join(parts)
    text = text[:1].upper() + text[1:]
    return text if text.endswith((".", "?", "!")) else text + "."


# ----------------------------------------------------------------------------- chapter 1
def check_transition(answer: Any, cell: tuple[int, int], action: int, slip_prob: float,
                     env: FourRooms | None = None) -> Verdict:
    """Check a hand-written row of the transition kernel, ``ρ_(s,a)`` = ``P[s, a, :]``.

    Parameters
    ----------
    answer : mapping from (row, col) to float
        The probability of each next cell; cells left out count as 0.
    cell : (row, col)
        The state ``s``.
    action : int
        The action ``a`` (0 UP, 1 RIGHT, 2 DOWN, 3 LEFT, 4 STAY).
    slip_prob : float
        The world's slip probability.
    env : FourRooms, optional
        The world (default: the 40-goal Four Rooms with ``slip_prob``).
    """
    name = "check_transition"
    env = _world(env, slip_prob)
    if env.slip_prob != slip_prob:
        raise ExerciseSetupError(f"env has slip_prob={env.slip_prob}, the question says {slip_prob}")
    s = _cell(env, cell, "cell")
    if isinstance(action, bool) or not isinstance(action, (int, np.integer)) or not 0 <= action < len(ACTIONS):
        raise ExerciseSetupError(f"action must be an integer in 0..{len(ACTIONS) - 1}, got {action!r}")
    if (v := _unanswered(answer, name, "a dict {(row, col): probability}")) is not None:
        return v
    if not isinstance(answer, Mapping):
        return _verdict(False, f"The answer should be a dict mapping (row, col) cells to probabilities, "
                               f"got a {type(answer).__name__}.", name)
    exact = env.model.P[s, int(action)]
    mine = np.zeros(env.n_states)
    for key, p in answer.items():
        try:
            t = env.state_of(key)
        except ValueError:
            return _verdict(False, f"{key!r} is not a free cell of the map: the agent can never be there "
                                   "(moving into a wall leaves it where it was).", name)
        try:
            mine[t] += float(p)
        except (TypeError, ValueError):
            return _verdict(False, f"The probability given for {key!r} is not a number: {p!r}.", name)
    if np.any(mine < 0):
        return _verdict(False, "Probabilities cannot be negative.", name)
    total = mine.sum()
    if not math.isclose(total, 1.0, abs_tol=1e-6):
        return _verdict(False, f"Your probabilities add up to {_fmt(total)}, not 1. Every bit of "
                               "probability must land somewhere — including on the cell itself when a "
                               "move (or a slip) runs into a wall.", name)
    wrong = [t for t in range(env.n_states) if not math.isclose(mine[t], exact[t], abs_tol=1e-6)]
    if not wrong:
        return _verdict(True, f"That is P[s, {ACTIONS[action]}, ·] for s = {tuple(cell)} with "
                              f"slip_prob = {slip_prob}.", name)
    problems = []
    for t in wrong[:3]:
        c = env.cells[t]
        if exact[t] == 0:
            problems.append(f"{c} cannot be reached in one step")
        else:
            problems.append(f"the probability of {c} is {'too high' if mine[t] > exact[t] else 'too low'}")
    hint = ""
    if int(action) == STAY:
        hint = " Hint: STAY never slips."
    elif exact[s] > 0 and mine[s] < exact[s] - 1e-6:
        hint = " Hint: a slip into a wall leaves the agent where it is."
    return _verdict(False, _sentence(problems) + hint, name)


def check_shortest_path(answer: Any, start: tuple[int, int], goal: tuple[int, int],
                        env: FourRooms | None = None) -> Verdict:
    """Check the number of moves an optimal agent needs from ``start`` to ``goal``.

    The exact count is read off the planner: in a deterministic world the optimal value
    of the task desiring only ``goal`` is ``V*(start) = γ^d``, with ``d`` the number of
    moves (the final STAY is the ``d``-th step's successor and is not counted as a move).
    """
    name = "check_shortest_path"
    env = _world(env)
    if env.slip_prob != 0:
        raise ExerciseSetupError("shortest paths are read off V* in a deterministic world (slip_prob=0)")
    s = _cell(env, start, "start")
    if tuple(map(int, goal)) not in env.goals:
        raise ExerciseSetupError(f"goal {tuple(goal)} is not one of the world's goals")
    if (v := _unanswered(answer, name, "a whole number of moves")) is not None:
        return v
    if isinstance(answer, bool) or not isinstance(answer, (int, np.integer)):
        if isinstance(answer, float) and answer.is_integer():
            answer = int(answer)
        else:
            return _verdict(False, f"The answer should be a whole number of moves, got {answer!r}. "
                                   "(If you computed log(V)/log(γ), round it.)", name)
    task = Task.from_goals(env.goals, [goal])
    v_star = solve_q(env, task).max(axis=1)[s]
    d = int(round(math.log(v_star) / math.log(env.gamma)))
    if answer == d:
        return _verdict(True, f"{d} moves: V*({tuple(start)}) = γ^{d} = {v_star:.4f}.", name)
    if answer == d + 1:
        msg = "One too many: do not count the final STAY, only the moves (V* = γ^moves)."
    elif answer < d:
        msg = "Too few: the walls force a detour through the hallways."
    else:
        msg = "Too many: there is a shorter route."
    return _verdict(False, msg, name)


def check_q_star(answer: Any, task: Task, env: FourRooms | None = None, atol: float = 1e-6) -> Verdict:
    """Check a reader's ``Q*(s, a)`` (e.g. from their own value iteration) against the planner.

    Parameters
    ----------
    answer : ndarray, shape (S, A)
    task : Task
    env : FourRooms, optional
    atol : float
        Largest allowed absolute error.
    """
    name = "check_q_star"
    env = _world(env)
    if (v := _unanswered(answer, name, f"an array of shape ({env.n_states}, {len(ACTIONS)})")) is not None:
        return v
    try:
        q = np.asarray(answer, dtype=float)
    except (TypeError, ValueError):
        return _verdict(False, f"The answer should be a numeric array, got {type(answer).__name__}.", name)
    exact = solve_q(env, task)
    if q.shape != exact.shape:
        return _verdict(False, f"Q* has shape (S, A) = {exact.shape}, yours has shape {q.shape}.", name)
    if not np.isfinite(q).all():
        return _verdict(False, "Your Q contains NaN or infinite values.", name)
    err = np.abs(q - exact)
    if err.max() <= atol:
        return _verdict(True, f"Your Q matches the exact Q* to within {atol:g} everywhere.", name)
    s, a = np.unravel_index(int(err.argmax()), err.shape)
    hints = []
    done = env.model.terminal
    if np.abs(q[done] - exact[done]).max() > atol:
        hints.append("check the terminal transitions (STAY on a goal): there is no future after them")
    if (q > exact + atol).any() and not (q < exact - atol).any():
        hints.append("your values are too high everywhere they differ: did you stop the future at terminal "
                     "transitions, and discount by γ?")
    elif (q < exact - atol).any() and not (q > exact + atol).any():
        hints.append("your values are too low: did you iterate until the values stop changing?")
    hint = (" Hint: " + _sentence(hints)) if hints else ""
    return _verdict(False, f"Largest error {err.max():.3g}, at cell {env.cells[s]}, action {ACTIONS[a]} "
                           f"({int((err > atol).sum())} of {err.size} entries are off).{hint}", name)


# ----------------------------------------------------------------------------- chapter 2
def _bits_str(bits: np.ndarray) -> str:
    return "".join("1" if b else "0" for b in bits)


def _as_task(x: Any, n_goals: int) -> Task | str:
    """The answer as a Task, or a sentence saying why it is not one."""
    if isinstance(x, Task):
        t = x
    else:
        try:
            t = Task(x)
        except (TypeError, ValueError) as err:
            return f"it is not a task ({err})"
    if t.n_goals != n_goals:
        return f"it has {t.n_goals} goals, not {n_goals}"
    return t


def check_table1(answer: Any) -> Verdict:
    """Check the paper's Table 1: the 16 tasks ``M_0 … M_15`` over four goals.

    ``answer`` is a sequence of 16 tasks (``Task`` or bool vectors of length 4), or an
    array of shape (4, 16) whose column ``i`` is ``M_i`` (rows are goals ``g_0 … g_3``).
    In the paper, goal ``g_j`` is desired by ``M_i`` exactly when bit ``j`` of ``i`` is 1.
    """
    name = "check_table1"
    if (v := _unanswered(answer, name, "the 16 tasks M_0 … M_15")) is not None:
        return v
    if isinstance(answer, np.ndarray) and answer.shape == (4, 16):
        columns = list(answer.T)
    else:
        try:
            columns = list(answer)
        except TypeError:
            return _verdict(False, "The answer should be 16 tasks (or a (4, 16) array).", name)
    if len(columns) != 16:
        return _verdict(False, f"Table 1 has 16 task columns M_0 … M_15, you gave {len(columns)}.", name)
    wrong = []
    for i, col in enumerate(columns):
        t = _as_task(col, 4)
        if isinstance(t, str):
            return _verdict(False, f"M_{i}: {t}.", name)
        exact = np.array([(i >> j) & 1 for j in range(4)], dtype=bool)
        if not np.array_equal(t.bits, exact):
            wrong.append(i)
    if not wrong:
        return _verdict(True, "All 16 columns match the paper's Table 1.", name)
    hint = ""
    if all(np.array_equal(Task(columns[i]).bits[::-1], [(i >> j) & 1 for j in range(4)]) for i in range(16)):
        hint = " Your goals are upside down: g_0 is the lowest bit of i."
    return _verdict(False, f"Columns {', '.join(f'M_{i}' for i in wrong)} differ from the paper's.{hint}", name)


def check_table1_expression(i: int, answer: Any) -> Verdict:
    """Check a Boolean expression for Table 1's task ``M_i`` in terms of ``M_a`` and ``M_b``.

    Parameters
    ----------
    i : int
        Which task, 0 … 15.
    answer : callable
        ``answer(a, b)`` builds a task from two tasks with ``~``, ``&`` and ``|``, e.g.
        ``lambda a, b: a & ~b``. It is called with the paper's ``M_a = 0011`` and
        ``M_b = 0101`` and must return ``M_i``; it is also called with other tasks, to make
        sure it really is an expression in ``a`` and ``b`` and not a constant.
    """
    name = "check_table1_expression"
    if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < 16:
        raise ExerciseSetupError(f"Table 1 has tasks M_0 … M_15, got i={i!r}")
    if (v := _unanswered(answer, name, "a function, e.g. `lambda a, b: a & ~b`")) is not None:
        return v
    if not callable(answer):
        return _verdict(False, "The answer should be a function of two tasks, e.g. `lambda a, b: a & ~b`, "
                               f"got a {type(answer).__name__}.", name)
    m_a, m_b = table1_base_tasks(4)
    exact = Task([(i >> j) & 1 for j in range(4)])
    try:
        got = answer(m_a, m_b)
    except Exception as err:  # the reader's code: report, do not crash the notebook
        return _verdict(False, f"Calling your function with M_a, M_b raised {type(err).__name__}: {err}", name)
    t = _as_task(got, 4)
    if isinstance(t, str):
        return _verdict(False, f"Your function's result is not a task over four goals: {t}.", name)
    if t != exact:
        goals = [f"g_{j}" for j in range(4) if t.bits[j] != exact.bits[j]]
        return _verdict(False, f"Your expression gives {t!r} (goals g_0…g_3), but M_{i} is {exact!r}: "
                               f"it is wrong at {', '.join(goals)}. Remember g_0 has label 00 "
                               "(neither M_a nor M_b), g_3 has label 11 (both).", name)
    # The same Boolean function applied to another pair of tasks (8 goals, all four
    # input combinations twice) must give the pointwise result.
    a8 = Task([0, 0, 1, 1, 1, 1, 0, 0])
    b8 = Task([0, 1, 0, 1, 1, 0, 1, 0])
    try:
        got8 = answer(a8, b8)
    except Exception as err:
        return _verdict(False, f"Your function only works on four-goal tasks ({type(err).__name__}: {err}); "
                               "write it with ~, & and | of a and b only.", name)
    want8 = Task([bool((i >> (2 * int(x) + int(y))) & 1) for x, y in zip(a8.bits, b8.bits)])
    if not isinstance(got8, Task) or got8 != want8:
        return _verdict(False, "Your function returns M_i for M_a and M_b, but not because of them: write it "
                               "with ~, & and | of its arguments a and b (no fixed task vectors).", name)
    return _verdict(True, f"Your expression builds M_{i} = {exact!r} from M_a and M_b.", name)


def check_base_tasks(answer: Any, n_goals: int = 40) -> Verdict:
    """Check base tasks built from the Boolean table with labels ``1 … n_goals``.

    The expected answer is :func:`boolrl.base_tasks`: goal ``i`` (0-based) gets label
    ``i + 1`` in binary with ``k = ⌈log2(n_goals + 1)⌉`` bits, and base task ``j`` desires
    the goals whose label has bit ``k − 1 − j`` set (most significant bit first).
    """
    name = "check_base_tasks"
    if isinstance(n_goals, bool) or not isinstance(n_goals, (int, np.integer)) or n_goals < 1:
        raise ExerciseSetupError(f"n_goals must be a positive integer, got {n_goals!r}")
    if (v := _unanswered(answer, name, "a list of Tasks")) is not None:
        return v
    exact = base_tasks(int(n_goals))
    try:
        mine = list(answer)
    except TypeError:
        return _verdict(False, f"The answer should be a list of tasks, got a {type(answer).__name__}.", name)
    tasks = []
    for j, x in enumerate(mine):
        t = _as_task(x, int(n_goals))
        if isinstance(t, str):
            return _verdict(False, f"Base task {j}: {t}.", name)
        tasks.append(t)
    if len(tasks) != len(exact):
        return _verdict(False, f"{n_goals} goals with labels 1…{n_goals} need ⌈log2({n_goals} + 1)⌉ = "
                               f"{len(exact)} base tasks (bits per label), you gave {len(tasks)}.", name)
    if tasks == exact:
        return _verdict(True, f"These are the {len(exact)} base tasks of boolrl.base_tasks({n_goals}).", name)
    if set(tasks) == set(exact):
        return _verdict(False, "Right tasks, wrong order: base task 0 should be the most significant bit "
                               "of the labels (like the paper's M_a).", name)
    shifted = table1_base_tasks(int(n_goals)) if n_goals >= 2 else []
    if tasks == shifted:
        return _verdict(False, "These are the labels 0…G−1 of the paper's Table 1; use labels 1…G so that "
                               "every goal is desired by some base task.", name)
    j = next(j for j in range(len(exact)) if tasks[j] != exact[j])
    goals = np.flatnonzero(tasks[j].bits != exact[j].bits)
    return _verdict(False, f"Base task {j} is wrong at goals {', '.join(map(str, goals[:5]))}"
                           f"{' …' if len(goals) > 5 else ''} (goal i has label i + 1).", name)


def check_base_task_counts(answer: Any, low: int = 2, high: int = 64) -> Verdict:
    """Check the goal counts ``|G|`` in ``low … high`` for which the two label schemes differ.

    Table 1's labels ``0 … |G|−1`` need ``⌈log2 |G|⌉`` base tasks, boolrl's labels
    ``1 … |G|`` need ``⌈log2(|G| + 1)⌉``. ``answer`` is a collection of integers.
    """
    name = "check_base_task_counts"
    if not (isinstance(low, int) and isinstance(high, int) and 2 <= low <= high):
        raise ExerciseSetupError(f"need integers 2 <= low <= high, got low={low!r}, high={high!r}")
    if (v := _unanswered(answer, name, "a list of goal counts")) is not None:
        return v
    try:
        mine = {int(x) for x in answer}
    except (TypeError, ValueError):
        return _verdict(False, "The answer should be a collection of whole numbers (goal counts).", name)
    exact = {n for n in range(low, high + 1)
             if len(table1_base_tasks(n)) != len(base_tasks(n))}
    if mine == exact:
        return _verdict(True, f"They differ exactly for |G| in {sorted(exact)}: the powers of two, where "
                              "labels 0…|G|−1 fill all k bits and one more label needs one more bit.", name)
    missing, extra = sorted(exact - mine), sorted(mine - exact)
    parts = []
    if missing:
        parts.append(f"you missed {len(missing)} value(s), e.g. |G| = {missing[0]}")
    if extra:
        n = extra[0]
        if low <= n <= high:
            parts.append(f"for |G| = {n} both schemes need {len(base_tasks(n))} base tasks")
        else:
            parts.append(f"{n} is outside the range {low}…{high}")
    return _verdict(False, _sentence(parts), name)


# ----------------------------------------------------------------------------- chapter 3
def check_extended_reward(answer: Any, task: Task, queries: Iterable[tuple[Any, Any, int]],
                          env: FourRooms | None = None) -> Verdict:
    """Check hand-computed values of the extended reward ``r̄(s, g, a)`` (Definition 1).

    Parameters
    ----------
    answer : sequence of float
        One value per query, in order.
    task : Task
    queries : iterable of (cell, goal cell, action)
    env : FourRooms, optional
    """
    name = "check_extended_reward"
    env = _world(env)
    qs = []
    for cell, goal, a in queries:
        s = _cell(env, cell, "query cell")
        gkey = tuple(map(int, goal))
        if gkey not in env.goals:
            raise ExerciseSetupError(f"query goal {gkey} is not one of the world's goals")
        qs.append((s, env.goals.index(gkey), int(a), tuple(cell), gkey))
    if (v := _unanswered(answer, name, f"a list of {len(qs)} numbers")) is not None:
        return v
    try:
        mine = [float(x) for x in answer]
    except (TypeError, ValueError):
        return _verdict(False, f"The answer should be a list of {len(qs)} numbers.", name)
    if len(mine) != len(qs):
        return _verdict(False, f"There are {len(qs)} queries, you gave {len(mine)} values.", name)
    rbar = extended_reward(env.model, task)
    wrong = [(k, q) for k, q in enumerate(qs) if not math.isclose(mine[k], rbar[q[0], q[1], q[2]], abs_tol=1e-9)]
    if not wrong:
        return _verdict(True, f"All {len(qs)} values of r̄ are right.", name)
    k, (s, g, a, cell, gcell) = wrong[0]
    at_goal = env.model.goal_of_state[s]
    if a != STAY or at_goal < 0:
        why = "only STAY on a goal pays anything"
    elif at_goal != g:
        why = "the agent ends at a goal other than the one it aims for, so r̄ = 0 whatever the task"
    else:
        why = "the agent ends at the goal it aims for, so r̄ is the task's own reward there"
    return _verdict(False, f"Query {k} (s = {cell}, g = {gcell}, a = {ACTIONS[a]}) is wrong: {why}.", name)


def check_evf_from_max(answer: Any, task: Task, env: FourRooms | None = None, atol: float = 1e-9) -> Verdict:
    """Check an EVF built from ``Q̄*_MAX`` and the task vector, against ``solve_evf(env, task)``.

    ``answer`` is an :class:`EVF` or an array of shape (S, G, A).
    """
    name = "check_evf_from_max"
    env = _world(env)
    if (v := _unanswered(answer, name, f"an array of shape ({env.n_states}, {env.n_goals}, {len(ACTIONS)})")) is not None:
        return v
    values = answer.values if isinstance(answer, EVF) else answer
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        return _verdict(False, f"The answer should be an array (or EVF), got {type(answer).__name__}.", name)
    exact = solve_evf(env, task).values
    if arr.shape != exact.shape:
        if arr.shape == (env.n_goals,) or arr.ndim < 3:
            hint = " Broadcast the task vector over the goal axis: bits[None, :, None]."
        else:
            hint = ""
        return _verdict(False, f"Q̄ has shape (S, G, A) = {exact.shape}, yours has shape {arr.shape}.{hint}", name)
    err = np.abs(arr - exact)
    if err.max() <= atol:
        return _verdict(True, f"Your Q̄ equals solve_evf(env, task) to within {atol:g}.", name)
    bad_goals = np.flatnonzero(err.max(axis=(0, 2)) > atol)
    desired = task.bits[bad_goals]
    if desired.all():
        why = "at these goals the task is desired, so Q̄ should equal Q̄_MAX there"
    elif not desired.any():
        why = "at these goals the task is not desired, so Q̄ should be 0 there"
    else:
        why = "it is wrong both at desired and undesired goals: scale Q̄_MAX by the task's bit at each goal"
    return _verdict(False, f"Wrong at {len(bad_goals)} goal(s), e.g. g = {env.goals[bad_goals[0]]}: {why}.", name)


def check_greedy_optimal(answer: Any, task: Task, env: FourRooms | None = None, atol: float = 1e-9) -> Verdict:
    """Check that a policy (or an EVF's / a Q-table's greedy policy) is optimal for ``task``.

    ``answer`` is an :class:`EVF`, a Q-table of shape (S, A) or a policy of shape (S,). Its
    exact return from every state (:func:`boolrl.evaluate`) is compared with ``V*``.
    """
    name = "check_greedy_optimal"
    env = _world(env)
    if (v := _unanswered(answer, name, "an EVF, a Q table (S, A) or a policy (S,)")) is not None:
        return v
    if isinstance(answer, EVF):
        if answer.spec != env.spec_key:
            return _verdict(False, "This EVF belongs to another world (map, goals, slips or γ differ).", name)
        policy = answer.policy()
    else:
        arr = np.asarray(answer)
        if arr.shape == (env.n_states, len(ACTIONS)) and np.issubdtype(arr.dtype, np.number):
            policy = arr.argmax(axis=1)
        elif arr.shape == (env.n_states,) and np.issubdtype(arr.dtype, np.integer):
            policy = arr
        else:
            return _verdict(False, f"Expected an EVF, a Q table of shape ({env.n_states}, {len(ACTIONS)}) or "
                                   f"an integer policy of shape ({env.n_states},), got shape {arr.shape}.", name)
        if policy.min() < 0 or policy.max() >= len(ACTIONS):
            return _verdict(False, f"Actions must be in 0..{len(ACTIONS) - 1}.", name)
    v_pi = evaluate(env, task, policy)
    v_star = solve_q(env, task).max(axis=1)
    gap = v_star - v_pi
    bad = np.flatnonzero(gap > atol)
    if bad.size == 0:
        return _verdict(True, f"Its greedy policy is optimal from all {env.n_states} states "
                              f"(its exact return equals V* to within {atol:g}).", name)
    worst = int(gap.argmax())
    return _verdict(False, f"Its greedy policy is suboptimal from {bad.size} of {env.n_states} states; "
                           f"worst at {env.cells[worst]}: return {v_pi[worst]:.4f} vs optimal {v_star[worst]:.4f}.",
                    name)


# ============================================================================= chapters 4–7
# (Appended by the chapters 4–7 writer. The algebra and the lifelong agent are imported
# inside the checks, so importing this module stays as light as it was.)
__all__ += [
    "check_composition",
    "check_wrong_goals",
    "check_two_goal_product",
]


def _goal_cells(answer: Any, env: FourRooms, name: str) -> set[int] | Verdict:
    """A collection of goal cells as goal indices, or a Verdict saying why it is not one."""
    try:
        items = list(answer)
    except TypeError:
        return _verdict(False, f"The answer should be a list of goal cells (row, col), got a "
                               f"{type(answer).__name__}.", name)
    out: set[int] = set()
    for item in items:
        try:
            cell = (int(item[0]), int(item[1]))
            if len(item) != 2:
                raise ValueError
        except (TypeError, ValueError, IndexError):
            return _verdict(False, f"{item!r} is not a (row, col) cell.", name)
        if cell not in env.goals:
            return _verdict(False, f"{cell} is not one of the world's goals.", name)
        out.add(env.goals.index(cell))
    return out


def _evf_answer(answer: Any, env: FourRooms, name: str) -> np.ndarray | Verdict:
    """An answer that should be an EVF or an (S, G, A) array, as a float array, or a Verdict why not."""
    shape = (env.n_states, env.n_goals, len(ACTIONS))
    if (v := _unanswered(answer, name, f"an array of shape {shape}")) is not None:
        return v
    try:
        arr = np.asarray(answer.values if isinstance(answer, EVF) else answer, dtype=float)
    except (TypeError, ValueError):
        return _verdict(False, f"The answer should be an array (or EVF), got {type(answer).__name__}.", name)
    if arr.shape != shape:
        return _verdict(False, f"Q̄ has shape (S, G, A) = {shape}, yours has shape {arr.shape}.", name)
    if not np.isfinite(arr).all():
        return _verdict(False, "Your Q̄ contains NaN or infinite values.", name)
    return arr


# ----------------------------------------------------------------------------- chapter 4
def check_composition(answer: Any, task: Task, env: FourRooms | None = None, atol: float = 1e-9) -> Verdict:
    """Check an EVF composed by hand (Theorem 2) against the planner's ``Q̄*`` of the composed task.

    Parameters
    ----------
    answer : EVF or ndarray, shape (S, G, A)
        The reader's composed ``Q̄``.
    task : Task
        The task the composition stands for (e.g. ``m_a & ~m_b``); by Theorem 3 the
        composed EVF must equal ``solve_evf(env, task)``.
    env : FourRooms, optional
    atol : float
    """
    name = "check_composition"
    env = _world(env)
    arr = _evf_answer(answer, env, name)
    if isinstance(arr, Verdict):
        return arr
    exact = solve_evf(env, task)
    err = np.abs(arr - exact.values)
    if err.max() <= atol:
        return _verdict(True, f"Your composed Q̄ equals the optimal EVF of the composed task "
                              f"(solve_evf) to within {atol:g}: Theorem 3 at work.", name)
    hints = []
    if (arr < -atol).any():
        hints.append("some values are negative, but every Q̄ here lies between 0 and Q̄_MAX: negation is "
                     "Q̄_MAX − Q̄, not −Q̄")
    elif (arr > exact.upper + atol).any():
        hints.append("some values exceed Q̄_MAX: negation is Q̄_MAX − Q̄, not 1 − Q̄ (Q̄_MAX is not 1 away "
                     "from the goal)")
    bad_goals = np.flatnonzero(err.max(axis=(0, 2)) > atol)
    desired = task.bits[bad_goals]
    if desired.all():
        where = "the composed task desires these goals, so Q̄ should equal Q̄_MAX there"
    elif not desired.any():
        where = "the composed task does not desire these goals, so Q̄ should be 0 there"
    else:
        where = "it is wrong at goals the task desires and at goals it does not"
    first = env.goals[bad_goals[0]]
    hint = (" Hint: " + _sentence(hints)) if hints else ""
    return _verdict(False, f"Wrong at {len(bad_goals)} of {env.n_goals} goals, e.g. g = {first}: {where}.{hint}",
                    name)


def check_wrong_goals(answer: Any, expression: str, learned: Mapping[str, Task],
                      env: FourRooms | None = None) -> Verdict:
    """Check the goals at which a composition over a small library goes wrong without ``Q̄_MAX``.

    The library's EVFs are the exact ones of the ``learned`` tasks, with bounds taken from
    the library itself (:func:`boolrl.library_evfs`: ``Q̄_MAX`` := their OR). The check
    composes ``expression`` over them, compares goal by goal with the planner's EVF of the
    task the expression denotes, and expects ``answer`` to list exactly the goal cells
    where the two differ.

    Parameters
    ----------
    answer : collection of (row, col)
    expression : str
        Over the names of ``learned``.
    learned : mapping of name → Task
    env : FourRooms, optional
    """
    from .algebra import compose  # lazy: see the note above chapter 4
    from .library import library_evfs

    name = "check_wrong_goals"
    env = _world(env)
    if not learned:
        raise ExerciseSetupError("the library must hold at least one task")
    if (v := _unanswered(answer, name, "a list of goal cells (row, col)")) is not None:
        return v
    mine = _goal_cells(answer, env, name)
    if isinstance(mine, Verdict):
        return mine
    target = compose(expression, dict(learned))
    library = library_evfs({n: solve_evf(env, t) for n, t in learned.items()})
    composed = compose(expression, library)
    exact = solve_evf(env, target)
    wrong = set(np.flatnonzero(np.abs(composed.values - exact.values).max(axis=(0, 2)) > 1e-9).tolist())
    if mine == wrong:
        return _verdict(True, f"The composition is wrong at exactly these {len(wrong)} goals: the task desires "
                              "them, but no learned task does, so the library's Q̄_MAX is 0 there.", name)
    missing, extra = sorted(wrong - mine), sorted(mine - wrong)
    parts = []
    if missing:
        parts.append(f"you missed {len(missing)} goal(s), e.g. {env.goals[missing[0]]}")
    if extra:
        g = extra[0]
        why = ("the composed task does not desire it, and 0 is right there" if not target.bits[g]
               else "a learned task desires it, so the library knows Q̄_MAX there")
        parts.append(f"the composition is right at {env.goals[g]}: {why}")
    return _verdict(False, _sentence(parts), name)


def check_two_goal_product(answer: Any, env: FourRooms | None = None) -> Verdict:
    """Check two goals whose task is a single product over the base tasks.

    ``answer`` is two goal cells. Over :func:`boolrl.base_tasks` (labels ``1 … |G|``), the
    minimised sum of products of the task desiring just those two goals is one product
    when the two labels differ in one bit — or when don't-care labels (``0`` and those
    above ``|G|``, which no goal has) fill in the others.
    """
    from sympy.logic.boolalg import And, Or

    from .minimise import sop  # lazy: see the note above chapter 4

    name = "check_two_goal_product"
    env = _world(env)
    if (v := _unanswered(answer, name, "a list of two goal cells")) is not None:
        return v
    mine = _goal_cells(answer, env, name)
    if isinstance(mine, Verdict):
        return mine
    if len(mine) != 2:
        return _verdict(False, f"Give exactly two different goals; you gave {len(mine)}.", name)
    bases = base_tasks(env.n_goals)
    learned = {f"M_{chr(ord('a') + j)}": t for j, t in enumerate(bases)}
    expr = sop(Task(np.isin(np.arange(env.n_goals), sorted(mine))), learned)
    products = list(expr.args) if isinstance(expr, Or) else [expr]
    literals = [len(p.args) if isinstance(p, And) else 1 for p in products]
    i, j = sorted(mine)
    differ = bin((i + 1) ^ (j + 1)).count("1")
    cells = f"{env.goals[i]} and {env.goals[j]} (labels {i + 1} and {j + 1}, {differ} bit(s) apart)"
    if len(products) == 1:
        how = ("the two products merge into one" if differ == 1
               else "don't-care labels, which no goal has, let one product cover both")
        return _verdict(True, f"{cells}: one product of {literals[0]} literals — {how}.", name)
    return _verdict(False, f"The task desiring {cells} needs {len(products)} products. Look for two goals "
                           "whose labels differ in a single bit.", name)


# ----------------------------------------------------------------------------- chapter 5
__all__ += ["check_expression", "check_solvability"]


def check_expression(answer: Any, target: Task, learned: Mapping[str, Task],
                     env: FourRooms | None = None) -> Verdict:
    """Check a typed Boolean expression over the learned tasks' names against a target task.

    The text is parsed by :func:`boolrl.parse` (never evaluated as Python), evaluated over
    the ``learned`` tasks with Theorem 1's ``~ & |`` and compared with ``target`` goal by goal.
    """
    from .algebra import compose  # lazy: see the note above chapter 4
    from .expr import ParseError, parse

    name = "check_expression"
    env = _world(env)
    if (v := _unanswered(answer, name, 'an expression in quotes, e.g. "A & ~B"')) is not None:
        return v
    if not isinstance(answer, str):
        return _verdict(False, f'Write the expression as text in quotes, e.g. "A & ~B"; got a '
                               f"{type(answer).__name__}.", name)
    try:
        expr = parse(answer)
    except ParseError as err:
        return _verdict(False, f"The expression does not parse: {err.message} (at position {err.position}).", name)
    unknown = sorted(str(s) for s in expr.free_symbols if str(s) not in learned)
    if unknown:
        return _verdict(False, f"Unknown name(s) {', '.join(unknown)}: the library has "
                               f"{', '.join(learned)}.", name)
    if not expr.free_symbols:
        return _verdict(False, "Your expression is a constant (true or false); use the library's tasks.", name)
    got = compose(expr, dict(learned))
    if got == target:
        return _verdict(True, f"It selects exactly the {len(target.desired())} goal(s) of the target.", name)
    missing = [env.goals[g] for g in np.flatnonzero(target.bits & ~got.bits)]
    extra = [env.goals[g] for g in np.flatnonzero(got.bits & ~target.bits)]
    parts = []
    if missing:
        parts.append(f"it misses {len(missing)} goal(s) the target desires, e.g. {missing[0]}")
    if extra:
        parts.append(f"it selects {len(extra)} goal(s) the target does not desire, e.g. {extra[0]}")
    return _verdict(False, _sentence(parts), name)


def check_solvability(answer: Any, targets: Mapping[str, Task], learned: Mapping[str, Task]) -> Verdict:
    """Check a classification of target tasks as zero-shot ``"ok"``, ``"boolean"`` or ``"coverage"``.

    The truth is computed here from the bits alone: ``"boolean"`` when two goals have the
    same signature (the learned tasks' bits) but the target desires only one of them;
    otherwise ``"coverage"`` when the target desires a goal that no learned task desires;
    otherwise ``"ok"``.

    Parameters
    ----------
    answer : mapping of target name → "ok", "boolean" or "coverage"
    targets, learned : mappings of name → Task
    """
    name = "check_solvability"
    kinds = ("ok", "boolean", "coverage")
    if (v := _unanswered(answer, name, 'a dict {name: "ok" | "boolean" | "coverage"}')) is not None:
        return v
    if not isinstance(answer, Mapping):
        return _verdict(False, f"The answer should be a dict from target names to one of {kinds}.", name)
    if set(answer) != set(targets):
        return _verdict(False, f"Classify exactly the targets {', '.join(targets)}.", name)
    bad = [k for k, x in answer.items() if x not in kinds]
    if bad:
        return _verdict(False, f"{bad[0]!r}: the classification must be one of {kinds}, got {answer[bad[0]]!r}.", name)
    bits = np.array([t.bits for t in learned.values()], dtype=bool)  # (K, G)
    truth = {}
    for key, t in targets.items():
        sig = [tuple(col) for col in bits.T]
        want: dict[tuple, set] = {}
        for s, w in zip(sig, t.bits):
            want.setdefault(s, set()).add(bool(w))
        if any(len(v) == 2 for v in want.values()):
            truth[key] = "boolean"
        elif (t.bits & ~bits.any(axis=0)).any():
            truth[key] = "coverage"
        else:
            truth[key] = "ok"
    wrong = [k for k in targets if answer[k] != truth[k]]
    if not wrong:
        return _verdict(True, f"All {len(targets)} classified correctly.", name)
    k = wrong[0]
    hint = {"boolean": "two of its goals look the same to every learned task, and it desires only one of them",
            "coverage": "its expression exists, but it desires a goal no learned task desires",
            "ok": "it has an expression and every goal it desires is desired by some learned task"}[truth[k]]
    return _verdict(False, f"{len(wrong)} of {len(targets)} wrong; e.g. {k!r} is not {answer[k]!r}: {hint}.", name)


# ----------------------------------------------------------------------------- chapter 6
__all__ += ["check_decisions", "check_decide"]


def _must_learn(task: Task, learned: list[Task]) -> bool:
    """Algorithm 1's test from the bits alone: learn unless every signature class is uniform in
    ``task`` and every goal it desires is desired by some learned task."""
    bits = np.array([t.bits for t in learned], dtype=bool).reshape(len(learned), task.n_goals)
    seen: dict[bytes, bool] = {}
    for g in range(task.n_goals):
        key = bits[:, g].tobytes()
        if seen.setdefault(key, bool(task.bits[g])) != bool(task.bits[g]):
            return True
    return bool((task.bits & ~bits.any(axis=0)).any())


def _lifetime(tasks: Iterable[Task]) -> list[bool]:
    learned: list[Task] = []
    out = []
    for t in tasks:
        learn = _must_learn(t, learned)
        if learn:
            learned.append(t)
        out.append(learn)
    return out


def check_decisions(answer: Any, tasks: Iterable[Task]) -> Verdict:
    """Check Algorithm 1's learn/compose decisions for a sequence of tasks (True = learn).

    The truth is computed from the task bits alone (signatures and coverage), not by the
    lifelong agent.
    """
    name = "check_decisions"
    tasks = list(tasks)
    if (v := _unanswered(answer, name, f"a list of {len(tasks)} booleans (True = learn)")) is not None:
        return v
    try:
        mine = [bool(x) for x in answer]
    except TypeError:
        return _verdict(False, "The answer should be a list of booleans, one per task.", name)
    if len(mine) != len(tasks):
        return _verdict(False, f"There are {len(tasks)} tasks, you gave {len(mine)} decisions.", name)
    truth = _lifetime(tasks)
    if mine == truth:
        return _verdict(True, f"The agent learns {sum(truth)} of the {len(tasks)} tasks and composes the rest.", name)
    k = next(i for i, (a, b) in enumerate(zip(mine, truth)) if a != b)
    why = ("with the tasks learned before it, it is expressible and every goal it desires is covered"
           if not truth[k] else "with the tasks learned before it, it is not expressible or not covered")
    return _verdict(False, f"Task {k} (0-based) is wrong: {why}. (Decisions after a wrong one depend on it.)", name)


def check_decide(answer: Any, n_goals: int = 8, lifetimes: int = 30, seed: int = 0) -> Verdict:
    """Check a reader's ``decide(task, learned) -> bool`` (True = learn) on random lifetimes.

    ``learned`` is passed as a dict name → Task of the tasks learned so far. Each lifetime is
    12 tasks over ``n_goals`` goals: half single- or two-goal tasks, half uniform ones, so that
    both failures (Boolean and coverage) and compositions occur.
    """
    name = "check_decide"
    if (v := _unanswered(answer, name, "a function decide(task, learned) -> bool")) is not None:
        return v
    if not callable(answer):
        return _verdict(False, f"The answer should be a function, got a {type(answer).__name__}.", name)
    rng = np.random.default_rng(seed)
    for life in range(lifetimes):
        learned: dict[str, Task] = {}
        for step in range(12):
            if step % 2:
                task = Task(rng.random(n_goals) < 0.5)
            else:
                task = Task(np.isin(np.arange(n_goals), rng.choice(n_goals, size=rng.integers(1, 3), replace=False)))
            truth = _must_learn(task, list(learned.values()))
            try:
                got = answer(task, dict(learned))
            except Exception as err:  # the reader's code: report, do not crash
                return _verdict(False, f"Your function raised {type(err).__name__}: {err}", name)
            if not isinstance(got, (bool, np.bool_)):
                return _verdict(False, f"decide must return True (learn) or False (compose), got {got!r}.", name)
            if bool(got) != truth:
                what = "learn" if truth else "compose"
                return _verdict(False, f"Lifetime {life}, task {step}: {task!r} with {len(learned)} learned task(s) "
                                       f"should {what}, yours says {'learn' if got else 'compose'}.", name)
            if truth:
                learned[f"T{len(learned)}"] = task
    return _verdict(True, f"Your decisions match Algorithm 1 on {lifetimes} random lifetimes.", name)


# ----------------------------------------------------------------------------- chapter 7
__all__ += ["check_masked_evf", "check_slip_gap"]


def check_masked_evf(answer: Any, task: Task, learned: Mapping[str, Task], env: FourRooms | None = None,
                     atol: float = 1e-9) -> Verdict:
    """Check the goal-set view's EVF for ``task`` from a library that knows only some goals.

    The library knows ``Q̄_MAX(·, g, ·)`` at the goals some ``learned`` task desires. The
    best EVF it can write down without learning is ``Q̄_MAX`` masked by ``task`` *and* by
    those covered goals; the check builds it from the planner's ``Q̄*_MAX``.
    """
    name = "check_masked_evf"
    env = _world(env)
    arr = _evf_answer(answer, env, name)
    if isinstance(arr, Verdict):
        return arr
    covered = np.zeros(env.n_goals, dtype=bool)
    for t in learned.values():
        covered |= t.bits
    q_max = solve_evf(env, Task.full(env.n_goals)).values
    want = (task.bits & covered)[None, :, None] * q_max
    err = np.abs(arr - want).max(axis=(0, 2))
    if err.max() <= atol:
        n = int((task.bits & ~covered).sum())
        return _verdict(True, f"That is Q̄_MAX masked goal by goal. It is the task's optimal EVF at every goal "
                              f"but the {n} desired goal(s) no learned task covers, which must be learned.", name)
    bad = np.flatnonzero(err > atol)
    g = int(bad[0])
    if task.bits[g] and not covered[g]:
        why = "the task desires it, but no learned task does: the library does not know Q̄_MAX there, so 0"
    elif task.bits[g]:
        why = "the task desires it and the library covers it: the value there is the library's Q̄_MAX"
    else:
        why = "the task does not desire it: 0"
    return _verdict(False, f"Wrong at {len(bad)} goal(s), e.g. {env.goals[g]}: {why}.", name)


def check_slip_gap(answer: Any, task: Task, slip_prob: float, rtol: float = 1e-6) -> Verdict:
    """Check the mean return gap ``mean_s (V*(s) − V^π(s))`` of the composed policy under slips.

    ``π`` is the greedy policy of the task's optimal EVF (which is what composition returns),
    ``argmax_a max_g Q̄*(s, g, a)``; both values are exact (:func:`boolrl.evaluate`).
    """
    name = "check_slip_gap"
    if not 0 <= slip_prob <= 1:
        raise ExerciseSetupError(f"slip_prob must be in [0, 1], got {slip_prob!r}")
    if (v := _unanswered(answer, name, "a number")) is not None:
        return v
    try:
        mine = float(answer)
    except (TypeError, ValueError):
        return _verdict(False, f"The answer should be a number, got {type(answer).__name__}.", name)
    env = FourRooms(slip_prob=slip_prob)
    v_star = solve_q(env, task).max(axis=1)
    v_pi = evaluate(env, task, solve_evf(env, task).policy())
    gap = float((v_star - v_pi).mean())
    if math.isclose(mine, gap, rel_tol=rtol, abs_tol=1e-12):
        return _verdict(True, f"The committed policy loses {gap:.3e} of return on average over start states.", name)
    if mine < 0:
        return _verdict(False, "The gap V* − V^π cannot be negative: nothing beats the optimal policy.", name)
    if math.isclose(mine, float(v_star.mean()), rel_tol=1e-6) or math.isclose(mine, float(v_pi.mean()), rel_tol=1e-6):
        return _verdict(False, "That is a mean return, not the difference of the two.", name)
    return _verdict(False, f"Not the gap: yours is {'too large' if mine > gap else 'too small'}. Average "
                           "V*(s) − V^π(s) over all states, both computed exactly.", name)
