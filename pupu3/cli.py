"""The ``pupu3`` command line.

A user's mistake (unreachable trajectory, bad parameter file, malformed CSV, a file that cannot
be written) ends with exit status 2 and one line on stderr saying what and where; nothing is
written then. Anything else is a bug in pupu3 and shows its traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import math
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

from pupu3_model import (
    EXAMPLES,
    DutyCycle,
    Pupu3Error,
    RobotParameters,
    Trajectory,
    __version__,
    example,
    inverse_dynamics,
    read_csv,
)
from pupu3_model.cycles import BUILTIN_DWELL, CYCLES, DEFAULT_CYCLE, named_motion, one_way

EXIT_USER_ERROR = 2
EXIT_NO_CANDIDATE = 3  # pupu3 size: the study ran, its report is written, and nothing passes
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports a process stopped by Ctrl-C


class UserError(Exception):
    """A mistake in the command line or its inputs, reported in one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not argparse's usage block
        raise UserError(f"{message} (see '{self.prog} --help')")


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text}")
    return value


def _positive_float(text: str) -> float:
    value = _number(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return value


def _result_folder(text: str) -> Path:
    """An --out DIR: a folder to write into, new or existing; an existing file is refused here,
    before any work, rather than when the first result inside it cannot be written."""
    path = Path(text)
    if path.is_symlink() and not path.exists():  # exists() follows it: a loop or a link to nothing
        raise argparse.ArgumentTypeError(f"{text} is a symbolic link that leads nowhere (a loop, or a missing"
                                         " target): name a folder")
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is an existing file, not a folder: this command writes a folder"
                                         " of results; name a new or existing folder")
    return path


def _phase_margin(text: str) -> float:
    value = _number(text)
    if not 0.0 < value < 90.0:
        raise argparse.ArgumentTypeError(f"must lie in (0, 90) deg, got {text}")
    return value


def _non_negative_float(text: str) -> float:
    value = _number(text)
    if not value >= 0.0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def _whole_number(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None


def _positive_int(text: str) -> int:
    value = _whole_number(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text}")
    return value


def _samples(text: str) -> int:
    from .sizing.montecarlo import MAX_SAMPLES

    count = _positive_int(text)
    if count > MAX_SAMPLES:  # each finalist's arrays and table rows grow with it
        raise argparse.ArgumentTypeError(f"must be at most {MAX_SAMPLES} samples, got {text}")
    return count


def _seed(text: str) -> int:
    value = _whole_number(text)
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"must be a whole number in [0, 2^63), got {text}")
    return value


def _probability(text: str) -> float:
    value = _number(text)
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"must be a probability in (0, 1), got {text}")
    return value


def _fraction(text: str) -> float:
    value = _number(text)
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a fraction in (0, 1], got {text}")
    return value


def _repeat(text: str) -> int | str:
    from pupu3_model.cycles import MAX_REPEAT

    if text.strip() == "continuous":
        return "continuous"
    try:
        count = _positive_int(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"must be a whole number of cycles or 'continuous', got {text}") from None
    if count > MAX_REPEAT:  # a cycle file's repeat has the same bound
        raise argparse.ArgumentTypeError(f"must be at most {MAX_REPEAT:g} cycles (or 'continuous', the periodic"
                                         f" steady state), got {text}")
    return count


def _dwell(text: str) -> float:
    from pupu3_model.cycles import MAX_SEGMENT_DURATION

    value = _non_negative_float(text)
    if value > MAX_SEGMENT_DURATION:  # a cycle's dwell segment and a sweep's dwell have the same bound
        raise argparse.ArgumentTypeError(f"must lie in [0, {MAX_SEGMENT_DURATION:g}] s, got {text}")
    return value


def _ambient(text: str) -> float:
    value = _number(text)
    if not -40.0 <= value <= 100.0:
        raise argparse.ArgumentTypeError(f"must lie in [-40, 100] degC, got {text}")
    return value


def _reserve(text: str) -> float:
    from .sizing.reserves import MAX_RESERVE

    value = _number(text)
    if not 0.0 <= value <= MAX_RESERVE:
        raise argparse.ArgumentTypeError(f"must be a fraction in [0, {MAX_RESERVE:g}] (0.1: 10 % below each limit),"
                                         f" got {text}")
    return value


def _id_list(text: str) -> list[str]:
    ids = [part.strip() for part in text.split(",") if part.strip()]
    if not ids:
        raise argparse.ArgumentTypeError("give at least one id")
    if len(set(ids)) != len(ids):
        raise argparse.ArgumentTypeError(f"an id is repeated in {text!r}")
    return ids


def _ratio_list(text: str) -> list[float]:
    ratios = [_positive_float(part) for part in text.split(",") if part.strip()]
    if not ratios:
        raise argparse.ArgumentTypeError("give at least one gear ratio")
    if len(set(ratios)) != len(ratios):
        raise argparse.ArgumentTypeError(f"a gear ratio is repeated in {text!r}")
    return ratios


def _add_catalog_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--catalog", type=Path, metavar="FILE.toml",
                        help="motors and screws to add to the built-in catalog or replace by id ([motors.<id>],"
                             " [screws.<id>]; docs/sources.md)")


