"""The verdict with its odds: the finalists of a sizing co-simulated over sampled tolerances.

``pupu3 size --samples N`` (docs/sizing.md, "pupu3 size --samples"): after the nominal verdict
(:func:`~pupu3.sizing.selection.select`), each finalist (every co-simulated candidate, in rank
order) is co-simulated over the same N sampled cases of the tolerances
(:mod:`motor_models.tolerances`: a Latin hypercube or a Sobol sequence, reproducible from the
seed). Each case is the sampled plant (the finalist's motor, screw and gear, and the robot, each
with its sampled figures) under the controller commissioned on the catalog's drive and the
nominal robot (``CosimConfig.controller_drive``, ``controller_params``): what a machine built
from parts within their tolerances does under loops tuned on the data sheets. All N cases of a
finalist run through one :func:`~pupu3.cosim.ensemble.run_ensemble` call, and each result is
reduced to its checks as it arrives (no time series is kept).

Per finalist and check: the probability of passing with its two-sided interval at
``confidence``, the margin's 5th percentile, the worst sampled case and the rank correlation of
the margin with each toleranced figure (:mod:`pupu3.sizing.odds`). The recommendation is the
first finalist in rank order whose probability of passing every check at once has a one-sided
lower bound (at ``confidence``) of at least ``required``.

A case that cannot be co-simulated (its error: a drive no loop holds, a robot driven out of its
workspace) fails every check. It has no margins: its margins are NaN in :class:`FinalistOdds`'
arrays and empty in the per-sample tables, its ``failure`` says why; the percentiles, the
sensitivities and the worst ran case are over the cases that ran (``samples_run``), and a
check's ``worst_case`` is that failed case (``margin`` null) when there is one.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from motor_models.tolerances import Tolerances, apply, check_components, draw
from pupu3_model import RobotParameters
from pupu3_model.errors import ParameterError, Pupu3Error

from ..cosim import CosimConfig
from ..cosim.ensemble import EnsembleCase, run_ensemble
from .figures import Candidate, Check, RobotLoads, size_from_cosimulation
from .odds import (
    DEFAULT_CONFIDENCE,
    DEFAULT_REQUIRED,
    lower_bound,
    margin_percentile,
    pass_probability,
    samples_needed,
    sensitivity,
)
from .selection import Selection

DEFAULT_SEED = 0
"""The seed of the sampled cases when none is given: the same command gives the same cases, and
the same odds, on every run."""
MAX_SAMPLES = 100_000
"""The most samples ``pupu3 size --samples`` takes: its per-sample table and its arrays stay a
few tens of MB per finalist."""
METHODS = ("lhs", "sobol")
"""How the cases are drawn (scipy.stats.qmc): a Latin hypercube (default) or a scrambled Sobol
sequence (best at a power of two samples)."""
MARGIN_QUANTILE = 5.0
"""[%] the percentile of each check's margin over the samples that is reported (``margin_p5``)."""


def check_key(check: Check) -> str:
    """A check's key among a candidate's checks: its reserve's key (``amplifier_peak_current``),
    or, for the checks without a reserve, its quantity (``voltage_supply_max``,
    ``end_stop_contacts``). Unlike the quantity (the motor's and the amplifier's continuous
    current both judge ``rms_current``) it names one check; ``margin_<key>`` is its column in
    the per-sample tables."""
    return check.reserve_key or check.quantity


def graded(check: Check) -> bool:
    """Whether a check has a margin to grade (not a yes/no check: held by the screw, no end stop)."""
    return not (check.limit_maker == 0.0 and check.bound == "at most")


@dataclass(frozen=True)
class Interval:
    """A probability of passing estimated from the samples: the fraction that passed, its
    two-sided Clopper-Pearson interval at the run's confidence, and its one-sided lower bound at
    the same confidence (what the recommendation compares with the required probability)."""

    probability: float
    probability_low: float
    probability_high: float
    probability_lower_bound: float

    @classmethod
    def of(cls, passed: np.ndarray, confidence: float) -> Interval:
        estimate, low, high = pass_probability(passed, confidence)
        return cls(float(estimate), float(low), float(high), float(lower_bound(passed, confidence)))


@dataclass(frozen=True)
class Correlation:
    """The rank correlation (Spearman) of a check's margin with one toleranced figure over the
    samples: negative when a larger figure costs margin."""

    figure: str
    rank_correlation: float


@dataclass(frozen=True)
class WorstCase:
    """A check's worst sampled case: its ``sample`` index, its ``margin`` and ``value`` (null when
    the case could not be co-simulated: then ``failure`` says why)."""

    sample: int
    margin: float | None
    value: float | None
    failure: str = ""


