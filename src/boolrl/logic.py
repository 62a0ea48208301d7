"""Boolean expressions over tasks: a safe parser, composition, sum of products (paper §4).

Three things live here, in the order a reader meets them:

* :func:`parse` turns typed text such as ``"M_a & ~(M_b | M_c)"`` into a SymPy Boolean
  expression over ``sympy.Symbol(name)``. It is a small tokenizer and recursive-descent
  parser of its own: user text never reaches ``eval``, ``exec``, ``sympify`` or
  ``parse_expr`` (all of which run Python). Bad text raises :class:`ParseError` with the
  position of the problem.
* :func:`compose` evaluates an expression over named :class:`~boolrl.EVF` s or
  :class:`~boolrl.Task` s with their own ``~ & |`` (Theorems 1–3: doing it to the EVFs
  gives the EVF of doing it to the tasks).
* :func:`sop` writes a target task as a sum of products of learned tasks, or says that no
  Boolean expression over them can give it (:func:`boolrl.solvable`, in
  :mod:`boolrl.library`, adds the coverage condition a lifelong agent needs).

Constants. ``true``/``false`` (also ``True``/``False``) parse to ``sympy.true`` /
``sympy.false``, the algebra's bounds: :func:`compose` maps them to ``Task.full`` /
``Task.empty`` and, for EVFs, to the operands' ``upper`` (``Q̄_MAX``) / ``lower``
(``Q̄_MIN``) bounds. :func:`sop` returns ``sympy.false`` for the empty target and
``sympy.true`` for a target that every goal with a signature desires.

SymPy simplifies while it builds (``a & ~a`` is ``false``, ``~~a`` is ``a``); these are
laws of the algebra, so the composed task is the same, and for exact EVFs so is the
composed EVF.
"""

from __future__ import annotations

import keyword
from collections.abc import Mapping
from dataclasses import dataclass
from functools import reduce

import numpy as np
import sympy
from sympy.logic.boolalg import And, Boolean, BooleanFunction, Not, Or

from .evf import EVF, EVFError
from .tasks import Task, table1_base_tasks

__all__ = [
    "LogicError",
    "ParseError",
    "BooleanTable",
    "parse",
    "compose",
    "sop",
    "signatures",
    "to_text",
    "to_latex",
    "table1",
    "MAX_TEXT_LENGTH",
    "MAX_DEPTH",
    "EXACT_LIMIT",
    "Product",
    "sum_of_products",
    "products_text",
    "compose_products",
]

#: Longest text :func:`parse` accepts (a 40-task sum of products is a few thousand characters).
MAX_TEXT_LENGTH = 100_000
#: Deepest nesting of ``(`` and ``~`` :func:`parse` accepts, so hostile text cannot exhaust the stack.
MAX_DEPTH = 200
#: Up to this many learned tasks :func:`sop` minimises with all prime implicants; above, it groups greedily.
EXACT_LIMIT = 10


class LogicError(ValueError):
    """An expression, operand mapping or library that the algebra cannot use."""


class ParseError(LogicError):
    """Text that is not a Boolean expression over task names.

    Attributes
    ----------
    position : int
        0-based index into the text where the problem is (``len(text)`` if the text ended early).
    text : str
        The text that was parsed.
    """

    def __init__(self, message: str, text: str, position: int):
        self.message = message
        self.text = text
        self.position = position
        super().__init__(f"{message} (at position {position})\n{_pointer(text, position)}")


