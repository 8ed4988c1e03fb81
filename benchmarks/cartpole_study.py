"""Figs. 4 and 7(a) at Table 1's budget, read at every budget from the same runs.

    python -m benchmarks.cartpole_study        # budgets.md, cartpole_budgets.png in benchmarks/results/cartpole/figures

The ``cartpole`` preset's 15 runs (Table 1 as given: 100,000 updates, learning once the 50,000-transition memory
is full, [400, 300]) are cut at 10,000, 30,000 and 100,000 updates (:data:`CUTS`): at each cut a run's AUC is the
mean test return of its evaluations up to the cut, its final return the mean of its last 3 evaluations up to it,
its late jitter that of the second half before it. The paper's Fig. 4 claims (and Fig. 7(a)'s, the value
estimates' settling and, our reading, their match with the Monte-Carlo truth) are judged at each cut with the
control study's rules (:mod:`benchmarks.control_study`, :mod:`benchmarks.verdicts`), beside the ``control``
preset's verdicts at its 30,000 updates. The two 30,000-update columns differ in one setting the preset sets:
the control runs learn from 1,000 transitions, these from a full memory of 50,000 (so 49,000 more env steps of
the initial exploration before the first update, and a memory that holds what the first 50,000 steps met).

Beside the words, the divergence counts by budget of every algorithm, by the one measure of
:mod:`benchmarks.budgets` (the RobotArm6 study's too).

The paper's claims are about the curves of its 100,000 updates: the 100,000 column is the answer at Table 1's
budget, the shorter cuts say how early each answer is already there.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks import budgets, control_study, plots, verdicts
from benchmarks.control_study import CARTPOLE, match_claim, settle_claim
from benchmarks.presets import PAPER_ALGORITHMS, PRESETS, TRAIN_NUM
from benchmarks.verdicts import complete, markdown_table

#: the budgets the runs are read at (updates)
CUTS = (10_000, 30_000, 100_000)
#: Fig. 7(a): the CartPole value estimates converge, and (our reading of Lemma 1) to their Monte-Carlo truth
VALUE_CLAIMS = (
    ("7(a)", "CartPole's value estimates converge (settle)", CARTPOLE, settle_claim),
    ("7(a)", "... to their Monte-Carlo truth (our reading of Lemma 1's converged value)", CARTPOLE, match_claim),
)


def rows_at(scores: pd.DataFrame, seeds: int) -> list[dict[str, str]]:
    """The CartPole claims of the control study and Fig. 7(a)'s, judged on ``scores`` (one budget)."""
    rows = control_study.verdict_rows(scores, (CARTPOLE,), seeds)
    data = scores[scores["task"] == CARTPOLE] if not scores.empty else scores
    for figure, claim, task, judge in VALUE_CLAIMS:
        if data.empty or not complete(data):
            verdict, numbers = "pending", "runs not finished"
        else:
            verdict, numbers = judge(data)
        rows.append({"figure": figure, "claim": claim, "task": task, "verdict": verdict, "numbers": numbers})
    return rows


def budget_table(results: Path) -> tuple[list[dict[str, str]], dict[str, list[dict[str, str]]], pd.DataFrame]:
    """The verdict of every claim at each cut of the cartpole runs and in the control grid: one row per claim
    (``figure``, ``claim``, a column per budget), the rows with numbers per budget, and the scores at each cut."""
    preset, control = PRESETS["cartpole"], PRESETS["control"]
    columns: dict[str, list[dict[str, str]]] = {}
    frames = []
    for cut in CUTS:
        scores = control_study.control_scores(results / preset.name, {CARTPOLE: cut})
        if not scores.empty:
            frames.append(scores.assign(cut=cut))
        columns[f"{cut // 1000}k (Table 1's runs)"] = rows_at(scores, len(preset.seeds))
    scores = control_study.control_scores(results / "control", {CARTPOLE: control.updates[CARTPOLE]})
    columns[f"{control.updates[CARTPOLE] // 1000}k (control: 1,000-transition start)"] = rows_at(
        scores, len(control.seeds)
    )
    table = []
    first = next(iter(columns.values()))
    for k, row in enumerate(first):
        entry = {"figure": row["figure"], "claim": row["claim"]}
        for label, rows in columns.items():
            entry[label] = rows[k]["verdict"]
        table.append(entry)
    return table, columns, pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def main(argv: Sequence[str] | None = None) -> int:
    results, out = verdicts.study_folders(__doc__, "cartpole", argv)
    table, columns, scores = budget_table(results)
    if not scores.empty:
        scores.to_csv(out / "cartpole_scores.csv", index=False)
    runs = {cut: int((scores["cut"] == cut).sum()) if not scores.empty else 0 for cut in CUTS}
    title = "CartPole: the paper's Fig. 4 and 7(a) claims by budget (3 seeds, [400, 300])"
    figure = budgets.words_figure(table, out, "cartpole_budgets.png", title)
    lines = [
        "# CartPole at Table 1's budget: Figs. 4 and 7(a) by budget",
        "",
        f"At [400, 300], 3 seeds; the cuts are {', '.join(f'{c:,} ({c / TRAIN_NUM[CARTPOLE]:.0%})' for c in CUTS)} "
        f"of Table 1's Train_num {TRAIN_NUM[CARTPOLE]:,}. "
        f"Finished runs read at each cut (of 15): {', '.join(f'{c:,}: {n}' for c, n in runs.items())}. The cartpole "
        "preset's runs learn once the 50,000-transition memory is full; the control column's runs learn from "
        "1,000 transitions (the one setting the two 30,000-update columns differ in).",
        "",
        *markdown_table(table, list(table[0])),
        "",
    ]
    for label, rows in columns.items():
        lines += [f"## {label}", "", *markdown_table(rows, ["figure", "claim", "verdict", "numbers"]), ""]
    if not scores.empty:
        lines += ["## Per seed at 100,000 updates: best evaluation / final return", ""]
        whole = scores[scores["cut"] == CUTS[-1]]
        lines += [*(control_study.seed_table(whole, CARTPOLE) if not whole.empty else ["runs not finished"]), ""]
    if figure:
        lines += [f"Figure: `{figure}`.", ""]
    if plots.finished_runs(results / "cartpole"):
        frame = plots.load_results([results / "cartpole"])
        lines += budgets.divergence_section(frame, CARTPOLE, CUTS, PAPER_ALGORITHMS)
        curves = budgets.curves_figure(
            frame, CARTPOLE, CUTS, out, "cartpole_curves.png", "CartPole (mean over seeds +/- 1 std), the cuts dotted"
        )
        made = [curves, *plots.learning_curves(frame, out), control_study.value_figure(frame, out)]
        lines += ["Learning curves and value estimates: " + ", ".join(f"`{f}`" for f in made if f) + ".", ""]
    (out / "budgets.md").write_text("\n".join(lines))
    print(f"wrote budgets.md in {out} ({len(scores)} run-cuts)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
