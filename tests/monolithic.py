"""The robot and its three drives written as one ODE, solved with scipy's Radau: the reference
the coupled co-simulation is checked against (tests/test_monolithic.py).

Written from the models' equations, not from the co-simulation's code: per leg the motor's
current i, speed w, angle and the two thermal nodes; the nut force F = M(lambda) lambda_ddot + h
of the whole robot, with lambda_ddot = c w_dot, so that the three mechanical equations

    J w_dot_j = k i_j - b w_j - T_c tanh(w_j / w_s) - l_j F_j,     F = M c w_dot + h

are solved together for w_dot at every evaluation (l_j the screw's torque per newton: forward
or back-driving efficiency, blended by the power flow's sign, found by a fixed point). The same
discrete PID (designed, as the co-simulation's, on the drive carrying the robot's mean diagonal
mass at the start pose) runs at the same instants on the ODE's own state; between them the
voltage is held.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from motor_models.control_design import PidController, design_pid
from motor_models.drive import COULOMB_SPEED, POWER_FLOW_SPEED, Drive
from motor_models.motor import REFERENCE_TEMPERATURE
from motor_models.thermal import thermal_matrix
from pupu3_model import LEGS, InverseDynamicsModel
from pupu3_model.mechanics import ActuatorSpaceModel


def monolithic(params, motion, motor, screw, gear, dt: float, rtol: float = 1e-10, atol: float = 1e-12):
    """Nut positions [m] and currents [A], (N, 3), at the motion's sample times (spaced ``dt``)."""
    mechanics = ActuatorSpaceModel(params)
    reference = InverseDynamicsModel(params)
    model = Drive(motor, screw, gear)  # only for the controller: design and feedforward, as any controller
    samples = motion.samples()
    lam0 = np.array(reference.evaluate_tuple(samples[0, :3], samples[0, 3:6], samples[0, 6:9])[:3])
    start_mass = np.diag(np.array(mechanics.state(lam0, (0.0, 0.0, 0.0)).mass_matrix))
    design = design_pid(model, None, 60.0, dt, load_mass=float(np.mean(start_mass)))  # the same controller
    pids = [PidController(design, motor.supply_voltage) for _ in LEGS]
    c = screw.lead / (2 * math.pi * gear.ratio)
    forward = c / (screw.efficiency * gear.efficiency)
    backward = c * screw.back_efficiency * gear.efficiency
    inertia = motor.rotor_inertia + gear.inertia + screw.inertia / gear.ratio**2
    k, inductance, b = motor.torque_constant, motor.inductance, motor.viscous_friction
    ta, tb, tc, td, c_w = thermal_matrix(motor)
    pose = [tuple(motion.position[0])]

    def rhs(_t, y, u):
        current, speed, angle, winding, housing = y.reshape(5, 3)
        lam, lam_dot = lam0 + c * angle, c * speed
        state = mechanics.state(lam, lam_dot, guess=pose[0], check=False)
        mass, bias = np.array(state.mass_matrix), np.array(state.bias)
        drive_torque = k * current - b * speed - motor.coulomb_friction * np.tanh(speed / COULOMB_SPEED)
        accel = np.zeros(3)
        for _ in range(4):  # the power flow's sign depends on the force, the force on the acceleration
            force = mass @ (c * accel) + bias
            weight = np.where(speed == 0.0, 1.0, 0.5 * (1.0 + np.tanh(np.sign(force) * speed / POWER_FLOW_SPEED)))
            per_newton = weight * forward + (1.0 - weight) * backward
            accel = np.linalg.solve(np.diag(np.full(3, inertia)) + per_newton[:, None] * mass * c,
                                    drive_torque - per_newton * bias)
        resistance = motor.resistance * (1.0 + motor.copper_temperature_coefficient
                                         * (motor.ambient_temperature + winding - REFERENCE_TEMPERATURE))
        di = (u - resistance * current - k * speed) / inductance
        loss = resistance * current**2
        return np.concatenate([di, accel, speed, ta * winding + tb * housing + loss / c_w, tc * winding + td * housing])

    def jacobian(y):
        """The linear part's Jacobian, M frozen: Radau needs it only for its Newton iterations,
        so an approximation changes the cost, not the solution (its error control decides)."""
        current, speed, angle, winding, _ = y.reshape(5, 3)
        state = mechanics.state(lam0 + c * angle, c * speed, guess=pose[0], check=False)
        blend = 0.5 * (forward + backward)
        coupled = np.linalg.inv(np.diag(np.full(3, inertia)) + blend * np.array(state.mass_matrix) * c)
        resistance = motor.resistance * (1.0 + motor.copper_temperature_coefficient
                                         * (motor.ambient_temperature + winding - REFERENCE_TEMPERATURE))
        jac = np.zeros((15, 15))
        eye = np.eye(3)
        jac[0:3, 0:3], jac[0:3, 3:6] = -np.diag(resistance) / inductance, -k * eye / inductance
        jac[3:6, 0:3] = k * coupled
        coulomb_slope = motor.coulomb_friction / COULOMB_SPEED / np.cosh(speed / COULOMB_SPEED) ** 2
        jac[3:6, 3:6] = -coupled * (b + coulomb_slope)[None, :]
        jac[6:9, 3:6] = eye
        jac[9:12, 0:3] = np.diag(2.0 * resistance * current) / c_w
        jac[9:12, 9:12], jac[9:12, 12:15], jac[12:15, 9:12], jac[12:15, 12:15] = ta * eye, tb * eye, tc * eye, td * eye
        return jac

    y = np.zeros(15)
    positions, currents = [], []
    for step, t in enumerate(motion.time):
        current, speed, angle = y[0:3], y[3:6], y[6:9]
        lam = lam0 + c * angle
        positions.append(lam)
        currents.append(current.copy())
        if step + 1 == len(motion.time):
            break
        pose[0] = mechanics.forward_kinematics(lam, pose[0])
        ref = reference.evaluate_tuple(samples[step, :3], samples[step, 3:6], samples[step, 6:9])
        u = np.array([pids[j].update(ref[j], lam[j], model.voltage_demand(ref[9 + j], ref[3 + j], ref[6 + j]),
                                     speed[j]) for j in range(3)])
        solution = solve_ivp(rhs, (t, t + dt), y, method="Radau", rtol=rtol, atol=atol, args=(u,), jac=jacobian(y))
        y = solution.y[:, -1]
    return np.array(positions), np.array(currents)
