"""Brushed DC motor: electrical, mechanical and thermal figures of a data sheet, in SI units."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from pupu3_model.errors import ParameterError
from pupu3_model.scalar_ops import FLOAT_OPS

from .validation import Bound, bound_rules, field_problems, known

REFERENCE_TEMPERATURE = 25.0
"""[degC] the temperature at which data sheets give the terminal resistance."""


MAX_WINDING_TEMPERATURE = 1000.0
"""[degC] the hottest winding the models speak of: the winding would have burnt long before
(insulation classes end near 200 degC), so beyond this the model is past its validity. A duty
whose copper loss grows with the resistance faster than the motor sheds it (thermal runaway)
is reported at this temperature."""

MOTOR_BOUNDS: dict[str, Bound] = {
    # the built-in catalog's range in the comments: each bound leaves it two decades or more
    "resistance": Bound(1e-3, 1e3, "Ohm"),  # 0.299 .. 7.39
    "inductance": Bound(1e-7, 1.0, "H"),  # 8.2e-5 .. 7.46e-4
    "torque_constant": Bound(1e-4, 10.0, "N m/A"),  # 0.0234 .. 0.0603
    "rotor_inertia": Bound(1e-10, 10.0, "kg m2"),  # 8.85e-7 .. 1.42e-5
    "supply_voltage": Bound(0.01, 1e4, "V"),  # 12 .. 48
    "nominal_current": Bound(1e-3, 1e3, "A"),  # 0.687 .. 6
    "nominal_torque": Bound(1e-5, 1e3, "N m"),  # 0.0263 .. 0.187
    "no_load_current": Bound(0.0, 100.0, "A"),  # 0 .. 0.165
    "viscous_friction": Bound(0.0, 1.0, "N m s/rad"),  # 0 .. 6.33e-6
    "copper_temperature_coefficient": Bound(0.0, 1.0, "1/K"),  # 3.92e-3 for copper
    "coulomb_friction": Bound(0.0, 100.0, "N m"),  # 0 .. 8.9e-3 (k I0)
    "max_speed": Bound(1.0, 1e6, "rad/s"),  # 1183 .. 1885
    "r_th_winding_housing": Bound(1e-3, 1e4, "K/W"),  # 1.7 .. 3.1
    "r_th_housing_ambient": Bound(1e-3, 1e4, "K/W"),  # 4.65 .. 14
    "tau_winding": Bound(1e-2, 1e6, "s"),  # 12 .. 42.8
    "tau_housing": Bound(1e-2, 1e6, "s"),  # 593 .. 809
    "ambient_temperature": Bound(-100.0, 200.0, "degC"),  # 25 .. 40
    "max_winding_temperature": Bound(-100.0, MAX_WINDING_TEMPERATURE, "degC"),  # 100 .. 155
}
"""The plausible range of each of a motor's figures (docs/refusals.md lists them)."""
MOTOR_OPTIONAL = ("coulomb_friction", "max_speed", "r_th_winding_housing", "r_th_housing_ambient", "tau_winding",
                  "tau_housing", "max_winding_temperature")
"""The figures a data sheet may not give (None: unknown; in the drive FMU, 0)."""
THERMAL_FIGURES = ("r_th_winding_housing", "r_th_housing_ambient", "tau_winding", "tau_housing")
"""The thermal model's four figures, given all or none."""


def motor_rules(values, ops=FLOAT_OPS) -> list[tuple]:
    """The ranges of a motor's figures ``values`` (by name; one None is unknown, or of the wrong
    type, and its rules are skipped), as ``(ok, message, value)``: ``message % value`` says what
    is wrong when ``ok`` is false. Floats, or the native build's symbols (which print the same
    messages; there 0 is an unknown optional figure)."""
    rules = bound_rules(MOTOR_BOUNDS, values, ops, MOTOR_OPTIONAL)
    if known(values, "no_load_current", "nominal_current"):  # no motor idles on more than it may carry
        rules.append((values["no_load_current"] < values["nominal_current"],
                      "no_load_current must be below nominal_current, got %.15g and %.15g A",
                      (values["no_load_current"], values["nominal_current"])))
    # no relation between max_winding_temperature and ambient_temperature: an ambient at or above
    # a motor's limit (size --ambient 100) is a duty that motor fails, which sizing reports, not a typo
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
        values, problems = self.check(self.__dict__)
        if problems:
            raise ParameterError([f"motor {self.name}: {problem}" for problem in problems])
        for name, value in values.items():
            object.__setattr__(self, name, value)  # an integer figure as the float it stands for
        if self.coulomb_friction is None:
            object.__setattr__(self, "coulomb_friction", self.torque_constant * self.no_load_current)

    @classmethod
    def check(cls, values: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
        """The figures ``values`` (by field name; a required one may be missing) checked, every
        problem at once: types (:func:`~motor_models.validation.field_problems`), then
        :func:`motor_rules` on those of the right type, then the thermal figures all or none.
        Returns the values to keep and the problems; the catalog asks this of an entry."""
        clean, problems = field_problems(cls, values)
        problems += [message % value for ok, message, value in motor_rules(clean) if not ok]
        given = [values.get(name) is not None for name in THERMAL_FIGURES]
        if any(given) and not all(given):
            problems.append("give all four thermal figures or none")
        return clean, problems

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
