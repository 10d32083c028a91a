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


def _select(condition, chosen, other):
    if isinstance(chosen, tuple):  # nested as the branches return them: (state, integrals), say
        return tuple(_select(condition, a, b) for a, b in zip(chosen, other, strict=True))
    return ca.if_else(condition, chosen, other)


def _symbolic_branch(condition, if_true, if_false, *args):
    return _select(condition, if_true(*args), if_false(*args))


SYMBOLIC_OPS = SimpleNamespace(
    sqrt=ca.sqrt, sin=ca.sin, cos=ca.cos, tan=ca.tan, atan=ca.atan, atan2=ca.atan2, tanh=ca.tanh, exp=ca.exp,
    ceil=ca.ceil, log=ca.log, fabs=ca.fabs, fmin=ca.fmin, fmax=ca.fmax,
    all_of=lambda *conditions: reduce(ca.logic_and, conditions),
    any_of=lambda *conditions: reduce(ca.logic_or, conditions), negate=ca.logic_not,
    where=ca.if_else, branch=_symbolic_branch, symbolic=True)
"""The operations of ``pupu3_model.scalar_ops.FLOAT_OPS``, on CasADi's symbols: ``branch``
builds both sides and selects in the C (``if_else`` masks the side not taken, so a NaN or an
overflow there does not reach the result)."""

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
    """A model as CasADi functions of its parameters p, inputs u and state x, with its checks.

    ``evaluate`` (p, u, x) -> (y, x_new, ok, values) gives the outputs; a direct-feedthrough
    model (``stepped`` false) refuses inputs by its ``checks`` there, and its state moves on with
    each accepted evaluation. A ``stepped`` model's outputs follow its state; ``inputs`` (p, u)
    -> (ok, values) checks an input when it is set, and a step of h is ``step_start`` (p, u, x,
    h) -> (s, T, n), then, when n > 0, n pieces ``piece`` (p, u, x, s, h / n) -> (s, T_piece)
    from x's s with T summed, then ``step_end`` (p, u, x, s, T, h) -> (x_new, ok, values) with
    ``step_checks``. ``validate`` (p) -> (ok, values) checks the parameters, ``start`` (p) -> x
    the state after a reset. A stepped model may have ``coupling`` (p, u, x, s) -> its last
    outputs, from the end s of a step of the parameter ``coupling_step_index`` that the glue runs
    when they are read (the drive's interface Jacobian); ``evaluate`` then gives the others.
    :meth:`derivatives` differentiates the functions on the way to the outputs by the inputs,
    for the FMU's directional derivatives.
    """

    parameters: tuple[str, ...]
    inputs_names: tuple[str, ...]
    outputs: tuple[str, ...]
    states: int
    evaluate: ca.Function
    validate: ca.Function
    start: ca.Function
    checks: tuple[Check, ...]
    parameter_checks: tuple[Check, ...]
    stepped: bool = False
    input_checks: tuple[Check, ...] = ()
    step_checks: tuple[Check, ...] = ()
    inputs: ca.Function | None = None
    step_start: ca.Function | None = None
    piece: ca.Function | None = None
    step_end: ca.Function | None = None
    piece_size: int = 0  # the number of values in s, and in T
    coupling: ca.Function | None = None
    coupling_step_index: int = -1

    def functions(self) -> dict[str, ca.Function]:
        """The functions to generate as C, by their role."""
        roles = {"evaluate": self.evaluate, "validate": self.validate, "start": self.start}
        if self.stepped:
            roles.update(inputs=self.inputs, step_start=self.step_start, piece=self.piece, step_end=self.step_end)
        if self.coupling is not None:
            roles.update(coupling=self.coupling)
        return roles

    def derivatives(self) -> dict[str, ca.Function]:
        """The forward derivatives of the functions that give the outputs, by role (``<role>_fwd``,
        :data:`FOLLOWING`): what the FMU's directional derivatives are made of."""
        return {f"{role}_fwd": forward_derivative(function, FOLLOWING[role])
                for role, function in self.functions().items() if role in FOLLOWING}


