"""Reading one grid's runs at several budgets: the words by budget, divergence counts, curves with the cuts marked.

Shared by the studies that cut long runs (:mod:`benchmarks.cartpole_study`, :mod:`benchmarks.arm6_study`), so
that their budget tables read the same way: a row per claim, a column per budget, each cell the word of
:mod:`benchmarks.verdicts` judged from the runs cut at that update (AUC up to the cut, final return at the cut).

**Divergence, one measure for every algorithm** (our choice, the paper gives none): a run has *diverged by a
cut* when its final return at the cut (the mean of its last ``plots.LAST`` evaluations up to it) lies below its
best evaluation up to the cut by more than :data:`DIVERGENCE_DROP` of its climb, the best minus its start (the
mean of its first ``plots.LAST`` evaluations). A run whose climb is within the noise of its evaluations (at most
:data:`CLIMB_NOISE` times their standard deviation, estimated from successive differences, which a trend does not
inflate: 1.4826 x the median absolute difference / sqrt(2)) has never climbed, and cannot diverge by it. The
constants are ours: a quarter of the climb is far above the evaluation noise of a run that holds a plateau, and
well below a fall back to where the run began; five noise deviations are more than the best of a few hundred
evaluations of a flat run rises above its start.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from benchmarks import plots
from benchmarks.verdicts import markdown_table

#: the words' order and colours in the figure of words by budget
WORDS = {
    "reproduced": "tab:green",
    "partly": "yellowgreen",
    "not established": "lightgray",
    "not established at this budget": "gainsboro",
    "contradicted": "tab:red",
    "pending": "white",
}
#: a run has diverged when its final return is below its best evaluation by more than this share of its climb
DIVERGENCE_DROP = 0.25
#: a climb of at most this many noise standard deviations of the evaluations is no climb
CLIMB_NOISE = 5.0


def cut_label(cut: int) -> str:
    return f"{cut // 1000}k"


def evaluation_noise(values: np.ndarray) -> float:
    """The standard deviation of a run's evaluations about their trend, from successive differences (robust: 1.4826
    x their median absolute value, over sqrt(2) for the difference of two draws)."""
    if values.size < 2:
        return 0.0
    return float(1.4826 * np.median(np.abs(np.diff(values))) / np.sqrt(2.0))


def run_divergence(returns: Sequence[float]) -> dict[str, float | bool]:
    """The divergence measure of one run's test returns up to a cut, in update order: ``start``, ``best``,
    ``final``, ``noise``, ``drop`` (best - final, as a share of the climb best - start; NaN when it never climbed)
    and ``diverged``."""
    values = np.asarray(returns, dtype=float)
    if values.size == 0:
        raise ValueError("a run with no evaluation up to the cut")
    start, best = float(values[: plots.LAST].mean()), float(values.max())
    final, noise = float(values[-plots.LAST :].mean()), evaluation_noise(values)
    climb = best - start
    drop = (best - final) / climb if climb > CLIMB_NOISE * noise and climb > 0 else float("nan")
    return {
        "start": start,
        "best": best,
        "final": final,
        "noise": noise,
        "drop": drop,
        "diverged": bool(drop > DIVERGENCE_DROP),
    }


def reaches(run: pd.DataFrame, cut: int) -> bool:
    """Whether a run has an evaluation at the cut (the rule of every budget study: a run is read at a cut only if
    it was evaluated there)."""
    return bool((run["update"] == cut).any())


def divergence_rows(frame: pd.DataFrame, task: str, cuts: Sequence[int], algorithms: Sequence[str]) -> list[dict]:
    """Per algorithm and cut: how many of its runs reaching the cut have diverged by it, and their drops."""
    data = frame[frame["task"] == task]
    rows = []
    for algorithm in algorithms:
        row = {"algorithm": plots.LABELS.get(algorithm, algorithm)}
        runs = data[data["algorithm"] == algorithm]
        for cut in cuts:
            measures = []
            for _, run in runs.groupby("seed"):
                run = run.sort_values("update")
                if not reaches(run, cut):
                    continue
                measures.append(run_divergence(run.loc[run["update"] <= cut, "eval_return_mean"].to_numpy()))
            if not measures:
                row[cut_label(cut)] = "no runs"
                continue
            drops = ", ".join("never climbed" if np.isnan(m["drop"]) else f"{m['drop']:.0%}" for m in measures)
            row[cut_label(cut)] = f"{sum(m['diverged'] for m in measures)} of {len(measures)} ({drops})"
        rows.append(row)
    return rows


def divergence_section(frame: pd.DataFrame, task: str, cuts: Sequence[int], algorithms: Sequence[str]) -> list[str]:
    """The Markdown section of the divergence counts by budget (:func:`divergence_rows`)."""
    lines = [
        "## Divergence by budget",
        "",
        f"Runs whose final return at the cut is more than {DIVERGENCE_DROP:.0%} of their climb (best evaluation "
        f"minus the mean of the first {plots.LAST}) below their best evaluation up to the cut; in brackets each run's "
        f'drop as a share of its climb, or "never climbed" (a climb within {CLIMB_NOISE:g} noise deviations of '
        "its evaluations) (`benchmarks.budgets`).",
        "",
    ]
    if frame.empty:
        return [*lines, "runs not finished", ""]
    rows = divergence_rows(frame, task, cuts, algorithms)
    return [*lines, *markdown_table(rows, list(rows[0])), ""]


def words_figure(table: list[dict[str, str]], out: Path, name: str, title: str) -> str | None:
    """The words by budget: a row per claim, a column per budget, coloured by word."""
    if not table:
        return None
    labels = [c for c in table[0] if c not in ("figure", "claim", "sections")]
    fig, ax = plt.subplots(figsize=(2.2 * len(labels) + 4.5, 0.42 * len(table) + 1.4))
    for i, row in enumerate(table):
        for j, label in enumerate(labels):
            word = row[label]
            base = word.replace(" (provisional)", "")
            ax.add_patch(plt.Rectangle((j, i), 1, 1, color=WORDS.get(base, "white"), ec="k", lw=0.5))
            ax.text(j + 0.5, i + 0.5, word, ha="center", va="center", fontsize=7)
    ax.set_xlim(0, len(labels))
    ax.set_ylim(len(table), 0)
    ax.set_xticks([j + 0.5 for j in range(len(labels))], labels, fontsize=8)
    names = [" ".join(str(r[k]) for k in ("figure", "claim", "sections") if r.get(k)) for r in table]
    ax.set_yticks([i + 0.5 for i in range(len(table))], names, fontsize=7)
    ax.xaxis.tick_top()
    ax.set_title(title, fontsize=9, pad=24)
    plots.save_figure(fig, out / name, bbox_inches="tight")  # the claims are longer than the figure is wide
    return name


def curves_figure(frame: pd.DataFrame, task: str, cuts: Sequence[int], out: Path, name: str, title: str) -> str | None:
    """The algorithms' mean test-return curves over seeds (+/- 1 std) with the cuts marked."""
    data = frame[frame["task"] == task]
    if data.empty:
        return None
    fig, ax = plt.subplots(figsize=(7.2, 4.2))
    for algorithm in [a for a in plots.ORDER if a in set(data["algorithm"])]:
        plots.band(ax, data, "eval_return_mean", algorithm)
    for cut in cuts:
        ax.axvline(cut / plots.PERIOD, color="k", ls=":", lw=1.0)
        ax.text(cut / plots.PERIOD, 1.0, f" {cut_label(cut)}", transform=ax.get_xaxis_transform(), fontsize=8)
    ax.set_xlabel(f"update periods ({plots.PERIOD} updates)")
    ax.set_ylabel("mean test return")
    ax.set_title(title, fontsize=9, pad=14)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    plots.save_figure(fig, out / name)
    return name
