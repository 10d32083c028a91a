"""`pupu3 build-fmu` under faults (issue #25 kinds 5, 11 and 14): a compiler that fails, is
killed, writes nothing or writes a broken binary; a full disk; Ctrl-C; concurrent builds.

Each fault comes from a fake compiler script first on the PATH (the native build takes the first
``gcc`` it finds, ``fmu_src.native.build.compiler``) or from a child process whose writes into
the destination fail; every build runs in a process of its own. A failed build must leave its
destination exactly as it was: the good FMUs already there byte for byte, no temporary file, no
folder it made; and say in one line what happened, naming the user's path.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

from fmu_src.native.binary_check import binary_problem, elf_exports, pe_exports, required_functions
from fmu_src.staging import StagedFolder, staged_folder

NATIVE_MODELS = ("PUPU3InverseDynamics", "PUPU3Mechanics", "LeadScrewDrive")
REAL_GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(REAL_GCC is None, reason="needs gcc (apt-get install gcc libc6-dev)")

# fake compilers: (script body, what the one line of the refusal must say)
FAKE_COMPILERS = {
    "garbage": ('while [ $# -gt 0 ]; do if [ "$1" = "-o" ]; then shift; echo garbage > "$1"; fi; shift; done\n'
                "exit 0\n", "it wrote a file that does not load: file too short"),
    "silent": ("exit 0\n", "it exited 0 but wrote no file"),
    "segv": ("kill -SEGV $$\n", "(killed by SIGSEGV): nothing on stderr"),
    "fails": ("echo 'one: first line' >&2\necho 'fatal error: stdio.h: No such file or directory' >&2\n"
              "echo 'compilation terminated.' >&2\nexit 1\n",
              "(exit status 1): fatal error: stdio.h: No such file or directory"),
    # a real compiler building the wrong thing: a library that loads but has no FMI function
    "no-exports": ('out=\nwhile [ $# -gt 0 ]; do if [ "$1" = "-o" ]; then shift; out="$1"; fi; shift; done\n'
                   "printf 'int not_fmi(void) { return 0; }\\n' > not_fmi.c\n"
                   f'exec {REAL_GCC} -shared -fPIC -o "$out" not_fmi.c\n',
                   "it wrote a library that does not export fmi2CancelStep"),
}

NATIVE = ["--native", "--no-derivatives", "--platforms", "linux64"]
"""A native build for these tests: the faults are the build's, not the derivatives' (a third of the compiling)."""


def _fake_compiler(tmp_path: Path, body: str) -> dict[str, str]:
    """An environment whose PATH finds a ``gcc`` that runs ``body`` (sh) first."""
    folder = tmp_path / "fake-bin"
    folder.mkdir(exist_ok=True)
    (folder / "gcc").write_text("#!/bin/sh\n" + body)
    (folder / "gcc").chmod(0o755)
    return dict(os.environ, PATH=f"{folder}{os.pathsep}{os.environ['PATH']}")


def _default_interrupt() -> None:
    # a pytest-xdist worker ignores SIGINT, and an ignored signal stays ignored across exec: the
    # command under test must take Ctrl-C as a user's shell gives it
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _pupu3(args: list[str], env: dict[str, str] | None = None, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pupu3", *args], capture_output=True, text=True, env=env, cwd=cwd,
                          check=False, timeout=900, preexec_fn=_default_interrupt)


def _contents(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (hidden ones too) with its bytes."""
    return {str(path.relative_to(folder)): path.read_bytes() for path in sorted(folder.rglob("*")) if path.is_file()}


def _one_line(stderr: str) -> str:
    assert stderr.count("\n") == 1 and "Traceback" not in stderr, stderr
    assert "pupu3_native_" not in stderr and "pupu3_fmu_" not in stderr and ".part" not in stderr, stderr
    return stderr.strip()


@pytest.fixture
def good_native(native_fmu_dir, tmp_path) -> Path:
    """A folder holding good native FMI 2.0 FMUs (copies of the session's)."""
    folder = tmp_path / "out"
    shutil.copytree(native_fmu_dir / "fmi2", folder)
    return folder


