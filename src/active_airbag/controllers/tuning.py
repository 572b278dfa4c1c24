"""Setting the controller gain for a bandwidth, and a tuner for the criteria.

``gain_for_bandwidth`` finds |k| so that the mean highest 0 dB crossing of
C P_j over the operating-point models equals the target (bisection on log k;
the crossing grows with k). ``tune`` searches f_i (and optionally f_lpf and
beta) on a grid, sets k for each candidate from a range of target bandwidths,
and keeps the candidate that meets every criterion on every model with the
largest mean bandwidth; when none meets them all, the one with the fewest
misses (then the smallest violation) and the list of what it misses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import control
import numpy as np

from .._json import finite_or_none as num
from ..errors import ParameterError
from .loopshaping import (
    FREQUENCIES_HZ,
    DesignCriteria,
    LoopMargins,
    LoopShapingController,
    _crossings,
    bandwidth_hz,
    grid_margins,
    loop_margins,
)
from .sampled import sampled_loop_margins, sampled_plant_response

__all__ = ["ControllerDesign", "design_sign", "evaluate_design", "gain_for_bandwidth", "plant_sign", "tune"]


def plant_sign(plants: Sequence[control.StateSpace]) -> float:
    """Sign of the plants' static gain (all must agree)."""
    signs = {float(np.sign(np.real(control.dcgain(p)))) for p in plants}
    signs.discard(0.0)
    if len(signs) != 1:
        raise ParameterError(
            f"the operating-point models disagree in sign ({sorted(signs)}); one controller cannot fit"
        )
    return signs.pop()


def design_sign(gains: Sequence[float], expected: float) -> float:
    """The sign one controller is designed for over models of static gains ``gains``.

    ``expected`` (the input's physical sign,
    :attr:`~active_airbag.sysid.InflatorChannel.expected_sign`) where any
    model has it, else the sign most models share; models of the other sign
    (or of zero gain) are left out of the design.
    """
    signs = [float(np.sign(g)) for g in gains]
    if expected in signs:
        return expected
    nonzero = [s for s in signs if s != 0.0]
    return 1.0 if nonzero.count(1.0) >= nonzero.count(-1.0) else -1.0


def _plant_responses(plants: Sequence[control.StateSpace]) -> list[np.ndarray]:
    """P(j 2 pi f) on the grid, from each plant's transfer-function polynomials (fast, exact)."""
    s = 2j * np.pi * FREQUENCIES_HZ
    out = []
    for p in plants:
        tf = control.ss2tf(p)
        num, den = np.squeeze(tf.num[0][0]), np.squeeze(tf.den[0][0])
        out.append(np.polyval(np.atleast_1d(num), s) / np.polyval(np.atleast_1d(den), s))
    return out


def _bandwidth(loop: np.ndarray) -> float:
    """:func:`~.loopshaping.bandwidth_hz` of a loop's response on the grid [Hz]."""
    mag = np.abs(loop)
    return bandwidth_hz(_crossings(FREQUENCIES_HZ, mag), above_one_at_top=bool(mag[-1] > 1.0))


def _mean_bandwidth(structure: LoopShapingController, responses: Sequence[np.ndarray], gain: float) -> float:
    c = structure.with_gain(gain).frequency_response(FREQUENCIES_HZ)
    return float(np.mean([_bandwidth(c * h) for h in responses]))


