"""Reading a user's input file: one place that refuses what is not a readable text file.

Every file pupu3 reads (robot and sweep TOML, catalogs, trajectory and voltage CSV) comes through
:func:`read_text`, so a binary file, a directory, a FIFO (whose read would block for ever), a
device or a file too large to be an input ends in the caller's error class with one sentence
naming the file, never in a traceback or a hang.

Every TOML file comes through :func:`load_toml`, and every number read from one through
:func:`number_problem` (or :func:`finite_number`): a value no float holds (an integer of 400
digits), a bool or a text where a number belongs, NaN or an infinity where a finite number is
needed, are refused naming the file and the key, as :func:`read_text` refuses a file.
"""

from __future__ import annotations

import math
import numbers
import os
import stat
import tomllib
from pathlib import Path
from typing import Any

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


# ---------------------------------------------------------------------------------------- TOML
MAX_INT_DIGITS = 4300
"""Python's limit on the digits of an integer it parses from text (``sys.get_int_max_str_digits``):
a TOML integer longer than this stops the TOML parser itself."""


def load_toml(path: str | Path, what: str, error: type[Exception]) -> dict[str, Any]:
    """The tables of TOML file ``path`` (read by :func:`read_text`), or ``error`` naming the file:
    not TOML, an integer too long to parse, or nesting too deep to read."""
    text = read_text(path, what, error, MAX_TOML_BYTES)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None
    except ValueError:  # int() refusing a literal longer than the digit limit, before any key is known
        raise error(f"{path}: not valid TOML for pupu3: an integer of more than {MAX_INT_DIGITS} digits (no number"
                    " pupu3 reads has as many)") from None
    except RecursionError:  # arrays or inline tables nested thousands deep
        raise error(f"{path}: not valid TOML for pupu3: arrays or tables nested too deeply to read") from None


def as_float(value: object) -> float | None:
    """``value`` as a float when it is a real number a float holds, else None; never raises.

    A TOML value (or a Python one) is a number if it is an integer or a float, NaN and infinities
    included, but not a bool (``true`` is no figure, though Python counts it as 1) and not a text
    ("5" is refused rather than guessed at). An integer beyond the float range (about 1.8e308) is
    not one: converting it is what raised ``OverflowError`` before.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or type(value).__name__ == "bool_":
        return None  # numpy's bool_ is not registered as Real, but the name check keeps it out explicitly
    try:
        return float(value)
    except (OverflowError, ValueError, TypeError):
        return None


def finite_number(value: object) -> float | None:
    """``value`` as a float when it is a finite number (:func:`as_float`), else None."""
    number = as_float(value)
    return number if number is not None and math.isfinite(number) else None


def shown(value: object, limit: int = 60) -> str:
    """``value`` as a message shows it: TOML's spelling of booleans and non-finite floats, an
    integer beyond the float range by its number of digits, anything else by its repr cut to
    ``limit`` characters (a message is one line, whatever a file holds)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if value != value else ("inf" if value > 0 else "-inf")
    if isinstance(value, int) and as_float(value) is None:
        digits = math.floor(abs(value).bit_length() * math.log10(2.0)) + 1  # str() of it may be refused
        return f"{'a negative' if value < 0 else 'an'} integer of about {digits} digits"
    try:
        text = repr(value)
    except (ValueError, RecursionError):  # an integer past the digit limit inside it, or a self-nested list
        text = f"<a {type(value).__name__}>"
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _kind(value: object) -> str:
    """What TOML type ``value`` is, in a user's words (for a value that should have been a number)."""
    if isinstance(value, bool):
        return "true or false, not a number"
    if isinstance(value, str):
        return "a text, not a number"
    if isinstance(value, (list, tuple)):
        return "an array, not a number"
    if isinstance(value, dict):
        return "a table, not a number"
    if isinstance(value, int):
        return "no float holds it"
    return f"a {type(value).__name__}, not a number"


def number_problem(key: str, value: object, wanted: str = "a finite number", finite: bool = True) -> str | None:
    """Why ``value``, given for ``key``, is not ``wanted`` (a number; finite unless ``finite`` is
    false, then infinities pass and NaN does not), as ``"key must be ..., got ..."``; None when it
    is. Every TOML reader of pupu3 asks this of each number it reads, and prefixes the file."""
    number = as_float(value)
    if value is None:  # the Python API's "not given" for a figure that must be
        return f"{key} must be {wanted}, got None"
    if number is None:
        return f"{key} must be {wanted}, got {shown(value)} ({_kind(value)})"
    if number != number or (finite and not math.isfinite(number)):
        return f"{key} must be {wanted}, got {shown(value)}"
    return None
