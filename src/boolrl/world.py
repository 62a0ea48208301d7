"""The Four Rooms world with 40 goals and slips (paper §4), and its exact tabular model.

Two views of the same dynamics live here, side by side:

* :class:`FourRooms` — a :class:`gymnasium.Env` that samples transitions, for agents;
* :class:`TabularModel` — the arrays ``P[s, a, s']``, ``terminal[s, a]`` and the goal
  states, for the exact planner and the fast learners.

Both are built from one geometry function (:func:`_move`), and ``tests/test_world.py``
samples the simulator and checks the frequencies against ``P``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .tasks import Task, as_bits

__all__ = [
    "FOUR_ROOMS",
    "FOUR_ROOMS_GOALS",
    "ACTIONS",
    "UP",
    "RIGHT",
    "DOWN",
    "LEFT",
    "STAY",
    "FourRooms",
    "TabularModel",
    "WorldError",
    "WorldSpec",
    "parse_layout",
    "four_rooms_goals",
]

#: The 13×13 Four Rooms map of Sutton, Precup & Singh (1999); ``#`` wall, ``.`` free.
FOUR_ROOMS = """\
#############
#.....#.....#
#...........#
#.....#.....#
#.....#.....#
#.....#.....#
##.####.....#
#.....####.##
#.....#.....#
#.....#.....#
#...........#
#.....#.....#
#############"""

UP, RIGHT, DOWN, LEFT, STAY = 0, 1, 2, 3, 4
ACTIONS = ("UP", "RIGHT", "DOWN", "LEFT", "STAY")
#: (row, col) offsets of the four moves, indexed by action.
_OFFSETS = ((-1, 0), (0, 1), (1, 0), (0, -1))
_N_MOVES = 4


class WorldError(ValueError):
    """A map, goal list, parameter or action is not valid for the world."""


def parse_layout(layout: str) -> np.ndarray:
    """Parse an ASCII map into a bool array ``free[row, col]``.

    ``#`` is a wall and ``.`` a free cell; rows run top to bottom. Leading and trailing
    blank lines are ignored. A ragged map, an unknown character or a map with no free
    cell raises :class:`WorldError`. Cells outside the map count as walls, so an open
    border is allowed.
    """
    if not isinstance(layout, str):
        raise WorldError(f"layout must be a string, got {type(layout).__name__}")
    rows = layout.strip("\n").split("\n")
    if not rows or rows == [""]:
        raise WorldError("layout is empty")
    width = len(rows[0])
    for r, row in enumerate(rows):
        if len(row) != width:
            raise WorldError(f"layout is ragged: row {r} has {len(row)} characters, row 0 has {width}")
        for c, ch in enumerate(row):
            if ch not in "#.":
                raise WorldError(f"layout has unknown character {ch!r} at row {r}, column {c} (use '#' or '.')")
    free = np.array([[ch == "." for ch in row] for row in rows], dtype=bool)
    if not free.any():
        raise WorldError("layout has no free cell")
    return free


def four_rooms_goals(free: np.ndarray) -> tuple[tuple[int, int], ...]:
    """The paper's 40 goals "along the sides of the walls and at the center of rooms".

    Our reading (the paper does not print its layout): every free cell next to an
    *interior* wall (up, down, left or right; the four hallways are among them), the four
    room centres and the four corners, in row-major order. Only meaningful for the
    Four Rooms map.
    """
    h, w = free.shape

    def interior_wall(r: int, c: int) -> bool:
        return 0 < r < h - 1 and 0 < c < w - 1 and not free[r, c]

    cells = {
        (r, c)
        for r in range(h)
        for c in range(w)
        if free[r, c] and any(interior_wall(r + dr, c + dc) for dr, dc in _OFFSETS)
    }
    cells |= {(3, 3), (3, 9), (9, 3), (9, 9), (1, 1), (1, 11), (11, 1), (11, 11)}
    return tuple(sorted(cells))


#: The 40 goals of the Four Rooms world, row-major.
FOUR_ROOMS_GOALS = four_rooms_goals(parse_layout(FOUR_ROOMS))


def _move(free: np.ndarray, cell: tuple[int, int], direction: int) -> tuple[int, int]:
    """The cell reached from ``cell`` by moving in ``direction``; a wall leaves it in place."""
    r, c = cell[0] + _OFFSETS[direction][0], cell[1] + _OFFSETS[direction][1]
    if 0 <= r < free.shape[0] and 0 <= c < free.shape[1] and free[r, c]:
        return (r, c)
    return cell