def gain_for_bandwidth(
    structure: LoopShapingController,
    plants: Sequence[control.StateSpace],
    target_hz: float,
    *,
    nyquist_hz: float | None = None,
    responses: Sequence[np.ndarray] | None = None,
) -> float:
    """Signed gain k giving a mean bandwidth ``target_hz`` over ``plants``.

    Parameters
    ----------
    structure : LoopShapingController
        f_i, f_lpf and beta of the controller; its gain is replaced.
    plants : sequence of StateSpace
        The operating points' models.
    target_hz : float
        The mean bandwidth (highest 0 dB crossing of |C P|) to reach [Hz].
    nyquist_hz : float, optional
        The control rate's Nyquist frequency [Hz], which the target must stay below.
    responses : sequence of ndarray, optional
        The plants' frequency responses on ``FREQUENCIES_HZ`` when already computed.

    Returns
    -------
    float
        k, signed like the plants [input unit per m/s^2].

    Raises
    ------
    ParameterError
        If the target is not below the Nyquist frequency of the control rate,
        or cannot be reached.
    """
    if not (math.isfinite(target_hz) and target_hz > 0):
        raise ParameterError(f"target bandwidth {target_hz!r}: must be a finite number > 0 [Hz]")
    if nyquist_hz is not None and target_hz >= nyquist_hz:
        raise ParameterError(
            f"target bandwidth {target_hz:g} Hz: must be below the Nyquist frequency "
            f"{nyquist_hz:g} Hz of the control rate"
        )
    sign = plant_sign(plants)
    responses = _plant_responses(plants) if responses is None else responses
    lo, hi = 1e-8, 1e3
    if _mean_bandwidth(structure, responses, sign * hi) < target_hz:
        raise ParameterError(f"target bandwidth {target_hz:g} Hz cannot be reached with this controller structure")
    for _ in range(80):
        mid = math.sqrt(lo * hi)
        if _mean_bandwidth(structure, responses, sign * mid) < target_hz:
            lo = mid
        else:
            hi = mid
        if hi / lo < 1.0 + 1e-4:
            break
    return sign * math.sqrt(lo * hi)


@dataclass(frozen=True, eq=False)
class ControllerDesign:
    """A controller and its loops on every operating-point model.

    Attributes
    ----------
    controller : LoopShapingController
    margins : tuple of LoopMargins
        One per model, in the models' order.
    taus_s : tuple of float
        The models' operating points [s].
    criteria : DesignCriteria
    discrete_margins : tuple of LoopMargins
        The same loops sampled as they run (:func:`~active_airbag.controllers.sampled_loop_margins`),
        one per model; empty when not evaluated.
    labels : tuple of str
        A name per model (a model set over the envelope: occupant, speed, operating point); the
        operating point by default.
    left_out : tuple of str
        Models the design was not made on, each with why (an operating point whose gain has the
        other sign: the input does not act on the head there as on the others); listed first in
        ``unmet``.
    """

    controller: LoopShapingController
    margins: tuple[LoopMargins, ...]
    taus_s: tuple[float, ...]
    criteria: DesignCriteria
    discrete_margins: tuple[LoopMargins, ...] = ()
    labels: tuple[str, ...] = ()
    left_out: tuple[str, ...] = ()

    def _names(self) -> tuple[str, ...]:
        return self.labels or tuple(f"{tau * 1e3:g} ms" for tau in self.taus_s)

    @property
    def unmet(self) -> list[str]:
        """Every criterion missed, with its operating point; misses of the sampled loop marked so."""
        names = self._names()
        out = list(self.left_out)
        out += [f"{n}: {u}" for n, m in zip(names, self.margins, strict=True) for u in m.unmet(self.criteria)]
        out += [
            f"{n}, sampled loop: {u}"
            for n, m in zip(names, self.discrete_margins, strict=False)
            for u in m.unmet(self.criteria)
        ]
        return out

    @property
    def mean_bandwidth_hz(self) -> float:
        """Mean bandwidth of the models' loops that cross over [Hz] (nan if none does)."""
        crossing = [m.bandwidth_hz for m in self.margins if m.crosses_over]
        return float(np.mean(crossing)) if crossing else math.nan

    def to_json(self) -> dict[str, object]:
        """The ``airbag design --json`` entry of one input."""

        c = self.controller
        names = self._names() if self.labels else (None,) * len(self.taus_s)
        return {
            "k": c.gain,
            "f_i_hz": c.integrator_hz,
            "f_lpf_hz": c.lowpass_hz,
            "beta": c.lowpass_damping,
            "margins": [_margins_json(tau, m, n) for tau, m, n in zip(self.taus_s, self.margins, names, strict=True)],
            "discrete_margins": [
                _margins_json(tau, m, n) for tau, m, n in zip(self.taus_s, self.discrete_margins, names, strict=False)
            ],
            "left_out": list(self.left_out),
            "unmet": self.unmet,
        }


