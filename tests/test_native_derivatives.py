"""The native FMUs' directional derivatives (issue #21): the outputs' derivatives by the inputs.

Through fmpy's FMI 2.0 and FMI 3.0 slaves, for each native FMU, at a few operating points (a
moving drive, a drive leaving rest within its coupling step, a held one): every column of the
Jacobian against central differences of the outputs, zero wherever ModelStructure declares no
dependency, and a seed on all inputs at once. The descriptions declare the derivatives and fmpy
validates them. The refusals run in a process of their own (``python test_native_derivatives.py
FMU VERSION``): a bad call must not take the host down.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from ctypes import POINTER, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
NATIVE_MODELS = ("PUPU3InverseDynamics", "PUPU3Mechanics", "LeadScrewDrive")
RTOL = 1e-5
"""Of the largest change of an output's row (each column scaled by its input's size): central
differences of 1e-6 of the input agree to 1e-8 and better; a wrong sign, a wrong column or a
missing term is off by the term itself."""


def _native(native_fmu_dir: Path, version: int, model: str) -> Path:
    return native_fmu_dir / f"fmi{version}" / f"{model}.fmu"


class Instance:
    """One initialized instance through fmpy, inputs and outputs by name, its dependencies as
    ModelStructure declares them."""

    def __init__(self, path: Path, version: int, parameters: dict[str, float]):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        md = read_model_description(str(path))
        self.path = str(path)
        self.refs = {v.name: v.valueReference for v in md.modelVariables}
        self.inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        self.outputs = [v.name for v in md.modelVariables if v.causality == "output"]
        self.depends = {u.variable.name: {d.name for d in (u.dependencies or [])} for u in md.outputs}
        cls = FMU2Slave if version == 2 else FMU3Slave
        self.fmu = cls(guid=md.guid, unzipDirectory=extract(str(path)),
                       modelIdentifier=md.coSimulation.modelIdentifier, instanceName="derivatives")
        self.fmu.instantiate()
        if version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        self._set, self._get = (self.fmu.setReal, self.fmu.getReal) if version == 2 else (self.fmu.setFloat64,
                                                                                           self.fmu.getFloat64)
        self._set([self.refs[n] for n in parameters], list(parameters.values()))
        self.fmu.exitInitializationMode()
        self.time = 0.0

    def set(self, values) -> None:
        self._set([self.refs[n] for n in self.inputs], [float(v) for v in values])

    def get(self) -> np.ndarray:
        return np.array(self._get([self.refs[n] for n in self.outputs]))

    def step(self, h: float) -> None:
        self.fmu.doStep(self.time, h)
        self.time += h

    def derivative(self, unknowns, knowns, seed) -> np.ndarray:
        return np.array(self.fmu.getDirectionalDerivative([self.refs[n] for n in unknowns],
                                                          [self.refs[n] for n in knowns], list(seed)))

    def jacobian(self) -> np.ndarray:
        """Column by column: one known, seed 1, every output."""
        return np.column_stack([self.derivative(self.outputs, [name], [1.0]) for name in self.inputs])

    def differences(self, u: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Central differences of the outputs along ``direction``, the inputs back to ``u`` after."""
        self.set(u + direction)
        up = self.get()
        self.set(u - direction)
        down = self.get()
        self.set(u)
        return (up - down) / 2.0


