"""One actuator: a DC motor turning a lead screw (through a gear) that drives the nut on its rail.

Inputs: the terminal voltage ``u`` [V] and ``f_load`` [N], the axial force the nut must receive
(the inverse dynamics' ``f10``, along +z1; the nut's own mass is already in it, so only rotating
inertia belongs here). Positive voltage turns the motor forward, which moves the nut along +z1.

Model, per communication step of length h with ``u`` and ``f_load`` held (zero-order hold):

    L di/dt = u - R(T_w) i - k w
    J dw/dt = k i - b w - T_coulomb - T_load

with J = J_rotor + J_gear + J_screw / N^2, the nut's travel per motor radian c = lead / (2 pi N),
and the load torque chosen by the power flow at the start of the step (motor driving the load
when f_load and the speed have the same sign, the load driving the motor otherwise, blended
over +-2 rad/s of motor speed so that the switch does not depend on the step size; at rest
with a settled current, the screw holds while the motor torque lies between the two values
below):

    T_load = f_load c / (eta eta_gear)          motor drives the load
    T_load = f_load c eta_back eta_gear         load drives the motor (0 if self-locking)

The linear part is integrated exactly (matrix exponential, closed form for 2 x 2), so the step
is accurate and stable for any h, from 0.1 ms to 10 ms and beyond, although the electrical time
constant is a fraction of a millisecond. Coulomb friction ``T_c tanh(w / w_s)`` (w_s =
0.5 rad/s, so that it does not chatter at rest) and the load torque are linearized in the speed
inside the exact step; near zero speed, where they bend within a millisecond, the step runs as
sub-steps linearized at their mid-speeds (second order in the step, see ``_piece``).
The energies are the exact integrals over each step, so the account closes to rounding:

    electrical input = copper loss + friction loss + screw (and gear) loss + mechanical output
                       + change of kinetic and magnetic energy.

The two-node thermal model (winding-housing, housing-ambient) is stepped exactly too, driven by
the step's mean copper loss; the winding's resistance follows its temperature.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from pupu3_model.errors import DriveError
from pupu3_model.scalar_ops import FLOAT_OPS

from .linear2 import expm2, solve2, step_affine, step_integrals
from .motor import REFERENCE_TEMPERATURE, DCMotor
from .screw import Gear, LeadScrew
from .thermal import MAX_WINDING_TEMPERATURE, thermal_matrix  # a hotter step is refused

COULOMB_SPEED = 0.5
"""[rad/s] the speed over which Coulomb friction ramps up (tanh), so it does not chatter at rest."""
POWER_FLOW_SPEED = 2.0
"""[rad/s] the motor speed over which the screw's forward and back-driving torques blend (tanh)."""
INPUT_VOLTAGE_FACTOR = 10.0
"""|u| may reach this many times the motor's supply voltage: beyond, a voltage is a typo."""
UNRATED_FORCE_LIMIT = 1e5
"""[N] the largest |f_load| on a screw whose static load rating is unknown (10 t)."""
MAX_STEP = 3600.0
"""[s] the longest step the drive takes (an hour: a thermal study's step)."""
_MAX_SUBSTEPS = 2000  # a long step near zero speed is cut into at most this many sub-steps, not h / _SUBSTEP
MAX_NUT_SPEED = 100.0
"""[m/s] a step ending with the nut faster than this is refused (a runaway, beyond any screw)."""
MAX_LOAD_MASS = 1e6
"""[kg] the largest mass the nut may carry (the robot's mass matrix near its condition limit)."""
_SUBSTEP = 5e-4  # [s] the longest sub-step of a step that crosses the band of the speed-dependent torques


def power_flow_blend(f_load, speed, ops=FLOAT_OPS):
    """The blend of :func:`power_flow_weight` without its rule at rest, ``(1 + tanh(sign(f_load)
    speed / w_pf)) / 2`` (a ``f_load`` of 0 counting as negative): the step's, whose nut leaves
    rest through it. One sample: floats, or the native build's symbols."""
    return 0.5 * (1.0 + ops.tanh(ops.where(f_load > 0.0, speed, -speed) / POWER_FLOW_SPEED))


