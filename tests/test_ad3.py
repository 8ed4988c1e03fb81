"""AD3 keeps SB3's contract (mirrors SB3's own per-algorithm tests) and refuses bad input."""

import io
import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import TD3
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_ad3 import AD3, UAD3, UDDPG, UTD3, DecayingNormalActionNoise
from sb3_ad3.ad3.policies import AD3Policy

SMALL = dict(net_arch=[16, 16], weight_net_arch=[8])


def small_ad3(env="Pendulum-v1", **kwargs) -> AD3:
    kwargs.setdefault("policy_kwargs", SMALL)
    kwargs.setdefault("learning_starts", 50)
    kwargs.setdefault("batch_size", 32)
    kwargs.setdefault("seed", 0)
    return AD3(kwargs.pop("policy", "MlpPolicy"), env, device="cpu", **kwargs)


@pytest.mark.parametrize(
    "noise",
    [
        None,
        NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)),
        OrnsteinUhlenbeckActionNoise(np.zeros(1), 0.1 * np.ones(1)),
        DecayingNormalActionNoise(1.0, decay=0.99, action_space=spaces.Box(-2, 2, (1,))),
    ],
)
def test_learn_with_noise(noise):
    model = small_ad3(action_noise=noise)
    model.learn(120)
    assert model._n_updates > 0
    if isinstance(noise, DecayingNormalActionNoise):
        # 1.0 in env units = 0.5 in the scaled space (half-range 2), decayed per update
        np.testing.assert_allclose(noise.sigma, 0.5 * 0.99**model._n_updates)


def test_n_step_returns():
    """With n_steps=3 each sampled transition carries its own discount gamma**k (k <= 3 steps summed), and
    the critics' targets of eqs. 3, 4 use it: r_k + (1 - done) gamma**k Q'_i(s_k, mu'(s_k))."""
    # gamma 0.9: gamma**3 is far enough from gamma for the last check to tell the two targets apart
    model = small_ad3(n_steps=3, gamma=0.9)
    assert type(model.replay_buffer).__name__ == "NStepReplayBuffer"
    model.learn(80)
    assert model._n_updates > 0
    batch = model.replay_buffer.sample(64)
    discounts = batch.discounts.numpy().ravel()
    powers = np.log(discounts) / np.log(model.gamma)
    np.testing.assert_allclose(powers, np.rint(powers), atol=1e-4)
    assert set(np.rint(powers).astype(int)) <= {1, 2, 3} and (np.rint(powers) == 3).mean() > 0.5
    # the critic losses of one update, against targets computed by hand with the networks before it
    with th.no_grad():
        for q_net in model.critic_target.q_networks:
            q_net[-1].bias.sub_(30.0)  # target values of a trained critic's size, not ~0
        next_q1, next_q2 = model.critic_target(batch.next_observations, model.actor_target(batch.next_observations))
        q1, q2 = model.critic(batch.observations, batch.actions)
        not_done = 1.0 - batch.dones
        y1 = batch.rewards + not_done * batch.discounts * next_q1
        y2 = batch.rewards + not_done * batch.discounts * next_q2
        one_step = batch.rewards + not_done * model.gamma * next_q1  # what ignoring the discounts would give
    stats = model.update(batch)
    assert stats.critic1_loss.item() == pytest.approx(((q1 - y1) ** 2).mean().item(), rel=1e-5)
    assert stats.critic2_loss.item() == pytest.approx(((q2 - y2) ** 2).mean().item(), rel=1e-5)
    assert stats.critic1_loss.item() != pytest.approx(((q1 - one_step) ** 2).mean().item(), rel=0.1)


def test_logger_records_the_train_keys():
    noise = DecayingNormalActionNoise(0.5, decay=0.99)
    model = small_ad3(action_noise=noise)
    model.learn(100)
    logged = model.logger.name_to_value
    for key in (
        "train/critic1_loss",
        "train/critic2_loss",
        "train/q1_mean",
        "train/q2_mean",
        "train/actor_loss",
        "train/weight_loss",
        "train/weight_mean",
        "train/weight_std",
        "train/sign_positive_frac",
        "train/exploration_std",
        "train/n_updates",
    ):
        assert key in logged, key
    # no dump yet (episodes of 200 steps): the values cover the 50 updates since learning started
    assert logged["train/n_updates"] == model._n_updates == 50
    # no action space: sigma 0.5 is in the scaled space, so 0.5 x Pendulum's half-range 2 in torque units
    assert logged["train/exploration_std"] == pytest.approx(2 * 0.5 * 0.99**50)
    assert logged["train/exploration_std_scaled"] == pytest.approx(0.5 * 0.99**50)
    assert logged["train/critic_loss"] == pytest.approx(logged["train/critic1_loss"] + logged["train/critic2_loss"])