def _margins_json(tau: float, m: LoopMargins, label: str | None = None) -> dict[str, object]:
    return {
        **({"model": label} if label else {}),
        "tau_ms": round(tau * 1e3, 3),
        "stable": m.stable,
        "gain_margin": num(m.gain_margin),
        "gain_reduction_margin": num(m.gain_reduction_margin),
        "conditionally_stable": m.conditionally_stable,
        "phase_margin_deg": num(m.phase_margin_deg),
        "sensitivity_peak_db": num(m.sensitivity_peak_db),
        "s_max_below_30hz_db": num(m.s_max_below_low_db),
        "bandwidth_hz": num(m.bandwidth_hz),
        "crossings_hz": [round(f, 3) for f in m.crossings_hz],
    }


def evaluate_design(
    controller: LoopShapingController,
    plants: Sequence[control.StateSpace],
    taus_s: Sequence[float],
    criteria: DesignCriteria | None = None,
    *,
    sampled_plants: Sequence[control.StateSpace] | None = None,
) -> ControllerDesign:
    """Margins of ``controller`` on every plant (and on every sampled plant, when given).

    Parameters
    ----------
    controller : LoopShapingController
        The controller C(s).
    plants : sequence of control.StateSpace
        Continuous-time loop models, one per operating point.
    taus_s : sequence of float
        Their operating points [s].
    criteria : DesignCriteria, optional
        The criteria the margins are judged by; the defaults when omitted.
    sampled_plants : sequence of control.StateSpace, optional
        The same models discrete at the control period, for the sampled
        loop's margins (:func:`~active_airbag.controllers.sampled_loop_margins`).

    Returns
    -------
    ControllerDesign
    """
    crit = criteria or DesignCriteria()
    c = controller.transfer_function()
    return ControllerDesign(
        controller=controller,
        margins=tuple(loop_margins(c, p, criteria=crit) for p in plants),
        taus_s=tuple(taus_s),
        criteria=crit,
        discrete_margins=tuple(sampled_loop_margins(controller, p, criteria=crit) for p in sampled_plants or ()),
    )


def _violation(design: ControllerDesign) -> tuple[int, float]:
    crit = design.criteria
    total = 0.0
    for m in (*design.margins, *design.discrete_margins):
        total += (
            max(0.0, crit.min_gain_margin - m.gain_margin)
            + max(0.0, crit.min_gain_margin * m.gain_reduction_margin - 1.0)
            + max(0.0, crit.min_phase_margin_deg - m.phase_margin_deg) / 10
        )
        total += max(0.0, m.sensitivity_peak_db - crit.max_sensitivity_db)
        total += max(0.0, m.s_max_below_low_db - crit.max_low_frequency_sensitivity_db)
        total += 0.0 if m.stable else 100.0
        total += 0.0 if m.crosses_over else NO_CROSSOVER_PENALTY
    return len(design.unmet), total


def _loop_key(loops: Sequence[np.ndarray], frequencies_hz: np.ndarray, crit: DesignCriteria) -> tuple[int, float]:
    """Misses and their size for the margins (:func:`~.loopshaping.grid_margins`: PM at every gain crossing, the
    increase and reduction gain margins), the |S| peak and |S| below the low-frequency limit, from loop
    responses on ``frequencies_hz``."""
    low = frequencies_hz <= crit.low_frequency_hz
    misses, size = 0, 0.0
    for loop in loops:
        grid = grid_margins(frequencies_hz, loop)
        s_db = -20 * np.log10(np.abs(1 + loop))
        pm, gm, reduction = grid.phase_margin_deg, grid.gain_margin, grid.gain_reduction_margin
        for bad, amount in (
            (not grid.crossings_hz, NO_CROSSOVER_PENALTY),  # |L| never reaches 1 on the grid: the loop does nothing
            (pm < crit.min_phase_margin_deg, (crit.min_phase_margin_deg - pm) / 10.0),
            (gm < crit.min_gain_margin, crit.min_gain_margin - gm),
            (reduction > 1.0 / crit.min_gain_margin, crit.min_gain_margin * reduction - 1.0),
            (np.max(s_db) > crit.max_sensitivity_db, np.max(s_db) - crit.max_sensitivity_db),
            (
                np.max(s_db[low]) > crit.max_low_frequency_sensitivity_db,
                np.max(s_db[low]) - crit.max_low_frequency_sensitivity_db,
            ),
        ):
            if bad:
                misses += 1
                size += float(amount)
    return misses, size


