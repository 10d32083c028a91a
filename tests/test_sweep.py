"""Sweeps on Dask: the same results as serial, resumable, failures recorded, a report."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from pupu3.report.sweep_report import render_sweep_report
from pupu3.sweep import SweepConfig, read_results, run_sweep
from pupu3_model import ParameterError

SWEEP = """
[sweep]
motors = ["RE25-118743-12V", "RE30-48V", "RE40-48V"]
screws = ["Tr12x3", "R16-10"]  # the self-locking screw holds with the amplifier off (no brake fits an RE 30)
payloads = [0.0, 4.0]
durations = [2.0, 3.0]
trajectories = ["vertical"]
dt = 0.004
"""


def _config(tmp_path, text=SWEEP, name="sweep.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _comparable(rows):
    return sorted(({k: v for k, v in row.items() if k != "wall_time"} for row in rows), key=lambda r: r["case"])


@pytest.mark.slow
def test_local_cluster_gives_the_serial_results(tmp_path):
    config = SweepConfig.from_toml(_config(tmp_path))
    assert len(config.cases()) == 24
    serial = run_sweep(config, tmp_path / "serial", serial=True, progress=False)
    parallel = run_sweep(config, tmp_path / "dask", workers=2, progress=False)
    assert len(serial) == len(parallel) == 24
    assert _comparable(serial) == _comparable(parallel)
    import pyarrow.parquet as pq

    table = pq.read_table(tmp_path / "dask" / "results.parquet")
    assert table.num_rows == 24 and set(table.column("case").to_pylist()) == {r["case"] for r in serial}
    assert any(r["passed"] for r in serial) and not all(r["passed"] for r in serial)
    # a drive that carries the heavier payload carries the lighter one
    passed = {(r["motor"], r["screw"], r["duration"], r["payload"]): r["passed"] for r in serial}
    for (motor, screw, duration, payload), ok in passed.items():
        if ok and payload > 0:
            assert passed[motor, screw, duration, 0.0], (motor, screw, duration)
    page = render_sweep_report(tmp_path / "dask").read_text()
    every_case = page.split("<h2>Every case</h2>")[1]
    assert "<h2>vertical</h2>" in page and every_case.count("<tr>") == 25 and str(tmp_path) not in page


@pytest.mark.slow
def test_a_killed_sweep_resumes_and_runs_every_case_exactly_once(tmp_path):
    path = _config(tmp_path)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "pupu3", "sweep", "--config", str(path), "--out", str(out), "--workers", "2"]
    first = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list((out / "results").glob("*.parquet"))) < 4:
        time.sleep(0.05)
        assert first.poll() is None, "the sweep finished before it could be interrupted"
    os.killpg(first.pid, signal.SIGKILL)  # the master and its Dask workers, mid-sweep
    first.wait()
    interrupted = {p.stem for p in (out / "results").glob("*.parquet")}
    assert 4 <= len(interrupted) < 24
    again = subprocess.run(command, capture_output=True, text=True, check=False)
    assert again.returncode == 0, again.stderr
    rows = read_results(out)
    cases = [r["case"] for r in rows]
    assert len(cases) == 24 and len(set(cases)) == 24
    assert set(cases) == {c.case for c in SweepConfig.from_toml(path).cases()}
    # the finished cases were not run again: their files are untouched
    assert interrupted <= set(cases)


def test_a_failing_case_is_recorded_and_the_sweep_goes_on(tmp_path):
    far = tmp_path / "far.csv"
    far.write_text("t,x,y,z\n" + "\n".join(f"{0.1 * k},{0.03 * k},{0.03 * k},0.4" for k in range(11)) + "\n")
    text = SWEEP.replace('trajectories = ["vertical"]', 'trajectories = ["vertical", "far.csv"]').replace(
        'motors = ["RE25-118743-12V", "RE30-48V", "RE40-48V"]', 'motors = ["RE30-48V"]')
    config = SweepConfig.from_toml(_config(tmp_path, text))
    rows = run_sweep(config, tmp_path / "out", serial=True, progress=False)
    failures = [r for r in rows if r["failure"]]
    assert failures and all("WorkspaceError" in r["failure"] and "far.csv" in r["trajectory"] for r in failures)
    assert any(r["passed"] for r in rows if not r["failure"])


def test_bad_sweep_files(tmp_path):
    with pytest.raises(ParameterError, match="unknown key 'motor'"):
        SweepConfig.from_toml(_config(tmp_path, "[sweep]\nmotor = ['RE30-48V']\n"))
    with pytest.raises(ParameterError, match="unknown motor 'RE99'"):
        SweepConfig.from_toml(_config(tmp_path, "[sweep]\nmotors = ['RE99']\n"))
    with pytest.raises(ParameterError, match=r"\[sweep\]"):
        SweepConfig.from_toml(_config(tmp_path, "motors = ['RE30-48V']\n"))
    done = subprocess.run([sys.executable, "-m", "pupu3", "sweep", "--report", str(tmp_path / "nothing")],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 2 and "no results" in done.stderr


def test_durations_scale_a_csv_motion_and_without_them_it_runs_at_its_own(tmp_path):
    """A CSV motion of 3 s swept over durations 1.5 and 3 s: the 1.5 s case is the same path at
    twice the speed (velocities doubled, accelerations four times), never the 3 s numbers again."""
    from pupu3.sweep import SweepConfig, own_duration, run_case
    from pupu3_model import example, read_csv

    move = example("vertical", dt=0.01)
    source = tmp_path / "lift.csv"
    rows = np.column_stack([move.time, move.position, move.velocity, move.acceleration])
    source.write_text("t,x,y,z,vx,vy,vz,ax,ay,az\n" + "\n".join(",".join(map(repr, r.tolist())) for r in rows) + "\n")
    scaled = read_csv(source).time_scaled(1.5)
    np.testing.assert_allclose(scaled.velocity, 2.0 * move.velocity, rtol=1e-12)
    np.testing.assert_allclose(scaled.acceleration, 4.0 * move.acceleration, rtol=1e-12)
    np.testing.assert_allclose(scaled.position, move.position, rtol=0)
    config = SweepConfig(motors=("RE30-48V",), screws=("R12-05",), trajectories=(str(source),), durations=(1.5, 3.0),
                         cosimulate=False)
    cases = config.cases()
    assert [c.duration for c in cases] == [1.5, 3.0]
    fast, slow = (run_case(c, config) for c in cases)
    assert fast.failure == slow.failure == ""
    assert fast.peak_speed == pytest.approx(2.0 * slow.peak_speed, rel=1e-3)
    own = SweepConfig(motors=("RE30-48V",), screws=("R12-05",), trajectories=(str(source), "vertical"),
                      cosimulate=False)
    assert [c.duration for c in own.cases()] == [own_duration(str(source)), 3.0] == [3.0, 3.0]


def test_the_default_sweep_runs_the_closed_cycles_and_scales_them_whole(tmp_path):
    """By default a sweep sizes the two built-in closed cycles, each at its own 7 s; a duration runs
    the whole cycle (moves and rests) faster: twice as fast, twice the speed. A dwell is refused
    for a closed cycle (its rests are its own)."""
    from pupu3.sweep import SweepConfig, run_case
    from pupu3_model import CYCLES, ParameterError

    config = SweepConfig(motors=("RE30-48V",), screws=("R12-05",), cosimulate=False)
    assert config.trajectories == CYCLES
    assert [(c.trajectory, c.duration) for c in config.cases()] == [("vertical-cycle", 7.0),
                                                                      ("horizontal-cycle", 7.0)]
    fast = SweepConfig(motors=("RE30-48V",), screws=("R12-05",), trajectories=("vertical-cycle",),
                       durations=(3.5, 7.0), cosimulate=False)
    quick, own = (run_case(c, fast) for c in fast.cases())
    assert quick.failure == own.failure == ""
    assert quick.peak_speed == pytest.approx(2.0 * own.peak_speed, rel=1e-3)
    with pytest.raises(ParameterError, match="dwell = 1 s is for one-way motions, but vertical-cycle"):
        SweepConfig(motors=("RE30-48V",), screws=("R12-05",), dwell=1.0).validate()


@pytest.mark.browser
def test_the_sweep_report_names_the_smallest_drive_and_fits_a_laptop_screen(tmp_path):
    """A screening sweep over two trajectories, one a CSV file: per trajectory the smallest passing
    motor and its screw in each cell, the failing cases with their reasons, no absolute path, and
    nothing wider than a 1366 px window."""
    from browser import render_in_chromium

    from pupu3_model import example

    move = example("horizontal", dt=0.01)
    source = tmp_path / "shuffle.csv"
    rows = np.column_stack([move.time, move.position])
    source.write_text("t,x,y,z\n" + "\n".join(",".join(map(repr, r.tolist())) for r in rows) + "\n")
    config = SweepConfig(motors=("RE25-118743-12V", "RE30-48V", "RE40-48V"), screws=("R12-05", "R16-10", "Tr12x3"),
                         payloads=(0.0, 3.0), durations=(2.0, 3.5), trajectories=("vertical-cycle", str(source)),
                         cosimulate=False)
    run_sweep(config, tmp_path / "study", serial=True, progress=False)
    page = render_in_chromium(render_sweep_report(tmp_path / "study"), "sweep_report.png")
    assert "<h2>vertical-cycle</h2>" in page and "<h2>shuffle.csv</h2>" in page and str(tmp_path) not in page
    assert "<b>RE30-48V</b>" in page and "R12-05" in page
    assert "Cases that fail" in page and "RMS torque (continuous)" in page
    assert "rms torque [N.m]" in page and "max tracking error settled [mm]" in page


def test_a_sweep_pairs_drives_with_gearheads_and_amplifiers(tmp_path):
    """gearheads extend the gear axis with the gearhead's own ratio, amplifiers multiply the
    drives; their checks reach the case's failed checks; an unknown id is refused by name."""
    from pupu3.sweep import SweepConfig, run_case
    from pupu3_model import ParameterError

    config = SweepConfig(motors=("RE30-48V",), screws=("R12-05",), gearheads=("GP22C-143971",),
                         amplifiers=("ESCON-50-5", "EPOS4-50-5"), trajectories=("vertical",), cosimulate=False)
    cases = config.cases()
    assert [(c.gear.ratio, c.gearhead, c.amplifier) for c in cases] == [
        (1.0, "", "ESCON-50-5"), (1.0, "", "EPOS4-50-5"), (3.75, "GP22C-143971", "ESCON-50-5"),
        (3.75, "GP22C-143971", "EPOS4-50-5")]
    plain = SweepConfig(motors=("RE30-48V",), screws=("R12-05",), trajectories=("vertical",), cosimulate=False)
    assert plain.cases()[0].case not in {c.case for c in cases}  # ids stay those of a sweep without the keys
    results = [run_case(c, config) for c in cases]
    assert all(r.failure == "" for r in results)
    # a GP 22 C carries 0.5 N m continuous, 0.8 N m intermittent: the lift's screw torque (0.05 N m) stays under
    assert "gearhead output torque" not in results[2].failed_checks
    assert results[2].peak_speed == pytest.approx(3.75 * results[0].peak_speed, rel=1e-6)
    with pytest.raises(ParameterError, match=r"unknown gearhead 'GP99'.*unknown amplifier 'AMP'"):
        SweepConfig(motors=("RE30-48V",), screws=("R12-05",), gearheads=("GP99",), amplifiers=("AMP",)).validate()


