"""The cascade's options on the command line and in a sizing cycle file: what they set, what
they refuse (exit 2, one line naming the option or the file and key)."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest
from test_hostile_input import pupu3, refused

from pupu3.cli import size_controller

CYCLE = """[cycle]
name = "lift"
[[cycle.segment]]
example = "vertical"
[[cycle.segment]]
example = "vertical"
reverse = true
"""


def _cycle(tmp_path: Path, controller: str) -> Path:
    path = tmp_path / "cycle.toml"
    path.write_text(CYCLE + "[controller]\n" + controller)
    return path


def test_a_cycle_files_controller_table_sets_the_finalists_loops_and_the_command_line_wins(tmp_path):
    path = _cycle(tmp_path, "crossover_hz = 6.3\nphase_margin_deg = 55\n")
    args = argparse.Namespace(cycle=path, crossover_hz=None, phase_margin=None)
    assert size_controller(args) == {"crossover_hz": 6.3, "phase_margin_deg": 55.0}
    args = argparse.Namespace(cycle=path, crossover_hz=4.0, phase_margin=None)
    assert size_controller(args) == {"crossover_hz": 4.0, "phase_margin_deg": 55.0}
    args = argparse.Namespace(cycle=None, crossover_hz=None, phase_margin=None)
    assert size_controller(args) == {"crossover_hz": None, "phase_margin_deg": 60.0}


def test_every_problem_of_the_controller_table_at_once(tmp_path):
    path = _cycle(tmp_path, 'crossover_hz = -3\nphase_margin_deg = "sixty"\ngain = 2\n')
    refused(pupu3("size", "--cycle", str(path), "--out", str(tmp_path / "out")), "[controller]", "unknown key(s) gain",
            "crossover_hz must be positive", "phase_margin_deg must be")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("arguments, words", [
    (("--control", "voltage", "--amplifier", "EPOS4-50-5"), ("--amplifier", "--control voltage")),
    (("--amplifier", "NO-SUCH-AMP"), ("NO-SUCH-AMP",)),
    (("--control", "current"), ("--control", "cascade", "voltage")),
    (("--current-limit", "-1"), ("--current-limit", "positive")),
])
def test_the_cascades_options_refuse_what_cannot_be(tmp_path, arguments, words):
    refused(pupu3("cosim", "--example", "vertical", "--out", str(tmp_path / "out"), *arguments), *words)
    assert not (tmp_path / "out").exists()


def test_no_derivatives_is_for_the_native_build(tmp_path):
    refused(pupu3("build-fmu", "--no-derivatives", "--out", str(tmp_path / "out")), "--no-derivatives", "--native")
    assert not (tmp_path / "out").exists()
