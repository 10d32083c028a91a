"""The drive model against its analytic limits, python-control, and its own energy account."""

from __future__ import annotations

import math

import numpy as np
import pytest

from motor_models import Drive, Gear, load_motor, load_screw, motor_ids, screw_ids
from motor_models.control_design import DesignError, PidController, design_pid, feedforward_voltage
from pupu3_model import ParameterError


@pytest.fixture
def motor():
    return load_motor("RE25-118743-12V", copper_temperature_coefficient=0.0)


@pytest.fixture
def screw():
    return load_screw("R12-05")


def test_no_load_speed_is_analytic(motor, screw):
    drive = Drive(motor, screw)
    for _ in range(3000):
        drive.step(motor.supply_voltage, 0.0, 1e-3)
    expected = (motor.supply_voltage - motor.resistance * motor.no_load_current) / motor.torque_constant
    assert drive.speed == pytest.approx(expected, rel=1e-9)
    assert drive.current == pytest.approx(motor.no_load_current, rel=1e-6)
    # and it is the data sheet's 4860 rpm, to the sheet's rounding
    assert drive.speed * 30 / math.pi == pytest.approx(4860, rel=0.005)


def test_stall_current_is_u_over_r(motor, screw):
    locked = Drive(motor.replace(rotor_inertia=10.0), screw)  # the heaviest rotor taken: it hardly turns in 5 ms
    for _ in range(50):
        locked.step(motor.supply_voltage, 0.0, 1e-4)
    assert locked.current == pytest.approx(motor.supply_voltage / motor.resistance, rel=1e-6)
    assert motor.torque_constant * locked.current == pytest.approx(0.129, rel=0.02)  # sheet: 129 mNm


@pytest.mark.parametrize("h", [1e-4, 1e-3, 1e-2])
def test_voltage_step_matches_control_forced_response(screw, h):
    """Ideal friction and efficiencies: the drive is linear, and its step is exact for any h."""
    import control

    motor = load_motor("RE30-48V", coulomb_friction=0.0, copper_temperature_coefficient=0.0)
    ideal = screw.replace(efficiency=1.0, back_efficiency=1.0)
    drive = Drive(motor, ideal, Gear(ratio=2.0, efficiency=1.0, inertia=2e-6), lambda0=0.0)
    force = 15.0
    times = np.arange(0, round(0.05 / h) + 1) * h
    response = control.forced_response(drive.linear_model(), times, np.vstack([np.full_like(times, 24.0),
                                                                            np.full_like(times, force)]))
    lam, current, speed = response.outputs
    simulated = [(drive.position, drive.current, drive.speed)]
    for _ in times[1:]:
        drive.step(24.0, force, h)
        simulated.append((drive.position, drive.current, drive.speed))
    simulated = np.array(simulated)
    for column, expected in enumerate((lam, current, speed)):
        scale = np.max(np.abs(expected))
        assert np.max(np.abs(simulated[:, column] - expected)) <= 1e-6 * scale


def test_energy_account_closes_on_a_rough_drive(screw):
    """Friction, efficiencies, back-driving, heating: electrical in = losses + work + stored."""
    motor = load_motor("RE40-48V")
    drive = Drive(motor, screw, Gear(ratio=1.5, efficiency=0.95, inertia=1e-6), lambda0=0.1)
    rng = np.random.default_rng(3)
    for k in range(4000):
        u = 30.0 * math.sin(2 * math.pi * k / 800) + rng.normal(0, 2)
        drive.step(u, 60.0 * math.cos(2 * math.pi * k / 1300), 1e-3)
    e = drive.energy
    assert e.screw > 0 and e.copper > 0 and e.friction > 0 and e.mechanical != 0
    assert abs(drive.energy_balance()) <= 1e-9 * e.electrical


def test_self_locking_screw_holds_a_ball_screw_back_drives(motor):
    ball, trapezoidal = load_screw("R12-05"), load_screw("Tr12x3")
    assert not ball.self_locking and trapezoidal.self_locking
    for screw, moves in ((ball, True), (trapezoidal, False)):
        drive = Drive(motor, screw, lambda0=0.2)
        for _ in range(200):
            drive.step(0.0, 80.0, 1e-3)  # no voltage, a load pushing the nut back
        assert (drive.position < 0.2 - 1e-4) == moves, screw.name
    held = Drive(motor, trapezoidal, lambda0=0.2)
    held.step(0.0, 80.0, 1e-3)
    assert held.current == 0.0 and held.speed == 0.0


