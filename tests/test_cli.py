"""`pupu3 dynamics`: the table, the plots, and one clear line for each user mistake."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from pupu3.cli import main
from pupu3_model import CSV_COLUMNS, example, inverse_dynamics

EXPECTED_HEADER = (
    "t,x,y,z,vx,vy,vz,ax,ay,az,lambda_A,lambda_B,lambda_C,lambda_dot_A,lambda_dot_B,lambda_dot_C,"
    "lambda_ddot_A,lambda_ddot_B,lambda_ddot_C,f10_A,f10_B,f10_C,f21_A,f21_B,f21_C,f32_A,f32_B,f32_C,"
    "f43_A,f43_B,f43_C,f54_A,f54_B,f54_C"
)


def test_dynamics_writes_the_table_and_the_figures(tmp_path, paper):
    out, plots = tmp_path / "vertical.csv", tmp_path / "plots"
    assert main(["dynamics", "--example", "vertical", "--dt", "0.05", "--out", str(out), "--plots", str(plots)]) == 0
    lines = out.read_text().splitlines()
    assert lines[0] == EXPECTED_HEADER == ",".join(CSV_COLUMNS)
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert table.shape == (61, 34)
    expected = inverse_dynamics(paper, example("vertical", paper, dt=0.05)).columns()
    for j, name in enumerate(CSV_COLUMNS):
        np.testing.assert_array_equal(table[:, j], expected[name] + 0.0, err_msg=name)  # full precision
    assert sorted(p.name for p in plots.iterdir()) == ["f10.png", "f21.png", "f32.png", "f43.png", "f54.png"]
    assert all((plots / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for name in ("f10.png", "f54.png"))


def test_dynamics_from_a_csv_trajectory(tmp_path, paper):
    source = tmp_path / "in.csv"
    move = example("horizontal", paper, dt=0.1)
    with source.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az"])
        writer.writerows(np.column_stack([move.time, move.position, move.velocity, move.acceleration]).tolist())
    out = tmp_path / "out.csv"
    assert main(["dynamics", "--trajectory", str(source), "--out", str(out)]) == 0
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    np.testing.assert_allclose(table[:, CSV_COLUMNS.index("f10_C")], inverse_dynamics(paper, move).f10_C, rtol=1e-15)


def _unreachable_csv(tmp_path):
    path = tmp_path / "far.csv"
    path.write_text("t,x,y,z\n" + "\n".join(f"{0.1 * k},{0.02 * k},{0.02 * k},0.4" for k in range(10)) + "\n")
    return path


@pytest.mark.parametrize(("arguments", "words"), [
    (lambda d: ["--trajectory", str(_unreachable_csv(d))], ["outside the workspace", "leg A", "t = "]),
    (lambda d: ["--example", "vertical", "--params", str(_file(d, "p.toml", "l2 = -1\n"))], ["p.toml", "l2"]),
    (lambda d: ["--example", "vertical", "--params", str(_file(d, "p.toml", "lenght = 1\n"))], ["unknown key"]),
    (lambda d: ["--trajectory", str(_file(d, "t.csv", "t,x,y,z\n0,0,0,x\n"))], ["t.csv line 2", "'z'"]),
    (lambda d: ["--example", "vertical", "--dt", "0.007"], ["divide"]),
    (lambda d: ["--example", "vertical", "--dt", "zero"], ["--dt", "not a number"]),
    (lambda d: ["--example", "sideways"], ["invalid choice"]),
])
def test_user_mistakes_exit_2_with_one_line_and_no_file(tmp_path, arguments, words):
    out, plots = tmp_path / "out" / "result.csv", tmp_path / "plots"
    command = [sys.executable, "-m", "pupu3", "dynamics", *arguments(tmp_path), "--out", str(out),
               "--plots", str(plots)]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pupu3: error: "), done.stderr
    assert "Traceback" not in done.stderr
    for word in words:
        assert word in lines[0]
    assert not out.exists() and not plots.exists()
    assert not list(tmp_path.rglob("*.part"))


def test_unwritable_output_is_a_user_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["dynamics", "--example", "vertical", "--out", str(blocker / "x.csv")]) == 2
    assert "cannot write" in capsys.readouterr().err


def _file(directory, name, text):
    path = directory / name
    path.write_text(text)
    return path


def test_version_is_the_installed_package_s():
    """``pupu3 --version`` exits 0 with the version the installed distribution declares."""
    from importlib.metadata import version

    done = subprocess.run([sys.executable, "-m", "pupu3", "--version"], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"pupu3 {version('pupu3')}"


@pytest.mark.parametrize("command", [["cosim", "--example", "vertical"], ["size"], ["sweep", "--config", "x.toml"],
                                     ["build-fmu"]])
def test_an_existing_file_as_a_result_folder_is_refused_before_any_work(tmp_path, capsys, command):
    taken = tmp_path / "forces.csv"
    taken.write_text("t\n0\n")
    assert main([*command, "--out", str(taken)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert f"{taken} is an existing file, not a folder" in line and "File exists" not in line
    assert taken.read_text() == "t\n0\n"


def test_cosim_takes_the_loops_crossover_and_phase_margin(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["cosim", "--example", "horizontal", "--dt", "0.002", "--crossover-hz", "8", "--phase-margin", "45",
                 "--backend", "python", "--out", str(out)]) == 0
    controller = json.loads((out / "summary.json").read_text())["controller"]
    assert (controller["position_crossover_hz_target"], controller["phase_margin_deg_target"]) == (8.0, 45.0)
    loops = {loop["loop"]: loop for loop in controller["loops"]}
    # the cascade's speed loop at four times the position loop's on the heaviest mode, each loop's
    # margin met on its worst mode; the position loop crosses over near Kv / (2 pi)
    assert controller["speed_crossover_hz_target"] == 32.0
    assert loops["speed"]["phase_margin_deg"] >= 44.5 and loops["position"]["phase_margin_deg"] >= 44.5
    assert loops["position"]["crossover_hz"] == pytest.approx(8.0, rel=0.25)
    voltage = tmp_path / "voltage"
    assert main(["cosim", "--example", "horizontal", "--dt", "0.002", "--crossover-hz", "8", "--phase-margin", "45",
                 "--control", "voltage", "--backend", "python", "--out", str(voltage)]) == 0
    controller = json.loads((voltage / "summary.json").read_text())["controller"]
    assert (controller["crossover_hz_target"], controller["phase_margin_deg_target"]) == (8.0, 45.0)
    assert controller["crossover_hz"] == pytest.approx(8.0, rel=0.02)  # the sampled loop's, python-control's
    assert controller["phase_margin_deg"] == pytest.approx(45.0, abs=1.0)
    for bad in (["--phase-margin", "95"], ["--phase-margin", "0"], ["--crossover-hz", "-3"]):
        assert main(["cosim", "--example", "horizontal", *bad, "--out", str(tmp_path / "no")]) == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not (tmp_path / "no").exists()
