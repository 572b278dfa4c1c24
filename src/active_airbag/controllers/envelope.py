"""Controllers across the envelope: each input's models for every occupant at a few speeds, and one design for all.

The thesis's controllers are tuned on the models of one occupant in one
crash and its recommendations ask whether "the models are different for
various vehicle and crash characteristics". :func:`design_envelope`
identifies the inflator's and the vent's models (five operating points each)
for every occupant preset at 40, 56 and 64 km/h on the base scenario's car,
compares them (the spread of order, natural frequency, damping and gain),
and tunes **one** controller per input on the union of the models (the tuner
of :mod:`active_airbag.controllers.tuning`, which always answers: where no
candidate meets every criterion on every model, the best compromise and what
it misses). Beside it, the base's own design (tuned on the base's models
only) is evaluated on the same set, so the numbers say whether one
controller suffices and what the base's controller misses elsewhere.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import cast

import control
import numpy as np

from ..crash.occupants import OCCUPANTS, with_occupant
from ..crash.pulse import AnalyticPulse, BarrierPulse
from ..crash.scenario import Scenario
from ..errors import ParameterError
from ..sysid import IdentifiedModel, InflatorChannel, VentChannel
from ..sysid.summary import to_continuous
from .loopshaping import DesignCriteria, LoopShapingController
from .tuning import ControllerDesign, design_sign, evaluate_design, tune

_SIGNS = {"inflator": InflatorChannel.expected_sign, "vent": VentChannel.expected_sign}
"""Each input's physical sign, which a model set's design keeps where any model has it."""

__all__ = [
    "ENVELOPE_SPEEDS_KMH",
    "EnvelopeCase",
    "EnvelopeDesign",
    "ModelSet",
    "design_envelope",
    "envelope_cases",
]

ENVELOPE_SPEEDS_KMH = (40.0, 56.0, 64.0)
"""Impact speeds of the model set [km/h]: mild, the thesis's, severe."""


@dataclass(frozen=True)
class EnvelopeCase:
    """One crash of the model set: an occupant preset at an impact speed, seated mid track."""

    occupant: str
    impact_speed_kmh: float

    @property
    def label(self) -> str:
        """How the case names its models."""
        return f"{self.occupant} {self.impact_speed_kmh:g} km/h"

    def scenario(self, base: Scenario) -> Scenario:
        """``base`` with this occupant (kept in the same car) at this speed."""
        if not isinstance(base.pulse, (BarrierPulse, AnalyticPulse)):
            raise ParameterError(
                f"the envelope's speeds need a barrier or analytic pulse; the base {base.name!r} has "
                f"{type(base.pulse).__name__}"
            )
        s = with_occupant(base, self.occupant)
        return dataclasses.replace(s, pulse=dataclasses.replace(s.pulse, impact_speed_mps=self.impact_speed_kmh / 3.6))


def envelope_cases(
    occupants: Sequence[str] | None = None, speeds_kmh: Sequence[float] = ENVELOPE_SPEEDS_KMH
) -> tuple[EnvelopeCase, ...]:
    """Every occupant preset (by default) at every speed."""
    return tuple(EnvelopeCase(o, float(v)) for o in (occupants or tuple(OCCUPANTS)) for v in speeds_kmh)


MIN_FIT_PERCENT = 50.0
"""A model that explains less of its data than this (NRMSE fit) does not enter the design [%]."""


