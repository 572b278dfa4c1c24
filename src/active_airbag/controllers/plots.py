"""Controller figures: Bode of C, open loops, sensitivities, Nyquist (thesis figures 3.6, 3.9)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import control
import numpy as np

from ..plots import FigureJob, Margins, new_figure, save_figure
from .design import ClosedLoopIdentification, InputDesign
from .envelope import EnvelopeDesign
from .loopshaping import FREQUENCIES_HZ

__all__ = [
    "closed_loop_figure_job",
    "closed_loop_figure_name",
    "controller_figure_job",
    "controller_figure_name",
    "envelope_figure_name",
    "write_closed_loop_figure",
    "write_controller_figure",
    "write_envelope_figure",
]


def controller_figure_name(channel_name: str) -> str:
    """File name of an input's controller figure."""
    return f"{channel_name}_controller.png"


def write_controller_figure(design: InputDesign, folder: Path) -> Path:
    """One figure with four panels: C(s), L = C P_j, S_j and the Nyquist plots."""
    f = FREQUENCIES_HZ
    w = 2 * np.pi * f
    c = design.design.controller.transfer_function()
    fig, axes = new_figure(11, 8, 2, 2, margins=Margins(top=0.75, right=0.4, wspace=1.35, hspace=0.8))
    hc = np.squeeze(control.frequency_response(c, w).complex)
    ax = axes[0, 0]
    ax.semilogx(f, 20 * np.log10(np.abs(hc)), color="k")
    ax2 = ax.twinx()
    ax2.semilogx(f, np.degrees(np.angle(hc)), color="tab:blue", lw=0.8)
    ax2.set_ylabel("phase [deg]", color="tab:blue")
    c_d = design.design.controller
    ax.set_title(f"controller: k = {c_d.gain:.4g}, f_i = {c_d.integrator_hz:g} Hz, f_lpf = {c_d.lowpass_hz:g} Hz")
    ax.set_ylabel("|C| [dB]")
    for plant, tau, m in zip(design.plants, design.design.taus_s, design.design.margins, strict=True):
        hl = np.squeeze(control.frequency_response(control.series(plant, c), w).complex)
        lab = f"{tau * 1e3:g} ms: PM {m.phase_margin_deg:.0f} deg, GM {m.gain_margin:.1f}" + (
            f", unstable below x{m.gain_reduction_margin:.2g}" if m.conditionally_stable else ""
        )
        axes[0, 1].semilogx(f, 20 * np.log10(np.abs(hl)), label=lab)
        axes[1, 0].semilogx(f, 20 * np.log10(np.abs(1 / (1 + hl))), label=f"{tau * 1e3:g} ms")
        axes[1, 1].plot(hl.real, hl.imag, lw=0.9, label=f"{tau * 1e3:g} ms")
        axes[1, 1].plot(hl.real, -hl.imag, lw=0.5, ls=":", color=axes[1, 1].lines[-1].get_color())
    axes[0, 1].axhline(0, color="0.4", lw=0.8)
    axes[0, 1].set_title("open loops L = C P")
    axes[0, 1].set_ylabel("|L| [dB]")
    axes[0, 1].legend(fontsize=7)
    crit = design.design.criteria
    axes[1, 0].axhline(crit.max_sensitivity_db, color="r", ls="--", lw=0.8)
    axes[1, 0].plot([f[0], crit.low_frequency_hz], [crit.max_low_frequency_sensitivity_db] * 2, "r--", lw=0.8)
    axes[1, 0].set_title("sensitivities S = 1/(1 + L)")
    axes[1, 0].set_ylabel("|S| [dB]")
    axes[1, 0].legend(fontsize=7)
    for a in (axes[0, 0], axes[0, 1], axes[1, 0]):
        a.set_xlabel("frequency [Hz]")
        a.grid(alpha=0.3, which="both")
    ax = axes[1, 1]
    ax.plot([-1], [0], "r+", ms=12)
    theta = np.linspace(0, 2 * np.pi, 200)
    ax.plot(-1 + 0.5 * np.cos(theta), 0.5 * np.sin(theta), "r:", lw=0.8)  # |S| = 6 dB circle
    ax.set_xlim(-3, 2)
    ax.set_ylim(-3, 3)
    ax.set_aspect("equal")
    ax.set_title("Nyquist (dotted circle: |S| = 6 dB)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.suptitle(f"{design.channel.name}: loop-shaping design; unmet: {len(design.design.unmet)}", y=0.985)
    return save_figure(fig, folder / controller_figure_name(design.channel.name))


def controller_figure_job(design: InputDesign) -> FigureJob:
    """:func:`write_controller_figure` as a job for :func:`~active_airbag.plots.render_figures`."""
    return FigureJob(
        controller_figure_name(design.channel.name).removesuffix(".png"),
        lambda path: write_controller_figure(design, path.parent),
    )


def closed_loop_figure_name() -> str:
    """File name of the open- against closed-loop identification figure."""
    return "closed_loop_identification.png"


def write_closed_loop_figure(items: Sequence[ClosedLoopIdentification], folder: Path) -> Path:
    """Bode diagrams of the open- and closed-loop models at the same operating point (thesis figure 3.13)."""
    f = np.logspace(0, 3.5, 400)
    w = 2 * np.pi * f
    fig, axes = new_figure(5.5 * len(items), 6, 2, len(items), margins=Margins(wspace=0.9, hspace=0.6))
    for col, item in enumerate(items):
        for model, style, label in ((item.open_loop, "-", "open loop"), (item.closed_loop, "--", "closed loop")):
            h = np.squeeze(control.frequency_response(model.realization.system, w).complex)
            axes[0, col].semilogx(
                f, 20 * np.log10(np.abs(h)), style, label=f"{label} (order {model.realization.order})"
            )
            axes[1, col].semilogx(f, np.degrees(np.unwrap(np.angle(h))), style)
        axes[0, col].set_title(f"{item.channel.name} at {item.tau_s * 1e3:g} ms")
        axes[0, col].set_ylabel("magnitude [dB]")
        axes[1, col].set_ylabel("phase [deg]")
        axes[1, col].set_xlabel("frequency [Hz]")
        axes[0, col].legend(fontsize=8)
        for a in axes[:, col]:
            a.grid(alpha=0.3, which="both")
    return save_figure(fig, folder / closed_loop_figure_name())


def closed_loop_figure_job(items: Sequence[ClosedLoopIdentification]) -> FigureJob:
    """:func:`write_closed_loop_figure` as a job for :func:`~active_airbag.plots.render_figures`."""
    return FigureJob(
        closed_loop_figure_name().removesuffix(".png"), lambda path: write_closed_loop_figure(items, path.parent)
    )


def envelope_figure_name(channel_name: str) -> str:
    """File name of an input's model-set figure (``airbag design --envelope --out``)."""
    return f"{channel_name}_envelope_models.png"


def write_envelope_figure(design: EnvelopeDesign, folder: Path) -> Path:
    """Bode overlay of an input's models over the envelope (by occupant) and the chosen design's |S| on each."""
    from ..crash.occupants import OCCUPANTS

    f = FREQUENCIES_HZ
    w = 2 * np.pi * f
    colors = dict(zip(OCCUPANTS, ("tab:red", "tab:blue", "tab:green"), strict=False))
    fig, axes = new_figure(11, 8, 2, 2, margins=Margins(top=0.75, right=0.3, wspace=1.0, hspace=0.8))
    models = design.models
    seen: set[str] = set()
    for plant, occupant in zip(models.plants, models.occupants, strict=True):
        h = np.squeeze(control.frequency_response(plant, w).complex)
        c = design.controller_for(occupant).transfer_function()
        loop = np.squeeze(control.frequency_response(control.series(plant, c), w).complex)
        label = occupant if occupant not in seen else None
        seen.add(occupant)
        color = colors.get(occupant, "0.4")
        axes[0, 0].semilogx(f, 20 * np.log10(np.abs(h)), color=color, lw=0.8, alpha=0.7, label=label)
        axes[1, 0].semilogx(f, np.degrees(np.unwrap(np.angle(h))), color=color, lw=0.8, alpha=0.7)
        axes[0, 1].semilogx(f, 20 * np.log10(np.abs(loop)), color=color, lw=0.8, alpha=0.7)
        axes[1, 1].semilogx(f, -20 * np.log10(np.abs(1 + loop)), color=color, lw=0.8, alpha=0.7)
    crit = design.design.criteria
    misses = len(design.design.unmet if design.chosen == "robust" else design.scheduled_unmet)
    axes[1, 1].axhline(crit.max_sensitivity_db, color="k", ls="--", lw=0.8)
    axes[0, 1].axhline(0.0, color="k", lw=0.6)
    titles = (
        (
            axes[0, 0],
            f"{models.name} models: |P| ({len(models.models)} models, {len(models.excluded)} left out)",
            "|P| [dB]",
        ),
        (axes[1, 0], "phase of P", "phase [deg]"),
        (axes[0, 1], f"|L| with the chosen design ({design.chosen})", "|L| [dB]"),
        (
            axes[1, 1],
            f"|S| on every model ({misses} criteria missed)",
            "|S| [dB]",
        ),
    )
    for ax, title, ylabel in titles:
        ax.set_title(title, fontsize=9)
        ax.set_ylabel(ylabel)
        ax.set_xlabel("frequency [Hz]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    return save_figure(fig, folder / envelope_figure_name(models.name), dpi=100)
