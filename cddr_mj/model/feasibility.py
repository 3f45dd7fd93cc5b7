"""The wrench-feasible workspace: where the tension distribution can hold the effector
(its weight in the vertical plane, nothing in the horizontal one) with every cable in
[t_min, t_max], and by how much (the tension margin); the wrench-closure workspace; the
checks that refuse reference points outside them. `python -m cddr_mj.workspace` draws it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cddr_mj.model.config import Physics, RobotConfig, as_physics
from cddr_mj.core.errors import ConfigError
from cddr_mj.model.tension import distribute
from cddr_mj.core.figstyle import COLUMN, draw_frame, pyplot, save_figure
from cddr_mj.core.lazy import optimize


@dataclass(frozen=True)
class WorkspaceMap:
    x: np.ndarray  # (nx,)
    y: np.ndarray  # (ny,)
    feasible: np.ndarray  # (ny, nx) bool
    margin: np.ndarray  # (ny, nx) N, the least distance of a cable's tension to its bound (NaN at anchors)
    robot: RobotConfig
    closure: np.ndarray | None = None  # (ny, nx) bool: wrench closure (when computed)
    at: tuple = ()  # the pose of the slice's other coordinates ((name, value), ...)

    @property
    def feasible_fraction(self) -> float:
        return float(np.mean(self.feasible))


def wrench_closure(W: np.ndarray) -> np.ndarray:
    """Per pose of W (..., m, n): whether the cables can produce any wrench (W has full rank
    and a strictly positive null vector: t >= 1 with W t = 0, a linear program; n = m + 1:
    the null vector's components share one sign; m = 2: no angular gap of π or more between
    the columns)."""

    W = np.asarray(W, dtype=float)
    m, n = W.shape[-2:]
    flat = W.reshape(-1, m, n)
    if m == 2:  # in the plane: the columns positively span it iff no angular gap between them reaches π
        a = np.sort(np.arctan2(flat[:, 1, :], flat[:, 0, :]), axis=-1)
        gaps = np.concatenate([np.diff(a, axis=-1), (2 * np.pi - (a[:, -1] - a[:, 0]))[:, None]], axis=-1)
        return (gaps.max(axis=-1) < np.pi - 1e-12).reshape(W.shape[:-2])
    out = np.zeros(len(flat), dtype=bool)
    for i, w in enumerate(flat):
        if np.linalg.matrix_rank(w) < m:
            continue
        if n == m + 1:
            v = np.linalg.svd(w)[2][-1]
            out[i] = bool(np.all(v > 1e-12) or np.all(v < -1e-12))
        else:
            out[i] = optimize.linprog(np.zeros(n), A_eq=w, b_eq=np.zeros(m), bounds=[(1.0, None)] * n, method="highs").status == 0
    return out.reshape(W.shape[:-2])


def robot_map(robot: RobotConfig | Physics, n: int = 61, at: dict | None = None, closure: bool = True) -> WorkspaceMap:
    """Any robot: the wrench-feasible workspace (its weight held within [t_min, t_max]) and
    the wrench-closure workspace on an x-y grid over its bounds, the other coordinates at
    `at` (default: home) — a slice for spatial and rigid robots."""
    robot = as_physics(robot)
    geo = robot.geometry
    pose = np.array(geo.home, dtype=float)
    for k, v in (at or {}).items():
        if k not in geo.coords[2:]:
            raise ConfigError(f"--at {k}: robot {geo.name} slices x-y at its other coordinates "
                              f"({', '.join(geo.coords[2:]) or 'none'})")
        pose[geo.coords.index(k)] = float(v)
    lo, hi = (np.asarray(b, dtype=float)[:2] for b in geo.bounds)
    x = np.linspace(lo[0], hi[0], n)[1:-1]
    y = np.linspace(lo[1], hi[1], n)[1:-1]
    X, Y = np.meshgrid(x, y)
    P = np.broadcast_to(pose, X.shape + (geo.m,)).copy()
    P[..., 0], P[..., 1] = X, Y
    L = geo.lengths(P)
    near = L.min(axis=-1) <= robot.anchor_margin
    P = np.where(near[..., None], pose, P)  # placeholder away from the singular anchors
    W = geo.structure_matrix(P)
    d = distribute(W, geo.gravity_wrench(P), robot.pretension, robot.t_high, robot.tension_method)
    wc = wrench_closure(W) & ~near if closure else None
    return WorkspaceMap(x, y, d.feasible & ~near, np.where(near, np.nan, d.margin), robot, wc,
                        tuple((c, float(v)) for c, v in zip(geo.coords[2:], pose[2:])))


def check_robot_points(points, robot: RobotConfig | Physics, taut: bool = True, what: str = "reference pose") -> None:
    """Any robot: refuse a pose outside its bounds or, with a tension distribution, where
    its cables cannot hold it within [t_min, t_max]; names the pose, the cable and the bound."""
    robot = as_physics(robot)
    geo = robot.geometry
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    for p in pts:
        msg = geo.bounds_error(p)
        if msg:
            raise ConfigError(f"{what}: {msg}")
    L = geo.lengths(pts)
    near = np.flatnonzero(L.min(axis=-1) <= robot.anchor_margin)
    if len(near):  # a cable of (almost) no length: the structure matrix is singular there
        p, i = pts[near[0]], int(np.argmin(L[near[0]]))
        pose = ", ".join(f"{v:g}" for v in p)
        raise ConfigError(f"{what}: pose ({pose}) is within {robot.anchor_margin:g} m of anchor_{i + 1}; "
                          "keep it farther away")
    if not taut:
        return
    d = distribute(geo.structure_matrix(pts), geo.gravity_wrench(pts), robot.pretension, robot.t_high,
                   robot.tension_method)
    bad = np.flatnonzero(~d.feasible)
    if len(bad):
        i = int(bad[0])
        pose = ", ".join(f"{v:.4g}" for v in pts[i])
        raise ConfigError(f"{what} ({pose}) of robot {geo.name} is outside the wrench-feasible workspace: "
                          f"{d.describe((i,))} (t in [{robot.pretension:g}, {robot.t_high:g}] N)")


def feasibility_map(robot: RobotConfig | Physics, n: int = 121) -> WorkspaceMap:
    """The map of `robot_map` at its home slice (kept for the API of earlier releases)."""
    return robot_map(robot, n)


def figure(ws: WorkspaceMap, path_points=None):

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(COLUMN * 1.2, COLUMN))
    m = np.where(ws.feasible, ws.margin, np.nan)
    im = ax.pcolormesh(ws.x, ws.y, m, shading="nearest", cmap="viridis")
    ax.contour(ws.x, ws.y, ws.feasible.astype(float), levels=[0.5], colors="r", linewidths=0.8)
    fig.colorbar(im, ax=ax, label="tension margin [N]")

    draw_frame(ax, np.asarray(ws.robot.anchors))
    if ws.closure is not None:
        ax.contour(ws.x, ws.y, ws.closure.astype(float), levels=[0.5], colors="k", linewidths=0.8, linestyles=":")
    if path_points is not None and len(path_points):
        ax.plot(*np.asarray(path_points)[:, :2].T, "--", color=(0.55, 0, 0.55), lw=1.0, label="reference")
        ax.legend(loc="upper right")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    r = ws.robot
    ax.set_ylabel("y [m]" if r.plane == "horizontal" else "y (up) [m]")
    at = ", ".join(f"{k} = {v:g}" for k, v in ws.at)
    wc = f", wrench closure (dotted) {100 * float(np.mean(ws.closure)):.1f} %" if ws.closure is not None else ""
    ax.set_title(f"{r.geometry.name}{(' at ' + at) if at else ''}: {r.mass:g} kg, [{r.pretension:g}, {r.t_high:g}] N, "
                 f"{r.tension_method}\nwrench-feasible (red) {100 * ws.feasible_fraction:.1f} %{wc}", fontsize=6)
    return fig


def write(ws: WorkspaceMap, out: Path, path_points=None) -> Path:

    extra = {} if ws.closure is None else {"closure": ws.closure}
    np.savez(Path(out) / "workspace.npz", x=ws.x, y=ws.y, feasible=ws.feasible, margin=ws.margin, **extra)
    return save_figure(figure(ws, path_points), Path(out) / "workspace.png")
