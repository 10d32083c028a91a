"""Figures of merit of a co-simulation, and the duty-cycle integrals sizing shares with it.

The summary is a frozen dataclass written to ``summary.json`` field by field; its names are
those of the quantity table (``docs/glossary.md``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from motor_models import CurrentLoop, Gear
from motor_models.control_design import LoopMargins, PidDesign
from motor_models.sampled import held_sum, per_column, trapezoid
from pupu3_model import LEGS

from ..record import RunInputs

SETTLING_TIME = 0.05
"""[s] from this time after the start on, the tracking error counts as settled: the one
settling time of the co-simulation summary and of the sizing's tracking check."""


def cycle_rms(values: np.ndarray, t: np.ndarray, dwell: float = 0.0, dwell_value=0.0) -> float | np.ndarray:
    """RMS over the samples (trapezoid rule) and a ``dwell`` [s] at ``dwell_value`` after them:
    sqrt((integral of v^2 dt + dwell v_dwell^2) / (duration + dwell)); of one series (N,) or of
    each column (N, M), with one ``dwell_value`` or one per column."""
    squared = trapezoid(np.square(values), t) + dwell * np.square(dwell_value)
    return per_column(np.sqrt(squared / (t[-1] - t[0] + dwell)))


def electrical_energy(t: np.ndarray, voltage: np.ndarray, current: np.ndarray) -> float | np.ndarray:
    """Energy [J] drawn over the samples: each row's voltage, held over the interval that ends at
    it (the co-simulation's zero-order hold), times the trapezoid of the current; of one series
    or of each column."""
    return held_sum(held_power(voltage, current), t)


def held_power(voltage: np.ndarray, current: np.ndarray) -> np.ndarray:
    """[W] (N - 1, ...) the power of each interval as :func:`electrical_energy` counts it: the
    voltage at its end times the mean of the current at its ends."""
    voltage, current = np.asarray(voltage), np.asarray(current)
    return voltage[1:] * 0.5 * (current[1:] + current[:-1])


def max_settled(values: np.ndarray, t: np.ndarray) -> float | np.ndarray | None:
    """Largest |value| from :data:`SETTLING_TIME` after the start on, of one series or of each
    column; None when the motion ends before that (no settled sample: not measured, never
    reported as zero)."""
    settled = t >= t[0] + SETTLING_TIME
    return per_column(np.max(np.abs(np.asarray(values)[settled]), axis=0)) if settled.any() else None


@dataclass(frozen=True)
class LegSummary:
    """One drive's figures over a run; units in ``docs/glossary.md`` (SI: m, A, N m, rad/s, V, J,
    degC)."""

    max_tracking_error: float
    max_tracking_error_settled: float | None
    peak_current: float
    rms_current: float
    peak_torque: float
    rms_torque: float
    peak_speed: float
    peak_voltage: float
    energy_electrical: float
    temperature_winding_final: float
    saturated_fraction: float


@dataclass(frozen=True)
class ControllerSummary:
    """The position loop as designed: parallel-form gains, targets and the sampled loop's margins
    (``gain_margin`` None when infinite: the phase never crosses -180 deg)."""

    kp: float
    ki: float
    kd: float
    tf: float
    crossover_hz_target: float
    phase_margin_deg_target: float
    crossover_hz: float
    phase_margin_deg: float
    gain_margin: float | None
    phase_crossover_hz: float | None
    feedforward: bool
    current_limit: float | None
    margins_start: PoseMargins
    margins_middle: PoseMargins
    margins_end: PoseMargins

    @classmethod
    def of(cls, design: PidDesign, feedforward: bool, current_limit: float | None, start: LoopMargins,
           middle: LoopMargins, end: LoopMargins) -> ControllerSummary:
        margins = design.margins
        return cls(kp=design.kp, ki=design.ki, kd=design.kd, tf=design.tf,
                   crossover_hz_target=design.crossover / (2 * math.pi), phase_margin_deg_target=design.phase_margin,
                   crossover_hz=margins.crossover_hz, phase_margin_deg=margins.phase_margin_deg,
                   gain_margin=_finite(margins.gain_margin), phase_crossover_hz=_finite(margins.phase_crossover_hz),
                   feedforward=feedforward, current_limit=current_limit, margins_start=PoseMargins.of(start),
                   margins_middle=PoseMargins.of(middle), margins_end=PoseMargins.of(end))


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


@dataclass(frozen=True)
class LoopModeMargins:
    """One loop of the cascade on its worst mode of the robot (``motor_models.cascade``): the
    ``loop`` (current, speed, position), its ``crossover_hz`` [Hz], ``phase_margin_deg`` [deg] and
    ``gain_margin`` (None: the phase never reaches -180 deg below |L| = 1), and where they come
    from: ``pose`` (start, middle, end of the motion), ``mode`` (1 the lightest of the robot's
    three modes) and its ``mass_mode`` [kg] (the eigenvalue of M)."""

    loop: str
    crossover_hz: float | None
    phase_margin_deg: float | None
    gain_margin: float | None
    pose: str
    mode: int
    mass_mode: float