@dataclass(frozen=True)
class CheckOdds:
    """One check of a finalist over the samples (``check_key``: :func:`check_key`)."""

    check_key: str
    check: str
    quantity: str
    unit: str
    bound: str
    limit: float
    margin_nominal: float
    passed_nominal: bool
    odds: Interval
    margin_p5: float | None  # None: no sample ran
    worst_case: WorstCase
    sensitivity: tuple[Correlation, ...]
    graded: bool = field(default=True, metadata={"json": False})  # a margin to grade (not a yes/no check)


@dataclass(frozen=True)
class Rerun:
    """What reruns one sampled case with ``pupu3 cosim``: the files it needs (written beside the
    summary) and the command, run from the folder ``pupu3 size`` ran in."""

    sample: int
    rerun_files: tuple[str, ...]
    rerun_command: tuple[str, ...]


@dataclass(frozen=True)
class FinalistOdds:
    """One finalist over the samples: every check's odds, the odds of passing every check at
    once, its worst case and the arrays behind them (not in JSON: the per-sample tables)."""

    candidate: str
    rank: int
    passed_nominal: bool
    odds: Interval
    samples_run: int
    worst_sample: int
    checks: tuple[CheckOdds, ...]
    recommended: bool = False
    reruns: tuple[Rerun, ...] = ()
    samples_chattering: int = 0  # samples whose run warned of chatter (pupu3.cosim.summary.run_warnings)
    margins: np.ndarray = field(default=None, repr=False, compare=False, metadata={"json": False})  # (N, checks)
    values: np.ndarray = field(default=None, repr=False, compare=False, metadata={"json": False})  # (N, checks)
    passed: np.ndarray = field(default=None, repr=False, compare=False, metadata={"json": False})  # (N,) every check
    failures: tuple[str, ...] = field(default=(), repr=False, compare=False, metadata={"json": False})  # "" ran
    warnings: tuple[str, ...] = field(default=(), repr=False, compare=False, metadata={"json": False})  # kinds
    sampled: tuple = field(default=(), repr=False, compare=False, metadata={"json": False})  # (candidate, params)
    nominal: Candidate | None = field(default=None, repr=False, compare=False, metadata={"json": False})

    def check_keys(self) -> tuple[str, ...]:
        return tuple(c.check_key for c in self.checks)


@dataclass(frozen=True)
class Odds:
    """The odds of a sizing (``summary.json``'s ``odds``): the tolerances sampled, how, and each
    finalist's; ``recommended`` the first finalist in rank order whose lower bound of passing
    every check is at least ``required`` (None: none)."""

    tolerances: Tolerances
    samples: int
    seed: int
    sampling: str
    required: float
    confidence: float
    samples_needed: int
    deviations: np.ndarray = field(repr=False, compare=False, metadata={"json": False})  # (N, figures)
    finalists: tuple[FinalistOdds, ...] = ()
    recommended: str | None = None
    dt: float = field(default=1e-3, metadata={"json": False})
    crossover_hz: float | None = field(default=None, metadata={"json": False})
    phase_margin_deg: float = field(default=60.0, metadata={"json": False})
    params: RobotParameters | None = field(default=None, repr=False, compare=False, metadata={"json": False})
    motion_arguments: tuple[str, ...] = field(default=(), metadata={"json": False})

    @property
    def figures(self) -> tuple[str, ...]:
        return self.tolerances.figures

    def to_json(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.metadata.get("json", True)}
        out["tolerances"] = self.tolerances.to_json()
        return out


class TooFewSamples(Pupu3Error, ValueError):
    """Fewer samples than could ever show the required probability at the confidence."""


def check_samples(samples: int, required: float, confidence: float = DEFAULT_CONFIDENCE) -> None:
    """Refuse (:class:`TooFewSamples`) a number of samples that cannot show ``required`` at
    ``confidence`` even when every sample passes."""
    needed = samples_needed(required, confidence)
    if samples < needed:
        raise TooFewSamples(f"--samples {samples} cannot show a probability of passing of {required:g}: even with"
                            f" every sample passing, that needs at least {needed} samples at"
                            f" {100 * confidence:g} % confidence")


def sampled_candidate(candidate: Candidate, motor, screw, gear) -> Candidate:
    """``candidate`` with its sampled parts; a gearhead keeps its limits (they are not
    toleranced) and takes the sampled gear's figures."""
    gearhead = candidate.gearhead
    if gearhead is not None:
        gearhead = dataclasses.replace(gearhead, ratio=gear.ratio, efficiency=gear.efficiency, inertia=gear.inertia)
    return dataclasses.replace(candidate, motor=motor, screw=screw, gear=gear, gearhead=gearhead)


