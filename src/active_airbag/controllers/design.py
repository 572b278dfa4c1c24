"""From identified models to a controller per input, and models along a closed loop (the ``airbag design`` steps)."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, replace

import control
import numpy as np

from .._kept import kept
from ..errors import ParameterError
from ..plant import Plant, SimulationResult
from ..signals import InputSchedule
from ..sysid import (
    Identification,
    IdentifiedModel,
    InflatorChannel,
    VentChannel,
    identify,
    identify_point,
    to_continuous,
)
from ..sysid.experiments import Channel, StepDesign, fitting_points, run_step_experiments
from .loopshaping import DesignCriteria, LoopShapingController
from .tuning import ControllerDesign, design_sign, evaluate_design, gain_for_bandwidth, tune

__all__ = ["CHANNELS", "DEFAULT_INPUT_LIMITS", "THESIS_INTEGRATOR_HZ", "InputDesign", "design_input", "design_inputs"]

THESIS_INTEGRATOR_HZ = {"inflator": 50.0, "vent": 60.0}
"""The thesis's PI zeros f_i [Hz]."""

DEFAULT_INPUT_LIMITS = {"inflator": 4.0, "vent": 10.0}
"""Upper limits of the controlled inputs: kg/s (a little above the original
inflator's 3.3 kg/s peak) and multiples of the original vent area."""


@dataclass(frozen=True, eq=False)
class InputDesign:
    """Identification, plant models and the controller of one input."""

    identification: Identification
    plants: tuple[control.StateSpace, ...]
    design: ControllerDesign

    @property
    def channel(self) -> Channel:
        """The input."""
        return self.identification.channel

    def plants_at(self, taus_s: Sequence[float]) -> list[control.StateSpace]:
        """The design's models at the operating points ``taus_s`` (each must be one it was designed on)."""
        by_tau = dict(zip(self.design.taus_s, self.plants, strict=True))
        return [by_tau[tau] for tau in taus_s]


def design_input(
    model: Plant,
    channel: Channel,
    *,
    baseline: SimulationResult | None = None,
    identification: Identification | None = None,
    target_bandwidth_hz: float = 200.0,
    automatic_tuning: bool = True,
    criteria: DesignCriteria | None = None,
    step_design: StepDesign | None = None,
) -> InputDesign:
    """Identify ``channel`` (unless given) and design its controller.

    With ``automatic_tuning`` the tuner searches f_i and k against the criteria;
    otherwise the thesis's f_i, f_lpf 1000 Hz and beta 0.7 are kept and k is set
    for ``target_bandwidth_hz``. On the embedded model, a design with the
    default identification and criteria is kept for the process, keyed on
    every parameter of the scenario, the baseline's signals and the settings
    (identification and tuning are deterministic): asked for twice, it is
    made once, and kept on disk for later processes (:mod:`active_airbag._kept`).

    Parameters
    ----------
    model : Plant
        The crash model or another plant.
    channel : Channel
        The input to design for (inflator or vent).
    baseline : SimulationResult, optional
        The unperturbed run, when already at hand.
    identification : Identification, optional
        The input's models, when already identified.
    target_bandwidth_hz : float
        The loop bandwidth [Hz] that sets k without automatic tuning (thesis
        section 3.3); it must lie below the control period's Nyquist
        frequency.
    automatic_tuning : bool
        Search f_i and k against ``criteria`` (:func:`~active_airbag.controllers.tuning.tune`),
        on the continuous and the sampled loops.
    criteria : DesignCriteria, optional
        The margins and sensitivities asked for; the defaults when omitted.
    step_design : StepDesign, optional
        The identification's step experiments; the defaults when omitted.

    Returns
    -------
    InputDesign
        The identification, the continuous-time plant models (one per
        operating point of the identification) and the controller design
        with its margins on each.
    """
    key = _design_key(model, channel, baseline, target_bandwidth_hz, automatic_tuning)
    if key is None or identification is not None or criteria is not None or step_design is not None:
        return _design(
            model, channel, baseline, identification, target_bandwidth_hz, automatic_tuning, criteria, step_design
        )
    if key not in _DESIGNS:
        _DESIGNS[key] = kept(
            "design",
            _disk_key(model, key),
            lambda: _design(model, channel, baseline, None, target_bandwidth_hz, automatic_tuning, None, None),
        )
    return _DESIGNS[key]


