"""What every pupu3 FMI 2.0 slave shares: its variables registered from the quantity table, the
refusals, parameters fixed once initialization is over, and the fast paths of fmi2SetReal and
fmi2GetReal. Bundled in each FMU's resources next to the slave script (fmu_src/builder.py).

A slave subclasses :class:`Pupu3Slave`, calls :meth:`Pupu3Slave._register` with its parameters,
inputs and outputs, and supplies ``_set_input``, ``_output`` and ``_parameters_changed``. A slave
whose outputs follow its inputs directly (``_stale`` set by its inputs, ``_refresh`` computing
the outputs and ``_failure`` when they cannot be) inherits initialization and stepping too.

A refusal is logged (``self.log(message, status)``); the pupu3 FMI guard in front of PythonFMU's
binary (fmu_src/guard) returns the worst status logged during a call, whatever the host's
logging settings.
"""

import math
from collections.abc import Sequence

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from pupu3_model import __version__
from pupu3_model.quantities import description


class Pupu3Slave(Fmi2Slave):
    author = "pupu3 developers"
    license = "MIT"
    version = __version__
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=3.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._initialized = False
        self._time = 0.0
        self._stale = True
        self._failure = None  # (message, status) while the inputs or parameters cannot be evaluated

    def _register(self, parameters: dict[str, float], inputs: Sequence[str], input_values: list[float],
                  outputs: Sequence[str], nested: bool = True) -> None:
        """Declare the slave's Reals, each described from the quantity table: ``parameters``
        (name -> start value; ``nested=False`` for dotted names such as ``motor.resistance``),
        ``inputs`` with their start ``input_values``, and ``outputs``."""
        self._parameters, self._inputs = parameters, input_values
        for name in parameters:
            self.register_variable(Real(
                name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                initial=Fmi2Initial.exact, description=description(name),
                getter=lambda name=name: self._parameters[name],
                setter=lambda value, name=name: self._set_parameter(name, value)), nested=nested)
        for index, name in enumerate(inputs):
            self.register_variable(Real(
                name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                description=description(name), getter=lambda index=index: self._inputs[index],
                setter=lambda value, index=index: self._set_input(index, value)))
        for index, name in enumerate(outputs):
            self.register_variable(Real(
                name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                initial=Fmi2Initial.calculated, description=description(name),
                getter=lambda index=index: self._output(index)))
        # get_real and set_real are called for every exchange: skip the generic per-variable dispatch
        variables = self.vars.values()
        self._getters = {v.value_reference: v.getter for v in variables}
        self._setters = {v.value_reference: v.setter for v in variables if v.setter is not None}
        self._input_vrs = [v.value_reference for v in variables if v.causality == Fmi2Causality.input]
        self._output_vrs = [v.value_reference for v in variables if v.causality == Fmi2Causality.output]
        self._output_index = {vr: i for i, vr in enumerate(self._output_vrs)}

    # ------------------------------------------------------------------ refusals and parameters
    def _refuse(self, message: str, status: Fmi2Status = Fmi2Status.error) -> None:
        """Log why this call fails, and when: the FMI guard returns the status logged."""
        # an error of the model (a refused pose, say) already names its time: say it once
        self.log(message if "t = " in message else f"{message} (at t = {self._time:.6g} s)", status)

    def _set_parameter(self, name: str, value: float) -> None:
        if self._initialized:
            self._refuse(f"parameter {name} is fixed once initialization is over: reset the instance to change it")
            return
        if not math.isfinite(value):
            self._refuse(f"parameter {name} must be finite, got {value!r}")
            return
        self._parameters[name] = float(value)
        self._parameters_changed()

    def _parameters_changed(self) -> None:
        """Forget whatever was built from the old parameters."""
        raise NotImplementedError

    # ------------------------------------------------------------------ the variables by reference
    def _set_each(self, vrs, values) -> None:
        """fmi2SetReal variable by variable; refuses a reference that is not settable."""
        setters = self._setters
        for vr, value in zip(vrs, values, strict=True):
            if vr not in setters:
                self._refuse(f"value reference {vr} is not a variable this FMU lets you set")
                return
            setters[vr](value)

    def _get_each(self, vrs) -> list[float] | None:
        """fmi2GetReal variable by variable; None (refused) for a reference of no variable."""
        getters = self._getters
        unknown = [vr for vr in vrs if vr not in getters]
        if unknown:
            self._refuse(f"value reference {unknown[0]} is not a variable of this FMU")
            return None
        return [float(getters[vr]()) for vr in vrs]

    def set_real(self, vrs, values):
        self._set_each(vrs, values)

    # ------------------------------------------------------------------ a direct-feedthrough model
    def _refresh(self) -> None:
        """Compute the outputs from the inputs, or set ``_failure``."""
        raise NotImplementedError

    def _evaluated(self) -> bool:
        """The outputs are up to date and valid; otherwise the failure is logged."""
        if self._stale:
            self._refresh()
        if self._failure is not None:
            self._refuse(*self._failure)
            return False
        return True

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._time = start_time

    def exit_initialization_mode(self):
        if self._evaluated():
            self._initialized = True

    def do_step(self, current_time, step_size):
        self._time = current_time
        if not self._evaluated():
            return False  # fmi2Discard: the inputs of this step could not be evaluated
        self._time = current_time + step_size
        return True
