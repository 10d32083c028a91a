"""The motor's two-node thermal model over a repeated duty cycle: after N cycles from ambient, or
at its periodic steady state; for one current or many at once (columns of one motor)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .motor import MAX_WINDING_TEMPERATURE, REFERENCE_TEMPERATURE, DCMotor
from .sampled import running_sum, trapezoid


def thermal_matrix(motor: DCMotor) -> tuple[float, float, float, float, float]:
    """(a, b, c, d, C_w) of d(rise)/dt = [[a, b], [c, d]] rise + (P / C_w, 0) [K above ambient]."""
    r1, r2 = motor.r_th_winding_housing, motor.r_th_housing_ambient
    c_w, c_h = motor.tau_winding / r1, motor.tau_housing / r2
    return -1.0 / (r1 * c_w), 1.0 / (r1 * c_w), 1.0 / (r1 * c_h), -(1.0 / r1 + 1.0 / r2) / c_h, c_w


@dataclass(frozen=True)
class _CycleResponse:
    """The thermal model's response to one cycle of M currents, in its two modes m: ``prefix``
    (K + 1, 2) the decay from the cycle's start to each sample, ``drive[m]`` (K + 1, M) the
    response to the copper loss per ohm (i^2) from a cold start, ``to_winding`` (2,) the winding's
    rise per modal coordinate, ``resistance`` (M,) [Ohm] the resistance the loss is taken at."""

    prefix: np.ndarray
    drive: tuple[np.ndarray, np.ndarray]
    to_winding: np.ndarray
    steps: np.ndarray
    resistance: np.ndarray
    hottest_per_ohm: tuple[float, np.ndarray] | None = None  # (cycles_before, the rise's max per ohm) known

    def rise_per_ohm(self, cycles_before: float) -> np.ndarray:
        """[K/Ohm] (K + 1, M) the winding's rise above ambient at each sample of the cycle after
        ``cycles_before`` from ambient, per ohm of resistance. The modal state at that cycle's
        start is sum_{k<n} D^k (D drive_K) (n = inf: the periodic state z_0 = z_K)."""
        rise = 0.0
        for mode in range(2):
            decay = self.prefix[-1, mode]
            growth = 1.0 if math.isinf(cycles_before) else 1.0 - decay**cycles_before
            start = decay * self.drive[mode][-1] * growth / (1.0 - decay)
            rise = rise + (self.to_winding[mode] * self.prefix[:, mode])[:, None] * (start + self.drive[mode])
        return rise

    def rise(self, cycles_before: float) -> np.ndarray:
        """[K] (K + 1, M) the winding's rise above ambient at each sample of that cycle."""
        return self.rise_per_ohm(cycles_before) * self.resistance


def _response(motor: DCMotor, times: np.ndarray, currents: np.ndarray, dwell: float, dwell_currents,
              repeat: int | None) -> _CycleResponse:
    """The cycle response of ``currents`` (K + 1, M) [A] sampled at ``times`` [s], each held over
    its interval, with a ``dwell`` [s] at ``dwell_currents`` (M,) [A] after the cycle."""
    a, b, c, d, c_w = thermal_matrix(motor)
    steps = np.diff(np.asarray(times, dtype=float))
    squared = np.asarray(currents, dtype=float)[:-1] ** 2
    if dwell > 0:
        steps = np.append(steps, dwell)
        squared = np.vstack([squared, np.square(np.broadcast_to(dwell_currents, squared.shape[1:]))])
    # modes of the 2 x 2 system (an RC network: two real negative eigenvalues)
    eigenvalues, vectors = np.linalg.eig(np.array([[a, b], [c, d]]))
    eigenvalues, vectors = eigenvalues.real, vectors.real
    modal_input = np.linalg.solve(vectors, np.array([1.0 / c_w, 0.0]))  # per watt of copper loss
    decay = np.exp(np.outer(steps, eigenvalues))  # (K, 2): exp(lambda h_k)
    gain = (decay - 1.0) / eigenvalues * modal_input  # (K, 2): response to one watt held over h_k
    # z_{k+1} = decay_k z_k + gain_k P_k; with prefix products D_k = decay_0 ... decay_{k-1}:
    # z_k = D_k (z_0 + sum_{j<k} gain_j P_j / D_{j+1})
    prefix = np.vstack([np.ones(2), np.cumprod(decay, axis=0)])  # (K + 1, 2)
    weight = gain / prefix[1:]
    zero = np.zeros((1, squared.shape[1]))
    drive = tuple(np.vstack([zero, running_sum(squared * weight[:, mode, None])]) for mode in range(2))
    unit = _CycleResponse(prefix, drive, vectors[0], steps, np.ones(squared.shape[1]))
    # The loss is R(T) i^2 with R(T) = R_25 (1 + alpha (T - 25)) at the winding's mean temperature
    # over the (last) cycle, and the rise is linear in the loss: the mean rise x = R(amb + x) m,
    # with m the mean rise per ohm, solved for x in closed form (the fixed point of iterating R).
    last = _cycles_before_last(repeat)
    rise = unit.rise_per_ohm(last)
    mean = np.asarray(trapezoid(rise, np.append(0.0, np.cumsum(steps)))) / steps.sum()
    alpha, r_25 = motor.copper_temperature_coefficient, motor.resistance
    at_ambient = r_25 * (1.0 + alpha * (motor.ambient_temperature - REFERENCE_TEMPERATURE))
    shed = 1.0 - alpha * r_25 * mean  # > 0: the motor sheds the extra loss a hotter winding makes
    runaway = MAX_WINDING_TEMPERATURE - motor.ambient_temperature
    mean_rise = np.where(shed > 0.0, at_ambient * mean / np.where(shed > 0.0, shed, 1.0), runaway)
    resistance = motor.resistance_at(motor.ambient_temperature + np.minimum(mean_rise, runaway))
    return dataclasses.replace(unit, resistance=np.where(shed > 0.0, resistance, np.inf),
                               hottest_per_ohm=(last, rise.max(axis=0)))


