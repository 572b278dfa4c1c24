"""Step experiments on the crash model (thesis section 2.2-2.3).

For one input at a time, steps of several sizes are added at an operating
point tau on top of the original inputs; the normalised step response is

    s_ij(t) = (a_h,ij(t) - a_h,0(t)) / Delta_i,        t >= tau_j,

low-passed without phase shift (Butterworth, ``sosfiltfilt``), and averaged
over the step sizes. The spread of the single-size responses about their mean
measures how linear the crash model is at that point. A negative inflator step
that would make phi_in negative is clipped at zero, reported, and left out of
the mean (its applied size is not the nominal one).

The inputs are described by channel objects: :class:`InflatorChannel` adds
kg/s to phi_in; :class:`VentChannel` adds a fraction of the original vent
area to A_v.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, sosfiltfilt

from ..crash.actuators import ActuatorParams, actuate, plant_actuators
from ..errors import ParameterError, Problem, raise_problems
from ..parallel import thread_map
from ..plant import Plant, SimulationResult
from ..signals import InputSchedule

__all__ = [
    "Channel",
    "InflatorChannel",
    "OperatingPointResponse",
    "StepDesign",
    "StepExperiments",
    "Superposition",
    "VentChannel",
    "lowpass",
    "run_step_experiments",
    "superposition_check",
]

FloatArray = NDArray[np.float64]
Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class InflatorChannel:
    """Steps in the inflator mass flow, Delta in kg/s."""

    name: str = "inflator"
    unit: str = "kg/s"
    default_horizons_s: tuple[tuple[float, float], ...] = ((0.070, 0.098), (0.080, 0.097))
    expected_sign: ClassVar[float] = -1.0
    """More gas, more pressure, more deceleration: the head's acceleration (forward positive) falls."""

    def perturb(
        self, phi: FloatArray, vent: FloatArray, t: FloatArray, tau: float, delta: float, *, vent_ref: float
    ) -> tuple[FloatArray, FloatArray, float]:
        """Inputs with the step added; returns (phi, vent, clipped fraction of the step)."""
        del vent_ref
        on = t >= tau - 1e-12
        raw = phi + np.where(on, delta, 0.0)
        new = np.maximum(raw, 0.0)
        lost = float(np.max(np.abs(new - raw)[on])) / abs(delta) if np.any(on) else 0.0
        return new, vent, lost


@dataclass(frozen=True)
class VentChannel:
    """Steps in the vent area, Delta as a fraction of the original vent area."""

    name: str = "vent"
    unit: str = "fraction of A_v,0"
    default_horizons_s: tuple[tuple[float, float], ...] = ((0.080, 0.098),)
    expected_sign: ClassVar[float] = 1.0
    """A larger vent, less pressure, less deceleration: the head's acceleration rises."""

    def perturb(
        self, phi: FloatArray, vent: FloatArray, t: FloatArray, tau: float, delta: float, *, vent_ref: float
    ) -> tuple[FloatArray, FloatArray, float]:
        """Inputs with the step added; returns (phi, vent, clipped fraction of the step)."""
        on = t >= tau - 1e-12
        raw = vent + np.where(on, delta * vent_ref, 0.0)
        new = np.maximum(raw, 0.0)
        lost = float(np.max(np.abs(new - raw)[on])) / abs(delta * vent_ref) if np.any(on) else 0.0
        return phi, new, lost


Channel = InflatorChannel | VentChannel


