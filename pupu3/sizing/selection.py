"""Selecting a drive: screen every candidate quickly, confirm the best by co-simulation.

Feasible first, then a stated objective (:data:`OBJECTIVES`, ``pupu3 size --objective``), with
candidates whose objective differs by less than the screening's error (:data:`SCREENING_ERROR`)
taken as ties and ranked by their worst margin (:func:`rank`):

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
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from motor_models.control_design import DesignError
from pupu3_model import InverseDynamics, RobotParameters, Trajectory, inverse_dynamics
from pupu3_model.cycles import DutyCycle, one_way

from ..cosim import CosimConfig, CosimResult, on_grid, run_cosimulation
from .figures import Candidate, Check, RobotLoads, Sizing, Thresholds, size_from_cosimulation
from .screening import screen_all, screening_forces


def _motor_size(sizing: Sizing) -> tuple[float, float]:
    return sizing.candidate.motor.nominal_torque, sizing.candidate.motor.rotor_inertia


def energy_per_cycle(sizing: Sizing) -> float:
    """[J] the electrical energy the supply delivers to the three actuators per cycle: what they
    draw where they motor, when a brake resistor burns what they return (the bus's
    ``energy_drawn``), or net of it, when the bus capacitance keeps it (``energy_net``, the sum of
    the legs' ``energy_per_cycle``)."""
    if sizing.bus is not None:
        return sizing.bus.energy_supplied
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
_NOISY = {"size": 2, "energy": 0, "margin": 0}
"""Objective name -> the place in its sort key of the figure screening estimates (the energy, or
the worst margin): before it the key is exact (a motor's sheet), from it on two candidates whose
figure differs by less than the screening's error are a tie (:func:`rank`)."""
SCREENING_ERROR = 0.06
"""The screening's largest error against the co-simulation on the figures the objectives rank
by, as a fraction: the energy per cycle relative to the co-simulation's, and the worst margin
(in margin units). Measured on the default cycle and the whole catalog (tests/test_verdict.py
checks every confirmed candidate against it, and the report states the run's own error)."""
DEFAULT_OBJECTIVE = "size"


def ranking_ties() -> str:
    """The ranking's rule for ties, in words."""
    return (f"; feasible first; candidates whose ranked figure differs by less than the screening's error"
            f" ({100 * SCREENING_ERROR:g} %) are ties, ranked by their worst margin")


def rank(sizings, objective: str, feasible, tolerance: float = SCREENING_ERROR) -> list[Sizing]:
    """``sizings`` feasible first (``feasible(sizing)`` true), then by ``objective``: candidates
    equal in the objective's exact part (the motor, for ``size``) whose estimated figure differs
    by less than ``tolerance`` from the first of their run (relatively for the energy, in margin
    units for the margin) are a tie, broken by the larger worst margin, then by the key's rest."""
    key, noisy = OBJECTIVES[objective][1], _NOISY[objective]
    ordered = sorted(sizings, key=lambda z: (not feasible(z), *key(z)))
    out: list[Sizing] = []
    group: list[tuple] = []

    def flush():
        out.extend(z for _, z in sorted(group, key=lambda item: (-worst_margin(item[1]), item[0][noisy + 1:])))
        group.clear()

    for sizing in ordered:
        k = (not feasible(sizing), *key(sizing))
        if group:
            lead = group[0][0]
            figure, first = k[noisy + 1], lead[noisy + 1]
            close = (figure - first <= tolerance * abs(first) if objective != "margin"
                     else figure - first <= tolerance)
            if k[:noisy + 1] != lead[:noisy + 1] or not close:
                flush()
        group.append((k, sizing))
    flush()
    return out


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
    undesignable: Mapping[str, str]  # candidate label -> why no cascade could be designed
    recommended: Sizing | None
    by_objective: tuple[str, ...] = ()
    loads: RobotLoads | None = None  # the robot's along the motion: the nut's reflected mass, the static forces
    left_out: tuple[str, ...] = ()  # what was not made a candidate, and why (a motor no --supply feeds, say)
    """Every candidate's label by the objective alone (ties broken by the worst margin), feasible
    or not; ``screened`` is the final ranking, feasible first by the best evidence (the
    co-simulation where it ran, else the screening), then this order."""

    def reasons(self, describe: Callable[[Check], str] | None = None) -> dict[str, str]:
        """Why each candidate the objective prefers to the recommendation lost (all of them if
        none passes); ``describe`` says a failed check in words (default :func:`failure`, SI
        units; the report gives engineers' units). A co-simulation's failed tracking is named as
        the controller's (its loops' tuning), apart from the drive's failures."""
        describe = describe or failure
        out = {}
        sizing_of = {s.candidate.label: s for s in self.screened}
        for label in self.by_objective or [s.candidate.label for s in self.screened]:
            sizing = sizing_of[label]
            if self.recommended is not None and label == self.recommended.candidate.label:
                break
            confirmed = self.confirmed.get(label)
            if not sizing.screened_in:
                out[label] = "screening: " + ", ".join(describe(c) for c in sizing.failed)
            elif label in self.undesignable:
                out[label] = "no controller: " + self.undesignable[label]
            elif confirmed is not None and confirmed.sizing.passed:  # within the objective's noise of the pick
                out[label] = ("a tie with the recommendation on the objective, ranked after it by its smaller worst"
                              f" margin ({100 * worst_margin(confirmed.sizing):.0f} %)")
            elif confirmed is not None:
                failed = confirmed.sizing.failed
                drive = [describe(c) for c in failed if c.quantity not in CONTROLLER_QUANTITIES]
                control = [describe(c) for c in failed if c.quantity in CONTROLLER_QUANTITIES]
                controller = "co-simulation, the controller (its loops' tuning, not the drive's size): "
                out[label] = "; ".join(([f"co-simulation: {', '.join(drive)}"] if drive else [])
                                       + ([controller + ", ".join(control)] if control else []))
            else:
                out[label] = "not co-simulated"
        return out

    def short_run(self) -> str | None:
        """What a finite repeat misses, when it covers less than three housing time constants of
        the recommendation's motor (the winding still climbing: its figure is short of continuous
        duty's), in words; None otherwise."""
        sizing = self.recommended
        if self.duty.repeat is None or sizing is None or not sizing.candidate.motor.thermal_known:
            return None
        motor, covered = sizing.candidate.motor, self.duty.repeat * self.duty.period
        if covered >= 3.0 * motor.tau_housing:
            return None
        worst = sizing.worst
        return (f"a short run: {self.duty.repeat} cycles cover {covered:.0f} s, less than three housing time constants"
                f" of the {motor.name} (3 x {motor.tau_housing:g} s); the winding rises"
                f" {worst.temperature_winding_peak - motor.ambient_temperature:.1f} K over them and"
                f" {worst.temperature_winding_continuous - motor.ambient_temperature:.1f} K in continuous duty")

    def screening_error(self) -> dict[str, float] | None:
        """The screening's largest error against the co-simulation over this run's confirmed
        candidates: the energy per cycle (relative to the co-simulation's) and the worst margin (in
        margin units); None when nothing was co-simulated. :data:`SCREENING_ERROR` is the bound the
        ranking's ties take."""
        screened = {s.candidate.label: s for s in self.screened}
        pairs = [(screened[label], confirmation.sizing) for label, confirmation in self.confirmed.items()]
        if not pairs:
            return None
        # the co-simulation alone has the tracking and end-stop checks: the worst over the shared ones
        def shared_margin(sizing, other):
            names = {c.check for c in other.checks}
            return min(c.margin for c in sizing.checks if c.check in names)

        return {"energy_per_cycle": max(abs(energy_per_cycle(a) / energy_per_cycle(b) - 1.0) for a, b in pairs),
                "margin": max(abs(shared_margin(a, b) - shared_margin(b, a)) for a, b in pairs)}

    def to_json(self) -> dict:
        return {
            "trajectory": self.trajectory.name,
            "one_way": self.duty.one_way,
            "repeat": "continuous" if self.duty.repeat is None else self.duty.repeat,
            "period": self.duty.period,
            "objective": self.objective,
            "ranking": OBJECTIVES[self.objective][0] + ranking_ties(),
            "screening_error": self.screening_error(),
            "loads": self.loads,
            "thermal_short_run": self.short_run() is not None,
            "thresholds": self.thresholds,
            "recommended": self.recommended,
            "runners_up": [{"candidate": label, "reason": reason} for label, reason in self.reasons().items()],
            "left_out": list(self.left_out),
            "screening": list(self.screened),
            "co_simulation": list(self.confirmed.values()),
        }


def runaway(check: Check) -> bool:
    """A winding whose resistance rises faster with its heat than the cooling takes it away has no
    steady state; the fixed point then runs off to meaningless temperatures."""
    return check.quantity == "temperature_rise_winding" and check.value > 5.0 * check.limit


CONTROLLER_QUANTITIES = frozenset({"max_tracking_error_settled"})
"""The checks that judge the controller (its loops' tuning) rather than the drive's size."""


def failure(check: Check) -> str:
    """One failed check in words, SI units (a ratio without a unit: "10", not "10 1"); an at-least
    check's value is below its limit."""
    unit = "" if check.unit in ("", "1") else f" {check.unit}"
    if runaway(check):
        return f"{check.check}: thermal runaway (no steady state below the {check.limit:.4g}{unit} limit)"
    relation = "<" if check.bound == "at least" else ">"
    return f"{check.check} {check.value:.4g} {relation} {check.limit:.4g}{unit}"


def select(params: RobotParameters, trajectory: Trajectory | DutyCycle, candidates: list[Candidate],
           thresholds: Thresholds | None = None, dt: float = 1e-3, confirm: int = 3, backend: str = "fmu",
           fmu_dir: str | Path | None = None, progress: bool | None = None,
           objective: str = DEFAULT_OBJECTIVE, left_out: Sequence[str] = (), crossover_hz: float | None = None,
           phase_margin_deg: float = 60.0) -> Selection:
    """Screen ``candidates``, rank them by ``objective`` (:data:`OBJECTIVES`), confirm the best by
    co-simulation, recommend one (or none).

    ``trajectory`` is a duty cycle (:class:`~pupu3_model.cycles.DutyCycle`: its repetition and,
    for a one-way motion, its dwell replace ``thresholds``'), or a trajectory sized as a one-way
    motion repeated with ``thresholds.dwell``. ``left_out`` says what the caller did not make a
    candidate, and why (the report lists it). Each finalist is co-simulated under its
    amplifier's cascade (``pupu3.cosim``), its position loop at ``crossover_hz`` [Hz] (None: the
    highest the drive allows) with ``phase_margin_deg`` [deg] on the robot's worst mode.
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
    loads = RobotLoads.along(params, forces.lambda_)  # the robot's, along this motion: the same for every drive
    everyone = screen_all(candidates, params, screening_forces(forces), thresholds, loads)
    by_objective = rank(everyone, objective, lambda z: True)
    # the order the co-simulation confirms in: those screening keeps first, then the objective
    screened = tuple(rank(everyone, objective, lambda z: z.screened_in))
    confirmed: dict[str, Confirmation] = {}
    undesignable: dict[str, str] = {}
    runs: dict[tuple, CosimResult | DesignError] = {}  # one co-simulation per drive and amplifier
    recommended = None
    for sizing in screened:
        if not sizing.screened_in:
            continue
        if len(confirmed) >= confirm and recommended is not None:
            break
        candidate = sizing.candidate
        # the amplifier's cascade controls the drive: its loops and limits belong to the run
        drive = (candidate.motor, candidate.screw, candidate.gear, candidate.amplifier)
        if drive not in runs:
            config = CosimConfig(motor=candidate.motor, screw=candidate.screw, gear=candidate.gear, dt=dt,
                                 amplifier=candidate.amplifier, crossover_hz=crossover_hz,
                                 phase_margin_deg=phase_margin_deg)
            try:
                runs[drive] = run_cosimulation(params, motion, config, backend=backend, fmu_dir=fmu_dir,
                                               progress=progress)
            except DesignError as error:  # no controller for this drive: it cannot do the job
                runs[drive] = error
        result = runs[drive]
        if isinstance(result, DesignError):
            undesignable[candidate.label] = str(result)
            continue
        confirmation = Confirmation(size_from_cosimulation(candidate, params, result.columns, thresholds, loads),
                                    result)
        confirmed[candidate.label] = confirmation
        if confirmation.sizing.passed and recommended is None:
            recommended = confirmation.sizing
    # feasible first by the best evidence: the co-simulation where it ran, else the screening's true limits
    final = sorted(screened, key=lambda z: not (confirmed[z.candidate.label].sizing.passed
                                                  if z.candidate.label in confirmed else z.passed))
    return Selection(trajectory=motion, duty=duty, forces=forces, thresholds=thresholds, objective=objective,
                     screened=tuple(final), confirmed=confirmed, undesignable=undesignable, recommended=recommended,
                     by_objective=tuple(z.candidate.label for z in by_objective), loads=loads,
                     left_out=tuple(left_out))
