"""Screening many candidates at once: the vectorized figures against each candidate alone, the
coarse grid against the full one, and the thermal closed form's limits."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from motor_models import Gear, load_catalog
from motor_models.thermal import MAX_WINDING_TEMPERATURE, periodic_winding_temperature, periodic_winding_temperatures
from pupu3.sizing import Candidate, screen_all
from pupu3.sizing.figures import FIGURES
from pupu3.sizing.screening import screening_forces
from pupu3_model import builtin_cycle, inverse_dynamics

CATALOG = load_catalog(None)


def _mixed_candidates() -> list[Candidate]:
    """Every kind of column the screening batches: motors with and without thermal figures,
    ball and sliding screws (one with its nut's limits), direct and through gearheads, with and
    without an amplifier; each part built afresh, so that none is found by identity."""
    nut = dict(nut_length=0.024, max_pv=1e5, max_nut_pressure=1e9, max_sliding_speed=10.0)
    out = []
    for motor in ("RE30-48V", "RE35-30V", "DCX32L-GB-KL-48V"):
        for screw, changes in (("R12-05", {}), ("Tr12x3", {}), ("Tr12x3", nut), ("R16-10", {})):
            for gearhead in (None, "GP32C-166930"):
                for amplifier in (None, "EPOS4-50-5"):
                    out.append(Candidate(
                        CATALOG.motor(motor, **({"ambient_temperature": 40.0} if motor == "RE35-30V" else {})),
                        CATALOG.screw(screw, **changes), Gear(),
                        gearhead=None if gearhead is None else CATALOG.gearhead(gearhead),
                        amplifier=None if amplifier is None else CATALOG.amplifier(amplifier)))
    return out


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return a == pytest.approx(b, rel=1e-12, abs=1e-12)


def test_many_candidates_at_once_equal_each_alone(paper):
    """The batched screening (columns gathered from shared screw terms, one motor's drives in one
    set of arrays) gives every candidate exactly the figures and checks it gets when screened
    alone, in any order."""
    forces = screening_forces(inverse_dynamics(paper, builtin_cycle("vertical-cycle", paper, dt=1e-3).trajectory))
    candidates = _mixed_candidates()
    rng = np.random.default_rng(3)
    shuffled = [candidates[i] for i in rng.permutation(len(candidates))]
    together = {s.candidate.label + str(s.candidate.screw.max_pv): s for s in screen_all(shuffled, paper, forces)}
    for candidate in candidates:
        alone = screen_all([candidate], paper, forces)[0]
        batched = together[candidate.label + str(candidate.screw.max_pv)]
        for leg, figures in alone.legs.items():
            for name in FIGURES:
                assert _same(getattr(figures, name), getattr(batched.legs[leg], name)), (candidate.label, leg, name)
        assert [(c.check, c.passed) for c in alone.checks] == [(c.check, c.passed) for c in batched.checks]
        for a, b in zip(alone.checks, batched.checks, strict=True):  # a sum's rounding depends on the batch
            assert (a.value, a.limit) == pytest.approx((b.value, b.limit), rel=1e-12), a.check
        assert all(_same(a, b) for a, b in zip(dataclasses.astuple(alone.bus), dataclasses.astuple(batched.bus),
                                               strict=True))
    kinds = {(s.worst.temperature_winding_peak is None, s.worst.screw_life is None, s.check("peak_pv") is None,
              s.worst.peak_current_duration is None) for s in together.values()}
    assert len(kinds) >= 5  # the columns' missing figures come in every combination


@pytest.mark.parametrize("cycle", ["vertical-cycle", "horizontal-cycle"])
def test_screening_on_its_coarse_grid_gives_the_full_grids_verdicts(paper, cycle):
    """Screening's grid (every 10 ms, and each leg's peak samples) against the 1 ms grid for the
    catalog's motors on every screw, direct and through one gearhead: the same verdicts, the
    peaks within 0.1 %, the RMS figures within 0.5 % and the winding's rise within 1 %."""
    full = inverse_dynamics(paper, builtin_cycle(cycle, paper, dt=1e-3).trajectory)
    coarse = screening_forces(full)
    assert len(coarse.trajectory) < 0.12 * len(full.trajectory)
    amplifier = CATALOG.amplifier("EPOS4-50-5")
    candidates = [Candidate(CATALOG.motor(m), CATALOG.screw(s), gearhead=head, amplifier=amplifier)
                  for m in CATALOG.motor_ids() for s in CATALOG.screw_ids()
                  for head in (None, CATALOG.gearhead("GP32C-166930"))]
    exact, screened = screen_all(candidates, paper, full), screen_all(candidates, paper, coarse)
    assert [s.passed for s in exact] == [s.passed for s in screened]
    assert 0 < sum(s.passed for s in exact) < len(exact)
    for a, b in zip(exact, screened, strict=True):
        for name in ("peak_speed", "peak_axial_force"):  # peaks of the kept samples: exact
            assert getattr(b.worst, name) == pytest.approx(getattr(a.worst, name), rel=1e-12), name
        for name in ("peak_torque", "peak_voltage"):  # a mix of force, speed and acceleration: near a kept peak
            assert getattr(b.worst, name) == pytest.approx(getattr(a.worst, name), rel=1e-3), name
        for name in ("rms_torque", "rms_current", "rms_screw_torque"):
            assert getattr(b.worst, name) == pytest.approx(getattr(a.worst, name), rel=5e-3), name
        if a.worst.temperature_winding_peak is not None:
            ambient = a.candidate.motor.ambient_temperature
            assert b.worst.temperature_winding_peak - ambient == pytest.approx(
                a.worst.temperature_winding_peak - ambient, rel=1e-2)


