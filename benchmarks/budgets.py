"""Reading one grid's runs at several budgets: the words by budget, divergence counts, curves with the cuts marked.

Shared by the studies that cut long runs (:mod:`benchmarks.cartpole_study`, :mod:`benchmarks.arm6_study`), so
that their budget tables read the same way: a row per claim, a column per budget, each cell the word of
:mod:`benchmarks.verdicts` judged from the runs cut at that update (AUC up to the cut, final return at the cut).

**Divergence, one measure for every algorithm** (our choice, the paper gives none). Up to a cut, a run's *start*,
*best* and *final* are means of ``plots.LAST`` consecutive evaluations alike: the first ``LAST``, the best window of
``LAST`` consecutive ones, the last ``LAST``. Its *noise* is the standard deviation of one evaluation about the
curve's trend, from the run's own evaluation-to-evaluation jitter (successive differences, which a trend does not
inflate: 1.4826 x the median absolute difference / sqrt(2)). A run has *diverged by a cut* when its drop, best -
final, is

- beyond its noise: more than :func:`drop_threshold` noise deviations, the level a flat plateau of the run's own
  length and noise exceeds in :data:`FALSE_FLAG` of cases (a seeded simulation, :func:`plateau_drops`; the
  false-flag rate is measured again on fresh draws by :func:`plateau_false_flag_rate`), and
- a fall that matters: more than :data:`DIVERGENCE_DROP` of its climb, best - start. A run whose climb is not
  beyond its noise by the same threshold has never climbed, and cannot diverge by it.

The first condition alone bounds the flags of a run that holds a plateau; the second keeps a small, real dip of a
run that has long stopped climbing from being called a divergence. Both constants are ours.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from functools import cache
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from benchmarks import plots
from benchmarks.presets import LAST
from benchmarks.verdicts import markdown_table

#: the words' order and colours in the figure of words by budget (Okabe and Ito's colour-blind-safe palette)
WORDS = {
    "reproduced": "#009E73",
    "partly": "#56B4E9",
    "not established": "#DDDDDD",
    "not established at this budget": "#F0F0F0",
    "contradicted": "#E69F00",
    "pending": "white",
}
#: a difference and its interval in a claim's numbers: "X - Y +1.2 [-0.3, +2.4]" or "vs Y +1.2 [...]"
DIFFERENCE = re.compile(r"(?:- |vs )[\w()-]+ ([+-][\d.]+) \[")
#: any estimate with its interval
ESTIMATE = re.compile(r"([+-]?\d[\d.]*) \[[+-]?[\d.]+, [+-]?[\d.]+\]")
#: a run has diverged only when its final return is below its best by more than this share of its climb
DIVERGENCE_DROP = 0.25
#: the share of flat plateaus (the run's own length and noise) whose drop exceeds the noise threshold
FALSE_FLAG = 0.05
#: the simulation that sets the threshold: plateaus per length, and its seed (fresh draws check it)
PLATEAUS, PLATEAU_SEED = 50_000, 0


def cut_label(cut: int) -> str:
    return f"{cut // 1000}k"


def evaluation_noise(values: np.ndarray) -> float:
    """The standard deviation of a run's evaluations about their trend, from successive differences (robust: 1.4826
    x their median absolute value, over sqrt(2) for the difference of two draws)."""
    if values.size < 2:
        return 0.0
    return float(1.4826 * np.median(np.abs(np.diff(values))) / np.sqrt(2.0))


def window_means(values: np.ndarray, width: int = LAST) -> np.ndarray:
    """The means of every ``width`` consecutive values (along the last axis), in order; a shorter series gives the
    one mean of all its values."""
    width = min(width, values.shape[-1])
    sums = np.cumsum(values, axis=-1)
    sums = np.concatenate([np.zeros((*values.shape[:-1], 1)), sums], axis=-1)
    return (sums[..., width:] - sums[..., :-width]) / width


def _noise(values: np.ndarray) -> np.ndarray:
    """:func:`evaluation_noise` along the last axis of an array of series."""
    return 1.4826 * np.median(np.abs(np.diff(values, axis=-1)), axis=-1) / np.sqrt(2.0)


def plateau_drops(n: int, reps: int = PLATEAUS, seed: int = PLATEAU_SEED) -> np.ndarray:
    """Best - final in noise deviations (each series' own, estimated as a run's is) of ``reps`` flat plateaus of
    ``n`` evaluations with independent normal noise: what a run that neither climbs nor falls shows."""
    draws = np.random.default_rng(seed).standard_normal((reps, n))
    means = window_means(draws)
    return (means.max(axis=-1) - means[:, -1]) / np.maximum(_noise(draws), 1e-12)


@cache
def drop_threshold(n: int) -> float:
    """How many noise deviations a drop (best - final, both means of ``LAST`` evaluations) of a run with ``n``
    evaluations must exceed to be beyond its noise: the 1 - :data:`FALSE_FLAG` quantile of :func:`plateau_drops`
    (deterministic: a fixed seed)."""
    if n <= LAST:
        return float("inf")  # best and final are the same window
    return float(np.quantile(plateau_drops(n), 1.0 - FALSE_FLAG))


def plateau_false_flag_rate(n: int, reps: int = PLATEAUS, seed: int = PLATEAU_SEED + 1) -> tuple[float, float]:
    """The share of fresh flat plateaus of ``n`` evaluations (another seed than :func:`drop_threshold`'s) whose drop
    exceeds the threshold, and its Monte-Carlo standard error."""
    rate = float((plateau_drops(n, reps, seed) > drop_threshold(n)).mean())
    return rate, float(np.sqrt(rate * (1.0 - rate) / reps))


def run_divergence(returns: Sequence[float]) -> dict[str, float | bool]:
    """The divergence measure of one run's test returns up to a cut, in update order: ``start``, ``best``,
    ``final`` (means of ``LAST`` consecutive evaluations: the first, the best, the last), ``noise``, ``threshold``
    (:func:`drop_threshold`, in noise deviations), ``sds`` (best - final in noise deviations), ``drop`` (best -
    final as a share of the climb best - start; NaN when the climb is not beyond the noise) and ``diverged``."""
    values = np.asarray(returns, dtype=float)
    if values.size == 0:
        raise ValueError("a run with no evaluation up to the cut")
    means = window_means(values)
    start, best, final = float(means[0]), float(means.max()), float(means[-1])
    noise, threshold = evaluation_noise(values), drop_threshold(values.size)
    climb, fall = best - start, best - final
    sds = fall / noise if noise > 0 else (float("inf") if fall > 0 else 0.0)
    climbed = climb > 0 and climb > threshold * noise
    drop = fall / climb if climbed else float("nan")
    return {
        "start": start,
        "best": best,
        "final": final,
        "noise": noise,
        "threshold": threshold,
        "sds": sds,
        "drop": drop,
        "beyond_noise": bool(climbed and sds > threshold),
        "diverged": bool(climbed and sds > threshold and drop > DIVERGENCE_DROP),
    }


def reaches(run: pd.DataFrame, cut: int) -> bool:
    """Whether a run has an evaluation at the cut (the rule of every budget study: a run is read at a cut only if
    it was evaluated there)."""
    return bool((run["update"] == cut).any())


def _cell(measure: dict[str, float | bool]) -> str:
    if np.isnan(float(measure["drop"])):
        return "never climbed"
    return f"{float(measure['drop']):.0%}, {float(measure['sds']):.1f} SD"


def run_measures(frame: pd.DataFrame, task: str, cut: int, algorithm: str) -> list[dict[str, float | bool]]:
    """:func:`run_divergence` of every run of ``algorithm`` on ``task`` that reaches ``cut``, in seed order (each
    with its ``seed``)."""
    data = frame[(frame["task"] == task) & (frame["algorithm"] == algorithm)]
    measures = []
    for seed, run in data.groupby("seed"):
        run = run.sort_values("update")
        if reaches(run, cut):
            measure = run_divergence(run.loc[run["update"] <= cut, "eval_return_mean"].to_numpy())
            measures.append({**measure, "seed": float(seed)})
    return measures


def divergence_rows(frame: pd.DataFrame, task: str, cuts: Sequence[int], algorithms: Sequence[str]) -> list[dict]:
    """Per algorithm and cut: how many of its runs reaching the cut have diverged by it, and per run its drop (as
    a share of its climb, and in its noise deviations)."""
    rows = []
    for algorithm in algorithms:
        row = {"algorithm": plots.LABELS.get(algorithm, algorithm)}
        for cut in cuts:
            measures = run_measures(frame, task, cut, algorithm)
            if not measures:
                row[cut_label(cut)] = "no runs"
                continue
            drops = "; ".join(_cell(m) for m in measures)
            row[cut_label(cut)] = f"{sum(bool(m['diverged']) for m in measures)} of {len(measures)} ({drops})"
        rows.append(row)
    return rows


def divergence_counts(frame: pd.DataFrame, task: str, cut: int, algorithms: Sequence[str]) -> dict[str, int]:
    """At one cut, over every algorithm's runs: ``runs``, ``beyond_noise`` (a drop beyond the run's noise),
    ``quarter`` (a drop of more than :data:`DIVERGENCE_DROP` of the climb, the noise aside), ``diverged`` (both)."""
    measures = [m for a in algorithms for m in run_measures(frame, task, cut, a)]
    quarter = [float(m["drop"]) > DIVERGENCE_DROP for m in measures if not np.isnan(float(m["drop"]))]
    return {
        "runs": len(measures),
        "beyond_noise": sum(bool(m["beyond_noise"]) for m in measures),
        "quarter": sum(quarter),
        "diverged": sum(bool(m["diverged"]) for m in measures),
    }


def divergence_section(frame: pd.DataFrame, task: str, cuts: Sequence[int], algorithms: Sequence[str]) -> list[str]:
    """The Markdown section of the divergence counts by budget (:func:`divergence_rows`), with the noise threshold
    and its false-flag rate on simulated plateaus at each cut's number of evaluations."""
    lines = [
        "## Divergence by budget",
        "",
        f"Start, best and final are means of {LAST} consecutive evaluations alike (the first {LAST}, the best "
        f"{LAST} in a row, the last {LAST} up to the cut). A run has diverged by a cut when its drop, best - final, "
        "is beyond its own evaluation noise (more than the threshold below, in noise deviations estimated from the "
        f"run's evaluation-to-evaluation jitter) and more than {DIVERGENCE_DROP:.0%} of its climb, best - start. In "
        'brackets, per seed: the drop as a share of the climb and in noise deviations (SD), or "never climbed" '
        "(a climb not beyond the threshold) (`benchmarks.budgets`).",
        "",
    ]
    if frame.empty:
        return [*lines, "runs not finished", ""]
    rows = divergence_rows(frame, task, cuts, algorithms)
    lines += [*markdown_table(rows, list(rows[0])), ""]
    data = frame[frame["task"] == task]
    checks = []
    for cut in cuts:
        counts = data[data["update"] <= cut].groupby(["algorithm", "seed"]).size()
        if counts.empty:
            continue
        n = int(counts.max())
        rate, error = plateau_false_flag_rate(n)
        total = divergence_counts(frame, task, cut, algorithms)
        checks.append(
            f"{cut_label(cut)} ({n} evaluations): threshold {drop_threshold(n):.2f} SD, false flags on fresh "
            f"plateaus {rate:.1%} +/- {error:.1%}; {total['beyond_noise']} of {total['runs']} runs drop beyond "
            f"their noise, {total['quarter']} by more than {DIVERGENCE_DROP:.0%} of their climb, "
            f"{total['diverged']} both"
        )
    lines += [
        "The threshold is the drop that a flat plateau of the run's length with independent normal noise exceeds "
        f"in {FALSE_FLAG:.0%} of {PLATEAUS:,} seeded simulations (each plateau's noise estimated as a run's is); "
        "the false-flag rate is measured again on as many fresh plateaus. By cut: " + "; ".join(checks) + ".",
        "",
    ]
    return lines


