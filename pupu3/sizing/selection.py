"""Selecting a drive: screen every candidate quickly, confirm the best by co-simulation.

Ranking (documented, and what "best" means here): smaller motor first, i.e. lower nominal torque,
then lower rotor inertia; then the smaller screw (diameter, then lead), then the lower gear
ratio. Every candidate is screened from the inverse dynamics' force profile; the screened-in
ones are co-simulated in rank order (at least ``confirm`` of them, and on until one passes every
check); the recommendation is the first in rank order whose co-simulation passes every check.
Each candidate ranked before it is listed with the checks it failed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from motor_models.control_design import DesignError
from pupu3_model import InverseDynamics, RobotParameters, Trajectory, inverse_dynamics

from ..cosim import CosimConfig, CosimResult, on_grid, run_cosimulation
from .figures import Candidate, Check, Sizing, Thresholds, size_from_cosimulation
from .screening import screen

RANKING = ("smaller motor first: lower nominal torque, then lower rotor inertia; then the smaller screw"
           " (diameter, then lead), then the lower gear ratio")


@dataclass(frozen=True)
class Confirmation:
    """A candidate's co-simulation and the sizing from its time series."""

    sizing: Sizing
    result: CosimResult = field(metadata={"json": False})

    def to_json(self) -> dict:
        return {"sizing": self.sizing, "summary": self.result.summary}


@dataclass(frozen=True)
class Selection:
    """The outcome: every candidate's screening (ranked), the co-simulated finalists, the pick."""

    trajectory: Trajectory
    forces: InverseDynamics
    thresholds: Thresholds
    screened: tuple[Sizing, ...]
    confirmed: Mapping[str, Confirmation]  # by candidate label, in the order they ran
    undesignable: Mapping[str, str]  # candidate label -> why no PID could be designed
    recommended: Sizing | None

    def reasons(self) -> dict[str, str]:
        """Why each candidate ranked before the recommendation lost (all of them if none)."""
        out = {}
        for sizing in self.screened:
            label = sizing.candidate.label
            if self.recommended is not None and label == self.recommended.candidate.label:
                break
            confirmed = self.confirmed.get(label)
            if not sizing.passed:
                out[label] = "screening: " + ", ".join(failure(c) for c in sizing.failed)
            elif label in self.undesignable:
                out[label] = "no position loop: " + self.undesignable[label]
            elif confirmed is not None:
                out[label] = "co-simulation: " + ", ".join(failure(c) for c in confirmed.sizing.failed)
            else:
                out[label] = "not co-simulated"
        return out

    def to_json(self) -> dict:
        return {
            "trajectory": self.trajectory.name,
            "ranking": RANKING,
            "thresholds": self.thresholds,
            "recommended": self.recommended,
            "runners_up": [{"candidate": label, "reason": reason} for label, reason in self.reasons().items()],
            "screening": list(self.screened),
            "co_simulation": list(self.confirmed.values()),
        }


def runaway(check: Check) -> bool:
    """A winding whose resistance rises faster with its heat than the cooling takes it away has no
    steady state; the fixed point then runs off to meaningless temperatures."""
    return check.quantity == "temperature_rise_winding" and check.value > 5.0 * check.limit


def failure(check: Check) -> str:
    """One failed check in words."""
    if runaway(check):
        return f"{check.check}: thermal runaway (no steady state below the {check.limit:.4g} {check.unit} limit)"
    return f"{check.check} {check.value:.4g} > {check.limit:.4g} {check.unit}"


def select(params: RobotParameters, trajectory: Trajectory, candidates: list[Candidate],
           thresholds: Thresholds | None = None, dt: float = 1e-3, confirm: int = 3, backend: str = "fmu",
           fmu_dir: str | Path | None = None, progress: bool | None = None) -> Selection:
    """Screen ``candidates``, confirm the best by co-simulation, recommend one (or none)."""
    thresholds = thresholds or Thresholds()
    motion = on_grid(trajectory, dt)
    forces = inverse_dynamics(params, motion)
    ranked = sorted(candidates, key=Candidate.rank_key)
    screened = tuple(screen(candidate, params, forces, thresholds) for candidate in ranked)
    confirmed: dict[str, Confirmation] = {}
    undesignable: dict[str, str] = {}
    recommended = None
    for sizing in screened:
        if not sizing.passed:
            continue
        if len(confirmed) >= confirm and recommended is not None:
            break
        candidate = sizing.candidate
        config = CosimConfig(motor=candidate.motor, screw=candidate.screw, gear=candidate.gear, dt=dt)
        try:
            result = run_cosimulation(params, motion, config, backend=backend, fmu_dir=fmu_dir, progress=progress)
        except DesignError as error:  # no position loop for this drive: it cannot do the job
            undesignable[candidate.label] = str(error)
            continue
        confirmation = Confirmation(size_from_cosimulation(candidate, params, result.columns, thresholds), result)
        confirmed[candidate.label] = confirmation
        if confirmation.sizing.passed and recommended is None:
            recommended = confirmation.sizing
    return Selection(trajectory=motion, forces=forces, thresholds=thresholds, screened=screened, confirmed=confirmed,
                     undesignable=undesignable, recommended=recommended)