@dataclass(frozen=True, eq=False)
class _Sampled:
    """The sampled plants' responses on the grid below their Nyquist frequency, and the sampled loops on it."""

    dt_s: float
    frequencies_hz: np.ndarray
    responses: list[np.ndarray]

    @classmethod
    def of(cls, plants: Sequence[control.StateSpace]) -> _Sampled:
        dt = float(plants[0].dt)
        f = FREQUENCIES_HZ[FREQUENCIES_HZ < 0.5 / dt]
        return cls(dt, f, [sampled_plant_response(p, f) for p in plants])

    def loops(self, controller: LoopShapingController) -> list[np.ndarray]:
        from .discrete import DiscreteController, NoAntiWindup

        discrete = DiscreteController(
            controller, self.dt_s, u_min=-math.inf, u_max=math.inf, anti_windup=NoAntiWindup()
        )
        c = discrete.frequency_response(self.frequencies_hz)
        return [c * h for h in self.responses]


def _quick_key(
    controller: LoopShapingController,
    responses: Sequence[np.ndarray],
    crit: DesignCriteria,
    sampled: _Sampled | None = None,
) -> tuple[int, float, float]:
    """Ranking of a candidate from the loops' frequency responses on the grid (continuous, and sampled if given).

    The chosen candidates are then checked exactly with :func:`loop_margins`
    and :func:`sampled_loop_margins`.
    """
    c = controller.frequency_response(FREQUENCIES_HZ)
    loops = [c * h for h in responses]
    misses, size = _loop_key(loops, FREQUENCIES_HZ, crit)
    if sampled is not None:
        more, extra = _loop_key(sampled.loops(controller), sampled.frequencies_hz, crit)
        misses, size = misses + more, size + extra
    return misses, size, -float(np.mean([_bandwidth(loop) for loop in loops]))


NO_CROSSOVER_PENALTY = 100.0
"""What a loop without a gain crossover costs the tuner (as much as an unstable one): a gain so small that the
loop does nothing must not win by missing the sensitivity bounds by less than a working loop does."""

LOW_BANDWIDTHS_HZ = (20.0, 30.0, 50.0, 80.0)
"""Target bandwidths [Hz] tried when none of the usual ones is stable on every model (a slow actuator)."""

EXACT_CHECKS = 16
"""Candidates the tuner checks exactly at most (best by the grid first)."""

REFINE_EVALUATIONS = 60
"""Grid-key evaluations of the tuner's Nelder-Mead search at most."""


def _refine(
    start: LoopShapingController,
    responses: Sequence[np.ndarray],
    crit: DesignCriteria,
    sampled: _Sampled | None,
    nyquist_hz: float | None,
) -> LoopShapingController | None:
    """Nelder-Mead from ``start`` over (log|k|, log f_i, log f_lpf, beta) on the grid key's misses and violation.

    None when it finds nothing better on the grid key than ``start``.
    """
    from scipy.optimize import minimize

    sign = math.copysign(1.0, start.gain)
    top = 0.45 * nyquist_hz if nyquist_hz else 5000.0

    def controller(z: np.ndarray) -> LoopShapingController:
        return replace(
            start,
            gain=sign * math.exp(float(np.clip(z[0], -20.0, 7.0))),
            integrator_hz=float(np.clip(math.exp(z[1]), 2.0, 500.0)),
            lowpass_hz=float(np.clip(math.exp(z[2]), 100.0, top)),
            lowpass_damping=float(np.clip(z[3], 0.3, 1.5)),
        )

    def cost(z: np.ndarray) -> float:
        misses, size, neg_bw = _quick_key(controller(z), responses, crit, sampled)
        return 100.0 * misses + size + 1e-4 * neg_bw

    z0 = np.array(
        [math.log(abs(start.gain)), math.log(start.integrator_hz), math.log(start.lowpass_hz), start.lowpass_damping]
    )
    result = minimize(cost, z0, method="Nelder-Mead", options={"maxfev": REFINE_EVALUATIONS, "fatol": 1e-4})
    if not result.fun < cost(z0) - 1e-9:
        return None  # no better on the grid: not worth the exact check
    return controller(result.x)