def _cycles_before_last(repeat: int | None) -> float:
    """Cycles from ambient before the last one of ``repeat`` (None: continuous, the periodic state)."""
    return math.inf if repeat is None else repeat - 1


def _hottest(motor: DCMotor, response: _CycleResponse, cycles_before: float) -> np.ndarray:
    """[degC] (M,) the hottest winding temperature over that cycle, at most
    :data:`MAX_WINDING_TEMPERATURE` (a thermal runaway)."""
    known = response.hottest_per_ohm
    per_ohm = known[1] if known is not None and known[0] == cycles_before else \
        response.rise_per_ohm(cycles_before).max(axis=0)
    runaway = ~np.isfinite(response.resistance)
    hottest = motor.ambient_temperature + per_ohm * np.where(runaway, 0.0, response.resistance)
    return np.where(runaway, MAX_WINDING_TEMPERATURE, np.minimum(hottest, MAX_WINDING_TEMPERATURE))


def periodic_winding_temperatures(motor: DCMotor, times: np.ndarray, currents: np.ndarray, dwell: float = 0.0,
                                  dwell_currents=0.0, repeat: int | None = None) -> np.ndarray | None:
    """:func:`periodic_winding_temperature` of each column of ``currents`` (K + 1, M) [A], all
    through ``motor``, with ``dwell_currents`` (M,) [A] (or one for all) over the dwell: (M,)
    [degC], or None when the motor has no thermal figures."""
    if not motor.thermal_known:
        return None
    response = _response(motor, times, currents, dwell, dwell_currents, repeat)
    return _hottest(motor, response, _cycles_before_last(repeat))


def periodic_winding_temperature(motor: DCMotor, times: np.ndarray, current: np.ndarray, dwell: float = 0.0,
                                 dwell_current: float = 0.0, repeat: int | None = None) -> float | None:
    """Highest winding temperature [degC] over ``repeat`` cycles from ambient (None: once the cycle
    has repeated long enough to be periodic).

    ``current`` [A] is sampled at ``times`` [s] (held over each interval); a ``dwell`` [s] at
    ``dwell_current`` follows each cycle. The copper loss uses the resistance at the winding's
    mean temperature over the last cycle, the fixed point solved in closed form (for a few cycles
    from cold that is the hottest cycle's mean, so the figure errs warm). The winding is hottest
    in the last cycle: an RC network heated from ambient only warms, cycle after cycle. Exact for
    the held losses, vectorized over the samples in the thermal model's two modes. Returns None
    when the motor has no thermal figures; :data:`MAX_WINDING_TEMPERATURE` in a thermal runaway.
    """
    hottest = periodic_winding_temperatures(motor, times, np.asarray(current, dtype=float)[:, None], dwell,
                                            dwell_current, repeat)
    return None if hottest is None else float(hottest[0])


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
    response = _response(motor, times, np.asarray(current, dtype=float)[:, None], dwell, dwell_current, repeat)
    period = float(response.steps.sum())
    if repeat is None:
        slowest = max(motor.tau_housing, motor.tau_winding)
        repeat = max(1, math.ceil(5.0 * slowest / period))
    shown = np.unique(np.round(np.linspace(0, repeat - 1, min(points, repeat))).astype(int))
    hottest = np.array([_hottest(motor, response, float(k))[0] for k in shown])
    steady = float(_hottest(motor, response, math.inf)[0])
    return (shown + 1) * period, hottest, steady
