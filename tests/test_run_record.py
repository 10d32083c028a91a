"""Every result says what produced it: summary.json's ``inputs`` and the titles of its plots and
report (pupu3/record.py)."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from pupu3 import __version__
from pupu3.cli import main
from pupu3.io import write_csv
from pupu3_model import RobotParameters, example


@pytest.fixture
def inputs(tmp_path, monkeypatch):
    """A short motion as a CSV file, a plant with a heavy payload and a controller that believes
    in a light one, in the working folder."""
    motion = example("vertical", RobotParameters(), dt=1e-3)
    n = 201
    write_csv(tmp_path / "short.csv", {"t": motion.time[:n], "x": motion.position[:n, 0],
                                       "y": motion.position[:n, 1], "z": motion.position[:n, 2]})
    (tmp_path / "heavy.toml").write_text("mp = 9.5\n")
    (tmp_path / "robot.toml").write_text("mp = 3.0\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _sha256(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_cosim_records_its_command_robots_drive_and_files(inputs, monkeypatch):
    titles = []
    import pupu3.report.plots as plots

    real_save = plots.save_figure
    monkeypatch.setattr(plots, "save_figure", lambda figure, path: (titles.append(
        figure.axes[0].get_title()), real_save(figure, path)))
    argv = ["cosim", "--trajectory", "short.csv", "--params", "heavy.toml", "--controller-params", "robot.toml",
            "--motor", "RE40-48V", "--backend", "python", "--out", "run2"]
    assert main(argv) in (0, None)
    record = json.loads((inputs / "run2" / "summary.json").read_text())["inputs"]
    assert record["command_line"] == ["pupu3", *argv]
    assert record["version"] == __version__
    assert record["robot_plant"]["mp"] == 9.5 and record["robot_controller"]["mp"] == 3.0
    assert record["robot_plant"]["l2"] == RobotParameters().l2  # every parameter, not only those the file set
    assert record["robot_plant"]["stroke_min"] is None  # no stop: null, not a number
    assert record["drive"]["motor"]["name"] == "RE40-48V"
    assert record["drive"]["motor"]["resistance"] > 0 and record["drive"]["gear"]["ratio"] == 1.0
    assert {f["role"]: (f["path"], f["sha256"]) for f in record["files"]} == {
        "trajectory": ("short.csv", _sha256(inputs / "short.csv")),
        "params": ("heavy.toml", _sha256(inputs / "heavy.toml")),
        "controller_params": ("robot.toml", _sha256(inputs / "robot.toml"))}
    assert record["dt"] == 1e-3
    label = ("cosim --trajectory short.csv --params heavy.toml --controller-params robot.toml --motor RE40-48V"
             " --backend python")
    assert record["run_label"] == label
    assert len(titles) == 5 and all("--params heavy.toml" in t and "run2" not in t for t in titles)


def test_two_runs_that_differ_in_a_file_say_so(inputs):
    for out, params in (("a", "heavy.toml"), ("b", "robot.toml")):
        assert main(["cosim", "--trajectory", "short.csv", "--params", params, "--backend", "python",
                     "--out", out]) in (0, None)
    a, b = (json.loads((inputs / out / "summary.json").read_text())["inputs"] for out in ("a", "b"))
    params = [{f["role"]: f["sha256"] for f in record["files"]}["params"] for record in (a, b)]
    assert params[0] != params[1]
    assert a["robot_plant"]["mp"] != b["robot_plant"]["mp"]
    assert a["run_label"] != b["run_label"]


def test_size_records_its_inputs_in_the_summary_and_the_report(inputs):
    argv = ["size", "--trajectory", "short.csv", "--motors", "RE30-48V", "--screws", "R12-05", "--amplifiers",
            "none", "--out", "sizing"]
    main(argv)
    summary = json.loads((inputs / "sizing" / "summary.json").read_text())
    record = summary["inputs"]
    assert record["command_line"] == ["pupu3", *argv] and record["drive"] is None
    assert [f["role"] for f in record["files"]] == ["trajectory"]
    report = (inputs / "sizing" / "report.html").read_text()
    assert "pupu3 size --trajectory short.csv --motors RE30-48V --screws R12-05 --amplifiers none</code>" in report
    assert _sha256(inputs / "short.csv")[:12] in report


def test_a_python_api_run_records_its_robots_and_drive_without_a_command():
    from pupu3.cosim import run_cosimulation

    params = RobotParameters(mp=4.0)
    motion = example("horizontal", params, dt=1e-3)
    short = type(motion)(motion.time[:51], motion.position[:51], motion.velocity[:51], motion.acceleration[:51])
    record = run_cosimulation(params, short, backend="python", progress=False).summary.inputs
    assert record.command_line is None and record.files == ()
    assert record.robot_plant["mp"] == 4.0 == record.robot_controller["mp"]
    assert np.isclose(record.dt, 1e-3)


def test_every_result_folder_maps_each_column_it_wrote_to_its_unit(inputs):
    assert main(["cosim", "--trajectory", "short.csv", "--backend", "python", "--out", "run"]) in (0, None)
    header = (inputs / "run" / "timeseries.csv").read_text().splitlines()[0].split(",")
    units = json.loads((inputs / "run" / "units.json").read_text())
    assert list(units) == header
    assert {name: units[name] for name in ("t", "x", "z_ref", "f10_A", "current_B", "u_C", "speed_A",
                                           "temperature_winding_C", "power_electrical_A")} == {
        "t": "s", "x": "m", "z_ref": "m", "f10_A": "N", "current_B": "A", "u_C": "V", "speed_A": "rad/s",
        "temperature_winding_C": "degC", "power_electrical_A": "W"}
    main(["size", "--trajectory", "short.csv", "--motors", "RE30-48V", "--screws", "R12-05", "--amplifiers", "none",
          "--out", "sizing"])
    header = (inputs / "sizing" / "candidates.csv").read_text().splitlines()[0].split(",")
    units = json.loads((inputs / "sizing" / "units.json").read_text())
    assert list(units) == header and units["gear.ratio"] == "1" and units["rank"] == "1"


def test_a_sweep_records_its_inputs_settings_and_counts(tmp_path, monkeypatch):
    (tmp_path / "robot.toml").write_text("mp = 5.0\n")
    (tmp_path / "SWEEP.toml").write_text('[sweep]\nmotors = ["RE30-48V"]\nscrews = ["R12-05", "R16-05"]\n'
                                         'trajectories = ["vertical"]\ncosimulate = false\nparams = "robot.toml"\n')
    monkeypatch.chdir(tmp_path)
    argv = ["sweep", "--config", "SWEEP.toml", "--workers", "1", "--out", "study"]
    assert main(argv) in (0, None)
    summary = json.loads((tmp_path / "study" / "summary.json").read_text())
    record = summary["inputs"]
    assert record["command_line"] == ["pupu3", *argv] and record["robot_plant"]["mp"] == 5.0
    assert {f["role"]: f["sha256"] for f in record["files"]} == {
        "config": _sha256(tmp_path / "SWEEP.toml"), "params": _sha256(tmp_path / "robot.toml")}
    assert summary["sweep"]["screws"] == ["R12-05", "R16-05"] and summary["sweep"]["cosimulate"] is False
    assert (summary["cases_total"], summary["cases_finished"]) == (2, 2)
    header = (tmp_path / "study" / "results.csv").read_text().splitlines()[0].split(",")
    units = json.loads((tmp_path / "study" / "units.json").read_text())
    assert list(units) == header and units["payload"] == "kg" and units["duration"] == "s"
    assert main(["sweep", "--report", "study"]) in (0, None)
    page = (tmp_path / "study" / "sweep_report.html").read_text()
    assert "pupu3 sweep --config SWEEP.toml --workers 1</code>" in page
    assert _sha256(tmp_path / "SWEEP.toml")[:12] in page
