"""A verdict a drive engineer signs (#22): reserves on every maker's limit, margins only against
the real limits, the ambient, and the files of one default sizing run read back."""

from __future__ import annotations

import csv
import json
import math

import pytest
from test_hostile_input import pupu3, refused

from motor_models import load_catalog
from pupu3.sizing import Candidate, Check, Thresholds, screen_all
from pupu3.sizing.reserves import RESERVES, Reserves
from pupu3.sizing.screening import screening_forces
from pupu3_model import builtin_cycle, inverse_dynamics
from pupu3_model.quantities import is_known

CATALOG = load_catalog(None)


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """``pupu3 size`` on its defaults (the whole catalog, the vertical cycle), once for the module:
    its exit status, stdout and stderr, and its three files read back."""
    out = tmp_path_factory.mktemp("size")
    done = pupu3("size", "--out", str(out), timeout=600)
    assert done.returncode in (0, 3), done.stderr[-3000:]
    with open(out / "candidates.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    return {"done": done, "summary": json.loads((out / "summary.json").read_text()), "rows": rows,
            "report": (out / "report.html").read_text(), "out": out}


@pytest.fixture(scope="module")
def screened(paper_module):
    forces = screening_forces(inverse_dynamics(paper_module, builtin_cycle("vertical-cycle", paper_module,
                                                                           dt=1e-3).trajectory))
    candidates = [Candidate(CATALOG.motor(m), CATALOG.screw(s), amplifier=CATALOG.amplifier("EPOS4-50-5"))
                  for m in CATALOG.motor_ids() for s in CATALOG.screw_ids()]
    # without the holding check: no catalog brake fits most motors, and these tests look at the others
    return screen_all(candidates, paper_module, forces, Thresholds(holding_required=False))


@pytest.fixture(scope="module")
def paper_module():
    from pupu3_model import RobotParameters

    return RobotParameters()


def test_a_reserve_holds_the_value_below_the_makers_limit():
    """At most: value (1 + r) <= limit_maker, the margin against limit_maker / (1 + r) (Parker's
    torque margin (T_available - T_required) / T_required >= r); at least: value >= limit_maker (1 + r)."""
    check = Check("RMS torque", "rms_torque", 0.0270, 0.0286, "N.m", reserve=0.10)
    assert check.limit == pytest.approx(0.0286 / 1.1)
    assert not check.passed  # 0.0270 x 1.1 = 0.0297 > 0.0286: passes the sheet, not the reserve
    assert check.margin == pytest.approx(1.0 - 0.0270 * 1.1 / 0.0286)
    assert Check("RMS torque", "rms_torque", 0.0259, 0.0286, "N.m", reserve=0.10).passed
    life = Check("life", "screw_life", 25000.0, 20000.0, "h", bound="at least", reserve=0.3)
    assert life.limit == pytest.approx(26000.0) and not life.passed
    assert life.margin == pytest.approx(1.0 - 26000.0 / 25000.0)
    # what screening keeps for the co-simulation is within a tolerance of the true limit, not a limit
    assert check.within(0.05) and not check.within(0.03)  # 0.027 / 0.026 = 1.038


def test_every_reserve_is_named_once_and_stated_with_its_source():
    assert set(vars(Reserves())) == set(RESERVES)
    for key, (default, source) in RESERVES.items():
        assert is_known(f"reserves.{key}") and 0.0 <= default <= 1.0 and source
        assert getattr(Reserves(), key) == default
    assert set(vars(Reserves.every(0.2)).values()) == {0.2}
    table = Reserves().with_table({"rms_torque": 0.3, "winding": 0}, "c.toml")
    assert table.rms_torque == 0.3 and table.winding == 0.0 and table.peak_torque == RESERVES["peak_torque"][0]


def test_screening_shows_only_the_true_limits(screened):
    """Every screening check's limit is its maker's with its reserve, whatever the screening
    tolerance; a value over the limit has a negative margin and fails; a drive within the
    tolerance past it is still kept for the co-simulation."""
    kept_past_a_limit = 0
    for sizing in screened:
        for check in sizing.checks:
            expected = (check.limit_maker * (1 + check.reserve) if check.bound == "at least"
                        else check.limit_maker / (1 + check.reserve))
            assert check.limit == pytest.approx(expected, rel=1e-12)
            if check.bound == "at most" and check.limit > 0:
                assert check.margin == pytest.approx(1.0 - check.value / check.limit, rel=1e-9)
                assert check.passed == (check.value <= check.limit)
                assert (check.margin < 0) == (not check.passed)
        kept_past_a_limit += sizing.screened_in and not sizing.passed
    assert kept_past_a_limit > 0  # the tolerance keeps some for the co-simulation to decide


