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
from dataclasses import dataclass, field

import numpy as np

from pupu3_model.errors import ParameterError

from .sampled import interval_steps, longest_stretch
from .screw import MAX_GEAR_RATIO, MIN_GEAR_RATIO, Gear


def _positive(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0


def _problems(owner: str, item: object, positive: tuple[str, ...], optional: tuple[str, ...]) -> list[str]:
    problems = [f"{owner}: {name} must be a positive number, got {getattr(item, name)!r}"
                for name in positive if not _positive(getattr(item, name))]
    problems += [f"{owner}: {name} must be a positive number or unknown, got {getattr(item, name)!r}"
                 for name in optional if getattr(item, name) is not None and not _positive(getattr(item, name))]
    return problems


@dataclass(frozen=True)
class Gearhead:
    """A planetary gearhead between motor and screw (maxon GP data sheets; SI units).

    ``ratio`` motor turns per output turn, ``efficiency`` the sheet's max efficiency,
    ``inertia`` [kg m^2] at the input; limits: ``max_continuous_torque`` and
    ``max_intermittent_torque`` [N m] at the output, ``max_input_speed`` [rad/s] (max
    continuous input speed), ``max_axial_load`` [N] (the output bearing, dynamic), None when the
    sheet found gives none.
    """

    name: str
    ratio: float
    efficiency: float
    inertia: float
    max_continuous_torque: float
    max_intermittent_torque: float
    max_input_speed: float | None = None
    max_axial_load: float | None = None
    notes: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        problems = _problems(f"gearhead {self.name}", self, ("ratio", "efficiency", "max_continuous_torque",
                                                             "max_intermittent_torque"),
                             ("max_input_speed", "max_axial_load"))
        if not problems and not (MIN_GEAR_RATIO <= self.ratio <= MAX_GEAR_RATIO and self.efficiency <= 1.0
                                 and self.inertia >= 0):
            problems.append(f"gearhead {self.name}: ratio in [{MIN_GEAR_RATIO:g}, {MAX_GEAR_RATIO:g}], efficiency"
                            " in (0, 1], inertia >= 0")
        if not problems and self.max_intermittent_torque < self.max_continuous_torque:
            problems.append(f"gearhead {self.name}: max_intermittent_torque is below max_continuous_torque")
        if problems:
            raise ParameterError(problems)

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
    """

    name: str
    supply_min: float
    supply_max: float
    continuous_current: float
    peak_current: float
    peak_duration: float
    max_duty: float
    voltage_drop: float = 0.0
    notes: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        problems = _problems(f"amplifier {self.name}", self, ("supply_min", "supply_max", "continuous_current",
                                                              "peak_current", "peak_duration", "max_duty"), ())
        if not problems:
            if self.supply_max <= self.supply_min:
                problems.append(f"amplifier {self.name}: supply_max must exceed supply_min")
            if self.peak_current < self.continuous_current:
                problems.append(f"amplifier {self.name}: peak_current is below continuous_current")
            if not (self.max_duty <= 1.0 and 0.0 <= self.voltage_drop < self.supply_min):
                problems.append(f"amplifier {self.name}: max_duty in (0, 1], voltage_drop in [0, supply_min)")
        if problems:
            raise ParameterError(problems)

    def max_output_voltage(self, supply: float) -> float:
        """[V] the largest terminal voltage on a ``supply`` [V] bus: delta_max V_CC - drop (maxon's
        supply rule, ESCON 50/5 and EPOS4 50/5 hardware references, "Determination of power supply")."""
        return self.max_duty * supply - self.voltage_drop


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
