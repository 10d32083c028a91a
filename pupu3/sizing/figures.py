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
import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from motor_models import Amplifier, DCMotor, Gear, Gearhead, LeadScrew
from motor_models.catalog import Brake
from motor_models.components import Supply, bus_voltage_after, longest_stretch_above
from motor_models.drive import Drive, efficiency_factor
from motor_models.sampled import held_sum, longest_stretch
from motor_models.screw import l10_life_hours, mean_cubic_load, sliding_speed
from motor_models.thermal import periodic_winding_temperatures
from pupu3_model import LEGS, RobotParameters

from ..cosim.summary import StopContact, cycle_rms, held_power, max_settled, stop_contacts
from .reserves import Reserves, reserved

LIFE_CAP = 1e9
"""[h] a screw life or safety factor beyond this is reported as this: the screw hardly turns or
carries nothing (an infinity is no number JSON or Parquet hold)."""


@dataclass(frozen=True)
class Thresholds:
    """Sizing limits, with their defaults.

    - ``limit_rms_torque``, ``limit_rms_current``: RMS torque and current at most these fractions
      of the nominal (max continuous) figures;
    - ``limit_peak_torque``: peak torque at most this multiple of the nominal torque (the
      intermittent area), and never above the stall torque at the supply;
    - ``limit_voltage``: peak terminal voltage at most this fraction of the supply (the loop's
      headroom is the ``peak_voltage`` reserve);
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
    - ``screening_tolerance``: screening keeps for the co-simulation a candidate whose figures
      exceed a limit by at most this fraction, so that it never rejects one the co-simulation
      would pass; never shown as a limit or a margin (:meth:`Check.within`);
    - ``reserves``: each check's reserve on its maker's limit (:class:`~pupu3.sizing.reserves.Reserves`);
    - ``holding_required``: the nuts must hold the worst pose with the amplifier off (a
      self-locking screw, the motor's friction, or a holding brake), checked (True), or not (False:
      an axis that carries no load at rest, or another brake).
    """

    limit_rms_torque: float = 1.0
    limit_rms_current: float = 1.0
    limit_peak_torque: float = 3.0
    limit_voltage: float = 1.0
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
    reserves: Reserves = field(default_factory=Reserves)
    holding_required: bool = True


@dataclass(slots=True)  # not frozen: screening makes tens of thousands, and frozen ones cost twice as much
class Check:
    """One sizing check: ``value`` of ``quantity`` against ``limit``, the maker's ``limit_maker``
    with the check's ``reserve`` (:func:`~pupu3.sizing.reserves.reserved`; same ``unit``), the
    reserve's key in ``[reserves]`` being ``reserve_key``. ``bound`` "at most": ``margin`` =
    1 - value / limit, ``passed`` = value <= limit; "at least" (a life, a safety factor): ``margin``
    = 1 - limit / value, ``passed`` = value >= limit. Margins are always against ``limit``."""

    check: str
    quantity: str
    value: float
    limit_maker: float
    unit: str
    bound: str = "at most"
    reserve: float = 0.0
    reserve_key: str = ""
    limit: float = field(init=False)
    margin: float = field(init=False)
    passed: bool = field(init=False)

    def __post_init__(self) -> None:
        self.limit = limit = reserved(self.limit_maker, self.reserve, self.bound)
        if self.bound == "at least":  # a minimum (a life, a safety factor): margin = 1 - limit / value
            margin = 1.0 - limit / self.value if self.value > 0 else -1.0
            self.margin = margin if math.isfinite(margin) else 1.0
            self.passed = bool(self.value >= limit)
            return
        # a limit of zero or less (an ambient at the winding's limit) leaves no margin to speak of
        self.margin = 1.0 - self.value / limit if limit > 0 else (0.0 if self.value <= limit else -1.0)
        self.passed = bool(self.value <= limit)

    def within(self, tolerance: float) -> bool:
        """Whether the value is within ``limit`` widened by ``tolerance`` (a fraction): what
        screening keeps for the co-simulation. Never shown as a limit."""
        if self.bound == "at least":
            return bool(self.value * (1.0 + tolerance) >= self.limit)
        return bool(self.value <= self.limit * (1.0 + tolerance)) if self.limit > 0 else self.passed


@dataclass(frozen=True)
class Candidate:
    """A motor, screw and gear driving every leg, and optionally the catalog gearhead that is the
    gear (its limits checked) and the servo amplifier feeding each motor."""

    motor: DCMotor
    screw: LeadScrew
    gear: Gear = field(default_factory=Gear)
    gearhead: Gearhead | None = None
    amplifier: Amplifier | None = None
    brake: Brake | None = None  # a holding brake on the motor, checked where the screw back-drives
    supply: Supply | None = None  # the bus's supply (None: pupu3's assumed one at the motor's voltage)
    unconfirmed: bool = False  # a motor-gearhead pair the maker's combination table does not list

    def __post_init__(self) -> None:
        if self.gearhead is not None:
            object.__setattr__(self, "gear", self.gearhead.gear)

    @property
    def bus_supply(self) -> Supply:
        """The supply of the bus: ``supply``, or pupu3's assumed one at the motor's nominal voltage."""
        return self.supply if self.supply is not None else default_supply(self.motor.supply_voltage)

    @property
    def label(self) -> str:
        gear = (f" / {self.gearhead.name}" if self.gearhead is not None
                else "" if self.gear.ratio == 1.0 else f" / gear {self.gear.ratio:g}")
        amplifier = f" / {self.amplifier.name}" if self.amplifier is not None else ""
        # part of the label, so that the pair is marked wherever the candidate is named
        unconfirmed = f" {UNCONFIRMED}" if self.unconfirmed else ""
        return f"{self.motor.name} + {self.screw.name}{gear}{amplifier}{unconfirmed}"

    def to_json(self) -> dict:
        return {"candidate": self.label, "motor": self.motor.name, "screw": self.screw.name, "gear": self.gear,
                "gearhead": None if self.gearhead is None else self.gearhead.name,
                "amplifier": None if self.amplifier is None else self.amplifier.name,
                "brake": None if self.brake is None else self.brake.name, "supply": self.bus_supply.name,
                "combination": None if self.gearhead is None else "unconfirmed" if self.unconfirmed else "listed"}


