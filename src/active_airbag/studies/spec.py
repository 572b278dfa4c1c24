"""Study files: the axes of an envelope study, its strategies and what it keeps.

A study file (TOML)::

    name = "envelope"                 # the study's name
    version = 1
    base = "frontal-barrier"          # a registered scenario, or a scenario file (relative to this file)
    strategies = ["conventional", "output_switching"]   # what runs on every scenario
    reference = ["causal", "oracle"]  # the controlled strategies' references (default: causal)
    dead_zone_g = 2.0                 # output switching's dead zone (default 2 g)
    control_start = "contact"         # control from head-bag contact when before 35 ms (default), or "fixed"
    bound_evaluations = 3000          # also each crash's achievable bound (airbag bound), that many runs (optional)
    plan_evaluations = 1500           # the "planned" strategy's search per plan (default 1500)
    batch_size = 24                   # runs per task on the cluster (optional)
    outputs = ["hic36", "nij"]        # figure columns to keep (optional; all by default)

    [axes]                            # the full factorial over these
    occupant = ["hiii-5f", "hiii-50m", "hiii-95m"]
    seat = ["forward", "mid", "rear"]
    impact_speed_kmh = [40, 48, 56, 64]
    "airbag.depth_m" = {start = 0.32, stop = 0.40, num = 3}    # a range: num points, ends included
    "inputs.vent_area_m2" = {start = 1e-3, stop = 3e-3, step = 5e-4}

    [sample]                          # optional: a Latin hypercube, crossed with the axes
    n = 200
    seed = 1
    [sample.ranges]
    impact_speed_kmh = [32, 64]
    "inputs.inflator_gas_mass_kg" = [0.022, 0.032]

Axis names: ``occupant`` (a preset, :mod:`active_airbag.crash.occupants`),
``seat`` (``forward`` / ``mid`` / ``rear``), ``belted`` (true / false),
``impact_speed_kmh`` (the pulse's impact speed, km/h at this edge),
``crash`` (``full-frontal`` / ``offset``: the barrier pulse's structure
share, :data:`CRASH_MODES`), ``fault`` (a list of inline tables of
:class:`~active_airbag.crash.sensors.FaultParams`, e.g.
``{kind = "sensor_bias", magnitude = 98.1, onset_s = 0.037}``) and
``group.field`` for any scalar parameter of a scenario (SI, as in scenario
files). Everything is checked before any run starts.

A study may run an FMU instead of the embedded model (FMI 2.0
co-simulation, :class:`~active_airbag.fmi.FmuPlant`)::

    plant = "occupant-model.fmu"      # relative to this file; instead of base
    plant_mapping = "mapping.toml"    # optional (active_airbag.fmi.load_mapping)

    [axes]
    "fmu.impact_speed" = [11.1, 13.3, 15.6]   # the FMU's own parameters, set before each run

Its axes are ``fmu.<parameter>``: the FMU's parameters (causality
``parameter``, fixed or tunable), not those that describe the plant.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import math
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..constants import GRAVITY_MPS2
from ..crash.occupants import OCCUPANTS, with_occupant
from ..crash.parameters import SEAT_POSITIONS
from ..crash.pulse import AnalyticPulse, BarrierPulse
from ..crash.scenario import SECTIONS, Scenario
from ..crash.sensors import FaultParams
from ..errors import InputFileError, ParameterError, ScenarioError
from ..textfiles import read_toml

__all__ = [
    "CRASH_MODES",
    "FMU_AXIS_PREFIX",
    "MAX_AXIS_POINTS",
    "MAX_RUNS",
    "MAX_SAMPLES",
    "REFERENCES",
    "STRATEGIES",
    "Axis",
    "RunPoint",
    "StudyPlant",
    "StudySpec",
    "apply_point",
    "load_study",
    "study_points",
    "with_controllers",
]

CRASH_MODES = {"full-frontal": 1.0, "offset": 0.6}
"""The ``crash`` axis: the share of the front structure a barrier pulse engages (docs/model.md)."""

STRATEGIES = (
    "conventional",
    "output_switching",
    "output_switching_estimated",
    "output_switching_monitored",
    "planned",
    "planned_monitored",
)
"""Strategies a study can run: the conventional airbag; output switching of both inputs (thesis chapter 4) on
the head sensor, on the head's acceleration estimated from the car's signals (:mod:`active_airbag.estimation`),
and on the head sensor with the monitor and its fallback (:mod:`active_airbag.controllers.monitor`); planned
control, the best schedule for the crash its reference knows, corrected by both controllers
(:mod:`active_airbag.loop.plan`), without and with the monitor."""

REFERENCES = ("causal", "oracle")
"""Where a controlled strategy's reference comes from (:mod:`active_airbag.reference.causal`)."""

