"""pupu3 size --samples: the verdict with its odds, on a short cycle with few samples."""

from __future__ import annotations

import csv
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motor_models import load_catalog
from motor_models.tolerances import Tolerances
from pupu3.report.sizing_report import write_selection
from pupu3.sizing import Candidate, select
from pupu3.sizing import montecarlo as mc
from pupu3.sizing.montecarlo import run_odds
from pupu3_model import RobotParameters
from pupu3_model.cycles import named_motion
from pupu3_model.errors import DriveError

DT = 2e-3
CYCLE = """[cycle]
name = "short lift"

[[cycle.segment]]
move_to = [0.0, 0.0, 0.38]
duration = 0.3
profile = "quintic"

[[cycle.segment]]
move_to = [0.0, 0.0, 0.4]
duration = 0.3
profile = "quintic"
"""
"""A 0.6 s lift and return that the RE 30 on the self-locking Tr12x3 under an EPOS4 passes."""
DRIVE = ("--motors", "RE30-48V", "--screws", "Tr12x3", "--amplifiers", "EPOS4-50-5", "--dt", str(DT))


@pytest.fixture(scope="module")
def cycle_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("odds") / "short.toml"
    path.write_text(CYCLE)
    return path


@pytest.fixture(scope="module")
def nominal(cycle_file):
    """The nominal verdict of the one candidate, co-simulated through the default path (the native
    FMUs where there is a compiler: the ensemble's kernels are their very functions)."""
    catalog = load_catalog(None)
    params = RobotParameters()
    duty = named_motion(str(cycle_file), params, DT)
    candidate = Candidate(catalog.motor("RE30-48V"), catalog.screw("Tr12x3"), amplifier=catalog.amplifier("EPOS4-50-5"))
    selection = select(params, duty, [candidate], dt=DT, confirm=1, progress=False)
    assert list(selection.confirmed) == [candidate.label] and selection.recommended is not None
    return params, selection


def only(figure: str, spread: float) -> Tolerances:
    """The default tolerances with every spread zero but ``figure``'s."""
    entries = Tolerances.default().zero().entries
    return Tolerances(tuple(dataclasses.replace(e, spread=spread) if e.figure == figure else e for e in entries))


@pytest.fixture(scope="module")
def torque_constant_odds(nominal):
    params, selection = nominal
    return run_odds(selection, params, only("torque_constant", 0.1), 6, seed=11, required=0.5, dt=DT, progress=False)


def test_with_every_spread_zero_every_sample_is_the_nominal_co_simulation(nominal):
    params, selection = nominal
    odds = run_odds(selection, params, Tolerances.default().zero(), 5, seed=3, required=0.5, dt=DT, progress=False)
    (finalist,) = odds.finalists
    sizing = selection.confirmed[finalist.candidate].sizing
    assert np.all(odds.deviations == 0.0)
    for k in range(odds.samples):  # exactly: the same plant, the same loops, the same numbers
        assert list(finalist.margins[k]) == [c.margin for c in sizing.checks]
        assert list(finalist.values[k]) == [c.value for c in sizing.checks]
    assert finalist.odds.probability == 1.0 and all(c.margin_p5 == c.margin_nominal for c in finalist.checks)
    assert all(r.rank_correlation == 0.0 for c in finalist.checks for r in c.sensitivity)
    assert odds.recommended == finalist.candidate


