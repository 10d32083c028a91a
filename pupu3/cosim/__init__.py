"""The co-simulation: a fixed-step master coupling the robot model, PID loops and three drives,
through the FMUs (fmpy) or the same models stepped directly, and the summary of a run."""

from .master import DEFAULT_MOTOR, DEFAULT_SCREW, PER_LEG_COLUMNS, CosimConfig, CosimResult, on_grid, run_cosimulation
from .summary import SETTLING_TIME, ControllerSummary, CosimSummary, LegSummary

__all__ = [
    "DEFAULT_MOTOR", "DEFAULT_SCREW", "PER_LEG_COLUMNS", "SETTLING_TIME", "ControllerSummary", "CosimConfig",
    "CosimResult", "CosimSummary", "LegSummary", "on_grid", "run_cosimulation",
]
