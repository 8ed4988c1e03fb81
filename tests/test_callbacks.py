"""The evaluation callbacks: parallel test episodes and the overestimation measurement (value estimate vs
Monte-Carlo return), on SB3's TD3, sb3-contrib's TQC and on AD3/UAD3."""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import TD3

from sb3_ad3 import AD3, UAD3
from sb3_ad3.common.callbacks import (
    OverestimationCallback,
    ParallelEvalCallback,
    discount_horizon,
    evaluate_parallel,
    make_parallel_eval_env,
    measure_overestimation,
    monte_carlo_returns,
    q_estimates,
)
from sb3_ad3.envs import get_batched_model, make_eval_env

th.set_num_threads(1)

SMALL = dict(policy_kwargs=dict(net_arch=[16, 16]), seed=0, device="cpu")


@pytest.fixture(scope="module")
def td3():
    model = TD3("MlpPolicy", "Pendulum-v1", learning_starts=50, batch_size=32, **SMALL)
    model.learn(120)
    return model


@pytest.fixture(scope="module")
def ad3():
    model = AD3("MlpPolicy", "Pendulum-v1", learning_starts=50, batch_size=32, **SMALL)
    model.learn(120)
    return model


def test_discount_horizon():
    assert discount_horizon(0.9) == 66  # 0.9**65 = 1.06e-3, 0.9**66 = 0.96e-3
    assert 0.9**66 < 1e-3 <= 0.9**65
    assert discount_horizon(0.0) == 1
    assert discount_horizon(1.0, max_horizon=123) == 123
    with pytest.raises(ValueError):
        discount_horizon(1.5)


def _hand_rolled_return(model, state, gamma, horizon):
    """The discounted return of the deterministic policy from ``state`` through the real env's step."""
    env = gym.make("Pendulum-v1").unwrapped
    env.reset(seed=0)
    env.state = np.array(state, dtype=np.float64)
    obs = env._get_obs()
    total = 0.0
    for t in range(horizon):
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, _, _ = env.step(action)
        total += gamma**t * reward
        if terminated:
            break
    return total


@pytest.mark.parametrize("fixture", ["td3", "ad3"])
def test_monte_carlo_return_equals_a_hand_rolled_rollout(fixture, request):
    model = request.getfixturevalue(fixture)
    batched = get_batched_model(model.env)
    states = batched.sample_states(4, np.random.default_rng(1))
    returns = monte_carlo_returns(model, batched, states, np.random.default_rng(2), gamma=0.9)
    for state, value in zip(states, returns, strict=False):
        assert value == pytest.approx(_hand_rolled_return(model, state, 0.9, 66), rel=1e-4, abs=1e-4)


def test_monte_carlo_with_gamma_zero_is_the_first_reward(td3):
    batched = get_batched_model(td3.env)
    states = batched.sample_states(5, np.random.default_rng(3))
    obs = batched.observe(states)
    actions, _ = td3.predict(obs, deterministic=True)
    _, _, rewards, _ = batched.step(states, actions)
    returns = monte_carlo_returns(td3, batched, states, np.random.default_rng(0), gamma=0.0)
    np.testing.assert_allclose(returns, rewards, rtol=1e-5)


def test_estimate_of_td3_is_q1_at_the_policy_action(td3):
    obs = get_batched_model(td3.env).sample_observations(50, np.random.default_rng(0))
    values = q_estimates(td3, obs)
    with th.no_grad():
        o = th.as_tensor(obs)
        a = td3.actor(o)
        q1, q2 = td3.critic(o, a)
    np.testing.assert_allclose(values["estimate"], q1.numpy().ravel(), rtol=1e-5)
    np.testing.assert_allclose(values["q2"], q2.numpy().ravel(), rtol=1e-5)
    np.testing.assert_allclose(values["q_min"], th.min(q1, q2).numpy().ravel(), rtol=1e-5)