SPECIAL_AXES = ("occupant", "seat", "belted", "impact_speed_kmh", "crash", "fault")
_TOP_KEYS = (
    "name",
    "version",
    "description",
    "base",
    "plant",
    "plant_mapping",
    "strategies",
    "reference",
    "dead_zone_g",
    "control_start",
    "bound_evaluations",
    "plan_evaluations",
    "batch_size",
    "outputs",
    "axes",
    "sample",
)
FMU_AXIS_PREFIX = "fmu."
"""Axes of an FMU study: ``fmu.<the FMU's parameter>``."""
MAX_RUNS = 10_000_000
"""The most runs one study may hold (its points, counted before any is made, times its strategies)."""
MAX_AXIS_POINTS = 100_000
"""The most values one axis may have: a range's ``num``, or the points its ``step`` gives (checked first)."""
MAX_SAMPLES = 100_000
"""The most points ``[sample] n`` may ask for (checked before they are drawn)."""


@dataclass(frozen=True)
class Axis:
    """One axis: a parameter name and its values (in the study file's units)."""

    name: str
    values: tuple[Any, ...]


@dataclass(frozen=True)
class RunPoint:
    """One run: its place in the study, its axis values, its strategy and (controlled) its reference."""

    index: int
    values: tuple[tuple[str, Any], ...]
    strategy: str
    reference: str = ""

    def as_dict(self) -> dict[str, Any]:
        """The axis values by name."""
        return dict(self.values)


@dataclass(frozen=True)
class StudyPlant:
    """The FMU a study runs on instead of the embedded model.

    Attributes
    ----------
    path : str
        The ``.fmu`` file (absolute).
    mapping : str or None
        Its mapping file (absolute), if any.
    digest : str
        SHA-256 of the FMU and the mapping's bytes: the run keys change when either does.
    """

    path: str
    mapping: str | None
    digest: str

    def open(self, start_values: dict[str, float] | None = None) -> Any:
        """The FMU as a plant (:class:`~active_airbag.fmi.FmuPlant`), once per process, with these start values."""
        return _open_fmu(self.path, self.mapping, self.digest).with_start_values(start_values or {})


@functools.lru_cache(maxsize=4)
def _open_fmu(path: str, mapping: str | None, digest: str) -> Any:
    from ..fmi import FmuPlant, load_mapping

    del digest  # part of the cache key only
    return FmuPlant(path, load_mapping(mapping) if mapping else None)


