"""Which gearhead mounts on which motor (#22 item 8): maxon's modular system as a table; pairs it
does not list are left out, or, with --any-gearhead, marked unconfirmed wherever they appear and
never plainly recommended; a gearhead's input speed checked where a figure exists, said unchecked
where none does."""

from __future__ import annotations

import math

import numpy as np
import pytest

from motor_models import load_catalog
from pupu3.cli import build_parser, size_candidates
from pupu3.report.sizing_report import render_report
from pupu3.sizing import Candidate, Selection, Thresholds, screen_all
from pupu3.sizing.figures import UNCONFIRMED, RobotLoads
from pupu3.sizing.screening import screening_forces
from pupu3_model import RobotParameters, builtin_cycle, inverse_dynamics
from pupu3_model.cycles import DutyCycle

CATALOG = load_catalog(None)
RPM = math.pi / 30.0


def test_the_modular_system_as_maxon_lists_it():
    """maxon Product Range 2024/25, modular system: the RE 25 with the GP 26 and GP 32 (and, in
    2025/26, the GP 22), the RE 30 60 W with the GP 32, the RE 35 with the GP 32 and GP 42, the
    RE 40 with the GP 42 (and GP 52); no DCX table was found."""
    listed = {motor: {head for head in CATALOG.gearhead_ids() if CATALOG.listed(motor, head)}
              for motor in CATALOG.motor_ids()}
    families = {motor: {head.split("-")[0] for head in heads} for motor, heads in listed.items()}
    assert families["RE25-118752-24V"] == families["RE25-118743-12V"] == {"GP22C", "GP26B", "GP32A", "GP32C"}
    assert families["RE30-48V"] == {"GP32A", "GP32C"}
    assert families["RE35-30V"] == {"GP32A", "GP32C", "GP32HP", "GP42C"}
    assert families["RE40-48V"] == families["RE40-148867-24V"] == {"GP42C"}
    assert all(not heads for motor, heads in listed.items() if motor.startswith("DCX"))
    assert all(CATALOG.combination(motor).source for motor in ("RE25-x", "RE30-x", "RE35-x", "RE40-x"))


def _args(*extra: str):
    return build_parser().parse_args(["size", "--screws", "R12-05", "--amplifiers", "EPOS4-50-5", "--out", "unused",
                                      *extra])


def test_unlisted_pairs_are_left_out_or_marked_unconfirmed():
    """--gearheads all: an RE 25 never meets a GP 42 C by default (the report says why); with
    --any-gearhead it does, and every such candidate's label carries the mark; listed pairs do not."""
    motors = ("--motors", "RE25-118752-24V,RE40-48V", "--gearheads", "all")
    candidates, left_out = size_candidates(_args(*motors), CATALOG)
    pairs = {(c.motor.name, c.gearhead.name.split("-")[0]) for c in candidates if c.gearhead}
    assert ("RE25-118752-24V", "GP42C") not in pairs and ("RE40-48V", "GP42C") in pairs
    assert ("RE40-48V", "GP32C") not in pairs and all(not c.unconfirmed for c in candidates)
    assert any(line.startswith("RE25-118752-24V with ") and "GP42C-203116" in line for line in left_out)
    assert sum(1 for c in candidates if c.gearhead is None) == 2  # the direct drives stay
    everyone, none_left = size_candidates(_args(*motors, "--any-gearhead"), CATALOG)
    assert not none_left and len(everyone) == 2 * (1 + len(CATALOG.gearhead_ids()))
    for c in everyone:
        listed = c.gearhead is None or CATALOG.listed(c.motor.name, c.gearhead.name)
        assert c.unconfirmed == (not listed) and c.label.endswith(UNCONFIRMED) == (not listed)
        assert c.to_json()["combination"] == (None if c.gearhead is None else "listed" if listed else "unconfirmed")


@pytest.fixture(scope="module")
def cycle_forces():
    params = RobotParameters()
    duty = builtin_cycle("vertical-cycle", params, dt=1e-3)
    forces = inverse_dynamics(params, duty.trajectory)
    return params, duty, forces


