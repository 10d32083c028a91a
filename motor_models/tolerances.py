"""Tolerances: the spread of every figure a sizing check depends on, as data, and samples of them.

A :class:`Tolerance` says how far one figure (:data:`TOLERANCE_FIGURES`) of a drive or of the
robot may lie from its catalog value: a ``distribution`` ("uniform", "triangular" or "normal")
of half-width ``spread``, a fraction of the part's figure where ``relative``, else in the
figure's unit; a normal's spread is its 3 sigma and it is truncated there, so that no
distribution draws beyond ``spread`` and nothing unphysical is drawn. :class:`Tolerances` holds
one per figure: the defaults of ``data/tolerances.toml`` (each with its ``source``, or
``assumed`` where no published figure exists), a user's ``--tolerances FILE.toml`` on top, and
the duty cycle's ``payload_range``.

:func:`draw` samples them (a Latin hypercube or a scrambled Sobol sequence from
:mod:`scipy.stats.qmc`, reproducible from a seed) as deviations, one row per sample, one column
per figure; :func:`apply` turns one row into the sampled motor, screw, gear and robot; with every
deviation 0 they compare equal to the catalog's. :func:`check_components` says before sampling
whether a spread could take a part's figure out of its range (an efficiency above 1).

Decisions (docs/sizing.md, "Tolerances"):

- a ball screw's two efficiencies move together, both times ``1 + screw_efficiency``: friction
  takes from both directions alike, and the ratio back / forward stays the catalog's;
- a sliding screw (one without a dynamic load rating, as :mod:`pupu3.sizing` tells them apart)
  has the spread of its friction coefficient mu instead: tan(rho') scales with mu whatever the
  flank angle, so the friction angle rho' the catalog's efficiency implies is scaled, and both
  efficiencies follow from the lead angle (:func:`~motor_models.screw.thread_efficiencies`);
- the torque constant's spread leaves the Coulomb friction (k I0 when the sheet gives no friction)
  where it is: the friction has its own figure;
- a gear of efficiency 1 is a lossless coupling, not a part with losses: it keeps its 1;
- ``payload`` is a mass added to the platform (``mp``), as in a sweep's ``payloads``;
- a figure a part does not know (None: no thermal data) stays unknown.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from pupu3_model.errors import ParameterError
from pupu3_model.files import load_toml, number_problem, shown
from pupu3_model.parameters import PLAUSIBLE

from .screw import friction_angle, thread_efficiencies

TOLERANCE_FIGURES: dict[str, str] = {
    "torque_constant": "the motor's torque constant k (and back-EMF constant), a fraction of its figure",
    "resistance": "the motor's terminal resistance at 25 degC, a fraction of its figure",
    "coulomb_friction": "the motor's Coulomb friction torque, a fraction of its figure",
    "viscous_friction": "the motor's viscous friction, a fraction of its figure",
    "r_th_winding_housing": "the motor's thermal resistance winding-housing, a fraction of its figure",
    "r_th_housing_ambient": "the motor's thermal resistance housing-ambient, a fraction of its figure",
    "screw_efficiency": "a ball screw's forward and back-driving efficiencies, both by this fraction",
    "screw_friction_coefficient": "a sliding screw's friction coefficient mu, a fraction (its efficiencies follow"
                                  " from the lead angle)",
    "gear_efficiency": "the gear's efficiency, a fraction of its figure (a lossless coupling keeps 1)",
    "ambient_temperature": "[K] added to the motors' ambient temperature, the sizing's (degC)",
    "payload": "[kg] mass added to the platform (mp)",
}
"""figure -> its unit and meaning, in the order of :func:`draw`'s columns."""

DISTRIBUTIONS = ("uniform", "triangular", "normal")
"""The distributions a tolerance may have: uniform over +-spread, symmetric triangular over
+-spread, normal with the spread as 3 sigma, truncated at 3 sigma."""
METHODS = ("lhs", "sobol")
"""How :func:`draw` samples: a Latin hypercube, or a scrambled Sobol sequence."""
SIGMAS = 3.0
"""A normal tolerance's spread in standard deviations, and where it is truncated."""
MAX_SAMPLES = 10**7
"""The most samples :func:`draw` takes: a sizing co-simulates each, so more is a typo."""

