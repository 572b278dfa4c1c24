"""Right-hand side of the crash model, compiled with numba.

One signature for the dynamics, ``evaluate(t, x, phi_in, vent_area, p,
pulse_grid, pulse_a, dx, y)``: it writes the state derivative into ``dx`` and the
measured outputs into ``y``. Indices come from :mod:`.layout`.

Mechanics (car frame, x forward, z up, origin at the initial hip joint).
Generalised coordinates q = (x_p, theta_t, theta_h): the pelvis slides on the
seat, the torso pivots at the hip, the head/neck body pivots at the neck base
(T1). Lagrange's equations give M(q) q'' = Q - h(q, q'), with

    M11 = m_p + m_t + m_h,  M12 = (m_t a + m_h b) cos theta_t,  M13 = m_h c cos theta_h,
    M22 = m_t a^2 + I_t + m_h b^2,  M23 = m_h b c cos(theta_t - theta_h),  M33 = m_h c^2 + I_h,
    h = (-(m_t a + m_h b) sin theta_t w_t^2 - m_h c sin theta_h w_h^2,
         m_h b c sin(theta_t - theta_h) w_h^2,  m_h b c sin(theta_h - theta_t) w_t^2),

a, b, c the hip-to-torso-CG, hip-to-T1 and T1-to-head-CG distances. In the
car frame every body carries the d'Alembert force -m a_v(t) besides gravity.
Applied forces enter as Q = J(q)^T F at their points.

Airbag: see :class:`~active_airbag.crash.parameters.AirbagParams`. The bag
volume is V = V_u(u) - V_pen(u - s): the oblate spheroid filled up to the
unfolded depth u, less the cap pushed in by the head through the front panel
at s. The gas follows the mass and energy balance of :mod:`.gas`.
"""

from __future__ import annotations

import math

import numpy as np

from .._compile import compiled
from .._lanes import get, put, vmax, vmin, vsqrt, where
from .._vmath import vsincos, vtanh
from .gas import gas_derivatives, signed_flux
from .layout import Output, Param, State

__all__ = [
    "advance",
    "check_state",
    "derivatives",
    "envelope_section",
    "envelope_volume",
    "evaluate",
    "make_work",
    "rk4_step",
    "run_open_loop",
    "spheroid_section",
    "spheroid_volume",
    "squeezed_volume",
    "zone_area",
    "zone_volume",
]

# Plain integer constants for the compiled code.
_XP, _TT, _TH, _VP, _WT, _WH = (
    int(State.PELVIS_X),
    int(State.TORSO_ANGLE),
    int(State.HEAD_ANGLE),
    int(State.PELVIS_V),
    int(State.TORSO_RATE),
    int(State.HEAD_RATE),
)
_S, _SD, _U, _M, _E = (
    int(State.PANEL_POSITION),
    int(State.PANEL_VELOCITY),
    int(State.UNFOLDED_DEPTH),
    int(State.GAS_MASS),
    int(State.GAS_ENERGY),
)
_PAY, _PULL, _MIN, _MVENT, _MLEAK = (
    int(State.BELT_PAYOUT),
    int(State.BELT_PULL_IN),
    int(State.INFLOW_MASS),
    int(State.VENT_MASS),
    int(State.LEAK_MASS),
)
N_STATES = len(State)
N_OUTPUTS = len(Output)

_P = {p.name: int(p) for p in Param}
MP, MT, MH, IT, IH = _P["M_PELVIS"], _P["M_TORSO"], _P["M_HEAD"], _P["I_TORSO"], _P["I_HEAD"]
LA, LB, LC, RF, LCH, NCH = (
    _P["L_TORSO_CG"],
    _P["L_NECK_BASE"],
    _P["L_HEAD_CG"],
    _P["FACE_OFFSET"],
    _P["CHEST_HEIGHT"],
    _P["CHEST_DEPTH"],
)
TT0, TH0, KL, CL, KN, CN, NPRE, NSTOP, KSTOP = (
    _P["TORSO_ANGLE_0"],
    _P["HEAD_ANGLE_0"],
    _P["K_LUMBAR"],
    _P["C_LUMBAR"],
    _P["K_NECK"],
    _P["C_NECK"],
    _P["NECK_PRELOAD"],
    _P["NECK_STOP"],
    _P["K_STOP"],
)
FSEAT, KGAP, KK, CK, KF, KSB, SBA = (
    _P["SEAT_FRICTION_FORCE"],
    _P["KNEE_GAP"],
    _P["K_KNEE"],
    _P["C_KNEE"],
    _P["K_FOOT"],
    _P["K_SEAT_BACK"],
    _P["SEAT_BACK_FREE_ANGLE"],
)
DX, DZ, BX, BZ, KS, CS, LS0 = (
    _P["D_RING_X"],
    _P["D_RING_Z"],
    _P["BUCKLE_X"],
    _P["BUCKLE_Z"],
    _P["K_SHOULDER"],
    _P["C_SHOULDER"],
    _P["SHOULDER_FREE_LENGTH"],
)
FLL, CLL, TPT, LPT, VPT, FPT = (
    _P["LOAD_LIMIT"],
    _P["C_LOAD_LIMITER"],
    _P["PRETENSIONER_TIME"],
    _P["PRETENSIONER_PULL"],
    _P["PRETENSIONER_SPEED"],
    _P["PRETENSIONER_STALL"],
)
AX, AZ, KLAP, CLAP, LL0, PF = (
    _P["LAP_ANCHOR_X"],
    _P["LAP_ANCHOR_Z"],
    _P["K_LAP"],
    _P["C_LAP"],
    _P["LAP_FREE_LENGTH"],
    _P["PELVIS_FRONT"],
)
RG, GAM, TIN, PAMB, TAMB = _P["GAS_R"], _P["GAMMA"], _P["T_INFLATOR"], _P["P_AMBIENT"], _P["T_AMBIENT"]
BR, BC, BD, BS0, PM, KFAB, CFAB = (
    _P["BAG_RADIUS"],
    _P["BAG_HALF_DEPTH"],
    _P["BAG_DEPTH"],
    _P["FOLDED_DEPTH"],
    _P["PANEL_MASS"],
    _P["K_FABRIC"],
    _P["C_FABRIC"],
)
AH, SH, AC, SC, TC, VCD, LEAK = (
    _P["HEAD_AREA"],
    _P["HEAD_SAT"],
    _P["CHEST_AREA"],
    _P["CHEST_SAT"],
    _P["T_COMPRESSED"],
    _P["VENT_CD"],
    _P["LEAK_AREA"],
)
WX, WXC, KW, CW, G, KSP = (
    _P["WHEEL_X"],
    _P["WHEEL_X_CHEST"],
    _P["K_WHEEL"],
    _P["C_WHEEL"],
    _P["GRAVITY"],
    _P["K_SEAT_PELVIS"],
)
CRIT, CHOKE, TPTD = _P["CRITICAL_RATIO"], _P["CHOKE_FACTOR"], _P["PRETENSIONER_DURATION"]
LBC, LOC, KTH, BST = _P["BAG_CHEST_HEIGHT"], _P["CONDYLE"], _P["K_THORAX"], _P["BELT_STERNUM"]
TTR = _P["THORAX_TRAVEL"]
CUF, CSL, KRA, CRA, CRIMP = _P["C_UNFOLD"], _P["C_SLAP"], _P["K_RAMP"], _P["C_RAMP"], _P["CRIMP"]

