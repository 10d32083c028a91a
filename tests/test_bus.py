"""The supply bus when the drives brake (#22 item 6): the supply's overvoltage threshold, not the
amplifier's absolute maximum, sizes the brake resistor and the bus capacitance; the energy per
cycle drawn from the supply and net of what the drives return; each recomputed here apart from
the sizing code, from the drives' inverse model."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_hostile_input import pupu3, refused

from motor_models import Drive, load_catalog
from motor_models.components import Supply
from pupu3.sizing import Candidate, Thresholds, screen_all
from pupu3.sizing.selection import energy_per_cycle
from pupu3_model import LEGS, RobotParameters, builtin_cycle, inverse_dynamics

CATALOG = load_catalog(None)


@pytest.fixture(scope="module")
def lowering():
    """The lift-and-return cycle at 2 ms: lowering the platform returns energy."""
    params = RobotParameters()
    return params, inverse_dynamics(params, builtin_cycle("vertical-cycle", params, dt=2e-3).trajectory)


def _bus_power(candidate: Candidate, forces) -> tuple[np.ndarray, np.ndarray]:
    """The three drives' power into the bus over each sample interval [W] and the intervals [s],
    from the drive's inverse model (torque, then R T / k + k w) and the held voltage times the
    mean current, as a co-simulation's energy is counted."""
    drive = Drive(candidate.motor, candidate.screw, candidate.gear)
    total = 0.0
    for leg in range(len(LEGS)):
        torque = drive.torque_demand(forces.f10[:, leg], forces.lambda_dot[:, leg], forces.lambda_ddot[:, leg])
        voltage = drive.steady_voltage(torque, forces.lambda_dot[:, leg])
        current = torque / candidate.motor.torque_constant
        total = total + voltage[1:] * 0.5 * (current[1:] + current[:-1])
    return total, np.diff(forces.trajectory.time)


def _largest_stretch(energy: np.ndarray) -> float:
    """The largest sum of consecutive positive entries, by a plain walk."""
    best = run = 0.0
    for value in energy:
        run = run + value if value > 0.0 else 0.0
        best = max(best, run)
    return best


@pytest.mark.parametrize("supply_id", [None, "1606-XLB90E"])
def test_the_supplys_threshold_sizes_the_brake_resistor_and_the_capacitance(lowering, supply_id):
    """A 24 V RE 30 on a ball screw lowering the platform: the brake resistor is at most
    V_limit^2 / P_peak with V_limit the supply's threshold (the assumed 120 % of 24 V, or the
    Rockwell 1606-XLB90E's 35 V back-feed limit), far below the EPOS4's 56 V; the capacitance
    that would take the largest braking stretch alone is 2 E / (V_limit^2 - V_rest^2), V_rest the
    supply's highest output; energy drawn and net from the same power."""
    params, forces = lowering
    supply = None if supply_id is None else CATALOG.supply(supply_id)
    candidate = Candidate(CATALOG.motor("RE30-268214-24V"), CATALOG.screw("R12-05"),
                          amplifier=CATALOG.amplifier("EPOS4-50-5"), supply=supply)
    sizing = screen_all([candidate], params, forces, Thresholds(holding_required=False))[0]
    bus = sizing.bus
    power, steps = _bus_power(candidate, forces)
    returned = np.maximum(-power, 0.0) * steps
    threshold, rest, own = (28.8, 24.0 * 1.01, 0.0) if supply is None else (35.0, 24.0 * 1.0063, 1.6e-3)
    assert bus.voltage_bus_limit == pytest.approx(threshold) and bus.voltage_supply_max == pytest.approx(rest)
    assert bus.energy_braking == pytest.approx(_largest_stretch(returned), rel=1e-9)
    assert bus.energy_braking > 5.0  # the lowering returns several joules in one stretch
    assert bus.power_regenerative_bus == pytest.approx(np.max(-power), rel=1e-9)
    assert bus.energy_net == pytest.approx(np.sum(power * steps), rel=1e-9)
    assert bus.energy_drawn == pytest.approx(np.sum(np.maximum(power, 0.0) * steps), rel=1e-9)
    assert bus.energy_drawn - bus.energy_net == pytest.approx(np.sum(returned), rel=1e-9)
    # on its capacitance alone the bus would go far beyond the threshold: the resistor is needed
    capacitance = 1e-3 + own
    assert bus.voltage_bus_peak == pytest.approx(math.sqrt(rest**2 + 2 * bus.energy_braking / capacitance))
    assert bus.voltage_bus_peak > 2 * threshold
    assert bus.brake_resistor == pytest.approx(threshold**2 / bus.power_regenerative_bus, rel=1e-12)
    assert bus.brake_resistor < 56.0**2 / bus.power_regenerative_bus / 2.5  # the amplifier's 56 V sized it before
    assert bus.capacitance_needed == pytest.approx(2 * bus.energy_braking / (threshold**2 - rest**2), rel=1e-12)
    # the supply delivers what the drives draw where the resistor burns what they return
    assert energy_per_cycle(sizing) == bus.energy_drawn


