"""Is the adaptive weight worth its cost? AD3 against its two ablations, where AD3 beats TD3.

    python -m benchmarks.ablation_study      # verdicts.md in benchmarks/results/ablation/figures

The ``ablation`` preset's runs: AD3, AD3 with lambda fixed at 0.5 (``ad3-fixed``), AD3 with the actor on
min(Q1, Q2) (``ad3-min``) and TD3, 3 fresh seeds, on Acrobot and RobotArm5-v1, all at one commit. The ablations
depart from AD3 in the actor's objective alone (and so train no weight head); see ``docs/algorithms.md``. Per task:

- does AD3 beat each ablation in final return and in AUC (the mean test return over the run)?
- does each ablation still beat TD3 (final, AUC)? And, on these fresh seeds, AD3 itself, in return and in bias?
- is AD3's value bias closer to 0 than each ablation's? |bias| at the last evaluations, against the Monte-Carlo
  truth of the same policy, on the IID states shared by every algorithm and on the states the greedy policy
  visits; each algorithm's bias is that of the value its actor ascends (``value_estimates``).

Words and intervals: :mod:`benchmarks.verdicts`. Beside them, what each costs: the runs' wall times (training and
evaluation, from the CSVs), and AD3's learned lambda: per run, the range of its per-evaluation mean over the value
states, and where the runs recorded it (``lambda_q05`` ... ``lambda_q95``, the shares below 0.1 and above 0.9) its
distribution over the states. A mean near 0.5 alone says little: the two critics are exchangeable, so a weight
that picks one critic state by state can average 0.5. ``ablation.png``: each task's test-return curves of the four
algorithms (one thin line per seed, the mean bold) and AD3's lambda per evaluation.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks import budgets, plots
from benchmarks.presets import PRESETS
from benchmarks.verdicts import (
    calibration_note,
    complete,
    difference,
    fmt,
    markdown_table,
    seed_count,
    side,
    study_folders,
    word,
)

ABLATIONS = ("ad3-fixed", "ad3-min")
ALGORITHMS = ("td3", "ad3", *ABLATIONS)
#: lambda(s)'s distribution over the value states, per evaluation, where the runs recorded it
LAMBDA_QUANTILES = ("lambda_q05", "lambda_q25", "lambda_q50", "lambda_q75", "lambda_q95")
LAMBDA_SHARES = ("lambda_below_0_1", "lambda_above_0_9")
#: the bias columns of :func:`benchmarks.plots.run_scores`, by state set
BIAS_SETS = {"IID states": "final_bias_iid", "visited states": "final_bias_visited"}


def ablation_scores(folder: Path, updates: dict[str, int]) -> pd.DataFrame:
    """One row per run that reached its task's budget: :func:`benchmarks.plots.run_scores`'s columns, the absolute
    biases (``abs_<column>``), the run's wall time and its mean lambda."""
    if not plots.finished_runs(folder):
        return pd.DataFrame()
    frame = plots.load_results([folder])
    frame = frame[frame["task"].isin(list(updates)) & (frame["update"] <= frame["task"].map(updates))]
    keep = [
        key for key, run in frame.groupby(["algorithm", "task", "seed"]) if budgets.reaches(run, updates[str(key[1])])
    ]
    frame = frame.set_index(["algorithm", "task", "seed"]).loc[keep].reset_index()
    if frame.empty:
        return pd.DataFrame()
    scores = plots.run_scores(frame)
    for column in BIAS_SETS.values():
        scores[f"abs_{column}"] = scores[column].abs()
    last = frame.sort_values("update").groupby(["algorithm", "task", "seed"])
    extra = pd.DataFrame(
        {
            "wall_s": last["wall_s"].last(),
            "lambda_mean": last["lambda_mean"].mean() if "lambda_mean" in frame else np.nan,
            "lambda_low": last["lambda_mean"].min() if "lambda_mean" in frame else np.nan,
            "lambda_high": last["lambda_mean"].max() if "lambda_mean" in frame else np.nan,
        }
    ).reset_index()
    return scores.merge(extra, on=["algorithm", "task", "seed"])


def _higher(scores: pd.DataFrame, x: str, y: str, column: str, name: str) -> dict[str, str]:
    d = difference(scores, x, y, column)
    return {"verdict": word([side(d)]), "numbers": f"{name}: {plots.LABELS[x]} - {plots.LABELS[y]} {fmt(d)}"}


def _closer(scores: pd.DataFrame, x: str, y: str, column: str) -> dict[str, str]:
    d = difference(scores, x, y, f"abs_{column}")
    levels = {a: float(np.nanmean(scores.loc[scores["algorithm"] == a, column])) for a in (x, y)}
    return {
        "verdict": word([-side(d)]),  # closer to 0: a negative difference of |bias|
        "numbers": f"abs(bias): {plots.LABELS[x]} - {plots.LABELS[y]} {fmt(d, 2)} (bias {plots.LABELS[x]} "
        f"{levels[x]:+.2f}, {plots.LABELS[y]} {levels[y]:+.2f})",
    }


