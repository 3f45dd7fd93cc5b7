"""Tension distribution and the taut physics plant, each against an oracle here: hand
numbers, scipy's own constrained minimiser, a plain mj_step loop, the spring-mass
frequency of an elastic cable."""

import json

import mujoco
import numpy as np
import pytest
from scipy.optimize import minimize

import cddr_mj
from cddr_mj.model.config import Physics, RobotConfig
from cddr_mj.model.mjcf import SCENE_XML
from cddr_mj.sim.plants import PhysicsPlant
from cddr_mj.cli.run import main
from cddr_mj.model import tension
from cddr_mj.model.tension import METHODS, distribute, structure_matrix

SQ = np.array([(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)])
PAPER = np.array([(-0.35, -0.35), (0.35, -0.35), (0.35, 0.35), (-0.35, 0.35)])


def test_structure_matrix_columns_point_to_the_anchors():
    p = np.array([0.1, -0.2])
    W = structure_matrix(PAPER, p)
    for i in range(4):
        d = PAPER[i] - p
        np.testing.assert_allclose(W[:, i], d / np.hypot(*d), atol=1e-15)
    assert structure_matrix(PAPER, np.zeros((3, 5, 2))).shape == (3, 5, 2, 4)


def test_caspr_point_mass_by_hand():
    """5 kg, anchors (±0.5, ±0.5), vertical, t in [5, 50] N, at the centre: W Wᵀ = 2 I, so
    Pott's t = t_m + Wᵀw/2 with w = (0, 5·9.81): lower cables 27.5 − (√2/2)·49.05/2."""
    W = structure_matrix(SQ, [0.0, 0.0])
    np.testing.assert_allclose(W @ W.T, 2 * np.eye(2), atol=1e-15)
    w = np.array([0.0, 5 * 9.81])
    d = distribute(W, w, 5.0, 50.0)
    low, high = 27.5 - np.sqrt(0.5) * 49.05 / 2, 27.5 + np.sqrt(0.5) * 49.05 / 2
    np.testing.assert_allclose(d.t, [low, low, high, high], atol=1e-12)
    assert bool(d.feasible) and d.margin == pytest.approx(low - 5.0)
    assert d.describe() == f"feasible, margin {low - 5.0:.3g} N"
    # the minimum-norm solution puts the lower cables on t_min: 5, 5 and 5 + 49.05/√2
    q = distribute(W, w, 5.0, 50.0, "qp")
    np.testing.assert_allclose(q.t, [5, 5, 5 + 49.05 / np.sqrt(2), 5 + 49.05 / np.sqrt(2)], atol=1e-6)


def _scipy_min_norm(W, w, lo, hi):
    res = minimize(lambda t: float(t @ t), np.full(4, (lo + hi) / 2), method="trust-constr",
                   constraints=[{"type": "eq", "fun": lambda t: W @ t - w}], bounds=[(lo, hi)] * 4,
                   options={"gtol": 1e-12, "xtol": 1e-12, "maxiter": 5000})
    return res.x


@pytest.mark.parametrize("method", METHODS)
def test_wrench_and_bounds_at_random_feasible_poses(method):
    rng = np.random.default_rng(1)
    P = rng.uniform(-0.3, 0.3, (60, 2))
    w = np.array([0.0, 2.0 * 9.81])
    d = distribute(structure_matrix(SQ, P), w, 5.0, 50.0, method)
    ok = d.feasible
    assert ok.sum() > 30
    Wt = np.einsum("pij,pj->pi", structure_matrix(SQ, P[ok]), d.t[ok])
    np.testing.assert_allclose(Wt, np.broadcast_to(w, Wt.shape), atol=1e-8 if method == "qp" else 1e-12)
    assert np.all(d.t[ok] >= 5.0 - 1e-8) and np.all(d.t[ok] <= 50.0 + 1e-8)
    if method == "qp":
        for i in np.flatnonzero(ok)[:8]:
            ref = _scipy_min_norm(structure_matrix(SQ, P[i]), w, 5.0, 50.0)
            np.testing.assert_allclose(d.t[i], ref, atol=1e-4)


def test_improved_closed_form_reaches_poses_the_closed_form_cannot():
    rng = np.random.default_rng(2)
    P = rng.uniform(-0.45, 0.45, (400, 2))
    w = np.array([0.0, 3.0 * 9.81])
    W = structure_matrix(SQ, P)
    cf, icf, qp, poly = (distribute(W, w, 5.0, 50.0, m) for m in METHODS)
    assert np.all(cf.feasible <= icf.feasible) and np.all(icf.feasible <= qp.feasible)
    assert icf.feasible.sum() > cf.feasible.sum()
    assert np.all(qp.feasible <= poly.feasible)  # the polygon is the exact feasible set


