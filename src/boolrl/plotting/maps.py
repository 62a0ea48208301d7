"""The map, value maps with policy arrows, and the paper's Figure 1.

A value map is a :class:`ValueMap`, whose ``grid`` holds the heat map (walls are NaN),
whose ``arrows`` quiver holds the policy (see :func:`arrow_field`) and whose colour bar
says what the colours mean.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import PolyCollection
from matplotlib.colorbar import Colorbar
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from ..checks import Checks
from ..evf import EVF
from ..tasks import as_bits
from ..world import DOWN, LEFT, RIGHT, STAY, UP, FourRooms, WorldError, check_world
from .style import PALETTE, VALUE_CMAP, PlottingError, new_axes, new_figure, to_png

__all__ = ["ValueMap", "arrow_field", "value_grid", "draw_map", "plot_value_map", "value_colorbar", "figure1"]

_check = Checks(PlottingError)

#: Unit arrow (dx, dy) in data coordinates of each move; rows grow downwards on the map.
_ARROW = {UP: (0.0, -1.0), RIGHT: (1.0, 0.0), DOWN: (0.0, 1.0), LEFT: (-1.0, 0.0)}

#: Action values closer than this count as a tie (no arrow is drawn where all actions tie).
_TIE_TOL = 1e-12

#: Colour-bar labels: a task's values, and one goal's slice of an EVF.
_V_LABEL = r"$V(s)=\max_a Q(s,a)$"
_GOAL_LABEL = r"$\max_a \bar{Q}(s,g,a)$"
_MIXED_LABEL = r"value, from 0 to $r_{MAX} = 1$"


def value_grid(env: FourRooms, values: np.ndarray) -> np.ndarray:
    """Lay a per-state array out on the map: shape (S,) → (H, W), walls NaN."""
    env = check_world(env, PlottingError)
    v = np.asarray(values, dtype=float)
    if v.shape != (env.n_states,):
        raise PlottingError(f"values must have shape ({env.n_states},), got {v.shape}")
    grid = np.full(env.free.shape, np.nan)
    rows, cols = np.array(env.cells).T
    grid[rows, cols] = v
    return grid


def arrow_field(env: FourRooms, policy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The arrows that draw a deterministic policy.

    Parameters
    ----------
    env : FourRooms
    policy : ndarray of int, shape (S,)
        An action per state (``UP=0 RIGHT=1 DOWN=2 LEFT=3 STAY=4``).

    Returns
    -------
    x, y : ndarray, shape (S,)
        Column and row of each state's cell (the arrow's centre).
    u, v : ndarray, shape (S,)
        Unit arrow in data coordinates (``v = -1`` is UP: rows grow downwards);
        NaN where the action is STAY.
    stay : ndarray of bool, shape (S,)
        True where the action is STAY (drawn as a dot).
    """
    env = check_world(env, PlottingError)
    n_actions = env.model.n_actions
    pol = np.asarray(policy)
    if pol.shape != (env.n_states,) or not np.issubdtype(pol.dtype, np.integer):
        raise PlottingError(f"policy must be an integer array of shape ({env.n_states},), got {pol.dtype} {pol.shape}")
    if pol.size and (pol.min() < 0 or pol.max() >= n_actions):
        raise PlottingError(f"policy actions must be in 0..{n_actions - 1}")
    cells = np.array(env.cells, dtype=float)
    y, x = cells[:, 0], cells[:, 1]
    table = np.array([_ARROW.get(a, (np.nan, np.nan)) for a in range(n_actions)])
    u, v = table[pol, 0], table[pol, 1]
    return x, y, u, v, pol == STAY


def _q_of(env: FourRooms, source: EVF | np.ndarray, goal: int | tuple[int, int] | None) -> np.ndarray:
    """The (S, A) action values a value map shows."""
    n_actions = env.model.n_actions
    if isinstance(source, EVF):
        # same map and goals (slips and γ may differ: the picture is the same)
        if source.shape[0] != env.n_states or source.spec.goals != env.goals:
            raise PlottingError("the EVF does not belong to this world")
        if goal is None:
            return source.q()
        try:
            return source.values[:, env.goal_index(goal), :]
        except WorldError as err:
            raise PlottingError(str(err)) from None
    if goal is not None:
        raise PlottingError("goal= needs an EVF (a Q array has no goal axis)")
    q = np.asarray(source, dtype=float)
    if q.shape != (env.n_states, n_actions):
        raise PlottingError(f"Q must have shape ({env.n_states}, {n_actions}), got {q.shape}")
    return q


