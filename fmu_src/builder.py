"""Build the project's FMUs with pythonfmu and complete what pythonfmu leaves out.

pythonfmu writes a minimal modelDescription.xml. The build adds what an importing tool needs to
trust the FMU: UnitDefinitions and a unit on every Real, ModelStructure with each output's
dependencies (Outputs and InitialUnknowns), generation metadata, start values at full precision,
and a ``documentation/`` folder stating what the importing machine needs. ``pupu3_model`` (and
``motor_models`` where a slave uses it) is bundled in the FMU's resources, so the FMU runs where
only Python and numpy are installed.
"""

from __future__ import annotations

import ast
import html
import importlib.util
import platform
import shutil
import sys
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import motor_models
import pupu3_model
from pupu3_model.quantities import quantity

from .guard.build import BINARIES as GUARD_BINARIES
from .guard.build import LIBRARY
from .staging import scratch_folder, staged_folder

HERE = Path(__file__).resolve().parent
SHARED_SLAVE = HERE / "pupu3_slave.py"
"""The slaves' shared base class (bundled next to each slave script in the FMU's resources)."""
ROOT_PACKAGES = {"pupu3_model": Path(pupu3_model.__file__).resolve().parent,
                 "motor_models": Path(motor_models.__file__).resolve().parent}


@dataclass(frozen=True)
class FmuSource:
    """One FMU: its slave script and the project packages it needs bundled."""

    model_name: str
    script: Path
    packages: tuple[str, ...]
    summary: str


FMUS: tuple[FmuSource, ...] = (
    FmuSource("PUPU3InverseDynamics", HERE / "pupu3_inverse_dynamics_fmu.py", ("pupu3_model",),
              "Inverse dynamics of the 3-PUU robot: platform motion in, nut motion and actuator/joint forces out."),
    FmuSource("PUPU3Mechanics", HERE / "pupu3_mechanics_fmu.py", ("pupu3_model",),
              "The 3-PUU robot in actuator space: nut motions in; platform pose, the forces of that actual motion,"
              " the mass matrix M and the bias h (f10 = M lambda_ddot + h) out."),
    FmuSource("LeadScrewDrive", HERE / "pupu3_lead_screw_drive_fmu.py", ("pupu3_model", "motor_models"),
              "One actuator: DC motor, gear and lead screw; terminal voltage and nut force in, nut motion,"
              " current, torque, speed, powers and winding temperature out."),
)

# SI base-unit exponents of every unit the FMUs use
_BASE_UNITS: dict[str, dict[str, int]] = {
    "s": {"s": 1}, "m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
    "kg": {"kg": 1}, "N": {"kg": 1, "m": 1, "s": -2}, "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1}, "rad/s2": {"rad": 1, "s": -2}, "kg.m2": {"kg": 1, "m": 2},
    "N.m": {"kg": 1, "m": 2, "s": -2}, "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1}, "A": {"A": 1}, "Ohm": {"kg": 1, "m": 2, "s": -3, "A": -2},
    "H": {"kg": 1, "m": 2, "s": -2, "A": -2}, "W": {"kg": 1, "m": 2, "s": -3}, "J": {"kg": 1, "m": 2, "s": -2},
    "K": {"K": 1}, "K/W": {"K": 1, "kg": -1, "m": -2, "s": 3}, "1": {}, "1/K": {"K": -1},
    "N.m/A": {"kg": 1, "m": 2, "s": -2, "A": -1}, "V.s/rad": {"kg": 1, "m": 2, "s": -2, "A": -1, "rad": -1},
    "degC": {"K": 1, "offset": 273.15},
    "m/(s2.V)": {"kg": -1, "m": -1, "s": 1, "A": 1}, "m/(s2.N)": {"kg": -1}, "m/(s2.A)": {"m": 1, "s": -2, "A": -1},
    "V/A": {"kg": 1, "m": 2, "s": -3, "A": -2}, "Hz": {"s": -1},
}


def _load_slave_class(script: Path, model_name: str):
    spec = importlib.util.spec_from_file_location(f"_pupu3_build_{script.stem}", script)
    module = importlib.util.module_from_spec(spec)
    modules = set(sys.modules)
    sys.path.insert(0, str(SHARED_SLAVE.parent))  # the slave imports its base as the FMU will: top level
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(SHARED_SLAVE.parent))
        _forget_checkout_modules(modules)
    return getattr(module, model_name)


def _forget_checkout_modules(before: set[str], script: Path | None = None) -> None:
    """Drop the modules imported since ``before`` from this folder (the slave scripts and their
    base): an FMU loaded later in the same process must import the ones it carries."""
    for name in set(sys.modules) - before:
        module_file = getattr(sys.modules[name], "__file__", None) or ""
        if (script is not None and name == script.stem) or Path(module_file).parent == HERE:
            del sys.modules[name]


