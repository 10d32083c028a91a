"""FMU ``LeadScrewDrive``: one DC motor + gear + lead screw actuator, an FMI 2.0 co-simulation slave.

A thin adapter over ``motor_models.Drive`` (bundled in the FMU's resources). Inputs: terminal
voltage ``u`` [V], ``f_load`` [N], the force the nut must receive (the inverse dynamics'
``f10``), and ``load_mass`` [kg], a mass the nut carries that the drive integrates itself (the
coupled co-simulation's diagonal entry of the robot's mass matrix; 0 otherwise). Outputs: nut
position and velocity, motor current, torque and speed, electrical and mechanical power,
winding temperature. Every numeric motor, screw and gear figure is a parameter
(``motor.resistance``, ``screw.lead``, ``gear.ratio``, ...); 0 marks an unknown optional figure.
The screw's end fixity and rolled/ground kind only enter the sizing checks, not the dynamics,
and are not parameters here.

Each fmi2DoStep advances the drive exactly over the step with its inputs held. The
state outputs have no direct feedthrough; ``power_electrical`` (u i) and ``power_mechanical``
(f_load lambda_dot) follow the inputs as set. A NaN or infinite input, or an invalid parameter
set, is logged with category logStatusError and the step returns fmi2Discard without moving.
"""

import math
from typing import ClassVar

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from motor_models import (
    DEFAULT_MOTOR,
    DEFAULT_SCREW,
    OUTPUTS,
    DCMotor,
    Drive,
    Gear,
    LeadScrew,
    load_motor,
    load_screw,
)
from motor_models.quantities import DRIVE_INPUTS, GEAR_PARAMETERS, MOTOR_PARAMETERS, SCREW_PARAMETERS, drive_parameters
from pupu3_model import Pupu3Error, __version__
from pupu3_model.quantities import description

_OPTIONAL = {"max_speed", "r_th_winding_housing", "r_th_housing_ambient", "tau_winding", "tau_housing",
             "max_winding_temperature", "dynamic_load", "static_load"}  # 0 in the FMU means unknown (None)


class LeadScrewDrive(Fmi2Slave):
    author = "pupu3 developers"
    license = "MIT"
    version = __version__
    description = "Brushed DC motor turning a lead screw through a gear: voltage and nut force in, nut motion out"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=3.0, step_size=0.001)
    dependencies: ClassVar[dict[str, tuple[str, ...]]] = {
        **{name: () for name in OUTPUTS}, "power_electrical": ("u",), "power_mechanical": ("f_load", "load_mass")}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._values = drive_parameters(load_motor(DEFAULT_MOTOR), load_screw(DEFAULT_SCREW), Gear(), 0.0)
        self._inputs = [0.0, 0.0, 0.0]
        self._drive = None
        self._failure = None
        for name in self._values:
            self.register_variable(Real(
                name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                initial=Fmi2Initial.exact, description=description(name),
                getter=lambda name=name: self._values[name],
                setter=lambda value, name=name: self._set_parameter(name, value)), nested=False)
        for index, name in enumerate(DRIVE_INPUTS):
            self.register_variable(Real(
                name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                description=description(name), getter=lambda index=index: self._inputs[index],
                setter=lambda value, index=index: self._inputs.__setitem__(index, value)))
        for index, name in enumerate(OUTPUTS):
            self.register_variable(Real(
                name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                initial=Fmi2Initial.calculated, description=description(name),
                getter=lambda index=index: self._output(index)))

        # get_real is called for every read: compute the outputs once per call, not once per variable
        self._output_index = {v.value_reference: i for i, v in enumerate(
            v for v in self.vars.values() if v.causality == Fmi2Causality.output)}
        self._getters = {vr: v.getter for vr, v in self.vars.items()}
        self._setters = {vr: v.setter for vr, v in self.vars.items() if v.setter is not None}
        self._input_vrs = [v.value_reference for v in self.vars.values() if v.causality == Fmi2Causality.input]
        self._output_vrs = [v.value_reference for v in self.vars.values() if v.causality == Fmi2Causality.output]

    def set_real(self, vrs, values):
        if vrs == self._input_vrs:  # u and f_load at once: the master's usual call
            self._inputs[:] = values
            return
        setters = self._setters
        for vr, value in zip(vrs, values, strict=True):
            setters[vr](value)

    def get_real(self, vrs):
        if vrs == self._output_vrs:  # every output in order: the master's usual call
            return list(self._outputs())
        index, getters = self._output_index, self._getters
        outputs = self._outputs() if any(vr in index for vr in vrs) else None
        return [outputs[index[vr]] if vr in index else float(getters[vr]()) for vr in vrs]

    def _outputs(self):
        drive = self._build()
        if drive is None:
            return (0.0,) * len(OUTPUTS)
        u, f_load, load_mass = self._inputs
        return drive.outputs(u, f_load + load_mass * drive.nut_acceleration)

    def _set_parameter(self, name, value):
        self._values[name] = float(value)
        self._drive = None

    def _build(self):
        if self._drive is not None or self._failure is not None:
            return self._drive
        v = self._values
        try:
            motor = DCMotor(name="motor", **{
                n: (None if n in _OPTIONAL and v[f"motor.{n}"] == 0.0 else v[f"motor.{n}"]) for n in MOTOR_PARAMETERS})
            screw = LeadScrew(name="screw", **{
                n: (None if n in _OPTIONAL and v[f"screw.{n}"] == 0.0 else v[f"screw.{n}"]) for n in SCREW_PARAMETERS})
            gear = Gear(**{n: v[f"gear.{n}"] for n in GEAR_PARAMETERS})
            self._drive = Drive(motor, screw, gear, lambda0=v["lambda0"])
        except Pupu3Error as error:
            self._fail(f"{type(error).__name__}: {error}")
        return self._drive

    def _fail(self, message):
        if message != self._failure:
            self.log(message, Fmi2Status.error, "logStatusError")
        self._failure = message

    def _output(self, index):
        return self._outputs()[index]

    def exit_initialization_mode(self):
        self._build()

    def do_step(self, current_time, step_size):
        drive = self._build()
        if drive is None:
            return False
        u, f_load, load_mass = self._inputs
        for name, value in zip(DRIVE_INPUTS, self._inputs, strict=True):
            if not math.isfinite(value):
                self._fail(f"input {name} is not finite ({value!r}) at t = {current_time:.6g} s:"
                           " the drive does not move")
                return False
        if load_mass < 0.0:
            self._fail(f"input load_mass must be >= 0 kg, got {load_mass!r} at t = {current_time:.6g} s")
            return False
        self._failure = None
        drive.step(u, f_load, step_size, load_mass)
        return True
