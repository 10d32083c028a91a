"""FMU ``PUPU3Mechanics``: the 3-PUU robot seen from its actuators, an FMI 2.0 co-simulation slave.

A thin adapter over ``pupu3_model.mechanics`` (bundled in the FMU's resources). Inputs are the
nut motions ``lambda_*``, ``lambda_dot_*``, ``lambda_ddot_*`` (legs A, B, C), and what the drives
say of the coming step: ``lambda_ddot_free_*``, ``lambda_ddot_per_newton_*`` (their interface
Jacobians) and ``load_mass_*`` (the mass each carries itself). Outputs what a drive needs to feel
the robot: the platform's pose, velocity and acceleration (``x .. az``), the actuator and joint
forces of that actual motion (``f10_* .. f54_*``), the actuator-space mass matrix (``mass_AA ..
mass_CC``) and the bias ``bias_*``, with ``f10 = M lambda_ddot + h``, and ``f_load_*``, the forces
the drives must receive over the coming step for robot and drives to agree on it
(``coupled_nut_forces``; with the coupling inputs at 0, h).

Outputs have direct feedthrough, computed when read; the forward kinematics continues from the
pose of the last evaluation (the first from the central configuration, checked against the
inverse geometry). M, h and f_load are computed only when one of them is read.

Refusals (each logged with its reason, whatever the host's logging settings; docs/fmus.md):
- fmi2SetReal of a NaN or infinite parameter, or of a parameter after initialization: fmi2Error,
  the old value stays. An invalid parameter set: fmi2Error from fmi2ExitInitializationMode and
  from every later call that needs the model, until the parameters are corrected.
- nut positions no pose can take, a singular pose, a NaN input or a motion out of range:
  fmi2Discard from the fmi2GetReal and fmi2DoStep that need them; the outputs keep their last
  valid values (never NaN). Valid inputs afterwards give valid outputs again.
"""

import math
from typing import ClassVar

from pupu3_slave import Pupu3Slave
from pythonfmu.enums import Fmi2Status

from pupu3_model import FORCE_FAMILIES, LEGS, MOTION_INPUTS, ParameterError, Pupu3Error, RobotParameters
from pupu3_model.mechanics import (
    BIAS_OUTPUTS,
    COUPLED_OUTPUTS,
    COUPLING_INPUTS,
    MASS_OUTPUTS,
    MECHANICS_INPUTS,
    MECHANICS_OUTPUTS,
    NUT_INPUTS,
    ActuatorSpaceModel,
    coupled_nut_forces,
)

FORCES = tuple(f"{family}_{leg}" for family in FORCE_FAMILIES for leg in LEGS)
MASSES, BIASES, OUTPUTS = MASS_OUTPUTS, BIAS_OUTPUTS, MECHANICS_OUTPUTS


def _dependencies(output: str) -> tuple[str, ...]:
    positions, speeds = NUT_INPUTS[:3], NUT_INPUTS[:6]
    if output in ("x", "y", "z") or output in MASSES:
        return positions
    if output in ("vx", "vy", "vz") or output in BIASES:
        return speeds
    if output in COUPLED_OUTPUTS:
        return (*speeds, *COUPLING_INPUTS)
    return NUT_INPUTS


class PUPU3Mechanics(Pupu3Slave):
    description = "The 3-PUU robot in actuator space: nut motions in, pose, forces, M and h out"
    dependencies: ClassVar[dict[str, tuple[str, ...]]] = {name: _dependencies(name) for name in OUTPUTS}
    """Output -> the inputs it depends on directly (read by the builder for ModelStructure)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        scalars = RobotParameters().scalars()
        self._motion = (0.0, 0.0, RobotParameters().h, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self._forces = (0.0,) * len(FORCES)
        self._mass = (0.0,) * (len(MASSES) + len(BIASES) + len(COUPLED_OUTPUTS))
        self._model = None
        self._pose = None  # the last pose found: the next forward kinematics starts there
        self._mass_stale = True
        self._register(scalars, MECHANICS_INPUTS, [0.0] * len(MECHANICS_INPUTS), OUTPUTS)

    def get_real(self, vrs):
        values = self._get_each(vrs)
        if values is None:
            return [0.0] * len(vrs)
        if self._failure is not None:
            self._refuse(*self._failure)
        return values

    def _parameters_changed(self):
        self._model, self._pose = None, None
        self._stale = self._mass_stale = True

    def _set_input(self, index, value):
        self._inputs[index] = float(value)
        self._mass_stale = True
        # the coupling's inputs move f_load only, unless the last evaluation failed: then all again
        self._stale = self._stale or index < len(NUT_INPUTS) or self._failure is not None

    def _output(self, index):
        if index < len(MOTION_INPUTS) + len(FORCES):
            if self._stale:
                self._refresh()
            values = self._motion + self._forces
            return values[index]
        if self._mass_stale:
            self._refresh_mass()
        return self._mass[index - len(MOTION_INPUTS) - len(FORCES)]

    def _fail(self, error):
        if isinstance(error, ParameterError):
            self._failure = (f"invalid parameters: {error}", Fmi2Status.error)
        else:
            self._failure = (f"{type(error).__name__}: {error}", Fmi2Status.discard)

    def _ensure_model(self):
        if self._model is None:
            self._model = ActuatorSpaceModel(RobotParameters(**self._parameters))
        return self._model

    def _refresh(self):
        self._stale = False
        try:
            model = self._ensure_model()
            lam, lam_dot, lam_ddot = self._inputs[0:3], self._inputs[3:6], self._inputs[6:9]
            position, velocity, acceleration = model.platform_motion(
                lam, lam_dot, lam_ddot, self._pose, self._time, check=self._pose is None)
            out = model.inverse.evaluate_tuple(position, velocity, acceleration, self._time)
            self._pose = position
            self._motion = (*position, *velocity, *acceleration)
            self._forces = out[9:24]
            self._failure = None
        except (Pupu3Error, ArithmeticError, ValueError) as error:  # the user's input: say so, keep the last
            self._fail(error)

    def _refresh_mass(self):
        self._mass_stale = False
        if self._stale:
            self._refresh()
        if self._failure is not None:
            return
        try:
            state = self._ensure_model().state(self._inputs[0:3], self._inputs[3:6], guess=self._pose,
                                               time=self._time, check=False)
            mass = tuple(value for row in state.mass_matrix for value in row)
            free, per_newton, carried = self._inputs[9:12], self._inputs[12:15], self._inputs[15:18]
            loads = coupled_nut_forces(mass, state.bias, carried, free, per_newton)
            for name, value in zip(COUPLED_OUTPUTS, loads, strict=True):
                if not math.isfinite(value):  # a NaN coupling input, or a system with no solution
                    raise ValueError(f"output {name} would not be finite ({value:g})")
            self._mass = (*mass, *state.bias, *loads)
        except (Pupu3Error, ArithmeticError, ValueError) as error:
            self._fail(error)
