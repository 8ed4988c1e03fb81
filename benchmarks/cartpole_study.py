"""Figs. 4 and 7(a) at Table 1's budget, read at every budget from the same runs.

    python -m benchmarks.cartpole_study        # budgets.md, cartpole_budgets.png in benchmarks/results/cartpole/figures

The ``cartpole`` preset's 15 runs (Table 1 as given: 100,000 updates, learning once the 50,000-transition memory
is full, [400, 300]) are cut at 10,000, 30,000 and 100,000 updates (:data:`CUTS`): at each cut a run's AUC is the
mean test return of its evaluations up to the cut, its final return the mean of its last 3 evaluations up to it,
its late jitter that of the second half before it. The paper's Fig. 4 claims (and Fig. 7(a)'s, the value
estimates' settling and, our reading, their match with the Monte-Carlo truth) are judged at each cut with the
control study's rules (:mod:`benchmarks.control_study`, :mod:`benchmarks.verdicts`), beside the ``control``
preset's verdicts at its 30,000 updates. The two 30,000-update columns differ in more than the learning start (the
control runs learn from 1,000 transitions, these from a full memory of 50,000): in the value states (2,000 against
10,000), the Monte-Carlo truth's schedule (every 500 against every 2,500 updates) and the commit. The learning
start does not apply to UAD3 and UDDPG, whose test returns are the same numbers in both grids
(:func:`same_runs`). How many words the draw of 3 seeds alone moves is measured by re-drawing them
(:func:`redraw_moves`), so that a column's difference in words can be read against it.

Every cut and both grids share one return range per task (:func:`task_ranges`), so that the late jitter, a share
of it, compares across the columns.

Beside the words, the divergence counts by budget of every algorithm, by the one measure of
:mod:`benchmarks.budgets` (the RobotArm6 study's too).

The paper's claims are about the curves of its 100,000 updates: the 100,000 column is the answer at Table 1's
budget, the shorter cuts say how early each answer is already there.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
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


#: pairs of re-draws of the seeds (per algorithm, 3 drawn with replacement from its runs), and their seed
REDRAWS, REDRAW_SEED = 1_000, 0
#: the columns of the test episodes, which the learning start would change and the value states would not
EPISODE_COLUMNS = ("eval_return_mean", "eval_return_std", "eval_length_mean", "info_distance", "info_average_velocity")


def task_ranges(results: Path) -> dict[str, tuple[float, float]]:
    """CartPole's return range: the lowest and highest evaluation of every run in the cartpole and control grids,
    at every update, the one range every column's late jitter is a share of."""
    frames = [plots.load_results([results / name]) for name in ("cartpole", "control") if (results / name).exists()]
    frames = [f[f["task"] == CARTPOLE] for f in frames if not f.empty]
    if not frames or all(f.empty for f in frames):
        return {}
    returns = pd.concat(frames)["eval_return_mean"]
    return {CARTPOLE: (float(returns.min()), float(returns.max()))}


def redraw(scores: pd.DataFrame, rng: np.random.Generator, seeds: int) -> pd.DataFrame:
    """Per algorithm, ``seeds`` of its runs drawn with replacement, relabelled 0 to ``seeds`` - 1."""
    parts = []
    for _, runs in scores.groupby("algorithm"):
        drawn = runs.iloc[rng.integers(0, len(runs), seeds)].copy()
        drawn["seed"] = np.arange(seeds)
        parts.append(drawn)
    return pd.concat(parts, ignore_index=True)


def redraw_moves(scores: pd.DataFrame, seeds: int, reps: int = REDRAWS, seed: int = REDRAW_SEED) -> np.ndarray:
    """How many of the claims' words differ between two independent re-draws of ``seeds`` runs per algorithm from
    the same runs (``scores``: one cut), for ``reps`` pairs (seeded, so that a rerun gives the same counts)."""
    rng = np.random.default_rng(seed)
    moves = np.empty(reps, dtype=int)
    for k in range(reps):
        first, second = (rows_at(redraw(scores, rng, seeds), seeds) for _ in range(2))
        moves[k] = sum(a["verdict"] != b["verdict"] for a, b in zip(first, second, strict=True))
    return moves


def moved(table: list[dict[str, str]], a: str, b: str) -> int:
    """How many claims' words differ between columns ``a`` and ``b``."""
    return sum(row[a] != row[b] for row in table)


def same_runs(results: Path, updates: int) -> dict[str, bool]:
    """Per algorithm: whether its cartpole runs, cut at ``updates``, have the same test episodes
    (:data:`EPISODE_COLUMNS`, every evaluation) as its control runs of the same seeds."""
    if not (plots.finished_runs(results / "cartpole") and plots.finished_runs(results / "control")):
        return {}
    long, short = (plots.load_results([results / name]) for name in ("cartpole", "control"))
    same = {}
    for algorithm in PAPER_ALGORITHMS:
        pairs = []
        for frame in (long, short):
            data = frame[(frame["task"] == CARTPOLE) & (frame["algorithm"] == algorithm) & (frame["update"] <= updates)]
            pairs.append(data.sort_values(["seed", "update"]).reset_index(drop=True))
        a, b = pairs
        same[algorithm] = bool(
            len(a)
            and len(a) == len(b)
            and all(np.array_equal(a[c].to_numpy(), b[c].to_numpy(), equal_nan=True) for c in EPISODE_COLUMNS)
        )
    return same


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
    ranges = task_ranges(results)
    for cut in CUTS:
        scores = control_study.control_scores(results / preset.name, {CARTPOLE: cut}, ranges)
        if not scores.empty:
            frames.append(scores.assign(cut=cut))
        columns[f"{cut // 1000}k (Table 1's runs)"] = rows_at(scores, len(preset.seeds))
    scores = control_study.control_scores(results / "control", {CARTPOLE: control.updates[CARTPOLE]}, ranges)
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


