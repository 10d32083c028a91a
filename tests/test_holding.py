"""The robot at rest on its drives, open loop (``pupu3 cosim --voltages``): inside the screws'
holding band nothing moves, outside it the nuts go where the torque balance sends them, in the
Python drive, the pythonfmu FMUs and the native FMUs alike; a nut driven into an end stop is
stopped there and the run says so."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from motor_models import Drive, load_motor, load_screw
from pupu3.cosim import CosimConfig, run_cosimulation
from pupu3.cosim.voltages import VoltageSchedule
from pupu3_model import LEGS, InverseDynamicsModel, RobotParameters, Trajectory, example
from pupu3_model.mechanics import ActuatorSpaceModel

DURATION = 1.0  # s of the vertical example's time line: the robot's start pose, held open loop
MICROMETRE = 1e-6


@pytest.fixture(scope="module")
def start():
    """The vertical example's first pose: nut positions, the static nut force there [N] (the
    same on each leg by symmetry), and the motion's first second as the time line."""
    params = RobotParameters()
    whole = example("vertical", params, dt=1e-3)
    n = round(DURATION / 1e-3) + 1
    part = Trajectory(whole.time[:n], whole.position[:n], whole.velocity[:n], whole.acceleration[:n],
                      name="vertical, first second")
    first = whole.samples()[0]
    lam0 = np.array(InverseDynamicsModel(params).evaluate_tuple(first[:3], first[3:6], first[6:9])[:3])
    force = float(np.array(ActuatorSpaceModel(params).state(lam0, (0.0, 0.0, 0.0)).bias)[0])
    return params, part, lam0, force


def _run(params, motion, screw_id, volts, backend="python", fmu=None, dt=1e-3):
    config = CosimConfig(screw=load_screw(screw_id), dt=dt, voltages=VoltageSchedule(np.array([0.0]),
                                                                                    np.array([[volts] * 3])))
    return run_cosimulation(params, motion, config, backend=backend, fmu=fmu, progress=False).columns


def _band_volts(screw_id, force):
    drive = Drive(load_motor("RE30-48V"), load_screw(screw_id))
    motor = drive.motor
    return tuple(motor.resistance * t / motor.torque_constant for t in drive.holding_band(force))


@pytest.mark.parametrize("screw_id", ["R12-05", "Tr12x3"])
@pytest.mark.parametrize("dt", [1e-3, 1e-2])
def test_inside_the_band_the_robot_stays_put(start, screw_id, dt):
    """Voltages at 10 %, 50 % and 90 % of the band at the start pose's static force, at 1 and
    10 ms steps: over a second no nut moves by a micrometre, and once held (after the first
    10 ms, while the current rises from zero) no speed is non-zero and no current alternates
    about its settled value."""
    params, motion, lam0, force = start
    assert force == pytest.approx(21.0, abs=0.1)  # the 21.0 N per nut
    low, high = _band_volts(screw_id, force)
    for fraction in (0.1, 0.5, 0.9):
        columns = _run(params, motion, screw_id, low + fraction * (high - low), dt=dt)
        late = columns["t"] > 0.015
        for j, leg in enumerate(LEGS):
            assert np.abs(columns[f"lambda_{leg}"] - lam0[j]).max() < MICROMETRE, (fraction, leg)
            assert np.all(columns[f"speed_{leg}"][late] == 0.0)
            deviation = np.diff(columns[f"current_{leg}"][late])
            assert np.all(deviation >= 0.0) or np.all(deviation <= 0.0)  # monotone: no chatter


