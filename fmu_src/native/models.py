"""The models of the native FMUs, traced from the project's own Python with CasADi.

Each function here runs the very code the Python FMUs and the rest of pupu3 run
(``pupu3_model._engine``, ``kinematics.leg_constants``, ``parameters.scalar_rules``), but on
CasADi's symbolic scalars (SX) instead of floats, and returns a :class:`TracedModel`: CasADi
functions from the parameters and inputs to the outputs, and the checks the FMU makes before
it accepts them, each with the message the C glue prints when it fails. A change to those
Python functions changes the native FMU at its next build.

Only structure may differ between the traced and the float paths: the FMUs' robot has the
documented default inertias (a slender-rod leg, point-mass crosses), as the Python FMUs have.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import reduce
from types import SimpleNamespace

import casadi as ca

from pupu3_model import MOTION_INPUTS, OUTPUT_COLUMNS, RobotParameters
from pupu3_model._engine import Masses, leg_forces, leg_motion, platform_forces
from pupu3_model.kinematics import DEFAULT_MAX_CONDITION, leg_constants
from pupu3_model.parameters import LEGS, central_discriminant, scalar_rules
from pupu3_model.trajectories import MOTION_BOUNDS

SYMBOLIC_OPS = SimpleNamespace(sqrt=ca.sqrt, sin=ca.sin, cos=ca.cos,
                               all_of=lambda *conditions: reduce(ca.logic_and, conditions))
"""The operations of ``pupu3_model.parameters.FLOAT_OPS``, on CasADi's symbols."""

MAX_CHECK_VALUES = 4
"""The most numbers one check's message prints (the C glue passes that many to snprintf)."""

DISCARD, ERROR = 2, 3  # fmi2Status / fmi3Status codes


@dataclass(frozen=True)
class Check:
    """One condition the FMU needs; when ``ok`` is false it refuses with ``status`` and logs
    ``message % values`` (printf formats for doubles only)."""

    ok: ca.SX
    message: str
    values: tuple
    status: int = DISCARD


@dataclass(frozen=True)
class TracedModel:
    """A direct-feedthrough model: ``outputs, new_state = f(parameters, inputs, state)``, accepted
    when every check of ``parameter_checks`` (on the parameters alone) and of ``checks`` holds;
    the state (``states`` numbers, from ``start`` after a reset) moves on with each accepted
    evaluation."""

    parameters: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    states: int
    evaluate: ca.Function  # (p, u, x) -> (y, x_new, ok, values)
    validate: ca.Function  # (p) -> (ok, values)
    start: ca.Function  # (p) -> x
    checks: tuple[Check, ...]
    parameter_checks: tuple[Check, ...]


def _check_function(name: str, arguments: list, checks: tuple[Check, ...], outputs: list) -> ca.Function:
    ok = ca.vertcat(*(ca.SX(1.0) * c.ok for c in checks)) if checks else ca.SX(0, 1)
    values = []
    for c in checks:
        if len(c.values) > MAX_CHECK_VALUES or c.message.count("%") != len(c.values):
            raise ValueError(f"check {c.message!r}: its message must print its {len(c.values)} values")
        values += [ca.SX(v) if isinstance(v, float) else v for v in c.values]
        values += [ca.SX(0.0)] * (MAX_CHECK_VALUES - len(c.values))
    return ca.Function(name, arguments, [*outputs, ok, ca.vertcat(*values) if values else ca.SX(0, 1)])


def robot_parameter_checks(values: dict) -> tuple[Check, ...]:
    """The FMUs' robot parameters (``RobotParameters.scalars()``): the rules of
    :func:`pupu3_model.parameters.scalar_rules`, the central configuration and the limits."""
    checks = [Check(ok, f"invalid parameters: {message}", (value,), ERROR)
              for ok, message, value in scalar_rules(values, SYMBOLIC_OPS)]
    disc = central_discriminant(values, SYMBOLIC_OPS)
    checks.append(Check(disc > 0.0, "invalid parameters: no central configuration: eq. (1) needs l2^2 >"
                        " (h cos theta - (l0 - r cos nu) sin theta)^2 + (r sin nu)^2, short by %.6g m2 (make l2"
                        " longer or h shorter)", (-disc,), ERROR))
    checks.append(Check(values["stroke_min"] < values["stroke_max"],
                        "invalid parameters: stroke_min must be below stroke_max, got %.15g and %.15g m",
                        (values["stroke_min"], values["stroke_max"]), ERROR))
    checks.append(Check(values["max_joint_angle"] > 0.0,
                        "invalid parameters: max_joint_angle must be positive [rad], got %.15g",
                        (values["max_joint_angle"],), ERROR))
    return tuple(checks)


