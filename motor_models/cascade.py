"""Cascaded control as a servo amplifier runs it, designed with python-control on the robot's modes.

The structure of maxon's EPOS4 (hardware reference: a PI current loop at 25 kHz, a PI speed loop
and a position loop at 2.5 kHz; ESCON has the current and speed loops, its position loop runs in
the host): per leg

    i_ref = i_ff + Kw (w_ref - w) + (Kw / Ti) integral(w_ref - w),   w_ref = w_ff + Kv (lambda_ref - lambda) / c

with the velocity feedforward w_ff = lambda_dot_ref / c and the current feedforward i_ff of the
drive's inverse model (``Drive.torque_demand`` / k), and the current loop closed inside the drive
(``motor_models.drive.CurrentLoop``). The speed and position loops run at the controller period.

The robot couples the legs through its actuator-space mass matrix M. With one controller on
every leg, the loop matrix is diagonal in M's eigenvectors, so the robot's modes are exactly the
loops to check: mode k carries the mass m_k (an eigenvalue of M), reflected to the motor as
J + m_k c^2 / (eta eta_gear) (the screw's power flow when the motor drives). Each loop is designed
on the modes at the motion's start, middle and end poses and meets its phase-margin target on
the worst of them; :class:`LoopCheck` reports the worst mode's crossover, margins, pose and mode.

Plants (continuous, each sampled with a zero-order hold at its loop's period):

- current: i / u = (J s + b) / ((L s + R)(J s + b) + k^2), under the PI Kp (1 + R / (L s)) and one
  sample of computing delay, at the amplifier's current-loop rate;
- speed: w / i_ref = k / (J s + b) x 1 / (tau_c s + 1), the closed current loop (tau_c = L / Kp);
- position: lambda / w_ref, the closed speed loop followed by c / s.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from pupu3_model.scalar_ops import FLOAT_OPS

from .control_design import DesignError, LoopMargins
from .drive import CurrentLoop, Drive

POSES = ("start", "middle", "end")
"""The poses of the motion whose modes each loop is checked on."""
SPEED_CROSSOVERS_HZ = (400.0, 315.0, 250.0, 200.0, 160.0, 125.0, 100.0, 80.0, 63.0, 50.0, 40.0, 31.5, 25.0, 20.0,
                       16.0, 12.5, 10.0, 8.0, 6.3, 5.0, 4.0, 3.15, 2.5, 2.0)
"""Speed-loop crossovers tried, highest first, when none is asked for."""
SPEED_TO_POSITION = 4.0
"""The speed loop's crossover over the position loop's (pupu3's choice: the inner loop four times
faster, so the position loop sees it as nearly 1; no maker publishes its tuning rule)."""
INTEGRAL_RATIOS = (0.25, 0.15, 0.1, 0.06)
"""1 / (w_c Ti) tried for the speed PI, the integral's zero this fraction below crossover."""
MIN_GAIN_MARGIN = 2.0
"""The least gain margin (6 dB) a designed loop keeps on every mode."""
PHASE_TOLERANCE_DEG = 0.5
"""[deg] how far below its target a mode's phase margin may fall (the design is on a continuous model)."""


@dataclass(frozen=True)
class ModalPlant:
    """One mode of the robot at one pose: ``pose`` (start, middle, end), ``mode`` (1, 2, 3 from the
    lightest), ``mass`` [kg] the eigenvalue of M, ``inertia`` [kg m^2] J + m c^2 / (eta eta_gear) at the motor."""

    pose: str
    mode: int
    mass: float
    inertia: float


@dataclass(frozen=True)
class LoopCheck:
    """A loop's worst mode: its ``crossover_hz`` [Hz], ``phase_margin_deg`` [deg] and
    ``gain_margin`` (inf: none), and the ``pose`` and ``mode`` it comes from (the one of least
    phase margin), with that mode's ``mass`` [kg]."""

    loop: str
    crossover_hz: float
    phase_margin_deg: float
    gain_margin: float
    pose: str
    mode: int
    mass: float


