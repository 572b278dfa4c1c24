"""``envelope.html``: the criteria of a study over occupant, seat and speed.

For each criterion a figure with one heat map per occupant (seat position
down, impact speed across), the cell's value written in it and a wheel
strike marked and a cell over its dummy's limit framed in red (HIC15, the
chest's 3 ms clip and deflection, Nij, the femur force); where several runs
fall into one cell (other axes, samples) the cell shows the worst of them.
Tables list the failing runs (a criterion over its limit or a strike) with
why, and the worst by HIC36. A last figure puts every criterion over its
dummy's limit against speed. A study with controlled strategies first
sets each beside the conventional airbag: counts of crashes made worse and of
wheel strikes, causal over oracle HIC36, a table of every scenario, the worst
scenario with what its numbers say about why, and HIC36 heat maps per
strategy and reference; the criteria heat maps are the conventional
airbag's. Self-contained: the figures are embedded as data URIs.
"""

from __future__ import annotations

import html
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..constants import GRAVITY_MPS2
from ..crash.occupants import OCCUPANTS
from ..crash.parameters import SEAT_POSITIONS
from ..errors import InputFileError
from ..outputs import owned_or_absent, write_owned
from ..plots import Margins, new_figure
from .store import REPORT, STUDY_JSON, read_results

__all__ = ["write_envelope_report"]

CRITERIA = (
    ("hic36", "HIC36", "{:.0f}", 1.0, None),
    ("hic15", "HIC15", "{:.0f}", 1.0, "hic15_ratio"),
    ("chest_3ms_clip_mps2", "chest 3 ms clip [g]", "{:.1f}", 1.0 / GRAVITY_MPS2, "chest_3ms_clip_mps2_ratio"),
    ("chest_deflection_m", "chest deflection [mm]", "{:.0f}", 1e3, "chest_deflection_m_ratio"),
    ("nij", "Nij", "{:.2f}", 1.0, "nij_ratio"),
    ("femur_n", "femur force [kN]", "{:.1f}", 1e-3, "femur_n_ratio"),
    ("min_head_wheel_distance_m", "closest head-wheel distance [mm]", "{:.0f}", 1e3, None),
)
"""(column, title, cell format, display scale, the ratio to its dummy's limit) of the heat maps; the worst is the
largest (the distance: smallest). A cell over its dummy's limit (FMVSS 208) is framed in red."""

RATIOS = ("hic15_ratio", "chest_3ms_clip_mps2_ratio", "chest_deflection_m_ratio", "nij_ratio", "femur_n_ratio")


def _speed(value: float | None) -> str:
    """An impact speed for the page [km/h]; "-" where the run's pulse is measured (no speed axis)."""
    return "-" if value is None else f"{value:g}"


def _worst(values: list[float | None], column: str) -> float:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    if not finite:
        return math.nan
    return min(finite) if column == "min_head_wheel_distance_m" else max(finite)


_HEATMAP_MARGINS = Margins(left=0.95, right=1.25, bottom=0.6, top=0.75, wspace=0.75)
_RATIO_MARGINS = Margins(left=0.75, right=0.15, bottom=0.6, top=0.35, wspace=0.25)
"""Space around the study report's axes [inches]: fixed, so that a figure is drawn once (no tight bounding box)."""


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return buf.getvalue()


