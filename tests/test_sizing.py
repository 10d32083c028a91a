"""Sizing and selection: figures against independent computations, screening against co-simulation."""

from __future__ import annotations

import math
import re
import subprocess
import sys

import numpy as np
import pytest
from browser import render_in_chromium

from motor_models import Drive, load_catalog, load_motor, load_screw, screw_ids
from motor_models.thermal import periodic_winding_temperature, winding_temperature_history
from pupu3.cosim.master import CosimConfig, run_cosimulation
from pupu3.io import write_csv
from pupu3.report.sizing_report import write_selection
from pupu3.sizing import screen, select
from pupu3.sizing.figures import Candidate, Thresholds, screw_torque, size_from_cosimulation
from pupu3_model import LEGS, RobotParameters, example, inverse_dynamics

CATALOG_MOTORS = ("RE25-118743-12V", "RE30-48V", "RE35-30V", "RE40-148867-24V", "RE40-48V")
"""The motors whose every pairing is co-simulated here (the suite's time allows 70 co-simulations)."""
CATALOG = [Candidate(load_motor(m), load_screw(s)) for m in CATALOG_MOTORS for s in screw_ids()]


@pytest.fixture(scope="module")
def cosims():
    """Every catalog pair co-simulated on both paper examples (pure Python: the same numbers)."""
    params = RobotParameters()
    out = {}
    for name in ("vertical", "horizontal"):
        motion = example(name, params, dt=1e-3)
        for candidate in CATALOG:
            config = CosimConfig(motor=candidate.motor, screw=candidate.screw)
            out[name, candidate.label] = run_cosimulation(params, motion, config, backend="python", progress=False)
    return out


def test_figures_equal_independent_computations_from_the_timeseries_file(cosims, tmp_path, paper):
    candidate = Candidate(load_motor("RE30-48V"), load_screw("R12-05"))
    result = cosims["horizontal", candidate.label]
    path = tmp_path / "timeseries.csv"
    write_csv(path, result.columns)
    header = path.read_text().splitlines()[0].split(",")
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    column = {name: table[:, i] for i, name in enumerate(header)}
    dwell = 0.5
    sizing = size_from_cosimulation(candidate, paper, result.columns, Thresholds(dwell=dwell))
    t = column["t"]
    screw = candidate.screw
    for leg in LEGS:
        figures = sizing.legs[leg]
        torque, f10 = column[f"torque_{leg}"], column[f"f10_{leg}"]
        # RMS over the cycle and the dwell, the dwell holding against the last force without back-driving
        hold = abs(f10[-1]) * screw.lead / (2 * math.pi) * screw.back_efficiency
        squared = np.sum(0.5 * (torque[1:] ** 2 + torque[:-1] ** 2) * np.diff(t)) + dwell * hold**2
        assert figures.rms_torque == pytest.approx(math.sqrt(squared / (t[-1] - t[0] + dwell)), rel=1e-9)
        assert figures.peak_current == pytest.approx(np.max(np.abs(column[f"current_{leg}"])), rel=1e-12)
        assert figures.peak_voltage == pytest.approx(np.max(np.abs(column[f"u_{leg}"])), rel=1e-12)
        # screw torque from f10, the lead and the efficiency of the power flow's direction wherever the
        # motor turns, the lossless F lead / 2 pi where the screw holds the nut
        speed = column[f"speed_{leg}"]
        moving = speed != 0.0
        driving = f10 * speed > 0
        expected = np.where(driving, f10 * screw.lead / (2 * math.pi * screw.efficiency),
                            np.where(moving, f10 * screw.lead * screw.back_efficiency / (2 * math.pi),
                                     f10 * screw.lead / (2 * math.pi)))
        at_screw = screw_torque(candidate.screw, f10, speed)
        np.testing.assert_allclose(at_screw, expected, rtol=1e-12)
        assert moving.mean() > 0.3  # a good part of the move is compared (leg B turns back slowly)
        # the peak lies between the peak of the moving samples and the forward formula's bound
        forward_bound = np.max(np.abs(f10)) * screw.lead / (2 * math.pi * screw.efficiency)
        assert np.max(np.abs(expected[moving])) * (1 - 1e-3) <= figures.peak_screw_torque <= forward_bound
    for name in ("rms_torque", "peak_voltage", "energy_per_cycle", "temperature_winding_peak"):
        assert getattr(sizing.worst, name) == max(getattr(sizing.legs[leg], name) for leg in LEGS)