@dataclass(frozen=True)
class CascadeDesign:
    """A designed cascade: speed PI ``speed_gain`` Kw [A s/rad] and ``speed_integral_time`` Ti [s],
    position P ``position_gain`` Kv [1/s] (nut speed per metre of error), at ``period`` [s]; the
    targets; the checks of the current, speed and position loops on their worst modes
    (``checks``), and the modes; ``integral`` the speed PI's sampled integral (b0, b1, a1)."""

    speed_gain: float
    speed_integral_time: float
    position_gain: float
    period: float
    speed_crossover_hz: float
    position_crossover_hz: float
    phase_margin_deg: float
    current_loop: CurrentLoop
    checks: tuple[LoopCheck, ...]
    modes: tuple[ModalPlant, ...] = field(repr=False)
    integral: tuple = field(repr=False, default=(0.0, 0.0, 0.0))

    def check(self, loop: str) -> LoopCheck:
        return next(c for c in self.checks if c.loop == loop)


def modal_plants(drive: Drive, mass_matrices) -> tuple[ModalPlant, ...]:
    """The robot's modes at each pose: the eigenvalues of each 3 x 3 actuator-space mass matrix
    [kg] of ``mass_matrices`` (start, middle, end), reflected through ``drive``'s screw and gear
    with their efficiency when the motor drives (``Drive._forward``: c / (eta eta_gear))."""
    plants = []
    for pose, matrix in zip(POSES, mass_matrices, strict=True):
        masses = np.linalg.eigvalsh(0.5 * (np.asarray(matrix, float) + np.asarray(matrix, float).T))
        for mode, mass in enumerate(masses, start=1):
            plants.append(ModalPlant(pose, mode, float(mass),
                                     drive.inertia + float(mass) * drive.travel_per_radian * drive._forward))
    return tuple(plants)


@functools.lru_cache(maxsize=512)
def _held_plant(kind: str, figures: tuple, inertia: float, period: float):
    """A modal plant sampled with a zero-order hold by python-control, as (numerator of each
    output, their common denominator) in z: ``kind`` "current" (u -> i) or "speed" (i_ref -> w
    and -> the nut position over c, sharing one state space). Cached: the same few modes are
    checked for every crossover the design tries."""
    import control
    from scipy.signal import ss2tf

    k, inductance, resistance, viscous, gain = figures
    if kind == "current":  # states (i, w): L i' = u - R i - k w, J w' = k i - b w
        a = [[-resistance / inductance, -k / inductance], [k / inertia, -viscous / inertia]]
        b, c = [[1.0 / inductance], [0.0]], [[1.0, 0.0]]
    else:  # states (i, w, angle): the closed current loop, i' = (i_ref - i) Kp / L
        # and a fourth state, decoupled, that nothing drives or sees: scipy's expm (the hold's
        # exponential of states and input) takes milliseconds on a 4 x 4 matrix and
        # microseconds on a 5 x 5 one; its pole e^-1 cancels in each output's response
        a = [[-gain / inductance, 0.0, 0.0, 0.0], [k / inertia, -viscous / inertia, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0],
             [0.0, 0.0, 0.0, -1.0 / period]]
        b, c = [[gain / inductance], [0.0], [0.0], [0.0]], [[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]]
    held = control.sample_system(control.ss(a, b, c, np.zeros((len(c), 1))), period, method="zoh")
    numerators, denominator = ss2tf(np.asarray(held.A), np.asarray(held.B), np.asarray(held.C), np.asarray(held.D))
    return numerators, denominator


def _figures(drive: Drive, loop: CurrentLoop) -> tuple:
    m = drive.motor
    return (m.torque_constant, m.inductance, m.resistance, m.viscous_friction, loop.gain)


