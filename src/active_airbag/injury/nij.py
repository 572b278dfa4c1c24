"""Neck injury criterion Nij (FMVSS 208, 49 CFR 571.208 S6.6 and S15.3.6; Eppinger et al., NHTSA 1999).

At every instant the upper-neck axial force F_z (tension positive) and the
flexion/extension moment about the occipital condyle M_y (flexion
positive, SAE J211 sign convention) are normalised by the dummy's critical
intercepts and added:

    N_ij(t) = F_z(t) / F_zc + M_y(t) / M_yc,

with F_zc the tension or the compression intercept and M_yc the flexion or
the extension intercept, chosen by the signs of F_z and M_y at that instant.
The four combinations (tension-flexion N_TF, tension-extension N_TE,
compression-flexion N_CF, compression-extension N_CE) are each evaluated
only where both signs match their name, and Nij is the largest of the four
maxima over time: the combinations are never added to each other.

The load cell of the Hybrid III measures the moment above the neck; the
moment about the condyle is M_y - D F_x, with D the condyle's offset
(0.01778 m for the 50th male, 49 CFR 572).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._validation import bounded, validate
from ..errors import ParameterError

__all__ = ["COMBINATIONS", "NijIntercepts", "NijResult", "nij"]

COMBINATIONS = ("tension-flexion", "tension-extension", "compression-flexion", "compression-extension")


@dataclass(frozen=True, kw_only=True)
class NijIntercepts:
    """Critical intercepts of Nij for one dummy (all positive magnitudes).

    Attributes
    ----------
    tension_n, compression_n : float
        F_zc in tension and in compression [N].
    flexion_nm, extension_nm : float
        M_yc in flexion and in extension [N m].
    """

    tension_n: float = bounded(low=0.0, low_open=True, doc="F_zc, tension [N]")
    compression_n: float = bounded(low=0.0, low_open=True, doc="F_zc, compression [N]")
    flexion_nm: float = bounded(low=0.0, low_open=True, doc="M_yc, flexion [N m]")
    extension_nm: float = bounded(low=0.0, low_open=True, doc="M_yc, extension [N m]")

    def __post_init__(self) -> None:
        validate(self, "nij_intercepts")


@dataclass(frozen=True)
class NijResult:
    """Nij of a run.

    Attributes
    ----------
    value : float
        The largest of the four combinations' maxima [-].
    combination : str
        Which one (one of :data:`COMBINATIONS`).
    time_s : float
        When it occurs [s].
    maxima : dict of str to float
        The maximum of each combination (0 where its signs never occur).
    """

    value: float
    combination: str
    time_s: float
    maxima: dict[str, float]


def nij(
    time_s: ArrayLike,
    axial_force_n: ArrayLike,
    moment_nm: ArrayLike,
    intercepts: NijIntercepts,
    *,
    shear_force_n: ArrayLike | None = None,
    condyle_offset_m: float = 0.0,
) -> NijResult:
    """Nij of upper-neck load histories (see the module docstring).

    Parameters
    ----------
    time_s : array_like, shape (n,)
        Sample times [s].
    axial_force_n : array_like, shape (n,)
        F_z, tension positive [N].
    moment_nm : array_like, shape (n,)
        M_y at the load cell (or at the condyle when ``condyle_offset_m`` is
        0), flexion positive [N m].
    intercepts : NijIntercepts
        The dummy's critical values.
    shear_force_n : array_like, shape (n,), optional
        F_x [N], for the moment transfer to the condyle.
    condyle_offset_m : float
        D in M_OC = M_y - D F_x [m].

    Returns
    -------
    NijResult
    """
    t = np.asarray(time_s, dtype=float)
    fz = np.asarray(axial_force_n, dtype=float)
    my = np.asarray(moment_nm, dtype=float)
    if not (t.ndim == 1 and t.shape == fz.shape == my.shape and t.size >= 1):
        raise ParameterError(
            f"nij: time, force and moment must be 1-D of equal length, got {t.shape}, {fz.shape}, {my.shape}"
        )
    if condyle_offset_m:
        if shear_force_n is None:
            raise ParameterError("nij: condyle_offset_m needs shear_force_n (M_OC = M_y - D F_x)")
        fx = np.asarray(shear_force_n, dtype=float)
        if fx.shape != t.shape:
            raise ParameterError(f"nij: shear_force_n has shape {fx.shape}, expected {t.shape}")
        my = my - condyle_offset_m * fx
    if not (np.isfinite(fz).all() and np.isfinite(my).all()):
        raise ParameterError("nij: force and moment must be finite")
    c = intercepts
    tension, flexion = fz >= 0.0, my >= 0.0
    # every sample in its own combination: F_z / F_zc + M_y / M_yc with the critical values of its signs
    # (F_z / -F_zc is -F_z / F_zc exactly, so each combination's values are those of its formula)
    values = fz / np.where(tension, c.tension_n, -c.compression_n) + my / np.where(
        flexion, c.flexion_nm, -c.extension_nm
    )
    combination = np.where(tension, 0, 2) + np.where(flexion, 0, 1)  # the index in COMBINATIONS
    maxima: dict[str, float] = {}
    best, best_name, best_k = -1.0, COMBINATIONS[0], 0
    for index, name in enumerate(COMBINATIONS):
        where = combination == index
        if not where.any():
            maxima[name] = 0.0
            continue
        masked = np.where(where, values, -np.inf)
        k = int(np.argmax(masked))
        maxima[name] = float(masked[k])
        if maxima[name] > best:
            best, best_name, best_k = maxima[name], name, k
    return NijResult(value=max(best, 0.0), combination=best_name, time_s=float(t[best_k]), maxima=maxima)