@dataclass(frozen=True, kw_only=True)
class StepDesign:
    """Which steps, where, and how the responses are treated.

    Attributes
    ----------
    step_sizes : tuple of float
        Positive step sizes (channel units); their negatives are added when
        ``negative`` is set.
    operating_points_s : tuple of float
        Step instants tau [s].
    negative : bool
        Also apply the negative steps.
    horizon_s : float
        End of the response window for operating points without an entry in
        ``horizons_s`` [s].
    horizons_s : tuple of (tau, end) pairs, optional
        Per-point horizon ends [s]; the channel's defaults when None.
    filter_hz : float
        Cut-off of the zero-phase Butterworth low-pass [Hz]; 0 for none.
    filter_order : int
        Order of that filter (applied forward and backward).
    """

    step_sizes: tuple[float, ...] = (0.06, 0.08, 0.10, 0.12)
    operating_points_s: tuple[float, ...] = (0.040, 0.050, 0.060, 0.070, 0.080)
    negative: bool = True
    horizon_s: float = 0.090
    horizons_s: tuple[tuple[float, float], ...] | None = None
    filter_hz: float = 1000.0
    filter_order: int = 2

    def __post_init__(self) -> None:
        problems: list[Problem] = []
        if not self.step_sizes or any(not (math.isfinite(d) and d > 0) for d in self.step_sizes):
            problems.append(("step_sizes", self.step_sizes, "one or more finite numbers > 0"))
        if not self.operating_points_s or any(not (math.isfinite(t) and t > 0) for t in self.operating_points_s):
            problems.append(("operating_points_s", self.operating_points_s, "one or more finite times > 0 [s]"))
        if not (math.isfinite(self.horizon_s) and self.horizon_s > 0):
            problems.append(("horizon_s", self.horizon_s, "a finite time > 0 [s]"))
        if not (math.isfinite(self.filter_hz) and self.filter_hz >= 0):
            problems.append(("filter_hz", self.filter_hz, "a finite number >= 0 (0: no filter) [Hz]"))
        if isinstance(self.filter_order, bool) or not isinstance(self.filter_order, int) or self.filter_order < 1:
            problems.append(("filter_order", self.filter_order, "an integer >= 1"))
        raise_problems("step_design", problems)

    def signed_steps(self) -> tuple[float, ...]:
        """The step sizes, then their negatives if requested."""
        return tuple(self.step_sizes) + (tuple(-d for d in self.step_sizes) if self.negative else ())

    def horizon_for(self, tau: float, channel: Channel) -> float:
        """End of the response window at operating point ``tau`` [s]."""
        table = self.horizons_s if self.horizons_s is not None else channel.default_horizons_s
        for t0, end in table:
            if abs(t0 - tau) < 1e-9:
                return end
        return self.horizon_s


def lowpass(signal: FloatArray, dt: float, cutoff_hz: float, order: int = 2) -> FloatArray:
    """Zero-phase Butterworth low-pass (``sosfiltfilt``); unchanged for cutoff 0.

    Parameters
    ----------
    signal : ndarray, shape (n,)
        The samples (any unit).
    dt : float
        Sample interval [s].
    cutoff_hz : float
        Corner frequency [Hz]; 0 for no filter.
    order : int
        Butterworth order (applied forward and backward, so twice the attenuation).

    Returns
    -------
    ndarray, shape (n,)
        The filtered samples, without phase shift.

    Raises
    ------
    ParameterError
        A cutoff at or above the Nyquist frequency.
    """
    if cutoff_hz <= 0.0:
        return signal
    nyquist = 0.5 / dt
    if cutoff_hz >= nyquist:
        raise ParameterError(f"filter_hz = {cutoff_hz!r}: must be below the Nyquist frequency {nyquist:g} Hz")
    sos = butter(order, cutoff_hz, btype="low", fs=1.0 / dt, output="sos")
    return np.asarray(sosfiltfilt(sos, signal), dtype=float)


@dataclass(frozen=True, eq=False)
class OperatingPointResponse:
    """Normalised step responses at one operating point.

    Attributes
    ----------
    tau_s, horizon_s : float
        Step instant and end of the window [s].
    time_s : ndarray, shape (n,)
        Times of the window, from tau [s].
    step_sizes : ndarray, shape (k,)
        Signed step sizes (channel units).
    responses : ndarray, shape (k, n)
        Filtered normalised responses s_ij, one row per step size.
    used : ndarray of bool, shape (k,)
        Rows in the mean (not clipped).
    clipped : tuple of float
        Step sizes that were clipped at zero input.
    mean : ndarray, shape (n,)
        Mean over the used rows: the operating point's step response.
    """

    tau_s: float
    horizon_s: float
    time_s: FloatArray
    step_sizes: FloatArray
    responses: FloatArray
    used: NDArray[np.bool_]
    clipped: tuple[float, ...]
    mean: FloatArray

    @property
    def linearity_spread_percent(self) -> float:
        """Largest deviation of a used single-size response from the mean, % of the mean's peak."""
        peak = float(np.max(np.abs(self.mean)))
        if peak == 0.0:
            return math.inf
        dev = np.abs(self.responses[self.used] - self.mean[None, :])
        return float(100.0 * np.max(dev) / peak)


