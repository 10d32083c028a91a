"""Build the native FMUs: trace, generate C, compile for linux64 and win64, package.

For each FMU of ``fmu_src.native.models.TRACERS`` the build

1. traces the model from pupu3's Python with CasADi (``models.py``) and has CasADi generate its
   C (``<id>_model.c``) and its forward derivatives' (``<id>_derivatives.c``, for the
   directional derivatives), then writes ``pupu3_native_model.h``: the variables' value references,
   names and start values, and the checks' messages and statuses;
2. compiles that with the hand-written glue (``glue/``: the FMI state machine and the refusals)
   for linux64 with the system compiler and for win64 with Debian's mingw-w64
   (``x86_64-w64-mingw32-gcc``), naming a missing compiler, and checks each binary
   (``binary_check.py``: it loads, or is a DLL, and exports every FMI function of its version);
3. writes the model description from the Python FMU's own (the same variables, value
   references, units, descriptions, ModelStructure, parameters and start values), as FMI 2.0 or
   FMI 3.0, and packs the binaries, the sources (FMI 2.0 ``SourceFiles``, FMI 3.0
   ``sources/buildDescription.xml``) and the documentation into the destination, all FMUs or
   none (``fmu_src/staging.py``).

Everything before step 3 happens in a temporary folder: a build that fails leaves the
destination as it was.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import uuid
import xml.etree.ElementTree as ET
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import casadi as ca

import pupu3_model
from pupu3_model.errors import Pupu3Error

from .. import builder
from ..guard.build import fmi_headers
from ..staging import check_targets, scratch_folder, staged_folder
from .binary_check import binary_problem, exit_status
from .models import FOLLOWING, MAX_CHECK_VALUES, TRACERS, TracedModel

HERE = Path(__file__).resolve().parent
GLUE = HERE / "glue"
CORE_SOURCES = ("pupu3_native_core.h",)
GLUE_SOURCE = {2: "pupu3_native_fmi2.c", 3: "pupu3_native_fmi3.c"}
PLATFORMS = {2: {"linux64": "linux64", "win64": "win64"}, 3: {"linux64": "x86_64-linux", "win64": "x86_64-windows"}}
"""FMI version -> pupu3's platform name -> the FMU's binaries folder."""
COMPILERS = {"linux64": ("gcc", "cc"), "win64": ("x86_64-w64-mingw32-gcc",)}
SUFFIX = {"linux64": ".so", "win64": ".dll"}
COMPILER_PACKAGES = {"linux64": "gcc libc6-dev", "win64": "gcc-mingw-w64-x86-64 binutils-mingw-w64-x86-64"}


def host_platform() -> str | None:
    """This machine's platform among :data:`PLATFORMS` (linux64, win64), or None."""
    import platform
    import sys

    if platform.machine().lower() not in ("x86_64", "amd64"):
        return None
    return "linux64" if sys.platform.startswith("linux") else "win64" if sys.platform == "win32" else None


class NativeBuildError(Pupu3Error):
    """A native FMU cannot be built here (a compiler is missing or failed): the message says which
    in one line; ``details`` holds the compiler's output, if any."""

    def __init__(self, message: str, details: str = ""):
        super().__init__(message)
        self.details = details


COMPILE_TIMEOUT = 600.0
"""[s] the longest one compile may take (the largest, the drive's C at -O2, takes about 10 s)."""


def compiler(platform: str) -> str | None:
    """The first C compiler on PATH for ``platform`` (linux64, win64), or None."""
    return next((found for name in COMPILERS[platform] if (found := shutil.which(name))), None)


def _require_compiler(platform: str) -> str:
    cc = compiler(platform)
    if cc is None:
        raise NativeBuildError(
            f"no C compiler for {platform}: the native FMUs need {' or '.join(COMPILERS[platform])} on PATH"
            f" (Debian: apt-get install {COMPILER_PACKAGES[platform]}); or leave {platform} out with --platforms")
    return cc


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _c_doubles(values) -> str:
    return "{" + ", ".join(repr(float(v)) for v in values) + "}" if values else "{0.0}"


def _renamed(function: ca.Function, name: str) -> ca.Function:
    symbols = function.sx_in()
    return ca.Function(name, symbols, function.call(symbols), function.name_in(), function.name_out())