def check_point(instance: Instance, u, rng: np.random.Generator, label: str) -> np.ndarray:
    """At the inputs ``u`` (set and read first): the Jacobian against central differences, exact
    zeros where ModelStructure has no dependency, and a random seed on every input in one call
    (the unknowns in reverse order); returns the Jacobian."""
    u = np.asarray(u, float)
    instance.set(u)
    instance.get()
    jacobian = instance.jacobian()
    size = np.maximum(np.abs(u), 0.1)  # each input's scale: the step of the differences, the columns' weight
    steps = 1e-6 * size
    differences = np.column_stack([instance.differences(u, np.eye(len(u))[j] * steps[j]) / steps[j]
                                   for j in range(len(u))])
    scaled, expected = jacobian * size, differences * size
    for i, output in enumerate(instance.outputs):
        scale = np.max(np.abs(expected[i]))
        for j, name in enumerate(instance.inputs):
            where = f"{label}: d {output} / d {name}"
            if name not in instance.depends[output]:
                assert jacobian[i, j] == 0.0, where  # no dependency declared: none there
                continue
            assert abs(scaled[i, j] - expected[i, j]) <= RTOL * scale + 1e-300, (
                f"{where} = {jacobian[i, j]!r}, central differences {differences[i, j]!r}")
    seed = rng.normal(size=len(u)) * size
    along = instance.derivative(instance.outputs[::-1], instance.inputs, seed)[::-1]
    np.testing.assert_allclose(along, jacobian @ seed, rtol=1e-12, atol=1e-12 * np.max(np.abs(jacobian @ seed)),
                               err_msg=label)
    moved = instance.differences(u, 1e-6 * seed) / 1e-6
    np.testing.assert_allclose(along, moved, rtol=0,
                               atol=RTOL * max(np.max(np.abs(moved)), 1e-300) + 1e-12, err_msg=label)
    return jacobian


def _robot_rows(model: str, rng: np.random.Generator):
    """A random robot and rows of inputs it accepts along a reachable move (its coupling inputs
    random for the mechanics)."""
    from conftest import random_reachable_move
    from test_native_fmu import python_mechanics, python_outputs, random_scalar_robot

    from pupu3_model import inverse_dynamics

    params = random_scalar_robot(rng)
    move = random_reachable_move(rng, params, 0.02)
    if model == "PUPU3InverseDynamics":
        rows = move.samples()
        kept = [row for row, out in zip(rows, python_outputs(params, rows), strict=True) if out is not None]
    else:
        forces = inverse_dynamics(params, move)
        n = len(forces.lambda_)
        coupling = np.hstack([rng.normal(0.0, 2.0, (n, 3)), -rng.uniform(0.01, 0.2, (n, 3)),
                              rng.uniform(0.5, 5.0, (n, 3))])
        rows = np.hstack([forces.lambda_, forces.lambda_dot, forces.lambda_ddot, coupling])
        kept = [row for row, out in zip(rows, python_mechanics(params, rows), strict=True) if out is not None]
    return params.scalars(), np.array(kept)