def _heatmaps(
    rows: list[dict[str, Any]], column: str, title: str, fmt: str, scale: float, ratio: str | None = None
) -> bytes:
    occupants = [o for o in OCCUPANTS if any(r["occupant"] == o for r in rows)]
    seats = [s for s in SEAT_POSITIONS if any(r["seat"] == s for r in rows)] + sorted(
        {r["seat"] for r in rows if r["seat"] not in SEAT_POSITIONS and r["seat"] is not None}
    )
    # a study of measured pulses has no speed axis: one column, its pulse's
    speeds: list[float | None] = sorted({r["impact_speed_kmh"] for r in rows if r["impact_speed_kmh"] is not None})
    speeds = speeds or [None]
    m = _HEATMAP_MARGINS
    height = m.top + m.bottom + 0.7 * max(len(seats), 1)
    fig, axes = new_figure(m.left + m.right + 3.4 * len(occupants), height, 1, len(occupants), margins=m)
    grids = []
    for occ in occupants:
        grid = np.full((len(seats), len(speeds)), np.nan)
        strike = np.zeros_like(grid, dtype=bool)
        over = np.zeros_like(grid, dtype=bool)
        for i, seat in enumerate(seats):
            for j, v in enumerate(speeds):
                cell = [r for r in rows if r["occupant"] == occ and r["seat"] == seat and r["impact_speed_kmh"] == v]
                grid[i, j] = _worst([r.get(column) for r in cell], column) * scale
                strike[i, j] = any(bool(r.get("wheel_contact")) or bool(r.get("bottoming_out")) for r in cell)
                over[i, j] = ratio is not None and any((r.get(ratio) or 0.0) > 1.0 for r in cell)
        grids.append((grid, strike, over))
    finite = np.concatenate([g[np.isfinite(g)] for g, _, _ in grids]) if grids else np.array([])
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    cmap = "viridis" if column == "min_head_wheel_distance_m" else "magma_r"
    top = hi if hi > lo else lo + 1.0
    from matplotlib.patches import Rectangle

    for ax, occ, (grid, strike, over) in zip(axes[0], occupants, grids, strict=True):
        im = ax.imshow(grid, cmap=cmap, vmin=lo, vmax=top, aspect="auto")
        for (i, j), value in np.ndenumerate(grid):
            text = "-" if not math.isfinite(value) else fmt.format(value)
            shade = im.cmap(im.norm(value)) if math.isfinite(value) else (1.0, 1.0, 1.0, 1.0)
            ink = "k" if 0.299 * shade[0] + 0.587 * shade[1] + 0.114 * shade[2] > 0.5 else "w"
            ax.text(j, i, text + (" X" if strike[i, j] else ""), ha="center", va="center", fontsize=9, color=ink)
            if over[i, j]:
                ax.add_patch(Rectangle((j - 0.46, i - 0.44), 0.92, 0.88, fill=False, ec="red", lw=2.0))
        ax.set_xticks(range(len(speeds)), [_speed(v) for v in speeds], fontsize=9)
        ax.set_yticks(range(len(seats)), seats, fontsize=9)
        ax.set_xlabel("impact speed [km/h]" if speeds != [None] else "the study's pulse", fontsize=9)
        if ax is axes[0][0]:
            ax.set_ylabel("seat track position", fontsize=9)
        label = OCCUPANTS[occ].label if occ in OCCUPANTS else occ
        ax.set_title(label, fontsize=10)
    right = axes[0][-1].get_position()
    bar = fig.add_axes((right.x1 + 0.2 / fig.get_figwidth(), right.y0, 0.15 / fig.get_figwidth(), right.height))
    fig.colorbar(im, cax=bar, label=title)
    marks = "X: a strike through the bag, on the wheel or bottomed out"
    if ratio is not None:
        marks += "; red frame: over the dummy's limit"
    fig.suptitle(f"{title} ({marks})", y=1.0 - 0.08 / height, fontsize=10)
    return _png(fig)


def _ratios(rows: list[dict[str, Any]]) -> bytes:
    m = _RATIO_MARGINS
    fig, axes2 = new_figure(m.left + m.right + 2.9 * len(RATIOS), 3.2, 1, len(RATIOS), margins=m)
    axes = axes2[0]
    for ax in axes[1:]:
        ax.sharey(axes[0])
        ax.tick_params(labelleft=False)
    colors = {o: c for o, c in zip(OCCUPANTS, ("tab:red", "tab:blue", "tab:green"), strict=True)}
    by_speed = any(r["impact_speed_kmh"] is not None for r in rows)
    seats = list(SEAT_POSITIONS)

    def x_of(r: dict[str, Any]) -> float:  # the speed, or the seat where the pulses are measured (no speed axis)
        if by_speed:
            return float(r["impact_speed_kmh"]) if r["impact_speed_kmh"] is not None else math.nan
        return float(seats.index(r["seat"])) if r["seat"] in seats else math.nan

    for ax, column in zip(axes, RATIOS, strict=True):
        for occ, color in colors.items():
            pts = [(x_of(r), r[column]) for r in rows if r["occupant"] == occ and r.get(column) is not None]
            if pts:
                x, y = zip(*pts, strict=True)
                ax.scatter(x, y, s=14, color=color, label=occ, alpha=0.7)
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        ax.set_title(column.removesuffix("_ratio").replace("_", " "), fontsize=9)
        if by_speed:
            ax.set_xlabel("impact speed [km/h]")
        else:
            ax.set_xticks(range(len(seats)), seats)
            ax.set_xlabel("seat track position")
    axes[0].set_ylabel("criterion / the dummy's limit")
    axes[0].legend(fontsize=7)
    return _png(fig)


