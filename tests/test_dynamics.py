"""The dynamics of every library robot against MuJoCo's own numbers: M against mj_fullM,
h against qfrc_bias, the inverse dynamics against mj_inverse, at random states, with and
without the winches' reflected inertia and damping (tendon armature and damping)."""

import mujoco
import numpy as np
import pytest

import cddr_mj
from cddr_mj.model import dynamics as dyn
from cddr_mj.model.mjcf import build_model, pose_to_qpos
from cddr_mj.model.robot import library, rotvec_to_matrix

ROBOTS = library()
DRIVES = [dyn.Drive(), dyn.Drive(armature=1.7, damping=3.0)]


def _states(geo, k=4, seed=0):
    """Poses near home (inside the bounds, tilted up to 0.3 rad), twists and accelerations."""
    rng = np.random.default_rng(seed)
    home = np.asarray(geo.home, dtype=float)
    span = 0.15 * np.ptp(np.asarray(geo.bounds, dtype=float), axis=0)
    for _ in range(k):
        p = home.copy()
        p[: geo.npos] += rng.uniform(-1, 1, geo.npos) * span
        p[geo.npos:] += rng.uniform(-0.3, 0.3, geo.m - geo.npos)
        yield p, rng.normal(0, 0.5, geo.m), rng.normal(0, 2.0, geo.m)


def _mujoco(cfg, geo, pose, twist, accel=None):
    """MuJoCo's M, bias, qfrc_inverse (when accel is given) and T with qvel = T·twist."""
    m = build_model(cfg.physics)
    d = mujoco.MjData(m)
    d.qpos[:] = pose_to_qpos(geo, pose)
    T = np.eye(geo.m)
    if geo.motion == "spatial_rigid":  # the free joint's ω is in the body frame
        T[3:, 3:] = rotvec_to_matrix(pose[3:6]).T
    d.qvel[:] = T @ twist
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    out = {"M": M, "bias": d.qfrc_bias.copy(), "T": T}
    if accel is not None:
        d.qacc[:] = T @ accel
        mujoco.mj_inverse(m, d)
        out["inverse"] = d.qfrc_inverse.copy()
    return out


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("drive", DRIVES, ids=["no drive", "armature and damping"])
def test_mass_matrix_bias_and_inverse_dynamics_equal_mujoco_s(name, drive):
    cfg = cddr_mj.config("step", robot=name, winch_armature=drive.armature, winch_damping=drive.damping)
    _equal_mujoco(cfg, drive, seed=len(name))


