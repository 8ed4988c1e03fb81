"""Fig. 3 at the networks we ship, by number of sections, and what the goal box's size does to it.

    python -m benchmarks.arm_study            # figures and tables in benchmarks/results/arm/figures

- **Box study** (RobotArm2): runs at ``AD3/RobotArm2-v0`` (box side 0.1) beside the arm preset's at
  ``AD3/RobotArm2-v1`` (side 0.2, the robot-arm tutorial's), the five paper algorithms; every other setting is the
  same ([400, 300], 20,000 updates, seeds 0-2, the same protocol). The v0 runs are those made again at the v1
  runs' code on the v1 runs' CPU (``results/box_v0``); the wide grid's v0 runs, made earlier at another commit on
  another CPU, stand beside them as a measure of what the commit and the CPU alone move. Each run's commit and
  CPU are read from its JSON. ``box_study.png``, ``box_study.md``.
- **Fig. 3 by sections** (v1): final return against the number of sections, a line per algorithm
  (``fig3_sections.png``), and the paper's four claims per number of sections with their intervals
  (``fig3_verdicts.md``):

  1. UAD3 best at every number of sections;
  2. AD3 faster (area under the learning curve) and higher (final return) than DDPG and TD3 at 2-5 sections;
  3. at 6 sections, AD3 above zero and above DDPG;
  4. TD3 diverges at 6 and 7 sections: here, the slope of its test return over the second half of the run. The
     paper's divergence is that of 800,000 updates: at a shorter budget a rising TD3 does not contradict it, and
     the word is "not established at this budget" unless the slope is already negative.

Words and intervals: :mod:`benchmarks.verdicts` ("reproduced" when every interval the claim needs lies on its side
of 0, "contradicted" when one lies on the other side, "partly" when some are reproduced and none contradicted, "not
established" otherwise; Welch's t 95% intervals for differences, Student's t for levels, over seeds). Only tasks on
which all five algorithms have at least two finished runs are judged; the others are listed as pending.
"""

from __future__ import annotations

import json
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

from benchmarks import budgets, plots, run
from benchmarks.presets import ARM_TASKS, PAPER_ALGORITHMS, TRAIN_NUM, WIDE_UPDATES
from benchmarks.verdicts import (
    at_budget,
    calibration_note,
    complete,
    difference,
    fmt,
    markdown_table,
    mean_interval,
    seed_count,
    side,
    study_folders,
    welch,
    word,
)
from benchmarks.verdicts import values as _values

#: the box study's two ends: label -> (preset folder, task)
BOXES = {"v0 (side 0.1)": ("box_v0/wide", "AD3/RobotArm2-v0"), "v1 (side 0.2)": ("arm", "AD3/RobotArm2-v1")}
#: the v0 runs of the wide grid, made before the v1 runs' code (same settings): the rerun's reference
BOX_V0_EARLIER = ("wide", "AD3/RobotArm2-v0")
#: updates per 10,000: the unit of the late slope
SLOPE_UNIT = 10_000
#: the horizon of Fig. 3's claims: curves "run for 800 thousand iterations" (Table 1's Train_num of the arm)
HORIZON = TRAIN_NUM["AD3/RobotArm2-v1"]


def sections(task: str) -> int:
    return int(task.split("RobotArm")[1].split("-")[0])


