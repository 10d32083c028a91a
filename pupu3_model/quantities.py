"""The one table of names: every quantity pupu3 reads or writes, with its unit and meaning.

A CSV column, an FMU variable, a JSON key and a Python attribute that mean the same thing are
spelled as this table spells them, and two different quantities never share a name. The
writers (``pupu3.io``) refuse a column or key that is not here, the FMU builder takes units and
descriptions from here, and ``docs/glossary.md`` is generated from here.

Per-leg quantities are written with the leg's suffix (``f10_A``, ``temperature_winding_C``);
inside a one-leg component (the drive FMU) they go without it (``lambda``, ``current``). Dotted
names are attribute paths: ``motor.resistance`` is ``Drive.motor.resistance`` and, in JSON,
the key ``resistance`` inside ``motor``. Units are SI as FMI's UnitDefinitions write them; an
empty unit marks text, a flag or a grouping key.
"""

from __future__ import annotations

from dataclasses import dataclass

LEGS: tuple[str, str, str] = ("A", "B", "C")
"""Leg names, in the order of every leg axis of every array."""


@dataclass(frozen=True)
class Quantity:
    """One name: ``unit`` (SI, FMI spelling; "" for text, flags and grouping keys), a one-line
    ``description`` (``{leg}`` stands for "leg A" or "this leg"), whether it exists once per
    leg, and the ``section`` of the glossary it belongs to."""

    name: str
    unit: str
    description: str
    per_leg: bool = False
    section: str = ""


ODDS_FIGURES: tuple[str, ...] = (
    "torque_constant", "resistance", "coulomb_friction", "viscous_friction", "r_th_winding_housing",
    "r_th_housing_ambient", "screw_efficiency", "screw_friction_coefficient", "gear_efficiency", "ambient_temperature",
    "payload",
)
"""The toleranced figures (``motor_models.tolerances.TOLERANCE_FIGURES``): each has a deviation
column ``deviation_<figure>`` in the per-sample tables of ``pupu3 size --samples``."""
ODDS_CHECK_KEYS: tuple[str, ...] = (
    "rms_torque", "rms_current", "peak_torque", "peak_voltage", "peak_speed", "inertia_ratio", "screw_speed",
    "buckling", "screw_life", "static_safety", "nut_sliding_speed", "nut_pressure", "nut_pv", "winding",
    "gearhead_input_speed", "gearhead_continuous_torque", "gearhead_intermittent_torque", "gearhead_axial_load",
    "amplifier_continuous_current", "amplifier_peak_current", "amplifier_output_voltage", "amplifier_peak_duration",
    "bus_voltage", "tracking_error", "holding_brake", "voltage_supply_max", "voltage_supply_min", "end_stop_contacts",
)
"""The keys of the sizing checks (``pupu3.sizing.montecarlo.check_key``: a check's reserve key,
or its quantity where it has no reserve): each has a margin column ``margin_<key>`` there."""

