"""Every bad input gets its specific error, naming what is wrong and where."""

from __future__ import annotations

import numpy as np
import pytest

from pupu3_model import (
    InverseDynamicsModel,
    ParameterError,
    Pupu3Error,
    RobotParameters,
    SingularityError,
    Trajectory,
    TrajectoryError,
    WorkspaceError,
    example,
    inverse_dynamics,
    kinematics,
    newton_euler,
    straight_move,
)


@pytest.mark.parametrize(("changes", "words"), [
    ({"l2": 0.0}, ["l2", "positive length"]),
    ({"r": -0.1}, ["r", "positive length"]),
    ({"m3": -1.0}, ["m3", "positive mass"]),
    ({"mp": 0.0}, ["mp", "positive mass"]),
    ({"theta": 0.0}, ["theta", "(0, pi/2)"]),
    ({"nu": 2.0}, ["nu", "(0, pi/2)"]),
    ({"l2": 0.1}, ["no central configuration", "eq. (1)"]),
    ({"h": float("nan")}, ["h", "finite"]),
    ({"g": -9.8}, ["g", "[0, 100]"]),
    ({"mp": 1e308}, ["mp", "up to 100000 kg"]),
    ({"mp": 1e8}, ["mp", "up to 100000 kg"]),
    ({"l0": 1e300}, ["l0", "up to 100 m"]),
    ({"g": 1e5}, ["g", "[0, 100]"]),
    ({"J3": ((1e308, 0, 0), (0, 1e308, 0), (0, 0, 1e308))}, ["J3", "at most 1e+06 kg m2"]),
    ({"J3": ((1, 0, 0), (0, 1, 0), (0, 0, 3))}, ["J3", "triangle"]),
    ({"J2": ((1, 2, 0), (0, 1, 0), (0, 0, 1))}, ["J2", "symmetric"]),
    ({"J4": ((-1, 0, 0), (0, 1, 0), (0, 0, 1))}, ["J4", "positive semi-definite"]),
    ({"J4": ((1, 0), (0, 1))}, ["J4", "3 x 3"]),
])
def test_bad_parameters(changes, words):
    with pytest.raises(ParameterError) as info:
        RobotParameters(**changes)
    for word in words:
        assert word in str(info.value)
    assert isinstance(info.value, ValueError) and isinstance(info.value, Pupu3Error)


def test_every_bad_parameter_is_reported_at_once():
    with pytest.raises(ParameterError) as info:
        RobotParameters(l0=-1.0, m1=0.0, theta=3.0)
    assert len(info.value.problems) == 3
    assert all(name in str(info.value) for name in ("l0", "m1", "theta"))


def test_horizontal_motion_at_z_h_leaves_the_workspace(paper):
    """docs/conventions.md: the horizontal motion at z = h cannot be reached by leg A near x = y = 0.07 m."""
    move = straight_move((0, 0, paper.h), (0.1, 0.1, paper.h), 3.0, dt=0.01, name="horizontal at z = h")
    for solver in (inverse_dynamics, kinematics, newton_euler):
        with pytest.raises(WorkspaceError) as info:
            solver(paper, move)
        assert info.value.leg == "A"
        k = int(np.argmin(np.abs(move.time - info.value.time)))
        assert 0.06 < move.position[k, 0] < 0.08
        assert "leg A" in str(info.value) and "t = " in str(info.value)
    model = InverseDynamicsModel(paper)
    with pytest.raises(WorkspaceError, match="leg A"):
        model.evaluate(move.position[-1], move.velocity[-1], move.acceleration[-1], 3.0)


def _boundary_pose(paper) -> np.ndarray:
    """A pose a hair inside the workspace boundary along the horizontal line at z = h."""
    direction = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
    inside, outside = 0.0, 0.2
    for _ in range(80):
        middle = 0.5 * (inside + outside)
        pose = np.array([0.0, 0.0, paper.h]) + middle * direction
        try:
            InverseDynamicsModel(paper, max_condition=np.inf).evaluate(pose, (0, 0, 0), (0, 0, 0))
        except WorkspaceError:
            outside = middle
        except SingularityError:
            inside = middle
        else:
            inside = middle
    return np.array([0.0, 0.0, paper.h]) + inside * direction


def test_near_singular_pose_is_refused(paper):
    pose = _boundary_pose(paper)
    at_rest = Trajectory(np.array([1.25]), pose[None], np.zeros((1, 3)), np.zeros((1, 3)))
    with pytest.raises(SingularityError) as info:
        inverse_dynamics(paper, at_rest)
    assert info.value.leg == "A" and info.value.condition_number > 1e6
    assert "Q_A" in str(info.value) and "condition number" in str(info.value) and "t = 1.25" in str(info.value)
    with pytest.raises(SingularityError):
        InverseDynamicsModel(paper).evaluate(pose, (0, 0, 0), (0, 0, 0))
    # a stricter user threshold refuses an ordinary pose, a looser one accepts the boundary pose
    with pytest.raises(SingularityError):
        inverse_dynamics(paper, example("vertical", paper), max_condition=2.0)


