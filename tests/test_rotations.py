"""The rotations against scipy's (Rotation: rotation vectors, matrices, quaternions, Euler
angles) and against J_l(r) = ∫₀¹ exp(s[r]×) ds by Gauss-Legendre quadrature, at angles on
both sides of every small-angle branch (1e-8 and 1e-6 rad) and at large ones."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cddr_mj.model.rotations import (euler_xyz_matrix, euler_xyz_omega, matrix_to_rotvec, quat_to_rotvec, rot_z,
                                     rotvec_omega, rotvec_rate, rotvec_to_matrix, rotvec_to_quat, skew)

ANGLES = (0.0, 1e-13, 1e-12, 3e-9, 2e-8, 4e-7, 3e-6, 1e-3, 0.4, 1.7, 3.0)


def _vectors(seed=0):
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(len(ANGLES), 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    return axes * np.array(ANGLES)[:, None], rng


def _left_jacobian(r, nodes=24):
    s, wts = np.polynomial.legendre.leggauss(nodes)
    s, wts = (s + 1) / 2, wts / 2
    return sum(w * Rotation.from_rotvec(si * r).as_matrix() for si, w in zip(s, wts))


def test_rotation_vectors_matrices_and_quaternions_agree_with_scipy():
    r, _ = _vectors()
    R = Rotation.from_rotvec(r)
    np.testing.assert_allclose(rotvec_to_matrix(r), R.as_matrix(), rtol=0, atol=2e-16 * 8)
    np.testing.assert_allclose(matrix_to_rotvec(R.as_matrix()), r, rtol=1e-9, atol=1e-15)
    q = R.as_quat(scalar_first=True)
    got = rotvec_to_quat(r)
    np.testing.assert_allclose(got * np.sign(got[:, :1]), q * np.sign(q[:, :1]), rtol=0, atol=4e-16)
    np.testing.assert_allclose(quat_to_rotvec(q), r, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(quat_to_rotvec(-q), r, rtol=1e-12, atol=1e-18)  # the other sign, the same rotation
    np.testing.assert_allclose(rot_z(np.array(ANGLES)), Rotation.from_euler("z", np.array(ANGLES)[:, None]).as_matrix(), atol=4e-16)
    v = np.array([0.3, -1.2, 2.0])
    np.testing.assert_allclose(skew(v) @ np.array([1.0, 2.0, 3.0]), np.cross(v, [1.0, 2.0, 3.0]), atol=1e-15)


def test_a_rotation_vectors_rate_and_the_angular_velocity_invert_each_other_through_j_l():
    """ω = J_l(r) ṙ and ṙ = J_l(r)⁻¹ ω, J_l by quadrature (24 nodes: exact to rounding)."""
    r, rng = _vectors(1)
    for ri in r:
        J = _left_jacobian(ri)
        rdot = rng.normal(size=3)
        np.testing.assert_allclose(rotvec_omega(ri, rdot), J @ rdot, rtol=0, atol=2e-14, err_msg=str(ri))
        w = rng.normal(size=3)
        np.testing.assert_allclose(rotvec_rate(ri, w), np.linalg.solve(J, w), rtol=0, atol=2e-13, err_msg=str(ri))


@pytest.mark.parametrize("angles", [(0.0, 0.0, 0.0), (0.3, -0.7, 1.1), (-1.2, 0.4, 2.9), (2.0, 1.2, -0.5)])
def test_euler_xyz_angles_and_their_rates_agree_with_scipy(angles):
    """R = Rx Ry Rz (scipy's intrinsic "XYZ"), and ω of their rates against a central
    difference of scipy's matrices (ω̂ = Ṙ Rᵀ)."""
    a = np.array(angles)
    np.testing.assert_allclose(euler_xyz_matrix(a), Rotation.from_euler("XYZ", a).as_matrix(), atol=1e-15)
    rate, h = np.array([0.7, -1.3, 0.4]), 1e-6
    Rp, Rm = (Rotation.from_euler("XYZ", a + s * h * rate).as_matrix() for s in (1, -1))
    W = (Rp - Rm) / (2 * h) @ Rotation.from_euler("XYZ", a).as_matrix().T
    np.testing.assert_allclose(euler_xyz_omega(a, rate), [W[2, 1], W[0, 2], W[1, 0]], atol=1e-8)


def test_a_batch_is_row_by_row_and_rounding_past_the_identity_or_a_half_turn_stays_finite():
    """Leading dimensions are rows (the norms per row), and matrices whose trace rounds just
    past 3 or below −1 (products of rotations, as pose errors make) give finite vectors."""
    r, rng = _vectors(2)
    rdot, w = rng.normal(size=r.shape), rng.normal(size=r.shape)
    np.testing.assert_array_equal(rotvec_omega(r, rdot), np.array([rotvec_omega(a, b) for a, b in zip(r, rdot)]))
    np.testing.assert_array_equal(rotvec_rate(r, w), np.array([rotvec_rate(a, b) for a, b in zip(r, w)]))
    np.testing.assert_array_equal(rotvec_to_matrix(r), np.array([rotvec_to_matrix(a) for a in r]))
    e = 4.4e-16
    near = np.array([np.diag([1 + e, 1 + e, 1 + e]), np.diag([1.0, -1 - e, -1 - e])])
    assert np.isfinite(matrix_to_rotvec(near)).all()
    np.testing.assert_allclose(matrix_to_rotvec(near[0]), 0.0, atol=1e-15)
