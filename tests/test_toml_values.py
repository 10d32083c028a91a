"""Issue #25, kinds 2, 3 and 8: the numbers and fields of every TOML input, refused in words.

Kind 2: a value no float holds (an integer of 401 digits), a bool, a text, an array, a table,
NaN or an infinity where a number belongs, in a robot parameter file, a cycle file or a
catalog: refused by the one reader (``pupu3_model.files.number_problem``), naming the file and
the key, where an ``OverflowError`` traceback came before. Kind 3: every catalog figure within
plausibility bounds (docs/refusals.md), the same in the drive FMUs. Kind 8: every field of a
catalog entry validated (type, range, relations), every problem of a file at once, each naming
the file, the entry and the field. At the command line each ends with exit status 2 and one
line on stderr.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from test_hostile_input import pupu3, refused

from motor_models import Amplifier, DCMotor, Gear, Gearhead, LeadScrew, load_catalog, load_motor
from motor_models.components import AMPLIFIER_BOUNDS, GEARHEAD_BOUNDS
from motor_models.motor import MOTOR_BOUNDS
from motor_models.screw import GEAR_BOUNDS, SCREW_BOUNDS
from pupu3.cli import main
from pupu3_model import ParameterError, RobotParameters, TrajectoryError, read_cycle
from pupu3_model.files import as_float, finite_number, load_toml, number_problem
from pupu3_model.parameters import INERTIA_FIELDS, LIMIT_FIELDS, SCALAR_FIELDS
from pupu3_model.scalar_ops import FLOAT_OPS

DIGITS_401 = "1" + "0" * 400
BAD_NUMBERS = {  # TOML spelling -> words the refusal shows of it
    DIGITS_401: "an integer of about 401 digits (no float holds it)",
    "-" + DIGITS_401: "a negative integer of about 401 digits",
    "-1e400": "got -inf",  # TOML reads it as minus infinity
    "1e400": "got inf",
    "inf": "got inf",
    "-inf": "got -inf",
    "nan": "got nan",
    "true": "got true (true or false, not a number)",
    "false": "got false (true or false, not a number)",
    '"5"': "got '5' (a text, not a number)",
    "[1.0]": "got [1.0] (an array, not a number)",
    "{ value = 1.0 }": "(a table, not a number)",
    "1979-05-27": "got datetime.date(1979, 5, 27)",
}
"""Values where a finite number belongs, each refused."""
NON_FINITE = ("-1e400", "1e400", "inf", "-inf")


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text)
    return path


def refused_by_main(capsys, *arguments: str) -> str:
    """``pupu3 ARGUMENTS`` in this process: exit status 2 and one line on stderr, which it returns
    (a traceback would raise here and fail the test)."""
    status = main(list(arguments))
    lines = capsys.readouterr().err.strip().splitlines()
    assert status == 2, lines
    assert len(lines) == 1 and lines[0].startswith("pupu3: error: "), lines
    return lines[0]


# ------------------------------------------------------------------------------------ the reader
@pytest.mark.parametrize(("value", "expected"), [
    (1, 1.0), (-2.5, -2.5), (2**1023, float(2**1023)), (-(2**1023), -float(2**1023)),
    (2**1024, None), (-(2**1024), None), (10**401, None), (True, None), (False, None), ("1.0", None),
    ([1.0], None), ({"a": 1.0}, None), (None, None),
])
def test_the_reader_takes_what_a_float_holds_and_nothing_else(value, expected):
    assert as_float(value) == expected
    assert finite_number(value) == expected
    assert (number_problem("k", value) is None) == (expected is not None)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_numbers_are_numbers_but_not_finite_ones(value):
    assert as_float(value) is not None and finite_number(value) is None
    assert number_problem("k", value) is not None
    assert (number_problem("k", value, finite=False) is None) == (value == value)  # NaN is no limit either


def test_a_toml_integer_too_long_to_parse_or_nesting_too_deep_is_refused_naming_the_file(tmp_path):
    long = _write(tmp_path, "long.toml", "mp = 1" + "0" * 5000 + "\n")
    with pytest.raises(ParameterError, match=r"long.toml: not valid TOML for pupu3: an integer of more than 4300"):
        load_toml(long, "parameter file", ParameterError)
    deep = _write(tmp_path, "deep.toml", "mp = " + "[" * 50000 + "]" * 50000 + "\n")
    with pytest.raises(TrajectoryError, match=r"deep.toml: not valid TOML for pupu3: .* nested too deeply"):
        load_toml(deep, "cycle file", TrajectoryError)


# ------------------------------------------------------------------------------- robot parameters
@pytest.mark.parametrize("key", SCALAR_FIELDS)
@pytest.mark.parametrize("text", list(BAD_NUMBERS))
def test_every_robot_parameter_refuses_what_no_finite_float_holds(tmp_path, key, text):
    path = _write(tmp_path, "robot.toml", f"{key} = {text}\n")
    with pytest.raises(ParameterError) as info:
        RobotParameters.from_toml(path)
    message = str(info.value)
    assert message.startswith(f"{path}: {key} must be a finite number"), message
    assert BAD_NUMBERS[text] in message, message


@pytest.mark.parametrize("key", LIMIT_FIELDS)
@pytest.mark.parametrize("text", [t for t in BAD_NUMBERS if t not in NON_FINITE])
def test_a_limit_refuses_what_is_no_number_and_takes_an_infinity_for_none(tmp_path, key, text):
    path = _write(tmp_path, "robot.toml", f"{key} = {text}\n")
    with pytest.raises(ParameterError) as info:
        RobotParameters.from_toml(path)
    assert str(info.value).startswith(f"{path}: {key} must be a number (or absent: no limit)"), str(info.value)
    assert BAD_NUMBERS[text] in str(info.value)


def test_infinite_limits_are_no_limits(tmp_path):
    path = _write(tmp_path, "robot.toml", "stroke_min = -1e400\nstroke_max = inf\nmax_joint_angle = 1e400\n")
    assert not RobotParameters.from_toml(path).limits_given


@pytest.mark.parametrize("key", INERTIA_FIELDS)
@pytest.mark.parametrize("text", list(BAD_NUMBERS))
def test_every_inertia_entry_is_read_as_a_number_and_named_by_its_place(tmp_path, key, text):
    path = _write(tmp_path, "robot.toml", f"{key} = [[1e-3, 0, 0], [0, 1e-3, {text}], [0, 0, 1e-3]]\n")
    with pytest.raises(ParameterError) as info:
        RobotParameters.from_toml(path)
    assert str(info.value).startswith(f"{path}: {key}[1][2] must be a finite number"), str(info.value)


@pytest.mark.parametrize("text", ["5", '"x"', "[1, 2, 3]", "[[1, 0, 0], [0, 1, 0]]", "[[1, 0, 0], [0, 1], [0, 0, 1]]",
                                  "{ a = 1 }"])
def test_a_tensor_that_is_no_3_by_3_array_is_named(tmp_path, text):
    path = _write(tmp_path, "robot.toml", f"J2 = {text}\n")
    with pytest.raises(ParameterError, match=r"J2 must be a 3 x 3 matrix"):
        RobotParameters.from_toml(path)


def test_every_bad_robot_value_of_a_file_is_reported_at_once(tmp_path):
    path = _write(tmp_path, "robot.toml", f'mp = {DIGITS_401}\nr = "x"\nh = nan\ng = true\nstroke_max = [1]\n')
    with pytest.raises(ParameterError) as info:
        RobotParameters.from_toml(path)
    assert [p.split(" ")[0] for p in info.value.problems] == ["stroke_max", "r", "h", "g", "mp"]


def test_a_robot_parameter_beyond_float_range_at_the_command_line(tmp_path):
    """The issue's reproduction, as a user runs it: --params and --controller-params."""
    path = _write(tmp_path, "robot.toml", f"mp = {DIGITS_401}\n")
    refused(pupu3("dynamics", "--example", "vertical", "--params", str(path), "--out", str(tmp_path / "f.csv")),
            "robot.toml: mp must be a finite number, got an integer of about 401 digits")
    refused(pupu3("cosim", "--example", "vertical", "--backend", "python", "--controller-params", str(path),
                  "--out", str(tmp_path / "run")), "robot.toml: mp must be a finite number")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot.toml"]


