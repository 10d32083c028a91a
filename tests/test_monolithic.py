"""The coupled co-simulation against the monolithic ODE of the same robot and drives (Radau), under
the voltage-mode PID the monolithic model integrates (the cascade is checked against the
amplifier's own discrete current loop in test_current_loop.py)."""

from __future__ import annotations

import numpy as np
import pytest
from monolithic import monolithic

from motor_models import DEFAULT_MOTOR, DEFAULT_SCREW, Gear, load_motor, load_screw
from pupu3.cosim import CosimConfig, run_cosimulation
from pupu3_model import LEGS, RobotParameters, Trajectory, example

WINDOW = 0.1  # s of the paper's 3 s vertical motion: the reference costs ~0.2 s per millisecond
SETTLED = 0.03  # s: 3 / (2 pi 16 Hz), the start-pose loop's settling: the start from rest has decayed by then


def _leg_columns(columns, family):
    return np.column_stack([columns[f"{family}_{leg}"] for leg in LEGS])


@pytest.fixture(scope="module")
def comparisons():
    """For steps of 1 and 0.5 ms: |co-simulation - monolithic| of nut positions over the motion's
    excursion and of currents over the motion's peak current, with their times."""
    params, motor, screw = RobotParameters(), load_motor(DEFAULT_MOTOR), load_screw(DEFAULT_SCREW)
    out = {}
    for dt in (1e-3, 5e-4):
        whole = example("vertical", params, dt=dt)
        n = round(WINDOW / dt) + 1
        part = Trajectory(whole.time[:n], whole.position[:n], whole.velocity[:n], whole.acceleration[:n],
                          name="vertical, first 0.1 s")
        positions, currents = monolithic(params, part, motor, screw, Gear(), dt, rtol=1e-8, atol=1e-10)
        cosim = run_cosimulation(params, part, CosimConfig(dt=dt, control="voltage"), backend="python",
                                progress=False).columns
        full = run_cosimulation(params, whole, CosimConfig(dt=dt, control="voltage"), backend="python",
                                progress=False).columns
        excursion = np.ptp(_leg_columns(full, "lambda"), axis=0).max()
        peak = np.abs(_leg_columns(full, "current")).max()
        out[dt] = {"time": part.time,
                   "position": np.abs(_leg_columns(cosim, "lambda") - positions).max(axis=1) / excursion,
                   "current": np.abs(_leg_columns(cosim, "current") - currents).max(axis=1) / peak}
    return out


@pytest.mark.slow
def test_coupled_cosimulation_agrees_with_the_monolithic_solution(comparisons):
    """From the start from rest on (the nuts stuck, then leaving the holding band): at 1 ms within
    1e-3 of the excursion in nut position and of the peak current, and the gap halves with the
    step (first order: measured 1.31e-5 and 6.53e-6 of the peak current, ratio 0.50; what is
    left is the coupling's, each drive exact within its step)."""
    coarse, fine = comparisons[1e-3], comparisons[5e-4]
    for quantity in ("position", "current"):
        assert coarse[quantity].max() < 1e-3, quantity
        assert fine[quantity].max() <= 0.55 * coarse[quantity].max(), quantity
    settled = coarse["time"] >= SETTLED  # and the settled motion, where the loop's start has decayed
    assert fine["current"][fine["time"] >= SETTLED].max() <= 0.55 * coarse["current"][settled].max()


@pytest.mark.slow
def test_the_coupling_holds_a_robot_far_heavier_than_its_drives():
    """Rotor and screw with a hundredth of their inertia: the drive reflects 0.16 kg to the nut
    against the robot's 24 kg (M's diagonal), where exchanging the legs' shares a step late
    would contract by only 0.89 a step. The implicit coupling follows the monolithic solution
    from the start from rest, its sub-steps near zero speed shortened to the drive's faster
    band (measured: 1.2e-4 of the peak current at 1 ms)."""
    params = RobotParameters()
    motor, screw = load_motor(DEFAULT_MOTOR), load_screw(DEFAULT_SCREW)
    motor = load_motor(DEFAULT_MOTOR, rotor_inertia=motor.rotor_inertia / 100)
    screw = load_screw(DEFAULT_SCREW, inertia=screw.inertia / 100)
    dt = 1e-3
    whole = example("vertical", params, dt=dt)
    n = round(0.03 / dt) + 1
    part = Trajectory(whole.time[:n], whole.position[:n], whole.velocity[:n], whole.acceleration[:n],
                      name="vertical, first 30 ms")
    positions, currents = monolithic(params, part, motor, screw, Gear(), dt, rtol=1e-8, atol=1e-10)
    config = CosimConfig(motor=motor, screw=screw, dt=dt, control="voltage")  # the monolithic model's loop
    cosim = run_cosimulation(params, part, config, backend="python", progress=False).columns
    assert np.abs(_leg_columns(cosim, "current") - currents).max() < 1e-3 * np.abs(currents).max()
    assert np.abs(_leg_columns(cosim, "lambda") - positions).max() < 1e-7  # m: the excursion is 0.27 m
