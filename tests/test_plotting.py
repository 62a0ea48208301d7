"""boolrl.plotting: the data each picture draws, checked against the exact planner."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.colors import to_hex
from matplotlib.container import ErrorbarContainer
from matplotlib.figure import Figure

import boolrl
from boolrl import plotting as P
from boolrl.world import DOWN, LEFT, RIGHT, STAY, UP

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def env():
    return boolrl.FourRooms()


@pytest.fixture(scope="module")
def base(env):
    return {name: boolrl.solve_evf(env, t) for name, t in zip("ABCDEF", boolrl.base_tasks(env.n_goals))}


def _save(tmp_path, name, fig):
    data = P.to_png(fig, dpi=80)
    assert data.startswith(PNG_MAGIC)
    (tmp_path / f"{name}.png").write_bytes(data)
    return data


def test_arrow_field_directions(env):
    pol = np.array([UP, RIGHT, DOWN, LEFT, STAY] * 21)[: env.n_states]
    x, y, u, v, stay = P.arrow_field(env, pol)
    cells = np.array(env.cells)
    assert np.array_equal(y, cells[:, 0]) and np.array_equal(x, cells[:, 1])
    # following the arrow from a cell must land on the cell the move aims at (rows grow down)
    for s in range(env.n_states):
        if pol[s] == STAY:
            assert stay[s] and np.isnan(u[s]) and np.isnan(v[s])
        else:
            dr, dc = {UP: (-1, 0), RIGHT: (0, 1), DOWN: (1, 0), LEFT: (0, -1)}[int(pol[s])]
            assert (v[s], u[s]) == (dr, dc) and not stay[s]


def test_arrow_field_rejects_bad_policy(env):
    with pytest.raises(P.PlottingError, match="shape"):
        P.arrow_field(env, np.zeros(3, dtype=int))
    with pytest.raises(P.PlottingError, match="0..4"):
        P.arrow_field(env, np.full(env.n_states, 7))


def test_value_map_draws_v_and_policy(env, base, tmp_path):
    evf = base["A"]
    vm = P.plot_value_map(env, evf, title="A", colorbar=True)
    grid = vm.grid
    # heat map: V* of the exact planner on free cells, NaN on walls
    v_star = boolrl.solve_q(env, boolrl.base_tasks(40)[0]).max(axis=1)
    free = env.free
    assert np.isnan(grid[~free]).all()
    rows, cols = np.array(env.cells).T
    np.testing.assert_allclose(grid[rows, cols], v_star, atol=1e-12)
    # arrows: the quiver's U, V are the arrow field of evf.policy()
    _, _, u, v, stay = P.arrow_field(env, evf.policy())
    assert vm.drawn.all()  # a task with reachable goals has a preference everywhere
    du, dv = vm.drawn_arrows()
    np.testing.assert_array_equal(du, u)
    np.testing.assert_array_equal(dv, v)
    # STAY dots exactly on the states whose greedy action is STAY, i.e. on desired goals
    sizes = vm.stays.get_sizes()
    assert np.array_equal(sizes > 0, stay)
    desired = boolrl.base_tasks(40)[0].bits
    assert np.array_equal(np.flatnonzero(stay), np.sort(env.model.goal_states[desired]))
    assert np.array_equal(vm.task, desired)
    _save(tmp_path, "value_map", vm.figure)


def test_value_map_of_one_goal(env, base):
    evf = base["B"]
    g = env.goals.index((9, 9))
    vm = P.plot_value_map(env, evf, goal=(9, 9))
    rows, cols = np.array(env.cells).T
    np.testing.assert_allclose(vm.grid[rows, cols], evf.values[:, g, :].max(axis=1))
    assert np.array_equal(vm.policy, evf.values[:, g, :].argmax(axis=1))
    with pytest.raises(P.PlottingError, match="not a goal"):
        P.plot_value_map(env, evf, goal=(2, 2))


def test_value_map_hides_arrows_where_all_actions_tie(env):
    empty = boolrl.solve_evf(env, boolrl.Task.empty(env.n_goals))
    vm = P.plot_value_map(env, empty)
    assert not vm.drawn.any()
    du, dv = vm.drawn_arrows()
    assert np.isnan(du).all() and np.isnan(dv).all() and (vm.stays.get_sizes() == 0).all()


def test_value_map_update_reuses_artists(env, base):
    vm = P.ValueMap(env)
    image, arrows = vm.image, vm.arrows
    before = vm.update(base["A"]).png()
    after = vm.update(base["B"]).png()
    assert vm.image is image and vm.arrows is arrows and len(vm.ax.images) == 1
    assert before != after
    assert np.array_equal(vm.policy, base["B"].policy())


def test_draw_map_categories(env, tmp_path):
    task = boolrl.base_tasks(40)[2]
    ax = P.draw_map(env, task, agent=(5, 3), labels=True, title="C")
    cat = np.asarray(ax.images[0].get_array())
    assert (cat[~env.free] == 0).all()
    for (r, c), d in zip(env.goals, task.bits):
        assert cat[r, c] == (3 if d else 2)
    assert (cat == 1).sum() == env.n_states - env.n_goals
    assert len(ax.texts) == env.n_goals
    _save(tmp_path, "map", ax.figure)
    with pytest.raises(boolrl.WorldError):
        P.draw_map(env, agent=(0, 0))


def test_figure1_panels(env, base, tmp_path):
    e = base
    composed = {r"$A \wedge \neg B$": e["A"] & ~e["B"], "A | F": e["A"] | e["F"]}
    fig = P.figure1(env, base, composed)
    assert isinstance(fig, Figure)
    maps = fig.value_maps
    assert len(maps) == 8
    assert maps[6].ax.get_title() == r"(g) $A \wedge \neg B$"
    # the composed panel shows the planner's answer for the composed task (Theorem 3)
    target = boolrl.base_tasks(40)[0] & ~boolrl.base_tasks(40)[1]
    rows, cols = np.array(env.cells).T
    np.testing.assert_allclose(maps[6].grid[rows, cols], boolrl.solve_q(env, target).max(axis=1), atol=1e-9)
    assert np.array_equal(maps[6].task, target.bits)
    _save(tmp_path, "figure1", fig)
    assert fig._repr_png_().startswith(PNG_MAGIC)  # shows itself in Jupyter without pyplot


def test_figure2_boxes(tmp_path):
    rng = np.random.default_rng(3)
    opt, comp = rng.uniform(0.6, 0.8, 50), rng.uniform(0.6, 0.8, 50)
    ax = P.figure2(opt, comp)
    assert len(ax.boxes["boxes"]) == 2
    medians = [line.get_ydata()[0] for line in ax.boxes["medians"]]
    np.testing.assert_allclose(medians, [np.median(opt), np.median(comp)])
    assert [t.get_text() for t in ax.get_xticklabels()] == ["optimal", "composed"]
    _save(tmp_path, "figure2", ax.figure)
    with pytest.raises(P.PlottingError, match="empty"):
        P.figure2([], comp)


def test_figure3_error_bars_are_mean_and_std(tmp_path):
    rng = np.random.default_rng(4)
    series = {name: rng.integers(0, 5000, size=(7, 12)) for name in ("D_best", "D_sampled", "D_worst", "MaxQInit")}
    fig = P.figure3(series)
    per_task, cumulative = fig.axes[:2]
    for ax, transform in ((per_task, lambda a: a), (cumulative, lambda a: np.cumsum(a, axis=1))):
        containers = [c for c in ax.containers if isinstance(c, ErrorbarContainer)]
        assert len(containers) == 4
        for cont, a in zip(containers, series.values()):
            a = transform(a.astype(float))
            line, _caps, (bars,) = cont.lines
            np.testing.assert_allclose(line.get_ydata(), a.mean(axis=0))
            segs = bars.get_segments()
            np.testing.assert_allclose([s[1, 1] - s[0, 1] for s in segs], 2 * a.std(axis=0))
            np.testing.assert_allclose([s[0, 0] for s in segs], np.arange(12))  # task 0 first
    _save(tmp_path, "figure3", fig)
    with pytest.raises(P.PlottingError, match="runs, tasks"):
        P.figure3({"x": np.zeros((2, 3, 4))})


def test_returns_vs_slip(tmp_path):
    ax = P.returns_vs_slip([0, 0.1, 0.2], [0.8, 0.7, 0.6], [0.8, 0.69, 0.57])
    np.testing.assert_allclose(ax.lines[0].get_ydata(), [0.8, 0.7, 0.6])
    np.testing.assert_allclose(ax.lines[1].get_ydata(), [0.8, 0.69, 0.57])
    # the gap panel draws optimal − composed
    np.testing.assert_allclose(ax.gap_ax.lines[0].get_ydata(), [0.0, 0.01, 0.03], atol=1e-12)
    np.testing.assert_allclose(ax.gap_ax.lines[0].get_xdata(), [0, 0.1, 0.2])
    _save(tmp_path, "slip", ax.figure)
    with pytest.raises(P.PlottingError, match="same length"):
        P.returns_vs_slip([0, 0.1], [1], [1])


def test_palette_is_okabe_ito():
    assert P.PALETTE["orange"] == "#E69F00" and P.PALETTE["blue"] == "#0072B2"
    assert P.VALUE_CMAP in ("viridis", "cividis")


def test_importing_boolrl_does_not_import_pyplot():
    import subprocess
    import sys

    code = "import sys, boolrl; assert 'matplotlib.pyplot' not in sys.modules and 'ipywidgets' not in sys.modules; " \
           "import boolrl.plotting; assert 'matplotlib.pyplot' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


# ----------------------------------------------------------------------------- EVF.task
def test_evf_task_is_the_task_solved(env, base):
    """EVF.task() reads Q̄(g, g, STAY) = r(g) off the EVF: base, composed and another map."""
    a, b, f = (boolrl.base_tasks(40)[i] for i in (0, 1, 5))
    for evf, task in ((base["A"], a), (base["A"] & ~base["B"], a & ~b), (base["A"] | base["F"], a | f),
                      (~base["B"], ~b)):
        assert evf.task() == task
    small = boolrl.FourRooms(layout="....\n.#..\n....", goals=[(2, 3), (0, 0), (1, 2)])
    task = boolrl.Task([1, 0, 1])
    assert boolrl.solve_evf(small, task).task() == task
    assert np.array_equal(boolrl.evf._goal_states(small.spec_key), small.model.goal_states)


# ----------------------------------------------------------------------------- readability
SERIES = ("D_best", "D_sampled", "D_worst", "MaxQInit", "MaxQInit on D_worst")


def _line_of(handle):
    """The Line2D that draws a legend entry's series (an errorbar's mean line)."""
    return handle.lines[0] if isinstance(handle, ErrorbarContainer) else handle


def _legend_styles(legend, source_ax):
    """(colour, linestyle, marker) of each legend entry, looked up on the axes that drew it."""
    handles, labels = source_ax.get_legend_handles_labels()
    by_label = dict(zip(labels, handles))
    texts = [t.get_text() for t in legend.get_texts()]
    assert sorted(texts) == sorted(labels)  # every series is in the legend, once
    lines = [_line_of(by_label[t]) for t in texts]
    # get_linestyle() reports every custom dash pattern as "--"; the pattern itself tells them apart
    return [(to_hex(ln.get_color()), str(ln._unscaled_dash_pattern), ln.get_marker()) for ln in lines]


def _assert_readable_legend(fig, legend, source_ax):
    """Pairwise distinct colour, line style and marker; the legend off every data area (Agg)."""
    styles = _legend_styles(legend, source_ax)
    for k in range(3):  # each of colour, line style, marker is distinct on its own
        assert len({s[k] for s in styles}) == len(styles), styles
    P.to_png(fig, dpi=80)
    renderer = fig.canvas.get_renderer()
    box = legend.get_window_extent(renderer)
    for ax in fig.axes:
        if ax.lines or ax.containers:
            assert not box.overlaps(ax.get_window_extent(renderer)), "the legend covers a data area"


def _visible_ticks(ax):
    lo, hi = sorted(ax.get_xlim())
    return [t for t in ax.get_xticks() if lo <= t <= hi]


def _series_data(n=5, tasks=12, seed=4):
    rng = np.random.default_rng(seed)
    return {name: rng.integers(0, 5000, size=(3, tasks)) for name in SERIES[:n]}


def test_figure3_legend_colours_and_axes():
    series = _series_data()
    fig = P.figure3(series, log=True)
    (legend,) = fig.legends  # one legend for both panels, below them
    _assert_readable_legend(fig, legend, fig.axes[0])
    assert [t.get_text() for t in legend.get_texts()] == [P.series_label(n) for n in SERIES]
    for ax in fig.axes[:2]:
        assert ax.get_legend() is None
        assert ax.get_ylim()[0] == 0  # samples and cumulative samples start at 0
        assert _visible_ticks(ax)[0] == 0  # tasks numbered from 0, as in the text
        xs = [c.lines[0].get_xdata()[0] for c in ax.containers]
        assert xs == [0] * len(series)


@pytest.mark.parametrize("draw", [P.samples_per_task, P.cumulative_samples])
@pytest.mark.parametrize("names", [SERIES[:4], ("from scratch", "few-shot"), ("a", "b", "c", "d", "e", "f", "g", "h")])
def test_sample_plots_legend_beside_and_from_zero(draw, names):
    rng = np.random.default_rng(1)
    ax = draw({n: rng.integers(1, 900, size=(2, 30)) for n in names})
    _assert_readable_legend(ax.figure, ax.get_legend(), ax)
    assert ax.get_ylim()[0] == 0 and _visible_ticks(ax)[0] == 0


def test_returns_vs_slip_axes_start_at_zero_or_say_so():
    slips, opt, comp = [0, 0.25, 0.5], [0.93, 0.89, 0.84], [0.93, 0.887, 0.833]
    ax = P.returns_vs_slip(slips, opt, comp)
    assert ax.get_ylim()[0] == 0 and ax.gap_ax.get_ylim()[0] == 0
    assert ax.gap_ax.get_ylim()[1] > max(np.subtract(opt, comp))  # the whole gap is in view
    (legend,) = ax.figure.legends
    _assert_readable_legend(ax.figure, legend, ax)
    zoomed = P.returns_vs_slip(slips, opt, comp, zoom=True)
    assert zoomed.get_ylim()[0] > 0.5 and "does not start at 0" in zoomed.get_ylabel()
    assert zoomed.gap_ax.get_ylim()[0] == 0
    # drawn into a given Axes (the slip slider): one panel, legend beside it
    from matplotlib.figure import Figure as MplFigure

    own = MplFigure(layout="constrained").add_subplot()
    one = P.returns_vs_slip(slips, opt, comp, ax=own)
    assert one is own and one.gap_ax is None and len(own.figure.axes) == 1
    _assert_readable_legend(own.figure, own.get_legend(), own)


def test_figure2_boxes_are_told_apart_and_axis_says_it_is_zoomed():
    rng = np.random.default_rng(3)
    ax = P.figure2(rng.uniform(0.6, 0.8, 20), rng.uniform(0.6, 0.8, 20))
    boxes = ax.boxes["boxes"]
    assert to_hex(boxes[0].get_facecolor()) != to_hex(boxes[1].get_facecolor())
    assert boxes[0].get_hatch() != boxes[1].get_hatch()
    assert ax.get_ylim()[0] > 0 and "does not start at 0" in ax.get_ylabel()


def test_series_styles_and_labels():
    styles = P.series_styles(SERIES)
    for k in ("colour", "linestyle", "marker"):
        assert len({getattr(s, k) for s in styles.values()}) == len(SERIES)
    assert styles["D_worst"] == P.SERIES_STYLES["D_worst"]  # the book's series keep their style
    # a fixed style already taken in this figure is not reused
    mixed = P.series_styles(["optimal", "D_sampled"])  # both are blue by default
    assert mixed["optimal"].colour != mixed["D_sampled"].colour
    with pytest.raises(P.PlottingError, match="at most 8"):
        P.series_styles([str(i) for i in range(9)])
    with pytest.raises(P.PlottingError, match="distinct"):
        P.series_styles(["a", "a"])
    assert P.series_label("D_best") == r"$\mathcal{D}_{best}$"
    assert P.series_label("MaxQInit on D_worst") == r"MaxQInit on $\mathcal{D}_{worst}$"
    assert P.series_label("few-shot") == "few-shot"


def _colorbars(fig):
    return [ax for ax in fig.axes if getattr(ax, "_colorbar", None) is not None]


def test_value_maps_have_colour_bars(env, base):
    vm = P.plot_value_map(env, base["A"])
    assert _colorbars(vm.figure) == [vm.colorbar.ax]
    assert vm.colorbar.mappable is vm.image and vm.colorbar.vmin == 0 and vm.colorbar.vmax == 1
    # panels drawn into given axes share one bar
    fig = Figure(layout="constrained")
    maps = [P.plot_value_map(env, base[n], ax=ax) for n, ax in zip("AB", fig.subplots(1, 2))]
    assert _colorbars(fig) == []
    bar = P.value_colorbar(maps)
    assert _colorbars(fig) == [bar.ax] and "V(s)" in bar.ax.get_ylabel()
    fig_goals = Figure(layout="constrained")
    slices = [P.plot_value_map(env, base["A"], goal=g, ax=ax) for g, ax in zip((0, 5), fig_goals.subplots(1, 2))]
    assert r"\bar{Q}(s,g,a)" in P.value_colorbar(slices).ax.get_ylabel()
    with pytest.raises(P.PlottingError, match="location"):
        P.value_colorbar(maps, location="inside")
    maps[1].image.set_clim(0, 2)
    with pytest.raises(P.PlottingError, match="colour ranges"):
        P.value_colorbar(maps)
    # Figure 1: one shared bar for all panels
    fig1 = P.figure1(env, base, {"A | F": base["A"] | base["F"]})
    (bar_ax,) = _colorbars(fig1)
    P.to_png(fig1, dpi=80)
    assert bar_ax.get_position().y1 < min(m.ax.get_position().y0 for m in fig1.value_maps)  # below them
    assert {m.image.get_clim() for m in fig1.value_maps} == {(0.0, 1.0)}


def test_figure1_arrows_readable_at_book_width(env, base):
    """Scaled to a 700 px page, each arrow is at least 9 px long with a shaft at least 1.5 px wide."""
    fig = P.figure1(env, base, {"A | F": base["A"] | base["F"]})
    P.to_png(fig, dpi=100)
    scale = 700 / (fig.get_figwidth() * fig.dpi)  # the page shrinks wider figures, never widens
    vm = fig.value_maps[0]
    panel_px = vm.ax.get_window_extent().width * min(scale, 1.0)
    cell_px = panel_px / env.free.shape[1]
    assert cell_px / vm.arrows.scale >= 9  # scale_units="xy": an arrow is 1/scale cells long
    assert vm.arrows.width * panel_px >= 1.5  # width is a fraction of the axes width


def test_scale_costs_plots_each_function_against_states_and_lists_failures(tmp_path):
    rows = [{"what": "solve_q", "n": 20, "S": 400, "G": 40, "seconds": 0.05, "peak_mb": 120.0},
            {"what": "solve_q", "n": 10, "S": 100, "G": 40, "seconds": 0.01, "peak_mb": 100.0},
            {"what": "solve_evf", "n": 10, "S": 100, "G": 40, "seconds": 0.2, "peak_mb": 150.0},
            {"what": "solve_evf", "n": 10, "S": 100, "G": 100, "seconds": 0.5, "peak_mb": 200.0},
            {"what": "solve_evf", "n": 80, "S": 6400, "error": "MemoryError"}]
    fig = P.scale_costs(rows)
    assert list(fig.lines_data) == ["solve_q", "solve_evf, G = 40", "solve_evf, G = S"]
    S, sec, mb = fig.lines_data["solve_q"]
    np.testing.assert_allclose(S, [100, 400])  # sorted by S
    np.testing.assert_allclose(sec, [0.01, 0.05])
    np.testing.assert_allclose(fig.axes[1].lines[0].get_ydata(), [100.0, 120.0])
    assert all(ax.get_xscale() == "log" and ax.get_yscale() == "log" for ax in fig.axes[:2])
    assert "solve_evf at S = 6400: MemoryError" in fig._suptitle.get_text()
    _save(tmp_path, "scale", fig)
    with pytest.raises(P.PlottingError, match="no benchmark row"):
        P.scale_costs([rows[-1]])