def test_the_makers_limits_are_the_published_figures(screened):
    """RE 25 118743 12 V: nominal torque 28.6 mNm, nominal current 1.24 A (maxon sheet); EPOS4
    50/5: 5 A continuous, 15 A peak, 0.9 V_CC - 1 V (hardware reference); HIWIN's DN 70000 for a
    rolled 12 mm screw: 70000 / 12 rpm."""
    sizing = next(s for s in screened if s.candidate.motor.name == "RE25-118743-12V"
                  and s.candidate.screw.name == "R12-05")
    by_name = {c.check: c for c in sizing.checks}
    assert by_name["RMS torque (continuous)"].limit_maker == pytest.approx(0.0286)
    assert by_name["RMS current (continuous)"].limit_maker == pytest.approx(1.24)
    assert by_name["amplifier continuous current"].limit_maker == pytest.approx(5.0)
    assert by_name["amplifier peak current"].limit_maker == pytest.approx(15.0)
    assert by_name["amplifier output voltage (PWM duty)"].limit_maker == pytest.approx(0.9 * 12.0 - 1.0)
    dn = 70000.0 / 12.0 * math.pi / 30.0
    assert by_name["screw speed (critical)"].limit_maker <= dn * (1 + 1e-12)


def test_reserves_from_the_cycle_file_and_the_command_line(tmp_path):
    """``--reserve`` sets every reserve, a cycle file's [reserves] one check on top; bad reserves
    are refused in one line naming the file and the key, exit status 2."""
    cycle = tmp_path / "cycle.toml"
    body = ("[cycle]\nname = 'lift'\n[[cycle.segment]]\nexample = 'vertical'\n[[cycle.segment]]\ndwell = 0.5\n"
            "[[cycle.segment]]\nexample = 'vertical'\nreverse = true\n[[cycle.segment]]\ndwell = 0.5\n")
    cycle.write_text(body + "[reserves]\nrms_torque = 0.3\n")
    out = tmp_path / "out"
    done = pupu3("size", "--cycle", str(cycle), "--motors", "RE30-48V", "--screws", "R12-05", "--amplifiers", "none",
                 "--reserve", "0.2", "--dt", "0.002", "--confirm", "1", "--out", str(out))
    assert done.returncode in (0, 3), done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["thresholds"]["reserves"]["rms_torque"] == 0.3
    assert set(summary["thresholds"]["reserves"].values()) == {0.2, 0.3}
    checks = {c["quantity"]: c for c in summary["screening"][0]["checks"]}
    assert checks["rms_torque"]["limit"] == pytest.approx(0.0897 / 1.3)  # the sheet's 89.7 mNm
    assert checks["peak_torque"]["reserve"] == 0.2
    for table, words in (("[reserves]\nrms_torgue = 0.1\n", ("[reserves]", "rms_torgue", str(cycle))),
                         ("[reserves]\nwinding = -0.1\n", ("[reserves]", "winding", "[0, 10]")),
                         ("[reserves]\nwinding = 'ten'\n", ("winding", "fraction"))):
        cycle.write_text(body + table)
        refused(pupu3("size", "--cycle", str(cycle), "--out", str(tmp_path / "no")), *words)
    refused(pupu3("size", "--reserve", "-0.1", "--out", str(tmp_path / "no")), "--reserve", "[0, 10]")
    assert not (tmp_path / "no").exists()


