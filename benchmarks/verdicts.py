"""The words and intervals of the studies' verdicts, from procedures that keep their stated level at our seed counts.

A claim is split into parts, each a difference or a level with its 95% interval, and a part lies on a side of 0 when
its interval does. The procedures (chosen because they hold their level at 3, 5 and 10 seeds a side, as simulated by
:func:`calibration` and ``tests/test_calibration.py``):

- **a difference of means on one task** (final return, AUC, bias, a slope): Welch's t interval, the
  Welch-Satterthwaite degrees of freedom (:func:`welch`);
- **a level on one task** (AD3's return above 0, a slope below 0): Student's t interval, n - 1 degrees of freedom
  (:func:`student`);
- **P(X > Y) on one task**: the Mann-Whitney share of pairs (ties count one half) and its exact two-sided
  permutation p-value over every split of the pooled runs into the two arms' sizes (:func:`p_improve`); it
  separates from 0.5 only when p <= 0.05. At 3 runs against 3 the smallest p is 2 / 20 = 0.1, so it never does;
- **an aggregate across tasks, the tasks as units** (:func:`flip_interval`): per task the difference d_t between the
  two arms, a weighted statistic of the d_t (the weighted mean, or the weighted interquartile mean), and the
  sign-flip randomisation test enumerating all 2^T sign patterns: exact when each task's runs are exchangeable
  between the two arms (equal run counts). The 95% interval is the test's inversion: the shifts delta at which the
  flip test of d_t - delta is not rejected at 5% (ends by bisection). With fewer than 6 tasks no pattern is rare
  enough (2 / 2^5 > 0.05) and the interval is unbounded.

**Why these.** The percentile bootstrap over seeds that these pages used before (every resample enumerated at 3
seeds a side) separates two identical algorithms in 18.7% of simulated cases at 3 seeds (20,000 replications,
normal, lognormal and bimodal data alike), about 11% at 5 and 9% at 10, because a bootstrap of n runs
underestimates the spread by a factor (n - 1) / n; its level interval at 3 seeds is the seeds' range and misses the
true mean about a quarter of the time. Welch's t, the permutation test and the sign-flip test hold their level at
those seed counts on normal, heavy-tailed and two-outcome data (the rates :func:`calibration` prints beside each
study's words) at the price of power: a one-SD difference on one task is detected about 12% of the time at 3 seeds
a side. Student's t holds it on symmetric data; on skewed data (lognormal) it misses the mean about 16% of the time
at 3, 5 and 10 seeds, and on two-outcome data at 3 seeds about 13% (no interval from 3 runs can cover the mean of
every distribution): the pages say so beside the level words.

**No spread, no interval.** When every run of both arms (of the one arm, for a level) has the same value (say all
at Acrobot's -500), the standard error is 0 and the t interval is undefined: its ends are NaN and the part is "not
established" (the spread is unknown), never a separation of zero width.

**No draws.** Every procedure here is a closed form or a full enumeration: the same input gives the same interval on
every call, so no rerun of the analysis can change a word.

**Equivalence** ("does as well", "no better than") is claimed only by TOST (:func:`equivalent`,
:func:`aggregate_equivalent`): the 90% interval lies inside +/- a margin written down before the data. Without
such a margin the word is "not established", with the interval and what it still allows.

Words: "reproduced" when every part's interval lies on the claim's side of 0, "contradicted" when one lies on the
other side, "partly" when some parts are reproduced and none contradicted, "not established" otherwise. A word says
on which side of 0 the intervals lie, not how large the gap is: read the numbers beside it.

A claim about a horizon the runs did not reach (the paper's "TD3 diverges", a statement about its 800,000 updates)
cannot be contradicted by a shorter run: its word is "not established at this budget" (:data:`NOT_AT_BUDGET`), with
what the runs do show beside it.
"""

from __future__ import annotations

import argparse
import itertools
import math
import re
from collections.abc import Callable, Sequence
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from benchmarks.presets import PAPER_ALGORITHMS

