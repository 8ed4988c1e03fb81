"""Updates per second, measured side by side in one process (ratios are what to compare).

1. AD3 against SB3's TD3, both with their defaults (AD3: policy_delay=1 as Algorithm 1; TD3:
   policy_delay=2), same env (Pendulum-v1), network, batch size and thread count; also AD3 with
   ``policy_delay=2`` (TD3's schedule) for a like-for-like count of actor updates.
   Two numbers each: ``train()`` alone on a filled replay buffer, and ``learn()`` with one env
   step per update (what a user sees).
2. bfloat16 (``AD3(precision="bf16")``, see ``sb3_ad3.common.precision``) beside fp32 AD3 and
   fp32 TD3, and, for fairness, the plain wrapper: ``train()`` under ``torch.autocast`` in bf16 (its
   cache off: with it on, the optimizers' in-place steps would leave the passes on stale weights)
   for TD3 (``TD3-autocast``) and for fp32 AD3 (``AD3-autocast``); and bf16 AD3 on TD3's schedule
   (``AD3-bf16(delay=2)``: the actor, lambda and targets every 2nd update).
3. One UAD3 iteration (N virtual agents: sampling, actions, batched step, one AD3 update)
   against one AD3 update at batch N, and UDDPG against SB3's DDPG likewise.
4. The ablations of the weight (``--only-ablations``): AD3 against AD3 with lambda fixed (``AD3-fixed``) and with
   the actor on min(Q1, Q2) (``AD3-min``), neither training the weight head, and against TD3: what the adaptive
   weight costs per update.
5. ``--sbx``: milliseconds per update of ``train()`` for SB3's TD3, AD3 and SBX's (Stable-Baselines3 in JAX) TD3,
   SAC and CrossQ on ``AD3/RobotArm6-v1``, [400, 300], batch 200, one thread, each framework in a process of its
   own (JAX with one XLA thread), rounds interleaved; SBX's JIT compile (its first call) apart; the FLOPs of one
   update counted from the layer shapes (:func:`pass_macs`), the GFLOP/s reached and the fraction of the machine's
   peak, the best fp32 GEMM any kernel here reaches (torch's default BLAS, oneDNN through
   ``torch.backends.mkldnn.matmul.fp32_precision``, numpy, JAX; each checked against float64); the CPU.
   ``--tree LABEL=DIR`` (repeatable) or ``--compare-tree DIR`` also times AD3 and TD3 from another checkout of this
   repository (its ``sb3_ad3`` first on ``sys.path``), interleaved with this tree's: a change measured before
   and after in one run. Writes a Markdown report (``--report``, default ``benchmarks/results/speed_sbx.md``).

Repeats are interleaved (A, B, A, B, ...) so that load from other processes hits both alike;
the ratio of medians is reported (``--clock cpu``: rates per CPU-second of this process), with the
load averages of the machine (other processes) before and after. ``--txt`` appends the printed table
to a text file; ``--out`` appends the rows to a CSV (its columns widened if they differ).

    python benchmarks/speed.py                       # [64,64], [256,256], [400,300], batch 256
    python benchmarks/speed.py --arch 256,256 --batch 100 --updates 500 --repeats 5
    python benchmarks/speed.py --out benchmarks/results/speed.csv --txt benchmarks/results/speed.txt
    python benchmarks/speed.py --arch 400,300 --only-bf16                 # the bf16 comparison alone
    python benchmarks/speed.py --arch 400,300 --batch 200 --only-ablations  # the weight's cost per update
    python benchmarks/speed.py --sbx --clock cpu --repeats 7                # beside SBX (pip install ".[speed]")
    python benchmarks/speed.py --sbx --no-current --tree before=../old --tree after=.  # before/after, one run
"""

from __future__ import annotations

import argparse
import csv
import datetime
import json
import os
import platform
import shlex
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import DDPG, TD3
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_ad3 import AD3, UAD3, UDDPG

ROOT = Path(__file__).resolve().parent.parent
if __package__ in (None, ""):  # python benchmarks/speed.py
    sys.path.insert(0, str(ROOT))


def under_autocast(cls: type[OffPolicyAlgorithm]) -> type[OffPolicyAlgorithm]:
    """``cls`` whose ``train()`` runs under ``torch.autocast`` in bf16, cache off (the plain wrapper)."""

    class Autocast(cls):  # type: ignore[valid-type, misc]
        def train(self, gradient_steps: int, batch_size: int = 100) -> None:
            with th.autocast(device_type=self.device.type, dtype=th.bfloat16, cache_enabled=False):
                super().train(gradient_steps, batch_size)

    Autocast.__name__ = f"{cls.__name__}Autocast"
    return Autocast


ALGOS: dict[str, Callable[..., OffPolicyAlgorithm]] = {
    "TD3": TD3,
    "AD3": AD3,
    "AD3(delay=2)": lambda *a, **k: AD3(*a, policy_delay=2, **k),
    "DDPG": DDPG,
    "AD3-bf16": lambda *a, **k: AD3(*a, precision="bf16", **k),
    "AD3-bf16(delay=2)": lambda *a, **k: AD3(*a, precision="bf16", policy_delay=2, **k),
    "TD3-autocast": under_autocast(TD3),
    "AD3-autocast": under_autocast(AD3),
    "AD3-fixed": lambda *a, **k: AD3(*a, actor_objective="fixed", **k),
    "AD3-min": lambda *a, **k: AD3(*a, actor_objective="min", **k),
}
ABLATIONS = ["TD3", "AD3", "AD3-fixed", "AD3-min"]
#: the clock of the timings: wall time (``--clock wall``) or this process's CPU time (``--clock cpu``)
CLOCK = [time.perf_counter]
BF16 = ["TD3", "TD3-autocast", "AD3", "AD3-autocast", "AD3-bf16", "AD3-bf16(delay=2)"]
UNBIASED: dict[str, Callable[..., OffPolicyAlgorithm]] = {"UAD3": UAD3, "UDDPG": UDDPG}


def make_model(
    algo: str, arch: list[int], batch: int, seed: int = 0, env_id: str = "Pendulum-v1"
) -> OffPolicyAlgorithm:
    env = gym.make(env_id)
    if algo in UNBIASED:
        return UNBIASED[algo](
            "MlpPolicy", env, n_samples=batch, policy_kwargs=dict(net_arch=arch), seed=seed, device="cpu"
        )
    return ALGOS[algo](
        "MlpPolicy",
        env,
        batch_size=batch,
        learning_starts=batch,
        policy_kwargs=dict(net_arch=arch),
        seed=seed,
        device="cpu",
    )


