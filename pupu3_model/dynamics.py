"""Inverse dynamics by the paper's recursive virtual-work matrix equations (eqs. 12-22).

Outputs and signs (docs/conventions.md):

- ``f10``: force of each actuator on its nut along +z1 [N] (positive pushes the nut up the rail);
- ``f21, f32, f43, f54``: component along joint axis z_k (k = 2..5) of the force that body k-1
  exerts on body k at joint k [N].

Two entry points share one implementation (``_engine``): :func:`inverse_dynamics` for N samples
at once (numpy), :class:`InverseDynamicsModel` for one sample at a time in plain floats (the
FMU's path, tens of microseconds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from ._engine import leg_forces, leg_motion, platform_forces
from .errors import SingularityError, TrajectoryError, WorkspaceError
from .kinematics import (
    DEFAULT_MAX_CONDITION,
    leg_column,
    limits_error,
    motion_problems,
    raise_earliest,
    setup,
    singularity_error,
    solve_motion,
)
from .parameters import LEGS, RobotParameters
from .trajectories import MOTION_BOUNDS, MOTION_INPUTS, Trajectory, motion_problem

FORCE_FAMILIES = ("f10", "f21", "f32", "f43", "f54")
KINEMATIC_FAMILIES = ("lambda", "lambda_dot", "lambda_ddot")
OUTPUT_COLUMNS: tuple[str, ...] = tuple(
    f"{family}_{leg}" for family in KINEMATIC_FAMILIES + FORCE_FAMILIES for leg in LEGS)
"""The 27 per-leg outputs, in the order of the CSV columns and of the FMU's outputs."""
TRAJECTORY_COLUMNS = ("t", *MOTION_INPUTS)
CSV_COLUMNS: tuple[str, ...] = TRAJECTORY_COLUMNS + OUTPUT_COLUMNS
"""Columns of ``pupu3 dynamics --out``, in order."""

_CHUNK = 4096  # samples per engine call: keeps the temporaries in cache
_SCALAR_BATCH = 8  # up to this many samples, the float path is faster than numpy's


@dataclass(frozen=True)
class InverseDynamics:
    """Actuator and axial joint forces along a trajectory.

    Arrays are (N, 3), legs A, B, C. ``lambda_`` [m], ``lambda_dot`` [m/s], ``lambda_ddot``
    [m/s^2] are the nut displacements; ``f10 .. f54`` [N] the forces (signs in the module doc).
    Each leg's column is also an attribute under its CSV name: ``result.f10_A``.
    """

    trajectory: Trajectory
    lambda_: np.ndarray
    lambda_dot: np.ndarray
    lambda_ddot: np.ndarray
    f10: np.ndarray
    f21: np.ndarray
    f32: np.ndarray
    f43: np.ndarray
    f54: np.ndarray

    def __getattr__(self, name: str) -> np.ndarray:
        return leg_column(self, name)

    def columns(self) -> dict[str, np.ndarray]:
        """Every CSV column by name, in :data:`CSV_COLUMNS` order, each (N,)."""
        t = self.trajectory
        out = {"t": t.time}
        for j, axis in enumerate("xyz"):
            out[axis] = t.position[:, j]
        for prefix, array in (("v", t.velocity), ("a", t.acceleration)):
            for j, axis in enumerate("xyz"):
                out[prefix + axis] = array[:, j]
        for name in OUTPUT_COLUMNS:
            out[name] = getattr(self, name)
        return out


def inverse_dynamics(params: RobotParameters, trajectory: Trajectory,
                     max_condition: float = DEFAULT_MAX_CONDITION) -> InverseDynamics:
    """Actuator forces and axial joint forces of the three legs along ``trajectory``.

    Vectorized over the N samples (processed in cache-sized chunks).

    Raises
    ------
    WorkspaceError, SingularityError
        At the first sample out of reach or near a singularity (leg, time, condition number).
    """
    n = len(trajectory)
    if n <= _SCALAR_BATCH:
        return _solve_small(params, trajectory, max_condition)
    _prime_allocator()
    out = {name: np.empty((n, 3)) for name in ("lambda_", "lambda_dot", "lambda_ddot", *FORCE_FAMILIES)}
    for start in range(0, n, _CHUNK):
        stop = min(start + _CHUNK, n)
        part = slice(start, stop)
        values = _solve_chunk(params, trajectory.position[part], trajectory.velocity[part],
                              trajectory.acceleration[part], trajectory.time[part], max_condition, start)
        for name, value in values.items():
            out[name][part] = value
    result = InverseDynamics(trajectory=trajectory, **out)
    raise_if_not_finite(result.columns(), trajectory.time)
    return result