#: the intervals' coverage
SIZE = 0.95
#: the level of an equivalence test's interval: TOST at 5% on each side
EQUIVALENCE_SIZE = 0.90
#: the most sign patterns (2^T) or label splits the exact tests enumerate
ENUMERATION_LIMIT = 2_000_000
#: the seed of the calibration simulation (:func:`calibration`), and its replications
SEED = 0
REPLICATIONS = 20_000
#: the percentile bootstrap's measured false-separation rate at 3 seeds a side (20,000 replications): why it went
BOOTSTRAP_RATE_3_SEEDS = 0.187


class Interval(tuple):
    """``(point, low, high)``: a statistic and its interval. ``method`` names the procedure; ``center`` is the value
    the part is judged against (0 for a difference or a level, 0.5 for P(X > Y)); ``p_value`` the exact test's
    p-value where the part is decided by a test rather than by the ends (P(X > Y) on one task: its ends are NaN)."""

    method: str
    center: float
    p_value: float

    def __new__(
        cls,
        point: float,
        low: float,
        high: float,
        method: str = "",
        center: float = 0.0,
        p_value: float = math.nan,
    ) -> Interval:
        interval = super().__new__(cls, (float(point), float(low), float(high)))
        interval.method, interval.center, interval.p_value = str(method), float(center), float(p_value)
        return interval

    def __reduce__(self):  # tuple subclasses with attributes need this to pickle (multiprocessing, copies)
        return (Interval, (*self, self.method, self.center, self.p_value))

    @property
    def defined(self) -> bool:
        """Whether both ends are numbers (not NaN: no spread, or too few runs)."""
        return not (math.isnan(self[1]) or math.isnan(self[2]))


# ---------------------------------------------------------------------------------------------------------------
# One task: Welch, Student, the permutation test of P(X > Y). Each works on arrays whose last axis is the runs, so
# that the calibration simulation runs the very code the studies do.
# ---------------------------------------------------------------------------------------------------------------


def _no_spread(variance: np.ndarray, level: np.ndarray) -> np.ndarray:
    """Where a (sum of) variance(s) is 0 up to rounding: every run the same value."""
    return variance <= (1e-12 * np.maximum(1.0, np.abs(level))) ** 2


