"""Speed of sizing: screening the whole catalog, and sweep throughput on 1 and 2 Dask workers.

    python benchmarks/bench_sizing.py

Targets: screening the catalog (every motor x every screw) on the vertical example in under 1 s;
near-linear scaling of a sweep from 1 to 2 workers.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

from dask.distributed import LocalCluster

from motor_models import load_motor, load_screw, motor_ids, screw_ids
from pupu3.sizing import Candidate, screen
from pupu3.sweep import SweepConfig, run_sweep
from pupu3_model import RobotParameters, example, inverse_dynamics

SWEEP = """
[sweep]
motors = ["RE25-118743-12V", "RE30-48V", "RE40-48V", "RE40-148867-24V"]
screws = ["R12-05", "R16-10"]
payloads = [0.0, 2.0, 4.0]
durations = [2.0, 3.0]
dt = 0.002
"""


def main() -> None:
    params = RobotParameters()
    forces = inverse_dynamics(params, example("vertical", params, dt=1e-3))
    candidates = [Candidate(load_motor(m), load_screw(s)) for m in motor_ids() for s in screw_ids()]
    start = time.perf_counter()
    for candidate in candidates:
        screen(candidate, params, forces)
    screening = time.perf_counter() - start
    print(f"screening {len(candidates)} candidates on the vertical example (3001 samples): {screening:.3f} s"
          " (target < 1 s)")
    with tempfile.TemporaryDirectory() as scratch:
        path = Path(scratch) / "sweep.toml"
        path.write_text(SWEEP)
        config = SweepConfig.from_toml(path)
        rates = {}
        for workers in (1, 2):
            # the cluster's start and each worker's first imports are paid before the clock starts
            with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster:
                warm = dataclasses.replace(config, payloads=(9.0,), durations=(2.5,))
                run_sweep(warm, Path(scratch) / f"warm{workers}", scheduler=cluster.scheduler_address, progress=False)
                start = time.perf_counter()
                run_sweep(config, Path(scratch) / f"w{workers}", scheduler=cluster.scheduler_address, progress=False)
                rates[workers] = len(config.cases()) / (time.perf_counter() - start) * 60.0
    print(f"sweep of {len(config.cases())} co-simulated cases (vertical at 2 ms), Dask LocalCluster, warm workers:")
    for workers, rate in rates.items():
        print(f"  {workers} worker(s): {rate:7.1f} cases/min")
    print(f"scaling 1 -> 2 workers: {rates[2] / rates[1]:.2f}x (target near 2)")


if __name__ == "__main__":
    main()
