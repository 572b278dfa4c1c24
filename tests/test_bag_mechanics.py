"""Bag mechanics: geometry against its closed forms, energy at the gas/occupant interface, the
deployment bound, bottoming out through a soft bag (docs/model.md)."""

import dataclasses
import math

import numpy as np
import pytest

from active_airbag.crash import CrashModel
from active_airbag.crash import dynamics as dyn
from active_airbag.crash.layout import Output
from active_airbag.evaluation import STRIKE_FORCE_N, strikes, summarize
from active_airbag.scenarios import DEFAULT_SCENARIO, get_scenario


@pytest.fixture(scope="module")
def baseline():
    return CrashModel(get_scenario(DEFAULT_SCENARIO)).simulate()


def _with_vent(factor):
    s = get_scenario(DEFAULT_SCENARIO)
    return dataclasses.replace(s, inputs=dataclasses.replace(s.inputs, vent_area_m2=factor * s.inputs.vent_area_m2))


def test_envelope_and_zone_volumes_integrate_their_areas():
    a, c, d = 0.26, 0.22, 0.36
    for e in np.linspace(0.01, 0.42, 40):  # through the tether length
        h = 1e-6
        fd = (dyn.envelope_volume(e + h, a, c, d) - dyn.envelope_volume(e - h, a, c, d)) / (2 * h)
        assert fd == pytest.approx(dyn.envelope_section(e, a, c, d), rel=1e-6, abs=1e-9)
    for delta in np.linspace(0.001, 0.3, 40):
        h = 1e-7
        fd = (dyn.zone_volume(delta + h, 0.05, 0.12) - dyn.zone_volume(delta - h, 0.05, 0.12)) / (2 * h)
        assert fd == pytest.approx(dyn.zone_area(delta, 0.05, 0.12), rel=1e-5, abs=1e-9)
    # closed forms: the spheroid's full volume 4/3 pi a^2 c, the zone's cap 2/3 A delta_sat
    assert dyn.spheroid_volume(2 * c, a, c) == pytest.approx(4.0 / 3.0 * math.pi * a * a * c, rel=1e-12)
    assert dyn.zone_volume(0.12, 0.05, 0.12) == pytest.approx(2.0 / 3.0 * 0.05 * 0.12, rel=1e-12)
    bag = get_scenario(DEFAULT_SCENARIO).airbag
    full = dyn.envelope_volume(bag.depth_m, bag.radius_m, bag.spheroid_half_depth_m, bag.depth_m)
    assert bag.full_volume_m3 == pytest.approx(full, rel=1e-12)


def test_the_gas_work_reaches_the_panel_and_the_occupant(baseline):
    """Interface energy: the gauge pressure's work on the panel, head and chest
    (from the forces and velocities) equals the integral of p_gauge dV over the
    run's volume history, to 0.1 % of the inflator's enthalpy."""
    r, s = baseline, get_scenario(DEFAULT_SCENARIO)
    t, v = r.time_s, r.output(Output.VOLUME)
    gauge = r.gauge_pressure_pa
    steps = 0.5 * (gauge[1:] + gauge[:-1]) * np.diff(v)
    work_gas = float(np.sum(steps))
    power = r.output(Output.BAG_POWER)
    work_mech = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t)))
    cp = s.gas.cp_j_per_kgk
    enthalpy = s.inputs.inflator_gas_mass_kg * cp * s.gas.inflator_gas_temperature_k
    assert float(np.sum(np.abs(steps))) > 0.01 * enthalpy  # the test measures something
    assert abs(work_gas - work_mech) < 1e-3 * enthalpy


def test_the_default_vent_keeps_the_occupant_off_the_wheel(baseline):
    m = summarize(baseline)
    assert not m.wheel_contact
    assert not m.injury.bottoming_out
    assert float(np.max(baseline.output(Output.CHEST_WHEEL_FORCE))) == 0.0


def test_an_8x_vent_strikes_through_the_bag(baseline):
    soft = CrashModel(_with_vent(8.0)).simulate()
    m = summarize(soft)
    chest = strikes(soft)["chest"]  # the chest runs out of bag first and meets the hub through its rib cage
    assert chest is not None and chest.through_bag and chest.speed_mps > 2.0
    assert m.injury.bottoming_out and m.chest_strike and m.chest_strike_time_s == chest.time_s
    assert chest.peak_force_n > 5 * STRIKE_FORCE_N  # the strike loads the wheel, not the gas
    # ... and the head feels it: a larger peak than with the default vent
    assert m.peak_head_decel_mps2 > 1.15 * summarize(baseline).peak_head_decel_mps2


