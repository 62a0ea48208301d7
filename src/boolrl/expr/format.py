"""Expressions as text that :func:`~boolrl.expr.parse` reads back, and as LaTeX (paper, Figure 1)."""

from __future__ import annotations

import sympy
from sympy.logic.boolalg import And, Boolean, Not, Or

from .parser import LogicError, as_expr, check_name

__all__ = ["to_text", "to_latex"]


def to_text(expr: str | Boolean) -> str:
    """The expression with ``~ & |`` and parentheses; ``parse(to_text(e)) == e``.

    ``sympy.true`` / ``sympy.false`` print as ``true`` / ``false``. Raises
    :class:`LogicError` for a symbol whose name :func:`parse` would not accept.
    """
    expr = as_expr(expr)

    def go(e: Boolean, parent: str) -> str:
        if isinstance(e, sympy.Symbol):
            return check_name(e.name)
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
        raise LogicError(f"cannot print {e!r}")  # pragma: no cover — as_expr normalised it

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
    expr = as_expr(expr)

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
