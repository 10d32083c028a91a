"""The fixed-step co-simulation master: the robot, the controller of each leg, three lead-screw drives.

At each communication point t_k = t0 + k h:

1. the reference trajectory's sample at t_k goes into the controller's inverse dynamics (the
   robot the controller believes in), which returns (direct feedthrough, same instant) the
   reference nut motion lambda_ref, lambda_dot_ref, lambda_ddot_ref and the force f10 it
   expects each nut to need;
2. each leg's controller compares lambda_ref(t_k) with its drive's nut position at t_k (its state,
   no delay): with ``control="cascade"`` (the default) the amplifier's position and speed loops
   (``motor_models.cascade``) return the current set point i_ref,k, with the velocity and current
   feedforward of the reference, and the drive's amplifier closes its current loop within the
   step (``motor_models.drive.CurrentLoop``); with ``control="voltage"`` one voltage-mode PID adds
   the feedforward voltage of that expected force and returns u_k;
3. the load each drive feels: with ``load="coupled"`` (the default) the robot itself at the
   drives' actual nut motion (forward kinematics, then the actuator-space dynamics f10 =
   M lambda_ddot + h, docs/drives.md): each drive integrates the mass its nut carries when the
   nuts accelerate alike (``carried_masses``) inside its exact step, and receives the rest of
   the robot's force, held over the step and solved so that the drives' accelerations over the
   step (their interface Jacobians, ``Drive.coupling_prediction``) and the robot's forces agree
   (``coupled_nut_forces``); with ``load="reference"`` the reference's f10, as if the robot
   followed the reference exactly;
4. every component steps from t_k to t_{k+1} with u_k and its load held.

So the command and the load are held over the step (zero-order hold); the measurement is not delayed. A
row of the time series at t holds the drives' state at t, the forces of the actual motion at t
(f10 and the joint forces, with the nut accelerations of the step just finished, zero at the
start from rest) and the voltage applied just before t, so power_electrical = u current there;
the first row has the drives at rest with no voltage applied yet. With the cascade, u is the mean
voltage the current loop applied over the step (the drive's ``u_mean``) and current_ref the set
point held over the step that starts at t.

Two backends run the same loop: ``"fmu"`` through the FMUs and fmpy, ``"python"`` with the
packages stepped directly (no FMI). They give the same numbers.
"""

from __future__ import annotations

import dataclasses
import pickle
import sys
import warnings
from dataclasses import dataclass, field
from math import inf, isfinite
from pathlib import Path

import numpy as np

from motor_models import (
    DEFAULT_AMPLIFIER,
    DEFAULT_MOTOR,
    DEFAULT_SCREW,
    Amplifier,
    CurrentLoop,
    DCMotor,
    Drive,
    Gear,
    LeadScrew,
    load_amplifier,
    load_motor,
    load_screw,
)
from motor_models import OUTPUTS as DRIVE_OUTPUTS
from motor_models.cascade import CascadeController, CascadeDesign, design_cascade
from motor_models.control_design import LoopMargins, PidController, PidDesign, design_pid, loop_margins
from motor_models.quantities import COUPLING_OUTPUTS, DRIVE_INPUTS, drive_parameters
from pupu3_model import (
    FORCE_FAMILIES,
    LEGS,
    MOTION_INPUTS,
    OUTPUT_COLUMNS,
    InverseDynamicsModel,
    RobotParameters,
    SingularityError,
    Trajectory,
    TrajectoryError,
    WorkspaceError,
    inverse_dynamics,
)
from pupu3_model.errors import DriveError
from pupu3_model.mechanics import (
    COUPLED_OUTPUTS,
    COUPLING_INPUTS,
    NUT_INPUTS,
    ActuatorSpaceModel,
    carried_masses,
    coupled_nut_forces,
    platform_poses,
)
from pupu3_model.trajectories import time_grid

from ..record import entry, run_inputs
from .summary import (
    SETTLING_TIME,
    CascadeSummary,
    ControllerSummary,
    CosimSummary,
    run_warnings,
    stop_contacts,
    summarize,
)
from .voltages import VoltageSchedule