_DESIGNS: dict[str, InputDesign] = {}


def _design_key(
    model: Plant, channel: Channel, baseline: SimulationResult | None, bandwidth_hz: float, tuning: bool
) -> str | None:
    """What decides a default design on the embedded model; None for other plants (their designs are not kept)."""
    from ..crash.model import CrashModel

    if type(model) is not CrashModel:
        return None
    digest = hashlib.sha256()
    if baseline is not None:
        for signal in (
            baseline.time_s,
            baseline.sensor_head_accel_mps2,
            baseline.inflator_kg_per_s,
            baseline.vent_area_m2,
        ):
            digest.update(np.ascontiguousarray(signal, dtype=float).tobytes())
    return f"{model.scenario!r}\n{channel!r}\n{bandwidth_hz!r}\n{tuning}\n{digest.hexdigest()}"


def _disk_key(model: Plant, key: str) -> bytes:
    """The key of a kept design: :func:`_design_key` and the model's numbers themselves (a pulse read from a
    file is named by its path in the scenario; its samples decide the design)."""
    from ..crash.model import CrashModel

    assert isinstance(model, CrashModel)
    digest = hashlib.sha256(key.encode())
    for array in (model.params, *model.pulse_table):
        digest.update(np.ascontiguousarray(array, dtype=float).tobytes())
    return digest.hexdigest().encode()


def acting_models(ident: Identification, channel: Channel) -> tuple[list[IdentifiedModel], tuple[str, ...]]:
    """The operating-point models one controller is designed on, and those left out with why.

    A controller has one sign: it needs every model it is designed on to
    answer its input the same way. Where the models disagree in sign (a
    crash of another car, whose head meets the bag late, or an operating
    point after the head has left the bag) those of the design's sign
    (:func:`~.tuning.design_sign`: the channel's physical sign where any
    model has it) are kept and the others left out, each named with its
    gain. The design never refuses a crash for its models' signs; what it
    left out is listed in the design's ``unmet``.
    """
    gains = [m.summary.gain for m in ident.models]
    wanted = design_sign(gains, channel.expected_sign)
    kept = [m for m, g in zip(ident.models, gains, strict=True) if np.sign(g) == wanted]
    if not kept:
        raise ParameterError(f"the {channel.name} models all have zero gain: the input does not reach the head")
    notes = tuple(
        f"{m.tau_s * 1e3:g} ms: left out, its gain {g:.4g} has the other sign than the design's"
        for m, g in zip(ident.models, gains, strict=True)
        if np.sign(g) != wanted
    )
    if wanted != channel.expected_sign:
        notes = (f"every model's gain has the sign opposite to the {channel.name}'s physical one", *notes)
    return kept, notes


def _design(
    model: Plant,
    channel: Channel,
    baseline: SimulationResult | None,
    identification: Identification | None,
    target_bandwidth_hz: float,
    automatic_tuning: bool,
    criteria: DesignCriteria | None,
    step_design: StepDesign | None,
) -> InputDesign:
    short: tuple[str, ...] = ()
    if identification is None and step_design is None:  # the default points, less those this crash cannot have
        base = baseline if baseline is not None else model.simulate()
        step_design, short = fitting_points(model, StepDesign(), channel, base)
        baseline = base
    ident = identification or identify(model, channel, step_design, baseline=baseline)
    models, left_out = acting_models(ident, channel)
    left_out = short + left_out
    plants = tuple(to_continuous(m.realization.system) for m in models)
    sampled = [m.realization.system for m in models]  # the discrete models, as the loop runs on them
    taus = [m.tau_s for m in models]
    nyquist = 0.5 / model.info.control_dt_s
    name = "inflator" if isinstance(channel, InflatorChannel) else "vent"
    structure = LoopShapingController(gain=1.0, integrator_hz=THESIS_INTEGRATOR_HZ[name])
    if automatic_tuning:
        if target_bandwidth_hz >= nyquist:
            gain_for_bandwidth(structure, plants, target_bandwidth_hz, nyquist_hz=nyquist)  # raises the clear error
        design = tune(structure, plants, taus, criteria=criteria, nyquist_hz=nyquist, sampled_plants=sampled)
    else:
        k = gain_for_bandwidth(structure, plants, target_bandwidth_hz, nyquist_hz=nyquist)
        design = evaluate_design(structure.with_gain(k), plants, taus, criteria, sampled_plants=sampled)
    design = replace(design, left_out=left_out)
    unstable = [f"{tau * 1e3:g} ms" for tau, m in zip(design.taus_s, design.margins, strict=True) if not m.stable]
    if unstable:
        c = design.controller
        raise ParameterError(
            f"the {name} controller (k = {c.gain:.4g}, f_i = {c.integrator_hz:g} Hz) makes the loop unstable on the "
            f"model(s) at {', '.join(unstable)}; lower the target bandwidth or let the tuner choose"
        )
    return InputDesign(identification=ident, plants=plants, design=design)