_MOTOR = ("torque_constant", "resistance", "coulomb_friction", "viscous_friction", "r_th_winding_housing",
          "r_th_housing_ambient")
_KEYS = ("distribution", "spread", "relative", "source", "assumed")


@dataclass(frozen=True)
class _Kind:
    relative: bool
    most: float  # the largest spread
    open: bool  # whether the largest is excluded (the figure would reach 0)
    unit: str

    def text(self) -> str:
        closing = ")" if self.open else "]"
        return (f"a fraction in [0, {self.most:g}{closing}" if self.relative
                else f"a number in [0, {self.most:g}] {self.unit}")


_KINDS = {
    # a figure that must stay positive may lose less than all of itself; a friction may vanish
    "torque_constant": _Kind(True, 1.0, True, ""),
    "resistance": _Kind(True, 1.0, True, ""),
    "coulomb_friction": _Kind(True, 1.0, False, ""),
    "viscous_friction": _Kind(True, 1.0, False, ""),
    "r_th_winding_housing": _Kind(True, 1.0, True, ""),
    "r_th_housing_ambient": _Kind(True, 1.0, True, ""),
    "screw_efficiency": _Kind(True, 1.0, True, ""),
    "screw_friction_coefficient": _Kind(True, 1.0, False, ""),
    "gear_efficiency": _Kind(True, 1.0, True, ""),
    "ambient_temperature": _Kind(False, 100.0, False, "K"),
    "payload": _Kind(False, PLAUSIBLE["mass"], False, "kg"),
}
assert tuple(_KINDS) == tuple(TOLERANCE_FIGURES)


def _problems(figure: str, values: Mapping[str, Any]) -> list[str]:
    """Every problem of tolerance ``figure``'s ``values`` (the keys of :data:`_KEYS`, and ``offset``),
    each naming the key, what it must be and what it is."""
    if figure not in _KINDS:
        return [f"unknown figure {shown(figure)} (known: {', '.join(TOLERANCE_FIGURES)})"]
    kind, problems = _KINDS[figure], []
    distribution = values.get("distribution")
    if not isinstance(distribution, str) or distribution not in DISTRIBUTIONS:
        problems.append(f"distribution must be one of {', '.join(DISTRIBUTIONS)}, got {shown(distribution)}")
    spread = values.get("spread")
    problem = number_problem("spread", spread, kind.text())
    if problem is None:
        spread = float(spread)
        if not (0.0 <= spread < kind.most if kind.open else 0.0 <= spread <= kind.most):
            problem = f"spread must be {kind.text()}, got {shown(spread)}"
            if kind.open:
                problem += " (the figure would reach 0)"
    if problem is not None:
        problems.append(problem)
    relative = values.get("relative")
    if relative is not kind.relative:
        problems.append(f"relative must be {str(kind.relative).lower()} for {figure} (a "
                        f"{'fraction of the figure' if kind.relative else 'deviation in ' + kind.unit}), got"
                        f" {shown(relative)}")
    if not isinstance(values.get("source"), str):
        problems.append(f"source must be a text, got {shown(values.get('source'))}")
    if not isinstance(values.get("assumed"), bool):
        problems.append(f"assumed must be true or false, got {shown(values.get('assumed'))}")
    offset = values.get("offset", 0.0)
    if (problem := number_problem("offset", offset)) is not None:
        problems.append(problem)
    return problems


