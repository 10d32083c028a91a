"""Catalog components beyond the drive's physics: maxon planetary gearheads and servo amplifiers.

A :class:`Gearhead` is a :class:`~motor_models.screw.Gear` (ratio, efficiency, inertia: what the
drive dynamics use) with the maker's limits the sizing checks: continuous and intermittent
output torque, input speed, the output bearing's axial load. An :class:`Amplifier` is the
servo amplifier between the supply and the motor: supply range, continuous and peak current
(with the peak's longest duration), PWM duty limit and output voltage drop. Both are data
only; the checks are in :mod:`pupu3.sizing`, and each figure's source is in docs/sources.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pupu3_model.errors import ParameterError
from pupu3_model.scalar_ops import FLOAT_OPS

from .sampled import interval_steps, longest_stretch
from .screw import GEAR_BOUNDS, Gear
from .validation import Bound, Rule, bound_rules, field_problems, known

GEARHEAD_BOUNDS: dict[str, Bound] = {
    # the built-in catalog's range in the comments: each bound leaves it two decades or more
    **GEAR_BOUNDS,  # ratio, efficiency and inertia: what the drive sees of a gearhead is a Gear
    "max_continuous_torque": Bound(1e-3, 1e4, "N m"),  # 0.5 .. 7.5
    "max_intermittent_torque": Bound(1e-3, 1e4, "N m"),  # 0.8 .. 11.3, at least the continuous
    "max_input_speed": Bound(1.0, 1e6, "rad/s"),  # 628 .. 838
    "max_axial_load": Bound(0.1, 1e7, "N"),  # 100 .. 150
}
"""The plausible range of each of a gearhead's figures (docs/refusals.md lists them)."""
AMPLIFIER_BOUNDS: dict[str, Bound] = {
    "supply_min": Bound(0.01, 1e4, "V"),  # 8
    "supply_max": Bound(0.01, 1e4, "V"),  # 56, above supply_min
    "continuous_current": Bound(1e-3, 1e4, "A"),  # 5
    "peak_current": Bound(1e-3, 1e4, "A"),  # 15, at least the continuous
    "peak_duration": Bound(1e-3, 1e5, "s"),  # 15 .. 20
    "max_duty": Bound(0.0, 1.0, low_open=True),  # 0.9 .. 0.98
    "voltage_drop": Bound(0.0, 1e4, "V"),  # 0 .. 1, below supply_min
    "current_loop_rate": Bound(100.0, 1e7, "Hz"),  # 25 000 .. 53 600
    "speed_loop_rate": Bound(10.0, 1e6, "Hz"),  # 2 500 .. 5 360
    "current_loop_bandwidth": Bound(1.0, 1e6, "Hz"),  # assumed: a twentieth of the current loop's rate
}
"""The plausible range of each of an amplifier's figures (docs/refusals.md lists them)."""
SUPPLY_BOUNDS: dict[str, Bound] = {
    "voltage": Bound(0.01, 1e4, "V"),  # 12 .. 48
    "tolerance": Bound(0.0, 0.5),  # 0.0063 .. 0.01
    "overvoltage_threshold": Bound(0.01, 1e4, "V"),  # 14.4 .. 57.6, above voltage (1 + tolerance)
    "capacitance": Bound(0.0, 1e3, "F"),  # 1.6e-3
}
"""The plausible range of each of a supply's figures (docs/sizing.md, Braking)."""


def gearhead_rules(values: Mapping[str, Any], ops: Any = FLOAT_OPS) -> list[Rule]:
    """The ranges of a gearhead's figures ``values`` (by name; a None is unknown or of the wrong
    type, and its rules are skipped), as ``(ok, message, value)``: the ratio, efficiency and
    inertia within :data:`~motor_models.screw.GEAR_BOUNDS`, as the drive FMU's gear parameters
    (:func:`~motor_models.screw.gear_rules`), named as the entry's fields."""
    rules = bound_rules(GEARHEAD_BOUNDS, values, ops, ("max_input_speed", "max_axial_load"))
    if known(values, "max_intermittent_torque", "max_continuous_torque"):
        rules.append((values["max_intermittent_torque"] >= values["max_continuous_torque"],
                      "max_intermittent_torque must be at least max_continuous_torque, got %.15g and %.15g N m",
                      (values["max_intermittent_torque"], values["max_continuous_torque"])))
    return rules


