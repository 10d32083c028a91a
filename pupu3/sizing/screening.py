"""Screening: a candidate's figures and checks from the force profile alone, vectorized.

No co-simulation: the drive is taken to follow the reference exactly, so its motor speed and
acceleration are the nut's divided by the travel per radian, and its torque and voltage are the
drive's inverse model (:meth:`motor_models.Drive.torque_demand` and ``voltage_demand``, the
same functions the feedforward runs). The limits are widened by the screening tolerance, so
that screening never rejects a candidate the co-simulation would pass.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from motor_models import Drive
from pupu3_model import InverseDynamics, RobotParameters

from .figures import Candidate, LegFigures, Sizing, Thresholds, bus_figures, leg_figures, sizing_of

SCREENING_SPACING = 5e-3
"""[s] the sample spacing screening works at: the drives' figures change over tens of
milliseconds, and the peaks are kept exactly (:func:`screening_forces`)."""


def screening_forces(forces: InverseDynamics, spacing: float = SCREENING_SPACING) -> InverseDynamics:
    """``forces`` on a coarser grid for screening: every k-th sample (k dt about ``spacing``), the
    last one, and every sample where a leg's |f10|, |lambda_dot| or |lambda_ddot| peaks, so that
    the peak figures are the full grid's; RMS, energy, life and heat integrate the coarser grid."""
    time = forces.trajectory.time
    step = float(np.min(np.diff(time))) if time.size > 1 else spacing
    stride = max(1, int(spacing / step + 1e-9))
    if stride == 1:
        return forces
    keep = [np.arange(0, time.size, stride), [time.size - 1]]
    for array in (forces.f10, forces.lambda_dot, forces.lambda_ddot):
        keep.append(np.argmax(np.abs(array), axis=0))
    index = np.unique(np.concatenate(keep))
    motion = forces.trajectory
    coarse = type(motion)(motion.time[index], motion.position[index], motion.velocity[index],
                          motion.acceleration[index], name=motion.name)
    return dataclasses.replace(forces, trajectory=coarse, **{
        item.name: getattr(forces, item.name)[index] for item in dataclasses.fields(forces)
        if item.name != "trajectory"})


def screen_all(candidates: list[Candidate], params: RobotParameters, forces: InverseDynamics,
               thresholds: Thresholds | None = None) -> list[Sizing]:
    """:func:`screen` of every candidate, the drive's figures computed once for candidates that
    differ only in an amplifier of the same continuous current (the amplifier changes the checks,
    not the motion)."""
    thresholds = thresholds or Thresholds()
    done: dict[tuple, tuple] = {}
    out = []
    for candidate in candidates:
        amplifier = candidate.amplifier
        key = (candidate.motor, candidate.screw, candidate.gear, candidate.gearhead,
               None if amplifier is None else amplifier.continuous_current)
        if key not in done:
            done[key] = _figures(candidate, forces, thresholds)
        legs, worst, t, power = done[key]
        bus = bus_figures(candidate, t, power, thresholds, float(t[-1] - t[0]) + thresholds.dwell)
        out.append(sizing_of(candidate, params, "screening", legs, thresholds, thresholds.screening_tolerance, bus,
                             worst))
    return out


def _figures(candidate: Candidate, forces: InverseDynamics, thresholds: Thresholds):
    drive = Drive(candidate.motor, candidate.screw, candidate.gear)
    f_load, lambda_dot, lambda_ddot = forces.f10, forces.lambda_dot, forces.lambda_ddot
    motor = candidate.motor
    torque = drive.torque_demand(f_load, lambda_dot, lambda_ddot)
    speed = lambda_dot / drive.travel_per_radian
    voltage = drive.steady_voltage(torque, lambda_dot)  # voltage_demand without computing the torque again
    current = torque / motor.torque_constant
    t = forces.trajectory.time
    power = voltage * current
    legs = leg_figures(candidate, t, torque, current, speed, voltage, f_load, power, f_load * lambda_dot, thresholds)
    return legs, LegFigures.worst_of(legs), t, power


def screen(candidate: Candidate, params: RobotParameters, forces: InverseDynamics,
           thresholds: Thresholds | None = None) -> Sizing:
    """Figures and checks of ``candidate`` along ``forces`` (the inverse dynamics of the motion),
    current torque / k and the winding at 25 degC."""
    return screen_all([candidate], params, forces, thresholds)[0]

