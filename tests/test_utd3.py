"""UTD3: SB3's TD3 update on the IID virtual-agent data source (Algorithm 2); SB3's tau range."""

import copy

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.callbacks import EvalCallback
from stable_baselines3.common.monitor import Monitor

from sb3_ad3 import AD3, UAD3, UDDPG, UTD3, DecayingNormalActionNoise
from sb3_ad3.envs import NoBatchedModelError

th.set_num_threads(1)

LR = 0.05
TAU = 0.3
GAMMA = 0.9
TARGET_NOISE, NOISE_CLIP = 0.4, 0.3  # a clip below the noise's std, so that clipping matters


def small(env="Pendulum-v1", **kwargs):
    kwargs.setdefault("policy_kwargs", dict(net_arch=[16, 16]))
    kwargs.setdefault("n_samples", 50)
    kwargs.setdefault("seed", 0)
    return UTD3("MlpPolicy", env, device="cpu", **kwargs)


def tiny(**kwargs) -> UTD3:
    """Six virtual agents, plain SGD (each change is lr x the gradient), targets moved off the online nets."""
    th.manual_seed(0)
    model = UTD3(
        "MlpPolicy",
        "Pendulum-v1",
        n_samples=6,
        learning_rate=LR,
        tau=TAU,
        gamma=GAMMA,
        target_policy_noise=TARGET_NOISE,
        target_noise_clip=NOISE_CLIP,
        policy_kwargs=dict(net_arch=[5], optimizer_class=th.optim.SGD, optimizer_kwargs={}),
        seed=0,
        device="cpu",
        **kwargs,
    )
    gen = th.Generator().manual_seed(1)
    with th.no_grad():
        for target in (model.actor_target, model.critic_target):
            for param in target.parameters():
                param.add_(0.3 * th.randn(param.shape, generator=gen))
    return model


def sgd(params, loss, ascend=False):
    params = list(params)
    grads = th.autograd.grad(loss, params)
    with th.no_grad():
        for param, grad in zip(params, grads, strict=True):
            param.add_(grad, alpha=LR if ascend else -LR)


def td3_step(nets, data, noise, update_actor):
    """TD3 (Fujimoto et al. 2018) on one batch, written out: clipped double-Q target with target policy
    smoothing, both critics against it, then (every policy_delay-th update) the actor on Q1 and Polyak."""
    actor, actor_t, critic, critic_t = nets["actor"], nets["actor_target"], nets["critic"], nets["critic_target"]
    s, a, r, s2, d = data.observations, data.actions, data.rewards, data.next_observations, data.dones
    q1, q2 = critic.q_networks
    q1_t, q2_t = critic_t.q_networks
    with th.no_grad():
        a2 = (actor_t.mu(s2) + noise.clamp(-NOISE_CLIP, NOISE_CLIP)).clamp(-1, 1)
        x2 = th.cat([s2, a2], 1)
        y = r + GAMMA * (1 - d) * th.min(q1_t(x2), q2_t(x2))
    x = th.cat([s, a], 1)
    sgd(critic.parameters(), ((q1(x) - y) ** 2).mean() + ((q2(x) - y) ** 2).mean())
    if update_actor:
        sgd(actor.parameters(), q1(th.cat([s, actor.mu(s)], 1)).mean(), ascend=True)
        with th.no_grad():
            for online, target in ((critic, critic_t), (actor, actor_t)):
                for p, pt in zip(online.parameters(), target.parameters(), strict=True):
                    pt.mul_(1 - TAU).add_(TAU * p)


def assert_networks_equal(model, expected):
    for name, reference in expected.items():
        for (pname, p), q in zip(getattr(model, name).named_parameters(), reference.parameters(), strict=True):
            th.testing.assert_close(p, q, rtol=1e-5, atol=1e-6, msg=lambda m, n=name, pn=pname: f"{n}.{pn}: {m}")