def time_train(model: OffPolicyAlgorithm, updates: int, batch: int) -> float:
    """Updates per second of ``train()`` alone (the buffer is filled first, untimed)."""
    if model.replay_buffer.size() < batch:  # type: ignore[union-attr]
        model.learn(batch + 1)
    model.train(gradient_steps=10, batch_size=batch)  # warm-up
    start = CLOCK[0]()
    model.train(gradient_steps=updates, batch_size=batch)
    return updates / (CLOCK[0]() - start)


def time_learn(model: OffPolicyAlgorithm, updates: int) -> float:
    """Updates per second of ``learn()``: one env step (or one virtual-agent batch) per update."""
    if model._n_updates == 0:
        model.learn(getattr(model, "n_samples", 1) * 10 + model.learning_starts)  # warm-up, buffer filled
    start_updates = model._n_updates
    timesteps = updates * getattr(model, "n_samples", 1)
    start = CLOCK[0]()
    model.learn(timesteps, reset_num_timesteps=False)
    return (model._n_updates - start_updates) / (CLOCK[0]() - start)


def compare(names: list[str], mode: str, arch: list[int], args: argparse.Namespace, batch: int) -> dict[str, float]:
    models = {name: make_model(name, arch, batch, env_id=args.env or "Pendulum-v1") for name in names}
    rates: dict[str, list[float]] = {name: [] for name in names}
    for _ in range(args.repeats):
        for name, model in models.items():
            if mode == "train":
                rates[name].append(time_train(model, args.updates, batch))
            else:
                rates[name].append(time_learn(model, args.updates))
    return {name: statistics.median(r) for name, r in rates.items()}


# ---------------------------------------------------------------------------------------------------------------
# --sbx: AD3 and SB3's TD3 beside SBX (Stable-Baselines3 in JAX), FLOPs, the machine's GEMM peak, other trees
# ---------------------------------------------------------------------------------------------------------------

SBX_DEFAULT_ENV = "AD3/RobotArm6-v1"
#: JAX on one thread: no Eigen thread pool, one intra-op thread (set before JAX is imported, in its own process)
XLA_ONE_THREAD = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
#: a GEMM whose relative error against float64 is at most this computed in fp32 (bf16 inputs give ~1e-3)
FP32_EXACT = 1e-5
#: the GEMM shapes of the peak, (m, k, n): C[m, n] = A[m, k] @ B[k, n]; the update's layer is added at run time
PEAK_SHAPES = ((2048, 2048, 2048),)
TORCH_ALGOS = ("SB3 TD3", "AD3")
SBX_ALGOS = ("SBX TD3", "SBX SAC", "SBX CrossQ")
PROTOCOL = "@@speed "


@dataclass(frozen=True)
class Pass:
    """One pass of a network in an update, for counting its matmul work (:func:`pass_macs`).

    ``dims`` are the widths of the network's linear layers, input first (a [400, 300] critic on 25
    observations and 6 actions: ``(31, 400, 300, 1)``); ``copies`` how many such networks run it (2 for
    a twin critic); ``forward`` whether its forward pass is counted here (a forward kept with its graph
    and back-propagated later is counted once, where it runs); ``weight_grads``/``input_grads``: what
    its backward pass computes (none: no backward); ``every``: the share of updates that run it
    (1/policy_delay for the delayed steps).
    """

    what: str
    dims: tuple[int, ...]
    copies: int = 1
    forward: bool = True
    weight_grads: bool = False
    input_grads: bool = False
    every: float = 1.0


def pass_macs(p: Pass, batch: int) -> float:
    """Multiply-adds of one pass on ``batch`` rows, counted from the layer shapes.

    The counting rule: a linear layer with ``i`` inputs and ``o`` outputs costs ``batch * i * o``
    multiply-adds forward; its backward costs ``batch * i * o`` for the weight gradient (when the
    weights train) plus ``batch * i * o`` for the gradient of its input (when something before it needs
    one: earlier layers that train, or the network's input), so backward = 2 x forward for a layer that
    needs both (the usual rule), 1 x for a first layer on data (weights only) or for a frozen network
    that only passes gradients through to its input. Bias adds, activations, losses, the optimizer and
    the Polyak updates are not counted (they are not GEMMs). FLOPs = 2 x multiply-adds.
    """
    layers = list(zip(p.dims[:-1], p.dims[1:], strict=True))
    forward = sum(i * o for i, o in layers)
    backward = 0
    if p.weight_grads or p.input_grads:
        for depth, (i, o) in enumerate(layers):
            if p.weight_grads:
                backward += i * o
            if depth > 0 or p.input_grads:
                backward += i * o
    return float(batch * p.copies * ((forward if p.forward else 0) + backward) * p.every)


def update_macs(passes: Sequence[Pass], batch: int) -> float:
    """Multiply-adds of one update: the sum of its passes (:func:`pass_macs`)."""
    return sum(pass_macs(p, batch) for p in passes)


def sb3_td3_passes(obs_dim: int, act_dim: int, arch: Sequence[int], policy_delay: int = 2) -> list[Pass]:
    """SB3's ``TD3.train`` per update: the targets and the twin critic's step every update; every
    ``policy_delay``-th update the actor's step through ``critic.q1_forward`` (Q1 only, whose parameters
    are not frozen, so the backward also computes Q1's weight gradients)."""
    actor, critic = (obs_dim, *arch, act_dim), (obs_dim + act_dim, *arch, 1)
    d = 1.0 / policy_delay
    return [
        Pass("actor target", actor),
        Pass("critic targets", critic, copies=2),
        Pass("critics: forward, backward", critic, copies=2, weight_grads=True),
        Pass("actor: forward, backward", actor, weight_grads=True, every=d),
        Pass("Q1 through the actor", critic, weight_grads=True, input_grads=True, every=d),
    ]


def sbx_td3_passes(obs_dim: int, act_dim: int, arch: Sequence[int], policy_delay: int = 2) -> list[Pass]:
    """SBX's ``TD3`` per update: as SB3's, but the actor's loss is min(Q1, Q2) (both critics, their
    parameters not differentiated: input gradients only)."""
    actor, critic = (obs_dim, *arch, act_dim), (obs_dim + act_dim, *arch, 1)
    d = 1.0 / policy_delay
    return [
        Pass("actor target", actor),
        Pass("critic targets", critic, copies=2),
        Pass("critics: forward, backward", critic, copies=2, weight_grads=True),
        Pass("actor: forward, backward", actor, weight_grads=True, every=d),
        Pass("critics through the actor", critic, copies=2, input_grads=True, every=d),
    ]


