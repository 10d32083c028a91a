"""The motor's two-node thermal model run to its periodic steady state over a repeated duty cycle."""

from __future__ import annotations

import numpy as np

from .motor import DCMotor


def thermal_matrix(motor: DCMotor) -> tuple[float, float, float, float, float]:
    """(a, b, c, d, C_w) of d(rise)/dt = [[a, b], [c, d]] rise + (P / C_w, 0) [K above ambient]."""
    r1, r2 = motor.r_th_winding_housing, motor.r_th_housing_ambient
    c_w, c_h = motor.tau_winding / r1, motor.tau_housing / r2
    return -1.0 / (r1 * c_w), 1.0 / (r1 * c_w), 1.0 / (r1 * c_h), -(1.0 / r1 + 1.0 / r2) / c_h, c_w


def periodic_winding_temperature(motor: DCMotor, times: np.ndarray, current: np.ndarray, dwell: float = 0.0,
                                 dwell_current: float = 0.0, iterations: int = 6) -> float | None:
    """Highest winding temperature [degC] once the cycle has repeated long enough to be periodic.

    ``current`` [A] is sampled at ``times`` [s] (held over each interval); a ``dwell`` [s] at
    ``dwell_current`` follows each cycle. The copper loss uses the resistance at the winding's
    mean temperature of the previous iteration (a fixed point: a few iterations converge, the
    resistance changing by 0.4 %/K). Exact for the held losses, vectorized over the samples in
    the thermal model's two modes. Returns None when the motor has no thermal figures.
    """
    if not motor.thermal_known:
        return None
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
    winding = motor.ambient_temperature
    total = steps.sum()
    peak = winding
    for _ in range(iterations):
        power = motor.resistance_at(winding) * squared
        drive = np.vstack([np.zeros(2), np.cumsum(gain * power[:, None] / prefix[1:], axis=0)])
        start = prefix[-1] * drive[-1] / (1.0 - prefix[-1])  # periodic: z_0 = z_K
        modal = prefix * (start + drive)
        rise = modal @ vectors[0]  # winding temperature rise at each sample
        # mean over the cycle: each interval by the trapezoid of its ends (the rise is smooth)
        winding = motor.ambient_temperature + float(np.sum(0.5 * (rise[1:] + rise[:-1]) * steps) / total)
        peak = motor.ambient_temperature + float(rise.max())
    return peak
