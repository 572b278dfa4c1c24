"""One row per run: the scenario's key columns, the figures, and how the run ended.

Rows are plain dicts of JSON scalars in a fixed schema (:func:`schema`), so
that every Parquet part of a study has the same columns whatever its runs
did. A run that fails is a row (``status`` ``diverged`` or ``invalid`` and
its ``error``), never the end of the study.
"""

from __future__ import annotations

import hashlib
import time
from typing import Any

from .._lanes import LANES
from .._version import __version__
from ..crash import simulate_many
from ..crash.model import CrashModel
from ..crash.sensors import FAULT_MAGNITUDE_UNITS
from ..errors import AirbagError, ParameterError, SimulationDivergedError
from ..evaluation import CrashSummary, summarize
from ..plant import SimulationResult
from .columns import CONTROL_TYPES, FIGURE_COLUMNS, FIGURE_TYPES, KEY_COLUMNS, RATIOS, column_unit
from .spec import FMU_AXIS_PREFIX, RunPoint, StudySpec, apply_point

__all__ = [
    "plan_evaluations",
    "run_batch",
    "run_key",
    "run_key_of_point",
    "run_point",
    "run_points",
    "schema",
]


def plan_evaluations(spec: StudySpec) -> int:
    """Crash runs of each plan's search in the study: its ``plan_evaluations``, or the planner's default."""
    from ..loop.plan import DEFAULT_PLAN_EVALUATIONS  # the planner is imported only where a study plans

    return spec.plan_evaluations or DEFAULT_PLAN_EVALUATIONS


def run_key(spec: StudySpec, point: RunPoint, text: str | None) -> str:
    """A stable hash of the full scenario and the strategy; of the axis values where no scenario could be made.

    Parameters
    ----------
    spec : StudySpec
        The study (its base, and for a controlled run what else decides it).
    point : RunPoint
        The run's axis values, strategy and reference.
    text : str or None
        The scenario's ``repr``: every group and every value (floats in
        their shortest round-trip form), so equal scenarios have equal keys
        in any process; None where no scenario could be made.

    Returns
    -------
    str
        The first 20 hexadecimal digits of a SHA-256.
    """
    basis = text if text is not None else f"{spec.base_label}\n{sorted(point.values)!r}"
    if point.strategy != "conventional":  # what else decides a controlled run
        basis += (
            f"\nreference={point.reference}\ndead_zone={spec.dead_zone_mps2!r}\ncontrollers={spec.controllers!r}"
            f"\nstart_at_contact={spec.start_at_contact}"
        )
        if spec.bound_evaluations:  # the row then carries the crash's bound too
            basis += f"\nbound_evaluations={spec.bound_evaluations}"
        if point.strategy.startswith("planned"):
            basis += f"\nplan_evaluations={plan_evaluations(spec)}"
    return hashlib.sha256(f"{basis}\nstrategy={point.strategy}".encode()).hexdigest()[:20]


def _fmu_basis(spec: StudySpec, point: RunPoint) -> str:
    """What an FMU run is: the FMU's and mapping's bytes and the start values."""
    assert spec.plant is not None
    return f"fmu {spec.plant.digest}\n{sorted(point.values)!r}"


def run_key_of_point(spec: StudySpec, point: RunPoint) -> str:
    """The run key of ``point`` without running it (``--resume``)."""
    if spec.base is None:
        return run_key(spec, point, _fmu_basis(spec, point))
    try:
        text: str | None = repr(apply_point(spec.base, point.as_dict()))
    except AirbagError:
        text = None
    return run_key(spec, point, text)


def _figures(summary: CrashSummary) -> dict[str, Any]:
    data = summary.to_json()
    limits = data.pop("limits")
    assert isinstance(limits, dict)
    ratios = limits["ratios"]
    out = {k: data.get(k) for k in FIGURE_TYPES if not k.endswith("_ratio") and k not in CONTROL_TYPES}
    out.update({f"{k}_ratio": ratios.get(k) for k in RATIOS})
    ncap, euro = summary.us_ncap, summary.euro_ncap
    out.update(
        fmvss208_pass=summary.fmvss208.passes,
        us_ncap_p_joint=None if ncap is None else ncap.joint,
        us_ncap_stars=None if ncap is None else float(ncap.stars),
        euro_ncap_points=None if euro is None else euro.points,
        euro_ncap_max_points=None if euro is None else euro.max_points,
        euro_ncap_capped=None if euro is None else bool(euro.capped_by),
    )
    return out


