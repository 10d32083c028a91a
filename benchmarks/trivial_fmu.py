"""A pythonfmu slave with the inverse-dynamics FMU's 9 inputs and 24 outputs that does no work.

The baseline of ``bench_fmu.py``: what a step costs through pythonfmu and fmpy alone.
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

INPUTS = ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az")
OUTPUTS = tuple(f"{family}_{leg}" for family in ("lambda", "lambda_dot", "lambda_ddot", "f10", "f21", "f32", "f43",
                                                 "f54") for leg in "ABC")


class PUPU3TrivialBench(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._inputs = [0.0] * len(INPUTS)
        for index, name in enumerate(INPUTS):
            self.register_variable(Real(
                name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                getter=lambda index=index: self._inputs[index],
                setter=lambda value, index=index: self._inputs.__setitem__(index, value)))
        for index, name in enumerate(OUTPUTS):
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        getter=lambda index=index: self._inputs[index % len(INPUTS)]))

    def do_step(self, current_time, step_size):
        return True
