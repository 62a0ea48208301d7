"""The expression language's parser and its one name rule (boolrl.expr.parser)."""

import builtins
import importlib
import os
import re

import pytest
import sympy
import sympy.parsing.sympy_parser as sympy_parser
from sympy.logic.boolalg import And, Not, Or

from boolrl import LogicError, ParseError, Task, base_tasks, compose, parse
from boolrl.expr import MAX_DEPTH, MAX_TEXT_LENGTH, as_expr, check_name, expr_depth, is_valid_name

sympy_sympify = importlib.import_module("sympy.core.sympify")  # the module, not the function

a, b, c = sympy.symbols("a b c")
BASES = dict(zip("abcdef", base_tasks(40)))


# --- parse -----------------------------------------------------------------------------------

@pytest.mark.parametrize("text, expected", [
    ("a", a),
    ("a & b | c", Or(And(a, b), c)),
    ("a | b & c", Or(a, And(b, c))),
    ("~a & b", And(Not(a), b)),
    ("~(a & b)", Not(And(a, b))),
    ("not a and b or c", Or(And(Not(a), b), c)),
    ("¬a ∧ b ∨ c", Or(And(Not(a), b), c)),
    ("  ((a))\n|\tb ", Or(a, b)),
    ("~~a", a),
    ("true", sympy.true),
    ("False | a", a),
    ("a & false", sympy.false),
    ("M_a & ~(M_b | M_c)", And(sympy.Symbol("M_a"), Not(Or(sympy.Symbol("M_b"), sympy.Symbol("M_c"))))),
    ("_x1 | B2_", Or(sympy.Symbol("_x1"), sympy.Symbol("B2_"))),
])
def test_parse_accepts(text, expected):
    assert parse(text) == expected


def test_sympy_special_names_are_plain_symbols():
    e = parse("E & I | S & Q | N | pi | oo | nan")
    assert all(isinstance(s, sympy.Symbol) for s in e.free_symbols)
    assert {s.name for s in e.free_symbols} == {"E", "I", "S", "Q", "N", "pi", "oo", "nan"}
    tasks = {n: Task([i % 2, 1, 0]) for i, n in enumerate(["E", "I", "S", "Q", "N", "pi", "oo", "nan"])}
    assert compose(e, tasks) == Task([1, 1, 0])


@pytest.mark.parametrize("text, position, words", [
    ("", 0, "empty"),
    ("   ", 3, "empty"),
    ("a &", 3, "ends too early"),
    ("a | ~", 5, "ends too early"),
    ("& a", 0, "operator '&'"),
    ("a & | b", 4, "operator '|'"),
    ("(a | b", 0, "unclosed"),
    ("a | b)", 5, "unmatched ')'"),
    ("((a)", 0, "unclosed"),
    ("()", 1, "empty parentheses"),
    ("a b", 2, "expected an operator"),
    ("(a)(b)", 3, "expected an operator"),
    ("1", 0, "numbers"),
    ("a & 0", 4, "numbers"),
    ("2a", 0, "numbers"),
    ("a.b", 1, "attribute access"),
    ("a & .5", 4, "'.'"),
    ("f(x)", 1, "calls"),
    ("a & g()", 5, "calls"),
    ("lambda x: x", 0, "reserved word"),
    ("a | import", 4, "reserved word"),
    ("None", 0, "reserved word"),
    ("__class__", 0, "'__'"),
    ("a & __builtins__", 4, "'__'"),
    ("a + b", 2, "unexpected character '+'"),
    ("a == b", 2, "unexpected character '='"),
    ("'a'", 0, "unexpected character"),
    ("a; b", 1, "unexpected character ';'"),
    ("a[0]", 1, "unexpected character '['"),
    ("a && b", 3, "operator '&'"),
    ("é", 0, "unexpected character"),
])
def test_parse_rejects_with_position(text, position, words):
    with pytest.raises(ParseError) as info:
        parse(text)
    err = info.value
    assert isinstance(err, ValueError)
    assert err.position == position
    assert words in err.message
    assert "^" in str(err) and f"position {position}" in str(err)


