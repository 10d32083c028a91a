"""The drive's parameter names, taken from the one quantity table (:mod:`pupu3_model.quantities`).

Parameters are named by their place in the model: ``motor.resistance`` is
``Drive.motor.resistance``, ``screw.lead`` is ``Drive.screw.lead``; units and descriptions are
the table's.
"""

from __future__ import annotations

import math

from pupu3_model.parameters import NO_LIMIT
from pupu3_model.quantities import names_with_prefix


def _fields(part: str, section: str) -> tuple[str, ...]:
    """The fields of ``part`` whose rows stand in the table's parameter ``section``."""
    return tuple(name.removeprefix(f"{part}.") for name in names_with_prefix(f"{part}.", section))


MOTOR_PARAMETERS: tuple[str, ...] = _fields("motor", "Motor parameters")
"""DCMotor's numeric fields, as the drive FMU's ``motor.*`` parameters."""
SCREW_PARAMETERS: tuple[str, ...] = _fields("screw", "Screw and gear parameters")
"""LeadScrew's numeric fields, as the drive FMU's ``screw.*`` parameters."""
GEAR_PARAMETERS: tuple[str, ...] = _fields("gear", "Screw and gear parameters")
"""Gear's fields, as the drive FMU's ``gear.*`` parameters."""
CURRENT_LOOP_PARAMETERS: tuple[str, ...] = ("gain", "voltage_max", "continuous_current", "peak_current",
                                             "peak_duration", "rate")
"""CurrentLoop's fields, as the drive FMU's ``current_loop.*`` parameters."""
DRIVE_INPUTS: tuple[str, str, str, str] = ("u", "f_load", "load_mass", "current_ref")
"""The drive's inputs, in the order of :meth:`Drive.step`'s arguments and of the FMU's inputs."""
COUPLING_OUTPUTS: tuple[str, str, str, str] = ("lambda_ddot_next", "lambda_ddot_per_volt", "lambda_ddot_per_newton",
                                               "lambda_ddot_per_ampere")
"""The drive's interface Jacobian, in the order of :meth:`Drive.coupling_prediction`'s values
and of the FMU's last outputs: what a master needs to couple drives implicitly."""
DEFAULT_COUPLING_STEP = 1e-3
"""[s] the step the drive FMU's coupling outputs look ahead by, unless its parameter says otherwise."""


def drive_parameters(motor, screw, gear, lambda0: float, coupling_step: float = DEFAULT_COUPLING_STEP,
                     stroke_min: float = -math.inf, stroke_max: float = math.inf,
                     current_loop=None) -> dict[str, float]:
    """The LeadScrewDrive FMU's parameter values for these components, by name (unknown as 0):
    the components' figures, ``lambda0`` [m], ``coupling_step`` [s], the end stops
    ``stroke_min``, ``stroke_max`` [m] (no stop as -+1e6, the FMUs' "no limit"), and
    ``current_controlled`` with the ``current_loop.*`` figures of a
    :class:`~motor_models.drive.CurrentLoop` (0 and 0s without one: voltage-controlled)."""
    values = {}
    for prefix, source, names in (("motor", motor, MOTOR_PARAMETERS), ("screw", screw, SCREW_PARAMETERS),
                                  ("gear", gear, GEAR_PARAMETERS)):
        for name in names:
            value = getattr(source, name)
            values[f"{prefix}.{name}"] = 0.0 if value is None else float(value)
    values["lambda0"] = float(lambda0)
    values["coupling_step"] = float(coupling_step)
    values["stroke_min"] = max(float(stroke_min), -NO_LIMIT)
    values["stroke_max"] = min(float(stroke_max), NO_LIMIT)
    values["current_controlled"] = 0.0 if current_loop is None else 1.0
    for name in CURRENT_LOOP_PARAMETERS:
        values[f"current_loop.{name}"] = 0.0 if current_loop is None else float(getattr(current_loop, name))
    return values