def power_flow_weight(f_load, speed):
    """Share of the forward efficiency in the screw's load torque, float or array alike.

    1 where the motor drives the load (``f_load`` [N] and motor ``speed`` [rad/s] of one sign),
    0 where the load drives the motor, blended as ``(1 + tanh(sign(f_load) speed / w_pf)) / 2``
    over w_pf = :data:`POWER_FLOW_SPEED`: a hard switch at zero speed would move by a whole step
    when the step size changes. At rest (speed exactly 0) it is 1: to set the load moving the
    motor must drive it through the screw, whichever way it goes next (the inverse model's rule:
    the feedforward and the screening).
    """
    if speed.__class__ is float and f_load.__class__ is float:  # one sample (feedforward): stay lean
        return 1.0 if speed == 0.0 else power_flow_blend(f_load, speed)
    blend = 0.5 * (1.0 + np.tanh(np.sign(f_load) * speed / POWER_FLOW_SPEED))
    return np.where(np.equal(speed, 0.0), 1.0, blend)


OUTPUTS = ("lambda", "lambda_dot", "current", "torque", "speed", "power_electrical", "power_mechanical",
           "temperature_winding")
"""The drive's outputs, in the order of :meth:`Drive.outputs` and of the FMU's outputs."""


@dataclass
class Energy:
    """Energies accumulated since the start [J]."""

    electrical: float = 0.0
    copper: float = 0.0
    friction: float = 0.0
    screw: float = 0.0
    mechanical: float = 0.0

    def balance(self, stored_change: float) -> float:
        """Electrical input minus everything it went to: zero to rounding."""
        return self.electrical - (self.copper + self.friction + self.screw + self.mechanical + stored_change)


def _drive_constants(motor: DCMotor, screw: LeadScrew, gear: Gear) -> tuple[float, float, float, float]:
    """(c [m/rad] the nut's travel per motor radian, J [kg m^2] the rotating inertia at the motor
    shaft, the load torque per newton when the motor drives the load, c / (eta eta_gear), and
    when the load drives the motor, c eta_low eta_gear [m]): the module docstring's figures.
    Lowering on a self-locking screw is driven too (a negative efficiency:
    :attr:`LeadScrew.lowering_efficiency`)."""
    travel = screw.lead / (2.0 * math.pi * gear.ratio)
    inertia = motor.rotor_inertia + gear.inertia + screw.inertia / gear.ratio**2
    return (travel, inertia, travel / (screw.efficiency * gear.efficiency),
            travel * screw.lowering_efficiency * gear.efficiency)


