"""Engineers' units for the report's pages: rpm, mN m, mm, MPa, hours and years; the files keep SI.

A figure is stored in SI with its quantity table's unit (``pupu3_model.quantities``); the report
shows it as a drive engineer reads a data sheet: a motor's speed in rpm and its torque in mN m
(maxon's sheets), a gearhead's output torque in N m (maxon's gearhead sheets), lengths in mm, a
nut's pressure in MPa (N/mm^2), a screw's life in hours and years, a capacitance in mF. A ratio
(unit "1") shows no unit.
"""

from __future__ import annotations

import math

HOURS_PER_YEAR = 8766.0
"""[h] a year of 365.25 days, for a life in years."""

GEARHEAD_TORQUES = frozenset({"rms_screw_torque", "peak_screw_torque"})
"""Torques at a gearhead's output, read in N m as its sheet gives them (a motor's in mN m)."""

_SCALES: dict[str, tuple[str, float]] = {
    # SI unit -> (the unit shown, the factor from SI to it)
    "rad/s": ("rpm", 30.0 / math.pi),
    "N.m": ("mN m", 1e3),
    "m": ("mm", 1e3),
    "Pa": ("MPa", 1e-6),
    "Pa.m/s": ("MPa m/s", 1e-6),
    "F": ("mF", 1e3),
    "kg.m2": ("g cm2", 1e7),
    "1": ("", 1.0),
    "N.m/A": ("mN m/A", 1e3),
}


def unit_and_scale(unit: str, quantity: str = "") -> tuple[str, float]:
    """(the unit shown, the factor from SI to it) for a figure of SI ``unit`` and ``quantity``."""
    if unit == "N.m" and quantity in GEARHEAD_TORQUES:
        return "N m", 1.0
    return _SCALES.get(unit, (unit, 1.0))


def number(value: float) -> str:
    """Four significant digits, never an exponent; thousands grouped by a narrow space from
    10 000 on (``48 520 000``, ``20 000``, ``0.0001664``, ``12.35``)."""
    if value == 0.0 or not math.isfinite(value):
        return "0" if value == 0.0 else str(value)
    magnitude = math.floor(math.log10(abs(value)))
    if abs(value) >= 1e4:
        return f"{round(value, 3 - magnitude):,.0f}".replace(",", "\u202f")
    decimals = max(0, 3 - magnitude)
    text = f"{value:.{decimals}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text


def shown(value: float, unit: str, quantity: str = "") -> str:
    """``value`` [SI ``unit``] as the report prints it, with its unit: ``1200 rpm``, ``52.3 mN m``,
    ``48 500 000 h (5 533 years)``."""
    if unit == "h":
        years = value / HOURS_PER_YEAR
        return f"{number(value)} h ({number(years)} year{'' if years == 1 else 's'})"
    shown_unit, scale = unit_and_scale(unit, quantity)
    return f"{number(value * scale)} {shown_unit}".rstrip()
