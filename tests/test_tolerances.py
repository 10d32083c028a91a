"""Tolerances as data: the defaults and their sources, a user's file, sampling, and the sampled parts."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from motor_models import Catalog, Gear, load_motor, load_screw
from motor_models.tolerances import (
    TOLERANCE_FIGURES,
    Tolerance,
    Tolerances,
    apply,
    check_components,
    draw,
)
from pupu3_model import ParameterError, RobotParameters, TrajectoryError, read_cycle

ROOT = Path(__file__).resolve().parent.parent
PUBLISHED = {"screw_efficiency", "screw_friction_coefficient"}
"""The figures whose default spread a maker publishes (HIWIN's efficiency ranges, THK's and
Roton's friction coefficients); every other default is pupu3's assumption."""


def _uniform(tolerances: Tolerances) -> Tolerances:
    """The same figures, each uniform with a spread (for the stratification's test)."""
    return Tolerances(tuple(dataclasses.replace(e, distribution="uniform", spread=e.spread or 0.5)
                            for e in tolerances.entries))


def _parts():
    return load_motor("RE30-48V"), load_screw("R12-05"), Gear(), RobotParameters()


def _row(tolerances: Tolerances, **deviations: float) -> np.ndarray:
    row = np.zeros(len(tolerances.entries))
    for figure, value in deviations.items():
        row[tolerances.figures.index(figure)] = value
    return row


# ------------------------------------------------------------------------------ the defaults

def test_every_figure_has_a_default_with_a_source_and_only_the_unpublished_ones_are_assumed():
    tolerances = Tolerances.default()
    assert tolerances.figures == tuple(TOLERANCE_FIGURES)
    for entry in tolerances.entries:
        assert entry.source.strip(), entry.figure
        if entry.assumed:
            assert "assumption" in entry.source or entry.figure == "payload", entry
    assert {e.figure for e in tolerances.entries if not e.assumed} == PUBLISHED
    # the published spreads span the published ranges: HIWIN 0.85-0.95 around 0.90, THK mu 0.1-0.2 around 0.15
    efficiency = tolerances.entry("screw_efficiency")
    assert 0.90 * (1 - efficiency.spread) == pytest.approx(0.85, abs=0.001)
    assert 0.90 * (1 + efficiency.spread) == pytest.approx(0.95, abs=0.001)
    mu = tolerances.entry("screw_friction_coefficient")
    assert (0.15 * (1 - mu.spread), 0.15 * (1 + mu.spread)) == pytest.approx((0.10, 0.20), abs=1e-4)
    assert tolerances.entry("payload").spread == 0.0  # the payload is the application's to state


def test_the_defaults_draw_no_invalid_part_from_any_catalog_entry():
    catalog = Catalog()
    tolerances = Tolerances.default()
    motor, screw, gear, params = _parts()
    for motor_id in catalog.motor_ids():
        check_components(tolerances, catalog.motor(motor_id), screw, gear, params)
    for screw_id in catalog.screw_ids():
        check_components(tolerances, motor, catalog.screw(screw_id), gear, params)
    for gearhead_id in catalog.gearhead_ids():
        check_components(tolerances, motor, screw, catalog.gearhead(gearhead_id), params)


def test_a_spread_that_would_take_an_efficiency_past_one_is_refused_before_sampling():
    motor, screw, _, params = _parts()
    with pytest.raises(ParameterError, match=r"gear_efficiency at \+5 %.*efficiency must lie in \(0, 1\]"):
        check_components(Tolerances.default(), motor, screw, Gear(ratio=3.0, efficiency=0.97), params)
    with pytest.raises(ParameterError, match=r"payload at -5 kg.*mp must be a positive mass"):
        check_components(Tolerances((Tolerance("payload", "uniform", 5.0, False, "test", True),)), motor, screw,
                         Gear(), params)


# ----------------------------------------------------------------------------- a user's file

def test_a_users_file_overrides_some_figures_and_keys_and_keeps_the_rest(tmp_path):
    path = tmp_path / "tol.toml"
    path.write_text('[resistance]\nspread = 0.1\n\n[payload]\nspread = 0.5\nsource = "our scale"\n'
                    '\n[torque_constant]\nspread = 0\n')
    base = Tolerances.default()
    mine = Tolerances.from_toml(path)
    assert mine.figures == base.figures
    resistance = mine.entry("resistance")
    assert (resistance.spread, resistance.distribution) == (0.1, base.entry("resistance").distribution)
    assert resistance.source == str(path) and not resistance.assumed  # no longer the default's source
    assert mine.entry("payload").source == "our scale"
    assert mine.entry("coulomb_friction") == base.entry("coulomb_friction")
    deviations = draw(mine, 50, seed=3)
    assert np.all(deviations[:, mine.figures.index("torque_constant")] == 0.0)  # spread 0 switches it off
    assert np.abs(deviations[:, mine.figures.index("payload")]).max() <= 0.5


def test_every_mistake_of_a_file_is_reported_at_once_naming_file_table_and_key(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[resistance]\nspread = -0.1\n\n[gear_efficiency]\ndistribution = "gaussian"\n'
                    '\n[ambient_temperature]\nrelative = true\n')
    with pytest.raises(ParameterError) as caught:
        Tolerances.from_toml(path)
    problems = caught.value.problems
    assert len(problems) == 3, problems
    assert all(p.startswith(str(path)) for p in problems)
    assert "[resistance]: spread must be a fraction in [0, 1), got -0.1" in problems[0]
    assert "[gear_efficiency]: distribution must be one of uniform, triangular, normal, got 'gaussian'" in problems[1]
    assert "[ambient_temperature]: relative must be false" in problems[2]


def test_an_unknown_figure_or_key_is_refused_with_the_known_ones(tmp_path):
    path = tmp_path / "typo.toml"
    path.write_text('[torque_konstant]\nspread = 0.1\n\n[resistance]\nspred = 0.1\n')
    with pytest.raises(ParameterError) as caught:
        Tolerances.from_toml(path)
    first, second = caught.value.problems
    assert "unknown figure(s) 'torque_konstant'" in first and ", ".join(TOLERANCE_FIGURES) in first
    assert "[resistance]: unknown key(s) spred (known: distribution, spread, relative, source, assumed)" in second


@pytest.mark.parametrize(("figure", "spread"), [("resistance", 1.0), ("torque_constant", 1.5),
                                                ("ambient_temperature", 500.0), ("payload", math.inf)])
def test_a_spread_no_part_survives_is_refused_when_the_file_is_read(tmp_path, figure, spread):
    path = tmp_path / "wide.toml"
    path.write_text(f"[{figure}]\nspread = {'inf' if spread == math.inf else spread}\n")
    with pytest.raises(ParameterError, match=rf"\[{figure}\]: spread must be"):
        Tolerances.from_toml(path)


def test_the_example_file_reads_is_the_one_the_docs_show_and_changes_what_it_says():
    example = ROOT / "examples" / "tolerances.toml"
    mine = Tolerances.from_toml(example)
    assert mine.figures == tuple(TOLERANCE_FIGURES)
    docs = (ROOT / "docs" / "sizing.md").read_text()
    shown_block = docs[docs.index("**Your own tolerances.**"):].split("```toml\n", 1)[1].split("```", 1)[0]
    assert tomllib.loads(shown_block) == tomllib.loads(example.read_text())
    assert mine.entry("torque_constant").spread == 0.03 and mine.entry("coulomb_friction").spread == 0.0
    assert mine.entry("resistance").distribution == "normal" and mine.entry("resistance").source == str(example)
    assert mine.entry("screw_friction_coefficient").assumed


# ------------------------------------------------------------------------------------- draw

def test_draws_are_reproducible_from_the_seed_and_differ_between_seeds():
    tolerances = Tolerances.default()
    for method in ("lhs", "sobol"):
        first, again = draw(tolerances, 64, seed=7, method=method), draw(tolerances, 64, seed=7, method=method)
        assert first.shape == (64, len(TOLERANCE_FIGURES))
        np.testing.assert_array_equal(first, again)
        assert not np.array_equal(first, draw(tolerances, 64, seed=8, method=method))


@pytest.mark.parametrize("method", ["lhs", "sobol"])
def test_each_of_n_equal_strata_of_each_figure_holds_exactly_one_sample(method):
    tolerances = _uniform(Tolerances.default())
    n = 64  # a power of 2: Sobol's first 2^m points are balanced too
    deviations = draw(tolerances, n, seed=11, method=method)
    for j, entry in enumerate(tolerances.entries):
        strata = np.floor((deviations[:, j] - entry.low) / (entry.high - entry.low) * n).astype(int)
        assert sorted(strata) == list(range(n)), entry.figure


def test_no_distribution_draws_beyond_its_spread_and_a_normal_fills_it_as_a_normal_does():
    entries = tuple(Tolerance(figure, distribution, 0.2, True, "test", True)
                    for figure, distribution in (("torque_constant", "normal"), ("resistance", "uniform"),
                                                 ("coulomb_friction", "triangular")))
    deviations = draw(Tolerances(entries), 4000, seed=1)
    assert np.all(np.abs(deviations) <= 0.2)
    normal, uniform, triangular = deviations.T
    assert normal.std() == pytest.approx(0.2 / 3.0, rel=0.03)  # truncated at 3 sigma: 0.986 sigma
    assert uniform.std() == pytest.approx(0.2 / math.sqrt(3.0), rel=0.02)
    assert triangular.std() == pytest.approx(0.2 / math.sqrt(6.0), rel=0.02)
    assert np.abs(deviations.mean(axis=0)).max() < 0.002


def test_zero_spreads_draw_exact_zeros():
    deviations = draw(Tolerances.default().zero(), 20, seed=2, method="sobol")
    assert np.all(deviations == 0.0) and not np.signbit(deviations).any()


def test_draw_refuses_what_it_cannot_do():
    with pytest.raises(ParameterError, match="samples must be a whole number"):
        draw(Tolerances.default(), 0)
    with pytest.raises(ParameterError, match="method must be one of lhs, sobol"):
        draw(Tolerances.default(), 5, method="halton")


# ------------------------------------------------------------------------------------ apply

def test_a_row_of_zeros_gives_the_very_parts_and_a_deviation_exactly_its_figure():
    tolerances = Tolerances.default()
    parts = _parts()
    assert apply(tolerances, np.zeros(len(tolerances.entries)), *parts) == parts
    motor = parts[0]
    sampled = apply(tolerances, _row(tolerances, torque_constant=0.03, ambient_temperature=-2.5), *parts)[0]
    assert sampled.torque_constant == motor.torque_constant * 1.03
    assert sampled.ambient_temperature == motor.ambient_temperature - 2.5
    assert sampled.coulomb_friction == motor.coulomb_friction  # its own figure: k's spread leaves it
    assert sampled.resistance == motor.resistance


def test_a_figure_the_sheet_does_not_give_stays_unknown():
    tolerances = Tolerances.default()
    motor = load_motor("RE35-30V")  # no thermal data
    assert motor.r_th_winding_housing is None
    row = _row(tolerances, r_th_winding_housing=0.1, r_th_housing_ambient=-0.1, resistance=0.05)
    sampled = apply(tolerances, row, motor, load_screw("R12-05"), Gear(), RobotParameters())[0]
    assert sampled.r_th_winding_housing is None and sampled.r_th_housing_ambient is None
    assert sampled.resistance == motor.resistance * 1.05


def _closed_form(lead: float, pitch_diameter: float, efficiency: float, mu_factor: float) -> tuple[float, float]:
    """A sliding thread's efficiencies when its friction coefficient is ``mu_factor`` times what
    makes its forward efficiency ``efficiency``: tan(l) / tan(l + rho), tan(l - rho) / tan(l)."""
    lead_angle = math.atan2(lead, math.pi * pitch_diameter)
    rho = math.atan(math.tan(lead_angle) / efficiency) - lead_angle
    rho = math.atan(mu_factor * math.tan(rho))
    back = math.tan(lead_angle - rho) / math.tan(lead_angle)
    return math.tan(lead_angle) / math.tan(lead_angle + rho), max(back, 0.0)


def test_a_sliding_screws_friction_coefficient_moves_both_efficiencies_by_the_lead_angle():
    tolerances = Tolerances.default()
    motor, _, gear, params = _parts()
    tr = load_screw("Tr12x3")  # mu 0.15 (0.36); the catalogue: 0.46 at mu 0.10, 0.30 at 0.20
    for deviation, published in ((-1 / 3, 0.46), (1 / 3, 0.30)):
        screw = apply(tolerances, _row(tolerances, screw_friction_coefficient=deviation), motor, tr, gear, params)[1]
        expected = _closed_form(0.003, 0.012 - 0.0015, 0.36, 1.0 + deviation)
        assert (screw.efficiency, screw.back_efficiency) == pytest.approx(expected, rel=1e-12)
        assert screw.efficiency == pytest.approx(published, abs=0.005)
        assert screw.back_efficiency == 0.0 and screw.lowering_efficiency < 0.0  # still self-locking
    # a steep two-start thread is back-drivable: its back efficiency follows too
    steep = dataclasses.replace(tr, name="Tr12x6", lead=0.006, starts=2, efficiency=0.55, back_efficiency=0.3)
    screw = apply(tolerances, _row(tolerances, screw_friction_coefficient=0.2), motor, steep, gear, params)[1]
    forward, back = _closed_form(0.006, 0.012 - 0.003, 0.55, 1.2)
    assert 0.0 < back < forward < 0.55
    assert (screw.efficiency, screw.back_efficiency) == pytest.approx((forward, back), rel=1e-12)
    # and a ball screw ignores the sliding figure
    assert apply(tolerances, _row(tolerances, screw_friction_coefficient=0.2), *_parts())[1] == load_screw("R12-05")


def test_a_ball_screws_efficiency_moves_both_its_efficiencies_by_one_fraction():
    tolerances = Tolerances.default()
    ball = load_screw("R12-05")
    screw = apply(tolerances, _row(tolerances, screw_efficiency=-0.04), *_parts())[1]
    assert (screw.efficiency, screw.back_efficiency) == (ball.efficiency * 0.96, ball.back_efficiency * 0.96)
    assert screw.lead == ball.lead and screw.dynamic_load == ball.dynamic_load
    tr = apply(tolerances, _row(tolerances, screw_efficiency=-0.04), _parts()[0], load_screw("Tr12x3"), Gear(),
               RobotParameters())[1]
    assert tr == load_screw("Tr12x3")  # a sliding screw's spread is its friction's


def test_a_gearheads_efficiency_moves_and_a_lossless_coupling_stays_lossless():
    tolerances = Tolerances.default()
    motor, screw, _, params = _parts()
    gearhead = Catalog().gearhead(Catalog().gearhead_ids()[0])
    row = _row(tolerances, gear_efficiency=-0.05)
    assert apply(tolerances, row, motor, screw, gearhead, params)[2].efficiency == gearhead.efficiency * 0.95
    assert apply(tolerances, row, motor, screw, Gear(), params)[2] == Gear()


def test_a_payload_range_is_drawn_uniformly_within_it_and_added_to_the_platform():
    tolerances = Tolerances.default().with_payload_range(1.0, 3.0)
    deviations = draw(tolerances, 200, seed=5)
    payload = deviations[:, tolerances.figures.index("payload")]
    assert np.all((payload >= 1.0 - 1e-12) & (payload <= 3.0 + 1e-12))
    assert np.histogram(payload, bins=4, range=(1.0, 3.0))[0].tolist() == [50, 50, 50, 50]  # uniform strata
    motor, screw, gear, params = _parts()
    sampled = apply(tolerances, deviations[0], motor, screw, gear, params)[3]
    assert sampled.mp == params.mp + payload[0] and sampled.m1 == params.m1
    one = draw(Tolerances.default().with_payload_range(2.0, 2.0), 3, seed=1)[:, -1]
    assert np.all(one == 2.0)
    with pytest.raises(ParameterError, match="0 <= low <= high"):
        Tolerances.default().with_payload_range(3.0, 1.0)


def test_apply_refuses_a_row_of_the_wrong_length_and_names_the_sampled_figure_that_breaks_a_part():
    tolerances = Tolerances.default()
    with pytest.raises(ParameterError, match="one value per tolerance"):
        apply(tolerances, [0.0, 0.0], *_parts())
    wide = Tolerances((Tolerance("screw_efficiency", "uniform", 0.2, True, "test", True),))
    with pytest.raises(ParameterError, match=r"sampled screw R12-05 \(screw_efficiency \+15 %\).*efficiency"):
        apply(wide, [0.15], *_parts())


# ------------------------------------------------------------------- the duty cycle's payload

CYCLE = """
[cycle]
start = [0.0, 0.0, 0.4]
{extra}

[[cycle.segment]]
dwell = 0.5
"""


def test_a_duty_cycle_states_its_payload_range(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(CYCLE.format(extra="payload_range = [0, 2.5]"))
    cycle = read_cycle(path)
    assert cycle.payload_range == (0.0, 2.5)
    assert cycle.time_scaled(1.0).payload_range == (0.0, 2.5)
    path.write_text(CYCLE.format(extra=""))
    assert read_cycle(path).payload_range is None


@pytest.mark.parametrize(("value", "said"), [
    ("[-1, -2]", "low must be at least 0 kg, got -1; low must be at most high, got -1 and -2 kg"),
    ("[nan, true]", "low must be a finite mass [kg], got nan; high must be a finite mass [kg], got true"),
    ("[1]", "is not a range [low, high]"),
    ("[0, 1e6]", "high must be at most 100000 kg"),
])
def test_every_problem_of_a_payload_range_is_reported_at_once(tmp_path, value, said):
    path = tmp_path / "c.toml"
    path.write_text(CYCLE.format(extra=f"payload_range = {value}"))
    with pytest.raises(TrajectoryError, match="payload_range") as caught:
        read_cycle(path)
    assert str(caught.value).startswith(str(path)) and said in str(caught.value)
