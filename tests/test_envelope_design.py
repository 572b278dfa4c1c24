"""Controllers across the envelope: the model set (what is left out and why), the design's report on every model."""

import json

import numpy as np
import pytest

from active_airbag.controllers import LoopShapingController
from active_airbag.controllers.envelope import MIN_FIT_PERCENT, EnvelopeCase, ModelSet, design_envelope
from active_airbag.crash import CrashModel
from active_airbag.errors import ParameterError
from active_airbag.scenarios import get_scenario
from active_airbag.sysid import VentChannel, identify


def _vent_models(occupant, speed):
    scenario = EnvelopeCase(occupant, speed).scenario(get_scenario("frontal-barrier"))
    assert scenario.occupant.preset == occupant and scenario.pulse.impact_speed_mps == pytest.approx(speed / 3.6)
    return identify(CrashModel(scenario), VentChannel()).models


def test_models_that_do_not_explain_their_data_or_have_the_wrong_sign_are_left_out():
    models = _vent_models("hiii-50m", 40.0) + _vent_models("hiii-5f", 56.0)
    labels = [f"m{i}" for i in range(len(models))]
    kept = ModelSet.of("vent", labels, models, ["hiii-50m"] * 5 + ["hiii-5f"] * 5)
    assert kept.excluded and len(kept.models) + len(kept.excluded) == len(models)
    for label, why in kept.excluded:
        m = models[labels.index(label)]
        assert ("fit" in why and m.fit_percent < MIN_FIT_PERCENT) or ("opposite sign" in why and m.summary.gain < 0)
    assert all(m.fit_percent >= MIN_FIT_PERCENT and m.summary.gain > 0 for m in kept.models)
    assert set(kept.subset("hiii-5f").labels) <= set(kept.labels)
    spread = kept.spread()
    assert spread["models"] == len(kept.models) and len(spread["excluded"]) == len(kept.excluded)
    gains = [abs(m.summary.gain) for m in kept.models]
    assert spread["gain_ratio"] == pytest.approx(max(gains) / min(gains))
    # a set of nothing but left-out models (here the 5th female's at 56 km/h that fail) is refused
    out = [label for label, _ in kept.excluded if labels.index(label) >= 5]
    assert out
    with pytest.raises(ParameterError, match=rf"no usable vent model over the envelope \({len(out)} left out\)"):
        ModelSet.of("vent", out, [models[labels.index(k)] for k in out], ["hiii-5f"] * len(out))


def test_the_envelope_design_reports_its_margins_on_every_model(tmp_path):
    base = get_scenario("frontal-barrier")
    base_design = LoopShapingController(gain=-0.025841, integrator_hz=100.0)  # airbag design --scenario frontal-barrier
    designs = design_envelope(
        base, ["inflator"], cases=[EnvelopeCase("hiii-95m", 64.0)], nominal={"inflator": base_design}
    )
    report = json.loads(json.dumps(designs["inflator"].to_json()))  # JSON-ready
    d = designs["inflator"]
    assert report["chosen"] in ("robust", "scheduled")
    assert [m["model"] for m in report["margins"]] == list(d.models.labels)  # one entry per model, named
    assert len(report["discrete_margins"]) == len(d.models.labels)
    assert report["unmet"] == (d.design.unmet if report["chosen"] == "robust" else d.scheduled_unmet)
    assert all(u.startswith("hiii-95m 64 km/h") for u in report["unmet"])
    assert report["nominal"]["unmet_count"] == len(d.nominal.unmet)
    # the robust design is tuned on these models: no worse than the base's own design on them
    assert len(d.design.unmet) <= len(d.nominal.unmet)
    assert np.sign(report["k"]) == np.sign(d.nominal.controller.gain)
    from active_airbag.controllers.plots import write_envelope_figure

    assert write_envelope_figure(d, tmp_path).stat().st_size > 20_000


def test_design_envelope_refuses_what_it_cannot_do_in_one_line(capsys):
    from active_airbag.cli import main

    assert main(["design", "--envelope", "--plant", "model.fmu"]) == 2
    assert "--envelope and --plant exclude each other" in capsys.readouterr().err
    assert main(["design", "--envelope", "--scenario", "thesis-baseline-csv-missing"]) == 2
    assert "thesis-baseline-csv-missing" in capsys.readouterr().err


def _half_sine_car(folder, duration_s, speed_kmh=56.0):
    """A scenario file: the baseline's occupant and restraints in another car, a half-sine pulse of ``duration_s``."""
    from active_airbag.scenarios import load_scenario

    t = np.arange(0.0, 0.25, 1e-5)
    v0 = speed_kmh / 3.6
    a = np.where(t < duration_s, -v0 * np.pi / (2 * duration_s) * np.sin(np.pi * t / duration_s), 0.0)
    pulse = folder / f"car{duration_s * 1e3:g}.csv"
    np.savetxt(pulse, np.column_stack([t, a]), delimiter=",", header="t_s,accel_mps2", comments="")
    path = folder / f"car{duration_s * 1e3:g}.toml"
    path.write_text(f'base = "thesis-baseline"\n[pulse]\nkind = "csv"\npath = "{pulse.name}"\n')
    return load_scenario(path)


def test_the_design_never_refuses_another_cars_crash_and_names_what_it_left_out(tmp_path):
    """A long soft pulse (120 ms): the vent's first models answer the other way, they are left out and named; a
    short hard one (60 ms): the head leaves the bag before the last operating point's window fills, it is left out."""
    from active_airbag.controllers.design import design_inputs

    model = CrashModel(_half_sine_car(tmp_path, 0.120))
    vent = design_inputs(model, ["vent"], baseline=model.simulate())["vent"]
    gains = {m.tau_s: m.summary.gain for m in vent.identification.models}
    wrong = sorted(tau for tau, g in gains.items() if g < 0)
    assert wrong  # the models disagree in sign: one controller could not fit them all
    assert vent.design.taus_s == tuple(tau for tau in sorted(gains) if gains[tau] > 0)
    assert vent.design.left_out == tuple(
        f"{tau * 1e3:g} ms: left out, its gain {gains[tau]:.4g} has the other sign than the design's" for tau in wrong
    )
    assert vent.design.unmet[: len(wrong)] == list(vent.design.left_out)
    assert all(m.stable for m in vent.design.margins)
    short = CrashModel(_half_sine_car(tmp_path, 0.060))
    inflator = design_inputs(short, ["inflator"], baseline=short.simulate())["inflator"]
    assert 0.080 not in inflator.design.taus_s
    assert inflator.design.left_out[0].startswith("80 ms: left out, the head leaves the bag at")
