"""Many co-simulations that share a trajectory and a step, stepped together.

``run_ensemble(cases, trajectory)`` yields, case by case and in order, what
``run_cosimulation(case.params, trajectory, case.config)`` returns for each case, or the error (a
:class:`pupu3_model.errors.Pupu3Error`, or a :class:`motor_models.control_design.DesignError`)
that call would raise: one case that cannot be simulated does not stop the others.

How: the cases step in lock-step, the master's loop (``master._loop``) run once for all of
them on numpy arrays over cases and legs. The robot's mechanics and the drives are the native
FMUs' very functions (traced by CasADi from ``pupu3_model`` and ``motor_models.Drive``:
:mod:`fmu_src.native.models`), compiled as kernels over many cases
(:mod:`fmu_src.native.vector`); the cascade's speed and position loops are
``motor_models.cascade.CascadeController`` itself, on arrays (``pupu3_model.scalar_ops.ARRAY_OPS``);
each case's reference, feedforward and loop design are those of its own run (``master._plan``),
and its result is made as a single run's (``master._finish``). So no physics is written twice,
and a case equals its own ``run_cosimulation`` to rounding.

Cases the kernels do not cover (no C compiler here, a robot with its own inertia tensors, which
the FMUs do not take, open-loop voltages, the voltage-mode PID) run one by one through
``run_cosimulation`` with ``backend="python"``, in the same order.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from motor_models import OUTPUTS as DRIVE_OUTPUTS
from motor_models.cascade import CascadeController
from motor_models.control_design import DesignError
from motor_models.drive import Drive
from motor_models.quantities import drive_parameters
from pupu3_model import LEGS, RobotParameters, Trajectory
from pupu3_model.errors import DriveError, Pupu3Error, SingularityError, TrajectoryError, WorkspaceError
from pupu3_model.scalar_ops import ARRAY_OPS

from .master import PER_LEG_COLUMNS, CosimConfig, CosimResult, _finish, _plan, on_grid, run_cosimulation

CHUNK = 256
"""Cases stepped together at most (memory: a chunk's time series of every leg column)."""
_INERTIAS = ("J1", "J2", "J3", "J4", "Jp")
_ERRORS = {"DriveError": DriveError, "WorkspaceError": WorkspaceError, "SingularityError": SingularityError,
           "TrajectoryError": TrajectoryError}


@dataclass(frozen=True)
class EnsembleCase:
    """One case of an ensemble: the plant robot and what to simulate besides it."""

    params: RobotParameters
    config: CosimConfig


@functools.lru_cache(maxsize=1)
def _models():
    from fmu_src.native.models import TRACERS

    return TRACERS["LeadScrewDrive"](), TRACERS["PUPU3Mechanics"](), TRACERS["PUPU3InverseDynamics"]()


@functools.lru_cache(maxsize=1)
def kernels():
    """The ensemble's compiled kernels (built once into pupu3's cache folder), or None where
    this machine cannot build them."""
    from fmu_src.native.vector import KernelBuildError, build_kernels, kernels_available

    if not kernels_available():
        return None
    drive, mechanics, inverse = _models()
    try:
        return build_kernels({"drive_inputs": drive.inputs, "step_start": drive.step_start,
                              "step_end": drive.step_end, "drive_outputs": drive.evaluate,
                              "coupling": drive.coupling, "mechanics": mechanics.evaluate,
                              "inverse_dynamics": inverse.evaluate},
                             lanes={"piece": drive.piece})
    except KernelBuildError as error:  # the same numbers case by case, only slower: said once
        import warnings

        warnings.warn(f"{error}; the ensemble runs its cases one by one in Python", stacklevel=3)
        return None


def _kernel_case(case: EnsembleCase) -> bool:
    """Whether the kernels run this case as its own run would (else it runs alone)."""
    config, params = case.config, case.params
    return (config.cascaded and config.load == "coupled"
            and all(getattr(params, name) is None for name in _INERTIAS))


def run_ensemble(cases: Sequence[EnsembleCase], trajectory: Trajectory, progress: bool | None = None,
                 threads: int = 1, chunk: int = CHUNK) -> Iterator[CosimResult | Pupu3Error | DesignError]:
    """Each case's co-simulation along ``trajectory`` (all cases must share one ``config.dt``),
    in order; a case that cannot be simulated yields its error instead of a result.

    ``threads``: the kernels' OpenMP threads; ``chunk``: the most cases stepped at once.
    ``progress``: a bar over the cases (default: when stderr is a terminal)."""
    cases = list(cases)
    if not cases:
        return
    steps = {case.config.dt for case in cases}
    if len(steps) != 1:
        raise ValueError(f"the cases of an ensemble share one step, got dt = {sorted(steps)}")
    library = kernels()
    motion = on_grid(trajectory, cases[0].config.dt)
    threads = max(1, int(threads))  # measured: a second thread gains nothing on a chunk (benchmarks/)
    # runs of cases: a chunk of the kernels' cases, or one case alone
    runs, start = [], 0
    while start < len(cases):
        stop, together = start + 1, library is not None and _kernel_case(cases[start])
        if together:
            while stop < len(cases) and stop - start < chunk and _kernel_case(cases[stop]):
                stop += 1
        runs.append((start, stop, together))
        start = stop
    bar = _progress(len(cases), progress)
    try:
        for start, stop, together in runs:
            if not together:
                result = _alone(cases[start], trajectory)
                if bar is not None:
                    bar.update(1)
                yield result
            else:
                yield from _run_chunk(cases[start:stop], motion, _Lanes(library, threads), bar)
    finally:
        if bar is not None:
            bar.close()


def _progress(total: int, wanted: bool | None):
    import sys

    if not (sys.stderr.isatty() if wanted is None else wanted):
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="case", desc="ensemble", leave=False,
                bar_format="{l_bar}{bar}| {n:.0f}/{total} [{elapsed}<{remaining}]")