@dataclass(frozen=True, eq=False)
class ClosedLoopIdentification:
    """Models identified along a closed-loop trajectory, next to the open-loop ones."""

    channel: Channel
    tau_s: float
    closed_loop: IdentifiedModel
    open_loop: IdentifiedModel

    def to_json(self) -> dict[str, object]:
        """Both models' rows."""
        return {
            "tau_ms": round(self.tau_s * 1e3, 3),
            "closed_loop": self.closed_loop.to_json(),
            "open_loop": self.open_loop.to_json(),
        }


def identify_along(
    model: Plant,
    trajectory: SimulationResult,
    design: InputDesign,
    *,
    tau_s: float = 0.070,
    horizon_s: float = 0.090,
) -> ClosedLoopIdentification:
    """Step experiments at ``tau_s`` on the inputs of a closed-loop run (SPEC section 4).

    The closed loop's input histories are replayed open loop (giving the same
    trajectory), the steps of the open-loop design are added at ``tau_s``, and
    the model is realized as in the open-loop identification, over a horizon
    to ``horizon_s`` (a controlled crash ends earlier than the original).
    """
    replay = InputSchedule(
        time_s=trajectory.time_s,
        inflator_kg_per_s=trajectory.inflator_kg_per_s,
        vent_area_m2=trajectory.vent_area_m2,
        interpolation="hold",
    )
    base = model.simulate(replay)
    step_design = replace(
        design.identification.experiments.design, operating_points_s=(tau_s,), horizons_s=((tau_s, horizon_s),)
    )
    exp = run_step_experiments(model, design.channel, step_design, baseline=base)
    closed = identify_point(exp.points[0], exp.dt_s)
    open_loop = min(design.identification.models, key=lambda m: abs(m.tau_s - tau_s))
    return ClosedLoopIdentification(channel=design.channel, tau_s=tau_s, closed_loop=closed, open_loop=open_loop)


CHANNELS: dict[str, Channel] = {"inflator": InflatorChannel(), "vent": VentChannel()}
"""The two inputs by name, in the thesis's order."""


def design_inputs(
    plant: Plant,
    names: Sequence[str],
    *,
    baseline: SimulationResult,
    target_bandwidth_hz: float = 200.0,
    automatic_tuning: bool = True,
) -> dict[str, InputDesign]:
    """Identify each input in ``names`` ("inflator", "vent") on ``plant`` and design its controller.

    See :func:`~active_airbag.controllers.design.design_input` for the
    tuning and ``target_bandwidth_hz`` (and for the designs it keeps per process).

    Parameters
    ----------
    plant : Plant
        The crash model or another plant.
    names : sequence of str
        The inputs, keys of ``CHANNELS``.
    baseline : SimulationResult
        The plant's original crash, around which the steps are taken.
    target_bandwidth_hz : float
        The loops' mean bandwidth over the operating points [Hz].
    automatic_tuning : bool
        Search f_i and k against the thesis's criteria; otherwise keep the
        thesis's f_i, f_lpf and beta and set k for ``target_bandwidth_hz``.

    Returns
    -------
    dict of str to InputDesign
        Each input's identification and controller, in the order of ``names``.
    """
    return {
        name: design_input(
            plant,
            CHANNELS[name],
            baseline=baseline,
            target_bandwidth_hz=target_bandwidth_hz,
            automatic_tuning=automatic_tuning,
        )
        for name in names
    }
