"""The motor and screw catalogs shipped with the package (``data/*.toml``), loaded by id."""

from __future__ import annotations

import tomllib
from functools import cache
from importlib import resources

from pupu3_model.errors import ParameterError

from .motor import DCMotor
from .screw import LeadScrew

DEFAULT_MOTOR = "RE30-48V"
"""The drive of the built-in defaults: maxon RE 30, 48 V ..."""
DEFAULT_SCREW = "R12-05"
"""... on a HIWIN R12-05 ball screw (12 mm, 5 mm lead)."""


@cache
def _table(name: str) -> dict:
    with resources.files(__package__).joinpath("data", name).open("rb") as handle:
        return tomllib.load(handle)


def motor_ids() -> list[str]:
    """Ids of the catalog's motors, in file order."""
    return list(_table("motors.toml"))


def screw_ids() -> list[str]:
    """Ids of the catalog's screws, in file order."""
    return list(_table("screws.toml"))


def _build(kind, table_name, ids, item_id, **overrides):
    table = _table(table_name)
    if item_id not in table:
        raise ParameterError(f"unknown {kind} {item_id!r} (catalog: {', '.join(ids())})")
    fields = {**table[item_id], **overrides}
    cls = DCMotor if kind == "motor" else LeadScrew
    known = set(cls.__dataclass_fields__) - {"name"}
    unknown = sorted(set(fields) - known)
    if unknown:
        raise ParameterError(f"{table_name} [{item_id}]: unknown field(s) {', '.join(unknown)}")
    return cls(name=item_id, **fields)


def load_motor(motor_id: str, **overrides) -> DCMotor:
    """The catalog's motor ``motor_id``, validated; ``overrides`` change figures."""
    return _build("motor", "motors.toml", motor_ids, motor_id, **overrides)


def load_screw(screw_id: str, **overrides) -> LeadScrew:
    """The catalog's screw ``screw_id``, validated; ``overrides`` change figures."""
    return _build("screw", "screws.toml", screw_ids, screw_id, **overrides)