FOLLOWING = {"evaluate": (1,), "step_start": (1,), "piece": (1, 3), "coupling": (1, 3)}
"""Role -> the arguments that follow the inputs, of the functions on the way to the outputs (the
signatures of :class:`TracedModel`): the inputs u, argument 1 of each, and the end s of the step
so far, argument 3 of a piece and of the coupling (it follows u through the pieces before). The
parameters, the state and the step size do not change with the inputs."""


def forward_derivative(function: ca.Function, following: tuple[int, ...]) -> ca.Function:
    """The forward derivative of ``function``'s first output along the arguments ``following``:
    a function of ``function``'s arguments and then one seed per argument followed, each of that
    argument's size, to d(output) = sum_k d(output)/d(argument k) seed k (CasADi's ``jtimes``:
    one forward sweep whatever the seeds, a branch's derivative selected as the branch is)."""
    symbols = function.sx_in()
    output = function.call(symbols)[0]
    seeds = [ca.SX.sym(f"d{function.name_in(k)}", symbols[k].sparsity()) for k in following]
    derivative = ca.SX.zeros(output.sparsity())
    for k, seed in zip(following, seeds, strict=True):
        derivative += ca.jtimes(output, symbols[k], seed)
    return ca.Function(f"{function.name()}_fwd", [*symbols, *seeds], [ca.cse(ca.densify(derivative))])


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
        parameters=parameters, inputs_names=inputs, outputs=outputs, states=x.numel(),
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
        MECHANICS_INPUTS,
        MECHANICS_OUTPUTS,
        closure_legs,
        coupled_nut_forces,
        cramer_terms,
        leg_closures,
        newton_step,
        platform_rates,
    )

    names = tuple(RobotParameters().scalars())
    p, u, x = ca.SX.sym("p", len(names)), ca.SX.sym("u", len(MECHANICS_INPUTS)), ca.SX.sym("x", 3)
    values = dict(zip(names, ca.vertsplit(p), strict=True))
    robot = _robot(values)
    nuts = ca.vertsplit(u)
    lam, lam_dot, lam_ddot = nuts[0:3], nuts[3:6], nuts[6:9]
    free, per_newton, carried = nuts[9:12], nuts[12:15], nuts[15:18]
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
    loads = coupled_nut_forces(mass, bias, carried, free, per_newton)
    outputs = [*position, *velocity, *accelerations[4], *forces[9:24], *mass, *bias, *loads]
    assert len(outputs) == len(MECHANICS_OUTPUTS)
    outputs = ca.vertsplit(ca.cse(ca.vertcat(*outputs)))
    return _model(names, MECHANICS_INPUTS, MECHANICS_OUTPUTS, p, u, x, outputs, position, [0.0, 0.0, values["h"]],
                  checks, robot_parameter_checks(values))


def _component_checks(values: dict) -> list[Check]:
    """The drive FMU's motor, screw and gear figures: the rules of motor_models (``motor_rules``,
    ``screw_rules``, ``gear_rules``: every plausibility bound and relation of docs/refusals.md
    among the FMU's parameters), 0 standing for an unknown optional figure, as in the Python FMU."""
    from motor_models.motor import THERMAL_FIGURES, motor_rules
    from motor_models.screw import gear_rules, screw_rules

    checks = []
    # the Python FMU names its parts "motor" and "screw"; the gear's messages name the gear
    for prefix, owner, rules in (("motor", "motor motor: ", motor_rules), ("screw", "screw screw: ", screw_rules),
                                 ("gear", "", gear_rules)):
        part = {name.removeprefix(f"{prefix}."): v for name, v in values.items() if name.startswith(f"{prefix}.")}
        for ok, message, value in rules(part, SYMBOLIC_OPS):  # a relation's rule prints both its figures
            values_printed = value if isinstance(value, tuple) else (value,)
            checks.append(Check(ok, f"invalid parameters: {owner}{message}", values_printed, ERROR))
    thermal = [values[f"motor.{name}"] for name in THERMAL_FIGURES]
    none, every = (SYMBOLIC_OPS.all_of(*(v == 0.0 for v in thermal)),
                   SYMBOLIC_OPS.all_of(*(v != 0.0 for v in thermal)))
    checks.append(Check(ca.logic_or(none, every), "invalid parameters: motor motor: give all four thermal figures or"
                        " none (0 for none), got %.6g, %.6g, %.6g, %.6g", tuple(thermal), ERROR))
    return checks


