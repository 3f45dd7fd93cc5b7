"""The dynamics of any robot file, pure numpy, in its pose coordinates and twists.

A platform of mass m and inertia I (about its centre of mass, the platform frame's origin)
moved by the cable tensions t (N) obeys

    M(q) ẍ + h(q, ẋ) = W(q) t,

ẋ the twist (a spatial body's angular part its world-frame angular velocity ω, so ẍ's is
the world-frame angular acceleration), M = diag(m·1, R I Rᵀ) restricted to the motion's
coordinates and h = (−m g, ω × (R I Rᵀ) ω) the velocity terms and gravity. A winch of
reflected inertia A_i (the drum's and motor's inertia J seen at the cable, J·(G/r)²),
viscous damping D_i and dry friction F_i passes the platform the tension

    t_i = τ_i + A_i l̈_i + D_i l̇_i + F_i sign(l̇_i)

for a motor pull τ_i: MuJoCo's tendon armature adds JᵀAJ to the mass matrix and Jᵀ A J̇ẋ to
the bias, tendon damping −D l̇ and frictionloss F. `inverse_dynamics` turns a motion into
the wrench, the tensions (any tension method) and the motor pulls. Tested against MuJoCo's
`mj_fullM`, `qfrc_bias` and `mj_inverse` at random states of every library robot."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cddr_mj.model import kinematics as kin, pulleys, tension
from cddr_mj.model.robot import WRENCH_ROWS, Drive, Robot, skew  # noqa: F401  (Drive: the drive these take)

_ROWS = {k: np.array(v) for k, v in WRENCH_ROWS.items()}  # each motion's rows of the 6-D wrench, as index arrays


def _full_inertia(geo: Robot, pose) -> np.ndarray:
    """The world-frame inertia (..., 3, 3) of a rigid platform about its centre of mass."""
    R = geo.rotation(pose)
    return R @ geo.inertia_matrix @ np.swapaxes(R, -1, -2)


def _com_offset(geo: Robot, pose) -> np.ndarray:
    """R c (..., 3): from the platform frame's origin to the centre of mass, world frame."""
    return np.einsum("...ij,j->...i", geo.rotation(pose), np.asarray(geo.com, dtype=float))


def mass_matrix(geo: Robot, pose, drive: Drive | None = None) -> np.ndarray:
    """M (..., m, m), with the drives' reflected inertia JᵀAJ when `drive` is given. With the
    centre of mass at R c from the origin: M = [[m 1, −m [Rc]×], [m [Rc]×, I_c − m [Rc]×²]]
    (the twist is the origin's velocity and ω)."""
    pose = np.asarray(pose, dtype=float)
    M6 = np.zeros(pose.shape[:-1] + (6, 6))
    m = np.asarray(geo.mass, dtype=float)  # a batch's robot may carry one mass per row
    M6[..., 0, 0] = M6[..., 1, 1] = M6[..., 2, 2] = m
    if geo.rigid:
        if geo.planar:  # ω along z, a principal axis of I: the rotated inertia there is Izz at any angle
            M6[..., 5, 5] = geo.inertia_matrix[2, 2]
        else:
            M6[..., 3:, 3:] = _full_inertia(geo, pose)
        if any(geo.com):
            S = skew(_com_offset(geo, pose))
            M6[..., :3, 3:] = -m[..., None, None] * S
            M6[..., 3:, :3] = m[..., None, None] * S
            M6[..., 3:, 3:] -= m[..., None, None] * S @ S
    rows = _ROWS[geo.motion]
    M = M6[..., rows, :][..., :, rows]
    if drive is not None and drive.armature:
        J = geo.jacobian(pose)
        M = M + drive.armature * np.swapaxes(J, -1, -2) @ J
    return M


def cable_velocity_terms(geo: Robot, pose, twist) -> np.ndarray:
    """J̇ẋ (..., n): the cable accelerations l̈ of a platform moving with `twist` and no
    acceleration (the velocity-product part of l̈ = J ẍ + J̇ ẋ)."""
    return cable_accelerations(geo, pose, twist, np.zeros(np.shape(twist)))


