"""The native FMUs (issue #12): C generated from the Python model, FMI 2.0 and 3.0.

They must be conformant (fmpy's validation and the FMI schemas), describe exactly the
variables of the Python FMUs, and give the Python model's numbers to 1e-11 on random robots and
motions through fmpy, libcosim and a C host the tests compile, in a process with no Python;
the win64 DLL runs the same host under wine.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import random_reachable_move

from motor_models import OUTPUTS as DRIVE_OUTPUTS
from motor_models import Catalog, CurrentLoop, Drive, Gear, load_amplifier, load_motor, load_screw
from motor_models.catalog import motor_ids, screw_ids
from motor_models.quantities import COUPLING_OUTPUTS, DEFAULT_COUPLING_STEP, DRIVE_INPUTS, drive_parameters
from pupu3_model import (
    MOTION_INPUTS,
    OUTPUT_COLUMNS,
    InverseDynamicsModel,
    Pupu3Error,
    RobotParameters,
    example,
    inverse_dynamics,
)
from pupu3_model.mechanics import MECHANICS_INPUTS, MECHANICS_OUTPUTS, ActuatorSpaceModel, coupled_nut_forces

HERE = Path(__file__).resolve().parent
MODEL = "PUPU3InverseDynamics"
NATIVE_MODELS = ("PUPU3InverseDynamics", "PUPU3Mechanics", "LeadScrewDrive")
HEADERS = Path(__import__("fmpy").__file__).resolve().parent / "c-code"


def _native(native_fmu_dir, version: int = 2, model: str = MODEL) -> Path:
    return native_fmu_dir / f"fmi{version}" / f"{model}.fmu"


def random_scalar_robot(rng: np.random.Generator) -> RobotParameters:
    """The paper's robot with each scalar parameter within +-15 % (the FMUs' parameters: their
    inertias are the documented defaults)."""
    base = RobotParameters()
    while True:
        changes = {name: getattr(base, name) * rng.uniform(0.85, 1.15)
                   for name in ("r", "l0", "l2", "h", "theta", "nu", "g", "m1", "m2", "m3", "m4", "mp")}
        try:
            return base.replace(**changes)
        except Pupu3Error:
            continue


def random_motion(rng: np.random.Generator, params: RobotParameters, count: int) -> np.ndarray:
    """Platform positions around the central pose (some out of reach), random velocities and
    accelerations: rows of the nine motion inputs."""
    position = np.array([0.0, 0.0, params.h]) + rng.uniform([-0.08, -0.08, -0.25], [0.08, 0.08, 0.1], (count, 3))
    return np.hstack([position, rng.normal(0.0, 0.3, (count, 3)), rng.normal(0.0, 5.0, (count, 3))])


def python_outputs(params: RobotParameters, rows: np.ndarray) -> list[np.ndarray | None]:
    """The Python model's outputs per row, None where it refuses the row."""
    model = InverseDynamicsModel(params)
    out = []
    for row in rows:
        try:
            out.append(np.array(model.evaluate_tuple(row[0:3], row[3:6], row[6:9])))
        except Pupu3Error:
            out.append(None)
    return out


def python_mechanics(params: RobotParameters, rows: np.ndarray) -> list[np.ndarray | None]:
    """What the Python mechanics FMU gives per row of nut motions and coupling inputs (it
    continues from the last pose found), None where it refuses the row."""
    model, pose, out = ActuatorSpaceModel(params), None, []
    for row in rows:
        lam, lam_dot, lam_ddot = row[0:3], row[3:6], row[6:9]
        free, per_newton, carried = row[9:12], row[12:15], row[15:18]
        try:
            position, velocity, acceleration = model.platform_motion(lam, lam_dot, lam_ddot, pose, check=pose is None)
            forces = model.inverse.evaluate_tuple(position, velocity, acceleration)[9:24]
            state = model.state(lam, lam_dot, guess=position, check=False)
        except Pupu3Error:
            out.append(None)
            continue
        pose = position
        mass = [v for r in state.mass_matrix for v in r]
        loads = coupled_nut_forces(mass, state.bias, carried, free, per_newton)
        out.append(np.array([*position, *velocity, *acceleration, *forces, *mass, *state.bias, *loads]))
    return out


