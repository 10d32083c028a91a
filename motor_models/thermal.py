"""The motor's two-node thermal model over a repeated duty cycle: after N cycles from ambient, or
at its periodic steady state."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .motor import DCMotor


def thermal_matrix(motor: DCMotor) -> tuple[float, float, float, float, float]:
    """(a, b, c, d, C_w) of d(rise)/dt = [[a, b], [c, d]] rise + (P / C_w, 0) [K above ambient]."""
    r1, r2 = motor.r_th_winding_housing, motor.r_th_housing_ambient
    c_w, c_h = motor.tau_winding / r1, motor.tau_housing / r2
    return -1.0 / (r1 * c_w), 1.0 / (r1 * c_w), 1.0 / (r1 * c_h), -(1.0 / r1 + 1.0 / r2) / c_h, c_w


@dataclass(frozen=True)
class _CycleResponse:
    """The thermal model's response to one cycle, in its two modes: ``prefix`` (K + 1, 2) the
    decay from the cycle's start to each sample, ``drive`` (K + 1, 2) the heat's response from a
    cold start, ``to_winding`` (2,) the winding's rise per modal coordinate."""

    prefix: np.ndarray
    drive: np.ndarray
    to_winding: np.ndarray
    steps: np.ndarray

    def start(self, cycles_before: float) -> np.ndarray:
        """Modal state at the start of a cycle after ``cycles_before`` from ambient:
        sum_{k<n} D^k (D drive_K) (n = inf: the periodic state z_0 = z_K)."""
        decay = self.prefix[-1]
        growth = 1.0 if math.isinf(cycles_before) else 1.0 - decay**cycles_before
        return decay * self.drive[-1] * growth / (1.0 - decay)

    def rise(self, cycles_before: float) -> np.ndarray:
        """[K] the winding's rise above ambient at each sample of that cycle."""
        return (self.prefix * (self.start(cycles_before) + self.drive)) @ self.to_winding


def _response(motor: DCMotor, times: np.ndarray, current: np.ndarray, dwell: float, dwell_current: float,
              repeat: int | None, iterations: int) -> _CycleResponse:
    a, b, c, d, c_w = thermal_matrix(motor)
    steps = np.diff(np.asarray(times, dtype=float))
    squared = np.asarray(current, dtype=float)[:-1] ** 2
    if dwell > 0:
        steps, squared = np.append(steps, dwell), np.append(squared, dwell_current**2)
    # modes of the 2 x 2 system (an RC network: two real negative eigenvalues)
    eigenvalues, vectors = np.linalg.eig(np.array([[a, b], [c, d]]))
    eigenvalues, vectors = eigenvalues.real, vectors.real
    modal_input = np.linalg.solve(vectors, np.array([1.0 / c_w, 0.0]))  # per watt of copper loss
    decay = np.exp(np.outer(steps, eigenvalues))  # (K, 2): exp(lambda h_k)
    gain = (decay - 1.0) / eigenvalues * modal_input  # (K, 2): response to one watt held over h_k
    # z_{k+1} = decay_k z_k + gain_k P_k; with prefix products D_k = decay_0 ... decay_{k-1}:
    # z_k = D_k (z_0 + sum_{j<k} gain_j P_j / D_{j+1})
    prefix = np.vstack([np.ones(2), np.cumprod(decay, axis=0)])  # (K + 1, 2)
    last = math.inf if repeat is None else repeat - 1
    winding, total = motor.ambient_temperature, steps.sum()
    previous = math.inf
    for _ in range(iterations):
        if abs(winding - previous) < 1e-4:  # converged: the resistance no longer changes the heat
            break
        previous = winding
        power = motor.resistance_at(winding) * squared
        response = _CycleResponse(prefix, np.vstack([np.zeros(2), np.cumsum(gain * power[:, None] / prefix[1:],
                                                                             axis=0)]), vectors[0], steps)
        rise = response.rise(last)
        # mean over the (last) cycle: each interval by the trapezoid of its ends (the rise is smooth)
        winding = motor.ambient_temperature + float(np.sum(0.5 * (rise[1:] + rise[:-1]) * steps) / total)
    return response


def periodic_winding_temperature(motor: DCMotor, times: np.ndarray, current: np.ndarray, dwell: float = 0.0,
                                 dwell_current: float = 0.0, iterations: int = 6,
                                 repeat: int | None = None) -> float | None:
    """Highest winding temperature [degC] over ``repeat`` cycles from ambient (None: once the cycle
    has repeated long enough to be periodic).

    ``current`` [A] is sampled at ``times`` [s] (held over each interval); a ``dwell`` [s] at
    ``dwell_current`` follows each cycle. The copper loss uses the resistance at the winding's
    mean temperature over the last cycle of the previous iteration (a fixed point: a few
    iterations converge, the resistance changing by 0.4 %/K; for a few cycles from cold it is the
    hottest cycle's, so the figure errs warm). The winding is hottest in the last cycle: an RC
    network heated from ambient only warms, cycle after cycle. Exact for the held losses,
    vectorized over the samples in the thermal model's two modes. Returns None when the motor
    has no thermal figures.
    """
    if not motor.thermal_known:
        return None
    response = _response(motor, times, current, dwell, dwell_current, repeat, iterations)
    return motor.ambient_temperature + float(response.rise(math.inf if repeat is None else repeat - 1).max())


def winding_temperature_history(motor: DCMotor, times: np.ndarray, current: np.ndarray, dwell: float = 0.0,
                                dwell_current: float = 0.0, repeat: int | None = None,
                                points: int = 120) -> tuple[np.ndarray, np.ndarray, float] | None:
    """The winding's hottest temperature [degC] in each of up to ``points`` cycles spread over the
    run from ambient: ``repeat`` cycles, or (None) until within 1 % of the periodic state, about
    five housing time constants. Returns (the end time of each cycle shown [s], its hottest
    temperature [degC], the periodic state's [degC]), or None without thermal figures; the
    resistance is the one :func:`periodic_winding_temperature` settles on."""
    if not motor.thermal_known:
        return None
    response = _response(motor, times, current, dwell, dwell_current, repeat, 6)
    period = float(response.steps.sum())
    if repeat is None:
        slowest = max(motor.tau_housing, motor.tau_winding)
        repeat = max(1, math.ceil(5.0 * slowest / period))
    shown = np.unique(np.round(np.linspace(0, repeat - 1, min(points, repeat))).astype(int))
    hottest = np.array([response.rise(float(k)).max() for k in shown]) + motor.ambient_temperature
    steady = motor.ambient_temperature + float(response.rise(math.inf).max())
    return (shown + 1) * period, hottest, steady
