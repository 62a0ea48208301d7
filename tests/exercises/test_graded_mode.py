"""Graded mode (a course's released copy, ``BOOLRL_GRADED=1``): every check of every chapter
still says that an answer is wrong, and which misconception it shows, but nothing a loop could
search the answer with — no element, no count, no value, no direction.

The exercises are the book's own (:func:`boolrl.book.notebooks.book_exercises`, from the
chapters' metadata), each asked as the course's grader asks it (:data:`boolrl.book.grading.GRADERS`
rebuilds every question from the library). A new exercise fails
:func:`test_every_exercise_of_the_book_has_wrong_answers_here` until it has wrong answers below.
"""

from __future__ import annotations

import re
from collections.abc import Callable

import numpy as np
import pytest
from wrong_answers import error_bound_with, forgetful_negate

from boolrl import LEFT, STAY, FourRooms, Task, base_tasks, library_evfs, solve_evf, solve_q, table1_base_tasks
from boolrl.book.exercises.common import GRADED_MODE_ENV, GRADED_NOTE
from boolrl.book.exercises.ch1_four_rooms import epsilon_samples
from boolrl.book.grading import GRADERS
from boolrl.book.notebooks import book_exercises

#: The autograded exercises with a chapter check (a multiple-choice question's graded mode, the same
#: for every letter, is tested in test_choices.py; a written part is graded by hand).
EXERCISES = {e.number: e for e in book_exercises() if e.has_code and not e.is_choice}
AUTOGRADED = {e.number for e in book_exercises() if e.has_code}
ENV = FourRooms()
BASES = dict(zip([f"M_{c}" for c in "abcdef"], base_tasks(40)))
CENTRES = [(3, 3), (3, 9), (9, 3), (9, 9)]


# --------------------------------------------------------------------------- wrong answers
# Each builds a few well-formed wrong answers to one exercise, as the grader asks it
# (boolrl.book.grading), with different elements wrong in each.
def _w_1_1():
    return [{(1, 2): 0.8, (2, 1): 0.2},  # the slip into the wall is missing
            {(1, 2): 1.0},  # no slips at all
            {(1, 2): 0.5, (2, 1): 0.1}]  # does not add up to 1


def _w_1_2():
    world = FourRooms(slip_prob=0.1)
    q = solve_q(world, Task.from_goals(world.goals, [(1, 11), (11, 1)]))
    one = q.copy()
    one[7, 2] += 0.5
    return [q + 0.01, q * 0.9, one]


def _w_1_3():
    means = epsilon_samples(Task.from_goals(ENV.goals, [(11, 11), (1, 11)]), ENV)
    return [{0.1: means[1.0], 1.0: means[0.1]}, {0.1: means[0.1] + 200, 1.0: means[1.0]}, {0.1: 0, 1.0: 0}]


def _q_update(Q, s, a, r, s_next, done, step, gamma, *, end=True, best=True, discount=True):
    target = r if done and end else r + (gamma if discount else 1.0) * (Q[s_next].max() if best else Q[s_next, a])
    new = Q.copy()
    new[s, a] = (1 - step) * Q[s, a] + step * target
    return new


def _w_1_4():
    return [lambda *args: _q_update(*args, end=False), lambda *args: _q_update(*args, best=False),
            lambda *args: _q_update(*args, discount=False)]


def _w_2_1():
    return [(lambda a, b: a & b, lambda a, b: a | b),
            (lambda a, b: a & ~b, lambda a, b: ~a & b),
            (lambda a, b: Task([0, 1, 1, 0]), lambda a, b: Task([1, 0, 0, 1]))]  # M_6 and M_9 as constants


def _w_2_2():
    bases = list(base_tasks(40))
    flipped = [~t if j == 2 else t for j, t in enumerate(bases)]
    return [bases[::-1], bases[:-1], flipped, list(table1_base_tasks(40))]


def _w_2_3():
    return [["11000", "00110", "10101"],  # written back to front (g_0 last)
            ["00111", "01100", "10101"], ["00011", "01110", "10101"], ["00011", "01100"]]


def _w_2_4():
    return [forgetful_negate, lambda task, known: task, lambda task, known: Task.full(task.n_goals)]


