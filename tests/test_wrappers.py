"""The virtual agents step as the env they are given: its action and reward wrappers are composed with its
batched model (``get_batched_model``), and a wrapper that cannot be composed is refused by name."""

import copy
import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium.wrappers import (
    ClipAction,
    NormalizeReward,
    RescaleAction,
    TransformObservation,
    TransformReward,
)
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecFrameStack, VecNormalize

from sb3_ad3 import UAD3, UDDPG, UTD3
from sb3_ad3.common.callbacks import monte_carlo_returns
from sb3_ad3.envs import NoBatchedModelError, PendulumModel, get_batched_model
from sb3_ad3.envs.batched import UnsupportedWrapperError, WrappedBatchedModel

th.set_num_threads(1)

STATE = np.array([0.7, -1.3])  # Pendulum: (theta, theta_dot)
ONE_LOW, ONE_HIGH = np.float32(-1.0), np.float32(1.0)  # RescaleAction to [-1, 1] (float32 bounds, as the spaces)


def scaled_pendulum(env_id="Pendulum-v1"):
    """Actions in [-1, 1] (torque = 2 x action), rewards x 100."""
    return TransformReward(RescaleAction(gym.make(env_id), ONE_LOW, ONE_HIGH), lambda r: 100 * r)


def step_from(env, state, action):
    """The wrapped env's own step from ``state`` (set on the unwrapped env)."""
    env.reset(seed=0)
    env.unwrapped.state = np.array(state, dtype=np.float64)
    obs, reward, terminated, _, _ = env.step(action)
    return obs, reward, terminated


def test_composed_model_steps_as_the_wrapped_env():
    env = scaled_pendulum()
    model = get_batched_model(env)
    assert isinstance(model, WrappedBatchedModel) and isinstance(model.model, PendulumModel)
    assert model.wrappers == ("TransformReward", "RescaleAction")
    assert model.action_space == env.action_space == gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    assert model.g == 10.0  # the task's configuration is the env model's
    action = np.array([0.6], dtype=np.float32)
    obs, reward, _ = step_from(env, STATE, action)
    _, next_obs, rewards, _ = model.step(STATE[None], action[None])
    # gymnasium squares the float32 torque in float32: equal to float32 precision (tests/test_envs.py)
    np.testing.assert_allclose(next_obs[0], obs, rtol=1e-6, atol=1e-6)
    assert rewards[0] == pytest.approx(reward, rel=1e-6)
    # by hand: torque 2 x 0.6 = 1.2, reward -100 (theta^2 + 0.1 theta_dot^2 + 0.001 u^2)
    assert rewards[0] == pytest.approx(-100 * (0.7**2 + 0.1 * 1.3**2 + 0.001 * 1.2**2), rel=1e-6)


def test_composed_model_of_our_env_is_the_env_step_exactly():
    """Our envs' step is their model's kernel: through the wrappers too the two agree to the last bit of
    the observation and reward (the same arithmetic in float64)."""
    env = ClipAction(RescaleAction(gym.make("AD3/CartPoleContinuous-v0"), ONE_LOW, ONE_HIGH))
    env = TransformReward(env, lambda r: 0.5 * r - 1.0)
    model = get_batched_model(env)
    rng = np.random.default_rng(0)
    states = model.sample_states(20, rng)
    actions = rng.uniform(-1.5, 1.5, (20, 1)).astype(np.float32)  # beyond [-1, 1]: the force is clipped at 10
    _, next_obs, rewards, terminated = model.step(states, actions)
    for i in range(20):
        obs, reward, done = step_from(env, states[i], actions[i])
        np.testing.assert_allclose(next_obs[i], obs, rtol=1e-6, atol=1e-6)
        assert rewards[i] == pytest.approx(reward, rel=1e-9, abs=1e-9) and terminated[i] == done


def test_reward_wrappers_apply_innermost_first_and_frozen_normalize_reward_scales():
    inner = TransformReward(gym.make("Pendulum-v1"), lambda r: 2 * r)
    normalize = NormalizeReward(inner)
    normalize.update_running_mean = False
    normalize.return_rms.var = np.float64(3.0)
    env = TransformReward(normalize, lambda r: r + 1.0)
    raw = PendulumModel().step(STATE[None], np.array([[0.5]]))[2][0]
    reward = get_batched_model(env).step(STATE[None], np.array([[0.5]]))[2][0]
    assert reward == pytest.approx(2 * raw / math.sqrt(3.0 + 1e-8) + 1.0, rel=1e-12)
    assert reward == pytest.approx(step_from(env, STATE, np.array([0.5], np.float32))[1], rel=1e-6)


def test_uad3_virtual_transitions_are_the_wrapped_envs():
    env = scaled_pendulum()
    model = UAD3(
        "MlpPolicy", env, n_samples=16, policy_kwargs=dict(net_arch=[8], weight_net_arch=[4]), seed=0, device="cpu"
    )
    batched = model._batched_model
    assert batched.action_space == model.action_space  # the model's [-1, 1], not the torque's [-2, 2]
    rng = copy.deepcopy(model._virtual_rng)
    batch = model.sample_transitions()
    states = batched.sample_states(16, rng)  # the states the iteration drew
    np.testing.assert_array_equal(batch.observations.numpy(), batched.observe(states))
    env_actions = model.policy.unscale_action(batch.actions.numpy())  # what predict hands the env
    for i in range(16):
        obs, reward, done = step_from(env, states[i], env_actions[i])
        np.testing.assert_allclose(batch.next_observations[i].numpy(), obs, rtol=1e-6, atol=1e-6)
        assert batch.rewards[i].item() == pytest.approx(reward, rel=1e-6) and batch.dones[i].item() == done
    assert batch.rewards.min() < -50  # rewards x 100 (Pendulum's own are in [-16.3, 0])


