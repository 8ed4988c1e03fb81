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

Words and intervals: :mod:`benchmarks.verdicts` (exact bootstrap over seeds). Beside them, what each costs: the
runs' wall times (training and evaluation, from the CSVs) and AD3's learned lambda.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks import budgets, plots
from benchmarks.presets import PRESETS
from benchmarks.verdicts import complete, difference, fmt, markdown_table, side, study_folders, word

ABLATIONS = ("ad3-fixed", "ad3-min")
ALGORITHMS = ("td3", "ad3", *ABLATIONS)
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
        "numbers": f"|bias|: {plots.LABELS[x]} - {plots.LABELS[y]} {fmt(d, 2)} (bias {plots.LABELS[x]} "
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
        "## Cost in the grid",
        "",
        "Wall time per run (training and evaluation, both cores busy with two runs) and AD3's lambda averaged over "
        "the evaluations' value states; the cost per update alone is measured in `results/SPEED.md`.",
        "",
        *markdown_table(cost_rows(scores, preset.tasks), ["task", "algorithm", "runs", "wall s", "lambda"]),
        "",
    ]
    (out / "verdicts.md").write_text("\n".join(lines))
    print(f"wrote verdicts.md in {out} ({len(scores)} runs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
