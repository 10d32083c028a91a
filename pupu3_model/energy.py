"""Mechanical energy of the robot, from the motion of its bodies.

Used to check the dynamics (the actuators' power equals the rate of change of kinetic plus
potential energy, the joints being frictionless) and to account for energy in sizing.
"""

from __future__ import annotations

import numpy as np

from .kinematics import Kinematics, body_inertia
from .parameters import RobotParameters


def mechanical_energy(params: RobotParameters, kin: Kinematics) -> tuple[np.ndarray, np.ndarray]:
    """Kinetic and potential energy of all 13 moving bodies, each (N,) [J].

    Kinetic: ``1/2 m |v_C|^2 + 1/2 omega . I omega`` per body. Potential: ``-m g z_C`` (z0 points
    down, so going up raises it), zero at the base plane.
    """
    masses = np.array([params.m1, params.m2, params.m3, params.m4])
    speed_sq = np.sum(kin.com_velocity**2, axis=-1)  # (N, 3, 4)
    kinetic = 0.5 * np.einsum("nlb,b->n", speed_sq, masses)
    kinetic += 0.5 * params.mp * np.sum(kin.trajectory.velocity**2, axis=-1)
    for body, tensor in body_inertia(params, kin).items():
        spin = kin.angular_velocity[:, :, body - 1]
        kinetic += 0.5 * np.einsum("nli,nlij,nlj->n", spin, tensor, spin)
    heights = kin.com_position[..., 2]  # (N, 3, 4), along z0 (down)
    potential = -params.g * (np.einsum("nlb,b->n", heights, masses) + params.mp * kin.trajectory.position[:, 2])
    return kinetic, potential
