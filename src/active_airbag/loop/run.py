"""Running a loop on a plant: compiled on the embedded model, stepped on any other."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..plant import RunOptions
from .program import LoopProgram, ProgramLog, bind

if TYPE_CHECKING:
    from ..plant import Plant, SimulationResult
    from ..signals import InputSchedule

__all__ = ["run_loop"]


def run_loop(
    plant: Plant,
    program: LoopProgram,
    original: InputSchedule | None = None,
    *,
    end_time_s: float | None = None,
    seed: int | None = None,
    stepped: bool = False,
) -> tuple[SimulationResult, ProgramLog]:
    """Run ``program`` on ``plant``; the run and what the loop logged.

    Parameters
    ----------
    plant : Plant
        The embedded model (run compiled) or any other plant (stepped).
    program : LoopProgram
        The loop.
    original : InputSchedule, optional
        The original inputs, which run outside the control window; the plant's by default.
    end_time_s : float, optional
        The run's end [s]; the plant's by default.
    seed : int, optional
        The head sensor noise's seed; the plant's by default.
    stepped : bool
        Step the embedded model from Python too (the same numbers, slower).

    Returns
    -------
    (SimulationResult, ProgramLog)
        The run, and the loop's log.
    """
    from ..crash.model import CrashModel

    sched = plant.original_inputs() if original is None else original
    bound = bind(program, plant, sched, plant.instants(end_time_s))
    if isinstance(plant, CrashModel) and not stepped:
        from .compiled import run_compiled

        result = run_compiled(plant, bound, seed=seed)
    else:
        from .stepped import run_stepped

        result = run_stepped(plant, bound, RunOptions(end_time_s=end_time_s, seed=seed))
    return result, bound.log()
