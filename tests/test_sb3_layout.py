"""AD3's networks in SB3's layout: TD3 tooling written against SB3 works unchanged, and the default update calls
public torch only."""

import sys

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.policies import ContinuousCritic

from sb3_ad3 import AD3, UAD3

ARCH = dict(net_arch=[32, 16])


@pytest.fixture
def pair():
    env = gym.make("Pendulum-v1")
    return AD3("MlpPolicy", env, policy_kwargs=ARCH, seed=0, device="cpu"), TD3(
        "MlpPolicy", env, policy_kwargs=ARCH, seed=1, device="cpu"
    )


def test_the_critic_is_sb3s(pair):
    ad3, td3 = pair
    assert isinstance(ad3.critic, ContinuousCritic) and isinstance(ad3.critic_target, ContinuousCritic)
    assert len(ad3.critic.q_networks) == 2 and ad3.critic.q_networks[0] is ad3.critic.qf0
    assert list(ad3.critic.state_dict()) == list(td3.critic.state_dict())
    assert "critic.qf0.0.weight" in ad3.policy.state_dict() and "critic.qf1.4.bias" in ad3.policy.state_dict()


def test_the_fused_forward_is_sb3s_forward(pair):
    """The batched matmul over both critics gives what SB3's own forward gives, critic by critic."""
    ad3, _ = pair
    obs, actions = th.randn(7, 3), th.rand(7, 1) * 2 - 1
    fused = ad3.critic(obs, actions)
    sb3 = ContinuousCritic.forward(ad3.critic, obs, actions)
    for mine, theirs in zip(fused, sb3, strict=True):
        th.testing.assert_close(mine, theirs, rtol=1e-5, atol=1e-6)
    th.testing.assert_close(ad3.critic.q1_forward(obs, actions), sb3[0])


def test_td3_critic_weights_load_into_ad3_and_back(pair):
    ad3, td3 = pair
    obs, actions = th.randn(5, 3), th.rand(5, 1) * 2 - 1
    ad3.critic.load_state_dict(td3.critic.state_dict())
    for mine, theirs in zip(ad3.critic(obs, actions), td3.critic(obs, actions), strict=True):
        th.testing.assert_close(mine, theirs)
    with th.no_grad():
        for param in ad3.critic.parameters():
            param.add_(0.5)
    td3.critic.load_state_dict(ad3.critic.state_dict())
    for mine, theirs in zip(ad3.critic(obs, actions), td3.critic(obs, actions), strict=True):
        th.testing.assert_close(mine, theirs)


def test_set_parameters_moves_the_critics_between_td3_and_ad3(pair, tmp_path):
    """``set_parameters(..., exact_match=False)`` of a TD3 file loads its actor and critics into AD3 (the weight head,
    which TD3 has not, keeps its own)."""
    ad3, td3 = pair
    td3.save(tmp_path / "td3")
    head = {k: v.clone() for k, v in ad3.policy.weight.state_dict().items()}
    ad3.set_parameters(str(tmp_path / "td3.zip"), exact_match=False)
    for key, value in td3.policy.state_dict().items():
        th.testing.assert_close(ad3.policy.state_dict()[key], value, msg=key)
    for key, value in ad3.policy.weight.state_dict().items():
        th.testing.assert_close(value, head[key])


def test_a_non_plain_critic_runs_sb3s_forward():
    """Critics that are not plain Linear/activation stacks (here a LayerNorm) fall back to SB3's forward."""
    model = AD3("MlpPolicy", "Pendulum-v1", policy_kwargs=ARCH, seed=0, device="cpu")
    critic = model.critic
    critic.qf0.insert(1, th.nn.LayerNorm(32))
    critic.qf1.insert(1, th.nn.LayerNorm(32))
    critic._fused_layers = critic._plain_layers()
    assert critic._fused_layers is None
    obs, actions = th.randn(4, 3), th.zeros(4, 1)
    x = th.cat([obs, actions], 1)
    th.testing.assert_close(critic(obs, actions)[1], critic.qf1(x))


def _record_private_torch_calls(monkeypatch) -> list[str]:
    """Wrap every ``torch._foreach_*`` and ``torch._fused_*``; record those called from a frame of ``sb3_ad3``."""
    calls: list[str] = []
    for name in dir(th):
        if name.startswith(("_foreach_", "_fused_")) and callable(getattr(th, name)):
            original = getattr(th, name)

            def wrapper(*args, _original=original, _name=name, **kwargs):
                caller = sys._getframe(1).f_globals.get("__name__", "")
                if caller.split(".")[0] == "sb3_ad3":
                    calls.append(f"{caller}: torch.{_name}")
                return _original(*args, **kwargs)

            monkeypatch.setattr(th, name, wrapper)
    return calls


@pytest.mark.parametrize("algorithm", [AD3, UAD3])
def test_the_default_update_calls_no_private_torch_op(algorithm, monkeypatch):
    calls = _record_private_torch_calls(monkeypatch)
    kwargs = dict(learning_starts=50) if algorithm is AD3 else dict(n_samples=16)
    model = algorithm("MlpPolicy", "Pendulum-v1", policy_kwargs=ARCH, seed=0, device="cpu", **kwargs)
    model.learn(150 if algorithm is AD3 else 16 * 20)
    assert model._n_updates > 0
    assert calls == []
    # the recorder does see such calls: FastAdam (the opt-in) makes them
    from sb3_ad3.common.optim import FastAdam, has_fused_adam

    if has_fused_adam():
        net = th.nn.Linear(3, 1)
        opt = FastAdam(net.parameters())
        for _ in range(2):
            net(th.ones(2, 3)).sum().backward()
            opt.step()
        assert any("_fused_adam_" in call for call in calls)


def test_the_default_optimizer_is_torch_adam():
    model = AD3("MlpPolicy", "Pendulum-v1", policy_kwargs=ARCH, device="cpu")
    for optimizer in (model.actor.optimizer, model.critic.optimizer, model.weight.optimizer):
        assert type(optimizer) is th.optim.Adam
    custom = AD3(
        "MlpPolicy",
        "Pendulum-v1",
        device="cpu",
        policy_kwargs=dict(**ARCH, optimizer_class=th.optim.SGD, optimizer_kwargs=dict(momentum=0.5)),
    )
    assert type(custom.critic.optimizer) is th.optim.SGD and not custom.critic.optimizer.defaults.get("fused")
    assert np.isfinite(custom.predict(np.zeros(3, dtype=np.float32))[0]).all()
