"""What produced a result: the ``inputs`` block of every ``summary.json``.

Two result folders whose numbers differ must say why without their author: the command as
typed, pupu3's version, the robot the plant used and the one the controller believed (values,
not file names), the drive's catalog entries as used, and every input file by path and content
hash (SHA-256), so that a colleague can tell a re-run from a changed input. The plot and report
titles carry :attr:`RunInputs.run_label`, the options a run was given beyond the defaults.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import shlex
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pupu3_model import RobotParameters

from . import __version__

_RESULT_OPTIONS = ("--out", "--report")  # where a run writes: not an input of it


@dataclass(frozen=True)
class InputFile:
    """One file a run read: its ``role`` (the option that named it, without the dashes:
    ``params``, ``controller_params``, ``trajectory``, ``cycle``, ``voltages``, ``catalog``,
    ``config``), its ``path`` as given and the ``sha256`` of its content."""

    role: str
    path: str
    sha256: str

    @classmethod
    def of(cls, role: str, path: str | Path) -> InputFile:
        digest = hashlib.sha256()
        with open(path, "rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
        return cls(role=role, path=str(path), sha256=digest.hexdigest())


@dataclass(frozen=True)
class RunInputs:
    """The ``inputs`` of a summary: ``command_line`` (one string per argument; None from the
    Python API), pupu3's ``version``, ``robot_plant`` and ``robot_controller`` (the parameters by
    name, absent limits as null), ``drive`` (the catalog entries as used, or None where a run
    tries many: ``pupu3 size`` lists its candidates itself), the input ``files``, the step
    ``dt`` [s] and ``run_label``."""

    command_line: tuple[str, ...] | None
    version: str
    robot_plant: dict
    robot_controller: dict
    drive: dict | None
    files: tuple[InputFile, ...]
    dt: float
    run_label: str


def _plain(value: Any) -> Any:
    """A field's value as JSON holds it: an infinite limit (none) as None, tuples as lists."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def entry(component: Any) -> dict:
    """A catalog entry (``DCMotor``, ``LeadScrew``, ``Gear``, ``Gearhead``, ``Amplifier``) by its
    fields, as the run used it."""
    return {f.name: _plain(getattr(component, f.name)) for f in dataclasses.fields(component)}


def robot(params: RobotParameters) -> dict:
    """The robot parameters by name (``docs/conventions.md``), absent limits and default inertia
    tensors as None."""
    return entry(params)


def run_label(command_line: Sequence[str] | None, fallback: str) -> str:
    """The options of ``command_line`` beyond the command itself, less where the results go:
    what distinguishes this run from a default one; ``fallback`` without a command line."""
    if not command_line:
        return fallback
    words, skip = [], False
    for word in command_line[1:]:
        if skip:
            skip = False
            continue
        if word in _RESULT_OPTIONS:
            skip = True
            continue
        if word.split("=", 1)[0] in _RESULT_OPTIONS:
            continue
        words.append(word)
    return shlex.join(words) if words else fallback


def run_inputs(command_line: Sequence[str] | None, plant: RobotParameters, controller: RobotParameters | None,
               files: Iterable[tuple[str, str | Path | None]], dt: float, drive: dict | None = None,
               fallback_label: str = "") -> RunInputs:
    """:class:`RunInputs` of a run: ``files`` as (role, path or None for not given) pairs."""
    return RunInputs(
        command_line=tuple(command_line) if command_line else None, version=__version__, robot_plant=robot(plant),
        robot_controller=robot(controller or plant), drive=drive,
        files=tuple(InputFile.of(role, path) for role, path in files if path is not None), dt=dt,
        run_label=run_label(command_line, fallback_label))


def from_json(document: dict) -> RunInputs:
    """:class:`RunInputs` back from a summary.json's ``inputs`` (a report drawn later)."""
    values = dict(document)
    values["files"] = tuple(InputFile(**f) for f in values.get("files", ()))
    values["command_line"] = tuple(values["command_line"]) if values.get("command_line") else None
    return RunInputs(**values)


def html_line(inputs: RunInputs | None) -> str:
    """One paragraph for a report: the run's command beyond the defaults, pupu3's version and the
    input files with the first 12 hex digits of their hashes (enough to tell two inputs apart at a
    glance; summary.json has all)."""
    import html

    if inputs is None:
        return ""
    command = (f"<code>{html.escape(inputs.command_line[0])} {html.escape(inputs.run_label)}</code>"
               if inputs.command_line else "run from the Python API")
    files = "; ".join(f"{html.escape(f.role)} <code>{html.escape(f.path)}</code> (sha256 {f.sha256[:12]})"
                      for f in inputs.files)
    files = f". Files: {files}" if files else ""
    return f"<p class='note'>Run: {command}, pupu3 {html.escape(inputs.version)}{files}.</p>"
