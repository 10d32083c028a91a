"""Issue #25's kinds at the command line, each refused in one line at the depth where it arises
(every command a subprocess: exit status 2, one line on stderr, no traceback, nothing left
behind); the reproductions and their neighbours."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from test_hostile_input import _nothing_left, pupu3, refused

from pupu3_model.trajectories import MAX_SAMPLES

QUICK = ["--motors", "RE30-48V", "--screws", "R12-05", "--amplifiers", "none"]


def _cycle(folder: Path, *segments: str, name: str = "c.toml") -> Path:
    path = folder / name
    path.write_text("[cycle]\nstart = [0.0, 0.0, 0.4]\none_way = true\n"
                    + "".join(f"[[cycle.segment]]\n{segment}\n" for segment in segments))
    return path


# -- kind 1: one bound for the samples of every time grid, checked before it is allocated
@pytest.mark.parametrize(("segments", "command"), [
    (["dwell = 2200"], ["dynamics", "--dt", "0.001"]),  # one dwell of 2.2e6 samples
    (["dwell = 3600"] * 50, ["dynamics"]),  # fifty one-hour dwells at 0.01 s: 1.8e7
    (["dwell = 3600"] * 10, ["size", *QUICK]),  # ten one-hour dwells at the sizing's 1 ms
    (["move_to = [0.0, 0.0, 0.41]\nduration = 3000.0"], ["cosim"]),  # a long move at the co-simulation's 1 ms
])
def test_a_cycle_beyond_the_sample_bound_is_refused_before_it_is_built(tmp_path, segments, command):
    cycle = _cycle(tmp_path, *segments)
    out = tmp_path / ("out.csv" if command[0] == "dynamics" else "out")
    done = pupu3(*command[:1], "--cycle", str(cycle), *command[1:], "--out", str(out), timeout=120)
    line = refused(done, "samples", f"at most {MAX_SAMPLES:.3g}")
    assert "segment" in line and str(cycle) in line
    _nothing_left(tmp_path, "c.toml")


# -- kinds 4 and 6: values that used to end in a traceback or a verdict on nonsense
@pytest.mark.parametrize(("arguments", "words"), [
    (["cosim", "--example", "vertical", "--gear", "1e-300"], ["gear ratio", "[0.001, 1000]"]),
    (["cosim", "--example", "vertical", "--gear", "5e-4"], ["gear ratio", "[0.001, 1000]"]),
    (["size", *QUICK, "--gears", "1e-300"], ["gear ratio", "[0.001, 1000]"]),
    (["size", *QUICK, "--repeat", "99999999999999999999999999"], ["--repeat", "at most 1e+09"]),
    (["size", *QUICK, "--repeat", "1000000001"], ["--repeat", "at most 1e+09"]),
    (["size", *QUICK, "--example", "vertical", "--dwell", "1e308"], ["--dwell", "[0, 3600] s"]),
    (["size", *QUICK, "--example", "vertical", "--dwell", "3600.5"], ["--dwell", "[0, 3600] s"]),
])
def test_absurd_numbers_are_refused_in_one_line(tmp_path, arguments, words):
    done = pupu3(*arguments, "--out", str(tmp_path / "out"))
    refused(done, *words)
    assert "warning" not in done.stderr and not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", [["cosim", "--example", "vertical"], ["dynamics", "--example", "vertical"],
                                     ["glossary"]])
def test_a_symlink_loop_as_out_is_refused_in_words(tmp_path, command):
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    refused(pupu3(*command, "--out", str(tmp_path / "a")), "symbolic link that leads nowhere")


# -- kind 7: a column named twice
@pytest.mark.parametrize(("header", "row", "command"), [
    ("t,x,y,z,x", "{t},0,0,0.4,1", ["dynamics", "--trajectory"]),
    ("t,t,x,y,z", "{t},{t},0,0,0.4", ["dynamics", "--trajectory"]),
    ("t,x,y,z,vx,vy,vz,ax,ay,az,az", "{t},0,0,0.4,0,0,0,0,0,0,0", ["dynamics", "--trajectory"]),
    ("t,u_A,u_B,u_C,u_A", "{t},1,1,1,2", ["cosim", "--example", "vertical", "--voltages"]),
])
def test_a_repeated_column_is_refused_naming_it(tmp_path, header, row, command):
    path = tmp_path / "in.csv"
    path.write_text(header + "\n" + "\n".join(row.format(t=k * 0.1) for k in range(5)) + "\n")
    repeated = next(name for name in header.split(",") if header.split(",").count(name) > 1)
    out = tmp_path / ("out.csv" if command[0] == "dynamics" else "out")
    refused(pupu3(*command, str(path), "--out", str(out)), f"column '{repeated}' appears more than once")
    _nothing_left(tmp_path, "in.csv")


# -- kind 13: every line end csv knows
@pytest.mark.parametrize("end", ["\r", "\r\n", "\n"])
def test_a_csv_reads_alike_with_any_line_end(tmp_path, end):
    path = tmp_path / "in.csv"
    path.write_text(end.join(["t,x,y,z", *(f"{k * 0.1:.1f},0,0,{0.4 + 0.001 * k}" for k in range(6))]) + end,
                    newline="")
    done = pupu3("dynamics", "--trajectory", str(path), "--out", str(tmp_path / "out.csv"))
    assert done.returncode == 0, done.stderr
    assert "(6 samples, 0.5 s)" in done.stdout


# -- kind 9: open loop
def test_open_loop_refuses_what_configures_a_controller_and_needs_no_design(tmp_path):
    voltages = tmp_path / "u.csv"
    voltages.write_text("t,u_A,u_B,u_C\n0,1.0,1.0,1.0\n")
    robot = tmp_path / "robot.toml"
    robot.write_text("mp = 4.0\n")
    for extra, option in ((["--controller-params", str(robot)], "--controller-params"),
                          (["--crossover-hz", "5"], "--crossover-hz"), (["--phase-margin", "50"], "--phase-margin")):
        refused(pupu3("cosim", "--example", "vertical", "--voltages", str(voltages), *extra, "--out",
                      str(tmp_path / "out")), option, "no controller runs")
    # a controller period no PID suits (its Nyquist below any crossover) does not stop an open-loop run
    done = pupu3("cosim", "--example", "vertical", "--dt", "0.3", "--voltages", str(voltages), "--backend", "python",
                 "--out", str(tmp_path / "open"))
    assert done.returncode == 0, done.stderr
    closed = pupu3("cosim", "--example", "vertical", "--dt", "0.3", "--backend", "python",
                   "--out", str(tmp_path / "closed"))
    refused(closed, "crossover")


# -- kinds 11 and 12: long names, full disks, a stdout that cannot be written
def test_the_longest_name_a_file_system_takes_can_be_written(tmp_path):
    name = "a" * 251 + ".csv"  # 255 bytes: the temporary beside it must not be longer
    done = pupu3("dynamics", "--example", "vertical", "--out", str(tmp_path / name))
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_a_stdout_that_cannot_be_written_keeps_the_results(tmp_path):
    with open("/dev/full", "w") as full:
        done = subprocess.run([sys.executable, "-m", "pupu3", "dynamics", "--example", "vertical", "--out",
                               str(tmp_path / "d.csv")], stdout=full, stderr=subprocess.PIPE, text=True, timeout=120,
                              check=False)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and "results are written" in lines[0], done.stderr
    assert (tmp_path / "d.csv").read_text().count("\n") == 302


@pytest.fixture
def full_disk(tmp_path):
    """A 1 MB tmpfs (needs root, as CI runs): what a full disk does to a command's files."""
    mount = tmp_path / "full"
    mount.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mount)],
                                           capture_output=True, check=False).returncode != 0:
        pytest.skip("mounting a small tmpfs needs root")
    yield mount
    subprocess.run(["umount", str(mount)], check=False)


