"""Actuator sizing: the figures and checks of one candidate drive, screening, and selection.

A candidate is a (motor, screw, gear) triple driving all three legs. Its figures per actuator,
and for the worst actuator, are computed either from a co-simulation's time series (the
confirmation) or, for screening, from the inverse dynamics' force profile alone (vectorized, no
co-simulation: the torque, current and voltage the drive would need to follow the reference
exactly). Every check has a value, a limit, a margin ``1 - value / limit`` and pass/fail; the
limits come from the motor and screw data and from :class:`Thresholds`, settings with
documented defaults.

Duty cycle: the trajectory, then an optional dwell at its end pose (holding), repeated. RMS
figures are over the whole cycle; the winding temperature is the thermal model's periodic
steady state over repeated cycles.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from motor_models import DCMotor, Drive, Gear, LeadScrew
from motor_models.drive import COULOMB_SPEED, POWER_FLOW_SPEED
from motor_models.thermal import periodic_winding_temperature
from pupu3_model import LEGS, InverseDynamics, RobotParameters

from .metrics import cycle_rms, electrical_energy


@dataclass(frozen=True)
class Thresholds:
    """Sizing limits (fractions of the data-sheet figures), with their defaults.

    - ``rms_torque``: RMS torque at most this fraction of the nominal (max continuous) torque;
    - ``rms_current``: RMS current at most this fraction of the nominal current;
    - ``peak_torque``: peak torque at most this multiple of the nominal torque (the intermittent
      area), and never above the stall torque at the supply;
    - ``voltage``: peak terminal voltage at most this fraction of the supply (headroom for the loop);
    - ``speed``: peak motor speed at most this fraction of the max permissible speed (the no-load
      speed at the supply when the sheet gives none);
    - ``inertia_ratio``: load-to-motor inertia ratio at most this (about 10; under 5 for precise
      positioning);
    - ``tracking_error`` [m]: max tracking error after the first ``settling`` [s] (co-simulation);
    - ``winding_temperature`` [degC]: used when the sheet gives no max winding temperature;
    - ``dwell`` [s]: holding time at the end pose between repeated cycles;
    - ``screening_tolerance``: screening passes a candidate whose figures exceed a limit by at most
      this fraction, so that it never rejects one the co-simulation would pass.
    """

    rms_torque: float = 1.0
    rms_current: float = 1.0
    peak_torque: float = 3.0
    voltage: float = 0.95
    speed: float = 1.0
    inertia_ratio: float = 10.0
    tracking_error: float = 1e-4
    settling: float = 0.05
    winding_temperature: float = 100.0
    dwell: float = 0.0
    screening_tolerance: float = 0.15


@dataclass(frozen=True)
class Check:
    """One sizing check: ``value`` against ``limit`` (same unit), margin = 1 - value / limit."""

    name: str
    value: float
    limit: float
    unit: str

    @property
    def margin(self) -> float:
        return 1.0 - self.value / self.limit if self.limit > 0 else -math.inf

    @property
    def passed(self) -> bool:
        return self.value <= self.limit


@dataclass(frozen=True)
class Candidate:
    """A motor, screw and gear that drive every leg."""

    motor: DCMotor
    screw: LeadScrew
    gear: Gear = field(default_factory=Gear)

    @property
    def label(self) -> str:
        ratio = "" if self.gear.ratio == 1.0 else f" / gear {self.gear.ratio:g}"
        return f"{self.motor.name} + {self.screw.name}{ratio}"

    def rank_key(self) -> tuple:
        """Smaller motor first: lower nominal torque, then lower rotor inertia; then screw, gear."""
        return (self.motor.nominal_torque, self.motor.rotor_inertia, self.screw.diameter, self.screw.lead,
                self.gear.ratio)


@dataclass
class Sizing:
    """Figures and checks of a candidate: per leg, the worst leg, and pass/fail."""

    candidate: Candidate
    source: str  # "screening" or "co-simulation"
    legs: dict[str, dict[str, float]]
    checks: list[Check]
    holding: str  # how the screw holds the end pose

    @property
    def passed(self) -> bool:
        return all(check.passed for check in self.checks)

    @property
    def failed(self) -> list[Check]:
        return [check for check in self.checks if not check.passed]

    def to_dict(self) -> dict:
        return {
            "candidate": self.candidate.label, "motor": self.candidate.motor.name,
            "screw": self.candidate.screw.name, "gear_ratio": self.candidate.gear.ratio, "source": self.source,
            "passed": self.passed, "holding": self.holding, "legs": self.legs,
            "checks": [{**asdict(c), "margin": c.margin, "passed": c.passed} for c in self.checks],
        }


def moved_mass(params: RobotParameters) -> float:
    """Mass one actuator moves [kg]: its nut, crosses and leg, and a third of the platform."""
    return params.m1 + params.m2 + params.m3 + params.m4 + params.mp / 3.0


def load_inertia_ratio(candidate: Candidate, params: RobotParameters) -> float:
    """(J_screw + m (lead / 2 pi)^2) / N^2 + J_gear over the rotor inertia (drive-catalog.md rule)."""
    screw, gear = candidate.screw, candidate.gear
    load = (screw.inertia + moved_mass(params) * (screw.lead / (2 * math.pi)) ** 2) / gear.ratio**2 + gear.inertia
    return load / candidate.motor.rotor_inertia


def holding_torque(candidate: Candidate, f_load: float) -> float:
    """Least motor torque [N m] that holds the nut against ``f_load`` at rest (0 if self-locking)."""
    c = candidate.screw.lead / (2 * math.pi * candidate.gear.ratio)
    return abs(f_load) * c * candidate.screw.back_efficiency * candidate.gear.efficiency


def _flow_weight(f_load: np.ndarray, motor_speed: np.ndarray) -> np.ndarray:
    """Share of the forward (motor drives the load) efficiency, blended as the drive does."""
    return 0.5 * (1.0 + np.tanh(np.sign(f_load) * motor_speed / POWER_FLOW_SPEED))


def screw_torque(candidate: Candidate, f_load: np.ndarray, motor_speed: np.ndarray) -> np.ndarray:
    """Torque at the screw shaft the load asks for [N m]: F lead / (2 pi eta) or F lead eta_back / (2 pi),
    by the direction of power flow, blended over the drive's power-flow speed band."""
    screw = candidate.screw
    weight = _flow_weight(f_load, motor_speed)
    return f_load * screw.lead / (2 * math.pi) * (weight / screw.efficiency + (1 - weight) * screw.back_efficiency)