def _add_motion_arguments(parser: argparse.ArgumentParser, default_cycle: str | None = None) -> None:
    source = parser.add_mutually_exclusive_group(required=default_cycle is None)
    source.add_argument("--cycle", metavar="NAME|FILE.toml",
                        help=f"a closed duty cycle: {' or '.join(CYCLES)} (a paper motion out, a"
                             f" {BUILTIN_DWELL:g} s rest, back, a rest), or a cycle file (docs/sizing.md)"
                             + (f"; the default is {default_cycle}" if default_cycle else ""))
    source.add_argument("--example", choices=EXAMPLES, help="one of the paper's two 3 s motions, one way")
    source.add_argument("--trajectory", type=Path, metavar="FILE.csv",
                        help="sampled motion of G, one way: columns t,x,y,z [s, m] and optionally vx..az")
    parser.add_argument("--params", type=Path, metavar="FILE.toml",
                        help="robot parameters (keys are RobotParameters' field names; SI units)")


def load_duty(args: argparse.Namespace, dt: float, default_cycle: str | None = None,
              dwell: float = 0.0) -> tuple[RobotParameters, DutyCycle]:
    """Parameters and duty cycle named on the command line (a one-way motion with ``dwell`` [s]
    between its repetitions)."""
    params = RobotParameters.from_toml(args.params) if args.params else RobotParameters()
    if args.example:
        return params, one_way(example(args.example, params, dt), dwell)
    if args.trajectory:
        return params, one_way(read_csv(args.trajectory), dwell)
    return params, named_motion(args.cycle or default_cycle, params, dt)


def load_motion(args: argparse.Namespace, dt: float) -> tuple[RobotParameters, Trajectory]:
    """Parameters and trajectory (one cycle of a duty cycle) named on the command line."""
    params, duty = load_duty(args, dt)
    return params, duty.trajectory


INPUT_FILE_OPTIONS = ("params", "controller_params", "trajectory", "cycle", "voltages", "catalog", "config",
                      "tolerances")
"""The options that name an input file, by their destinations: each one given is recorded with
its hash in the result's summary.json (:mod:`pupu3.record`)."""


def input_files(args: argparse.Namespace) -> list[tuple[str, Path]]:
    """(role, path) of each input file named on the command line; a ``--cycle`` that names a
    built-in cycle rather than a file is not one."""
    found = []
    for role in INPUT_FILE_OPTIONS:
        value = getattr(args, role, None)
        if value is not None and Path(value).is_file():
            found.append((role, Path(value)))
    return found