def test_overestimation_returns_see_the_wrapped_rewards():
    """The bias measurement steps the same composed model: its one-step return (gamma 0) from a state is
    the wrapped env's reward for the greedy action."""
    env = scaled_pendulum()
    model = UTD3("MlpPolicy", env, n_samples=8, policy_kwargs=dict(net_arch=[8]), seed=0, device="cpu")
    batched = get_batched_model(model.get_env())
    returns = monte_carlo_returns(model, batched, STATE[None], np.random.default_rng(0), gamma=0.0)
    action, _ = model.predict(batched.observe(STATE[None]), deterministic=True)
    assert returns[0] == pytest.approx(step_from(env, STATE, action[0])[1], rel=1e-6)


def test_frozen_vec_normalize_scales_the_virtual_rewards():
    venv = VecNormalize(
        DummyVecEnv([lambda: gym.make("Pendulum-v1")]), norm_obs=False, norm_reward=True, training=False
    )
    venv.ret_rms.var = np.float64(4.0)
    model = UDDPG("MlpPolicy", venv, n_samples=16, policy_kwargs=dict(net_arch=[8]), seed=0, device="cpu")
    rng = copy.deepcopy(model._virtual_rng)
    batch = model.sample_transitions()
    states = model._batched_model.sample_states(16, rng)
    raw = PendulumModel().step(states, model.policy.unscale_action(batch.actions.numpy()))[2]
    expected = np.clip(raw / np.sqrt(4.0 + venv.epsilon), -venv.clip_reward, venv.clip_reward)
    np.testing.assert_allclose(batch.rewards.numpy().ravel(), expected, rtol=1e-6)
    venv.training = True  # statistics that learn from episodes the virtual agents do not have
    with pytest.raises(ValueError, match="training=False"):
        model.sample_transitions()


class StickyAction(gym.ActionWrapper):
    """Repeats the previous action half of the time: state the batched model cannot know."""

    def __init__(self, env):
        super().__init__(env)
        self.last = None

    def action(self, action):
        self.last = action if self.last is None or np.random.random() < 0.5 else self.last
        return self.last


@pytest.mark.parametrize(
    "wrap, name",
    [
        (lambda env: NormalizeReward(env), "NormalizeReward"),
        (lambda env: StickyAction(env), "StickyAction"),
        (lambda env: TransformObservation(env, lambda obs: 2 * obs, env.observation_space), "TransformObservation"),
    ],
)
@pytest.mark.parametrize("algo", [UAD3, UDDPG])
def test_wrappers_it_cannot_compose_are_refused_by_name(algo, wrap, name):
    env = Monitor(wrap(gym.make("Pendulum-v1")))
    with pytest.raises(
        UnsupportedWrapperError,
        match=f"{algo.__name__} cannot sample IID virtual agents: the environment is wrapped in {name}",
    ):
        algo("MlpPolicy", env)
    assert issubclass(UnsupportedWrapperError, NoBatchedModelError)


def test_vec_env_wrappers():
    with pytest.raises(UnsupportedWrapperError, match="VecFrameStack"):
        get_batched_model(VecFrameStack(DummyVecEnv([lambda: gym.make("Pendulum-v1")]), 2))
    model = get_batched_model(VecNormalize(DummyVecEnv([scaled_pendulum])))
    assert isinstance(model, WrappedBatchedModel) and model.wrappers == ("TransformReward", "RescaleAction")


def test_subproc_vec_env_wrappers_stay_in_the_worker():
    rescaled = lambda: Monitor(RescaleAction(gym.make("Pendulum-v1"), ONE_LOW, ONE_HIGH))  # noqa: E731
    venv = SubprocVecEnv([rescaled], start_method="fork")
    try:
        with pytest.raises(UnsupportedWrapperError, match=r"wrapped in RescaleAction.*DummyVecEnv"):
            get_batched_model(venv)
    finally:
        venv.close()
    venv = SubprocVecEnv([lambda: Monitor(gym.make("Pendulum-v1", g=3.0))], start_method="fork")
    try:
        model = get_batched_model(venv)  # Monitor and gym.make's wrappers are skipped
        assert isinstance(model, PendulumModel) and model.g == 3.0
    finally:
        venv.close()


def test_time_limits_are_skipped_rl_zoos_too():
    """RL-Zoo replaces gymnasium's TimeLimit by its PatchedTimeLimit (a subclass that only reports truncations
    differently): the zoo's envs have it, here and in worker processes."""
    gym_patches = pytest.importorskip("rl_zoo3.gym_patches")

    def make():
        return Monitor(gym_patches.PatchedTimeLimit(gym.make("Pendulum-v1", g=4.0).unwrapped, max_episode_steps=5))

    assert isinstance(get_batched_model(make()), PendulumModel)
    venv = SubprocVecEnv([make], start_method="fork")
    try:
        assert get_batched_model(venv).g == 4.0
    finally:
        venv.close()