@pytest.mark.parametrize(("text", "words"), [
    ("stroke_min = -" + DIGITS_401, "stroke_min must be a number (or absent: no limit), got a negative integer"),
    ("J3 = [[true, 0, 0], [0, 1, 0], [0, 0, 1]]", "J3[0][0] must be a finite number, got true"),
    ('J3 = [["1", 0, 0], [0, 1, 0], [0, 0, 1]]', "J3[0][0] must be a finite number, got '1' (a text"),
    ("theta = 1" + "0" * 5000, "not valid TOML for pupu3: an integer of more than 4300 digits"),
    ("l2 = -1e400", "l2 must be a finite number, got -inf"),
])
def test_robot_parameter_neighbours_at_the_command_line(tmp_path, capsys, text, words):
    path = _write(tmp_path, "robot.toml", text + "\n")
    for command in (["dynamics", "--out", str(tmp_path / "f.csv")], ["cosim", "--out", str(tmp_path / "run")]):
        line = refused_by_main(capsys, command[0], "--example", "vertical", "--params", str(path), *command[1:])
        assert line.startswith(f"pupu3: error: {path}: {words}"), line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot.toml"]


# ------------------------------------------------------------------------------------- cycle files
CYCLE_KEYS = {  # a cycle file with one value to replace (VALUE), the key the refusal names
    "move duration": ("[cycle]\nsegment = [{ move_to = [0.0, 0.0, 0.4], duration = VALUE }]\n", "duration"),
    "example duration": ('[cycle]\none_way = true\nsegment = [{ example = "vertical", duration = VALUE }]\n',
                         "duration"),
    "dwell": ("[cycle]\nsegment = [{ dwell = VALUE }]\n", "dwell"),
    "start x": ("[cycle]\nstart = [VALUE, 0.0, 0.4]\nsegment = [{ dwell = 1.0 }]\n", "start x"),
    "start z": ("[cycle]\nstart = [0.0, 0.0, VALUE]\nsegment = [{ dwell = 1.0 }]\n", "start z"),
    "move_to y": ("[cycle]\nsegment = [{ move_to = [0.0, VALUE, 0.4], duration = 1.0 }]\n", "move_to y"),
}


