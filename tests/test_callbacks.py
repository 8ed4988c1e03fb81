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
    LAMBDA_FIELDS,
    OverestimationCallback,
    ParallelEvalCallback,
    discount_horizon,
    evaluate_parallel,
    make_parallel_eval_env,
    measure_overestimation,
    monte_carlo_returns,
    q_estimates,
    sample_states,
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


def test_lambda_distribution_over_the_value_states(ad3):
    """The quantiles and the shares near 0 and 1 are those of lambda(s) over the same states, by hand."""
    obs = get_batched_model(ad3.env).sample_observations(60, np.random.default_rng(1))
    result = measure_overestimation(ad3, get_batched_model(ad3.env), observations=obs, truth=False)
    with th.no_grad():
        lam = ad3.weight(th.as_tensor(obs)).numpy().ravel().astype(float)
    assert result["lambda_mean"] == pytest.approx(lam.mean(), rel=1e-6)
    assert result["lambda_q05"] == pytest.approx(np.quantile(lam, 0.05), rel=1e-6)
    assert result["lambda_q50"] == pytest.approx(np.median(lam), rel=1e-6)
    assert result["lambda_q95"] == pytest.approx(np.quantile(lam, 0.95), rel=1e-6)
    assert result["lambda_q05"] <= result["lambda_q25"] <= result["lambda_q75"] <= result["lambda_q95"]
    assert result["lambda_below_0_1"] == pytest.approx((lam < 0.1).mean())
    assert result["lambda_above_0_9"] == pytest.approx((lam > 0.9).mean())
    assert set(LAMBDA_FIELDS) <= set(result)


def test_estimate_of_tqc_is_the_mean_of_its_quantiles():
    sb3_contrib = pytest.importorskip("sb3_contrib")
    model = sb3_contrib.TQC(
        "MlpPolicy",
        "Pendulum-v1",
        learning_starts=10,
        policy_kwargs=dict(net_arch=[16, 16], n_critics=2, n_quantiles=5),
        seed=0,
        device="cpu",
    )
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


class _EndsAtChosenSteps(gym.Env):
    """Episodes whose length the reset seed chooses: terminated after ``length`` steps, unless the time
    limit cuts them first; an unseeded reset (``DummyVecEnv``'s automatic one) starts a 2-step episode, so
    an env that finished early finishes again while the others still run. The reward grows along the
    episode and depends on the action, so a step counted after the end, or a step of the next episode,
    changes the sums."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.length, self.t = (2 if seed is None else int(self.np_random.integers(2, 14))), 0
        return self._obs(), {}

    def _obs(self):
        return np.array([self.t, self.length], np.float32) / 10

    def step(self, action):
        self.t += 1
        reward = self.t + float(action[0])
        return self._obs(), reward, self.t >= self.length, False, {"t": self.t, "length": self.length}


def _chosen_steps_env():
    return gym.wrappers.TimeLimit(_EndsAtChosenSteps(), max_episode_steps=10)


def test_evaluate_parallel_ignores_steps_after_an_episode_ends():
    model = TD3("MlpPolicy", _chosen_steps_env(), **SMALL)
    n, seed = 6, 7
    result = evaluate_parallel(model, make_parallel_eval_env(_chosen_steps_env, n), seed=seed, info_keys=("t", "none"))
    returns, lengths, last_t, ended = [], [], [], []
    for i in range(n):
        env = _chosen_steps_env()
        obs, _ = env.reset(seed=seed + i)
        total, steps, done = 0.0, 0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            total, steps, done = total + reward, steps + 1, terminated or truncated
        returns.append(total)
        lengths.append(steps)
        last_t.append(info["t"])
        ended.append(terminated)
    # the case in the name happens: episodes end at different steps, some terminated, some cut at 10 steps
    assert len(set(lengths)) >= 3 and min(lengths) < 10 and lengths.count(10) >= 1
    assert 0 < sum(ended) < n  # terminated (MountainCar's flag) is told apart from the time limit's cut
    np.testing.assert_array_equal(result["terminated"], ended)
    assert result["terminated_fraction"] == pytest.approx(np.mean(ended))
    np.testing.assert_array_equal(result["lengths"], lengths)
    np.testing.assert_allclose(result["returns"], returns, rtol=1e-6)
    assert result["return_mean"] == pytest.approx(np.mean(returns)) and result["length_mean"] == np.mean(lengths)
    # info keys are read at each episode's own last step, not at a later episode's
    assert result["info_t"] == pytest.approx(np.mean(last_t))
    assert math.isnan(result["info_none"])


def test_evaluate_parallel_info_keys_of_the_cartpole():
    """Fig. 4's distance and average velocity: the means over episodes of their values at the last step."""
    env_id = "AD3/CartPoleContinuous-v0"
    model = TD3("MlpPolicy", env_id, **SMALL)
    keys = ("distance", "average_velocity")
    result = evaluate_parallel(model, make_parallel_eval_env(lambda: make_eval_env(env_id), 4), seed=0, info_keys=keys)
    finals, lengths = {key: [] for key in keys}, []
    for i in range(4):
        env = make_eval_env(env_id)
        obs, _ = env.reset(seed=i)
        done, steps = False, 0
        while not done:
            obs, _, terminated, truncated, info = env.step(model.predict(obs, deterministic=True)[0])
            done, steps = terminated or truncated, steps + 1
        lengths.append(steps)
        for key in keys:
            finals[key].append(info[key])
    assert len(set(lengths)) > 1  # the episodes end at different steps
    np.testing.assert_array_equal(result["lengths"], lengths)
    for key in keys:
        assert result[f"info_{key}"] == pytest.approx(np.mean(finals[key]), rel=1e-6)
        assert result[f"info_{key}"] > 0


