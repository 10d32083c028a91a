"""The mechanics FMU and three drive FMUs wired as another tool wires them, in a process of their own.

    python wired_hosts.py FOLDER RUNS

FOLDER holds the native FMI 2.0 FMUs; RUNS is a JSON list of runs, each {"host", "wiring",
"example", "dt", "duration"}. The robot is the paper's, on the example in steps of dt [s] (its
first duration [s], or all of it for null), under the drives' feedforward voltages of it, open
loop: in `pupu3 cosim` itself (``CosimConfig.voltages``) and in the host, on the same FMUs'
parameters and start values (docs/fmus.md, wiring the FMUs in another host). The host is

- ``loop``: a host that solves the algebraic loop of each step, as OMSimulator does: Newton's
  method on the drives' f_load, its Jacobian from the FMUs' directional derivatives
  (fmi2GetDirectionalDerivative through fmpy; no finite differences);
- ``late``: OSP's libcosim (libcosimpy), which passes the connected values at the
  communication points, so that what an FMU receives was computed a step before.

The wiring is ``docs`` (the connections docs/fmus.md gives for that host), ``per_newton`` (the
drives' lambda_ddot_per_newton connected to the mechanics' as well: the correction counted
twice) or, for ``late``, ``free`` (lambda_ddot_next connected to lambda_ddot_free through the
step's delay). Prints one JSON list, a result per run: the host's nut positions and currents at
every communication point and pupu3's, the Newton iterations per step (``loop``), or where the
run failed and why. ``python wired_hosts.py FOLDER late docs vertical 0.001`` runs one run and
prints its largest differences from pupu3's, relative to pupu3's peak current.
"""

from __future__ import annotations

import json
import sys

import numpy as np

from motor_models import Drive
from motor_models.quantities import drive_parameters
from pupu3.cosim import CosimConfig, run_cosimulation
from pupu3.cosim.voltages import VoltageSchedule
from pupu3_model import LEGS, RobotParameters, Trajectory, example, inverse_dynamics
from pupu3_model.mechanics import ActuatorSpaceModel, carried_masses


def setup(name: str, dt: float, duration: float | None):
    """(the robot, its motion, the voltages, pupu3's open-loop columns, the drives' parameters,
    the nuts' start, the masses the drives carry). The voltages are each drive's feedforward of
    the reference (``Drive.voltage_demand`` of its nut motion and force), held over each step:
    no controller, so host and pupu3 see the same voltages whatever they do with them."""
    params = RobotParameters()
    motion = example(name, params, dt=dt)
    if duration is not None:
        n = round(duration / dt) + 1
        motion = Trajectory(motion.time[:n], motion.position[:n], motion.velocity[:n], motion.acceleration[:n],
                            name=motion.name)
    config = CosimConfig(dt=dt)
    reference = inverse_dynamics(params, motion)
    demand = Drive(config.motor, config.screw, config.gear).voltage_demand
    voltages = VoltageSchedule(motion.time, np.array(
        [[demand(reference.f10[k, j], reference.lambda_dot[k, j], reference.lambda_ddot[k, j]) for j in range(3)]
         for k in range(len(motion.time))]))
    columns = run_cosimulation(params, motion, CosimConfig(dt=dt, voltages=voltages), backend="python",
                               progress=False).columns
    lambda0 = reference.lambda_[0]
    carried = carried_masses(ActuatorSpaceModel(params).state(lambda0, (0.0, 0.0, 0.0)).mass_matrix)
    drives = [drive_parameters(config.motor, config.screw, config.gear, lambda0[j], dt, params.stroke_min,
                               params.stroke_max) for j in range(3)]
    return params, motion, voltages, columns, drives, lambda0, carried


