"""benchmarks/speed.py's --sbx comparison: the FLOP count (by hand, and against torch's own counter on the real
updates), the report's tables, the CPU description, the trees and the benchmark processes. SBX is optional: its
check is skipped when it is not installed. No timing is asserted."""

import sys
from pathlib import Path

import gymnasium as gym
import pytest
import torch as th
from stable_baselines3 import TD3
from torch.utils.flop_counter import FlopCounterMode

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks import speed
from benchmarks.speed import Pass, ad3_passes, pass_macs, sb3_td3_passes, sbx_td3_passes, update_macs
from sb3_ad3 import AD3

th.set_num_threads(1)
ROOT = Path(__file__).resolve().parent.parent


def test_a_pass_counts_its_layers_by_hand():
    """Layers 3 -> 4 -> 2 on 5 rows: 5 * (12 + 8) = 100 multiply-adds forward. Backward with the weights
    training: 12 + 8 weight gradients, and the second layer's input gradient 8 (the first layer's input is data):
    5 * 28 = 140. A frozen network passing gradients to its input: 5 * (12 + 8) = 100; both: 5 * 40 = 200."""
    dims = (3, 4, 2)
    assert pass_macs(Pass("f", dims), 5) == 100
    assert pass_macs(Pass("w", dims, weight_grads=True), 5) == 100 + 140
    assert pass_macs(Pass("w", dims, forward=False, weight_grads=True), 5) == 140
    assert pass_macs(Pass("i", dims, input_grads=True), 5) == 100 + 100
    assert pass_macs(Pass("wi", dims, weight_grads=True, input_grads=True), 5) == 100 + 200
    assert pass_macs(Pass("twin", dims, copies=2, every=0.5), 5) == 100


def test_td3_and_ad3_updates_count_by_hand():
    """Observations 2, actions 1, hidden [3], weight head [2], batch 1: actor 2x3x1 (9 forward), critic 3x3x1
    (12 forward), weight head 2x2x1 (6 forward)."""
    # SB3's TD3: actor target 9, twin critic target 24, twin critic forward + backward 2 * (12 + 9 + 3 + 3) = 54;
    # every 2nd update: the actor forward + backward 9 + 6 + 3 + 3 = 21, Q1 with all gradients 12 + 24 = 36
    assert update_macs(sb3_td3_passes(2, 1, [3], policy_delay=2), 1) == 9 + 24 + 54 + (21 + 36) / 2
    # SBX's TD3: the actor's loss through both critics, input gradients only: 2 * (12 + 9 + 3)
    assert update_macs(sbx_td3_passes(2, 1, [3], policy_delay=2), 1) == 9 + 24 + 54 + (21 + 48) / 2
    # AD3: step 0 actor 9, weight 6, twin critic 24; step 1 as TD3's 9 + 24 + 54; step 2 weight target 6, twin
    # critic through the actor 48, actor backward 12; step 3 actor 9, twin critic 24; step 4 weight backward 4 + 2 + 2
    macs = 9 + 6 + 24 + 9 + 24 + 54 + 6 + 48 + 12 + 9 + 24 + 8
    assert update_macs(ad3_passes(2, 1, [3], [2], policy_delay=1), 1) == macs == 233
    # with TD3's schedule the delayed steps (0, 2, 3, 4) count half
    delayed = 9 + 6 + 24 + 6 + 48 + 12 + 9 + 24 + 8
    assert update_macs(ad3_passes(2, 1, [3], [2], policy_delay=2), 1) == (macs - delayed) + delayed / 2


@pytest.mark.parametrize("algo", ["TD3", "AD3"])
def test_the_count_is_what_torch_computes_in_the_update(algo):
    """The analytic count equals torch's own FLOP counter over the matmuls the real ``train()`` dispatches (forward
    and backward), so it follows the update as implemented."""
    env = gym.make("AD3/RobotArm6-v1")
    obs, act = env.observation_space.shape[0], env.action_space.shape[0]
    arch, batch = [40, 30], 16
    if algo == "TD3":
        model = TD3("MlpPolicy", env, batch_size=batch, learning_starts=50, policy_kwargs=dict(net_arch=arch), seed=0)
        passes = sb3_td3_passes(obs, act, arch, model.policy_delay)
    else:
        kwargs = dict(net_arch=arch, weight_net_arch=[8, 8])
        model = AD3("MlpPolicy", env, batch_size=batch, learning_starts=50, policy_kwargs=kwargs, seed=0)
        passes = ad3_passes(obs, act, arch, [8, 8], model.policy_delay)
    model.learn(50)
    model.train(gradient_steps=2, batch_size=batch)
    with FlopCounterMode(display=False) as counter:
        model.train(gradient_steps=2, batch_size=batch)  # 2 updates: TD3's actor step once
    assert counter.get_total_flops() / 2 == 2 * update_macs(passes, batch)


