"""Names, units and descriptions of the drive's quantities (FMU variables, CSV columns).

Parameters are named by their place in the model: ``motor.resistance`` is
``Drive.motor.resistance``, ``screw.lead`` is ``Drive.screw.lead``.
"""

from __future__ import annotations

MOTOR_PARAMETERS = {
    "resistance": ("Ohm", "terminal resistance at 25 degC"),
    "inductance": ("H", "terminal inductance"),
    "torque_constant": ("N.m/A", "torque constant k (= back-EMF constant in V s/rad)"),
    "rotor_inertia": ("kg.m2", "rotor inertia"),
    "supply_voltage": ("V", "supply (nominal) voltage"),
    "nominal_current": ("A", "max continuous current"),
    "nominal_torque": ("N.m", "max continuous torque"),
    "no_load_current": ("A", "no-load current at the supply voltage"),
    "viscous_friction": ("N.m.s/rad", "viscous friction"),
    "coulomb_friction": ("N.m", "Coulomb friction (default k times the no-load current)"),
    "max_speed": ("rad/s", "max permissible speed (0: unknown)"),
    "r_th_winding_housing": ("K/W", "thermal resistance winding-housing (0: unknown, no thermal model)"),
    "r_th_housing_ambient": ("K/W", "thermal resistance housing-ambient (0: unknown)"),
    "tau_winding": ("s", "thermal time constant of the winding (0: unknown)"),
    "tau_housing": ("s", "thermal time constant of the housing (0: unknown)"),
    "ambient_temperature": ("degC", "ambient temperature"),
    "max_winding_temperature": ("degC", "max winding temperature (0: unknown)"),
    "copper_temperature_coefficient": ("1/K", "resistance temperature coefficient of copper"),
}
SCREW_PARAMETERS = {
    "lead": ("m", "nut travel per screw turn"),
    "efficiency": ("1", "forward efficiency (motor driving the load)"),
    "back_efficiency": ("1", "back-driving efficiency (load driving the motor); 0 is self-locking"),
    "diameter": ("m", "nominal diameter"),
    "core_diameter": ("m", "core (root) diameter"),
    "length": ("m", "unsupported length"),
    "inertia": ("kg.m2", "rotating inertia of the screw"),
    "dynamic_load": ("N", "dynamic load rating (0: unknown)"),
    "static_load": ("N", "static load rating (0: unknown)"),
}
GEAR_PARAMETERS = {
    "ratio": ("1", "motor turns per screw turn"),
    "efficiency": ("1", "gear efficiency"),
    "inertia": ("kg.m2", "gear inertia at the motor shaft"),
}
DRIVE_SIGNALS = {
    "u": ("V", "terminal voltage"),
    "f_load": ("N", "axial force the nut must receive, along +z1 (the inverse dynamics' f10)"),
    "lambda": ("m", "nut position along the rail axis z1"),
    "lambda_dot": ("m/s", "nut velocity along z1"),
    "current": ("A", "motor current"),
    "torque": ("N.m", "motor torque k i"),
    "speed": ("rad/s", "motor speed"),
    "power_electrical": ("W", "electrical input power u i"),
    "power_mechanical": ("W", "mechanical power delivered to the nut, f_load lambda_dot"),
    "temperature_winding": ("degC", "winding temperature"),
    "lambda0": ("m", "initial nut position (the drive starts at rest there)"),
}

QUANTITIES: dict[str, tuple[str, str]] = dict(DRIVE_SIGNALS)
for _name, _entry in MOTOR_PARAMETERS.items():
    QUANTITIES[f"motor.{_name}"] = _entry
for _name, _entry in SCREW_PARAMETERS.items():
    QUANTITIES[f"screw.{_name}"] = _entry
for _name, _entry in GEAR_PARAMETERS.items():
    QUANTITIES[f"gear.{_name}"] = _entry


def drive_parameters(motor, screw, gear, lambda0: float) -> dict[str, float]:
    """The LeadScrewDrive FMU's parameter values for these components, by name (unknown as 0)."""
    values = {}
    for prefix, source, names in (("motor", motor, MOTOR_PARAMETERS), ("screw", screw, SCREW_PARAMETERS),
                                  ("gear", gear, GEAR_PARAMETERS)):
        for name in names:
            value = getattr(source, name)
            values[f"{prefix}.{name}"] = 0.0 if value is None else float(value)
    values["lambda0"] = float(lambda0)
    return values