def test_a_graze_is_not_a_strike(baseline):
    """A few hundred newtons through the compressed fabric is contact, not a strike; past the threshold it is."""
    Out = Output
    outputs = baseline.outputs.copy()
    t = baseline.time_s
    graze = np.where((t > 0.07) & (t < 0.072), 300.0, 0.0)
    outputs[:, Out.CHEST_WHEEL_FORCE] = graze
    grazed = dataclasses.replace(baseline, outputs=outputs)
    assert strikes(grazed)["chest"] is None and not summarize(grazed).injury.bottoming_out
    assert summarize(grazed).chest_hub_force_n == 300.0
    outputs[:, Out.CHEST_WHEEL_FORCE] = np.where((t > 0.07) & (t < 0.072), 2.5 * STRIKE_FORCE_N, 0.0)
    struck = strikes(dataclasses.replace(baseline, outputs=outputs))["chest"]
    assert struck is not None and struck.through_bag  # the chest had been in the bag's contact since ~35 ms
    assert struck.time_s == pytest.approx(t[np.argmax(t > 0.07)])
    assert struck.speed_mps == baseline.output(Out.CHEST_V)[np.argmax(t > 0.07)]


def test_the_bag_pushes_but_never_pulls(baseline):
    """Below ambient the fabric goes slack: the gauge pressure and the bag's forces are never negative."""
    assert baseline.gauge_pressure_pa.min() >= 0.0
    for channel in (Output.BAG_FORCE, Output.BAG_CHEST_FORCE):
        assert baseline.output(channel).min() >= -1.0
    t = baseline.time_s
    late = t > 0.1  # the head has left the bag: slack, at ambient, and the gas content decides its volume
    assert np.all(baseline.gauge_pressure_pa[late] == 0.0)
    s = get_scenario(DEFAULT_SCENARIO)
    mass = baseline.output(Output.GAS_MASS)[late]
    temp = baseline.output(Output.TEMPERATURE)[late]
    ideal = mass * s.gas.gas_constant_j_per_kgk * temp / s.gas.ambient_pressure_pa
    np.testing.assert_allclose(baseline.output(Output.VOLUME)[late], ideal, rtol=1e-9)


def test_a_bag_squeezed_flat_keeps_its_residual_pockets():
    vr = dyn.RESIDUAL_VOLUME_M3
    for free in (5 * vr, 2 * vr, 2 * vr * (1 - 1e-9)):
        v, share = dyn.squeezed_volume(free)
        assert v == pytest.approx(free, rel=1e-8) and share == pytest.approx(1.0, rel=1e-8)
    assert dyn.squeezed_volume(0.0) == (vr, 0.0) and dyn.squeezed_volume(-vr) == (vr, 0.0)
    h = 1e-9  # the slope it reports is the volume's derivative (the gas's forces do its work)
    for free in (0.3 * vr, vr, 1.7 * vr):
        slope = (dyn.squeezed_volume(free + h)[0] - dyn.squeezed_volume(free - h)[0]) / (2 * h)
        assert dyn.squeezed_volume(free)[1] == pytest.approx(slope, rel=1e-5)


def test_without_gas_and_belt_the_head_strikes_the_rim():
    """The failure an airbag exists to prevent is reachable: no belt, next to no gas."""
    s = get_scenario(DEFAULT_SCENARIO)
    s = dataclasses.replace(
        s,
        seat=dataclasses.replace(s.seat, belted=False),
        inputs=dataclasses.replace(s.inputs, inflator_gas_mass_kg=1e-5),
    )
    r = CrashModel(s).simulate()
    head = strikes(r)["head"]
    assert head is not None and head.speed_mps >= 2.0 and head.peak_force_n > 5 * STRIKE_FORCE_N
    m = summarize(r)
    assert m.wheel_contact and m.wheel_contact_speed_mps == head.speed_mps
    assert m.chest_strike and m.chest_strike_time_s < m.wheel_contact_time_s  # the chest meets the hub first
    assert 0.0 < m.injury.chest_deflection_m <= s.occupant.thorax_travel_m
