"""Caster pulleys (model.pulleys): the wrapped cable's length, leaving point and structure
matrix against an independent construction, CASPR's leaving-point formula and finite
differences; the physics' tendon wrapped on a swivelling wheel against the same lengths."""

import math

import numpy as np
import pytest
from scipy import optimize

from cddr_mj.model import pulleys
from cddr_mj.model.dynamics import cable_accelerations
from cddr_mj.model.robot import _from_dict

RNG = np.random.default_rng(7)


def _independent(A, u, r, B):
    """The wrap built another way: the wheel's plane from u and B, the leaving point the root
    of (T − C)·(B − T) = 0 on the wheel's far half, the arc from A to T walked in the
    direction the incoming cable runs (+u at A), the length arc + |B − T|."""
    d = B - A
    e = d - (d @ u) * u
    e /= np.linalg.norm(e)
    C = A + r * e

    def point(s):  # s: the arc length walked from A
        a = s / r
        # at A (relative to C: −r e) the cable runs along +u: the point turns from −e toward +u
        return C + r * (-math.cos(a) * e + math.sin(a) * u)

    def f(s):
        T = point(s)
        return (T - C) @ (B - T)

    def ahead(s):  # the cable's direction of travel at arc length s
        a = s / r
        return math.sin(a) * e + math.cos(a) * u

    grid = np.linspace(0.0, 2 * math.pi * r, 4001)
    vals = np.array([f(s) for s in grid])
    # the two tangent points are the roots; the cable leaves at the one where B lies ahead
    roots = [optimize.brentq(f, grid[k], grid[k + 1], xtol=1e-15, rtol=1e-15)
             for k in range(len(grid) - 1) if vals[k] * vals[k + 1] < 0]
    s = next(s for s in roots if (B - point(s)) @ ahead(s) > 0)
    T = point(s)
    return T, s + float(np.linalg.norm(B - T))


def _random_case():
    u = RNG.normal(size=3)
    u /= np.linalg.norm(u)
    A = RNG.uniform(-1, 1, 3)
    r = RNG.uniform(0.02, 0.2)
    B = A + RNG.uniform(-2, 2, 3)
    return A, u, r, B


def test_the_wrapped_length_against_an_independent_construction():
    """200 random wheels and attachments: the length from the fixed point (r β + l_f) and the
    leaving point agree to 1e-9 m."""
    done = 0
    while done < 200:
        A, u, r, B = _random_case()
        d = B - A
        if np.linalg.norm(d - (d @ u) * u) < 3 * r or np.linalg.norm(d) < 4 * r:
            continue
        T, wrapped, _ = pulleys.wrap(A[None], u[None], np.array([r]), B[None])
        T_ref, L_ref = _independent(A, u, r, B)
        L = wrapped[0] + np.linalg.norm(B - T[0])
        assert abs(L - L_ref) < 1e-9, (L, L_ref)
        assert np.linalg.norm(T[0] - T_ref) < 1e-9
        done += 1


def test_caspr_s_leaving_point_where_its_arc_is_below_pi():
    """CASPR's BaseRotatingPulleyAttachment puts the leaving point at
    C + ρ²(B − C) − ρ√(1 − ρ²) n × (B − C), ρ = r/|B − C|, n the unit of u × (B − A), and its
    arc at r·acos(n₁·n₂) (at most π): the same where the wrap is below π."""
    n_ok = 0
    while n_ok < 100:
        A, u, r, B = _random_case()
        d = B - A
        if np.linalg.norm(d - (d @ u) * u) < 3 * r:
            continue
        T, wrapped, C = pulleys.wrap(A[None], u[None], np.array([r]), B[None])
        if wrapped[0] / r > math.pi - 1e-6:
            continue
        n = np.cross(u, d)
        n /= np.linalg.norm(n)
        rho = r / np.linalg.norm(B - C[0])
        T_caspr = C[0] + rho**2 * (B - C[0]) - rho * math.sqrt(1 - rho**2) * np.cross(n, B - C[0])
        n1, n2 = (A - C[0]) / r, (T_caspr - C[0]) / r
        assert np.linalg.norm(T[0] - T_caspr) < 1e-12
        assert abs(wrapped[0] - r * math.acos(np.clip(n1 @ n2, -1, 1))) < 1e-9
        n_ok += 1


