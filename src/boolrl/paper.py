"""The paper's artefacts built from the library: Table 1 (Nangue Tasse, James & Rosman 2020)."""

from __future__ import annotations

from dataclasses import dataclass

from sympy.logic.boolalg import Boolean

from .expr import LogicError
from .minimise import sop
from .tasks import Task, table1_base_tasks

__all__ = ["BooleanTable", "table1"]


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