@pytest.mark.parametrize("screw_id", ["R12-05", "Tr12x3"])
def test_outside_the_band_the_nuts_move_as_the_torque_balance_says(start, screw_id):
    """0.2 V above the band's top the nuts rise, 0.2 V below its bottom they fall; while they move,
    the motor torque balances the nut force through the screw's efficiency of that direction:
    k i = F fwd + T_c + b w + J w_dot lifting, k i = F bwd - T_c + b w + J w_dot lowering,
    F the robot's f10 at that sample (its reaction to the motion included)."""
    params, motion, _, force = start
    low, high = _band_volts(screw_id, force)
    motor = load_motor("RE30-48V")
    drive = Drive(motor, load_screw(screw_id))
    for volts, side in ((high + 0.2, 1.0), (low - 0.2, -1.0)):
        columns = _run(params, motion, screw_id, volts)
        t = columns["t"]
        for leg in LEGS:
            speed = columns[f"speed_{leg}"]
            moving = (t > 0.05) & (t < 0.5)
            assert np.all(np.sign(speed[moving]) == side), (volts, leg)
            factor = drive._forward if side > 0 else drive._backward
            acceleration = np.gradient(speed, t)
            balance = (columns[f"f10_{leg}"] * factor + side * motor.coulomb_friction
                       + motor.viscous_friction * speed + drive.inertia * acceleration)
            np.testing.assert_allclose(columns[f"torque_{leg}"][moving], balance[moving], rtol=2e-3,
                                       atol=2e-3 * np.abs(balance[moving]).max())


def test_the_fmus_hold_alike(start, tmp_path):
    """The same holds through ``pupu3 cosim --voltages`` (native FMUs) and through the pythonfmu
    FMUs: inside the band the robot stays put; the three builds agree sample by sample."""
    params, motion, lam0, force = start
    low, high = _band_volts("R12-05", force)
    volts = low + 0.5 * (high - low)
    voltages = tmp_path / "u.csv"
    voltages.write_text(f"t,u_A,u_B,u_C\n0,{volts!r},{volts!r},{volts!r}\n")
    out = tmp_path / "held"
    done = subprocess.run([sys.executable, "-m", "pupu3", "cosim", "--example", "vertical", "--voltages",
                           str(voltages), "--out", str(out)], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert json.loads((out / "summary.json").read_text())["models"] == "native FMUs"
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    table = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    native = {name: table[:, i] for i, name in enumerate(header)}
    python = _run(params, motion, "R12-05", volts)
    pythonfmu = _run(params, motion, "R12-05", volts, backend="fmu", fmu="python")
    n = len(python["t"])
    for j, leg in enumerate(LEGS):
        assert np.abs(native[f"lambda_{leg}"] - lam0[j]).max() < MICROMETRE
        np.testing.assert_allclose(native[f"lambda_{leg}"][:n], python[f"lambda_{leg}"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(native[f"current_{leg}"][:n], python[f"current_{leg}"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(pythonfmu[f"lambda_{leg}"], python[f"lambda_{leg}"], rtol=0, atol=1e-12)


def test_a_run_into_an_end_stop_is_simulated_and_flagged(tmp_path):
    """The vertical motion with stroke_max 20 mm below the top it reaches: the closed loop drives
    the nuts into the stop, which stops them there (no nut past it, no rebound); the run is not
    refused, summary.json names each leg, the stop, the time and the force, and the command
    warns on stderr."""
    params = tmp_path / "short.toml"
    full = run_cosimulation(RobotParameters(), example("vertical", RobotParameters(), dt=2e-3),
                            CosimConfig(dt=2e-3), backend="python", progress=False).columns
    top = float(full["lambda_A"].max())
    stroke_max = top - 0.02
    params.write_text(f"stroke_max = {stroke_max!r}\n")
    out = tmp_path / "stopped"
    done = subprocess.run([sys.executable, "-m", "pupu3", "cosim", "--example", "vertical", "--dt", "0.002",
                           "--backend", "python", "--params", str(params), "--out", str(out)],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stderr.count("hit stroke_max") == 3
    summary = json.loads((out / "summary.json").read_text())
    contacts = summary["end_stops"]
    assert sorted(c["leg"] for c in contacts) == list(LEGS)
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    table = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    column = {name: table[:, i] for i, name in enumerate(header)}
    for contact in contacts:
        lam = column[f"lambda_{contact['leg']}"]
        assert contact["stop"] == "stroke_max" and lam.max() <= stroke_max
        first = int(np.argmax(lam == stroke_max))
        assert contact["time_contact"] == pytest.approx(column["t"][first])
        # the reference crosses the stop there: the run reached it when the motion did, to a few steps
        reference = column[f"lambda_ref_{contact['leg']}"]
        assert abs(column["t"][int(np.argmax(reference >= stroke_max))] - contact["time_contact"]) < 0.05
        held = lam[first:] == stroke_max
        assert held[: int(contact["duration_contact"] / 0.002)].all()  # no rebound while pressed
        assert contact["force_contact_peak"] > 0.0