class _Lanes:
    """The kernels with a chunk's thread count."""

    def __init__(self, library, threads: int):
        self._library, self._threads = library, threads

    def call(self, name: str, *arguments):
        return self._library.call(name, *arguments, threads=self._threads)


def _alone(case: EnsembleCase, trajectory: Trajectory):
    try:
        return run_cosimulation(case.params, trajectory, case.config, backend="python", progress=False)
    except (Pupu3Error, DesignError) as error:
        return error


def _padded(count: int) -> int:
    from fmu_src.native.vector import BLOCK

    return -(-count // BLOCK) * BLOCK


def _lanes(rows: list[list[float]], width: int) -> np.ndarray:
    """(values, lanes) C-contiguous from one row of values per lane, padded to ``width`` lanes
    with copies of the first (a valid case, so the padding computes nothing odd)."""
    array = np.array(rows, dtype=float)
    if len(array) < width:
        array = np.concatenate([array, np.repeat(array[:1], width - len(array), axis=0)])
    return np.ascontiguousarray(array.T)


def _run_chunk(cases: list[EnsembleCase], motion: Trajectory, library, bar=None) -> list:
    n_cases = len(cases)
    h = cases[0].config.dt
    inputs = motion.samples().tolist()
    times = motion.time
    n = len(times)
    results: list = [None] * n_cases  # each case's CosimResult, or the error that stopped it
    plans, references, feedforwards, controllers_of = [], [], [], []
    reference_cache: dict = {}
    designs: dict = {}
    for index, case in enumerate(cases):
        config = case.config
        try:
            plan = _plan(case.params, motion, config, inputs, times, designs)
            # the reference the controller follows and its feedforward: the believed robot's
            # inverse dynamics along the whole motion at once (the plant's state does not enter it)
            key = next((other for other, cached in reference_cache.items() if cached[0] == plan.believed), index)
            if key not in reference_cache:
                reference_cache[key] = (plan.believed, _reference(library, plan.believed, motion))
            forces = reference_cache[key][1]
        except (Pupu3Error, DesignError) as error:
            results[index] = error
            plans.append(None)
            continue
        plans.append(plan)
        references.append(forces)
        inverse = Drive(*config.believed_drive)
        ff = inverse.torque_demand(forces[:, 9:12], forces[:, 3:6], forces[:, 6:9]) / inverse.motor.torque_constant
        feedforwards.append(ff if config.feedforward else np.zeros_like(ff))
        controllers_of.append(plan.controllers[0])
    live = [k for k in range(n_cases) if plans[k] is not None]
    if not live:
        if bar is not None:
            bar.update(n_cases)
        return results
    count = len(live)
    legs = count * 3
    width_legs, width_cases = _padded(legs), _padded(count)

    # the drives' parameters, per lane (case-major, legs A, B, C), as the drive FMU takes them
    drive_rows, robot_rows = [], []
    for k in live:
        plan, config = plans[k], cases[k].config
        for j in range(3):
            values = drive_parameters(config.motor, config.screw, config.gear, plan.lambda0[j], h, *plan.stops,
                                      plan.current_loop)
            drive_rows.append([float(v) for v in values.values()])
        robot_rows.append([float(v) for v in cases[k].params.scalars().values()])
    p_drive = _lanes(drive_rows, width_legs)
    p_robot = _lanes(robot_rows, width_cases)
    carried = np.array([plans[k].carried for k in live], dtype=float)  # (count, 3)

    # the controllers: CascadeController on arrays of every leg, each with its case's design
    def lane_values(values):
        return np.repeat(np.asarray(values, dtype=float), 3)

    designs = [c.design for c in controllers_of]
    gains = SimpleNamespace(position_gain=lane_values([d.position_gain for d in designs]),
                            speed_gain=lane_values([d.speed_gain for d in designs]),
                            integral=tuple(lane_values([d.integral[m] for d in designs]) for m in range(3)))
    controller = CascadeController(gains, lane_values([c.travel for c in controllers_of]),
                                   lane_values([c.limit for c in controllers_of]), ops=ARRAY_OPS)
    ref = np.stack([r[:, [0, 1, 2, 3, 4, 5, 9, 10, 11]] for r in references])  # (count, n, 9)
    ff = np.stack(feedforwards)  # (count, n, 3)

    x_drive = np.zeros((9, width_legs))  # the drive's state (native models.DRIVE_STATE), at rest
    u_drive = np.zeros((4, width_legs))  # u, f_load, load_mass, current_ref
    u_drive[2, :legs] = carried.ravel()
    u_drive[2, legs:] = u_drive[2, 0]
    alive = np.ones(count, dtype=bool)
    failures: dict[int, Exception] = {}

    drive_model, mechanics_model = _models()[:2]
    row = drive_model.parameters.index("coupling_step")
    coupling_step = np.ascontiguousarray(p_drive[row:row + 1])  # the interface Jacobian's step, per lane
    step_h = np.full((1, width_legs), h)

    def checked(ok, values, checks, time: float, of_legs: bool) -> np.ndarray:
        """Which lanes passed every check; a case a lane of which failed stops, with the error
        the failed check stands for (its leg's, for a drive)."""
        passed = np.all(ok == 1.0, axis=0)
        for lane in np.flatnonzero(~passed[:legs if of_legs else count]):
            case = lane // 3 if of_legs else lane
            if alive[case]:
                alive[case] = False
                failures[case] = _check_error(checks, ok[:, lane], values[:, lane], time,
                                              lane % 3 if of_legs else None)
        return passed

    def outputs_and_coupling():
        (y,) = library.call("drive_outputs", p_drive, u_drive, x_drive)[:1]
        end = _pieces(library, p_drive, u_drive, x_drive, coupling_step)
        (coupling,) = library.call("coupling", p_drive, u_drive, x_drive, end)[:1]
        return np.concatenate([y, coupling])

    states = outputs_and_coupling()
    # the mechanics' state, the last pose: from the central configuration, moved to the start's
    # pose as the FMU's initialization does (the nuts at rest at lambda0, nothing exchanged yet)
    lam0 = np.array([plans[k].lambda0 for k in live], dtype=float)
    u_start = np.concatenate([lam0, np.zeros((count, 12)), carried], axis=1)
    row = mechanics_model.parameters.index("h")
    x_robot = np.ascontiguousarray(np.vstack([np.zeros((2, width_cases)), p_robot[row:row + 1]]))
    _, x_robot, ok, values = library.call("mechanics", p_robot, _lanes(u_start, width_cases), x_robot)
    checked(ok, values, mechanics_model.checks, float(times[0]), of_legs=False)
    columns = {name: np.zeros((n, count, 3)) for name in PER_LEG_COLUMNS}
    poses = np.zeros((n, count, 3))  # the platform's, where the mechanics finds it at each row's nuts
    applied = np.zeros(legs)
    loads = np.zeros(legs)
    lam_ddot = np.zeros(legs)
    nxt = len(DRIVE_OUTPUTS)
    per_command, per_newton_row = nxt + 3, nxt + 2
    controller.reset()
    for k in range(n):
        if bar is not None and k % 100 == 99:
            bar.update(100 * n_cases / n)  # the chunk's cases, a step at a time
        t = float(times[k])
        r = ref[:, k, :]  # (count, 9): lambda_ref, lambda_dot_ref, f10_ref
        lam, lam_dot, speed = states[0, :legs], states[1, :legs], states[4, :legs]
        commands = controller.update(r[:, 0:3].ravel(), r[:, 3:6].ravel(), lam, speed, ff[:, k, :].ravel())
        free = states[nxt, :legs] + states[per_command, :legs] * (commands - applied) - states[per_newton_row,
                                                                                               :legs] * loads
        per_newton = states[per_newton_row, :legs]
        u_robot = np.concatenate([lam.reshape(count, 3), lam_dot.reshape(count, 3), lam_ddot.reshape(count, 3),
                                  free.reshape(count, 3), per_newton.reshape(count, 3), carried], axis=1)
        y_robot, x_new, ok, values = library.call("mechanics", p_robot, _lanes(u_robot, width_cases), x_robot)
        x_robot = np.where(checked(ok, values, mechanics_model.checks, t, of_legs=False), x_new, x_robot)
        forces = y_robot[9:24, :count]  # f10, f21, f32, f43, f54 of A, B, C
        poses[k] = y_robot[0:3, :count].T
        f_load = y_robot[36:39, :count].T.ravel()
        for m, name in enumerate(("f10", "f21", "f32", "f43", "f54")):
            columns[name][k] = forces[3 * m:3 * m + 3].T
        columns["lambda_ref"][k] = r[:, 0:3]
        columns["lambda"][k] = lam.reshape(count, 3)
        columns["error"][k] = (r[:, 0:3].ravel() - lam).reshape(count, 3)
        columns["u"][k] = states[8, :legs].reshape(count, 3)
        for m, name in enumerate(("current", "torque", "speed", "power_electrical", "power_mechanical",
                                  "temperature_winding")):
            columns[name][k] = states[2 + m, :legs].reshape(count, 3)
        columns["current_ref"][k] = commands.reshape(count, 3)
        if k + 1 == n:
            break
        loads = f_load
        u_drive[3, :legs] = commands
        u_drive[1, :legs] = loads
        u_drive[:, legs:] = u_drive[:, :1]
        checked(*library.call("drive_inputs", p_drive, u_drive), drive_model.input_checks, t, of_legs=True)
        end, totals = _pieces(library, p_drive, u_drive, x_drive, step_h, with_totals=True)
        x_new, ok, values = library.call("step_end", p_drive, u_drive, x_drive, end, totals, step_h)
        x_drive = np.where(checked(ok, values, drive_model.step_checks, t, of_legs=True), x_new, x_drive)
        before = lam_dot
        states = outputs_and_coupling()
        lam_ddot = (states[1, :legs] - before) / h
        applied = commands
    if bar is not None:
        bar.update(n_cases - 100 * n_cases / n * (n // 100))  # the rest of the chunk's share
    for index, case_k in enumerate(live):
        if not alive[index]:
            results[case_k] = failures[index]
            continue
        table = {name: columns[name][:, index, :] for name in PER_LEG_COLUMNS}
        case = cases[case_k]
        try:
            results[case_k] = _finish(case.params, case.config, motion, plans[case_k], table,
                                      "native models over an ensemble of cases", poses[:, index, :])
        except (Pupu3Error, DesignError) as error:
            results[case_k] = error
    return results


def _pieces(library, p, u, x, step, with_totals: bool = False):
    """A step of ``step`` [s] ((1, lanes)) from the state x: step_start's end,
    or for the lanes it cuts, its sub-steps one after another (the native glue's p3_pieces)."""
    end, totals, pieces = library.call("step_start", p, u, x, step)
    cut = np.flatnonzero(pieces[0] > 0.0)
    if cut.size:
        counts = pieces[0, cut].astype(int)
        pp, uu, xx = (np.ascontiguousarray(a[:, cut]) for a in (p, u, x))
        hh = np.ascontiguousarray(step[:, cut])
        s = np.ascontiguousarray(xx[:3])
        sums = np.zeros((totals.shape[0], cut.size))
        piece_h = np.ascontiguousarray(hh / counts)
        for m in range(int(counts.max())):
            going = counts > m
            s_new, part = library.call("piece", pp, uu, xx, s, piece_h, hh)
            s = np.ascontiguousarray(np.where(going, s_new, s))
            sums += np.where(going, part, 0.0)
        end[:, cut] = s
        totals[:, cut] = sums
    return (end, totals) if with_totals else end


def _check_error(checks, ok, values, time: float, leg: int | None = None) -> Exception:
    """The error a failed check of a native model stands for, with its message and the time."""
    for index, check in enumerate(checks):
        if ok[index] != 1.0:
            shown = tuple(float(v) for v in values[4 * index:4 * index + len(check.values)])
            text = check.message % shown
            kind, _, rest = text.partition(": ")
            where = f"leg {LEGS[leg]}'s drive: " if leg is not None else ""
            error = _ERRORS.get(kind, DriveError)
            message = (rest if kind in _ERRORS else text)
            return error(f"{where}{message} (at t = {time:.6g} s)")
    return DriveError(f"a check failed at t = {time:.6g} s")


def _reference(library, believed: RobotParameters, motion: Trajectory) -> np.ndarray:
    """The reference's outputs (``pupu3_model.OUTPUT_COLUMNS``) at every sample of ``motion``
    (n, 24): the inverse-dynamics FMU's function on the believed robot, the samples as lanes;
    refused as that FMU (and the Python model) refuses the first sample it cannot take."""
    samples = motion.samples()
    n = len(samples)
    width = _padded(n)
    p = _lanes([[float(v) for v in believed.scalars().values()]], width)
    outputs, _, ok, values = library.call("inverse_dynamics", p, _lanes(samples.tolist(), width), np.zeros((0, width)))
    good = np.all(ok == 1.0, axis=0)[:n]
    if not good.all():
        k = int(np.argmax(~good))
        raise _check_error(_models()[2].checks, ok[:, k], values[:, k], float(motion.time[k]))
    return np.ascontiguousarray(outputs[:, :n].T)
