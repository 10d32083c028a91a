"""Sizing studies over a grid, on Dask: resumable, one Parquet part per finished case.

A sweep is the product of its axes (SWEEP.toml, section ``[sweep]``)::

    motors = ["RE30-48V", "RE40-48V"]       # catalog ids (default: every motor)
    screws = ["R12-05", "R16-10"]           # catalog ids (default: every screw)
    gears = [1.0]                           # motor turns per screw turn (plain gears, no limits)
    gearheads = ["GP32C-166936"]            # catalog gearheads, their limits checked (default none)
    amplifiers = ["ESCON-50-5"]             # catalog amplifiers, their limits checked (default none)
    payloads = [0.0, 2.0, 4.0]              # kg added to the platform
    durations = [6.0, 7.0]                  # s, every motion run faster or slower (default: its own)
    trajectories = ["vertical-cycle"]       # duty cycles (built-in or .toml), one-way examples or .csv
                                            # motions, each time-scaled to each duration
    dt = 0.002                              # s, co-simulation step
    cosimulate = true                       # confirm by co-simulation (false: screening only)
    backend = "ensemble"                    # cases of one motion stepped together (pupu3.cosim.ensemble),
                                            # or each alone "python" (no FMI) or through the "fmu"s
    dwell = 0.0                             # s at the end pose between repetitions of a one-way motion
    params = "robot.toml"                   # optional robot parameters (relative to SWEEP.toml)

Each case runs the sizing of :mod:`pupu3.sizing`; its row (:class:`CaseResult`: inputs,
pass/fail, worst-leg figures, the checks that failed, or the failure that stopped it) is
written as ``DIR/results/<case>.parquet`` the moment it finishes (atomically): the folder is a
Parquet dataset that grows case by case, so an interrupted sweep, run again, skips the cases
already there and every case ends up exactly once. At the end the whole table is also written
as one file, ``DIR/results.parquet``, and as ``DIR/results.csv`` (:func:`write_tables`). A
failing case is recorded with its failure and the sweep goes on. By default the cases run on an
embedded Dask ``LocalCluster`` with one single-threaded worker process per core
(:mod:`pupu3.cluster`); ``--scheduler ADDRESS`` uses an existing cluster.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import threading
import time
from dataclasses import dataclass, field
from itertools import product
from pathlib import Path

from motor_models import Gear
from motor_models.screw import MAX_GEAR_RATIO, MIN_GEAR_RATIO
from pupu3_model import CYCLES, EXAMPLES, ParameterError, Pupu3Error, RobotParameters
from pupu3_model.parameters import PLAUSIBLE
from pupu3_model.trajectories import MAX_SAMPLES, PAPER_DURATION

from .io import check_names

MAX_DURATION = 3600.0
"""[s] the longest motion or dwell a sweep takes."""
MAX_DT = 0.1
"""[s] the longest co-simulation step a sweep takes (the drives' dynamics are milliseconds)."""
BACKENDS = ("ensemble", "python", "fmu")
"""How a sweep co-simulates: the cases that share a motion as one ensemble (the native models
over many cases, :mod:`pupu3.cosim.ensemble`; each case as its own run would give), or each case
alone in Python or through the FMUs."""
ENSEMBLE_CHUNK = 64
"""The most cases of one motion a Dask task co-simulates together: enough for the ensemble's
speed, few enough that the cluster's workers share the sweep and its rows appear as it goes."""


@dataclass(frozen=True)
class Case:
    """One case of a sweep's grid: a candidate on a motion; ``case`` is its stable id."""

    case: str
    motor: str
    screw: str
    gear: Gear
    payload: float
    duration: float
    trajectory: str
    gearhead: str = ""  # a catalog gearhead (then ``gear`` is its ratio, efficiency, inertia), or none
    amplifier: str = ""  # a catalog amplifier, or none


@dataclass(frozen=True)
class CaseResult:
    """A finished case: its inputs, pass/fail, the worst leg's figures (None where it did not get
    that far), the checks that failed and the failure that stopped it (empty: none)."""

    inputs: Case
    passed: bool = False
    screening_passed: bool = False
    failed_checks: str = ""
    failure: str = ""
    rms_torque: float | None = None
    peak_torque: float | None = None
    peak_voltage: float | None = None
    peak_speed: float | None = None
    temperature_winding_peak: float | None = None
    max_tracking_error_settled: float | None = None
    wall_time: float = 0.0

    def row(self) -> dict:
        """The flat row of the results table: the case's inputs, ``gear`` spread into
        ``gear.ratio`` etc., then the outcome."""
        out = {}
        for source in (self.inputs, self):
            for item in dataclasses.fields(source):
                value = getattr(source, item.name)
                if isinstance(value, Gear):
                    out.update({f"gear.{name}": getattr(value, name) for name in ("ratio", "efficiency", "inertia")})
                elif item.name != "inputs":
                    out[item.name] = value
        return out


RESULT_FIELDS: tuple[str, ...] = tuple(CaseResult(Case("", "", "", Gear(), 0.0, 0.0, "")).row())
"""Columns of the results table, in order (each a name of the quantity table)."""
check_names(RESULT_FIELDS, "sweep results")


def _number(value: object) -> bool:
    """A finite number as TOML gives it (not a bool, not an integer no float holds)."""
    from pupu3_model.files import finite_number

    return finite_number(value) is not None


def _text(value: object) -> bool:
    return isinstance(value, str) and bool(value.strip())


_SWEEP_KEYS = {  # key: (a list or one value, the test of a value, what a good value is)
    "motors": ("list", _text, "a catalog id (a string)"),
    "screws": ("list", _text, "a catalog id (a string)"),
    "gearheads": ("list", _text, "a catalog id (a string)"),
    "amplifiers": ("list", _text, "a catalog id (a string)"),
    "gears": ("list", lambda v: _number(v) and MIN_GEAR_RATIO <= v <= MAX_GEAR_RATIO,
              f"a gear ratio in [{MIN_GEAR_RATIO:g}, {MAX_GEAR_RATIO:g}]"),
    "payloads": ("list", lambda v: _number(v) and 0.0 <= v <= PLAUSIBLE["mass"],
                 f"a payload in [0, {PLAUSIBLE['mass']:g}] kg"),
    "durations": ("list", lambda v: _number(v) and 0.0 < v <= MAX_DURATION, f"a duration in (0, {MAX_DURATION:g}] s"),
    "trajectories": ("list", _text, "a cycle or example name, or a cycle (.toml) or motion (.csv) path"),
    "dt": ("value", lambda v: _number(v) and 0.0 < v <= MAX_DT, f"a step in (0, {MAX_DT:g}] s"),
    "cosimulate": ("value", lambda v: isinstance(v, bool), "true or false"),
    "backend": ("value", lambda v: v in BACKENDS, '"ensemble", "python" or "fmu"'),
    "dwell": ("value", lambda v: _number(v) and 0.0 <= v <= MAX_DURATION, f"a dwell in [0, {MAX_DURATION:g}] s"),
    "params": ("value", _text, "a path (a string)"),
    "catalog": ("value", _text, "a path (a string)"),
}


@dataclass(frozen=True)
class SweepConfig:
    """The grid and the settings of a sweep (see the module docstring)."""

    motors: tuple[str, ...]
    screws: tuple[str, ...]
    gears: tuple[float, ...] = (1.0,)
    gearheads: tuple[str, ...] = ()
    amplifiers: tuple[str, ...] = ()
    payloads: tuple[float, ...] = (0.0,)
    durations: tuple[float, ...] = ()  # empty: each motion at its own duration (3 s for the examples)
    trajectories: tuple[str, ...] = CYCLES
    dt: float = 2e-3
    cosimulate: bool = True
    backend: str = "ensemble"
    dwell: float = 0.0
    params: dict = field(default_factory=dict)
    catalog: str | None = None  # a user's catalog file (resolved), on top of the built-in one

    @classmethod
    def from_toml(cls, path: str | Path, catalog: str | Path | None = None) -> SweepConfig:
        """Read ``[sweep]`` of a TOML file, as strictly as the robot's: types, ranges, unknown
        keys, empty or repeated axis values; every problem at once in one ParameterError.

        ``catalog`` (a user's catalog file) overrides the file's own ``catalog`` key.
        """
        from motor_models import load_catalog
        from pupu3_model.files import load_toml, shown

        path = Path(path)
        data = load_toml(path, "sweep file", ParameterError)
        sweep = data.get("sweep")
        if not isinstance(sweep, dict):
            raise ParameterError("needs a [sweep] section", source=str(path))
        problems = [f"unknown table [{key}] (a sweep file has [sweep] only)" for key in data if key != "sweep"]
        known = {item.name for item in dataclasses.fields(cls)}
        problems += [f"unknown key {k!r} in [sweep] (known: {', '.join(sorted(known))})"
                     for k in sorted(set(sweep) - known)]
        values = {key: value for key, value in sweep.items() if key in known}
        for key, (kind, test, wanted) in _SWEEP_KEYS.items():
            if key not in values:
                continue
            value = values[key]
            items = value if kind == "list" else [value]
            if kind == "list" and not isinstance(value, list):
                problems.append(f"{key} must be a list of {wanted}, got {value!r}")
                values.pop(key)
                continue
            bad = [item for item in items if not test(item)]
            if bad:
                listed = ", ".join(map(shown, bad))
                problems.append(f"{key}: {listed} {'is' if len(bad) == 1 else 'are'} not {wanted}" if kind == "list"
                                else f"{key} = {shown(value)} is not {wanted}")
                values.pop(key)  # checked no further; the other keys still are, so all problems show at once
        if catalog is not None:
            values["catalog"] = str(Path(catalog).resolve())
        elif "catalog" in values:
            values["catalog"] = str((path.parent / values["catalog"]).resolve())
        known_catalog = load_catalog(values.get("catalog"))
        values.setdefault("motors", known_catalog.motor_ids())
        values.setdefault("screws", known_catalog.screw_ids())
        if "params" in values:
            robot = RobotParameters.from_toml(path.parent / values["params"])
            values["params"] = {name: getattr(robot, name) for name in robot.__dataclass_fields__}
        values["trajectories"] = [item if item in EXAMPLES + CYCLES else str((path.parent / item).resolve())
                                  for item in values.get("trajectories", list(CYCLES))]
        for name in ("motors", "screws", "gearheads", "amplifiers", "gears", "payloads", "durations", "trajectories"):
            if name in values:
                values[name] = tuple(float(v) if name in ("gears", "payloads", "durations") else v
                                     for v in values[name])
        for name in ("dt", "dwell"):
            if name in values:
                values[name] = float(values[name])
        config = cls(**values)
        try:
            config.validate(source=str(path))
        except ParameterError as exc:
            problems += exc.problems
        if problems:
            raise ParameterError(problems, source=str(path))
        return config

    def validate(self, source: str | None = None) -> None:
        from motor_models import load_catalog

        catalog = load_catalog(self.catalog)
        problems = [f"unknown motor {m!r}" for m in self.motors if m not in catalog.motor_ids()]
        problems += [f"unknown screw {s!r}" for s in self.screws if s not in catalog.screw_ids()]
        problems += [f"unknown gearhead {g!r}" for g in self.gearheads if g not in catalog.gearhead_ids()]
        problems += [f"unknown amplifier {a!r}" for a in self.amplifiers if a not in catalog.amplifier_ids()]
        problems += [f"trajectory {t!r} is neither a cycle ({', '.join(CYCLES)}), an example"
                     f" ({', '.join(EXAMPLES)}), nor an existing .toml cycle or .csv motion file"
                     for t in self.trajectories if t not in EXAMPLES + CYCLES and not Path(t).is_file()]
        if self.dwell > 0:
            problems += [f"dwell = {self.dwell:g} s is for one-way motions, but {Path(t).name} is a closed cycle"
                         " (its rests are its own dwell segments)"
                         for t in self.trajectories if t in CYCLES or t.endswith(".toml")]
        for key in ("gears", "payloads", "durations", "dt", "dwell", "backend", "cosimulate"):
            kind, test, wanted = _SWEEP_KEYS[key]
            items = getattr(self, key) if kind == "list" else [getattr(self, key)]
            problems += [f"{key}: {item!r} is not {wanted}" for item in items if not test(item)]
        for key in ("motors", "screws", "gearheads", "amplifiers", "gears", "payloads", "durations", "trajectories"):
            items = list(getattr(self, key))
            if not items and key not in ("durations", "gearheads", "amplifiers"):  # optional axes
                problems.append(f"{key} is empty: every axis needs at least one value")
            repeated = sorted({repr(item) for item in items if items.count(item) > 1})
            if repeated:
                problems.append(f"{key} repeats {', '.join(repeated)}: each value once")
        if problems:
            raise ParameterError(problems, source=source)
        longest = max(self.durations) if self.durations else max(map(own_duration, self.trajectories))
        if longest / self.dt + 1 > MAX_SAMPLES:
            problems.append(f"dt = {self.dt:g} s over {longest:g} s gives more than {MAX_SAMPLES:.3g}"
                            " steps in one case")
        if problems:
            raise ParameterError(problems, source=source)

    def cases(self) -> list[Case]:
        """Every case of the grid, each with a stable id."""
        out = []
        grid = [(trajectory, duration) for trajectory in self.trajectories
                for duration in (self.durations or (own_duration(trajectory),))]
        from motor_models import load_catalog

        catalog = load_catalog(self.catalog)
        gears = [(Gear(ratio=float(g)), "") for g in self.gears]
        gears += [(catalog.gearhead(g).gear, g) for g in self.gearheads]
        for motor, screw, (gear, gearhead), amplifier, payload, (trajectory, duration) in product(
                self.motors, self.screws, gears, self.amplifiers or ("",), self.payloads, grid):
            inputs = {"motor": motor, "screw": screw, "gear": gear.ratio, "payload": float(payload),
                      "duration": float(duration), "trajectory": trajectory}
            inputs.update({k: v for k, v in (("gearhead", gearhead), ("amplifier", amplifier)) if v})  # ids stay
            settings = {"dt": self.dt, "cosimulate": self.cosimulate, "backend": self.backend, "dwell": self.dwell,
                        "params": self.params}
            if self.catalog is not None:  # the figures, not the file's name, make the case (ids stay without one)
                settings["catalog"] = hashlib.sha1(Path(self.catalog).read_bytes()).hexdigest()
            key = json.dumps({**inputs, **settings}, sort_keys=True, default=str)
            out.append(Case(case=hashlib.sha1(key.encode()).hexdigest()[:16], motor=motor, screw=screw,
                            gear=gear, payload=float(payload), duration=float(duration),
                            trajectory=trajectory, gearhead=gearhead, amplifier=amplifier))
        return out


def own_duration(trajectory: str) -> float:
    """[s] how long a sweep's motion lasts as given: 3 s for an example, a cycle's or a file's own span."""
    from pupu3_model import named_motion

    return PAPER_DURATION if trajectory in EXAMPLES else named_motion(trajectory).trajectory.duration


def run_case(case: Case, config: SweepConfig) -> CaseResult:
    """Size one case; never raises for a case's own failure (the result carries it)."""
    return run_cases([case], config)[0]


def run_cases(cases: list[Case], config: SweepConfig, threads: int = 1) -> list[CaseResult]:
    """Size ``cases``, in order; never raises for a case's own failure (its result carries it).
    With the ``"ensemble"`` backend the cases that share a motion co-simulate as one ensemble
    (``threads``: its kernels'), each case's ``wall_time`` its share of it."""
    from .sizing import size_from_cosimulation

    results: dict[int, CaseResult] = {}
    prepared = {}
    for index, case in enumerate(cases):
        start = time.perf_counter()
        try:
            prepared[index] = (*_prepared(case, config), start)
        except (Pupu3Error, ArithmeticError) as error:  # the case's own problem: record it, go on
            results[index] = _failed(case, error, start)
    if config.cosimulate:
        groups: dict[bytes, list[int]] = {}  # the cases of one motion (the very samples, whatever made them)
        for index, item in prepared.items():
            motion = item[1]
            key = hashlib.sha1(b"".join(a.tobytes() for a in (motion.time, motion.position, motion.velocity,
                                                                motion.acceleration))).digest()
            groups.setdefault(key, []).append(index)
        for members in groups.values():
            runs = _cosimulations([prepared[i] for i in members], config, threads)
            started = time.perf_counter()
            for index, run in zip(members, runs, strict=True):
                params, _, candidate, thresholds, screened, start = prepared[index]
                try:
                    if isinstance(run, Exception):
                        raise run
                    sizing = size_from_cosimulation(candidate, params, run[0].columns, thresholds)
                    results[index] = _result(cases[index], sizing, screened, run[1] + time.perf_counter() - started)
                except (Pupu3Error, ArithmeticError) as error:
                    results[index] = _failed(cases[index], error, start)
                started = time.perf_counter()
    else:
        for index, (_, _, _, _, screened, start) in prepared.items():
            try:
                results[index] = _result(cases[index], screened, screened, time.perf_counter() - start)
            except ArithmeticError as error:
                results[index] = _failed(cases[index], error, start)
    return [results[index] for index in range(len(cases))]


def _prepared(case: Case, config: SweepConfig) -> tuple:
    """(the robot, the motion on the grid, the candidate, its thresholds, its screening) of a case."""
    from motor_models import load_catalog
    from pupu3_model import inverse_dynamics, named_motion

    from .cosim import on_grid
    from .sizing import Candidate, Thresholds, screen

    base = RobotParameters(**config.params) if config.params else RobotParameters()
    params = base.replace(mp=base.mp + case.payload)
    duty = named_motion(case.trajectory, params, dt=config.dt, dwell=config.dwell, duration=case.duration)
    motion = on_grid(duty.trajectory, config.dt)
    catalog = load_catalog(config.catalog)
    candidate = Candidate(catalog.motor(case.motor), catalog.screw(case.screw), case.gear,
                          gearhead=catalog.gearhead(case.gearhead) if case.gearhead else None,
                          amplifier=catalog.amplifier(case.amplifier) if case.amplifier else None)
    thresholds = Thresholds(dwell=duty.dwell, repeat=duty.repeat)
    return params, motion, candidate, thresholds, screen(candidate, params, inverse_dynamics(params, motion),
                                                         thresholds)


def _cosimulations(items: list[tuple], config: SweepConfig, threads: int) -> list:
    """Each prepared case's (co-simulation, wall time) or its error: as one ensemble, or one by one."""
    from motor_models.control_design import DesignError

    from .cosim import CosimConfig, run_cosimulation
    from .cosim.ensemble import EnsembleCase, run_ensemble

    def setup(candidate):
        return CosimConfig(motor=candidate.motor, screw=candidate.screw, gear=candidate.gear, dt=config.dt,
                           amplifier=candidate.amplifier)

    if config.backend == "ensemble":
        start = time.perf_counter()
        runs = list(run_ensemble([EnsembleCase(params, setup(candidate)) for params, _, candidate, *_ in items],
                                 items[0][1], threads=threads))
        share = (time.perf_counter() - start) / len(items)
        return [run if isinstance(run, Exception) else (run, share) for run in runs]
    out = []
    for params, motion, candidate, *_ in items:
        start = time.perf_counter()
        try:
            out.append((run_cosimulation(params, motion, setup(candidate), backend=config.backend, progress=False),
                        time.perf_counter() - start))
        except (Pupu3Error, DesignError) as error:
            out.append(error)
    return out


def _result(case: Case, sizing, screened, wall_time: float) -> CaseResult:
    worst = sizing.worst
    figures = {"rms_torque": worst.rms_torque, "peak_torque": worst.peak_torque,
               "peak_voltage": worst.peak_voltage, "peak_speed": worst.peak_speed,
               "temperature_winding_peak": worst.temperature_winding_peak,
               "max_tracking_error_settled": worst.max_tracking_error_settled}
    odd = [name for name, value in figures.items() if value is not None and not math.isfinite(value)]
    if odd:  # never expected; a NaN row would pass for a result
        raise ArithmeticError(f"{', '.join(odd)} not finite")
    return CaseResult(case, passed=sizing.passed, screening_passed=screened.passed,
                      failed_checks="; ".join(c.check for c in sizing.failed), wall_time=wall_time, **figures)


def _failed(case: Case, error: Exception, start: float) -> CaseResult:
    return CaseResult(case, failure=f"{type(error).__name__}: {error}", wall_time=time.perf_counter() - start)


# ---------------------------------------------------------------------- results on disk
def results_dir(out_dir: str | Path) -> Path:
    return Path(out_dir) / "results"


def write_row(out_dir: str | Path, result: CaseResult) -> Path:
    """One case's row as ``results/<case>.parquet``, written to a temporary name then renamed."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    folder = results_dir(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    row = result.row()
    table = pa.table({name: [row[name]] for name in RESULT_FIELDS}, schema=_schema())
    final = folder / f"{result.inputs.case}.parquet"
    partial = folder / f".{result.inputs.case}.{os.getpid()}.part"
    try:
        pq.write_table(table, partial)
        os.replace(partial, final)
    except OSError as exc:  # pyarrow's (a full disk) names no file: the user's folder is the one
        partial.unlink(missing_ok=True)
        if exc.filename is not None:
            raise
        raise OSError(exc.errno, exc.strerror or str(exc), str(final)) from None
    except BaseException:  # a Ctrl-C lands in this process, here too: no part file stays behind
        partial.unlink(missing_ok=True)
        raise
    return final


def _schema():
    import pyarrow as pa

    types = {"case": pa.string(), "motor": pa.string(), "screw": pa.string(), "trajectory": pa.string(),
             "gearhead": pa.string(), "amplifier": pa.string(),
             "failed_checks": pa.string(), "failure": pa.string(), "passed": pa.bool_(), "screening_passed": pa.bool_()}
    return pa.schema([(name, types.get(name, pa.float64())) for name in RESULT_FIELDS])


UNREADABLE_DIR = "unreadable"
"""Where a sweep sets aside the part files of DIR/results it cannot read as a row (DIR/unreadable)."""


def read_results(out_dir: str | Path) -> list[dict]:
    """Every finished case's row (any order), by column name.

    A part file that is not one row of this table under its own case's name (empty, garbage, of
    another schema, cut short by a full disk) is set aside into DIR/unreadable/ with a warning:
    its case counts as not run, so the sweep runs it again and the report shows the others.
    """
    import warnings

    import pyarrow.parquet as pq

    folder = results_dir(out_dir)
    if not folder.exists():
        return []
    rows = []
    for path in sorted(folder.glob("*.parquet")):
        try:
            found = pq.read_table(path, schema=_schema()).to_pylist()
            problem = None if len(found) == 1 and found[0]["case"] == path.stem else (
                f"{len(found)} rows" if len(found) != 1 else f"the row of case {found[0]['case']!r}")
        except Exception as exc:  # pyarrow's errors for a file that is not Parquet, or not this table's
            problem = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else 'unreadable'}"
        if problem is None:
            rows.extend(found)
            continue
        aside = Path(out_dir) / UNREADABLE_DIR / path.name
        aside.parent.mkdir(exist_ok=True)
        os.replace(path, aside)
        warnings.warn(f"{path} is not a result row of this sweep ({problem}): set aside as {aside}; its case runs"
                      " again", stacklevel=2)
    return rows


def run_sweep(config: SweepConfig, out_dir: str | Path, scheduler: str | None = None, serial: bool = False,
              workers: int | None = None, progress: bool | None = None, verbose: bool = False) -> list[dict]:
    """Run every case not yet in ``out_dir``; returns all rows (old and new).

    ``serial`` runs in this process; otherwise on Dask: the cluster at ``scheduler``, or an
    embedded LocalCluster of ``workers`` single-threaded processes (default: the cores). Dask's
    log lines stay off stderr unless ``verbose`` (:mod:`pupu3.cluster`).
    """
    import sys

    out_dir = Path(out_dir)  # made by the first row written: a sweep that fails to start leaves nothing
    done = {row["case"] for row in read_results(out_dir)}
    pending = [case for case in config.cases() if case.case not in done]
    wanted = sys.stderr.isatty() if progress is None else progress
    bar = None
    if wanted:
        from tqdm import tqdm

        bar = tqdm(total=len(pending), unit="case", desc="sweep")
    try:
        if serial:
            for chunk in _chunks(pending, config):
                for result in run_cases(chunk, config):
                    write_row(out_dir, result)
                    if bar is not None:
                        bar.update()
        elif pending:
            _run_on_dask(config, out_dir, pending, scheduler, workers, bar, verbose)
    finally:
        if bar is not None:
            bar.close()
    rows = read_results(out_dir)
    write_tables(out_dir, rows)
    return rows


def _chunks(cases: list[Case], config: SweepConfig) -> list[list[Case]]:
    """The cases as tasks: with the ensemble, those of one motion together, at most
    :data:`ENSEMBLE_CHUNK` each; else one case each."""
    if config.backend != "ensemble" or not config.cosimulate:
        return [[case] for case in cases]
    groups: dict[tuple, list[Case]] = {}
    for case in cases:
        groups.setdefault((case.trajectory, case.duration), []).append(case)
    return [group[k:k + ENSEMBLE_CHUNK] for group in groups.values() for k in range(0, len(group), ENSEMBLE_CHUNK)]


TABLE_FILES = ("results.parquet", "results.csv")
"""The whole table as one file each, in a sweep's folder: the same rows and columns."""