def test_parse_rejects_non_text_and_huge_or_deep_text():
    with pytest.raises(ParseError, match="expected a string"):
        parse(42)  # type: ignore[arg-type]
    with pytest.raises(ParseError, match="longer than"):
        parse("a|" * (MAX_TEXT_LENGTH // 2) + "a")
    for deep in ("(" * (MAX_DEPTH + 1) + "a" + ")" * (MAX_DEPTH + 1), "~" * (MAX_DEPTH + 1) + "a",
                 "~(" * 40_000 + "a"):
        with pytest.raises(ParseError, match="nested deeper"):
            parse(deep)
    assert parse("(" * MAX_DEPTH + "a" + ")" * MAX_DEPTH) == a  # the limit itself is fine


HOSTILE = [
    "__import__('os').system('touch /tmp/boolrl_pwned')",
    "a & __import__('os').system('touch /tmp/boolrl_pwned')",
    "exec('open(\"/tmp/boolrl_pwned\", \"w\")')",
    "eval(\"__import__('os').system('touch /tmp/boolrl_pwned')\")",
    "(lambda: __import__('os').system('touch /tmp/boolrl_pwned'))()",
    "a.__class__.__mro__",
    "Symbol('x')",
    "open('/tmp/boolrl_pwned', 'w')",
]


@pytest.mark.parametrize("text", HOSTILE)
def test_hostile_text_raises_and_executes_nothing(text, monkeypatch):
    marker = "/tmp/boolrl_pwned"
    if os.path.exists(marker):
        os.remove(marker)

    def forbidden(*args, **kwargs):
        raise AssertionError("user text reached eval/exec/parse_expr")

    real_sympify = sympy_sympify.sympify

    def strict_sympify(x, *args, **kwargs):  # SymPy calls sympify on its own objects; never on text
        if isinstance(x, str):
            raise AssertionError("user text reached sympify")
        return real_sympify(x, *args, **kwargs)

    monkeypatch.setattr(builtins, "eval", forbidden)
    monkeypatch.setattr(builtins, "exec", forbidden)
    monkeypatch.setattr(sympy_parser, "parse_expr", forbidden)
    monkeypatch.setattr(sympy_sympify, "sympify", strict_sympify)
    monkeypatch.setattr(sympy, "sympify", strict_sympify)
    monkeypatch.setattr(sympy, "parse_expr", forbidden)
    with pytest.raises(ParseError):
        parse(text)
    with pytest.raises(ParseError):
        compose(text, BASES)
    # and well-formed text still parses with those traps set
    assert compose("a & ~b | c", BASES) == (BASES["a"] & ~BASES["b"]) | BASES["c"]
    monkeypatch.undo()
    assert not os.path.exists(marker)


# --- the tree-depth limit ----------------------------------------------------------------------

def test_parse_limits_the_depth_of_the_tree_it_builds():
    """``a | b & (...)`` nests the tree twice as deep as the text: refused by the same limit."""
    def text(k):
        return "a | b & (" * k + "a" + ")" * k

    assert expr_depth(parse(text(MAX_DEPTH // 2))) == MAX_DEPTH
    with pytest.raises(ParseError, match="nested deeper") as info:
        parse(text(MAX_DEPTH // 2 + 1))
    assert f"its tree is {MAX_DEPTH + 2} deep" in info.value.message
    assert expr_depth(a) == 0 and expr_depth(~a) == 1 and expr_depth(a | (b & ~c)) == 3


def test_as_expr_refuses_deep_sympy_trees_before_recursing():
    deep = a
    for i in range(3000):  # Implies does not simplify: a tree about 3000 deep
        deep = sympy.Implies(deep, b if i % 2 else c)
    assert expr_depth(deep, limit=MAX_DEPTH) == MAX_DEPTH + 1  # stops early
    with pytest.raises(LogicError, match=f"nested deeper than {MAX_DEPTH} levels"):
        as_expr(deep)
    shallow = a
    while expr_depth(shallow) < MAX_DEPTH:
        shallow = Or(And(shallow, b), c)
    assert as_expr(shallow) is shallow


# --- the name rule -----------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["a", "M_a", "_x1", "B2_", "pi", "E", "nan", "x" * 300])
def test_valid_names_are_those_parse_reads_back(name):
    assert is_valid_name(name) and check_name(name) == name
    assert parse(name) == sympy.Symbol(name)


@pytest.mark.parametrize("name", ["", "1x", "x.y", "a b", "é", "__x", "__class__", "lambda", "None", "import",
                                  "and", "or", "not", "true", "false", "True", "False", 3, None])
def test_invalid_names_are_refused_by_both(name):
    assert not is_valid_name(name)
    with pytest.raises(LogicError, match="not a usable task name"):
        check_name(name)
    if isinstance(name, str) and name:
        parsed = None
        try:
            parsed = parse(name)
        except ParseError:
            pass
        assert parsed != sympy.Symbol(name)  # parse never reads it back as that name


# --- no evaluator anywhere ---------------------------------------------------------------------

@pytest.mark.parametrize("module", ["boolrl.expr.parser", "boolrl.expr.format", "boolrl.algebra",
                                    "boolrl.minimise", "boolrl.paper", "boolrl.library", "boolrl.library_file"])
def test_logic_modules_never_call_an_evaluator(module):
    """A static check to go with the traps above: the modules name none of them."""
    path = importlib.import_module(module).__file__
    with open(path, encoding="utf-8") as f:
        code = "\n".join(line.split("#")[0] for line in f if not line.lstrip().startswith(("#", '"', "*", "``")))
    assert not re.search(r"\b(eval|exec|sympify|parse_expr|compile|__import__)\s*\(", code)