@dataclass(frozen=True)
class Tolerance:
    """The spread of one figure (:data:`TOLERANCE_FIGURES`).

    Parameters
    ----------
    figure : its name.
    distribution : "uniform", "triangular" (symmetric) or "normal" (``spread`` = 3 sigma, truncated there).
    spread : the half-width, >= 0: a fraction of the part's figure where ``relative``, else in the
        figure's unit (K, kg); no draw lies beyond it. 0: the figure is not sampled.
    relative : whether the deviation is a fraction (fixed per figure).
    source : where the spread comes from (a maker's statement), or why it is an assumption.
    assumed : True where no published figure exists and the spread is pupu3's (or the user's) assumption.
    offset : where the distribution is centred, from the nominal, in the deviation's unit: 0 but
        for a duty cycle's payload range (:meth:`Tolerances.with_payload_range`).

    Raises :class:`ParameterError` listing every problem of its fields.
    """

    figure: str
    distribution: str
    spread: float
    relative: bool
    source: str
    assumed: bool
    offset: float = 0.0

    def __post_init__(self) -> None:
        problems = _problems(self.figure, vars(self))
        if problems:
            raise ParameterError([f"tolerance {self.figure}: {problem}" for problem in problems])
        object.__setattr__(self, "spread", float(self.spread))
        object.__setattr__(self, "offset", float(self.offset))

    @property
    def low(self) -> float:
        """The smallest deviation it draws (``offset - spread``)."""
        return self.offset - self.spread

    @property
    def high(self) -> float:
        """The largest deviation it draws (``offset + spread``)."""
        return self.offset + self.spread

    @property
    def unit(self) -> str:
        """The deviation's unit: "" for a fraction, else the figure's (K, kg)."""
        return _KINDS[self.figure].unit

    def shown(self, deviation: float) -> str:
        """``deviation`` as a message says it: ``+3 %``, ``-2.5 K``."""
        if self.relative:
            return f"{100.0 * deviation:+.4g} %"
        return f"{deviation:+.6g} {self.unit}"

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """The deviations at probabilities ``u`` in [0, 1] (the distribution's quantile function);
        all exactly ``offset`` when the spread is 0."""
        u = np.asarray(u, dtype=float)
        if self.spread == 0.0:
            return np.full(u.shape, self.offset)
        if self.distribution == "uniform":
            return self.low + (self.high - self.low) * u
        from scipy import stats  # here: scipy.stats takes a second to import, and the drive FMUs import this package

        if self.distribution == "triangular":
            return stats.triang.ppf(u, 0.5, loc=self.low, scale=2.0 * self.spread)
        sigma = self.spread / SIGMAS
        return np.clip(stats.truncnorm.ppf(u, -SIGMAS, SIGMAS, loc=self.offset, scale=sigma), self.low, self.high)


@cache
def _default_tables() -> dict:
    import tomllib

    with resources.files(__package__).joinpath("data", "tolerances.toml").open("rb") as handle:
        return tomllib.load(handle)