UNCONFIRMED = "[unconfirmed pair]"
"""How a candidate whose motor-gearhead pair the maker's combination table does not list is
marked, in its label and so wherever it is named (``pupu3 size --any-gearhead``)."""


@functools.cache
def default_supply(voltage: float) -> Supply:
    """:meth:`Supply.default_for` ``voltage`` [V], one object per voltage."""
    return Supply.default_for(voltage)


@dataclass(frozen=True)
class BusFigures:
    """The supply bus the three drives share, when they brake (SI units; names in the glossary).

    The supply (:class:`~motor_models.components.Supply`) takes no current back: what the drives
    return charges the bus capacitance until a brake resistor (shunt) burns it, and the bus must
    stay below ``voltage_bus_limit``, the lower of the supply's overvoltage threshold and the
    amplifier's supply maximum.

    ``energy_braking`` [J]: the most energy the three return together in one stretch;
    ``voltage_bus_peak`` [V]: the voltage that stretch would lift the bus to on its capacitance
    alone, without a brake resistor, from the supply's highest output (what a resistor prevents,
    not what the bus reaches with one);
    ``power_regenerative_bus`` [W]: the largest power the three return together;
    ``brake_resistor`` [Ohm]: the largest shunt resistance that holds the bus at
    ``voltage_bus_limit`` at that power, limit^2 / P, where the capacitance alone would let the bus
    rise above it (None: no shunt needed);
    ``power_brake_resistor`` [W]: the mean power the drives return over the cycle, what such a
    shunt dissipates (an upper bound: the capacitance gives back what it holds below the shunt's
    switch-on voltage);
    ``energy_drawn`` [J]: the energy per cycle the three draw from the bus where they motor (the
    positive part of their power together, the dwell's copper loss included): what the supply
    delivers when a brake resistor burns what they return;
    ``energy_net`` [J]: the same net of what they return (the three legs' ``energy_per_cycle``):
    what the supply delivers when the capacitance stores the returned energy for the next motoring;
    ``voltage_supply_max`` [V]: the supply's highest output, the bus at rest;
    ``voltage_bus_limit`` [V]: the highest the bus may reach;
    ``capacitance_bus`` [F]: the capacitance on the bus (the supply's own and ``bus_capacitance``);
    ``capacitance_needed`` [F]: the least capacitance that keeps the bus below its limit without a
    brake resistor, 2 E / (limit^2 - V_max^2) (None: the limit is not above the supply's output,
    and no capacitance helps).
    """

    energy_braking: float
    voltage_bus_peak: float
    power_regenerative_bus: float
    brake_resistor: float | None
    power_brake_resistor: float
    energy_drawn: float = 0.0
    energy_net: float = 0.0
    voltage_supply_max: float = 0.0
    voltage_bus_limit: float = 0.0
    capacitance_bus: float = 0.0
    capacitance_needed: float | None = 0.0

    @property
    def energy_supplied(self) -> float:
        """[J] what the supply delivers per cycle: ``energy_drawn`` where a brake resistor burns
        the returned energy, ``energy_net`` where the capacitance keeps it."""
        return self.energy_drawn if self.brake_resistor is not None else self.energy_net