_SECTIONS: dict[str, list[tuple]] = {
    "Platform motion (base frame O x0 y0 z0, z0 pointing down)": [
        ("t", "s", "time"),
        ("x", "m", "position of the platform centre G along x0 (in a co-simulation: where the nuts put it, by"
         " forward kinematics)"),
        ("y", "m", "position of G along y0"),
        ("z", "m", "position of G along z0 (z0 points down: going up makes z smaller)"),
        ("x_ref", "m", "reference position of G along x0 (the motion a co-simulation was asked to follow)"),
        ("y_ref", "m", "reference position of G along y0"),
        ("z_ref", "m", "reference position of G along z0"),
        ("vx", "m/s", "velocity of G along x0"),
        ("vy", "m/s", "velocity of G along y0"),
        ("vz", "m/s", "velocity of G along z0 (negative: moving up)"),
        ("ax", "m/s2", "acceleration of G along x0"),
        ("ay", "m/s2", "acceleration of G along y0"),
        ("az", "m/s2", "acceleration of G along z0"),
    ],
    "Robot parameters (RobotParameters fields, FMU parameters)": [
        ("r", "m", "platform radius: distance from G to each platform joint point A5"),
        ("l0", "m", "distance OA0 from the base centre to each rail start A0"),
        ("l2", "m", "length A3A4 of each leg rod"),
        ("h", "m", "depth of the platform centre G below O in the central configuration"),
        ("theta", "rad", "inclination of each rail from the base plane"),
        ("nu", "rad", "twist angle of the platform joint points"),
        ("g", "m/s2", "gravitational acceleration, along +z0 (z0 points down)"),
        ("m1", "kg", "mass of each nut (body 1)"),
        ("m2", "kg", "mass of each cross of U-joint 1 (body 2)"),
        ("m3", "kg", "mass of each leg rod (body 3)"),
        ("m4", "kg", "mass of each cross of U-joint 2 (body 4)"),
        ("mp", "kg", "mass of the platform, payload included (body 5)"),
        ("stroke_min", "m", "lowest nut position lambda on the rails (absent, or -1e6 in the FMUs: no limit)"),
        ("stroke_max", "m", "highest nut position lambda on the rails (absent, or 1e6 in the FMUs: no limit)"),
        ("max_joint_angle", "rad", "largest bend of the U-joints: each leg rod's angle from its direction in the"
         " central configuration (absent, or 1e6 in the FMUs: no limit)"),
        ("J1", "kg.m2", "inertia tensor of the nut about its centre of mass (base axes, leg A, central configuration)"),
        ("J2", "kg.m2", "inertia tensor of cross 2 about its centre of mass (same axes)"),
        ("J3", "kg.m2", "inertia tensor of the leg rod about its centre of mass (same axes)"),
        ("J4", "kg.m2", "inertia tensor of cross 4 about its centre of mass (same axes)"),
        ("Jp", "kg.m2", "inertia tensor of the platform about G (base axes)"),
    ],
    "Nut motion and joint forces (per leg; inverse dynamics)": [
        ("lambda", "m", "nut position of {leg} along its rail axis z1, from the central configuration", True),
        ("lambda_dot", "m/s", "nut velocity of {leg} along z1", True),
        ("lambda_ddot", "m/s2", "nut acceleration of {leg} along z1", True),
        ("f10", "N", "force of the actuator of {leg} on its nut along +z1 (eq. 15)", True),
        ("f21", "N", "{leg}: force of the nut on cross 2 along joint axis z2 (eq. 16)", True),
        ("f32", "N", "{leg}: force of cross 2 on the leg rod along joint axis z3 (eq. 17)", True),
        ("f43", "N", "{leg}: force of the leg rod on cross 4 along joint axis z4 = -z3 (eq. 18)", True),
        ("f54", "N", "{leg}: force of cross 4 on the platform along joint axis z5 = -z2 (eq. 19)", True),
        ("bias", "N", "h of {leg}: the actuator force f10 at zero nut accelerations (gravity, Coriolis and"
         " centripetal terms), f10 = M lambda_ddot + h", True),
        *[(f"mass_{row}{col}", "kg", f"actuator-space mass matrix M, row {row}, column {col}: the force on nut {row}"
           f" per unit acceleration of nut {col}") for row in LEGS for col in LEGS],
        ("phi21", "rad", "{leg}: rotation of cross 2 about z2 relative to the nut, 0 in the central configuration",
         True),
        ("phi32", "rad", "{leg}: rotation of the leg rod about z3 relative to cross 2, 0 in the central"
         " configuration", True),
    ],
    "Drive signals (per leg; the drive FMU's inputs and outputs, the co-simulation's time series)": [
        ("u", "V", "terminal voltage of the motor of {leg} (in the time series: applied over the step before t, the"
         " drive's u_mean; as the drive's input: the voltage to apply, voltage-controlled)", True),
        ("f_load", "N", "axial force the nut of {leg} must receive along +z1 beyond its load_mass (the inverse"
         " dynamics' f10; in the coupled co-simulation the robot's force over the coming step less the carried"
         " mass's)", True),
        ("current", "A", "motor current of {leg}", True),
        ("torque", "N.m", "motor torque k i of {leg}", True),
        ("speed", "rad/s", "motor speed of {leg}", True),
        ("power_electrical", "W", "electrical input power u i of {leg}", True),
        ("power_mechanical", "W", "mechanical power delivered to the nut of {leg}, f_load lambda_dot", True),
        ("temperature_winding", "degC", "winding temperature of the motor of {leg}", True),
        ("load_mass", "kg", "mass the nut of {leg} carries and its drive integrates itself: in the coupled"
         " co-simulation the row sum of the robot's actuator-space mass matrix at the start pose (the mass it carries"
         " when the nuts accelerate alike, within [0, M_jj]), else 0", True),
        ("lambda0", "m", "initial nut position of the drive (it starts at rest there)"),
        ("coupling_step", "s", "the step the drive's interface Jacobian looks ahead by: lambda_ddot_next and its"
         " derivatives are those of a step this long (the co-simulation's step)"),
        ("lambda_ddot_free", "m/s2", "mean nut acceleration of {leg} over the coming step if its drive received no"
         " force beyond its load_mass: its lambda_ddot_next, carried to the new voltage and to zero force along"
         " its derivatives (the coupled co-simulation's input to the robot)", True),
        ("lambda_ddot_next", "m/s2", "mean nut acceleration of {leg} over the next step of coupling_step with the"
         " inputs held as they are: the drive's prediction for an implicit coupling", True),
        ("lambda_ddot_per_volt", "m/(s2.V)", "derivative of lambda_ddot_next of {leg} by the voltage u", True),
        ("lambda_ddot_per_newton", "m/(s2.N)", "derivative of lambda_ddot_next of {leg} by the force f_load (negative:"
         " a nut pushed back accelerates less)", True),
        ("lambda_ddot_per_ampere", "m/(s2.A)", "derivative of lambda_ddot_next of {leg} by the current set point"
         " current_ref (0 voltage-controlled, and where the current loop is saturated or at its current limit)", True),
        ("current_ref", "A", "current set point of {leg}: the amplifier's current loop follows it (a current-controlled"
         " drive; a voltage-controlled one ignores it)", True),
        ("u_mean", "V", "mean terminal voltage the drive of {leg} applied over its last step: its input u held"
         " (voltage-controlled) or what its current loop applied", True),
        ("current_controlled", "1", "1: the drive follows current_ref through its current loop (the current_loop.*"
         " figures); 0: it applies the voltage u"),
        ("current_loop.gain", "V/A", "proportional gain Kp of the amplifier's PI current loop (its integral gain is"
         " Kp R / L: the closed loop's bandwidth is Kp / (2 pi L))"),
        ("current_loop.voltage_max", "V", "largest output voltage of the amplifier: max duty x supply - its drop"),
        ("current_loop.continuous_current", "A", "continuous current limit of the current loop"),
        ("current_loop.peak_current", "A", "peak current limit of the current loop, allowed for peak_duration"),
        ("current_loop.peak_duration", "s", "how long the peak current is allowed: the I2t allowance above the"
         " continuous current is (I_peak^2 - I_cont^2) peak_duration"),
        ("current_loop.rate", "Hz", "sampling rate of the amplifier's current loop (its margins count the hold and"
         " one sample of delay)"),
        ("lambda_ref", "m", "reference nut position of {leg} (the inverse dynamics' lambda of the motion)", True),
        ("error", "m", "tracking error of {leg}: lambda_ref - lambda", True),
    ],
    "Motor parameters (DCMotor fields; the drive FMU's motor.* parameters)": [
        ("motor", "", "catalog id of the motor"),
        ("motor.resistance", "Ohm", "terminal resistance at 25 degC"),
        ("motor.inductance", "H", "terminal inductance"),
        ("motor.torque_constant", "N.m/A", "torque constant k (= back-EMF constant in V s/rad)"),
        ("motor.rotor_inertia", "kg.m2", "rotor inertia"),
        ("motor.supply_voltage", "V", "supply (nominal) voltage"),
        ("motor.nominal_current", "A", "max continuous current"),
        ("motor.nominal_torque", "N.m", "max continuous torque"),
        ("motor.no_load_current", "A", "no-load current at the supply voltage"),
        ("motor.viscous_friction", "N.m.s/rad", "viscous friction"),
        ("motor.coulomb_friction", "N.m", "Coulomb friction (default k times the no-load current)"),
        ("motor.max_speed", "rad/s", "max permissible speed (0 in the FMU: unknown)"),
        ("motor.r_th_winding_housing", "K/W", "thermal resistance winding-housing (0 in the FMU: no thermal model)"),
        ("motor.r_th_housing_ambient", "K/W", "thermal resistance housing-ambient (0 in the FMU: unknown)"),
        ("motor.tau_winding", "s", "thermal time constant of the winding (0 in the FMU: unknown)"),
        ("motor.tau_housing", "s", "thermal time constant of the housing (0 in the FMU: unknown)"),
        ("motor.ambient_temperature", "degC", "ambient temperature"),
        ("motor.max_winding_temperature", "degC", "max winding temperature (0 in the FMU: unknown)"),
        ("motor.copper_temperature_coefficient", "1/K", "resistance temperature coefficient of copper"),
    ],
    "Screw and gear parameters (LeadScrew and Gear fields; the drive FMU's screw.* and gear.*)": [
        ("screw", "", "catalog id of the screw"),
        ("screw.lead", "m", "nut travel per screw turn"),
        ("screw.efficiency", "1", "forward efficiency (motor driving the load)"),
        ("screw.back_efficiency", "1", "back-driving efficiency (load driving the motor); 0 is self-locking"),
        ("screw.diameter", "m", "nominal diameter"),
        ("screw.core_diameter", "m", "core (root) diameter"),
        ("screw.length", "m", "unsupported length"),
        ("screw.inertia", "kg.m2", "rotating inertia of the screw"),
        ("screw.dynamic_load", "N", "dynamic load rating (0 in the FMU: unknown)"),
        ("screw.static_load", "N", "static load rating (0 in the FMU: unknown)"),
        ("gear", "", "the gear between motor and screw (its ratio, efficiency and inertia)"),
        ("gear.ratio", "1", "motor turns per screw turn"),
        ("gear.efficiency", "1", "gear efficiency"),
        ("gear.inertia", "kg.m2", "gear inertia at the motor shaft"),
    ],
    "Catalog entries as a run's record writes them (fields that are not drive FMU parameters)": [
        ("motor.name", "", "the motor's catalog id, in a catalog entry written out"),
        ("motor.notes", "", "the catalog entry's source and remarks"),
        ("screw.name", "", "the screw's catalog id, in a catalog entry written out"),
        ("screw.end_fixity", "", "how the screw's ends are held (fixed-free, supported-supported, fixed-supported,"
         " fixed-fixed)"),
        ("screw.rolled", "", "whether the screw is rolled (its DN speed limit) or ground"),
        ("screw.thread_depth", "m", "a sliding nut's flank engagement depth H1 (null: not a sliding nut)"),
        ("screw.nut_length", "m", "a sliding nut's length"),
        ("screw.starts", "1", "the thread's number of starts"),
        ("screw.max_nut_pressure", "Pa", "a sliding nut's largest flank pressure"),
        ("screw.max_pv", "Pa.m/s", "a sliding nut's largest pressure times sliding speed"),
        ("screw.max_sliding_speed", "m/s", "a sliding nut's largest sliding speed"),
        ("screw.notes", "", "the catalog entry's source and remarks"),
        ("amplifier.name", "", "the amplifier's catalog id, in a catalog entry written out"),
        ("amplifier.supply_min", "V", "the amplifier's lowest supply voltage"),
        ("amplifier.supply_max", "V", "the amplifier's highest supply voltage (above it, it is damaged or trips)"),
        ("amplifier.continuous_current", "A", "the amplifier's continuous output current"),
        ("amplifier.peak_current", "A", "the amplifier's peak output current"),
        ("amplifier.peak_duration", "s", "the longest the peak current may last"),
        ("amplifier.max_duty", "1", "the PWM's largest duty cycle"),
        ("amplifier.voltage_drop", "V", "the output stage's voltage drop: the largest output is max_duty x supply -"
         " voltage_drop"),
        ("amplifier.current_loop_rate", "Hz", "sampling rate of the amplifier's PI current loop"),
        ("amplifier.speed_loop_rate", "Hz", "sampling rate of its speed (and position) loop"),
        ("amplifier.position_loop", "", "the amplifier's position controller (\"PID\" for EPOS4; empty: none, the host"
         " closes the position loop)"),
        ("amplifier.current_loop_bandwidth", "Hz", "closed-loop bandwidth of its current loop (no maker gives it:"
         " pupu3's assumption unless set)"),
        ("amplifier.assumed", "", "the amplifier's figures that are pupu3's assumptions, not the maker's"),
        ("amplifier.notes", "", "the catalog entry's source and remarks"),
    ],
    "Run record (the inputs block of every summary.json)": [
        ("inputs", "", "what produced the result: the command, pupu3's version, the robots of the plant and the"
         " controller, the drive as used, the input files with their hashes, the step"),
        ("command_line", "", "the command as typed, one string per argument (null: run from the Python API)"),
        ("version", "", "pupu3's version"),
        ("robot_plant", "", "the robot parameters the plant (the simulated robot) used, by name"),
        ("robot_controller", "", "the robot parameters the controller believed: its reference forces and"
         " feedforward"),
        ("drive", "", "the drive's catalog entries as used: motor, screw, gear, and in a cascade the amplifier (null"
         " where a run tries many)"),
        ("files", "", "every input file the run read"),
        ("role", "", "what a file was to the run: the option that named it (params, controller_params,"
         " trajectory, cycle, voltages, catalog, config)"),
        ("path", "", "the file's path as given"),
        ("sha256", "", "SHA-256 of the file's content: the same hash, the same input"),
        ("run_label", "", "the options the run was given beyond the defaults, less where it wrote (the plot and"
         " report titles)"),
    ],
    "Co-simulation summary (DIR/summary.json of pupu3 cosim)": [
        ("trajectory", "", "name of the platform motion (an example's name or a CSV file's)"),
        ("models", "", "what ran the models: native FMUs, pythonfmu FMUs, or Python without FMI"),
        ("dt", "s", "communication step of the co-simulation and period of the controllers"),
        ("settling_time", "s", "time after the start from which the settled tracking error is taken"),
        ("max_tracking_error", "m", "largest |lambda_ref - lambda| over the whole run"),
        ("max_tracking_error_settled", "m",
         "largest |lambda_ref - lambda| from the settling time on (null: the motion is shorter)"),
        ("peak_current", "A", "largest |current|"),
        ("rms_current", "A", "RMS current over the run (over the duty cycle in sizing)"),
        ("peak_torque", "N.m", "largest |motor torque|"),
        ("rms_torque", "N.m", "RMS motor torque over the run (over the duty cycle in sizing)"),
        ("peak_speed", "rad/s", "largest |motor speed|"),
        ("peak_voltage", "V", "largest |terminal voltage|"),
        ("energy_electrical", "J", "electrical energy drawn over the run (held voltage times current)"),
        ("temperature_winding_final", "degC", "winding temperature at the end of the run"),
        ("saturated_fraction", "1", "fraction of the steps whose voltage sat at the supply"),
        ("controller", "", "the position loop's design: gains and margins"),
        ("kp", "V/m", "proportional gain of the position PID"),
        ("ki", "V/(m.s)", "integral gain"),
        ("kd", "V.s/m", "derivative gain"),
        ("tf", "s", "time constant of the derivative's filter"),
        ("crossover_hz_target", "Hz", "gain crossover frequency the design aimed at"),
        ("phase_margin_deg_target", "deg", "phase margin the design aimed at"),
        ("crossover_hz", "Hz", "gain crossover frequency of the sampled loop"),
        ("phase_margin_deg", "deg", "phase margin of the sampled loop"),
        ("gain_margin", "1", "gain margin of the sampled loop (ratio)"),
        ("phase_crossover_hz", "Hz", "phase crossover frequency of the sampled loop"),
        ("margins_start", "", "the sampled loop's margins at the motion's first pose (worst leg), the robot's"
         " reflected mass there in the plant"),
        ("margins_middle", "", "the same at the middle pose of the motion"),
        ("margins_end", "", "the same at the last pose of the motion"),
        ("feedforward", "", "whether the controller adds the drive's inverse model: its voltage (voltage mode), its"
         " speed and current (cascade)"),
        ("current_limit", "A", "current limit of the controller (null: none)"),
        ("structure", "", "the cascade's loops and where each runs, as the amplifier's maker structures them"),
        ("speed_gain", "A.s/rad", "proportional gain Kw of the cascade's PI speed loop"),
        ("speed_integral_time", "s", "integral time Ti of the PI speed loop (its integral gain is Kw / Ti)"),
        ("position_gain", "1/s", "gain Kv of the P position loop: nut speed per metre of tracking error"),
        ("speed_crossover_hz_target", "Hz", "the speed loop's gain crossover the design aimed at, on the robot's"
         " heaviest mode (lighter modes cross over higher)"),
        ("position_crossover_hz_target", "Hz", "the position loop's gain crossover the design aimed at"),
        ("current_loop", "", "the amplifier's current loop the drives close inside their step (CurrentLoop)"),
        ("current_loop.bandwidth_hz", "Hz", "closed-loop bandwidth of the current loop, Kp / (2 pi L)"),
        ("assumed", "", "figures that are pupu3's assumptions, not the maker's (set them in a catalog to override)"),
        ("loops", "", "each loop of the cascade (current, speed, position) on its worst mode of the robot: the"
         " mode of least phase margin over the start, middle and end poses"),
        ("loop", "", "which loop: current, speed or position"),
        ("pose", "", "the pose of the motion a loop's margins come from: start, middle or end"),
        ("mode", "1", "the robot's mode a loop's margins come from: 1, 2, 3 from the lightest (eigenvectors of"
         " the actuator-space mass matrix M)"),
        ("mass_mode", "kg", "the mass of that mode: the eigenvalue of M (the drive's model reflects it to the"
         " motor through the screw's efficiency when the motor drives)"),
        ("legs", "", "figures per leg, by leg name"),
        ("end_stops", "", "every contact of a nut with an end stop of its rail (stroke_min, stroke_max): the nut"
         " is stopped there inelastically and the run goes on; empty when none was reached"),
        ("leg", "", "the leg a record is about (A, B or C): the nut that touched a stop, the leg a warning is about"
         " (null: the whole platform)"),
        ("stop", "", "which stop: stroke_min or stroke_max"),
        ("time_contact", "s", "when the nut reached the stop"),
        ("duration_contact", "s", "how long it stayed against the stop"),
        ("force_contact_peak", "N", "largest force the stop took while the nut rested against it: |f10 - the screw's"
         " push k i eta eta_gear / c|"),
        ("speed_impact", "m/s", "the nut's speed along its rail when it reached the stop"),
        ("warnings", "", "what the run did that nothing refused but a user should know, the first stretch of each"
         " kind and leg: a stalled nut, a leg near a singularity, the platform at or above the base plane"),
        ("warning", "", "the kind of a warning: stall, near_singularity, above_base or chatter"),
        ("time_warning", "s", "when the warned-of stretch starts"),
        ("duration_warning", "s", "how long it lasts"),
        ("message", "", "the warning as one line for a person (the line pupu3 cosim prints on stderr)"),
    ],
    "Sizing (DIR/summary.json and candidates.csv of pupu3 size)": [
        ("candidate", "", "a motor, screw and gear driving all three legs, as one label"),
        ("source", "", "where the figures come from: screening (force profile) or co-simulation"),
        ("passed", "", "whether every check passed"),
        ("holding", "", "how the screw holds the end pose"),
        ("worst", "", "per figure, the largest value over the three legs"),
        ("checks", "", "the sizing checks"),
        ("check", "", "name of a sizing check"),
        ("end_stop_contacts", "1", "how many times a co-simulated nut reached an end stop of its rail (the check"
         " passes at 0; its contacts are listed under end_stops)"),
        ("quantity", "", "name of the quantity a check judges"),
        ("value", "", "a check's worst-leg value, in the check's unit"),
        ("limit", "", "a check's limit, in the check's unit"),
        ("unit", "", "unit of a check's value and limit"),
        ("margin", "1", "1 - value / limit of a check (negative: failed)"),
        ("limit_maker", "", "a check's limit as its maker gives it, before the reserve, in the check's unit"),
        ("reserve", "1", "the fraction a check keeps from its maker's limit: limit = limit_maker / (1 + reserve) at"
         " most, limit_maker (1 + reserve) at least"),
        ("reserve_key", "", "the key of a check's reserve in reserves (and in a cycle file's [reserves] table)"),
        ("reserves", "", "each check's reserve on its maker's limit, by key (docs/sizing.md)"),
        ("reserves.rms_torque", "1", "reserve of the RMS torque check"),
        ("reserves.rms_current", "1", "reserve of the RMS current check"),
        ("reserves.peak_torque", "1", "reserve of the peak torque check"),
        ("reserves.peak_voltage", "1", "reserve of the peak voltage check"),
        ("reserves.peak_speed", "1", "reserve of the peak speed check"),
        ("reserves.inertia_ratio", "1", "reserve of the inertia ratio check"),
        ("reserves.screw_speed", "1", "reserve of the screw speed check"),
        ("reserves.buckling", "1", "reserve of the buckling check"),
        ("reserves.screw_life", "1", "reserve of the screw life check"),
        ("reserves.static_safety", "1", "reserve of the static safety check"),
        ("reserves.nut_sliding_speed", "1", "reserve of the nut sliding speed check"),
        ("reserves.nut_pressure", "1", "reserve of the nut pressure check"),
        ("reserves.nut_pv", "1", "reserve of the nut PV check"),
        ("reserves.winding", "1", "reserve of the winding check"),
        ("reserves.gearhead_input_speed", "1", "reserve of the gearhead input speed check"),
        ("reserves.gearhead_continuous_torque", "1", "reserve of the gearhead continuous torque check"),
        ("reserves.gearhead_intermittent_torque", "1", "reserve of the gearhead intermittent torque check"),
        ("reserves.gearhead_axial_load", "1", "reserve of the gearhead axial load check"),
        ("reserves.amplifier_continuous_current", "1", "reserve of the amplifier continuous current check"),
        ("reserves.amplifier_peak_current", "1", "reserve of the amplifier peak current check"),
        ("reserves.amplifier_output_voltage", "1", "reserve of the amplifier output voltage check"),
        ("reserves.amplifier_peak_duration", "1", "reserve of the amplifier peak duration check"),
        ("reserves.bus_voltage", "1", "reserve of the bus voltage check"),
        ("reserves.tracking_error", "1", "reserve of the tracking error check"),
        ("reserves.holding_brake", "1", "reserve of the holding brake check"),
        ("peak_screw_torque", "N.m", "largest |torque| the load asks at the screw shaft"),
        ("peak_power_electrical", "W", "largest |u i|"),
        ("peak_power_mechanical", "W", "largest |f_load lambda_dot|"),
        ("energy_per_cycle", "J", "electrical energy of one duty cycle, dwell included"),
        ("temperature_winding_peak", "degC",
         "highest winding temperature over the repeated duty cycle, from ambient or once periodic (null: no"
         " thermal data)"),
        ("temperature_rise_winding", "K", "temperature_winding_peak above the ambient temperature"),
        ("temperature_winding_continuous", "degC", "highest winding temperature in continuous duty (the periodic"
         " steady state), whatever the repeat (null: no thermal data)"),
        ("thermal_short_run", "", "whether a finite repeat covers less than three housing time constants of the"
         " slowest motor confirmed: its winding figure is short of continuous duty's"),
        ("peak_screw_speed", "rad/s", "largest |screw speed|"),
        ("peak_axial_force", "N", "largest |f_load| on the screw"),
        ("holding_current", "A", "least current that holds the end pose against its load"),
        ("holding_torque_unpowered", "N.m", "least torque a holding brake must give at the motor shaft to hold the"
         " worst static load with the amplifier off, the motor's friction helping (0: the screw holds by itself)"),
        ("brake", "", "catalog id of the holding brake on each motor (null: none)"),
        ("loads", "", "what the robot asks of every drive along the motion, whatever the drive"),
        ("static_force_max", "N", "largest force f10 that holds a nut at rest over the motion's poses and legs"),
        ("static_force_min", "N", "smallest force f10 that holds a nut at rest over the motion's poses and legs"),
        ("holding_required", "", "whether the nuts must hold the worst pose with the amplifier off (checked)"),
        ("peak_sliding_speed", "m/s", "largest flank sliding speed of a sliding (trapezoidal) nut"),
        ("peak_nut_pressure", "Pa", "largest flank pressure of a sliding nut, F / (pi d2 H1 z) (null: its thread"
         " depth or length unknown)"),
        ("peak_pv", "Pa.m/s", "largest product of a sliding nut's flank pressure and sliding speed (PV)"),
        ("peak_power_screw_loss", "W", "largest power the screw's friction turns to heat (its nut's loss)"),
        ("energy_regenerated", "J", "energy the drive returns to the supply per cycle (the negative part of u i)"),
        ("peak_power_regenerative", "W", "largest power the drive returns to the supply (the most negative u i)"),
        ("screw_life", "h", "L10 life of a ball screw at this duty (HIWIN, at most 1e9 h); worst: shortest"),
        ("static_safety_factor", "1", "static rating C0a over the largest axial force (THK); worst: smallest"),
        ("inertia_ratio", "1", "load inertia reflected to the motor over the rotor inertia (the nut carrying"
         " reflected_mass)"),
        ("reflected_mass", "kg", "the most mass a nut carries over the motion: the largest diagonal entry of the"
         " robot's actuator-space mass matrix, over the samples and legs"),
        ("rms_screw_torque", "N.m", "RMS torque at the screw shaft (a gearhead's output) over the duty cycle"),
        ("peak_current_duration", "s", "longest stretch the current stays above the amplifier's continuous current"),
        ("gearhead", "", "catalog id of the gearhead between motor and screw (null: the gear given by its ratio)"),
        ("combination", "", "whether the maker's combination table (maxon's modular system) lists the motor with"
         " the gearhead: 'listed', or 'unconfirmed' (pupu3 size --any-gearhead; null: no gearhead)"),
        ("unchecked", "", "the checks a candidate's parts call for that are not made, no source giving their limit,"
         " each in words with the value it would judge"),
        ("amplifier", "", "catalog id of the servo amplifier feeding each motor (null: none checked)"),
        ("bus", "", "the supply bus the three drives share, when they brake"),
        ("energy_braking", "J", "most energy the three drives return together in one stretch"),
        ("voltage_bus_peak", "V", "bus voltage energy_braking would lift the bus to on its capacitance alone, without a"
         " brake resistor, from the supply's highest output"),
        ("power_regenerative_bus", "W", "largest power the three drives return together"),
        ("brake_resistor", "Ohm", "largest shunt resistance that holds the bus at voltage_bus_limit at"
         " power_regenerative_bus, where the capacitance alone would not (null: none needed)"),
        ("power_brake_resistor", "W", "mean power the drives return over the duty cycle: what a shunt dissipates"
         " at most"),
        ("energy_drawn", "J", "energy per cycle the three drives draw from the bus where they motor (the positive"
         " part of their power together, dwell included): what the supply delivers when a brake resistor burns"
         " what they return"),
        ("energy_net", "J", "energy per cycle the three drives draw from the bus net of what they return (their"
         " energy_per_cycle together)"),
        ("voltage_supply_max", "V", "the supply's highest output, voltage x (1 + tolerance): the bus at rest"),
        ("voltage_supply_min", "V", "the supply's lowest output, voltage x (1 - tolerance)"),
        ("voltage_bus_limit", "V", "highest voltage the bus may reach when the drives brake: the lower of the"
         " supply's overvoltage threshold and the amplifier's supply maximum"),
        ("capacitance_bus", "F", "capacitance on the bus: the supply's own output capacitance and bus_capacitance"),
        ("capacitance_needed", "F", "least bus capacitance that keeps the bus below voltage_bus_limit without a"
         " brake resistor, 2 energy_braking / (voltage_bus_limit^2 - voltage_supply_max^2) (null: none can)"),
        ("supply", "", "catalog id of the power supply that feeds the bus (an assumed one: its voltage and"
         " '(assumed)')"),
        ("thresholds", "", "the sizing limits in force"),
        ("limit_rms_torque", "1", "RMS torque limit as a fraction of the nominal torque"),
        ("limit_rms_current", "1", "RMS current limit as a fraction of the nominal current"),
        ("limit_peak_torque", "1", "peak torque limit as a multiple of the nominal torque"),
        ("limit_voltage", "1", "peak voltage limit as a fraction of the motor's nominal voltage (before its reserve)"),
        ("limit_speed", "1", "peak speed limit as a fraction of the max permissible speed"),
        ("limit_inertia_ratio", "1", "largest load-to-motor inertia ratio allowed"),
        ("limit_tracking_error", "m", "largest settled tracking error allowed (co-simulation)"),
        ("limit_temperature_winding", "degC", "winding temperature limit where the sheet gives none"),
        ("limit_screw_life", "h", "least L10 life a ball screw must reach at this duty"),
        ("limit_static_safety", "1", "least static safety factor C0a / F_max of a screw"),
        ("operating_factor", "1", "HIWIN's operating-condition factor f_p on the mean load in the life"),
        ("bus_capacitance", "F", "capacitance on the supply bus besides the supply's own (the amplifiers' and any"
         " added; pupu3's assumption unless given) that takes the braking energy"),
        ("brake_resistor_fitted", "", "whether a shunt (brake resistor) is fitted where braking would lift the bus"
         " above voltage_bus_limit (else the bus voltage is checked)"),
        ("thrust_bearing", "", "whether the screw has its own thrust bearing (else a gearhead's output bearing"
         " carries the axial load)"),
        ("bound", "", "whether a check's value must be 'at most' or 'at least' its limit"),
        ("dwell", "s", "holding time at the end pose between repeated cycles of a one-way motion"),
        ("repeat", "1", "how many times the duty cycle runs from ambient ('continuous' or null: without end)"),
        ("one_way", "", "whether the duty is a one-way motion (repeated as if carried back) or a closed cycle"),
        ("period", "s", "one duty cycle's duration, a one-way motion's dwell included"),
        ("screening_tolerance", "1", "fraction past a limit within which screening still keeps a candidate for the"
         " co-simulation (never shown as a limit)"),
        ("objective", "", "what ranks the feasible candidates: size, energy or margin (docs/sizing.md)"),
        ("ranking", "", "how candidates are ordered, in words"),
        ("screening_error", "1", "the screening's largest error against the co-simulation over the confirmed"
         " candidates: energy_per_cycle relative, margin in margin units (null: none co-simulated)"),
        ("recommended", "", "the recommended candidate (null: none passes every check)"),
        ("runners_up", "", "the candidates ranked before the recommendation and why each lost"),
        ("reason", "", "why a candidate lost"),
        ("left_out", "", "what was not made a candidate, and why (a motor no --supply feeds, a gearhead maxon does"
         " not list for the motor)"),
        ("screening", "", "every candidate's screening"),
        ("co_simulation", "", "the co-simulated candidates: sizing and co-simulation summary"),
        ("sizing", "", "a candidate's figures and checks"),
        ("summary", "", "a co-simulation's summary"),
        ("rank", "1", "place in the ranking, 1 first"),
    ],
    "Monte Carlo sizing (pupu3 size --samples: summary.json's odds, DIR/samples.csv and samples.parquet)": [
        ("odds", "", "the verdict with its odds: the finalists co-simulated over sampled tolerances (docs/sizing.md)"),
        ("tolerances", "", "the tolerances sampled, one entry per figure"),
        ("figure", "", "the name of a toleranced figure (motor_models.tolerances.TOLERANCE_FIGURES)"),
        ("distribution", "", "how a toleranced figure is spread about its catalog value"),
        ("spread", "", "a tolerance's spread: a fraction of the figure (relative) or in the figure's unit"),
        ("relative", "", "whether a tolerance's spread and deviations are fractions of the figure"),
        ("offset", "", "where a tolerance's distribution is centred from the catalog's figure, in the deviation's unit"
         " (0 but for a duty cycle's payload_range)"),
        ("samples", "1", "how many sampled cases each finalist is co-simulated over"),
        ("seed", "1", "the seed the cases are drawn from (the same seed, the same cases)"),
        ("sampling", "", "how the cases are drawn: lhs (Latin hypercube) or sobol (scipy.stats.qmc)"),
        ("required", "1", "the probability of passing every check the recommendation requires (its lower bound)"),
        ("confidence", "1", "the confidence level of every interval and lower bound of a probability"),
        ("samples_needed", "1", "the fewest samples that can show the required probability at the confidence"),
        ("finalists", "", "the co-simulated candidates over the samples, in rank order"),
        ("check_key", "", "a check's key among a candidate's checks: its reserve's key, or its quantity"),
        ("margin_nominal", "1", "a check's margin in the nominal co-simulation"),
        ("passed_nominal", "", "whether the nominal co-simulation passed (the check, or every check)"),
        ("probability", "1", "the fraction of the samples that passed (the check, or every check at once)"),
        ("probability_low", "1", "the low end of its two-sided Clopper-Pearson interval at the confidence"),
        ("probability_high", "1", "the high end of that interval"),
        ("probability_lower_bound", "1", "its one-sided Clopper-Pearson lower bound at the confidence"),
        ("margin_p5", "1", "the 5th percentile of a check's margin over the samples that ran"),
        ("worst_case", "", "a check's worst sampled case: its sample, margin and value (null: it did not run)"),
        ("worst_sample", "1", "the sample of a finalist's smallest margin over its graded checks"),
        ("sample", "1", "index of a sampled case, 0 first (the same case for every finalist)"),
        ("samples_run", "1", "how many of the samples could be co-simulated (the others fail every check)"),
        ("samples_chattering", "1", "how many of the samples' runs warned of chatter (their figures are the coupling"
         " scheme's, not the machine's)"),
        ("warning_kinds", "", "the kinds of the warnings a sample's run gave, comma-separated (stall,"
         " near_singularity, above_base, chatter; empty: none)"),
        ("sensitivity", "", "a check's margin's rank correlation (Spearman) with each toleranced figure"),
        ("rank_correlation", "1", "Spearman's rank correlation over the samples, in [-1, 1]"),
        ("reruns", "", "the worst sampled cases as pupu3 cosim runs: their files and command"),
        ("rerun_files", "", "the files a rerun reads: the sampled and the catalog's parts, the sampled robot"),
        ("rerun_command", "", "the pupu3 cosim command that reruns a sampled case, one string per argument"),
        *((f"deviation_{figure}", "", f"a sample's deviation of {figure} from the catalog's figure (a fraction where"
           " its tolerance is relative, else in the figure's unit)") for figure in ODDS_FIGURES),
        *((f"margin_{key}", "1", f"a sample's margin of the check {key} (empty: the case did not run)")
          for key in ODDS_CHECK_KEYS),
    ],
    "Sweep settings and counts (DIR/summary.json of pupu3 sweep; the [sweep] keys of SWEEP.toml)": [
        ("sweep", "", "the sweep's settings as read, its paths resolved"),
        ("motors", "", "the motor axis: catalog ids"),
        ("screws", "", "the screw axis: catalog ids"),
        ("gears", "1", "the plain-gear axis: motor turns per screw turn"),
        ("gearheads", "", "the gearhead axis: catalog ids, their limits checked"),
        ("amplifiers", "", "the amplifier axis: catalog ids, their limits checked"),
        ("payloads", "kg", "the payload axis: masses added to the platform"),
        ("durations", "s", "the duration axis: every motion run in each (empty: its own)"),
        ("trajectories", "", "the motion axis: cycles, examples or files (resolved paths)"),
        ("cosimulate", "", "whether each case is confirmed by co-simulation"),
        ("backend", "", "what co-simulates: python, or fmu"),
        ("catalog", "", "a user's catalog file on top of the built-in one (null: none)"),
        ("cases_total", "1", "how many cases the grid has"),
        ("cases_finished", "1", "how many have a row in DIR/results (a resumed sweep's included)"),
        ("cases_passed", "1", "how many of those pass every check"),
        ("cases_failed", "1", "how many were stopped by an error (their failure is in their row)"),
    ],
    "Sweeps (one row per case in DIR/results/ of pupu3 sweep)": [
        ("case", "", "id of a case: a hash of its inputs and the sweep's settings"),
        ("payload", "kg", "mass added to the platform"),
        ("duration", "s", "duration the motion is run in"),
        ("screening_passed", "", "whether the screening passed every check"),
        ("failed_checks", "", "names of the checks that failed, separated by '; '"),
        ("failure", "", "the error that stopped the case (empty: none)"),
        ("wall_time", "s", "computing time of the case"),
    ],
}

