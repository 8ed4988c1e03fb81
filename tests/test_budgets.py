"""The divergence measure's noise threshold keeps its false-flag rate on flat plateaus (:mod:`benchmarks.budgets`)."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks import budgets

#: the numbers of evaluations the budget studies read runs at (10k to 100k updates, one evaluation per 500)
LENGTHS = (20, 40, 60, 100, 200)


@pytest.mark.parametrize("n", LENGTHS)
def test_a_flat_plateau_is_flagged_in_at_most_about_5_percent_of_fresh_draws(n):
    rate, error = budgets.plateau_false_flag_rate(n)
    print(f"{n} evaluations: threshold {budgets.drop_threshold(n):.2f} SD, false flags {rate:.2%} +/- {error:.2%}")
    assert rate <= 0.06


def test_the_threshold_is_deterministic_and_grows_with_the_runs_length():
    assert budgets.drop_threshold(60) == budgets.drop_threshold(60)  # seeded: no rerun moves it
    thresholds = [budgets.drop_threshold(n) for n in LENGTHS]
    assert thresholds == sorted(thresholds)  # more windows to be best among, a higher best by chance
    assert budgets.drop_threshold(3) == np.inf  # best and final are the one window


def test_a_plateau_run_is_judged_by_its_own_noise_not_its_scale():
    """The flags of simulated plateaus of any noise level and offset are those of the standard plateaus: the
    measure is in each run's own noise deviations."""
    draws = np.random.default_rng(5).standard_normal((400, 60))
    flags = [budgets.run_divergence(100.0 + 40.0 * d)["beyond_noise"] for d in draws]
    same = [budgets.run_divergence(d)["beyond_noise"] for d in draws]
    assert flags == same and np.mean(flags) <= 0.06


def test_window_means_are_the_means_of_consecutive_evaluations():
    means = budgets.window_means(np.array([1.0, 2.0, 3.0, 4.0, 8.0]))
    assert means == pytest.approx([2.0, 3.0, 5.0])
    assert budgets.window_means(np.array([4.0, 6.0])) == pytest.approx([5.0])