@pytest.mark.parametrize("command", ["cosim", "glossary", "sweep"])
def test_a_full_disk_names_the_file_and_leaves_nothing(full_disk, tmp_path, command):
    kept = full_disk / "fill"
    kept.write_bytes(b"\0" * (1015 if command != "cosim" else 0) * 1024)  # what was there stays
    out = full_disk / "out"
    arguments = {"cosim": ["cosim", "--example", "vertical", "--backend", "python"], "glossary": ["glossary"],
                 "sweep": ["sweep", "--config", str(Path(__file__).resolve().parents[1] / "examples" / "SWEEP.toml"),
                           "--workers", "1"]}[command]
    line = refused(pupu3(*arguments, "--out", str(out) + (".md" if command == "glossary" else "")),
                   "No space left on device")
    assert f"cannot write {out}" in line
    left = sorted(str(p.relative_to(full_disk)) for p in full_disk.rglob("*"))
    if command == "sweep":  # the cases finished before the disk filled stay, for a resume
        assert all(p.endswith(".parquet") or p in ("out", "out/results", "fill") for p in left), left
    else:
        assert left == ["fill"], left
    assert kept.stat().st_size == (1015 if command != "cosim" else 0) * 1024


# -- kind 4: sweep parts that cannot be read are set aside, not fatal
@pytest.mark.parametrize("bad", ["empty", "garbage", "foreign", "misnamed"])
def test_an_unreadable_sweep_part_is_set_aside_and_its_case_runs_again(tmp_path, bad):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from pupu3.sweep import SweepConfig, read_results, run_sweep

    config = SweepConfig(motors=("RE30-48V", "RE40-48V"), screws=("R12-05",), trajectories=("vertical",),
                         cosimulate=False)
    out = tmp_path / "study"
    rows = run_sweep(config, out, serial=True, progress=False)
    assert len(rows) == 2
    victim = sorted((out / "results").glob("*.parquet"))[0]
    if bad == "empty":
        victim.write_bytes(b"")
    elif bad == "garbage":
        victim.write_bytes(os.urandom(4096))
    elif bad == "foreign":
        pq.write_table(pa.table({"something": [1.0, 2.0]}), victim)
    else:  # a good row under another case's name
        other = sorted((out / "results").glob("*.parquet"))[1]
        victim.write_bytes(other.read_bytes())
    done = pupu3("sweep", "--report", str(out))
    assert done.returncode == 0, done.stderr
    warning = [line for line in done.stderr.splitlines() if line.startswith("pupu3: warning: ")]
    assert len(warning) == 1 and victim.name in warning[0] and "set aside" in warning[0]
    assert (out / "unreadable" / victim.name).exists() and not victim.exists()
    assert len(read_results(out)) == 1
    again = run_sweep(config, out, serial=True, progress=False)  # the resume runs the set-aside case again
    assert sorted(r["case"] for r in again) == sorted(r["case"] for r in rows)


def test_a_long_time_scaled_file_segment_counts_its_rows_not_its_duration(tmp_path):
    """A csv segment time-scaled to 3000 s keeps its six rows: the bound counts samples, so the
    cycle is read (its rows are what dynamics writes), not refused for 3e6 samples it has not."""
    rows = "".join(f"{k * 0.2:.1f},0,0,{0.4 + 0.002 * k}\n" for k in range(6))
    (tmp_path / "slow.csv").write_text("t,x,y,z\n" + rows)
    cycle = _cycle(tmp_path, 'csv = "slow.csv"\nduration = 3000.0')
    done = pupu3("dynamics", "--cycle", str(cycle), "--dt", "0.001", "--out", str(tmp_path / "out.csv"))
    assert done.returncode == 0, done.stderr
    assert "(6 samples, 3000 s)" in done.stdout
