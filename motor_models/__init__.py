"""motor_models: DC motors, lead screws, drive dynamics, PID design with python-control, catalogs.

Plain Python and numpy; the ``LeadScrewDrive`` FMU in ``fmu_src`` only adapts :class:`Drive`.
"""

from .catalog import (
    DEFAULT_AMPLIFIER,
    DEFAULT_MOTOR,
    DEFAULT_SCREW,
    Catalog,
    load_amplifier,
    load_catalog,
    load_motor,
    load_screw,
    motor_ids,
    screw_ids,
)
from .components import Amplifier, Gearhead
from .drive import OUTPUTS, CurrentLoop, Drive, Energy
from .motor import DCMotor
from .screw import END_FIXITY, Gear, LeadScrew
from .tolerances import TOLERANCE_FIGURES, Tolerance, Tolerances

__all__ = [
    "DEFAULT_AMPLIFIER",
    "DEFAULT_MOTOR",
    "DEFAULT_SCREW",
    "END_FIXITY",
    "OUTPUTS",
    "TOLERANCE_FIGURES",
    "Amplifier",
    "Catalog",
    "CurrentLoop",
    "DCMotor",
    "Drive",
    "Energy",
    "Gear",
    "Gearhead",
    "LeadScrew",
    "Tolerance",
    "Tolerances",
    "load_amplifier",
    "load_catalog",
    "load_motor",
    "load_screw",
    "motor_ids",
    "screw_ids",
]
