"""Figures for a paper (matplotlib, Agg, PNG at 200 dpi, sized for a 3.5 in column or a
7.2 in page): the paper's Figures 6-9 for each plant, plus errors, cables, tensions and
the kinematic-vs-physics overlay."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cddr_mj.analysis.metrics import position_deviation, slack, video_plant
from cddr_mj.core.figstyle import COLUMN, DPI, MAX_POINTS, PAGE, draw_frame, pyplot, save_figure  # noqa: F401  (the figures' style)
from cddr_mj.core.registry import controllers as controller_registry, has_forces
from cddr_mj.core.spill import drop_pages
from cddr_mj.outputs.rendering import REFERENCE_RGBA
from cddr_mj.outputs.tables import comparison_pairs, label
from cddr_mj.core.errors import ConfigError
from cddr_mj.control.references import dense_path, path_points, run_reference
from cddr_mj.model import catenary, sag
from cddr_mj.model.feasibility import robot_map, write

def _col(c):
    return controller_registry.color(c)[:3]


# Each builder lets go of the pages of a record on disk once it has plotted it (core.spill.
# drop_pages): matplotlib keeps its own copies of what it draws, so a figure job's memory
# does not grow with the records it reads (ipanema1's largest job worker, half -> full length:
# 341 -> 362 MiB before, 327 -> 335 and 321 -> 337 in two runs after).


def _thin(n: int) -> slice:
    return slice(None, None, max(1, n // MAX_POINTS))


def _envelope(y: np.ndarray, step: int) -> np.ndarray:
    """Maximum of y over each run of `step` samples starting at y[::step]."""
    if step <= 1:
        return y
    n = -(-len(y) // step) * step
    pad = np.concatenate([y, np.full(n - len(y), -np.inf)])
    return pad.reshape(-1, step).max(axis=1)


def _finish(fig, out: Path | None, name: str):
    """A builder's last step: with out=None return the Figure (for notebooks), else save it
    as out/name and return the path."""
    return fig if out is None else save_figure(fig, Path(out) / name)


def xy_paths(results, out: Path, plt) -> Path:
    plants = list(results.records)
    anchors = np.asarray(results.config.robot.anchors)
    fig, axes = plt.subplots(1, len(plants), figsize=(COLUMN * len(plants) * 0.9, COLUMN * 0.9), squeeze=False)
    for ax, plant in zip(axes[0], plants):
        runs = results.records[plant]
        first = next(iter(runs.values()))
        draw_frame(ax, anchors)
        ax.plot(*first.reference_dense[_thin(len(first.t_dense)), :2].T, "--", color=REFERENCE_RGBA[:3], lw=1.0,
                label="reference")
        for c, tr in runs.items():
            ax.plot(*tr.position_dense[_thin(len(tr.t_dense)), :2].T, color=_col(c), label=label(c))
            drop_pages()
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"{plant} plant")
    # the legend below the axes: inside, it covered a corner of the path
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), frameon=False)
    fig.suptitle("XY path (paper Fig. 6 / 8)", fontsize=8)
    return _finish(fig, out, "xy_path.png")


def _near(p: np.ndarray, c0, half: float) -> np.ndarray:
    """The points of the path p (N, 2) within the box c0 ± half, each visit a piece of its
    own (NaN rows between them): what a zoom shows, without the rest of a long run."""
    p = p[:, :2]
    near = np.all(np.abs(p - np.asarray(c0)[:2]) < half, axis=1)
    idx = np.flatnonzero(near)
    if len(idx) == 0:
        return np.full((1, 2), np.nan)
    breaks = np.flatnonzero(np.diff(idx) > 1) + 1
    pieces = np.split(idx, breaks)
    out = []
    for k in pieces:
        out += [p[k], np.full((1, 2), np.nan)]
    return np.vstack(out[:-1])


def xy_zoom(results, out: Path, plt) -> Path:
    """Zooms like the paper's Fig. 9: where the effector first meets the path (the step's
    target, or the square's starting corner) and, for the square, its next corner."""

    sc = results.config.scenario
    plants = list(results.records)
    first = next(iter(results.records[plants[0]].values()))
    c = path_points(run_reference(results.config), sc.duration, results.config.timing.ts)
    if len(c) > 1:
        centres = [("first corner (start of the path)", c[0], 0.015), ("next corner", c[1], 0.004)]
    else:
        centres = [("start", np.asarray(sc.start, dtype=float), 0.02), ("target", c[0], 0.01)]
    fig, axes = plt.subplots(len(plants), 2, figsize=(COLUMN * 1.7, COLUMN * 0.85 * len(plants)), squeeze=False)
    for r, plant in enumerate(plants):
        for ax, (name, c0, half) in zip(axes[r], centres):
            for c, tr in results.records[plant].items():
                ax.plot(*_near(tr.position_dense, c0, 2 * half).T, color=_col(c), label=label(c))
                drop_pages()
            ax.plot(*_near(first.reference_dense, c0, 2 * half).T, "--", color=REFERENCE_RGBA[:3], label="reference")
            ax.set_xlim(c0[0] - half, c0[0] + half)
            ax.set_ylim(c0[1] - half, c0[1] + half)
            ax.set_aspect("equal")
            ax.set_title(f"{plant}: near the {name}")
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
    axes[0, 0].legend(loc="best")
    return _finish(fig, out, "xy_zoom.png")