@dataclass(frozen=True, eq=False)
class StepExperiments:
    """All step experiments of one channel.

    Attributes
    ----------
    channel : Channel
        The perturbed input.
    design : StepDesign
        The experiment design.
    baseline : SimulationResult
        The unperturbed run.
    points : tuple of OperatingPointResponse
        One per operating point.
    inputs : dict
        (tau, delta) -> the perturbed input of that run (channel units:
        kg/s or m^2), for the figures.
    raw_accel : dict
        (tau, delta) -> measured head acceleration of that run [m/s^2].
    """

    channel: Channel
    design: StepDesign
    baseline: SimulationResult
    points: tuple[OperatingPointResponse, ...]
    inputs: dict[tuple[float, float], FloatArray] = field(repr=False)
    raw_accel: dict[tuple[float, float], FloatArray] = field(repr=False)

    @property
    def dt_s(self) -> float:
        """Sample time [s]."""
        return self.baseline.dt_s


def _schedule(t: FloatArray, phi: FloatArray, vent: FloatArray) -> InputSchedule:
    return InputSchedule(time_s=t, inflator_kg_per_s=phi, vent_area_m2=vent, interpolation="hold")


def _run_all(
    model: Plant,
    schedules: Sequence[InputSchedule],
    seeds: Sequence[int],
    workers: int | None,
    progress: Progress | None,
) -> list[SimulationResult]:
    def one(k: int) -> SimulationResult:
        return model.simulate(schedules[k], seed=seeds[k])

    return thread_map(one, range(len(schedules)), workers=workers, progress=progress)


def contact_end(baseline: SimulationResult) -> float | None:
    """When the baseline's head leaves the bag [s] (:func:`~active_airbag.evaluation.summarize`'s contact end).

    None where the plant does not report the bag's force on the head, or the head never meets the bag.
    """
    from ..evaluation import summarize
    from ..signals import Output

    if not np.all(np.isfinite(baseline.output(Output.BAG_FORCE))):
        return None
    return summarize(baseline).contact_end_s


def window_end(design: StepDesign, tau: float, channel: Channel, contact_end_s: float | None) -> float:
    """End of the response window at ``tau`` [s]: the design's horizon, but never past the head's contact.

    Once the head has left the bag in the baseline the bag is slack (a fabric bag does not pull): neither
    input reaches the head any more, and a step's response there is the bag catching the head again or
    not at all, which no linear model describes. A window that would run past that instant ends there.
    """
    horizon = design.horizon_for(tau, channel)
    if contact_end_s is not None and tau < contact_end_s < horizon:
        return contact_end_s
    return horizon


MIN_WINDOW_SAMPLES = 21
"""Samples a response window needs for the Hankel realization: 2 x (order 8 + 2) + 1."""


def fitting_points(
    model: Plant, design: StepDesign, channel: Channel, baseline: SimulationResult
) -> tuple[StepDesign, tuple[str, ...]]:
    """``design`` less the operating points whose window is too short on this crash, and a note for each.

    On a crash whose head leaves the bag early (a short, hard pulse) the
    last operating points' windows end before they hold
    :data:`MIN_WINDOW_SAMPLES` samples: the input no longer reaches the
    head there. The design path identifies at the others instead of
    refusing the crash. Where none fits, ``design`` is returned unchanged
    (its identification then says why it cannot run).
    """
    released = contact_end(baseline)
    dt = model.info.control_dt_s
    keep, notes = [], []
    for tau in design.operating_points_s:
        window = window_end(design, tau, channel, released)
        if round((window - tau) / dt) + 1 >= MIN_WINDOW_SAMPLES:
            keep.append(tau)
        else:
            notes.append(f"{tau * 1e3:g} ms: left out, the head leaves the bag at {window * 1e3:g} ms")
    if not keep or not notes:
        return design, ()
    return replace(design, operating_points_s=tuple(keep)), tuple(notes)


