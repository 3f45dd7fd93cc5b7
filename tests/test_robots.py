"""Any robot: the library's files, the maths of every motion against MuJoCo's own numbers,
statics at rest, KNTU by hand, and one loop over robots x controllers x plants."""

import json

import mujoco
import numpy as np
import pytest

import cddr_mj
from cddr_mj.model.config import PAPER_ANCHORS
from cddr_mj.core.errors import ConfigError
from cddr_mj.model.mjcf import build_model, pose_to_qpos
from cddr_mj.sim.plants import PhysicsPlant
from cddr_mj.model.robot import (MOTIONS, library, load_robot, matrix_to_rotvec, quat_to_rotvec, rotvec_rate,
                           rotvec_to_matrix, rotvec_to_quat)
from cddr_mj.sim.simulation import simulate
from cddr_mj.model.tension import distribute

ROBOTS = library()
OTHERS = tuple(r for r in ROBOTS if r != "cddr4")


def _poses(geo, k=3, seed=0):
    """Poses near home, inside the bounds."""
    rng = np.random.default_rng(seed)
    home = np.asarray(geo.home, dtype=float)
    span = 0.1 * np.ptp(np.asarray(geo.bounds, dtype=float), axis=0)
    out = []
    for _ in range(k):
        p = home.copy()
        p[: geo.npos] += rng.uniform(-1, 1, geo.npos) * span
        p[geo.npos:] += rng.uniform(-0.1, 0.1, geo.m - geo.npos)
        out.append(p)
    return np.array(out)


def test_the_library_holds_the_five_robots_and_each_names_its_source():
    assert set(ROBOTS) >= {"cddr4", "kntu", "tri3", "suspended4", "ipanema1"}
    motions = {load_robot(r).motion for r in ROBOTS}
    assert motions == set(MOTIONS)
    for r in ROBOTS:
        geo = load_robot(r)
        assert geo.source and geo.n >= geo.m + 1
    assert load_robot("tri3").n == 3 and load_robot("ipanema1").n == 8


def test_the_cddr4_file_is_the_default_robot():
    geo = load_robot("cddr4")
    rc = cddr_mj.config("step").physics
    assert tuple(a[:2] for a in geo.anchors) == PAPER_ANCHORS == rc.anchors
    assert (geo.mass, geo.t_min, geo.t_max, geo.kv) == (rc.mass, rc.pretension, rc.t_max, rc.kv)
    assert rc.name == "cddr4"


def test_kntu_is_caspr_s_robot():
    """The numbers of CASPR's KNTU_planar model files."""
    geo = load_robot("kntu")
    assert geo.motion == "planar_rigid" and geo.mass == 5.0 and geo.inertia == (0.1,)
    assert (geo.t_min, geo.t_max) == (0.001, 60.0) and geo.gravity == (0.0, 0.0, 0.0)
    np.testing.assert_array_equal(geo.A[:, :2], [(-1.12, -1.05), (-1.12, 1.05), (1.12, -1.05), (1.12, 1.05)])
    np.testing.assert_array_equal(geo.B[:, :2], [(-0.15, 0), (-0.15, 0), (0.15, 0), (0.15, 0)])


@pytest.mark.parametrize("name", ROBOTS)
def test_lengths_jacobian_and_forces_equal_mujoco_s(name):
    """ten_length, the dense ten_J (a free joint's angular columns are in the body frame)
    and the servo forces kv·(ctrl − L̇), clamped, against MuJoCo, to 1e-10."""
    rc = cddr_mj.config("step", robot=name).physics
    geo = rc.geometry
    m = build_model(rc)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(1)
    for p in _poses(geo):
        d.qpos[:] = pose_to_qpos(geo, p) if name != "cddr4" else p
        twist = rng.normal(0, 0.05, geo.m)
        if geo.motion == "spatial_rigid":  # MuJoCo's qvel: world linear, body-frame angular velocity
            R = geo.rotation(p)
            d.qvel[:] = np.concatenate([twist[:3], R.T @ twist[3:]])
        else:
            d.qvel[:] = twist
        d.ctrl[:] = rng.normal(0, 0.05, geo.n)
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(d.ten_length, geo.lengths(p), rtol=0, atol=1e-10)
        J = np.zeros((m.ntendon, m.nv))
        mujoco.mju_sparse2dense(J, d.ten_J, m.ten_J_rownnz, m.ten_J_rowadr, m.ten_J_colind)
        Jg = geo.jacobian(p)
        if geo.motion == "spatial_rigid":
            Jg = np.hstack([Jg[:, :3], Jg[:, 3:] @ geo.rotation(p)])
        np.testing.assert_allclose(J, Jg, rtol=0, atol=1e-10)
        ldot = geo.cable_rates(p, twist)
        np.testing.assert_allclose(d.ten_velocity, ldot, rtol=0, atol=1e-10)
        want = np.clip(rc.kv * (d.ctrl - ldot), -rc.force_limit, 0.0)
        np.testing.assert_allclose(d.actuator_force, want, rtol=0, atol=1e-10)