@pytest.mark.parametrize("model", ["PUPU3InverseDynamics", "PUPU3Mechanics"])
@pytest.mark.parametrize("version", [2, 3])
def test_the_robot_fmus_derivatives_are_their_outputs_slopes(native_fmu_dir, version, model):
    """Along a random robot's reachable move (the mechanics continuing from its last pose, as a
    host feeds it), at three rows: the Jacobian of all outputs by all inputs."""
    rng = np.random.default_rng(21 + version)
    parameters, rows = _robot_rows(model, rng)
    instance = Instance(_native(native_fmu_dir, version, model), version, parameters)
    checked = set(np.linspace(len(rows) // 4, len(rows) - 1, 3).astype(int))
    for k, row in enumerate(rows):
        instance.set(row)
        instance.get()
        if k in checked:
            jacobian = check_point(instance, row, rng, f"row {k}")
            declared = sum(len(instance.depends[name]) for name in instance.outputs)
            assert np.count_nonzero(jacobian) > declared // 2  # a real Jacobian, not zeros that agree
        instance.step(1e-3)


def _drive_parameters() -> tuple[dict[str, float], float]:
    """A catalog drive with a gear (the FMU's parameters) and its motor's supply voltage [V]."""
    from motor_models import Gear, load_motor, load_screw
    from motor_models.quantities import drive_parameters

    motor = load_motor("RE30-48V")
    return drive_parameters(motor, load_screw("R12-05"), Gear(ratio=3.5, efficiency=0.9, inertia=2e-7), 0.0), \
        motor.supply_voltage


def _inputs(instance: Instance, **values: float) -> np.ndarray:
    """The inputs in the FMU's order: these by name, the others at their start values."""
    from fmpy import read_model_description

    start = {v.name: float(v.start or 0.0) for v in read_model_description(instance.path).modelVariables}
    return np.array([values.get(name, start[name]) for name in instance.inputs])


@pytest.mark.parametrize("version", [2, 3])
def test_the_drives_derivatives_are_its_outputs_slopes(native_fmu_dir, version):
    """A drive leaving rest within its coupling step (a step cut into sub-steps, the change of
    mode located in each), moving, braking against its motion, leaving rest late in the step, and
    held by the screw: only the powers and the interface Jacobian follow the inputs; moving in one
    mode, the derivatives of lambda_ddot_next by u and f_load are the drive's own
    lambda_ddot_per_volt and _per_newton, leaving rest late they are the step's, well below the
    moving mode's."""
    rng = np.random.default_rng(5 + version)
    parameters, supply = _drive_parameters()
    path = _native(native_fmu_dir, version, "LeadScrewDrive")
    instance = Instance(path, version, parameters)
    outputs, inputs = instance.outputs, instance.inputs
    row = {name: outputs.index(name) for name in outputs}
    state = [row[n] for n in ("lambda", "lambda_dot", "current", "torque", "speed", "temperature_winding")]
    coupling = [row[n] for n in ("lambda_ddot_next", "lambda_ddot_per_volt", "lambda_ddot_per_newton")]
    u, f_load = inputs.index("u"), inputs.index("f_load")

    leaving = _inputs(instance, u=0.4 * supply, f_load=15.0, load_mass=2.5)
    jacobian = check_point(instance, leaving, rng, "leaving rest")
    now = instance.get()
    # at rest, and moving within the coupling step: a change of mode, located in sub-steps
    assert now[row["lambda_dot"]] == 0.0 and now[row["lambda_ddot_next"]] > 0.0
    assert np.all(jacobian[state] == 0.0)  # the state does not follow the inputs
    assert jacobian[row["lambda_ddot_next"], u] > 0.0 and jacobian[row["lambda_ddot_next"], f_load] < 0.0

    for _ in range(30):
        instance.step(1e-3)
    moving = _inputs(instance, u=0.45 * supply, f_load=25.0, load_mass=2.5)
    jacobian = check_point(instance, moving, rng, "moving")
    now = instance.get()
    assert now[row["lambda_dot"]] > 0.0
    np.testing.assert_allclose(jacobian[row["lambda_ddot_next"], [u, f_load]],
                               now[[row["lambda_ddot_per_volt"], row["lambda_ddot_per_newton"]]], rtol=1e-9)
    assert jacobian[row["power_electrical"], u] == pytest.approx(now[row["current"]], rel=1e-12)

    check_point(instance, _inputs(instance, u=-0.3 * supply, f_load=-10.0, load_mass=2.5), rng, "braking")

    late = Instance(path, version, parameters)  # a small voltage: the nut leaves rest late in the step
    jacobian = check_point(late, _inputs(late, u=0.2, f_load=-2.0, load_mass=2.5), rng, "leaving rest late")
    now = late.get()
    assert 0.0 < jacobian[row["lambda_ddot_next"], u] < 0.8 * now[row["lambda_ddot_per_volt"]]  # not the end mode's

    held = Instance(path, version, parameters)  # the screw's friction holds the nut
    jacobian = check_point(held, _inputs(held, u=0.02, f_load=1.0, load_mass=2.5), rng, "held")
    assert np.all(jacobian[coupling] == 0.0)


@pytest.mark.parametrize("model", NATIVE_MODELS)
@pytest.mark.parametrize("version", [2, 3])
def test_the_description_declares_the_derivatives_and_passes_fmpys_validation(native_fmu_dir, version, model):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    path = _native(native_fmu_dir, version, model)
    with zipfile.ZipFile(path) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    attribute = {2: "providesDirectionalDerivative", 3: "providesDirectionalDerivatives"}[version]
    assert root.find("CoSimulation").get(attribute) == "true"
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path), validate=True)  # the FMI XML schema fmpy ships
    assert version == 3 or md.coSimulation.providesDirectionalDerivative  # fmpy 0.3 reads FMI 2.0's only
    # every output in ModelStructure's Outputs, with its dependencies (what the derivatives may be by)
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert [u.variable.name for u in md.outputs] == outputs
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    assert all(u.dependencies is not None and {d.name for d in u.dependencies} <= inputs for u in md.outputs)


