"""What a co-simulation says besides its figures: a stalled nut, a leg near a singularity, the
platform above the base plane; one line each on stderr and an entry each in summary.json, with
the run's files written and exit status 0."""

from __future__ import annotations

import json

import numpy as np
import pytest

from motor_models import Drive, load_motor, load_screw
from pupu3.cli import main
from pupu3.cosim import DEFAULT_MOTOR, DEFAULT_SCREW, CosimConfig, run_cosimulation
from pupu3.cosim.summary import CONDITION_WARNING, STALL_DURATION, run_warnings
from pupu3.cosim.voltages import read_voltages
from pupu3_model import LEGS, RobotParameters, Trajectory, example, inverse_dynamics

HEAVY = RobotParameters(mp=80.0)  # 170 N on each nut at rest: more than the default motor's nominal current holds


def _holding_voltage() -> float:
    """A voltage inside the ball screw's holding band for the heavy platform at rest, and above
    the motor's nominal current: the screw holds, the motor stands still and heats (a stall)."""
    motor, screw = load_motor(DEFAULT_MOTOR), load_screw(DEFAULT_SCREW)
    force = float(inverse_dynamics(HEAVY, example("vertical", HEAVY, dt=1e-3)).f10[0, 0])
    low, high = Drive(motor, screw).holding_band(force)
    current = 0.5 * (low + high) / motor.torque_constant
    assert current > motor.nominal_current * 1.2  # the premise: holding this load is a stall
    return current * motor.resistance


def test_a_nut_held_above_nominal_current_is_reported_as_a_stall(tmp_path):
    u = _holding_voltage()
    (tmp_path / "u.csv").write_text(f"t,u_A,u_B,u_C\n0,{u},{u},{u}\n3,{u},{u},{u}\n")
    motion = example("vertical", HEAVY, dt=1e-3)
    short = Trajectory(motion.time[:301], motion.position[:301], motion.velocity[:301], motion.acceleration[:301])
    result = run_cosimulation(HEAVY, short, CosimConfig(voltages=read_voltages(tmp_path / "u.csv")),
                              backend="python", progress=False)
    stalls = [w for w in result.summary.warnings if w.warning == "stall"]
    assert [w.leg for w in stalls] == list(LEGS)
    for w in stalls:
        speed = result.columns[f"speed_{w.leg}"]
        assert np.all(speed == 0.0)  # the screw holds the nut throughout (#20's stuck mode)
        assert w.duration_warning >= STALL_DURATION and w.time_warning < 0.01
        assert f"leg {w.leg}'s nut stalled" in w.message


def test_the_cli_says_each_warning_on_stderr_and_writes_it_to_the_summary(tmp_path, capsys, monkeypatch):
    u = _holding_voltage()
    (tmp_path / "u.csv").write_text(f"t,u_A,u_B,u_C\n0,{u},{u},{u}\n3,{u},{u},{u}\n")
    (tmp_path / "heavy.toml").write_text("mp = 80.0\n")
    monkeypatch.chdir(tmp_path)
    status = main(["cosim", "--example", "vertical", "--params", "heavy.toml", "--voltages", "u.csv",
                   "--backend", "python", "--out", "run"])
    assert status in (0, None)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("pupu3: warning: leg ") and "stalled" in line for line in err)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert [w["warning"] for w in summary["warnings"]] == ["stall"] * 3
    assert [f"pupu3: warning: {w['message']}" for w in summary["warnings"]] == err
    assert (tmp_path / "run" / "timeseries.csv").exists()


def _columns(n: int = 200, z=0.4, **given) -> dict:
    t = np.arange(n) * 1e-3
    columns = {"t": t, "z": np.full(n, z) if np.isscalar(z) else z}
    for leg in LEGS:
        columns |= {f"speed_{leg}": np.full(n, 100.0), f"current_{leg}": np.zeros(n), f"u_{leg}": np.zeros(n),
                    f"lambda_{leg}": np.zeros(n), f"f10_{leg}": np.full(n, 20.0)}
    return columns | given


def test_near_singularity_and_above_base_are_found_where_they_start():
    motor = load_motor(DEFAULT_MOTOR)
    z = np.full(200, 0.4)
    z[120:150] = -0.01  # the platform above the base plane for 30 ms
    condition = np.full((200, 3), 8.0)
    condition[50:80, 1] = np.linspace(CONDITION_WARNING * 0.99, CONDITION_WARNING * 3, 30)
    found = run_warnings(_columns(z=z), motor, None, condition)
    assert [(w.warning, w.leg) for w in found] == [("near_singularity", "B"), ("above_base", None)]
    singular, above = found
    assert singular.time_warning == pytest.approx(0.051) and "up to 300" in singular.message
    assert above.time_warning == pytest.approx(0.120) and above.duration_warning == pytest.approx(0.030)
    assert run_warnings(_columns(), motor, None, np.full((200, 3), CONDITION_WARNING)) == ()  # at the level: quiet


