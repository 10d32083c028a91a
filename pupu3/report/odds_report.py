"""The files of ``pupu3 size --samples``: the per-sample tables (``samples.parquet`` and
``samples.csv``), the worst cases' rerun files (``worst/``) and the report's section on the odds.

The tables have one row per finalist and sample: ``candidate``, ``sample``, each toleranced
figure's deviation (``deviation_<figure>``), each check's margin (``margin_<check key>``,
:func:`pupu3.sizing.montecarlo.check_key`), ``passed`` (every check) and ``failure`` (why the
case could not be co-simulated; empty: it ran). A case that did not run has empty margins
(null in Parquet) and fails; a check a finalist does not have is empty in its rows.
"""

from __future__ import annotations

import csv
import html
from pathlib import Path

import numpy as np

from ..io import atomic_open, atomic_path, check_names
from ..sizing.montecarlo import FinalistOdds, Odds, with_reruns
from .plots import png_data_uri
from .units import shown

TABLE_FILES = ("samples.parquet", "samples.csv")
WORST_DIR = "worst"
"""The folder (in DIR) of the files that rerun the worst sampled cases with ``pupu3 cosim``."""


def sample_columns(odds: Odds) -> list[str]:
    """The per-sample tables' columns, in order."""
    keys = list(dict.fromkeys(key for f in odds.finalists for key in f.check_keys()))
    return ["candidate", "sample", *(f"deviation_{figure}" for figure in odds.figures),
            *(f"margin_{key}" for key in keys), "passed", "failure", "warning_kinds"]


def sample_rows(odds: Odds) -> list[dict]:
    """The tables' rows: finalist by finalist in rank order, sample by sample."""
    columns = sample_columns(odds)
    rows = []
    for finalist in odds.finalists:
        keys = finalist.check_keys()
        for k in range(odds.samples):
            row = dict.fromkeys(columns)
            row.update(candidate=finalist.candidate, sample=k, passed=bool(finalist.passed[k]),
                       failure=finalist.failures[k], warning_kinds=finalist.warnings[k])
            for figure, value in zip(odds.figures, odds.deviations[k], strict=True):
                row[f"deviation_{figure}"] = float(value)
            for key, margin in zip(keys, finalist.margins[k], strict=True):
                row[f"margin_{key}"] = None if np.isnan(margin) else float(margin)
            rows.append(row)
    return rows