def test_the_default_ambient_is_a_warm_cabinet_and_a_users_entry_keeps_its_own(default_run, tmp_path):
    """Without --ambient the built-in motors are sized at 40 degC (their sheets' 25 degC is a
    reference); a user's entry that gives ambient_temperature keeps it."""
    for sizing in default_run["summary"]["screening"]:
        rise = next((c for c in sizing["checks"] if c["quantity"] == "temperature_rise_winding"), None)
        motor = CATALOG.motor(sizing["motor"])
        if rise is not None:
            assert rise["limit_maker"] == pytest.approx((motor.max_winding_temperature or 100.0) - 40.0)
    mine = tmp_path / "mine.toml"
    entry = dict(CATALOG.motors["RE30-48V"], ambient_temperature=55.0)
    mine.write_text("[motors.RE30-hot]\n" + "".join(f"{k} = {v!r}\n" if isinstance(v, str) else f"{k} = {v}\n"
                                                     for k, v in entry.items()))
    out = tmp_path / "out"
    done = pupu3("size", "--example", "vertical", "--catalog", str(mine), "--motors", "RE30-hot", "--screws",
                 "R12-05", "--amplifiers", "none", "--dt", "0.002", "--confirm", "1", "--out", str(out))
    assert done.returncode in (0, 3), done.stderr
    rise = next(c for c in json.loads((out / "summary.json").read_text())["screening"][0]["checks"]
                if c["quantity"] == "temperature_rise_winding")
    assert rise["limit_maker"] == pytest.approx(125.0 - 55.0)


def test_no_file_or_message_shows_a_widened_limit(default_run):
    """candidates.csv, summary.json and the stderr/stdout lines: every limit is the maker's with
    its reserve, every margin against it (#22: no '13 %' margin for a drive over its DN limit)."""
    for row in default_run["rows"]:
        limit, maker, reserve = float(row["limit"]), float(row["limit_maker"]), float(row["reserve"])
        bound_least = row["quantity"] in ("screw_life", "static_safety_factor") or (
            row["check"] == "amplifier supply (least)")
        assert limit == pytest.approx(maker * (1 + reserve) if bound_least else maker / (1 + reserve), rel=1e-9)
        value, margin = float(row["value"]), float(row["margin"])
        if not bound_least and limit > 0:
            assert margin == pytest.approx(1.0 - value / limit, abs=2e-6)
        assert (row["passed"] == "True") == (margin >= -1e-9 if bound_least else value <= limit)
    for reason in default_run["summary"]["runners_up"]:
        assert "%" not in reason["reason"]


def test_feasible_first_in_every_file(default_run):
    """candidates.csv, summary.json and the report rank the same way: every candidate whose final
    verdict (the co-simulation where it ran, else the screening) passes before every one that
    fails, the recommendation first."""
    rows = default_run["rows"]
    ranks = {row["candidate"]: int(row["rank"]) for row in rows}
    cosim = {row["candidate"] for row in rows if row["source"] == "co-simulation"}
    verdicts = {label: all(row["passed"] == "True" for row in rows if row["candidate"] == label and row["source"]
                           == ("co-simulation" if label in cosim else "screening")) for label in ranks}
    passing = [ranks[label] for label, ok in verdicts.items() if ok]
    failing = [ranks[label] for label, ok in verdicts.items() if not ok]
    assert passing and failing and max(passing) < min(failing)
    summary = default_run["summary"]
    assert ranks[summary["recommended"]["candidate"]] == 1
    assert [s["candidate"] for s in summary["screening"]] == sorted(ranks, key=ranks.get)
    assert "feasible first" in summary["ranking"]


def test_a_screw_is_not_chosen_on_noise(screened):
    """RE30-268214-24V on R12-05 and R16-05: their screening energies differ by less than the
    screening's error against the co-simulation, so they tie and the larger worst margin ranks
    first (R12-05: the smaller inertia ratio); with no tolerance the lower energy would."""
    from pupu3.sizing.selection import SCREENING_ERROR, energy_per_cycle, rank, worst_margin

    pair = [s for s in screened if s.candidate.motor.name == "RE30-268214-24V"
            and s.candidate.screw.name in ("R12-05", "R16-05")]
    energies = sorted(energy_per_cycle(s) for s in pair)
    assert energies[1] / energies[0] - 1.0 < SCREENING_ERROR
    tie = rank(pair, "size", lambda z: True)
    assert worst_margin(tie[0]) >= worst_margin(tie[1]) and tie[0].candidate.screw.name == "R12-05"
    by_energy = rank(pair, "size", lambda z: True, tolerance=0.0)
    assert energy_per_cycle(by_energy[0]) == energies[0]


