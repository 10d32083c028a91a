"""The co-simulation: tracking, FMU against pure Python, step-size independence, energy, CLI."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from motor_models import Drive, load_motor, load_screw
from pupu3.cosim import PER_LEG_COLUMNS, CosimConfig, run_cosimulation
from pupu3_model import LEGS, RobotParameters, Trajectory, example, inverse_dynamics


@pytest.fixture(scope="module")
def runs(fmu_dir, native_fmu_dir):
    """Both examples through the pythonfmu FMUs ("fmu"), the native FMUs and pure Python."""
    params = RobotParameters()
    out = {}
    for name in ("vertical", "horizontal"):
        motion = example(name, params, dt=1e-3)
        out[name] = {backend: run_cosimulation(params, motion, backend=backend, fmu_dir=fmu_dir, progress=False)
                     for backend in ("fmu", "python")}
        out[name]["native"] = run_cosimulation(params, motion, fmu_dir=native_fmu_dir / "fmi2", progress=False)
    return out


@pytest.mark.parametrize("name", ["vertical", "horizontal"])
def test_default_pair_tracks_within_a_tenth_of_a_millimetre(runs, name):
    result = runs[name]["fmu"]
    t = result.columns["t"]
    settled = t >= 0.05
    for leg in LEGS:
        assert np.max(np.abs(result.columns[f"error_{leg}"][settled])) < 1e-4
        assert result.summary.legs[leg].saturated_fraction == 0.0


@pytest.mark.parametrize("build", ["fmu", "native"])
@pytest.mark.parametrize("name", ["vertical", "horizontal"])
def test_fmus_equal_pure_python_stepping(runs, name, build):
    """Through the pythonfmu FMUs and through the native ones: pure Python's numbers to 1e-9."""
    through_fmus, direct = runs[name][build].columns, runs[name]["python"].columns
    assert runs[name][build].summary.models == {"fmu": "pythonfmu FMUs", "native": "native FMUs"}[build]
    assert list(through_fmus) == list(direct)
    for column, values in direct.items():
        scale = max(1.0, float(np.max(np.abs(values))))
        assert np.max(np.abs(through_fmus[column] - values)) <= 1e-9 * scale, column


def test_timeseries_columns_and_consistency(runs):
    columns = runs["horizontal"]["python"].columns
    expected = ["t", "x", "y", "z", "x_ref", "y_ref", "z_ref"] + [f"{name}_{leg}" for name in PER_LEG_COLUMNS
                                                                  for leg in LEGS]
    assert list(columns) == expected


@pytest.mark.parametrize("name", ["vertical", "horizontal"])
def test_actual_pose_is_where_the_nuts_put_the_platform(runs, name):
    """x, y, z are the pose the nut positions give: the inverse geometry of that pose returns the
    lambda columns (an independent formulation: the paper's inverse kinematics, not Newton on the
    closure); x_ref .. z_ref are the example's motion; the two differ by about J^-1 times the
    tracking error."""
    result = runs[name]["native"]
    columns, params = result.columns, RobotParameters()
    actual = np.column_stack([columns[c] for c in ("x", "y", "z")])
    reference = np.column_stack([columns[c] for c in ("x_ref", "y_ref", "z_ref")])
    motion = example(name, params, dt=1e-3)
    assert np.array_equal(reference, motion.position)
    lam = np.column_stack([columns[f"lambda_{leg}"] for leg in LEGS])
    back = inverse_dynamics(params, Trajectory(columns["t"], actual, 0 * actual, 0 * actual)).lambda_
    assert np.max(np.abs(back - lam)) < 1e-10
    error = np.max(np.abs([columns[f"error_{leg}"] for leg in LEGS]))
    assert 0.0 < np.max(np.abs(actual - reference)) < 5.0 * error
    assert result.summary.warnings == ()