LOADS = ("coupled", "reference")
CONTROLS = ("cascade", "voltage")
PER_LEG_COLUMNS = ("lambda_ref", "lambda", "error", "f10", "f21", "f32", "f43", "f54", "u", "current", "torque",
                   "speed", "power_electrical", "power_mechanical", "temperature_winding", "current_ref")
"""Per-leg columns of the time series (each with the leg's suffix), in order."""


@dataclass(frozen=True)
class CosimConfig:
    """What to simulate besides the robot and the trajectory.

    ``dt`` [s] is the communication step and the controller period. ``control`` is
    ``"cascade"`` (the amplifier's current loop in the drive, its speed and position loops in
    the controller: ``amplifier``, default :data:`motor_models.DEFAULT_AMPLIFIER`, supplied at the
    motor's supply voltage) or ``"voltage"`` (one voltage-mode PID per leg, no amplifier).
    ``crossover_hz`` is the position loop's; None picks the highest the drive allows (see
    ``design_cascade``, ``design_pid``). ``current_limit`` [A] or None (the cascade's current
    loop also keeps within the amplifier's own limits).
    ``load`` is ``"coupled"`` (the robot's mechanics at the actual motion) or ``"reference"``
    (the reference's forces). ``controller_params`` is the robot the controller believes in
    (its reference forces and feedforward; default: the plant's). ``voltages`` drives the
    plant open loop with these terminal voltages instead of the controllers.
    ``controller_drive`` is the (motor, screw, gear) the controller believes in: its loops'
    design, its current loop's tuning and its feedforward (default: the plant's ``motor``,
    ``screw``, ``gear``). A Monte Carlo case drives a sampled plant under the loops commissioned on
    the catalog's drive (``pupu3.sizing.odds``).
    """

    motor: DCMotor = field(default_factory=lambda: load_motor(DEFAULT_MOTOR))
    screw: LeadScrew = field(default_factory=lambda: load_screw(DEFAULT_SCREW))
    gear: Gear = field(default_factory=Gear)
    dt: float = 1e-3
    crossover_hz: float | None = None
    phase_margin_deg: float = 60.0
    feedforward: bool = True
    current_limit: float | None = None
    load: str = "coupled"
    controller_params: RobotParameters | None = None
    voltages: VoltageSchedule | None = None
    control: str = "cascade"
    amplifier: Amplifier | None = None
    controller_drive: tuple[DCMotor, LeadScrew, Gear] | None = None

    def __post_init__(self) -> None:
        if self.load not in LOADS:
            raise ValueError(f"load must be one of {', '.join(LOADS)}, got {self.load!r}")
        if self.control not in CONTROLS:
            raise ValueError(f"control must be one of {', '.join(CONTROLS)}, got {self.control!r}")

    @property
    def believed_drive(self) -> tuple[DCMotor, LeadScrew, Gear]:
        """The (motor, screw, gear) the controller believes in: ``controller_drive``, else the plant's."""
        return self.controller_drive or (self.motor, self.screw, self.gear)

    @property
    def cascaded(self) -> bool:
        """Whether the amplifier's cascade controls the drives (not open loop, not voltage mode)."""
        return self.control == "cascade" and self.voltages is None

    def current_loop(self) -> CurrentLoop | None:
        """The drives' current loop: the amplifier's on the motor (None voltage-controlled)."""
        if not self.cascaded:
            return None
        amplifier = self.amplifier or load_amplifier(DEFAULT_AMPLIFIER)
        return CurrentLoop.of(amplifier, self.believed_drive[0], current_limit=self.current_limit)


@dataclass
class CosimResult:
    """Time series (columns by name, each (N,)), its summary, and the loop design."""

    columns: dict[str, np.ndarray]
    summary: CosimSummary
    design: PidDesign | CascadeDesign | None  # None: driven open loop
    config: CosimConfig


