"""PID position loops for the drives, designed with python-control.

The design works on the drive's linear plant from terminal voltage to nut position
(``Drive.linear_model``): it places the loop's gain crossover at a target frequency with a
target phase margin, counting the zero-order hold's half-period delay, reports the margins of
the sampled loop (``control.stability_margins`` on ``control.sample_system`` of plant and
controller), and gives the discrete controller that runs at the controller period.

The controller is a PID with a filtered derivative, in series form for the design,

    C(s) = K (1 + 1 / (Ti s)) (1 + Td s) / (1 + Td s / N),

and parallel form to run: ``Kp e + Ki integral(e) + Kd s/(Tf s + 1) e`` with Tf = Td / N. Each
part is discretized by ``control.sample_system`` (Tustin). On top: feedforward of the voltage the
drive needs along the reference (from the inverse dynamics' force and the reference nut motion),
saturation at the supply voltage with anti-windup (the integrator holds while the output is
saturated in the direction the error pushes), and an optional current limit.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from pupu3_model.errors import ParameterError

from .drive import Drive


class DesignError(ParameterError):
    """The requested crossover and phase margin cannot be met by a PID on this plant."""


@dataclass(frozen=True)
class LoopMargins:
    """Stability margins of a sampled position loop, as ``control.stability_margins`` finds them:
    ``gain_margin`` (ratio; inf when the phase never crosses -180 deg), ``phase_margin_deg``
    [deg], the gain crossover ``crossover_hz`` [Hz] and the phase crossover
    ``phase_crossover_hz`` [Hz] (nan when there is none)."""

    gain_margin: float
    phase_margin_deg: float
    crossover_hz: float
    phase_crossover_hz: float


@dataclass(frozen=True)
class PidDesign:
    """A designed PID position loop.

    Gains are parallel-form: ``kp`` [V/m], ``ki`` [V/(m s)], ``kd`` [V s/m], ``tf`` [s] the
    derivative filter's time constant. ``crossover`` [rad/s] and ``phase_margin`` [deg] are the
    targets; ``margins`` (:class:`LoopMargins`) what ``control.stability_margins`` finds on the
    sampled loop. ``plant``, ``controller`` are continuous python-control transfer
    functions; ``loop`` the sampled open loop; ``integral`` and ``derivative`` the sampled parts
    the controller runs.
    """

    kp: float
    ki: float
    kd: float
    tf: float
    period: float
    crossover: float
    phase_margin: float
    margins: LoopMargins = field(compare=False)
    plant: object = field(compare=False, repr=False)
    controller: object = field(compare=False, repr=False)
    loop: object = field(compare=False, repr=False)
    discrete: object = field(compare=False, repr=False)
    integral: tuple = field(compare=False, repr=False)
    derivative: tuple = field(compare=False, repr=False)


def position_plant(drive: Drive, load_mass: float = 0.0):
    """Transfer function from terminal voltage [V] to nut position [m] (ideal efficiencies), the
    nut carrying ``load_mass`` [kg]."""
    import control

    return control.ss2tf(drive.linear_model(load_mass)[0, 0])


def sampled_margins(controller, plant, period: float) -> LoopMargins:
    """Margins of the sampled loop: the discrete ``controller`` times ``plant`` held (ZOH)."""
    import control

    loop = controller * control.sample_system(plant, period, method="zoh")
    # The polynomial method finds the crossovers on the unit circle in milliseconds, but for these
    # loops python-control judges it at risk of rounding (and it can be off by 0.3 %) and falls
    # back to its frequency-response method, 0.1-0.2 s a call. So each polynomial crossover is
    # refined on the loop's own frequency response, |L| = 1 and arg L = -180 deg solved by
    # Brent's method within 5 % of it; where that fails, the frequency-response method decides.
    gm, pm, _, w_pc, w_gc, _ = control.stability_margins(loop, method="poly")
    refined = _refined_margins(loop, period, w_pc, w_gc)
    if refined is not None:
        gm, pm, w_pc, w_gc = refined
    else:
        with warnings.catch_warnings():  # it may say that it falls back to the frequency-response method
            warnings.simplefilter("ignore", UserWarning)
            gm, pm, _, w_pc, w_gc, _ = control.stability_margins(loop)
    return LoopMargins(gain_margin=float(gm), phase_margin_deg=float(pm), crossover_hz=float(w_gc) / (2 * math.pi),
                       phase_crossover_hz=float(w_pc) / (2 * math.pi))


def _refined_margins(loop, period: float, w_pc: float, w_gc: float) -> tuple[float, float, float, float] | None:
    """(gain margin, phase margin [deg], phase crossover, gain crossover [rad/s]) of the sampled
    ``loop`` with its crossovers solved on its frequency response L(e^{j w T}) (Brent's method)
    within 5 % of the polynomial method's ``w_pc`` and ``w_gc``; None when either has no sign
    change there (no phase crossover, or one the polynomial method missed)."""
    from scipy.optimize import brentq

    nyquist = math.pi / period

    def response(w: float) -> complex:
        return complex(loop(np.exp(1j * w * period)))

    def log_gain(w: float) -> float:
        return math.log(abs(response(w)))

    def phase_from_crossing(w: float) -> float:  # arg L + 180 deg, in radians, wrapped to (-pi, pi]
        value = response(w)
        return math.remainder(math.atan2(value.imag, value.real) + math.pi, 2.0 * math.pi)

    roots = []
    for w, equation in ((w_gc, log_gain), (w_pc, phase_from_crossing)):
        if not (math.isfinite(w) and 0.0 < w < nyquist):
            return None
        low, high = 0.95 * w, min(1.05 * w, nyquist * (1.0 - 1e-9))
        if not equation(low) * equation(high) < 0.0:
            return None
        roots.append(brentq(equation, low, high, xtol=1e-12 * w, rtol=4 * np.finfo(float).eps))
    gain_crossover, phase_crossover = roots
    at_gc = response(gain_crossover)
    phase_margin = math.degrees(math.remainder(math.atan2(at_gc.imag, at_gc.real) + math.pi, 2.0 * math.pi))
    return 1.0 / abs(response(phase_crossover)), phase_margin, phase_crossover, gain_crossover


def loop_margins(design: PidDesign, drive: Drive, load_mass: float) -> LoopMargins:
    """The designed controller's margins on ``drive`` carrying ``load_mass`` [kg]: how the loop
    designed at one pose fares where the robot's reflected mass is another."""
    return sampled_margins(design.discrete, position_plant(drive, load_mass), design.period)


AUTO_CROSSOVERS_HZ = (25.0, 20.0, 16.0, 12.5, 10.0, 8.0, 6.3, 5.0, 4.0, 3.2, 2.5, 2.0, 1.6, 1.25, 1.0, 0.8, 0.63, 0.5)
"""Crossovers tried, highest first, when none is asked for."""


def design_pid(drive: Drive, crossover_hz: float | None = None, phase_margin_deg: float = 60.0,
               period: float = 1e-3, derivative_filter: float = 10.0, integral_ratio: float = 0.2,
               load_mass: float = 0.0) -> PidDesign:
    """Design the position PID of ``drive`` for a gain crossover and phase margin.

    Parameters
    ----------
    crossover_hz : target gain crossover frequency [Hz]; None takes the highest of
        :data:`AUTO_CROSSOVERS_HZ` that the drive and the controller period allow.
    phase_margin_deg : target phase margin [deg].
    period : controller period [s] (the co-simulation's communication step).
    derivative_filter : N, the derivative's filter ratio (Tf = Td / N).
    integral_ratio : 1 / (crossover Ti): the integral's zero sits this fraction below crossover.
    load_mass : mass the nut carries [kg] (the robot's reflected mass at the design pose).

    Raises
    ------
    DesignError
        When a PID cannot give that phase at that crossover (lower one of them), or when the
        crossover is too close to the controller's Nyquist frequency.
    """
    if crossover_hz is None:
        last = None
        for candidate in AUTO_CROSSOVERS_HZ:
            try:
                return design_pid(drive, candidate, phase_margin_deg, period, derivative_filter, integral_ratio,
                                  load_mass)
            except DesignError as error:
                last = error
        raise DesignError(f"no crossover from {AUTO_CROSSOVERS_HZ[-1]:g} to {AUTO_CROSSOVERS_HZ[0]:g} Hz gives a"
                          f" {phase_margin_deg:g} deg loop on this drive; at {AUTO_CROSSOVERS_HZ[-1]:g} Hz: {last}")
    import control

    w_c = 2.0 * math.pi * crossover_hz
    if not (math.isfinite(w_c) and w_c > 0):
        raise DesignError(f"crossover_hz must be positive, got {crossover_hz!r}")
    if w_c * period > 0.5 * math.pi:
        raise DesignError(f"crossover {crossover_hz:g} Hz is too close to the Nyquist frequency of the "
                          f"{period * 1e3:g} ms controller period (keep it below {0.25 / period:g} Hz)")
    plant = position_plant(drive, load_mass)
    response = complex(plant(1j * w_c))
    phase_plant = math.atan2(response.imag, response.real)
    if phase_plant > 0:  # unwrap: the position plant lags by 90 deg or more
        phase_plant -= 2.0 * math.pi
    phase_plant -= w_c * period / 2.0  # the zero-order hold's half-period delay
    needed = -math.pi + math.radians(phase_margin_deg) - phase_plant
    n = derivative_filter
    if needed <= -math.atan(integral_ratio):  # a PI suffices
        ti = 1.0 / (w_c * math.tan(-needed)) if needed < 0 else math.inf
        td = 0.0
    else:
        ti = 1.0 / (integral_ratio * w_c)
        lead = needed + math.atan(integral_ratio)
        most = math.asin((n - 1.0) / (n + 1.0))
        if lead >= most:
            reachable = math.degrees(most - math.atan(integral_ratio) + phase_plant + math.pi)
            raise DesignError(
                f"phase margin {phase_margin_deg:g} deg at {crossover_hz:g} Hz is out of reach of a PID with"
                f" derivative filter {n:g} on this drive (at most {reachable:.1f} deg):"
                " lower the crossover or the margin")
        t = math.tan(lead)  # solve atan(x) - atan(x / N) = lead for x = w_c Td, smaller root
        x = ((1.0 - 1.0 / n) - math.sqrt((1.0 - 1.0 / n) ** 2 - 4.0 * t * t / n)) / (2.0 * t / n)
        td = x / w_c
    s = control.tf("s")
    shape = (1 + 1 / (ti * s)) if math.isfinite(ti) else control.tf(1, 1)
    if td > 0:
        shape = shape * (1 + td * s) / (1 + td / n * s)
    gain = 1.0 / abs(complex(shape(1j * w_c)) * response)
    tf_ = td / n
    ki = gain / ti if math.isfinite(ti) else 0.0
    kp = gain * (1.0 + td / ti) - ki * tf_ if math.isfinite(ti) else gain
    kd = gain * td - kp * tf_
    controller = gain * shape

    integral_c = control.tf([ki], [1.0, 0.0])
    integral = control.sample_system(integral_c, period, method="tustin")
    if kd > 0:
        derivative = control.sample_system(control.tf([kd, 0.0], [tf_, 1.0]), period, method="tustin")
    else:
        derivative = control.tf([0.0], [1.0], period)
    controller_d = control.tf([kp], [1.0], period) + integral + derivative
    loop = controller_d * control.sample_system(plant, period, method="zoh")
    margins = sampled_margins(controller_d, plant, period)
    # the design works on the continuous plant with the hold's half-period delay: at long periods
    # that approximation fails, so the sampled loop itself must be stable and keep its margins
    largest_pole = float(np.max(np.abs(control.feedback(loop, 1).poles())))
    if not (largest_pole < 1.0 and math.isfinite(margins.crossover_hz)
            and margins.phase_margin_deg >= 0.5 * phase_margin_deg and margins.gain_margin > 1.5):
        raise DesignError(
            f"at a controller period of {period * 1e3:g} ms the sampled loop designed for {crossover_hz:g} Hz is"
            f" {'unstable' if largest_pole >= 1.0 else 'without margin'} (closed-loop pole |z| = {largest_pole:.3g},"
            f" gain margin {margins.gain_margin:.3g}): shorten the step or lower the crossover")
    return PidDesign(kp=kp, ki=ki, kd=kd, tf=tf_, period=period, crossover=w_c, phase_margin=phase_margin_deg,
                     margins=margins, plant=plant, controller=controller, loop=loop, discrete=controller_d,
                     integral=_first_order(integral), derivative=_first_order(derivative))


def _first_order(system) -> tuple[float, float, float]:
    """(b0, b1, a1) of a discrete first-order y_k = b0 e_k + b1 e_{k-1} - a1 y_{k-1}."""
    num = np.atleast_1d(np.squeeze(system.num[0][0]))
    den = np.atleast_1d(np.squeeze(system.den[0][0]))
    num = np.concatenate([np.zeros(2 - len(num)), num]) if len(num) < 2 else num
    den = np.concatenate([np.zeros(2 - len(den)), den]) if len(den) < 2 else den
    if den[0] == 0.0:  # a static gain written as 0 z + c over 0 z + 1
        return (float(num[-1] / den[-1]), 0.0, 0.0)
    return (float(num[0] / den[0]), float(num[1] / den[0]), float(den[1] / den[0]))


def feedforward_voltage(drive: Drive, f_load: float, lambda_dot: float, lambda_ddot: float) -> float:
    """The voltage [V] the drive needs to follow a nut motion against ``f_load``:
    :meth:`Drive.voltage_demand`, the drive's inverse model."""
    return drive.voltage_demand(f_load, lambda_dot, lambda_ddot)


class PidController:
    """The discrete position loop of one drive, run once per controller period.

    ``update`` takes the reference and measured nut positions [m], the feedforward voltage [V]
    and the measured motor speed [rad/s] (for the current limit), and returns the terminal
    voltage [V] within the supply.
    """

    def __init__(self, design: PidDesign, supply_voltage: float, current_limit: float | None = None,
                 resistance: float | None = None, torque_constant: float | None = None):
        self.design = design
        self.supply = supply_voltage
        self.current_limit = current_limit
        if current_limit is not None and (resistance is None or torque_constant is None):
            raise ParameterError("a current limit needs the motor's resistance and torque constant")
        self.resistance, self.torque_constant = resistance, torque_constant
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0
        self.derivative = 0.0
        self.previous_error = 0.0
        self.saturated = False

    def update(self, reference: float, measured: float, feedforward: float = 0.0, speed: float = 0.0) -> float:
        d = self.design
        error = reference - measured
        b0, b1, a1 = d.integral
        integral = b0 * error + b1 * self.previous_error - a1 * self.integral
        c0, c1, e1 = d.derivative
        derivative = c0 * error + c1 * self.previous_error - e1 * self.derivative
        wanted = feedforward + d.kp * error + integral + derivative
        low, high = -self.supply, self.supply
        if self.current_limit is not None:  # |u - k w| <= R I_max keeps the steady current within the limit
            back_emf = self.torque_constant * speed
            band = self.resistance * self.current_limit
            low, high = max(low, back_emf - band), min(high, back_emf + band)
        u = min(max(wanted, low), high)
        self.saturated = u != wanted
        if not self.saturated or (wanted > high and error < 0) or (wanted < low and error > 0):
            self.integral = integral  # anti-windup: hold the integrator while it would wind further
        self.derivative = derivative
        self.previous_error = error
        return u
