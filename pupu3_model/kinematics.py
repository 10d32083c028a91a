"""Inverse kinematics of the 3-PUU robot, vectorized over time samples.

From the motion of the platform centre G, the closed-form inverse geometry of each leg, then the
connectivity relations for velocities (eqs. 6-7) and accelerations (eqs. 10-11), and the motion of
every body of every leg. Arrays are time first: (N, 3 legs) or (N, 3 legs, 3 components), legs
in the order A, B, C; all vectors in base coordinates (z0 down).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from ._engine import LegConstants, LegMotion, Masses, leg_motion
from .errors import SingularityError, WorkspaceError
from .parameters import FLOAT_OPS, LEG_ANGLES, LEGS, RobotParameters, central_discriminant, rotation_z
from .trajectories import Trajectory

DEFAULT_MAX_CONDITION = 1e3
"""Largest accepted condition number of Q_i and of the robot Jacobian (Frobenius norm)."""

BODIES = ("nut", "cross2", "leg", "cross4")
"""The moving bodies 1-4 of each leg (body 5, the platform, is shared)."""


@dataclass(frozen=True)
class Setup:
    """Constants of one parameter set in the two layouts the engine takes."""

    params: RobotParameters
    legs: tuple[LegConstants, LegConstants, LegConstants]
    stacked: LegConstants
    masses: Masses
    l1: float


def leg_constants(values: Mapping[str, Any], ops: Any = FLOAT_OPS) -> tuple[tuple[LegConstants, ...], Any, tuple]:
    """The engine's leg constants from the scalar parameters ``values`` (by name), with l1 [m]
    (eq. (1)'s central rail position) and leg A's central rod direction w (unit, base frame).

    ``ops`` gives sin, cos and sqrt: plain floats here, CasADi's symbols when the native FMUs'
    build traces this very function (fmu_src/native). The same numbers as
    :attr:`RobotParameters.geometry`, in the layout of :class:`LegConstants`.
    """
    r, l0, l2, h = values["r"], values["l0"], values["l2"], values["h"]
    st, ct = ops.sin(values["theta"]), ops.cos(values["theta"])
    sn, cn = ops.sin(values["nu"]), ops.cos(values["nu"])
    l1 = h * st + (l0 - r * cn) * ct - ops.sqrt(central_discriminant(values, ops))
    # leg A: z1 = (ct, 0, -st), z2 = (-st, 0, -ct), G -> A5 = r (cn, sn, 0)
    shared = (l0, ct, -st, -st, -ct, r * cn, r * sn, l2**2)
    legs = tuple(LegConstants(math.cos(alpha), math.sin(alpha), *shared) for alpha in LEG_ANGLES)
    # the central rod A1 -> A4 over l2, with the nut at A0 - l1 z1 and A4 at G + r (cn, sn, 0)
    w_central = ((r * cn - (l0 - l1 * ct)) / l2, r * sn / l2, (h - l1 * st) / l2)
    return legs, l1, w_central


@lru_cache(maxsize=64)
def setup(params: RobotParameters) -> Setup:
    """Engine constants for ``params`` (cached: a parameter set is immutable)."""
    geometry = params.geometry
    legs, _, _ = leg_constants(params.__dict__)
    stacked = LegConstants(np.array([[leg.cos_a] for leg in legs]), np.array([[leg.sin_a] for leg in legs]),
                           *legs[0][2:])

    def as_tuple(tensor):
        return None if tensor is None else tuple(tuple(float(x) for x in row) for row in tensor)

    rod = geometry.inertia_body.get(3)
    rod_k = None
    if rod is not None:
        k = float(rod[1, 1])
        if np.allclose(rod, np.diag([0.0, k, k]), rtol=0.0, atol=1e-14 * max(k, 1e-300)):
            rod, rod_k = None, k  # the slender rod: a shorter exact formula
    masses = Masses(params.m1, params.m2, params.m3, params.m4, params.mp, params.g, params.l2,
                    as_tuple(geometry.inertia_body.get(2)), as_tuple(rod), as_tuple(geometry.inertia_body.get(4)),
                    rod_k)
    return Setup(params, legs, stacked, masses, geometry.l1)


def _where(time: np.ndarray | None, k: int, offset: int = 0) -> str:
    """Sample ``k`` of ``time``, labelled by its index in the whole motion (``offset`` + k)."""
    return f"t = {time[k]:.6g} s (sample {offset + k})" if time is not None else f"sample {offset + k}"


def solve_motion(params: RobotParameters, position: np.ndarray, velocity: np.ndarray,
                 acceleration: np.ndarray, time: np.ndarray | None = None,
                 max_condition: float = DEFAULT_MAX_CONDITION, offset: int = 0,
                 check: bool = True) -> tuple[Setup, LegMotion]:
    """Run the engine's leg motion on (N, 3) arrays; check workspace, singularities and limits.

    Returns the setup and a :class:`LegMotion` whose fields are (3 legs, N) arrays. ``offset``
    is the index of the first sample in the whole motion (a chunk's start), for the messages.
    ``check`` False leaves the checks to the caller (:func:`motion_problems`), which adds its own
    and raises the earliest of all.
    """
    s = setup(params)
    pos = tuple(np.ascontiguousarray(position[:, j]) for j in range(3))
    vel = tuple(np.ascontiguousarray(velocity[:, j]) for j in range(3))
    acc = tuple(np.ascontiguousarray(acceleration[:, j]) for j in range(3))
    with np.errstate(invalid="ignore", divide="ignore"):
        motion = LegMotion._make(leg_motion(s.stacked, pos, vel, acc, np.sqrt))
    if check:
        raise_earliest(motion_problems(params, motion, time, max_condition, offset))
    return s, motion


def motion_problems(params: RobotParameters, motion: LegMotion, time: np.ndarray | None, max_condition: float,
                    offset: int = 0) -> list[tuple[int, Exception]]:
    """The earliest sample of each kind of refusal of the legs' motion, as (index in the arrays,
    error): out of the workspace or a near-singular Q_i, then a stroke or U-joint angle limit
    (the order in which the single-sample path checks one sample)."""
    problems = []
    found = motion_error(motion.disc, motion.cond, time, max_condition, offset)
    if found is not None:
        problems.append(found)
    found = limit_violation(params, motion.s, motion.rx, motion.ry, motion.rz, time, offset)
    if found is not None:
        problems.append(found)
    return problems


def raise_earliest(problems: list[tuple[int, Exception]]) -> None:
    """Raise the error of the earliest sample among ``problems`` (index, error); at the same
    sample, the first listed."""
    if problems:
        raise min(problems, key=lambda problem: problem[0])[1]


def check_motion(disc: np.ndarray, cond: np.ndarray, time: np.ndarray | None, max_condition: float,
                 offset: int = 0) -> None:
    """Raise for the earliest sample out of the workspace or near a singularity of a leg."""
    found = motion_error(disc, cond, time, max_condition, offset)
    if found is not None:
        raise found[1]


def motion_error(disc: np.ndarray, cond: np.ndarray, time: np.ndarray | None, max_condition: float,
                 offset: int = 0) -> tuple[int, WorkspaceError | SingularityError] | None:
    """The earliest sample out of the workspace or near a singularity of a leg, as (index,
    error), or None."""
    outside = disc < 0.0
    singular = ~(cond <= max_condition) & ~outside
    bad = outside | singular
    if not bad.any():
        return None
    k = int(np.argmax(bad.any(axis=0)))
    if outside[:, k].any():
        leg = LEGS[int(np.argmax(outside[:, k]))]
        return k, WorkspaceError(
            f"pose outside the workspace at {_where(time, k, offset)}: leg {leg} cannot reach the platform"
            f" (inverse geometry has no real solution; discriminant {disc[int(np.argmax(outside[:, k])), k]:.3g} m2)",
            leg=leg, time=None if time is None else float(time[k]))
    i = int(np.argmax(singular[:, k]))
    return k, singularity_error(LEGS[i], float(cond[i, k]), _where(time, k, offset),
                                None if time is None else float(time[k]), max_condition)


def limits_error(params: RobotParameters, s, rx, ry, rz, time, offset: int = 0) -> WorkspaceError | None:
    """The error for the first leg outside its rail's stroke or bending its U-joints past
    ``max_joint_angle``, or None. ``s`` is lambda - l1 and ``r`` the rod A1 -> A4 in the leg's
    frame (the engine's), per leg: sequences of three floats with ``time`` a float (one
    sample), or (3, N) arrays with ``time`` (N,) and the earliest bad sample reported, leg by
    leg at that sample (``offset``: the index of the arrays' first sample in the whole motion)."""
    found = limit_violation(params, s, rx, ry, rz, time, offset)
    return None if found is None else found[1]


def limit_violation(params: RobotParameters, s, rx, ry, rz, time,
                    offset: int = 0) -> tuple[int, WorkspaceError] | None:
    """:func:`limits_error` with the index of the sample it names (0 for a single sample)."""
    if not params.limits_given:
        return None
    geometry = params.geometry
    central = geometry.legs[0].w_central  # in each leg's own frame, every leg's central rod direction
    lam = np.asarray(s, dtype=float) + geometry.l1
    cos = (np.asarray(rx) * central[0] + np.asarray(ry) * central[1] + np.asarray(rz) * central[2]) / params.l2
    angle = np.arccos(np.clip(cos, -1.0, 1.0))
    bad_stroke = (lam < params.stroke_min) | (lam > params.stroke_max)
    bad_angle = angle > params.max_joint_angle
    bad = bad_stroke | bad_angle
    if not bad.any():
        return None
    if bad.ndim == 1:  # one sample: the first leg past a limit
        j = int(np.argmax(bad))
        k, at, lam_j, angle_j, stroke_j = 0, time, float(lam[j]), float(angle[j]), bool(bad_stroke[j])
        where = f"t = {time:.6g} s" if time is not None else "this sample"
    else:  # (3 legs, N): the earliest sample past a limit, then the first leg past one there
        k = int(np.argmax(bad.any(axis=0)))
        j = int(np.argmax(bad[:, k]))
        at = None if time is None else float(time[k])
        lam_j, angle_j, stroke_j = float(lam[j, k]), float(angle[j, k]), bool(bad_stroke[j, k])
        where = _where(time, k, offset)
    if stroke_j:
        stroke = f"[{params.stroke_min:g}, {params.stroke_max:g}] m"
        return k, WorkspaceError(f"pose outside the workspace at {where}: leg {LEGS[j]}'s nut would be at lambda ="
                                 f" {lam_j:.6g} m, outside its rail's stroke {stroke}", leg=LEGS[j], time=at)
    return k, WorkspaceError(f"pose outside the workspace at {where}: leg {LEGS[j]}'s U-joints would bend by"
                             f" {angle_j:.4g} rad, more than max_joint_angle = {params.max_joint_angle:g} rad",
                             leg=LEGS[j], time=at)


def singularity_error(leg: str, condition: float, where: str, time: float | None,
                      max_condition: float) -> SingularityError:
    """The error for a near-singular Q_i of ``leg`` (or the robot Jacobian when leg is None)."""
    what = f"leg {leg}'s connectivity matrix Q_{leg} (eq. 6)" if leg else "the robot Jacobian (actuators lose control)"
    shown = "infinite" if not math.isfinite(condition) else f"{condition:.3g}"
    return SingularityError(
        f"near-singular pose at {where}: {what} has condition number {shown} > {max_condition:.3g}",
        leg=leg, time=time, condition_number=condition)


@dataclass(frozen=True)
class Kinematics:
    """Motion of every body of the robot along a trajectory.

    Per-leg arrays are (N, 3) with legs A, B, C; per-leg vectors are (N, 3, 3) (time, leg,
    component); per-body arrays are (N, 3 legs, 4 bodies, 3), bodies in the order of
    :data:`BODIES` (nut, cross 2, leg rod, cross 4), at each body's centre of mass. Units m, rad,
    s; vectors in base coordinates (z0 down).

    Attributes
    ----------
    lambda_, lambda_dot, lambda_ddot : nut displacement along z1 from the central configuration.
    phi21, phi32 (+ _dot, _ddot) : rotation of cross 2 about z2 relative to the nut, and of the
        leg rod about z3 relative to cross 2, zero in the central configuration (the paper's
        phi43 = phi32 and phi54 = phi21 follow from the translation conditions, eq. 5).
    nut_point : A1 (= A2 = A3), the nut and U-joint 1 centre.
    platform_point : A5 (= A4), the platform joint and U-joint 2 centre.
    z1, z2, z3, w : rail axis, U-joint 1 axes, unit leg direction A1 -> A4 (z4 = -z3, z5 = -z2).
    com_position, com_velocity, com_acceleration, angular_velocity, angular_acceleration :
        per body of every leg.
    """

    trajectory: Trajectory
    lambda_: np.ndarray
    lambda_dot: np.ndarray
    lambda_ddot: np.ndarray
    phi21: np.ndarray
    phi32: np.ndarray
    phi21_dot: np.ndarray
    phi32_dot: np.ndarray
    phi21_ddot: np.ndarray
    phi32_ddot: np.ndarray
    nut_point: np.ndarray
    platform_point: np.ndarray
    z1: np.ndarray
    z2: np.ndarray
    z3: np.ndarray
    w: np.ndarray
    com_position: np.ndarray
    com_velocity: np.ndarray
    com_acceleration: np.ndarray
    angular_velocity: np.ndarray
    angular_acceleration: np.ndarray

    def __getattr__(self, name: str) -> np.ndarray:
        return leg_column(self, name)


def leg_column(result: object, name: str) -> np.ndarray:
    """``result.lambda_dot_B`` -> ``result.lambda_dot[:, 1]``: the CSV/FMU name of one leg's value."""
    base, _, leg = name.rpartition("_")
    if leg in LEGS and base:
        field = "lambda_" if base == "lambda" else base
        try:
            array = getattr(result, field)
        except AttributeError:
            pass
        else:
            return array[:, LEGS.index(leg)]
    raise AttributeError(f"{type(result).__name__!r} object has no attribute {name!r}")


def _vec(x, y, z) -> np.ndarray:
    """(3 legs, N) components -> (N, 3 legs, 3)."""
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1).transpose(1, 0, 2)


def _to_base(c: LegConstants, x, y, z) -> np.ndarray:
    """(3 legs, N) components in each leg's frame -> (N, 3 legs, 3) in base coordinates."""
    return _vec(c.cos_a * x - c.sin_a * y, c.sin_a * x + c.cos_a * y, z)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1)


