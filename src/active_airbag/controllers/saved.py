"""A controller design kept in a file: designed once on a design crash, read back to control other crashes.

A car's controllers are designed before the crash, on a design crash; every
crash the car then meets is controlled by those same controllers. ``airbag
design --out DIR`` writes them as ``DIR/design.json``; ``airbag simulate
--design FILE`` reads them instead of designing on the crash it runs. The
file names its design crash by scenario and by a digest of the crash model's
numbers (:func:`crash_digest`: every packed parameter, the initial state,
the pulse's samples, the original inputs, the actuators and the run's
settings), so that a run can tell whether it is the design crash
itself (where the reference may know the whole crash) or another crash
(where it must be causal).

The file is JSON::

    {"kind": "active-airbag controller design", "version": 1,
     "toolkit": "0.1.0",
     "design_crash": {"scenario": "thesis-baseline-v1", "digest": "..."},
     "control_dt_s": 0.0001,
     "controllers": {"inflator": {"gain": ..., "integrator_hz": ...,
                                  "lowpass_hz": ..., "lowpass_damping": ...},
                     "vent": {...}}}
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..errors import AirbagError, InputFileError
from .loopshaping import LoopShapingController

__all__ = ["DESIGN_FILE_KIND", "MAX_DESIGN_FILE_BYTES", "SavedDesign", "crash_digest", "read_design"]

DESIGN_FILE_KIND = "active-airbag controller design"
DESIGN_FILE_VERSION = 1
MAX_DESIGN_FILE_BYTES = 1_000_000
"""A design file is a few hundred bytes; larger files are refused before they are read."""

_CHANNELS = ("inflator", "vent")
_TOP_KEYS = ("kind", "version", "toolkit", "design_crash", "control_dt_s", "controllers")


def crash_digest(model: Any) -> str:
    """SHA-256 of what decides an embedded crash: its parameters, initial state, pulse, inputs, actuators, run.

    The packed parameters, the initial state, the pulse's samples, the
    original inputs at the control instants, the actuators and the run's
    control period, end and substeps: two crashes with the same digest run
    the same for any input schedule.

    Parameters
    ----------
    model : CrashModel
        The embedded crash model.

    Returns
    -------
    str
        Hex digest.
    """
    from ..crash.model import initial_state

    digest = hashlib.sha256()
    dt = model.info.control_dt_s
    sim = model.scenario.simulation
    run = np.array([dt, sim.end_time_s, float(sim.substeps)])
    inputs = model.original_inputs().sample(model.instants())
    numbers = (model.params, initial_state(model.scenario), *model.pulse_table, *inputs)
    for array in (*numbers, model.scenario.actuators.vector(dt), run):
        digest.update(np.ascontiguousarray(array, dtype=float).tobytes())
    return digest.hexdigest()


@dataclass(frozen=True)
class SavedDesign:
    """Controllers designed on one crash (module docstring).

    Attributes
    ----------
    scenario : str
        The design crash's scenario.
    digest : str
        :func:`crash_digest` of the design crash ("" for a plant other than the embedded model).
    control_dt_s : float
        The control period the controllers were designed for [s].
    controllers : dict of str to LoopShapingController
        Each input's controller, by name (``inflator``, ``vent``).
    """

    scenario: str
    digest: str
    control_dt_s: float
    controllers: Mapping[str, LoopShapingController]

    def to_json(self) -> dict[str, object]:
        """The file's content."""
        return {
            "kind": DESIGN_FILE_KIND,
            "version": DESIGN_FILE_VERSION,
            "toolkit": __version__,
            "design_crash": {"scenario": self.scenario, "digest": self.digest},
            "control_dt_s": self.control_dt_s,
            "controllers": {name: asdict(c) for name, c in self.controllers.items()},
        }

    def write(self, path: str | Path) -> Path:
        """Write the design as JSON to ``path`` (a new file; the caller checks the place)."""
        out = Path(path)
        out.write_text(json.dumps(self.to_json(), indent=2) + "\n")
        return out

    def is_design_crash(self, model: Any) -> bool:
        """Whether ``model`` is this design's own crash (the same numbers)."""
        return bool(self.digest) and hasattr(model, "params") and crash_digest(model) == self.digest


def _field(where: str, table: Any, key: str, kind: type | tuple[type, ...]) -> Any:
    if not isinstance(table, dict) or key not in table:
        raise InputFileError(f"{where}: {key!r} is missing")
    value = table[key]
    if not isinstance(value, kind) or isinstance(value, bool):
        raise InputFileError(f"{where}: {key} = {value!r}: wrong type")
    return value


def read_design(path: str | Path) -> SavedDesign:
    """Read a design file (module docstring).

    Raises
    ------
    InputFileError
        A file that cannot be read, is too large, is not JSON, is not a
        design file of this version, or holds a missing, unknown or
        out-of-range value; the message names the file, the field and the value.
    """
    p = Path(path)
    where = f"design file {str(p)!r}"
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise InputFileError(f"{where}: {exc.strerror or exc}") from None
    if not p.is_file():
        raise InputFileError(f"{where}: not a file")
    if size > MAX_DESIGN_FILE_BYTES:
        raise InputFileError(f"{where}: {size} bytes; a design file has at most {MAX_DESIGN_FILE_BYTES}")
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputFileError(f"{where}: not a JSON design file ({type(exc).__name__})") from None
    if not isinstance(data, dict) or data.get("kind") != DESIGN_FILE_KIND:
        raise InputFileError(f"{where}: kind must be {DESIGN_FILE_KIND!r} (written by airbag design --out)")
    unknown = sorted(str(k) for k in data if k not in _TOP_KEYS)
    if unknown:
        raise InputFileError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(_TOP_KEYS)}")
    if data.get("version") != DESIGN_FILE_VERSION:
        raise InputFileError(f"{where}: version = {data.get('version')!r}: must be {DESIGN_FILE_VERSION}")
    crash = _field(where, data, "design_crash", dict)
    scenario = _field(f"{where}, design_crash", crash, "scenario", str)
    digest = _field(f"{where}, design_crash", crash, "digest", str)
    dt = float(_field(where, data, "control_dt_s", (int, float)))
    if not (math.isfinite(dt) and 0.0 < dt <= 0.01):
        raise InputFileError(f"{where}: control_dt_s = {dt!r}: must be in (0, 0.01] s")
    table = _field(where, data, "controllers", dict)
    if not table:
        raise InputFileError(f"{where}: controllers is empty: it needs inflator, vent or both")
    names = [f.name for f in fields(LoopShapingController)]
    controllers = {}
    for name, values in table.items():
        if name not in _CHANNELS:
            raise InputFileError(f"{where}: controllers.{name}: unknown input; allowed: {', '.join(_CHANNELS)}")
        here = f"{where}, controllers.{name}"
        extra = sorted(str(k) for k in (values if isinstance(values, dict) else {}) if k not in names)
        if extra:
            raise InputFileError(f"{here}: unknown key(s) {', '.join(extra)}; allowed: {', '.join(names)}")
        args = {key: float(_field(here, values, key, (int, float))) for key in names}
        try:
            controllers[name] = LoopShapingController(**args)
        except AirbagError as exc:
            raise InputFileError(f"{here}: {exc}") from None
        if not math.isfinite(args["gain"]) or args["gain"] == 0.0:
            raise InputFileError(f"{here}: gain = {args['gain']!r}: must be a finite, non-zero number")
    return SavedDesign(scenario=scenario, digest=digest, control_dt_s=dt, controllers=controllers)
