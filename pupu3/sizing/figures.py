"""The figures and checks of one candidate drive, from sampled torque, current, speed and voltage.

A candidate is a (motor, screw, gear) triple driving all three legs. Its figures per actuator
(:class:`LegFigures`) and for the worst actuator come from a co-simulation's time series (the
confirmation, :func:`size_from_cosimulation`) or, for screening, from the force profile alone
(:mod:`pupu3.sizing.screening`). Every check has a value, a limit, a margin ``1 - value / limit``
and pass/fail; the limits come from the motor and screw data and from :class:`Thresholds`.

Duty cycle (:mod:`pupu3_model.cycles`): a closed cycle, or a one-way trajectory followed by an
optional dwell at its end pose (holding), repeated N times or continuously. RMS figures are over
the whole cycle; the winding temperature is the hottest after N cycles from ambient, or the
thermal model's periodic steady state. Every name is the quantity table's (``docs/glossary.md``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from motor_models import Amplifier, DCMotor, Gear, Gearhead, LeadScrew
from motor_models.components import bus_voltage_after, largest_braking_energy, longest_stretch_above
from motor_models.drive import power_flow_weight
from motor_models.screw import l10_life_hours, mean_cubic_load, sliding_speed
from motor_models.thermal import periodic_winding_temperature
from pupu3_model import LEGS, RobotParameters

from ..cosim.summary import cycle_rms, electrical_energy, max_settled

LIFE_CAP = 1e9
"""[h] a screw life or safety factor beyond this is reported as this: the screw hardly turns or
carries nothing (an infinity is no number JSON or Parquet hold)."""


def regenerated_energy(t: np.ndarray, voltage: np.ndarray, current: np.ndarray) -> float:
    """[J] energy the drive returns to the supply per cycle: the negative part of u i, integrated
    as :func:`pupu3.cosim.summary.electrical_energy` integrates the whole."""
    voltage, current = np.asarray(voltage), np.asarray(current)
    power = voltage[1:] * 0.5 * (current[1:] + current[:-1])
    return max(0.0, float(-np.sum(np.minimum(power, 0.0) * np.diff(t))))


@dataclass(frozen=True)
class Thresholds:
    """Sizing limits, with their defaults.

    - ``limit_rms_torque``, ``limit_rms_current``: RMS torque and current at most these fractions
      of the nominal (max continuous) figures;
    - ``limit_peak_torque``: peak torque at most this multiple of the nominal torque (the
      intermittent area), and never above the stall torque at the supply;
    - ``limit_voltage``: peak terminal voltage at most this fraction of the supply (headroom for
      the loop);
    - ``limit_speed``: peak motor speed at most this fraction of the max permissible speed (the
      no-load speed at the supply when the sheet gives none);
    - ``limit_inertia_ratio``: load-to-motor inertia ratio at most this (about 10; under 5 for
      precise positioning);
    - ``limit_tracking_error`` [m]: max tracking error after the settling time (co-simulation);
    - ``limit_temperature_winding`` [degC]: used when the sheet gives no max winding temperature;
    - ``limit_screw_life`` [h]: the L10 life a ball screw must reach at this duty (HIWIN; 20,000 h,
      about ten years of one shift), a minimum;
    - ``limit_static_safety``: the least static safety factor C0a / F_max (THK: 2 without vibration
      or impact, 5 with them), a minimum;
    - ``operating_factor``: HIWIN's f_p on the mean load in the life (1.1-1.2 without impact);
    - ``bus_capacitance`` [F]: the capacitance on the supply bus that takes the energy the three
      drives return while braking (the maxon amplifiers pass it to the supply);
    - ``brake_resistor_fitted``: a shunt (brake resistor) is fitted where the braking energy would lift
      the bus above the amplifier's supply limit, and its resistance and power are reported
      (True), or the bus voltage is checked against that limit (False);
    - ``thrust_bearing``: the screw has its own thrust bearing (True), or is coupled straight to
      the gearhead, whose output bearing then carries the axial load (False, checked);
    - ``dwell`` [s]: holding time at the end pose between repeated cycles of a one-way motion (a
      closed cycle's rests are its own segments);
    - ``repeat``: how many cycles the thermal figures cover from ambient (None: continuous duty,
      the periodic steady state);
    - ``screening_tolerance``: screening passes a candidate whose figures exceed a limit by at most
      this fraction, so that it never rejects one the co-simulation would pass.
    """

    limit_rms_torque: float = 1.0
    limit_rms_current: float = 1.0
    limit_peak_torque: float = 3.0
    limit_voltage: float = 0.95
    limit_speed: float = 1.0
    limit_inertia_ratio: float = 10.0
    limit_tracking_error: float = 1e-4
    limit_temperature_winding: float = 100.0
    limit_screw_life: float = 20000.0
    limit_static_safety: float = 2.0
    operating_factor: float = 1.2
    bus_capacitance: float = 1e-3
    brake_resistor_fitted: bool = True
    thrust_bearing: bool = False
    dwell: float = 0.0
    repeat: int | None = None
    screening_tolerance: float = 0.15


@dataclass(frozen=True)
class Check:
    """One sizing check: ``value`` of ``quantity`` against ``limit`` (same ``unit``). ``bound`` "at
    most": ``margin`` = 1 - value / limit, ``passed`` = value <= limit; "at least" (a life, a
    safety factor): ``margin`` = 1 - limit / value, ``passed`` = value >= limit."""

    check: str
    quantity: str
    value: float
    limit: float
    unit: str
    bound: str = "at most"
    margin: float = field(init=False)
    passed: bool = field(init=False)

    def __post_init__(self) -> None:
        if self.bound == "at least":  # a minimum (a life, a safety factor): margin = 1 - limit / value
            margin = 1.0 - self.limit / self.value if self.value > 0 else -1.0
            object.__setattr__(self, "margin", margin if math.isfinite(margin) else 1.0)
            object.__setattr__(self, "passed", bool(self.value >= self.limit))
            return
        # a limit of zero or less (an ambient at the winding's limit) leaves no margin to speak of
        margin = 1.0 - self.value / self.limit if self.limit > 0 else (0.0 if self.value <= self.limit else -1.0)
        object.__setattr__(self, "margin", margin)
        object.__setattr__(self, "passed", bool(self.value <= self.limit))


@dataclass(frozen=True)
class Candidate:
    """A motor, screw and gear driving every leg, and optionally the catalog gearhead that is the
    gear (its limits checked) and the servo amplifier feeding each motor."""

    motor: DCMotor
    screw: LeadScrew
    gear: Gear = field(default_factory=Gear)
    gearhead: Gearhead | None = None
    amplifier: Amplifier | None = None

    def __post_init__(self) -> None:
        if self.gearhead is not None:
            object.__setattr__(self, "gear", self.gearhead.gear)

    @property
    def label(self) -> str:
        gear = (f" / {self.gearhead.name}" if self.gearhead is not None
                else "" if self.gear.ratio == 1.0 else f" / gear {self.gear.ratio:g}")
        amplifier = f" / {self.amplifier.name}" if self.amplifier is not None else ""
        return f"{self.motor.name} + {self.screw.name}{gear}{amplifier}"

    def to_json(self) -> dict:
        return {"candidate": self.label, "motor": self.motor.name, "screw": self.screw.name, "gear": self.gear,
                "gearhead": None if self.gearhead is None else self.gearhead.name,
                "amplifier": None if self.amplifier is None else self.amplifier.name}


@dataclass(frozen=True)
class BusFigures:
    """The supply bus the three drives share, when they brake (SI units; names in the glossary).

    ``energy_braking`` [J]: the most energy the three return together in one stretch;
    ``voltage_bus_peak`` [V]: the bus voltage once the bus capacitance has taken it;
    ``power_regenerative_bus`` [W]: the largest power the three return together;
    ``brake_resistor`` [Ohm]: the largest shunt resistance that holds the bus at the amplifier's
    supply limit at that power, V_max^2 / P, where the capacitance alone would let the bus rise
    above that limit (None: no amplifier, or no shunt needed);
    ``power_brake_resistor`` [W]: the mean power the drives return over the cycle, what such a
    shunt dissipates (an upper bound: the capacitance takes some of it).
    """

    energy_braking: float
    voltage_bus_peak: float
    power_regenerative_bus: float
    brake_resistor: float | None
    power_brake_resistor: float


def bus_figures(candidate: Candidate, t: np.ndarray, p_el: np.ndarray, thresholds: Thresholds,
                period: float) -> BusFigures:
    """:class:`BusFigures` from the three drives' electrical power (N, 3) [W] at ``t`` [s]; the
    bus at the motors' supply voltage, ``period`` [s] the cycle's."""
    total = np.sum(p_el, axis=1)
    energy = largest_braking_energy(t, total)
    supply = candidate.motor.supply_voltage
    regenerative = float(max(0.0, -np.min(total)))
    returned = float(np.sum(np.minimum(0.5 * (total[1:] + total[:-1]), 0.0) * np.diff(t)))
    limit = candidate.amplifier.supply_max if candidate.amplifier is not None else None
    peak = bus_voltage_after(energy, supply, thresholds.bus_capacitance)
    needed = limit is not None and regenerative > 0.0 and peak > limit
    return BusFigures(energy_braking=energy, voltage_bus_peak=peak, power_regenerative_bus=regenerative,
                      brake_resistor=limit**2 / regenerative if needed else None,
                      power_brake_resistor=-returned / period)


@dataclass(frozen=True)
class LegFigures:
    """One actuator's figures over the duty cycle (SI units; names and units in the glossary)."""

    peak_torque: float
    peak_screw_torque: float
    rms_torque: float
    peak_current: float
    rms_current: float
    peak_speed: float
    peak_voltage: float
    peak_power_electrical: float
    peak_power_mechanical: float
    energy_per_cycle: float
    temperature_winding_peak: float | None
    peak_screw_speed: float
    peak_axial_force: float
    holding_current: float
    energy_regenerated: float = 0.0
    peak_power_regenerative: float = 0.0
    peak_sliding_speed: float | None = None
    peak_nut_pressure: float | None = None
    peak_pv: float | None = None
    peak_power_screw_loss: float = 0.0
    screw_life: float | None = field(default=None, metadata={"worst": min})
    static_safety_factor: float | None = field(default=None, metadata={"worst": min})
    rms_screw_torque: float = 0.0
    peak_current_duration: float | None = None
    max_tracking_error_settled: float | None = None

    @classmethod
    def worst_of(cls, legs: Mapping[str, LegFigures]) -> LegFigures:
        """Figure by figure, the worst over the legs: the largest, or the smallest for a life and a
        safety factor (None where a leg has none)."""
        values = {}
        for item in dataclasses.fields(cls):
            column = [getattr(legs[leg], item.name) for leg in LEGS]
            values[item.name] = None if any(v is None for v in column) else item.metadata.get("worst", max)(column)
        return cls(**values)


