"""Caster (swivel) pulleys: a cable that leaves the frame over a wheel of radius r whose
fork turns about the axis u through the fixed point A, where the incoming cable (running
along +u) touches the wheel. The wheel's plane holds u and the attachment point B; its
centre is C = A + r e, e the unit of B − A's part across u; the cable wraps from A over the
wheel (the +u side first) to the point T where it leaves tangentially toward B.

In the wheel's plane, with C at the origin, e and u as axes, B at (b_e − r, b_u) =
d (cos φ, sin φ): the free length is l_f = √(d² − r²), the wrap angle
β = (π − φ − arccos(r/d)) mod 2π (from A, at angle π, turning toward +u), T at the angle
π − β, and the cable's length from A is r β + l_f. Because the fork turns freely, the length
is stationary in the swivel angle: ∂l/∂B = (B − T)/l_f, so the structure matrix's column is
the unit vector from B toward T (the free segment's direction).

This is CASPR's BaseRotatingPulleyAttachment (fixed_location A, cable_entry_vector u,
pulley_radius r; its arc angle is an arccos, so at most π) and WireLib's pulley model
(CKinematics::doInverseKinematicsPulleyEx: the base point A and the base frame's z axis as
u, β = acos(l_f/d) + acos(b_z/d), the same angle where B lies outside the wheel, b_e > r).
Pure numpy, vectorised over leading axes of B."""

from __future__ import annotations

import numpy as np


def _across(u: np.ndarray) -> np.ndarray:
    """A unit vector across each u (n, 3): used where B lies on the swivel axis."""
    pick = np.where(np.abs(u[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    v = pick - (pick * u).sum(-1, keepdims=True) * u
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def wrap(A, axis, radius, B) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For fixed points A (n, 3), unit axes u (n, 3), radii r (n,) (0: no pulley) and
    attachment points B (..., n, 3): the points T (..., n, 3) where the cables leave their
    wheels, the wrapped lengths r β (..., n) and the wheels' centres C (..., n, 3). A cable
    whose r is 0 leaves at A, with nothing wrapped."""
    A = np.asarray(A, dtype=float)
    u = np.asarray(axis, dtype=float)
    r = np.asarray(radius, dtype=float)
    B = np.asarray(B, dtype=float)
    d = B - A
    du = (d * u).sum(-1)
    perp = d - du[..., None] * u
    be = np.linalg.norm(perp, axis=-1)
    on_axis = be < 1e-12
    e = np.where(on_axis[..., None], _across(u), perp / np.where(on_axis, 1.0, be)[..., None])
    C = A + r[..., None] * e
    x, y = be - r, du
    dist = np.hypot(x, y)
    phi = np.arctan2(y, x)
    ratio = np.clip(r / np.where(dist > 0, dist, 1.0), 0.0, 1.0)
    beta = np.mod(np.pi - phi - np.arccos(ratio), 2 * np.pi)
    beta = np.where(r > 0, beta, 0.0)
    theta = np.pi - beta
    T = C + r[..., None] * (np.cos(theta)[..., None] * e + np.sin(theta)[..., None] * u)
    return T, r * beta, C
