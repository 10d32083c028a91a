"""Parameter files, trajectory files and the built-in motions."""

from __future__ import annotations

import numpy as np
import pytest

from pupu3_model import (
    ParameterError,
    RobotParameters,
    TrajectoryError,
    example,
    read_csv,
    straight_move,
)
from pupu3_model.trajectories import profile


def test_toml_keys_are_field_names(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text("l2 = 0.32\nmp = 5.0\nJ3 = [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.001]]\n")
    params = RobotParameters.from_toml(path)
    assert params.l2 == 0.32 and params.mp == 5.0
    assert params.h == RobotParameters().h  # a missing key keeps its default
    np.testing.assert_array_equal(params.inertia("J3"), np.diag([0.01, 0.01, 0.001]))


@pytest.mark.parametrize(("text", "words"), [
    ("l3 = 0.2\n", ["unknown key 'l3'", "robot.toml"]),
    ("l2 = -0.3\n", ["l2", "positive", "robot.toml"]),
    ("l2 = 'long'\n", ["l2", "number"]),
    ("l2 = = 3\n", ["not valid TOML", "robot.toml"]),
    ("J2 = [[1, 0], [0, 1]]\n", ["J2", "3 x 3"]),
])
def test_bad_toml(tmp_path, text, words):
    path = tmp_path / "robot.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        RobotParameters.from_toml(path)
    for word in words:
        assert word in str(info.value)


def test_missing_toml(tmp_path):
    with pytest.raises(ParameterError, match="does not exist"):
        RobotParameters.from_toml(tmp_path / "none.toml")


def test_parameters_are_immutable(paper):
    with pytest.raises(AttributeError):
        paper.l2 = 1.0  # type: ignore[misc]
    before = paper.mp
    assert paper.replace(mp=before + 1.0).mp == before + 1.0 and paper.mp == before


def test_default_tensors(paper):
    """Point-mass nut and crosses, slender-rod leg: m3 l2^2/12 across w, zero along it."""
    for name in ("J1", "J2", "J4", "Jp"):
        np.testing.assert_array_equal(paper.inertia(name), 0.0)
    rod = paper.inertia("J3")
    w = paper.geometry.legs[0].w_central
    assert w @ rod @ w == pytest.approx(0.0, abs=1e-18)
    across = np.cross(w, [0.0, 0.0, 1.0])
    across /= np.linalg.norm(across)
    assert across @ rod @ across == pytest.approx(paper.m3 * paper.l2**2 / 12.0, rel=1e-14)


@pytest.mark.parametrize("kind", ["cosine", "quintic", "trapezoidal"])
def test_profiles_are_rest_to_rest(kind):
    tau = np.linspace(0.0, 1.0, 20001)
    s, s_dot, s_ddot = profile(kind, tau)
    assert s[0] == 0.0 and s[-1] == pytest.approx(1.0, abs=1e-15)
    if kind != "cosine":
        assert s_dot[0] == 0.0 and s_dot[-1] == pytest.approx(0.0, abs=1e-12)
    # the derivatives are derivatives
    np.testing.assert_allclose(np.gradient(s, tau), s_dot, atol=2e-3)
    np.testing.assert_allclose(np.trapezoid(s_dot, tau), 1.0, rtol=1e-6)
    np.testing.assert_allclose(np.trapezoid(s_ddot, tau), s_dot[-1] - s_dot[0], atol=1e-3)


def test_paper_examples(paper):
    vertical, horizontal = example("vertical", paper), example("horizontal", paper)
    assert len(vertical) == 301 and vertical.time[-1] == 3.0 and vertical.time[1] == 0.01
    np.testing.assert_allclose(vertical.position[0], [0, 0, 0.4])
    np.testing.assert_allclose(vertical.position[-1], [0, 0, 0.1], atol=1e-15)
    np.testing.assert_allclose(horizontal.position[0], vertical.position[-1], atol=1e-15)
    np.testing.assert_allclose(horizontal.position[-1], [0.1, 0.1, 0.1], atol=1e-15)
    np.testing.assert_allclose(vertical.velocity[[0, -1]], 0.0, atol=1e-15)
    # eq. (4): (h - z) / z* = 1 - cos(pi t / 3)
    s = 1 - np.cos(np.pi * vertical.time / 3)
    np.testing.assert_allclose((0.4 - vertical.position[:, 2]) / 0.15, s, atol=1e-14)
    assert example("vertical", paper.replace(h=0.38)).position[0, 2] == 0.38


def test_time_grid_is_exact():
    move = example("vertical", dt=0.001)
    np.testing.assert_array_equal(move.time, np.arange(3001) * (3.0 / 3000))


def _write(path, header, rows):
    path.write_text(header + "\n" + "\n".join(",".join(f"{v!r}" for v in row) for row in rows) + "\n")


def test_csv_with_derivatives_is_taken_as_is(tmp_path):
    move = straight_move((0, 0, 0.35), (0.03, -0.02, 0.25), 1.0, dt=0.01, kind="quintic")
    path = tmp_path / "move.csv"
    rows = np.column_stack([move.time, move.position, move.velocity, move.acceleration]).tolist()
    _write(path, "t,x,y,z,vx,vy,vz,ax,ay,az", rows)
    loaded = read_csv(path)
    for field in ("time", "position", "velocity", "acceleration"):
        np.testing.assert_array_equal(getattr(loaded, field), getattr(move, field))


def test_csv_positions_only_are_differentiated_by_spline(tmp_path):
    move = straight_move((0, 0, 0.35), (0.03, -0.02, 0.25), 1.0, dt=0.005, kind="quintic")
    path = tmp_path / "move.csv"
    _write(path, "z,t,x,y", np.column_stack([move.position[:, 2], move.time, move.position[:, :2]]).tolist())
    loaded = read_csv(path)
    np.testing.assert_allclose(loaded.position, move.position)
    inner = slice(10, -10)
    assert np.max(np.abs(loaded.velocity - move.velocity)[inner]) < 1e-4 * np.max(np.abs(move.velocity))
    assert np.max(np.abs(loaded.acceleration - move.acceleration)[inner]) < 1e-2 * np.max(np.abs(move.acceleration))


@pytest.mark.parametrize(("content", "words"), [
    ("", ["empty"]),
    ("t,x,y\n0,0,0\n", ["missing column", "z"]),
    ("t,x,y,z\n0,0,0,0.4\n0.1,0,abc,0.4\n", ["line 3", "'y'", "'abc'"]),
    ("t,x,y,z\n0,0,0,0.4\n0.1,0,0\n", ["line 3", "no value", "'z'"]),
    ("t,x,y,z\n0,0,0,0.4\n0,0,0,0.4\n", ["line 3", "does not increase"]),
    ("t,x,y,z\n0,0,0,0.4\n0.1,0,nan,0.4\n", ["line 3", "not finite"]),
    ("t,x,y,z,vx,vy,vz\n0,0,0,0.4,0,0,0\n", ["all present or all absent", "ax"]),
    ("t,x,y,z\n0,0,0,0.4\n", ["at least two samples"]),
])
def test_malformed_csv(tmp_path, content, words):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(TrajectoryError) as info:
        read_csv(path)
    for word in words:
        assert word in str(info.value)


def test_missing_csv(tmp_path):
    with pytest.raises(TrajectoryError, match="does not exist"):
        read_csv(tmp_path / "none.csv")
