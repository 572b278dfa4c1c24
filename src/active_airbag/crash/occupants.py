"""Occupant presets: the Hybrid III 5th female, 50th male and 95th male.

The embedded occupant (:class:`~active_airbag.crash.parameters.OccupantParams`)
is calibrated as the Hybrid III 50th male. The other two dummies are made
from it by the dimensional analysis of dummy-scaling practice (Mertz et al.,
*Size, weight and biomechanical impact response requirements for adult size
small female and large male dummies*, SAE 890756, 1989; the same rule NHTSA
used to scale the injury criteria, Eppinger et al. 1999): with a length
scale lambda_L and a mass scale lambda_m, and the same material modulus
(lambda_E = 1),

* lengths scale by lambda_L, masses by lambda_m (or are the dummy's own
  segment masses where the specification gives them), inertias by
  lambda_m lambda_L^2;
* force by lambda_E lambda_L^2, so linear stiffness [N/m] by lambda_L and
  rotational stiffness [N m/rad] by lambda_L^3;
* time by lambda_T = sqrt(lambda_m / lambda_L), so linear damping by
  lambda_L lambda_T and rotational damping by lambda_L^3 lambda_T.

lambda_L is the sitting-height ratio (the seated upper body is what the
driver model's geometry describes); lambda_m the whole-dummy mass ratio.
Angles, friction coefficients and shares are kept. What belongs to the car
(belt webbing, seat, knee bolster, wheel, airbag) is not scaled; the car's
geometry is kept, and each preset sits where its reach to the pedals puts
it on the seat track (:func:`seated_track_offset`): its face-wheel and
chest-hub distances follow from its own size and seat
(:func:`with_occupant`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

from ..errors import ParameterError
from .parameters import DUMMIES, OccupantParams
from .scenario import Scenario

__all__ = [
    "OCCUPANTS",
    "OccupantPreset",
    "length_scale",
    "occupant_preset",
    "scaled_occupant",
    "seated_track_offset",
    "with_occupant",
]

LB_KG = 0.45359237
"""One pound [kg]."""

IN_M = 0.0254
"""One inch [m]."""

FEMUR_50M_M = 0.42
"""H-point to knee of the Hybrid III 50th, seated [m] (its buttock-knee length 0.592 m less the buttock depth)."""


@dataclass(frozen=True, kw_only=True)
class OccupantPreset:
    """One dummy: its size, its segment masses for the three bodies, and where the numbers come from.

    Attributes
    ----------
    key : str
        ``hiii-5f``, ``hiii-50m`` or ``hiii-95m``.
    label : str
    mass_kg : float
        Whole dummy [kg].
    sitting_height_m, stature_m : float
        [m].
    segment_masses_kg : tuple of float or None
        Pelvis (lower torso and upper legs), torso (upper torso, arms, half
        the neck) and head (head, half the neck) [kg]; None where no
        specification gives them (then the 50th's, times lambda_m).
    source : str
    """

    key: str
    label: str
    mass_kg: float
    sitting_height_m: float
    stature_m: float
    segment_masses_kg: tuple[float, float, float] | None
    source: str


def _lumped(
    head: float, neck: float, upper_torso: float, lower_torso: float, arms: float, upper_legs: float
) -> tuple[float, float, float]:
    """The three bodies' masses from a dummy's segment weights (same units in and out)."""
    return (lower_torso + upper_legs, upper_torso + arms + 0.5 * neck, head + 0.5 * neck)


OCCUPANTS = {
    "hiii-5f": OccupantPreset(
        key="hiii-5f",
        label="Hybrid III 5th percentile female",
        mass_kg=108.03 * LB_KG,
        sitting_height_m=31.0 * IN_M,
        stature_m=59.1 * IN_M,
        segment_masses_kg=_lumped(*(LB_KG * m for m in (8.23, 2.0, 26.5, 29.2, 5.2 + 5.2, 13.8))),
        source=(
            "49 CFR 572 subpart O; NHTSA, Hybrid III 5th percentile female: segment weights (head 8.23 lb, neck 2.0, "
            "upper torso 26.5, lower torso 29.2, arms 5.2 + 5.2, upper legs 13.8, lower legs 17.9; 108.03 lb), "
            "sitting height 31.0 in, stature 59.1 in"
        ),
    ),
    "hiii-50m": OccupantPreset(
        key="hiii-50m",
        label="Hybrid III 50th percentile male",
        mass_kg=172.3 * LB_KG,
        sitting_height_m=34.8 * IN_M,
        stature_m=69.0 * IN_M,
        segment_masses_kg=(35.02, 26.52, 5.31),
        source=(
            "49 CFR 572 subpart E (segment masses, see crash/parameters.py); NHTSA, Hybrid III 50th percentile "
            "male: 172.3 lb, sitting height 34.8 in, stature 69.0 in"
        ),
    ),
    "hiii-95m": OccupantPreset(
        key="hiii-95m",
        label="Hybrid III 95th percentile male",
        mass_kg=223.0 * LB_KG,
        sitting_height_m=34.8 * IN_M * (74.0 / 69.0),
        stature_m=74.0 * IN_M,
        segment_masses_kg=None,
        source=(
            "Humanetics / NHTSA: 223 lb, stature 74 in (1.88 m); no segment masses or sitting height in the "
            "sources at hand: the 50th's segments times lambda_m, and the 50th's sitting height times the "
            "stature ratio (0.948 m)"
        ),
    ),
}
"""The presets by key."""

assert tuple(sorted(OCCUPANTS)) == tuple(sorted(DUMMIES))

_REFERENCE = OCCUPANTS["hiii-50m"]

_LENGTHS = (
    "torso_cg_distance_m",
    "neck_base_distance_m",
    "head_cg_distance_m",
    "face_offset_m",
    "chest_belt_height_m",
    "chest_depth_m",
    "condyle_distance_m",
    "thorax_travel_m",
)
_INERTIAS = ("torso_inertia_kgm2", "head_inertia_kgm2")
_LINEAR_STIFFNESS = ("thorax_stiffness_n_per_m", "knee_stiffness_n_per_m", "foot_brace_stiffness_n_per_m")
_LINEAR_DAMPING = ("knee_damping_ns_per_m",)
_ROTATIONAL_STIFFNESS = ("lumbar_stiffness_nm_per_rad", "neck_stiffness_nm_per_rad", "joint_stop_stiffness_nm_per_rad")
_ROTATIONAL_DAMPING = ("lumbar_damping_nms_per_rad", "neck_damping_nms_per_rad")


def occupant_preset(key: str) -> OccupantPreset:
    """The preset ``key``, or an error naming the known ones."""
    try:
        return OCCUPANTS[key]
    except KeyError:
        raise ParameterError(f"occupant.preset = {key!r}: must be one of {', '.join(OCCUPANTS)}") from None


@functools.lru_cache(maxsize=8)
def _scaled_default(key: str) -> OccupantParams:
    return scaled_occupant(key, OccupantParams())


def scaled_occupant(key: str, reference: OccupantParams | None = None) -> OccupantParams:
    """The occupant of preset ``key``, scaled from ``reference`` (the 50th male's defaults).

    See the module docstring for the rule. The knee gap keeps the car's knee
    bolster where it is: a shorter thigh leaves a larger gap.
    """
    preset = occupant_preset(key)
    ref = OccupantParams() if reference is None else reference
    lam_l = length_scale(key)
    lam_m = preset.mass_kg / _REFERENCE.mass_kg
    lam_t = math.sqrt(lam_m / lam_l)
    if preset.segment_masses_kg is None:
        pelvis, torso, head = (lam_m * m for m in (ref.pelvis_mass_kg, ref.torso_mass_kg, ref.head_mass_kg))
    else:
        pelvis, torso, head = preset.segment_masses_kg
    changes: dict[str, object] = {
        "preset": key,
        "pelvis_mass_kg": pelvis,
        "torso_mass_kg": torso,
        "head_mass_kg": head,
        "knee_gap_m": ref.knee_gap_m + FEMUR_50M_M * (1.0 - lam_l),
        "seated_track_offset_m": ref.seated_track_offset_m + FEMUR_50M_M * (1.0 - lam_l),
    }
    scale = (
        [(f, lam_l) for f in _LENGTHS]
        + [(f, lam_m * lam_l**2) for f in _INERTIAS]
        + [(f, lam_l) for f in _LINEAR_STIFFNESS]
        + [(f, lam_l * lam_t) for f in _LINEAR_DAMPING]
        + [(f, lam_l**3) for f in _ROTATIONAL_STIFFNESS]
        + [(f, lam_l**3 * lam_t) for f in _ROTATIONAL_DAMPING]
    )
    changes.update({f: getattr(ref, f) * k for f, k in scale})
    return dataclasses.replace(ref, **changes)  # type: ignore[arg-type]


def length_scale(key: str) -> float:
    """lambda_L of preset ``key`` against the 50th male (sitting-height ratio)."""
    return occupant_preset(key).sitting_height_m / _REFERENCE.sitting_height_m


def seated_track_offset(key: str, reference: OccupantParams | None = None) -> float:
    """Where the dummy of preset ``key`` sits on the track, forward of mid [m]: its reach to the pedals.

    The 50th male sits at mid track (FMVSS 208, S8.1.2). A driver moves the
    seat until the feet reach the pedals, so a shorter thigh sits forward by
    the difference of the thighs (``FEMUR_50M_M`` (1 - lambda_L)) and a
    longer one rearward: every dummy keeps the 50th male's knee-to-bolster
    gap. FMVSS 208 seats the 5th female fully forward (S16.2.10.3.1) for
    that reason; on this car's track her reach puts her 46 mm forward of
    mid. FMVSS 208 has no 95th male; his reach puts him 30 mm rearward.
    """
    ref = OccupantParams() if reference is None else reference
    return ref.seated_track_offset_m + FEMUR_50M_M * (length_scale(ref.preset) - length_scale(key))


def with_occupant(scenario: Scenario, key: str) -> Scenario:
    """``scenario`` with the occupant of preset ``key`` in the same car.

    The car stays as it is: the wheel, the knee bolster and the D-ring. The
    dummy sits where its reach puts it (:func:`seated_track_offset`); the
    knee gap at mid track changes by the difference of the thighs
    (``FEMUR_50M_M`` times lambda_L), so at its seating position it is the
    scenario's occupant's. Belt, seat travel, airbag, pulse and the other
    groups are kept.
    """
    old = scenario.occupant
    new = _scaled_default(key)  # frozen: one per preset and process
    knee_gap = old.knee_gap_m + FEMUR_50M_M * (length_scale(old.preset) - length_scale(key))
    seated = old.seated_track_offset_m + FEMUR_50M_M * (length_scale(old.preset) - length_scale(key))
    return dataclasses.replace(
        scenario, occupant=dataclasses.replace(new, knee_gap_m=knee_gap, seated_track_offset_m=seated)
    )
