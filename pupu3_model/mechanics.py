"""The robot in actuator space: forward kinematics, and ``f10 = M(lambda) lambda_ddot + h``.

What a drive needs to feel the robot. From the nut positions ``lambda`` [m] the forward
kinematics finds the platform pose (Newton's method on the legs' closure equations
``|A5_i(G) - A1_i(lambda_i)|^2 = l2^2``, started from the central configuration or a given
guess, and checked against the inverse geometry so that the branch is the one continuous with the
central configuration). Differentiating the closure once and twice gives, with
``d_i = A5_i - A1_i``:

    lambda_dot_i  = d_i . v / (d_i . z1_i)                                 (J v)
    lambda_ddot_i = (d_i . a + |v - lambda_dot_i z1_i|^2) / (d_i . z1_i)    (J a + q)

so the platform's velocity and acceleration follow from the nuts' by solving with J. The
actuator forces of the paper's inverse dynamics (eq. 15) are affine in the accelerations, so
at a pose and velocity

    h        = f10 at lambda_ddot = 0                  (gravity, Coriolis and centripetal terms)
    M[:, k]  = f10 at lambda_ddot = e_k  -  h          (the actuator-space mass matrix)

each column from the same virtual-work recursion (four evaluations), so that
``M lambda_ddot + h`` equals the inverse dynamics to rounding. M is symmetric positive definite
(the kinetic energy is ``1/2 lambda_dot^T M lambda_dot``); the tests check both facts
independently.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from .dynamics import FORCE_FAMILIES, KINEMATIC_FAMILIES, InverseDynamicsModel, inverse_dynamics
from .errors import SingularityError, WorkspaceError
from .kinematics import DEFAULT_MAX_CONDITION, leg_constants
from .parameters import FLOAT_OPS, LEGS, RobotParameters
from .trajectories import MOTION_INPUTS, Trajectory

NUT_INPUTS: tuple[str, ...] = tuple(f"{family}_{leg}" for family in KINEMATIC_FAMILIES for leg in LEGS)
"""The nut motions that set the robot's state in actuator space: lambda, lambda_dot and
lambda_ddot of legs A, B, C (the mechanics FMU's inputs, in this order)."""
MASS_OUTPUTS: tuple[str, ...] = tuple(f"mass_{row}{col}" for row in LEGS for col in LEGS)
"""The actuator-space mass matrix M by entry, row-major (row: the leg whose force, column: the
leg whose acceleration)."""
BIAS_OUTPUTS: tuple[str, ...] = tuple(f"bias_{leg}" for leg in LEGS)
COUPLING_INPUTS: tuple[str, ...] = tuple(f"{family}_{leg}" for family in ("lambda_ddot_free", "lambda_ddot_per_newton",
                                                                          "load_mass") for leg in LEGS)
"""What the drives say of the coming step (:func:`coupled_nut_forces`'s ``free``, ``per_newton``
and ``carried``), legs A, B, C each: the mechanics FMU's inputs after the nut motions."""
MECHANICS_INPUTS: tuple[str, ...] = (*NUT_INPUTS, *COUPLING_INPUTS)
"""The mechanics FMU's inputs, in order."""
COUPLED_OUTPUTS: tuple[str, ...] = tuple(f"f_load_{leg}" for leg in LEGS)
"""The forces each drive must receive over the coming step (:func:`coupled_nut_forces`)."""
MECHANICS_OUTPUTS: tuple[str, ...] = (*MOTION_INPUTS, *(f"{family}_{leg}" for family in FORCE_FAMILIES for leg in LEGS),
                                      *MASS_OUTPUTS, *BIAS_OUTPUTS, *COUPLED_OUTPUTS)
"""The mechanics FMU's outputs, in order: the platform's motion, the forces of that actual motion,
M, h, and the forces the drives must receive over the coming step."""
_NEWTON_TOLERANCE = 1e-13  # m: the pose's Newton step at convergence
_NEWTON_ITERATIONS = 50


@dataclass(frozen=True)
class ActuatorState:
    """The robot at one instant, seen from the actuators (one sample).

    ``position``, ``velocity``, ``acceleration``: the platform centre G [m, m/s, m/s^2], base
    frame; ``mass_matrix`` M [kg], 3 x 3 nested tuples, legs A, B, C; ``bias`` h [N];
    ``f10`` [N] the actuator forces of the given nut accelerations, ``M lambda_ddot + h``.
    """

    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    acceleration: tuple[float, float, float]
    mass_matrix: tuple[tuple[float, float, float], ...]
    bias: tuple[float, float, float]
    f10: tuple[float, float, float]


def _solve3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.linalg.solve(a, b[..., None])[..., 0]


def cramer_terms(rows, rhs):
    """(x, det) with rows . x = rhs for a 3 x 3 system, by Cramer's rule; x is not finite when
    det is 0. Plain arithmetic: floats, or CasADi's symbols in the native FMUs' build."""
    (a, b, c), (d, e, f), (g, h, i) = rows
    co0, co1, co2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * co0 + b * co1 + c * co2
    r0, r1, r2 = rhs
    inv = 1.0 / det if det.__class__ is not float or det != 0.0 else float("inf")
    return ((r0 * co0 + r1 * (c * h - b * i) + r2 * (b * f - c * e)) * inv,
            (r0 * co1 + r1 * (a * i - c * g) + r2 * (c * d - a * f)) * inv,
            (r0 * co2 + r1 * (b * g - a * h) + r2 * (a * e - b * d)) * inv), det


def _cramer(rows, rhs):
    """x with rows . x = rhs for a 3 x 3 system in plain floats (None when singular)."""
    x, det = cramer_terms(rows, rhs)
    return None if det == 0.0 or det != det else x


def closure_legs(values, ops=FLOAT_OPS) -> tuple:
    """Per leg, (b_i, z1_i) in the base frame with d_i = G + b_i - lambda_i z1_i = A5_i - A1_i:
    b_i = G->A5_i - A0_i + l1 z1_i. From the scalar parameters ``values`` (by name), through
    :func:`pupu3_model.kinematics.leg_constants` (each leg's constants turned by alpha_i)."""
    legs, l1, _ = leg_constants(values, ops)
    out = []
    for c in legs:
        vx, vy, vz = c.rpx - c.l0 + l1 * c.z1x, c.rpy, l1 * c.z1z  # in the leg's frame
        out.append(((c.cos_a * vx - c.sin_a * vy, c.sin_a * vx + c.cos_a * vy, vz),
                    (c.cos_a * c.z1x, c.sin_a * c.z1x, c.z1z)))
    return tuple(out)


def leg_closures(legs, lam, position) -> list:
    """Per leg, (d_i, d_i . z1_i): d_i = A5_i - A1_i at the nut positions ``lam`` [m] and the
    platform ``position`` [m]; ``legs`` from :func:`closure_legs`. Plain arithmetic."""
    x, y, z = position
    out = []
    for ((bx, by, bz), (ux, uy, uz)), s in zip(legs, lam, strict=True):
        d = (x + bx - s * ux, y + by - s * uy, z + bz - s * uz)
        out.append((d, d[0] * ux + d[1] * uy + d[2] * uz))
    return out


def newton_step(legs, l2_sq, lam, position):
    """(step, det): Newton's step on the closure equations |d_i|^2 = l2^2 at ``position``
    (subtract it), and the determinant of their Jacobian 2 d_i^T."""
    closure = leg_closures(legs, lam, position)
    rows = [(2.0 * d[0], 2.0 * d[1], 2.0 * d[2]) for d, _ in closure]
    return cramer_terms(rows, [d[0] * d[0] + d[1] * d[1] + d[2] * d[2] - l2_sq for d, _ in closure])


def platform_rates(legs, lam, lam_dot, nut_accelerations, position, solve=_cramer):
    """(v, [a...], rows): v = J^-1 lambda_dot and a = J^-1 (lambda_ddot - q) for each of
    ``nut_accelerations``, with J's rows d_i / (d_i . z1_i) and q_i = |v - lambda_dot_i z1_i|^2 /
    (d_i . z1_i) (the module docstring). ``solve(rows, rhs)`` solves with J: :func:`_cramer`
    (None when J is singular), or the native build's symbolic solve. v is None when J is singular."""
    closure = leg_closures(legs, lam, position)
    rows = [(d[0] / along, d[1] / along, d[2] / along) for d, along in closure]
    velocity = solve(rows, lam_dot)
    if velocity is None:
        return None, [], rows
    q = []
    for ((_, along), (_, (ux, uy, uz)), s) in zip(closure, legs, lam_dot, strict=True):
        sx, sy, sz = velocity[0] - s * ux, velocity[1] - s * uy, velocity[2] - s * uz
        q.append((sx * sx + sy * sy + sz * sz) / along)
    accelerations = [solve(rows, [a - b for a, b in zip(acc, q, strict=True)]) for acc in nut_accelerations]
    return velocity, accelerations, rows


class ActuatorSpaceModel:
    """Forward kinematics and actuator-space dynamics of one sample at a time, in plain floats
    (the co-simulation's per-step path; :func:`actuator_dynamics` is the vectorized one).

    Parameters
    ----------
    params : the robot.
    max_condition : the singularity threshold of the inverse dynamics (a Frobenius condition
        number), applied to every evaluation.
    """

    def __init__(self, params: RobotParameters, max_condition: float = DEFAULT_MAX_CONDITION):
        self.params = params
        self.inverse = InverseDynamicsModel(params, max_condition)
        self._l2_sq = params.l2**2
        self._legs = closure_legs(params.__dict__)
        self._central = (0.0, 0.0, params.h)

    # ------------------------------------------------------------------ kinematics
    def forward_kinematics(self, lam, guess=None, time: float | None = None, check: bool = True):
        """Platform position G [m] with the nuts at ``lam`` [m] (legs A, B, C).

        ``guess`` [m] starts Newton's method (default: the central configuration). The pose must
        lie on the working branch of every leg (``d_i . z1_i < 0``); ``check`` also confirms it
        against the inverse geometry, an extra evaluation a caller continuing from a checked pose
        may leave out. Raises :class:`WorkspaceError` when no pose of the working branch
        exists for these nut positions.
        """
        lam = tuple(float(v) for v in lam)
        x, y, z = self._central if guess is None else (float(guess[0]), float(guess[1]), float(guess[2]))
        l2_sq = self._l2_sq
        legs = self._legs
        for _ in range(_NEWTON_ITERATIONS):
            step, det = newton_step(legs, l2_sq, lam, (x, y, z))
            if det == 0.0 or det != det:
                break
            x, y, z = x - step[0], y - step[1], z - step[2]
            if not (abs(step[0]) < _NEWTON_TOLERANCE and abs(step[1]) < _NEWTON_TOLERANCE
                    and abs(step[2]) < _NEWTON_TOLERANCE):
                if x != x or abs(x) + abs(y) + abs(z) > 1e6:  # diverged
                    break
                continue
            # the working branch of the inverse geometry has d_i . z1_i = -sqrt(discriminant) < 0 on every leg
            if not all(along < 0.0 for _, along in leg_closures(legs, lam, (x, y, z))):
                break
            if not check:
                return (x, y, z)
            back = self.inverse.evaluate_tuple((x, y, z), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), time)[:3]
            if max(abs(b - v) for b, v in zip(back, lam, strict=True)) < 1e-9:
                return (x, y, z)
            break  # converged onto the other branch of some leg
        where = f"t = {time:.6g} s" if time is not None else "this sample"
        raise WorkspaceError(
            f"nut positions outside the workspace at {where}: no platform pose has lambda ="
            f" ({lam[0]:.6g}, {lam[1]:.6g}, {lam[2]:.6g}) m", time=time)

    def platform_motion(self, lam, lam_dot, lam_ddot, guess=None, time: float | None = None, check: bool = True):
        """Platform position, velocity and acceleration [m, m/s, m/s^2] from the nuts' motion."""
        position = self.forward_kinematics(lam, guess, time, check)
        velocity, acceleration, _ = self._rates(lam, lam_dot, (lam_ddot,), position, time)
        return position, velocity, acceleration[0]

    def _rates(self, lam, lam_dot, nut_accelerations, position, time):
        """:func:`platform_rates`, refusing a singular Jacobian."""
        velocity, accelerations, rows = platform_rates(self._legs, lam, [float(v) for v in lam_dot],
                                                       [[float(a) for a in acc] for acc in nut_accelerations],
                                                       position)
        if velocity is None:
            where = f"t = {time:.6g} s" if time is not None else "this sample"
            raise SingularityError(f"singular robot Jacobian at {where}: the platform's velocity is not defined by"
                                   " the nuts'", time=time)
        return velocity, accelerations, rows

    # ------------------------------------------------------------------ dynamics
    def state(self, lam, lam_dot, lam_ddot=(0.0, 0.0, 0.0), guess=None, time: float | None = None,
              check: bool = True) -> ActuatorState:
        """Pose, M, h and f10 = M lambda_ddot + h at the nut motion (``lam`` [m], ``lam_dot``
        [m/s], ``lam_ddot`` [m/s^2])."""
        return self.state_and_forces(lam, lam_dot, lam_ddot, guess, time, check)[0]

    def state_and_forces(self, lam, lam_dot, lam_ddot=(0.0, 0.0, 0.0), guess=None, time: float | None = None,
                         check: bool = True) -> tuple[ActuatorState, tuple[float, ...]]:
        """:meth:`state`, and the actuator and joint forces f10 .. f54 of that motion (15 [N], A, B, C
        per family: the inverse dynamics' outputs 9 to 23). Every force is affine in the nut
        accelerations, so all come from the four evaluations that give M and h."""
        position = self.forward_kinematics(lam, guess, time, check)
        units = ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        velocity, accelerations, _ = self._rates(lam, lam_dot, (*units, lam_ddot), position, time)
        forces = [self.inverse.evaluate_tuple(position, velocity, accelerations[m], time)[9:24] for m in range(4)]
        bias = forces[0][0:3]
        mass = tuple(tuple(forces[k + 1][i] - bias[i] for k in range(3)) for i in range(3))
        lam_ddot = tuple(float(v) for v in lam_ddot)
        base, per_acceleration = forces[0], forces[1:4]
        actual = tuple(base[n] + sum((per_acceleration[k][n] - base[n]) * lam_ddot[k] for k in range(3))
                       for n in range(15))
        state = ActuatorState(position=tuple(position), velocity=tuple(velocity), acceleration=tuple(accelerations[4]),
                              mass_matrix=mass, bias=tuple(bias), f10=actual[0:3])
        return state, actual