def test_periodic_temperature_equals_repeating_the_cycle():
    motor = load_motor("RE25-118743-12V")
    t = np.linspace(0.0, 3.0, 31)
    current = 1.0 + 0.5 * np.sin(2 * np.pi * t / 3)
    expected = periodic_winding_temperature(motor, t, current, dwell=1.0, dwell_current=0.3)
    drive = Drive(motor, load_screw("R12-05"))
    for _ in range(3000):  # 12000 s: many housing time constants
        peak = 0.0
        for k in range(30):
            drive._thermal_step(motor.resistance_at(drive.temperature_winding) * current[k] ** 2, t[k + 1] - t[k])
            peak = max(peak, drive.temperature_winding)
        drive._thermal_step(motor.resistance_at(drive.temperature_winding) * 0.3**2, 1.0)
    assert expected == pytest.approx(peak, abs=0.01)  # R(T) at the mean winding temperature: within 0.01 K
    assert load_motor("RE35-30V").thermal_known is False
    assert periodic_winding_temperature(load_motor("RE35-30V"), t, current) is None


def test_temperature_after_n_cycles_equals_stepping_them_from_cold():
    """Twenty 4 s cycles from ambient, stepped sample by sample by the drive's own thermal model
    (resistance at the instantaneous winding temperature), against the closed form's last cycle;
    the history's points climb to the periodic state without passing it."""
    motor = load_motor("RE25-118743-12V")
    t = np.linspace(0.0, 3.0, 31)
    current = 1.0 + 0.5 * np.sin(2 * np.pi * t / 3)
    repeat = 20
    closed_form = periodic_winding_temperature(motor, t, current, dwell=1.0, dwell_current=0.3, repeat=repeat)
    drive = Drive(motor, load_screw("R12-05"))
    hottest = []
    for _ in range(repeat):
        peak = 0.0
        for k in range(30):
            drive._thermal_step(motor.resistance_at(drive.temperature_winding) * current[k] ** 2, t[k + 1] - t[k])
            peak = max(peak, drive.temperature_winding)
        drive._thermal_step(motor.resistance_at(drive.temperature_winding) * 0.3**2, 1.0)
        hottest.append(peak)
    # the closed form takes R at the last cycle's mean temperature, the hottest: it errs warm, by little
    assert hottest[-1] - 1e-9 <= closed_form <= hottest[-1] + 0.05
    assert closed_form < periodic_winding_temperature(motor, t, current, dwell=1.0, dwell_current=0.3) - 5.0
    ends, history, steady = winding_temperature_history(motor, t, current, 1.0, 0.3, repeat=repeat)
    np.testing.assert_allclose(ends, 4.0 * np.arange(1, repeat + 1))
    assert history[-1] == pytest.approx(closed_form, abs=1e-9)
    assert np.all(history >= np.array(hottest) - 1e-9) and np.all(history <= np.array(hottest) + 0.1)
    ends, history, steady = winding_temperature_history(motor, t, current, 1.0, 0.3)
    assert np.all(np.diff(history) >= 0) and history[-1] <= steady
    assert ends[-1] >= 5 * motor.tau_housing and steady - history[-1] < 0.01 * (steady - motor.ambient_temperature)
    assert steady == pytest.approx(periodic_winding_temperature(motor, t, current, dwell=1.0, dwell_current=0.3))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["vertical", "horizontal"])
def test_screening_never_rejects_what_the_cosimulation_passes(cosims, paper, name):
    forces = inverse_dynamics(paper, example(name, paper, dt=1e-3))
    passed_both = 0
    for candidate in CATALOG:
        confirmed = size_from_cosimulation(candidate, paper, cosims[name, candidate.label].columns)
        screened = screen(candidate, paper, forces)
        if confirmed.passed:
            assert screened.passed, (candidate.label, [c.name for c in screened.failed])
            passed_both += 1
    assert 0 < passed_both < len(CATALOG)  # the catalog has winners and losers


