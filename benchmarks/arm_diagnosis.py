"""Where a RobotArm2 agent goes wrong: the greedy policy near the box, the critic's error by distance to the box,
and how often each data source puts the finger in the box.

    python -m benchmarks.arm_diagnosis --algorithms ad3,uad3 --seeds 0 --jobs 2

Each agent is trained exactly as the ``wide`` preset trains it (the YAML's [400, 300] networks, the preset's
learning start and budget, the same seed: the evaluation callbacks of the grid draw from generators of their
own, so the agent is the grid's; the final test return is checked against the grid's CSV when it is there), then:

- **greedy episodes** (100 test episodes of Runout steps, seeded): per episode, whether the finger ever enters
  the box, how often it leaves it again, the longest stay, success (held for ``hold_steps``), the closest and the
  final distance of the finger to the box's centre. An episode is *held* (success), *reached and left* (entered,
  no success), *hovered* (never inside, closest approach within two box widths) or *away*.
- **critic error by distance**: on IID states of the batched model and on the greedy policy's visited states,
  ``Q(s, mu(s)) - `` the Monte-Carlo return of ``mu`` from ``s`` (:mod:`sb3_ad3.common.callbacks`), binned by the
  finger's distance to the box (inside; then the edges of :data:`BINS`).
- **in-box frequency**: the fraction of states with the finger in the box among IID model states (UAD3's data),
  the agent's replay buffer at the end of training (AD3's data) and the greedy policy's visited states.

Writes ``<out>/<algorithm>__seed<k>.json`` and ``summary.md`` (default ``benchmarks/results/arm_diagnosis``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

TASK = "AD3/RobotArm2-v0"
DEFAULT_OUT = Path(__file__).resolve().parent / "results" / "arm_diagnosis"
#: upper edges of the distance bins (finger to the box's centre) outside the box
BINS = (0.1, 0.2, 0.4, 0.8, np.inf)


def finger_goal(batched: Any, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance of the finger to the box's centre, and whether it is inside the box, per state."""
    from sb3_ad3.envs.batched import ARRAY

    k = batched.sections
    fx, fy = batched.joints(list(states[:, :k].T), ARRAY)[-1]
    dx, dy = fx - states[:, k], fy - states[:, k + 1]
    half = 0.5 * batched.box_size
    return np.hypot(dx, dy), (np.abs(dx) <= half) & (np.abs(dy) <= half)


def greedy_episodes(model: Any, n_episodes: int, seed: int) -> tuple[list[dict[str, Any]], np.ndarray]:
    """Per-episode statistics of the greedy policy, and every observation it acted on."""
    from sb3_ad3.envs import make_eval_env

    env = make_eval_env(TASK)
    batched = env.unwrapped.batched_model()
    episodes, visited = [], []
    for k in range(n_episodes):
        obs, _ = env.reset(seed=seed + k)
        inside, distances, total, terminated, truncated = [], [], 0.0, False, False
        while not (terminated or truncated):
            visited.append(obs)
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            state = batched.states_from_observations(obs[None])
            distance, _ = finger_goal(batched, state)
            distances.append(float(distance[0]))
            inside.append(bool(info["in_box"]))
        flags = np.array(inside)
        entries = int(flags[0]) + int((~flags[:-1] & flags[1:]).sum())
        exits = int((flags[:-1] & ~flags[1:]).sum())
        stays = np.diff(np.flatnonzero(np.diff(np.r_[0, flags.astype(int), 0])))[::2] if flags.any() else [0]
        closest = float(min(distances))
        success = bool(terminated)
        kind = (
            "held"
            if success
            else "reached and left"
            if flags.any()
            else "hovered"
            if closest <= 2 * batched.box_size
            else "away"
        )
        episodes.append(
            {
                "return": total,
                "length": len(flags),
                "success": success,
                "entries": entries,
                "exits": exits,
                "longest_stay": int(max(stays)),
                "closest": closest,
                "final_distance": distances[-1],
                "kind": kind,
            }
        )
    return episodes, np.array(visited, dtype=np.float32)


def error_by_distance(model: Any, batched: Any, obs: np.ndarray, rng: np.random.Generator) -> dict[str, Any]:
    """Mean of ``Q(s, mu(s)) - MC return`` and counts per distance bin (inside the box first)."""
    from sb3_ad3.common.callbacks import monte_carlo_returns, q_estimates

    states = batched.states_from_observations(obs)
    estimate = q_estimates(model, obs)["estimate"]
    true = monte_carlo_returns(model, batched, states, rng)
    distance, inside = finger_goal(batched, states)
    bins: dict[str, Any] = {}
    edges = [("in the box", inside)]
    low = 0.0
    for high in BINS:
        edges.append((f"outside, {low:g}-{high:g}", ~inside & (distance > low) & (distance <= high)))
        low = high
    for name, mask in edges:
        error = estimate[mask] - true[mask]
        bins[name] = {
            "states": int(mask.sum()),
            "error_mean": float(error.mean()) if mask.any() else None,
            "estimate_mean": float(estimate[mask].mean()) if mask.any() else None,
            "true_mean": float(true[mask].mean()) if mask.any() else None,
        }
    return {
        "states": len(obs),
        "in_box_fraction": float(inside.mean()),
        "bias": float((estimate - true).mean()),
        "bins": bins,
    }


