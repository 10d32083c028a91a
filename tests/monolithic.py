"""The robot and its three drives written as one hybrid ODE (stick-slip friction of the lead
screw, as the Modelica Standard Library's LossyGear: stuck, forward and backward), solved with
scipy's Radau and its event location: the reference the co-simulation is checked against.

Written from the models' equations, not from the co-simulation's stepping code. Per leg j the
state is the motor's current i, speed w, angle and the two thermal nodes, and a mode d_j:
0 (STUCK: w = 0, w_dot = 0) or +-1 (MOVING in that direction). With c = lead / (2 pi N),
lambda = lambda0 + c angle, and the robot's nut forces F = M(lambda) lambda_ddot + h:

    L di/dt  = u - R(T_w) i - k w
    J w_dot  = k i - b w - T_c d - g F                        (moving legs)
    g        = c / (eta eta_gear)        if F d > 0           (the motor drives the load)
             = c eta_low eta_gear        otherwise            (the load drives the motor)
    lambda_ddot = c w_dot  (0 for the stuck legs)

the moving legs' w_dot solved together (F depends on every acceleration), g by a fixed point.
A stuck leg stays stuck while k i lies in its holding band [min(F fwd, F bwd) - T_c,
max(F fwd, F bwd) + T_c] (F with the stuck legs not accelerating); it leaves at the upper edge
with d = +1, at the lower with d = -1. A moving leg whose speed reaches zero sticks when k i is
inside its band at that instant, and otherwise goes on in the opposite direction. Each mode
change is a terminal event of solve_ivp; the integration restarts there, within the same PID
interval. The same discrete PID as the co-simulation's runs at the sample instants on the ODE's
own state; between them the voltage is held.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.integrate import solve_ivp

from motor_models.control_design import PidController, design_pid
from motor_models.drive import Drive
from motor_models.motor import REFERENCE_TEMPERATURE
from motor_models.thermal import thermal_matrix
from pupu3_model import LEGS, InverseDynamicsModel
from pupu3_model.mechanics import ActuatorSpaceModel

SPEED_OFFSET = 1e-9
"""[rad/s] a moving leg's zero-speed event fires when its speed has reversed by this much: a leg
that has just left rest (w = 0 exactly) is not caught again by its own event at the restart."""
EDGE_TOLERANCE = 1e-9
"""A stuck leg whose k i lies this close (relative) to a band edge at a restart leaves: the
event of another leg at the same instant has hidden its own."""
MAX_RESTARTS = 200
"""Mode changes allowed in one PID interval (a guard against a Zeno loop)."""
_FIXED_POINT_ITERATIONS = 10


class HybridDrives:
    """n drives (one motor, screw, gear each, all alike) on a load given by ``mech(lam, lam_dot)
    -> (M (n, n) [kg], h (n,) [N])``: the hybrid ODE, its events and its mode changes."""

    def __init__(self, motor, screw, gear, n, mech, lam0):
        self.n = n
        self.mech = mech
        self.lam0 = np.asarray(lam0, dtype=float)
        self.c = screw.lead / (2 * math.pi * gear.ratio)
        self.fwd = self.c / (screw.efficiency * gear.efficiency)
        self.bwd = self.c * screw.lowering_efficiency * gear.efficiency
        self.J = motor.rotor_inertia + gear.inertia + screw.inertia / gear.ratio**2
        self.k, self.L, self.b = motor.torque_constant, motor.inductance, motor.viscous_friction
        self.Tc = motor.coulomb_friction
        self.motor = motor
        self.thermal = thermal_matrix(motor)
        self._cache_key = None
        self._cache = None
        self.restarts = 0  # total mode changes (all intervals)

    # ------------------------------------------------------------------ the mechanics at one state
    def resistance(self, winding):
        m = self.motor
        return m.resistance * (1.0 + m.copper_temperature_coefficient
                               * (m.ambient_temperature + winding - REFERENCE_TEMPERATURE))

    def mechanics(self, y, d):
        """(w_dot (n,), F (n,), g (n,), M) at state ``y`` in modes ``d``: the moving legs'
        accelerations solved together, the stuck legs' zero; F the nut forces of that motion."""
        key = (y.tobytes(), d.tobytes())
        if key == self._cache_key:
            return self._cache
        n, c = self.n, self.c
        current, speed, angle = y[0:n], y[n:2 * n], y[2 * n:3 * n]
        moving = d != 0
        speed = np.where(moving, speed, 0.0)
        mass, bias = self.mech(self.lam0 + c * angle, c * speed)
        wdot = np.zeros(n)
        force = bias.copy()
        g = np.where(bias * d > 0, self.fwd, self.bwd)
        idx = np.flatnonzero(moving)
        if idx.size:
            torque = self.k * current - self.b * speed - self.Tc * d
            sub = mass[np.ix_(idx, idx)]
            for _ in range(_FIXED_POINT_ITERATIONS):  # g depends on the sign of F, F on the accelerations
                gi = g[idx]
                a = self.J * np.eye(idx.size) + gi[:, None] * c * sub
                wdot[idx] = np.linalg.solve(a, torque[idx] - gi * bias[idx])
                force = c * (mass @ wdot) + bias
                g_new = np.where(force * d > 0, self.fwd, self.bwd)
                if np.array_equal(g_new[idx], gi):
                    break
                g = g_new
        self._cache_key, self._cache = key, (wdot, force, g, mass)
        return self._cache

    def band(self, force):
        """The holding band [lo, hi] of motor torque k i [N m] of nuts at rest under ``force``."""
        a, b = force * self.fwd, force * self.bwd
        return np.minimum(a, b) - self.Tc, np.maximum(a, b) + self.Tc

    def rhs(self, _t, y, u, d):
        n = self.n
        current, speed, winding, housing = y[0:n], y[n:2 * n], y[3 * n:4 * n], y[4 * n:5 * n]
        speed = np.where(d != 0, speed, 0.0)
        wdot = self.mechanics(y, d)[0]
        resistance = self.resistance(winding)
        ta, tb, tc, td, c_w = self.thermal
        di = (u - resistance * current - self.k * speed) / self.L
        loss = resistance * current**2
        return np.concatenate([di, wdot, speed, ta * winding + tb * housing + loss / c_w, tc * winding + td * housing])

    def jacobian(self, y, d):
        """The linear part's Jacobian in these modes, M frozen (Radau's Newton iterations only)."""
        n = self.n
        _, _, g, mass = self.mechanics(y, d)
        winding = y[3 * n:4 * n]
        current = y[0:n]
        resistance = self.resistance(winding)
        ta, tb, tc, td, c_w = self.thermal
        jac = np.zeros((5 * n, 5 * n))
        eye = np.eye(n)
        moving = d != 0
        idx = np.flatnonzero(moving)
        jac[0:n, 0:n] = -np.diag(resistance) / self.L
        jac[0:n, n:2 * n] = -self.k * np.diag(moving.astype(float)) / self.L
        if idx.size:
            coupled = np.linalg.inv(self.J * np.eye(idx.size) + g[idx][:, None] * self.c * mass[np.ix_(idx, idx)])
            rows = n + idx
            jac[np.ix_(rows, idx)] = self.k * coupled
            jac[np.ix_(rows, n + idx)] = -self.b * coupled
            jac[2 * n + idx, n + idx] = 1.0
        jac[3 * n:4 * n, 0:n] = np.diag(2.0 * resistance * current) / c_w
        jac[3 * n:4 * n, 3 * n:4 * n], jac[3 * n:4 * n, 4 * n:5 * n] = ta * eye, tb * eye
        jac[4 * n:5 * n, 3 * n:4 * n], jac[4 * n:5 * n, 4 * n:5 * n] = tc * eye, td * eye
        return jac

    # ------------------------------------------------------------------ modes
    def resolve(self, y, d, leaving=None, stopped=()):
        """Consistent modes at state ``y`` (a restart): legs in ``leaving`` ({leg: direction},
        from a band-edge event) move; legs in ``stopped`` (their zero-speed event) and moving legs
        whose speed has reversed (a simultaneous event left unreported) are set to rest; then
        every stuck leg whose k i lies outside its band (or on its edge, to a relative
        EDGE_TOLERANCE: an edge event of another leg at the same instant) leaves in that edge's
        direction. Returns (y, d)."""
        n = self.n
        y, d = y.copy(), d.copy()
        leaving = leaving or {}
        for j in range(n):
            if j in leaving:
                d[j] = leaving[j]
                y[n + j] = 0.0
            elif j in stopped or (d[j] != 0 and d[j] * y[n + j] < -0.5 * SPEED_OFFSET):
                d[j] = 0
            if d[j] == 0:
                y[n + j] = 0.0
        for _ in range(3 * n + 1):
            force = self.mechanics(y, d)[1]
            lo, hi = self.band(force)
            tol = EDGE_TOLERANCE * np.maximum(np.maximum(np.abs(lo), np.abs(hi)), self.Tc)
            torque = self.k * y[0:n]
            changed = False
            for j in range(n):
                if d[j] == 0:
                    if torque[j] >= hi[j] - tol[j]:
                        d[j], changed = 1, True
                    elif torque[j] <= lo[j] + tol[j]:
                        d[j], changed = -1, True
            if not changed:
                break
        return y, d

    def events(self, d):
        """Terminal events in modes ``d``, with (leg, kind) for each."""
        n = self.n
        funcs, tags = [], []
        for j in range(n):
            if d[j] != 0:
                def zero_speed(_t, y, *_args, j=j, dj=float(d[j])):
                    return dj * y[n + j] + SPEED_OFFSET
                zero_speed.terminal, zero_speed.direction = True, -1
                funcs.append(zero_speed)
                tags.append((j, "zero"))
            else:
                def upper(_t, y, *_args, j=j):
                    force = self.mechanics(y, d)[1]
                    return self.band(force)[1][j] - self.k * y[j]
                def lower(_t, y, *_args, j=j):
                    force = self.mechanics(y, d)[1]
                    return self.k * y[j] - self.band(force)[0][j]
                upper.terminal, upper.direction = True, -1
                lower.terminal, lower.direction = True, -1
                funcs += [upper, lower]
                tags += [(j, +1), (j, -1)]
        return funcs, tags

    def advance(self, t0, t1, y, d, u, rtol, atol):
        """Integrate over [t0, t1] with voltage ``u`` held, restarting at every mode change.
        Returns (y, d) at t1."""
        t = t0
        y, d = self.resolve(y, d)
        for _ in range(MAX_RESTARTS):
            funcs, tags = self.events(d)
            sol = solve_ivp(self.rhs, (t, t1), y, method="Radau", rtol=rtol, atol=atol, args=(u, d),
                            jac=self.jacobian(y, d), events=funcs or None)
            if sol.status < 0:
                raise RuntimeError(f"Radau failed at t = {t:.9g} s: {sol.message}")
            t, y = sol.t[-1], sol.y[:, -1].copy()
            if sol.status == 0:
                return y, d
            self.restarts += 1
            fired = [tags[e] for e, times in enumerate(sol.t_events) if len(times)]
            leaving = {j: kind for j, kind in fired if kind in (1, -1)}
            stopped = {j for j, kind in fired if kind == "zero"}
            y, d = self.resolve(y, d, leaving, stopped)
            if t >= t1:
                return y, d
        raise RuntimeError(f"more than {MAX_RESTARTS} mode changes in [{t0:.9g}, {t1:.9g}] s (a Zeno loop?)")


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
    pose = [tuple(motion.position[0])]

    def mech(lam, lam_dot):
        state = mechanics.state(lam, lam_dot, guess=pose[0], check=False)
        return np.array(state.mass_matrix), np.array(state.bias)

    drives = HybridDrives(motor, screw, gear, 3, mech, lam0)
    c = drives.c
    y = np.zeros(15)
    d = np.zeros(3)  # at rest, all stuck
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
        y, d = drives.advance(t, t + dt, y, d, u, rtol, atol)
    monolithic.last_stats = {"mode_changes": drives.restarts}
    return np.array(positions), np.array(currents)


def single_drive(motor, screw, gear, force: float, voltage: float, t_end: float, samples: int = 201,
                 rtol: float = 1e-10, atol: float = 1e-12, current0: float = 0.0):
    """One drive from rest (current ``current0`` [A]) under a constant nut force ``force`` [N]
    (no robot, no load mass) and a constant voltage ``voltage`` [V]: (times, current [A], speed
    [rad/s], nut travel [m], modes)."""
    drives = HybridDrives(motor, screw, gear, 1, lambda lam, lam_dot: (np.zeros((1, 1)), np.array([float(force)])),
                          [0.0])
    times = np.linspace(0.0, t_end, samples)
    y, d = np.zeros(5), np.zeros(1)
    y[0] = current0
    out = [(y.copy(), d.copy())]
    for t0, t1 in itertools.pairwise(times):
        y, d = drives.advance(t0, t1, y, d, np.array([float(voltage)]), rtol, atol)
        out.append((y.copy(), d.copy()))
    ys = np.array([o[0] for o in out])
    return times, ys[:, 0], ys[:, 1], drives.c * ys[:, 2], np.array([o[1][0] for o in out])