def finalists_of(selection: Selection) -> list[Candidate]:
    """The co-simulated candidates of ``selection``, in rank order."""
    return [s.candidate for s in selection.screened if s.candidate.label in selection.confirmed]


def run_odds(selection: Selection, params: RobotParameters, tolerances: Tolerances, samples: int,
             seed: int = DEFAULT_SEED, sampling: str = "lhs", required: float = DEFAULT_REQUIRED,
             confidence: float = DEFAULT_CONFIDENCE, dt: float = 1e-3, crossover_hz: float | None = None,
             phase_margin_deg: float = 60.0, progress: bool | None = None,
             motion_arguments: Sequence[str] = ()) -> Odds:
    """Each finalist of ``selection`` (made with ``params``, ``dt``, ``crossover_hz`` and
    ``phase_margin_deg``) co-simulated over ``samples`` cases of ``tolerances`` drawn by
    ``sampling`` from ``seed``; the same cases for every finalist. Refuses too few samples to
    show ``required`` (:func:`check_samples`), and tolerances that could draw a finalist's part
    out of its range (``check_components``: a ParameterError naming the finalist, before any
    sample runs). ``motion_arguments`` name the motion on a
    ``pupu3 cosim`` command line (``--cycle``, ``--example``, ``--trajectory``): the reruns'."""
    if sampling not in METHODS:
        raise ValueError(f"sampling must be one of {', '.join(METHODS)}, got {sampling!r}")
    if not 1 <= samples <= MAX_SAMPLES:
        raise ValueError(f"samples must lie in [1, {MAX_SAMPLES}], got {samples}")
    check_samples(samples, required, confidence)
    for candidate in finalists_of(selection):  # tolerances that could draw a part out of its range: refused
        try:
            check_components(tolerances, candidate.motor, candidate.screw, candidate.gear, params)
        except ParameterError as error:
            raise ParameterError([f"the tolerances on finalist {candidate.label}: {problem}"
                                  for problem in error.problems]) from None
    deviations = np.asarray(draw(tolerances, samples, seed=seed, method=sampling), dtype=float)
    finalists = [_finalist(selection, params, tolerances, deviations, candidate, rank, confidence, dt, crossover_hz,
                           phase_margin_deg, progress)
                 for rank, candidate in enumerate(finalists_of(selection), start=1)]
    pick = next((f.candidate for f in finalists if f.odds.probability_lower_bound >= required), None)
    finalists = [dataclasses.replace(f, recommended=f.candidate == pick) for f in finalists]
    return Odds(tolerances=tolerances, samples=samples, seed=seed, sampling=sampling, required=required,
                confidence=confidence, samples_needed=samples_needed(required, confidence), deviations=deviations,
                finalists=tuple(finalists), recommended=pick, dt=dt, crossover_hz=crossover_hz,
                phase_margin_deg=phase_margin_deg, params=params, motion_arguments=tuple(motion_arguments))