def kinematics(params: RobotParameters, trajectory: Trajectory,
               max_condition: float = DEFAULT_MAX_CONDITION) -> Kinematics:
    """Inverse kinematics of every body along ``trajectory``.

    Raises
    ------
    WorkspaceError
        At the first sample where a leg cannot reach (naming the leg and the time).
    SingularityError
        At the first sample where some Q_i has condition number above ``max_condition``.
    """
    s, m = solve_motion(params, trajectory.position, trajectory.velocity, trajectory.acceleration,
                        trajectory.time, max_condition)
    return kinematics_from_motion(s, m, trajectory)


def kinematics_from_motion(s: Setup, m: LegMotion, trajectory: Trajectory) -> Kinematics:
    """Assemble :class:`Kinematics` from the engine's stacked leg motion."""
    n = len(trajectory)
    geometry = s.params.geometry
    z1 = np.broadcast_to(np.stack([leg.z1 for leg in geometry.legs]), (n, 3, 3))
    z2 = np.broadcast_to(np.stack([leg.z2 for leg in geometry.legs]), (n, 3, 3))
    c = s.stacked
    z3 = _to_base(c, m.z3x, m.z3y, m.z3z)
    r = _to_base(c, m.rx, m.ry, m.rz)
    w = r / s.params.l2
    lam = s.l1 + m.s
    nut = np.stack([leg.rail_start for leg in geometry.legs])[None] + m.s.T[:, :, None] * z1
    platform_point = nut + r

    # phi21: angle from the central z3 to z3 about z2. phi32: angle about z3 from w_cross, the
    # rod direction that cross 2's rotation alone would give (phi32 = 0), to w.
    z2_legs = np.stack([leg.z2 for leg in geometry.legs])
    z3_0 = np.stack([leg.z3_central for leg in geometry.legs])
    w_0 = np.stack([leg.w_central for leg in geometry.legs])
    phi21 = np.arctan2(_dot(np.cross(z3_0[None], z3), z2), _dot(z3_0[None], z3))
    along_z2 = _dot(w_0, z2_legs)[None, :, None]
    along_b = _dot(w_0, np.cross(z2_legs, z3_0))[None, :, None]
    w_cross = along_z2 * z2 + along_b * np.cross(z2, z3)
    phi32 = np.arctan2(_dot(np.cross(w_cross, w), z3), _dot(w_cross, w))

    lam_dot, lam_ddot = m.lam_dot.T, m.lam_ddot.T
    v_nut = lam_dot[:, :, None] * z1
    a_nut = lam_ddot[:, :, None] * z1
    omega3 = _to_base(c, m.om3x, m.om3y, m.om3z)
    alpha3 = _to_base(c, m.al3x, m.al3y, m.al3z)
    omega2 = m.phi21_dot.T[:, :, None] * z2
    alpha2 = m.phi21_ddot.T[:, :, None] * z2
    v_rod = v_nut + 0.5 * np.cross(omega3, r)
    a_rod = _to_base(c, m.ac3x, m.ac3y, m.ac3z)
    v_g = np.broadcast_to(trajectory.velocity[:, None, :], (n, 3, 3))
    a_g = np.broadcast_to(trajectory.acceleration[:, None, :], (n, 3, 3))
    zero = np.zeros((n, 3, 3))
    return Kinematics(
        trajectory=trajectory,
        lambda_=lam.T, lambda_dot=lam_dot, lambda_ddot=lam_ddot,
        phi21=phi21, phi32=phi32, phi21_dot=m.phi21_dot.T, phi32_dot=m.phi32_dot.T,
        phi21_ddot=m.phi21_ddot.T, phi32_ddot=m.phi32_ddot.T,
        nut_point=nut, platform_point=platform_point, z1=z1, z2=z2, z3=z3, w=w,
        com_position=np.stack([nut, nut, nut + 0.5 * r, platform_point], axis=2),
        com_velocity=np.stack([v_nut, v_nut, v_rod, v_g], axis=2),
        com_acceleration=np.stack([a_nut, a_nut, a_rod, a_g], axis=2),
        angular_velocity=np.stack([zero, omega2, omega3, omega2], axis=2),
        angular_acceleration=np.stack([zero, alpha2, alpha3, alpha2], axis=2),
    )


