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
    """A direct-feedthrough model: ``outputs = f(parameters, inputs)``, accepted when every
    check of ``parameter_checks`` (on the parameters alone) and of ``checks`` holds."""

    parameters: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    evaluate: ca.Function  # (p, u) -> (y, ok, values)
    validate: ca.Function  # (p) -> (ok, values)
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


def inverse_dynamics(max_condition: float = DEFAULT_MAX_CONDITION) -> TracedModel:
    """``PUPU3InverseDynamics``: ``InverseDynamicsModel.evaluate_tuple`` traced, with its
    refusals as checks in the order it makes them."""
    names = tuple(RobotParameters().scalars())
    p = ca.SX.sym("p", len(names))
    u = ca.SX.sym("u", len(MOTION_INPUTS))
    values = dict(zip(names, ca.vertsplit(p), strict=True))
    legs, l1, w_central = leg_constants(values, SYMBOLIC_OPS)
    l2 = values["l2"]
    masses = Masses(values["m1"], values["m2"], values["m3"], values["m4"], values["mp"], values["g"], l2,
                    None, None, None, values["m3"] * l2**2 / 12.0)  # the FMUs' default inertias (kinematics.setup)
    x = ca.vertsplit(u)
    pos, vel, acc = tuple(x[0:3]), tuple(x[3:6]), tuple(x[6:9])
    motions = [leg_motion(leg, pos, vel, acc, ca.sqrt) for leg in legs]
    f10, f21, f32, f43, f54, cond_sq = platform_forces(
        *(leg_forces(leg, masses, motion, acc[2]) for leg, motion in zip(legs, motions, strict=True)), masses, acc)
    # LegMotion fields 0 .. 4: disc, cond, s = lambda - l1, lam_dot, lam_ddot
    outputs = ([l1 + m[2] for m in motions] + [m[3] for m in motions] + [m[4] for m in motions]
               + [*f10, *f21, *f32, *f43, *f54])
    checks = _motion_checks(MOTION_INPUTS, x)
    for leg, m in zip(LEGS, motions, strict=True):
        checks.append(Check(m[0] >= 0.0, f"WorkspaceError: pose outside the workspace: leg {leg} cannot reach the"
                            " platform at G = (%.6g, %.6g, %.6g) m", pos))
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
    parameter_checks = robot_parameter_checks(values)
    checks = tuple(checks)
    return TracedModel(
        parameters=names, inputs=MOTION_INPUTS, outputs=OUTPUT_COLUMNS,
        evaluate=_check_function("evaluate", [p, u], checks, [ca.vertcat(*outputs)]),
        validate=_check_function("validate", [p], parameter_checks, []),
        checks=checks, parameter_checks=parameter_checks)


TRACERS = {"PUPU3InverseDynamics": inverse_dynamics}
"""Model identifier -> the tracer of its native model (the FMUs that have a native build)."""

