"""Hostile FMI call sequences, each run in a process of its own (``python fmi_sequences.py FMU NAME``).

Each sequence drives one FMU through fmpy's raw ctypes functions (no pupu3 code in between, as
a C host would), with logging switched off, and prints one JSON object: the status of every
call, the values read, the messages logged and whether fmi2Terminated was set. A crash of the
process (what an unguarded PythonFMU binary did) shows as a non-zero exit in the test.
"""

from __future__ import annotations

import ctypes
import json
import math
import sys
from ctypes import byref, c_char_p, c_double, c_int, c_uint, c_void_p

from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2LastSuccessfulTime,
    fmi2Terminated,
)


class Raw:
    """One instance, every call's status recorded; values by variable name."""

    def __init__(self, path: str, logging_on: bool = False):
        self.md = read_model_description(path)
        self.refs = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(path),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="hostile")
        self.log: list[dict] = []
        self.calls: list[tuple[str, int]] = []
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda env, name, status, category, message: self.log.append(
                {"status": status, "category": (category or b"").decode(), "message": (message or b"").decode()}))
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)
        self.dll, self.c = self.fmu.dll, self.fmu.component

    def _status(self, what: str, status: int) -> int:
        self.calls.append((what, status))
        return status

    def setup(self, start: float = 0.0) -> int:
        f = self.dll.fmi2SetupExperiment
        f.argtypes = [c_void_p, c_int, c_double, c_double, c_int, c_double]
        return self._status("setup", f(self.c, 0, 0.0, start, 0, 0.0))

    def enter(self) -> int:
        return self._status("enter", self.dll.fmi2EnterInitializationMode(self.c))

    def exit(self) -> int:
        return self._status("exit", self.dll.fmi2ExitInitializationMode(self.c))

    def init(self, start: float = 0.0) -> None:
        self.setup(start)
        self.enter()
        self.exit()

    def set(self, **values: float) -> int:
        names = list(values)
        refs = (c_uint * len(names))(*(self.refs[n] for n in names))
        data = (c_double * len(names))(*values.values())
        f = self.dll.fmi2SetReal
        f.argtypes = [c_void_p, ctypes.POINTER(c_uint), ctypes.c_size_t, ctypes.POINTER(c_double)]
        return self._status("set " + ",".join(names), f(self.c, refs, len(names), data))

    def get(self, *names: str, refs: list[int] | None = None) -> tuple[int, list[float]]:
        refs = refs if refs is not None else [self.refs[n] for n in names]
        array, out = (c_uint * len(refs))(*refs), (c_double * len(refs))()
        f = self.dll.fmi2GetReal
        f.argtypes = [c_void_p, ctypes.POINTER(c_uint), ctypes.c_size_t, ctypes.POINTER(c_double)]
        status = self._status("get " + ",".join(names), f(self.c, array, len(refs), out))
        return status, [v if math.isfinite(v) else repr(v) for v in out]

    def step(self, t: float, h: float) -> int:
        f = self.dll.fmi2DoStep
        f.argtypes = [c_void_p, c_double, c_double, c_int]
        return self._status(f"step {t} {h}", f(self.c, t, h, 1))

    def terminated(self) -> tuple[int, bool]:
        value = c_int(-1)
        f = self.dll.fmi2GetBooleanStatus
        f.argtypes = [c_void_p, c_int, ctypes.POINTER(c_int)]
        status = f(self.c, fmi2Terminated, byref(value))
        return status, bool(value.value)

    def last_successful_time(self) -> float:
        value = c_double(math.nan)
        f = self.dll.fmi2GetRealStatus
        f.argtypes = [c_void_p, c_int, ctypes.POINTER(c_double)]
        f(self.c, fmi2LastSuccessfulTime, byref(value))
        return value.value

    def debug_logging(self, on: bool, categories: list[str]) -> int:
        array = (c_char_p * len(categories))(*(c.encode() for c in categories))
        f = self.dll.fmi2SetDebugLogging
        f.argtypes = [c_void_p, c_int, ctypes.c_size_t, ctypes.c_void_p]
        return self._status("debug logging", f(self.c, int(on), len(categories), array if categories else None))

    def messages(self) -> list[str]:
        return [entry["message"] for entry in self.log]


AT_REST = {"x": 0.0, "y": 0.0, "z": 0.35, "vx": 0.0, "vy": 0.0, "vz": 0.0, "ax": 0.0, "ay": 0.0, "az": 0.0}