def _ylabels(tr, what: str = "") -> tuple[str, ...]:
    """Axis labels of a record's coordinates: m for positions, rad for angles."""
    return tuple(f"{what}{c} [{'m' if c in 'xyz' else 'rad'}]" for c in tr.coords)


def _time_plot(results, out: Path, plt, name: str, title: str, fn, ylabels, t_max: float | None = None) -> Path:
    plants = list(results.records)
    first = next(iter(results.records[plants[0]].values()))
    rows = len(first.coords)
    if rows != len(ylabels):  # any robot: one row per coordinate
        ylabels = _ylabels(first, "error " if name.startswith("error") else "")
        title = title.replace("x and y", ", ".join(first.coords)).replace(" (paper Fig. 7)", "")
    fig, axes = plt.subplots(rows, len(plants), figsize=(PAGE, COLUMN * 0.55 * max(rows, 2)), sharex=True,
                             squeeze=False)
    for col, plant in enumerate(plants):
        for c, tr in results.records[plant].items():
            m = len(tr.t_dense) if t_max is None else int(np.searchsorted(tr.t_dense, t_max, side="right"))
            s = slice(0, m, _thin(m).step)
            y = fn(tr)
            for row in range(rows):
                axes[row, col].plot(tr.t_dense[s], y[s, row], color=_col(c), label=label(c))
            drop_pages()
        if name.startswith("position_time"):
            tr = next(iter(results.records[plant].values()))
            for row in range(rows):
                axes[row, col].plot(tr.t_dense[s], tr.reference_dense[s, row], "--", color=REFERENCE_RGBA[:3], label="reference")
        axes[0, col].set_title(f"{plant} plant")
        axes[rows - 1, col].set_xlabel("t [s]")
        for row in range(rows):
            axes[row, col].set_ylabel(ylabels[row])
    axes[0, 0].legend(loc="best")
    fig.suptitle(title, fontsize=8)
    return _finish(fig, out, f"{name}.png")


RATE_SETTLE = 1.0  # s: the commanded rates' scale is that of the run after this (the start's jump is off scale)


def _rate_scale(ax, t: np.ndarray, rates: np.ndarray) -> None:
    """Scale a rate panel to the rates after RATE_SETTLE (or the run's second half, if
    shorter) when the start's are larger than 1.5 times those, and say on the panel how
    large the start's were."""
    late = t >= min(RATE_SETTLE, 0.5 * float(t[-1]))
    if late.all() or not late.any():
        return
    hi, early = float(np.abs(rates[late]).max()), float(np.abs(rates[~late]).max())
    if hi <= 0.0 or early <= 1.5 * hi:
        return
    ax.set_ylim(-1.15 * hi, 1.15 * hi)
    cut = float(t[late][0])
    ax.text(0.98, 0.96, f"t < {cut:g} s: up to {early:.3g} m/s, off scale", transform=ax.transAxes, ha="right",
            va="top", fontsize=5)


def cables(results, out: Path, plt, plants=None) -> list[Path]:
    """Cable lengths and rates of each run (rows: lengths, rates; columns: controllers), one
    figure per plant (of `plants`, default all)."""
    files = []
    for plant, runs in results.records.items():
        if plants is not None and plant not in plants:
            continue
        fig, axes = plt.subplots(2, len(runs), figsize=(PAGE, COLUMN * 1.1), sharex=True, squeeze=False)
        for col, (c, tr) in enumerate(runs.items()):
            s = _thin(len(tr.t_dense))
            for i in range(tr.lengths_dense.shape[1]):
                axes[0, col].plot(tr.t_dense[s], tr.lengths_dense[s, i], label=f"cable {i + 1}")
                axes[1, col].step(tr.t, tr.rates_cmd[:, i], where="post", lw=0.8, label=f"cable {i + 1}")
            drop_pages()
            _rate_scale(axes[1, col], tr.t, tr.rates_cmd)
            axes[0, col].set_title(f"{label(c)} ({plant})")
            axes[0, col].set_ylabel("length [m]")
            axes[1, col].set_ylabel("commanded rate [m/s]")
            axes[1, col].set_xlabel("t [s]")
        handles, labels = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), frameon=False)
        files.append(_finish(fig, out, f"cables_{plant}.png"))
    return files


