"""The causal reference: what it reads (the crash sensor up to each update, nothing later), what it estimates."""

import dataclasses

import numpy as np
import pytest

from active_airbag.crash import CrashModel
from active_airbag.errors import ParameterError
from active_airbag.reference import BarrierPulseFit, CausalReference, OracleReference
from active_airbag.scenarios import DEFAULT_SCENARIO, get_scenario
from active_airbag.studies.spec import apply_point


@pytest.fixture(scope="module")
def barrier_48():
    model = CrashModel(apply_point(get_scenario("frontal-barrier"), {"impact_speed_kmh": 48}))
    return model, model.simulate()


def test_a_crash_of_the_cars_family_is_estimated_from_its_first_20_ms(barrier_48):
    model, run = barrier_48
    reference, updates = CausalReference().design_online(model, run.time_s, run.vehicle.accel_mps2)
    assert updates[0].time_s == pytest.approx(0.020)
    assert updates[0].impact_speed_mps == pytest.approx(48 / 3.6, rel=1e-3)
    oracle = OracleReference().reference(model, run)
    assert reference.plateau_mps2 == pytest.approx(oracle.plateau_mps2, rel=5e-3)
    assert len(updates) == 1  # the estimate held at 25, 30 and 35 ms: no redesign


def test_the_reference_never_reads_the_pulse_past_an_update(barrier_48):
    model, run = barrier_48
    t, a = run.time_s, run.vehicle.accel_mps2
    policy = CausalReference()
    reference, _ = policy.design_online(model, t, a)
    later = np.where(t > 0.035 + 1e-9, a * 3.0 - 50.0, a)  # another crash after the last update (t_c)
    np.testing.assert_array_equal(policy.design_online(model, t, later)[0].accel_mps2, reference.accel_mps2)
    # a crash that turns harder after 20 ms: the first design holds until the update that sees it
    harder = np.where(t > 0.020 + 1e-9, a * 1.4, a)
    changed, updates = policy.design_online(model, t, harder)
    assert len(updates) >= 2 and updates[1].impact_speed_mps > updates[0].impact_speed_mps
    before = t < updates[1].time_s - 1e-12
    np.testing.assert_array_equal(changed.accel_mps2[before], reference.accel_mps2[before])
    assert not np.array_equal(changed.accel_mps2[~before], reference.accel_mps2[~before])


def test_a_pulse_outside_the_family_gets_a_reference_close_to_the_oracle():
    model = CrashModel(get_scenario(DEFAULT_SCENARIO))  # the thesis's analytic pulse, not a barrier pulse
    run = model.simulate()
    causal = CausalReference().reference(model, run)
    oracle = OracleReference().reference(model, run)
    assert causal.plateau_mps2 == pytest.approx(oracle.plateau_mps2, rel=0.1)


def test_the_estimator_and_the_policy_check_their_settings(barrier_48):
    model, run = barrier_48
    with pytest.raises(ParameterError, match=r"decision_time_s = 0\.05"):
        CausalReference(decision_time_s=0.05)
    with pytest.raises(ParameterError, match="update_interval_s"):
        CausalReference(update_interval_s=0.0)
    with pytest.raises(ParameterError, match="three crash-sensor samples"):
        BarrierPulseFit().estimate(run.time_s[:2], run.vehicle.accel_mps2[:2], model.scenario.pulse)
    slow = dataclasses.replace(model.scenario.pulse, impact_speed_mps=5.0)
    fitted = BarrierPulseFit().estimate(run.time_s[:201], slow.sample(1e-4, 0.02).accel_mps2, slow)
    assert fitted.impact_speed_mps == pytest.approx(5.0, rel=1e-3)


