"""Screening: a candidate's figures and checks from the force profile alone, vectorized.

No co-simulation: the drive is taken to follow the reference exactly, so its motor speed and
acceleration are the nut's divided by the travel per radian, and its torque and voltage are the
drive's inverse model (:meth:`motor_models.Drive.torque_demand` and ``voltage_demand``, the
same functions the feedforward runs). The limits are widened by the screening tolerance, so
that screening never rejects a candidate the co-simulation would pass.
"""

from __future__ import annotations

from motor_models import Drive
from pupu3_model import InverseDynamics, RobotParameters

from .figures import Candidate, Sizing, Thresholds, bus_figures, leg_figures, sizing_of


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
        legs, t, power = done[key]
        bus = bus_figures(candidate, t, power, thresholds, float(t[-1] - t[0]) + thresholds.dwell)
        out.append(sizing_of(candidate, params, "screening", legs, thresholds, thresholds.screening_tolerance, bus))
    return out


def _figures(candidate: Candidate, forces: InverseDynamics, thresholds: Thresholds):
    drive = Drive(candidate.motor, candidate.screw, candidate.gear)
    f_load, lambda_dot, lambda_ddot = forces.f10, forces.lambda_dot, forces.lambda_ddot
    torque = drive.torque_demand(f_load, lambda_dot, lambda_ddot)
    voltage = drive.voltage_demand(f_load, lambda_dot, lambda_ddot)
    current = torque / candidate.motor.torque_constant
    speed = lambda_dot / drive.travel_per_radian
    t = forces.trajectory.time
    power = voltage * current
    return leg_figures(candidate, t, torque, current, speed, voltage, f_load, power, f_load * lambda_dot,
                       thresholds), t, power


def screen(candidate: Candidate, params: RobotParameters, forces: InverseDynamics,
           thresholds: Thresholds | None = None) -> Sizing:
    """Figures and checks of ``candidate`` along ``forces`` (the inverse dynamics of the motion),
    current torque / k and the winding at 25 degC."""
    return screen_all([candidate], params, forces, thresholds)[0]