def _check_points(model: Plant, design: StepDesign, channel: Channel, contact_end_s: float | None) -> None:
    end = float(model.instants()[-1])
    dt = model.info.control_dt_s
    for tau in design.operating_points_s:
        if not (0.0 < tau < end):
            raise ParameterError(
                f"operating point tau = {tau * 1e3:g} ms lies outside the crash run (0, {end * 1e3:g}) ms"
            )
        horizon = design.horizon_for(tau, channel)
        if horizon > end:
            raise ParameterError(f"horizon {horizon * 1e3:g} ms at tau = {tau * 1e3:g} ms ends after the run")
        window = window_end(design, tau, channel, contact_end_s)
        samples = round((window - tau) / dt) + 1
        if samples < MIN_WINDOW_SAMPLES:
            ended = "" if window == horizon else f" (the head leaves the bag at {window * 1e3:g} ms)"
            raise ParameterError(
                f"horizon {window * 1e3:g} ms at tau = {tau * 1e3:g} ms gives {samples} samples{ended}; "
                "the Hankel realization needs at least 21 (2 x (order 8 + 2) + 1)"
            )


def _through_actuator(
    actuators: ActuatorParams,
    channel: Channel,
    phi0: FloatArray,
    vent0: FloatArray,
    t: FloatArray,
    tau: float,
    delta: float,
) -> tuple[FloatArray, FloatArray]:
    """The original inputs plus the step as ``actuators`` deliver it around the operating point from ``tau``.

    The actuators stand at the original inputs at ``tau`` and carry them; the
    step (``delta`` in kg/s or m^2) is added to their command. What reaches
    the bag is the original input plus the difference the step makes to the
    actuators' output (:func:`~active_airbag.crash.actuators.actuate`, with
    and without it): the actuators' small-signal response there, with their
    lag, delay, rate limit and stroke, and their clipping at zero around the
    operating point (a negative inflator step from a flow near zero cannot
    take gas back).
    """
    on = t >= tau - 1e-12
    k0 = int(np.argmax(on))
    dt = float(t[1] - t[0])
    p = actuators.vector(dt)
    phi0, vent0 = np.ascontiguousarray(phi0, dtype=float), np.ascontiguousarray(vent0, dtype=float)
    step = np.where(on, delta, 0.0)
    inflator = isinstance(channel, InflatorChannel)
    outputs = []
    for phi_cmd, vent_cmd in ((phi0, vent0), (phi0 + step, vent0) if inflator else (phi0, vent0 + step)):
        phi, vent = np.empty_like(phi0), np.empty_like(vent0)
        actuate(p, phi_cmd, vent_cmd, phi0, vent0, k0, dt, phi, vent)
        outputs.append((phi, vent))
    (base_phi, base_vent), (phi, vent) = outputs
    if inflator:
        return np.maximum(phi0 + (phi - base_phi), 0.0), vent0
    return phi0, np.maximum(vent0 + (vent - base_vent), 0.0)


