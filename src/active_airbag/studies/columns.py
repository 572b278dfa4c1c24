"""The columns of a study's rows: the key columns every row has, and the figures with their types.

The figure columns are the names of ``airbag simulate --json`` (the crash
summary and the injury table, ``*_ratio`` = criterion / the dummy's limit)
and the figures of a controlled run's own (:data:`CONTROL_TYPES`).
"""

from __future__ import annotations

from dataclasses import fields

from ..evaluation import CrashSummary, InjuryTable

__all__ = ["CONTROL_TYPES", "FIGURE_COLUMNS", "FIGURE_TYPES", "KEY_COLUMNS", "RATIOS"]


KEY_COLUMNS = ("occupant", "seat", "impact_speed_kmh", "fault", "strategy", "reference", "run_key", "status", "error")
"""Columns every row has, whatever the axes (``fault``: the scenario's fault kind, ``none`` without one)."""


def _figure_types() -> dict[str, str]:
    out: dict[str, str] = {}
    for f in fields(CrashSummary):
        if f.name == "injury":
            continue
        name = f.name[:-2] + "_ms" if f.name.endswith("_s") else f.name
        out[name] = "bool" if f.type == "bool" else "float"
    for f in fields(InjuryTable):
        if f.name == "limits":
            continue
        out[f.name] = {"bool": "bool", "str | None": "string"}.get(str(f.type), "float")
    for name in RATIOS:
        out[f"{name}_ratio"] = "float"
    out.update(CONTROL_TYPES)
    return out


CONTROL_TYPES = {
    "conventional_hic36": "float",
    "reference_hic36": "float",
    "reference_plateau_mps2": "float",
    "reference_limited_by": "string",
    "control_start_ms": "float",
    "tracking_in_band_percent": "float",
    "fault_magnitude": "float",
    "fault_onset_ms": "float",
    "feedback": "string",
    "estimate_error_rms_mps2": "float",
    "estimate_error_peak_mps2": "float",
    "detected": "bool",
    "t_detect_ms": "float",
    "monitor_reason": "string",
    "fallback": "string",
    "t_emergency_vent_ms": "float",
    "t_stop_guard_ms": "float",
}
"""The figures of a controlled run's own (empty for the conventional airbag): the conventional airbag's HIC36
on the same crash, the reference's perfect-tracking HIC36, its plateau and what limits it, the tracking; the
scenario's fault (magnitude SI, onset), what the loop fed back, its estimate's error against the true head
acceleration, whether, when and why its monitor tripped and where it fell back, and when it fired the
emergency vent and its stop guard first acted
(:class:`~active_airbag.loop.single.SupervisionOutcome`)."""


RATIOS = (
    "hic15",
    "chest_3ms_clip_mps2",
    "chest_deflection_m",
    "neck_tension_n",
    "neck_compression_n",
    "femur_n",
    "nij",
)

FIGURE_TYPES = _figure_types()
"""Every figure column (the ``airbag simulate --json`` names, ``*_ratio`` = criterion / the dummy's limit)."""

FIGURE_COLUMNS = tuple(FIGURE_TYPES)