def _sweep_file(config: Path, key: str) -> Path | None:
    """The file a SWEEP.toml's ``key`` names (relative to it), for the run's record; None when
    absent (the file was read and checked already: this only looks the path up again)."""
    from pupu3_model.files import load_toml

    value = load_toml(config, "sweep file", UserError).get("sweep", {}).get(key)
    return config.parent / value if isinstance(value, str) else None


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pupu3", description="Actuator sizing for the 3-PUU translational parallel robot.")
    parser.add_argument("--version", action="version", version=f"pupu3 {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    dynamics = commands.add_parser(
        "dynamics", help="actuator and joint forces along a trajectory (CSV, PNG plots)",
        description="Inverse dynamics by the paper's recursive virtual-work equations: one CSV row per sample.")
    _add_motion_arguments(dynamics)
    dynamics.add_argument("--dt", type=_positive_float, default=0.01, metavar="SECONDS",
                          help="sample spacing of a named example (default 0.01 s, both ends included)")
    dynamics.add_argument("--out", type=Path, required=True, metavar="FILE.csv", help="result table")
    dynamics.add_argument("--plots", type=Path, metavar="DIR", help="save one PNG per force family here")
    dynamics.set_defaults(run=run_dynamics)

    cosim = commands.add_parser(
        "cosim", help="co-simulate the three lead-screw drives under their amplifiers' loops (fmpy, FMUs)",
        description="Fixed-step co-simulation through the FMUs: the robot's mechanics, three drives and their"
                    " controllers: by default each amplifier's cascade (its current loop in the drive, its speed and"
                    " position loops at --dt), or one voltage-mode PID per leg (docs/drives.md). Writes"
                    " DIR/timeseries.csv, DIR/summary.json and PNG plots.")
    _add_motion_arguments(cosim)
    cosim.add_argument("--motor", default=None, metavar="ID", help="catalog motor (default RE30-48V)")
    cosim.add_argument("--screw", default=None, metavar="ID", help="catalog screw (default R12-05)")
    cosim.add_argument("--gear", type=_positive_float, default=1.0, metavar="RATIO",
                       help="motor turns per screw turn (default 1: direct drive)")
    cosim.add_argument("--gear-efficiency", type=_fraction, default=1.0, metavar="FRACTION",
                       help="the gear's efficiency (default 1)")
    cosim.add_argument("--gear-inertia", type=_non_negative_float, default=0.0, metavar="KGM2",
                       help="the gear's inertia at the motor shaft (default 0)")
    cosim.add_argument("--controller-motor", default=None, metavar="ID",
                       help="the catalog motor the controller is commissioned on: its loops' design, current-loop"
                            " tuning and feedforward (default: --motor's); a sampled case of pupu3 size --samples")
    cosim.add_argument("--controller-screw", default=None, metavar="ID",
                       help="the catalog screw the controller is commissioned on (default: --screw's)")
    cosim.add_argument("--controller-gear-efficiency", type=_fraction, default=None, metavar="FRACTION",
                       help="the gear efficiency the controller is commissioned on (default: --gear-efficiency);"
                            " its ratio is --gear's")
    cosim.add_argument("--controller-gear-inertia", type=_non_negative_float, default=None, metavar="KGM2",
                       help="the gear inertia the controller is commissioned on (default: --gear-inertia)")
    cosim.add_argument("--dt", type=_positive_float, default=1e-3, metavar="SECONDS",
                       help="communication step and controller period (default 0.001 s)")
    cosim.add_argument("--backend", choices=("fmu", "python"), default="fmu",
                       help="through the FMUs (default) or the same models stepped without FMI")
    cosim.add_argument("--fmu", choices=("native", "python"), default=None,
                       help="which FMUs: native C (default where this machine has a C compiler to build them)"
                            " or pythonfmu")
    cosim.add_argument("--load", choices=("coupled", "reference"), default="coupled",
                       help="what the drives feel: the robot at its actual motion (default) or the reference's forces")
    cosim.add_argument("--voltages", type=Path, metavar="FILE.csv",
                       help="drive the robot open loop: columns t,u_A,u_B,u_C [s, V], each held to the next row")
    cosim.add_argument("--controller-params", type=Path, metavar="FILE.toml",
                       help="the robot the controller believes in, for its reference forces and feedforward"
                            " (default: the robot of --params)")
    cosim.add_argument("--control", choices=("cascade", "voltage"), default="cascade",
                       help="the amplifier's cascade: its current loop in the drive, PI speed and P position loops"
                            " (default), or one voltage-mode PID per leg without an amplifier")
    cosim.add_argument("--amplifier", default=None, metavar="ID",
                       help="catalog amplifier whose loops and limits the cascade has (default EPOS4-50-5)")
    cosim.add_argument("--current-limit", type=_positive_float, default=None, metavar="AMPS",
                       help="a current limit below the amplifier's own, kept by its current loop (voltage mode: by"
                            " the PID's output)")
    cosim.add_argument("--crossover-hz", type=_positive_float, default=None, metavar="HZ",
                       help="the position loop's gain crossover (default: the highest the drive and --dt allow)")
    cosim.add_argument("--phase-margin", type=_phase_margin, default=None, metavar="DEG",
                       help="the position loop's phase margin target (default 60 deg)")
    _add_catalog_argument(cosim)
    cosim.add_argument("--out", type=_result_folder, required=True, metavar="DIR", help="result folder")
    cosim.set_defaults(run=run_cosim)

    size = commands.add_parser(
        "size", help="pick the motor and screw: screen the catalog, confirm by co-simulation, report",
        description="Screen every (motor, screw, gear) of the catalog or the given subset on a duty cycle (by"
                    f" default {DEFAULT_CYCLE}, run continuously) from the force profile, confirm the best by"
                    " co-simulation, write DIR/report.html, summary.json, candidates.csv.")
    _add_motion_arguments(size, default_cycle=DEFAULT_CYCLE)
    size.add_argument("--motors", type=_id_list, metavar="IDS", help="comma-separated motor ids (default: all)")
    size.add_argument("--screws", type=_id_list, metavar="IDS", help="comma-separated screw ids (default: all)")
    size.add_argument("--gears", type=_ratio_list, default=[1.0], metavar="RATIOS",
                      help="comma-separated gear ratios, motor turns per screw turn, without limits (default 1:"
                           " direct drive)")
    size.add_argument("--gearheads", type=_id_list, default=[], metavar="IDS|all",
                      help="catalog gearheads to try as well, their limits checked (maxon GP; default none), each"
                           " with the motors maxon's modular system lists it with (docs/sizing.md)")
    size.add_argument("--any-gearhead", action="store_true",
                      help="pair every gearhead with every motor: the pairs maxon does not list are marked"
                           " '[unconfirmed pair]' wherever they appear")
    size.add_argument("--amplifiers", type=_id_list, default=["all"], metavar="IDS|all|none",
                      help="catalog servo amplifiers to pair with each drive (default all; none: no amplifier"
                           " checks)")
    size.add_argument("--supply", type=_id_list, default=None, metavar="IDS",
                      help="catalog power supplies that feed the bus: each motor runs on the one at its nominal"
                           " voltage, motors at none of their voltages are left out (default: for each motor an"
                           " assumed supply at its voltage, +-1 %%, tripping at 120 %%; docs/sizing.md)")
    size.add_argument("--bus-capacitance", type=_positive_float, default=1e-3, metavar="FARAD",
                      help="capacitance on the supply bus besides the supply's own that takes the braking energy"
                           " (default 0.001 F, an assumption: the amplifiers give none)")
    size.add_argument("--no-brake-resistor", dest="brake_resistor_fitted", action="store_false",
                      help="no shunt on the bus: check that braking keeps it below the supply's overvoltage"
                           " threshold and the amplifiers' supply limit (default: a brake resistor is fitted where"
                           " needed, its size reported)")
    size.add_argument("--thrust-bearing", action="store_true",
                      help="the screws have their own thrust bearings: a gearhead's output bearing carries no"
                           " axial load")
    size.add_argument("--dt", type=_positive_float, default=1e-3, metavar="SECONDS", help="co-simulation step")
    size.add_argument("--dwell", type=_dwell, default=None, metavar="SECONDS",
                      help="for a one-way --example or --trajectory: the rest at its end pose between repetitions"
                           " (default 0; a cycle's rests are its segments)")
    size.add_argument("--repeat", type=_repeat, default=None, metavar="N|continuous",
                      help="how many cycles the duty runs from ambient, for the winding temperature (default: the"
                           " cycle file's, else continuous)")
    size.add_argument("--life", type=_positive_float, default=20000.0, metavar="HOURS",
                      help="L10 life a ball screw must reach at this duty (default 20000 h; docs/sizing.md)")
    size.add_argument("--ambient", type=_ambient, default=None, metavar="DEGC",
                      help="ambient temperature of the motors (default 40 degC, IEC 60034-1's usual service"
                           " conditions; a user's catalog entry that gives ambient_temperature keeps it)")
    size.add_argument("--crossover-hz", type=_positive_float, default=None, metavar="HZ",
                      help="the finalists' position-loop crossover (default: the highest each drive and --dt allow;"
                           " a cycle file's [controller] crossover_hz when not given here)")
    size.add_argument("--phase-margin", type=_phase_margin, default=None, metavar="DEG",
                      help="their loops' phase margin on the robot's worst mode (default 60 deg, or the cycle"
                           " file's [controller] phase_margin_deg)")
    size.add_argument("--reserve", type=_reserve, default=None, metavar="FRACTION",
                      help="one reserve on every check's maker's limit (default: each check's own, docs/sizing.md;"
                           " a cycle file's [reserves] table sets them per check on top)")
    size.add_argument("--objective", choices=("size", "energy", "margin"), default="size",
                      help="feasible first, then: size (smallest motor, then lowest energy per cycle; the default),"
                           " energy (lowest energy per cycle), margin (largest worst margin) (docs/sizing.md)")
    size.add_argument("--confirm", type=_positive_int, default=3, metavar="N", help="co-simulate at least N finalists")
    size.add_argument("--samples", type=_samples, default=None, metavar="N",
                      help="after the nominal verdict, co-simulate every finalist over N cases of its parts and the"
                           " robot sampled within their tolerances, and recommend by the odds of passing every check"
                           " (docs/sizing.md, pupu3 size --samples)")
    size.add_argument("--seed", type=_seed, default=None, metavar="S",
                      help="the seed the sampled cases are drawn from (default 0: the same cases on every run)")
    size.add_argument("--tolerances", type=Path, default=None, metavar="FILE.toml",
                      help="the figures' tolerances on top of pupu3's defaults (docs/sizing.md, Tolerances)")
    size.add_argument("--confidence", type=_probability, default=None, metavar="P",
                      help="the probability of passing every check the recommendation requires, as a lower bound at"
                           " 95 %% confidence (default 0.99)")
    size.add_argument("--sampling", choices=("lhs", "sobol"), default=None,
                      help="how the cases are drawn: a Latin hypercube (lhs, default) or a scrambled Sobol sequence")
    _add_catalog_argument(size)
    size.add_argument("--out", type=_result_folder, required=True, metavar="DIR", help="result folder")
    size.set_defaults(run=run_size)

    sweep = commands.add_parser(
        "sweep", help="a sizing study over a grid on Dask (resumable), or its HTML report",
        description="Run every case of SWEEP.toml's grid on Dask, one Parquet part per finished case in"
                    " DIR/results/ (an interrupted sweep resumes), or with --report turn DIR's results into"
                    " DIR/sweep_report.html.")
    mode = sweep.add_mutually_exclusive_group(required=True)
    mode.add_argument("--config", type=Path, metavar="SWEEP.toml", help="the grid (docs/sweeps.md)")
    mode.add_argument("--report", type=Path, metavar="DIR",
                      help="write DIR/sweep_report.html (and DIR/results.parquet, results.csv) from DIR's results")
    sweep.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask cluster (default: a local one)")
    sweep.add_argument("--workers", type=_positive_int, metavar="N", help="local cluster size (default: the cores)")
    _add_catalog_argument(sweep)
    sweep.add_argument("--out", type=_result_folder, metavar="DIR", help="result folder (with --config)")
    sweep.add_argument("--verbose", action="store_true",
                       help="show Dask's own log lines on stderr (default: none reach the terminal)")
    sweep.set_defaults(run=run_sweep_command)

    build = commands.add_parser(
        "build-fmu", help="build the project's FMUs (FMI 2.0 co-simulation, pythonfmu; or native C)",
        description="Build every FMU of the project, complete their model descriptions, bundle pupu3_model. With"
                    " --native: the FMUs that have a native build, as C generated from the same Python model"
                    " (CasADi), compiled for linux64 and win64, with their sources; no Python where they run.")
    build.add_argument("--out", type=_result_folder, default=None, metavar="DIR",
                       help="where to write the .fmu files (default build/fmu/, native: build/fmu-native/ for FMI"
                            " 2.0, build/fmu-native-fmi3/ for FMI 3.0)")
    build.add_argument("--native", action="store_true",
                       help="build native C FMUs instead of pythonfmu ones (needs gcc, and mingw-w64 for win64)")
    build.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                       help="FMI version of the native FMUs: 2 (default) or 3, co-simulation")
    build.add_argument("--platforms", default="linux64,win64", metavar="LIST",
                       help="native binaries to build, comma-separated from linux64, win64 (default both)")
    build.add_argument("--no-derivatives", action="store_true",
                       help="native FMUs without directional derivatives: a third of the compiler's time, for hosts"
                            " that never ask for them (pupu3 cosim's own cache builds so)")
    build.set_defaults(run=run_build_fmu)

    glossary = commands.add_parser(
        "glossary", help="print the table of every name pupu3 uses (docs/glossary.md)",
        description="Every CSV column, FMU variable and JSON key with its unit and meaning, as Markdown.")
    glossary.add_argument("--out", type=Path, metavar="FILE.md", help="write it here instead of printing it")
    glossary.set_defaults(run=run_glossary)
    return parser