def test_exploration_std_is_logged_in_action_units_at_its_floor():
    """A floor given in action units is logged as given, not as the scaled space's half of it."""
    box = spaces.Box(-2, 2, (1,))
    noise = DecayingNormalActionNoise(1.0, decay=0.5, min_sigma=0.1, action_space=box)  # 1 torque, floor 0.1
    model = small_ad3(action_noise=noise, learning_starts=20)
    model.learn(40)  # 20 updates: 1 x 0.5**20 is far below the floor
    assert model.logger.name_to_value["train/exploration_std"] == pytest.approx(0.1)
    assert model.logger.name_to_value["train/exploration_std_scaled"] == pytest.approx(0.05)


def test_weight_and_sign_statistics_average_over_updates(tmp_path):
    from stable_baselines3.common.logger import configure

    model = small_ad3(learning_starts=20)
    model.set_logger(configure(str(tmp_path), ["log", "csv"]))
    seen = []
    update = model.update

    def recording_update(data, update_policy=True):
        stats = update(data, update_policy)
        seen.append((stats.sign_positive.item(), stats.weight_mean.item()))
        return stats

    model.update = recording_update
    model.learn(120, log_interval=1000)  # no dump: the logged values cover every update
    logged = model.logger.name_to_value
    signs, weights = np.array(seen).T
    assert len(seen) == model._n_updates == 100
    assert logged["train/sign_positive_frac"] == pytest.approx(signs.mean())
    assert logged["train/weight_mean"] == pytest.approx(weights.mean(), rel=1e-5)
    model.logger.dump()  # and the averaged keys reach every output format
    assert "train/weight_mean" not in model.logger.name_to_value


def test_save_load_round_trip(tmp_path):
    model = small_ad3(action_noise=DecayingNormalActionNoise(0.3))
    model.learn(150)
    obs = np.stack([model.observation_space.sample() for _ in range(10)])
    actions, _ = model.predict(obs, deterministic=True)
    params = {k: v.clone() for k, v in model.policy.state_dict().items()}
    weight_opt = model.weight.optimizer.state_dict()
    model.save(tmp_path / "ad3")
    model.save_replay_buffer(tmp_path / "buffer")

    loaded = AD3.load(tmp_path / "ad3", env=gym.make("Pendulum-v1"), device="cpu")
    for key, value in loaded.policy.state_dict().items():
        th.testing.assert_close(value, params[key], msg=key)
    np.testing.assert_allclose(loaded.predict(obs, deterministic=True)[0], actions)
    # The weight head's optimizer state came back too
    assert len(loaded.weight.optimizer.state_dict()["state"]) == len(weight_opt["state"]) > 0
    assert loaded.sign_rule == model.sign_rule and loaded.policy_delay == model.policy_delay
    # Learning continues, with the replay buffer reloaded
    loaded.load_replay_buffer(tmp_path / "buffer")
    assert loaded.replay_buffer.size() == model.replay_buffer.size()
    n_updates = loaded._n_updates
    loaded.learn(60, reset_num_timesteps=False)
    assert loaded._n_updates > n_updates


def test_policy_save_and_load(tmp_path):
    model = small_ad3(policy_kwargs=dict(net_arch=[8], weight_net_arch=[4], weight_type="scalar"))
    model.learn(60)
    model.policy.save(tmp_path / "policy.pth")
    policy = AD3Policy.load(tmp_path / "policy.pth")
    obs = model.observation_space.sample()[None]
    np.testing.assert_allclose(policy.predict(obs)[0], model.policy.predict(obs)[0])
    assert policy.weight_type == "scalar"
    th.testing.assert_close(policy.weight(th.as_tensor(obs)), model.weight(th.as_tensor(obs)))


def test_predict_shapes():
    model = small_ad3()
    obs, _ = model.env.envs[0].reset(seed=0)
    action, state = model.predict(obs)
    assert action.shape == (1,) and state is None
    vec_env = make_vec_env("Pendulum-v1", n_envs=2, seed=0)
    actions, _ = model.predict(vec_env.reset())
    assert actions.shape == (2, 1)
    assert np.all(np.abs(actions) <= 2.0)


