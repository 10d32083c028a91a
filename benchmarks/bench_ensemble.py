"""Speed of the ensemble co-simulation against one case, and of a sweep on it.

    python benchmarks/bench_ensemble.py [--cases N] [--sweep-cases M] [--repeats R]

In the same run (issue #23):

1. one coupled closed-loop 3 s case through the default path (``run_cosimulation``: the paper's
   vertical example at 1 ms, the default drive under the EPOS4's cascade, the robot in the loop,
   the native FMUs), the best of ``R`` warm runs;
2. an ensemble of ``N`` such cases (default 1000) with sampled parameters (the default
   tolerances drawn by Latin hypercube and applied to the drive and the robot, the loops
   commissioned on the catalog's drive: what ``pupu3 size --samples`` runs), its kernels
   built beforehand, on one thread and on two. Target: at most 10 times the one case;
3. a sweep of ``M`` cases (default 200: 5 motors x 4 screws x 10 payloads on the 3 s vertical
   motion at 2 ms, co-simulated) on an embedded Dask cluster of 1 and 2 workers, with the
   ensemble (today's default) and case by case in Python (the default before it): cases per
   minute.

Prints a table with each wall time and its ratio to the one case.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
import time

from motor_models import DEFAULT_AMPLIFIER, load_amplifier
from motor_models.tolerances import Tolerances, apply, draw
from pupu3.cosim import CosimConfig, run_cosimulation
from pupu3.cosim.ensemble import EnsembleCase, kernels, run_ensemble
from pupu3_model import RobotParameters, example


def _one_case(params, motion, config, repeats: int) -> float:
    run_cosimulation(params, motion, config, progress=False)  # builds or loads the native FMUs, imports
    walls = []
    for _ in range(repeats):
        start = time.perf_counter()
        run_cosimulation(params, motion, config, progress=False)
        walls.append(time.perf_counter() - start)
    return min(walls)


def _sampled_cases(params, config, count: int) -> list[EnsembleCase]:
    tolerances = Tolerances.default()
    deviations = draw(tolerances, count, seed=1)
    commissioned = dataclasses.replace(config, controller_params=params,
                                       controller_drive=(config.motor, config.screw, config.gear))
    cases = []
    for row in deviations:
        motor, screw, gear, robot = apply(tolerances, row, config.motor, config.screw, config.gear, params)
        cases.append(EnsembleCase(robot, dataclasses.replace(commissioned, motor=motor, screw=screw, gear=gear)))
    return cases


def _sweep(cases: int, workers: int, backend: str) -> float:
    from pupu3.sweep import SweepConfig, run_sweep

    motors = ("RE30-48V", "RE30-268214-24V", "RE40-48V", "RE25-118752-24V", "RE35-30V")
    screws = ("R12-05", "R16-05", "R16-10", "Tr12x3")
    payloads = tuple(float(k) * 0.5 for k in range(max(1, cases // (len(motors) * len(screws)))))
    config = SweepConfig(motors=motors, screws=screws, payloads=payloads, trajectories=("vertical",),
                         backend=backend, dt=2e-3)
    count = len(config.cases())
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        run_sweep(config, out, workers=workers, progress=False)
        wall = time.perf_counter() - start
    return count, wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=1000)
    parser.add_argument("--sweep-cases", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    params = RobotParameters()
    motion = example("vertical", params, dt=1e-3)
    config = CosimConfig(amplifier=load_amplifier(DEFAULT_AMPLIFIER))
    one = _one_case(params, motion, config, args.repeats)
    kernels()  # built (or loaded from the cache) before the clock starts, as a second run finds them
    cases = _sampled_cases(params, config, args.cases)
    rows = [("one case, native FMUs (default path)", 1, one)]
    for threads in (1, 2):
        start = time.perf_counter()
        results = list(run_ensemble(cases, motion, threads=threads))
        wall = time.perf_counter() - start
        failed = sum(isinstance(r, Exception) for r in results)
        rows.append((f"ensemble, {threads} thread{'s' if threads > 1 else ''} ({failed} cases failed)",
                     len(cases), wall))
    print(f"{'run':58s} {'cases':>6s} {'wall [s]':>9s} {'x one case':>10s} {'per case [ms]':>13s}")
    for name, count, wall in rows:
        print(f"{name:58s} {count:6d} {wall:9.2f} {wall / one:10.1f} {1e3 * wall / count:13.2f}")
    print("target: the ensemble of", args.cases, "at most 10 x one case")
    if args.sweep_cases:
        print()
        print(f"{'sweep':40s} {'workers':>7s} {'cases':>6s} {'wall [s]':>9s} {'cases/min':>10s}")
        for backend in ("ensemble", "python"):
            for workers in (1, 2):
                count, wall = _sweep(args.sweep_cases, workers, backend)
                print(f"{backend + (' (today)' if backend == 'ensemble' else ' (before)'):40s} {workers:7d}"
                      f" {count:6d} {wall:9.1f} {60 * count / wall:10.1f}")
    print(f"\n{os.cpu_count()} cores")


if __name__ == "__main__":
    main()
