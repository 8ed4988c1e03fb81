"""AD3 with precision="bf16": the hand-checked update within bf16's precision, the settings kept, fp32 untouched.

Tolerance. bf16 keeps 8 significant bits: every rounding is off by at most u = 2**-8 relatively.
The master weights stay fp32 and only the gradients come from bf16 passes, so what can be off is
each parameter's change in this update (lr * gradient), not the parameter itself. The longest
path is the actor's gradient (eq. 6): the critic's forward (input, weight, hidden activation
rounded), its backward to the action (gradient and result rounded) and the actor's own forward
(input, weight, hidden activation): 8 roundings, each adding at most u to the relative error of
each term. Sums of terms of mixed signs can lose more relative precision than their terms, so
each change is allowed twice that, ``ROUNDINGS * u`` = 16 u (6%) of the largest change of its tensor.
Each mutation below changes the update by about the size of the change itself (a flipped sign
doubles it), an order of magnitude above that.
"""

import copy
import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.type_aliases import ReplayBufferSamples

import sb3_ad3.ad3.ad3 as ad3_module
import sb3_ad3.common.precision as precision_module
from sb3_ad3 import AD3, UAD3, UDDPG
from sb3_ad3.common.precision import resolve_dtype

U = 2.0**-8  # bf16's unit roundoff (8 significant bits)
ROUNDINGS = 16  # 2 x the 8 roundings of the longest path
NETWORKS = ("actor", "actor_target", "critic", "critic_target", "weight", "weight_target")


@pytest.fixture
def force_bf16(monkeypatch):
    """The bf16 code path on every CPU. Without native bf16 (AMX/AVX512-BF16) ``resolve_dtype`` would fall back
    to fp32; here it does not, and torch emulates the bf16 products (slower, the same format: each product is
    rounded to bf16's 8 bits either way, so the tolerance below holds on both kinds of CPU). Only speed needs
    the native hardware, and no test here measures speed."""
    monkeypatch.setattr(precision_module, "has_fast_bf16", lambda device: True)


needs_bf16 = pytest.mark.usefixtures("force_bf16")


@pytest.fixture
def bf16_model(make_model):
    """``make_model`` (the hand-checked update's model, ``conftest.py``) with ``precision="bf16"``."""

    def build(sign_rule: str = "text", weight_type: str = "state") -> AD3:
        model = make_model(sign_rule, weight_type)
        model.precision = "bf16"
        return model

    return build


def assert_changes_close(model: AD3, before: dict, expected: dict, names=NETWORKS) -> None:
    """Each parameter's change in the update, against the reference's, within ROUNDINGS * u of the
    largest change of that tensor (of that layer of both critics, for the critics)."""
    import re

    for name in names:
        triples = [
            (pname, (p - p0).detach(), (q - p0).detach())
            for (pname, p), q, p0 in zip(
                getattr(model, name).named_parameters(),
                expected[name].parameters(),
                before[name].parameters(),
                strict=True,
            )
        ]
        # the same layer of the twin critics (qf0.2.bias, qf1.2.bias): its scale is the largest change over both
        layer = {pname: re.sub(r"^qf\d+\.", "qf*.", pname) for pname, _, _ in triples}
        scale: dict[str, float] = {}
        for pname, _, reference_change in triples:
            scale[layer[pname]] = max(scale.get(layer[pname], 0.0), float(reference_change.abs().max()))
        for pname, change, reference_change in triples:
            tol = ROUNDINGS * U * scale[layer[pname]] + 1e-7
            error = float((change - reference_change).abs().max())
            assert error <= tol, f"{name}.{pname}: change off by {error:.3g} > {tol:.3g}"


def snapshot(model: AD3) -> dict:
    return {name: copy.deepcopy(getattr(model, name)) for name in NETWORKS}


@needs_bf16
@pytest.mark.parametrize("reward_shift", [0.0, 20.0])
@pytest.mark.parametrize("sign_rule", ["text", "proof"])
@pytest.mark.parametrize("weight_type", ["state", "scalar"])
def test_bf16_update_matches_equations(
    sign_rule, weight_type, reward_shift, make_model, make_batch, reference_step, bf16_model
):
    model = bf16_model(sign_rule, weight_type)
    data = make_batch(reward_shift=reward_shift)
    expected = reference_step(model, data, sign_rule)  # fp32, the paper's equations
    before = snapshot(model)
    stats = model.update(data)
    assert_changes_close(model, before, expected)
    # and it did run in bf16: not bit-identical to the fp32 update
    fp32 = make_model(sign_rule, weight_type)
    fp32.update(data)
    assert any(not th.equal(p, q) for p, q in zip(model.critic.parameters(), fp32.critic.parameters(), strict=True))
    assert stats.sign_positive.item() in (0.0, 1.0)