def test_same_seed_same_results():
    def run() -> tuple[np.ndarray, float, list[float]]:
        env = gym.make("Pendulum-v1", max_episode_steps=50)
        model = small_ad3(env, action_noise=DecayingNormalActionNoise(0.5), seed=7)
        model.learn(200)
        obs = np.linspace(-1, 1, 9, dtype=np.float32).reshape(3, 3)
        returns = [info["r"] for info in model.ep_info_buffer]
        critic_loss = float(model.logger.name_to_value["train/critic1_loss"])
        return model.predict(obs, deterministic=True)[0], critic_loss, returns

    (a1, l1, r1), (a2, l2, r2) = run(), run()
    np.testing.assert_array_equal(a1, a2)
    assert l1 == l2
    assert len(r1) == 4 and r1 == r2  # the same episode returns


def test_multi_env_gradient_steps_minus_one():
    env = make_vec_env("Pendulum-v1", n_envs=2, seed=0)
    model = small_ad3(env, gradient_steps=-1, train_freq=2, action_noise=DecayingNormalActionNoise(0.3))
    model.learn(150)
    # gradient_steps=-1: as many updates as env steps (2 envs x 2 steps = 4 per rollout), from the
    # first rollout that ends past learning_starts
    first_trained = (model.learning_starts // 4 + 1) * 4
    assert model._n_updates == model.num_timesteps - first_trained + 4


def test_dict_observations():
    env = DummyVecEnv([lambda: _continuous_multi_obs_env()])
    model = small_ad3(env, policy="MultiInputPolicy", buffer_size=200)
    model.learn(80)
    obs = env.reset()
    action, _ = model.predict(obs)
    assert action.shape == (1, 2)


def _continuous_multi_obs_env() -> gym.Env:
    class ContinuousMultiObs(gym.Env):
        observation_space = spaces.Dict(
            {"position": spaces.Box(-1, 1, (3,), np.float32), "velocity": spaces.Box(-5, 5, (2,), np.float32)}
        )
        action_space = spaces.Box(-1, 1, (2,), np.float32)

        def reset(self, seed=None, options=None):
            super().reset(seed=seed)
            return self.observation_space.sample(), {}

        def step(self, action):
            return self.observation_space.sample(), float(-np.sum(action**2)), False, False, {}

    return ContinuousMultiObs()


def test_shared_features_extractor_learns_from_the_actor():
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    class LinearFeatures(BaseFeaturesExtractor):
        def __init__(self, observation_space):
            super().__init__(observation_space, features_dim=8)
            self.linear = th.nn.Linear(3, 8)

        def forward(self, obs):
            return th.relu(self.linear(obs))

    model = small_ad3(
        policy_kwargs=dict(
            net_arch=[8], weight_net_arch=[4], share_features_extractor=True, features_extractor_class=LinearFeatures
        )
    )
    shared = model.actor.features_extractor.linear.weight
    assert model.critic.features_extractor is model.actor.features_extractor
    before = shared.detach().clone()
    model.learn(100)
    assert not th.equal(shared, before)  # trained by the actor loss (SB3's convention)
    assert all(p.requires_grad for p in model.policy.parameters())
    # every parameter soft-updated once per update, the shared one included
    assert len({id(p) for p in model._polyak_online}) == len(model._polyak_online)


def test_targets_in_eval_mode():
    model = small_ad3()
    model.learn(60)
    for target in (model.actor_target, model.critic_target, model.weight_target):
        assert not target.training
    model.policy.set_training_mode(True)
    assert model.weight.training and model.actor.training and model.critic.training
    assert not model.weight_target.training


def test_cnn_policy_builds_and_predicts():
    class ImageEnv(gym.Env):
        observation_space = spaces.Box(0, 255, (36, 36, 1), np.uint8)
        action_space = spaces.Box(-1, 1, (2,), np.float32)

        def reset(self, seed=None, options=None):
            super().reset(seed=seed)
            return self.observation_space.sample(), {}

        def step(self, action):
            return self.observation_space.sample(), 0.0, False, False, {}

    model = AD3(
        "CnnPolicy",
        ImageEnv(),
        buffer_size=100,
        learning_starts=10,
        batch_size=4,
        policy_kwargs=dict(net_arch=[8], weight_net_arch=[4]),
        device="cpu",
    )
    model.learn(20)
    assert model.predict(ImageEnv().observation_space.sample())[0].shape == (2,)


def test_tensorboard_and_progress_bar(tmp_path, monkeypatch):
    pytest.importorskip("tqdm")
    pytest.importorskip("rich")
    event_accumulator = pytest.importorskip("tensorboard.backend.event_processing.event_accumulator")
    from stable_baselines3.common.callbacks import ProgressBarCallback

    counts = []
    end = ProgressBarCallback._on_training_end

    def record_then_end(self):
        counts.append((self.pbar.n, self.pbar.total))
        end(self)

    monkeypatch.setattr(ProgressBarCallback, "_on_training_end", record_then_end)
    env = gym.make("Pendulum-v1", max_episode_steps=30)
    model = small_ad3(env, tensorboard_log=str(tmp_path), learning_starts=20)
    model.learn(40, progress_bar=True, log_interval=1)  # one episode of 30 steps: one dump
    assert counts == [(40, 40)]  # the bar counted every env step
    (run,) = tmp_path.iterdir()
    assert run.name == "AD3_1"
    events = event_accumulator.EventAccumulator(str(run))
    events.Reload()
    tags = events.Tags()["scalars"]
    for tag in ("train/critic1_loss", "train/actor_loss", "train/weight_mean", "rollout/ep_rew_mean"):
        assert tag in tags, tag
    (point,) = events.Scalars("train/actor_loss")
    assert point.step == 30 and math.isfinite(point.value)


# ----- the weight head -----


def test_weight_starts_mid_range():
    model = small_ad3()
    obs = th.as_tensor(np.stack([model.observation_space.sample() for _ in range(256)]))
    weight = model.weight(obs)
    assert th.all((weight > 0.4) & (weight < 0.6))


def test_clip_gradient_passes_back_inward_only():
    from sb3_ad3.ad3.policies import squash_weight

    raw = th.tensor([-0.5, 0.5, 1.5], requires_grad=True)
    lam = squash_weight(raw, "clip")
    assert lam.tolist() == [0.0, 0.5, 1.0]  # the forward is the paper's clipping
    # d/draw of sum(lam * g): with g = +1 descent lowers lam, with g = -1 it raises lam
    (grad_pos,) = th.autograd.grad((lam * th.ones(3)).sum(), raw)
    assert grad_pos.tolist() == [0.0, 1.0, 1.0]  # below 0, lowering further is blocked; above 1 it may come back
    lam = squash_weight(raw, "clip")
    (grad_neg,) = th.autograd.grad((lam * -th.ones(3)).sum(), raw)
    assert grad_neg.tolist() == [-1.0, -1.0, 0.0]


@pytest.mark.parametrize("squash", ["clip", "sigmoid"])
def test_weight_does_not_stick_at_a_bound(squash):
    """Drive lambda to 0 for many steps (as eq. 7 does when Q2 > Q1 and Sign = 1), then flip the
    sign: lambda must move back. A plain clamp would leave it at exactly 0 with zero gradient."""
    from sb3_ad3.ad3.policies import WeightNetwork

    obs_space = spaces.Box(-1, 1, (3,), np.float32)
    net = WeightNetwork(obs_space, spaces.Box(-1, 1, (1,)), [16], th.nn.Flatten(), 3, squash=squash)
    opt = th.optim.Adam(net.parameters(), lr=1e-2)
    obs = th.rand(64, 3) * 2 - 1
    q1, q2 = th.zeros(64, 1), th.ones(64, 1)  # Q2 > Q1 everywhere

    def steps(sign: float, n: int) -> float:
        for _ in range(n):
            loss = sign * th.lerp(q1, q2, net(obs)).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        return net(obs).mean().item()

    assert steps(1.0, 400) < 0.02  # pushed to the lower bound
    # and back once the sign flips: within a few steps with the clip (the raw output never strays
    # far past the bound), more slowly with the saturated sigmoid, but never frozen
    assert steps(-1.0, 30 if squash == "clip" else 400) > 0.1


# ----- bad input -----


@pytest.mark.parametrize("cls", [AD3, UAD3, UDDPG, UTD3])
def test_discrete_action_space_refused(cls):
    with pytest.raises(ValueError, match=f"{cls.__name__} needs a continuous \\(Box\\) action space") as error:
        cls("MlpPolicy", "CartPole-v1")
    assert isinstance(error.value, AssertionError)  # what SB3 raises for the same mistake, still caught as before
    assert "Discrete(2)" in str(error.value)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(tau=-0.01), "tau"),  # tau = 0 is allowed, as in SB3 (the targets stay put)
        (dict(tau=1.5), "tau"),
        (dict(gamma=-0.1), "gamma"),
        (dict(gamma=1.01), "gamma"),
        (dict(learning_rate=0.0), "learning_rate"),
        (dict(learning_rate=-1e-3), "learning_rate"),
        (dict(learning_rate=lambda _: -1.0), "learning_rate"),
        (dict(weight_learning_rate=0.0), "weight_learning_rate"),
        (dict(batch_size=0), "batch_size"),
        (dict(policy_delay=0), "policy_delay"),
        (dict(sign_rule="nope"), "sign_rule"),
        (dict(target_policy_noise=-0.1), "target_policy_noise"),
        (dict(target_policy_noise=0.2), "target_noise_clip"),
        (dict(policy_kwargs=dict(weight_init=1.5)), "weight_init"),
        (dict(policy_kwargs=dict(weight_squash="tanh")), "weight_squash"),
        (dict(policy_kwargs=dict(n_critics=3)), "two critics"),
    ],
)
def test_invalid_hyperparameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        AD3("MlpPolicy", "Pendulum-v1", **kwargs)