def arm_scores(folder: Path, tasks: Sequence[str], updates: int = WIDE_UPDATES) -> pd.DataFrame:
    """One row per finished run of ``tasks`` under ``folder``: final return (mean of the last evaluations),
    area under the learning curve (mean test return over all evaluations) and the late slope (least-squares
    slope of the test return over the second half of the run, per 10,000 updates)."""
    columns = ["algorithm", "task", "sections", "seed", "final_return", "auc_return", "late_slope"]
    if not plots.finished_runs(folder):
        return pd.DataFrame(columns=columns)
    frame = plots.load_results([folder])
    frame = frame[frame["task"].isin(tasks) & (frame["update"] <= updates)]
    rows = []
    for (algorithm, task, seed), data in frame.groupby(["algorithm", "task", "seed"]):
        data = data.sort_values("update")
        if not budgets.reaches(data, updates):  # evaluated at the budget (a cut of a longer run, or its end)
            continue
        x, y = data["update"].to_numpy(dtype=float), data["eval_return_mean"].to_numpy()
        late = x >= updates / 2
        slope = np.polyfit(x[late], y[late], 1)[0] * SLOPE_UNIT if late.sum() >= 3 else np.nan
        rows.append(
            {
                "algorithm": algorithm,
                "task": task,
                "sections": sections(task),
                "seed": int(seed),
                "final_return": float(y[-plots.LAST :].mean()),
                "auc_return": float(y.mean()),
                "late_slope": float(slope),
            }
        )
    return pd.DataFrame(rows, columns=columns)


def claim_uad3_best(scores: pd.DataFrame, budget: int = WIDE_UPDATES) -> tuple[str, str]:
    others = [a for a in PAPER_ALGORITHMS if a != "uad3"]
    diffs = {a: difference(scores, "uad3", a) for a in others}
    closest = min(others, key=lambda a: diffs[a][0])
    detail = "; ".join(f"vs {plots.LABELS[a]} {fmt(diffs[a])}" for a in others)
    return word([side(d) for d in diffs.values()]), f"closest: {plots.LABELS[closest]}; {detail}"


def claim_ad3_faster_and_higher(scores: pd.DataFrame, budget: int = WIDE_UPDATES) -> tuple[str, str]:
    parts, sides = [], []
    for baseline in ("ddpg", "td3"):
        higher, faster = difference(scores, "ad3", baseline), difference(scores, "ad3", baseline, "auc_return")
        sides += [side(higher), side(faster)]
        parts.append(f"vs {plots.LABELS[baseline]}: final {fmt(higher)}, AUC {fmt(faster)}")
    return word(sides), "; ".join(parts)


def claim_ad3_above_zero_and_ddpg(scores: pd.DataFrame, budget: int = WIDE_UPDATES) -> tuple[str, str]:
    level, margin = mean_interval(_values(scores, "ad3", "final_return")), difference(scores, "ad3", "ddpg")
    return word([side(level), side(margin)]), f"AD3 final {fmt(level)}; AD3 - DDPG {fmt(margin)}"


def claim_td3_diverges(scores: pd.DataFrame, budget: int = WIDE_UPDATES) -> tuple[str, str]:
    """A divergence is a falling return: the claim's side is a negative late slope. The paper's divergence is that
    of its 800,000 updates: a shorter run can show a fall, never its absence (:func:`benchmarks.verdicts.at_budget`)."""
    slopes = {a: mean_interval(_values(scores, a, "late_slope")) for a in ("td3", "ad3")}
    verdict = at_budget(word([-side(slopes["td3"])]), budget, HORIZON)
    final = mean_interval(_values(scores, "td3", "final_return"))
    return verdict, (
        f"TD3's late slope {fmt(slopes['td3'], 2)} per {SLOPE_UNIT:,} updates (AD3's "
        f"{fmt(slopes['ad3'], 2)}); TD3 final {fmt(final)}"
    )


#: the paper's Fig. 3 claims: (label, the numbers of sections it is made for, the function judging it)
CLAIMS = (
    ("UAD3 best", range(2, 8), claim_uad3_best),
    ("AD3 faster and higher than DDPG and TD3", range(2, 6), claim_ad3_faster_and_higher),
    ("AD3 above zero and above DDPG", (6,), claim_ad3_above_zero_and_ddpg),
    ("TD3 diverges", (6, 7), claim_td3_diverges),
)


