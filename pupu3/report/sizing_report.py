"""The files of ``pupu3 size``: ``report.html`` (one self-contained page), ``summary.json`` and
``candidates.csv`` (one row per candidate and check, both stages)."""

from __future__ import annotations

import csv
import html
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from motor_models.thermal import winding_temperature_history
from pupu3_model import FORCE_FAMILIES, LEGS
from pupu3_model.quantities import quantity

from ..cosim.summary import CascadeSummary
from ..io import atomic_open, check_names, write_json, write_units
from ..record import RunInputs, html_line
from ..sizing import OBJECTIVES, Check, Selection, Sizing, Thresholds
from ..sizing.figures import LIFE_CAP, UNCONFIRMED
from ..sizing.selection import SCREENING_ERROR, Confirmation, energy_per_cycle, runaway
from .plots import FAMILY_TITLES, LEG_STYLES, plot_legs, png_data_uri
from .units import number, shown

if TYPE_CHECKING:
    from ..sizing.montecarlo import Odds

CANDIDATE_COLUMNS = ("rank", "candidate", "motor", "screw", "gear.ratio", "source", "check", "quantity", "value",
                     "limit", "unit", "margin", "passed", "recommended", "limit_maker", "reserve")
"""Columns of candidates.csv: every check of every candidate, screening and co-simulation."""


def candidate_rows(selection: Selection) -> list[list]:
    """The rows of candidates.csv, in rank order, screening before co-simulation."""
    recommended = selection.recommended.candidate.label if selection.recommended else None
    rows = []
    for rank, screened in enumerate(selection.screened, start=1):
        label = screened.candidate.label
        stages = [screened]
        if label in selection.confirmed:
            stages.append(selection.confirmed[label].sizing)
        for sizing in stages:
            for c in sizing.checks:
                rows.append([rank, label, sizing.candidate.motor.name, sizing.candidate.screw.name,
                             sizing.candidate.gear.ratio, sizing.source, c.check, c.quantity, c.value, c.limit, c.unit,
                             round(c.margin, 6), c.passed, label == recommended, c.limit_maker, c.reserve])
    return rows


def write_selection(selection: Selection, out_dir: str | Path, inputs: RunInputs | None = None,
                    odds: Odds | None = None) -> None:
    """DIR/report.html, DIR/summary.json, DIR/candidates.csv (each written atomically); the
    run's ``inputs`` (:mod:`pupu3.record`) head the summary and the report. With ``odds``
    (``pupu3 size --samples``) also the per-sample tables and the worst cases' rerun files
    (:func:`pupu3.report.odds_report.write_odds`), the summary's ``odds`` and the report's
    section on them."""
    out_dir = Path(out_dir)
    extra = {}
    if odds is not None:
        from .odds_report import sample_columns, write_odds

        odds = write_odds(odds, out_dir)
        extra = {"odds": odds}
    report = render_report(selection, inputs, odds)
    write_json(out_dir / "summary.json", {"inputs": inputs, **selection.to_json(), **extra})
    check_names(CANDIDATE_COLUMNS, "candidates.csv")
    with atomic_open(out_dir / "candidates.csv") as handle:
        writer = csv.writer(handle)
        writer.writerow(CANDIDATE_COLUMNS)
        writer.writerows(candidate_rows(selection))
    write_units(out_dir, CANDIDATE_COLUMNS, *([sample_columns(odds)] if odds is not None else []))
    with atomic_open(out_dir / "report.html") as handle:
        handle.write(report)


# ---------------------------------------------------------------------- figures
def _figure_trajectory(selection: Selection) -> str:
    import matplotlib.pyplot as plt

    motion = selection.trajectory
    figure, axes = plt.subplots(figsize=(6.1, 3), layout="constrained")
    for j, axis in enumerate("xyz"):
        axes.plot(motion.time, motion.position[:, j] * 1e3, label=axis)
    axes.set(xlabel="time t [s]", ylabel="position of G [mm] (z down)", title=f"Trajectory: {motion.name}")
    axes.grid(True, alpha=0.4)
    axes.legend()
    return png_data_uri(figure)


def _figure_forces(selection: Selection) -> str:
    import matplotlib.pyplot as plt

    forces = selection.forces
    figure, axes = plt.subplots(len(FORCE_FAMILIES), 1, figsize=(6.1, 2.2 * len(FORCE_FAMILIES)), layout="constrained",
                                sharex=True)
    for axis, family in zip(axes, FORCE_FAMILIES, strict=True):
        plot_legs(axis, forces.trajectory.time, getattr(forces, family).T)
        axis.set_title(FAMILY_TITLES[family], fontsize=9)
        axis.set_ylabel(f"{family} [N]")
        axis.grid(True, alpha=0.4)
    axes[0].legend(ncol=3)
    axes[-1].set_xlabel("time t [s]")
    return png_data_uri(figure)


