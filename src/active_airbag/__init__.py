"""active-airbag: design and evaluate feedback-controlled airbags.

Implements the system of "Active Airbag Systems: Modelling and feedback
control design" (TU Eindhoven, 2004) on an embedded, physics-based crash model.

The public face, by step of the pipeline (each name is documented in the API
reference; the modules behind them are the package's folders):

* scenarios: :class:`Scenario`, :func:`get_scenario`, :func:`load_scenario`,
  :func:`write_scenario`, :func:`scenario_keys`;
* plants: :class:`CrashModel` (the embedded model), :class:`FmuPlant`,
  the :class:`Plant` protocol with :class:`PlantInfo`, :class:`RunOptions`
  and :class:`SimulationResult`, :func:`simulate_stepwise`,
  :func:`check_plant`;
* signals: :class:`Output`, :class:`InputSchedule`, :class:`CrashPulse`;
* injury and figures: :func:`summarize`, :func:`injury_table`,
  :class:`CrashSummary`, :class:`InjuryTable`, :func:`hic36`;
* identification: :func:`identify`, :class:`InflatorChannel`, :class:`VentChannel`;
* reference and design: :func:`design_reference`, :class:`CausalReference`,
  :func:`design_input`, :func:`design_inputs`, :class:`LoopShapingController`,
  :class:`DesignCriteria`, :func:`tune`;
* the loop: :class:`SingleInputLoop`, :class:`DualInputLoop`, the strategies
  :class:`Parallel`, :class:`ErrorSwitching`, :class:`OutputSwitching`,
  :class:`Planned` with its :class:`PlannedReference`, :class:`MonitorParams`,
  :class:`ActuatorParams`, :class:`LoopProgram`, :func:`run_loop`;
* studies: :func:`load_study`, :func:`run_study`, :func:`read_results`;
* the thesis end to end: :func:`reproduce`;
* errors: :class:`AirbagError`, :class:`ParameterError`,
  :class:`SimulationDivergedError`.

The names are imported when first used, so ``import active_airbag`` (and the
``airbag`` command's start) stays light.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ._version import __version__

_FACE = {
    "Scenario": "crash.scenario",
    "get_scenario": "scenarios",
    "load_scenario": "scenarios",
    "write_scenario": "scenarios",
    "scenario_keys": "scenarios",
    "CrashModel": "crash.model",
    "FmuPlant": "fmi",
    "Plant": "plant",
    "PlantInfo": "plant",
    "RunOptions": "plant",
    "SimulationResult": "plant",
    "simulate_stepwise": "plant",
    "check_plant": "checker",
    "PlantCheckError": "checker",
    "Output": "signals",
    "InputSchedule": "signals",
    "CrashPulse": "signals",
    "summarize": "evaluation",
    "injury_table": "evaluation",
    "CrashSummary": "evaluation",
    "InjuryTable": "evaluation",
    "hic36": "injury",
    "identify": "sysid",
    "InflatorChannel": "sysid",
    "VentChannel": "sysid",
    "design_reference": "reference",
    "CausalReference": "reference",
    "design_input": "controllers.design",
    "design_inputs": "controllers.design",
    "LoopShapingController": "controllers",
    "DesignCriteria": "controllers",
    "tune": "controllers",
    "SingleInputLoop": "loop",
    "DualInputLoop": "loop",
    "Parallel": "controllers",
    "ErrorSwitching": "controllers",
    "OutputSwitching": "controllers",
    "Planned": "controllers",
    "PlannedReference": "loop",
    "MonitorParams": "controllers.monitor",
    "ActuatorParams": "crash.actuators",
    "LoopProgram": "loop",
    "run_loop": "loop",
    "load_study": "studies",
    "run_study": "studies",
    "read_results": "studies",
    "reproduce": "report",
    "AirbagError": "errors",
    "ParameterError": "errors",
    "SimulationDivergedError": "errors",
}

__all__ = [
    "ActuatorParams",
    "AirbagError",
    "CausalReference",
    "CrashModel",
    "CrashPulse",
    "CrashSummary",
    "DesignCriteria",
    "DualInputLoop",
    "ErrorSwitching",
    "FmuPlant",
    "InflatorChannel",
    "InjuryTable",
    "InputSchedule",
    "LoopProgram",
    "LoopShapingController",
    "MonitorParams",
    "Output",
    "OutputSwitching",
    "Parallel",
    "ParameterError",
    "Planned",
    "PlannedReference",
    "Plant",
    "PlantCheckError",
    "PlantInfo",
    "RunOptions",
    "Scenario",
    "SimulationDivergedError",
    "SimulationResult",
    "SingleInputLoop",
    "VentChannel",
    "__version__",
    "check_plant",
    "design_input",
    "design_inputs",
    "design_reference",
    "get_scenario",
    "hic36",
    "identify",
    "injury_table",
    "load_scenario",
    "load_study",
    "read_results",
    "reproduce",
    "run_loop",
    "run_study",
    "scenario_keys",
    "simulate_stepwise",
    "summarize",
    "tune",
    "write_scenario",
]


def __getattr__(name: str) -> Any:
    """The public names, imported from their homes when first asked for (PEP 562)."""
    home = _FACE.get(name)
    if home is None:
        raise AttributeError(f"module 'active_airbag' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{home}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_FACE))


if TYPE_CHECKING:  # the same names for type checkers and the API reference
    from .checker import PlantCheckError, check_plant
    from .controllers import (
        DesignCriteria,
        ErrorSwitching,
        LoopShapingController,
        OutputSwitching,
        Parallel,
        Planned,
        tune,
    )
    from .controllers.design import design_input, design_inputs
    from .controllers.monitor import MonitorParams
    from .crash.actuators import ActuatorParams
    from .crash.model import CrashModel
    from .crash.scenario import Scenario
    from .errors import AirbagError, ParameterError, SimulationDivergedError
    from .evaluation import CrashSummary, InjuryTable, injury_table, summarize
    from .fmi import FmuPlant
    from .injury import hic36
    from .loop import DualInputLoop, LoopProgram, PlannedReference, SingleInputLoop, run_loop
    from .plant import Plant, PlantInfo, RunOptions, SimulationResult, simulate_stepwise
    from .reference import CausalReference, design_reference
    from .report import reproduce
    from .scenarios import get_scenario, load_scenario, scenario_keys, write_scenario
    from .signals import CrashPulse, InputSchedule, Output
    from .studies import load_study, read_results, run_study
    from .sysid import InflatorChannel, VentChannel
    from .sysid.identify import identify