_O_BAG_FORCE = int(Output.BAG_FORCE)
_O_CHEST_ACCEL = int(Output.CHEST_ACCEL)
_O_GAS_MASS = int(Output.GAS_MASS)
_O_HEAD_ACCEL = int(Output.HEAD_ACCEL)
_O_HEAD_V = int(Output.HEAD_V)
_O_HEAD_WHEEL_DISTANCE = int(Output.HEAD_WHEEL_DISTANCE)
_O_HEAD_X = int(Output.HEAD_X)
_O_KNEE_FORCE = int(Output.KNEE_FORCE)
_O_LAP_BELT_FORCE = int(Output.LAP_BELT_FORCE)
_O_LEAK_FLOW = int(Output.LEAK_FLOW)
_O_NECK_MOMENT = int(Output.NECK_MOMENT)
_O_PENETRATION = int(Output.PENETRATION)
_O_PRESSURE = int(Output.PRESSURE)
_O_SHOULDER_BELT_FORCE = int(Output.SHOULDER_BELT_FORCE)
_O_TEMPERATURE = int(Output.TEMPERATURE)
_O_VEHICLE_ACCEL = int(Output.VEHICLE_ACCEL)
_O_VENT_FLOW = int(Output.VENT_FLOW)
_O_VOLUME = int(Output.VOLUME)
_O_WHEEL_FORCE = int(Output.WHEEL_FORCE)
_O_BAG_CHEST_FORCE = int(Output.BAG_CHEST_FORCE)
_O_CHEST_WHEEL_FORCE = int(Output.CHEST_WHEEL_FORCE)
_O_CHEST_WHEEL_DISTANCE = int(Output.CHEST_WHEEL_DISTANCE)
_O_NECK_TENSION = int(Output.NECK_TENSION)
_O_NECK_CONDYLE_MOMENT = int(Output.NECK_CONDYLE_MOMENT)
_O_CHEST_DEFLECTION = int(Output.CHEST_DEFLECTION)
_O_BAG_POWER = int(Output.BAG_POWER)
_O_CHEST_V = int(Output.CHEST_V)
_O_BELT_PAYOUT = int(Output.BELT_PAYOUT)
_O_NECK_SHEAR = int(Output.NECK_SHEAR)


@compiled()
def spheroid_volume(depth: float, radius: float, half_depth: float) -> float:
    """Volume of the oblate spheroid (radius a, half depth c) up to ``depth`` u [m^3].

    V(u) = pi a^2 / c^2 (c u^2 - u^3 / 3), 0 <= u <= 2 c.

    Parameters
    ----------
    depth : float
        u, from the spheroid's apex at the wheel; clipped to [0, 2 c] [m].
    radius : float
        a, the radius in the wheel plane [m].
    half_depth : float
        c, half the spheroid's free depth [m].

    Returns
    -------
    float
        V(u) [m^3].
    """
    u = vmin(vmax(depth, 0.0), 2.0 * half_depth)
    return math.pi * radius * radius / (half_depth * half_depth) * (half_depth * u * u - u * u * u / 3.0)


@compiled()
def spheroid_section(depth: float, radius: float, half_depth: float) -> float:
    """Cross-section of that spheroid at ``depth``, dV/du = pi a^2 / c^2 (2 c u - u^2) [m^2].

    Parameters
    ----------
    depth, radius, half_depth : float
        u, a and c as in :func:`spheroid_volume` [m].

    Returns
    -------
    float
        dV/du at u [m^2].
    """
    u = vmin(vmax(depth, 0.0), 2.0 * half_depth)
    return math.pi * radius * radius / (half_depth * half_depth) * (2.0 * half_depth * u - u * u)


@compiled()
def envelope_volume(front: float, radius: float, half_depth: float, depth: float) -> float:
    """Gas envelope of the tethered bag with its front panel at ``front`` [m^3].

    The spheroid up to the panel while it unfolds; beyond the tether length
    ``depth`` the flat front moves out with the stretched tethers and the
    volume grows by the front's area times the stretch.

    Parameters
    ----------
    front : float
        e, the front panel's distance from the wheel [m].
    radius, half_depth : float
        a and c of the spheroid (:func:`spheroid_volume`) [m].
    depth : float
        D, the tether length [m].

    Returns
    -------
    float
        V_env(e) [m^3].
    """
    stretched = spheroid_volume(depth, radius, half_depth) + spheroid_section(depth, radius, half_depth) * (
        front - depth
    )
    return where(front <= depth, spheroid_volume(front, radius, half_depth), stretched)