def nut_motion(rng: np.random.Generator, params: RobotParameters, dt: float = 0.02) -> np.ndarray:
    """Rows of nut motions along a random reachable move, with a few nut positions no pose can
    take among them, and random coupling inputs (the drives' free accelerations, their
    derivatives by force, the masses they carry)."""
    forces = inverse_dynamics(params, random_reachable_move(rng, params, dt))
    n = len(forces.lambda_)
    coupling = np.hstack([rng.normal(0.0, 2.0, (n, 3)), -rng.uniform(0.0, 0.2, (n, 3)), rng.uniform(0.0, 5.0, (n, 3))])
    rows = np.hstack([forces.lambda_, forces.lambda_dot, forces.lambda_ddot, coupling])
    for k in rng.choice(np.arange(2, len(rows) - 1), size=3, replace=False):
        rows[k, 0] += 0.5  # leg A's nut half a metre away
    return rows


def random_drive(rng: np.random.Generator):
    """A catalog motor and screw (ball or trapezoidal) with a random gear, some motors without
    their thermal figures; half of them current-controlled by a catalog amplifier's loop, some
    with a current limit (motor, screw, gear, current loop or None)."""
    motor = load_motor(str(rng.choice(motor_ids())))
    if rng.uniform() < 0.25:
        motor = motor.replace(r_th_winding_housing=None, r_th_housing_ambient=None, tau_winding=None, tau_housing=None)
    gear = Gear(ratio=float(rng.choice([1.0, 3.5, 12.0])), efficiency=float(rng.uniform(0.7, 1.0)),
                inertia=float(rng.uniform(0.0, 1e-6)))
    loop = None
    if rng.uniform() < 0.5:
        amplifier = load_amplifier(str(rng.choice(Catalog().amplifier_ids())))
        limit = float(rng.choice([0.0, rng.uniform(0.5, 5.0)])) or None  # a small one reaches its I2t limit
        loop = CurrentLoop.of(amplifier, motor, current_limit=limit)
        loop = CurrentLoop(**{**loop.__dict__, "peak_duration": float(rng.choice([loop.peak_duration, 0.01]))})
    return motor, load_screw(str(rng.choice(screw_ids()))), gear, loop


def _drive(case) -> Drive:
    return Drive(*case[:3], current_loop=case[3])


def drive_rows(rng: np.random.Generator, case, count: int = 400) -> np.ndarray:
    """Inputs (u, f_load, load_mass, current_ref) held over random stretches, and a step size per
    row from 0.1 to 10 ms: rows of five (set points up to twice the peak current: into the limit)."""
    motor, screw, _, loop = case
    rating = min(screw.static_load or 1e4, 1e4)
    peak = loop.peak_current if loop is not None else motor.supply_voltage / motor.resistance
    rows = []
    while len(rows) < count:
        held = [float(rng.uniform(-1.0, 1.0) * motor.supply_voltage), float(rng.uniform(-0.05, 0.05) * rating),
                float(rng.choice([0.0, rng.uniform(0.0, 5.0)])), float(rng.uniform(-2.0, 2.0) * peak)]
        for _ in range(int(rng.integers(1, 40))):
            rows.append([*held, float(rng.choice([1e-4, 5e-4, 1e-3, 2e-3, 1e-2]))])
    return np.array(rows[:count])


