"""Refusals of the rail strokes and U-joint angles name the first sample past a limit.

The expected sample is found independently of the limit checks: the nut positions are the
unlimited robot's inverse dynamics outputs ``lambda_A..C``, the joint angles each leg rod's
direction (its kinematics) against its direction in the central configuration.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from pupu3_model import (
    LEGS,
    InverseDynamicsModel,
    RobotParameters,
    Trajectory,
    WorkspaceError,
    example,
    inverse_dynamics,
    kinematics,
    straight_move,
)


def joint_angles(params: RobotParameters, motion: Trajectory) -> np.ndarray:
    """(N, 3 legs) [rad]: each leg rod's angle from its central direction."""
    central = np.stack([leg.w_central for leg in params.geometry.legs])
    return np.arccos(np.clip(np.einsum("nlj,lj->nl", kinematics(params, motion).w, central), -1.0, 1.0))


def first_violation(bad: np.ndarray) -> tuple[int, str]:
    """The earliest sample of ``bad`` (N, 3 legs) and the first leg past the limit there."""
    assert bad.any()
    k = int(np.argmax(bad.any(axis=1)))
    return k, LEGS[int(np.argmax(bad[k]))]


def assert_names(error: WorkspaceError, motion: Trajectory, k: int, leg: str, words: str,
                 sample_label: bool = True) -> None:
    assert words in str(error)
    assert error.leg == leg and f"leg {leg}'s" in str(error)
    assert error.time == pytest.approx(float(motion.time[k]), abs=1e-12)
    assert f"t = {motion.time[k]:.6g} s" in str(error)
    if sample_label:
        assert re.search(rf"\(sample {k}\)", str(error)), str(error)


def first_refused_sample(params: RobotParameters, motion: Trajectory) -> tuple[int, WorkspaceError]:
    """The single-sample path, stepped along the motion: where it first refuses."""
    model = InverseDynamicsModel(params)
    for k in range(len(motion)):
        try:
            model.evaluate(motion.position[k], motion.velocity[k], motion.acceleration[k], float(motion.time[k]))
        except WorkspaceError as error:
            return k, error
    raise AssertionError("no sample refused")


# the array path in chunks of 4096 samples: 6001 samples, the first violations in either chunk
@pytest.mark.parametrize(("changes", "words"), [
    ({"stroke_max": 0.25}, "outside its rail's stroke"),  # from 2.2505 s: the second chunk
    ({"max_joint_angle": 0.3}, "more than max_joint_angle"),  # from 0.983 s: the first chunk
])
def test_inverse_dynamics_names_the_first_sample_past_a_limit(paper, changes, words):
    motion = example("vertical", paper, dt=5e-4)
    assert len(motion) > 4096
    if "stroke_max" in changes:
        bad = inverse_dynamics(paper, motion).lambda_ > changes["stroke_max"]
    else:
        bad = joint_angles(paper, motion) > changes["max_joint_angle"]
    k, leg = first_violation(bad)
    limited = paper.replace(**changes)
    with pytest.raises(WorkspaceError) as info:
        inverse_dynamics(limited, motion)
    assert_names(info.value, motion, k, leg, words)
    # the single-sample path refuses first at the same sample, with the same words
    k_sample, error = first_refused_sample(limited, motion)
    assert k_sample == k
    assert_names(error, motion, k, leg, words, sample_label=False)


def test_a_stroke_passed_before_the_workspace_ends_is_named_first(paper):
    """Up and out of reach: the nuts pass stroke_min before the legs cannot reach at all; the
    refusal names the stroke at its first sample, not the later, unreachable pose."""
    motion = straight_move(np.array([0.0, 0.0, paper.h]), np.array([0.0, 0.0, 0.8]), 3.0, dt=0.01)
    with pytest.raises(WorkspaceError, match="cannot reach the platform") as info:
        inverse_dynamics(paper, motion)  # unlimited: out of reach
    reach = int(np.searchsorted(motion.time, info.value.time))  # the first unreachable sample
    head = Trajectory(motion.time[:reach], motion.position[:reach], motion.velocity[:reach],
                      motion.acceleration[:reach])
    stroke_min = -0.1
    k, leg = first_violation(inverse_dynamics(paper, head).lambda_ < stroke_min)
    assert k < reach
    limited = paper.replace(stroke_min=stroke_min)
    with pytest.raises(WorkspaceError) as info:
        inverse_dynamics(limited, motion)
    assert_names(info.value, motion, k, leg, "outside its rail's stroke")
    assert first_refused_sample(limited, motion)[0] == k


@pytest.mark.parametrize(("name", "max_joint_angle"), [
    ("vertical", 0.3),  # first past it at 0.983 s (all legs alike: leg A), the design's middle pose 1.5 s
    ("horizontal", 1.0),  # leg C from 0.214 s; at the middle pose B is past it too
])
def test_cosimulation_names_the_first_sample_past_the_joint_angle(paper, name, max_joint_angle):
    """The controller's design looks at the start, middle and end poses of the reference; a
    refusal there names the first sample of the motion past the limit, and its leg."""
    from pupu3.cosim import CosimConfig, run_cosimulation

    motion = example(name, paper, dt=1e-3)
    k, leg = first_violation(joint_angles(paper, motion) > max_joint_angle)
    assert 0 < k < len(motion) // 2
    with pytest.raises(WorkspaceError) as info:
        run_cosimulation(paper.replace(max_joint_angle=max_joint_angle), motion, CosimConfig(),
                         backend="python", progress=False)
    assert_names(info.value, motion, k, leg, "more than max_joint_angle", sample_label=False)