def run_cosim(args: argparse.Namespace) -> None:
    from motor_models import Gear, load_catalog

    from .cosim import DEFAULT_MOTOR, DEFAULT_SCREW, CosimConfig, run_cosimulation
    from .io import write_csv, write_json, write_units
    from .record import run_inputs
    from .report.plots import plot_cosimulation

    params, trajectory = load_motion(args, args.dt)
    from .cosim.voltages import read_voltages

    believed = RobotParameters.from_toml(args.controller_params) if args.controller_params else None
    voltages = read_voltages(args.voltages) if args.voltages else None
    catalog = load_catalog(args.catalog)
    motor, screw = catalog.motor(args.motor or DEFAULT_MOTOR), catalog.screw(args.screw or DEFAULT_SCREW)
    gear = Gear(ratio=args.gear, efficiency=args.gear_efficiency, inertia=args.gear_inertia)
    controller_drive = None
    commissioned = (args.controller_motor, args.controller_screw, args.controller_gear_efficiency,
                    args.controller_gear_inertia)
    if any(value is not None for value in commissioned):  # the loops of another drive than the plant's
        controller_drive = (
            catalog.motor(args.controller_motor) if args.controller_motor is not None else motor,
            catalog.screw(args.controller_screw) if args.controller_screw is not None else screw,
            Gear(ratio=args.gear, efficiency=(args.controller_gear_efficiency if args.controller_gear_efficiency
                                              is not None else args.gear_efficiency),
                 inertia=(args.controller_gear_inertia if args.controller_gear_inertia is not None
                          else args.gear_inertia)))
    config = CosimConfig(motor=motor, screw=screw, controller_drive=controller_drive,
                         gear=gear, dt=args.dt, load=args.load, controller_params=believed,
                         voltages=voltages, crossover_hz=args.crossover_hz,
                         phase_margin_deg=args.phase_margin or CosimConfig.phase_margin_deg,
                         control=args.control, current_limit=args.current_limit,
                         amplifier=catalog.amplifier(args.amplifier) if args.amplifier else None)
    if args.amplifier is not None and args.control != "cascade":
        raise UserError("--amplifier chooses the cascade's amplifier; --control voltage runs a PID without one")
    if args.voltages is not None:  # open loop: what configures a controller has nothing to configure
        given = [option for option, value in (("--controller-params", args.controller_params),
                                              ("--controller-motor", args.controller_motor),
                                              ("--controller-screw", args.controller_screw),
                                              ("--controller-gear-efficiency", args.controller_gear_efficiency),
                                              ("--controller-gear-inertia", args.controller_gear_inertia),
                                              ("--crossover-hz", args.crossover_hz),
                                              ("--phase-margin", args.phase_margin),
                                              ("--amplifier", args.amplifier), ("--current-limit", args.current_limit))
                 if value is not None]
        if given:
            raise UserError(f"{', '.join(given)} configure the controller; with --voltages no controller runs"
                            " (leave them out, or drop --voltages)")
    if args.fmu is not None and args.backend != "fmu":
        raise UserError("--fmu chooses the FMUs of --backend fmu; --backend python runs no FMU")
    result = run_cosimulation(params, trajectory, config, backend=args.backend, fmu=args.fmu)
    recorded = result.summary.inputs
    result.summary = dataclasses.replace(result.summary, inputs=run_inputs(
        args.command_line, params, believed, input_files(args), args.dt, drive=recorded.drive))
    plot_cosimulation(result, args.out)
    write_json(args.out / "summary.json", result.summary)
    write_csv(args.out / "timeseries.csv", result.columns)
    write_units(args.out, result.columns)
    summary = result.summary
    settled = summary.worst("max_tracking_error_settled")
    error = (f"{settled * 1e3:.4f} mm" if settled is not None
             else f"not measured (the motion ends before {summary.settling_time * 1e3:g} ms)")
    print(f"wrote {args.out}/timeseries.csv, summary.json and plots: worst tracking error after"
          f" {summary.settling_time * 1e3:g} ms {error}, peak current {summary.worst('peak_current'):.3f} A")
    for contact in summary.end_stops:  # simulated, not refused: said where a user looks
        print(f"pupu3: warning: {contact.describe()}", file=sys.stderr)
    for warning in summary.warnings:
        print(f"pupu3: warning: {warning.message}", file=sys.stderr)