def verdict_rows(scores: pd.DataFrame, tasks: Sequence[str]) -> list[dict[str, str]]:
    """Every question of the study per task, with its word and numbers ("pending" until each of the four
    algorithms has two finished runs on the task)."""
    rows = []
    for task in tasks:
        data = scores[scores["task"] == task] if not scores.empty else scores
        questions: list[tuple[str, object]] = []
        for ablation in ABLATIONS:
            name = plots.LABELS[ablation]
            questions += [
                (f"AD3 above {name} (final)", lambda d, a=ablation: _higher(d, "ad3", a, "final_return", "final")),
                (f"AD3 above {name} (AUC)", lambda d, a=ablation: _higher(d, "ad3", a, "auc_return", "AUC")),
                (f"{name} above TD3 (final)", lambda d, a=ablation: _higher(d, a, "td3", "final_return", "final")),
                (f"{name} above TD3 (AUC)", lambda d, a=ablation: _higher(d, a, "td3", "auc_return", "AUC")),
            ]
            for label, column in BIAS_SETS.items():
                questions.append(
                    (
                        f"AD3's bias closer to 0 than {name}'s ({label})",
                        lambda d, a=ablation, c=column: _closer(d, "ad3", a, c),
                    )
                )
        questions += [
            ("AD3 above TD3 (final; fresh seeds)", lambda d: _higher(d, "ad3", "td3", "final_return", "final")),
            ("AD3 above TD3 (AUC; fresh seeds)", lambda d: _higher(d, "ad3", "td3", "auc_return", "AUC")),
        ]
        questions += [
            (
                f"AD3's bias closer to 0 than TD3's ({label}; fresh seeds)",
                lambda d, c=column: _closer(d, "ad3", "td3", c),
            )
            for label, column in BIAS_SETS.items()
        ]
        for question, judge in questions:
            if data.empty or not complete(data, ALGORITHMS):
                rows.append({"task": task, "question": question, "verdict": "pending", "numbers": "runs not finished"})
            else:
                rows.append({"task": task, "question": question, **judge(data)})  # type: ignore[operator]
    return rows


def cost_rows(scores: pd.DataFrame, tasks: Sequence[str]) -> list[dict[str, str]]:
    """Per task and algorithm: finished runs, mean wall time per run (training and evaluation), AD3's mean lambda."""
    rows = []
    for task in tasks:
        for algorithm in ALGORITHMS:
            data = scores[(scores["task"] == task) & (scores["algorithm"] == algorithm)] if not scores.empty else None
            if data is None or data.empty:
                rows.append(
                    {"task": task, "algorithm": plots.LABELS[algorithm], "runs": "0", "wall s": "-", "lambda": "-"}
                )
                continue
            lam = data["lambda_mean"].mean() if algorithm == "ad3" else np.nan
            rows.append(
                {
                    "task": task,
                    "algorithm": plots.LABELS[algorithm],
                    "runs": str(len(data)),
                    "wall s": f"{data['wall_s'].mean():.0f}",
                    "lambda": f"{lam:.2f}" if np.isfinite(lam) else "-",
                }
            )
    return rows


def lambda_rows(frame: pd.DataFrame, tasks: Sequence[str]) -> list[dict[str, str]]:
    """Per task and AD3 seed: lambda's per-evaluation mean over the value states (its lowest, highest, mean over
    the evaluations, and at the last 3), and its distribution over the states at the last evaluation where the run
    recorded it."""
    rows = []
    data = frame[frame["algorithm"] == "ad3"] if not frame.empty else frame
    for task in tasks:
        for seed, run in data[data["task"] == task].groupby("seed") if not data.empty else []:
            run = run.sort_values("update")
            means = run["lambda_mean"].to_numpy(dtype=float) if "lambda_mean" in run else np.array([np.nan])
            last = run.iloc[-1]
            recorded = all(c in run and pd.notna(last[c]) for c in (*LAMBDA_QUANTILES, *LAMBDA_SHARES))
            rows.append(
                {
                    "task": task,
                    "seed": str(seed),
                    "lowest": f"{np.nanmin(means):.2f}",
                    "highest": f"{np.nanmax(means):.2f}",
                    "mean": f"{np.nanmean(means):.2f}",
                    f"last {plots.LAST}": f"{np.nanmean(means[-plots.LAST :]):.2f}",
                    "over the states at the end (5, 25, 50, 75, 95%; below 0.1, above 0.9)": (
                        ", ".join(f"{last[c]:.2f}" for c in LAMBDA_QUANTILES)
                        + "; "
                        + ", ".join(f"{last[c]:.0%}" for c in LAMBDA_SHARES)
                        if recorded
                        else "not recorded by these runs"
                    ),
                }
            )
    return rows


