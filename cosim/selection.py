"""Selecting a drive: screen every candidate quickly, confirm the best by co-simulation, report.

Ranking (documented, and what "best" means here): smaller motor first, i.e. lower nominal torque,
then lower rotor inertia; then the smaller screw (diameter, then lead), then the lower gear
ratio. Every candidate is screened from the inverse dynamics' force profile; the screened-in
ones are co-simulated in rank order (at least ``confirm`` of them, and on until one passes every
check); the recommendation is the first in rank order whose co-simulation passes every check.
Each candidate ranked before it is listed with the checks it failed.
"""

from __future__ import annotations

import base64
import csv
import html
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from motor_models.control_design import DesignError
from pupu3_model import FORCE_FAMILIES, LEGS, RobotParameters, Trajectory, inverse_dynamics

from .master import CosimConfig, CosimResult, on_grid, run_cosimulation
from .sizing import Candidate, Sizing, Thresholds, screen, size_from_cosimulation


@dataclass
class Selection:
    """The outcome: every candidate's screening (ranked), the co-simulated finalists, the pick."""

    screened: list[Sizing]
    confirmed: dict[str, tuple[Sizing, CosimResult]] = field(default_factory=dict)
    recommended: Sizing | None = None
    thresholds: Thresholds = field(default_factory=Thresholds)
    trajectory: Trajectory | None = None
    forces: object = None
    undesignable: dict[str, str] = field(default_factory=dict)  # label -> why no PID could be designed

    def reasons(self) -> dict[str, str]:
        """Why each candidate ranked before the recommendation lost (all of them if none)."""
        out = {}
        for sizing in self.screened:
            if self.recommended is not None and sizing.candidate.label == self.recommended.candidate.label:
                break
            label = sizing.candidate.label
            confirmed = self.confirmed.get(label)
            if not sizing.passed:
                out[label] = "screening: " + ", ".join(_failure(c) for c in sizing.failed)
            elif label in self.undesignable:
                out[label] = "no position loop: " + self.undesignable[label]
            elif confirmed is not None:
                out[label] = "co-simulation: " + ", ".join(_failure(c) for c in confirmed[0].failed)
            else:
                out[label] = "not co-simulated"
        return out


def _runaway(check) -> bool:
    """A winding whose resistance rises faster with its heat than the cooling takes it away has no
    steady state; the fixed point then runs off to meaningless temperatures."""
    return check.name.startswith("winding temperature") and check.value > 5.0 * check.limit


def _shown(check) -> str:
    return "thermal runaway" if _runaway(check) else f"{check.value:.4g}"


def _failure(check) -> str:
    if _runaway(check):
        return f"{check.name}: thermal runaway (no steady state below the {check.limit:.4g} {check.unit} limit)"
    return f"{check.name} {check.value:.4g} > {check.limit:.4g} {check.unit}"


def select(params: RobotParameters, trajectory: Trajectory, candidates: list[Candidate],
           thresholds: Thresholds | None = None, dt: float = 1e-3, confirm: int = 3, backend: str = "fmu",
           fmu_dir: str | Path | None = None, progress: bool | None = None) -> Selection:
    """Screen ``candidates``, confirm the best by co-simulation, recommend one (or none)."""
    thresholds = thresholds or Thresholds()
    motion = on_grid(trajectory, dt)
    forces = inverse_dynamics(params, motion)
    ranked = sorted(candidates, key=Candidate.rank_key)
    screened = [screen(candidate, params, forces, thresholds) for candidate in ranked]
    selection = Selection(screened=screened, thresholds=thresholds, trajectory=motion, forces=forces)
    tried = 0
    for sizing in screened:
        if not sizing.passed:
            continue
        if tried >= confirm and selection.recommended is not None:
            break
        candidate = sizing.candidate
        config = CosimConfig(motor=candidate.motor, screw=candidate.screw, gear=candidate.gear, dt=dt)
        try:
            result = run_cosimulation(params, motion, config, backend=backend, fmu_dir=fmu_dir, progress=progress)
        except DesignError as error:  # no position loop for this drive: it cannot do the job
            selection.undesignable[candidate.label] = str(error)
            continue
        confirmed = size_from_cosimulation(candidate, params, result.columns, thresholds)
        selection.confirmed[candidate.label] = (confirmed, result)
        tried += 1
        if confirmed.passed and selection.recommended is None:
            selection.recommended = confirmed
    return selection


