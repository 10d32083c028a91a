"""The native FMUs of this machine, built once and kept in the user's cache folder.

Building the native FMUs (tracing with CasADi, then compiling the C) takes several seconds; a
``pupu3 cosim`` that rebuilt them every time spent most of a short run on it. So the build is
kept in ``<cache root>/native-fmus/<key>/``, where the key is a hash of everything that decides
what the build writes (:func:`native_key`): the files of the packages it traces and compiles,
the FMI headers, the compiler (its resolved path and its ``--version``), the FMI version, the
target platforms and the versions of Python, CasADi, pythonfmu and numpy. A change to any of them
gives a new key, hence a new build; nothing is ever rebuilt in place.

Publishing. A build goes into a fresh ``.building-*`` folder beside the entries and is renamed
to the key's folder when complete. A rename is atomic, so an entry folder is either absent or
complete: a build that fails, or a process killed half-way, never leaves something that reads
as an entry. When two processes build the same key at once, the first rename wins and the other
process uses that entry and removes its own build. An entry is still checked for its ``.fmu``
files before use, so one damaged by hand is rebuilt instead of loaded.

Old entries. Each use touches the entry's folder (its modification time is its last use);
beyond the :data:`KEEP` most recently used, entries are removed, and so are ``.building-*``
folders older than :data:`STALE_SECONDS` (left by a killed process: a live build takes seconds).
A removed entry is renamed away first, so no process sees it half-deleted.

When the cache root cannot be created or written (a read-only home, a path that is a file),
the FMUs are built for this process only, in a temporary folder its caller removes: caching is
a saving, never a new way to fail.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import uuid
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

ENV_VAR = "PUPU3_CACHE_DIR"
"""Environment variable naming the cache root (overrides the platform's user cache folder)."""
SUBFOLDER = "native-fmus"
KEEP = 4
"""Entries kept: the most recently used ones; older ones are removed when the cache is used."""
STALE_SECONDS = 3600.0
"""Age after which a ``.building-*`` folder is taken for the leftover of a killed build."""
KEY_PACKAGES = ("pupu3_model", "motor_models", "fmu_src")
"""The Python packages whose files the native build traces, generates from or compiles."""
FORMAT = 1  # raise when the entries' layout or the key's meaning changes: older entries then go unused
_BUILDING = ".building-"
_TRASH = ".trash-"


@dataclass(frozen=True)
class NativeBuild:
    """Where the native FMUs are: ``folder`` holds ``<model>.fmu`` for each native model.

    ``temporary`` is True for a build made for this process alone (the cache could not take it),
    which the caller removes when done; a cache entry (False) is left in place for later runs.
    """

    folder: Path
    temporary: bool


def cache_root() -> Path | None:
    """pupu3's cache folder: ``$PUPU3_CACHE_DIR`` if set, else the platform's user cache folder
    (``$XDG_CACHE_HOME/pupu3`` or ``~/.cache/pupu3`` on Linux, ``%LOCALAPPDATA%\\pupu3\\Cache`` on
    Windows, ``~/Library/Caches/pupu3`` on macOS); None when there is no home folder to find.

    Nothing is created here: the folder may not exist yet, or be unwritable.
    """
    chosen = os.environ.get(ENV_VAR)
    if chosen:  # made absolute: the folder handed out must not depend on a later working directory
        return Path(chosen).expanduser().absolute()
    try:
        if sys.platform == "win32":
            local = os.environ.get("LOCALAPPDATA")
            return (Path(local) if local else Path.home() / "AppData" / "Local") / "pupu3" / "Cache"
        if sys.platform == "darwin":
            return Path.home() / "Library" / "Caches" / "pupu3"
        xdg = os.environ.get("XDG_CACHE_HOME")
        # the XDG spec: a relative XDG_CACHE_HOME is invalid and to be ignored
        return (Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache") / "pupu3"
    except RuntimeError:  # Path.home(): no HOME and no password entry
        return None


def native_models() -> list[str]:
    """The model identifiers of the FMUs that have a native build (one ``.fmu`` each)."""
    from fmu_src import builder
    from fmu_src.native.models import TRACERS

    return [source.model_name for source in builder.FMUS if source.model_name in TRACERS]


def key_source_roots() -> dict[str, Path]:
    """The folders whose files the key hashes, by the name that prefixes their relative paths:
    the packages of :data:`KEY_PACKAGES` (the C glue and headers are in fmu_src) and the FMI
    headers the C is compiled against (fmpy's copy of the standard's)."""
    from fmu_src.guard.build import fmi_headers

    roots = {name: Path(importlib.import_module(name).__file__).resolve().parent for name in KEY_PACKAGES}
    roots["fmi-headers"] = fmi_headers()
    return roots


def _hashed_files(root: Path) -> list[tuple[str, Path]]:
    """(path relative to ``root``, path) of the files that are part of the sources: not bytecode,
    not hidden files (an editor's swap file is no source)."""
    files = []
    for path in root.rglob("*"):
        relative = path.relative_to(root)
        if any(part == "__pycache__" or part.startswith(".") for part in relative.parts):
            continue
        if path.suffix in (".pyc", ".pyo") or not path.is_file():
            continue
        files.append((relative.as_posix(), path))
    return files


def sources_digest() -> str:
    """SHA-256 over the files of :func:`key_source_roots`, sorted by relative path, each as its
    path and the hash of its content: a touched file (new mtime, same bytes) keeps the key, an
    edited, added, removed or renamed one changes it."""
    digest = hashlib.sha256()
    files = sorted((f"{name}/{relative}", path) for name, root in key_source_roots().items()
                   for relative, path in _hashed_files(root))
    for relative, path in files:
        digest.update(relative.encode() + b"\0" + hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def compiler_identity(cc: str) -> dict[str, str]:
    """The compiler as the key sees it: its resolved path (``gcc`` is often a link to
    ``gcc-12``) and what ``cc --version`` prints. An upgrade in place changes the second."""
    try:
        done = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=60, check=False)
        version = f"exit {done.returncode}\n{done.stdout}{done.stderr}"
    except (OSError, subprocess.SubprocessError) as error:  # the build will say what is wrong with it
        version = f"cannot run: {error}"
    return {"path": os.path.realpath(cc), "version": version}


def _version(distribution: str) -> str:
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return "unknown"


def native_key(fmi_version: int, platforms: tuple[str, ...], compilers: dict[str, str]) -> tuple[str, dict]:
    """The cache key of a native build and the inputs it hashes (written beside the entry).

    ``compilers`` maps each platform to the compiler the build would use. The entry's name keeps
    the FMI version and platforms readable; the hash decides.
    """
    inputs = {
        "format": FORMAT,
        "fmi_version": fmi_version,
        "platforms": list(platforms),
        "compilers": {p: compiler_identity(compilers[p]) for p in platforms},
        "python": f"{sys.implementation.name} {platform.python_version()}",
        "casadi": _version("casadi"),
        "pythonfmu": _version("pythonfmu"),  # the model description starts from its XML
        "numpy": _version("numpy"),
        "sources": sources_digest(),
        "derivatives": DERIVATIVES,
    }
    digest = hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()
    return f"fmi{fmi_version}-{'-'.join(platforms)}-{digest[:24]}", inputs


def _complete(folder: Path, models: list[str]) -> bool:
    try:
        return folder.is_dir() and all((folder / f"{model}.fmu").is_file() for model in models)
    except OSError:  # unreadable: not an entry this process can use
        return False


def _discard(folder: Path) -> None:
    """Remove ``folder``, renaming it out of the entries' names first so that no other process
    finds it half-deleted."""
    trash = folder.with_name(f"{_TRASH}{uuid.uuid4().hex}")
    try:
        folder.rename(trash)
    except OSError:
        return  # gone already (another process discarded it), or not ours to move
    shutil.rmtree(trash, ignore_errors=True)


def prune(folder: Path, current: Path | None = None) -> None:
    """Keep the :data:`KEEP` most recently used entries in ``folder`` (``current`` always), and
    remove trash and stale ``.building-*`` folders; best effort, as another process may be
    pruning at the same time."""
    try:
        children = list(folder.iterdir())
        now = time.time()
        entries = []
        for child in children:
            try:
                if child.name.startswith(_TRASH):
                    shutil.rmtree(child, ignore_errors=True)
                elif child.name.startswith(_BUILDING):
                    if now - child.stat().st_mtime > STALE_SECONDS:
                        shutil.rmtree(child, ignore_errors=True)
                elif child.is_dir() and not child.name.startswith("."):
                    entries.append((child.stat().st_mtime, child))
            except OSError:
                continue
        entries.sort(key=lambda item: item[0], reverse=True)
        for _, old in entries[KEEP:]:
            if old != current:
                _discard(old)
    except OSError:
        pass


def _touch(entry: Path) -> None:
    try:
        os.utime(entry)  # the entry's last use, for prune
    except OSError:
        pass  # a read-only cache is still a cache


DERIVATIVES = False
"""Whether the cached FMUs have directional derivatives: a co-simulation never asks for them, and
their C is most of a build's compiler time (``pupu3 build-fmu --native`` builds them)."""


def build_native_all(out_dir: Path, fmi_version: int, platforms: tuple[str, ...]) -> None:
    """The build itself (``fmu_src.native.build.build_native_all``, without the derivatives:
    :data:`DERIVATIVES`); a name of this module so that the tests can replace it."""
    from fmu_src.native.build import build_native_all as build

    build(out_dir, fmi_version, platforms, derivatives=DERIVATIVES)


def _temporary_build(fmi_version: int, platforms: tuple[str, ...]) -> NativeBuild:
    """Today's per-process build: a temporary folder, removed again if the build fails."""
    folder = Path(tempfile.mkdtemp(prefix="pupu3_fmus_native_"))
    try:
        build_native_all(folder, fmi_version, platforms)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    return NativeBuild(folder, True)


def native_fmus(fmi_version: int = 2, platforms: tuple[str, ...] | None = None) -> NativeBuild:
    """The native FMUs for ``platforms`` (default: this machine's), from the cache if an entry
    for their key is there, else built and published to it (see the module's docstring).

    A missing compiler, or a build that fails, raises the build's ``NativeBuildError`` and
    leaves nothing behind.
    """
    from fmu_src.native.build import compiler, host_platform

    if platforms is None:
        platforms = (host_platform(),)
    models = native_models()
    root = cache_root()
    compilers = {p: compiler(p) if p is not None else None for p in platforms}
    if root is None or None in compilers.values():  # no cache, or no key: the build names what is missing
        return _temporary_build(fmi_version, platforms)
    key, inputs = native_key(fmi_version, platforms, compilers)
    folder = root / SUBFOLDER
    entry = folder / key
    if _complete(entry, models):
        _touch(entry)
        prune(folder, entry)
        return NativeBuild(entry, False)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        scratch = Path(tempfile.mkdtemp(prefix=_BUILDING, dir=folder))
    except OSError:  # the cache cannot be written here: build for this process alone
        return _temporary_build(fmi_version, platforms)
    try:
        build_native_all(scratch, fmi_version, platforms)
        (scratch / "key.json").write_text(json.dumps(inputs, indent=1, sort_keys=True) + "\n")
        if not _complete(scratch, models):
            raise RuntimeError(f"the native build wrote no {', '.join(models)} into {scratch}")
    except BaseException:
        shutil.rmtree(scratch, ignore_errors=True)
        raise
    published = _publish(scratch, entry, models)
    prune(folder, published.folder if not published.temporary else None)
    return published


def _publish(scratch: Path, entry: Path, models: list[str]) -> NativeBuild:
    """Rename the complete build ``scratch`` to ``entry``; if another process got there first,
    use its entry and remove ours. If the rename fails otherwise, ours serves this process."""
    for _ in range(3):
        try:
            scratch.rename(entry)  # atomic: the entry appears complete or not at all
            _touch(entry)
            return NativeBuild(entry, False)
        except OSError:
            if _complete(entry, models):  # another process published this key first: use theirs
                shutil.rmtree(scratch, ignore_errors=True)
                _touch(entry)
                return NativeBuild(entry, False)
            if not entry.exists():
                break  # not a name clash: the rename itself cannot be done here
            _discard(entry)  # a damaged folder under the entry's name (never one this module published)
    return NativeBuild(scratch, True)
