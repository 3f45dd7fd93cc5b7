"""Kinematics of the planar cable-driven point mass (paper Eq. 1-6), for the paper's four
cables and any n >= 3. Pure numpy, no MuJoCo. Other motions: `robot.Robot`.

Positions are (..., 2) arrays; anchors an (n, 2) array (the paper's: (4, 2)). Every function broadcasts over
leading dimensions of the position.
"""

from __future__ import annotations

import math

import numpy as np

from cddr_mj.core.errors import ConfigError
from cddr_mj.core.paperdata import PAPER_ANCHORS


def norms(x, keepdims: bool = False) -> np.ndarray:
    """|x| over the last axis: np.linalg.norm(x, axis=-1)'s sum and root (bitwise), without
    its checks (a per-sample law calls it several times)."""
    return np.sqrt(np.add.reduce(x * x, axis=-1, keepdims=keepdims))


def as_anchors(anchors=PAPER_ANCHORS) -> np.ndarray:
    """(n, 2) anchors, n >= 3 (the paper's robot: 4)."""
    a = np.asarray(anchors, dtype=float)
    if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] < 3:
        raise ValueError(f"anchors must have shape (n, 2) with n >= 3, got {a.shape}")
    return a


def cable_vectors(p, anchors=PAPER_ANCHORS) -> np.ndarray:
    """Vectors from each anchor to the effector, shape (..., n, 2)."""
    p = np.asarray(p, dtype=float)
    return p[..., None, :] - as_anchors(anchors)


def cable_lengths(p, anchors=PAPER_ANCHORS) -> np.ndarray:
    """Eq. 1: L_i = |P - A_i|, shape (..., n)."""
    d = cable_vectors(p, anchors)
    return np.hypot(d[..., 0], d[..., 1])


def cable_angles(p, anchors=PAPER_ANCHORS) -> np.ndarray:
    """Eq. 2 with the quadrant resolved (atan2): angle of the anchor-to-effector vector, rad."""
    d = cable_vectors(p, anchors)
    return np.arctan2(d[..., 1], d[..., 0])


def jacobian(p, anchors=PAPER_ANCHORS) -> np.ndarray:
    """Eq. 5: J with rows (cos th_i, sin th_i), so that Ldot = J Pdot. Shape (..., n, 2)."""
    d = cable_vectors(p, anchors)
    return d / np.hypot(d[..., 0], d[..., 1])[..., None]


def cable_rates(p, pdot, anchors=PAPER_ANCHORS) -> np.ndarray:
    """Eq. 5 applied: Ldot = J(P) Pdot, shape (..., n), without forming J (the hot path of
    the loop and of the dense records)."""
    d = cable_vectors(p, anchors)
    pdot = np.asarray(pdot, dtype=float)[..., None, :]
    return (d[..., 0] * pdot[..., 0] + d[..., 1] * pdot[..., 1]) / np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2)


def pseudo_inverse(j) -> np.ndarray:
    """Eq. 6: J* = (J^T J)^-1 J^T, shape (..., 2, n)."""
    j = np.asarray(j, dtype=float)
    jt = np.swapaxes(j, -1, -2)
    return np.linalg.solve(jt @ j, jt)


def forward_position(lengths, anchors=PAPER_ANCHORS, iterations: int = 20) -> np.ndarray:
    """Position whose cable lengths best match `lengths` in the least-squares sense.

    Starts from the linear solution of the differences of squared lengths (exact for
    consistent lengths) and refines it with Gauss-Newton steps for inconsistent ones.
    """
    a = as_anchors(anchors)
    l = np.asarray(lengths, dtype=float)
    # |P - A_i|^2 - |P - A_1|^2 = L_i^2 - L_1^2 is linear in P.
    m = 2.0 * (a[1:] - a[0])  # (3, 2)
    rhs = (l[..., :1] ** 2 - l[..., 1:] ** 2) + (a[1:] ** 2).sum(-1) - (a[0] ** 2).sum()
    p = np.einsum("ij,...j->...i", np.linalg.pinv(m), rhs)
    for _ in range(iterations):
        r = cable_lengths(p, a) - l
        step = np.einsum("...ij,...j->...i", pseudo_inverse(jacobian(p, a)), r)
        p = p - step
        if np.max(np.abs(step)) < 1e-15:
            break
    return p


def workspace_error(p, anchors=PAPER_ANCHORS, margin: float = 0.02) -> str | None:
    """Why `p` is not a usable position, or None if it is: it must lie strictly inside the
    rectangle spanned by the anchors and farther than `margin` from every anchor."""
    a = as_anchors(anchors)
    q = np.asarray(p, dtype=float)
    if q.shape != (2,) or not np.all(np.isfinite(q)):
        return f"point {tuple(np.atleast_1d(q).tolist())} is not a finite (x, y) pair"
    lo, hi = a.min(0), a.max(0)
    x, y = q
    if not (lo[0] < x < hi[0] and lo[1] < y < hi[1]):
        return (
            f"point ({x:g}, {y:g}) is outside the workspace x in ({lo[0]:g}, {hi[0]:g}), "
            f"y in ({lo[1]:g}, {hi[1]:g}) m"
        )
    dist = cable_lengths(q, a)
    i = int(np.argmin(dist))
    if dist[i] <= margin:
        return f"point ({x:g}, {y:g}) is within {margin:g} m of anchor_{i + 1}; keep it farther away"
    return None


def check_workspace(p, anchors=PAPER_ANCHORS, margin: float = 0.02, what: str = "point") -> None:
    """Raise ConfigError with a clear message when `p` is not in the workspace."""
    msg = workspace_error(p, anchors, margin)
    if msg is not None:
        raise ConfigError(f"{what}: {msg}")


def unit_gram(anchors, x: float, y: float) -> tuple[list, float, float, float]:
    """Scalar code for one planar pose (the hot paths: the kinematic plant's RK45 right-hand
    side, the physics plant's tension setpoint): the unit vectors u_i from each anchor to
    the point (J's rows, Eq. 5) and the entries a, b, c of JᵀJ = [[a, b], [b, c]]."""
    us = []
    a = b = c = 0.0
    for ax, ay in anchors:
        dx, dy = x - ax, y - ay
        r = math.sqrt(dx * dx + dy * dy)
        ux, uy = dx / r, dy / r
        a += ux * ux
        b += ux * uy
        c += uy * uy
        us.append((ux, uy))
    return us, a, b, c
