"""Duty cycles: closed cycles and what closing them means physically, the cycle file, refusals."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from pupu3.cli import main
from pupu3_model import Trajectory, TrajectoryError, builtin_cycle, example, inverse_dynamics, read_cycle
from pupu3_model.cycles import BUILTIN_DWELL, POSE_TOLERANCE, reversed_motion


@pytest.mark.parametrize("name", ["vertical-cycle", "horizontal-cycle"])
def test_a_closed_cycle_returns_and_the_actuators_work_nets_to_zero(name, paper):
    """The robot model is conservative (rigid bodies, gravity, frictionless joints): over a closed
    cycle the three actuators' work sums to zero, while the one-way move's is the change of
    potential energy m g dh of every moving body."""
    cycle = builtin_cycle(name, paper, dt=1e-3)
    motion = cycle.trajectory
    assert cycle.one_way is False and cycle.repeat is None and cycle.dwell == 0.0
    assert motion.duration == pytest.approx(2 * 3.0 + 2 * BUILTIN_DWELL)
    np.testing.assert_allclose(motion.position[-1], motion.position[0], atol=1e-12)
    np.testing.assert_allclose(motion.velocity[[0, -1]], 0.0, atol=1e-12)
    forces = inverse_dynamics(paper, motion)
    power = np.sum(forces.f10 * forces.lambda_dot, axis=1)
    work = np.trapezoid(power, motion.time)
    out = example(name.removesuffix("-cycle"), paper, dt=1e-3)
    one_way = inverse_dynamics(paper, out)
    lift = np.trapezoid(np.sum(one_way.f10 * one_way.lambda_dot, axis=1), out.time)
    assert abs(work) < 1e-4 * max(abs(lift), np.max(np.abs(power)) * motion.duration)
    if name == "vertical-cycle":  # raising by 2 z* = 0.3 m: about the weight of what rises, times 0.3 m
        assert lift > 0.3 * paper.g * paper.mp
    # the way back runs the way out backwards: the actuators' speeds negated, in reverse order
    back = slice(3500, 6501)
    np.testing.assert_allclose(forces.lambda_dot[back], -one_way.lambda_dot[::-1], atol=1e-12)
    # while resting, the actuators hold the static forces of the end pose: the robot standing still there
    rest = slice(3001, 3500)
    still = inverse_dynamics(paper, Trajectory(np.array([0.0, 1.0]), np.tile(out.position[-1], (2, 1)),
                                               np.zeros((2, 3)), np.zeros((2, 3))))
    np.testing.assert_allclose(forces.f10[rest], np.broadcast_to(still.f10[0], forces.f10[rest].shape), atol=1e-9)


def test_reversing_twice_is_the_identity(paper):
    out = example("horizontal", paper, dt=0.01)
    again = reversed_motion(reversed_motion(out))
    np.testing.assert_allclose(again.time, out.time, rtol=0, atol=1e-14)
    for name in ("position", "velocity", "acceleration"):
        np.testing.assert_array_equal(getattr(again, name), getattr(out, name))


def test_a_cycle_file_equal_to_the_builtin_cycle(tmp_path, paper):
    """The vertical cycle written as a file, the way back once as the reversed example and once as a
    CSV of the reversed samples and once as a cosine move: the same samples."""
    back = reversed_motion(example("vertical", paper, dt=1e-3))
    table = tmp_path / "back.csv"
    with table.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az"])
        writer.writerows(np.column_stack([back.time, back.samples()]).tolist())
    builtin = builtin_cycle("vertical-cycle", paper, dt=1e-3).trajectory
    for way_back in ('example = "vertical"\nreverse = true', 'csv = "back.csv"',
                     'move_to = [0.0, 0.0, 0.4]\nduration = 3.0\nprofile = "cosine"'):
        path = tmp_path / "cycle.toml"
        path.write_text(f'[cycle]\nname = "mine"\n\n[[cycle.segment]]\nexample = "vertical"\n\n'
                        f'[[cycle.segment]]\ndwell = 0.5\n\n[[cycle.segment]]\n{way_back}\n\n'
                        '[[cycle.segment]]\ndwell = 0.5\n')
        cycle = read_cycle(path, paper, dt=1e-3)
        assert cycle.name == "mine" and cycle.repeat is None and not cycle.one_way
        np.testing.assert_allclose(cycle.trajectory.time, builtin.time, atol=1e-9)
        for name in ("position", "velocity", "acceleration"):
            np.testing.assert_allclose(getattr(cycle.trajectory, name), getattr(builtin, name), atol=1e-9,
                                       err_msg=f"{way_back}: {name}")


CYCLE_MISTAKES = [
    ('[[cycle.segment]]\nexample = "vertical"\n', ["300 mm from its start", "one_way = true"]),
    ('[[cycle.segment]]\nexample = "vertical"\n[[cycle.segment]]\nexample = "vertical"\n',
     ["segment 2 (example vertical) starts at (0, 0, 0.4) m", "segment 1 ends at (0, 0, 0.1) m"]),
    ('[[cycle.segment]]\nmove_to = [0, 0, 0.2]\n', ["segment 1", "move_to needs a duration"]),
    ('[[cycle.segment]]\nmove_to = [0, 0, 0.2]\nduration = 1\nspeed = 2\n', ["segment 1 (move_to)", "speed"]),
    ('[[cycle.segment]]\ndwell = -1\n', ["segment 1", "dwell = -1"]),
    ('[[cycle.segment]]\ndwell = 1\nexample = "vertical"\n', ["exactly one of"]),
    ('[[cycle.segment]]\nexample = "diagonal"\n', ["'diagonal'", "vertical, horizontal"]),
    ('[[cycle.segment]]\ncsv = "missing.csv"\n', ["missing.csv"]),
    ('repeat = 0\n[[cycle.segment]]\ndwell = 1\n', ["repeat = 0", "continuous"]),
    ('repeat = "often"\n[[cycle.segment]]\ndwell = 1\n', ["repeat = 'often'"]),
    ('start = [0, 0]\n[[cycle.segment]]\ndwell = 1\n', ["start = [0, 0]"]),
    ('speed = 1\n[[cycle.segment]]\ndwell = 1\n', ["unknown key", "speed"]),
    ('', ["no segment"]),
]


@pytest.mark.parametrize(("body", "expected"), CYCLE_MISTAKES)
def test_cycle_file_mistakes_are_named(tmp_path, paper, body, expected):
    path = tmp_path / "cycle.toml"
    path.write_text("[cycle]\n" + body)
    with pytest.raises(TrajectoryError) as raised:
        read_cycle(path, paper, dt=0.01)
    message = str(raised.value)
    assert message.startswith(str(path)) and "\n" not in message
    for part in expected:
        assert part in message


def test_a_one_way_cycle_is_taken_when_declared(tmp_path, paper):
    path = tmp_path / "cycle.toml"
    path.write_text('[cycle]\none_way = true\nrepeat = 5\n[[cycle.segment]]\nexample = "vertical"\n'
                    '[[cycle.segment]]\nmove_to = [0.02, 0.0, 0.1]\nduration = 1.0\nprofile = "quintic"\n')
    cycle = read_cycle(path, paper, dt=0.01)
    assert cycle.one_way and cycle.repeat == 5 and cycle.trajectory.duration == pytest.approx(4.0)
    assert abs(cycle.trajectory.position[-1, 0] - 0.02) < POSE_TOLERANCE


def test_size_refuses_a_dwell_on_a_closed_cycle_and_a_bad_cycle(tmp_path, capsys):
    assert main(["size", "--cycle", "vertical-cycle", "--dwell", "1", "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--dwell is for a one-way" in err
    bad = tmp_path / "open.toml"
    bad.write_text('[cycle]\n[[cycle.segment]]\nexample = "horizontal"\n')
    assert main(["size", "--cycle", str(bad), "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "one_way = true" in err and str(bad) in err
    assert main(["size", "--repeat", "0", "--out", str(tmp_path / "c")]) == 2
    assert "--repeat" in capsys.readouterr().err
    assert not any(tmp_path.glob("[abc]"))


def test_a_cycle_that_leaves_the_workspace_is_refused_naming_file_segment_and_key(tmp_path, capsys):
    """The third segment's move goes 0.6 m sideways, beyond the legs' reach: the refusal says
    which file, which segment and which key took it there, at the cycle's time."""
    cycle = tmp_path / "far.toml"
    cycle.write_text("[cycle]\nstart = [0.0, 0.0, 0.4]\n"
                     "[[cycle.segment]]\ndwell = 0.5\n"
                     "[[cycle.segment]]\nmove_to = [0.0, 0.0, 0.42]\nduration = 1.0\n"
                     "[[cycle.segment]]\nmove_to = [0.6, 0.0, 0.42]\nduration = 1.0\n"
                     "[[cycle.segment]]\nmove_to = [0.0, 0.0, 0.4]\nduration = 1.0\n")
    with pytest.raises(ValueError) as refused:
        read_cycle(cycle, dt=1e-3)
    message = str(refused.value)
    assert message.startswith(f"{cycle}: segment 3 (move_to = [0.6, 0.0, 0.42]): ")
    assert 1.5 < refused.value.time < 2.5  # within the third segment, on the cycle's clock
    assert main(["size", "--cycle", str(cycle), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "segment 3 (move_to = [0.6, 0.0, 0.42])" in err[0]
    assert not (tmp_path / "out").exists()


def test_a_failed_ratio_check_prints_no_unit():
    from pupu3.sizing.figures import Check
    from pupu3.sizing.selection import failure

    assert failure(Check("inertia ratio", "inertia_ratio", 47.68, 10.0, "1")) == "inertia ratio 47.68 > 10"
    assert failure(Check("RMS torque", "rms_torque", 0.03, 0.02, "N.m")) == "RMS torque 0.03 > 0.02 N.m"