@dataclass(frozen=True, eq=False)
class ModelSet:
    """One input's models over the envelope, named ``"<case> <tau> ms"``, and those left out.

    A model is left out when it explains less than :data:`MIN_FIT_PERCENT`
    of its step responses, or when its static gain has the sign opposite to
    the input's effect at most other points (at such a point the input does
    not yet reach the head: a small occupant before bag contact); ``excluded``
    says which and why.
    """

    name: str
    labels: tuple[str, ...]
    models: tuple[IdentifiedModel, ...]
    excluded: tuple[tuple[str, str], ...] = ()
    occupants: tuple[str, ...] = ()

    def subset(self, occupant: str) -> ModelSet:
        """The models of one occupant class."""
        keep = [i for i, o in enumerate(self.occupants) if o == occupant]
        return ModelSet(
            name=self.name,
            labels=tuple(self.labels[i] for i in keep),
            models=tuple(self.models[i] for i in keep),
            occupants=tuple(self.occupants[i] for i in keep),
        )

    @classmethod
    def of(
        cls, name: str, labels: Sequence[str], models: Sequence[IdentifiedModel], occupants: Sequence[str]
    ) -> ModelSet:
        """The set of ``models`` with the unusable ones left out (see the class docstring)."""
        signs = [float(np.sign(m.summary.gain)) for m in models]
        majority = design_sign([m.summary.gain for m in models], _SIGNS.get(name, float("nan")))
        kept, left = [], []
        for label, m, sign, occupant in zip(labels, models, signs, occupants, strict=True):
            if not m.fit_percent >= MIN_FIT_PERCENT:
                left.append((label, f"fit {m.fit_percent:.0f} % < {MIN_FIT_PERCENT:g} %"))
            elif sign != majority:
                left.append((label, "its gain has the opposite sign (the input does not reach the head there)"))
            else:
                kept.append((label, m, occupant))
        if not kept:
            raise ParameterError(f"no usable {name} model over the envelope ({len(left)} left out)")
        return cls(
            name=name,
            labels=tuple(k[0] for k in kept),
            models=tuple(k[1] for k in kept),
            excluded=tuple(left),
            occupants=tuple(k[2] for k in kept),
        )

    @property
    def taus_s(self) -> tuple[float, ...]:
        """Each model's operating point [s]."""
        return tuple(m.tau_s for m in self.models)

    @functools.cached_property
    def plants(self) -> tuple[control.StateSpace, ...]:
        """The continuous-time models (the design's loops), converted once."""
        return tuple(to_continuous(m.realization.system) for m in self.models)

    @property
    def sampled(self) -> tuple[control.StateSpace, ...]:
        """The discrete models at the control period (the loops as they run)."""
        return tuple(m.realization.system for m in self.models)

    def spread(self) -> dict[str, object]:
        """The spread of the set: orders, and the range of natural frequency, damping and gain."""

        def span(values: list[float]) -> dict[str, float | None]:
            finite = [v for v in values if v is not None and np.isfinite(v)]
            if not finite:
                return {"min": None, "max": None}
            return {"min": float(min(finite)), "max": float(max(finite))}

        summaries = [m.summary for m in self.models]
        gains = [abs(s.gain) for s in summaries]
        orders = [s.order for s in summaries]
        return {
            "models": len(self.models),
            "excluded": [{"model": label, "why": why} for label, why in self.excluded],
            "orders": {str(o): orders.count(o) for o in sorted(set(orders))},
            "wn_hz": span([s.wn_hz for s in summaries if s.wn_hz is not None]),
            "zeta": span([s.zeta for s in summaries if s.zeta is not None]),
            "gain_abs": span(gains),
            "gain_ratio": float(max(gains) / min(gains)) if gains and min(gains) > 0 else None,
        }


@dataclass(frozen=True, eq=False)
class EnvelopeDesign:
    """One input's design over the envelope, beside the base's own design on the same models.

    Attributes
    ----------
    models : ModelSet
    design : ControllerDesign
        The controller tuned on the whole set (robust), its margins on every model (continuous and sampled);
        the base's own where the tuner's misses more criteria on the set.
    nominal : ControllerDesign
        The base's own design (tuned on the base's models) on the same set.
    scheduled : dict of str to ControllerDesign
        One controller per occupant class, tuned on that class's models (chosen in the car by the seat
        sensor's class, as the causal reference is); again the base's own where that misses less.
    """

    models: ModelSet
    design: ControllerDesign
    nominal: ControllerDesign
    scheduled: dict[str, ControllerDesign]

    @property
    def suffices(self) -> bool:
        """Whether the one controller meets every criterion on every model of the set."""
        return not self.design.unmet

    @property
    def scheduled_unmet(self) -> list[str]:
        """Every criterion the scheduled controllers miss, each on its class's models."""
        return [u for d in self.scheduled.values() for u in d.unmet]

    @property
    def chosen(self) -> str:
        """``"robust"`` (one controller) unless the schedule misses fewer criteria: ``"scheduled"``."""
        return "robust" if len(self.design.unmet) <= len(self.scheduled_unmet) else "scheduled"

    def to_json(self) -> dict[str, object]:
        """The ``airbag design --envelope --json`` entry of one input: the chosen design first."""
        n = self.nominal.controller
        if self.chosen == "robust":
            chosen: dict[str, object] = self.design.to_json()
        else:
            parts = {occupant: d.to_json() for occupant, d in self.scheduled.items()}
            chosen = {
                "controllers": {o: {k: p[k] for k in ("k", "f_i_hz", "f_lpf_hz", "beta")} for o, p in parts.items()},
                "margins": [m for p in parts.values() for m in cast(list[object], p["margins"])],
                "discrete_margins": [m for p in parts.values() for m in cast(list[object], p["discrete_margins"])],
                "unmet": self.scheduled_unmet,
            }
        return {
            "chosen": self.chosen,
            **chosen,
            "one_controller_suffices": self.suffices,
            "robust_unmet_count": len(self.design.unmet),
            "scheduled_unmet_count": len(self.scheduled_unmet),
            "robust": {k: v for k, v in self.design.to_json().items() if k in ("k", "f_i_hz", "f_lpf_hz", "beta")},
            "spread": self.models.spread(),
            "nominal": {
                "k": n.gain,
                "f_i_hz": n.integrator_hz,
                "f_lpf_hz": n.lowpass_hz,
                "beta": n.lowpass_damping,
                "unmet_count": len(self.nominal.unmet),
                "unstable_models": [
                    label for label, m in zip(self.models.labels, self.nominal.margins, strict=True) if not m.stable
                ],
            },
        }

    def controller_for(self, occupant: str) -> LoopShapingController:
        """The chosen design's controller for an occupant class."""
        if self.chosen == "scheduled" and occupant in self.scheduled:
            return self.scheduled[occupant].controller
        return self.design.controller