def _new_row(spec: StudySpec, point: RunPoint) -> dict[str, Any]:
    """The row of ``point`` before its run: the axis values, the strategy, every other column empty."""
    values = point.as_dict()
    row: dict[str, Any] = {k: None for k in KEY_COLUMNS}
    row.update({k: None for k in FIGURE_COLUMNS})
    row.update({name: values.get(name) for name in spec.axis_names})  # also where no scenario can be made
    if "fault" in values:
        row["fault"] = values["fault"].kind
    row["strategy"] = point.strategy
    row["reference"] = point.reference
    return row


def _model_of(spec: StudySpec, point: RunPoint, row: dict[str, Any]) -> CrashModel:
    """The embedded model of ``point`` (``row`` gets the scenario's key columns)."""
    assert spec.base is not None
    scenario = apply_point(spec.base, point.as_dict())
    row["occupant"] = scenario.occupant.preset
    row["seat"] = scenario.seat.position
    row["fault"] = scenario.fault.kind
    speed = getattr(scenario.pulse, "impact_speed_mps", None)
    row["impact_speed_kmh"] = None if speed is None else round(speed * 3.6, 9)
    return CrashModel(scenario)


def _ended(row: dict[str, Any], exc: AirbagError) -> None:
    row["status"] = "diverged" if isinstance(exc, SimulationDivergedError) else "invalid"
    row["error"] = str(exc)


def run_points(spec: StudySpec, points: list[RunPoint]) -> list[dict[str, Any]]:
    """The rows of ``points`` (never raises for a bad scenario or a diverged run).

    The conventional crashes of each ``LANES`` points (every point's, a
    controlled one's as its reference and its comparison) run together in
    blocks (:func:`~active_airbag.crash.simulate_many`), bit-identical to
    running them one by one.
    """
    rows: list[dict[str, Any]] = []
    for start in range(0, len(points), LANES):
        rows += _run_chunk(spec, points[start : start + LANES])
    return rows


def _run_chunk(spec: StudySpec, points: list[RunPoint]) -> list[dict[str, Any]]:
    rows = [_new_row(spec, p) for p in points]
    texts: list[str | None] = [None if spec.base is not None else _fmu_basis(spec, p) for p in points]
    models: dict[int, CrashModel] = {}
    for i, (point, row) in enumerate(zip(points, rows, strict=True)):
        if spec.base is None:
            continue
        try:
            models[i] = _model_of(spec, point, row)
            texts[i] = repr(models[i].scenario)
        except AirbagError as exc:
            _ended(row, exc)
    conventional = dict(zip(models, simulate_many(list(models.values())), strict=True))
    for i, (point, row) in enumerate(zip(points, rows, strict=True)):
        if row["status"] is None:
            try:
                if spec.base is None:
                    result = _run_fmu(spec, point.as_dict(), row)
                else:
                    crash = conventional[i]
                    if isinstance(crash, SimulationDivergedError):
                        raise crash
                    result = _run_scenario(spec, point, models[i], crash, row)
                row.update(_figures(summarize(result)))
                row["status"], row["error"] = "ok", ""
            except AirbagError as exc:
                _ended(row, exc)
        row["run_key"] = run_key(spec, point, texts[i])
    return rows


def run_point(spec: StudySpec, point: RunPoint) -> dict[str, Any]:
    """Run one point of the study; its row (never raises for a bad scenario or a diverged run)."""
    return run_points(spec, [point])[0]


