"""Ground truth for the continuous mazes: the optimal value V*(s) and an optimal policy.

Value iteration on the maze's exact batched model (the same kernel as ``env.step``), with
positions aggregated into fine square cells (``resolution`` per unit length) and a finite set
of moves (``n_directions`` headings at a full step and at half a step, and staying put). Every fine cell is
represented by its centre: the transition of a cell is the model's exact step from its centre,
and the value of any position is the value of the fine cell that holds it. The fine cells tile
the maze's own cells exactly (their boundaries are the same floats), so a free position never reads the value
of an obstacle.

The greedy policy of the result acts from any continuous position by a one-step look-ahead
through the exact model (:meth:`MazeOptimum.predict`), and the planner predicts its
undiscounted evaluation return (Runout steps) by running the same look-ahead on the cell
centres. ``tests/test_maze_optimum.py`` checks both against Monte-Carlo rollouts in the
real environment.

The *best never-reaching* value is the same value iteration with every move into the goal
removed: what the best policy that never reaches the goal earns (it parks next to the goal, or
behind a barrier), up to the planner's discretisation. A maze tests the paper's claim only if
reaching the goal is clearly worth more than that.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from .batched import get_batched_model
from .maze import ContinuousMazeModel

__all__ = ["MazeOptimum", "maze_optimum"]


def _moves(n_directions: int, magnitudes: tuple[float, ...]) -> np.ndarray:
    """The planner's actions, in action units: ``n_directions`` headings times ``magnitudes``, and staying put."""
    angles = 2.0 * np.pi * np.arange(n_directions) / n_directions
    unit = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    return np.concatenate([m * unit for m in magnitudes] + [np.zeros((1, 2))]).astype(np.float64)