@compiled()
def envelope_section(front: float, radius: float, half_depth: float, depth: float) -> float:
    """d(envelope_volume)/d(front), the area the gauge pressure pushes the panel with [m^2].

    Parameters
    ----------
    front, radius, half_depth, depth : float
        e, a, c and D as in :func:`envelope_volume` [m].

    Returns
    -------
    float
        dV_env/de [m^2]: the spheroid's section at min(e, D).
    """
    return spheroid_section(vmin(front, depth), radius, half_depth)


@compiled()
def zone_area(intrusion: float, area: float, saturation: float) -> float:
    """Contact area of an occupant zone pushed ``intrusion`` into the bag [m^2].

    The section of an ellipsoid at depth delta from its apex,
    A (2 r - r^2) with r = delta / delta_sat, constant (A) once
    delta >= delta_sat: the face or chest wetted by the bag grows as it sinks
    in, up to the zone's frontal area.

    Parameters
    ----------
    intrusion : float
        delta, how far the zone is through the bag's front [m]; none at or below 0.
    area : float
        A, the zone's largest contact area [m^2].
    saturation : float
        delta_sat, the intrusion at which that area is reached [m].

    Returns
    -------
    float
        A(delta) [m^2].
    """
    r = intrusion / saturation
    return where(intrusion <= 0.0, 0.0, where(intrusion >= saturation, area, area * (2.0 * r - r * r)))


@compiled()
def zone_volume(intrusion: float, area: float, saturation: float) -> float:
    """Bag volume displaced by that zone, the integral of :func:`zone_area` [m^3].

    Parameters
    ----------
    intrusion, area, saturation : float
        delta [m], A [m^2] and delta_sat [m] as in :func:`zone_area`.

    Returns
    -------
    float
        V_zone(delta) [m^3]: A (delta^2 / delta_sat - delta^3 / (3 delta_sat^2)),
        then A (2/3 delta_sat + delta - delta_sat) beyond delta_sat.
    """
    beyond = area * (2.0 / 3.0 * saturation + (intrusion - saturation))
    cube = intrusion * intrusion * intrusion
    within = area * (intrusion * intrusion / saturation - cube / (3.0 * saturation * saturation))
    return where(intrusion <= 0.0, 0.0, where(intrusion >= saturation, beyond, within))


RESIDUAL_VOLUME_M3 = 1.0e-4
"""Gas left among the folds of a bag squeezed flat against the wheel [m^3] (see :func:`squeezed_volume`)."""


@compiled()
def squeezed_volume(free: float) -> tuple[float, float]:
    """The gas volume of a bag whose envelope less the zones' displaced volumes is ``free``, and dV/d(free).

    The occupant can squeeze the envelope flat (``free`` down to zero or
    below: the zones' caps overlap where the bag has no gas left); the gas
    then sits in the pockets of the folds, ``RESIDUAL_VOLUME_M3`` V_r (8 %
    of the folded pack's own volume), and escapes through the vent and the
    fabric while the zones meet the wheel through the compressed fabric.
    Between 0 and 2 V_r the volume blends into that floor with a continuous
    slope, V = V_r + free^2 / (4 V_r); above it V = free. The slope is the
    share of each zone's (and the panel's) motion that still changes the
    gas volume, so the gas's forces scale by it and its work stays that of
    the forces (virtual work).

    Parameters
    ----------
    free : float
        Envelope volume less the head's and the chest's displaced volumes [m^3].

    Returns
    -------
    (float, float)
        The gas volume [m^3] and dV/d(free) in [0, 1] [-].
    """
    vr = RESIDUAL_VOLUME_M3
    full = free >= 2.0 * vr
    some = free > 0.0
    volume = where(full, free, where(some, vr + free * free / (4.0 * vr), vr))
    return volume, where(full, 1.0, where(some, free / (2.0 * vr), 0.0))


@compiled()
def _pulse_accel(t: float, grid: np.ndarray, pulse_a: np.ndarray) -> float:
    """Vehicle acceleration, linear between the samples of a uniform table.

    ``grid`` = (t_first, dt) of ``pulse_a``; zero outside the table.
    """
    u = (t - grid[0]) / grid[1]
    inside = u > 0.0 and u < pulse_a.shape[0] - 1
    i = int(u) if inside else 0
    f = u - i
    return where(inside, get(pulse_a, i) + f * (get(pulse_a, i + 1) - get(pulse_a, i)), 0.0)


CONTACT_TOE_M = 5.0e-3
"""Toe region of every one-sided contact and webbing [m] (see ``_one_sided``)."""


@compiled()
def _toe_contact(stiffness: float, penetration: float, damping: float, rate: float, toe: float) -> float:
    """One-sided force with a toe region of length ``toe`` (see :func:`_one_sided`)."""
    in_toe = penetration < toe
    ramp = where(in_toe, penetration / toe, 1.0)
    elastic = where(in_toe, 0.5 * stiffness * penetration * ramp, stiffness * (penetration - 0.5 * toe))
    return where(penetration <= 0.0, 0.0, vmax(0.0, elastic + damping * rate * ramp))


@compiled()
def _one_sided(stiffness: float, penetration: float, damping: float, rate: float) -> float:
    """Compressive contact (or webbing tension) force, never pulling.

    The elastic part has a toe region, as measured force-deflection curves of
    webbing, padding and fabric do: F = k delta^2 / (2 delta_t) for
    delta < delta_t, then k (delta - delta_t / 2), with delta_t =
    ``CONTACT_TOE_M``. The damping c delta' fades in over the same toe. The
    force and its slope are then continuous when a contact opens or closes, so
    neither the fixed-step integrator nor a perturbation experiment meets a
    kink at an instant between samples.
    """
    return _toe_contact(stiffness, penetration, damping, rate, CONTACT_TOE_M)