def test_the_screening_error_is_measured_and_within_the_stated_bound(default_run):
    """The run states its screening's error against its co-simulations, and it is within the
    bound the ranking's ties take (the tie rule is only as good as that bound)."""
    from pupu3.sizing.selection import SCREENING_ERROR

    error = default_run["summary"]["screening_error"]
    assert 0.0 < error["energy_per_cycle"] <= SCREENING_ERROR and 0.0 <= error["margin"] <= SCREENING_ERROR
    # recomputed from the file: each confirmed candidate's energy, screening against co-simulation
    screening = {s["candidate"]: s for s in default_run["summary"]["screening"]}
    worst = 0.0
    for confirmed in default_run["summary"]["co_simulation"]:
        label = confirmed["sizing"]["candidate"]
        def energy(sizing):  # what the supply delivers: drawn where a brake resistor burns the return
            bus = sizing["bus"]
            return bus["energy_drawn"] if bus["brake_resistor"] is not None else bus["energy_net"]
        worst = max(worst, abs(energy(screening[label]) / energy(confirmed["sizing"]) - 1.0))
    assert worst == pytest.approx(error["energy_per_cycle"], rel=1e-9)
    assert f"{100 * error['energy_per_cycle']:.1f} %" in default_run["report"]


def test_the_inertia_ratio_carries_the_robots_own_mass(screened, paper_module):
    """The nut carries the largest diagonal entry of the robot's mass matrix over the cycle: at
    home (the cycle's lowest pose) 23.77 kg on the paper's robot (#22), from the per-pose model
    (``ActuatorSpaceModel.state``, a code path apart from the vectorized one); the ratio is
    (J_screw + m (lead / 2 pi)^2) / J_rotor, and the RE30-268214-24V on R16-05 exceeds 10 with it."""
    from pupu3_model.mechanics import ActuatorSpaceModel

    at_home = ActuatorSpaceModel(paper_module).state((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)).mass_matrix
    assert at_home[0][0] == pytest.approx(23.77, abs=0.01)
    sizing = next(s for s in screened if s.candidate.motor.name == "RE30-268214-24V"
                  and s.candidate.screw.name == "R16-05")
    screw, motor = sizing.candidate.screw, sizing.candidate.motor
    ratio = sizing.check("inertia_ratio")
    expected = (screw.inertia + at_home[0][0] * (screw.lead / (2 * math.pi)) ** 2) / motor.rotor_inertia
    assert ratio.value == pytest.approx(expected, rel=1e-3) and ratio.value > 10.0 and not ratio.passed


def test_continuous_duty_is_always_reported_and_a_short_run_flagged(tmp_path, paper_module):
    """--repeat 50 on the 7 s vertical cycle covers 350 s, under three housing time constants of
    the RE 30 (3 x 593 s): the run warns on stderr and in summary.json; the continuous figure is
    the periodic steady state's, the one a continuous run gives, and above the 50 cycles'."""
    import dataclasses

    out = tmp_path / "out"
    done = pupu3("size", "--motors", "RE30-48V", "--screws", "R12-05", "--amplifiers", "none", "--repeat", "50",
                 "--dt", "0.002", "--confirm", "1", "--reserve", "0", "--out", str(out))
    assert done.returncode in (0, 3), done.stderr
    summary = json.loads((out / "summary.json").read_text())
    if summary["recommended"] is not None:
        assert summary["thermal_short_run"] is True
        assert "short run" in done.stderr and "593" in done.stderr and "continuous duty" in done.stderr
    worst = summary["screening"][0]["worst"]
    assert worst["temperature_winding_continuous"] > worst["temperature_winding_peak"] + 1.0
    forces = screening_forces(inverse_dynamics(paper_module, builtin_cycle("vertical-cycle", paper_module,
                                                                           dt=1e-3).trajectory))
    candidate = Candidate(CATALOG.motor("RE30-48V", ambient_temperature=40.0), CATALOG.screw("R12-05"))
    continuous = screen_all([candidate], paper_module, forces, Thresholds())[0].worst
    fifty = screen_all([candidate], paper_module, forces, dataclasses.replace(Thresholds(), repeat=50))[0].worst
    assert fifty.temperature_winding_continuous == pytest.approx(continuous.temperature_winding_peak, rel=1e-12)
    assert continuous.temperature_winding_continuous == continuous.temperature_winding_peak
    assert fifty.temperature_winding_peak < continuous.temperature_winding_peak


