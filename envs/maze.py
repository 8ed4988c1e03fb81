"""The continuous maze of the paper (Fig. 1a, 2): reach the goal past 1, 2 or 3 lines of barriers."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from .base import ModelEnv
from .batched import KernelModel

__all__ = ["ContinuousMazeEnv", "ContinuousMazeModel"]

GRID = 10  # cells per side of the unit square
CELL = 1.0 / GRID
START_CELL = (0, 0)  # (column, row), row 0 at the bottom


def goal_cell(lines: int) -> tuple[int, int]:
    """The goal: the top cell on the side opposite the top line's gap (top-left without barriers).

    Line k's gap is at the right for even k, so the goal is at the left after an odd number of lines
    and at the right after an even one: the way from the start passes every gap and then crosses
    the maze once more, one traverse per line plus one.
    """
    return (GRID - 1, GRID - 1) if lines > 0 and lines % 2 == 0 else (0, GRID - 1)


# Rows of the barrier lines for each number of lines. Line k spans 8 of the 10 cells and
# leaves a 2-cell gap at the right (k even) or at the left (k odd); with the goal on the side
# opposite the top gap (goal_cell), each line adds a traverse to the way from start to goal.
BARRIER_ROWS = {0: (), 1: (5,), 2: (3, 6), 3: (2, 5, 8)}
GAP = 2
STEP_SIZE = 0.2  # the longest move per step (v1; v0 had 0.1: see the version history)


def barrier_cells(lines: int) -> list[tuple[int, int]]:
    """The grey obstacle cells ``(column, row)`` of the maze with ``lines`` lines of barriers."""
    cells: list[tuple[int, int]] = []
    for k, row in enumerate(BARRIER_ROWS[lines]):
        columns = range(GRID - GAP) if k % 2 == 0 else range(GAP, GRID)
        cells.extend((column, row) for column in columns)
    return cells


def _cell_box(cell: tuple[int, int]) -> tuple[float, float, float, float]:
    column, row = cell
    # k / GRID, not k * CELL: the boundaries are then the floats the planner's fine cells use (3 * 0.1 != 0.3)
    return (column / GRID, row / GRID, (column + 1) / GRID, (row + 1) / GRID)


def barrier_boxes(lines: int) -> list[tuple[float, float, float, float]]:
    """Each line of barriers as one closed box ``(x_min, y_min, x_max, y_max)``."""
    boxes = []
    for k, row in enumerate(BARRIER_ROWS[lines]):
        x_min, x_max = (0.0, (GRID - GAP) / GRID) if k % 2 == 0 else (GAP / GRID, 1.0)
        boxes.append((x_min, row / GRID, x_max, (row + 1) / GRID))
    return boxes


def segment_meets_box(x0, y0, x1, y1, box, m):
    """Whether the segment from ``(x0, y0)`` to ``(x1, y1)`` touches the closed box (exact).

    Separating-axis test: a segment and a box are disjoint exactly when their projections
    on the x axis, the y axis or the segment's normal do not overlap. Only products, sums
    and comparisons: no division, no tunnelling however long the step, any batch shape.
    """
    bx0, by0, bx1, by1 = box
    overlap = (
        (m.minimum(x0, x1) <= bx1)
        & (m.maximum(x0, x1) >= bx0)
        & (m.minimum(y0, y1) <= by1)
        & (m.maximum(y0, y1) >= by0)
    )
    # the segment lies on {c : f(c) = 0} with f(c) = dx (c_y - y0) - dy (c_x - x0)
    dx = x1 - x0
    dy = y1 - y0
    fx0 = dy * (x0 - bx0)
    fx1 = dy * (x0 - bx1)
    fy0 = dx * (by0 - y0)
    fy1 = dx * (by1 - y0)
    f_min = m.minimum(fx0, fx1) + m.minimum(fy0, fy1)
    f_max = m.maximum(fx0, fx1) + m.maximum(fy0, fy1)
    return overlap & (f_min <= 0.0) & (f_max >= 0.0)


OBSTACLE_READINGS = ("block", "pass")


def _check_maze_args(lines, step_size, goal_reward, jam_reward, obstacles):
    if isinstance(lines, bool) or not isinstance(lines, (int, np.integer)) or lines not in BARRIER_ROWS:
        raise ValueError(f"lines (of barriers) must be an integer in 0..3, got {lines!r}")
    if not (np.isfinite(step_size) and 0.0 < step_size <= 1.0):
        raise ValueError(f"step_size must be in (0, 1] (the maze is the unit square), got {step_size!r}")
    for name, value in (("goal_reward", goal_reward), ("jam_reward", jam_reward)):
        if not np.isfinite(value):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
    if obstacles not in OBSTACLE_READINGS:
        raise ValueError(
            f"obstacles must be one of {OBSTACLE_READINGS} (barriers block, or can be crossed "
            f"at the jam penalty), got {obstacles!r}"
        )


class ContinuousMazeModel(KernelModel):
    """Batched model of :class:`ContinuousMazeEnv` (same arguments).

    State ``(x, y)``, float64, the agent's position in the unit square (it is also the
    observation). :meth:`sample_states` draws positions uniformly over the area the agent can
    be in: a cell chosen uniformly among the cells that are not the goal (terminal) and, when
    barriers block, not an obstacle, then a point uniformly inside it.
    """

    def __init__(
        self,
        lines: int = 1,
        step_size: float = STEP_SIZE,
        goal_reward: float = 100.0,
        jam_reward: float = -2.0,
        obstacles: str = "block",
    ):
        _check_maze_args(lines, step_size, goal_reward, jam_reward, obstacles)
        super().__init__(
            observation_space=spaces.Box(0.0, 1.0, (2,), np.float32),
            action_space=spaces.Box(-1.0, 1.0, (2,), np.float32),
            state_dim=2,
        )
        self.lines = int(lines)
        self.step_size = float(step_size)
        self.goal_reward = float(goal_reward)
        self.jam_reward = float(jam_reward)
        self.obstacles = obstacles
        self.grid = GRID
        self.boxes = barrier_boxes(self.lines)
        self.goal_cell = goal_cell(self.lines)
        self.goal_box = _cell_box(self.goal_cell)
        self.goal = ((self.goal_cell[0] + 0.5) * CELL, (self.goal_cell[1] + 0.5) * CELL)
        self.start_box = _cell_box(START_CELL)
        self.start_centre = ((START_CELL[0] + 0.5) * CELL, (START_CELL[1] + 0.5) * CELL)
        excluded = {self.goal_cell} | (set(barrier_cells(self.lines)) if obstacles == "block" else set())
        self.free_cells = np.array(
            [(c, r) for r in range(GRID) for c in range(GRID) if (c, r) not in excluded], dtype=np.float64
        )

    def transition(self, s, a, m, rng):
        x, y = s[0], s[1]
        ax = m.clip(a[0], -1.0, 1.0)
        ay = m.clip(a[1], -1.0, 1.0)
        # move by at most one step size, in any direction
        scale = self.step_size / m.maximum(1.0, m.sqrt(ax * ax + ay * ay))
        nx = x + scale * ax
        ny = y + scale * ay
        # the walls always block: a move whose end leaves the square is a jam, the agent stays
        wall = (nx < 0.0) | (nx > 1.0) | (ny < 0.0) | (ny > 1.0)
        barrier = wall & False
        for box in self.boxes:
            barrier = barrier | segment_meets_box(x, y, nx, ny, box, m)
        # obstacles="block": touching a barrier is a jam and the agent stays where it was;
        # obstacles="pass": the agent moves through, and pays the jam reward for it
        stay = wall | barrier if self.obstacles == "block" else wall
        jam = wall | barrier
        nx = m.where(stay, x, nx)
        ny = m.where(stay, y, ny)
        gx0, gy0, gx1, gy1 = self.goal_box
        at_goal = (nx >= gx0) & (nx <= gx1) & (ny >= gy0) & (ny <= gy1) & m.logical_not(stay)
        distance = m.hypot(nx - self.goal[0], ny - self.goal[1])
        # reaching the goal wins over the jam of crossing a barrier on the way (obstacles="pass")
        reward = m.where(at_goal, self.goal_reward, m.where(jam, self.jam_reward, -distance))
        return (nx, ny), reward, at_goal, (jam, at_goal)

    def observation(self, s, m):
        return (s[0], s[1])

    def sample_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        cells = self.free_cells[rng.integers(len(self.free_cells), size=n)]
        return (cells + rng.random((n, 2))) * CELL

    def states_from_observations(self, obs: np.ndarray) -> np.ndarray:
        return np.asarray(obs, dtype=np.float64).reshape(-1, 2).copy()

    def free_mask(self, states: np.ndarray) -> np.ndarray:
        """Whether each position ``(n, 2)`` is one the agent can be in (strictly inside a free cell, not the goal)."""
        states = np.asarray(states, dtype=np.float64).reshape(-1, 2)
        free = np.zeros(len(states), dtype=bool)
        for column, row in self.free_cells:
            x0, y0, x1, y1 = _cell_box((int(column), int(row)))
            free |= (states[:, 0] > x0) & (states[:, 0] < x1) & (states[:, 1] > y0) & (states[:, 1] < y1)
        return free


class ContinuousMazeEnv(ModelEnv):
    """
    .. rubric:: Description

    The continuous maze of "Deep Reinforcement Learning with Adaptive Combined Critics"
    (Fig. 1a, 2). The maze is the closed unit square, walled at its edge and divided into
    10 x 10 cells. Grey obstacle cells form 1, 2 or 3 horizontal lines of barriers; each
    line spans 8 cells and leaves a gap of 2 cells, alternately at the right and at the
    left. The *start* is the bottom-left cell; the *goal* (yellow) is the top cell on the
    side opposite the top line's gap (top-left for 1 and 3 lines, top-right for 2), so the
    way from the start passes every gap and then crosses the maze once more: every extra
    line adds a traverse. The agent moves in any direction by at most one step size (0.2,
    two cells) per step. Since the reward pulls it straight towards the goal, the barriers
    are traps: the agent must first move away from the goal.

    ::

        lines=1:  G . . . . . . . . .    lines=2:  . . . . . . . . . G    lines=3:  G . . . . . . . . .
                  . . . . . . . . . .              . . . . . . . . . .              # # # # # # # # . .
                  . . . . . . . . . .              . . . . . . . . . .              . . . . . . . . . .
                  . . . . . . . . . .              . . # # # # # # # #              . . . . . . . . . .
                  # # # # # # # # . .              . . . . . . . . . .              . . # # # # # # # #
                  . . . . . . . . . .              . . . . . . . . . .              . . . . . . . . . .
                  . . . . . . . . . .              # # # # # # # # . .              . . . . . . . . . .
                  . . . . . . . . . .              . . . . . . . . . .              # # # # # # # # . .
                  . . . . . . . . . .              . . . . . . . . . .              . . . . . . . . . .
                  S . . . . . . . . .              S . . . . . . . . .              S . . . . . . . . .

    Under Table 1's discount (0.9), reaching the goal is clearly the optimum in all three
    mazes: ``sb3_ad3.envs.maze_optimum`` (value iteration on the exact model) gives V*(start)
    of about 36, 23 and 13, against about -4 to -6 for the best policy that never reaches the
    goal, and optimal paths of 10, 13 and 17 steps (``docs/environments.md``).

    .. rubric:: Action Space

    The action is a ``ndarray`` with shape ``(2,)``: the desired move, in step sizes. It is
    clipped to ``[-1, 1]``; a move longer than one step size (norm above 1) is scaled down to
    one step size.

    ===  ============  ===  ===
    Num  Action        Min  Max
    ===  ============  ===  ===
    0    move along x  -1   1
    1    move along y  -1   1
    ===  ============  ===  ===

    .. rubric:: Observation Space

    The observation is a ``ndarray`` with shape ``(2,)``, the agent's position (the goal and
    the barriers never move, so it is Markov):

    ===  ===========  ===  ===
    Num  Observation  Min  Max
    ===  ===========  ===  ===
    0    x            0    1
    1    y            0    1
    ===  ===========  ===  ===

    .. rubric:: Rewards

    - a *jam*, a move whose end leaves the square or whose segment touches an obstacle
      cell (the whole segment is checked, so a long step cannot tunnel through a barrier):
      ``jam_reward`` (default -2, below any distance reward). The walls always stop the agent
      where it was; the barriers stop it too with ``obstacles="block"`` (the default), and let
      it through with ``obstacles="pass"`` (the paper's remark that the agent "may travel
      through the obstacles ... if no effective guide is provided": crossing costs the jam
      reward, the agent moves);
    - reaching the goal cell (the end of the move in it): ``goal_reward`` (default +100), and the
      episode terminates; with ``obstacles="pass"`` it wins over the jam of a move that crosses
      a barrier into the goal (``info`` then has ``jam`` and ``is_success`` both true);
    - otherwise: minus the Euclidean distance from the agent to the goal cell's centre
      (between 0 and about -1.35).

    .. rubric:: Starting State

    A position uniformly random in the start cell ``[0, 0.1] x [0, 0.1]``.

    .. rubric:: Episode End

    1. Termination: the agent reaches the goal cell.
    2. Truncation (added by ``gym.make``): 500 steps, Table 1's Max_EPS for training;
       evaluation uses Runout = 100 steps (``sb3_ad3.envs.make_eval_env``).

    .. rubric:: Arguments

    >>> import gymnasium as gym, sb3_ad3
    >>> env = gym.make("AD3/Maze3-v1", render_mode="rgb_array", obstacles="pass")

    - ``lines``: number of lines of barriers, 0 to 3 (``AD3/Maze1-v1`` ... ``AD3/Maze3-v1``;
      0, an open square, is a sanity check). Default 1.
    - ``step_size``: the longest move per step, in (0, 1]. Default 0.2 (two cells).
    - ``goal_reward``, ``jam_reward``: the rewards above (defaults 100 and -2).
    - ``obstacles``: ``"block"`` (default) or ``"pass"``, the two readings of the barriers above.
    - ``render_mode``: ``"rgb_array"`` or ``"human"``.

    ``info`` holds ``jam`` (the move was blocked, or crossed a barrier) and ``is_success`` (the goal
    was reached). ``env.unwrapped.batched_model()`` is the vectorised model (UAD3, UDDPG); its
    ``sample_states`` draws positions uniformly over the cells the agent can be in (the goal
    excluded; the barrier cells too when they block).

    .. rubric:: Version History

    * v1: step size 0.2 (was 0.1) and the goal of the two-line maze at the top right (was top
      left), so that the goal is worth reaching under gamma 0.9 and every line lengthens the
      way; the ``obstacles`` argument.
    * v0: Initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 15}

    model: ContinuousMazeModel

    def __init__(
        self,
        render_mode: str | None = None,
        lines: int = 1,
        step_size: float = STEP_SIZE,
        goal_reward: float = 100.0,
        jam_reward: float = -2.0,
        obstacles: str = "block",
    ):
        super().__init__(ContinuousMazeModel(lines, step_size, goal_reward, jam_reward, obstacles), render_mode)
        self.lines = self.model.lines
        self.step_size = self.model.step_size

    def _initial_state(self, options: dict | None) -> list[float]:
        column, row = START_CELL
        return ((np.array([column, row]) + self.np_random.random(2)) * CELL).tolist()

    def _info(self, extra: Any) -> dict[str, Any]:
        jam, at_goal = extra
        return {"jam": bool(jam), "is_success": bool(at_goal)}

    def _draw(self, surf, pygame, gfxdraw) -> None:
        size = self.screen_size[0]
        px = size / 1.0  # pixels per unit
        cell = round(CELL * px)

        def fill_cell(column, row, color):
            pygame.draw.rect(surf, color, pygame.Rect(column * cell, row * cell, cell, cell))

        fill_cell(*START_CELL, (170, 220, 170))
        fill_cell(*self.model.goal_cell, (235, 200, 40))
        for column, row in barrier_cells(self.lines):
            fill_cell(column, row, (128, 128, 128))
        for k in range(1, GRID):  # the grid
            pygame.draw.line(surf, (215, 215, 215), (k * cell, 0), (k * cell, size - 1))
            pygame.draw.line(surf, (215, 215, 215), (0, k * cell), (size - 1, k * cell))
        for column, row in barrier_cells(self.lines):
            pygame.draw.rect(surf, (90, 90, 90), pygame.Rect(column * cell, row * cell, cell, cell), 1)
        pygame.draw.rect(surf, (30, 30, 30), pygame.Rect(0, 0, size, size), 6)  # the walls
        assert self._state is not None  # render draws only after reset
        x, y = self._state
        radius = max(3, int(0.25 * CELL * px))
        gfxdraw.aacircle(surf, int(x * px), int(y * px), radius, (200, 40, 40))
        gfxdraw.filled_circle(surf, int(x * px), int(y * px), radius, (200, 40, 40))