def frequency_margins(response, period: float, poles: np.ndarray) -> LoopMargins:
    """Margins of a sampled loop from its frequency response ``response(z)`` on the unit circle up
    to the Nyquist frequency of ``period`` [s] (factors evaluated apart, so that no polynomial of
    the whole loop loses digits to near-cancellations at z = 1): the least phase margin over its
    gain crossovers [deg], the least gain margin over its phase crossovers below |L| = 1 (how
    much the gain may rise: a type-2 loop's low-frequency phase is not a margin; inf where there
    is none), the highest gain crossover and that phase crossover [Hz]. ``poles``: the closed
    loop's; one outside the unit circle leaves no margin (a pole on z = 1 within rounding is the
    free rotor's, which the current loop leaves free)."""
    from scipy.optimize import brentq

    nyquist = math.pi / period
    w = np.logspace(math.log10(nyquist) - 5.0, math.log10(nyquist * (1.0 - 1e-6)), 600)
    values = response(np.exp(1j * w * period))
    log_gain = np.log(np.abs(values))
    phase = np.unwrap(np.angle(values))

    def at(x: float) -> complex:
        return complex(response(np.exp(1j * np.array([x]) * period))[0])

    def phase_near(x: float, reference: float) -> float:
        value = np.angle(at(x))
        return value + 2.0 * math.pi * round((reference - value) / (2.0 * math.pi))

    crossings = np.nonzero(np.sign(log_gain[:-1]) != np.sign(log_gain[1:]))[0]
    gain_crossovers = [brentq(lambda x: math.log(abs(at(x))), w[k], w[k + 1], xtol=1e-12 * w[k]) for k in crossings]
    phase_margins = [math.degrees(math.remainder(phase_near(x, phase[k]) + math.pi, 2.0 * math.pi))
                     for x, k in zip(gain_crossovers, crossings, strict=True)]
    shifted = (phase + math.pi) / (2.0 * math.pi)  # -180 deg crossings, mod 360
    turns = np.nonzero(np.floor(shifted[:-1]) != np.floor(shifted[1:]))[0]
    gain_margins, phase_crossovers = [], []
    for k in turns:
        level = math.floor(max(shifted[k], shifted[k + 1])) * 2.0 * math.pi - math.pi
        x = brentq(lambda y, lv=level, ref=phase[k]: phase_near(y, ref) - lv, w[k], w[k + 1], xtol=1e-12 * w[k])
        magnitude = abs(at(x))
        if magnitude < 1.0:
            gain_margins.append(1.0 / magnitude)
            phase_crossovers.append(x)
    stable = bool(np.all(np.abs(poles) < 1.0 + 1e-7))
    if not stable:
        return LoopMargins(0.0, -math.inf, max(gain_crossovers, default=math.nan) / (2 * math.pi), math.nan)
    if not gain_crossovers:
        return LoopMargins(math.inf, math.inf, math.nan, math.nan)
    k = int(np.argmin(gain_margins)) if gain_margins else -1
    return LoopMargins(min(gain_margins, default=math.inf), min(phase_margins), max(gain_crossovers) / (2 * math.pi),
                       phase_crossovers[k] / (2 * math.pi) if gain_margins else math.nan)


def _pi(gain: float, integral_gain: float, period: float) -> tuple[np.ndarray, np.ndarray]:
    """A PI Kp + Ki / s with its integral by Tustin, (numerator, denominator) in z:
    (Kp (z - 1) + Ki T / 2 (z + 1)) / (z - 1)."""
    half = 0.5 * integral_gain * period
    return np.array([gain + half, half - gain]), np.array([1.0, -1.0])


def current_margins(drive: Drive, loop: CurrentLoop, inertia: float) -> LoopMargins:
    """The amplifier's current loop on the motor carrying ``inertia`` [kg m^2]: its PI
    Kp (1 + R / (L s)), Tustin at its rate, one sample of computing delay, the plant held."""
    m, period = drive.motor, 1.0 / loop.rate
    (plant,), den = _held_plant("current", _figures(drive, loop), inertia, period)
    num_c, den_c = _pi(loop.gain, loop.gain * m.resistance / m.inductance, period)
    den_c = np.polymul(den_c, [1.0, 0.0])  # the sample of computing delay

    def response(z):
        return np.polyval(num_c, z) / np.polyval(den_c, z) * np.polyval(plant, z) / np.polyval(den, z)

    return frequency_margins(response, period, np.roots(np.polyadd(np.polymul(den_c, den), np.polymul(num_c, plant))))


