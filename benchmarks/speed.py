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

Repeats are interleaved (A, B, A, B, ...) so that load from other processes hits both alike;
the ratio of medians is reported (``--clock cpu``: rates per CPU-second of this process), with the
load averages of the machine (other processes) before and after. ``--txt`` appends the printed table
to a text file; ``--out`` appends the rows to a CSV (its columns widened if they differ).

    python benchmarks/speed.py                       # [64,64], [256,256], [400,300], batch 256
    python benchmarks/speed.py --arch 256,256 --batch 100 --updates 500 --repeats 5
    python benchmarks/speed.py --out benchmarks/results/speed.csv --txt benchmarks/results/speed.txt
    python benchmarks/speed.py --arch 400,300 --only-bf16                 # the bf16 comparison alone
    python benchmarks/speed.py --arch 400,300 --batch 200 --only-ablations  # the weight's cost per update
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import torch as th
from stable_baselines3 import DDPG, TD3
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_ad3 import AD3, UAD3, UDDPG

if __package__ in (None, ""):  # python benchmarks/speed.py
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.run import git_commit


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


def make_model(algo: str, arch: list[int], batch: int, seed: int = 0) -> OffPolicyAlgorithm:
    env = gym.make("Pendulum-v1")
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
    models = {name: make_model(name, arch, batch) for name in names}
    rates: dict[str, list[float]] = {name: [] for name in names}
    for _ in range(args.repeats):
        for name, model in models.items():
            if mode == "train":
                rates[name].append(time_train(model, args.updates, batch))
            else:
                rates[name].append(time_learn(model, args.updates))
    return {name: statistics.median(r) for name, r in rates.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arch", action="append", help="hidden sizes, e.g. 256,256 (repeatable)")
    parser.add_argument("--batch", type=int, default=256)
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
    args = parser.parse_args()
    th.set_num_threads(args.threads)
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