def tensions(results, out: Path, plt) -> Path | None:
    """Cable tensions on the plant with forces, the whole run and its first seconds; slack shaded."""

    plant = video_plant(results)
    if plant is None:
        return None
    runs = results.records[plant]
    fig, axes = plt.subplots(len(runs), 2, figsize=(PAGE, 1.5 * len(runs) + 0.4), squeeze=False,
                             gridspec_kw={"width_ratios": [2, 1]})
    for row, (c, tr) in enumerate(runs.items()):
        slack_any = slack(tr.tension_dense).any(axis=1)
        early = tr.t_dense <= min(2.0, tr.t_dense[-1])
        for ax, sel, title in ((axes[row, 0], slice(None), "whole run"), (axes[row, 1], early, "first 2 s")):
            t, ten, sl = tr.t_dense[sel], tr.tension_dense[sel], slack_any[sel]
            s = _thin(len(t))
            for i in range(ten.shape[1]):  # the envelope of each thinning bin keeps the 1 ms spikes
                ax.plot(t[s], _envelope(ten[:, i], s.step or 1), lw=0.8, label=f"cable {i + 1}")
            ax.fill_between(t[s], 0, 1, where=sl[s], transform=ax.get_xaxis_transform(), color="0.88",
                            step="mid", label="a cable slack")
            drop_pages()
            if tr.t_min > 0:  # the band the tension distribution keeps
                ax.axhspan(tr.t_min, tr.t_max, color=(0.2, 0.6, 0.2), alpha=0.06, lw=0)
                for v in (tr.t_min, tr.t_max):
                    ax.axhline(v, color=(0.2, 0.5, 0.2), lw=0.6, ls="--")
            ax.set_ylabel("tension [N]")
            ax.set_title(f"{label(c)}: {title}")
    axes[0, 0].legend(loc="upper right", ncol=5)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    band = next(iter(runs.values()))
    extra = f"; green: [t_min, t_max] = [{band.t_min:g}, {band.t_max:g}] N" if band.t_min > 0 else ""
    fig.suptitle(f"cable tensions on the {plant} plant (grey: a cable below 1 mN{extra})", fontsize=8)
    return _finish(fig, out, "tensions.png")


def kin_vs_phys(results, out: Path, plt) -> Path | None:
    pairs = comparison_pairs(list(results.records))
    if not pairs:
        return None
    ideal, other = pairs[0]
    ctrls = list(results.records[other])
    fig, axes = plt.subplots(1, len(ctrls), figsize=(PAGE, PAGE / len(ctrls) * 1.15), squeeze=False)
    for ax, c in zip(axes[0], ctrls):
        k, p = results.records[ideal][c], results.records[other][c]
        s = _thin(len(k.t_dense))
        dev = position_deviation(p.position_dense - k.position_dense, k.coords)
        ax.plot(*k.position_dense[s, :2].T, color=_col(c), lw=1.6, alpha=0.45, label=ideal)
        ax.plot(*p.position_dense[s, :2].T, color="k", lw=0.7, label=other)
        drop_pages()
        ax.set_aspect("equal")
        ax.set_title(f"{label(c)}\nmax deviation {dev.max() * 1000:.2f} mm")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend(loc="upper left")
    return _finish(fig, out, "kinematic_vs_physics.png")


def largest_sag(tr) -> tuple[int, np.ndarray]:
    """A run with cables of mass: the kept shape whose cable hangs farthest from its chord,
    and each cable's largest distance from its chord there (m)."""
    sh = np.asarray(tr.cable_shape, dtype=float)  # (S, n, k, 3)
    a, b = sh[:, :, :1], sh[:, :, -1:]
    d = b - a
    u = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
    rel = sh - a
    off = np.linalg.norm(rel - (rel * u).sum(-1, keepdims=True) * u, axis=-1).max(axis=-1)  # (S, n)
    k = int(np.argmax(off.max(axis=1)))
    return k, off[k]