def _finalist(selection: Selection, params: RobotParameters, tolerances: Tolerances, deviations: np.ndarray,
              candidate: Candidate, rank: int, confidence: float, dt: float, crossover_hz: float | None,
              phase_margin_deg: float, progress: bool | None) -> FinalistOdds:
    nominal = selection.confirmed[candidate.label].sizing
    keys = [check_key(c) for c in nominal.checks]
    if len(set(keys)) != len(keys):  # a bug: two checks of one candidate would share a column
        raise AssertionError(f"{candidate.label}: check keys repeat: {keys}")
    n = len(deviations)
    margins = np.full((n, len(keys)), np.nan)
    values = np.full((n, len(keys)), np.nan)
    check_passed = np.zeros((n, len(keys)), dtype=bool)  # each sample's own verdict (its limit: a sampled ambient
    # moves the winding's allowed rise)
    failures = [""] * n
    sampled: list[tuple[Candidate, RobotParameters]] = []
    cases: list[EnsembleCase] = []
    to_case: list[int] = []  # sample index of each ensemble case
    drive = (candidate.motor, candidate.screw, candidate.gear)
    for k, row in enumerate(deviations):
        try:
            motor, screw, gear, robot = apply(tolerances, row, *drive, params)
            plant = sampled_candidate(candidate, motor, screw, gear)
        except Pupu3Error as error:  # a sampled figure out of its range: this case cannot be built
            failures[k] = f"{type(error).__name__}: {error}"
            sampled.append((candidate, params))
            continue
        sampled.append((plant, robot))
        config = CosimConfig(motor=plant.motor, screw=plant.screw, gear=plant.gear, controller_drive=drive,
                             controller_params=params, amplifier=candidate.amplifier, dt=dt,
                             crossover_hz=crossover_hz, phase_margin_deg=phase_margin_deg)
        cases.append(EnsembleCase(robot, config))
        to_case.append(k)
    loads: dict[RobotParameters, RobotLoads] = {params: selection.loads}
    warned = [""] * n
    for k, result in zip(to_case, run_ensemble(cases, selection.trajectory, progress=progress), strict=True):
        if isinstance(result, Exception):
            failures[k] = f"{type(result).__name__}: {result}"
            continue
        warned[k] = ", ".join(sorted({w.warning for w in result.summary.warnings}))
        plant, robot = sampled[k]
        if robot not in loads:  # a sampled payload: its robot's reflected mass and static forces
            loads[robot] = RobotLoads.along(robot, selection.forces.lambda_)
        sizing = size_from_cosimulation(plant, robot, result.columns, selection.thresholds, loads[robot])
        by_key = {check_key(c): c for c in sizing.checks}
        for j, key in enumerate(keys):
            check = by_key.get(key)
            if check is not None:  # (a check the sample lacks fails)
                margins[k, j], values[k, j], check_passed[k, j] = check.margin, check.value, check.passed
    ran = np.array([not failure for failure in failures])
    passed = np.all(check_passed, axis=1)
    graded_columns = [j for j, c in enumerate(nominal.checks) if graded(c)] or list(range(len(keys)))
    least = np.min(np.where(np.isnan(margins[:, graded_columns]), np.inf, margins[:, graded_columns]), axis=1)
    worst_sample = int(np.flatnonzero(~ran)[0]) if not ran.all() else int(np.argmin(least))
    checks = []
    for j, c in enumerate(nominal.checks):
        made = ran & ~np.isnan(margins[:, j])  # a check a sample lacks (never seen) has no margin there
        column = margins[made, j]
        correlations = (sensitivity(deviations[made], column) if column.size > 1 else np.zeros(deviations.shape[1]))
        if not ran.all():
            k = int(np.flatnonzero(~ran)[0])
            worst = WorstCase(k, None, None, failures[k])
        elif column.size:
            k = int(np.flatnonzero(made)[np.argmin(column)])
            worst = WorstCase(k, float(margins[k, j]), float(values[k, j]))
        else:
            worst = WorstCase(0, None, None, "no sample made this check")
        checks.append(CheckOdds(
            check_key=keys[j], check=c.check, quantity=c.quantity, unit=c.unit, bound=c.bound, limit=c.limit,
            margin_nominal=c.margin, passed_nominal=c.passed, odds=Interval.of(check_passed[:, j], confidence),
            margin_p5=float(margin_percentile(column, MARGIN_QUANTILE)) if column.size else None, worst_case=worst,
            sensitivity=tuple(Correlation(figure, float(rho))
                              for figure, rho in zip(tolerances.figures, correlations, strict=True)),
            graded=graded(c)))
    return FinalistOdds(candidate=candidate.label, rank=rank, passed_nominal=nominal.passed,
                        odds=Interval.of(passed, confidence), samples_run=int(ran.sum()), worst_sample=worst_sample,
                        checks=tuple(checks), margins=margins, values=values, passed=passed,
                        samples_chattering=sum("chatter" in w for w in warned),
                        failures=tuple(failures), warnings=tuple(warned), sampled=tuple(sampled), nominal=candidate)


# ---------------------------------------------------------------------- rerunning a case
def _toml_value(value) -> str:
    import json

    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            raise ValueError("NaN has no place in a catalog")
        return "inf" if value == math.inf else "-inf" if value == -math.inf else repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(float(v) if isinstance(v, np.floating) else v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} as TOML")


