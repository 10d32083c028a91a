"""The fmpy driver: one FMU instance wrapper, one fixed-step loop, the FMUs of this process.

``Slave`` opens an FMU with fmpy's ``FMU2Slave``, addresses variables by their names (the
project's one name per quantity), collects the FMU's log messages, and turns every non-OK FMI
status into ``FmuError`` (with the messages the FMU logged), so that a caller never reads values
from a failed call.

pythonfmu's binaries and process exit. Each pythonfmu binary keeps its interpreter state in a
static ``std::shared_ptr<PyState>`` and releases it twice when the library is unloaded: once by
the C++ static destructor, once more by its ``__attribute__((destructor)) onLibraryUnload()``,
which assigns ``nullptr`` to the already destroyed pointer and so drops the reference count of
a freed block (valgrind: "Invalid read ... in finalizePythonInterpreter ... by _dl_fini", "a
block of size 128 free'd"). The library is never unloaded before exit (its GNU-unique symbols
make it NODELETE), so this happens in ``_dl_fini`` after Python has finished, and the heap
corruption shows now and then as "free(): corrupted unsorted chunks" and an abort of a process
that had done its work (upstream PythonFMU issues 228 and 229). The binary exports
``finalizePythonInterpreter``, which releases that pointer while the memory is still valid;
:meth:`Slave.close` calls it after freeing an instance, so both destructors find an empty
pointer at exit and the process ends normally. A later instance makes a new state.
"""

from __future__ import annotations

import atexit
import shutil
from collections.abc import Iterable, Mapping, Sequence
from ctypes import POINTER, c_double, c_int, c_size_t, c_uint, c_void_p
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pupu3_model import MOTION_INPUTS, OUTPUT_COLUMNS, Pupu3Error, Trajectory

_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
_EXTRACTED: dict[tuple, Path] = {}  # FMU file (path, mtime) -> its one extracted folder in this process
_DESCRIPTIONS: dict[tuple, object] = {}  # FMU file (path, mtime) -> its model description, read once


def _status_name(status: int) -> str:
    return _STATUS[status] if 0 <= status < len(_STATUS) else str(status)


_PROCESS_BUILD: list[tuple[str, Path]] = []  # (kind, folder) process_fmu_dir found or built, once each
_TEMPORARY: list[Path] = []  # the folders of _PROCESS_BUILD built for this process alone (a cache entry stays)


@atexit.register
def _remove_extracted() -> None:
    for folder in [*_EXTRACTED.values(), *_TEMPORARY]:
        shutil.rmtree(folder, ignore_errors=True)


@dataclass(frozen=True)
class LogMessage:
    """One message an FMU logged: instance, FMI status name, category, text."""

    instance: str
    status: str
    category: str
    message: str


class FmuError(Pupu3Error, RuntimeError):
    """An FMI call returned a non-OK status; ``messages`` holds what the FMU logged."""

    def __init__(self, text: str, status: str, messages: Sequence[LogMessage]):
        self.status = status
        self.messages = list(messages)
        details = "; ".join(m.message.strip() for m in messages if m.status != "ok")
        super().__init__(f"{text} ({status})" + (f": {details}" if details else ""))


