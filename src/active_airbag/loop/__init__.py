"""The closed loop: composed blocks, one period written once, run compiled or stepped.

* :mod:`.program`: a loop's blocks (:class:`LoopProgram`) and the same bound
  to one run (:func:`bind`);
* :mod:`.period`: one control period of every block, from the measurement to
  the command (:func:`~.period.loop_period`);
* :mod:`.compiled`: the embedded crash model and the period in one numba kernel;
* :mod:`.stepped`: any plant stepped through the plant protocol, the same period;
* :mod:`.single`, :mod:`.dual`: the toolkit's loops, one controller on one
  input (thesis chapter 3) or both under a strategy (chapter 4), and their
  results; :mod:`.requirements`: what output switching asks of the actuators;
* :mod:`.bound`: the achievable bound, the best open-loop schedule on a crash;
  :mod:`.plan`: planned control's feedforward, that schedule on the crash the
  car predicts (:class:`PlannedReference`).

:func:`run_loop` (:mod:`.run`) runs a program on a plant: compiled on the
embedded model, stepped on any other.
"""

from __future__ import annotations

from .dual import DualInputLoop, DualInputResult, run_dual_input
from .plan import PlannedReference
from .program import FEEDBACKS, BoundLoop, LoopProgram, ProgramLog, bind
from .run import run_loop
from .single import ClosedLoopResult, SingleInputLoop, run_single_input

__all__ = [
    "FEEDBACKS",
    "BoundLoop",
    "ClosedLoopResult",
    "DualInputLoop",
    "DualInputResult",
    "LoopProgram",
    "PlannedReference",
    "ProgramLog",
    "SingleInputLoop",
    "bind",
    "run_dual_input",
    "run_loop",
    "run_single_input",
]