def write_odds(odds: Odds, out_dir: str | Path) -> Odds:
    """``DIR/samples.parquet``, ``DIR/samples.csv`` (the same rows, from the same table) and
    ``DIR/worst/`` (each file to a temporary name, then renamed: inside
    :func:`pupu3.io.all_or_nothing`, as ``pupu3 size`` writes, at the end of that block with the
    command's other files, or none of them); returns ``odds``
    with the reruns of its worst cases (their files and commands)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out_dir = Path(out_dir)
    odds, files = with_reruns(odds, str(out_dir / WORST_DIR))
    columns = sample_columns(odds)
    check_names(columns, "samples.csv")
    types = {"candidate": pa.string(), "sample": pa.int64(), "passed": pa.bool_(), "failure": pa.string(),
             "warning_kinds": pa.string()}
    schema = pa.schema([(name, types.get(name, pa.float64())) for name in columns])
    rows = sample_rows(odds)
    table = pa.table({name: [row[name] for row in rows] for name in columns}, schema=schema)
    parquet, text = (out_dir / name for name in TABLE_FILES)
    # each to a temporary name, renamed when done; under the command's all_or_nothing, with the rest
    # of its files at its end (a failure after these, rendering the report, leaves none of them)
    with atomic_path(parquet) as temporary:
        pq.write_table(table, temporary)
    with atomic_open(text) as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(columns)
        # the Parquet's own values, so that the two files hold the same numbers; None is empty
        writer.writerows([("" if row[name] is None else row[name]) for name in columns] for row in table.to_pylist())
    for name, content in files.items():
        with atomic_open(out_dir / WORST_DIR / name) as handle:
            handle.write(content)
    return odds


# ---------------------------------------------------------------------- the report's section
def _percent(value: float | None) -> str:
    return "&ndash;" if value is None else f"{100 * value:.1f} %"


HISTOGRAMS = 8
"""The most checks whose margins a finalist's histograms show: its tightest (least 5th-percentile
margin) that vary over the samples."""


def _figure_margins(odds: Odds, finalist: FinalistOdds) -> str | None:
    """A histogram of the margin over the samples that ran of each of the finalist's tightest
    graded checks (:data:`HISTOGRAMS`), the limit (margin 0) and the nominal margin marked; a limit
    far off the samples' range is named in the panel rather than squeezing the samples into a
    spike."""
    import matplotlib.pyplot as plt

    ran = np.array([not failure for failure in finalist.failures])
    candidates = [j for j, c in enumerate(finalist.checks) if c.graded and c.margin_p5 is not None]
    varying = [j for j in candidates if np.ptp(finalist.margins[ran, j]) > 0 or finalist.checks[j].margin_p5 < 0]
    columns = sorted(varying or candidates, key=lambda j: finalist.checks[j].margin_p5)[:HISTOGRAMS]
    if not columns:
        return None
    ncols = min(4, len(columns))
    nrows = -(-len(columns) // ncols)
    figure, axes = plt.subplots(nrows, ncols, figsize=(3.05 * ncols, 2.2 * nrows + 0.7), layout="constrained",
                                squeeze=False)
    for axis in axes.flat[len(columns):]:
        axis.set_visible(False)
    for axis, j in zip(axes.flat, columns, strict=False):
        check = finalist.checks[j]
        margins = 100.0 * finalist.margins[ran, j]
        nominal = 100.0 * check.margin_nominal
        low, high = min(margins.min(), nominal), max(margins.max(), nominal)
        width = high - low or max(1.0, abs(high)) * 0.02
        bins = np.linspace(low - 0.02 * width, high + 0.02 * width, min(30, max(5, int(np.sqrt(margins.size)))) + 1)
        axis.hist(margins, bins=bins, color="tab:blue", alpha=0.75, label="samples")
        axis.axvline(nominal, color="black", linewidth=1.0, linestyle="--", label="nominal")
        if low - 3.0 * width <= 0.0 <= high + 3.0 * width:  # the limit is near: on the axis
            axis.axvline(0.0, color="red", linewidth=1.2, label="limit (margin 0)")
            low, high = min(low, 0.0), max(high, 0.0)
        else:
            axis.text(0.02 if low > 0 else 0.98, 0.92, f"limit {abs(low):.3g} points {'left' if low > 0 else 'right'}",
                      transform=axis.transAxes, fontsize=7, color="red", ha="left" if low > 0 else "right")
        pad = 0.06 * (high - low or width)
        axis.set_xlim(low - pad, high + pad)
        axis.set_title(f"{check.check[:36]}\nP(pass) {100 * check.odds.probability:.1f} %,"
                       f" 5th pct {100 * check.margin_p5:.2f} %", fontsize=7.5)
        axis.set_xlabel("margin [%]", fontsize=8)
        axis.tick_params(labelsize=7)
    for row in axes:
        row[0].set_ylabel("samples", fontsize=8)
    handles = {}
    for axis in axes.flat:
        for handle, label in zip(*axis.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    figure.legend(handles.values(), handles.keys(), loc="outside lower center", ncol=3, fontsize=8)
    figure.suptitle(f"Margins of the tightest checks over {finalist.samples_run} samples: {finalist.candidate}",
                    fontsize=9)
    return png_data_uri(figure)


def _figure_sensitivity(odds: Odds, finalist: FinalistOdds) -> str | None:
    """A tornado chart: each toleranced figure's rank correlation with the margin of the three
    graded checks of least 5th-percentile margin (negative: a larger figure costs margin)."""
    import matplotlib.pyplot as plt

    tight = sorted((c for c in finalist.checks if c.graded and c.margin_p5 is not None),
                   key=lambda c: c.margin_p5)[:3]
    spread = [e.figure for e in odds.tolerances.entries if e.spread > 0]
    if not tight or not spread:
        return None
    figures = list(spread)
    # the figure that moves the tightest check most on top
    figures.sort(key=lambda name: -max(abs(_rho(c, name)) for c in tight))
    figure, axes = plt.subplots(figsize=(6.1, 0.12 * len(figures) * len(tight) + 1.8), layout="constrained")
    height = 0.8 / len(tight)
    y = np.arange(len(figures))[::-1]
    for i, check in enumerate(tight):
        axes.barh(y + (len(tight) / 2 - i - 0.5) * height, [_rho(check, name) for name in figures], height,
                  label=f"{check.check[:40]} (5th pct {100 * check.margin_p5:.1f} %)")
    axes.set_yticks(y, figures, fontsize=8)
    axes.axvline(0.0, color="black", linewidth=0.8)
    axes.set(xlim=(-1.05, 1.05), xlabel="rank correlation with the margin (Spearman)")
    axes.set_title(f"What costs margin: {finalist.candidate}", fontsize=9)
    axes.grid(True, axis="x", alpha=0.4)
    figure.legend(loc="outside lower center", ncol=1, fontsize=7)
    return png_data_uri(figure)


def _rho(check, figure: str) -> float:
    return next(c.rank_correlation for c in check.sensitivity if c.figure == figure)


def _tolerances_table(odds: Odds) -> str:
    from motor_models.tolerances import TOLERANCE_FIGURES

    rows = []
    for e in odds.tolerances.entries:
        if e.relative:
            spread = f"&plusmn; {100 * e.spread:g} %"
        elif e.offset:  # a duty cycle's payload range: centred off the nominal
            spread = f"{e.low:g} to {e.high:g} {html.escape(e.unit)}"
        else:
            spread = f"&plusmn; {e.spread:g} {html.escape(e.unit)}"
        rows.append(f"<tr><td><code>{html.escape(e.figure)}</code></td>"
                    f"<td>{html.escape(TOLERANCE_FIGURES.get(e.figure, ''))}</td><td>{html.escape(e.distribution)}</td>"
                    f"<td class='n'>{spread}</td><td>{'<b>assumed</b>' if e.assumed else 'sourced'}</td>"
                    f"<td>{html.escape(e.source)}</td></tr>")
    return ("<table><tr><th>figure</th><th>unit and meaning</th><th>distribution</th><th>spread</th><th></th>"
            "<th>source</th></tr>"
            + "".join(rows) + "</table>")


def _finalist_table(odds: Odds, finalist: FinalistOdds) -> str:
    rows = []
    for c in finalist.checks:
        worst = c.worst_case
        shown_worst = (f"sample {worst.sample}: did not run ({html.escape(worst.failure)})" if worst.margin is None
                       else f"sample {worst.sample}: {html.escape(shown(worst.value, c.unit, c.quantity))},"
                            f" margin {_percent(worst.margin)}")
        top = max(c.sensitivity, key=lambda x: abs(x.rank_correlation), default=None)
        costs = ("&ndash;" if top is None or top.rank_correlation == 0.0 else
                 f"<code>{html.escape(top.figure)}</code> ({top.rank_correlation:+.2f})")
        probability = c.odds
        rows.append(
            f"<tr><td>{html.escape(c.check)}</td><td class='n'>{_percent(c.margin_nominal)}</td>"
            f"<td class='n'>{_percent(probability.probability)}</td>"
            f"<td class='n'>{_percent(probability.probability_low)} &ndash;"
            f" {_percent(probability.probability_high)}</td>"
            f"<td class='n'>{_percent(c.margin_p5)}</td><td>{shown_worst}</td><td>{costs}</td></tr>")
    return ("<table><tr><th>check</th><th>nominal margin</th><th>P(pass)</th>"
            f"<th>{100 * odds.confidence:g} % interval</th><th>5th pct margin</th><th>worst sample</th>"
            "<th>moves it most (rank corr.; &minus;: a larger figure costs margin)</th></tr>" + "".join(rows)
            + "</table>")


def odds_section(odds: Odds) -> str:
    """The report's section on the odds: the recommendation by them, each finalist's
    probabilities, margins, worst case and pictures, the tolerances (which are assumptions)."""
    assumed = [e.figure for e in odds.tolerances.entries if e.assumed and e.spread > 0]
    fixed = [e.figure for e in odds.tolerances.entries if e.spread == 0]
    if odds.recommended is None:
        verdict = (f"<p class='fail'><b>No finalist passes every check with a probability of at least"
                   f" {odds.required:g}</b> (lower bound at {100 * odds.confidence:g} % confidence).</p>")
    else:
        verdict = (f"<p class='pass'><b>Recommended with its odds: {html.escape(odds.recommended)}</b>: the first"
                   f" finalist in rank order whose probability of passing every check has a lower bound of at least"
                   f" {odds.required:g} at {100 * odds.confidence:g} % confidence.</p>")
    summary = []
    for f in odds.finalists:
        o = f.odds
        summary.append(
            f"<tr{' class=recommended' if f.recommended else ''}><td class='n'>{f.rank}</td>"
            f"<td>{html.escape(f.candidate)}</td><td>{'pass' if f.passed_nominal else 'fail'}</td>"
            f"<td class='n'>{_percent(o.probability)}</td><td class='n'>{_percent(o.probability_low)} &ndash;"
            f" {_percent(o.probability_high)}</td><td class='n'>{_percent(o.probability_lower_bound)}</td>"
            f"<td class='n'>{f.samples_run} of {odds.samples}</td><td class='n'>{f.worst_sample}</td></tr>")
    parts = [
        "<h2>The verdict with its odds</h2>",
        f"<p>Each finalist co-simulated over the same {odds.samples} sampled cases ({html.escape(odds.sampling)},"
        f" seed {odds.seed}): each case the finalist's motor, screw and gear and the robot with their figures"
        " sampled within their tolerances, under the loops commissioned on the catalog's drive and the nominal"
        f" robot. A case that cannot be co-simulated fails every check. {odds.samples_needed} samples are the"
        f" fewest that can show {odds.required:g} at {100 * odds.confidence:g} % confidence.</p>",
        verdict,
        "<table><tr><th>rank</th><th>finalist</th><th>nominal</th><th>P(every check)</th>"
        f"<th>{100 * odds.confidence:g} % interval</th><th>lower bound</th><th>ran</th><th>worst sample</th></tr>"
        + "".join(summary) + "</table>",
        "<p><b>Tolerances.</b> "
        + (f"Assumed (no maker's figure found; set them with --tolerances FILE.toml):"
           f" {html.escape(', '.join(assumed))}." if assumed else "Every sampled spread has a source.")
        + (f" Not sampled (spread 0, the catalog's figure in every case): {html.escape(', '.join(fixed))}."
           if fixed else "") + "</p>",
        _tolerances_table(odds),
    ]
    for f in odds.finalists:
        parts.append(f"<h3>{f.rank}. {html.escape(f.candidate)}</h3>" + _finalist_table(odds, f))
        if f.samples_chattering:
            parts.append(f"<p class='fail'><b>{f.samples_chattering} of {odds.samples} samples chattered</b>: the"
                         " coupled step did not settle the screw's power flow (a self-locking screw at the edge of"
                         " its holding band), so their figures are the scheme's, not the machine's; their odds are"
                         " not to be signed (docs/drives.md, warnings; samples.csv, warning_kinds).</p>")
        images = [(alt, uri) for alt, uri in ((f"margins of {f.candidate}", _figure_margins(odds, f)),
                                              (f"what costs margin, {f.candidate}", _figure_sensitivity(odds, f)))
                  if uri is not None]
        if images:
            parts.append("<div class='figures'>" + "".join(f"<img alt='{html.escape(alt)}' src='{uri}'>"
                                                           for alt, uri in images) + "</div>")
        rerun = next((r for r in f.reruns if r.sample == f.worst_sample), None)
        if rerun is not None:  # the others' commands are in summary.json (odds, reruns)
            parts.append(f"<p class='note'>The worst sample, {rerun.sample}, reruns with <code"
                         f" style='overflow-wrap:anywhere'>{html.escape(' '.join(rerun.rerun_command))}</code>"
                         " (each check's worst: summary.json, odds.finalists[].reruns).</p>")
    return "".join(parts)
