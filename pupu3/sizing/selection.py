"""Selecting a drive: screen every candidate quickly, confirm the best by co-simulation.

Feasible first, then a stated objective (:data:`OBJECTIVES`, ``pupu3 size --objective``):

- ``size`` (the default): the smallest motor (lower nominal torque, then lower rotor inertia),
  then the lowest energy per cycle of the three actuators, then the lower gear ratio;
- ``energy``: the lowest energy per cycle, then the smallest motor;
- ``margin``: the largest worst margin over every check, then the smallest motor.

Every candidate is screened from the inverse dynamics' force profile and ranked by the
objective on its screening figures; the screened-in ones are co-simulated in rank order (at
least ``confirm`` of them, and on until one passes every check); the recommendation is the
first in rank order whose co-simulation passes every check. Each candidate ranked before it is
listed with the check it failed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from motor_models.control_design import DesignError
from pupu3_model import InverseDynamics, RobotParameters, Trajectory, inverse_dynamics
from pupu3_model.cycles import DutyCycle, one_way

from ..cosim import CosimConfig, CosimResult, on_grid, run_cosimulation
from .figures import Candidate, Check, Sizing, Thresholds, size_from_cosimulation
from .screening import screen_all, screening_forces


def _motor_size(sizing: Sizing) -> tuple[float, float]:
    return sizing.candidate.motor.nominal_torque, sizing.candidate.motor.rotor_inertia


def energy_per_cycle(sizing: Sizing) -> float:
    """[J] electrical energy the three actuators draw per cycle (the sum of the legs')."""
    return sum(figures.energy_per_cycle for figures in sizing.legs.values())


def worst_margin(sizing: Sizing) -> float:
    """The smallest margin over every check (1 - value / limit; negative: failed)."""
    return min(check.margin for check in sizing.checks)


OBJECTIVES = {
    "size": ("smallest motor (lower nominal torque, then lower rotor inertia), then lowest energy per cycle,"
             " then lower gear ratio",
             lambda z: (*_motor_size(z), energy_per_cycle(z), z.candidate.gear.ratio)),
    "energy": ("lowest energy per cycle, then smallest motor",
               lambda z: (energy_per_cycle(z), *_motor_size(z), z.candidate.gear.ratio)),
    "margin": ("largest worst margin over every check, then smallest motor",
               lambda z: (-worst_margin(z), *_motor_size(z), z.candidate.gear.ratio)),
}
"""Objective name -> (what it ranks by, in words; the sort key of a screened :class:`Sizing`)."""
DEFAULT_OBJECTIVE = "size"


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
    duty: DutyCycle = field(metadata={"json": False})
    forces: InverseDynamics
    thresholds: Thresholds
    objective: str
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
            if not sizing.screened_in:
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
            "one_way": self.duty.one_way,
            "repeat": "continuous" if self.duty.repeat is None else self.duty.repeat,
            "period": self.duty.period,
            "objective": self.objective,
            "ranking": OBJECTIVES[self.objective][0],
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
    """One failed check in words (a ratio without a unit: "10", not "10 1")."""
    unit = "" if check.unit in ("", "1") else f" {check.unit}"
    if runaway(check):
        return f"{check.check}: thermal runaway (no steady state below the {check.limit:.4g}{unit} limit)"
    return f"{check.check} {check.value:.4g} > {check.limit:.4g}{unit}"


def select(params: RobotParameters, trajectory: Trajectory | DutyCycle, candidates: list[Candidate],
           thresholds: Thresholds | None = None, dt: float = 1e-3, confirm: int = 3, backend: str = "fmu",
           fmu_dir: str | Path | None = None, progress: bool | None = None,
           objective: str = DEFAULT_OBJECTIVE) -> Selection:
    """Screen ``candidates``, rank them by ``objective`` (:data:`OBJECTIVES`), confirm the best by
    co-simulation, recommend one (or none).

    ``trajectory`` is a duty cycle (:class:`~pupu3_model.cycles.DutyCycle`: its repetition and,
    for a one-way motion, its dwell replace ``thresholds``'), or a trajectory sized as a one-way
    motion repeated with ``thresholds.dwell``.
    """
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    thresholds = thresholds or Thresholds()
    if isinstance(trajectory, DutyCycle):
        duty = trajectory
        thresholds = dataclasses.replace(thresholds, dwell=duty.dwell, repeat=duty.repeat)
    else:
        duty = one_way(trajectory, thresholds.dwell, thresholds.repeat)
    trajectory = duty.trajectory
    motion = on_grid(trajectory, dt)
    forces = inverse_dynamics(params, motion)
    screened = tuple(sorted(screen_all(candidates, params, screening_forces(forces), thresholds),
                            key=OBJECTIVES[objective][1]))
    confirmed: dict[str, Confirmation] = {}
    undesignable: dict[str, str] = {}
    runs: dict[tuple, CosimResult | DesignError] = {}  # one co-simulation per drive, whatever its amplifier
    recommended = None
    for sizing in screened:
        if not sizing.screened_in:
            continue
        if len(confirmed) >= confirm and recommended is not None:
            break
        candidate = sizing.candidate
        drive = (candidate.motor, candidate.screw, candidate.gear)
        if drive not in runs:
            config = CosimConfig(motor=candidate.motor, screw=candidate.screw, gear=candidate.gear, dt=dt)
            try:
                runs[drive] = run_cosimulation(params, motion, config, backend=backend, fmu_dir=fmu_dir,
                                               progress=progress)
            except DesignError as error:  # no position loop for this drive: it cannot do the job
                runs[drive] = error
        result = runs[drive]
        if isinstance(result, DesignError):
            undesignable[candidate.label] = str(result)
            continue
        confirmation = Confirmation(size_from_cosimulation(candidate, params, result.columns, thresholds), result)
        confirmed[candidate.label] = confirmation
        if confirmation.sizing.passed and recommended is None:
            recommended = confirmation.sizing
    return Selection(trajectory=motion, duty=duty, forces=forces, thresholds=thresholds, objective=objective,
                     screened=screened,
                     confirmed=confirmed, undesignable=undesignable, recommended=recommended)