def amplifier_rules(values: Mapping[str, Any], ops: Any = FLOAT_OPS) -> list[Rule]:
    """The ranges of an amplifier's figures ``values`` (by name; a None is of the wrong type, and
    its rules are skipped), as ``(ok, message, value)``."""
    rules = bound_rules(AMPLIFIER_BOUNDS, values, ops, ("current_loop_rate", "speed_loop_rate",
                                                        "current_loop_bandwidth"))
    if known(values, "current_loop_bandwidth", "current_loop_rate"):
        # a loop sampled at f_s reaches at most a fraction of it; a quarter leaves no phase
        rules.append((values["current_loop_bandwidth"] <= 0.25 * values["current_loop_rate"],
                      "current_loop_bandwidth must be at most a quarter of current_loop_rate, got %.15g and %.15g Hz",
                      (values["current_loop_bandwidth"], values["current_loop_rate"])))
    if known(values, "supply_max", "supply_min"):
        rules.append((values["supply_max"] > values["supply_min"],
                      "supply_max must exceed supply_min, got %.15g and %.15g V", (values["supply_max"],
                                                                                    values["supply_min"])))
    if known(values, "peak_current", "continuous_current"):
        rules.append((values["peak_current"] >= values["continuous_current"],
                      "peak_current must be at least continuous_current, got %.15g and %.15g A",
                      (values["peak_current"], values["continuous_current"])))
    if known(values, "voltage_drop", "max_duty", "supply_min"):
        # the largest output is max_duty V_CC - voltage_drop (maxon's supply rule): at the lowest
        # supply it must still be a positive voltage, or the amplifier drives nothing there
        largest = values["max_duty"] * values["supply_min"]
        rules.append((values["voltage_drop"] < largest,
                      "voltage_drop must be below max_duty x supply_min, got %.15g and %.15g V",
                      (values["voltage_drop"], largest)))
    return rules


def supply_rules(values: Mapping[str, Any], ops: Any = FLOAT_OPS) -> list[Rule]:
    """The ranges of a supply's figures ``values`` (by name; a None is unknown or of the wrong
    type, and its rules are skipped), as ``(ok, message, value)``: its threshold above its
    highest output, or the bus would trip at rest."""
    rules = bound_rules(SUPPLY_BOUNDS, values, ops, ("capacitance",))
    if known(values, "overvoltage_threshold", "voltage", "tolerance"):
        highest = values["voltage"] * (1.0 + values["tolerance"])
        rules.append((values["overvoltage_threshold"] > highest,
                      "overvoltage_threshold must exceed voltage x (1 + tolerance), got %.15g and %.15g V",
                      (values["overvoltage_threshold"], highest)))
    return rules


def _checked(cls: type, values: Mapping[str, Any], rules) -> tuple[dict[str, Any], list[str]]:
    """``values`` checked for part ``cls``: types, then ``rules`` on those of the right type."""
    clean, problems = field_problems(cls, values)
    return clean, problems + [message % value for ok, message, value in rules(clean) if not ok]


def _accept(item: object, owner: str, check) -> None:
    """Raise every problem of ``item``'s fields, each after ``owner``; else keep the checked values."""
    values, problems = check(item.__dict__)
    if problems:
        raise ParameterError([f"{owner}: {problem}" for problem in problems])
    for name, value in values.items():
        object.__setattr__(item, name, value)  # an integer figure as the float it stands for