def _check_probability(name: str, value: float, *, open_low: bool, open_high: bool) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise WorldError(f"{name} must be a number, got {value!r}") from None
    low_ok = x > 0 if open_low else x >= 0
    high_ok = x < 1 if open_high else x <= 1
    if not (np.isfinite(x) and low_ok and high_ok):
        interval = ("(" if open_low else "[") + "0, 1" + (")" if open_high else "]")
        raise WorldError(f"{name} must be in {interval}, got {value!r}")
    return x


@dataclass(frozen=True)
class WorldSpec:
    """What makes two worlds the same MDP family: map, goals, slips and discount.

    Value functions may only be combined when their specs are equal.
    """

    layout: str
    goals: tuple[tuple[int, int], ...]
    slip_prob: float
    gamma: float


@dataclass(frozen=True, eq=False)
class TabularModel:
    """The world's dynamics as arrays (read-only).

    Attributes
    ----------
    P : ndarray, shape (S, A, S)
        ``P[s, a, s']`` is the probability that action ``a`` in state ``s`` leads to ``s'``.
    terminal : ndarray of bool, shape (S, A)
        True where the transition ends the episode: STAY on a goal cell.
    goal_states : ndarray of int, shape (G,)
        The state index of each goal, in goal order.
    goal_of_state : ndarray of int, shape (S,)
        The goal index of each state, or -1 if it is not a goal.
    gamma : float
        Discount factor.
    """

    P: np.ndarray
    terminal: np.ndarray
    goal_states: np.ndarray
    goal_of_state: np.ndarray
    gamma: float

    @property
    def n_states(self) -> int:
        return self.P.shape[0]

    @property
    def n_actions(self) -> int:
        return self.P.shape[1]

    @property
    def n_goals(self) -> int:
        return self.goal_states.shape[0]

    def reward(self, task: Any) -> np.ndarray:
        """``r(s, a)`` of a task, shape (S, A): 1 for STAY on a desired goal, else 0."""
        bits = as_bits(task, self.n_goals)
        r = np.zeros((self.n_states, self.n_actions))
        r[self.goal_states[bits], STAY] = 1.0
        return r

    def successors(self) -> tuple[np.ndarray, np.ndarray]:
        """The successors of every ``(s, a)`` and their cumulative probabilities (computed once).

        Returns
        -------
        succ : ndarray of int, shape (S, A, K)
            ``succ[s, a, k]`` is the k-th state reachable from ``(s, a)`` (K = the largest
            number of successors; padded with the last real successor). Read-only.
        cum : ndarray of float, shape (S, A, K)
            Cumulative probabilities; the last real entry and the padding are exactly 1.0.
            The successor drawn with a uniform ``u`` is ``succ[s, a, #(cum[s, a] <= u)]``.
        """
        return self._successor_table

    @cached_property
    def _successor_table(self) -> tuple[np.ndarray, np.ndarray]:
        positive = self.P > 0
        S, A, _ = self.P.shape
        K = int(positive.sum(axis=2).max())
        succ = np.zeros((S, A, K), dtype=np.int64)
        cum = np.ones((S, A, K))
        for s in range(S):
            for a in range(A):
                nxt = np.flatnonzero(positive[s, a])
                c = np.cumsum(self.P[s, a, nxt])
                c[-1] = 1.0  # rounding must never leave u in [c[-1], 1) without a successor
                succ[s, a, : nxt.size], succ[s, a, nxt.size:] = nxt, nxt[-1]
                cum[s, a, : nxt.size] = c
        for arr in (succ, cum):
            arr.setflags(write=False)
        return succ, cum

    def sample_next(self, s: Any, a: Any, u: Any) -> np.ndarray:
        """Successor states for arrays of states, actions and uniforms in [0, 1) (all one shape).

        The inverse-CDF draw of :meth:`successors`: the same ``u`` always gives the same state.
        """
        succ, cum = self.successors()
        s, a, u = np.asarray(s), np.asarray(a), np.asarray(u)
        k = (cum[s, a] <= u[..., None]).sum(axis=-1)
        return succ[s, a, k]


