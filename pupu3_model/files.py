"""Reading a user's input file: one place that refuses what is not a readable text file.

Every file pupu3 reads (robot and sweep TOML, catalogs, trajectory and voltage CSV) comes through
:func:`read_text`, so a binary file, a directory, a FIFO (whose read would block for ever), a
device or a file too large to be an input ends in the caller's error class with one sentence
naming the file, never in a traceback or a hang.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

MAX_TOML_BYTES = 1_000_000
"""A TOML input is a page of settings: more than 1 MB is not one."""
MAX_CSV_BYTES = 400_000_000
"""A CSV input of :data:`pupu3_model.trajectories.MAX_SAMPLES` rows of ten numbers fits in 400 MB."""


def read_text(path: str | Path, what: str, error: type[Exception], max_bytes: int) -> str:
    """The text of ``path`` (UTF-8), or ``error`` saying why it cannot be an input.

    ``what`` names the file's role in the message ("parameter file", "trajectory file").
    """
    path = Path(path)
    try:
        info = os.stat(path)  # follows a symlink: what matters is what it points to
    except FileNotFoundError:
        raise error(f"{what} {path} does not exist") from None
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror}") from None
    if stat.S_ISDIR(info.st_mode):
        raise error(f"{what} {path} is a directory, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise error(f"{what} {path} is not a regular file (a device, a pipe or a socket)")
    if info.st_size > max_bytes:
        raise error(f"{what} {path} is {info.st_size / 1e6:.1f} MB, more than the {max_bytes / 1e6:g} MB"
                    " an input of this kind can be")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror}") from None
    if b"\x00" in data:
        raise error(f"{what} {path} is a binary file, not text")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {path} is not UTF-8 text (byte {exc.start}: {data[exc.start:exc.start + 1]!r})") from None