def test_a_causal_reference_that_starts_at_contact_reads_no_later_samples(barrier_48):
    from active_airbag.reference import ReferenceDesign

    model, run = barrier_48
    t, a = run.time_s, run.vehicle.accel_mps2
    policy = CausalReference(design=ReferenceDesign(start_at_contact=True))
    reference, _ = policy.design_online(model, t, a)
    assert reference.control_start_s <= 0.035  # the detected contact, or the fixed start when that comes first
    later = np.where(t > 0.035 + 1e-9, a * 2.0, a)
    np.testing.assert_array_equal(policy.design_online(model, t, later)[0].accel_mps2, reference.accel_mps2)


def test_simulate_designs_on_the_design_crash_so_two_crashes_equal_to_50_ms_get_the_same_commands(tmp_path):
    """``airbag simulate --controller``'s default path (its design crash: the scenario file's base, whatever crash
    is run): with the causal reference the commands to 50 ms cannot depend on what comes after."""
    from active_airbag.controllers.strategies import OutputSwitching
    from active_airbag.scenarios import design_scenario, load_scenario
    from active_airbag.workflow import control_crash

    base = CrashModel(get_scenario(DEFAULT_SCENARIO))
    t, a = base.pulse.time_s, base.pulse.accel_mps2
    runs = {}
    for name, factor in (("same", 1.0), ("harder", 1.3)):
        pulse = tmp_path / f"{name}.csv"
        later = np.where(t > 0.050, a * factor, a)
        np.savetxt(pulse, np.column_stack([t, later]), delimiter=",", header="t_s,accel_mps2", comments="")
        scenario = tmp_path / f"{name}.toml"
        scenario.write_text(f'base = "{DEFAULT_SCENARIO}"\nname = "{name}"\n[pulse]\nkind = "csv"\npath = "{pulse}"\n')
        design = CrashModel(design_scenario(str(scenario)))  # as simulate --scenario FILE chooses it
        run = control_crash(
            CrashModel(load_scenario(scenario)),
            OutputSwitching(2 * 9.81),
            reference=CausalReference(),
            design_plant=design,
        )
        runs[name] = run.loop.simulation
    same, harder = runs["same"], runs["harder"]
    before, after = same.time_s < 0.050, same.time_s > 0.055
    np.testing.assert_array_equal(same.inflator_kg_per_s[before], harder.inflator_kg_per_s[before])
    np.testing.assert_array_equal(same.vent_area_m2[before], harder.vent_area_m2[before])
    assert np.any(same.vent_area_m2[after] != harder.vent_area_m2[after])  # the crashes part


def test_a_design_file_controls_its_own_crash_as_designed_and_others_with_a_causal_reference(tmp_path, capsys):
    import json

    from active_airbag.cli import main
    from active_airbag.controllers.saved import SavedDesign, crash_digest, read_design
    from active_airbag.workflow import design_inputs

    model = CrashModel(get_scenario(DEFAULT_SCENARIO))
    designs = design_inputs(model, ["inflator", "vent"], baseline=model.simulate())
    saved = SavedDesign(
        scenario=model.info.name,
        digest=crash_digest(model),
        control_dt_s=model.info.control_dt_s,
        controllers={name: d.design.controller for name, d in designs.items()},
    )
    path = saved.write(tmp_path / "design.json")
    assert read_design(path) == saved  # every number comes back exactly

    def simulate(*extra: str) -> dict:
        assert main(["simulate", "--controller", "output-switching", "--json", *extra]) == 0
        return json.loads(capsys.readouterr().out)

    designed_here, from_file = simulate(), simulate("--design", str(path))
    assert from_file["hic36"] == designed_here["hic36"]
    assert from_file["reference"] == designed_here["reference"] == "oracle"  # the design crash itself
    assert from_file["design_crash_is_this_crash"]
    other = tmp_path / "other.toml"
    other.write_text(f'base = "{DEFAULT_SCENARIO}"\n[occupant]\npreset = "hiii-5f"\n')
    elsewhere = simulate("--design", str(path), "--scenario", str(other))
    assert elsewhere["reference"] == "causal" and not elsewhere["design_crash_is_this_crash"]
    assert elsewhere["design_crash"] == model.info.name
