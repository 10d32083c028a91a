"""Co-simulate the paper's vertical motion through the FMUs with fmpy, one PID per leg.

    .venv/bin/python examples/cosim_vertical.py      # writes vertical_currents.png

A copy-and-edit starting point: it builds (or reuses) the FMUs, sets their parameters, connects
them with a PID loop per leg and plots the motor currents. ``pupu3.cosim.run_cosimulation``
does the same with more bookkeeping; this is the loop written out.
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from motor_models import OUTPUTS, Drive, Gear, load_motor, load_screw
from motor_models.control_design import PidController, design_pid, feedforward_voltage
from motor_models.quantities import drive_parameters
from pupu3.fmi import Slave, built_fmu
from pupu3_model import LEGS, MOTION_INPUTS, RobotParameters, example

h = 1e-3  # communication step = controller period [s]
params = RobotParameters()  # the paper's robot; e.g. RobotParameters(mp=5.0) for a payload
motion = example("vertical", params, dt=h)
motor, screw, gear = load_motor("RE30-48V"), load_screw("R12-05"), Gear()

# 1. the FMUs (built into build/fmu on first use)
dynamics = Slave(built_fmu("PUPU3InverseDynamics"), "dynamics", params.scalars())
inputs = motion.samples()
dynamics.initialize(0.0, dict(zip(MOTION_INPUTS, inputs[0], strict=True)))
references = [f"{family}_{leg}" for family in ("lambda", "lambda_dot", "lambda_ddot", "f10") for leg in LEGS]
start = dynamics.get(references)  # direct feedthrough: the nut positions at t = 0

drives = []
for leg in LEGS:  # each drive starts at rest where its nut is at t = 0
    parameters = drive_parameters(motor, screw, gear, start[f"lambda_{leg}"])
    drive = Slave(built_fmu("LeadScrewDrive"), f"drive_{leg}", parameters)
    drive.initialize(0.0)
    drives.append(drive)

# 2. one PID per leg, designed with python-control on the drive's linear plant
model = Drive(motor, screw, gear)
design = design_pid(model, crossover_hz=25.0, phase_margin_deg=60.0, period=h)
margins = design.margins
print(f"PID: crossover {margins.crossover_hz:.1f} Hz, phase margin {margins.phase_margin_deg:.1f} deg")
pids = [PidController(design, motor.supply_voltage) for _ in LEGS]

# 3. the loop: reference -> inverse dynamics -> PID (+ feedforward) -> drives
currents = {leg: [] for leg in LEGS}
for k, t in enumerate(motion.time):
    dynamics.set(dict(zip(MOTION_INPUTS, inputs[k], strict=True)))
    ref = dynamics.get(references)
    for leg, drive, pid in zip(LEGS, drives, pids, strict=True):
        state = drive.get(OUTPUTS)
        currents[leg].append(state["current"])
        ff = feedforward_voltage(model, ref[f"f10_{leg}"], ref[f"lambda_dot_{leg}"], ref[f"lambda_ddot_{leg}"])
        u = pid.update(ref[f"lambda_{leg}"], state["lambda"], ff, state["speed"])
        drive.set({"u": u, "f_load": ref[f"f10_{leg}"]})
    if k + 1 < len(motion.time):
        dynamics.step(t, h)
        for drive in drives:
            drive.step(t, h)

for component in (dynamics, *drives):
    component.close()

# 4. the currents
figure, axes = plt.subplots(figsize=(7, 3.5), layout="constrained")
for leg in LEGS:
    axes.plot(motion.time, currents[leg], label=f"leg {leg}")
axes.set(xlabel="time t [s]", ylabel="motor current [A]", title="Vertical example, RE30-48V on R12-05")
axes.grid(True, alpha=0.4)
axes.legend()
figure.savefig(Path("vertical_currents.png"), dpi=110)
print("wrote vertical_currents.png")