def _figures(candidate, t, torque, current, speed, voltage, f_load, p_el, p_mech, thresholds, error=None):
    """Per-leg figures from (N, 3) arrays; shared by screening and co-simulation sizing."""
    motor, gear = candidate.motor, candidate.gear
    legs = {}
    for j, leg in enumerate(LEGS):
        hold_torque = holding_torque(candidate, f_load[-1, j])
        hold_current = hold_torque / motor.torque_constant
        dwell = thresholds.dwell
        energy = electrical_energy(t, voltage[:, j], current[:, j]) + motor.resistance * hold_current**2 * dwell
        temperature = periodic_winding_temperature(motor, t, current[:, j], dwell, hold_current)
        at_screw = screw_torque(candidate, f_load[:, j], speed[:, j])
        figures = {
            "peak_torque": float(np.max(np.abs(torque[:, j]))),
            "peak_screw_torque": float(np.max(np.abs(at_screw))),
            "rms_torque": cycle_rms(torque[:, j], t, dwell, hold_torque),
            "peak_current": float(np.max(np.abs(current[:, j]))),
            "rms_current": cycle_rms(current[:, j], t, dwell, hold_current),
            "peak_speed": float(np.max(np.abs(speed[:, j]))),
            "peak_voltage": float(np.max(np.abs(voltage[:, j]))),
            "peak_power_electrical": float(np.max(np.abs(p_el[:, j]))),
            "peak_power_mechanical": float(np.max(np.abs(p_mech[:, j]))),
            "energy_per_cycle": energy,
            "winding_temperature": temperature,
            "screw_speed": float(np.max(np.abs(speed[:, j]))) / gear.ratio,
            "axial_force": float(np.max(np.abs(f_load[:, j]))),
            "holding_current": hold_current,
        }
        if error is not None:
            settled = t >= t[0] + thresholds.settling
            figures["tracking_error"] = float(np.max(np.abs(error[settled, j]))) if settled.any() else 0.0
        legs[leg] = figures
    worst = {}
    for key in legs[LEGS[0]]:
        values = [legs[leg][key] for leg in LEGS]
        worst[key] = None if any(v is None for v in values) else max(values)
    legs["worst"] = worst
    return legs


