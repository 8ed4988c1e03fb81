"""UAD3 and UDDPG: the IID virtual-agent data source (Algorithm 2) on the hosts' own updates."""

import copy
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.callbacks import EvalCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from sb3_ad3 import UAD3, UDDPG, DecayingNormalActionNoise
from sb3_ad3.envs import NoBatchedModelError

SMALL = dict(net_arch=[16, 16], weight_net_arch=[8])


def small(algo, env="Pendulum-v1", **kwargs):
    kwargs.setdefault("policy_kwargs", dict(SMALL) if algo is UAD3 else dict(net_arch=[16, 16]))
    kwargs.setdefault("n_samples", 50)
    kwargs.setdefault("seed", 0)
    return algo("MlpPolicy", env, device="cpu", **kwargs)


# ----- the data source -----


def test_sampled_batch_is_iid_from_the_documented_distribution():
    """Pendulum: theta ~ U(-pi, pi), thetadot ~ U(-8, 8) (the model's documented distribution)."""
    model = small(UAD3, n_samples=2000)
    batches = [model.sample_transitions() for _ in range(5)]
    obs = th.cat([b.observations for b in batches]).numpy().astype(np.float64)
    cos, sin, thetadot = obs[:, 0], obs[:, 1], obs[:, 2]
    n = len(obs)
    tol = 4 / np.sqrt(n)
    assert abs(cos.mean()) < tol and abs(sin.mean()) < tol  # E[cos theta] = E[sin theta] = 0
    assert abs((cos**2).mean() - 0.5) < tol  # E[cos^2] = 1/2
    assert abs(thetadot.mean()) < 8 * tol
    assert abs(thetadot.var() - 64 / 3) < 64 * tol  # Var U(-8, 8) = 16^2 / 12
    # independent draws: no correlation between consecutive states of a batch
    assert abs(np.corrcoef(thetadot[:-1], thetadot[1:])[0, 1]) < tol
    # one step from each state: Pendulum's reward is never positive and depends on the state
    rewards = th.cat([b.rewards for b in batches]).numpy()
    assert rewards.shape == (n, 1) and np.all(rewards <= 0) and rewards.std() > 0.5


def test_batches_differ_across_iterations_and_reproduce_with_a_seed():
    first = small(UAD3, seed=3).sample_transitions()
    second = small(UAD3, seed=3).sample_transitions()
    th.testing.assert_close(first.observations, second.observations)
    th.testing.assert_close(first.actions, second.actions)
    model = small(UAD3, seed=3)
    a, b = model.sample_transitions(), model.sample_transitions()
    assert not th.equal(a.observations, b.observations)
    assert not th.equal(small(UAD3, seed=4).sample_transitions().observations, first.observations)


def test_actions_are_the_actor_plus_clipped_noise():
    model = small(UAD3, n_samples=500, action_noise=DecayingNormalActionNoise(0.3))
    # the same draws written out: the states, then one Gaussian per agent, from the seeded stream
    rng = copy.deepcopy(model._virtual_rng)
    states = model._batched_model.sample_states(500, rng)
    draws = rng.normal(0.0, 0.3, (500, 1))
    batch = model.sample_transitions()
    with th.no_grad():
        greedy = model.actor(batch.observations)
    np.testing.assert_allclose(batch.observations.numpy(), model._batched_model.observe(states))
    expected = np.clip(greedy.numpy() + draws, -1, 1)
    np.testing.assert_allclose(batch.actions.numpy(), expected, rtol=1e-6, atol=1e-6)
    assert (np.abs(greedy.numpy() + draws) > 1).any()  # the clip acts
    assert abs(draws.std() - 0.3) < 0.05
    noiseless = small(UAD3, n_samples=20).sample_transitions()
    with th.no_grad():
        th.testing.assert_close(noiseless.actions, model.actor(noiseless.observations).clamp(-1, 1))


