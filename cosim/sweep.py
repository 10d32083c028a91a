"""Sizing studies over a grid, on Dask: resumable, one Parquet part per finished case.

A sweep is the product of its axes (SWEEP.toml, section ``[sweep]``)::

    motors = ["RE30-48V", "RE40-48V"]       # catalog ids (default: every motor)
    screws = ["R12-05", "R16-10"]           # catalog ids (default: every screw)
    gears = [1.0]                           # motor turns per screw turn
    payloads = [0.0, 2.0, 4.0]              # kg added to the platform
    durations = [2.0, 3.0]                  # s, the trajectory run faster or slower
    trajectories = ["vertical"]             # example names, or CSV files (their own duration)
    dt = 0.002                              # s, co-simulation step
    cosimulate = true                       # confirm by co-simulation (false: screening only)
    backend = "python"                      # co-simulation through "fmu" or in "python"
    dwell = 0.0                             # s at the end pose between repeated cycles
    params = "robot.toml"                   # optional robot parameters (relative to SWEEP.toml)

Each case runs the sizing of :mod:`cosim.sizing`; its row (inputs, pass/fail, worst-leg figures,
the checks that failed, or the error that stopped it) is written as ``DIR/results/<case>.parquet``
the moment it finishes (atomically): the folder is a Parquet dataset that grows case by case, so
an interrupted sweep, run again, skips the cases already there and every case ends up exactly
once. At the end the whole table is also written as one file, ``DIR/results.parquet``. A
failing case is recorded with its error and the sweep goes on. By default the cases run on an
embedded Dask ``LocalCluster`` with one single-threaded worker process per core;
``--scheduler ADDRESS`` uses an existing cluster.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
import tomllib
from dataclasses import dataclass, field
from itertools import product
from pathlib import Path

from pupu3_model import EXAMPLES, ParameterError, Pupu3Error, RobotParameters

RESULT_FIELDS = ("case", "motor", "screw", "gear", "payload", "duration", "trajectory", "passed", "screening_passed",
                 "failed_checks", "error", "rms_torque", "peak_torque", "peak_voltage", "peak_speed",
                 "winding_temperature", "max_tracking_error", "motor_nominal_torque", "seconds")


@dataclass(frozen=True)
class SweepConfig:
    """The grid and the settings of a sweep (see the module docstring)."""

    motors: tuple[str, ...]
    screws: tuple[str, ...]
    gears: tuple[float, ...] = (1.0,)
    payloads: tuple[float, ...] = (0.0,)
    durations: tuple[float, ...] = (3.0,)
    trajectories: tuple[str, ...] = ("vertical",)
    dt: float = 2e-3
    cosimulate: bool = True
    backend: str = "python"
    dwell: float = 0.0
    params: dict = field(default_factory=dict)

    @classmethod
    def from_toml(cls, path: str | Path) -> SweepConfig:
        """Read ``[sweep]`` of a TOML file; unknown keys and bad values raise ParameterError."""
        from motor_models import motor_ids, screw_ids

        path = Path(path)
        try:
            data = tomllib.loads(path.read_text())
        except FileNotFoundError:
            raise ParameterError(f"sweep file {path} does not exist") from None
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"not valid TOML: {exc}", source=str(path)) from None
        sweep = data.get("sweep")
        if not isinstance(sweep, dict):
            raise ParameterError("needs a [sweep] section", source=str(path))
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(sweep) - known)
        if unknown:
            raise ParameterError([f"unknown key {k!r} in [sweep] (known: {', '.join(sorted(known))})" for k in unknown],
                                 source=str(path))
        values = dict(sweep)
        values.setdefault("motors", motor_ids())
        values.setdefault("screws", screw_ids())
        if "params" in values:
            robot = RobotParameters.from_toml(path.parent / values["params"])
            values["params"] = {name: getattr(robot, name) for name in robot.__dataclass_fields__}
        trajectories = []
        for item in values.get("trajectories", ["vertical"]):
            trajectories.append(item if item in EXAMPLES else str((path.parent / item).resolve()))
        values["trajectories"] = trajectories
        for name in ("motors", "screws", "gears", "payloads", "durations", "trajectories"):
            if name in values:
                values[name] = tuple(values[name])
        config = cls(**values)
        config.validate(source=str(path))
        return config

    def validate(self, source: str | None = None) -> None:
        from motor_models import motor_ids, screw_ids

        problems = [f"unknown motor {m!r}" for m in self.motors if m not in motor_ids()]
        problems += [f"unknown screw {s!r}" for s in self.screws if s not in screw_ids()]
        problems += [f"gear ratio must be positive, got {g!r}" for g in self.gears if not g > 0]
        problems += [f"payload must be >= 0 kg, got {p!r}" for p in self.payloads if not p >= 0]
        problems += [f"duration must be positive, got {d!r}" for d in self.durations if not d > 0]
        if self.backend not in ("python", "fmu"):
            problems.append(f"backend must be 'python' or 'fmu', got {self.backend!r}")
        if not self.dt > 0:
            problems.append(f"dt must be positive, got {self.dt!r}")
        if problems:
            raise ParameterError(problems, source=source)

    def cases(self) -> list[dict]:
        """Every case of the grid, each a dict with a stable id."""
        out = []
        for motor, screw, gear, payload, duration, trajectory in product(
                self.motors, self.screws, self.gears, self.payloads, self.durations, self.trajectories):
            case = {"motor": motor, "screw": screw, "gear": float(gear), "payload": float(payload),
                    "duration": float(duration), "trajectory": trajectory}
            settings = {"dt": self.dt, "cosimulate": self.cosimulate, "backend": self.backend, "dwell": self.dwell,
                        "params": self.params}
            key = json.dumps({**case, **settings}, sort_keys=True, default=str)
            case["case"] = hashlib.sha1(key.encode()).hexdigest()[:16]
            out.append(case)
        return out


def run_case(case: dict, config: SweepConfig) -> dict:
    """Size one case; never raises for a case's own failure (the row carries the error)."""
    from motor_models import Gear, load_motor, load_screw
    from pupu3_model import example, inverse_dynamics, read_csv

    from .master import CosimConfig, on_grid, run_cosimulation
    from .sizing import Candidate, Thresholds, screen, size_from_cosimulation

    start = time.perf_counter()
    row = {name: None for name in RESULT_FIELDS}
    row.update({k: case[k] for k in ("case", "motor", "screw", "gear", "payload", "duration", "trajectory")})
    row.update(passed=False, screening_passed=False, failed_checks="", error="")
    try:
        base = RobotParameters(**config.params) if config.params else RobotParameters()
        params = base.replace(mp=base.mp + case["payload"])
        if case["trajectory"] in EXAMPLES:
            motion = example(case["trajectory"], params, dt=config.dt, duration=case["duration"])
        else:
            motion = read_csv(case["trajectory"])
        motion = on_grid(motion, config.dt)
        motor = load_motor(case["motor"])
        candidate = Candidate(motor, load_screw(case["screw"]), Gear(ratio=case["gear"]))
        thresholds = Thresholds(dwell=config.dwell)
        screened = screen(candidate, params, inverse_dynamics(params, motion), thresholds)
        row["screening_passed"] = screened.passed
        sizing = screened
        if config.cosimulate:
            result = run_cosimulation(params, motion, CosimConfig(motor=motor, screw=candidate.screw,
                                                                  gear=candidate.gear, dt=config.dt),
                                      backend=config.backend, progress=False)
            sizing = size_from_cosimulation(candidate, params, result.columns, thresholds)
        worst = sizing.legs["worst"]
        row.update(passed=sizing.passed, failed_checks="; ".join(c.name for c in sizing.failed),
                   rms_torque=worst["rms_torque"], peak_torque=worst["peak_torque"],
                   peak_voltage=worst["peak_voltage"], peak_speed=worst["peak_speed"],
                   winding_temperature=worst["winding_temperature"], max_tracking_error=worst.get("tracking_error"),
                   motor_nominal_torque=motor.nominal_torque)
    except (Pupu3Error, ArithmeticError) as error:  # the case's own problem: record it, go on
        row["error"] = f"{type(error).__name__}: {error}"
    row["seconds"] = time.perf_counter() - start
    return row


