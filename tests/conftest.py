"""Shared helpers: analytic moves evaluated at arbitrary times, random robots and moves."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from pupu3_model import ParameterError, RobotParameters, SingularityError, Trajectory, WorkspaceError, kinematics
from pupu3_model.trajectories import profile


def move_at(times: np.ndarray, start, end, duration: float, kind: str = "cosine") -> Trajectory:
    """The rest-to-rest move of ``straight_move`` evaluated at any times (for finite differences).

    The trajectory's own time axis is a dummy 0, 1, 2, ... so that shifted copies stay valid.
    """
    start, end = np.asarray(start, float), np.asarray(end, float)
    s, s_dot, s_ddot = profile(kind, np.asarray(times, float) / duration)
    stroke = end - start
    return Trajectory(np.arange(len(times), dtype=float), start + s[:, None] * stroke,
                      (s_dot / duration)[:, None] * stroke, (s_ddot / duration**2)[:, None] * stroke)


def random_tensor(rng: np.random.Generator, scale: float) -> tuple:
    """A physically valid inertia tensor: random axes, principal moments obeying the triangle rule."""
    moments = scale * rng.uniform(1.0, 2.0, size=3)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    tensor = q @ np.diag(moments) @ q.T
    return tuple(map(tuple, 0.5 * (tensor + tensor.T)))


def random_parameters(rng: np.random.Generator) -> RobotParameters:
    """The paper's robot with every parameter perturbed by up to +-15 %, and random tensors.

    Draws again when the perturbed geometry has no central configuration.
    """
    base = RobotParameters()
    for _ in range(100):
        changes = {name: getattr(base, name) * rng.uniform(0.85, 1.15)
                   for name in ("r", "l0", "l2", "h", "theta", "nu", "m1", "m2", "m3", "m4", "mp")}
        changes.update(J2=random_tensor(rng, 1e-4), J3=random_tensor(rng, 5e-3), J4=random_tensor(rng, 1e-4))
        try:
            return base.replace(**changes)
        except ParameterError:
            continue
    raise AssertionError("no valid random robot found")


def random_reachable_move(rng: np.random.Generator, params: RobotParameters, dt: float = 0.01):
    """A rest-to-rest move between random points that the robot reaches all along."""
    from pupu3_model import straight_move

    for _ in range(200):
        centre = np.array([0.0, 0.0, params.h])
        start = centre + rng.uniform([-0.04, -0.04, -0.2], [0.04, 0.04, 0.0])
        end = centre + rng.uniform([-0.04, -0.04, -0.2], [0.04, 0.04, 0.0])
        duration = float(rng.choice([0.5, 1.0, 2.0]))
        kind = str(rng.choice(["cosine", "quintic", "trapezoidal"]))
        move = straight_move(start, end, duration, dt=dt, kind=kind)
        try:
            kinematics(params, move)
        except (WorkspaceError, SingularityError):
            continue
        return move
    raise AssertionError("no reachable move found")


@pytest.fixture(scope="session", autouse=True)
def _native_fmu_cache(tmp_path_factory):
    """The session's own cache folder for the native FMUs (pupu3.fmu_cache): the suite writes
    nothing into the user's ~/.cache, and its commands, subprocesses included (they inherit the
    environment), share one build instead of compiling once each."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("PUPU3_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
        # the ensemble's kernels (fmu_src.native.vector): one build for the session's workers
        base = tmp_path_factory.getbasetemp()
        shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
        patch.setenv("PUPU3_KERNEL_DIR", str(shared / "ensemble-kernels"))
        yield


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """The project's FMUs, built once for the whole test session."""
    from fmu_src.builder import build_all

    folder = tmp_path_factory.mktemp("fmu")
    build_all(folder)
    return folder


@pytest.fixture(scope="session")
def native_fmu_dir(tmp_path_factory):
    """The native FMUs, built once for the session: ``fmi2/`` and ``fmi3/``, linux64 and win64."""
    from fmu_src.native.build import build_native_all

    folder = tmp_path_factory.mktemp("native")
    for version in (2, 3):
        build_native_all(folder / f"fmi{version}", version)
    return folder


@pytest.fixture
def paper() -> RobotParameters:
    return RobotParameters()


def relative_error(a: np.ndarray, b: np.ndarray) -> float:
    scale = max(float(np.max(np.abs(b))), 1e-300)
    return float(np.max(np.abs(a - b))) / scale


assert math.isfinite(relative_error(np.ones(2), np.ones(2)))
