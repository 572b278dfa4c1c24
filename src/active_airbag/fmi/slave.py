"""The embedded crash model as an FMI 2.0 co-simulation slave (pythonfmu).

An exported FMU (:func:`~active_airbag.fmi.export.export_fmu`) holds a
two-line script whose class derives from :class:`CrashModelSlave`, and the
scenario as ``scenario.toml`` in its resources. The FMU runs where the
``active-airbag`` package is installed (``needsExecutionTool``): an FMI
importer in this Python process (FMPy) or any tool that embeds it.

Variables (SI units, each with its unit and a description; names as in
:class:`~active_airbag.crash.layout.Output`):

* inputs ``inflator_kg_per_s`` and ``vent_area_m2``, held over each step.
  Their start value is NaN: an input an importer leaves unset (NaN) follows
  the conventional airbag's schedule, so that ``fmpy.simulate_fmu`` with no
  inputs connected runs the conventional crash;
* outputs: every model output (``head_accel``, ``pressure``, ...), the head
  sensor with its noise (``sensor_head_accel``) and the conventional
  airbag's inputs at the current time (``original_inflator_kg_per_s``,
  ``original_vent_area_m2``);
* calculated parameters describing the plant (read-only: they say what the
  embedded scenario is, and setting them would change nothing):
  ``control_dt_s``, ``end_time_s``,
  ``seed``, ``vent_reference_m2``, ``ambient_pressure_pa``,
  ``initial_head_wheel_distance_m``, ``impact_speed_mps``,
  ``bottomed_thickness_m`` (what a bottomed-out bag leaves in front of the
  face; optional for an FMU of another tool, 0 when absent),
  ``thorax_travel_m`` (the dummy's sternum travel, where a chest deflection
  is flagged; optional, NaN or absent when the plant does not say).

A step of the importer must be a whole number of control periods (the
DefaultExperiment's step size is one; another step is refused with an
error in the FMU's log); outputs after a step are those at its end,
evaluated with the inputs held over it (the measurement before the next
command, as in the thesis's co-simulation). The DefaultExperiment runs the
scenario from 0 to its end. An FMU of this module can be instantiated once
per process (``canBeInstantiatedOnlyOncePerProcess``): pythonfmu embeds
the Python interpreter, and a second instance in one process cannot find
its class.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element, SubElement

import numpy as np
from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import Real, ScalarVariable

from ..crash.model import CrashModel, EmbeddedRun
from ..plant import Measurement, RunOptions
from ..scenarios import load_scenario
from ..signals import OUTPUT_UNITS, Output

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


_FMI_UNITS = {
    "k": "K",
    "kg": "kg",
    "kg_per_s": "kg/s",
    "m": "m",
    "m3": "m3",
    "mps": "m/s",
    "mps2": "m/s2",
    "n": "N",
    "nm": "N.m",
    "pa": "Pa",
    "w": "W",
}
"""FMI unit names of the toolkit's output unit suffixes (:data:`~active_airbag.signals.OUTPUT_UNITS`)."""


def _output_description(output: Output) -> str:
    """The output's description from its documented enum member (its ``#:`` comment), else its name."""
    import inspect
    import re

    from .. import signals

    try:
        source = inspect.getsource(signals.Output)
    except (OSError, TypeError):
        return output.name.lower().replace("_", " ")
    found = re.search(rf"^\s*{output.name} = \d+\s*#:\s*(.+)$", source, re.MULTILINE)
    return found.group(1).strip() if found else output.name.lower().replace("_", " ")


_PARAMETER_DOCS = {
    "control_dt_s": ("s", "control period: inputs are held over it"),
    "end_time_s": ("s", "end of the scenario's run"),
    "vent_reference_m2": ("m2", "the original vent area, the vent controller's unit"),
    "ambient_pressure_pa": ("Pa", "ambient pressure"),
    "initial_head_wheel_distance_m": ("m", "face to steering-wheel rim at t = 0"),
    "impact_speed_mps": ("m/s", "the car's impact speed"),
    "bottomed_thickness_m": ("m", "what a bottomed-out bag leaves in front of the face"),
    "thorax_travel_m": ("m", "the dummy's sternum travel (NaN: not said)"),
}
_INPUT_DOCS = {
    "inflator_kg_per_s": ("kg/s", "inflator mass flow held over the step (NaN: the conventional schedule)"),
    "vent_area_m2": ("m2", "vent area held over the step (NaN: the conventional schedule)"),
}
_EXTRA_OUTPUT_DOCS = {
    "sensor_head_accel": ("m/s2", "the head accelerometer: head_accel with the scenario's noise"),
    "original_inflator_kg_per_s": ("kg/s", "the conventional airbag's inflator flow now"),
    "original_vent_area_m2": ("m2", "the conventional airbag's vent area now"),
}