def test_a_torque_constant_spread_moves_only_its_sensitivity_and_a_lower_one_draws_more_current(
        torque_constant_odds):
    odds = torque_constant_odds
    (finalist,) = odds.finalists
    column = odds.figures.index("torque_constant")
    kt = odds.deviations[:, column]
    assert np.ptp(kt) > 0.05 and np.all(np.delete(odds.deviations, column, axis=1) == 0.0)
    for check in finalist.checks:  # no other figure varies: no other figure moves a margin
        assert all(r.rank_correlation == 0.0 for r in check.sensitivity if r.figure != "torque_constant")
    j = finalist.check_keys().index("amplifier_peak_current")
    peak_current = finalist.values[:, j]
    # the same torque through a weaker motor takes more current: the lowest k, the highest peak current
    assert np.argmax(peak_current) == np.argmin(kt) and np.argmin(peak_current) == np.argmax(kt)
    rho = next(r.rank_correlation for r in finalist.checks[j].sensitivity if r.figure == "torque_constant")
    assert rho > 0.9  # a larger k, a larger margin
    assert finalist.checks[j].worst_case.sample == int(np.argmin(kt))


def test_a_payload_range_is_carried_by_the_robot_of_each_sample(nominal):
    params, selection = nominal
    tolerances = Tolerances.default().zero().with_payload_range(0.0, 1.0)
    odds = run_odds(selection, params, tolerances, 5, seed=2, required=0.5, dt=DT, progress=False)
    (finalist,) = odds.finalists
    payload = odds.deviations[:, odds.figures.index("payload")]
    assert np.all((payload >= 0.0) & (payload <= 1.0)) and np.ptp(payload) > 0.3
    assert [robot.mp for _, robot in finalist.sampled] == pytest.approx(params.mp + payload, rel=1e-15)
    j = finalist.check_keys().index("inertia_ratio")
    # the nut carries the heavier platform: its reflected inertia, and so the ratio, grow with the payload
    rho = next(r.rank_correlation for r in finalist.checks[j].sensitivity if r.figure == "payload")
    assert rho == pytest.approx(-1.0) and np.argmax(finalist.values[:, j]) == np.argmax(payload)


def test_the_samples_are_reproducible_from_the_seed(nominal, torque_constant_odds):
    params, selection = nominal
    again = run_odds(selection, params, only("torque_constant", 0.1), 6, seed=11, required=0.5, dt=DT, progress=False)
    assert np.array_equal(again.deviations, torque_constant_odds.deviations)
    assert np.array_equal(again.finalists[0].margins, torque_constant_odds.finalists[0].margins)
    other = mc.draw(only("torque_constant", 0.1), 6, seed=12, method="lhs")
    assert not np.array_equal(other, torque_constant_odds.deviations)


def test_a_case_that_cannot_run_fails_every_check_and_leaves_no_nan_in_the_files(nominal, tmp_path, monkeypatch):
    params, selection = nominal
    real = mc.run_ensemble

    def second_fails(cases, trajectory, progress=None):
        for k, result in enumerate(real(cases, trajectory, progress)):
            yield DriveError("the drive stalled (a test's)") if k == 1 else result

    monkeypatch.setattr(mc, "run_ensemble", second_fails)
    odds = run_odds(selection, params, only("torque_constant", 0.1), 5, seed=1, required=0.5, dt=DT, progress=False)
    (finalist,) = odds.finalists
    assert not finalist.passed[1] and "stalled" in finalist.failures[1] and np.all(np.isnan(finalist.margins[1]))
    assert finalist.samples_run == 4 and finalist.worst_sample == 1
    assert all(c.worst_case.sample == 1 and c.worst_case.margin is None for c in finalist.checks)
    write_selection(selection, tmp_path, None, odds)
    summary = json.loads((tmp_path / "summary.json").read_text())  # write_json refuses NaN: it wrote none
    assert summary["odds"]["finalists"][0]["samples_run"] == 4
    rows = list(csv.DictReader((tmp_path / "samples.csv").open()))
    assert rows[1]["passed"] == "False" and "stalled" in rows[1]["failure"] and rows[1]["margin_rms_torque"] == ""
    assert "nan" not in (tmp_path / "samples.csv").read_text().lower()


def test_without_samples_nothing_changes(nominal, tmp_path):
    _, selection = nominal
    write_selection(selection, tmp_path)
    assert "odds" not in json.loads((tmp_path / "summary.json").read_text())
    assert not (tmp_path / "samples.csv").exists() and not (tmp_path / "worst").exists()
    assert "verdict with its odds" not in (tmp_path / "report.html").read_text()


