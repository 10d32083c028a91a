"""What the FMUs carry and run: only what they need, their own bundled copy, a clean exit.

A Python process that has imported ``pupu3_model`` keeps that copy for every FMU it loads
(one module per name per process), so these tests load the FMUs in child processes where
neither the checkout, the installed pupu3 nor ``fmu_src`` can be imported.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

from motor_models import DEFAULT_MOTOR, DEFAULT_SCREW, Gear, load_motor, load_screw
from motor_models.quantities import drive_parameters
from pupu3_model import MOTION_INPUTS, RobotParameters, Trajectory, inverse_dynamics

ROOT = Path(__file__).resolve().parents[1]

# Loads one FMU with fmpy alone, initializes it with the given inputs and prints the outputs.
_CHILD = textwrap.dedent("""
    import importlib.util, json, sys
    root = sys.argv[1]
    sys.meta_path[:] = [f for f in sys.meta_path if "__editable__" not in getattr(f, "__module__", "")]
    sys.path[:] = [p for p in sys.path if not (p == root or p.startswith(root + "/") and not p.startswith(sys.prefix))]
    importable = [name for name in ("pupu3", "pupu3_model", "motor_models", "fmu_src")
                  if importlib.util.find_spec(name) is not None]
    assert not importable, f"importable before loading the FMU: {importable}"
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    path, inputs, outputs = sys.argv[2], json.loads(sys.argv[3]), json.loads(sys.argv[4])
    md = read_model_description(path)
    refs = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="child")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    if inputs:
        fmu.setReal([refs[n] for n in inputs], list(inputs.values()))
    fmu.exitInitializationMode()
    values = dict(zip(outputs, fmu.getReal([refs[n] for n in outputs])))
    fmu.terminate()
    fmu.fmi2FreeInstance(fmu.component)
    fmu.dll.finalizePythonInterpreter()  # pythonfmu's state, released before exit (pupu3.fmi explains)
    fmu.freeLibrary()
    print(json.dumps({"values": values, "modules": sorted(m for m in sys.modules
                                                          if m.split(".")[0] in ("pupu3_model", "motor_models"))}))
""")

# Appended to a bundled package: every output of its model moves by +1000, so a run of the
# changed FMU tells which copy of the package it ran.
_MARKERS = {
    "pupu3_model": textwrap.dedent("""
        _bundled_evaluate = InverseDynamicsModel.evaluate_tuple
        def _marked_evaluate(self, *args, **kwargs):
            return tuple(value + 1000.0 for value in _bundled_evaluate(self, *args, **kwargs))
        InverseDynamicsModel.evaluate_tuple = _marked_evaluate
    """),
    "motor_models": textwrap.dedent("""
        _bundled_outputs = Drive.outputs
        def _marked_outputs(self, *args, **kwargs):
            return tuple(value + 1000.0 for value in _bundled_outputs(self, *args, **kwargs))
        Drive.outputs = _marked_outputs
    """),
}


def _run_child(tmp_path: Path, fmu: Path, inputs: dict, outputs: list[str]) -> dict:
    script = tmp_path / "child.py"
    script.write_text(_CHILD)
    done = subprocess.run([sys.executable, "-I", str(script), str(ROOT), str(fmu), json.dumps(inputs),
                           json.dumps(outputs)], capture_output=True, text=True, cwd=tmp_path, timeout=120, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def _with_marker(fmu: Path, package: str, out: Path) -> Path:
    """A copy of ``fmu`` whose bundled ``package`` carries the +1000 marker."""
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as target:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename == f"resources/{package}/__init__.py":
                data += _MARKERS[package].encode()
            target.writestr(item, data)
    return out


def _resources(fmu: Path) -> set[str]:
    with zipfile.ZipFile(fmu) as archive:
        return {name.split("/")[1] for name in archive.namelist() if name.startswith("resources/") and name[10:]}


def test_each_fmu_carries_only_what_it_needs(fmu_dir):
    assert _resources(fmu_dir / "PUPU3InverseDynamics.fmu") == {
        "pythonfmu", "pupu3_model", "pupu3_slave.py", "pupu3_inverse_dynamics_fmu.py", "slavemodule.txt",
        "pupu3_guid.txt"}
    assert _resources(fmu_dir / "PUPU3Mechanics.fmu") == {
        "pythonfmu", "pupu3_model", "pupu3_slave.py", "pupu3_mechanics_fmu.py", "slavemodule.txt", "pupu3_guid.txt"}
    assert _resources(fmu_dir / "LeadScrewDrive.fmu") == {
        "pythonfmu", "pupu3_model", "motor_models", "pupu3_slave.py", "pupu3_lead_screw_drive_fmu.py",
        "slavemodule.txt", "pupu3_guid.txt"}
    with zipfile.ZipFile(fmu_dir / "LeadScrewDrive.fmu") as archive:
        assert "resources/motor_models/data/motors.toml" in archive.namelist()  # the catalog it loads


def _inverse_dynamics_case():
    pose = [0.02, -0.01, 0.35]
    inputs = dict(zip(MOTION_INPUTS, [*pose, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], strict=True))
    still = Trajectory([0.0], [pose], [[0.0] * 3], [[0.0] * 3])
    expected = {"f10_A": float(inverse_dynamics(RobotParameters(), still).f10_A[0]), "lambda_C":
                float(inverse_dynamics(RobotParameters(), still).lambda_C[0])}
    return "PUPU3InverseDynamics", "pupu3_model", inputs, expected


def _drive_case():
    parameters = drive_parameters(load_motor(DEFAULT_MOTOR), load_screw(DEFAULT_SCREW), Gear(), 0.05)
    return "LeadScrewDrive", "motor_models", parameters, {"lambda": 0.05, "current": 0.0}


@pytest.mark.parametrize("case", [_inverse_dynamics_case, _drive_case], ids=["inverse_dynamics", "drive"])
def test_a_loaded_fmu_runs_its_bundled_copy(fmu_dir, tmp_path, case):
    """With the checkout out of reach, the FMU runs the package it carries: the unchanged FMU
    gives the library's values, the FMU whose bundled copy was changed shows the change."""
    model, package, inputs, expected = case()
    plain = _run_child(tmp_path, fmu_dir / f"{model}.fmu", inputs, list(expected))
    for name, value in expected.items():
        assert plain["values"][name] == pytest.approx(value, abs=1e-12), name
    assert package in plain["modules"]
    marked = _run_child(tmp_path, _with_marker(fmu_dir / f"{model}.fmu", package, tmp_path / f"{model}.fmu"),
                        inputs, list(expected))
    for name, value in expected.items():
        assert marked["values"][name] == pytest.approx(value + 1000.0, abs=1e-9), name