# ---------------------------------------------------------------------- components
class _PythonInverseDynamics:
    def __init__(self, params: RobotParameters):
        self.model = InverseDynamicsModel(params)

    def evaluate(self, inputs, time):
        return self.model.evaluate_tuple(inputs[0:3], inputs[3:6], inputs[6:9], time)  # OUTPUT_COLUMNS

    def step(self, time, h):
        pass

    def close(self):
        pass


class _FmuInverseDynamics:
    def __init__(self, path: Path, params: RobotParameters, first_inputs):
        from pupu3.fmi import Slave

        self.slave = Slave(path, "inverse_dynamics", params.scalars())
        self.slave.initialize(0.0, dict(zip(MOTION_INPUTS, first_inputs, strict=True)))
        self._set, self._get = self.slave.real_setter(MOTION_INPUTS), self.slave.real_getter(OUTPUT_COLUMNS)
        self.step = self.slave.stepper()

    def evaluate(self, inputs, time):
        self._set(inputs)
        return self._get()

    def close(self):
        self.slave.close()


class _ReferenceLoad:
    """The load of ``load="reference"``: each drive receives the reference's f10, no mass."""

    coupled = False

    def forces(self, ref, lam, lam_dot, lam_ddot, free, per_newton, time):
        return ref[9:24]  # f10, f21, f32, f43, f54 of A, B, C

    def close(self):
        pass


class _PythonMechanics:
    """The load of ``load="coupled"``: the robot solved at the drives' actual nut motion.

    ``forces`` returns f10 and the joint forces (A, B, C per family) of the actual motion, then
    the forces the drives must receive over the coming step, given what they say of it (``free``
    and ``per_newton``) and what they carry (``carried``): the mechanics FMU's outputs
    ``f10_A .. f54_C`` and ``f_load_A .. f_load_C``.
    """

    coupled = True

    def __init__(self, params: RobotParameters, start: tuple[float, float, float], carried):
        self.model = ActuatorSpaceModel(params)
        self.pose = tuple(float(v) for v in start)
        self._carried = carried
        self._first = True

    def forces(self, ref, lam, lam_dot, lam_ddot, free, per_newton, time):
        model = self.model
        # from the motion's checked start on, each pose continues the last
        state, forces = model.state_and_forces(lam, lam_dot, lam_ddot, self.pose, time, check=self._first)
        self._first = False
        self.pose = state.position
        mass = tuple(value for row in state.mass_matrix for value in row)
        loads = coupled_nut_forces(mass, state.bias, self._carried, free, per_newton)
        if not isfinite(loads[0] + loads[1] + loads[2]):  # the FMU discards these (FmuError)
            raise DriveError(f"the robot and the drives cannot be coupled at t = {time:.6g} s: the nut forces of"
                             " the coming step would not be finite; use --load reference")
        return (*forces, *loads)

    def close(self):
        pass


class _FmuMechanics:
    """:class:`_PythonMechanics` through the ``PUPU3Mechanics`` FMU: the same numbers."""

    coupled = True

    def __init__(self, path: Path, params: RobotParameters, lam0, carried, h: float):
        from pupu3.fmi import Slave
        self._h = h
        self.slave = Slave(path, "mechanics", params.scalars())
        carrying = {f"load_mass_{leg}": m for leg, m in zip(LEGS, carried, strict=True)}  # for the whole run
        self.slave.initialize(0.0, {**dict(zip(NUT_INPUTS, [*lam0, *[0.0] * 6], strict=True)), **carrying})
        self._set = self.slave.real_setter((*NUT_INPUTS, *COUPLING_INPUTS[:6]))
        forces = [f"{family}_{leg}" for family in FORCE_FAMILIES for leg in LEGS]
        self._get = self.slave.real_getter([*forces, *COUPLED_OUTPUTS])  # one call a step
        self._step = self.slave.stepper()

    def forces(self, ref, lam, lam_dot, lam_ddot, free, per_newton, time):
        self._set([*lam, *lam_dot, *lam_ddot, *free, *per_newton])
        values = self._get()
        self._step(time, self._h)
        return values

    def close(self):
        self.slave.close()


