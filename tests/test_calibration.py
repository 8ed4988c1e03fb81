"""The studies' procedures keep their level at our seed counts (:mod:`benchmarks.verdicts`).

Simulated data of no true difference (two identical arms), normal, heavy-tailed (t with 3 degrees of freedom,
lognormal) and bimodal (-500 or about -90, like Acrobot's returns), at 3, 5 and 10 seeds a side: the share of cases a
procedure separates (for a level: of cases whose interval misses the true mean), with its Monte-Carlo standard
error, and the power at a one-SD difference. A rate above 6% fails. Fixed seeds, numpy over the replications; the
same functions the studies call. Run with ``-s`` to see the tables.
"""

import itertools
import math

import numpy as np
import pytest
from scipy import stats

from benchmarks import verdicts
from benchmarks.verdicts import (
    aggregate_calibration,
    calibration,
    family_weights,
    flip_interval,
    flip_pvalues,
    p_improve,
    student,
    welch,
)

#: the most a calibrated procedure may separate identical arms (5% nominal, Monte-Carlo error allowed for)
LIMIT = 0.06


def _print(table):
    columns = ["procedure", "distribution", "seeds", "replications", "false_separation", "mc_error", "power_1sd"]
    print()
    print(table[columns].to_string(index=False, float_format=lambda v: f"{v:.4f}"))


@pytest.mark.parametrize("n", [3, 5, 10])
def test_per_task_procedures_keep_their_level(n):
    table = calibration(n)
    _print(table)
    for row in table.itertuples():
        if row.procedure == "level" and (row.distribution == "lognormal" or (row.distribution, n) == ("bimodal", 3)):
            continue  # Student's t on skewed data: see the next test
        assert row.false_separation <= LIMIT, row


def test_student_level_on_skewed_data_misses_the_mean_more_often():
    """No interval from a handful of runs can cover the mean of every distribution. Student's t misses the mean of
    lognormal data in about 16% of cases at 3, 5 and 10 seeds, and of the 3-seed bimodal data in about 13% (all
    three runs on one mode, 1 case in 4): the pages give these rates beside the level words."""
    for n in (3, 5, 10):
        rows = calibration(n).set_index(["procedure", "distribution"])
        assert 0.12 < rows.loc[("level", "lognormal"), "false_separation"] < 0.20
    rows = calibration(3).set_index(["procedure", "distribution"])
    assert 0.10 < rows.loc[("level", "bimodal"), "false_separation"] < 0.16
    assert calibration(5).set_index(["procedure", "distribution"]).loc[("level", "bimodal"), "false_separation"] < LIMIT


def test_power_grows_with_the_seeds():
    power = {n: calibration(n).set_index(["procedure", "distribution"])["power_1sd"] for n in (3, 5, 10)}
    assert power[3][("difference", "normal")] < power[5][("difference", "normal")] < power[10][("difference", "normal")]
    assert power[3][("P(X > Y)", "normal")] == 0.0  # 3 against 3: the smallest permutation p-value is 0.1


@pytest.mark.parametrize("n", [3, 5, 10])
def test_aggregate_keeps_its_level(n):
    """11 tasks (the arm's six and the control grid's five), family weights, the flip test at 5%."""
    table = aggregate_calibration(n)
    _print(table)
    assert (table["false_separation"] <= LIMIT).all()
    normal = table[table["distribution"] == "normal"].set_index("procedure")
    assert (normal["power_1sd"] > 0.5).all()


def test_welch_by_hand():
    """x = (1, 2, 3), y = (-1, 0, 1): both variances 1, the standard error sqrt(2/3), Welch-Satterthwaite
    df = (2/3)^2 / (2 (1/3)^2 / 2) = 4, t(0.975, 4) = 2.776445: 2 +/- 2.26696."""
    interval = welch(np.array([1.0, 2.0, 3.0]), np.array([-1.0, 0.0, 1.0]))
    half = 2.7764451051977987 * math.sqrt(2 / 3)
    assert tuple(interval) == pytest.approx((2.0, 2.0 - half, 2.0 + half))
    assert half == pytest.approx(2.26696, abs=1e-5) and verdicts.side(interval) == 0


