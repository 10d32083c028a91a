"""The FMI guard's shipped binaries are built from its source, and build cleanly (fmu_src/guard)."""

from __future__ import annotations

import re
import shutil
import subprocess
import zipfile

import pytest

from fmu_src.guard import build

FMI2_FUNCTIONS = (
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate", "fmi2FreeInstance",
    "fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
    "fmi2Reset", "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal",
    "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
    "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives",
    "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus", "fmi2GetStringStatus",
)


@pytest.mark.parametrize("platform", sorted(build.LIBRARY))
def test_the_shipped_binary_was_built_from_the_current_source(platform):
    binary = build.BINARIES / platform / build.LIBRARY[platform]
    assert build.embedded_hash(binary) == build.source_hash(), (
        f"{binary} is stale: run python -m fmu_src.guard.build")


@pytest.mark.parametrize("platform", sorted(build.LIBRARY))
def test_the_guard_compiles_without_a_warning_and_exports_fmi2(platform, tmp_path):
    if build.compiler(platform) is None:
        pytest.skip(f"no compiler for {platform} here ({', '.join(build.COMPILERS[platform])})")
    out = tmp_path / build.LIBRARY[platform]
    diagnostics = build.compile_guard(platform, out)
    assert "warning" not in diagnostics, diagnostics
    if platform == "linux64":
        symbols = subprocess.run(["nm", "-D", "--defined-only", str(out)], capture_output=True, text=True,
                                 check=True).stdout
    else:
        objdump = shutil.which("x86_64-w64-mingw32-objdump")
        if objdump is None:
            pytest.skip("no x86_64-w64-mingw32-objdump to read the export table")
        symbols = subprocess.run([objdump, "-p", str(out)], capture_output=True, text=True, check=True).stdout
    exported = set(re.findall(r"\b(fmi2\w+)\b", symbols))
    assert set(FMI2_FUNCTIONS) <= exported
    assert "finalizePythonInterpreter" in symbols


def test_every_fmu_loads_the_guard_in_front_of_pythonfmu(fmu_dir):
    for fmu in sorted(fmu_dir.glob("*.fmu")):
        with zipfile.ZipFile(fmu) as archive:
            names = set(archive.namelist())
            model = fmu.stem
            for platform, suffix in (("linux64", ".so"), ("win64", ".dll")):
                assert f"binaries/{platform}/{model}_pythonfmu{suffix}" in names
                front = archive.read(f"binaries/{platform}/{model}{suffix}")
                assert front == (build.BINARIES / platform / build.LIBRARY[platform]).read_bytes()
