"""The embedded crash model as an FMI 2.0 co-simulation slave (pythonfmu).

An exported FMU (:func:`~active_airbag.fmi.export.export_fmu`) holds a
two-line script whose class derives from :class:`CrashModelSlave`, and the
scenario as ``scenario.toml`` in its resources. The FMU runs where the
``active-airbag`` package is installed (``needsExecutionTool``): an FMI
importer in this Python process (FMPy) or any tool that embeds it.

Variables (SI units, names as in :class:`~active_airbag.crash.layout.Output`):

* inputs ``inflator_kg_per_s`` and ``vent_area_m2``, held over each step;
* outputs: every model output (``head_accel``, ``pressure``, ...), the head
  sensor with its noise (``sensor_head_accel``) and the conventional
  airbag's inputs at the current time (``original_inflator_kg_per_s``,
  ``original_vent_area_m2``);
* fixed parameters describing the plant: ``control_dt_s``, ``end_time_s``,
  ``seed``, ``vent_reference_m2``, ``ambient_pressure_pa``,
  ``initial_head_wheel_distance_m``, ``impact_speed_mps``,
  ``bottomed_thickness_m`` (what a bottomed-out bag leaves in front of the
  face; optional for an FMU of another tool, 0 when absent),
  ``thorax_travel_m`` (the dummy's sternum travel, where a chest deflection
  is flagged; optional, NaN or absent when the plant does not say).

A step of the importer must be a whole number of control periods; outputs
after a step are those at its end, evaluated with the inputs held over it
(the measurement before the next command, as in the thesis's co-simulation).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real

from ..crash.model import CrashModel, EmbeddedRun
from ..plant import Measurement, RunOptions
from ..scenarios import load_scenario
from ..signals import Output

__all__ = ["INPUTS", "OUTPUT_NAMES", "PARAMETERS", "SCENARIO_FILE", "CrashModelSlave"]

SCENARIO_FILE = "scenario.toml"
"""The scenario's file in the FMU's resources."""

INPUTS = ("inflator_kg_per_s", "vent_area_m2")
OUTPUT_NAMES = tuple(o.name.lower() for o in Output)
PARAMETERS = (
    "control_dt_s",
    "end_time_s",
    "vent_reference_m2",
    "ambient_pressure_pa",
    "initial_head_wheel_distance_m",
    "impact_speed_mps",
    "bottomed_thickness_m",
    "thorax_travel_m",
)


class CrashModelSlave(Fmi2Slave):
    """The embedded crash model of the scenario in the FMU's resources (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.author = "active-airbag"
        self.description = "Embedded frontal crash model with a controllable airbag (active-airbag)"
        resources = Path(kwargs.get("resources") or Path(__file__).parent)
        self.model = CrashModel(load_scenario(resources / SCENARIO_FILE))
        info = self.model.info
        self.control_dt_s = info.control_dt_s
        self.end_time_s = info.end_time_s
        self.seed = info.seed
        self.vent_reference_m2 = info.vent_reference_m2
        self.ambient_pressure_pa = info.ambient_pressure_pa
        self.initial_head_wheel_distance_m = info.initial_head_wheel_distance_m
        self.impact_speed_mps = self.model.pulse.impact_speed_mps
        self.bottomed_thickness_m = info.bottomed_thickness_m
        self.thorax_travel_m = math.nan if info.thorax_travel_m is None else info.thorax_travel_m
        self.inflator_kg_per_s = 0.0
        self.vent_area_m2 = 0.0
        self.outputs = np.zeros(len(Output))
        self.sensor_head_accel = 0.0
        self.original_inflator_kg_per_s = 0.0
        self.original_vent_area_m2 = 0.0
        self.run: EmbeddedRun | None = None
        self.stop_time: float | None = None
        fixed = {"causality": Fmi2Causality.parameter, "variability": Fmi2Variability.fixed}
        for name in PARAMETERS:
            self.register_variable(Real(name, **fixed))
        self.register_variable(Integer("seed", **fixed))
        for name in INPUTS:
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        exact = {"causality": Fmi2Causality.output, "initial": Fmi2Initial.exact}
        for k, name in enumerate(OUTPUT_NAMES):
            self.register_variable(Real(name, getter=lambda k=k: float(self.outputs[k]), **exact))
        for name in ("sensor_head_accel", "original_inflator_kg_per_s", "original_vent_area_m2"):
            self.register_variable(Real(name, **exact))

    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        """Remember the stop time (the run's end; the scenario's when none is given)."""
        del start_time, tolerance
        self.stop_time = stop_time

    def exit_initialization_mode(self) -> None:
        """Start the run; the outputs are those at t = 0."""
        end = self.stop_time if self.stop_time else self.end_time_s
        self.run = self.model.start(RunOptions(end_time_s=end, seed=self.seed))
        self._show(self.run.measurement())

    def _show(self, measurement: Measurement) -> None:
        self.outputs = measurement.outputs
        self.sensor_head_accel = measurement.head_accel_mps2
        phi, vent = self.model.original_inputs().sample(np.array([measurement.time_s]))
        self.original_inflator_kg_per_s, self.original_vent_area_m2 = float(phi[0]), float(vent[0])

    def do_step(self, current_time: float, step_size: float) -> bool:
        """Advance by ``step_size`` (whole control periods) with the inputs held; False past the run's end."""
        del current_time
        if self.run is None:
            return False
        periods = round(step_size / self.control_dt_s)
        if periods < 1 or abs(periods * self.control_dt_s - step_size) > 1e-9 * max(1.0, step_size):
            return False
        for _ in range(periods):
            measurement = self.run.step(float(self.inflator_kg_per_s), float(self.vent_area_m2))
            if measurement is None:
                return False
            self._show(measurement)
        return True
