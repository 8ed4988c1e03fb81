"""AD3 as a drop-in for SB3's TD3 beyond the paper's tasks: the same constructor call, two standard tasks.

    python -m benchmarks.drop_in --jobs 2                       # 2 tasks x 2 algorithms x 3 seeds
    python -m benchmarks.drop_in --summary                      # the table and figure from the results files

Both algorithms are built with one and the same call, ``cls("MlpPolicy", env, action_noise=..., seed=k)``: every
other hyperparameter is each class's default (SB3's TD3 defaults for the generic ones; AD3 adds its own: policy
delay 1, no target smoothing, the weight head). Both get Gaussian exploration noise of std 0.1 of the action range
(SB3's TD3 has none by default; RL-Zoo trains TD3 with this noise on these tasks), the same for both.

Tasks: ``LunarLanderContinuous-v3`` (gymnasium's box2d) and ``HalfCheetah-v5`` (gymnasium's MuJoCo), the
``drop-in`` extra. Every ``--eval-every`` steps, ``--episodes`` deterministic test episodes
(``evaluate_policy``); the final return is the mean of the last evaluation. One CSV per run with a JSON beside it
under ``benchmarks/results/drop_in/<task>/``; ``summary.md`` holds per task the final return of each algorithm
(mean +/- std over seeds), the difference AD3 - TD3 with a 95% Welch interval and P(AD3 > TD3), and the mean
wall time per run; ``learning_curves.png`` the evaluation returns against steps (mean and range over seeds).

Like ``benchmarks.run``, it refuses to write into the repository's results folder from a tree with uncommitted
changes unless ``--allow-dirty`` is given (then each run's diff is stored beside its JSON).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

OUT = Path(__file__).resolve().parent / "results" / "drop_in"
TASKS = ("LunarLanderContinuous-v3", "HalfCheetah-v5")
ALGORITHMS = {"td3": "stable_baselines3:TD3", "ad3": "sb3_ad3:AD3"}
NOISE_STD = 0.1  # of the half range of each action dimension


def run_one(
    algorithm: str, task: str, seed: int, steps: int, eval_every: int, episodes: int, out: str
) -> dict[str, Any]:
    """Train one run with evaluations; write its CSV and JSON."""
    import gymnasium as gym
    import numpy as np
    import torch as th
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.noise import NormalActionNoise

    from benchmarks.run import git_commit, git_diff, machine
    from sb3_ad3.common.utils import load_class

    th.set_num_threads(1)
    env = gym.make(task)
    eval_env = Monitor(gym.make(task))
    half = (env.action_space.high - env.action_space.low) / 2.0
    noise = NormalActionNoise(np.zeros_like(half), NOISE_STD * half)
    model = load_class(ALGORITHMS[algorithm])("MlpPolicy", env, action_noise=noise, seed=seed, device="cpu")
    rows: list[dict[str, Any]] = []
    started = time.time()

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % eval_every == 0:
                eval_env.reset(seed=10_000 * (seed + 1) + len(rows))
                returns, lengths = evaluate_policy(
                    self.model, eval_env, n_eval_episodes=episodes, deterministic=True, return_episode_rewards=True
                )
                rows.append(
                    {
                        "algorithm": algorithm,
                        "task": task,
                        "seed": seed,
                        "timesteps": self.num_timesteps,
                        "eval_return_mean": float(np.mean(returns)),
                        "eval_return_std": float(np.std(returns)),
                        "eval_length_mean": float(np.mean(lengths)),
                        "wall_s": round(time.time() - started, 1),
                    }
                )
            return True

    model.learn(total_timesteps=steps, callback=Evaluate())
    path = Path(out) / task.replace("/", "_") / f"{algorithm}__seed{seed}.csv"
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    hyperparameters = {
        key: repr(getattr(model, key))
        for key in (
            "gamma",
            "tau",
            "batch_size",
            "learning_rate",
            "buffer_size",
            "learning_starts",
            "train_freq",
            "gradient_steps",
            "policy_delay",
            "target_policy_noise",
            "target_noise_clip",
        )
        if hasattr(model, key)
    }
    hyperparameters["net_arch"] = repr(
        model.policy.net_args.get("net_arch") if hasattr(model.policy, "net_args") else None
    )
    metadata = {
        "algorithm": algorithm,
        "task": task,
        "seed": seed,
        "steps": steps,
        "eval_every": eval_every,
        "episodes": episodes,
        "noise_std": NOISE_STD,
        "hyperparameters": hyperparameters,
        "git_commit": git_commit(),
        "machine": machine(),
        "wall_s": round(time.time() - started, 1),
    }
    path.with_suffix(".json").write_text(json.dumps(metadata, indent=1))
    if metadata["git_commit"].endswith("-dirty"):
        path.with_suffix(".diff").write_text(git_diff())
    return {
        "algorithm": algorithm,
        "task": task,
        "seed": seed,
        "final": rows[-1]["eval_return_mean"],
        "wall_s": metadata["wall_s"],
    }


def summary(out: Path = OUT) -> str:
    """Per task: final return per algorithm, AD3 - TD3 with its interval, P(AD3 > TD3)."""
    import numpy as np

    from benchmarks.plots import interval_cell, pair_intervals

    finals: dict[tuple[str, str], list[float]] = {}
    walls: dict[tuple[str, str], list[float]] = {}
    frame = load_runs(out)
    last = frame.groupby(["task", "algorithm", "seed"], sort=False).last().reset_index() if len(frame) else frame
    for row in last.itertuples():
        finals.setdefault((row.task, row.algorithm), []).append(float(row.eval_return_mean))
        walls.setdefault((row.task, row.algorithm), []).append(float(row.wall_s))
    lines = [
        "| task | TD3 final return | AD3 final return | AD3 - TD3 [95% Welch CI] | P(AD3 > TD3) (permutation p) "
        "| wall s per run, TD3 / AD3 |",
        "|---|---|---|---|---|---|",
    ]
    for task in dict.fromkeys(t for t, _ in finals):
        td3, ad3 = (np.array(finals.get((task, a), [])) for a in ("td3", "ad3"))
        cells = [
            f"{v.mean():.1f} +/- {v.std(ddof=1) if v.size > 1 else 0.0:.1f} ({v.size} seeds)" if v.size else "-"
            for v in (td3, ad3)
        ]
        if td3.size >= 2 and ad3.size >= 2:
            stats = pair_intervals(ad3[:, None], td3[:, None])
            d, p = stats["difference"], stats["p_improve"]
            cells += [interval_cell(d, "+.1f"), interval_cell(p, ".2f")]
        else:
            cells += ["-", "-"]
        cells.append(
            " / ".join(f"{np.mean(walls[(task, a)]):.0f}" if (task, a) in walls else "-" for a in ("td3", "ad3"))
        )
        lines.append(f"| {task} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def load_runs(out: Path = OUT) -> Any:
    """Every run's evaluations under ``out``, one DataFrame (empty when there are none)."""
    import pandas as pd

    paths = sorted(Path(out).rglob("*__seed*.csv"))
    return pd.concat([pd.read_csv(p) for p in paths], ignore_index=True) if paths else pd.DataFrame()