Progress = Callable[[str], None]


def _identified_sets(
    base: Scenario, cases: Sequence[EnvelopeCase], names: Sequence[str], progress: Progress | None
) -> dict[str, tuple[list[str], list[IdentifiedModel], list[str]]]:
    """Each input's models over the cases: their labels, the models and the occupants they belong to."""
    from ..crash.model import CrashModel
    from ..sysid import identify
    from .design import CHANNELS

    sets: dict[str, tuple[list[str], list[IdentifiedModel], list[str]]] = {name: ([], [], []) for name in names}
    for case in cases:
        if progress is not None:
            progress(case.label)
        model = CrashModel(case.scenario(base))
        baseline = model.simulate()
        for name in names:
            for m in identify(model, CHANNELS[name], baseline=baseline).models:
                sets[name][0].append(f"{case.label} {m.tau_s * 1e3:g} ms")
                sets[name][1].append(m)
                sets[name][2].append(case.occupant)
    return sets


def design_envelope(
    base: Scenario,
    names: Sequence[str] = ("inflator", "vent"),
    *,
    cases: Sequence[EnvelopeCase] | None = None,
    criteria: DesignCriteria | None = None,
    progress: Progress | None = None,
    nominal: dict[str, LoopShapingController] | None = None,
) -> dict[str, EnvelopeDesign]:
    """Identify each input over ``cases`` (every preset at 40, 56, 64 km/h), tune one controller on the set.

    ``nominal`` gives the base's own controllers; designed on the base (identification and tuning) when omitted.

    Parameters
    ----------
    base : Scenario
        The car and restraints whose envelope is designed for; its pulse
        must take other speeds (a barrier or analytic pulse).
    names : sequence of str
        The inputs, ``"inflator"`` and/or ``"vent"``.
    cases : sequence of EnvelopeCase, optional
        Occupant and speed of each case; every preset at 40, 56 and 64 km/h by default.
    criteria : DesignCriteria, optional
        The criteria every model's loop is held to; the defaults when omitted.
    progress : callable(done, total), optional
        Called after each case's identification.
    nominal : dict of str to LoopShapingController, optional
        The base's own controllers, to compare with.

    Returns
    -------
    dict of str to EnvelopeDesign
        Per input, the controller tuned on the whole model set with its
        margins per model, and the nominal one's on the same set.

    Raises
    ------
    ParameterError
        The base's pulse cannot take the envelope's speeds, or the models of
        an input disagree in sign (no single controller can fit them).
    """
    from ..crash.model import CrashModel
    from .design import design_inputs

    todo = tuple(cases) if cases is not None else envelope_cases()
    crit = criteria or DesignCriteria()
    sets = _identified_sets(base, todo, names, progress)
    base_model = CrashModel(base)
    if nominal is None:
        own = design_inputs(base_model, list(names), baseline=base_model.simulate())
        nominal = {name: d.design.controller for name, d in own.items()}
    nyquist = 0.5 / base_model.info.control_dt_s
    return {name: _envelope_design(ModelSet.of(name, *sets[name]), nominal[name], crit, nyquist) for name in names}


def _envelope_design(
    model_set: ModelSet, start: LoopShapingController, crit: DesignCriteria, nyquist_hz: float
) -> EnvelopeDesign:
    """One input's controller tuned on ``model_set`` (or the base's own ``start`` where that misses fewer
    criteria), the base's own on the set, and one per occupant class where the set has several."""
    structure = LoopShapingController(gain=1.0, integrator_hz=start.integrator_hz)

    def own_on(models: ModelSet) -> ControllerDesign:
        on = evaluate_design(start, models.plants, models.taus_s, crit, sampled_plants=models.sampled)
        return dataclasses.replace(on, labels=models.labels)

    def better(models: ModelSet, own: ControllerDesign | None = None) -> ControllerDesign:
        """The tuner's design on ``models``, or the base's own (``own``, there) where that misses fewer."""
        found = tune(
            structure,
            models.plants,
            models.taus_s,
            criteria=crit,
            nyquist_hz=nyquist_hz,
            sampled_plants=models.sampled,
            labels=models.labels,
        )
        own = own if own is not None else own_on(models)
        return own if len(own.unmet) < len(found.unmet) else found

    on_set = own_on(model_set)
    design = better(model_set, on_set)
    classes = tuple(dict.fromkeys(model_set.occupants))
    scheduled = {o: better(model_set.subset(o)) for o in classes} if len(classes) > 1 else {classes[0]: design}
    return EnvelopeDesign(models=model_set, design=design, nominal=on_set, scheduled=scheduled)