@needs_bf16
@pytest.mark.parametrize("seed", [3, 4, 5, 6])
def test_bf16_update_matches_equations_over_batches(seed, make_batch, reference_step, bf16_model):
    model = bf16_model()
    data = make_batch(seed)
    expected = reference_step(model, data, "text")
    before = snapshot(model)
    model.update(data)
    assert_changes_close(model, before, expected)


@needs_bf16
def test_bf16_tolerance_catches_an_inverted_sign(monkeypatch, make_batch, reference_step, bf16_model):
    model = bf16_model()
    data = make_batch()
    expected = reference_step(model, data, "text")
    before = snapshot(model)
    original = ad3_module.sign_of
    monkeypatch.setattr(ad3_module, "sign_of", lambda x, rule: -original(x, rule))
    model.update(data)
    with pytest.raises(AssertionError, match="weight"):
        assert_changes_close(model, before, expected)


@needs_bf16
def test_bf16_tolerance_catches_lambda_instead_of_the_target_lambda(
    monkeypatch, make_batch, reference_step, bf16_model
):
    """Eq. 6 uses the target weight lambda'; with the online lambda the actor's step differs."""
    model = bf16_model()
    data = make_batch()
    expected = reference_step(model, data, "text")
    before = snapshot(model)
    monkeypatch.setattr(model, "weight_target", model.weight)
    model.update(data)
    with pytest.raises(AssertionError, match="actor"):
        assert_changes_close(model, before, expected, names=("actor",))


@needs_bf16
def test_bf16_tolerance_catches_stale_weight_copies(monkeypatch, make_batch, reference_step, bf16_model):
    """The autocast region of an update runs with its weight cache off: with the cache on, the passes after an
    optimizer step (steps 2-4) would see the bf16 copies of the critic and actor of before their steps."""
    model = bf16_model()
    data = make_batch()
    expected = reference_step(model, data, "text")
    before = snapshot(model)
    monkeypatch.setattr(ad3_module, "autocast", lambda precision, device: th.autocast(device.type, dtype=th.bfloat16))
    model.update(data)
    with pytest.raises(AssertionError):
        assert_changes_close(model, before, expected)


@needs_bf16
def test_two_bf16_updates_use_the_updated_networks(make_batch, reference_step, bf16_model):
    model = bf16_model()
    first, second = make_batch(3), make_batch(4)
    reference = copy.deepcopy(model)
    expected = reference_step(reference, first, "text")
    for name, module in expected.items():
        getattr(reference.policy, name).load_state_dict(module.state_dict())
    before = snapshot(reference)
    expected = reference_step(reference, second, "text")
    model.update(first)
    model.update(second)
    # the first update's bf16 error carries into the second: twice the tolerance
    for name in NETWORKS:
        for p, q, p0 in zip(
            getattr(model, name).parameters(), expected[name].parameters(), before[name].parameters(), strict=True
        ):
            tol = 2 * ROUNDINGS * U * float((q - p0).detach().abs().max()) + 1e-6
            assert float((p - q).detach().abs().max()) <= tol, name


@needs_bf16
def test_bf16_masters_and_eq_8s_sign_stay_fp32(monkeypatch, make_batch, bf16_model, q_values):
    """The passes run in bf16, the master weights and optimizer states stay fp32, and eq. 8's x is computed from
    fp32 passes: it is what the networks give in fp32, to fp32's precision (bf16 passes are off by about 1e-2)."""
    model = bf16_model()
    data = make_batch()
    with precision_module.autocast("bf16", model.device):
        assert model.critic(data.observations, data.actions)[0].dtype == th.bfloat16
    s = data.observations
    with th.no_grad():
        q1o, q2o = q_values(model.critic, s, model.actor.mu(s))
        lam = model.weight(s)
        old = ((1 - lam) * q1o + lam * q2o).mean()
    seen = []
    original = ad3_module.sign_of
    monkeypatch.setattr(ad3_module, "sign_of", lambda x, rule: seen.append(x) or original(x, rule))
    stats = model.update(data)
    with th.no_grad():  # the networks after the update: critic and actor as they were at step 3
        q1n, q2n = q_values(model.critic, s, model.actor.mu(s))
        x = th.min(q1n, q2n).mean() - old
    assert seen[0].dtype == th.float32
    th.testing.assert_close(seen[0], x, rtol=1e-5, atol=1e-6)
    for name in NETWORKS:
        assert all(p.dtype == th.float32 for p in getattr(model, name).parameters()), name
    for optimizer in (model.actor.optimizer, model.critic.optimizer, model.weight.optimizer):
        for state in optimizer.state.values():
            assert all(v.dtype == th.float32 for k, v in state.items() if k != "step")
    assert stats.sign_positive.dtype == stats.weight_mean.dtype == th.float32
    assert not th.is_autocast_enabled("cpu")  # only inside the update


