"""Speed of the co-simulation: through the native and the pythonfmu FMUs, in pure Python, and
bare FMI overhead.

    python benchmarks/bench_cosim.py

The paper's 3 s vertical example at 1 ms steps with the default drive (RE30-48V on R12-05).
Prints the wall time of ``run_cosimulation`` through the native FMUs (C, fmu_src/native), through
the pythonfmu FMUs and of the same system stepped without FMI, with the reference load and with
the robot in the loop (coupled), and of trivial pythonfmu FMUs (same variables, no work) called
in the same pattern. Targets: coupled through the FMUs (the default, native) at least 4x real
time and at most 1.3x the reference load of the same FMUs (issue #9); coupled through the native
FMUs at least 30x real time (issue #12); pythonfmu FMUs within 2x of pure Python (issue #8).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from pythonfmu import FmuBuilder

from fmu_src.builder import build_all
from fmu_src.native.build import build_native_all, host_platform
from motor_models import OUTPUTS
from pupu3.cosim import CosimConfig, run_cosimulation
from pupu3.fmi import Slave
from pupu3_model import MOTION_INPUTS, OUTPUT_COLUMNS, RobotParameters, example

HERE = Path(__file__).resolve().parent


def best(function, repeats: int = 3) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def bare_loop(reference: Path, drive: Path, steps: int, h: float) -> None:
    """The master's call pattern on FMUs that do nothing."""
    ids = Slave(reference, "bare_reference")
    ids.initialize(0.0)
    drives = [Slave(drive, f"bare_drive_{i}") for i in range(3)]
    for d in drives:
        d.initialize(0.0)
    set_in, get_out, step = ids.real_setter(MOTION_INPUTS), ids.real_getter(OUTPUT_COLUMNS), ids.stepper()
    calls = [(d.real_setter(("u", "f_load")), d.real_getter(OUTPUTS), d.stepper()) for d in drives]
    row = [0.0] * 9
    for k in range(steps):
        set_in(row)
        get_out()
        step(k * h, h)
        for set_d, get_d, step_d in calls:
            set_d((1.0, 2.0))
            step_d(k * h, h)
            get_d()
    for s in (ids, *drives):
        s.close()


def main() -> None:
    h = 1e-3
    params = RobotParameters()
    motion = example("vertical", params, dt=h)
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        build_all(scratch / "python")
        build_native_all(scratch / "native", 2, (host_platform(),))
        sys.path.insert(0, str(HERE))
        trivial_reference = FmuBuilder.build_FMU(HERE / "trivial_fmu.py", dest=scratch)
        trivial_drive = FmuBuilder.build_FMU(HERE / "trivial_drive_fmu.py", dest=scratch)
        runs = {"native FMUs (fmpy)": dict(backend="fmu", fmu_dir=scratch / "native"),
                "pythonfmu FMUs (fmpy)": dict(backend="fmu", fmu_dir=scratch / "python"),
                "pure Python (no FMI)": dict(backend="python")}
        for how in runs.values():
            run_cosimulation(params, motion, progress=False, **how)  # warm up: loads each binary once
        walls = {}
        for load in ("reference", "coupled"):
            config = CosimConfig(load=load)
            for name, how in runs.items():
                walls[name, load] = best(lambda config=config, how=how: run_cosimulation(
                    params, motion, config, progress=False, **how))
        bare = best(lambda: bare_loop(trivial_reference, trivial_drive, len(motion), h))
    simulated = motion.duration
    print(f"3 s vertical example, {len(motion)} steps of {h * 1e3:g} ms, RE30-48V on R12-05, 3 drives")
    print(f"{'run':<34} {'load':<10} {'wall [s]':>9} {'x real time':>12}")
    for (name, load), seconds in walls.items():
        print(f"{name:<34} {load:<10} {seconds:>9.3f} {simulated / seconds:>12.1f}")
    print(f"{'bare FMI overhead (trivial FMUs)':<34} {'':<10} {bare:>9.3f} {simulated / bare:>12.1f}")
    native, python, plain = "native FMUs (fmpy)", "pythonfmu FMUs (fmpy)", "pure Python (no FMI)"

    def ratio(name):
        return walls[name, "coupled"] / walls[name, "reference"]

    print(f"coupled through the native FMUs: {simulated / walls[native, 'coupled']:.1f}x real time (target >= 30;"
          f" issue #9: >= 4), coupled / reference {ratio(native):.2f} (target <= 1.3)")
    print(f"coupled through the pythonfmu FMUs: {simulated / walls[python, 'coupled']:.1f}x real time,"
          f" coupled / reference {ratio(python):.2f}; pythonfmu FMUs / pure Python (reference load)"
          f" {walls[python, 'reference'] / walls[plain, 'reference']:.2f} (target <= 2)")

if __name__ == "__main__":
    main()
