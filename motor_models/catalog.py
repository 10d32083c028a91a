"""Motor, screw, gearhead and amplifier catalogs: the built-in ones (``data/*.toml``) and the
user's, loaded by id.

A user's catalog (``pupu3 cosim|size|sweep --catalog FILE.toml``) has tables ``[motors.<id>]``,
``[screws.<id>]``, ``[gearheads.<id>]``, ``[amplifiers.<id>]``, ``[brakes.<id>]``, ``[supplies.<id>]`` and
``[combinations.<motor family>]`` with the keys of the built-in files (SI units; docs/sources.md). Its entries
add to the built-in ones, or replace one of the same id. Any derived figure may be given and
then overrides the derivation (the screw's ``inertia``, the motor's ``coulomb_friction``);
``coulomb_friction = 0`` and ``viscous_friction = 0`` mean none. Every entry is validated as the
built-in ones are, and all problems of a file are reported at once.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path

from pupu3_model.errors import ParameterError
from pupu3_model.files import load_toml, number_problem, shown

from .components import Amplifier, Gearhead, Supply
from .motor import DCMotor
from .screw import LeadScrew

DEFAULT_MOTOR = "RE30-48V"
"""The drive of the built-in defaults: maxon RE 30, 48 V ..."""
DEFAULT_SCREW = "R12-05"
"""... on a HIWIN R12-05 ball screw (12 mm, 5 mm lead) ..."""
DEFAULT_AMPLIFIER = "EPOS4-50-5"
"""... fed by a maxon EPOS4 50/5, whose current, speed and position loops control it."""



@dataclass(frozen=True)
class Brake:
    """A holding brake on the motor's rear shaft (spring-applied: it holds while unpowered).

    ``fits``: the motors it mounts on, as the part of a motor id before its first "-" (``RE25``);
    ``holding_torque`` [N m] at the motor shaft; ``assumed``: the names of the figures no source
    gave (entered so that the check can be made, marked so in the report; override them in a
    user's catalog)."""

    name: str
    fits: tuple[str, ...]
    holding_torque: float
    assumed: tuple[str, ...] = ()
    notes: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        values, problems = self.check(self.__dict__)
        if problems:
            raise ParameterError([f"brake {self.name}: {problem}" for problem in problems])
        for name, value in values.items():
            object.__setattr__(self, name, value)

    @classmethod
    def check(cls, values: Mapping) -> tuple[dict, list[str]]:
        """The figures ``values`` checked, every problem at once; the values to keep (lists as tuples)."""
        problems, clean = [], {}
        for key in ("fits", "assumed"):
            items = values.get(key, () if key == "assumed" else None)
            if items is None:
                problems.append(f"{key} is missing (a required figure)")
            elif not (isinstance(items, (list, tuple)) and all(isinstance(i, str) and i for i in items)):
                problems.append(f"{key} must be a list of texts, got {shown(items)}")
            else:
                clean[key] = tuple(items)
        torque = values.get("holding_torque")
        if torque is None:
            problems.append("holding_torque is missing (a required figure)")
        elif (problem := number_problem("holding_torque", torque)) is not None:
            problems.append(problem)
        elif not 1e-5 <= float(torque) <= 1e4:
            problems.append(f"holding_torque must lie in [1e-05, 10000] N m, got {shown(torque)}")
        else:
            clean["holding_torque"] = float(torque)
        unknown = sorted(set(clean.get("assumed", ())) - {"holding_torque"})
        if unknown:
            problems.append(f"assumed names no figure of a brake: {', '.join(unknown)} (its figure: holding_torque)")
        return clean, problems

    def fits_motor(self, motor_id: str) -> bool:
        return family(motor_id) in self.fits


@dataclass(frozen=True)
class Combination:
    """The gearheads a maker lists with one motor family (maxon's modular system).

    ``name``: the motor family, the part of a motor id before its first "-" (``RE25``);
    ``gearheads``: the gearhead families listed with it, each the part of a gearhead id before its
    first "-" (``GP32C``); ``source``: where the table says so."""

    name: str
    gearheads: tuple[str, ...]
    source: str = ""

    def __post_init__(self) -> None:
        values, problems = self.check(self.__dict__)
        if problems:
            raise ParameterError([f"combination {self.name}: {problem}" for problem in problems])
        object.__setattr__(self, "gearheads", values["gearheads"])

    @classmethod
    def check(cls, values: Mapping) -> tuple[dict, list[str]]:
        """The entry ``values`` checked, every problem at once; the values to keep (lists as tuples)."""
        problems, clean = [], {}
        items = values.get("gearheads")
        if items is None:
            problems.append("gearheads is missing (a required list)")
        elif not (isinstance(items, (list, tuple)) and all(isinstance(i, str) and i for i in items)):
            problems.append(f"gearheads must be a list of gearhead families (GP32C), got {shown(items)}")
        else:
            clean["gearheads"] = tuple(items)
        if not isinstance(values.get("source", ""), str):
            problems.append(f"source must be a text, got {shown(values['source'])}")
        return clean, problems


def family(part_id: str) -> str:
    """The family of a catalog part: its id's part before the first "-" (``RE25``, ``GP32C``)."""
    return part_id.split("-", 1)[0]


_KINDS = {"motors": DCMotor, "screws": LeadScrew, "gearheads": Gearhead, "amplifiers": Amplifier, "brakes": Brake,
          "supplies": Supply, "combinations": Combination}

_SINGULAR = {"supplies": "supply", "combinations": "combination"}


@cache
def _table(name: str) -> dict:
    with resources.files(__package__).joinpath("data", name).open("rb") as handle:
        return tomllib.load(handle)


def _entry_problems(kind: str, item_id: str, fields: Mapping) -> list[str]:
    """Every problem of catalog entry ``[kind.item_id]``: unknown fields, and what the part's own
    check (``check`` of :class:`DCMotor`, :class:`LeadScrew`, :class:`Gearhead`,
    :class:`Amplifier`: types, ranges, relations) finds in the others, missing ones included."""
    cls = _KINDS[kind]
    known = set(cls.__dataclass_fields__) - {"name"}
    unknown = sorted(set(fields) - known, key=str)
    problems = [f"unknown field(s) {', '.join(unknown)} (known: {', '.join(sorted(known))})"] if unknown else []
    _, found = cls.check({"name": item_id, **{key: value for key, value in fields.items() if key in known}})
    return problems + found


def _build(kind: str, item_id: str, fields: Mapping, where: str):
    """Part ``[kind.item_id]`` of catalog ``where``, or a ParameterError with every problem of the
    entry, each naming the file, the entry and the field."""
    problems = _entry_problems(kind, item_id, fields)
    if problems:
        raise ParameterError([f"{where} [{kind}.{item_id}]: {problem}" for problem in problems])
    return _KINDS[kind](name=item_id, **fields)


@dataclass(frozen=True)
class Catalog:
    """Motors, screws, gearheads and amplifiers by id: the built-in entries, and those of a user's
    file on top."""

    motors: Mapping[str, dict] = field(default_factory=lambda: dict(_table("motors.toml")))
    screws: Mapping[str, dict] = field(default_factory=lambda: dict(_table("screws.toml")))
    gearheads: Mapping[str, dict] = field(default_factory=lambda: dict(_table("gearheads.toml")))
    amplifiers: Mapping[str, dict] = field(default_factory=lambda: dict(_table("amplifiers.toml")))
    brakes: Mapping[str, dict] = field(default_factory=lambda: dict(_table("brakes.toml")))
    supplies: Mapping[str, dict] = field(default_factory=lambda: dict(_table("supplies.toml")))
    combinations: Mapping[str, dict] = field(default_factory=lambda: dict(_table("combinations.toml")))
    source: str = "the built-in catalog"
    _built: dict = field(default_factory=dict, init=False, repr=False, compare=False)
    """Entries built without overrides, by (kind, id): the parts are frozen, so one object serves
    every candidate that uses it (and a screening's lookups by part find it by identity)."""

    def motor_ids(self) -> list[str]:
        return list(self.motors)

    def screw_ids(self) -> list[str]:
        return list(self.screws)

    def gearhead_ids(self) -> list[str]:
        return list(self.gearheads)

    def amplifier_ids(self) -> list[str]:
        return list(self.amplifiers)

    def brake_ids(self) -> list[str]:
        return list(self.brakes)

    def supply_ids(self) -> list[str]:
        return list(self.supplies)

    def supply(self, supply_id: str) -> Supply:
        """Power supply ``supply_id``, validated."""
        return self._entry("supplies", supply_id)

    def combination(self, motor_id: str) -> Combination | None:
        """The maker's list of gearheads for motor ``motor_id``'s family, or None where the
        catalog has none (the pairing is then unconfirmed)."""
        name = family(motor_id)
        return self._entry("combinations", name) if name in self.combinations else None

    def listed(self, motor_id: str, gearhead_id: str) -> bool:
        """Whether the maker lists gearhead ``gearhead_id``'s family with motor ``motor_id``'s."""
        combination = self.combination(motor_id)
        return combination is not None and family(gearhead_id) in combination.gearheads

    def brake(self, brake_id: str) -> Brake:
        """Holding brake ``brake_id``, validated."""
        return self._entry("brakes", brake_id)

    def brakes_for(self, motor_id: str) -> list[Brake]:
        """The holding brakes that mount on motor ``motor_id``, in catalog order."""
        return [brake for brake in map(self.brake, self.brake_ids()) if brake.fits_motor(motor_id)]

    def gearhead(self, gearhead_id: str) -> Gearhead:
        """Gearhead ``gearhead_id``, validated."""
        return self._entry("gearheads", gearhead_id)

    def amplifier(self, amplifier_id: str) -> Amplifier:
        """Amplifier ``amplifier_id``, validated."""
        return self._entry("amplifiers", amplifier_id)

    def _entry(self, kind: str, item_id: str, overrides: Mapping | None = None):
        entries = getattr(self, kind)
        if item_id not in entries:
            singular = _SINGULAR.get(kind, kind[:-1])
            raise ParameterError(f"unknown {singular} {item_id!r} (catalog: {', '.join(entries)})")
        if overrides:
            return _build(kind, item_id, {**entries[item_id], **overrides}, self.source)
        if (kind, item_id) not in self._built:
            self._built[kind, item_id] = _build(kind, item_id, entries[item_id], self.source)
        return self._built[kind, item_id]

    def motor(self, motor_id: str, **overrides) -> DCMotor:
        """Motor ``motor_id``, validated; ``overrides`` change figures."""
        return self._entry("motors", motor_id, overrides)

    def screw(self, screw_id: str, **overrides) -> LeadScrew:
        """Screw ``screw_id``, validated; ``overrides`` change figures."""
        return self._entry("screws", screw_id, overrides)


def load_catalog(path: str | Path | None) -> Catalog:
    """The built-in catalog with the entries of ``path`` added or replacing (None: built-in only).

    Raises :class:`ParameterError` listing every problem of the file, each naming the file, the
    entry and the field: not TOML, a table other than ``motors``, ``screws``, ``gearheads``,
    ``amplifiers``, ``brakes``, ``supplies`` and ``combinations``, an entry that is not a table, an unknown or
    missing field, a figure of the wrong type (a text, a bool, an array where a number belongs,
    an integer no float holds, NaN), out of its plausible range (docs/refusals.md) or at odds
    with another (a core diameter above the diameter).
    """
    builtin = Catalog()
    if path is None:
        return builtin
    path = Path(path)
    data = load_toml(path, "catalog file", ParameterError)
    where = str(path)
    # every problem names the file (and the entry, and the field): one line lists them all
    problems = [f"{where}: unknown table [{key}] (known: {', '.join(_KINDS)})" for key in data if key not in _KINDS]
    tables = {kind: dict(getattr(builtin, kind)) for kind in _KINDS}
    for kind in _KINDS:
        entries = data.get(kind, {})
        if not isinstance(entries, dict):
            problems.append(f"{where}: [{kind}] must be a table of entries ([{kind}.<id>]), got {shown(entries)}")
            continue
        for item_id, fields in entries.items():
            if not isinstance(fields, dict):
                problems.append(f"{where}: [{kind}.{item_id}] must be a table of figures, got {shown(fields)}")
                continue
            found = _entry_problems(kind, item_id, fields)
            problems += [f"{where} [{kind}.{item_id}]: {problem}" for problem in found]
            if not found:
                tables[kind][item_id] = dict(fields)
    if problems:
        raise ParameterError(problems)
    return Catalog(**tables, source=str(path))


_BUILTIN = Catalog()


def motor_ids() -> list[str]:
    """Ids of the built-in catalog's motors, in file order."""
    return _BUILTIN.motor_ids()


def screw_ids() -> list[str]:
    """Ids of the built-in catalog's screws, in file order."""
    return _BUILTIN.screw_ids()


def load_motor(motor_id: str, **overrides) -> DCMotor:
    """The built-in catalog's motor ``motor_id``, validated; ``overrides`` change figures."""
    return _BUILTIN.motor(motor_id, **overrides)


def load_screw(screw_id: str, **overrides) -> LeadScrew:
    """The built-in catalog's screw ``screw_id``, validated; ``overrides`` change figures."""
    return _BUILTIN.screw(screw_id, **overrides)


def load_amplifier(amplifier_id: str) -> Amplifier:
    """The built-in catalog's amplifier ``amplifier_id``, validated."""
    return _BUILTIN.amplifier(amplifier_id)