def raise_if_not_finite(columns: dict[str, np.ndarray | float], time: np.ndarray | float | None) -> None:
    """Raise :class:`TrajectoryError` naming the first output that is NaN or infinite (quantity,
    leg, time): no result leaves pupu3 with one. Bounded parameters and motions, and the
    condition-number limit, keep every force finite; this is the last line of defence."""
    for name, value in columns.items():
        array = np.asarray(value, dtype=float)
        bad = ~np.isfinite(array)
        if bad.any():
            k = int(np.argmax(bad.ravel()))
            when = _where(float(np.ravel(time)[k]) if time is not None else None)
            raise TrajectoryError(f"{name} is not finite at {when}: the motion or the parameters are beyond"
                                  " what the model can represent")


@lru_cache(maxsize=1)
def _prime_allocator() -> None:
    """Free one 16 MB block, once per process.

    glibc returns freed heap memory to the OS whenever more than its trim threshold (128 kB at
    start) sits free at the top, so every chunk's temporaries page-fault in afresh. Freeing a
    large mmap'ed block raises that threshold (glibc's dynamic mmap threshold), after which the
    temporaries are recycled: measured 0.72 -> 1.1 million samples/s on 1e4 samples. Elsewhere
    this is a harmless allocation.
    """
    block = np.empty(2_000_000)
    del block


def _solve_small(params: RobotParameters, trajectory: Trajectory, max_condition: float) -> InverseDynamics:
    model = InverseDynamicsModel(params, max_condition)
    rows = np.array([model.evaluate(p, v, a, t) for p, v, a, t in zip(
        trajectory.position.tolist(), trajectory.velocity.tolist(), trajectory.acceleration.tolist(),
        trajectory.time.tolist(), strict=True)]).reshape(len(trajectory), -1, 3)
    names = ("lambda_", "lambda_dot", "lambda_ddot", *FORCE_FAMILIES)
    return InverseDynamics(trajectory=trajectory, **{name: rows[:, j] for j, name in enumerate(names)})


def _solve_chunk(params, position, velocity, acceleration, time, max_condition, offset) -> dict[str, np.ndarray]:
    s, m = solve_motion(params, position, velocity, acceleration, time, max_condition, offset, check=False)
    acc = tuple(np.ascontiguousarray(acceleration[:, j]) for j in range(3))
    with np.errstate(invalid="ignore", divide="ignore"):
        legs = leg_forces(s.stacked, s.masses, m, acc[2])
        f10, f21, f32, f43, f54, cond_sq = platform_forces(*(tuple(v[i] for v in legs) for i in range(3)),
                                                           s.masses, acc)
        cond = np.sqrt(cond_sq)
    # the earliest refused sample of the chunk, whatever refuses it; at one sample, in the order
    # the single-sample path checks it (the legs, their limits, the robot Jacobian)
    problems = motion_problems(params, m, time, max_condition, offset)
    bad = ~(cond <= max_condition)
    if bad.any():
        k = int(np.argmax(bad))
        problems.append((k, singularity_error("", float(cond[k]), f"t = {time[k]:.6g} s (sample {offset + k})",
                                              float(time[k]), max_condition)))
    raise_earliest(problems)
    return {
        "lambda_": (s.l1 + m.s).T, "lambda_dot": m.lam_dot.T, "lambda_ddot": m.lam_ddot.T,
        "f10": np.stack(f10, axis=1), "f21": np.stack(f21, axis=1), "f32": np.stack(f32, axis=1),
        "f43": np.stack(f43, axis=1), "f54": np.stack(f54, axis=1),
    }


class SampleOutputs(NamedTuple):
    """The 27 outputs of one sample, in :data:`OUTPUT_COLUMNS` order [m, m/s, m/s^2, N]."""

    lambda_A: float
    lambda_B: float
    lambda_C: float
    lambda_dot_A: float
    lambda_dot_B: float
    lambda_dot_C: float
    lambda_ddot_A: float
    lambda_ddot_B: float
    lambda_ddot_C: float
    f10_A: float
    f10_B: float
    f10_C: float
    f21_A: float
    f21_B: float
    f21_C: float
    f32_A: float
    f32_B: float
    f32_C: float
    f43_A: float
    f43_B: float
    f43_C: float
    f54_A: float
    f54_B: float
    f54_C: float


assert SampleOutputs._fields == OUTPUT_COLUMNS