def ablation_figure(frame: pd.DataFrame, tasks: Sequence[str], out: Path, name: str = "ablation.png") -> str | None:
    """Per task: the test-return curves of AD3, AD3-fixed, AD3-min and TD3 (one thin line per seed, the mean
    bold), and under them AD3's lambda per evaluation, its mean over the value states per seed (with the 5-95% and
    25-75% ranges over the states where the runs recorded them)."""
    tasks = [t for t in tasks if not frame.empty and t in set(frame["task"])]
    if not tasks:
        return None
    fig, axes = plt.subplots(2, len(tasks), figsize=(5.6 * len(tasks), 7.0), squeeze=False)
    for j, task in enumerate(tasks):
        data = frame[frame["task"] == task]
        ax = axes[0][j]
        for algorithm in ALGORITHMS:
            plots.seed_lines(ax, data, "eval_return_mean", algorithm)
        ax.set_title(f"{task}: test return", fontsize=9)
        ax.set_xlabel(f"update periods ({plots.PERIOD} updates)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        ax = axes[1][j]
        ad3 = data[data["algorithm"] == "ad3"]
        for seed, run in ad3.groupby("seed"):
            run = run.sort_values("update")
            x = run["update"].to_numpy() / plots.PERIOD
            line = ax.plot(x, run["lambda_mean"].to_numpy(), lw=1.0, label=f"seed {seed}: mean over the states")[0]
            for low, high, alpha in (("lambda_q05", "lambda_q95", 0.12), ("lambda_q25", "lambda_q75", 0.25)):
                if low in run and run[low].notna().any():
                    ax.fill_between(x, run[low], run[high], color=line.get_color(), alpha=alpha, lw=0)
        ax.axhline(0.5, color="k", ls="--", lw=0.8, label="AD3-fixed's 0.5")
        ax.set_ylim(-0.02, 1.02)
        ax.set_title(f"{task}: AD3's lambda per evaluation", fontsize=9)
        ax.set_xlabel(f"update periods ({plots.PERIOD} updates)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("mean test return")
    axes[1][0].set_ylabel("lambda")
    plots.save_figure(fig, out / name)
    return name


def main(argv: Sequence[str] | None = None) -> int:
    results, out = study_folders(__doc__, "ablation", argv)
    preset = PRESETS["ablation"]
    scores = ablation_scores(results / preset.name, preset.updates)
    if not scores.empty:
        scores.to_csv(out / "ablation_scores.csv", index=False)
    lines = [
        "# Ablations of the adaptive weight: AD3, AD3-fixed (lambda 0.5), AD3-min (the actor on min(Q1, Q2)), TD3",
        "",
        f"{preset.description}. Finished runs: {len(scores)} of {len(preset.grid())}.",
        "",
        *markdown_table(verdict_rows(scores, preset.tasks), ["task", "question", "verdict", "numbers"]),
        "",
        *calibration_note(seed_count(scores)),
        "## Cost in the grid",
        "",
        "Wall time per run (training and evaluation, both cores busy with two runs) and AD3's lambda averaged over "
        "the evaluations' value states (its range below); the cost per update alone is measured in "
        "`results/SPEED.md`.",
        "",
        *markdown_table(cost_rows(scores, preset.tasks), ["task", "algorithm", "runs", "wall s", "lambda"]),
        "",
    ]
    frame = plots.load_results([results / preset.name]) if plots.finished_runs(results / preset.name) else None
    if frame is not None:
        rows = lambda_rows(frame, preset.tasks)
        lines += [
            "## AD3's lambda",
            "",
            "Per evaluation, the runs record lambda(s)'s mean over the value states; per AD3 run, its lowest and "
            "highest over the evaluations, beside its mean over them. The two critics are exchangeable, so a mean "
            "near 0.5 says little about how far lambda is from a fixed 0.5 state by state: a weight that picks one "
            "critic per state can average 0.5. Runs from commit `4185cc8` on also record lambda(s)'s distribution "
            "over the states (quantiles, shares below 0.1 and above 0.9).",
            "",
            *(markdown_table(rows, list(rows[0])) if rows else ["no AD3 runs"]),
            "",
        ]
        figure = ablation_figure(frame, preset.tasks, out)
        if figure:
            lines += [f"Figure: `{figure}`.", ""]
    (out / "verdicts.md").write_text("\n".join(lines))
    print(f"wrote verdicts.md in {out} ({len(scores)} runs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