def test_batch_path_reports_the_first_bad_sample(paper):
    pose = _boundary_pose(paper)
    n = 50
    positions = np.tile([0.0, 0.0, paper.h], (n, 1))
    positions[30] = pose
    positions[40] = [0.2, 0.2, paper.h]  # unreachable, but later
    move = Trajectory(np.arange(n) * 0.1, positions, np.zeros((n, 3)), np.zeros((n, 3)))
    with pytest.raises(SingularityError) as info:
        inverse_dynamics(paper, move)
    assert info.value.time == pytest.approx(3.0)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_inputs(paper, bad):
    model = InverseDynamicsModel(paper)
    with pytest.raises(TrajectoryError, match="vy"):
        model.evaluate((0, 0, 0.4), (0, bad, 0), (0, 0, 0), time=0.5)
    positions = np.tile([0.0, 0.0, 0.4], (3, 1))
    positions[1, 2] = bad
    with pytest.raises(TrajectoryError, match="position"):
        Trajectory(np.arange(3.0), positions, np.zeros((3, 3)), np.zeros((3, 3)))


def test_time_must_increase():
    with pytest.raises(TrajectoryError, match="increase"):
        Trajectory(np.array([0.0, 0.1, 0.1]), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)))


def test_dt_must_divide_the_duration(paper):
    with pytest.raises(TrajectoryError, match="divide"):
        example("vertical", paper, dt=0.007)
    with pytest.raises(TrajectoryError, match="positive"):
        example("vertical", paper, dt=-0.01)
    with pytest.raises(TrajectoryError, match="unknown example"):
        example("diagonal", paper)


def test_no_nan_ever_comes_out(paper):
    """Reachable poses give finite forces; anything else raises instead of returning NaN."""
    rng = np.random.default_rng(5)
    positions = np.array([0.0, 0.0, paper.h]) + rng.uniform([-0.3, -0.3, -0.4], [0.3, 0.3, 0.3], size=(400, 3))
    model = InverseDynamicsModel(paper)
    finite = refused = 0
    for pose in positions:
        try:
            out = model.evaluate(pose, rng.normal(size=3), rng.normal(size=3))
        except (WorkspaceError, SingularityError):
            refused += 1
        else:
            assert np.all(np.isfinite(out))
            finite += 1
    assert finite > 20 and refused > 20


def test_rail_strokes_and_joint_angles_are_refused_in_every_path(paper):
    """Limits the paper's robot does not have: the vertical motion lifts the nuts to about
    0.27 m and bends the joints; a shorter stroke or a stiffer joint refuses it, naming the leg
    and the time, in the vectorized, the single-sample and the actuator-space paths."""
    from pupu3_model.mechanics import ActuatorSpaceModel

    motion = example("vertical", paper, dt=0.1)
    free = inverse_dynamics(paper, motion)
    top = float(np.max(free.lambda_))
    angles = np.degrees(np.arccos(np.clip(np.einsum("nlj,lj->nl", kinematics(paper, motion).w,
                                                    np.stack([leg.w_central for leg in paper.geometry.legs])), -1, 1)))
    short = paper.replace(stroke_max=0.5 * top)
    stiff = paper.replace(max_joint_angle=np.radians(0.5 * angles.max()))
    for limited, words in ((short, "outside its rail's stroke"), (stiff, "U-joints would bend")):
        with pytest.raises(WorkspaceError, match=words) as info:
            inverse_dynamics(limited, motion)
        assert info.value.leg == "A" and info.value.time is not None and 0.0 < info.value.time <= 3.0
        k = round(info.value.time / 0.1)
        with pytest.raises(WorkspaceError, match=words):
            InverseDynamicsModel(limited).evaluate(motion.position[k], motion.velocity[k], motion.acceleration[k])
        with pytest.raises(WorkspaceError, match=words):
            model = ActuatorSpaceModel(limited)
            motion_k = model.platform_motion(free.lambda_[k], free.lambda_dot[k], free.lambda_ddot[k])
            model.inverse.evaluate_tuple(*motion_k)
    assert inverse_dynamics(paper.replace(stroke_max=1.01 * top), motion).f10.shape == (len(motion), 3)
    with pytest.raises(ParameterError, match="stroke_min must be below stroke_max"):
        paper.replace(stroke_min=0.2, stroke_max=0.1)
