"""The fp32 matrix products of the updates: the fastest kernel that computes in fp32 on this CPU, checked at run
time, applied only inside ``train()``; torch's global settings as they were after ``import sb3_ad3`` and after
``learn``. The tests hold on every CPU kind: where oneDNN's products are fp32 (AMD Zen 5), where they would be
bf16 (Intel with AMX: the route is refused) and where torch keeps MKL anyway (AVX2 only)."""

import json
import logging
import subprocess
import sys

import gymnasium as gym
import pytest
import torch as th
from torch.nn import functional as F

import sb3_ad3.common.precision as precision_module
from sb3_ad3 import AD3, UAD3, UDDPG, UTD3

STATE = """
import json, torch as th
def state():
    return dict(
        threads=th.get_num_threads(),
        interop_threads=th.get_num_interop_threads(),
        float32_matmul_precision=th.get_float32_matmul_precision(),
        fp32_precision=th.backends.fp32_precision,
        mkldnn_fp32_precision=th.backends.mkldnn.fp32_precision,
        mkldnn_matmul=th.backends.mkldnn.matmul.fp32_precision,
        mkldnn_conv=th.backends.mkldnn.conv.fp32_precision,
        mkldnn_enabled=th.backends.mkldnn.enabled,
        autocast=th.is_autocast_enabled("cpu"),
        default_dtype=str(th.get_default_dtype()),
        deterministic=th.are_deterministic_algorithms_enabled(),
        grad=th.is_grad_enabled(),
    )
"""
namespace: dict = {}
exec(STATE, namespace)
torch_state = namespace["state"]


def test_import_leaves_torchs_settings_alone():
    code = STATE + "before = state()\nimport sb3_ad3\nprint(json.dumps([before, state()]))"
    before, after = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, check=True).stdout)
    assert after == before


@pytest.mark.parametrize("algorithm", [AD3, UAD3, UDDPG, UTD3])
def test_learn_leaves_torchs_settings_alone_and_trains_on_the_route(algorithm):
    before = torch_state()
    kwargs = dict(learning_starts=32, batch_size=32) if algorithm is AD3 else dict(n_samples=32)
    model = algorithm("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[64, 64]), device="cpu", **kwargs)
    seen: list[str] = []
    model.critic.optimizer.register_step_pre_hook(
        lambda optimizer, args, kwargs: seen.append(th.backends.mkldnn.matmul.fp32_precision)
    )
    model.learn(32 * 4)
    assert torch_state() == before
    assert seen and set(seen) == {"bf16" if model._use_matmul_route else "none"}
    assert model.matmul_route.startswith("oneDNN" if model._use_matmul_route else "torch's default")


def test_the_routes_error_on_a_layer_of_the_update_is_fp32s():
    """A hidden layer of the update ([400, 300] at batch 200), forward and weight gradient, on the kernel that
    ``train()`` runs: relative error against float64 at most 1e-6 (fp32's here: 2-4e-7; bf16's: 4e-3)."""
    model = AD3("MlpPolicy", gym.make("Pendulum-v1"), batch_size=200, policy_kwargs=dict(net_arch=[400, 300]))
    layer = model.critic.qf0[2]
    gen = th.Generator().manual_seed(0)
    inputs = th.relu(th.randn(200, 400, generator=gen))
    grad_out = th.randn(200, 300, generator=gen)
    with th.no_grad(), model.fp32_matmul(200):
        output = F.linear(inputs, layer.weight, layer.bias)
        weight_grad = grad_out.T @ inputs
    exact = F.linear(inputs.double(), layer.weight.detach().double(), layer.bias.detach().double())
    exact_grad = grad_out.double().T @ inputs.double()
    for got, want in ((output, exact), (weight_grad, exact_grad)):
        assert float((got.double() - want).norm() / want.norm()) <= 1e-6


def test_a_route_that_is_not_fp32_is_refused_and_the_reason_logged(monkeypatch, caplog):
    """As on a CPU with AMX, where oneDNN may compute fp32 products in bf16: torch's default kernel runs."""
    monkeypatch.setattr(precision_module, "route_errors", lambda m, k, n: (3e-7, 4e-3))
    model = AD3("MlpPolicy", "Pendulum-v1", learning_starts=16, batch_size=16, policy_kwargs=dict(net_arch=[8]))
    seen: list[str] = []
    model.critic.optimizer.register_step_pre_hook(
        lambda optimizer, args, kwargs: seen.append(th.backends.mkldnn.matmul.fp32_precision)
    )
    with caplog.at_level(logging.INFO, logger=precision_module.__name__):
        model.learn(40)
    assert set(seen) == {"none"} and not model._use_matmul_route
    assert "4.0e-03" in model.matmul_route and "not fp32 arithmetic" in model.matmul_route
    assert any("4.0e-03" in record.getMessage() for record in caplog.records)


def test_a_users_own_setting_is_left_as_it_is():
    model = AD3("MlpPolicy", "Pendulum-v1", learning_starts=16, batch_size=16, policy_kwargs=dict(net_arch=[8]))
    seen: list[str] = []
    model.critic.optimizer.register_step_pre_hook(
        lambda optimizer, args, kwargs: seen.append(th.backends.mkldnn.matmul.fp32_precision)
    )
    th.backends.mkldnn.matmul.fp32_precision = "ieee"
    try:
        model.learn(40)
        assert set(seen) == {"ieee"} and th.backends.mkldnn.matmul.fp32_precision == "ieee"
    finally:
        th.backends.mkldnn.matmul.fp32_precision = "none"


def test_the_decision_is_not_saved(tmp_path):
    model = AD3("MlpPolicy", "Pendulum-v1", learning_starts=16, batch_size=16, policy_kwargs=dict(net_arch=[8]))
    model.learn(40)
    model.save(tmp_path / "m.zip")
    loaded = AD3.load(tmp_path / "m.zip")
    assert loaded._use_matmul_route is None and loaded.matmul_route == ""  # decided again on the machine that runs it