def _run_scenario(
    spec: StudySpec, point: RunPoint, model: CrashModel, conventional: SimulationResult, row: dict[str, Any]
) -> SimulationResult:
    """The crash of one point under its strategy, given its conventional crash (``row`` gets a controlled
    run's own figures)."""
    scenario = model.scenario
    if point.strategy == "conventional":
        return conventional  # before the control imports: python-control and scipy.signal cost a worker 3-4 s
    from ..controllers.monitor import MonitorParams
    from ..controllers.strategies import OutputSwitching, Planned
    from ..loop.dual import DualInputLoop
    from ..loop.plan import PlannedReference
    from ..loop.single import ClosedLoopResult
    from ..reference import CausalReference, OracleReference, ReferenceDesign

    if spec.controllers is None:
        raise ParameterError("a controlled strategy needs the study's controllers (studies.spec.with_controllers)")
    design = ReferenceDesign(start_at_contact=spec.start_at_contact)
    known = CausalReference(design=design) if point.reference == "causal" else OracleReference(design=design)
    planned = point.strategy.startswith("planned")
    source = PlannedReference(source=known, evaluations=plan_evaluations(spec)) if planned else known
    reference = source.reference(model, conventional)
    inflator, vent = spec.controllers
    loop = DualInputLoop(
        inflator,
        vent,
        Planned() if planned else OutputSwitching(spec.dead_zone_mps2),
        reference,
        model.info.vent_reference_m2,
        actuators=scenario.actuators,
        feedback="estimated" if point.strategy == "output_switching_estimated" else "head",
        monitor=MonitorParams() if point.strategy.endswith("_monitored") else None,
    )
    run = ClosedLoopResult.from_run(loop.run_on(model), reference, loop)
    row["conventional_hic36"] = summarize(conventional).hic36
    row["reference_hic36"] = reference.hic36
    row["reference_plateau_mps2"] = reference.plateau_mps2
    row["reference_limited_by"] = reference.limited_by
    row["control_start_ms"] = reference.control_start_s * 1e3
    row["tracking_in_band_percent"] = run.tracking_in_band_percent
    if scenario.fault.kind != "none":
        row["fault_magnitude"] = scenario.fault.magnitude
        row["fault_magnitude_unit"] = FAULT_MAGNITUDE_UNITS[scenario.fault.kind]
        row["fault_onset_ms"] = scenario.fault.onset_s * 1e3
    sup = run.supervision.to_json()
    row.update({k: sup[k] for k in ("feedback", "estimate_error_rms_mps2", "estimate_error_peak_mps2", "detected")})
    for key in ("t_detect", "t_emergency_vent", "t_stop_guard"):
        value = sup[f"{key}_s"]
        row[f"{key}_ms"] = None if value is None else float(value) * 1e3  # type: ignore[arg-type]
    row["monitor_reason"], row["fallback"] = sup["monitor_reason"], sup["fallback"]
    if spec.bound_evaluations:  # the lowest HIC36 any controller could reach on this crash with its actuators
        from ..loop.bound import BoundOptions, achievable_bound

        options = BoundOptions(evaluations=spec.bound_evaluations, start_s=reference.control_start_s)  # the loop's t_c
        bound = achievable_bound(model, options).bound_hic36
        row["bound_hic36"] = bound
        row["controlled_to_bound"] = run.summary.hic36 / bound
    return run.simulation


def _run_fmu(spec: StudySpec, values: dict[str, Any], row: dict[str, Any]) -> SimulationResult:
    """One run of the study's FMU with the point's start values (``row`` gets the plant's key columns)."""
    assert spec.plant is not None
    plant = spec.plant.open({k.removeprefix(FMU_AXIS_PREFIX): v for k, v in values.items()})
    row["occupant"] = plant.info.dummy
    row["seat"] = ""
    row["impact_speed_kmh"] = round(plant.parameters["impact_speed_mps"] * 3.6, 9)
    result: SimulationResult = plant.simulate()
    return result


def run_batch(spec: StudySpec, points: list[RunPoint]) -> tuple[list[dict[str, Any]], float]:
    """The rows of ``points`` and the compute time they took [s] (the task a worker runs)."""
    from ..parallel import single_threaded_blas

    start = time.perf_counter()
    with single_threaded_blas():
        rows = run_points(spec, points)
    return rows, time.perf_counter() - start


def schema(spec: StudySpec) -> Any:
    """The pyarrow schema of the study's rows."""
    import pyarrow as pa

    types = {"float": pa.float64(), "bool": pa.bool_(), "string": pa.string()}
    cols: list[tuple[str, Any]] = []
    for name in spec.axis_names:
        if name in ("occupant", "seat", "crash", "fault"):
            cols.append((name, pa.string()))
        elif name == "belted":
            cols.append((name, pa.bool_()))
        elif name != "impact_speed_kmh":
            cols.append((name, pa.float64()))
    keys = {"impact_speed_kmh": pa.float64()}
    cols += [(k, keys.get(k, pa.string())) for k in KEY_COLUMNS if k not in {c for c, _ in cols}]
    kept = FIGURE_COLUMNS if spec.outputs is None else spec.outputs
    if not spec.controlled:  # a study of the conventional airbag alone: no controlled run's columns, all null
        kept = tuple(k for k in kept if k not in CONTROL_TYPES)
    cols += [(k, types[FIGURE_TYPES[k]]) for k in kept]
    fields = []
    for name, kind in cols:
        unit = column_unit(name) if kind == pa.float64() else None
        fields.append(pa.field(name, kind, metadata={"unit": unit} if unit is not None else None))
    meta = {
        "active_airbag.version": __version__,
        "active_airbag.study": f"{spec.name}-v{spec.version}",
        "active_airbag.units": "each numeric column's field metadata 'unit' (1: dimensionless)",
    }
    return pa.schema(fields, metadata=meta)