@dataclass(frozen=True)
class Tolerances:
    """One :class:`Tolerance` per figure, in :data:`TOLERANCE_FIGURES`' order for the defaults.

    ``entries`` may hold any figures of :data:`TOLERANCE_FIGURES`, each once; :func:`draw` gives
    one column per entry, in their order (:attr:`figures`).
    """

    entries: tuple[Tolerance, ...]

    def __post_init__(self) -> None:
        entries = tuple(self.entries)
        if not all(isinstance(entry, Tolerance) for entry in entries):
            raise ParameterError("Tolerances takes Tolerance entries")
        names = [entry.figure for entry in entries]
        twice = sorted({name for name in names if names.count(name) > 1})
        if twice:
            raise ParameterError(f"tolerances: figure(s) given twice: {', '.join(twice)}")
        object.__setattr__(self, "entries", entries)

    @classmethod
    def default(cls) -> Tolerances:
        """The built-in tolerances, ``motor_models/data/tolerances.toml``."""
        return _default()

    @classmethod
    def from_toml(cls, path: str | Path, base: Tolerances | None = None) -> Tolerances:
        """``base`` (default :meth:`default`) with the tables of TOML file ``path`` on top.

        The file has one table per figure to change (``[torque_constant]``), with any of
        ``distribution``, ``spread``, ``relative``, ``source`` and ``assumed``; the keys it leaves
        out keep ``base``'s. A table that changes the distribution or the spread and gives no
        ``source`` gets the file as its source, and ``assumed`` false unless it says so.
        ``spread = 0`` switches a figure off. Raises :class:`ParameterError` listing every
        problem of the file at once, each naming the file, the table and the key: not TOML, an
        unknown figure (with the known ones), an unknown key, a value of the wrong type or out
        of its range (a relative spread of 1 or more for a figure that must stay positive).
        """
        path = Path(path)
        data = load_toml(path, "tolerances file", ParameterError)
        return _from_tables(data, cls.default() if base is None else base, str(path))

    def entry(self, figure: str) -> Tolerance | None:
        """The tolerance of ``figure``, or None when it has none."""
        return next((entry for entry in self.entries if entry.figure == figure), None)

    def with_payload_range(self, low: float, high: float) -> Tolerances:
        """These tolerances with ``payload`` uniform over [``low``, ``high``] kg added to the
        platform (a duty cycle's ``payload_range``), whatever it was; 0 <= low <= high."""
        problems = [problem for key, value in (("low", low), ("high", high))
                    if (problem := number_problem(f"payload_range {key}", value, "a finite mass [kg]"))]
        if not problems and not 0.0 <= float(low) <= float(high) <= PLAUSIBLE["mass"]:
            problems.append(f"payload_range must have 0 <= low <= high <= {PLAUSIBLE['mass']:g} kg, got"
                            f" [{shown(low)}, {shown(high)}]")
        if problems:
            raise ParameterError(problems)
        low, high = float(low), float(high)
        payload = Tolerance("payload", "uniform", 0.5 * (high - low), False,
                            f"the duty cycle's payload_range [{low:g}, {high:g}] kg", False, offset=0.5 * (low + high))
        if self.entry("payload") is None:
            return Tolerances((*self.entries, payload))
        return Tolerances(tuple(payload if entry.figure == "payload" else entry for entry in self.entries))

    def zero(self) -> Tolerances:
        """The same figures, every spread (and offset) 0: each sample is the nominal drive."""
        return Tolerances(tuple(dataclasses.replace(entry, spread=0.0, offset=0.0) for entry in self.entries))

    @property
    def figures(self) -> tuple[str, ...]:
        """The entries' figures, in column order."""
        return tuple(entry.figure for entry in self.entries)

    def to_json(self) -> list[dict]:
        """One dict per entry: its fields (``figure``, ``distribution``, ``spread``, ``relative``,
        ``source``, ``assumed``, ``offset``)."""
        return [dataclasses.asdict(entry) for entry in self.entries]


@cache
def _default() -> Tolerances:
    return _from_tables(_default_tables(), None, "the built-in tolerances (motor_models/data/tolerances.toml)")


def _from_tables(data: Mapping, base: Tolerances | None, where: str) -> Tolerances:
    """``base`` with the tables of ``data`` (a tolerances file read as ``where``) on top, or the
    tables alone when ``base`` is None (each then complete); every problem at once."""
    problems: list[str] = []
    unknown = [str(key) for key in data if key not in TOLERANCE_FIGURES]
    if unknown:
        problems.append(f"{where}: unknown figure(s) {', '.join(map(shown, unknown))} (known:"
                        f" {', '.join(TOLERANCE_FIGURES)})")
    entries = dict.fromkeys(TOLERANCE_FIGURES) if base is None else {entry.figure: entry for entry in base.entries}
    for figure, table in data.items():
        if figure not in TOLERANCE_FIGURES:
            continue
        at = f"{where} [{figure}]"
        if not isinstance(table, dict):
            problems.append(f"{at}: must be a table of {', '.join(_KEYS)}, got {shown(table)}")
            continue
        strangers = sorted(str(key) for key in table if key not in _KEYS)
        if strangers:
            problems.append(f"{at}: unknown key(s) {', '.join(strangers)} (known: {', '.join(_KEYS)})")
        old = entries.get(figure)
        values = {} if old is None else {key: getattr(old, key) for key in _KEYS}
        if old is not None and ("spread" in table or "distribution" in table) and "source" not in table:
            values.update(source=where, assumed=False)  # the figure is the file's now, not its base's source
        values.update({key: value for key, value in table.items() if key in _KEYS})
        found = _problems(figure, values)
        missing = [key for key in _KEYS if key not in values]
        problems += [f"{at}: {key} is missing" for key in missing]
        problems += [f"{at}: {problem}" for problem in found if not any(problem.startswith(m + " ") for m in missing)]
        if not found and not missing:
            entries[figure] = Tolerance(figure, **values)
    if base is None:
        problems += [f"{where}: no table [{figure}]" for figure, entry in entries.items()
                     if entry is None and figure not in data]
    if problems:
        raise ParameterError(problems)
    return Tolerances(tuple(entry for entry in entries.values() if entry is not None))