class FourRooms(gym.Env):
    """Four Rooms with goals and slips, after Sutton, Precup & Singh (1999) and the paper §4.

    ## Description
    The agent walks a grid of rooms joined by hallways. Some free cells are *goals*; a
    task says which goals are desirable. The agent ends the episode by choosing STAY on
    a goal, and is paid 1 if the task desires that goal and 0 otherwise.

    The default map is the 13×13 Four Rooms (104 free cells, hallways at (2, 6),
    (6, 2), (7, 10) and (10, 6)) with 40 goals: the 32 free cells next to an interior
    wall, the four room centres and the four corners (see :func:`four_rooms_goals`).

    ## Action Space
    ``Discrete(5)``: 0 UP, 1 RIGHT, 2 DOWN, 3 LEFT, 4 STAY.

    ## Observation Space
    ``Discrete(S)``: the index of the agent's cell in :attr:`cells` (row-major order of
    the free cells).

    ## Starting State
    Uniform over the free cells, or the cell given as ``reset(options={"start": (row, col)})``.

    ## Transition Dynamics
    With probability ``1 - slip_prob`` a move goes where it was meant to; with
    probability ``slip_prob`` it goes in one of the other three move directions, chosen
    uniformly. Moving into a wall (or off the map) leaves the agent in place. STAY never
    slips: it keeps the agent in place, and on a goal cell it ends the episode.

    ## Rewards
    1 for STAY on a goal the task desires (``r_MAX = 1``), 0 for every other transition.

    ## Episode End
    Terminated when the agent chooses STAY on a goal cell (desired or not). Truncated
    after ``max_steps`` steps.

    ## Arguments
    * ``task`` — a :class:`~boolrl.Task`, a bool vector over the goals, or ``None``
      (no goal desired). Default ``None``.
    * ``slip_prob`` — in [0, 1]; default 0 (deterministic).
    * ``gamma`` — discount factor in (0, 1); default 0.95. The environment does not
      discount; planners and learners read it from here.
    * ``max_steps`` — truncation horizon; default 100 (the longest shortest path to a
      goal on the default map is 10 moves).
    * ``layout`` — an ASCII map (``#`` wall, ``.`` free); default :data:`FOUR_ROOMS`.
    * ``goals`` — sequence of ``(row, col)`` free cells; default the 40 goals on the
      default map, and every free cell on any other map.
    * ``render_mode`` — ``None``, ``"ansi"`` (text) or ``"rgb_array"``.
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}

    def __init__(
        self,
        task: Task | Sequence[bool] | np.ndarray | None = None,
        slip_prob: float = 0.0,
        gamma: float = 0.95,
        max_steps: int = 100,
        layout: str = FOUR_ROOMS,
        goals: Sequence[tuple[int, int]] | None = None,
        render_mode: str | None = None,
    ):
        self._free = parse_layout(layout)
        self.layout = "\n".join("".join("." if f else "#" for f in row) for row in self._free)
        h, w = self._free.shape
        self.cells: tuple[tuple[int, int], ...] = tuple(
            (r, c) for r in range(h) for c in range(w) if self._free[r, c]
        )
        self._index = {cell: i for i, cell in enumerate(self.cells)}

        if goals is None:
            goals = FOUR_ROOMS_GOALS if self.layout == FOUR_ROOMS else self.cells
        self.goals: tuple[tuple[int, int], ...] = self._check_goals(goals)

        self.slip_prob = _check_probability("slip_prob", slip_prob, open_low=False, open_high=False)
        self.gamma = _check_probability("gamma", gamma, open_low=True, open_high=True)
        if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
            raise WorldError(f"max_steps must be a positive integer, got {max_steps!r}")
        self.max_steps = int(max_steps)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise WorldError(f"render_mode must be None, 'ansi' or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode

        self.task = task  # validated by the property setter
        self.observation_space = spaces.Discrete(len(self.cells))
        self.action_space = spaces.Discrete(len(ACTIONS))
        self._state: int | None = None
        self._steps = 0

    # validation ---------------------------------------------------------------------
    def _check_goals(self, goals: Sequence[tuple[int, int]]) -> tuple[tuple[int, int], ...]:
        out: list[tuple[int, int]] = []
        for g in goals:
            try:
                cell = (int(g[0]), int(g[1]))
                if len(g) != 2:
                    raise TypeError
            except (TypeError, ValueError, IndexError):
                raise WorldError(f"a goal must be a (row, col) pair, got {g!r}") from None
            if cell not in self._index:
                raise WorldError(f"goal {cell} is not a free cell of the map")
            if cell in out:
                raise WorldError(f"goal {cell} is listed twice")
            out.append(cell)
        if not out:
            raise WorldError("the world needs at least one goal")
        return tuple(out)

    @property
    def task(self) -> Task:
        """The current task (a :class:`Task`); assign a Task, a bool vector or ``None``."""
        return self._task

    @task.setter
    def task(self, value: Task | Sequence[bool] | np.ndarray | None) -> None:
        self._task = Task(as_bits(value, len(self.goals)))
        self._reward_bits = self._task.bits

    # model --------------------------------------------------------------------------
    @property
    def spec_key(self) -> WorldSpec:
        """The MDP family this world belongs to (map, goals, slips, γ)."""
        return WorldSpec(self.layout, self.goals, self.slip_prob, self.gamma)

    @cached_property
    def model(self) -> TabularModel:
        """The exact tabular model of the dynamics (built once per world)."""
        S, A = len(self.cells), len(ACTIONS)
        P = np.zeros((S, A, S))
        slip_each = self.slip_prob / (_N_MOVES - 1)
        for s, cell in enumerate(self.cells):
            for a in range(_N_MOVES):
                for d in range(_N_MOVES):
                    p = 1.0 - self.slip_prob if d == a else slip_each
                    P[s, a, self._index[_move(self._free, cell, d)]] += p
            P[s, STAY, s] = 1.0
        goal_states = np.array([self._index[g] for g in self.goals], dtype=np.int64)
        goal_of_state = np.full(S, -1, dtype=np.int64)
        goal_of_state[goal_states] = np.arange(len(self.goals))
        terminal = np.zeros((S, A), dtype=bool)
        terminal[goal_states, STAY] = True
        for arr in (P, goal_states, goal_of_state, terminal):
            arr.setflags(write=False)
        return TabularModel(P, terminal, goal_states, goal_of_state, self.gamma)

    @property
    def n_states(self) -> int:
        return len(self.cells)

    @property
    def n_goals(self) -> int:
        return len(self.goals)

    @property
    def free(self) -> np.ndarray:
        """Bool array ``free[row, col]`` of the map (a copy)."""
        return self._free.copy()

    def state_of(self, cell: tuple[int, int]) -> int:
        """The state index of a free cell; a wall or off-map cell raises :class:`WorldError`."""
        try:
            key = (int(cell[0]), int(cell[1]))
        except (TypeError, ValueError, IndexError):
            raise WorldError(f"a cell must be a (row, col) pair, got {cell!r}") from None
        if key not in self._index:
            raise WorldError(f"cell {key} is a wall or outside the map")
        return self._index[key]

    # gymnasium API ------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        start = (options or {}).get("start")
        if start is None:
            self._state = int(self.np_random.integers(len(self.cells)))
        else:
            self._state = self.state_of(start)
        self._steps = 0
        return self._state, {"cell": self.cells[self._state]}

    def step(self, action: int):
        if self._state is None:
            raise WorldError("call reset() before step()")
        if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)) or not (
            0 <= int(action) < len(ACTIONS)
        ):
            raise WorldError(f"action must be an integer in 0..{len(ACTIONS) - 1}, got {action!r}")
        action = int(action)
        cell = self.cells[self._state]
        reward, terminated = 0.0, False
        if action == STAY:
            g = self.model.goal_of_state[self._state]
            if g >= 0:
                terminated = True
                reward = 1.0 if self._reward_bits[g] else 0.0
        else:
            direction = action
            if self.slip_prob > 0 and self.np_random.random() < self.slip_prob:
                others = [d for d in range(_N_MOVES) if d != action]
                direction = others[int(self.np_random.integers(len(others)))]
            self._state = self._index[_move(self._free, cell, direction)]
        self._steps += 1
        truncated = not terminated and self._steps >= self.max_steps
        return self._state, reward, terminated, truncated, {"cell": self.cells[self._state]}

    def render(self):
        if self.render_mode == "ansi":
            return self._render_text()
        if self.render_mode == "rgb_array":
            return self._render_rgb()
        return None

    def _render_text(self) -> str:
        """``#`` wall, ``.`` free, ``o`` goal, ``G`` desired goal, ``A`` agent."""
        grid = [["." if f else "#" for f in row] for row in self._free]
        for g, desired in zip(self.goals, self._reward_bits):
            grid[g[0]][g[1]] = "G" if desired else "o"
        if self._state is not None:
            r, c = self.cells[self._state]
            grid[r][c] = "A"
        return "\n".join("".join(row) for row in grid) + "\n"

    def _render_rgb(self, cell_px: int = 16) -> np.ndarray:
        colours = {
            "#": (60, 60, 60),
            ".": (245, 245, 245),
            "o": (200, 200, 200),
            "G": (0, 114, 178),  # colour-blind safe blue (Okabe–Ito)
            "A": (230, 159, 0),  # Okabe–Ito orange
        }
        rows = self._render_text().splitlines()
        img = np.array([[colours[ch] for ch in row] for row in rows], dtype=np.uint8)
        return np.kron(img, np.ones((cell_px, cell_px, 1), dtype=np.uint8))