def _motion_checks(names: tuple[str, ...], values: list) -> list[Check]:
    """``pupu3_model.trajectories.motion_problem``'s bounds, input by input."""
    checks = []
    for name, value in zip(names, values, strict=True):
        kind = "position" if len(name) == 1 else "velocity" if name[0] == "v" else "acceleration"
        unit = {"position": "m", "velocity": "m/s", "acceleration": "m/s2"}[kind]
        bound = MOTION_BOUNDS[kind]
        checks.append(Check(ca.fabs(value) <= bound, f"TrajectoryError: input {name} = %.6g {unit} is not finite or"
                            f" beyond the {kind} bound {bound:g} {unit}", (value,)))
    return checks


def _robot(values: dict) -> tuple:
    """(legs, l1, w_central, masses) of the FMUs' robot from its symbolic scalar parameters."""
    legs, l1, w_central = leg_constants(values, SYMBOLIC_OPS)
    l2 = values["l2"]
    masses = Masses(values["m1"], values["m2"], values["m3"], values["m4"], values["mp"], values["g"], l2,
                    None, None, None, values["m3"] * l2**2 / 12.0)  # the FMUs' default inertias (kinematics.setup)
    return legs, l1, w_central, masses


def _inverse_terms(values: dict, robot: tuple, pos, vel, acc, max_condition: float) -> tuple[list, list[Check]]:
    """``InverseDynamicsModel.evaluate_tuple`` on symbols: its 24 outputs, and its refusals as
    checks in the order it makes them."""
    legs, l1, w_central, masses = robot
    l2 = values["l2"]
    motions = [leg_motion(leg, pos, vel, acc, ca.sqrt) for leg in legs]
    f10, f21, f32, f43, f54, cond_sq = platform_forces(
        *(leg_forces(leg, masses, motion, acc[2]) for leg, motion in zip(legs, motions, strict=True)), masses, acc)
    # LegMotion fields 0 .. 4: disc, cond, s = lambda - l1, lam_dot, lam_ddot
    outputs = ([l1 + m[2] for m in motions] + [m[3] for m in motions] + [m[4] for m in motions]
               + [*f10, *f21, *f32, *f43, *f54])
    checks = _motion_checks(MOTION_INPUTS, [*pos, *vel, *acc])
    for leg, m in zip(LEGS, motions, strict=True):
        checks.append(Check(m[0] >= 0.0, f"WorkspaceError: pose outside the workspace: leg {leg} cannot reach the"
                            " platform at G = (%.6g, %.6g, %.6g) m", tuple(pos)))
        checks.append(Check(m[1] <= max_condition, f"SingularityError: near-singular pose: leg {leg}'s connectivity"
                            f" matrix Q_{leg} (eq. 6) has condition number %.3g > {max_condition:.3g}", (m[1],)))
    for leg, m in zip(LEGS, motions, strict=True):
        lam = l1 + m[2]
        cos_bend = (m[9] * w_central[0] + m[10] * w_central[1] + m[11] * w_central[2]) / l2
        bend = ca.acos(ca.fmin(ca.fmax(cos_bend, -1.0), 1.0))
        checks.append(Check(ca.logic_and(lam >= values["stroke_min"], lam <= values["stroke_max"]),
                            f"WorkspaceError: pose outside the workspace: leg {leg}'s nut would be at lambda = %.6g m,"
                            " outside its rail's stroke [%g, %g] m", (lam, values["stroke_min"], values["stroke_max"])))
        checks.append(Check(bend <= values["max_joint_angle"],
                            f"WorkspaceError: pose outside the workspace: leg {leg}'s U-joints would bend by %.4g rad,"
                            " more than max_joint_angle = %g rad", (bend, values["max_joint_angle"])))
    checks.append(Check(cond_sq <= max_condition**2, "SingularityError: near-singular pose: the robot Jacobian"
                        f" (actuators lose control) has condition number %.3g > {max_condition:.3g}",
                        (ca.sqrt(cond_sq),)))
    return outputs, checks


def _model(parameters, inputs, outputs, p, u, x, y, x_new, x_start, checks, parameter_checks) -> TracedModel:
    checks, parameter_checks = tuple(checks), tuple(parameter_checks)
    y, x_new = ca.vertcat(*y), ca.vertcat(*x_new) if x_new else ca.SX(0, 1)
    return TracedModel(
        parameters=parameters, inputs=inputs, outputs=outputs, states=x.numel(),
        evaluate=_check_function("evaluate", [p, u, x], checks, [y, x_new]),
        validate=_check_function("validate", [p], parameter_checks, []),
        start=ca.Function("start", [p], [ca.vertcat(*x_start) if x_start else ca.SX(0, 1)]),
        checks=checks, parameter_checks=parameter_checks)


