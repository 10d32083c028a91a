"""pupu3_model: kinematics and inverse dynamics of the 3-PUU translational parallel robot.

Pure numpy, no FMI: the FMUs in ``fmu_src`` and the application in ``pupu3`` only adapt it.
Conventions (frames, signs, the paper's parameters and equations) are in ``docs/conventions.md``;
every name and unit is in the one table of :mod:`pupu3_model.quantities`.
"""

from .cycles import CYCLES, DutyCycle, builtin_cycle, named_motion, read_cycle
from .dynamics import (
    CSV_COLUMNS,
    FORCE_FAMILIES,
    OUTPUT_COLUMNS,
    InverseDynamics,
    InverseDynamicsModel,
    SampleOutputs,
    inverse_dynamics,
)
from .energy import mechanical_energy
from .errors import DriveError, ParameterError, Pupu3Error, SingularityError, TrajectoryError, WorkspaceError
from .kinematics import BODIES, DEFAULT_MAX_CONDITION, Kinematics, kinematics
from .newton_euler import JOINTS, JointReactions, newton_euler
from .parameters import LEGS, RobotParameters
from .trajectories import EXAMPLES, MOTION_INPUTS, PROFILES, Trajectory, example, read_csv, straight_move

__version__ = "0.1.0"
"""The version of pupu3 (all four packages), in this one place; pyproject.toml reads it."""

__all__ = [
    "BODIES",
    "CSV_COLUMNS",
    "CYCLES",
    "DEFAULT_MAX_CONDITION",
    "EXAMPLES",
    "FORCE_FAMILIES",
    "JOINTS",
    "LEGS",
    "MOTION_INPUTS",
    "OUTPUT_COLUMNS",
    "PROFILES",
    "DriveError",
    "DutyCycle",
    "InverseDynamics",
    "InverseDynamicsModel",
    "JointReactions",
    "Kinematics",
    "ParameterError",
    "Pupu3Error",
    "RobotParameters",
    "SampleOutputs",
    "SingularityError",
    "Trajectory",
    "TrajectoryError",
    "WorkspaceError",
    "__version__",
    "builtin_cycle",
    "example",
    "inverse_dynamics",
    "kinematics",
    "mechanical_energy",
    "named_motion",
    "newton_euler",
    "read_csv",
    "read_cycle",
    "straight_move",
]