# ----------------------------------------------------------------------------- the map
def frame_map(ax: Axes, shape: tuple[int, int]) -> None:
    """Frame a map image drawn with ``imshow``: one unit a cell, row 0 at the top, square cells,
    no ticks, no box. Every map picture (:func:`draw_map`, :class:`ValueMap`, the signature map
    of :mod:`boolrl.plotting.boolean`) is framed by this.

    Parameters
    ----------
    ax : Axes
    shape : (H, W)
        The map's rows and columns.
    """
    h, w = shape
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    for spine in ax.spines.values():
        spine.set_visible(False)


def _goal_labels(env: FourRooms, labels: bool | Sequence[str]) -> list[str] | None:
    if labels is False or labels is None:
        return None
    if labels is True:
        return [str(i) for i in range(env.n_goals)]
    out = [str(x) for x in labels]
    if len(out) != env.n_goals:
        raise PlottingError(f"labels must give one label per goal ({env.n_goals}), got {len(out)}")
    return out


def _grid_lines(ax: Axes, env: FourRooms) -> None:
    h, w = env.free.shape
    for k in range(1, w):
        ax.axvline(k - 0.5, color="white", linewidth=0.4, alpha=0.6, zorder=1)
    for k in range(1, h):
        ax.axhline(k - 0.5, color="white", linewidth=0.4, alpha=0.6, zorder=1)


def draw_map(
    env: FourRooms,
    task: Any = None,
    ax: Axes | None = None,
    agent: tuple[int, int] | int | None = None,
    labels: bool | Sequence[str] = False,
    title: str | None = None,
) -> Axes:
    """Draw the map: walls, floor, goals, the desired goals of a task, and the agent.

    Parameters
    ----------
    env : FourRooms
    task : Task, bool vector (G,) or None
        Desired goals are filled blue; other goals light grey. ``None`` marks none.
    ax : Axes, optional
        Where to draw; a new small Figure by default.
    agent : (row, col) or state index, optional
        Drawn as an orange disc.
    labels : bool or sequence of str (G,)
        ``True`` writes each goal's index in its cell; a sequence writes those labels.
    title : str, optional

    Returns
    -------
    Axes
        ``ax.images[0].get_array()`` is the (H, W) category image: 0 wall, 1 floor,
        2 goal, 3 desired goal.
    """
    env = check_world(env, PlottingError)
    bits = as_bits(task, env.n_goals)
    ax = new_axes(ax)
    cat = env.free.astype(int)  # 0 wall, 1 floor
    for (r, c), desired in zip(env.goals, bits):
        cat[r, c] = 3 if desired else 2
    cmap = ListedColormap([PALETTE["wall"], PALETTE["floor"], PALETTE["goal"], PALETTE["blue"]])
    ax.imshow(cat, cmap=cmap, vmin=-0.5, vmax=3.5, interpolation="nearest")
    frame_map(ax, cat.shape)
    _grid_lines(ax, env)
    names = _goal_labels(env, labels)
    if names is not None:
        for (r, c), desired, name in zip(env.goals, bits, names):
            ax.text(c, r, name, ha="center", va="center", fontsize=5.5,
                    color="white" if desired else PALETTE["black"])
    if agent is not None:
        r, c = env.cells[agent] if isinstance(agent, (int, np.integer)) else (int(agent[0]), int(agent[1]))
        env.state_of((r, c))  # validates
        ax.scatter([c], [r], s=60, color=PALETTE["orange"], edgecolors=PALETTE["black"], linewidths=0.8, zorder=5)
    if title:
        ax.set_title(title, fontsize=9)
    return ax