def _supply_line(sizing: Sizing) -> tuple[float, float, str]:
    """The voltage the amplifier can put on the motor at most [V] (max duty x supply - its drop,
    or the supply without an amplifier), the winding's resistance when hot [Ohm] (at the hottest
    winding temperature of the duty, else the sheet's limit) and both in words."""
    motor, amplifier = sizing.candidate.motor, sizing.candidate.amplifier
    voltage = amplifier.max_output_voltage(motor.supply_voltage) if amplifier else motor.supply_voltage
    hot = sizing.worst.temperature_winding_peak
    hot = hot if hot is not None else motor.max_winding_temperature or motor.ambient_temperature
    who = f"the {amplifier.name}'s max output" if amplifier else "the supply"
    return voltage, motor.resistance_at(hot), f"{who}, {voltage:.1f} V, winding at {hot:.0f} degC"


def _figure_operating_points(confirmation: Confirmation, thresholds: Thresholds) -> str:
    """Speed-torque plane in rpm and mN m: operating points over the continuous and intermittent
    areas, and the line the amplifier's largest output voltage draws with a hot winding (a cold
    one at the full supply would promise torque the drive cannot give); the legend below the axes."""
    import matplotlib.pyplot as plt

    sizing, columns = confirmation.sizing, confirmation.result.columns
    motor = sizing.candidate.motor
    rpm, mnm = 30.0 / np.pi, 1e3
    speed_limit = motor.max_speed if motor.max_speed is not None else motor.no_load_speed
    peak = min(thresholds.limit_peak_torque * motor.nominal_torque, motor.stall_torque)
    figure, axes = plt.subplots(figsize=(6.1, 4.6), layout="constrained")
    axes.fill_between([0, speed_limit * rpm], 0, motor.nominal_torque * mnm, color="tab:green", alpha=0.15,
                      label="continuous area (nominal torque)")
    axes.fill_between([0, speed_limit * rpm], motor.nominal_torque * mnm, peak * mnm, color="tab:orange", alpha=0.12,
                      label=f"intermittent area (up to {thresholds.limit_peak_torque:g} x nominal)")
    voltage, resistance, words = _supply_line(sizing)
    k = motor.torque_constant
    w = np.linspace(0, voltage / k, 50)
    axes.plot(w * rpm, k * (voltage - k * w) / resistance * mnm, color="red", linewidth=1.0,
              label=f"voltage limit: {words}")
    axes.axvline(speed_limit * rpm, color="black", linewidth=0.8, linestyle="--",
                 label="max permissible speed" if motor.max_speed is not None else "no-load speed")
    for leg in LEGS:
        color, _ = LEG_STYLES[leg]
        axes.plot(np.abs(columns[f"speed_{leg}"]) * rpm, np.abs(columns[f"torque_{leg}"]) * mnm, ".", markersize=2,
                  color=color, label=f"leg {leg}")
    axes.set(xlim=(0, speed_limit * rpm * 1.05), ylim=(0, peak * mnm * 1.15), xlabel="|motor speed| [rpm]",
             ylabel="|motor torque| [mN m]", title=f"Operating points: {sizing.candidate.label}")
    axes.title.set_fontsize(9)
    axes.grid(True, alpha=0.4)
    figure.legend(loc="outside lower center", ncol=2, fontsize=7, markerscale=4)
    return png_data_uri(figure)


def _figure_thermal(confirmation: Confirmation, thresholds: Thresholds, repeat: int | None) -> str | None:
    """The hottest winding temperature of each cycle over the repeated duty from a cold motor,
    each leg, with the periodic state and the limit."""
    import matplotlib.pyplot as plt

    sizing, columns = confirmation.sizing, confirmation.result.columns
    motor = sizing.candidate.motor
    if not motor.thermal_known:
        return None
    t = np.asarray(columns["t"])
    figure, axes = plt.subplots(figsize=(6.1, 4.0), layout="constrained")
    for leg in LEGS:
        hold = sizing.legs[leg].holding_current
        ends, hottest, steady = winding_temperature_history(motor, t, columns[f"current_{leg}"], thresholds.dwell,
                                                            hold, repeat)
        color, style = LEG_STYLES[leg]
        axes.plot(ends / 60.0, hottest, color=color, linestyle=style, label=f"leg {leg}")
        axes.axhline(steady, color=color, linewidth=0.6, linestyle=":")
    limit = motor.max_winding_temperature or thresholds.limit_temperature_winding
    axes.axhline(limit, color="red", linewidth=1.0, linestyle="--", label=f"limit {limit:g} degC")
    axes.set(xlabel="time from a cold motor [min]", ylabel="hottest winding temperature in the cycle [degC]",
             title=("Winding over " + (f"{repeat} cycles" if repeat else "repeated cycles (dotted: periodic state)")
                    + f", ambient {motor.ambient_temperature:g} degC"))
    axes.title.set_fontsize(9)
    axes.grid(True, alpha=0.4)
    figure.legend(loc="outside lower center", ncol=4, fontsize=7)
    return png_data_uri(figure)