def python_drive(case, rows: np.ndarray) -> list[np.ndarray | None]:
    """``motor_models.Drive`` fed as the FMU is: the outputs before each step (the interface
    Jacobian for the default coupling_step last), then the step."""
    drive, out = _drive(case), []
    for u, f_load, load_mass, current_ref, h in rows:
        out.append(np.array([*drive.outputs(u, f_load + load_mass * drive.nut_acceleration),
                             *drive.coupling_prediction(u, f_load, load_mass, DEFAULT_COUPLING_STEP, current_ref)]))
        try:
            drive.step(u, f_load, h, load_mass, current_ref)
        except Pupu3Error:
            pass
    return out


MODELS = {
    "PUPU3InverseDynamics": (MOTION_INPUTS, OUTPUT_COLUMNS, random_scalar_robot, lambda case: case.scalars(),
                             python_outputs, lambda rng, case: random_motion(rng, case, 150)),
    "PUPU3Mechanics": (MECHANICS_INPUTS, MECHANICS_OUTPUTS, random_scalar_robot, lambda case: case.scalars(),
                       python_mechanics, nut_motion),
    "LeadScrewDrive": (DRIVE_INPUTS, (*DRIVE_OUTPUTS, *COUPLING_OUTPUTS), random_drive,
                       lambda case: drive_parameters(*case[:3], 0.0, current_loop=case[3]), python_drive, drive_rows),
}
"""Native model -> (its inputs, its outputs, a random case, the case's FMU parameters, the Python
model's outputs for rows of the case, random rows). A row is the inputs, and for the drive the
step size after them."""


def assert_equal_outputs(got, expected) -> None:
    for k, (a, b) in enumerate(zip(got, expected, strict=True)):
        assert (a is None) == (b is None), f"row {k}: FMU {'refused' if a is None else 'accepted'}, Python not"
        if b is not None:
            # rounding only: the drive's state carries it over hundreds of steps, each of many sub-steps
            np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-11, err_msg=f"row {k}")


def _description(path: Path) -> ET.Element:
    with zipfile.ZipFile(path) as archive:
        return ET.fromstring(archive.read("modelDescription.xml"))


@pytest.mark.parametrize("model", NATIVE_MODELS)
@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_validates_the_native_fmus_and_their_schema(native_fmu_dir, version, model):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    path = _native(native_fmu_dir, version, model)
    assert validate_fmu(str(path)) == []
    read_model_description(str(path), validate=True)  # the FMI XML schema fmpy ships; raises on an error
    with zipfile.ZipFile(path) as archive:
        names = set(archive.namelist())
    binaries = {2: ("linux64", "win64"), 3: ("x86_64-linux", "x86_64-windows")}[version]
    assert {f"binaries/{binaries[0]}/{model}.so", f"binaries/{binaries[1]}/{model}.dll"} <= names
    assert f"sources/{model}_model.c" in names and "documentation/index.html" in names
    assert not any(n.startswith("resources/") for n in names)  # nothing of Python inside
    if version == 3:
        assert "sources/buildDescription.xml" in names


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_the_native_fmu_describes_the_python_fmus_variables(native_fmu_dir, fmu_dir, model):
    native, python = _description(_native(native_fmu_dir, 2, model)), _description(fmu_dir / f"{model}.fmu")

    def variables(root):
        return [(v.get("name"), v.get("valueReference"), v.get("causality"), v.get("variability"), v.get("initial"),
                 v.get("description"), dict(v.find("Real").attrib)) for v in root.find("ModelVariables")]

    def structure(root):
        return [(kind.tag, [dict(u.attrib) for u in kind]) for kind in root.find("ModelStructure")]

    assert variables(native) == variables(python)
    assert structure(native) == structure(python)
    assert ET.tostring(native.find("UnitDefinitions")) == ET.tostring(python.find("UnitDefinitions"))
    cosim = native.find("CoSimulation")
    assert cosim.get("needsExecutionTool") == "false" and cosim.get("modelIdentifier") == model
    assert {f.get("name") for f in cosim.find("SourceFiles")} == {"pupu3_native_fmi2.c", f"{model}_model.c",
                                                                    f"{model}_derivatives.c"}
    fmi3 = _description(_native(native_fmu_dir, 3, model))
    names3 = {v.get("name"): v for v in fmi3.find("ModelVariables")}
    for name, vr, causality, variability, _, _, real in variables(python):
        v = names3[name]
        assert (v.tag, v.get("valueReference"), v.get("causality"), v.get("variability")) == (
            "Float64", vr, causality, variability)
        assert v.get("start") == real.get("start") and v.get("unit") == real.get("unit")
    assert names3["time"].get("causality") == "independent"