# ----------------------------------------------------------------------------- value maps
class ValueMap:
    """A value map on one Axes that can be redrawn cheaply with new data.

    The heat map shows ``V(s) = max_a Q(s, a)`` (walls masked), arrows show the greedy
    action, dots show STAY, and goal cells are outlined (thick vermillion for desired
    goals). :meth:`update` changes the artists' data in place, which is what makes the
    widgets fast: no new Figure, no new artists.

    Parameters
    ----------
    env : FourRooms
    ax : Axes, optional
        Where to draw; a new small Figure by default.
    vmin, vmax : float
        Colour range; default 0 to 1 (= r_MAX), so pictures of different tasks compare.
    colorbar : bool, optional
        Add a colour bar beside this map. Default: yes when the map makes its own
        Figure, no when it is drawn into a given ``ax`` (panels that share the colour
        range then share one bar: :func:`value_colorbar`).

    Attributes
    ----------
    grid : ndarray, shape (H, W)
        The heat map currently drawn (NaN on walls).
    values : ndarray, shape (S,)
        ``V`` per state; ``policy`` (S,) the greedy actions (ties to the lowest action,
        as :meth:`EVF.policy`).
    drawn : ndarray of bool, shape (S,)
        Where an arrow or dot is drawn: everywhere except states whose actions all tie
        (e.g. a task with no desired goal), where the greedy action means nothing.
    image, arrows, stays : the matplotlib artists (AxesImage, Quiver, PathCollection).
    colorbar : Colorbar or None
    """

    def __init__(self, env: FourRooms, ax: Axes | None = None, *, vmin: float = 0.0, vmax: float = 1.0,
                 colorbar: bool | None = None):
        self.env = check_world(env, PlottingError)
        own_figure = ax is None
        self.ax = new_axes(ax)
        self.figure = self.ax.figure
        h, w = self._shape = env.free.shape
        self._rows, self._cols = np.array(env.cells).T
        self._x, self._y, *_ = arrow_field(env, np.zeros(env.n_states, dtype=int))
        self.image = self.ax.imshow(np.full((h, w), np.nan), cmap=_value_cmap(), vmin=vmin, vmax=vmax,
                                    interpolation="nearest")
        frame_map(self.ax, (h, w))
        nan = np.full(env.n_states, np.nan)
        # Sizes in axes-width units, so arrows keep their share of a cell at any figure
        # size: shaft 1/8 of a cell wide, head about half a cell.
        cell = 1.0 / w
        self.arrows = self.ax.quiver(self._x, self._y, nan, nan, angles="xy", scale_units="xy", scale=1.45,
                                     pivot="middle", width=0.13 * cell, headwidth=3.6, headlength=3.4,
                                     headaxislength=3.0, color="white", edgecolor=PALETTE["black"],
                                     linewidth=0.5, zorder=4)
        self.stays = self.ax.scatter(self._x, self._y, s=np.zeros(env.n_states), color="white",
                                     edgecolors=PALETTE["black"], linewidths=0.6, zorder=4)
        self._squares = [[(c - 0.5, r - 0.5), (c + 0.5, r - 0.5), (c + 0.5, r + 0.5), (c - 0.5, r + 0.5)]
                         for r, c in env.goals]
        self.goal_boxes = PolyCollection(self._squares, facecolors="none", edgecolors=PALETTE["floor"],
                                         linewidths=0.6, zorder=3)
        self.ax.add_collection(self.goal_boxes)
        self.title = self.ax.set_title("", fontsize=9)
        self.colorbar: Colorbar | None = None
        if own_figure if colorbar is None else colorbar:
            self.colorbar = self.figure.colorbar(self.image, ax=self.ax, shrink=0.8, label=_V_LABEL)
        self.values = nan.copy()
        self.policy = np.full(env.n_states, -1)
        self.drawn = np.zeros(env.n_states, dtype=bool)
        self.task = np.zeros(env.n_goals, dtype=bool)
        self.goal: int | tuple[int, int] | None = None  # the goal whose slice is shown, if any

    @property
    def grid(self) -> np.ndarray:
        return np.ma.filled(self.image.get_array().astype(float), np.nan)

    def drawn_arrows(self) -> tuple[np.ndarray, np.ndarray]:
        """The arrows as the quiver holds them: ``(u, v)``, shape (S,) each, NaN where none is drawn."""
        mask = np.broadcast_to(np.ma.getmaskarray(np.ma.array(self.arrows.U, mask=self.arrows.Umask)),
                               self.arrows.U.shape)
        return np.where(mask, np.nan, self.arrows.U), np.where(mask, np.nan, self.arrows.V)

    def update(self, source: EVF | np.ndarray, *, goal: int | tuple[int, int] | None = None, task: Any = None,
               title: str | None = None, arrows: bool = True) -> "ValueMap":
        """Draw new values.

        Parameters
        ----------
        source : EVF or ndarray (S, A)
            An EVF (shows ``max_g Q̄``, or goal ``goal``'s slice) or a Q table.
        goal : goal index or (row, col), optional
            Show ``max_a Q̄(s, goal, a)`` and its greedy policy instead.
        task : Task or bool vector (G,), optional
            Goals to outline as desired; by default an EVF's own (:meth:`EVF.task`).
        title : str, optional
        arrows : bool
            Draw the policy (arrows and STAY dots).
        """
        q = _q_of(self.env, source, goal)
        v = q.max(axis=1)
        pol = q.argmax(axis=1)
        if task is None:
            bits = source.task().bits if isinstance(source, EVF) else np.zeros(self.env.n_goals, bool)
        else:
            bits = as_bits(task, self.env.n_goals)
        self.values, self.policy, self.task, self.goal = v, pol, np.array(bits), goal
        grid = np.full(self._shape, np.nan)
        grid[self._rows, self._cols] = v
        self.image.set_data(np.ma.masked_invalid(grid))
        _, _, u, w, stay = arrow_field(self.env, pol)
        # Where every action ties (e.g. no goal worth reaching) the greedy action is an
        # arbitrary tie-break; drawing it would suggest a preference that is not there.
        indifferent = (q.max(axis=1) - q.min(axis=1)) <= _TIE_TOL
        u, w = np.where(indifferent, np.nan, u), np.where(indifferent, np.nan, w)
        stay = stay & ~indifferent
        self.drawn = ~indifferent
        if not arrows:
            u = w = np.full_like(u, np.nan)
            stay = np.zeros_like(stay)
        self.arrows.set_UVC(np.ma.masked_invalid(u), np.ma.masked_invalid(w))
        self.stays.set_sizes(np.where(stay, 14.0, 0.0))
        # desired goals last, so their thick outlines sit on top of their neighbours'
        order = np.argsort(bits, kind="stable")
        self.goal_boxes.set_verts([self._squares[i] for i in order])
        self.goal_boxes.set_edgecolors([PALETTE["vermillion"] if bits[i] else PALETTE["floor"] for i in order])
        self.goal_boxes.set_linewidths([1.8 if bits[i] else 0.6 for i in order])
        if self.colorbar is not None:
            self.colorbar.set_label(_V_LABEL if goal is None else _GOAL_LABEL)
        if title is not None:
            self.title.set_text(_wrap(title))
        return self

    def png(self, dpi: float | None = None) -> bytes:
        """The figure as PNG bytes (Agg)."""
        return to_png(self.figure, dpi=dpi)

    def _repr_png_(self) -> bytes:  # a cell ending in a ValueMap shows the picture
        return to_png(self.figure, dpi=max(self.figure.dpi, 100))


