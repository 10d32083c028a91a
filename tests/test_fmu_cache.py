"""The native FMUs' cache (pupu3.fmu_cache, issue #24 item 8): built once, reused by later
commands, rebuilt when what decides the build changes, safe under concurrent builds, never taken
half-built, bounded in size, and out of the way when it cannot be written.

Most tests replace the build with one that writes placeholder files (the cache's contract with
the build is only "these .fmu files appear in the folder"); three compile for real: the reuse, the
command with an unwritable cache, and the entry a command leaves (the session's one build).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fmu_src.native.build import NativeBuildError, compiler, host_platform
from pupu3 import fmu_cache
from pupu3.fmi import fmu_kind

MODELS = fmu_cache.native_models()


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    """An empty cache root of the test's own; returns the folder the entries go into."""
    monkeypatch.setenv(fmu_cache.ENV_VAR, str(tmp_path / "cache"))
    return tmp_path / "cache" / fmu_cache.SUBFOLDER


@pytest.fixture
def builds(monkeypatch) -> list[Path]:
    """Replace the build with one that writes a placeholder per model; returns the folders it built into."""
    built: list[Path] = []

    def fake(out_dir: Path, fmi_version: int, platforms: tuple[str, ...]) -> None:
        built.append(Path(out_dir))
        for model in MODELS:
            (Path(out_dir) / f"{model}.fmu").write_text(f"build {len(built)}")

    monkeypatch.setattr(fmu_cache, "build_native_all", fake)
    return built


def _children(folder: Path) -> set[str]:
    return {child.name for child in folder.iterdir()}


def test_a_second_call_reuses_the_entry_without_compiling(cache, monkeypatch):
    first = fmu_cache.native_fmus()
    assert not first.temporary and first.folder.parent == cache
    assert {f"{model}.fmu" for model in MODELS} | {"key.json"} == _children(first.folder)
    assert all(fmu_kind(first.folder / f"{model}.fmu") == "native" for model in MODELS)
    inputs = json.loads((first.folder / "key.json").read_text())
    assert inputs["fmi_version"] == 2 and inputs["platforms"] == [host_platform()]
    assert inputs["compilers"][host_platform()]["path"] == os.path.realpath(compiler(host_platform()))
    identity = {model: (first.folder / f"{model}.fmu").stat().st_ino for model in MODELS}

    def no_compiling(*args, **kwargs):
        raise AssertionError("compiled again although the cache holds the build")

    monkeypatch.setattr("fmu_src.native.build.compile_binary", no_compiling)
    monkeypatch.setattr(fmu_cache, "build_native_all", no_compiling)
    second = fmu_cache.native_fmus()
    assert second == first
    assert {model: (second.folder / f"{model}.fmu").stat().st_ino for model in MODELS} == identity
    assert _children(cache) == {first.folder.name}  # no temporary folder beside it


def test_a_changed_input_gives_a_new_key(tmp_path, monkeypatch):
    tree = tmp_path / "package"
    (tree / "glue").mkdir(parents=True)
    (tree / "model.py").write_text("x = 1\n")
    (tree / "glue" / "core.h").write_text("#define N 3\n")
    monkeypatch.setattr(fmu_cache, "key_source_roots", lambda: {"package": tree})
    seen: list[str] = []

    def key(fmi_version: int = 2) -> str:
        return fmu_cache.native_key(fmi_version, ("linux64",), {"linux64": "gcc"})[0]

    def new_key(fmi_version: int = 2) -> None:
        assert key(fmi_version) not in seen
        seen.append(key(fmi_version))

    new_key()
    os.utime(tree / "model.py", (1e9, 1e9))  # touched: a new mtime, the same bytes
    (tree / "__pycache__").mkdir()
    (tree / "__pycache__" / "model.cpython-311.pyc").write_bytes(b"\0")  # bytecode is no source
    assert key() == seen[0]
    (tree / "glue" / "core.h").write_text("#define N 4\n")  # a header the C includes
    new_key()
    (tree / "glue" / "core.h").rename(tree / "glue" / "other.h")
    new_key()
    new_key(fmi_version=3)
    real_identity, real_version = fmu_cache.compiler_identity, fmu_cache._version
    monkeypatch.setattr(fmu_cache, "compiler_identity", lambda cc: {**real_identity(cc), "version": "gcc 99.0"})
    new_key()  # the compiler upgraded in place: same path, another --version
    monkeypatch.setattr(fmu_cache, "_version", lambda name: "0.0" if name == "casadi" else real_version(name))
    new_key()
    monkeypatch.setattr(fmu_cache.platform, "python_version", lambda: "3.99.0")
    new_key()