class Slave:
    """One instance of an FMI 2.0 co-simulation FMU, variables by name.

    All instances of one FMU file in a process share one extracted copy (kept until the process
    exits), so its binary is loaded once however many instances run; ``close`` unloads the
    instance's reference to it, as fmpy's ``freeInstance`` does.

    Parameters
    ----------
    path : the ``.fmu`` file.
    instance_name : name given to the instance (appears in log messages).
    parameters : values set before initialization, by variable name.
    unzipped : an already extracted FMU folder to share between instances (optional).
    """

    def __init__(self, path: str | Path, instance_name: str = "instance",
                 parameters: Mapping[str, float] | None = None, unzipped: str | Path | None = None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

        self.path = Path(path)
        key = (self.path.resolve(), self.path.stat().st_mtime_ns)
        if key not in _DESCRIPTIONS:  # read once per file: a sweep opens the same FMUs for every case
            _DESCRIPTIONS[key] = read_model_description(str(self.path))
        self.description = _DESCRIPTIONS[key]
        self._shared_key = None
        if unzipped is None:
            if key not in _EXTRACTED:
                _EXTRACTED[key] = Path(extract(str(self.path)))
            self._shared_key, self.folder = key, _EXTRACTED[key]
        else:
            self.folder = Path(unzipped)
        self.references = {v.name: v.valueReference for v in self.description.modelVariables}
        self.messages: list[LogMessage] = []
        self._reported = 0

        def on_log(environment, instance, status, category, message):
            self.messages.append(LogMessage(
                (instance or b"").decode(), _status_name(status),
                (category or b"").decode(), (message or b"").decode()))

        from fmpy import calloc, free
        from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(on_log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=str(self.folder),
                             modelIdentifier=self.description.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        self._call("fmi2Instantiate", self.fmu.instantiate, callbacks=self._callbacks, loggingOn=True)
        self.parameters = dict(parameters or {})

    # ------------------------------------------------------------------ FMI calls
    def _call(self, what: str, function, *args, **kwargs):
        from fmpy.fmi1 import FMICallException

        before = len(self.messages)
        try:
            return function(*args, **kwargs)
        except FMICallException as exc:
            label = _status_name(exc.status)
            raise FmuError(f"{self.description.modelName}: {what} failed", label, self.messages[before:]) from None
        except Exception as exc:  # fmpy raises a bare Exception when instantiation fails
            raise FmuError(f"{self.description.modelName}: {what} failed: {exc}", "error",
                           self.messages[before:]) from None

    def refs(self, names: Iterable[str]) -> list[int]:
        """Value references of ``names``; a name the FMU lacks raises KeyError naming it."""
        refs = []
        for name in names:
            try:
                refs.append(self.references[name])
            except KeyError:
                raise KeyError(f"{self.description.modelName} has no variable {name!r}") from None
        return refs

    def initialize(self, start_time: float = 0.0, inputs: Mapping[str, float] | None = None) -> None:
        """Set up the experiment, set parameters and initial inputs, enter and exit initialization."""
        self._call("fmi2SetupExperiment", self.fmu.setupExperiment, startTime=start_time)
        self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)
        if self.parameters:
            self.set(self.parameters)
        if inputs:
            self.set(inputs)
        self._call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)

    def set(self, values: Mapping[str, float]) -> None:
        """Set Real variables by name."""
        self.set_refs(self.refs(values), list(values.values()))

    def set_refs(self, refs: list[int], values: Sequence[float]) -> None:
        self._call("fmi2SetReal", self.fmu.setReal, refs, [float(v) for v in values])

    def get(self, names: Sequence[str]) -> dict[str, float]:
        """Real variables by name."""
        return dict(zip(names, self.get_refs(self.refs(names)), strict=True))

    def get_refs(self, refs: list[int]) -> list[float]:
        return self._call("fmi2GetReal", self.fmu.getReal, refs)

    def step(self, time: float, step_size: float) -> None:
        self._call(f"fmi2DoStep at t = {time:.6g} s", self.fmu.doStep, currentCommunicationPoint=time,
                   communicationStepSize=step_size)

    def reset(self) -> None:
        self._call("fmi2Reset", self.fmu.reset)

    # ------------------------------------------------------------------ the per-step fast path
    # fmpy's wrappers build ctypes arrays and dispatch through a generic checker on every call,
    # which costs more than the FMU's own work here; a time-stepping master calls the FMI
    # functions of the library fmpy loaded directly, with buffers made once.
    def _raw(self, name: str, argtypes):
        function = getattr(self.fmu.dll, name)
        function.argtypes, function.restype = argtypes, c_int
        return function

    def _raise(self, what: str, status: int):
        """FmuError with the messages logged since the last failure reported (no per-call cost)."""
        label = _status_name(status)
        recent, self._reported = self.messages[self._reported:], len(self.messages)
        raise FmuError(f"{self.description.modelName}: {what} failed", label, recent)

    def real_setter(self, names: Sequence[str]):
        """A function ``set(values)`` that sets the Real variables ``names`` in one FMI call."""
        n = len(names)
        refs, buffer = (c_uint * n)(*self.refs(names)), (c_double * n)()
        function = self._raw("fmi2SetReal", [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)])
        component = self.fmu.component

        def set_values(values: Sequence[float]) -> None:
            buffer[:] = values
            status = function(component, refs, n, buffer)
            if status > 1:
                self._raise("fmi2SetReal", status)

        return set_values

    def real_getter(self, names: Sequence[str]):
        """A function ``get() -> list`` that reads the Real variables ``names`` in one FMI call."""
        n = len(names)
        refs, buffer = (c_uint * n)(*self.refs(names)), (c_double * n)()
        function = self._raw("fmi2GetReal", [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)])
        component = self.fmu.component

        def get_values() -> list[float]:
            status = function(component, refs, n, buffer)
            if status > 1:
                self._raise("fmi2GetReal", status)
            return buffer[:]

        return get_values

    def stepper(self):
        """A function ``step(time, h)`` calling fmi2DoStep; non-OK raises FmuError."""
        function = self._raw("fmi2DoStep", [c_void_p, c_double, c_double, c_int])
        component = self.fmu.component

        def step(time: float, step_size: float) -> None:
            status = function(component, time, step_size, 1)
            if status > 1:
                self._raise(f"fmi2DoStep at t = {time:.6g} s", status)

        return step

    def close(self) -> None:
        """Terminate and free the instance, remove the extracted files we made."""
        fmu, self.fmu = self.fmu, None
        if fmu is None:
            return
        try:
            fmu.terminate()
        except Exception:
            pass
        fmu.fmi2FreeInstance(fmu.component)
        release_pythonfmu_state(fmu.dll)
        fmu.freeLibrary()  # as fmpy's freeInstance does

    def __enter__(self) -> Slave:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