def _value_cmap():
    import matplotlib

    return matplotlib.colormaps[VALUE_CMAP].with_extremes(bad=PALETTE["wall"])


def _wrap(text: str, width: int = 38) -> str:
    if "$" in text:  # do not break LaTeX
        return text
    return "\n".join(textwrap.wrap(text, width)) or text


def plot_value_map(
    env: FourRooms,
    source: EVF | np.ndarray,
    *,
    goal: int | tuple[int, int] | None = None,
    task: Any = None,
    ax: Axes | None = None,
    title: str | None = None,
    arrows: bool = True,
    colorbar: bool | None = None,
    vmin: float = 0.0,
    vmax: float = 1.0,
) -> ValueMap:
    """Heat map of ``V(s) = max_a Q(s, a)`` with the greedy policy as arrows and STAY dots.

    Parameters
    ----------
    env : FourRooms
    source : EVF or ndarray (S, A)
        An EVF shows its task's ``Q(s, a) = max_g Q̄(s, g, a)``; with ``goal`` it shows
        that goal's ``Q̄(s, goal, a)`` (the paper's goal-oriented value maps). A Q table
        (S, A) is drawn as is.
    goal : int or (row, col), optional
    task : Task or bool vector (G,), optional
        Desired goals to outline; by default read off the EVF (:meth:`EVF.task`).
    ax : Axes, optional
    title : str, optional
    arrows : bool
    colorbar : bool, optional
        Default: a colour bar when the map makes its own Figure; for panels drawn into
        given axes, add one shared bar with :func:`value_colorbar`.
    vmin, vmax : float
        Colour range (default [0, r_MAX] = [0, 1]).

    Returns
    -------
    ValueMap
        ``.ax``, ``.figure``, ``.grid`` (H, W) with NaN walls, ``.policy`` (S,),
        ``.arrows`` (its ``U``, ``V`` are :func:`arrow_field` of the policy), ``.colorbar``.
    """
    vm = ValueMap(env, ax, vmin=vmin, vmax=vmax, colorbar=colorbar)
    return vm.update(source, goal=goal, task=task, title=title, arrows=arrows)