def _caroca_like() -> object:
    """A spatial rigid robot with caster pulleys on all eight cables (CAROCA's layout)."""
    anchors = [[1.659, -2.850, 3.221], [1.350, -3.159, 3.221], [-1.350, -3.159, 3.221], [-1.659, -2.850, 3.221],
               [-1.659, 2.850, 3.221], [-1.350, 3.159, 3.221], [1.350, 3.159, 3.221], [1.659, 2.850, 3.221]]
    att = [[0.16, 0.14, 0.105], [-0.13, -0.21, -0.105], [0.13, -0.21, 0.105], [-0.16, 0.14, -0.105],
           [-0.16, -0.14, 0.105], [0.13, 0.21, -0.105], [-0.13, 0.21, 0.105], [0.16, -0.14, -0.105]]
    d = {"name": "pulleyed", "motion": "spatial_rigid", "mass": 10.0, "inertia": [1.0, 1.0, 1.0],
         "gravity": [0.0, 0.0, -9.81], "t_min": 1.0, "t_max": 1000.0, "home": [0.0, 0.0, 1.5, 0.0, 0.0, 0.0],
         "bounds": [[-1.2, -2.5, 0.2], [1.2, 2.5, 3.0]],
         "cables": [{"anchor": a, "attachment": b, "pulley": {"radius": 0.045, "axis": [0.0, 0.0, 1.0]}}
                    for a, b in zip(anchors, att)]}
    return _from_dict(d, "pulleyed")


def test_the_structure_matrix_is_the_lengths_gradient_and_the_accelerations_their_second_derivative():
    """J = −Wᵀ equals the finite-difference gradient of the lengths (the fork turns freely:
    the length is stationary in its angle), and l̈ the second difference along a motion."""
    rob = _caroca_like()
    for _ in range(20):
        p = np.r_[RNG.uniform(-0.5, 0.5, 2), RNG.uniform(1.0, 2.0), RNG.uniform(-0.3, 0.3, 3)]
        v, a = RNG.normal(size=6) * 0.3, RNG.normal(size=6) * 0.3
        v[3:] = a[3:] = 0.0  # translations: the pose's rate is the twist
        J = rob.jacobian(p)
        h = 1e-6
        num = np.array([(rob.lengths(p + h * np.eye(6)[k]) - rob.lengths(p - h * np.eye(6)[k])) / (2 * h)
                        for k in range(3)]).T
        assert np.abs(J[:, :3] - num).max() < 1e-8
        h = 1e-4
        path = [rob.lengths(p + v * t + 0.5 * a * t * t) for t in (-h, 0.0, h)]
        lddot = (path[0] - 2 * path[1] + path[2]) / h**2
        assert np.abs(cable_accelerations(rob, p, v, a) - lddot).max() < 1e-5


def test_a_pulley_entry_is_checked():
    base = {"name": "p", "motion": "spatial_point", "mass": 1.0, "gravity": [0, 0, -9.81], "t_min": 1.0, "t_max": 100.0,
            "home": [0.0, 0.0, 1.0], "bounds": [[-0.9, -0.9, 0.1], [0.9, 0.9, 1.9]],
            "cables": [{"anchor": [x, y, 2.0]} for x, y in ((-1, -1), (1, -1), (1, 1), (-1, 1))]}
    d = dict(base, cables=[dict(c, pulley={"radius": 0.05, "axis": [0, 0, 2]}) for c in base["cables"]])
    rob = _from_dict(d, "p")
    assert rob.pulleys[0] == (0.05, 0.0, 0.0, 1.0)
    assert rob.lengths(np.array(rob.home))[0] > np.linalg.norm(np.array([1.0, 1.0, 1.0]))  # the wrap adds
    from cddr_mj.core.errors import ConfigError
    for bad in ({"radius": -1}, {"axis": [0, 0, 1]}, {"radius": 0.05, "axis": [0, 0, 0]}, {"radius": 0.05, "tilt": 1}):
        with pytest.raises(ConfigError, match="pulley"):
            _from_dict(dict(base, cables=[dict(base["cables"][0], pulley=bad)] + base["cables"][1:]), "p")