class InverseDynamicsModel:
    """Inverse dynamics of one sample at a time, in plain floats (no numpy call per sample).

    The same equations as :func:`inverse_dynamics`; meant for a time-stepping caller such as the
    FMU, where numpy's per-call overhead would dominate. Holds no state between calls.
    """

    def __init__(self, params: RobotParameters, max_condition: float = DEFAULT_MAX_CONDITION):
        self.params = params
        self.max_condition = max_condition
        self._setup = setup(params)
        self._limited = params.limits_given  # read once: the unlimited robot skips the check per sample
        self._bounds = (MOTION_BOUNDS["position"], MOTION_BOUNDS["velocity"], MOTION_BOUNDS["acceleration"])

    def evaluate(self, position: tuple[float, float, float], velocity: tuple[float, float, float],
                 acceleration: tuple[float, float, float], time: float | None = None) -> SampleOutputs:
        """Outputs for G at ``position`` [m] with ``velocity`` [m/s], ``acceleration`` [m/s^2].

        ``time`` [s] only labels error messages. Raises :class:`TrajectoryError` for a
        non-finite input, :class:`WorkspaceError` or :class:`SingularityError` as the
        vectorized path does.
        """
        return SampleOutputs._make(self.evaluate_tuple(position, velocity, acceleration, time))

    def evaluate_tuple(self, position, velocity, acceleration, time: float | None = None) -> tuple[float, ...]:
        """:meth:`evaluate` as a plain tuple in :data:`OUTPUT_COLUMNS` order (a little faster)."""
        pos = (float(position[0]), float(position[1]), float(position[2]))
        vel = (float(velocity[0]), float(velocity[1]), float(velocity[2]))
        acc = (float(acceleration[0]), float(acceleration[1]), float(acceleration[2]))
        bp, bv, ba = self._bounds  # written out: a NaN fails every comparison, max() would drop it
        if not (abs(pos[0]) <= bp and abs(pos[1]) <= bp and abs(pos[2]) <= bp and abs(vel[0]) <= bv
                and abs(vel[1]) <= bv and abs(vel[2]) <= bv and abs(acc[0]) <= ba and abs(acc[1]) <= ba
                and abs(acc[2]) <= ba):
            for name, value in zip(MOTION_INPUTS, pos + vel + acc, strict=True):
                problem = motion_problem(name, value)
                if problem is not None:
                    raise TrajectoryError(f"input {problem} at {_where(time)}")
        s = self._setup
        legs, masses, max_condition = s.legs, s.masses, self.max_condition
        try:
            ma = leg_motion(legs[0], pos, vel, acc, math.sqrt)
            mb = leg_motion(legs[1], pos, vel, acc, math.sqrt)
            mc = leg_motion(legs[2], pos, vel, acc, math.sqrt)
        except (ValueError, ZeroDivisionError):
            ma = mb = mc = None
        # LegMotion field 1 is the condition number of Q_i
        if ma is None or not (ma[1] <= max_condition and mb[1] <= max_condition and mc[1] <= max_condition):
            self._raise_for_legs(pos, vel, acc, time)
        if self._limited:
            # LegMotion fields 2, 9, 10, 11: s = lambda - l1 and the rod r
            error = limits_error(self.params, (ma[2], mb[2], mc[2]), (ma[9], mb[9], mc[9]), (ma[10], mb[10], mc[10]),
                                 (ma[11], mb[11], mc[11]), time)
            if error is not None:
                raise error
        az = acc[2]
        try:
            f10, f21, f32, f43, f54, cond_sq = platform_forces(
                leg_forces(legs[0], masses, ma, az), leg_forces(legs[1], masses, mb, az),
                leg_forces(legs[2], masses, mc, az), masses, acc)
        except ZeroDivisionError:
            raise singularity_error("", math.inf, _where(time), time, max_condition) from None
        if not cond_sq <= max_condition * max_condition:
            raise singularity_error("", math.sqrt(cond_sq), _where(time), time, max_condition)
        l1 = s.l1
        # LegMotion fields 2, 3, 4: s = lambda - l1, lam_dot, lam_ddot
        values = (l1 + ma[2], l1 + mb[2], l1 + mc[2], ma[3], mb[3], mc[3], ma[4], mb[4], mc[4],
                  *f10, *f21, *f32, *f43, *f54)
        if not math.isfinite(sum(values)):
            raise_if_not_finite(dict(zip(OUTPUT_COLUMNS, values, strict=True)), time)
        return values

    def _raise_for_legs(self, pos, vel, acc, time) -> None:
        """Leg by leg, the error of the first leg out of reach or near a singularity."""
        for leg, constants in zip(LEGS, self._setup.legs, strict=True):
            try:
                motion = leg_motion(constants, pos, vel, acc, math.sqrt)
            except ValueError:
                raise WorkspaceError(
                    f"pose outside the workspace at {_where(time)}: leg {leg} cannot reach the platform"
                    f" at G = ({pos[0]:.6g}, {pos[1]:.6g}, {pos[2]:.6g}) m", leg=leg, time=time) from None
            except ZeroDivisionError:
                raise singularity_error(leg, math.inf, _where(time), time, self.max_condition) from None
            if not motion[1] <= self.max_condition:
                raise singularity_error(leg, motion[1], _where(time), time, self.max_condition)


def _where(time: float | None) -> str:
    return f"t = {time:.6g} s" if time is not None else "this sample"


__all__ = [
    "CSV_COLUMNS", "FORCE_FAMILIES", "OUTPUT_COLUMNS", "InverseDynamics", "InverseDynamicsModel",
    "SampleOutputs", "SingularityError", "WorkspaceError", "inverse_dynamics",
]
