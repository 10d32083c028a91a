"""Brushed DC motor: electrical, mechanical and thermal figures of a data sheet, in SI units."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from pupu3_model.errors import ParameterError
from pupu3_model.scalar_ops import FLOAT_OPS

REFERENCE_TEMPERATURE = 25.0
"""[degC] the temperature at which data sheets give the terminal resistance."""


MOTOR_POSITIVE = ("resistance", "inductance", "torque_constant", "rotor_inertia", "supply_voltage",
                  "nominal_current", "nominal_torque")
MOTOR_NONNEGATIVE = ("no_load_current", "viscous_friction", "copper_temperature_coefficient")
MOTOR_OPTIONAL = ("coulomb_friction", "max_speed", "r_th_winding_housing", "r_th_housing_ambient", "tau_winding",
                  "tau_housing", "max_winding_temperature")
THERMAL_FIGURES = ("r_th_winding_housing", "r_th_housing_ambient", "tau_winding", "tau_housing")
"""The motor's figures by the check they get (positive, >= 0, >= 0 or unknown), and the thermal
model's four, given all or none."""


def motor_rules(values, ops=FLOAT_OPS) -> list[tuple]:
    """The ranges of a motor's figures ``values`` (by name; an optional one may be None,
    unknown), as ``(ok, message, value)``: ``message % value`` says what is wrong when ``ok``
    is false. Floats, or the native build's symbols (which print the same messages)."""
    rules = [(values[n] > 0.0, f"{n} must be a positive number, got %.15g", values[n]) for n in MOTOR_POSITIVE]
    rules += [(values[n] >= 0.0, f"{n} must be >= 0, got %.15g", values[n]) for n in MOTOR_NONNEGATIVE]
    rules += [(values[n] >= 0.0, f"{n} must be >= 0 or unknown, got %.15g", values[n]) for n in MOTOR_OPTIONAL
              if values[n] is not None]
    return rules


@dataclass(frozen=True)
class DCMotor:
    """A brushed DC motor (maxon-style data sheet), SI units, temperatures in degC.

    Parameters
    ----------
    resistance : terminal resistance at 25 degC [Ohm].
    inductance : terminal inductance [H].
    torque_constant : k [N m/A]; the back-EMF constant is the same number in V s/rad.
    rotor_inertia : [kg m^2].
    supply_voltage : nominal voltage U_N, the drive's supply [V].
    nominal_current, nominal_torque : max continuous current [A] and torque [N m].
    no_load_current : I0 at U_N [A]; when the friction is not given it all becomes Coulomb
        friction ``k I0`` (the no-load loss).
    viscous_friction : [N m s/rad] (default 0).
    coulomb_friction : [N m] (default ``k * no_load_current``).
    max_speed : max permissible speed [rad/s], or None when the data sheet gives none.
    r_th_winding_housing, r_th_housing_ambient : thermal resistances [K/W].
    tau_winding, tau_housing : thermal time constants [s] (C = tau / R_th).
    ambient_temperature : [degC] (default 25).
    max_winding_temperature : [degC], or None when unknown.
    copper_temperature_coefficient : [1/K] (3.92e-3 for copper); R(T) = R (1 + a (T - 25)).

    A thermal resistance of None means the data sheet gives none: the winding then stays at
    ambient temperature (``thermal_known`` is False) and no temperature check is possible.
    """

    name: str
    resistance: float
    inductance: float
    torque_constant: float
    rotor_inertia: float
    supply_voltage: float
    nominal_current: float
    nominal_torque: float
    no_load_current: float = 0.0
    viscous_friction: float = 0.0
    coulomb_friction: float | None = None
    max_speed: float | None = None
    r_th_winding_housing: float | None = None
    r_th_housing_ambient: float | None = None
    tau_winding: float | None = None
    tau_housing: float | None = None
    ambient_temperature: float = 25.0
    max_winding_temperature: float | None = None
    copper_temperature_coefficient: float = 3.92e-3
    notes: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        problems = []
        for name in (*MOTOR_POSITIVE, *MOTOR_NONNEGATIVE, *MOTOR_OPTIONAL, "ambient_temperature"):
            value = getattr(self, name)
            if not (value is None and name in MOTOR_OPTIONAL) and not (
                    isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)):
                problems.append(f"motor {self.name}: {name} must be a finite number, got {value!r}")
        if not problems:
            problems += [f"motor {self.name}: " + message % value
                         for ok, message, value in motor_rules(self.__dict__) if not ok]
        thermal = tuple(getattr(self, name) for name in THERMAL_FIGURES)
        if any(v is None for v in thermal) and not all(v is None for v in thermal):
            problems.append(f"motor {self.name}: give all four thermal figures or none")
        if problems:
            raise ParameterError(problems)
        if self.coulomb_friction is None:
            object.__setattr__(self, "coulomb_friction", self.torque_constant * self.no_load_current)

    @property
    def thermal_known(self) -> bool:
        """Whether the data sheet gives the thermal model."""
        return self.r_th_winding_housing is not None

    @property
    def stall_current(self) -> float:
        """U_N / R [A] at 25 degC."""
        return self.supply_voltage / self.resistance

    @property
    def stall_torque(self) -> float:
        """k U_N / R [N m] at 25 degC."""
        return self.torque_constant * self.stall_current

    @property
    def no_load_speed(self) -> float:
        """(U_N - R I0) / k [rad/s] (viscous friction neglected, as data sheets do)."""
        return (self.supply_voltage - self.resistance * self.no_load_current) / self.torque_constant

    @property
    def mechanical_time_constant(self) -> float:
        """J R / k^2 [s]."""
        return self.rotor_inertia * self.resistance / self.torque_constant**2

    @property
    def electrical_time_constant(self) -> float:
        """L / R [s]."""
        return self.inductance / self.resistance

    def resistance_at(self, temperature: float) -> float:
        """Terminal resistance [Ohm] at winding temperature [degC]."""
        return self.resistance * (1.0 + self.copper_temperature_coefficient * (temperature - REFERENCE_TEMPERATURE))

    def replace(self, **changes) -> DCMotor:
        """A copy with some figures changed (validated again)."""
        if "coulomb_friction" not in changes and ("no_load_current" in changes or "torque_constant" in changes):
            changes["coulomb_friction"] = None
        return dataclasses.replace(self, **changes)
