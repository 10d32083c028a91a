"""One actuator: a DC motor turning a lead screw (through a gear) that drives the nut on its rail.

Inputs: the terminal voltage ``u`` [V] and ``f_load`` [N], the axial force the nut must receive
(the inverse dynamics' ``f10``, along +z1; the nut's own mass is already in it, so only rotating
inertia belongs here). Positive voltage turns the motor forward, which moves the nut along +z1.

Model, per communication step of length h with ``u`` and ``f_load`` held (zero-order hold), in
the three modes of the Modelica Standard Library's ``LossyGear`` (stuck, forward, backward):

    L di/dt = u - R(T_w) i - k w
    J dw/dt = k i - b w - T_c sign(w) - T_load          moving (w != 0)
    w = 0                                              stuck: the screw's friction holds the nut

with J = J_rotor + J_gear + J_screw / N^2 and the nut's travel per motor radian c = lead /
(2 pi N). The load torque follows the power flow, as in LossyGear:

    T_load = f_load c / (eta eta_gear)          motor drives the load (f_load and w of one sign)
    T_load = f_load c eta_low eta_gear          load drives the motor (eta_low < 0: self-locking)

so that the motor always puts in at least the power the nut delivers, at every speed: the
screw's loss (T_load - f_load c) w is never negative. A nut at rest stays stuck while the motor
torque k i lies in the holding band

    [min(F fwd, F bwd) - T_c, max(F fwd, F bwd) + T_c],   fwd = c / (eta eta_g), bwd = c eta_low eta_g

(:meth:`Drive.holding_band`), which crosses zero for a self-locking screw (eta_low < 0); it
leaves rest the moment the torque leaves the band, towards the edge it crossed, and a moving nut
whose speed reaches zero is caught again if its torque lies in the band. With ``stroke_min`` /
``stroke_max`` set, a nut that reaches an end stop is stopped there inelastically (its rotating
and carried kinetic energy goes into the stop, booked as ``Energy.stop``), and stays until the
torque pulls it away (the band open towards the stop).

Inside each mode the equations are linear and are integrated exactly (matrix exponential,
closed form for 2 x 2), for any h from 0.1 ms to 10 ms and beyond; a mode change inside a step
is located to rounding (the torque leaving the band in closed form, the speed reaching zero or
the nut reaching a stop by a safeguarded Newton iteration on the exact solution), and the step
goes on from it in the new mode. The energies are the exact integrals over each step, so the
account closes to rounding:

    electrical input = copper loss + friction loss + screw (and gear) loss + stop loss
                       + mechanical output + change of kinetic and magnetic energy.

The two-node thermal model (winding-housing, housing-ambient) is stepped exactly too, driven by
the step's mean copper loss; the winding's resistance follows its temperature.

With a :class:`CurrentLoop` the drive is current-controlled, as a servo amplifier runs it: the
input is the current set point ``current_ref`` [A] and the amplifier's PI current loop sets the
voltage. Its PI is tuned as the amplifiers' auto-tuning does, its zero on the winding's pole
(Ki / Kp = R / L), which makes the closed loop first order, i' = (i_ref - i) Kp / L; the
integrator's share of the voltage, R i + k w, is taken as settled, with the back-EMF held at its
value at the start of the step (its change within a step the loop corrects at the next). So the
amplifier applies

    u(t) = K (i_set - i(t)) + R i(t) + k w0,        L di/dt = K (i_set - i) - k (w - w0),

the voltage-mode equations with u_c = K i_set + k w0 in place of u and K in place of R: the
same exact step. i_set is i_ref within the amplifier's current limit (its peak current while
its I^2 t allowance lasts, then its continuous current). K is the loop's gain Kp, lowered for a
step whose first voltage would pass the amplifier's largest output so that it starts there (the
loop in saturation, then following); a step whose settled voltage R i_set + k w0 passes it is
run at that largest output (the voltage mode at the limit). The energy account holds with the
applied voltage: electrical input = u_c int i + (R - K) int i^2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from types import SimpleNamespace

import numpy as np

from pupu3_model.errors import DriveError
from pupu3_model.scalar_ops import FLOAT_OPS

from .linear2 import expm2, solve2, step_affine, step_integrals
from .motor import REFERENCE_TEMPERATURE, DCMotor
from .screw import Gear, LeadScrew
from .thermal import MAX_WINDING_TEMPERATURE, thermal_matrix  # a hotter step is refused

INPUT_VOLTAGE_FACTOR = 10.0
"""|u| may reach this many times the motor's supply voltage: beyond, a voltage is a typo."""
UNRATED_FORCE_LIMIT = 1e5
"""[N] the largest |f_load| on a screw whose static load rating is unknown (10 t)."""
MAX_STEP = 3600.0
"""[s] the longest step the drive takes (an hour: a thermal study's step)."""
_MAX_SUBSTEPS = 8  # a step whose mode changes is cut into at most this many sub-steps, each exact
MAX_NUT_SPEED = 100.0
"""[m/s] a step ending with the nut faster than this is refused (a runaway, beyond any screw)."""
MAX_LOAD_MASS = 1e6
"""[kg] the largest mass the nut may carry (the robot's mass matrix near its condition limit)."""
_TOTALS = 8  # a piece's integrals: int i, int w, int i^2, friction, screw loss, mechanical work, stop loss, int i w
_SUBSTEP = 5e-4  # [s] the longest sub-step of a step whose mode changes, unless that makes more than _MAX_SUBSTEPS
_EVENT_ITERATIONS = 10  # safeguarded Newton iterations that locate a mode change inside a piece (to rounding)


EMF_SHARE = 1.0 / 16.0
"""The share of the back-EMF's change within a step that the current loop leaves to the next step
(:meth:`Drive._current_law`): small, so that the current follows its set point as a PI does
within the step, and not 0, which would leave a motor without viscous friction no speed
equilibrium in the step's exact solution."""
INPUT_CURRENT_FACTOR = 10.0
"""|current_ref| may reach this many times the amplifier's peak current (or, without one, the
motor's stall current at its supply voltage): beyond, a set point is a typo."""