def _inputs(command: float, current_controlled: bool) -> tuple[float, float]:
    """(u, current_ref) of a leg's ``command``: its current set point or its voltage."""
    return (0.0, command) if current_controlled else (command, 0.0)


class _PythonDrive:
    """A drive stepped in Python; in the coupled mode ``outputs`` ends with its interface
    Jacobian (COUPLING_OUTPUTS), as the FMU's do. ``step`` takes the leg's command: its current
    set point with a ``current_loop``, else its voltage."""

    def __init__(self, motor, screw, gear, lambda0, load_mass: float, coupled: bool, h: float, stops=(-inf, inf),
                 current_loop: CurrentLoop | None = None):
        self.drive = Drive(motor, screw, gear, lambda0, *stops, current_loop=current_loop)
        self._h = h
        self._current = current_loop is not None
        self._prediction = self.drive.coupling_prediction(0.0, 0.0, load_mass, h) if coupled else ()

    def outputs(self):
        return (*self.drive.outputs(), *self._prediction)

    def step(self, command, f_load, load_mass, time, h):
        drive = self.drive
        u, current_ref = _inputs(command, self._current)
        drive.step(u, f_load, h, load_mass, current_ref)
        if self._prediction:
            self._prediction = drive.coupling_prediction(u, f_load, load_mass, self._h, current_ref)

    def close(self):
        pass


class _FmuDrive:
    """A drive FMU; in the coupled mode ``outputs`` reads its interface Jacobian in the same call."""

    def __init__(self, path: Path, motor, screw, gear, lambda0, name: str, load_mass: float, coupled: bool,
                 h: float, stops=(-inf, inf), current_loop: CurrentLoop | None = None):
        from pupu3.fmi import Slave

        self._current = current_loop is not None
        self.slave = Slave(path, name, drive_parameters(motor, screw, gear, lambda0, h, *stops, current_loop))
        self.slave.initialize(0.0, {"load_mass": load_mass})
        self._set = self.slave.real_setter(DRIVE_INPUTS)
        self._step = self.slave.stepper()
        self.outputs = self.slave.real_getter((*DRIVE_OUTPUTS, *COUPLING_OUTPUTS) if coupled else DRIVE_OUTPUTS)

    def step(self, command, f_load, load_mass, time, h):
        u, current_ref = _inputs(command, self._current)
        self._set((u, f_load, load_mass, current_ref))
        self._step(time, h)

    def close(self):
        self.slave.close()


# ---------------------------------------------------------------------- the loop
def on_grid(trajectory: Trajectory, dt: float) -> Trajectory:
    """The trajectory at t0 + k dt (linear interpolation of position, velocity, acceleration)."""
    grid = time_grid(trajectory.duration, dt, float(trajectory.time[0])) if trajectory.duration > 0 else None
    if grid is None:
        raise TrajectoryError(f"{trajectory.name}: a co-simulation needs a trajectory longer than one sample")
    if len(grid) == len(trajectory) and np.allclose(grid, trajectory.time, rtol=0, atol=1e-12):
        return trajectory

    def resample(values):
        return np.column_stack([np.interp(grid, trajectory.time, values[:, j]) for j in range(3)])

    return Trajectory(grid, resample(trajectory.position), resample(trajectory.velocity),
                      resample(trajectory.acceleration), name=trajectory.name)