# ---------------------------------------------------------------------- the FMUs wired in other hosts
def test_the_wirings_of_docs_fmus_md_in_a_host_that_solves_loops_and_in_libcosim(native_fmu_dir):
    """docs/fmus.md's two wirings of the mechanics and three drives (tests/wired_hosts.py, the
    voltages of pupu3's closed loop replayed open loop; a process of its own). A host that solves
    the step's algebraic loop with the FMUs' directional derivatives gets `pupu3 cosim`'s numbers:
    to rounding on the vertical start, and on the horizontal one within pupu3's own first-order
    error where a drive's step changes mode (the host solves the step exactly); the drives'
    lambda_ddot_per_newton connected too counts the correction twice. libcosim, a step late,
    with lambda_ddot_free left open costs a little; with lambda_ddot_next connected to it, the
    exchange diverges and the drive refuses the force."""
    import wired_hosts

    vertical = {"example": "vertical", "dt": 1e-3, "duration": 0.2}
    horizontal = {"example": "horizontal", "dt": 1e-3, "duration": 0.3}
    runs = [{"host": "loop", "wiring": "docs", **vertical}, {"host": "loop", "wiring": "docs", **horizontal},
            {"host": "loop", "wiring": "per_newton", **horizontal}, {"host": "late", "wiring": "docs", **horizontal},
            {"host": "late", "wiring": "free", **vertical}]
    done = subprocess.run([sys.executable, str(HERE / "wired_hosts.py"), str(native_fmu_dir / "fmi2"),
                           json.dumps(runs)], capture_output=True, text=True, timeout=300, check=False, cwd=HERE)
    assert done.returncode == 0, done.stderr[-2000:]
    loop_vertical, loop_horizontal, counted_twice, late, late_free = json.loads(done.stdout.strip().splitlines()[-1])
    assert max(loop_vertical["iterations"]) <= 2
    assert max(wired_hosts.gaps(loop_vertical)["current"]) < 1e-12
    assert max(wired_hosts.gaps(loop_horizontal)["current"]) < 1e-3
    assert min(wired_hosts.gaps(counted_twice)["current"]) > 5e-2
    assert 1e-4 < max(wired_hosts.gaps(late)["current"]) < 1e-2
    assert "failed" in late_free and len(late_free["rows"]) < 200  # before the end of the 0.2 s


# ---------------------------------------------------------------------- refusals, in a process of their own
ERROR, DISCARD, OK = 3, 2, 0  # the same codes in FMI 2.0 and FMI 3.0
SENTINEL = 7.25