def ad3_passes(
    obs_dim: int, act_dim: int, arch: Sequence[int], weight_arch: Sequence[int], policy_delay: int = 1
) -> list[Pass]:
    """AD3's update (``sb3_ad3.ad3.ad3.AD3._update``, adaptive weight), steps 0-5:

    0. the actor and the weight head forward (kept with their graphs for steps 2 and 4), the twin critic
       on them without gradients (the old combined value, eq. 9);
    1. the actor target and the twin critic target; the twin critic forward and backward (eqs. 3, 4);
    2. the target weight head; the twin critic on the actor's actions, frozen (input gradients only),
       and the actor's backward (eq. 6);
    3. the re-evaluation: the new actor and the twin critic without gradients (eq. 8's sign);
    4. the weight head's backward (eq. 7);
    5. the soft updates (not GEMMs).

    Steps 0 and 2-4 run every ``policy_delay``-th update (Algorithm 1: every update).
    """
    actor, critic = (obs_dim, *arch, act_dim), (obs_dim + act_dim, *arch, 1)
    weight = (obs_dim, *weight_arch, 1)
    d = 1.0 / policy_delay
    return [
        Pass("0: actor", actor, every=d),
        Pass("0: weight head", weight, every=d),
        Pass("0: critics, old combined value", critic, copies=2, every=d),
        Pass("1: actor target", actor),
        Pass("1: critic targets", critic, copies=2),
        Pass("1: critics: forward, backward", critic, copies=2, weight_grads=True),
        Pass("2: weight target", weight, every=d),
        Pass("2: critics through the actor", critic, copies=2, input_grads=True, every=d),
        Pass("2: actor backward", actor, forward=False, weight_grads=True, every=d),
        Pass("3: new actor", actor, every=d),
        Pass("3: critics, re-evaluation", critic, copies=2, every=d),
        Pass("4: weight head backward", weight, forward=False, weight_grads=True, every=d),
    ]


def algo_passes(info: dict[str, Any]) -> list[Pass] | None:
    """The passes of one update of the algorithm a worker described (``None``: not counted)."""
    obs, act, arch, delay = info["obs_dim"], info["act_dim"], info["arch"], info["policy_delay"]
    if info["kind"] == "sb3-td3":
        return sb3_td3_passes(obs, act, arch, delay)
    if info["kind"] == "sbx-td3":
        return sbx_td3_passes(obs, act, arch, delay)
    if info["kind"] == "ad3":
        return ad3_passes(obs, act, arch, info["weight_arch"], delay)
    return None


def cpu_info(path: str = "/proc/cpuinfo") -> dict[str, Any]:
    """The first CPU's vendor, family, model and name, and which of AMX, AVX512-BF16, AVX512F and AVX2 its
    flags list (Linux's ``/proc/cpuinfo``; ``platform`` elsewhere)."""
    fields: dict[str, str] = {}
    try:
        with open(path) as f:
            for line in f:
                if not line.strip():
                    if fields:
                        break
                    continue
                key, _, value = line.partition(":")
                fields[key.strip()] = value.strip()
    except OSError:
        pass
    flags = set(fields.get("flags", "").split())
    return {
        "model name": fields.get("model name", platform.processor() or platform.machine()),
        "vendor": fields.get("vendor_id", "?"),
        "family": fields.get("cpu family", "?"),
        "model": fields.get("model", "?"),
        "amx": bool(flags & {"amx_tile", "amx_bf16", "amx_int8"}),
        "avx512_bf16": "avx512_bf16" in flags,
        "avx512f": "avx512f" in flags,
        "avx2": "avx2" in flags,
        "cpus": os.cpu_count(),
    }


def describe_cpu(cpu: dict[str, Any]) -> str:
    yes = {True: "yes", False: "no"}
    return (
        f"{cpu['model name']} (vendor {cpu['vendor']}, family {cpu['family']}, model {cpu['model']}, "
        f"{cpu['cpus']} logical CPUs): AMX {yes[cpu['amx']]}, AVX512-BF16 {yes[cpu['avx512_bf16']]}, "
        f"AVX512F {yes[cpu['avx512f']]}, AVX2 {yes[cpu['avx2']]}"
    )


def relative_error(c: np.ndarray, reference: np.ndarray) -> float:
    """||c - reference|| / ||reference|| (Frobenius), the reference a float64 product."""
    return float(np.linalg.norm(c.astype(np.float64) - reference) / np.linalg.norm(reference))


def best_gflops(
    fn: Callable[..., Any],
    inputs: Sequence[Any],
    flops: float,
    budget_s: float = 0.4,
    blocks: int = 5,
    clock: Callable[[], float] = time.perf_counter,
) -> float:
    """The best GFLOP/s of ``fn(*inputs)`` (one GEMM of ``flops``) over ``blocks`` timed blocks of about ``budget_s``
    / ``blocks`` seconds each, after two warm-up calls; ``clock``: wall time, or ``time.process_time`` (this
    process's CPU time, less sensitive to other processes on the same cores)."""
    fn(*inputs), fn(*inputs)
    start = clock()
    fn(*inputs)
    per_call = max(clock() - start, 1e-7)
    calls = max(1, int(budget_s / blocks / per_call))
    best = float("inf")
    for _ in range(blocks):
        start = clock()
        for _ in range(calls):
            fn(*inputs)
        best = min(best, (clock() - start) / calls)
    return flops / best / 1e9


