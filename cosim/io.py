"""Result files, written atomically: a reader never sees a half-written file.

Each writer writes to a temporary file in the destination's folder, then renames it over the
destination (``os.replace`` is atomic on POSIX and Windows within one file system). On any error
the temporary file is removed and the destination is left as it was.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np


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


def write_csv(path: str | Path, columns: Mapping[str, np.ndarray]) -> None:
    """Write equal-length columns as CSV with a header, full float precision (17 digits)."""
    names = list(columns)
    table = np.column_stack([np.asarray(columns[name], dtype=float) for name in names]) + 0.0  # no "-0"
    with atomic_open(path) as handle:
        handle.write(",".join(names) + "\n")
        np.savetxt(handle, table, delimiter=",", fmt="%.17g")


def write_json(path: str | Path, data: Any) -> None:
    """Write ``data`` as indented JSON (NaN is not JSON: pass None for unknown values)."""
    import json

    with atomic_open(path) as handle:
        json.dump(data, handle, indent=2, allow_nan=False)
        handle.write("\n")
