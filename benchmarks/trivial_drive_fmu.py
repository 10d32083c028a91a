"""A pythonfmu slave with LeadScrewDrive's 2 inputs and 8 outputs that does no work (a baseline)."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

INPUTS = ("u", "f_load")
OUTPUTS = ("lambda", "lambda_dot", "current", "torque", "speed", "power_electrical", "power_mechanical",
           "temperature_winding")


class PUPU3TrivialDriveBench(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._inputs = [0.0, 0.0]
        for index, name in enumerate(INPUTS):
            self.register_variable(Real(
                name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                getter=lambda index=index: self._inputs[index],
                setter=lambda value, index=index: self._inputs.__setitem__(index, value)))
        for index, name in enumerate(OUTPUTS):
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        getter=lambda index=index: self._inputs[index % 2]))

    def do_step(self, current_time, step_size):
        return True