@dataclass(frozen=True)
class CurrentLoopSummary(CurrentLoop):
    """The amplifier's current loop as the drives close it (its fields), and its closed-loop
    ``bandwidth_hz`` [Hz] on the motor."""

    bandwidth_hz: float


@dataclass(frozen=True)
class CascadeSummary:
    """The amplifier's cascade as designed: its ``structure``; the speed PI (``speed_gain`` [A s/rad],
    ``speed_integral_time`` [s]) and position P (``position_gain`` [1/s]) at the controller
    ``period`` [s]; the targets; the ``current_loop``; the amplifier's ``assumed`` figures; and
    the margins of each loop on its worst mode (``loops``)."""

    structure: str
    amplifier: str
    speed_gain: float
    speed_integral_time: float
    position_gain: float
    period: float
    speed_crossover_hz_target: float
    position_crossover_hz_target: float
    phase_margin_deg_target: float
    current_loop: CurrentLoopSummary
    assumed: tuple[str, ...]
    feedforward: bool
    current_limit: float | None
    loops: tuple[LoopModeMargins, ...]

    @classmethod
    def of(cls, design, amplifier, feedforward: bool, current_limit: float | None, inductance: float
           ) -> CascadeSummary:
        loop = design.current_loop
        where = "in the amplifier" if amplifier.position_loop else "in the host (the amplifier has none)"
        return cls(structure=f"PI current loop in the drive; PI speed loop; P position loop {where}; velocity and"
                   " current feedforward",
                   amplifier=amplifier.name, speed_gain=design.speed_gain,
                   speed_integral_time=design.speed_integral_time, position_gain=design.position_gain,
                   period=design.period, speed_crossover_hz_target=design.speed_crossover_hz,
                   position_crossover_hz_target=design.position_crossover_hz,
                   phase_margin_deg_target=design.phase_margin_deg,
                   current_loop=CurrentLoopSummary(**loop.__dict__, bandwidth_hz=loop.bandwidth(inductance)),
                   assumed=tuple(amplifier.assumed), feedforward=feedforward,
                   current_limit=current_limit,
                   loops=tuple(LoopModeMargins(c.loop, _finite(c.crossover_hz), _finite(c.phase_margin_deg),
                                               _finite(c.gain_margin), c.pose, c.mode, c.mass)
                               for c in design.checks))


@dataclass(frozen=True)
class PoseMargins:
    """The sampled loop's margins at one pose of the motion (the worst leg's, by phase margin),
    the robot's reflected mass there in the plant; None where infinite or undefined."""

    crossover_hz: float | None
    phase_margin_deg: float | None
    gain_margin: float | None

    @classmethod
    def of(cls, margins: LoopMargins) -> PoseMargins:
        return cls(_finite(margins.crossover_hz), _finite(margins.phase_margin_deg), _finite(margins.gain_margin))


@dataclass(frozen=True)
class StopContact:
    """One contact of a leg's nut with an end stop (``docs/drives.md``, "End stops")."""

    leg: str
    stop: str
    time_contact: float
    duration_contact: float
    speed_impact: float
    force_contact_peak: float

    def describe(self) -> str:
        """One line for a person: which leg, which stop, when, how hard."""
        return (f"leg {self.leg}'s nut hit {self.stop} at t = {self.time_contact:.6g} s at"
                f" {self.speed_impact * 1e3:.3g} mm/s and stayed {self.duration_contact:.3g} s, taking up to"
                f" {self.force_contact_peak:.4g} N")


def stop_contacts(columns: Mapping[str, np.ndarray], drive, stroke_min: float, stroke_max: float
                  ) -> tuple[StopContact, ...]:
    """The end-stop contacts of a run, from its time series: each stretch of samples at which a
    nut stands on ``stroke_min`` or ``stroke_max`` [m] (the drive places it there exactly). The
    stop's force is f10 less what the screw pushes with (``drive.screw_push`` of the motor
    torque: the least force a torque pushing into the stop delivers; ``drive`` a
    :class:`motor_models.Drive` of the run's parts), and only where the stop pushes back (a nut
    the screw's friction holds on its own takes nothing from the stop)."""
    t = np.asarray(columns["t"])
    contacts = []
    for leg in LEGS:
        lam, f10 = np.asarray(columns[f"lambda_{leg}"]), np.asarray(columns[f"f10_{leg}"])
        push = drive.screw_push(np.asarray(columns[f"torque_{leg}"]))
        speed = drive.travel_per_radian * np.asarray(columns[f"speed_{leg}"])  # [m/s] the nut's
        for name, position, side in (("stroke_min", stroke_min, 1.0), ("stroke_max", stroke_max, -1.0)):
            if not math.isfinite(position):
                continue
            touching = np.abs(lam - position) <= 1e-12 * max(1.0, abs(position))
            edges = np.flatnonzero(np.diff(np.concatenate(([0], touching.astype(np.int8), [0]))))
            for first, after in zip(edges[::2], edges[1::2], strict=True):
                force = np.maximum(0.0, side * (f10[first:after] - push[first:after]))
                before = max(first - 1, 0)  # the last sample before the impact
                contacts.append(StopContact(
                    leg=leg, stop=name, time_contact=float(t[first]),
                    duration_contact=float(t[min(after, len(t) - 1)] - t[first]),
                    speed_impact=float(abs(speed[before])), force_contact_peak=float(force.max())))
    return tuple(sorted(contacts, key=lambda c: c.time_contact))


