"""Named indices of the crash model's state, parameter and output vectors.

The compiled right-hand side works on flat float arrays; these enums give
every slot a name so that no code does index arithmetic by hand.
"""

from __future__ import annotations

from enum import IntEnum

from ..signals import OUTPUT_UNITS, Output

__all__ = ["OUTPUT_UNITS", "STATE_UNITS", "Output", "Param", "State"]


class State(IntEnum):
    """State vector x of the crash model (car frame, SI units)."""

    PELVIS_X = 0  #: pelvis (hip joint) forward displacement [m]
    TORSO_ANGLE = 1  #: torso angle from vertical, forward positive [rad]
    HEAD_ANGLE = 2  #: neck axis angle from vertical, forward positive [rad]
    PELVIS_V = 3  #: pelvis forward velocity [m/s]
    TORSO_RATE = 4  #: torso angular velocity [rad/s]
    HEAD_RATE = 5  #: neck angular velocity [rad/s]
    PANEL_POSITION = 6  #: bag front panel distance from the wheel [m]
    PANEL_VELOCITY = 7  #: its velocity toward the driver [m/s]
    UNFOLDED_DEPTH = 8  #: depth the bag has unfolded to [m]
    GAS_MASS = 9  #: gas mass in the bag [kg]
    GAS_ENERGY = 10  #: internal energy of the bag gas [J]
    BELT_PAYOUT = 11  #: webbing paid out by the load limiter [m]
    BELT_PULL_IN = 12  #: webbing pulled in by the pretensioner [m]
    INFLOW_MASS = 13  #: cumulative inflator mass [kg]
    VENT_MASS = 14  #: cumulative mass out of the vent [kg]
    LEAK_MASS = 15  #: cumulative mass out through the fabric [kg]


STATE_UNITS = {
    State.PELVIS_X: "m",
    State.TORSO_ANGLE: "rad",
    State.HEAD_ANGLE: "rad",
    State.PELVIS_V: "m/s",
    State.TORSO_RATE: "rad/s",
    State.HEAD_RATE: "rad/s",
    State.PANEL_POSITION: "m",
    State.PANEL_VELOCITY: "m/s",
    State.UNFOLDED_DEPTH: "m",
    State.GAS_MASS: "kg",
    State.GAS_ENERGY: "J",
    State.BELT_PAYOUT: "m",
    State.BELT_PULL_IN: "m",
    State.INFLOW_MASS: "kg",
    State.VENT_MASS: "kg",
    State.LEAK_MASS: "kg",
}


class Param(IntEnum):
    """Flat parameter vector of the compiled model (built by ``pack``)."""

    M_PELVIS = 0
    M_TORSO = 1
    M_HEAD = 2
    I_TORSO = 3
    I_HEAD = 4
    L_TORSO_CG = 5
    L_NECK_BASE = 6
    L_HEAD_CG = 7
    FACE_OFFSET = 8
    CHEST_HEIGHT = 9
    CHEST_DEPTH = 10
    TORSO_ANGLE_0 = 11
    HEAD_ANGLE_0 = 12
    K_LUMBAR = 13
    C_LUMBAR = 14
    K_NECK = 15
    C_NECK = 16
    NECK_PRELOAD = 17
    NECK_STOP = 18
    K_STOP = 19
    SEAT_FRICTION_FORCE = 20
    KNEE_GAP = 21
    K_KNEE = 22
    C_KNEE = 23
    K_FOOT = 24
    K_SEAT_BACK = 25
    SEAT_BACK_FREE_ANGLE = 26
    D_RING_X = 27
    D_RING_Z = 28
    BUCKLE_X = 29
    BUCKLE_Z = 30
    K_SHOULDER = 31
    C_SHOULDER = 32
    SHOULDER_FREE_LENGTH = 33
    LOAD_LIMIT = 34
    C_LOAD_LIMITER = 35
    PRETENSIONER_TIME = 36
    PRETENSIONER_PULL = 37
    PRETENSIONER_SPEED = 38
    PRETENSIONER_STALL = 39
    LAP_ANCHOR_X = 40
    LAP_ANCHOR_Z = 41
    K_LAP = 42
    C_LAP = 43
    LAP_FREE_LENGTH = 44
    PELVIS_FRONT = 45
    GAS_R = 46
    GAMMA = 47
    T_INFLATOR = 48
    P_AMBIENT = 49
    T_AMBIENT = 50
    BAG_RADIUS = 51
    BAG_DEPTH = 52
    FOLDED_DEPTH = 53
    PANEL_MASS = 54
    K_FABRIC = 55
    C_FABRIC = 56
    VENT_CD = 57
    LEAK_AREA = 58
    WHEEL_X = 59
    K_WHEEL = 60
    C_WHEEL = 61
    GRAVITY = 62
    K_SEAT_PELVIS = 63
    CRITICAL_RATIO = 64
    CHOKE_FACTOR = 65
    PRETENSIONER_DURATION = 66
    BAG_HALF_DEPTH = 67
    HEAD_AREA = 68
    HEAD_SAT = 69
    CHEST_AREA = 70
    CHEST_SAT = 71
    T_COMPRESSED = 72
    WHEEL_X_CHEST = 73
    BAG_CHEST_HEIGHT = 74
    CONDYLE = 75
    K_THORAX = 76
    BELT_STERNUM = 77
    C_UNFOLD = 78
    C_SLAP = 79
    K_RAMP = 80
    C_RAMP = 81
    CRIMP = 82
    THORAX_TRAVEL = 83