def _figure_time(confirmation: Confirmation) -> str:
    """One cycle of the three legs: current, voltage (against the amplifier's largest output),
    winding temperature, tracking error."""
    import matplotlib.pyplot as plt

    result = confirmation.result
    columns = result.columns
    voltage, _, words = _supply_line(confirmation.sizing)
    panels = (("current", "current [A]", 1.0), ("u", "voltage u [V]", 1.0),
              ("temperature_winding", "winding [degC]", 1.0), ("error", "tracking error [mm]", 1e3))
    figure, axes = plt.subplots(len(panels), 1, figsize=(6.1, 7.5), layout="constrained", sharex=True)
    for axis, (family, label, scale) in zip(axes, panels, strict=True):
        plot_legs(axis, columns["t"], [scale * columns[f"{family}_{leg}"] for leg in LEGS])
        axis.set_ylabel(label)
        axis.grid(True, alpha=0.4)
    for sign in (1, -1):
        axes[1].axhline(sign * voltage, color="red", linewidth=0.8, linestyle="--",
                        label=words.rsplit(", winding", 1)[0] if sign > 0 else None)
    axes[-1].set_xlabel("time t [s]")
    axes[0].set_title(f"{result.summary.motor} + {result.summary.screw}: one cycle (winding from a cold start)",
                      fontsize=9)
    handles, labels = axes[1].get_legend_handles_labels()
    figure.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=8)
    return png_data_uri(figure)


# ---------------------------------------------------------------------- the page
def _figure(value: float, check_or_unit, quantity: str = "") -> str:
    """A figure in engineers' units (:mod:`pupu3.report.units`), escaped for the page."""
    if isinstance(check_or_unit, Check):
        return html.escape(shown(value, check_or_unit.unit, check_or_unit.quantity))
    return html.escape(shown(value, check_or_unit, quantity))


def _yes_no(check: Check) -> bool:
    """A check with nothing to grade: it holds or not (its maker's limit and its value 0: held
    with the amplifier off by the screw itself, no end stop reached)."""
    return check.limit_maker == 0.0 and check.bound == "at most"


def _shown(check: Check) -> tuple[str, str]:
    """(value, limit) of a check as the report prints them, each with its unit."""
    sign = "&ge;" if check.bound == "at least" else "&le;"
    if runaway(check):
        value = "thermal runaway"
    elif check.quantity == "screw_life" and check.value >= LIFE_CAP:
        value = f"over {_figure(LIFE_CAP, check)}"
    else:
        value = _figure(check.value, check)
    return value, f"{sign} {_figure(check.limit, check)}"


def _margin(check: Check) -> str:
    """A check's margin as it reads: "12 %" below an at-most limit; an at-least check's value as
    a multiple of its least ("2 400 x the least"), never a near-100 %; none for a yes/no check."""
    if _yes_no(check):
        return "&ndash;"
    if check.bound == "at least":
        return f"{number(check.value / check.limit)} &times; the least" if check.limit > 0 else "&ndash;"
    return f"{100 * check.margin:.0f} %"


def _failure(check: Check) -> str:
    """A failed check in words, engineers' units (the reasons on the page)."""
    if runaway(check):
        return f"{check.check}: thermal runaway (no steady state below the {shown(check.limit, check.unit)} limit)"
    relation = "<" if check.bound == "at least" else ">"
    return (f"{check.check} {shown(check.value, check.unit, check.quantity)} {relation}"
            f" {shown(check.limit, check.unit, check.quantity)}")


def _graded(sizing: Sizing) -> list[Check]:
    """The checks that have a margin to speak of (not the yes/no ones)."""
    return [c for c in sizing.checks if not _yes_no(c)] or list(sizing.checks)


def _tightest(sizing: Sizing) -> Check:
    return min(_graded(sizing), key=lambda c: c.margin)


def _verdict(passed: bool) -> str:
    return "<span class='pass'>pass</span>" if passed else "<span class='fail'>fail</span>"


def _checks_table(sizing: Sizing) -> str:
    rows = []
    for c in sizing.checks:
        value, limit = _shown(c)
        rows.append(f"<tr><td>{html.escape(c.check)}</td><td class='n'>{value}</td><td class='n'>{limit}</td>"
                    f"<td class='n'>{_margin(c)}</td><td>{_verdict(c.passed)}</td></tr>")
    for u in sizing.unchecked:  # said where the checks are: a missing limit is no pass
        rows.append(f"<tr><td>{html.escape(u.check)}</td><td class='n'>{_figure(u.value, u.unit, u.quantity)}</td>"
                    f"<td>no published limit for {html.escape(u.missing)}</td><td class='n'>&ndash;</td>"
                    "<td>not checked</td></tr>")
    return ("<table><tr><th>check (worst leg)</th><th>value</th><th>limit</th><th>margin</th>"
            f"<th>verdict</th></tr>{''.join(rows)}</table>")