@compiled()
def _hub_through_thorax(
    overlap: float, rate: float, k_hub: float, c_hub: float, k_thorax: float, travel: float
) -> tuple[float, float]:
    """The hub's force on the chest and the sternum deflection it causes: the rib cage in series with the hub.

    ``overlap`` is how far the chest surface (on the undeformed thorax) is
    past the compressed bag at the hub. Up to the thorax's ``travel`` the
    elastic force is that of the two springs in series, k_s = k_hub k_thorax
    / (k_hub + k_thorax), and the sternum deflects by it over k_thorax;
    beyond it the rib cage is against the spine and the hub alone deflects
    (slope k_hub). The damping acts on the whole overlap. Both parts are
    one-sided, with the toe of :func:`_one_sided`.

    Returns
    -------
    (float, float)
        Force [N] and the sternum's deflection from it, at most ``travel`` [m].
    """
    k_series = k_hub * k_thorax / (k_hub + k_thorax)
    bottomed = travel * k_thorax / k_series  # the overlap at which the sternum has used its travel
    force = _one_sided(k_series, overlap, c_hub, rate)
    force += _one_sided(k_hub - k_series, overlap - bottomed, 0.0, rate)
    deflection = vmin(vmin(_one_sided(k_series, overlap, 0.0, 0.0), force) / k_thorax, travel)  # what it carries
    return force, deflection


