"""The FMUs under hostile FMI call sequences, as a C host would make them (issue #10).

Every sequence runs in a process of its own (tests/fmi_sequences.py), so that a crash of the
host fails the test instead of the session. Logging is off in each: the messages asserted on
reach the host anyway. Statuses: 0 OK, 2 discard, 3 error.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from pupu3_model import RobotParameters

HERE = Path(__file__).resolve().parent
OK, DISCARD, ERROR = 0, 2, 3


def run(fmu: Path, sequence: str, *extra: str) -> dict:
    done = subprocess.run([sys.executable, str(HERE / "fmi_sequences.py"), str(fmu), sequence, *extra],
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, f"the host process ended with {done.returncode}: {done.stderr[-2000:]}"
    return json.loads(done.stdout.splitlines()[-1])


@pytest.fixture(scope="module", params=["python", "native"])
def inverse(request, fmu_dir, native_fmu_dir):
    """The inverse-dynamics FMU as pythonfmu builds it and as the native build does (FMI 2.0):
    the same refusals."""
    folder = fmu_dir if request.param == "python" else native_fmu_dir / "fmi2"
    return folder / "PUPU3InverseDynamics.fmu"


@pytest.fixture(scope="module", params=["python", "native"])
def drive(request, fmu_dir, native_fmu_dir):
    """The drive FMU of both builds (FMI 2.0): the same refusals."""
    return (fmu_dir if request.param == "python" else native_fmu_dir / "fmi2") / "LeadScrewDrive.fmu"


def test_an_absurd_parameter_is_refused_at_initialization_and_can_be_corrected(inverse):
    out = run(inverse, "inverse_param_mp_huge")
    assert out["exit_bad"] == ERROR
    assert any("mp" in m and "1e+308" in m for m in out["log_bad"])
    assert out["exit_fixed"] == OK and out["step"] == OK
    status, (f10, mp) = out["get"]
    assert status == OK and mp == 4.0 and math.isfinite(f10) and 0.0 < f10 < 100.0


def test_a_nan_parameter_is_refused_when_set_and_the_old_value_stays(inverse):
    out = run(inverse, "inverse_param_nan")
    assert out["set"] == ERROR and "l2 must be finite" in out["log"][0]
    assert out["get"] == [OK, [RobotParameters().l2]] and out["exit"] == OK


def test_an_absurd_input_is_discarded_never_nan_and_the_instance_recovers(inverse):
    out = run(inverse, "inverse_input_az_huge")
    good = out["good"][1][0]
    assert out["get"][0] == DISCARD and out["get"][1][0] == good  # the last valid outputs, never NaN
    assert out["step"] == DISCARD and out["last_successful"] == pytest.approx(1e-3)
    assert out["terminated"] == [OK, True]  # so a standard master ends the run instead of retrying forever
    assert any("az" in m and "10000 m/s2" in m and "t = 0.001 s" in m for m in out["log"])
    assert out["step_again"] == OK and out["terminated_after"] == [OK, False]
    assert out["get_after"] == [OK, [good]]


def test_a_pose_at_the_workspace_boundary_crossing_it_is_refused(inverse):
    from test_errors import _boundary_pose

    pose = _boundary_pose(RobotParameters())
    out = run(inverse, "inverse_boundary_velocity", json.dumps(list(pose)))
    assert out["get"][0] == DISCARD and out["step"] == DISCARD
    assert all(abs(v) < 1e3 for v in out["get"][1])  # nothing of order 1e13 N or km/s
    assert any("SingularityError" in m and "condition number" in m for m in out["log"])
    assert all(m.count("t = ") == 1 for m in out["log"])


def test_step_sizes_and_communication_points_are_checked(inverse):
    out = run(inverse, "inverse_step_sizes")
    assert [out[h] for h in ("0", "-0.001", "nan", "inf")] == [ERROR] * 4
    assert out["wrong_time"] == ERROR and out["nan_time"] == ERROR and out["replayed"] == ERROR
    assert out["good"] == OK and out["next"] == OK
    assert "step size must be a positive number, got -0.001" in out["log"][1]
    assert "communication point 5 s is not the instance's time 0 s" in out["log"][4]


def test_calls_out_of_sequence_are_refused_before_the_model(inverse):
    out = run(inverse, "inverse_call_sequence")
    for key in ("step_first", "get_first", "exit_first", "unknown_category", "unknown_vr", "set_unknown_vr",
                "set_fixed_parameter", "enter_again", "step_after_terminate"):
        assert out[key] == ERROR, key
    assert out["step"] == OK and out["terminate"] == OK
    assert any("illegal call sequence" in m and "'instantiated'" in m for m in out["log"])
    assert any("mp is fixed once initialization is over" in m for m in out["log"])


def test_errors_reach_the_host_with_logging_off(inverse):
    log = run(inverse, "inverse_logging")["log"]
    assert [(m["status"], m["category"]) for m in log] == [(DISCARD, "logStatusDiscard")]
    assert "leg A cannot reach" in log[0]["message"]
    assert log[0]["message"].count("t = ") == 1  # the model's error names its time; the FMU does not again


def test_fmpys_own_master_ends_a_run_whose_input_leaves_the_workspace(inverse):
    out = run(inverse, "simulate_until_discard")
    assert out == {"end": 0.5, "finite": True}


def test_the_drive_refuses_absurd_inputs_and_stays_finite(drive):
    out = run(drive, "drive_huge_force")
    for value in ("1e8", "1e12", "-1e8"):
        assert out[value] == {"set": ERROR, "step": OK}, value  # refused: the drive steps on its old inputs
    assert out["u_1e300"] == ERROR and out["u_nan"] == ERROR
    assert out["get"] == [OK, [0.0, 0.0, 0.0, 25.0]]  # at rest, ambient: nothing NaN
    assert out["valid"] == OK and out["valid_step"] == OK
    status, (position, current, power, temperature) = out["valid_get"]
    assert status == OK and position > 0.0 and current > 0.0 and power == pytest.approx(10.0 * current)
    assert 25.0 < temperature < 26.0
    assert "f_load = 100000000" in out["log"][0] and "N is beyond 12000 N (the static load rating" in out["log"][0]
    assert "u = 1e+300 V is beyond 480 V" in out["log"][3] and "u is not finite" in out["log"][4]


def test_the_drive_refuses_step_sizes_that_are_not_positive(drive):
    out = run(drive, "drive_step_sizes")
    assert [out[h] for h in ("0", "-0.001", "nan")] == [ERROR] * 3
    assert out["lambda"] == [OK, [0.0]] and out["good"] == OK


def test_the_drive_recovers_from_a_corrected_parameter(drive):
    out = run(drive, "drive_parameter_recovery")
    assert out["exit_bad"] == ERROR and out["get_bad"] == ERROR  # no 0 degC with fmi2OK
    assert "efficiency must lie in (0, 1], got 1.5" in out["log_bad"][0]
    assert out["exit_fixed"] == OK and out["step"] == OK
    status, (position, temperature) = out["get"]
    assert status == OK and position > 0.0 and temperature == pytest.approx(25.0, abs=0.01)


def test_a_coupling_step_that_is_not_positive_is_refused(drive):
    out = run(drive, "drive_coupling_step")
    assert out["exit_bad"] == ERROR and "coupling_step must lie in (0, 3600] s" in out["log_bad"][0]
    assert out["exit_fixed"] == OK and out["step"] == OK
    for when in ("before", "after"):
        status, (next_acc, per_volt, per_newton) = out[when]
        assert status == OK and math.isfinite(next_acc) and per_newton < 0.0 < per_volt, when


def test_an_input_the_parameters_could_not_check_is_refused_at_initialization(drive):
    out = run(drive, "drive_initial_input")
    assert out["set_input"] == OK  # the parameters were invalid: only finiteness could be checked
    assert out["exit_bad"] == ERROR
    assert any("f_load = 1" in m and "beyond 12000 N (the static load rating" in m for m in out["log"])
    assert out["set_fixed"] == OK and out["exit_fixed"] == OK and out["step"] == OK


def test_a_back_driven_runaway_is_refused_before_the_model_loses_meaning(drive):
    out = run(drive, "drive_runaway")
    assert out["last"] == DISCARD and 10 < out["steps"] < 3000
    status, (nut_speed, temperature) = out["get"]
    assert status == OK and temperature <= 1000.0 and abs(nut_speed) <= 100.0
    assert "the winding would reach" in out["log"][0] or "the nut would run at" in out["log"][0]


@pytest.mark.parametrize("build", ["python", "native"])
def test_the_mechanics_fmu_discards_coupling_inputs_it_cannot_solve_with(fmu_dir, native_fmu_dir, build):
    folder = fmu_dir if build == "python" else native_fmu_dir / "fmi2"
    out = run(folder / "PUPU3Mechanics.fmu", "mechanics_bad_coupling")
    status, (f_load, bias) = out["zero"]
    assert status == OK and f_load == bias  # drives that cannot be pushed and carry nothing: h
    assert out["coupled"][0] == OK and out["coupled"][1][0] != f_load
    assert out["nan"][0] == DISCARD and out["nan"][1] == out["coupled"][1]  # the last valid forces, not NaN
    assert out["recovered"] == out["coupled"]
    assert any("f_load_A would not be finite" in m for m in out["log"])


def test_the_mechanics_fmu_discards_nuts_no_pose_can_take_and_recovers(fmu_dir):
    out = run(fmu_dir / "PUPU3Mechanics.fmu", "mechanics_bad_nuts")
    assert out["get"][0] == DISCARD and out["get"][1] == out["first"][1][:1] + out["first"][1][2:]
    assert out["step"] == DISCARD and out["get_after_discard"][0] == OK
    assert out["recovered_step"] == OK and out["recovered"][1] == out["get"][1]
    assert "no platform pose has lambda = (0.35, -0.3, 0.1) m" in out["log"][0]


@pytest.fixture(scope="module", params=["python", "native"])
def every_fmu(request, fmu_dir, native_fmu_dir):
    """Each of the three FMUs of both builds (FMI 2.0)."""
    folder = fmu_dir if request.param == "python" else native_fmu_dir / "fmi2"
    return [folder / f"{name}.fmu" for name in ("PUPU3InverseDynamics", "PUPU3Mechanics", "LeadScrewDrive")]


def test_an_instance_with_another_guid_is_refused(every_fmu):
    for fmu in every_fmu:
        out = run(fmu, "wrong_guid")
        assert out["made"] is False, fmu.name
        assert any("{00000000-0000-0000-0000-000000000000}" in m and out["guid"] in m for m in out["log"]), out["log"]


def test_a_value_reference_the_description_does_not_declare_is_an_error(every_fmu):
    for fmu in every_fmu:
        out = run(fmu, "undeclared_references")
        assert (out["get_after"], out["get_far"], out["set_after"]) == (ERROR, ERROR, ERROR), fmu.name
        assert any(f"value reference {out['after']} is not a variable" in m for m in out["log"]), out["log"]