def _w_3_1():
    return [[0.0] * 5, [0.0, 1.0, 0.0, 1.0, 0.0], [-0.1] * 5]


def _w_3_2():
    slippery = FourRooms(slip_prob=0.2)
    q_max = solve_evf(slippery, Task.full(slippery.n_goals)).values
    exact = solve_evf(slippery, Task.from_goals(slippery.goals, CENTRES)).values
    return [np.zeros_like(exact), 0.5 * exact, q_max]


def _w_3_3():
    return [np.full(ENV.n_states, STAY), np.full(ENV.n_states, LEFT), np.zeros((ENV.n_states, 5))]


def _w_3_4():
    def update(pay_every_target, all_goals):
        def goql_update(Q, s, a, s_next, done, reached, bits, seen, step, gamma):
            new = Q.copy()
            for g in (range(Q.shape[1]) if all_goals else seen):
                if done:
                    y = float(bits[reached]) if pay_every_target else (float(bits[g]) if g == reached else 0.0)
                else:
                    y = gamma * Q[s_next, g].max()
                new[s, g, a] = (1 - step) * Q[s, g, a] + step * y
            return new
        return goql_update
    return [update(True, False), update(False, True), update(True, True)]


def _w_3_5():
    return [{"LEFT": 1, "RIGHT": 3, "STAY": 2}, {"LEFT": 3, "RIGHT": 3, "STAY": 1}, {"LEFT": 4, "RIGHT": 4, "STAY": 3}]