def test_thermal_model_reaches_its_steady_state(screw):
    """A constant load torque fixes the current; the winding settles at T_a + P (R_th1 + R_th2)."""
    motor = load_motor("RE25-118743-12V")
    drive = Drive(motor, screw)
    for _ in range(6000):
        drive.step(6.0, 20.0, 5.0)  # 30000 s: many housing time constants
    power = drive.current**2 * motor.resistance_at(drive.temperature_winding)
    expected = motor.ambient_temperature + power * (motor.r_th_winding_housing + motor.r_th_housing_ambient)
    assert drive.temperature_winding == pytest.approx(expected, rel=1e-6)
    assert drive.temperature_winding > motor.ambient_temperature + 5.0


def test_catalog_loads_and_agrees_with_the_sheets():
    assert set(motor_ids()) >= {"RE25-118743-12V", "RE30-48V", "RE35-30V", "RE40-148867-24V", "RE40-48V"}
    assert set(screw_ids()) >= {"R12-05", "R12-10", "R16-05", "R16-10", "R20-05", "R25-10", "Tr12x3"}
    sheets = {"RE25-118743-12V": (4860, 0.129), "RE30-48V": (8490, 1.050), "RE40-148867-24V": (7580, 2.420),
              "RE40-48V": (7590, 2.560)}
    for motor_id, (rpm, stall) in sheets.items():
        motor = load_motor(motor_id)
        assert motor.no_load_speed * 30 / math.pi == pytest.approx(rpm, rel=0.01), motor_id
        assert motor.stall_torque == pytest.approx(stall, rel=0.02), motor_id
    for screw_id in screw_ids():
        screw = load_screw(screw_id)
        assert screw.permissible_speed > 0 and screw.permissible_axial_load > 0
    # steel shaft inertia per metre, from the sheet: d 12 mm 1.59e-5, 16 mm 5.02e-5, 20 mm 1.23e-4 kg m2
    for screw_id, per_metre in (("R12-05", 1.59e-5), ("R16-05", 5.02e-5), ("R20-05", 1.23e-4)):
        screw = load_screw(screw_id)
        assert screw.inertia / screw.length == pytest.approx(per_metre, rel=0.01)
    long = load_screw("R12-05", length=0.8)
    assert long.critical_speed == pytest.approx(load_screw("R12-05").critical_speed / 4, rel=1e-12)
    assert long.buckling_load == pytest.approx(load_screw("R12-05").buckling_load / 4, rel=1e-12)


def test_catalog_errors():
    with pytest.raises(ParameterError, match="unknown motor 'RE99'"):
        load_motor("RE99")
    with pytest.raises(ParameterError, match="resistance"):
        load_motor("RE30-48V", resistance=-1.0)
    with pytest.raises(ParameterError, match="back_efficiency"):
        load_screw("R12-05", back_efficiency=1.5)


@pytest.mark.parametrize("motor_id", ["RE30-48V", "RE40-48V", "RE40-148867-24V"])
@pytest.mark.parametrize("period", [1e-3, 5e-4])
def test_designed_loop_meets_crossover_and_phase_margin(screw, motor_id, period):
    design = design_pid(Drive(load_motor(motor_id), screw), 20.0, 55.0, period)
    assert design.margins.crossover_hz == pytest.approx(20.0, rel=0.02)
    assert design.margins.phase_margin_deg == pytest.approx(55.0, abs=1.5)
    assert design.margins.gain_margin > 2.0
    # the sampled closed loop is stable
    import control

    closed = control.feedback(design.loop, 1)
    assert np.all(np.abs(control.poles(closed)) < 1.0)