QUANTITIES: dict[str, Quantity] = {}
"""name -> :class:`Quantity`, every name of the project."""
for _section, _rows in _SECTIONS.items():
    for _row in _rows:
        _name, _unit, _text, *_rest = _row
        if _name in QUANTITIES:  # one name, one quantity
            raise AssertionError(f"quantity {_name!r} is defined twice")
        QUANTITIES[_name] = Quantity(_name, _unit, _text, bool(_rest and _rest[0]), _section)


def quantity(name: str) -> Quantity:
    """The quantity ``name`` stands for, a leg's suffix resolved: ``quantity("f10_A")``.

    Raises KeyError naming ``name`` when it is not in the table.
    """
    found = QUANTITIES.get(name)
    if found is not None:
        return Quantity(found.name, found.unit, found.description.replace("{leg}", "this leg"), found.per_leg,
                        found.section)
    family, _, leg = name.rpartition("_")
    found = QUANTITIES.get(family)
    if found is None or not found.per_leg or leg not in LEGS:
        raise KeyError(f"{name!r} is not a name in pupu3's quantity table")
    return Quantity(name, found.unit, found.description.replace("{leg}", f"leg {leg}"), False, found.section)


def is_known(name: str) -> bool:
    """Whether ``name`` is in the table (a per-leg family with or without a leg's suffix)."""
    try:
        quantity(name)
    except KeyError:
        return False
    return True