def test_holding_with_the_amplifier_off(paper_module):
    """The static force at the worst pose (f10 at rest, from the platform-space inverse dynamics
    at zero speed), through a back-drivable ball screw, F lead eta_back / (2 pi) less the motor's
    friction k I0, must come from a brake: none fits the RE 30 (a failed check), maxon's AB 28
    fits the RE 25 (its torque an assumption, said in the check); a self-locking Tr12x3 holds by
    itself."""
    import numpy as np

    from pupu3.sizing.figures import RobotLoads
    from pupu3_model import Trajectory

    cycle = builtin_cycle("vertical-cycle", paper_module, dt=1e-3).trajectory
    rest = np.zeros_like(cycle.position)
    at_rest = inverse_dynamics(paper_module, Trajectory(cycle.time, cycle.position, rest, rest))
    loads = RobotLoads.along(paper_module, inverse_dynamics(paper_module, cycle).lambda_)
    assert loads.static_force_max == pytest.approx(np.max(at_rest.f10), rel=1e-3)  # every 10th pose
    assert loads.static_force_min == pytest.approx(np.min(at_rest.f10), rel=1e-3)
    forces = screening_forces(inverse_dynamics(paper_module, cycle))
    screw, trapezoidal = CATALOG.screw("R12-05"), CATALOG.screw("Tr12x3")
    re25, re30 = CATALOG.motor("RE25-118743-12V"), CATALOG.motor("RE30-48V")
    brake = CATALOG.brakes_for(re25.name)[0]
    assert brake.name == "AB28" and not CATALOG.brakes_for(re30.name) and "holding_torque" in brake.assumed
    braked, bare, locking = screen_all([Candidate(re25, screw, brake=brake), Candidate(re30, screw),
                                        Candidate(re30, trapezoidal)], paper_module, forces, loads=loads)
    for sizing, motor in ((braked, re25), (bare, re30)):
        need = (loads.static_force_max * screw.lead / (2 * math.pi) * screw.back_efficiency
                - motor.torque_constant * motor.no_load_current)
        held = sizing.check("holding_torque_unpowered")
        assert held.value == pytest.approx(need, rel=1e-9)
    held = braked.check("holding_torque_unpowered")
    assert "AB28" in held.check and "assumed" in held.check
    assert held.limit == pytest.approx(brake.holding_torque / 1.5) and held.passed == (held.value * 1.5 <= 0.1)
    fails = bare.check("holding_torque_unpowered")
    assert not fails.passed and "needs a brake" in fails.check and "drops" in bare.holding
    ok = locking.check("holding_torque_unpowered")
    assert ok.passed and ok.value == 0.0 and "self-locking" in locking.holding


def _visible_text(report: str) -> str:
    """The page's words: tags, entities and the pictures' bytes taken out."""
    import html
    import re

    report = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "", report)
    return html.unescape(re.sub(r"<[^>]+>", " ", report))


def _section(report: str, heading: str) -> str:
    start = report.index(heading)
    end = report.find("<h2>", start + len(heading))
    return report[start:end if end > 0 else None]


@pytest.mark.browser
def test_the_report_lays_out_for_screen_and_print_at_1366_px(default_run):
    """The default run's page in headless chromium at 1366 px: every figure at its natural
    aspect ratio (within 1 %) and never blown up, no element that scrolls its content (every
    table row on the page, in print too), nothing wider than the window, no console error."""
    from pathlib import Path

    from browser import layout_in_chromium, render_in_chromium

    page = Path(default_run["out"]) / "report.html"
    render_in_chromium(page, "sizing_report_default.png")
    layout = layout_in_chromium(page)
    assert layout["width"] <= 0 and not layout["wide"], layout["wide"][:5]
    assert not layout["scrolling"], layout["scrolling"]
    assert len(layout["images"]) >= 5
    for alt, natural_width, natural_height, width, height in layout["images"]:
        assert width / height == pytest.approx(natural_width / natural_height, rel=0.01), alt
        assert width <= natural_width + 1, alt