def effect(numbers: str, most: int = 4) -> str:
    """The effect sizes of a claim's numbers, for the figure: the point estimates of its differences (at most
    ``most``), else the range of its estimates, else nothing."""
    differences = DIFFERENCE.findall(numbers)
    if differences:
        return ", ".join(differences[:most]) + (", ..." if len(differences) > most else "")
    estimates = [float(x) for x in ESTIMATE.findall(numbers)]
    if not estimates:
        return ""
    if "(below " not in numbers:  # one quantity first (a slope, a level), then others beside it
        return f"{estimates[0]:+.3g}"
    low, high = min(estimates), max(estimates)
    return f"{low:+.3g}" if low == high else f"{low:+.3g} to {high:+.3g}"


def effects(table: list[dict[str, str]], columns: dict[str, list[dict[str, str]]]) -> dict[tuple[int, str], str]:
    """:func:`effect` of every cell of a words-by-budget table, from the rows with numbers of each column."""
    return {
        (k, label): effect(rows[k].get("numbers", ""))
        for label, rows in columns.items()
        for k in range(min(len(rows), len(table)))
    }


def words_figure(
    table: list[dict[str, str]],
    out: Path,
    name: str,
    title: str,
    numbers: dict[tuple[int, str], str] | None = None,
) -> str | None:
    """The words by budget: a row per claim, a column per budget, coloured by word (:data:`WORDS`), each word with
    its effect sizes under it where ``numbers`` has them (:func:`effects`: the point differences of the claim's
    pairs, as the study's page gives them with their intervals)."""
    if not table:
        return None
    numbers = numbers or {}
    labels = [c for c in table[0] if c not in ("figure", "claim", "sections")]
    height = 0.62 if numbers else 0.42
    fig, ax = plt.subplots(figsize=(2.6 * len(labels) + 4.5, height * len(table) + 1.6))
    for i, row in enumerate(table):
        for j, label in enumerate(labels):
            word = row[label]
            base = word.replace(" (provisional)", "")
            ax.add_patch(plt.Rectangle((j, i), 1, 1, color=WORDS.get(base, "white"), ec="k", lw=0.5))
            extra = numbers.get((i, label), "")
            ax.text(j + 0.5, i + (0.38 if extra else 0.5), word, ha="center", va="center", fontsize=7)
            if extra:
                ax.text(j + 0.5, i + 0.72, extra, ha="center", va="center", fontsize=6.5, color="#222222")
    ax.set_xlim(0, len(labels))
    ax.set_ylim(len(table), 0)
    ax.set_xticks([j + 0.5 for j in range(len(labels))], labels, fontsize=8)
    names = [" ".join(str(r[k]) for k in ("figure", "claim", "sections") if r.get(k)) for r in table]
    ax.set_yticks([i + 0.5 for i in range(len(table))], names, fontsize=7)
    ax.xaxis.tick_top()
    note = (
        "\nunder each word: its point estimates (its pairs' differences, else a slope or level; intervals: the page)"
        if numbers
        else ""
    )
    ax.set_title(title + note, fontsize=9, pad=24)
    plots.save_figure(fig, out / name, bbox_inches="tight")  # the claims are longer than the figure is wide
    return name


def curves_figure(frame: pd.DataFrame, task: str, cuts: Sequence[int], out: Path, name: str, title: str) -> str | None:
    """The algorithms' test-return curves, one thin line per seed and the mean over seeds bold
    (:func:`benchmarks.plots.seed_lines`), with the cuts marked."""
    data = frame[frame["task"] == task]
    if data.empty:
        return None
    fig, ax = plt.subplots(figsize=(7.2, 4.2))
    for algorithm in [a for a in plots.ORDER if a in set(data["algorithm"])]:
        plots.seed_lines(ax, data, "eval_return_mean", algorithm)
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