def run_cosimulation(params: RobotParameters, trajectory: Trajectory, config: CosimConfig | None = None,
                     backend: str = "fmu", fmu_dir: str | Path | None = None,
                     progress: bool | None = None, fmu: str | None = None) -> CosimResult:
    """Co-simulate the robot's three actuators along ``trajectory``.

    ``backend`` is ``"fmu"`` (the FMUs through fmpy, from ``fmu_dir`` if given; else the native
    ones from the user's cache folder, built there once, and the pythonfmu ones built once per
    process into a temporary folder: :func:`pupu3.fmi.process_fmu_dir`) or ``"python"`` (the
    same models without FMI). ``fmu`` chooses the FMUs' build, ``"native"`` or ``"python"``
    (pythonfmu); by default native where this machine can build them (a C compiler), else
    pythonfmu. ``progress`` shows a progress bar (default: when stderr is a terminal).
    """
    config = config or CosimConfig()
    motion = on_grid(trajectory, config.dt)
    inputs = motion.samples().tolist()
    times = motion.time
    h = config.dt
    if backend not in ("fmu", "python"):
        raise ValueError(f"backend must be 'fmu' or 'python', got {backend!r}")
    if fmu not in (None, "native", "python"):
        raise ValueError(f"fmu must be 'native' or 'python', got {fmu!r}")
    if backend == "fmu" and fmu is None:
        from pupu3.fmi import built_fmu, fmu_kind, native_available

        if fmu_dir is not None:  # the build the folder holds
            fmu = fmu_kind(built_fmu("PUPU3InverseDynamics", fmu_dir))
        else:
            fmu = "native" if native_available() else "python"
            if fmu == "native":
                from fmu_src.native.build import NativeBuildError
                from pupu3.fmi import process_fmu_dir

                try:
                    fmu_dir = process_fmu_dir("native")
                except NativeBuildError as error:  # a compiler that cannot build here: the pythonfmu FMUs do
                    warnings.warn(f"{error}; co-simulating through the pythonfmu FMUs instead", stacklevel=2)
                    fmu = "python"
    models = {"native": "native FMUs", "python": "pythonfmu FMUs"}[fmu] if backend == "fmu" else "Python, without FMI"

    plan = _plan(params, motion, config, inputs, times)
    believed, coupled, lambda0, controllers, current_loop, carried, stops = (
        plan.believed, plan.coupled, plan.lambda0, plan.controllers, plan.current_loop, plan.carried, plan.stops)
    components = []
    try:
        plant = _ReferenceLoad()
        if backend == "fmu":
            from pupu3.fmi import built_fmu, process_fmu_dir

            fmu_dir = process_fmu_dir(fmu) if fmu_dir is None else fmu_dir
            if coupled:
                plant = _FmuMechanics(built_fmu("PUPU3Mechanics", fmu_dir), params, lambda0, carried, h)
                components.append(plant)
            reference = _FmuInverseDynamics(built_fmu("PUPU3InverseDynamics", fmu_dir), believed, inputs[0])
            components.append(reference)
            drive_path = built_fmu("LeadScrewDrive", fmu_dir)
            drives = []
            for j, leg in enumerate(LEGS):
                drives.append(_FmuDrive(drive_path, config.motor, config.screw, config.gear, lambda0[j],
                                        f"drive_{leg}", carried[j], coupled, h, stops, current_loop))
                components.append(drives[-1])
        else:
            if coupled:
                plant = _PythonMechanics(params, tuple(motion.position[0]), carried)
            reference = _PythonInverseDynamics(believed)
            drives = [_PythonDrive(config.motor, config.screw, config.gear, lambda0[j], carried[j], coupled, h,
                                   stops, current_loop) for j in range(3)]
        table = _loop(times, inputs, h, reference, plant, drives, controllers, carried, config, progress,
                      current_loop is not None)
    finally:
        for component in reversed(components):
            component.close()

    return _finish(params, config, motion, plan, table, models)


@dataclass
class _Plan:
    """What a run needs before it steps: the controller's robot, the start, the loops."""

    believed: RobotParameters
    coupled: bool
    lambda0: tuple
    design: PidDesign | CascadeDesign | None
    controllers: list | None
    pose_margins: list | None
    current_loop: CurrentLoop | None
    carried: tuple
    stops: tuple