def test_estimate_of_ad3_is_the_combined_value(ad3):
    obs = get_batched_model(ad3.env).sample_observations(50, np.random.default_rng(0))
    values = q_estimates(ad3, obs)
    with th.no_grad():
        o = th.as_tensor(obs)
        q1, q2 = ad3.critic(o, ad3.actor(o))
        lam = ad3.weight(o)
        combined = (1 - lam) * q1 + lam * q2
    np.testing.assert_allclose(values["estimate"], combined.numpy().ravel(), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(values["lambda"], lam.numpy().ravel(), rtol=1e-6)
    np.testing.assert_allclose(values["q1"], q1.numpy().ravel(), rtol=1e-5)


def test_estimate_of_tqc_is_the_mean_of_its_quantiles():
    sb3_contrib = pytest.importorskip("sb3_contrib")
    model = sb3_contrib.TQC("MlpPolicy", "Pendulum-v1", learning_starts=10,
                            policy_kwargs=dict(net_arch=[16, 16], n_critics=2, n_quantiles=5), seed=0, device="cpu")
    obs = get_batched_model(model.env).sample_observations(20, np.random.default_rng(0))
    values = q_estimates(model, obs)
    with th.no_grad():
        o = th.as_tensor(obs)
        quantiles = model.critic(o, model.actor(o, deterministic=True))
    np.testing.assert_allclose(values["estimate"], quantiles.mean(dim=(1, 2)).numpy(), rtol=1e-5)
    assert "q2" in values and "q3" not in values


def test_measure_overestimation_uses_the_same_states(td3):
    batched = get_batched_model(td3.env)
    result = measure_overestimation(td3, batched, n_states=40, rng=np.random.default_rng(5))
    # the replay buffer holds 120 transitions, so 40 of them are used
    assert result["n_states"] == 40
    assert result["bias"] == pytest.approx(result["estimate"] - result["true_return"])
    assert result["bias_min"] == pytest.approx(result["q_min"] - result["true_return"])
    # redo it by hand with the same random stream
    rng = np.random.default_rng(5)
    buffer = td3.replay_buffer
    flat = buffer.observations[: buffer.size()].reshape(buffer.size(), -1)
    obs = flat[rng.choice(buffer.size(), size=40, replace=False)]
    with th.no_grad():
        q1 = td3.critic.q1_forward(th.as_tensor(obs), td3.actor(th.as_tensor(obs))).numpy()
    assert result["estimate"] == pytest.approx(float(q1.mean()), rel=1e-5)
    true = monte_carlo_returns(td3, batched, batched.states_from_observations(obs), rng)
    assert result["true_return"] == pytest.approx(float(true.mean()), rel=1e-6)


def test_callback_on_td3_every_n_updates():
    model = TD3("MlpPolicy", "Pendulum-v1", learning_starts=50, batch_size=32, **SMALL)
    callback = OverestimationCallback(eval_freq=50, n_states=30, seed=0)
    model.learn(200, callback=callback)
    # 150 updates: measured at 50, 100 and 150 (the last at the end of training)
    assert [row["update"] for row in callback.history] == [50, 100, 150]
    assert all(math.isfinite(row["bias"]) and row["n_states"] == 30 for row in callback.history)


def test_callback_on_uad3_samples_model_states():
    model = UAD3("MlpPolicy", "Pendulum-v1", n_samples=20, **SMALL)
    callback = OverestimationCallback(gym.make("Pendulum-v1"), eval_freq=5, n_states=25, seed=0)
    model.learn(20 * 10, callback=callback)
    assert [row["update"] for row in callback.history] == [5, 10]
    assert all(row["n_states"] == 25 and "lambda_mean" in row for row in callback.history)


def test_evaluate_parallel_equals_episodes_one_by_one(td3):
    vec_env = make_parallel_eval_env(lambda: make_eval_env("Pendulum-v1"), 3)
    result = evaluate_parallel(td3, vec_env, seed=10)
    for i in range(3):
        env = make_eval_env("Pendulum-v1")
        obs, _ = env.reset(seed=10 + i)
        total, done = 0.0, False
        while not done:
            action, _ = td3.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += reward
            done = terminated or truncated
        assert result["returns"][i] == pytest.approx(total, rel=1e-5)
    assert result["length_mean"] == 100  # Table 1's Runout for Pendulum


def test_evaluate_parallel_ignores_steps_after_an_episode_ends():
    model = TD3("MlpPolicy", "AD3/Maze1-v1", learning_starts=10, **SMALL)
    vec_env = make_parallel_eval_env(lambda: make_eval_env("AD3/Maze1-v1"), 4)
    result = evaluate_parallel(model, vec_env, seed=0)
    assert np.all(result["lengths"] <= 100)


def test_parallel_eval_callback_history():
    model = AD3("MlpPolicy", "Pendulum-v1", learning_starts=20, batch_size=16, **SMALL)
    callback = ParallelEvalCallback(lambda: make_eval_env("Pendulum-v1"), eval_freq=20, n_eval_episodes=2, seed=0)
    model.learn(60, callback=callback)
    assert [row["update"] for row in callback.history] == [20, 40]
    assert all(math.isfinite(row["return_mean"]) for row in callback.history)