def _point_response(
    tau: float,
    design: StepDesign,
    channel: Channel,
    raw: dict[tuple[float, float], FloatArray],
    lost: dict[tuple[float, float], float],
    base: SimulationResult,
    steps: FloatArray,
    contact_end_s: float | None,
) -> OperatingPointResponse:
    """The normalised, filtered step responses at ``tau`` [s] and their mean over the steps not clipped."""
    t, dt, a0 = base.time_s, base.dt_s, base.sensor_head_accel_mps2
    horizon = window_end(design, tau, channel, contact_end_s)
    k0 = round(tau / dt)
    k1 = round(horizon / dt) + 1
    rows = []
    used = []
    for delta in steps:
        diff = (raw[(tau, float(delta))] - a0) / delta
        diff = np.where(t >= tau - 1e-12, diff, 0.0)
        rows.append(lowpass(diff, dt, design.filter_hz, design.filter_order)[k0:k1])
        used.append(lost[(tau, float(delta))] < 1e-9)
    responses = np.asarray(rows)
    used_mask = np.asarray(used, dtype=bool)
    if not np.any(used_mask):
        raise ParameterError(f"every step at tau = {tau * 1e3:g} ms was clipped at zero input; use positive steps")
    return OperatingPointResponse(
        tau_s=float(tau),
        horizon_s=float(horizon),
        time_s=t[k0:k1],
        step_sizes=steps,
        responses=responses,
        used=used_mask,
        clipped=tuple(float(d) for d, u in zip(steps, used_mask, strict=True) if not u),
        mean=responses[used_mask].mean(axis=0),
    )


StepKey = tuple[float, float]
"""A step run's operating point [s] and signed step size (channel units)."""


def _step_inputs(
    model: Plant, channel: Channel, design: StepDesign, base: SimulationResult
) -> tuple[list[StepKey], list[InputSchedule], dict[StepKey, float], dict[StepKey, FloatArray]]:
    """Every step run's key, input tables, the share of its step the input's limits cut off, and the stepped
    input as it reaches the bag (through the plant's finite actuators where it has them)."""
    t = base.time_s
    phi0, vent0 = base.inflator_kg_per_s, base.vent_area_m2
    vent_ref = model.info.vent_reference_m2
    keys: list[StepKey] = []
    schedules: list[InputSchedule] = []
    lost: dict[StepKey, float] = {}
    inputs: dict[StepKey, FloatArray] = {}
    actuators = plant_actuators(model)
    for tau in design.operating_points_s:
        for delta in design.signed_steps():
            phi, vent, frac = channel.perturb(phi0, vent0, t, tau, delta, vent_ref=vent_ref)
            if actuators is not None and not actuators.ideal:  # the step as the actuator delivers it
                size = delta * (1.0 if isinstance(channel, InflatorChannel) else vent_ref)
                phi, vent = _through_actuator(actuators, channel, phi0, vent0, t, tau, size)
            keys.append((tau, delta))
            schedules.append(_schedule(t, phi, vent))
            lost[(tau, delta)] = frac
            inputs[(tau, delta)] = phi if isinstance(channel, InflatorChannel) else vent
    return keys, schedules, lost, inputs


def run_step_experiments(
    model: Plant,
    channel: Channel,
    design: StepDesign | None = None,
    *,
    workers: int | None = None,
    progress: Progress | None = None,
    baseline: SimulationResult | None = None,
) -> StepExperiments:
    """Run every step of ``design`` on ``model`` for one input channel.

    With finite actuators in the plant's scenario (``[actuators]``,
    :mod:`active_airbag.crash.actuators`) each step reaches the bag as the
    actuators deliver it around the operating point (they stand at the
    original inputs and the step is added to their command), so that the
    identified models, and the margins designed on them, hold the
    actuator's dynamics. Runs are independent and go to a thread pool
    (:mod:`active_airbag.parallel`; the compiled model releases the GIL);
    each gets its own noise seed (scenario seed + run number + 1).

    Parameters
    ----------
    model : Plant
        The plant, run as a black box with the perturbed input tables.
    channel : Channel
        The perturbed input (steps in kg/s for the inflator, as a fraction
        of the original vent area for the vent).
    design : StepDesign, optional
        Operating points [s], step sizes and the response window; the
        defaults (thesis section 2.3) when omitted.
    workers : int, optional
        Threads for the runs; one per available core by default.
    progress : callable(done, total), optional
        Called after each run.
    baseline : SimulationResult, optional
        The unperturbed run, when already at hand.

    Returns
    -------
    StepExperiments
        Per operating point, the responses to each step normalised by it, their mean and spread; each
        window ends at the design's horizon or where the baseline's head leaves the bag, whichever is
        first (:func:`window_end`).
    """
    design = design or StepDesign()
    _check_points(model, design, channel, None)
    base = baseline if baseline is not None else model.simulate()
    released = contact_end(base)
    _check_points(model, design, channel, released)
    keys, schedules, lost, inputs = _step_inputs(model, channel, design, base)
    seed0 = model.info.seed
    runs = _run_all(model, schedules, [seed0 + k + 1 for k in range(len(keys))], workers, progress)
    raw = {key: run.sensor_head_accel_mps2 for key, run in zip(keys, runs, strict=True)}
    steps = np.asarray(design.signed_steps())
    points = [
        _point_response(float(tau), design, channel, raw, lost, base, np.asarray(steps), released)
        for tau in design.operating_points_s
    ]
    return StepExperiments(
        channel=channel, design=design, baseline=base, points=tuple(points), inputs=inputs, raw_accel=raw
    )