# ---------------------------------------------------------------------- files
def candidates_table(selection: Selection) -> tuple[list[str], list[list]]:
    """Header and rows of candidates.csv: one row per candidate, every check's margin."""
    names = [c.name for c in selection.screened[0].checks]
    cosim_names = ["tracking error after settling"]
    header = ["rank", "candidate", "motor", "screw", "gear_ratio", "screening_passed", "cosim_passed", "recommended"]
    header += [f"margin: {n}" for n in names] + [f"cosim margin: {n}" for n in names + cosim_names]
    rows = []
    for rank, sizing in enumerate(selection.screened, start=1):
        label = sizing.candidate.label
        confirmed = selection.confirmed.get(label)
        cosim_margins = {c.name: c.margin for c in confirmed[0].checks} if confirmed else {}
        rows.append([rank, label, sizing.candidate.motor.name, sizing.candidate.screw.name, sizing.candidate.gear.ratio,
                     sizing.passed, "" if confirmed is None else confirmed[0].passed,
                     selection.recommended is not None and selection.recommended.candidate.label == label]
                    + [_margin({c.name: c.margin for c in sizing.checks}.get(n)) for n in names]
                    + [_margin(cosim_margins.get(n)) for n in names + cosim_names])
    return header, rows


def _margin(value):
    return "" if value is None else round(float(value), 6)


def summary_dict(selection: Selection) -> dict:
    recommended = selection.recommended
    return {
        "trajectory": selection.trajectory.name,
        "ranking": "smaller motor first: lower nominal torque, then lower rotor inertia; then screw diameter, "
                   "lead, gear ratio",
        "thresholds": selection.thresholds.__dict__,
        "recommended": None if recommended is None else recommended.to_dict(),
        "runners_up_lost": selection.reasons(),
        "screening": [s.to_dict() for s in selection.screened],
        "co_simulation": {label: {"sizing": s.to_dict(), "summary": r.summary}
                          for label, (s, r) in selection.confirmed.items()},
    }


def write_selection(selection: Selection, out_dir: str | Path) -> None:
    """DIR/report.html, DIR/summary.json, DIR/candidates.csv (each written atomically)."""
    from .io import atomic_open, write_json

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    report = render_report(selection)
    write_json(out_dir / "summary.json", summary_dict(selection))
    header, rows = candidates_table(selection)
    with atomic_open(out_dir / "candidates.csv") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(rows)
    with atomic_open(out_dir / "report.html") as handle:
        handle.write(report)


# ---------------------------------------------------------------------- the report
def _png(figure) -> str:
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100)
    plt.close(figure)
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode()


def _figure_trajectory(selection):
    import matplotlib.pyplot as plt

    motion = selection.trajectory
    figure, axes = plt.subplots(figsize=(7, 3), layout="constrained")
    for j, axis in enumerate("xyz"):
        axes.plot(motion.time, motion.position[:, j] * 1e3, label=axis)
    axes.set(xlabel="time t [s]", ylabel="position of G [mm] (z down)", title=f"Trajectory: {motion.name}")
    axes.grid(True, alpha=0.4)
    axes.legend()
    return _png(figure)


def _figure_forces(selection):
    import matplotlib.pyplot as plt

    from .plots import FAMILY_TITLES, plot_legs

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
    return _png(figure)


def _figure_operating_points(sizing: Sizing, result: CosimResult, thresholds: Thresholds):
    """Speed-torque plane: operating points over the continuous and intermittent areas."""
    import matplotlib.pyplot as plt

    motor = sizing.candidate.motor
    speed_limit = motor.max_speed if motor.max_speed is not None else motor.no_load_speed
    peak = min(thresholds.peak_torque * motor.nominal_torque, motor.stall_torque)
    figure, axes = plt.subplots(figsize=(6.5, 4), layout="constrained")
    axes.fill_between([0, speed_limit], 0, motor.nominal_torque, color="tab:green", alpha=0.15,
                      label="continuous area (nominal torque)")
    axes.fill_between([0, speed_limit], motor.nominal_torque, peak, color="tab:orange", alpha=0.12,
                      label="intermittent area")
    w = np.linspace(0, motor.no_load_speed, 50)
    axes.plot(w, motor.torque_constant * (motor.supply_voltage - motor.torque_constant * w) / motor.resistance,
              color="red", linewidth=0.8, label="supply limit (25 degC)")
    for leg in LEGS:
        axes.plot(np.abs(result.columns[f"speed_{leg}"]), np.abs(result.columns[f"torque_{leg}"]), ".", markersize=2,
                  label=f"leg {leg}")
    axes.set(xlim=(0, speed_limit * 1.05), ylim=(0, peak * 1.15), xlabel="|motor speed| [rad/s]",
             ylabel="|motor torque| [N m]", title=f"Operating points: {sizing.candidate.label}")
    axes.grid(True, alpha=0.4)
    axes.legend(fontsize=7, loc="upper right")
    return _png(figure)