DEFAULT_AMBIENT = 40.0
"""[degC] the ambient pupu3 size sizes for unless told (``--ambient``): the upper end of the usual
service conditions of IEC 60034-1 (rotating electrical machines), a warm cabinet; the sheets'
25 degC is their reference, not a site."""


CONTROLLER_KEYS = ("crossover_hz", "phase_margin_deg")
"""The keys of a cycle file's ``[controller]`` table (``pupu3 size``)."""


def size_controller(args: argparse.Namespace) -> dict[str, float | None]:
    """The finalists' loop targets of ``pupu3 size`` as ``select`` takes them: ``--crossover-hz``
    and ``--phase-margin``, else a cycle file's ``[controller]`` table, else the defaults (the
    highest crossover, 60 deg). Every problem of the table at once, naming file and key."""
    from pupu3_model.files import load_toml, number_problem, shown

    settings: dict[str, float | None] = {"crossover_hz": None, "phase_margin_deg": 60.0}
    cycle = getattr(args, "cycle", None)
    if cycle is not None and str(cycle).endswith(".toml"):
        table = load_toml(Path(cycle), "cycle file", UserError).get("controller")
        if table is not None:
            if not isinstance(table, dict):
                raise UserError(f"{cycle}: [controller] must be a table, got {shown(table)}")
            problems = [f"unknown key(s) {', '.join(sorted(set(table) - set(CONTROLLER_KEYS)))} (known:"
                        f" {', '.join(CONTROLLER_KEYS)})"] if set(table) - set(CONTROLLER_KEYS) else []
            for key, value in table.items():
                if key not in CONTROLLER_KEYS:
                    continue
                problem = number_problem(key, value)
                if problem is None and key == "crossover_hz" and not float(value) > 0.0:
                    problem = f"crossover_hz must be positive, got {shown(value)} Hz"
                if problem is None and key == "phase_margin_deg" and not 0.0 < float(value) < 90.0:
                    problem = f"phase_margin_deg must lie in (0, 90) deg, got {shown(value)}"
                if problem is None:
                    settings[key] = float(value)
                else:
                    problems.append(problem)
            if problems:
                raise UserError(f"{cycle} [controller]: {'; '.join(problems)}")
    if args.crossover_hz is not None:
        settings["crossover_hz"] = args.crossover_hz
    if args.phase_margin is not None:
        settings["phase_margin_deg"] = args.phase_margin
    return settings