def _side_by_side(sizings: list[Sizing]) -> str:
    """Each check's margin for the recommendation and its two runners-up, a column each."""
    names = list(dict.fromkeys(c.check for s in sizings for c in s.checks))
    head = "".join(f"<th>{'recommended' if i == 0 else f'runner-up {i}'}<br><small>{html.escape(s.candidate.label)}"
                   f" ({html.escape(s.source)})</small></th>" for i, s in enumerate(sizings))
    body = []
    for name in names:
        cells = []
        for s in sizings:
            c = next((c for c in s.checks if c.check == name), None)
            if c is None:
                cells.append("<td class='n'>&ndash;</td>")
                continue
            value, _ = _shown(c)
            cells.append(f"<td class='n {'' if c.passed else 'fail'}'>{value}<br><small>margin"
                         f" {_margin(c)}</small></td>")
        body.append(f"<tr><td>{html.escape(name)}</td>{''.join(cells)}</tr>")
    energy = "".join(f"<td class='n'>{energy_per_cycle(s):.1f} J</td>" for s in sizings)
    body.append(f"<tr><td>energy per cycle from the supply (three actuators)</td>{energy}</tr>")
    return (f"<table><tr><th>check</th>{head}</tr>{''.join(body)}</table>"
            "<p class='note'>&ndash;: no such check for that candidate (no gearhead or amplifier, or the catalog"
            " gives no limit), or no margin to grade.</p>")


def _runners_up(selection: Selection) -> list[Sizing]:
    """The two drives ranked right after the recommendation that pass the screening (their
    co-simulation's figures where they ran); a drive is a motor, screw and gear, whatever its
    amplifier, so that the amplifier alone never makes a runner-up."""
    if selection.recommended is None:
        return []
    label = selection.recommended.candidate.label
    seen = {_drive(selection.recommended.candidate)}
    after = False
    out = []
    for sizing in selection.screened:
        if sizing.candidate.label == label:
            after = True
            continue
        if after and sizing.passed and _drive(sizing.candidate) not in seen:
            seen.add(_drive(sizing.candidate))
            confirmed = selection.confirmed.get(sizing.candidate.label)
            out.append(confirmed.sizing if confirmed else sizing)
        if len(out) == 2:
            break
    return out


def _drive(candidate) -> tuple:
    return candidate.motor.name, candidate.screw.name, candidate.gear


def _drive_label(candidate) -> str:
    """The drive, its amplifier left out: motor + screw / gearhead or gear (and the mark of an
    unconfirmed pair)."""
    gear = (f" / {candidate.gearhead.name}" if candidate.gearhead is not None
            else "" if candidate.gear.ratio == 1.0 else f" / gear {candidate.gear.ratio:g}")
    return f"{candidate.motor.name} + {candidate.screw.name}{gear}" + (f" {UNCONFIRMED}" if candidate.unconfirmed
                                                                         else "")


def _ranks(ranks: list[int]) -> str:
    """1, 2, 3, 5 -> "1-3, 5"."""
    runs: list[list[int]] = []
    for rank in sorted(ranks):
        if runs and rank == runs[-1][-1] + 1:
            runs[-1].append(rank)
        else:
            runs.append([rank])
    return ", ".join(f"{run[0]}" if len(run) == 1 else f"{run[0]}&ndash;{run[-1]}" for run in runs)


def _grouped_rows(selection: Selection, entries: dict[str, str], head: str, cells) -> str:
    """A table of ``entries`` (candidate label -> what to say of it) grouped by drive (motor,
    screw, gear): one row per drive and what its amplifiers share, the amplifiers named, so that
    nothing is repeated once per amplifier. ``cells(text, labels)`` gives a group's own cells."""
    rank = {s.candidate.label: k for k, s in enumerate(selection.screened, start=1)}
    candidate = {s.candidate.label: s.candidate for s in selection.screened}
    every = {s.candidate.amplifier.name for s in selection.screened if s.candidate.amplifier is not None}
    groups: dict[str, dict[str, list[str]]] = {}
    for label, text in entries.items():
        groups.setdefault(_drive_label(candidate[label]), {}).setdefault(text, []).append(label)
    rows = []
    for drive, by_text in sorted(groups.items(), key=lambda item: min(rank[label] for labels in item[1].values()
                                                                        for label in labels)):
        for k, (text, labels) in enumerate(by_text.items()):
            named = [candidate[label].amplifier.name for label in labels if candidate[label].amplifier is not None]
            amplifiers = ("all" if len(every) > 1 and set(named) == every else ", ".join(named) or "&ndash;")
            first = (f"<td rowspan='{len(by_text)}'>{html.escape(drive)}</td>" if k == 0 else "")
            pick = selection.recommended is not None and selection.recommended.candidate.label in labels
            rows.append(f"<tr{' class=recommended' if pick else ''}>"
                        f"<td class='n'>{_ranks([rank[label] for label in labels])}</td>{first}"
                        f"<td>{html.escape(amplifiers) if amplifiers != '&ndash;' else amplifiers}</td>"
                        f"{cells(text, labels)}</tr>")
    return f"<table><tr><th>rank</th><th>drive</th><th>amplifiers</th>{head}</tr>{''.join(rows)}</table>"