class RawDerivatives:
    """fmi2/fmi3GetDirectionalDerivative called as a C host would (fmpy's library, no wrapper),
    every message logged kept."""

    def __init__(self, path: str, version: int):
        from fmpy import calloc, extract, free, read_model_description
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )
        from fmpy.fmi3 import FMU3Slave

        self.version = version
        md = read_model_description(path)
        self.refs = {v.name: v.valueReference for v in md.modelVariables}
        self.inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        self.outputs = [v.name for v in md.modelVariables if v.causality == "output"]
        self.parameters = [v.name for v in md.modelVariables if v.causality == "parameter"]
        self.log: list[str] = []
        cls = FMU2Slave if version == 2 else FMU3Slave
        self.fmu = cls(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                       instanceName="refusals")
        if version == 2:
            self.callbacks = fmi2CallbackFunctions()
            self.callbacks.logger = fmi2CallbackLoggerTYPE(
                lambda env, name, status, category, message: self.log.append((message or b"").decode()))
            self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self.fmu.instantiate(callbacks=self.callbacks, loggingOn=False)
            self.function = self.fmu.dll.fmi2GetDirectionalDerivative
            self.function.argtypes = [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_uint), c_size_t,
                                      POINTER(c_double), POINTER(c_double)]
        else:
            self.fmu.instantiate(loggingOn=False, logMessage=lambda env, status, category, message: self.log.append(
                (message or b"").decode()))
            self.function = self.fmu.dll.fmi3GetDirectionalDerivative
            self.function.argtypes = [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_uint), c_size_t,
                                      POINTER(c_double), c_size_t, POINTER(c_double), c_size_t]
        self.function.restype = c_int
        self.handle = self.fmu.component

    def __call__(self, unknowns, knowns, seed, *, null: str = "", n_seed: int | None = None,
                 n_sensitivity: int | None = None) -> dict:
        """The status, the sensitivities (None where the array was NULL; a refusal must leave them
        as they were) and the messages logged by the call."""
        u_refs = None if null == "unknowns" else (c_uint * max(len(unknowns), 1))(*unknowns)
        k_refs = None if null == "knowns" else (c_uint * max(len(knowns), 1))(*knowns)
        seeds = None if null == "seed" else (c_double * max(len(seed), 1))(*seed)
        out = None if null == "sensitivity" else (c_double * max(len(unknowns), 1))(*[SENTINEL] * len(unknowns))
        before = len(self.log)
        if self.version == 2:
            status = self.function(self.handle, u_refs, len(unknowns), k_refs, len(knowns), seeds, out)
        else:
            status = self.function(self.handle, u_refs, len(unknowns), k_refs, len(knowns), seeds,
                                   len(seed) if n_seed is None else n_seed, out,
                                   len(unknowns) if n_sensitivity is None else n_sensitivity)
        values = None if out is None else [v if math.isfinite(v) else repr(v) for v in out[:len(unknowns)]]
        return {"status": status, "values": values, "log": self.log[before:]}

    def initialize(self) -> None:
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)

    def set_inputs(self, values) -> None:
        (self.fmu.setReal if self.version == 2 else self.fmu.setFloat64)([self.refs[n] for n in self.inputs], values)


def refusals(path: str, version: int) -> dict:
    """Every refusal of GetDirectionalDerivative on one FMU, and the calls around them that must pass."""
    raw = RawDerivatives(path, version)
    output, first_input = raw.refs[raw.outputs[-1]], raw.refs[raw.inputs[0]]
    good = ([output], [first_input], [1.0])
    out = {"instantiated": raw(*good)}
    raw.initialize()
    out["initialization"] = raw(*good)
    raw.fmu.exitInitializationMode()
    out["step mode"] = raw(*good)
    out["nothing asked"] = raw([], [], [], null="unknowns")
    undeclared = max(raw.refs.values()) + 50
    out["unknown undeclared"] = raw([undeclared], [first_input], [1.0])
    out["unknown input"] = raw([first_input], [first_input], [1.0])
    out["known output"] = raw([output], [output], [1.0])
    out["known parameter"] = raw([output], [raw.refs[raw.parameters[0]]], [1.0])
    out["known undeclared"] = raw([output], [undeclared], [1.0])
    out["seed nan"] = raw([output], [first_input], [math.nan])
    for array in ("unknowns", "knowns", "seed", "sensitivity"):
        out[f"null {array}"] = raw(*good, null=array)
    if version == 3:
        out["time known"] = raw([output], [raw.refs["time"]], [1.0])
        out["seeds miscounted"] = raw(*good, n_seed=2)
        out["sensitivities miscounted"] = raw(*good, n_sensitivity=3)
    if "x" in raw.inputs or "lambda_A" in raw.inputs:  # a robot FMU: inputs it cannot evaluate
        values = (raw.fmu.getReal if version == 2 else raw.fmu.getFloat64)([raw.refs[n] for n in raw.inputs])
        raw.set_inputs([values[0] + 0.5, *values[1:]])  # half a metre out
        out["inputs out of reach"] = raw(*good)
        raw.set_inputs(values)
    raw.fmu.terminate()
    out["terminated"] = raw(*good)
    raw.fmu.reset()
    out["after reset"] = raw(*good)
    raw.fmu.freeInstance()
    return out