class Drive:
    """Motor + gear + lead screw as one dynamic model, stepped in plain floats.

    Parameters
    ----------
    motor, screw, gear : the components.
    lambda0 : initial nut position [m] (the nut starts at rest there).

    The step's methods branch only through ``_ops`` (:data:`pupu3_model.scalar_ops.FLOAT_OPS`),
    so that the native FMUs' build runs these very lines on CasADi's symbols
    (fmu_src/native/models.py) and generates the drive's C from them.
    """

    _ops = FLOAT_OPS

    def __init__(self, motor: DCMotor, screw: LeadScrew, gear: Gear | None = None, lambda0: float = 0.0):
        self.motor = motor
        self.screw = screw
        self.gear = gear or Gear()
        self.travel_per_radian, self.inertia, self._forward, self._backward = _drive_constants(motor, screw, self.gear)
        # thermal model d(rise)/dt = A rise + (P / C_w, 0), winding and housing above ambient
        self._thermal = thermal_matrix(motor) if motor.thermal_known else None
        self._thermal_h = None
        self._voltage_limit = INPUT_VOLTAGE_FACTOR * motor.supply_voltage
        self._force_limit = self.force_limit
        self._rise_limit = MAX_WINDING_TEMPERATURE - motor.ambient_temperature
        self.reset(lambda0)

    def reset(self, lambda0: float = 0.0) -> None:
        """Back to rest at nut position ``lambda0`` [m], at ambient temperature."""
        self.lambda0 = float(lambda0)
        self.current = 0.0
        self.speed = 0.0
        self.angle = 0.0
        self.winding_rise = 0.0  # K above ambient
        self.housing_rise = 0.0
        self.voltage = 0.0
        self.force = 0.0  # the nut force of the last step, f_load + load_mass lambda_ddot [N]
        self.nut_acceleration = 0.0  # lambda_ddot averaged over the last step [m/s^2]
        self.energy = Energy()
        self._stored0 = self.stored_energy()

    # ------------------------------------------------------------------ state
    @property
    def position(self) -> float:
        """Nut position lambda [m]."""
        return self.lambda0 + self.travel_per_radian * self.angle

    @property
    def temperature_winding(self) -> float:
        """[degC]."""
        return self.motor.ambient_temperature + self.winding_rise

    def stored_energy(self) -> float:
        """Magnetic plus kinetic energy of the rotating parts [J]."""
        return 0.5 * self.motor.inductance * self.current**2 + 0.5 * self.inertia * self.speed**2

    def energy_balance(self) -> float:
        """Residual of the energy account since the start [J] (zero to rounding)."""
        return self.energy.balance(self.stored_energy() - self._stored0)

    def _held_load(self, f_load, torque):
        """The load torque [N m] of a nut at rest against the motor's ``torque``: it balances it
        while it lies between the back-driving and the forward load torques (the screw's friction
        holds), else the nearer of the two."""
        ops = self._ops
        forward, backward = f_load * self._forward, f_load * self._backward
        low, high = ops.where(f_load >= 0.0, backward, forward), ops.where(f_load >= 0.0, forward, backward)
        return ops.fmin(ops.fmax(torque, low), high)

    def _load_factor(self, f_load: float, speed: float) -> float:
        """Load torque per newton of ``f_load`` at motor ``speed`` (floats or arrays): forward or
        back-driving, blended by :func:`power_flow_weight`."""
        weight = power_flow_weight(f_load, speed)
        return weight * self._forward + (1.0 - weight) * self._backward

    def torque_demand(self, f_load, lambda_dot, lambda_ddot):
        """Motor torque [N m] that moves the nut along a motion against ``f_load`` (inverse model).

        ``lambda_dot`` [m/s] and ``lambda_ddot`` [m/s^2] are the nut's; floats or arrays of one
        shape. The sum of the load through the screw and gear (power-flow blend of
        :func:`power_flow_weight`), the rotating inertia J w_dot, viscous friction b w and Coulomb
        friction T_c tanh(w / w_s): the mechanical equation of the module docstring solved for
        k i. The feedforward and the sizing's screening both use it.
        """
        return self.torque_of(*self.torque_terms(f_load, lambda_dot, lambda_ddot))

    def torque_terms(self, f_load, lambda_dot, lambda_ddot):
        """The terms of :meth:`torque_demand` that depend on the screw and gear, not the motor:
        (the load torque through screw and gear [N m], the motor's angular acceleration
        [rad/s^2], its speed w [rad/s], tanh(w / w_s)). Screening computes them once for every
        motor that may drive that screw."""
        c = self.travel_per_radian
        speed = lambda_dot / c
        coulomb = (math.tanh if speed.__class__ is float else np.tanh)(speed / COULOMB_SPEED)
        return f_load * self._load_factor(f_load, speed), lambda_ddot / c, speed, coulomb

    def torque_of(self, load, angular_acceleration, speed, coulomb):
        """Motor torque k i [N m] from :meth:`torque_terms`: J w_dot + b w + T_c tanh(w / w_s)
        + the load torque."""
        motor = self.motor
        return (load + self.inertia * angular_acceleration + motor.viscous_friction * speed
                + motor.coulomb_friction * coulomb)

    def voltage_demand(self, f_load, lambda_dot, lambda_ddot):
        """Terminal voltage [V] that makes the motor give :meth:`torque_demand` at the nut's speed:
        R T / k + k w, the electrical equation in steady state (L di/dt, a fraction of a
        millisecond, left out) with the winding at 25 degC."""
        return self.steady_voltage(self.torque_demand(f_load, lambda_dot, lambda_ddot), lambda_dot)

    def steady_voltage(self, torque, lambda_dot):
        """Terminal voltage [V] at which the motor gives ``torque`` [N m] while the nut moves at
        ``lambda_dot`` [m/s]: R T / k + k w at 25 degC (the electrical equation in steady state);
        floats or arrays of one shape."""
        motor = self.motor
        speed = lambda_dot / self.travel_per_radian
        return motor.resistance * torque / motor.torque_constant + motor.torque_constant * speed

    # ------------------------------------------------------------------ step
    @property
    def force_limit(self) -> float:
        """[N] the largest |f_load| the drive takes: the screw's static load rating C0a (beyond it
        the screw is damaged for good), or :data:`UNRATED_FORCE_LIMIT` when the rating is unknown."""
        return self.screw.static_load or UNRATED_FORCE_LIMIT

    def input_problem(self, u: float, f_load: float, load_mass: float = 0.0) -> str | None:
        """What makes these inputs unusable (which input, its value, the bound), or None.

        ``u`` must be finite with |u| <= :data:`INPUT_VOLTAGE_FACTOR` times the supply voltage,
        ``f_load`` finite within :attr:`force_limit`, ``load_mass`` in [0, :data:`MAX_LOAD_MASS`] kg.
        """
        for name, value in (("u", u), ("f_load", f_load), ("load_mass", load_mass)):
            if not math.isfinite(value):
                return f"input {name} is not finite ({value!r})"
        u_limit = self._voltage_limit
        if not abs(u) <= u_limit:
            return (f"u = {u!r} V is beyond {u_limit:g} V ({INPUT_VOLTAGE_FACTOR:g} times the supply voltage of"
                    f" {self.motor.name})")
        if not abs(f_load) <= self.force_limit:
            rating = (f"the static load rating of {self.screw.name}" if self.screw.static_load
                      else "the limit for a screw without a static load rating")
            return f"f_load = {f_load!r} N is beyond {self.force_limit:g} N ({rating})"
        if not 0.0 <= load_mass <= MAX_LOAD_MASS:
            return f"load_mass = {load_mass!r} kg is not in [0, {MAX_LOAD_MASS:g}] kg"
        return None

    def step(self, u: float, f_load: float, h: float, load_mass: float = 0.0) -> None:
        """Advance by ``h`` [s] with terminal voltage ``u`` [V] and nut force ``f_load`` [N] held.

        Raises :class:`DriveError`, with the state left as it was, for inputs that
        :meth:`input_problem` refuses, a step size that is not a positive number, or a step whose
        end state would not be finite.
        """
        # written out, not input_problem(): this is the per-step path, and a NaN fails every comparison
        if not (abs(u) <= self._voltage_limit and abs(f_load) <= self._force_limit
                and 0.0 <= load_mass <= MAX_LOAD_MASS and 0.0 < h <= MAX_STEP):
            raise DriveError(self.input_problem(u, f_load, load_mass)
                             or f"the step size must lie in (0, {MAX_STEP:g}] s, got {h!r}")
        saved = (self.current, self.speed, self.angle, self.winding_rise, self.housing_rise, self.voltage, self.force,
                 self.nut_acceleration)
        energy = self.energy
        saved_energy = (energy.electrical, energy.copper, energy.friction, energy.screw, energy.mechanical)
        try:
            self._step(u, f_load, h, load_mass)
            finite = math.isfinite(self.current + self.speed + self.angle + self.winding_rise + self.housing_rise)
        except (OverflowError, ZeroDivisionError, ValueError):
            finite = False
        nut_speed = abs(self.speed * self.travel_per_radian) if finite else math.inf
        if finite and nut_speed <= MAX_NUT_SPEED and self.winding_rise <= self._rise_limit:
            return
        if finite:
            what = (f"the nut would run at {nut_speed:.3g} m/s (more than {MAX_NUT_SPEED:g} m/s)"
                    if nut_speed > MAX_NUT_SPEED else f"the winding would reach {self.temperature_winding:.1f} degC"
                    f" (more than {MAX_WINDING_TEMPERATURE:g} degC)")
        else:
            what = "the drive's state would not be finite"
        (self.current, self.speed, self.angle, self.winding_rise, self.housing_rise, self.voltage, self.force,
         self.nut_acceleration) = saved
        self.energy = Energy(*saved_energy)
        raise DriveError(f"{what} after a step of {h!r} s with u = {u!r} V, f_load = {f_load!r} N: the"
                         " step is refused and the drive stays where it was")

    def _step(self, u: float, f_load: float, h: float, load_mass: float) -> None:
        """:meth:`step` without its checks.

        ``load_mass`` [kg] is a mass the nut carries that the drive integrates itself: the nut
        must then receive ``f_load + load_mass lambda_ddot``, and the mass enters the step as the
        inertia ``load_mass c^2`` reflected through the screw (times its efficiency factor). The
        coupled co-simulation gives each drive the mass its nut carries when the three nuts
        accelerate alike here, and the rest of the robot's force as ``f_load``.
        """
        resistance, flow, state, totals, pieces = self._step_start(u, f_load, h, load_mass)
        if pieces:
            state, totals = self._pieces(u, f_load, flow, load_mass, resistance, h, pieces)
        self._step_end(u, f_load, h, load_mass, resistance, state, totals)

    def _pieces(self, u, f_load, flow, load_mass, resistance, h, pieces):
        """The step from the present state as ``pieces`` sub-steps of h / pieces: the end (current,
        speed) and the summed integrals (floats only: the native build loops in its C)."""
        state, totals = (self.current, self.speed), (0.0,) * 6
        for _ in range(pieces):
            state, part = self._piece(u, f_load, flow, load_mass, resistance, state, h / pieces)
            totals = tuple(x + y for x, y in zip(totals, part, strict=True))
        return state, totals

    def _step_start(self, u, f_load, h, load_mass):
        """The step as one piece, and into how many sub-steps it must be cut (0: none).

        The speed-dependent torques (the screw's power-flow blend, Coulomb friction) change within
        a fraction of a millisecond near zero speed: held over the step they make the speed
        chatter. Linearized about a speed, their slopes (never negative: both resist faster
        motion) join the viscous damping inside the exact step, stable at any step. A step that
        stays clear of the band where they change is one piece linearized at its start; any other
        runs as :meth:`_piece` sub-steps, at least two and none longer than
        :meth:`_band_substep`, so that their error shrinks with the step. Returns (the winding's
        resistance [Ohm], the nut force the power flow follows [N], the end (current, speed) of the
        one piece, its integrals, the number of sub-steps).
        """
        ops, speed = self._ops, self.speed
        resistance, flow = self._step_terms(f_load, load_mass)
        state, totals = self._linearized(u, f_load, flow, load_mass, resistance, (self.current, speed), h, speed)
        w1 = state[1]
        far = ops.all_of(speed * w1 > 0.0, ops.fmin(ops.fabs(speed), ops.fabs(w1)) > 5.0 * POWER_FLOW_SPEED)
        # h a rounding above a multiple of _SUBSTEP (a host stepping by differences of its time
        # points) takes as many pieces as the multiple: the same numbers whoever computed h
        pieces = ops.where(far, 0, ops.fmin(ops.fmax(ops.ceil(h / self._band_substep(f_load, load_mass) - 1e-9), 2),
                                            _MAX_SUBSTEPS))
        return resistance, flow, state, totals, pieces

    def _band_substep(self, f_load, load_mass):
        """[s] the longest sub-step near zero speed: _SUBSTEP, or half the time in which the
        speed-dependent torques' steepest slope (at rest: T_c / w_s + |f_load (c_fwd - c_back)| /
        (2 w_pf), plus viscous friction) damps the rotating inertia with the carried mass, if
        shorter (a drive light against its load)."""
        ops, motor = self._ops, self.motor
        steepest = (motor.coulomb_friction / COULOMB_SPEED + motor.viscous_friction
                    + ops.fabs(f_load * (self._forward - self._backward)) / (2.0 * POWER_FLOW_SPEED))
        carried = ops.fmax(0.0, 0.5 * (self._forward + self._backward)) * load_mass * self.travel_per_radian
        inertia = self.inertia + carried
        return ops.fmin(_SUBSTEP, 0.5 * inertia / ops.fmax(steepest, 1e-12))

    def _step_terms(self, f_load, load_mass):
        """What every piece of a step holds: the winding's resistance [Ohm] at its temperature, and
        the nut force [N] whose sign with the speed sets the power flow (the last step's
        acceleration of the carried mass included)."""
        motor = self.motor
        resistance = motor.resistance * (1.0 + motor.copper_temperature_coefficient
                                         * (motor.ambient_temperature + self.winding_rise - REFERENCE_TEMPERATURE))
        return resistance, f_load + load_mass * self.nut_acceleration

    def _step_end(self, u, f_load, h, load_mass, resistance, state, totals) -> None:
        """Take the step's end (current, speed) and its integrals: the angle, the energies, the
        nut's mean acceleration and force, and the winding's temperature."""
        i1, w1 = state
        int_i, int_w, int_ii, friction, screw_loss, mechanical = totals
        e = self.energy
        copper = resistance * int_ii
        e.electrical += u * int_i
        e.copper += copper
        e.friction += friction
        e.mechanical += mechanical
        e.screw += screw_loss

        self.nut_acceleration = self.travel_per_radian * (w1 - self.speed) / h
        self.current, self.speed = i1, w1
        self.angle += int_w
        self.voltage = u
        self.force = f_load + load_mass * self.nut_acceleration
        if self._thermal is not None:
            self._thermal_step(copper / h, h)

    def _piece(self, u, f_load, flow, load_mass, resistance, state, h):
        """One sub-step of h [s] from ``state`` (current, speed): held by the screw, or moving.

        At rest, with a settled current whose torque k i lies between the two load torques of the
        module docstring (:meth:`_held_load`), the screw's friction holds the nut: nothing moves
        (``_held_piece``; a self-locking screw so holds any load without current). Otherwise the
        speed-dependent torques are linearized at the start speed, and again at the mean of the
        start and the end speed so found (the exponential midpoint rule, second order in h: near
        zero speed their slopes change within a millisecond); at rest the screw's torque so
        linearized is the limit of its power-flow blend, half forward and half back-driving, into
        which a slipping nut moves.
        """
        return self._ops.branch(self._holds(u, f_load, resistance, state), self._held_piece, self._moving_piece,
                                u, f_load, flow, load_mass, resistance, state, h)

    def _holds(self, u, f_load, resistance, state):
        """Whether the screw holds the nut at rest over the sub-step: the rotor still, the current
        settled (it would not change with the rotor still) and its torque within the holding
        band. A changing torque sets the nut moving through the power-flow blend, as the
        continuous model (its friction regularized) has it."""
        ops, k = self._ops, self.motor.torque_constant
        current, speed = state
        torque = k * current
        return ops.all_of(speed == 0.0, current - u / resistance == 0.0,
                          self._held_load(f_load, torque) == torque)

    def _held_piece(self, u, f_load, flow, load_mass, resistance, state, h):
        current = state[0]  # settled: nothing moves, no friction, no work
        return (current, 0.0 * current), (current * h, 0.0, current * current * h, 0.0, 0.0, 0.0)

    def _moving_piece(self, u, f_load, flow, load_mass, resistance, state, h):
        (_, w1), _ = self._linearized(u, f_load, flow, load_mass, resistance, state, h, state[1])
        return self._linearized(u, f_load, flow, load_mass, resistance, state, h, 0.5 * (state[1] + w1))

    def _linear_terms(self, f_load, flow, load_mass, resistance, about):
        """The step's linear system with the speed-dependent torques linearized at motor speed
        ``about`` [rad/s]: the matrix (a, b, c, d) of d(i, w)/dt, the torque T0 - g w0 that the
        drive vector holds, and (load torque, its factor per newton, its slope, Coulomb torque, its
        slope, the inertia with the carried mass) for the energies."""
        ops, motor = self._ops, self.motor
        t_load, factor, load_slope = self._moving_terms(f_load, flow, about)
        spread = ops.tanh(about / COULOMB_SPEED)
        coulomb_slope = motor.coulomb_friction / COULOMB_SPEED * (1.0 - spread * spread)  # sech^2 without overflow
        t_coulomb = motor.coulomb_friction * spread
        inertia = self.inertia + factor * load_mass * self.travel_per_radian  # J + the carried mass through the screw
        slope = coulomb_slope + load_slope
        k, inductance = motor.torque_constant, motor.inductance
        matrix = (-resistance / inductance, -k / inductance, k / inertia, -(motor.viscous_friction + slope) / inertia)
        return matrix, t_load + t_coulomb - slope * about, (t_load, factor, load_slope, t_coulomb, coulomb_slope,
                                                              inertia)

    def _linearized(self, u, f_load, flow, load_mass, resistance, state, h, about):
        """One exact step of the linear part with the speed-dependent torques linearized at the
        motor speed ``about``; returns the end (current, speed) and the step's integrals and
        energies: int i, int w, int i^2, friction, screw loss, mechanical work."""
        ops, motor = self._ops, self.motor
        travel = self.travel_per_radian
        current, speed = state
        (a, b, c, d), held, (t_load, factor, load_slope, t_coulomb, coulomb_slope, inertia) = self._linear_terms(
            f_load, flow, load_mass, resistance, about)
        phi = expm2(a, b, c, d, h, ops)
        (i1, w1), equilibrium, y0, y1 = step_affine(a, b, c, d, phi, (current, speed),
                                                    (u / motor.inductance, -held / inertia))
        (int_i, int_w), (int_ii, _, int_ww) = step_integrals(a, b, c, d, h, equilibrium, y0, y1)
        carried = load_mass * travel * travel * 0.5 * (w1 * w1 - speed * speed)  # kinetic energy given to it
        mechanical = f_load * travel * int_w + carried
        # each linearized torque T0 + g (w - w0) does (T0 - g w0) int(w) + g int(w^2) of work
        friction = (motor.viscous_friction * int_ww + (t_coulomb - coulomb_slope * about) * int_w
                    + coulomb_slope * int_ww)
        screw_loss = ((t_load - load_slope * about) * int_w + load_slope * int_ww + factor / travel * carried
                      - mechanical)
        return (i1, w1), (int_i, int_w, int_ii, friction, screw_loss, mechanical)

    def _moving_terms(self, f_load, flow, speed):
        """(load torque [N m], its factor per newton, its slope in the speed [N m s/rad]) at motor
        ``speed``: :meth:`_load_factor` written out, this is the per-step path; at rest the
        blend's limit, half and half (a nut set moving leaves rest through the blend)."""
        ops = self._ops
        weight = power_flow_blend(flow, speed, ops)
        sigma = ops.where(flow > 0.0, 1.0, -1.0)
        factor = weight * self._forward + (1.0 - weight) * self._backward
        slope = ops.fmax(0.0, f_load * (self._forward - self._backward) * 2.0 * weight * (1.0 - weight)
                         * sigma / POWER_FLOW_SPEED)  # d/dw of f_load (w fwd + (1 - w) back)
        return f_load * factor, factor, slope

    # ------------------------------------------------------------------ coupling
    def coupling_prediction(self, u, f_load, load_mass: float, h):
        """What a co-simulation master needs to couple this drive implicitly with others: the nut's
        mean acceleration over the next step of h [s] with these inputs held, ``lambda_ddot_next``
        [m/s^2], and its derivatives per volt of ``u`` [m/s^2/V] and per newton of ``f_load``
        [m/s^2/N] (the drive's interface Jacobian). Changes nothing.

        The acceleration is that of :meth:`step` itself. The derivatives are those of one exact
        step linearized at the mean of the start and end speeds, the speed-dependent slopes held:
        exact for the linear part, which carries the inputs.
        """
        resistance, flow, state, _, pieces = self._step_start(u, f_load, h, load_mass)
        if pieces:
            state, _ = self._pieces(u, f_load, flow, load_mass, resistance, h, pieces)
        return self._coupling_terms(u, f_load, load_mass, h, state)

    def _coupling_terms(self, u, f_load, load_mass, h, end):
        """:meth:`coupling_prediction` from the step's end (current, speed) ``end``."""
        ops, travel, speed = self._ops, self.travel_per_radian, self.speed
        resistance, flow = self._step_terms(f_load, load_mass)
        w1 = end[1]
        (a, b, c, d), _, terms = self._linear_terms(f_load, flow, load_mass, resistance, 0.5 * (speed + w1))
        phi = expm2(a, b, c, d, h, ops)
        # the end state of x' = A x + g with g held is phi x0 + (phi - I) A^-1 g: linear in g,
        # which takes u / L in its current row and -factor f_load / inertia in its speed row
        per_volt = solve2(a, b, c, d, 1.0 / self.motor.inductance, 0.0)
        per_newton = solve2(a, b, c, d, 0.0, -terms[1] / terms[5])
        d_volt = phi[2] * per_volt[0] + phi[3] * per_volt[1] - per_volt[1]
        d_newton = phi[2] * per_newton[0] + phi[3] * per_newton[1] - per_newton[1]
        return travel * (w1 - speed) / h, travel * d_volt / h, travel * d_newton / h

    def _thermal_step(self, power: float, h: float) -> None:
        if self._ops.symbolic or self._thermal_h != h:  # floats: exp(A h) once per step size
            a, b, c, d, _ = self._thermal
            self._thermal_phi, self._thermal_h = expm2(a, b, c, d, h, self._ops), h
        a, b, c, d, c_w = self._thermal
        (self.winding_rise, self.housing_rise), *_ = step_affine(
            a, b, c, d, self._thermal_phi, (self.winding_rise, self.housing_rise), (power / c_w, 0.0))

    def outputs(self, u: float | None = None, f_load: float | None = None) -> tuple[float, ...]:
        """Values of :data:`OUTPUTS`: nut position [m] and speed [m/s], current [A], motor torque
        k i [N m], motor speed [rad/s], electrical power u i [W], mechanical power to the nut
        f_load lambda_dot [W], winding temperature [degC].

        The powers use the last step's voltage and nut force (``f_load``, plus the carried mass's
        share when a ``load_mass`` is given), or ``u`` and ``f_load`` when given.
        """
        u = self.voltage if u is None else u
        f_load = self.force if f_load is None else f_load
        lambda_dot = self.travel_per_radian * self.speed
        return (self.position, lambda_dot, self.current, self.motor.torque_constant * self.current, self.speed,
                u * self.current, f_load * lambda_dot, self.temperature_winding)

    # ------------------------------------------------------------------ linear model
    def linear_model(self, load_mass: float = 0.0):
        """The drive's linear part as a python-control state-space system.

        States (i [A], w [rad/s], lambda [m]); inputs (u [V], f_load [N]); outputs (lambda,
        i, w). Coulomb friction and the efficiencies are ideal (dropped, eta = 1), viscous
        friction and the winding at 25 degC are kept. ``load_mass`` [kg] is a mass the nut carries
        (the robot's, in the coupled co-simulation): it adds ``load_mass c^2`` to the inertia.
        """
        import control

        m = self.motor
        c = self.travel_per_radian
        k, inductance, inertia = m.torque_constant, m.inductance, self.inertia + load_mass * c * c
        a = [[-m.resistance / inductance, -k / inductance, 0.0],
             [k / inertia, -m.viscous_friction / inertia, 0.0],
             [0.0, c, 0.0]]
        b = [[1.0 / inductance, 0.0], [0.0, -c / inertia], [0.0, 0.0]]
        cm = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        return control.ss(a, b, cm, [[0.0, 0.0]] * 3, inputs=["u", "f_load"], outputs=["lambda", "current", "speed"],
                          states=["current", "speed", "lambda"])


