"""FMU ``LeadScrewDrive``: one DC motor + gear + lead screw actuator, an FMI 2.0 co-simulation slave.

A thin adapter over ``motor_models.Drive`` (bundled in the FMU's resources). Inputs: terminal
voltage ``u`` [V], ``f_load`` [N], the force the nut must receive (the inverse dynamics'
``f10``), ``load_mass`` [kg], a mass the nut carries that the drive integrates itself (the
coupled co-simulation's diagonal entry of the robot's mass matrix; 0 otherwise), and the current
set point ``current_ref`` [A]. With the parameter ``current_controlled`` = 1 the drive follows
``current_ref`` through its amplifier's current loop (the ``current_loop.*`` parameters: gain,
largest output voltage, continuous and peak current, the peak's duration, rate) and ignores
``u``; with 0 it applies ``u`` and ignores ``current_ref``. Outputs: nut position and velocity,
motor current, torque and speed, electrical and mechanical power, winding temperature, the mean
voltage applied over the last step ``u_mean``; and the drive's interface Jacobian for an implicit
coupling: ``lambda_ddot_next`` [m/s2], the nut's mean acceleration over a step of the parameter
``coupling_step`` [s] from now with the inputs held as set, and its derivatives by ``u``,
``f_load`` and ``current_ref`` (``Drive.coupling_prediction``; direct feedthrough, computed when
read). Every numeric motor, screw and gear figure is a parameter (``motor.resistance``,
``screw.lead``, ``gear.ratio``, ...); 0 marks an unknown optional figure.
The screw's end fixity and rolled/ground kind only enter the sizing checks, not the dynamics,
and are not parameters here.

Each fmi2DoStep advances the drive exactly over the step with its inputs held. The
state outputs have no direct feedthrough; ``power_electrical`` (u i) and ``power_mechanical``
(f_load lambda_dot) follow the inputs as set.

Refusals (each logged with its reason, whatever the host's logging settings; docs/fmus.md):
- fmi2SetReal of a NaN or infinite parameter, of a parameter after initialization, or of an input
  out of range (|u| over ten times the supply voltage, |f_load| over the screw's static load
  rating, load_mass outside [0, 1e6] kg, |current_ref| over ten times the peak current):
  fmi2Error, the old value stays.
- an invalid parameter set: fmi2Error from fmi2ExitInitializationMode and from every later call
  that needs the drive, until the parameters are corrected.
- a step the drive cannot take (its end state past the model's validity: not finite, the nut over
  100 m/s, the winding over 1000 degC): fmi2Discard, the drive stays where it was.
"""

import math
from typing import ClassVar

from pupu3_slave import Pupu3Slave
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
from motor_models.drive import MAX_STEP, CurrentLoop, stops
from motor_models.quantities import (
    COUPLING_OUTPUTS,
    CURRENT_LOOP_PARAMETERS,
    DRIVE_INPUTS,
    GEAR_PARAMETERS,
    MOTOR_PARAMETERS,
    SCREW_PARAMETERS,
    drive_parameters,
)
from pupu3_model import DriveError, ParameterError, Pupu3Error

_OPTIONAL = {"max_speed", "r_th_winding_housing", "r_th_housing_ambient", "tau_winding", "tau_housing",
             "max_winding_temperature", "dynamic_load", "static_load"}  # 0 in the FMU means unknown (None)