def generate_sources(identifier: str, traced: TracedModel, variables: list[tuple[str, int, str, float]],
                     token: str, folder: Path, derivatives: bool = True) -> list[Path]:
    """Write the C of one native FMU into ``folder``: CasADi's model, its tables, the glue.

    ``variables`` are (name, value reference, causality, start) in the model description's
    order. Without ``derivatives`` the FMU has no directional derivatives (the glue refuses the
    call): what ``pupu3 cosim``'s cache builds, which never asks for them, in a third of the
    compiler's time. Returns the sources, headers included.
    """
    folder.mkdir(parents=True, exist_ok=True)
    functions = {role: _renamed(f, f"{identifier}_{role}") for role, f in traced.functions().items()}
    forward = ({role: _renamed(f, f"{identifier}_{role}") for role, f in traced.derivatives().items()}
               if derivatives else {})
    # without derivatives, each forward role a stand-in that fails: the glue refuses before calling one
    absent = "".join(f"#define MODEL_{role.upper()}_FWD(arg, res, iw, w, mem) 1\n"
                     for role in traced.functions() if role in FOLLOWING and not derivatives)
    for name, group in (("model", functions), ("derivatives", forward)):
        if not group:
            continue
        generator = ca.CodeGenerator(f"{identifier}_{name}.c", {"with_header": True, "casadi_int": "long long int"})
        for function in group.values():
            generator.add(function)
        generator.generate(str(folder) + "/")
    functions.update(forward)

    kinds = {"parameter": (0, traced.parameters), "input": (1, traced.inputs_names), "output": (2, traced.outputs)}
    by_name = {name: (vr, causality, start) for name, vr, causality, start in variables}
    for causality, (_, names) in kinds.items():
        listed = [name for name, _, c, _ in variables if c == causality]
        if listed != list(names):
            raise NativeBuildError(f"{identifier}: the traced model's {causality}s {list(names)} are not the Python"
                                   f" FMU's {listed}")
    count = max(vr for _, vr, _, _ in variables) + 2  # the last: FMI 3.0's independent variable, the time
    kind, index = [3] * (count - 1) + [4], [0] * count
    for code, names in kinds.values():
        for i, name in enumerate(names):
            vr = by_name[name][0]
            kind[vr], index[vr] = code, i

    def sizes(attribute):
        return max(getattr(f, attribute)() for f in functions.values())

    def strings(values):
        return "{" + ", ".join(_c_string(v) for v in values) + "}" if values else "{\"\"}"

    roles = "\n".join(f"#define MODEL_{role.upper()} {identifier}_{role}\n#define MODEL_{role.upper()}_N_IN {f.n_in()}"
                      for role, f in functions.items())
    header = f"""/* Generated by pupu3 {pupu3_model.__version__} (fmu_src/native/build.py) from the traced model. */
#ifndef PUPU3_NATIVE_MODEL_H
#define PUPU3_NATIVE_MODEL_H
#include "{identifier}_model.h"
{f'#include "{identifier}_derivatives.h"' if derivatives else ""}
#define MODEL_HAS_DERIVATIVES {int(derivatives)}
{absent}
#define MODEL_IDENTIFIER_STRING {_c_string(identifier)}
#define INSTANTIATION_TOKEN {_c_string(token)}
#define N_PARAMETERS {len(traced.parameters)}
#define N_INPUTS {len(traced.inputs_names)}
#define N_OUTPUTS {len(traced.outputs)}
#define N_STATES {traced.states}
#define N_CHECKS {len(traced.checks)}
#define N_PARAMETER_CHECKS {len(traced.parameter_checks)}
#define N_VR {count}
{roles}
#define MODEL_STEPPED {int(traced.stepped)}
#define N_INPUT_CHECKS {len(traced.input_checks)}
#define N_STEP_CHECKS {len(traced.step_checks)}
#define N_ANY_CHECKS {max(len(traced.checks), len(traced.parameter_checks), len(traced.input_checks),
                          len(traced.step_checks), 1)}
#define PIECE_SIZE {traced.piece_size}
#define MODEL_HAS_COUPLING {int(traced.coupling is not None)}
#define N_COUPLING_OUTPUTS {traced.coupling.size1_out(0) if traced.coupling is not None else 0}
#define COUPLING_STEP_INDEX {traced.coupling_step_index}
#define N_TOTALS {traced.piece.size1_out(1) if traced.stepped else 0}
#define MODEL_SZ_ARG {sizes("sz_arg")}
#define MODEL_SZ_RES {sizes("sz_res")}
#define MODEL_SZ_IW {sizes("sz_iw")}
#define MODEL_SZ_W {sizes("sz_w")}

static const double PARAMETER_START[] = {_c_doubles(by_name[n][2] for n in traced.parameters)};
static const double INPUT_START[] = {_c_doubles(by_name[n][2] for n in traced.inputs_names)};
static const char *const PARAMETER_NAME[] = {strings(traced.parameters)};
static const char *const INPUT_NAME[] = {strings(traced.inputs_names)};
static const char *const OUTPUT_NAME[] = {strings(traced.outputs)};
static const int VR_KIND[] = {{{", ".join(map(str, kind))}}};
static const int VR_INDEX[] = {{{", ".join(map(str, index))}}};
static const char *const CHECK_MESSAGE[] = {strings([c.message for c in traced.checks])};
static const int CHECK_STATUS[] = {{{", ".join(str(c.status) for c in traced.checks) or "0"}}};
static const char *const PARAMETER_CHECK_MESSAGE[] = {strings([c.message for c in traced.parameter_checks])};
static const char *const INPUT_CHECK_MESSAGE[] = {strings([c.message for c in traced.input_checks])};
static const char *const STEP_CHECK_MESSAGE[] = {strings([c.message for c in traced.step_checks])};
static const int STEP_CHECK_STATUS[] = {{{", ".join(str(c.status) for c in traced.step_checks) or "0"}}};
#endif
"""
    (folder / "pupu3_native_model.h").write_text(header)
    for name in (*CORE_SOURCES, *GLUE_SOURCE.values()):
        shutil.copy2(GLUE / name, folder / name)
    assert MAX_CHECK_VALUES == 4  # the core passes four values to each message
    return sorted(folder.iterdir())


