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

from operator import itemgetter
from typing import ClassVar

from pupu3_slave import Pupu3Slave
from pythonfmu.enums import Fmi2Status

from pupu3_model import MOTION_INPUTS, OUTPUT_COLUMNS, InverseDynamicsModel, ParameterError, Pupu3Error, RobotParameters

INPUTS = MOTION_INPUTS


def _dependencies(output: str) -> tuple[str, ...]:
    if output.startswith("lambda_dot"):
        return INPUTS[:6]
    if output.startswith("lambda_ddot") or output.startswith("f"):
        return INPUTS
    return INPUTS[:3]  # lambda: position only


class PUPU3InverseDynamics(Pupu3Slave):
    description = "Inverse dynamics of the translational 3-PUU parallel robot (recursive virtual work)"
    dependencies: ClassVar[dict[str, tuple[str, ...]]] = {name: _dependencies(name) for name in OUTPUT_COLUMNS}
    """Output -> the inputs it depends on directly (read by the builder for ModelStructure)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults = RobotParameters()
        scalars = defaults.scalars()
        self._values = (0.0,) * len(OUTPUT_COLUMNS)
        self._model = None
        self._register(scalars, INPUTS,
                       [0.0, 0.0, defaults.h, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], OUTPUT_COLUMNS)
        self._last_request, self._last_pick = None, None

    def set_real(self, vrs, values):
        if vrs == self._input_vrs:  # all nine inputs at once: the master's usual call
            self._inputs[:] = values
            self._stale = True
            return
        self._set_each(vrs, values)

    def get_real(self, vrs):
        if self._stale:
            self._refresh()
        if self._failure is not None:
            self._refuse(*self._failure)
        if vrs != self._last_request:
            if not all(vr in self._output_index for vr in vrs):
                values = self._get_each(vrs)
                return [0.0] * len(vrs) if values is None else values
            self._last_request, self._last_pick = vrs, itemgetter(*(self._output_index[vr] for vr in vrs))
        picked = self._last_pick(self._values)
        return list(picked) if len(vrs) > 1 else [picked]

    def _parameters_changed(self):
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
