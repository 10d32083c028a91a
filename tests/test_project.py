"""The project's own promises: the README opens with the two commands CI and users run."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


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