@dataclass(frozen=True)
class StudySpec:
    """A parsed, checked study file.

    Attributes
    ----------
    name : str
    version : int
    description : str
    base : Scenario or None
        The scenario every run starts from (None for an FMU study).
    base_label : str
        How the study file named it (or the FMU).
    axes : tuple of Axis
        The factorial axes.
    samples : tuple of dict
        The Latin hypercube's points (empty without ``[sample]``).
    strategies : tuple of str
    batch_size : int or None
        Runs per cluster task; chosen from the run count when None.
    outputs : tuple of str or None
        Figure columns to keep; all when None.
    source : dict
        The file's content, for ``study.json``.
    plant : StudyPlant or None
        The FMU the study runs on, if not the embedded model.
    references : tuple of str
        The references of the controlled strategies (:data:`REFERENCES`).
    dead_zone_mps2 : float
        Output switching's dead zone [m/s^2].
    start_at_contact : bool
        Whether control starts at head-bag contact when that comes before t_c
        (:class:`~active_airbag.reference.ReferenceDesign`).
    controllers : tuple or None
        The inflator's and the vent's loop-shaping controllers, designed on
        the base scenario before the runs (:func:`with_controllers`).
    bound_evaluations : int
        Crash runs of each controlled crash's achievable bound (:mod:`active_airbag.loop.bound`;
        ``bound_hic36`` and ``controlled_to_bound`` in its rows); 0 for none.
    plan_evaluations : int or None
        Crash runs of each plan's search for the ``planned`` strategy
        (:class:`~active_airbag.loop.plan.PlannedReference`); None for its default.
    """

    name: str
    version: int
    description: str
    base: Scenario | None
    base_label: str
    axes: tuple[Axis, ...]
    samples: tuple[dict[str, float], ...]
    strategies: tuple[str, ...]
    batch_size: int | None
    outputs: tuple[str, ...] | None
    source: dict[str, Any]
    plant: StudyPlant | None = None
    references: tuple[str, ...] = ("causal",)
    dead_zone_mps2: float = 2.0 * GRAVITY_MPS2
    controllers: tuple[Any, Any] | None = None
    start_at_contact: bool = True
    bound_evaluations: int = 0
    plan_evaluations: int | None = None

    @property
    def controlled(self) -> bool:
        """Whether a controlled strategy runs (and needs its controllers designed)."""
        return any(s != "conventional" for s in self.strategies)

    @property
    def run_count(self) -> int:
        """Runs in the study: axes' product x samples x strategies."""
        n = math.prod(len(a.values) for a in self.axes) * max(len(self.samples), 1)
        return n * sum(1 if s == "conventional" else len(self.references) for s in self.strategies)

    @property
    def axis_names(self) -> tuple[str, ...]:
        """Every axis name, factorial first, then the sampled ones."""
        sampled = tuple(self.samples[0]) if self.samples else ()
        return tuple(a.name for a in self.axes) + tuple(k for k in sampled if k not in {a.name for a in self.axes})


def _field_value(scenario: Scenario, name: str) -> Any:
    group, _, field = name.partition(".")
    return getattr(getattr(scenario, group), field)


def _check_axis_name(base: Scenario | None, name: str, where: str) -> None:
    if base is None:  # an FMU study: the FMU's parameters, checked against the FMU once all are known
        if not name.startswith(FMU_AXIS_PREFIX) or name == FMU_AXIS_PREFIX:
            raise ScenarioError(f"{where} {name!r}: an FMU study's axes are fmu.<the FMU's parameter>")
        return
    if name.startswith(FMU_AXIS_PREFIX):
        raise ScenarioError(f"{where} {name!r}: fmu.* axes need plant = '<file.fmu>' instead of a base scenario")
    if name in SPECIAL_AXES:
        return
    group, dot, field = name.partition(".")
    if not dot or group not in SECTIONS:
        raise ScenarioError(
            f"{where} {name!r}: unknown axis; use one of {', '.join(SPECIAL_AXES)} or group.field "
            f"with a group of {', '.join(SECTIONS)}"
        )
    obj = getattr(base, group)
    names = [f.name for f in dataclasses.fields(obj)]
    if field not in names:
        raise ScenarioError(f"{where} {name!r}: [{group}] has no {field!r}; it has {', '.join(sorted(names))}")
    current = getattr(obj, field)
    if isinstance(current, str) or (current is not None and not isinstance(current, (int, float))):
        raise ScenarioError(f"{where} {name!r}: not a number a study can vary")


def _check_value(name: str, value: Any, where: str) -> Any:
    allowed: dict[str, Any] = {
        "occupant": tuple(OCCUPANTS),
        "seat": tuple(SEAT_POSITIONS),
        "crash": tuple(CRASH_MODES),
    }
    if name in allowed:
        if value not in allowed[name]:
            raise ScenarioError(f"{where} {name} = {value!r}: must be one of {', '.join(allowed[name])}")
        return value
    if name == "belted":
        if not isinstance(value, bool):
            raise ScenarioError(f"{where} belted = {value!r}: must be true or false")
        return value
    if name == "fault":
        return _fault(value, where)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{where} {name} = {value!r}: must be a finite number")
    return float(value) if isinstance(value, float) or name == "impact_speed_kmh" else value