def _run_fmpy(path: Path, version: int, parameters: dict[str, float], rows: np.ndarray, model: str = MODEL):
    """Each row: set the inputs, read the outputs (None when refused), step (the row's step size
    for the drive, else 1 ms; a discarded step stays at its time)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(path))
    refs = {v.name: v.valueReference for v in md.modelVariables}
    cls = FMU2Slave if version == 2 else FMU3Slave
    fmu = cls(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=model, instanceName="native")
    fmu.instantiate()
    set_values, get_values = (fmu.setReal, fmu.getReal) if version == 2 else (fmu.setFloat64, fmu.getFloat64)
    if version == 2:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    else:
        fmu.enterInitializationMode(startTime=0.0)
    set_values([refs[n] for n in parameters], list(parameters.values()))
    fmu.exitInitializationMode()
    inputs, outputs = MODELS[model][:2]
    ins, outs = [refs[n] for n in inputs], [refs[n] for n in outputs]
    got, time = [], 0.0
    for row in rows:
        set_values(ins, list(row[:len(ins)]))
        try:
            got.append(np.array(get_values(outs)))
        except Exception as error:  # fmpy raises on a non-OK status
            assert "discard" in str(error)
            got.append(None)
        h = float(row[len(ins)]) if len(row) > len(ins) else 1e-3
        try:
            fmu.doStep(currentCommunicationPoint=time, communicationStepSize=h)
            time += h
        except Exception as error:  # a discarded step stays at its time
            assert "discard" in str(error)
            assert got[-1] is None or model == "LeadScrewDrive"  # a feedthrough model discards where a read does
    fmu.terminate()
    fmu.freeInstance()
    return got


@pytest.mark.parametrize("model", NATIVE_MODELS)
@pytest.mark.parametrize("version", [2, 3])
def test_native_outputs_equal_the_python_model_on_random_cases(native_fmu_dir, version, model):
    """Random robots and motions (some out of reach), random drives under random held inputs
    and step sizes from 0.1 to 10 ms: the Python model's numbers to 1e-11, refused alike."""
    rng = np.random.default_rng(12 + version)
    refused = accepted = 0
    _, _, random_case, parameters_of, reference, rows_of = MODELS[model]
    for _ in range(4):
        case = random_case(rng)
        rows = rows_of(rng, case)
        expected = reference(case, rows)
        assert_equal_outputs(_run_fmpy(_native(native_fmu_dir, version, model), version, parameters_of(case), rows,
                                       model), expected)
        refused += sum(e is None for e in expected)
        accepted += sum(e is not None for e in expected)
    assert accepted > 100 and (refused >= 10 or model == "LeadScrewDrive")  # both kinds of rows were exercised