@dataclass(frozen=True)
class ActuatorDynamics:
    """Actuator-space dynamics along a sampled nut motion: ``mass_matrix`` (N, 3, 3) [kg], ``bias``
    (N, 3) [N], the platform's ``trajectory`` (positions, velocities, accelerations of G), and
    ``f10`` (N, 3) [N] = M lambda_ddot + h."""

    trajectory: Trajectory
    mass_matrix: np.ndarray
    bias: np.ndarray
    f10: np.ndarray


def actuator_dynamics(params: RobotParameters, time, lam, lam_dot, lam_ddot,
                      max_condition: float = DEFAULT_MAX_CONDITION) -> ActuatorDynamics:
    """:meth:`ActuatorSpaceModel.state` over N samples, vectorized: nut motions (N, 3) [m, m/s,
    m/s^2] at ``time`` (N,) [s]. Forward kinematics by Newton's method on all samples at once."""
    time = np.asarray(time, dtype=float)
    lam, lam_dot, lam_ddot = (np.asarray(a, dtype=float).reshape(-1, 3) for a in (lam, lam_dot, lam_ddot))
    n = len(time)
    z1 = np.stack([leg.z1 for leg in params.geometry.legs])
    position, d, found = _closure_poses(params, lam)
    if not found.all():  # no pose of the working branch: the nuts are where no platform can be
        _refuse(time, lam, int(np.argmax(~found)))
    along = np.einsum("nij,ij->ni", d, z1)
    jac = d / along[:, :, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        velocity = _solve3(jac, lam_dot)
        slip = velocity[:, None, :] - lam_dot[:, :, None] * z1[None]
        q = np.einsum("nij,nij->ni", slip, slip) / along
    unit = np.concatenate([-q[None], np.eye(3)[:, None, :] - q[None]], axis=0)  # (4, N, 3) nut accelerations
    accelerations = np.stack([_solve3(jac, unit[m]) for m in range(4)])  # (4, N, 3) platform accelerations
    stacked = Trajectory(np.arange(4 * n, dtype=float), np.tile(position, (4, 1)), np.tile(velocity, (4, 1)),
                         accelerations.reshape(4 * n, 3), name="actuator space")
    try:
        forces = inverse_dynamics(params, stacked, max_condition=max_condition)
    except (WorkspaceError, SingularityError) as error:  # say it at the caller's time, not the stack's
        k = int(error.time) % n if error.time is not None else 0
        message = re.sub(r"t = \S+ s( \(sample \d+\))?", f"t = {time[k]:.6g} s (sample {k})", str(error), count=1)
        raise type(error)(message, leg=error.leg, time=float(time[k])) from None
    bad = ~(np.abs(forces.lambda_[:n] - lam) < 1e-9).all(axis=1)
    if bad.any():  # converged onto the other branch of some leg
        _refuse(time, lam, int(np.argmax(bad)))
    f10 = forces.f10.reshape(4, n, 3)
    bias = f10[0]
    mass = np.stack([f10[k + 1] - bias for k in range(3)], axis=-1)  # (N, 3, 3): columns per unit acceleration
    acceleration = accelerations[0] + _solve3(jac, lam_ddot)
    return ActuatorDynamics(trajectory=Trajectory(time, position, velocity, acceleration, name="nut motion"),
                            mass_matrix=mass, bias=bias, f10=np.einsum("nij,nj->ni", mass, lam_ddot) + bias)


def _closure_poses(params: RobotParameters, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Newton's method on the closure equations of N samples at once (the module docstring):
    (the poses G (N, 3) [m], d_i = A5_i - A1_i (N, 3 legs, 3) [m], whether each sample closed on
    the working branch of every leg, d_i . z1_i < 0)."""
    lam = np.asarray(lam, dtype=float).reshape(-1, 3)
    geometry = params.geometry
    rails = np.stack([leg.rail_start for leg in geometry.legs])  # (3, 3): A0 per leg
    z1 = np.stack([leg.z1 for leg in geometry.legs])
    offsets = np.stack([leg.platform_offset for leg in geometry.legs])
    position = np.broadcast_to(np.array([0.0, 0.0, params.h]), (len(lam), 3)).copy()
    nuts = rails[None] + (lam - geometry.l1)[:, :, None] * z1[None]  # (N, 3 legs, 3)
    for _ in range(_NEWTON_ITERATIONS):
        d = position[:, None, :] + offsets[None] - nuts
        residual = np.einsum("nij,nij->ni", d, d) - params.l2**2
        with np.errstate(invalid="ignore", divide="ignore"):
            try:
                step = _solve3(2.0 * d, residual)
            except np.linalg.LinAlgError:
                break
        position = position - step
        if np.all(np.abs(step) < _NEWTON_TOLERANCE):
            break
    d = position[:, None, :] + offsets[None] - nuts
    with np.errstate(invalid="ignore"):
        closed = (np.abs(np.einsum("nij,nij->ni", d, d) - params.l2**2) < 1e-9).all(axis=1)
        found = closed & (np.einsum("nij,ij->ni", d, z1) < 0.0).all(axis=1)
    return position, d, found


@dataclass(frozen=True)
class PlatformPoses:
    """The platform's poses from the nut positions (:func:`platform_poses`): ``position`` (N, 3)
    [m] of G in the base frame, and ``condition`` (N, 3 legs) the Frobenius condition number of
    each leg's Q_i there, which the inverse dynamics refuses above its ``max_condition``."""

    position: np.ndarray
    condition: np.ndarray


def platform_poses(params: RobotParameters, lam, time=None, position=None) -> PlatformPoses:
    """Forward kinematics of N samples at once: the platform centre G with the nuts at ``lam``
    (N, 3) [m] (legs A, B, C), on the working branch continuous with the central configuration
    (:meth:`ActuatorSpaceModel.forward_kinematics`, vectorized), and how near a singularity each
    leg is there. Nothing but the pose's existence is checked (no stroke, joint-angle or
    condition limit: a co-simulation reports those, :mod:`pupu3.cosim.summary`). Raises
    :class:`WorkspaceError` at the first sample (of ``time`` (N,) [s], if given) where no such
    pose exists. ``position`` (N, 3) [m]: the poses already found (the ensemble's mechanics, step
    by step), which are then only checked against ``lam``, not solved for again."""
    from .kinematics import solve_motion

    lam = np.asarray(lam, dtype=float).reshape(-1, 3)
    time = np.arange(len(lam), dtype=float) if time is None else np.asarray(time, dtype=float)
    if position is None:
        position, _, found = _closure_poses(params, lam)
        if not found.all():
            _refuse(time, lam, int(np.argmax(~found)))
    position = np.asarray(position, dtype=float).reshape(-1, 3)
    rest = np.zeros_like(position)
    setup, motion = solve_motion(params, position, rest, rest, time, check=False)
    with np.errstate(invalid="ignore"):
        bad = ~(np.abs(setup.l1 + motion.s.T - lam) < 1e-9).all(axis=1)
    if bad.any():  # converged onto the other branch of some leg
        _refuse(time, lam, int(np.argmax(bad)))
    return PlatformPoses(position=position, condition=np.asarray(motion.cond).T)


def carried_masses(mass_matrix) -> tuple[float, float, float]:
    """[kg] per leg, the mass its nut carries when the three nuts accelerate alike: the row sums
    of M, within [0, M_jj]. The coupled co-simulation lets each drive integrate this share of
    the robot inside its own step (``Drive.step``'s ``load_mass``): a start from rest and a
    motion along the robot's axis accelerate the nuts alike, so within a step the force left to
    exchange then hardly changes (docs/drives.md)."""
    return tuple(min(max(sum(row), 0.0), row[j]) for j, row in enumerate(mass_matrix))


def coupled_nut_forces(mass, bias, carried, free, per_newton) -> tuple[float, float, float]:
    """The forces [N] the three drives must receive over the coming step, beyond their carried
    masses, so that the rigid robot and the drives agree on the step's nut accelerations.

    Each drive j integrates ``carried[j]`` [kg] itself (``Drive.step``'s ``load_mass``) and
    answers a force r_j held over the step with the mean nut acceleration a_j = ``free[j]`` +
    ``per_newton[j]`` r_j [m/s^2, m/s^2/N] (its interface Jacobian, ``Drive.coupling_prediction``).
    The robot asks f10 = M a + h (``mass`` M [kg] row by row, as MASS_OUTPUTS, and ``bias`` h
    [N], at the step's start), of
    which the drive already gives ``carried`` a, so r = (M - diag(carried)) a + h. Both together:

        (I - (M - diag(carried)) diag(per_newton)) r = (M - diag(carried)) free + h,

    solved by Cramer's rule. The drives' accelerations and the robot's forces then agree over
    each step (an implicit coupling), however small the drives' own inertia against the robot's.
    """
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = mass  # written out: once a step, in floats
    m00, m11, m22 = m00 - carried[0], m11 - carried[1], m22 - carried[2]
    a0, a1, a2 = free
    s0, s1, s2 = per_newton
    rows = ((1.0 - m00 * s0, -m01 * s1, -m02 * s2), (-m10 * s0, 1.0 - m11 * s1, -m12 * s2),
            (-m20 * s0, -m21 * s1, 1.0 - m22 * s2))
    rhs = (m00 * a0 + m01 * a1 + m02 * a2 + bias[0], m10 * a0 + m11 * a1 + m12 * a2 + bias[1],
           m20 * a0 + m21 * a1 + m22 * a2 + bias[2])
    forces, _ = cramer_terms(rows, rhs)  # not finite when singular: the caller says so
    return forces


def _refuse(time: np.ndarray, lam: np.ndarray, k: int):
    raise WorkspaceError(f"nut positions outside the workspace at t = {time[k]:.6g} s (sample {k}): no"
                         f" platform pose has lambda = ({', '.join(f'{v:.6g}' for v in lam[k])}) m",
                         time=float(time[k]))


__all__ = [
    "BIAS_OUTPUTS",
    "COUPLED_OUTPUTS",
    "COUPLING_INPUTS",
    "MASS_OUTPUTS",
    "MECHANICS_INPUTS",
    "MECHANICS_OUTPUTS",
    "NUT_INPUTS",
    "ActuatorDynamics",
    "ActuatorSpaceModel",
    "ActuatorState",
    "PlatformPoses",
    "actuator_dynamics",
    "carried_masses",
    "coupled_nut_forces",
    "platform_poses",
]