def inverse_param_mp_huge(raw: Raw) -> dict:
    raw.setup()
    raw.enter()
    out = {"set": raw.set(mp=1e308), "exit_bad": raw.exit(), "log_bad": raw.messages()}
    out["set_fixed"] = raw.set(mp=4.0)  # still in initialization mode: the master may correct it
    out["exit_fixed"] = raw.exit()
    raw.set(**AT_REST)
    out["get"] = raw.get("f10_A", "mp")
    out["step"] = raw.step(0.0, 1e-3)
    return out


def inverse_param_nan(raw: Raw) -> dict:
    raw.setup()
    raw.enter()
    out = {"set": raw.set(l2=math.nan), "log": raw.messages(), "get": raw.get("l2")}
    out["exit"] = raw.exit()
    return out


def inverse_input_az_huge(raw: Raw) -> dict:
    raw.init()
    raw.set(**AT_REST)
    good = raw.get("f10_A")
    raw.step(0.0, 1e-3)
    out = {"good": good, "set": raw.set(az=1e308), "get": raw.get("f10_A", "lambda_dot_B"),
           "step": raw.step(1e-3, 1e-3), "terminated": raw.terminated(),
           "last_successful": raw.last_successful_time(), "log": raw.messages()}
    raw.set(az=0.0)
    out["step_again"] = raw.step(1e-3, 1e-3)
    out["terminated_after"] = raw.terminated()
    out["get_after"] = raw.get("f10_A")
    return out


def inverse_boundary_velocity(raw: Raw) -> dict:
    raw.init()
    pose = json.loads(sys.argv[3])
    raw.set(**dict(AT_REST, x=pose[0], y=pose[1], z=pose[2], vz=0.1))
    return {"get": raw.get("f10_A", "f10_B", "f10_C", "lambda_dot_A"), "step": raw.step(0.0, 1e-3),
            "log": raw.messages()}


def inverse_step_sizes(raw: Raw) -> dict:
    raw.init()
    raw.set(**AT_REST)
    out = {h: raw.step(0.0, float(h)) for h in ("0", "-0.001", "nan", "inf")}
    out["wrong_time"] = raw.step(5.0, 1e-3)
    out["nan_time"] = raw.step(math.nan, 1e-3)
    out["good"] = raw.step(0.0, 1e-3)
    out["next"] = raw.step(1e-3, 1e-3)
    out["replayed"] = raw.step(0.0, 1e-3)
    out["log"] = raw.messages()
    return out


def inverse_call_sequence(raw: Raw) -> dict:
    out = {"step_first": raw.step(0.0, 1e-3), "get_first": raw.get("f10_A")[0],
           "exit_first": raw.exit(), "unknown_category": raw.debug_logging(True, ["noSuchCategory"])}
    raw.init()
    raw.set(**AT_REST)
    out["unknown_vr"] = raw.get(refs=[99999])[0]
    out["set_unknown_vr"] = raw._status("set 99999", raw.dll.fmi2SetReal(
        raw.c, (c_uint * 1)(99999), 1, (c_double * 1)(1.0)))
    out["set_fixed_parameter"] = raw.set(mp=5.0)
    out["enter_again"] = raw.enter()
    out["step"] = raw.step(0.0, 1e-3)
    out["terminate"] = raw._status("terminate", raw.dll.fmi2Terminate(raw.c))
    out["step_after_terminate"] = raw.step(1e-3, 1e-3)
    out["log"] = raw.messages()
    return out


def inverse_logging(raw: Raw) -> dict:
    """Logging is off (fmi2Instantiate's loggingOn = false): errors still reach the host."""
    raw.init()
    raw.set(**dict(AT_REST, z=5.0))
    raw.get("f10_A")
    return {"log": raw.log}


DRIVE = {"u": 0.0, "f_load": 0.0, "load_mass": 0.0}


def drive_huge_force(raw: Raw) -> dict:
    raw.init()
    out = {}
    for k, value in enumerate(("1e8", "1e12", "-1e8")):
        out[value] = {"set": raw.set(u=0.0, f_load=float(value), load_mass=0.0)}
        out[value]["step"] = raw.step(k * 1e-3, 1e-3)
    out["u_1e300"] = raw.set(u=1e300)
    out["u_nan"] = raw.set(u=math.nan)
    out["get"] = raw.get("lambda", "current", "power_electrical", "temperature_winding")
    out["valid"] = raw.set(u=10.0, f_load=20.0, load_mass=0.0)
    out["valid_step"] = raw.step(3e-3, 1e-3)
    out["valid_get"] = raw.get("lambda", "current", "power_electrical", "temperature_winding")
    out["log"] = raw.messages()
    return out