@pytest.mark.slow
def test_recommended_pair_passes_and_no_earlier_pair_does(cosims, paper, tmp_path):
    motion = example("vertical", paper, dt=1e-3)
    selection = select(paper, motion, CATALOG, backend="python", progress=False)
    assert selection.recommended is not None and selection.recommended.passed
    ranked = [s.candidate for s in selection.screened]
    assert ranked[0] == selection.recommended.candidate  # feasible first: the pick is first
    by_objective = selection.by_objective
    before = by_objective[:by_objective.index(selection.recommended.candidate.label)]
    assert set(selection.reasons()) == set(before)
    for candidate in CATALOG:  # every candidate the objective prefers lost, or ties and has less margin
        if candidate.label in before:
            confirmed = size_from_cosimulation(candidate, paper, cosims["vertical", candidate.label].columns)
            assert not confirmed.passed or "tie" in selection.reasons()[candidate.label], candidate.label

    write_selection(selection, tmp_path)
    report = (tmp_path / "report.html").read_text()
    for needle in ("alt=\"trajectory\"", "alt=\"actuator and joint forces\"", "Recommended:", "All candidates",
                   "Why the candidates", "by the objective size (smallest motor"):
        assert needle in report
    label = selection.recommended.candidate.label  # the pictures are the recommendation's
    assert f"alt='operating points of {label}'" in report and f"alt='one cycle of {label}'" in report
    import csv

    with open(tmp_path / "candidates.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert {row["candidate"] for row in rows} == {c.label for c in CATALOG}
    recommended = {row["candidate"] for row in rows if row["recommended"] == "True"}
    assert recommended == {selection.recommended.candidate.label}
    for label, confirmation in selection.confirmed.items():  # each co-simulated check, once, as computed
        written = {row["check"]: float(row["margin"]) for row in rows
                   if row["candidate"] == label and row["source"] == "co-simulation"}
        assert written == {c.check: pytest.approx(c.margin, abs=1e-6) for c in confirmation.sizing.checks}
    assert "src='http" not in report and 'src="http' not in report  # self-contained


@pytest.mark.browser
def test_the_sizing_report_fits_a_laptop_screen_in_chromium(tmp_path, paper):
    """Rendered by a real browser at 1366 px wide (a laptop): no console error, nothing wider than
    the window, the verdict words and engineers' units on the page."""
    motion = example("horizontal", paper, dt=2e-3)
    candidates = [Candidate(load_motor(m), load_screw(s), amplifier=load_catalog(None).amplifier("ESCON-50-5"))
                  for m in ("RE25-118743-12V", "RE30-48V", "RE40-48V") for s in ("R12-05", "R16-05")]
    unheld = Thresholds(holding_required=False)  # the page's layout, apart from the brakes the RE 30 lacks
    write_selection(select(paper, motion, candidates, unheld, dt=2e-3, backend="python", progress=False), tmp_path)
    text = render_in_chromium(tmp_path / "report.html", "sizing_report.png")
    for words in ("Recommended: RE30-48V", "runner-up 1", "runner-up 2", "pass</span>", " mm</td>", " mN m</td>",
                  " rpm</td>", "Why the candidates the objective prefers lost",
                  "alt='winding temperature over the cycles'", "ESCON-50-5's loops on the robot's modes</h3>",
                  "P position loop in the host", "<td>position</td>"):
        assert words in text, words
    words_only = re.sub(r"data:image/[a-z]+;base64,[A-Za-z0-9+/=]+", "", text)  # a picture's bytes may spell anything
    assert "True" not in words_only and "False" not in words_only


def test_pupu3_size_command(tmp_path):
    import json
    import sys

    done = subprocess.run([sys.executable, "-m", "pupu3", "size", "--example", "horizontal", "--motors",
                           "RE25-118743-12V,RE30-48V", "--screws", "R12-05,Tr12x3", "--dt", "0.002", "--out",
                           str(tmp_path)], capture_output=True, text=True, check=False)
    recommended = json.loads((tmp_path / "summary.json").read_text())["recommended"]
    if recommended is None:  # exit 3 and one line naming the best candidate and what it fails
        assert done.returncode == 3 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    else:
        assert done.returncode == 0, done.stderr
        assert f"recommended: {recommended['candidate']}" in done.stdout
    assert {p.name for p in tmp_path.iterdir()} >= {"report.html", "summary.json", "candidates.csv"}
    bad = subprocess.run([sys.executable, "-m", "pupu3", "size", "--example", "vertical", "--motors", "RE99",
                          "--out", str(tmp_path / "bad")], capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and "unknown motor 'RE99'" in bad.stderr and not (tmp_path / "bad").exists()


@pytest.mark.parametrize("name", ["vertical", "horizontal"])
def test_the_size_objective_prefers_the_ball_screw_that_costs_less_energy(paper, name):
    """The same motor on two screws that both pass: the smaller lead is not a smaller screw; the
    objective then ranks by energy per cycle, and the ball screw (efficiency 0.9 against the
    trapezoidal thread's 0.4) draws less from the supply for the same motion."""
    motion = example(name, paper, dt=2e-3)
    pair = [Candidate(load_motor("RE30-48V"), load_screw(s)) for s in ("Tr12x3", "R12-05")]
    # the energy ranking, apart from how each holds with the amplifier off (no brake fits the RE 30)
    unheld = Thresholds(holding_required=False)
    selection = select(paper, motion, pair, unheld, dt=2e-3, backend="python", progress=False, confirm=2)
    assert [s.candidate.screw.name for s in selection.screened] == ["R12-05", "Tr12x3"]
    energies = {s.candidate.screw.name: sum(f.energy_per_cycle for f in s.legs.values()) for s in selection.screened}
    assert energies["R12-05"] < energies["Tr12x3"]
    assert selection.recommended is not None and selection.recommended.candidate.screw.name == "R12-05"
    by_margin = select(paper, motion, pair, unheld, dt=2e-3, backend="python", progress=False, objective="margin")
    margins = [min(c.margin for c in s.checks) for s in by_margin.screened]
    assert margins == sorted(margins, reverse=True)


def test_size_exits_3_with_one_line_when_nothing_passes(tmp_path):
    done = subprocess.run([sys.executable, "-m", "pupu3", "size", "--example", "vertical", "--motors",
                           "RE25-118743-12V", "--screws", "R25-10", "--dt", "0.002", "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, check=False)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 3, done.stderr
    assert len(lines) == 1 and lines[0].startswith("pupu3: no candidate passes every check; the best by size,")
    assert "RE25-118743-12V + R25-10 / EPOS4-50-5, fails screening: RMS torque" in lines[0]
    assert (tmp_path / "out" / "report.html").exists()  # the verdict comes with its report
    assert "Why each candidate fails" in (tmp_path / "out" / "report.html").read_text()


def test_screw_life_reproduces_misumis_worked_example():
    """MISUMI Economy Series 2025, p. 1678: C = 4400 N, P_m = 250 N, N_m = 2118 rpm, f_w = 1.2 -> 24,824 h."""
    from motor_models.screw import l10_life_hours

    hours = l10_life_hours(4400.0, 250.0, 2118.0 * 2.0 * math.pi / 60.0, 1.2)
    assert hours == pytest.approx(24824.0, rel=2e-4)


def test_mean_cubic_load_of_two_phases_and_a_dwell():
    """HIWIN F 3.19/F 3.20 by hand: 1 s at 100 N and 10 rad/s, then 1 s at 200 N and 30 rad/s, then
    a 2 s dwell: F_m^3 = (100^3 10 + 200^3 30) / 40, n_m = 40 rad / 4 s."""
    from motor_models.screw import mean_cubic_load

    t = np.linspace(0.0, 2.0, 200001)
    force = np.where(t < 1.0, 100.0, 200.0)
    speed = np.where(t < 1.0, 10.0, 30.0)
    mean_load, mean_speed = mean_cubic_load(force, speed, t, dwell=2.0)
    assert mean_load == pytest.approx(((100.0**3 * 10 + 200.0**3 * 30) / 40.0) ** (1 / 3), rel=1e-4)
    assert mean_speed == pytest.approx(10.0, rel=1e-4)


def test_life_and_static_safety_are_checked_for_ball_screws_and_the_worst_leg_is_the_shortest(paper):
    forces = inverse_dynamics(paper, example("horizontal", paper, dt=1e-3))
    ball = screen(Candidate(load_motor("RE30-48V"), load_screw("R12-05")), paper, forces)
    life = ball.check("screw_life")
    assert life is not None and life.bound == "at least" and life.limit == pytest.approx(20000.0)  # no widening
    assert ball.worst.screw_life == min(f.screw_life for f in ball.legs.values())
    safety = ball.check("static_safety_factor")
    assert safety.value == pytest.approx(12000.0 / ball.worst.peak_axial_force, rel=1e-12)
    assert safety.passed and safety.margin == pytest.approx(1.0 - safety.limit / safety.value)
    trapezoidal = screen(Candidate(load_motor("RE30-48V"), load_screw("Tr12x3")), paper, forces)
    assert trapezoidal.check("screw_life") is None  # no dynamic load rating: reported, not judged
    assert ball.worst.energy_regenerated >= 0.0 and ball.worst.peak_power_regenerative >= 0.0


def test_a_sliding_nut_reports_its_sliding_speed_and_heat(paper):
    """Tr12x3 (d = 12, d3 = 8.5 mm nominal): at screw speed n the flanks slide at pi d2 n / cos(lambda);
    its friction heat is the screw's input power minus what the nut delivers, (1 - eta) of the
    input when the motor drives the load."""
    from motor_models.screw import sliding_speed

    n = 2.0 * math.pi * 10.0  # 10 rev/s
    d2 = 0.0103
    lead_angle = math.atan(0.003 / (math.pi * d2))
    assert sliding_speed(n, 0.003, d2) == pytest.approx(math.pi * d2 * 10.0 / math.cos(lead_angle), rel=1e-12)
    assert float(sliding_speed(n, 0.003, d2)) == pytest.approx(math.hypot(math.pi * d2 * 10.0, 0.03), rel=1e-12)
    forces = inverse_dynamics(paper, example("vertical", paper, dt=1e-3))
    sliding = screen(Candidate(load_motor("RE30-48V"), load_screw("Tr12x3")), paper, forces).worst
    ball = screen(Candidate(load_motor("RE30-48V"), load_screw("R12-05")), paper, forces).worst
    assert sliding.peak_sliding_speed > 0.1 and ball.peak_sliding_speed is None
    assert sliding.peak_power_screw_loss > 3.0 * ball.peak_power_screw_loss > 0.0


def test_required_life_and_ambient_reach_the_checks(tmp_path):
    """--life sets the life check's limit; --ambient a hotter room: less room for the winding's rise."""
    out = tmp_path / "hot"
    done = subprocess.run([sys.executable, "-m", "pupu3", "size", "--example", "vertical", "--motors", "RE30-48V",
                           "--screws", "R12-05", "--dt", "0.002", "--life", "50000", "--ambient", "60",
                           "--out", str(out)], capture_output=True, text=True, check=False)
    assert done.returncode in (0, 3), done.stderr  # 3: the RE 30 on a ball screw has no brake to hold with
    import json

    summary = json.loads((out / "summary.json").read_text())
    checks = {c["quantity"]: c for c in summary["screening"][0]["checks"]}
    assert checks["screw_life"]["limit_maker"] == 50000.0 and checks["screw_life"]["bound"] == "at least"
    # the published 125 degC, less the ambient, with the winding's reserve
    rise = checks["temperature_rise_winding"]
    assert rise["limit_maker"] == pytest.approx(125.0 - 60.0)
    assert rise["limit"] == pytest.approx((125.0 - 60.0) / (1.0 + rise["reserve"]))