def python_drive_after_each_step(case, rows: np.ndarray) -> list[np.ndarray]:
    """``motor_models.Drive`` as libcosim observes the FMU: the outputs after each step."""
    drive, out = _drive(case), []
    for u, f_load, load_mass, current_ref, h in rows:
        drive.step(u, f_load, h, load_mass, current_ref)
        out.append(np.array([*drive.outputs(u, f_load + load_mass * drive.nut_acceleration),
                             *drive.coupling_prediction(u, f_load, load_mass, DEFAULT_COUPLING_STEP, current_ref)]))
    return out


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_native_fmus_run_in_libcosim(native_fmu_dir, tmp_path, model):
    """A second importer on another FMI library (OSP's libcosim, FMI 2.0), a random case."""
    inputs, outputs, random_case, parameters_of, reference, _ = MODELS[model]
    case = random_case(np.random.default_rng(21))
    rows = _example_rows(model, case, "horizontal", 0.05)
    done = subprocess.run([sys.executable, str(HERE / "libcosim_run.py"), str(_native(native_fmu_dir, 2, model)),
                           json.dumps(parameters_of(case)), json.dumps(list(inputs)), json.dumps(list(outputs)),
                           json.dumps(rows[:, :len(inputs)].tolist())], capture_output=True, text=True, check=True,
                          cwd=tmp_path, timeout=120)
    got = [np.array(r) for r in json.loads(done.stdout.strip().splitlines()[-1])]
    # libcosim steps by differences of its time points, (k + 1) ms - k ms, which is 1 ms only to
    # rounding: the drive cuts such a step into as many sub-steps as 1 ms, so the numbers hold
    expected = python_drive_after_each_step(case, rows) if model == "LeadScrewDrive" else reference(case, rows)
    assert_equal_outputs(got, expected)


def _example_case(model: str, seed: int):
    return MODELS[model][2](np.random.default_rng(seed))


def _example_rows(model: str, case, name: str, dt: float) -> np.ndarray:
    """Rows of an example for ``model``: the platform's motion, the nuts', or for the drive a
    voltage sweep against a load, 1 ms apart."""
    if model == "LeadScrewDrive":
        t = np.arange(0.0, 1.0, dt)
        motor = case[0]
        return np.column_stack([0.5 * motor.supply_voltage * np.sin(2 * np.pi * t), 20.0 * np.cos(np.pi * t),
                                np.full_like(t, 1.5), 0.5 * np.sin(3 * np.pi * t), np.full_like(t, 1e-3)])
    motion = example(name, case, dt=dt)
    if model == "PUPU3InverseDynamics":
        return motion.samples()
    forces = inverse_dynamics(case, motion)
    n = len(forces.lambda_)  # and drives that say of each step a free acceleration, a slope and a mass
    coupling = np.hstack([np.full((n, 3), 0.5), np.full((n, 3), -0.05), np.full((n, 3), 2.5)])
    return np.hstack([forces.lambda_, forces.lambda_dot, forces.lambda_ddot, coupling])


def _host_script(path: Path, model: str, case, rows: np.ndarray) -> str:
    from fmpy import read_model_description

    refs = {v.name: v.valueReference for v in read_model_description(str(path)).modelVariables}
    inputs, outputs, _, parameters_of = MODELS[model][:4]
    parameters = parameters_of(case)
    parts = [str(len(parameters)), *(f"{refs[n]} {v!r}" for n, v in parameters.items()),
             str(len(inputs)), *(str(refs[n]) for n in inputs),
             str(len(outputs)), *(str(refs[n]) for n in outputs), str(len(rows))]
    time = 0.0
    for row in rows:
        h = float(row[len(inputs)]) if len(row) > len(inputs) else 1e-3
        parts.append(" ".join(map(repr, [time, h, *map(float, row[:len(inputs)])])))
        time += h
    return "\n".join(parts) + "\n"