def speed_margins(drive: Drive, loop: CurrentLoop, inertia: float, controller, period: float) -> LoopMargins:
    """The sampled speed loop of a mode: the PI ``controller`` (numerator, denominator in z) on
    the held speed plant (through the closed current loop)."""
    (speed, _), den = _held_plant("speed", _figures(drive, loop), inertia, period)
    num_c, den_c = controller

    def response(z):
        return np.polyval(num_c, z) / np.polyval(den_c, z) * np.polyval(speed, z) / np.polyval(den, z)

    return frequency_margins(response, period, np.roots(np.polyadd(np.polymul(den_c, den), np.polymul(num_c, speed))))


def position_margins(drive: Drive, loop: CurrentLoop, inertia: float, controller, position_gain: float,
                     period: float) -> LoopMargins:
    """The sampled position loop of a mode: (Kv / c) C P_lambda / (1 + C P_w), P_w and P_lambda =
    c P_w / s the held plants from the current set point to the speed and to the nut position
    (one state space: one denominator); the whole cascade's closed-loop poles decide stability."""
    (speed, angle), den = _held_plant("speed", _figures(drive, loop), inertia, period)
    num_c, den_c = controller  # lambda / c is the motor's angle: Kv lambda / c = Kv angle

    def response(z):
        c_z = np.polyval(num_c, z) / np.polyval(den_c, z)
        d_z = np.polyval(den, z)
        return position_gain * c_z * np.polyval(angle, z) / d_z / (1.0 + c_z * np.polyval(speed, z) / d_z)

    closed = np.polyadd(np.polymul(den_c, den), np.polymul(num_c, np.polyadd(speed, position_gain * angle)))
    return frequency_margins(response, period, np.roots(closed))


def _worst(name: str, plants, margins: list[LoopMargins]) -> LoopCheck:
    k = min(range(len(plants)), key=lambda j: (margins[j].phase_margin_deg, margins[j].gain_margin))
    m = margins[k]
    return LoopCheck(name, m.crossover_hz, m.phase_margin_deg, m.gain_margin, plants[k].pose, plants[k].mode,
                     plants[k].mass)


def _distinct(plants):
    """One plant per distinct inertia (legs equal by symmetry differ in the last digits)."""
    seen, kept = {}, []
    for p in plants:
        key = float(f"{p.inertia:.10g}")
        if key not in seen:
            seen[key] = len(kept)
            kept.append(p)
    return kept, [seen[float(f"{p.inertia:.10g}")] for p in plants]


def design_cascade(drive: Drive, loop: CurrentLoop, mass_matrices, period: float,
                   position_crossover_hz: float | None = None, phase_margin_deg: float = 60.0) -> CascadeDesign:
    """Design the speed PI and position P of ``drive`` under ``loop`` at the controller ``period``
    [s], on the modes of the robot's ``mass_matrices`` at the start, middle and end poses.

    ``position_crossover_hz`` None takes the highest the drive allows (speed crossovers of
    :data:`SPEED_CROSSOVERS_HZ`, the position loop :data:`SPEED_TO_POSITION` lower); both loops
    meet ``phase_margin_deg`` on their worst mode (within :data:`PHASE_TOLERANCE_DEG`) with a gain
    margin of at least :data:`MIN_GAIN_MARGIN`. Raises :class:`DesignError` when no crossover does.
    """
    from threadpoolctl import threadpool_limits

    # the design's matrices are 3 x 3 to 5 x 5: a second BLAS thread only costs (its wake-up took
    # 2-5 ms a matrix exponential on a loaded 2-core machine, against 30 us on one thread)
    with threadpool_limits(limits=1, user_api="blas"):
        return _design(drive, loop, mass_matrices, period, position_crossover_hz, phase_margin_deg)


