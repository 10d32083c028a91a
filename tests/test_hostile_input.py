"""Issue #10's reproductions at the command line and the Python API: each refused in one line.

Every command runs as a user runs it (a subprocess), and must end with exit status 2, one line
on stderr naming what is wrong, no traceback, and no file left behind. The FMU sequences are in
test_fmu_faults.py.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from pupu3_model import DriveError, ParameterError, RobotParameters, TrajectoryError, example


def pupu3(*arguments: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pupu3", *arguments], capture_output=True, text=True,
                          check=False, timeout=timeout, cwd=cwd)


def refused(done: subprocess.CompletedProcess, *words: str) -> str:
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2, done.stderr[-3000:]
    assert len(lines) == 1 and lines[0].startswith("pupu3: error: "), done.stderr[-3000:]
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


def _file(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text)
    return path


def _csv(folder: Path, name: str, rows: list[list[float]], header: str = "t,x,y,z,vx,vy,vz,ax,ay,az") -> Path:
    return _file(folder, name, header + "\n" + "\n".join(",".join(repr(float(v)) for v in row) for row in rows) + "\n")


def _nothing_left(folder: Path, *kept: str) -> None:
    left = sorted(p.name for p in folder.iterdir() if p.name not in kept)
    assert left == [], left


@pytest.mark.parametrize(("name", "text", "words"), [
    ("huge_mp.toml", "mp = 1e308\n", ["mp", "up to 100000 kg", "1e+308"]),
    ("heavy.toml", "mp = 1e8\n", ["mp", "up to 100000 kg"]),
    ("inertia.toml", "J3 = [[1e308, 0, 0], [0, 1e308, 0], [0, 0, 1e308]]\n", ["J3", "at most 1e+06 kg m2"]),
    ("gravity.toml", "g = 1e5\n", ["g", "[0, 100]"]),
])
def test_absurd_robot_parameters_are_refused(tmp_path, name, text, words):
    params = _file(tmp_path, name, text)
    for command in (["dynamics", "--out", str(tmp_path / "out.csv")], ["cosim", "--out", str(tmp_path / "run")]):
        refused(pupu3(*command[:1], "--example", "vertical", "--params", str(params), *command[1:]), *words)
    _nothing_left(tmp_path, name)


def test_an_absurd_acceleration_in_a_trajectory_is_refused(tmp_path):
    rows = [[0.1 * k, 0.0, 0.0, 0.35, 0.0, 0.0, 0.0, 0.0, 0.0, 1e308 if k == 3 else 0.0] for k in range(6)]
    line = refused(pupu3("dynamics", "--trajectory", str(_csv(tmp_path, "t.csv", rows)), "--out",
                         str(tmp_path / "out.csv")), "az", "1e+308", "t = 0.3 s")
    assert "10000 m/s2" in line
    _nothing_left(tmp_path, "t.csv")


def test_a_motion_across_the_workspace_boundary_is_refused_not_given_huge_forces(tmp_path, paper):
    from test_errors import _boundary_pose

    pose = _boundary_pose(paper)
    direction = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    rows = []
    for k in range(5):  # 0.1 m/s outward, arriving at the boundary at the last sample
        t = 0.001 * k
        x, y, z = pose - direction * 0.1 * (0.004 - t)
        rows.append([t, x, y, z, *(0.1 * direction), 0.0, 0.0, 0.0])
    refused(pupu3("dynamics", "--trajectory", str(_csv(tmp_path, "edge.csv", rows)), "--out",
                  str(tmp_path / "out.csv")), "condition number", "> 1e+03")


@pytest.mark.parametrize(("arguments", "words"), [
    (["size", "--example", "vertical", "--gears", ","], ["--gears", "at least one gear ratio"]),
    (["size", "--example", "vertical", "--dwell", "nan"], ["--dwell", "finite"]),
    (["size", "--example", "vertical", "--dwell", "-1"], ["--dwell", ">= 0"]),
    (["size", "--example", "vertical", "--confirm", "0"], ["--confirm", "at least 1"]),
    (["dynamics", "--example", "vertical", "--dt", "1e-9"], ["3e+09 samples", "at most 2e+06"]),
    (["cosim", "--example", "vertical", "--dt", "1e-9"], ["samples", "at most 2e+06"]),
    (["dynamics", "--example", "vertical", "--dt", "inf"], ["--dt", "finite"]),
    (["cosim", "--example", "vertical", "--dt", "0.5"], ["500 ms", "no speed crossover", "shorten the step"]),
    (["cosim", "--example", "vertical", "--dt", "0.5", "--control", "voltage"],
     ["500 ms", "unstable", "shorten the step"]),
    (["cosim", "--example", "vertical", "--gear", "1e6"], ["gear ratio must lie in [0.001, 1000]"]),
    (["size", "--example", "vertical", "--gears", "1,1"], ["--gears", "repeated"]),
])
def test_bad_arguments_are_one_line(tmp_path, arguments, words):
    refused(pupu3(*arguments, "--out", str(tmp_path / "out")), *words)
    _nothing_left(tmp_path)


@pytest.mark.parametrize("option", ["--params", "--catalog", "--controller-params"])
def test_a_binary_file_where_toml_is_expected_is_one_line(tmp_path, option):
    binary = tmp_path / "binary.toml"
    binary.write_bytes(bytes(range(256)) * 4)
    refused(pupu3("cosim", "--example", "vertical", option, str(binary), "--out", str(tmp_path / "run")),
            "binary.toml", "binary file")
    _nothing_left(tmp_path, "binary.toml")


def test_a_binary_sweep_file_and_a_directory_as_trajectory_are_one_line(tmp_path):
    binary = tmp_path / "SWEEP.toml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(200))
    refused(pupu3("sweep", "--config", str(binary), "--out", str(tmp_path / "out")), "SWEEP.toml", "binary")
    refused(pupu3("dynamics", "--trajectory", str(tmp_path), "--out", str(tmp_path / "o.csv")), "is a directory")


def test_a_fifo_as_input_is_refused_without_waiting_for_it(tmp_path):
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    refused(pupu3("dynamics", "--trajectory", str(fifo), "--out", str(tmp_path / "o.csv"), timeout=60),
            "not a regular file")


SWEEP_TYPES = """[sweep]
motors = []
screws = ["R12-05", "R12-05"]
gears = ["a"]
dt = "fast"
trajectories = [1]
params = 5
cosimulate = "no"
dwell = -1
payloads = [1e308]
colour = "red"
"""


def test_a_sweep_file_is_validated_strictly_with_every_problem_at_once(tmp_path):
    line = refused(pupu3("sweep", "--config", str(_file(tmp_path, "SWEEP.toml", SWEEP_TYPES)), "--out",
                         str(tmp_path / "out")))
    for words in ("unknown key 'colour'", "motors is empty", "screws repeats 'R12-05'", "gears: 'a' is not",
                  "dt = 'fast' is not", "trajectories: 1 is not", "params = 5 is not", "cosimulate = 'no' is not",
                  "dwell = -1 is not", "payloads: 1e+308 is not"):
        assert words in line, words
    _nothing_left(tmp_path, "SWEEP.toml")


@pytest.mark.parametrize(("text", "words"), [
    ('[sweep]\nmotors = ["RE30-48V"]\nscrews = ["R12-05"]\ndwell = nan\n', ["dwell = nan is not"]),
    ('[sweep]\nmotors = ["RE30-48V"]\nscrews = ["R12-05"]\ngears = [1.0, 1.0, 2.0]\n', ["gears repeats 1.0"]),
    ('[sweep]\nmotors = ["RE30-48V"]\nscrews = ["R12-05"]\ntrajectories = ["nowhere.csv"]\n',
     ["nowhere.csv", "neither a cycle"]),
    ('[sweep]\nmotors = ["RE30-48V"]\nscrews = ["R12-05"]\ndt = 1e-7\n', ["more than 2e+06"]),
    ('[sweep]\nmotors = "RE30-48V"\n', ["motors must be a list"]),
    ('[sweep]\n[extra]\n', ["unknown table [extra]"]),
])
def test_sweep_values_out_of_range(tmp_path, text, words):
    refused(pupu3("sweep", "--config", str(_file(tmp_path, "SWEEP.toml", text)), "--out", str(tmp_path / "out")),
            *words)
    _nothing_left(tmp_path, "SWEEP.toml")


SMALL_SWEEP = '[sweep]\nmotors = ["RE30-48V"]\nscrews = ["R12-05"]\ncosimulate = false\n'


def test_sweep_workers_and_scheduler_addresses_are_checked(tmp_path):
    config = str(_file(tmp_path, "SWEEP.toml", SMALL_SWEEP))
    refused(pupu3("sweep", "--config", config, "--out", str(tmp_path / "out"), "--workers", "-1"), "--workers")
    refused(pupu3("sweep", "--config", config, "--out", str(tmp_path / "out"), "--scheduler", "foo://bar::"),
            "foo://bar::", "unknown address scheme")
    _nothing_left(tmp_path, "SWEEP.toml")


@pytest.mark.slow
def test_a_silent_server_as_scheduler_is_given_up_on_in_bounded_time(tmp_path):
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    accepted = []

    def accept_silently():  # take connections and never answer, until the test closes the socket
        try:
            for _ in range(4):
                accepted.append(server.accept())
        except OSError:
            pass

    listener = threading.Thread(target=accept_silently, daemon=True)
    listener.start()
    config = str(_file(tmp_path, "SWEEP.toml", SMALL_SWEEP))
    start = time.monotonic()
    done = pupu3("sweep", "--config", config, "--out", str(tmp_path / "out"), "--scheduler",
                 f"tcp://127.0.0.1:{server.getsockname()[1]}", timeout=90)
    refused(done, "no Dask scheduler answered", "within 20 s")
    assert time.monotonic() - start < 60
    _nothing_left(tmp_path, "SWEEP.toml")
    server.shutdown(socket.SHUT_RDWR)  # wakes the accept the listener may still wait in
    server.close()
    listener.join(timeout=10)
    assert not listener.is_alive()


@pytest.mark.slow
def test_ctrl_c_during_a_sweep_is_one_line_and_the_sweep_resumes(tmp_path):
    config = _file(tmp_path, "SWEEP.toml", '[sweep]\nmotors = ["RE30-48V", "RE40-48V", "RE35-30V"]\n'
                   'screws = ["R12-05", "R16-10", "R16-05"]\npayloads = [0.0, 1.0, 2.0]\ndurations = [2.0, 3.0]\n'
                   'trajectories = ["vertical"]\n')
    out = tmp_path / "out"
    # a foreground job of an interactive shell: SIGINT at its default, whatever this test run inherited (a CI
    # runner or a background job may start with SIGINT ignored, and an ignored signal survives exec)
    process = subprocess.Popen([sys.executable, "-m", "pupu3", "sweep", "--config", str(config), "--out", str(out),
                                "--workers", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 300  # a loaded machine starts the cluster slowly: wait for the cases themselves
    while time.monotonic() < deadline and len(list((out / "results").glob("*.parquet"))) < 3:
        time.sleep(0.2)
    assert len(list((out / "results").glob("*.parquet"))) >= 3 and process.poll() is None, "not mid-sweep"
    os.killpg(process.pid, signal.SIGINT)  # what Ctrl-C does: the whole foreground group
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130
    assert stderr.strip().splitlines() == ["pupu3: interrupted (a sweep resumes where it stopped when run again)"]
    finished = len(list((out / "results").glob("*.parquet")))
    assert 3 <= finished < 54 and not list((out / "results").glob(".*.part"))
    done = pupu3("sweep", "--config", str(config), "--out", str(out), "--workers", "2")
    assert done.returncode == 0 and "54 of 54 cases" in done.stdout, done.stderr


def _live_members(group: int) -> list[int]:
    """The processes of a process group that are still running (a zombie has finished)."""
    members = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # ended while being looked at
            continue
        if int(fields[2]) == group and fields[0] != "Z":
            members.append(int(stat.parent.name))
    return members


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from /proc")
def test_ctrl_c_while_the_workers_are_inside_long_cases_is_one_line_and_leaves_no_worker(tmp_path):
    """Two short cases and two of a 600 s motion (a minute or more each): once the short ones are
    on disk the workers are inside the long ones. Ctrl-C ends the sweep with its one line (a
    nanny that waits for its worker's case kills it after 4 s and says so: the two warnings of
    issue #24), the long cases are abandoned, and no worker is left computing them."""
    config = _file(tmp_path, "SWEEP.toml", '[sweep]\nmotors = ["RE30-48V"]\nscrews = ["R12-05"]\n'
                   'payloads = [0.0, 1.0]\ndurations = [2.0, 600.0]\ntrajectories = ["vertical"]\n')
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "pupu3", "sweep", "--config", str(config), "--out", str(out),
                                "--workers", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and len(list((out / "results").glob("*.parquet"))) < 2:
        time.sleep(0.2)
    short = {p.name for p in (out / "results").glob("*.parquet")}
    assert len(short) == 2 and process.poll() is None, "not inside the long cases"
    os.killpg(process.pid, signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130
    assert stderr.strip().splitlines() == ["pupu3: interrupted (a sweep resumes where it stopped when run again)"]
    assert {p.name for p in (out / "results").iterdir()} == short
    deadline = time.monotonic() + 60  # the workers end with the sweep; a bound, not a measure
    while _live_members(process.pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _live_members(process.pid) == []


def test_a_symlink_output_is_followed_and_other_files_are_refused(tmp_path):
    target = _file(tmp_path, "real.csv", "old\n")
    (tmp_path / "link.csv").symlink_to(target)
    done = pupu3("dynamics", "--example", "vertical", "--dt", "0.5", "--out", str(tmp_path / "link.csv"))
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "link.csv").is_symlink() and target.read_text().startswith("t,x,y,z")
    refused(pupu3("dynamics", "--example", "vertical", "--out", "/dev/null"), "/dev/null", "not a regular file")
    line = refused(pupu3("dynamics", "--example", "vertical", "--out", str(tmp_path)), str(tmp_path), "a folder")
    assert ".part" not in line
    _nothing_left(tmp_path, "real.csv", "link.csv")


def test_a_failed_command_leaves_no_plot_behind(tmp_path):
    (tmp_path / "taken").mkdir()
    refused(pupu3("dynamics", "--example", "vertical", "--out", str(tmp_path / "taken"), "--plots",
                  str(tmp_path / "plots")), "a folder")
    _nothing_left(tmp_path, "taken")
    assert not list((tmp_path / "taken").iterdir())


def test_a_short_cosimulation_writes_its_files_and_says_what_it_could_not_measure(tmp_path):
    rows = [[0.01 * k, 0.0, 0.0, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0] for k in range(4)]  # 30 ms
    done = pupu3("cosim", "--trajectory", str(_csv(tmp_path, "short.csv", rows)), "--out", str(tmp_path / "run"))
    assert done.returncode == 0, done.stderr
    assert "not measured (the motion ends before 50 ms)" in done.stdout
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["legs"]["A"]["max_tracking_error_settled"] is None


# ---------------------------------------------------------------------- the Python API
def test_the_python_api_refuses_the_same_inputs():
    with pytest.raises(ParameterError, match="mp"):
        RobotParameters(mp=1e308)
    motion = example("vertical", dt=0.5)
    acceleration = motion.acceleration.copy()
    acceleration[1, 2] = 1e308
    with pytest.raises(TrajectoryError, match="az"):
        type(motion)(motion.time, motion.position, motion.velocity, acceleration)
    from pupu3.sweep import SweepConfig

    with pytest.raises(ParameterError, match="dwell"):
        SweepConfig(motors=("RE30-48V",), screws=("R12-05",), dwell=math.nan).validate()


def test_a_drive_step_the_model_cannot_take_leaves_the_drive_where_it_was():
    from motor_models import DEFAULT_MOTOR, DEFAULT_SCREW, Drive, load_motor, load_screw

    drive = Drive(load_motor(DEFAULT_MOTOR), load_screw(DEFAULT_SCREW))
    drive.step(5.0, 10.0, 1e-3)
    before = drive.outputs()
    for u, f_load, h in ((0.0, 1e8, 1e-3), (math.nan, 0.0, 1e-3), (1e300, 0.0, 1e-3), (1.0, 0.0, 0.0),
                         (1.0, 0.0, -1e-3), (1.0, 0.0, 1e9)):
        with pytest.raises(DriveError):
            drive.step(u, f_load, h)
        assert drive.outputs() == before
    assert drive.energy_balance() == pytest.approx(0.0, abs=1e-9)
