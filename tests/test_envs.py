"""The paper's environments and their batched models (envs/)."""

from __future__ import annotations

import copy
import inspect
import math
import os
import time
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor, VecNormalize

from sb3_ad3.envs import (
    ENV_IDS,
    EVAL_MAX_EPISODE_STEPS,
    TRAIN_MAX_EPISODE_STEPS,
    AcrobotContinuousEnv,
    BatchedModel,
    CartPoleContinuousEnv,
    ContinuousMazeEnv,
    NoBatchedModelError,
    PendulumModel,
    RobotArmEnv,
    get_batched_model,
    make_eval_env,
    make_train_env,
    register_batched_model,
)
from sb3_ad3.envs.batched import ARRAY, SCALAR
from sb3_ad3.envs.cartpole_continuous import SAMPLE_SPEED, SAMPLE_THETA_DOT, SAMPLE_X_DOT, START_HIGH, THETA_THRESHOLD
from sb3_ad3.envs.maze import CELL, barrier_boxes, barrier_cells, segment_meets_box

# gymnasium's checker also opens each env in "human" mode: let pygame do that without a display
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

GYM_IDS = ("Pendulum-v1", "MountainCarContinuous-v0")
ALL_IDS = (*ENV_IDS, *GYM_IDS)


def random_actions(space: gym.spaces.Box, n: int, rng: np.random.Generator, overshoot: float = 1.2) -> np.ndarray:
    """Actions a little beyond the bounds too, so clipping is exercised."""
    return rng.uniform(space.low * overshoot, space.high * overshoot, (n, space.shape[0]))


# ----------------------------------------------------------------------------------------
# registration and episode limits
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("sections", range(2, 8))
def test_arm_v1_is_v0_with_the_tutorials_box(sections):
    v0, v1 = gym.make(f"AD3/RobotArm{sections}-v0"), gym.make(f"AD3/RobotArm{sections}-v1")
    assert v0.unwrapped.model.box_size == 0.1 and v1.unwrapped.model.box_size == 0.2
    assert get_batched_model(v1).box_size == 0.2 and get_batched_model(v0).box_size == 0.1
    kwargs = dict(v1.spec.kwargs)
    assert kwargs.pop("box_size") == 0.2 and kwargs == v0.spec.kwargs  # nothing else differs
    assert v1.spec.max_episode_steps == v0.spec.max_episode_steps == 200
    for name in ("sections", "max_rotation", "goal_speed", "hold_steps"):
        assert getattr(v1.unwrapped.model, name) == getattr(v0.unwrapped.model, name)
    # the same episode up to where the boxes differ: a finger 0.07 off the centre is in v1's box only
    obs0, _ = v0.reset(seed=3)
    obs1, _ = v1.reset(seed=3)
    assert np.array_equal(obs0, obs1)
    # a pose whose finger is well inside the goal's range, the box's centre 0.07 to its left; the box moves by at
    # most 0.01 per axis: the finger stays inside v1's box (half side 0.1) and outside v0's (0.05)
    q = np.zeros(sections)
    q[sections // 2] = 2.8  # the arm folded back on itself halfway: the finger near the base
    fx, fy = v0.unwrapped.model.joints(list(q), SCALAR)[-1]
    assert max(abs(fx), abs(fy)) < 0.6
    state = np.array([[*q, fx - 0.07, fy, 0.0]])
    action = np.zeros((1, sections), dtype=np.float32)
    _, _, r0, _ = v0.unwrapped.model.step(state, action, rng=np.random.default_rng(0))
    _, _, r1, _ = v1.unwrapped.model.step(state, action, rng=np.random.default_rng(0))
    assert r1[0] == 1.0 and -0.07 - 0.015 < r0[0] < -0.07 + 0.015


def test_ids_and_limits():
    assert ENV_IDS == (
        "AD3/Maze1-v1", "AD3/Maze2-v1", "AD3/Maze3-v1",
        *(f"AD3/RobotArm{k}-v0" for k in range(2, 8)),
        *(f"AD3/RobotArm{k}-v1" for k in range(2, 8)),
        "AD3/CartPoleContinuous-v0", "AD3/AcrobotContinuous-v0",
    )  # fmt: skip
    table = {"Maze": (500, 100), "RobotArm": (200, 100), "CartPole": (500, 1000), "Acrobot": (500, 500)}
    for env_id in ENV_IDS:
        (expected,) = [limits for key, limits in table.items() if key in env_id]
        assert (TRAIN_MAX_EPISODE_STEPS[env_id], EVAL_MAX_EPISODE_STEPS[env_id]) == expected
        assert gym.spec(env_id).max_episode_steps == expected[0]
    assert TRAIN_MAX_EPISODE_STEPS["Pendulum-v1"] == 200 and EVAL_MAX_EPISODE_STEPS["Pendulum-v1"] == 100
    assert TRAIN_MAX_EPISODE_STEPS["MountainCarContinuous-v0"] == 500
    assert EVAL_MAX_EPISODE_STEPS["MountainCarContinuous-v0"] == 500
    assert set(TRAIN_MAX_EPISODE_STEPS) == set(EVAL_MAX_EPISODE_STEPS) == set(ALL_IDS)


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_make_eval_and_train_env(env_id):
    for make, table in ((make_eval_env, EVAL_MAX_EPISODE_STEPS), (make_train_env, TRAIN_MAX_EPISODE_STEPS)):
        env = make(env_id)
        assert env.spec.max_episode_steps == table[env_id]
        env.reset(seed=0)
        steps, truncated, terminated = 0, False, False
        while not (terminated or truncated):
            _, _, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape, np.float32))
            steps += 1
        assert steps <= table[env_id] and (terminated or steps == table[env_id])
        env.close()
    with pytest.raises(ValueError, match="Table 1"):
        make_eval_env("CartPole-v1")


