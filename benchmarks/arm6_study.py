"""Fig. 3(c) five times longer: RobotArm6-v1 to 100,000 updates, its claims read at every budget from the same runs.

    python -m benchmarks.arm6_study          # budgets.md, arm6_budgets.png, arm6_curves.png in results/arm6/figures

The ``arm6`` preset's 15 runs (the five paper algorithms, 3 seeds, the ``arm`` preset's protocol at 100,000
updates) are cut at 20,000, 50,000 and 100,000 updates (:data:`CUTS`): at each cut a run's AUC is its mean test
return up to the cut, its final return the mean of its last evaluations up to it, its late slope that of the
second half before it (:func:`benchmarks.arm_study.arm_scores`). The paper's claims at 6 sections (UAD3 best; AD3
above zero and above DDPG; TD3 diverges) are judged at each cut with the arm study's rules, beside the ``arm``
grid's verdicts at its 20,000 updates. The two 20,000-update columns share every setting; only the runs' lengths
and the code's commit differ. Each run is compared with the arm grid's run of the same seed up to 20,000 updates
(:func:`arm_grid_agreement`): where the two are the same numbers, the two columns read the same runs; where they
are not, the words of the two columns may differ by the seeds' draws alone.

"TD3 diverges" is a claim about 800,000 updates: below that, any word but "reproduced" is "not established at
this budget" (:func:`benchmarks.verdicts.at_budget`). Beside it, the divergence counts of every algorithm by one
measure (:mod:`benchmarks.budgets`): its first form, a quarter of the climb below the best evaluation, was fixed
before these runs were read; its noise threshold and its best as a mean of 3 evaluations were added after.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks import arm_study, budgets, plots
from benchmarks.presets import ARM6, PAPER_ALGORITHMS, PRESETS, TRAIN_NUM, WIDE_UPDATES
from benchmarks.run import task_slug
from benchmarks.verdicts import calibration_note, markdown_table, seed_count, study_folders

#: the budgets the runs are read at (updates)
CUTS = (20_000, 50_000, 100_000)
#: the arm grid's column: its own 20,000-update runs of the same task
ARM_COLUMN = f"{WIDE_UPDATES // 1000}k (arm grid)"
#: the columns two runs of the same settings may differ in: the clock and the provenance
UNSHARED = ("wall_s", "preset", "sb3_ad3_version", "git_commit")
#: how a run that ends at an update counts its timesteps there: its last evaluation comes when training ends, after
#: the last update, the others from the callback of the next collection step (one env step; for the virtual-agent
#: algorithms one batch of n_samples), so a 20,000-update run records one collection step fewer at 20,000
ENDS_THERE = "timesteps at 1 evaluation(s): " + f"{WIDE_UPDATES:,}"


def column(cut: int) -> str:
    return f"{budgets.cut_label(cut)} (arm6 runs)"


def budget_table(results: Path) -> tuple[list[dict[str, str]], dict[str, list[dict[str, str]]], pd.DataFrame]:
    """The verdict of every 6-section claim at each cut of the arm6 runs and in the arm grid: one row per claim
    (``claim``, a column per budget), the rows with numbers per budget, and the scores at each cut."""
    columns: dict[str, list[dict[str, str]]] = {}
    frames = []
    for cut in CUTS:
        scores = arm_study.arm_scores(results / "arm6", [ARM6], updates=cut)
        if not scores.empty:
            frames.append(scores.assign(cut=cut))
        columns[column(cut)] = [r for r in arm_study.verdict_rows(scores, cut) if r["sections"] == "6"]
    arm = arm_study.arm_scores(results / "arm", [ARM6], updates=WIDE_UPDATES)
    columns[ARM_COLUMN] = [r for r in arm_study.verdict_rows(arm, WIDE_UPDATES) if r["sections"] == "6"]
    first = next(iter(columns.values()))
    table = [
        {"claim": row["claim"], **{label: rows[k]["verdict"] for label, rows in columns.items()}}
        for k, row in enumerate(first)
    ]
    return table, columns, pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def final_returns(scores: pd.DataFrame, arm: pd.DataFrame) -> list[str]:
    """Per algorithm, the final return at every cut of the arm6 runs and in the arm grid, mean +/- std over seeds
    (with the number of seeds where fewer than 3 are in)."""
    frames = {column(cut): scores[scores["cut"] == cut] if not scores.empty else scores for cut in CUTS}
    frames[ARM_COLUMN] = arm
    rows = []
    for algorithm in PAPER_ALGORITHMS:
        row = {"algorithm": plots.LABELS[algorithm]}
        for label, data in frames.items():
            values = data.loc[data["algorithm"] == algorithm, "final_return"] if not data.empty else data
            row[label] = (
                "-"
                if len(values) == 0
                else f"{values.mean():.1f} +/- {values.std() if len(values) > 1 else 0.0:.1f}"
                + ("" if len(values) >= 3 else f" ({len(values)} seed{'s' if len(values) > 1 else ''})")
            )
        rows.append(row)
    return markdown_table(rows, list(rows[0]))


def same_words(table: list[dict[str, str]]) -> str:
    """Whether the two 20,000-update columns give each claim the same word."""
    ours = column(WIDE_UPDATES)
    if any(row[label] == "pending" for row in table for label in (ours, ARM_COLUMN)):
        return f"The two {WIDE_UPDATES:,}-update columns are compared once both are in."
    apart = [
        f"{row['claim']} ({row[ours]} here, {row[ARM_COLUMN]} in the arm grid)"
        for row in table
        if row[ours] != row[ARM_COLUMN]
    ]
    return (
        f"The two {WIDE_UPDATES:,}-update columns give the same word for {len(table) - len(apart)} of {len(table)} "
        "claims" + (f"; they differ for {'; '.join(apart)}." if apart else ".")
    )


def differences(a: pd.DataFrame, b: pd.DataFrame, columns: Sequence[str]) -> list[str]:
    """Where two runs' evaluations (the same updates, row by row) differ: per column, the updates and a - b."""
    found = []
    for c in columns:
        if a[c].equals(b[c]):
            continue
        rows = a.index[~((a[c] == b[c]) | (a[c].isna() & b[c].isna()))]
        numeric = pd.api.types.is_numeric_dtype(a[c]) and pd.api.types.is_numeric_dtype(b[c])
        at = ", ".join(
            f"{a.at[k, 'update']:,}" + (f" ({a.at[k, c] - b.at[k, c]:+.3g})" if numeric else "") for k in rows[:3]
        )
        found.append(f"{c} at {len(rows)} evaluation(s): {at}" + (", ..." if len(rows) > 3 else ""))
    return found


