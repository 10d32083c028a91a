"""Actuator space: forward kinematics and f10 = M lambda_ddot + h, checked independently."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_parameters, random_reachable_move

from pupu3_model import RobotParameters, WorkspaceError, example, inverse_dynamics, kinematics, mechanical_energy
from pupu3_model.mechanics import ActuatorSpaceModel, actuator_dynamics


def _robot_and_motion(seed):
    rng = np.random.default_rng(5000 + seed)
    params = random_parameters(rng)
    return params, random_reachable_move(rng, params, dt=0.05)


@pytest.mark.parametrize("seed", range(6))
def test_forward_kinematics_inverts_the_inverse_geometry(seed):
    params, move = _robot_and_motion(seed)
    forces = inverse_dynamics(params, move)
    model = ActuatorSpaceModel(params)
    for k in range(0, len(move), 7):
        position, velocity, acceleration = model.platform_motion(forces.lambda_[k], forces.lambda_dot[k],
                                                                 forces.lambda_ddot[k])
        np.testing.assert_allclose(position, move.position[k], rtol=0, atol=1e-11)
        np.testing.assert_allclose(velocity, move.velocity[k], rtol=0, atol=1e-10)
        np.testing.assert_allclose(acceleration, move.acceleration[k], rtol=0, atol=1e-8)
    batch = actuator_dynamics(params, move.time, forces.lambda_, forces.lambda_dot, forces.lambda_ddot)
    np.testing.assert_allclose(batch.trajectory.position, move.position, rtol=0, atol=1e-11)
    np.testing.assert_allclose(batch.trajectory.acceleration, move.acceleration, rtol=0, atol=1e-8)


@pytest.mark.parametrize("seed", range(6))
def test_actuator_space_dynamics_equal_the_inverse_dynamics(seed):
    """M lambda_ddot + h reproduces the recursion's f10 on random robots and motions, in both the
    vectorized and the single-sample path."""
    params, move = _robot_and_motion(seed)
    forces = inverse_dynamics(params, move)
    batch = actuator_dynamics(params, move.time, forces.lambda_, forces.lambda_dot, forces.lambda_ddot)
    np.testing.assert_allclose(batch.f10, forces.f10, rtol=0, atol=1e-9)
    model = ActuatorSpaceModel(params)
    for k in range(0, len(move), 9):
        state = model.state(forces.lambda_[k], forces.lambda_dot[k], forces.lambda_ddot[k])
        np.testing.assert_allclose(state.f10, forces.f10[k], rtol=0, atol=1e-9)
        np.testing.assert_allclose(state.mass_matrix, batch.mass_matrix[k], rtol=0, atol=1e-9)
        np.testing.assert_allclose(state.bias, batch.bias[k], rtol=0, atol=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_the_mass_matrix_is_the_kinetic_energy(seed):
    """M is symmetric positive definite and 1/2 lambda_dot^T M lambda_dot is the kinetic energy of
    the 13 bodies, computed from their own velocities and inertia tensors."""
    params, move = _robot_and_motion(seed)
    forces = inverse_dynamics(params, move)
    batch = actuator_dynamics(params, move.time, forces.lambda_, forces.lambda_dot, forces.lambda_ddot)
    mass = batch.mass_matrix
    scale = np.max(np.abs(mass))
    np.testing.assert_allclose(mass, np.swapaxes(mass, 1, 2), rtol=0, atol=1e-10 * scale)
    assert np.all(np.linalg.eigvalsh(0.5 * (mass + np.swapaxes(mass, 1, 2))) > 0)
    kinetic, _ = mechanical_energy(params, kinematics(params, move))
    from_mass = 0.5 * np.einsum("ni,nij,nj->n", forces.lambda_dot, mass, forces.lambda_dot)
    np.testing.assert_allclose(from_mass, kinetic, rtol=1e-9, atol=1e-12 * np.max(kinetic))


def test_the_bias_is_gravity_plus_a_term_quadratic_in_the_speeds(paper):
    """h(lambda, s lambda_dot) - h(lambda, 0) = s^2 (h(lambda, lambda_dot) - h(lambda, 0))."""
    forces = inverse_dynamics(paper, example("horizontal", paper, dt=0.25))
    model = ActuatorSpaceModel(paper)
    for k in (2, 5, 8):
        lam, lam_dot = forces.lambda_[k], forces.lambda_dot[k]
        rest = np.array(model.state(lam, np.zeros(3)).bias)
        moving = np.array(model.state(lam, lam_dot).bias) - rest
        faster = np.array(model.state(lam, 3.0 * lam_dot).bias) - rest
        assert np.max(np.abs(moving)) > 1e-6  # the motion has velocity terms to compare
        np.testing.assert_allclose(faster, 9.0 * moving, rtol=1e-8, atol=1e-12)


def test_nut_positions_no_pose_can_take_are_refused(paper):
    model = ActuatorSpaceModel(paper)
    with pytest.raises(WorkspaceError, match="no platform pose"):
        model.forward_kinematics((0.35, -0.3, 0.1), time=1.5)
    with pytest.raises(WorkspaceError, match=r"t = 0\.01 s"):
        actuator_dynamics(paper, [0.0, 0.01], [[0.0, 0.0, 0.0], [0.35, -0.3, 0.1]], np.zeros((2, 3)),
                          np.zeros((2, 3)))


def test_a_singular_pose_is_named_at_the_callers_time(paper):
    from test_errors import _boundary_pose

    from pupu3_model import SingularityError

    lam = inverse_dynamics(paper, _still(_boundary_pose(paper)), max_condition=np.inf).lambda_[0]
    with pytest.raises(SingularityError, match=r"t = 0\.5 s \(sample 1\)"):
        actuator_dynamics(paper, [0.0, 0.5], [[0.0, 0.0, 0.0], lam], np.zeros((2, 3)), np.zeros((2, 3)))


def _still(position):
    from pupu3_model import Trajectory

    return Trajectory([0.0], [position], [[0.0] * 3], [[0.0] * 3])


def test_the_coupled_forces_make_the_robot_and_the_drives_agree():
    """``coupled_nut_forces``: with each drive answering a = free + per_newton r, the robot's
    forces at those accelerations, less each drive's carried share, are the forces it solved
    for; and a drive that cannot be pushed (per_newton 0) gets the robot's force at its free
    acceleration. On the robot's own M and h at a random reachable pose and speed."""
    from pupu3_model.mechanics import carried_masses, coupled_nut_forces

    rng = np.random.default_rng(5)
    params = RobotParameters()
    model = ActuatorSpaceModel(params)
    motion = inverse_dynamics(params, random_reachable_move(rng, params, 0.05))
    for k in (3, len(motion.lambda_) // 2):
        state = model.state(motion.lambda_[k], motion.lambda_dot[k])
        mass, bias = np.array(state.mass_matrix), np.array(state.bias)
        carried = np.array(carried_masses(state.mass_matrix))
        assert np.all((0.0 <= carried) & (carried <= np.diag(mass)))
        free, per_newton = rng.normal(0.0, 2.0, 3), -rng.uniform(0.01, 1.0, 3)
        forces = np.array(coupled_nut_forces(mass.ravel(), state.bias, carried, free, per_newton))
        accelerations = free + per_newton * forces
        np.testing.assert_allclose(mass @ accelerations + bias - carried * accelerations, forces, rtol=0, atol=1e-9)
        stiff = coupled_nut_forces(mass.ravel(), state.bias, carried, free, (0.0, 0.0, 0.0))
        np.testing.assert_allclose(stiff, mass @ free + bias - carried * free, rtol=0, atol=1e-9)