@dataclass(frozen=True)
class SweepSummary:
    """``DIR/summary.json`` of a sweep: what produced it (``inputs``, :mod:`pupu3.record`), its
    settings (``sweep``: the [sweep] keys as read, paths resolved; the robot is under
    ``inputs.robot_plant``) and how many cases it has, finished, passed every check and stopped
    by an error."""

    inputs: object
    sweep: dict
    cases_total: int
    cases_finished: int
    cases_passed: int
    cases_failed: int

    @classmethod
    def of(cls, config: SweepConfig, rows: list[dict], inputs: object) -> SweepSummary:
        settings = {f.name: getattr(config, f.name) for f in dataclasses.fields(config) if f.name != "params"}
        return cls(inputs=inputs, sweep=settings, cases_total=len(config.cases()), cases_finished=len(rows),
                   cases_passed=sum(bool(r["passed"]) for r in rows), cases_failed=sum(1 for r in rows if r["failure"]))


def write_tables(out_dir: str | Path, rows: list[dict]) -> tuple[Path, ...]:
    """All rows, sorted by case id, as ``DIR/results.parquet`` and ``DIR/results.csv`` (each to a
    temporary name in DIR, then renamed): written together from the same rows, so they agree.

    The CSV has the Parquet's columns in its order, its header the names only (their units are
    those of docs/sweeps.md); a value is written as Python's ``str`` gives it, as in the other
    CSV files of pupu3: a float as the shortest text that reads back to the same float, a
    boolean as ``True`` or ``False``, a figure not computed (None) as an empty field, and text
    quoted where it holds a comma, a quote or a line break.
    """
    import csv

    import pyarrow as pa
    import pyarrow.parquet as pq

    from .io import all_or_nothing, atomic_open, atomic_path, write_units

    out_dir = Path(out_dir)
    ordered = sorted(rows, key=lambda r: r["case"])
    table = pa.table({name: [r[name] for r in ordered] for name in RESULT_FIELDS}, schema=_schema())
    parquet, text = (out_dir / name for name in TABLE_FILES)
    with all_or_nothing():  # both renamed at the end, or neither: never a new Parquet beside an old CSV
        write_units(out_dir, RESULT_FIELDS)
        with atomic_path(parquet) as temporary:
            pq.write_table(table, temporary)
        with atomic_open(text) as handle:
            writer = csv.writer(handle, lineterminator="\n")
            writer.writerow(RESULT_FIELDS)
            # the Parquet's own values (after its types), so the two files hold the same numbers
            writer.writerows([row[name] for name in RESULT_FIELDS] for row in table.to_pylist())
    return parquet, text


