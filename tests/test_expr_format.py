"""Printing expressions: text that parse reads back, and LaTeX as in the paper's Figure 1 (boolrl.expr.format)."""

import pytest
import sympy
from hypothesis import given, settings
from hypothesis import strategies as st
from sympy.logic.boolalg import And, Not, Or

from boolrl import LogicError, parse, to_latex, to_text

a, b, c = sympy.symbols("a b c")


expressions = st.recursive(
    st.sampled_from(["a", "b", "c", "M_1", "x_y"]).map(sympy.Symbol) | st.sampled_from([sympy.true, sympy.false]),
    lambda inner: st.one_of(
        inner.map(Not),
        st.lists(inner, min_size=2, max_size=3).map(lambda xs: And(*xs)),
        st.lists(inner, min_size=2, max_size=3).map(lambda xs: Or(*xs)),
    ),
    max_leaves=12,
)


@settings(max_examples=80, deadline=None, derandomize=True)
@given(expressions)
def test_to_text_round_trips(expr):
    assert parse(to_text(expr)) == expr
    assert parse(to_text(to_text(expr))) == expr  # text input is accepted too


def test_to_text_and_latex_forms():
    assert to_text(parse("~(a | b) & c")) == "c & ~(a | b)"
    assert to_text(sympy.true) == "true" and to_text(sympy.false) == "false"
    assert to_text(sympy.Xor(a, b)) in ("(a | b) & (~a | ~b)", "(~a | ~b) & (a | b)")
    assert to_latex("M_a & ~M_b & ~M_c") == r"M_{a} \wedge \neg \left(M_{b} \vee M_{c}\right)"
    assert to_latex("M_a & ~M_b & ~M_c", factor_negations=False) == r"M_{a} \wedge \neg M_{b} \wedge \neg M_{c}"
    assert to_latex("~(a & b) | c") == r"c \vee \neg \left(a \wedge b\right)"
    assert to_latex("~a & ~b") == r"\neg \left(a \vee b\right)"
    assert to_latex("(a | b) & c") == r"c \wedge \left(a \vee b\right)"
    assert to_latex("a & b | ~c & ~d | e") == r"e \vee \left(a \wedge b\right) \vee \neg \left(c \vee d\right)"
    assert to_latex(sympy.true) == r"\top" and to_latex("false") == r"\bot"
    with pytest.raises(LogicError, match="not a usable task name"):
        to_text(sympy.Symbol("x.y"))
    with pytest.raises(LogicError, match="Boolean expression"):
        to_text(sympy.Symbol("x") + 1)