def golden_fp32_run() -> float:
    th.manual_seed(0)
    # gamma and tau of the code the checksum comes from (Table 1's, AD3's defaults then)
    model = AD3(
        "MlpPolicy",
        gym.make("Pendulum-v1"),
        batch_size=8,
        gamma=0.9,
        tau=0.01,
        policy_kwargs=dict(net_arch=[16, 16]),
        seed=0,
        device="cpu",
    )
    for seed in (3, 4, 5):
        gen = th.Generator().manual_seed(seed)
        obs, next_obs = th.randn(8, 3, generator=gen), th.randn(8, 3, generator=gen)
        actions = th.rand(8, 1, generator=gen) * 2 - 1
        rewards, dones = th.randn(8, 1, generator=gen), (th.rand(8, 1, generator=gen) < 0.2).float()
        model.update(ReplayBufferSamples(obs, actions, next_obs, dones, rewards))
    return float(sum(p.detach().double().sum() for name in NETWORKS for p in getattr(model, name).parameters()))


class DtypesSeen(th.overrides.TorchFunctionMode):
    """Records the dtype of every floating-point tensor that a torch function returns."""

    def __init__(self):
        super().__init__()
        self.dtypes: set[th.dtype] = set()

    def __torch_function__(self, func, types, args=(), kwargs=None):
        out = func(*args, **(kwargs or {}))
        for value in out if isinstance(out, (tuple, list)) else (out,):
            if isinstance(value, th.Tensor) and value.is_floating_point():
                self.dtypes.add(value.dtype)
        return out


def test_fp32_update_never_leaves_fp32():
    """The default path is untouched by the option: no tensor of the update is anything but fp32 (a cast to
    bf16 anywhere in it fails this, on any CPU)."""
    model = AD3(
        "MlpPolicy", gym.make("Pendulum-v1"), batch_size=8, policy_kwargs=dict(net_arch=[16, 16]), seed=0, device="cpu"
    )
    gen = th.Generator().manual_seed(3)
    obs, next_obs = th.randn(8, 3, generator=gen), th.randn(8, 3, generator=gen)
    data = ReplayBufferSamples(
        obs, th.rand(8, 1, generator=gen) * 2 - 1, next_obs, th.zeros(8, 1), th.randn(8, 1, generator=gen)
    )
    with DtypesSeen() as seen:
        model.update(data)
    assert seen.dtypes == {th.float32}
    with DtypesSeen() as seen, precision_module.autocast("bf16", model.device):
        model.critic(obs, data.actions)
    assert th.bfloat16 in seen.dtypes  # the recorder sees a cast where there is one


def test_fp32_is_the_code_before_the_option():
    """The default path computes what it computed when the checksum of three updates was recorded, to within a
    tolerance for another CPU's fp32 kernels. First recorded before ``precision`` existed; recorded again (on an
    AMD EPYC, AVX2) when the critics became SB3's ``ContinuousCritic`` (their initial weights are drawn in SB3's
    order since, so every parameter starts elsewhere) and the default optimizer public ``torch.optim.Adam``; and
    again (on an AMD EPYC, Zen 5) when the critic became SB3's ``ContinuousCritic`` itself, the optimizer TD3's
    (``torch.optim.Adam`` without ``fused``), the soft update SB3's ``polyak_update`` and eq. 9 the paper's
    ``(1 - lambda) Q1 + lambda Q2``: the checksum moved by 1.2e-6 (rounding: the same code with ``fused=True``
    gives the same checksum to 1e-8). The hand-checked update (``test_ad3_update.py``) passed on each.

    Tolerance: other CPUs sum the matrix products in another order (vector width, FMA), which moves each
    parameter by a few fp32 ulps (2**-24 relative); on an AMD EPYC (AVX2) the checksum moved by 5e-9.
    ``ATOL`` = 1e-6 is 200 times that. A change of the update itself moves the parameters it touches by a
    share of a step (Adam's steps are about lr = 1e-3 each), three orders of magnitude above ``ATOL``."""
    assert golden_fp32_run() == pytest.approx(float.fromhex(GOLDEN_FP32), abs=1e-6, rel=0)


GOLDEN_FP32 = "-0x1.6d4483cff5200p+4"  # AMD EPYC (Zen 5), SB3's ContinuousCritic, torch.optim.Adam, polyak_update


def test_precision_is_validated():
    with pytest.raises(ValueError, match="precision"):
        AD3("MlpPolicy", "Pendulum-v1", precision="fp16")
    with pytest.raises(ValueError, match="precision"):
        UDDPG("MlpPolicy", "Pendulum-v1", precision="half")


