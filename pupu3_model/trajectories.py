"""Platform trajectories: the paper's two examples, rest-to-rest moves, sampled CSV files.

A :class:`Trajectory` holds the motion of the platform centre G in the base frame (z0 down):
``time`` (N,) [s], ``position`` (N, 3) [m], ``velocity`` (N, 3) [m/s], ``acceleration``
(N, 3) [m/s^2]. Time points are ``t0 + k dt`` from an integer k, never accumulated sums.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import TrajectoryError
from .parameters import RobotParameters

PAPER_STROKE = (0.05, 0.05, 0.15)
"""x*, y*, z* of eq. (4) [m]: the examples move by 2 x*, 2 y*, 2 z*."""
PAPER_DURATION = 3.0
"""Duration of each paper example [s]."""
EXAMPLES = ("vertical", "horizontal")
PROFILES = ("cosine", "quintic", "trapezoidal")
MOTION_INPUTS: tuple[str, ...] = ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az")
"""The nine inputs of the inverse dynamics (position, velocity, acceleration of G), in the order of
:meth:`Trajectory.samples`, of the FMU's inputs and of the CSV columns after ``t``."""
CSV_POSITION_COLUMNS = ("t", *MOTION_INPUTS[:3])
CSV_DERIVATIVE_COLUMNS = MOTION_INPUTS[3:]


MOTION_BOUNDS = {"position": 100.0, "velocity": 100.0, "acceleration": 1e4}
"""The largest magnitude [m, m/s, m/s2] of a coordinate of G's position, velocity and acceleration:
beyond, a motion is a typo (``az = 1e308``), not a robot's, and would overflow the forces."""

MAX_SAMPLES = 2_000_000
"""The most samples (or co-simulation steps) pupu3 takes in one run: about 1 GB of results."""


def motion_problem(name: str, value: float) -> str | None:
    """What is wrong with one motion input ``name`` (of :data:`MOTION_INPUTS`) = ``value``, or None."""
    kind = "position" if len(name) == 1 else "velocity" if name[0] == "v" else "acceleration"
    if not math.isfinite(value):
        return f"{name} is not finite ({value!r})"
    if abs(value) > MOTION_BOUNDS[kind]:
        unit = {"position": "m", "velocity": "m/s", "acceleration": "m/s2"}[kind]
        return f"|{name}| = {abs(value):g} {unit} is beyond the {kind} bound {MOTION_BOUNDS[kind]:g} {unit}"
    return None


def check_sample_count(count: float, what: str) -> None:
    """Refuse a run of more than :data:`MAX_SAMPLES` samples before allocating it."""
    if not count <= MAX_SAMPLES:
        raise TrajectoryError(f"{what} gives {count:.3g} samples; pupu3 takes at most {MAX_SAMPLES:.3g}"
                              " in one run (a longer step, or a shorter motion)")


