"""The injury table of a run: upper-neck loads against their static closed form,
figures against the channels they come from, missing channels, the dummy's limits."""

import dataclasses
import math

import numpy as np
import pytest

from active_airbag.constants import GRAVITY_MPS2
from active_airbag.crash import CrashModel
from active_airbag.crash.layout import Output
from active_airbag.errors import ParameterError
from active_airbag.evaluation import injury_table, rise_rate, summarize
from active_airbag.injury.nij import nij
from active_airbag.scenarios import DEFAULT_SCENARIO, get_scenario


@pytest.fixture(scope="module")
def baseline():
    return CrashModel(get_scenario(DEFAULT_SCENARIO)).simulate()


def test_neck_loads_at_rest_are_the_heads_weight():
    """Before the pulse the neck carries the head: compression m g cos(theta) and a
    flexion moment m g (c - l_oc) sin(theta) about the condyle (the CG ahead of it)."""
    s = get_scenario(DEFAULT_SCENARIO)
    o = s.occupant
    r = CrashModel(s).simulate(end_time_s=0.002)
    th = o.initial_head_angle_rad
    weight = o.head_mass_kg * GRAVITY_MPS2
    assert r.output(Output.NECK_TENSION)[0] == pytest.approx(-weight * math.cos(th), rel=1e-9)
    arm = o.head_cg_distance_m - o.condyle_distance_m
    assert r.output(Output.NECK_CONDYLE_MOMENT)[0] == pytest.approx(weight * arm * math.sin(th), rel=1e-9)
    assert r.output(Output.CHEST_DEFLECTION)[0] == 0.0  # the belt is slack


def test_the_table_reads_its_channels(baseline):
    table = injury_table(baseline)
    assert table.shoulder_belt_n == pytest.approx(baseline.output(Output.SHOULDER_BELT_FORCE).max())
    assert table.lap_belt_n == pytest.approx(baseline.output(Output.LAP_BELT_FORCE).max())
    assert table.femur_n == pytest.approx(0.5 * baseline.output(Output.KNEE_FORCE).max())
    femur = 0.5 * baseline.output(Output.KNEE_FORCE)
    assert table.femur_loading_rate_n_per_s == pytest.approx(rise_rate(baseline.time_s, femur))
    assert table.chest_deflection_m == pytest.approx(baseline.output(Output.CHEST_DEFLECTION).max())
    fz = baseline.output(Output.NECK_TENSION)
    my = baseline.output(Output.NECK_CONDYLE_MOMENT)
    assert table.neck_tension_n == pytest.approx(max(fz.max(), 0.0))
    assert table.neck_compression_n == pytest.approx(max(-fz.min(), 0.0))
    assert table.neck_moment_nm == pytest.approx(np.abs(my).max())
    direct = nij(baseline.time_s, fz, my, table.limits.nij_intercepts)
    assert table.nij == pytest.approx(direct.value) and table.nij_combination == direct.combination
    assert table.bottoming_out is False
    # the chest deflection follows the belt: thorax stiffness at 3/4, deflection at 4/3
    s = get_scenario(DEFAULT_SCENARIO)
    k = s.occupant.thorax_stiffness_n_per_m

    def with_thorax(factor):
        return dataclasses.replace(s, occupant=dataclasses.replace(s.occupant, thorax_stiffness_n_per_m=factor * k))

    softer = injury_table(CrashModel(with_thorax(0.75)).simulate())
    assert softer.chest_deflection_m == pytest.approx(table.chest_deflection_m / 0.75, rel=1e-9)
    assert not table.chest_deflection_at_travel and not softer.chest_deflection_at_travel
    # ... until the rib cage meets the spine: the deflection stops at the travel, and the row says so
    soft = injury_table(CrashModel(with_thorax(0.4)).simulate())
    assert soft.chest_deflection_m == s.occupant.thorax_travel_m and soft.chest_deflection_at_travel


def test_a_plant_without_a_channel_gets_none(baseline):
    outputs = baseline.outputs.copy()
    outputs[:, int(Output.NECK_TENSION)] = np.nan
    outputs[:, int(Output.CHEST_DEFLECTION)] = np.nan
    partial = dataclasses.replace(baseline, outputs=outputs)
    table = injury_table(partial)
    assert table.neck_tension_n is None and table.nij is None and table.chest_deflection_m is None
    assert table.femur_n is not None
    ratios = table.ratios({"hic15": 100.0})
    assert "nij" not in ratios and ratios["hic15"] == pytest.approx(100.0 / 700.0)


def test_the_dummy_chooses_the_limits(baseline):
    small = dataclasses.replace(baseline, info=dataclasses.replace(baseline.info, dummy="hiii-5f"))
    table = summarize(small).injury
    assert table.limits.femur_n == 6805.0 and table.limits.nij_intercepts.extension_nm == 67.0
    with pytest.raises(ParameterError, match="no injury limits"):
        injury_table(dataclasses.replace(baseline, info=dataclasses.replace(baseline.info, dummy="hiii-99x")))


def test_rise_rate_of_closed_forms():
    t = np.linspace(0.0, 0.1, 1001)
    ramp = np.clip((t - 0.02) * 250e3, 0.0, 5000.0)  # 250 N/ms from 20 ms to the 5 kN plateau at 40 ms
    assert rise_rate(t, ramp) == pytest.approx(250e3, rel=1e-9)
    # a half sine of peak F over duration T rises from 10 % to 90 % in (asin 0.9 - asin 0.1) T / pi
    f, dur = 3000.0, 0.03
    half = np.where(t < dur, f * np.sin(np.pi * np.minimum(t, dur) / dur), 0.0)
    expected = 0.8 * f / ((math.asin(0.9) - math.asin(0.1)) * dur / math.pi)
    assert rise_rate(t, half) == pytest.approx(expected, rel=0.02)  # to the sampling of the crossings
    step = np.where(t >= 0.05, 1000.0, 0.0)
    assert rise_rate(t, step) == pytest.approx(1000.0 / 1e-4)  # a jump within one sample
    assert rise_rate(t, np.zeros_like(t)) is None
    assert rise_rate(t, np.full_like(t, np.nan)) is None
    assert rise_rate(t, np.full_like(t, 5.0)) is None  # at its peak from the start