STALL_DURATION = 0.05
"""[s] a nut counts as stalled when its motor stays this long (or longer) below
:data:`STALL_SPEED_FRACTION` of its no-load speed while it draws more than its nominal current
or sits at its supply voltage or current limit."""
STALL_SPEED_FRACTION = 0.01
CHATTER_WINDOW = 50
"""Steps over which a nut force's chatter is counted (:func:`run_warnings`)."""
CHATTER_REVERSALS = 10
"""A co-simulation warns of chatter where a leg's nut force turns back at this many steps (or
more) within :data:`CHATTER_WINDOW`: measured, a run that settles has at most one there, a
self-locking screw whose power flow the coupled step does not settle 25 to 43."""
CONDITION_WARNING = 100.0
"""A co-simulation warns where a leg's condition number (that of its Q_i, eq. 6) exceeds this:
a tenth of the level at which the inverse dynamics refuses a pose
(``pupu3_model.kinematics.DEFAULT_MAX_CONDITION``, 1e3). Along the paper's motions it stays
below 10."""


@dataclass(frozen=True)
class RunWarning:
    """Something a run did that its figures alone do not say, though nothing refused it: the
    first stretch of samples of each kind (``warning``: ``stall``, ``near_singularity``,
    ``above_base``) and leg (None for the whole platform), where it starts and how long it lasts
    [s], and a line for a person."""

    warning: str
    leg: str | None
    time_warning: float
    duration_warning: float
    message: str


