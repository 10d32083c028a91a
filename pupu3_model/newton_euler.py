"""Newton-Euler inverse dynamics: every joint reaction of the 13 moving bodies.

Free-body equations of the 4 bodies of each leg and the platform (13 x 6 = 78 equations) with
every joint reaction unknown: per leg the prismatic joint's full force and moment (its force
along z1 is the actuator force f10), and at each revolute joint k = 2..5 the full force and the
two moment components perpendicular to its axis (frictionless: none along it). 3 x (6 + 4 x 5)
= 78 unknowns: one 78 x 78 linear system per sample, solved in batches.

This is an independent formulation of the dynamics (it shares only the kinematics with the
virtual-work recursion of :mod:`pupu3_model.dynamics`), and a feature in its own right: it gives
the complete reaction of every joint, the load a designer needs to dimension the bearings,
which the paper's method does not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .dynamics import FORCE_FAMILIES
from .kinematics import DEFAULT_MAX_CONDITION, Kinematics, body_inertia, kinematics, leg_column
from .parameters import RobotParameters
from .trajectories import Trajectory

JOINTS = ("P1", "U1a", "U1b", "U2a", "U2b")
"""Joints 1..5 of each leg: the prismatic joint (nut on rail), U-joint 1's axes z2 and z3,
U-joint 2's axes z4 and z5."""

_UNKNOWNS_PER_LEG = 26
_ROWS_PER_LEG = 24
_CHUNK = 1024


@dataclass(frozen=True)
class JointReactions:
    """Complete joint reactions along a trajectory.

    ``force`` and ``moment`` have shape (N, 3 legs, 5 joints, 3) in base coordinates [N, N m]:
    the force and moment that body k-1 exerts on body k at joint k (body 0 is the base, body 5
    the platform), moments about the joint centre (A1 for joints 1-3, A5 for joints 4-5).
    ``f10 .. f54`` (N, 3) are their components along the joint axes, with the signs of the
    virtual-work outputs; ``f10_A`` and the like are attributes too.
    """

    kinematics: Kinematics
    force: np.ndarray
    moment: np.ndarray
    axes: np.ndarray  # (N, 3, 5, 3): z1, z2, z3, z4 = -z3, z5 = -z2

    def axial(self, joint: int) -> np.ndarray:
        """Component along the axis of joint ``joint`` (1..5) of the force at it, (N, 3) [N]."""
        return np.einsum("nlk,nlk->nl", self.force[:, :, joint - 1], self.axes[:, :, joint - 1])

    def __getattr__(self, name: str) -> np.ndarray:
        if name in FORCE_FAMILIES:
            return self.axial(FORCE_FAMILIES.index(name) + 1)
        return leg_column(self, name)


