"""Many co-simulations that share a trajectory and a step, stepped together.

``run_ensemble(cases, trajectory)`` yields, case by case and in order, what
``run_cosimulation(case.params, trajectory, case.config, backend="python")`` returns for each
case, or the error (a :class:`pupu3_model.errors.Pupu3Error`, or a
:class:`motor_models.control_design.DesignError`) that call would raise: one case that cannot
be simulated does not stop the others.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from motor_models.control_design import DesignError
from pupu3_model import RobotParameters, Trajectory
from pupu3_model.errors import Pupu3Error

from .master import CosimConfig, CosimResult, run_cosimulation


@dataclass(frozen=True)
class EnsembleCase:
    """One case of an ensemble: the plant robot and what to simulate besides it."""

    params: RobotParameters
    config: CosimConfig


def run_ensemble(cases: Sequence[EnsembleCase], trajectory: Trajectory, progress: bool | None = None,
                 ) -> Iterator[CosimResult | Pupu3Error | DesignError]:
    """Each case's co-simulation along ``trajectory`` (all cases must share its ``config.dt``),
    in order; a case that cannot be simulated yields its error instead of a result."""
    for case in cases:
        try:
            yield run_cosimulation(case.params, trajectory, case.config, backend="python", progress=False)
        except (Pupu3Error, DesignError) as error:
            yield error