def _w_3_6():
    slippery = FourRooms(slip_prob=0.1)
    m1 = Task.from_goals(slippery.goals, [(1, 1), (11, 11)])
    gap = solve_q(slippery, m1) - solve_evf(slippery, m1).q()
    equal = np.argwhere(np.abs(gap) < 1e-12)
    return [(slippery.cells[s], int(a)) for s, a in equal[[0, len(equal) // 2, -1]]]


def _w_4_1():
    lib = library_evfs({n: solve_evf(ENV, t) for n, t in BASES.items()})
    q_b, q_c = lib["M_b"].values, lib["M_c"].values
    return [np.minimum(q_b, 1 - q_c), q_b, np.zeros_like(q_b)]


def _w_4_2():
    uncovered = [ENV.goals[g] for g in range(15)]  # the right answer (tests/exercises/test_ch4.py)
    return [[(1, 1)], [], list(ENV.goals), uncovered[1:], uncovered[:7] + [ENV.goals[39]]]


def _w_5_1():
    return ["top", "centres & left", "~top & ~left"]


def _w_5_2():
    names = ("corner", "bottom_right", "centres_top", "not_top_left")
    return [dict.fromkeys(names, "ok"), dict.fromkeys(names, "boolean"), dict.fromkeys(names, "coverage")]


def _w_5_3():
    return [[ENV.goals[0], ENV.goals[39]], [ENV.goals[5], ENV.goals[26]], [ENV.goals[2], ENV.goals[17]]]


def _w_5_4():  # the number of signature classes after the new task is learned
    return [25, 26, 50]


def _w_5_5():  # a minimal sum of products for the 3-variable map: not a sum of products, wrong, too long
    return ["M_a | M_b", "M_c | M_a & ~M_b"]


def _w_6_1():
    return [[True] * 6, [False] * 6, [True, False] * 3]


def _w_6_2():
    return [lambda task, learned: True, lambda task, learned: False, lambda task, learned: len(learned) < 2]


def _w_6_4():
    return [(1, 1), (40, 40), (6, 12)]  # too few, too many, the two agents swapped


def _w_7_1():
    return [0.5, 1e-9, 0.02]


def _w_7_2():
    bound = error_bound_with
    return [bound(lambda m, e: m - e), bound(lambda m, e: e), bound(lambda m, e: m + e, join=min),
            bound(lambda m, e: 2 * m + e)]


WRONG: dict[str, Callable[[], list]] = {
    "1.1": _w_1_1, "1.2": _w_1_2, "1.3": _w_1_3, "1.4": _w_1_4, "2.1": _w_2_1, "2.2": _w_2_2, "2.3": _w_2_3,
    "2.4": _w_2_4, "3.1": _w_3_1, "3.2": _w_3_2, "3.3": _w_3_3, "3.4": _w_3_4, "3.5": _w_3_5, "3.6": _w_3_6,
    "4.1": _w_4_1, "4.2": _w_4_2, "5.1": _w_5_1, "5.2": _w_5_2, "5.3": _w_5_3, "5.4": _w_5_4, "5.5": _w_5_5,
    "6.1": _w_6_1, "6.2": _w_6_2, "6.4": _w_6_4, "7.1": _w_7_1, "7.2": _w_7_2}

#: Numbers a graded message may contain: constants of its fixed wording (the "1" of "not 1 − Q̄",
#: the "0" of "so Q̄ should be 0"), the same for every answer. Anything else is a leak.
TEMPLATE_NUMBERS: dict[str, set[str]] = {
    "1.1": {"1"},  # "do not add up to 1"
    "1.3": {"5", "1", "1.0", "0.001", "1000"},  # how to run the measurement: runs=5, seed=1, alpha=1.0, …
    "1.4": {"1"},  # "(1 − step) Q[s, a] + step · y"
    "3.4": {"1"},  # "Definition 1"
    "2.1": {"00", "11"},  # "g_0 has label 00 …, g_3 has label 11"
    "2.2": {"0", "1"},  # "labels 0…G−1", "base task 0 should be …", "label i + 1"
    "2.3": {"0", "1"},  # as 2.2
    "2.4": {"1"},  # "Theorem 1's ¬"
    "3.1": {"0"},  # "r̄ = 0 whatever the task"
    "3.2": {"0"},  # "Q̄ should be 0 there"
    "4.1": {"1"},  # "not 1 − Q̄"
    "4.2": {"0"},  # "0 is right"
    "6.2": {"1"},  # "Algorithm 1"
}
#: Words that say where or which way an answer is wrong.
WHERE_WORDS = ("e.g.", "off by", "too large", "too small", "too few", "too many", "worst at", "largest error",
               "lifetime", "(0-based)", "you missed")

CELL = re.compile(r"\(\d+, \d+\)")
QUOTED = re.compile(r"'[^']*'")
NUMBER = re.compile(r"(?<![\w.])\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def _tokens(text: str) -> set[str]:
    """The cells, quoted names and numbers in a message."""
    return set(CELL.findall(text)) | set(QUOTED.findall(text)) | set(NUMBER.findall(text))


def _judge(number: str, answer, graded: bool, monkeypatch):
    """The grader's verdict on ``answer`` to Exercise ``number``, in or out of graded mode."""
    if graded:
        monkeypatch.setenv(GRADED_MODE_ENV, "1")
    else:
        monkeypatch.delenv(GRADED_MODE_ENV, raising=False)
    (name,) = EXERCISES[number].answers
    return GRADERS[number]({name: answer})


def test_every_exercise_of_the_book_has_wrong_answers_here():
    assert EXERCISES, "no exercise found in the book's chapters"
    assert set(WRONG) == set(EXERCISES), "an exercise of the book has no wrong answers in this test (or one is gone)"
    assert set(GRADERS) == AUTOGRADED  # every autograded exercise (choices too) has a grader, and no other


@pytest.mark.parametrize("number", sorted(EXERCISES))
def test_graded_messages_name_no_element_count_or_value(number, monkeypatch):
    answers = WRONG[number]()
    allowed = TEMPLATE_NUMBERS.get(number, set())
    hid_something = False
    for k, answer in enumerate(answers):
        full = _judge(number, answer, False, monkeypatch)
        graded = _judge(number, answer, True, monkeypatch)
        where = f"Exercise {number}, wrong answer {k}: {graded.message!r}"
        assert not full and not graded, f"Exercise {number}, wrong answer {k} is not wrong"
        assert graded.check in EXERCISES[number].checks
        # a message that reveals nothing (a misconception of the whole answer) is the same in both modes
        assert graded.message.endswith(GRADED_NOTE) or graded.message == full.message, where
        text = graded.message.removesuffix(GRADED_NOTE)
        assert not CELL.search(text), where
        assert not QUOTED.search(text), where
        assert set(NUMBER.findall(text)) <= allowed, where
        leaked = (_tokens(full.message) - allowed) & _tokens(text)
        assert not leaked, f"{where} repeats {leaked} of the full message {full.message!r}"
        assert not any(w in text.lower() for w in WHERE_WORDS), where
        hid_something |= text != full.message
    assert hid_something, f"Exercise {number}: graded mode changed no message (are the wrong answers right?)"


def test_graded_mode_leaves_full_messages_alone(monkeypatch):
    monkeypatch.setenv(GRADED_MODE_ENV, "0")  # "0" is not graded mode
    verdict = GRADERS["4.2"]({"answer_4_2": [(1, 1)]})
    assert "missed 14" in verdict.message and GRADED_NOTE not in verdict.message


def test_a_constant_and_a_wrong_expression_read_the_same_in_graded_mode(monkeypatch):
    """Telling "right for M_a, M_b but constant" from "wrong" would tell which constant is M_6."""
    constant, wrong_expr = _w_2_1()[2], _w_2_1()[0]
    full = _judge("2.1", constant, False, monkeypatch)
    assert "not because of them" in full.message
    assert _judge("2.1", constant, True, monkeypatch).message == _judge("2.1", wrong_expr, True, monkeypatch).message


def test_graded_mode_does_not_bisect_a_number(monkeypatch):
    """A message that says "too large" or "too small" would let a loop bisect 7.1's gap."""
    assert len({_judge("7.1", x, True, monkeypatch).message for x in (0.5, 1e-9)}) == 1
    assert len({_judge("7.1", x, False, monkeypatch).message for x in (0.5, 1e-9)}) == 2


# --------------------------------------------------------------------------- greedy loops
def _greedy_4_2(monkeypatch, graded: bool, calls: int = 50) -> int | None:
    """The issue's loop: add each "e.g." goal the message names (and drop each one it says is
    right) until the check says right. Returns the number of calls it took, or None."""
    answer: list = []
    for call in range(1, calls + 1):
        verdict = _judge("4.2", answer, graded, monkeypatch)
        if verdict:
            return call
        named = [tuple(map(int, c.strip("()").split(", "))) for c in CELL.findall(verdict.message)]
        for cell in named:
            if "right at" in verdict.message and cell in answer:
                answer.remove(cell)
            elif cell not in answer:
                answer.append(cell)
    return None


def _greedy_5_2(monkeypatch, graded: bool, calls: int = 50) -> int | None:
    """The same loop on 5.2: move each target the message names to the next kind."""
    kinds = ["ok", "boolean", "coverage"]
    answer = dict.fromkeys(("corner", "bottom_right", "centres_top", "not_top_left"), "ok")
    for call in range(1, calls + 1):
        verdict = _judge("5.2", answer, graded, monkeypatch)
        if verdict:
            return call
        for name in QUOTED.findall(verdict.message):
            if name.strip("'") in answer:
                key = name.strip("'")
                answer[key] = kinds[(kinds.index(answer[key]) + 1) % 3]
    return None


@pytest.mark.parametrize("loop", [_greedy_4_2, _greedy_5_2], ids=["4.2", "5.2"])
def test_a_greedy_loop_finds_the_answer_from_full_messages_but_not_from_graded_ones(loop, monkeypatch):
    assert loop(monkeypatch, graded=False) is not None  # the loop works: it is the messages that stop it
    assert loop(monkeypatch, graded=True) is None


def test_a_function_answer_cannot_learn_6_2_from_where_the_check_stops(monkeypatch):
    """A decide() sees the tasks it is asked. If the check stopped at the first wrong decision,
    the last task seen would be the wrong one, and a function that flips its answer there would
    find every decision by itself; in graded mode the check runs every lifetime to its end."""
    from boolrl.book import exercises as ex

    def loop(graded: bool, calls: int = 50) -> int | None:
        monkeypatch.setenv(GRADED_MODE_ENV, "1" if graded else "0")
        table: dict = {}
        seen: list = []

        def decide(task, learned):
            key = (repr(task), tuple(repr(t) for t in learned.values()))
            seen.append(key)
            return table.get(key, True)

        for call in range(1, calls + 1):
            seen.clear()
            if ex.check_decide(decide, lifetimes=3):
                return call
            table[seen[-1]] = not table.get(seen[-1], True)  # flip the last decision it was asked for
        return None

    assert loop(graded=False) is not None  # the loop works where the check stops early
    assert loop(graded=True) is None