def _design(drive, loop, mass_matrices, period, position_crossover_hz, phase_margin_deg) -> CascadeDesign:
    plants = modal_plants(drive, mass_matrices)
    kept, index = _distinct(plants)
    if position_crossover_hz is not None:
        if not (math.isfinite(position_crossover_hz) and position_crossover_hz > 0.0):
            raise DesignError(f"crossover_hz must be positive, got {position_crossover_hz!r}")
        candidates = (SPEED_TO_POSITION * position_crossover_hz,)
    else:
        candidates = tuple(f for f in SPEED_CROSSOVERS_HZ if f * period < 0.2)
    last = (f"at a controller period of {period * 1e3:g} ms no speed crossover of {SPEED_CROSSOVERS_HZ[-1]:g} Hz"
            f" or more lies below a fifth of its rate ({0.2 / period:g} Hz): shorten the step")
    current = [current_margins(drive, loop, p.inertia) for p in kept]
    current_check = _worst("current", plants, [current[i] for i in index])
    for speed_hz in candidates:
        if speed_hz * period >= 0.25:
            last = (f"speed crossover {speed_hz:g} Hz is too close to the Nyquist frequency of the"
                    f" {period * 1e3:g} ms controller period")
            continue
        estimate = _lightest_phase_margin(drive, loop, kept, period, speed_hz)
        if position_crossover_hz is None and estimate < phase_margin_deg - 3.0:
            last = (f"at a speed crossover of {speed_hz:g} Hz the lightest mode would keep about {estimate:.0f} deg"
                    " (continuous estimate with the hold's delay)")
            continue
        try:
            return _design_at(drive, loop, plants, kept, index, period, speed_hz, phase_margin_deg, current_check)
        except DesignError as error:
            last = str(error)
    if not candidates:
        raise DesignError(last)
    wanted = (f"position crossover {position_crossover_hz:g} Hz" if position_crossover_hz is not None
              else f"any speed crossover from {candidates[-1]:g} to {candidates[0]:g} Hz")
    raise DesignError(f"no cascade with {wanted} keeps {phase_margin_deg:g} deg on every mode of the robot: {last}")


def _design_at(drive, loop, plants, kept, index, period, speed_hz, phase_margin_deg, current_check) -> CascadeDesign:
    """The cascade at one speed crossover: the speed PI designed on the heaviest mode for the
    crossover and margin (the hold's half-period delay counted), so that the position loop, at
    :data:`SPEED_TO_POSITION` below, finds every mode's speed loop at least that fast; then both
    checked on every mode (a lighter mode's speed loop crosses over higher, with less phase)."""
    w_c = 2.0 * math.pi * speed_hz
    heaviest = max(kept, key=lambda p: p.inertia)
    m = drive.motor  # w / i_ref = k / (J s + b) / (s L / Kp + 1): the closed current loop's lag
    response = m.torque_constant / ((heaviest.inertia * 1j * w_c + m.viscous_friction)
                                    * (1j * w_c * m.inductance / loop.gain + 1.0))
    phase = math.atan2(response.imag, response.real) - w_c * period / 2.0
    failure = None
    for ratio in INTEGRAL_RATIOS:
        # PM = 180 + phase - atan(ratio) (the PI's lag at crossover): the ratio must leave the target
        if math.degrees(math.pi + phase - math.atan(ratio)) < phase_margin_deg:
            failure = (f"at a speed crossover of {speed_hz:g} Hz the speed loop keeps at most"
                       f" {math.degrees(math.pi + phase - math.atan(ratio)):.1f} deg")
            continue
        integral_time = 1.0 / (ratio * w_c)
        shape = abs(complex(1.0 + 1.0 / (integral_time * 1j * w_c)))
        gain = 1.0 / (abs(response) * shape)
        controller = _pi(gain, gain / integral_time, period)
        speed = [speed_margins(drive, loop, p.inertia, controller, period) for p in kept]
        speed_check = _worst("speed", plants, [speed[i] for i in index])
        if not _meets(speed_check, phase_margin_deg):
            failure = (f"at a speed crossover of {speed_hz:g} Hz the worst mode (pose {speed_check.pose}, mode"
                       f" {speed_check.mode}) keeps {speed_check.phase_margin_deg:.1f} deg, gain margin"
                       f" {speed_check.gain_margin:.3g}")
            continue
        position_hz = speed_hz / SPEED_TO_POSITION
        position_gain = 2.0 * math.pi * position_hz  # |L| ~ Kv / w below the speed loop
        position = [position_margins(drive, loop, p.inertia, controller, position_gain, period) for p in kept]
        position_check = _worst("position", plants, [position[i] for i in index])
        if not _meets(position_check, phase_margin_deg):
            failure = (f"at a position crossover of {position_hz:g} Hz the worst mode (pose {position_check.pose},"
                       f" mode {position_check.mode}) keeps {position_check.phase_margin_deg:.1f} deg")
            continue
        half = 0.5 * gain / integral_time * period  # the Tustin integral y_k = y_(k-1) + T/2 Ki (e_k + e_(k-1))
        return CascadeDesign(speed_gain=gain, speed_integral_time=integral_time, position_gain=position_gain,
                             period=period, speed_crossover_hz=speed_hz, position_crossover_hz=position_hz,
                             phase_margin_deg=phase_margin_deg, current_loop=loop,
                             checks=(current_check, speed_check, position_check), modes=plants,
                             integral=(half, half, -1.0))
    raise DesignError(failure or f"no speed PI at {speed_hz:g} Hz")


