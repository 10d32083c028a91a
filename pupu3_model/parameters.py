"""Robot parameters of the 3-PUU translational parallel robot and the geometry derived from them.

Conventions (docs/conventions.md): SI units, base frame ``O x0 y0 z0`` with
**z0 pointing down** (gravity is ``+g z0``), legs A, B, C at ``alpha = 0, +2pi/3, -2pi/3``.

:class:`RobotParameters` is immutable: algorithms take it as their first argument and never
change it (the Pinocchio model/data split). The constants every algorithm needs (rail axes,
joint points, the central configuration of eq. (1)) are derived once, in
:attr:`RobotParameters.geometry`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ParameterError
from .files import load_toml, number_problem, shown
from .quantities import LEGS
from .scalar_ops import FLOAT_OPS

LEG_ANGLES: tuple[float, float, float] = (0.0, 2.0 * math.pi / 3.0, -2.0 * math.pi / 3.0)
"""alpha_i [rad]: rotation of leg i about z0 with respect to leg A."""

SCALAR_FIELDS: tuple[str, ...] = (
    "r", "l0", "l2", "h", "theta", "nu", "g", "m1", "m2", "m3", "m4", "mp",
)
INERTIA_FIELDS: tuple[str, ...] = ("J1", "J2", "J3", "J4", "Jp")
LIMIT_FIELDS: tuple[str, ...] = ("stroke_min", "stroke_max", "max_joint_angle")
NO_LIMIT = 1e6
"""A limit this large or larger (in its unit) means none: the FMUs, whose parameters must have
finite start values, write "no limit" as this number; :class:`RobotParameters` keeps infinity."""

PLAUSIBLE = {"length": 100.0, "mass": 1e5, "gravity": 100.0, "inertia": 1e6}
"""The largest length [m], mass [kg], gravity [m/s2] and inertia entry [kg m2] a robot of this kind
may have: a value beyond is a typo (``1e308``), not a robot, and would overflow the forces."""

Tensor = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]



def central_discriminant(values: Mapping[str, Any], ops: Any = FLOAT_OPS) -> Any:
    """(l2 sin beta cos delta)^2 of eq. (1) [m^2], from the scalar parameters ``values`` (by
    name): the central configuration exists when it is positive."""
    l2_cos_beta = values["h"] * ops.cos(values["theta"]) - (
        values["l0"] - values["r"] * ops.cos(values["nu"])) * ops.sin(values["theta"])
    return values["l2"] ** 2 - l2_cos_beta**2 - (values["r"] * ops.sin(values["nu"])) ** 2


def scalar_rules(values: Mapping[str, Any], ops: Any = FLOAT_OPS) -> list[tuple[Any, str, Any]]:
    """The ranges of the scalar parameters, as ``(ok, message, value)``: ``message % value`` says
    what is wrong when ``ok`` is false. ``values`` by name; ``ok`` a bool for floats, a symbolic
    condition for the native FMUs' generated C, which prints the same messages."""
    length, mass, gravity = PLAUSIBLE["length"], PLAUSIBLE["mass"], PLAUSIBLE["gravity"]
    rules = []
    for name in ("r", "l0", "l2", "h"):
        v = values[name]
        rules.append((ops.all_of(v > 0.0, v <= length), f"{name} must be a positive length up to {length:g} m,"
                      " got %.15g", v))
    for name in ("m1", "m2", "m3", "m4", "mp"):
        v = values[name]
        rules.append((ops.all_of(v > 0.0, v <= mass), f"{name} must be a positive mass up to {mass:g} kg, got %.15g",
                      v))
    for name in ("theta", "nu"):
        v = values[name]
        rules.append((ops.all_of(v > 0.0, v < math.pi / 2.0), f"{name} must lie in (0, pi/2) rad, got %.15g", v))
    g = values["g"]
    rules.append((ops.all_of(g >= 0.0, g <= gravity),
                  f"g must lie in [0, {gravity:g}] m/s2 (gravity acts along +z0), got %.15g", g))
    return rules