def _fault(value: Any, where: str) -> FaultParams:
    """A ``fault`` axis value: an inline table of :class:`FaultParams` fields."""
    names = [f.name for f in dataclasses.fields(FaultParams)]
    if not isinstance(value, dict) or set(value) - set(names) or "kind" not in value:
        raise ScenarioError(f"{where} fault = {value!r}: must be a table with kind and any of {', '.join(names)}")
    for key, item in value.items():
        if key != "kind" and (isinstance(item, bool) or not isinstance(item, (int, float))):
            raise ScenarioError(f"{where} fault {key} = {item!r}: must be a number")
    try:
        fields: dict[str, Any] = {k: float(v) if k in ("magnitude", "onset_s") else v for k, v in value.items()}
        return FaultParams(**fields)
    except ParameterError as exc:
        raise ScenarioError(f"{where} {exc}") from None


def _range_values(name: str, table: dict[str, Any]) -> tuple[float, ...]:
    where = f"[axes] {name}"
    keys = set(table)
    if not keys <= {"start", "stop", "num", "step"} or not {"start", "stop"} <= keys or len(keys) != 3:
        raise ScenarioError(f"{where} = {table!r}: a range is {{start, stop, num}} or {{start, stop, step}}")
    start, stop = (_check_value(name, table[k], where) for k in ("start", "stop"))
    if "num" in table:
        num = table["num"]
        if isinstance(num, bool) or not isinstance(num, int) or not 1 <= num <= MAX_AXIS_POINTS:
            raise ScenarioError(f"{where} num = {num!r}: must be an integer in [1, {MAX_AXIS_POINTS}]")
        return tuple(float(v) for v in np.linspace(start, stop, num))
    step = _check_value(name, table["step"], where)
    if step == 0 or (stop - start) / step < 0:
        raise ScenarioError(f"{where}: step = {step!r} does not go from {start!r} to {stop!r}")
    points = (stop - start) / step + 1e-9
    if not math.isfinite(points) or points >= MAX_AXIS_POINTS:
        raise ScenarioError(
            f"{where}: step = {step!r} gives {points:.3g} points from {start!r} to {stop!r}; "
            f"at most {MAX_AXIS_POINTS} (a larger step)"
        )
    count = math.floor(points) + 1
    return tuple(float(start + i * step) for i in range(count))


def _axes(base: Scenario | None, table: Any) -> tuple[Axis, ...]:
    if not isinstance(table, dict):
        raise ScenarioError("study file: axes must be a table [axes]")
    out = []
    for name, spec in table.items():
        _check_axis_name(base, name, "[axes]")
        if isinstance(spec, dict) and name != "fault":
            values = _range_values(name, spec)
        elif isinstance(spec, list):
            values = tuple(_check_value(name, v, f"[axes] {name}:") for v in spec)
        else:
            values = (_check_value(name, spec, "[axes]"),)
        if not values:
            raise ScenarioError(f"[axes] {name}: no values (an empty axis or a range with no points)")
        out.append(Axis(name=name, values=values))
    return tuple(out)