# ---------------------------------------------------------------------- results on disk
def results_dir(out_dir: str | Path) -> Path:
    return Path(out_dir) / "results"


def write_row(out_dir: str | Path, row: dict) -> Path:
    """One case's row as ``results/<case>.parquet``, written to a temporary name then renamed."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    folder = results_dir(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    table = pa.table({name: [row[name]] for name in RESULT_FIELDS}, schema=_schema())
    final = folder / f"{row['case']}.parquet"
    partial = folder / f".{row['case']}.{os.getpid()}.part"
    pq.write_table(table, partial)
    os.replace(partial, final)
    return final


def _schema():
    import pyarrow as pa

    types = {"case": pa.string(), "motor": pa.string(), "screw": pa.string(), "trajectory": pa.string(),
             "failed_checks": pa.string(), "error": pa.string(), "passed": pa.bool_(), "screening_passed": pa.bool_()}
    return pa.schema([(name, types.get(name, pa.float64())) for name in RESULT_FIELDS])


def read_results(out_dir: str | Path) -> list[dict]:
    """Every finished case's row (any order)."""
    import pyarrow.parquet as pq

    folder = results_dir(out_dir)
    if not folder.exists():
        return []
    rows = []
    for path in sorted(folder.glob("*.parquet")):
        rows.extend(pq.read_table(path, schema=_schema()).to_pylist())
    return rows


