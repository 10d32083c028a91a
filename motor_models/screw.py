"""Lead screw (ball or trapezoidal) and the gear between motor and screw, SI units."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pupu3_model.errors import ParameterError
from pupu3_model.files import shown
from pupu3_model.scalar_ops import FLOAT_OPS

from .sampled import per_column, trapezoid
from .validation import Bound, bound_rules, field_problems, known

STEEL_DENSITY = 7800.0  # kg/m^3
# end fixity -> (buckling factor f_k, critical-speed factor f_n), HIWIN catalogue
END_FIXITY = {
    "fixed-fixed": (1.0, 1.0),
    "fixed-supported": (0.5, 0.692),
    "supported-supported": (0.25, 0.446),
    "fixed-free": (0.0625, 0.147),
}
CRITICAL_SPEED_USE = 0.8  # use at most 0.8 of the critical speed
BUCKLING_USE = 0.5  # and at most half of the buckling load
DN_LIMIT = 70000.0  # rolled screws: d [mm] * n [rpm] <= 70000


SCREW_BOUNDS: dict[str, Bound] = {
    # the built-in catalog's range in the comments: each bound leaves it two decades or more
    "lead": Bound(1e-5, 1.0, "m"),  # 0.003 .. 0.01
    "diameter": Bound(1e-5, 10.0, "m"),  # 0.012 .. 0.025
    "core_diameter": Bound(1e-5, 10.0, "m"),  # 0.0085 .. 0.0218, below the diameter
    "length": Bound(1e-3, 100.0, "m"),  # 0.4
    "efficiency": Bound(0.0, 1.0, low_open=True),  # 0.36 .. 0.9
    "back_efficiency": Bound(0.0, 1.0),  # 0 .. 0.8, at most the efficiency
    "inertia": Bound(0.0, 100.0, "kg m2"),  # derived: 6.4e-6 .. 3.8e-5
    "dynamic_load": Bound(0.1, 1e7, "N"),  # 5100 .. 16100
    "static_load": Bound(0.1, 1e7, "N"),  # 10100 .. 44900
    "thread_depth": Bound(1e-6, 1.0, "m"),  # 0.0015, at most the thread's (diameter - core_diameter) / 2
    "nut_length": Bound(1e-4, 10.0, "m"),
    "max_nut_pressure": Bound(1e3, 1e10, "Pa"),  # a sliding nut: some 1e7 (10 N/mm2)
    "max_pv": Bound(1e2, 1e10, "Pa m/s"),  # some 1e6 to 1e7
    "max_sliding_speed": Bound(1e-4, 100.0, "m/s"),  # some 0.1 to 1
}
"""The plausible range of each of a screw's figures (docs/refusals.md lists them)."""
SCREW_OPTIONAL = ("inertia", "dynamic_load", "static_load", "thread_depth", "nut_length", "max_nut_pressure", "max_pv",
                  "max_sliding_speed")
"""The figures that may be unknown (None; in the drive FMU, 0) or, the inertia, derived."""
MAX_STARTS = 10
"""The most starts a thread has (pitch = lead / starts)."""


def screw_rules(values, ops=FLOAT_OPS) -> list[tuple]:
    """The ranges of a screw's figures ``values`` (by name; one None is unknown, derived or of the
    wrong type, and its rules are skipped), as ``(ok, message, value)``, ``message % value``
    saying what is wrong: floats, or the native build's symbols (there 0 is an unknown load
    rating; the figures the drive FMU has no parameter for are absent)."""
    rules = bound_rules(SCREW_BOUNDS, values, ops, SCREW_OPTIONAL)
    if known(values, "core_diameter", "diameter"):  # the root of the thread lies inside its crest
        rules.append((values["core_diameter"] < values["diameter"],
                      "core_diameter must be below diameter, got %.15g and %.15g m",
                      (values["core_diameter"], values["diameter"])))
    if known(values, "back_efficiency", "efficiency"):  # friction takes from both ways: no screw gives back more
        rules.append((values["back_efficiency"] <= values["efficiency"],
                      "back_efficiency must be at most efficiency, got %.15g and %.15g",
                      (values["back_efficiency"], values["efficiency"])))
    if known(values, "back_efficiency", "lead", "diameter"):
        # a self-locking screw's lowering torque takes its lead angle from d - lead / 2 (lowering_efficiency):
        # a lead of two diameters would make it negative, and no such screw locks
        back, lead, diameter = values["back_efficiency"], values["lead"], values["diameter"]
        rules.append((ops.any_of(back != 0.0, lead < 2.0 * diameter),
                      "a self-locking screw (back_efficiency 0) needs a lead below twice its diameter, got %.15g and"
                      " %.15g m", (lead, diameter)))
    if known(values, "thread_depth", "diameter", "core_diameter"):  # a nut engages no deeper than the thread is
        depth, thread = values["thread_depth"], 0.5 * (values["diameter"] - values["core_diameter"])
        # a depth written as exactly (d - d3) / 2 must pass whatever the subtraction rounds to
        rules.append((depth <= thread * (1.0 + 1e-9),
                      "thread_depth must be at most (diameter - core_diameter) / 2, got %.15g and %.15g m",
                      (depth, thread)))
    return rules


