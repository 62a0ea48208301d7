"""The paper's Figures 2 and 3 and the slip experiment's plot: charts of returns and samples.

Every chart keeps its legend outside the data (beside the axes, or below a figure's
panels), tells its series apart by colour, line style and marker
(:func:`~boolrl.plotting.style.series_styles`), labels distributions as the book's text
does (:func:`~boolrl.plotting.style.series_label`), starts its value axes at 0 (or says
in the picture that it does not) and numbers tasks from 0, as the text does.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, MaxNLocator

from .style import (PALETTE, SERIES_STYLES, PlottingError, as_1d, legend_below, legend_beside, new_axes, new_figure,
                    series_label, series_styles)

__all__ = ["figure2", "samples_per_task", "cumulative_samples", "figure3", "returns_vs_slip", "slip_gap",
           "scale_costs"]

#: Written on an axis whose range is zoomed in, so a small difference is not read as a large one.
NOT_FROM_ZERO = "axis does not start at 0"


def _label_not_from_zero(ax: Axes, label: str) -> None:
    """Label a zoomed y axis so that it says so (:data:`NOT_FROM_ZERO`)."""
    ax.set_ylabel(f"{label}\n({NOT_FROM_ZERO})")
    ax.yaxis.label.set_fontsize(8)


# ----------------------------------------------------------------------------- Figure 2
def figure2(optimal: Any, composed: Any, *, ax: Axes | None = None,
            labels: tuple[str, str] = ("optimal", "composed"), title: str | None = None) -> Axes:
    """The paper's Figure 2: box plots of optimal vs composed returns.

    The two boxes are named on the x axis (no legend needed) and differ in colour and
    hatching. The y axis is the data's range: the boxes compare spreads, and the axis
    label says that it does not start at 0.

    Parameters
    ----------
    optimal, composed : array-like, shape (n_tasks,)
        Average return per task of the optimal and of the composed policy.
    ax : Axes, optional
    labels : (str, str)
    title : str, optional

    Returns
    -------
    Axes
        ``ax.boxes`` is matplotlib's boxplot dict (``"boxes"``, ``"medians"``, …);
        the individual tasks are overlaid as points (``ax.collections``).
    """
    data = [as_1d(labels[0], optimal), as_1d(labels[1], composed)]
    styles = series_styles(list(labels))
    ax = new_axes(ax, (3.2, 3.0))
    bp = ax.boxplot(data, tick_labels=[series_label(n) for n in labels], patch_artist=True, widths=0.5,
                    medianprops={"color": PALETTE["black"], "linewidth": 1.4})
    for box, name, hatch in zip(bp["boxes"], labels, ("", "//")):
        box.set_facecolor(styles[name].colour)
        box.set_alpha(0.55)
        box.set_hatch(hatch)
    rng = np.random.default_rng(0)  # jitter only, so the picture is the same every run
    for i, (d, name) in enumerate(zip(data, labels)):
        ax.scatter(i + 1 + rng.uniform(-0.12, 0.12, d.size), d, s=8, color=styles[name].colour,
                   marker=styles[name].marker, edgecolors=PALETTE["black"], linewidths=0.3, zorder=3)
    _label_not_from_zero(ax, "average return")
    ax.grid(axis="y", alpha=0.3)
    if title:
        ax.set_title(title, fontsize=9)
    ax.boxes = bp  # type: ignore[attr-defined]
    return ax


# ----------------------------------------------------------------------------- Figure 3
def _series(series: Mapping[str, Any]) -> dict[str, np.ndarray]:
    if not series:
        raise PlottingError("no series to plot")
    out = {}
    for name, x in series.items():
        a = np.asarray(x, dtype=float)
        if a.ndim == 1:
            a = a[None, :]
        if a.ndim != 2 or a.size == 0:
            raise PlottingError(f"series {name!r} must have shape (runs, tasks), got {np.shape(x)}")
        if not np.isfinite(a).all():
            raise PlottingError(f"series {name!r} contains NaN or infinite values")
        out[name] = a
    return out


def _errorbars(ax: Axes, series: dict[str, np.ndarray], *, cumulative: bool, legend: bool) -> Axes:
    styles = series_styles(list(series))
    n_tasks = max(a.shape[1] for a in series.values())
    for name, a in series.items():
        if cumulative:
            a = np.cumsum(a, axis=1)
        x = np.arange(a.shape[1])  # task 0 is the first of a lifetime, as in the text
        st = styles[name]
        ax.errorbar(x, a.mean(axis=0), yerr=a.std(axis=0), color=st.colour, linestyle=st.linestyle,
                    marker=st.marker, markersize=3.2, markeredgecolor=st.colour, markerfacecolor="white",
                    linewidth=1.2, elinewidth=0.7, capsize=1.5, alpha=0.95, label=series_label(name))
    ax.set_xlim(-0.5, n_tasks - 0.5)
    # as many whole-number ticks as fit the axis's length without running into each other
    ax.xaxis.set_major_locator(MaxNLocator(nbins="auto", integer=True, steps=[1, 2, 5, 10]))
    ax.set_xlabel("task (numbered from 0)")
    ax.grid(alpha=0.3)
    if legend:
        legend_beside(ax)
    return ax


def _thousands(value: float, _pos: int) -> str:
    """Tick label 250000 → "250k": six-digit labels crowd a narrow panel."""
    return f"{value / 1000:g}k" if value else "0"


def samples_per_task(series: Mapping[str, Any], *, ax: Axes | None = None, log: bool = False,
                     legend: bool = True) -> Axes:
    """Samples needed for each task in sequence: mean ± std over runs (Figure 3, left).

    Parameters
    ----------
    series : mapping of name → array (runs, tasks)
        Environment steps spent on each task (0 for a task solved zero-shot), e.g.
        ``{"D_best": ..., "D_sampled": ..., "D_worst": ..., "MaxQInit": ...}``.
    ax : Axes, optional
    log : bool
        Logarithmic y axis (symmetric-log: linear below 100, so 0 stays on the axis).
    legend : bool
        A legend beside the axes.

    Returns
    -------
    Axes
        ``ax.containers`` holds one ErrorbarContainer per series (mean line, std bars),
        at x = 0, 1, …; the y axis starts at 0.
    """
    ax = _errorbars(new_axes(ax, (5.2, 3.0)), _series(series), cumulative=False, legend=legend)
    ax.set_ylabel("samples per task")
    if log:
        ax.set_yscale("symlog", linthresh=100)
    ax.set_ylim(bottom=0)  # samples are never negative, even where mean − std is
    return ax


def cumulative_samples(series: Mapping[str, Any], *, ax: Axes | None = None, legend: bool = True) -> Axes:
    """Cumulative samples over the task sequence: mean ± std over runs (Figure 3, right).

    Same input as :func:`samples_per_task`; the per-run cumulative sums are averaged.
    The y axis starts at 0.
    """
    ax = _errorbars(new_axes(ax, (5.2, 3.0)), _series(series), cumulative=True, legend=legend)
    ax.set_ylabel("cumulative samples")
    ax.yaxis.set_major_formatter(FuncFormatter(_thousands))
    ax.set_ylim(bottom=0)
    return ax


def figure3(series: Mapping[str, Any], *, log: bool = False) -> Figure:
    """The paper's Figure 3: samples per task and cumulative samples, side by side.

    Parameters
    ----------
    series : mapping of name → array (runs, tasks)
    log : bool
        Logarithmic y axis on the per-task panel.

    Returns
    -------
    Figure
        Two Axes: ``fig.axes[0]`` per task, ``fig.axes[1]`` cumulative; one legend
        below both (``fig.legends[0]``).
    """
    fig = new_figure((8.4, 3.5))
    left, right = fig.subplots(1, 2)
    samples_per_task(series, ax=left, log=log, legend=False)
    cumulative_samples(series, ax=right, legend=False)
    legend_below(fig, left)
    return fig


# ----------------------------------------------------------------------------- slips
def returns_vs_slip(slips: Any, optimal: Any, composed: Any, *, ax: Axes | None = None,
                    gap_ax: Axes | None = None, zoom: bool = False) -> Axes:
    """Average return of the optimal and the composed policy as the slip probability grows.

    The returns axis starts at 0, so the two curves are seen at their true scale; their
    small difference is drawn on its own 0-based axis by :func:`slip_gap`. With
    ``zoom=True`` the returns axis shows the data's range instead and its label says
    that it does not start at 0.

    Parameters
    ----------
    slips, optimal, composed : array-like, shape (n,)
        Slip probabilities and the average returns at each.
    ax : Axes, optional
        Where to draw the returns (legend beside). Without it a new Figure has two
        panels, the returns and the gap (``ax.gap_ax``), and the legend below both.
    gap_ax : Axes, optional
        Where to draw the gap when ``ax`` is given (default: no gap panel).
    zoom : bool

    Returns
    -------
    Axes
        ``ax.lines[0]`` optimal, ``ax.lines[1]`` composed; ``ax.gap_ax`` the gap panel or None.
    """
    x = as_1d("slips", slips)
    opt, comp = as_1d("optimal", optimal), as_1d("composed", composed)
    if not (x.shape == opt.shape == comp.shape):
        raise PlottingError(f"slips, optimal and composed must have the same length, got {x.size}, {opt.size}, {comp.size}")
    own_figure = ax is None
    if own_figure:
        ax, gap_ax = new_figure((7.0, 3.1)).subplots(1, 2)
    for name, y in (("optimal", opt), ("composed", comp)):
        st = SERIES_STYLES[name]
        ax.plot(x, y, color=st.colour, linestyle=st.linestyle, marker=st.marker, markersize=3.5, label=name)
    ax.set_xlabel("slip probability")
    if zoom:
        _label_not_from_zero(ax, "average return")
    else:
        ax.set_ylabel("average return")
        ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    if own_figure:
        legend_below(ax.figure, ax)
    else:
        legend_beside(ax)
    ax.gap_ax = None if gap_ax is None else slip_gap(x, opt, comp, ax=gap_ax)  # type: ignore[attr-defined]
    return ax


def slip_gap(slips: Any, optimal: Any, composed: Any, *, ax: Axes | None = None) -> Axes:
    """The gap ``optimal − composed`` in average return per slip probability, on a 0-based axis.

    Parameters
    ----------
    slips, optimal, composed : array-like, shape (n,)

    Returns
    -------
    Axes
        ``ax.lines[0]`` holds the gap; its y axis starts at 0.
    """
    x = as_1d("slips", slips)
    gap = as_1d("optimal", optimal) - as_1d("composed", composed)
    if gap.shape != x.shape:
        raise PlottingError(f"slips, optimal and composed must have the same length, got {x.size} and {gap.size}")
    ax = new_axes(ax, (3.4, 2.8))
    ax.plot(x, gap, color=PALETTE["vermillion"], linestyle="-", marker="^", markersize=3.5)
    ax.set_xlabel("slip probability")
    ax.set_ylabel("optimal − composed return")
    ax.set_title("the gap, on its own axis from 0", fontsize=9)
    # the optimal policy is never worse; a negative gap is rounding, drawn on the 0 line
    top = max(float(gap.max()), 0.0)
    ax.set_ylim(0, top * 1.15 if top > 0 else 1e-3)
    ax.grid(alpha=0.3)
    return ax


# ----------------------------------------------------------------------------- scale
def _scale_series(row: Mapping[str, Any]) -> str:
    """The line a benchmark row belongs to: its function, and for EVFs its number of goals."""
    what = str(row["what"])
    if what == "solve_q":
        return what
    return f"{what}, G = S" if row.get("G") == row["S"] else f"{what}, G = {row.get('G')}"


def scale_costs(rows: Sequence[Mapping[str, Any]]) -> Figure:
    """Time and peak memory against the number of states, one line per function (log–log).

    Parameters
    ----------
    rows : sequence of mapping
        ``benchmarks/bench_scale.py --json`` rows: ``{"what", "S", "G", "seconds", "peak_mb"}``;
        rows with an ``"error"`` (a request that did not fit) are left out of the lines and
        listed on the figure instead.

    Returns
    -------
    Figure
        ``fig.axes[0]`` seconds, ``fig.axes[1]`` peak MB against S; ``fig.lines_data`` maps
        each line's name to its (S, seconds, peak_mb) arrays, sorted by S.
    """
    ok = [r for r in rows if "error" not in r]
    if not ok:
        raise PlottingError("no benchmark row without an error to plot")
    names: list[str] = []
    for r in ok:
        if _scale_series(r) not in names:
            names.append(_scale_series(r))
    styles = series_styles(names)
    fig = new_figure((8.4, 3.3))
    t_ax, m_ax = fig.subplots(1, 2)
    fig.lines_data = {}
    for name in names:
        pts = sorted((float(r["S"]), float(r["seconds"]), float(r["peak_mb"])) for r in ok if _scale_series(r) == name)
        S, sec, mb = (np.array(c) for c in zip(*pts))
        fig.lines_data[name] = (S, sec, mb)
        st = styles[name]
        for ax, y in ((t_ax, sec), (m_ax, mb)):
            ax.plot(S, y, color=st.colour, linestyle=st.linestyle, marker=st.marker, markersize=4, label=name)
    for ax, label in ((t_ax, "seconds"), (m_ax, "peak memory (MB)")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("states S (open n × n maps)")
        ax.set_ylabel(f"{label}, log scale")
        ax.grid(alpha=0.3, which="both")
    failed = [f"{r['what']} at S = {r['S']}: {r['error']}" for r in rows if "error" in r]
    if failed:
        fig.suptitle("did not fit: " + "; ".join(failed), fontsize=7)
    legend_below(fig, t_ax)
    return fig