def _check_host_output(text: str, model: str, case, rows: np.ndarray) -> list[str]:
    lines = text.splitlines()
    outs = [line.split() for line in lines if line.startswith("OUT ")]
    assert [int(o[1]) for o in outs] == [0] * len(rows)
    assert_equal_outputs([np.array([float(v) for v in o[2:]]) for o in outs], MODELS[model][4](case, rows))
    assert [line for line in lines if line.startswith(("PARAMS", "INIT"))] == ["PARAMS 0", "INIT 0"] * 2
    assert all(line == "STEP 0" for line in lines if line.startswith("STEP"))
    assert [line for line in lines if line.startswith("DERIV")] == ["DERIV 0 1"] * len(rows)  # derivatives, finite
    if model == "LeadScrewDrive":  # a NaN input is refused when set; the drive steps on with its old one
        assert "BAD 3 0 0 0 1" in lines
        assert any(line.startswith("LOG 3 logStatusError") and "not finite" in line for line in lines)
    else:  # GetReal and DoStep discard, fmi2Terminated reads true, the outputs stay finite
        assert "BAD 0 2 2 1 1" in lines
        assert any(line.startswith("LOG 2 logStatusDiscard") and "nan" in line for line in lines)  # logging off
    assert "RESET 0 3" in lines  # after fmi2Reset the instance is instantiated again: no GetReal yet
    again = next(line.split() for line in lines if line.startswith("AGAIN "))
    assert again[1:] == outs[0][1:]  # the same numbers as the first run
    return lines


def _compile_host(cc: str, out: Path) -> Path:
    flags = ["-std=c99", "-O1", "-Wall", f"-I{HEADERS}", "-o", str(out), str(HERE / "native_host" / "fmi2_host.c")]
    done = subprocess.run([cc, *flags, *([] if out.suffix == ".exe" else ["-ldl", "-lm"])], capture_output=True,
                          text=True, check=False)
    assert done.returncode == 0, done.stderr
    return out


def _extract_binary(path: Path, model: str, platform: str, suffix: str, folder: Path) -> Path:
    with zipfile.ZipFile(path) as archive:
        target = folder / f"{model}{suffix}"
        target.write_bytes(archive.read(f"binaries/{platform}/{model}{suffix}"))
    return target


def _run_host(native_fmu_dir, folder: Path, model: str, windows: bool, seed: int, example_name: str, dt: float,
              under: tuple[str, ...] = ()):
    """Compile the C host for linux64 or win64, run it on the FMU's binary of that platform (under
    wine for win64, ``under`` another program for linux64), check its output; returns (its lines,
    the binary)."""
    from fmpy import read_model_description

    path = _native(native_fmu_dir, 2, model)
    host = _compile_host("x86_64-w64-mingw32-gcc" if windows else "gcc",
                         folder / ("fmi2_host.exe" if windows else "fmi2_host"))
    case = _example_case(model, seed)
    rows = _example_rows(model, case, example_name, dt)
    (folder / "script.txt").write_text(_host_script(path, model, case, rows))
    binary = _extract_binary(path, model, *(("win64", ".dll") if windows else ("linux64", ".so")), folder)
    guid = read_model_description(str(path)).guid
    if windows:
        command = [_wine(), str(host), binary.name, guid, "script.txt"]
        env = dict(os.environ, WINEPREFIX=str(folder / "wine"), WINEDEBUG="-all", WINEDLLOVERRIDES="mscoree,mshtml=")
    else:
        command = [*under, str(host), str(binary), guid, "script.txt"]
        env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")}
    done = subprocess.run(command, capture_output=True, text=True, timeout=600, check=False, env=env, cwd=folder)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return _check_host_output(done.stdout.replace("\r\n", "\n"), model, case, rows), binary


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_a_c_host_without_python_gets_the_same_numbers_and_refusals(native_fmu_dir, tmp_path, model):
    lines, binary = _run_host(native_fmu_dir, tmp_path, model, False, 5, "horizontal", 0.05)
    assert "PYTHON 0" in lines  # no Python library mapped into the host process
    headers = subprocess.run(["objdump", "-p", str(binary)], capture_output=True, text=True, check=True).stdout
    needed = [line.split()[-1] for line in headers.splitlines() if line.strip().startswith("NEEDED")]
    assert needed and not any("python" in library for library in needed), needed  # libm, libc only


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="needs Debian's valgrind")
@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_the_c_host_runs_clean_under_valgrind(native_fmu_dir, tmp_path, model):
    """No invalid read or write, no uninitialised value, no leak in the whole FMI sequence, bad
    input and reset included."""
    _run_host(native_fmu_dir, tmp_path, model, False, 7, "horizontal", 0.1,
              under=("valgrind", "-q", "--error-exitcode=9", "--leak-check=full"))