def test_welch_unequal_variances_by_hand():
    """x = (1, 2, 3), y = (0, 0.5, 4): variances 1 and 4.75, se^2 = 5.75 / 3, df = se^4 / ((1/3)^2 / 2 +
    (4.75/3)^2 / 2) = 2.8064."""
    x, y = np.array([1.0, 2.0, 3.0]), np.array([0.0, 0.5, 4.0])
    se2 = 5.75 / 3
    df = se2**2 / ((1 / 3) ** 2 / 2 + (4.75 / 3) ** 2 / 2)
    assert df == pytest.approx(2.8064, abs=1e-4)
    half = stats.t.ppf(0.975, df) * math.sqrt(se2)
    assert tuple(welch(x, y)) == pytest.approx((0.5, 0.5 - half, 0.5 + half))


def test_student_by_hand():
    """(1, 2, 3): mean 2, standard error 1 / sqrt(3), t(0.975, 2) = 4.302653."""
    half = 4.302652729911275 / math.sqrt(3)
    assert tuple(student(np.array([1.0, 2.0, 3.0]))) == pytest.approx((2.0, 2.0 - half, 2.0 + half))


def test_no_spread_is_not_established():
    """Every run of both arms at -500: the standard error is 0, the interval undefined, the word not established."""
    same = np.full(3, -500.0)
    for interval in (welch(same, same), student(same), welch(same, same + 10.0)):
        assert not interval.defined and verdicts.side(interval) == 0
        assert "undefined" in verdicts.fmt(interval)
    assert verdicts.word([verdicts.side(welch(same, same + 10.0))]) == "not established"
    assert welch(same, np.array([-500.0, -90.0, -95.0])).defined  # one arm's spread is enough


def test_permutation_p_improve():
    """3 against 3: C(6, 3) = 20 splits, the fully separated one and its mirror the most extreme: p = 0.1, never
    separated. 5 against 5: p = 2 / 252."""
    low, high = np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0])
    three = p_improve(low, high)
    assert three[0] == 0.0 and three.p_value == pytest.approx(0.1) and verdicts.side(three) == 0
    five = p_improve(np.arange(5.0) + 5, np.arange(5.0))
    assert five[0] == 1.0 and five.p_value == pytest.approx(2 / 252) and verdicts.side(five) == 1
    tied = p_improve(np.array([1.0, 1.0, 2.0]), np.array([1.0, 0.0, 0.0]))  # ties count one half
    pairs = [(a > b) + 0.5 * (a == b) for a in (1.0, 1.0, 2.0) for b in (1.0, 0.0, 0.0)]
    assert tied[0] == pytest.approx(np.mean(pairs))
    # the p-value by brute force over the 20 splits
    pooled = np.array([1.0, 1.0, 2.0, 1.0, 0.0, 0.0])
    shares = [
        verdicts.share_above(pooled[list(c)], pooled[[i for i in range(6) if i not in c]])
        for c in itertools.combinations(range(6), 3)
    ]
    brute = np.mean(np.abs(np.array(shares) - 0.5) >= abs(tied[0] - 0.5) - 1e-12)
    assert tied.p_value == pytest.approx(brute)


def test_sign_flip_by_hand():
    """3 tasks, d = (1, 2, 3), weights 1/4, 1/4, 1/2 (two tasks of one family, one of another): the statistic of
    the 8 sign patterns is 1/4 s1 + 1/2 s2 + 3/2 s3 = +/-2.25, +/-0.75, +/-1.25, +/-1.75. The observed 2.25 is
    matched by itself and its mirror: p = 2/8. At delta = 1: d - 1 = (0, 1, 2), 1/4 s2 + s3 in {+/-1.25,
    +/-0.75}, each twice: p = 4/8. No pattern of 3 tasks is rarer than 2/8, so the 95% interval is unbounded."""
    tasks = ("AD3/RobotArm2-v1", "AD3/RobotArm3-v1", "Pendulum-v1")
    weights = family_weights(tasks)
    assert weights == pytest.approx([0.25, 0.25, 0.5])
    d = np.array([1.0, 2.0, 3.0])
    patterns = list(itertools.product((1, -1), repeat=3))
    brute = [abs(sum(w * s * v for w, s, v in zip(weights, signs, d, strict=True))) for signs in patterns]
    assert sorted(brute) == pytest.approx(sorted([2.25, 2.25, 0.75, 0.75, 1.25, 1.25, 1.75, 1.75]))
    assert flip_pvalues(d, weights) == pytest.approx(2 / 8)
    assert flip_pvalues(d, weights, delta=1.0) == pytest.approx(4 / 8)
    interval = flip_interval(d, weights)
    assert interval[0] == pytest.approx(2.25) and interval[1] == -math.inf and interval[2] == math.inf


