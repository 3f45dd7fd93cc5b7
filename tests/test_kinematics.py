import mujoco
import numpy as np
import pytest

from cddr_mj.model import kinematics as kin
from cddr_mj.model.config import PAPER_ANCHORS, ConfigError, RobotConfig
from cddr_mj.model.mjcf import build_model

A = np.array(PAPER_ANCHORS)


def random_poses(n, seed=0, half=0.3):
    return np.random.default_rng(seed).uniform(-half, half, size=(n, 2))


@pytest.fixture(scope="module")
def mj():
    m = build_model()
    return m, mujoco.MjData(m)


def mujoco_lengths_and_jacobian(m, d, p):
    d.qpos[:] = p
    mujoco.mj_forward(m, d)
    dense = np.zeros((m.ntendon, m.nv))
    mujoco.mju_sparse2dense(dense, d.ten_J, m.ten_J_rownnz, m.ten_J_rowadr, m.ten_J_colind)
    return d.ten_length.copy(), dense


def test_lengths_and_jacobian_equal_mujoco(mj):
    m, d = mj
    for p in random_poses(250):
        length, jac = mujoco_lengths_and_jacobian(m, d, p)
        np.testing.assert_allclose(kin.cable_lengths(p), length, rtol=0, atol=1e-12)
        np.testing.assert_allclose(kin.jacobian(p), jac, rtol=0, atol=1e-12)


def test_jacobian_with_moved_anchors_equals_mujoco():
    anchors = ((-0.5, -0.3), (0.4, -0.35), (0.45, 0.3), (-0.4, 0.5))
    m = build_model(RobotConfig(anchors=anchors))
    d = mujoco.MjData(m)
    for p in random_poses(50, seed=3, half=0.25):
        length, jac = mujoco_lengths_and_jacobian(m, d, p)
        np.testing.assert_allclose(kin.cable_lengths(p, anchors), length, atol=1e-12)
        np.testing.assert_allclose(kin.jacobian(p, anchors), jac, atol=1e-12)


def test_batched_equals_single():
    P = random_poses(20, seed=1)
    np.testing.assert_allclose(kin.cable_lengths(P), np.array([kin.cable_lengths(p) for p in P]))
    np.testing.assert_allclose(kin.jacobian(P), np.array([kin.jacobian(p) for p in P]))


def test_cable_rates_are_jacobian_times_velocity():
    P = random_poses(100, seed=8)
    V = np.random.default_rng(9).normal(size=(100, 2))
    np.testing.assert_allclose(kin.cable_rates(P, V), np.einsum("mij,mj->mi", kin.jacobian(P), V), atol=1e-15)
    np.testing.assert_allclose(kin.cable_rates(P[0], V[0]), kin.jacobian(P[0]) @ V[0], atol=1e-15)


def test_pseudo_inverse_is_left_inverse():
    J = kin.jacobian(random_poses(300, seed=2))
    np.testing.assert_allclose(kin.pseudo_inverse(J) @ J, np.broadcast_to(np.eye(2), (300, 2, 2)), atol=1e-12)


def test_pseudo_inverse_matches_numpy_pinv():
    for p in random_poses(20, seed=4):
        J = kin.jacobian(p)
        np.testing.assert_allclose(kin.pseudo_inverse(J), np.linalg.pinv(J), atol=1e-12)


def test_forward_inverts_lengths():
    P = random_poses(300, seed=5, half=0.33)
    np.testing.assert_allclose(kin.forward_position(kin.cable_lengths(P)), P, atol=1e-12)
    p = np.array([0.1, -0.2])
    np.testing.assert_allclose(kin.forward_position(kin.cable_lengths(p)), p, atol=1e-12)


def test_forward_least_squares_with_noise():
    p = np.array([0.05, 0.12])
    noisy = kin.cable_lengths(p) + np.array([1e-4, -1e-4, 1e-4, -1e-4])
    q = kin.forward_position(noisy)
    # the least-squares solution has residual orthogonal to the Jacobian's columns
    r = kin.cable_lengths(q) - noisy
    np.testing.assert_allclose(kin.jacobian(q).T @ r, 0.0, atol=1e-14)
    assert np.linalg.norm(q - p) < 3e-4


