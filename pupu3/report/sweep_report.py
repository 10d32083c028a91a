"""``pupu3 sweep --report DIR``: the feasible regions of a sweep and the table of every case."""

from __future__ import annotations

import html
import math
from pathlib import Path

from pupu3_model import ParameterError

from ..io import atomic_open
from ..sweep import RESULT_FIELDS, read_results, results_dir
from .plots import png_data_uri


def render_sweep_report(out_dir: str | Path) -> Path:
    """``DIR/sweep_report.html``: feasible regions (smallest passing motor against payload and
    duration, per trajectory), and the table of every case."""
    import matplotlib.pyplot as plt
    import numpy as np

    from motor_models import load_motor

    rows = read_results(out_dir)
    if not rows:
        raise ParameterError(f"no results in {results_dir(out_dir)}: run the sweep first")
    sections = []
    for trajectory in sorted({r["trajectory"] for r in rows}):
        subset = [r for r in rows if r["trajectory"] == trajectory]
        payloads = sorted({r["payload"] for r in subset})
        durations = sorted({r["duration"] for r in subset})
        motors = sorted({r["motor"] for r in subset}, key=lambda m: (load_motor(m).nominal_torque,
                                                                       load_motor(m).rotor_inertia))
        smallest = np.full((len(durations), len(payloads)), np.nan)
        for i, duration in enumerate(durations):
            for j, payload in enumerate(payloads):
                passing = [motors.index(r["motor"]) for r in subset
                           if r["duration"] == duration and r["payload"] == payload and r["passed"]]
                if passing:
                    smallest[i, j] = min(passing)
        figure, axes = plt.subplots(figsize=(7, 0.6 * len(durations) + 2.5), layout="constrained")
        image = axes.imshow(smallest, origin="lower", aspect="auto", cmap="viridis", vmin=0,
                            vmax=max(len(motors) - 1, 1))
        axes.set_xticks(range(len(payloads)), [f"{p:g}" for p in payloads])
        axes.set_yticks(range(len(durations)), [f"{d:g}" for d in durations])
        axes.set(xlabel="payload added to the platform [kg]", ylabel="trajectory duration [s]",
                 title=f"Smallest motor that passes every check: {Path(trajectory).name} (blank: none)")
        for i in range(len(durations)):
            for j in range(len(payloads)):
                label = motors[int(smallest[i, j])] if not math.isnan(smallest[i, j]) else "none"
                axes.text(j, i, label, ha="center", va="center", fontsize=7, color="white")
        bar = figure.colorbar(image, ax=axes, ticks=range(len(motors)))
        bar.ax.set_yticklabels(motors, fontsize=7)
        sections.append(f"<h2>{html.escape(Path(trajectory).name)}</h2><img alt='feasible region "
                        f"{html.escape(Path(trajectory).name)}' src='{png_data_uri(figure)}'>")
    header = [f for f in RESULT_FIELDS if f != "case"]
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_cell(r[f]))}</td>" for f in header) + "</tr>"
                   for r in sorted(rows, key=lambda r: (r["trajectory"], r["duration"], r["payload"], r["motor"],
                                                        r["screw"], r["gear.ratio"])))
    page = f"""<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>pupu3 sweep</title>
<style>body{{font-family:sans-serif;max-width:1200px;margin:2em auto}}td,th{{border:1px solid #ccc;padding:2px 5px;
font-size:11px}}table{{border-collapse:collapse}}img{{max-width:100%}}</style></head><body>
<h1>Sizing sweep: {len(rows)} cases</h1>{''.join(sections)}
<h2>Every case</h2><table><tr>{''.join(f'<th>{html.escape(h)}</th>' for h in header)}</tr>{body}</table>
</body></html>
"""
    path = Path(out_dir) / "sweep_report.html"
    with atomic_open(path) as handle:
        handle.write(page)
    return path


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return "" if value is None else str(value)