def _samples(base: Scenario | None, table: Any) -> tuple[dict[str, float], ...]:
    if table is None:
        return ()
    if isinstance(table, dict) and set(table) - {"n", "seed", "ranges"}:
        unknown = ", ".join(sorted(set(table) - {"n", "seed", "ranges"}))
        raise ScenarioError(f"[sample] {unknown}: unknown key; [sample] has n, seed and a table [sample.ranges]")
    if not isinstance(table, dict) or "ranges" not in table:
        raise ScenarioError("study file: [sample] has n, seed and a table [sample.ranges]")
    n, seed = table.get("n", 100), table.get("seed", 0)
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_SAMPLES:
        raise ScenarioError(f"[sample] n = {n!r}: must be an integer in [1, {MAX_SAMPLES}]")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"[sample] seed = {seed!r}: must be an integer >= 0")
    ranges = table["ranges"]
    if not isinstance(ranges, dict) or not ranges:
        raise ScenarioError("[sample.ranges]: must name at least one axis = [low, high]")
    lows, highs, checked = [], [], {}
    for name, bounds in ranges.items():
        _check_axis_name(base, name, "[sample.ranges]")
        if name in ("occupant", "seat", "belted", "crash", "fault"):
            raise ScenarioError(f"[sample.ranges] {name}: a category cannot be sampled; list it under [axes]")
        if not (isinstance(bounds, list) and len(bounds) == 2):
            raise ScenarioError(f"[sample.ranges] {name} = {bounds!r}: must be [low, high]")
        low, high = (_check_value(name, v, f"[sample.ranges] {name}:") for v in bounds)
        if not low < high:
            raise ScenarioError(f"[sample.ranges] {name} = {bounds!r}: low must be below high")
        lows.append(low)
        highs.append(high)
        checked[name] = (low, high)
    if base is not None:
        _refuse_ranges_out_of_range(base, checked)
    from scipy.stats import qmc

    unit = qmc.LatinHypercube(d=len(lows), seed=np.random.default_rng(seed)).random(n)
    points = qmc.scale(unit, lows, highs)
    return tuple({k: float(v) for k, v in zip(ranges, row, strict=True)} for row in points)


def _base(data: dict[str, Any], folder: Path) -> tuple[Scenario, str]:
    from ..scenarios import DEFAULT_SCENARIO, get_scenario, load_scenario

    label = data.get("base", DEFAULT_SCENARIO)
    if not isinstance(label, str):
        raise ScenarioError(f"study file: base = {label!r}: must be a scenario name or a .toml file")
    if label.endswith(".toml"):
        p = Path(label)
        return load_scenario(p if p.is_absolute() else folder / p), label
    return get_scenario(label), label


def _plant(data: dict[str, Any], folder: Path) -> StudyPlant | None:
    if "plant" not in data:
        if "plant_mapping" in data:
            raise ScenarioError("study file: plant_mapping needs plant = '<file.fmu>'")
        return None
    if "base" in data:
        raise ScenarioError("study file: plant and base exclude each other (an FMU carries its own model)")
    paths: list[str | None] = []
    for key in ("plant", "plant_mapping"):
        value = data.get(key)
        if value is None:
            paths.append(None)
            continue
        if not isinstance(value, str) or not value:
            raise ScenarioError(f"study file: {key} = {value!r}: must be a file name")
        p = Path(value)
        paths.append(os.path.abspath(p if p.is_absolute() else folder / p))
    fmu, mapping = paths
    assert fmu is not None
    digest = hashlib.sha256()
    for path in (fmu, mapping):
        if path is None:
            continue
        try:
            with open(path, "rb") as f:
                digest.update(hashlib.file_digest(f, "sha256").digest())
        except OSError as exc:
            key = "plant" if path == fmu else "plant_mapping"
            raise InputFileError(f"study file: {key} {path!r} cannot be read ({exc.strerror or exc})") from None
    return StudyPlant(path=fmu, mapping=mapping, digest=digest.hexdigest())


def _strategies(value: Any) -> tuple[str, ...]:
    items = ["conventional"] if value is None else value
    if not isinstance(items, list) or not items:
        raise ScenarioError(f"study file: strategies = {value!r}: must be a non-empty list")
    for s in items:
        if s not in STRATEGIES:
            raise ScenarioError(f"study file: strategy {s!r}: must be one of {', '.join(STRATEGIES)}")
    return tuple(dict.fromkeys(items))


def _references(value: Any) -> tuple[str, ...]:
    items = ["causal"] if value is None else [value] if isinstance(value, str) else value
    if not isinstance(items, list) or not items or any(r not in REFERENCES for r in items):
        raise ScenarioError(f"study file: reference = {value!r}: must be one or a list of {', '.join(REFERENCES)}")
    return tuple(dict.fromkeys(items))


def _dead_zone(value: Any) -> float:
    if value is None:
        return 2.0 * GRAVITY_MPS2
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 20.0:
        raise ScenarioError(f"study file: dead_zone_g = {value!r}: must be a number in [0, 20] g")
    return float(value) * GRAVITY_MPS2


