"""FMU ``PUPU3InverseDynamics``: the 3-PUU inverse dynamics as an FMI 2.0 co-simulation slave.

A thin adapter over ``pupu3_model`` (bundled in the FMU's resources): inputs are the motion of
the platform centre G, outputs the nut motions and the actuator and joint forces, with the names,
units and signs of the ``pupu3 dynamics`` CSV columns.

Outputs have direct feedthrough: they are computed from the inputs as they are read, so after
the inputs for time t are set the outputs are those of time t (initialization mode included),
with no one-step lag.

Refusals (each logged with its reason, whatever the host's logging settings; docs/fmus.md):
- fmi2SetReal of a NaN or infinite parameter, or of a parameter after initialization: fmi2Error,
  the old value stays. An invalid parameter set: fmi2Error from fmi2ExitInitializationMode and
  from every later call that needs the model, until the parameters are corrected.
- inputs the model cannot evaluate (a pose out of the workspace or near a singularity, a NaN,
  infinite or out-of-range input): fmi2Discard from the fmi2GetReal and fmi2DoStep that need
  them; the outputs keep their last valid values (never NaN). Valid inputs afterwards give valid
  outputs again.
"""

import math
from operator import itemgetter
from typing import ClassVar

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from pupu3_model import (
    MOTION_INPUTS,
    OUTPUT_COLUMNS,
    InverseDynamicsModel,
    ParameterError,
    Pupu3Error,
    RobotParameters,
    __version__,
)
from pupu3_model.parameters import LIMIT_FIELDS, SCALAR_FIELDS
from pupu3_model.quantities import description

INPUTS = MOTION_INPUTS


def _dependencies(output: str) -> tuple[str, ...]:
    if output.startswith("lambda_dot"):
        return INPUTS[:6]
    if output.startswith("lambda_ddot") or output.startswith("f"):
        return INPUTS
    return INPUTS[:3]  # lambda: position only


class PUPU3InverseDynamics(Fmi2Slave):
    author = "pupu3 developers"
    license = "MIT"
    version = __version__
    description = "Inverse dynamics of the translational 3-PUU parallel robot (recursive virtual work)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=3.0, step_size=0.001)
    dependencies: ClassVar[dict[str, tuple[str, ...]]] = {name: _dependencies(name) for name in OUTPUT_COLUMNS}
    """Output -> the inputs it depends on directly (read by the builder for ModelStructure)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults = RobotParameters()
        self._parameters = defaults.scalars()
        self._inputs = [0.0, 0.0, defaults.h, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        self._values = (0.0,) * len(OUTPUT_COLUMNS)
        self._model = None
        self._stale = True
        self._failure = None  # (message, status) while the inputs or parameters cannot be evaluated
        self._initialized = False
        self._time = 0.0
        for name in (*SCALAR_FIELDS, *LIMIT_FIELDS):
            self.register_variable(Real(
                name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                initial=Fmi2Initial.exact, description=description(name),
                getter=lambda name=name: self._parameters[name],
                setter=lambda value, name=name: self._set_parameter(name, value)))
        for index, name in enumerate(INPUTS):
            self.register_variable(Real(
                name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                description=description(name), getter=lambda index=index: self._inputs[index],
                setter=lambda value, index=index: self._set_input(index, value)))
        for index, name in enumerate(OUTPUT_COLUMNS):
            self.register_variable(Real(
                name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                initial=Fmi2Initial.calculated, description=description(name),
                getter=lambda index=index: self._output(index)))

        # get_real is called for every read: skip the generic per-variable dispatch
        self._output_index = {v.value_reference: i for i, v in enumerate(
            v for v in self.vars.values() if v.causality == Fmi2Causality.output)}
        self._getters = {vr: v.getter for vr, v in self.vars.items()}
        self._setters = {vr: v.setter for vr, v in self.vars.items() if v.setter is not None}
        self._input_vrs = [v.value_reference for v in self.vars.values() if v.causality == Fmi2Causality.input]
        self._last_request, self._last_pick = None, None

    def set_real(self, vrs, values):
        if vrs == self._input_vrs:  # all nine inputs at once: the master's usual call
            self._inputs[:] = values
            self._stale = True
            return
        setters = self._setters
        for vr, value in zip(vrs, values, strict=True):
            if vr not in setters:
                self._refuse(f"value reference {vr} is not a variable this FMU lets you set", Fmi2Status.error)
                return
            setters[vr](value)

    def get_real(self, vrs):
        if self._stale:
            self._refresh()
        if self._failure is not None:
            self._refuse(*self._failure)
        if vrs != self._last_request:
            index, getters = self._output_index, self._getters
            if all(vr in index for vr in vrs):
                self._last_request, self._last_pick = vrs, itemgetter(*(index[vr] for vr in vrs))
            else:
                unknown = [vr for vr in vrs if vr not in getters]
                if unknown:
                    self._refuse(f"value reference {unknown[0]} is not a variable of this FMU", Fmi2Status.error)
                    return [0.0] * len(vrs)
                return [float(getters[vr]()) for vr in vrs]
        picked = self._last_pick(self._values)
        return list(picked) if len(vrs) > 1 else [picked]

    def _refuse(self, message, status):
        """Log why this call fails: the pupu3 FMI guard (fmu_src/guard) returns the status logged."""
        self.log(message, status)

    def _set_parameter(self, name, value):
        if self._initialized:
            self._refuse(f"parameter {name} is fixed once initialization is over: reset the instance to"
                         " change it", Fmi2Status.error)
            return
        if not math.isfinite(value):
            self._refuse(f"parameter {name} must be finite, got {value!r}", Fmi2Status.error)
            return
        self._parameters[name] = float(value)
        self._model = None
        self._stale = True

    def _set_input(self, index, value):
        self._inputs[index] = value
        self._stale = True

    def _output(self, index):
        if self._stale:
            self._refresh()
        return self._values[index]

    def _refresh(self):
        self._stale = False
        try:
            if self._model is None:
                self._model = InverseDynamicsModel(RobotParameters(**self._parameters))
            inputs = self._inputs
            self._values = self._model.evaluate_tuple(inputs[0:3], inputs[3:6], inputs[6:9], self._time)
            self._failure = None
        except ParameterError as error:
            self._failure = (f"invalid parameters: {error}", Fmi2Status.error)
        except Pupu3Error as error:  # the inputs: say so, keep the last valid outputs
            self._failure = (f"{type(error).__name__}: {error}", Fmi2Status.discard)

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._time = start_time

    def exit_initialization_mode(self):
        if self._stale:
            self._refresh()
        if self._failure is not None:
            self._refuse(*self._failure)
            return
        self._initialized = True

    def do_step(self, current_time, step_size):
        self._time = current_time
        if self._stale:
            self._refresh()
        if self._failure is not None:
            self._refuse(*self._failure)
            return False  # fmi2Discard: the inputs of this step could not be evaluated
        self._time = current_time + step_size
        return True
