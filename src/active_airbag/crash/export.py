"""Writing a run's time series to CSV (columns carry their units)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..signals import Output, output_column
from .model import SimulationResult

__all__ = ["timeseries_columns", "write_timeseries_csv"]


def timeseries_columns(result: SimulationResult) -> dict[str, np.ndarray]:
    """Named columns, SI, the unit in each name (``t_s``, ``head_accel_mps2``, ...)."""
    cols: dict[str, np.ndarray] = {"t_s": result.time_s}
    for o in Output:
        cols[output_column(o)] = result.output(o)
    cols["head_accel_sensor_mps2"] = result.sensor_head_accel_mps2
    cols["inflator_kg_per_s"] = result.inflator_kg_per_s
    cols["vent_area_m2"] = result.vent_area_m2
    cols["vehicle_velocity_mps"] = result.vehicle.velocity_mps
    cols["vehicle_position_m"] = result.vehicle.position_m
    return cols


def write_timeseries_csv(result: SimulationResult, path: str | Path) -> Path:
    """Write :func:`timeseries_columns` to ``path``."""
    cols = timeseries_columns(result)
    p = Path(path)
    with p.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(list(cols))
        for row in np.column_stack(list(cols.values())):
            w.writerow([f"{v:.9g}" for v in row])
    return p
