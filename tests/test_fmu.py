"""The inverse-dynamics FMU: valid, equal to pupu3 dynamics, self-contained, robust."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pupu3.fmi import Slave, run_inverse_dynamics_fmu
from pupu3_model import MOTION_INPUTS, OUTPUT_COLUMNS, RobotParameters, Trajectory, example, inverse_dynamics
from pupu3_model.parameters import LIMIT_FIELDS, SCALAR_FIELDS

MODEL = "PUPU3InverseDynamics"


@pytest.fixture(scope="session")
def fmu(fmu_dir):
    return fmu_dir / f"{MODEL}.fmu"


def _model_description(fmu):
    with zipfile.ZipFile(fmu) as archive:
        return ET.fromstring(archive.read("modelDescription.xml")), archive.namelist()


def test_fmpy_validate_reports_no_problem(fmu_dir):
    from fmpy.validation import validate_fmu

    fmus = sorted(fmu_dir.glob("*.fmu"))
    assert fmus
    for path in fmus:
        assert validate_fmu(str(path)) == [], path.name


def test_model_description_is_complete(fmu):
    root, names = _model_description(fmu)
    assert root.get("author") and root.get("version") and root.get("license")
    assert "pupu3" in root.get("generationTool")
    units = {u.get("name") for u in root.find("UnitDefinitions")}
    variables = root.find("ModelVariables").findall("ScalarVariable")
    by_name = {v.get("name"): v for v in variables}
    assert set(by_name) == set(SCALAR_FIELDS) | set(LIMIT_FIELDS) | set(MOTION_INPUTS) | set(OUTPUT_COLUMNS)
    for variable in variables:
        assert variable.get("description"), variable.get("name")
        assert variable.find("Real").get("unit") in units, variable.get("name")
    assert by_name["f10_A"].find("Real").get("unit") == "N"
    assert by_name["az"].find("Real").get("unit") == "m/s2"
    assert by_name["theta"].find("Real").get("unit") == "rad"
    assert float(by_name["theta"].find("Real").get("start")) == RobotParameters().theta  # full precision
    for name in SCALAR_FIELDS:
        assert by_name[name].get("causality") == "parameter" and by_name[name].get("variability") == "fixed"
    index = {v.get("name"): str(i + 1) for i, v in enumerate(variables)}
    outputs = {u.get("index"): u.get("dependencies").split() for u in root.find("ModelStructure/Outputs")}
    assert set(outputs) == {index[n] for n in OUTPUT_COLUMNS}
    assert sorted(outputs[index["lambda_A"]]) == sorted(index[n] for n in ("x", "y", "z"))
    assert sorted(outputs[index["f32_B"]]) == sorted(index[n] for n in MOTION_INPUTS)
    initial = {u.get("index") for u in root.find("ModelStructure/InitialUnknowns")}
    assert initial == set(outputs)
    experiment = root.find("DefaultExperiment")
    assert float(experiment.get("startTime")) == 0.0 and float(experiment.get("stopTime")) == 3.0
    assert "documentation/index.html" in names
    assert "resources/pupu3_model/dynamics.py" in names
    assert not [n for n in names if "__pycache__" in n]


def test_documentation_states_requirements(fmu):
    with zipfile.ZipFile(fmu) as archive:
        text = archive.read("documentation/index.html").decode()
    for word in ("numpy", "libpython", "LD_PRELOAD", "f54_C", "CPython"):
        assert word in text


@pytest.mark.parametrize("name", ["vertical", "horizontal"])
def test_fmu_equals_pupu3_dynamics(fmu, paper, name):
    motion = example(name, paper)
    through_fmu = run_inverse_dynamics_fmu(fmu, motion)
    direct = inverse_dynamics(paper, motion)
    for column in OUTPUT_COLUMNS:
        np.testing.assert_allclose(through_fmu[column], getattr(direct, column), rtol=0, atol=1e-12, err_msg=column)


def test_outputs_follow_inputs_without_lag_in_initialization(fmu, paper):
    """Direct feedthrough: the outputs read in initialization mode belong to the inputs just set."""
    motion = example("horizontal", paper, dt=0.5)
    expected = inverse_dynamics(paper, motion)
    with Slave(fmu, "feedthrough") as slave:
        slave.fmu.setupExperiment(startTime=0.0)
        slave.fmu.enterInitializationMode()
        for k in (3, 1):
            slave.set(dict(zip(MOTION_INPUTS, motion.samples()[k], strict=True)))
            assert slave.get(["f10_A"])["f10_A"] == pytest.approx(expected.f10_A[k], abs=1e-12)
        slave.fmu.exitInitializationMode()


def test_two_instances_keep_their_parameters_and_reset_restores_defaults(fmu, paper):
    motion = example("vertical", paper, dt=0.1)
    heavy = paper.replace(mp=7.5, l2=0.32)
    a = Slave(fmu, "a")
    b = Slave(fmu, "b", {"mp": 7.5, "l2": 0.32}, unzipped=a.folder)
    try:
        for slave in (a, b):
            slave.initialize(0.0, dict(zip(MOTION_INPUTS, motion.samples()[0], strict=True)))
        refs_in, refs_out = a.refs(MOTION_INPUTS), a.refs(["f10_A", "f54_B"])
        for k, row in enumerate(motion.samples()):
            for slave in (a, b):
                slave.set_refs(refs_in, row.tolist())
            got_a, got_b = a.get_refs(refs_out), b.get_refs(refs_out)
            assert got_a[0] == pytest.approx(inverse_dynamics(paper, motion).f10_A[k], abs=1e-12)
            assert got_b[0] == pytest.approx(inverse_dynamics(heavy, motion).f10_A[k], abs=1e-12)
            for slave in (a, b):
                slave.step(float(motion.time[k]), 0.1)
        b.reset()  # back to the instantiated state: the defaults, not b's parameters
        b.fmu.setupExperiment(startTime=0.0)
        b.fmu.enterInitializationMode()
        b.set(dict(zip(MOTION_INPUTS, motion.samples()[5], strict=True)))
        b.fmu.exitInitializationMode()
        assert b.get(["mp"])["mp"] == paper.mp
        assert b.get(["f10_A"])["f10_A"] == pytest.approx(inverse_dynamics(paper, motion).f10_A[5], abs=1e-12)
    finally:
        b.close()
        a.close()



_BARE_SCRIPT = textwrap.dedent("""
    import json, sys
    import numpy as np
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    path, inputs = sys.argv[1], np.array(json.loads(sys.argv[2]))
    md = read_model_description(path)
    refs = {v.name: v.valueReference for v in md.modelVariables}
    names_in = ["x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az"]
    names_out = [v.name for v in md.modelVariables if v.causality == "output"]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bare")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    rows = []
    for k, row in enumerate(inputs):
        fmu.setReal([refs[n] for n in names_in], list(row))
        rows.append(dict(zip(names_out, fmu.getReal([refs[n] for n in names_out]))))
        fmu.doStep(currentCommunicationPoint=0.1 * k, communicationStepSize=0.1)
    fmu.terminate()
    fmu.fmi2FreeInstance(fmu.component)
    fmu.dll.finalizePythonInterpreter()  # pythonfmu's state, released before exit (see pupu3.fmi)
    fmu.freeLibrary()
    print(json.dumps(rows))