def _reasons_table(selection: Selection) -> str:
    """Why each candidate ranked before the recommendation lost, one row per drive: the checks
    its amplifiers fail alike, then what each amplifier fails on top (its own checks)."""
    reasons = selection.reasons(_failure)
    if not reasons:
        return "<p>None: the recommendation is the first candidate in the ranking.</p>"
    sizing = {s.candidate.label: s for s in selection.screened}
    by_drive: dict[str, list[str]] = {}
    for label in reasons:
        by_drive.setdefault(_drive_label(sizing[label].candidate), []).append(label)
    merged = dict(reasons)
    for labels in by_drive.values():
        screened_out = [label for label in labels if not sizing[label].screened_in]
        if len(screened_out) < 2:
            continue
        failed = {label: sizing[label].failed for label in screened_out}
        shared = set.intersection(*({c.check for c in checks} for checks in failed.values()))
        common = [c for c in failed[screened_out[0]] if c.check in shared]
        own = [(sizing[label].candidate.amplifier, [c for c in failed[label] if c.check not in shared])
               for label in screened_out]
        text = "screening: " + (", ".join(_failure(c) for c in common) or "(no check alike)") + "".join(
            f"; with the {amplifier.name if amplifier else 'no amplifier'} also {', '.join(map(_failure, checks))}"
            for amplifier, checks in own if checks)
        merged.update(dict.fromkeys(screened_out, text))
    return _grouped_rows(selection, merged, "<th>stage: the checks it fails</th>",
                         lambda text, labels: f"<td>{html.escape(text)}</td>")


def _thermal_block(selection: Selection) -> str:
    """The winding over the stated duty and in continuous duty, always; a short run flagged."""
    sizing = selection.recommended
    worst, motor = sizing.worst, sizing.candidate.motor
    if worst.temperature_winding_continuous is None:
        return "<p><b>Thermal.</b> The catalog gives this motor no thermal figures: no winding check.</p>"
    duty = ("in continuous duty" if selection.duty.repeat is None
            else f"over {selection.duty.repeat} cycles from cold, {worst.temperature_winding_peak:.1f} degC; in"
                 " continuous duty")
    short = selection.short_run()
    limit = motor.max_winding_temperature or selection.thresholds.limit_temperature_winding
    return (f"<p><b>Thermal.</b> The hottest winding, at {motor.ambient_temperature:g} degC ambient: {duty}"
            f" {worst.temperature_winding_continuous:.1f} degC (limit {limit:g} degC)."
            + (f" <span class='fail'>Warning: {html.escape(short)}.</span>" if short else "") + "</p>")


def _assumed(item, name: str) -> str:
    """" (assumed)" where ``name`` is one of ``item``'s assumed figures."""
    return " (assumed)" if name in getattr(item, "assumed", ()) else ""


def _bus_block(sizing: Sizing, thresholds: Thresholds) -> str:
    """The supply, the bus's limit and what braking asks of it, said as what each figure is; the
    energy per cycle drawn and net."""
    bus = sizing.bus
    if bus is None:
        return ""
    supply, amplifier = sizing.candidate.bus_supply, sizing.candidate.amplifier
    binding = ("the supply's overvoltage threshold" if amplifier is None
               or supply.overvoltage_threshold <= amplifier.supply_max else f"the {amplifier.name}'s supply maximum")
    given = f"--bus-capacitance {1e3 * thresholds.bus_capacitance:g} mF, an assumption unless given"
    parts = f"the supply's own {1e3 * supply.capacitance:g} mF and {given}" if supply.capacitance else given
    text = (f"<p><b>Supply and braking.</b> The bus is fed by {html.escape(supply.name)}: {supply.voltage:g} V"
            f" &plusmn; {100 * supply.tolerance:.2g} %{_assumed(supply, 'tolerance')} (at rest up to"
            f" {bus.voltage_supply_max:.2f} V), overvoltage threshold {supply.overvoltage_threshold:.3g} V"
            f"{_assumed(supply, 'overvoltage_threshold')}"
            + (f"; the {html.escape(amplifier.name)} takes at most {amplifier.supply_max:g} V" if amplifier else "")
            + f". The bus must stay at or below {bus.voltage_bus_limit:.3g} V ({binding}).")
    if bus.energy_braking <= 0.0:
        text += " The drives return no energy to it."
    else:
        text += (f" In their largest braking stretch the three drives return {bus.energy_braking:.2f} J, at up to"
                 f" {bus.power_regenerative_bus:.1f} W. On the bus capacitance alone ({1e3 * bus.capacitance_bus:g} mF:"
                 f" {parts})")
        if bus.brake_resistor is None:
            text += (f" that lifts the bus to {bus.voltage_bus_peak:.1f} V, within its limit: no brake resistor is"
                     " needed.")
        else:
            needed = ("" if bus.capacitance_needed is None else
                      f"; without one the bus would need at least {_capacitance(bus.capacitance_needed)}")
            verdict = ("a brake resistor is needed" if thresholds.brake_resistor_fitted else
                       "the bus voltage check fails: no brake resistor is fitted (--no-brake-resistor)")
            text += (f" it would rise to {bus.voltage_bus_peak:.0f} V, above its {bus.voltage_bus_limit:.3g} V limit:"
                     f" {verdict}. A brake resistor of at most {bus.brake_resistor:.0f} Ohm holds it there (its"
                     f" switch-on voltage between {bus.voltage_supply_max:.2f} V and {bus.voltage_bus_limit:.3g} V),"
                     f" rated for {bus.power_regenerative_bus:.1f} W peak and {bus.power_brake_resistor:.2f} W mean"
                     f"{needed}.")
    returned = bus.energy_drawn - bus.energy_net
    delivered = ("a brake resistor burns what they return, so the supply delivers the energy drawn"
                 if bus.brake_resistor is not None else "the bus capacitance keeps what they return, so the supply"
                 " delivers the net energy")
    text += (f" <b>Energy per cycle</b> (three actuators): {bus.energy_drawn:.1f} J drawn where they motor,"
             f" {bus.energy_net:.1f} J net of the {returned:.1f} J they return; {delivered}"
             " (the energy objective ranks by it).</p>")
    return text


