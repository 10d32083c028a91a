"""Figures over a sampled duty cycle, shared by the co-simulation summary and the sizing."""

from __future__ import annotations

import math

import numpy as np


def cycle_rms(values: np.ndarray, t: np.ndarray, dwell: float = 0.0, dwell_value: float = 0.0) -> float:
    """RMS over the samples (trapezoid rule) and a ``dwell`` [s] at ``dwell_value`` after them."""
    squared = np.trapezoid(np.asarray(values) ** 2, t) + dwell * dwell_value**2
    return float(math.sqrt(squared / (t[-1] - t[0] + dwell)))


def electrical_energy(t: np.ndarray, voltage: np.ndarray, current: np.ndarray) -> float:
    """Energy [J] drawn over the samples: each row's voltage, held over the interval that ends at
    it (the co-simulation's zero-order hold), times the trapezoid of the current."""
    voltage, current = np.asarray(voltage), np.asarray(current)
    return float(np.sum(voltage[1:] * 0.5 * (current[1:] + current[:-1]) * np.diff(t)))