@dataclass
class MazeOptimum:
    """The result of :func:`maze_optimum`. Arrays over fine cells are ``(resolution, resolution)``,
    indexed ``[row, column]`` (row 0 at the bottom, ``y`` increasing with the row)."""

    gamma: float
    resolution: int
    #: optimal discounted value of each fine cell (0 in the goal: terminal)
    values: np.ndarray
    #: the same, for policies that never enter the goal
    never_reaching_values: np.ndarray
    #: whether a fine cell is a reachable position (not an obstacle in the blocking reading, not the goal)
    free: np.ndarray
    #: the planner's actions, ``(n_actions, 2)``
    actions: np.ndarray
    #: index into ``actions`` of the greedy action from each fine cell's centre
    greedy: np.ndarray
    #: mean V* over the start cell (the start is uniform in it)
    start_value: float
    #: mean best never-reaching value over the start cell
    never_reaching_start_value: float
    #: predicted undiscounted return of the greedy policy over ``eval_steps`` steps, mean over the start cell
    eval_return: float
    eval_steps: int
    #: steps the greedy policy takes from the start cell's centre to the goal (None: never)
    steps_to_goal: int | None
    model: Any = field(repr=False)

    def cell_index(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        states = np.asarray(states, dtype=np.float64).reshape(-1, 2)
        k = self.resolution
        column = np.clip(np.floor(states[:, 0] * k).astype(np.int64), 0, k - 1)
        row = np.clip(np.floor(states[:, 1] * k).astype(np.int64), 0, k - 1)
        return row, column

    def value(self, states: np.ndarray, never_reaching: bool = False) -> np.ndarray:
        """V*(s) of positions ``(n, 2)`` (the value of the fine cell that holds each)."""
        row, column = self.cell_index(states)
        table = self.never_reaching_values if never_reaching else self.values
        return table[row, column]

    def q_values(self, states: np.ndarray) -> np.ndarray:
        """``r(s, a) + gamma * V*(s')`` for every position ``(n, 2)`` and planner action: ``(n, n_actions)``."""
        states = np.asarray(states, dtype=np.float64).reshape(-1, 2)
        n, n_actions = len(states), len(self.actions)
        repeated = np.repeat(states, n_actions, axis=0)
        actions = np.tile(self.actions, (n, 1))
        next_states, _, rewards, terminated = self.model.step(repeated, actions)
        q = rewards + self.gamma * np.where(terminated, 0.0, self.value(next_states))
        return q.reshape(n, n_actions)

    def predict(self, observations: np.ndarray) -> np.ndarray:
        """The greedy action (one-step look-ahead through the exact model) for positions ``(n, 2)`` or ``(2,)``."""
        obs = np.asarray(observations, dtype=np.float64)
        actions = self.actions[np.argmax(self.q_values(obs.reshape(-1, 2)), axis=1)].astype(np.float32)
        return actions[0] if obs.ndim == 1 else actions


def _cell_centres(resolution: int) -> np.ndarray:
    centres = (np.arange(resolution) + 0.5) / resolution
    x, y = np.meshgrid(centres, centres)  # [row, column]
    return np.stack([x.ravel(), y.ravel()], axis=1)


def _value_iteration(rewards, terminal, next_index, gamma, tol, max_iterations, fixed, allowed=None):
    """V(c) = max_a r(c, a) + gamma (1 - done) V(c'), to a sup-norm change below ``tol``; cells where ``fixed``
    (the goal: terminal, never a state the agent acts from) keep the value 0."""
    continuing = np.where(terminal, 0.0, gamma)
    if allowed is not None:
        rewards = np.where(allowed | fixed[:, None], rewards, -np.inf)
    values = np.zeros(rewards.shape[0])
    q = np.empty_like(rewards)
    new_values = np.empty_like(values)
    for _ in range(max_iterations):
        np.take(values, next_index, out=q)
        q *= continuing
        q += rewards
        q.max(axis=1, out=new_values)
        new_values[fixed] = 0.0
        change = np.max(np.abs(new_values - values))
        values, new_values = new_values, values
        if change < tol:
            break
    else:
        raise RuntimeError(f"value iteration did not converge in {max_iterations} iterations (last change {change})")
    np.take(values, next_index, out=q)
    q *= continuing
    q += rewards
    return values, q


def maze_optimum(
    env: Any,
    gamma: float = 0.9,
    resolution: int = 100,
    n_directions: int = 64,
    magnitudes: tuple[float, ...] = (1.0, 0.5),
    eval_steps: int | None = None,
    tol: float = 1e-7,
    **env_kwargs: Any,
) -> MazeOptimum:
    """Optimal value and policy of a continuous maze, by value iteration on its exact model.

    :param env: a maze id (``"AD3/Maze2-v1"``), env (any wrappers) or :class:`ContinuousMazeModel`
    :param gamma: the discount (Table 1: 0.9)
    :param resolution: fine cells per unit length; a multiple of the maze's grid, so fine cells tile its cells
    :param n_directions: headings of the planner's moves (each at every magnitude)
    :param magnitudes: lengths of the planner's moves, in step sizes
    :param eval_steps: steps of an evaluation episode (default: Table 1's Runout for mazes, 100)
    :param tol: the value iteration stops when no value changes by more than this
    :param env_kwargs: with an id, the env's arguments (e.g. ``obstacles="pass"``)
    """
    if isinstance(env, str):
        env = gym.make(env, **env_kwargs)
    elif env_kwargs:
        raise TypeError("env_kwargs are only for an env id")

    model = env if isinstance(env, ContinuousMazeModel) else get_batched_model(env)
    if not isinstance(model, ContinuousMazeModel):
        raise TypeError(f"maze_optimum needs a continuous maze, got the model {type(model).__name__}")
    if not 0.0 <= gamma < 1.0:
        raise ValueError(f"gamma must be in [0, 1), got {gamma!r}")
    if resolution <= 0 or resolution % model.grid != 0:
        raise ValueError(
            f"resolution must be a positive multiple of the maze's grid ({model.grid}), got {resolution!r}"
        )
    if n_directions < 4:
        raise ValueError(f"n_directions must be at least 4, got {n_directions!r}")
    if not magnitudes or not all(0.0 < m <= 1.0 for m in magnitudes):
        raise ValueError(f"magnitudes must be step lengths in (0, 1], got {magnitudes!r}")
    if min(magnitudes) * model.step_size < 1.0 / resolution:
        raise ValueError(
            f"the shortest move ({min(magnitudes) * model.step_size:g}) is shorter than a fine cell "
            f"(1 / resolution = {1.0 / resolution:g}) and would never leave it: raise the resolution"
        )
    eval_steps = 100 if eval_steps is None else int(eval_steps)
    actions = _moves(n_directions, tuple(magnitudes))
    centres = _cell_centres(resolution)
    n_cells, n_actions = len(centres), len(actions)

    # the exact model from every cell centre with every action
    next_states, _, rewards, terminal = model.step(
        np.repeat(centres, n_actions, axis=0), np.tile(actions, (n_cells, 1))
    )
    shape = (n_cells, n_actions)
    rewards, terminal = rewards.reshape(shape), terminal.reshape(shape)
    k = resolution
    column = np.clip(np.floor(next_states[:, 0] * k).astype(np.int64), 0, k - 1)
    row = np.clip(np.floor(next_states[:, 1] * k).astype(np.int64), 0, k - 1)
    next_index = (row * k + column).astype(np.intp).reshape(shape)

    gx0, gy0, gx1, gy1 = model.goal_box
    in_goal = (centres[:, 0] > gx0) & (centres[:, 0] < gx1) & (centres[:, 1] > gy0) & (centres[:, 1] < gy1)
    values, q = _value_iteration(rewards, terminal, next_index, gamma, tol, 10_000, in_goal)
    never_values, _ = _value_iteration(rewards, terminal, next_index, gamma, tol, 10_000, in_goal, allowed=~terminal)
    greedy = np.argmax(q, axis=1)

    # the greedy policy's undiscounted return over eval_steps, on the cells (its prediction)
    chosen = np.arange(n_cells)
    step_reward = rewards[chosen, greedy]
    step_terminal = terminal[chosen, greedy]
    step_next = next_index[chosen, greedy]
    returns = np.zeros(n_cells)
    for _ in range(eval_steps):
        returns = step_reward + np.where(step_terminal, 0.0, returns[step_next])

    free = model.free_mask(centres).reshape(k, k)
    start = model.start_box
    in_start = (centres[:, 0] > start[0]) & (centres[:, 0] < start[2])
    in_start &= (centres[:, 1] > start[1]) & (centres[:, 1] < start[3])
    # steps from the start cell's centre, following the greedy policy on the cells
    cell = int(np.argmin(np.sum((centres - model.start_centre) ** 2, axis=1)))
    steps_to_goal = None
    for t in range(1, 10 * eval_steps + 1):
        if step_terminal[cell]:
            steps_to_goal = t
            break
        cell = step_next[cell]

    return MazeOptimum(
        gamma=float(gamma),
        resolution=int(resolution),
        values=values.reshape(k, k),
        never_reaching_values=never_values.reshape(k, k),
        free=free,
        actions=actions,
        greedy=greedy.reshape(k, k),
        start_value=float(values[in_start].mean()),
        never_reaching_start_value=float(never_values[in_start].mean()),
        eval_return=float(returns[in_start].mean()),
        eval_steps=eval_steps,
        steps_to_goal=steps_to_goal,
        model=model,
    )