@dataclass(frozen=True)
class Trajectory:
    """Motion of the platform centre G, sampled at ``time``.

    Parameters
    ----------
    time : (N,) array [s], strictly increasing.
    position, velocity, acceleration : (N, 3) arrays [m, m/s, m/s^2], base frame, z0 down.
    name : str
        Where it came from (an example name, a file), used in messages and plot titles.
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    name: str = "trajectory"

    def __post_init__(self) -> None:
        time = np.ascontiguousarray(self.time, dtype=float)
        if time.ndim != 1 or time.size == 0:
            raise TrajectoryError(f"{self.name}: time must be a non-empty 1-D array, got shape {time.shape}")
        object.__setattr__(self, "time", time)
        for field_name in ("position", "velocity", "acceleration"):
            array = np.ascontiguousarray(getattr(self, field_name), dtype=float)
            if array.shape != (time.size, 3):
                raise TrajectoryError(
                    f"{self.name}: {field_name} must have shape ({time.size}, 3), got {array.shape}")
            bad = ~np.isfinite(array).all(axis=1)
            if bad.any():
                k = int(np.argmax(bad))
                raise TrajectoryError(f"{self.name}: {field_name} is not finite at t = {time[k]:.6g} s (sample {k})")
            beyond = (np.abs(array) > MOTION_BOUNDS[field_name]).any(axis=1)
            if beyond.any():
                k = int(np.argmax(beyond))
                j = int(np.argmax(np.abs(array[k])))
                problem = motion_problem(MOTION_INPUTS[3 * ("pva".index(field_name[0])) + j], float(array[k, j]))
                raise TrajectoryError(f"{self.name}: {problem} at t = {time[k]:.6g} s (sample {k})")
            object.__setattr__(self, field_name, array)
        if not np.isfinite(time).all():
            k = int(np.argmax(~np.isfinite(time)))
            raise TrajectoryError(f"{self.name}: time is not finite at sample {k}")
        steps = np.diff(time)
        if (steps <= 0.0).any():
            k = int(np.argmax(steps <= 0.0)) + 1
            raise TrajectoryError(
                f"{self.name}: time must increase strictly, but t = {time[k]:.9g} s at sample {k} follows"
                f" t = {time[k - 1]:.9g} s")

    def __len__(self) -> int:
        return self.time.size

    @property
    def duration(self) -> float:
        """End time minus start time [s]."""
        return float(self.time[-1] - self.time[0])

    def time_scaled(self, duration: float) -> Trajectory:
        """The same path run in ``duration`` [s] instead of :attr:`duration`: time stretched by
        k = duration / self.duration about the start, velocity divided by k, acceleration by k^2."""
        if not (math.isfinite(duration) and duration > 0.0):
            raise TrajectoryError(f"{self.name}: a duration must be a positive number of seconds, got {duration!r}")
        k = duration / self.duration
        t0 = self.time[0]
        return Trajectory(t0 + (self.time - t0) * k, self.position, self.velocity / k, self.acceleration / k**2,
                          name=f"{self.name} in {duration:g} s")

    def samples(self) -> np.ndarray:
        """Position, velocity and acceleration side by side, (N, 9), in the order of
        ``MOTION_INPUTS`` (x, y, z, vx, vy, vz, ax, ay, az): the inverse dynamics' inputs."""
        return np.hstack([self.position, self.velocity, self.acceleration])


def time_grid(duration: float, dt: float, t0: float = 0.0) -> np.ndarray:
    """``t0 + k dt`` for k = 0..K with K dt = duration, both ends included [s].

    Raises :class:`TrajectoryError` when dt is not positive or does not divide the duration.
    """
    if not (math.isfinite(dt) and dt > 0.0):
        raise TrajectoryError(f"dt must be a positive number of seconds, got {dt!r}")
    if not (math.isfinite(duration) and duration > 0.0):
        raise TrajectoryError(f"duration must be a positive number of seconds, got {duration!r}")
    check_sample_count(duration / dt + 1.0, f"dt = {dt!r} s over {duration!r} s")
    steps = round(duration / dt)
    if steps < 1 or abs(steps * dt - duration) > 1e-9 * duration:
        raise TrajectoryError(f"dt = {dt!r} s does not divide the duration {duration!r} s into whole steps")
    return t0 + np.arange(steps + 1) * (duration / steps)