def test_dask_logging_quiets_this_process_and_the_processes_it_spawns():
    """A spawned worker sets up its logging from the environment at its import, not from this
    process's loggers: within dask_logging neither emits a Dask line (nor shows a warning Dask
    raises about itself); after it both do again."""
    import logging
    import warnings

    from pupu3.cluster import dask_logging

    script = ("import logging, distributed; logging.getLogger('distributed.nanny').warning('nanny line');"
              " logging.getLogger('distributed.client').error('client line')")

    def spawned() -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=False)

    def here() -> list[bool]:  # would this process emit the nanny's warning, the client's error
        return [logging.getLogger("distributed.nanny").isEnabledFor(logging.WARNING),
                logging.getLogger("distributed.client").isEnabledFor(logging.ERROR)]

    def warned() -> list[str]:  # the warnings shown: one Dask raises about itself, one about pupu3's code
        with warnings.catch_warnings(record=True) as seen:
            warnings.warn_explicit("dask's own", UserWarning, "node.py", 1, module="distributed.node")
            warnings.warn_explicit("pupu3's", UserWarning, "cli.py", 1, module="pupu3.cli")
        return [str(item.message) for item in seen]

    environment = dict(os.environ)
    with dask_logging():
        quiet = spawned()
        assert here() == [False, False] and warned() == ["pupu3's"]
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr
    loud = spawned()
    assert "nanny line" in loud.stderr and "client line" in loud.stderr
    assert here() == [True, True] and dict(os.environ) == environment and warned() == ["dask's own", "pupu3's"]