def inverse_dynamics(max_condition: float = DEFAULT_MAX_CONDITION) -> TracedModel:
    """``PUPU3InverseDynamics``: ``InverseDynamicsModel.evaluate_tuple`` traced; no state."""
    names = tuple(RobotParameters().scalars())
    p, u, x = ca.SX.sym("p", len(names)), ca.SX.sym("u", len(MOTION_INPUTS)), ca.SX.sym("x", 0)
    values = dict(zip(names, ca.vertsplit(p), strict=True))
    m = ca.vertsplit(u)
    outputs, checks = _inverse_terms(values, _robot(values), tuple(m[0:3]), tuple(m[3:6]), tuple(m[6:9]),
                                     max_condition)
    return _model(names, MOTION_INPUTS, OUTPUT_COLUMNS, p, u, x, outputs, [], [], checks,
                  robot_parameter_checks(values))


NEWTON_ITERATIONS = 12
"""Newton's iterations of the native forward kinematics, unrolled (the Python model stops at
convergence; from the last pose, a millisecond away, it converges in two or three)."""


def mechanics(max_condition: float = DEFAULT_MAX_CONDITION) -> TracedModel:
    """``PUPU3Mechanics``: the Python slave's forward kinematics, rates, forces and M, h, traced.

    The state is the last pose found, where the next forward kinematics starts (the central
    configuration at first). Every evaluation is checked against the inverse geometry, which
    the Python FMU does at its first.
    """
    from pupu3_model.mechanics import (
        MECHANICS_OUTPUTS,
        NUT_INPUTS,
        closure_legs,
        cramer_terms,
        leg_closures,
        newton_step,
        platform_rates,
    )

    names = tuple(RobotParameters().scalars())
    p, u, x = ca.SX.sym("p", len(names)), ca.SX.sym("u", len(NUT_INPUTS)), ca.SX.sym("x", 3)
    values = dict(zip(names, ca.vertsplit(p), strict=True))
    robot = _robot(values)
    nuts = ca.vertsplit(u)
    lam, lam_dot, lam_ddot = nuts[0:3], nuts[3:6], nuts[6:9]
    legs, l2_sq = closure_legs(values, SYMBOLIC_OPS), values["l2"] ** 2
    position = tuple(ca.vertsplit(x))
    step = (0.0, 0.0, 0.0)
    for _ in range(NEWTON_ITERATIONS):
        step, _ = newton_step(legs, l2_sq, lam, position)
        position = tuple(a - b for a, b in zip(position, step, strict=True))
    nowhere = ("WorkspaceError: nut positions outside the workspace: no platform pose has lambda = (%.6g, %.6g,"
               " %.6g) m", tuple(lam))
    converged = SYMBOLIC_OPS.all_of(*(ca.fabs(v) < 1e-9 for v in step))
    working = SYMBOLIC_OPS.all_of(*(along < 0.0 for _, along in leg_closures(legs, lam, position)))
    back, _ = _inverse_terms(values, robot, position, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), max_condition)
    same = SYMBOLIC_OPS.all_of(*(ca.fabs(b - v) < 1e-9 for b, v in zip(back[:3], lam, strict=True)))
    checks = [Check(converged, *nowhere), Check(working, *nowhere), Check(same, *nowhere)]
    determinants = []

    def solve(rows, rhs):
        solution, det = cramer_terms(rows, rhs)
        determinants.append(det)
        return solution

    units = ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    velocity, accelerations, _ = platform_rates(legs, lam, lam_dot, (*units, lam_ddot), position, solve)
    det = determinants[0]
    checks.append(Check(ca.logic_and(det != 0.0, ca.fabs(det) < math.inf), "SingularityError: singular robot"
                        " Jacobian: the platform's velocity is not defined by the nuts' (determinant %.3g)", (det,)))
    forces, motion_checks = _inverse_terms(values, robot, position, velocity, accelerations[4], max_condition)
    checks += motion_checks
    f10 = [_inverse_terms(values, robot, position, velocity, a, max_condition)[0][9:12] for a in accelerations[:4]]
    bias = f10[0]
    mass = [f10[k + 1][i] - bias[i] for i in range(3) for k in range(3)]  # row i (leg), column k
    outputs = [*position, *velocity, *accelerations[4], *forces[9:24], *mass, *bias]
    assert len(outputs) == len(MECHANICS_OUTPUTS)
    outputs = ca.vertsplit(ca.cse(ca.vertcat(*outputs)))
    return _model(names, NUT_INPUTS, MECHANICS_OUTPUTS, p, u, x, outputs, position, [0.0, 0.0, values["h"]],
                  checks, robot_parameter_checks(values))


TRACERS = {"PUPU3InverseDynamics": inverse_dynamics, "PUPU3Mechanics": mechanics}
"""Model identifier -> the tracer of its native model (the FMUs that have a native build)."""