def loop_host(folder: str, wiring: str, params, motion, voltages, drive_parameters_, lambda0, carried) -> dict:
    """Each step: the voltages set, then f_load (three unknowns) solved so that the mechanics'
    f_load of the drives' lambda_ddot_next at that f_load is f_load again, to 1e-10 of it."""
    from pupu3.fmi import Slave

    dt = float(motion.time[1] - motion.time[0])
    mechanics = Slave(f"{folder}/PUPU3Mechanics.fmu", "mechanics", params.scalars())
    mechanics.initialize(0.0, {**{f"lambda_{leg}": lambda0[j] for j, leg in enumerate(LEGS)},
                               **{f"load_mass_{leg}": carried[j] for j, leg in enumerate(LEGS)}})
    drives = []
    for j, leg in enumerate(LEGS):
        drives.append(Slave(f"{folder}/LeadScrewDrive.fmu", f"drive_{leg}", drive_parameters_[j]))
        drives[-1].initialize(0.0, {"load_mass": carried[j]})
    nuts = mechanics.refs([f"{name}_{leg}" for name in ("lambda", "lambda_dot") for leg in LEGS])
    free = mechanics.refs([f"lambda_ddot_free_{leg}" for leg in LEGS])
    accelerations = mechanics.refs([f"lambda_ddot_{leg}" for leg in LEGS])
    per_newton = mechanics.refs([f"lambda_ddot_per_newton_{leg}" for leg in LEGS])
    loads = mechanics.refs([f"f_load_{leg}" for leg in LEGS])
    state, inputs = drives[0].refs(["lambda", "lambda_dot", "current"]), drives[0].refs(["u", "f_load"])
    prediction = drives[0].refs(["lambda_ddot_next", "lambda_ddot_per_newton"])
    force = np.zeros(3)
    rows, iterations = [], []
    for k, t in enumerate(motion.time):
        states = [d.get_refs(state) for d in drives]
        rows.append([[s[0] for s in states], [s[2] for s in states]])
        if k + 1 == len(motion.time):
            break
        u = voltages.at(float(t))
        mechanics.set_refs(nuts, [s[0] for s in states] + [s[1] for s in states])
        for iteration in range(20):
            a, slope, da, dslope = np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3)
            for j, drive in enumerate(drives):
                drive.set_refs(inputs, [u[j], force[j]])
                a[j], slope[j] = drive.get_refs(prediction)
                # d lambda_ddot_next / d f_load and d lambda_ddot_per_newton / d f_load, exact
                da[j], dslope[j] = drive.fmu.getDirectionalDerivative(prediction, [inputs[1]], [1.0])
            connected = slope if wiring == "per_newton" else np.zeros(3)
            mechanics.set_refs(free + accelerations + per_newton, [*a, *a, *connected])
            f_load = np.array(mechanics.get_refs(loads))
            residual = force - f_load
            if np.max(np.abs(residual)) <= 1e-10 * max(1.0, float(np.max(np.abs(f_load)))):
                iterations.append(iteration)  # Newton steps taken
                break
            jacobian = np.eye(3) - np.column_stack(
                [mechanics.fmu.getDirectionalDerivative(loads, [free[j]], [1.0]) for j in range(3)]) * da
            if wiring == "per_newton":
                jacobian -= np.column_stack(
                    [mechanics.fmu.getDirectionalDerivative(loads, [per_newton[j]], [1.0]) for j in range(3)]) * dslope
            force = force - np.linalg.solve(jacobian, residual)
        else:
            return {"failed": f"no convergence at t = {t:g} s", "rows": rows}
        for drive in drives:
            drive.step(float(t), dt)
        mechanics.step(float(t), dt)
    for slave in (*drives, mechanics):
        slave.close()
    return {"rows": rows, "iterations": iterations}