def test_flip_interval_is_the_inversion_of_the_test():
    rng = np.random.default_rng(5)
    weights = family_weights(verdicts.SIMULATED_TASKS)
    d = rng.normal(0.4, 1.0, size=len(weights))
    for statistic in ("mean", "iqm"):
        point, low, high = flip_interval(d, weights, statistic)
        assert low < point < high
        step = 1e-4 * (d.max() - d.min())
        for end, outward in ((low, -step), (high, step)):
            assert flip_pvalues(d, weights, statistic, end - outward) > 0.05  # just inside: not rejected
            assert flip_pvalues(d, weights, statistic, end + outward) <= 0.05  # just outside: rejected


def test_flipped_iqm_matches_a_sort_per_pattern():
    rng = np.random.default_rng(2)
    weights = family_weights(verdicts.SIMULATED_TASKS)
    e = rng.normal(size=(4, len(weights)))
    e[0, 3] = 0.0
    e[1, 2] = -e[1, 5]
    e[2, 4] = e[2, 6]
    signs = verdicts._sign_patterns(len(weights))
    fast = verdicts._flipped_statistics(e, weights, "iqm")
    assert fast == pytest.approx(verdicts.weighted_iqm(e[:, None, :] * signs[None], weights))
    values = rng.normal(size=8)
    assert verdicts.weighted_iqm(values, np.ones(8)) == pytest.approx(stats.trim_mean(values, 0.25))


def test_family_weights():
    weights = family_weights(verdicts.SIMULATED_TASKS)
    assert weights[:6] == pytest.approx([1 / 36] * 6) and weights[6:] == pytest.approx([1 / 6] * 5)
    assert verdicts.family("MountainCarContinuous-v0") == "MountainCarContinuous"


def test_equivalence_needs_a_narrow_interval_inside_the_margin():
    x, y = np.array([10.0, 10.2, 9.9, 10.1]), np.array([10.05, 9.95, 10.1, 10.0])
    assert verdicts.equivalent(x, y, margin=0.5)[0]
    assert not verdicts.equivalent(x, y, margin=0.05)[0]
    same = np.full(3, -500.0)
    assert not verdicts.equivalent(same, same, margin=1.0)[0]  # no spread: nothing shown
    rng = np.random.default_rng(0)
    weights = family_weights(verdicts.SIMULATED_TASKS)
    close = rng.normal(0.0, 0.01, size=len(weights))
    assert verdicts.aggregate_equivalent(close, weights, margin=0.1)[0]
    assert not verdicts.aggregate_equivalent(close + 0.2, weights, margin=0.1)[0]


def test_the_same_interval_on_every_call():
    """No procedure draws: every call on the same input gives the same numbers, and so does the simulation."""
    rng = np.random.default_rng(3)
    x, y = rng.normal(size=3), rng.normal(size=3)
    d = rng.normal(size=11)
    weights = family_weights(verdicts.SIMULATED_TASKS)
    for make in (
        lambda: welch(x, y),
        lambda: student(x),
        lambda: p_improve(x, y),
        lambda: flip_interval(d, weights, "mean"),
        lambda: flip_interval(d, weights, "iqm"),
    ):
        first, second = make(), make()
        assert tuple(first) == tuple(second) or np.array_equal(first, second, equal_nan=True)
        assert getattr(first, "p_value", 0) == getattr(second, "p_value", 0) or math.isnan(first.p_value)
    again = verdicts.calibration.__wrapped__(3, replications=2_000)
    assert again.equals(verdicts.calibration.__wrapped__(3, replications=2_000))
