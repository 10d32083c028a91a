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
import json
import math
import os
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

from pupu3_model.quantities import LEGS, is_known


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    os.close(handle)
    os.chmod(temporary, 0o666 & ~_umask())  # mkstemp makes it private; a result file is not
    try:
        yield Path(temporary)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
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
    with atomic_open(path) as handle:
        handle.write(",".join(names) + "\n")
        np.savetxt(handle, table, delimiter=",", fmt="%.17g")


def write_json(path: str | Path, data: Any) -> None:
    """Write ``data`` (a frozen dataclass, or mappings and lists of them) as indented JSON."""
    document = jsonable(data)
    with atomic_open(path) as handle:
        json.dump(document, handle, indent=2, allow_nan=False)
        handle.write("\n")