def test_mujoco_s_tendon_follows_the_wrap_along_a_motion():
    """CAROCA with its rotating pulleys moved through a 2 s motion (x, y, z and two angles),
    the forks turned as the plant turns them (from the pose and twist at each 1 ms sample's
    start, mjcf.fork_quats): MuJoCo's tendon lengths, less the entry run, equal the model's
    lengths from the fixed points within 0.01 mm at every physics step."""
    import mujoco

    from cddr_mj.model.config import PhysicsParams, RobotConfig
    from cddr_mj.model.mjcf import ENTRY, fork_quats, pose_to_qpos
    from cddr_mj.sim.plants import PhysicsPlant

    pl = PhysicsPlant(RobotConfig(name="caspr_caroca_with_rotating_pulleys"), 0.001, 10, PhysicsParams(winch="torque"))
    m, geo = pl.model, pl.geo
    d = mujoco.MjData(m)
    p0 = np.asarray(geo.home, dtype=float)
    dp = np.array([0.4, -0.3, 0.5, 0.1, -0.05, 0.2])
    T, h = 2.0, m.opt.timestep
    sub = int(round(0.001 / h))
    worst = 0.0

    def pose(t):
        return p0 + dp * 0.5 * (1 - np.cos(np.pi * t / T))

    for k in range(int(T / 0.001)):
        t0 = k * 0.001
        v = dp * 0.5 * np.pi / T * np.sin(np.pi * t0 / T)
        twist = geo.twist_of_pose_rate(pose(t0), v)
        quats = fork_quats(geo, pl._fork_e0, pose(t0), twist, np.arange(sub) * h)
        for j in range(sub):
            p = pose(t0 + j * h)
            d.qpos[:7] = pose_to_qpos(geo, p)
            d.mocap_quat[:] = quats[j]
            mujoco.mj_kinematics(m, d)
            mujoco.mj_tendon(m, d)
            worst = max(worst, float(np.abs(d.ten_length[: geo.n] - ENTRY - geo.lengths(p)).max()))
    assert worst < 1e-5, worst


def test_ctc_follows_caroca_over_its_pulleys_when_its_model_has_them():
    """ctc on CAROCA's torque winches, a 2 s quintic step: over caster pulleys it tracks as
    closely as CAROCA without them (RMS below 0.05 mm in x, y, z); a model that leaves the
    pulleys out (`ctc.pulleys=false`) shows their cost (measured: 0.6 mm RMS in z)."""
    import cddr_mj

    def rms(robot):
        cfg = cddr_mj.config("step", robot=robot, profile="quintic", duration=2.0, controllers=("ctc",),
                             plants=("physics",), winch="torque", video=False, figures=False)
        r = cddr_mj.simulate(cfg, "ctc", "physics").record
        return np.sqrt(np.mean(r.error_dense[:, :3] ** 2, axis=0))

    plain = rms("caspr_caroca")
    over = rms("caspr_caroca_with_rotating_pulleys")
    assert plain.max() < 0.05e-3 and over.max() < 0.05e-3, (plain, over)
    import dataclasses

    cfg = cddr_mj.config("step", robot="caspr_caroca_with_rotating_pulleys", profile="quintic", duration=2.0,
                         controllers=("ctc",), plants=("physics",), winch="torque", video=False, figures=False)
    cfg = dataclasses.replace(cfg, controller_params={"ctc": dataclasses.replace(cfg.controller_params["ctc"],
                                                                                 pulleys=False)})
    r = cddr_mj.simulate(cfg, "ctc", "physics").record
    blind = np.sqrt(np.mean(r.error_dense[:, :3] ** 2, axis=0))
    assert blind.max() > 5 * over.max() and blind.max() > 0.1e-3, blind