@dataclass(frozen=True, eq=False)
class Superposition:
    """Superposition of an inflator step and a vent step (thesis chapter 4).

    Attributes
    ----------
    time_s : ndarray
        Time [s].
    inflator_only, vent_only, joint : ndarray
        Changes of the head acceleration from the baseline [m/s^2].
    error_percent : float
        Largest |joint - (inflator_only + vent_only)|, % of the larger of
        the separate responses' peaks.
    """

    time_s: FloatArray
    inflator_only: FloatArray
    vent_only: FloatArray
    joint: FloatArray
    error_percent: float


def superposition_check(
    model: Plant,
    *,
    inflator_step_kg_per_s: float = 0.05,
    inflator_tau_s: float = 0.040,
    vent_step_fraction: float = 0.1575,
    vent_tau_s: float = 0.050,
    end_s: float = 0.090,
    baseline: SimulationResult | None = None,
) -> Superposition:
    """Apply the two steps alone and together; compare the joint response with the sum.

    The thesis's superposition check (its chapter 4; SPEC section 4): a
    linear plant's response to both steps is the sum of its responses to
    each, so the two channels can be designed apart.

    Parameters
    ----------
    model : Plant
        The plant.
    inflator_step_kg_per_s, inflator_tau_s : float
        The inflator step [kg/s] and its instant [s].
    vent_step_fraction, vent_tau_s : float
        The vent step, as a fraction of the original vent area [-], and its
        instant [s].
    end_s : float
        End of the compared window [s].
    baseline : SimulationResult, optional
        The unperturbed run, when already at hand.

    Returns
    -------
    Superposition
        The three head-acceleration responses [m/s^2] and the largest
        difference between the joint response and the sum, in percent of the
        larger single response's peak.
    """
    base = baseline if baseline is not None else model.simulate()
    t = base.time_s
    phi0, vent0 = base.inflator_kg_per_s, base.vent_area_m2
    ref = model.info.vent_reference_m2
    phi1, _, _ = InflatorChannel().perturb(phi0, vent0, t, inflator_tau_s, inflator_step_kg_per_s, vent_ref=ref)
    _, vent2, _ = VentChannel().perturb(phi0, vent0, t, vent_tau_s, vent_step_fraction, vent_ref=ref)
    runs = _run_all(
        model,
        [_schedule(t, phi1, vent0), _schedule(t, phi0, vent2), _schedule(t, phi1, vent2)],
        [1, 2, 3],
        None,
        None,
    )
    a0 = base.head_accel_mps2
    d1, d2, d12 = (r.head_accel_mps2 - a0 for r in runs)
    keep = t <= end_s + 1e-12
    scale = max(float(np.max(np.abs(d1[keep]))), float(np.max(np.abs(d2[keep]))))
    err = float(np.max(np.abs(d12 - d1 - d2)[keep])) / scale * 100.0 if scale > 0 else math.inf
    return Superposition(time_s=t, inflator_only=d1, vent_only=d2, joint=d12, error_percent=err)
