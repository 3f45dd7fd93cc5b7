"""Rotations as the robot maths uses them, pure numpy, vectorised over leading dimensions:
rotation vectors (a spatial pose's angular part), matrices, MuJoCo's quaternions, and the
rates between a rotation vector and the world-frame angular velocity. The lowest layer of
the model: the robot maths and the file formats share it."""

from __future__ import annotations

import math

import numpy as np


def rot_z(theta) -> np.ndarray:
    theta = np.asarray(theta, dtype=float)
    c, s = np.cos(theta), np.sin(theta)
    out = np.zeros(theta.shape + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1], out[..., 2, 2] = c, -s, s, c, 1.0
    return out


def skew(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return out


def _rotvec_to_matrix_one(rx: float, ry: float, rz: float) -> np.ndarray:
    """Rodrigues for one rotation vector in scalars: R = I + a K + b K², K² = r rᵀ − θ² I (the
    kinematic plant's right-hand side; equal to rotvec_to_matrix to rounding, not bitwise, so
    only code without an array twin uses it: a batch of runs must give a run's own numbers)."""
    t2 = rx * rx + ry * ry + rz * rz
    if t2 < 1e-16:
        a, b = 1.0 - t2 / 6, 0.5 - t2 / 24
    else:
        th = math.sqrt(t2)
        a, b = math.sin(th) / th, (1 - math.cos(th)) / t2
    xy, xz, yz = rx * ry, rx * rz, ry * rz
    return np.array([[1.0 + b * (rx * rx - t2), -a * rz + b * xy, a * ry + b * xz],
                     [a * rz + b * xy, 1.0 + b * (ry * ry - t2), -a * rx + b * yz],
                     [-a * ry + b * xz, a * rx + b * yz, 1.0 + b * (rz * rz - t2)]])


def rotvec_to_matrix(r) -> np.ndarray:
    """Rodrigues: exp([r]×), (..., 3, 3)."""
    r = np.asarray(r, dtype=float)
    th = np.linalg.norm(r, axis=-1)[..., None, None]
    k = skew(r)
    small = th < 1e-8
    a = np.where(small, 1.0 - th ** 2 / 6, np.sin(th) / np.where(small, 1.0, th))
    b = np.where(small, 0.5 - th ** 2 / 24, (1 - np.cos(th)) / np.where(small, 1.0, th) ** 2)
    return np.eye(3) + a * k + b * (k @ k)


def matrix_to_rotvec(R) -> np.ndarray:
    """log(R) as a rotation vector, (..., 3), for rotations below π."""
    R = np.asarray(R, dtype=float)
    c = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1) / 2, -1.0, 1.0)
    th = np.arccos(c)
    v = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], axis=-1)
    s = np.sin(th)
    small = s < 1e-8
    f = np.where(small, 0.5 + th ** 2 / 12, th / (2 * np.where(small, 1.0, s)))
    return f[..., None] * v


def rotvec_rate(r, w) -> np.ndarray:
    """ṙ for Ṙ = [ω]× R, R = exp([r]×): ṙ = ω − ½ r × ω + (1/θ² − (1 + cos θ)/(2 θ sin θ)) r × (r × ω)."""
    r, w = np.asarray(r, dtype=float), np.asarray(w, dtype=float)
    th = np.linalg.norm(r, axis=-1)[..., None]
    small = th < 1e-6
    ts = np.where(small, 1.0, th)
    c = np.where(small, 1.0 / 12, 1 / ts ** 2 - (1 + np.cos(ts)) / (2 * ts * np.sin(ts)))
    rw = np.cross(r, w)
    return w - 0.5 * rw + c * np.cross(r, rw)


def rotvec_omega(r, rdot) -> np.ndarray:
    """ω = J_l(r) ṙ, the world-frame angular velocity of a rotation vector's rate (the inverse
    of robot.rotvec_rate): J_l = I + (1 − cos θ)/θ² [r]× + (θ − sin θ)/θ³ [r]×²."""
    r, rdot = np.asarray(r, dtype=float), np.asarray(rdot, dtype=float)
    th = np.linalg.norm(r, axis=-1)[..., None, None]
    small = th < 1e-6
    ts = np.where(small, 1.0, th)
    # (1 − cos θ)/θ² as 2 sin²(θ/2)/θ²: the difference kept about five digits just above the series' range
    a = np.where(small, 0.5 - th ** 2 / 24, 2 * np.sin(ts / 2) ** 2 / ts ** 2)
    b = np.where(small, 1.0 / 6 - th ** 2 / 120, (ts - np.sin(ts)) / ts ** 3)
    K = skew(r)
    J = np.eye(3) + a * K + b * (K @ K)
    return np.einsum("...ij,...j->...i", J, rdot)


def quat_to_rotvec(q) -> np.ndarray:
    """MuJoCo's (w, x, y, z) unit quaternion -> rotation vector."""
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., :1] < 0, -q, q)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    th = 2 * np.arctan2(s, q[..., :1])
    return np.where(s < 1e-12, 2 * v, th * v / np.where(s < 1e-12, 1.0, s))


def rotvec_to_quat(r) -> np.ndarray:
    r = np.asarray(r, dtype=float)
    th = np.linalg.norm(r, axis=-1, keepdims=True)
    half = th / 2
    k = np.where(th < 1e-12, 0.5, np.sin(half) / np.where(th < 1e-12, 1.0, th))
    return np.concatenate([np.cos(half), k * r], axis=-1)


def euler_xyz_matrix(angles) -> np.ndarray:
    """R = Rx(a) Ry(b) Rz(c) of Euler XYZ angles (..., 3) (CASPR's SPATIAL_EULER_XYZ), (..., 3, 3)."""
    a = np.asarray(angles, dtype=float)
    ca, sa, cb, sb, cc, sc = (f(a[..., i]) for i in range(3) for f in (np.cos, np.sin))
    R = np.empty(a.shape[:-1] + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 0, 2] = cb * cc, -cb * sc, sb
    R[..., 1, 0], R[..., 1, 1], R[..., 1, 2] = sa * sb * cc + ca * sc, -sa * sb * sc + ca * cc, -sa * cb
    R[..., 2, 0], R[..., 2, 1], R[..., 2, 2] = -ca * sb * cc + sa * sc, ca * sb * sc + sa * cc, ca * cb
    return R


def euler_xyz_omega(angles, rates) -> np.ndarray:
    """The world-frame angular velocity of Euler XYZ angles' rates: ω = ȧ x + ḃ Rx(a) y + ċ Rx(a) Ry(b) z."""
    a, d = np.asarray(angles, dtype=float), np.asarray(rates, dtype=float)
    ca, sa, cb, sb = np.cos(a[..., 0]), np.sin(a[..., 0]), np.cos(a[..., 1]), np.sin(a[..., 1])
    return np.stack([d[..., 0] + d[..., 2] * sb, d[..., 1] * ca - d[..., 2] * sa * cb,
                     d[..., 1] * sa + d[..., 2] * ca * cb], axis=-1)
