"""The statistics of a Monte Carlo verdict: Clopper-Pearson bounds, the samples they need, sensitivities."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pupu3.sizing.odds import (
    DEFAULT_CONFIDENCE,
    DEFAULT_REQUIRED,
    lower_bound,
    margin_percentile,
    pass_probability,
    samples_needed,
    sensitivity,
)


@pytest.mark.parametrize("n", [1, 10, 299, 1000])
@pytest.mark.parametrize("confidence", [0.9, 0.95, 0.99])
def test_the_bounds_where_every_or_no_sample_passes_are_the_closed_forms(n, confidence):
    alpha = 1.0 - confidence
    assert lower_bound(np.ones(n, bool), confidence) == pytest.approx(alpha ** (1.0 / n), rel=1e-9)
    assert lower_bound(np.zeros(n, bool), confidence) == 0.0
    estimate, low, high = pass_probability(np.zeros(n, bool), confidence)
    assert (estimate, low) == (0.0, 0.0) and high == pytest.approx(1.0 - (alpha / 2.0) ** (1.0 / n), rel=1e-9)
    estimate, low, high = pass_probability(np.ones(n, bool), confidence)
    assert (estimate, high) == (1.0, 1.0) and low == pytest.approx((alpha / 2.0) ** (1.0 / n), rel=1e-9)


def test_the_estimate_is_the_share_that_passed_inside_its_interval():
    passed = np.array([True] * 37 + [False] * 3)
    estimate, low, high = pass_probability(passed)
    assert estimate == 37 / 40 and low < estimate < high
    assert low < lower_bound(passed) < estimate  # one-sided: all of 1 - confidence in one tail
    assert pass_probability([1, 0, 1, 1])[0] == 0.75


@pytest.mark.parametrize(("required", "n"), [(0.9, 29), (0.95, 59), (0.99, 299), (0.999, 2995)])
def test_samples_needed_is_the_fewest_all_passing_samples_whose_bound_reaches_the_requirement(required, n):
    assert samples_needed(required) == n
    assert lower_bound(np.ones(n, bool)) >= required > lower_bound(np.ones(n - 1, bool))
    assert lower_bound(np.r_[np.ones(n - 1, bool), False]) < required  # one failure: not yet
    assert samples_needed(DEFAULT_REQUIRED, DEFAULT_CONFIDENCE) == 299


def test_the_intervals_cover_a_known_probability_at_least_as_often_as_they_promise():
    rng = np.random.default_rng(2026)
    p, n, runs = 0.9, 60, 2000
    passes = rng.binomial(n, p, size=runs)
    two_sided = one_sided = 0
    for k, times in zip(*np.unique(passes, return_counts=True), strict=True):  # each count's bounds once
        passed = np.arange(n) < k
        _, low, high = pass_probability(passed)
        two_sided += times * (low <= p <= high)
        one_sided += times * (lower_bound(passed) <= p)
    assert two_sided / runs >= DEFAULT_CONFIDENCE and one_sided / runs >= DEFAULT_CONFIDENCE
    assert two_sided / runs < 0.995  # an interval, not [0, 1]


def test_sensitivity_recovers_a_monotone_dependence_and_says_nothing_of_a_figure_that_does_not_act():
    rng = np.random.default_rng(1)
    x = rng.uniform(-1.0, 1.0, size=(500, 3))
    x[:, 2] = 0.0  # a figure without spread
    margin = -2.0 * x[:, 0] + 0.1 * rng.normal(size=500)
    rho = sensitivity(x, margin)
    assert rho[0] < -0.95 and abs(rho[1]) < 0.1 and rho[2] == 0.0
    assert np.all(sensitivity(x, np.full(500, 0.3)) == 0.0)  # a constant margin: no figure moves it
    margin[::7] = np.nan  # checks not made in some samples are left out
    assert np.isfinite(sensitivity(x, margin)).all() and sensitivity(x, margin)[0] < -0.95
    assert np.all(sensitivity(x[:2], margin[:2]) == 0.0)


def test_the_margin_percentile_is_what_most_samples_keep():
    margins = np.linspace(0.0, 1.0, 101)
    assert margin_percentile(margins) == pytest.approx(0.05)
    assert margin_percentile(np.r_[margins, np.nan], q=50.0) == pytest.approx(0.5)
    assert math.isnan(margin_percentile([np.nan]))


def test_what_is_no_sample_or_no_probability_is_refused():
    with pytest.raises(ValueError, match="one verdict per sample"):
        pass_probability(np.array([], bool))
    with pytest.raises(ValueError, match="confidence must lie in"):
        lower_bound([True], confidence=1.0)
    with pytest.raises(ValueError, match="required must lie in"):
        samples_needed(1.0)