def moves_section(table: list[dict[str, str]], scores: pd.DataFrame, results: Path) -> list[str]:
    """How many words move between the columns, against how many the draw of 3 seeds alone moves."""
    labels = [c for c in table[0] if c not in ("figure", "claim")] if table else []
    if len(labels) < 4 or scores.empty or not (scores["cut"] == CUTS[1]).any():
        return []
    ten, thirty, hundred, control = labels
    at = scores[scores["cut"] == CUTS[1]].drop(columns="cut")
    moves = redraw_moves(at, len(PRESETS["cartpole"].seeds))
    start = moved(table, thirty, control)
    same = same_runs(results, CUTS[1])
    identical = [plots.LABELS[a] for a, equal in same.items() if equal]
    names = "'s and ".join(identical)
    return [
        "## What moves the words",
        "",
        f"Of the {len(table)} words, {moved(table, ten, thirty)} differ between the 10,000 and 30,000 cuts of the "
        f"same runs, {moved(table, thirty, hundred)} between 30,000 and 100,000, and {start} between the two "
        f"30,000-update columns. Two independent re-draws of 3 seeds per algorithm (with replacement, from the same "
        f"runs at 30,000 updates) give words that differ in {moves.mean():.1f} of the {len(table)} on average, and in "
        f"at least {start} with probability {(moves >= start).mean():.2f} ({len(moves):,} pairs of re-draws, seeded; "
        f"the distribution: {', '.join(f'{k}: {(moves == k).mean():.2f}' for k in range(int(moves.max()) + 1))}). "
        + (
            f"So a difference of {start} words arises from the draw of the seeds alone in "
            f"{(moves >= start).mean():.0%} of re-draws: the data do not separate the learning start from the "
            "draw of the seeds. "
            if (moves >= start).mean() > 0.05
            else "So the two columns differ by more words than re-draws of the seeds move in 95% of cases. "
        )
        + "The columns also differ in the value states, the truth's schedule and the commit, which the data do not "
        "separate from the learning start. "
        + (
            f"{names}'s test episodes are the same numbers in both grids up to 30,000 updates (the "
            "learning start does not apply to them; only their value estimates, measured on other states, differ), "
            "so the start can move a word only through DDPG's, TD3's and AD3's runs."
            if identical
            else ""
        ),
        "",
    ]


def main(argv: Sequence[str] | None = None) -> int:
    results, out = verdicts.study_folders(__doc__, "cartpole", argv)
    table, columns, scores = budget_table(results)
    ranges = task_ranges(results)
    if not scores.empty:
        scores.to_csv(out / "cartpole_scores.csv", index=False)
    runs = {cut: int((scores["cut"] == cut).sum()) if not scores.empty else 0 for cut in CUTS}
    title = "CartPole: the paper's Fig. 4 and 7(a) claims by budget (3 seeds, [400, 300])"
    figure = budgets.words_figure(table, out, "cartpole_budgets.png", title, budgets.effects(table, columns))
    lines = [
        "# CartPole at Table 1's budget: Figs. 4 and 7(a) by budget",
        "",
        f"At [400, 300], 3 seeds; the cuts are {', '.join(f'{c:,} ({c / TRAIN_NUM[CARTPOLE]:.0%})' for c in CUTS)} "
        f"of Table 1's Train_num {TRAIN_NUM[CARTPOLE]:,}. "
        f"Finished runs read at each cut (of 15): {', '.join(f'{c:,}: {n}' for c, n in runs.items())}. The cartpole "
        "preset's runs learn once the 50,000-transition memory is full; the control column's runs learn from "
        "1,000 transitions, measure their value estimates on 2,000 states (these on 10,000) and their Monte-Carlo "
        "truth every 500 updates (these every 2,500), at another commit. The late jitter is a share of one return "
        "range in every column (CartPole's lowest to highest evaluation in both grids"
        + (f": {ranges[CARTPOLE][0]:,.1f} to {ranges[CARTPOLE][1]:,.1f}" if CARTPOLE in ranges else "")
        + ").",
        "",
        *markdown_table(table, list(table[0])),
        "",
        *verdicts.calibration_note(verdicts.seed_count(scores[scores["cut"] == CUTS[-1]]) if not scores.empty else 3),
        *moves_section(table, scores, results),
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
            frame,
            CARTPOLE,
            CUTS,
            out,
            "cartpole_curves.png",
            "CartPole (each seed thin, the mean over seeds bold), the cuts dotted",
        )
        made = [curves, *plots.learning_curves(frame, out), control_study.value_figure(frame, out)]
        lines += ["Learning curves and value estimates: " + ", ".join(f"`{f}`" for f in made if f) + ".", ""]
    (out / "budgets.md").write_text("\n".join(lines))
    print(f"wrote budgets.md in {out} ({len(scores)} run-cuts)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