def commit(csv: Path) -> str:
    """The short commit a run's JSON records ("?" without one)."""
    meta = csv.with_suffix(".json")
    return str(json.loads(meta.read_text()).get("git_commit", "?"))[:7] if meta.exists() else "?"


def arm_grid_agreement(results: Path) -> tuple[list[dict[str, str]], list[str]]:
    """Per finished arm6 run, whether its evaluations up to the arm grid's budget equal the arm grid's run of the
    same algorithm and seed in every column the two share but :data:`UNSHARED` (the two 20,000-update columns then
    read the same numbers), or where they differ (:func:`differences`; a run apart in more than two columns summed
    up by where it starts and how far its returns are); and the columns only one of them has."""
    rows, unmatched = [], set()
    for path in plots.finished_runs(results / "arm6" / task_slug(ARM6)):
        long = pd.read_csv(path)
        long = long[long["update"] <= WIDE_UPDATES].reset_index(drop=True)
        algorithm, seed = path.stem.split("__seed")
        row = {"algorithm": algorithm.upper(), "seed": seed, "evaluations": str(len(long))}
        twin = results / "arm" / task_slug(ARM6) / path.name
        if not twin.exists():
            rows.append(
                {
                    **row,
                    "commits (arm6, arm)": f"{commit(path)}, -",
                    "the same as the arm grid's run": "no arm-grid run",
                }
            )
            continue
        row["commits (arm6, arm)"] = f"{commit(path)}, {commit(twin)}"
        short = pd.read_csv(twin)
        unmatched |= set(long.columns) ^ set(short.columns)
        shared = [c for c in long.columns if c in short.columns and c not in UNSHARED]
        if len(short) != len(long):
            verdict = f"differs: {len(short)} evaluations"
        elif long[shared].equals(short[shared]):
            verdict = "identical"
        else:
            found = differences(long, short, shared)
            verdict = "differs in " + "; ".join(found)
            if len(found) > 2:  # a different run: say where it starts and how far the returns are apart
                apart = (long[shared] != short[shared]) & ~(long[shared].isna() & short[shared].isna())
                first = apart.any(axis=1).idxmax()
                gap = (long["eval_return_mean"] - short["eval_return_mean"]).abs()
                verdict = (
                    f"differs in {len(found)} columns from {long.at[first, 'update']:,} updates on (returns at "
                    f"{int((gap > 0).sum())} of {len(gap)} evaluations, by up to {gap.max():.3g})"
                )
            if len(found) == 1 and found[0].startswith(ENDS_THERE + " ("):
                verdict = "the same numbers (the timesteps count at the arm grid's end)"
        rows.append({**row, "the same as the arm grid's run": verdict})
    return rows, sorted(unmatched)


