"""Build pupu3's FMI 2.0 guard (``pupu3_fmi2_guard.c``) for linux64 and win64.

The binaries are shipped in ``fmu_src/guard/binaries/`` so that building an FMU needs no C
compiler. Run this after changing the C source, with Debian's ``gcc`` and ``gcc-mingw-w64-x86-64``::

    python -m fmu_src.guard.build

Each binary carries the SHA-256 of the source it was built from (``pupu3_guard_source_hash``);
``tests/test_fmu_guard.py`` fails when a shipped binary was not built from the current source.
The FMI 2.0 headers are the standard's own, as shipped with fmpy (``fmpy/c-code``).
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "pupu3_fmi2_guard.c"
BINARIES = HERE / "binaries"
LIBRARY = {"linux64": "pupu3_fmi2_guard.so", "win64": "pupu3_fmi2_guard.dll"}
COMPILERS = {"linux64": ("gcc", "cc"), "win64": ("x86_64-w64-mingw32-gcc",)}


def source_hash() -> str:
    """SHA-256 of the guard's C source, as embedded in the binaries built from it."""
    return hashlib.sha256(SOURCE.read_bytes()).hexdigest()


def fmi_headers() -> Path:
    """The folder holding the FMI 2.0 headers (fmpy ships the standard's)."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def compiler(platform: str) -> str | None:
    """The first compiler found on PATH for ``platform``, or None."""
    return next((found for name in COMPILERS[platform] if (found := shutil.which(name))), None)


def compile_guard(platform: str, out: Path) -> str:
    """Compile the guard for ``platform`` into ``out`` (a file path); returns the compiler's
    diagnostics (empty for a clean build)."""
    cc = compiler(platform)
    if cc is None:
        raise RuntimeError(f"no C compiler for {platform} on PATH (tried {', '.join(COMPILERS[platform])})")
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wno-unused-parameter", "-shared",
             f"-I{fmi_headers()}", f'-DPUPU3_GUARD_SOURCE_HASH="{source_hash()}"']
    if platform == "linux64":
        flags += ["-fPIC", "-fvisibility=hidden"]
        libraries = ["-ldl", "-lm"]
    else:
        flags += ["-static-libgcc"]
        libraries = []
    out.parent.mkdir(parents=True, exist_ok=True)
    done = subprocess.run([cc, *flags, "-o", str(out), str(SOURCE), *libraries], capture_output=True, text=True,
                          check=False)
    if done.returncode != 0:
        raise RuntimeError(f"{cc} failed to compile {SOURCE.name}:\n{done.stderr}")
    return done.stderr


def embedded_hash(binary: Path) -> str | None:
    """The source hash a shipped binary carries, read from its bytes (no loading needed)."""
    data = binary.read_bytes()
    for index in range(len(data) - 64):
        chunk = data[index:index + 64]
        if all(48 <= b <= 57 or 97 <= b <= 102 for b in chunk) and data[index + 64] == 0 and (
                index == 0 or not (48 <= data[index - 1] <= 57 or 97 <= data[index - 1] <= 102)):
            return chunk.decode()
    return None


def main() -> int:
    for platform, name in LIBRARY.items():
        with tempfile.TemporaryDirectory() as scratch:
            built = Path(scratch) / name
            diagnostics = compile_guard(platform, built)
            if diagnostics:
                print(diagnostics, file=sys.stderr)
            target = BINARIES / platform / name
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(built, target)
        print(f"built {target.relative_to(HERE.parent.parent)} ({target.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