def _pointer(text: str, position: int, width: int = 60) -> str:
    """The text around ``position`` on one line, with a caret under it."""
    start = max(0, position - width // 2)
    end = min(len(text), start + width)
    snippet = text[start:end].replace("\n", " ").replace("\t", " ")
    prefix = "…" if start > 0 else ""
    suffix = "…" if end < len(text) else ""
    return f"  {prefix}{snippet}{suffix}\n  {' ' * (len(prefix) + position - start)}^"


# --------------------------------------------------------------------------------------
# tokenizer and parser
# --------------------------------------------------------------------------------------

_OPERATORS = {"~": "NOT", "¬": "NOT", "&": "AND", "∧": "AND", "|": "OR", "∨": "OR", "(": "(", ")": ")"}
_WORDS = {"not": "NOT", "and": "AND", "or": "OR", "true": "TRUE", "false": "FALSE", "True": "TRUE", "False": "FALSE"}
_NAME_START = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_")
_NAME_CHARS = _NAME_START | frozenset("0123456789")
_DIGITS = frozenset("0123456789")
_SPACE = frozenset(" \t\r\n")


@dataclass(frozen=True)
class _Token:
    kind: str  # NAME NOT AND OR ( ) TRUE FALSE END
    text: str
    position: int


def _describe(tok: _Token) -> str:
    return "the end of the text" if tok.kind == "END" else repr(tok.text)


def _tokenize(text: str) -> list[_Token]:
    tokens: list[_Token] = []
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        if ch in _SPACE:
            i += 1
        elif ch in _OPERATORS:
            tokens.append(_Token(_OPERATORS[ch], ch, i))
            i += 1
        elif ch in _NAME_START:
            j = i + 1
            while j < n and text[j] in _NAME_CHARS:
                j += 1
            word = text[i:j]
            if word in _WORDS:
                tokens.append(_Token(_WORDS[word], word, i))
            elif word.startswith("__"):
                raise ParseError(f"names starting with '__' (like {word!r}) are not allowed", text, i)
            elif keyword.iskeyword(word):
                raise ParseError(f"{word!r} is a reserved word, not a task name", text, i)
            else:
                tokens.append(_Token("NAME", word, i))
            if j < n and text[j] == ".":
                raise ParseError("'.' (attribute access) is not allowed; task names are plain identifiers", text, j)
            i = j
        elif ch in _DIGITS:
            raise ParseError("numbers are not allowed; a task name starts with a letter or '_'", text, i)
        elif ch == ".":
            raise ParseError("'.' is not allowed; task names are plain identifiers", text, i)
        else:
            raise ParseError(
                f"unexpected character {ch!r}; use task names, ~ & | (or not and or, ¬ ∧ ∨) and parentheses",
                text, i)
    tokens.append(_Token("END", "", n))
    return tokens


class _Parser:
    """Recursive descent: ``or := and (OR and)*``, ``and := unary (AND unary)*``,
    ``unary := NOT unary | primary``, ``primary := NAME | TRUE | FALSE | '(' or ')'``."""

    def __init__(self, text: str):
        self.text = text
        self.tokens = _tokenize(text)
        self.i = 0
        self.depth = 0

    def peek(self) -> _Token:
        return self.tokens[self.i]

    def take(self) -> _Token:
        tok = self.tokens[self.i]
        self.i += 1
        return tok

    def error(self, message: str, tok: _Token) -> ParseError:
        return ParseError(message, self.text, tok.position)

    def parse(self) -> Boolean:
        if self.peek().kind == "END":
            raise self.error("empty expression: type task names joined by ~ & |", self.peek())
        expr = self.parse_or()
        tok = self.peek()
        if tok.kind == ")":
            raise self.error("unmatched ')'", tok)
        if tok.kind != "END":
            raise self.error(self._missing_operator(tok), tok)
        return expr

    def _missing_operator(self, tok: _Token) -> str:
        prev = self.tokens[self.i - 1]
        if tok.kind == "(" and prev.kind == "NAME":
            return f"calls like {prev.text}(...) are not allowed"
        return f"expected an operator (& or |) before {_describe(tok)}"

    def parse_or(self) -> Boolean:
        args = [self.parse_and()]
        while self.peek().kind == "OR":
            self.take()
            args.append(self.parse_and())
        return args[0] if len(args) == 1 else Or(*args)

    def parse_and(self) -> Boolean:
        args = [self.parse_unary()]
        while self.peek().kind == "AND":
            self.take()
            args.append(self.parse_unary())
        return args[0] if len(args) == 1 else And(*args)

    def _enter(self, tok: _Token) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.error(f"expression nested deeper than {MAX_DEPTH} levels", tok)

    def parse_unary(self) -> Boolean:
        tok = self.peek()
        if tok.kind == "NOT":
            self.take()
            self._enter(tok)
            inner = self.parse_unary()
            self.depth -= 1
            return Not(inner)
        return self.parse_primary()

    def parse_primary(self) -> Boolean:
        tok = self.take()
        if tok.kind == "NAME":
            return sympy.Symbol(tok.text)
        if tok.kind == "TRUE":
            return sympy.true
        if tok.kind == "FALSE":
            return sympy.false
        if tok.kind == "(":
            self._enter(tok)
            if self.peek().kind == ")":
                raise self.error("empty parentheses", self.peek())
            inner = self.parse_or()
            close = self.peek()
            if close.kind != ")":
                if close.kind == "END":
                    raise self.error("unclosed '(': no matching ')'", tok)
                raise self.error(self._missing_operator(close), close)
            self.take()
            self.depth -= 1
            return inner
        prev = self.tokens[self.i - 2] if self.i >= 2 else None
        after = f" after {prev.text!r}" if prev is not None else ""
        if tok.kind == "END":
            raise self.error(f"the expression ends too early: expected a task name, '~' or '('{after}", tok)
        if tok.kind == ")":
            raise self.error(f"unexpected ')': expected a task name, '~' or '('{after}", tok)
        raise self.error(f"expected a task name, '~' or '(' but found operator {tok.text!r}{after}", tok)


def parse(text: str) -> Boolean:
    """Parse a Boolean expression over task names into SymPy, without evaluating any Python.

    Grammar (precedence ``~`` > ``&`` > ``|``, all left-associative)::

        expr    := and ( ('|' | 'or' | '∨') and )*
        and     := unary ( ('&' | 'and' | '∧') unary )*
        unary   := ('~' | 'not' | '¬') unary | primary
        primary := NAME | 'true' | 'false' | '(' expr ')'
        NAME    := [A-Za-z_][A-Za-z0-9_]*   (not starting with '__', not a Python keyword)

    Parameters
    ----------
    text : str
        At most :data:`MAX_TEXT_LENGTH` characters, nesting at most :data:`MAX_DEPTH` deep.

    Returns
    -------
    sympy.logic.boolalg.Boolean
        Built from ``sympy.Symbol(name)`` with ``And``, ``Or``, ``Not`` (SymPy may simplify
        it, e.g. ``a & a`` is ``a``); ``sympy.true`` / ``sympy.false`` for the constants.

    Raises
    ------
    ParseError
        For empty text, dangling operators, unbalanced parentheses, numbers, ``.``, calls,
        keywords such as ``lambda``, names starting with ``__``, any other character, or
        text that is too long or too deep. ``.position`` says where.

    Examples
    --------
    >>> parse("M_a & ~(M_b | M_c)")
    M_a & ~(M_b | M_c)
    >>> parse("not a or b and c") == parse("~a | (b & c)")
    True
    """
    if not isinstance(text, str):
        raise ParseError(f"expected a string, got {type(text).__name__}", repr(text), 0)
    if len(text) > MAX_TEXT_LENGTH:
        raise ParseError(f"text is longer than {MAX_TEXT_LENGTH} characters", text[:80], 0)
    return _Parser(text).parse()


def _valid_name(name: object) -> bool:
    return (isinstance(name, str) and len(name) > 0 and name[0] in _NAME_START
            and all(c in _NAME_CHARS for c in name) and not name.startswith("__")
            and not keyword.iskeyword(name) and name not in _WORDS)


def _check_name(name: object) -> str:
    if not _valid_name(name):
        raise LogicError(
            f"{name!r} is not a usable task name: use [A-Za-z_][A-Za-z0-9_]*, not starting with '__', "
            "not a keyword (and, or, not, true, false, lambda, ...)")
    return name  # type: ignore[return-value]


# --------------------------------------------------------------------------------------
# expressions as text and LaTeX
# --------------------------------------------------------------------------------------

_SIMPLE_FUNCTIONS = (And, Or, Not)


def _as_expr(expr: str | Boolean) -> Boolean:
    """Text → :func:`parse`; a SymPy Boolean is checked and rewritten with And, Or, Not only."""
    if isinstance(expr, str):
        return parse(expr)
    if isinstance(expr, bool):
        return sympy.true if expr else sympy.false
    if not isinstance(expr, Boolean):
        raise LogicError(f"expected text or a SymPy Boolean expression, got {type(expr).__name__}")
    return _normalise(expr)


def _normalise(expr: Boolean) -> Boolean:
    """Rewrite Xor, Implies, Equivalent, ITE, Nand, Nor in terms of And, Or, Not."""
    if isinstance(expr, sympy.Symbol) or expr in (sympy.true, sympy.false):
        return expr
    if isinstance(expr, _SIMPLE_FUNCTIONS):
        return expr.func(*(_normalise(a) for a in expr.args))
    if isinstance(expr, BooleanFunction):
        return _normalise(expr.to_nnf(simplify=False))
    raise LogicError(f"{expr!r} is not a Boolean expression over task names (found {type(expr).__name__})")


def to_text(expr: str | Boolean) -> str:
    """The expression with ``~ & |`` and parentheses; ``parse(to_text(e)) == e``.

    ``sympy.true`` / ``sympy.false`` print as ``true`` / ``false``. Raises
    :class:`LogicError` for a symbol whose name :func:`parse` would not accept.
    """
    expr = _as_expr(expr)

    def go(e: Boolean, parent: str) -> str:
        if isinstance(e, sympy.Symbol):
            return _check_name(e.name)
        if e is sympy.true:
            return "true"
        if e is sympy.false:
            return "false"
        if isinstance(e, Not):
            return "~" + go(e.args[0], "not")
        if isinstance(e, And):
            s = " & ".join(go(a, "and") for a in e.args)
            return f"({s})" if parent == "not" else s
        if isinstance(e, Or):
            s = " | ".join(go(a, "or") for a in e.args)
            return f"({s})" if parent in ("not", "and") else s
        raise LogicError(f"cannot print {e!r}")  # pragma: no cover — _as_expr normalised it

    return go(expr, "top")


def _latex_name(name: str) -> str:
    return sympy.latex(sympy.Symbol(name))


def to_latex(expr: str | Boolean, *, factor_negations: bool = True) -> str:
    r"""LaTeX with ``\neg \wedge \vee``, as in the paper's Figure 1.

    Parameters
    ----------
    expr : str or sympy Boolean
    factor_negations : bool
        Write a product's negated literals the way the paper does, by De Morgan:
        ``¬a ∧ ¬b ∧ c`` becomes ``¬(a ∨ b) ∧ c``. Only the display changes.

    Examples
    --------
    >>> to_latex("M_a & ~M_b & ~M_c")
    'M_{a} \\wedge \\neg \\left(M_{b} \\vee M_{c}\\right)'
    """
    expr = _as_expr(expr)

    def go(e: Boolean, parent: str) -> str:
        if isinstance(e, sympy.Symbol):
            return _latex_name(e.name)
        if e is sympy.true:
            return r"\top"
        if e is sympy.false:
            return r"\bot"
        if isinstance(e, Not):
            return r"\neg " + go(e.args[0], "not")
        if isinstance(e, And):
            args = list(e.args)
            parts = []
            negated = [a for a in args if isinstance(a, Not) and isinstance(a.args[0], sympy.Symbol)]
            if factor_negations and len(negated) >= 2:
                rest = [a for a in args if a not in negated]
                parts.append(r"\neg \left(" + r" \vee ".join(go(a.args[0], "or") for a in negated) + r"\right)")
                parts = [go(a, "and") for a in rest] + parts
            else:
                parts = [go(a, "and") for a in args]
            if len(parts) == 1 and parent != "not":
                return parts[0]
            s = r" \wedge ".join(parts)
            return rf"\left({s}\right)" if parent in ("not", "or") else s  # products in ( ), as in Figure 1
        if isinstance(e, Or):
            s = r" \vee ".join(go(a, "or") for a in e.args)
            return rf"\left({s}\right)" if parent in ("not", "and") else s
        raise LogicError(f"cannot print {e!r}")  # pragma: no cover

    return go(expr, "top")


# --------------------------------------------------------------------------------------
# composition
# --------------------------------------------------------------------------------------

def compose(expr: str | Boolean, operands: Mapping[str, EVF | Task]) -> EVF | Task:
    """Evaluate a Boolean expression over named EVFs or Tasks with their ``~ & |``.

    Over :class:`~boolrl.Task` s this is Theorem 1's algebra; over :class:`~boolrl.EVF` s it
    is Theorem 2's, and by Theorem 3 the result is the composed task's EVF (exactly, for
    exact EVFs with exact bounds). ``~`` on EVFs uses each EVF's bounds (``Q̄_MAX + Q̄_MIN − Q̄``).

    Parameters
    ----------
    expr : str or sympy Boolean
        Text goes through :func:`parse`. SymPy ``Xor``/``Implies``/... are rewritten with
        ``And``/``Or``/``Not`` first.
    operands : Mapping[str, EVF] or Mapping[str, Task]
        All EVFs (of one world, with the same bounds) or all Tasks (of one length).
        ``true``/``false`` evaluate to the bounds: ``Task.full``/``Task.empty``, or an EVF
        whose values are the operands' ``upper``/``lower``.

    Returns
    -------
    EVF or Task

    Raises
    ------
    LogicError
        Unknown names (all are listed), operands that mix EVFs and Tasks or hold anything
        else, or a constant with nothing to take its size or bounds from.
    ParseError
        Bad text.
    EVFError, TaskError
        Operands of different worlds or bounds, or ``~`` on an EVF without bounds.
    """
    tree = _as_expr(expr)
    if not isinstance(operands, Mapping):
        raise LogicError(f"operands must be a mapping from names to EVFs or Tasks, got {type(operands).__name__}")
    values = list(operands.values())
    if any(not isinstance(v, (EVF, Task)) for v in values):
        bad = sorted({type(v).__name__ for v in values if not isinstance(v, (EVF, Task))})
        raise LogicError(f"operands must be EVFs or Tasks, got {', '.join(bad)}")
    kinds = {EVF if isinstance(v, EVF) else Task for v in values}
    if len(kinds) > 1:
        raise LogicError("operands mix EVFs and Tasks; compose one kind at a time")
    names = {s.name for s in tree.free_symbols}
    missing = sorted(names - set(operands))
    if missing:
        known = ", ".join(sorted(map(str, operands))) or "none"
        raise LogicError(f"unknown task name{'s' if len(missing) > 1 else ''} {', '.join(missing)} (known: {known})")

    def bound(which: bool) -> EVF | Task:
        if not values:
            raise LogicError(f"'{'true' if which else 'false'}' needs at least one operand to take its size from")
        v = values[0]
        if isinstance(v, Task):
            return Task.full(v.n_goals) if which else Task.empty(v.n_goals)
        if v.upper is None or v.lower is None:
            raise EVFError("'true'/'false' on EVFs need the bounds Q̄_MAX and Q̄_MIN; set them with .with_bounds()")
        return EVF(v.upper if which else v.lower, v.spec, v.upper, v.lower)

    negated: dict[str, EVF | Task] = {}

    def ev(e: Boolean) -> EVF | Task:
        if isinstance(e, sympy.Symbol):
            return operands[e.name]
        if e is sympy.true:
            return bound(True)
        if e is sympy.false:
            return bound(False)
        if isinstance(e, Not):
            inner = e.args[0]
            if isinstance(inner, sympy.Symbol):  # a literal ¬x appears in many products: negate once
                if inner.name not in negated:
                    negated[inner.name] = ~operands[inner.name]
                return negated[inner.name]
            return ~ev(inner)
        if isinstance(e, And):
            return reduce(lambda x, y: x & y, (ev(a) for a in e.args))
        if isinstance(e, Or):
            return reduce(lambda x, y: x | y, (ev(a) for a in e.args))
        raise LogicError(f"cannot evaluate {e!r}")  # pragma: no cover — _as_expr normalised it

    return ev(tree)


# --------------------------------------------------------------------------------------
# sum of products
# --------------------------------------------------------------------------------------

def _check_library(target: Task, learned: Mapping[str, Task]) -> tuple[list[str], np.ndarray]:
    if not isinstance(target, Task):
        raise LogicError(f"target must be a Task, got {type(target).__name__}")
    if not isinstance(learned, Mapping):
        raise LogicError(f"learned must be a mapping from names to Tasks, got {type(learned).__name__}")
    names = []
    for name, t in learned.items():
        names.append(_check_name(name))
        if not isinstance(t, Task):
            raise LogicError(f"learned task {name!r} is a {type(t).__name__}, not a Task")
        if t.n_goals != target.n_goals:
            raise LogicError(f"learned task {name!r} has {t.n_goals} goals, the target has {target.n_goals}")
    bits = np.array([learned[n].bits for n in names], dtype=bool).reshape(len(names), target.n_goals)
    return names, bits


def signatures(target_or_n_goals: Task | int, learned: Mapping[str, Task]) -> list[int]:
    """Each goal's signature: the learned tasks' bits at that goal, packed in an int.

    Bit ``i`` of goal ``g``'s signature is ``learned[names[i]].bits[g]`` (names in the
    mapping's order). Two goals with one signature look the same to every Boolean
    expression over the learned tasks.
    """
    n_goals = target_or_n_goals.n_goals if isinstance(target_or_n_goals, Task) else int(target_or_n_goals)
    _, bits = _check_library(Task.empty(n_goals), learned)
    return _pack(bits)


def _pack(bits: np.ndarray) -> list[int]:
    """(n, G) bools → G Python ints (any n)."""
    n, G = bits.shape
    return [sum(1 << i for i in range(n) if bits[i, g]) for g in range(G)]


def _conflict(target: Task, sigs: list[int]) -> tuple[int, int] | None:
    """A desired goal and an undesired goal with the same signature, if any."""
    first: dict[int, dict[bool, int]] = {}
    for g, (s, want) in enumerate(zip(sigs, target.bits)):
        seen = first.setdefault(s, {})
        seen.setdefault(bool(want), g)
        if len(seen) == 2:
            return seen[True], seen[False]
    return None


def _covers(cube: tuple[int, int], m: int) -> bool:
    mask, val = cube
    return (m & mask) == val


def _exact_primes(minterms: list[int], offs: list[int], n: int) -> list[tuple[int, int]]:
    """All prime implicants that contain a minterm, with every non-occurring signature a don't-care.

    A cube that keeps the literals ``F`` of minterm ``m`` avoids an off signature ``u`` iff
    ``F`` meets the bits where ``m`` and ``u`` differ; its primes are the minimal such ``F``
    (minimal hitting sets), found by checking all ``2^n`` subsets at once.
    """
    F = np.arange(1 << n, dtype=np.int64)
    bitvals = [np.int64(1) << b for b in range(n)]
    primes: set[tuple[int, int]] = set()
    for m in minterms:
        if offs:
            diff = np.array([m ^ u for u in offs], dtype=np.int64)
            valid = ((F[:, None] & diff[None, :]) != 0).all(axis=1)
        else:
            valid = np.ones(F.shape, dtype=bool)
        minimal = valid.copy()
        for bv in bitvals:
            has = (F & bv) != 0
            minimal &= ~(has & valid[F ^ bv])
        for f in np.flatnonzero(minimal):
            primes.add((int(f), m & int(f)))
    return sorted(primes, key=lambda c: (bin(c[0]).count("1"), c))


def _greedy_cube(m: int, offs: list[int], n: int) -> tuple[int, int]:
    """Expand minterm ``m`` by dropping literals while no off signature gets covered."""
    diffs = [m ^ u for u in offs]
    mask = (1 << n) - 1
    for b in range(n - 1, -1, -1):
        trial = mask & ~(1 << b)
        if all(trial & d for d in diffs):
            mask = trial
    return mask, m & mask


def _cost(ks: list[int], cubes: list[tuple[int, int]]) -> tuple[int, int]:
    return len(ks), sum(bin(cubes[k][0]).count("1") for k in ks)


def _branch_and_bound(chosen: list[int], uncovered: set[int], covers: list[frozenset],
                      cubes: list[tuple[int, int]], incumbent: list[int], budget: int = 300) -> list[int]:
    """Fewest products (then fewest literals) covering ``uncovered``; the greedy cover if the search is too long."""
    best = [list(incumbent), _cost(incumbent, cubes)]
    nodes = 0
    widest = max(len(cv) for cv in covers)

    def search(picked: list[int], left: set[int]) -> None:
        nonlocal nodes
        nodes += 1
        if nodes > budget:
            return
        if not left:
            cost = _cost(picked, cubes)
            if cost < best[1]:
                best[0], best[1] = list(picked), cost
            return
        bound = (len(picked) + -(-len(left) // widest), _cost(picked, cubes)[1])
        if bound >= best[1]:  # lower bounds on (products, literals) already no better
            return
        pivot = min(left, key=lambda i: (sum(1 for cv in covers if i in cv), i))
        options = sorted((k for k, cv in enumerate(covers) if pivot in cv),
                         key=lambda k: (-len(covers[k] & left), bin(cubes[k][0]).count("1"), k))
        for k in options:
            search(picked + [k], left - covers[k])

    search(list(chosen), set(uncovered))
    return best[0]


def _cover(minterms: list[int], cubes: list[tuple[int, int]], exact: bool) -> list[tuple[int, int]]:
    """Choose cubes covering every minterm: essential ones first, then the fewest products (a
    bounded branch and bound when ``exact``, else greedy), then drop redundant ones."""
    covers = [frozenset(i for i, m in enumerate(minterms) if _covers(c, m)) for c in cubes]
    chosen: list[int] = []
    uncovered = set(range(len(minterms)))
    for i in range(len(minterms)):  # essential: the only cube covering some minterm
        owners = [k for k, cv in enumerate(covers) if i in cv]
        if len(owners) == 1 and owners[0] not in chosen:
            chosen.append(owners[0])
            uncovered -= covers[owners[0]]
    greedy = list(chosen)
    left = set(uncovered)
    while left:
        k = max(range(len(cubes)),
                key=lambda k: (len(covers[k] & left), -bin(cubes[k][0]).count("1"), -k))
        greedy.append(k)
        left -= covers[k]
    if uncovered and exact:
        chosen = _branch_and_bound(chosen, uncovered, covers, cubes, greedy)
    else:
        chosen = greedy
    for k in sorted(chosen, key=lambda k: -bin(cubes[k][0]).count("1")):  # redundant: covered by the rest
        rest = set().union(*(covers[j] for j in chosen if j != k)) if len(chosen) > 1 else set()
        if covers[k] <= rest:
            chosen.remove(k)
    return [cubes[k] for k in chosen]


def sum_of_products(target: Task, learned: Mapping[str, Task], *,
                    minimise: bool | None = None) -> list[Product] | None:
    """A sum of products of the learned tasks that equals ``target`` — or ``None`` (paper §4.1–4.2).

    Each goal ``g`` has a *signature*, the tuple of the learned tasks' bits at ``g``; a
    Boolean expression over the learned tasks sees only signatures. So the target is
    expressible iff no signature belongs to both a desired and an undesired goal. The
    products then cover the desired goals' signatures (the minterms) and none of the
    undesired goals' ones, and may cover signatures that no goal has (don't-cares).

    Minimisation: with at most :data:`EXACT_LIMIT` learned tasks, all prime implicants
    are found (with every non-occurring signature as a don't-care, like
    ``sympy.logic.SOPform`` but without enumerating the don't-cares — SOPform takes
    tens of seconds at 10 tasks) and a cover with the fewest products, then literals, is
    chosen (essential primes, then a branch and bound of at most 300 nodes that starts
    from the greedy cover). With more (or ``minimise=False``), each uncovered minterm is expanded greedily
    by dropping literals that no undesired signature needs; both are linear in the number
    of goals, not exponential in the number of tasks beyond the limit.

    Parameters
    ----------
    target : Task
        The task to express, shape (G,).
    learned : Mapping[str, Task]
        Learned tasks of the same length; names must be valid for :func:`parse`.
    minimise : bool or None
        ``None`` (default): minimise exactly when there are at most :data:`EXACT_LIMIT`
        learned tasks. ``False``: always the fast greedy grouping (correct, a few
        products longer) — what a lifelong agent needs for its decisions.

    Returns
    -------
    list of products, or None
        Each product is a tuple of literals ``(name, positive)``; ``[]`` for the empty
        target, ``[()]`` (the product with no literals, ``M_MAX``) when every goal is
        desired; ``None`` when no expression exists. Plain data: :func:`sop` turns it
        into SymPy, :func:`products_text` into text, :func:`compose_products` into an EVF.
    """
    names, bits = _check_library(target, learned)
    n = len(names)
    sigs = _pack(bits)
    if _conflict(target, sigs) is not None:
        return None
    want = target.bits
    minterms = sorted({s for s, w in zip(sigs, want) if w})
    offs = sorted({s for s, w in zip(sigs, want) if not w})
    if not minterms:
        return []
    exact = n <= EXACT_LIMIT if minimise is None else bool(minimise) and n <= EXACT_LIMIT
    if exact:
        cubes = _exact_primes(minterms, offs, n)
    else:
        cubes, done = [], set()
        for m in minterms:
            if m in done:
                continue
            cube = _greedy_cube(m, offs, n)
            cubes.append(cube)
            done.update(x for x in minterms if _covers(cube, x))
    chosen = _cover(minterms, cubes, exact=exact)
    return [tuple((names[i], bool((val >> i) & 1)) for i in range(n) if (mask >> i) & 1) for mask, val in chosen]


#: One product of a sum of products: literals ``(name, positive)``; ``()`` is ``true``.
Product = tuple[tuple[str, bool], ...]


def sop(target: Task, learned: Mapping[str, Task], *, minimise: bool | None = None) -> Boolean | None:
    """:func:`sum_of_products` as a SymPy expression (``None`` when no expression exists).

    ``sympy.false`` for the empty target and ``sympy.true`` when every goal is desired;
    ``compose(result, learned) == target`` whenever it is not None.
    """
    products = sum_of_products(target, learned, minimise=minimise)
    return None if products is None else _products_expr(products)


def _products_expr(products: list[Product]) -> Boolean:
    def literal(name: str, positive: bool) -> Boolean:
        return sympy.Symbol(name) if positive else Not(sympy.Symbol(name))

    return Or(*(And(*(literal(n, p) for n, p in prod)) if prod else sympy.true for prod in products))


def products_text(products: list[Product]) -> str:
    """A sum of products as text that :func:`parse` reads back, e.g. ``"A & ~B | C"``."""
    if not products:
        return "false"
    return " | ".join(" & ".join(n if p else "~" + n for n, p in prod) if prod else "true" for prod in products)


def compose_products(products: list[Product], operands: Mapping[str, EVF | Task]) -> EVF | Task:
    """Evaluate a sum of products over EVFs (or Tasks) without SymPy: the OR of the ANDs.

    The same result as ``compose(sop(...), operands)``, for hot loops (a lifelong agent
    composes thousands of tasks).
    """
    if not products or any(not prod for prod in products):
        return compose(sympy.false if not products else sympy.true, operands)
    missing = sorted({n for prod in products for n, _ in prod} - set(operands))
    if missing:
        raise LogicError(f"unknown name{'s' if len(missing) > 1 else ''} {', '.join(map(repr, missing))}; "
                         f"known: {', '.join(map(repr, operands)) or 'none'}")
    terms = [reduce(lambda x, y: x & y, (operands[n] if p else ~operands[n] for n, p in prod)) for prod in products]
    return reduce(lambda x, y: x | y, terms)


# --------------------------------------------------------------------------------------
# the paper's Table 1
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class BooleanTable:
    """A Boolean table like the paper's Table 1.

    Attributes
    ----------
    goals : tuple of str
        Row labels, ``("g0", "g1", ...)``.
    columns : dict[str, Task]
        Column name → task: the base tasks first, then every task ``M_i``.
    expressions : dict[str, sympy Boolean]
        ``M_i`` → its sum of products over the base tasks.
    """

    goals: tuple[str, ...]
    columns: dict[str, Task]
    expressions: dict[str, Boolean]

    def rows(self) -> list[tuple[str, ...]]:
        """One row per goal: its label, then ``"0"``/``"1"`` for each column in order."""
        return [(g,) + tuple("1" if t.bits[i] else "0" for t in self.columns.values())
                for i, g in enumerate(self.goals)]

    def __str__(self) -> str:
        header = ("Goals",) + tuple(self.columns)
        rows = [header] + self.rows()
        widths = [max(len(r[k]) for r in rows) for k in range(len(header))]
        return "\n".join("  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in rows)


def table1(n_goals: int = 4) -> BooleanTable:
    """The paper's Table 1: base tasks from labels ``0..|G|-1`` and all ``2^|G|`` tasks.

    For 4 goals the bases are ``M_a = 0011`` and ``M_b = 0101`` (goals ``g0..g3`` top to
    bottom) and task ``M_i`` desires goal ``g_j`` iff bit ``j`` of ``i`` is set (``g0`` the
    least significant), exactly as printed. Every ``M_i`` has an expression over the bases
    (``M_0`` is ``false``, ``M_15`` is ``true``) — but composing ``¬`` needs ``Q̄_MAX``,
    which the bases alone do not give at ``g0`` (label 0, desired by neither).
    """
    if not isinstance(n_goals, int) or not 2 <= n_goals <= 6:
        raise LogicError(f"table1 needs 2..6 goals (2^|G| columns), got {n_goals!r}")
    bases = table1_base_tasks(n_goals)
    letters = "abcdefghijklmnopqrstuvwxyz"
    columns: dict[str, Task] = {f"M_{letters[j]}": t for j, t in enumerate(bases)}
    base_columns = dict(columns)
    exprs: dict[str, Boolean] = {}
    for i in range(2 ** n_goals):
        t = Task([(i >> j) & 1 for j in range(n_goals)])
        columns[f"M_{i}"] = t
        e = sop(t, base_columns)
        if e is None:  # pragma: no cover — labels are distinct, so every task is expressible
            raise LogicError(f"M_{i} is not expressible over the Table 1 bases")
        exprs[f"M_{i}"] = e
    return BooleanTable(tuple(f"g{j}" for j in range(n_goals)), columns, exprs)