def test_fast_margins_equal_the_frequency_response_methods():
    """sampled_margins refines python-control's polynomial crossovers on the loop's frequency
    response: on loops pupu3 designs (two motors on a ball and a trapezoidal screw, a carried mass
    from 0 to 12 kg, two periods) its margins equal the frequency-response method's, an
    independent computation, to that method's interpolation accuracy (1e-4), and |L| = 1 holds at
    the crossover it reports."""
    import warnings

    import control

    from motor_models.control_design import position_plant, sampled_margins

    compared = 0
    for motor_id in ("RE25-118743-12V", "DCX32L-GB-KL-48V"):
        for screw_id in ("R12-05", "Tr12x3"):
            drive = Drive(load_motor(motor_id), load_screw(screw_id))
            for period in (1e-3, 2e-3):
                design = design_pid(drive, None, 60.0, period, load_mass=3.9)
                for mass in (0.0, 3.9, 12.0):
                    plant = position_plant(drive, mass)
                    fast = sampled_margins(design.discrete, plant, period)
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", UserWarning)
                        gm, pm, _, w_pc, w_gc, _ = control.stability_margins(
                            design.discrete * control.sample_system(plant, period, method="zoh"), method="frd")
                    assert fast.phase_margin_deg == pytest.approx(pm, rel=1e-4, abs=1e-3)
                    assert fast.crossover_hz == pytest.approx(w_gc / (2 * math.pi), rel=1e-4)
                    assert fast.gain_margin == pytest.approx(gm, rel=1e-4)
                    assert fast.phase_crossover_hz == pytest.approx(w_pc / (2 * math.pi), rel=1e-4)
                    loop = design.discrete * control.sample_system(plant, period, method="zoh")
                    at = complex(loop(np.exp(2j * math.pi * fast.crossover_hz * period)))
                    assert abs(at) == pytest.approx(1.0, abs=1e-4)
                    compared += 1
    assert compared == 24


def test_unreachable_design_is_refused_and_auto_lowers(screw):
    drive = Drive(load_motor("RE25-118743-12V"), load_screw("R16-10"))
    with pytest.raises(DesignError, match="lower the crossover"):
        design_pid(drive, 25.0, 60.0, 1e-3)
    auto = design_pid(drive, None, 60.0, 1e-3)
    assert auto.crossover < 2 * math.pi * 25.0
    assert auto.margins.phase_margin_deg == pytest.approx(60.0, abs=1.5)


def test_pid_saturates_with_anti_windup(screw):
    motor = load_motor("RE30-48V")
    design = design_pid(Drive(motor, screw), 20.0, 60.0, 1e-3)
    pid = PidController(design, motor.supply_voltage)
    for _ in range(100):
        u = pid.update(1.0, 0.0)  # an impossible 1 m error
    assert u == motor.supply_voltage and pid.saturated
    wound = pid.integral
    for _ in range(100):
        pid.update(1.0, 0.0)
    assert pid.integral == wound  # held, not wound up
    limited = PidController(design, motor.supply_voltage, current_limit=1.0, resistance=motor.resistance,
                            torque_constant=motor.torque_constant)
    assert limited.update(1.0, 0.0, speed=100.0) == pytest.approx(motor.torque_constant * 100 + motor.resistance)


def test_feedforward_is_the_drive_inverse(screw):
    """Steady motion: the feedforward voltage keeps the drive at the reference speed."""
    motor = load_motor("RE30-48V", copper_temperature_coefficient=0.0)
    drive = Drive(motor, screw)
    speed = 0.05  # m/s
    u = feedforward_voltage(drive, 30.0, speed, 0.0)
    for _ in range(2000):
        drive.step(u, 30.0, 1e-3)
    assert drive.travel_per_radian * drive.speed == pytest.approx(speed, rel=1e-3)


def test_a_carried_mass_is_the_reflected_inertia_and_keeps_the_energy_account(screw):
    """With an ideal screw a nut mass m integrated by the drive is the rotor inertia J + m c^2;
    with a real one the energy account still closes, the mass's kinetic energy counted as work."""
    mass = 3.0
    ideal = screw.replace(efficiency=1.0, back_efficiency=1.0)
    motor = load_motor("RE30-48V")
    carrying = Drive(motor, ideal, lambda0=0.02)
    c = carrying.travel_per_radian
    heavier = Drive(motor.replace(rotor_inertia=motor.rotor_inertia + mass * c * c), ideal, lambda0=0.02)
    for k in range(1500):
        u = 20.0 * math.sin(2 * math.pi * k / 500)
        carrying.step(u, 15.0, 1e-3, load_mass=mass)
        heavier.step(u, 15.0, 1e-3)
        assert carrying.position == pytest.approx(heavier.position, abs=1e-12)
        assert carrying.current == pytest.approx(heavier.current, abs=1e-9)
    rough = Drive(motor, screw, lambda0=0.02)
    for k in range(1500):
        rough.step(25.0 * math.sin(2 * math.pi * k / 400), 15.0, 1e-3, load_mass=mass)
    flows = rough.energy
    assert abs(rough.energy_balance()) <= 1e-9 * (abs(flows.electrical) + flows.copper + abs(flows.mechanical))
    assert rough.force == pytest.approx(15.0 + mass * rough.nut_acceleration)


