"""Model-based control on torque winches: computed torque follows a quintic step of every
library robot to a fraction of a millimetre; a 20 % mass error leaves the steady error the
closed loop predicts; the refusals; PI through the drive's velocity loop; the profiles and
the circle by their derivatives; the LQR gains' continuous limit; batches equal to runs alone."""

import itertools

import numpy as np
import pytest

import cddr_mj
from cddr_mj.control.model_based import LQR, LQRParams
from cddr_mj.model.robot import rotvec_omega
from cddr_mj.control.references import reference_acceleration, run_reference
from cddr_mj.core.errors import ConfigError
from cddr_mj.model.robot import library, rotvec_rate
from cddr_mj.sim.simulation import simulate, simulate_many

TORQUE = dict(plants=("physics",), winch="torque", video=False, figures=False)
NO_DRIVE = dict(winch_armature=0.0, winch_damping=0.0, winch_friction=0.0)


@pytest.mark.parametrize("robot", library())
def test_ctc_follows_a_quintic_step_of_every_robot_with_taut_cables(robot):
    """An exact model and no winch inertia: within 0.05 mm RMS and 0.1 mrad RMS per
    coordinate over a 2 s quintic step and 0.5 s of holding, every cable above t_min."""
    cfg = cddr_mj.config("step", robot=robot, profile="quintic", duration=2.5, controllers=("ctc",), **TORQUE,
                         **NO_DRIVE)
    r = simulate(cfg, "ctc", "physics")
    assert r.ts == 0.001 and len(r.t) == 2500  # its own sample period
    err = cfg.robot.geometry.pose_error(r.reference_dense, r.position_dense)
    rms = np.sqrt(np.mean(err ** 2, axis=0))
    geo = cfg.robot.geometry
    assert np.all(rms[: geo.npos] < 0.05e-3), rms
    assert np.all(rms[geo.npos:] < 0.1e-3), rms
    moved = np.abs(r.reference_dense[-1] - r.reference_dense[0])
    assert moved[:2].max() > 0.01  # the step moved
    assert r.tension_dense[1:].min() >= cfg.physics.pretension - 1e-6 and r.infeasible_samples == 0


def test_a_20_percent_mass_error_leaves_the_predicted_steady_error():
    """The model's mass 1.2 m: at rest 1.2 m kp e = 0.2 m g, so e = 0.2 g / (1.2 kp) along
    gravity (suspended4: −z, 4.09 mm with kp 400), the other coordinates ~0."""
    cfg = cddr_mj.config("step", robot="suspended4", profile="quintic", duration=4.0, controllers=("ctc",), **TORQUE,
                         **NO_DRIVE, params={"ctc": {"mass_scale": 1.2}})
    r = simulate(cfg, "ctc", "physics")
    e = r.reference_dense[-1] - r.position_dense[-1]
    want = 0.2 * -9.81 / (1.2 * 400.0)
    assert e[2] == pytest.approx(want, rel=0.01) and abs(e[0]) < 1e-5 and abs(e[1]) < 1e-5


@pytest.mark.parametrize("kw, words", [
    (dict(plants=("kinematic",)), "the kinematic plant takes cable rates: choose --plant physics --winch torque"),
    (dict(plants=("physics",)), "--winch velocity winches take cable rates: add --winch torque"),
    (dict(plants=("physics",), winch="intvelocity"), "--winch intvelocity winches take cable rates"),
])
def test_a_tension_controller_on_rate_winches_is_refused_in_one_line(kw, words, tmp_path, capsys):
    with pytest.raises(ConfigError, match=words.replace("(", r"\(").replace(")", r"\)")):
        cddr_mj.config("step", controllers=("pi", "ctc"), **kw)
    from cddr_mj.cli.run import main

    argv = ["step", "--controllers", "pi,ctc", "--plant", kw["plants"][0], "--no-video", "--out", str(tmp_path)]
    if "winch" in kw:
        argv += ["--winch", kw["winch"]]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1