@pytest.mark.parametrize("pushing", ["above nominal current", "at the current limit"])
def test_a_stall_needs_both_standing_still_and_pushing_for_long_enough(pushing):
    motor = load_motor(DEFAULT_MOTOR)
    limit = 0.5 * motor.nominal_current if pushing == "at the current limit" else None
    columns = _columns()
    columns["speed_A"][:] = 0.0
    columns["current_A"][:] = 0.4 * motor.nominal_current  # standing still on little current: a hold, not a stall
    assert run_warnings(columns, motor, limit, np.ones((200, 3))) == ()
    columns["current_A"][:] = limit if limit is not None else 1.1 * motor.nominal_current
    columns["speed_A"][:] = 100.0
    columns["speed_A"][10:10 + int(STALL_DURATION / 1e-3) - 2] = 0.0  # shorter than STALL_DURATION
    assert run_warnings(columns, motor, limit, np.ones((200, 3))) == ()
    columns["speed_A"][100:170] = 0.0
    (stall,) = run_warnings(columns, motor, limit, np.ones((200, 3)))
    assert (stall.warning, stall.leg, stall.time_warning) == ("stall", "A", pytest.approx(0.100))


def test_a_zig_zagging_nut_force_is_chatter_and_a_smooth_one_with_corners_is_not():
    """A force that turns back at every step for 60 ms warns, from where it starts; a smooth force
    with a few kinks (a trapezoidal profile's corners) and noise below the threshold does not."""
    from pupu3.cosim.summary import CHATTER_REVERSALS, CHATTER_WINDOW

    motor = load_motor(DEFAULT_MOTOR)
    t = np.arange(200) * 1e-3
    smooth = 20.0 + 5.0 * np.sin(2 * np.pi * t) + np.where(t > 0.05, 3.0, 0.0) - np.where(t > 0.15, 6.0, 0.0)
    smooth += 1e-3 * (-1.0) ** np.arange(200)  # rounding-size wiggle, far below 1 % of the force
    quiet = _columns(**{"f10_A": smooth})
    assert run_warnings(quiet, motor, None, np.full((200, 3), 8.0)) == ()
    chattering = smooth.copy()
    chattering[100:160] += 15.0 * (-1.0) ** np.arange(60)
    (found,) = run_warnings(_columns(**{"f10_A": chattering}), motor, None, np.full((200, 3), 8.0))
    assert (found.warning, found.leg) == ("chatter", "A")
    assert found.time_warning == pytest.approx(0.100, abs=2e-3) and found.duration_warning > 0.05
    # fewer turns than the threshold in any window (an isolated spike turns back once): quiet
    sparse = smooth.copy()
    sparse[100:100 + 6 * (CHATTER_REVERSALS - 3):6] += 15.0
    assert CHATTER_REVERSALS < CHATTER_WINDOW
    assert all(w.warning != "chatter" for w in run_warnings(_columns(**{"f10_A": sparse}), motor, None,
                                                             np.full((200, 3), 8.0)))


def test_a_self_locking_screw_that_the_coupled_step_does_not_settle_warns_of_chatter():
    """The lift-and-return cycle at 2 ms with RE30-268214-24V on a Tr12x3 of efficiency 0.30 under
    the EPOS4 chatters (measured 37 to 43 turns in 50 steps, forces up to 1.5 kN); with the
    catalog's 0.36 it settles and warns of nothing."""
    import dataclasses

    from motor_models import load_amplifier
    from pupu3.cosim import on_grid
    from pupu3_model import named_motion

    params = RobotParameters()
    motion = on_grid(named_motion("vertical-cycle", params, dt=2e-3).trajectory, 2e-3)
    motor, screw = load_motor("RE30-268214-24V"), load_screw("Tr12x3")
    kinds = {}
    for efficiency in (screw.efficiency, 0.30):
        config = CosimConfig(motor=motor, screw=dataclasses.replace(screw, efficiency=efficiency), dt=2e-3,
                             amplifier=load_amplifier("EPOS4-50-5"),
                             controller_drive=(motor, screw, CosimConfig().gear))
        run = run_cosimulation(params, motion, config, backend="python", progress=False)
        kinds[efficiency] = {w.warning for w in run.summary.warnings}
    assert "chatter" not in kinds[screw.efficiency] and "chatter" in kinds[0.30]
