"""Figures: the fixed layout, one draw per figure, parallel rendering, and no side effects on matplotlib."""

import subprocess
import sys

import numpy as np
import pytest
from matplotlib.figure import Figure

from active_airbag.crash import CrashModel
from active_airbag.plots import FigureJob, Margins, new_figure, plot_crash, render_figures, save_figure
from active_airbag.scenarios import DEFAULT_SCENARIO, get_scenario


def test_new_figure_places_the_axes_by_the_margins():
    m = Margins(left=1.0, right=0.5, bottom=0.6, top=0.4, wspace=0.8, hspace=0.7)
    _, axes = new_figure(10.0, 6.0, 2, 3, margins=m)
    assert axes.shape == (2, 3)
    boxes = np.array([[ax.get_position().bounds for ax in row] for row in axes])  # x0, y0, w, h in figure fractions
    assert boxes[0, 0, 0] * 10.0 == pytest.approx(1.0)
    assert (boxes[0, 2, 0] + boxes[0, 2, 2]) * 10.0 == pytest.approx(9.5)
    assert boxes[1, 0, 1] * 6.0 == pytest.approx(0.6)
    assert (boxes[0, 0, 1] + boxes[0, 0, 3]) * 6.0 == pytest.approx(5.6)
    assert (boxes[0, 1, 0] - boxes[0, 0, 0] - boxes[0, 0, 2]) * 10.0 == pytest.approx(0.8)
    assert (boxes[0, 0, 1] - boxes[1, 0, 1] - boxes[1, 0, 3]) * 6.0 == pytest.approx(0.7)


def test_a_crash_figure_is_drawn_once(tmp_path, monkeypatch):
    draws = []
    original = Figure.draw

    def counting(self, renderer):
        draws.append(1)
        return original(self, renderer)

    monkeypatch.setattr(Figure, "draw", counting)
    run = CrashModel(get_scenario(DEFAULT_SCENARIO)).simulate()
    path = plot_crash(run, tmp_path / "crash.png", title="baseline")
    assert len(draws) == 1
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _square(path, size):
    fig, axes = new_figure(size, size)
    axes[0, 0].plot([0, 1], [0, 1])
    save_figure(fig, path, dpi=50)


def test_render_figures_writes_every_job(tmp_path):
    jobs = [FigureJob(f"fig{k}", lambda p, k=k: _square(p, 2.0 + k)) for k in range(5)]
    paths = render_figures(jobs, tmp_path, workers=2)
    assert list(paths) == [f"fig{k}" for k in range(5)]
    for k, p in enumerate(paths.values()):
        assert p == tmp_path / f"fig{k}.png"
        width = int.from_bytes(p.read_bytes()[16:20], "big")  # PNG header: the image width in pixels
        assert width == round(50 * (2.0 + k))


def test_render_figures_refuses_duplicate_names(tmp_path):
    job = FigureJob("same", lambda p: _square(p, 2.0))
    with pytest.raises(ValueError, match="distinct"):
        render_figures([job, job], tmp_path)


def test_importing_and_drawing_the_figures_leaves_matplotlib_alone():
    """No backend is chosen on import, nor by the study report's heatmaps and ratio plots (Figure objects, not
    pyplot): a notebook keeps its backend. In a fresh process, the one place the backend is still unset."""
    code = (
        "import matplotlib, active_airbag.report, active_airbag.plots, active_airbag.sysid.plots; "
        "print(matplotlib.rcParams._get_backend_or_none()); "
        "from active_airbag.studies import report as r; "
        "row = dict(occupant='hiii-50m', seat='mid', impact_speed_kmh=56.0, hic36=500.0, wheel_contact=False, "
        "bottoming_out=False, **{c: 0.5 for c in r.RATIOS}); "
        "png = r._heatmaps([row], 'hic36', 'HIC36', '{:.0f}', 1.0) + r._ratios([row]); "
        "print(png[:4] == b'\\x89PNG', matplotlib.rcParams._get_backend_or_none())"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env={"PATH": "/usr/bin:/bin"}
    )
    assert done.stdout.split() == ["None", "True", "None"]
