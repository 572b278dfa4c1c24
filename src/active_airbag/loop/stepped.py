"""The closed loop stepped from Python over any plant: the same blocks as the compiled kernel.

For a plant that is not the embedded model (an FMU, a plant of one's own),
the loop runs one control period at a time through the
:class:`~active_airbag.plant.Plant` protocol: the plant's measurement at
t_k (its outputs and its head sensor), :func:`~.period.loop_period` (the
very function the compiled kernel calls), :meth:`PlantRun.step` with the
inputs it returns and :func:`~.period.loop_predict`. The estimator, the
monitor and the faults therefore act on any plant; on the embedded model
the stepped and the compiled run agree to the last bit.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .._compile import compile_for
from ..errors import ParameterError
from ..plant import Measurement, RunOptions, check_command
from .period import loop_period, loop_predict
from .program import BoundLoop

if TYPE_CHECKING:
    from ..plant import Plant, SimulationResult

__all__ = ["run_stepped"]


def run_stepped(plant: Plant, bound: BoundLoop, options: RunOptions) -> SimulationResult:
    """Run the loop ``bound`` on ``plant``, one control period at a time.

    Parameters
    ----------
    plant : Plant
        Any plant.
    bound : BoundLoop
        The loop bound to this run (:func:`~.program.bind`, on the plant's
        instants for ``options``); its states and logs are filled in place.
    options : RunOptions
        End time and noise seed of the run.

    Returns
    -------
    SimulationResult
        The run, as the plant reports it.

    Raises
    ------
    ParameterError
        The plant's instants are not those the loop was bound to.
    SimulationDivergedError
        The plant diverged (with the time and the state, where it says).
    """
    run = plant.start(options)
    measurement: Measurement | None = run.measurement()
    k = 0
    t = bound.time_s
    if measurement is not None:  # on a cold cache, compiled by one process of several at a time
        compile_for(loop_period, _period_args(0, measurement, bound))
        compile_for(loop_predict, _predict_args(measurement.time_s, 0.0, bound))
    while measurement is not None:
        tk = measurement.time_s
        if k >= t.size or abs(tk - t[k]) > 1e-9 * t[1]:  # numba would read past the bound arrays otherwise
            expected = f"{t[k] * 1e3:g} ms" if k < t.size else f"none after {t[-1] * 1e3:g} ms"
            raise ParameterError(
                f"plant {plant.info.name!r}: its run's instant {k} is at {tk * 1e3:g} ms, the loop's is {expected}; "
                "the run must have the instants the loop was bound to"
            )
        u_phi, u_vent = loop_period(*_period_args(k, measurement, bound))
        measurement = run.step(check_command("phi_in", u_phi, tk), check_command("vent_area", u_vent, tk))
        if measurement is not None:
            loop_predict(*_predict_args(tk, u_vent, bound))
        k += 1
    return run.finish()


def _period_args(k: int, measurement: Measurement, bound: BoundLoop) -> tuple[Any, ...]:
    """:func:`~.period.loop_period`'s arguments at instant ``k``."""
    return (
        k,
        measurement.time_s,
        measurement.outputs,
        measurement.head_accel_mps2,
        bound.drive,
        bound.car_noise,
        bound.config,
        bound.blocks,
        bound.states,
        bound.cov,
        bound.ints,
        bound.logs,
        bound.log_ints,
    )


def _predict_args(tk: float, u_vent: float, bound: BoundLoop) -> tuple[Any, ...]:
    """:func:`~.period.loop_predict`'s arguments over the period from ``tk`` with the vent command ``u_vent``."""
    return (tk, u_vent, bound.config, bound.blocks, bound.states, bound.cov, bound.ints)