@pytest.mark.parametrize("control", ["cascade", "voltage"])
@pytest.mark.parametrize("name", ["vertical", "horizontal"])
def test_replaying_the_inputs_reproduces_the_drive_and_closes_its_energy_account(name, control):
    """With the reference load, rebuild every leg's columns independently: the reference from
    the inverse dynamics of the motion, the drive's motion by feeding a fresh drive the recorded
    command (the current set point under the cascade, the voltage under the PID) and load. Their
    difference is the tracking error the time series reports; the drive's energy balances, and
    its mean voltage is the recorded u."""
    params = RobotParameters()
    result = run_cosimulation(params, example(name, params, dt=1e-3), CosimConfig(load="reference", control=control),
                              backend="python", progress=False)
    columns, config = result.columns, result.config
    reference = inverse_dynamics(params, example(name, params, dt=config.dt))
    h = config.dt
    for j, leg in enumerate(LEGS):
        drive = Drive(config.motor, config.screw, config.gear, lambda0=reference.lambda_[0, j],
                      current_loop=config.current_loop())
        positions, currents = [drive.position], [drive.current]
        for k in range(len(columns["t"]) - 1):
            # row k holds the set point applied after it, row k+1 the voltage applied before it; the load
            # is held from row k
            if control == "cascade":
                drive.step(0.0, columns[f"f10_{leg}"][k], h, current_ref=columns[f"current_ref_{leg}"][k])
                assert drive.voltage == columns[f"u_{leg}"][k + 1]
            else:
                drive.step(columns[f"u_{leg}"][k + 1], columns[f"f10_{leg}"][k], h)
            positions.append(drive.position)
            currents.append(drive.current)
        np.testing.assert_allclose(columns[f"lambda_ref_{leg}"], reference.lambda_[:, j], rtol=0, atol=1e-12)
        np.testing.assert_allclose(columns[f"f10_{leg}"], reference.f10[:, j], rtol=0, atol=1e-9)
        np.testing.assert_allclose(currents, columns[f"current_{leg}"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(columns[f"error_{leg}"], reference.lambda_[:, j] - np.array(positions),
                                   rtol=0, atol=1e-12)
        flows = drive.energy
        gross = abs(flows.electrical) + flows.copper + flows.friction + abs(flows.screw) + abs(flows.mechanical)
        assert abs(drive.energy_balance()) <= 1e-6 * gross  # a leg that lowers its load returns energy
        assert drive.energy.electrical == pytest.approx(result.summary.legs[leg].energy_electrical, rel=1e-3)


def test_halving_the_step_changes_currents_by_under_one_percent():
    """Except where a nut turns back: there the screw holds it until the loop has swung the torque
    across the holding band, which the sampled loop does in whole periods, so for the few
    milliseconds of the swing the current follows the sample rate (leg B of the horizontal
    motion, 0.4 A for one sample at 2.286 s); the positions agree there too."""
    params = RobotParameters()
    coarse = run_cosimulation(params, example("horizontal", params, dt=1e-3), CosimConfig(dt=1e-3),
                              backend="python", progress=False)
    fine = run_cosimulation(params, example("horizontal", params, dt=5e-4), CosimConfig(dt=5e-4),
                            backend="python", progress=False)
    t = coarse.columns["t"]
    for leg in LEGS:
        a = coarse.columns[f"current_{leg}"]
        b = fine.columns[f"current_{leg}"][::2]
        held = (coarse.columns[f"speed_{leg}"] == 0.0) | (fine.columns[f"speed_{leg}"][::2] == 0.0)
        near_hold = np.convolve(held, np.ones(11), mode="same") > 0  # within 5 ms of a hold
        compared = (t >= 0.01) & ~near_hold
        assert compared.mean() > 0.98
        assert np.max(np.abs(a - b)[compared]) < 0.01 * np.max(np.abs(a))
        np.testing.assert_allclose(coarse.columns[f"lambda_{leg}"], fine.columns[f"lambda_{leg}"][::2], rtol=0,
                                   atol=1e-6)


def test_a_motor_too_weak_saturates_and_loses_track_without_crashing():
    params = RobotParameters(mp=10.0)  # a 6 kg payload on the platform
    weak = CosimConfig(motor=load_motor("RE25-118743-12V"), screw=load_screw("R16-10"))
    result = run_cosimulation(params, example("vertical", params), weak, backend="python", progress=False)
    legs = result.summary.legs
    for leg in LEGS:
        assert legs[leg].saturated_fraction > 0.1
        # the EPOS4's largest output on the 12 V motor's supply: 0.9 x 12 V - 1 V
        assert legs[leg].peak_voltage == pytest.approx(0.9 * 12.0 - 1.0)
        assert legs[leg].max_tracking_error_settled > 1e-3
    assert all(np.all(np.isfinite(v)) for v in result.columns.values())


def test_pupu3_cosim_summary_equals_the_figures_of_its_timeseries(tmp_path):
    """The command's summary.json, recomputed from its own timeseries.csv by the textbook
    formulas (no pupu3 code): peaks, trapezoid RMS, held-voltage energy, the settled error from
    the lambda_ref and lambda columns; every name in the quantity table."""
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, "-m", "pupu3", "cosim", "--example", "horizontal", "--dt", "0.002",
                           "--motor", "RE40-48V", "--out", str(out)], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["motor"] == "RE40-48V" and summary["dt"] == 0.002  # what was asked for was run
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    table = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    column = {name: table[:, i] for i, name in enumerate(header)}
    t = column["t"]
    assert np.allclose(np.diff(t), 0.002, rtol=0, atol=1e-12)
    for leg in LEGS:
        figures = summary["legs"][leg]
        current, u = column[f"current_{leg}"], column[f"u_{leg}"]
        assert figures["peak_current"] == pytest.approx(np.max(np.abs(current)), rel=1e-12)
        rms = np.sqrt(np.sum(0.5 * (current[1:] ** 2 + current[:-1] ** 2) * np.diff(t)) / (t[-1] - t[0]))
        assert figures["rms_current"] == pytest.approx(rms, rel=1e-9)
        energy = np.sum(u[1:] * 0.5 * (current[1:] + current[:-1]) * np.diff(t))
        assert figures["energy_electrical"] == pytest.approx(energy, rel=1e-9)
        error = np.abs(column[f"lambda_ref_{leg}"] - column[f"lambda_{leg}"])
        assert figures["max_tracking_error_settled"] == pytest.approx(np.max(error[t >= 0.05]), rel=1e-6, abs=1e-15)
        assert figures["temperature_winding_final"] == pytest.approx(column[f"temperature_winding_{leg}"][-1])
    assert {p.name for p in out.glob("*.png")} >= {"currents.png", "voltages.png", "tracking_error.png"}


def test_pupu3_cosim_user_mistakes(tmp_path):
    for arguments, words in ((["--motor", "RE99"], "unknown motor"), (["--screw", "M8"], "unknown screw")):
        done = subprocess.run([sys.executable, "-m", "pupu3", "cosim", "--example", "vertical", *arguments,
                               "--out", str(tmp_path / "x")], capture_output=True, text=True, check=False)
        assert done.returncode == 2 and words in done.stderr and "Traceback" not in done.stderr
        assert not (tmp_path / "x").exists()


def test_the_example_script_runs(tmp_path):
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "examples" / "cosim_vertical.py"
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=tmp_path, check=False)
    assert done.returncode == 0, done.stderr
    assert "phase margin" in done.stdout
    assert (tmp_path / "vertical_currents.png").read_bytes()[:4] == b"\x89PNG"