def _current_loop_checks(values: dict) -> list[Check]:
    """The drive FMU's ``current_controlled`` and ``current_loop.*`` figures, as the Python FMU
    checks them (``motor_models.drive.CurrentLoop``): 0 or 1, and with 1 every figure positive and
    the peak at least the continuous current."""
    from motor_models.quantities import CURRENT_LOOP_PARAMETERS

    mode = values["current_controlled"]
    checks = [Check(ca.logic_or(mode == 0.0, mode == 1.0),
                    "invalid parameters: ParameterError: current_controlled must be 0 or 1, got %.15g", (mode,), ERROR)]
    for name in CURRENT_LOOP_PARAMETERS:
        value = values[f"current_loop.{name}"]
        checks.append(Check(ca.logic_or(mode != 1.0, value > 0.0),
                            f"invalid parameters: DriveError: current loop: {name} must be a positive finite number,"
                            " got %.15g", (value,), ERROR))
    peak, continuous = values["current_loop.peak_current"], values["current_loop.continuous_current"]
    checks.append(Check(ca.logic_or(mode != 1.0, peak >= continuous),
                        "invalid parameters: DriveError: current loop: peak_current %.15g A is below"
                        " continuous_current %.15g A", (peak, continuous), ERROR))
    return checks


DRIVE_STATE = ("current", "speed", "angle", "winding_rise", "housing_rise", "voltage", "force", "nut_acceleration",
               "overload")
"""The drive's state, as the attributes of ``motor_models.Drive`` that a step carries over."""