@dataclass(frozen=True)
class Sizing:
    """Figures and checks of a candidate: per leg, the worst leg, and pass/fail."""

    candidate: Candidate
    source: str  # "screening" or "co-simulation"
    legs: Mapping[str, LegFigures]
    worst: LegFigures
    checks: tuple[Check, ...]
    holding: str  # how the screw holds the end pose
    bus: BusFigures | None = None
    passed: bool = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "passed", all(check.passed for check in self.checks))

    @property
    def failed(self) -> list[Check]:
        return [check for check in self.checks if not check.passed]

    def check(self, quantity: str) -> Check | None:
        """The check that judges ``quantity``, or None."""
        return next((c for c in self.checks if c.quantity == quantity), None)

    def to_json(self) -> dict:
        return {**self.candidate.to_json(), "source": self.source, "passed": self.passed, "holding": self.holding,
                "legs": dict(self.legs), "worst": self.worst, "bus": self.bus, "checks": list(self.checks)}


def moved_mass(params: RobotParameters) -> float:
    """Mass one actuator moves [kg]: its nut, crosses and leg, and a third of the platform."""
    return params.m1 + params.m2 + params.m3 + params.m4 + params.mp / 3.0


def load_inertia_ratio(candidate: Candidate, params: RobotParameters) -> float:
    """(J_screw + m (lead / 2 pi)^2) / N^2 + J_gear over the rotor inertia (the usual
    reflected-inertia rule of lead-screw sizing; docs/sizing.md)."""
    screw, gear = candidate.screw, candidate.gear
    load = (screw.inertia + moved_mass(params) * (screw.lead / (2 * math.pi)) ** 2) / gear.ratio**2 + gear.inertia
    return load / candidate.motor.rotor_inertia


