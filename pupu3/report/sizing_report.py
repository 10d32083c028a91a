"""The files of ``pupu3 size``: ``report.html`` (one self-contained page), ``summary.json`` and
``candidates.csv`` (one row per candidate and check, both stages)."""

from __future__ import annotations

import csv
import html
from pathlib import Path

import numpy as np

from pupu3_model import FORCE_FAMILIES, LEGS

from ..io import atomic_open, check_names, write_json
from ..sizing import OBJECTIVES, Check, Selection, Sizing, Thresholds
from ..sizing.selection import Confirmation, runaway
from .plots import FAMILY_TITLES, plot_legs, png_data_uri

CANDIDATE_COLUMNS = ("rank", "candidate", "motor", "screw", "gear.ratio", "source", "check", "quantity", "value",
                     "limit", "unit", "margin", "passed", "recommended")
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
                             round(c.margin, 6), c.passed, label == recommended])
    return rows


def write_selection(selection: Selection, out_dir: str | Path) -> None:
    """DIR/report.html, DIR/summary.json, DIR/candidates.csv (each written atomically)."""
    out_dir = Path(out_dir)
    report = render_report(selection)
    write_json(out_dir / "summary.json", selection)
    check_names(CANDIDATE_COLUMNS, "candidates.csv")
    with atomic_open(out_dir / "candidates.csv") as handle:
        writer = csv.writer(handle)
        writer.writerow(CANDIDATE_COLUMNS)
        writer.writerows(candidate_rows(selection))
    with atomic_open(out_dir / "report.html") as handle:
        handle.write(report)


# ---------------------------------------------------------------------- figures
def _figure_trajectory(selection: Selection) -> str:
    import matplotlib.pyplot as plt

    motion = selection.trajectory
    figure, axes = plt.subplots(figsize=(7, 3), layout="constrained")
    for j, axis in enumerate("xyz"):
        axes.plot(motion.time, motion.position[:, j] * 1e3, label=axis)
    axes.set(xlabel="time t [s]", ylabel="position of G [mm] (z down)", title=f"Trajectory: {motion.name}")
    axes.grid(True, alpha=0.4)
    axes.legend()
    return png_data_uri(figure)


def _figure_forces(selection: Selection) -> str:
    import matplotlib.pyplot as plt

    forces = selection.forces
    figure, axes = plt.subplots(len(FORCE_FAMILIES), 1, figsize=(7, 2.2 * len(FORCE_FAMILIES)), layout="constrained",
                                sharex=True)
    for axis, family in zip(axes, FORCE_FAMILIES, strict=True):
        plot_legs(axis, forces.trajectory.time, getattr(forces, family).T)
        axis.set_title(FAMILY_TITLES[family], fontsize=9)
        axis.set_ylabel(f"{family} [N]")
        axis.grid(True, alpha=0.4)
    axes[0].legend(ncol=3)
    axes[-1].set_xlabel("time t [s]")
    return png_data_uri(figure)


def _figure_operating_points(confirmation: Confirmation, thresholds: Thresholds) -> str:
    """Speed-torque plane: operating points over the continuous and intermittent areas."""
    import matplotlib.pyplot as plt

    sizing, columns = confirmation.sizing, confirmation.result.columns
    motor = sizing.candidate.motor
    speed_limit = motor.max_speed if motor.max_speed is not None else motor.no_load_speed
    peak = min(thresholds.limit_peak_torque * motor.nominal_torque, motor.stall_torque)
    figure, axes = plt.subplots(figsize=(6.5, 4), layout="constrained")
    axes.fill_between([0, speed_limit], 0, motor.nominal_torque, color="tab:green", alpha=0.15,
                      label="continuous area (nominal torque)")
    axes.fill_between([0, speed_limit], motor.nominal_torque, peak, color="tab:orange", alpha=0.12,
                      label="intermittent area")
    w = np.linspace(0, motor.no_load_speed, 50)
    axes.plot(w, motor.torque_constant * (motor.supply_voltage - motor.torque_constant * w) / motor.resistance,
              color="red", linewidth=0.8, label="supply limit (25 degC)")
    for leg in LEGS:
        axes.plot(np.abs(columns[f"speed_{leg}"]), np.abs(columns[f"torque_{leg}"]), ".", markersize=2,
                  label=f"leg {leg}")
    axes.set(xlim=(0, speed_limit * 1.05), ylim=(0, peak * 1.15), xlabel="|motor speed| [rad/s]",
             ylabel="|motor torque| [N m]", title=f"Operating points: {sizing.candidate.label}")
    axes.grid(True, alpha=0.4)
    axes.legend(fontsize=7, loc="upper right")
    return png_data_uri(figure)


def _figure_time(confirmation: Confirmation) -> str:
    import matplotlib.pyplot as plt

    result = confirmation.result
    columns, supply = result.columns, result.config.motor.supply_voltage
    panels = (("current", "current [A]", 1.0), ("u", "voltage u [V]", 1.0),
              ("temperature_winding", "winding [degC]", 1.0), ("error", "tracking error [mm]", 1e3))
    figure, axes = plt.subplots(len(panels), 1, figsize=(7, 8), layout="constrained", sharex=True)
    for axis, (family, label, scale) in zip(axes, panels, strict=True):
        plot_legs(axis, columns["t"], [scale * columns[f"{family}_{leg}"] for leg in LEGS])
        axis.set_ylabel(label)
        axis.grid(True, alpha=0.4)
    for sign in (1, -1):
        axes[1].axhline(sign * supply, color="red", linewidth=0.8, linestyle="--")
    axes[0].legend(ncol=3)
    axes[-1].set_xlabel("time t [s]")
    axes[0].set_title(f"{result.summary.motor} + {result.summary.screw}: current, voltage, temperature, error",
                      fontsize=10)
    return png_data_uri(figure)