def size_reserves(args: argparse.Namespace):
    """The reserves of ``pupu3 size``: the defaults, ``--reserve`` on every check, then a cycle
    file's ``[reserves]`` table per check."""
    from pupu3_model.files import load_toml

    from .sizing.reserves import Reserves

    reserves = Reserves() if args.reserve is None else Reserves.every(args.reserve)
    cycle = getattr(args, "cycle", None)
    if cycle is not None and str(cycle).endswith(".toml"):  # read and checked as a cycle already
        table = load_toml(Path(cycle), "cycle file", UserError).get("reserves")
        if table is not None:
            reserves = reserves.with_table(table, str(cycle))
    return reserves


def size_candidates(args: argparse.Namespace, catalog) -> tuple[list, list[str]]:
    """The candidates of ``pupu3 size``: every motor, screw, gear or gearhead and amplifier of
    ``args`` from ``catalog``, each motor on the ``--supply`` at its voltage; and what was left
    out, and why, in words: motors no ``--supply`` feeds, and, without ``--any-gearhead``,
    motor-gearhead pairs the maker's combination table does not list (with it they are kept,
    marked unconfirmed)."""
    from motor_models import Gear

    from .sizing import Candidate

    supplies = [catalog.supply(i) for i in args.supply] if args.supply else None
    motors = []
    for motor_id in args.motors or catalog.motor_ids():
        # a built-in entry's 25 degC is its sheet's reference, not a site: the default ambient replaces it
        own = "ambient_temperature" in catalog.motors.get(motor_id, {})
        ambient = args.ambient if args.ambient is not None or own else DEFAULT_AMBIENT
        motor = catalog.motor(motor_id)
        motors.append(motor if ambient is None else dataclasses.replace(motor, ambient_temperature=ambient))
    screws = [catalog.screw(i) for i in (args.screws or catalog.screw_ids())]
    gears = [(Gear(ratio=g), None) for g in args.gears]
    gearheads = catalog.gearhead_ids() if args.gearheads == ["all"] else args.gearheads
    gears += [(None, catalog.gearhead(i)) for i in gearheads]
    amplifier_ids = {"all": catalog.amplifier_ids(), "none": []}.get(",".join(args.amplifiers), args.amplifiers)
    amplifiers = [catalog.amplifier(i) for i in amplifier_ids] or [None]
    brakes = {motor.name: next(iter(catalog.brakes_for(motor.name)), None) for motor in motors}
    left_out = []
    fed = {motor.name: None for motor in motors}  # None: pupu3's assumed supply at the motor's voltage
    if supplies is not None:
        fed = {m.name: next((s for s in supplies if s.serves(m.supply_voltage)), None) for m in motors}
        if not any(fed.values()):
            raise UserError(f"--supply {', '.join(f'{s.name} ({s.voltage:g} V)' for s in supplies)} feeds none of the"
                            f" motors: {', '.join(f'{m.name} ({m.supply_voltage:g} V)' for m in motors)}")
        left_out += [f"{m.name}: its {m.supply_voltage:g} V is no --supply's voltage" for m in motors
                     if not fed[m.name]]
        motors = [m for m in motors if fed[m.name]]
    pairs = [(m, gear, head) for m in motors for gear, head in gears]
    unlisted = [(m, head) for m, _, head in pairs if head is not None and not catalog.listed(m.name, head.name)]
    if unlisted and not args.any_gearhead:
        by_motor: dict[str, list[str]] = {}
        for m, head in unlisted:
            by_motor.setdefault(m.name, []).append(head.name)
        left_out += [f"{name} with {', '.join(heads)}: maxon's modular system does not list these pairs"
                     " (--any-gearhead tries them, marked unconfirmed)" for name, heads in by_motor.items()]
        pairs = [(m, gear, head) for m, gear, head in pairs if (m, head) not in unlisted]  # --gears' stay
    candidates = [Candidate(m, s, gear or Gear(), gearhead=head, amplifier=a, brake=brakes[m.name], supply=fed[m.name],
                            unconfirmed=(m, head) in unlisted)
                  for m, gear, head in pairs for s in screws for a in amplifiers]
    return candidates, left_out