@pytest.mark.parametrize("name", ROBOTS)
def test_structure_matrix_is_minus_j_transposed_and_holds_the_wrench(name):
    geo = load_robot(name)
    for p in _poses(geo):
        W = geo.structure_matrix(p)
        assert W.shape == (geo.m, geo.n)
        np.testing.assert_allclose(W, -geo.jacobian(p).T, atol=1e-15)
        w = geo.gravity_wrench()
        for method in ("closed_form", "improved", "qp"):
            d = distribute(W, w, geo.t_min, geo.t_max, method)
            if bool(d.feasible):
                np.testing.assert_allclose(W @ d.t, w, atol=1e-7)
                assert np.all(d.t >= geo.t_min - 1e-7) and np.all(d.t <= geo.t_max + 1e-7)


@pytest.mark.parametrize("name", ROBOTS)
def test_forward_kinematics_inverts_the_lengths(name):
    geo = load_robot(name)
    for p in _poses(geo, seed=3):
        np.testing.assert_allclose(geo.forward_kinematics(geo.lengths(p)), p, atol=1e-9)


def test_rotations_by_their_definitions():
    rng = np.random.default_rng(2)
    for _ in range(5):
        r = rng.normal(0, 0.6, 3)
        w = rng.normal(0, 1.0, 3)
        R = rotvec_to_matrix(r)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
        np.testing.assert_allclose(matrix_to_rotvec(R), r, atol=1e-12)
        np.testing.assert_allclose(quat_to_rotvec(rotvec_to_quat(r)), r, atol=1e-12)
        q = np.zeros(4)
        mujoco.mju_axisAngle2Quat(q, r / np.linalg.norm(r), np.linalg.norm(r))
        np.testing.assert_allclose(rotvec_to_quat(r), q, atol=1e-14)
        h = 1e-6  # R(r + h ṙ) ≈ exp(h [ω]×) R: the rate of the rotation vector under ω
        rd = rotvec_rate(r, w)
        dR = (rotvec_to_matrix(r + h * rd) - rotvec_to_matrix(r - h * rd)) / (2 * h)
        wx = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        np.testing.assert_allclose(dR, wx @ R, atol=1e-8)