def test_next_states_are_one_step_of_the_model():
    from sb3_ad3.envs import get_batched_model

    model = small(UAD3, n_samples=30, action_noise=DecayingNormalActionNoise(0.5))
    batched = get_batched_model("Pendulum-v1")
    batch = model.sample_transitions()
    states = batched.states_from_observations(batch.observations.numpy())
    env_actions = model.policy.unscale_action(batch.actions.numpy())
    _, next_obs, rewards, _ = batched.step(states, env_actions)
    np.testing.assert_allclose(batch.next_observations.numpy(), next_obs, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(batch.rewards.numpy()[:, 0], rewards, rtol=1e-4, atol=1e-4)


# ----- one iteration = the host's update on exactly those transitions -----


def _perturb_targets(model, networks):
    gen = th.Generator().manual_seed(1)
    with th.no_grad():
        for name in networks:
            for param in getattr(model, name).parameters():
                param.add_(0.3 * th.randn(param.shape, generator=gen))


def _tiny(algo, hand_check, **policy_kwargs):
    """A tiny model with the hand-checked update's settings (``conftest.py``), 6 virtual agents."""
    th.manual_seed(0)
    return algo(
        "MlpPolicy",
        "Pendulum-v1",
        n_samples=6,
        learning_rate=hand_check.learning_rate,
        tau=hand_check.tau,
        gamma=hand_check.gamma,
        policy_kwargs=dict(net_arch=[5], optimizer_class=th.optim.SGD, optimizer_kwargs={}, **policy_kwargs),
        seed=0,
        device="cpu",
    )


def test_one_uad3_iteration_is_one_ad3_step_on_the_sampled_transitions(
    hand_check, reference_step, assert_networks_equal
):
    model = _tiny(UAD3, hand_check, weight_net_arch=[4])
    _perturb_targets(model, ("actor_target", "critic_target", "weight_target"))
    names = ("actor", "actor_target", "critic", "critic_target", "weight", "weight_target")
    before = SimpleNamespace(**{name: copy.deepcopy(getattr(model, name)) for name in names})
    model.learn(6)  # one iteration: 6 virtual agents, one update
    assert model._n_updates == 1 and model.num_timesteps == 6
    expected = reference_step(before, model.replay_buffer.batch, "text")
    assert_networks_equal(model, expected)


def test_one_uddpg_iteration_is_one_ddpg_step_on_the_sampled_transitions(hand_check, assert_networks_equal):
    model = _tiny(UDDPG, hand_check)
    _perturb_targets(model, ("actor_target", "critic_target"))
    actor, actor_t = copy.deepcopy(model.actor), copy.deepcopy(model.actor_target)
    critic, critic_t = copy.deepcopy(model.critic), copy.deepcopy(model.critic_target)
    model.learn(6)
    data = model.replay_buffer.batch
    s, a, r, s2, d = data.observations, data.actions, data.rewards, data.next_observations, data.dones
    q = critic.q_networks[0]
    # DDPG (eq. 2): one critic against its target, then the actor ascends Q(s, mu(s)), then Polyak
    with th.no_grad():
        y = r + hand_check.gamma * (1 - d) * critic_t.q_networks[0](th.cat([s2, actor_t.mu(s2)], 1))
    loss = ((q(th.cat([s, a], 1)) - y) ** 2).mean()
    grads = th.autograd.grad(loss, list(q.parameters()))
    with th.no_grad():
        for p, g in zip(q.parameters(), grads, strict=True):
            p.sub_(hand_check.learning_rate * g)
    j = q(th.cat([s, actor.mu(s)], 1)).mean()
    grads = th.autograd.grad(j, list(actor.parameters()))
    with th.no_grad():
        for p, g in zip(actor.parameters(), grads, strict=True):
            p.add_(hand_check.learning_rate * g)
        for online, target in ((critic, critic_t), (actor, actor_t)):
            for p, pt in zip(online.parameters(), target.parameters(), strict=True):
                pt.mul_(1 - hand_check.tau).add_(hand_check.tau * p)
    expected = dict(actor=actor, actor_target=actor_t, critic=critic, critic_target=critic_t)
    assert_networks_equal(model, expected)


def test_the_batch_is_used_for_exactly_one_update():
    model = small(UAD3)
    model.learn(50)
    with pytest.raises(RuntimeError, match="exactly one update"):
        model.train(gradient_steps=1, batch_size=50)


# ----- the SB3 contract -----


@pytest.mark.parametrize("algo", [UAD3, UDDPG])
def test_timesteps_callbacks_and_logging(algo, tmp_path):
    eval_env = Monitor(gym.make("Pendulum-v1", max_episode_steps=20))
    callback = EvalCallback(eval_env, eval_freq=4, n_eval_episodes=1, log_path=str(tmp_path), verbose=0)
    noise = DecayingNormalActionNoise(1.0, decay=0.9, action_space=spaces.Box(-2, 2, (1,)))
    model = small(algo, action_noise=noise)
    model.learn(50 * 10, callback=callback, log_interval=5)
    assert model._n_updates == 10 and model.num_timesteps == 500
    assert callback.n_calls == 10 and callback.evaluations_timesteps == [200, 400]  # every 4 iterations
    np.testing.assert_allclose(noise.sigma, 0.5 * 0.9**10)
    # the last iteration's update comes after the last dump (log_interval = 5 divides 10): still pending
    assert model.logger.name_to_value["train/n_updates"] == 10
    # the std in torque units, as the noise was given (1.0), and in SB3's scaled space (half of it)
    assert model.logger.name_to_value["train/exploration_std"] == pytest.approx(0.9**10)
    assert model.logger.name_to_value["train/exploration_std_scaled"] == pytest.approx(0.5 * 0.9**10)


def test_noise_decay_callback_logs_the_std_in_action_units():
    from stable_baselines3 import TD3

    from sb3_ad3 import NoiseDecayCallback

    box = spaces.Box(-2, 2, (1,))
    noise = DecayingNormalActionNoise(1.0, decay=0.5, min_sigma=0.1, action_space=box)  # torque units
    model = TD3(
        "MlpPolicy",
        "Pendulum-v1",
        action_noise=noise,
        learning_starts=10,
        batch_size=8,
        policy_kwargs=dict(net_arch=[8]),
        seed=0,
        device="cpu",
    )
    model.learn(40, callback=NoiseDecayCallback())
    assert model.logger.name_to_value["train/exploration_std"] == pytest.approx(0.1)  # the floor, as given
    assert model.logger.name_to_value["train/exploration_std_scaled"] == pytest.approx(0.05)


@pytest.mark.parametrize("algo", [UAD3, UDDPG])
def test_log_interval_counts_iterations(algo, tmp_path):
    """log_interval=4: logs are dumped at iterations 4 and 8 (of 50 transitions each), as SB3's off-policy
    algorithms dump before that rollout's update; each row has that iteration's mean virtual reward."""
    import pandas as pd
    from stable_baselines3.common.logger import configure

    model = small(algo)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    rewards = []
    sample = model.sample_transitions

    def recording_sample():
        batch = sample()
        rewards.append(batch.rewards.mean().item())
        return batch

    model.sample_transitions = recording_sample
    model.learn(50 * 10, log_interval=4)
    rows = pd.read_csv(tmp_path / "progress.csv")
    assert rows["time/total_timesteps"].tolist() == [200, 400]
    assert rows["train/n_updates"].tolist() == [3, 7]
    np.testing.assert_allclose(rows["rollout/virtual_reward_mean"], np.array(rewards)[[3, 7]], rtol=1e-5)


def test_progress_bar_counts_transitions(monkeypatch):
    pytest.importorskip("rich")
    pytest.importorskip("tqdm")
    from sb3_ad3.common import virtual_agents

    counts = []
    end = virtual_agents._VirtualAgentsProgressBar._on_training_end

    def record_then_end(self):
        counts.append(self.pbar.n)
        end(self)

    monkeypatch.setattr(virtual_agents._VirtualAgentsProgressBar, "_on_training_end", record_then_end)
    small(UAD3).learn(50 * 4, progress_bar=True)
    assert counts == [200]


@pytest.mark.parametrize("algo", [UAD3, UDDPG])
def test_save_load_predict_determinism(algo, tmp_path):
    model = small(algo, action_noise=DecayingNormalActionNoise(0.3))
    model.learn(50 * 5)
    obs = np.stack([model.observation_space.sample() for _ in range(4)])
    actions = model.predict(obs, deterministic=True)[0]
    assert actions.shape == (4, 1)
    model.save(tmp_path / "model")
    loaded = algo.load(tmp_path / "model", env=gym.make("Pendulum-v1"), device="cpu")
    np.testing.assert_allclose(loaded.predict(obs, deterministic=True)[0], actions)
    assert loaded.n_samples == 50
    # resuming continues the same virtual-agent stream as the original would
    model.learn(50 * 2, reset_num_timesteps=False)
    loaded.learn(50 * 2, reset_num_timesteps=False)
    np.testing.assert_allclose(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    # same seed, same result
    again = small(algo, action_noise=DecayingNormalActionNoise(0.3))
    again.learn(50 * 5)
    np.testing.assert_array_equal(again.predict(obs, deterministic=True)[0], actions)


@pytest.mark.parametrize("env_id", ["AD3/Maze1-v1", "AD3/RobotArm2-v0"])
def test_runs_on_the_papers_envs(env_id):
    for algo in (UAD3, UDDPG):
        model = small(algo, env_id)
        model.learn(50 * 3)
        assert model._n_updates == 3


def test_wrapped_envs():
    venv = VecNormalize(make_vec_env("Pendulum-v1", n_envs=2), norm_reward=False)
    model = small(UAD3, venv)
    model.learn(50 * 2)
    assert model._n_updates == 2
    # the observation statistics learn from the virtual agents (the env itself is never stepped)
    assert venv.obs_rms.count > 100
    np.testing.assert_allclose(venv.obs_rms.var[2], 64 / 3, rtol=0.5)  # thetadot ~ U(-8, 8)
    with pytest.raises(ValueError, match="norm_reward"):
        small(UAD3, VecNormalize(make_vec_env("Pendulum-v1", n_envs=1)))
    assert model.predict(venv.reset())[0].shape == (2, 1)
    model = small(UDDPG, DummyVecEnv([lambda: Monitor(gym.make("Pendulum-v1"))]))
    model.learn(100)


def test_set_env_finds_the_new_envs_model():
    """The virtual agents follow the env given to set_env: its batched model, with its own arguments."""
    from sb3_ad3.envs import PendulumModel

    model = small(UAD3, n_samples=20)
    assert model._batched_model.g == 10.0
    model.set_env(gym.make("Pendulum-v1", g=2.0))
    assert isinstance(model._batched_model, PendulumModel) and model._batched_model.g == 2.0
    batch = model.sample_transitions()
    states = model._batched_model.states_from_observations(batch.observations.numpy())
    _, next_obs, _, _ = PendulumModel(g=2.0).step(states, model.policy.unscale_action(batch.actions.numpy()))
    np.testing.assert_allclose(batch.next_observations.numpy(), next_obs, rtol=1e-5, atol=1e-5)
    model.learn(40, reset_num_timesteps=False)
    assert model._batched_model.g == 2.0
    # an env with the same spaces but no model, or reward normalisation, is refused
    pendulum_spaces = gym.make("Pendulum-v1")

    class NoModelPendulum(_NoModelEnv):
        observation_space = pendulum_spaces.observation_space
        action_space = pendulum_spaces.action_space

        def reset(self, seed=None, options=None):
            super().reset(seed=seed)
            return np.zeros(3, np.float32), {}

    with pytest.raises(NoBatchedModelError, match="UAD3 cannot sample IID virtual agents"):
        model.set_env(NoModelPendulum())
    with pytest.raises(ValueError, match="norm_reward"):
        model.set_env(VecNormalize(make_vec_env("Pendulum-v1", n_envs=1)))


# ----- bad input -----


class _NoModelEnv(gym.Env):
    observation_space = spaces.Box(-1, 1, (2,), np.float32)
    action_space = spaces.Box(-1, 1, (1,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(2, np.float32), {}

    def step(self, action):
        return np.zeros(2, np.float32), 0.0, False, False, {}


@pytest.mark.parametrize("algo", [UAD3, UDDPG])
def test_env_without_batched_model(algo):
    with pytest.raises(NoBatchedModelError, match=f"{algo.__name__} cannot sample IID virtual agents.*batched_model"):
        algo("MlpPolicy", _NoModelEnv())


@pytest.mark.parametrize("algo", [UAD3, UDDPG])
@pytest.mark.parametrize("n_samples", [0, -3])
def test_invalid_number_of_samples(algo, n_samples):
    with pytest.raises(ValueError, match="n_samples"):
        algo("MlpPolicy", "Pendulum-v1", n_samples=n_samples)


@pytest.mark.parametrize("algo", [UAD3, UDDPG])
def test_non_box_action_space(algo):
    with pytest.raises(AssertionError, match=r"needs a continuous \(Box\) action space.*Discrete\(2\)"):
        algo("MlpPolicy", "CartPole-v1")


@pytest.mark.slow
def test_uad3_learns_pendulum():
    from stable_baselines3.common.evaluation import evaluate_policy

    th.set_num_threads(1)
    env = gym.make("Pendulum-v1")
    model = UAD3(
        "MlpPolicy",
        env,
        n_samples=200,
        gamma=0.98,
        tau=0.01,
        learning_rate=1e-3,
        action_noise=DecayingNormalActionNoise(1.0, decay=0.9995, min_sigma=0.1, action_space=env.action_space),
        policy_kwargs=dict(net_arch=[256, 256]),
        seed=0,
    )
    model.learn(200 * 6000)  # 6,000 iterations (Pendulum's returns settle after about 2,000)
    eval_env = Monitor(gym.make("Pendulum-v1"))
    eval_env.reset(seed=0)
    mean_return, _ = evaluate_policy(model, eval_env, n_eval_episodes=20)
    assert mean_return >= -300


# ----- what learn counts, and what there is to save -----


@pytest.mark.parametrize("algo", [UAD3, UDDPG])
@pytest.mark.parametrize(("total", "iterations"), [(120, 3), (49, 1), (100, 2), (101, 3)])
def test_learn_runs_the_iterations_that_reach_the_total(algo, total, iterations):
    """``learn(total_timesteps)`` iterates until the count reaches the total: ceil(total / n_samples) updates."""
    model = small(algo)
    model.learn(total)
    assert model._n_updates == iterations == -(-total // 50) and model.num_timesteps == 50 * iterations


@pytest.mark.parametrize("algo", [UAD3, UDDPG])
def test_there_is_no_replay_buffer_to_save_or_load(algo, tmp_path):
    model = small(algo)
    with pytest.raises(TypeError, match="no replay buffer to save"):
        model.save_replay_buffer(tmp_path / "rb")
    with pytest.raises(TypeError, match="no replay buffer to load"):
        model.load_replay_buffer(tmp_path / "rb")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("algo", [UAD3, UDDPG])
def test_the_noise_std_is_recorded_once_per_iteration(algo, monkeypatch):
    import sb3_ad3.ad3.ad3 as ad3_module
    import sb3_ad3.common.virtual_agents as virtual_agents_module

    calls = []
    for module in (ad3_module, virtual_agents_module):
        original = module.record_noise_std
        monkeypatch.setattr(
            module, "record_noise_std", lambda *args, _original=original: calls.append(1) or _original(*args)
        )
    model = small(algo, action_noise=DecayingNormalActionNoise(0.5, decay=0.99))
    model.learn(50 * 4)
    assert len(calls) == model._n_updates == 4
