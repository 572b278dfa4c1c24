"""The compiled integrator of :class:`~active_airbag.crash.pulse.BarrierPulse`.

Kept apart from :mod:`active_airbag.crash.pulse` so that reading a CSV pulse
does not import numba.
"""

from __future__ import annotations

import math

import numpy as np

from .._compile import compiled

__all__ = ["barrier_deceleration"]


@compiled()
def barrier_deceleration(
    speed: float,
    mass: float,
    rail_force: float,
    rail_crush: float,
    engine_crush: float,
    engine_stiffness: float,
    rate_damping: float,
    restitution: float,
    dt: float,
    n: int,
) -> np.ndarray:  # pragma: no cover - compiled
    """Vehicle acceleration [m/s^2] at t = i dt, i < n, against a rigid barrier.

    Loading (crush x growing): F = F_rail(x) + k_e max(x - x_e, 0) +
    c v min(x / x_r, 1), with F_rail rising linearly to ``rail_force`` at
    ``rail_crush`` and decaying after it as exp(-(x / x_r - 1)) (the rails
    fold). At the largest crush the structure unloads elastically with the
    stiffness that returns ``restitution`` times the impact speed; the car
    leaves the barrier when the force reaches zero. Semi-implicit Euler.

    Parameters
    ----------
    speed : float
        Impact speed [m/s].
    mass : float
        Vehicle mass [kg].
    rail_force, rail_crush : float
        The front rails' peak force [N] and the crush at which they reach it [m].
    engine_crush, engine_stiffness : float
        Crush at which the engine block engages [m] and its stiffness [N/m].
    rate_damping : float
        The structure's rate damping c [N s/m], faded in over the rails' crush.
    restitution : float
        Rebound speed over impact speed [-].
    dt : float
        Sample interval [s].
    n : int
        Number of samples.
    """
    acc = np.zeros(n)
    x = 0.0
    v = speed
    loading = True
    top_x = 0.0
    top_f = 0.0
    unload_k = 0.0
    per_crush = 1.0 / rail_crush  # products, not divisions, in the loop: each step waits on the last
    per_mass = -1.0 / mass
    for i in range(n):
        if loading:
            r = x * per_crush
            if r <= 1.0:
                static = rail_force * r
            else:
                static = rail_force * math.exp(-(r - 1.0))
            if x > engine_crush:
                static += engine_stiffness * (x - engine_crush)
            force = static + rate_damping * v * min(r, 1.0)
        else:
            force = max(0.0, top_f - unload_k * (top_x - x))
        a = force * per_mass
        acc[i] = a
        v_new = v + a * dt
        if loading and v_new <= 0.0:
            loading = False
            top_x = x
            top_f = static
            back = restitution * speed
            unload_k = top_f * top_f / (mass * back * back) if back > 0.0 else 1e30
        v = v_new
        x += v * dt
        if not loading and force == 0.0:
            break
    return acc