def test_the_gearhead_input_speed_against_its_figure_or_said_unchecked(cycle_forces):
    """The input speed is the nut's speed through the screw's lead and the ratio, |lambda_dot|
    2 pi / lead N; the GP 42 C's 8000 rpm is order 203116's (a maker's figure) and its siblings'
    by assumption, said in the check; a GP 22 C has none: not checked, and said so. An RE 25 on
    an R12-05 turns the input of a GP 42 C past 8000 rpm from 4.33:1 on (8024 rpm, #22)."""
    params, _, forces = cycle_forces
    motor, screw = CATALOG.motor("RE25-118752-24V"), CATALOG.screw("R12-05")
    heads = [CATALOG.gearhead(i) for i in ("GP42C-203116", "GP42C-203114", "GP22C-143974")]
    sizings = screen_all([Candidate(motor, screw, gearhead=head, unconfirmed=True) for head in heads], params,
                         screening_forces(forces), Thresholds(holding_required=False))
    nut = np.max(np.abs(forces.lambda_dot))
    for sizing, head in zip(sizings, heads, strict=True):
        speed = nut * 2 * math.pi / screw.lead * head.ratio
        assert sizing.worst.peak_speed == pytest.approx(speed, rel=1e-9)
        check = next((c for c in sizing.checks if c.check.startswith("gearhead input speed")), None)
        if head.name.startswith("GP22C"):
            assert check is None
            (note,) = [u for u in sizing.unchecked if u.check == "gearhead input speed"]
            assert "GP22C-143974" in note.describe() and "not checked" in note.describe()
            continue
        assert check.limit_maker == pytest.approx(8000 * RPM) and not check.passed  # past 8000 rpm
        assert speed > 8000 * RPM and (head.ratio > 5 or speed < 8050 * RPM)  # 4.33:1 just past it
        assert ("assumed" in check.check) == (head.name != "GP42C-203116")


def test_an_unconfirmed_pick_is_never_plainly_recommended(cycle_forces, tmp_path):
    """The report's verdict on an unconfirmed pair says so (from a screening, no co-simulation:
    the verdict's words, not its figures, are checked here)."""
    params, duty, forces = cycle_forces
    candidate = Candidate(CATALOG.motor("RE25-118752-24V"), CATALOG.screw("R12-05"),
                          gearhead=CATALOG.gearhead("GP42C-203117"), unconfirmed=True)
    thresholds = Thresholds(holding_required=False)
    sizing = screen_all([candidate], params, screening_forces(forces), thresholds)[0]
    selection = Selection(trajectory=duty.trajectory, duty=DutyCycle(duty.trajectory), forces=forces,
                          thresholds=thresholds, objective="size", screened=(sizing,), confirmed={}, undesignable={},
                          recommended=sizing, by_objective=(candidate.label,),
                          loads=RobotLoads.along(params, forces.lambda_))
    page = render_report(selection)
    assert f"Recommended, unconfirmed: {candidate.label}" in page and "Recommended: " not in page
    assert "does not list the GP42C-203117 with the RE25-118752-24V" in page


def test_a_users_combination_table_adds_or_replaces_and_bad_entries_are_refused(tmp_path):
    """[combinations.<motor family>] in a user's catalog: a DCX table of one's own (maxon's was not
    found) makes its pairs listed; a list that is not one is refused, naming the file, the entry
    and the key, at the command line in one line with exit status 2."""
    from test_hostile_input import pupu3, refused

    mine = tmp_path / "mine.toml"
    mine.write_text("[combinations.DCX22L]\ngearheads = ['GP22C']\nsource = 'my maxon quote'\n")
    catalog = load_catalog(mine)
    assert catalog.listed("DCX22L-GB-KL-36V", "GP22C-143971") and not CATALOG.listed("DCX22L-GB-KL-36V", "GP22C-143971")
    mine.write_text("[combinations.RE25]\ngearheads = 'GP32C'\n")
    line = refused(pupu3("size", "--catalog", str(mine), "--gearheads", "all", "--out", str(tmp_path / "out")),
                   str(mine), "[combinations.RE25]", "gearheads must be a list of gearhead families")
    assert "GP32C" in line and not (tmp_path / "out").exists()