def test_a_heavier_robot_than_the_controller_believes_is_felt_only_when_coupled(tmp_path):
    """The controller believes the paper's robot, the plant carries 4 kg more on its platform:
    with the robot in the loop the drives draw more current and track worse; with the reference
    load the heavier plant cannot act at all, so both runs equal the believed robot's."""
    believed = tmp_path / "believed.toml"
    believed.write_text("mp = 3.982\n")
    heavy = tmp_path / "heavy.toml"
    heavy.write_text("mp = 7.982\n")
    summaries = {}
    for load in ("coupled", "reference"):
        for plant in (believed, heavy):
            out = tmp_path / f"{load}-{plant.stem}"
            done = subprocess.run([sys.executable, "-m", "pupu3", "cosim", "--example", "vertical", "--dt", "0.002",
                                   "--backend", "python", "--load", load, "--params", str(plant),
                                   "--controller-params", str(believed), "--out", str(out)],
                                  capture_output=True, text=True, check=False)
            assert done.returncode == 0, done.stderr
            summaries[load, plant.stem] = json.loads((out / "summary.json").read_text())["legs"]["A"]
    coupled_heavy, coupled_light = summaries["coupled", "heavy"], summaries["coupled", "believed"]
    assert coupled_heavy["rms_current"] > 1.2 * coupled_light["rms_current"]
    assert coupled_heavy["max_tracking_error_settled"] > coupled_light["max_tracking_error_settled"]
    assert summaries["reference", "heavy"] == summaries["reference", "believed"]