def _wine() -> str | None:
    """Debian's wine64 (bookworm installs it as /usr/lib/wine/wine64, without a wrapper on PATH)."""
    found = shutil.which("wine64") or shutil.which("wine")
    return found or next((str(p) for p in (Path("/usr/lib/wine/wine64"),) if p.is_file()), None)


@pytest.mark.slow
@pytest.mark.skipif(_wine() is None or shutil.which("x86_64-w64-mingw32-gcc") is None,
                    reason="needs Debian's wine64 and mingw-w64 (apt-get install wine64 gcc-mingw-w64-x86-64)")
@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_the_win64_dll_runs_the_same_host_under_wine(native_fmu_dir, tmp_path, model):
    _run_host(native_fmu_dir, tmp_path, model, True, 6, "vertical", 0.1)


def test_build_fmu_native_writes_fmi_3(tmp_path):
    """The command's FMI 3.0 build (its FMI 2.0 one is the build script's, below: the same call)."""
    from pupu3.cli import main

    assert main(["build-fmu", "--native", "--fmi-version", "3", "--platforms", "linux64",
                 "--out", str(tmp_path / "three")]) == 0
    assert _description(tmp_path / "three" / f"{MODEL}.fmu").get("fmiVersion") == "3.0"
    assert not list(tmp_path.glob("*/.*part"))