@pytest.fixture
def good_python(fmu_dir, tmp_path) -> Path:
    """A folder holding good pythonfmu FMUs (copies of the session's)."""
    folder = tmp_path / "out"
    shutil.copytree(fmu_dir, folder)
    return folder


# ---------------------------------------------------------------- a compiler that misbehaves


@needs_gcc
@pytest.mark.parametrize("fault", FAKE_COMPILERS)
def test_a_faulty_compiler_leaves_the_folder_as_it_was_and_says_what_it_did(good_native, tmp_path, fault):
    body, said = FAKE_COMPILERS[fault]
    env = _fake_compiler(tmp_path, body)
    before = _contents(good_native)
    done = _pupu3(["build-fmu", *NATIVE, "--out", str(good_native)], env, tmp_path)
    assert done.returncode == 2
    line = _one_line(done.stderr)
    assert line.startswith("pupu3: error: ") and "failed to compile the native" in line and said in line, line
    assert _contents(good_native) == before  # the good FMUs byte for byte, and nothing else

    new = tmp_path / "new" / "deeper"
    done = _pupu3(["build-fmu", *NATIVE, "--out", str(new)], env, tmp_path)
    assert done.returncode == 2 and said in _one_line(done.stderr)
    assert not (tmp_path / "new").exists()  # neither folder the build would have made


@pytest.mark.parametrize("fault", ["garbage", "silent"])
def test_cosim_falls_back_to_pythonfmu_when_the_compiler_writes_a_broken_binary(tmp_path, fault):
    """docs/native-fmus.md: a compiler that is there but cannot build sends `pupu3 cosim` through
    the pythonfmu FMUs with one warning; a binary that does not load is such a failure."""
    body, said = FAKE_COMPILERS[fault]
    env = _fake_compiler(tmp_path, body)
    done = _pupu3(["cosim", "--example", "vertical", "--dt", "0.01", "--out", str(tmp_path / "run")], env, tmp_path)
    assert done.returncode == 0, done.stderr
    warnings = [line for line in done.stderr.splitlines() if line.startswith("pupu3: warning:")]
    assert len(warnings) == 1 and said in warnings[0] and "pythonfmu FMUs instead" in warnings[0], done.stderr
    assert "Traceback" not in done.stderr
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["models"] == "pythonfmu FMUs"


def test_ctrl_c_while_compiling_leaves_the_folder_as_it_was(good_native, tmp_path):
    """Ctrl-C reaches the build while a compiler runs (here the compiler sends it to its parent)."""
    # the signal first: a compiler that also exits at once races its own failure against the Ctrl-C
    env = _fake_compiler(tmp_path, "kill -INT $PPID\nsleep 5\nexit 1\n")
    before = _contents(good_native)
    for out in (good_native, tmp_path / "new" / "deeper"):
        done = _pupu3(["build-fmu", *NATIVE, "--out", str(out)], env, tmp_path)
        assert done.returncode == 130 and "interrupted" in _one_line(done.stderr)
    assert _contents(good_native) == before
    assert not (tmp_path / "new").exists()


# ---------------------------------------------------------------- a fault while the FMUs are written

# Runs `pupu3 build-fmu` with the writes into files in the destination folder whose name starts
# with `.<stem>.` failing after 4 kB: with ENOSPC (a full disk) or KeyboardInterrupt (Ctrl-C).
# zipfile opens its file with io.open, which the child replaces.
_WRITE_FAULT = textwrap.dedent("""
    import errno, io, os, sys
    from pathlib import Path
    folder, stem, fault = Path(sys.argv[1]).resolve(), sys.argv[2], sys.argv[3]
    real_open = io.open

    class Failing:
        def __init__(self, handle):
            self._handle, self._written = handle, 0
        def __getattr__(self, name):
            return getattr(self._handle, name)
        def write(self, data):
            self._written += len(data)
            if self._written > 4096:
                if fault == "interrupt":
                    raise KeyboardInterrupt
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            return self._handle.write(data)

    def failing_open(file, mode="r", *args, **kwargs):
        handle = real_open(file, mode, *args, **kwargs)
        path = Path(os.fsdecode(file)) if isinstance(file, (str, bytes, os.PathLike)) else None
        inside = path is not None and path.resolve().parent == folder and path.name.startswith(f".{stem}.")
        return Failing(handle) if inside and any(c in mode for c in "wxa") else handle

    io.open = failing_open
    from pupu3.cli import main
    sys.exit(main(["build-fmu", *sys.argv[4:], "--out", sys.argv[1]]))
""")