def test_thermal_columns_equal_each_column_alone_and_a_runaway_is_reported_hot():
    """Many currents through one motor at once equal each alone; the resistance's fixed point in
    closed form equals iterating it; a current whose extra copper loss grows faster with the
    winding's temperature than the motor sheds it (alpha R_25 times the rise per ohm at least
    1) has no steady state and reads MAX_WINDING_TEMPERATURE, never NaN or a negative rise."""
    motor = CATALOG.motor("RE25-118752-24V")
    t = np.linspace(0.0, 4.0, 81)
    currents = np.column_stack([0.5 + 0.3 * np.sin(t), 1.2 * np.cos(t) ** 2, np.zeros_like(t)])
    together = periodic_winding_temperatures(motor, t, currents, dwell=1.0, dwell_currents=np.array([0.2, 0.0, 0.1]))
    for j, dwell_current in enumerate((0.2, 0.0, 0.1)):
        assert together[j] == pytest.approx(periodic_winding_temperature(motor, t, currents[:, j], 1.0, dwell_current),
                                            rel=1e-12)
    # a constant current: the periodic state is the DC steady state, x = R(amb + x) I^2 R_th with
    # R_th the two thermal resistances in series, so x = R(amb) I^2 R_th / (1 - alpha R_25 I^2 R_th)
    r_th = motor.r_th_winding_housing + motor.r_th_housing_ambient
    alpha, r_25 = motor.copper_temperature_coefficient, motor.resistance
    runaway_current = (alpha * r_25 * r_th) ** -0.5
    for current in (0.5, 1.0, 0.9 * runaway_current):
        per_ohm = current**2 * r_th
        rise = motor.resistance_at(motor.ambient_temperature) * per_ohm / (1 - alpha * r_25 * per_ohm)
        expected = min(motor.ambient_temperature + rise, MAX_WINDING_TEMPERATURE)
        assert periodic_winding_temperature(motor, t, np.full_like(t, current)) == pytest.approx(expected, rel=1e-9)
    for current in (1.001 * runaway_current, 40.0):  # no steady state: the winding would burn
        assert periodic_winding_temperature(motor, t, np.full_like(t, current)) == MAX_WINDING_TEMPERATURE