def test_the_worker_describes_what_it_counts():
    model = AD3("MlpPolicy", "AD3/RobotArm6-v1", policy_kwargs=dict(net_arch=[40, 30]), seed=0)
    info = speed.describe_model("AD3", model, [40, 30])
    assert info == dict(
        kind="ad3",
        obs_dim=25,
        act_dim=6,
        arch=[40, 30],
        policy_delay=1,
        weight_arch=[64, 64],
        actor_objective="adaptive",
    )
    assert speed.algo_passes(info) == ad3_passes(25, 6, [40, 30], [64, 64], 1)
    assert speed.algo_passes(dict(info, kind="other")) is None


def test_cpu_info_reads_the_flags(tmp_path):
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text(
        "processor\t: 0\nvendor_id\t: GenuineIntel\ncpu family\t: 6\nmodel\t\t: 143\n"
        "model name\t: Intel(R) Xeon(R) Platinum\nflags\t\t: fpu avx2 avx512f avx512_bf16 amx_bf16 amx_tile\n\n"
        "processor\t: 1\nvendor_id\t: Other\n"
    )
    cpu = speed.cpu_info(str(cpuinfo))
    assert (cpu["vendor"], cpu["family"], cpu["model"], cpu["model name"]) == (
        "GenuineIntel",
        "6",
        "143",
        "Intel(R) Xeon(R) Platinum",
    )
    assert cpu["amx"] and cpu["avx512_bf16"] and cpu["avx512f"] and cpu["avx2"]
    assert "AMX yes, AVX512-BF16 yes, AVX512F yes, AVX2 yes" in speed.describe_cpu(cpu)
    cpuinfo.write_text("vendor_id\t: AuthenticAMD\ncpu family\t: 26\nflags\t\t: avx2\n")
    cpu = speed.cpu_info(str(cpuinfo))
    assert cpu["avx2"] and not (cpu["amx"] or cpu["avx512_bf16"] or cpu["avx512f"])


def test_the_tables_format():
    assert speed.markdown_table(["a", "long"], [[1, 2.5], ["xyz", ""]]) == [
        "| a   | long |",
        "|-----|------|",
        "| 1   | 2.5  |",
        "| xyz |      |",
    ]
    gemms = [
        dict(kernel="fast", shape=(2, 3, 4), gflops=200.0, error=4e-3, fp32=False),
        dict(kernel="exact", shape=(2, 3, 4), gflops=100.0, error=4e-7, fp32=True),
        dict(kernel="exact", shape=(8, 8, 8), gflops=120.0, error=5e-7, fp32=True),
    ]
    assert speed.peak_of(gemms)["gflops"] == 120.0  # the fastest that computed in fp32
    assert speed.peak_of(gemms[:1]) is None
    table = speed.gemm_table(gemms)
    assert table[0] == "| kernel | 2x3 @ 3x4: GFLOP/s (rel. error) | 8x8 @ 8x8: GFLOP/s (rel. error) |"
    assert "200.0 (4.0e-03, not fp32)" in table[2] and table[2].rstrip().endswith("| -                               |")
    results = [
        dict(name="SB3 TD3", tree="current", ms=8.0, wall=[8.0, 9.0], cpu=[7.0, 7.5], flops=8e8, first_s=0.5),
        dict(name="AD3", tree="current", ms=16.0, wall=[16.0, 17.0], cpu=[15.0, 15.0], flops=1.6e9, first_s=1.0),
        dict(name="SBX TD3", tree="sbx", ms=4.0, wall=[4.0, 4.0], cpu=[3.9, 3.9], flops=8e8, first_s=5.0),
        dict(name="SBX SAC", tree="sbx", ms=5.0, wall=[5.0, 5.0], cpu=[5.0, 5.0], flops=None, first_s=6.0),
    ]
    table = speed.speed_table(results, peak_gflops=200.0)
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in table]
    assert cells[0][:3] == ["algorithm", "code", "wall ms/update"]
    # AD3: 16 ms, 2x TD3's, 4x SBX's; 1.6 GFLOP in 16 ms = 100 GFLOP/s, half the peak
    assert cells[3] == [
        "AD3",
        "current",
        "16.50",
        "16.00-17.00",
        "15.00",
        "2.00",
        "4.00",
        "1600.0",
        "100.0",
        "50%",
        "1.00",
    ]
    assert cells[5][-4:] == ["-", "-", "-", "6.00"]
    assert speed.paired_ratio([2.0, 6.0, 3.0], [1.0, 2.0, 3.0]) == 2.0