def gemm_inputs(m: int, k: int, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """fp32 A (m, k), B (k, n) with standard normal entries and their float64 product."""
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((m, k)).astype(np.float32)
    b = rng.standard_normal((k, n)).astype(np.float32)
    return a, b, a.astype(np.float64) @ b.astype(np.float64)


def torch_gemms(
    shapes: Sequence[tuple[int, int, int]], budget_s: float = 0.4, clock: Callable[[], float] = time.perf_counter
) -> list[dict[str, Any]]:
    """GFLOP/s and relative error against float64 of torch's and numpy's GEMM kernels on this process's threads:
    torch fp32 ``mm`` and ``F.linear`` (torch's default CPU BLAS), the same with
    ``torch.backends.mkldnn.matmul.fp32_precision = "bf16"`` (fp32 matmuls to oneDNN, which may compute in bf16
    where the CPU has AMX: the error says which), torch on bf16 tensors (not fp32: never the peak) and numpy."""
    rows: list[dict[str, Any]] = []
    blas = next((part.split("=")[1] for part in th.__config__.show().split(",") if "BLAS_INFO=" in part), "?")
    blas = blas.strip()
    try:
        numpy_blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]["name"]  # type: ignore[index]
    except Exception:
        numpy_blas = "?"
    mkldnn_matmul = getattr(getattr(th.backends, "mkldnn", None), "matmul", None)
    has_flag = mkldnn_matmul is not None and hasattr(mkldnn_matmul, "fp32_precision")
    kernels: list[tuple[str, str, Callable[..., Any]]] = [
        (f"torch fp32 mm (default: {blas})", "default", lambda a, b, bt: th.mm(a, b)),
        (f"torch fp32 F.linear (default: {blas})", "default", lambda a, b, bt: th.nn.functional.linear(a, bt)),
    ]
    if has_flag:
        kernels += [
            ('torch fp32 mm, mkldnn fp32_precision="bf16" (oneDNN)', "bf16", lambda a, b, bt: th.mm(a, b)),
            (
                'torch fp32 F.linear, mkldnn fp32_precision="bf16" (oneDNN)',
                "bf16",
                lambda a, b, bt: th.nn.functional.linear(a, bt),
            ),
        ]
    for m, k, n in shapes:
        a_np, b_np, reference = gemm_inputs(m, k, n)
        a, b = th.from_numpy(a_np), th.from_numpy(b_np)
        bt = b.t().contiguous()
        flops = 2.0 * m * k * n
        for name, setting, fn in kernels:
            previous = mkldnn_matmul.fp32_precision if has_flag else None  # type: ignore[union-attr]
            try:
                if has_flag:
                    mkldnn_matmul.fp32_precision = "bf16" if setting == "bf16" else previous  # type: ignore[union-attr]
                with th.no_grad():
                    error = relative_error(fn(a, b, bt).numpy(), reference)
                    gflops = best_gflops(fn, (a, b, bt), flops, budget_s, clock=clock)
            finally:
                if has_flag:
                    mkldnn_matmul.fp32_precision = previous  # type: ignore[union-attr]
            rows.append(dict(kernel=name, shape=(m, k, n), gflops=gflops, error=error, fp32=error <= FP32_EXACT))
        a16, b16 = a.bfloat16(), b.bfloat16()
        with th.no_grad():
            error = relative_error(th.mm(a16, b16).float().numpy(), reference)
            gflops = best_gflops(th.mm, (a16, b16), flops, budget_s, clock=clock)
        rows.append(
            dict(kernel="torch bf16 mm (bf16 tensors)", shape=(m, k, n), gflops=gflops, error=error, fp32=False)
        )
        error = relative_error(a_np @ b_np, reference)
        gflops = best_gflops(np.matmul, (a_np, b_np), flops, budget_s, clock=clock)
        rows.append(
            dict(
                kernel=f"numpy fp32 matmul ({numpy_blas})",
                shape=(m, k, n),
                gflops=gflops,
                error=error,
                fp32=error <= FP32_EXACT,
            )
        )
    return rows


def jax_gemms(
    shapes: Sequence[tuple[int, int, int]], budget_s: float = 0.4, clock: Callable[[], float] = time.perf_counter
) -> list[dict[str, Any]]:
    """GFLOP/s and relative error against float64 of ``jax.jit(a @ b)`` in fp32 (XLA), as
    :func:`torch_gemms` (run in the JAX worker, whose XLA_FLAGS set its threads)."""
    import jax
    import jax.numpy as jnp

    matmul = jax.jit(jnp.matmul)
    rows = []
    for m, k, n in shapes:
        a_np, b_np, reference = gemm_inputs(m, k, n)
        a, b = jnp.asarray(a_np), jnp.asarray(b_np)
        error = relative_error(np.asarray(matmul(a, b)), reference)
        gflops = best_gflops(
            lambda x, y: matmul(x, y).block_until_ready(), (a, b), 2.0 * m * k * n, budget_s, clock=clock
        )
        rows.append(
            dict(
                kernel="JAX fp32 jit(matmul) (XLA)",
                shape=(m, k, n),
                gflops=gflops,
                error=error,
                fp32=error <= FP32_EXACT,
            )
        )
    return rows


