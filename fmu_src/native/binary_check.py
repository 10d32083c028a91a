"""Whether a binary a compiler wrote is one a native FMU can carry.

A compiler can exit 0 and still leave no file, or a file that is no shared library (a broken
toolchain, a wrapper script, a full disk it did not report). The native build
(:func:`fmu_src.native.build.compile_binary`) checks every binary before it packs anything:

- **This machine's platform** (linux64 here): the library is loaded with ``ctypes`` in a child
  process (a library that crashes as it loads, as a truncated one can with SIGBUS, takes only
  the child with it, and the build's own process keeps no copy mapped), and every FMI function
  of its version is looked up in it. Loading proves what a host needs: the format, the
  architecture and the libraries it depends on. The file is then read as below as well, since
  the loader maps only what it needs and a file cut short after that still loads.
- **Another platform** (the cross-compiled win64 DLL on Linux): it cannot be loaded here, so
  its file is read: a PE32+ x86-64 DLL, as long as its sections say, whose export directory
  names every FMI function (parsed here in Python, so no ``objdump`` is needed). A linux64
  library is read the same way, as an ELF64 x86-64 shared object whose dynamic symbol table
  defines them.

The functions a binary must export are those the glue (``glue/pupu3_native_fmi2.c``,
``glue/pupu3_native_fmi3.c``) defines: every function the standard's header declares (fmpy's
``c-code/fmi2Functions.h``, ``fmi3Functions.h``, the ones the glue is compiled against), less,
for FMI 2.0, the model-exchange ones a co-simulation FMU 2.0 leaves out.
"""

from __future__ import annotations

import functools
import re
import signal
import struct
import subprocess
import sys
from pathlib import Path

from ..guard.build import fmi_headers

FMI2_MODEL_EXCHANGE_ONLY = frozenset(f"fmi2{name}" for name in (
    "EnterEventMode", "NewDiscreteStates", "EnterContinuousTimeMode", "CompletedIntegratorStep", "SetTime",
    "SetContinuousStates", "GetDerivatives", "GetEventIndicators", "GetContinuousStates",
    "GetNominalsOfContinuousStates"))
"""The FMI 2.0 functions the FMI 2.0 glue, a co-simulation FMU, does not define."""

CORE_FUNCTIONS = {2: ("fmi2Instantiate", "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2GetReal", "fmi2SetReal",
                      "fmi2DoStep"),
                  3: ("fmi3InstantiateCoSimulation", "fmi3FreeInstance", "fmi3EnterInitializationMode",
                      "fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep")}
"""Functions every binary of each version must export whatever the header says (a header that
could not be read must not make the check vacuous)."""

LOAD_TIMEOUT = 120.0
"""Seconds the child process may take to load a library and look its functions up."""

# Run by a child interpreter (-I -S: no site packages, no PYTHON* variables; ctypes is stdlib).
_LOAD_CHILD = """
import ctypes, sys
try:
    library = ctypes.CDLL(sys.argv[1])
except OSError as error:
    print(error)
    sys.exit(3)
print(" ".join(name for name in sys.argv[2:] if not hasattr(library, name)))
"""


@functools.cache
def required_functions(fmi_version: int) -> tuple[str, ...]:
    """The FMI functions a native binary of ``fmi_version`` (2 or 3) must export, sorted."""
    header = (fmi_headers() / f"fmi{fmi_version}Functions.h").read_text()
    declared = set(re.findall(rf"FMI{fmi_version}_Export\s+fmi{fmi_version}\w+TYPE\s+(fmi{fmi_version}\w+)\s*;",
                              header))
    if fmi_version == 2:
        declared -= FMI2_MODEL_EXCHANGE_ONLY
    return tuple(sorted(declared | set(CORE_FUNCTIONS[fmi_version])))


def binary_problem(path: Path, platform: str, fmi_version: int, loadable: bool) -> str | None:
    """None when ``path`` is a ``platform`` binary (linux64, win64) exporting every function of
    ``fmi_version``; otherwise what is wrong with it, in words, naming no path. ``loadable``: the
    binary is for this machine, so it is loaded rather than read."""
    if not path.is_file():
        return "it exited 0 but wrote no file"
    names = required_functions(fmi_version)
    if loadable:
        problem = _load_problem(path, names)
        if problem is not None:
            return problem
        # and read it too: the loader maps only what it needs, so a file cut short after its
        # loadable part still loads
    data = path.read_bytes()
    try:
        exported = pe_exports(data) if platform == "win64" else elf_exports(data)
    except ValueError as error:
        return f"it wrote a file that is not a {platform} shared library: {error}"
    return _missing(names, exported)


def _missing(names: tuple[str, ...], exported: set[str]) -> str | None:
    missing = [name for name in names if name not in exported]
    if not missing:
        return None
    shown = ", ".join(missing[:5]) + (f" and {len(missing) - 5} more" if len(missing) > 5 else "")
    return f"it wrote a library that does not export {shown}"


def exit_status(code: int) -> str:
    """A child process's return code in words: its exit status, or the signal that killed it."""
    if code < 0:  # subprocess's way of saying a POSIX signal ended it
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