def _group(row: dict[str, Any]) -> str:
    """A run's strategy and reference, as the report names them."""
    return row["strategy"] if not row.get("reference") else f"{row['strategy']} ({row['reference']})"


def _why(row: dict[str, Any]) -> str:
    """What the numbers of a controlled run say about why it is where it is."""
    reasons = []
    tracking = row.get("tracking_in_band_percent")
    if tracking is not None and tracking < 50.0:
        reasons.append(
            f"the loop tracks the reference only {tracking:.0f} % of 45-90 ms (the base's controllers do not fit "
            "this occupant and crash)"
        )
    gap = row.get("min_head_wheel_distance_m")
    if gap is not None and gap < 0.02:
        reasons.append(f"the head comes within {gap * 1e3:.0f} mm of the wheel")
    if row.get("reference_limited_by") == "space":
        reasons.append("the reference is limited by the space (its plateau is as low as the space allows)")
    ref = row.get("reference_hic36")
    if ref is not None and row.get("hic36") is not None and row["hic36"] > 1.3 * ref:
        reasons.append(f"HIC36 {row['hic36']:.0f} is {row['hic36'] / ref:.2f} x that of perfect tracking ({ref:.0f})")
    return "; ".join(reasons) or "it follows its reference closely; the crash itself sets its HIC36"