def peak_of(rows: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """The fastest GEMM that computed in fp32 (relative error at most :data:`FP32_EXACT`)."""
    exact = [row for row in rows if row["fp32"]]
    return max(exact, key=lambda row: row["gflops"]) if exact else None


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    """A pipe table, its columns padded to their widest cell (readable printed, and Markdown)."""
    cells = [[str(c) for c in header], *[[str(c) for c in row] for row in rows]]
    widths = [max(len(row[i]) for row in cells) for i in range(len(header))]

    def line(row: Sequence[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) + " |"

    return [line(cells[0]), "|" + "|".join("-" * (w + 2) for w in widths) + "|", *[line(r) for r in cells[1:]]]


def gemm_table(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The per-kernel table: one row per kernel, GFLOP/s and the relative error per shape."""
    shapes = list(dict.fromkeys(tuple(row["shape"]) for row in rows))
    kernels = list(dict.fromkeys(row["kernel"] for row in rows))
    by = {(row["kernel"], tuple(row["shape"])): row for row in rows}
    header = ["kernel"] + [f"{m}x{k} @ {k}x{n}: GFLOP/s (rel. error)" for m, k, n in shapes]
    body = []
    for kernel in kernels:
        cells = [kernel]
        for shape in shapes:
            row = by.get((kernel, shape))
            cells.append(
                "-" if row is None else f"{row['gflops']:.1f} ({row['error']:.1e}{'' if row['fp32'] else ', not fp32'})"
            )
        body.append(cells)
    return markdown_table(header, body)


def fmt(x: float | None, spec: str) -> str:
    return "-" if x is None or x != x else format(x, spec)


def speed_table(results: Sequence[dict[str, Any]], peak_gflops: float | None) -> list[str]:
    """The main table: per algorithm (and tree), wall ms per update (median and range over the rounds) and CPU ms
    per update (median), the ratios to the first SB3 TD3 and the first SBX TD3, FLOPs per update, GFLOP/s and the
    fraction of the peak, the first call's seconds. Ratios and GFLOP/s use ``r["ms"]``, the median on the clock
    chosen (``--clock``)."""
    td3 = next((r for r in results if r["name"] == "SB3 TD3"), None)
    sbx = next((r for r in results if r["name"] == "SBX TD3"), None)
    header = [
        "algorithm",
        "code",
        "wall ms/update",
        "wall range",
        "CPU ms/update",
        "x SB3 TD3",
        "x SBX TD3",
        "MFLOP/update",
        "GFLOP/s",
        "of peak",
        "first call s",
    ]
    body = []
    for r in results:
        ms = r["ms"]
        gflops = r["flops"] / ms / 1e6 if r.get("flops") else None
        body.append(
            [
                r["name"],
                r["tree"],
                fmt(statistics.median(r["wall"]), ".2f"),
                f"{min(r['wall']):.2f}-{max(r['wall']):.2f}",
                fmt(statistics.median(r["cpu"]), ".2f"),
                fmt(ms / td3["ms"] if td3 else None, ".2f"),
                fmt(ms / sbx["ms"] if sbx else None, ".2f"),
                fmt(r["flops"] / 1e6 if r.get("flops") else None, ".1f"),
                fmt(gflops, ".1f"),
                fmt(gflops / peak_gflops if gflops and peak_gflops else None, ".0%"),
                fmt(r["first_s"], ".2f"),
            ]
        )
    return markdown_table(header, body)


def paired_ratio(a: Sequence[float], b: Sequence[float]) -> float:
    """The median over rounds of a / b, the two timed in the same round (interleaved)."""
    return statistics.median(x / y for x, y in zip(a, b, strict=True))


class Worker:
    """A benchmark process (``benchmarks/speed.py --worker KIND``): ``torch`` (SB3's TD3 and AD3, from the tree
    first on its ``sys.path``) or ``jax`` (SBX, one XLA thread). It answers one JSON line per request."""

    def __init__(self, kind: str, tree: Path, threads: int = 1, cpu: int | None = None):
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(tree), *filter(None, [env.get("PYTHONPATH")])])
        for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
            env[var] = str(threads)
        if kind == "jax":
            env["XLA_FLAGS"] = " ".join(filter(None, [env.get("XLA_FLAGS"), XLA_ONE_THREAD if threads == 1 else ""]))
            env.setdefault("JAX_PLATFORMS", "cpu")
        command = [sys.executable, "-u", str(Path(__file__).resolve()), "--worker", kind, "--threads", str(threads)]
        if cpu is not None:
            command += ["--cpu", str(cpu)]
        self.kind, self.tree = kind, tree
        self.process = subprocess.Popen(
            command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env, cwd=str(tree)
        )

    def ask(self, **request: Any) -> dict[str, Any]:
        assert self.process.stdin is not None and self.process.stdout is not None
        self.process.stdin.write(json.dumps(request) + "\n")
        self.process.stdin.flush()
        for line in self.process.stdout:
            if line.startswith(PROTOCOL):
                answer = json.loads(line[len(PROTOCOL) :])
                if "error" in answer:
                    raise RuntimeError(f"{self.kind} worker ({self.tree}): {answer['error']}")
                return answer
        raise RuntimeError(f"{self.kind} worker ({self.tree}) ended with code {self.process.wait()}")

    def close(self) -> None:
        if self.process.poll() is None:
            try:
                self.ask(cmd="quit")
            except (RuntimeError, BrokenPipeError, OSError):
                pass
            self.process.wait(timeout=30)


def make_worker_model(name: str, env_id: str, arch: list[int], batch: int, fill: int, seed: int) -> Any:
    """One of :data:`TORCH_ALGOS` or :data:`SBX_ALGOS` on ``env_id``, with learning starting after ``fill`` steps
    (so that ``learn(fill)`` only fills the buffer), its own defaults otherwise."""
    kwargs = dict(batch_size=batch, learning_starts=fill, policy_kwargs=dict(net_arch=list(arch)), seed=seed)
    if name == "SB3 TD3":
        return TD3("MlpPolicy", gym.make(env_id), device="cpu", **kwargs)
    if name == "AD3":
        return AD3("MlpPolicy", gym.make(env_id), device="cpu", **kwargs)
    import sbx

    cls = {"SBX TD3": sbx.TD3, "SBX SAC": sbx.SAC, "SBX CrossQ": sbx.CrossQ}[name]
    return cls("MlpPolicy", gym.make(env_id), **kwargs)


def describe_model(name: str, model: Any, arch: list[int]) -> dict[str, Any]:
    kind = {"SB3 TD3": "sb3-td3", "AD3": "ad3", "SBX TD3": "sbx-td3"}.get(name, "other")
    info: dict[str, Any] = dict(
        kind=kind,
        obs_dim=int(np.prod(model.observation_space.shape)),
        act_dim=int(np.prod(model.action_space.shape)),
        arch=list(arch),
        policy_delay=int(getattr(model, "policy_delay", 1)),
    )
    if kind == "ad3":
        info["weight_arch"] = list(model.policy.weight.net_arch) if hasattr(model.policy.weight, "net") else []
        info["actor_objective"] = getattr(model, "actor_objective", "adaptive")
    return info


def versions() -> dict[str, str]:
    from importlib import metadata

    out = {}
    for package in ("torch", "stable-baselines3", "jax", "jaxlib", "sbx-rl", "flax", "numpy", "gymnasium"):
        try:
            out[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            pass
    return out


def worker_main(kind: str, threads: int, cpu: int | None) -> None:
    """Answer requests on stdin, one JSON line each, with ``PROTOCOL`` + one JSON line on stdout (anything else a
    library prints goes to stderr)."""
    out = sys.stdout
    sys.stdout = sys.stderr
    if cpu is not None and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {cpu})
    th.set_num_threads(threads)
    import sb3_ad3

    models: dict[str, Any] = {}
    updates = 0
    batch = 0

    def reply(**answer: Any) -> None:
        out.write(PROTOCOL + json.dumps(answer) + "\n")
        out.flush()

    for line in sys.stdin:
        request = json.loads(line)
        try:
            cmd = request["cmd"]
            if cmd == "quit":
                reply(ok=True)
                return
            if cmd == "info":
                import torch

                reply(
                    sb3_ad3=str(Path(sb3_ad3.__file__).resolve().parent),
                    versions=versions(),
                    torch_threads=torch.get_num_threads(),
                    xla_flags=os.environ.get("XLA_FLAGS", ""),
                    cpu_capability=th.backends.cpu.get_cpu_capability(),
                )
            elif cmd == "gemm":
                shapes = [tuple(s) for s in request["shapes"]]
                clock = time.process_time if request.get("clock") == "cpu" else time.perf_counter
                gemms = jax_gemms if kind == "jax" else torch_gemms
                rows = gemms(shapes, request["budget_s"], clock)
                reply(rows=rows)
            elif cmd == "setup":
                name, updates, batch = request["name"], request["updates"], request["batch"]
                model = make_worker_model(
                    name, request["env"], request["arch"], batch, request["fill"], request["seed"]
                )
                model.learn(request["fill"])  # random actions into the buffer, no update (learning starts after)
                start = time.perf_counter()
                model.train(gradient_steps=updates, batch_size=batch)  # the first call: warm-up (SBX: JIT compile)
                first = time.perf_counter() - start
                models[name] = model
                reply(first_s=first, **describe_model(name, model, request["arch"]))
            elif cmd == "time":
                model = models[request["name"]]
                wall, cpu_time = time.perf_counter(), time.process_time()
                model.train(gradient_steps=updates, batch_size=batch)
                reply(wall_s=time.perf_counter() - wall, cpu_s=time.process_time() - cpu_time)
            else:
                reply(error=f"unknown request {cmd!r}")
        except Exception as error:  # the parent reports it
            reply(error=f"{type(error).__name__}: {error}")


def parse_trees(specs: Sequence[str]) -> list[tuple[str, Path]]:
    """``LABEL=DIR`` or ``DIR`` (labelled by its folder's name) -> (label, resolved DIR); each DIR must hold a
    checkout of this repository (``sb3_ad3/__init__.py``)."""
    trees = []
    for spec in specs:
        label, sep, path = spec.partition("=")
        if not sep:
            label, path = Path(spec).resolve().name, spec
        tree = Path(path).expanduser().resolve()
        if not (tree / "sb3_ad3" / "__init__.py").is_file():
            raise SystemExit(f"--tree {spec}: {tree} holds no sb3_ad3 package (a checkout of this repository)")
        trees.append((label, tree))
    labels = [label for label, _ in trees]
    if len(set(labels)) != len(labels):
        raise SystemExit(f"--tree labels must differ, got {labels}")
    return trees


def tree_commit(tree: Path) -> str:
    """The tree's commit (short), with ``-dirty`` when tracked files differ from it."""
    from benchmarks.run import git_commit

    return git_commit(tree, short=True)


def shown_command(argv: Sequence[str]) -> list[str]:
    """``argv`` as the report shows it: each ``--tree``/``--compare-tree`` folder replaced by ``<checkout of
    COMMIT>`` (the report names code by its commit, not by where it was checked out)."""
    shown = list(argv)
    for i, arg in enumerate(shown):
        for option in ("--tree", "--compare-tree"):
            if arg == option and i + 1 < len(shown):
                shown[i + 1] = _shown_tree(shown[i + 1], option)
            elif arg.startswith(option + "="):
                shown[i] = option + "=" + _shown_tree(arg[len(option) + 1 :], option)
    return shown


def _shown_tree(spec: str, option: str) -> str:
    label, sep, path = spec.partition("=") if option == "--tree" else ("", "", spec)
    path = path if sep else spec
    checkout = f"<checkout of {tree_commit(Path(path).expanduser())}>"
    return f"{label}={checkout}" if sep else checkout


def load_text() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg()) + " (1, 5, 15 min)"


def sbx_main(args: argparse.Namespace) -> list[str]:
    """The --sbx comparison; returns the printed lines (the report)."""
    lines: list[str] = []

    def say(line: str = "") -> None:
        print(line, flush=True)
        lines.append(line)

    env_id = args.env or SBX_DEFAULT_ENV
    arch = [int(x) for x in (args.arch or ["400,300"])[0].split(",")]
    batch = args.batch or 200
    updates = args.updates
    current = ("current", ROOT)
    trees = (
        [current, *parse_trees([*args.tree, *args.compare_tree])]
        if not args.no_current
        else parse_trees([*args.tree, *args.compare_tree])
    )
    sbx_names = [] if args.no_sbx else [n for n in SBX_ALGOS if n.split()[1] in args.sbx_algos]
    if sbx_names:
        try:
            import sbx  # noqa: F401
        except ImportError:
            say("SBX is not installed (pip install 'sb3-ad3[speed]'): its rows are left out.")
            sbx_names = []

    cpu = cpu_info()
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    say("# Per update: SB3's TD3, AD3 and SBX (JAX), fraction of the GEMM peak")
    say()
    say(f"Command: `python benchmarks/speed.py {shlex.join(shown_command(sys.argv[1:]))}`, {now}.")
    say()
    say(f"- CPU: {describe_cpu(cpu)}; torch's CPU capability {th.backends.cpu.get_cpu_capability()}.")
    say(f"- Load average at the start: {load_text()}.")

    workers: list[tuple[str, str, Worker]] = []  # (label, commit, worker)
    try:
        # The GEMM peak first, in processes of their own on the same threads (torch, numpy; then JAX).
        shapes = [*PEAK_SHAPES, (batch, arch[0], arch[1])] if len(arch) > 1 else list(PEAK_SHAPES)
        gemm_rows: list[dict[str, Any]] = []
        if not args.no_peak:
            gemm = Worker("torch", ROOT, args.threads, args.cpu)
            try:
                gemm_rows += gemm.ask(cmd="gemm", shapes=shapes, budget_s=args.gemm_budget, clock=args.clock)["rows"]
            finally:
                gemm.close()
        for label, tree in trees:
            workers.append((label, tree_commit(tree), Worker("torch", tree, args.threads, args.cpu)))
        if sbx_names:
            workers.append(("SBX", "", Worker("jax", ROOT, args.threads, args.cpu)))
        infos = {label: w.ask(cmd="info") for label, _, w in workers}
        for label, _, _ in workers:
            if label != "SBX":
                tree = dict(trees)[label]
                if Path(infos[label]["sb3_ad3"]) != tree / "sb3_ad3":
                    raise SystemExit(f"tree {label}: sb3_ad3 imported from {infos[label]['sb3_ad3']}, not {tree}")
        if sbx_names and not args.no_peak:
            gemm_rows += workers[-1][2].ask(cmd="gemm", shapes=shapes, budget_s=args.gemm_budget, clock=args.clock)[
                "rows"
            ]
        v = infos[trees[0][0]]["versions"] | (infos["SBX"]["versions"] if sbx_names else {})
        say(
            "- Versions: "
            + ", ".join(f"{k} {v[k]}" for k in v)
            + f"; torch threads {args.threads}"
            + (f"; XLA_FLAGS `{infos['SBX']['xla_flags']}`" if sbx_names else "")
            + "."
        )
        for label, commit, _ in workers:
            if label != "SBX":
                say(f"- Code `{label}`: commit {commit}" + (" (this tree)" if dict(trees)[label] == ROOT else ""))

        # Build, fill, first call (warm-up; SBX's JIT compile), then interleaved rounds.
        jobs: list[tuple[str, str, Worker]] = []  # (name, label, worker)
        for label, _, w in workers:
            for name in sbx_names if label == "SBX" else TORCH_ALGOS:
                jobs.append((name, label, w))
        setup = {}
        for name, label, w in jobs:
            setup[(name, label)] = w.ask(
                cmd="setup", name=name, env=env_id, arch=arch, batch=batch, fill=args.fill, updates=updates, seed=0
            )
        delays = {s["policy_delay"] for s in setup.values()}
        if any(updates % d for d in delays):
            say(
                f"- Note: {updates} updates per round is not a multiple of every policy delay {sorted(delays)}: "
                "SBX recompiles for each phase of its delay in the first rounds."
            )
        wall: dict[tuple[str, str], list[float]] = {key: [] for key in setup}
        cpu_s: dict[tuple[str, str], list[float]] = {key: [] for key in setup}
        loads = []
        for r in range(args.repeats):
            order = jobs[r % len(jobs) :] + jobs[: r % len(jobs)]  # rotate who goes first
            for name, label, w in order:
                answer = w.ask(cmd="time", name=name)
                wall[(name, label)].append(answer["wall_s"] * 1e3 / updates)
                cpu_s[(name, label)].append(answer["cpu_s"] * 1e3 / updates)
            loads.append(os.getloadavg()[0])
    finally:
        for _, _, w in workers:
            w.close()

    results = []
    for name, label, _ in jobs:
        info = setup[(name, label)]
        passes = algo_passes(info)
        times = (cpu_s if args.clock == "cpu" else wall)[(name, label)]
        results.append(
            dict(
                name=name,
                tree=label if label != "SBX" else "sbx",
                ms=statistics.median(times),
                times=times,
                wall=wall[(name, label)],
                cpu=cpu_s[(name, label)],
                flops=2 * update_macs(passes, batch) if passes else None,
                first_s=info["first_s"],
            )
        )
    peak = peak_of(gemm_rows)
    say()
    say(f"## `train()` per update: {env_id}, net_arch {arch}, batch {batch}, {args.threads} thread(s)")
    say()
    say(
        f"{args.repeats} interleaved rounds of {updates} updates each (the order rotated every round), after "
        f"{args.fill} random steps into each buffer and one untimed first call of {updates} updates; medians. "
        f"Load average (1 min) during the rounds: {min(loads):.2f}-{max(loads):.2f}; at the end: {load_text()}. "
        f"Ratios, GFLOP/s and the fraction of the peak are on the {args.clock} clock (`--clock`; cpu: each process's "
        "CPU time, less sensitive to other processes on the cores), and so is the peak."
    )
    say()
    for line in speed_table(results, peak["gflops"] if peak else None):
        say(line)
    say()
    first_td3 = next((r for r in results if r["name"] == "SB3 TD3"), None)
    first_sbx = next((r for r in results if r["name"] == "SBX TD3"), None)
    for r in results:
        if r["name"] == "AD3" and first_sbx:
            say(
                f"- AD3 (`{r['tree']}`) / SBX TD3: {r['ms'] / first_sbx['ms']:.2f} (paired by round: "
                f"{paired_ratio(r['times'], first_sbx['times']):.2f}); the goal is at most 1.75."
            )
        if r["name"] == "AD3" and first_td3:
            say(
                f"- AD3 (`{r['tree']}`) / SB3 TD3: {r['ms'] / first_td3['ms']:.2f} (paired by round: "
                f"{paired_ratio(r['times'], first_td3['times']):.2f})."
            )
    for r in results:
        if r["tree"] == "sbx":
            steady = statistics.median(r["wall"]) * updates / 1e3
            say(
                f"- {r['name']}: first call {r['first_s']:.2f} s for {updates} updates, so JIT compile about "
                f"{r['first_s'] - steady:.2f} s (first call minus a steady call, {steady:.2f} s); not in ms/update."
            )
    if len(trees) > 1:
        base_label = trees[0][0]
        say()
        say(f"## Before and after: each tree's AD3 and TD3 against `{base_label}`'s, in the same rounds")
        say()
        rows = []
        by = {(r["name"], r["tree"]): r for r in results}
        for name in TORCH_ALGOS:
            base = by[(name, base_label)]
            for label, _ in trees:
                r = by[(name, label)]
                rows.append(
                    [
                        name,
                        label,
                        f"{r['ms']:.2f}",
                        f"{r['ms'] / base['ms']:.3f}",
                        f"{paired_ratio(r['times'], base['times']):.3f}",
                        fmt(r["ms"] / first_sbx["ms"] if first_sbx else None, ".2f"),
                    ]
                )
        for line in markdown_table(
            [
                "algorithm",
                "code",
                f"{args.clock} ms/update",
                f"/ {base_label}",
                f"/ {base_label}, paired by round",
                "x SBX TD3",
            ],
            rows,
        ):
            say(line)
    say()
    say("## FLOPs per update (multiply-adds x 2, from the layer shapes)")
    say()
    say(
        "A linear layer i -> o on a batch of b rows: b*i*o multiply-adds forward; backward b*i*o for its weight "
        "gradient when it trains plus b*i*o for its input's gradient when anything before it needs one (so 2x "
        "forward, 1x for a first layer on data or a frozen critic passing gradients to its input); bias, "
        "activations, losses, Adam and the Polyak updates are not counted. Steps that run every policy_delay-th "
        "update count 1/policy_delay."
    )
    say()
    seen = set()
    frows = []
    for name, label, _ in jobs:
        passes = algo_passes(setup[(name, label)])
        if passes is None or name in seen:
            continue
        seen.add(name)
        for p in passes:
            frows.append(
                [
                    name,
                    p.what,
                    "x".join(map(str, p.dims)) + (f" (x{p.copies})" if p.copies > 1 else ""),
                    f"{p.every:g}",
                    f"{2 * pass_macs(p, batch) / 1e6:.2f}",
                ]
            )
        frows.append([name, "**total**", "", "", f"**{2 * update_macs(passes, batch) / 1e6:.2f}**"])
    for line in markdown_table(["algorithm", "pass", "layers", "share of updates", "MFLOP"], frows):
        say(line)
    if gemm_rows:
        say()
        say(f"## GEMM kernels on this machine ({args.threads} thread(s)): the peak")
        say()
        say(
            f"Best of 5 timed blocks each; relative error of C against a float64 product (Frobenius); 'not fp32' "
            f"above {FP32_EXACT:g}. The peak is the fastest GEMM that computed in fp32."
        )
        say()
        for line in gemm_table(gemm_rows):
            say(line)
        say()
        if peak:
            m, k, n = peak["shape"]
            say(f"- Peak: {peak['gflops']:.1f} GFLOP/s, {peak['kernel']} at {m}x{k} @ {k}x{n}.")
        layer = [row for row in gemm_rows if tuple(row["shape"]) == shapes[-1] and row["fp32"]]
        if layer and len(shapes) > len(PEAK_SHAPES):
            best = max(layer, key=lambda row: row["gflops"])
            m, k, n = best["shape"]
            say(
                f"- At the update's own layer ({m}x{k} @ {k}x{n}) the fastest fp32 kernel: {best['kernel']}, "
                f"{best['gflops']:.1f} GFLOP/s."
            )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arch", action="append", help="hidden sizes, e.g. 256,256 (repeatable)")
    parser.add_argument("--batch", type=int, help="batch size (default 256; with --sbx 200)")
    parser.add_argument("--updates", type=int, default=300, help="updates per timed repeat")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1, help="torch threads (1 is fastest for small MLPs)")
    parser.add_argument("--n-samples", type=int, default=200, help="N of the unbiased comparison (Table 1: 200)")
    parser.add_argument("--skip-unbiased", action="store_true", help="only AD3 against TD3")
    parser.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="wall time, or this process's CPU time (less sensitive to other processes on a busy "
        "machine; both count the same work)",
    )
    parser.add_argument("--only-bf16", action="store_true", help="only the bfloat16 comparison (2.)")
    parser.add_argument("--only-ablations", action="store_true", help="only the ablations of the weight (4.)")
    parser.add_argument("--out", help="optional CSV file to append the results to")
    parser.add_argument("--txt", help="optional text file to write the printed table to")
    parser.add_argument("--env", help=f"environment id (default: Pendulum-v1; with --sbx {SBX_DEFAULT_ENV})")
    sbx = parser.add_argument_group("--sbx: per update beside SBX (JAX), FLOPs and the GEMM peak")
    sbx.add_argument("--sbx", action="store_true", help="SB3's TD3, AD3 and SBX's TD3, SAC, CrossQ per update")
    sbx.add_argument(
        "--tree",
        action="append",
        default=[],
        metavar="LABEL=DIR",
        help="also time AD3 and TD3 from another checkout of this repository (its sb3_ad3 first on sys.path), "
        "interleaved with this tree's; repeatable (implies --sbx)",
    )
    sbx.add_argument("--compare-tree", action="append", default=[], metavar="DIR", help="--tree labelled by DIR's name")
    sbx.add_argument("--no-current", action="store_true", help="time only the --tree checkouts, not this tree")
    sbx.add_argument("--no-sbx", action="store_true", help="leave SBX out (torch only)")
    sbx.add_argument("--sbx-algos", default="TD3,SAC,CrossQ", help="SBX's algorithms (comma-separated)")
    sbx.add_argument("--fill", type=int, default=1000, help="random steps into each replay buffer before timing")
    sbx.add_argument("--no-peak", action="store_true", help="skip the GEMM kernels (the peak)")
    sbx.add_argument("--gemm-budget", type=float, default=0.4, help="seconds per kernel and shape of the peak")
    sbx.add_argument("--cpu", type=int, help="pin every benchmark process to this CPU (default: the OS chooses)")
    sbx.add_argument("--report", help="Markdown file to write (default with --sbx: benchmarks/results/speed_sbx.md)")
    sbx.add_argument("--append", action="store_true", help="append to --report instead of replacing it")
    sbx.add_argument("--worker", choices=("torch", "jax"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker_main(args.worker, args.threads, args.cpu)
        return
    th.set_num_threads(args.threads)
    if args.sbx or args.tree or args.compare_tree:
        args.sbx_algos = [a.strip() for a in args.sbx_algos.split(",") if a.strip()]
        lines = sbx_main(args)
        report = args.report or str(ROOT / "benchmarks" / "results" / "speed_sbx.md")
        os.makedirs(os.path.dirname(report) or ".", exist_ok=True)
        with open(report, "a" if args.append else "w") as f:
            f.write(("\n" if args.append and f.tell() else "") + "\n".join(lines) + "\n")
        print(f"\nwritten: {report}")
        return
    from benchmarks.run import git_commit

    args.batch = args.batch or 256
    CLOCK[0] = time.perf_counter if args.clock == "wall" else time.process_time
    archs = [[int(x) for x in a.split(",")] for a in (args.arch or ["64,64", "256,256", "400,300"])]

    rows = []
    lines: list[str] = []

    def say(line: str) -> None:
        print(line, flush=True)
        lines.append(line)

    def load() -> str:
        return "load average " + ", ".join(f"{x:.2f}" for x in os.getloadavg()) + " (1, 5, 15 min)"

    say(f"torch {th.__version__}, {args.threads} thread(s), {platform.processor() or 'cpu'}, {os.cpu_count()} cpus")
    say(f"start: {load()}; clock: {args.clock} time; commit {git_commit()}")
    header = ("comparison", "net_arch", "batch", "mode", "A upd/s", "B upd/s", "A/B")
    say(" | ".join(f"{h:>{w}}" for h, w in zip(header, (26, 10, 5, 5, 8, 8, 5), strict=True)))

    def report(a: str, b: str, arch: list[int], batch: int, mode: str, rates: dict[str, float]) -> None:
        ratio = rates[a] / rates[b]
        label = f"{a} / {b}"
        say(f"{label:>26} | {arch!s:>10} | {batch:5d} | {mode:>5} | {rates[a]:8.1f} | {rates[b]:8.1f} | {ratio:5.2f}")
        rows.append(
            dict(
                a=a,
                b=b,
                net_arch=str(arch),
                batch=batch,
                mode=mode,
                threads=args.threads,
                a_updates_per_s=round(rates[a], 2),
                b_updates_per_s=round(rates[b], 2),
                ratio=round(ratio, 3),
                machine=platform.node(),
                cpus=os.cpu_count(),
                clock=args.clock,
            )
        )

    if args.only_ablations:
        for arch in archs:
            for mode in ("train", "learn"):
                rates = compare(ABLATIONS, mode, arch, args, args.batch)
                for a, b in (("AD3", "AD3-fixed"), ("AD3", "AD3-min"), ("AD3-fixed", "TD3"), ("AD3", "TD3")):
                    report(a, b, arch, args.batch, mode, rates)
        args.only_bf16, args.skip_unbiased, archs = True, True, []  # nothing else
    for arch in archs if not args.only_bf16 else []:
        for mode in ("train", "learn"):
            rates = compare(["TD3", "AD3", "AD3(delay=2)"], mode, arch, args, args.batch)
            report("AD3", "TD3", arch, args.batch, mode, rates)
            report("AD3(delay=2)", "TD3", arch, args.batch, mode, rates)
    for arch in archs:
        for mode in ("train", "learn"):
            rates = compare(BF16, mode, arch, args, args.batch)
            for a, b in (
                ("AD3-bf16", "TD3"),
                ("AD3-bf16", "TD3-autocast"),
                ("AD3-bf16", "AD3"),
                ("AD3-bf16", "AD3-autocast"),
                ("TD3-autocast", "TD3"),
                ("AD3-bf16(delay=2)", "TD3"),
            ):
                report(a, b, arch, args.batch, mode, rates)
    if not args.skip_unbiased and not args.only_bf16:
        arch = archs[min(1, len(archs) - 1)]
        n = args.n_samples
        for a, b in (("UAD3", "AD3"), ("UDDPG", "DDPG")):
            learn = compare([a, b], "learn", arch, args, n)
            train_only = compare([b], "train", arch, args, n)
            report(a, b, arch, n, "learn", learn)
            report(a, b + " train()", arch, n, "mixed", {a: learn[a], b + " train()": train_only[b]})
    say(f"end: {load()}")
    if args.txt:
        with open(args.txt, "a") as f:
            f.write(("\n" if f.tell() else "") + "\n".join(lines) + "\n")
    if args.out:
        os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
        old: list[dict[str, str]] = []
        if os.path.exists(args.out):
            with open(args.out, newline="") as f:
                old = list(csv.DictReader(f))
        fields = list(dict.fromkeys([*(old[0] if old else {}), *rows[0]]))
        with open(args.out, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=fields)
            writer.writeheader()
            writer.writerows([*old, *rows])


if __name__ == "__main__":
    main()