def drive_step_sizes(raw: Raw) -> dict:
    raw.init()
    raw.set(u=5.0)
    out = {h: raw.step(0.0, float(h)) for h in ("0", "-0.001", "nan")}
    out["lambda"] = raw.get("lambda")
    out["good"] = raw.step(0.0, 1e-3)
    out["log"] = raw.messages()
    return out


def drive_parameter_recovery(raw: Raw) -> dict:
    raw.setup()
    raw.enter()
    out = {"set": raw.set(**{"screw.efficiency": 1.5}), "exit_bad": raw.exit(),
           "get_bad": raw.get("temperature_winding")[0], "log_bad": raw.messages()}
    out["set_fixed"] = raw.set(**{"screw.efficiency": 0.9})
    out["exit_fixed"] = raw.exit()
    raw.set(u=5.0)
    out["step"] = raw.step(0.0, 1e-3)
    out["get"] = raw.get("lambda", "temperature_winding")
    return out


IMPLAUSIBLE_DRIVE_PARAMETERS = (
    ("motor.resistance", 1e300), ("motor.inductance", 1e-300), ("motor.torque_constant", 1e200),
    ("motor.tau_winding", 1e-9), ("motor.ambient_temperature", -1e300), ("motor.max_speed", -1.0),
    ("motor.no_load_current", 5.0), ("screw.lead", 1e300), ("screw.inertia", 1e3), ("screw.dynamic_load", -5500.0),
    ("screw.static_load", -5.0), ("screw.core_diameter", 0.02), ("gear.inertia", 10.0))
"""Drive parameters beyond their plausibility bounds (docs/refusals.md), or at odds with another
(a no-load current above the nominal one, a core diameter above the diameter), one at a time."""


def drive_implausible_parameters(raw: Raw) -> dict:
    """Each of :data:`IMPLAUSIBLE_DRIVE_PARAMETERS` set alone, refused at fmi2ExitInitializationMode
    with its message; put back, the next one is tried; all put back, the drive initializes."""
    raw.setup()
    raw.enter()
    out = {}
    for name, bad in IMPLAUSIBLE_DRIVE_PARAMETERS:
        good = raw.get(name)[1][0]
        raw.set(**{name: bad})
        status = raw.exit()
        messages = raw.messages()
        out[name] = [status, messages[-1] if messages else ""]
        raw.set(**{name: good})
    out["exit_fixed"] = raw.exit()
    return out


def drive_coupling_step(raw: Raw) -> dict:
    """A coupling step of 0 refused at initialization; corrected, the interface Jacobian reads
    finite, and a step later still."""
    raw.setup()
    raw.enter()
    out = {"set": raw.set(coupling_step=0.0), "exit_bad": raw.exit(), "log_bad": raw.messages()}
    out["set_fixed"] = raw.set(coupling_step=2e-3)
    out["exit_fixed"] = raw.exit()
    raw.set(u=5.0, f_load=20.0)
    out["before"] = raw.get("lambda_ddot_next", "lambda_ddot_per_volt", "lambda_ddot_per_newton")
    out["step"] = raw.step(0.0, 2e-3)
    out["after"] = raw.get("lambda_ddot_next", "lambda_ddot_per_volt", "lambda_ddot_per_newton")
    return out


def drive_initial_input(raw: Raw) -> dict:
    """An input set while the parameters were invalid (only its finiteness could be checked then),
    the parameters corrected: ExitInitializationMode refuses the input, a corrected one passes."""
    raw.setup()
    raw.enter()
    out = {"set_parameter": raw.set(**{"screw.efficiency": 1.5}), "set_input": raw.set(f_load=1e9)}
    raw.set(**{"screw.efficiency": 0.9})
    out["exit_bad"] = raw.exit()
    out["log"] = raw.messages()
    out["set_fixed"] = raw.set(f_load=100.0)
    out["exit_fixed"] = raw.exit()
    out["step"] = raw.step(0.0, 1e-3)
    return out


def drive_runaway(raw: Raw) -> dict:
    """The static load rating pushing a motor with shorted terminals: back-driven until refused."""
    raw.init()
    rating = raw.get("screw.static_load")[1][0]
    raw.set(u=0.0, f_load=rating)
    t, statuses = 0.0, []
    for _ in range(3000):
        status = raw.step(t, 1e-3)
        statuses.append(status)
        if status != 0:
            break
        t += 1e-3
    return {"last": statuses[-1], "steps": len(statuses), "get": raw.get("lambda_dot", "temperature_winding"),
            "log": raw.messages()[-1:]}