def late_host(folder: str, wiring: str, params, motion, voltages, drive_parameters_, lambda0, carried) -> dict:
    """libcosim's fixed-step master: connections between the FMUs, the voltages by its override
    manipulator before each step, the drives' values observed after it."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    dt = float(motion.time[1] - motion.time[0])
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_step_size(step_size=round(dt * 1e9))
    mechanics = execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=f"{folder}/PUPU3Mechanics.fmu",
                                                                      instance_name="mechanics"))
    drives = [execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=f"{folder}/LeadScrewDrive.fmu",
                                                                    instance_name=f"drive_{leg}")) for leg in LEGS]

    def references(index):
        return {v.name.decode(): v.reference for v in execution.slave_variables(index)}

    m, d = references(mechanics), references(drives[0])
    for name, value in params.scalars().items():
        execution.real_initial_value(mechanics, m[name], value)
    for j, leg in enumerate(LEGS):
        execution.real_initial_value(mechanics, m[f"load_mass_{leg}"], carried[j])
        execution.real_initial_value(mechanics, m[f"lambda_{leg}"], lambda0[j])
        for name, value in drive_parameters_[j].items():
            execution.real_initial_value(drives[j], d[name], value)
        execution.real_initial_value(drives[j], d["load_mass"], carried[j])
        connections = [(drives[j], "lambda", mechanics, f"lambda_{leg}"),
                       (drives[j], "lambda_dot", mechanics, f"lambda_dot_{leg}"),
                       (drives[j], "lambda_ddot_next", mechanics, f"lambda_ddot_{leg}"),  # the forces' report only
                       (mechanics, f"f_load_{leg}", drives[j], "f_load")]
        if wiring in ("free", "per_newton"):
            connections.append((drives[j], "lambda_ddot_next", mechanics, f"lambda_ddot_free_{leg}"))
        if wiring == "per_newton":
            connections.append((drives[j], "lambda_ddot_per_newton", mechanics, f"lambda_ddot_per_newton_{leg}"))
        for source, output, target, input_ in connections:
            refs = (m, d) if source == mechanics else (d, m)
            execution.connect_real_variables(source, refs[0][output], target, refs[1][input_])
    override = CosimManipulator.create_override()
    execution.add_manipulator(manipulator=override)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    rows = [[list(lambda0), [0.0, 0.0, 0.0]]]  # at rest at the start
    for t in motion.time[:-1]:
        u = voltages.at(float(t))
        for j in range(3):
            override.slave_real_values(drives[j], [d["u"]], [u[j]])
        if not execution.step():
            return {"failed": f"libcosim stopped the step from t = {t:g} s", "rows": rows}
        values = [observer.last_real_values(drives[j], [d["lambda"], d["current"]]) for j in range(3)]
        rows.append([[v[0] for v in values], [v[1] for v in values]])
    return {"rows": rows}


def run(folder: str, runs: list[dict]) -> list[dict]:
    setups, results = {}, []
    for spec in runs:
        key = (spec["example"], spec["dt"], spec.get("duration"))
        if key not in setups:
            setups[key] = setup(*key)
        params, motion, voltages, columns, drives, lambda0, carried = setups[key]
        host = loop_host if spec["host"] == "loop" else late_host
        result = host(folder, spec["wiring"], params, motion, voltages, drives, lambda0, carried)
        result["pupu3"] = [[[float(columns[f"{q}_{leg}"][k]) for leg in LEGS] for q in ("lambda", "current")]
                           for k in range(len(motion.time))]
        results.append(result)
    return results


def gaps(result: dict) -> dict:
    """The largest differences from pupu3's run: of the currents and the peak currents, relative
    to pupu3's peak current, and of the nut positions [m]; per leg."""
    host, pupu3 = np.array(result["rows"]), np.array(result["pupu3"])[:len(result["rows"])]
    peak = np.max(np.abs(pupu3[:, 1]), axis=0)
    return {"current": (np.max(np.abs(host[:, 1] - pupu3[:, 1]), axis=0) / peak).tolist(),
            "peak": ((np.max(np.abs(host[:, 1]), axis=0) - peak) / peak).tolist(),
            "lambda": np.max(np.abs(host[:, 0] - pupu3[:, 0]), axis=0).tolist()}


if __name__ == "__main__":
    if len(sys.argv) == 3:
        print(json.dumps(run(sys.argv[1], json.loads(sys.argv[2]))))
    else:
        folder, host, wiring, name, dt = sys.argv[1:6]
        spec = {"host": host, "wiring": wiring, "example": name, "dt": float(dt),
                "duration": float(sys.argv[6]) if len(sys.argv) > 6 else None}
        result = run(folder, [spec])[0]
        print(json.dumps({"failed": result["failed"]} if "failed" in result else gaps(result)))
