"""The ensemble co-simulation (pupu3.cosim.ensemble): many cases stepped together through the
native models' kernels (fmu_src.native.vector), each equal to its own run."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from fmu_src.native.vector import kernels_available
from motor_models import load_screw
from motor_models.control_design import DesignError
from pupu3.cosim import CosimConfig, run_cosimulation
from pupu3.cosim.ensemble import EnsembleCase, kernels, run_ensemble
from pupu3_model import RobotParameters, Trajectory, WorkspaceError, example

pytestmark = pytest.mark.skipif(not kernels_available(), reason="the ensemble's kernels need a C compiler")

DT = 2e-3


@pytest.fixture(scope="module")
def motion() -> Trajectory:
    """The vertical example's first 0.8 s: it starts from rest and accelerates up."""
    whole = example("vertical", dt=DT)
    k = 401
    return Trajectory(whole.time[:k], whole.position[:k], whole.velocity[:k], whole.acceleration[:k],
                      name="vertical, first 0.8 s")


def _sampled(base: CosimConfig, params: RobotParameters, torque: float, resistance: float, efficiency: float,
             payload: float, ambient: float) -> EnsembleCase:
    """A plant with its figures off the catalog's, under the loops commissioned on the catalog's drive."""
    motor = dataclasses.replace(base.motor, torque_constant=base.motor.torque_constant * torque,
                                resistance=base.motor.resistance * resistance, ambient_temperature=ambient)
    screw = dataclasses.replace(base.screw, efficiency=base.screw.efficiency * efficiency,
                                back_efficiency=base.screw.back_efficiency * efficiency)
    config = dataclasses.replace(base, motor=motor, screw=screw, controller_drive=(base.motor, base.screw, base.gear),
                                 controller_params=params)
    return EnsembleCase(params.replace(mp=params.mp + payload), config)


@pytest.fixture(scope="module")
def sampled_cases() -> list[EnsembleCase]:
    params, base = RobotParameters(), CosimConfig(dt=DT)
    return [_sampled(base, params, 1.0, 1.0, 1.0, 0.0, 25.0),
            _sampled(base, params, 0.95, 1.07, 0.94, 1.5, 40.0),
            _sampled(base, params, 1.05, 0.93, 1.05, 0.5, 10.0),
            _sampled(base, params, 0.97, 1.02, 0.99, 3.0, 33.0)]


def _largest_difference(result, single) -> tuple[float, str]:
    assert result.columns.keys() == single.columns.keys()
    return max((float(np.max(np.abs(result.columns[name] - single.columns[name]))), name) for name in single.columns)


def test_each_case_equals_its_own_run(motion, sampled_cases):
    """Every column of every case within 1e-9 (newtons, amperes, metres, kelvin ...) of
    ``run_cosimulation`` with that case alone, the Python models without FMI; the summaries agree."""
    results = list(run_ensemble(sampled_cases, motion))
    assert len(results) == len(sampled_cases)
    for case, result in zip(sampled_cases, results, strict=True):
        single = run_cosimulation(case.params, motion, case.config, backend="python", progress=False)
        difference, where = _largest_difference(result, single)
        assert difference < 1e-9, f"{where} differs by {difference:.3g}"
        for leg, summary in result.summary.legs.items():
            assert dataclasses.asdict(summary) == pytest.approx(dataclasses.asdict(single.summary.legs[leg]), abs=1e-9)
    # the spreads matter: the cases are not copies of one another
    peaks = [r.summary.legs["A"].peak_current for r in results]
    assert max(peaks) - min(peaks) > 0.01


def test_each_case_is_the_native_fmus_run_to_the_last_bit(motion, sampled_cases):
    """Through the native FMUs (pupu3 cosim's default path) a case gives the ensemble's numbers
    exactly: the same functions on the same doubles. Only the platform's pose differs, in the
    last bits: the ensemble keeps the one the mechanics found at each step, the run solves the
    forward kinematics again afterwards."""
    from pupu3.fmi import native_available

    if not native_available():
        pytest.skip("no native FMUs here")
    case = sampled_cases[1]
    result = next(run_ensemble([case], motion))
    single = run_cosimulation(case.params, motion, case.config, backend="fmu", fmu="native", progress=False)
    for name in single.columns:
        if name in ("x", "y", "z"):
            assert np.max(np.abs(result.columns[name] - single.columns[name])) < 1e-15
        else:
            assert np.array_equal(result.columns[name], single.columns[name]), name


def test_cases_step_alike_in_any_grouping(motion, sampled_cases):
    """A case's result does not depend on the cases beside it, nor on the threads or the chunks."""
    together = list(run_ensemble(sampled_cases, motion, threads=2))
    apart = [next(run_ensemble([case], motion, threads=1)) for case in sampled_cases[::-1]][::-1]
    chunked = list(run_ensemble(sampled_cases, motion, chunk=3))
    for a, b, c in zip(together, apart, chunked, strict=True):
        for name in a.columns:
            assert np.array_equal(a.columns[name], b.columns[name]) and np.array_equal(a.columns[name],
                                                                                     c.columns[name]), name


def test_a_case_that_cannot_run_stops_alone(motion, sampled_cases):
    """A case whose loops cannot be designed, or whose robot cannot follow the reference, yields
    the error its own run raises, in its place; the others are unaffected."""
    good = sampled_cases[1]
    undesignable = dataclasses.replace(good, config=dataclasses.replace(good.config, crossover_hz=5000.0))
    bent = EnsembleCase(good.params.replace(max_joint_angle=0.05),
                        dataclasses.replace(good.config, controller_params=None))
    cases = [good, undesignable, bent, sampled_cases[2]]
    results = list(run_ensemble(cases, motion))
    for case, result in zip(cases, results, strict=True):
        try:
            single = run_cosimulation(case.params, motion, case.config, backend="python", progress=False)
        except (DesignError, WorkspaceError) as error:
            assert type(result) is type(error), (result, error)
            continue
        assert _largest_difference(result, single)[0] < 1e-9
    assert isinstance(results[1], DesignError) and isinstance(results[2], WorkspaceError)