@dataclass(frozen=True)
class Gearhead:
    """A planetary gearhead between motor and screw (maxon GP data sheets; SI units).

    ``ratio`` motor turns per output turn, ``efficiency`` the sheet's max efficiency,
    ``inertia`` [kg m^2] at the input; limits: ``max_continuous_torque`` and
    ``max_intermittent_torque`` [N m] at the output, ``max_input_speed`` [rad/s] (max
    continuous input speed), ``max_axial_load`` [N] (the output bearing, dynamic), None when the
    sheet found gives none. ``assumed`` names the figures that are no source's for this order
    number (a family's figure applied to its sibling ratios, say).
    """

    name: str
    ratio: float
    efficiency: float
    inertia: float
    max_continuous_torque: float
    max_intermittent_torque: float
    max_input_speed: float | None = None
    max_axial_load: float | None = None
    assumed: tuple[str, ...] = ()
    notes: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        _accept(self, f"gearhead {self.name}", self.check)
        object.__setattr__(self, "assumed", tuple(self.assumed))

    @classmethod
    def check(cls, values: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
        """The figures ``values`` (by field name; a required one may be missing) checked, every
        problem at once: types, then :func:`gearhead_rules`. Returns the values to keep and the
        problems; the catalog asks this of an entry."""
        return _checked(cls, values, gearhead_rules)

    @property
    def gear(self) -> Gear:
        """What the drive dynamics see of it."""
        return Gear(ratio=self.ratio, efficiency=self.efficiency, inertia=self.inertia)


@dataclass(frozen=True)
class Amplifier:
    """A servo amplifier for a brushed DC motor (maxon hardware references; SI units).

    ``supply_min``, ``supply_max`` [V]: the absolute supply range (above ``supply_max`` the
    amplifier is damaged or trips: the bus must stay below it when the motors brake);
    ``continuous_current`` [A]; ``peak_current`` [A] for at most ``peak_duration`` [s];
    ``max_duty``: the PWM's largest duty cycle, and ``voltage_drop`` [V] the output stage's drop,
    so the largest output voltage is ``max_duty V_CC - voltage_drop`` (maxon's supply rule).

    Its control loops, as its maker structures them: ``current_loop_rate`` [Hz] the sampling rate
    of its PI current controller, ``speed_loop_rate`` [Hz] that of its PI speed controller (and
    of its position controller, ``position_loop``: "PID" for EPOS4, "" for a speed controller
    such as ESCON, whose position loop runs in the host); ``current_loop_bandwidth`` [Hz] the
    current loop's closed-loop bandwidth (no maker publishes it: None takes
    :data:`CURRENT_BANDWIDTH_FRACTION` of the rate, pupu3's assumption, docs/drives.md).
    ``assumed`` names the figures that are pupu3's assumptions, not the maker's.
    """

    name: str
    supply_min: float
    supply_max: float
    continuous_current: float
    peak_current: float
    peak_duration: float
    max_duty: float
    voltage_drop: float = 0.0
    current_loop_rate: float | None = None
    speed_loop_rate: float | None = None
    position_loop: str = ""
    current_loop_bandwidth: float | None = None
    assumed: tuple[str, ...] = ()
    notes: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        _accept(self, f"amplifier {self.name}", self.check)
        object.__setattr__(self, "assumed", tuple(self.assumed))

    @classmethod
    def check(cls, values: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
        """The figures ``values`` (by field name; a required one may be missing) checked, every
        problem at once: types, then :func:`amplifier_rules`. Returns the values to keep and the
        problems; the catalog asks this of an entry."""
        return _checked(cls, values, amplifier_rules)

    def max_output_voltage(self, supply: float) -> float:
        """[V] the largest terminal voltage on a ``supply`` [V] bus: delta_max V_CC - drop (maxon's
        supply rule, ESCON 50/5 and EPOS4 50/5 hardware references, "Determination of power supply")."""
        return self.max_duty * supply - self.voltage_drop

    @property
    def current_bandwidth(self) -> float:
        """[Hz] the current loop's closed-loop bandwidth: ``current_loop_bandwidth``, or
        :data:`CURRENT_BANDWIDTH_FRACTION` of ``current_loop_rate`` (:data:`DEFAULT_CURRENT_LOOP_RATE`
        when unknown): pupu3's assumption, as no maker publishes it."""
        if self.current_loop_bandwidth is not None:
            return self.current_loop_bandwidth
        return CURRENT_BANDWIDTH_FRACTION * (self.current_loop_rate or DEFAULT_CURRENT_LOOP_RATE)

    @property
    def controller_rate(self) -> float:
        """[Hz] the rate of its speed (and position) loop, :data:`DEFAULT_SPEED_LOOP_RATE` when unknown."""
        return self.speed_loop_rate or DEFAULT_SPEED_LOOP_RATE


@dataclass(frozen=True)
class Supply:
    """The supply that feeds the amplifiers' shared bus (SI units): a switch-mode power supply
    takes no current back, so the energy the drives return while braking lifts the bus until it
    reaches ``overvoltage_threshold``, where the supply trips (or is damaged) unless a brake
    resistor or the bus capacitance takes it.

    ``voltage`` [V] its nominal output, the drives' bus (pupu3 feeds each motor at its nominal
    voltage: a supply serves the motors of its voltage); ``tolerance`` the fraction by which its
    output may lie off ``voltage`` (the bus at rest is at most ``voltage (1 + tolerance)``);
    ``overvoltage_threshold`` [V] the highest voltage the bus may reach when the drives feed
    energy back (its overvoltage protection, or the back-fed voltage its maker allows);
    ``capacitance`` [F] its own output capacitance where the maker gives it (None: unknown,
    counted as none). ``assumed`` names the figures that are pupu3's assumptions, not a maker's.
    """

    name: str
    voltage: float
    tolerance: float
    overvoltage_threshold: float
    capacitance: float | None = None
    assumed: tuple[str, ...] = ()
    notes: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        _accept(self, f"supply {self.name}", self.check)
        object.__setattr__(self, "assumed", tuple(self.assumed))

    @classmethod
    def check(cls, values: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
        """The figures ``values`` (by field name; a required one may be missing) checked, every
        problem at once: types, then :func:`supply_rules`. Returns the values to keep and the
        problems; the catalog asks this of an entry."""
        return _checked(cls, values, supply_rules)

    @classmethod
    def default_for(cls, voltage: float) -> Supply:
        """The supply pupu3 assumes for a motor of nominal ``voltage`` [V] when none is named:
        :data:`DEFAULT_SUPPLY_TOLERANCE` and an overvoltage threshold of
        :data:`DEFAULT_OVERVOLTAGE_RATIO` times its voltage, both assumptions (docs/sizing.md)."""
        return cls(name=f"{voltage:g} V supply (assumed)", voltage=voltage, tolerance=DEFAULT_SUPPLY_TOLERANCE,
                   overvoltage_threshold=DEFAULT_OVERVOLTAGE_RATIO * voltage,
                   assumed=("tolerance", "overvoltage_threshold"),
                   notes="pupu3's assumed supply: no supply was named (pupu3 size --supply)")

    @property
    def highest_output(self) -> float:
        """[V] the highest voltage its output sits at, at rest: ``voltage (1 + tolerance)``."""
        return self.voltage * (1.0 + self.tolerance)

    def serves(self, voltage: float) -> bool:
        """Whether a motor of nominal ``voltage`` [V] runs on it: within its tolerance of its voltage."""
        return abs(voltage - self.voltage) <= self.tolerance * self.voltage + 1e-9


DEFAULT_SUPPLY_TOLERANCE = 0.01
"""The output tolerance of a supply pupu3 assumes (pupu3's assumption: switch-mode supplies'
sheets give +-0.2 % to +-1.5 %, docs/sizing.md)."""
DEFAULT_OVERVOLTAGE_RATIO = 1.2
"""The overvoltage threshold of a supply pupu3 assumes, over its voltage (pupu3's assumption:
switch-mode supplies' overvoltage protection trips at 120-130 % of their rated output, the lower
end taken; docs/sizing.md)."""


CURRENT_BANDWIDTH_FRACTION = 0.05
"""The current loop's closed-loop bandwidth over its sampling rate when the amplifier gives none
(pupu3's assumption: at a twentieth of the rate, the hold and one sample of computing delay cost
27 deg of the loop's 90, a loop a drive's auto-tuning would also give: docs/drives.md)."""
DEFAULT_CURRENT_LOOP_RATE = 10e3
"""[Hz] the current loop's rate of an amplifier that gives none (pupu3's assumption)."""
DEFAULT_SPEED_LOOP_RATE = 1e3
"""[Hz] the speed loop's rate of an amplifier that gives none (pupu3's assumption)."""


def longest_stretch_above(t: np.ndarray, values: np.ndarray, limit) -> float | np.ndarray:
    """[s] the longest stretch of time over which |values| stays above ``limit`` (each sample's
    value held over its interval); 0 if it never does. One series, or each column of (N, M)
    with one limit or one per column."""
    above = np.abs(np.asarray(values, dtype=float))[:-1] > limit
    if above.ndim == 1:
        return longest_stretch(np.where(above, interval_steps(t, values), 0.0))
    stretch = np.zeros(above.shape[1])
    exceeds = above.any(axis=0)  # the running sums only where the limit is ever exceeded
    if exceeds.any():
        stretch[exceeds] = longest_stretch(np.where(above[:, exceeds], interval_steps(t, values), 0.0))
    return stretch


def largest_braking_energy(t: np.ndarray, power: np.ndarray) -> float | np.ndarray:
    """[J] the most energy returned in one stretch of negative ``power`` [W] (the bus's power,
    sampled at ``t``, trapezoid rule): what the bus capacitance must take before the motors draw
    again. One series, or each column of (N, M)."""
    power = np.asarray(power, dtype=float)
    flow = 0.5 * (power[1:] + power[:-1]) * interval_steps(t, power)
    return longest_stretch(np.where(flow < 0.0, -flow, 0.0))


def bus_voltage_after(energy, supply, capacitance: float) -> float | np.ndarray:
    """[V] the bus voltage once ``energy`` [J] is pushed into ``capacitance`` [F] charged to
    ``supply`` [V]: sqrt(V^2 + 2 E / C) (energy of a capacitor, C V^2 / 2; a supply that takes
    no current back). Floats or arrays alike."""
    sqrt = math.sqrt if isinstance(energy, float) and isinstance(supply, float) else np.sqrt  # one drive: stay lean
    return sqrt(supply**2 + 2.0 * energy / capacitance)