def unit(name: str) -> str:
    """SI unit of a quantity by its one name, e.g. ``unit("f10_A") == "N"``."""
    return quantity(name).unit


def description(name: str) -> str:
    """One-line description of a quantity by its one name."""
    return quantity(name).description


def per_leg(family: str) -> tuple[str, str, str]:
    """The three per-leg names of a family: ``per_leg("f10") == ("f10_A", "f10_B", "f10_C")``."""
    if not QUANTITIES[family].per_leg:
        raise KeyError(f"{family!r} is not a per-leg quantity")
    return tuple(f"{family}_{leg}" for leg in LEGS)  # type: ignore[return-value]


def names_with_prefix(prefix: str, section: str | None = None) -> tuple[str, ...]:
    """Every name of the table that starts with ``prefix``, in table order (``"motor."``); only
    those of the sections whose title starts with ``section``, when given."""
    return tuple(name for name, item in QUANTITIES.items()
                 if name.startswith(prefix) and (section is None or item.section.startswith(section)))


def glossary_markdown() -> str:
    """``docs/glossary.md``: the table, section by section (``python -m pupu3 glossary``)."""
    lines = ["# Glossary: one name per quantity", "",
             "Generated from `pupu3_model/quantities.py` by `pupu3 glossary`; do not edit by hand.",
             "A name marked *per leg* is written with the leg's suffix, `_A`, `_B` or `_C`, wherever",
             "three legs share a table (`f10_A`, `current_C`), and without it inside a one-leg component",
             "(the drive FMU). A dotted name is an attribute path (`motor.resistance`), in JSON a key",
             "inside its parent's object. An empty unit marks text, a flag or a grouping key.", ""]
    for section, _rows in _SECTIONS.items():
        lines += [f"## {section}", "", "| name | unit | meaning |", "| --- | --- | --- |"]
        for item in QUANTITIES.values():
            if item.section == section:
                name = f"`{item.name}_A..C`" if item.per_leg else f"`{item.name}`"
                text = item.description.replace("{leg}", "the leg")
                lines.append(f"| {name} | {item.unit} | {text}{' (per leg)' if item.per_leg else ''} |")
        lines.append("")
    return "\n".join(lines)