def test_sample_states_sources_and_errors(td3):
    batched = get_batched_model(td3.env)
    held = td3.replay_buffer.observations[: td3.replay_buffer.size(), 0]
    obs, source = sample_states(td3, batched, 30, np.random.default_rng(0), source="buffer")
    assert source == "buffer" and obs.shape == (30, 3)
    assert all((held == row).all(axis=1).any() for row in obs)  # rows of the replay buffer ...
    assert len(np.unique(obs, axis=0)) == 30  # ... drawn without replacement
    # more states than the buffer holds: all of them, once each
    obs, _ = sample_states(td3, batched, 10_000, np.random.default_rng(0), source="buffer")
    assert len(obs) == td3.replay_buffer.size() == len(np.unique(obs, axis=0))
    assert sample_states(td3, batched, 30, np.random.default_rng(0))[1] == "buffer"  # auto, with a buffer
    # the model's IID states, for any algorithm
    obs, source = sample_states(td3, batched, 30, np.random.default_rng(1), source="model")
    assert source == "model"
    np.testing.assert_array_equal(obs, batched.observe(batched.sample_states(30, np.random.default_rng(1))))
    with pytest.raises(ValueError, match="source must be"):
        sample_states(td3, batched, 30, np.random.default_rng(0), source="replay")
    # an empty buffer: auto falls back to the model; asking for the buffer is an error
    empty = TD3("MlpPolicy", "Pendulum-v1", **SMALL)
    assert sample_states(empty, batched, 5, np.random.default_rng(0))[1] == "model"
    with pytest.raises(ValueError, match="empty"):
        sample_states(empty, batched, 5, np.random.default_rng(0), source="buffer")
    # the unbiased algorithms keep no past transitions
    uad3 = UAD3("MlpPolicy", "Pendulum-v1", n_samples=10, **SMALL)
    assert sample_states(uad3, batched, 5, np.random.default_rng(0))[1] == "model"
    with pytest.raises(ValueError, match="no replay buffer"):
        sample_states(uad3, batched, 5, np.random.default_rng(0), source="buffer")


def test_parallel_eval_callback_history():
    model = AD3("MlpPolicy", "Pendulum-v1", learning_starts=20, batch_size=16, **SMALL)
    callback = ParallelEvalCallback(lambda: make_eval_env("Pendulum-v1"), eval_freq=20, n_eval_episodes=2, seed=0)
    model.learn(60, callback=callback)
    assert [row["update"] for row in callback.history] == [20, 40]
    assert all(math.isfinite(row["return_mean"]) for row in callback.history)


