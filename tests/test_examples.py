"""The files of examples/: each one is used by the README's tour, read by its reader, and means
what its comments say."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from motor_models import load_catalog
from pupu3.cli import main
from pupu3.cosim.voltages import read_voltages
from pupu3.sweep import SweepConfig
from pupu3_model import RobotParameters, inverse_dynamics, read_cycle

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
INPUTS = sorted(p.name for p in EXAMPLES.iterdir() if p.suffix in (".toml", ".csv"))


def _tour() -> str:
    readme = (ROOT / "README.md").read_text()
    return readme[readme.index("## A tour"):readme.index("```python")]


def test_every_example_input_is_used_by_the_tour_and_every_file_the_tour_names_exists():
    tour = _tour()
    named = set(re.findall(r"examples/([\w.-]+)", tour))
    assert set(INPUTS) <= named, "an example the tour does not use"
    assert all((EXAMPLES / name).is_file() for name in named)
    assert len(INPUTS) == 8


def test_the_robot_file_is_the_papers_robot_with_full_inertia_tensors():
    params = RobotParameters.from_toml(EXAMPLES / "robot.toml")
    paper = RobotParameters()
    for name in ("r", "l0", "l2", "h", "theta", "nu", "g", "m1", "m2", "m3", "m4", "mp"):
        assert getattr(params, name) == pytest.approx(getattr(paper, name), rel=1e-12), name
    for name in ("J1", "J2", "J3", "J4", "Jp"):
        tensor = np.array(getattr(params, name))
        assert tensor.shape == (3, 3) and np.allclose(tensor, tensor.T)
        assert np.linalg.eigvalsh(tensor).min() > 0.0 and np.count_nonzero(tensor) >= 3
    # the rod's tensor is a tube's along its central direction: its smallest axis is the rod
    from pupu3_model.kinematics import leg_constants

    rod = np.array([float(v) for v in leg_constants(paper.__dict__)[2]])
    values, vectors = np.linalg.eigh(np.array(params.J3))
    assert abs(vectors[:, 0] @ rod) > 0.999 and values[0] < 0.02 * values[1]


def test_the_duty_cycle_closes_and_the_surprise_payload_is_heavier_than_the_belief():
    cycle = read_cycle(EXAMPLES / "pick.toml", dt=0.01)
    assert cycle.one_way is False
    np.testing.assert_allclose(cycle.trajectory.position[-1], cycle.trajectory.position[0], atol=1e-12)
    plant = RobotParameters.from_toml(EXAMPLES / "heavy.toml")
    belief = RobotParameters.from_toml(EXAMPLES / "robot-nominal.toml")
    assert plant.mp - belief.mp == pytest.approx(6.0)
    heavier = inverse_dynamics(plant, cycle.trajectory).f10[0]
    lighter = inverse_dynamics(belief, cycle.trajectory).f10[0]
    assert np.all(heavier > lighter)  # the nuts hold more weight at rest


def test_the_catalog_has_an_entry_of_every_kind_and_the_sweep_file_reads():
    catalog = load_catalog(EXAMPLES / "mine.toml")
    assert catalog.motor("RE30-48V-hot").ambient_temperature == 40.0
    assert catalog.screw("R12-05-long").length == 0.6
    assert catalog.gearhead("GP32C-one-stage").ratio == 3.7
    assert catalog.amplifier("MY-24V-5A").supply_max == 36.0
    config = SweepConfig.from_toml(EXAMPLES / "SWEEP.toml")
    assert len(config.motors) * len(config.screws) * len(config.payloads) == 12 and not config.cosimulate


def test_the_open_loop_voltages_move_the_robot_along_the_vertical_example(tmp_path, monkeypatch):
    """examples/u.csv is the vertical example's feedforward voltage without feedback: open loop,
    the nuts follow the reference to a few millimetres, and the run records the file's hash."""
    schedule = read_voltages(EXAMPLES / "u.csv")
    assert schedule is not None
    monkeypatch.chdir(ROOT)
    out = tmp_path / "open"
    assert main(["cosim", "--example", "vertical", "--voltages", "examples/u.csv", "--backend", "python",
                 "--out", str(out)]) in (0, None)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controller"] is None
    assert [f["role"] for f in summary["inputs"]["files"]] == ["voltages"]
    worst = max(leg["max_tracking_error"] for leg in summary["legs"].values())
    assert 1e-5 < worst < 5e-3


def test_the_repository_ignores_what_the_tour_writes():
    import shutil
    import subprocess

    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    written = re.findall(r"--(?:out|plots) (\S+)", _tour())
    assert len(written) >= 10
    for path in written:
        done = subprocess.run(["git", "check-ignore", "-q", path.rstrip("/") + ("/x" if path.endswith("/") else "")],
                              cwd=ROOT, check=False)
        assert done.returncode == 0, f"{path} (written by the tour) is not ignored"