class LeadScrewDrive(Pupu3Slave):
    description = "Brushed DC motor turning a lead screw through a gear: voltage and nut force in, nut motion out"
    dependencies: ClassVar[dict[str, tuple[str, ...]]] = {
        **{name: () for name in OUTPUTS}, "power_electrical": ("u",), "power_mechanical": ("f_load", "load_mass"),
        **{name: DRIVE_INPUTS for name in COUPLING_OUTPUTS}}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._drive = None
        self._register(drive_parameters(load_motor(DEFAULT_MOTOR), load_screw(DEFAULT_SCREW), Gear(), 0.0),
                       DRIVE_INPUTS, [0.0] * len(DRIVE_INPUTS), (*OUTPUTS, *COUPLING_OUTPUTS), nested=False)
        self._state_vrs = self._output_vrs[:len(OUTPUTS)]
        self._last_prediction = (0.0,) * len(COUPLING_OUTPUTS)

    def set_real(self, vrs, values):
        if vrs == self._input_vrs:  # u, f_load, load_mass and current_ref at once: the master's usual call
            problem = self._input_problem(values)
            if problem is not None:
                self._refuse(problem)
                return
            self._inputs[:] = values
            return
        self._set_each(vrs, values)

    def get_real(self, vrs):
        if vrs == self._output_vrs:  # every output in order: the master's usual call
            return [*self._outputs(), *self._prediction()]
        if vrs == self._state_vrs:  # every output but the coupling's, in order
            return list(self._outputs())
        index, getters = self._output_index, self._getters
        if any(vr not in getters for vr in vrs):
            self._get_each(vrs)  # refuses the unknown reference
            return [0.0] * len(vrs)
        outputs = self._outputs() if any(vr in index for vr in vrs) else None
        if any(index.get(vr, -1) >= len(OUTPUTS) for vr in vrs):  # the interface Jacobian only when asked
            outputs = (*outputs, *self._prediction())
        return [outputs[index[vr]] if vr in index else float(getters[vr]()) for vr in vrs]

    def _input_problem(self, values):
        drive = self._build(report=False)
        if drive is not None:
            return drive.input_problem(*values)
        for name, value in zip(DRIVE_INPUTS, values, strict=True):
            if not math.isfinite(value):
                return f"input {name} is not finite ({value!r})"
        return None

    def _set_input(self, index, value):
        values = list(self._inputs)
        values[index] = value
        problem = self._input_problem(values)
        if problem is not None:
            self._refuse(problem)
            return
        self._inputs[index] = value

    def _outputs(self):
        drive = self._build()
        if drive is None:
            return (0.0,) * len(OUTPUTS)  # the call fails: _build logged why
        u, f_load, load_mass, _ = self._inputs
        return drive.outputs(u, f_load + load_mass * drive.nut_acceleration)

    def _prediction(self):
        drive = self._build()
        if drive is None:
            return (0.0,) * len(COUPLING_OUTPUTS)
        u, f_load, load_mass, current_ref = self._inputs
        values = drive.coupling_prediction(u, f_load, load_mass, self._parameters["coupling_step"], current_ref)
        for name, value in zip(COUPLING_OUTPUTS, values, strict=True):
            if not math.isfinite(value):  # as the native glue: refused, the last valid values kept
                self._refuse(f"output {name} would not be finite ({value:g})", Fmi2Status.discard)
                return self._last_prediction
        self._last_prediction = values
        return values

    def _parameters_changed(self):
        self._drive, self._failure = None, None

    def _build(self, report=True):
        if self._drive is None and self._failure is None:
            v = self._parameters
            try:
                motor = DCMotor(name="motor", **{
                    n: (None if n in _OPTIONAL and v[f"motor.{n}"] == 0.0 else v[f"motor.{n}"])
                    for n in MOTOR_PARAMETERS})
                screw = LeadScrew(name="screw", **{
                    n: (None if n in _OPTIONAL and v[f"screw.{n}"] == 0.0 else v[f"screw.{n}"])
                    for n in SCREW_PARAMETERS})
                gear = Gear(**{n: v[f"gear.{n}"] for n in GEAR_PARAMETERS})
                if not 0.0 < v["coupling_step"] <= MAX_STEP:
                    raise ParameterError(f"coupling_step must lie in (0, {MAX_STEP:g}] s, got {v['coupling_step']!r}")
                if v["current_controlled"] not in (0.0, 1.0):
                    raise ParameterError(f"current_controlled must be 0 or 1, got {v['current_controlled']!r}")
                loop = (CurrentLoop(**{n: v[f"current_loop.{n}"] for n in CURRENT_LOOP_PARAMETERS})
                        if v["current_controlled"] == 1.0 else None)
                self._drive = Drive(motor, screw, gear, lambda0=v["lambda0"], **stops(v["stroke_min"], v["stroke_max"]),
                                    current_loop=loop)
            except Pupu3Error as error:
                self._failure = f"invalid parameters: {type(error).__name__}: {error}"
        if self._drive is None and report:
            self._refuse(self._failure)
        return self._drive

    def _output(self, index):
        return self._outputs()[index] if index < len(OUTPUTS) else self._prediction()[index - len(OUTPUTS)]

    def exit_initialization_mode(self):
        if self._build() is not None:
            problem = self._drive.input_problem(*self._inputs)
            if problem is not None:
                self._refuse(f"initial input: {problem}")
                return
            self._initialized = True

    def do_step(self, current_time, step_size):
        self._time = current_time
        drive = self._build()
        if drive is None:
            return False
        u, f_load, load_mass, current_ref = self._inputs
        try:
            drive.step(u, f_load, step_size, load_mass, current_ref)
        except DriveError as error:
            self._refuse(str(error), Fmi2Status.discard)
            return False
        self._time = current_time + step_size
        return True
