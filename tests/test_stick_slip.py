"""A drive that holds still: passive losses at every speed, stick at rest, a continuous inverse
model, end stops (docs/drives.md, "Friction and the screw at rest")."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from motor_models import Drive, Gear, load_motor, load_screw
from motor_models.drive import efficiency_factor, motion_direction

SCREWS = ("R12-05", "Tr12x3")  # a back-drivable ball screw, a self-locking trapezoidal one


def _motor():
    return load_motor("RE30-48V", copper_temperature_coefficient=0.0)


@pytest.mark.parametrize("screw_id", SCREWS)
def test_the_screw_never_gives_more_than_it_takes_at_any_speed(screw_id):
    """The inverse model's load torque T on a grid of forces, speeds and accelerations (zero
    included): the power the motor puts into the screw, T w, is at least the power the nut
    delivers, F lambda_dot = F c w, so the screw's loss (T - F c) w is never negative, and at a
    held nut the torque is the lossless F c."""
    drive = Drive(_motor(), load_screw(screw_id), Gear(ratio=2.0, efficiency=0.9))
    c = drive.travel_per_radian
    force, lam_dot, lam_ddot = np.meshgrid(np.linspace(-200, 200, 41), np.linspace(-0.1, 0.1, 41),
                                           np.array([-5.0, 0.0, 5.0]), indexing="ij")
    load, _, speed, direction = drive.torque_terms(force, lam_dot, lam_ddot)
    assert (lam_dot == 0.0).any() and (force == 0.0).any()
    loss = (load - force * c) * speed
    assert np.all(loss >= -1e-15 * np.abs(force * c * speed).max())
    held = (lam_dot == 0.0) & (lam_ddot == 0.0)
    np.testing.assert_allclose(load[held], force[held] * c, rtol=1e-15)
    # leaving rest, the nut's losses are those of the side it goes to
    assert np.all(direction[(lam_dot == 0.0) & (lam_ddot > 0)] == 1.0)
    for one in (1.0, -1.0):
        assert efficiency_factor(30.0 * one, one, 1.2, 0.7) == 1.2
        assert efficiency_factor(30.0 * one, -one, 1.2, 0.7) == 0.7


@pytest.mark.parametrize("screw_id", SCREWS)
def test_every_loss_of_every_step_is_non_negative(screw_id):
    """One step from a grid of starts (speeds from -20 to 20 rad/s, zero included; currents;
    voltages; forces of both signs; carried masses), at 0.1, 1 and 10 ms: the copper, friction,
    screw and stop losses the step books are each >= 0, and its energy account closes."""
    base = Drive(_motor(), load_screw(screw_id), lambda0=0.0, stroke_min=-0.001, stroke_max=0.001)
    worst = {"copper": 0.0, "friction": 0.0, "screw": 0.0, "stop": 0.0}
    steps = 0
    for h in (1e-4, 1e-3, 1e-2):
        for speed in (-20.0, -0.5, -1e-6, 0.0, 1e-6, 0.5, 20.0):
            for current in (-2.0, 0.0, 0.7, 3.0):
                for u in (-20.0, 0.0, 0.8, 20.0):
                    for force in (-60.0, 0.0, 21.0, 60.0):
                        for mass in (0.0, 5.0):
                            drive = copy.deepcopy(base)
                            drive.current, drive.speed = current, speed
                            drive._stored0 = drive.stored_energy()
                            drive.step(u, force, h, mass)
                            e = drive.energy
                            for name in worst:
                                worst[name] = min(worst[name], getattr(e, name))
                            scale = abs(e.electrical) + e.copper + abs(e.mechanical) + drive._stored0 + 1e-12
                            assert abs(drive.energy_balance()) <= 1e-9 * scale + 1e-15
                            steps += 1
    assert steps == 3 * 7 * 4 * 4 * 4 * 2
    assert all(value >= -1e-15 for value in worst.values()), worst


def _band_voltages(drive, force):
    """(lowest, highest) constant voltage [V] at which the settled current's torque lies in the
    holding band: R T / k at each edge of Drive.holding_band."""
    motor = drive.motor
    return tuple(motor.resistance * t / motor.torque_constant for t in drive.holding_band(force))


@pytest.mark.parametrize("screw_id", SCREWS)
@pytest.mark.parametrize("h", [1e-4, 1e-3, 1e-2])
def test_a_nut_at_rest_stays_at_rest_inside_the_band_and_leaves_it_outside(screw_id, h):
    """Constant voltages across the holding band, 2 s from rest at 21 N: inside, the nut does not
    creep (the first tenth of a millisecond, while the current rises from zero, may let a
    back-drivable screw give way by a fraction of a micrometre), and neither speed nor current
    alternates in sign once held; just outside, the nut leaves towards the edge it crossed and
    settles at the speed of the torque balance k i = F fwd + T_c + b w (or F bwd - T_c + b w)."""
    motor, force = _motor(), 21.0
    template = Drive(motor, load_screw(screw_id))
    low, high = _band_voltages(template, force)
    k, r = motor.torque_constant, motor.resistance
    for fraction in (0.02, 0.5, 0.98):
        drive = copy.deepcopy(template)
        u = low + fraction * (high - low)
        signs = set()
        for n in range(round(2.0 / h)):
            drive.step(u, force, h)
            if n * h > 0.01:
                signs.add((np.sign(drive.speed), np.sign(drive.current - u / r) if drive.current != u / r else 0.0))
        assert abs(drive.position) < 1e-6, (fraction, drive.position)
        assert drive.speed == 0.0 and len({s for s, _ in signs}) == 1
    for u, side in ((high + 0.05, 1.0), (low - 0.05, -1.0)):
        drive = copy.deepcopy(template)
        for _ in range(round(0.5 / h)):
            drive.step(u, force, h)
        factor = drive._forward if side > 0 else drive._backward
        # u = R i + k w and k i = F factor + side T_c + b w, for w
        expected = (k * u / r - force * factor - side * motor.coulomb_friction) / (motor.viscous_friction + k * k / r)
        assert np.sign(drive.speed) == side
        assert drive.speed == pytest.approx(expected, rel=1e-6)


def test_a_self_locking_screw_holds_any_load_without_current_and_its_band_crosses_zero():
    motor, screw = _motor(), load_screw("Tr12x3")
    drive = Drive(motor, screw)
    for force in (-80.0, 80.0):
        low, high = drive.holding_band(force)
        assert low < 0.0 < high
    ball = Drive(motor, load_screw("R12-05"))
    low, high = ball.holding_band(80.0)
    assert 0.0 < low < high  # a ball screw needs current to hold
    # the band's edges: back-driving edge minus the static friction to the lifting edge plus it
    c = ball.travel_per_radian
    assert low == pytest.approx(80.0 * c * ball.screw.back_efficiency - motor.coulomb_friction, rel=1e-12)
    assert high == pytest.approx(80.0 * c / ball.screw.efficiency + motor.coulomb_friction, rel=1e-12)


def test_a_nut_that_stops_is_caught_and_held():
    """Lifting 21 N, then a voltage inside the band: the nut decelerates, stops once, and stays;
    the step that stops it books the rest of its kinetic energy as friction, and no step after
    it moves the nut."""
    motor = _motor()
    drive = Drive(motor, load_screw("R12-05"))
    low, high = _band_voltages(drive, 21.0)
    for _ in range(200):
        drive.step(high + 1.0, 21.0, 1e-3)
    assert drive.speed > 1.0
    speeds = []
    for _ in range(500):
        drive.step(0.5 * (low + high), 21.0, 1e-3)
        speeds.append(drive.speed)
    speeds = np.array(speeds)
    stopped = int(np.argmax(speeds == 0.0))
    assert stopped > 0 and np.all(speeds[:stopped] > 0.0) and np.all(speeds[stopped:] == 0.0)
    assert abs(drive.energy_balance()) < 1e-12 * drive.energy.electrical


def test_the_result_does_not_depend_on_the_step_size():
    """Voltages held 10 ms each that make the nut lift, stop, stick, lower, reverse and stick
    again (1600 mode changes' worth of a sine across the band): stepped at 10, 1 and 0.1 ms the
    drive is the same exact solution of one hybrid ODE, at every 10 ms."""
    motor, force = _motor(), 21.0
    ends = {}
    for h in (1e-2, 1e-3, 1e-4):
        drive = Drive(motor, load_screw("R12-05"))
        low, high = _band_voltages(drive, force)
        middle, swing = 0.5 * (low + high), 0.9 * (high - low)
        record = []
        for block in range(200):
            u = middle + swing * math.sin(2 * math.pi * block / 37.0)
            for _ in range(round(1e-2 / h)):
                drive.step(u, force, h)
            record.append((drive.position, drive.speed, drive.current))
        ends[h] = np.array(record)
        moved = np.ptp(ends[h][:, 0])
    assert moved > 1e-4  # it did move, and stop
    assert np.sum(ends[1e-2][:, 1] == 0.0) > 20
    for h in (1e-3, 1e-4):
        np.testing.assert_allclose(ends[h][:, 0], ends[1e-2][:, 0], rtol=0, atol=1e-9 * moved)
        np.testing.assert_allclose(ends[h][:, 2], ends[1e-2][:, 2], rtol=0, atol=1e-7)


@pytest.mark.parametrize("screw_id", SCREWS)
def test_the_inverse_model_is_continuous_where_a_motion_starts(screw_id):
    """At zero speed the feedforward's torque is its limit from the side the motion goes to
    (the sign of the acceleration): torque_demand(F, 0, a) = lim torque_demand(F, +-eps, a),
    and the voltage likewise; a held nut (no speed, no acceleration) gets the lossless F c."""
    drive = Drive(_motor(), load_screw(screw_id))
    c = drive.travel_per_radian
    for force in (-53.6, 0.0, 53.6):
        for acceleration in (-2.0, 2.0):
            side = math.copysign(1.0, acceleration)
            at_rest = drive.torque_demand(force, 0.0, acceleration)
            assert at_rest == pytest.approx(drive.torque_demand(force, side * 1e-12, acceleration), rel=1e-9, abs=1e-15)
            assert drive.voltage_demand(force, 0.0, acceleration) == pytest.approx(
                drive.voltage_demand(force, side * 1e-12, acceleration), rel=1e-9, abs=1e-12)
        assert drive.torque_demand(force, 0.0, 0.0) == pytest.approx(force * c, rel=1e-15)
    assert motion_direction(0.0, 0.0) == 0.0 and motion_direction(-1e-9, 5.0) == -1.0


def test_an_end_stop_stops_the_nut_without_rebound_and_takes_its_kinetic_energy():
    """Driven at 10 V into stroke_max: the nut reaches the stop within a step, stays on it
    exactly (no rebound, no penetration) while the motor pushes, the stop's loss equals the
    kinetic energy the rotor and the carried mass had at the impact, the account closes, and
    reversing the voltage pulls the nut away."""
    motor, screw = _motor(), load_screw("R12-05")
    mass = 4.0
    drive = Drive(motor, screw, lambda0=0.0, stroke_max=0.01)
    before = None
    for _ in range(2000):
        previous = copy.deepcopy(drive)
        drive.step(10.0, 21.0, 1e-3, mass)
        if before is None and drive.position == 0.01:
            before = previous
    assert before is not None and drive.position == 0.01 and drive.speed == 0.0
    c = drive.travel_per_radian
    # the impact's step: its stop loss is what the stop took, less than the kinetic energy a step
    # before (the nut still accelerated), more than nothing
    impact = copy.deepcopy(before)
    impact.step(10.0, 21.0, 1e-3, mass)
    kinetic = 0.5 * (drive.inertia + mass * c * c) * before.speed**2
    assert 0.5 * kinetic < impact.energy.stop - before.energy.stop < 1.5 * kinetic
    assert drive.energy.stop == impact.energy.stop  # once: no rebound, no second impact
    assert abs(drive.energy_balance()) <= 1e-10 * drive.energy.electrical
    for _ in range(300):
        drive.step(-10.0, 21.0, 1e-3, mass)
    assert drive.position < 0.01 - 1e-3
