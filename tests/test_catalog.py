"""A user's catalog: entries added or replaced by id, validated, used by cosim, size and sweep."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from motor_models import load_catalog, load_motor, load_screw, motor_ids
from pupu3_model import ParameterError

CUSTOM = """
[motors.RE30-48V-hot]
supply_voltage = 48.0
resistance = 2.45
inductance = 0.513e-3
torque_constant = 0.0538
rotor_inertia = 34.7e-7
no_load_current = 0.0786
nominal_current = 1.74
nominal_torque = 0.0897
r_th_winding_housing = 1.7
r_th_housing_ambient = 6.0
tau_winding = 16.9
tau_housing = 593.0
max_winding_temperature = 125.0
ambient_temperature = 40.0
coulomb_friction = 0.0
viscous_friction = 0.0

[screws.R12-05]
lead = 0.005
diameter = 0.012
core_diameter = 0.0099
dynamic_load = 5500.0
static_load = 12000.0
efficiency = 0.90
back_efficiency = 0.80
inertia = 2.0e-6
"""


def test_entries_add_to_and_replace_the_built_in_ones(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(CUSTOM)
    catalog = load_catalog(path)
    assert catalog.motor_ids() == [*motor_ids(), "RE30-48V-hot"]
    hot = catalog.motor("RE30-48V-hot")
    assert hot.coulomb_friction == 0.0 and hot.viscous_friction == 0.0  # 0 means none, not "derive it"
    assert hot.ambient_temperature == 40.0
    screw = catalog.screw("R12-05")
    assert screw.inertia == 2.0e-6  # a given figure overrides the derivation
    derived = load_screw("R12-05").inertia
    assert derived == pytest.approx(math.pi * 7800.0 * 0.012**4 * 0.4 / 32.0)  # the built-in one is derived
    assert load_motor("RE30-48V").coulomb_friction == pytest.approx(0.0538 * 0.0786)  # k I0, I0 published


@pytest.mark.parametrize(("text", "words"), [
    ("[motor.X]\nresistance = 1\n", "unknown table [motor]"),
    ("[screws.S]\nlead = 0.005\ndiameter = 0.012\ncore_diameter = 0.01\nefficiency = 1.5\nback_efficiency = 0.8\n",
     "efficiency must lie in (0, 1]"),
    ("[screws.S]\nlead = 0.005\nwidth = 1\n", "unknown field(s) width"),
    ("[motors.M]\nresistance = 1.0\n", "missing"),
    ("[motors]\nM = 3\n", "[motors.M] must be a table"),
    ("not toml [", "not valid TOML"),
])
def test_bad_catalogs_are_refused_with_every_problem(tmp_path, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        load_catalog(path)
    assert words in str(info.value)


def test_the_commands_take_a_catalog(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(CUSTOM)
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, "-m", "pupu3", "cosim", "--example", "vertical", "--dt", "0.004",
                           "--backend", "python", "--catalog", str(path), "--motor", "RE30-48V-hot",
                           "--out", str(out)], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["motor"] == "RE30-48V-hot"
    assert min(leg["temperature_winding_final"] for leg in summary["legs"].values()) >= 40.0  # its ambient
    bad = subprocess.run([sys.executable, "-m", "pupu3", "size", "--example", "vertical", "--catalog",
                          str(tmp_path / "none.toml"), "--out", str(tmp_path / "x")],
                         capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and "does not exist" in bad.stderr and not (tmp_path / "x").exists()


def test_a_sweep_knows_the_user_catalog_s_ids(tmp_path):
    from pupu3.sweep import SweepConfig, run_case

    catalog = tmp_path / "mine.toml"
    catalog.write_text(CUSTOM)
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('[sweep]\nmotors = ["RE30-48V-hot"]\nscrews = ["R12-05"]\ncosimulate = false\ndt = 0.01\n'
                     'trajectories = ["vertical"]\n')
    with pytest.raises(ParameterError, match="unknown motor 'RE30-48V-hot'"):
        SweepConfig.from_toml(sweep)
    config = SweepConfig.from_toml(sweep, catalog=catalog)
    (case,) = config.cases()
    result = run_case(case, config)
    assert result.failure == "" and result.temperature_winding_peak > 40.0  # the hot motor's ambient


def test_published_figures_replace_derived_ones():
    """maxon's product pages: RE 30 48 V I0 78.6 mA, 125 degC, 12000 rpm; RE 40 48 V I0 68.6 mA."""
    re30, re40 = load_motor("RE30-48V"), load_motor("RE40-48V")
    assert re30.no_load_current == 0.0786 and re30.max_winding_temperature == 125.0
    assert re30.max_speed * 30 / math.pi == pytest.approx(12000.0)
    assert re40.no_load_current == 0.0686 and re40.max_speed * 30 / math.pi == pytest.approx(12000.0)
    assert load_motor("RE40-148867-24V").max_speed * 30 / math.pi == pytest.approx(12000.0)
    # the published I0 still agrees with the sheet's nominal point to 0.4 %: T_N = k (I_N - I0)
    assert re30.torque_constant * (re30.nominal_current - re30.no_load_current) == pytest.approx(
        re30.nominal_torque, rel=4e-3)