def _control_section(ok: list[dict[str, Any]]) -> list[str]:
    """Conventional against each controlled strategy and reference, side by side, and the worst scenario."""
    scenario = lambda r: (r["occupant"], r["seat"], r["impact_speed_kmh"])  # noqa: E731
    conventional = {scenario(r): r for r in ok if r["strategy"] == "conventional"}
    groups = sorted({_group(r) for r in ok if r["strategy"] != "conventional"})
    by_group = {g: {scenario(r): r for r in ok if _group(r) == g} for g in groups}
    parts = ["<h2>Control against the conventional airbag</h2>"]
    causal, oracle = by_group.get("output_switching (causal)", {}), by_group.get("output_switching (oracle)", {})
    for g in groups:
        runs = list(by_group[g].values())
        worse = [r for r in runs if scenario(r) in conventional and r["hic36"] > conventional[scenario(r)]["hic36"]]
        strikes = [r for r in runs if r.get("wheel_contact")]
        parts.append(
            f"<p><b>{html.escape(g)}</b>: {len(runs)} crashes; HIC36 above the conventional airbag's in {len(worse)}, "
            f"the head strikes the wheel in {len(strikes)}.</p>"
        )
    if causal and oracle:
        ratios = [causal[k]["hic36"] / oracle[k]["hic36"] for k in causal if k in oracle and oracle[k]["hic36"] > 0]
        if ratios:
            parts.append(
                f"<p>Causal over oracle HIC36: median {float(np.median(ratios)):.3f}, largest {max(ratios):.3f}.</p>"
            )
    controlled = [r for g in groups for r in by_group[g].values() if scenario(r) in conventional]
    if controlled:
        worst = max(controlled, key=lambda r: r["hic36"] / max(conventional[scenario(r)]["hic36"], 1e-9))
        occ, seat, speed = scenario(worst)
        base = conventional[scenario(worst)]["hic36"]
        parts.append(
            f"<p><b>Worst scenario</b> ({html.escape(_group(worst))}): {html.escape(str(occ))}, seat "
            f"{html.escape(str(seat))}, {_speed(speed)} km/h: HIC36 {worst['hic36']:.0f} against {base:.0f} "
            f"conventional ({worst['hic36'] / base:.2f}); why: {html.escape(_why(worst))}.</p>"
        )
    head = "".join(f"<th>{html.escape(g)}</th>" for g in groups)
    rows_html = []
    for key in sorted(conventional, key=lambda k: (str(k[0]), str(k[1]), k[2] or 0.0)):
        c = conventional[key]
        cells = []
        for g in groups:
            r = by_group[g].get(key)
            if r is None:
                cells.append("<td>-</td>")
                continue
            bad = r["hic36"] > c["hic36"] or r.get("wheel_contact")
            mark = " style='background:#fbb'" if bad else ""
            cells.append(
                f"<td{mark}>{r['hic36']:.0f} (ref {r.get('reference_hic36') or math.nan:.0f}, "
                f"{(r.get('min_head_wheel_distance_m') or math.nan) * 1e3:.0f} mm)</td>"
            )
        rows_html.append(
            f"<tr><td>{html.escape(str(key[0]))}</td><td>{html.escape(str(key[1]))}</td><td>{_speed(key[2])}</td>"
            f"<td>{c['hic36']:.0f}</td>{''.join(cells)}</tr>"
        )
    parts.append(
        "<table><tr><th>occupant</th><th>seat</th><th>km/h</th><th>conventional HIC36</th>"
        f"{head}</tr>{''.join(rows_html)}</table>"
        "<p>Each controlled cell: HIC36 (the reference's perfect-tracking HIC36, the closest head-wheel distance); "
        "red: above the conventional airbag or a wheel strike.</p>"
    )
    for g in groups:
        runs = list(by_group[g].values())
        parts.append(_img(_heatmaps(runs, "hic36", f"HIC36, {g}", "{:.0f}", 1.0), f"HIC36 with {g}"))
    return parts


WORST_CASES = 10
"""Runs listed as the worst by HIC36."""

_LIMIT_NAMES = {
    "hic15_ratio": "HIC15",
    "chest_3ms_clip_mps2_ratio": "chest 3 ms",
    "chest_deflection_m_ratio": "chest deflection",
    "nij_ratio": "Nij",
    "neck_tension_n_ratio": "neck tension",
    "neck_compression_n_ratio": "neck compression",
    "femur_n_ratio": "femur",
}


def _failing(row: dict[str, Any]) -> list[str]:
    """Why a run fails: each criterion over its dummy's limit (with its ratio) and each strike."""
    why = [f"{text} {row[col]:.2f}x the limit" for col, text in _LIMIT_NAMES.items() if (row.get(col) or 0.0) > 1.0]
    if row.get("wheel_contact"):
        why.append("the face strikes the rim")
    if row.get("chest_strike"):
        why.append("the chest strikes the hub")
    if row.get("bottoming_out"):
        why.append("through the bag: it bottomed out")
    if row.get("chest_deflection_at_travel"):
        why.append("the chest deflection reached the thorax's travel")
    return why


def _cases_section(rows: list[dict[str, Any]]) -> list[str]:
    """The failing runs (a criterion over its limit, a strike) with why, and the worst by HIC36."""

    def line(r: dict[str, Any], why: str) -> str:
        return (
            f"<tr><td>{html.escape(str(r['occupant']))}</td><td>{html.escape(str(r['seat']))}</td>"
            f"<td>{_speed(r.get('impact_speed_kmh'))}</td><td>{html.escape(_group(r))}</td>"
            f"<td>{(r.get('hic36') or math.nan):.0f}</td><td>{html.escape(why)}</td></tr>"
        )

    head = "<tr><th>occupant</th><th>seat</th><th>km/h</th><th>run</th><th>HIC36</th><th>why</th></tr>"
    failing = [(r, _failing(r)) for r in rows]
    failing = [(r, w) for r, w in failing if w]
    parts = [f"<h2>Failing runs ({len(failing)} of {len(rows)})</h2>"]
    if failing:
        body = "".join(line(r, "; ".join(w)) for r, w in failing[:200])
        parts.append(f"<table>{head}{body}</table>")
    else:
        parts.append("<p>Every run meets every criterion within its dummy's limits, without a strike.</p>")
    worst = sorted((r for r in rows if r.get("hic36") is not None), key=lambda r: -r["hic36"])[:WORST_CASES]
    body = "".join(line(r, "; ".join(_failing(r)) or "within every limit") for r in worst)
    parts.append(f"<h2>The {len(worst)} worst by HIC36</h2><table>{head}{body}</table>")
    return parts