def test_open_loop_voltages_replay_the_closed_loop_on_the_coupled_robot(tmp_path):
    """The voltages a closed loop applied, given back open loop (each held from its row's time to
    the next), drive the coupled robot along the same nut motion with the same currents."""
    params = RobotParameters()
    motion = example("horizontal", params, dt=2e-3)
    closed = run_cosimulation(params, motion, CosimConfig(dt=2e-3, control="voltage"), backend="python",
                              progress=False).columns
    voltages = tmp_path / "u.csv"
    rows = ["t,u_A,u_B,u_C"] + [",".join(repr(float(v)) for v in (closed["t"][k], *(closed[f"u_{leg}"][k + 1]
                                                                               for leg in LEGS)))
                                for k in range(len(closed["t"]) - 1)]
    voltages.write_text("\n".join(rows) + "\n")
    out = tmp_path / "open"
    done = subprocess.run([sys.executable, "-m", "pupu3", "cosim", "--example", "horizontal", "--dt", "0.002",
                           "--backend", "python", "--voltages", str(voltages), "--out", str(out)],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    table = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    column = {name: table[:, i] for i, name in enumerate(header)}
    for leg in LEGS:
        np.testing.assert_allclose(column[f"lambda_{leg}"], closed[f"lambda_{leg}"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(column[f"current_{leg}"], closed[f"current_{leg}"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(column[f"lambda_ref_{leg}"], closed[f"lambda_ref_{leg}"], rtol=0, atol=1e-15)
    assert json.loads((out / "summary.json").read_text())["controller"] is None


@pytest.mark.parametrize(("text", "words"), [
    ("t,u_A,u_B,u_C\n0,1,1,60\n", "u_C = 60 V at t = 0 s exceeds the motor's supply of 48 V"),
    ("t,u_A,u_B,u_C\n0.5,1,1,1\n", "after the motion's start"),
    ("t,u_A,u_B\n0,1,1\n", "missing column(s) u_C"),
    ("t,u_A,u_B,u_C\n0,1,x,1\n", "line 2, column 'u_B': 'x' is not a number"),
])
def test_bad_voltage_files_are_refused_in_one_line(tmp_path, text, words):
    voltages = tmp_path / "u.csv"
    voltages.write_text(text)
    done = subprocess.run([sys.executable, "-m", "pupu3", "cosim", "--example", "vertical", "--backend", "python",
                           "--voltages", str(voltages), "--out", str(tmp_path / "x")],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 2 and words in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()


def test_a_motion_shorter_than_the_settling_time_runs_and_says_so(tmp_path):
    csv = tmp_path / "short.csv"
    csv.write_text("t,x,y,z\n" + "".join(f"{0.01 * k},0,0,{0.4 - 1e-4 * k * k}\n" for k in range(5)))
    done = subprocess.run([sys.executable, "-m", "pupu3", "cosim", "--trajectory", str(csv), "--backend", "python",
                           "--out", str(tmp_path / "out")], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert "not measured (the motion ends before 50 ms)" in done.stdout
    legs = json.loads((tmp_path / "out" / "summary.json").read_text())["legs"]
    assert all(leg["max_tracking_error_settled"] is None and leg["max_tracking_error"] >= 0.0 for leg in legs.values())