def documentation_page(source: FmuSource, variables: list[tuple[str, str, str, str]], built_by: str,
                       needs: str, behaviour: str | None = None) -> str:
    """The FMU's ``documentation/index.html``: what it is, what the importing machine ``needs``
    (HTML), the slave's behaviour (its docstring unless given) and the variables (name,
    causality, unit, description)."""
    rows = "\n".join(
        f"<tr><td><code>{html.escape(name)}</code></td><td>{causality}</td><td>{html.escape(unit)}</td>"
        f"<td>{html.escape(text)}</td></tr>" for name, causality, unit, text in variables)
    if behaviour is None:
        behaviour = ast.get_docstring(ast.parse(source.script.read_text())) or ""
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{source.model_name}</title></head>
<body>
<h1>{source.model_name}</h1>
<p>{html.escape(source.summary)} {built_by}</p>
<h2>What the importing machine needs</h2>
{needs}
<h2>Behaviour</h2>
<pre>{html.escape(behaviour)}</pre>
<p>Frames and signs: base frame with z0 pointing down (gravity +g z0); legs A, B, C at 0, +120, -120 deg;
f10 and f_load along +z1 (positive pushes the nut up its rail), f21..f54 the components along the joint
axes of the force body k-1 exerts on body k. Units are SI; temperatures in degC.</p>
<h2>Variables</h2>
<table border="1" cellpadding="3">
<tr><th>name</th><th>causality</th><th>unit</th><th>description</th></tr>
{rows}
</table>
</body></html>
"""


def _documentation(source: FmuSource, variables: list[tuple[str, str, str, str]],
                   folder: Path) -> None:
    python = f"{sys.version_info.major}.{sys.version_info.minor}"
    needs = f"""<ul>