def test_no_native_bf16_warns_once_and_runs_fp32(monkeypatch, make_model, make_batch, bf16_model):
    monkeypatch.setattr(precision_module, "has_fast_bf16", lambda device: False)
    monkeypatch.setattr(precision_module, "_warned_devices", set())
    with pytest.warns(UserWarning, match="no native bfloat16") as record:
        AD3("MlpPolicy", "Pendulum-v1", precision="bf16", policy_kwargs=dict(net_arch=[8]), device="cpu")
    assert record[0].filename == __file__  # the warning points at the user's line, not at library code
    monkeypatch.setattr(precision_module, "_warned_devices", set())
    with pytest.warns(UserWarning, match="no native bfloat16"):
        assert resolve_dtype("bf16", th.device("cpu")) is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert resolve_dtype("bf16", th.device("cpu")) is None  # once
        model = bf16_model()
        reference = make_model()
    data = make_batch()
    model.update(data)
    reference.update(data)
    for name in NETWORKS:
        for p, q in zip(getattr(model, name).parameters(), getattr(reference, name).parameters(), strict=True):
            assert th.equal(p, q), name


@needs_bf16
def test_save_load_keeps_bf16(tmp_path):
    model = AD3(
        "MlpPolicy",
        "Pendulum-v1",
        precision="bf16",
        learning_starts=20,
        batch_size=16,
        policy_kwargs=dict(net_arch=[16]),
        seed=0,
        device="cpu",
    )
    model.learn(40)
    model.save(tmp_path / "model.zip")
    loaded = AD3.load(tmp_path / "model.zip", device="cpu")
    assert loaded.precision == "bf16"
    for p, q in zip(model.policy.parameters(), loaded.policy.parameters(), strict=True):
        assert th.equal(p, q)
    # the loaded model's update is the bf16 one: identical to the original's on the same batch
    data = make_batch_for(model)
    model.update(data)
    loaded.update(data)
    for p, q in zip(model.policy.parameters(), loaded.policy.parameters(), strict=True):
        assert th.equal(p, q)
    obs = np.zeros((1, 3), dtype=np.float32)
    assert np.array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    fp32 = AD3.load(tmp_path / "model.zip", device="cpu", custom_objects={"precision": "fp32"})
    assert fp32.precision == "fp32"


def make_batch_for(model: AD3):
    th.manual_seed(1)
    return model.replay_buffer.sample(16)


@needs_bf16
def test_uad3_and_uddpg_take_the_option(tmp_path):
    uad3 = UAD3(
        "MlpPolicy",
        "Pendulum-v1",
        n_samples=16,
        precision="bf16",
        policy_kwargs=dict(net_arch=[16]),
        seed=0,
        device="cpu",
    )
    uad3.learn(16 * 3)
    assert uad3.precision == "bf16" and uad3._n_updates == 3
    uddpg = UDDPG(
        "MlpPolicy",
        "Pendulum-v1",
        n_samples=16,
        precision="bf16",
        policy_kwargs=dict(net_arch=[16]),
        seed=0,
        device="cpu",
    )
    uddpg.learn(16 * 3)
    uddpg.save(tmp_path / "uddpg.zip")
    assert UDDPG.load(tmp_path / "uddpg.zip", device="cpu").precision == "bf16"
    # under autocast: the critic's passes in bf16 (the update's own numbers differ from fp32)
    reference = UDDPG("MlpPolicy", "Pendulum-v1", n_samples=16, policy_kwargs=dict(net_arch=[16]), seed=0, device="cpu")
    reference.learn(16 * 3)
    assert any(
        not th.equal(p, q) for p, q in zip(uddpg.critic.parameters(), reference.critic.parameters(), strict=True)
    )


@pytest.mark.skipif(not th.cuda.is_available(), reason="no CUDA device")
def test_bf16_runs_on_cuda():
    """The same path on a GPU: the autocast device type follows the model's device."""
    model = AD3(
        "MlpPolicy",
        "Pendulum-v1",
        precision="bf16",
        learning_starts=20,
        batch_size=16,
        policy_kwargs=dict(net_arch=[16]),
        seed=0,
        device="cuda",
    )
    assert resolve_dtype(model.precision, model.device) == (th.bfloat16 if th.cuda.is_bf16_supported() else None)
    model.learn(40)
    assert all(th.isfinite(p).all() and p.dtype == th.float32 for p in model.policy.parameters())
    uddpg = UDDPG(
        "MlpPolicy",
        "Pendulum-v1",
        n_samples=16,
        precision="bf16",
        policy_kwargs=dict(net_arch=[16]),
        seed=0,
        device="cuda",
    )
    uddpg.learn(16 * 2)