@pytest.mark.slow
def test_a_sweep_prints_no_dask_line_unless_verbose(tmp_path):
    """From the start of the cluster to its close, stderr holds nothing (the summary is on
    stdout); with --verbose Dask's own lines are there. Port 8787, the one Dask's scheduler
    asks for and warns about when it is taken, is taken (as by a second sweep): the scheduler
    does not ask for it, so not even --verbose shows that warning."""
    import socket

    path = _config(tmp_path, '[sweep]\nmotors = ["RE30-48V", "RE40-48V"]\nscrews = ["R12-05"]\ncosimulate = false\n')
    runs = {}
    with socket.socket() as taken:
        try:
            taken.bind(("127.0.0.1", 8787))
            taken.listen(1)
        except OSError:  # taken already, by something else
            pass
        for flags in ((), ("--verbose",)):
            runs[flags] = subprocess.run([sys.executable, "-m", "pupu3", "sweep", "--config", str(path), "--out",
                                          str(tmp_path / f"out{len(flags)}"), "--workers", "2", *flags],
                                         capture_output=True, text=True, check=False, timeout=600)
            assert runs[flags].returncode == 0 and "4 of 4 cases" in runs[flags].stdout, runs[flags].stderr
    assert runs[()].stderr == ""
    verbose = runs[("--verbose",)].stderr
    assert "distributed.scheduler - INFO" in verbose and "8787" not in verbose