def main(argv: Sequence[str] | None = None) -> int:
    results, out = study_folders(__doc__, "arm6", argv)
    preset = PRESETS["arm6"]
    table, columns, scores = budget_table(results)
    if not scores.empty:
        scores.to_csv(out / "arm6_scores.csv", index=False)
    runs = {cut: int((scores["cut"] == cut).sum()) if not scores.empty else 0 for cut in CUTS}
    title = "RobotArm6-v1: the paper's Fig. 3(c) claims by budget (3 seeds, [400, 300])"
    words = budgets.words_figure(table, out, "arm6_budgets.png", title, budgets.effects(table, columns))
    lines = [
        "# RobotArm6-v1 to 100,000 updates: Fig. 3(c) by budget",
        "",
        f"At [400, 300], 3 seeds, the arm preset's protocol; the cuts are "
        f"{', '.join(f'{c:,} ({c / TRAIN_NUM[ARM6]:.1%})' for c in CUTS)} of Table 1's Train_num "
        f"{TRAIN_NUM[ARM6]:,}. Finished runs read at each cut (of {len(preset.grid())}): "
        f"{', '.join(f'{c:,}: {n}' for c, n in runs.items())}. The arm grid's column is its own runs of "
        f"{WIDE_UPDATES:,} updates, every setting the same.",
        "",
        *markdown_table(table, list(table[0])),
        "",
        *calibration_note(seed_count(scores[scores["cut"] == CUTS[-1]]) if not scores.empty else 3),
    ]
    for label, rows in columns.items():
        lines += [f"## {label}", "", *markdown_table(rows, ["claim", "verdict", "numbers"]), ""]
    frame = plots.load_results([results / "arm6"]) if plots.finished_runs(results / "arm6") else pd.DataFrame()
    agreement, unmatched = arm_grid_agreement(results)
    same = sum(r["the same as the arm grid's run"].startswith(("identical", "the same")) for r in agreement)
    lines += [
        f"## The {WIDE_UPDATES:,}-update cut against the arm grid's runs",
        "",
        f"{same} of {len(agreement)} finished runs equal the arm grid's run of the same algorithm and seed up to "
        f"{WIDE_UPDATES:,} updates in every column the two share but {', '.join(UNSHARED)}"
        + (f" (only one of them has {', '.join(unmatched)})" if unmatched else "")
        + f", save the timesteps count at {WIDE_UPDATES:,}, where the arm grid's runs end: a run's last evaluation "
        "comes after its last update, the others one collection step later (one env step; for UAD3 and UDDPG one "
        "batch of virtual agents; the policy evaluated there is the same).",
        "",
        *(markdown_table(agreement, list(agreement[0])) if agreement else []),
        "",
        same_words(table),
        "",
    ]
    lines += [
        "## Final return by budget, mean +/- std over seeds",
        "",
        *final_returns(scores, arm_study.arm_scores(results / "arm", [ARM6], updates=WIDE_UPDATES)),
        "",
    ]
    lines += budgets.divergence_section(frame, ARM6, CUTS, PAPER_ALGORITHMS)
    if not frame.empty:
        curves = budgets.curves_figure(
            frame,
            ARM6,
            CUTS,
            out,
            "arm6_curves.png",
            "RobotArm6-v1 (each seed thin, the mean over seeds bold), the cuts dotted",
        )
        lines += ["Figures: " + ", ".join(f"`{f}`" for f in (words, curves) if f) + ".", ""]
    (out / "budgets.md").write_text("\n".join(lines))
    print(f"wrote budgets.md in {out} ({len(scores)} run-cuts)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