def test_env_kwargs_reach_the_env_and_its_model():
    env = gym.make("AD3/Maze2-v1", step_size=0.05)
    model = get_batched_model(env)
    assert env.unwrapped.lines == model.lines == 2 and model.step_size == 0.05
    arm = gym.make("AD3/RobotArm5-v0", hold_steps=7, goal_speed=0.0)
    assert get_batched_model(arm).sections == 5 and get_batched_model(arm).hold_steps == 7
    pendulum = get_batched_model(gym.make("Pendulum-v1", g=9.81))
    assert isinstance(pendulum, PendulumModel) and pendulum.g == 9.81


# ----------------------------------------------------------------------------------------
# the gymnasium and SB3 checkers, seeding
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_checkers(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # e.g. SB3's advice to normalise CartPole's force to [-1, 1]
        gym_check_env(gym.make(env_id, render_mode="rgb_array").unwrapped)
        sb3_check_env(gym.make(env_id), warn=True)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_seeded_reset_and_episode_are_reproducible(env_id):
    def rollout(seed):
        env = gym.make(env_id)
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs]
        for _ in range(30):
            obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            out += [obs, np.float32(reward)]
            if terminated or truncated:
                break
        return out

    a, b, c = rollout(3), rollout(3), rollout(4)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])


# ----------------------------------------------------------------------------------------
# the batched model is the environment's own step
# ----------------------------------------------------------------------------------------
def assert_same_transition(model_out, env_out, atol=1e-9):
    (ms, mo, mr, mt), (es, eo, er, et) = model_out, env_out
    np.testing.assert_allclose(ms[0], es, rtol=0, atol=atol)
    np.testing.assert_allclose(mo[0], eo, rtol=1e-6, atol=max(atol, 1e-6))
    assert mo.dtype == np.float32 and ms.dtype == np.float64
    assert mr[0] == pytest.approx(er, rel=1e-9, abs=atol) and bool(mt[0]) == et


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_batched_step_equals_env_step_along_an_episode(env_id):
    env = gym.make(env_id)
    model = get_batched_model(env)
    assert isinstance(model, BatchedModel)
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    unwrapped = env.unwrapped
    for _ in range(60):
        state = unwrapped.state
        action = random_actions(env.action_space, 1, rng)[0].astype(np.float32)
        goal_rng = copy.deepcopy(unwrapped.np_random)  # the robot arm's moving goal draws from it
        expected = model.step(state[None], action[None], rng=goal_rng)
        obs, reward, terminated, _, _ = env.step(action)
        assert_same_transition(expected, (unwrapped.state, obs, reward, terminated))
        np.testing.assert_array_equal(model.observe(unwrapped.state[None])[0], obs)
        if terminated:
            env.reset()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_batched_step_equals_env_steps_from_sampled_states(env_id):
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    model = env.batched_model()
    rng = np.random.default_rng(2)
    n = 64
    states = model.sample_states(n, rng)
    actions = random_actions(model.action_space, n, rng)
    # one generator for the batch, an identical one for the env: the batch draws state after state
    next_states, next_obs, rewards, terminated = model.step(states, actions, rng=np.random.default_rng(9))
    assert next_states.shape == (n, model.state_dim) and next_obs.shape == (n, *model.observation_space.shape)
    assert rewards.shape == terminated.shape == (n,) and terminated.dtype == bool
    env.np_random = np.random.default_rng(9)
    for i in range(n):
        env.state = states[i]
        obs, reward, done, _, _ = env.step(actions[i])
        out = (next_states[i : i + 1], next_obs[i : i + 1], rewards[i : i + 1], terminated[i : i + 1])
        assert_same_transition(out, (env.state, obs, reward, done))


@pytest.mark.parametrize("env_id", GYM_IDS)
def test_models_of_gymnasium_envs_equal_gymnasium(env_id):
    env = gym.make(env_id).unwrapped
    model = get_batched_model(env_id)
    rng = np.random.default_rng(3)
    n = 300
    states = model.sample_states(n, rng)
    actions = random_actions(model.action_space, n, rng).astype(np.float32)
    next_states, next_obs, rewards, terminated = model.step(states, actions)
    # gymnasium computes with the float32 action (NumPy 2 keeps float32 * Python float in float32)
    # and stores MountainCar's state as float32: equal to float32 precision
    atol = 1e-6
    for i in range(n):
        env.state = states[i].copy()
        obs, reward, done, _, _ = env.step(actions[i])
        np.testing.assert_allclose(next_states[i], np.asarray(env.state, np.float64), rtol=0, atol=atol)
        np.testing.assert_allclose(next_obs[i], obs, rtol=1e-6, atol=1e-6)
        assert rewards[i] == pytest.approx(float(reward), rel=1e-6, abs=1e-6) and bool(terminated[i]) == done
    if env_id.startswith("MountainCar"):
        assert terminated.any(), "the uniform sample should reach the goal region sometimes"


