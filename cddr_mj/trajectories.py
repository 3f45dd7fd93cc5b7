"""Reference trajectories P_d(t) and their velocities, vectorised over time."""

from __future__ import annotations

import numpy as np

from .config import ScenarioConfig
from .kinematics import check_workspace


class Reference:
    """A piecewise-linear reference through `points` at the given knot times.

    Before the first knot and after the last it holds the end point. The velocity is the
    slope of the segment that contains t (right-continuous at knots).
    """

    def __init__(self, knots_t, points):
        self.knots_t = np.asarray(knots_t, dtype=float)
        self.points = np.asarray(points, dtype=float)
        seg = np.diff(self.knots_t)
        if np.any(seg <= 0):
            raise ValueError("knot times must increase")
        self._vel = np.diff(self.points, axis=0) / seg[:, None] if len(seg) else np.zeros((0, 2))

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        pd = np.stack(
            [np.interp(t, self.knots_t, self.points[:, i]) for i in range(2)], axis=-1
        )
        if len(self._vel) == 0:
            return pd, np.zeros_like(pd)
        idx = np.searchsorted(self.knots_t, t, side="right") - 1
        inside = (idx >= 0) & (idx < len(self._vel))
        vel = np.where(inside[..., None], self._vel[np.clip(idx, 0, len(self._vel) - 1)], 0.0)
        return pd, vel


def square_corners(sc: ScenarioConfig) -> np.ndarray:
    """Corners of the square in the order visited, starting at (cx + s/2, cy - s/2)."""
    h = sc.side / 2.0
    cx, cy = sc.center
    ccw = [(cx + h, cy - h), (cx + h, cy + h), (cx - h, cy + h), (cx - h, cy - h)]
    if sc.direction == "cw":
        ccw = [ccw[0]] + ccw[1:][::-1]
    return np.array(ccw + [ccw[0]], dtype=float)


def make_reference(sc: ScenarioConfig) -> Reference:
    if sc.kind == "step":
        return Reference([0.0], [sc.target])
    if sc.kind == "square":
        pts = square_corners(sc)
        return Reference(np.linspace(0.0, sc.duration, len(pts)), pts)
    pts = np.asarray(sc.waypoints, dtype=float)
    if len(pts) == 1:
        return Reference([0.0], pts)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate([[True], seg > 0])
    pts, seg = pts[keep], seg[seg > 0]
    if len(pts) == 1:
        return Reference([0.0], pts)
    return Reference(np.concatenate([[0.0], np.cumsum(seg) / sc.speed]), pts)


def check_scenario(sc: ScenarioConfig, anchors, margin: float) -> None:
    """Refuse, before simulating, a scenario with a point outside the workspace.
    Segments between points inside a rectangle stay inside it; the anchor margin is
    checked along each segment too."""
    check_workspace(sc.start, anchors, margin, what="start")
    ref = make_reference(sc)
    what = {"step": "target", "square": "square corner", "waypoints": "waypoint"}[sc.kind]
    for p in ref.points:
        check_workspace(p, anchors, margin, what=what)
    a = np.asarray(anchors, dtype=float)
    for p0, p1 in zip(ref.points[:-1], ref.points[1:]):
        d = p1 - p0
        # closest point of the segment to each anchor
        s = np.clip(((a - p0) @ d) / max(float(d @ d), 1e-300), 0.0, 1.0)
        closest = p0 + s[:, None] * d
        for q in closest:
            check_workspace(q, anchors, margin, what=f"path segment {tuple(p0)} -> {tuple(p1)}")