def test_iid_observations_depend_on_seed_and_update_only():
    import numpy as np

    from sb3_ad3.common.callbacks import iid_observations
    from sb3_ad3.envs import get_batched_model

    batched = get_batched_model(gym.make("Pendulum-v1"))
    a = iid_observations(batched, 50, seed=3, update=500)
    np.testing.assert_array_equal(a, iid_observations(get_batched_model(gym.make("Pendulum-v1")), 50, 3, 500))
    assert not np.array_equal(a, iid_observations(batched, 50, 3, 1000))
    assert not np.array_equal(a, iid_observations(batched, 50, 4, 500))
    with pytest.raises(ValueError, match="n_states"):
        iid_observations(batched, 0, 3, 500)


def test_measure_overestimation_on_given_observations(monkeypatch):
    """Given states are the ones measured (subsampled without replacement when there are more)."""
    import numpy as np

    from sb3_ad3.common import callbacks
    from sb3_ad3.envs import get_batched_model

    env = gym.make("Pendulum-v1")
    model = TD3("MlpPolicy", env, policy_kwargs={"net_arch": [8]}, seed=0, device="cpu")
    batched = get_batched_model(env)
    obs = batched.sample_observations(30, np.random.default_rng(0))
    seen = []
    original = callbacks.q_estimates
    monkeypatch.setattr(callbacks, "q_estimates", lambda m, o, batch_size=10_000: seen.append(o) or original(m, o))
    result = callbacks.measure_overestimation(model, batched, 100, np.random.default_rng(1), observations=obs)
    np.testing.assert_array_equal(seen[-1], obs)
    assert result["n_states"] == 30
    direct = callbacks.q_estimates(model, obs)["estimate"].mean()
    assert result["estimate"] == pytest.approx(direct)
    result = callbacks.measure_overestimation(model, batched, 10, np.random.default_rng(1), observations=obs)
    assert result["n_states"] == 10 and len(np.unique(seen[-1], axis=0)) == 10
    assert all(any(np.array_equal(row, o) for o in obs) for row in seen[-1])
    with pytest.raises(ValueError, match="observations"):
        callbacks.measure_overestimation(model, batched, 10, observations=np.zeros((0, 3)))


def test_evaluate_parallel_records_the_visited_observations():
    import numpy as np

    from sb3_ad3.common.callbacks import evaluate_parallel, make_parallel_eval_env

    env = gym.make("Pendulum-v1")
    model = TD3("MlpPolicy", env, policy_kwargs={"net_arch": [8]}, seed=0, device="cpu")
    vec = make_parallel_eval_env(lambda: gym.make("Pendulum-v1", max_episode_steps=17), 3)
    result = evaluate_parallel(model, vec, seed=5, record_observations=True)
    assert result["observations"].shape == (int(result["lengths"].sum()), 3) == (51, 3)
    vec.seed(5)
    first = vec.reset()
    np.testing.assert_array_equal(result["observations"][:3], first)  # the first step's observations
    assert "observations" not in evaluate_parallel(model, vec, seed=5)


class _PushWithTheVelocity:
    """A hand-made MountainCar controller: full force in the direction the car moves (right when at rest). It
    reaches the flag from every start within Runout's 500 steps."""

    def get_vec_normalize_env(self):
        return None

    def predict(self, obs, deterministic=True):
        return np.where(obs[:, 1:2] >= 0, 1.0, -1.0).astype(np.float32), None


class _Still(_PushWithTheVelocity):
    def predict(self, obs, deterministic=True):
        return np.zeros((len(obs), 1), np.float32), None


def test_evaluate_parallel_counts_mountaincars_at_the_flag():
    vec_env = make_parallel_eval_env(lambda: make_eval_env("MountainCarContinuous-v0"), 4)
    reached = evaluate_parallel(_PushWithTheVelocity(), vec_env, seed=3)
    assert reached["terminated"].all() and reached["terminated_fraction"] == 1.0
    assert (reached["lengths"] < 500).all() and (reached["returns"] > 0).all()  # +100 at the flag
    still = evaluate_parallel(_Still(), vec_env, seed=3)
    assert not still["terminated"].any() and (still["lengths"] == 500).all()  # cut by Runout, not at the flag
