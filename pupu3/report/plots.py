"""Figures: the paper's Figs. 4-13 (one per force family), a co-simulation's time series, and
the PNG data URIs the HTML reports embed."""

from __future__ import annotations

import base64
import io
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no display is needed (or present on a build server)
import matplotlib.pyplot as plt

from pupu3_model import FORCE_FAMILIES, LEGS, InverseDynamics

from ..io import atomic_path

FAMILY_TITLES = {
    "f10": "Input forces $f_{10}$ of the three actuators (along $z_1$)",
    "f21": "Joint reaction forces $f_{21}$ (along $z_2$, U-joint 1)",
    "f32": "Joint reaction forces $f_{32}$ (along $z_3$, U-joint 1)",
    "f43": "Joint reaction forces $f_{43}$ (along $z_4$, U-joint 2)",
    "f54": "Joint reaction forces $f_{54}$ (along $z_5$, U-joint 2)",
}
PAPER_FIGURES = {
    "vertical": {"f10": 4, "f21": 5, "f32": 6, "f43": 7, "f54": 8},
    "horizontal": {"f10": 9, "f21": 10, "f32": 11, "f43": 12, "f54": 13},
}
LEG_STYLES = {"A": ("tab:blue", "-"), "B": ("tab:orange", "--"), "C": ("tab:green", ":")}


def plot_legs(axis, t, series) -> None:
    """One line per leg (A, B, C) in the legs' colours and styles; ``series`` is three arrays."""
    for leg, values in zip(LEGS, series, strict=True):
        color, style = LEG_STYLES[leg]
        axis.plot(t, values, color=color, linestyle=style, label=f"leg {leg}")


def png_data_uri(figure) -> str:
    """The figure as an embedded PNG (``data:image/png;base64,...``), closed afterwards."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100)
    plt.close(figure)
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode()


def save_figure(figure, path: Path) -> None:
    """Save a figure as PNG atomically and close it."""
    with atomic_path(path) as temporary:
        figure.savefig(temporary, format="png", dpi=110)
    plt.close(figure)


def plot_forces(result: InverseDynamics, out_dir: str | Path) -> list[Path]:
    """One PNG per force family (f10 .. f54), the three legs in each; returns the paths.

    For the paper's examples the titles name the figure they reproduce.
    """
    out_dir = Path(out_dir)
    name = result.trajectory.name
    paths = []
    for family in FORCE_FAMILIES:
        figure, axes = plt.subplots(figsize=(7.0, 4.0), layout="constrained")
        plot_legs(axes, result.trajectory.time, getattr(result, family).T)
        figure_no = PAPER_FIGURES.get(name, {}).get(family)
        suffix = f" (cf. paper Fig. {figure_no})" if figure_no else ""
        axes.set_title(f"{FAMILY_TITLES[family]}{suffix}\n{name}", fontsize=10)
        axes.set_xlabel("time t [s]")
        axes.set_ylabel(f"{family} [N]")
        axes.grid(True, alpha=0.4)
        axes.legend()
        path = out_dir / f"{family}.png"
        save_figure(figure, path)
        paths.append(path)
    return paths


def plot_cosimulation(result, out_dir: str | Path) -> list[Path]:
    """Figures of a co-simulation (a ``CosimResult``), one PNG each: currents, voltages, tracking
    errors, motor speed and torque, winding temperatures. Returns the paths."""
    out_dir = Path(out_dir)
    columns, summary, supply = result.columns, result.summary, result.config.motor.supply_voltage
    t = columns["t"]
    title = f"{summary.trajectory}: motor {summary.motor}, screw {summary.screw}"
    if summary.inputs is not None and summary.inputs.command_line:  # what this run was given beyond the defaults
        title += "\n" + "\n".join(textwrap.wrap(f"{summary.inputs.command_line[0]} {summary.inputs.run_label}", 90))
    figures = [
        ("currents.png", [("current", "motor current [A]", 1.0)], "Motor currents"),
        ("voltages.png", [("u", "terminal voltage u [V]", 1.0)],
         f"Terminal voltages (supply {supply:g} V)"),
        ("tracking_error.png", [("error", "tracking error [mm]", 1e3)], "Nut tracking error lambda_ref - lambda"),
        ("speed_torque.png", [("speed", "motor speed [rad/s]", 1.0), ("torque", "motor torque [N m]", 1.0)],
         "Motor speed and torque"),
        ("temperature.png", [("temperature_winding", "winding temperature [degC]", 1.0)], "Winding temperatures"),
    ]
    paths = []
    for filename, panels, heading in figures:
        figure, axes = plt.subplots(len(panels), 1, figsize=(7.0, 3.2 * len(panels)), layout="constrained",
                                    squeeze=False)
        for axis, (family, label, scale) in zip(axes[:, 0], panels, strict=True):
            plot_legs(axis, t, [scale * columns[f"{family}_{leg}"] for leg in LEGS])
            axis.set_ylabel(label)
            axis.grid(True, alpha=0.4)
            axis.legend()
        if filename == "voltages.png":
            for sign in (1, -1):
                axes[0, 0].axhline(sign * supply, color="red", linewidth=0.8, linestyle="--")
        axes[-1, 0].set_xlabel("time t [s]")
        axes[0, 0].set_title(f"{heading}\n{title}", fontsize=10)
        path = out_dir / filename
        save_figure(figure, path)
        paths.append(path)
    return paths