def draw(tolerances: Tolerances, samples: int, seed: int | None = None, method: str = "lhs") -> np.ndarray:
    """``samples`` draws of every figure of ``tolerances``, as deviations (samples, len(entries)).

    Column j is entry j's deviation: a fraction for a relative figure (0.03 is +3 %), else in its
    unit (``payload`` in kg added to the platform, ``ambient_temperature`` in K added to the
    ambient). The unit hypercube comes from :mod:`scipy.stats.qmc`: ``method`` "lhs" a Latin
    hypercube (``LatinHypercube(d, seed=seed)``: each of ``samples`` equal strata of each figure's
    probability holds one sample), "sobol" a scrambled Sobol sequence (balanced when ``samples``
    is a power of 2); each column is mapped through its distribution's quantile function
    (:meth:`Tolerance.ppf`). The same ``seed`` gives the same draws; a figure of spread 0 is
    exactly 0.0 (a payload range of one mass: that mass) in every row.
    """
    if isinstance(samples, bool) or not isinstance(samples, int | np.integer) or not 1 <= samples <= MAX_SAMPLES:
        raise ParameterError(f"samples must be a whole number in [1, {MAX_SAMPLES:g}], got {shown(samples)}")
    if method not in METHODS:
        raise ParameterError(f"method must be one of {', '.join(METHODS)}, got {shown(method)}")
    d = len(tolerances.entries)
    if d == 0:
        return np.zeros((int(samples), 0))
    from scipy.stats import qmc  # as in Tolerance.ppf

    if method == "lhs":
        unit = qmc.LatinHypercube(d, seed=seed).random(int(samples))
    else:
        with warnings.catch_warnings():  # a count that is no power of 2 loses the balance, not the sequence
            warnings.filterwarnings("ignore", message=".*balance properties of Sobol.*", category=UserWarning)
            unit = qmc.Sobol(d, scramble=True, seed=seed).random(int(samples))
    return np.column_stack([entry.ppf(unit[:, j]) for j, entry in enumerate(tolerances.entries)])


def is_ball_screw(screw) -> bool:
    """Whether ``screw`` is a ball screw: it has a dynamic load rating (as :mod:`pupu3.sizing`
    tells them apart); one without is a sliding (trapezoidal, lead) screw."""
    return screw.dynamic_load is not None


def _sampled(part: str, item, changes: dict, deviations: dict[str, tuple[Tolerance, float]]):
    """``item`` with ``changes`` (dataclasses.replace, validated again), or a ParameterError saying
    which sampled figures made it invalid; ``item`` itself when nothing changes."""
    if not changes:
        return item
    try:
        return dataclasses.replace(item, **changes)
    except ParameterError as error:
        said = ", ".join(f"{figure} {entry.shown(value)}" for figure, (entry, value) in deviations.items())
        raise ParameterError([f"the sampled {part} ({said}): {problem}" for problem in error.problems]) from None