def test_without_a_brake_resistor_the_capacitance_must_take_it(lowering):
    """--no-brake-resistor: the bus check passes on just over the needed capacitance (then the
    capacitance keeps the energy and the supply delivers the net) and fails just under it."""
    params, forces = lowering
    candidate = Candidate(CATALOG.motor("RE30-268214-24V"), CATALOG.screw("R12-05"),
                          amplifier=CATALOG.amplifier("EPOS4-50-5"))
    unheld = Thresholds(holding_required=False, brake_resistor_fitted=False)
    need = screen_all([candidate], params, forces, unheld)[0].bus.capacitance_needed
    import dataclasses

    over, under = (screen_all([candidate], params, forces, dataclasses.replace(unheld, bus_capacitance=c * need))[0]
                   for c in (1.01, 0.99))
    assert over.check("voltage_bus_peak").passed and not under.check("voltage_bus_peak").passed
    assert over.check("voltage_bus_peak").limit == pytest.approx(28.8)
    assert over.bus.brake_resistor is None and energy_per_cycle(over) == over.bus.energy_net


def test_the_supply_entries_say_what_is_published_and_what_assumed():
    """Rockwell's 1606-XLB90E (reference manual 1606-RM121A-EN-P, p. 9): factory setting 24.1 V
    +-0.2 %, output capacitance 1600 uF typ., back-feeding loads up to 35 V; pupu3's own default
    supply says its tolerance and threshold are assumptions."""
    rockwell = CATALOG.supply("1606-XLB90E")
    assert rockwell.highest_output >= 24.1 * 1.002 and rockwell.voltage * (1 - rockwell.tolerance) <= 24.1 * 0.998
    assert rockwell.overvoltage_threshold == 35.0 and rockwell.capacitance == pytest.approx(1600e-6)
    assert rockwell.assumed == () and rockwell.serves(24.0) and not rockwell.serves(48.0)
    default = Supply.default_for(48.0)
    assert set(default.assumed) == {"tolerance", "overvoltage_threshold"} and "assumed" in default.name
    assert default.overvoltage_threshold == pytest.approx(57.6)


def test_the_supply_at_every_entry_point_is_refused_clearly(tmp_path):
    """An unknown supply, one that feeds none of the motors, and a user's entry whose threshold
    lies below its output: exit status 2, one line naming what is wrong."""
    out = str(tmp_path / "out")
    refused(pupu3("size", "--supply", "NOPE", "--out", out), "unknown supply 'NOPE'", "1606-XLB90E")
    refused(pupu3("size", "--supply", "1606-XLB90E", "--motors", "RE30-48V", "--out", out),
            "--supply 1606-XLB90E (24 V) feeds none of the motors", "RE30-48V (48 V)")
    mine = tmp_path / "mine.toml"
    mine.write_text("[supplies.low]\nvoltage = 24.0\ntolerance = 0.01\novervoltage_threshold = 24.1\n"
                    "[supplies.text]\nvoltage = 24.0\ntolerance = 'one percent'\novervoltage_threshold = 30.0\n")
    line = refused(pupu3("size", "--catalog", str(mine), "--supply", "low", "--out", out), str(mine))
    assert "[supplies.low]: overvoltage_threshold must exceed voltage x (1 + tolerance)" in line
    assert "[supplies.text]: tolerance must be a finite number" in line
    assert not (tmp_path / "out").exists()
