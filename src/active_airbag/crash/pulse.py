"""Vehicle crash pulse: prescribed motion of the car.

The occupant model lives in the car's frame, so the only thing it needs from
the vehicle is its forward acceleration a_v(t) [m/s^2] (negative while the car
is stopped by the barrier). This module makes that signal, either from the
built-in analytic pulse or from a CSV file of a test's accelerometer, and
integrates it to the vehicle's velocity and position.

The built-in pulse
------------------
Full-frontal rigid-barrier pulses of mid-size sedans at 56 km/h (US-NCAP) have,
in the published test data (NHTSA vehicle crash test database; Huang, *Vehicle
Crash Mechanics*, CRC 2002, ch. 2 and 4): a velocity change equal to the impact
speed plus a rebound of 1-3 m/s, a duration of 80-110 ms, a peak of 35-50 g
and a dynamic crush of 0.55-0.75 m. Their shape is typically double-humped:
an early hump as the bumper beam and front rails collapse, and a later, wider
one as the engine block and firewall engage. :class:`AnalyticPulse` builds that
shape from two sin^2 humps whose amplitudes are solved so that the velocity
change and the share of the first hump are exactly as requested.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .._validation import bounded, validate
from ..constants import GRAVITY_MPS2
from ..errors import ParameterError, Problem
from ..signals import (
    CRASH_THRESHOLD_MPS2,
    CrashPulse,
    VehicleMotion,
    crash_pulse_from_samples,
    pulse_warnings,
    vehicle_motion,
)
from .tables import read_time_table

__all__ = [
    "CRASH_THRESHOLD_MPS2",
    "AnalyticPulse",
    "BarrierPulse",
    "CrashPulse",
    "IsoMmePulse",
    "TabulatedPulse",
    "VehicleMotion",
    "crash_pulse_from_samples",
    "load_pulse_csv",
    "pulse_warnings",
    "vehicle_motion",
]

FloatArray = NDArray[np.float64]


def _sin2_hump(t: FloatArray, start: float, end: float) -> FloatArray:
    """Unit sin^2 hump on [start, end]; its integral is (end - start) / 2."""
    phase = np.clip((t - start) / (end - start), 0.0, 1.0)
    return np.sin(np.pi * phase) ** 2


@dataclass(frozen=True, kw_only=True)
class AnalyticPulse:
    """Double-humped full-frontal barrier pulse (see the module docstring).

    The two humps' amplitudes follow from ``impact_speed_mps``,
    ``rebound_speed_mps`` and ``first_hump_share``: the first hump removes
    that share of the total velocity change, the second the rest.
    """

    impact_speed_mps: float = bounded(
        56.0 / 3.6, low=0.0, low_open=True, high=40.0, doc="vehicle speed at impact [m/s] (US-NCAP: 56 km/h)"
    )
    rebound_speed_mps: float = bounded(1.5, low=0.0, high=10.0, doc="rearward speed after the crash [m/s]")
    first_hump_end_s: float = bounded(0.042, low=0.0, low_open=True, high=0.5, doc="end of the first hump [s]")
    second_hump_start_s: float = bounded(0.012, low=0.0, high=0.5, doc="start of the second hump [s]")
    second_hump_end_s: float = bounded(0.096, low=0.0, low_open=True, high=0.5, doc="end of the pulse [s]")
    first_hump_share: float = bounded(0.42, low=0.0, high=1.0, doc="share of the velocity change in hump 1 [-]")

    def __post_init__(self) -> None:
        extra: list[Problem] = []
        if self.second_hump_end_s <= self.second_hump_start_s:
            extra.append(("second_hump_end_s", self.second_hump_end_s, "greater than second_hump_start_s"))
        validate(self, "pulse", extra)

    def sample(self, dt_s: float = 1e-5, t_end_s: float = 0.25) -> CrashPulse:
        """Sample the pulse on a uniform grid from 0 to ``t_end_s``."""
        t = np.arange(0.0, t_end_s + 0.5 * dt_s, dt_s)
        dv = self.impact_speed_mps + self.rebound_speed_mps
        w1 = 0.5 * self.first_hump_end_s
        w2 = 0.5 * (self.second_hump_end_s - self.second_hump_start_s)
        a1 = self.first_hump_share * dv / w1
        a2 = (1.0 - self.first_hump_share) * dv / w2
        accel = -(a1 * _sin2_hump(t, 0.0, self.first_hump_end_s)) - a2 * _sin2_hump(
            t, self.second_hump_start_s, self.second_hump_end_s
        )
        return CrashPulse(time_s=t, accel_mps2=accel, impact_speed_mps=self.impact_speed_mps, uniform_dt_s=dt_s)


@dataclass(frozen=True, kw_only=True)
class BarrierPulse:
    """A frontal barrier pulse from the car's front structure, consistent across impact speeds.

    The car (``vehicle_mass_kg``) hits a rigid wall at ``impact_speed_mps``
    and its front crushes: the rails' force rises linearly to
    ``rail_force_n`` at ``rail_crush_m`` and decays as they fold; the engine
    block adds ``engine_stiffness_n_per_m`` once the crush passes
    ``engine_crush_m``; a rate term ``rate_damping_ns_per_m`` (ramped in over
    the rail crush) stands for the strain-rate sensitivity of the sheet
    metal. From the largest crush the structure unloads elastically and
    returns ``restitution`` times the impact speed as rebound. Delta-v,
    duration, peak and dynamic crush all follow from the speed through the
    same structure: at 32 km/h the engine is barely reached and the pulse is
    a single long hump; at 64 km/h the crush reaches well into it.

    ``structure_share`` scales every force of the structure: 1 for a
    full-width rigid barrier; below 1 for an offset-like crash in which
    only part of the front (one rail) is engaged, which gives a softer,
    longer pulse with more crush. (A 40 % offset deformable barrier also
    crushes its honeycomb face; this one-number model does not separate the
    two, see docs/model.md.)

    The defaults were fitted (``tools/calibrate_barrier_pulse.py``) to the
    thesis baseline's analytic 56 km/h pulse: the same delta-v 17.06 m/s
    (by construction of the restitution), dynamic crush 0.55 m (analytic
    0.57 m), peak 35 g at 24 ms (37.9 g at 23 ms), over 83 ms (96 ms).
    """

    impact_speed_mps: float = bounded(
        56.0 / 3.6, low=0.0, low_open=True, high=40.0, doc="vehicle speed at impact [m/s] (US-NCAP: 56 km/h)"
    )
    vehicle_mass_kg: float = bounded(1500.0, low=0.0, low_open=True, doc="test mass of the car [kg] (mid-size sedan)")
    rail_force_n: float = bounded(2.100e5, low=0.0, low_open=True, doc="peak force of the rails [N] (fitted)")
    rail_crush_m: float = bounded(0.3297, low=0.0, low_open=True, doc="crush at the rails' peak force [m] (fitted)")
    engine_crush_m: float = bounded(0.4657, low=0.0, doc="crush at which the engine block engages [m] (fitted)")
    engine_stiffness_n_per_m: float = bounded(1.813e6, doc="stiffness behind the engine [N/m] (fitted)")
    rate_damping_ns_per_m: float = bounded(2.938e4, doc="rate sensitivity of the structure [N s/m] (fitted)")
    restitution: float = bounded(0.0964, high=1.0, doc="rebound speed over impact speed [-] (thesis pulse: 1.5/15.6)")
    structure_share: float = bounded(
        1.0, low=0.0, low_open=True, high=1.0, doc="share of the front structure engaged [-] (1: full width)"
    )

    def __post_init__(self) -> None:
        validate(self, "pulse")

    def sample(self, dt_s: float = 1e-5, t_end_s: float = 0.25) -> CrashPulse:
        """Integrate the crush on a uniform grid from 0 to ``t_end_s``."""
        from .barrier import barrier_deceleration  # compiled: imported only when a barrier pulse is run

        n = round(t_end_s / dt_s) + 1
        share = self.structure_share
        accel = barrier_deceleration(
            self.impact_speed_mps,
            self.vehicle_mass_kg,
            share * self.rail_force_n,
            self.rail_crush_m,
            self.engine_crush_m,
            share * self.engine_stiffness_n_per_m,
            share * self.rate_damping_ns_per_m,
            self.restitution,
            dt_s,
            n,
        )
        time = np.arange(n, dtype=np.float64) * dt_s
        return CrashPulse(time_s=time, accel_mps2=accel, impact_speed_mps=self.impact_speed_mps, uniform_dt_s=dt_s)


@dataclass(frozen=True, kw_only=True)
class TabulatedPulse:
    """A pulse read from a CSV file (see :func:`load_pulse_csv`)."""

    path: str
    impact_speed_mps: float | None = None

    def sample(self, dt_s: float = 1e-5, t_end_s: float = 0.25) -> CrashPulse:
        """Read the file; ``dt_s`` and ``t_end_s`` are not used (the table is kept)."""
        del dt_s, t_end_s
        return load_pulse_csv(self.path, impact_speed_mps=self.impact_speed_mps)


_ACCEL_COLUMNS = {"accel_mps2": 1.0, "accel_g": GRAVITY_MPS2}


def load_pulse_csv(path: str | Path, *, impact_speed_mps: float | None = None) -> CrashPulse:
    """Read a crash pulse from a CSV file with a header row.

    Columns: ``t_s`` (time [s]), and ``accel_mps2`` (forward acceleration
    [m/s^2], negative when braking) or ``accel_g`` (in g = 9.81 m/s^2);
    optionally ``velocity_mps`` (forward vehicle speed [m/s]), whose first value
    gives the impact speed.

    Raises
    ------
    InputFileError
        If the file cannot be read, a column is missing, a value is not a
        finite number or time does not strictly increase.
    """
    data = read_time_table(
        path, label="pulse file", columns=[("t_s",), tuple(_ACCEL_COLUMNS)], optional=["velocity_mps"], min_rows=2
    )
    accel_col = next(c for c in _ACCEL_COLUMNS if c in data)
    return crash_pulse_from_samples(
        data["t_s"],
        data[accel_col] * _ACCEL_COLUMNS[accel_col],
        impact_speed_mps=impact_speed_mps,
        velocity_mps=data.get("velocity_mps"),
        where=f"pulse file {str(path)!r}",
    )


@dataclass(frozen=True, kw_only=True)
class IsoMmePulse:
    """A pulse from a vehicle acceleration channel of an ISO-MME test (:func:`~active_airbag.crashtest.isomme_pulse`).

    Attributes
    ----------
    path : str
        The test's folder, ``.mme`` file or ``.zip``.
    channel : str
        The channel code, e.g. ``10VEHCCG0000ACXP`` (vehicle CG, X).
    impact_speed_mps : float, optional
        The impact speed [m/s]; the integral of the deceleration by default.
    """

    path: str
    channel: str = "10VEHCCG0000ACXP"
    impact_speed_mps: float | None = None

    def sample(self, dt_s: float = 1e-5, t_end_s: float = 0.25) -> CrashPulse:
        """Read the channel; ``dt_s`` and ``t_end_s`` are not used (the samples are kept)."""
        del dt_s, t_end_s
        from ..crashtest import isomme_pulse

        return isomme_pulse(self.path, self.channel, impact_speed_mps=self.impact_speed_mps)


@dataclass(frozen=True, kw_only=True)
class Ev5Pulse:
    """A pulse from a vehicle acceleration curve of an NHTSA EV5 test (:func:`~active_airbag.crashtest.ev5_pulse`).

    Attributes
    ----------
    path : str
        The test's folder, ``.EV5`` file or ``.zip``.
    channel : str
        The curve: its number (``CURNO``, e.g. ``"1"``) or its code
        ``SENATT/SENLOC/AXIS/SENTYP`` (e.g. ``VECG/CG/XG/AC``).
    impact_speed_mps : float, optional
        The impact speed [m/s]; the integral of the deceleration by default.
    """

    path: str
    channel: str
    impact_speed_mps: float | None = None

    def __post_init__(self) -> None:
        if not self.channel.strip():
            raise ParameterError(
                f"pulse.channel = {self.channel!r}: an EV5 pulse needs its curve's number or code (e.g. '1')"
            )

    def sample(self, dt_s: float = 1e-5, t_end_s: float = 0.25) -> CrashPulse:
        """Read the curve; ``dt_s`` and ``t_end_s`` are not used (the samples are kept)."""
        del dt_s, t_end_s
        from ..crashtest import ev5_pulse

        return ev5_pulse(self.path, self.channel, impact_speed_mps=self.impact_speed_mps)