def apply(tolerances: Tolerances, deviation_row: Sequence[float] | np.ndarray, motor, screw, gear, params):
    """The motor, screw, gear and robot parameters of one sample: row ``deviation_row`` of
    :func:`draw` (one deviation per entry of ``tolerances``) applied to the nominal parts.

    A relative figure becomes ``value (1 + deviation)``, ``ambient_temperature`` and ``payload``
    (added to ``params.mp``) ``value + deviation``; a figure the part does not know (None) stays
    None; a ball screw takes ``screw_efficiency`` on both efficiencies, a sliding screw
    ``screw_friction_coefficient`` on its friction angle, both efficiencies following from the
    lead angle (module docstring). Each part is a :func:`dataclasses.replace` of the nominal one,
    validated again; a part none of whose figures moves is returned as it is, so that a row of
    zeros gives parts equal (``==``) to the inputs. Raises :class:`ParameterError` naming the
    sampled figures when a part's figure leaves its range (:func:`check_components` finds that
    before sampling).
    """
    row = np.asarray(deviation_row, dtype=float)
    if row.shape != (len(tolerances.entries),):
        raise ParameterError(f"a deviation row has one value per tolerance ({len(tolerances.entries)}), got shape"
                             f" {row.shape}")
    moved = {entry.figure: (entry, float(value)) for entry, value in zip(tolerances.entries, row, strict=True)
             if float(value) != 0.0}
    dev = {figure: value for figure, (_, value) in moved.items()}

    def relative(item, name: str, figure: str, changes: dict) -> None:
        value = getattr(item, name)
        if figure in dev and value is not None:
            changes[name] = value * (1.0 + dev[figure])

    changes: dict[str, float] = {}
    for figure in _MOTOR:
        relative(motor, figure, figure, changes)
    if "ambient_temperature" in dev:
        changes["ambient_temperature"] = motor.ambient_temperature + dev["ambient_temperature"]
    used = {f: moved[f] for f in (*_MOTOR, "ambient_temperature") if f in moved}
    new_motor = _sampled(f"motor {motor.name}", motor, changes, used)

    changes = {}
    if is_ball_screw(screw):
        relative(screw, "efficiency", "screw_efficiency", changes)
        relative(screw, "back_efficiency", "screw_efficiency", changes)
        used = {f: moved[f] for f in ("screw_efficiency",) if f in moved}
    else:
        if "screw_friction_coefficient" in dev:
            rho = friction_angle(screw.lead, screw.diameter, screw.efficiency)
            sampled = math.atan(math.tan(rho) * (1.0 + dev["screw_friction_coefficient"]))
            changes["efficiency"], changes["back_efficiency"] = thread_efficiencies(screw.lead, screw.diameter,
                                                                                      sampled)
        used = {f: moved[f] for f in ("screw_friction_coefficient",) if f in moved}
    new_screw = _sampled(f"screw {screw.name}", screw, changes, used)

    changes = {}
    if gear.efficiency != 1.0:  # a lossless coupling has no losses to spread
        relative(gear, "efficiency", "gear_efficiency", changes)
    name = getattr(gear, "name", f"{gear.ratio:g}:1")
    new_gear = _sampled(f"gear {name}", gear, changes, {f: moved[f] for f in ("gear_efficiency",) if f in moved})

    changes = {"mp": params.mp + dev["payload"]} if "payload" in dev else {}
    new_params = _sampled("robot", params, changes, {f: moved[f] for f in ("payload",) if f in moved})
    return new_motor, new_screw, new_gear, new_params


def check_components(tolerances: Tolerances, motor, screw, gear, params) -> None:
    """Refuse tolerances that could draw an invalid part from these nominal ones: each figure at
    each end of its range (the others nominal) is applied, and every problem found is raised at
    once as a :class:`ParameterError` (an efficiency of 0.97 with a +5 % spread, a payload range
    that takes the platform's mass to 0)."""
    problems: list[str] = []
    for j, entry in enumerate(tolerances.entries):
        for end in (entry.low, entry.high):
            row = np.zeros(len(tolerances.entries))
            row[j] = end
            try:
                apply(tolerances, row, motor, screw, gear, params)
            except ParameterError as error:
                problems += [f"{entry.figure} at {entry.shown(end)}: {problem}" for problem in error.problems]
    if problems:
        raise ParameterError(problems)