def _lightest_phase_margin(drive: Drive, loop: CurrentLoop, kept, period: float, speed_hz: float) -> float:
    """[deg] about the phase margin the lightest mode's speed loop keeps when the heaviest crosses
    over at ``speed_hz`` (continuous plants, the hold's half-period delay, the PI's smallest
    integral ratio): a cheap bound that spares the sampled checks of a hopeless crossover."""
    from scipy.optimize import brentq

    m = drive.motor
    light, heavy = min(p.inertia for p in kept), max(p.inertia for p in kept)
    w_c, tau = 2.0 * math.pi * speed_hz, m.inductance / loop.gain

    def plant(w: float, inertia: float) -> complex:
        return m.torque_constant / ((inertia * 1j * w + m.viscous_friction) * (1j * w * tau + 1.0))

    gain = 1.0 / abs(plant(w_c, heavy))  # the PI's proportional part dominates above its zero
    top = math.pi / period
    if abs(gain * plant(top, light)) >= 1.0:
        return -math.inf
    at_crossover = math.log(abs(gain * plant(w_c, light)))
    w = w_c if at_crossover <= 0.0 else brentq(lambda x: math.log(abs(gain * plant(x, light))), w_c, top)
    return 180.0 + math.degrees(math.atan2(plant(w, light).imag, plant(w, light).real) - w * period / 2.0
                                - math.atan(INTEGRAL_RATIOS[-1] * w_c / w))


def _meets(check: LoopCheck, target: float) -> bool:
    return (math.isfinite(check.crossover_hz) and check.phase_margin_deg >= target - PHASE_TOLERANCE_DEG
            and check.gain_margin >= MIN_GAIN_MARGIN)


class CascadeController:
    """The speed and position loops of one leg, run once per controller period.

    ``update`` takes the reference nut position [m] and velocity [m/s], the measured nut position
    [m] and motor speed [rad/s], and the current feedforward [A]; it returns the current set
    point [A] within ``current_limit`` [A] (the integrator holds while the set point is limited
    in the direction the error pushes: anti-windup).
    """

    def __init__(self, design: CascadeDesign, travel_per_radian: float, current_limit: float, ops=FLOAT_OPS):
        self.design = design
        self.travel = travel_per_radian
        self.limit = current_limit
        self._ops = ops
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0 * self.limit
        self.previous_error = 0.0 * self.limit

    def update(self, reference: float, velocity: float, measured: float, speed: float, feedforward: float) -> float:
        """One controller period; floats, or with ``ops`` = ``ARRAY_OPS`` (pupu3_model.scalar_ops)
        arrays of many legs at once, the design's gains and the limit arrays of theirs."""
        d, ops, limit = self.design, self._ops, self.limit
        speed_ref = (velocity + d.position_gain * (reference - measured)) / self.travel
        error = speed_ref - speed
        b0, b1, a1 = d.integral
        integral = b0 * error + b1 * self.previous_error - a1 * self.integral
        wanted = feedforward + d.speed_gain * error + integral
        current = ops.fmin(ops.fmax(wanted, -limit), limit)
        free = ops.any_of(current == wanted, ops.all_of(wanted > limit, error < 0),
                          ops.all_of(wanted < -limit, error > 0))
        self.integral = ops.where(free, integral, self.integral)
        self.previous_error = error
        return current