def test_pi_runs_through_the_drive_s_velocity_loop_with_its_inertia_acting():
    """The paper's PI on torque winches: the drive's velocity loop (gain kv) with the drive's
    inertia and friction; without a drive it is the velocity servo, bit for bit."""
    base = dict(robot="kntu", duration=3.0, profile="quintic", controllers=("pi",), plants=("physics",), video=False,
                figures=False)
    servo = simulate(cddr_mj.config("step", **base), "pi", "physics")
    bare = simulate(cddr_mj.config("step", winch="torque", **NO_DRIVE, **base), "pi", "physics")
    np.testing.assert_array_equal(bare.position_dense, servo.position_dense)
    cfg = cddr_mj.config("step", winch="torque", **base)
    assert cfg.physics.winch_armature == pytest.approx(1.25) and cfg.physics.winch_friction == pytest.approx(0.5)
    driven = simulate(cfg, "pi", "physics")
    dev = np.abs(driven.position_dense - servo.position_dense).max()
    assert 1e-5 < dev < 1e-3  # the drive's inertia and friction show (50 µm here), and the loop still follows


def test_model_based_batches_equal_runs_alone():
    """A mass sweep of ctc in one loop (one controller object per mass), each run bitwise
    equal to itself alone."""
    cfgs = [cddr_mj.config("step", robot="kntu", profile="quintic", duration=0.3, controllers=("ctc",), mass=m,
                           **TORQUE) for m in (4.0, 5.0, 6.0)]
    together = simulate_many(cfgs, "ctc", "physics")
    for c, r in zip(cfgs, together):
        alone = simulate(c, "ctc", "physics")
        np.testing.assert_array_equal(r.position_dense, alone.position_dense)
        np.testing.assert_array_equal(r.tension_dense, alone.tension_dense)
        np.testing.assert_array_equal(r.command, alone.command)  # the wrench W t, the batch's W in one call


def test_pdg_and_lqr_hold_a_step_on_a_light_and_a_heavy_robot():
    """Gains scaled by the mass matrix: the same defaults settle on a 0.1 kg point mass and on
    IPAnema's 25 kg body."""
    for robot in ("cddr4", "ipanema1"):
        for c in ("pdg", "lqr"):
            cfg = cddr_mj.config("step", robot=robot, profile="quintic", duration=2.5, controllers=(c,), **TORQUE,
                                 **NO_DRIVE)
            r = simulate(cfg, c, "physics")
            e = np.abs(cfg.robot.geometry.pose_error(r.reference_dense[-1], r.position_dense[-1]))
            assert e.max() < 2e-4, (robot, c, e)


def test_lqr_gains_tend_to_the_continuous_double_integrator_s():
    """K → (sqrt(q/r), sqrt(q_v/r + 2 sqrt(q/r))) as Ts → 0: (400, 40) with the defaults."""
    k = LQR(LQRParams()).gains(1e-5)
    assert k[0] == pytest.approx(400.0, rel=1e-3) and k[1] == pytest.approx(40.0, rel=1e-3)


def test_rotvec_omega_inverts_rotvec_rate():
    rng = np.random.default_rng(0)
    for _ in range(5):
        r, w = rng.normal(0, 0.8, 3), rng.normal(0, 1, 3)
        np.testing.assert_allclose(rotvec_omega(r, rotvec_rate(r, w)), w, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rotvec_omega(np.zeros(3), [1.0, 2.0, 3.0]), [1.0, 2.0, 3.0], atol=1e-15)


# --- profiles --------------------------------------------------------------------------------------
def _derivatives(ref, t):
    p, v = (np.asarray(x) for x in ref(t))
    return p, v, reference_acceleration(ref, t)


