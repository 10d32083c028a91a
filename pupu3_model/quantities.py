"""One name per quantity: units and descriptions of every CSV column and FMU variable.

The same spelling is a CSV column of ``pupu3 dynamics``, an FMU variable and a Python attribute.
Units are SI, written the way FMI's UnitDefinitions and the README's glossary write them.
"""

from __future__ import annotations

from .parameters import LEGS, SCALAR_FIELDS, parameter_description, parameter_unit

_PLATFORM = {
    "t": ("s", "time"),
    "x": ("m", "position of the platform centre G along x0 (base frame)"),
    "y": ("m", "position of G along y0"),
    "z": ("m", "position of G along z0 (z0 points down)"),
    "vx": ("m/s", "velocity of G along x0"),
    "vy": ("m/s", "velocity of G along y0"),
    "vz": ("m/s", "velocity of G along z0 (negative: moving up)"),
    "ax": ("m/s2", "acceleration of G along x0"),
    "ay": ("m/s2", "acceleration of G along y0"),
    "az": ("m/s2", "acceleration of G along z0"),
}
_PER_LEG = {
    "lambda": ("m", "nut displacement of leg {leg} along its rail axis z1 from the central configuration"),
    "lambda_dot": ("m/s", "nut velocity of leg {leg} along z1"),
    "lambda_ddot": ("m/s2", "nut acceleration of leg {leg} along z1"),
    "f10": ("N", "force of actuator {leg} on its nut along +z1 (eq. 15)"),
    "f21": ("N", "leg {leg}: force of the nut on cross 2 along joint axis z2 (eq. 16)"),
    "f32": ("N", "leg {leg}: force of cross 2 on the leg rod along joint axis z3 (eq. 17)"),
    "f43": ("N", "leg {leg}: force of the leg rod on cross 4 along joint axis z4 = -z3 (eq. 18)"),
    "f54": ("N", "leg {leg}: force of cross 4 on the platform along joint axis z5 = -z2 (eq. 19)"),
}

QUANTITIES: dict[str, tuple[str, str]] = dict(_PLATFORM)
"""name -> (unit, description) for every platform, leg and parameter quantity."""
for _family, (_unit, _text) in _PER_LEG.items():
    for _leg in LEGS:
        QUANTITIES[f"{_family}_{_leg}"] = (_unit, _text.format(leg=_leg))
for _name in SCALAR_FIELDS:
    QUANTITIES[_name] = (parameter_unit(_name), parameter_description(_name))


def unit(name: str) -> str:
    """SI unit of a quantity by its one name, e.g. ``unit("f10_A") == "N"``."""
    return QUANTITIES[name][0]


def description(name: str) -> str:
    """One-line description of a quantity by its one name."""
    return QUANTITIES[name][1]