@compiled()
def evaluate(
    t: float,
    x: np.ndarray,
    phi_in: float,
    vent_area: float,
    p: np.ndarray,
    pulse_grid: np.ndarray,
    pulse_a: np.ndarray,
    dx: np.ndarray,
    y: np.ndarray,
) -> None:
    """State derivative ``dx`` and outputs ``y`` at time ``t`` (see module doc).

    Parameters
    ----------
    t : float
        Time [s].
    x : ndarray, shape (len(State),)
        State.
    phi_in : float
        Inflator mass flow [kg/s].
    vent_area : float
        Vent area [m^2].
    p : ndarray, shape (len(Param),)
        Packed parameters.
    pulse_grid : ndarray, shape (2,)
        Start time and sample interval of ``pulse_a`` [s].
    pulse_a : ndarray
        Vehicle forward acceleration on that uniform grid [m/s^2].
    dx : ndarray, shape (len(State),)
        Output: dx/dt.
    y : ndarray, shape (len(Output),)
        Output: measured outputs.
    """
    xp, tt, th = get(x, _XP), get(x, _TT), get(x, _TH)
    vp, wt, wh = get(x, _VP), get(x, _WT), get(x, _WH)
    st, ct = vsincos(tt)
    sh, ch = vsincos(th)
    a, b, c, rf = get(p, LA), get(p, LB), get(p, LC), get(p, RF)
    mp, mt, mh = get(p, MP), get(p, MT), get(p, MH)
    av = _pulse_accel(t, pulse_grid, pulse_a)
    g = get(p, G)

    # --- generalised forces: inertial (d'Alembert) and gravity at the CGs
    q1 = -(mp + mt + mh) * av
    q2 = -(mt * a + mh * b) * (av * ct - g * st)
    q3 = -mh * c * (av * ch - g * sh)

    # --- joints: lumbar (hip), seat back, neck
    q2 += -get(p, KL) * (tt - get(p, TT0)) - get(p, CL) * wt
    seat_back = get(p, SBA)
    q2 += where(tt < seat_back, get(p, KSB) * (seat_back - tt), 0.0)
    rel = th - tt - (get(p, TH0) - get(p, TT0))
    neck = -get(p, KN) * rel - get(p, CN) * (wh - wt) + get(p, NPRE)
    free_neck, k_stop = get(p, NSTOP), get(p, KSTOP)
    neck -= where(rel > free_neck, k_stop * (rel - free_neck), where(rel < -free_neck, k_stop * (rel + free_neck), 0.0))
    q3 += neck
    q2 -= neck

    # --- seat friction, knee bolster, legs braced on the toe pan
    q1 += -get(p, FSEAT) * vtanh(vp / 0.05)
    knee = _one_sided(get(p, KK), xp - get(p, KGAP), get(p, CK), vp)
    q1 -= knee
    q1 -= where(xp > 0.0, get(p, KF) * xp, 0.0)
    q1 -= _one_sided(get(p, KRA), xp, get(p, CRA), vp)  # seat cushion ramp
    q1 += _one_sided(get(p, KSP), -xp, get(p, CK), -vp)  # seat back behind the pelvis

    # --- shoulder belt: D-ring -> chest point -> buckle
    lch, nch = get(p, LCH), get(p, NCH)
    cx = xp + lch * st + nch * ct
    cz = lch * ct - nch * st
    jx_t = lch * ct - nch * st  # d(cx)/d(theta_t)
    jz_t = -lch * st - nch * ct
    ddx, ddz = get(p, DX) - cx, get(p, DZ) - cz
    bbx, bbz = get(p, BX) - cx, get(p, BZ) - cz
    ld = vsqrt(ddx * ddx + ddz * ddz)
    lb = vsqrt(bbx * bbx + bbz * bbz)
    ux = ddx / ld + bbx / lb
    uz = ddz / ld + bbz / lb
    chest_vx = vp + jx_t * wt
    chest_vz = jz_t * wt
    length_rate = -(ux * chest_vx + uz * chest_vz)
    pulled, paid = get(x, _PULL), get(x, _PAY)
    stretch = ld + lb - (get(p, LS0) - pulled + paid)
    belt = _one_sided(get(p, KS), stretch, get(p, CS), length_rate)
    q1 += belt * ux
    q2 += belt * (ux * jx_t + uz * jz_t)
    payout_rate = vmax(0.0, belt - get(p, FLL)) / get(p, CLL)
    fire, stall = get(p, TPT), get(p, FPT)
    pulling = (fire <= t) & (t < fire + get(p, TPTD)) & (pulled < get(p, LPT))
    pull_rate = where(pulling, get(p, VPT) * vmin(1.0, vmax(0.0, (stall - belt) / (0.1 * stall))), 0.0)

    # --- lap belt: pelvis front -> anchor
    lx = get(p, AX) - (xp + get(p, PF))
    lz = get(p, AZ)
    ll = vsqrt(lx * lx + lz * lz)
    lap = _one_sided(get(p, KLAP), ll - get(p, LL0), get(p, CLAP), lx / ll * (-vp))
    q1 += lap * lx / ll

    # --- head face and upper chest: distances to the rim plane (along the car's x)
    face_x = xp + b * st + c * sh + rf * ch
    jf_t = b * ct
    jf_h = c * ch - rf * sh
    face_v = vp + jf_t * wt + jf_h * wh
    dist = get(p, WX) - face_x  # face to rim, through the bag
    lbc = get(p, LBC)
    jc_t = lbc * ct - nch * st
    chest_x = xp + lbc * st + nch * ct
    chest_v = vp + jc_t * wt
    chest_dist = get(p, WXC) - chest_x

    # --- gas envelope, the two zones' intrusions, the volume and its rate
    e, ed = get(x, _S), get(x, _SD)
    radius, half, depth = get(p, BR), get(p, BC), get(p, BD)
    head_area, head_sat, chest_area, chest_sat = get(p, AH), get(p, SH), get(p, AC), get(p, SC)
    pen_h = e - dist
    pen_c = e - chest_dist
    area_h = zone_area(pen_h, head_area, head_sat)
    area_c = zone_area(pen_c, chest_area, chest_sat)
    front_area = envelope_section(e, radius, half, depth)
    free = envelope_volume(e, radius, half, depth) - zone_volume(pen_h, head_area, head_sat)
    free -= zone_volume(pen_c, chest_area, chest_sat)
    volume, share = squeezed_volume(free)
    volume_rate = share * (front_area * ed - area_h * (ed + face_v) - area_c * (ed + chest_v))
    mass, energy = get(x, _M), get(x, _E)
    gamma, r_gas, p_amb = get(p, GAM), get(p, RG), get(p, PAMB)
    cv = r_gas / (gamma - 1.0)
    temp = energy / (mass * cv)
    # A fabric bag cannot hold the gas below ambient: where the envelope would, it goes slack (the fabric
    # leaves the face, chest and panel) and the gas fills what it takes at ambient pressure.
    taut = (gamma - 1.0) * energy / volume
    collapsed = taut < p_amb
    pressure = where(collapsed, p_amb, taut)
    volume = where(collapsed, (gamma - 1.0) * energy / pressure, volume)
    gauge = pressure - p_amb

    # --- loads: the gauge pressure on each zone, the rim through the compressed bag
    strike = get(p, CSL) * vmax(ed, 0.0) / vmax(front_area, 1e-6)  # per unit zone area
    bag_head = gauge * area_h * share
    bag_chest = gauge * area_c * share
    slap_head = strike * area_h
    slap_chest = strike * area_c
    k_wheel, c_wheel, fabric = get(p, KW), get(p, CW), get(p, TC)
    wheel = _one_sided(k_wheel, fabric - dist, c_wheel, face_v)
    wheel_chest, hub_sternum = _hub_through_thorax(
        fabric - chest_dist, chest_v, k_wheel, c_wheel, get(p, KTH), get(p, TTR)
    )
    head_force = bag_head + slap_head + wheel
    chest_force = bag_chest + slap_chest + wheel_chest
    q1 -= head_force + chest_force
    q2 -= head_force * jf_t + chest_force * jc_t
    q3 -= head_force * jf_h

    # --- front panel: the pressure on the bag's section less the zones, tethers, folded pack
    k_fabric, c_fabric = get(p, KFAB), get(p, CFAB)
    tension = _toe_contact(k_fabric, e - depth, c_fabric, ed, get(p, CRIMP))
    stop = _one_sided(10.0 * k_fabric, get(p, BS0) - e, c_fabric, -ed)
    panel_push = gauge * (front_area - area_h - area_c) * share
    folds = where(e < depth, get(p, CUF) * ed, 0.0)
    panel_acc = (panel_push - tension + stop - folds - slap_head - slap_chest) / get(p, PM)
    bag_power = panel_push * ed - bag_head * face_v - bag_chest * chest_v
    unfolded = get(x, _U)
    unfolding = where((e >= unfolded) & (ed > 0.0), ed, 0.0)

    fabric_share = envelope_volume(vmin(unfolded, depth), radius, half, depth) / envelope_volume(
        depth, radius, half, depth
    )
    t_amb = get(p, TAMB)
    flux = signed_flux(pressure, temp, p_amb, t_amb, r_gas, gamma, get(p, CRIT), get(p, CHOKE))  # per unit C_d A
    vent_flow = get(p, VCD) * vent_area * flux
    leak_flow = get(p, LEAK) * fabric_share * flux
    out = vent_flow + leak_flow
    t_in = get(p, TIN)
    # at ambient, dV = (gamma - 1) dU / p_amb: the inflow's enthalpy less the work pushing the air
    volume_rate = where(collapsed, (gamma - 1.0) * (phi_in * cv * t_in - out * cv * temp) / pressure, volume_rate)
    energy_rate = gas_derivatives(energy, volume, volume_rate, phi_in, t_in, out, temp, t_amb, r_gas, gamma)

    # --- solve M q'' = Q - h (3 x 3, Cramer's rule)
    i_head = get(p, IH)
    k1 = mt * a + mh * b
    m11 = mp + mt + mh
    m12 = k1 * ct
    m13 = mh * c * ch
    m22 = mt * a * a + get(p, IT) + mh * b * b
    m23 = mh * b * c * (ct * ch + st * sh)  # cos(theta_t - theta_h)
    m33 = mh * c * c + i_head
    r1 = q1 + k1 * st * wt * wt + mh * c * sh * wh * wh
    s_th = st * ch - ct * sh  # sin(theta_t - theta_h)
    r2 = q2 - mh * b * c * s_th * wh * wh
    r3 = q3 + mh * b * c * s_th * wt * wt
    c11 = m22 * m33 - m23 * m23
    c12 = m13 * m23 - m12 * m33
    c13 = m12 * m23 - m13 * m22
    det = m11 * c11 + m12 * c12 + m13 * c13
    c22 = m11 * m33 - m13 * m13
    c23 = m12 * m13 - m11 * m23
    c33 = m11 * m22 - m12 * m12
    acc_p = (c11 * r1 + c12 * r2 + c13 * r3) / det
    acc_t = (c12 * r1 + c22 * r2 + c23 * r3) / det
    acc_h = (c13 * r1 + c23 * r2 + c33 * r3) / det

    put(dx, _XP, vp)
    put(dx, _TT, wt)
    put(dx, _TH, wh)
    put(dx, _VP, acc_p)
    put(dx, _WT, acc_t)
    put(dx, _WH, acc_h)
    put(dx, _S, ed)
    put(dx, _SD, panel_acc)
    put(dx, _U, unfolding)
    put(dx, _M, phi_in - out)
    put(dx, _E, energy_rate)
    put(dx, _PAY, payout_rate)
    put(dx, _PULL, pull_rate)
    put(dx, _MIN, phi_in)
    put(dx, _MVENT, vent_flow)
    put(dx, _MLEAK, leak_flow)

    head_acc_rel = acc_p + b * (ct * acc_t - st * wt * wt) + c * (ch * acc_h - sh * wh * wh)
    head_acc_z = -b * (st * acc_t + ct * wt * wt) - c * (sh * acc_h + ch * wh * wh)
    chest_acc_rel = acc_p + lch * (ct * acc_t - st * wt * wt)
    # upper neck loads: the head above the occipital condyle as a free body
    # (face load, gravity and the neck's force R and moment M_oc at the condyle)
    r_x = mh * (av + head_acc_rel) + head_force
    r_z = mh * (head_acc_z + g)
    arm = get(p, LOC) - c  # condyle from the head CG, along the neck axis
    moment_r = arm * ch * r_x - arm * sh * r_z  # r_z F_x - r_x F_z of R at the condyle
    moment_face = rf * sh * head_force
    condyle_moment = i_head * acc_h - moment_r - moment_face  # neck on head
    belt_ap = -belt * (ux * ct - uz * st)  # belt load pressing the sternum back
    k_thorax, travel = get(p, KTH), get(p, TTR)
    sternum = (get(p, BST) * vmax(belt_ap, 0.0) + vmax((bag_chest + slap_chest) * ct, 0.0)) / k_thorax
    sternum += hub_sternum * ct

    put(y, _O_HEAD_ACCEL, av + head_acc_rel)
    put(y, _O_CHEST_ACCEL, av + chest_acc_rel)
    put(y, _O_HEAD_X, xp + b * st + c * sh)
    put(y, _O_HEAD_V, vp + b * ct * wt + c * ch * wh)
    put(y, _O_HEAD_WHEEL_DISTANCE, dist)
    put(y, _O_PRESSURE, pressure)
    put(y, _O_VOLUME, volume)
    put(y, _O_GAS_MASS, mass)
    put(y, _O_TEMPERATURE, temp)
    put(y, _O_SHOULDER_BELT_FORCE, belt)
    put(y, _O_LAP_BELT_FORCE, lap)
    put(y, _O_BAG_FORCE, bag_head + slap_head)
    put(y, _O_WHEEL_FORCE, wheel)
    put(y, _O_VENT_FLOW, vent_flow)
    put(y, _O_LEAK_FLOW, leak_flow)
    put(y, _O_VEHICLE_ACCEL, av)
    put(y, _O_KNEE_FORCE, knee)
    put(y, _O_NECK_MOMENT, neck)
    put(y, _O_PENETRATION, vmax(0.0, pen_h))
    put(y, _O_BAG_CHEST_FORCE, bag_chest + slap_chest)
    put(y, _O_CHEST_WHEEL_FORCE, wheel_chest)
    put(y, _O_CHEST_WHEEL_DISTANCE, chest_dist)
    put(y, _O_NECK_TENSION, -(r_x * sh + r_z * ch))  # R against the neck axis (sh, ch), condyle to head
    put(y, _O_NECK_SHEAR, r_x * ch - r_z * sh)  # R across it, toward the face
    put(y, _O_NECK_CONDYLE_MOMENT, -condyle_moment)
    put(y, _O_CHEST_DEFLECTION, vmin(sternum, travel))  # the rib cage stops at the spine
    put(y, _O_BAG_POWER, bag_power)
    put(y, _O_CHEST_V, chest_v)
    put(y, _O_BELT_PAYOUT, paid)