def _capacitance(farad: float) -> str:
    return f"{farad:.3g} F" if farad >= 0.1 else f"{1e3 * farad:.3g} mF"


def _candidates_table(selection: Selection) -> str:
    """Every candidate, grouped by drive: the amplifiers whose verdicts, failed checks and energy
    agree share a row, with the worst margin among them."""
    final = {}
    entries = {}
    for sizing in selection.screened:
        label = sizing.candidate.label
        confirmed = selection.confirmed.get(label)
        final[label] = confirmed.sizing if confirmed else sizing
        cosim = ("not run" if confirmed is None else "pass" if confirmed.sizing.passed else "fail")
        failed = ", ".join(c.check for c in final[label].failed)
        entries[label] = "\t".join((str(sizing.passed), cosim, failed, f"{energy_per_cycle(final[label]):.1f} J"))

    def cells(text: str, labels: list[str]) -> str:
        screened, cosim, failed, energy = text.split("\t")
        worst = min((_tightest(final[label]) for label in labels), key=lambda c: c.margin)
        return (f"<td>{_verdict(screened == 'True')}</td><td>{cosim}</td><td class='n'>{_margin(worst)}</td>"
                f"<td>{html.escape(worst.check)}</td><td>{html.escape(failed) if failed else '&ndash;'}</td>"
                f"<td class='n'>{energy}</td>")

    head = ("<th>screening</th><th>co-simulation</th><th>worst margin</th><th>of check</th><th>failed checks</th>"
            "<th>energy from the supply per cycle</th>")
    return (_grouped_rows(selection, entries, head, cells)
            + "<p class='note'>A drive's amplifiers share a row where their verdicts, failed checks and energy agree;"
            " its worst margin is then the lowest among them. not run: screened out, or ranked after the"
            " recommendation; &ndash;: no check failed. Margins are of the co-simulation where it ran, else of the"
            " screening.</p>")


def _left_out(selection: Selection) -> str:
    """What was not made a candidate, and why."""
    if not selection.left_out:
        return ""
    items = "".join(f"<li>{html.escape(line)}</li>" for line in selection.left_out)
    return f"<p><b>Left out</b> (not candidates):</p><ul>{items}</ul>"


def _reserves_table(thresholds: Thresholds) -> str:
    """Each check's reserve and where its default comes from."""
    from ..sizing.reserves import RESERVES, Reserves

    default = Reserves()
    rows = "".join(
        f"<tr><td><code>{html.escape(key)}</code></td><td class='n'>{100 * value:g} %</td>"
        f"<td>{html.escape(RESERVES[key][1]) if value == getattr(default, key) else 'set for this run'}</td></tr>"
        for key, value in vars(thresholds.reserves).items())
    return ("<p>Each limit is the maker's with a reserve: a value must stay below limit / (1 + reserve), or, for an at-"
            "least check, above limit x (1 + reserve). Margins are against that limit.</p>"
            f"<table><tr><th>reserve</th><th>value</th><th>source of the default</th></tr>{rows}</table>")


def _thresholds_table(thresholds: Thresholds) -> str:
    rows = []
    for name, value in vars(thresholds).items():
        if name == "reserves":
            continue
        described = ("continuous" if value is None else ("yes" if value else "no") if isinstance(value, bool)
                     else html.escape(shown(value, quantity(name).unit, name)))
        rows.append(f"<tr><td><code>{html.escape(name)}</code></td><td class='n'>{described}</td>"
                    f"<td>{html.escape(quantity(name).description)}</td></tr>")
    return f"<table><tr><th>setting</th><th>value</th><th>meaning</th></tr>{''.join(rows)}</table>"