CONNECT_TIMEOUT = 20.0
"""[s] the longest wait for a Dask scheduler to answer (``--scheduler``)."""


def _connect(scheduler: str):
    """A Client of the scheduler at ``scheduler``, or ParameterError within :data:`CONNECT_TIMEOUT`.

    distributed's own connect timeout does not bound the wait when something that is not a Dask
    scheduler accepts the connection and stays silent; the attempt runs in a daemon thread, so a
    hung attempt is abandoned rather than waited for.
    """
    from dask.distributed import Client

    outcome: list = []

    def attempt() -> None:
        try:
            outcome.append(Client(scheduler, timeout=f"{CONNECT_TIMEOUT / 2:g}s"))
        except Exception as exc:  # an address distributed cannot parse or reach: the user's to fix
            outcome.append(exc)

    thread = threading.Thread(target=attempt, name="pupu3-dask-connect", daemon=True)
    thread.start()
    thread.join(CONNECT_TIMEOUT)
    if not outcome:
        raise ParameterError(f"no Dask scheduler answered at {scheduler} within {CONNECT_TIMEOUT:g} s"
                             " (is it a Dask scheduler's address?)")
    if isinstance(outcome[0], Exception):
        raise ParameterError(f"cannot reach the Dask scheduler at {scheduler}: {outcome[0]}")
    return outcome[0]


def _run_on_dask(config, out_dir, pending, scheduler, workers, bar, verbose) -> None:
    from dask.distributed import as_completed

    from .cluster import dask_logging, local_client

    with dask_logging(verbose) as level, contextlib.ExitStack() as stack:
        if scheduler:
            client = _connect(scheduler)
            stack.callback(client.close)
        else:
            client = stack.enter_context(local_client(workers or os.cpu_count() or 1, level))
        # each task an ensemble of cases of one motion, on its single-threaded worker
        futures = [client.submit(run_cases, chunk, config, 1, key=f"pupu3-cases-{chunk[0].case}-{len(chunk)}",
                                 pure=False) for chunk in _chunks(pending, config)]
        for future in as_completed(futures):
            for result in future.result():
                write_row(out_dir, result)  # the rows are on disk as soon as their task is done
                if bar is not None:
                    bar.update()