def rotation_z(angle: float) -> np.ndarray:
    """Active rotation by ``angle`` [rad] about z0 (the R_i of docs/conventions.md), shape (3, 3)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class LegGeometry:
    """Constant vectors of one leg, in base coordinates [m, unit vectors].

    ``rail_start`` is A0, ``z1`` the rail axis (actuated prismatic joint, outward and up),
    ``z2`` the first axis of U-joint 1 (fixed in the nut), ``platform_offset`` the vector G->A5.
    """

    name: str
    alpha: float
    rail_start: np.ndarray
    z1: np.ndarray
    z2: np.ndarray
    platform_offset: np.ndarray
    w_central: np.ndarray
    z3_central: np.ndarray


@dataclass(frozen=True)
class Geometry:
    """What eq. (1) and the leg layout give, computed once per parameter set.

    ``l1`` [m] is the nut's distance A0A1 in the central configuration, ``beta`` and ``delta``
    [rad] the angles of eq. (1). ``inertia_base`` maps J1..Jp to the tensors with their defaults
    resolved (base axes, leg A, central configuration); ``inertia_body`` maps body number (2, 3, 4) to its inertia
    tensor about its centre of mass in the body's own frame (see :class:`RobotParameters`); a
    body whose tensor is zero is absent, so the dynamics skip it.
    """

    l1: float
    beta: float
    delta: float
    legs: tuple[LegGeometry, LegGeometry, LegGeometry]
    inertia_base: dict[str, np.ndarray]
    inertia_body: dict[int, np.ndarray]


def _as_tensor(name: str, value: Any) -> tuple[Tensor | None, list[str]]:
    """``value`` as a 3 x 3 tensor of floats, or None and why not: each entry is read as every
    TOML number is (:func:`pupu3_model.files.number_problem`), so a bool, a text or an integer no
    float holds is named by its place, not converted (numpy would take ``"1"`` and ``true``)."""
    rows = value.tolist() if isinstance(value, np.ndarray) else value
    if not (isinstance(rows, (list, tuple)) and len(rows) == 3
            and all(isinstance(row, (list, tuple)) and len(row) == 3 for row in rows)):
        return None, [f"{name} must be a 3 x 3 matrix (an array of three arrays of three numbers), got {shown(value)}"]
    problems = [problem for i, row in enumerate(rows) for j, entry in enumerate(row)
                if (problem := number_problem(f"{name}[{i}][{j}]", entry)) is not None]
    if problems:
        return None, problems
    return tuple(tuple(float(x) for x in row) for row in rows), []  # type: ignore[return-value]


@dataclass(frozen=True)
class RobotParameters:
    """Architecture and mass parameters of the 3-PUU robot (paper values by default).

    Parameters
    ----------
    r : float
        Platform radius, |G A5| [m].
    l0 : float
        Base radius, |O A0| [m].
    l2 : float
        Leg rod length, |A3 A4| [m].
    h : float
        Depth of G below O in the central configuration [m] (z0 points down).
    theta : float
        Rail inclination from the base plane [rad], in (0, pi/2).
    nu : float
        Twist angle of the platform joints [rad], in (0, pi/2).
    g : float
        Gravitational acceleration along +z0 [m/s^2], >= 0.
    m1, m2, m3, m4, mp : float
        Masses [kg] of the nut, cross 2, leg rod, cross 4 (each per leg) and the platform.
    J1, J2, J3, J4, Jp : 3 x 3 nested tuples or None
        Inertia tensor [kg m^2] of the nut, cross 2, leg rod, cross 4 and platform, about the
        body's centre of mass, in base-frame axes, for leg A's body in the central configuration
        (legs B and C carry the same body rotated by alpha_i). ``None`` means the documented
        default: zero for the point-mass nut and crosses (centres of mass at the joint centres),
        ``m3 l2^2 / 12 (E - w w^T)`` for the slender-rod leg (centre of mass at mid-length),
        zero for the platform. The nut and the platform only translate, so J1 and Jp never
        enter the dynamics; they are kept so that every moving body has its tensor.

    stroke_min, stroke_max : float
        The nuts' travel on their rails [m], lambda within [stroke_min, stroke_max] (default: no
        limit). A pose that needs a nut outside is refused with :class:`WorkspaceError`.
    max_joint_angle : float
        The largest bend of the U-joints [rad] (default: no limit): the angle of each leg rod from
        its direction in the central configuration, where the joints are mounted straight; it
        is the same at both U-joints of a leg, nut and platform only translating. A pose that
        bends a leg's joints further is refused with :class:`WorkspaceError`.

    Raises
    ------
    ParameterError
        Listing every violated condition at once: a non-positive length or mass, theta or nu
        outside (0, pi/2), a geometry with no central configuration (eq. (1) has no real
        solution), a tensor that is not symmetric positive semi-definite.
    """

    r: float = 0.1
    l0: float = 0.3
    l2: float = 0.3
    h: float = 0.4
    theta: float = math.pi / 6.0
    nu: float = math.pi / 6.0
    g: float = 9.807
    m1: float = 1.297
    m2: float = 0.2
    m3: float = 0.906
    m4: float = 0.2
    mp: float = 3.982
    J1: Tensor | None = field(default=None)
    J2: Tensor | None = field(default=None)
    J3: Tensor | None = field(default=None)
    J4: Tensor | None = field(default=None)
    Jp: Tensor | None = field(default=None)
    stroke_min: float = -math.inf
    stroke_max: float = math.inf
    max_joint_angle: float = math.inf

    def __post_init__(self) -> None:
        problems: list[str] = []
        for name in LIMIT_FIELDS:
            value = getattr(self, name)
            problem = number_problem(name, value, "a number (or absent: no limit)", finite=False)
            if problem is not None:
                problems.append(problem)
                continue
            limit = float(value)
            object.__setattr__(self, name, math.copysign(math.inf, limit) if abs(limit) >= NO_LIMIT else limit)
        if not problems and not self.stroke_min < self.stroke_max:
            problems.append(f"stroke_min must be below stroke_max, got {self.stroke_min!r} and {self.stroke_max!r} m")
        if not problems and not self.max_joint_angle > 0.0:
            problems.append(f"max_joint_angle must be positive [rad], got {self.max_joint_angle!r}")
        for name in SCALAR_FIELDS:
            value = getattr(self, name)
            problem = number_problem(name, value)
            if problem is not None:
                problems.append(problem)
                continue
            object.__setattr__(self, name, float(value))
        if problems:
            raise ParameterError(problems)
        problems.extend(message % value for ok, message, value in scalar_rules(self.__dict__, FLOAT_OPS) if not ok)
        for name in INERTIA_FIELDS:
            value = getattr(self, name)
            if value is None:
                continue
            tensor, bad = _as_tensor(name, value)
            if tensor is None:
                problems.extend(bad)
                continue
            object.__setattr__(self, name, tensor)
            problems.extend(_tensor_problems(name, np.array(tensor)))
        if not problems:
            discriminant = self._central_discriminant()
            if discriminant <= 0.0:
                problems.append(
                    "no central configuration: eq. (1) needs l2^2 > (h cos theta - (l0 - r cos nu)"
                    f" sin theta)^2 + (r sin nu)^2, but l2^2 = {self.l2 ** 2:.6g} m2 and the right"
                    f" side is {self.l2 ** 2 - discriminant:.6g} m2 (make l2 longer or h shorter)"
                )
        if problems:
            raise ParameterError(problems)

    def _central_discriminant(self) -> float:
        return central_discriminant(self.__dict__, FLOAT_OPS)

    # ------------------------------------------------------------------ construction helpers
    @classmethod
    def from_toml(cls, path: str | Path) -> RobotParameters:
        """Read parameters from a TOML file whose keys are exactly the field names.

        Scalars in SI units and radians; tensors as 3 x 3 arrays of arrays. A missing key keeps
        its default; an unknown key, a value of the wrong type or an invalid set raise
        :class:`ParameterError` naming the file.
        """
        path = Path(path)
        return cls.from_mapping(load_toml(path, "parameter file", ParameterError), source=str(path))

    @classmethod
    def from_mapping(cls, data: dict[str, Any], source: str | None = None) -> RobotParameters:
        """Build from a mapping of field names to values; unknown keys are an error, and so is a
        value that is not a number (:func:`pupu3_model.files.number_problem`), each named with
        ``source``."""
        known = set(SCALAR_FIELDS) | set(INERTIA_FIELDS) | set(LIMIT_FIELDS)
        unknown = sorted(set(data) - known)
        if unknown:
            raise ParameterError(
                [f"unknown key {key!r} (known keys: {', '.join(SCALAR_FIELDS + INERTIA_FIELDS + LIMIT_FIELDS)})"
                 for key in unknown],
                source=source,
            )
        try:
            return cls(**data)
        except ParameterError as exc:
            raise ParameterError(exc.problems, source=source) from None

    @property
    def limits_given(self) -> bool:
        """Whether any of the rail strokes or the joint angle is limited."""
        return not (self.stroke_min == -math.inf and self.stroke_max == math.inf and self.max_joint_angle == math.inf)

    def replace(self, **changes: Any) -> RobotParameters:
        """A copy with some fields changed (validated like a new instance)."""
        return dataclasses.replace(self, **changes)

    def scalars(self) -> dict[str, float]:
        """The scalar parameters by name, the FMUs' parameters: the limits too, "no limit" as
        plus or minus :data:`NO_LIMIT`."""
        limits = {name: max(-NO_LIMIT, min(NO_LIMIT, getattr(self, name))) for name in LIMIT_FIELDS}
        return {**{name: getattr(self, name) for name in SCALAR_FIELDS}, **limits}

    # ------------------------------------------------------------------ derived quantities
    def inertia(self, name: str) -> np.ndarray:
        """Inertia tensor ``name`` (one of J1, J2, J3, J4, Jp) with its default resolved.

        Base-frame axes, leg A's body in the central configuration, about the centre of mass
        [kg m^2], shape (3, 3).
        """
        return self.geometry.inertia_base[name].copy()

    @cached_property
    def geometry(self) -> Geometry:
        """Central configuration (eq. (1)) and the constant vectors of each leg."""
        st, ct = math.sin(self.theta), math.cos(self.theta)
        sn, cn = math.sin(self.nu), math.cos(self.nu)
        l2_cos_beta = self.h * ct - (self.l0 - self.r * cn) * st
        l2_sin_beta_sin_delta = self.r * sn
        l2_sin_beta_cos_delta = math.sqrt(self._central_discriminant())
        beta = math.atan2(math.hypot(l2_sin_beta_sin_delta, l2_sin_beta_cos_delta), l2_cos_beta)
        delta = math.atan2(l2_sin_beta_sin_delta, l2_sin_beta_cos_delta)
        l1 = self.h * st + (self.l0 - self.r * cn) * ct - l2_sin_beta_cos_delta

        rail_start_a = np.array([self.l0, 0.0, 0.0])
        z1_a = np.array([ct, 0.0, -st])
        z2_a = np.array([-st, 0.0, -ct])
        offset_a = self.r * np.array([cn, sn, 0.0])
        nut_a = rail_start_a - l1 * z1_a
        w_a = (offset_a + np.array([0.0, 0.0, self.h]) - nut_a) / self.l2
        z3_a = np.cross(w_a, z2_a)
        z3_a /= np.linalg.norm(z3_a)

        legs = []
        for name, alpha in zip(LEGS, LEG_ANGLES, strict=True):
            rot = rotation_z(alpha)
            legs.append(LegGeometry(
                name=name, alpha=alpha, rail_start=rot @ rail_start_a, z1=rot @ z1_a,
                z2=rot @ z2_a, platform_offset=rot @ offset_a, w_central=rot @ w_a,
                z3_central=rot @ z3_a,
            ))

        # Body frames (columns) in the central configuration of leg A: crosses (z2, z3, z2 x z3),
        # leg rod (w, z3, w x z3). The dynamics rotate these frames with the bodies.
        cross_frame = np.column_stack([z2_a, z3_a, np.cross(z2_a, z3_a)])
        rod_frame = np.column_stack([w_a, z3_a, np.cross(w_a, z3_a)])
        inertia_base = {}
        for name in INERTIA_FIELDS:
            value = getattr(self, name)
            if value is not None:
                inertia_base[name] = np.array(value, dtype=float)
            elif name == "J3":
                inertia_base[name] = self.m3 * self.l2**2 / 12.0 * (np.eye(3) - np.outer(w_a, w_a))
            else:
                inertia_base[name] = np.zeros((3, 3))
        frames = {2: cross_frame, 3: rod_frame, 4: cross_frame}
        inertia_body = {
            body: frame.T @ inertia_base[f"J{body}"] @ frame
            for body, frame in frames.items() if np.any(inertia_base[f"J{body}"] != 0.0)
        }
        return Geometry(l1=l1, beta=beta, delta=delta, legs=tuple(legs), inertia_base=inertia_base,
                        inertia_body=inertia_body)


def _tensor_problems(name: str, tensor: np.ndarray) -> list[str]:
    if not np.all(np.isfinite(tensor)):
        return [f"{name} must have finite entries"]
    if np.max(np.abs(tensor)) > PLAUSIBLE["inertia"]:
        return [f"{name} entries must be at most {PLAUSIBLE['inertia']:g} kg m2 in magnitude,"
                f" got {float(np.max(np.abs(tensor))):g}"]
    scale = max(float(np.max(np.abs(tensor))), 1e-300)
    if np.max(np.abs(tensor - tensor.T)) > 1e-9 * scale:
        return [f"{name} must be symmetric"]
    moments = np.linalg.eigvalsh(tensor)
    if moments[0] < -1e-12 * scale:
        return [f"{name} must be positive semi-definite (principal moments {moments.tolist()} kg m2)"]
    a, b, c = moments
    if c > a + b + 1e-9 * scale:
        return [f"{name} violates the triangle inequality of principal moments ({moments.tolist()} kg m2)"]
    return []
