"""Where the reference comes from: the whole crash known (the oracle), or the first milliseconds of it (causal).

The thesis designs the reference from the whole crash pulse, which a car
learns only afterwards ("the first few milliseconds of a crash are crucial to
determine the correct reference signal"). Two strategy objects give a
:class:`~active_airbag.reference.ReferenceProfile` for a crash:

* :class:`OracleReference`: :func:`~active_airbag.reference.design_reference`
  on the conventional run of the real crash (every sample of the pulse, the
  head's real state at t_c): the upper bound of what a reference can know;
* :class:`CausalReference`: what a car could do. Its **information set** is
  the crash sensor (the vehicle's acceleration, samples up to the decision
  time only), the seat sensors (occupant class and seat position, i.e. the
  occupant preset and the seat of the scenario) and the car's own restraint
  model (the embedded model of the car, its belt, bag and inflator). At the
  decision time t_d it estimates the crash (:class:`BarrierPulseFit`: the car's
  barrier pulse family fitted to the sensor's samples so far, which gives the
  severity: impact speed, delta-v and the pulse's time course), predicts the
  conventional crash of this occupant in this seat with that pulse, and
  designs the reference on the prediction. It repeats at every update
  (``update_interval_s``) up to ``last_update_s`` (t_c by default) while the
  estimate changes by more than ``change_tolerance``; the reference of an
  update holds from its time on, so the reference before an update never
  depends on samples after it (tested by changing the pulse after t_d).

Where the design starts control at head-bag contact, both detect it with
:class:`~active_airbag.reference.contact.PressureContactDetector`: the oracle
on the real crash's bag pressure, the causal reference on its predicted crash's.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from ..crash.pulse import BarrierPulse
from ..errors import ParameterError
from ..injury import hic36
from .contact import PressureContactDetector
from .design import ReferenceDesign, ReferenceProfile, design_reference

if TYPE_CHECKING:
    from ..crash.model import CrashModel
    from ..plant import SimulationResult

__all__ = [
    "BarrierPulseFit",
    "CausalReference",
    "CausalUpdate",
    "CrashPrediction",
    "OracleReference",
    "ReferenceSource",
    "compose_updates",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class BarrierPulseFit:
    """Crash estimator: the car's barrier pulse family fitted to the crash sensor's samples so far.

    The car knows its own front structure (the scenario's
    :class:`~active_airbag.crash.pulse.BarrierPulse`, or the default one
    when the scenario's pulse is of another kind); the fit finds the impact
    speed whose pulse matches the measured vehicle acceleration up to the
    decision time in the least-squares sense (bounded, several starts). An
    offset or an unknown obstacle shows as an apparent speed of the same
    early pulse.

    Attributes
    ----------
    min_speed_mps, max_speed_mps : float
        The speeds considered [m/s].
    """

    min_speed_mps: float = 3.0
    max_speed_mps: float = 40.0

    def estimate(self, time_s: FloatArray, accel_mps2: FloatArray, structure: BarrierPulse) -> BarrierPulse:
        """The pulse of ``structure`` at the speed that best explains the samples (t <= the last one given)."""
        t = np.asarray(time_s, dtype=float)
        a = np.asarray(accel_mps2, dtype=float)
        if t.size < 3:
            raise ParameterError("crash estimate: needs at least three crash-sensor samples")
        dt = float(t[1] - t[0])
        end = float(t[-1])

        def residual(z: FloatArray) -> FloatArray:
            pulse = dataclasses.replace(structure, impact_speed_mps=float(z[0])).sample(dt, end)
            return np.interp(t, pulse.time_s, pulse.accel_mps2) - a

        best = None
        for start in np.linspace(self.min_speed_mps + 1.0, self.max_speed_mps - 1.0, 5):
            sol = least_squares(
                residual, x0=[start], bounds=([self.min_speed_mps], [self.max_speed_mps]), xtol=1e-10, ftol=1e-12
            )
            if best is None or sol.cost < best.cost:
                best = sol
        assert best is not None
        return dataclasses.replace(structure, impact_speed_mps=float(best.x[0]))


@dataclass(frozen=True, eq=False)
class CrashPrediction:
    """One update of a causal design: when, the crash estimated then, the car's model of it and its conventional run.

    Attributes
    ----------
    time_s : float
        The update's time t_u [s]; only sensor samples up to it were used.
    pulse : BarrierPulse
        The estimated crash pulse.
    model : CrashModel
        The car's model with that pulse (this occupant in this seat).
    conventional : SimulationResult
        Its conventional airbag's run.
    """

    time_s: float
    pulse: BarrierPulse
    model: CrashModel
    conventional: SimulationResult


@dataclass(frozen=True)
class CausalUpdate:
    """One design of a causal reference: when, what the crash was estimated to be, the plateau."""

    time_s: float
    impact_speed_mps: float
    plateau_mps2: float
    limited_by: str


@dataclass(frozen=True, kw_only=True)
class OracleReference:
    """The reference designed on the real crash (every sample of its pulse): the upper bound."""

    design: ReferenceDesign = field(default_factory=ReferenceDesign)
    detector: PressureContactDetector = field(default_factory=PressureContactDetector)
    name: str = "oracle"

    def reference(self, model: CrashModel, conventional: SimulationResult) -> ReferenceProfile:
        """:func:`design_reference` on the conventional run (contact detected on its bag pressure, if asked)."""
        contact = self.detector.detect(model, conventional) if self.design.start_at_contact else None
        return design_reference(conventional, self.design, contact_s=contact)


@dataclass(frozen=True, kw_only=True)
class CausalReference:
    """The reference designed online from the crash sensor's first milliseconds (module docstring).

    Attributes
    ----------
    decision_time_s : float
        t_d, the first design [s] (15-25 ms in practice).
    update_interval_s : float
        Time between updates [s].
    last_update_s : float or None
        The last update [s]; the design's t_c when None.
    change_tolerance : float
        Relative change of the estimated speed that triggers a new design.
    estimator : BarrierPulseFit
    design : ReferenceDesign
    detector : PressureContactDetector
        Where ``design.start_at_contact``: the contact detected on the
        predicted crash's bag pressure against the predicted free bag's.
    """

    decision_time_s: float = 0.020
    update_interval_s: float = 0.005
    last_update_s: float | None = None
    change_tolerance: float = 0.02
    estimator: BarrierPulseFit = field(default_factory=BarrierPulseFit)
    design: ReferenceDesign = field(default_factory=ReferenceDesign)
    detector: PressureContactDetector = field(default_factory=PressureContactDetector)
    name: str = "causal"

    def __post_init__(self) -> None:
        last = self.design.control_start_s if self.last_update_s is None else self.last_update_s
        if not (math.isfinite(self.decision_time_s) and 0.0 < self.decision_time_s <= last):
            raise ParameterError(
                f"decision_time_s = {self.decision_time_s!r}: must be a time in (0, {last!r}] s (the last update)"
            )
        if not (math.isfinite(self.update_interval_s) and self.update_interval_s > 0.0):
            raise ParameterError(f"update_interval_s = {self.update_interval_s!r}: must be a time > 0 s")
        if not (math.isfinite(self.change_tolerance) and self.change_tolerance >= 0.0):
            raise ParameterError(f"change_tolerance = {self.change_tolerance!r}: must be a number >= 0")

    def update_times(self) -> FloatArray:
        """The instants at which the reference may be redesigned [s]."""
        last = self.design.control_start_s if self.last_update_s is None else self.last_update_s
        count = math.floor((last - self.decision_time_s) / self.update_interval_s + 1e-9) + 1
        return np.asarray(self.decision_time_s + self.update_interval_s * np.arange(count), dtype=float)

    def reference(self, model: CrashModel, conventional: SimulationResult) -> ReferenceProfile:
        """The causal reference of the crash whose crash sensor ``conventional`` recorded (its vehicle channel)."""
        return self.design_online(model, conventional.time_s, conventional.vehicle.accel_mps2)[0]

    def design_on(self, model: CrashModel, predicted: SimulationResult) -> ReferenceProfile:
        """The reference of one update: designed on a predicted crash (contact on its bag pressure, if asked)."""
        contact = self.detector.detect(model, predicted) if self.design.start_at_contact else None
        return design_reference(predicted, self.design, contact_s=contact)

    def predictions(
        self, model: CrashModel, sensor_time_s: FloatArray, sensor_accel_mps2: FloatArray
    ) -> tuple[CrashPrediction, ...]:
        """The crash predicted at every update where the estimate changed, from the sensor samples up to it.

        Only ``sensor_accel_mps2[sensor_time_s <= t_u]`` reaches the
        prediction of the update at t_u.
        """
        from ..crash.model import CrashModel as _Model

        scenario = model.scenario
        structure = scenario.pulse if isinstance(scenario.pulse, BarrierPulse) else BarrierPulse()
        t_sensor = np.asarray(sensor_time_s, dtype=float)
        a_sensor = np.asarray(sensor_accel_mps2, dtype=float)
        out: list[CrashPrediction] = []
        for t_u in self.update_times():
            seen = t_sensor <= t_u + 1e-12
            estimate = self.estimator.estimate(t_sensor[seen], a_sensor[seen], structure)
            if out and abs(estimate.impact_speed_mps - out[-1].pulse.impact_speed_mps) <= (
                self.change_tolerance * out[-1].pulse.impact_speed_mps
            ):
                continue  # the estimate holds: keep the design
            car = _Model(dataclasses.replace(scenario, pulse=estimate))
            out.append(CrashPrediction(float(t_u), estimate, car, car.simulate()))
        return tuple(out)

    def design_online(
        self, model: CrashModel, sensor_time_s: FloatArray, sensor_accel_mps2: FloatArray
    ) -> tuple[ReferenceProfile, tuple[CausalUpdate, ...]]:
        """Design at every update from the sensor samples up to it; the composed reference and the updates.

        Only ``sensor_accel_mps2[sensor_time_s <= t_u]`` reaches the design of
        the update at t_u (:meth:`predictions`).
        """
        pieces: list[tuple[float, ReferenceProfile]] = []
        updates: list[CausalUpdate] = []
        for p in self.predictions(model, sensor_time_s, sensor_accel_mps2):
            profile = self.design_on(p.model, p.conventional)
            pieces.append((p.time_s, profile))
            updates.append(CausalUpdate(p.time_s, p.pulse.impact_speed_mps, profile.plateau_mps2, profile.limited_by))
        return compose_updates(pieces), tuple(updates)


def compose_updates(pieces: list[tuple[float, ReferenceProfile]]) -> ReferenceProfile:
    """Each design's reference (and plan) from its update time on (the first's also before it); the last's figures.

    Plans are composed the same way where every design has one; otherwise the result carries none.
    """
    t = pieces[-1][1].time_s
    accel = _held_from_updates(t, [(t_u, p.accel_mps2) for t_u, p in pieces])
    plan, plans = None, [(t_u, p.plan) for t_u, p in pieces if p.plan is not None]
    if len(plans) == len(pieces):
        plan = dataclasses.replace(
            plans[-1][1],
            inflator_kg_per_s=_held_from_updates(t, [(t_u, q.inflator_kg_per_s) for t_u, q in plans]),
            vent_area_m2=_held_from_updates(t, [(t_u, q.vent_area_m2) for t_u, q in plans]),
            evaluations=sum(q.evaluations for _, q in plans),
        )
    return dataclasses.replace(pieces[-1][1], accel_mps2=accel, hic36=hic36(t, accel).value, plan=plan)


def _held_from_updates(t: FloatArray, values: list[tuple[float, FloatArray]]) -> FloatArray:
    """The first update's values, then each later update's from its time on."""
    out = values[0][1].copy()
    for t_u, v in values[1:]:
        later = t >= t_u - 1e-12
        out[later] = v[later]
    return out


ReferenceSource = OracleReference | CausalReference
"""Where a controlled crash's reference comes from."""
