"""Stepping speed of the environments, single and batched.

For each environment: single steps per second through ``gym.make`` (TimeLimit and the
other default wrappers, as for Pendulum-v1), the ratio of its time per step to
Pendulum-v1's measured the same way in the same process (<= 1: no slower than Pendulum),
and the cost of one batched step of 200 states relative to 200 single steps.

    python benchmarks/env_speed.py [--steps 20000] [--batch 200]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

from sb3_ad3.envs import ENV_IDS, get_batched_model


def best_time(fn, repeats: int) -> float:
    """The fastest of ``repeats`` runs of ``fn``, in seconds (the least disturbed by other load)."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def single_step_seconds(env_id: str, steps: int, repeats: int) -> float:
    env = gym.make(env_id)
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(256)]

    def run():
        for i in range(steps):
            _, _, terminated, truncated, _ = env.step(actions[i & 255])
            if terminated or truncated:
                env.reset()

    run()  # warm up (the passive checker's first step, caches)
    seconds = best_time(run, repeats) / steps
    env.close()
    return seconds


def batched_step_seconds(env_id: str, batch: int, repeats: int) -> float:
    model = get_batched_model(env_id)
    rng = np.random.default_rng(0)
    states = model.sample_states(batch, rng)
    low, high = model.action_space.low, model.action_space.high
    actions = rng.uniform(low, high, (batch, len(low)))
    calls = 200

    def run():
        for _ in range(calls):
            model.step(states, actions)

    run()
    return best_time(run, repeats) / calls


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=20000, help="single steps per timing run")
    parser.add_argument("--batch", type=int, default=200, help="states per batched step (Table 1: Sample = 200)")
    parser.add_argument("--repeats", type=int, default=5, help="timing runs; the fastest counts")
    args = parser.parse_args()

    env_ids = [*ENV_IDS, "Pendulum-v1", "MountainCarContinuous-v0"]
    pendulum = single_step_seconds("Pendulum-v1", args.steps, args.repeats)
    print(f"Pendulum-v1 via gym.make: {1 / pendulum:,.0f} steps/s ({pendulum * 1e6:.2f} us/step)\n")
    header = f"{'env':28s} {'steps/s':>10s} {'us/step':>8s} {'/Pendulum':>10s} {'batch us':>9s} {'batch/singles':>14s}"
    print(header)
    print("-" * len(header))
    for env_id in env_ids:
        single = pendulum if env_id == "Pendulum-v1" else single_step_seconds(env_id, args.steps, args.repeats)
        batched = batched_step_seconds(env_id, args.batch, args.repeats)
        print(
            f"{env_id:28s} {1 / single:10,.0f} {single * 1e6:8.2f} {single / pendulum:10.2f} "
            f"{batched * 1e6:9.1f} {batched / (args.batch * single):14.3f}"
        )
    print(
        f"\n/Pendulum: time per single step over Pendulum-v1's; batch/singles: one batched step of "
        f"{args.batch} states over {args.batch} single steps of that env."
    )


if __name__ == "__main__":
    main()
