"""Reserves: how far below a maker's limit (or above a maker's minimum) a sizing check's value must stay.

Each check's limit is the maker's limit with a reserve r: an "at most" check passes when
``value (1 + r) <= limit_maker`` (its limit is ``limit_maker / (1 + r)``), an "at least" check
when ``value >= limit_maker (1 + r)``. A reserve of 0.1 is Parker's "torque margin"
``(T_available - T_required) / T_required >= 10 %``. Every margin pupu3 shows is against the
limit with its reserve.

The defaults (:data:`RESERVES`) are what a machine builder would keep; each names its source
or says it is pupu3's choice (docs/sizing.md lists them). They are set per check in the
``[reserves]`` table of a duty-cycle file (keys: the fields of :class:`Reserves`), or all at
once by ``pupu3 size --reserve FRACTION``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

from pupu3_model.errors import ParameterError
from pupu3_model.files import number_problem, shown

MAX_RESERVE = 10.0
"""The largest reserve accepted: a value 11 times below its limit is no reserve but a typo."""

RESERVES: dict[str, tuple[float, str]] = {
    # key: (default, where the default comes from)
    "rms_torque": (0.10, "Parker, torque margin of at least 10 % for servo motors; maxon gives no tolerances"
                         " of k_M, R or R_th"),
    "rms_current": (0.10, "as rms_torque"),
    "peak_torque": (0.10, "Parker, torque margin of at least 10 % for servo motors"),
    "peak_voltage": (0.05, "pupu3's choice: room for the position loop's corrections beyond the feedforward"),
    "peak_speed": (0.05, "pupu3's choice: room for the loop's speed overshoot"),
    "inertia_ratio": (0.0, "none: the ratio's limit (about 10) is itself a builder's rule of thumb"),
    "screw_speed": (0.0, "none: HIWIN's 0.8 n_k is the reserve on the critical speed"),
    "buckling": (0.0, "none: HIWIN's 0.5 F_k is the reserve on the buckling load"),
    "screw_life": (0.0, "none: HIWIN's operating factor f_p (1.2) is the reserve on the load"),
    "static_safety": (0.0, "none: THK's least static safety factor (2) is the reserve"),
    "nut_sliding_speed": (0.0, "none: the nut maker's figure, given in the user's catalog"),
    "nut_pressure": (0.0, "as nut_sliding_speed"),
    "nut_pv": (0.0, "as nut_sliding_speed"),
    "winding": (0.10, "pupu3's choice, on the allowed rise: maxon gives no tolerance of R_th"),
    "gearhead_input_speed": (0.0, "none found"),
    "gearhead_continuous_torque": (0.10, "Reckon Drives, application factor K_a 1.1 for a servo motor in"
                                         " continuous stable duty (1.7 for fast pick-and-place)"),
    "gearhead_intermittent_torque": (0.10, "as gearhead_continuous_torque"),
    "gearhead_axial_load": (0.0, "none found"),
    "amplifier_continuous_current": (0.10, "pupu3's choice, as the motor's RMS current"),
    "amplifier_peak_current": (0.10, "pupu3's choice, as the motor's peak torque"),
    "amplifier_output_voltage": (0.05, "pupu3's choice, as peak_voltage"),
    "amplifier_peak_duration": (0.0, "none: maxon's duration is an upper bound already ('< 15 s')"),
    "bus_voltage": (0.0, "none: the supply's overvoltage threshold is the limit"),
    "tracking_error": (0.0, "none: the limit is the application's"),
    "holding_brake": (0.5, "pupu3's choice: a holding brake of at least 1.5 times the worst static torque"),
}
"""Reserve key -> (default fraction, its source or 'pupu3's choice')."""


@dataclass(frozen=True)
class Reserves:
    """Each check's reserve, a fraction (:data:`RESERVES` gives each default and its source)."""

    rms_torque: float = RESERVES["rms_torque"][0]
    rms_current: float = RESERVES["rms_current"][0]
    peak_torque: float = RESERVES["peak_torque"][0]
    peak_voltage: float = RESERVES["peak_voltage"][0]
    peak_speed: float = RESERVES["peak_speed"][0]
    inertia_ratio: float = RESERVES["inertia_ratio"][0]
    screw_speed: float = RESERVES["screw_speed"][0]
    buckling: float = RESERVES["buckling"][0]
    screw_life: float = RESERVES["screw_life"][0]
    static_safety: float = RESERVES["static_safety"][0]
    nut_sliding_speed: float = RESERVES["nut_sliding_speed"][0]
    nut_pressure: float = RESERVES["nut_pressure"][0]
    nut_pv: float = RESERVES["nut_pv"][0]
    winding: float = RESERVES["winding"][0]
    gearhead_input_speed: float = RESERVES["gearhead_input_speed"][0]
    gearhead_continuous_torque: float = RESERVES["gearhead_continuous_torque"][0]
    gearhead_intermittent_torque: float = RESERVES["gearhead_intermittent_torque"][0]
    gearhead_axial_load: float = RESERVES["gearhead_axial_load"][0]
    amplifier_continuous_current: float = RESERVES["amplifier_continuous_current"][0]
    amplifier_peak_current: float = RESERVES["amplifier_peak_current"][0]
    amplifier_output_voltage: float = RESERVES["amplifier_output_voltage"][0]
    amplifier_peak_duration: float = RESERVES["amplifier_peak_duration"][0]
    bus_voltage: float = RESERVES["bus_voltage"][0]
    tracking_error: float = RESERVES["tracking_error"][0]
    holding_brake: float = RESERVES["holding_brake"][0]

    def __post_init__(self) -> None:
        problems = [problem for name, value in vars(self).items() if (problem := reserve_problem(name, value))]
        if problems:
            raise ParameterError(problems)

    @classmethod
    def every(cls, fraction: float) -> Reserves:
        """The same reserve on every check (``pupu3 size --reserve FRACTION``)."""
        return cls(**dict.fromkeys(RESERVES, fraction))

    def with_table(self, table: Mapping, where: str) -> Reserves:
        """These reserves with the entries of a ``[reserves]`` table on top; every problem of the
        table (an unknown key, a value that is no fraction in [0, 10]) at once, each naming
        ``where`` and the key, as a :class:`ParameterError`."""
        if not isinstance(table, Mapping):
            raise ParameterError(f"{where}: [reserves] must be a table of fractions, got {shown(table)}")
        unknown = sorted(str(key) for key in table if key not in RESERVES)
        problems = [f"{where} [reserves]: unknown key(s) {', '.join(unknown)} (known: {', '.join(RESERVES)})"
                    ] if unknown else []
        problems += [f"{where} [reserves]: {problem}" for key, value in table.items() if key in RESERVES
                     and (problem := reserve_problem(key, value))]
        if problems:
            raise ParameterError(problems)
        return dataclasses.replace(self, **{key: float(value) for key, value in table.items()})


def reserve_problem(key: str, value: object) -> str | None:
    """Why ``value`` is no reserve for ``key`` (a fraction in [0, :data:`MAX_RESERVE`]), or None."""
    problem = number_problem(key, value, "a fraction in [0, 10]")
    if problem is None and not 0.0 <= float(value) <= MAX_RESERVE:  # type: ignore[arg-type]
        problem = f"{key} must be a fraction in [0, 10], got {shown(value)}"
    return problem


def reserved(limit_maker: float, reserve: float, bound: str = "at most") -> float:
    """The limit a check's value is held to: ``limit_maker / (1 + reserve)`` for an "at most"
    check, ``limit_maker (1 + reserve)`` for an "at least" one (same unit as ``limit_maker``)."""
    return limit_maker * (1.0 + reserve) if bound == "at least" else limit_maker / (1.0 + reserve)