@dataclass(frozen=True)
class CurrentLoop:
    """A servo amplifier's PI current loop, as the drive closes it inside its step.

    ``gain`` Kp [V/A] (its integral gain is Kp R / L, the zero on the winding's pole: the closed
    loop's bandwidth is Kp / (2 pi L)); ``voltage_max`` [V] the largest output voltage (max
    duty x supply - drop); ``continuous_current`` and ``peak_current`` [A], the peak allowed for
    ``peak_duration`` [s] above the continuous (an I^2 t account of (I_peak^2 - I_cont^2)
    peak_duration); ``rate`` [Hz] the loop's sampling rate (its margins count the hold and one
    sample of delay).
    """

    gain: float
    voltage_max: float
    continuous_current: float
    peak_current: float
    peak_duration: float
    rate: float

    def __post_init__(self) -> None:
        for item in fields(CurrentLoop):  # its own figures; a subclass's added ones are not a loop's
            name, value = item.name, getattr(self, item.name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
                raise DriveError(f"current loop: {name} must be a positive finite number, got {value!r}")
        if self.peak_current < self.continuous_current:
            raise DriveError(f"current loop: peak_current {self.peak_current!r} A is below continuous_current"
                             f" {self.continuous_current!r} A")

    @classmethod
    def of(cls, amplifier, motor: DCMotor, supply: float | None = None,
           current_limit: float | None = None) -> CurrentLoop:
        """The loop of ``amplifier`` (a :class:`motor_models.Amplifier`) on ``motor`` at a
        ``supply`` [V] (default the motor's supply voltage): its gain for the amplifier's current
        bandwidth, Kp = 2 pi f_b L; its currents within ``current_limit`` [A] when given."""
        supply = motor.supply_voltage if supply is None else supply
        limit = math.inf if current_limit is None else current_limit
        return cls(gain=2.0 * math.pi * amplifier.current_bandwidth * motor.inductance,
                   voltage_max=amplifier.max_output_voltage(supply),
                   continuous_current=min(amplifier.continuous_current, limit),
                   peak_current=min(amplifier.peak_current, limit), peak_duration=amplifier.peak_duration,
                   rate=amplifier.current_loop_rate or _default_current_rate())

    @property
    def overload_allowance(self) -> float:
        """[A^2 s] the I^2 t above the continuous current the peak may use: (I_peak^2 - I_cont^2) t_peak."""
        return (self.peak_current**2 - self.continuous_current**2) * self.peak_duration

    def bandwidth(self, inductance: float) -> float:
        """[Hz] the closed loop's bandwidth on a winding of ``inductance`` [H]: Kp / (2 pi L)."""
        return self.gain / (2.0 * math.pi * inductance)


def _default_current_rate() -> float:
    from .components import DEFAULT_CURRENT_LOOP_RATE

    return DEFAULT_CURRENT_LOOP_RATE


def stops(stroke_min: float, stroke_max: float) -> dict[str, float]:
    """The :class:`Drive` keywords of end stops given as the FMUs write them: -+1e6 m and beyond
    (``pupu3_model.parameters.NO_LIMIT``) for none."""
    from pupu3_model.parameters import NO_LIMIT

    return {"stroke_min": -math.inf if stroke_min <= -NO_LIMIT else stroke_min,
            "stroke_max": math.inf if stroke_max >= NO_LIMIT else stroke_max}


def motion_direction(lambda_dot, lambda_ddot):
    """+1, -1 or 0: the direction the nut's motion is going, floats or arrays alike: the sign of
    its speed, or at rest the sign of its acceleration (the side it leaves rest towards); 0 at
    rest without acceleration (a dwell: the nut held)."""
    if lambda_dot.__class__ is float and lambda_ddot.__class__ is float:  # one sample (feedforward): stay lean
        moving = lambda_dot if lambda_dot != 0.0 else lambda_ddot
        return 1.0 if moving > 0.0 else -1.0 if moving < 0.0 else 0.0
    return np.where(np.not_equal(lambda_dot, 0.0), np.sign(lambda_dot), np.sign(lambda_ddot))


def efficiency_factor(force, direction, forward, backward):
    """The screw's load torque over the lossless one, ``force`` [N] moving in ``direction``
    (:func:`motion_direction`): ``forward`` (1 / eta, the motor drives the load: force and
    direction of one sign), ``backward`` (eta_low, the load drives the motor), and 1 where
    nothing moves or no force acts (the nut held: the screw's friction holds it, neither helping
    nor resisting the motor; :meth:`Drive.holding_band`). The power flow's rule of LossyGear;
    floats or arrays alike. With ``forward`` >= 1 >= ``backward`` the loss is never negative."""
    flow = force * direction
    if flow.__class__ is float:
        return forward if flow > 0.0 else backward if flow < 0.0 else 1.0
    return np.where(flow > 0.0, forward, np.where(flow < 0.0, backward, 1.0))


OUTPUTS = ("lambda", "lambda_dot", "current", "torque", "speed", "power_electrical", "power_mechanical",
           "temperature_winding", "u_mean")
"""The drive's outputs, in the order of :meth:`Drive.outputs` and of the FMU's outputs."""


@dataclass
class Energy:
    """Energies accumulated since the start [J]."""

    electrical: float = 0.0
    copper: float = 0.0
    friction: float = 0.0
    screw: float = 0.0
    mechanical: float = 0.0
    stop: float = 0.0
    """[J] the kinetic energy the end stops took from the nut's impacts (inelastic)."""

    def balance(self, stored_change: float) -> float:
        """Electrical input minus everything it went to: zero to rounding."""
        return self.electrical - (self.copper + self.friction + self.screw + self.stop + self.mechanical
                                  + stored_change)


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
    stroke_min, stroke_max : the end stops [m] on the rail, lambda within them (default: none).
    current_loop : the amplifier's current loop (:class:`CurrentLoop`): the drive is then
        current-controlled (``step``'s ``current_ref``); None (default): voltage-controlled (``u``).

    The step's methods branch only through ``_ops`` (:data:`pupu3_model.scalar_ops.FLOAT_OPS`),
    so that the native FMUs' build runs these very lines on CasADi's symbols
    (fmu_src/native/models.py) and generates the drive's C from them.
    """

    _ops = FLOAT_OPS

    def __init__(self, motor: DCMotor, screw: LeadScrew, gear: Gear | None = None, lambda0: float = 0.0,
                 stroke_min: float = -math.inf, stroke_max: float = math.inf, current_loop: CurrentLoop | None = None):
        if not stroke_min < stroke_max or math.isnan(lambda0) or not stroke_min <= lambda0 <= stroke_max:
            raise DriveError(f"the nut must start within its stops: stroke_min = {stroke_min!r} m <= lambda0 ="
                             f" {lambda0!r} m <= stroke_max = {stroke_max!r} m, stroke_min < stroke_max")
        self.stroke_min, self.stroke_max = float(stroke_min), float(stroke_max)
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
        self.current_loop = current_loop
        loop = current_loop
        # the loop's figures as the step reads them (the native build sets them from parameters)
        self._current_mode = 0.0 if loop is None else 1.0
        self._loop_gain = 0.0 if loop is None else loop.gain
        self._output_limit = 0.0 if loop is None else loop.voltage_max
        self._continuous_current = 0.0 if loop is None else loop.continuous_current
        self._peak_current = 0.0 if loop is None else loop.peak_current
        self._overload_allowance = 0.0 if loop is None else loop.overload_allowance
        self._emf_share = 1.0  # the share of k w in the step's electrical law (_current_law); 1 voltage-controlled
        self._current_ref_limit = INPUT_CURRENT_FACTOR * (
            motor.supply_voltage / motor.resistance if loop is None else loop.peak_current)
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
        self.overload = 0.0  # [A^2 s] the current loop's I^2 t used above its continuous current
        self.energy = Energy()
        self._stored0 = self.stored_energy()

    # ------------------------------------------------------------------ state
    @property
    def position(self) -> float:
        """Nut position lambda [m], within the stops (an angle a rounding past a stop reads as on it)."""
        ops = self._ops
        return ops.fmin(ops.fmax(self.lambda0 + self.travel_per_radian * self.angle, self.stroke_min), self.stroke_max)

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

    def holding_band(self, f_load):
        """(lowest, highest) motor torque [N m] at which the screw holds a nut at rest against
        ``f_load`` [N]: min/max(f_load fwd, f_load bwd) -+ T_c, the back-driving edge minus the
        motor's static friction to the lifting edge plus it (:func:`_drive_constants`' fwd and
        bwd). A self-locking screw's band (bwd < 0) holds any load without current; a
        back-drivable one needs at least the lower edge."""
        forward, backward = f_load * self._forward, f_load * self._backward
        friction, ops = self.motor.coulomb_friction, self._ops
        return ops.fmin(forward, backward) - friction, ops.fmax(forward, backward) + friction

    def screw_push(self, torque):
        """[N] the least force a motor ``torque`` [N m] pushing the nut delivers through the screw
        and gear, torque / fwd (the motor driving the load: :func:`_drive_constants`); floats or
        arrays."""
        return torque / self._forward

    def _load_factor(self, f_load, direction):
        """Load torque per newton of ``f_load`` [m] moving in ``direction``
        (:func:`efficiency_factor` times c): forward, back-driving, or lossless when held."""
        c = self.travel_per_radian
        return c * efficiency_factor(f_load, direction, self._forward / c, self._backward / c)

    def torque_demand(self, f_load, lambda_dot, lambda_ddot):
        """Motor torque [N m] that moves the nut along a motion against ``f_load`` (inverse model).

        ``lambda_dot`` [m/s] and ``lambda_ddot`` [m/s^2] are the nut's; floats or arrays of one
        shape. The sum of the load through the screw and gear (the power flow's efficiency,
        :func:`efficiency_factor`), the rotating inertia J w_dot, viscous friction b w and Coulomb
        friction T_c sign: the forward model's moving equation solved for k i, in the direction
        the motion is going (:func:`motion_direction`): at zero speed its limit from the side the
        nut accelerates to, so that it is continuous where a motion starts or ends. Held (no
        speed, no acceleration), it is the lossless f_load c, which lies in every holding band.
        The feedforward and the sizing's screening both use it.
        """
        return self.torque_of(*self.torque_terms(f_load, lambda_dot, lambda_ddot))

    def torque_terms(self, f_load, lambda_dot, lambda_ddot):
        """The terms of :meth:`torque_demand` that depend on the screw and gear, not the motor:
        (the load torque through screw and gear [N m], the motor's angular acceleration
        [rad/s^2], its speed w [rad/s], the direction of the motion). Screening computes them
        once for every motor that may drive that screw."""
        c = self.travel_per_radian
        direction = motion_direction(lambda_dot, lambda_ddot)
        return f_load * self._load_factor(f_load, direction), lambda_ddot / c, lambda_dot / c, direction

    def torque_of(self, load, angular_acceleration, speed, direction):
        """Motor torque k i [N m] from :meth:`torque_terms`: J w_dot + b w + T_c sign + the load
        torque."""
        motor = self.motor
        return (load + self.inertia * angular_acceleration + motor.viscous_friction * speed
                + motor.coulomb_friction * direction)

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

    def input_problem(self, u: float, f_load: float, load_mass: float = 0.0, current_ref: float = 0.0) -> str | None:
        """What makes these inputs unusable (which input, its value, the bound), or None.

        ``u`` must be finite with |u| <= :data:`INPUT_VOLTAGE_FACTOR` times the supply voltage,
        ``f_load`` finite within :attr:`force_limit`, ``load_mass`` in [0, :data:`MAX_LOAD_MASS`] kg,
        ``current_ref`` finite within :data:`INPUT_CURRENT_FACTOR` times the amplifier's peak
        current (without a current loop, the motor's stall current).
        """
        for name, value in (("u", u), ("f_load", f_load), ("load_mass", load_mass), ("current_ref", current_ref)):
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
        if not abs(current_ref) <= self._current_ref_limit:
            return (f"current_ref = {current_ref!r} A is beyond {self._current_ref_limit:g} A"
                    f" ({INPUT_CURRENT_FACTOR:g} times the current loop's peak current, or without one the stall"
                    f" current of {self.motor.name} at its supply voltage)")
        return None

    def step(self, u: float, f_load: float, h: float, load_mass: float = 0.0, current_ref: float = 0.0) -> None:
        """Advance by ``h`` [s] with terminal voltage ``u`` [V] (voltage-controlled) or the current
        set point ``current_ref`` [A] (with a current loop) and nut force ``f_load`` [N] held.

        Raises :class:`DriveError`, with the state left as it was, for inputs that
        :meth:`input_problem` refuses, a step size that is not a positive number, or a step whose
        end state would not be finite.
        """
        # written out, not input_problem(): this is the per-step path, and a NaN fails every comparison
        if not (abs(u) <= self._voltage_limit and abs(f_load) <= self._force_limit
                and 0.0 <= load_mass <= MAX_LOAD_MASS and 0.0 < h <= MAX_STEP
                and abs(current_ref) <= self._current_ref_limit):
            raise DriveError(self.input_problem(u, f_load, load_mass, current_ref)
                             or f"the step size must lie in (0, {MAX_STEP:g}] s, got {h!r}")
        saved = (self.current, self.speed, self.angle, self.winding_rise, self.housing_rise, self.voltage, self.force,
                 self.nut_acceleration, self.overload)
        energy = self.energy
        saved_energy = (energy.electrical, energy.copper, energy.friction, energy.screw, energy.mechanical)
        try:
            self._step(u, f_load, h, load_mass, current_ref)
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
         self.nut_acceleration, self.overload) = saved
        self.energy = Energy(*saved_energy)
        command = f"current_ref = {current_ref!r} A" if self.current_loop is not None else f"u = {u!r} V"
        raise DriveError(f"{what} after a step of {h!r} s with {command}, f_load = {f_load!r} N: the"
                         " step is refused and the drive stays where it was")

    def _step(self, u: float, f_load: float, h: float, load_mass: float, current_ref: float = 0.0) -> None:
        """:meth:`step` without its checks.

        ``load_mass`` [kg] is a mass the nut carries that the drive integrates itself: the nut
        must then receive ``f_load + load_mass lambda_ddot``, and the mass enters the step as the
        inertia ``load_mass c^2`` reflected through the screw (times its efficiency factor). The
        coupled co-simulation gives each drive the mass its nut carries when the three nuts
        accelerate alike here, and the rest of the robot's force as ``f_load``.
        """
        terms, state, totals, pieces = self._step_start(u, f_load, h, load_mass, current_ref)
        _, flow, applied, pole = terms
        if pieces:
            state, totals = self._pieces(applied, f_load, flow, load_mass, pole, h, pieces)
        self._step_end(f_load, h, load_mass, terms, state, totals)

    def _pieces(self, u, f_load, flow, load_mass, resistance, h, pieces):
        """The step from the present state as ``pieces`` sub-steps of h / pieces: the end (current,
        speed, angle) and the summed integrals (floats only: the native build loops in its C).
        ``u`` and ``resistance`` are the step's electrical law (:meth:`_step_terms`' applied
        voltage and pole), as in every piece."""
        state, totals = (self.current, self.speed, self.angle), (0.0,) * _TOTALS
        for _ in range(pieces):
            state, part = self._piece(u, f_load, flow, load_mass, resistance, state, h / pieces)
            totals = tuple(x + y for x, y in zip(totals, part, strict=True))
        return state, totals

    def _step_start(self, u, f_load, h, load_mass, current_ref=0.0):
        """The step as one stretch in one mode (:meth:`_quick`), and into how many sub-steps it
        must be cut instead (0: none): a step in which the mode changes runs as :meth:`_piece`
        sub-steps of at most :data:`_SUBSTEP`, each locating up to three changes of mode exactly
        (leaving rest, stopping, leaving rest again). Returns (:meth:`_step_terms`, the end
        (current, speed, angle), the integrals, the number of sub-steps)."""
        ops = self._ops
        terms = self._step_terms(f_load, load_mass, u, current_ref, h)
        _, flow, applied, pole = terms
        state, totals, one = self._quick(applied, f_load, flow, load_mass, pole, h)
        # h a rounding above a multiple of _SUBSTEP (a host stepping by differences of its time
        # points) takes as many pieces as the multiple: the same numbers whoever computed h
        pieces = ops.where(one, 0, ops.fmin(ops.fmax(ops.ceil(h / _SUBSTEP - 1e-9), 1), _MAX_SUBSTEPS))
        return terms, state, totals, pieces

    def _step_terms(self, f_load, load_mass, u, current_ref=0.0, h=0.0):
        """What every piece of a step holds: (the winding's resistance R [Ohm] at its temperature,
        the nut force [N] whose sign with the speed sets the power flow (the last step's
        acceleration of the carried mass included while the nut moves), the electrical law of
        the step: u_c [V] and K [Ohm] of an applied voltage u_c + (R - K) i(t), so that
        L di/dt = u_c - K i - k w). Voltage-controlled, u_c = u and K = R; with the current loop,
        :meth:`_current_law` over the step of ``h`` [s]."""
        motor, ops = self.motor, self._ops
        resistance = motor.resistance * (1.0 + motor.copper_temperature_coefficient
                                         * (motor.ambient_temperature + self.winding_rise - REFERENCE_TEMPERATURE))
        flow = ops.where(self.speed != 0.0, f_load + load_mass * self.nut_acceleration, f_load)
        if not ops.symbolic and not self._current_mode:  # the voltage-controlled float path stays lean
            return resistance, flow, u, resistance
        applied, pole, share = self._current_law(resistance, current_ref, h)
        current_mode = self._current_mode != 0.0
        self._emf_share = ops.where(current_mode, share, 1.0)  # read by every piece's _moving_system
        return resistance, flow, ops.where(current_mode, applied, u), ops.where(current_mode, pole, resistance)

    def current_set(self, current_ref):
        """[A] the set point the current loop follows: ``current_ref`` within the amplifier's limit,
        its peak current while the I^2 t allowance lasts, else its continuous current."""
        ops = self._ops
        limit = ops.where(self.overload >= self._overload_allowance, self._continuous_current, self._peak_current)
        return ops.fmin(ops.fmax(current_ref, -limit), limit)

    def _current_law(self, resistance, current_ref, h):
        """The current loop's electrical law for a step of ``h`` [s] (module docstring): (u_c [V],
        K [Ohm], the back-EMF's share a) such that L di/dt = u_c - K i - a k w and the applied
        voltage is u_c + (R - K) i + (1 - a) k w.

        Following: L di/dt = K (i_set - i) - k (lag + a (w - w_mid)). The PI's integrator, of
        integral time L / R, follows the back-EMF's ramp that much late: ``lag`` is L / R of the
        last step's acceleration; its change within the step is taken at :data:`EMF_SHARE` about
        its value w_mid at the step's middle (the share keeps the moving mode's speed an
        equilibrium when the motor has no viscous friction, so the step stays the exact one).
        K is the loop's gain, or lower so that the step starts at the largest output; where the
        settled voltage R i_set + k (w_mid - lag) passes it, the step is at the largest output
        (the voltage mode: K = R, a = 1)."""
        ops, k = self._ops, self.motor.torque_constant
        i_set, i0 = self.current_set(current_ref), self.current
        acceleration = self.nut_acceleration / self.travel_per_radian
        middle = self.speed + 0.5 * h * acceleration
        lag = self.motor.inductance / resistance * acceleration
        limit, gain = self._output_limit, self._loop_gain
        settled = resistance * i_set + k * (middle - lag)
        offset = k * (EMF_SHARE * (middle - self.speed) - lag)  # u_c - K i_set - a k w0
        first = gain * (i_set - i0) + resistance * i0 + k * self.speed + offset
        edge = ops.where(first > 0.0, limit, -limit)
        step = i_set - i0
        # K between R and Kp that puts the first voltage on the limit (u is monotone in i within a step)
        lowered = (edge - resistance * i0 - k * self.speed - offset) / ops.where(step == 0.0, 1.0, step)
        starts_over = ops.all_of(ops.fabs(first) > limit, step != 0.0)
        gain = ops.where(starts_over, ops.fmin(ops.fmax(lowered, resistance), gain), gain)
        saturated = ops.fabs(settled) > limit
        following = gain * i_set + EMF_SHARE * k * self.speed + offset
        return (ops.where(saturated, ops.where(settled > 0.0, limit, -limit), following),
                ops.where(saturated, resistance, gain), ops.where(saturated, 1.0, EMF_SHARE))

    def _step_end(self, f_load, h, load_mass, terms, state, totals) -> None:
        """Take the step's end (current, speed, angle) and its integrals: the energies, the nut's
        mean acceleration and force, the mean applied voltage, the current loop's I^2 t, and the
        winding's temperature. ``terms`` are :meth:`_step_terms`' of the step."""
        resistance, _, applied, pole = terms
        i1, w1, angle = state
        int_i, int_w, int_ii, friction, screw_loss, mechanical, stop, int_iw = totals
        e = self.energy
        copper = resistance * int_ii
        # the applied voltage is u_c + (R - K) i + (1 - a) k w: both terms exactly 0 voltage-controlled
        emf = (1.0 - self._emf_share) * self.motor.torque_constant
        e.electrical += applied * int_i + (resistance - pole) * int_ii + emf * int_iw
        e.copper += copper
        e.friction += friction
        e.mechanical += mechanical
        e.screw += screw_loss
        e.stop += stop

        self.nut_acceleration = self.travel_per_radian * (w1 - self.speed) / h
        self.current, self.speed, self.angle = i1, w1, angle
        self.voltage = applied + ((resistance - pole) * int_i + emf * int_w) / h  # the mean applied voltage
        self.force = f_load + load_mass * self.nut_acceleration
        ops = self._ops
        if ops.symbolic or self._current_mode:
            self.overload = ops.where(self._current_mode != 0.0, ops.fmin(ops.fmax(
                self.overload + int_ii - self._continuous_current**2 * h, 0.0), self._overload_allowance), 0.0)
        if self._thermal is not None:
            self._thermal_step(copper / h, h)

    def _piece(self, u, f_load, flow, load_mass, resistance, state, h):
        """One (sub-)step of h [s] from ``state`` (current, speed, angle), through its modes.

        Held at rest while the torque lies in the band (:meth:`_rest`), then moving until the
        speed reaches zero or the nut a stop (:meth:`_moving`), held again, moving again, and held
        for the rest of the piece (a third departure from rest, or a stretch it cannot be sure
        of, is not resolved: the nut is held to the piece's end). Returns (the end state, the
        integrals (int i, int w, int i^2, friction, screw loss, mechanical work, stop loss, int i w))."""
        ops = self._ops
        current, speed, angle = state
        left = h
        totals = (0.0 * current,) * _TOTALS
        unsure = []
        for _ in range(2):  # unrolled where traced
            held, current, direction, part = self._rest(u, f_load, resistance, current, speed, angle, left)
            totals, left = tuple(x + y for x, y in zip(totals, part, strict=True)), left - held
            (current, speed, angle), part, elapsed, doubt = self._moving(u, f_load, flow, load_mass, resistance,
                                                                          (current, speed, angle), direction, left)
            totals, left = tuple(x + y for x, y in zip(totals, part, strict=True)), left - elapsed
            unsure.append(doubt)
        held, end_current, direction, part = self._rest(u, f_load, resistance, current, speed, angle, left)
        # a nut still moving has used the whole piece (left is 0); one held may leave rest a third time
        unresolved = ops.any_of(ops.all_of(direction != 0.0, held < left), *unsure)
        end_current, part = ops.branch(unresolved, self._hold_to_end, _as_held, u, resistance, current, left,
                                       end_current, part)
        totals = tuple(x + y for x, y in zip(totals, part, strict=True))
        return (end_current, speed, angle), totals

    def _hold_to_end(self, u, resistance, current, left, end_current, part):
        """A hold of the whole ``left`` [s] from ``current``: (the end current, its integrals)."""
        int_i, int_ii = self._rest_integrals(u, resistance, current, left)
        return self._rest_current(u, resistance, current, left), (int_i, part[1], int_ii, *part[3:])

    # -- at rest
    def _rest_current(self, u, resistance, current, duration):
        """[A] the current after ``duration`` [s] with the rotor still: the electrical equation
        alone, L di/dt = u - R i."""
        settled = u / resistance
        return settled + (current - settled) * self._ops.exp(-duration * resistance / self.motor.inductance)

    def _rest_integrals(self, u, resistance, current, duration):
        """(int i, int i^2) over ``duration`` [s] with the rotor still (closed form)."""
        settled, tau = u / resistance, self.motor.inductance / resistance
        decay = self._ops.exp(-duration / tau)
        excess = current - settled
        return (settled * duration + excess * tau * (1.0 - decay),
                settled * settled * duration + 2.0 * settled * excess * tau * (1.0 - decay)
                + excess * excess * 0.5 * tau * (1.0 - decay * decay))

    def _stop_angles(self):
        """[rad] the motor angles at which the nut reaches ``stroke_min`` and ``stroke_max``."""
        c = self.travel_per_radian
        return (self.stroke_min - self.lambda0) / c, (self.stroke_max - self.lambda0) / c

    def _band_at(self, f_load, angle):
        """The holding band (:meth:`holding_band`) of a nut at rest at ``angle`` [rad], open
        towards an end stop it rests against (the stop holds any push into it)."""
        ops = self._ops
        low, high = self.holding_band(f_load)
        lowest, highest = self._stop_angles()  # the very numbers a stop event sets the angle to
        return ops.where(angle <= lowest, -math.inf, low), ops.where(angle >= highest, math.inf, high)

    def _rest(self, u, f_load, resistance, current, speed, angle, duration):
        """The hold at the start of a stretch of ``duration`` [s]: how long the nut stays at rest
        (0 if it moves), the current then [A], the direction it moves in then (0: held
        throughout) and the hold's integrals (:meth:`_held`; a nut that moves is not held)."""
        return self._ops.branch(speed == 0.0, self._held, self._not_held, u, f_load, resistance, current, speed, angle,
                                duration)

    def _not_held(self, u, f_load, resistance, current, speed, angle, duration):
        zero = 0.0 * current
        return zero, current, self._ops.where(speed > 0.0, 1.0, -1.0), (zero,) * _TOTALS

    def _held(self, u, f_load, resistance, current, speed, angle, duration):
        """:meth:`_rest` of a nut at rest. While held, k i(t) is monotone (L di/dt = u - R i): it
        leaves the band at most once, at t = (L / R) ln((i0 - u/R) / (i_edge - u/R))."""
        ops, k = self._ops, self.motor.torque_constant
        low, high = self._band_at(f_load, angle)
        settled = u / resistance
        up_now, down_now = k * current > high, k * current < low
        up_later, down_later = k * settled > high, k * settled < low
        edge = ops.where(up_later, high, ops.where(down_later, low, k * settled + 1.0)) / k  # beside settled
        ratio = (current - settled) / (edge - settled)
        exit_time = self.motor.inductance / resistance * ops.log(ops.fmax(ratio, 1.0))
        leaves = ops.all_of(ops.any_of(up_later, down_later), exit_time < duration)
        now = ops.any_of(up_now, down_now)
        held = ops.where(now, 0.0, ops.where(leaves, exit_time, duration))
        direction = ops.where(up_now, 1.0, ops.where(down_now, -1.0, ops.where(leaves, ops.where(up_later, 1.0, -1.0),
                                                                                 0.0)))
        end_current = ops.where(ops.all_of(leaves, ops.negate(now)), edge,
                                self._rest_current(u, resistance, current, held))
        int_i, int_ii = self._rest_integrals(u, resistance, current, held)
        zero = 0.0 * int_i
        return held, end_current, direction, (int_i, zero, int_ii, zero, zero, zero, zero, zero)

    # -- moving
    def _moving_system(self, u, f_load, factor, load_mass, resistance, direction):
        """The linear system of the moving mode in ``direction`` with the load torque ``factor``
        per newton [m]: the matrix (a, b, c, d) of d(i, w)/dt, its drive vector, and the inertia
        with the carried mass [kg m^2] (J in the matrix where that would not be positive: the
        stretch then refuses the mode, :meth:`_stretch`)."""
        ops, motor = self._ops, self.motor
        inertia = self.inertia + factor * load_mass * self.travel_per_radian  # J + the carried mass through the screw
        safe = ops.where(inertia > 0.0, inertia, self.inertia)
        k, inductance = motor.torque_constant, motor.inductance
        matrix = (-resistance / inductance, -self._emf_share * k / inductance, k / safe, -motor.viscous_friction / safe)
        drive = (u / inductance, -(f_load * factor + motor.coulomb_friction * direction) / safe)
        return matrix, drive, inertia

    def _moving(self, u, f_load, flow, load_mass, resistance, state, direction, duration):
        """Moving in ``direction`` for ``duration`` [s] from ``state`` (current, speed, angle), or
        until the speed reaches zero or the nut a stop: returns the end state (speed exactly 0 at
        such an event), the integrals and the time elapsed. Nothing moves in direction 0."""
        ops = self._ops
        duration = ops.where(direction == 0.0, 0.0, duration)
        return ops.branch(duration > 0.0, self._move, _no_move, u, f_load, flow, load_mass, resistance, state,
                          direction, duration)

    def _move(self, u, f_load, flow, load_mass, resistance, state, direction, duration):
        """:meth:`_moving` of a stretch that moves: in the power flow's mode, the motor driving the
        load (the forward factor) or the load the motor (the backward one). The mode ``flow``
        (the nut force with the last step's acceleration of the carried mass) predicts is taken
        where the stretch's work on the nut's load, f_load dlambda plus the carried mass's
        kinetic energy, comes out of its sign; else the other mode where its work does; else
        (the carried mass's inertia reversing the nut force within the stretch) the stretch is
        lossless. So the screw's loss, (factor / c - 1) x that work, is never negative."""
        ops = self._ops
        ahead = flow * direction > 0.0
        predicted = ops.where(ahead, self._forward, self._backward)
        first = self._stretch(u, f_load, predicted, load_mass, resistance, state, direction, duration)
        return ops.branch(first[4], _stretch_result, self._other_stretch, first,
                          ops.where(ahead, self._backward, self._forward), u, f_load, load_mass, resistance, state,
                          direction, duration)

    def _other_stretch(self, first, other, u, f_load, load_mass, resistance, state, direction, duration):
        second = self._stretch(u, f_load, other, load_mass, resistance, state, direction, duration)
        return self._ops.branch(second[4], _stretch_result, self._lossless_stretch, second, other, u, f_load,
                                load_mass, resistance, state, direction, duration)

    def _lossless_stretch(self, second, other, u, f_load, load_mass, resistance, state, direction, duration):
        return _stretch_result(self._stretch(u, f_load, self.travel_per_radian + 0.0 * other, load_mass, resistance,
                                             state, direction, duration))

    def _stretch(self, u, f_load, factor, load_mass, resistance, state, direction, duration):
        """A moving stretch with the load torque ``factor`` per newton [m]: (the end state, the
        integrals, the time elapsed, whether the step must be cut smaller, whether ``factor`` is
        the power flow's: see :meth:`_move`)."""
        ops = self._ops
        current, speed, angle = state
        start = (current, speed)
        matrix, drive, inertia = self._moving_system(u, f_load, factor, load_mass, resistance, direction)
        whole = _exact(matrix, drive, start, duration, ops)
        turns, unsure, bracket = _turning(matrix, drive, start, direction, duration, whole, ops)
        turned = ops.branch(turns, _speed_zero, _no_root, matrix, drive, start, direction, *bracket, ops)
        turned = ops.where(turns, turned, duration)  # no zero: the whole stretch
        (_, _), (_, int_w_turn, _, _, _) = ops.branch(turns, _exact, _as_computed, matrix, drive, start, turned, ops,
                                                    whole)
        # the stop, reached while the nut still moves along direction (its angle monotone there)
        stop_angle, to_stop = self._stop_ahead(angle, direction)
        at_stop = direction * int_w_turn >= to_stop
        elapsed = ops.branch(at_stop, _stop_reached, _no_root, matrix, drive, start, direction, 0.0 * turned, turned,
                             to_stop, to_stop - direction * int_w_turn, ops)
        event = ops.any_of(at_stop, turns)
        elapsed = ops.where(at_stop, elapsed, turned)
        end = ops.branch(event, _exact, _as_computed, matrix, drive, start, elapsed, ops, whole)
        state, totals, flows = self._stretch_end(f_load, factor, load_mass, state, direction, end, event, at_stop,
                                                 stop_angle)
        return state, totals, elapsed, unsure, ops.all_of(inertia > 0.0, flows)

    def _stop_ahead(self, angle, direction):
        """([rad] the angle of the stop ahead along ``direction``, the way left to it, >= 0)."""
        lowest, highest = self._stop_angles()
        stop_angle = self._ops.where(direction > 0.0, highest, lowest)
        return stop_angle, direction * (stop_angle - angle)

    def _stretch_end(self, f_load, factor, load_mass, state, direction, end, event, at_stop, stop_angle):
        """A stretch's end state, its integrals with the energies, and whether its work on the
        nut's load has the sign of ``factor``'s power flow, from its exact ``end`` ((i, w), (int i,
        int w, int i^2, int w^2)): at an event the nut stops, and the kinetic energy the rotor and
        the carried mass still have goes into the stop (or, at a speed's zero, the rounding left
        of it into friction)."""
        ops, c, motor = self._ops, self.travel_per_radian, self.motor
        speed, angle = state[1], state[2]
        (i1, w1), (int_i, int_w, int_ii, int_ww, int_iw) = end
        carried = load_mass * c * c * 0.5 * (w1 * w1 - speed * speed)  # kinetic energy given to the carried mass
        mechanical = f_load * c * int_w + carried
        friction = motor.viscous_friction * int_ww + motor.coulomb_friction * direction * int_w
        screw_loss = f_load * factor * int_w + factor / c * carried - mechanical
        flows = ops.any_of(factor == c, ops.all_of(factor > c, mechanical >= 0.0),
                           ops.all_of(factor < c, mechanical <= 0.0))
        rotor, mass = 0.5 * self.inertia * w1 * w1, 0.5 * load_mass * c * c * w1 * w1
        stopped = ops.all_of(event, at_stop)  # on the stop exactly, not a rounding before or past it
        stop = ops.where(stopped, rotor + mass, 0.0 * rotor)
        friction = friction + ops.where(ops.all_of(event, ops.negate(at_stop)), rotor + mass, 0.0)
        mechanical = mechanical - ops.where(event, mass, 0.0)
        return ((i1, ops.where(event, 0.0, w1), ops.where(stopped, stop_angle, angle + int_w)),
                (int_i, int_w, int_ii, friction, screw_loss, mechanical, stop, int_iw), flows)

    # -- the step's quick path
    def _quick(self, u, f_load, flow, load_mass, resistance, h):
        """The step as one stretch in one mode, when it is one: (the end state, the integrals,
        whether it is: a nut held throughout, or moving without reaching zero speed or a stop,
        in the power flow's mode). Otherwise :meth:`_step_start` cuts the step into
        :meth:`_piece` sub-steps, which locate the changes of mode; most steps are one mode, and
        this costs them two exact solutions, not a piece's search."""
        state = (self.current, self.speed, self.angle)
        return self._ops.branch(self.speed == 0.0, self._quick_held, self._quick_moving, u, f_load, flow, load_mass,
                                resistance, state, h)

    def _quick_held(self, u, f_load, flow, load_mass, resistance, state, h):
        _, current, direction, totals = self._held(u, f_load, resistance, state[0], state[1], state[2], h)
        return (current, state[1], state[2]), totals, direction == 0.0

    def _quick_moving(self, u, f_load, flow, load_mass, resistance, state, h):
        """:meth:`_quick` of a moving nut, in the mode ``flow`` predicts; a step whose work does
        not have that mode's sign (:meth:`_move` then tries the other), or that reaches zero
        speed or a stop, is not one stretch in one mode."""
        ops = self._ops
        current, speed, angle = state
        direction = ops.where(speed > 0.0, 1.0, -1.0)
        factor = ops.where(flow * direction > 0.0, self._forward, self._backward)
        matrix, drive, inertia = self._moving_system(u, f_load, factor, load_mass, resistance, direction)
        whole = _exact(matrix, drive, (current, speed), h, ops)
        turns, unsure, _ = _turning(matrix, drive, (current, speed), direction, h, whole, ops)
        stop_angle, to_stop = self._stop_ahead(angle, direction)
        at_stop = direction * whole[1][1] >= to_stop
        end, totals, flows = self._stretch_end(f_load, factor, load_mass, state, direction, whole, turns != turns,
                                               at_stop, stop_angle)
        one = ops.all_of(ops.negate(ops.any_of(turns, unsure, at_stop)), inertia > 0.0, flows)
        return end, totals, one

    # ------------------------------------------------------------------ coupling
    def coupling_prediction(self, u, f_load, load_mass: float, h, current_ref: float = 0.0):
        """What a co-simulation master needs to couple this drive implicitly with others: the nut's
        mean acceleration over the next step of h [s] with these inputs held, ``lambda_ddot_next``
        [m/s^2], and its derivatives per volt of ``u`` [m/s^2/V], per newton of ``f_load``
        [m/s^2/N] and per ampere of ``current_ref`` [m/s^2/A] (the drive's interface Jacobian;
        per volt is 0 with a current loop, per ampere 0 without, or while the loop is saturated
        or at its current limit). Changes nothing.

        The acceleration is that of :meth:`step` itself. The derivatives are those of the mode
        the step ends in, over the whole step: exact where the step stays in one mode; 0 for a
        nut the screw holds (a small change of the inputs keeps it held).
        """
        terms, state, _, pieces = self._step_start(u, f_load, h, load_mass, current_ref)
        if pieces:
            state, _ = self._pieces(terms[2], f_load, terms[1], load_mass, terms[3], h, pieces)
        return self._coupling_terms(u, f_load, load_mass, h, state, current_ref)

    def _coupling_terms(self, u, f_load, load_mass, h, end, current_ref=0.0):
        """:meth:`coupling_prediction` from the step's end (current, speed, angle) ``end``."""
        ops, travel, speed = self._ops, self.travel_per_radian, self.speed
        resistance, flow, applied, pole = self._step_terms(f_load, load_mass, u, current_ref, h)
        w1 = end[1]
        direction = ops.where(w1 > 0.0, 1.0, ops.where(w1 < 0.0, -1.0, 0.0))
        factor = ops.where(flow * direction > 0.0, self._forward, self._backward)
        (a, b, c, d), _, inertia = self._moving_system(applied, f_load, factor, load_mass, pole, direction)
        phi = expm2(a, b, c, d, h, ops)
        # the end state of x' = A x + g with g held is phi x0 + (phi - I) A^-1 g: linear in g,
        # which takes u_c / L in its current row and -factor f_load / inertia in its speed row
        per_applied = solve2(a, b, c, d, 1.0 / self.motor.inductance, 0.0)
        per_newton = solve2(a, b, c, d, 0.0, -factor / inertia)
        moving = ops.where(direction == 0.0, 0.0, travel / h)
        by_applied = moving * (phi[2] * per_applied[0] + phi[3] * per_applied[1] - per_applied[1])
        # u_c = K i_set + k w0 follows current_ref by K where the loop follows it (K = Kp, within the limit)
        current_mode = self._current_mode != 0.0
        i_set = self.current_set(current_ref)
        follows = ops.all_of(current_mode, pole != resistance, i_set == current_ref)
        return (travel * (w1 - speed) / h, ops.where(current_mode, 0.0, by_applied),
                moving * (phi[2] * per_newton[0] + phi[3] * per_newton[1] - per_newton[1]),
                ops.where(follows, pole * by_applied, 0.0))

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
        f_load lambda_dot [W], winding temperature [degC], the mean terminal voltage applied over
        the last step ``u_mean`` [V].

        The powers use the last step's voltage and nut force (``f_load``, plus the carried mass's
        share when a ``load_mass`` is given), or ``u`` (voltage-controlled only: with a current
        loop the voltage is the loop's) and ``f_load`` when given.
        """
        u = self.voltage if u is None else self._ops.where(self._current_mode != 0.0, self.voltage, u)
        f_load = self.force if f_load is None else f_load
        lambda_dot = self.travel_per_radian * self.speed
        return (self.position, lambda_dot, self.current, self.motor.torque_constant * self.current, self.speed,
                u * self.current, f_load * lambda_dot, self.temperature_winding, self.voltage)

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



def _as_held(u, resistance, current, left, end_current, part):
    return end_current, part


def _no_move(u, f_load, flow, load_mass, resistance, state, direction, duration):
    zero = 0.0 * state[0]
    return state, (zero,) * _TOTALS, zero, zero != zero


def _exact(matrix, drive, start, duration, ops, _=None):
    """The exact step of d(i, w)/dt = A (i, w) + drive over ``duration`` [s] from ``start``: the
    end (i, w) and (int i, int w, int i^2, int w^2, int i w)."""
    a, b, c, d = matrix
    phi = expm2(a, b, c, d, duration, ops)
    end, equilibrium, y0, y1 = step_affine(a, b, c, d, phi, start, drive)
    (int_i, int_w), (int_ii, int_iw, int_ww) = step_integrals(a, b, c, d, duration, equilibrium, y0, y1)
    # integrals of squares, >= 0: not a rounding below on the scale of the equilibrium
    return end, (int_i, int_w, ops.fmax(int_ii, 0.0), ops.fmax(int_ww, 0.0), int_iw)



def _stretch_result(stretch, *_):
    """A stretch's (end state, integrals, time elapsed, whether to cut the step)."""
    return stretch[:4]


def _as_computed(matrix, drive, start, duration, ops, computed):
    return computed


def _turning(matrix, drive, start, direction, duration, whole, ops):
    """Whether the moving mode's speed reaches zero within ``duration`` [s] (``whole``: its exact
    end), whether that is unsure (the step must be cut smaller), and the bracket (low, high,
    e(low) > 0, e(high)) of its first zero, e = direction x speed. e has at most one extremum
    before the stretch's end (two exponentials; an oscillating mode's next one is flagged), so
    the zero lies in [0, first extremum] if e falls from the start, else in [extremum, end]."""
    current, speed = start
    w1 = whole[0][1]
    extremum, half_period = _first_extremum(matrix, drive, start, ops)
    early = ops.fmin(extremum, duration)
    (_, w_early), _ = ops.branch(early < duration, _exact, _as_computed, matrix, drive, start, early, ops, whole)
    falling = ops.all_of(speed != 0.0, direction * (matrix[2] * current + matrix[3] * speed + drive[1]) < 0.0)
    low = ops.where(falling, 0.0 * early, early)
    high = ops.where(falling, early, duration)
    e_low, e_high = direction * ops.where(falling, speed, w_early), direction * ops.where(falling, w_early, w1)
    turns = ops.all_of(e_high <= 0.0, high > low, e_low > 0.0)
    # an oscillating mode's second extremum within the stretch, or a zero the bracket missed (an
    # extremum too close to the start to tell from rounding)
    unsure = ops.any_of(ops.all_of(half_period < duration, extremum + half_period < duration),
                        ops.all_of(direction * w1 <= 0.0, ops.negate(turns)))
    return turns, unsure, (low, high, e_low, e_high)


def _no_root(matrix, drive, start, direction, low, high, e_low, e_high, ops):
    return high


def _speed_zero(matrix, drive, start, direction, low, high, e_low, e_high, ops):
    """[s] where direction x speed, e_low > 0 at ``low`` and e_high <= 0 at ``high``, reaches 0."""
    return _root(matrix, drive, start, direction, low, high, e_low, e_high, False, 0.0, ops)


def _stop_reached(matrix, drive, start, direction, low, high, e_low, e_high, ops):
    """[s] where the angle turned along direction reaches the stop (e = the way left)."""
    return _root(matrix, drive, start, direction, low, high, e_low, e_high, True, e_low, ops)


def _root(matrix, drive, start, direction, low, high, e_low, e_high, on_angle, to_stop, ops):
    """The zero of the event function e (> 0 at ``low``, <= 0 at ``high``) of the moving mode's
    exact solution: direction x speed, or the way left to the stop, ``to_stop`` less the angle
    turned along direction (``on_angle``). Newton's iteration from the secant's guess, kept
    inside the bracket (bisection where a Newton step would leave it), to rounding."""
    a, b, c, d = matrix
    equilibrium = solve2(a, b, c, d, -drive[0], -drive[1])
    y0 = (start[0] - equilibrium[0], start[1] - equilibrium[1])
    t = low + (high - low) * e_low / ops.fmax(e_low - e_high, 1e-300)
    for _ in range(_EVENT_ITERATIONS):
        phi = expm2(a, b, c, d, t, ops)
        y = (phi[0] * y0[0] + phi[1] * y0[1], phi[2] * y0[0] + phi[3] * y0[1])
        current, speed = y[0] + equilibrium[0], y[1] + equilibrium[1]
        turned = solve2(a, b, c, d, y[0] - y0[0], y[1] - y0[1])[1] + t * equilibrium[1]
        value = ops.where(on_angle, to_stop - direction * turned, direction * speed)
        slope = ops.where(on_angle, -direction * speed, direction * (c * current + d * speed + drive[1]))
        low, high = ops.where(value > 0.0, t, low), ops.where(value > 0.0, high, t)
        newton = t - value / ops.where(slope == 0.0, 1e-300, slope)
        t = ops.where(ops.all_of(newton > low, newton < high), newton, 0.5 * (low + high))
    return high  # e <= 0 there: the event has happened


_NO_EXTREMUM = 1e300  # [s] "never", for the first extremum of a speed that has none ahead


def _first_extremum(matrix, drive, start, ops):
    """([s] the first time t > 0 at which the moving mode's speed has an extremum (dw/dt = 0),
    or :data:`_NO_EXTREMUM`; [s] half the period of an oscillating mode, between its extrema, or
    :data:`_NO_EXTREMUM`). With exp(A t) = k0 I + k1 A (Sylvester, as :func:`expm2`), dw/dt(t)
    = k0 z_w + k1 (c z_i + d z_w), z = dx/dt(0): one root for real eigenvalues, a row of them
    pi / omega apart for complex ones."""
    a, b, c, d = matrix
    z_i = a * start[0] + b * start[1] + drive[0]
    z_w = c * start[0] + d * start[1] + drive[1]
    p, half = 0.5 * (a + d), 0.5 * (a - d)
    disc = half * half + b * c
    scale = ops.fabs(a) + ops.fabs(b) + ops.fabs(c) + ops.fabs(d)
    return ops.branch(disc > 1e-12 * scale * scale, _real_extremum, _oscillating_extremum, c, d, p, disc, z_i, z_w,
                      ops)


def _real_extremum(c, d, p, disc, z_i, z_w, ops):
    q = ops.sqrt(disc)
    forward, backward = c * z_i + (d - p + q) * z_w, c * z_i + (d - p - q) * z_w  # e1 P = e2 Q, P and Q
    ratio = backward / ops.where(forward == 0.0, 1e-300, forward)
    time = ops.log(ops.fmax(ratio, 1.0)) / (2.0 * q)
    # a ratio a rounding above 1 is the start itself (dw/dt = 0 there: a nut leaving rest)
    return ops.where(ops.all_of(forward != 0.0, ratio > 1.0 + 1e-9), time, _NO_EXTREMUM), _NO_EXTREMUM + 0.0 * time


def _oscillating_extremum(c, d, p, disc, z_i, z_w, ops):
    omega = ops.sqrt(ops.fmax(-disc, 1e-300))
    # z_w cos(omega t) + (c z_i + (d - p) z_w) / omega sin(omega t) = 0: the first t > 0
    phase = ops.atan2(-z_w, (c * z_i + (d - p) * z_w) / omega)
    phase = ops.where(phase <= 0.0, phase + math.pi, phase)
    return phase / omega, math.pi / omega