def _largest_stable_gain(
    base: LoopShapingController, plants: Sequence[control.StateSpace], taus_s: Sequence[float], crit: DesignCriteria
) -> LoopShapingController | None:
    """``base`` at half the largest gain that keeps every model's loop stable (bisection in log k), or None."""

    def stable(k: float) -> bool:
        design = evaluate_design(base.with_gain(k), plants, taus_s, crit)
        return all(m.stable for m in design.margins)

    sign = plant_sign(plants)
    lo, hi = -6.0, 2.0  # log10 |k|
    if not stable(sign * 10.0**lo):
        return None
    if stable(sign * 10.0**hi):
        return base.with_gain(sign * 10.0**hi)
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(sign * 10.0**mid) else (lo, mid)
    return base.with_gain(0.5 * sign * 10.0**lo)


def tune(
    structure: LoopShapingController,
    plants: Sequence[control.StateSpace],
    taus_s: Sequence[float],
    *,
    criteria: DesignCriteria | None = None,
    integrator_hz: Sequence[float] = (20.0, 30.0, 40.0, 50.0, 60.0, 80.0, 100.0),
    bandwidths_hz: Sequence[float] = (120.0, 150.0, 200.0, 250.0, 300.0),
    lowpass_hz: Sequence[float] | None = None,
    lowpass_damping: Sequence[float] | None = None,
    nyquist_hz: float | None = None,
    sampled_plants: Sequence[control.StateSpace] | None = None,
    labels: Sequence[str] | None = None,
    refine: bool = True,
) -> ControllerDesign:
    """Search f_i, the bandwidth (hence k) and optionally f_lpf, beta (see module docstring); always an answer.

    Candidates are ranked on the grid; the best are checked exactly, with
    fallbacks where none reaches a target bandwidth or none is stable on
    every model (a plant with a slow actuator in it: lower bandwidths, then
    half each f_i's largest stable gain); where the best still misses a
    criterion, ``refine`` polishes it by Nelder-Mead (SciPy) and keeps the
    result where it is better exactly. With ``sampled_plants`` (the same
    models, discrete at the control period) the criteria count on the
    sampled loop as well (:func:`~active_airbag.controllers.sampled_loop_margins`,
    50 ms per model, for the chosen design). ``labels`` name the models in
    the design's ``unmet`` and JSON.

    Parameters
    ----------
    structure : LoopShapingController
        The controller's form (thesis section 3.2: PI times a second-order
        low-pass); its low-pass f_lpf [Hz] and damping beta [-] are kept
        where ``lowpass_hz`` and ``lowpass_damping`` are not given, its gain
        is replaced.
    plants : sequence of control.StateSpace
        Continuous-time models of the input-to-head-acceleration loop, one
        per operating point (m/s^2 per kg/s for the inflator, per vent
        fraction for the vent).
    taus_s : sequence of float
        The models' operating points [s].
    criteria : DesignCriteria, optional
        The smallest gain and phase margins, the largest sensitivity |S| and
        the largest |S| below f_low asked for (thesis section 3.2); the
        defaults when omitted.
    integrator_hz : sequence of float
        Grid of integrator frequencies f_i [Hz].
    bandwidths_hz : sequence of float
        Grid of target bandwidths [Hz]; each sets the gain k by
        :func:`gain_for_bandwidth` (the mean over the models).
    lowpass_hz, lowpass_damping : sequence of float, optional
        Grids of low-pass frequencies f_lpf [Hz] and damping ratios beta [-].
    nyquist_hz : float, optional
        Nyquist frequency of the control period [Hz]: target bandwidths must
        lie below it, and the refinement keeps f_lpf below 0.45 times it.
    sampled_plants : sequence of control.StateSpace, optional
        The same models discretised at the control period (see above).
    labels : sequence of str, optional
        A name per model.
    refine : bool
        Polish a design that misses a criterion by Nelder-Mead (see above).

    Returns
    -------
    ControllerDesign
        The chosen controller with its continuous (and, with
        ``sampled_plants``, sampled) margins on every model and the criteria
        it misses.
    """
    grids, crit = (integrator_hz, lowpass_hz, lowpass_damping), criteria or DesignCriteria()
    names = tuple(labels) if labels is not None else ()
    search = _Search.of(structure, plants, taus_s, crit, grids, nyquist_hz, sampled_plants, names)
    best = search.best(bandwidths_hz)
    return search.refined(best) if refine and best.unmet else best


