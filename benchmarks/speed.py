"""Updates per second of AD3 against SB3's TD3, measured side by side in one process.

Each algorithm gets the same env (Pendulum-v1), network, batch size and thread count. Two
numbers per run: ``train()`` alone on a filled replay buffer, and ``learn()`` with one env step
per update (what a user sees). Repeats are interleaved (TD3, AD3, TD3, AD3, ...) so that load
from other processes hits both alike; the ratio of medians is what to compare.

    python benchmarks/speed.py                       # [64,64], [256,256], [400,300], batch 256
    python benchmarks/speed.py --arch 256,256 --batch 100 --updates 500 --repeats 5
    python benchmarks/speed.py --out benchmarks/results/speed.csv
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import statistics
import time
from collections.abc import Callable

import gymnasium as gym
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_ad3 import AD3

ALGOS: dict[str, Callable[..., OffPolicyAlgorithm]] = {"TD3": TD3, "AD3": AD3}


def make_model(algo: str, arch: list[int], batch: int, seed: int = 0) -> OffPolicyAlgorithm:
    env = gym.make("Pendulum-v1")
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
    start = time.perf_counter()
    model.train(gradient_steps=updates, batch_size=batch)
    return updates / (time.perf_counter() - start)


def time_learn(model: OffPolicyAlgorithm, updates: int) -> float:
    """Updates per second of ``learn()``: one env step and one update per timestep."""
    start_updates = model._n_updates
    start = time.perf_counter()
    model.learn(updates, reset_num_timesteps=False)
    return (model._n_updates - start_updates) / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arch", action="append", help="hidden sizes, e.g. 256,256 (repeatable)")
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--updates", type=int, default=300, help="updates per timed repeat")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1, help="torch threads (1 is fastest for small MLPs)")
    parser.add_argument("--out", help="optional CSV file to append the results to")
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    archs = [[int(x) for x in a.split(",")] for a in (args.arch or ["64,64", "256,256", "400,300"])]

    rows = []
    print(f"torch {th.__version__}, {args.threads} thread(s), batch {args.batch}, {platform.processor() or 'cpu'}")
    print(f"{'net_arch':>10} | {'mode':>6} | {'TD3 upd/s':>9} | {'AD3 upd/s':>9} | {'AD3/TD3':>7}")
    for arch in archs:
        models = {name: make_model(name, arch, args.batch) for name in ALGOS}
        for mode in ("train", "learn"):
            rates: dict[str, list[float]] = {name: [] for name in ALGOS}
            for _ in range(args.repeats):
                for name, model in models.items():
                    if mode == "train":
                        rates[name].append(time_train(model, args.updates, args.batch))
                    else:
                        rates[name].append(time_learn(model, args.updates))
            td3, ad3 = (statistics.median(rates[name]) for name in ("TD3", "AD3"))
            print(f"{arch!s:>10} | {mode:>6} | {td3:9.1f} | {ad3:9.1f} | {ad3 / td3:7.2f}")
            rows.append(dict(net_arch=str(arch), mode=mode, batch=args.batch, threads=args.threads,
                             td3_updates_per_s=round(td3, 2), ad3_updates_per_s=round(ad3, 2),
                             ratio=round(ad3 / td3, 3), machine=platform.node(), cpus=os.cpu_count()))
    if args.out:
        os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
        new = not os.path.exists(args.out)
        with open(args.out, "a", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            if new:
                writer.writeheader()
            writer.writerows(rows)


if __name__ == "__main__":
    main()
