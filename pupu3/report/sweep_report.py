"""``pupu3 sweep --report DIR``: per trajectory, the smallest feasible drive at each payload and
duration; the cases that fail and why; the table of every case. One page that fits a 1366 px
screen: wide tables scroll inside their box."""

from __future__ import annotations

import html
from pathlib import Path

from pupu3_model import ParameterError
from pupu3_model.quantities import quantity

from ..io import atomic_open
from ..sweep import RESULT_FIELDS, read_results, results_dir

SHOWN_FIELDS = ("trajectory", "duration", "payload", "motor", "screw", "gear.ratio", "gearhead", "amplifier", "passed",
                "screening_passed",
                "rms_torque", "peak_torque", "peak_voltage", "peak_speed", "temperature_winding_peak",
                "max_tracking_error_settled", "failed_checks", "failure", "wall_time")
"""Columns of the every-case table, in order (all of the results but the case's id)."""
assert set(SHOWN_FIELDS) == set(RESULT_FIELDS) - {"case", "gear.efficiency", "gear.inertia"}


RUNAWAY_TEMPERATURE = 1000.0
"""[degC] a winding figure beyond this is a thermal runaway (no steady state), not a temperature."""


def _name(trajectory: str) -> str:
    """A trajectory as the report names it: an example or cycle by its name, a file by its file name
    (never the absolute path of the machine that ran the sweep)."""
    return Path(trajectory).name


def _drive(row: dict) -> str:
    gear = (f" / {row['gearhead']}" if row.get("gearhead") else
            "" if row["gear.ratio"] == 1.0 else f" / gear {row['gear.ratio']:g}")
    amplifier = f" / {row['amplifier']}" if row.get("amplifier") else ""
    return f"{row['motor']} + {row['screw']}{gear}{amplifier}"


def _motor_size(motor_id: str, catalog) -> tuple[float, float]:
    try:
        motor = catalog.motor(motor_id)
    except ParameterError:  # a sweep run with a user's catalog no longer at hand: rank it last
        return float("inf"), float("inf")
    return motor.nominal_torque, motor.rotor_inertia


def _grid(rows: list[dict], catalog) -> str:
    """Durations down, payloads across: in each cell the smallest passing drive (smallest motor,
    then the screw and gear in the sweep's order) and how many of the cell's drives pass."""
    payloads = sorted({r["payload"] for r in rows})
    durations = sorted({r["duration"] for r in rows})
    head = "".join(f"<th>+{p:g} kg</th>" for p in payloads)
    body = []
    for duration in durations:
        cells = []
        for payload in payloads:
            cell = [r for r in rows if r["duration"] == duration and r["payload"] == payload]
            passing = sorted((r for r in cell if r["passed"]),
                             key=lambda r: (*_motor_size(r["motor"], catalog), r["gear.ratio"], r["amplifier"]))
            if passing:
                cells.append(f"<td class='ok'><b>{html.escape(passing[0]['motor'])}</b><br>"
                             f"{html.escape(_drive(passing[0]).split(' + ', 1)[1])}<br>"
                             f"<small>{len(passing)} of {len(cell)} pass</small></td>")
            else:
                cells.append(f"<td class='none'>none passes<br><small>0 of {len(cell)}</small></td>")
        body.append(f"<tr><th>{duration:g} s</th>{''.join(cells)}</tr>")
    return (f"<div class='scroll'><table><tr><th>duration \\ payload</th>{head}</tr>{''.join(body)}</table></div>")


def _failures(rows: list[dict]) -> str:
    failing = [r for r in rows if not r["passed"]]
    if not failing:
        return "<p>Every case passes every check.</p>"
    body = "".join(
        f"<tr><td>{html.escape(_drive(r))}</td><td class='n'>{r['duration']:g} s</td><td class='n'>+{r['payload']:g}"
        f" kg</td><td>{html.escape(r['failure'] or r['failed_checks'] or 'no check failed')}</td></tr>"
        for r in sorted(failing, key=lambda r: (r["duration"], r["payload"], _drive(r))))
    return (f"<div class='scroll tall'><table><tr><th>drive</th><th>duration</th><th>payload</th><th>why it fails"
            f" (the checks it fails, or the error that stopped it)</th></tr>{body}</table></div>")