@pytest.mark.parametrize("kind, kw", [
    ("square", dict(profile="quintic", duration=12.0)),
    ("step", dict(profile="quintic", move_time=1.5, duration=3.0)),
    ("waypoints", dict(profile="scurve", points=((0.1, 0.0), (0.1, 0.1), (-0.05, 0.05)), duration=8.0)),
    ("circle", dict(duration=12.0, radius=0.1, period=4.0, ramp=2.0)),
])
def test_a_profiled_reference_s_velocity_and_acceleration_are_its_derivatives(kind, kw):
    cfg = cddr_mj.config(kind, **kw)
    ref = run_reference(cfg)
    t = np.linspace(0.0, cfg.scenario.duration, 24001)
    p, v, a = _derivatives(ref, t)
    dt = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(p, dt, axis=0)[1:-1], v[1:-1], rtol=0, atol=2e-4)
    smooth = np.ones(len(t), dtype=bool)  # the s-curve's acceleration has corners where the jerk switches
    np.testing.assert_allclose(np.gradient(v, dt, axis=0)[1:-1][smooth[1:-1]], a[1:-1][smooth[1:-1]], rtol=0,
                               atol=3e-2 if kw.get("profile") == "scurve" else 2e-3)
    np.testing.assert_allclose(p[0], cfg.scenario.start[:2], atol=1e-12)  # it starts where the robot starts
    np.testing.assert_allclose(v[0], 0.0, atol=1e-12)  # at rest
    if kw.get("profile") == "scurve":
        sc = cfg.scenario
        speed = np.linalg.norm(v, axis=1)
        assert speed.max() <= sc.v_max * (1 + 1e-9) and np.linalg.norm(a, axis=1).max() <= sc.a_max * (1 + 1e-9)


def test_the_linear_profile_is_today_s_reference_bit_for_bit():
    from cddr_mj.control.references import Profiled, Square, Step

    t = np.linspace(0, 20, 2001)
    for kind, cls in (("step", Step), ("square", Square)):
        cfg = cddr_mj.config(kind, duration=20.0, profile="linear")
        ref = run_reference(cfg)
        assert not isinstance(ref.ref, Profiled) and type(ref.ref) is cls
        own = cls(cfg.scenario.params, 20.0)  # the reference class itself, as earlier versions ran it
        for got, want in zip(ref(t), own(t)):
            np.testing.assert_array_equal(got, want)


def test_a_quintic_segment_by_hand():
    """10τ³ − 15τ⁴ + 6τ⁵ from (0, 0) to (0.2, −0.2) over 2 s: at 1 s half way at 1.875 × the
    mean speed; at 0.5 s s = 0.103515625 and s̈ = 60·0.25·0.75·0.5/4 per m of the move."""
    cfg = cddr_mj.config("step", profile="quintic", duration=3.0)
    ref = run_reference(cfg)
    p, v, a = _derivatives(ref, np.array([0.5, 1.0, 2.5]))
    np.testing.assert_allclose(p[1], (0.1, -0.1), atol=1e-15)
    np.testing.assert_allclose(v[1], (1.875 * 0.1, -1.875 * 0.1), atol=1e-15)
    np.testing.assert_allclose(p[0], (0.2 * 0.103515625, -0.2 * 0.103515625), atol=1e-15)
    np.testing.assert_allclose(a[0], (0.2 * 60 * 0.25 * 0.75 * 0.5 / 4, -0.2 * 60 * 0.25 * 0.75 * 0.5 / 4), atol=1e-14)
    np.testing.assert_allclose(p[2], (0.2, -0.2), atol=1e-15)
    np.testing.assert_allclose(v[2], 0.0, atol=1e-15)


def test_profile_flags_are_refused_where_they_mean_nothing():
    with pytest.raises(ConfigError, match="--move-time is the quintic profile's"):
        cddr_mj.config("step", move_time=1.0)
    with pytest.raises(ConfigError, match="--profile quintic: the circle reference is not a path of segments"):
        run_reference(cddr_mj.config("circle", profile="quintic", duration=5.0))