class DriveColumns:
    """The inverse model of many drives at once, one drive per column (the sizing's screening).

    Holds, as (M,) arrays, exactly the figures :meth:`Drive.torque_demand` and
    :meth:`Drive.steady_voltage` read, so that those very methods broadcast over (N, M) samples
    of the nut's force and motion: one formula for one drive and for a whole catalog.
    """

    _ops = FLOAT_OPS
    torque_demand = Drive.torque_demand
    torque_of = Drive.torque_of
    torque_terms = Drive.torque_terms
    steady_voltage = Drive.steady_voltage
    _load_factor = Drive._load_factor

    def __init__(self, parts: Sequence[tuple[DCMotor, LeadScrew, Gear]], columns_each: int = 1):
        """A drive of each (motor, screw, gear) of ``parts``, in ``columns_each`` columns each (its
        three legs side by side, say)."""
        constants = np.repeat(np.array([_drive_constants(*part) for part in parts], dtype=float).reshape(-1, 4),
                              columns_each, axis=0)
        self.travel_per_radian, self.inertia, self._forward, self._backward = constants.T
        motors = [part[0] for part in parts]
        self.motor = SimpleNamespace(**{
            name: np.repeat(np.array([getattr(m, name) for m in motors], dtype=float), columns_each)
            for name in ("viscous_friction", "coulomb_friction", "resistance", "torque_constant")})