@compiled()
def derivatives(
    t: float, x: np.ndarray, phi_in: float, vent_area: float, p: np.ndarray, pulse_grid: np.ndarray, pulse_a: np.ndarray
) -> np.ndarray:
    """dx/dt as a new array (for SciPy's ``solve_ivp``).

    Parameters
    ----------
    t, x, phi_in, vent_area, p, pulse_grid, pulse_a
        As in :func:`evaluate`.

    Returns
    -------
    ndarray, shape (len(State),)
        dx/dt.
    """
    dx = np.empty(N_STATES)
    y = np.empty(N_OUTPUTS)
    evaluate(t, x, phi_in, vent_area, p, pulse_grid, pulse_a, dx, y)
    return dx


@compiled()
def rk4_step(
    t: float,
    x: np.ndarray,
    h: float,
    phi_in: float,
    vent_area: float,
    p: np.ndarray,
    pulse_grid: np.ndarray,
    pulse_a: np.ndarray,
    out: np.ndarray,
    y: np.ndarray,
    work: np.ndarray,
    y_work: np.ndarray,
) -> None:
    """One classical Runge-Kutta step of length ``h`` with the inputs held.

    Writes the new state into ``out`` and the outputs at (t, x), from the
    first stage, into ``y``. ``work`` (5, len(State)) and ``y_work``
    (len(Output),) are scratch, so that the step allocates nothing.

    Parameters
    ----------
    t : float
        Time at the step's start [s].
    x : ndarray, shape (len(State),)
        State at ``t`` (not changed).
    h : float
        Step length [s].
    phi_in, vent_area : float
        Inflator mass flow [kg/s] and vent area [m^2], held over the step.
    p, pulse_grid, pulse_a
        Parameters and vehicle pulse, as in :func:`evaluate`.
    out : ndarray, shape (len(State),)
        Output: the state at ``t + h``.
    y : ndarray, shape (len(Output),)
        Output: the outputs at ``t``.
    work : ndarray, shape (>= 5, len(State))
        Scratch.
    y_work : ndarray, shape (len(Output),)
        Scratch.
    """
    n = x.shape[0]
    k1, k2, k3, k4, xt = work[0], work[1], work[2], work[3], work[4]
    evaluate(t, x, phi_in, vent_area, p, pulse_grid, pulse_a, k1, y)
    for i in range(n):
        put(xt, i, get(x, i) + 0.5 * h * get(k1, i))
    evaluate(t + 0.5 * h, xt, phi_in, vent_area, p, pulse_grid, pulse_a, k2, y_work)
    for i in range(n):
        put(xt, i, get(x, i) + 0.5 * h * get(k2, i))
    evaluate(t + 0.5 * h, xt, phi_in, vent_area, p, pulse_grid, pulse_a, k3, y_work)
    for i in range(n):
        put(xt, i, get(x, i) + h * get(k3, i))
    evaluate(t + h, xt, phi_in, vent_area, p, pulse_grid, pulse_a, k4, y_work)
    for i in range(n):
        put(out, i, get(x, i) + h / 6.0 * (get(k1, i) + 2.0 * get(k2, i) + 2.0 * get(k3, i) + get(k4, i)))