def test_the_loop_is_designed_on_the_mass_the_nut_carries(screw):
    """A loop designed on the rotor alone loses crossover and phase once the nut carries the
    robot's mass; designed with that mass it meets its targets on it. Checked with python-control
    on the plant written out here: k / (s ((L s + R)(J' s + b) + k^2)) times c, J' = J + m c^2."""
    import control

    from motor_models.control_design import loop_margins

    motor, mass, period = load_motor("RE30-48V"), 23.8, 1e-3  # about M_jj at the central pose
    drive = Drive(motor, screw)
    c = drive.travel_per_radian
    s = control.tf("s")
    inertia = drive.inertia + mass * c * c
    plant = c * motor.torque_constant / (s * ((motor.inductance * s + motor.resistance) * (inertia * s
                                                                                           + motor.viscous_friction)
                                              + motor.torque_constant**2))

    def margins(design):
        import warnings

        loop = design.discrete * control.sample_system(plant, period, method="zoh")
        with warnings.catch_warnings():  # python-control's notice that it uses the frequency response
            warnings.simplefilter("ignore", UserWarning)
            _, pm, _, _, w_gc, _ = control.stability_margins(loop)
        return w_gc / (2 * math.pi), pm

    alone = design_pid(drive, 16.0, 60.0, period)
    crossover, phase = margins(alone)
    assert crossover < 15.0 and phase < 58.0  # the heavier plant: lower crossover, less phase
    carrying = design_pid(drive, 16.0, 60.0, period, load_mass=mass)
    crossover, phase = margins(carrying)
    assert crossover == pytest.approx(16.0, rel=0.02) and phase == pytest.approx(60.0, abs=1.5)
    assert loop_margins(carrying, drive, mass).phase_margin_deg == pytest.approx(phase, abs=1e-6)


@pytest.mark.parametrize("h", [1e-4, 1e-3, 2e-3, 1e-2])
def test_a_start_from_rest_is_exact_at_any_step(h):
    """A self-locking Tr12x3 at 60 N under the constant voltage that holds 0.5 rad/s: the nut
    stays put while the current rises to the holding band's upper edge, which it reaches at
    t_e = (L / R) ln(i_ss / (i_ss - T_high / k)), then moves with the friction and the forward
    efficiency: a linear ODE, solved here by solve_ivp (Radau) from t_e. The drive's step locates
    the breakaway and solves the moving mode exactly: the same speed at every step size, without
    turning back (held speed-dependent torques once made it swing between -9 and 32 rad/s)."""
    from scipy.integrate import solve_ivp

    motor = load_motor("RE30-48V", copper_temperature_coefficient=0.0)
    screw = load_screw("Tr12x3")
    force, target = 60.0, 0.5
    drive = Drive(motor, screw)
    c = drive.travel_per_radian
    forward = c / screw.efficiency
    k, resistance, inductance = motor.torque_constant, motor.resistance, motor.inductance
    moving_torque = force * forward + motor.coulomb_friction  # lifting: the motor drives the load
    u = resistance * (moving_torque + motor.viscous_friction * target) / k + k * target
    settled = u / resistance
    breakaway = inductance / resistance * math.log(settled / (settled - moving_torque / k))

    def rhs(_t, y):
        i, w = y
        return [(u - resistance * i - k * w) / inductance,
                (k * i - motor.viscous_friction * w - moving_torque) / drive.inertia]

    exact = solve_ivp(rhs, (breakaway, 0.3), [moving_torque / k, 0.0], method="Radau", rtol=1e-11, atol=1e-13,
                      dense_output=True)
    speeds, currents = [], []
    for _ in range(round(0.3 / h)):
        drive.step(u, force, h)
        speeds.append(drive.speed)
        currents.append(drive.current)
    times = h * np.arange(1, len(speeds) + 1)
    moving = times > breakaway
    held_current = settled * (1.0 - np.exp(-times[~moving] * resistance / inductance))
    np.testing.assert_allclose(np.array(currents)[~moving], held_current, rtol=1e-9, atol=0)
    assert np.all(np.array(speeds)[~moving] == 0.0)
    np.testing.assert_allclose(np.array(speeds)[moving], exact.sol(times[moving])[1], rtol=0, atol=1e-6 * target)
    assert np.all(np.array(speeds)[moving] > 0.0)  # never turns back
    assert speeds[-1] == pytest.approx(target, rel=1e-6)


