"""Figures for a paper (matplotlib, Agg, PNG at 200 dpi, sized for a 3.5 in column or a
7.2 in page): the paper's Figures 6-9 for each plant, plus errors, cables, tensions and
the kinematic-vs-physics overlay."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .analysis import SLACK_TENSION
from .rendering import CONTROLLER_RGBA, REFERENCE_RGBA
from .report import LABELS

COLUMN, PAGE = 3.5, 7.2  # inches
DPI = 200
MAX_POINTS = 4000


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({
        "font.size": 8, "axes.titlesize": 8, "axes.labelsize": 8, "legend.fontsize": 7,
        "xtick.labelsize": 7, "ytick.labelsize": 7, "lines.linewidth": 1.0, "axes.grid": True,
        "grid.alpha": 0.3, "savefig.dpi": DPI, "savefig.bbox": "tight",
    })
    return plt


def _col(c):
    return CONTROLLER_RGBA[c][:3]


def _thin(n: int) -> slice:
    return slice(None, None, max(1, n // MAX_POINTS))


def _save(fig, path: Path, plt) -> Path:
    fig.savefig(path)
    plt.close(fig)
    return path


def _frame(ax, anchors):
    a = np.vstack([anchors, anchors[:1]])
    ax.plot(a[:, 0], a[:, 1], color="0.6", lw=0.8)
    ax.plot(anchors[:, 0], anchors[:, 1], "s", color="0.4", ms=3)


def xy_paths(results, out: Path, plt) -> Path:
    plants = list(results.trajectories)
    anchors = np.asarray(results.config.robot.anchors)
    fig, axes = plt.subplots(1, len(plants), figsize=(COLUMN * len(plants) * 0.9, COLUMN * 0.9), squeeze=False)
    for ax, plant in zip(axes[0], plants):
        runs = results.trajectories[plant]
        first = next(iter(runs.values()))
        _frame(ax, anchors)
        ax.plot(*first.reference_dense[_thin(len(first.t_dense))].T, "--", color=REFERENCE_RGBA[:3], lw=1.0, label="reference")
        for c, tr in runs.items():
            ax.plot(*tr.position_dense[_thin(len(tr.t_dense))].T, color=_col(c), label=LABELS[c])
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"{plant} plant")
        ax.legend(loc="upper left", frameon=True)
    fig.suptitle("XY path (paper Fig. 6 / 8)", fontsize=8)
    return _save(fig, out / "xy_path.png", plt)


def xy_zoom(results, out: Path, plt) -> Path:
    """Zooms on the start and on the first corner (or the target), like the paper's Fig. 9."""
    sc = results.config.scenario
    plants = list(results.trajectories)
    first = next(iter(results.trajectories[plants[0]].values()))
    corner = first.reference[0] if sc.kind != "step" else np.asarray(sc.target)
    if sc.kind == "square":
        from .trajectories import square_corners

        corner = square_corners(sc)[1]
    centres = [("start", np.asarray(sc.start)), ("corner" if sc.kind != "step" else "target", corner)]
    fig, axes = plt.subplots(len(plants), 2, figsize=(COLUMN * 1.6, COLUMN * 0.8 * len(plants)), squeeze=False)
    half = 0.03
    for r, plant in enumerate(plants):
        for ax, (name, c0) in zip(axes[r], centres):
            for c, tr in results.trajectories[plant].items():
                ax.plot(*tr.position_dense.T, color=_col(c), label=LABELS[c])
            ax.plot(*first.reference_dense.T, "--", color=REFERENCE_RGBA[:3], label="reference")
            ax.set_xlim(c0[0] - half, c0[0] + half)
            ax.set_ylim(c0[1] - half, c0[1] + half)
            ax.set_aspect("equal")
            ax.set_title(f"{plant}: near the {name}")
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
    axes[0, 0].legend(loc="best")
    return _save(fig, out / "xy_zoom.png", plt)


def _time_plot(results, out: Path, plt, name: str, title: str, fn, ylabels) -> Path:
    plants = list(results.trajectories)
    fig, axes = plt.subplots(2, len(plants), figsize=(PAGE, COLUMN * 1.1), sharex=True, squeeze=False)
    for col, plant in enumerate(plants):
        for c, tr in results.trajectories[plant].items():
            s = _thin(len(tr.t_dense))
            y = fn(tr)
            for row in range(2):
                axes[row, col].plot(tr.t_dense[s], y[s, row], color=_col(c), label=LABELS[c])
        if name == "position_time":
            tr = next(iter(results.trajectories[plant].values()))
            for row in range(2):
                axes[row, col].plot(tr.t_dense, tr.reference_dense[:, row], "--", color=REFERENCE_RGBA[:3], label="reference")
        axes[0, col].set_title(f"{plant} plant")
        axes[1, col].set_xlabel("t [s]")
        for row in range(2):
            axes[row, col].set_ylabel(ylabels[row])
    axes[0, 0].legend(loc="best")
    fig.suptitle(title, fontsize=8)
    return _save(fig, out / f"{name}.png", plt)