def _load_problem(path: Path, names: tuple[str, ...]) -> str | None:
    try:
        done = subprocess.run([sys.executable, "-I", "-S", "-c", _LOAD_CHILD, str(path.resolve()), *names],
                              capture_output=True, text=True, errors="replace", timeout=LOAD_TIMEOUT, check=False)
    except subprocess.TimeoutExpired:
        return f"it wrote a file that does not load: loading it took more than {LOAD_TIMEOUT:g} s"
    if done.returncode == 3:  # the loader's own message, without the temporary path it starts with
        reason = done.stdout.strip().replace(f"{path.resolve()}: ", "").replace(str(path.resolve()), "the file")
        return f"it wrote a file that does not load: {reason or 'the loader gave no reason'}"
    if done.returncode != 0:  # a library whose initialisers crash takes the child with it
        return ("it wrote a file that does not load: loading it ended the checking process"
                f" ({exit_status(done.returncode)})")
    missing = done.stdout.split()
    return _missing(names, set(names) - set(missing))


def _unpack(layout: str, data: bytes, offset: int) -> tuple:
    try:
        return struct.unpack_from(layout, data, offset)
    except struct.error:
        raise ValueError(f"it ends early (a field at byte {offset} of its {len(data)})") from None


def _c_string(data: bytes, offset: int) -> str:
    end = data.find(b"\0", offset)
    if offset >= len(data) or end < 0:
        raise ValueError(f"a name runs past the end of the file (at byte {offset})")
    return data[offset:end].decode("ascii", errors="replace")


def pe_exports(data: bytes) -> set[str]:
    """The names a PE32+ x86-64 DLL exports (its export directory); ValueError if it is none.

    Layout: the DOS header's ``e_lfanew`` (0x3c) points at ``PE\\0\\0``, the COFF header (machine,
    section count, optional header size, characteristics), the PE32+ optional header whose first
    data directory is the export table, then the section table that maps its RVAs to file offsets.
    """
    if data[:2] != b"MZ":
        raise ValueError("no DOS header (MZ)")
    (pe,) = _unpack("<I", data, 0x3C)
    if data[pe:pe + 4] != b"PE\0\0":
        raise ValueError("no PE signature")
    machine, sections, optional_size, characteristics = (*_unpack("<HH", data, pe + 4),
                                                         *_unpack("<HH", data, pe + 20))
    if machine != 0x8664:
        raise ValueError(f"machine 0x{machine:04x}, not x86-64 (0x8664)")
    if not characteristics & 0x2000:
        raise ValueError("an executable, not a DLL")
    optional = pe + 24
    (magic,) = _unpack("<H", data, optional)
    if magic != 0x20B:
        raise ValueError(f"optional header magic 0x{magic:x}, not PE32+ (0x20b)")
    (directories,) = _unpack("<I", data, optional + 108)
    export_rva, export_size = _unpack("<II", data, optional + 112) if directories > 0 else (0, 0)
    if export_rva == 0 or export_size == 0:
        return set()
    table = [_unpack("<IIII", data, optional + optional_size + 40 * i + 8) for i in range(sections)]
    needed = max((raw_offset + raw_size for _, _, raw_size, raw_offset in table), default=0)
    if needed > len(data):  # a cut-off file whose export table happens to lie in the part that is there
        raise ValueError(f"it ends early ({len(data)} bytes of the {needed} its sections take)")

    def offset(rva: int) -> int:
        for virtual_size, address, raw_size, raw_offset in table:
            if address <= rva < address + max(virtual_size, raw_size):
                return rva - address + raw_offset
        raise ValueError(f"RVA 0x{rva:x} lies in no section")

    directory = offset(export_rva)
    count, names_rva = _unpack("<I", data, directory + 24)[0], _unpack("<I", data, directory + 32)[0]
    names = offset(names_rva) if count else 0
    return {_c_string(data, offset(_unpack("<I", data, names + 4 * i)[0])) for i in range(count)}


def elf_exports(data: bytes) -> set[str]:
    """The functions an ELF64 x86-64 shared object defines with default visibility in its
    dynamic symbol table (what ``nm -D --defined-only`` lists); ValueError if it is none."""
    if data[:4] != b"\x7fELF":
        raise ValueError("no ELF header")
    if data[4:6] != b"\x02\x01":
        raise ValueError("not 64-bit little-endian ELF")
    kind, machine = _unpack("<HH", data, 16)
    if kind != 3:  # ET_DYN
        raise ValueError(f"ELF type {kind}, not a shared object (3)")
    if machine != 62:  # EM_X86_64
        raise ValueError(f"machine {machine}, not x86-64 (62)")
    (section_offset,) = _unpack("<Q", data, 40)
    entry_size, count = _unpack("<HH", data, 58)
    sections = [_unpack("<IIQQQQIIQQ", data, section_offset + entry_size * i) for i in range(count)]
    needed = max((offset + size for _, kind, _, _, offset, size, *_ in sections if kind != 8), default=0)  # 8: NOBITS
    if needed > len(data):
        raise ValueError(f"it ends early ({len(data)} bytes of the {needed} its sections take)")
    exported: set[str] = set()
    for _, kind, _, _, offset, size, link, _, _, symbol_size in sections:
        if kind != 11 or symbol_size == 0:  # SHT_DYNSYM
            continue
        if link >= len(sections):
            raise ValueError("the dynamic symbol table's string table is missing")
        strings = sections[link][4]
        for start in range(offset, offset + size, symbol_size):
            name, info, other, section = _unpack("<IBBH", data, start)
            binding, symbol_type, visibility = info >> 4, info & 0xF, other & 0x3
            if section != 0 and binding in (1, 2) and symbol_type == 2 and visibility == 0:  # defined FUNC
                exported.add(_c_string(data, strings + name))
    return exported