def body_inertia(params: RobotParameters, kin: Kinematics) -> dict[int, np.ndarray]:
    """Inertia tensors of bodies 2, 3, 4 (keys) of every leg at every sample [kg m^2].

    Each (N, 3 legs, 3, 3), about the body's centre of mass, in base coordinates.

    Leg A's tensor in the central configuration is turned to leg i by R_i, then carried by the
    rotation of the body's frame from the central configuration to the current one.
    """
    geometry = params.geometry
    n = kin.z3.shape[0]
    cross_now = np.stack([kin.z2, kin.z3, np.cross(kin.z2, kin.z3)], axis=-1)  # (N, 3, 3, 3), columns
    rod_now = np.stack([kin.w, kin.z3, np.cross(kin.w, kin.z3)], axis=-1)
    cross_0 = np.stack([np.column_stack([leg.z2, leg.z3_central, np.cross(leg.z2, leg.z3_central)])
                        for leg in geometry.legs])
    rod_0 = np.stack([np.column_stack([leg.w_central, leg.z3_central, np.cross(leg.w_central, leg.z3_central)])
                      for leg in geometry.legs])
    tensors = {}
    for body, now, ref in ((2, cross_now, cross_0), (3, rod_now, rod_0), (4, cross_now, cross_0)):
        base = params.inertia(f"J{body}")
        per_leg = np.stack([rotation_z(leg.alpha) @ base @ rotation_z(leg.alpha).T for leg in geometry.legs])
        rotation = np.einsum("nlij,lkj->nlik", now, ref)  # now @ ref^T
        tensors[body] = np.einsum("nlij,ljk,nlmk->nlim", rotation, per_leg, rotation) if np.any(base) \
            else np.zeros((n, 3, 3, 3))
    return tensors