def _skew(v: np.ndarray) -> np.ndarray:
    """[v]x for v of shape (..., 3): (..., 3, 3) with [v]x u = v x u."""
    out = np.zeros((*v.shape, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def newton_euler(params: RobotParameters, trajectory: Trajectory,
                 max_condition: float = DEFAULT_MAX_CONDITION) -> JointReactions:
    """Solve the 78 x 78 Newton-Euler system at every sample of ``trajectory``.

    Raises the same WorkspaceError / SingularityError as the kinematics.
    """
    kin = kinematics(params, trajectory, max_condition)
    n = len(trajectory)
    geometry = params.geometry
    g_vec = np.array([0.0, 0.0, params.g])
    masses = (params.m1, params.m2, params.m3, params.m4)
    tensors = body_inertia(params, kin)

    z1, z2, z3, w = kin.z1, kin.z2, kin.z3, kin.w
    r = kin.platform_point - kin.nut_point
    # moment bases perpendicular to each revolute axis (z2 and z5 = -z2 share one, z3 and z4 too)
    basis_2 = np.stack([z1, np.cross(z2, z1)], axis=-1)  # (N, 3, 3, 2)
    basis_3 = np.stack([w, np.cross(z3, w)], axis=-1)
    offsets = np.stack([leg.platform_offset for leg in geometry.legs])  # A5 - G, (3, 3)

    # right-hand sides: m a_C - m g (force rows), I alpha + omega x I omega (moment rows)
    rhs = np.zeros((n, 78))
    acc, om, al = kin.com_acceleration, kin.angular_velocity, kin.angular_acceleration
    for i in range(3):
        for k in range(4):
            row = _ROWS_PER_LEG * i + 6 * k
            rhs[:, row:row + 3] = masses[k] * (acc[:, i, k] - g_vec)
            if k + 1 in tensors:
                tensor = tensors[k + 1][:, i]
                spin = om[:, i, k]
                rhs[:, row + 3:row + 6] = (np.einsum("nij,nj->ni", tensor, al[:, i, k])
                                           + np.cross(spin, np.einsum("nij,nj->ni", tensor, spin)))
    rhs[:, 72:75] = params.mp * (trajectory.acceleration - g_vec)

    force = np.empty((n, 3, 5, 3))
    moment = np.empty((n, 3, 5, 3))
    eye = np.eye(3)
    for start in range(0, n, _CHUNK):
        part = slice(start, min(start + _CHUNK, n))
        m = part.stop - part.start
        a = np.zeros((m, 78, 78))
        for i in range(3):
            o, ro = _UNKNOWNS_PER_LEG * i, _ROWS_PER_LEG * i
            e2, e3 = basis_2[part, i], basis_3[part, i]
            half_r = _skew(0.5 * r[part, i])
            # body 1, nut: f1 - f2 = ..., n1 - n2 = 0 (all forces act at A1)
            a[:, ro:ro + 3, o:o + 3] = eye
            a[:, ro:ro + 3, o + 6:o + 9] = -eye
            a[:, ro + 3:ro + 6, o + 3:o + 6] = eye
            a[:, ro + 3:ro + 6, o + 9:o + 11] = -e2
            # body 2, cross of U-joint 1 (centre A1)
            a[:, ro + 6:ro + 9, o + 6:o + 9] = eye
            a[:, ro + 6:ro + 9, o + 11:o + 14] = -eye
            a[:, ro + 9:ro + 12, o + 9:o + 11] = e2
            a[:, ro + 9:ro + 12, o + 14:o + 16] = -e3
            # body 3, leg rod: moments about its centre A1 + r/2
            a[:, ro + 12:ro + 15, o + 11:o + 14] = eye
            a[:, ro + 12:ro + 15, o + 16:o + 19] = -eye
            a[:, ro + 15:ro + 18, o + 14:o + 16] = e3
            a[:, ro + 15:ro + 18, o + 19:o + 21] = -e3
            a[:, ro + 15:ro + 18, o + 11:o + 14] = -half_r  # (A1 - C3) x f3
            a[:, ro + 15:ro + 18, o + 16:o + 19] = -half_r  # -(A4 - C3) x f4
            # body 4, cross of U-joint 2 (centre A4 = A5)
            a[:, ro + 18:ro + 21, o + 16:o + 19] = eye
            a[:, ro + 18:ro + 21, o + 21:o + 24] = -eye
            a[:, ro + 21:ro + 24, o + 19:o + 21] = e3
            a[:, ro + 21:ro + 24, o + 24:o + 26] = -e2
            # platform: sum of f5 and of (A5 - G) x f5 + n5
            a[:, 72:75, o + 21:o + 24] = eye
            a[:, 75:78, o + 21:o + 24] = _skew(offsets[i])
            a[:, 75:78, o + 24:o + 26] = e2
        x = np.linalg.solve(a, rhs[part, :, None])[..., 0]
        for i in range(3):
            o = _UNKNOWNS_PER_LEG * i
            e2, e3 = basis_2[part, i], basis_3[part, i]
            force[part, i, 0] = x[:, o:o + 3]
            moment[part, i, 0] = x[:, o + 3:o + 6]
            for joint, (col_f, col_m, basis) in enumerate(
                    ((o + 6, o + 9, e2), (o + 11, o + 14, e3), (o + 16, o + 19, e3), (o + 21, o + 24, e2)), start=1):
                force[part, i, joint] = x[:, col_f:col_f + 3]
                moment[part, i, joint] = np.einsum("nij,nj->ni", basis, x[:, col_m:col_m + 2])
    axes = np.stack([z1, z2, z3, -z3, -z2], axis=2)
    return JointReactions(kinematics=kin, force=force, moment=moment, axes=axes)
