"""Cost of a co-simulation step through the inverse-dynamics FMU, against a trivial FMU.

    python benchmarks/bench_fmu.py

Runs the paper's 3 s vertical example at 1 ms steps through fmpy's FMU2Slave (set 9 inputs,
read 24 outputs, doStep; one FMI call each) for PUPU3InverseDynamics and, in the same run, for a
pythonfmu FMU with the same inputs and outputs that does no work. Target: the inverse-dynamics
FMU costs at most 3 times the trivial one per step.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from pythonfmu import FmuBuilder

from fmu_src.builder import build_all
from pupu3.fmi import Slave
from pupu3_model import MOTION_INPUTS, OUTPUT_COLUMNS, example

HERE = Path(__file__).resolve().parent


def time_steps(path: Path, rows, step: float, repeats: int = 3) -> float:
    """Best wall time per step [s] over ``repeats`` runs of the whole motion."""
    best = float("inf")
    for _ in range(repeats):
        with Slave(path, "bench") as slave:
            slave.initialize(0.0)
            fmu, in_refs, out_refs = slave.fmu, slave.refs(MOTION_INPUTS), slave.refs(OUTPUT_COLUMNS)
            start = time.perf_counter()
            for k, row in enumerate(rows):
                fmu.setReal(in_refs, row)
                fmu.getReal(out_refs)
                fmu.doStep(currentCommunicationPoint=k * step, communicationStepSize=step)
            best = min(best, (time.perf_counter() - start) / len(rows))
    return best


def main() -> None:
    step = 0.001
    rows = example("vertical", dt=step).samples().tolist()
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        real = next(path for path in build_all(scratch) if path.stem == "PUPU3InverseDynamics")
        sys.path.insert(0, str(HERE))
        trivial = FmuBuilder.build_FMU(HERE / "trivial_fmu.py", dest=scratch)
        per_step = {"PUPU3InverseDynamics": time_steps(real, rows, step),
                    "trivial (no work)": time_steps(trivial, rows, step)}
    print(f"3 s vertical example, {len(rows)} steps of {step * 1e3:g} ms through fmpy FMU2Slave")
    print(f"{'FMU':<24} {'us/step':>10} {'x real time':>12}")
    for name, seconds in per_step.items():
        print(f"{name:<24} {seconds * 1e6:>10.1f} {step / seconds:>12.1f}")
    ratio = per_step["PUPU3InverseDynamics"] / per_step["trivial (no work)"]
    print(f"ratio inverse dynamics / trivial: {ratio:.2f} (target <= 3)")


if __name__ == "__main__":
    main()