def test_the_environment_on_torque_winches_takes_tensions():
    gym = pytest.importorskip("gymnasium")
    import cddr_mj.envs  # noqa: F401
    from gymnasium.utils.env_checker import check_env

    from cddr_mj.model.tension import distribute

    env = gym.make("cddr_mj/CableRobot-v0", robot="kntu", winch="torque", duration=1.0)
    assert env.action_space.low.tolist() == [0.0] * 4 and env.action_space.high.tolist() == [60.0] * 4
    import warnings

    with warnings.catch_warnings():  # its advice to normalise a Box action: tensions stay in newtons here
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space", category=UserWarning)
        check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=0)
    geo = env.unwrapped.cfg.robot.geometry
    home = np.asarray(geo.home, dtype=float)
    t = distribute(geo.structure_matrix(home), geo.gravity_wrench(), 1.0, 59.0).t  # W t = 0: at rest
    for _ in range(5):
        obs, *_ = env.step(t)
    np.testing.assert_allclose(obs[info["layout"]["pose"]], home, rtol=0, atol=1e-9)
    obs, *_ = env.step(t + np.array([5.0, 5.0, 0.0, 0.0]))  # the left cables pull harder: it moves left
    assert obs[info["layout"]["pose"]][0] < -1e-6


def test_timed_rows_with_velocities_and_accelerations_are_followed_as_given(tmp_path):
    """Rows t, x, y, vx, vy, ax, ay: a quintic per segment through them (position, velocity
    and acceleration as the file defines them at its times); rows t, x, y stay straight
    segments; a profile on top of given velocities is refused."""
    f = tmp_path / "tr.csv"
    f.write_text("t,x,y,vx,vy,ax,ay\n0,0,0,0,0,0,0\n1,0.1,0.05,0.1,0,0.2,0\n2,0.15,0.1,0,0,0,0\n")
    ref = run_reference(cddr_mj.config("timed", file=str(f), duration=3.0))
    p, v, a = _derivatives(ref, np.array([0.0, 1.0, 2.0, 2.5]))
    np.testing.assert_allclose(p[:3], [[0, 0], [0.1, 0.05], [0.15, 0.1]], atol=1e-15)
    np.testing.assert_allclose(v[1], [0.1, 0.0], atol=1e-14)
    np.testing.assert_allclose(a[1], [0.2, 0.0], atol=1e-12)
    np.testing.assert_allclose(p[3], [0.15, 0.1], atol=1e-15)  # held after the last row
    t = np.linspace(0.0, 2.0, 20001)
    pp, vv, aa = _derivatives(ref, t)
    np.testing.assert_allclose(np.gradient(pp, t, axis=0)[1:-1], vv[1:-1], rtol=0, atol=1e-7)
    np.testing.assert_allclose(np.gradient(vv, t, axis=0)[1:-1], aa[1:-1], rtol=0, atol=2e-4)
    with pytest.raises(ConfigError, match="give their own velocities; drop --profile"):
        run_reference(cddr_mj.config("timed", file=str(f), duration=3.0, profile="quintic"))
    g = tmp_path / "plain.csv"
    g.write_text("0,0,0\n1,0.1,0.05\n")
    p, v = run_reference(cddr_mj.config("timed", file=str(g), duration=2.0))(np.array([0.5]))
    np.testing.assert_allclose(p[0], (0.05, 0.025), atol=1e-15) and np.testing.assert_allclose(v[0], (0.1, 0.05))