def holding_torque(candidate: Candidate, f_load: float) -> float:
    """Least motor torque [N m] that holds the nut against ``f_load`` at rest: |F| lead
    eta_back eta_gear / (2 pi N), 0 if self-locking."""
    c = candidate.screw.lead / (2 * math.pi * candidate.gear.ratio)
    return abs(f_load) * c * candidate.screw.back_efficiency * candidate.gear.efficiency


def screw_torque(candidate: Candidate, f_load: np.ndarray, motor_speed: np.ndarray) -> np.ndarray:
    """Torque at the screw shaft the load asks for [N m]: F lead / (2 pi eta) where the motor
    drives the load, F lead eta_low / (2 pi) where the load moves with its force (eta_low the
    screw's lowering efficiency: negative for a self-locking screw), blended as the drive does
    (:func:`motor_models.drive.power_flow_weight`)."""
    screw = candidate.screw
    weight = power_flow_weight(f_load, motor_speed)
    return f_load * screw.lead / (2 * math.pi) * (weight / screw.efficiency + (1 - weight) * screw.lowering_efficiency)


def leg_figures(candidate: Candidate, t: np.ndarray, torque: np.ndarray, current: np.ndarray, speed: np.ndarray,
                voltage: np.ndarray, f_load: np.ndarray, p_el: np.ndarray, p_mech: np.ndarray,
                thresholds: Thresholds, error: np.ndarray | None = None) -> dict[str, LegFigures]:
    """Per-leg figures from (N, 3) arrays (motor torque [N m], current [A], speed [rad/s],
    voltage [V], nut force [N], powers [W], tracking error [m]); shared by screening and the
    co-simulation sizing."""
    motor, gear, screw = candidate.motor, candidate.gear, candidate.screw
    legs = {}
    dwell = thresholds.dwell
    screw_torques = screw_torque(candidate, f_load, speed)  # all legs in one call
    sliding = sliding_speed(speed / gear.ratio, screw.lead, screw.pitch_diameter)
    area = None if screw.dynamic_load else screw.nut_bearing_area  # a sliding nut's, when known
    for j, leg in enumerate(LEGS):
        hold_torque = holding_torque(candidate, f_load[-1, j])
        hold_current = hold_torque / motor.torque_constant
        at_screw = screw_torques[:, j]
        legs[leg] = LegFigures(
            peak_torque=float(np.max(np.abs(torque[:, j]))),
            peak_screw_torque=float(np.max(np.abs(at_screw))),
            rms_torque=cycle_rms(torque[:, j], t, dwell, hold_torque),
            peak_current=float(np.max(np.abs(current[:, j]))),
            rms_current=cycle_rms(current[:, j], t, dwell, hold_current),
            peak_speed=float(np.max(np.abs(speed[:, j]))),
            peak_voltage=float(np.max(np.abs(voltage[:, j]))),
            peak_power_electrical=float(np.max(np.abs(p_el[:, j]))),
            peak_power_mechanical=float(np.max(np.abs(p_mech[:, j]))),
            energy_per_cycle=electrical_energy(t, voltage[:, j], current[:, j]) + motor.resistance * hold_current**2
            * dwell,
            temperature_winding_peak=periodic_winding_temperature(motor, t, current[:, j], dwell, hold_current,
                                                                  repeat=thresholds.repeat),
            peak_screw_speed=float(np.max(np.abs(speed[:, j]))) / gear.ratio,
            peak_axial_force=float(np.max(np.abs(f_load[:, j]))),
            holding_current=hold_current,
            peak_sliding_speed=None if screw.dynamic_load else float(np.max(sliding[:, j])),
            peak_nut_pressure=None if area is None else float(np.max(np.abs(f_load[:, j]))) / area,
            peak_pv=None if area is None else float(np.max(np.abs(f_load[:, j]) / area * sliding[:, j])),
            peak_power_screw_loss=float(max(0.0, np.max(at_screw * speed[:, j] / gear.ratio - p_mech[:, j]))),
            energy_regenerated=regenerated_energy(t, voltage[:, j], current[:, j]),
            peak_power_regenerative=float(max(0.0, -np.min(p_el[:, j]))),
            screw_life=None if not screw.dynamic_load else min(LIFE_CAP, l10_life_hours(
                screw.dynamic_load, *mean_cubic_load(f_load[:, j], speed[:, j] / gear.ratio, t, dwell),
                thresholds.operating_factor)),
            static_safety_factor=None if not screw.static_load else screw.static_load / max(
                float(np.max(np.abs(f_load[:, j]))), screw.static_load / LIFE_CAP),
            rms_screw_torque=cycle_rms(at_screw, t, dwell, hold_torque * gear.ratio / gear.efficiency),
            peak_current_duration=None if candidate.amplifier is None else longest_stretch_above(
                t, current[:, j], candidate.amplifier.continuous_current),
            max_tracking_error_settled=None if error is None else max_settled(error[:, j], t),
        )
    return legs