def test_lowering_on_a_self_locking_screw_costs_its_friction_torque():
    """A Tr12x3 lowering 60 N at constant speed: the motor must drive the nut down with
    F (d2/2) tan(rho' - lambda) plus its own friction, from the thread's geometry (pitch
    diameter 10.5 mm, lead angle atan(P / (pi d2)), friction angle from the forward efficiency)."""
    motor = load_motor("RE30-48V", copper_temperature_coefficient=0.0)
    screw = load_screw("Tr12x3")
    drive = Drive(motor, screw, lambda0=0.1)
    force, nut_speed = 60.0, -0.012  # m/s: lowering at 25 rad/s, clear of the power-flow blend
    u = feedforward_voltage(drive, force, nut_speed, 0.0)
    for _ in range(3000):
        drive.step(u, force, 1e-3)
    d2 = 0.012 - 0.003 / 2
    lead_angle = math.atan(0.003 / (math.pi * d2))
    friction_angle = math.atan(math.tan(lead_angle) / screw.efficiency) - lead_angle
    lowering = force * d2 / 2 * math.tan(friction_angle - lead_angle)
    assert drive.travel_per_radian * drive.speed == pytest.approx(nut_speed, rel=1e-3)
    torque = motor.torque_constant * drive.current
    assert torque == pytest.approx(-(lowering + motor.coulomb_friction), rel=1e-3)
    assert lowering > 0.02  # a real cost: about 0.021 N m, where a back-driving model gave none


def test_a_step_a_rounding_longer_gives_the_same_motion():
    """Hosts step by differences of their time points, (k + 1) ms - k ms: 1 ms to rounding. Near
    zero speed, where the drive cuts a step into sub-steps, such a step must take as many as 1 ms
    does, or the motion would depend on how the host computes its step."""
    motor, screw = load_motor("RE30-48V"), load_screw("Tr12x3")
    exact, rounded = Drive(motor, screw), Drive(motor, screw)
    longest = 0.0
    for k in range(400):
        u, f_load = 3.0 * math.sin(0.05 * k), 60.0  # the speed crosses zero again and again
        exact.step(u, f_load, 1e-3)
        rounded.step(u, f_load, (k + 1) * 1_000_000 / 1e9 - k * 1_000_000 / 1e9)
        longest = max(longest, abs(exact.speed - rounded.speed))
    assert longest < 1e-9 * max(1.0, abs(exact.speed))


def test_the_interface_jacobian_is_the_next_step_and_its_derivatives():
    """``coupling_prediction`` gives the next step's mean nut acceleration exactly, and
    derivatives by u and f_load that central differences of the step itself confirm: to 1e-6
    while the nut moves through the step in one mode (the mode is linear), 0 while the screw
    holds it (a small change keeps it held); the steps that change mode are not differentiable
    and are only checked for the exact acceleration."""
    import copy

    drive = Drive(load_motor("RE30-48V"), load_screw("R12-05"))
    inputs = [(0.6, 15.0)] * 3 + [(5.0, 20.0)] * 300 + [(0.5, 20.0)] * 20
    checked = {"held": 0, "moving": 0}
    for k, (u, f_load) in enumerate(inputs):
        drive.step(u, f_load, 1e-3, 2.0)
        if k not in (0, 2, 150, 302, 310, 322):
            continue
        for h in (5e-4, 1e-3, 2e-3):
            def after(volts, newtons, h=h):
                stepped = copy.deepcopy(drive)
                stepped.step(volts, newtons, h, 2.0)
                return stepped

            next_acc, per_volt, per_newton, _ = drive.coupling_prediction(u, f_load, 2.0, h)
            plain = after(u, f_load)
            assert next_acc == plain.nut_acceleration
            ends = [after(u + du, f_load + df) for du, df in ((1e-3, 0), (-1e-3, 0), (0, 1e-2), (0, -1e-2))]
            held = drive.speed == 0.0 and all(e.speed == 0.0 for e in [plain, *ends])
            one_mode = drive.speed * plain.speed > 0.0 and all(drive.speed * e.speed > 0.0 for e in ends)
            d_volt = (ends[0].nut_acceleration - ends[1].nut_acceleration) / 2e-3
            d_newton = (ends[2].nut_acceleration - ends[3].nut_acceleration) / 2e-2
            if held:
                assert per_volt == per_newton == d_volt == d_newton == 0.0
                checked["held"] += 1
            elif one_mode:
                assert per_volt == pytest.approx(d_volt, rel=1e-6)
                assert per_newton == pytest.approx(d_newton, rel=1e-6)
                assert per_newton < 0.0 < per_volt
                checked["moving"] += 1
    assert checked["held"] >= 3 and checked["moving"] >= 6  # both regimes were seen