def run_size(args: argparse.Namespace) -> int:
    from motor_models import load_catalog

    from .record import run_inputs
    from .report.sizing_report import write_selection
    from .sizing import Thresholds, select

    one_way_motion = bool(args.example or args.trajectory)
    if args.dwell is not None and not one_way_motion:
        raise UserError("--dwell is for a one-way --example or --trajectory; a duty cycle's rests are its own"
                        " dwell segments")
    params, duty = load_duty(args, args.dt, DEFAULT_CYCLE, dwell=args.dwell or 0.0)
    if args.repeat is not None:
        duty = dataclasses.replace(duty, repeat=None if args.repeat == "continuous" else args.repeat)
    odds_settings = size_odds_settings(args, duty)  # refused before any work, as every other input
    candidates, left_out = size_candidates(args, load_catalog(args.catalog))
    thresholds = Thresholds(limit_screw_life=args.life, bus_capacitance=args.bus_capacitance,
                            brake_resistor_fitted=args.brake_resistor_fitted, thrust_bearing=args.thrust_bearing,
                            reserves=size_reserves(args))
    controller = size_controller(args)
    selection = select(params, duty, candidates, thresholds, dt=args.dt,
                       confirm=args.confirm, objective=args.objective, left_out=left_out, **controller)
    odds = None
    if odds_settings is not None:
        from .sizing.montecarlo import run_odds

        odds = run_odds(selection, params, dt=args.dt, motion_arguments=_motion_arguments(args), **controller,
                        **odds_settings)
    write_selection(selection, args.out, run_inputs(args.command_line, params, None, input_files(args), args.dt),
                    odds)
    if (short := selection.short_run()) is not None:  # a verdict on a winding still climbing: said where a user looks
        print(f"pupu3: warning: {short}", file=sys.stderr)
    if odds is not None:
        return _odds_verdict(args, selection, odds, len(candidates))
    if selection.recommended is None:  # the study ran and its report is written: not an error, a verdict
        first, why = next(iter(selection.reasons().items()), ("no candidate", "none was given"))
        print(f"pupu3: no candidate passes every check; the best by {args.objective}, {first}, fails {why};"
              f" wrote {args.out}/report.html, summary.json, candidates.csv", file=sys.stderr)
        return EXIT_NO_CANDIDATE
    dropped = f" ({len(left_out)} left out: see the report)" if left_out else ""
    pick = selection.recommended.candidate
    verdict = ("recommended, unconfirmed (maxon's modular system does not list its motor with its gearhead):"
               if pick.unconfirmed else "recommended:")
    print(f"screened {len(candidates)} candidates{dropped}, co-simulated {len(selection.confirmed)}; {verdict}"
          f" {pick.label} (objective {args.objective}); wrote {args.out}/report.html, summary.json, candidates.csv")
    return 0


ODDS_OPTIONS = (("--seed", "seed"), ("--tolerances", "tolerances"), ("--confidence", "confidence"),
                ("--sampling", "sampling"))
"""The options of ``pupu3 size`` that only ``--samples`` uses."""


def size_odds_settings(args: argparse.Namespace, duty: DutyCycle) -> dict | None:
    """What ``--samples`` asks of ``pupu3 size`` as :func:`~pupu3.sizing.montecarlo.run_odds`
    takes it (None without ``--samples``): the tolerances (pupu3's defaults, ``--tolerances`` on
    top, a cycle file's ``payload_range``), the samples, seed, sampling and required
    probability. Refuses, before any work, an option of the odds without ``--samples`` and too
    few samples ever to show the required probability."""
    from motor_models.tolerances import Tolerances

    from .sizing.montecarlo import DEFAULT_SEED, check_samples
    from .sizing.odds import DEFAULT_CONFIDENCE, DEFAULT_REQUIRED

    if args.samples is None:
        given = [option for option, dest in ODDS_OPTIONS if getattr(args, dest) is not None]
        if given:
            raise UserError(f"{', '.join(given)} {'is' if len(given) == 1 else 'are'} for --samples N (the verdict"
                            " with its odds); give --samples, or leave them out")
        return None
    required = DEFAULT_REQUIRED if args.confidence is None else args.confidence
    check_samples(args.samples, required, DEFAULT_CONFIDENCE)
    tolerances = Tolerances.default()
    if args.tolerances is not None:
        tolerances = Tolerances.from_toml(args.tolerances, base=tolerances)
    payload_range = getattr(duty, "payload_range", None)
    if payload_range is not None:
        tolerances = tolerances.with_payload_range(*payload_range)
    return {"tolerances": tolerances, "samples": args.samples,
            "seed": DEFAULT_SEED if args.seed is None else args.seed, "sampling": args.sampling or "lhs",
            "required": required, "confidence": DEFAULT_CONFIDENCE}


def _motion_arguments(args: argparse.Namespace) -> tuple[str, ...]:
    """The motion of a ``pupu3 size`` as ``pupu3 cosim`` arguments (the reruns' commands)."""
    if args.example:
        return ("--example", args.example)
    if args.trajectory:
        return ("--trajectory", str(args.trajectory))
    return ("--cycle", str(args.cycle or DEFAULT_CYCLE))


def _odds_verdict(args: argparse.Namespace, selection, odds, screened: int) -> int:
    """The verdict of ``pupu3 size --samples`` in one line: exit 0 with a recommendation by the
    odds, 3 without (the files written all the same)."""
    files = f"wrote {args.out}/report.html, summary.json, candidates.csv, samples.csv, samples.parquet"
    how = (f"over {odds.samples} samples (seed {odds.seed}), a probability of passing every check of at least"
           f" {odds.required:g} at {100 * odds.confidence:g} % confidence")
    if odds.recommended is None:
        best = max(odds.finalists, key=lambda f: f.odds.probability_lower_bound, default=None)
        said = ("no finalist was co-simulated" if best is None else
                f"the best, {best.candidate}, passes every check in {100 * best.odds.probability:.1f} % of them"
                f" (lower bound {100 * best.odds.probability_lower_bound:.1f} %)")
        print(f"pupu3: no finalist shows {how}; {said}; {files}", file=sys.stderr)
        return EXIT_NO_CANDIDATE
    pick = next(f for f in odds.finalists if f.recommended)
    print(f"screened {screened} candidates, co-simulated {len(selection.confirmed)}; recommended by the odds:"
          f" {pick.candidate}, passing every check in {100 * pick.odds.probability:.1f} % of {odds.samples} samples"
          f" (lower bound {100 * pick.odds.probability_lower_bound:.1f} % at {100 * odds.confidence:g} %"
          f" confidence, {odds.required:g} required); {files}")
    return 0