def test_the_tension_sensors_read_the_cable_not_the_winchs_pull():
    """Torque winches with a reflected inertia A and damping D: the recorded tensions t are
    the cables' (t = τ + A l̈ + D l̇), so that W t balances the platform's m p̈ − m g from the
    record's own positions (to the grid's differences, 0.1 N of 11 N); the winches' pull τ
    alone misses A l̈ + D l̇ by newtons."""
    cfg = cddr_mj.config("step", robot="suspended4", controllers=("ctc",), plants=("physics",), winch="torque",
                         winch_armature=2.0, winch_damping=5.0, duration=1.0, video=False, figures=False,
                         profile="quintic", move_time=0.5)
    tr = cddr_mj.run(cfg).records["physics"]["ctc"]
    geo = cfg.physics.plant_geometry
    dt = tr.t_dense[1] - tr.t_dense[0]
    p = tr.position_dense
    rhs = geo.mass * np.gradient(np.gradient(p, dt, axis=0), dt, axis=0) - geo.mass * np.asarray(geo.gravity)
    W = geo.structure_matrix(p)
    ldot = tr.rates_dense
    pull = tr.tension_dense - 2.0 * np.diff(ldot, axis=0, prepend=ldot[:1]) / dt - 5.0 * ldot
    inner = slice(5, -5)
    cable = np.abs(np.einsum("kij,kj->ki", W, tr.tension_dense) - rhs)[inner].max()
    winch = np.abs(np.einsum("kij,kj->ki", W, pull) - rhs)[inner].max()
    assert cable < 0.1 and winch > 1.0, (cable, winch)


def test_the_bench_s_baselines_step_what_they_say():
    """bench model_based's raw loop of "the same steps" ends where the run ended, bitwise, and
    its constant-pull baseline is no dearer physics than ctc's path: kntu's drums (their cables'
    limits and friction) take one solver iteration a step at rest, about one on ctc's path
    (round 4's tendon model: none at rest)."""
    import mujoco

    from cddr_mj.studies.bench import _same_steps

    cfg = cddr_mj.config("step", robot="kntu", profile="quintic", duration=0.3, controllers=("ctc",), **TORQUE)
    rec = simulate(cfg, "ctc", "physics")
    loop, check = _same_steps(cfg, rec)
    assert check()
    d = loop()
    np.testing.assert_array_equal(d.qpos[:3], rec.position_dense[-1])  # then the drums' coordinates
    from cddr_mj.sim.plants import make_plant

    pl = make_plant("physics", cfg.robot, 0.001, len(rec.t), cfg.plant_params["physics"])
    pl.set_input("tensions")
    pl.reset(np.asarray(cfg.scenario.start, dtype=float))

    def iterations(pulls):
        d = mujoco.MjData(pl.model)
        mujoco.mj_setState(pl.model, d, pl._state0[0], pl._spec)
        total = 0
        for u in pulls:
            d.ctrl[:] = u
            for _ in range(pl.nstep):
                mujoco.mj_step(pl.model, d)
                total += int(d.solver_niter[0])
        return total

    steps = len(rec.t) * pl.nstep
    rest = iterations(np.full((len(rec.t), 4), 10.0))  # the drums' motors reel in with +
    path = iterations(rec.tension_setpoint)
    assert rest <= path and 0.9 * steps < rest and path <= 2 * steps


def test_the_bench_s_goal_lines_read_as_a_script_expects():
    """bench's goal lines: `GOAL ROBOT: R.RRx (goal <= L.Lx)`, GOAL one of issue 40's four;
    the physics alone of a run is its runs' raw steps spread over its workers (positive for a
    physics run, 0 without one)."""
    import re

    import cddr_mj
    from cddr_mj.studies.bench import GOALS, _physics_alone, goal_line

    assert set(GOALS) == {"whole-run", "one-model-based-run", "kinematic-plant", "memory"}
    line = goal_line("memory", "cddr4", 1.2345)
    assert line == "memory cddr4: 1.23x (goal <= 1.05x)"
    assert re.fullmatch(r"(whole-run|one-model-based-run|kinematic-plant|memory) \S+: \d+\.\d\dx \(goal <= \d+\.\d\dx\)",
                        line)
    cfg = cddr_mj.config("square", duration=0.5, video=False, figures=False)
    assert _physics_alone(cfg) > 0
    assert _physics_alone(cddr_mj.config("square", duration=0.5, plants=("kinematic",), video=False)) == 0.0