@compiled()
def advance(
    t: float,
    x: np.ndarray,
    dt: float,
    substeps: int,
    phi_in: float,
    vent_area: float,
    p: np.ndarray,
    pulse_grid: np.ndarray,
    pulse_a: np.ndarray,
    y: np.ndarray,
    work: np.ndarray,
    y_work: np.ndarray,
) -> None:
    """Advance ``x`` in place over one control period; ``y`` gets the outputs at its start.

    Parameters
    ----------
    t : float
        Time at the period's start [s].
    x : ndarray, shape (len(State),)
        State, advanced in place to ``t + dt``.
    dt : float
        Control period [s].
    substeps : int
        RK4 steps per period (:func:`rk4_step`).
    phi_in, vent_area : float
        Inflator mass flow [kg/s] and vent area [m^2], held over the period.
    p, pulse_grid, pulse_a
        Parameters and vehicle pulse, as in :func:`evaluate`.
    y : ndarray, shape (len(Output),)
        Output: the outputs at ``t``.
    work : ndarray, shape (6, len(State))
        Scratch (:func:`make_work`).
    y_work : ndarray, shape (len(Output),)
        Scratch.
    """
    h = dt / substeps
    xn = work[5]
    for j in range(substeps):
        rk4_step(t + j * h, x, h, phi_in, vent_area, p, pulse_grid, pulse_a, xn, y if j == 0 else y_work, work, y_work)
        for i in range(x.shape[0]):  # a loop, not a slice assignment: no shape checks to compile
            put(x, i, get(xn, i))


def make_work() -> tuple[np.ndarray, np.ndarray]:
    """Scratch arrays for :func:`advance`: (6, len(State)) and (len(Output),)."""
    return np.empty((6, N_STATES)), np.empty(N_OUTPUTS)


# Physical range of each state; outside it the run is declared diverged.
STATE_LIMITS = np.array(
    [
        [-1.0, 1.5],  # pelvis x
        [-2.5, 2.5],  # torso angle
        [-3.0, 3.0],  # head angle
        [-100.0, 100.0],
        [-500.0, 500.0],
        [-2000.0, 2000.0],
        [-0.5, 2.0],  # panel position
        [-1000.0, 1000.0],
        [-0.01, 1.0],
        [0.0, 10.0],  # gas mass (must stay positive)
        [0.0, 1.0e8],  # gas energy
        [-0.01, 5.0],
        [-0.01, 5.0],
        [-1.0, 10.0],
        [-10.0, 10.0],
        [-10.0, 10.0],
    ]
)


@compiled()
def check_state(x: np.ndarray, limits: np.ndarray) -> int:
    """Index of the first state that is NaN or out of ``limits``, else -1."""
    for i in range(x.shape[0]):
        v = x[i]
        if not (v >= limits[i, 0] and v <= limits[i, 1]):
            return i
    if x[_M] <= 0.0 or x[_E] <= 0.0:
        return _M if x[_M] <= 0.0 else _E
    return -1


