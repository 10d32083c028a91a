"""Open-loop terminal voltages for ``pupu3 cosim --voltages FILE.csv``.

The file has columns ``t, u_A, u_B, u_C`` [s, V]; each row's voltages are held from its time to
the next row's (and after the last row to the end of the run), the co-simulation's zero-order
hold. The robot then moves under these voltages alone, no controller.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pupu3_model import LEGS, ParameterError
from pupu3_model.trajectories import read_table

VOLTAGE_COLUMNS = ("t", *(f"u_{leg}" for leg in LEGS))


@dataclass(frozen=True)
class VoltageSchedule:
    """Terminal voltages held from each ``time`` [s] (K,) to the next: ``u`` [V] (K, 3), legs A, B, C."""

    time: np.ndarray
    u: np.ndarray
    source: str = "voltages"

    def at(self, t: float) -> list[float]:
        """The voltages held at time ``t`` [s]: the last row at or before it."""
        k = int(np.searchsorted(self.time, t + 1e-12, side="right")) - 1
        return self.u[max(k, 0)].tolist()

    def check(self, start: float, supply_voltage: float) -> None:
        """Refuse a schedule that starts after ``start`` [s] or exceeds the supply [V]."""
        if self.time[0] > start + 1e-12:
            raise ParameterError(f"{self.source}: the first row is at t = {self.time[0]:.6g} s, after the motion's"
                                 f" start at t = {start:.6g} s: no voltage is given there")
        over = np.abs(self.u) > supply_voltage * (1 + 1e-12)
        if over.any():
            k, j = np.argwhere(over)[0]
            raise ParameterError(f"{self.source}: u_{LEGS[j]} = {self.u[k, j]:.6g} V at t = {self.time[k]:.6g} s"
                                 f" exceeds the motor's supply of {supply_voltage:g} V")


def read_voltages(path: str | Path) -> VoltageSchedule:
    """The schedule in ``path`` (columns ``t,u_A,u_B,u_C``, t strictly increasing, finite values)."""
    _, data = read_table(path, VOLTAGE_COLUMNS, what="voltage", min_rows=1)
    return VoltageSchedule(time=data[:, 0], u=data[:, 1:4], source=str(path))
