"""A crash scenario: every parameter of one run, grouped by subsystem."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..errors import ParameterError
from .actuators import ActuatorParams
from .parameters import (
    AirbagParams,
    BeltParams,
    GasParams,
    OccupantParams,
    OriginalInputs,
    SeatParams,
    SimulationSettings,
    WheelParams,
)
from .pulse import AnalyticPulse, BarrierPulse, Ev5Pulse, IsoMmePulse, TabulatedPulse
from .sensors import FaultParams, SensorParams

__all__ = ["SECTIONS", "Scenario"]

SECTIONS = (
    "pulse",
    "occupant",
    "seat",
    "belt",
    "airbag",
    "gas",
    "wheel",
    "inputs",
    "actuators",
    "sensors",
    "fault",
    "simulation",
)
"""Parameter groups of a scenario, in the order a scenario file lists them."""


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """Vehicle pulse, occupant, restraints, inputs and numerics of a crash.

    Variants come from ``dataclasses.replace`` on the scenario or on one of
    its groups; every group validates itself.
    """

    name: str
    version: int = 1
    description: str = ""
    pulse: AnalyticPulse | BarrierPulse | TabulatedPulse | IsoMmePulse | Ev5Pulse = field(default_factory=AnalyticPulse)
    occupant: OccupantParams = field(default_factory=OccupantParams)
    seat: SeatParams = field(default_factory=SeatParams)
    belt: BeltParams = field(default_factory=BeltParams)
    airbag: AirbagParams = field(default_factory=AirbagParams)
    gas: GasParams = field(default_factory=GasParams)
    wheel: WheelParams = field(default_factory=WheelParams)
    inputs: OriginalInputs = field(default_factory=OriginalInputs)
    actuators: ActuatorParams = field(default_factory=ActuatorParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    fault: FaultParams = field(default_factory=FaultParams)
    simulation: SimulationSettings = field(default_factory=SimulationSettings)

    def __post_init__(self) -> None:
        if not self.name or not isinstance(self.name, str):
            raise ParameterError(f"scenario.name = {self.name!r}: must be a non-empty string")
        if not isinstance(self.version, int) or isinstance(self.version, bool) or self.version < 1:
            raise ParameterError(f"scenario.version = {self.version!r}: must be an integer >= 1")
        if self.initial_head_wheel_distance_m <= 0.0:
            raise ParameterError(
                f"seat.track_offset_m = {self.seat.track_offset_m!r}: must leave the face behind the wheel "
                f"(less than {self.seat.track_offset_m + self.initial_head_wheel_distance_m:.4g} m)"
            )
        if self.occupant.knee_gap_m - self.track_position_m < 0.0:
            raise ParameterError(
                f"seat.track_offset_m = {self.seat.track_offset_m!r}: puts the knees into the bolster "
                f"(at most {self.occupant.knee_gap_m - self.occupant.seated_track_offset_m:.4g} m)"
            )
        self.fault.check_onset(self.simulation.end_time_s)

    @property
    def track_position_m(self) -> float:
        """The seat's position on its track, forward of mid: the dummy's seating position and the seat's travel [m].

        The occupant's H-point is this far forward of the seat reference
        (the frame of :class:`~.parameters.WheelParams`).
        """
        return self.occupant.seated_track_offset_m + self.seat.track_offset_m

    @property
    def initial_head_wheel_distance_m(self) -> float:
        """Face to the rim's top at t = 0, along x, with the seat where it is [m]."""
        return self.wheel.rim_x_m - self.track_position_m - self.occupant.initial_face_x_m

    @property
    def initial_chest_hub_distance_m(self) -> float:
        """Upper chest to the hub at t = 0, along x, with the seat where it is [m]."""
        o = self.occupant
        t0 = o.initial_torso_angle_rad
        chest_x = o.bag_chest_height_m * math.sin(t0) + o.chest_depth_m * math.cos(t0)
        return self.wheel.hub_x_m - self.track_position_m - chest_x

    @property
    def key(self) -> str:
        """Registry key, ``name-vN``."""
        return f"{self.name}-v{self.version}"
