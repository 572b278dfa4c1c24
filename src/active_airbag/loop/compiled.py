"""The closed loop compiled: the embedded crash model and the loop's period in one numba kernel.

A controlled crash stepped from Python costs one interpreter round trip per
control period (the measurement, the loop, the command, the model's step).
On the embedded model the whole run is one compiled loop instead: at every
instant the model's outputs with the inputs held over the period before,
the head sensor with its noise, :func:`~.period.loop_period` (every block of
the loop, the same function the stepped run calls), the model's RK4 over the
period with the new inputs (the scenario's substeps) and
:func:`~.period.loop_predict`. The stepped run (:mod:`.stepped`) of the same
loop on the same model gives the same numbers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .._compile import compiled
from ..crash import dynamics
from ..signals import Output
from .period import CONFIG_SLOTS, INT_SLOTS, loop_period, loop_predict
from .program import BoundLoop

if TYPE_CHECKING:
    from ..crash.model import CrashModel
    from ..plant import SimulationResult

__all__ = ["run_compiled"]

_HEAD = int(Output.HEAD_ACCEL)
_DT = CONFIG_SLOTS.index("dt")
_ESTIMATING = INT_SLOTS.index("estimating")


@compiled(nogil=True)
def _run(
    t: np.ndarray,
    x0: np.ndarray,
    model: tuple,
    limits: np.ndarray,
    substeps: int,
    noise: np.ndarray,
    loop: tuple,
    cov: np.ndarray,
    ints: np.ndarray,
    car_noise: np.ndarray,
    states: np.ndarray,
    outputs: np.ndarray,
    phi: np.ndarray,
    vent: np.ndarray,
) -> tuple[int, int]:
    """The run (module docstring); (-1, -1), or the instant and the state that left its limits."""
    p, pulse_grid, pulse_a = model
    drive, config, blocks, loop_states, logs, log_ints = loop
    n = t.shape[0]
    dt = config[_DT]
    work = np.empty((6, x0.shape[0]))
    y_work = np.empty(outputs.shape[1])
    y = np.empty(outputs.shape[1])
    dx = np.empty(x0.shape[0])
    x = x0.copy()
    for i in range(x.shape[0]):  # loops, not slice assignments: no shape checks to compile
        states[0, i] = x[i]
    held_phi, held_vent = drive[0][0], drive[1][0]
    for k in range(n):
        tk = t[k]
        dynamics.evaluate(tk, x, held_phi, held_vent, p, pulse_grid, pulse_a, dx, y)
        u_phi, u_vent = loop_period(
            k, tk, y, y[_HEAD] + noise[k], drive, car_noise, config, blocks, loop_states, cov, ints, logs, log_ints
        )
        phi[k] = u_phi
        vent[k] = u_vent
        held_phi, held_vent = u_phi, u_vent
        if k == n - 1:
            dynamics.evaluate(tk, x, held_phi, held_vent, p, pulse_grid, pulse_a, dx, outputs[k])
            break
        dynamics.advance(tk, x, dt, substeps, u_phi, u_vent, p, pulse_grid, pulse_a, outputs[k], work, y_work)
        if ints[_ESTIMATING] != 0:  # checked here too: the call's tuples cost their reference counts even idle
            loop_predict(tk, u_vent, config, blocks, loop_states, cov, ints)
        for i in range(x.shape[0]):
            states[k + 1, i] = x[i]
        bad = dynamics.check_state(x, limits)
        if bad >= 0:
            return k + 1, bad
    return -1, -1


def run_compiled(model: CrashModel, bound: BoundLoop, *, seed: int | None = None) -> SimulationResult:
    """Run the loop ``bound`` to ``model``'s instants ``bound.time_s`` on the embedded model, compiled.

    Parameters
    ----------
    model : CrashModel
        The crash.
    bound : BoundLoop
        The loop bound to this run (:func:`~.program.bind`); its states and logs are filled in place.
    seed : int, optional
        The head sensor noise's seed (:meth:`~active_airbag.crash.CrashModel.noise`).

    Returns
    -------
    SimulationResult
        The run.

    Raises
    ------
    SimulationDivergedError
        A state became NaN or left its physical range (with the time and the state).
    """
    from ..crash.model import diverged, initial_state

    t = bound.time_s
    n = t.size
    states, outputs = np.empty((n, dynamics.N_STATES)), np.empty((n, dynamics.N_OUTPUTS))
    phi, vent = np.empty(n), np.empty(n)
    noise = model.noise(n, seed)
    step, bad = _run(
        t,
        initial_state(model.scenario),
        (model.params, *model.pulse_table),
        dynamics.STATE_LIMITS,
        model.scenario.simulation.substeps,
        noise,
        (bound.drive, bound.config, bound.blocks, bound.states, bound.logs, bound.log_ints),
        bound.cov,
        bound.ints,
        bound.car_noise,
        states,
        outputs,
        phi,
        vent,
    )
    if step >= 0:
        raise diverged(float(t[step]), bad, float(states[step, bad]))
    return model.result(t, states, outputs, outputs[:, _HEAD] + noise, phi, vent)