def _stderr_summary(stderr: str, limit: int = 300) -> str:
    """One line from a compiler's stderr: its first error (gcc's most telling line; the rest
    often follows from it), else its last lines, else that it wrote nothing there."""
    lines = [line.strip() for line in stderr.splitlines() if line.strip()]
    if not lines:
        return "nothing on stderr"
    first_error = next((line for line in lines if "error" in line.lower()), None)
    text = first_error if first_error is not None else " / ".join(lines[-3:])
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _run_compiler(command: list[str], folder: Path, unrunnable: str, hung: str) -> subprocess.CompletedProcess:
    """Run the compiler in a process group of its own, so that a compiler that hangs (or the
    cc1 it started) is killed whole after :data:`COMPILE_TIMEOUT`, and so is one left running
    when the build is interrupted; NativeBuildError with ``unrunnable`` or ``hung`` otherwise."""
    import signal

    try:
        process = subprocess.Popen(command, cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                   errors="replace", start_new_session=hasattr(os, "killpg"))
    except OSError as error:  # not executable, a script without its interpreter: not a file pupu3 writes
        raise NativeBuildError(f"{unrunnable}: {error.strerror or error}") from None
    try:
        stdout, stderr = process.communicate(timeout=COMPILE_TIMEOUT)
    except BaseException as exc:  # the timeout, or Ctrl-C: nothing of the compiler outlives the build
        if hasattr(os, "killpg"):
            try:
                os.killpg(process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        else:
            process.kill()
        process.communicate()
        if isinstance(exc, subprocess.TimeoutExpired):
            raise NativeBuildError(hung) from None
        raise
    return subprocess.CompletedProcess(command, process.returncode, stdout, stderr)


def compile_binary(platform: str, folder: Path, fmi_version: int, out: Path) -> None:
    """Compile the sources in ``folder`` into the shared library ``out`` for ``platform``, and
    check what the compiler wrote (``binary_check.py``): it loads (here, for this machine's
    platform) or is the platform's library format, and exports every FMI function of
    ``fmi_version``. Raises NativeBuildError saying what went wrong.

    The derivatives (``*_derivatives.c``) are compiled first, without optimization, into an object
    beside ``out``: tens of thousands of lines of straight-line code for the drive, which gcc
    takes about 40 s over at -O2 and 5 s at -O0, run only when a host asks for derivatives."""
    cc = _require_compiler(platform)
    what = f"the native {out.stem} for {platform}"
    sources = [GLUE_SOURCE[fmi_version], *sorted(path.name for path in folder.glob("*_model.c"))]
    unoptimized = sorted(path.name for path in folder.glob("*_derivatives.c"))
    # run in the sources' folder with relative names: the compiler's messages then name
    # "pupu3_native_fmi2.c:12", as the FMU's sources/ has it, not a temporary folder
    flags = ["-std=c99", "-Wall", "-Wno-unused-parameter", "-Wno-unused-function", "-I.", f"-I{fmi_headers()}",
             "-DCASADI_SYMBOL_EXPORT="]
    flags += ["-fPIC", "-fvisibility=hidden"] if platform == "linux64" else []
    out.parent.mkdir(parents=True, exist_ok=True)
    objects = [os.path.relpath(out.parent / f"{Path(name).stem}.o", folder) for name in unoptimized]
    commands = [[cc, *flags, "-O0", "-c", "-o", obj, name] for obj, name in zip(objects, unoptimized, strict=True)]
    commands.append([cc, *flags, "-O2", "-shared", *([] if platform == "linux64" else ["-static-libgcc"]), "-o",
                     os.path.relpath(out, folder), *sources, *objects, "-lm"])
    for command in commands:
        done = _run_compiler(command, folder, f"{cc} could not be run to compile {what}",
                             f"{cc} did not finish compiling {what} within {COMPILE_TIMEOUT:g} s")
        if done.returncode != 0:
            raise NativeBuildError(f"{cc} failed to compile {what} ({exit_status(done.returncode)}):"
                                   f" {_stderr_summary(done.stderr)}", done.stderr)
    problem = binary_problem(out, platform, fmi_version, loadable=platform == host_platform())
    if problem is not None:
        raise NativeBuildError(f"{cc} failed to compile {what}: {problem}", done.stderr)


def _python_description(source: builder.FmuSource) -> ET.Element:
    """The Python FMU's completed model description (what ``pupu3 build-fmu`` writes)."""
    slave_class = builder._load_slave_class(source.script, source.model_name)
    instance = slave_class(instance_name="build", resources=str(source.script.parent))
    raw = ET.tostring(instance.to_xml(), encoding="UTF-8", xml_declaration=True)
    xml_text, _ = builder._complete_model_description(raw, slave_class, source)
    return ET.fromstring(xml_text)


def _variables(root: ET.Element) -> list[tuple[str, int, str, float]]:
    out = []
    for v in root.find("ModelVariables"):
        start = v.find("Real").get("start")
        out.append((v.get("name"), int(v.get("valueReference")), v.get("causality"),
                    float(start) if start is not None else 0.0))
    return out


def _fmi2_description(root: ET.Element, identifier: str, token: str, sources: list[str],
                      derivatives: bool = True) -> bytes:
    root.set("guid", token)
    root.set("generationTool", f"pupu3 {pupu3_model.__version__} build_fmu.py --native (CasADi {ca.__version__})")
    cosim = root.find("CoSimulation")
    for key in list(cosim.attrib):
        del cosim.attrib[key]
    cosim.attrib.update({"modelIdentifier": identifier, "needsExecutionTool": "false",
                         "canHandleVariableCommunicationStepSize": "true", "canInterpolateInputs": "false",
                         "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
                         "canGetAndSetFMUstate": "false", "canSerializeFMUstate": "false",
                         "providesDirectionalDerivative": "true" if derivatives else "false"})
    files = ET.SubElement(cosim, "SourceFiles")
    for name in sources:
        if name.endswith(".c") and name != GLUE_SOURCE[3]:
            ET.SubElement(files, "File", name=name)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _fmi3_description(root2: ET.Element, identifier: str, token: str, derivatives: bool = True) -> bytes:
    """The FMI 2.0 description's content in FMI 3.0's schema."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": root2.get("modelName"), "instantiationToken": token,
        "description": root2.get("description", ""), "author": root2.get("author", ""),
        "version": root2.get("version", ""), "copyright": root2.get("copyright", ""),
        "license": root2.get("license", ""),
        "generationTool": f"pupu3 {pupu3_model.__version__} build_fmu.py --native --fmi-version 3"
                          f" (CasADi {ca.__version__})",
        "generationDateAndTime": root2.get("generationDateAndTime"), "variableNamingConvention": "structured"})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": identifier, "needsExecutionTool": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canGetAndSetFMUState": "false", "canSerializeFMUState": "false",
        "providesDirectionalDerivatives": "true" if derivatives else "false",
        "providesAdjointDerivatives": "false", "canHandleVariableCommunicationStepSize": "true",
        "providesIntermediateUpdate": "false", "canReturnEarlyAfterIntermediateUpdate": "false",
        "hasEventMode": "false"})
    units = ET.SubElement(root, "UnitDefinitions")
    for unit in root2.find("UnitDefinitions"):
        units.append(unit)
    categories = ET.SubElement(root, "LogCategories")
    for category in root2.find("LogCategories"):
        categories.append(category)
    experiment = root2.find("DefaultExperiment")
    ET.SubElement(root, "DefaultExperiment", dict(experiment.attrib))
    variables = ET.SubElement(root, "ModelVariables")
    variables2 = list(root2.find("ModelVariables"))
    for v in variables2:
        real = v.find("Real")
        attributes = {"name": v.get("name"), "valueReference": v.get("valueReference"),
                      "description": v.get("description", ""), "causality": v.get("causality"),
                      "variability": v.get("variability")}
        if v.get("initial"):
            attributes["initial"] = v.get("initial")
        if real.get("start") is not None:
            attributes["start"] = real.get("start")
        attributes["unit"] = real.get("unit")
        ET.SubElement(variables, "Float64", attributes)
    time_reference = str(max(int(v.get("valueReference")) for v in variables2) + 1)  # as the C tables have it
    ET.SubElement(variables, "Float64", {"name": "time", "valueReference": time_reference, "causality": "independent",
                                         "variability": "continuous", "description": "simulation time", "unit": "s"})
    if not any(unit.get("name") == "s" for unit in units):
        ET.SubElement(ET.SubElement(units, "Unit", name="s"), "BaseUnit", s="1")
    structure = ET.SubElement(root, "ModelStructure")
    references = [v.get("valueReference") for v in variables2]  # FMI 3.0 names variables by reference
    for kind, tag in (("Outputs", "Output"), ("InitialUnknowns", "InitialUnknown")):
        for unknown in root2.find("ModelStructure").find(kind):
            attributes = {"valueReference": references[int(unknown.get("index")) - 1]}
            dependencies = unknown.get("dependencies", "").split()
            attributes["dependencies"] = " ".join(references[int(d) - 1] for d in dependencies)
            if dependencies:
                attributes["dependenciesKind"] = " ".join(["dependent"] * len(dependencies))
            ET.SubElement(structure, tag, attributes)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _build_description(identifier: str, sources: list[str]) -> bytes:
    """FMI 3.0's sources/buildDescription.xml."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = ET.SubElement(root, "BuildConfiguration", modelIdentifier=identifier)
    files = ET.SubElement(configuration, "SourceFileSet", language="C99")
    for name in sources:
        if name.endswith(".c") and name != GLUE_SOURCE[2]:
            ET.SubElement(files, "SourceFile", name=name)
    ET.SubElement(configuration, "Library", name="m")  # libm on Linux; a Windows tool links it anyway
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _documentation(source: builder.FmuSource, root: ET.Element, fmi_version: int, platforms: list[str]) -> str:
    variables = [(v.get("name"), v.get("causality"), v.find("Real").get("unit") or "", v.get("description", ""))
                 for v in root.find("ModelVariables")]
    behaviour = re.sub(r"\(bundled in the FMU's resources\)", "(generated as C from it)",
                       builder.ast.get_docstring(builder.ast.parse(source.script.read_text())) or "")
    needs = (f"<p>Nothing: the binaries ({', '.join(platforms)}) are self-contained C (the C library and libm"
             " only); no Python. The sources are included for other platforms.</p>")
    return builder.documentation_page(
        source, variables, f"Built by pupu3 {pupu3_model.__version__} as native C: FMI {fmi_version}.0 co-simulation,"
        f" generated with CasADi {ca.__version__} from pupu3's Python model.", needs, behaviour)


def build_native_fmu(source: builder.FmuSource, out_dir: Path, fmi_version: int = 2,
                     platforms: tuple[str, ...] = ("linux64", "win64")) -> Path:
    """Build the native ``source`` FMU into ``out_dir`` (replacing an older one atomically)."""
    return build_native_fmus([source], out_dir, fmi_version, platforms)[0]


def build_native_fmus(sources: list[builder.FmuSource], out_dir: str | Path, fmi_version: int = 2,
                      platforms: tuple[str, ...] = ("linux64", "win64"), derivatives: bool = True) -> list[Path]:
    """Build the native ``sources`` FMUs into ``out_dir``, all replacing the older ones or none.

    The models are traced and generated one after the other (CasADi in one thread), then every
    binary is compiled at once, one compiler process per core: the compiler is most of the time.
    Each binary is checked as it is compiled (:func:`compile_binary`); the FMUs are packed into
    ``out_dir`` (``staging.py``) only once every one has passed, so a failed build, whatever its
    cause, leaves ``out_dir`` as it was and a folder it would have made unmade.
    """
    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    for source in sources:
        if source.model_name not in TRACERS:
            raise NativeBuildError(f"{source.model_name} has no native build yet (native: {', '.join(TRACERS)})")
    for platform in platforms:  # before any work: say at once which compiler is missing
        _require_compiler(platform)
    out_dir = Path(out_dir)
    names = [f"{source.model_name}.fmu" for source in sources]
    check_targets(out_dir, names)  # before any work, as the compilers are
    with scratch_folder("pupu3_native_", out_dir) as scratch:
        jobs, prepared = [], []
        for source in sources:
            identifier = source.model_name
            folder = scratch / identifier
            root2 = _python_description(source)
            token = "{" + str(uuid.uuid4()) + "}"
            generated = generate_sources(identifier, TRACERS[identifier](), _variables(root2), token,
                                         folder / "sources", derivatives)
            binaries = {platform: folder / PLATFORMS[fmi_version][platform] / f"{identifier}{SUFFIX[platform]}"
                        for platform in platforms}
            jobs += [(platform, folder / "sources", binary) for platform, binary in binaries.items()]
            prepared.append((source, root2, token, generated, binaries, derivatives))
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            compiling = [pool.submit(compile_binary, platform, folder, fmi_version, binary)
                         for platform, folder, binary in jobs]
            try:
                for done in compiling:
                    done.result()
            except BaseException:  # the build has failed: the compilers not started yet need not run
                for waiting in compiling:
                    waiting.cancel()
                raise
        # every binary compiled and checked: only now is the user's folder touched, all or nothing
        with staged_folder(out_dir, names) as stage:
            for item, name in zip(prepared, names, strict=True):
                with stage.file(name) as destination:
                    _package(*item, fmi_version=fmi_version, destination=destination)
    return [out_dir / name for name in names]


def _package(source: builder.FmuSource, root2: ET.Element, token: str, generated: list[Path],
             binaries: dict[str, Path], derivatives: bool, fmi_version: int, destination: Path) -> None:
    """Pack one native FMU into the file ``destination``."""
    identifier = source.model_name
    names = [path.name for path in generated]
    with zipfile.ZipFile(destination, "w", zipfile.ZIP_DEFLATED) as fmu:
        for platform, binary in binaries.items():
            fmu.write(binary, f"binaries/{PLATFORMS[fmi_version][platform]}/{binary.name}")
        for path in generated:
            if path.name in GLUE_SOURCE.values() and path.name != GLUE_SOURCE[fmi_version]:
                continue  # the other FMI version's glue
            fmu.write(path, f"sources/{path.name}")
        if fmi_version == 2:
            description = _fmi2_description(root2, identifier, token, names, derivatives)
        else:
            description = _fmi3_description(root2, identifier, token, derivatives)
            fmu.writestr("sources/buildDescription.xml", _build_description(identifier, names))
        fmu.writestr("modelDescription.xml", description)
        fmu.writestr("documentation/index.html", _documentation(source, root2, fmi_version, list(binaries)))


def build_native_all(out_dir: str | Path, fmi_version: int = 2,
                     platforms: tuple[str, ...] = ("linux64", "win64"), derivatives: bool = True) -> list[Path]:
    """Build every FMU that has a native build (with directional derivatives unless told not
    to: :func:`generate_sources`); returns their paths."""
    return build_native_fmus([source for source in builder.FMUS if source.model_name in TRACERS], out_dir,
                             fmi_version, platforms, derivatives)
