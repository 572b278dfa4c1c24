"""Reference head deceleration designed from the crash and the space: from the whole crash, or causally."""

from .causal import BarrierPulseFit, CausalReference, CausalUpdate, OracleReference, ReferenceSource
from .contact import PressureContactDetector
from .design import CommandPlan, ReferenceDesign, ReferenceError, ReferenceProfile, design_reference, smoothstep

__all__ = [
    "BarrierPulseFit",
    "CausalReference",
    "CausalUpdate",
    "CommandPlan",
    "OracleReference",
    "PressureContactDetector",
    "ReferenceDesign",
    "ReferenceError",
    "ReferenceProfile",
    "ReferenceSource",
    "design_reference",
    "smoothstep",
]
