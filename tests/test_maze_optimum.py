"""Ground truth of the mazes: the planner's values against hand computations and against rollouts in the env."""

import gymnasium as gym
import numpy as np
import pytest

import sb3_ad3  # noqa: F401  (registers the envs)
from sb3_ad3.envs import ContinuousMazeModel, make_eval_env, maze_optimum
from sb3_ad3.envs.maze import CELL

GAMMA = 0.9  # Table 1


@pytest.fixture(scope="module")
def optima():
    # 32 headings (the default is 64) keep the suite fast; the tolerances below hold for both
    return {
        (lines, obstacles): maze_optimum(f"AD3/Maze{lines}-v1", GAMMA, n_directions=32, obstacles=obstacles)
        for lines in (1, 2, 3)
        for obstacles in ("block", "pass")
    }


def test_straight_run_to_the_goal_matches_a_hand_computed_value():
    # No barriers, goal straight above the start: from the centre (0.055, 0.055) of its fine cell the best is
    # four full steps up (0.2 each; rewards minus the distance to the goal's centre (0.05, 0.95)) and then
    # half a step into the goal cell (a full one would hit the top wall), worth +100.
    optimum = maze_optimum(ContinuousMazeModel(lines=0), GAMMA)
    x, y = 0.055, 0.055
    rewards = [-np.hypot(x - 0.05, y + 0.2 * k - 0.95) for k in (1, 2, 3, 4)] + [100.0]
    expected = sum(GAMMA**t * r for t, r in enumerate(rewards))
    assert optimum.value(np.array([[x, y]]))[0] == pytest.approx(expected, abs=1e-9)
    assert optimum.steps_to_goal == 5


def test_the_goal_is_worth_reaching_in_every_maze(optima):
    # V*(start) > 0 and at least 10 above the best return of a policy that never reaches the goal,
    # and each added line of barriers makes the way longer
    steps = []
    for lines in (1, 2, 3):
        optimum = optima[lines, "block"]
        assert optimum.start_value > 0.0
        assert optimum.start_value >= optimum.never_reaching_start_value + 10.0
        steps.append(optimum.steps_to_goal)
    assert steps[0] < steps[1] < steps[2]


@pytest.mark.parametrize("obstacles", ["block", "pass"])
@pytest.mark.parametrize("lines", [1, 2, 3])
def test_the_greedy_policy_reaches_the_goal_and_earns_what_the_planner_predicts(optima, lines, obstacles):
    optimum = optima[lines, obstacles]
    env = make_eval_env(f"AD3/Maze{lines}-v1", obstacles=obstacles)
    returns, discounted, predicted = [], [], []
    for episode in range(10):
        obs, _ = env.reset(seed=episode)
        predicted.append(optimum.value(obs[None].astype(np.float64))[0])
        total, value, t, terminated, truncated = 0.0, 0.0, 0, False, False
        while not (terminated or truncated):
            obs, reward, terminated, truncated, _ = env.step(optimum.predict(obs))
            total += reward
            value += GAMMA**t * reward
            t += 1
        assert terminated, f"episode {episode} did not reach the goal"
        returns.append(total)
        discounted.append(value)
    # the stated tolerances of the planner at its default resolution
    assert np.mean(returns) == pytest.approx(optimum.eval_return, abs=1.0)
    assert np.mean(discounted) == pytest.approx(np.mean(predicted), abs=3.0)
    # and the ceiling is above what the env pays for any run that fails: a positive return needs the goal
    assert optimum.eval_return > 80.0


def test_never_reaching_values_park_short_of_the_goal(optima):
    optimum = optima[1, "block"]
    free = optimum.free
    # parked forever, a never-reaching agent earns at best minus its distance to the goal's centre each step, and
    # outside the goal cell that distance is at least half a cell: V <= -0.05 / (1 - gamma) = -0.5 everywhere
    assert optimum.never_reaching_values[free].max() <= -0.05 / (1 - GAMMA) + 1e-9
    # and the goal cell itself is terminal: value 0
    row, column = optimum.cell_index(np.array([optimum.model.goal]))
    assert optimum.values[row[0], column[0]] == 0.0


def test_a_maze_whose_goal_cells_only_move_into_the_goal_converges():
    # with a step much shorter than the goal cell, every move from the goal's inner fine cells ends in the goal
    optimum = maze_optimum(ContinuousMazeModel(lines=0, step_size=0.02), GAMMA, n_directions=8)
    assert np.isfinite(optimum.never_reaching_values).all() and np.isfinite(optimum.values).all()
    # one short step below the goal, reaching it is worth its reward
    assert optimum.value(np.array([[0.05, 0.895]]))[0] == pytest.approx(100.0)
    with pytest.raises(ValueError, match="resolution"):  # a move shorter than a fine cell never leaves it
        maze_optimum(ContinuousMazeModel(lines=0, step_size=0.02), GAMMA, resolution=20)


def test_the_jam_trap_is_what_the_planner_sees():
    # straight below the barrier of Maze1, moving up is a jam: the planner never chooses it there
    optimum = maze_optimum(ContinuousMazeModel(lines=1), GAMMA, n_directions=32)
    below = np.array([[0.3, 5 * CELL - 0.05]])
    action = optimum.predict(below[0].astype(np.float32))
    next_state, _, reward, _ = optimum.model.step(below, action[None].astype(np.float64))
    assert reward[0] > -2.0 and not np.allclose(next_state, below)
    # and from there the optimum is worth far more than the jam forever (-2 / (1 - gamma) = -20)
    assert optimum.value(below)[0] > 0.0


def test_passable_barriers_cost_the_jam_reward_and_let_the_agent_through():
    model = ContinuousMazeModel(lines=1, obstacles="pass")
    below = np.array([[0.3, 0.45]])
    next_state, _, reward, terminated = model.step(below, np.array([[0.0, 1.0]]))
    assert next_state[0] == pytest.approx([0.3, 0.65])
    assert reward[0] == -2.0 and not terminated[0]
    blocked = ContinuousMazeModel(lines=1)
    stayed, _, reward, _ = blocked.step(below, np.array([[0.0, 1.0]]))
    assert stayed[0] == pytest.approx([0.3, 0.45]) and reward[0] == -2.0
    # the walls still block in both readings
    at_wall = np.array([[0.05, 0.05]])
    stayed, _, reward, _ = model.step(at_wall, np.array([[-1.0, 0.0]]))
    assert stayed[0] == pytest.approx([0.05, 0.05]) and reward[0] == -2.0
    # states inside a barrier can be reached, so the sampler covers them (row 5, columns 0-7), and only then
    for obstacles, covered in (("pass", True), ("block", False)):
        states = ContinuousMazeModel(lines=1, obstacles=obstacles).sample_states(20_000, np.random.default_rng(0))
        cells = np.floor(states / CELL).astype(int)
        assert np.any((cells[:, 1] == 5) & (cells[:, 0] < 8)) == covered


def test_bad_arguments_are_refused():
    with pytest.raises(TypeError, match="continuous maze"):
        maze_optimum("Pendulum-v1")
    with pytest.raises(ValueError, match="resolution"):
        maze_optimum(ContinuousMazeModel(), resolution=105)
    with pytest.raises(ValueError, match="gamma"):
        maze_optimum(ContinuousMazeModel(), gamma=1.0)
    with pytest.raises(ValueError, match="obstacles"):
        gym.make("AD3/Maze1-v1", obstacles="through")