def test_bench_robots_names_a_field_robot_the_default_square_refuses(capsys):
    """bench robots goes on past a field robot whose default square is refused (FAST's home
    needs less than its own minimum tension), with one line saying why, and lists the field's
    robots after the library's."""
    from cddr_mj.model.robot import field_library, library
    from cddr_mj.studies import bench

    bench.bench_robots(["caspr_fast"])
    out = capsys.readouterr().out.strip().splitlines()
    assert out == [out[0]] and out[0].startswith("robot caspr_fast: does not run the default square (start ")
    assert "wrench-feasible workspace" in out[0]
    assert "caspr_fast" in field_library() and "caspr_fast" not in library()


def _lean_and_numpy(robot: str, rows: int, seed: int, unserved: str = "nearest", drive=None, **params):
    """A model-based law's tensions at random states of `robot`: model.lean's (a batch of
    `rows`, and each row alone) and model.dynamics + tensions' (the numpy path); `drive`:
    the one the law compensates (default: the robot's torque winches')."""
    from cddr_mj.control.controllers import Observation
    from cddr_mj.control.model_based import CTC, CTCParams

    cfg = cddr_mj.config("step", robot=robot, winch="torque", controllers=("ctc",), plants=("physics",))
    geo = cfg.robot.geometry
    rng = np.random.default_rng(seed)
    home = np.asarray(geo.home, dtype=float)
    q = home + rng.normal(0, 0.02, (rows, geo.m))
    v, acc, vd = (rng.normal(0, 0.3, (rows, geo.m)) for _ in range(3))
    drive = cfg.physics.drive if drive is None else drive

    def obs(i):
        sl = slice(None) if i is None else i
        return Observation(k=0, t=0.0, ts=0.001, position=q[sl], reference=q[sl], reference_rate=vd[sl],
                           error=np.zeros_like(q[sl]), anchors=geo.A, robot=geo, drive=drive, velocity=v[sl])

    def fresh(i=None):  # a controller of its own for each path (the "hold" policy keeps the last tensions)
        c = CTC(CTCParams(unserved=unserved, **params))
        c.reset(obs(i))
        return c

    c = fresh()
    batch = c.through_model(obs(None), geo, q, v, acc, vd)
    counts = c.infeasible_counts(rows)
    alone = [fresh(i).through_model(obs(i), geo, q[i], v[i], acc[i], vd[i]) for i in range(rows)]
    from cddr_mj.model import dynamics

    w = np.einsum("...ij,...j->...i", dynamics.mass_matrix(geo, q), acc) + dynamics.bias(geo, q, v)
    c = fresh()
    ref = c.tensions(obs(None), geo, q, v, w, acc, vd)
    np.testing.assert_array_equal(counts, c.infeasible_counts(rows))
    return batch, np.array(alone), ref, counts


@pytest.mark.parametrize("robot", library())
def test_the_component_law_equals_the_numpy_law_and_a_batch_its_rows_alone(robot):
    """model.lean (the law's per-sample dynamics in component form, on floats for one run and
    on arrays for a batch): every library robot's tensions at random states equal those of
    model.dynamics and the numpy distribution to rounding, and a batch's rows equal each row
    alone, bitwise."""
    from cddr_mj.model import lean

    from cddr_mj.model.robot import Drive

    assert lean.applies(cddr_mj.config("step", robot=robot).robot.geometry)
    # the robot's drive, none, friction alone, inertia alone, all three (each a variant of law_code)
    drives = (None, Drive(), Drive(friction=0.4), Drive(armature=0.8), Drive(armature=0.8, damping=0.3, friction=0.4))
    for predict, drive in itertools.product((True, False), drives):
        batch, alone, ref, counts = _lean_and_numpy(robot, 16, 3, predict=predict, drive=drive)
        assert not counts.any()
        np.testing.assert_array_equal(batch, alone)
        np.testing.assert_allclose(batch, ref, rtol=1e-11, atol=1e-9 * np.abs(ref).max())