def _csv_rows(path):
    """results.csv read back by the Parquet's column types: text as is, True/False, a float or
    an empty field for a figure not computed."""
    import csv

    import pyarrow as pa

    from pupu3.sweep import _schema

    types = {item.name: item.type for item in _schema()}
    with open(path, newline="") as handle:
        reader = csv.reader(handle)
        header = next(reader)
        rows = []
        for values in reader:
            row = {}
            for name, value in zip(header, values, strict=True):
                if types[name] == pa.bool_():
                    row[name] = {"True": True, "False": False}[value]
                elif types[name] == pa.float64():
                    row[name] = None if value == "" else float(value)
                else:
                    row[name] = value
            rows.append(row)
    return header, rows


def _tricky_result():
    """A row whose text needs quoting and whose floats need every digit to read back equal."""
    from motor_models import Gear
    from pupu3.sweep import Case, CaseResult

    case = Case(case="0" * 16, motor="RE30-48V", screw="R12-05", gear=Gear(ratio=3.75, efficiency=0.7, inertia=1e-7),
                payload=0.1 + 0.2, duration=1 / 3, trajectory="/some where/a, \"b\".csv")
    return CaseResult(case, failed_checks="peak torque; rms torque", failure='DriveError: "x", then\na second line',
                      rms_torque=0.1 + 0.2, peak_torque=5e-324, peak_voltage=1.7976931348623157e308,
                      temperature_winding_peak=-0.0, wall_time=2 / 3)


