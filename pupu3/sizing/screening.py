"""Screening: candidates' figures and checks from the force profile alone, vectorized.

No co-simulation: the drive is taken to follow the reference exactly, so its motor speed and
acceleration are the nut's divided by the travel per radian, and its torque and voltage are the
drive's inverse model (:meth:`motor_models.Drive.torque_demand` and ``steady_voltage``, the
same functions the feedforward runs). Its checks are against the true limits (with their
reserves); a candidate within the screening tolerance of them (:attr:`Sizing.screened_in`) is
kept for the co-simulation, so that screening never rejects one the co-simulation would pass.

Every distinct drive (motor, screw, gear) is a group of three columns, one per leg. What depends
only on the screw and gear (the inverse model's terms, :meth:`motor_models.Drive.torque_terms`,
and :func:`pupu3.sizing.figures.screw_figures`) is computed once per pair; the drives of one
motor then run together over (N, 3 K) arrays (:class:`motor_models.drive.DriveColumns`,
:func:`pupu3.sizing.figures.motor_figures`), and only the checks are per candidate.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from motor_models.drive import DriveColumns, motion_direction
from pupu3_model import LEGS, InverseDynamics, RobotParameters

from ..cosim.summary import held_power
from .figures import (
    ActuatorColumns,
    Candidate,
    Check,
    RobotLoads,
    Sizing,
    Thresholds,
    bus_flows,
    bus_of,
    drive_checks,
    figures_of,
    holding_torques,
    motor_figures,
    screw_figures,
    sizing_of,
    worst_columns,
)

SCREENING_SPACING = 1e-2
"""[s] the sample spacing screening works at: the drives' figures change over tens of
milliseconds, and the peaks of the force and motion are kept exactly (:func:`screening_forces`).
On the built-in cycles and the catalog, screening at 10 ms gives the verdicts of the full 1 ms
grid, its RMS figures within 0.5 % and the winding's rise within 1 % (tests/test_screening.py)."""
_BATCH = 256
"""Drives screened in one set of arrays at most: (N, 3 x 256) samples of each quantity, a few MB."""


def screening_forces(forces: InverseDynamics, spacing: float = SCREENING_SPACING) -> InverseDynamics:
    """``forces`` on a coarser grid for screening: every k-th sample (k dt about ``spacing``), the
    last one, every sample where a leg's |f10|, |lambda_dot| or |lambda_ddot| peaks, so that
    the peak figures are the full grid's, and the samples on both sides of a change of a leg's
    direction of motion; RMS, energy, life and heat integrate the coarser grid."""
    time = forces.trajectory.time
    step = float(np.min(np.diff(time))) if time.size > 1 else spacing
    stride = max(1, int(spacing / step + 1e-9))
    if stride == 1:
        return forces
    keep = [np.arange(0, time.size, stride), [time.size - 1]]
    for array in (forces.f10, forces.lambda_dot, forces.lambda_ddot):
        keep.append(np.argmax(np.abs(array), axis=0))
    # where a leg's motion changes direction, or stops or starts, the inverse model's torque
    # steps (the friction's sign, the screw's power flow): both sides, so the step is not smeared
    # over the coarse spacing
    turns = np.flatnonzero(np.any(np.diff(motion_direction(forces.lambda_dot, forces.lambda_ddot), axis=0) != 0,
                                  axis=1))
    keep += [turns, turns + 1]
    index = np.unique(np.concatenate(keep))
    motion = forces.trajectory
    coarse = type(motion)(motion.time[index], motion.position[index], motion.velocity[index],
                          motion.acceleration[index], name=motion.name)
    return dataclasses.replace(forces, trajectory=coarse, **{
        item.name: getattr(forces, item.name)[index] for item in dataclasses.fields(forces)
        if item.name != "trajectory"})


