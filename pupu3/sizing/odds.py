"""How sure a Monte Carlo verdict is: the probability of passing from N samples, and what moves a margin.

A sizing over samples (``pupu3 size --samples N``) co-simulates or screens N drives drawn from
their tolerances (:mod:`motor_models.tolerances`) and counts the k that pass every check. k / n
estimates the probability p of passing; how far p may lie from it is a binomial confidence
interval. pupu3 uses the Clopper-Pearson ("exact") interval: the set of p for which the observed
k is not in either tail of the binomial distribution of probability (1 - confidence) / 2. It
never covers less than its confidence, whatever n and p, which the usual normal approximation
does not promise for p near 1, where a sizing lives.

The recommendation's statement is one-sided: the drive passes with probability **at least**
:data:`DEFAULT_REQUIRED` at :data:`DEFAULT_CONFIDENCE` confidence, i.e. the one-sided
Clopper-Pearson lower bound (:func:`lower_bound`) reaches the required probability. With every
sample passing that bound is ``(1 - confidence)^(1/n)``, so at least :func:`samples_needed`
samples are needed before any drive can be recommended: 299 for 0.99 at 95 %.

Which figure moves a margin is told by Spearman's rank correlation of each figure's deviation
with the margin (:func:`sensitivity`): its sign says in which direction, its size how
monotonically, over the sampled spreads; it measures no interaction and no non-monotone effect.

Pure numpy and scipy functions; docs/sizing.md ("How sure is a probability from N samples",
"Reading the sensitivity").
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

DEFAULT_CONFIDENCE = 0.95
"""The confidence level of every interval and bound."""
DEFAULT_REQUIRED = 0.99
"""The probability of passing every check the recommendation requires (its lower bound's)."""


def _counts(passed) -> tuple[int, int]:
    """(k, n): how many of the samples ``passed`` (booleans, one per sample) passed, and how many there are."""
    passed = np.asarray(passed)
    if passed.ndim != 1 or passed.size == 0:
        raise ValueError(f"passed must be one verdict per sample, at least one, got shape {passed.shape}")
    if passed.dtype != bool:
        if not np.all((passed == 0) | (passed == 1)):
            raise ValueError("passed must hold booleans (or 0 and 1)")
        passed = passed.astype(bool)
    return int(np.count_nonzero(passed)), int(passed.size)


def _level(confidence: float) -> float:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence!r}")
    return float(confidence)


def pass_probability(passed: np.ndarray, confidence: float = DEFAULT_CONFIDENCE) -> tuple[float, float, float]:
    """(estimate, low, high): the share k / n of samples that ``passed``, and its two-sided
    Clopper-Pearson interval at ``confidence`` (``scipy.stats.binomtest(k, n).proportion_ci(
    confidence, method="exact")``): each end leaves (1 - confidence) / 2 in its tail."""
    k, n = _counts(passed)
    interval = stats.binomtest(k, n).proportion_ci(confidence_level=_level(confidence), method="exact")
    return k / n, float(interval.low), float(interval.high)


def lower_bound(passed, confidence: float = DEFAULT_CONFIDENCE) -> float:
    """The one-sided Clopper-Pearson lower bound of the probability of passing at ``confidence``:
    the smallest p under which k or more passes out of n have probability at least 1 -
    ``confidence`` (0 when none passed; ``(1 - confidence)^(1/n)`` when all did). The
    recommendation requires it to reach :data:`DEFAULT_REQUIRED`."""
    k, n = _counts(passed)
    interval = stats.binomtest(k, n, alternative="greater").proportion_ci(confidence_level=_level(confidence),
                                                                          method="exact")
    return float(interval.low)


def samples_needed(required: float, confidence: float = DEFAULT_CONFIDENCE) -> int:
    """The fewest samples, all of them passing, whose one-sided lower bound reaches ``required``:
    the least n with ``(1 - confidence)^(1/n) >= required``, n = ceil(ln(1 - confidence) /
    ln(required)) (299 for 0.99 at 95 %; the "rule of three", 3 / (1 - required), for short).
    With one failure among them the bound falls below ``required``: more samples are needed."""
    confidence = _level(confidence)
    if not 0.0 < required < 1.0:
        raise ValueError(f"required must lie in (0, 1), got {required!r}")
    n = max(1, math.ceil(math.log1p(-confidence) / math.log(required)))
    while n > 1 and (1.0 - confidence) ** (1.0 / (n - 1)) >= required:  # ceil of a rounded quotient
        n -= 1
    while (1.0 - confidence) ** (1.0 / n) < required:
        n += 1
    return n


def margin_percentile(margins, q: float = 5.0) -> float:
    """The ``q``-th percentile of the sampled ``margins`` (linear interpolation between order
    statistics, numpy's default): the margin that 100 - q % of the samples keep. A NaN (a check
    not made in that sample) is left out; NaN when none is left."""
    margins = np.asarray(margins, dtype=float).ravel()
    if not 0.0 <= q <= 100.0:
        raise ValueError(f"q must lie in [0, 100], got {q!r}")
    known = margins[~np.isnan(margins)]
    return float(np.percentile(known, q)) if known.size else math.nan


def sensitivity(deviations: np.ndarray, margins: np.ndarray) -> np.ndarray:
    """(d,) Spearman's rank correlation of each figure's sampled deviation (column of
    ``deviations``, (n, d)) with the ``margins`` (n,): +1 when the margin grows with the figure
    in every sample, -1 when it shrinks, near 0 when it does not follow it monotonically.

    Samples whose margin is NaN are left out. A figure without spread, a constant margin or
    fewer than 3 samples give 0.0: never NaN.
    """
    deviations = np.asarray(deviations, dtype=float)
    margins = np.asarray(margins, dtype=float).ravel()
    if deviations.ndim != 2 or deviations.shape[0] != margins.size:
        raise ValueError(f"deviations must be (n, d) with n = {margins.size} margins, got shape {deviations.shape}")
    keep = ~np.isnan(margins)
    deviations, margins = deviations[keep], margins[keep]
    rho = np.zeros(deviations.shape[1])
    if margins.size < 3 or np.ptp(margins) == 0.0:
        return rho
    for j in range(deviations.shape[1]):
        column = deviations[:, j]
        if np.ptp(column) == 0.0:
            continue
        value = stats.spearmanr(column, margins).statistic
        rho[j] = float(value) if np.isfinite(value) else 0.0
    return rho
