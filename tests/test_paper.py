"""The paper's artefacts: Table 1 (boolrl.paper)."""

import numpy as np
import pytest
import sympy
from sympy.logic.boolalg import And, Not

from boolrl import FourRooms, LogicError, compose, evaluate, solve_evf, solve_q, table1


PAPER_TABLE1 = """\
g0 0 0 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1
g1 0 1 0 0 1 1 0 0 1 1 0 0 1 1 0 0 1 1
g2 1 0 0 0 0 0 1 1 1 1 0 0 0 0 1 1 1 1
g3 1 1 0 0 0 0 0 0 0 0 1 1 1 1 1 1 1 1"""  # transcribed from the paper's Table 1


def test_table1_as_printed_in_the_paper():
    table = table1()
    assert list(table.columns) == ["M_a", "M_b"] + [f"M_{i}" for i in range(16)]
    assert table.goals == ("g0", "g1", "g2", "g3")
    assert [" ".join(r) for r in table.rows()] == PAPER_TABLE1.splitlines()
    bases = {k: table.columns[k] for k in ("M_a", "M_b")}
    assert len(set(table.columns.values())) == 18 - 2  # the bases are two of the 16 tasks
    for i in range(16):
        expr = table.expressions[f"M_{i}"]
        assert compose(expr, bases) == table.columns[f"M_{i}"]
    assert table.expressions["M_0"] is sympy.false and table.expressions["M_15"] is sympy.true
    assert table.expressions["M_12"] == sympy.Symbol("M_a")
    assert table.expressions["M_1"] == And(Not(sympy.Symbol("M_a")), Not(sympy.Symbol("M_b")))
    assert "M_15" in str(table)


def test_table1_composes_exactly_in_a_four_goal_world_with_the_oracle_bound():
    env = FourRooms(goals=[(1, 1), (1, 11), (11, 1), (11, 11)])
    table = table1()
    exact = {k: solve_evf(env, table.columns[k]) for k in ("M_a", "M_b")}
    for i in (1, 6, 9, 14):  # a few (each check is an exact solve)
        task = table.columns[f"M_{i}"]
        composed = compose(table.expressions[f"M_{i}"], exact)
        assert composed.allclose(solve_evf(env, task), atol=1e-12)
        assert np.abs(evaluate(env, task, composed.policy()) - solve_q(env, task).max(axis=1)).max() < 1e-9
    with pytest.raises(LogicError, match="2..6 goals"):
        table1(9)
