"""The words and intervals of the studies' verdicts (``arm_study``, ``control_study``).

A claim is split into parts, each a difference (or a level) with its 95% percentile interval of a bootstrap over
seeds (rliable's, as in the other studies). Words: "reproduced" when every part's interval lies on the claim's side
of 0, "contradicted" when one lies on the other side, "partly" when some parts are reproduced and none contradicted,
"not established" otherwise.

A word says on which side of 0 the intervals lie, not how large the gap is. With 3 seeds a side, the percentile
interval of a difference of means lies within [min(x) - max(y), max(x) - min(y)], the extremes of the resampled
means, and is usually narrower, so seeds that separate cleanly give a decided word however small the gap (the arm's
RobotArm2-v1 UAD3 - UDDPG: -0.3 [-0.6, -0.0] on returns near 76). Read the numbers beside each word.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks import plots
from benchmarks.presets import PAPER_ALGORITHMS


def values(scores: pd.DataFrame, algorithm: str, column: str) -> np.ndarray:
    """``column`` of ``algorithm``'s runs, one per seed, in seed order."""
    return scores[scores["algorithm"] == algorithm].sort_values("seed")[column].to_numpy(dtype=float)


def difference(scores: pd.DataFrame, x: str, y: str, column: str = "final_return") -> tuple[float, float, float]:
    """mean(x) - mean(y) of ``column`` with its 95% bootstrap interval (seeds resampled)."""
    a, b = values(scores, x, column), values(scores, y, column)
    return plots.pair_intervals(a[:, None], b[:, None], stats=["difference"])["difference"]


def mean_interval(data: np.ndarray) -> tuple[float, float, float]:
    """The mean of ``data`` (one value per seed) with its 95% bootstrap interval."""
    return plots.interval_estimates({"x": np.asarray(data, dtype=float)[:, None]}, func=np.mean)["x"]


def side(interval: tuple[float, float, float]) -> int:
    """+1 when the interval lies above 0, -1 below, 0 when it contains 0."""
    return 1 if interval[1] > 0 else -1 if interval[2] < 0 else 0


def word(sides: Sequence[int]) -> str:
    """The verdict of a claim from the sides of its parts (+1: the claim's side, -1: the other, 0: undecided)."""
    if any(s < 0 for s in sides):
        return "contradicted"
    if sides and all(s > 0 for s in sides):
        return "reproduced"
    return "partly" if any(s > 0 for s in sides) else "not established"


def fmt(interval: tuple[float, float, float], digits: int = 1) -> str:
    return f"{interval[0]:+.{digits}f} [{interval[1]:+.{digits}f}, {interval[2]:+.{digits}f}]"


def complete(scores: pd.DataFrame, algorithms: Sequence[str] = PAPER_ALGORITHMS) -> bool:
    """Whether every algorithm has at least two finished runs (the fewest a bootstrap interval needs)."""
    counts = scores.groupby("algorithm")["seed"].nunique()
    return all(counts.get(a, 0) >= 2 for a in algorithms)


def markdown_table(rows: list[dict[str, str]], columns: Sequence[str]) -> list[str]:
    return ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns),
            *("| " + " | ".join(row[c] for c in columns) + " |" for row in rows)]


RESULTS = Path(__file__).resolve().parent / "results"


def study_folders(description: str, preset: str, argv: Sequence[str] | None = None) -> tuple[Path, Path]:
    """A study's command line (``--results``, ``--out``): the folder holding the presets' results folders, and
    the study's output folder (default ``<results>/<preset>/figures``, created)."""
    parser = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", default=str(RESULTS), help="folder holding the presets' results folders")
    parser.add_argument("--out", default=None, help=f"default <results>/{preset}/figures")
    args = parser.parse_args(argv)
    results = Path(args.results)
    out = Path(args.out) if args.out else results / preset / "figures"
    out.mkdir(parents=True, exist_ok=True)
    return results, out