def profile(kind: str, tau: np.ndarray, accel_fraction: float = 0.25) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normalized rest-to-rest profile s(tau) from 0 to 1 and its first two derivatives.

    ``tau`` is time divided by the duration, in [0, 1]; derivatives are with respect to tau.

    - ``cosine``: the paper's eq. (4), s = (1 - cos(pi tau)) / 2.
    - ``quintic``: minimum jerk, s = 10 tau^3 - 15 tau^4 + 6 tau^5 (zero velocity and
      acceleration at both ends).
    - ``trapezoidal``: constant acceleration for ``accel_fraction`` of the time, constant
      velocity, constant deceleration for the same fraction (acceleration jumps).
    """
    tau = np.asarray(tau, dtype=float)
    if kind == "cosine":
        return (0.5 * (1.0 - np.cos(math.pi * tau)), 0.5 * math.pi * np.sin(math.pi * tau),
                0.5 * math.pi**2 * np.cos(math.pi * tau))
    if kind == "quintic":
        return (tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2), 30.0 * tau**2 * (1.0 - tau) ** 2,
                60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau))
    if kind == "trapezoidal":
        if not 0.0 < accel_fraction <= 0.5:
            raise TrajectoryError(f"accel_fraction must lie in (0, 0.5], got {accel_fraction!r}")
        ta = accel_fraction
        peak = 1.0 / (1.0 - ta)  # cruise speed so that the area under the velocity is 1
        acc = peak / ta
        rising, falling = tau < ta, tau > 1.0 - ta
        remaining = 1.0 - tau
        s = np.where(rising, 0.5 * acc * tau**2,
                     np.where(falling, 1.0 - 0.5 * acc * remaining**2, 0.5 * acc * ta**2 + peak * (tau - ta)))
        s_dot = np.where(rising, acc * tau, np.where(falling, acc * remaining, peak))
        s_ddot = np.where(rising, acc, np.where(falling, -acc, 0.0))
        return s, s_dot, s_ddot
    raise TrajectoryError(f"unknown profile {kind!r} (known: {', '.join(PROFILES)})")


def straight_move(start: np.ndarray, end: np.ndarray, duration: float, dt: float = 0.01,
                  kind: str = "cosine", accel_fraction: float = 0.25, name: str | None = None) -> Trajectory:
    """Rest-to-rest straight move of G from ``start`` to ``end`` [m] in ``duration`` [s].

    Sampled every ``dt`` [s], both ends included; ``kind`` is one of :data:`PROFILES`.
    """
    start = np.asarray(start, dtype=float).reshape(3)
    end = np.asarray(end, dtype=float).reshape(3)
    time = time_grid(duration, dt)
    s, s_dot, s_ddot = profile(kind, (time - time[0]) / duration, accel_fraction)
    stroke = end - start
    return Trajectory(
        time=time,
        position=start + s[:, None] * stroke,
        velocity=(s_dot / duration)[:, None] * stroke,
        acceleration=(s_ddot / duration**2)[:, None] * stroke,
        name=name or f"{kind} move",
    )


def example(name: str, params: RobotParameters | None = None, dt: float = 0.01,
            duration: float = PAPER_DURATION) -> Trajectory:
    """One of the paper's two examples (docs/conventions.md), 3 s, sampled every ``dt`` [s].

    ``duration`` [s] runs the same path faster or slower (the paper's is 3 s).

    ``vertical``: G = (0, 0, h - z* s(t)) with s = 1 - cos(pi t / 3), from (0, 0, h) up to
    (0, 0, h - 2 z*). ``horizontal``: G = (x* s, y* s, h - 2 z*), which starts where the
    vertical example ends. ``h`` comes from ``params`` (the paper's 0.4 m by default).
    """
    params = params or RobotParameters()
    x_star, y_star, z_star = PAPER_STROKE
    if name == "vertical":
        start, end = (0.0, 0.0, params.h), (0.0, 0.0, params.h - 2.0 * z_star)
    elif name == "horizontal":
        z = params.h - 2.0 * z_star
        start, end = (0.0, 0.0, z), (2.0 * x_star, 2.0 * y_star, z)
    else:
        raise TrajectoryError(f"unknown example {name!r} (known: {', '.join(EXAMPLES)})")
    label = name if duration == PAPER_DURATION else f"{name} in {duration:g} s"
    return straight_move(start, end, duration, dt=dt, kind="cosine", name=label)


def read_table(path: str | Path, required: tuple[str, ...], all_or_none: tuple[str, ...] = (),
               what: str = "trajectory", min_rows: int = 2) -> tuple[tuple[str, ...], np.ndarray]:
    """Read a CSV table with a header: the ``required`` columns and, if any is there, all of
    ``all_or_none``, in any order (other columns ignored). Returns the columns read and their
    values (rows, columns). The first required column is time: it must increase strictly.

    Raises :class:`TrajectoryError` naming the file, the line and the column of the first
    problem: missing file, empty file, missing column, a value that is not a finite number.
    """
    from .files import MAX_CSV_BYTES, read_text

    path = Path(path)
    text = read_text(path, f"{what} file", TrajectoryError, MAX_CSV_BYTES)
    # the rows csv will see, known before anything is parsed: its line ends are \n, \r\n and \r alike
    most_rows = text.count("\n") + text.count("\r") - text.count("\r\n") + 1
    check_sample_count(most_rows - 1, f"{path}")
    # rows are parsed one at a time into the array: a file's rows are never all held as strings
    rows = (row for row in csv.reader(io.StringIO(text, newline="")) if any(cell.strip() for cell in row))
    try:
        first = next(rows, None)
        if first is None:
            raise TrajectoryError(f"{path}: the file is empty (expected a header {','.join(required)})")
        header = [cell.strip() for cell in first]
        repeated = [col for col in (*required, *all_or_none) if header.count(col) > 1]
        if repeated:  # which of the two would be meant is anyone's guess
            col = repeated[0]
            places = ", ".join(str(k + 1) for k, name in enumerate(header) if name == col)
            raise TrajectoryError(f"{path}: column {col!r} appears more than once in the header (columns {places});"
                                  " keep one")
        missing = [col for col in required if col not in header]
        if missing:
            raise TrajectoryError(f"{path}: missing column(s) {', '.join(missing)} in the header line"
                                  f" {','.join(header)!r}")
        present = [col for col in all_or_none if col in header]
        if present and len(present) != len(all_or_none):
            absent = [col for col in all_or_none if col not in header]
            raise TrajectoryError(f"{path}: columns {', '.join(all_or_none)} must be all present or all absent;"
                                  f" missing {', '.join(absent)}")
        wanted = tuple(required) + (tuple(all_or_none) if present else ())
        columns = [header.index(col) for col in wanted]
        data = np.empty((most_rows, len(wanted)))
        count = 0
        for line_no, row in enumerate(rows, start=2):
            for j, column in enumerate(columns):
                try:
                    data[count, j] = float(row[column])
                except IndexError:
                    raise TrajectoryError(f"{path} line {line_no}: no value in column {wanted[j]!r}") from None
                except ValueError:
                    raise TrajectoryError(
                        f"{path} line {line_no}, column {wanted[j]!r}: {row[column]!r} is not a number") from None
            count += 1
    except csv.Error as exc:
        raise TrajectoryError(f"cannot read {what} file {path}: {exc}") from None
    data = data[:count]
    if data.shape[0] < min_rows:
        needed = {1: "one row of values is", 2: "two samples are"}.get(min_rows, f"{min_rows} rows are")
        raise TrajectoryError(f"{path}: at least {needed} needed, found {data.shape[0]}")
    bad = ~np.isfinite(data)
    if bad.any():
        k, j = np.argwhere(bad)[0]
        raise TrajectoryError(f"{path} line {k + 2}, column {wanted[j]!r}: value is not finite")
    steps = np.diff(data[:, 0])
    if (steps <= 0.0).any():
        k = int(np.argmax(steps <= 0.0)) + 1
        raise TrajectoryError(f"{path} line {k + 2}: {required[0]} = {data[k, 0]:.9g} s does not increase past"
                              f" {data[k - 1, 0]:.9g} s")
    return wanted, data


def read_csv(path: str | Path) -> Trajectory:
    """Read a sampled trajectory with columns ``t,x,y,z`` and optionally ``vx..az``.

    Units s, m, m/s, m/s^2, base frame (z0 down); any column order; other columns are ignored.
    When the six derivative columns are absent, velocity and acceleration are those of a
    not-a-knot cubic spline through the positions (scipy ``CubicSpline``): velocity is smooth,
    acceleration continuous and piecewise linear. Give them explicitly for exact values.
    Columns ``vx..az`` must be all present or all absent.
    """
    from scipy.interpolate import CubicSpline

    path = Path(path)
    wanted, data = read_table(path, CSV_POSITION_COLUMNS, CSV_DERIVATIVE_COLUMNS)
    present = len(wanted) > len(CSV_POSITION_COLUMNS)
    time, position = data[:, 0], data[:, 1:4]
    if present:
        velocity, acceleration = data[:, 4:7], data[:, 7:10]
    else:
        if data.shape[0] < 4:
            raise TrajectoryError(f"{path}: deriving velocities needs at least 4 samples, found {data.shape[0]}")
        spline = CubicSpline(time, position, axis=0)
        velocity, acceleration = spline(time, 1), spline(time, 2)
    return Trajectory(time, position, velocity, acceleration, name=path.name)