def checks(candidate: Candidate, params: RobotParameters, worst: LegFigures, thresholds: Thresholds,
           tolerance: float, tracking: bool, bus: BusFigures | None = None) -> tuple[Check, ...]:
    """Every sizing check of the worst leg's figures; limits widened by ``tolerance`` (screening)."""
    motor, screw = candidate.motor, candidate.screw
    grace = 1.0 + tolerance
    max_speed = motor.max_speed if motor.max_speed is not None else motor.no_load_speed
    out = [
        Check("RMS torque (continuous)", "rms_torque", worst.rms_torque,
              grace * thresholds.limit_rms_torque * motor.nominal_torque, "N.m"),
        Check("RMS current (continuous)", "rms_current", worst.rms_current,
              grace * thresholds.limit_rms_current * motor.nominal_current, "A"),
        Check("peak torque (intermittent)", "peak_torque", worst.peak_torque,
              grace * min(thresholds.limit_peak_torque * motor.nominal_torque, motor.stall_torque), "N.m"),
        Check("peak voltage (supply)", "peak_voltage", worst.peak_voltage,
              grace * thresholds.limit_voltage * motor.supply_voltage, "V"),
        Check("peak speed", "peak_speed", worst.peak_speed, grace * thresholds.limit_speed * max_speed, "rad/s"),
        Check("load/motor inertia ratio", "inertia_ratio", load_inertia_ratio(candidate, params),
              thresholds.limit_inertia_ratio, "1"),
        Check("screw speed (critical)", "peak_screw_speed", worst.peak_screw_speed,
              grace * screw.permissible_speed, "rad/s"),
        Check("axial force (buckling)", "peak_axial_force", worst.peak_axial_force,
              grace * screw.permissible_axial_load, "N"),
    ]
    if worst.screw_life is not None:
        out.append(Check("screw L10 life (HIWIN)", "screw_life", worst.screw_life,
                         thresholds.limit_screw_life / grace, "h", bound="at least"))
    if worst.static_safety_factor is not None:
        out.append(Check("static safety C0a / F_max (THK)", "static_safety_factor", worst.static_safety_factor,
                         thresholds.limit_static_safety / grace, "1", bound="at least"))
    for name, quantity, limit, unit in (("nut sliding speed", "peak_sliding_speed", screw.max_sliding_speed, "m/s"),
                                        ("nut pressure", "peak_nut_pressure", screw.max_nut_pressure, "Pa"),
                                        ("nut PV", "peak_pv", screw.max_pv, "Pa.m/s")):
        figure = getattr(worst, quantity)
        if figure is not None and limit is not None:  # a sliding nut whose maker gives the limit
            out.append(Check(name, quantity, figure, grace * limit, unit))
    gearhead, amplifier = candidate.gearhead, candidate.amplifier
    if gearhead is not None:
        if gearhead.max_input_speed is not None:
            out.append(Check("gearhead input speed", "peak_speed", worst.peak_speed, grace * gearhead.max_input_speed,
                             "rad/s"))
        out += [Check("gearhead output torque (continuous)", "rms_screw_torque", worst.rms_screw_torque,
                      grace * gearhead.max_continuous_torque, "N.m"),
                Check("gearhead output torque (intermittent)", "peak_screw_torque", worst.peak_screw_torque,
                      grace * gearhead.max_intermittent_torque, "N.m")]
        if gearhead.max_axial_load is not None and not thresholds.thrust_bearing:
            out.append(Check("gearhead output bearing axial load", "peak_axial_force", worst.peak_axial_force,
                             grace * gearhead.max_axial_load, "N"))
    if amplifier is not None:
        supply = motor.supply_voltage
        out += [Check("amplifier supply (most)", "motor.supply_voltage", supply, amplifier.supply_max, "V"),
                Check("amplifier supply (least)", "motor.supply_voltage", supply, amplifier.supply_min, "V",
                      bound="at least"),
                Check("amplifier continuous current", "rms_current", worst.rms_current,
                      grace * amplifier.continuous_current, "A"),
                Check("amplifier peak current", "peak_current", worst.peak_current, grace * amplifier.peak_current,
                      "A"),
                Check("amplifier output voltage (PWM duty)", "peak_voltage", worst.peak_voltage,
                      grace * amplifier.max_output_voltage(supply), "V")]
        if worst.peak_current_duration is not None:
            out.append(Check("amplifier peak current duration", "peak_current_duration", worst.peak_current_duration,
                             grace * amplifier.peak_duration, "s"))
        if bus is not None and not thresholds.brake_resistor_fitted:
            out.append(Check("bus voltage when braking", "voltage_bus_peak", bus.voltage_bus_peak,
                             grace * amplifier.supply_max, "V"))
    if worst.temperature_winding_peak is not None:
        limit = motor.max_winding_temperature or thresholds.limit_temperature_winding
        out.append(Check("winding temperature (repeated cycles)", "temperature_rise_winding",
                         worst.temperature_winding_peak - motor.ambient_temperature,
                         grace * (limit - motor.ambient_temperature), "K"))
    if tracking and worst.max_tracking_error_settled is not None:
        out.append(Check("tracking error after settling", "max_tracking_error_settled",
                         worst.max_tracking_error_settled, thresholds.limit_tracking_error, "m"))
    return tuple(out)