class _BadEnv(gym.Env):
    observation_space = spaces.Box(-1, 1, (2,), np.float32)
    action_space = spaces.Box(-1, 1, (1,), np.float32)

    def __init__(self, bad: str):
        self.bad, self.t = bad, 0

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(2, np.float32), {}

    def step(self, action):
        self.t += 1
        obs = np.zeros(2, np.float32)
        reward = 0.0
        if self.t == 5:
            if self.bad == "obs":
                obs[0] = np.nan
            else:
                reward = float("inf")
        return obs, reward, False, self.t >= 20, {}


@pytest.mark.parametrize("bad, match", [("obs", "non-finite observation"), ("reward", "non-finite reward")])
def test_nan_in_observations_or_rewards(bad, match):
    model = small_ad3(_BadEnv(bad))
    with pytest.raises(ValueError, match=match):
        model.learn(20)
    assert model.replay_buffer.size() < 5  # nothing non-finite was stored


def test_file_saved_by_another_algorithm(tmp_path):
    TD3("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[8])).save(tmp_path / "td3")
    with pytest.raises(ValueError, match="networks \\(TD3Policy\\) are not AD3's"):
        AD3.load(tmp_path / "td3")


def test_corrupt_save_file(tmp_path):
    """A file that is no Stable-Baselines3 archive, or half of one: SB3's own errors (the file is read once)."""
    model = small_ad3()
    model.save(tmp_path / "ad3.zip")
    data = (tmp_path / "ad3.zip").read_bytes()
    (tmp_path / "broken.zip").write_bytes(data[: len(data) // 2])
    with pytest.raises((ValueError, AssertionError), match=r"zip|No data found"):
        AD3.load(tmp_path / "broken.zip")
    with pytest.raises(ValueError, match="zip"):
        AD3.load(io.BytesIO(b"not a zip file"))


def test_a_net_arch_mismatch_is_named_not_called_corrupt(tmp_path):
    """A readable file whose networks do not fit the model built to hold them: a size mismatch, not a corrupt
    file."""
    model = small_ad3()
    model.save(tmp_path / "ad3.zip")
    with pytest.raises(ValueError, match="do not match") as caught:
        AD3.load(tmp_path / "ad3.zip", custom_objects={"policy_kwargs": dict(net_arch=[5])})
    assert "corrupt" not in str(caught.value) and "size mismatch" in str(caught.value)
    assert str(caught.value).count("size mismatch for critic.qf0.0.weight") == 1  # the list once, not chained again
    assert caught.value.__cause__ is None and caught.value.__suppress_context__
    buffer = io.BytesIO((tmp_path / "ad3.zip").read_bytes())
    assert AD3.load(buffer).policy is not None  # a file-like object loads too


# ----- learning (slow, excluded by default: pytest -m slow) -----


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_ad3_learns_pendulum_with_rl_zoo_td3_hyperparameters(seed):
    """RL-Zoo's TD3 settings for Pendulum-v1: 20,000 steps, learning from step 10,000."""
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    th.set_num_threads(1)
    model = AD3(
        "MlpPolicy",
        "Pendulum-v1",
        gamma=0.98,
        buffer_size=200_000,
        learning_starts=10_000,
        action_noise=NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)),
        gradient_steps=1,
        train_freq=1,
        learning_rate=1e-3,
        policy_kwargs=dict(net_arch=[400, 300]),
        tau=0.005,  # the file relies on TD3's defaults for these two
        batch_size=256,
        seed=seed,
    )
    model.learn(20_000)
    mean_return, _ = evaluate_policy(model, Monitor(gym.make("Pendulum-v1")), n_eval_episodes=10)
    assert mean_return >= -300