def pupu3(*arguments: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pupu3", *arguments], capture_output=True, text=True, check=False,
                          cwd=cwd)


@pytest.mark.parametrize(("arguments", "words"), [
    (("--samples", "0"), "at least 1"),
    (("--samples", "100001"), "at most 100000"),
    (("--samples", "300", "--confidence", "1"), "probability in (0, 1)"),
    (("--samples", "10"), "needs at least 299 samples"),
    (("--samples", "300", "--tolerances", "{missing}"), "missing.toml"),
    (("--samples", "300", "--tolerances", "{garbage}"), "garbage.toml"),
    (("--seed", "4"), "--seed is for --samples"),
])
def test_the_odds_options_refuse_mistakes_before_any_work(cycle_file, tmp_path, arguments, words):
    (tmp_path / "garbage.toml").write_text("this is = = not TOML\n")
    given = [a.format(missing=tmp_path / "missing.toml", garbage=tmp_path / "garbage.toml") for a in arguments]
    out = tmp_path / "out"
    done = pupu3("size", "--cycle", str(cycle_file), *DRIVE, *given, "--out", str(out))
    assert done.returncode == 2, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and done.stderr.startswith("pupu3: error:"), done.stderr
    assert words in done.stderr and "Traceback" not in done.stderr
    assert not out.exists()


def test_a_failure_after_the_samples_leaves_none_of_their_files(nominal, torque_constant_odds, tmp_path,
                                                                monkeypatch):
    from pupu3.io import all_or_nothing
    from pupu3.report import sizing_report

    def no_disk(*args, **kwargs):
        raise OSError(28, "No space left on device", str(tmp_path / "out" / "report.html"))

    monkeypatch.setattr(sizing_report, "render_report", no_disk)  # after the tables and the rerun files
    out = tmp_path / "out"
    with pytest.raises(OSError, match="No space"), all_or_nothing():  # as pupu3 size writes its files
        write_selection(nominal[1], out, None, torque_constant_odds)
    assert not out.exists()


@pytest.mark.parametrize(("arguments", "words"), [
    (("--gear-efficiency", "1.2"), "must be a fraction in (0, 1]"),
    (("--controller-motor", "NOPE"), "unknown motor 'NOPE'"),
])
def test_cosim_refuses_a_bad_commissioned_drive(tmp_path, arguments, words):
    out = tmp_path / "out"
    done = pupu3("cosim", "--example", "vertical", "--backend", "python", *arguments, "--out", str(out))
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1 and words in done.stderr, done.stderr
    assert not out.exists()