def test_the_results_csv_holds_the_parquet_rows_and_columns(tmp_path):
    """results.csv beside results.parquet: the Parquet's columns in its order (names only), the
    same rows in the same order, every value equal after reading it back; and written anew,
    the same, by --report."""
    import pyarrow.parquet as pq

    from pupu3.sweep import RESULT_FIELDS, write_row

    far = tmp_path / "far.csv"
    far.write_text("t,x,y,z\n" + "\n".join(f"{0.1 * k},{0.03 * k},{0.03 * k},0.4" for k in range(11)) + "\n")
    config = SweepConfig(motors=("RE30-48V", "RE40-48V"), screws=("R12-05",), payloads=(0.0, 4.0),
                         trajectories=("vertical", str(far)), cosimulate=False)
    out = tmp_path / "out"
    write_row(out, _tricky_result())  # a case of no grid: a resumed sweep keeps it, as it keeps any finished row
    rows = run_sweep(config, out, serial=True, progress=False)
    assert len(rows) == 9 and any(r["failure"] for r in rows) and any(r["rms_torque"] is None for r in rows)
    table = pq.read_table(out / "results.parquet")
    header, from_csv = _csv_rows(out / "results.csv")
    assert header == table.column_names == list(RESULT_FIELDS)
    assert from_csv == table.to_pylist()
    assert sorted(from_csv, key=lambda r: r["case"]) == sorted(rows, key=lambda r: r["case"])
    tricky = next(r for r in from_csv if r["case"] == "0" * 16)
    assert tricky["failure"] == 'DriveError: "x", then\na second line' and tricky["rms_torque"] == 0.1 + 0.2
    assert tricky["peak_torque"] == 5e-324 and tricky["peak_speed"] is None
    assert sorted(p.name for p in out.iterdir()) == ["results", "results.csv", "results.parquet", "units.json"]
    written = (out / "results.csv").read_bytes()
    for name in ("results.csv", "results.parquet"):
        (out / name).unlink()
    done = subprocess.run([sys.executable, "-m", "pupu3", "sweep", "--report", str(out)], capture_output=True,
                          text=True, check=False)
    assert done.returncode == 0 and "results.csv" in done.stdout, done.stderr
    assert (out / "results.csv").read_bytes() == written
    assert pq.read_table(out / "results.parquet").to_pylist() == table.to_pylist()
    assert sorted(p.name for p in out.iterdir()) == ["results", "results.csv", "results.parquet", "sweep_report.html",
                                                    "units.json"]


def test_a_results_csv_that_fails_midway_leaves_both_tables_as_they_were(tmp_path, monkeypatch):
    """The whole-table files are renamed into place together: a CSV that cannot be finished (a
    full disk, say) leaves no part file, and neither a new Parquet nor a half CSV."""
    import csv

    from pupu3.sweep import write_row, write_tables

    out = tmp_path / "out"
    write_row(out, _tricky_result())
    write_tables(out, read_results(out))
    before = {name: (out / name).read_bytes() for name in ("results.csv", "results.parquet")}
    real_writer = csv.writer

    class FullDisk:
        def __init__(self, handle, **options):
            self.writer = real_writer(handle, **options)

        def writerow(self, row):
            return self.writer.writerow(row)

        def writerows(self, rows):
            raise OSError(28, "No space left on device")

    monkeypatch.setattr(csv, "writer", FullDisk)
    rows = read_results(out)
    with pytest.raises(OSError, match="No space left"):
        write_tables(out, [*rows, {**rows[0], "case": "1" * 16}])
    assert {name: (out / name).read_bytes() for name in before} == before
    assert sorted(p.name for p in out.iterdir()) == ["results", "results.csv", "results.parquet", "units.json"]


def test_a_row_interrupted_while_it_is_written_leaves_no_part_file(tmp_path, monkeypatch):
    """Ctrl-C reaches the process that writes the rows, at any moment: one that lands between
    the part file's writing and its rename leaves neither the part nor a row."""
    import pyarrow.parquet as pq

    from pupu3.sweep import results_dir, write_row

    real_write = pq.write_table

    def written_then_interrupted(table, where, **options):
        real_write(table, where, **options)
        raise KeyboardInterrupt

    monkeypatch.setattr(pq, "write_table", written_then_interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_row(tmp_path / "out", _tricky_result())
    assert list(results_dir(tmp_path / "out").iterdir()) == []