@pytest.mark.parametrize("where", list(CYCLE_KEYS))
@pytest.mark.parametrize("text", list(BAD_NUMBERS))
def test_every_number_of_a_cycle_file_refuses_what_no_finite_float_holds(tmp_path, where, text):
    template, key = CYCLE_KEYS[where]
    path = _write(tmp_path, "cycle.toml", template.replace("VALUE", text))
    with pytest.raises(TrajectoryError) as info:
        read_cycle(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and f"{key} must be" in message, message
    assert BAD_NUMBERS[text] in message, message


@pytest.mark.parametrize("text", ["0", "-1", "-" + DIGITS_401, "3600.5"])
def test_durations_out_of_range_are_refused_in_range_words(tmp_path, text):
    path = _write(tmp_path, "cycle.toml", CYCLE_KEYS["dwell"][0].replace("VALUE", text))
    with pytest.raises(TrajectoryError, match=r"cycle.toml: segment 1: dwell .* a rest in \(0, 3600\] s"):
        read_cycle(path)


@pytest.mark.parametrize("text", [DIGITS_401, "-" + DIGITS_401, "0", "true", "2.0", '"often"', "[2]"])
def test_a_repeat_beyond_any_count_is_refused_in_one_short_line(tmp_path, text):
    path = _write(tmp_path, "cycle.toml", f"[cycle]\nrepeat = {text}\nsegment = [{{ dwell = 1.0 }}]\n")
    with pytest.raises(TrajectoryError) as info:
        read_cycle(path)
    assert "[cycle] repeat = " in str(info.value) and len(str(info.value)) < 300, str(info.value)


@pytest.mark.parametrize("text", ['[{ move_to = [0.0, 0.0, 0.4], duration = 1.0, profile = ["cosine"] }]',
                                  '[{ example = ["vertical"] }]', '[{ dwell = 1.0, reverse = "yes" }]'])
def test_a_text_key_given_an_array_is_named_not_a_python_internal(tmp_path, text):
    path = _write(tmp_path, "cycle.toml", f"[cycle]\nsegment = {text}\n")
    with pytest.raises(TrajectoryError, match=r"cycle.toml: segment 1"):
        read_cycle(path)


def test_a_cycle_number_beyond_float_range_at_the_command_line(tmp_path, capsys):
    path = _write(tmp_path, "cycle.toml", CYCLE_KEYS["dwell"][0].replace("VALUE", DIGITS_401))
    line = refused_by_main(capsys, "dynamics", "--cycle", str(path), "--out", str(tmp_path / "f.csv"))
    assert "cycle.toml: segment 1: dwell must be a rest in (0, 3600] s, got an integer of about 401 digits" in line
    done = pupu3("size", "--cycle", str(path), "--out", str(tmp_path / "run"))
    refused(done, "cycle.toml: segment 1: dwell must be")


# --------------------------------------------------------------------------------- catalog entries
GOOD = {  # an entry of each kind that passes: the built-in RE 30, R12-05, a GP 32 C, an ESCON
    "motors": {"supply_voltage": 48.0, "resistance": 2.45, "inductance": 0.513e-3, "torque_constant": 0.0538,
               "rotor_inertia": 34.7e-7, "nominal_current": 1.74, "nominal_torque": 0.0897, "no_load_current": 0.0786,
               "r_th_winding_housing": 1.7, "r_th_housing_ambient": 6.0, "tau_winding": 16.9, "tau_housing": 593.0,
               "max_winding_temperature": 125.0, "max_speed": 1256.6},
    "screws": {"lead": 0.005, "diameter": 0.012, "core_diameter": 0.0099, "dynamic_load": 5500.0,
               "static_load": 12000.0, "efficiency": 0.9, "back_efficiency": 0.8},
    "gearheads": {"ratio": 4.8, "efficiency": 0.8, "inertia": 1.5e-7, "max_continuous_torque": 1.0,
                  "max_intermittent_torque": 1.25},
    "amplifiers": {"supply_min": 8.0, "supply_max": 56.0, "continuous_current": 5.0, "peak_current": 15.0,
                   "peak_duration": 20.0, "max_duty": 0.98, "voltage_drop": 1.0},
}
PARTS = {"motors": DCMotor, "screws": LeadScrew, "gearheads": Gearhead, "amplifiers": Amplifier}
BOUNDS = {"motors": MOTOR_BOUNDS, "screws": SCREW_BOUNDS, "gearheads": GEARHEAD_BOUNDS,
          "amplifiers": AMPLIFIER_BOUNDS}


def _toml(value: object) -> str:
    return ("true" if value else "false") if isinstance(value, bool) else repr(value)


def _entry(kind: str, changes: dict[str, str] | None = None, drop: tuple[str, ...] = ()) -> str:
    """The TOML of entry ``[kind.X]``: :data:`GOOD`'s figures, ``changes`` in TOML spelling."""
    fields = {name: _toml(value) for name, value in GOOD[kind].items() if name not in drop}
    fields.update(changes or {})
    return f"[{kind}.X]\n" + "".join(f"{name} = {text}\n" for name, text in fields.items())


def _catalog_problems(tmp_path: Path, text: str) -> tuple[Path, list[str]]:
    path = _write(tmp_path, "mine.toml", text)
    with pytest.raises(ParameterError) as info:
        load_catalog(path)
    return path, info.value.problems


def _float_fields(kind: str) -> list[str]:
    return [f.name for f in dataclasses.fields(PARTS[kind]) if str(f.type).startswith("float")]


def test_the_good_entries_pass(tmp_path):
    path = _write(tmp_path, "mine.toml", "".join(_entry(kind) for kind in GOOD))
    catalog = load_catalog(path)
    assert catalog.motor("X").resistance == 2.45 and catalog.screw("X").lead == 0.005
    assert catalog.gearhead("X").ratio == 4.8 and catalog.amplifier("X").max_duty == 0.98


@pytest.mark.parametrize(("kind", "field"), [(kind, name) for kind in PARTS for name in _float_fields(kind)])
@pytest.mark.parametrize("text", list(BAD_NUMBERS))
def test_every_catalog_figure_refuses_what_no_finite_float_holds(tmp_path, kind, field, text):
    path, problems = _catalog_problems(tmp_path, _entry(kind, {field: text}))
    assert len(problems) == 1, problems
    assert problems[0].startswith(f"{path} [{kind}.X]: {field} must be a finite number"), problems
    assert BAD_NUMBERS[text] in problems[0], problems


@pytest.mark.parametrize(("field", "text", "words"), [
    ("rolled", '"no"', "rolled must be true or false, got 'no'"),
    ("rolled", "0", "rolled must be true or false, got 0"),
    ("rolled", "[true]", "rolled must be true or false, got [True]"),
    ("end_fixity", '["fixed-free"]', "end_fixity must be a text, got ['fixed-free']"),
    ("end_fixity", "{ a = 1 }", "end_fixity must be a text"),
    ("end_fixity", "5", "end_fixity must be a text, got 5"),
    ("end_fixity", '"glued"', "end_fixity must be one of fixed-fixed, fixed-supported"),
    ("starts", "2.0", "starts must be a whole number, got 2.0"),
    ("starts", "true", "starts must be a whole number, got true"),
    ("starts", '"2"', "starts must be a whole number, got '2'"),
    ("starts", "0", "starts must be a whole number in [1, 10], got 0"),
    ("starts", DIGITS_401, "starts must be a whole number in [1, 10], got an integer of about 401 digits"),
    ("notes", "5", "notes must be a text, got 5"),
    ("notes", '["a"]', "notes must be a text"),
])
def test_every_screw_field_that_is_no_number_is_checked_for_its_type(tmp_path, field, text, words):
    path, problems = _catalog_problems(tmp_path, _entry("screws", {field: text}))
    assert len(problems) == 1 and problems[0].startswith(f"{path} [screws.X]: {words}"), problems


@pytest.mark.parametrize("kind", list(PARTS))
def test_a_missing_figure_is_named_with_the_other_problems_of_the_entry(tmp_path, kind):
    fields = dataclasses.fields(PARTS[kind])
    first = next(f.name for f in fields if f.default is dataclasses.MISSING and f.name != "name")
    other = next(name for name in _float_fields(kind) if name != first)
    path, problems = _catalog_problems(tmp_path, _entry(kind, {other: '"x"'}, drop=(first,)))
    assert f"{path} [{kind}.X]: {first} is missing (a required figure)" in problems
    assert any(p.startswith(f"{path} [{kind}.X]: {other} must be a finite number") for p in problems), problems


def _bound_cases() -> list[tuple[str, str]]:
    return [(kind, name) for kind, bounds in BOUNDS.items() for name in bounds]


def _outside(bound) -> list[float]:
    """Values just beyond ``bound`` and far beyond, 0 and negative ones where they are outside."""
    below = bound.low if bound.low_open else (bound.low - max(abs(bound.low) * 1e-6, 1e-12))
    values = [below, bound.high * (1.0 + 1e-9) + 1e-12, 1e300, -1e300, 0.0, -1.0, -5500.0]
    return [v for v in values if not bound.holds(v, FLOAT_OPS)]


@pytest.mark.parametrize(("kind", "field"), _bound_cases())
def test_every_catalog_figure_has_plausibility_bounds(tmp_path, kind, field):
    """Beyond a bound (just beyond, 1e300, 0 and negatives where outside), the figure is refused
    naming the file, the entry, the field and the bound; at the bound's ends it is not."""
    bound = BOUNDS[kind][field]
    for value in _outside(bound):
        path, problems = _catalog_problems(tmp_path, _entry(kind, {field: repr(value)}))
        expected = f"{path} [{kind}.X]: {field} must lie in {bound.text()}, got {value:.15g}"
        assert expected in problems, (value, problems)
    for value in (bound.high, *(() if bound.low_open else (bound.low,))):
        _, problems = PARTS[kind].check({"name": "X", **GOOD[kind], field: value})
        assert not any(p.startswith(f"{field} must lie in") for p in problems), (value, problems)


@pytest.mark.parametrize(("kind", "changes", "words"), [
    ("motors", {"no_load_current": 2.0}, "no_load_current must be below nominal_current, got 2 and 1.74 A"),
    ("motors", {"tau_winding": None}, "give all four thermal figures or none"),
    ("screws", {"core_diameter": 0.02}, "core_diameter must be below diameter, got 0.02 and 0.012 m"),
    ("screws", {"core_diameter": 0.012}, "core_diameter must be below diameter, got 0.012 and 0.012 m"),
    ("screws", {"back_efficiency": 0.95}, "back_efficiency must be at most efficiency, got 0.95 and 0.9"),
    ("screws", {"back_efficiency": 0.0, "lead": 0.03},
     "a self-locking screw (back_efficiency 0) needs a lead below twice its diameter, got 0.03 and 0.012 m"),
    ("screws", {"thread_depth": 0.002}, "thread_depth must be at most (diameter - core_diameter) / 2, got 0.002 and"),
    ("gearheads", {"max_intermittent_torque": 0.5},
     "max_intermittent_torque must be at least max_continuous_torque, got 0.5 and 1 N m"),
    ("amplifiers", {"supply_max": 8.0}, "supply_max must exceed supply_min, got 8 and 8 V"),
    ("amplifiers", {"peak_current": 4.0}, "peak_current must be at least continuous_current, got 4 and 5 A"),
    ("amplifiers", {"voltage_drop": 8.0}, "voltage_drop must be below max_duty x supply_min, got 8 and 7.84 V"),
    ("amplifiers", {"max_duty": 0.1}, "voltage_drop must be below max_duty x supply_min, got 1 and 0.8 V"),
])
def test_figures_at_odds_with_each_other_are_refused(tmp_path, kind, changes, words):
    drop = tuple(name for name, value in changes.items() if value is None)
    text = _entry(kind, {name: repr(value) for name, value in changes.items() if value is not None}, drop=drop)
    path, problems = _catalog_problems(tmp_path, text)
    assert len(problems) == 1 and problems[0].startswith(f"{path} [{kind}.X]: {words}"), problems


def test_relations_hold_at_their_border(tmp_path):
    """Just inside each relation, the entry passes (the built-in Tr12x3 is self-locking at a lead of 3 mm)."""
    text = (_entry("screws", {"back_efficiency": "0.9", "thread_depth": "0.00105"})
            + _entry("motors", {"no_load_current": "1.7399"})
            + _entry("gearheads", {"max_intermittent_torque": "1.0"})
            + _entry("amplifiers", {"peak_current": "5.0", "voltage_drop": "7.83"}))
    catalog = load_catalog(_write(tmp_path, "mine.toml", text))
    assert catalog.screw("X").back_efficiency == 0.9 and catalog.amplifier("X").peak_current == 5.0


def test_every_problem_of_a_catalog_file_is_reported_at_once(tmp_path):
    text = (_entry("screws", {"lead": '"x"', "efficiency": "true", "core_diameter": "0.02", "dynamic_load": "-5500",
                              "rolled": '"no"', "end_fixity": '["a"]'})
            + _entry("motors", {"resistance": "1e300", "tau_winding": "0"}, drop=("inductance",))
            + "[gearheads.Y]\nratio = inf\n" + "[amplifiers]\nZ = 3\n" + "[colours.red]\n")
    path, problems = _catalog_problems(tmp_path, text)
    expected = [
        f"{path}: unknown table [colours]", f"{path} [motors.X]: inductance is missing",
        f"{path} [motors.X]: resistance must lie in",
        f"{path} [motors.X]: tau_winding must lie in [0.01, 1e6] s, got 0",
        f"{path} [screws.X]: lead must be a finite number", f"{path} [screws.X]: efficiency must be a finite number",
        f"{path} [screws.X]: rolled must be true or false", f"{path} [screws.X]: end_fixity must be a text",
        f"{path} [screws.X]: dynamic_load must lie in [0.1, 1e7] N, got -5500",
        f"{path} [screws.X]: core_diameter must be below diameter", f"{path} [gearheads.Y]: ratio must be a finite",
        f"{path} [gearheads.Y]: efficiency is missing", f"{path}: [amplifiers.Z] must be a table of figures, got 3",
    ]
    for start in expected:
        assert sum(p.startswith(start) for p in problems) == 1, (start, problems)
    assert all(p.startswith(str(path)) for p in problems)


@pytest.mark.parametrize(("kind", "changes", "words"), [
    ("motors", {"resistance": "1e300"}, "resistance must lie in [0.001, 1000] Ohm, got 1e+300"),
    ("motors", {"torque_constant": "1e200"}, "torque_constant must lie in [1e-4, 10] N m/A, got 1e+200"),
    ("motors", {"inductance": "1e-300"}, "inductance must lie in [1e-7, 1] H, got 1e-300"),
    ("motors", {"tau_winding": "0"}, "tau_winding must lie in [0.01, 1e6] s, got 0"),
    ("motors", {"r_th_housing_ambient": "0"}, "r_th_housing_ambient must lie in [0.001, 1e4] K/W, got 0"),
    ("motors", {"ambient_temperature": "-1e300"}, "ambient_temperature must lie in [-100, 200] degC, got -1e+300"),
    ("motors", {"resistance": DIGITS_401}, "resistance must be a finite number, got an integer of about 401"),
    ("screws", {"lead": "1e300"}, "lead must lie in [1e-5, 1] m, got 1e+300"),
    ("screws", {"inertia": "inf"}, "inertia must be a finite number (or absent), got inf"),
    ("screws", {"dynamic_load": '"lots"'}, "dynamic_load must be a finite number (or absent), got 'lots'"),
    ("screws", {"dynamic_load": "nan"}, "dynamic_load must be a finite number (or absent), got nan"),
    ("screws", {"dynamic_load": "-5500"}, "dynamic_load must lie in [0.1, 1e7] N, got -5500"),
    ("screws", {"static_load": "-5"}, "static_load must lie in [0.1, 1e7] N, got -5"),
    ("screws", {"rolled": '"no"'}, "rolled must be true or false, got 'no'"),
    ("screws", {"inertia": "true"}, "inertia must be a finite number (or absent), got true"),
    ("screws", {"core_diameter": "0.02"}, "core_diameter must be below diameter, got 0.02 and 0.012 m"),
    ("screws", {"end_fixity": '["fixed-free"]'}, "end_fixity must be a text, got ['fixed-free']"),
    ("gearheads", {"inertia": "inf"}, "inertia must be a finite number, got inf"),
])
def test_the_issue_s_catalog_reproductions_end_in_one_line(tmp_path, capsys, kind, changes, words):
    """Each, in ``pupu3 size`` (the command that took them furthest: screening, the thermal
    model, the PID design of the co-simulation) ends at the catalog, before any work."""
    path = _write(tmp_path, "mine.toml", "".join(_entry(k, changes if k == kind else None) for k in GOOD))
    line = refused_by_main(capsys, "size", "--example", "vertical", "--catalog", str(path), "--motors", "X",
                           "--screws", "X", "--gearheads", "X", "--amplifiers", "X", "--out", str(tmp_path / "run"))
    assert line.startswith(f"pupu3: error: {path} [{kind}.X]: {words}"), line
    assert not (tmp_path / "run").exists()


def test_the_issue_s_reproductions_in_processes_of_their_own(tmp_path):
    """As a user runs them: cosim (whose PID design divided by zero on resistance = 1e300), size
    and sweep (where one bad figure brought the whole sweep down)."""
    bad_motor = _write(tmp_path, "motor.toml", _entry("motors", {"resistance": "1e300"}))
    refused(pupu3("cosim", "--example", "vertical", "--backend", "python", "--catalog", str(bad_motor), "--motor", "X",
                  "--out", str(tmp_path / "run")), "motor.toml [motors.X]: resistance must lie in [0.001, 1000] Ohm")
    bad_screw = _write(tmp_path, "screw.toml", _entry("screws", {"dynamic_load": '"lots"', "rolled": '"no"'}))
    refused(pupu3("size", "--example", "vertical", "--catalog", str(bad_screw), "--out", str(tmp_path / "run")),
            "screw.toml [screws.X]: dynamic_load must be a finite number", "screw.toml [screws.X]: rolled must be")
    sweep = _write(tmp_path, "SWEEP.toml", '[sweep]\nmotors = ["RE30-48V"]\nscrews = ["X"]\ncosimulate = false\n'
                   'trajectories = ["vertical"]\ncatalog = "gearhead.toml"\ngearheads = ["X"]\n')
    _write(tmp_path, "gearhead.toml", _entry("screws") + _entry("gearheads", {"inertia": "inf"}))
    refused(pupu3("sweep", "--config", str(sweep), "--out", str(tmp_path / "out")),
            "gearhead.toml [gearheads.X]: inertia must be a finite number, got inf")
    assert not (tmp_path / "run").exists() and not (tmp_path / "out").exists()


def test_the_python_api_refuses_the_same_figures():
    """The parts themselves check, not only the catalog reader: each names the part and the field."""
    with pytest.raises(ParameterError, match=r"motor M: resistance must be a finite number, got an integer"):
        DCMotor("M", **{**GOOD["motors"], "resistance": 10**400})
    with pytest.raises(ParameterError, match=r"screw S: rolled must be true or false, got 'no'"):
        LeadScrew("S", **{**GOOD["screws"], "rolled": "no"})
    with pytest.raises(ParameterError, match=r"gearhead G: inertia must be a finite number, got inf"):
        Gearhead("G", **{**GOOD["gearheads"], "inertia": math.inf})
    with pytest.raises(ParameterError, match=r"amplifier A: max_duty must lie in \(0, 1\], got 0"):
        Amplifier("A", **{**GOOD["amplifiers"], "max_duty": 0})
    with pytest.raises(ParameterError, match=r"gear inertia must lie in \[0, 1\] kg m2, got 5"):
        Gear(inertia=5.0)
    with pytest.raises(ParameterError, match=r"the built-in catalog \[motors.RE30-48V\]: resistance must be a finite"):
        load_motor("RE30-48V", resistance="2.45")
    assert load_motor("RE30-48V", resistance=2).resistance == 2.0  # an integer figure is the float it stands for


def test_every_bound_is_listed_in_the_docs():
    """docs/refusals.md's table of catalog figures says each bound as the code has it."""
    text = (Path(__file__).resolve().parent.parent / "docs" / "refusals.md").read_text()
    parts = {"motor": MOTOR_BOUNDS, "screw": SCREW_BOUNDS, "gear": GEAR_BOUNDS,
             "gearhead": {k: b for k, b in GEARHEAD_BOUNDS.items() if k not in GEAR_BOUNDS},
             "amplifier": AMPLIFIER_BOUNDS}
    for part, bounds in parts.items():
        for name, bound in bounds.items():
            row = next((line for line in text.splitlines() if line.startswith(f"| `{part}.{name}`")), None)
            assert row is not None, f"{part}.{name} is not in docs/refusals.md"
            assert row.split("|")[2].strip() == bound.text(), (row, bound.text())


def test_the_built_in_catalog_lies_two_decades_within_every_bound():
    """The bounds are "beyond any real part": each leaves the built-in figures two decades of room
    (a factor of 100 on either side). Not for the figures without a unit (efficiencies, the duty,
    bounded by 1; the gear ratio, bounded at 1000 before, #25 kind 4) nor temperatures."""
    catalog = load_catalog(None)
    parts = [("motors", catalog.motor, catalog.motor_ids()), ("screws", catalog.screw, catalog.screw_ids()),
             ("gearheads", catalog.gearhead, catalog.gearhead_ids()),
             ("amplifiers", catalog.amplifier, catalog.amplifier_ids())]
    for kind, get, ids in parts:
        for name, bound in BOUNDS[kind].items():
            if bound.unit in ("", "degC"):
                continue
            values = [getattr(get(i), name) for i in ids]
            given = [v for v in values if v]  # an unknown or zero figure (no friction) has no decade
            if given:
                assert bound.high >= 100.0 * max(given), (kind, name, bound)
                assert bound.low <= min(given) / 100.0, (kind, name, bound)


# ---------------------------------------------------------------------------------- the drive FMUs
def _drive_part(prefix: str):
    """(the figures of ``prefix`` the drive FMU has as parameters, their bounds, the Python check
    of the part, the owner its FMU messages name)."""
    from motor_models.quantities import GEAR_PARAMETERS, MOTOR_PARAMETERS, SCREW_PARAMETERS
    from motor_models.screw import gear_rules

    def gear_check(values):
        return values, [message % value for ok, message, value in gear_rules(values) if not ok]

    return {"motor": (MOTOR_PARAMETERS, MOTOR_BOUNDS, DCMotor.check, "motor motor: "),
            "screw": (SCREW_PARAMETERS, SCREW_BOUNDS, LeadScrew.check, "screw screw: "),
            "gear": (GEAR_PARAMETERS, GEAR_BOUNDS, gear_check, "")}[prefix]


@pytest.fixture(scope="module")
def traced_drive():
    """The native drive FMU's model as the native build traces it (no compiler needed)."""
    from fmu_src.native.models import lead_screw_drive

    return lead_screw_drive()


def _native_refusals(model, values: dict) -> list[str]:
    """The messages of the native drive FMU's parameter checks that fail on ``values``, formatted
    as its C glue prints them (``%.15g`` of each value)."""
    import casadi as ca

    ok, printed = model.validate([values[name] for name in model.parameters])
    ok, printed = [float(v) for v in ca.vertsplit(ok)], [float(v) for v in ca.vertsplit(printed)]
    refusals = []
    for k, check in enumerate(model.parameter_checks):
        if ok[k] == 0.0:
            count = check.message.count("%")
            refusals.append(check.message % tuple(printed[4 * k:4 * k + count]))
    return refusals


def _fmu_values(**changes: float) -> dict:
    from motor_models import load_screw
    from motor_models.quantities import drive_parameters

    values = drive_parameters(load_motor("RE30-48V"), load_screw("R12-05"), Gear(), 0.0)
    values.update(changes)
    return values


@pytest.mark.parametrize("prefix", ["motor", "screw", "gear"])
def test_the_native_drive_fmu_checks_every_bound_in_the_python_words(traced_drive, prefix):
    """Every bounded figure the drive FMU has as a parameter, beyond its bound: the native model
    refuses it with exactly the message the Python part gives (motor_rules, screw_rules and
    gear_rules run on its symbols), and only that one."""
    names, bounds, check, owner = _drive_part(prefix)
    assert _native_refusals(traced_drive, _fmu_values()) == []
    bounded = [name for name in names if name in bounds]
    assert bounded, prefix
    for name in bounded:
        bound = bounds[name]
        for value in (bound.high * 10.0 + 1.0, bound.low - 1.0 - abs(bound.low), 1e300):  # never 0, "unknown"
            if bound.holds(value, FLOAT_OPS):
                continue
            values = _fmu_values(**{f"{prefix}.{name}": value})
            part = {n.removeprefix(f"{prefix}."): v for n, v in values.items() if n.startswith(f"{prefix}.")}
            python = [p for p in check({"name": prefix, **part})[1] if p.startswith(f"{name} must lie in")
                      or p.startswith(f"gear {name} must lie in")]
            assert len(python) == 1, (name, value, python)
            native = _native_refusals(traced_drive, values)
            assert f"invalid parameters: {owner}{python[0]}" in native, (name, value, native)


def test_the_native_drive_fmu_checks_the_relations_and_takes_0_for_unknown(traced_drive):
    native = _native_refusals(traced_drive, _fmu_values(**{"screw.core_diameter": 0.02, "motor.no_load_current": 5.0}))
    assert sorted(native) == [
        "invalid parameters: motor motor: no_load_current must be below nominal_current, got 5 and 1.74 A",
        "invalid parameters: screw screw: core_diameter must be below diameter, got 0.02 and 0.012 m"]
    unknown = {f"motor.{n}": 0.0 for n in ("max_speed", "max_winding_temperature")}
    unknown |= {"screw.dynamic_load": 0.0, "screw.static_load": 0.0}
    assert _native_refusals(traced_drive, _fmu_values(**unknown)) == []  # 0: the figure is unknown
    assert _native_refusals(traced_drive, _fmu_values(**{"motor.max_speed": 0.5})) == [
        "invalid parameters: motor motor: max_speed must lie in [1, 1e6] rad/s, got 0.5"]


@pytest.mark.slow
@pytest.mark.parametrize("build", ["python", "native"])
def test_both_drive_fmus_refuse_implausible_parameters_at_initialization(fmu_dir, native_fmu_dir, build):
    """Through FMI, as a C host sets them (tests/fmi_sequences.py): each refused with fmi2Error and
    the Python part's words, then, put back, the drive initializes."""
    from fmi_sequences import IMPLAUSIBLE_DRIVE_PARAMETERS

    fmu = (fmu_dir if build == "python" else native_fmu_dir / "fmi2") / "LeadScrewDrive.fmu"
    done = subprocess.run([sys.executable, str(Path(__file__).with_name("fmi_sequences.py")), str(fmu),
                           "drive_implausible_parameters"], capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(done.stdout.splitlines()[-1])
    for name, value in IMPLAUSIBLE_DRIVE_PARAMETERS:
        prefix = name.split(".")[0]
        values = _fmu_values(**{name: value})
        part = {n.removeprefix(f"{prefix}."): v for n, v in values.items() if n.startswith(f"{prefix}.")}
        expected = _drive_part(prefix)[2]({"name": prefix, **part})[1]
        status, message = out[name]
        assert status == 3, (name, out[name])  # fmi2Error
        assert len(expected) == 1 and expected[0] in message, (name, expected, message)
    assert out["exit_fixed"] == 0


# ------------------------------------------------------------------------------------------- sweeps
def test_a_sweep_reads_its_robot_and_catalog_files_by_the_same_reader(tmp_path, capsys):
    _write(tmp_path, "robot.toml", f"mp = {DIGITS_401}\n")
    _write(tmp_path, "mine.toml", _entry("screws", {"static_load": "-5"}))
    for key, words in (('params = "robot.toml"', "robot.toml: mp must be a finite number, got an integer of about 401"),
                       ('catalog = "mine.toml"', "mine.toml [screws.X]: static_load must lie in [0.1, 1e7] N, got -5")):
        sweep = _write(tmp_path, "SWEEP.toml", f'[sweep]\nmotors = ["RE30-48V"]\nscrews = ["R12-05"]\n{key}\n')
        line = refused_by_main(capsys, "sweep", "--config", str(sweep), "--out", str(tmp_path / "out"))
        assert words in line, line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("axis", ["gears = [VALUE]", "payloads = [VALUE]", "durations = [VALUE]", "dt = VALUE",
                                  "dwell = VALUE"])
def test_a_sweep_axis_beyond_float_range_is_refused_in_one_line(tmp_path, capsys, axis):
    sweep = _write(tmp_path, "SWEEP.toml", '[sweep]\nmotors = ["RE30-48V"]\nscrews = ["R12-05"]\n'
                   + axis.replace("VALUE", DIGITS_401) + "\n")
    line = refused_by_main(capsys, "sweep", "--config", str(sweep), "--out", str(tmp_path / "out"))
    assert axis.split(" ")[0] in line and "401" in line and len(line) < 400, line