def screen_all(candidates: list[Candidate], params: RobotParameters, forces: InverseDynamics,
               thresholds: Thresholds | None = None, loads: RobotLoads | None = None) -> list[Sizing]:
    """:func:`screen` of every candidate, in order; ``loads`` the robot's (default:
    :meth:`~pupu3.sizing.figures.RobotLoads.along` ``forces``).

    The figures that depend only on the screw and gear (and the terms of the inverse model that
    do) are computed once per (screw, gear); the rest once per distinct drive, the drives of one
    motor together: candidates that differ only in an amplifier of the same continuous current
    share them (the amplifier changes the checks, not the motion)."""
    thresholds = thresholds or Thresholds()
    if loads is None:
        loads = RobotLoads.along(params, forces.lambda_)
    part = _Parts()
    drives: dict[tuple, int] = {}
    distinct: list[Candidate] = []
    keys: list[tuple] = []
    drive_of = []
    for candidate in candidates:
        amplifier = candidate.amplifier
        key = (part(candidate.motor), part(candidate.screw), part(candidate.gear), part(candidate.gearhead),
               None if amplifier is None else amplifier.continuous_current)
        drive_of.append(drives.setdefault(key, len(distinct)))
        if drive_of[-1] == len(distinct):
            distinct.append(candidate)
            keys.append(key)
    pairs: dict[tuple, int] = {}  # (screw, gear) -> its number
    pair_of: list[int] = []
    representatives: list[Candidate] = []
    by_motor: dict[int, list[int]] = {}
    for index, candidate in enumerate(distinct):
        pair_of.append(pairs.setdefault((drive_key := keys[index])[1:3], len(pairs)))
        if pair_of[-1] == len(representatives):
            representatives.append(candidate)
        by_motor.setdefault(drive_key[0], []).append(index)
    terms = _ScrewTerms(forces, representatives, thresholds)
    figures: list[tuple] = [()] * len(distinct)
    for indices in by_motor.values():
        for start in range(0, len(indices), _BATCH):
            batch = indices[start:start + _BATCH]
            drives_of_batch = [distinct[i] for i in batch]
            results = terms.screen([pair_of[i] for i in batch], drives_of_batch)
            for index, result in zip(batch, results, strict=True):
                figures[index] = result
    t = forces.trajectory.time
    period = float(t[-1] - t[0]) + thresholds.dwell
    shared: dict[int, tuple[Check, ...]] = {}  # the checks no amplifier changes, per drive
    out = []
    for candidate, drive in zip(candidates, drive_of, strict=True):
        legs, worst, flows = figures[drive]
        if drive not in shared:
            shared[drive] = drive_checks(candidate, loads, worst, thresholds)
        net = sum(figures.energy_per_cycle for figures in legs.values())
        out.append(sizing_of(candidate, loads, "screening", legs, thresholds,
                             bus_of(candidate, *flows, net, thresholds, period), worst, shared[drive]))
    return out


class _Parts:
    """Numbers for parts (motors, screws, gears, gearheads) equal by value, found by identity first:
    the catalog hands out one object per part, and comparing parts by value costs."""

    def __init__(self):
        self._by_identity: dict[int, tuple[object, int]] = {}
        self._by_value: dict[object, int] = {}

    def __call__(self, item) -> int:
        known = self._by_identity.get(id(item))
        if known is None:  # keep the item alive with its number, so its id is never reused meanwhile
            known = self._by_identity[id(item)] = (item, self._by_value.setdefault(item, len(self._by_value)))
        return known[1]


class _ScrewTerms:
    """What the motion asks of each (screw, gear) pair, whatever the motor: the inverse model's
    terms (:meth:`motor_models.Drive.torque_terms`) and the :func:`screw_figures`, for all pairs at
    once, three leg columns each (column-major: the drives' columns are gathered from them)."""

    def __init__(self, forces: InverseDynamics, pairs: list[Candidate], thresholds: Thresholds):
        count = len(pairs)
        self.forces, self.thresholds = forces, thresholds
        f_load, lambda_dot, lambda_ddot = (np.asfortranarray(np.tile(array, (1, count))) for array in
                                           (forces.f10, forces.lambda_dot, forces.lambda_ddot))
        inverse = DriveColumns([(c.motor, c.screw, c.gear) for c in pairs], len(LEGS))
        self.lambda_dot = lambda_dot
        self.terms = inverse.torque_terms(f_load, lambda_dot, lambda_ddot)
        columns = ActuatorColumns.of(pairs)
        self.screw = screw_figures(columns, forces.trajectory.time, f_load, self.terms[2], f_load * lambda_dot,
                                   thresholds)
        self.hold_torque = holding_torques(columns, f_load[-1])

    def screen(self, pair_of_drive: list[int], batch: list[Candidate]) -> list[tuple]:
        """(legs, worst leg, bus flows) of each drive of ``batch``, whose (screw, gear) pairs are
        ``pair_of_drive``: every leg of every drive a column of one set of arrays."""
        count = len(batch)
        legs_count = len(LEGS)
        index = (legs_count * np.asarray(pair_of_drive)[:, None] + np.arange(legs_count)).ravel()
        inverse = DriveColumns([(c.motor, c.screw, c.gear) for c in batch], legs_count)
        torque = inverse.torque_of(*(term[:, index] for term in self.terms))
        voltage = inverse.steady_voltage(torque, self.lambda_dot[:, index])
        current = torque / inverse.motor.torque_constant
        power = voltage * current
        t = self.forces.trajectory.time
        values = {name: column[index] for name, column in self.screw.items()}
        values.update(motor_figures(ActuatorColumns.of(batch), t, torque, current, voltage, power,
                                    self.hold_torque[index], self.thresholds))
        legs = figures_of(values, 0, legs_count * count)
        worst = figures_of(worst_columns(values), 0, count)
        flows = [np.asarray(flow).tolist() for flow in bus_flows(t, held_power(voltage, current))]
        return [(dict(zip(LEGS, legs[legs_count * k:legs_count * (k + 1)], strict=True)), worst[k],
                 tuple(flow[k] for flow in flows)) for k in range(count)]


def screen(candidate: Candidate, params: RobotParameters, forces: InverseDynamics,
           thresholds: Thresholds | None = None) -> Sizing:
    """Figures and checks of ``candidate`` along ``forces`` (the inverse dynamics of the motion),
    current torque / k and the winding at 25 degC."""
    return screen_all([candidate], params, forces, thresholds)[0]