@pytest.fixture(scope="module")
def cli_run(cycle_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("odds-cli") / "odds"
    done = pupu3("size", "--cycle", str(cycle_file), *DRIVE, "--samples", "6", "--seed", "5", "--confidence", "0.5",
                 "--out", str(out), cwd=out.parent)
    assert done.returncode in (0, 3), done.stderr
    return out, done


def test_the_summary_and_the_tables_agree(cli_run):
    import pyarrow.parquet as pq

    out, done = cli_run
    odds = json.loads((out / "summary.json").read_text())["odds"]
    assert (odds["samples"], odds["seed"], odds["sampling"], odds["required"]) == (6, 5, "lhs", 0.5)
    assert {"figure", "spread", "assumed"} <= set(odds["tolerances"][0])
    table = pq.read_table(out / "samples.parquet").to_pylist()
    with (out / "samples.csv").open() as handle:
        text = list(csv.DictReader(handle))
    assert len(table) == len(text) == 6 * len(odds["finalists"])
    for row, line in zip(table, text, strict=True):  # the same numbers in both files
        assert {k: "" if v is None else str(v) for k, v in row.items()} == line
    for finalist in odds["finalists"]:
        rows = [r for r in table if r["candidate"] == finalist["candidate"]]
        assert [r["sample"] for r in rows] == list(range(6))
        assert finalist["odds"]["probability"] == pytest.approx(np.mean([r["passed"] for r in rows]))
        for check in finalist["checks"]:
            margins = np.array([r[f"margin_{check['check_key']}"] for r in rows])
            assert check["margin_p5"] == pytest.approx(np.percentile(margins, 5.0), rel=1e-12)
            assert check["worst_case"]["margin"] == min(margins)
            assert margins[check["worst_case"]["sample"]] == min(margins)
            assert check["odds"]["probability_low"] <= check["odds"]["probability"] <= check["odds"]["probability_high"]
    if done.returncode == 0:
        assert odds["recommended"] in done.stdout
    report = (out / "report.html").read_text()
    assert "The verdict with its odds" in report and "assumed" in report.lower()


def test_the_worst_case_reruns_with_pupu3_cosim_to_the_same_figure(cli_run):
    import pyarrow.parquet as pq

    out, _ = cli_run
    odds = json.loads((out / "summary.json").read_text())["odds"]
    finalist = odds["finalists"][0]
    rerun = next(r for r in finalist["reruns"] if r["sample"] == finalist["worst_sample"])
    assert all(Path(out.parent, path).exists() for path in rerun["rerun_files"])
    done = pupu3(*rerun["rerun_command"][1:], cwd=out.parent)
    assert done.returncode == 0, done.stderr
    run = json.loads((out.parent / rerun["rerun_command"][-1] / "summary.json").read_text())
    peak = max(leg["peak_current"] for leg in run["legs"].values())
    check = next(c for c in finalist["checks"] if c["check_key"] == "amplifier_peak_current")
    row = next(r for r in pq.read_table(out / "samples.parquet").to_pylist()
               if r["candidate"] == finalist["candidate"] and r["sample"] == rerun["sample"])
    assert 1.0 - peak / check["limit"] == pytest.approx(row["margin_amplifier_peak_current"], rel=1e-12, abs=1e-15)


@pytest.mark.browser
def test_the_odds_section_lays_out_at_1366_px(cli_run):
    from browser import layout_in_chromium

    out, _ = cli_run
    layout = layout_in_chromium(out / "report.html")
    assert layout["width"] <= 0 and not layout["wide"], layout["wide"][:5]
    assert not layout["scrolling"], layout["scrolling"]
    odds_images = [image for image in layout["images"] if image[0].startswith(("margins of", "what costs margin"))]
    assert len(odds_images) == 2
    for alt, natural_width, natural_height, width, height in odds_images:
        assert width / height == pytest.approx(natural_width / natural_height, rel=0.01), alt
        assert width <= natural_width + 1, alt


def test_the_report_s_recommendation_is_the_odds_one_when_they_are_asked_for(nominal):
    """With --samples the report's recommendation says what the odds decided: the finalist that
    shows the required probability, or that none does, though the nominal verdict passes."""
    from pupu3.report.sizing_report import render_report

    params, selection = nominal
    odds = run_odds(selection, params, Tolerances.default().zero(), 5, seed=3, required=0.5, dt=DT, progress=False)
    shown = render_report(selection, None, odds)
    head = shown[shown.index("<h2>Recommendation</h2>"):shown.index("The verdict with its odds")]
    assert f"Recommended with its odds: {odds.recommended}" in head and "Not recommended" not in head
    refused = render_report(selection, None, dataclasses.replace(odds, recommended=None))
    head = refused[refused.index("<h2>Recommendation</h2>"):refused.index("The verdict with its odds")]
    assert "Not recommended: no finalist passes every check with a probability of at least 0.5" in head
    assert "<b>Recommended" not in head and "passes in 100.0 % of them" in head
    plain = render_report(selection)  # without the odds: the nominal verdict's heading, as before
    assert f"<b>Recommended: {selection.recommended.candidate.label}</b>" in plain