@compiled(nogil=True)
def run_open_loop(
    x0: np.ndarray,
    dt: float,
    substeps: int,
    phi_table: np.ndarray,
    vent_table: np.ndarray,
    p: np.ndarray,
    pulse_grid: np.ndarray,
    pulse_a: np.ndarray,
    limits: np.ndarray,
    states: np.ndarray,
    outputs: np.ndarray,
) -> tuple[int, int]:
    """March ``len(phi_table)`` control periods with the inputs held per period.

    ``states`` (n+1, n_states) and ``outputs`` (n+1, n_outputs) are filled;
    outputs at instant k use the inputs of period k (the last row repeats the
    last inputs).

    Parameters
    ----------
    x0 : ndarray, shape (len(State),)
        Initial state.
    dt : float
        Control period [s].
    substeps : int
        RK4 steps per period.
    phi_table, vent_table : ndarray, shape (n,)
        Inflator mass flow [kg/s] and vent area [m^2] of each period.
    p, pulse_grid, pulse_a
        Parameters and vehicle pulse, as in :func:`evaluate`.
    limits : ndarray, shape (len(State), 2)
        Each state's physical range (``STATE_LIMITS``).
    states : ndarray, shape (n + 1, len(State))
        Output: the state at every control instant.
    outputs : ndarray, shape (n + 1, len(Output))
        Output: the outputs at every control instant.

    Returns
    -------
    (int, int)
        ``(-1, -1)``, or ``(step, state index)`` of the first state found
        invalid, with that state left in ``states[step]``.
    """
    n = phi_table.shape[0]
    work = np.empty((6, x0.shape[0]))
    y_work = np.empty(outputs.shape[1])
    dx = np.empty(x0.shape[0])
    x = x0.copy()
    for i in range(x.shape[0]):  # loops, not slice assignments: a shape check compiles its error messages (3 s)
        states[0, i] = x[i]
    for k in range(n):
        advance(k * dt, x, dt, substeps, phi_table[k], vent_table[k], p, pulse_grid, pulse_a, outputs[k], work, y_work)
        for i in range(x.shape[0]):
            states[k + 1, i] = x[i]
        bad = check_state(x, limits)
        if bad >= 0:
            return k + 1, bad
    evaluate(n * dt, x, phi_table[n - 1], vent_table[n - 1], p, pulse_grid, pulse_a, dx, outputs[n])
    return -1, -1


@compiled()
def _check_lane(x: np.ndarray, lane: int, limits: np.ndarray) -> int:
    """:func:`check_state` of lane ``lane`` of a block's state (len(State), LANES)."""
    for i in range(x.shape[0]):
        v = x[i, lane]
        if not (v >= limits[i, 0] and v <= limits[i, 1]):
            return i
    if x[_M, lane] <= 0.0 or x[_E, lane] <= 0.0:
        return _M if x[_M, lane] <= 0.0 else _E
    return -1


@compiled()
def _scatter(block: np.ndarray, rows: np.ndarray, k: int) -> None:
    """Row ``k`` of each lane's own table ``rows[lane]`` from a block's values ``block`` (n, LANES)."""
    for lane in range(block.shape[1]):
        for i in range(block.shape[0]):
            rows[lane, k, i] = block[i, lane]


@compiled(nogil=True)
def run_open_loop_block(
    x0: np.ndarray,
    dt: float,
    substeps: int,
    phi_table: np.ndarray,
    vent_table: np.ndarray,
    p: np.ndarray,
    pulse_grid: np.ndarray,
    pulse_a: np.ndarray,
    limits: np.ndarray,
    states: np.ndarray,
    outputs: np.ndarray,
    failed: np.ndarray,
) -> None:
    """:func:`run_open_loop` for a block of ``LANES`` crashes advanced together, one per SIMD lane.

    The inputs gain a last axis of length :data:`~active_airbag._lanes.LANES`,
    one crash per lane; the pulses share one uniform grid. Each lane's states
    and outputs come out as its own table, as :func:`run_open_loop` writes
    them. Every lane goes through exactly the operations of the scalar
    kernel, so each crash is bit-identical to its run alone
    (:mod:`active_airbag._lanes`).

    Parameters
    ----------
    x0 : ndarray, shape (len(State), LANES)
        Initial states.
    dt : float
        Control period [s], the block's.
    substeps : int
        RK4 steps per period, the block's.
    phi_table, vent_table : ndarray, shape (n, LANES)
        Each crash's inflator mass flow [kg/s] and vent area [m^2] per period.
    p : ndarray, shape (len(Param), LANES)
        Each crash's packed parameters.
    pulse_grid : ndarray, shape (2,)
        Start and sample interval of the shared pulse grid [s].
    pulse_a : ndarray, shape (n_samples, LANES)
        Each crash's vehicle acceleration on that grid [m/s^2].
    limits : ndarray, shape (len(State), 2)
        Each state's physical range (``STATE_LIMITS``).
    states : ndarray, shape (LANES, n + 1, len(State))
        Output: each crash's state at every control instant.
    outputs : ndarray, shape (LANES, n + 1, len(Output))
        Output: each crash's outputs at every control instant.
    failed : ndarray of int64, shape (LANES, 2)
        Output: per lane ``(-1, -1)``, or ``(step, state index)`` of its first
        invalid state, left in ``states[lane, step]``. A failed lane is
        frozen there (its later rows mean nothing); the others go on. The
        block stops when every lane has failed.
    """
    n = phi_table.shape[0]
    lanes = x0.shape[1]
    work = np.empty((6, x0.shape[0], lanes))
    y = np.empty((outputs.shape[2], lanes))
    y_work = np.empty_like(y)
    dx = np.empty_like(x0)
    x = x0.copy()
    _scatter(x, states, 0)
    for lane in range(lanes):
        failed[lane, 0] = failed[lane, 1] = -1
    alive = lanes
    for k in range(n):
        advance(k * dt, x, dt, substeps, get(phi_table, k), get(vent_table, k), p, pulse_grid, pulse_a, y, work, y_work)
        _scatter(y, outputs, k)
        for lane in range(lanes):
            step = failed[lane, 0]
            if step >= 0:
                for i in range(x.shape[0]):
                    x[i, lane] = states[lane, step, i]
            else:
                bad = _check_lane(x, lane, limits)
                if bad >= 0:
                    failed[lane, 0], failed[lane, 1] = k + 1, bad
                    alive -= 1
        _scatter(x, states, k + 1)
        if alive == 0:
            return
    evaluate(n * dt, x, get(phi_table, n - 1), get(vent_table, n - 1), p, pulse_grid, pulse_a, dx, y)
    _scatter(y, outputs, n)