def test_acrobot_dynamics_equal_gymnasium_acrobot_at_its_torques():
    from gymnasium.envs.classic_control.acrobot import AcrobotEnv

    reference = AcrobotEnv()
    model = AcrobotContinuousEnv().batched_model()
    rng = np.random.default_rng(4)
    states = model.sample_states(100, rng)
    for k, torque in enumerate((-1.0, 0.0, 1.0)):
        next_states, _, rewards, terminated = model.step(states, np.full((100, 1), torque))
        for i in range(100):
            reference.state = states[i].copy()
            _, reward, done, _, _ = reference.step(k)
            np.testing.assert_allclose(next_states[i], reference.state, rtol=0, atol=1e-9)
            assert rewards[i] == reward and terminated[i] == done


def test_cartpole_dynamics_equal_gymnasium_cartpole_at_its_forces():
    from gymnasium.envs.classic_control.cartpole import CartPoleEnv

    reference = CartPoleEnv()
    model = CartPoleContinuousEnv().batched_model()
    rng = np.random.default_rng(5)
    states = model.sample_states(100, rng)
    for k, force in ((0, -10.0), (1, 10.0)):
        next_states, _, _, terminated = model.step(states, np.full((100, 1), force))
        for i in range(100):
            reference.state = states[i, :4].copy()
            reference.steps_beyond_terminated = None
            _, _, done, _, _ = reference.step(k)
            np.testing.assert_allclose(next_states[i, :4], reference.state, rtol=0, atol=1e-12)
            assert terminated[i] == done


# ----------------------------------------------------------------------------------------
# rewards and termination on hand-built states
# ----------------------------------------------------------------------------------------
def maze_at(lines, position, step_size=0.1):
    env = ContinuousMazeEnv(lines=lines, step_size=step_size)
    env.reset(seed=0)
    env.state = position
    return env


def test_maze_layouts():
    assert [len(barrier_cells(k)) for k in range(4)] == [0, 8, 16, 24]
    assert barrier_boxes(1) == [pytest.approx((0.0, 0.5, 0.8, 0.6))]
    # lines alternate their gaps: right, left, right
    assert [box[0] for box in barrier_boxes(3)] == [0.0, 0.2, 0.0]


def test_maze_free_move_reward_is_minus_distance_to_goal():
    env = maze_at(1, (0.3, 0.2))
    obs, reward, terminated, _, info = env.step(np.array([1.0, 0.0], np.float32))
    np.testing.assert_allclose(obs, [0.4, 0.2], atol=1e-7)
    assert reward == pytest.approx(-math.hypot(0.4 - 0.05, 0.2 - 0.95)) and not terminated and not info["jam"]
    # a long action is scaled to one step size, whatever its direction
    env.state = (0.3, 0.2)
    obs, *_ = env.step(np.array([1.0, 1.0], np.float32))
    np.testing.assert_allclose(obs, [0.3 + 0.1 / math.sqrt(2), 0.2 + 0.1 / math.sqrt(2)], atol=1e-7)


def test_maze_jam_on_walls_and_barriers():
    for lines, start, action in [
        (1, (0.02, 0.3), (-1.0, 0.0)),  # the left wall
        (1, (0.5, 0.97), (0.0, 1.0)),  # the top wall
        (1, (0.4, 0.45), (0.0, 1.0)),  # into the line of barriers
        (3, (0.95, 0.15), (0.0, 1.0)),  # the right gap is open on line 1 ...
    ]:
        env = maze_at(lines, start)
        obs, reward, terminated, _, info = env.step(np.array(action, np.float32))
        if start == (0.95, 0.15):
            assert not info["jam"]
            continue
        assert info["jam"] and reward == -2.0 and not terminated
        np.testing.assert_allclose(obs, start, atol=1e-7)  # the agent stays where it was


def test_maze_long_steps_cannot_tunnel():
    # a step over the whole line of barriers (row y in [0.5, 0.6]): both ends are free cells
    env = maze_at(1, (0.4, 0.45), step_size=0.3)
    obs, reward, _, _, info = env.step(np.array([0.0, 1.0], np.float32))
    assert info["jam"] and reward == -2.0
    np.testing.assert_allclose(obs, [0.4, 0.45], atol=1e-7)
    # cutting the barrier's corner (0.8, 0.6) diagonally, from the gap side
    env = maze_at(1, (0.83, 0.47), step_size=0.2)
    _, _, _, _, info = env.step(np.array([-0.06, 0.16], np.float32) / 0.2)
    assert info["jam"]
    # passing just beside the corner is free
    env = maze_at(1, (0.82, 0.45), step_size=0.2)
    obs, _, _, _, info = env.step(np.array([0.0, 1.0], np.float32))
    assert not info["jam"]
    np.testing.assert_allclose(obs, [0.82, 0.65], atol=1e-7)