def value_colorbar(maps: Sequence[ValueMap], *, label: str | None = None, location: str = "right") -> Colorbar:
    """One colour bar shared by value maps on one Figure that share a colour range.

    Parameters
    ----------
    maps : sequence of ValueMap
        Panels of one Figure, all with the same ``(vmin, vmax)``.
    label : str, optional
        Default: ``V(s)`` when the maps show tasks' values, ``max_a Q̄(s, g, a)`` when
        they all show one goal's slice, a neutral "value" when they mix the two.
    location : {"right", "bottom"}
        Beside the panels, or below them (a tall grid of panels keeps its width).

    Returns
    -------
    Colorbar
    """
    maps = list(maps)
    if not maps or not all(isinstance(m, ValueMap) for m in maps):
        raise PlottingError("value_colorbar needs a non-empty sequence of ValueMap")
    figure = maps[0].figure
    if any(m.figure is not figure for m in maps):
        raise PlottingError("value maps on different figures cannot share a colour bar")
    limits = {m.image.get_clim() for m in maps}
    if len(limits) != 1:
        raise PlottingError(f"value maps with different colour ranges {sorted(limits)} cannot share a colour bar")
    if label is None:
        slices = {m.goal is not None for m in maps}
        label = _MIXED_LABEL if len(slices) == 2 else _GOAL_LABEL if slices == {True} else _V_LABEL
    _check.choice(location, "location", ("right", "bottom"))
    shape = {"shrink": 0.8} if location == "right" else {"shrink": 0.5, "aspect": 35, "pad": 0.02}
    return figure.colorbar(maps[0].image, ax=[m.ax for m in maps], location=location, label=label, **shape)


# ----------------------------------------------------------------------------- Figure 1
def figure1(
    env: FourRooms,
    base: Mapping[str, EVF],
    composed: Mapping[str, EVF] | None = None,
    *,
    ncols: int = 3,
    panel_size: float = 2.3,
    colorbar: bool = True,
) -> Figure:
    """The paper's Figure 1: value maps and policies of the base tasks, then compositions.

    Parameters
    ----------
    env : FourRooms
    base : mapping of title → EVF
        The base tasks' EVFs, drawn in the first row(s) (paper: (a)–(f)).
    composed : mapping of title → EVF, optional
        Composed EVFs (paper: (g)–(l)), from a new row; titles are typically the
        expressions, e.g. ``"$M_a \\wedge \\neg M_b$"``. Long plain-text titles are wrapped.
    ncols : int
        Panels per row. Three keep the arrows readable on a page about 700 px wide.
    panel_size : float
        Inches per panel.
    colorbar : bool
        One colour bar for V below the panels, shared by all (they share the range
        [0, 1]); below rather than beside, so the panels keep the page's width.

    Returns
    -------
    Figure
        ``fig.value_maps`` lists the :class:`ValueMap` of each panel, in order.
    """
    env = check_world(env, PlottingError)
    panels = list(base.items()) + list((composed or {}).items())
    if not panels:
        raise PlottingError("figure1 needs at least one EVF")
    for name, evf in panels:
        if not isinstance(evf, EVF):
            raise PlottingError(f"panel {name!r} is a {type(evf).__name__}, expected an EVF")
    ncols = _check.integer(ncols, "ncols", minimum=1)
    n_base_rows = -(-len(base) // ncols)
    nrows = n_base_rows + -(-len(composed or {}) // ncols)
    fig = new_figure((panel_size * ncols, (panel_size + 0.35) * nrows + (0.6 if colorbar else 0)))
    axes = fig.subplots(nrows, ncols, squeeze=False)
    maps: list[ValueMap] = []
    letters = "abcdefghijklmnopqrstuvwxyz"
    for k, (name, evf) in enumerate(panels):
        r, c = divmod(k, ncols) if k < len(base) else divmod(k - len(base), ncols)
        r += 0 if k < len(base) else n_base_rows
        tag = f"({letters[k]}) " if k < len(letters) else ""
        maps.append(ValueMap(env, axes[r, c], colorbar=False).update(evf, title=tag + name))
    for ax in axes.flat:
        if not ax.images:
            ax.set_axis_off()
    if colorbar:
        value_colorbar(maps, location="bottom").ax.tick_params(labelsize=8)
    fig.value_maps = maps  # type: ignore[attr-defined]
    return fig
