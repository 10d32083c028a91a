"""Speed of sizing: screening the whole catalog, and sweep throughput on 1 and 2 Dask workers.

    python benchmarks/bench_sizing.py            # screening, `pupu3 size` on its defaults, the sweep
    python benchmarks/bench_sizing.py --no-sweep # screening and `pupu3 size` only

Targets: screening the whole catalog (every motor x screw x gear, direct or through every
gearhead, x amplifier) on the built-in vertical cycle in under 1 s; a sweep of at least 200
co-simulated cases, in cases per minute on 1 and 2 Dask workers (near-linear scaling).
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dask.distributed import LocalCluster

from motor_models import Gear, load_catalog
from pupu3.sizing import Candidate, screen_all
from pupu3.sizing.screening import screening_forces
from pupu3.sweep import SweepConfig, run_sweep
from pupu3_model import RobotParameters, builtin_cycle, inverse_dynamics

SWEEP = """
[sweep]
motors = ["RE25-118743-12V", "RE30-48V", "RE40-48V", "RE40-148867-24V", "DCX32L-GB-KL-48V"]
screws = ["R12-05", "R16-05", "R16-10", "Tr12x3"]
payloads = [0.0, 3.0]
durations = [2.0, 2.5, 3.0, 3.5, 4.0]
trajectories = ["vertical"]
dt = 0.002
"""


def main() -> None:
    params = RobotParameters()
    catalog = load_catalog(None)
    cycle = builtin_cycle("vertical-cycle", params, dt=1e-3).trajectory
    forces = screening_forces(inverse_dynamics(params, cycle))  # what pupu3 size screens
    gears = [(Gear(), None)] + [(None, catalog.gearhead(i)) for i in catalog.gearhead_ids()]
    candidates = [Candidate(catalog.motor(m), catalog.screw(s), gear or Gear(), gearhead=head,
                            amplifier=catalog.amplifier(a))
                  for m in catalog.motor_ids() for s in catalog.screw_ids() for gear, head in gears
                  for a in catalog.amplifier_ids()]
    direct = [c for c in candidates if c.gearhead is None]
    for label, subset in (("direct drive", direct), ("every gearhead too", candidates)):
        runs = []
        for _ in range(3):  # the best of three, as bench_cosim: the first run also pays one-time imports
            start = time.perf_counter()
            screen_all(subset, params, forces)
            runs.append(time.perf_counter() - start)
        screening = min(runs)
        print(f"screening {len(subset):5d} candidates ({label}) on vertical-cycle ({len(forces.trajectory)} of"
              f" {len(cycle)} samples): {screening:6.2f} s, {screening / len(subset) * 1e3:.2f} ms each"
              f" (best of 3; first run {runs[0]:.2f} s; target < 1 s for the whole catalog)")
    with tempfile.TemporaryDirectory() as scratch:  # the whole command, as a user runs it (its FMUs cached)
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "pupu3", "size", "--out", scratch], capture_output=True, text=True,
                              check=False)
        print(f"pupu3 size on its defaults (vertical-cycle, every catalog motor, screw and amplifier):"
              f" {time.perf_counter() - start:.1f} s wall, exit {done.returncode}: {done.stdout.strip()[:120]}")
    if "--no-sweep" in sys.argv:
        return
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
