"""How a catalog part's figures are checked: their declared types, and plausibility bounds.

A part (:class:`~motor_models.motor.DCMotor`, :class:`~motor_models.screw.LeadScrew`,
:class:`~motor_models.components.Gearhead`, :class:`~motor_models.components.Amplifier`) checks
its fields in two passes that each report every problem:

1. :func:`field_problems`: each field against the type its dataclass declares (``float``,
   ``float | None``, ``bool``, ``int``, ``str``), numbers read as every TOML number is
   (:func:`pupu3_model.files.number_problem`);
2. its rule function (``motor_rules``, ``screw_rules``, ``gear_rules``, ``gearhead_rules``,
   ``amplifier_rules``): a :class:`Bound` per figure and the relations between figures, as
   ``(ok, message, value)`` triples that run on floats and, for the drive's figures, on the
   native build's symbols (fmu_src/native/models.py), so the native FMU refuses what the
   Python one does, in the same words.

A figure whose type is wrong is None in the second pass, and the rules that need it are skipped:
the problems of both passes are reported together.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from pupu3_model.files import number_problem, shown

Rule = tuple[Any, str, Any]
"""``(ok, message, value)``: ``message % value`` says what is wrong when ``ok`` is false; ``value``
one number or a tuple of them (a relation prints both)."""


def number_text(value: float) -> str:
    """``value`` as a bound prints it: plainly from 0.001 to 1000, else as a power of ten
    without a padded exponent (1e-7, 1e4), the way a data sheet's range reads."""
    if value == 0.0 or 1e-3 <= abs(value) < 1e4:
        return f"{value:g}"
    mantissa, _, exponent = f"{value:.6e}".partition("e")
    return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"


@dataclass(frozen=True)
class Bound:
    """The plausible range of one figure: [low, high] in ``unit`` (``(low, high]`` when
    ``low_open``). Beyond it is no real part but a typo (``1e300``, a unit slip), and the models
    would overflow or divide by zero on it."""

    low: float
    high: float
    unit: str = ""
    low_open: bool = False

    def text(self) -> str:
        """``[0.001, 1000] Ohm``, as messages and docs/refusals.md print it."""
        opening = "(" if self.low_open else "["
        return f"{opening}{number_text(self.low)}, {number_text(self.high)}]" + (f" {self.unit}" if self.unit else "")

    def holds(self, value: Any, ops: Any) -> Any:
        """Whether ``value`` (a float or a symbol) lies within: a bool, or a symbolic condition."""
        above = value > self.low if self.low_open else value >= self.low
        return ops.all_of(above, value <= self.high)


def bound_rules(bounds: Mapping[str, Bound], values: Mapping[str, Any], ops: Any, optional: Iterable[str] = (),
                prefix: str = "") -> list[Rule]:
    """One rule per figure of ``bounds`` that ``values`` has and knows (not None). An
    ``optional`` figure is unknown as None; on symbols, the drive FMU's parameters, it is unknown
    as 0 (an FMU parameter always has a value), so 0 passes there. ``prefix`` starts each name
    in the messages (``gear`` for the gear's)."""
    optional = set(optional)
    rules = []
    for name, bound in bounds.items():
        value = values.get(name)  # absent: a figure the drive FMU has no parameter for
        if value is None:
            continue
        ok = bound.holds(value, ops)
        if ops.symbolic and name in optional:
            ok = ops.any_of(value == 0.0, ok)
        rules.append((ok, f"{prefix}{name} must lie in {bound.text()}, got %.15g", value))
    return rules


def known(values: Mapping[str, Any], *names: str) -> bool:
    """Whether every figure ``names`` is in ``values`` and known (a relation between them can be checked)."""
    return all(values.get(name) is not None for name in names)


def _required(item: dataclasses.Field) -> bool:
    return item.default is dataclasses.MISSING and item.default_factory is dataclasses.MISSING


def field_problems(cls: type, values: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """Each field of dataclass ``cls`` in ``values`` checked against its declared type: the
    values to keep (a number as a float, a wrongly typed one as None, an absent one as its
    default) and a problem for each field that is missing (a required one) or of the wrong type,
    naming it."""
    clean: dict[str, Any] = {}
    problems = []
    for item in dataclasses.fields(cls):
        if item.name not in values:
            if _required(item):
                problems.append(f"{item.name} is missing (a required figure)")
            elif item.default is not dataclasses.MISSING:  # the rules relating it to others see what the part will
                clean[item.name] = item.default
            continue
        value = values[item.name]
        declared = str(item.type)
        optional = declared.endswith(" | None")
        kind = declared.removesuffix(" | None")
        clean[item.name] = None
        if value is None and optional:
            continue
        if kind == "float":
            wanted = "a finite number (or absent)" if optional else "a finite number"
            problem = number_problem(item.name, value, wanted)
            if problem is None:
                clean[item.name] = float(value)
        elif kind == "bool":
            problem = None if isinstance(value, bool) else f"{item.name} must be true or false, got {shown(value)}"
        elif kind == "int":
            problem = (None if isinstance(value, int) and not isinstance(value, bool)
                       else f"{item.name} must be a whole number, got {shown(value)}")
        elif kind == "str":
            problem = None if isinstance(value, str) else f"{item.name} must be a text, got {shown(value)}"
        elif kind == "tuple[str, ...]":  # names of the part's own fields (its assumed figures, say)
            names = {f.name for f in dataclasses.fields(cls)}
            if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
                problem = f"{item.name} must be a list of field names, got {shown(value)}"
            else:
                unknown = [v for v in value if v not in names]
                problem = (f"{item.name} names no field {', '.join(map(repr, unknown))}"
                           f" (fields: {', '.join(sorted(names))})" if unknown else None)
                value = tuple(value)
        else:  # a field added with a type this check does not know: the programmer's to add here
            raise TypeError(f"{cls.__name__}.{item.name}: no check for its type {declared}")
        if problem is None:
            clean[item.name] = clean[item.name] if kind == "float" else value
        else:
            problems.append(problem)
    return clean, problems
