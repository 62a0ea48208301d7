"""Chapter 2's self-checks: Table 1, its expressions, boolrl's base tasks, the repaired negation."""

from __future__ import annotations

import numpy as np
import pytest
from exercise_asserts import wrong
from wrong_answers import forgetful_negate

from boolrl import Task, base_tasks, table1_base_tasks
from boolrl.book import exercises as ex


def test_check_table1():
    columns = [Task([(i >> j) & 1 for j in range(4)]) for i in range(16)]
    assert ex.check_table1(columns)
    assert ex.check_table1(np.array([c.bits for c in columns]).T)
    flipped = [Task(c.bits[::-1]) for c in columns]
    wrong(ex.check_table1(flipped), "upside down")
    wrong(ex.check_table1(columns[:15]), "16")
    # The paper's bases are themselves columns of the table: M_a = 0011 = M_12, M_b = 0101 = M_10.
    m_a, m_b = table1_base_tasks(4)
    assert m_a == columns[12] and m_b == columns[10]


@pytest.mark.parametrize("i, expr", [
    (0, lambda a, b: a & ~a),
    (1, lambda a, b: ~a & ~b),
    (6, lambda a, b: (a & ~b) | (~a & b)),
    (9, lambda a, b: (a & b) | (~a & ~b)),
    (15, lambda a, b: a | ~a),
])
def test_check_table1_expression_accepts_expressions(i, expr):
    assert ex.check_table1_expression(i, expr)


def test_check_table1_expression_rejects_wrong_and_constant_answers():
    wrong(ex.check_table1_expression(6, lambda a, b: a & b), "g_1", "g_2")
    constant = lambda a, b: Task([0, 1, 1, 0])  # noqa: E731 - right bits, but not an expression
    wrong(ex.check_table1_expression(6, constant), "~, & and |")
    wrong(ex.check_table1_expression(6, "a ^ b"), "function")
    wrong(ex.check_table1_expression(6, lambda a, b: a ^ b), "TypeError")
    with pytest.raises(ex.ExerciseSetupError):
        ex.check_table1_expression(16, lambda a, b: a)


def test_check_base_tasks():
    assert ex.check_base_tasks(base_tasks(40))
    wrong(ex.check_base_tasks(table1_base_tasks(40)), "labels 1")
    wrong(ex.check_base_tasks(base_tasks(40)[::-1]), "order")
    wrong(ex.check_base_tasks(base_tasks(40)[:5]), "6 base tasks")
    bad = base_tasks(40)
    bad[2] = ~bad[2]
    wrong(ex.check_base_tasks(bad), "base task 2")
    assert ex.check_base_tasks(base_tasks(7), n_goals=7)


def test_check_base_tasks_by_hand():
    # labels 1..5 in three bits: g_0 = 001, g_1 = 010, g_2 = 011, g_3 = 100, g_4 = 101
    assert ex.check_base_tasks_by_hand(["00011", "01100", "10101"])
    assert ex.check_base_tasks_by_hand(["000 11", "011 00", "101 01"])          # spaces are ignored
    assert ex.check_base_tasks_by_hand(base_tasks(5))
    assert [Task([c == "1" for c in s]) for s in ["00011", "01100", "10101"]] == base_tasks(5)
    wrong(ex.check_base_tasks_by_hand(["11000", "00110", "10101"]), "back to front")
    wrong(ex.check_base_tasks_by_hand(["00001", "00110", "01010"]), "labels 1")
    wrong(ex.check_base_tasks_by_hand(["10101", "01100", "00011"]), "order")
    wrong(ex.check_base_tasks_by_hand(["00111", "01100", "10101"]), "base task 0", "goals 2")
    wrong(ex.check_base_tasks_by_hand(["00011", "01100"]), "3 base tasks")
    wrong(ex.check_base_tasks_by_hand(["0001", "01100", "10101"]), "4 goals, not 5")
    wrong(ex.check_base_tasks_by_hand(["00O11", "01100", "10101"]), "not a string of 0s and 1s")
    wrong(ex.check_base_tasks_by_hand("00011 01100 10101"), "not one string")
    wrong(ex.check_base_tasks_by_hand(...), "not answered")
    with pytest.raises(ex.ExerciseSetupError):
        ex.check_base_tasks_by_hand(["0"], n_goals=40)


def test_check_task_negation_finds_the_forgotten_goals():
    assert ex.check_task_negation(lambda task, known: ~task)
    assert ex.check_task_negation(lambda task, known: Task.full(task.n_goals) & ~task)
    # the bug shows with Table 1's bases, which leave g_0 undesired
    m_a, m_b = table1_base_tasks(4)
    assert forgetful_negate(m_a, [m_a, m_b]) == Task([0, 1, 0, 0]) != ~m_a
    wrong(ex.check_task_negation(forgetful_negate), "only over the goals the known tasks desire", "M_MAX")
    wrong(ex.check_task_negation(lambda task, known: task), "¬ of it is")
    assert ex.check_task_negation(lambda task, known: ~task.bits)       # a bool vector is a task too
    wrong(ex.check_task_negation(lambda task, known: Task(~task.bits[:-1])), "goals, not")
    wrong(ex.check_task_negation(lambda task: ~task), "TypeError")
    wrong(ex.check_task_negation("~task"), "function")
    wrong(ex.check_task_negation(...), "not answered")


@pytest.mark.parametrize("number, right, wrong_letters", [("2.5", "b", "acd"), ("2.6", "b", "ac")])
def test_choices_explain_every_option(number, right, wrong_letters):
    assert ex.check_choice(number, right)
    assert ex.check_choice(number, right.upper())
    for letter in wrong_letters:
        verdict = ex.check_choice(number, letter)
        assert not verdict and "Not this one" in str(verdict)
    wrong(ex.check_choice(number, "z"), "not one of the options")
    wrong(ex.check_choice(number, ...), "not answered")


def test_choice_2_5s_right_option_is_the_count_the_library_builds():
    # six bits tell the 40 goals apart under either label scheme
    assert len(base_tasks(40)) == len(table1_base_tasks(40)) == 6