def test_segment_test_agrees_with_dense_sampling():
    rng = np.random.default_rng(6)
    n = 4000
    p = rng.uniform(0.0, 1.0, (n, 2))
    q = p + rng.uniform(-0.3, 0.3, (n, 2))
    box = (0.2, 0.5, 0.8, 0.6)
    exact = segment_meets_box(p[:, 0], p[:, 1], q[:, 0], q[:, 1], box, ARRAY)
    t = np.linspace(0.0, 1.0, 2001)[None, :]
    xs = p[:, :1] + t * (q[:, :1] - p[:, :1])
    ys = p[:, 1:] + t * (q[:, 1:] - p[:, 1:])
    inside = (xs >= box[0]) & (xs <= box[2]) & (ys >= box[1]) & (ys <= box[3])
    sampled = inside.any(axis=1)
    assert exact[sampled].all()  # whatever sampling finds, the exact test finds
    # and what sampling misses is only the grazing kind: within a sample spacing of the box
    missed = exact & ~sampled
    gap = np.hypot(
        np.maximum(0, np.maximum(box[0] - xs, xs - box[2])), np.maximum(0, np.maximum(box[1] - ys, ys - box[3]))
    )
    assert (gap[missed].min(axis=1) < 1e-3).all()
    assert 0.05 < exact.mean() < 0.5


def test_maze_goal_reward_and_termination():
    env = maze_at(3, (0.16, 0.95))  # beside the goal, above the third line
    obs, reward, terminated, _, info = env.step(np.array([-1.0, 0.0], np.float32))
    assert reward == 100.0 and terminated and info["is_success"] and not info["jam"]
    np.testing.assert_allclose(obs, [0.06, 0.95], atol=1e-7)
    env = maze_at(3, (0.05, 0.75))  # below it, the third line is in the way
    _, reward, terminated, _, info = env.step(np.array([0.0, 1.0], np.float32))
    assert info["jam"] and not terminated


def test_more_lines_make_the_maze_harder():
    """With more lines the straight way is blocked more often and the way round is longer."""
    model_rewards = []
    for lines in (1, 2, 3):
        model = ContinuousMazeEnv(lines=lines).batched_model()
        states = model.sample_states(4000, np.random.default_rng(7))
        # a greedy agent: always straight at the goal
        toward = np.array(model.goal) - states
        _, _, rewards, _ = model.step(states, toward / np.linalg.norm(toward, axis=1, keepdims=True))
        model_rewards.append((rewards == model.jam_reward).mean())
    assert model_rewards[0] < model_rewards[1] < model_rewards[2]


def arm_at_goal(hold_steps=3):
    env = RobotArmEnv(sections=2, goal_speed=0.0, hold_steps=hold_steps)
    env.reset(seed=0)
    # section 1 at +60 degrees, section 2 at -60 degrees: the finger at (0.5, 0)
    env.state = (math.pi / 3, -2 * math.pi / 3, 0.5, 0.0, 0.0)
    return env


def test_arm_box_counter_and_success():
    env = arm_at_goal(hold_steps=3)
    zero = np.zeros(2, np.float32)
    for k in (1, 2):
        obs, reward, terminated, _, info = env.step(zero)
        assert reward == 1.0 and info["in_box"] and not terminated and env.state[-1] == k
        assert obs[-1] == pytest.approx(k / 3)
    obs, reward, terminated, _, info = env.step(zero)
    assert reward == 1.0 and terminated and info["is_success"]
    # observation layout: joint, joint - goal, per section; then the counter
    np.testing.assert_allclose(obs[:8], [0.25, 0.5 * math.sin(math.pi / 3), -0.25, 0.5 * math.sin(math.pi / 3),
                                         0.5, 0.0, 0.0, 0.0], atol=1e-6)  # fmt: skip


def test_arm_leaving_the_box_resets_the_counter_and_costs_the_distance():
    env = arm_at_goal(hold_steps=10)
    env.step(np.zeros(2, np.float32))
    assert env.state[-1] == 1
    _, reward, terminated, _, info = env.step(np.array([1.0, 1.0], np.float32))  # both joints turn 0.1 rad
    finger = (0.5 * math.cos(math.pi / 3 + 0.1) + 0.5 * math.cos(-math.pi / 3 + 0.2),
              0.5 * math.sin(math.pi / 3 + 0.1) + 0.5 * math.sin(-math.pi / 3 + 0.2))  # fmt: skip
    assert not info["in_box"] and env.state[-1] == 0 and not terminated
    assert reward == pytest.approx(-math.hypot(finger[0] - 0.5, finger[1]))


def test_arm_goal_moves_randomly_within_reach():
    env = RobotArmEnv(sections=3, goal_speed=0.05)
    env.reset(seed=5)
    goals = []
    for _ in range(300):
        env.step(np.zeros(3, np.float32))
        goals.append(env.state[3:5])
    steps = np.abs(np.diff(goals, axis=0))
    assert steps.max() <= 0.05 + 1e-12 and steps.mean() > 0.01
    assert np.abs(goals).max() <= 0.7


def test_cartpole_revised_reward_and_info():
    env = CartPoleContinuousEnv(distance_weight=0.5, velocity_weight=2.0)
    env.reset(seed=0)
    env.state = (1.0, 0.0, 0.0, 0.0, 0.0, 9.0)  # 1 m from the start after 9 steps
    obs, reward, terminated, _, info = env.step(np.zeros(1, np.float32))
    # after the step: x = 1 (Euler with x_dot = 0), t = 10, average velocity 1 m / 0.2 s
    assert info["distance"] == pytest.approx(1.0) and info["average_velocity"] == pytest.approx(5.0)
    assert reward == pytest.approx(1.0 + 0.5 * 1.0 + 2.0 * 5.0) and not terminated
    np.testing.assert_allclose(obs[4:], [1.0, 0.2], atol=1e-6)  # displacement, elapsed time
    env.state = (0.0, 0.0, 0.25, 0.0, 0.0, 3.0)  # the pole beyond 12 degrees
    assert env.step(np.zeros(1, np.float32))[2]
    env.state = (2.39, 1.0, 0.0, 0.0, 0.0, 30.0)  # the cart leaves the track
    assert env.step(np.zeros(1, np.float32))[2]