def _stretches(t: np.ndarray, flagged: np.ndarray) -> list[tuple[int, int, float]]:
    """(first, after, duration [s]) of each run of consecutive flagged samples."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], flagged.astype(np.int8), [0]))))
    return [(int(first), int(after), float(t[min(after, len(t) - 1)] - t[first]))
            for first, after in zip(edges[::2], edges[1::2], strict=True)]


def run_warnings(columns: Mapping[str, np.ndarray], motor, current_limit: float | None,
                 condition: np.ndarray) -> tuple[RunWarning, ...]:
    """The warnings of a co-simulation from its time series, with ``motor`` (a
    :class:`motor_models.DCMotor`) the drives' motor and ``condition`` (N, 3) each leg's
    condition number along the actual poses (:func:`pupu3_model.mechanics.platform_poses`).

    - ``stall``: a motor below :data:`STALL_SPEED_FRACTION` of its no-load speed for at least
      :data:`STALL_DURATION` while it draws more than its nominal current or stands at the supply
      voltage or at ``current_limit`` [A] (a nut pushing against something it cannot move);
    - ``near_singularity``: a leg's condition number above :data:`CONDITION_WARNING`;
    - ``above_base``: the platform centre at or above the base plane (z <= 0; z0 points down),
      on the wrong side of the base for this robot;
    - ``chatter``: a leg's nut force f10 turning back (its change reversing sign, each change
      above 1 % of the leg's peak force and 0.5 N) at :data:`CHATTER_REVERSALS` steps or more
      within :data:`CHATTER_WINDOW`: the step's coupling does not settle the drive's power flow
      (a self-locking screw near the edge of its holding band), so the forces, currents and
      temperatures of that stretch are the scheme's, not the machine's.
    """
    t = np.asarray(columns["t"])
    found = []
    for j, leg in enumerate(LEGS):
        speed, current = np.abs(columns[f"speed_{leg}"]), np.abs(columns[f"current_{leg}"])
        at_limit = np.abs(columns[f"u_{leg}"]) >= motor.supply_voltage * (1.0 - 1e-9)
        if current_limit is not None:
            at_limit |= current >= current_limit * (1.0 - 1e-3)
        pushing = at_limit | (current > motor.nominal_current)
        stalled = (speed < STALL_SPEED_FRACTION * motor.no_load_speed) & pushing
        for first, after, duration in _stretches(t, stalled):
            if duration >= STALL_DURATION:
                found.append(RunWarning(
                    "stall", leg, float(t[first]), duration,
                    f"leg {leg}'s nut stalled at t = {t[first]:.6g} s for {duration:.3g} s at lambda ="
                    f" {columns[f'lambda_{leg}'][first]:.4g} m, drawing up to {current[first:after].max():.3g} A"
                    f" (nominal {motor.nominal_current:.3g} A)"))
                break
        force = np.asarray(columns[f"f10_{leg}"])
        change = np.diff(force)
        scale = max(0.5, 0.01 * float(np.max(np.abs(force), initial=0.0)))
        turns = (change[1:] * change[:-1] < 0.0) & (np.abs(change[1:]) > scale) & (np.abs(change[:-1]) > scale)
        if turns.size >= CHATTER_WINDOW:
            counts = np.convolve(turns.astype(float), np.ones(CHATTER_WINDOW), "valid")
            chattering = np.zeros(len(t), dtype=bool)
            for start in np.flatnonzero(counts >= CHATTER_REVERSALS):  # from its first turn to its last
                at = start + np.flatnonzero(turns[start:start + CHATTER_WINDOW])
                chattering[at[0] + 1:at[-1] + 2] = True
            for first, after, duration in _stretches(t, chattering)[:1]:
                found.append(RunWarning(
                    "chatter", leg, float(t[first]), duration,
                    f"leg {leg}'s nut force chattered from t = {t[first]:.6g} s for {duration:.3g} s, turning back at"
                    f" up to {int(counts.max())} of {CHATTER_WINDOW} steps (between {force[first:after].min():.4g}"
                    f" and {force[first:after].max():.4g} N): the coupled step does not settle the screw's power"
                    " flow there, so that stretch's figures are not the machine's (docs/drives.md)"))
        high = condition[:, j] > CONDITION_WARNING
        for first, after, duration in _stretches(t, high)[:1]:
            found.append(RunWarning(
                "near_singularity", leg, float(t[first]), duration,
                f"leg {leg} came near a singularity at t = {t[first]:.6g} s for {duration:.3g} s: condition number"
                f" up to {condition[first:after, j].max():.4g} (warning above {CONDITION_WARNING:g})"))
    z = np.asarray(columns["z"])
    for first, after, duration in _stretches(t, z <= 0.0)[:1]:
        found.append(RunWarning(
            "above_base", None, float(t[first]), duration,
            f"the platform rose to the base plane or above it at t = {t[first]:.6g} s for {duration:.3g} s"
            f" (z down to {z[first:after].min():.4g} m; z0 points down, the platform belongs below the base)"))
    return tuple(sorted(found, key=lambda w: w.time_warning))


@dataclass(frozen=True)
class CosimSummary:
    """What ``pupu3 cosim`` writes to ``summary.json``: the run's setting and each leg's figures."""

    trajectory: str
    models: str
    motor: str
    screw: str
    gear: Gear
    dt: float
    settling_time: float
    controller: CascadeSummary | ControllerSummary | None  # None: driven open loop by given voltages
    legs: Mapping[str, LegSummary]
    end_stops: tuple[StopContact, ...] = ()
    warnings: tuple[RunWarning, ...] = ()
    inputs: RunInputs | None = None

    def worst(self, figure: str) -> float | None:
        """The largest of ``figure`` over the legs (None when a leg has none)."""
        values = [getattr(self.legs[leg], figure) for leg in LEGS]
        return None if any(v is None for v in values) else max(values)


def summarize(columns: Mapping[str, np.ndarray], supply_voltage: float) -> dict[str, LegSummary]:
    """Per-leg figures of a co-simulation's time series: tracking errors, peak and RMS current and
    torque, peak speed and voltage, electrical energy, final winding temperature, and the fraction
    of steps at the supply voltage [V]."""
    t = np.asarray(columns["t"])
    legs = {}
    for leg in LEGS:
        error = np.abs(columns[f"error_{leg}"])
        current, torque = columns[f"current_{leg}"], columns[f"torque_{leg}"]
        u = columns[f"u_{leg}"]
        legs[leg] = LegSummary(
            max_tracking_error=float(error.max()),
            max_tracking_error_settled=max_settled(error, t),
            peak_current=float(np.abs(current).max()),
            rms_current=cycle_rms(current, t),
            peak_torque=float(np.abs(torque).max()),
            rms_torque=cycle_rms(torque, t),
            peak_speed=float(np.abs(columns[f"speed_{leg}"]).max()),
            peak_voltage=float(np.abs(u).max()),
            energy_electrical=electrical_energy(t, u, current),
            temperature_winding_final=float(columns[f"temperature_winding_{leg}"][-1]),
            saturated_fraction=float(np.mean(np.abs(u) >= supply_voltage * (1 - 1e-12))),
        )
    return legs