def holding(candidate: Candidate) -> str:
    if candidate.screw.self_locking:
        return "self-locking: holds the end pose without current"
    return "back-drives: holding the end pose needs current"


def sizing_of(candidate: Candidate, params: RobotParameters, source: str, legs: dict[str, LegFigures],
              thresholds: Thresholds, tolerance: float, bus: BusFigures | None = None,
              worst: LegFigures | None = None) -> Sizing:
    """The :class:`Sizing` of per-leg figures: the worst leg (``worst`` when known) and its checks."""
    worst = worst or LegFigures.worst_of(legs)
    return Sizing(candidate, source, legs, worst,
                  checks(candidate, params, worst, thresholds, tolerance, tracking=source == "co-simulation", bus=bus),
                  holding(candidate), bus)


def size_from_cosimulation(candidate: Candidate, params: RobotParameters, columns: Mapping[str, np.ndarray],
                           thresholds: Thresholds | None = None) -> Sizing:
    """Figures and checks from a co-simulation's time series (``CosimResult.columns``)."""
    thresholds = thresholds or Thresholds()

    def stack(name):
        return np.column_stack([np.asarray(columns[f"{name}_{leg}"]) for leg in LEGS])

    t = np.asarray(columns["t"])
    legs = leg_figures(candidate, t, stack("torque"), stack("current"), stack("speed"), stack("u"), stack("f10"),
                       stack("power_electrical"), stack("power_mechanical"), thresholds, error=stack("error"))
    bus = bus_figures(candidate, t, stack("power_electrical"), thresholds, float(t[-1] - t[0]) + thresholds.dwell)
    return sizing_of(candidate, params, "co-simulation", legs, thresholds, 0.0, bus)
