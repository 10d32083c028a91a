"""Result files, written atomically, with names from the one quantity table.

A reader never sees a half-written file: each writer writes to a temporary file in the
destination's folder, then renames it over the destination (``os.replace`` is atomic on POSIX
and Windows within one file system). On any error the temporary file is removed and the
destination is left as it was.

Every CSV column and JSON key is checked against :mod:`pupu3_model.quantities` before anything
is written: a name that is not in the table is a bug, not a new name.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import json
import math
import os
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

from pupu3_model import Pupu3Error
from pupu3_model.quantities import LEGS, is_known, unit


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_GROUPS: list[list[tuple[Path, Path]]] = []  # open all_or_nothing blocks: (temporary, final) renames waiting
_MADE_DIRS: list[list[Path]] = []  # the folders each open block made, outermost first


def output_target(path: str | Path) -> Path:
    """Where a result named ``path`` is written: ``path`` itself, or what it links to.

    Refuses (OSError naming ``path``) an existing destination that is not a regular file: a
    folder, a device, a pipe. A symlink is followed, not replaced.
    """
    path = Path(path)
    try:
        target = path.resolve(strict=True) if path.is_symlink() else path
    except (OSError, RuntimeError):  # a loop (RuntimeError before Python 3.13) or a link to nothing
        raise OSError(errno.ELOOP, "it is a symbolic link that leads nowhere (a loop, or a missing target)",
                      str(path)) from None
    if target.exists() and not target.is_file():
        kind = "a folder" if target.is_dir() else "not a regular file (a device, a pipe or a socket)"
        raise OSError(errno.EEXIST, f"it exists and is {kind}; pupu3 writes only to a regular file or a new path",
                      str(path))
    return target


def _make_parent(folder: Path) -> None:
    missing = []
    for parent in (folder, *folder.parents):
        if parent.exists():
            break
        missing.append(parent)
    folder.mkdir(parents=True, exist_ok=True)
    if _MADE_DIRS:
        _MADE_DIRS[-1].extend(reversed(missing))


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` if the block succeeds.

    Inside :func:`all_or_nothing` the rename waits for the end of that block. Errors name
    ``path``, never the temporary file.
    """
    path = Path(path)
    target = output_target(path)
    try:
        _make_parent(target.parent)
        handle, temporary = tempfile.mkstemp(dir=target.parent, prefix=_temporary_prefix(target.name), suffix=".part")
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    os.close(handle)
    os.chmod(temporary, 0o666 & ~_umask())  # mkstemp makes it private; a result file is not
    try:
        yield Path(temporary)
        if _GROUPS:
            _GROUPS[-1].append((Path(temporary), target))
        else:
            _replace(Path(temporary), target, path)
    except OSError as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        if exc.filename is None:  # a write's error (a full disk) names no file: the user's is the one
            raise OSError(exc.errno, exc.strerror, str(path)) from None
        raise
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise


_NAME_MAX = 255  # bytes in one file name on the usual file systems (ext4, xfs, btrfs, NTFS, APFS)