def run_sweep(config: SweepConfig, out_dir: str | Path, scheduler: str | None = None, serial: bool = False,
              workers: int | None = None, progress: bool | None = None) -> list[dict]:
    """Run every case not yet in ``out_dir``; returns all rows (old and new).

    ``serial`` runs in this process; otherwise on Dask: the cluster at ``scheduler``, or an
    embedded LocalCluster of ``workers`` single-threaded processes (default: the cores).
    """
    import sys

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    done = {row["case"] for row in read_results(out_dir)}
    pending = [case for case in config.cases() if case["case"] not in done]
    wanted = sys.stderr.isatty() if progress is None else progress
    bar = None
    if wanted:
        from tqdm import tqdm

        bar = tqdm(total=len(pending), unit="case", desc="sweep")
    try:
        if serial:
            for case in pending:
                write_row(out_dir, run_case(case, config))
                if bar is not None:
                    bar.update()
        elif pending:
            _run_on_dask(config, out_dir, pending, scheduler, workers, bar)
    finally:
        if bar is not None:
            bar.close()
    rows = read_results(out_dir)
    write_table(out_dir / "results.parquet", rows)
    return rows


def write_table(path: Path, rows: list[dict]) -> None:
    """All rows as one Parquet file (atomically), sorted by case id."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from .io import atomic_path

    ordered = sorted(rows, key=lambda r: r["case"])
    table = pa.table({name: [r[name] for r in ordered] for name in RESULT_FIELDS}, schema=_schema())
    with atomic_path(path) as temporary:
        pq.write_table(table, temporary)


def _run_on_dask(config, out_dir, pending, scheduler, workers, bar) -> None:
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout="15s")
        except (OSError, TimeoutError) as exc:
            raise ParameterError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    else:
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        futures = [client.submit(run_case, case, config, key=f"pupu3-case-{case['case']}", pure=False)
                   for case in pending]
        for future in as_completed(futures):
            write_row(out_dir, future.result())  # the row is on disk as soon as its case is done
            if bar is not None:
                bar.update()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# ---------------------------------------------------------------------- the report
def render_sweep_report(out_dir: str | Path) -> Path:
    """``DIR/sweep_report.html``: feasible regions (smallest passing motor against payload and
    duration, per trajectory), and the table of every case."""
    import html

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from motor_models import load_motor

    from .io import atomic_open
    from .selection import _png

    rows = read_results(out_dir)
    if not rows:
        raise ParameterError(f"no results in {results_dir(out_dir)}: run the sweep first")
    sections = []
    for trajectory in sorted({r["trajectory"] for r in rows}):
        subset = [r for r in rows if r["trajectory"] == trajectory]
        payloads = sorted({r["payload"] for r in subset})
        durations = sorted({r["duration"] for r in subset})
        motors = sorted({r["motor"] for r in subset}, key=lambda m: (load_motor(m).nominal_torque,
                                                                       load_motor(m).rotor_inertia))
        smallest = np.full((len(durations), len(payloads)), np.nan)
        for i, duration in enumerate(durations):
            for j, payload in enumerate(payloads):
                passing = [motors.index(r["motor"]) for r in subset
                           if r["duration"] == duration and r["payload"] == payload and r["passed"]]
                if passing:
                    smallest[i, j] = min(passing)
        figure, axes = plt.subplots(figsize=(7, 0.6 * len(durations) + 2.5), layout="constrained")
        image = axes.imshow(smallest, origin="lower", aspect="auto", cmap="viridis", vmin=0,
                            vmax=max(len(motors) - 1, 1))
        axes.set_xticks(range(len(payloads)), [f"{p:g}" for p in payloads])
        axes.set_yticks(range(len(durations)), [f"{d:g}" for d in durations])
        axes.set(xlabel="payload added to the platform [kg]", ylabel="trajectory duration [s]",
                 title=f"Smallest motor that passes every check: {Path(trajectory).name} (blank: none)")
        for i in range(len(durations)):
            for j in range(len(payloads)):
                label = motors[int(smallest[i, j])] if not math.isnan(smallest[i, j]) else "none"
                axes.text(j, i, label, ha="center", va="center", fontsize=7, color="white")
        bar = figure.colorbar(image, ax=axes, ticks=range(len(motors)))
        bar.ax.set_yticklabels(motors, fontsize=7)
        sections.append(f"<h2>{html.escape(Path(trajectory).name)}</h2><img alt='feasible region "
                        f"{html.escape(Path(trajectory).name)}' src='{_png(figure)}'>")
    header = [f for f in RESULT_FIELDS if f != "case"]
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_cell(r[f]))}</td>" for f in header) + "</tr>"
                   for r in sorted(rows, key=lambda r: (r["trajectory"], r["duration"], r["payload"], r["motor"],
                                                        r["screw"], r["gear"])))
    page = f"""<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>pupu3 sweep</title>
<style>body{{font-family:sans-serif;max-width:1200px;margin:2em auto}}td,th{{border:1px solid #ccc;padding:2px 5px;
font-size:11px}}table{{border-collapse:collapse}}img{{max-width:100%}}</style></head><body>
<h1>Sizing sweep: {len(rows)} cases</h1>{''.join(sections)}
<h2>Every case</h2><table><tr>{''.join(f'<th>{html.escape(h)}</th>' for h in header)}</tr>{body}</table>
</body></html>
"""
    path = Path(out_dir) / "sweep_report.html"
    with atomic_open(path) as handle:
        handle.write(page)
    return path


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return "" if value is None else str(value)