def test_the_component_law_hands_an_unserved_wrench_to_the_policy_as_the_numpy_law_does():
    """A band too narrow for some rows' wrenches: both paths count those rows and command
    the nearest feasible wrench's tensions (or the held ones), equal to rounding."""
    for unserved in ("nearest", "hold"):
        batch, alone, ref, counts = _lean_and_numpy("kntu", 4, 5, unserved=unserved, t_min=20.0, t_max=21.0)
        assert 0 < counts.sum() < len(counts)  # some rows served, some not: the policy acts on its rows
        np.testing.assert_allclose(batch, ref, rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(alone, ref, rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("case", ["constant", "pushed", "warned", "left", "clipped"])
def test_a_lone_simulation_stepped_by_mj_step_equals_the_batch_rollout(case):
    """A lone physics plant of few steps a sample (kntu's torque winches at 1 ms: 5) steps by
    mj_step on its own MjData (plants._Sims._step_one): its records, setpoints and state
    equal those of the same plant stepped in a batch rollout beside another, bitwise, under
    constant pulls, under a push (controls that change within a sample: one step at a time),
    and where MuJoCo warns (a NaN velocity planted: the same one line, the same count). A
    sample of one grid row tests it on its floats: a platform pushed out of its bounds stops
    at the same row with the same line, pulls outside (0, limit] are clipped and counted as
    a batch clips and counts them."""
    from cddr_mj.sim.plants import DIRECT_STEPS, PhysicsPlant, PlantError, make_plant

    cfg = cddr_mj.config("step", robot="kntu", winch="torque", controllers=("ctc",), plants=("physics",))

    def fresh():
        pl = make_plant("physics", cfg.robot, 0.001, 60, cfg.plant_params["physics"])
        pl.set_input("tensions")
        if case == "pushed":
            pl.set_disturbances([(0.0102, 0.0101, 3.0, -2.0)])
        if case == "left":
            pl.set_disturbances([(0.005, 0.03, 40000.0, 0.0)])
        pl.reset(np.asarray(cfg.scenario.start, dtype=float))
        if case == "warned":
            pl._state0[0, pl._qvel] = np.nan
        return pl

    assert fresh().nstep <= DIRECT_STEPS
    pulls = [np.array([5.0, 6.0, 7.0, 8.0]) + 0.1 * k for k in range(40)]
    if case == "clipped":  # below, at 0 (−0 too), and above the limit, every fourth sample
        f = fresh().robot.force_limit
        pulls = [np.array([-1.0, 0.0, -0.0, 2 * f]) if k % 4 == 0 else u for k, u in enumerate(pulls)]
    alone, pair = fresh(), [fresh(), fresh()]

    def holds(step):
        out = []
        for u in pulls:
            try:
                out.append(step(u))
            except PlantError as exc:
                return out, str(exc)
        return out, None

    def in_pair(u):
        got = PhysicsPlant.hold_many(pair, [u, u])[0]
        if isinstance(got, PlantError):
            raise got
        return got

    a, a_err = holds(alone.hold)
    b, b_err = holds(in_pair)
    assert alone._sims[0].size == 1 and pair[0]._sims[0].size == 2
    assert alone.steps == 1 and a_err == b_err and (case in ("warned", "left")) == (a_err is not None)
    if case == "warned":
        assert a_err == "MuJoCo warning by t=0.001 s: mjWARN_BADQVEL (1x)"
        return
    if case == "left":  # the first grid row outside the bounds, and none before it
        rows = alone._out[: alone.k * alone.steps + 1, : alone.npos]
        out = ~((rows > alone.lo) & (rows < alone.hi)).all(axis=1)
        assert out[-1] and not out[:-1].any() and len(a) == len(rows) - 2
        assert a_err.startswith(f"runaway at t={(len(rows) - 1) * 0.001:.3f} s: platform at (")
        np.testing.assert_array_equal(alone._out, pair[0]._out)
        return
    assert alone.clipped == pair[0].clipped == (10 if case == "clipped" else 0)
    np.testing.assert_array_equal(np.array(a), np.array(b))
    np.testing.assert_array_equal(alone._out, pair[0]._out)
    np.testing.assert_array_equal(alone._state0, pair[0]._state0)