def lead_screw_drive() -> TracedModel:
    """``LeadScrewDrive``: ``motor_models.Drive``'s step and outputs traced, the symbolic figures in
    place of the components' (the same methods: ``_step_start``, ``_piece``, ``_step_end``,
    ``outputs``, ``coupling_prediction``, whose branches go through ``Drive._ops``)."""
    from types import SimpleNamespace as Namespace

    from motor_models import DEFAULT_MOTOR, DEFAULT_SCREW, OUTPUTS, Gear, load_motor, load_screw
    from motor_models.drive import (
        _TOTALS,
        INPUT_CURRENT_FACTOR,
        INPUT_VOLTAGE_FACTOR,
        MAX_LOAD_MASS,
        MAX_NUT_SPEED,
        MAX_STEP,
        UNRATED_FORCE_LIMIT,
        Drive,
        Energy,
        _drive_constants,
    )
    from motor_models.quantities import (
        COUPLING_OUTPUTS,
        DRIVE_INPUTS,
        GEAR_PARAMETERS,
        MOTOR_PARAMETERS,
        SCREW_PARAMETERS,
    )
    from motor_models.quantities import drive_parameters as parameter_values
    from motor_models.screw import lowering_efficiency
    from motor_models.thermal import MAX_WINDING_TEMPERATURE, thermal_matrix

    names = tuple(parameter_values(load_motor(DEFAULT_MOTOR), load_screw(DEFAULT_SCREW), Gear(), 0.0))
    p, u, x = ca.SX.sym("p", len(names)), ca.SX.sym("u", len(DRIVE_INPUTS)), ca.SX.sym("x", len(DRIVE_STATE))
    h, hp = ca.SX.sym("h"), ca.SX.sym("h_piece")
    s_in, t_in = ca.SX.sym("s", 3), ca.SX.sym("T", _TOTALS)
    values = dict(zip(names, ca.vertsplit(p), strict=True))
    voltage, f_load, load_mass, current_ref = ca.vertsplit(u)
    current_mode = values["current_controlled"]
    peak, continuous = values["current_loop.peak_current"], values["current_loop.continuous_current"]

    def drive_at(state):
        """A Drive whose figures and state are symbols."""
        motor = Namespace(name="motor", **{n: values[f"motor.{n}"] for n in MOTOR_PARAMETERS})
        screw = Namespace(name="screw", **{n: values[f"screw.{n}"] for n in SCREW_PARAMETERS})
        screw.lowering_efficiency = lowering_efficiency(screw.lead, screw.diameter, screw.efficiency,
                                                        screw.back_efficiency, SYMBOLIC_OPS)
        gear = Namespace(**{n: values[f"gear.{n}"] for n in GEAR_PARAMETERS})
        drive = Drive.__new__(Drive)
        drive._ops = SYMBOLIC_OPS
        drive.motor, drive.screw, drive.gear = motor, screw, gear
        drive.travel_per_radian, drive.inertia, drive._forward, drive._backward = _drive_constants(motor, screw, gear)
        drive._thermal, drive._thermal_h = thermal_matrix(motor), None
        drive.lambda0, drive.energy = values["lambda0"], Energy()
        drive.stroke_min, drive.stroke_max = values["stroke_min"], values["stroke_max"]
        # the current loop's figures as Drive.__init__ sets them from a CurrentLoop
        drive._current_mode, drive._emf_share = current_mode, 1.0
        drive._loop_gain, drive._output_limit = values["current_loop.gain"], values["current_loop.voltage_max"]
        drive._continuous_current, drive._peak_current = continuous, peak
        drive._overload_allowance = (peak * peak - continuous * continuous) * values["current_loop.peak_duration"]
        for name, value in zip(DRIVE_STATE, ca.vertsplit(state), strict=True):
            setattr(drive, name, value)
        return drive

    def state_of(drive):
        return [getattr(drive, name) for name in DRIVE_STATE]

    now = drive_at(x)
    outputs = now.outputs(voltage, f_load + load_mass * now.nut_acceleration)
    evaluate = _check_function("evaluate", [p, u, x], (), [ca.vertcat(*outputs), x])
    # the interface Jacobian from the end (current, speed) of a step of coupling_step, which the
    # glue takes as step_start and the pieces give it (Drive.coupling_prediction)
    coupling = ca.Function("coupling", [p, u, x, s_in], [ca.vertcat(*drive_at(x)._coupling_terms(
        voltage, f_load, load_mass, values["coupling_step"], tuple(ca.vertsplit(s_in)), current_ref))])

    supply = values["motor.supply_voltage"]
    static_load = values["screw.static_load"]
    input_checks = [Check(ca.fabs(v) < math.inf, f"input {n} is not finite (%g)", (v,), ERROR)
                    for n, v in zip(DRIVE_INPUTS, (voltage, f_load, load_mass, current_ref), strict=True)]
    stall = supply / values["motor.resistance"]
    current_ref_limit = INPUT_CURRENT_FACTOR * ca.if_else(current_mode != 0.0, peak, stall)
    input_checks += [
        Check(ca.fabs(voltage) <= INPUT_VOLTAGE_FACTOR * supply, f"u = %.15g V is beyond %g V"
              f" ({INPUT_VOLTAGE_FACTOR:g} times the supply voltage of motor)",
              (voltage, INPUT_VOLTAGE_FACTOR * supply), ERROR),
        Check(ca.logic_or(static_load == 0.0, ca.fabs(f_load) <= static_load),
              "f_load = %.15g N is beyond %g N (the static load rating of screw)", (f_load, static_load), ERROR),
        Check(ca.logic_or(static_load != 0.0, ca.fabs(f_load) <= UNRATED_FORCE_LIMIT),
              "f_load = %.15g N is beyond %g N (the limit for a screw without a static load rating)",
              (f_load, UNRATED_FORCE_LIMIT), ERROR),
        Check(ca.logic_and(load_mass >= 0.0, load_mass <= MAX_LOAD_MASS),
              f"load_mass = %.15g kg is not in [0, {MAX_LOAD_MASS:g}] kg", (load_mass,), ERROR),
        Check(ca.fabs(current_ref) <= current_ref_limit, f"current_ref = %.15g A is beyond %g A"
              f" ({INPUT_CURRENT_FACTOR:g} times the current loop's peak current, or without one the stall current"
              " of motor at its supply voltage)", (current_ref, current_ref_limit), ERROR)]
    inputs = _check_function("inputs", [p, u], tuple(input_checks), [])

    start_drive = drive_at(x)
    _, state, totals, pieces = start_drive._step_start(voltage, f_load, h, load_mass, current_ref)
    step_start = ca.Function("step_start", [p, u, x, h], [ca.vertcat(*state), ca.vertcat(*totals), pieces])

    # a piece and the step's end hold the electrical law of the whole step of h (Drive._step_terms)
    piece_drive = drive_at(x)
    _, flow, applied, pole = piece_drive._step_terms(f_load, load_mass, voltage, current_ref, h)
    state, part = piece_drive._piece(applied, f_load, flow, load_mass, pole, tuple(ca.vertsplit(s_in)), hp)
    piece = ca.Function("piece", [p, u, x, s_in, hp, h], [ca.vertcat(*state), ca.vertcat(*part)])

    end_drive = drive_at(x)
    terms = end_drive._step_terms(f_load, load_mass, voltage, current_ref, h)
    end_drive._step_end(f_load, h, load_mass, terms, tuple(ca.vertsplit(s_in)), tuple(ca.vertsplit(t_in)))
    known = values["motor.r_th_winding_housing"] != 0.0  # else the winding stays at ambient (no thermal model)
    end_drive.winding_rise = ca.if_else(known, end_drive.winding_rise, 0.0)
    end_drive.housing_rise = ca.if_else(known, end_drive.housing_rise, 0.0)
    x_new = state_of(end_drive)
    nut_speed = ca.fabs(end_drive.speed * end_drive.travel_per_radian)
    after = (" after a step of %.6g s with u = %.6g V (current_controlled: current_ref), f_load = %.6g N: the step is"
             " refused and the drive stays where it was")
    state_sum = sum(x_new[:5], ca.SX(0.0))
    step_checks = (
        Check(h <= MAX_STEP, f"the step size must lie in (0, {MAX_STEP:g}] s, got %.15g", (h,)),
        Check(ca.fabs(state_sum) < math.inf, "DriveError: the drive's state would not be finite" + after,
              (h, voltage, f_load)),
        Check(nut_speed <= MAX_NUT_SPEED, f"DriveError: the nut would run at %.3g m/s (more than {MAX_NUT_SPEED:g}"
              " m/s)" + after, (nut_speed, h, voltage, f_load)),
        Check(end_drive.winding_rise <= MAX_WINDING_TEMPERATURE - values["motor.ambient_temperature"],
              "DriveError: the winding would reach %.1f degC (more than"
              f" {MAX_WINDING_TEMPERATURE:g} degC)" + after,
              (values["motor.ambient_temperature"] + end_drive.winding_rise, h, voltage, f_load)))
    step_end = _check_function("step_end", [p, u, x, s_in, t_in, h], step_checks, [ca.vertcat(*x_new)])

    start = ca.Function("start", [p], [ca.SX.zeros(len(DRIVE_STATE))])  # Drive.reset: at rest, at ambient
    coupling_step = values["coupling_step"]
    lowest, highest, initial = values["stroke_min"], values["stroke_max"], values["lambda0"]
    parameter_checks = (*_component_checks(values), Check(
        ca.logic_and(lowest < highest, ca.logic_and(lowest <= initial, initial <= highest)),
        "invalid parameters: DriveError: the nut must start within its stops: stroke_min = %.15g m <= lambda0 ="
        " %.15g m <= stroke_max = %.15g m, stroke_min < stroke_max", (lowest, initial, highest), ERROR),
        *_current_loop_checks(values), Check(
        ca.logic_and(coupling_step > 0.0, coupling_step <= MAX_STEP),
        f"invalid parameters: ParameterError: coupling_step must lie in (0, {MAX_STEP:g}] s, got %.15g",
        (coupling_step,), ERROR))
    return TracedModel(
        parameters=names, inputs_names=DRIVE_INPUTS, outputs=(*OUTPUTS, *COUPLING_OUTPUTS), states=len(DRIVE_STATE),
        evaluate=evaluate,
        validate=_check_function("validate", [p], parameter_checks, []), start=start, checks=(),
        parameter_checks=parameter_checks, stepped=True, input_checks=tuple(input_checks), step_checks=step_checks,
        inputs=inputs, step_start=step_start, piece=piece, step_end=step_end, piece_size=3, coupling=coupling,
        coupling_step_index=names.index("coupling_step"))


TRACERS = {"PUPU3InverseDynamics": inverse_dynamics, "PUPU3Mechanics": mechanics,
           "LeadScrewDrive": lead_screw_drive}
"""Model identifier -> the tracer of its native model (the FMUs that have a native build)."""

