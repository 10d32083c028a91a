"""The project's own promises: the README's commands, the layout, one name per quantity."""

from __future__ import annotations

import ast
import re
import subprocess
import tomllib
from pathlib import Path

import pytest

from pupu3_model.quantities import QUANTITIES, glossary_markdown, is_known, quantity

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("pupu3", "pupu3_model", "motor_models", "fmu_src")


def _opening_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    block = re.search(r"```sh\n(.*?)```", text, re.S)
    assert block and text.index(block.group(0)) < text.index("\n## "), "the README must open with its commands"
    return [line for line in block.group(1).splitlines() if line.strip()]


def test_readme_opens_with_two_commands():
    commands = _opening_commands()
    assert len(commands) == 2
    assert all("python3 -m venv .venv && " in command for command in commands)
    assert "pupu3 " in commands[0] and "pytest" in commands[1]


def test_ci_runs_the_readme_test_command():
    assert _opening_commands()[1] in (ROOT / ".ci" / "run").read_text().splitlines()


def test_the_distribution_installs_exactly_the_four_packages():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    found = config["tool"]["setuptools"]["packages"]["find"]["include"]
    assert {name.removesuffix(".*") for name in found} == set(PACKAGES)
    assert {p.name for p in ROOT.iterdir() if (p / "__init__.py").exists()} == set(PACKAGES)


def _imports(package: str) -> set[str]:
    names = set()
    for path in (ROOT / package).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names


def test_the_physics_knows_nothing_of_fmi_or_the_application():
    for package in ("pupu3_model", "motor_models"):
        assert not _imports(package) & {"pupu3", "fmu_src", "fmpy", "pythonfmu"}, package
    assert "motor_models" not in _imports("pupu3_model")


def test_nothing_refers_to_the_reference_folder_outside_the_project():
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    needle = "shared" + "/"  # spelled apart so that this file does not match itself
    offenders = [name for name in tracked if (ROOT / name).is_file() and needle in (ROOT / name).read_text(
        errors="ignore")]
    assert not offenders


def test_the_glossary_is_generated_from_the_table():
    assert (ROOT / "docs" / "glossary.md").read_text() == glossary_markdown(), (
        "docs/glossary.md is out of date: run `pupu3 glossary --out docs/glossary.md`")


def test_absolute_temperatures_and_rises_have_their_own_names():
    temperatures = {name: q.unit for name, q in QUANTITIES.items() if "temperature" in name and q.unit in ("degC", "K")}
    assert temperatures["temperature_winding"] == "degC" and temperatures["temperature_rise_winding"] == "K"
    assert all(("rise" in name) == (unit == "K") for name, unit in temperatures.items()), temperatures


def test_per_leg_names_resolve_and_strangers_do_not():
    assert quantity("f10_B").unit == "N" and "leg B" in quantity("f10_B").description
    assert quantity("temperature_winding_C").unit == "degC"
    assert is_known("lambda") and is_known("lambda_dot_A") and is_known("motor.resistance")
    for stranger in ("f10_D", "r_A", "winding_temperature", "max_abs_error_after_settling", "seconds", "error_"):
        assert not is_known(stranger), stranger


def test_the_writers_refuse_a_name_that_is_not_in_the_table(tmp_path):
    import numpy as np

    from pupu3.io import write_csv, write_json

    with pytest.raises(ValueError, match="winding_temperature"):
        write_csv(tmp_path / "a.csv", {"t": np.zeros(2), "winding_temperature": np.zeros(2)})
    with pytest.raises(ValueError, match="tracking_error"):
        write_json(tmp_path / "a.json", {"legs": {"A": {"tracking_error": 0.0}}})
    assert not list(tmp_path.iterdir())  # refused before anything was written
    from pupu3_model import Pupu3Error

    with pytest.raises(Pupu3Error, match="f10_B is nan in row 2"):
        write_csv(tmp_path / "c.csv", {"t": np.zeros(2), "f10_B": np.array([1.0, np.nan])})
    with pytest.raises(ValueError, match="not a number JSON can hold"):
        write_json(tmp_path / "c.json", {"legs": {"A": {"peak_current": float("inf")}}})
    assert not list(tmp_path.iterdir())
    write_json(tmp_path / "b.json", {"legs": {"A": {"peak_current": 1.0}}, "gear": {"ratio": 2.0}})