def _figure_time(result: CosimResult):
    import matplotlib.pyplot as plt

    from .plots import plot_legs

    columns = result.columns
    panels = (("current", "current [A]", 1.0), ("u", "voltage u [V]", 1.0),
              ("temperature_winding", "winding [degC]", 1.0), ("error", "tracking error [mm]", 1e3))
    figure, axes = plt.subplots(len(panels), 1, figsize=(7, 8), layout="constrained", sharex=True)
    for axis, (family, label, scale) in zip(axes, panels, strict=True):
        plot_legs(axis, columns["t"], [scale * columns[f"{family}_{leg}"] for leg in LEGS])
        axis.set_ylabel(label)
        axis.grid(True, alpha=0.4)
    axes[1].axhline(result.summary["supply_voltage"], color="red", linewidth=0.8, linestyle="--")
    axes[1].axhline(-result.summary["supply_voltage"], color="red", linewidth=0.8, linestyle="--")
    axes[0].legend(ncol=3)
    axes[-1].set_xlabel("time t [s]")
    axes[0].set_title(f"{result.summary['motor']} + {result.summary['screw']}: current, voltage, temperature, error",
                      fontsize=10)
    return _png(figure)


def _checks_table(sizing: Sizing) -> str:
    rows = "".join(
        f"<tr class='{'pass' if c.passed else 'fail'}'><td>{html.escape(c.name)}</td><td>{_shown(c)}</td>"
        f"<td>{c.limit:.4g}</td><td>{html.escape(c.unit)}</td><td>{100 * c.margin:.1f} %</td>"
        f"<td>{'pass' if c.passed else 'FAIL'}</td></tr>" for c in sizing.checks)
    return ("<table><tr><th>check</th><th>worst leg</th><th>limit</th><th>unit</th><th>margin</th><th></th></tr>"
            f"{rows}</table>")


def render_report(selection: Selection) -> str:
    """One self-contained HTML page (images embedded as data URIs)."""
    thresholds = selection.thresholds
    recommended = selection.recommended
    header, rows = candidates_table(selection)
    table_rows = "".join(
        "<tr class='{}'>".format("recommended" if row[7] else ("fail" if not row[5] or row[6] is False else ""))
        + "".join(f"<td>{html.escape(str(v))}</td>" for v in row) + "</tr>" for row in rows)
    candidates_html = ("<table class='wide'><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>"
                       + table_rows + "</table>")
    if recommended is None:
        verdict = "<p class='fail'><b>No candidate passes every check.</b> See the reasons below.</p>"
    else:
        verdict = (f"<p class='pass'><b>Recommended: {html.escape(recommended.candidate.label)}</b> "
                   f"({html.escape(recommended.holding)}).</p>" + _checks_table(recommended))
    reasons = "".join(f"<li><b>{html.escape(k)}</b>: {html.escape(v)}</li>" for k, v in selection.reasons().items())
    finalists = []
    for label, (sizing, result) in selection.confirmed.items():
        finalists.append(
            f"<section class='finalist'><h3>{html.escape(label)}: "
            f"{'passes every check' if sizing.passed else 'fails'}</h3>{_checks_table(sizing)}"
            f"<img alt='operating points {html.escape(label)}' "
            f"src='{_figure_operating_points(sizing, result, thresholds)}'>"
            f"<img alt='time series {html.escape(label)}' src='{_figure_time(result)}'></section>")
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
<h2>Why the candidates ranked before it lost</h2><ul>{reasons or '<li>none: it is the first in the ranking</li>'}</ul>
<p>Ranking: smaller motor first (lower nominal torque, then lower rotor inertia), then the smaller screw and
the lower gear ratio. Screening from the force profile (limits widened by
{100 * thresholds.screening_tolerance:g} %), confirmation by co-simulation through the FMUs.</p>
<h2>Trajectory</h2><img alt="trajectory" src="{_figure_trajectory(selection)}">
<h2>Actuator and joint forces</h2><img alt="forces" src="{_figure_forces(selection)}">
<h2>Finalists (co-simulated)</h2>{''.join(finalists) or '<p>none passed the screening</p>'}
<h2>All candidates</h2>{candidates_html}
<h2>Thresholds</h2><pre>{html.escape(str(thresholds))}</pre>
</body></html>
"""