def test_a_missing_compiler_is_named_in_one_line(tmp_path):
    bare = tmp_path / "bin"
    bare.mkdir()
    env = dict(os.environ, PATH=str(bare))
    done = subprocess.run([sys.executable, "-m", "pupu3", "build-fmu", "--native", "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, env=env, check=False, timeout=120)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "no C compiler for linux64" in done.stderr and "gcc" in done.stderr
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())


def test_the_build_script_builds_native_fmus(tmp_path):
    root = Path(__file__).resolve().parents[1]
    done = subprocess.run([sys.executable, str(root / "build_fmu.py"), "--native", "--platforms", "linux64",
                           "--out", str(tmp_path / "fmus")], capture_output=True, text=True, cwd=tmp_path, check=False,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    assert {p.name for p in (tmp_path / "fmus").iterdir()} == {f"{m}.fmu" for m in NATIVE_MODELS}
    assert all(_description(tmp_path / "fmus" / f"{m}.fmu").get("fmiVersion") == "2.0" for m in NATIVE_MODELS)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_the_sources_compile_without_a_warning_and_export_only_fmi(native_fmu_dir, tmp_path, model, version):
    """What a tool builds from the FMU's sources: C99 with every warning an error, exporting the
    FMI functions of its version and nothing else (the model's own symbols stay inside)."""
    with zipfile.ZipFile(_native(native_fmu_dir, version, model)) as archive:
        archive.extractall(tmp_path, [n for n in archive.namelist() if n.startswith("sources/")])
    sources = sorted(str(p) for p in (tmp_path / "sources").glob("*.c") if not p.name.endswith("_derivatives.c"))
    derivatives = tmp_path / "sources" / f"{model}_derivatives.c"
    binary = tmp_path / "model.so"
    flags = ["gcc", "-std=c99", "-fPIC", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror", "-Wno-unused-parameter",
             "-Wno-unused-function", f"-I{tmp_path / 'sources'}", f"-I{HEADERS}", "-DCASADI_SYMBOL_EXPORT="]
    # the derivatives without optimization, as the build compiles them (at -O2 the drive's take gcc some 40 s)
    for command in ([*flags, "-O0", "-c", "-o", str(tmp_path / "derivatives.o"), str(derivatives)],
                    [*flags, "-O2", "-shared", "-o", str(binary), *sources, str(tmp_path / "derivatives.o"), "-lm"]):
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        assert done.returncode == 0, done.stderr
    exported = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True, text=True,
                              check=True).stdout.split()
    functions = {name for name in exported if name.startswith("fmi")}
    assert functions and all(name.startswith(f"fmi{version}") for name in functions)
    assert not [name for name in exported if name.startswith(model)]  # the generated model is not exported
    header = (HEADERS / f"fmi{version}Functions.h").read_text()
    declared = set(re.findall(rf"FMI{version}_Export fmi{version}\w+TYPE\s+(fmi{version}\w+);", header))
    if version == 2:  # a co-simulation FMU 2.0 exports the common and co-simulation functions only
        declared -= {f"fmi2{name}" for name in ("EnterEventMode", "NewDiscreteStates", "EnterContinuousTimeMode",
                                                "CompletedIntegratorStep", "SetTime", "SetContinuousStates",
                                                "GetDerivatives", "GetEventIndicators", "GetContinuousStates",
                                                "GetNominalsOfContinuousStates")}
    assert len(declared) > 30 and declared <= functions, declared - functions


def test_cosim_falls_back_to_pythonfmu_when_the_compiler_fails(tmp_path):
    """A compiler on the PATH that cannot build (here: one that always fails): `pupu3 cosim` says so
    in one line and runs through the pythonfmu FMUs; asked for native FMUs, it stops with exit 2."""
    bare = tmp_path / "bin"
    bare.mkdir()
    (bare / "gcc").write_text("#!/bin/sh\necho 'fatal error: no headers here' >&2\nexit 1\n")
    (bare / "gcc").chmod(0o755)
    env = dict(os.environ, PATH=f"{bare}:{os.environ['PATH']}")
    command = [sys.executable, "-m", "pupu3", "cosim", "--example", "vertical", "--dt", "0.01"]
    done = subprocess.run([*command, "--out", str(tmp_path / "run")], capture_output=True, text=True, env=env,
                          check=False, timeout=300)
    assert done.returncode == 0, done.stderr
    warning = [line for line in done.stderr.splitlines() if line.startswith("pupu3: warning:")]
    assert len(warning) == 1 and "failed to compile" in warning[0] and "pythonfmu FMUs instead" in warning[0]
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["models"] == "pythonfmu FMUs"
    done = subprocess.run([*command, "--fmu", "native", "--out", str(tmp_path / "asked")], capture_output=True,
                          text=True, env=env, check=False, timeout=300)
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "failed to compile" in done.stderr
    assert not (tmp_path / "asked").exists()


@pytest.mark.parametrize("version", [2, 3])
def test_fmpys_own_master_runs_the_native_fmu(native_fmu_dir, version):
    """fmpy's simulate_fmu (its own call sequence for FMI 2.0 and 3.0) on the paper's horizontal
    example: the library's forces at every communication point. fmpy records after each step,
    before it sets the next inputs: the row of time t_k holds the outputs of the inputs of t_k-1."""
    from fmpy import simulate_fmu

    params = RobotParameters()
    motion = example("horizontal", params, dt=0.01)
    signals = np.array([(t, *row) for t, row in zip(motion.time, motion.samples(), strict=True)],
                       dtype=[("time", float)] + [(name, float) for name in MOTION_INPUTS])
    result = simulate_fmu(str(_native(native_fmu_dir, version)), stop_time=float(motion.time[-1]), step_size=0.01,
                          output_interval=0.01, input=signals, output=["f10_A", "f32_C"])
    expected = inverse_dynamics(params, motion)
    np.testing.assert_allclose(result["time"], motion.time, atol=1e-9)
    for name in ("f10_A", "f32_C"):
        recorded, library = result[name], getattr(expected, name)
        np.testing.assert_allclose(recorded[0], library[0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(recorded[1:], library[:-1], rtol=0, atol=1e-9)