def test_cable_angles_are_quadrant_correct():
    # at the origin every cable points from its anchor to the centre
    np.testing.assert_allclose(kin.cable_angles([0.0, 0.0]), np.deg2rad([45, 135, -135, -45]), atol=1e-15)
    for p in random_poses(100, seed=6):
        th = kin.cable_angles(p)
        L = kin.cable_lengths(p)
        # the paper's loop closure: P = A_i + L_i (cos th_i, sin th_i)
        np.testing.assert_allclose(A + L[:, None] * np.c_[np.cos(th), np.sin(th)], np.tile(p, (4, 1)), atol=1e-14)
    # another frame: the angles follow the anchors given
    frame = np.array([(-0.45, -0.3), (0.45, -0.3), (0.45, 0.3), (-0.45, 0.3)])
    np.testing.assert_allclose(kin.cable_angles([0.0, 0.0], frame), np.arctan2(-frame[:, 1], -frame[:, 0]), atol=1e-15)


def test_rows_of_jacobian_are_cosines_of_angles():
    p = np.array([0.12, -0.07])
    th = kin.cable_angles(p)
    np.testing.assert_allclose(kin.jacobian(p), np.c_[np.cos(th), np.sin(th)], atol=1e-15)


@pytest.mark.parametrize(
    "point, words",
    [
        ((0.4, 0.0), "outside the workspace"),
        ((0.0, -0.35), "outside the workspace"),
        ((0.34, 0.34), "within 0.02 m of anchor_3"),
        ((-0.345, -0.34), "within 0.02 m of anchor_1"),
        ((float("nan"), 0.0), "not a finite"),
    ],
)
def test_workspace_check_refuses(point, words):
    with pytest.raises(ConfigError, match=words):
        kin.check_workspace(point, PAPER_ANCHORS, 0.02, what="target")


def test_workspace_check_accepts_inside():
    for p in [(0.0, 0.0), (0.2, -0.2), (0.3, 0.0), (-0.32, 0.31)]:
        assert kin.workspace_error(p) is None


def test_forward_linear_start_is_exact_for_consistent_lengths():
    # iterations=0 is the closed-form start alone: exact when the lengths come from a pose
    P = random_poses(50, seed=11, half=0.33)
    np.testing.assert_allclose(kin.forward_position(kin.cable_lengths(P), iterations=0), P, atol=1e-12)
    # on other anchors too (a 1.0 x 0.6 frame, not centred)
    a = np.array([[-0.3, -0.1], [0.7, -0.1], [0.7, 0.5], [-0.3, 0.5]])
    p = np.array([0.25, 0.2])
    np.testing.assert_allclose(kin.forward_position(kin.cable_lengths(p, a), a, iterations=0), p, atol=1e-12)


def test_forward_matches_scipy_least_squares_on_inconsistent_lengths():
    from scipy.optimize import least_squares

    rng = np.random.default_rng(12)
    for p in random_poses(20, seed=13, half=0.3):
        noisy = kin.cable_lengths(p) + rng.normal(0.0, 2e-3, 4)
        ref = least_squares(lambda q: np.linalg.norm(q - A, axis=1) - noisy, p, xtol=1e-15,
                            ftol=1e-15, gtol=1e-15).x
        np.testing.assert_allclose(kin.forward_position(noisy), ref, atol=1e-10)
        # the linear start alone is not the least-squares point: the iterations matter
        assert np.linalg.norm(kin.forward_position(noisy, iterations=0) - ref) > 1e-7


def test_forward_least_squares_in_another_frame():
    """The refinement uses the anchors given: an off-centre 1.0 x 0.6 m frame, 2 mm noise."""
    from scipy.optimize import least_squares

    frame = np.array([(-0.3, -0.2), (0.7, -0.2), (0.7, 0.4), (-0.3, 0.4)])
    rng = np.random.default_rng(14)
    for p in rng.uniform((-0.2, -0.1), (0.6, 0.3), (10, 2)):
        noisy = np.linalg.norm(p - frame, axis=1) + rng.normal(0.0, 2e-3, 4)
        ref = least_squares(lambda q: np.linalg.norm(q - frame, axis=1) - noisy, p, xtol=1e-15, ftol=1e-15,
                            gtol=1e-15).x
        np.testing.assert_allclose(kin.forward_position(noisy, frame), ref, rtol=0, atol=1e-9)