def test_trees_are_checkouts_with_labels(tmp_path):
    assert speed.parse_trees([f"before={ROOT}", str(ROOT)]) == [("before", ROOT), (ROOT.name, ROOT)]
    with pytest.raises(SystemExit, match="holds no sb3_ad3"):
        speed.parse_trees([str(tmp_path)])
    with pytest.raises(SystemExit, match="must differ"):
        speed.parse_trees([f"a={ROOT}", f"a={ROOT}"])


def test_the_gemm_kernels_leave_torchs_settings_as_they_were():
    """The oneDNN route is set for its rows only; the fp32 kernels' error against float64 is fp32's."""
    before = th.backends.mkldnn.matmul.fp32_precision
    rows = speed.torch_gemms([(8, 16, 4)], budget_s=0.01)
    assert th.backends.mkldnn.matmul.fp32_precision == before
    kernels = {row["kernel"]: row for row in rows}
    assert any("oneDNN" in kernel for kernel in kernels) and any("numpy" in kernel for kernel in kernels)
    assert not kernels["torch bf16 mm (bf16 tensors)"]["fp32"]
    assert all(row["error"] < speed.FP32_EXACT for kernel, row in kernels.items() if "default" in kernel)


def small_setup(worker: speed.Worker, name: str) -> dict:
    return worker.ask(cmd="setup", name=name, env="AD3/RobotArm6-v1", arch=[16], batch=8, fill=40, updates=2, seed=0)


def test_a_torch_worker_times_ad3_from_its_tree():
    worker = speed.Worker("torch", ROOT)
    try:
        info = worker.ask(cmd="info")
        assert Path(info["sb3_ad3"]) == ROOT / "sb3_ad3" and info["torch_threads"] == 1
        setup = small_setup(worker, "AD3")
        assert setup["kind"] == "ad3" and setup["first_s"] > 0
        timed = worker.ask(cmd="time", name="AD3")
        assert timed["wall_s"] > 0 and timed["cpu_s"] >= 0
        with pytest.raises(RuntimeError, match="unknown request"):
            worker.ask(cmd="nothing")
    finally:
        worker.close()
    assert worker.process.returncode == 0


def test_an_sbx_worker_times_td3_on_one_xla_thread():
    pytest.importorskip("sbx")
    worker = speed.Worker("jax", ROOT)
    try:
        assert speed.XLA_ONE_THREAD in worker.ask(cmd="info")["xla_flags"]
        assert small_setup(worker, "SBX TD3")["kind"] == "sbx-td3"
        assert worker.ask(cmd="time", name="SBX TD3")["wall_s"] > 0
        rows = worker.ask(cmd="gemm", shapes=[[8, 16, 4]], budget_s=0.01)["rows"]
        assert rows[0]["fp32"] and rows[0]["error"] < speed.FP32_EXACT
    finally:
        worker.close()


def test_the_report_names_trees_by_commit_not_by_folder():
    commit = speed.tree_commit(ROOT)
    shown = speed.shown_command(["--sbx", "--tree", f"before={ROOT}", "--compare-tree", str(ROOT), "--repeats", "7"])
    assert shown == [
        "--sbx",
        "--tree",
        f"before=<checkout of {commit}>",
        "--compare-tree",
        f"<checkout of {commit}>",
        "--repeats",
        "7",
    ]
    assert speed.shown_command([f"--tree={ROOT}"]) == [f"--tree=<checkout of {commit}>"]