def test_acrobot_reward_and_termination():
    env = AcrobotContinuousEnv()
    env.reset(seed=0)
    env.state = (0.0, 0.0, 0.0, 0.0)  # hanging down at rest
    _, reward, terminated, _, _ = env.step(np.zeros(1, np.float32))
    assert reward == -1.0 and not terminated
    env.state = (math.pi, 0.0, 0.0, 0.0)  # standing up
    _, reward, terminated, _, _ = env.step(np.zeros(1, np.float32))
    assert reward == 0.0 and terminated


# ----------------------------------------------------------------------------------------
# state sampling
# ----------------------------------------------------------------------------------------
N = 20000


def ks_distance(a, b):
    """Two-sample Kolmogorov-Smirnov distance (ties allowed): the largest gap between the two ECDFs."""
    a, b = np.sort(a), np.sort(b)
    points = np.concatenate([a, b])
    return np.abs(np.searchsorted(a, points, "right") / len(a) - np.searchsorted(b, points, "right") / len(b)).max()


def assert_uniform(samples, low, high):
    """Uniform on [low, high]: inside it, reaching within 0.1% of both ends, and within the 0.1% critical
    value of the Kolmogorov-Smirnov distance to U(low, high) (1.95 / sqrt(n): 1.4% for 20,000 samples)."""
    samples = np.sort(np.asarray(samples, dtype=np.float64))
    n, width = len(samples), high - low
    assert samples[0] >= low and samples[-1] <= high
    assert samples[0] - low < 1e-3 * width and high - samples[-1] < 1e-3 * width, (samples[0], samples[-1])
    cdf = (samples - low) / width
    distance = max((np.arange(1, n + 1) / n - cdf).max(), (cdf - np.arange(n) / n).max())
    assert distance < 1.95 / np.sqrt(n), distance


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_sampling_is_seeded_iid_and_round_trips_through_observations(env_id):
    model = get_batched_model(env_id)
    a = model.sample_states(N, np.random.default_rng(0))
    np.testing.assert_array_equal(a, model.sample_states(N, np.random.default_rng(0)))
    assert a.shape == (N, model.state_dim) and a.dtype == np.float64
    # IID: consecutive draws uncorrelated, and the two halves of the sample alike (two-sample KS, 0.1% level)
    half = N // 2
    for k in range(model.state_dim):
        column = a[:, k]
        if column.std() == 0:
            continue
        assert abs(np.corrcoef(column[:-1], column[1:])[0, 1]) < 4 / np.sqrt(N), k
        assert ks_distance(column[:half], column[half:]) < 1.95 * np.sqrt(2 / half), k
    obs = model.sample_observations(500, np.random.default_rng(1))
    assert obs.dtype == np.float32 and model.observation_space.contains(obs[0])
    assert all(model.observation_space.contains(o) for o in model.observe(a[:2000]))
    back = model.states_from_observations(model.observe(a))
    angular = {"Pendulum-v1": [0], "AD3/AcrobotContinuous-v0": [0, 1]}.get(env_id, [])
    if env_id.startswith("AD3/RobotArm"):
        angular = list(range(model.sections))
    diff = back - a
    diff[:, angular] = (diff[:, angular] + np.pi) % (2 * np.pi) - np.pi
    # float32 observations: a tolerance per component, scaled by that component (CartPole's t, up to 999
    # steps, must not loosen the start position x0 in [-0.05, 0.05])
    scale = np.maximum(1.0, np.abs(a).max(axis=0))
    assert (np.abs(diff) <= 2e-5 * scale).all(), np.abs(diff).max(axis=0)
    # steps from the recovered states are the same steps
    actions = random_actions(model.action_space, 200, np.random.default_rng(2))
    r1 = model.step(a[:200], actions, rng=np.random.default_rng(3))[2]
    r2 = model.step(back[:200], actions, rng=np.random.default_rng(3))[2]
    np.testing.assert_allclose(r1, r2, atol=1e-3)


@pytest.mark.parametrize("lines", [1, 2, 3])
def test_maze_samples_are_uniform_over_the_free_cells(lines):
    model = ContinuousMazeEnv(lines=lines).batched_model()
    states = model.sample_states(N, np.random.default_rng(0))
    cells = {tuple(c) for c in np.floor(states / CELL).astype(int)}
    assert not cells & set(barrier_cells(lines)) and model.goal_cell not in cells
    centres = (model.free_cells + 0.5) * CELL
    np.testing.assert_allclose(states.mean(axis=0), centres.mean(axis=0), atol=0.01)
    np.testing.assert_allclose(states.var(axis=0), centres.var(axis=0) + CELL**2 / 12, rtol=0.05)