def _img(png: bytes, caption: str) -> str:
    import base64

    data = base64.b64encode(png).decode("ascii")
    alt = html.escape(caption)
    return f'<figure><img alt="{alt}" src="data:image/png;base64,{data}"><figcaption>{alt}</figcaption></figure>'


_STYLE = (
    "body{font-family:system-ui,sans-serif;max-width:1300px;margin:2em auto;padding:0 1em;color:#222}"
    "table{border-collapse:collapse;font-size:0.85em}td,th{border:1px solid #bbb;padding:0.2em 0.5em}"
    "th{background:#f0f0f0}figure img{max-width:100%;border:1px solid #ddd}figcaption{color:#555;font-size:0.9em}"
)


def render_envelope(rows: list[dict[str, Any]], study: dict[str, Any]) -> str:
    """The report's HTML for the rows of a study and its ``study.json``."""
    ok = [r for r in rows if r["status"] == "ok"]
    failed = [r for r in rows if r["status"] != "ok"]
    info = study.get("study", {})
    name = html.escape(f"{info.get('name', 'study')}-v{info.get('version', 1)}")
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>Study {name}</title>"]
    parts.append(f"<style>{_STYLE}</style></head><body><h1>Study {name}</h1>")
    parts.append(
        f"<p>{html.escape(str(study.get('study', {}).get('description', '')))}</p>"
        f"<p>{len(rows)} runs ({len(ok)} ok, {len(failed)} failed); base scenario "
        f"{html.escape(str(study.get('base_scenario', '-')))}; last session "
        f"{html.escape(str(study.get('crashes_per_s', '-')))} crashes/s on "
        f"{html.escape(str(study.get('workers', '-')))} workers; package "
        f"{html.escape(str(study.get('package', {}).get('version', '-')))}.</p>"
    )
    plain = [r for r in ok if r["strategy"] == "conventional"] or ok
    if ok:
        if any(r["strategy"] != "conventional" for r in ok):
            parts += _control_section(ok)
            parts.append("<h2>The conventional airbag</h2>")
        parts += _cases_section(plain)
        for column, title, fmt, scale, ratio in CRITERIA:
            parts.append(
                _img(_heatmaps(plain, column, title, fmt, scale, ratio), f"{title} per occupant, seat and speed")
            )
        parts.append(_img(_ratios(plain), "each criterion over its dummy's limit (dashed: the limit)"))
    if failed:
        items = "".join(
            f"<tr><td>{html.escape(r['run_key'])}</td><td>{html.escape(r['status'])}</td>"
            f"<td>{html.escape(str(r['error']))}</td></tr>"
            for r in failed[:200]
        )
        parts.append(
            f"<h2>Failed runs</h2><table><tr><th>run key</th><th>status</th><th>error</th></tr>{items}</table>"
        )
    parts.append("</body></html>")
    return "".join(parts)


def write_envelope_report(folder: str | Path) -> Path:
    """Draw ``folder``'s study into ``folder/envelope.html`` (replacing an earlier one)."""
    p = Path(folder)
    owned_or_absent(p, REPORT, option="envelope report")  # refused before any work
    rows = read_results(p).to_pylist()
    try:
        study = json.loads((p / STUDY_JSON).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        raise InputFileError(f"{str(p / STUDY_JSON)!r} is missing or not JSON; rerun airbag sweep") from None
    return write_owned(p, REPORT, render_envelope(rows, study).encode("utf-8"), option="envelope report")