def bus_flows(t: np.ndarray, power: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The shared bus of each of K drives from their legs' electrical power over each sample
    interval (N - 1, 3 K) [W] (:func:`~pupu3.cosim.summary.held_power`, as the energy per cycle
    counts it) at ``t`` [s], legs side by side: (the most energy returned in one stretch [J], the
    largest power returned [W], the energy returned over the cycle [J]), each (K,)."""
    total = np.sum(power.reshape(power.shape[0], -1, len(LEGS)), axis=2)
    returned = np.maximum(-total, 0.0) * np.diff(np.asarray(t, dtype=float))[:, None]
    regenerative = np.maximum(0.0, -np.min(total, axis=0))
    return np.atleast_1d(longest_stretch(returned)), regenerative, np.sum(returned, axis=0)


def bus_of(candidate: Candidate, energy: float, regenerative: float, returned: float, net: float,
           thresholds: Thresholds, period: float) -> BusFigures:
    """:class:`BusFigures` of one drive's :func:`bus_flows` and its three legs' net energy per
    cycle ``net`` [J]; ``period`` [s] the cycle's. The bus at rest sits at the supply's highest
    output; its limit is the lower of the supply's overvoltage threshold and the amplifier's
    supply maximum."""
    supply = candidate.bus_supply
    rest = supply.highest_output
    limit = supply.overvoltage_threshold
    if candidate.amplifier is not None:
        limit = min(limit, candidate.amplifier.supply_max)
    capacitance = thresholds.bus_capacitance + (supply.capacitance or 0.0)
    peak = bus_voltage_after(energy, rest, capacitance)
    needed = regenerative > 0.0 and peak > limit
    room = limit**2 - rest**2  # positive: a supply's threshold lies above its output, validated
    return BusFigures(energy_braking=energy, voltage_bus_peak=peak, power_regenerative_bus=regenerative,
                      brake_resistor=limit**2 / regenerative if needed else None,
                      power_brake_resistor=returned / period, energy_drawn=net + returned, energy_net=net,
                      voltage_supply_max=rest, voltage_bus_limit=limit, capacitance_bus=capacitance,
                      capacitance_needed=2.0 * energy / room if room > 0 else None)


def bus_figures(candidate: Candidate, t: np.ndarray, power: np.ndarray, net: float, thresholds: Thresholds,
                period: float) -> BusFigures:
    """:class:`BusFigures` from the three drives' electrical power over each sample interval
    (N - 1, 3) [W] at ``t`` [s] and their net energy per cycle ``net`` [J]; ``period`` [s] the
    cycle's."""
    energy, regenerative, returned = (float(flow[0]) for flow in bus_flows(t, power))
    return bus_of(candidate, energy, regenerative, returned, net, thresholds, period)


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
    temperature_winding_continuous: float | None = None

    @classmethod
    def worst_of(cls, legs: Mapping[str, LegFigures]) -> LegFigures:
        """Figure by figure, the worst over the legs: the largest, or the smallest for a life and a
        safety factor (None where a leg has none)."""
        values = {name: np.array([_number(getattr(legs[leg], name)) for leg in LEGS]) for name in FIGURES}
        return figures_of(worst_columns(values), 0, 1)[0]


def _number(value: float | None) -> float:
    return math.nan if value is None else value


FIGURES = tuple(item.name for item in dataclasses.fields(LegFigures))
OPTIONAL = frozenset(item.name for item in dataclasses.fields(LegFigures) if "None" in str(item.type))
"""The figures some drives do not have (no thermal data, a ball screw's sliding, no amplifier):
NaN in the columns, None in a :class:`LegFigures`."""
_SMALLEST = frozenset(item.name for item in dataclasses.fields(LegFigures) if item.metadata.get("worst") is min)


def worst_columns(values: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Of the figures of K drives (3 K columns, legs side by side: :func:`screw_figures` and
    :func:`motor_figures`), each drive's worst
    leg, figure by figure: (K,) arrays, NaN where a leg has none."""
    return {name: (np.min if name in _SMALLEST else np.max)(np.reshape(column, (-1, len(LEGS))), axis=1)
            for name, column in values.items()}


def figures_of(values: Mapping[str, np.ndarray], start: int, count: int) -> list[LegFigures]:
    """``count`` :class:`LegFigures` from columns ``start`` on of figure arrays (NaN: None)."""
    rows = np.column_stack([np.asarray(values[name], dtype=float)[start:start + count] for name in FIGURES]).tolist()
    for row in rows:
        for i in _OPTIONAL_AT:
            if row[i] != row[i]:  # NaN
                row[i] = None
    return [LegFigures(*row) for row in rows]


_OPTIONAL_AT = tuple(i for i, name in enumerate(FIGURES) if name in OPTIONAL)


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
    end_stops: tuple[StopContact, ...] = ()  # a co-simulation's contacts with the rails' end stops
    unchecked: tuple[Unchecked, ...] = ()  # the checks no source's limit allows (a gearhead's input speed)
    tolerance: float = 0.0  # screening's: how far past a limit a candidate is still co-simulated
    passed: bool = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "passed", all(check.passed for check in self.checks))

    @property
    def screened_in(self) -> bool:
        """Whether every check is within its limit widened by ``tolerance``: a screening kept for
        the co-simulation (for a co-simulation, :attr:`passed`)."""
        return all(check.within(self.tolerance) for check in self.checks)

    @property
    def failed(self) -> list[Check]:
        return [check for check in self.checks if not check.passed]

    def check(self, quantity: str) -> Check | None:
        """The check that judges ``quantity``, or None."""
        return next((c for c in self.checks if c.quantity == quantity), None)

    def to_json(self) -> dict:
        return {**self.candidate.to_json(), "source": self.source, "passed": self.passed, "holding": self.holding,
                "legs": dict(self.legs), "worst": self.worst, "bus": self.bus, "checks": list(self.checks),
                "unchecked": list(self.unchecked), "end_stops": list(self.end_stops)}


REFLECTED_MASS_SPACING = 10
"""Every how many samples of a motion the mass matrix is evaluated for the reflected mass: it
changes with the pose only, over tens of milliseconds."""


@dataclass(frozen=True)
class RobotLoads:
    """What the robot asks of every drive along a motion, whatever the drive (SI units).

    ``reflected_mass`` [kg]: the most mass a nut carries, the largest diagonal entry M_jj of the
    robot's actuator-space mass matrix (``f10 = M lambda_ddot + h``) over the motion's poses and
    the legs: what drive j's motor moves while the other two hold their nuts, as their position
    loops do (the row sums, the nuts accelerating alike, are smaller);
    ``static_force_max``, ``static_force_min`` [N]: the largest and smallest force f10 that holds
    a nut at rest (gravity, h at zero speed) over the poses and the legs: what a brake or a
    self-locking screw must hold when the amplifier is off.
    """

    reflected_mass: float
    static_force_max: float
    static_force_min: float

    @classmethod
    def along(cls, params: RobotParameters, lam: np.ndarray) -> RobotLoads:
        """Along the nut positions ``lam`` (N, 3) [m]."""
        from pupu3_model.mechanics import actuator_dynamics

        lam = np.asarray(lam, dtype=float)
        lam = np.concatenate([lam[::REFLECTED_MASS_SPACING], lam[-1:]])
        rest = np.zeros_like(lam)
        robot = actuator_dynamics(params, np.arange(len(lam), dtype=float), lam, rest, rest)
        return cls(float(np.max(np.diagonal(robot.mass_matrix, axis1=1, axis2=2))), float(np.max(robot.bias)),
                   float(np.min(robot.bias)))


def reflected_mass(params: RobotParameters, lam: np.ndarray) -> float:
    """[kg] :attr:`RobotLoads.reflected_mass` along the nut positions ``lam`` (N, 3) [m]."""
    return RobotLoads.along(params, lam).reflected_mass


def load_inertia_ratio(candidate: Candidate, mass: float) -> float:
    """(J_screw + m (lead / 2 pi)^2) / N^2 + J_gear over the rotor inertia, ``m`` [kg] the mass the
    nut carries (:func:`reflected_mass`; the usual reflected-inertia rule of lead-screw sizing,
    docs/sizing.md)."""
    screw, gear = candidate.screw, candidate.gear
    load = (screw.inertia + mass * (screw.lead / (2 * math.pi)) ** 2) / gear.ratio**2 + gear.inertia
    return load / candidate.motor.rotor_inertia


def holding_torque(candidate: Candidate, f_load: float) -> float:
    """Least motor torque [N m] that holds the nut against ``f_load`` at rest: |F| lead
    eta_back eta_gear / (2 pi N), 0 if self-locking."""
    c = candidate.screw.lead / (2 * math.pi * candidate.gear.ratio)
    return abs(f_load) * c * candidate.screw.back_efficiency * candidate.gear.efficiency


def screw_torque(screw: LeadScrew | ActuatorColumns, f_load: np.ndarray, motor_speed: np.ndarray) -> np.ndarray:
    """Torque at the screw shaft the load asks for [N m]: F lead / (2 pi eta) where the motor
    drives the load, F lead eta_low / (2 pi) where the load moves with its force (eta_low the
    screw's lowering efficiency: negative for a self-locking screw), F lead / (2 pi) where the
    nut is held: the power flow's rule of the drive (:func:`motor_models.drive.efficiency_factor`).
    ``screw`` a screw, or columns of them."""
    factor = efficiency_factor(f_load, np.sign(motor_speed), 1.0 / screw.efficiency, screw.lowering_efficiency)
    return f_load * screw.lead / (2 * math.pi) * factor


@dataclass(frozen=True)
class ActuatorColumns:
    """The figures' parameters, one column per actuator: each candidate's three legs side by
    side (columns 3 k to 3 k + 2 for candidate k), as (M,) arrays; NaN where a part lacks a
    figure (a ball screw's pitch diameter, a rating the catalog does not give, no amplifier)."""

    motors: tuple[DCMotor, ...]
    gear_ratio: np.ndarray
    gear_efficiency: np.ndarray
    lead: np.ndarray
    efficiency: np.ndarray
    lowering_efficiency: np.ndarray
    back_efficiency: np.ndarray
    torque_constant: np.ndarray
    resistance: np.ndarray
    sliding_diameter: np.ndarray  # [m] a sliding nut's pitch diameter (NaN for a ball screw)
    nut_bearing_area: np.ndarray  # [m^2] a sliding nut's, when known
    dynamic_load: np.ndarray
    static_load: np.ndarray
    continuous_current: np.ndarray  # [A] the amplifier's

    @classmethod
    def of(cls, candidates: Sequence[Candidate]) -> ActuatorColumns:
        def column(figure) -> np.ndarray:
            return np.repeat(np.array([_number(figure(c)) for c in candidates], dtype=float), len(LEGS))

        def sliding(figure):  # a sliding nut's figure: a screw without a dynamic load rating
            return column(lambda c: None if c.screw.dynamic_load else figure(c.screw))

        return cls(
            motors=tuple(c.motor for c in candidates for _ in LEGS),
            gear_ratio=column(lambda c: c.gear.ratio), gear_efficiency=column(lambda c: c.gear.efficiency),
            lead=column(lambda c: c.screw.lead), efficiency=column(lambda c: c.screw.efficiency),
            lowering_efficiency=column(lambda c: c.screw.lowering_efficiency),
            back_efficiency=column(lambda c: c.screw.back_efficiency),
            torque_constant=column(lambda c: c.motor.torque_constant), resistance=column(lambda c: c.motor.resistance),
            sliding_diameter=sliding(lambda screw: screw.pitch_diameter),
            nut_bearing_area=sliding(lambda screw: screw.nut_bearing_area),
            dynamic_load=column(lambda c: c.screw.dynamic_load or None),
            static_load=column(lambda c: c.screw.static_load or None),
            continuous_current=column(lambda c: None if c.amplifier is None else c.amplifier.continuous_current))


def holding_torques(columns: ActuatorColumns, end_force: np.ndarray) -> np.ndarray:
    """[N m] (M,) the least motor torque that holds each nut at rest against ``end_force`` (M,)
    [N]: |F| lead eta_back eta_gear / (2 pi N), 0 if self-locking."""
    c = columns
    return np.abs(end_force) * c.lead / (2 * math.pi * c.gear_ratio) * c.back_efficiency * c.gear_efficiency


def screw_figures(columns: ActuatorColumns, t: np.ndarray, f_load: np.ndarray, speed: np.ndarray,
                  p_mech: np.ndarray, thresholds: Thresholds) -> dict[str, np.ndarray]:
    """The figures of :class:`LegFigures` that do not depend on the motor, of each column of
    (N, M) arrays (nut force [N], motor speed [rad/s], mechanical power [W]): (M,) arrays, NaN
    where a column has none (a ball screw's sliding, a rating the catalog does not give)."""
    c = columns
    dwell = thresholds.dwell
    at_screw = screw_torque(c, f_load, speed)
    screw_speed = speed / c.gear_ratio
    force = np.abs(f_load)
    peak_force = np.max(force, axis=0)
    peak_speed = np.max(np.abs(speed), axis=0)
    sliding = sliding_speed(screw_speed, c.lead, c.sliding_diameter)  # NaN for a ball screw
    life = np.full(force.shape[1], math.nan)
    ball = np.isfinite(c.dynamic_load)
    if ball.any():
        mean_load, mean_speed = mean_cubic_load(force[:, ball], screw_speed[:, ball], t, dwell)
        life[ball] = np.minimum(LIFE_CAP, l10_life_hours(c.dynamic_load[ball], mean_load, mean_speed,
                                                         thresholds.operating_factor))
    hold_torque = holding_torques(c, f_load[-1])
    with np.errstate(invalid="ignore"):  # NaN where a part lacks the figure, by design
        return {
            "peak_screw_torque": np.max(np.abs(at_screw), axis=0),
            "peak_speed": peak_speed,
            "peak_power_mechanical": np.max(np.abs(p_mech), axis=0),
            "peak_screw_speed": peak_speed / c.gear_ratio,
            "peak_axial_force": peak_force,
            "peak_sliding_speed": np.max(sliding, axis=0),
            "peak_nut_pressure": peak_force / c.nut_bearing_area,
            "peak_pv": np.max(force * sliding, axis=0) / c.nut_bearing_area,
            "peak_power_screw_loss": np.maximum(0.0, np.max(at_screw * screw_speed - p_mech, axis=0)),
            "screw_life": life,
            "static_safety_factor": c.static_load / np.maximum(peak_force, c.static_load / LIFE_CAP),
            "rms_screw_torque": cycle_rms(at_screw, t, dwell, hold_torque * c.gear_ratio / c.gear_efficiency),
        }


def motor_figures(columns: ActuatorColumns, t: np.ndarray, torque: np.ndarray, current: np.ndarray,
                  voltage: np.ndarray, p_el: np.ndarray, hold_torque: np.ndarray, thresholds: Thresholds,
                  error: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The figures of :class:`LegFigures` that depend on the motor, of each column of (N, M)
    arrays (motor torque [N m], current [A], voltage [V], electrical power [W], tracking error
    [m]) and the :func:`holding_torques` (M,) [N m]: (M,) arrays, NaN where a column has none."""
    c = columns
    dwell = thresholds.dwell
    count = torque.shape[1]
    hold_current = hold_torque / c.torque_constant
    temperature = np.full(count, math.nan)
    by_object: dict[int, tuple[DCMotor, list[int]]] = {}
    for index, motor in enumerate(c.motors):  # by identity first: comparing motors by value costs
        by_object.setdefault(id(motor), (motor, []))[1].append(index)
    by_motor: dict[DCMotor, list[int]] = {}
    for motor, own in by_object.values():
        by_motor.setdefault(motor, []).extend(own)
    continuous = np.full(count, math.nan)
    for motor, own in by_motor.items():
        hottest = periodic_winding_temperatures(motor, t, current[:, own], dwell, hold_current[own],
                                                repeat=thresholds.repeat)
        if hottest is not None:
            temperature[own] = hottest
            # continuous duty's periodic state, always: a finite repeat from cold may stop short of it
            continuous[own] = hottest if thresholds.repeat is None else periodic_winding_temperatures(
                motor, t, current[:, own], dwell, hold_current[own])
    duration = np.full(count, math.nan)
    amplified = np.isfinite(c.continuous_current)
    if amplified.any():
        duration[amplified] = longest_stretch_above(t, current[:, amplified], c.continuous_current[amplified])
    settled = np.full(count, math.nan)
    if error is not None and (measured := max_settled(error, t)) is not None:
        settled[:] = measured
    power = held_power(voltage, current)
    return {
        "peak_torque": np.max(np.abs(torque), axis=0),
        "rms_torque": cycle_rms(torque, t, dwell, hold_torque),
        "peak_current": np.max(np.abs(current), axis=0),
        "rms_current": cycle_rms(current, t, dwell, hold_current),
        "peak_voltage": np.max(np.abs(voltage), axis=0),
        "peak_power_electrical": np.max(np.abs(p_el), axis=0),
        "energy_per_cycle": np.asarray(held_sum(power, t)) + c.resistance * hold_current**2 * dwell,
        "temperature_winding_peak": temperature,
        "temperature_winding_continuous": continuous,
        "holding_current": hold_current,
        # what the drive returns to the supply per cycle: the negative part of the same sum
        "energy_regenerated": np.maximum(0.0, -np.asarray(held_sum(np.minimum(power, 0.0), t))),
        "peak_power_regenerative": np.maximum(0.0, -np.min(p_el, axis=0)),
        "peak_current_duration": duration,
        "max_tracking_error_settled": settled,
    }


def leg_figures(candidate: Candidate, t: np.ndarray, torque: np.ndarray, current: np.ndarray, speed: np.ndarray,
                voltage: np.ndarray, f_load: np.ndarray, p_el: np.ndarray, p_mech: np.ndarray,
                thresholds: Thresholds, error: np.ndarray | None = None) -> dict[str, LegFigures]:
    """Per-leg figures of one candidate from (N, 3) arrays (motor torque [N m], current [A],
    speed [rad/s], voltage [V], nut force [N], powers [W], tracking error [m]): its
    :func:`screw_figures` and :func:`motor_figures`, by leg."""
    columns = ActuatorColumns.of([candidate])
    values = {**screw_figures(columns, t, f_load, speed, p_mech, thresholds),
              **motor_figures(columns, t, torque, current, voltage, p_el, holding_torques(columns, f_load[-1]),
                              thresholds, error)}
    return dict(zip(LEGS, figures_of(values, 0, len(LEGS)), strict=True))


def checks(candidate: Candidate, loads: RobotLoads, worst: LegFigures, thresholds: Thresholds,
           tracking: bool, bus: BusFigures | None = None,
           drive: tuple[Check, ...] | None = None) -> tuple[Check, ...]:
    """Every sizing check of the worst leg's figures, each against its maker's limit with its
    reserve. ``drive``: the :func:`drive_checks` when known (candidates that differ in the
    amplifier only share them)."""
    drive = drive if drive is not None else drive_checks(candidate, loads, worst, thresholds)
    out = list(drive) + amplifier_checks(candidate, worst, thresholds, bus)
    if tracking and worst.max_tracking_error_settled is not None:
        out.append(_check(thresholds, "tracking_error", "the controller's tracking error after settling",
                          "max_tracking_error_settled",
                          worst.max_tracking_error_settled, thresholds.limit_tracking_error, "m"))
    return tuple(out)


def _check(thresholds: Thresholds, key: str, name: str, quantity: str, value: float, limit_maker: float, unit: str,
           bound: str = "at most") -> Check:
    """A :class:`Check` with the reserve ``key`` of ``thresholds``."""
    return Check(name, quantity, value, limit_maker, unit, bound, getattr(thresholds.reserves, key), key)


def drive_checks(candidate: Candidate, loads: RobotLoads, worst: LegFigures,
                 thresholds: Thresholds) -> tuple[Check, ...]:
    """The checks of the motor, screw, gearhead, winding and holding, which no amplifier changes;
    ``loads`` the robot's along the motion."""
    motor, screw = candidate.motor, candidate.screw
    max_speed = motor.max_speed if motor.max_speed is not None else motor.no_load_speed

    def check(key, *rest, **bound):
        return _check(thresholds, key, *rest, **bound)

    out = [
        check("rms_torque", "RMS torque (continuous)", "rms_torque", worst.rms_torque,
              thresholds.limit_rms_torque * motor.nominal_torque, "N.m"),
        check("rms_current", "RMS current (continuous)", "rms_current", worst.rms_current,
              thresholds.limit_rms_current * motor.nominal_current, "A"),
        check("peak_torque", "peak torque (intermittent)", "peak_torque", worst.peak_torque,
              min(thresholds.limit_peak_torque * motor.nominal_torque, motor.stall_torque), "N.m"),
        check("peak_voltage", "peak voltage (motor's nominal)", "peak_voltage", worst.peak_voltage,
              thresholds.limit_voltage * motor.supply_voltage, "V"),
        check("peak_speed", "peak speed", "peak_speed", worst.peak_speed, thresholds.limit_speed * max_speed, "rad/s"),
        check("inertia_ratio", "load/motor inertia ratio", "inertia_ratio",
              load_inertia_ratio(candidate, loads.reflected_mass), thresholds.limit_inertia_ratio, "1"),
        check("screw_speed", "screw speed (critical)", "peak_screw_speed", worst.peak_screw_speed,
              screw.permissible_speed, "rad/s"),
        check("buckling", "axial force (buckling)", "peak_axial_force", worst.peak_axial_force,
              screw.permissible_axial_load, "N"),
    ]
    if worst.screw_life is not None:
        out.append(check("screw_life", "screw L10 life (HIWIN)", "screw_life", worst.screw_life,
                         thresholds.limit_screw_life, "h", bound="at least"))
    if worst.static_safety_factor is not None:
        out.append(check("static_safety", "static safety C0a / F_max (THK)", "static_safety_factor",
                         worst.static_safety_factor, thresholds.limit_static_safety, "1", bound="at least"))
    for key, name, quantity, limit, unit in (
            ("nut_sliding_speed", "nut sliding speed", "peak_sliding_speed", screw.max_sliding_speed, "m/s"),
            ("nut_pressure", "nut pressure", "peak_nut_pressure", screw.max_nut_pressure, "Pa"),
            ("nut_pv", "nut PV", "peak_pv", screw.max_pv, "Pa.m/s")):
        figure = getattr(worst, quantity)
        if figure is not None and limit is not None:  # a sliding nut whose maker gives the limit
            out.append(check(key, name, quantity, figure, limit, unit))
    gearhead = candidate.gearhead
    if gearhead is not None:
        if gearhead.max_input_speed is not None:
            assumed = " (the family's figure, assumed)" if "max_input_speed" in gearhead.assumed else ""
            out.append(check("gearhead_input_speed", f"gearhead input speed{assumed}", "peak_speed", worst.peak_speed,
                             gearhead.max_input_speed, "rad/s"))
        out += [check("gearhead_continuous_torque", "gearhead output torque (continuous)", "rms_screw_torque",
                      worst.rms_screw_torque, gearhead.max_continuous_torque, "N.m"),
                check("gearhead_intermittent_torque", "gearhead output torque (intermittent)", "peak_screw_torque",
                      worst.peak_screw_torque, gearhead.max_intermittent_torque, "N.m")]
        if gearhead.max_axial_load is not None and not thresholds.thrust_bearing:
            out.append(check("gearhead_axial_load", "gearhead output bearing axial load", "peak_axial_force",
                             worst.peak_axial_force, gearhead.max_axial_load, "N"))
    if worst.temperature_winding_peak is not None:
        limit = motor.max_winding_temperature or thresholds.limit_temperature_winding
        out.append(check("winding", "winding temperature rise", "temperature_rise_winding",
                         worst.temperature_winding_peak - motor.ambient_temperature,
                         limit - motor.ambient_temperature, "K"))
    held = holding_check(candidate, loads, thresholds)
    if held is not None:
        out.append(held)
    return tuple(out)


@dataclass(frozen=True)
class Unchecked:
    """A check that is not made because no source gives its limit: its ``check`` name, the
    ``quantity`` and ``value`` (in ``unit``) it would judge, and whose figure is missing."""

    check: str
    quantity: str
    value: float
    unit: str
    missing: str

    def describe(self, value: str | None = None) -> str:
        """In words; ``value`` as the caller shows it (default: SI)."""
        shown = value if value is not None else f"{self.value:.4g} {self.unit}"
        return f"{self.check}: not checked, no published limit for {self.missing} (its value {shown})"

    def to_json(self) -> str:
        return self.describe()


def unchecked_of(candidate: Candidate, worst: LegFigures, thresholds: Thresholds) -> tuple[Unchecked, ...]:
    """The checks a candidate's parts call for that no source's figure allows: a catalog
    gearhead without an input speed or an output bearing load (its bearing checked only without
    ``thrust_bearing``)."""
    gearhead = candidate.gearhead
    out = []
    if gearhead is not None:
        if gearhead.max_input_speed is None:
            out.append(Unchecked("gearhead input speed", "peak_speed", worst.peak_speed, "rad/s",
                                 f"the {gearhead.name}'s max input speed"))
        if gearhead.max_axial_load is None and not thresholds.thrust_bearing:
            out.append(Unchecked("gearhead output bearing axial load", "peak_axial_force", worst.peak_axial_force,
                                 "N", f"the {gearhead.name}'s output bearing"))
    return tuple(out)


def amplifier_checks(candidate: Candidate, worst: LegFigures, thresholds: Thresholds,
                     bus: BusFigures | None) -> list[Check]:
    """The checks of the servo amplifier (none without one) and of the bus it feeds."""
    motor, amplifier = candidate.motor, candidate.amplifier
    out: list[Check] = []
    if amplifier is not None:
        supply = candidate.bus_supply

        def check(key, *rest, **bound):
            return _check(thresholds, key, *rest, **bound)

        # the supply range is the amplifier's absolute rating: no reserve, nothing a margin could absorb;
        # the supply's output anywhere in its tolerance must lie within it
        out += [Check("amplifier supply (most)", "voltage_supply_max", supply.highest_output, amplifier.supply_max,
                      "V"),
                Check("amplifier supply (least)", "voltage_supply_min", supply.voltage * (1.0 - supply.tolerance),
                      amplifier.supply_min, "V", bound="at least"),
                check("amplifier_continuous_current", "amplifier continuous current", "rms_current",
                      worst.rms_current, amplifier.continuous_current, "A"),
                check("amplifier_peak_current", "amplifier peak current", "peak_current", worst.peak_current,
                      amplifier.peak_current, "A"),
                check("amplifier_output_voltage", "amplifier output voltage (PWM duty)", "peak_voltage",
                      worst.peak_voltage, amplifier.max_output_voltage(motor.supply_voltage), "V")]
        if worst.peak_current_duration is not None:
            out.append(check("amplifier_peak_duration", "amplifier peak current duration", "peak_current_duration",
                             worst.peak_current_duration, amplifier.peak_duration, "s"))
    if bus is not None and not thresholds.brake_resistor_fitted:
        # no shunt: the bus capacitance alone must take the largest braking stretch below the bus's limit
        out.append(_check(thresholds, "bus_voltage", "bus voltage when braking", "voltage_bus_peak",
                          bus.voltage_bus_peak, bus.voltage_bus_limit, "V"))
    return out


_LOAD_BANDS: dict[tuple, tuple[float, float]] = {}
"""(screw, gear, force) -> the holding band's load part: the same for every motor."""


def unpowered_holding_torque(candidate: Candidate, loads: RobotLoads) -> float:
    """[N m] at the motor shaft, the least torque a brake must add so that the nut holds at the
    worst pose with the amplifier off (0: the screw's holding band, with the motor's own static
    friction, holds it): :meth:`motor_models.Drive.holding_band` at the largest and the smallest
    static force of the motion, without the motor."""
    motor, screw, gear = candidate.motor, candidate.screw, candidate.gear
    need = 0.0
    for force in (loads.static_force_max, loads.static_force_min):
        key = (screw, gear, force)
        if key not in _LOAD_BANDS:  # the band less the motor's friction, once per screw and gear
            low, high = Drive(motor, screw, gear).holding_band(force)
            _LOAD_BANDS[key] = (low + motor.coulomb_friction, high - motor.coulomb_friction)
        low, high = _LOAD_BANDS[key]
        low, high = low - motor.coulomb_friction, high + motor.coulomb_friction
        need = max(need, low, -high)  # zero torque inside [low, high]: it holds by itself
    return need


def holding_check(candidate: Candidate, loads: RobotLoads, thresholds: Thresholds) -> Check | None:
    """How the nuts hold at the worst pose when the amplifier is off: by the screw (self-locking,
    or the motor's friction), by the candidate's holding brake (its torque with the
    ``holding_brake`` reserve), or not: a failed check "needs a brake". None when no nut carries
    a load at rest."""
    if not thresholds.holding_required or max(abs(loads.static_force_max), abs(loads.static_force_min)) == 0.0:
        return None
    need = unpowered_holding_torque(candidate, loads)
    brake = candidate.brake
    if need == 0.0:
        return Check("holds with the amplifier off (the screw's holding band)", "holding_torque_unpowered", 0.0,
                     0.0, "N.m", reserve_key="holding_brake")
    if brake is None:
        return Check("holds with the amplifier off: needs a brake (none in the catalog fits the motor)",
                     "holding_torque_unpowered", need, 0.0, "N.m", reserve_key="holding_brake")
    assumed = " (assumed torque)" if "holding_torque" in brake.assumed else ""
    return _check(thresholds, "holding_brake", f"holding brake {brake.name}{assumed}", "holding_torque_unpowered",
                  need, brake.holding_torque, "N.m")


def holding(candidate: Candidate, loads: RobotLoads | None = None) -> str:
    """How the screw holds the end pose under power, and what happens when the amplifier is off."""
    if candidate.screw.self_locking:
        return "is self-locking: it holds the end pose without current, and with the amplifier off"
    if loads is not None and unpowered_holding_torque(candidate, loads) == 0.0:
        return "back-drives, but the motor's friction holds it with the amplifier off"
    brake = candidate.brake
    return ("back-drives: holding needs current, and with the amplifier off the platform drops unless the "
            + (f"holding brake {brake.name} holds it" if brake is not None else "axis has a brake"))


def sizing_of(candidate: Candidate, loads: RobotLoads, source: str, legs: dict[str, LegFigures],
              thresholds: Thresholds, bus: BusFigures | None = None,
              worst: LegFigures | None = None, drive: tuple[Check, ...] | None = None) -> Sizing:
    """The :class:`Sizing` of per-leg figures: the worst leg (``worst`` when known) and its checks
    (``drive``: the :func:`drive_checks` when known); a screening's keeps the screening
    tolerance."""
    worst = worst or LegFigures.worst_of(legs)
    cosimulated = source == "co-simulation"
    return Sizing(candidate, source, legs, worst,
                  checks(candidate, loads, worst, thresholds, tracking=cosimulated, bus=bus, drive=drive),
                  holding(candidate, loads), bus, tolerance=0.0 if cosimulated else thresholds.screening_tolerance,
                  unchecked=unchecked_of(candidate, worst, thresholds))


def size_from_cosimulation(candidate: Candidate, params: RobotParameters, columns: Mapping[str, np.ndarray],
                           thresholds: Thresholds | None = None, loads: RobotLoads | None = None) -> Sizing:
    """Figures and checks from a co-simulation's time series (``CosimResult.columns``); ``loads``
    the robot's (default: :meth:`RobotLoads.along` the run's nut positions)."""
    thresholds = thresholds or Thresholds()

    def stack(name):
        return np.column_stack([np.asarray(columns[f"{name}_{leg}"]) for leg in LEGS])

    t = np.asarray(columns["t"])
    legs = leg_figures(candidate, t, stack("torque"), stack("current"), stack("speed"), stack("u"), stack("f10"),
                       stack("power_electrical"), stack("power_mechanical"), thresholds, error=stack("error"))
    net = sum(figures.energy_per_cycle for figures in legs.values())
    bus = bus_figures(candidate, t, held_power(stack("u"), stack("current")), net, thresholds,
                      float(t[-1] - t[0]) + thresholds.dwell)
    if loads is None:
        loads = RobotLoads.along(params, stack("lambda"))
    sized = sizing_of(candidate, loads, "co-simulation", legs, thresholds, bus)
    if not (math.isfinite(params.stroke_min) or math.isfinite(params.stroke_max)):
        return sized
    contacts = stop_contacts(columns, Drive(candidate.motor, candidate.screw, candidate.gear), params.stroke_min,
                             params.stroke_max)
    # a drive that runs its nut into a stop does not do the job, whatever its other margins
    reached = Check("end stops not reached" if not contacts else f"end stops: {contacts[0].describe()}",
                    "end_stop_contacts", float(len(contacts)), 0.0, "1")
    return dataclasses.replace(sized, checks=(*sized.checks, reached), end_stops=contacts)