def test_building_leaves_no_trace_of_the_checkout_in_the_process(tmp_path):
    """pythonfmu's builder puts the slave's folder on sys.path and keeps the slave module; the
    project's builder takes both back, so an FMU loaded afterwards imports its own slave."""
    from fmu_src.builder import HERE, build_all

    before = list(sys.path)
    build_all(tmp_path)
    assert sys.path == before and str(HERE) not in sys.path
    for name in ("pupu3_inverse_dynamics_fmu", "pupu3_lead_screw_drive_fmu", "pupu3_slave"):  # an FMU's own
        module = sys.modules.get(name)
        assert module is None or Path(module.__file__).parent != HERE, name


_EXIT = textwrap.dedent("""
    import sys
    from pupu3.fmi import Slave, release_pythonfmu_state
    from motor_models import DEFAULT_MOTOR, DEFAULT_SCREW, Gear, load_motor, load_screw
    from motor_models.quantities import drive_parameters
    folder, release = sys.argv[1], sys.argv[2] == "release"
    if not release:  # the unpatched teardown, to show what the release prevents
        import pupu3.fmi
        pupu3.fmi.release_pythonfmu_state = lambda library: None
    parameters = drive_parameters(load_motor(DEFAULT_MOTOR), load_screw(DEFAULT_SCREW), Gear(), 0.0)
    for k in range(2):
        with Slave(f"{folder}/PUPU3InverseDynamics.fmu", f"dynamics{k}") as dynamics, \\
                Slave(f"{folder}/LeadScrewDrive.fmu", f"drive{k}", parameters) as drive:
            dynamics.initialize(0.0, {"z": 0.35})
            drive.initialize(0.0)
            for j in range(5):
                drive.set({"u": 1.0, "f_load": 20.0})
                drive.step(j * 1e-3, 1e-3)
                dynamics.step(j * 1e-3, 1e-3)
    print("done")
""")


@pytest.mark.slow
def test_the_process_exits_without_touching_freed_memory(fmu_dir, tmp_path):
    """The mechanism behind the aborts at exit, and its fix, under valgrind: without the
    release, pythonfmu's exit-time destructor reads a freed block in finalizePythonInterpreter;
    with pupu3.fmi's release after each freed instance, nothing of pythonfmu's is reported."""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed (Debian package valgrind)")
    script = tmp_path / "exit.py"
    script.write_text(_EXIT)
    reports = {}
    for mode in ("plain", "release"):
        done = subprocess.run([valgrind, "--error-exitcode=0", sys.executable, str(script), str(fmu_dir), mode],
                              capture_output=True, text=True, cwd=tmp_path, timeout=600, check=False)
        assert done.returncode == 0 and "done" in done.stdout, done.stderr[-3000:]
        reports[mode] = done.stderr
    assert "finalizePythonInterpreter" in reports["plain"] and "free'd" in reports["plain"]
    assert "finalizePythonInterpreter" not in reports["release"]