NETS = ("actor", "actor_target", "critic", "critic_target")


def test_two_utd3_iterations_are_two_td3_steps_on_the_sampled_transitions():
    """Iteration 1 moves the critics only (policy_delay 2), iteration 2 the critics, the actor and both
    targets; each on exactly the batch its virtual agents produced."""
    model = tiny()
    expected = {name: copy.deepcopy(getattr(model, name)) for name in NETS}
    for iteration in (1, 2):
        th.manual_seed(100 + iteration)  # the target policy noise is drawn from torch's global generator
        model.learn(6, reset_num_timesteps=iteration == 1)
        assert model._n_updates == iteration and model.num_timesteps == 6 * iteration
        data = model.replay_buffer.batch
        th.manual_seed(100 + iteration)
        noise = th.zeros_like(data.actions).normal_(0, TARGET_NOISE)
        assert (noise.abs() > NOISE_CLIP).any()  # the clip is exercised
        td3_step(expected, data, noise, update_actor=iteration == 2)
        assert_networks_equal(model, expected)


def test_policy_delay_counts_iterations():
    model = tiny(policy_delay=3)
    actor, target = copy.deepcopy(model.actor), copy.deepcopy(model.critic_target)
    model.learn(6 * 2)
    assert_networks_equal(model, {"actor": actor, "critic_target": target})  # two iterations: not yet
    model.learn(6, reset_num_timesteps=False)
    assert not all(th.equal(p, q) for p, q in zip(model.actor.parameters(), actor.parameters(), strict=True))


def test_defaults_are_td3s_and_table_1s_sample():
    model = UTD3("MlpPolicy", "AD3/Maze1-v1")
    # SB3's TD3 defaults (tests/test_defaults.py reads them from TD3 itself); Table 1's Sample = 200
    assert (model.n_samples, model.learning_rate, model.tau, model.gamma) == (200, 1e-3, 0.005, 0.99)
    assert (model.policy_delay, model.target_policy_noise, model.target_noise_clip) == (2, 0.2, 0.5)
    assert (model.learning_starts, model.gradient_steps, model.batch_size) == (0, 1, 200)


# ----- the SB3 contract -----


def test_learns_on_a_maze_with_callbacks_noise_decay_and_save_load(tmp_path):
    eval_env = Monitor(gym.make("AD3/Maze1-v1", max_episode_steps=20))
    callback = EvalCallback(eval_env, eval_freq=4, n_eval_episodes=1, log_path=str(tmp_path), verbose=0)
    box = spaces.Box(-1, 1, (2,))
    noise = DecayingNormalActionNoise(1.0, decay=0.9, action_space=box)
    model = small("AD3/Maze1-v1", action_noise=noise)
    model.learn(50 * 10, callback=callback, log_interval=5)
    assert model._n_updates == 10 and model.num_timesteps == 500
    assert callback.n_calls == 10 and callback.evaluations_timesteps == [200, 400]
    np.testing.assert_allclose(noise.sigma, 0.9**10)  # Var_dr per update: TD3 does not decay it, the mixin does
    assert "train/critic_loss" in model.logger.name_to_value
    obs = np.stack([model.observation_space.sample() for _ in range(4)])
    actions = model.predict(obs, deterministic=True)[0]
    model.save(tmp_path / "model")
    loaded = UTD3.load(tmp_path / "model", env=gym.make("AD3/Maze1-v1"), device="cpu")
    np.testing.assert_allclose(loaded.predict(obs, deterministic=True)[0], actions)
    assert loaded.n_samples == 50 and loaded.policy_delay == 2
    again = small("AD3/Maze1-v1", action_noise=DecayingNormalActionNoise(1.0, decay=0.9, action_space=box))
    again.learn(50 * 10)
    np.testing.assert_array_equal(again.predict(obs, deterministic=True)[0], actions)  # same seed, same model


# ----- bad input -----


