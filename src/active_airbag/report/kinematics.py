"""Side-view pictures of the occupant, the bag and the wheel (thesis figures 1.4, 4.9)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Ellipse, Rectangle

from ..crash.layout import Param, State
from ..crash.model import pack_parameters
from ..crash.scenario import Scenario
from ..errors import ParameterError
from ..plant import SimulationResult
from ..plots import Margins, new_figure, save_figure

__all__ = ["draw_kinematics"]


def _embedded(result: SimulationResult) -> tuple[Scenario, np.ndarray]:
    """The scenario and states of an embedded-model run (other plants report no geometry)."""
    if not isinstance(result.scenario, Scenario) or result.states is None:
        raise ParameterError(f"side views need the embedded model's states; {result.info.name!r} has none")
    return result.scenario, result.states


def _pose(result: SimulationResult, k: int) -> dict[str, tuple[float, float]]:
    scenario, states = _embedded(result)
    p = pack_parameters(scenario)
    x = states[k]
    xp, tt, th = x[State.PELVIS_X], x[State.TORSO_ANGLE], x[State.HEAD_ANGLE]
    b, c = p[Param.L_NECK_BASE], p[Param.L_HEAD_CG]
    lch, nch, rf = p[Param.CHEST_HEIGHT], p[Param.CHEST_DEPTH], p[Param.FACE_OFFSET]
    neck = (xp + b * math.sin(tt), b * math.cos(tt))
    head = (neck[0] + c * math.sin(th), neck[1] + c * math.cos(th))
    return {
        "hip": (xp, 0.0),
        "neck": neck,
        "head": head,
        "face": (head[0] + rf * math.cos(th), head[1] - rf * math.sin(th)),
        "chest": (xp + lch * math.sin(tt) + nch * math.cos(tt), lch * math.cos(tt) - nch * math.sin(tt)),
        "knee": (xp + 0.45, -0.02),
        "d_ring": (p[Param.D_RING_X], p[Param.D_RING_Z]),
        "buckle": (p[Param.BUCKLE_X], p[Param.BUCKLE_Z]),
        "lap": (p[Param.LAP_ANCHOR_X], p[Param.LAP_ANCHOR_Z]),
        "wheel_x": (p[Param.WHEEL_X], 0.0),
    }


def _draw(ax: Axes, result: SimulationResult, k: int, title: str) -> None:
    q = _pose(result, k)
    s, states = _embedded(result)
    wheel_x = q["wheel_x"][0]
    head_z = q["head"][1]
    ax.add_patch(Rectangle((-0.15, -0.14), 0.5, 0.08, color="0.85"))  # seat cushion
    ax.plot([-0.16, -0.16 - 0.75 * math.sin(0.42)], [-0.08, 0.75 * math.cos(0.42)], color="0.7", lw=6)  # seat back
    ax.plot([wheel_x, wheel_x + 0.08], [head_z - 0.25, head_z + 0.12], color="0.3", lw=5)  # wheel rim
    ax.plot([wheel_x + 0.04, wheel_x + 0.3], [head_z - 0.07, head_z - 0.35], color="0.3", lw=3)  # column
    depth = float(states[k, State.UNFOLDED_DEPTH])
    panel = float(states[k, State.PANEL_POSITION])
    front = min(depth, panel) if depth > 0 else 0.0
    if depth > s.airbag.folded_depth_m + 1e-3:
        ax.add_patch(
            Ellipse(
                (wheel_x - 0.5 * front, head_z - 0.05),
                width=front,
                height=2 * s.airbag.radius_m,
                facecolor="tab:orange",
                alpha=0.35,
                edgecolor="tab:orange",
            )
        )
    hip, neck, head, chest = q["hip"], q["neck"], q["head"], q["chest"]
    ax.plot([hip[0], neck[0]], [hip[1], neck[1]], color="tab:blue", lw=10, solid_capstyle="round")
    ax.plot([hip[0], q["knee"][0]], [hip[1], q["knee"][1]], color="tab:blue", lw=9, solid_capstyle="round")
    ax.plot([q["knee"][0], q["knee"][0] + 0.05], [q["knee"][1], -0.45], color="tab:blue", lw=7)
    ax.plot([neck[0], head[0]], [neck[1], head[1]], color="tab:blue", lw=4)
    ax.add_patch(Circle(head, 0.1, color="tab:blue"))
    for a, b in ((q["d_ring"], chest), (chest, q["buckle"]), (q["lap"], (hip[0] + s.belt.pelvis_front_m, 0.0))):
        ax.plot([a[0], b[0]], [a[1], b[1]], color="k", lw=1.5)
    t = result.time_s[k] * 1e3
    d = float(result.outputs[k, 4])
    ax.set_title(f"{title}\nt = {t:.1f} ms, head-wheel {d * 1e3:.0f} mm")
    ax.set_xlim(-0.9, wheel_x + 0.45)
    ax.set_ylim(-0.5, 1.05)
    ax.set_aspect("equal")
    ax.axis("off")


def draw_kinematics(panels: list[tuple[SimulationResult, int, str]], path: Path) -> Path:
    """One row of side views: (run, control-instant index, title) per panel."""
    fig, axes = new_figure(
        4.2 * len(panels),
        4.6,
        1,
        len(panels),
        margins=Margins(left=0.05, right=0.05, bottom=0.05, top=0.55, wspace=0.1),
    )
    for ax, (res, k, title) in zip(axes[0], panels, strict=True):
        _draw(ax, res, int(np.clip(k, 0, res.time_s.size - 1)), title)
    return save_figure(fig, path)