def _noise_text(selection: Selection) -> str:
    """The screening's error against this run's co-simulations, and the ties it makes."""
    error = selection.screening_error()
    measured = ("Nothing was co-simulated, so this run measured no screening error." if error is None else
                f"Against this run's co-simulations the screening's energy per cycle is within"
                f" {100 * error['energy_per_cycle']:.1f} % and its worst margin within"
                f" {100 * error['margin']:.1f} points.")
    return (f"{measured} Candidates whose ranked figure differs by less than {100 * SCREENING_ERROR:g} % (the"
            " screening's error bound) are ties, ranked by their worst margin.")


def _duty_text(selection: Selection) -> str:
    duty = selection.duty
    repeat = "continuously" if duty.repeat is None else f"{duty.repeat} times from a cold motor"
    kind = ("a one-way motion, repeated as if carried back" + (f" after a {duty.dwell:g} s rest" if duty.dwell else "")
            if duty.one_way else "a closed cycle")
    return f"{html.escape(duty.name)}: {kind}, {duty.period:g} s per cycle, run {repeat}"


def _controller_block(confirmation: Confirmation) -> str:
    """The recommended drive's loops as its amplifier runs them: each loop's crossover and margins
    on the robot's worst mode, and which pose and mode that is (docs/drives.md)."""
    controller = confirmation.result.summary.controller
    if not isinstance(controller, CascadeSummary):
        return ""
    rows = []
    for loop in controller.loops:
        margin = "none reached" if loop.gain_margin is None else f"{loop.gain_margin:.2f}"
        crossover = "-" if loop.crossover_hz is None else f"{loop.crossover_hz:.1f}"
        phase = "-" if loop.phase_margin_deg is None else f"{loop.phase_margin_deg:.1f}"
        rows.append(f"<tr><td>{html.escape(loop.loop)}</td><td class='n'>{crossover}</td><td class='n'>{phase}</td>"
                    f"<td class='n'>{margin}</td><td>{html.escape(loop.pose)} pose, mode {loop.mode}"
                    f" ({loop.mass_mode:.2f} kg)</td></tr>")
    assumed = (f" {html.escape(', '.join(controller.assumed))} of the {html.escape(controller.amplifier)} are"
               " pupu3's assumptions (no maker publishes them)." if controller.assumed else "")
    return (f"<h3>The {html.escape(controller.amplifier)}'s loops on the robot's modes</h3>"
            f"<p>{html.escape(controller.structure)}; position loop aimed at"
            f" {controller.position_crossover_hz_target:g} Hz, speed loop at"
            f" {controller.speed_crossover_hz_target:g} Hz on the heaviest mode,"
            f" {controller.phase_margin_deg_target:g} deg on the worst; current loop"
            f" {controller.current_loop.bandwidth_hz:.0f} Hz at {controller.current_loop.rate / 1e3:g} kHz."
            f"{assumed}</p>"
            "<table><tr><th>loop</th><th>crossover [Hz]</th><th>phase margin [deg]</th><th>gain margin</th>"
            "<th>worst mode</th></tr>" + "".join(rows) + "</table>")


def _odds_section(odds: Odds | None) -> str:
    """The section on the odds (``pupu3 size --samples``), or nothing."""
    if odds is None:
        return ""
    from .odds_report import odds_section

    return odds_section(odds)


def _odds_heading(odds: Odds, nominal: str) -> str:
    """The recommendation's heading when the odds decide it (``pupu3 size --samples``): the odds'
    recommendation, or that none shows the required probability though the nominal run passes."""
    if odds.recommended is not None:
        shown = ("" if odds.recommended == nominal else
                 f" (the nominal verdict's {html.escape(nominal)} does not show it)")
        return (f"<p class='pass'><b>Recommended with its odds: {html.escape(odds.recommended)}</b>: passes every"
                f" check with a probability of at least {odds.required:g} at {100 * odds.confidence:g} % confidence"
                f" over {odds.samples} samples{shown}.</p>")
    best = max(odds.finalists, key=lambda f: f.odds.probability_lower_bound)
    return (f"<p class='fail'><b>Not recommended: no finalist passes every check with a probability of at least"
            f" {odds.required:g}</b> ({100 * odds.confidence:g} % confidence, {odds.samples} samples; the best,"
            f" {html.escape(best.candidate)}, passes in {100 * best.odds.probability:.1f} % of them, lower bound"
            f" {100 * best.odds.probability_lower_bound:.1f} %: the verdict with its odds, below). The nominal verdict,"
            f" {html.escape(nominal)}, passes every check with the catalog's figures:</p>")


