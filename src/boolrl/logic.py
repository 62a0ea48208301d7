"""What a lifelong agent needs beyond the algebra: library bounds and the zero-shot test.

* :func:`library_evfs` sets the bounds of a library of learned EVFs without an oracle:
  ``Q̄_MAX`` = the OR of the library, ``Q̄_MIN`` = 0.
* :func:`solvable` adds to the Boolean condition (:func:`~boolrl.minimise.sop`) the coverage
  condition a lifelong agent needs when it does not know ``Q̄_MAX`` (book/notation.md, "The
  algebra": ``Q̄*_MAX`` from a library).

The expression language is :mod:`boolrl.expr`, composition :mod:`boolrl.algebra`, the sum
of products :mod:`boolrl.minimise` and Table 1 :mod:`boolrl.paper`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import reduce
from typing import Literal

import numpy as np
from sympy.logic.boolalg import Boolean

from .evf import EVF, EVFError
from .expr import LogicError
from .minimise import Product, conflicting_goals, library_bits, products_expr, sum_of_products
from .tasks import Task

__all__ = ["Solvability", "solvable", "library_evfs"]


def library_evfs(evfs: Mapping[str, EVF]) -> dict[str, EVF]:
    """The library's EVFs with bounds set without an oracle (book/notation.md, "The algebra").

    ``upper`` = ``Q̄_MAX`` := the element-wise max (OR) of the library's values: at any goal
    ``g`` some learned task desires, that task's ``Q̄(·, g, ·)`` *is* the "reach ``g``" value
    ``Q̄_MAX(·, g, ·)``, since ``Q̄_M(s, g, a) = r_M(g) · Q̄_MAX(s, g, a)``. At a goal no
    learned task desires it is 0, which is why :func:`solvable` also checks coverage.
    ``lower`` = ``Q̄_MIN`` := 0, the EVF of the task that desires nothing: rewards lie in
    ``[0, r_MAX]`` and that task never earns any.

    Parameters
    ----------
    evfs : Mapping[str, EVF]
        At least one EVF, all of one world; each values array has shape (S, G, A).

    Returns
    -------
    dict[str, EVF]
        Same names and values, all sharing one ``upper`` and one ``lower`` array (S, G, A).
    """
    if not isinstance(evfs, Mapping) or not evfs:
        raise LogicError("library_evfs needs a non-empty mapping from names to EVFs")
    items = list(evfs.items())
    for name, e in items:
        if not isinstance(e, EVF):
            raise LogicError(f"library entry {name!r} is a {type(e).__name__}, not an EVF")
        if e.spec != items[0][1].spec:
            raise EVFError(f"library entry {name!r} belongs to a different world than {items[0][0]!r}")
    upper = reduce(np.maximum, (e.values for _, e in items)).copy()
    upper.setflags(write=False)
    lower = np.zeros_like(upper)
    lower.setflags(write=False)
    return {name: EVF(e.values, e.spec, upper, lower) for name, e in items}



@dataclass(frozen=True)
class Solvability:
    """Whether a task can be solved zero-shot from a library, and why not.

    Attributes
    ----------
    ok : bool
        Both conditions hold: compose ``expression`` over the library's EVFs (bounds from
        :func:`library_evfs`) to solve the task.
    expression : sympy Boolean or None
        The sum of products from :func:`~boolrl.minimise.sop`; present whenever the Boolean condition
        holds, even if coverage fails.
    reason : str or None
        A sentence saying what failed (None when ok).
    failure : None, "boolean" or "coverage"
        Which condition failed; "boolean" when both do (the reason mentions both).
    products : list of products or None
        The same sum of products as plain data (:func:`~boolrl.minimise.sum_of_products`).
    """

    ok: bool
    expression: Boolean | None
    reason: str | None
    failure: Literal["boolean", "coverage"] | None
    products: list[Product] | None = field(default=None, compare=False)  # the expression as data


def solvable(target: Task, learned: Mapping[str, Task], *, minimise: bool | None = None,
             symbolic: bool = True) -> Solvability:
    """Zero-shot solvability for a lifelong agent that does not know ``Q̄_MAX``.

    (a) *Boolean*: :func:`~boolrl.minimise.sop` finds an expression over the learned tasks that equals the
    target. (b) *Coverage*: every goal the target desires is desired by some learned task,
    since ``Q̄_MAX`` is taken as the OR of the library and is 0 (unknown) elsewhere
    (book/notation.md, "The algebra": ``Q̄*_MAX`` from a library).
    ``symbolic=False`` skips building the SymPy ``expression`` (``products`` is still
    set), which is most of the cost in a lifelong agent's loop.
    """
    names, bits = library_bits(target, learned)
    products = sum_of_products(target, learned, minimise=minimise)
    expr = products_expr(products) if symbolic and products is not None else None
    covered = bits.any(axis=0) if names else np.zeros(target.n_goals, dtype=bool)
    uncovered = np.flatnonzero(target.bits & ~covered)
    cover_msg = None
    if uncovered.size:
        goals = ", ".join(f"g{g}" for g in uncovered[:8]) + (" …" if uncovered.size > 8 else "")
        cover_msg = (f"the target desires {uncovered.size} goal{'s' if uncovered.size > 1 else ''} ({goals}) "
                     "that no learned task desires, so the library's Q̄_MAX is unknown there")
    if products is None:
        g_on, g_off = conflicting_goals(target, learned)  # type: ignore[misc]
        reason = (f"goals g{g_on} and g{g_off} look the same to every learned task, but the target desires "
                  f"g{g_on} and not g{g_off}, so no Boolean expression over the "
                  f"{len(names)} learned task{'s' if len(names) != 1 else ''} gives it")
        if cover_msg:
            reason += "; also, " + cover_msg
        return Solvability(False, None, reason[0].upper() + reason[1:] + ".", "boolean")
    if cover_msg:
        return Solvability(False, expr, cover_msg[0].upper() + cover_msg[1:] + ".", "coverage", products)
    return Solvability(True, expr, None, None, products)


# --------------------------------------------------------------------------------------