def test_arm_samples():
    model = RobotArmEnv(sections=4).batched_model()
    states = model.sample_states(N, np.random.default_rng(0))
    for k in range(4):
        assert_uniform(states[:, k], -math.pi, math.pi)
    assert_uniform(states[:, 4], -0.7, 0.7)
    assert_uniform(states[:, 5], -0.7, 0.7)
    finger = model.joints(list(states[:, :4].T), ARRAY)[-1]
    in_box = (np.abs(finger[0] - states[:, 4]) <= 0.05) & (np.abs(finger[1] - states[:, 5]) <= 0.05)
    counters = states[:, 6]
    assert (counters[~in_box] == 0).all() and in_box.sum() > 20
    assert set(np.unique(counters[in_box])) <= set(range(50)) and counters[in_box].max() > 10


def test_cartpole_samples():
    runout = EVAL_MAX_EPISODE_STEPS["AD3/CartPoleContinuous-v0"]
    model = CartPoleContinuousEnv().batched_model()
    assert model.sample_max_steps == runout == 1000  # the evaluation horizon, not Max_EPS (500)
    s = model.sample_states(N, np.random.default_rng(0))
    x, x_dot, theta, theta_dot, x0, t = s.T
    assert set(np.unique(t)) == set(range(runout))  # every step at which an evaluation episode acts
    assert_uniform(t + 0.5, 0, runout)
    assert_uniform(x0, -0.05, 0.05)
    assert_uniform(x_dot, -7, 7)
    assert_uniform(theta_dot, -4.5, 4.5)
    assert_uniform(theta, -12 * math.pi / 180, 12 * math.pi / 180)
    assert (np.abs(x - x0) <= 2.0 * 0.02 * t + 1e-12).all() and (np.abs(x) <= 2.4).all()
    # given t and x0, x is uniform on the reachable part of the track
    low, high = np.maximum(x0 - 0.04 * t, -2.4), np.minimum(x0 + 0.04 * t, 2.4)
    assert_uniform((x - low)[t > 0] / (high - low)[t > 0], 0, 1)
    young = t < 50  # the reachable interval is narrow early in an episode
    assert np.abs(x - x0)[young].max() < 2.0 and np.abs(x).max() > 2.3


def _cartpole_episodes(policy, n: int, steps: int, seed: int) -> np.ndarray:
    """Every state in which ``policy`` acts along ``n`` episodes of at most ``steps`` steps from ``reset``."""
    env = CartPoleContinuousEnv()
    model = env.batched_model()
    starts = []
    for i in range(n):
        env.reset(seed=seed + i)
        starts.append(env.state)
    states, alive, visited, memory = np.array(starts), np.ones(n, bool), [], {}
    for _ in range(steps):
        visited.append(states[alive])
        states, _, _, terminated = model.step(states, np.clip(policy(states, memory), -10, 10)[:, None])
        alive &= ~terminated
        if not alive.any():
            break
    return np.concatenate(visited)


def _balance(states, memory):
    x, x_dot, theta, theta_dot = states[:, :4].T
    return 1.0 * x + 2.0 * x_dot + 25.0 * theta + 4.0 * theta_dot


def _bang_bang(states, memory):
    rng = memory.setdefault("rng", np.random.default_rng(0))
    return rng.choice([-10.0, 10.0], len(states))


def _run_up_and_sprint(states, memory):
    """The fastest cart found: lean left to x = -1, lean right (0.175 rad) across the track, then push."""
    phase = memory.setdefault("phase", np.zeros(len(states), int))
    x, x_dot, theta, theta_dot = states[:, :4].T
    phase[(phase == 0) & (x < -0.985)] = 1
    phase[(phase == 1) & (x > 1.052)] = 2
    lean = np.where(phase == 0, -0.086, 0.175)
    return np.where(phase < 2, 68.35 * (theta - lean) + 15.9 * theta_dot + 0.002 * x_dot, 17.0)


def test_cartpole_sampler_covers_every_state_an_evaluation_episode_reaches():
    """Evaluation episodes (Runout = 1000 steps from reset) of a balancing controller, a fast run across the
    track, random pushes and bang-bang: every state they act in lies in the sampler's box, and so does
    every observation component in the range of the sampled observations."""
    runout = EVAL_MAX_EPISODE_STEPS["AD3/CartPoleContinuous-v0"]
    model = CartPoleContinuousEnv().batched_model()
    rng = np.random.default_rng(1)
    policies = (_balance, _run_up_and_sprint, _bang_bang, lambda s, m: rng.uniform(-10, 10, len(s)))
    visited = np.concatenate([_cartpole_episodes(policy, 40, runout, seed=10) for policy in policies])
    x, x_dot, theta, theta_dot, x0, t = visited.T
    # the episodes go to the ends of the box: the whole horizon, the track's ends, the fastest speeds
    assert t.max() == runout - 1 and np.abs(x).max() > 2.3
    assert np.abs(x_dot).max() > 6.0 and np.abs(theta_dot).max() > 3.0
    # inside the box sample_states draws from
    assert (t >= 0).all() and (t <= model.sample_max_steps - 1).all() and (t == np.rint(t)).all()
    assert (np.abs(x0) <= START_HIGH).all() and (np.abs(x) <= 2.4).all()
    assert (np.abs(x - x0) <= SAMPLE_SPEED * 0.02 * t + 1e-12).all()
    assert (np.abs(x_dot) <= SAMPLE_X_DOT).all() and (np.abs(theta_dot) <= SAMPLE_THETA_DOT).all()
    assert (np.abs(theta) <= THETA_THRESHOLD).all()
    # component by component: the observations lie in the box's range, which the sampled ones fill
    high = np.array([2.4, SAMPLE_X_DOT, THETA_THRESHOLD, SAMPLE_THETA_DOT, 2.4 + START_HIGH, (runout - 1) * 0.02])
    low = np.array([-2.4, -SAMPLE_X_DOT, -THETA_THRESHOLD, -SAMPLE_THETA_DOT, -2.4 - START_HIGH, 0.0])
    observed = model.observe(visited)
    assert (observed >= low - 1e-6).all() and (observed <= high + 1e-6).all()
    sampled = model.sample_observations(N, np.random.default_rng(2))
    assert (sampled.min(axis=0) - low < 0.01 * (high - low)).all()
    assert (high - sampled.max(axis=0) < 0.01 * (high - low)).all()