def part_table(kind: str, part_id: str, part) -> str:
    """A catalog entry ``[kind."part_id"]`` holding every figure of ``part`` (a frozen
    dataclass: a motor, screw, amplifier) as it is, so that the catalog builds an equal part; a
    figure that is None (unknown, or derived) is left out, as in the built-in files."""
    lines = [f"[{kind}.{_toml_value(part_id)}]"]
    for f in dataclasses.fields(part):
        value = getattr(part, f.name)
        if f.name == "name" or not f.compare or value is None:
            continue
        lines.append(f"{f.name} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def robot_toml(params: RobotParameters) -> str:
    """``params`` as a robot file (``--params``) that reads back to equal parameters."""
    from pupu3_model.parameters import INERTIA_FIELDS, LIMIT_FIELDS, SCALAR_FIELDS

    lines = [f"{name} = {_toml_value(float(getattr(params, name)))}" for name in SCALAR_FIELDS]
    lines += [f"{name} = {_toml_value([[float(v) for v in row] for row in np.asarray(getattr(params, name))])}"
              for name in INERTIA_FIELDS if getattr(params, name) is not None]  # None: the default tensor
    lines += [f"{name} = {_toml_value(float(getattr(params, name)))}" for name in LIMIT_FIELDS
              if math.isfinite(getattr(params, name))]
    return "\n".join(lines) + "\n"


def rerun_files(odds: Odds, finalist: FinalistOdds, sample: int, folder: str) -> tuple[dict[str, str], Rerun]:
    """The files (name in ``folder`` -> text) and the ``pupu3 cosim`` command that rerun
    ``sample`` of ``finalist``: a catalog with the sampled parts (``<id>.sample-<k>``) and the
    catalog's (``<id>.nominal``, the controller's), the sampled robot and the nominal one (the
    controller's belief)."""
    candidate = finalist.nominal
    plant, robot = finalist.sampled[sample]
    stem = f"{finalist.rank}-{sample}"
    motor_id, screw_id = f"{candidate.motor.name}.sample-{sample}", f"{candidate.screw.name}.sample-{sample}"
    nominal_motor, nominal_screw = f"{candidate.motor.name}.nominal", f"{candidate.screw.name}.nominal"
    catalog = (f"# finalist {finalist.rank} ({finalist.candidate}), sample {sample} of pupu3 size --samples:"
               " the sampled plant's parts and the catalog's (the controller's)\n"
               + part_table("motors", motor_id, plant.motor) + part_table("screws", screw_id, plant.screw)
               + part_table("motors", nominal_motor, candidate.motor)
               + part_table("screws", nominal_screw, candidate.screw))
    if candidate.amplifier is not None:
        catalog += part_table("amplifiers", candidate.amplifier.name, candidate.amplifier)
    files = {f"{stem}-catalog.toml": catalog, f"{stem}-robot.toml": robot_toml(robot)}
    paths = {name: f"{folder}/{name}" for name in files}
    gear, believed = plant.gear, candidate.gear
    command = ["pupu3", "cosim", *odds.motion_arguments, "--params", paths[f"{stem}-robot.toml"],
               "--controller-params", f"{folder}/robot-nominal.toml", "--catalog", paths[f"{stem}-catalog.toml"],
               "--motor", motor_id, "--screw", screw_id, "--gear", repr(gear.ratio),
               "--gear-efficiency", repr(gear.efficiency), "--gear-inertia", repr(gear.inertia),
               "--controller-motor", nominal_motor, "--controller-screw", nominal_screw,
               "--controller-gear-efficiency", repr(believed.efficiency),
               "--controller-gear-inertia", repr(believed.inertia), "--dt", repr(odds.dt)]
    if candidate.amplifier is not None:
        command += ["--amplifier", candidate.amplifier.name]
    if odds.crossover_hz is not None:
        command += ["--crossover-hz", repr(odds.crossover_hz)]
    command += ["--phase-margin", repr(odds.phase_margin_deg), "--out", f"rerun-{stem}"]
    return files, Rerun(sample, tuple(paths.values()), tuple(command))



def with_reruns(odds: Odds, folder: str) -> tuple[Odds, dict[str, str]]:
    """``odds`` with each finalist's :class:`Rerun` of its worst sampled cases (the worst over
    every check, then each check's, once each; a case that could not be built has none), and the
    files they need (name in ``folder`` -> text), the nominal robot's among them."""
    files = {"robot-nominal.toml": robot_toml(odds.params)}
    finalists = []
    for finalist in odds.finalists:
        samples = dict.fromkeys([finalist.worst_sample, *(c.worst_case.sample for c in finalist.checks)])
        reruns = []
        for sample in samples:
            if finalist.failures[sample] and finalist.sampled[sample][0] is finalist.nominal:
                continue  # its parts could not be built: nothing to rerun
            written, rerun = rerun_files(odds, finalist, sample, folder)
            files.update(written)
            reruns.append(rerun)
        finalists.append(dataclasses.replace(finalist, reruns=tuple(reruns)))
    return dataclasses.replace(odds, finalists=tuple(finalists)), files
