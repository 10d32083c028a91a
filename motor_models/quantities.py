"""The drive's parameter names, taken from the one quantity table (:mod:`pupu3_model.quantities`).

Parameters are named by their place in the model: ``motor.resistance`` is
``Drive.motor.resistance``, ``screw.lead`` is ``Drive.screw.lead``; units and descriptions are
the table's.
"""

from __future__ import annotations

from pupu3_model.quantities import names_with_prefix

MOTOR_PARAMETERS: tuple[str, ...] = tuple(name.removeprefix("motor.") for name in names_with_prefix("motor."))
"""DCMotor's numeric fields, as the drive FMU's ``motor.*`` parameters."""
SCREW_PARAMETERS: tuple[str, ...] = tuple(name.removeprefix("screw.") for name in names_with_prefix("screw."))
"""LeadScrew's numeric fields, as the drive FMU's ``screw.*`` parameters."""
GEAR_PARAMETERS: tuple[str, ...] = tuple(name.removeprefix("gear.") for name in names_with_prefix("gear."))
"""Gear's fields, as the drive FMU's ``gear.*`` parameters."""
DRIVE_INPUTS: tuple[str, str, str] = ("u", "f_load", "load_mass")
"""The drive's inputs, in the order of :meth:`Drive.step`'s arguments and of the FMU's inputs."""


def drive_parameters(motor, screw, gear, lambda0: float) -> dict[str, float]:
    """The LeadScrewDrive FMU's parameter values for these components, by name (unknown as 0)."""
    values = {}
    for prefix, source, names in (("motor", motor, MOTOR_PARAMETERS), ("screw", screw, SCREW_PARAMETERS),
                                  ("gear", gear, GEAR_PARAMETERS)):
        for name in names:
            value = getattr(source, name)
            values[f"{prefix}.{name}"] = 0.0 if value is None else float(value)
    values["lambda0"] = float(lambda0)
    return values