def mechanics_bad_nuts(raw: Raw) -> dict:
    """Nut positions no pose can take, then a valid motion again (the central configuration)."""
    raw.init()
    central = raw.get("lambda_A")  # not an output: read back the input as set (0), for the record
    good = {"lambda_A": 0.0, "lambda_B": 0.0, "lambda_C": 0.0}
    first = raw.get("x", "z", "f10_A", "mass_AA")
    out = {"central": central, "first": first, "set": raw.set(lambda_A=0.35, lambda_B=-0.3, lambda_C=0.1)}
    out["get"] = raw.get("x", "f10_A", "mass_AA")
    out["step"] = raw.step(0.0, 0.01)
    out["get_after_discard"] = raw.get("x", "f10_A", "mass_AA")
    out["nan"] = raw.set(lambda_dot_A=math.nan)
    out["get_nan"] = raw.get("vx")
    raw.set(lambda_dot_A=0.0, **good)
    out["recovered_step"] = raw.step(0.0, 0.01)
    out["recovered"] = raw.get("x", "f10_A", "mass_AA")
    out["log"] = raw.messages()
    return out


def mechanics_bad_coupling(raw: Raw) -> dict:
    """The coupled forces at rest in the central configuration, then with a NaN free
    acceleration (discarded, the last forces kept), then valid again."""
    raw.init()
    out = {"zero": raw.get("f_load_A", "bias_A")}
    raw.set(lambda_ddot_free_A=0.5, lambda_ddot_per_newton_A=-0.05, load_mass_A=2.0)
    out["coupled"] = raw.get("f_load_A", "f_load_B")
    raw.set(lambda_ddot_free_A=math.nan)
    out["nan"] = raw.get("f_load_A", "f_load_B")
    raw.set(lambda_ddot_free_A=0.5)
    out["recovered"] = raw.get("f_load_A", "f_load_B")
    out["log"] = raw.messages()
    return out


def simulate_until_discard(path: str) -> dict:
    """fmpy's own master on an input that leaves the workspace at 0.5 s: it must end, not hang."""
    import numpy as np
    from fmpy import simulate_fmu

    names = list(AT_REST)
    rows = [(0.0, *AT_REST.values()), (0.5, *AT_REST.values()), (0.5, *dict(AT_REST, z=5.0).values()),
            (1.0, *dict(AT_REST, z=5.0).values())]
    signals = np.array(rows, dtype=[("time", float)] + [(n, float) for n in names])
    messages = []
    result = simulate_fmu(path, stop_time=1.0, output_interval=0.1, input=signals, output=["f10_A"],
                          logger=lambda *args: messages.append(args[-1].decode() if isinstance(args[-1], bytes) else
                                                               str(args[-1])))
    return {"end": float(result["time"][-1]), "finite": bool(np.isfinite(result["f10_A"]).all())}


def wrong_guid(path: str) -> dict:
    """fmi2Instantiate with a GUID that is not the FMU's (a description of another build, say)."""
    md = read_model_description(path)
    log: list[str] = []
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message: log.append(
        (message or b"").decode()))
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    fmu = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=extract(path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="hostile")
    try:
        fmu.instantiate(callbacks=callbacks, loggingOn=False)
        made = True
    except Exception:  # fmpy raises when fmi2Instantiate returns NULL
        made = False
    return {"made": made, "log": log, "guid": md.guid}


def undeclared_references(raw: Raw) -> dict:
    """fmi2GetReal and fmi2SetReal of the first value reference after the declared ones (FMI 3.0's
    time slot in the native tables), and of a far one: none is a variable of this FMU."""
    raw.init()
    after = max(raw.refs.values()) + 1
    f = raw.dll.fmi2SetReal
    f.argtypes = [c_void_p, ctypes.POINTER(c_uint), ctypes.c_size_t, ctypes.POINTER(c_double)]
    set_status = f(raw.c, (c_uint * 1)(after), 1, (c_double * 1)(1.0))
    return {"after": after, "get_after": raw.get(refs=[after])[0], "get_far": raw.get(refs=[after + 1000])[0],
            "set_after": set_status, "log": [m["message"] for m in raw.log]}


if __name__ == "__main__":
    fmu_path, name = sys.argv[1], sys.argv[2]
    if name == "simulate_until_discard":
        print(json.dumps(simulate_until_discard(fmu_path)))
    elif name == "wrong_guid":
        print(json.dumps(wrong_guid(fmu_path)))
    else:
        instance = Raw(fmu_path)
        print(json.dumps(globals()[name](instance)))