def cables(results, out: Path, plt) -> Path:
    """Cable lengths and rates of each run (rows: lengths, rates; columns: controllers)."""
    files = []
    for plant, runs in results.trajectories.items():
        fig, axes = plt.subplots(2, len(runs), figsize=(PAGE, COLUMN * 1.1), sharex=True, squeeze=False)
        for col, (c, tr) in enumerate(runs.items()):
            s = _thin(len(tr.t_dense))
            for i in range(4):
                axes[0, col].plot(tr.t_dense[s], tr.lengths_dense[s, i], label=f"cable {i + 1}")
                axes[1, col].step(tr.t, tr.rates_cmd[:, i], where="post", lw=0.8, label=f"cable {i + 1}")
            axes[0, col].set_title(f"{LABELS[c]} ({plant})")
            axes[0, col].set_ylabel("length [m]")
            axes[1, col].set_ylabel("commanded rate [m/s]")
            axes[1, col].set_xlabel("t [s]")
        axes[0, 0].legend(loc="best", ncol=2)
        files.append(_save(fig, out / f"cables_{plant}.png", plt))
    return files[-1]


def tensions(results, out: Path, plt) -> Path | None:
    runs = results.trajectories.get("physics")
    if not runs:
        return None
    fig, axes = plt.subplots(len(runs), 1, figsize=(PAGE, 1.5 * len(runs) + 0.4), sharex=True, squeeze=False)
    for ax, (c, tr) in zip(axes[:, 0], runs.items()):
        s = _thin(len(tr.t_dense))
        for i in range(4):
            ax.plot(tr.t_dense[s], tr.tension_dense[s, i], lw=0.8, label=f"cable {i + 1}")
        slack = tr.tension_dense.min(axis=1) < SLACK_TENSION
        ax.fill_between(tr.t_dense[s], 0, 1, where=slack[s], transform=ax.get_xaxis_transform(),
                        color="0.85", step="mid", label="a cable slack")
        ax.set_ylabel("tension [N]")
        ax.set_title(f"{LABELS[c]}: cable tensions on the physics plant (grey: a cable slack)")
    axes[0, 0].legend(loc="upper right", ncol=5)
    axes[-1, 0].set_xlabel("t [s]")
    return _save(fig, out / "tensions.png", plt)


def kin_vs_phys(results, out: Path, plt) -> Path | None:
    if not ("kinematic" in results.trajectories and "physics" in results.trajectories):
        return None
    ctrls = list(results.trajectories["physics"])
    fig, axes = plt.subplots(1, len(ctrls), figsize=(PAGE, PAGE / len(ctrls) * 1.15), squeeze=False)
    for ax, c in zip(axes[0], ctrls):
        k, p = results.trajectories["kinematic"][c], results.trajectories["physics"][c]
        s = _thin(len(k.t_dense))
        dev = np.hypot(*(p.position_dense - k.position_dense).T)
        ax.plot(*k.position_dense[s].T, color=_col(c), lw=1.6, alpha=0.45, label="kinematic")
        ax.plot(*p.position_dense[s].T, color="k", lw=0.7, label="physics")
        ax.set_aspect("equal")
        ax.set_title(f"{LABELS[c]}: max deviation {dev.max() * 1000:.2f} mm")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend(loc="upper left")
    return _save(fig, out / "kinematic_vs_physics.png", plt)


def write_figures(results, out: Path) -> list[Path]:
    plt = _plt()
    files = [
        xy_paths(results, out, plt),
        xy_zoom(results, out, plt),
        _time_plot(results, out, plt, "position_time", "x and y against time (paper Fig. 7)",
                   lambda tr: tr.position_dense, ("x [m]", "y [m]")),
        _time_plot(results, out, plt, "error_time", "tracking error against time",
                   lambda tr: tr.error_dense, ("error x [m]", "error y [m]")),
        cables(results, out, plt),
        tensions(results, out, plt),
        kin_vs_phys(results, out, plt),
    ]
    if "fuzzy_smc" in results.config.controllers:
        from .fuzzy_plots import write_fuzzy_figures

        files += write_fuzzy_figures(results.config.gains, out, plt)
    return [f for f in files if f is not None]