def test_the_report_speaks_engineers_units_and_groups_by_drive(default_run):
    """rpm, mN m, mm, hours and years on the page (SI stays in the files); no ratio with a "1"
    for a unit, no exponent; an at-least check shown as a multiple of its least, not as ~100 %;
    the reasons one row per drive (motor, screw, gear), not once per amplifier."""
    import re

    report, rows = default_run["report"], default_run["rows"]
    text = _visible_text(report)
    assert " rpm" in text and " mN m" in text and " mm" in text and " years)" in text
    assert "rad/s" not in text and "N.m" not in text
    assert not re.search(r"\d 1(?=[\s,;)])", text), re.search(r".{40}\d 1(?=[\s,;)]).{10}", text)
    assert not re.search(r"\de[+-]?\d", text), re.search(r".{40}\de[+-]?\d.{10}", text)
    checks = _section(report, "<h2>Recommendation")
    least = [line for line in checks.split("<tr>") if any(name in line for name in (
        "amplifier supply (least)", "screw L10 life", "static safety"))]
    assert least and all("the least" in line and "100 %" not in line for line in least)
    assert {row["unit"] for row in rows} >= {"rad/s", "N.m"}  # the files keep SI
    reasons = _section(report, "Why the candidates")
    drives = {(s["motor"], s["screw"], s["gearhead"] or s["gear"]["ratio"])
              for s in default_run["summary"]["screening"] if s["candidate"] in
              {r["candidate"] for r in default_run["summary"]["runners_up"]}}
    assert reasons.count("<tr") - 1 == len(drives) < len(default_run["summary"]["runners_up"])
    for motor, screw, _ in drives:
        assert reasons.count(f">{motor} + {screw}<") == 1, (motor, screw)


def test_the_supply_line_is_the_amplifiers_output_on_a_hot_winding(screened):
    """The speed-torque plane's voltage limit: maxon's supply rule, 0.9 x 24 V - 1 V = 20.6 V out
    of an EPOS4 50/5, over the winding's resistance at its hottest, R (1 + 3.92e-3 (T - 25))."""
    from pupu3.report.sizing_report import _supply_line

    sizing = next(s for s in screened if s.candidate.motor.name == "RE30-268214-24V"
                  and s.candidate.screw.name == "R12-05")
    voltage, resistance, words = _supply_line(sizing)
    hot = sizing.worst.temperature_winding_peak
    assert voltage == pytest.approx(20.6) and hot > 30.0
    assert resistance == pytest.approx(0.611 * (1 + 3.92e-3 * (hot - 25.0)), rel=1e-9)
    assert "20.6 V" in words and f"{hot:.0f} degC" in words


def test_a_tracking_failure_is_named_the_controllers(screened):
    """A candidate whose co-simulation fails only on tracking lost to its controller's tuning:
    the reason says so, apart from the drive's checks (no co-simulation: a confirmation made of a
    screening with the tracking check failed)."""
    import dataclasses

    from pupu3.report.sizing_report import _failure
    from pupu3.sizing.figures import _check
    from pupu3.sizing.selection import Confirmation, Selection

    first, second = [s for s in screened if s.passed][:2]
    thresholds = Thresholds(holding_required=False)
    tracking = _check(thresholds, "tracking_error", "the controller's tracking error after settling",
                      "max_tracking_error_settled", 1.5e-4, thresholds.limit_tracking_error, "m")
    failed = dataclasses.replace(first, source="co-simulation", checks=(*first.checks, tracking))
    selection = Selection(trajectory=None, duty=None, forces=None, thresholds=thresholds, objective="size",
                          screened=(first, second), confirmed={first.candidate.label: Confirmation(failed, None)},
                          undesignable={}, recommended=second,
                          by_objective=(first.candidate.label, second.candidate.label))
    (reason,) = selection.reasons(_failure).values()
    assert reason.startswith("co-simulation, the controller (its loops' tuning, not the drive's size):")
    assert "0.15 mm > 0.1 mm" in reason


def test_engineers_units_read_as_the_sheets_print_them():
    """maxon's GP 42 C input speed, 8000 rpm, stored as 837.76 rad/s; the RE 25's nominal torque,
    28.6 mNm, stored as 0.0286 N m, while a gearhead's output torque reads in N m as its sheet's;
    HIWIN's 20 000 h life is 2.282 years of 8766 h; a ratio shows no unit; never an exponent."""
    from pupu3.report.units import number, shown

    assert shown(8000 * math.pi / 30, "rad/s") == "8000 rpm"
    assert shown(0.0286, "N.m", "rms_torque") == "28.6 mN m"
    assert shown(7.5, "N.m", "rms_screw_torque") == "7.5 N m"
    assert shown(20000.0, "h") == "20\u202f000 h (2.282 years)"
    assert shown(10.0, "1") == "10" and shown(1e-3, "F") == "1 mF" and shown(1.5e-7, "m") == "0.00015 mm"
    assert number(8.01e7) == "80\u202f100\u202f000" and number(1.2346e-6) == "0.000001235"