def cable_accelerations(geo: Robot, pose, twist, accel) -> np.ndarray:
    """l̈ (..., n) for a twist and its rate: with d the vector from attachment to anchor,
    l = |d|, l̇ = d·ḋ / l and l̈ = (ḋ·ḋ + d·d̈ − l̇²) / l, where ḋ = −(v + ω × Rb) and
    d̈ = −(a + α × Rb + ω × (ω × Rb))."""
    pose, twist, accel = (np.asarray(a, dtype=float) for a in (pose, twist, accel))
    both = np.array([twist, accel] if twist.shape == accel.shape else np.broadcast_arrays(twist, accel))
    lin, ang = _split6(geo, both)  # (2, ..., 3) each: the twist's, then its rate's
    rb = geo.rotated_attachments(pose)  # R b_i
    B = _position3(geo, pose)[..., None, :] + rb
    wrb, alrb = _cross(ang[..., None, :], rb)  # ω × R b_i and α × R b_i in one call
    dd = -(lin[0][..., None, :] + wrb)
    ddd = -(lin[1][..., None, :] + alrb + _cross(ang[0][..., None, :], wrb))
    if geo.pulleys:
        return _pulley_accelerations(geo, B, -dd, -ddd)
    d = geo.A - B  # the cable vectors, as geo.cable_vectors
    dot = np.add.reduce  # over the last axis: np.sum's sum, without its wrapper
    L = kin.norms(d)
    ld = dot(d * dd, axis=-1) / L
    return (dot(dd * dd, axis=-1) + dot(d * ddd, axis=-1) - ld * ld) / L


def _pulley_accelerations(geo: Robot, B, Bd, Bdd) -> np.ndarray:
    """l̈ over caster pulleys (model.pulleys), from the attachments' positions, velocities
    and accelerations (..., n, 3): with g = (B − T)/l_f the free segment's unit vector,
    l̇ = g·Ḃ and l̈ = ġ·Ḃ + g·B̈, ġ = (I − g gᵀ)(Ḃ − Ṫ)/l_f. T slides along g on its wheel
    (projected out) and turns with the fork, whose rate about u is (n̂·Ḃ)/b_e (n̂ = u × e the
    wheel's normal, b_e B's distance from the axis): Ṫ = n̂ (n̂·Ḃ)(T − A)·e/b_e, so
    l̈ = (|Ḃ|² − (g·Ḃ)² − (n̂·Ḃ)² (T − A)·e/b_e)/l_f + g·B̈."""
    r, u = geo._pulley_arrays
    T, _, _ = pulleys.wrap(geo.A, u, r, B)
    f = B - T
    lf = np.linalg.norm(f, axis=-1)
    g = f / lf[..., None]
    d = B - geo.A
    perp = d - np.sum(d * u, axis=-1)[..., None] * u
    be = np.linalg.norm(perp, axis=-1)
    e = perp / np.maximum(be, 1e-12)[..., None]
    nrm = _cross(u, e)
    gb, nb = np.sum(g * Bd, axis=-1), np.sum(nrm * Bd, axis=-1)
    te = np.sum((T - geo.A) * e, axis=-1)
    return (np.sum(Bd * Bd, axis=-1) - gb * gb - nb * nb * te / np.maximum(be, 1e-12)) / lf + np.sum(g * Bdd, axis=-1)