def welch_arrays(x: np.ndarray, y: np.ndarray, size: float = SIZE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """mean(x) - mean(y) over the last axis with Welch's t interval (Welch-Satterthwaite degrees of freedom);
    NaN ends where the standard error is 0 or an arm has fewer than 2 runs."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    nx, ny = x.shape[-1], y.shape[-1]
    point = x.mean(axis=-1) - y.mean(axis=-1)
    if nx < 2 or ny < 2:
        nan = np.full(np.shape(point), np.nan)
        return point, nan, nan.copy()
    vx, vy = x.var(axis=-1, ddof=1) / nx, y.var(axis=-1, ddof=1) / ny
    se2 = vx + vy
    with np.errstate(divide="ignore", invalid="ignore"):
        df = se2**2 / (vx**2 / (nx - 1) + vy**2 / (ny - 1))
        half = stats.t.ppf(1 - (1 - size) / 2, df) * np.sqrt(se2)
    scale = np.maximum(np.abs(x).max(axis=-1), np.abs(y).max(axis=-1))
    half = np.where(_no_spread(se2, scale), np.nan, half)
    return point, point - half, point + half


def student_arrays(x: np.ndarray, size: float = SIZE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """mean(x) over the last axis with Student's t interval (n - 1 degrees of freedom); NaN ends where every run
    has the same value or there are fewer than 2 runs."""
    x = np.asarray(x, dtype=float)
    n = x.shape[-1]
    point = x.mean(axis=-1)
    if n < 2:
        nan = np.full(np.shape(point), np.nan)
        return point, nan, nan.copy()
    se2 = x.var(axis=-1, ddof=1) / n
    half = stats.t.ppf(1 - (1 - size) / 2, n - 1) * np.sqrt(se2)
    half = np.where(_no_spread(se2, np.abs(x).max(axis=-1)), np.nan, half)
    return point, point - half, point + half


def share_above(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) over the last axis: the share of pairs (run of x, run of y) with x above y, ties one half (the
    Mann-Whitney U over n_x n_y; rliable's probability of improvement on one task)."""
    x, y = np.asarray(x, dtype=float)[..., :, None], np.asarray(y, dtype=float)[..., None, :]
    return ((x > y) + 0.5 * (x == y)).mean(axis=(-2, -1))


@lru_cache(maxsize=8)
def _splits(n: int, k: int) -> np.ndarray:
    """Every way to choose the k runs of the first arm among n pooled runs: (C(n, k), k) indices."""
    if math.comb(n, k) > ENUMERATION_LIMIT:
        raise ValueError(f"C({n}, {k}) label splits are more than {ENUMERATION_LIMIT:,}")
    return np.array(list(itertools.combinations(range(n), k)), dtype=np.int16).reshape(-1, k)


def permutation_pvalues(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The exact two-sided permutation p-value of P(X > Y) = 0.5 over the last axis: the share of the
    C(n_x + n_y, n_x) label splits whose |P - 0.5| is at least the observed one. P is computed from midranks (the
    same as :func:`share_above`), so the splits' distribution depends on the ties alone and is computed once per
    pattern of ties."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    nx, ny = x.shape[-1], y.shape[-1]
    pooled = np.concatenate([x, y], axis=-1)
    batch = pooled.reshape(-1, nx + ny)
    ranks = stats.rankdata(batch, axis=-1)
    offset, pairs = nx * (nx + 1) / 2, nx * ny
    observed = np.abs((ranks[:, :nx].sum(axis=-1) - offset) / pairs - 0.5)
    # the splits' distribution depends on the multiset of midranks only: one per pattern of ties
    patterns, inverse = np.unique(np.sort(ranks, axis=-1), axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    splits = _splits(nx + ny, nx)
    p = np.empty(len(batch))
    for k, pattern in enumerate(patterns):
        null = np.sort(np.abs((pattern[splits].sum(axis=1) - offset) / pairs - 0.5))
        chosen = inverse == k
        # |P - 0.5| is a multiple of 1 / (2 pairs): a tolerance far below that step makes the ties exact
        below = np.searchsorted(null, observed[chosen] - 0.25 / pairs, side="left")
        p[chosen] = (len(null) - below) / len(null)
    return p.reshape(pooled.shape[:-1])


def welch(x: np.ndarray, y: np.ndarray, size: float = SIZE) -> Interval:
    """mean(x) - mean(y) with Welch's t interval (:func:`welch_arrays`); NaN throughout if a score is missing."""
    x, y = np.asarray(x, dtype=float).ravel(), np.asarray(y, dtype=float).ravel()
    if not (np.isfinite(x).all() and np.isfinite(y).all()):
        return Interval(np.nan, np.nan, np.nan, "Welch")
    return Interval(*(float(v) for v in welch_arrays(x, y, size)), method="Welch")


def student(x: np.ndarray, size: float = SIZE) -> Interval:
    """mean(x) with Student's t interval (:func:`student_arrays`); NaN throughout if a score is missing."""
    x = np.asarray(x, dtype=float).ravel()
    if not np.isfinite(x).all():
        return Interval(np.nan, np.nan, np.nan, "Student")
    return Interval(*(float(v) for v in student_arrays(x, size)), method="Student")


def p_improve(x: np.ndarray, y: np.ndarray) -> Interval:
    """P(X > Y) on one task with its exact permutation p-value (:func:`permutation_pvalues`); the ends are NaN:
    the part is decided by the test (p <= 0.05), see :func:`side`."""
    x, y = np.asarray(x, dtype=float).ravel(), np.asarray(y, dtype=float).ravel()
    if not (np.isfinite(x).all() and np.isfinite(y).all()) or x.size < 1 or y.size < 1:
        return Interval(np.nan, np.nan, np.nan, "permutation", center=0.5)
    point = float(share_above(x, y))
    return Interval(point, np.nan, np.nan, "permutation", center=0.5, p_value=float(permutation_pvalues(x, y)))


def equivalent(x: np.ndarray, y: np.ndarray, margin: float, size: float = EQUIVALENCE_SIZE) -> tuple[bool, Interval]:
    """TOST on one task: whether the 90% Welch interval of mean(x) - mean(y) lies inside (-margin, margin), a margin
    written down before the data; with the interval. An undefined interval (no spread) is not equivalence."""
    interval = welch(x, y, size)
    return bool(interval.defined and -margin < interval[1] and interval[2] < margin), interval


# ---------------------------------------------------------------------------------------------------------------
# Across tasks, the tasks as units: the sign-flip randomisation test over every one of the 2^T sign patterns, and its
# inversion. Weights: each env family the same, split equally among its tasks (:func:`family_weights`).
# ---------------------------------------------------------------------------------------------------------------


def family(task: str) -> str:
    """A task's env family: its name without namespace, version and numbers ("AD3/RobotArm5-v1" -> "RobotArm")."""
    name = task.split("/")[-1]
    name = re.sub(r"-v\d+$", "", name)
    return re.sub(r"\d+", "", name)


def family_weights(tasks: Sequence[str]) -> np.ndarray:
    """Each family of ``tasks`` weighs the same, its weight split equally among its tasks; summing to 1 (the six
    RobotArm tasks share one family's weight, beside Maze1, CartPole, Pendulum, MountainCar and Acrobot each one)."""
    families = [family(t) for t in tasks]
    count = {f: families.count(f) for f in families}
    return np.array([1.0 / (len(count) * count[f]) for f in families])


@lru_cache(maxsize=8)
def _sign_patterns(tasks: int) -> np.ndarray:
    """Every sign pattern over ``tasks`` tasks, (2^T, T), the first all +1 (the observed one)."""
    if 2**tasks > ENUMERATION_LIMIT:
        raise ValueError(f"2^{tasks} sign patterns are more than {ENUMERATION_LIMIT:,}")
    return np.array(list(itertools.product((1.0, -1.0), repeat=tasks))).reshape(-1, tasks)


def weighted_iqm(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The weighted interquartile mean over the last axis: the values sorted, each holding its share of the total
    weight, the mean of the middle half of that mass (a value straddling the 25% or 75% point counts with the part
    inside). With equal weights and a multiple of 4 values, rliable's IQM."""
    values = np.asarray(values, dtype=float)
    w = np.asarray(weights, dtype=float) / np.sum(weights)
    order = np.argsort(values, axis=-1, kind="stable")
    sorted_values = np.take_along_axis(values, order, axis=-1)
    mass = np.broadcast_to(w, values.shape)
    sorted_mass = np.take_along_axis(mass, order, axis=-1)
    after = np.cumsum(sorted_mass, axis=-1)
    inside = np.clip(np.minimum(after, 0.75) - np.maximum(after - sorted_mass, 0.25), 0.0, None)
    return (inside * sorted_values).sum(axis=-1) / 0.5


def _flipped_statistics(e: np.ndarray, weights: np.ndarray, statistic: str) -> np.ndarray:
    """The weighted statistic of s * e for every sign pattern s: e (..., T) -> (..., 2^T), the first the observed.

    The weighted IQM without a sort per pattern: with the tasks ordered by |e|, the flipped values that are negative
    come first (in decreasing |e|), then the positive ones (in increasing |e|), so each value's place in the weight
    mass is a cumulative sum."""
    e = np.asarray(e, dtype=float)
    w = np.asarray(weights, dtype=float) / np.sum(weights)
    signs = _sign_patterns(e.shape[-1])
    if statistic == "mean":
        return (e * w) @ signs.T
    if statistic != "iqm":
        raise ValueError(f"unknown statistic {statistic!r}")
    batch = e.reshape(-1, e.shape[-1])
    order = np.argsort(np.abs(batch), axis=-1, kind="stable")
    size = np.take_along_axis(np.abs(batch), order, axis=-1)[:, None, :]  # (B, 1, T), increasing
    mass = w[order][:, None, :]
    own = np.where(np.take_along_axis(batch, order, axis=-1) < 0, -1.0, 1.0)[:, None, :]
    sign = own * signs[:, order].transpose(1, 0, 2)  # (B, 2^T, T): the sign of each flipped value
    # the mass before each value: the negative values of larger |e|, or all the negative ones and the positive ones
    # of smaller |e| (the cumulative mass of every task before it, less the negative ones among them)
    below = np.cumsum((sign < 0) * mass, axis=-1)
    exclusive = np.cumsum(mass, axis=-1) - mass
    before = below[..., -1:] - below + (sign > 0) * exclusive
    inside = np.clip(np.minimum(before + mass, 0.75) - np.maximum(before, 0.25), 0.0, None)
    return ((inside * sign * size).sum(axis=-1) / 0.5).reshape(*e.shape[:-1], len(signs))


def weighted_statistic(values: np.ndarray, weights: np.ndarray, statistic: str) -> np.ndarray:
    """``"mean"``: the weighted mean over the last axis; ``"iqm"``: :func:`weighted_iqm`."""
    if statistic == "mean":
        w = np.asarray(weights, dtype=float) / np.sum(weights)
        return np.asarray(values, dtype=float) @ w
    if statistic == "iqm":
        return weighted_iqm(values, weights)
    raise ValueError(f"unknown statistic {statistic!r}")


def flip_pvalues(d: np.ndarray, weights: np.ndarray, statistic: str = "mean", delta: float = 0.0) -> np.ndarray:
    """The exact two-sided sign-flip p-value of "the weighted ``statistic`` of d_t is ``delta``" over the last axis
    (the tasks): the share of the 2^T sign patterns s whose |statistic(s (d - delta))| is at least the observed."""
    e = np.asarray(d, dtype=float) - delta
    flipped = np.abs(_flipped_statistics(e, weights, statistic))
    observed = flipped[..., :1]
    tolerance = 1e-9 * np.maximum(np.abs(e).max(axis=-1, keepdims=True), 1e-300)
    return (flipped >= observed - tolerance).mean(axis=-1)


def flip_interval(
    d: np.ndarray, weights: np.ndarray, statistic: str = "mean", size: float = SIZE, tolerance: float = 1e-6
) -> Interval:
    """The weighted ``statistic`` (``"mean"`` or ``"iqm"``) of the per-task differences ``d`` with its interval: the
    shifts delta whose flip test (:func:`flip_pvalues`) is not rejected at 1 - ``size``, each end found by bisection
    to ``tolerance`` times the spread of ``d``. Unbounded (+/-inf) where no sign pattern is rare enough (fewer than
    6 tasks at 95%)."""
    d = np.asarray(d, dtype=float).ravel()
    weights = np.asarray(weights, dtype=float).ravel()
    if d.size == 0 or not np.isfinite(d).all():
        return Interval(np.nan, np.nan, np.nan, "sign-flip")
    alpha = 1 - size
    point = float(weighted_statistic(d, weights, statistic))
    spread = float(d.max() - d.min())
    step = max(spread, abs(point), 1e-12)

    def accepted(delta: float) -> bool:
        return float(flip_pvalues(d, weights, statistic, delta)) > alpha

    ends = []
    for direction in (-1.0, 1.0):
        inner, outer = point, point + direction * (spread + step)
        if accepted(outer):  # every task on one side of delta is still not rare enough
            ends.append(direction * math.inf)
            continue
        while abs(outer - inner) > tolerance * step:
            middle = (inner + outer) / 2
            inner, outer = (middle, outer) if accepted(middle) else (inner, middle)
        ends.append((inner + outer) / 2)
    return Interval(point, ends[0], ends[1], "sign-flip")


def aggregate_difference(x: np.ndarray, y: np.ndarray, weights: np.ndarray, statistic: str = "mean") -> Interval:
    """For (runs, tasks) scores of two arms (the same runs per task on both sides): per task the difference of
    the means, d_t, and the weighted ``statistic`` of the d_t with its flip-test interval (:func:`flip_interval`)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    return flip_interval(x.mean(axis=0) - y.mean(axis=0), weights, statistic)


def aggregate_p_improve(x: np.ndarray, y: np.ndarray, weights: np.ndarray) -> Interval:
    """For (runs, tasks) scores of two arms: the weighted mean over tasks of per-task P(X > Y), with the interval
    of the flip test of P_t - 0.5 - delta (its center 0.5)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    shares = share_above(x.T, y.T)
    point, low, high = flip_interval(shares - 0.5, weights, "mean")
    return Interval(point + 0.5, low + 0.5, high + 0.5, "sign-flip", center=0.5)


def aggregate_equivalent(
    d: np.ndarray, weights: np.ndarray, margin: float, statistic: str = "mean", size: float = EQUIVALENCE_SIZE
) -> tuple[bool, Interval]:
    """TOST across tasks: whether the flip test's 90% interval of the weighted ``statistic`` of ``d`` lies inside
    (-margin, margin), a margin written down before the data; with the interval."""
    interval = flip_interval(d, weights, statistic, size)
    return bool(-margin < interval[1] and interval[2] < margin), interval


# ---------------------------------------------------------------------------------------------------------------
# Calibration: the rates of these procedures on simulated data of no true difference, and their power
# ---------------------------------------------------------------------------------------------------------------


def _bimodal(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Two outcomes like Acrobot's: -500 (never up) with probability 0.5, else about -90 (5 of noise)."""
    return np.where(rng.random(shape) < 0.5, -500.0, -90.0 + 5.0 * rng.standard_normal(shape))


#: simulated outcomes: name -> (sampler, standard deviation)
DISTRIBUTIONS: dict[str, tuple[Callable[[np.random.Generator, tuple[int, ...]], np.ndarray], float]] = {
    "normal": (lambda rng, shape: rng.standard_normal(shape), 1.0),
    "t(3)": (lambda rng, shape: rng.standard_t(3, shape), math.sqrt(3.0)),
    "lognormal": (lambda rng, shape: rng.lognormal(0.0, 1.0, shape), math.sqrt((math.e - 1) * math.e)),
    "bimodal": (_bimodal, math.sqrt(205.0**2 + 12.5)),
}


def _rate(flags: np.ndarray) -> tuple[float, float]:
    """A share and its Monte-Carlo standard error."""
    share = float(np.mean(flags))
    return share, math.sqrt(share * (1 - share) / flags.size)


@lru_cache(maxsize=16)
def calibration(n: int, replications: int = REPLICATIONS, seed: int = SEED) -> pd.DataFrame:
    """The per-task procedures at ``n`` runs a side, on ``replications`` simulated data sets per distribution of
    :data:`DISTRIBUTIONS` (a generator of seed ``seed``): per procedure (``difference``: Welch; ``level``:
    Student; ``P(X > Y)``: the permutation test), the share of no-difference cases it separates (for the level: of
    cases whose interval misses the true mean), its Monte-Carlo standard error, and the share of cases it separates
    at a one-SD difference (power)."""
    rows = []
    rng = np.random.default_rng(seed)
    for name, (draw, sd) in DISTRIBUTIONS.items():
        x, y = draw(rng, (replications, n)), draw(rng, (replications, n))
        truth = float(np.mean(draw(np.random.default_rng(seed + 1), (400_000,))))
        _, low, high = welch_arrays(x, y)
        _, low_s, high_s = welch_arrays(x + sd, y)
        _, low_l, high_l = student_arrays(x)
        p, p_shift = permutation_pvalues(x, y), permutation_pvalues(x + sd, y)
        for procedure, null, power in (
            ("difference", (low > 0) | (high < 0), (low_s > 0) | (high_s < 0)),
            ("level", (low_l > truth) | (high_l < truth), low_l > truth - sd),
            ("P(X > Y)", p <= 1 - SIZE, p_shift <= 1 - SIZE),
        ):
            rate, error = _rate(null)
            rows.append(
                {
                    "procedure": procedure,
                    "distribution": name,
                    "seeds": n,
                    "replications": replications,
                    "false_separation": rate,
                    "mc_error": error,
                    "power_1sd": float(np.mean(power)),
                }
            )
    return pd.DataFrame(rows)


#: the aggregate's simulated tasks: the arm's six and the control grid's five
SIMULATED_TASKS = (
    *(f"AD3/RobotArm{k}-v1" for k in range(2, 8)),
    "AD3/Maze1-v1",
    "AD3/CartPoleContinuous-v0",
    "Pendulum-v1",
    "MountainCarContinuous-v0",
    "AD3/AcrobotContinuous-v0",
)


@lru_cache(maxsize=16)
def aggregate_calibration(
    n: int,
    replications: int = 10_000,
    iqm_replications: int = 2_000,
    seed: int = SEED,
    distributions: tuple[str, ...] = ("normal", "t(3)", "bimodal"),
    tasks: tuple[str, ...] = SIMULATED_TASKS,
) -> pd.DataFrame:
    """The aggregate across ``tasks`` (family weights) at ``n`` runs a side, as :func:`calibration`: per statistic
    (the weighted mean and IQM of the per-task differences of means, the weighted mean of per-task P(X > Y)), the
    share of no-difference cases whose flip test rejects at 5% (whose interval excludes 0), its Monte-Carlo error,
    and the share rejected at a one-SD difference on every task. The IQM, 2^T statistics with a weighted trim each,
    is simulated on the first ``iqm_replications`` data sets, and its power on normal data only (NaN elsewhere)."""
    weights = family_weights(tasks)
    rows = []
    rng = np.random.default_rng(seed)
    for name in distributions:
        draw, sd = DISTRIBUTIONS[name]
        x, y = draw(rng, (replications, len(tasks), n)), draw(rng, (replications, len(tasks), n))
        for statistic in ("mean", "iqm", "P(X > Y)"):
            flags = []
            for shift in (0.0, sd):
                if statistic == "iqm" and shift and name != "normal":
                    flags.append(np.array([np.nan]))
                    continue
                if statistic == "P(X > Y)":
                    d, kind = share_above(x + shift, y) - 0.5, "mean"
                else:
                    d, kind = (x + shift).mean(axis=-1) - y.mean(axis=-1), statistic
                if statistic == "iqm":
                    d = d[:iqm_replications]
                chunks = np.array_split(d, 1 + len(d) // 250)
                flags.append(np.concatenate([flip_pvalues(chunk, weights, kind) for chunk in chunks]) <= 1 - SIZE)
            rate, error = _rate(flags[0])
            rows.append(
                {
                    "procedure": f"aggregate {statistic}",
                    "distribution": name,
                    "seeds": n,
                    "replications": len(flags[0]),
                    "false_separation": rate,
                    "mc_error": error,
                    "power_1sd": float(np.mean(flags[1])),
                }
            )
    return pd.DataFrame(rows)


def seed_count(scores: pd.DataFrame) -> str:
    """The runs per algorithm and task of ``scores``: ``"3"``, or ``"2-3"`` when the number varies."""
    if scores.empty:
        return "3"
    keys = [c for c in ("algorithm", "task") if c in scores]
    counts = scores.groupby(keys)["seed"].nunique()
    low, high = int(counts.min()), int(counts.max())
    return f"{low}" if low == high else f"{low}-{high}"


def calibration_note(n: int | str) -> list[str]:
    """Markdown lines for a study page: why these procedures, and their simulated false-separation rate and power at
    ``n`` runs a side (``"2-3"`` and the like: the rates at each count)."""
    counts = [int(k) for k in re.findall(r"\d+", str(n))] or [3]
    lines = [
        "**The intervals, and how often they mislead at this seed count.** A difference of means: Welch's t 95% "
        "interval; a level: Student's t; P(X > Y): the exact permutation test (separated when p <= 0.05); "
        "no draws, so no rerun can move a word (`benchmarks/verdicts.py`). They replace the percentile "
        f"bootstrap over seeds, which separated two identical algorithms in {BOOTSTRAP_RATE_3_SEEDS:.1%} of "
        "simulated cases at 3 seeds a side. Simulated (20,000 data sets of two identical arms per distribution, "
        "seed 0): the share a procedure separates, and its power at a one-SD difference.",
        "",
        "| seeds a side | procedure | false separation: normal / t(3) / lognormal / bimodal (-500 or -90) | "
        "power at 1 SD (normal) |",
        "|---|---|---|---|",
    ]
    for count in sorted(set(counts)):
        table = calibration(count)
        for procedure in ("difference", "level", "P(X > Y)"):
            rows = table[table["procedure"] == procedure].set_index("distribution")
            rates = " / ".join(f"{rows.loc[d, 'false_separation']:.1%}" for d in DISTRIBUTIONS)
            label = {"difference": "difference (Welch)", "level": "level (Student; misses the mean)"}.get(
                procedure, "P(X > Y) (permutation)"
            )
            lines.append(f"| {count} | {label} | {rates} | {rows.loc['normal', 'power_1sd']:.0%} |")
    lines += [
        "",
        "Student's t misses the mean of skewed data (lognormal) about 16% of the time at every count here, and of "
        "two-outcome data at 3 seeds about 13% (all three runs on one mode, 1 case in 4): a level word on returns "
        "piled at a floor (Acrobot's -500) is weaker than its 95% says.",
    ]
    if 3 in counts:
        lines += ["", "At 3 runs against 3 the permutation test's smallest p-value is 0.1: P(X > Y) cannot separate."]
    return [*lines, ""]


# ---------------------------------------------------------------------------------------------------------------
# The studies' words
# ---------------------------------------------------------------------------------------------------------------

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
    """mean(x) - mean(y) of ``column`` with its Welch 95% interval (:func:`welch`)."""
    return welch(values(scores, x, column), values(scores, y, column))


def mean_interval(data: np.ndarray) -> Interval:
    """The mean of ``data`` (one value per seed) with its Student 95% interval (:func:`student`)."""
    return student(np.asarray(data, dtype=float))


def side(interval: tuple[float, float, float]) -> int:
    """+1 when the interval lies above its center (0; 0.5 for P(X > Y)), -1 below, 0 when it contains it or is
    undefined. A part decided by a test (P(X > Y) on one task) lies on the side of its point when p <= 0.05."""
    center = getattr(interval, "center", 0.0)
    p = getattr(interval, "p_value", math.nan)
    if not math.isnan(p):
        if p > 1 - SIZE or interval[0] == center:
            return 0
        return 1 if interval[0] > center else -1
    return 1 if interval[1] > center else -1 if interval[2] < center else 0


def word(sides: Sequence[int]) -> str:
    """The verdict of a claim from the sides of its parts (+1: the claim's side, -1: the other, 0: undecided)."""
    if any(s < 0 for s in sides):
        return "contradicted"
    if sides and all(s > 0 for s in sides):
        return "reproduced"
    return "partly" if any(s > 0 for s in sides) else "not established"


def fmt(interval: tuple[float, float, float], digits: int = 1) -> str:
    """``+point [+low, +high]``; ``point (p = ...)`` for a part decided by a permutation test; ``+point [no spread]``
    where the interval is undefined because every run has the same value."""
    point, low, high = interval
    p = getattr(interval, "p_value", math.nan)
    if not math.isnan(p):
        return f"{point:.{digits + 1}f} (permutation p = {p:.2f})"
    if math.isnan(low) or math.isnan(high):
        return f"{point:+.{digits}f} [undefined: no spread]" if not math.isnan(point) else "nan"
    return f"{point:+.{digits}f} [{low:+.{digits}f}, {high:+.{digits}f}]"


def allows(interval: tuple[float, float, float], digits: int = 1, better: str = "better", worse: str = "worse") -> str:
    """What an undecided interval of a difference still allows, in words: "from 128.0 worse to 50.0 better"."""
    low, high = interval[1], interval[2]
    if math.isnan(low) or math.isnan(high):
        return "anything (no spread)"

    def end(value: float) -> str:
        return f"{abs(value):.{digits}f} {better if value > 0 else worse}" if value else "no difference"

    return f"from {end(low)} to {end(high)}"


def complete(scores: pd.DataFrame, algorithms: Sequence[str] = PAPER_ALGORITHMS) -> bool:
    """Whether every algorithm has at least two finished runs (the fewest a t interval needs)."""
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
