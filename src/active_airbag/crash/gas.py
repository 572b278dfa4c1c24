"""Thermodynamics of the uniform-pressure bag: orifice flow and energy balance.

Compiled with numba; the same functions are called from Python by the tests.

Orifice flow (isentropic nozzle with a discharge coefficient; e.g. Wang &
Nefske, *A new CAL3D airbag inflation model*, SAE 880654, 1988): with the
pressure ratio r = p_down / p_up and r* = (2 / (gamma + 1))^(gamma/(gamma-1)),

* choked, r <= r*:  m_dot = C_d A p_up sqrt(gamma / (R T_up)) (2/(gamma+1))^((gamma+1)/(2(gamma-1)))
* unchoked, r > r*: m_dot = C_d A p_up sqrt(2 gamma / ((gamma-1) R T_up) (r^(2/gamma) - r^((gamma+1)/gamma)))

The unchoked law has an infinite slope dm_dot/dp at r -> 1, which makes the
bag's pressure ODE non-Lipschitz near ambient. Below a pressure difference of
``LAMINAR_BAND`` p_up the flow is therefore taken linear in the pressure
difference, continuous with the isentropic law at the band's edge (the
viscous limit of a real orifice); the tests check the formulas outside it.

Energy balance of the bag gas (first law for an open system, ideal gas,
internal energy U = m c_v T):

    dm/dt = phi_in - m_dot_vent - m_dot_leak
    dU/dt = phi_in c_p T_in - (m_dot_vent + m_dot_leak) h_out - p dV/dt

with h_out = c_p T for outflow and c_p T_ambient for inflow.
"""

from __future__ import annotations

from typing import Any

from .._compile import compiled
from .._lanes import vexp, vlog, vsqrt, where

__all__ = [
    "LAMINAR_BAND",
    "choke_factor",
    "critical_pressure_ratio",
    "gas_derivatives",
    "isentropic_mass_flow",
    "net_outflow",
    "orifice_mass_flow",
    "signed_flux",
]

LAMINAR_BAND = 2.0e-3
"""Relative pressure difference below which orifice flow is linearised [-]."""


@compiled()
def critical_pressure_ratio(gamma: float) -> float:
    """r* = (2 / (gamma + 1))^(gamma / (gamma - 1)), below which flow chokes."""
    return (2.0 / (gamma + 1.0)) ** (gamma / (gamma - 1.0))


@compiled()
def choke_factor(gamma: float) -> float:
    """(2 / (gamma + 1))^((gamma + 1) / (2 (gamma - 1))), the choked-flow factor."""
    return (2.0 / (gamma + 1.0)) ** ((gamma + 1.0) / (2.0 * (gamma - 1.0)))


@compiled()
def _flux(p_up: Any, t_up: Any, p_down: Any, r_gas: Any, gamma: Any, crit: Any, choke: Any) -> Any:
    """Isentropic mass flux per unit C_d A [kg/(s m^2)], constants precomputed (one value or a block)."""
    r = p_down / p_up
    choked = p_up * vsqrt(gamma / (r_gas * t_up)) * choke
    q = vexp(vlog(r) / gamma)  # r^(1/gamma): r^(2/gamma) - r^((gamma+1)/gamma) = q (q - r), one exp and one log
    bracket = q * (q - r)
    unchoked = where(bracket <= 0.0, 0.0, p_up * vsqrt(2.0 * gamma / ((gamma - 1.0) * r_gas * t_up) * bracket))
    return where(p_up <= 0.0, 0.0, where(r <= crit, choked, unchoked))


@compiled()
def _laminar_flux(p_up: Any, t_up: Any, p_down: Any, r_gas: Any, gamma: Any, crit: Any, choke: Any) -> Any:
    """:func:`_flux`, linear in the pressure difference below ``LAMINAR_BAND`` p_up; none backwards."""
    dp = p_up - p_down
    edge = LAMINAR_BAND * p_up
    wide = dp >= edge
    flux = _flux(p_up, t_up, where(wide, p_down, p_up - edge), r_gas, gamma, crit, choke)
    return where(dp <= 0.0, 0.0, where(wide, flux, flux * dp / edge))


