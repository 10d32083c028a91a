"""The virtual-work recursion against Newton-Euler, power balance and symmetry."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import move_at, random_parameters, random_reachable_move, relative_error

from pupu3_model import (
    FORCE_FAMILIES,
    OUTPUT_COLUMNS,
    InverseDynamicsModel,
    example,
    inverse_dynamics,
    kinematics,
    mechanical_energy,
    newton_euler,
)


def _max_channel_difference(params, trajectory) -> float:
    recursion = inverse_dynamics(params, trajectory)
    reactions = newton_euler(params, trajectory)
    return max(float(np.max(np.abs(getattr(recursion, f) - getattr(reactions, f)))) for f in FORCE_FAMILIES)


@pytest.mark.parametrize("name", ["vertical", "horizontal"])
def test_newton_euler_agrees_on_paper_examples(paper, name):
    assert _max_channel_difference(paper, example(name, paper)) < 1e-9


@pytest.mark.parametrize("seed", range(24))
def test_newton_euler_agrees_on_random_moves_and_robots(seed):
    rng = np.random.default_rng(1000 + seed)
    params = random_parameters(rng)
    move = random_reachable_move(rng, params, dt=0.02)
    assert _max_channel_difference(params, move) < 1e-9


def test_inertia_tensors_matter(paper):
    """The check above would be blind to tensors if they never entered: they must."""
    rng = np.random.default_rng(7)
    tensor = ((0.01, 0, 0), (0, 0.02, 0), (0, 0, 0.015))
    heavy = paper.replace(J2=tensor, J4=tensor)
    move = random_reachable_move(rng, paper, dt=0.05)
    light, loaded = inverse_dynamics(paper, move), inverse_dynamics(heavy, move)
    assert np.max(np.abs(loaded.f10 - light.f10)) > 1e-3
    assert _max_channel_difference(heavy, move) < 1e-9


def test_default_rod_tensor_is_the_slender_rod(paper):
    """The shortcut for the slender rod equals the general tensor formula."""
    general = paper.replace(J3=tuple(map(tuple, paper.inertia("J3") * (1.0 + 1e-12))))
    move = example("horizontal", paper, dt=0.05)
    a, b = inverse_dynamics(paper, move), inverse_dynamics(general, move)
    assert np.max(np.abs(a.f10 - b.f10)) < 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_power_balance(seed):
    """sum f10 lambda_dot = d/dt (kinetic + potential), the energy from body velocities only."""
    rng = np.random.default_rng(2000 + seed)
    params = random_parameters(rng)
    move = random_reachable_move(rng, params, dt=0.01)
    start, end = move.position[0], move.position[-1]
    duration, kind = move.duration, move.name.split()[0]
    times = move.time[1:-1]
    h = 1e-4

    def energy(at):
        kinetic, potential = mechanical_energy(params, kinematics(params, move_at(at, start, end, duration, kind)))
        return kinetic + potential

    # five-point central difference of the energy: error O(h^4)
    rate = (-energy(times + 2 * h) + 8 * energy(times + h) - 8 * energy(times - h) + energy(times - 2 * h)) / (12 * h)
    result = inverse_dynamics(params, move)
    power = np.sum(result.f10 * result.lambda_dot, axis=1)[1:-1]
    if kind == "trapezoidal":  # the acceleration jumps: keep away from the corners
        corner = np.minimum.reduce([np.abs(times - c * duration) for c in (0.25, 0.75)])
        keep = corner > 3 * h
        power, rate = power[keep], rate[keep]
    assert relative_error(power, rate) < 1e-6


def test_vertical_example_legs_are_equal(paper):
    result = inverse_dynamics(paper, example("vertical", paper, dt=0.005))
    for family in ("lambda_", "lambda_dot", "lambda_ddot", *FORCE_FAMILIES):
        values = getattr(result, family)
        scale = np.max(np.abs(values)) + 1e-300
        assert np.max(np.abs(values - values[:, :1])) <= 1e-12 * scale, family


def test_horizontal_example_legs_differ(paper):
    """The symmetry above is a property of the motion, not of the code."""
    result = inverse_dynamics(paper, example("horizontal", paper))
    assert np.max(np.abs(result.f10[:, 0] - result.f10[:, 2])) > 1.0


def test_static_pose_supports_the_weight(paper):
    """At rest the actuators' vertical push balances the weight minus what the rails carry.

    Checked through virtual work on its own terms: a small vertical platform displacement
    dz changes the potential energy by -(total mass) g dz plus the legs' share, which is what
    sum f10 dlambda must equal.
    """
    from pupu3_model import Trajectory

    pose = np.array([[0.02, -0.01, 0.3]])
    at_rest = Trajectory(np.zeros(1), pose, np.zeros((1, 3)), np.zeros((1, 3)))
    forces = inverse_dynamics(paper, at_rest).f10[0]
    dz = 1e-6
    still = np.zeros((1, 3))
    shifted = [Trajectory(np.zeros(1), pose + np.array([0.0, 0.0, s]), still, still) for s in (-dz, dz)]
    lam = [kinematics(paper, t).lambda_[0] for t in shifted]
    potential = [mechanical_energy(paper, kinematics(paper, t))[1][0] for t in shifted]
    assert np.dot(forces, lam[1] - lam[0]) == pytest.approx(potential[1] - potential[0], rel=1e-7)


def test_single_sample_path_equals_vectorized(paper):
    heavy = paper.replace(J2=((0.01, 0.001, 0), (0.001, 0.02, 0.002), (0, 0.002, 0.015)),
                          J3=((0.02, 0.003, 0.001), (0.003, 0.01, 0), (0.001, 0, 0.025)))
    for params in (paper, heavy):
        move = example("horizontal", params, dt=0.1)
        batch = inverse_dynamics(params, move)
        model = InverseDynamicsModel(params)
        for k in range(len(move)):
            sample = model.evaluate(move.position[k], move.velocity[k], move.acceleration[k], move.time[k])
            for name in OUTPUT_COLUMNS:
                assert getattr(sample, name) == pytest.approx(getattr(batch, name)[k], abs=1e-12), name


def test_small_batches_use_the_same_results(paper):
    move = example("vertical", paper, dt=0.5)  # 7 samples: the float path
    assert len(move) <= 8
    from pupu3_model.dynamics import _solve_chunk

    small = inverse_dynamics(paper, move)
    big = _solve_chunk(paper, move.position, move.velocity, move.acceleration, move.time, 1e6, 0)
    for family in ("lambda_", "f10", "f54"):
        np.testing.assert_allclose(getattr(small, family), big[family], rtol=0, atol=1e-12)


def test_joint_reactions_are_complete(paper):
    """Newton-Euler's full reactions: revolute joints carry no moment along their axis."""
    reactions = newton_euler(paper, example("horizontal", paper, dt=0.1))
    along = np.einsum("nljk,nljk->nlj", reactions.moment[:, :, 1:], reactions.axes[:, :, 1:])
    assert np.max(np.abs(along)) < 1e-9
    assert np.max(np.linalg.norm(reactions.force[:, :, 1:], axis=-1)) > 1.0
    np.testing.assert_allclose(reactions.f10_B, reactions.axial(1)[:, 1])


def test_payload_scales_static_forces_linearly(paper):
    """Forces are affine in the platform mass (the dynamics are linear in the masses)."""
    move = example("horizontal", paper, dt=0.1)
    f = [inverse_dynamics(paper.replace(mp=m), move).f10 for m in (2.0, 4.0, 6.0)]
    np.testing.assert_allclose(f[2] - f[1], f[1] - f[0], rtol=1e-10, atol=1e-10)
