"""Controller blocks and their design: loop-shaping, discretisation, strategies, monitor, margins, tuning."""

from .discrete import BackCalculation, DiscreteController, IntegratorReset, NoAntiWindup
from .loopshaping import DesignCriteria, GridMargins, LoopMargins, LoopShapingController, grid_margins, loop_margins
from .sampled import sampled_loop, sampled_loop_margins
from .strategies import ErrorSwitching, InflatorOnly, OutputSwitching, Parallel, Planned, VentOnly
from .tuning import ControllerDesign, evaluate_design, gain_for_bandwidth, tune

__all__ = [
    "BackCalculation",
    "ControllerDesign",
    "DesignCriteria",
    "DiscreteController",
    "ErrorSwitching",
    "GridMargins",
    "InflatorOnly",
    "IntegratorReset",
    "LoopMargins",
    "LoopShapingController",
    "NoAntiWindup",
    "OutputSwitching",
    "Parallel",
    "Planned",
    "VentOnly",
    "evaluate_design",
    "gain_for_bandwidth",
    "grid_margins",
    "loop_margins",
    "sampled_loop",
    "sampled_loop_margins",
    "tune",
]