def release_pythonfmu_state(library) -> None:
    """Release a pythonfmu binary's static interpreter state now, if ``library`` is one.

    Call it once an instance is freed: it spares the process the double release of that state
    at exit (see the module docstring). Safe with instances of the same binary still alive
    (they hold their own reference) and a no-op for any other FMU.
    """
    release = getattr(library, "finalizePythonInterpreter", None)
    if release is not None:
        release.argtypes, release.restype = [], None
        release()


def run_inverse_dynamics_fmu(path: str | Path, trajectory: Trajectory,
                             parameters: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
    """Run ``PUPU3InverseDynamics`` along a trajectory; outputs by name, each (N,).

    At each sample time t_k the loop sets the inputs of t_k, reads the outputs (direct
    feedthrough: they are those of t_k) and steps to t_{k+1}. The FMU's time grid is the
    trajectory's own.
    """
    inputs = trajectory.samples()
    times = trajectory.time
    out = np.empty((len(times), len(OUTPUT_COLUMNS)))
    with Slave(path, "inverse_dynamics", parameters) as slave:
        slave.initialize(float(times[0]), dict(zip(MOTION_INPUTS, inputs[0], strict=True)))
        set_inputs, get_outputs = slave.real_setter(MOTION_INPUTS), slave.real_getter(OUTPUT_COLUMNS)
        step = slave.stepper()
        for k in range(len(times)):
            set_inputs(inputs[k].tolist())
            out[k] = get_outputs()
            if k + 1 < len(times):
                step(float(times[k]), float(times[k + 1] - times[k]))
    return {name: out[:, j] for j, name in enumerate(OUTPUT_COLUMNS)}


FMU_KINDS = ("native", "python")
"""The two builds of the project's FMUs: native C (fmu_src/native) and pythonfmu."""


def fmu_kind(path: str | Path) -> str:
    """Which build an FMU file is (:data:`FMU_KINDS`): native when it carries no Python."""
    import zipfile

    with zipfile.ZipFile(path) as archive:
        return "python" if any(n.startswith("resources/") and n.endswith(".py") for n in archive.namelist()) \
            else "native"


def native_available() -> bool:
    """Whether this machine can build the native FMUs for itself (a C compiler for its platform)."""
    from fmu_src.native.build import compiler, host_platform

    platform = host_platform()
    return platform is not None and compiler(platform) is not None


def process_fmu_dir(kind: str = "python") -> Path:
    """A folder with the project's FMUs of ``kind`` (:data:`FMU_KINDS`) for this process; the
    native ones for this machine's platform only.

    The native FMUs come from the user's cache folder, built there once for all later commands
    (:mod:`pupu3.fmu_cache`: several seconds of compiling saved per command); the pythonfmu ones
    take a fraction of a second to pack and are built for the process, removed when it exits.
    Either way a process asks once: building or looking up again for every run would load
    another copy of each FMU's binary each time.
    """
    if kind not in FMU_KINDS:
        raise ValueError(f"kind must be one of {FMU_KINDS}, got {kind!r}")
    built = dict(_PROCESS_BUILD)
    if kind not in built:
        if kind == "python":
            import tempfile

            from fmu_src.builder import build_all

            folder = Path(tempfile.mkdtemp(prefix=f"pupu3_fmus_{kind}_"))
            try:
                build_all(folder)
            except BaseException:  # nothing left behind by a build that failed
                shutil.rmtree(folder, ignore_errors=True)
                raise
            temporary = True
        else:
            from pupu3.fmu_cache import native_fmus

            found = native_fmus()
            folder, temporary = found.folder, found.temporary
        if temporary:
            _TEMPORARY.append(folder)  # removed with the extracted copies
        _PROCESS_BUILD.append((kind, folder))
        built[kind] = folder
    return built[kind]


def built_fmu(name: str, folder: str | Path | None = None) -> Path:
    """Path of FMU ``name`` in ``folder`` (default build/fmu), building the FMUs if missing."""
    folder = Path(folder) if folder is not None else Path("build") / "fmu"
    path = folder / f"{name}.fmu"
    if not path.exists():
        from fmu_src.builder import build_all

        build_all(folder)
    return path