def _temporary_prefix(name: str) -> str:
    """The temporary file's prefix beside a result named ``name``: ``.name.``, shortened (its head
    and a hash of the whole) when that would make a name longer than the file system takes, so
    that any name the user may write to can be written through its temporary."""
    prefix = f".{name}."
    if len((prefix + "12345678.part").encode()) <= _NAME_MAX:  # mkstemp adds 8 characters and the suffix
        return prefix
    import hashlib

    head = name.encode()[:_NAME_MAX // 2].decode(errors="ignore")
    return f".{head}.{hashlib.sha256(name.encode()).hexdigest()[:12]}."


def _replace(temporary: Path, target: Path, shown: Path) -> None:
    try:
        os.replace(temporary, target)
    except OSError as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise OSError(exc.errno, exc.strerror, str(shown)) from None


@contextlib.contextmanager
def all_or_nothing() -> Iterator[None]:
    """Every result file written inside appears at the end of the block, or none does.

    A command's outputs (a CSV, its JSON, its plots) are all there or all absent: on an error or
    an interruption the temporary files are removed, and so are the folders made for them.
    """
    pending: list[tuple[Path, Path]] = []
    made: list[Path] = []
    _GROUPS.append(pending)
    _MADE_DIRS.append(made)
    try:
        yield
    except BaseException:
        for temporary, _ in pending:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(temporary)
        for folder in reversed(made):  # deepest first; a folder something else wrote into stays
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    finally:
        _GROUPS.pop()
        _MADE_DIRS.pop()
    for index, (temporary, target) in enumerate(pending):
        try:
            _replace(temporary, target, target)
        except OSError:
            for rest, _ in pending[index + 1:]:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(rest)
            raise


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w") -> Iterator[IO]:
    """Open a temporary file beside ``path`` for writing; rename it to ``path`` on success."""
    with atomic_path(path) as temporary, open(temporary, mode, newline="" if "b" not in mode else None) as handle:
        yield handle


def check_names(names: Iterable[str], where: str) -> None:
    """Raise ValueError listing every name that is not in the quantity table."""
    unknown = [name for name in names if not is_known(name)]
    if unknown:
        raise ValueError(f"{where}: {', '.join(map(repr, unknown))} not in pupu3's quantity table"
                         " (pupu3_model/quantities.py)")


def jsonable(value: Any, path: str = "") -> Any:
    """``value`` as JSON data: frozen dataclasses by their fields (or their ``to_json()``),
    mappings, sequences, numbers (NaN and infinity refused), strings, None.

    Every key is checked against the quantity table: a key is known by itself, as a leg's name,
    or as the dotted path under its parent (``motor`` then ``resistance``: ``motor.resistance``).
    """
    if hasattr(value, "to_json"):
        return jsonable(value.to_json(), path)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = {f.name: getattr(value, f.name) for f in dataclasses.fields(value) if f.metadata.get("json", True)}
    if isinstance(value, Mapping):
        out = {}
        for key, item in value.items():
            dotted = f"{path.rsplit('.', 1)[-1]}.{key}" if path else key
            if not (is_known(key) or key in LEGS or is_known(dotted)):
                raise ValueError(f"JSON key {key!r} (under {path or 'the top'}) is not in pupu3's quantity table")
            out[key] = jsonable(item, dotted if is_known(dotted) else key)
        return out
    if isinstance(value, (list, tuple)):
        return [jsonable(item, path) for item in value]
    if isinstance(value, (bool, str)) or value is None:
        return value
    if isinstance(value, (int, float, np.floating, np.integer)):
        number = float(value) if not isinstance(value, (int, np.integer)) else int(value)
        if isinstance(number, float) and not math.isfinite(number):
            raise ValueError(f"{path}: {number} is not a number JSON can hold")
        return number
    raise TypeError(f"{path}: cannot write {type(value).__name__} as JSON")


def write_csv(path: str | Path, columns: Mapping[str, np.ndarray]) -> None:
    """Write equal-length columns as CSV with a header, full float precision (17 digits)."""
    names = list(columns)
    check_names(names, f"columns of {path}")
    table = np.column_stack([np.asarray(columns[name], dtype=float) for name in names]) + 0.0  # no "-0"
    bad = ~np.isfinite(table)
    if bad.any():  # never expected: the models refuse what would lead here; a file with NaN is worse
        k, j = (int(i) for i in np.argwhere(bad)[0])
        raise Pupu3Error(f"{path}: {names[j]} is {table[k, j]} in row {k + 1}; pupu3 writes no NaN or infinity"
                         " (this is a bug: please report it with the command)")
    with atomic_open(path) as handle:
        handle.write(",".join(names) + "\n")
        np.savetxt(handle, table, delimiter=",", fmt="%.17g")


def write_json(path: str | Path, data: Any) -> None:
    """Write ``data`` (a frozen dataclass, or mappings and lists of them) as indented JSON."""
    document = jsonable(data)
    with atomic_open(path) as handle:
        json.dump(document, handle, indent=2, allow_nan=False)
        handle.write("\n")


def write_units(folder: str | Path, *column_sets: Iterable[str]) -> None:
    """Write ``folder/units.json``: each column the folder's CSV files hold, ``column_sets`` one
    per file, mapped to its unit from the quantity table ("" for text and flags). The CSV headers
    stay the names alone, so that a reader splits them on commas and nothing else."""
    names = [name for columns in column_sets for name in columns]
    check_names(names, f"columns of {folder}")
    with atomic_open(Path(folder) / "units.json") as handle:
        json.dump({name: unit(name) for name in dict.fromkeys(names)}, handle, indent=2)
        handle.write("\n")