def bias(geo: Robot, pose, twist, drive: Drive | None = None) -> np.ndarray:
    """h (..., m): the velocity terms and gravity, so that M ẍ + h = W t; with `drive`, its
    inertia's share of the velocity terms, Jᵀ A J̇ẋ (as MuJoCo's qfrc_bias has it)."""
    pose, twist = np.asarray(pose, dtype=float), np.asarray(twist, dtype=float)
    h6 = np.zeros(np.broadcast_shapes(pose.shape[:-1], twist.shape[:-1]) + (6,))
    m = np.asarray(geo.mass, dtype=float)[..., None]  # a batch's robot may carry one mass per row
    mg = m * np.asarray(geo.gravity, dtype=float)
    h6[..., :3] = -mg
    if geo.rigid:
        _, w = _split6(geo, twist)
        if not geo.planar:  # planar: ω along z, a principal axis, so ω × (I ω) = 0
            Iw = np.einsum("...ij,...j->...i", _full_inertia(geo, pose), w)
            h6[..., 3:] = _cross(w, Iw)
        if any(geo.com):  # the centre of mass swings about the origin: m ω×(ω×Rc), and gravity's moment
            rc = _com_offset(geo, pose)
            cen = m * _cross(w, _cross(w, rc))
            h6[..., :3] += cen
            h6[..., 3:] += _cross(rc, cen) - _cross(rc, mg)
    h = h6[..., _ROWS[geo.motion]]
    if drive is not None and drive.armature:
        J = geo.jacobian(pose)
        h = h + drive.armature * np.einsum("...ji,...j->...i", J, cable_velocity_terms(geo, pose, twist))
    return h


def forward_dynamics(geo: Robot, pose, twist, tensions) -> np.ndarray:
    """ẍ = M⁻¹ (W t − h): the platform's acceleration under the cable tensions."""
    M = mass_matrix(geo, pose)
    rhs = np.einsum("...ij,...j->...i", geo.structure_matrix(pose), np.asarray(tensions, dtype=float)) - bias(
        geo, pose, twist)
    return np.linalg.solve(M, rhs[..., None])[..., 0]


@dataclass(frozen=True)
class InverseDynamics:
    """A motion's wrench w = M ẍ + h (..., m), the cable tensions t that hold it (..., n; the
    tension method's, within [t_min, t_max] where `feasible`), and the motor pulls
    τ = t − A l̈ − D l̇ − F sign(l̇) (..., n)."""

    wrench: np.ndarray
    tensions: np.ndarray
    torques: np.ndarray
    feasible: np.ndarray
    distribution: tension.Distribution


def inverse_dynamics(geo: Robot, pose, twist, accel, t_min: float, t_max: float, method: str = "closed_form",
                     drive: Drive | None = None) -> InverseDynamics:
    """The tensions and motor pulls that move the platform along (pose, twist, accel)."""
    pose, twist, accel = (np.asarray(a, dtype=float) for a in (pose, twist, accel))
    M = mass_matrix(geo, pose)
    w = np.einsum("...ij,...j->...i", M, accel) + bias(geo, pose, twist)
    d = tension.distribute(geo.structure_matrix(pose), w, t_min, t_max, method)
    t = np.asarray(d.t, dtype=float)
    tau = t.copy()
    if drive is not None and (drive.armature or drive.damping or drive.friction):
        J = geo.jacobian(pose)
        ld = np.einsum("...ij,...j->...i", J, twist)
        ldd = cable_accelerations(geo, pose, twist, accel)
        tau = t - drive.armature * ldd - drive.damping * ld - drive.friction * np.sign(ld)
    return InverseDynamics(w, t, tau, np.asarray(d.feasible), d)


# --- helpers ---------------------------------------------------------------------------------
def _cross(a, b) -> np.ndarray:
    """a × b over the last axis, broadcast (numpy's cross costs more than the arithmetic here):
    component c is a[c+1] b[c+2] − a[c+2] b[c+1] (mod 3), all three in four gathers."""
    a, b = np.asarray(a), np.asarray(b)
    return a[..., _NEXT] * b[..., _AFTER] - a[..., _AFTER] * b[..., _NEXT]


_NEXT, _AFTER = np.array([1, 2, 0]), np.array([2, 0, 1])


def _position3(geo: Robot, pose) -> np.ndarray:
    pose = np.asarray(pose, dtype=float)
    out = np.zeros(pose.shape[:-1] + (3,))
    out[..., : geo.npos] = pose[..., : geo.npos]
    return out


def _split6(geo: Robot, x) -> tuple[np.ndarray, np.ndarray]:
    """A twist (or its rate) in the motion's coordinates as (linear (..., 3), angular (..., 3))."""
    x = np.asarray(x, dtype=float)
    full = np.zeros(x.shape[:-1] + (6,))
    full[..., _ROWS[geo.motion]] = x
    return full[..., :3], full[..., 3:]