def _plan(params: RobotParameters, motion: Trajectory, config: CosimConfig, inputs: list, times,
          designs: dict | None = None) -> _Plan:
    """The controller's robot and loops, the start at rest, the masses the drives carry.

    ``designs``: loop designs already made along this ``motion``, by what they depend on (an
    ensemble's cases under one commissioning share theirs); the new one is added."""
    h = config.dt
    # the controller's robot has no end stops: a reference that runs into one is simulated, the
    # plant's stops stopping its nut, and flagged (summary.end_stops), not refused
    believed = dataclasses.replace(config.controller_params or params, stroke_min=-inf, stroke_max=inf)
    coupled = config.load == "coupled"
    first = InverseDynamicsModel(params).evaluate(inputs[0][0:3], inputs[0][3:6], inputs[0][6:9], float(times[0]))
    lambda0 = first[0:3]  # the robot starts at rest at the motion's first pose
    design_drive = Drive(*config.believed_drive)
    # the plant the controller believes in: with the robot in the loop, each drive carries its
    # diagonal mass of M; designed at the start pose, checked at the middle and end poses
    motor = config.believed_drive[0]
    current_loop = config.current_loop()
    pose_margins = None
    key = None
    if designs is not None:  # what a design depends on: the controller's beliefs and targets
        key = pickle.dumps((believed, config.believed_drive, config.amplifier, config.crossover_hz,
                            config.phase_margin_deg, config.current_limit, config.control, coupled, h))
    if current_loop is not None:
        design = designs.get(key) if key is not None else None
        if design is None:
            design = design_cascade(design_drive, current_loop, _design_mass_matrices(believed, motion, coupled), h,
                                    config.crossover_hz, config.phase_margin_deg)
            if key is not None:
                designs[key] = design
        controllers = [CascadeController(design, design_drive.travel_per_radian, current_loop.peak_current)
                       for _ in LEGS]
    elif config.voltages is None:
        design, pose_margins = _designed_loop(config, design_drive, believed, motion, coupled, h)
        controllers = [PidController(design, motor.supply_voltage, config.current_limit, motor.resistance,
                                     motor.torque_constant) for _ in LEGS]
    else:  # open loop: no controller runs, so none is designed (a drive no PID suits may still be driven)
        design, controllers = None, None

    if config.voltages is not None:
        config.voltages.check(float(times[0]), motor.supply_voltage)
    carried = (0.0, 0.0, 0.0)
    if coupled:  # any split of M is exact; this one leaves little to exchange within a step (carried_masses)
        carried = carried_masses(ActuatorSpaceModel(params).state(lambda0, (0.0, 0.0, 0.0)).mass_matrix)
    stops = (params.stroke_min, params.stroke_max)  # the rails' end stops stop the nuts (Drive)
    return _Plan(believed, coupled, lambda0, design, controllers, pose_margins, current_loop, carried, stops)


def _finish(params: RobotParameters, config: CosimConfig, motion: Trajectory, plan: _Plan, table: dict,
            models: str, position: np.ndarray | None = None) -> CosimResult:
    """The run's time series and summary from the stepped ``table`` (per-leg columns, (N, 3) each);
    ``position`` (N, 3) [m]: the platform's poses there if the run already found them."""
    times, design, current_loop, stops = motion.time, plan.design, plan.current_loop, plan.stops
    pose_margins = plan.pose_margins
    # the platform where the nuts put it: the same forward kinematics the mechanics runs, on the
    # nut positions of the time series (refused only where no pose has them)
    try:
        actual = platform_poses(params, table["lambda"], times, position)
    except WorkspaceError as error:  # only the reference load lets them go there: the mechanics refuses first
        raise WorkspaceError(f"the co-simulated nuts left the robot's workspace, so the run has no platform pose to"
                             f" write: {error}", time=error.time) from None
    columns = {"t": times, "x": actual.position[:, 0], "y": actual.position[:, 1], "z": actual.position[:, 2],
               "x_ref": motion.position[:, 0], "y_ref": motion.position[:, 1], "z_ref": motion.position[:, 2]}
    for name in PER_LEG_COLUMNS:
        for j, leg in enumerate(LEGS):
            columns[f"{name}_{leg}"] = table[name][:, j]
    summary = CosimSummary(
        trajectory=motion.name, models=models, motor=config.motor.name, screw=config.screw.name, gear=config.gear,
        dt=config.dt, settling_time=SETTLING_TIME,
        controller=(None if design is None
                    else CascadeSummary.of(design, config.amplifier or load_amplifier(DEFAULT_AMPLIFIER),
                                           config.feedforward, config.current_limit, config.motor.inductance)
                    if isinstance(design, CascadeDesign)
                    else ControllerSummary.of(design, config.feedforward, config.current_limit, *pose_margins)),
        legs=summarize(columns, config.motor.supply_voltage if current_loop is None else current_loop.voltage_max),
        end_stops=stop_contacts(columns, Drive(config.motor, config.screw, config.gear), *stops),
        warnings=run_warnings(columns, config.motor, config.current_limit, actual.condition),
        inputs=run_inputs(None, params, config.controller_params, (), config.dt,
                          drive={part: entry(getattr(config, part)) for part in ("motor", "screw", "gear")}
                          | ({"amplifier": entry(config.amplifier or load_amplifier(DEFAULT_AMPLIFIER))}
                             if current_loop is not None else {}),
                          fallback_label=f"{motion.name}: motor {config.motor.name}, screw {config.screw.name}"))
    return CosimResult(columns=columns, summary=summary, design=design, config=config)

