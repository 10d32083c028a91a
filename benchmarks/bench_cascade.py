"""Speed of the amplifier's cascade against voltage mode, coupled through the native FMUs.

    python benchmarks/bench_cascade.py [--repeats N]

The paper's 3 s vertical example at 1 ms steps, the default drive (RE30-48V on R12-05) with the
robot in the loop, through the native FMUs: ``pupu3 cosim``'s default (the EPOS4 50/5 cascade: its
current loop inside each drive's step, speed and position loops per leg, designed on the robot's
modes) against one voltage-mode PID per leg, in the same run, alternated. Each wall time
includes the loop's design, as a run pays it (the cascade's cache of sampled plants cleared
before each); the design alone is timed too. Target (issue #21):
cascade at most 1.3x the wall time of voltage mode.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from fmu_src.native.build import build_native_all, host_platform
from motor_models import DEFAULT_AMPLIFIER, CurrentLoop, Drive, load_amplifier
from motor_models.cascade import _held_plant, design_cascade
from pupu3.cosim import CosimConfig, run_cosimulation
from pupu3.cosim.master import _design_mass_matrices, _designed_loop
from pupu3_model import RobotParameters, example


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    repeats = parser.parse_args().repeats
    h = 1e-3
    params = RobotParameters()
    motion = example("vertical", params, dt=h)
    configs = {"voltage": CosimConfig(control="voltage"), "cascade": CosimConfig(control="cascade")}
    with tempfile.TemporaryDirectory() as scratch:
        fmu_dir = Path(scratch)
        build_native_all(fmu_dir, 2, (host_platform(),))
        for config in configs.values():  # warm up: loads each binary, imports python-control
            run_cosimulation(params, motion, config, backend="fmu", fmu_dir=fmu_dir, progress=False)
        walls = {name: [] for name in configs}
        for _ in range(repeats):  # alternated, so that a change of the machine's load hits both
            for name, config in configs.items():
                _held_plant.cache_clear()  # each run samples its plants afresh, as a new process does
                start = time.perf_counter()
                run_cosimulation(params, motion, config, backend="fmu", fmu_dir=fmu_dir, progress=False)
                walls[name].append(time.perf_counter() - start)
    config = configs["cascade"]
    drive = Drive(config.motor, config.screw, config.gear)
    loop = CurrentLoop.of(load_amplifier(DEFAULT_AMPLIFIER), config.motor)
    designs = {"voltage": lambda: _designed_loop(configs["voltage"], drive, params, motion, True, h),
               "cascade": lambda: design_cascade(drive, loop, _design_mass_matrices(params, motion, True), h)}
    design_walls = {}
    for name, design in designs.items():
        times = []
        for _ in range(repeats):
            _held_plant.cache_clear()
            start = time.perf_counter()
            design()
            times.append(time.perf_counter() - start)
        design_walls[name] = min(times)
    print(f"3 s vertical example, {len(motion)} steps of {h * 1e3:g} ms, RE30-48V on R12-05, coupled, native FMUs,"
          f" best of {repeats} alternated")
    print(f"{'control':<10} {'wall [s]':>9} {'median [s]':>11} {'design [s]':>11} {'x real time':>12}")
    for name, times in walls.items():
        ordered = sorted(times)
        print(f"{name:<10} {ordered[0]:>9.3f} {ordered[len(ordered) // 2]:>11.3f} {design_walls[name]:>11.3f}"
              f" {motion.duration / ordered[0]:>12.1f}")
    ratio = min(walls["cascade"]) / min(walls["voltage"])
    print(f"cascade / voltage: {ratio:.2f} (target <= 1.3)")


if __name__ == "__main__":
    main()
