"""The figures' house style: sizes, pyplot on Agg with the style applied, saving, and
the frame drawn under every x-y plot. The lowest layer of the outputs: plots, the
workspace map, the fuzzy figures, the study and the paper report draw with it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

COLUMN, PAGE = 3.5, 7.2  # inches
DPI = 200
MAX_POINTS = 4000


def pyplot():
    """pyplot on the Agg backend with the house style (call before making figures)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({
        "font.size": 8, "axes.titlesize": 8, "axes.labelsize": 8, "legend.fontsize": 7,
        "xtick.labelsize": 7, "ytick.labelsize": 7, "lines.linewidth": 1.0, "axes.grid": True,
        "grid.alpha": 0.3, "savefig.dpi": DPI, "figure.constrained_layout.use": True,
    })
    return plt


def save_figure(fig, path: Path) -> Path:
    """Write a figure and free it: the one place figures are saved."""
    import matplotlib.pyplot as plt

    # zlib level 1: a figure's PNG is about 9 % larger than at the default 6, and savefig
    # (drawing included) takes about 70 % of the time (the tension figure: 0.70 -> 0.50 s)
    fig.savefig(path, pil_kwargs={"compress_level": 1})
    plt.close(fig)
    return Path(path)


def draw_frame(ax, anchors):
    anchors = np.asarray(anchors, dtype=float)[:, :2]
    if len(anchors) != 4:  # any robot: the anchors' outline in the x-y plane, by angle about their centre
        c = anchors.mean(axis=0)
        anchors = anchors[np.argsort(np.arctan2(*(anchors - c).T[::-1]))]
    a = np.vstack([anchors, anchors[:1]])
    ax.plot(a[:, 0], a[:, 1], color="0.6", lw=0.8)
    ax.plot(anchors[:, 0], anchors[:, 1], "s", color="0.4", ms=3)