def test_an_infeasible_pose_is_a_result_naming_cable_and_bound():
    W = structure_matrix(SQ, [0.0, 0.4])
    d = distribute(W, np.array([0.0, 300.0]), 5.0, 50.0)
    # the lower cables would have to push: the worst is cable 1 or 2, below t_min by t_min − t
    assert not bool(d.feasible) and d.bound == "t_min" and int(d.cable) in (0, 1)
    assert float(d.violation) == pytest.approx(5.0 - d.t[int(d.cable)]) and float(d.violation) > 100
    assert f"cable_{int(d.cable) + 1} would need" in d.describe() and "beyond t_min by" in d.describe()


def test_taut_hold_matches_a_plain_loop_with_the_feed_forward():
    """The plant's command is c = Ldot − t_des/kv with t_des = Pott's closed form at the
    sampled pose (written out here), stepped by plain mj_step on the MJCF file."""
    robot = RobotConfig()  # t_min 0.5 N, t_max 50 N, horizontal: w = 0
    rates = [np.array(r) for r in ((0.1, -0.2, -0.1, 0.05), (-0.3, 0.1, 0.2, -0.2))]
    plant = PhysicsPlant(robot, 0.1, len(rates))
    plant.reset(np.array([0.05, -0.1]))
    for r in rates:
        plant.hold(r)
    got = plant.dense()
    m = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    d = mujoco.MjData(m)
    d.qpos[:] = (0.05, -0.1)
    mujoco.mj_forward(m, d)
    pos = [d.qpos.copy()]
    for r in rates:
        u = (PAPER - d.qpos) / np.linalg.norm(PAPER - d.qpos, axis=1)[:, None]
        W = u.T
        tm = np.full(4, (0.5 + 50.0) / 2)
        t_des = tm + W.T @ np.linalg.inv(W @ W.T) @ (np.zeros(2) - W @ tm)
        d.ctrl[:] = r - t_des / 100.0
        for i in range(200):  # RK4 at 0.5 ms: the grid keeps every second step
            mujoco.mj_step(m, d)
            if i % 2:
                pos.append(d.qpos.copy())
    np.testing.assert_allclose(got["position"], np.array(pos), atol=1e-13)


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_at_rest_with_pretension_the_effector_stays_put(plane):
    cfg = cddr_mj.config("step", target=(0.05, 0.1), start=(0.05, 0.1), duration=10.0, plane=plane)
    r = cddr_mj.simulate(cfg, "pi", "physics").record
    assert np.max(np.hypot(*(r.position_dense - (0.05, 0.1)).T)) < 1e-6
    assert r.tension_dense.min() >= 0.5 - 1e-9