def _equal_mujoco(cfg, drive, seed):
    """M, h and the inverse dynamics at random states against MuJoCo's, to 1e-9."""
    geo = cfg.robot.geometry
    for pose, twist, accel in _states(geo, seed=seed):
        mj = _mujoco(cfg, geo, pose, twist, accel)
        T = mj["T"]
        M = dyn.mass_matrix(geo, pose, drive)
        np.testing.assert_allclose(M, T.T @ mj["M"] @ T, rtol=0, atol=1e-9)
        h = dyn.bias(geo, pose, twist, drive)
        np.testing.assert_allclose(h, T.T @ mj["bias"], rtol=0, atol=1e-9)
        # mj_inverse: M qacc + bias - passive (the tendons' damping -Jᵀ D l̇)
        want = M @ accel + h - geo.structure_matrix(pose) @ (drive.damping * geo.cable_rates(pose, twist))
        np.testing.assert_allclose(want, T.T @ mj["inverse"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", ROBOTS)
def test_cable_accelerations_are_the_lengths_second_derivative(name):
    """l̈ by its closed form against a central difference of the lengths along a motion
    with constant twist rate (the pose moved by pose_rate, second order)."""
    geo = cddr_mj.config("step", robot=name).robot.geometry
    for pose, twist, accel in _states(geo, k=2, seed=7):
        h = 1e-4

        def at(s):  # the pose and twist at time s, integrated in small steps from 0
            p, v = pose.copy(), twist.copy()
            n = 50
            dt = s / n
            for _ in range(n):
                vm = v + 0.5 * dt * accel
                p = p + dt * geo.pose_rate(p + 0.5 * dt * geo.pose_rate(p, vm), vm)
                v = v + dt * accel
            return p

        L = [geo.lengths(at(s)) for s in (-h, 0.0, h)]
        fd = (L[0] - 2 * L[1] + L[2]) / h ** 2
        np.testing.assert_allclose(dyn.cable_accelerations(geo, pose, twist, accel), fd, rtol=0, atol=2e-4)


def test_the_drive_table_reflects_to_the_cable():
    """IPAnema's Rexroth MSK050B: J 1.527e-3 kg m², gear 3, drum 0.05 m: A = J (G/r)² = 5.497 kg."""
    d = dyn.Drive.of_winch(inertia=1.527e-3, gear=3.0, radius=0.05, viscous=0.01, coulomb=0.2)
    assert d.armature == pytest.approx(1.527e-3 * 60 ** 2) and d.armature == pytest.approx(5.4972)
    assert d.damping == pytest.approx(0.01 * 3600) and d.friction == pytest.approx(0.2 * 60)


@pytest.mark.parametrize("name", ROBOTS)
def test_inverse_dynamics_holds_the_motion_and_the_motor_pulls_subtract_the_drive(name):
    cfg = cddr_mj.config("step", robot=name)
    geo = cfg.robot.geometry
    drive = dyn.Drive(armature=2.0, damping=1.5, friction=0.3)
    held = 0
    home = (np.asarray(geo.home, dtype=float), np.full(geo.m, 0.2), np.full(geo.m, 1.0))
    for pose, twist, accel in [home, *_states(geo, k=2, seed=3)]:
        acc = 0.05 * accel  # gentle, so that the band holds it
        out = dyn.inverse_dynamics(geo, pose, 0.05 * twist, acc, geo.t_min, geo.t_max, drive=drive)
        W = geo.structure_matrix(pose)
        np.testing.assert_allclose(out.wrench, dyn.mass_matrix(geo, pose) @ acc + dyn.bias(geo, pose, 0.05 * twist),
                                   rtol=1e-12, atol=1e-12)
        if bool(out.feasible):
            np.testing.assert_allclose(W @ out.tensions, out.wrench, rtol=0, atol=1e-8)
        ld = geo.cable_rates(pose, 0.05 * twist)
        ldd = dyn.cable_accelerations(geo, pose, 0.05 * twist, acc)
        np.testing.assert_allclose(out.torques, out.tensions - 2.0 * ldd - 1.5 * ld - 0.3 * np.sign(ld), rtol=0,
                                   atol=1e-12)
        if bool(out.feasible):  # the forward dynamics of those tensions gives the acceleration back
            np.testing.assert_allclose(dyn.forward_dynamics(geo, pose, 0.05 * twist, out.tensions), acc, rtol=0,
                                       atol=1e-8)
            held += 1
    assert held >= 1  # the gentle motions are held somewhere near home


def test_the_inverse_dynamics_of_a_reference_agrees_with_mj_inverse():
    """kntu on a circle with its drive (armature and damping; no dry friction, which
    mj_inverse gives as a constraint force): W·τ, the motor pulls' wrench, is MuJoCo's
    qfrc_inverse of the reference's motion, at grid points along it."""
    cfg = cddr_mj.config("circle", robot="kntu", winch="torque", winch_friction=0.0, duration=6.0)
    res = cddr_mj.inverse_dynamics(cfg)
    geo = cfg.robot.geometry
    assert res.feasible.all() and res.torque_unit.startswith("N m")
    # MuJoCo's side: the drive as tendon armature and damping, which the torque winches' drums
    # equal while their cables are taut (tests/test_drums.py)
    taut = cddr_mj.config("circle", robot="kntu", winch_armature=cfg.physics.winch_armature,
                          winch_damping=cfg.physics.winch_damping, duration=6.0)
    for i in range(0, len(res.t), 750):
        q, v, a = res.pose[i], res.twist[i], res.accel[i]
        mj = _mujoco(taut, geo, q, v, a)
        W = geo.structure_matrix(q)
        np.testing.assert_allclose(W @ res.pulls[i], mj["T"].T @ mj["inverse"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(W @ res.tensions[i], res.wrench[i], rtol=0, atol=1e-9)
    _, gear, radius, _, _ = geo.winch
    np.testing.assert_allclose(res.torques, res.pulls * radius / gear, rtol=1e-15)


def test_the_dynamics_command_writes_its_run_directory(tmp_path, capsys):
    from cddr_mj.cli.dynamics import main

    assert main(["circle", "--robot", "ipanema1", "--winch", "torque", "--duration", "3", "--out", str(tmp_path)]) == 0
    (d,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    lines = (d / "tensions.csv").read_text().splitlines()
    n = 8
    assert lines[0] == "t," + ",".join(f"tension_{i}" for i in range(1, n + 1)) + "," + ",".join(
        f"torque_{i}" for i in range(1, n + 1)) + ",feasible"
    assert len(lines) == 1 + 3001 and lines[-1].endswith(",1")
    assert {"config.json", "report.md", "inverse_dynamics.png", "index.html"} <= {p.name for p in d.iterdir()}
    assert "exists at every one of the 3001 grid points" in capsys.readouterr().out
    # an infeasible reference: a 0.1 kg effector hung vertically from a band that cannot hold it
    assert main(["step", "--plane", "vertical", "--pretension", "20", "--t-max", "21", "--out", str(tmp_path / "b"),
                 "--duration", "1"]) == 0
    (b,) = [p for p in (tmp_path / "b").iterdir() if p.is_dir()]
    text = (b / "report.md").read_text()
    assert "no tension distribution within [20, 21] N" in text and "| from s | to s |" in text


def test_a_model_based_run_on_an_infeasible_reference_is_refused_with_the_times(tmp_path, capsys):
    from cddr_mj.cli.run import main

    argv = ["step", "--robot", "kntu", "--profile", "quintic", "--move-time", "0.2", "--controllers", "ctc",
            "--plant", "physics", "--winch", "torque", "--duration", "1", "--no-video", "--out", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "dynamically infeasible on robot kntu" in err and " s" in err and len(err.splitlines()) == 1
    assert not any(tmp_path.iterdir())


OFFSET_ROBOTS = {
    "planar_com": 'motion = "planar_rigid"\nmass = 2.0\ninertia = [0.05]\ncom = [0.03, -0.02]\nt_min = 1.0\nt_max = 80.0\n'
                  + "".join(f"[[cables]]\nanchor = [{x}, {y}, 0.0]\nattachment = [{bx}, 0.0, 0.0]\n"
                            for x, y, bx in ((-1, -1, -0.1), (-1, 1, -0.1), (1, -1, 0.1), (1, 1, 0.1))),
    # IPAnema 1 with its centre of mass 4 cm off the joint frame and products of inertia
    "spatial_com": "ipanema1",
}


@pytest.mark.parametrize("name", sorted(OFFSET_ROBOTS))
def test_a_centre_of_mass_off_the_origin_and_products_of_inertia_equal_mujoco_s(name, tmp_path):
    """`com` and a full inertia tensor: M (with its coupling of force and moment), h (the
    centre of mass swinging about the origin, gravity's moment) and mj_inverse, with a drive."""
    f = tmp_path / f"{name}.toml"
    text = OFFSET_ROBOTS[name]
    if text == "ipanema1":
        from cddr_mj.model.robot import robots_dir

        text = (robots_dir() / "ipanema1.toml").read_text().replace("inertia = [14.0, 14.0, 14.0]",
                                                                     "inertia = [14.0, 14.0, 14.0, 0.5, -0.3, 0.2]\n"
                                                                     "com = [0.01, -0.02, 0.03]")
        assert "com = " in text
    f.write_text(text)
    drive = dyn.Drive(armature=0.8, damping=2.0)
    cfg = cddr_mj.config("step", robot=str(f), winch_armature=drive.armature, winch_damping=drive.damping)
    geo = cfg.robot.geometry
    assert any(geo.com)
    _equal_mujoco(cfg, drive, seed=11)
    # at rest the feed-forward holds gravity's moment about the origin too: the platform stays
    if any(geo.gravity):
        from cddr_mj.sim.simulation import simulate

        still = cddr_mj.config("step", robot=str(f), target=tuple(geo.home), duration=0.5, controllers=("pi",),
                               plants=("physics",), video=False, figures=False)
        r = simulate(still, "pi", "physics")
        assert np.abs(r.position_dense - np.asarray(geo.home)).max() < 1e-4