def test_cases_the_kernels_do_not_take_run_alone_in_order(motion, sampled_cases):
    """A voltage-mode case and a robot with its own inertia tensors run through run_cosimulation,
    in their places."""
    params = RobotParameters()
    voltage = EnsembleCase(params, CosimConfig(dt=DT, control="voltage"))
    tensors = EnsembleCase(params.replace(J3=((0.02, 0.0, 0.0), (0.0, 0.02, 0.0), (0.0, 0.0, 0.001))),
                           CosimConfig(dt=DT))
    cases = [sampled_cases[0], voltage, tensors, sampled_cases[3]]
    for case, result in zip(cases, run_ensemble(cases, motion), strict=True):
        single = run_cosimulation(case.params, motion, case.config, backend="python", progress=False)
        assert _largest_difference(result, single)[0] < 1e-9


def test_cases_share_one_step(motion):
    cases = [EnsembleCase(RobotParameters(), CosimConfig(dt=DT)), EnsembleCase(RobotParameters(), CosimConfig())]
    with pytest.raises(ValueError, match="share one step"):
        list(run_ensemble(cases, motion))


@pytest.mark.parametrize("role", ["step_start", "step_end", "coupling", "piece", "mechanics", "inverse_dynamics"])
def test_kernels_compute_what_casadi_computes(role):
    """Each kernel gives, lane by lane, exactly CasADi's own evaluation of the native model's
    function (the same operations on the same doubles), on random arguments and a real screw."""
    from pupu3.cosim.ensemble import _models

    drive, mechanics, inverse = _models()
    function = {"mechanics": mechanics.evaluate, "inverse_dynamics": inverse.evaluate}.get(role) or getattr(drive, role)
    library = kernels()
    rng = np.random.default_rng(7)
    lanes = 16
    arguments = [np.ascontiguousarray(rng.normal(size=(function.nnz_in(i), lanes))) for i in range(function.n_in())]
    if role not in ("mechanics", "inverse_dynamics"):  # a real drive's figures: the physics' branches, not NaNs
        from motor_models import DEFAULT_MOTOR, Gear, load_motor
        from motor_models.quantities import drive_parameters

        values = drive_parameters(load_motor(DEFAULT_MOTOR), load_screw("R12-05"), Gear(), 0.01, DT)
        arguments[0] = np.ascontiguousarray(np.repeat(np.array(list(values.values()))[:, None], lanes, axis=1))
        arguments[2] = np.ascontiguousarray(np.abs(arguments[2]))
    results = library.call(role, *arguments)
    for lane in range(lanes):
        expected = function.call([ca.DM(a[:, lane]) for a in arguments])
        for got, want in zip(results, expected, strict=True):
            got, want = got[:, lane], np.array(want, dtype=float).ravel()
            same = (got == want) | (np.isnan(got) & np.isnan(want))
            assert same.all(), f"{role}: lane {lane} differs at {np.flatnonzero(~same)}"


def test_a_sweep_on_the_ensemble_gives_each_case_s_own_row():
    """Cases of one motion co-simulated as one ensemble (the sweep's default) give the rows the
    same cases give run one by one in Python, to rounding, in the grid's order; a motion apart
    (another duration) is its own ensemble."""
    from pupu3.sweep import SweepConfig, run_cases

    grid = dict(motors=("RE30-268214-24V", "RE30-48V"), screws=("R12-05",), payloads=(0.0, 2.0),
                trajectories=("vertical",), durations=(1.5, 2.0), dt=4e-3)
    together = run_cases(SweepConfig(**grid).cases(), SweepConfig(**grid))
    alone = run_cases(SweepConfig(**grid, backend="python").cases(), SweepConfig(**grid, backend="python"))
    assert len(together) == len(alone) == 8
    for a, b in zip(together, alone, strict=True):
        assert dataclasses.replace(a.inputs, case="") == dataclasses.replace(b.inputs, case="")  # ids name the backend
        assert a.failure == b.failure == ""
        assert (a.passed, a.failed_checks) == (b.passed, b.failed_checks)
        for name in ("rms_torque", "peak_torque", "peak_voltage", "peak_speed", "temperature_winding_peak"):
            assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-9, abs=1e-12), name


def test_without_a_place_for_its_kernels_the_ensemble_runs_its_cases_alone(motion, sampled_cases, tmp_path,
                                                                              monkeypatch):
    """A kernel folder that cannot be made (here a file's name) is said once as a warning, not a
    traceback, and the cases run one by one in Python, equal to their own runs."""
    import pupu3.cosim.ensemble as ensemble

    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    monkeypatch.setenv("PUPU3_KERNEL_DIR", str(blocker / "kernels"))
    ensemble.kernels.cache_clear()
    try:
        with pytest.warns(UserWarning, match="cannot be kept in .*one by one in Python"):
            (result,) = list(run_ensemble(sampled_cases[:1], motion))
    finally:
        ensemble.kernels.cache_clear()  # the session's kernels again for the tests after this one
    case = sampled_cases[0]
    single = run_cosimulation(case.params, motion, case.config, backend="python", progress=False)
    assert _largest_difference(result, single)[0] == 0.0
