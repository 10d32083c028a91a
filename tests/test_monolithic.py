"""The coupled co-simulation against the monolithic ODE of the same robot and drives (Radau)."""

from __future__ import annotations

import numpy as np
import pytest
from monolithic import monolithic

from motor_models import DEFAULT_MOTOR, DEFAULT_SCREW, Gear, load_motor, load_screw
from pupu3.cosim import CosimConfig, run_cosimulation
from pupu3_model import LEGS, RobotParameters, Trajectory, example

WINDOW = 0.1  # s of the paper's 3 s vertical motion: the reference costs ~0.2 s per millisecond
SETTLED = 0.03  # s: 3 / (2 pi 16 Hz), the start-pose loop's settling: the start from rest has decayed by then


def _leg_columns(columns, family):
    return np.column_stack([columns[f"{family}_{leg}"] for leg in LEGS])


@pytest.fixture(scope="module")
def comparisons():
    """For steps of 1 and 0.5 ms: |co-simulation - monolithic| of nut positions over the motion's
    excursion and of currents over the motion's peak current, with their times."""
    params, motor, screw = RobotParameters(), load_motor(DEFAULT_MOTOR), load_screw(DEFAULT_SCREW)
    out = {}
    for dt in (1e-3, 5e-4):
        whole = example("vertical", params, dt=dt)
        n = round(WINDOW / dt) + 1
        part = Trajectory(whole.time[:n], whole.position[:n], whole.velocity[:n], whole.acceleration[:n],
                          name="vertical, first 0.1 s")
        positions, currents = monolithic(params, part, motor, screw, Gear(), dt, rtol=1e-8, atol=1e-10)
        cosim = run_cosimulation(params, part, CosimConfig(dt=dt), backend="python", progress=False).columns
        full = run_cosimulation(params, whole, CosimConfig(dt=dt), backend="python", progress=False).columns
        excursion = np.ptp(_leg_columns(full, "lambda"), axis=0).max()
        peak = np.abs(_leg_columns(full, "current")).max()
        out[dt] = {"time": part.time,
                   "position": np.abs(_leg_columns(cosim, "lambda") - positions).max(axis=1) / excursion,
                   "current": np.abs(_leg_columns(cosim, "current") - currents).max(axis=1) / peak}
    return out


@pytest.mark.slow
def test_coupled_cosimulation_agrees_with_the_monolithic_solution(comparisons):
    coarse, fine = comparisons[1e-3], comparisons[5e-4]
    assert coarse["position"].max() < 1e-3
    settled_coarse = coarse["current"][coarse["time"] >= SETTLED].max()
    settled_fine = fine["current"][fine["time"] >= SETTLED].max()
    assert settled_coarse < 1e-3
    assert settled_fine <= 0.5 * settled_coarse  # first order in the step: the gap at least halves


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the coupling lags the robot's off-diagonal mass terms by a step while the"
                                       " loop's start transient changes the accelerations fast, and the first step"
                                       " from rest runs on the static holding rule: 9.5e-3 of the peak current at"
                                       " 5 ms with 1 ms steps, 4.1e-3 with 0.5 ms. A coupling implicit in the whole"
                                       " mass matrix (tried: 8 fixed-point iterations a step, the drives rolled back)"
                                       " gives 4.5e-4 at 1 ms but 6.6e-4 at 0.5 ms, the first step from rest then"
                                       " dominating (issue #9)")
def test_currents_agree_from_the_start_from_rest(comparisons):
    coarse, fine = comparisons[1e-3], comparisons[5e-4]
    assert coarse["current"].max() < 1e-3
    assert fine["current"].max() <= 0.5 * coarse["current"].max()