def _checks(candidate, params, worst, thresholds, tolerance: float) -> list[Check]:
    motor, screw = candidate.motor, candidate.screw
    grace = 1.0 + tolerance
    max_speed = motor.max_speed if motor.max_speed is not None else motor.no_load_speed
    checks = [
        Check("RMS torque (continuous)", worst["rms_torque"], grace * thresholds.rms_torque * motor.nominal_torque,
              "N.m"),
        Check("RMS current (continuous)", worst["rms_current"],
              grace * thresholds.rms_current * motor.nominal_current, "A"),
        Check("peak torque (intermittent)", worst["peak_torque"],
              grace * min(thresholds.peak_torque * motor.nominal_torque, motor.stall_torque), "N.m"),
        Check("peak voltage (supply)", worst["peak_voltage"], grace * thresholds.voltage * motor.supply_voltage, "V"),
        Check("peak speed", worst["peak_speed"], grace * thresholds.speed * max_speed, "rad/s"),
        Check("load/motor inertia ratio", load_inertia_ratio(candidate, params), thresholds.inertia_ratio, "1"),
        Check("screw speed (critical)", worst["screw_speed"], grace * screw.permissible_speed, "rad/s"),
        Check("axial force (buckling)", worst["axial_force"], grace * screw.permissible_axial_load, "N"),
    ]
    if worst["winding_temperature"] is not None:
        limit = motor.max_winding_temperature or thresholds.winding_temperature
        rise = worst["winding_temperature"] - motor.ambient_temperature
        checks.append(Check("winding temperature (repeated cycles)", rise,
                            grace * (limit - motor.ambient_temperature), "K rise"))
    if "tracking_error" in worst:
        checks.append(Check("tracking error after settling", worst["tracking_error"], thresholds.tracking_error, "m"))
    return checks


def _holding(candidate: Candidate) -> str:
    if candidate.screw.self_locking:
        return "self-locking: holds the end pose without current"
    return "back-drives: holding the end pose needs current"


def screen(candidate: Candidate, params: RobotParameters, forces: InverseDynamics,
           thresholds: Thresholds | None = None) -> Sizing:
    """Figures and checks from the force profile alone, vectorized over the samples.

    The drive follows the reference exactly: motor speed and acceleration from the nut's, torque
    from the load (with the drive's power-flow blend), rotating inertia and friction, current
    torque / k, voltage R i + k w at 25 degC. The limits are widened by the screening tolerance.
    """
    thresholds = thresholds or Thresholds()
    motor, screw, gear = candidate.motor, candidate.screw, candidate.gear
    drive = Drive(motor, screw, gear)
    c = drive.travel_per_radian
    speed, acceleration, f_load = forces.lambda_dot / c, forces.lambda_ddot / c, forces.f10
    forward = c / (screw.efficiency * gear.efficiency)
    backward = c * screw.back_efficiency * gear.efficiency
    weight = _flow_weight(f_load, speed)
    torque = (f_load * (weight * forward + (1 - weight) * backward) + drive.inertia * acceleration
              + motor.viscous_friction * speed + motor.coulomb_friction * np.tanh(speed / COULOMB_SPEED))
    current = torque / motor.torque_constant
    voltage = motor.resistance * current + motor.torque_constant * speed
    t = forces.trajectory.time
    legs = _figures(candidate, t, torque, current, speed, voltage, f_load, voltage * current,
                    f_load * forces.lambda_dot, thresholds)
    checks = _checks(candidate, params, legs["worst"], thresholds, thresholds.screening_tolerance)
    return Sizing(candidate, "screening", legs, checks, _holding(candidate))


def size_from_cosimulation(candidate: Candidate, params: RobotParameters, columns: dict,
                           thresholds: Thresholds | None = None) -> Sizing:
    """Figures and checks from a co-simulation's time series (``CosimResult.columns``)."""
    thresholds = thresholds or Thresholds()

    def stack(name):
        return np.column_stack([np.asarray(columns[f"{name}_{leg}"]) for leg in LEGS])

    t = np.asarray(columns["t"])
    legs = _figures(candidate, t, stack("torque"), stack("current"), stack("speed"), stack("u"),
                    stack("f10"), stack("power_electrical"), stack("power_mechanical"), thresholds,
                    error=stack("error"))
    checks = _checks(candidate, params, legs["worst"], thresholds, 0.0)
    return Sizing(candidate, "co-simulation", legs, checks, _holding(candidate))
