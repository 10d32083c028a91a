"""Run one FMU in OSP's libcosim (through libcosimpy) at 1 ms steps, in a process of its own.

    python libcosim_run.py FMU PARAMETERS INPUT_NAMES OUTPUT_NAMES ROWS

Every argument after the FMU is JSON: the parameters by name, the input and output names, and
the rows of inputs. Prints one JSON list: the outputs observed after each step.
"""

import json
import sys

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

log_output_level(CosimLogLevel.ERROR)
path, parameters, names_in, names_out, inputs = sys.argv[1], *map(json.loads, sys.argv[2:6])
execution = CosimExecution.from_step_size(step_size=int(1e6))  # 1 ms
index = execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=path, instance_name="osp"))
refs = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
override = CosimManipulator.create_override()
execution.add_manipulator(manipulator=override)
observer = CosimObserver.create_last_value()
execution.add_observer(observer=observer)
for name, value in parameters.items():
    execution.real_initial_value(index, refs[name], value)
rows = []
for row in inputs:
    override.slave_real_values(index, [refs[n] for n in names_in], row)
    execution.step()  # inputs are applied, the step taken, the outputs observed
    rows.append(observer.last_real_values(index, [refs[n] for n in names_out]))
print(json.dumps(rows))