def _designed_loop(config: CosimConfig, drive: Drive, believed: RobotParameters, motion: Trajectory, coupled: bool,
                   h: float) -> tuple[PidDesign, list[LoopMargins]]:
    """The position loop designed on ``drive`` carrying the diagonal of the believed robot's M at
    the motion's first pose, and its margins there, at the middle and at the end poses."""
    poses = (0, len(motion.time) // 2, len(motion.time) - 1)
    masses = [_design_masses(believed, motion, k) if coupled else (0.0,) * 3 for k in poses]
    design = design_pid(drive, config.crossover_hz, config.phase_margin_deg, h, load_mass=float(np.mean(masses[0])))

    def distinct(mass: float) -> float:  # legs equal by symmetry differ in the last digits: one loop for both
        return float(f"{mass:.12g}")

    known = {distinct(float(np.mean(masses[0]))): design.margins}
    for mass in {distinct(m) for pose in masses for m in pose} - set(known):  # python-control is slow: once each
        known[mass] = loop_margins(design, drive, mass)
    return design, [min((known[distinct(m)] for m in pose), key=lambda lm: lm.phase_margin_deg) for pose in masses]


def _design_mass_matrices(params: RobotParameters, motion: Trajectory, coupled: bool) -> list:
    """The believed robot's actuator-space mass matrix M [kg] at the motion's start, middle and
    end poses (at rest); zero without the robot in the loop (the drives then carry no mass)."""
    poses = (0, len(motion.time) // 2, len(motion.time) - 1)
    if not coupled:
        return [np.zeros((3, 3))] * 3
    return [_design_masses(params, motion, k, full=True) for k in poses]


def _design_masses(params: RobotParameters, motion: Trajectory, k: int, full: bool = False):
    """:func:`_believed_masses` at sample ``k`` of the reference ``motion``. A pose the reference
    refuses there (a U-joint bent past max_joint_angle, out of the workspace) is refused at the
    first sample up to ``k`` that the reference refuses, not at ``k``: the design looks at a few
    poses only, and the array path (:func:`pupu3_model.inverse_dynamics`) names where the motion
    first goes wrong."""
    sample = motion.samples()[k]
    try:
        return _believed_masses(params, sample, float(motion.time[k]), full)
    except (WorkspaceError, SingularityError):
        head = Trajectory(motion.time[:k + 1], motion.position[:k + 1], motion.velocity[:k + 1],
                          motion.acceleration[:k + 1], name=motion.name)
        inverse_dynamics(params, head)  # raises at the first refused sample
        raise


def _believed_masses(params: RobotParameters, sample, time: float, full: bool = False):
    """The diagonal of M [kg] at the reference's pose ``sample`` (x .. az), at rest; ``full``: M itself."""
    lam = InverseDynamicsModel(params).evaluate_tuple(sample[0:3], (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), time)[:3]
    mass = ActuatorSpaceModel(params).state(lam, (0.0, 0.0, 0.0), guess=sample[0:3], time=time).mass_matrix
    if full:
        return np.array(mass, dtype=float)
    return (mass[0][0], mass[1][1], mass[2][2])


def _loop(times, inputs, h, reference, plant, drives, controllers, carried, config, progress, cascaded=False):
    n = len(times)
    rows = []  # one tuple per step: the per-leg columns of A, then B, then C
    feedforward = config.feedforward
    inverse = Drive(*config.believed_drive)  # the feedforward's inverse model
    voltage_demand, torque_demand = inverse.voltage_demand, inverse.torque_demand
    torque_constant = inverse.motor.torque_constant
    # the coupling outputs after the drive's own (COUPLING_OUTPUTS): next, per volt, per newton, per ampere
    nxt = len(DRIVE_OUTPUTS)
    per_command = nxt + (3 if cascaded else 1)
    states = [d.outputs() for d in drives]
    applied = [0.0, 0.0, 0.0]
    loads = [0.0, 0.0, 0.0]  # the forces the drives received over the step just finished
    lam_ddot = [0.0, 0.0, 0.0]  # the nuts' accelerations over the step just finished (at rest before the start)
    updates = [c.update for c in controllers] if controllers is not None else None
    coupled = plant.coupled
    bar = _progress(n, progress)
    for k in range(n):
        t = float(times[k])
        ref = reference.evaluate(inputs[k], t)
        open_loop = config.voltages.at(t) if config.voltages is not None else None
        a, b, c = states
        lam, lam_dot = (a[0], b[0], c[0]), (a[1], b[1], c[1])
        if open_loop is not None:
            commands = list(open_loop)
        elif cascaded:
            commands = [updates[j](ref[j], ref[3 + j], states[j][0], states[j][4],
                                   torque_demand(ref[9 + j], ref[3 + j], ref[6 + j]) / torque_constant
                                   if feedforward else 0.0) for j in range(3)]
        else:
            commands = [updates[j](ref[j], states[j][0],
                                   voltage_demand(ref[9 + j], ref[3 + j], ref[6 + j]) if feedforward else 0.0,
                                   states[j][4]) for j in range(3)]
        if coupled:
            # each drive's mean nut acceleration over the coming step, to first order about its last
            # inputs (lambda_ddot_next and its derivatives by the command and the force)
            pn = nxt + 2
            free = (a[nxt] + a[per_command] * (commands[0] - applied[0]) - a[pn] * loads[0],
                    b[nxt] + b[per_command] * (commands[1] - applied[1]) - b[pn] * loads[1],
                    c[nxt] + c[per_command] * (commands[2] - applied[2]) - c[pn] * loads[2])
            per_newton = (a[pn], b[pn], c[pn])
        else:
            free = per_newton = None
        # f10, f21, f32, f43, f54 of A, B, C of the actual motion; coupled, then the coming step's f_load
        forces = plant.forces(ref, lam, lam_dot, lam_ddot, free, per_newton, t)
        row = []
        for j in range(3):
            state = states[j]
            row.extend((ref[j], state[0], ref[j] - state[0], forces[j], forces[3 + j], forces[6 + j],
                        forces[9 + j], forces[12 + j], state[8], *state[2:8], commands[j] if cascaded else 0.0))
        rows.append(row)
        if k + 1 == n:
            break
        reference.step(t, h)
        loads = forces[15:18] if coupled else forces[0:3]
        for j in range(3):
            drive = drives[j]
            drive.step(commands[j], loads[j], carried[j], t, h)
            states[j] = drive.outputs()
            lam_ddot[j] = (states[j][1] - lam_dot[j]) / h
        applied = commands
        if bar is not None and k % 100 == 0:
            bar.update(min(100, n - 1 - bar.n))
    if bar is not None:
        bar.update(n - bar.n)
        bar.close()
    table = np.array(rows).reshape(n, 3, len(PER_LEG_COLUMNS))
    return {name: table[:, :, m] for m, name in enumerate(PER_LEG_COLUMNS)}


def _progress(total: int, wanted: bool | None):
    if wanted is None:
        wanted = sys.stderr.isatty()
    if not wanted:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="step", desc="co-simulation", leave=False)
