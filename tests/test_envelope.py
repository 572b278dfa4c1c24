"""Occupant presets, seat and belt, the barrier pulse family: scaling laws, closed forms, the car kept fixed."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from active_airbag.cli import main
from active_airbag.crash.layout import Output, Param
from active_airbag.crash.model import CrashModel, pack_parameters
from active_airbag.crash.occupants import FEMUR_50M_M, OCCUPANTS, length_scale, scaled_occupant, with_occupant
from active_airbag.crash.parameters import SEAT_POSITIONS, OccupantParams, SeatParams
from active_airbag.crash.pulse import BarrierPulse, vehicle_motion
from active_airbag.errors import ParameterError
from active_airbag.scenarios import get_scenario, load_scenario

BASE = get_scenario("frontal-barrier")


def test_the_presets_have_their_dummies_sizes_and_segments():
    f5, m50 = OCCUPANTS["hiii-5f"], OCCUPANTS["hiii-50m"]
    assert f5.mass_kg == pytest.approx(49.0, abs=0.1) and f5.sitting_height_m == pytest.approx(0.787, abs=1e-3)
    assert m50.mass_kg == pytest.approx(78.2, abs=0.1) and m50.sitting_height_m == pytest.approx(0.884, abs=1e-3)
    assert OCCUPANTS["hiii-95m"].mass_kg == pytest.approx(101.2, abs=0.1)
    assert OCCUPANTS["hiii-95m"].stature_m == pytest.approx(1.88, abs=0.005)
    # the 5th's three bodies are its segments less the lower legs (17.9 lb), which move with the car
    o = scaled_occupant("hiii-5f")
    assert o.total_mass_kg == pytest.approx((108.03 - 17.9) * 0.45359237)
    assert scaled_occupant("hiii-50m") == OccupantParams()  # the reference scales onto itself


@pytest.mark.parametrize("key", ["hiii-5f", "hiii-95m"])
def test_scaling_follows_the_dimensional_analysis(key):
    ref, o = OccupantParams(), scaled_occupant(key)
    lam_l = length_scale(key)
    lam_m = OCCUPANTS[key].mass_kg / OCCUPANTS["hiii-50m"].mass_kg
    lam_t = math.sqrt(lam_m / lam_l)
    assert o.neck_base_distance_m / ref.neck_base_distance_m == pytest.approx(lam_l)
    assert o.head_inertia_kgm2 / ref.head_inertia_kgm2 == pytest.approx(lam_m * lam_l**2)
    assert o.neck_stiffness_nm_per_rad / ref.neck_stiffness_nm_per_rad == pytest.approx(lam_l**3)
    assert o.thorax_stiffness_n_per_m / ref.thorax_stiffness_n_per_m == pytest.approx(lam_l)
    # a natural frequency scales with 1 / lambda_T: the rotational one of the neck on the head's inertia ...
    w = math.sqrt(o.neck_stiffness_nm_per_rad / o.head_inertia_kgm2)
    w_ref = math.sqrt(ref.neck_stiffness_nm_per_rad / ref.head_inertia_kgm2)
    assert w / w_ref == pytest.approx(1.0 / lam_t)
    # ... and the damping ratio of a scaled joint is kept: c / (2 sqrt(k I))
    zeta = o.neck_damping_nms_per_rad / (2 * math.sqrt(o.neck_stiffness_nm_per_rad * o.head_inertia_kgm2))
    zeta_ref = ref.neck_damping_nms_per_rad / (2 * math.sqrt(ref.neck_stiffness_nm_per_rad * ref.head_inertia_kgm2))
    assert zeta == pytest.approx(zeta_ref)
    assert o.initial_torso_angle_rad == ref.initial_torso_angle_rad and o.preset == key


@pytest.mark.parametrize("key", list(OCCUPANTS))
def test_a_preset_sits_in_the_same_car(key):
    """The wheel, the bolster and the D-ring stay in the car; the dummy sits where its reach puts it."""
    s = with_occupant(BASE, key)
    p0, p = pack_parameters(BASE), pack_parameters(s)
    seated = s.occupant.seated_track_offset_m
    assert seated == pytest.approx(FEMUR_50M_M * (1.0 - length_scale(key)))  # a shorter thigh sits forward
    for k in (Param.WHEEL_X, Param.WHEEL_X_CHEST, Param.D_RING_X):  # car-fixed, seen from the moved H-point
        assert p0[k] - p[k] == pytest.approx(seated, abs=1e-15)
    assert s.wheel == BASE.wheel
    face_rim = s.wheel.rim_x_m - seated - s.occupant.initial_face_x_m
    assert s.initial_head_wheel_distance_m == pytest.approx(face_rim)
    assert p[Param.KNEE_GAP] == pytest.approx(p0[Param.KNEE_GAP])  # every dummy's knees as far from the bolster
    bolster = FEMUR_50M_M * length_scale(key) + s.occupant.knee_gap_m
    assert bolster == pytest.approx(FEMUR_50M_M + BASE.occupant.knee_gap_m)  # ... which has not moved
    assert (s.belt, s.airbag, s.pulse, s.seat) == (BASE.belt, BASE.airbag, BASE.pulse, BASE.seat)
    # a smaller dummy sits closer to the wheel, a larger one further from it
    order = [with_occupant(BASE, k).initial_head_wheel_distance_m for k in ("hiii-5f", "hiii-50m", "hiii-95m")]
    assert order == sorted(order)


def test_the_seat_track_moves_the_occupant_against_the_car():
    fwd = dataclasses.replace(BASE, seat=SeatParams(track_offset_m=SEAT_POSITIONS["forward"]))
    p0, p = pack_parameters(BASE), pack_parameters(fwd)
    for k in (Param.WHEEL_X, Param.WHEEL_X_CHEST, Param.D_RING_X, Param.KNEE_GAP):
        assert p0[k] - p[k] == pytest.approx(0.05)
    assert (p[Param.BUCKLE_X], p[Param.LAP_ANCHOR_X]) == (p0[Param.BUCKLE_X], p0[Param.LAP_ANCHOR_X])
    model = CrashModel(fwd)
    assert model.info.initial_head_wheel_distance_m == pytest.approx(0.39, abs=1e-4)
    assert model.simulate().output(Output.HEAD_WHEEL_DISTANCE)[0] == pytest.approx(
        model.info.initial_head_wheel_distance_m
    )
    assert fwd.seat.position == "forward"
    with pytest.raises(ParameterError, match=r"seat\.track_offset_m = 0\.1: puts the knees into the bolster"):
        dataclasses.replace(BASE, seat=SeatParams(track_offset_m=0.1))


def test_an_unbelted_occupant_has_no_belt_load_and_travels_further():
    belted = CrashModel(BASE).simulate()
    loose = CrashModel(dataclasses.replace(BASE, seat=SeatParams(belted=False))).simulate()
    for ch in (Output.SHOULDER_BELT_FORCE, Output.LAP_BELT_FORCE):
        assert np.all(loose.output(ch) == 0.0)
    # the sternum is loaded by the bag and the hub alone: off the hub, deflection at most bag load / thorax stiffness
    k = BASE.occupant.thorax_stiffness_n_per_m
    bag, hub = loose.output(Output.BAG_CHEST_FORCE), loose.output(Output.CHEST_WHEEL_FORCE)
    off = hub == 0.0
    assert np.all(loose.output(Output.CHEST_DEFLECTION)[off] <= np.maximum(bag[off], 0.0) / k + 1e-12)
    assert np.max(bag) > 0.0 and np.max(loose.output(Output.CHEST_DEFLECTION)) <= BASE.occupant.thorax_travel_m
    # the pelvis slides further, into the knee bolster (0.09 m away), which then takes the lap belt's share
    assert np.max(loose.states[:, 0]) > np.max(belted.states[:, 0]) + 0.02
    assert np.max(loose.output(Output.KNEE_FORCE)) > np.max(belted.output(Output.KNEE_FORCE))


def test_the_barrier_pulse_meets_its_closed_forms():
    # a linear structure (the rails' rise never ends, no engine, no rate term): x'' = -(k/m) x
    lin = BarrierPulse(
        rail_force_n=400.0**2 * 10.0,
        rail_crush_m=10.0,
        engine_crush_m=50.0,
        rate_damping_ns_per_m=0.0,
        restitution=0.1,
        impact_speed_mps=15.0,
    )
    w = math.sqrt(lin.rail_force_n / lin.rail_crush_m / lin.vehicle_mass_kg)
    p = lin.sample(dt_s=1e-6, t_end_s=0.2)
    motion = vehicle_motion(p, p.time_s)
    assert motion.dynamic_crush_m == pytest.approx(15.0 / w, rel=1e-3)  # x_max = v / omega
    assert -p.accel_mps2.min() == pytest.approx(15.0 * w, rel=1e-3)  # a_max = v omega
    assert p.time_s[np.argmax(motion.position_m)] == pytest.approx(math.pi / (2 * w), rel=1e-3)
    assert p.delta_v_mps == pytest.approx(1.1 * 15.0, rel=1e-3)  # rebound = restitution x impact speed


@pytest.mark.parametrize("kmh", [32, 48, 64])
def test_the_barrier_family_changes_consistently_with_speed(kmh):
    v = kmh / 3.6
    p = BarrierPulse(impact_speed_mps=v).sample()
    ref = BarrierPulse(impact_speed_mps=56 / 3.6).sample()
    assert p.delta_v_mps == pytest.approx(v * (1 + BarrierPulse().restitution), rel=1e-3)
    crush = vehicle_motion(p, p.time_s).dynamic_crush_m
    crush_ref = vehicle_motion(ref, ref.time_s).dynamic_crush_m
    assert (crush - crush_ref) * (kmh - 56) > 0  # more speed, more crush ...
    t_peak, t_peak_ref = p.time_s[np.argmin(p.accel_mps2)], ref.time_s[np.argmin(ref.accel_mps2)]
    assert (t_peak - t_peak_ref) * (kmh - 56) < -0.002  # ... and an earlier peak: not one shape scaled
    shape, shape_ref = p.accel_mps2 / v, ref.accel_mps2 / (56 / 3.6)
    assert np.max(np.abs(shape - shape_ref)) > 1.0
    softer = BarrierPulse(impact_speed_mps=v, structure_share=0.6).sample()
    assert -softer.accel_mps2.min() < -p.accel_mps2.min()
    assert vehicle_motion(softer, softer.time_s).dynamic_crush_m > crush


def test_the_calibrated_barrier_pulse_is_near_the_thesis_pulse():
    from active_airbag.crash.pulse import AnalyticPulse

    a, b = AnalyticPulse().sample(), BarrierPulse().sample()
    crush = [vehicle_motion(p, p.time_s).dynamic_crush_m for p in (a, b)]
    assert b.delta_v_mps == pytest.approx(a.delta_v_mps, rel=1e-3)
    assert crush[1] == pytest.approx(crush[0], rel=0.05)
    assert -b.accel_mps2.min() == pytest.approx(-a.accel_mps2.min(), rel=0.10)


def test_a_scenario_file_selects_preset_seat_and_barrier(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(
        '[occupant]\npreset = "hiii-5f"\nneck_damping_nms_per_rad = 3.0\n[seat]\nposition = "forward"\n'
        'belted = false\n[pulse]\nkind = "barrier"\nimpact_speed_mps = 17.8\n'
    )
    s = load_scenario(f)
    assert s.occupant.preset == "hiii-5f" and s.occupant.neck_damping_nms_per_rad == 3.0
    assert s.occupant.head_mass_kg == scaled_occupant("hiii-5f").head_mass_kg
    assert s.seat == SeatParams(track_offset_m=0.05, belted=False)
    seated = with_occupant(get_scenario("thesis-baseline"), "hiii-5f").occupant.seated_track_offset_m
    assert s.occupant.seated_track_offset_m == seated > 0.0 and s.wheel == get_scenario("thesis-baseline").wheel
    assert isinstance(s.pulse, BarrierPulse) and s.pulse.impact_speed_mps == 17.8
    f.write_text('[wheel]\ncentre_x_m = 0.30\n[occupant]\npreset = "hiii-95m"\nseated_track_offset_m = 0.0\n')
    again = load_scenario(f)  # the file's own values win
    assert again.wheel.centre_x_m == 0.30 and again.occupant.seated_track_offset_m == 0.0


@pytest.mark.parametrize("key", list(OCCUPANTS))
def test_simulate_with_each_preset_uses_its_own_limits(key, tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(f'base = "frontal-barrier"\n[occupant]\npreset = "{key}"\n')
    assert main(["simulate", "--scenario", str(f), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["limits"]["dummy"] == key
    assert out["hic36"] > 100 and out["nij"] > 0
    expected = {"hiii-5f": 0.052, "hiii-50m": 0.063, "hiii-95m": 0.070}[key]
    assert out["limits"]["chest_deflection_m"] == expected
    assert out["limits"]["ratios"]["chest_deflection_m"] == pytest.approx(out["chest_deflection_m"] / expected)


def test_occupants_lists_the_presets(capsys):
    assert main(["occupants"]) == 0
    text = capsys.readouterr().out
    for key in OCCUPANTS:
        assert key in text
    assert "49 CFR 572 subpart O" in text and "78.2" in text