@pytest.mark.parametrize(
    "env_id, low, high",
    [
        ("AD3/AcrobotContinuous-v0", [-math.pi, -math.pi, -4 * math.pi, -9 * math.pi],
         [math.pi, math.pi, 4 * math.pi, 9 * math.pi]),
        ("Pendulum-v1", [-math.pi, -8.0], [math.pi, 8.0]),
        ("MountainCarContinuous-v0", [-1.2, -0.07], [0.6, 0.07]),
    ],
)  # fmt: skip
def test_box_uniform_samples(env_id, low, high):
    states = get_batched_model(env_id).sample_states(N, np.random.default_rng(0))
    for k in range(len(low)):
        assert_uniform(states[:, k], low[k], high[k])


# ----------------------------------------------------------------------------------------
# finding the model
# ----------------------------------------------------------------------------------------
class BareEnv(gym.Env):
    observation_space = gym.spaces.Box(-1, 1, (1,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (1,), np.float32)


def test_get_batched_model_through_wrappers_and_vec_envs():
    maze = lambda: gym.make("AD3/Maze2-v1", step_size=0.07)  # noqa: E731
    candidates = [
        "AD3/Maze2-v1",
        maze(),
        Monitor(maze()),
        DummyVecEnv([maze]),
        VecNormalize(DummyVecEnv([lambda: Monitor(maze())])),
        VecMonitor(DummyVecEnv([maze])),
    ]
    default_step = inspect.signature(ContinuousMazeEnv).parameters["step_size"].default
    for env in candidates:
        model = get_batched_model(env)
        assert model.lines == 2 and model.step_size == (default_step if isinstance(env, str) else 0.07)
    assert isinstance(get_batched_model(DummyVecEnv([lambda: gym.make("Pendulum-v1")])), PendulumModel)
    # our envs hand out their own model: the env's step and the model share one kernel and one config
    env = gym.make("AD3/RobotArm3-v0")
    assert get_batched_model(env) is env.unwrapped.model


def test_get_batched_model_through_subproc_vec_env():
    venv = SubprocVecEnv([lambda: gym.make("AD3/RobotArm4-v0", hold_steps=9)], start_method="fork")
    try:
        model = get_batched_model(VecNormalize(venv))
        assert model.sections == 4 and model.hold_steps == 9
    finally:
        venv.close()


def test_no_batched_model_errors():
    for env in ("CartPole-v1", gym.make("CartPole-v1"), BareEnv(), DummyVecEnv([BareEnv])):
        with pytest.raises(NoBatchedModelError, match="batched_model"):
            get_batched_model(env)
    with pytest.raises(NoBatchedModelError, match="BareEnv"):
        get_batched_model(BareEnv())
    with pytest.raises(NoBatchedModelError):
        get_batched_model(object())
    assert issubclass(NoBatchedModelError, TypeError)


def test_register_batched_model():
    class MyEnv(BareEnv):
        g = 3.0

    class Sub(MyEnv):
        pass

    register_batched_model(MyEnv, lambda env: PendulumModel(g=env.g))
    assert get_batched_model(Monitor(Sub())).g == 3.0
    with pytest.raises(NoBatchedModelError):
        get_batched_model(BareEnv())
    with pytest.raises(TypeError):
        register_batched_model("MyEnv", lambda env: None)


# ----------------------------------------------------------------------------------------
# bad input
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", [*ENV_IDS, *GYM_IDS])
def test_bad_actions_raise_value_errors(env_id):
    model = get_batched_model(env_id)
    k = model.action_space.shape[0]
    states = model.sample_states(3, np.random.default_rng(0))
    with pytest.raises(ValueError, match="shape"):
        model.step(states, np.zeros((3, k + 1)))
    with pytest.raises(ValueError, match="shape"):
        model.step(states, np.zeros((2, k)))
    with pytest.raises(ValueError, match="shape"):
        model.step(states[0], np.zeros((1, k)))
    bad = np.zeros((3, k))
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        model.step(states, bad)
    bad[1, 0] = np.inf
    with pytest.raises(ValueError, match="NaN or inf"):
        model.step(states, bad)
    if env_id in GYM_IDS:
        return
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    for action in (np.zeros(k + 1, np.float32), np.zeros((1, k), np.float32), 0.5):
        with pytest.raises(ValueError, match="shape"):
            env.step(action)
    for value in (np.nan, np.inf, -np.inf):
        action = np.zeros(k, np.float32)
        action[-1] = value
        with pytest.raises(ValueError, match="NaN or inf"):
            env.step(action)
    with pytest.raises(ValueError, match="shape"):
        env.state = np.zeros(model.state_dim + 1)


def test_step_before_reset():
    with pytest.raises(gym.error.ResetNeeded):
        ContinuousMazeEnv().step(np.zeros(2, np.float32))


@pytest.mark.parametrize(
    "make, kwargs",
    [
        (RobotArmEnv, {"sections": 0}),
        (RobotArmEnv, {"sections": 1}),
        (RobotArmEnv, {"sections": 8}),
        (RobotArmEnv, {"sections": 2.5}),
        (RobotArmEnv, {"sections": True}),
        (RobotArmEnv, {"max_rotation": 0.0}),
        (RobotArmEnv, {"hold_steps": 0}),
        (RobotArmEnv, {"box_size": -0.1}),
        (RobotArmEnv, {"goal_speed": np.nan}),
        (ContinuousMazeEnv, {"lines": 4}),
        (ContinuousMazeEnv, {"lines": -1}),
        (ContinuousMazeEnv, {"lines": 1.0}),
        (ContinuousMazeEnv, {"step_size": 0.0}),
        (ContinuousMazeEnv, {"step_size": -0.1}),
        (ContinuousMazeEnv, {"jam_reward": np.inf}),
        (CartPoleContinuousEnv, {"force_mag": 0.0}),
        (CartPoleContinuousEnv, {"distance_weight": np.nan}),
        (CartPoleContinuousEnv, {"sample_max_steps": 0}),
        (AcrobotContinuousEnv, {"max_torque": -1.0}),
        (ContinuousMazeEnv, {"render_mode": "ansi"}),
    ],
)
def test_out_of_range_arguments(make, kwargs):
    name = next(iter(kwargs))
    with pytest.raises(ValueError, match=name):
        make(**kwargs)


def test_bad_arguments_through_gym_make():
    with pytest.raises(ValueError, match="sections"):
        gym.make("AD3/RobotArm2-v0", sections=8)


# ----------------------------------------------------------------------------------------
# rendering
# ----------------------------------------------------------------------------------------
def test_render_maze_and_arm():
    env = gym.make("AD3/Maze3-v1", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (500, 500, 3) and frame.dtype == np.uint8

    def pixel(x, y):  # world (y up) to image row/column (row 0 at the top)
        return frame[int((1 - y) * 499), int(x * 499)]

    assert (pixel(0.45, 0.25) == (128, 128, 128)).all()  # an obstacle cell of line 1
    assert (pixel(0.9, 0.25) == (255, 255, 255)).all()  # its gap
    assert (pixel(0.07, 0.93) == (235, 200, 40)).all()  # the goal
    env.close()

    arm = RobotArmEnv(sections=7, render_mode="rgb_array")
    arm.reset(seed=0)
    frame = arm.render()
    assert frame.shape == (500, 500, 3)
    assert ((frame == (235, 200, 40)).all(axis=2)).sum() > 50  # the goal box
    assert ((frame == (40, 160, 60)).all(axis=2)).sum() > 50  # joints
    for env_id in ("AD3/CartPoleContinuous-v0", "AD3/AcrobotContinuous-v0"):
        env = gym.make(env_id, render_mode="rgb_array")
        env.reset(seed=0)
        assert env.render().ndim == 3
        env.close()


# ----------------------------------------------------------------------------------------
# speed: the default suite counts work; wall-clock bounds are slow checks (benchmarks/env_speed.py measures)
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_batched_step_is_one_kernel_call_per_batch(env_id):
    """The batched model runs its kernel once per batch, on columns of all n states; the env once per step."""
    env = gym.make(env_id).unwrapped
    model = env.batched_model()
    calls = []
    transition = model.transition

    def counting(s, a, m, rng):
        calls.append((m, np.shape(s[0])))
        return transition(s, a, m, rng)

    model.transition = counting
    rng = np.random.default_rng(0)
    states = model.sample_states(200, rng)
    model.step(states, random_actions(model.action_space, 200, rng, overshoot=1.0))
    assert calls == [(ARRAY, (200,))]
    env.reset(seed=0)
    calls.clear()
    for _ in range(3):
        env.step(env.action_space.sample())
    assert calls == [(SCALAR, ())] * 3


def per_step_seconds(env_id, steps=3000):
    env = gym.make(env_id)
    env.reset(seed=0)
    actions = [env.action_space.sample() for _ in range(64)]
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        for i in range(steps):
            if env.step(actions[i & 63])[2]:
                env.reset()
        best = min(best, time.perf_counter() - start)
    return best / steps


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ["AD3/Maze3-v1", "AD3/RobotArm7-v0", "AD3/AcrobotContinuous-v0"])
def test_speed(env_id):
    single = per_step_seconds(env_id)
    # no slower than Pendulum-v1 (measured ~0.6-0.9x); 2x here so a busy machine does not fail it
    assert single < 2.0 * per_step_seconds("Pendulum-v1")
    model = get_batched_model(env_id)
    rng = np.random.default_rng(0)
    states = model.sample_states(200, rng)
    actions = random_actions(model.action_space, 200, rng, overshoot=1.0)
    start = time.perf_counter()
    for _ in range(20):
        model.step(states, actions)
    batched = (time.perf_counter() - start) / 20
    assert batched < 0.5 * 200 * single