def _bound_evaluations(value: Any) -> int:
    if value is None:
        return 0
    if isinstance(value, bool) or not isinstance(value, int) or not (value == 0 or 20 <= value <= 1_000_000):
        raise ScenarioError(
            f"study file: bound_evaluations = {value!r}: must be 0 (no bound) or an integer in [20, 1000000]"
        )
    return value


def _plan_evaluations(value: Any) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or not 20 <= value <= 1_000_000:
        raise ScenarioError(f"study file: plan_evaluations = {value!r}: must be an integer in [20, 1000000]")
    return value


def _control_start(value: Any) -> bool:
    if value is None or value == "contact":
        return True
    if value == "fixed":
        return False
    raise ScenarioError(f"study file: control_start = {value!r}: must be 'contact' or 'fixed'")


def with_controllers(spec: StudySpec) -> StudySpec:
    """``spec`` with the inflator's and vent's controllers designed on its base scenario (identification and tuning).

    One design for the whole study (thesis chapters 2-3 on the base): the
    controllers of every run are the same. Without a controlled strategy,
    ``spec`` itself.
    """
    if not spec.controlled or spec.controllers is not None:
        return spec
    from ..crash.model import CrashModel
    from ..workflow import design_inputs

    assert spec.base is not None
    model = CrashModel(spec.base)
    designs = design_inputs(model, ["inflator", "vent"], baseline=model.simulate())  # kept per process
    pair = (designs["inflator"].design.controller, designs["vent"].design.controller)
    return dataclasses.replace(spec, controllers=pair)


def _outputs(value: Any) -> tuple[str, ...] | None:
    from .columns import FIGURE_COLUMNS

    if value is None:
        return None
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ScenarioError(f"study file: outputs = {value!r}: must be a list of figure names")
    unknown = [v for v in value if v not in FIGURE_COLUMNS]
    if unknown:
        raise ScenarioError(f"study file: unknown output(s) {', '.join(unknown)}; known: {', '.join(FIGURE_COLUMNS)}")
    return tuple(value)


