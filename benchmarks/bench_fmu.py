"""Cost of a co-simulation step through the inverse-dynamics FMU, against a trivial FMU.

    python benchmarks/bench_fmu.py

Runs the paper's 3 s vertical example at 1 ms steps through fmpy's FMU2Slave (set 9 inputs,
read 24 outputs, doStep; one FMI call each) for PUPU3InverseDynamics as pythonfmu builds it and
as the native build does (C generated from the same model) and, in the same run, for a pythonfmu
FMU with the same inputs and outputs that does no work. Targets: the pythonfmu inverse-dynamics
FMU costs at most 3 times the trivial one per step (issue #8), the native one at most 0.3 times
(issue #12).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from pythonfmu import FmuBuilder

from fmu_src.builder import build_all
from fmu_src.native.build import build_native_all, host_platform
from pupu3.fmi import Slave
from pupu3_model import MOTION_INPUTS, OUTPUT_COLUMNS, example

HERE = Path(__file__).resolve().parent


def time_steps(path: Path, rows, step: float, repeats: int = 3) -> tuple[float, float]:
    """Best wall time per step [s] over ``repeats`` runs of the whole motion, called two ways:
    FMU2Slave's methods (``setReal``, ``getReal``, ``doStep``: ctypes arrays built per call),
    and the FMU2Slave's FMI functions with arrays made once, as pupu3's driver calls them
    (``Slave.real_setter``, ``real_getter``, ``stepper``)."""
    methods = functions = float("inf")
    for _ in range(repeats):
        with Slave(path, "bench") as slave:
            slave.initialize(0.0)
            fmu, in_refs, out_refs = slave.fmu, slave.refs(MOTION_INPUTS), slave.refs(OUTPUT_COLUMNS)
            start = time.perf_counter()
            for k, row in enumerate(rows):
                fmu.setReal(in_refs, row)
                fmu.getReal(out_refs)
                fmu.doStep(currentCommunicationPoint=k * step, communicationStepSize=step)
            methods = min(methods, (time.perf_counter() - start) / len(rows))
        with Slave(path, "bench") as slave:
            slave.initialize(0.0)
            set_in, get_out, do_step = slave.real_setter(MOTION_INPUTS), slave.real_getter(OUTPUT_COLUMNS), \
                slave.stepper()
            start = time.perf_counter()
            for k, row in enumerate(rows):
                set_in(row)
                get_out()
                do_step(k * step, step)
            functions = min(functions, (time.perf_counter() - start) / len(rows))
    return methods, functions


def main() -> None:
    step = 0.001
    rows = example("vertical", dt=step).samples().tolist()
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        real = next(path for path in build_all(scratch) if path.stem == "PUPU3InverseDynamics")
        native = next(path for path in build_native_all(scratch / "native", 2, (host_platform(),))
                      if path.stem == "PUPU3InverseDynamics")
        sys.path.insert(0, str(HERE))
        trivial = FmuBuilder.build_FMU(HERE / "trivial_fmu.py", dest=scratch)
        per_step = {"PUPU3InverseDynamics": time_steps(real, rows, step),
                    "PUPU3InverseDynamics native": time_steps(native, rows, step),
                    "trivial (no work)": time_steps(trivial, rows, step)}
    print(f"3 s vertical example, {len(rows)} steps of {step * 1e3:g} ms through fmpy FMU2Slave")
    print(f"{'FMU':<30} {'FMU2Slave methods':>18} {'FMI functions':>14}   [us per step]")
    for name, (methods, functions) in per_step.items():
        print(f"{name:<30} {methods * 1e6:>18.1f} {functions * 1e6:>14.1f}")
    for way, index in (("FMU2Slave methods", 0), ("FMI functions", 1)):
        trivial_step = per_step["trivial (no work)"][index]
        python, native = (per_step[name][index] / trivial_step
                          for name in ("PUPU3InverseDynamics", "PUPU3InverseDynamics native"))
        print(f"{way}: inverse dynamics / trivial: pythonfmu {python:.2f} (target <= 3), native {native:.2f}"
              " (target <= 0.3)")


if __name__ == "__main__":
    main()
