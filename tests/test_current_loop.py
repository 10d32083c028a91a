"""The amplifier inside the drive (a current-controlled mode) and the cascade on the robot's modes.

Checked against independent formulations: the voltage-mode drive stepped at the amplifier's own
current-loop period under a discrete PI (what the amplifier does), the energy account and the sign
of every loss on a grid including zero speed, the I2t limit's analytic duration, the robot's modes
as the issue measured them, and each loop's margins recomputed from the frequency response of its
modal plant with scipy's discretization and numpy (not python-control, not the product's code).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import cont2discrete

from motor_models import (
    DEFAULT_AMPLIFIER,
    DEFAULT_MOTOR,
    DEFAULT_SCREW,
    CurrentLoop,
    Drive,
    load_amplifier,
    load_motor,
    load_screw,
)
from motor_models.cascade import design_cascade
from pupu3_model.errors import DriveError

MOTOR, SCREW, AMPLIFIER = load_motor(DEFAULT_MOTOR), load_screw(DEFAULT_SCREW), load_amplifier(DEFAULT_AMPLIFIER)
LOOP = CurrentLoop.of(AMPLIFIER, MOTOR)


def discrete_pi_reference(set_points, f_load: float, h: float, mass: float, loop: CurrentLoop = LOOP):
    """The amplifier as it runs: every 1 / rate a PI (Kp, Ki = Kp R / L, integrator held while the
    output sits at the limit) sets the voltage, held over the period, on the voltage-mode drive."""
    drive, integral, out = Drive(MOTOR, SCREW), 0.0, []
    period = 1.0 / loop.rate
    ki = loop.gain * MOTOR.resistance / MOTOR.inductance
    for set_point in set_points:
        for _ in range(round(h / period)):
            error = set_point - drive.current
            u = loop.gain * error + integral
            if abs(u) > loop.voltage_max:
                u = math.copysign(loop.voltage_max, u)
            else:
                integral += ki * period * error
            drive.step(u, f_load, period, mass)
        out.append(drive.outputs())
    return np.array(out), drive


def current_mode(set_points, f_load: float, h: float, mass: float, loop: CurrentLoop = LOOP):
    drive, out = Drive(MOTOR, SCREW, current_loop=loop), []
    for set_point in set_points:
        drive.step(0.0, f_load, h, mass, current_ref=set_point)
        out.append(drive.outputs())
    return np.array(out), drive


def test_the_current_loop_follows_its_set_point_as_the_amplifiers_pi_does():
    set_points = [1.0] * 20 + [3.0] * 20 + [-2.0] * 30 + [0.5] * 30
    reference, by_pi = discrete_pi_reference(set_points, 10.0, 1e-3, 2.0)
    model, drive = current_mode(set_points, 10.0, 1e-3, 2.0)
    settled = [k for k in range(len(set_points)) if k % 10 > 2 and set_points[k] == set_points[k - 3]]
    # within a stretch of one set point: the PI's own ramp lag (about 1 %) is in both
    np.testing.assert_allclose(model[settled, 2], reference[settled, 2], atol=0.01 * 3.0)
    assert np.abs(model[:, 0] - reference[:, 0]).max() < 1e-5  # the nut within 0.01 mm over 0.1 s
    assert drive.energy.electrical == pytest.approx(by_pi.energy.electrical, rel=5e-3)
    assert abs(drive.energy_balance()) < 1e-12 * drive.energy.electrical


@pytest.mark.parametrize("speed", [0.0, 40.0, -40.0, 300.0])
@pytest.mark.parametrize("f_load", [0.0, 30.0, -30.0])
@pytest.mark.parametrize("set_point", [0.0, 0.4, -0.4, 3.0, -20.0])
def test_every_loss_is_passive_in_current_mode(speed, f_load, set_point):
    """Copper, friction, screw and stop losses never negative, from rest or moving, whatever the
    set point (within, beyond the limit), and the energy account closes."""
    drive = Drive(MOTOR, SCREW, current_loop=LOOP)
    if speed:
        drive.speed = speed
        drive._stored0 = drive.stored_energy()
    for h in (1e-4, 1e-3, 5e-3):
        before = drive.energy.__dict__.copy()
        drive.step(0.0, f_load, h, 1.5, current_ref=set_point)
        for name in ("copper", "friction", "screw", "stop"):
            assert getattr(drive.energy, name) - before[name] >= -1e-15, name
        assert abs(drive.u_mean if hasattr(drive, "u_mean") else drive.voltage) <= LOOP.voltage_max * (1 + 1e-12)
    assert abs(drive.energy_balance()) <= 1e-12 * max(1.0, abs(drive.energy.electrical))


def test_the_peak_current_lasts_its_i2t_allowance_then_the_continuous_current():
    """A set point above the peak is held at the peak for (I_p^2 - I_c^2) t_p / (I_p^2 - I_c^2) =
    t_p, then at the continuous current (the nut held against a stop that takes any push)."""
    loop = CurrentLoop(gain=LOOP.gain, voltage_max=LOOP.voltage_max, continuous_current=1.0, peak_current=2.0,
                       peak_duration=0.05, rate=LOOP.rate)
    drive = Drive(MOTOR, SCREW, current_loop=loop, stroke_min=0.0, stroke_max=1e-9)
    currents = []
    for _ in range(200):
        drive.step(0.0, 0.0, 1e-3, 0.0, current_ref=10.0)
        currents.append(drive.current)
    currents = np.array(currents)
    assert currents[5:45].min() == pytest.approx(2.0, rel=1e-3)  # at the peak, settled within L / Kp
    assert currents[60:].max() == pytest.approx(1.0, rel=1e-3)  # then held to the continuous current
    switch = int(np.argmax(currents < 1.5))
    assert 0.050 <= switch * 1e-3 <= 0.056  # the allowance, used at 2 A: t_p plus the first rise


def test_the_voltage_stays_within_the_amplifiers_output_and_the_current_falls_short_there():
    """Far past the speed the amplifier's voltage allows, its output sits at max duty x supply -
    drop and the current is what that voltage drives."""
    drive = Drive(MOTOR, SCREW, current_loop=LOOP)
    for _ in range(400):
        drive.step(0.0, 0.0, 1e-3, 0.0, current_ref=4.0)
        assert drive.voltage <= LOOP.voltage_max * (1 + 1e-12)
    assert drive.voltage == pytest.approx(LOOP.voltage_max, rel=1e-9)
    assert drive.current < 1.0 and MOTOR.torque_constant * drive.speed < LOOP.voltage_max


def test_a_current_set_point_out_of_range_is_refused_with_its_name():
    drive = Drive(MOTOR, SCREW, current_loop=LOOP)
    with pytest.raises(DriveError, match=r"current_ref = 1000\.0 A is beyond 150 A"):
        drive.step(0.0, 0.0, 1e-3, 0.0, current_ref=1000.0)
    with pytest.raises(DriveError, match="peak_current"):
        CurrentLoop(gain=1.0, voltage_max=10.0, continuous_current=2.0, peak_current=1.0, peak_duration=1.0, rate=1e4)


# ---------------------------------------------------------------------- the cascade on the modes
def _vertical_mass_matrices():
    from pupu3.cosim.master import _design_mass_matrices
    from pupu3_model import RobotParameters, example

    params = RobotParameters()
    return _design_mass_matrices(params, example("vertical", params, dt=1e-3), True)


def test_the_robots_modes_are_those_measured_at_the_vertical_examples_start():
    """The issue's figures: diagonal 23.77 kg, off-diagonal -10.62 kg; the common mode carries
    2.52 kg, the two differential modes 34.39 kg."""
    start = _vertical_mass_matrices()[0]
    assert np.diag(start) == pytest.approx([23.77] * 3, abs=0.01)
    assert start[0, 1] == pytest.approx(-10.62, abs=0.01)
    design = design_cascade(Drive(MOTOR, SCREW), LOOP, _vertical_mass_matrices(), 1e-3)
    masses = sorted(p.mass for p in design.modes if p.pose == "start")
    assert masses == pytest.approx([2.52, 34.39, 34.39], abs=0.01)


def _zoh(num, den, period):
    numd, dend, _ = cont2discrete((num, den), period, method="zoh")
    return np.squeeze(numd), np.squeeze(dend)


def _margins(response, period):
    """(crossover [Hz], phase margin [deg]) of a loop from its response on a dense grid."""
    w = np.linspace(1.0, math.pi / period * 0.999, 400_000)
    values = response(np.exp(1j * w * period))
    k = np.nonzero(np.diff(np.sign(np.abs(values) - 1.0)))[0][-1]
    return w[k] / (2 * math.pi), math.degrees(math.pi + np.angle(values[k]))


def test_each_loops_margins_on_its_worst_mode_recompute_from_the_modal_plant():
    design = design_cascade(Drive(MOTOR, SCREW), LOOP, _vertical_mass_matrices(), 1e-3)
    drive, period = Drive(MOTOR, SCREW), design.period
    k, L, R, b = MOTOR.torque_constant, MOTOR.inductance, MOTOR.resistance, MOTOR.viscous_friction
    forward = 1.0 / (SCREW.efficiency * 1.0)  # no gear: the screw's efficiency when the motor drives
    c = SCREW.lead / (2 * math.pi)
    tau = L / LOOP.gain
    worst_pm = {"speed": math.inf, "position": math.inf, "current": math.inf}
    for mass in {round(p.mass, 9) for p in design.modes}:
        inertia = drive.inertia + mass * c * c * forward
        # speed: k / (J s + b) / (tau s + 1), held; PI Kw (1 + 1 / (Ti s)) by Tustin
        num, den = _zoh([k], np.polymul([inertia, b], [tau, 1.0]), period)
        kw, ti = design.speed_gain, design.speed_integral_time
        a = kw * period / (2 * ti)

        def pi(z, kw=kw, a=a):
            return kw + a * (z + 1) / (z - 1)

        def speed(z, num=num, den=den):
            return np.polyval(num, z) / np.polyval(den, z)

        worst_pm["speed"] = min(worst_pm["speed"], _margins(lambda z: pi(z) * speed(z), period)[1])
        pnum, pden = _zoh([k * c], np.polymul(np.polymul([inertia, b], [tau, 1.0]), [1.0, 0.0]), period)

        def outer(z, pnum=pnum, pden=pden, speed=speed, pi=pi):
            return design.position_gain / c * pi(z) * np.polyval(pnum, z) / np.polyval(pden, z) / (1 + pi(z) * speed(z))

        worst_pm["position"] = min(worst_pm["position"], _margins(outer, period)[1])
        # current: (J s + b) / ((L s + R)(J s + b) + k^2), held at the loop's rate, PI and one sample of delay
        tc = 1.0 / LOOP.rate
        cnum, cden = _zoh([inertia, b], np.polyadd(np.polymul([L, R], [inertia, b]), [k * k]), tc)
        ki = LOOP.gain * R / L

        def current(z, cnum=cnum, cden=cden, ki=ki, tc=tc):
            return (LOOP.gain + ki * tc / 2 * (z + 1) / (z - 1)) / z * np.polyval(cnum, z) / np.polyval(cden, z)

        worst_pm["current"] = min(worst_pm["current"], _margins(current, tc)[1])
    for loop in ("current", "speed", "position"):
        assert design.check(loop).phase_margin_deg == pytest.approx(worst_pm[loop], abs=0.2), loop
    assert design.check("speed").phase_margin_deg >= 60.0 - 0.5  # the target, on the worst mode
    assert design.check("position").phase_margin_deg >= 60.0 - 0.5


def test_a_cascade_run_tracks_and_agrees_between_python_and_the_fmus(fmu_dir):
    """The cascade through the pythonfmu FMUs equals the same models stepped in Python, and the
    feedforward with the amplifier's loops tracks the vertical example to micrometres."""
    from pupu3.cosim import CosimConfig, run_cosimulation
    from pupu3_model import RobotParameters, example

    params = RobotParameters()
    motion = example("vertical", params, dt=1e-3)
    motion = type(motion)(motion.time[:600], motion.position[:600], motion.velocity[:600],
                          motion.acceleration[:600], name=motion.name)
    python = run_cosimulation(params, motion, CosimConfig(), backend="python")
    fmu = run_cosimulation(params, motion, CosimConfig(), backend="fmu", fmu_dir=fmu_dir)
    for name in ("current_A", "u_B", "lambda_C", "current_ref_A"):
        np.testing.assert_allclose(fmu.columns[name], python.columns[name], rtol=1e-9, atol=1e-12)
    assert python.summary.legs["A"].max_tracking_error_settled < 1e-6
    assert max(python.columns["u_A"]) <= LOOP.voltage_max