def cable_sag(results, out: Path, plt) -> Path | None:
    """Cables with mass: each cable's shape at the kept instant of largest sag, the physics
    chain's nodes against Irvine's elastic catenary of the same unstretched length and ends,
    in the cable's vertical plane (no gravity: along and across the chord)."""
    runs = [(p, c, tr) for p, d in results.records.items() for c, tr in d.items() if tr.cable_shape is not None]
    if not runs:
        return None
    phys = results.config.physics
    g = np.asarray(results.config.robot.geometry.gravity, dtype=float)
    ws, eas = phys.densities * float(np.linalg.norm(g)), phys.eas  # each cable's own
    plant, c, tr = runs[0]
    k, off = largest_sag(tr)
    t = float(tr.t_shape[k])
    j = int(np.argmin(np.abs(tr.t_dense - t)))
    sh = np.asarray(tr.cable_shape[k], dtype=float)
    n = sh.shape[0]
    cols = min(n, 4)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(PAGE, PAGE / cols * 1.0 * rows + 0.4), squeeze=False)
    for i, ax in enumerate(axes.flat):
        if i >= n:
            ax.axis("off")
            continue
        A, B = sh[i, 0], sh[i, -1]
        L0 = float(tr.rest_length_dense[j, i])
        w = float(ws[i])
        try:
            x, z, ex, ez = catenary.plane(A, B, g) if w > 0 else (0, 0, None, None)
            cab = catenary.cable(x, z, L0, w, float(eas[i])).shape(101) if w > 0 else None
        except catenary.CatenaryError:
            cab, ex, ez = None, None, None
        if ex is None:  # straight or vertical: along and across the chord
            ex = (B - A) / np.linalg.norm(B - A)
            ez = np.cross(ex, [0.0, 0.0, 1.0]) if abs(ex[2]) < 0.9 else np.cross(ex, [1.0, 0.0, 0.0])
            ez /= np.linalg.norm(ez)
        px, pz = (sh[i] - A) @ ex, (sh[i] - A) @ ez
        if cab is not None:
            ax.plot(cab[:, 0], cab[:, 1], color="0.45", lw=1.2, label="elastic catenary")
        ax.plot([px[0], px[-1]], [pz[0], pz[-1]], color="0.75", lw=0.6, ls="--", label="chord")
        ax.plot(px, pz, "o-", color=_col(c), ms=2.2, lw=0.7, label=f"{plant} chain")
        ax.set_title(f"cable {i + 1}: sag {off[i] * 1000:.2f} mm", fontsize=7)
        ax.set_xlabel("along [m]")
        ax.set_ylabel("up [m]")
    axes.flat[0].legend(loc="best", fontsize=6)
    fig.suptitle(f"{label(c)} on the {plant} plant at t = {t:.2f} s, the largest sag "
                 f"({sag.per_cable_text(phys.densities, 'kg/m')}, EA {sag.per_cable_text(phys.eas, 'N')}, "
                 f"{phys.cable_segments} segments)", fontsize=8)
    return _finish(fig, out, "cable_sag.png")


WORKSPACE = "workspace"  # the key of the wrench-feasible map among the record-free figures


def record_free_figures(cfg) -> list[str]:
    """The figures of a run that need its config only, not its records, by key, the slowest
    first: "workspace" (the wrench-feasible map: where the cables are kept taut and a plant
    records tensions; 9.6 CPU-s for ipanema1's 61 x 61 slice), then each controller with a
    `write_figures(params, out, plt)` hook of its own (the fuzzy surface, its rules and
    membership functions). A run draws them while its runs go on."""
    keys = [WORKSPACE] if cfg.physics.taut and any(has_forces(p) for p in cfg.plant_names) else []
    return keys + [c for c in cfg.controller_params
                   if getattr(controller_registry.get(c), "write_figures", None) is not None]


def draw_record_free(cfg, key: str, out: Path):
    """One of `record_free_figures(cfg)` into `out`: its path(s)."""
    if key == WORKSPACE:
        geo = cfg.robot.geometry
        ws = robot_map(cfg.robot, 121 if geo.m == 2 else 61, dict(zip(geo.coords[2:], cfg.scenario.start[2:])))
        return write(ws, Path(out), dense_path(cfg))
    return controller_registry.get(key).write_figures(cfg.controller_params[key], Path(out), pyplot())


