"""Gearheads, amplifiers and the supply bus: the makers' formulas and the checks they feed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from motor_models import Amplifier, Gearhead, load_catalog
from motor_models.components import bus_voltage_after, largest_braking_energy, longest_stretch_above
from pupu3.sizing import Candidate, Thresholds, screen_all
from pupu3_model import ParameterError, builtin_cycle, inverse_dynamics

CATALOG = load_catalog(None)


def test_longest_stretch_above_a_current():
    t = np.arange(11.0)  # samples held over 1 s intervals
    current = np.array([0, 6, 6, 0, -7, -7, -7, 2, 6, 0, 0])
    assert longest_stretch_above(t, current, 5.0) == 3.0  # samples 4-6, negative current counts too
    assert longest_stretch_above(t, current, 10.0) == 0.0


def test_braking_energy_is_the_largest_single_stretch_and_the_capacitor_takes_it():
    t = np.linspace(0.0, 4.0, 4001)
    power = np.where(t < 1, -10.0, np.where(t < 2, 5.0, np.where(t < 3.5, -4.0, 0.0)))
    # stretches: 10 W for 1 s, 4 W for 1.5 s: the first is the larger; the trapezoid smears each edge
    assert largest_braking_energy(t, power) == pytest.approx(10.0, abs=0.02)
    # a capacitor's energy C V^2 / 2 grows by exactly what it takes
    v = bus_voltage_after(10.0, 48.0, 2e-3)
    assert 0.5 * 2e-3 * (v**2 - 48.0**2) == pytest.approx(10.0, rel=1e-12)


def test_published_amplifier_and_gearhead_figures():
    """maxon's supply rule on a 48 V bus: EPOS4 50/5 gives at most 0.9 x 48 - 1 = 42.2 V, ESCON 50/5
    0.98 x 48 - 1 = 46.04 V; the GP 32 C 23:1 is 576/25 with 8000 rpm input and 120 N axial."""
    assert CATALOG.amplifier("EPOS4-50-5").max_output_voltage(48.0) == pytest.approx(42.2)
    assert CATALOG.amplifier("ESCON-50-5").max_output_voltage(48.0) == pytest.approx(46.04)
    assert CATALOG.amplifier("ESCON-Module-50-5").peak_duration == 20.0
    head = CATALOG.gearhead("GP32C-166936")
    assert head.ratio == pytest.approx(23.04) and head.max_axial_load == 120.0
    assert head.max_input_speed * 30 / math.pi == pytest.approx(8000.0)
    assert head.gear.inertia == pytest.approx(0.8e-7)
    for motor_id in ("DCX22L-GB-KL-48V", "DCX32L-GB-KL-24V"):  # nominal torque derived as k (I_N - I0)
        motor = CATALOG.motor(motor_id)
        assert motor.nominal_torque == pytest.approx(motor.torque_constant * (motor.nominal_current
                                                                              - motor.no_load_current), rel=1e-3)
    assert len(CATALOG.gearhead_ids()) == 23 and len(CATALOG.amplifier_ids()) == 3


def test_component_mistakes_are_named():
    with pytest.raises(ParameterError, match="peak_current must be at least continuous_current, got 4 and 5 A"):
        Amplifier("a", 8, 56, 5, 4, 10, 0.9)
    with pytest.raises(ParameterError, match="supply_max must exceed supply_min"):
        Amplifier("a", 56, 8, 5, 15, 10, 0.9)
    with pytest.raises(ParameterError, match="max_intermittent_torque must be at least max_continuous_torque"):
        Gearhead("g", 4.0, 0.8, 1e-7, 1.0, 0.5)
    with pytest.raises(ParameterError, match="ratio must be a finite number, got nan"):
        Gearhead("g", math.nan, 0.8, 1e-7, 1.0, 2.0)


def test_a_gearhead_scales_speed_not_the_screw_torque_and_its_limits_judge(paper):
    """Through a gearhead of ratio N the motor turns N times faster while the screw shaft sees the
    same torque (the load's): the gearhead's output torque figures do not depend on N. Its output
    bearing carries the nut force unless the screw has a thrust bearing."""
    forces = inverse_dynamics(paper, builtin_cycle("vertical-cycle", paper, dt=2e-3).trajectory)
    motor, screw = CATALOG.motor("RE30-48V"), CATALOG.screw("R12-10")
    low = Gearhead("low", 3.0, 0.9, 1e-7, 1.0, 1.5, max_input_speed=2000.0, max_axial_load=1.0)
    high = Gearhead("high", 6.0, 0.9, 1e-7, 1.0, 1.5, max_input_speed=2000.0, max_axial_load=1.0)
    amplifier = CATALOG.amplifier("EPOS4-50-5")
    a, b = screen_all([Candidate(motor, screw, gearhead=low, amplifier=amplifier),
                       Candidate(motor, screw, gearhead=high, amplifier=amplifier)], paper, forces)
    assert b.worst.peak_speed == pytest.approx(2.0 * a.worst.peak_speed, rel=1e-9)
    assert b.worst.peak_screw_torque == pytest.approx(a.worst.peak_screw_torque, rel=1e-9)
    # the drive blends its two efficiencies over a band of motor speed, which N widens at the screw
    assert b.worst.rms_screw_torque == pytest.approx(a.worst.rms_screw_torque, rel=1e-3)
    bearing = next(c for c in a.checks if c.check == "gearhead output bearing axial load")
    assert not bearing.passed and bearing.value == pytest.approx(a.worst.peak_axial_force)
    supported = screen_all([Candidate(motor, screw, gearhead=low, amplifier=amplifier)], paper, forces,
                           Thresholds(thrust_bearing=True))[0]
    assert all(c.check != "gearhead output bearing axial load" for c in supported.checks)
    pwm = next(c for c in a.checks if c.check == "amplifier output voltage (PWM duty)")
    # maxon's supply rule, 0.9 x 48 V - 1 V = 42.2 V, with its 5 % reserve; screening's tolerance is no limit
    assert pwm.limit_maker == pytest.approx(42.2) and pwm.limit == pytest.approx(42.2 / 1.05)
    assert pwm.margin == pytest.approx(1.0 - pwm.value / (42.2 / 1.05))


def test_the_bus_when_braking(paper):
    """Lowering the platform returns energy: on a 1 mF bus it would lift the bus far above 56 V, so a
    brake resistor is sized (V_max^2 / P_peak; on a 48 V bus the amplifier's 56 V lies below the
    assumed supply's 57.6 V threshold), or, without one, the bus check fails; a bus big enough
    takes it: C >= 2 E / (V_max^2 - V_rest^2), V_rest the supply's highest output, 48 V + 1 %."""
    forces = inverse_dynamics(paper, builtin_cycle("vertical-cycle", paper, dt=2e-3).trajectory)
    candidate = Candidate(CATALOG.motor("RE30-48V"), CATALOG.screw("R12-05"),
                          amplifier=CATALOG.amplifier("ESCON-50-5"))
    fitted = screen_all([candidate], paper, forces)[0]
    bus = fitted.bus
    assert bus.energy_braking > 1.0 and bus.voltage_bus_peak > 56.0 and bus.voltage_bus_limit == 56.0
    assert bus.brake_resistor == pytest.approx(56.0**2 / bus.power_regenerative_bus)
    assert all(c.check != "bus voltage when braking" for c in fitted.checks)
    bare = screen_all([candidate], paper, forces, Thresholds(brake_resistor_fitted=False))[0]
    assert not next(c for c in bare.checks if c.check == "bus voltage when braking").passed
    enough = 1.01 * 2.0 * bus.energy_braking / (56.0**2 - 48.48**2)
    big = screen_all([candidate], paper, forces, Thresholds(brake_resistor_fitted=False, bus_capacitance=enough))[0]
    assert big.bus.voltage_bus_peak < 56.0 and big.bus.brake_resistor is None
    assert next(c for c in big.checks if c.check == "bus voltage when braking").passed
    # the bus's largest braking stretch is no more than the three legs' regenerated energy together
    assert bus.energy_braking <= sum(leg.energy_regenerated for leg in fitted.legs.values()) + 1e-9


def test_a_sliding_nut_pressure_and_pv_and_their_limits(paper):
    """p = F / (pi d2 H1 z) with z = nut length / pitch engaged turns, PV = p v_sliding; checked
    only where the nut's maker gives the limit, else reported as figures."""
    forces = inverse_dynamics(paper, builtin_cycle("vertical-cycle", paper, dt=2e-3).trajectory)
    motor = CATALOG.motor("RE30-48V")
    plain = CATALOG.screw("Tr12x3")
    assert plain.thread_depth == 0.0015 and plain.nut_bearing_area is None  # no nut length: no pressure
    unknown = screen_all([Candidate(motor, plain)], paper, forces)[0]
    assert unknown.worst.peak_nut_pressure is None and unknown.worst.peak_sliding_speed > 0
    nut = CATALOG.screw("Tr12x3", nut_length=0.024, max_pv=1e5, max_nut_pressure=1e9, max_sliding_speed=10.0)
    area = math.pi * 0.5 * (0.012 + 0.0085) * 0.0015 * (0.024 / 0.003)  # 8 engaged turns
    assert nut.nut_bearing_area == pytest.approx(area)
    sized = screen_all([Candidate(motor, nut)], paper, forces)[0]
    assert sized.worst.peak_nut_pressure == pytest.approx(sized.worst.peak_axial_force / area)
    assert sized.worst.peak_pv <= sized.worst.peak_nut_pressure * sized.worst.peak_sliding_speed
    checks = {c.check: c for c in sized.checks}
    assert checks["nut pressure"].passed and checks["nut sliding speed"].passed and not checks["nut PV"].passed
    assert all(name not in {c.check for c in unknown.checks} for name in ("nut pressure", "nut PV"))
    with pytest.raises(ParameterError, match=r"nut_length must lie in \[1e-4, 10\] m, got -1"):
        CATALOG.screw("Tr12x3", nut_length=-1.0)
