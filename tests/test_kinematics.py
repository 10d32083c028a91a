"""Kinematics against finite differences of positions, and the inverse geometry's closure."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import move_at, random_parameters, random_reachable_move, relative_error

from pupu3_model import example, kinematics


def _kinematics_and_rates(seed: int, h: float = 1e-4):
    """A random robot on a random reachable move: its kinematics at the inner sample times, a
    function giving the 5-point finite difference of any field, and the samples to compare."""
    rng = np.random.default_rng(seed)
    params = random_parameters(rng)
    move = random_reachable_move(rng, params, dt=0.05)
    start, end, duration, kind = move.position[0], move.position[-1], move.duration, move.name.split()[0]
    times = move.time[1:-1]
    at = {k: kinematics(params, move_at(times + k * h, start, end, duration, kind)) for k in (-2, -1, 0, 1, 2)}

    def derivative(field):
        f = {k: getattr(at[k], field) for k in at}
        return (-f[2] + 8 * f[1] - 8 * f[-1] + f[-2]) / (12 * h)

    if kind == "trapezoidal":  # away from the profile's acceleration jumps
        keep = np.minimum.reduce([np.abs(times - c * duration) for c in (0.25, 0.75)]) > 3 * h
    else:
        keep = slice(None)
    return at[0], derivative, keep


@pytest.mark.parametrize("seed", range(5))
def test_rates_match_finite_differences(seed):
    now, derivative, keep = _kinematics_and_rates(3000 + seed)
    pairs = [("lambda_", "lambda_dot"), ("lambda_dot", "lambda_ddot"), ("phi21", "phi21_dot"),
             ("phi32", "phi32_dot"), ("phi21_dot", "phi21_ddot"), ("phi32_dot", "phi32_ddot"),
             ("com_position", "com_velocity"), ("com_velocity", "com_acceleration")]
    for position, rate in pairs:
        assert relative_error(getattr(now, rate)[keep], derivative(position)[keep]) < 1e-6, rate
    # angular velocities: d/dt of a body-fixed axis equals omega x axis
    dz3 = derivative("z3")
    np.testing.assert_allclose(np.cross(now.angular_velocity[:, :, 2], now.z3)[keep], dz3[keep], atol=1e-7)
    dw = derivative("w")
    np.testing.assert_allclose(np.cross(now.angular_velocity[:, :, 2], now.w)[keep], dw[keep], atol=1e-7)
    domega = derivative("angular_velocity")
    np.testing.assert_allclose(now.angular_acceleration[keep], domega[keep], atol=1e-6)


def test_geometry_closes(paper):
    """Every leg has length l2, z3 is perpendicular to z2 and w, A5 sits on the platform."""
    kin = kinematics(paper, example("horizontal", paper))
    lengths = np.linalg.norm(kin.platform_point - kin.nut_point, axis=-1)
    np.testing.assert_allclose(lengths, paper.l2, rtol=1e-13)
    assert np.max(np.abs(np.sum(kin.z3 * kin.z2, axis=-1))) < 1e-13
    assert np.max(np.abs(np.sum(kin.z3 * kin.w, axis=-1))) < 1e-13
    offsets = kin.platform_point - kin.trajectory.position[:, None, :]
    np.testing.assert_allclose(np.linalg.norm(offsets, axis=-1), paper.r, rtol=1e-13)
    np.testing.assert_allclose(offsets[..., 2], 0.0, atol=1e-15)
    # the nut moves along its rail: A1 - A0 is parallel to z1
    rails = np.stack([leg.rail_start for leg in paper.geometry.legs])
    along = kin.nut_point - rails[None]
    np.testing.assert_allclose(np.linalg.norm(np.cross(along, kin.z1), axis=-1), 0.0, atol=1e-14)


def test_central_configuration_is_zero(paper):
    """At G = (0, 0, h) the inverse geometry gives lambda = phi21 = phi32 = 0, and the nut placed
    by eq. (1)'s l1 on each rail closes the leg: |A5 - A1| = l2, checked from the vectors alone."""
    kin = kinematics(paper, example("vertical", paper, dt=1.0))
    assert np.max(np.abs(kin.lambda_[0])) < 1e-14
    assert np.max(np.abs(kin.phi21[0])) < 1e-14 and np.max(np.abs(kin.phi32[0])) < 1e-14
    centre = np.array([0.0, 0.0, paper.h])
    for leg in paper.geometry.legs:
        nut = leg.rail_start - paper.geometry.l1 * leg.z1  # A1 = A0 + (lambda - l1) z1 at lambda = 0
        assert np.linalg.norm(centre + leg.platform_offset - nut) == pytest.approx(paper.l2, rel=1e-13)
        np.testing.assert_allclose(kin.nut_point[0, "ABC".index(leg.name)], nut, atol=1e-14)


def test_vertical_lift_pushes_nuts_up_the_rails(paper):
    kin = kinematics(paper, example("vertical", paper))
    assert np.all(np.diff(kin.lambda_[:, 0]) > 0.0)  # G rises (z decreases), nuts climb
    assert kin.lambda_[-1, 0] > 0.2


@pytest.mark.parametrize("seed", range(3))
def test_crosses_turn_as_the_joint_axes_do(seed):
    """The translation conditions phi43 = phi32, phi54 = phi21, from the geometry alone.

    Cross 2 carries the axes z2 (its joint with the nut, which only translates) and z3 (its joint
    with the rod); cross 4 carries z4 = -z3 and z5 = -z2 (its joint with the platform, which only
    translates). So each cross's angular velocity w must turn those axes as they turn in space:
    w x z3 = d(z3)/dt and w x z2 = d(z2)/dt = 0, with the rates taken by finite differences of the
    axes the inverse geometry computes. The platform's joint points keep their offsets from G.
    """
    now, derivative, keep = _kinematics_and_rates(4000 + seed)
    dz3, dz2 = derivative("z3")[keep], derivative("z2")
    np.testing.assert_allclose(dz2, 0.0, atol=1e-9)
    scale = np.max(np.abs(dz3))
    assert scale > 1e-3  # the legs do turn: the check below is not vacuous
    for body in (2, 4):  # the crosses
        omega = now.angular_velocity[:, :, body - 1]
        np.testing.assert_allclose(np.cross(omega, now.z3)[keep], dz3, atol=1e-6 * scale)
        np.testing.assert_allclose(np.cross(omega, now.z2), 0.0, atol=1e-9)
    offsets = now.platform_point - now.trajectory.position[:, None, :]
    np.testing.assert_allclose(offsets, np.broadcast_to(offsets[:1], offsets.shape), atol=1e-14)