def learning_curves(out: Path = OUT) -> Path | None:
    """``learning_curves.png``: per task, each algorithm's evaluation return against steps, the mean over seeds
    with the range of the seeds shaded. None when there are no results."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    frame = load_runs(out)
    if frame.empty:
        return None
    tasks = list(dict.fromkeys(frame["task"]))
    fig, axes = plt.subplots(1, len(tasks), figsize=(5 * len(tasks), 3.6), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        for algorithm, label in (("td3", "SB3 TD3"), ("ad3", "AD3")):
            runs = frame[(frame["task"] == task) & (frame["algorithm"] == algorithm)]
            if runs.empty:
                continue
            stats = runs.groupby("timesteps")["eval_return_mean"].agg(["mean", "min", "max", "count"])
            (line,) = ax.plot(stats.index, stats["mean"], marker="o", label=f"{label} ({stats['count'].max()} seeds)")
            ax.fill_between(stats.index, stats["min"], stats["max"], color=line.get_color(), alpha=0.2)
        ax.set_title(task)
        ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1000:g}k"))
        ax.set_xlabel("environment steps")
        ax.set_ylabel("evaluation return")
        ax.legend()
    fig.tight_layout()
    path = Path(out) / "learning_curves.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", default=",".join(TASKS))
    parser.add_argument("--algorithms", default="td3,ad3")
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--steps", type=int, default=25_000)
    parser.add_argument("--eval-every", type=int, default=5_000)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--out", default=str(OUT))
    parser.add_argument("--summary", action="store_true", help="only write the table and figure from the results")
    parser.add_argument(
        "--allow-dirty",
        action="store_true",
        help="write into the repository's results folder from a tree with uncommitted changes "
        "(each run's diff is stored beside its JSON)",
    )
    args = parser.parse_args(argv)
    out = Path(args.out)
    if args.steps <= 0 or args.eval_every <= 0 or args.episodes <= 0:
        parser.error("--steps, --eval-every and --episodes must be positive")
    if args.steps % args.eval_every:
        parser.error("--steps must be a multiple of --eval-every (the last evaluation is the final one)")
    unknown = sorted(set(args.algorithms.split(",")) - set(ALGORITHMS))
    if unknown:
        parser.error(f"unknown algorithm(s) {unknown}: choose from {sorted(ALGORITHMS)}")
    if not args.summary:
        from benchmarks.run import DirtyTreeError, check_clean, git_commit

        try:
            check_clean(out, git_commit(), args.allow_dirty)
        except DirtyTreeError as error:
            parser.error(str(error))
        runs = [
            (a, t, int(s))
            for t in args.tasks.split(",")
            for a in args.algorithms.split(",")
            for s in args.seeds.split(",")
        ]
        runs = [r for r in runs if not (out / r[1].replace("/", "_") / f"{r[0]}__seed{r[2]}.csv").exists()]
        runs.sort(key=lambda r: r[0] != "ad3")  # the slower algorithm first
        import multiprocessing

        with ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = [pool.submit(run_one, *r, args.steps, args.eval_every, args.episodes, str(out)) for r in runs]
            for future in as_completed(futures):
                result = future.result()
                print(
                    f"{result['algorithm']} {result['task']} seed {result['seed']}: final {result['final']:.1f} "
                    f"({result['wall_s']:.0f} s)",
                    flush=True,
                )
    text = summary(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.md").write_text(text + "\n")
    learning_curves(out)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
