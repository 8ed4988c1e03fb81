"""AD3's networks in SB3's layout: TD3 tooling written against SB3 works unchanged, and the default update calls
public torch only."""

import re
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.td3.policies import Actor

import sb3_ad3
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
    assert type(ad3.critic) is ContinuousCritic and type(ad3.critic_target) is ContinuousCritic
    assert type(ad3.actor) is Actor and type(ad3.actor_target) is Actor
    assert len(ad3.critic.q_networks) == 2 and ad3.critic.q_networks[0] is ad3.critic.qf0
    assert list(ad3.critic.state_dict()) == list(td3.critic.state_dict())
    assert "critic.qf0.0.weight" in ad3.policy.state_dict() and "critic.qf1.4.bias" in ad3.policy.state_dict()


def _modules_q(critic: ContinuousCritic, obs: th.Tensor, actions: th.Tensor) -> list[th.Tensor]:
    """Each Q-network module called on its own, as the modules hold it now."""
    x = th.cat([obs, actions], dim=1)
    return [q_net(x) for q_net in critic.q_networks]


def _assert_q_is_the_modules(model: AD3) -> None:
    obs, actions = th.randn(7, 3), th.rand(7, 1) * 2 - 1
    for mine, theirs in zip(model.critic(obs, actions), _modules_q(model.critic, obs, actions), strict=True):
        assert th.equal(mine, theirs)
    assert th.equal(model.critic.q1_forward(obs, actions), _modules_q(model.critic, obs, actions)[0])


def test_q_is_the_modules_q_with_layer_norm():
    """A LayerNorm, from SB3's own ``net_arch`` options or inserted after construction, is in the Q values."""
    model = AD3("MlpPolicy", "Pendulum-v1", policy_kwargs=ARCH, seed=0, device="cpu")
    before = model.critic(th.ones(2, 3), th.zeros(2, 1))[0]
    for q_net in (*model.critic.q_networks, *model.critic_target.q_networks):
        q_net.insert(1, th.nn.LayerNorm(32))
    _assert_q_is_the_modules(model)
    assert not th.allclose(model.critic(th.ones(2, 3), th.zeros(2, 1))[0], before)
    model.critic.optimizer = th.optim.Adam(model.critic.parameters())
    model.learn(model.learning_starts + 20)  # and it trains, the LayerNorm's parameters too
    assert not th.equal(model.critic.qf0[1].weight, th.ones(32))
    _assert_q_is_the_modules(model)


@pytest.mark.filterwarnings("ignore:Implicit dimension choice for softmax")  # SB3 builds nn.Softmax() without dim
def test_q_is_the_modules_q_with_softmax():
    model = AD3("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(**ARCH, activation_fn=th.nn.Softmax), device="cpu")
    assert isinstance(model.critic.qf0[1], th.nn.Softmax)
    _assert_q_is_the_modules(model)


def test_q_is_the_modules_q_with_a_replaced_layer():
    model = AD3("MlpPolicy", "Pendulum-v1", policy_kwargs=ARCH, seed=0, device="cpu")
    model.critic.qf0[0] = th.nn.Linear(4, 32, bias=False)
    _assert_q_is_the_modules(model)
    hooked = []
    model.critic.qf1[2].register_forward_hook(lambda module, args, out: hooked.append(out.shape))
    _assert_q_is_the_modules(model)
    assert hooked  # a forward hook on a layer runs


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


#: a call of a private torch name: ``torch._x`` or ``th._x`` (``torch._C`` included), or an underscored op of
#: ``torch.ops`` (``torch.ops.mkldnn._linear_pointwise``)
PRIVATE_TORCH = re.compile(r"\b(?:torch|th)\s*\.\s*_[A-Za-z]|\btorch\s*\.\s*ops\s*\.\s*\w+\s*\.\s*_")


def test_the_package_source_calls_no_private_torch_name():
    package = Path(sb3_ad3.__file__).resolve().parent
    sources = sorted({*package.rglob("*.py"), *(package / "envs").resolve().rglob("*.py")})
    assert len(sources) > 20
    found = [
        f"{path.name}:{number}: {line.strip()}"
        for path in sources
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if PRIVATE_TORCH.search(line)
    ]
    assert found == []
    # the pattern has teeth
    for line in (
        "th._foreach_lerp_(a, t)",
        "torch._fused_adam_(p)",
        "th._C._cpu",
        "torch.ops.mkldnn._linear_pointwise",
    ):
        assert PRIVATE_TORCH.search(line), line
    assert not PRIVATE_TORCH.search("th.backends.mkldnn.matmul.fp32_precision")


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


def test_the_default_optimizer_is_built_as_td3s(pair):
    ad3, td3 = pair
    assert ad3.policy.optimizer_class is td3.policy.optimizer_class is th.optim.Adam
    assert ad3.policy.optimizer_kwargs == td3.policy.optimizer_kwargs == {}
    for optimizer in (ad3.actor.optimizer, ad3.critic.optimizer, ad3.weight.optimizer):
        assert type(optimizer) is th.optim.Adam
        assert optimizer.defaults == td3.critic.optimizer.defaults
    fused = AD3("MlpPolicy", "Pendulum-v1", device="cpu", policy_kwargs=dict(**ARCH, optimizer_kwargs=dict(fused=True)))
    assert fused.critic.optimizer.defaults["fused"] and fused.weight.optimizer.defaults["fused"]  # an option named
    custom = AD3(
        "MlpPolicy",
        "Pendulum-v1",
        device="cpu",
        policy_kwargs=dict(**ARCH, optimizer_class=th.optim.SGD, optimizer_kwargs=dict(momentum=0.5)),
    )
    assert type(custom.critic.optimizer) is th.optim.SGD and not custom.critic.optimizer.defaults.get("fused")
    assert np.isfinite(custom.predict(np.zeros(3, dtype=np.float32))[0]).all()
