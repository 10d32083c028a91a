"""Sums over sampled time series, for one series (N,) or the columns of many (N, M) at once.

Every figure built from samples (RMS, energies, lives, stretches above a limit) takes its
series along axis 0, so that the sizing's screening computes many drives' figures in one call
and a co-simulation's legs in another, through the same function. The sums are matrix-vector
products and the running sums work on column-major copies: both are several times faster on
(N, M) arrays than numpy's generic reductions along axis 0.
"""

from __future__ import annotations

import numpy as np


def per_column(result) -> float | np.ndarray:
    """A float for one series, an (M,) array for columns."""
    return float(result) if np.ndim(result) == 0 else result


def trapezoid(values: np.ndarray, t: np.ndarray) -> float | np.ndarray:
    """The integral of ``values`` over ``t`` [s] by the trapezoid rule, along axis 0."""
    steps = np.diff(np.asarray(t, dtype=float))
    weights = np.zeros(steps.size + 1)
    weights[1:] += 0.5 * steps
    weights[:-1] += 0.5 * steps
    return per_column(weights @ values)


def held_sum(values: np.ndarray, t: np.ndarray) -> float | np.ndarray:
    """sum_k values_k (t_{k+1} - t_k): ``values`` (N - 1, ...) one per interval, along axis 0."""
    return per_column(np.diff(np.asarray(t, dtype=float)) @ values)


def running_sum(values: np.ndarray) -> np.ndarray:
    """Cumulative sum along axis 0 (column by column, on a column-major copy)."""
    return np.cumsum(np.asfortranarray(values), axis=0)


def running_max(values: np.ndarray) -> np.ndarray:
    """Cumulative maximum along axis 0 (column by column, on a column-major copy)."""
    return np.maximum.accumulate(np.asfortranarray(values), axis=0)


def longest_stretch(steps_or_zero: np.ndarray) -> float | np.ndarray:
    """[s] the longest run of consecutive nonzero entries' sum along axis 0: each entry an
    interval's length where a condition holds and 0 where it does not (0 if it never holds)."""
    total = running_sum(steps_or_zero)
    restart = running_max(np.where(steps_or_zero > 0.0, 0.0, total))
    return per_column(np.max(total - restart, axis=0, initial=0.0))


def interval_steps(t: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The N - 1 sample intervals of ``t`` [s], shaped to broadcast against ``values[1:]``."""
    steps = np.diff(np.asarray(t, dtype=float))
    return steps.reshape(steps.shape + (1,) * (np.ndim(values) - 1))