def run_sweep_command(args: argparse.Namespace) -> None:
    from .io import write_json
    from .record import run_inputs
    from .report.sweep_report import render_sweep_report
    from .sweep import SweepConfig, SweepSummary, read_results, run_sweep, write_tables

    if args.report:
        rows = read_results(args.report)  # once: the page and the whole-table files show the same rows
        page = render_sweep_report(args.report, rows)  # refuses a folder without results first
        # the whole table again, from the results the page shows: after an interrupted sweep too
        tables = write_tables(args.report, rows)
        print(f"wrote {page}, {', '.join(path.name for path in tables)}")
        return
    if args.out is None:
        raise UserError("--config needs --out DIR")
    config = SweepConfig.from_toml(args.config, catalog=args.catalog)
    rows = run_sweep(config, args.out, scheduler=args.scheduler, workers=args.workers, verbose=args.verbose)
    files = [*input_files(args)]
    files += [(role, Path(value)) for role, value in (("params", _sweep_file(args.config, "params")),
                                                      ("catalog", config.catalog)) if value is not None]
    files += [("trajectory", Path(item)) for item in config.trajectories if Path(item).is_file()]
    unique = {(role, path.resolve()): (role, path) for role, path in reversed(files)}  # --catalog and its resolved self
    robot = RobotParameters.from_mapping(config.params) if config.params else RobotParameters()
    write_json(args.out / "summary.json", SweepSummary.of(config, rows, run_inputs(
        args.command_line, robot, None, reversed(unique.values()), config.dt)))
    failed = sum(1 for r in rows if r["failure"])
    print(f"{len(rows)} of {len(config.cases())} cases in {args.out}/results ({sum(r['passed'] for r in rows)} pass"
          f" every check, {failed} stopped by an error), the whole table in results.parquet and results.csv;"
          f" pupu3 sweep --report {args.out} draws them")


def run_build_fmu(args: argparse.Namespace) -> None:
    if not args.native:
        if args.fmi_version != 2:
            raise UserError("--fmi-version 3 needs --native: the pythonfmu FMUs are FMI 2.0")
        if args.no_derivatives:
            raise UserError("--no-derivatives is for --native: the pythonfmu FMUs have no directional derivatives")
        from fmu_src.builder import build_all

        for path in build_all(args.out or Path("build") / "fmu"):
            print(f"built {path}")
        return
    from fmu_src.native.build import PLATFORMS, build_native_all

    platforms = tuple(p.strip() for p in args.platforms.split(",") if p.strip())
    unknown = [p for p in platforms if p not in PLATFORMS[2]]
    if unknown or not platforms:
        raise UserError(f"--platforms: {', '.join(unknown) or 'none given'}: choose from {', '.join(PLATFORMS[2])}")
    out = args.out or Path("build") / ("fmu-native" if args.fmi_version == 2 else "fmu-native-fmi3")
    for path in build_native_all(out, args.fmi_version, platforms, derivatives=not args.no_derivatives):
        print(f"built {path} (native, FMI {args.fmi_version}.0, {', '.join(platforms)})")


def run_glossary(args: argparse.Namespace) -> None:
    from pupu3_model.quantities import glossary_markdown

    from .io import atomic_open

    if args.out is None:
        print(glossary_markdown(), end="")
        return
    with atomic_open(args.out) as handle:
        handle.write(glossary_markdown())
    print(f"wrote {args.out}")


def run_dynamics(args: argparse.Namespace) -> None:
    from .io import write_csv

    params, trajectory = load_motion(args, args.dt)
    result = inverse_dynamics(params, trajectory)
    if args.plots:
        from .report.plots import plot_forces

        plot_forces(result, args.plots)
    write_csv(args.out, result.columns())
    print(f"wrote {args.out} ({len(trajectory)} samples, {trajectory.duration:g} s)"
          + (f" and plots in {args.plots}" if args.plots else ""))


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as the command's one line on stderr, not Python's two with a file name."""
    print(f"pupu3: warning: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``pupu3``; returns the exit status."""
    parser = build_parser()
    from .io import all_or_nothing

    said = io.StringIO()
    try:
        args = parser.parse_args(argv)
        args.command_line = ("pupu3", *(sys.argv[1:] if argv is None else argv))  # the run's record (pupu3.record)
        # what the command says on stdout waits for its files: a stdout that cannot be written (a
        # full disk, /dev/full, a closed pipe) must not throw the finished results away
        with all_or_nothing(), warnings.catch_warnings(), contextlib.redirect_stdout(said):
            warnings.showwarning = _one_line_warning
            status = args.run(args)
    except (UserError, Pupu3Error) as exc:
        print(f"pupu3: error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except OSError as exc:  # an output that cannot be written: a path the user chose
        where = f" {exc.filename}" if exc.filename else ""
        print(f"pupu3: error: cannot write{where}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("pupu3: interrupted (a sweep resumes where it stopped when run again)", file=sys.stderr)
        return EXIT_INTERRUPTED
    try:
        sys.stdout.write(said.getvalue())
        sys.stdout.flush()
    except OSError as exc:
        print(f"pupu3: error: the results are written, but stdout could not be: {exc.strerror or exc}",
              file=sys.stderr)
        return EXIT_USER_ERROR
    return status or 0


def run() -> None:
    """The ``pupu3`` console command: :func:`main`, then exit with its status."""
    sys.exit(main())


if __name__ == "__main__":
    run()
