"""The embedded crash model: vehicle pulse, belted occupant, airbag, wheel."""

from ..plant import Controller, Measurement, SimulationResult
from .batch import simulate_many
from .inputs import InputSchedule, load_inputs_csv, original_inputs
from .layout import Output, Param, State
from .model import CrashModel, EmbeddedRun, initial_state, pack_parameters
from .parameters import (
    AirbagParams,
    BeltParams,
    GasParams,
    OccupantParams,
    OriginalInputs,
    SimulationSettings,
    WheelParams,
)
from .pulse import AnalyticPulse, CrashPulse, TabulatedPulse, VehicleMotion, load_pulse_csv, vehicle_motion
from .scenario import Scenario

__all__ = [
    "AirbagParams",
    "AnalyticPulse",
    "BeltParams",
    "Controller",
    "CrashModel",
    "CrashPulse",
    "EmbeddedRun",
    "GasParams",
    "InputSchedule",
    "Measurement",
    "OccupantParams",
    "OriginalInputs",
    "Output",
    "Param",
    "Scenario",
    "SimulationResult",
    "SimulationSettings",
    "State",
    "TabulatedPulse",
    "VehicleMotion",
    "WheelParams",
    "initial_state",
    "load_inputs_csv",
    "load_pulse_csv",
    "original_inputs",
    "pack_parameters",
    "simulate_many",
    "vehicle_motion",
]