def verdict_rows(scores: pd.DataFrame, budget: int = WIDE_UPDATES) -> list[dict[str, str]]:
    """One row per claim and number of sections it is made for: its verdict and numbers (or "pending") from runs
    of ``budget`` updates."""
    rows = []
    for label, counts, judge in CLAIMS:
        for k in counts:
            data = scores[scores["sections"] == k]
            if data.empty or not complete(data):
                rows.append({"claim": label, "sections": str(k), "verdict": "pending", "numbers": "runs not finished"})
                continue
            verdict, numbers = judge(data, budget)
            rows.append({"claim": label, "sections": str(k), "verdict": verdict, "numbers": numbers})
    return rows


def sections_figure(scores: pd.DataFrame, out: Path, name: str = "fig3_sections.png") -> str | None:
    """Fig. 3's shape: final test return against the number of sections, a line per algorithm through its means
    (squares), a dot per seed."""
    if scores.empty:
        return None
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    algorithms = [a for a in plots.ORDER if a in set(scores["algorithm"])]
    for j, algorithm in enumerate(algorithms):
        data = scores[scores["algorithm"] == algorithm]
        offset = (j - (len(algorithms) - 1) / 2) * 0.07
        means = data.groupby("sections")["final_return"].mean().sort_index()
        ax.plot(data["sections"] + offset, data["final_return"], "o", color=plots.COLORS[algorithm], ms=3.5, alpha=0.6)
        ax.plot(
            means.index + offset,
            means.to_numpy(),
            "-s",
            color=plots.COLORS[algorithm],
            lw=1.6,
            ms=5,
            label=plots.LABELS[algorithm],
        )
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xticks(sorted(set(scores["sections"])))
    ax.set_xlabel("sections of the arm (AD3/RobotArm{n}-v1)")
    ax.set_ylabel(f"final test return (mean of the last {plots.LAST} evaluations)")
    ax.set_title(
        f"Fig. 3 at [400, 300], {WIDE_UPDATES:,} updates (a dot per seed, lines through the means)", fontsize=9
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    plots.save_figure(fig, out / name)
    return name


def provenance(folder: Path, task: str) -> str:
    """The commits and CPUs of the finished runs of ``task`` under ``folder`` (from their JSONs), with counts."""
    commits: dict[str, int] = {}
    cpus: dict[str, int] = {}
    for csv in plots.finished_runs(folder / run.task_slug(task)):
        meta = json.loads(csv.with_suffix(".json").read_text()) if csv.with_suffix(".json").exists() else {}
        commit = (meta.get("git_commit") or "unknown")[:7] + (" + diff" if meta.get("diff") else "")
        cpu = (meta.get("machine") or {}).get("cpu", "unknown CPU")
        commits[commit] = commits.get(commit, 0) + 1
        cpus[cpu] = cpus.get(cpu, 0) + 1
    if not commits:
        return "no finished runs"

    def counted(items: dict[str, int]) -> str:
        return ", ".join(f"`{k}` ({n})" if len(items) > 1 else f"`{k}`" for k, n in items.items())

    return f"{counted(commits)} on {counted(cpus)}"


def rerun_rows(earlier: pd.DataFrame, again: pd.DataFrame) -> list[dict[str, str]]:
    """Per algorithm, the final return of the same settings' runs made twice, and again - earlier with its
    interval: what a change of commit and CPU alone moves."""
    rows = []
    for algorithm in PAPER_ALGORITHMS:
        a, b = _values(again, algorithm, "final_return"), _values(earlier, algorithm, "final_return")
        if a.size < 2 or b.size < 2:
            continue
        shift = welch(a, b)
        rows.append(
            {
                "algorithm": plots.LABELS[algorithm],
                "earlier": f"{b.mean():.1f} +/- {b.std(ddof=1):.1f}",
                "again": f"{a.mean():.1f} +/- {a.std(ddof=1):.1f}",
                "again - earlier": fmt(shift),
                "word": "moved" if side(shift) else "not established",
            }
        )
    return rows


def box_study(results: Path, out: Path) -> list[str]:
    """The box study's figure and table; returns its Markdown lines."""
    parts = []
    for label, (preset, task) in BOXES.items():
        scores = arm_scores(results / preset, [task])
        scores = scores[scores["algorithm"].isin(PAPER_ALGORITHMS)].assign(box=label, task="AD3/RobotArm2")
        parts.append(scores)
    scores = pd.concat(parts, ignore_index=True)
    scores.to_csv(out / "box_scores.csv", index=False)
    labels = [label for label in BOXES if (scores["box"] == label).any()]
    figure = plots.width_figure(
        scores, labels, out, name="box_study.png", by="box", xlabel="goal box", title="RobotArm2 by goal box"
    )
    pairs = (("uad3", "ad3"), ("uddpg", "ddpg"), ("uad3", "uddpg"), ("ad3", "td3"), ("ad3", "ddpg"))
    lines = [
        "## The goal box: RobotArm2 at v0 (side 0.1) and v1 (side 0.2)",
        "",
        f"[400, 300], {WIDE_UPDATES:,} updates, seeds 0-2, the same protocol. Final return (mean of the last "
        "evaluations) per algorithm, and differences with their 95% intervals over seeds."
        + (f" Figure: `{figure}`." if figure else ""),
        "",
        *[f"- {label}: `{preset}`, {provenance(results / preset, task)}" for label, (preset, task) in BOXES.items()],
        "",
        *plots.width_table(scores, labels, pairs=pairs, by="box"),
        "",
        "Fig. 3's RobotArm2 claims at each box:",
        "",
    ]
    rows = []
    for label in labels:
        data = scores[scores["box"] == label]
        if not complete(data):
            rows.append({"box": label, "claim": "all", "verdict": "pending", "numbers": "runs not finished"})
            continue
        for claim, _, judge in CLAIMS[:2]:
            verdict, numbers = judge(data)
            rows.append({"box": label, "claim": claim, "verdict": verdict, "numbers": numbers})
    lines += [*markdown_table(rows, ["box", "claim", "verdict", "numbers"]), "", *calibration_note(seed_count(scores))]
    preset, task = BOX_V0_EARLIER
    earlier = arm_scores(results / preset, [task])
    again = scores[scores["box"] == next(iter(BOXES))]
    shifts = rerun_rows(earlier, again)
    if shifts:
        lines += [
            "## The v0 runs made twice",
            "",
            f"The same settings and seeds at v0: earlier `{preset}`, {provenance(results / preset, task)}; again "
            f"`{BOXES[next(iter(BOXES))][0]}`, {provenance(results / BOXES[next(iter(BOXES))][0], task)}. What the "
            "commit and the CPU alone move, beside which the box's effect is read.",
            "",
            *markdown_table(shifts, ["algorithm", "earlier", "again", "again - earlier", "word"]),
            "",
        ]
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    results, out = study_folders(__doc__, "arm", argv)
    scores = arm_scores(results / "arm", ARM_TASKS)
    scores.to_csv(out / "arm_scores.csv", index=False)
    whole = [task for task, data in scores.groupby("task") if complete(data)]
    figure = sections_figure(scores[scores["task"].isin(whole)], out)  # tasks with every algorithm's runs only
    finished = scores.groupby("task").size().to_dict()
    summary = [
        "# Fig. 3 at [400, 300] (AD3/RobotArm{n}-v1)",
        "",
        f"Finished runs per task: {finished}. Budget: {WIDE_UPDATES:,} updates per run (2.5% of Table 1's "
        "Train_num), so the claims about convergence are judged at that budget only.",
        "",
        *markdown_table(verdict_rows(scores), ["claim", "sections", "verdict", "numbers"]),
        "",
        *calibration_note(seed_count(scores)),
        f"Figure: `{figure}`." if figure else "",
        "",
    ]
    (out / "fig3_verdicts.md").write_text("\n".join(summary))
    (out / "box_study.md").write_text("\n".join(["# Box study", "", *box_study(results, out)]))
    print(f"wrote fig3_verdicts.md, box_study.md and their figures in {out} ({len(scores)} arm runs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