<li>CPython {python} (the version this FMU was built with; the slave is Python code run by the
embedded interpreter) with <code>numpy</code> installed. pupu3's own code is bundled in
<code>resources/</code>: the pupu3 project need not be installed.</li>
<li>A Python host (fmpy, libcosimpy, a Python script) already has the interpreter. A non-Python
host (a Modelica or Simulink tool) on Linux must make <code>libpython{python}.so</code> available to the
FMU, for example by starting the tool with <code>LD_PRELOAD=/path/to/libpython{python}.so</code>; on
Windows, <code>python{python.replace('.', '')}.dll</code> must be on the PATH.</li>
<li>Binaries are included for linux64 and win64 ({platform.system()} built this one).</li>
</ul>"""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "index.html").write_text(documentation_page(
        source, variables, f"Built by pupu3 {pupu3_model.__version__} with PythonFMU.", needs))


def _complete_model_description(xml_text: bytes, slave_class, source: FmuSource) -> tuple[bytes, list]:
    """Units, dependencies, metadata and full-precision start values; returns XML and variables."""
    root = ET.fromstring(xml_text)
    root.set("generationTool", f"pupu3 {pupu3_model.__version__} build_fmu.py ({root.get('generationTool')})")
    root.set("copyright", "pupu3 developers")
    variables = root.find("ModelVariables").findall("ScalarVariable")
    index = {v.get("name"): i + 1 for i, v in enumerate(variables)}
    used_units = set()
    listing = []
    instance = slave_class(instance_name="build", resources=str(source.script.parent))
    for variable in variables:
        name = variable.get("name")
        entry = quantity(name)
        unit, text = entry.unit, entry.description
        real = variable.find("Real")
        real.set("unit", unit)
        used_units.add(unit)
        if not variable.get("description"):
            variable.set("description", text)
        if "start" in real.attrib:  # pythonfmu writes 16 digits; 17 round-trip every double
            value = instance.get_real([int(variable.get("valueReference"))])[0]
            real.set("start", repr(float(value)))
        listing.append((name, variable.get("causality"), unit, variable.get("description")))

    units = ET.Element("UnitDefinitions")
    for unit in sorted(used_units):
        element = ET.SubElement(units, "Unit", name=unit)
        ET.SubElement(element, "BaseUnit", {k: str(v) for k, v in _BASE_UNITS[unit].items()})
    root.insert(list(root).index(root.find("CoSimulation")) + 1, units)

    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    parameters = [v.get("name") for v in variables if v.get("causality") == "parameter"]
    outputs = ET.SubElement(structure, "Outputs")
    initial = ET.SubElement(structure, "InitialUnknowns")
    for variable in variables:
        if variable.get("causality") != "output":
            continue
        name = variable.get("name")
        direct = sorted(index[d] for d in slave_class.dependencies[name])
        ET.SubElement(outputs, "Unknown", index=str(index[name]), dependencies=" ".join(map(str, direct)),
                      dependenciesKind=" ".join(["dependent"] * len(direct)))  # "" means: no input
        # at initialization the parameters (initial="exact") count too
        at_start = sorted(direct + [index[p] for p in parameters])
        ET.SubElement(initial, "Unknown", index=str(index[name]), dependencies=" ".join(map(str, at_start)),
                      dependenciesKind=" ".join(["dependent"] * len(at_start)))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True), listing


def _guarded_binary(member: str, model_identifier: str) -> tuple[str, Path] | None:
    """For PythonFMU's binary ``binaries/<platform>/<id>.<ext>``: its new name and the guard's file."""
    parts = member.split("/")
    if len(parts) != 3 or parts[0] != "binaries" or Path(parts[2]).stem != model_identifier:
        return None
    platform, suffix = parts[1], Path(parts[2]).suffix
    guard = GUARD_BINARIES / platform / LIBRARY.get(platform, "")
    if platform not in LIBRARY or not guard.is_file():
        raise RuntimeError(f"no pupu3 FMI guard for {platform} in {GUARD_BINARIES} (python -m fmu_src.guard.build)")
    return f"binaries/{platform}/{model_identifier}_pythonfmu{suffix}", guard


def _build_isolated(script: Path, dest: Path, project_files: list[Path]) -> Path:
    """pythonfmu's ``FmuBuilder.build_FMU``, leaving ``sys.path`` and ``sys.modules`` as they were.

    pythonfmu puts the script's folder on ``sys.path`` for good (its ``not in`` test compares a
    Path with strings) and keeps the slave module it imported; an FMU loaded later in the same
    process would then import the checkout's slave instead of the one it carries.
    """
    from pythonfmu import FmuBuilder

    path, modules = list(sys.path), set(sys.modules)
    try:
        return FmuBuilder.build_FMU(script, dest=dest, project_files=project_files, documentation_folder=None)
    finally:
        sys.path[:] = path
        _forget_checkout_modules(modules, script)


GUID_RESOURCE = "resources/pupu3_guid.txt"
"""The FMU's GUID as a file of its own, for the FMI guard (fmu_src/guard) to check a host's against."""


def _build_raw(source: FmuSource, scratch: Path) -> tuple[Path, bytes, Path]:
    """Build ``source`` with pythonfmu in ``scratch`` and complete its description; returns the
    raw FMU, the completed modelDescription.xml and the documentation folder."""
    slave_class = _load_slave_class(source.script, source.model_name)
    # stage the bundled packages without caches, so the FMU carries sources only
    staged = []
    for package in source.packages:
        target = scratch / "packages" / package
        shutil.copytree(ROOT_PACKAGES[package], target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        staged.append(target)
    staged.append(SHARED_SLAVE)  # the base class every slave script imports
    raw = _build_isolated(source.script, scratch / "raw", staged)
    with zipfile.ZipFile(raw) as archive:
        xml_text, listing = _complete_model_description(archive.read("modelDescription.xml"), slave_class, source)
    _documentation(source, listing, scratch / "documentation")
    return raw, xml_text, scratch / "documentation"


def _pack(source: FmuSource, raw: Path, xml_text: bytes, documentation: Path, destination: Path) -> None:
    """Write the completed FMU to ``destination``: the raw one's files, the guard in front of
    PythonFMU's binary, the completed description and the documentation."""
    with zipfile.ZipFile(raw) as archive, zipfile.ZipFile(destination, "w", zipfile.ZIP_DEFLATED) as fmu:
        for item in archive.infolist():
            if item.filename == "modelDescription.xml":
                continue
            guarded = _guarded_binary(item.filename, source.model_name)
            if guarded is None:
                fmu.writestr(item, archive.read(item.filename))
            else:  # PythonFMU's binary moves aside; the guard takes its name (fmu_src/guard)
                inner_name, guard = guarded
                fmu.writestr(inner_name, archive.read(item.filename))
                fmu.write(guard, item.filename)
        fmu.writestr("modelDescription.xml", xml_text)
        # the guard compares a host's fmuGUID with it; resources/ is unpacked by every host
        # (PythonFMU needs it), modelDescription.xml not always (fmpy's simulate_fmu skips it)
        fmu.writestr(GUID_RESOURCE, ET.fromstring(xml_text).get("guid"))
        for document in sorted(documentation.iterdir()):
            fmu.write(document, f"documentation/{document.name}")


def build_fmus(sources: Iterable[FmuSource], out_dir: str | Path) -> list[Path]:
    """Build the ``sources`` FMUs into ``out_dir``; returns their paths.

    All or nothing (``staging.py``): each FMU is written under a temporary name of its own in
    ``out_dir`` and replaces the older one only once every FMU is written; a build that fails
    leaves ``out_dir`` as it was (a folder it made is removed).
    """
    out_dir, sources = Path(out_dir), list(sources)
    names = [f"{source.model_name}.fmu" for source in sources]
    with staged_folder(out_dir, names) as stage, scratch_folder("pupu3_fmu_", out_dir) as scratch:
        for source, name in zip(sources, names, strict=True):
            built = _build_raw(source, scratch / source.model_name)
            with stage.file(name) as destination:  # only the writing of the FMU itself
                _pack(source, *built, destination)
    return [out_dir / name for name in names]


def build_fmu(source: FmuSource, out_dir: str | Path) -> Path:
    """Build one FMU into ``out_dir`` (replacing an older one atomically); returns its path."""
    return build_fmus([source], out_dir)[0]


def build_all(out_dir: str | Path = Path("build") / "fmu") -> list[Path]:
    """Build every FMU of the project into ``out_dir``, all or none; returns their paths."""
    return build_fmus(FMUS, out_dir)