def figure_builders(results, record_free: bool = True) -> list:
    """Every figure of a run as a builder `f(out, plt) -> path(s) or None`, the slowest
    first (the workspace map and a controller's own figures, the cable plots, the zooms), so
    that workers that take them in order finish together; `record_free=False` leaves out
    those that need no record (`record_free_figures`: drawn already, while the runs went on)."""
    cfg = results.config
    builders = [lambda out, plt, k=k: draw_record_free(cfg, k, out)
                for k in (record_free_figures(cfg) if record_free else ())]
    builders += [
        *[lambda out, plt, p=p: cables(results, out, plt, [p]) for p in results.records],
        lambda out, plt: xy_zoom(results, out, plt),
        lambda out, plt: tensions(results, out, plt),
        lambda out, plt: _time_plot(results, out, plt, "position_time", "x and y against time (paper Fig. 7)",
                                    lambda tr: tr.position_dense, ("x [m]", "y [m]")),
        lambda out, plt: _time_plot(results, out, plt, "position_time_start", "x and y against time, first 10 s",
                                    lambda tr: tr.position_dense, ("x [m]", "y [m]"), t_max=10.0),
        lambda out, plt: _time_plot(results, out, plt, "error_time", "tracking error against time",
                                    lambda tr: tr.error_dense, ("error x [m]", "error y [m]")),
        lambda out, plt: _time_plot(results, out, plt, "error_time_start", "tracking error against time, first 10 s",
                                    lambda tr: tr.error_dense, ("error x [m]", "error y [m]"), t_max=10.0),
        lambda out, plt: kin_vs_phys(results, out, plt),
        lambda out, plt: xy_paths(results, out, plt),
        lambda out, plt: cable_sag(results, out, plt),
    ]
    return builders


def figure_jobs(results, out: Path, record_free: bool = True) -> list:
    """One job per builder: draw and save into `out` (for jobs.run_jobs)."""
    return [lambda b=b: b(Path(out), pyplot()) for b in figure_builders(results, record_free)]


def write_figures(results, out: Path) -> list[Path]:
    plt = pyplot()
    files = []
    for b in figure_builders(results):
        got = b(Path(out), plt)
        files += got if isinstance(got, list) else [got]
    return [f for f in files if f is not None]


def figure(results, kind: str = "xy"):
    """A matplotlib Figure of a run (not saved): 'xy', 'time', 'error' or 'tensions'."""

    plt = pyplot()
    if kind == "xy":
        return xy_paths(results, None, plt)
    if kind == "time":
        return _time_plot(results, None, plt, "position_time", "x and y against time",
                                lambda tr: tr.position_dense, ("x [m]", "y [m]"))
    if kind == "error":
        return _time_plot(results, None, plt, "error_time", "tracking error against time",
                                lambda tr: tr.error_dense, ("error x [m]", "error y [m]"))
    if kind == "tensions":
        fig = tensions(results, None, plt)
        if fig is None:
            raise ConfigError("no plant of this run records tensions")
        return fig
    raise ConfigError(f"unknown plot {kind!r}; choose xy, time, error or tensions")


def inverse_dynamics_figure(res):
    """The inverse dynamics of a reference (analysis.inverse): the tensions against the
    band, intervals without a distribution shaded, and the wrench the cables exert."""
    plt = pyplot()
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(PAGE, PAGE * 0.62), sharex=True)
    for i in range(res.tensions.shape[1]):
        ax.plot(res.t, res.tensions[:, i], lw=0.8, label=f"cable {i + 1}")
    lo, hi = res.band
    ax.axhline(lo, color="k", ls="--", lw=0.7)
    ax.axhline(hi, color="k", ls="--", lw=0.7)
    for a, b in res.intervals:
        ax.axvspan(a, b, color="r", alpha=0.15, lw=0)
    ax.set_ylabel("tension [N]")
    ax.set_title(f"{res.config.robot.geometry.name}, {res.config.scenario.name}: tensions in [{lo:g}, {hi:g}] N "
                 f"({res.config.physics.tension_method}); no distribution shaded", fontsize=7)
    ax.legend(ncol=min(8, res.tensions.shape[1]), fontsize=6, loc="upper right")
    coords = res.config.robot.geometry.coords
    for j, c in enumerate(coords):
        bx.plot(res.t, res.wrench[:, j], lw=0.8, label=c)
    bx.set_ylabel("wrench [N, N m]")
    bx.set_xlabel("t [s]")
    bx.legend(ncol=len(coords), fontsize=6, loc="upper right")
    return fig