def diagnose(
    algorithm: str, seed: int, out: str, updates: int | None = None, n_states: int = 20_000, n_episodes: int = 100
) -> dict[str, Any]:
    """Train one agent as the wide preset does, then diagnose it; writes ``<algorithm>__seed<k>.json``."""
    import dataclasses
    import time

    import pandas as pd
    import torch as th
    from stable_baselines3.common.callbacks import CallbackList

    from benchmarks.presets import PRESETS, UNBIASED, run_settings
    from benchmarks.run import build_model, git_commit, run_path
    from sb3_ad3.envs import get_batched_model

    th.set_num_threads(1)
    preset = PRESETS["wide"]
    if updates is not None:
        preset = dataclasses.replace(preset, updates={TASK: int(updates)})
    settings = run_settings(preset, algorithm, TASK)
    model, callbacks = build_model(algorithm, TASK, settings, seed)
    started = time.time()
    model.learn(total_timesteps=int(settings["n_timesteps"]), callback=CallbackList(callbacks))
    wall = time.time() - started
    batched = get_batched_model(model.env)
    rng = np.random.default_rng([seed, 2024])
    episodes, visited = greedy_episodes(model, n_episodes, seed=1_000_000 * (seed + 1))
    iid = batched.sample_observations(n_states, rng)
    if len(visited) > n_states:
        visited = visited[np.sort(rng.choice(len(visited), n_states, replace=False))]
    result: dict[str, Any] = {
        "algorithm": algorithm,
        "task": TASK,
        "seed": seed,
        "updates": int(model._n_updates),
        "wall_s": round(wall, 1),
        "git_commit": git_commit(),
        "net_arch": settings["policy_kwargs"].get("net_arch"),
        "episodes": episodes,
        "greedy": {
            key: float(np.mean([e[key] for e in episodes]))
            for key in ("return", "success", "entries", "exits", "longest_stay", "closest", "final_distance")
        },
        "kinds": {
            kind: sum(e["kind"] == kind for e in episodes) for kind in ("held", "reached and left", "hovered", "away")
        },
        "critic_iid": error_by_distance(model, batched, iid, rng),
        "critic_visited": error_by_distance(model, batched, visited, rng),
    }
    if algorithm not in UNBIASED:
        buffer = model.replay_buffer
        held = buffer.observations[: buffer.size()].reshape(-1, buffer.observations.shape[-1])
        result["replay_in_box_fraction"] = float(finger_goal(batched, batched.states_from_observations(held))[1].mean())
    grid_csv = run_path(DEFAULT_OUT.parent, "wide", algorithm, TASK, seed)
    if grid_csv.exists() and updates is None:
        grid = pd.read_csv(grid_csv)
        result["grid_final_eval_return"] = float(grid["eval_return_mean"].iloc[-1])
    path = Path(out) / f"{algorithm}__seed{seed}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1))
    return result


def summary(results: Sequence[dict[str, Any]]) -> list[str]:
    """Markdown tables of the diagnoses."""
    lines = [
        "| agent | greedy return | held / reached and left / hovered / away (of 100) | mean exits | "
        "closest | final distance | in-box fraction: IID, replay, visited |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in results:
        kinds = " / ".join(str(r["kinds"][k]) for k in ("held", "reached and left", "hovered", "away"))
        replay = f"{r['replay_in_box_fraction']:.4f}" if "replay_in_box_fraction" in r else "-"
        g = r["greedy"]
        lines.append(
            f"| {r['algorithm']} seed {r['seed']} | {g['return']:.1f} | {kinds} | {g['exits']:.2f} | "
            f"{g['closest']:.3f} | {g['final_distance']:.3f} | {r['critic_iid']['in_box_fraction']:.4f}, "
            f"{replay}, {r['critic_visited']['in_box_fraction']:.4f} |"
        )
    names = list(results[0]["critic_iid"]["bins"]) if results else []
    for key, title in (("critic_iid", "IID model states"), ("critic_visited", "greedy-visited states")):
        lines += [
            "",
            f"Critic error Q(s, mu(s)) - Monte-Carlo return on {title}, by the finger's distance to the "
            "box (states in the bin):",
            "",
            "| agent | " + " | ".join(names) + " |",
            "|---|" + "---|" * len(names),
        ]
        for r in results:
            cells = []
            for name in names:
                b = r[key]["bins"][name]
                cells.append("-" if b["error_mean"] is None else f"{b['error_mean']:+.2f} ({b['states']})")
            lines.append(f"| {r['algorithm']} seed {r['seed']} | " + " | ".join(cells) + " |")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--algorithms", default="ad3,uad3")
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--updates", type=int, default=None, help="override the wide preset's budget (trying out)")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--out", default=str(DEFAULT_OUT))
    args = parser.parse_args(argv)
    jobs = [(a, int(s)) for a in args.algorithms.split(",") for s in args.seeds.split(",")]
    if args.jobs > 1:
        import multiprocessing

        with ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            results = list(
                pool.map(
                    diagnose,
                    [a for a, _ in jobs],
                    [s for _, s in jobs],
                    [args.out] * len(jobs),
                    [args.updates] * len(jobs),
                )
            )
    else:
        results = [diagnose(a, s, args.out, args.updates) for a, s in jobs]
    lines = ["# RobotArm2: where the greedy policy goes wrong", "", *summary(results), ""]
    Path(args.out, "summary.md").write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