""")


@pytest.mark.network
def test_fmu_runs_where_only_fmpy_and_numpy_are_installed(fmu, tmp_path, paper):
    venv = tmp_path / "bare"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    subprocess.run([str(python), "-m", "pip", "install", "-q", "fmpy", "numpy"], check=True,
                   capture_output=True)
    listed = subprocess.run([str(python), "-m", "pip", "list"], capture_output=True, text=True, check=True).stdout
    assert "pupu3" not in listed and "pythonfmu" not in listed.lower() and "scipy" not in listed.lower()
    motion = example("horizontal", paper, dt=0.1)
    script = tmp_path / "bare_run.py"
    script.write_text(_BARE_SCRIPT)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    done = subprocess.run([str(python), str(script), str(fmu), json.dumps(motion.samples().tolist())],
                          capture_output=True, text=True, check=True, cwd=tmp_path, env=env)
    rows = json.loads(done.stdout.strip().splitlines()[-1])
    expected = inverse_dynamics(paper, motion)
    for column in OUTPUT_COLUMNS:
        np.testing.assert_allclose([r[column] for r in rows], getattr(expected, column), rtol=0, atol=1e-12)


def test_fmu_runs_in_libcosim(fmu, tmp_path, paper):
    """A second importer on another FMI library (OSP's libcosim via libcosimpy), same outputs."""
    params = paper.replace(mp=5.0)
    motion = example("horizontal", params, dt=0.1)
    done = subprocess.run([sys.executable, str(Path(__file__).resolve().parent / "libcosim_run.py"), str(fmu),
                           json.dumps({"mp": 5.0}), json.dumps(list(MOTION_INPUTS)), json.dumps(list(OUTPUT_COLUMNS)),
                           json.dumps(motion.samples().tolist())], capture_output=True, text=True, check=True,
                          cwd=tmp_path)
    rows = json.loads(done.stdout.strip().splitlines()[-1])
    expected = inverse_dynamics(params, motion)
    for m, column in enumerate(OUTPUT_COLUMNS):
        np.testing.assert_allclose([r[m] for r in rows], getattr(expected, column), rtol=0, atol=1e-12)


def test_build_command_writes_the_fmus(tmp_path):
    from pupu3.cli import main

    assert main(["build-fmu", "--out", str(tmp_path / "out")]) == 0
    assert (tmp_path / "out" / f"{MODEL}.fmu").exists()
    assert not list((tmp_path / "out").glob(".*part"))


def test_build_script_writes_the_fmus(tmp_path):
    root = Path(__file__).resolve().parents[1]
    done = subprocess.run([sys.executable, str(root / "build_fmu.py"), "--out", str(tmp_path / "fmus")],
                          capture_output=True, text=True, cwd=tmp_path, check=False)
    assert done.returncode == 0, done.stderr
    assert {p.name for p in (tmp_path / "fmus").iterdir()} == {f"{MODEL}.fmu", "LeadScrewDrive.fmu",
                                                              "PUPU3Mechanics.fmu"}


def test_stationary_input_in_a_trajectory_object(fmu, paper):
    """A one-sample run (no step) works and equals the library."""
    still = Trajectory(np.zeros(1), np.array([[0.01, 0.0, 0.3]]), np.zeros((1, 3)), np.zeros((1, 3)))
    out = run_inverse_dynamics_fmu(fmu, still)
    assert out["f21_C"][0] == pytest.approx(inverse_dynamics(paper, still).f21_C[0], abs=1e-12)


def _nut_inputs(forces, k):
    names = [f"{family}_{leg}" for family in ("lambda", "lambda_dot", "lambda_ddot") for leg in "ABC"]
    values = [*forces.lambda_[k], *forces.lambda_dot[k], *forces.lambda_ddot[k]]
    return dict(zip(names, values, strict=True))


def test_mechanics_fmu_equals_the_library(fmu_dir, paper):
    """Fed the nut motion of the horizontal example, PUPU3Mechanics gives back the platform's
    motion, the recursion's forces and the library's M and h."""
    from pupu3_model.mechanics import actuator_dynamics

    motion = example("horizontal", paper, dt=0.1)
    forces = inverse_dynamics(paper, motion)
    expected = actuator_dynamics(paper, motion.time, forces.lambda_, forces.lambda_dot, forces.lambda_ddot)
    masses = [f"mass_{row}{col}" for row in "ABC" for col in "ABC"]
    with Slave(fmu_dir / "PUPU3Mechanics.fmu", "mechanics") as slave:
        slave.initialize(0.0, _nut_inputs(forces, 0))
        for k in range(len(motion)):
            slave.set(_nut_inputs(forces, k))
            got = slave.get([*MOTION_INPUTS, "f10_A", "f10_B", "f10_C", "f32_C", *masses, "bias_B"])
            np.testing.assert_allclose([got[n] for n in MOTION_INPUTS], motion.samples()[k], rtol=0, atol=1e-8)
            np.testing.assert_allclose([got["f10_A"], got["f10_B"], got["f10_C"]], forces.f10[k], rtol=0, atol=1e-9)
            assert got["f32_C"] == pytest.approx(forces.f32_C[k], abs=1e-9)
            np.testing.assert_allclose([got[n] for n in masses], expected.mass_matrix[k].ravel(), rtol=0, atol=1e-9)
            assert got["bias_B"] == pytest.approx(expected.bias[k, 1], abs=1e-9)
            slave.step(float(motion.time[k]), 0.1)
