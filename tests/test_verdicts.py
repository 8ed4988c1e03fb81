"""The resampled intervals of the studies' verdicts (benchmarks.verdicts): exact where the resamples are few, the
same on every call, and rliable's stratified percentile bootstrap in distribution."""

import itertools

import numpy as np
import pytest

from benchmarks import verdicts
from benchmarks.verdicts import Interval, resample_count, resampled


def test_two_runs_against_one_by_hand():
    """x = (0, 1) has 4 ordered resamples with means 0, 0.5, 0.5, 1 (a quarter of the mass each at 0 and 1); y = (0,)
    one. The 2.5% and 97.5% quantiles of that distribution are 0 and 1, and a drawn bootstrap tends to them."""
    interval = resampled([np.array([0.0, 1.0]), np.array([0.0])], "difference")
    assert interval.exact and interval.resamples == 4
    assert interval == pytest.approx((0.5, 0.0, 1.0))
    drawn = resampled([np.array([0.0, 1.0]), np.array([0.0])], "difference", exact_limit=0, draws=20_000)
    assert tuple(drawn) == pytest.approx((0.5, 0.0, 1.0))


def test_exact_ends_are_what_many_draws_tend_to():
    """3 seeds against 3: the exact ends are the inverse CDF of the 729 resamples at 2.5% and 97.5%, which 400,000
    draws reproduce within their Monte-Carlo error (a linear interpolation between adjacent enumerated values would
    not be what any number of draws gives)."""
    x, y = np.array([10.0, 12.0, 40.0]), np.array([-5.0, 11.0, 14.0])
    exact = resampled([x, y], "difference")
    drawn = resampled([x, y], "difference", exact_limit=0, draws=400_000)
    assert exact[1] == pytest.approx(drawn[1], abs=3 * drawn.mc_error + 1e-9)
    assert exact[2] == pytest.approx(drawn[2], abs=3 * drawn.mc_error + 1e-9)


def test_three_against_three_enumerates_every_ordered_resample():
    """27 x 27 = 729 resamples, each once: the interval is the percentile interval of the brute-force list."""
    x, y = np.array([3.0, 7.0, 20.0]), np.array([1.0, 2.0, 15.0])
    brute = [
        np.mean(x[list(i)]) - np.mean(y[list(j)])
        for i in itertools.product(range(3), repeat=3)
        for j in itertools.product(range(3), repeat=3)
    ]
    interval = resampled([x, y], "difference")
    assert resample_count([x, y]) == 729 and interval.resamples == 729 and interval.exact
    assert interval[1:] == pytest.approx(tuple(np.percentile(brute, [2.5, 97.5], method="inverted_cdf")))
    assert interval[0] == pytest.approx(x.mean() - y.mean())


def test_the_same_interval_on_every_call_exact_and_drawn():
    rng = np.random.default_rng(3)
    x, y = rng.normal(size=(3, 6)), rng.normal(size=(3, 6))  # 27**12 resamples: drawn, from a fixed seed
    assert resample_count([x, y]) > verdicts.EXACT_LIMIT
    first, second = resampled([x, y], "difference"), resampled([x, y], "difference")
    assert tuple(first) == tuple(second) and not first.exact and first.mc_error > 0
    assert verdicts.fmt(first).endswith(")") and "MC +/-" in verdicts.fmt(first)
    small = resampled([x[:, 0], y[:, 0]], "difference")
    assert tuple(small) == tuple(resampled([x[:, 0], y[:, 0]], "difference")) and "MC" not in verdicts.fmt(small)


def test_drawn_interval_agrees_with_the_exact_one_within_its_error():
    x, y = np.array([1.0, 4.0, 9.0]), np.array([0.0, 2.5, 3.0])
    exact = resampled([x, y], "difference")
    drawn = resampled([x, y], "difference", exact_limit=0, draws=100_000)
    assert not drawn.exact and drawn.resamples == 100_000
    assert abs(drawn[1] - exact[1]) < 0.3 and abs(drawn[2] - exact[2]) < 0.3


def test_mc_error_of_a_continuous_quantile():
    """Over uniform draws the 2.5% quantile's standard error is sqrt(q(1-q)/n) / density: 0.0049 for n = 1,000."""
    values = np.random.default_rng(0).uniform(size=1_000)
    assert verdicts._quantile_error(values, 0.025) == pytest.approx(np.sqrt(0.025 * 0.975 / 1_000), rel=0.35)


def test_statistics_match_rliable():
    from rliable import metrics

    rng = np.random.default_rng(1)
    x, y = rng.normal(size=(5, 3)), rng.normal(size=(4, 3))
    x[0, 1] = y[2, 1]  # a tie counts one half
    assert verdicts.stat_iqm([x[None]])[0] == pytest.approx(metrics.aggregate_iqm(x))
    assert verdicts.stat_mean([x[None]])[0] == pytest.approx(metrics.aggregate_mean(x))
    assert verdicts.stat_p_improve([x[None], y[None]])[0] == pytest.approx(metrics.probability_of_improvement(x, y))


def test_stratified_resampling_keeps_tasks_apart():
    """Runs are resampled within each task: a task whose runs all score 5 contributes exactly 5 to every
    resample, so the mean over two tasks never leaves [5 + min / 2, 5 + max / 2]."""
    x = np.array([[5.0, 0.0], [5.0, 2.0], [5.0, 4.0]])
    interval = resampled([x], "mean")
    assert interval.exact and interval.resamples == 27 * 27
    assert 2.5 <= interval[1] <= interval[2] <= 4.5


def test_missing_scores_leave_the_interval_undefined():
    interval = resampled([np.array([1.0, np.nan, 2.0]), np.array([0.0, 1.0])], "difference")
    assert np.isnan(interval).all() and verdicts.side(interval) == 0


def test_interval_pickles_with_its_attributes():
    import pickle

    drawn = Interval(1.0, 0.0, 2.0, exact=False, mc_error=0.1, resamples=10)
    back = pickle.loads(pickle.dumps(drawn))
    assert tuple(back) == (1.0, 0.0, 2.0) and not back.exact and back.mc_error == 0.1