# ---------------------------------------------------------------------- the page
def _shown(check: Check) -> str:
    return "thermal runaway" if runaway(check) else f"{check.value:.4g}"


def _checks_table(sizing: Sizing) -> str:
    rows = "".join(
        f"<tr class='{'pass' if c.passed else 'fail'}'><td>{html.escape(c.check)}</td><td>{_shown(c)}</td>"
        f"<td>{'&ge;' if c.bound == 'at least' else '&le;'} {c.limit:.4g}</td><td>{html.escape(c.unit)}</td>"
        f"<td>{100 * c.margin:.1f} %</td>"
        f"<td>{'pass' if c.passed else 'FAIL'}</td></tr>" for c in sizing.checks)
    return ("<table><tr><th>check</th><th>worst leg</th><th>limit</th><th>unit</th><th>margin</th><th></th></tr>"
            f"{rows}</table>")


def _candidates_table(selection: Selection) -> str:
    names = [c.check for c in selection.screened[0].checks]
    header = ["rank", "candidate", "screening", "co-simulation"] + [f"margin: {n}" for n in names]
    recommended = selection.recommended.candidate.label if selection.recommended else None
    body = []
    for rank, sizing in enumerate(selection.screened, start=1):
        label = sizing.candidate.label
        confirmed = selection.confirmed.get(label)
        final = confirmed.sizing if confirmed else sizing
        margins = {c.check: c.margin for c in final.checks}
        cosim = "" if confirmed is None else ("pass" if confirmed.sizing.passed else "fail")
        css = "recommended" if label == recommended else ("fail" if not final.passed else "")
        cells = [str(rank), label, "pass" if sizing.passed else "fail", cosim]
        cells += [f"{100 * margins[n]:.1f} %" if n in margins else "" for n in names]
        body.append(f"<tr class='{css}'>" + "".join(f"<td>{html.escape(v)}</td>" for v in cells) + "</tr>")
    return ("<table class='wide'><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>"
            + "".join(body) + "</table>")


def render_report(selection: Selection) -> str:
    """One self-contained HTML page (images embedded as data URIs)."""
    thresholds = selection.thresholds
    recommended = selection.recommended
    if recommended is None:
        verdict = "<p class='fail'><b>No candidate passes every check.</b> See the reasons below.</p>"
    else:
        verdict = (f"<p class='pass'><b>Recommended: {html.escape(recommended.candidate.label)}</b> "
                   f"({html.escape(recommended.holding)}).</p>" + _checks_table(recommended))
    reasons = "".join(f"<li><b>{html.escape(k)}</b>: {html.escape(v)}</li>" for k, v in selection.reasons().items())
    finalists = []
    for label, confirmation in selection.confirmed.items():
        sizing = confirmation.sizing
        finalists.append(
            f"<section class='finalist'><h3>{html.escape(label)}: "
            f"{'passes every check' if sizing.passed else 'fails'}</h3>{_checks_table(sizing)}"
            f"<img alt='operating points {html.escape(label)}' "
            f"src='{_figure_operating_points(confirmation, thresholds)}'>"
            f"<img alt='time series {html.escape(label)}' src='{_figure_time(confirmation)}'></section>")
    limits = "".join(f"<tr><td><code>{html.escape(name)}</code></td>"
                     f"<td>{'continuous' if value is None else f'{value:g}'}</td></tr>"
                     for name, value in vars(thresholds).items())
    style = """body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;padding:3px 6px;font-size:13px}
table.wide td,table.wide th{font-size:11px}.fail{color:#a00}.pass{color:#060}tr.recommended{background:#e6ffe6}
img{max-width:100%;display:block;margin:0.5em 0}"""
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>pupu3 actuator sizing: {html.escape(selection.trajectory.name)}</title>
<style>{style}</style></head><body>
<h1>Actuator sizing: {html.escape(selection.trajectory.name)}</h1>
<h2>Recommendation</h2>{verdict}
<h2>{"Why the candidates ranked before it lost" if recommended is not None else "Why each candidate fails"}</h2>
<ul>{reasons or '<li>none: it is the first in the ranking</li>'}</ul>
<p>Objective <b>{html.escape(selection.objective)}</b>: feasible first, then
{html.escape(OBJECTIVES[selection.objective][0])}. Screening from the force profile (limits widened by
{100 * thresholds.screening_tolerance:g} %), confirmation by co-simulation through the FMUs.</p>
<h2>Trajectory</h2><img alt="trajectory" src="{_figure_trajectory(selection)}">
<h2>Actuator and joint forces</h2><img alt="forces" src="{_figure_forces(selection)}">
<h2>Finalists (co-simulated)</h2>{''.join(finalists) or '<p>none passed the screening</p>'}
<h2>All candidates</h2>{_candidates_table(selection)}
<h2>Thresholds</h2><table>{limits}</table>
</body></html>
"""
