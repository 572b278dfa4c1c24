"""Physical parameters of the embedded crash model, as frozen dataclasses.

All values are SI (m, kg, s, N, Pa, K, rad). Each field states its unit and,
where one exists, its source. Defaults describe the thesis baseline: a
belted Hybrid III 50th-percentile male driver in a mid-size sedan with a
conventional driver airbag (``../shared/SPEC.md`` section 2). Values marked
*calibrated* were set by ``tools/calibrate_baseline.py`` so that the baseline
crash reproduces the thesis's figures (see ``docs/calibration.md``).

Hybrid III 50th male segment masses are the nominal values of 49 CFR Part 572
Subpart E (head 4.54 kg, neck 1.54 kg, upper torso 17.19 kg, lower torso
23.04 kg, upper arms 2 x 1.99 kg, lower arms and hands 2 x 2.29 kg, upper legs
2 x 5.99 kg, lower legs and feet 2 x 4.31 kg; total 78 kg). The planar model
lumps them into three bodies: head (head and half the neck), torso (upper
torso, arms, half the neck) and pelvis (lower torso and upper legs); the
lower legs rest on the toe pan and move with the car.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .._validation import bounded, validate
from ..errors import Problem

__all__ = [
    "DUMMIES",
    "SEAT_POSITIONS",
    "AirbagParams",
    "BeltParams",
    "GasParams",
    "OccupantParams",
    "OriginalInputs",
    "SeatParams",
    "SimulationSettings",
    "WheelParams",
]

DUMMIES = ("hiii-5f", "hiii-50m", "hiii-95m")
"""The dummies an occupant can stand for (:mod:`active_airbag.crash.occupants`); each has its injury limits."""


@dataclass(frozen=True, kw_only=True)
class OccupantParams:
    """Planar three-body driver: pelvis (slides), torso and head/neck (rotate).

    Geometry is in the car frame (x forward, z up) with the origin at the
    initial hip joint (H-point). Angles are measured from the vertical,
    positive when the top of the body leans forward. ``preset`` names the
    dummy the occupant stands for: it chooses the injury limits, and
    :func:`active_airbag.crash.occupants.with_occupant` sets every other
    field from it (the defaults are the Hybrid III 50th male's). The dummy
    sits ``seated_track_offset_m`` forward of mid track (the 50th male at
    mid track, as FMVSS 208 seats him; see :mod:`.occupants` for the
    others), and the seat's ``track_offset_m`` moves it from there.
    """

    preset: str = "hiii-50m"

    pelvis_mass_kg: float = bounded(35.02, low=0.0, low_open=True, doc="lower torso + upper legs [kg] (HIII 50th)")
    torso_mass_kg: float = bounded(26.52, low=0.0, low_open=True, doc="upper torso, arms, half neck [kg] (HIII 50th)")
    head_mass_kg: float = bounded(5.31, low=0.0, low_open=True, doc="head + half neck [kg] (HIII 50th)")
    torso_inertia_kgm2: float = bounded(0.60, low=0.0, low_open=True, doc="torso pitch inertia about its CG [kg m^2]")
    head_inertia_kgm2: float = bounded(0.027, low=0.0, low_open=True, doc="head pitch inertia about its CG [kg m^2]")
    torso_cg_distance_m: float = bounded(0.25, low=0.0, low_open=True, doc="hip to torso CG along the spine [m]")
    neck_base_distance_m: float = bounded(0.50, low=0.0, low_open=True, doc="hip to neck base (T1) [m]")
    head_cg_distance_m: float = bounded(0.17, low=0.0, low_open=True, doc="neck base to head CG [m]")
    face_offset_m: float = bounded(0.10, low=0.0, doc="head CG to face, normal to the neck axis [m]")
    chest_belt_height_m: float = bounded(0.38, low=0.0, low_open=True, doc="hip to shoulder-belt chest point [m]")
    chest_depth_m: float = bounded(0.11, low=0.0, doc="spine to chest surface at the belt [m]")
    bag_chest_height_m: float = bounded(
        0.44, low=0.0, low_open=True, doc="hip to the upper chest's bag contact along the spine [m]"
    )
    condyle_distance_m: float = bounded(
        0.12, low=0.0, low_open=True, doc="neck base (T1) to the occipital condyle along the neck [m]"
    )
    thorax_stiffness_n_per_m: float = bounded(
        8.1e4,
        low=0.0,
        low_open=True,
        doc="sternum load per deflection [N/m] (HIII 50th: 49 CFR 572.34, 5.5 kN at 68 mm)",
    )
    thorax_travel_m: float = bounded(
        0.10,
        low=0.0,
        low_open=True,
        doc="sternum travel before the rib cage meets the spine box [m] (an assumption: 100 mm for the 50th male)",
    )
    belt_sternum_share: float = bounded(
        0.6, high=1.0, doc="share of the shoulder belt's chest load on the sternum (the rest on the clavicle) [-]"
    )
    seated_track_offset_m: float = bounded(
        0.0,
        low=-0.2,
        high=0.2,
        doc="where this dummy sits on the seat track, forward of mid [m] (its reach to the pedals)",
    )
    initial_torso_angle_rad: float = bounded(-0.40, low=-1.2, high=0.8, doc="torso recline at t=0 [rad]")
    initial_head_angle_rad: float = bounded(0.10, low=-1.2, high=1.2, doc="neck axis angle at t=0 [rad]")
    lumbar_stiffness_nm_per_rad: float = bounded(367.3, doc="hip/lumbar flexion stiffness [N m/rad] (calibrated)")
    lumbar_damping_nms_per_rad: float = bounded(42.17, doc="hip/lumbar damping [N m s/rad] (calibrated)")
    neck_stiffness_nm_per_rad: float = bounded(163.2, doc="neck flexion stiffness [N m/rad] (calibrated)")
    neck_damping_nms_per_rad: float = bounded(6.0, doc="neck damping [N m s/rad]")
    neck_stop_angle_rad: float = bounded(0.8044, low=0.0, low_open=True, doc="neck flexion before the stop [rad]")
    joint_stop_stiffness_nm_per_rad: float = bounded(2.0e4, doc="range-of-motion stop stiffness [N m/rad]")
    seat_friction_coefficient: float = bounded(0.35, high=2.0, doc="pelvis-seat Coulomb friction [-]")
    knee_gap_m: float = bounded(0.09, doc="pelvis travel before the knees reach the bolster [m]")
    knee_stiffness_n_per_m: float = bounded(2.061e05, doc="knee bolster stiffness, both knees [N/m]")
    knee_damping_ns_per_m: float = bounded(3710.0, doc="knee bolster damping [N s/m]")
    foot_brace_stiffness_n_per_m: float = bounded(3.0e3, doc="legs braced on the toe pan [N/m]")
    seat_ramp_stiffness_n_per_m: float = bounded(
        4.542e04, doc="seat cushion's anti-submarining ramp against forward pelvis travel [N/m] (calibrated)"
    )
    seat_ramp_damping_ns_per_m: float = bounded(1500.0, doc="seat cushion ramp damping [N s/m]")
    seat_pelvis_stiffness_n_per_m: float = bounded(5.0e4, doc="seat back behind the pelvis [N/m]")
    seat_back_stiffness_nm_per_rad: float = bounded(3000.0, doc="seat back, against rearward torso rotation [N m/rad]")

    def __post_init__(self) -> None:
        extra: list[Problem] = []
        if self.preset not in DUMMIES:
            extra.append(("preset", self.preset, "one of " + ", ".join(DUMMIES)))
        if self.torso_cg_distance_m >= self.neck_base_distance_m:
            extra.append(("torso_cg_distance_m", self.torso_cg_distance_m, "less than neck_base_distance_m"))
        validate(self, "occupant", extra)

    @property
    def total_mass_kg(self) -> float:
        """Mass carried by the seat [kg]."""
        return self.pelvis_mass_kg + self.torso_mass_kg + self.head_mass_kg

    @property
    def initial_face_x_m(self) -> float:
        """The face's forward position at t = 0, from the H-point, in the seated posture [m]."""
        t0, h0 = self.initial_torso_angle_rad, self.initial_head_angle_rad
        return (
            self.neck_base_distance_m * math.sin(t0)
            + self.head_cg_distance_m * math.sin(h0)
            + self.face_offset_m * math.cos(h0)
        )


@dataclass(frozen=True, kw_only=True)
class BeltParams:
    """Three-point belt: diagonal shoulder webbing and lap webbing.

    Anchors are in the car frame relative to the initial hip joint. The
    shoulder belt runs from the D-ring over the chest point to the buckle; its
    retractor has a pyrotechnic pretensioner and a torsion-bar load limiter.
    """

    d_ring_x_m: float = bounded(-0.22, low=None, doc="D-ring anchor x [m]")
    d_ring_z_m: float = bounded(0.72, low=None, doc="D-ring anchor z [m]")
    buckle_x_m: float = bounded(0.08, low=None, doc="buckle x [m]")
    buckle_z_m: float = bounded(0.02, low=None, doc="buckle z [m]")
    shoulder_stiffness_n_per_m: float = bounded(9.0e4, low=0.0, low_open=True, doc="shoulder webbing [N/m]")
    shoulder_damping_ns_per_m: float = bounded(
        628.2,
        doc="shoulder webbing damping [N s/m], its loading-unloading hysteresis as a viscous loss (calibrated)",
    )
    shoulder_slack_m: float = bounded(0.03, doc="slack in the shoulder webbing at t=0 [m]")
    load_limit_n: float = bounded(4000.0, low=0.0, low_open=True, doc="load-limiter force [N] (thesis app. A: ~4 kN)")
    load_limiter_damping_ns_per_m: float = bounded(40.0, low=0.0, low_open=True, doc="payout resistance [N s/m]")
    pretensioner_fire_time_s: float = bounded(0.010, doc="pretensioner ignition [s]")
    pretensioner_pull_m: float = bounded(0.06, doc="largest webbing pull-in [m]")
    pretensioner_speed_mps: float = bounded(12.0, low=0.0, low_open=True, doc="pull-in speed [m/s]")
    pretensioner_stall_force_n: float = bounded(2000.0, low=0.0, low_open=True, doc="force at which it stalls [N]")
    pretensioner_duration_s: float = bounded(0.008, doc="burn time of its gas generator [s]")
    lap_anchor_x_m: float = bounded(-0.10, low=None, doc="lap belt anchor x [m]")
    lap_anchor_z_m: float = bounded(-0.12, low=None, doc="lap belt anchor z [m]")
    lap_stiffness_n_per_m: float = bounded(5.551e04, low=0.0, low_open=True, doc="lap webbing, both sides [N/m]")
    lap_damping_ns_per_m: float = bounded(3000.0, doc="lap webbing damping [N s/m]")
    lap_slack_m: float = bounded(0.01281, doc="lap slack at t=0 [m]")
    pelvis_front_m: float = bounded(0.12, doc="hip to the lap belt's contact on the pelvis, forward [m]")

    def __post_init__(self) -> None:
        validate(self, "belt")


@dataclass(frozen=True, kw_only=True)
class GasParams:
    """Ideal-gas properties of the bag gas and the surroundings.

    One perfect gas stands for the inflator gas and the air in the folded bag
    (nitrogen: R = 296.8 J/(kg K), gamma = 1.4).
    """

    gas_constant_j_per_kgk: float = bounded(296.8, low=0.0, low_open=True, doc="specific gas constant [J/(kg K)]")
    heat_capacity_ratio: float = bounded(1.4, low=1.0, low_open=True, high=1.8, doc="gamma = cp/cv [-]")
    inflator_gas_temperature_k: float = bounded(541.3, low=0.0, low_open=True, doc="inflator gas [K] (calibrated)")
    ambient_pressure_pa: float = bounded(101325.0, low=0.0, low_open=True, doc="ambient pressure [Pa]")
    ambient_temperature_k: float = bounded(293.15, low=0.0, low_open=True, doc="ambient temperature [K]")

    def __post_init__(self) -> None:
        validate(self, "gas")

    @property
    def cv_j_per_kgk(self) -> float:
        """Specific heat at constant volume [J/(kg K)]."""
        return self.gas_constant_j_per_kgk / (self.heat_capacity_ratio - 1.0)

    @property
    def cp_j_per_kgk(self) -> float:
        """Specific heat at constant pressure [J/(kg K)]."""
        return self.heat_capacity_ratio * self.cv_j_per_kgk


@dataclass(frozen=True, kw_only=True)
class AirbagParams:
    """Uniform-pressure, tethered driver airbag mounted on the steering wheel.

    Shape: the part of an oblate spheroid (radius ``radius_m``, free depth
    ``2 * spheroid_half_depth_m``) between the wheel and a flat front panel at
    distance e from the wheel; internal tethers of length ``depth_m`` hold the
    front flat at full depth (a tethered driver bag is a flattened cushion, not
    a sphere). The front panel (``front_mass_kg``, the fabric that moves with
    it) is pushed out by the gauge pressure on the bag's cross-section dV/de
    and stopped by the tethers' tension beyond ``depth_m``; the folds resist
    its unfolding with ``unfolding_damping_ns_per_m``.

    Occupant contact: the face and the upper chest intrude into the bag
    through its front. Each zone displaces a volume whose derivative is its
    contact area, growing with the intrusion delta as an ellipsoid's section,
    A(delta) = A_max (2 r - r^2), r = delta / delta_sat, constant beyond
    delta_sat; the bag's pressure acts on each zone over that area (the
    contact stiffness is the gas's: pressure times area change). When the
    front fabric, while it still moves out, also strikes a zone it meets:
    a share A_zone / A_front of the force ``slap_damping_ns_per_m`` times its
    outward speed (the unfolding slap; zero once the front is at rest). When the
    gas-filled thickness in front of a zone is gone (the zone is within
    ``compressed_thickness_m`` of the rim), the load passes through the
    compressed fabric to the wheel (see :class:`WheelParams`).
    """

    radius_m: float = bounded(0.241, low=0.0, low_open=True, doc="bag radius in the wheel plane [m]")
    spheroid_half_depth_m: float = bounded(
        0.22, low=0.0, low_open=True, doc="half the depth of the untethered spheroid [m]"
    )
    depth_m: float = bounded(
        0.3933, low=0.0, low_open=True, doc="tether length: inflated depth toward the driver [m] (calibrated)"
    )
    folded_depth_m: float = bounded(0.04, low=0.0, low_open=True, doc="depth of the folded pack [m]")
    front_mass_kg: float = bounded(
        0.04038, low=0.0, low_open=True, doc="front panel and the fabric moving with it [kg] (calibrated)"
    )
    fabric_stiffness_n_per_m: float = bounded(
        6.786e05, low=0.0, low_open=True, doc="tether and fabric tension beyond full depth [N/m] (calibrated)"
    )
    fabric_damping_ns_per_m: float = bounded(20.0, doc="tether tension damping [N s/m]")
    fabric_crimp_m: float = bounded(
        0.04753,
        low=1e-4,
        doc="stretch over which the woven fabric and tethers straighten before their full stiffness [m] (calibrated)",
    )
    unfolding_damping_ns_per_m: float = bounded(
        27.68, doc="resistance of the folds to the unfolding front [N s/m] (calibrated)"
    )
    slap_damping_ns_per_m: float = bounded(
        483.1, doc="front fabric striking a zone while it still moves out [N s/m] (calibrated)"
    )
    head_contact_area_m2: float = bounded(
        0.07584, low=0.0, low_open=True, doc="largest head contact area, face enveloped by the bag [m^2] (calibrated)"
    )
    head_contact_depth_m: float = bounded(
        0.1993, low=0.0, low_open=True, doc="head intrusion at which that area is reached [m]"
    )
    chest_contact_area_m2: float = bounded(
        0.03096, low=0.0, doc="largest upper-chest contact area with the bag's lower part [m^2] (calibrated)"
    )
    chest_contact_depth_m: float = bounded(
        0.08, low=0.0, low_open=True, doc="chest intrusion at which that area is reached [m]"
    )
    compressed_thickness_m: float = bounded(
        0.02, low=0.0, doc="fabric and pack left between a zone and the rim when the bag bottoms out [m]"
    )
    vent_discharge_coefficient: float = bounded(
        0.4634, low=0.0, low_open=True, high=1.0, doc="vent C_d [-] (calibrated)"
    )
    leak_area_m2: float = bounded(4.0e-5, doc="effective fabric leakage area C_d A at full bag [m^2] (calibrated)")

    def __post_init__(self) -> None:
        extra: list[Problem] = []
        if self.folded_depth_m >= self.depth_m:
            extra.append(("folded_depth_m", self.folded_depth_m, "less than depth_m"))
        if self.depth_m >= 2.0 * self.spheroid_half_depth_m:
            extra.append(("depth_m", self.depth_m, "less than 2 * spheroid_half_depth_m"))
        validate(self, "airbag", extra)

    @property
    def full_volume_m3(self) -> float:
        """Volume of the fully unfolded bag [m^3]."""
        c, d = self.spheroid_half_depth_m, self.depth_m
        return math.pi * self.radius_m**2 / c**2 * (c * d * d - d**3 / 3.0)


SEAT_POSITIONS = {"forward": 0.05, "mid": 0.0, "rear": -0.05}
"""Named seat-track positions: travel forward of the dummy's seating position [m].

An assumption, not a measured track: +-50 mm about where each dummy sits
(``mid`` is that position itself). Tracks travel about 240 mm, but the
model's knee bolster is fixed in x (no track incline that slides the knees
under it): every dummy, seated by its reach, has the 50th male's 90 mm
between knees and bolster (calibrated), so none could sit much further
forward.
"""


SEAT_TRACK_LIMIT_M = 0.2
"""Seat travel either side of mid track [m]."""


@dataclass(frozen=True, kw_only=True)
class SeatParams:
    """Seat-track position and belt use.

    ``track_offset_m`` is the seat's travel forward of where the dummy is
    seated (``occupant.seated_track_offset_m``: mid track for the 50th male).
    Moving the seat forward moves the occupant, its H-point and the
    seat-mounted belt anchors (buckle, lap anchor) with it: the car-fixed
    parts (the steering wheel, the knee bolster, the D-ring on the B-pillar)
    come that much closer. ``occupant.knee_gap_m`` is the mid-track value.
    An unbelted occupant has no belt forces at all.
    """

    track_offset_m: float = bounded(
        0.0,
        low=-SEAT_TRACK_LIMIT_M,
        high=SEAT_TRACK_LIMIT_M,
        doc="seat travel forward of the dummy's seating position [m]",
    )
    belted: bool = True

    def __post_init__(self) -> None:
        extra: list[Problem] = []
        if not isinstance(self.belted, bool):
            extra.append(("belted", self.belted, "true or false"))
        validate(self, "seat", extra)

    @property
    def position(self) -> str:
        """The named position at this offset (``forward``, ``mid``, ``rear``), or ``custom``."""
        return next((k for k, v in SEAT_POSITIONS.items() if abs(v - self.track_offset_m) < 1e-12), "custom")


@dataclass(frozen=True, kw_only=True)
class WheelParams:
    """Steering wheel fixed to the car: the column's geometry and the bottoming-out law.

    Positions are in the car frame, x forward of the seat's reference
    point: the H-point of the 50th male seated at mid track (where every
    occupant's H-point is at t = 0 when it sits there). The column rises
    toward the driver at ``column_angle_rad`` above the horizontal, so the
    wheel's plane leans forward at the top by the same angle from the
    vertical; the rim's top is ``rim_radius_m`` up that plane from the wheel's
    centre, and the hub (the module cover the bag deploys from) stands
    ``hub_depth_m`` proud of the rim's plane along the column. The planar
    model measures each zone's distance along the car's x axis: the face to
    the plane through the rim's top, the upper chest to the hub. The
    defaults give the thesis's l0 = 0.440 m face to rim and 0.300 m chest to
    hub for the 50th male at mid track; every other occupant and seat
    position meets the same wheel.

    A zone closer to the rim or the hub than the compressed bag's thickness
    loads the wheel through the fabric with the one-sided contact law of
    ``stiffness_n_per_m`` and ``damping_ns_per_m`` (a steering wheel rim and
    hub measured at about 1 kN/mm; the damping keeps the strike from
    ringing); the chest does so through its own rib cage
    (``occupant.thorax_stiffness_n_per_m`` in series, up to the thorax's
    travel).
    """

    centre_x_m: float = bounded(0.2815, low=0.0, low_open=True, doc="wheel centre forward of the seat reference [m]")
    column_angle_rad: float = bounded(
        0.4363, low=0.0, high=1.2, doc="steering column above the horizontal [rad] (25 deg)"
    )
    rim_radius_m: float = bounded(0.19, low=0.0, low_open=True, high=0.3, doc="rim radius [m] (380 mm wheel)")
    hub_depth_m: float = bounded(
        0.0568, low=0.0, high=0.2, doc="hub cover proud of the rim's plane, along the column [m]"
    )
    stiffness_n_per_m: float = bounded(
        1.0e6, low=0.0, low_open=True, doc="rim/hub through the compressed bag: stiffness [N/m]"
    )
    damping_ns_per_m: float = bounded(2000.0, doc="rim/hub through the compressed bag: damping [N s/m]")

    def __post_init__(self) -> None:
        validate(self, "wheel")

    @property
    def rim_x_m(self) -> float:
        """The rim's top, forward of the seat reference [m]."""
        return self.centre_x_m + self.rim_radius_m * math.sin(self.column_angle_rad)

    @property
    def hub_x_m(self) -> float:
        """The hub cover, forward of the seat reference [m]."""
        return self.centre_x_m - self.hub_depth_m * math.cos(self.column_angle_rad)


@dataclass(frozen=True, kw_only=True)
class OriginalInputs:
    """The conventional airbag's input schedules (thesis figure 1.3a-b).

    The inflator's tank-test mass flow is a gamma-distribution shape
    phi(t) = M (t'/theta)^(k-1) exp(-t'/theta) / (Gamma(k) theta), t' = t - t_fire:
    a fast rise after ignition and a tail that is about zero by 35 ms. The
    vent of ``vent_area_m2`` opens when the unfolding bag uncovers it.

    A dual-stage inflator (``inflator_stage2_share`` > 0) holds that share of
    M in a second charge of the same shape, fired ``inflator_stage2_delay_s``
    after the first: a restraint controller fires it at once for a severe
    crash and late (or, in effect, not within the crash: a delay of 100 ms
    or more) for a mild one or a small occupant. The default is the thesis's
    single-stage inflator.
    """

    inflator_fire_time_s: float = bounded(0.006, doc="inflator ignition [s] (thesis: 6 ms)")
    inflator_gas_mass_kg: float = bounded(0.03113, doc="gas delivered by the inflator [kg] (calibrated)")
    inflator_time_constant_s: float = bounded(
        0.002861, low=0.0, low_open=True, doc="theta of the shape [s] (calibrated)"
    )
    inflator_shape: float = bounded(2.0, low=1.0, high=10.0, doc="k of the shape [-]")
    vent_area_m2: float = bounded(1.73e-3, doc="vent area [m^2] (thesis: 1.73e-3)")
    vent_open_time_s: float = bounded(0.0245, doc="vent uncovered [s] (thesis: 24.5 ms)")
    inflator_stage2_share: float = bounded(0.0, high=1.0, high_open=True, doc="gas in the second stage [-]")
    inflator_stage2_delay_s: float = bounded(0.0, high=1.0, doc="second stage after the first [s]")

    def __post_init__(self) -> None:
        validate(self, "inputs")


@dataclass(frozen=True, kw_only=True)
class SimulationSettings:
    """Numerics of a run.

    ``control_dt_s`` is the co-simulation period: inputs are held over it and
    a controller acts once per period. ``substeps`` RK4 steps are taken per
    period.
    """

    control_dt_s: float = bounded(1.0e-4, low=1e-6, high=1e-2, doc="control period [s] (10 kHz)")
    substeps: int = 1
    end_time_s: float = bounded(0.15, low=0.0, low_open=True, high=1.0, doc="end of the run [s]")
    sensor_noise_mps2: float = bounded(0.0, doc="std of white noise on the head sensor [m/s^2]")
    seed: int = 0

    def __post_init__(self) -> None:
        extra: list[Problem] = []
        if not isinstance(self.substeps, int) or isinstance(self.substeps, bool) or not 1 <= self.substeps <= 100:
            extra.append(("substeps", self.substeps, "an integer in [1, 100]"))
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            extra.append(("seed", self.seed, "a non-negative integer"))
        validate(self, "simulation", extra)