def test_kntu_statics_by_hand():
    """KNTU at (0.1, −0.05, 0.2 rad): the unit vectors and moments written out, then Pott's
    closed form t = t_m + W⁺(0 − W t_m) in [0.001, 60] N."""
    geo = load_robot("kntu")
    x, y, th = 0.1, -0.05, 0.2
    c, s = np.cos(th), np.sin(th)
    anchors = [(-1.12, -1.05), (-1.12, 1.05), (1.12, -1.05), (1.12, 1.05)]
    arms = [(-0.15, 0.0), (-0.15, 0.0), (0.15, 0.0), (0.15, 0.0)]
    cols = []
    for (ax, ay), (bx, by) in zip(anchors, arms):
        rbx, rby = c * bx - s * by, s * bx + c * by  # R b
        dx, dy = ax - (x + rbx), ay - (y + rby)
        L = np.hypot(dx, dy)
        ux, uy = dx / L, dy / L
        cols.append((ux, uy, rbx * uy - rby * ux))
    W = np.array(cols).T
    np.testing.assert_allclose(geo.structure_matrix([x, y, th]), W, atol=1e-15)
    tm = np.full(4, (0.001 + 60.0) / 2)
    t = tm + W.T @ np.linalg.solve(W @ W.T, -W @ tm)
    d = distribute(geo.structure_matrix([x, y, th]), np.zeros(3), 0.001, 60.0, "closed_form")
    np.testing.assert_allclose(d.t, t, atol=1e-12)
    assert bool(d.feasible) and np.allclose(W @ t, 0, atol=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_each_robot_at_rest_carries_its_closed_form_statics(name):
    """Held at rest at home (no rate command) in the physics plant, every cable carries the
    closed-form tension of its statics (gravity where the file has it) within 0.02 N."""
    cfg = cddr_mj.config("step", robot=name, plants=("physics",), controllers=("pi",), duration=1.0)
    geo = cfg.robot.geometry
    home = np.asarray(cfg.scenario.start, dtype=float)
    want = distribute(geo.structure_matrix(home), geo.gravity_wrench(), geo.t_min, geo.t_max, "closed_form")
    assert bool(want.feasible)
    plant = PhysicsPlant(cfg.robot, cfg.timing.ts, 5)
    plant.reset(home)
    for _ in range(5):
        p = plant.hold(np.zeros(geo.n))
    ten = plant.dense()["tension"][-1]
    np.testing.assert_allclose(ten, want.t, atol=0.02)
    np.testing.assert_allclose(p, home, atol=1e-6)


@pytest.mark.parametrize("plant", ["kinematic", "physics"])
@pytest.mark.parametrize("controller", ["pi", "smc", "fuzzy_smc"])
@pytest.mark.parametrize("name", OTHERS)
def test_every_robot_controller_and_plant_runs_finite_deterministic_and_taut(name, controller, plant):
    """Short step runs of every library robot. Taut after 1 s: at most one physics step in a
    thousand slack (the rate command steps at each sample, and the servo's force steps by
    kv·ΔL̇ with it: KNTU's kv 5000 turns a 15 mm/s step into 75 N for the first step)."""
    cfg = cddr_mj.config("step", robot=name, duration=3.0, controllers=(controller,), plants=(plant,))
    a, b = simulate(cfg, controller, plant), simulate(cfg, controller, plant)
    geo = cfg.robot.geometry
    assert a.position.shape == (30, geo.m) and a.rates_cmd.shape == (30, geo.n) and a.coords == geo.coords
    assert np.isfinite(a.position_dense).all() and np.isfinite(a.lengths_dense).all()
    np.testing.assert_array_equal(a.position_dense, b.position_dense)
    m = cddr_mj.SimulationResult(cfg, a).metrics()
    assert set(m["ise"]) == set(geo.coords)
    assert m["ise"]["x"] < 0.05
    if plant == "physics":
        assert a.tension_dense.shape[1] == geo.n
        assert m["slack_after_1s_fraction"] <= 1e-3, m["last_slack"]


def test_a_user_s_robot_file_runs(tmp_path):
    """A robot file written here: a planar point mass on five cables, in the vertical plane."""
    f = tmp_path / "pent.toml"
    cables = "".join(f"[[cables]]\nanchor = [{0.6 * np.cos(a):.6f}, {0.6 * np.sin(a):.6f}, 0.0]\n"
                     for a in np.linspace(0, 2 * np.pi, 6)[:-1] + np.pi / 2)
    f.write_text(f'motion = "planar_point"\nmass = 0.2\ngravity = [0.0, -9.81, 0.0]\nt_min = 1.0\nt_max = 40.0\n{cables}')
    cfg = cddr_mj.config("square", robot=str(f), duration=4.0, side=0.2)
    assert cfg.robot.geometry.n == 5 and cfg.physics.kv == 100.0 and cfg.robot.mass == 0.2
    r = cddr_mj.run(cfg)
    for c in ("pi", "smc", "fuzzy_smc"):
        m = r.metrics["physics"][c]
        assert m["slack_after_1s_fraction"] <= 1e-3 and m["tension_max"] <= 40.0
        assert set(m["ise"]) == {"x", "y"} and m["ise"]["x"] < 0.01


@pytest.mark.parametrize("text, words", [
    ('motion = "planar"\nmass = 1\n', "motion must be one of"),
    ('motion = "planar_point"\nmass = -1\n[[cables]]\nanchor = [0, 1, 0]\n', "mass"),
    ('motion = "planar_point"\nmass = 1\n[[cables]]\nanchor = [0, 1, 0]\n', "needs at least 3 cables"),
    ('motion = "planar_rigid"\nmass = 1\n' + '[[cables]]\nanchor = [0, 1, 0]\n' * 4, "inertia"),
    ('motion = "planar_point"\nmass = 1\ncolour = 2\n', "unknown key 'colour'"),
    ('motion = "planar_point"\nmass = 1\n[[cables]]\nanchor = [0, 1, 0.5]\n' * 1, "leaves the x-y plane"),
    ('motion = "planar_point"\nmass = [1\n', "not valid TOML"),
])
def test_bad_robot_files_are_one_line_errors(tmp_path, capsys, text, words):
    from cddr_mj.cli.run import main

    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError, match=words):
        cddr_mj.config("step", robot=str(f))
    assert main(["step", "--robot", str(f), "--no-video", "--out", str(tmp_path / "runs")]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def test_an_unknown_robot_name_lists_the_library(capsys, tmp_path):
    from cddr_mj.cli.run import main

    assert main(["step", "--robot", "nope", "--no-video", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "'nope' is not in the library" in err and "kntu" in err


def test_start_and_target_take_the_motion_s_coordinates():
    cfg = cddr_mj.config("step", robot="kntu", start=(0.05, 0.0, 0.1), target=(0.1, -0.1, -0.05), duration=2.0,
                         controllers=("smc",), plants=("kinematic",))
    r = simulate(cfg, "smc", "kinematic")
    np.testing.assert_allclose(r.position[0], (0.05, 0.0, 0.1))
    np.testing.assert_allclose(r.reference[0], (0.1, -0.1, -0.05))
    e0, e1 = (np.abs(r.error_dense[i]) for i in (0, -1))
    assert np.all(e1 < 0.25 * e0)  # on its way to the target in every coordinate
    with pytest.raises(ConfigError, match="--start has 6 coordinates; robot kntu has 3"):
        cddr_mj.config("step", robot="kntu", start=(0, 0, 0, 0, 0, 0))
    two = cddr_mj.config("square", robot="ipanema1", start=(0.1, 0.0))  # x, y given: the rest from home
    assert two.scenario.start == (0.1, 0.0, 1.0, 0.0, 0.0, 0.0)


def test_a_reference_outside_a_robot_s_workspace_is_refused_before_running():
    with pytest.raises(ConfigError, match="outside the workspace \\(the robot's bounds\\)"):
        cddr_mj.run(cddr_mj.config("step", robot="kntu", target=(1.5, 0.0, 0.0), duration=1.0))
    with pytest.raises(ConfigError, match="wrench-feasible workspace"):
        cddr_mj.run(cddr_mj.config("step", robot="ipanema1", target=(0.3, -0.3, 1.2, 0.0, 0.0, 0.4), duration=1.0))


def test_run_cli_with_a_robot_writes_metrics_per_coordinate(tmp_path, requires_gl):
    from cddr_mj.cli.run import main

    assert main(["square", "--robot", "kntu", "--duration", "2", "--controllers", "pi,smc", "--quiet",
                 "--out", str(tmp_path)]) == 0
    (run,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    met = json.loads((run / "metrics.json").read_text())
    assert set(met["runs"]["physics"]["pi"]["ise"]) == {"x", "y", "theta"}
    cfg = json.loads((run / "config.json").read_text())["config"]
    assert cfg["robot"]["name"] == "kntu" and cfg["robot"]["mass"] == 5.0
    assert (run / "video.mp4").stat().st_size > 10_000
    again = cddr_mj.load_run(run)
    assert again.records["physics"]["pi"].coords == ("x", "y", "theta")
    assert again.config.robot.name == "kntu"


def test_workspace_maps_of_any_robot_by_their_known_shapes(tmp_path):
    """Wrench closure: the triangle of tri3's anchors (half its bounding box), nowhere for a
    robot hung from above (cables cannot push it down), IPAnema 1 near its centre; the
    wrench-feasible set inside the closure set where there is no load, and the CLI's map."""
    from cddr_mj.cli.workspace import main, robot_map

    tri = robot_map(cddr_mj.config("step", robot="tri3").robot, 81)
    assert abs(float(np.mean(tri.closure)) - 0.5) < 0.03
    A = load_robot("tri3").A2
    X, Y = np.meshgrid(tri.x, tri.y)
    inside = np.ones(X.shape, dtype=bool)
    for i in range(3):  # the same side of each edge as the opposite vertex
        a, b, c = A[i], A[(i + 1) % 3], A[(i + 2) % 3]
        side = lambda px, py: (b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0])  # noqa: E731
        inside &= np.sign(side(X, Y)) == np.sign(side(*c))
    assert np.mean(tri.closure == inside) > 0.97
    assert np.all(tri.feasible <= tri.closure)
    hung = robot_map(cddr_mj.config("step", robot="suspended4").robot, 21)
    assert not hung.closure.any() and hung.feasible[10, 10]
    ipa = robot_map(cddr_mj.config("step", robot="ipanema1").robot, 21, {"z": 1.0})
    assert ipa.closure[10, 10] and ipa.feasible[10, 10] and ipa.at[0] == ("z", 1.0)
    with pytest.raises(ConfigError, match="slices x-y at its other coordinates"):
        robot_map(cddr_mj.config("step", robot="kntu").robot, 11, {"z": 1.0})
    assert main(["--robot", "kntu", "--grid", "21", "--at", "theta=0.1", "--out", str(tmp_path)]) == 0
    (d,) = tmp_path.iterdir()
    with np.load(d / "workspace.npz") as z:
        assert z["closure"].shape == z["feasible"].shape == (19, 19) and (d / "workspace.png").is_file()


def test_the_paper_robot_gets_the_references_own_defaults_from_its_file():
    """cddr4.toml names the paper's scenarios with the references' own defaults (the step of
    Fig. 6, the square of Fig. 8, the disturbance's hold point, the circle): through the one
    rule every robot file follows, every reference's parameters are its Params' defaults."""
    from cddr_mj.core.registry import references
    from cddr_mj.model.config import robot_reference_defaults

    for name in references.names():
        if not references.get(name).__module__.startswith("cddr_mj."):  # a user's reference an earlier test loaded
            continue
        cls = references.get(name).Params
        got = robot_reference_defaults("cddr4", name)
        if cls is None or name in ("timed", "waypoints"):  # no defaults of their own: a file or points
            assert got == {}, (name, got)
            continue
        want = cls()
        assert got and all(getattr(want, k) == v for k, v in got.items()), (name, got)


def test_wrench_closure_in_the_plane_agrees_with_the_linear_program():
    """m = 2: the angular-gap rule (no gap of π between the cables' directions) against the
    linear program t >= 1, W t = 0 it replaces, on random unit columns (n = 3..6, some poses
    with every cable in a half-plane) and on cddr4's and tri3's maps."""
    from scipy import optimize

    from cddr_mj.model.feasibility import robot_map, wrench_closure

    rng = np.random.default_rng(3)
    for n in (3, 4, 5, 6):
        ang = rng.uniform(-np.pi, np.pi, (300, n))
        ang[:100] = rng.uniform(0.0, 0.95 * np.pi, (100, n))  # all in one half-plane: no closure
        W = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        got = wrench_closure(W)
        lp = [optimize.linprog(np.zeros(n), A_eq=w, b_eq=np.zeros(2), bounds=[(1.0, None)] * n,
                               method="highs").status == 0 for w in W]
        assert list(got) == lp and not got[:100].any() and got.any()
    for name, share in (("cddr4", 1.0), ("tri3", 0.5)):
        m = robot_map(cddr_mj.config("step", robot=name).robot, 41)
        assert abs(float(np.mean(m.closure)) - share) < 0.05, name


def test_wrench_closure_off_the_plane_agrees_with_nonnegative_least_squares():
    """m >= 3 (n = m + 1: the null vector's signs; more cables: the linear program) against
    another criterion: the columns positively span R^m iff every ±e_k is a non-negative
    combination of them (scipy's NNLS, residual 0). Random columns, a third of the poses
    with every column in one half-space; a batch of any shape keeps its shape."""
    from scipy import optimize

    from cddr_mj.model.feasibility import wrench_closure

    rng = np.random.default_rng(5)
    for m, n in ((3, 4), (3, 5), (3, 6), (6, 7), (6, 8)):
        W = rng.normal(size=(90, m, n))
        W[:30, 0, :] = np.abs(W[:30, 0, :])  # all in the half-space x >= 0: no closure
        got = wrench_closure(W)
        E = np.vstack([np.eye(m), -np.eye(m)])
        want = [all(optimize.nnls(w, e)[1] < 1e-9 for e in E) for w in W]
        assert got.shape == (90,) and list(got) == want and not got[:30].any() and got.any(), (m, n)
        assert wrench_closure(W[:12].reshape(3, 4, m, n)).shape == (3, 4)
    # n = m + 1 with a null vector that has a zero component (cable 4 idle): no closure, whichever
    # sign the SVD gives the null vector (rotated and scaled copies give it both signs)
    e = np.eye(3)
    for _ in range(20):
        R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        W = R @ (np.array([e[0], e[1], -(e[0] + e[1]), e[2]]).T * rng.uniform(0.5, 2.0, 4))
        assert not wrench_closure(W)
    # the plane's rule at its edge: a gap of exactly π is no closure
    assert not wrench_closure(np.array([[1.0, -1.0, 0.0], [0.0, 0.0, 1.0]]))
    assert wrench_closure(np.array([[1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, -1.0]]))