Ranked = list[tuple[tuple[int, float, float], LoopShapingController]]
"""Candidates with their grid key (:func:`_quick_key`), best first."""

Keyed = tuple[ControllerDesign, tuple[float, ...]]
"""A design evaluated exactly and its rank: (unstable loops, misses, violation, -mean bandwidth)."""


def _better(best: Keyed | None, other: Keyed) -> Keyed:
    """The better ranked of two exact checks (the first where they tie)."""
    return other if best is None or other[1] < best[1] else best


def _full_key(design: ControllerDesign) -> tuple[float, ...]:
    """A design's rank with its continuous and sampled loops, both exact."""
    misses, size = _violation(design)
    return (sum(not m.stable for m in design.margins), misses, size, -design.mean_bandwidth_hz)


@dataclass(frozen=True)
class _Search:
    """:func:`tune`'s search over one structure and one model set.

    Candidates are ranked on the grid (:func:`_quick_key`); the best are then
    evaluated exactly (until four stable ones are seen) and the best of those
    by instability, misses, violation and bandwidth is kept. Where no
    candidate reaches any target bandwidth, gains on a logarithmic sweep are
    the candidates instead; where none of the best is stable on every model,
    the lower target bandwidths :data:`LOW_BANDWIDTHS_HZ` are tried, and
    failing those each f_i's candidate is half its largest gain that keeps
    every loop stable (a 6 dB gain margin at least). With sampled models the
    sampled loop counts by its grid key in the ranking and among the best by
    the grid, and exactly for the chosen design. :meth:`refined` searches
    log k, log f_i, log f_lpf and beta by Nelder-Mead from the chosen design,
    minimising the grid key's misses and violation.
    """

    plants: Sequence[control.StateSpace]
    taus_s: Sequence[float]
    crit: DesignCriteria
    bases: tuple[LoopShapingController, ...]
    nyquist_hz: float | None
    sampled_plants: Sequence[control.StateSpace] | None
    names: tuple[str, ...]
    responses: list[np.ndarray]
    sampled: _Sampled | None

    @classmethod
    def of(
        cls,
        structure: LoopShapingController,
        plants: Sequence[control.StateSpace],
        taus_s: Sequence[float],
        crit: DesignCriteria,
        grids: tuple[Sequence[float], Sequence[float] | None, Sequence[float] | None],
        nyquist_hz: float | None,
        sampled_plants: Sequence[control.StateSpace] | None,
        names: tuple[str, ...],
    ) -> _Search:
        """The search over ``structure`` with each (f_i, f_lpf, beta) of ``grids`` (f_lpf and beta the
        structure's where None) on ``plants`` at ``taus_s``, named ``names``."""
        integrator_hz, lowpass_hz, lowpass_damping = grids
        bases = tuple(
            replace(structure, integrator_hz=f_i, lowpass_hz=f_lpf, lowpass_damping=beta)
            for f_lpf in lowpass_hz or (structure.lowpass_hz,)
            for beta in lowpass_damping or (structure.lowpass_damping,)
            for f_i in integrator_hz
        )
        sampled = _Sampled.of(sampled_plants) if sampled_plants else None
        return cls(plants, taus_s, crit, bases, nyquist_hz, sampled_plants, names, _plant_responses(plants), sampled)

    def at_bandwidths(self, targets: Sequence[float]) -> Ranked:
        """Every base with the gain of each target bandwidth it can reach, ranked."""
        found = []
        for base in self.bases:
            for bw in targets:
                try:
                    k = gain_for_bandwidth(base, self.plants, bw, nyquist_hz=self.nyquist_hz, responses=self.responses)
                except ParameterError:
                    continue
                cand = base.with_gain(k)
                found.append((_quick_key(cand, self.responses, self.crit, self.sampled), cand))
        return sorted(found, key=lambda item: item[0])

    def gain_sweep(self) -> Ranked:
        """Every base with gains on a logarithmic sweep of the plants' sign, ranked."""
        sign = plant_sign(self.plants)
        swept = [base.with_gain(float(k)) for base in self.bases for k in sign * np.logspace(-6, 2, 33)]
        keyed = ((_quick_key(c, self.responses, self.crit, self.sampled), c) for c in swept)
        return sorted(keyed, key=lambda item: item[0])

    def exact(self, cand: LoopShapingController) -> Keyed:
        """``cand`` evaluated exactly on the continuous models, the sampled loop by its grid key."""
        design = replace(evaluate_design(cand, self.plants, self.taus_s, self.crit), labels=self.names)
        misses, size = _violation(design)
        if self.sampled is not None:  # the sampled loop by its grid key here; exactly for the chosen design
            more, extra = _loop_key(self.sampled.loops(cand), self.sampled.frequencies_hz, self.crit)
            misses, size = misses + more, size + extra
        unstable = sum(not m.stable for m in design.margins)
        return design, (unstable, misses, size, -design.mean_bandwidth_hz)  # an unstable loop is never first

    def best(self, bandwidths_hz: Sequence[float]) -> ControllerDesign:
        """The best candidate by the exact checks and the fallbacks (the class docstring), sampled margins exact."""
        ranked = self.at_bandwidths(bandwidths_hz)
        if not ranked:  # no bandwidth reachable: a gain sweep, so that the tuner still answers
            ranked = self.gain_sweep()
        best: Keyed | None = None
        stable_seen = 0
        for _, cand in ranked[:EXACT_CHECKS]:  # the best by the grid, exactly, until four stable ones are seen
            keyed = self.exact(cand)
            best = _better(best, keyed)
            stable_seen += keyed[1][0] == 0
            if stable_seen >= 4:
                break
        if stable_seen == 0:  # every target bandwidth destabilises some model (a slow actuator): lower ones
            for _, cand in self.at_bandwidths(LOW_BANDWIDTHS_HZ)[:EXACT_CHECKS]:
                best = _better(best, self.exact(cand))
        if best is not None and best[1][0] > 0:  # still none stable: the largest stable gain of each f_i
            for base in self.bases:
                stable_cand = _largest_stable_gain(base, self.plants, self.taus_s, self.crit)
                if stable_cand is not None:
                    best = _better(best, self.exact(stable_cand))
        assert best is not None
        return self.with_sampled(best[0])

    def with_sampled(self, design: ControllerDesign) -> ControllerDesign:
        """``design`` with its sampled loops' margins, exactly (where there are sampled models)."""
        if not self.sampled_plants:
            return design
        margins = tuple(sampled_loop_margins(design.controller, p, criteria=self.crit) for p in self.sampled_plants)
        return replace(design, discrete_margins=margins)

    def refined(self, best: ControllerDesign) -> ControllerDesign:
        """``best`` polished by Nelder-Mead, where that is better exactly (continuous and sampled loops)."""
        found = _refine(best.controller, self.responses, self.crit, self.sampled, self.nyquist_hz)
        if found is None:
            return best
        refined = self.with_sampled(self.exact(found)[0])
        return refined if _full_key(refined) < _full_key(best) else best