def study_from_dict(data: dict[str, Any], *, folder: Path, default_name: str) -> StudySpec:
    """A study from a parsed study file (see the module docstring)."""
    unknown = sorted(set(data) - set(_TOP_KEYS))
    if unknown:
        raise ScenarioError(f"study file: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(_TOP_KEYS)}")
    plant = _plant(data, folder)
    base, label = (None, os.path.basename(plant.path)) if plant is not None else _base(data, folder)
    if "axes" not in data and "sample" not in data:
        raise ScenarioError("study file: needs [axes] or [sample]")
    axes = _axes(base, data.get("axes", {}))
    samples = _samples(base, data.get("sample"))
    if not axes and not samples:
        raise ScenarioError("study file: [axes] is empty and nothing is sampled: name at least one axis to vary")
    overlap = {a.name for a in axes} & (set(samples[0]) if samples else set())
    if overlap:
        raise ScenarioError(f"study file: {', '.join(sorted(overlap))} is both an axis and sampled")
    batch = data.get("batch_size")
    if batch is not None and (isinstance(batch, bool) or not isinstance(batch, int) or not 1 <= batch <= 10_000):
        raise ScenarioError(f"study file: batch_size = {batch!r}: must be an integer in [1, 10000]")
    name, version = data.get("name", default_name), data.get("version", 1)
    if not isinstance(name, str) or not name:
        raise ScenarioError(f"study file: name = {name!r}: must be a non-empty string")
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise ScenarioError(f"study file: version = {version!r}: must be an integer >= 1")
    spec = StudySpec(
        name=name,
        version=version,
        description=str(data.get("description", "")),
        base=base,
        base_label=label,
        axes=axes,
        samples=samples,
        strategies=_strategies(data.get("strategies")),
        batch_size=batch,
        outputs=_outputs(data.get("outputs")),
        source=data,
        plant=plant,
        references=_references(data.get("reference")),
        dead_zone_mps2=_dead_zone(data.get("dead_zone_g")),
        start_at_contact=_control_start(data.get("control_start")),
        bound_evaluations=_bound_evaluations(data.get("bound_evaluations")),
        plan_evaluations=_plan_evaluations(data.get("plan_evaluations")),
    )
    if plant is not None and spec.controlled:
        raise ScenarioError(
            "study file: a controlled strategy needs the embedded model (its reference predicts the crash with it); "
            "an FMU study runs the conventional airbag"
        )
    if spec.run_count > MAX_RUNS:
        raise ScenarioError(f"study file: {spec.run_count} runs: at most {MAX_RUNS} in one study")
    if plant is not None:
        first = next(study_points(spec)).as_dict()  # every axis: names the FMU lacks fail here
        fmu = plant.open({k.removeprefix(FMU_AXIS_PREFIX): v for k, v in first.items()})
        _refuse_fmu_values_out_of_range(fmu, axes, samples)
        return spec
    assert base is not None
    _refuse_values_out_of_range(base, axes)
    for point in itertools.islice(study_points(spec), 0, None, max(1, spec.run_count // 64)):
        try:  # a sample of the points, so that an axis no scenario takes fails before any run
            apply_point(base, point.as_dict())
        except ParameterError:
            pass  # an invalid point is a row of the study, not the end of it
    return spec


_OWN_FIELDS = {"impact_speed_kmh": "pulse.impact_speed_mps"}
"""The parameter an axis of another name sets, as the validation names it."""

_CHECKED_POINTS = 1000
"""An axis with more values has its smallest and largest checked alone (a range's values are monotonic)."""


def _refuse_values_out_of_range(base: Scenario, axes: Sequence[Axis]) -> None:
    """Refuse an axis value outside its own parameter's range: it fails at every point of the study.

    Each value is applied alone to the base. Where the only problem is the
    axis's own parameter (its range, not a combination with another axis's
    value), no point of the study could take it, and the study stops before
    its first run, naming the axis, the value and the range. A value that
    fails only together with others stays an ``invalid`` row.
    """
    for axis in axes:
        if axis.name in ("occupant", "seat", "belted", "crash"):
            continue  # categories, checked when read
        values: Sequence[Any] = axis.values
        if len(values) > _CHECKED_POINTS:
            values = (min(values), max(values))
        for value in values:
            problem = _own_range_problem(base, axis.name, value)
            if problem is not None:
                raise ScenarioError(f"[axes] {problem} (at every point of the study)")


def _refuse_fmu_values_out_of_range(fmu: Any, axes: Sequence[Axis], samples: Sequence[dict[str, float]]) -> None:
    """Refuse an ``fmu.*`` axis value, or a sampled value, outside the range the FMU declares for its parameter.

    Each value is set alone (:meth:`~active_airbag.fmi.FmuPlant.with_start_values`) before any run; of a
    sampled parameter, the smallest and the largest value drawn.
    """
    checks: list[tuple[str, str, Sequence[Any]]] = [(f"[axes] {a.name}", a.name, a.values) for a in axes]
    checks += [
        (f"[sample.ranges] {k}", k, (min(p[k] for p in samples), max(p[k] for p in samples)))
        for k in (samples[0] if samples else {})
    ]
    for where, name, values in checks:
        if len(values) > _CHECKED_POINTS:
            values = (min(values), max(values))
        for value in values:
            try:
                fmu.with_start_values({name.removeprefix(FMU_AXIS_PREFIX): value})
            except InputFileError as exc:
                raise ScenarioError(f"{where}: {exc}") from None


def _own_range_problem(base: Scenario, name: str, value: Any) -> str | None:
    """What is wrong with ``name = value`` applied alone to ``base``, where only its own parameter is; else None."""
    own = _OWN_FIELDS.get(name, name)
    try:
        apply_point(base, {name: value})
    except ParameterError as exc:
        problems = str(exc).removeprefix("invalid parameters: ").split("; ")
        names = [p.split(" = ", 1)[0] for p in problems]
        if all(n == own or (name == "fault" and n.startswith("fault.")) for n in names):
            shown = value if name != "fault" else f"{{kind = {value.kind!r}, ...}}"
            head = "" if own == name else f"{name} = {shown}: "
            return f"{head}{problems[0]}"
    return None


def _refuse_ranges_out_of_range(base: Scenario, ranges: dict[str, tuple[float, float]]) -> None:
    """Refuse a sampled range that reaches beyond its own parameter's range.

    The ends are checked a hair inside the range (a sample never lies on
    them), so ``[0, 64]`` for a speed that must be above 0 is a range, while
    ``[-64, 32]`` is refused, naming the end and the allowed range.
    """
    for name, (low, high) in ranges.items():
        inset = 1e-9 * (high - low)
        for end, value in ((low, low + inset), (high, high - inset)):
            problem = _own_range_problem(base, name, value)
            if problem is not None:
                shown = _own_range_problem(base, name, end) or problem  # the end itself, as the user wrote it
                raise ScenarioError(f"[sample.ranges] {name} = [{low:g}, {high:g}]: {shown}")


BUILTIN_STUDIES = ("envelope-v1", "envelope-control-v1", "envelope-estimated-v1", "envelope-planned-v1")
"""Study files shipped with the package (``airbag sweep envelope-v1``)."""


def load_study(name_or_path: str | Path) -> StudySpec:
    """A study file, or one shipped with the package by name (:data:`BUILTIN_STUDIES`)."""
    text = str(name_or_path)
    if text in BUILTIN_STUDIES or (text.removesuffix("-v1") + "-v1" in BUILTIN_STUDIES and not text.endswith(".toml")):
        key = text if text in BUILTIN_STUDIES else text + "-v1"
        path = Path(__file__).with_name(f"{key}.toml")
    else:
        path = Path(text)
    data = read_toml(path, label="study file")
    return study_from_dict(data, folder=path.parent, default_name=path.stem)


def study_points(spec: StudySpec) -> Iterator[RunPoint]:
    """Every run of the study in a fixed order (axes, then samples, then strategies)."""
    index = 0
    names = [a.name for a in spec.axes]
    for combo in itertools.product(*(a.values for a in spec.axes)):
        for sample in spec.samples or ({},):
            values = tuple(zip(names, combo, strict=True)) + tuple(sample.items())
            for strategy in spec.strategies:
                for reference in ("",) if strategy == "conventional" else spec.references:
                    yield RunPoint(index=index, values=values, strategy=strategy, reference=reference)
                    index += 1


def apply_point(base: Scenario, values: dict[str, Any]) -> Scenario:
    """``base`` with the axis values of one run: occupant first, then the seat, then the rest.

    Raises
    ------
    ParameterError
        A value out of its parameter's range (the run is then ``invalid``).
    ScenarioError
        An axis the base scenario cannot take (a ``crash`` axis without a
        barrier pulse, a speed for a measured pulse): the study stops
        before any run.
    """
    s = base
    if "occupant" in values:
        s = with_occupant(s, values["occupant"])
    seat = s.seat
    if "seat" in values:
        seat = dataclasses.replace(seat, track_offset_m=SEAT_POSITIONS[values["seat"]])
    if "belted" in values:
        seat = dataclasses.replace(seat, belted=values["belted"])
    groups: dict[str, dict[str, Any]] = {}
    for name, value in values.items():
        if "." in name:
            group, _, field = name.partition(".")
            current = _field_value(base, name)
            groups.setdefault(group, {})[field] = int(value) if isinstance(current, int) else float(value)
    pulse = s.pulse
    if "crash" in values:
        if not isinstance(pulse, BarrierPulse):
            raise ScenarioError(
                f"crash = {values['crash']!r}: needs a barrier pulse (the base has {type(pulse).__name__})"
            )
        pulse = dataclasses.replace(pulse, structure_share=CRASH_MODES[values["crash"]])
    if "impact_speed_kmh" in values:
        if not isinstance(pulse, (AnalyticPulse, BarrierPulse)):
            raise ScenarioError("impact_speed_kmh: a measured pulse has its own speed; use a barrier or analytic base")
        pulse = dataclasses.replace(pulse, impact_speed_mps=float(values["impact_speed_kmh"]) / 3.6)
    changes: dict[str, Any] = {"seat": seat, "pulse": pulse}
    if "fault" in values:
        changes["fault"] = values["fault"]
    for group, fields in groups.items():
        current = changes.get(group, getattr(s, group))
        changes[group] = dataclasses.replace(current, **fields)
    return dataclasses.replace(s, **changes)