def test_zero_pretension_in_the_vertical_plane_is_refused(tmp_path, capsys):
    assert main(["step", "--plane", "vertical", "--pretension", "0", "--no-video", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--plane vertical needs --pretension > 0" in err and len(err.strip().splitlines()) == 1
    assert not tmp_path.exists() or list(tmp_path.iterdir()) == []


def test_a_reference_outside_the_feasible_workspace_is_refused_before_simulating(tmp_path, capsys):
    code = main(["step", "--plane", "vertical", "--mass", "6", "--target", "0,0.3", "--no-video", "--quiet",
                 "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "outside the wrench-feasible workspace" in err and "cable_" in err and "t_" in err
    assert len(err.strip().splitlines()) == 1
    assert not tmp_path.exists() or list(tmp_path.iterdir()) == []


def _ring(robot, push=(0.0, 0.001, 1.0, 0.0), t_end=0.5):
    plant = PhysicsPlant(robot, 0.1, int(round(t_end / 0.1)))
    plant.set_disturbances([push])
    plant.reset(np.zeros(2))
    for _ in range(int(round(t_end / 0.1))):
        plant.hold(np.zeros(4))
    x = plant.dense()["position"][:, 0]
    t = np.arange(len(x)) * robot.timestep
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))[1:]  # upward zero crossings after the push
    return 1.0 / np.mean(np.diff(t[up])), x


@pytest.mark.parametrize("armature", [0.0, 0.05])
def test_elastic_cable_axial_mode_frequency(armature):
    """Elastic cables (EA 1000 N, k = EA/L0) on an intvelocity winch, lightly damped, pushed
    once: the effector rings along x at √(k_x/m_x)/2π with k_x = Σ k cos²θ = 2k and, with
    winch armature a, m_x = m + 2a (each winch's inertia seen along its cable)."""
    robot = Physics.make(winch="intvelocity", cable_stiffness=1000.0, kv=0.05, pretension=5.0, timestep=0.0002,
                        winch_armature=armature)
    f, x = _ring(robot)
    k = 1000.0 / np.hypot(0.35, 0.35)
    want = np.sqrt(2 * k / (0.1 + 2 * armature)) / (2 * np.pi)
    assert f == pytest.approx(want, rel=0.05)
    assert np.max(np.abs(x)) > 1e-5  # the push did move it


def test_winch_friction_resists_a_push():
    base = Physics.make(pretension=0.5)
    peaks = []
    for friction in (0.0, 3.0):
        plant = PhysicsPlant(Physics.make(pretension=0.5, winch_friction=friction), 0.1, 10)
        plant.set_disturbances([(0.1, 0.3, 2.0, 0.0)])
        plant.reset(np.zeros(2))
        for _ in range(10):
            plant.hold(np.zeros(4))
        peaks.append(np.max(np.abs(plant.dense()["position"][:, 0])))
    assert base.winch_friction == 0.0
    assert peaks[1] < 0.75 * peaks[0] and peaks[0] > 1e-4


def test_a_push_moves_the_physics_plant_and_is_measured():
    cfg = cddr_mj.config("disturbance", duration=15.0, controllers=("smc",))
    r = cddr_mj.run(cfg)
    phys = r.metrics["physics"]["smc"]["pushes"]
    assert [p["t0"] for p in phys] == [5.0, 10.0]
    assert all(p["peak_deviation"] > 1e-3 for p in phys)
    rec = r.records["physics"]["smc"]
    j = int(round(5.3 / 0.001))
    assert rec.position_dense[j, 1] - rec.position_dense[int(5.0 / 0.001), 1] > 5e-4  # pushed along +y
    assert "pushes" not in r.metrics["kinematic"]["smc"]  # the kinematic model cannot be pushed


def test_sensor_noise_is_seeded_and_zero_noise_changes_nothing():
    base = cddr_mj.simulate(cddr_mj.config("step", duration=3.0), "smc", "kinematic").record
    a, b, c = (cddr_mj.simulate(cddr_mj.config("step", duration=3.0, sensor_noise=1e-3, seed=s), "smc", "kinematic").record
               for s in (1, 1, 2))
    np.testing.assert_array_equal(a.position, b.position)
    assert not np.array_equal(a.position, c.position)
    assert np.std(a.measured[10:] - a.position[10:]) == pytest.approx(1e-3, rel=0.3)
    zero = cddr_mj.simulate(cddr_mj.config("step", duration=3.0, sensor_noise=0.0, seed=5), "smc", "kinematic").record
    np.testing.assert_array_equal(zero.position_dense, base.position_dense)
    d = cddr_mj.simulate(cddr_mj.config("step", duration=3.0, delay=2), "smc", "kinematic").record
    np.testing.assert_array_equal(d.measured[2:], d.position[:-2])
    assert base.measured is None and zero.measured is None  # nothing sensed: nothing recorded as measured
    one = cddr_mj.simulate(cddr_mj.config("step", duration=3.0, delay=1), "smc", "kinematic").record
    np.testing.assert_array_equal(one.measured[1:], one.position[:-1])  # one sample of delay counts too
    np.testing.assert_array_equal(one.measured[0], one.position[0])
    assert not np.array_equal(one.position, base.position)
    small = cddr_mj.simulate(cddr_mj.config("step", duration=3.0, sensor_noise=1e-4), "smc", "kinematic").record
    assert small.measured is not None and 0 < np.std(small.measured[10:] - small.position[10:]) < 3e-4


def test_workspace_command(tmp_path, capsys):
    assert main_ws(["--help"]) == 0
    assert main_ws(["--plane", "vertical", "--mass", "2", "--grid", "41", "--out", str(tmp_path)]) == 0
    (d,) = tmp_path.iterdir()
    assert (d / "workspace.png").stat().st_size > 0
    with np.load(d / "workspace.npz") as npz:
        assert npz["feasible"].any() and not npz["feasible"].all()
    assert "feasible" in capsys.readouterr().out


def main_ws(argv):
    from cddr_mj.cli.workspace import main as ws

    return ws(argv)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["step", "square"])
def test_default_runs_keep_their_cables_taut(kind):
    """The issue's target: slack <= 0.1 % of each default run and none after t = 1 s."""
    r = cddr_mj.run(cddr_mj.config(kind, plants=("physics",)), workers=2)
    for c, m in r.metrics["physics"].items():
        assert m["slack_fraction"] <= 1e-3, (c, m["slack_fraction"])
        assert m["slack_after_1s_fraction"] == 0.0 and m["below_t_min_after_1s_fraction"] == 0.0, c
        assert m["infeasible_samples"] == 0
    json.dumps(r.metrics_json(), allow_nan=False)


def _exact_min_norm(W, w, lo, hi):
    """The minimum-norm tensions by enumerating active sets (3^4: each cable free, at t_min or
    at t_max): on each face the free cables take the least-norm solution of what is left; the
    best feasible one is the optimum of this convex problem. None where no face is feasible."""
    import itertools

    best = None
    for state in itertools.product((0, 1, 2), repeat=4):
        t = np.array([lo if s == 1 else hi if s == 2 else 0.0 for s in state])
        free = [i for i, s in enumerate(state) if s == 0]
        rest = w - W @ t
        if free:
            t[free] = np.linalg.lstsq(W[:, free], rest, rcond=None)[0]
        if np.abs(W @ t - w).max() > 1e-9 or t.min() < lo - 1e-12 or t.max() > hi + 1e-12:
            continue
        if best is None or t @ t < best @ best - 1e-15:
            best = t
    return best


def test_min_norm_equals_the_exact_active_set_optimum():
    """Poses with cables on t_min, poses with a cable on t_max, infeasible poses (NaN)."""
    from cddr_mj.model.tension import min_norm

    rng = np.random.default_rng(4)
    P = np.concatenate([[(0.2, -0.3), (-0.3, -0.4), (0.0, 0.4)], rng.uniform((-0.3, -0.4), (0.3, 0.0), (10, 2))])
    w, lo, hi = np.array([0.0, 4.0 * 9.81]), 2.0, 30.0
    W = structure_matrix(SQ, P)
    got = min_norm(W, w, lo, hi)
    on_lo = on_hi = infeasible = 0
    for i in range(len(P)):
        want = _exact_min_norm(W[i], w, lo, hi)
        if want is None:
            assert np.isnan(got[i]).all()
            assert not bool(distribute(W[i], w, lo, hi, "qp").feasible)
            infeasible += 1
            continue
        np.testing.assert_allclose(got[i], want, rtol=0, atol=2e-11)  # SLSQP at ftol 1e-12: 7e-12 N here (5e-11 at 1e-6)
        assert got[i].min() >= lo and got[i].max() <= hi  # exactly within the bounds
        on_lo += np.isclose(want, lo).any()
        on_hi += np.isclose(want, hi).any()
    assert (on_lo, on_hi, infeasible) == (6, 3, 7)


def test_improved_closed_form_fixes_the_worst_cable_and_redistributes():
    """3 kg vertical, t in [1, 25] N. Where the closed form holds it is the answer; where it
    breaks a bound the worst cable is fixed at that bound and the others take Pott's closed form
    of what is left (np.linalg.pinv here), once or twice; where cables run out, NaN."""
    from cddr_mj.model.tension import closed_form, improved

    w, lo, hi = np.array([0.0, 3.0 * 9.81]), 1.0, 25.0

    def redistributed(W, fixed):
        t = np.full(4, np.nan)
        for i, v in fixed.items():
            t[i] = v
        free = [i for i in range(4) if i not in fixed]
        tm = np.full(len(free), (lo + hi) / 2)
        rest = w - W[:, list(fixed)] @ np.array(list(fixed.values())) if fixed else w
        t[free] = tm + np.linalg.pinv(W[:, free]) @ (rest - W[:, free] @ tm)
        return t

    W0 = structure_matrix(SQ, [0.05, -0.25])
    # feasible already: the closed form's answer, up to rounding (the improved form computes it pose by
    # pose, the closed form batched; numpy 2.4.6 differs from 2.3 there in the last bit, 3.6e-15 N)
    np.testing.assert_allclose(improved(W0, w, lo, hi), closed_form(W0, w, lo, hi), rtol=1e-14, atol=0)
    np.testing.assert_allclose(improved(W0, w, lo, hi), redistributed(W0, {}), rtol=0, atol=1e-12)
    for p, fixed in (((-0.35, -0.4), {3: hi}),  # cable 4 would need 25.7 N
                     ((-0.25, -0.2), {3: hi, 1: lo})):  # then cable 2 drops below t_min
        W = structure_matrix(SQ, p)
        t = improved(W, w, lo, hi)
        np.testing.assert_allclose(t, redistributed(W, fixed), rtol=0, atol=1e-12)
        np.testing.assert_allclose(W @ t, w, rtol=0, atol=1e-12)
        assert t.min() >= lo and t.max() <= hi and bool(distribute(W, w, lo, hi, "improved").feasible)
    W = structure_matrix(SQ, [-0.45, -0.4])  # three cables fixed, one left for two equations
    t = improved(W, w, lo, hi)
    np.testing.assert_array_equal(np.isnan(t), [False, False, True, False])
    np.testing.assert_array_equal(t[[0, 1, 3]], [lo, lo, hi])
    d = distribute(W, w, lo, hi, "improved")  # reported by the closed form's worst cable: cable 2, 4.57 N short
    cf = closed_form(W, w, lo, hi)
    assert not bool(d.feasible) and int(d.cable) == 1 and d.bound == "t_min"
    assert float(d.violation) == pytest.approx(lo - cf[1]) and float(d.violation) > 4.5
    np.testing.assert_allclose(d.t, cf, rtol=1e-14, atol=0)  # the closed form's tensions, up to rounding
    # any batch shape, one pose at a time
    P = np.random.default_rng(5).uniform(-0.4, 0.4, (3, 5, 2))
    Wb = structure_matrix(SQ, P)
    tb = improved(Wb, w, lo, hi)
    assert tb.shape == (3, 5, 4) and improved(W0, w, lo, hi).shape == (4,)
    cb = closed_form(Wb, w, lo, hi)
    assert cb.shape == (3, 5, 4)
    np.testing.assert_array_equal(cb[2, 3], closed_form(Wb[2, 3], w, lo, hi))
    for idx in np.ndindex(3, 5):
        np.testing.assert_array_equal(tb[idx], improved(Wb[idx], w, lo, hi))


FRAME = ((-0.45, -0.3), (0.45, -0.3), (0.45, 0.3), (-0.45, 0.3))


@pytest.mark.parametrize("pretension", [0.5, 0.0])  # taut, and round 1's pure velocity servos
def test_physics_record_and_observation_in_another_frame(pretension):
    """A 0.9 x 0.6 m frame: lengths and rates on the dense grid from the configured anchors
    (rates = u · v, u from anchor to effector, written here), tensions as observed at each
    sample, the band and the infeasible count, one row per physics step."""
    robot = Physics.make(anchors=FRAME, pretension=pretension)
    velocities = [np.array(v) for v in ((0.2, -0.1), (-0.3, 0.2), (0.05, 0.1))]
    plant = PhysicsPlant(robot, 0.1, len(velocities))
    p0 = np.array([0.05, -0.1])
    np.testing.assert_array_equal(plant.reset(p0), p0)
    a = np.array(FRAME)
    seen = [plant.observe()]
    q = p0
    for v in velocities:  # consistent cable rates J(P_k) v: the effector follows v
        u = (q - a) / np.linalg.norm(q - a, axis=1)[:, None]
        q = plant.hold(u @ v)
        seen.append(plant.observe())
    d = plant.dense()
    p = d["position"]
    assert p.shape == (301, 2) and d["tension"].shape == (301, 4)
    u = (p[:, None, :] - a) / np.linalg.norm(p[:, None, :] - a, axis=2, keepdims=True)
    np.testing.assert_allclose(d["lengths"], np.linalg.norm(p[:, None, :] - a, axis=2), rtol=0, atol=1e-15)
    # the rates are u · v with the effector's velocity: the positions' slope, away from the
    # rate steps at the samples
    rates_by_hand = np.einsum("mij,mj->mi", u, np.gradient(p, 0.001, axis=0))
    smooth = np.abs(((np.arange(301) + 50) % 100) - 50) > 5
    np.testing.assert_allclose(d["rates"][smooth], rates_by_hand[smooth], rtol=0, atol=5e-3)
    for k, obs in enumerate(seen):
        np.testing.assert_allclose(obs["lengths"], d["lengths"][100 * k], rtol=0, atol=1e-15)
        np.testing.assert_array_equal(obs["tensions"], d["tension"][100 * k])
    assert d["t_min"] == pretension and d["t_max"] == 50.0 and d["infeasible_samples"] == 0
    if pretension:
        np.testing.assert_allclose(d["tension"][0], plant.tension_setpoint(p0), rtol=0, atol=1e-12)
        assert d["tension"][0].min() >= 0.5
    else:
        np.testing.assert_array_equal(d["tension"][0], 0.0)
        assert d["tension_setpoint"].shape == (3, 4) and not d["tension_setpoint"].any()


def test_physics_setpoints_follow_the_configured_method_and_clip_infeasible_poses():
    """3 kg held vertically within [1, 25] N on the 1 x 1 m frame: at (-0.35, -0.4) the closed
    form would ask 25.7 N of cable 4, the improved form fixes it at 25 N; at (-0.45, -0.4) no
    method can, and the setpoint is the closed form clipped to the band, counted."""
    from cddr_mj.model.tension import closed_form, improved

    sq = tuple(map(tuple, SQ))
    w = np.array([0.0, 3.0 * 9.81])
    for method, fn in (("closed_form", closed_form), ("improved", improved)):
        robot = Physics.make(anchors=sq, plane="vertical", mass=3.0, pretension=1.0, t_max=25.0, tension_method=method)
        plant = PhysicsPlant(robot, 0.1, 1)
        W = structure_matrix(SQ, [-0.35, -0.4])
        want = fn(W, w, 1.0, 25.0)
        got = plant.tension_setpoint(np.array([-0.35, -0.4]))
        np.testing.assert_allclose(got, np.clip(want, 1.0, 25.0), rtol=0, atol=1e-9)
        assert plant.infeasible == (method == "closed_form")
        bad = plant.tension_setpoint(np.array([-0.45, -0.4]))
        np.testing.assert_allclose(bad, np.clip(closed_form(structure_matrix(SQ, [-0.45, -0.4]), w, 1.0, 25.0), 1.0, 25.0),
                                   rtol=0, atol=1e-9)
        assert bad.min() == 1.0 and bad.max() == 25.0 and plant.infeasible == 1 + (method == "closed_form")


@pytest.mark.parametrize("pretension", [0.5, 0.0])
def test_an_intvelocity_winch_at_rest_holds_its_start(pretension):
    """The winches start having paid out each cable's length less its pretension stretch
    (t_des / kp): at rest the effector stays put, each cable at its setpoint (none if slack)."""
    robot = Physics.make(winch="intvelocity", pretension=pretension)
    plant = PhysicsPlant(robot, 0.1, 3)
    p0 = np.array([0.05, -0.1])
    plant.reset(p0)
    t0 = plant.tension_setpoint(p0) if pretension else np.zeros(4)
    np.testing.assert_allclose(plant.data.act, np.linalg.norm(p0 - PAPER, axis=1) - t0 / 2000.0, rtol=0, atol=1e-12)
    for _ in range(3):
        plant.hold(np.zeros(4))
    d = plant.dense()
    assert np.abs(d["position"] - p0).max() < 1e-6
    np.testing.assert_allclose(d["tension"][-1], t0, rtol=0, atol=1e-6)


def test_assess_names_the_worst_cable_by_hand():
    """Band [1, 10] N: feasible; above t_max worse than below t_min; below worse; a tie (t_min)."""
    from cddr_mj.model.tension import _assess

    t = np.array([[2.0, 5.0, 9.0, 3.0], [0.5, 5.0, 11.0, 3.0], [0.2, 5.0, 10.5, 3.0], [0.5, 5.0, 10.5, 3.0]])
    d = _assess(t, np.full((4, 4), 1.0), np.full((4, 4), 10.0))
    np.testing.assert_array_equal(d.feasible, [True, False, False, False])
    np.testing.assert_array_equal(d.cable, [-1, 2, 0, 0])
    np.testing.assert_array_equal(d.bound, ["", "t_max", "t_min", "t_min"])
    np.testing.assert_allclose(d.violation, [0.0, 1.0, 0.8, 0.5], rtol=0, atol=1e-15)
    np.testing.assert_allclose(d.margin, [1.0, -1.0, -0.8, -0.5], rtol=0, atol=1e-15)
    assert d.describe((1,)) == "cable_3 would need 11 N, beyond t_max by 1 N"
    assert d.describe((0,)) == "feasible, margin 1 N"
    edge = _assess(np.array([-1e-9, 1.0, 1.0, 1.0]), np.zeros(4), np.full(4, 2.0))  # 1e-9 N under: still held
    assert bool(edge.feasible) and int(edge.cable) == -1 and edge.violation == 1e-9


def test_a_mujoco_warning_ends_the_hold_with_one_line_and_writes_nothing(tmp_path, monkeypatch, capfd):
    """A 1 µg effector makes MuJoCo's accelerations blow up (mjWARN_BADQACC) in the first
    hold: a PlantError naming the warning and the time; MuJoCo itself prints nothing and
    writes no MUJOCO_LOG.TXT into the working directory."""
    from cddr_mj.sim.plants import PlantError

    monkeypatch.chdir(tmp_path)
    # stepped at 1 ms as round 2 did: the servo rule would refine a 1 µg effector's step 1e8-fold
    monkeypatch.setattr(Physics, "physics_substeps", property(lambda self: 1))
    plant = PhysicsPlant(RobotConfig(mass=1e-9), 0.1, 3)
    plant.reset(np.array([0.05, -0.1]))
    with pytest.raises(PlantError) as err:
        plant.hold(np.array([1.0, -1.0, 1.0, -1.0]) * 1e3)
    assert str(err.value) == "MuJoCo warning by t=0.100 s: mjWARN_BADQACC (1x)"
    out, errout = capfd.readouterr()
    assert out == "" and errout == "" and list(tmp_path.iterdir()) == []


def test_a_batch_mixing_solved_and_unsolved_poses_reports_each_as_alone():
    """The improved form on three poses at once (solved by the closed form, solved after
    fixing a cable, unsolvable): every field of each pose equals that pose's own call, and
    the unsolvable one reports the closed form's tensions and worst cable."""
    from cddr_mj.model.tension import closed_form

    w, lo, hi = np.array([0.0, 3.0 * 9.81]), 1.0, 25.0
    P = np.array([(0.05, -0.25), (-0.35, -0.4), (-0.45, -0.4)])
    W = structure_matrix(SQ, P)
    d = distribute(W, w, lo, hi, "improved")
    np.testing.assert_array_equal(d.feasible, [True, True, False])
    for i in range(3):
        one = distribute(W[i], w, lo, hi, "improved")
        np.testing.assert_array_equal(d.t[i], one.t)
        for f in ("feasible", "cable", "bound", "violation", "margin"):
            assert getattr(d, f)[i] == getattr(one, f), (i, f)
    cf = closed_form(W[2], w, lo, hi)
    np.testing.assert_array_equal(d.t[2], cf)
    assert (int(d.cable[2]), str(d.bound[2])) == (1, "t_min") and d.violation[2] == pytest.approx(lo - cf[1])
    assert d.margin[2] == pytest.approx(min(np.min(cf - lo), np.min(hi - cf)))
    assert (int(d.cable[0]), str(d.bound[0]), float(d.violation[0])) == (-1, "", 0.0) and d.margin[1] == pytest.approx(0.0, abs=1e-9)


def test_polygon_method_at_the_centre_is_the_middle_of_the_band():
    """At the frame's centre with no load, opposite cables balance: the feasible set is the
    square t1 = t3, t2 = t4 in [t_min, t_max], whose centroid is t_m in every cable."""
    from cddr_mj.model.tension import polygon

    W = structure_matrix(PAPER, np.zeros(2))
    np.testing.assert_allclose(polygon(W, np.zeros(2), 0.5, 50.0), [25.25] * 4, atol=1e-12)


def test_polygon_method_is_feasible_exactly_where_a_linear_program_is():
    """Gouttefarde's polygon (n = m + 2) on poses of the paper's robot and of IPAnema 1, with
    and without load: feasible exactly where scipy's linprog finds W t = w within the bounds,
    and then W t = w and the bounds hold; n != m + 2 is refused by name."""
    from scipy.optimize import linprog

    from cddr_mj.core.errors import ConfigError
    from cddr_mj.model.robot import load_robot
    from cddr_mj.model.tension import polygon

    rng = np.random.default_rng(4)
    for name, load in (("cddr4", (0.0, 3.0)), ("ipanema1", (1.0, 4.0))):
        g = load_robot(name)
        for k in range(12):
            p = np.asarray(g.home) + rng.uniform(-0.3, 0.3, g.m) * (1 if name == "cddr4" else 0.5)
            W = g.structure_matrix(p)
            w = g.gravity_wrench() * load[k % 2] if name == "ipanema1" else np.array([0.0, load[k % 2] * 9.81])
            lp = linprog(np.zeros(g.n), A_eq=W, b_eq=w, bounds=[(g.t_min, g.t_max)] * g.n, method="highs")
            d = distribute(W, w, g.t_min, g.t_max, "polygon")
            assert bool(d.feasible) == (lp.status == 0), (name, p, lp.status)
            if d.feasible:
                np.testing.assert_allclose(W @ d.t, w, atol=1e-9)
    with pytest.raises(ConfigError, match="polygon method is for n = m \\+ 2"):
        polygon(load_robot("kntu").structure_matrix([0, 0, 0]), np.zeros(3), 1.0, 60.0)


def test_the_scalar_closed_form_equals_the_array_one():
    """closed_form_planar_point (the physics plant's per-sample setpoint) against
    closed_form + distribute's feasibility, at random poses, loads and bands, feasible and not."""
    from cddr_mj.model.tension import closed_form_planar_point

    rng = np.random.default_rng(4)
    anchors = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
    seen = set()
    for _ in range(400):
        p = rng.uniform(-0.45, 0.45, 2)
        w = rng.normal(0.0, 3.0, 2)
        lo = float(rng.uniform(0.0, 2.0))
        hi = lo + float(rng.uniform(0.5, 20.0))
        t, ok = closed_form_planar_point([tuple(a) for a in anchors], p[0], p[1], w[0], w[1], lo, hi)
        W = tension.structure_matrix(anchors, p)
        np.testing.assert_allclose(t, tension.closed_form(W, w, lo, hi), rtol=1e-12, atol=1e-12)
        assert ok == bool(tension.distribute(W, w, lo, hi).feasible)
        seen.add(ok)
    assert seen == {True, False}


def test_the_one_pose_closed_form_equals_the_array_one_for_every_library_robot():
    """closed_form_one (the physics plant's setpoint off the paper's kind of robot) against
    closed_form + distribute's feasibility, at 60 poses around each library robot's home."""
    from cddr_mj.model.robot import library, load_robot
    from cddr_mj.model.tension import closed_form_one

    rng = np.random.default_rng(5)
    for name in library():
        rob = load_robot(name)
        seen = set()
        for _ in range(60):
            p = np.asarray(rob.home, dtype=float) + rng.normal(0.0, 0.04, rob.m)
            W = rob.structure_matrix(p)
            w = rob.gravity_wrench() + rng.normal(0.0, 0.2 * rob.mass, rob.m)
            lo, hi = rob.t_min * float(rng.uniform(0.5, 1.5)), rob.t_max * float(rng.uniform(0.3, 1.2))
            t, ok = closed_form_one(W, w, lo, hi)
            np.testing.assert_allclose(t, tension.closed_form(W, w, lo, hi), rtol=1e-11, atol=1e-10)
            assert ok == bool(tension.distribute(W, w, lo, hi).feasible)
            seen.add(ok)
        assert True in seen, name


def _feasible_set_centroid(W, w, lo, hi):
    """The centroid of {t : W t = w, lo <= t <= hi} for n = m + 2, computed here another way:
    scipy's null-space basis, every pair of bound lines intersected, the vertices that satisfy
    all bounds ordered by angle, the shoelace centroid (an affine map keeps centroids)."""
    from scipy.linalg import null_space

    N = null_space(W)
    tp = np.linalg.lstsq(W, w, rcond=None)[0]
    A, b = np.vstack([N, -N]), np.concatenate([hi - tp, tp - lo])
    pts = []
    for i in range(len(A)):
        for j in range(i + 1, len(A)):
            M = A[[i, j]]
            if abs(np.linalg.det(M)) > 1e-12:
                lam = np.linalg.solve(M, b[[i, j]])
                if np.all(A @ lam <= b + 1e-9):
                    pts.append(lam)
    if not pts:
        return None
    P = np.unique(np.round(np.array(pts), 10), axis=0)
    c = P.mean(axis=0)
    P = P[np.argsort(np.arctan2(P[:, 1] - c[1], P[:, 0] - c[0]))]
    x, y = P[:, 0], P[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cr = x * yn - xn * y
    area = cr.sum() / 2
    if len(P) < 3 or abs(area) < 1e-14:
        return tp + N @ c
    return tp + N @ (np.array([((x + xn) * cr).sum(), ((y + yn) * cr).sum()]) / (6 * area))


@pytest.mark.parametrize("m", [2, 3])
def test_the_polygon_method_gives_the_centroid_of_the_feasible_set(m):
    """Gouttefarde's polygon method against the centroid of the feasible set computed
    independently, on random structure matrices (n = m + 2), wide and narrow bands (a
    polygon of area below 1 N² too), offsets of the wrench that move the feasible set far
    from the particular solution in every direction, and infeasible cases (NaN both)."""
    from cddr_mj.model.tension import polygon

    rng = np.random.default_rng(11)
    n = m + 2
    seen = {"feasible": 0, "small": 0, "empty": 0}
    for _ in range(150):
        W = rng.normal(size=(m, n))
        t0 = rng.uniform(1.0, 20.0, n)
        lo, hi = (np.full(n, 0.5), np.full(n, 30.0)) if rng.random() < 0.5 else (t0 - 0.4, t0 + 0.4)
        if rng.random() < 0.2:  # tensions well under a newton: the search box's size must not depend on it
            t0, lo, hi = t0 / 100, t0 / 100 - 0.004, t0 / 100 + 0.004
        w = W @ (t0 + (rng.normal(size=n) * 3.0 if rng.random() < 0.2 else 0.0))
        want = _feasible_set_centroid(W, w, lo, hi)
        got = polygon(W, w, lo, hi)
        if want is None:
            assert np.isnan(got).all()
            seen["empty"] += 1
            continue
        np.testing.assert_allclose(got, want, rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(W @ got, w, atol=1e-8)
        seen["feasible"] += 1
        seen["small"] += bool(hi[0] - lo[0] < 1.0)
    assert seen["feasible"] > 50 and seen["small"] > 20 and seen["empty"] > 5, seen