def test_a_new_key_is_built_beside_the_old_entry(cache, builds, monkeypatch):
    first = fmu_cache.native_fmus()
    assert fmu_cache.native_fmus() == first and len(builds) == 1
    real = fmu_cache.compiler_identity
    monkeypatch.setattr(fmu_cache, "compiler_identity", lambda cc: {**real(cc), "version": "gcc 99.0"})
    second = fmu_cache.native_fmus()
    assert len(builds) == 2 and second.folder != first.folder and not second.temporary
    assert _children(cache) == {first.folder.name, second.folder.name}
    assert (second.folder / f"{MODELS[0]}.fmu").read_text() == "build 2"


RACER = """
import sys, time
from pathlib import Path
from pupu3 import fmu_cache

barrier, me = Path(sys.argv[1]), sys.argv[2]

def build(out_dir, fmi_version, platforms):
    (barrier / me).touch()
    deadline = time.monotonic() + 120  # a safety net, not a measure: the other process is started with this one
    while len(list(barrier.iterdir())) < 2:  # wait until both processes are building this key
        if time.monotonic() > deadline:
            raise SystemExit("the other process never started building")
        time.sleep(0.01)
    for model in fmu_cache.native_models():
        (Path(out_dir) / f"{model}.fmu").write_text(me)

fmu_cache.build_native_all = build
found = fmu_cache.native_fmus()
print(found.folder, found.temporary, (found.folder / f"{fmu_cache.native_models()[0]}.fmu").read_text())
"""