def render_report(selection: Selection, inputs: RunInputs | None = None, odds: Odds | None = None) -> str:
    """One self-contained HTML page (images embedded as data URIs) that reads on a 1366 px screen
    and prints: every figure at its own aspect ratio, every table's rows on the page (none in a
    scrolling box; long ones grouped by drive), nothing wider than the page, engineers' units.
    ``inputs`` (:mod:`pupu3.record`) say, under the title, what produced it; ``odds``
    (``pupu3 size --samples``) add the verdict with its odds after the nominal one."""
    thresholds = selection.thresholds
    recommended = selection.recommended
    objective = f"{html.escape(selection.objective)} ({html.escape(OBJECTIVES[selection.objective][0])})"
    if recommended is None:
        verdict = ("<p class='fail'><b>No candidate passes every check.</b> Each candidate and the checks it fails"
                   " are listed below.</p>")
        comparison = ""
    else:
        c = recommended.candidate
        parts = [f"motor <b>{html.escape(c.motor.name)}</b>", f"screw <b>{html.escape(c.screw.name)}</b>",
                 (f"gearhead <b>{html.escape(c.gearhead.name)}</b>" if c.gearhead else
                  "direct drive" if c.gear.ratio == 1.0 else f"gear ratio {c.gear.ratio:g}")]
        if c.amplifier:
            parts.append(f"amplifier <b>{html.escape(c.amplifier.name)}</b>")
        tightest = _tightest(recommended)
        heading = (_odds_heading(odds, c.label) if odds is not None else
                   f"<p class='pass'><b>Recommended: {html.escape(c.label)}</b></p>" if not c.unconfirmed else
                   f"<p class='fail'><b>Recommended, unconfirmed: {html.escape(c.label)}</b></p><p class='fail'>maxon's"
                   f" modular system does not list the {html.escape(c.gearhead.name)} with the"
                   f" {html.escape(c.motor.name)} (docs/sources.md): ask maxon whether the pair mounts before relying"
                   " on it (--any-gearhead let it compete).</p>")
        verdict = (f"{heading}<p>{', '.join(parts)}; the screw"
                   f" {html.escape(recommended.holding)}. Worst margin {_margin(tightest)}"
                   f" ({html.escape(tightest.check)}).</p>"
                   + _thermal_block(selection) + _bus_block(recommended, thresholds) + _checks_table(recommended))
        comparison = ("<h2>The recommendation and its two runners-up</h2>"
                      + _side_by_side([recommended, *_runners_up(selection)]))
    finalists = []
    for label, confirmation in selection.confirmed.items():
        if recommended is not None and label != recommended.candidate.label:
            continue
        thermal = _figure_thermal(confirmation, thresholds, selection.duty.repeat)
        plane = _figure_operating_points(confirmation, thresholds)
        finalists.append(
            f"<div class='figures'><img alt='operating points of {html.escape(label)}' src='{plane}'>"
            + (f"<img alt='winding temperature over the cycles' src='{thermal}'>" if thermal else "")
            + f"<img alt='one cycle of {html.escape(label)}' src='{_figure_time(confirmation)}'></div>"
            + _controller_block(confirmation))
    style = """body{font-family:sans-serif;max-width:1280px;margin:1em auto;padding:0 1em;color:#222;font-size:14px}
h1{font-size:22px}h2{font-size:17px;margin-top:1.4em}table{border-collapse:collapse;margin:0.5em 0}
td,th{border:1px solid #ccc;padding:3px 6px;font-size:13px;vertical-align:top;text-align:left}
th{background:#f3f3f3}td.n{text-align:right;white-space:nowrap}
.fail{color:#b00}.pass{color:#060}tr.recommended{background:#e6ffe6}.note{font-size:12px;color:#555}
.figures{display:flex;flex-wrap:wrap;gap:8px;align-items:flex-start}img{max-width:100%;height:auto;flex:none}
@media print{body{max-width:none;margin:0;font-size:11px}td,th{font-size:10px}tr,img{break-inside:avoid}
h2{break-after:avoid}}"""
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width">
<title>pupu3 actuator sizing: {html.escape(selection.trajectory.name)}</title>
<style>{style}</style></head><body>
<h1>Actuator sizing: {html.escape(selection.trajectory.name)}</h1>
{html_line(inputs)}
<p>Duty: {_duty_text(selection)}. Ranked feasible first, then by the objective {objective}. Screening from the force
profile, then co-simulation of the best, with the robot's mechanics in the loop. Every limit below is the maker's
with its reserve (Settings).</p>
<p>{_noise_text(selection)}</p>
<h2>Recommendation</h2>{verdict}
{"".join(finalists)}
{_odds_section(odds)}
{comparison}
<h2>{"Why the candidates the objective prefers lost" if recommended is not None else "Why each candidate fails"}</h2>
{_reasons_table(selection)}
<h2>Trajectory and forces</h2><div class='figures'><img alt="trajectory" src="{_figure_trajectory(selection)}">
<img alt="actuator and joint forces" src="{_figure_forces(selection)}"></div>
<h2>All candidates</h2>{_candidates_table(selection)}{_left_out(selection)}
<h2>Settings</h2>{_thresholds_table(thresholds)}{_reserves_table(thresholds)}
</body></html>
"""
