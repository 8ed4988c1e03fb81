"""Learning parity of AD3 in bfloat16 against fp32: same tasks, seeds, budget and protocol.

Each run is AD3 with the task's Table 1 entry (``hyperparams/ad3.yml``), the budget and sizes below,
and ``precision`` fp32 or bf16. Every ``--eval-freq`` updates: ``--eval-episodes`` deterministic test
episodes (``evaluate_parallel``), and on ``--n-states`` replay states the value estimate (eq. 9's
combined value at the policy's action), its Monte-Carlo bias (``measure_overestimation``) and
lambda(s)'s mean and spread. Over the whole run: the fraction of updates with Sign = +1 (eq. 8).

One CSV per run, ``<out>/<task>/ad3-<precision>__seed<k>.csv`` (one row per evaluation), skipped
when it exists; then a summary over seeds (final evaluation: mean, 95% bootstrap interval over seeds,
and the bf16 - fp32 difference with its interval) in ``<out>/summary.csv`` and ``<out>/summary.md``.

    python -m benchmarks.bf16_parity                                   # Pendulum-v1 and AD3/Maze1-v1
    python -m benchmarks.bf16_parity --tasks Pendulum-v1 --seeds 0,1,2 --updates 6000
    python -m benchmarks.bf16_parity --summary-only
    python -m benchmarks.bf16_parity --sign-check          # what must stay fp32: eq. 8's sign, three ways

``--sign-check`` trains fp32 AD3 on Pendulum-v1 for ``--updates`` updates, then on 200 of its minibatches
computes one update's eq. 8 argument x = mean min(Q1, Q2)(new) - mean combined(old) from the same
networks three ways: fp32; ``precision="bf16"`` (bf16 hidden layers, fp32 outputs and means); and
``train()`` under plain ``torch.autocast`` (Q values and their means in bf16). Written to
``<out>/sign_check.txt``: how often each gives fp32's sign, and the error of x.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

if __package__ in (None, ""):  # python benchmarks/bf16_parity.py
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.presets import Preset, run_settings
from benchmarks.run import REPO, build_model, git_commit, machine, task_slug
from sb3_ad3.common.utils import write_csv_atomically

DEFAULT_OUT = REPO / "benchmarks" / "results" / "bf16"
PRECISIONS = ("fp32", "bf16")
METRICS = ("eval_return_mean", "q_estimate", "q_true", "bias", "lambda_mean", "lambda_std", "sign_positive_frac")
COLUMNS = ["task", "precision", "seed", "update", *METRICS, "wall_s", "updates_per_s", "git_commit"]


def run_one(task: str, precision: str, seed: int, args: argparse.Namespace) -> Path:
    import torch as th
    from stable_baselines3.common.callbacks import CallbackList

    from sb3_ad3.common.callbacks import (
        EveryUpdates,
        evaluate_parallel,
        make_parallel_eval_env,
        measure_overestimation,
        q_estimates,
        sample_states,
    )
    from sb3_ad3.envs import get_batched_model, make_eval_env

    th.set_num_threads(1)
    path = Path(args.out) / task_slug(task) / f"ad3-{precision}__seed{seed}.csv"
    if path.exists():
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    preset = Preset(
        name="bf16-parity",
        algorithms=("ad3",),
        tasks=(task,),
        seeds=(seed,),
        updates={task: args.updates},
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        n_states=args.n_states,
        learning_starts=args.learning_starts,
        net_arch=tuple(args.net_arch) if args.net_arch else None,
    )
    settings = run_settings(preset, "ad3", task)
    settings["precision"] = precision
    model, callbacks = build_model("ad3", task, settings, seed)
    batched = get_batched_model(model.env)
    eval_env = make_parallel_eval_env(lambda: make_eval_env(task), args.eval_episodes)
    rng = np.random.default_rng(seed + 777)
    signs: list[Any] = []
    update = model.update

    def counted_update(data: Any, update_policy: bool = True) -> Any:
        stats = update(data, update_policy)
        if not isinstance(stats, th.Tensor):
            signs.append(stats.sign_positive)
        return stats

    model.update = counted_update  # type: ignore[method-assign]
    rows: list[dict[str, Any]] = []
    commit = git_commit()
    started = time.time()
    train_s = [0.0]
    last = [time.time()]

    class Recorder(EveryUpdates):
        def _evaluate(self, updates: int) -> None:
            train_s[0] += time.time() - last[0]
            ret = evaluate_parallel(self.model, eval_env, seed=1_000_000 * (seed + 1) + updates)
            value = measure_overestimation(self.model, batched, args.n_states, rng)
            obs, _ = sample_states(self.model, batched, args.n_states, rng)
            weight = q_estimates(self.model, obs)["lambda"]
            rows.append(
                {
                    "task": task,
                    "precision": precision,
                    "seed": seed,
                    "update": updates,
                    "eval_return_mean": ret["return_mean"],
                    "q_estimate": value["estimate"],
                    "q_true": value["true_return"],
                    "bias": value["bias"],
                    "lambda_mean": float(weight.mean()),
                    "lambda_std": float(weight.std()),
                    "sign_positive_frac": float(th.stack(signs).float().mean()) if signs else float("nan"),
                    "wall_s": round(time.time() - started, 1),
                    "updates_per_s": round(updates / train_s[0], 2) if train_s[0] > 0 else float("nan"),
                    "git_commit": commit,
                }
            )
            print(
                f"  {task} {precision} seed {seed} update {updates}: return {ret['return_mean']:.1f}, "
                f"bias {value['bias']:.2f}, lambda {weight.mean():.3f}",
                flush=True,
            )
            last[0] = time.time()

    model.learn(
        total_timesteps=int(settings["n_timesteps"]), callback=CallbackList([*callbacks, Recorder(args.eval_freq)])
    )
    write_csv_atomically(path, rows, COLUMNS)
    with open(path.with_suffix(".json"), "w") as file:
        json.dump(
            {
                "task": task,
                "precision": precision,
                "seed": seed,
                "updates": int(model._n_updates),
                "settings": {
                    k: v if isinstance(v, (int, float, str, list, dict, type(None))) else repr(v)
                    for k, v in settings.items()
                },
                "eval_freq": args.eval_freq,
                "eval_episodes": args.eval_episodes,
                "n_states": args.n_states,
                "wall_s": round(time.time() - started, 1),
                "git_commit": commit,
                "machine": machine(),
            },
            file,
            indent=1,
            default=str,
        )
    return path


def sign_check(args: argparse.Namespace) -> list[str]:
    import copy

    import torch as th

    import sb3_ad3.ad3.ad3 as ad3_module

    th.set_num_threads(1)
    preset = Preset(
        name="bf16-parity",
        algorithms=("ad3",),
        tasks=("Pendulum-v1",),
        seeds=(0,),
        updates={"Pendulum-v1": args.updates},
        learning_starts=args.learning_starts,
        net_arch=tuple(args.net_arch) if args.net_arch else None,
    )
    settings = run_settings(preset, "ad3", "Pendulum-v1")
    model, callbacks = build_model("ad3", "Pendulum-v1", settings, 0)
    model.learn(total_timesteps=int(settings["n_timesteps"]), callback=callbacks)
    seen: list[float] = []
    original = ad3_module.sign_of

    def recording(x: th.Tensor, rule: Any) -> th.Tensor:
        seen.append(float(x))
        return original(x, rule)

    ad3_module.sign_of = recording  # type: ignore[assignment]
    xs: dict[str, list[float]] = {"fp32": [], "bf16": [], "autocast": []}
    q_abs: list[float] = []
    try:
        for k in range(200):
            th.manual_seed(k)
            data = model.replay_buffer.sample(int(settings["batch_size"]))  # type: ignore[union-attr]
            for way in xs:
                twin = copy.deepcopy(model)
                twin.precision = "bf16" if way == "bf16" else "fp32"
                seen.clear()
                if way == "autocast":
                    with th.autocast(device_type="cpu", dtype=th.bfloat16, cache_enabled=False):
                        twin.update(data)
                else:
                    twin.update(data)
                xs[way].append(seen[-1])
            with th.no_grad():
                q_abs.append(float(model.critic(data.observations, model.actor(data.observations))[0].abs().mean()))
            model.update(data)  # move on, in fp32
    finally:
        ad3_module.sign_of = original  # type: ignore[assignment]
    reference = np.array(xs["fp32"])
    lines = [
        f"eq. 8 sign, three ways, on 200 updates of AD3 {args.net_arch} after {args.updates} fp32 updates on "
        f"Pendulum-v1 (mean |Q| {np.mean(q_abs):.3g}; median |x| in fp32 {np.median(np.abs(reference)):.3g})"
    ]
    for way in ("bf16", "autocast"):
        values = np.array(xs[way])
        agree = np.mean(np.sign(values) == np.sign(reference))
        error = np.abs(values - reference)
        lines.append(
            f"{way:>8}: same sign as fp32 in {100 * agree:.1f}% of updates; |x - x_fp32| median "
            f"{np.median(error):.3g}, 90th percentile {np.percentile(error, 90):.3g}; x exactly 0 in "
            f"{100 * np.mean(values == 0):.1f}%"
        )
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / "sign_check.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return lines


def bootstrap_mean(values: np.ndarray, rng: np.random.Generator, n: int = 10_000) -> tuple[float, float]:
    """95% percentile interval of the mean, resampling the seeds."""
    means = rng.choice(values, size=(n, len(values)), replace=True).mean(axis=1)
    return float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def bootstrap_difference(
    a: np.ndarray, b: np.ndarray, rng: np.random.Generator, n: int = 10_000
) -> tuple[float, float]:
    """95% interval of mean(a) - mean(b), each group resampled over its own seeds."""
    diff = rng.choice(a, size=(n, len(a))).mean(axis=1) - rng.choice(b, size=(n, len(b))).mean(axis=1)
    return float(np.percentile(diff, 2.5)), float(np.percentile(diff, 97.5))


def summarize(out: Path, last_evals: int = 1) -> list[dict[str, Any]]:
    """Per task and metric: fp32 and bf16 means over seeds (of the mean of each run's last ``last_evals``
    evaluations) with bootstrap intervals, and the difference bf16 - fp32."""
    rng = np.random.default_rng(0)
    runs: dict[tuple[str, str], list[dict[str, float]]] = {}
    for path in sorted(out.glob("*/ad3-*__seed*.csv")):
        with open(path) as file:
            rows = list(csv.DictReader(file))
        if not rows:
            continue
        tail = rows[-last_evals:]
        final = {m: float(np.mean([float(r[m]) for r in tail])) for m in METRICS}
        final["updates_per_s"] = float(rows[-1]["updates_per_s"])
        runs.setdefault((rows[0]["task"], rows[0]["precision"]), []).append(final)
    summary = []
    for task in sorted({task for task, _ in runs}):
        fp32, bf16 = runs.get((task, "fp32"), []), runs.get((task, "bf16"), [])
        for metric in (*METRICS, "updates_per_s"):
            row: dict[str, Any] = {"task": task, "metric": metric}
            for name, group in (("fp32", fp32), ("bf16", bf16)):
                values = np.array([r[metric] for r in group])
                row[f"{name}_n"] = len(values)
                row[f"{name}_mean"] = float(values.mean()) if len(values) else float("nan")
                low, high = bootstrap_mean(values, rng) if len(values) else (float("nan"),) * 2
                row[f"{name}_low"], row[f"{name}_high"] = low, high
            if fp32 and bf16:
                a, b = np.array([r[metric] for r in bf16]), np.array([r[metric] for r in fp32])
                row["diff"] = float(a.mean() - b.mean())
                row["diff_low"], row["diff_high"] = bootstrap_difference(a, b, rng)
            summary.append(row)
    if summary:
        with open(out / "summary.csv", "w", newline="") as file:
            writer = csv.DictWriter(file, fieldnames=list(summary[0]))
            writer.writeheader()
            writer.writerows(summary)
        lines = ["| task | metric | fp32 (n) | bf16 (n) | bf16 - fp32 |", "|---|---|---|---|---|"]
        for row in summary:

            def cell(name: str, r: dict[str, Any] = row) -> str:
                return f"{r[name + '_mean']:.3g} [{r[name + '_low']:.3g}, {r[name + '_high']:.3g}] ({r[name + '_n']})"

            diff = f"{row['diff']:+.3g} [{row['diff_low']:+.3g}, {row['diff_high']:+.3g}]" if "diff" in row else ""
            lines.append(f"| {row['task']} | {row['metric']} | {cell('fp32')} | {cell('bf16')} | {diff} |")
        (out / "summary.md").write_text("\n".join(lines) + "\n")
        print("\n".join(lines))
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", default="Pendulum-v1,AD3/Maze1-v1")
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--precisions", default="fp32,bf16")
    parser.add_argument("--updates", type=int, default=6_000)
    parser.add_argument("--learning-starts", type=int, default=1_000)
    parser.add_argument(
        "--net-arch",
        type=lambda s: [int(x) for x in s.split(",")],
        default=[400, 300],
        help="hidden layers of every network but lambda's (default 400,300, the YAML's)",
    )
    parser.add_argument("--eval-freq", type=int, default=1_000)
    parser.add_argument("--eval-episodes", type=int, default=20)
    parser.add_argument("--n-states", type=int, default=1_000)
    parser.add_argument("--last-evals", type=int, default=1, help="evaluations averaged per run in the summary")
    parser.add_argument("--out", default=str(DEFAULT_OUT))
    parser.add_argument("--summary-only", action="store_true")
    parser.add_argument("--sign-check", action="store_true", help="only the sign check (see above)")
    args = parser.parse_args(argv)
    precisions = args.precisions.split(",")
    for precision in precisions:
        if precision not in PRECISIONS:
            parser.error(f"--precisions takes {PRECISIONS}, got {precision!r}")
    out = Path(args.out)
    if args.sign_check:
        sign_check(args)
        return 0
    if not args.summary_only:
        for task in args.tasks.split(","):
            for seed in (int(s) for s in args.seeds.split(",")):
                for precision in precisions:  # interleaved, so that machine load hits both alike
                    started = time.time()
                    path = run_one(task, precision, seed, args)
                    print(f"{task} {precision} seed {seed}: {path.name} ({time.time() - started:.0f} s)", flush=True)
    summarize(out, args.last_evals)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