def test_two_processes_building_at_once_leave_one_entry(tmp_path, cache):
    """Both miss the cache and build (each waits for the other to be building before it
    finishes): one publishes, the other uses that entry and removes its own build."""
    (tmp_path / "barrier").mkdir()
    (tmp_path / "racer.py").write_text(RACER)
    racers = [subprocess.Popen([sys.executable, str(tmp_path / "racer.py"), str(tmp_path / "barrier"), name],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for name in ("one", "two")]
    results = [racer.communicate(timeout=300) for racer in racers]
    assert [racer.returncode for racer in racers] == [0, 0], [err for _, err in results]
    assert _children(tmp_path / "barrier") == {"one", "two"}  # both did build
    lines = {out.strip() for out, _ in results}
    assert len(lines) == 1  # the same entry, the same build (the winner's)
    folder, temporary, winner = lines.pop().split()
    assert temporary == "False" and winner in ("one", "two")
    assert _children(cache) == {Path(folder).name}  # one entry, no .building-* or .trash-* folder
    assert {f"{model}.fmu" for model in MODELS} | {"key.json"} == _children(Path(folder))


def test_a_half_built_or_damaged_folder_is_never_taken_for_an_entry(cache, builds):
    key = fmu_cache.native_key(2, (host_platform(),), {host_platform(): compiler(host_platform())})[0]
    cache.mkdir(parents=True)
    damaged = cache / key  # an entry someone removed a file from
    damaged.mkdir()
    for model in MODELS[:-1]:
        (damaged / f"{model}.fmu").write_text("old")
    live = cache / f"{fmu_cache._BUILDING}live"  # another process's build under way: complete files, not renamed yet
    stale = cache / f"{fmu_cache._BUILDING}killed"  # a killed process's build, hours ago
    for half in (live, stale):
        half.mkdir()
        for model in MODELS:
            (half / f"{model}.fmu").write_text("half")
    hours_ago = time.time() - 2 * fmu_cache.STALE_SECONDS
    os.utime(stale, (hours_ago, hours_ago))
    found = fmu_cache.native_fmus()
    assert len(builds) == 1 and found.folder == damaged and not found.temporary
    assert all((found.folder / f"{model}.fmu").read_text() == "build 1" for model in MODELS)
    assert _children(cache) == {key, live.name}  # the stale build is removed, the live one left to its process


def test_only_the_most_recently_used_entries_are_kept(cache, builds):
    cache.mkdir(parents=True)
    now = time.time()
    for age in range(6):  # six entries of other keys, used 1 to 6 hours ago
        old = cache / f"fmi2-linux64-old{age}"
        old.mkdir()
        os.utime(old, (now - 3600 * (age + 1), now - 3600 * (age + 1)))
    os.utime(cache / "fmi2-linux64-old5", None)  # the oldest, used again just now
    found = fmu_cache.native_fmus()
    assert len(builds) == 1
    assert _children(cache) == {found.folder.name, "fmi2-linux64-old5", "fmi2-linux64-old0", "fmi2-linux64-old1"}
    assert fmu_cache.KEEP == 4


def test_a_failing_build_leaves_nothing(cache, monkeypatch):
    def failing(out_dir, fmi_version, platforms):
        (Path(out_dir) / f"{MODELS[0]}.fmu").write_text("half")
        raise NativeBuildError("gcc failed to compile the native PUPU3Mechanics for linux64: error: no headers")

    monkeypatch.setattr(fmu_cache, "build_native_all", failing)
    with pytest.raises(NativeBuildError, match="failed to compile"):
        fmu_cache.native_fmus()
    assert _children(cache) == set()


@pytest.fixture
def unwritable(tmp_path, monkeypatch) -> Path:
    """A cache root that cannot be created: its parent is a file (as root, a read-only folder
    would still be writable)."""
    (tmp_path / "file").write_text("not a folder")
    monkeypatch.setenv(fmu_cache.ENV_VAR, str(tmp_path / "file" / "cache"))
    return tmp_path / "file" / "cache"


def test_an_unwritable_cache_root_builds_for_the_process_alone(unwritable, builds, tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    monkeypatch.setattr(fmu_cache.tempfile, "tempdir", None)  # tempfile reads TMPDIR again
    found = fmu_cache.native_fmus()
    assert found.temporary and found.folder.parent == tmp_path / "tmp" and len(builds) == 1
    assert {f"{model}.fmu" for model in MODELS} == _children(found.folder)
    assert (tmp_path / "file").is_file()


def test_cosim_runs_with_an_unwritable_cache_and_leaves_no_temporary_folder(unwritable, tmp_path):
    """The real command, compiling for itself: no warning, the native FMUs, and nothing left in
    its temporary folder when it is done."""
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    env = dict(os.environ, TMPDIR=str(scratch))
    done = subprocess.run([sys.executable, "-m", "pupu3", "cosim", "--example", "vertical", "--dt", "0.01",
                           "--out", str(tmp_path / "run")], capture_output=True, text=True, env=env, check=False,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    assert "warning" not in done.stderr
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["models"] == "native FMUs"
    assert list(scratch.iterdir()) == []
    assert (tmp_path / "file").is_file()


def test_a_command_leaves_its_cache_entry_in_place():
    """pupu3.fmi removes what it built for the process alone when the process exits, never an
    entry. (The session's cache, tests/conftest.py: its one build serves the other tests too.)"""
    cache = Path(os.environ[fmu_cache.ENV_VAR]) / fmu_cache.SUBFOLDER
    script = "from pupu3.fmi import process_fmu_dir; print(process_fmu_dir('native'))"
    runs = [subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True, timeout=600)
            for _ in range(2)]
    folders = {Path(run.stdout.strip()) for run in runs}
    assert len(folders) == 1
    folder = folders.pop()
    assert folder.parent == cache and {f"{model}.fmu" for model in MODELS} <= _children(folder)
