"""Duty cycles: segments of motion joined end to end, repeated N times or continuously.

A :class:`DutyCycle` is one cycle's :class:`~pupu3_model.trajectories.Trajectory` (every segment
sampled and joined, time from 0) and how often it repeats. A cycle must end where it starts, at
rest as it started, unless it is declared a one-way move (``one_way``): sizing then repeats it as
if the robot were carried back (the paper's examples, ``pupu3 size --example``).

Segments (docs/sizing.md, "Duty cycles"):

- ``example``: one of the paper's motions (:data:`~pupu3_model.trajectories.EXAMPLES`), in its
  own 3 s or in ``duration``; ``reverse = true`` runs it backwards;
- ``move_to``: a rest-to-rest straight move from where the robot is to ``move_to`` [m] in
  ``duration`` [s] with ``profile`` (cosine, quintic or trapezoidal);
- ``csv``: a sampled motion file (columns ``t,x,y,z`` and optionally ``vx..az``), relative to the
  cycle file; ``duration`` time-scales it, ``reverse`` runs it backwards;
- ``dwell``: this many seconds at rest at the current pose.

Each segment must start where the previous one ended: the same pose (within
:data:`POSE_TOLERANCE`) and the same velocity (within :data:`SPEED_TOLERANCE`); an acceleration
may jump (a trapezoidal profile's does).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import TrajectoryError
from .files import finite_number, load_toml, number_problem, shown
from .parameters import PLAUSIBLE, RobotParameters
from .trajectories import (
    EXAMPLES,
    PAPER_DURATION,
    PROFILES,
    Trajectory,
    check_sample_count,
    example,
    read_csv,
    straight_move,
)

CYCLES = ("vertical-cycle", "horizontal-cycle")
"""The built-in closed cycles: each paper example out, a dwell, back, a dwell."""
DEFAULT_CYCLE = "vertical-cycle"
"""The duty of ``pupu3 size`` and ``pupu3 sweep`` when none is named."""
BUILTIN_DWELL = 0.5
"""[s] the rest at each end of a built-in cycle (a pick or a place)."""
POSE_TOLERANCE = 1e-5
"""[m] how far a segment may start from where the previous one ended, and a cycle end from its start."""
SPEED_TOLERANCE = 1e-3
"""[m/s] how far a segment's starting velocity may differ from the previous one's last."""
MAX_SEGMENTS = 1000
MAX_SEGMENT_DURATION = 3600.0
"""[s] the longest segment (a move, a dwell, a time-scaled example or file)."""
MAX_REPEAT = 10**9

_SEGMENT_KINDS = ("example", "move_to", "csv", "dwell")
_SEGMENT_KEYS = {"example": {"example", "duration", "reverse"},
                 "move_to": {"move_to", "duration", "profile"},
                 "csv": {"csv", "duration", "reverse"},
                 "dwell": {"dwell"}}


@dataclass(frozen=True)
class DutyCycle:
    """One cycle of motion and its repetition.

    Parameters
    ----------
    trajectory : the cycle, time from its start [s], base frame (z0 down).
    repeat : how many times the cycle runs (None: continuously); the winding temperature is the
        one at the end of the last repetition from ambient, or the periodic steady state.
    one_way : the cycle does not return to its start (sizing treats it as repeated anyway,
        the dwell ``dwell`` holding at its end pose between repetitions).
    dwell : [s] for a one-way cycle, the rest at its end pose between repetitions (a closed
        cycle's rests are its own dwell segments, and this is 0).
    payload_range : (low, high) [kg], the masses the platform may carry on top of the robot's
        ``mp`` in this duty (``payload_range`` in a cycle file), or None: a sizing over samples
        draws the payload uniformly from it (:meth:`motor_models.tolerances.Tolerances.with_payload_range`).
    """

    trajectory: Trajectory
    repeat: int | None = None
    one_way: bool = False
    dwell: float = 0.0
    payload_range: tuple[float, float] | None = None

    @property
    def name(self) -> str:
        return self.trajectory.name

    @property
    def period(self) -> float:
        """[s] one cycle, dwell included: the rate at which life and energy figures count."""
        return self.trajectory.duration + self.dwell

    def time_scaled(self, duration: float) -> DutyCycle:
        """The same cycle run in ``duration`` [s] (every segment, dwells included, by one factor)."""
        return DutyCycle(self.trajectory.time_scaled(duration), self.repeat, self.one_way, self.dwell,
                         self.payload_range)


def reversed_motion(trajectory: Trajectory) -> Trajectory:
    """``trajectory`` run backwards over the same times: position reversed, velocity negated,
    acceleration as it was (d2/dt2 of x(T - t) is x''(T - t))."""
    t0, t1 = trajectory.time[0], trajectory.time[-1]
    return Trajectory(t0 + (t1 - trajectory.time[::-1]), trajectory.position[::-1], -trajectory.velocity[::-1],
                      trajectory.acceleration[::-1], name=f"{trajectory.name} reversed")


def whole_step(duration: float, dt: float) -> float:
    """[s] the step nearest ``dt`` that divides ``duration`` into whole steps (at least one): each
    segment is sampled on its own grid, both ends included."""
    return duration / max(1, round(duration / dt))


def dwell_at(position: np.ndarray, duration: float, dt: float) -> Trajectory:
    """Rest at ``position`` [m] for ``duration`` [s], sampled about every ``dt`` [s] (the whole
    steps nearest to it)."""
    check_sample_count(duration / dt + 1.0, f"a dwell of {duration:g} s at dt = {dt:g} s")
    step = whole_step(duration, dt)
    time = np.arange(round(duration / step) + 1) * step
    zeros = np.zeros((time.size, 3))
    return Trajectory(time, np.tile(position, (time.size, 1)), zeros, zeros, name=f"dwell {duration:g} s")


def _pose(position: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.6g}" for v in position) + ") m"


def join(segments: list[tuple[str, Trajectory]], name: str) -> Trajectory:
    """Segments end to end (each shifted to start where the previous ended, the shared sample
    once). Raises :class:`TrajectoryError` naming the segment that does not start where the
    previous one ended."""
    times, positions, velocities, accelerations = [], [], [], []
    offset = 0.0
    for index, (label, motion) in enumerate(segments):
        if index:
            gap = float(np.max(np.abs(motion.position[0] - positions[-1][-1])))
            if gap > POSE_TOLERANCE:
                raise TrajectoryError(
                    f"{name}: segment {index + 1} ({label}) starts at {_pose(motion.position[0])}, but segment"
                    f" {index} ends at {_pose(positions[-1][-1])} ({gap * 1e3:.3g} mm apart)")
            jump = float(np.max(np.abs(motion.velocity[0] - velocities[-1][-1])))
            if jump > SPEED_TOLERANCE:
                raise TrajectoryError(
                    f"{name}: segment {index + 1} ({label}) starts at {jump:.3g} m/s from the speed segment"
                    f" {index} ends at (a velocity jump is an infinite acceleration)")
        first = 1 if index else 0
        times.append(motion.time[first:] - motion.time[0] + offset)
        positions.append(motion.position[first:])
        velocities.append(motion.velocity[first:])
        accelerations.append(motion.acceleration[first:])
        offset = float(times[-1][-1]) if times[-1].size else offset
    return Trajectory(np.concatenate(times), np.concatenate(positions), np.concatenate(velocities),
                      np.concatenate(accelerations), name=name)


def builtin_cycle(name: str, params: RobotParameters | None = None, dt: float = 0.01,
                  duration: float | None = None) -> DutyCycle:
    """A built-in closed cycle (:data:`CYCLES`): the paper's example out in 3 s, a
    :data:`BUILTIN_DWELL` rest, back, a rest; run continuously. ``duration`` [s] runs the whole
    cycle (7 s as built) faster or slower, every segment by the same factor."""
    if name not in CYCLES:
        raise TrajectoryError(f"unknown cycle {name!r} (built-in: {', '.join(CYCLES)})")
    scale = 1.0 if duration is None else duration / (2.0 * (PAPER_DURATION + BUILTIN_DWELL))
    seconds = PAPER_DURATION * scale
    out = example(name.removesuffix("-cycle"), params, whole_step(seconds, dt), duration=seconds)
    back = reversed_motion(out)
    rest = BUILTIN_DWELL * scale
    segments = [("out", out), ("dwell", dwell_at(out.position[-1], rest, dt)),
                ("back", back), ("dwell", dwell_at(out.position[0], rest, dt))]
    label = name if duration is None else f"{name} in {duration:g} s"
    return DutyCycle(join(segments, label))


def one_way(trajectory: Trajectory, dwell: float = 0.0, repeat: int | None = None) -> DutyCycle:
    """A one-way motion repeated (``dwell`` [s] at its end pose between repetitions)."""
    return DutyCycle(trajectory, repeat=repeat, one_way=True, dwell=dwell)


def _number(value: object) -> bool:
    """Whether ``value`` is a finite number a float holds (the one TOML number reader's test)."""
    return finite_number(value) is not None


def _seconds(at: str, key: str, value: object, what: str) -> float:
    """``value`` of ``key`` as a duration in (0, :data:`MAX_SEGMENT_DURATION`] s, or a
    TrajectoryError saying ``at`` (the segment) which key is not ``what``."""
    problem = number_problem(key, value, f"{what} in (0, {MAX_SEGMENT_DURATION:g}] s")
    if problem is not None:
        raise TrajectoryError(f"{at}: {problem}")
    seconds = float(value)  # type: ignore[arg-type]
    if not 0.0 < seconds <= MAX_SEGMENT_DURATION:
        raise TrajectoryError(f"{at}: {key} = {seconds:g} is not {what} in (0, {MAX_SEGMENT_DURATION:g}] s")
    return seconds


def _pose_value(at: str, key: str, value: object) -> np.ndarray:
    """``value`` of ``key`` as a pose [x, y, z] in m, or a TrajectoryError naming the entry that is not."""
    if not (isinstance(value, list) and len(value) == 3):
        raise TrajectoryError(f"{at} {key} = {shown(value)} is not a pose [x, y, z] in m")
    for axis, coordinate in zip("xyz", value, strict=True):
        problem = number_problem(f"{key} {axis}", coordinate, "a finite number [m]")
        if problem is not None:
            raise TrajectoryError(f"{at} {problem}")
    return np.array(value, dtype=float)


def _segment(index: int, spec: object, where: Path, params: RobotParameters, dt: float,
             position: np.ndarray | None) -> tuple[str, Trajectory]:
    """Segment ``index`` (from 1) of a cycle file: its label and its samples."""
    at = f"segment {index}"
    if not isinstance(spec, dict):
        raise TrajectoryError(f"{at} must be a table ([[cycle.segment]]), got {shown(spec)}")
    kinds = [kind for kind in _SEGMENT_KINDS if kind in spec]
    if len(kinds) != 1:
        raise TrajectoryError(f"{at} needs exactly one of {', '.join(_SEGMENT_KINDS)}, got"
                              f" {', '.join(sorted(spec)) or 'none'}")
    kind = kinds[0]
    unknown = sorted(set(spec) - _SEGMENT_KEYS[kind])
    if unknown:
        raise TrajectoryError(f"{at} ({kind}): unknown key(s) {', '.join(unknown)}"
                              f" (known: {', '.join(sorted(_SEGMENT_KEYS[kind]))})")
    duration = spec.get("duration")
    if duration is not None:
        duration = _seconds(f"{at} ({kind})", "duration", duration, "a duration")
    reverse = spec.get("reverse", False)
    if not isinstance(reverse, bool):
        raise TrajectoryError(f"{at} ({kind}): reverse = {shown(reverse)} is not true or false")
    if kind == "dwell":
        seconds = _seconds(at, "dwell", spec["dwell"], "a rest")
        if position is None:
            raise TrajectoryError(f"{at}: a dwell needs a pose: give [cycle] start, or a motion before it")
        return f"dwell {seconds:g} s", dwell_at(position, seconds, dt)
    if kind == "move_to":
        target = _pose_value(f"{at}:", "move_to", spec["move_to"])
        if duration is None:
            raise TrajectoryError(f"{at}: move_to needs a duration [s]")
        profile = spec.get("profile", "cosine")
        if not isinstance(profile, str) or profile not in PROFILES:  # an array is no profile (nor hashable)
            raise TrajectoryError(f"{at}: profile = {shown(profile)} is not one of {', '.join(PROFILES)}")
        if position is None:
            raise TrajectoryError(f"{at}: a move needs a start: give [cycle] start, or a motion before it")
        return (f"move to {_pose(target)}",
                straight_move(position, target, duration, dt=whole_step(duration, dt), kind=profile))
    if kind == "example":
        name = spec["example"]
        if not isinstance(name, str) or name not in EXAMPLES:
            raise TrajectoryError(f"{at}: example = {shown(name)} is not one of {', '.join(EXAMPLES)}")
        seconds = duration if duration is not None else PAPER_DURATION
        motion = example(name, params, dt=whole_step(seconds, dt), duration=seconds)
        label = f"example {name}"
    else:
        file = spec["csv"]
        if not isinstance(file, str) or not file.strip():
            raise TrajectoryError(f"{at}: csv = {shown(file)} is not a file path")
        motion = read_csv(where.parent / file)
        if duration is not None:
            motion = motion.time_scaled(duration)
        label = f"csv {file}"
    if reverse:
        motion, label = reversed_motion(motion), f"{label} reversed"
    return label, motion


def read_cycle(path: str | Path, params: RobotParameters | None = None, dt: float = 0.01) -> DutyCycle:
    """Read a duty-cycle file (TOML; the module docstring and docs/sizing.md).

    ``[cycle]`` has ``segment`` (an array of tables), and optionally ``name``, ``start`` (the pose
    [m] a first move or dwell starts from; default the robot's home (0, 0, h)), ``repeat`` (a
    count, or ``"continuous"``, the default), ``one_way`` (default false) and ``payload_range``
    (``[low, high]`` kg added to the platform, 0 <= low <= high: the payloads a sizing over samples
    draws from; every problem of it at once). Raises
    :class:`TrajectoryError` naming the file, the segment and the key of the first problem, and
    for a cycle that does not return to its start unless ``one_way = true``.
    """
    path = Path(path)
    params = params or RobotParameters()
    data = load_toml(path, "cycle file", TrajectoryError)
    try:
        return _cycle(data, path, params, dt)
    except TrajectoryError as exc:
        message = str(exc)
        raise TrajectoryError(message if message.startswith(str(path)) else f"{path}: {message}") from None


def _cycle(data: dict, path: Path, params: RobotParameters, dt: float) -> DutyCycle:
    # [reserves] and [controller] belong to the sizing of the cycle (pupu3 size reads them), not to its motion
    unknown_tables = sorted(set(data) - {"cycle", "reserves", "controller"})
    if unknown_tables or not isinstance(data.get("cycle"), dict):
        raise TrajectoryError("a cycle file has the table [cycle], with [[cycle.segment]] entries, and optionally"
                              " [reserves] and [controller] (pupu3 size)"
                              + (f" (found {', '.join(unknown_tables)})" if unknown_tables else ""))
    cycle = data["cycle"]
    unknown = sorted(set(cycle) - {"name", "start", "repeat", "one_way", "payload_range", "segment"})
    if unknown:
        raise TrajectoryError(f"[cycle]: unknown key(s) {', '.join(unknown)}"
                              " (known: name, start, repeat, one_way, payload_range, segment)")
    name = cycle.get("name", path.stem)
    if not isinstance(name, str) or not name.strip():
        raise TrajectoryError(f"[cycle] name = {shown(name)} is not a text")
    repeat = cycle.get("repeat", "continuous")
    if repeat == "continuous":
        repeat = None
    elif not (isinstance(repeat, int) and not isinstance(repeat, bool) and 1 <= repeat <= MAX_REPEAT):
        raise TrajectoryError(f"[cycle] repeat = {shown(repeat)} is neither a count in [1, {MAX_REPEAT:g}] nor"
                              ' "continuous"')
    one_way_move = cycle.get("one_way", False)
    if not isinstance(one_way_move, bool):
        raise TrajectoryError(f"[cycle] one_way = {shown(one_way_move)} is not true or false")
    payload_range = _payload_range(cycle["payload_range"]) if "payload_range" in cycle else None
    position = _pose_value("[cycle]", "start", cycle.get("start", [0.0, 0.0, params.h]))
    specs = cycle.get("segment")
    if not isinstance(specs, list) or not specs:
        raise TrajectoryError("[cycle] has no segment: add [[cycle.segment]] entries")
    if len(specs) > MAX_SEGMENTS:
        raise TrajectoryError(f"[cycle] has {len(specs)} segments; at most {MAX_SEGMENTS}")
    segments: list[tuple[str, Trajectory]] = []
    samples = 0
    for index, spec in enumerate(specs, start=1):
        so_far = f"{path}: the cycle up to segment {index}, at dt = {dt:g} s,"
        # the cycle's samples so far and this segment's, counted before it is built (a file's by its reader)
        check_sample_count(samples + _segment_samples(spec, dt), so_far)
        segments.append(_segment(index, spec, path, params, dt, position))
        position = segments[-1][1].position[-1]
        samples += len(segments[-1][1])
        check_sample_count(samples, so_far)
    motion = join(segments, name)
    _check_reach(path, specs, segments, params, motion)
    gap = float(np.max(np.abs(motion.position[-1] - motion.position[0])))
    if not one_way_move and gap > POSE_TOLERANCE:
        raise TrajectoryError(
            f"the cycle ends at {_pose(motion.position[-1])}, {gap * 1e3:.3g} mm from its start"
            f" {_pose(motion.position[0])}: add the way back, or say one_way = true for a one-way move")
    if not one_way_move and float(np.max(np.abs(motion.velocity[-1] - motion.velocity[0]))) > SPEED_TOLERANCE:
        raise TrajectoryError("the cycle ends at another speed than it starts: it cannot repeat without a jump")
    return DutyCycle(motion, repeat=repeat, one_way=one_way_move, payload_range=payload_range)


def _payload_range(value: object) -> tuple[float, float]:
    """``[cycle] payload_range`` as (low, high) [kg], or a TrajectoryError listing every problem of
    it: not two numbers, a bound that is not a finite number, a negative low, a low above high, a
    high beyond the plausible mass."""
    at = f"[cycle] payload_range = {shown(value)}"
    if not (isinstance(value, list) and len(value) == 2):
        raise TrajectoryError(f"{at} is not a range [low, high] of masses added to the platform, in kg")
    problems = [problem for key, bound in zip(("low", "high"), value, strict=True)
                if (problem := number_problem(key, bound, "a finite mass [kg]")) is not None]
    if not problems:
        low, high = float(value[0]), float(value[1])
        most = PLAUSIBLE["mass"]
        if low < 0.0:
            problems.append(f"low must be at least 0 kg, got {low:g}")
        if low > high:
            problems.append(f"low must be at most high, got {low:g} and {high:g} kg")
        if high > most:
            problems.append(f"high must be at most {most:g} kg, got {high:g}")
    if problems:
        raise TrajectoryError(f"{at}: {'; '.join(problems)}")
    return float(value[0]), float(value[1])


def _segment_samples(spec: object, dt: float) -> float:
    """How many samples segment ``spec`` will have at ``dt`` [s], from its keys alone (0 for a
    file, whose reader bounds its own rows, and for a spec :func:`_segment` will refuse)."""
    if not isinstance(spec, dict):
        return 0.0
    if "csv" in spec:  # time-scaling a file keeps its rows: its count is its reader's, checked once it is read
        return 0.0
    seconds = spec.get("dwell") if "dwell" in spec else spec.get("duration", PAPER_DURATION if "example" in spec else 0)
    if not _number(seconds) or not seconds > 0:
        return 0.0
    return float(seconds) / dt + 1.0


def _check_reach(path: Path, specs: list, segments: list[tuple[str, Trajectory]], params: RobotParameters,
                 motion: Trajectory) -> None:
    """Refuse a cycle that leaves the robot's workspace, comes near a singularity or passes a
    stroke or U-joint limit, naming the file, the segment and the key that took it there (a
    refusal later, from the inverse dynamics, could only say the time)."""
    from .errors import SingularityError, WorkspaceError
    from .kinematics import solve_motion

    try:
        solve_motion(params, motion.position, motion.velocity, motion.acceleration, motion.time)
    except (WorkspaceError, SingularityError) as error:
        ends = np.cumsum([motion_.duration for _, motion_ in segments])
        index = min(int(np.searchsorted(ends, (error.time or 0.0) - 1e-12)), len(specs) - 1)
        spec = specs[index]
        kind = next(kind for kind in _SEGMENT_KINDS if kind in spec)
        raise type(error)(f"{path}: segment {index + 1} ({kind} = {json.dumps(spec[kind])}): {error}", leg=error.leg,
                          time=error.time) from None


def named_motion(spec: str | Path, params: RobotParameters | None = None, dt: float = 0.01,
                 dwell: float = 0.0, duration: float | None = None) -> DutyCycle:
    """The duty a name stands for: a built-in cycle (:data:`CYCLES`), a paper example (one-way,
    ``dwell`` [s] between repetitions), a cycle file (``.toml``) or a sampled motion (``.csv``,
    one-way). ``duration`` [s] runs it faster or slower (a one-way motion's dwell unscaled)."""
    text = str(spec)
    if text in CYCLES:
        return builtin_cycle(text, params, dt, duration)
    if text in EXAMPLES:
        seconds = duration or PAPER_DURATION
        return one_way(example(text, params, whole_step(seconds, dt), duration=seconds), dwell)
    cycle = read_cycle(text, params, dt) if text.endswith(".toml") else one_way(read_csv(text), dwell)
    return cycle if duration is None else cycle.time_scaled(duration)