def test_workspace_in_another_frame_by_hand():
    """A 0.9 x 0.6 m frame: strictly inside its own rectangle (the edge is out), 2 cm from its
    own anchors; the messages name the point and the bounds."""
    from cddr_mj.core.errors import ConfigError

    frame = ((-0.45, -0.3), (0.45, -0.3), (0.45, 0.3), (-0.45, 0.3))
    for p in ((0.4, 0.0), (-0.4, 0.0), (0.0, 0.25), (0.0, -0.25)):
        assert kin.workspace_error(p, frame) is None
    for p in ((0.45, 0.0), (-0.45, 0.0), (0.0, 0.3), (0.0, -0.3)):
        assert "is outside the workspace" in kin.workspace_error(p, frame)
    assert kin.workspace_error((0.5, 0.0), frame) == "point (0.5, 0) is outside the workspace x in (-0.45, 0.45), y in (-0.3, 0.3) m"
    assert kin.workspace_error((0.44, 0.29), frame) == "point (0.44, 0.29) is within 0.02 m of anchor_3; keep it farther away"
    assert kin.workspace_error((float("nan"), 0.0), frame) == "point (nan, 0.0) is not a finite (x, y) pair"
    # check_workspace: the paper's frame and a 2 cm margin by default, the message prefixed by `what`
    kin.check_workspace((0.3, 0.3))
    with pytest.raises(ConfigError, match=r"^point: point \(0\.34, 0\.34\) is within 0\.02 m of anchor_3"):
        kin.check_workspace((0.34, 0.34))
    with pytest.raises(ConfigError, match=r"^target: point \(0\.5, 0\) is outside the workspace x in \(-0\.45, 0\.45\)"):
        kin.check_workspace((0.5, 0.0), frame, what="target")
    kin.check_workspace((0.44, 0.29), frame, margin=0.01)


def test_the_papers_equations_are_the_planar_point_case_of_the_general_robot_code(monkeypatch):
    """cddr4 through kinematics.py (eqs. 1-4, what a planar point robot uses) and through the
    general code every robot runs (its planar-point shortcut switched off): the structure
    matrix bitwise (the same arithmetic), lengths, Jacobian and cable rates within 2 ulp of
    their size (np.hypot there, a norm here)."""
    from cddr_mj.model.robot import Robot, load_robot

    rng = np.random.default_rng(0)
    P, V = rng.uniform(-0.3, 0.3, (200, 2)), rng.normal(size=(200, 2))
    geo = load_robot("cddr4")
    paper = [geo.lengths(P), geo.jacobian(P), geo.structure_matrix(P), geo.cable_rates(P, V)]
    monkeypatch.setattr(Robot, "_point2", property(lambda self: False))
    general = [geo.lengths(P), geo.jacobian(P), geo.structure_matrix(P), geo.cable_rates(P, V)]
    np.testing.assert_array_equal(paper[2], general[2])
    for a, b in zip(paper, general):
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, rtol=0, atol=4.5e-16 * max(1.0, np.abs(a).max()))


def test_the_lean_pose_rate_of_rates_is_the_general_one():
    """Robot.pose_rate_of_rates (the kinematic plant's right-hand side; lean code for a rigid
    spatial platform) equals pose_rate(twist_of_rates) to 1e-13 at 200 random poses, rotations
    near zero (the series' branch) included; other motions take the general path itself. So
    does its one-pose W (scalar code) against the array code, to rounding."""
    from cddr_mj.model.robot import load_robot

    rng = np.random.default_rng(3)
    for name in ("ipanema1", "kntu", "suspended4"):
        rob = load_robot(name)
        for k in range(200 if rob.motion == "spatial_rigid" else 20):
            p = np.array(rob.home, dtype=float)
            p[: rob.npos] += rng.uniform(-0.2, 0.2, rob.npos)
            if rob.motion == "spatial_rigid":
                p[3:] = rng.uniform(-0.6, 0.6, 3) * (1e-9 if k % 4 == 0 else 1.0)
            ldot = rng.normal(size=rob.n)
            lean = rob.pose_rate_of_rates(p, ldot)
            general = rob.pose_rate(p, rob.twist_of_rates(p, ldot))
            assert np.abs(lean - general).max() <= 1e-13 * max(1.0, np.abs(general).max())
            if rob.motion == "spatial_rigid":  # its one-pose W (scalar Rodrigues) against the array code
                np.testing.assert_allclose(rob._wrench_one(p), rob.structure_matrix(p), rtol=0, atol=1e-15)
