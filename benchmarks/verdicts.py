"""The words and intervals of the studies' verdicts (``arm_study``, ``control_study``).

A claim is split into parts, each a difference (or a level) with its 95% percentile interval of a bootstrap over
seeds (rliable's stratified bootstrap, as in the other studies), computed here for every study (:func:`resampled`).
Where the resamples are few enough (3 seeds against 3: 27 x 27 = 729) every one is enumerated, so the interval is
exact and no rerun can move it; above :data:`EXACT_LIMIT` resamples, :data:`DRAWS` draws of a fixed seed, and the
ends carry their Monte-Carlo standard error (printed by :func:`fmt` as ``MC +/-``).

Words: "reproduced" when every part's interval lies on the claim's side
of 0, "contradicted" when one lies on the other side, "partly" when some parts are reproduced and none contradicted,
"not established" otherwise.

A word says on which side of 0 the intervals lie, not how large the gap is. With 3 seeds a side, the percentile
interval of a difference of means lies within [min(x) - max(y), max(x) - min(y)], the extremes of the resampled
means, and is usually narrower, so seeds that separate cleanly give a decided word however small the gap (the arm's
RobotArm2-v1 UAD3 - UDDPG: -0.3 [-0.6, -0.0] on returns near 76). Read the numbers beside each word.

A claim about a horizon the runs did not reach (the paper's "TD3 diverges", a statement about its 800,000 updates)
cannot be contradicted by a shorter run: its word is "not established at this budget" (:data:`NOT_AT_BUDGET`),
with what the runs do show beside it.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.presets import PAPER_ALGORITHMS

# ---------------------------------------------------------------------------------------------------------------
# Resampling: the stratified bootstrap of rliable (runs resampled with replacement within each task, each
# algorithm's runs independently), made exact where it can be. With n runs of a task there are n**n equally
# likely ordered resamples of that task's column; a statistic of several (runs, tasks) matrices has the product of
# those counts. Up to EXACT_LIMIT of them (3 seeds against 3 on one task: 27 x 27 = 729) every resample is
# enumerated, so the interval is the bootstrap's own and the same on every call: its ends are the 2.5% and 97.5%
# quantiles of the resampling distribution (inverse CDF), the values rliable's percentile interval (arch's
# ``np.percentile`` of drawn resamples, linear interpolation) tends to as its draws grow. Above EXACT_LIMIT,
# DRAWS resamples drawn from a generator of fixed seed, rliable's percentile of them, and the interval carries
# the Monte-Carlo standard error of its ends. 95%.
# ---------------------------------------------------------------------------------------------------------------

#: the most resamples enumerated one by one; a statistic with more is estimated from DRAWS seeded draws
EXACT_LIMIT = 500_000
#: draws of the bootstrap above EXACT_LIMIT (its ends' Monte-Carlo error is reported beside them)
DRAWS = 200_000
#: the seed of those draws
SEED = 0
#: the interval's coverage
SIZE = 0.95
_CHUNK = 50_000


class Interval(tuple):
    """``(point, low, high)``: a statistic and its percentile interval. ``exact``: every resample was enumerated;
    otherwise ``mc_error`` is the Monte-Carlo standard error of the ends (the larger of the two) and ``draws`` the
    number of seeded resamples. ``resamples`` counts what was evaluated."""

    exact: bool
    mc_error: float
    resamples: int

    def __new__(
        cls, point: float, low: float, high: float, exact: bool = True, mc_error: float = 0.0, resamples: int = 0
    ) -> Interval:
        interval = super().__new__(cls, (float(point), float(low), float(high)))
        interval.exact, interval.mc_error, interval.resamples = bool(exact), float(mc_error), int(resamples)
        return interval

    def __reduce__(self):  # tuple subclasses with attributes need this to pickle (multiprocessing, copies)
        return (Interval, (*self, self.exact, self.mc_error, self.resamples))


#: a statistic of resampled matrices: a list of arrays (batch, runs, tasks), one per input, to an array (batch,)
Statistic = Callable[[Sequence[np.ndarray]], np.ndarray]


def stat_mean(samples: Sequence[np.ndarray]) -> np.ndarray:
    """The mean over runs and tasks (rliable's ``aggregate_mean``) of the one input."""
    (x,) = samples
    return x.mean(axis=(1, 2))


def stat_iqm(samples: Sequence[np.ndarray]) -> np.ndarray:
    """The interquartile mean over runs and tasks (rliable's ``aggregate_iqm``: scipy's ``trim_mean`` with 25%
    cut from each end of the sorted scores) of the one input."""
    (x,) = samples
    flat = np.sort(x.reshape(len(x), -1), axis=1)
    cut = int(0.25 * flat.shape[1])
    return flat[:, cut : flat.shape[1] - cut].mean(axis=1)


def stat_difference(samples: Sequence[np.ndarray]) -> np.ndarray:
    """mean(X) - mean(Y) over runs and tasks."""
    x, y = samples
    return x.mean(axis=(1, 2)) - y.mean(axis=(1, 2))


def stat_p_improve(samples: Sequence[np.ndarray]) -> np.ndarray:
    """rliable's probability of improvement P(X > Y): per task, the share of pairs (run of X, run of Y) with
    X's score above Y's, ties counting one half (the Mann-Whitney U over runs_x * runs_y), averaged over tasks."""
    x, y = samples
    above = (x[:, :, None, :] > y[:, None, :, :]).mean(axis=(1, 2))
    ties = (x[:, :, None, :] == y[:, None, :, :]).mean(axis=(1, 2))
    return (above + 0.5 * ties).mean(axis=1)


STATISTICS: dict[str, Statistic] = {
    "mean": stat_mean,
    "iqm": stat_iqm,
    "difference": stat_difference,
    "p_improve": stat_p_improve,
}


def _matrix(data: np.ndarray) -> np.ndarray:
    data = np.asarray(data, dtype=float)
    if data.ndim == 1:
        data = data[:, None]
    if data.ndim != 2 or data.shape[0] < 1:
        raise ValueError(f"scores must be (runs,) or (runs, tasks), got shape {data.shape}")
    return data


def resample_count(samples: Sequence[np.ndarray]) -> int:
    """How many equally likely stratified resamples ``samples`` (``(runs, tasks)`` matrices) have: the product over
    inputs and tasks of runs**runs (an exact integer)."""
    count = 1
    for data in samples:
        runs, tasks = _matrix(data).shape
        count *= (runs**runs) ** tasks
    return count


def _exact_indices(shapes: Sequence[tuple[int, int]], start: int, stop: int) -> list[np.ndarray]:
    """Resamples ``start`` to ``stop`` of the enumeration of every resample: per input, run indices of shape
    (batch, runs, tasks). Resample k is k's mixed-radix digits, one digit (0..runs**runs - 1) per (input, task)
    stratum, each digit the base-``runs`` number of the stratum's ordered resample."""
    k = np.arange(start, stop, dtype=np.int64)
    out = []
    for runs, tasks in shapes:
        base = runs**runs
        indices = np.empty((len(k), runs, tasks), dtype=np.int64)
        for task in range(tasks):
            digit = k % base
            k = k // base
            for position in range(runs):
                indices[:, position, task] = digit % runs
                digit = digit // runs
        out.append(indices)
    return out


def _gather(data: np.ndarray, indices: np.ndarray) -> np.ndarray:
    return np.take_along_axis(data[None, :, :], indices, axis=1) if indices.size else data[None, :0, :]


def resampled(
    samples: Sequence[np.ndarray],
    statistic: str | Statistic,
    size: float = SIZE,
    exact_limit: int = EXACT_LIMIT,
    draws: int = DRAWS,
    seed: int = SEED,
) -> Interval:
    """``statistic`` of ``samples`` (``(runs,)`` or ``(runs, tasks)`` arrays, each resampled independently, runs
    within each task) with its percentile interval over every resample when there are at most ``exact_limit`` of
    them, else over ``draws`` resamples of a generator seeded with ``seed``. See :class:`Interval`."""
    data = [_matrix(d) for d in samples]
    if not all(np.isfinite(d).all() for d in data):  # a missing score (NaN) leaves the statistic undefined
        return Interval(np.nan, np.nan, np.nan)
    func = STATISTICS[statistic] if isinstance(statistic, str) else statistic
    point = float(func([d[None] for d in data])[0])
    shapes = [d.shape for d in data]
    total = resample_count(data)
    exact = total <= exact_limit
    n = total if exact else int(draws)
    rng = np.random.default_rng(seed)
    values = np.empty(n)
    for start in range(0, n, _CHUNK):
        stop = min(n, start + _CHUNK)
        if exact:
            indices = _exact_indices(shapes, start, stop)
        else:
            indices = [rng.integers(0, runs, size=(stop - start, runs, tasks)) for runs, tasks in shapes]
        values[start:stop] = func([_gather(d, i) for d, i in zip(data, indices, strict=True)])
    tail = 100 * (1 - size) / 2
    # exact: the quantiles of the resampling distribution itself (its inverse CDF over equally likely resamples),
    # what rliable's percentile of drawn resamples (linear interpolation) converges to as the draws grow
    low, high = np.percentile(values, [tail, 100 - tail], method="inverted_cdf" if exact else "linear")
    error = 0.0
    if not exact:
        error = max(_quantile_error(values, tail / 100), _quantile_error(values, 1 - tail / 100))
    return Interval(point, low, high, exact=exact, mc_error=error, resamples=n)


def _quantile_error(values: np.ndarray, q: float) -> float:
    """Monte-Carlo standard error of the q-quantile of ``values`` (i.i.d. draws): the distribution-free 95%
    interval of that quantile, between the order statistics n q -/+ 1.96 sqrt(n q (1 - q)), over 2 x 1.96."""
    n = len(values)
    half = 1.96 * np.sqrt(n * q * (1 - q))
    ordered = np.sort(values)
    lo = ordered[max(0, int(np.floor(n * q - half)))]
    hi = ordered[min(n - 1, int(np.ceil(n * q + half)))]
    return float((hi - lo) / (2 * 1.96))


#: the word of a claim about a horizon longer than the runs (it cannot be decided from them)
NOT_AT_BUDGET = "not established at this budget"


def at_budget(verdict: str, budget: int, horizon: int) -> str:
    """The word of a claim about what happens by ``horizon`` updates (a divergence, say), judged on runs of
    ``budget`` updates: below the horizon the runs can show it ("reproduced") but not its absence, so any other word
    becomes :data:`NOT_AT_BUDGET`."""
    if budget < horizon and verdict != "reproduced":
        return NOT_AT_BUDGET
    return verdict


def values(scores: pd.DataFrame, algorithm: str, column: str) -> np.ndarray:
    """``column`` of ``algorithm``'s runs, one per seed, in seed order."""
    return scores[scores["algorithm"] == algorithm].sort_values("seed")[column].to_numpy(dtype=float)


def difference(scores: pd.DataFrame, x: str, y: str, column: str = "final_return") -> Interval:
    """mean(x) - mean(y) of ``column`` with its 95% interval (seeds of each resampled; exact for 3 against 3)."""
    return resampled([values(scores, x, column), values(scores, y, column)], "difference")


def mean_interval(data: np.ndarray) -> Interval:
    """The mean of ``data`` (one value per seed) with its 95% interval (exact: n**n resamples)."""
    return resampled([np.asarray(data, dtype=float)], "mean")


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
    """``+point [+low, +high]``, with ``MC +/-e`` after it when the ends come from seeded draws, not from every
    resample."""
    text = f"{interval[0]:+.{digits}f} [{interval[1]:+.{digits}f}, {interval[2]:+.{digits}f}]"
    if isinstance(interval, Interval) and not interval.exact:
        text += f" (MC +/-{interval.mc_error:.{digits + 1}f})"
    return text


def complete(scores: pd.DataFrame, algorithms: Sequence[str] = PAPER_ALGORITHMS) -> bool:
    """Whether every algorithm has at least two finished runs (the fewest a bootstrap interval needs)."""
    counts = scores.groupby("algorithm")["seed"].nunique()
    return all(counts.get(a, 0) >= 2 for a in algorithms)


def markdown_table(rows: list[dict[str, str]], columns: Sequence[str]) -> list[str]:
    return [
        "| " + " | ".join(columns) + " |",
        "|" + "---|" * len(columns),
        *("| " + " | ".join(row[c] for c in columns) + " |" for row in rows),
    ]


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
