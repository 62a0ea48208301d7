"""Pictures of the Boolean side of composition: signature classes on the map, and Karnaugh maps.

A Boolean expression over learned tasks sees each goal only through its *signature*, the
learned tasks' bits at that goal (:func:`boolrl.signatures`). :func:`signature_map` colours
the map by signature class, and marks the classes a target *splits* (desires some of their
goals but not all), which is why no expression gives that target. :func:`karnaugh_map`
draws a target over three or four learned tasks as a Karnaugh map: the minterms (on-set),
the off-set, the don't-cares (signatures no goal has) and the products of a sum of
products as rectangles.

Both return a small record of what was drawn (classes, cells, rectangles), so tests can
check the picture's content rather than its pixels.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap, to_rgb
from matplotlib.patches import FancyBboxPatch, Rectangle

from ..minimise import Product, library_bits, sum_of_products
from ..tasks import Task, as_bits
from ..world import FourRooms, check_world
from .maps import frame_map
from .style import PALETTE, PlottingError, new_axes

__all__ = ["signature_classes", "ClassMap", "signature_map", "KarnaughMap", "karnaugh_map", "gray_code"]

#: Fill colours of the shared classes, in the order classes are numbered: the Okabe–Ito
#: colours, then the same colours mixed half with white. A class is also named by a letter
#: written in each of its cells, so classes stay apart where colours repeat or blur.
_DARK = ("orange", "sky_blue", "green", "yellow", "blue", "vermillion", "purple")


def _class_colours() -> list[tuple[float, float, float]]:
    full = [to_rgb(PALETTE[c]) for c in _DARK]
    light = [tuple(0.5 + 0.5 * x for x in rgb) for rgb in full]
    return full + light


def _letter(k: int) -> str:
    """Class names A … Z, then AA, AB, …"""
    return chr(ord("A") + k) if k < 26 else _letter(k // 26 - 1) + chr(ord("A") + k % 26)


def signature_classes(learned: Mapping[str, Task], n_goals: int) -> np.ndarray:
    """Each goal's signature class, numbered in order of the classes' first goals.

    Parameters
    ----------
    learned : mapping of name → Task
        The learned tasks, each of ``n_goals`` goals.
    n_goals : int

    Returns
    -------
    ndarray of int, shape (G,)
        ``classes[g] == classes[h]`` exactly when goals ``g`` and ``h`` have the same
        signature; class 0 is goal 0's, the next new signature is class 1, and so on.
    """
    _, bits = library_bits(Task.empty(n_goals), learned)  # (K, G)
    first: dict[tuple, int] = {}
    return np.array([first.setdefault(tuple(col), len(first)) for col in bits.T.tolist()], dtype=int)


@dataclass(frozen=True)
class ClassMap:
    """What :func:`signature_map` drew.

    Attributes
    ----------
    ax : Axes
    classes : ndarray of int, shape (G,)
        Each goal's class (:func:`signature_classes`).
    shared : dict of int → str
        The classes of two or more goals, each with the letter written in its cells;
        a goal alone in its class is drawn grey, without a letter.
    split : tuple of int
        The classes the target desires some but not all goals of (outlined); ``()`` without a target.
    desired : ndarray of bool, shape (G,)
        The target's desired goals (all False without a target).
    """

    ax: Axes
    classes: np.ndarray
    shared: dict[int, str]
    split: tuple[int, ...]
    desired: np.ndarray

    @property
    def figure(self):
        return self.ax.figure


def signature_map(env: FourRooms, learned: Mapping[str, Task], target: Task | None = None, *,
                  ax: Axes | None = None, title: str | None = None) -> ClassMap:
    """The map with its goals coloured by signature class over ``learned``.

    Goals with the same signature share a colour and a letter; a goal alone in its class
    is grey (some expression desires it and no other goal). With a ``target``, goals it
    does not desire are faded, goals it desires keep their colour and get a black frame,
    and every goal of a class the target *splits* is outlined in thick dashes: no
    expression over ``learned`` desires part of a class, so that target has none.

    Parameters
    ----------
    env : FourRooms
    learned : mapping of name → Task
    target : Task or bool vector (G,), optional
    ax : Axes, optional
        Where to draw; a new small Figure by default.
    title : str, optional

    Returns
    -------
    ClassMap
        The axes, the classes, the lettered classes, the split classes, the target's goals.
    """
    env = check_world(env, PlottingError)
    classes = signature_classes(learned, env.n_goals)
    sizes = np.bincount(classes)
    shared = {int(k): _letter(i) for i, k in enumerate(np.flatnonzero(sizes > 1))}
    desired = np.zeros(env.n_goals, dtype=bool) if target is None else as_bits(target, env.n_goals)
    split = tuple(int(k) for k in np.unique(classes)
                  if target is not None and 0 < desired[classes == k].sum() < sizes[k])

    ax = new_axes(ax)
    colours = _class_colours()
    wall, floor, alone = (to_rgb(PALETTE[c]) for c in ("wall", "floor", "goal"))
    rgb = np.where(env.free[..., None], np.array(floor), np.array(wall))
    for g, (r, c) in enumerate(env.goals):
        k = classes[g]
        colour = np.array(colours[list(shared).index(k) % len(colours)] if k in shared else alone)
        if target is not None and not desired[g]:
            colour = 0.3 * colour + 0.7 * np.array(floor)  # faded: the target does not desire it
        rgb[r, c] = colour
    ax.imshow(rgb, interpolation="nearest")
    frame_map(ax, env.free.shape)
    for g, (r, c) in enumerate(env.goals):
        k = classes[g]
        if k in shared:
            ax.text(c, r, shared[k], ha="center", va="center", fontsize=6.5,
                    fontweight="bold" if desired[g] else "normal", color=PALETTE["black"])
        if desired[g]:
            ax.add_patch(Rectangle((c - 0.42, r - 0.42), 0.84, 0.84, fill=False, edgecolor=PALETTE["black"],
                                   linewidth=1.3, zorder=3))
        if k in split:
            ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1.0, 1.0, fill=False, edgecolor=PALETTE["vermillion"],
                                   linewidth=2.0, linestyle=(0, (2, 1)), zorder=4))
    if title:
        ax.set_title(title, fontsize=9)
    return ClassMap(ax, classes, shared, split, desired)


# ----------------------------------------------------------------------------- Karnaugh maps
def gray_code(n_bits: int) -> list[tuple[int, ...]]:
    """The ``2**n_bits`` bit tuples in reflected Gray-code order (neighbours differ in one bit).

    ``gray_code(2) == [(0, 0), (0, 1), (1, 1), (1, 0)]``; the first bit of a tuple is the most
    significant.
    """
    out = []
    for i in range(1 << n_bits):
        g = i ^ (i >> 1)
        out.append(tuple((g >> (n_bits - 1 - b)) & 1 for b in range(n_bits)))
    return out


@dataclass(frozen=True)
class KarnaughMap:
    """What :func:`karnaugh_map` drew.

    Attributes
    ----------
    ax : Axes
    names : tuple of str
        The learned tasks; ``names[:len(row_names)]`` index the rows, the rest the columns.
    row_bits, col_bits : list of tuple of int
        The rows' and columns' bit values, in Gray-code order.
    signature : ndarray of int, shape (rows, cols)
        The signature of each cell (bit ``i`` is ``names[i]``, as :func:`boolrl.signatures`).
    kind : ndarray of str, shape (rows, cols)
        ``"on"`` (a minterm: the target desires the goals there), ``"off"`` (it desires none of
        them) or ``"dc"`` (a don't-care: no goal has this signature).
    goals : list of list of list of int
        ``goals[r][c]``: the goals whose signature is that cell's.
    products : list of Product
        The products drawn, each a tuple of literals ``(name, positive)``.
    boxes : list of list of tuple of int
        For each product, its rectangles ``(row0, col0, row1, col1)`` (inclusive cell
        ranges); a product that wraps around an edge of the map is two or four of them.
    """

    ax: Axes
    names: tuple[str, ...]
    row_bits: list[tuple[int, ...]]
    col_bits: list[tuple[int, ...]]
    signature: np.ndarray
    kind: np.ndarray
    goals: list[list[list[int]]]
    products: list[Product]
    boxes: list[list[tuple[int, int, int, int]]]

    @property
    def figure(self):
        return self.ax.figure

    def cells_of(self, product: Product) -> set[tuple[int, int]]:
        """The ``(row, col)`` cells a product covers."""
        want = dict(product)
        return {(r, c) for r in range(len(self.row_bits)) for c in range(len(self.col_bits))
                if all(((self.signature[r, c] >> self.names.index(n)) & 1) == int(v) for n, v in want.items())}


def _maths(name: str) -> str:
    """A task's name as the text writes it: ``M_a`` → ``$M_{a}$``; other names as they are."""
    head, _, tail = name.partition("_")
    return f"${head}_{{{tail}}}$" if head.isalpha() and tail.isalnum() else name


def _runs(indices: set[int], length: int) -> list[tuple[int, int]]:
    """The covered positions of one axis of the map as inclusive ``(start, stop)`` ranges,
    a range that wraps around the edge cut in two."""
    runs, start = [], None
    for i in range(length + 1):
        inside = i < length and i in indices
        if inside and start is None:
            start = i
        elif not inside and start is not None:
            runs.append((start, i - 1))
            start = None
    return runs


def karnaugh_map(target: Task, learned: Mapping[str, Task], *, products: Sequence[Product] | None = None,
                 ax: Axes | None = None, goal_names: Sequence[str] | None = None,
                 title: str | None = None) -> KarnaughMap:
    """A target over three or four learned tasks as a Karnaugh map, with its products.

    Rows are the first one (of three) or two (of four) learned tasks, columns the others,
    both in Gray-code order, so neighbouring cells differ in one task's bit — and two
    products that differ in one literal sit side by side. Each cell is a signature: a
    minterm (the target desires the goals that have it: filled, "1"), the off-set (the
    target desires none of them: "0") or a don't-care (no goal has it: hatched, "–"). The
    goals of each cell are written under its mark. The products of a sum of products are
    drawn as rounded rectangles; each covers minterms and don't-cares, never a "0".

    Parameters
    ----------
    target : Task, shape (G,)
        Must split no signature class (else no sum of products exists).
    learned : mapping of name → Task
        Three or four learned tasks.
    products : sequence of Product, optional
        The products to draw; default :func:`boolrl.minimise.sum_of_products` of the target
        (the minimised one). ``[]`` draws none.
    ax : Axes, optional
    goal_names : sequence of str (G,), optional
        Default ``g0``, ``g1``, ….
    title : str, optional

    Returns
    -------
    KarnaughMap

    Raises
    ------
    PlottingError
        Not three or four learned tasks; a target that splits a signature class; a product
        naming a task that is not learned.
    """
    names, bits = library_bits(target, learned)  # (K, G)
    k = len(names)
    if k not in (3, 4):
        raise PlottingError(f"a Karnaugh map is drawn here for 3 or 4 learned tasks, got {k}")
    n_goals = target.n_goals
    goal_names = [f"g{g}" for g in range(n_goals)] if goal_names is None else [str(x) for x in goal_names]
    if len(goal_names) != n_goals:
        raise PlottingError(f"goal_names must give one name per goal ({n_goals}), got {len(goal_names)}")
    if products is None:
        products = sum_of_products(target, learned)
        if products is None:
            raise PlottingError("the target splits a signature class: it has no sum of products to draw")
    products = [tuple((str(n), bool(v)) for n, v in p) for p in products]
    for p in products:
        unknown = [n for n, _ in p if n not in names]
        if unknown:
            raise PlottingError(f"product {p!r} names {unknown[0]!r}, which is not a learned task ({', '.join(names)})")

    n_rows = 1 if k == 3 else 2
    row_bits, col_bits = gray_code(n_rows), gray_code(k - n_rows)

    def signature_at(r: int, c: int) -> int:
        b = row_bits[r] + col_bits[c]  # b[i] is names[i]'s bit
        return sum(bit << i for i, bit in enumerate(b))

    sig_of_goal = (bits.astype(np.int64) << np.arange(k)[:, None]).sum(axis=0)  # (G,)
    want = target.bits
    signature = np.array([[signature_at(r, c) for c in range(len(col_bits))] for r in range(len(row_bits))])
    kind = np.empty(signature.shape, dtype=object)
    goals: list[list[list[int]]] = []
    for r in range(len(row_bits)):
        goals.append([])
        for c in range(len(col_bits)):
            here = np.flatnonzero(sig_of_goal == signature[r, c])
            goals[r].append(here.tolist())
            if here.size == 0:
                kind[r, c] = "dc"
            elif want[here].all():
                kind[r, c] = "on"
            elif not want[here].any():
                kind[r, c] = "off"
            else:
                raise PlottingError(f"the target desires {goal_names[here[want[here]][0]]} but not "
                                    f"{goal_names[here[~want[here]][0]]}, which have the same signature: "
                                    "it has no sum of products")
    kind = kind.astype(str)

    ax = new_axes(ax, size=(3.6, 2.4) if k == 3 else (3.6, 3.6))
    fills = {"on": to_rgb(PALETTE["sky_blue"]), "off": (1.0, 1.0, 1.0), "dc": to_rgb(PALETTE["goal"])}
    marks = {"on": "1", "off": "0", "dc": "–"}
    for r in range(len(row_bits)):
        for c in range(len(col_bits)):
            cell = Rectangle((c, r), 1, 1, facecolor=fills[kind[r, c]], edgecolor=PALETTE["black"], linewidth=0.8,
                             hatch="///" if kind[r, c] == "dc" else None, zorder=1)
            ax.add_patch(cell)
            # a white patch behind the mark keeps "–" readable on the hatching
            ax.text(c + 0.5, r + 0.42, marks[kind[r, c]], ha="center", va="center", fontsize=12, zorder=3,
                    bbox=dict(boxstyle="round,pad=0.15", facecolor="white", edgecolor="none")
                    if kind[r, c] == "dc" else None)
            if goals[r][c]:
                ax.text(c + 0.5, r + 0.78, ", ".join(goal_names[g] for g in goals[r][c]), ha="center",
                        va="center", fontsize=6.5, zorder=3)

    outline = [PALETTE["vermillion"], PALETTE["blue"], PALETTE["green"], PALETTE["purple"], PALETTE["orange"]]
    boxes: list[list[tuple[int, int, int, int]]] = []
    record = KarnaughMap(ax, tuple(names), row_bits, col_bits, signature, kind, goals, list(products), boxes)
    for j, p in enumerate(products):
        cells = record.cells_of(p)
        rows = _runs({r for r, _ in cells}, len(row_bits))
        cols = _runs({c for _, c in cells}, len(col_bits))
        mine = [(r0, c0, r1, c1) for r0, r1 in rows for c0, c1 in cols]
        boxes.append(mine)
        inset = 0.08 + 0.06 * (j % 3)  # nested products stay apart
        for r0, c0, r1, c1 in mine:
            ax.add_patch(FancyBboxPatch((c0 + inset, r0 + inset), c1 - c0 + 1 - 2 * inset, r1 - r0 + 1 - 2 * inset,
                                        boxstyle="round,pad=0,rounding_size=0.2", fill=False,
                                        edgecolor=outline[j % len(outline)], linewidth=2.2, zorder=4))

    ax.set_xlim(-0.05, len(col_bits) + 0.05)
    ax.set_ylim(len(row_bits) + 0.05, -0.05)
    ax.set_aspect("equal")
    ax.xaxis.tick_top()
    ax.set_xticks([c + 0.5 for c in range(len(col_bits))], ["".join(map(str, b)) for b in col_bits])
    ax.set_yticks([r + 0.5 for r in range(len(row_bits))], ["".join(map(str, b)) for b in row_bits])
    ax.tick_params(length=0, labelsize=9)
    ax.xaxis.set_label_position("top")
    ax.set_xlabel(" ".join(_maths(n) for n in names[n_rows:]), fontsize=9)
    ax.set_ylabel(" ".join(_maths(n) for n in names[:n_rows]), fontsize=9)
    for spine in ax.spines.values():
        spine.set_visible(False)
    if title:
        ax.set_title(title, fontsize=9)
    return record