def test_bad_input():
    with pytest.raises(NoBatchedModelError, match="UTD3 cannot sample IID virtual agents"):
        UTD3("MlpPolicy", _no_model_env())
    with pytest.raises(ValueError, match="n_samples"):
        UTD3("MlpPolicy", "Pendulum-v1", n_samples=0)
    with pytest.raises(ValueError, match="target_noise_clip"):
        UTD3("MlpPolicy", "Pendulum-v1", target_noise_clip=0.0)
    with pytest.raises(ValueError, match="policy_delay"):
        UTD3("MlpPolicy", "Pendulum-v1", policy_delay=0)
    with pytest.raises(ValueError, match="tau"):
        UTD3("MlpPolicy", "Pendulum-v1", tau=1.5)


def _no_model_env():
    class NoModel(gym.Env):
        observation_space = spaces.Box(-1, 1, (2,), np.float32)
        action_space = spaces.Box(-1, 1, (1,), np.float32)

    return NoModel()


# ----- SB3's tau range: tau = 0 keeps the targets where they are -----


@pytest.mark.parametrize("algo", [AD3, UAD3, UDDPG, UTD3])
def test_tau_zero_is_accepted_and_freezes_the_targets(algo):
    kwargs = dict(n_samples=20) if algo is not AD3 else dict(learning_starts=10, batch_size=8)
    policy_kwargs = dict(net_arch=[8], weight_net_arch=[4]) if algo in (AD3, UAD3) else dict(net_arch=[8])
    model = algo("MlpPolicy", "Pendulum-v1", tau=0.0, policy_kwargs=policy_kwargs, seed=0, device="cpu", **kwargs)
    targets = [name for name in ("actor_target", "critic_target", "weight_target") if hasattr(model, name)]
    before = {name: copy.deepcopy(getattr(model, name)) for name in (*targets, "actor")}
    model.learn(60)
    assert model._n_updates >= 2
    assert_networks_equal(model, {name: before[name] for name in targets})
    moved = zip(model.actor.parameters(), before["actor"].parameters(), strict=True)
    assert not all(th.equal(p, q) for p, q in moved)  # the online networks did learn
    with pytest.raises(ValueError, match=r"tau must lie in \[0, 1\]"):
        algo("MlpPolicy", "Pendulum-v1", tau=-0.01, **kwargs)


def test_bf16_runs_tds_update_under_autocast(tmp_path, monkeypatch):
    """``precision="bf16"`` as UDDPG takes it: TD3's update under ``torch.autocast`` (forced here on a CPU without
    native bf16, where it would warn and run fp32), saved with the model; fp32 stays the default; others refused."""
    import sb3_ad3.common.precision as precision_module

    monkeypatch.setattr(precision_module, "has_fast_bf16", lambda device: True)
    assert small().precision == "fp32"
    with pytest.raises(ValueError, match="precision"):
        small(precision="fp16")
    bf16, fp32 = small(n_samples=16, precision="bf16"), small(n_samples=16)
    seen: list[th.dtype] = []
    # the dtypes the critic's layers compute in during the updates (autocast: bf16 products)
    handles = [
        module.register_forward_hook(lambda module, inputs, out: seen.append(out.dtype))
        for module in bf16.critic.modules()
        if isinstance(module, th.nn.Linear)
    ]
    bf16.learn(16 * 3)
    fp32.learn(16 * 3)
    for handle in handles:
        handle.remove()
    assert bf16._n_updates == fp32._n_updates == 3
    assert th.bfloat16 in seen
    assert all(p.dtype == th.float32 and th.isfinite(p).all() for p in bf16.policy.parameters())
    assert any(not th.equal(p, q) for p, q in zip(bf16.critic.parameters(), fp32.critic.parameters(), strict=True))
    bf16.save(tmp_path / "utd3.zip")
    assert UTD3.load(tmp_path / "utd3.zip", device="cpu").precision == "bf16"