def _build_with_write_fault(out: Path, stem: str, fault: str, native: bool, cwd: Path,
                            env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    options = NATIVE if native else []
    return subprocess.run([sys.executable, "-c", _WRITE_FAULT, str(out), stem, fault, *options], capture_output=True,
                          text=True, cwd=cwd, env=env, check=False, timeout=900)


@pytest.mark.parametrize("fault", ["full", "interrupt"])
def test_a_full_disk_or_ctrl_c_while_writing_the_pythonfmu_fmus_leaves_the_folder_as_it_was(good_python, tmp_path,
                                                                                           fault):
    """The second FMU's write fails after the first was written in full: no FMU is replaced."""
    before = _contents(good_python)
    for out in (good_python, tmp_path / "new" / "deeper"):
        done = _build_with_write_fault(out, "PUPU3Mechanics.fmu", fault, False, tmp_path)
        line = _one_line(done.stderr)
        if fault == "full":
            assert done.returncode == 2
            assert line == f"pupu3: error: cannot write {out / 'PUPU3Mechanics.fmu'}: No space left on device"
        else:
            assert done.returncode == 130 and "interrupted" in line
    assert _contents(good_python) == before
    assert not (tmp_path / "new").exists()


@needs_gcc
def test_a_full_disk_while_writing_the_native_fmus_leaves_the_folder_as_it_was(good_native, tmp_path):
    before = _contents(good_native)
    for out in (good_native, tmp_path / "new" / "deeper"):
        done = _build_with_write_fault(out, "PUPU3Mechanics.fmu", "full", True, tmp_path)
        assert done.returncode == 2
        line = _one_line(done.stderr)
        assert line == f"pupu3: error: cannot write {out / 'PUPU3Mechanics.fmu'}: No space left on device"
    assert _contents(good_native) == before
    assert not (tmp_path / "new").exists()


def test_a_full_temporary_folder_is_named_as_such_and_left_empty(good_python, tmp_path):
    """The build's intermediate files (pythonfmu's raw FMU among them) go to the system's
    temporary folder: a write that fails there names the user's folder and that place."""
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    child = _WRITE_FAULT.replace("path.resolve().parent == folder and path.name.startswith(f\".{stem}.\")",
                                 "path.resolve().is_relative_to(Path(os.environ['TMPDIR']).resolve())")
    before = _contents(good_python)
    done = subprocess.run([sys.executable, "-c", child, str(good_python), "-", "full"], capture_output=True,
                          text=True, cwd=tmp_path, env=dict(os.environ, TMPDIR=str(scratch)), check=False,
                          timeout=900)
    assert done.returncode == 2
    line = _one_line(done.stderr)
    assert line == (f"pupu3: error: cannot write {good_python}: No space left on device (in the build's temporary"
                    f" files under {scratch.resolve()}; TMPDIR moves them)")
    assert _contents(good_python) == before
    assert not list(scratch.iterdir())


def test_a_folder_in_the_place_of_an_fmu_is_refused_before_any_work(tmp_path):
    (tmp_path / "out" / "PUPU3Mechanics.fmu").mkdir(parents=True)
    done = _pupu3(["build-fmu", "--out", str(tmp_path / "out")], cwd=tmp_path)
    assert done.returncode == 2
    assert _one_line(done.stderr) == (f"pupu3: error: cannot write {tmp_path / 'out' / 'PUPU3Mechanics.fmu'}: it exists"
                                      " and is a folder; the build writes the FMU under this name")
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["PUPU3Mechanics.fmu"]


# ---------------------------------------------------------------- concurrent builds


def _concurrent_builds(out: Path, options: list[str], cwd: Path, count: int = 4) -> list[tuple[int, str]]:
    """``count`` `pupu3 build-fmu` processes into ``out``, all started before any is waited for."""
    runs = [subprocess.Popen([sys.executable, "-m", "pupu3", "build-fmu", *options, "--out", str(out)], cwd=cwd,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for _ in range(count)]
    return [_finish(run) for run in runs]


def _finish(run: subprocess.Popen) -> tuple[int, str]:
    _, stderr = run.communicate(timeout=1800)
    return run.returncode, stderr


def _assert_whole_fmus(out: Path, names: tuple[str, ...]) -> None:
    assert sorted(p.name for p in out.iterdir()) == sorted(f"{name}.fmu" for name in names)  # no temporary file
    for name in names:
        with zipfile.ZipFile(out / f"{name}.fmu") as archive:
            assert archive.testzip() is None
            assert ET.fromstring(archive.read("modelDescription.xml")).get("modelName") == name


def test_four_concurrent_builds_into_one_folder_all_succeed(tmp_path):
    results = _concurrent_builds(tmp_path / "same", [], tmp_path)
    assert results == [(0, "")] * 4
    _assert_whole_fmus(tmp_path / "same", NATIVE_MODELS)


@needs_gcc
@pytest.mark.slow
def test_four_concurrent_native_builds_into_one_folder_all_succeed(tmp_path):
    results = _concurrent_builds(tmp_path / "same", NATIVE, tmp_path)
    assert results == [(0, "")] * 4
    _assert_whole_fmus(tmp_path / "same", NATIVE_MODELS)


# ---------------------------------------------------------------- the binary check itself


def _binaries(native_fmu_dir: Path, version: int, folder: Path) -> tuple[Path, Path]:
    """The linux64 .so and win64 .dll of the session's inverse-dynamics FMU of ``version``."""
    platforms = {2: ("linux64", "win64"), 3: ("x86_64-linux", "x86_64-windows")}[version]
    with zipfile.ZipFile(native_fmu_dir / f"fmi{version}" / "PUPU3InverseDynamics.fmu") as archive:
        archive.extractall(folder, [n for n in archive.namelist() if n.startswith("binaries/")])
    return (folder / "binaries" / platforms[0] / "PUPU3InverseDynamics.so",
            folder / "binaries" / platforms[1] / "PUPU3InverseDynamics.dll")


@pytest.mark.parametrize("version", [2, 3])
def test_the_check_passes_the_built_binaries_and_refuses_the_other_versions(native_fmu_dir, tmp_path, version):
    so, dll = _binaries(native_fmu_dir, version, tmp_path)
    assert binary_problem(so, "linux64", version, loadable=True) is None  # loaded in a child process
    assert binary_problem(so, "linux64", version, loadable=False) is None  # read
    assert binary_problem(dll, "win64", version, loadable=False) is None
    other = 5 - version
    for path, platform in ((so, "linux64"), (dll, "win64")):
        problem = binary_problem(path, platform, other, loadable=platform == "linux64")
        assert problem.startswith(f"it wrote a library that does not export fmi{other}"), problem
    assert "fmi2DoStep" in required_functions(2) and "fmi3InstantiateCoSimulation" in required_functions(3)
    assert not [name for name in required_functions(2) if name in ("fmi2SetTime", "fmi2GetDerivatives")]


def test_the_check_refuses_broken_and_cut_off_binaries_in_words(native_fmu_dir, tmp_path):
    so, dll = _binaries(native_fmu_dir, 2, tmp_path)
    cases = {"garbage.so": b"garbage\n", "half.so": so.read_bytes()[:len(so.read_bytes()) // 2],
             "short.so": so.read_bytes()[:-100], "garbage.dll": b"garbage\n",
             "half.dll": dll.read_bytes()[:len(dll.read_bytes()) // 2], "so.dll": so.read_bytes()}
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
    problems = {name: binary_problem(tmp_path / name, "win64" if name.endswith(".dll") else "linux64", 2,
                                     loadable=name.endswith(".so")) for name in cases}
    assert problems["garbage.so"] == "it wrote a file that does not load: file too short"
    assert problems["half.so"].startswith("it wrote a file that does not load: ")  # SIGBUS in the child, or refused
    assert problems["short.so"].startswith("it wrote a file that is not a linux64 shared library: it ends early")
    assert problems["garbage.dll"] == "it wrote a file that is not a win64 shared library: no DOS header (MZ)"
    assert problems["half.dll"].startswith("it wrote a file that is not a win64 shared library: it ends early")
    assert problems["so.dll"] == "it wrote a file that is not a win64 shared library: no DOS header (MZ)"
    assert binary_problem(tmp_path / "missing.so", "linux64", 2, loadable=True) == "it exited 0 but wrote no file"
    assert not [p for p in problems.values() if str(tmp_path) in p]  # no temporary path in a message


@pytest.mark.skipif(shutil.which("nm") is None or shutil.which("x86_64-w64-mingw32-objdump") is None,
                    reason="needs binutils and binutils-mingw-w64-x86-64")
@pytest.mark.parametrize("version", [2, 3])
def test_the_export_readers_agree_with_binutils(native_fmu_dir, tmp_path, version):
    so, dll = _binaries(native_fmu_dir, version, tmp_path)
    listed = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True,
                            check=True).stdout.split()
    assert elf_exports(so.read_bytes()) == {name for name in listed if name.startswith("fmi")}
    dump = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(dll)], capture_output=True, text=True,
                          check=True).stdout
    table = dump[dump.index("[Ordinal/Name Pointer] Table"):].split("\n\n")[0].splitlines()[1:]
    assert pe_exports(dll.read_bytes()) == {line.split()[-1] for line in table if line.strip()}


# ---------------------------------------------------------------- the staging folder


def test_staged_files_appear_together_with_the_umask_s_permissions(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "a.fmu").write_bytes(b"old")
    with staged_folder(tmp_path / "out", ["a.fmu", "b.fmu"]) as stage:
        for name in ("a.fmu", "b.fmu"):
            with stage.file(name) as temporary:
                temporary.write_bytes(name.encode())
        assert (tmp_path / "out" / "a.fmu").read_bytes() == b"old" and not (tmp_path / "out" / "b.fmu").exists()
    assert _contents(tmp_path / "out") == {"a.fmu": b"a.fmu", "b.fmu": b"b.fmu"}
    mask = os.umask(0)
    os.umask(mask)
    assert (tmp_path / "out" / "b.fmu").stat().st_mode & 0o777 == 0o666 & ~mask


def test_a_failed_stage_removes_its_files_and_the_folders_it_made_only(tmp_path):
    stage = StagedFolder(tmp_path / "a" / "b")
    stage.open()
    with stage.file("x.fmu") as temporary:
        temporary.write_bytes(b"x")
    (tmp_path / "a" / "other").write_text("written by someone else meanwhile")
    stage.abort()
    assert not (tmp_path / "a" / "b").exists() and (tmp_path / "a" / "other").exists()


def test_a_compiler_that_hangs_is_given_up_on_in_words(tmp_path, monkeypatch):
    """No hang: a compile past COMPILE_TIMEOUT (shortened here) is killed and the build refused."""
    from fmu_src.native import build

    env = _fake_compiler(tmp_path, "sleep 60 &\nsleep 60\n")  # a child of its own too, holding the pipes
    monkeypatch.setenv("PATH", env["PATH"])
    monkeypatch.setattr(build, "COMPILE_TIMEOUT", 1.0)
    with pytest.raises(build.NativeBuildError, match=r"did not finish compiling .* within 1 s"):
        build.compile_binary("linux64", tmp_path, 2, tmp_path / "Hung.so")
    assert not (tmp_path / "Hung.so").exists()
    left = subprocess.run(["pgrep", "-f", "sleep 60"], capture_output=True, text=True, check=False).stdout.split()
    assert left == [], "the hung compiler's processes outlived the build"