@dataclass(frozen=True)
class LeadScrew:
    """A lead screw driving the nut along its rail.

    Parameters
    ----------
    lead : nut travel per screw turn [m].
    efficiency : forward efficiency, motor driving the load (0, 1].
    back_efficiency : back-driving efficiency, load driving the motor [0, 1); 0 is self-locking.
    diameter : nominal diameter [m]; core_diameter : root diameter [m] (critical speed, buckling).
    length : unsupported length [m] (default 0.4 m: the rails' stroke with margin).
    end_fixity : one of :data:`END_FIXITY` (default fixed-supported).
    inertia : rotating inertia [kg m^2]; default ``pi rho d^4 L / 32`` of a steel shaft.
    dynamic_load, static_load : load ratings [N] (ball screws), None when unknown.
    thread_depth, nut_length : a sliding nut's flank engagement depth H1 and length [m] (None:
        unknown; both give the nut's bearing area, hence its pressure and PV).
    starts : the thread's number of starts (pitch = lead / starts).
    max_nut_pressure [Pa], max_pv [Pa m/s], max_sliding_speed [m/s] : a sliding nut's limits
        from its maker, None when unknown (then the figures are reported, not checked).
    """

    name: str
    lead: float
    efficiency: float
    back_efficiency: float
    diameter: float
    core_diameter: float
    length: float = 0.4
    end_fixity: str = "fixed-supported"
    inertia: float | None = None
    dynamic_load: float | None = None
    static_load: float | None = None
    rolled: bool = True
    thread_depth: float | None = None
    nut_length: float | None = None
    starts: int = 1
    max_nut_pressure: float | None = None
    max_pv: float | None = None
    max_sliding_speed: float | None = None
    notes: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        values, problems = self.check(self.__dict__)
        if problems:
            raise ParameterError([f"screw {self.name}: {problem}" for problem in problems])
        for name, value in values.items():
            object.__setattr__(self, name, value)  # an integer figure as the float it stands for
        if self.inertia is None:
            object.__setattr__(self, "inertia", math.pi * STEEL_DENSITY * self.diameter**4 * self.length / 32.0)

    @classmethod
    def check(cls, values: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
        """The figures ``values`` (by field name; a required one may be missing) checked, every
        problem at once: types (:func:`~motor_models.validation.field_problems`), then
        :func:`screw_rules`, the end fixity and the starts. Returns the values to keep and the
        problems; the catalog asks this of an entry."""
        clean, problems = field_problems(cls, values)
        problems += [message % value for ok, message, value in screw_rules(clean) if not ok]
        fixity = clean.get("end_fixity")
        if fixity is not None and fixity not in END_FIXITY:
            problems.append(f"end_fixity must be one of {', '.join(END_FIXITY)}, got {shown(fixity)}")
        starts = clean.get("starts")
        if starts is not None and not 1 <= starts <= MAX_STARTS:
            problems.append(f"starts must be a whole number in [1, {MAX_STARTS}], got {shown(starts)}")
        return clean, problems

    @property
    def pitch_diameter(self) -> float:
        """d2 [m], taken as the mean of the nominal and core diameters."""
        return 0.5 * (self.diameter + self.core_diameter)

    @property
    def nut_bearing_area(self) -> float | None:
        """[m^2] the flank area a sliding nut bears its load on: pi d2 H1 z, z = nut length /
        pitch engaged turns (the usual lead-screw nut pressure rule, p = F / (pi d2 H1 z)); None
        when the thread depth or the nut length is unknown."""
        if self.thread_depth is None or self.nut_length is None:
            return None
        turns = self.nut_length / (self.lead / self.starts)
        return math.pi * self.pitch_diameter * self.thread_depth * turns

    @property
    def self_locking(self) -> bool:
        """True when the load cannot drive the motor (back_efficiency 0)."""
        return self.back_efficiency == 0.0

    @property
    def lowering_efficiency(self) -> float:
        """The torque per unit of ideal torque when the load moves with its force: the
        back-driving efficiency, or for a self-locking screw the negative
        ``tan(lambda - rho') / tan(lambda)`` (lead angle lambda, friction angle rho' from the
        forward efficiency ``tan(lambda) / tan(lambda + rho')``, single-start thread with pitch
        diameter d - lead / 2): the motor must then drive the nut with ``F (d2/2) tan(rho' -
        lambda)`` to lower it."""
        return lowering_efficiency(self.lead, self.diameter, self.efficiency, self.back_efficiency)

    @property
    def critical_speed(self) -> float:
        """Critical (whirling) speed [rad/s], HIWIN: n_k = 2.71e8 f_n d_k / l^2 rpm (mm)."""
        f_n = END_FIXITY[self.end_fixity][1]
        rpm = 2.71e8 * f_n * (self.core_diameter * 1e3) / (self.length * 1e3) ** 2
        return rpm * 2.0 * math.pi / 60.0

    @property
    def permissible_speed(self) -> float:
        """The lower of 0.8 x critical speed and, for rolled screws, the DN limit [rad/s]."""
        speed = CRITICAL_SPEED_USE * self.critical_speed
        if self.rolled:
            speed = min(speed, DN_LIMIT / (self.diameter * 1e3) * 2.0 * math.pi / 60.0)
        return speed

    @property
    def buckling_load(self) -> float:
        """Euler buckling load [N], HIWIN: F_k = 4.072e5 f_k d_k^4 / l^2 (mm)."""
        f_k = END_FIXITY[self.end_fixity][0]
        return 4.072e5 * f_k * (self.core_diameter * 1e3) ** 4 / (self.length * 1e3) ** 2

    @property
    def permissible_axial_load(self) -> float:
        """Half the buckling load [N]."""
        return BUCKLING_USE * self.buckling_load

    def replace(self, **changes) -> LeadScrew:
        if "inertia" not in changes and ("diameter" in changes or "length" in changes):
            changes["inertia"] = None
        return dataclasses.replace(self, **changes)


def lead_tangent(lead, diameter):
    """tan(lambda) of a thread's lead angle lambda, ``lead / (pi (d - lead / 2))``: the pitch
    diameter of a single-start thread taken as d - lead / 2 (``lead`` and ``diameter`` [m]; floats
    or the native build's symbols)."""
    return lead / (math.pi * (diameter - 0.5 * lead))


def friction_angle(lead, diameter, efficiency, ops=FLOAT_OPS):
    """[rad] the friction angle rho' a sliding thread's forward ``efficiency`` implies: the root of
    ``efficiency = tan(lambda) / tan(lambda + rho')`` (:func:`lead_tangent`); rho' = atan(mu /
    cos(alpha / 2)) for a friction coefficient mu on flanks of angle alpha."""
    tan_lead = lead_tangent(lead, diameter)
    return ops.atan(tan_lead / efficiency) - ops.atan(tan_lead)


def thread_efficiencies(lead: float, diameter: float, friction: float) -> tuple[float, float]:
    """A sliding thread's (forward, back-driving) efficiency at friction angle ``friction`` [rad]:
    ``tan(lambda) / tan(lambda + rho')`` and ``tan(lambda - rho') / tan(lambda)``, the latter 0
    when the thread is self-locking (rho' >= lambda; it then lowers a load at the negative
    :func:`lowering_efficiency`)."""
    tan_lead = lead_tangent(lead, diameter)
    lead_angle = math.atan(tan_lead)
    forward = tan_lead / math.tan(lead_angle + friction)
    back = math.tan(lead_angle - friction) / tan_lead if friction < lead_angle else 0.0
    return forward, back


def _locked_lowering(lead, diameter, efficiency, back_efficiency, ops):
    tan_lead = lead_tangent(lead, diameter)
    lead_angle = ops.atan(tan_lead)
    return ops.tan(lead_angle - friction_angle(lead, diameter, efficiency, ops)) / tan_lead


def _back_driven_lowering(lead, diameter, efficiency, back_efficiency, ops):
    return back_efficiency


def lowering_efficiency(lead, diameter, efficiency, back_efficiency, ops=FLOAT_OPS):
    """:attr:`LeadScrew.lowering_efficiency` from the screw's figures (floats, or the native
    build's symbols): ``back_efficiency``, or when it is 0 (self-locking) the negative
    ``tan(lambda - rho') / tan(lambda)`` with tan(lambda) = lead / (pi (d - lead / 2)) and
    rho' from the forward efficiency tan(lambda) / tan(lambda + rho')."""
    return ops.branch(back_efficiency == 0.0, _locked_lowering, _back_driven_lowering, lead, diameter, efficiency,
                      back_efficiency, ops)


MAX_GEAR_RATIO = 1000.0
"""The largest gear ratio (motor turns per screw turn) pupu3 takes: beyond, a typo."""
MIN_GEAR_RATIO = 1.0 / MAX_GEAR_RATIO
"""The smallest: a speed-up of more than 1000 is a typo too (and 1e-300 would make the nut's
travel per motor radian overflow)."""


GEAR_BOUNDS: dict[str, Bound] = {
    "ratio": Bound(MIN_GEAR_RATIO, MAX_GEAR_RATIO),  # the gearheads: 3.5 .. 128
    "efficiency": Bound(0.0, 1.0, low_open=True),  # 0.59 .. 0.9
    "inertia": Bound(0.0, 1.0, "kg m2"),  # at the motor shaft; the gearheads: 4e-8 .. 1.5e-6
}
"""The plausible range of a gear's (and a gearhead's) figures (docs/refusals.md lists them)."""


def gear_rules(values, ops=FLOAT_OPS) -> list[tuple]:
    """The ranges of a gear's ``ratio``, ``efficiency`` and ``inertia`` (by name in ``values``; a
    None is of the wrong type and skipped), as ``(ok, message, value)``: floats, or the native
    build's symbols."""
    return bound_rules(GEAR_BOUNDS, values, ops, prefix="gear ")


@dataclass(frozen=True)
class Gear:
    """Gear between motor and screw: ``ratio`` motor turns per screw turn, its efficiency, and
    its inertia [kg m^2] seen at the motor shaft. The default is a direct coupling."""

    ratio: float = 1.0
    efficiency: float = 1.0
    inertia: float = 0.0

    def __post_init__(self) -> None:
        values, problems = field_problems(Gear, self.__dict__)
        problems += [message % value for ok, message, value in gear_rules(values) if not ok]
        if problems:
            raise ParameterError(problems)
        for name, value in values.items():
            object.__setattr__(self, name, value)


def mean_cubic_load(force, screw_speed, t, dwell: float = 0.0):
    """HIWIN's mean load and mean speed of a ball screw over one duty cycle (catalogue
    BS-08-2-EN, F 3.19 and F 3.20 in integral form).

    ``force`` [N] is the axial load and ``screw_speed`` [rad/s] the screw's speed, sampled at
    ``t`` [s], one series (N,) or columns (N, M); a ``dwell`` [s] at rest follows (it lowers the
    mean speed, not the mean load). Returns (F_m [N], n_m [rad/s]), floats or (M,) arrays:
    F_m = (int |F|^3 |n| dt / int |n| dt)^(1/3), the load that gives the same life as the
    varying one, and n_m = int |n| dt / (duration + dwell); both 0 where the screw never turns.
    """
    force, speed = np.abs(np.asarray(force, dtype=float)), np.abs(np.asarray(screw_speed, dtype=float))
    turned = np.asarray(trapezoid(speed, t))
    cubed = np.asarray(trapezoid(force**3 * speed, t))
    turns = turned > 0.0
    mean_load = np.where(turns, np.cbrt(cubed / np.where(turns, turned, 1.0)), 0.0)
    return per_column(mean_load), per_column(turned / (float(t[-1] - t[0]) + dwell))


def l10_life_hours(dynamic_load, mean_load, mean_speed, operating_factor: float):
    """Nominal (L10, 90 % reliability) life of a ball screw in hours, HIWIN's F 3.17 and F 3.24:
    L = (C_dyn / (F_m f_p))^3 10^6 revolutions at the mean speed ``mean_speed`` [rad/s]:
    L_h = L / (60 n_m[rpm]). ``operating_factor`` f_p: 1.1-1.2 without impact, 1.3-1.8 normal.
    Infinite when the screw does not turn or carries no load. Floats or arrays alike."""
    mean_load, mean_speed = np.asarray(mean_load, dtype=float), np.asarray(mean_speed, dtype=float)
    works = (mean_speed > 0.0) & (mean_load > 0.0)
    revolutions = (dynamic_load / (np.where(works, mean_load, 1.0) * operating_factor)) ** 3 * 1e6
    hours = revolutions / (np.where(works, mean_speed, 1.0) * 60.0 / (2.0 * math.pi) * 60.0)
    return per_column(np.where(works, hours, math.inf))


def sliding_speed(screw_speed, lead, pitch_diameter):
    """[m/s] speed at which the flanks of a sliding (trapezoidal) nut slide on the thread: the
    helix's circumferential speed over the cosine of the lead angle, pi d2 n / cos(lambda) with
    n = screw_speed / (2 pi) [rev/s] and tan(lambda) = lead / (pi d2) (thread geometry; d2 [m]
    the pitch diameter). Floats or arrays alike (lead and d2 one per column)."""
    lead_angle = np.arctan(lead / (math.pi * pitch_diameter))
    return np.abs(screw_speed) / (2.0 * math.pi) * math.pi * pitch_diameter / np.cos(lead_angle)
