"""The figures' layout where it was seen to fail by eye: the XY legend off the path, the
cable-rate panels scaled to the run (the start's jump named, not drawn to scale), the
fuzzy heat map's rule labels off its grid lines."""

import numpy as np
import pytest

import cddr_mj
from cddr_mj.control import fuzzy_plots
from cddr_mj.outputs import plots
from cddr_mj.core.figstyle import pyplot


@pytest.fixture(scope="module")
def step_results():
    return cddr_mj.run(cddr_mj.config("step", duration=3.0, video=False, figures=False))


def _boxes_overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_the_xy_legend_covers_no_axes(step_results):
    fig = plots.figure(step_results, "xy")
    fig.canvas.draw()
    (legend,) = fig.legends
    box = legend.get_window_extent()
    labels = [t.get_text() for t in legend.get_texts()]
    assert labels[0] == "reference" and {"PI", "SMC", "Fuzzy-SMC"} <= set(labels)
    for ax in fig.axes:
        assert not _boxes_overlap(box, ax.get_window_extent())
    pyplot().close(fig)


def test_the_rate_panels_are_scaled_after_the_start_and_say_so(step_results):
    """The step's first command is Kp·0.2 m = 2 m/s against ~0.3 m/s later: the panel's
    scale is that of t >= 1 s, and its text gives the start's peak."""
    (fig,) = plots.cables(step_results, None, pyplot(), ["kinematic"])
    tr = step_results.records["kinematic"]["pi"]
    late = np.abs(tr.rates_cmd[tr.t >= plots.RATE_SETTLE]).max()
    early = np.abs(tr.rates_cmd[tr.t < plots.RATE_SETTLE]).max()
    assert early > 1.5 * late
    ax = fig.axes[len(step_results.config.controller_names)]  # the first rates panel (row 2, column 1)
    lo, hi = ax.get_ylim()
    assert hi == pytest.approx(1.15 * late) and lo == pytest.approx(-1.15 * late)
    assert [t.get_text() for t in ax.texts] == [f"t < 1 s: up to {early:.3g} m/s, off scale"]
    pyplot().close(fig)


def test_a_rate_panel_without_a_start_jump_keeps_its_own_scale():
    fig, ax = pyplot().subplots()
    t = np.arange(50) * 0.1
    rates = np.tile(np.sin(t)[:, None], (1, 4))
    ax.plot(t, rates)
    before = ax.get_ylim()
    plots._rate_scale(ax, t, rates)
    assert ax.get_ylim() == before and not ax.texts
    pyplot().close(fig)


def test_the_fuzzy_heatmap_labels_sit_in_cells_not_on_lines(tmp_path, monkeypatch):
    figs = {}

    def keep(fig, path):
        figs[path.name] = fig
        return path

    monkeypatch.setattr(fuzzy_plots, "save_figure", keep)
    fuzzy_plots.write_fuzzy_figures(cddr_mj.controllers.default_params("fuzzy_smc"), tmp_path, pyplot())
    ax = figs["fuzzy_surface_heatmap.png"].axes[0]
    vx = sorted({float(line.get_xdata()[0]) for line in ax.lines if line.get_xdata()[0] == line.get_xdata()[1]})
    hy = sorted({float(line.get_ydata()[0]) for line in ax.lines if line.get_ydata()[0] == line.get_ydata()[1]})
    spacing = 2 * fuzzy_plots.INPUT_RANGE / (len(fuzzy_plots.TERMS) - 1)
    assert len(ax.texts) == len(fuzzy_plots.TERMS) ** 2 and len(vx) == len(hy) == len(fuzzy_plots.TERMS) - 1
    for txt in ax.texts:
        x, y = txt.get_position()
        assert min(abs(x - v) for v in [*vx, *ax.get_xlim()]) >= 0.45 * spacing
        assert min(abs(y - h) for h in [*hy, *ax.get_ylim()]) >= 0.45 * spacing
    for f in figs.values():
        pyplot().close(f)


def test_the_cable_legend_covers_no_axes(step_results):
    (fig,) = plots.cables(step_results, None, pyplot(), ["physics"])
    fig.canvas.draw()
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == [f"cable {i + 1}" for i in range(4)]
    for ax in fig.axes:
        assert not _boxes_overlap(legend.get_window_extent(), ax.get_window_extent())
    pyplot().close(fig)