class _Real(Real):
    """A Real variable with a unit (FMI 2.0 ``unit``, declared in the model's UnitDefinitions)."""

    def __init__(self, name: str, *, unit: str, start: float | None = None, **kwargs: Any) -> None:
        super().__init__(name, start=start, **kwargs)
        self.unit = unit

    def to_xml(self) -> Element:
        parent = ScalarVariable.to_xml(self)
        attrib = {"unit": self.unit}
        if self.start is not None:
            attrib["start"] = "NaN" if math.isnan(self.start) else f"{self.start:.16g}"
        SubElement(parent, "Real", attrib)
        return parent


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
        self.inflator_kg_per_s = math.nan  # unset: the conventional airbag's schedule
        self.vent_area_m2 = math.nan
        self.outputs = np.zeros(len(Output))
        self.sensor_head_accel = 0.0
        self.original_inflator_kg_per_s = 0.0
        self.original_vent_area_m2 = 0.0
        self.run: EmbeddedRun | None = None
        self.stop_time: float | None = None
        self.default_experiment = DefaultExperiment(
            start_time=0.0, stop_time=self.end_time_s, step_size=self.control_dt_s
        )
        fixed = {
            "causality": Fmi2Causality.calculatedParameter,
            "variability": Fmi2Variability.fixed,
            "initial": Fmi2Initial.approx,
        }
        for name in PARAMETERS:
            unit, text = _PARAMETER_DOCS[name]
            self.register_variable(_Real(name, unit=unit, description=text, start=getattr(self, name), **fixed))
        self.register_variable(Integer("seed", description="seed of the head sensor's noise", **fixed))
        for name, (unit, text) in _INPUT_DOCS.items():
            self.register_variable(
                _Real(name, unit=unit, description=text, start=math.nan, causality=Fmi2Causality.input)
            )
        exact = {"causality": Fmi2Causality.output, "initial": Fmi2Initial.exact}
        for k, name in enumerate(OUTPUT_NAMES):
            output = Output(k)
            self.register_variable(
                _Real(
                    name,
                    unit=_FMI_UNITS[OUTPUT_UNITS[output]],
                    description=_output_description(output),
                    getter=lambda k=k: float(self.outputs[k]),
                    **exact,
                )
            )
        for name, (unit, text) in _EXTRA_OUTPUT_DOCS.items():
            self.register_variable(_Real(name, unit=unit, description=text, **exact))

    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's model description with the units the variables name declared (UnitDefinitions) and the
        calculated parameters among the initial unknowns."""
        root = super().to_xml(model_options or {})
        units = sorted({v.unit for v in self.vars.values() if isinstance(v, _Real)})
        definitions = Element("UnitDefinitions")
        for unit in units:
            SubElement(definitions, "Unit", {"name": unit})
        place = [child.tag for child in root].index("CoSimulation") + 1  # the schema's order
        root.insert(place, definitions)
        structure = root.find("ModelStructure")
        assert structure is not None
        calculated = [
            str(i + 1) for i, v in enumerate(self.vars.values()) if v.causality == Fmi2Causality.calculatedParameter
        ]
        if calculated:  # FMI 2.0: calculated parameters of initial "approx" are initial unknowns
            unknowns = structure.find("InitialUnknowns")
            if unknowns is None:
                unknowns = SubElement(structure, "InitialUnknowns")
            for index in calculated:
                SubElement(unknowns, "Unknown", {"index": index})
        return root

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
        """Advance by ``step_size`` (whole control periods) with the inputs held; False past the run's end.

        Raises
        ------
        ValueError
            A step that is not a whole number of control periods (logged as an error first).
        """
        del current_time
        if self.run is None:
            return False
        periods = round(step_size / self.control_dt_s)
        if periods < 1 or abs(periods * self.control_dt_s - step_size) > 1e-9 * max(1.0, step_size):
            message = f"step size {step_size!r} s: must be a whole number of control periods of {self.control_dt_s!r} s"
            self.log(message, Fmi2Status.error)
            raise ValueError(message)  # an error (fmi2Error), not a discarded step the importer may pass over
        for _ in range(periods):
            phi, vent = float(self.inflator_kg_per_s), float(self.vent_area_m2)
            if math.isnan(phi):  # an input left unset: the conventional airbag's schedule now (set by _show)
                phi = self.original_inflator_kg_per_s
            if math.isnan(vent):
                vent = self.original_vent_area_m2
            measurement = self.run.step(phi, vent)
            if measurement is None:
                return False
            self._show(measurement)
        return True