def _cell(name: str, value) -> str:
    if value is None:
        return "&ndash;"
    if isinstance(value, bool):
        return "pass" if value else "fail"
    if name == "trajectory":
        return html.escape(_name(value))
    if name == "temperature_winding_peak" and value > RUNAWAY_TEMPERATURE:
        return "thermal runaway"
    if name == "max_tracking_error_settled":
        return f"{value * 1e3:.4g}"
    if isinstance(value, float):
        return f"{value:.4g}"
    return html.escape(str(value)) or "&ndash;"


def _header(name: str) -> str:
    unit = "mm" if name == "max_tracking_error_settled" else quantity(name).unit
    shown = name.replace("_", " ").replace("gear.ratio", "gear ratio")
    suffix = f" [{unit}]" if unit not in ("", "1") else ""
    return f"<th title='{html.escape(quantity(name).description)}'>{html.escape(shown + suffix)}</th>"


def _recorded_inputs(out_dir: str | Path) -> str:
    """What produced the sweep, from its DIR/summary.json (absent before a sweep first finishes)."""
    import json

    from ..record import from_json, html_line

    try:
        return html_line(from_json(json.loads((Path(out_dir) / "summary.json").read_text())["inputs"]))
    except (OSError, ValueError, KeyError, TypeError):  # no summary yet, or one of another version
        return ""


def render_sweep_report(out_dir: str | Path, rows: list[dict] | None = None) -> Path:
    """``DIR/sweep_report.html`` from the results in ``DIR/results`` (``rows``, when the caller
    has read them already: :func:`pupu3.sweep.read_results`)."""
    from motor_models import load_catalog

    rows = read_results(out_dir) if rows is None else rows
    if not rows:
        raise ParameterError(f"no results in {results_dir(out_dir)}: run the sweep first")
    catalog = load_catalog(None)
    sections = []
    for trajectory in sorted({r["trajectory"] for r in rows}, key=_name):
        subset = [r for r in rows if r["trajectory"] == trajectory]
        passed = sum(r["passed"] for r in subset)
        sections.append(f"<h2>{html.escape(_name(trajectory))}</h2><p>{passed} of {len(subset)} cases pass every"
                        " check. Smallest feasible drive at each duration and payload (the smallest motor by nominal"
                        f" torque, then the screw):</p>{_grid(subset, catalog)}<h3>Cases that fail</h3>"
                        f"{_failures(subset)}")
    ordered = sorted(rows, key=lambda r: (_name(r["trajectory"]), r["duration"], r["payload"], r["motor"], r["screw"],
                                          r["gear.ratio"]))
    body = "".join("<tr>" + "".join(f"<td>{_cell(f, r[f])}</td>" for f in SHOWN_FIELDS) + "</tr>" for r in ordered)
    style = """body{font-family:sans-serif;max-width:1280px;margin:1em auto;padding:0 1em;color:#222;font-size:14px}
.scroll{max-width:100%;overflow:auto;margin:0.5em 0}.tall{max-height:24em}table{border-collapse:collapse}
td,th{border:1px solid #ccc;padding:3px 6px;font-size:12px;vertical-align:top;text-align:left}
th{background:#f3f3f3;position:sticky;top:0}td.n{text-align:right;white-space:nowrap}td.ok{background:#e6ffe6}
td.none{background:#ffe9e9;color:#900}.note{font-size:12px;color:#555}"""
    page = f"""<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width"><title>pupu3 sweep</title><style>{style}</style></head><body>
<h1>Sizing sweep: {len(rows)} cases</h1>{_recorded_inputs(out_dir)}{''.join(sections)}
<h2>Every case</h2><div class='scroll tall'><table><tr>{''.join(_header(f) for f in SHOWN_FIELDS)}</tr>{body}
</table></div><p class='note'>&ndash;: not computed (the case stopped, or the motor has no thermal figures, or the
motion ends before the settling time). Hover a header for its meaning (docs/glossary.md).</p>
</body></html>
"""
    path = Path(out_dir) / "sweep_report.html"
    with atomic_open(path) as handle:
        handle.write(page)
    return path