@compiled()
def signed_flux(p_bag: Any, t_bag: Any, p_amb: Any, t_amb: Any, r_gas: Any, gamma: Any, crit: Any, choke: Any) -> Any:
    """Signed flux out of the bag per unit C_d A [kg/(s m^2)] (negative: inflow).

    Written once for one crash (floats) and a block of crashes
    (:mod:`active_airbag._lanes`).

    Parameters
    ----------
    p_bag, t_bag : float
        Bag pressure [Pa] and temperature [K].
    p_amb, t_amb : float
        Ambient pressure [Pa] and temperature [K]; the upstream state of an inflow.
    r_gas, gamma : float
        Gas constant [J/(kg K)] and heat capacity ratio [-].
    crit, choke : float
        :func:`critical_pressure_ratio` and :func:`choke_factor` of ``gamma``,
        precomputed once per run.
    """
    out = p_bag >= p_amb
    flux = _laminar_flux(
        where(out, p_bag, p_amb), where(out, t_bag, t_amb), where(out, p_amb, p_bag), r_gas, gamma, crit, choke
    )
    return where(out, flux, -flux)


@compiled()
def isentropic_mass_flow(cd_area: float, p_up: float, t_up: float, p_down: float, r_gas: float, gamma: float) -> float:
    """Isentropic orifice mass flow from ``p_up`` to ``p_down`` [kg/s].

    Parameters
    ----------
    cd_area : float
        Discharge coefficient times area [m^2].
    p_up, t_up : float
        Upstream stagnation pressure [Pa] and temperature [K].
    p_down : float
        Downstream pressure [Pa], ``p_down <= p_up``.
    r_gas, gamma : float
        Gas constant [J/(kg K)] and heat capacity ratio [-].
    """
    if cd_area <= 0.0:
        return 0.0
    return cd_area * _flux(p_up, t_up, p_down, r_gas, gamma, critical_pressure_ratio(gamma), choke_factor(gamma))


@compiled()
def orifice_mass_flow(cd_area: float, p_up: float, t_up: float, p_down: float, r_gas: float, gamma: float) -> float:
    """Orifice flow with the laminar band near equal pressures [kg/s].

    Identical to :func:`isentropic_mass_flow` when
    ``p_up - p_down >= LAMINAR_BAND * p_up``; linear in the pressure
    difference below that, and zero at equal pressures.

    Parameters
    ----------
    cd_area, p_up, t_up, p_down, r_gas, gamma : float
        As in :func:`isentropic_mass_flow`; here no flow passes when
        ``p_down`` is not below ``p_up``.

    Returns
    -------
    float
        The mass flow from upstream to downstream [kg/s], >= 0.
    """
    if cd_area <= 0.0:
        return 0.0
    return cd_area * _laminar_flux(
        p_up, t_up, p_down, r_gas, gamma, critical_pressure_ratio(gamma), choke_factor(gamma)
    )


@compiled()
def net_outflow(
    cd_area: float, p_bag: float, t_bag: float, p_amb: float, t_amb: float, r_gas: float, gamma: float
) -> float:
    """Signed flow out of the bag through an opening [kg/s]; negative = inflow.

    Parameters
    ----------
    cd_area : float
        The opening's discharge coefficient times area [m^2].
    p_bag, t_bag : float
        Bag pressure [Pa] and temperature [K].
    p_amb, t_amb : float
        Ambient pressure [Pa] and temperature [K].
    r_gas, gamma : float
        Gas constant [J/(kg K)] and heat capacity ratio [-].
    """
    return cd_area * signed_flux(
        p_bag, t_bag, p_amb, t_amb, r_gas, gamma, critical_pressure_ratio(gamma), choke_factor(gamma)
    )


@compiled()
def gas_derivatives(
    energy: float,
    volume: float,
    volume_rate: float,
    inflow: float,
    t_inflow: float,
    outflow: float,
    t_bag: float,
    t_amb: float,
    r_gas: float,
    gamma: float,
) -> float:
    """dU/dt of the bag gas [W] (the module docstring's energy balance).

    ``outflow`` is the signed total flow out of the bag [kg/s]; the enthalpy
    leaving is at the bag temperature, the enthalpy entering at ambient.

    Parameters
    ----------
    energy : float
        Internal energy U of the bag gas [J].
    volume, volume_rate : float
        Bag volume [m^3] and its rate dV/dt [m^3/s] (the p dV work).
    inflow, t_inflow : float
        Inflator mass flow [kg/s] and its gas temperature [K].
    outflow : float
        Signed vent and fabric flow out of the bag [kg/s].
    t_bag, t_amb : float
        Bag and ambient temperatures [K].
    r_gas, gamma : float
        Gas constant [J/(kg K)] and heat capacity ratio [-].
    """
    cp = gamma * r_gas / (gamma - 1.0)
    pressure = (gamma - 1.0) * energy / volume
    h_out = where(outflow >= 0.0, cp * t_bag, cp * t_amb)
    return inflow * cp * t_inflow - outflow * h_out - pressure * volume_rate