@pytest.mark.parametrize("model", NATIVE_MODELS)
@pytest.mark.parametrize("version", [2, 3])
def test_bad_derivative_calls_are_refused_in_words(native_fmu_dir, version, model):
    done = subprocess.run([sys.executable, __file__, str(_native(native_fmu_dir, version, model)), str(version)],
                          capture_output=True, text=True, timeout=120, check=False, cwd=HERE)
    assert done.returncode == 0, done.stderr[-2000:]  # no crash, whatever the call
    out = json.loads(done.stdout.strip().splitlines()[-1])
    function = f"fmi{version}GetDirectionalDerivative"
    for name in ("initialization", "step mode", "terminated"):
        assert out[name]["status"] == OK and out[name]["log"] == [] and out[name]["values"] != [SENTINEL], name
    assert out["nothing asked"]["status"] == OK
    words = {
        "instantiated": "illegal call sequence", "after reset": "illegal call sequence",
        "unknown undeclared": "is not a variable of this FMU: the derivatives are of the outputs only",
        "unknown input": "is an input", "known output": "is an output", "known parameter": "is a parameter",
        "known undeclared": "is not a variable of this FMU: the derivatives are by the inputs only",
        "seed nan": "must be finite", "null unknowns": "NULL array", "null knowns": "NULL array",
        "null seed": "NULL array", "null sensitivity": "NULL array", "time known": "is the time",
        "seeds miscounted": "2 values for 1 scalar value references",
        "sensitivities miscounted": "3 values for 1 scalar value references",
    }
    for name, text in words.items():
        if name not in out:
            continue
        call = out[name]
        assert call["status"] == ERROR, name
        assert len(call["log"]) == 1 and call["log"][0].startswith(function) and text in call["log"][0], (name, call)
        assert call["values"] in (None, [SENTINEL]), name  # nothing computed, nothing written
    if model != "LeadScrewDrive":
        call = out["inputs out of reach"]
        assert call["status"] == DISCARD and call["values"] == [SENTINEL]
        assert len(call["log"]) == 1 and "WorkspaceError" in call["log"][0] and "at t = 0 s" in call["log"][0]



def cache_build_refusal(path: str) -> dict:
    """The cached drive FMU asked for a derivative after initialization."""
    raw = RawDerivatives(path, 2)
    raw.initialize()
    raw.fmu.exitInitializationMode()
    out = raw([raw.refs["lambda_ddot_next"]], [raw.refs["f_load"]], [1.0])
    raw.fmu.terminate()
    raw.fmu.freeInstance()
    return out


def test_pupu3_cosims_cached_build_leaves_the_derivatives_out_and_says_so():
    """The cache pupu3 cosim builds into (a co-simulation never asks for derivatives) declares none,
    and a host that asks anyway is refused in words, not given numbers."""
    import xml.etree.ElementTree as ET
    import zipfile

    from pupu3.fmi import built_fmu, process_fmu_dir

    path = built_fmu("LeadScrewDrive", process_fmu_dir("native"))
    with zipfile.ZipFile(path) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
        assert not any(name.endswith("_derivatives.c") for name in archive.namelist())
    assert root.find("CoSimulation").get("providesDirectionalDerivative") == "false"
    done = subprocess.run([sys.executable, __file__, str(path), "cache"], capture_output=True, text=True, timeout=120,
                          check=False, cwd=HERE)
    assert done.returncode == 0, done.stderr[-2000:]
    call = json.loads(done.stdout.strip().splitlines()[-1])
    assert call["status"] == ERROR and call["values"] == [SENTINEL]
    assert len(call["log"]) == 1 and "has no directional derivatives" in call["log"][0]


if __name__ == "__main__":
    if sys.argv[2] == "cache":
        print(json.dumps(cache_build_refusal(sys.argv[1])))
    else:
        print(json.dumps(refusals(sys.argv[1], int(sys.argv[2]))))
