"""The Gymnasium env's documented contract, value for value: its defaults, the slices of
`info["layout"]` against the plant and the reference they name, the spaces' bounds, the
info of reset and step, the action's clip and its words, torque winches, the band penalty's
edges, the frame against the painter's, and the vector env's seeds, sizes and autoreset
(the cases that mutation testing of studies/envs.py found untested)."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import cddr_mj.envs  # noqa: E402,F401  registers cddr_mj/CableRobot-v0
from cddr_mj.core.errors import ConfigError  # noqa: E402
from cddr_mj.studies.envs import COLOUR, CableRobotEnv, CableRobotVectorEnv  # noqa: E402


def test_the_defaults_are_the_documented_ones():
    env = CableRobotEnv()
    cfg = env.cfg
    assert cfg.robot.name == "cddr4" and cfg.plants == ("physics",) and cfg.controllers == ("pi",)
    assert cfg.scenario.kind == "square" and CableRobotEnv(scenario="step").cfg.scenario.kind == "step"
    assert cfg.scenario.duration == 20.0 and cfg.n_samples == 200
    assert (cfg.output.video.enabled, cfg.output.figures) == (False, False)
    assert (env.w_e, env.w_t, env.max_rate, env._size, env.render_mode) == (1.0, 1.0, 1.0, (480, 360), None)
    assert env.action_space.dtype == np.float64 and env.observation_space.dtype == np.float64
    assert not env._ep.tensions and env._ep.plant_name == "physics"
    vec = CableRobotVectorEnv()
    assert vec.num_envs == 2 and vec.envs[0].cfg.scenario.duration == 20.0 and vec.envs[0].max_rate == 1.0
    assert vec.render_mode is None and vec._done.dtype == bool


@pytest.mark.parametrize("robot", ["cddr4", "kntu"])
def test_the_layout_names_the_parts_of_the_observation(robot):
    """Each slice holds what it names: the pose and velocity the plant ended the period at,
    its cable lengths and tensions, and the reference and its rate at the period's end."""
    env = CableRobotEnv(robot=robot, scenario="square", duration=1.0)
    m, n = env.m, env.n
    assert env.layout == {"pose": slice(0, m), "velocity": slice(m, 2 * m), "lengths": slice(2 * m, 2 * m + n),
                          "tensions": slice(2 * m + n, 2 * m + 2 * n),
                          "reference": slice(2 * m + 2 * n, 3 * m + 2 * n),
                          "reference_rate": slice(3 * m + 2 * n, 4 * m + 2 * n)}
    obs, info = env.reset(seed=0)
    assert info == {"layout": env.layout, "coords": env.coords, "t": 0.0} and obs.shape == (4 * m + 2 * n,)
    rng = np.random.default_rng(1)
    for k in range(1, 4):
        obs, _, _, _, info = env.step(rng.uniform(-0.02, 0.02, n))
        assert set(info) == {"ise", "outside_band", "t"} and info["t"] == pytest.approx(0.1 * k, abs=1e-15)
        held, seen = env._ep.plant.held(), env._ep.plant.observe()
        pd, pd_dot = env._ep.ref(np.array([0.1 * k]))
        L = env.layout
        np.testing.assert_array_equal(obs[L["pose"]], held["position"][-1])
        np.testing.assert_array_equal(obs[L["velocity"]], held["velocity"])
        np.testing.assert_array_equal(obs[L["lengths"]], seen["lengths"])
        np.testing.assert_array_equal(obs[L["tensions"]], seen["tensions"])
        assert seen["tensions"].max() > 0
        np.testing.assert_allclose(obs[L["reference"]], pd[0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(obs[L["reference_rate"]], pd_dot[0], rtol=0, atol=1e-15)
    assert env.observation_space.contains(obs)


def test_the_spaces_bounds_are_the_robot_s_box_and_limits():
    env = CableRobotEnv(robot="kntu", max_rate=0.5)
    geo = env.cfg.robot.geometry
    lo, hi = (np.asarray(b, dtype=float) for b in geo.bounds)
    reach = 2.0 * float(np.linalg.norm(np.ptp(geo.A, axis=0))) + 2.0
    f = env.cfg.physics.force_limit
    pose_lo, pose_hi = np.r_[lo - 1.0, -4 * np.pi], np.r_[hi + 1.0, 4 * np.pi]
    np.testing.assert_array_equal(env.observation_space.low,
                                  np.r_[pose_lo, [-100.0] * 3, [0.0] * 4, [0.0] * 4, pose_lo, [-100.0] * 3])
    np.testing.assert_array_equal(env.observation_space.high,
                                  np.r_[pose_hi, [100.0] * 3, [reach] * 4, [f] * 4, pose_hi, [100.0] * 3])
    assert reach == pytest.approx(2.0 * np.hypot(*np.ptp(geo.A[:, :2], axis=0)) + 2.0, rel=1e-15)
    np.testing.assert_array_equal(env.action_space.low, [-0.5] * 4)
    np.testing.assert_array_equal(env.action_space.high, [0.5] * 4)


def test_an_action_beyond_the_limit_is_clipped_to_it():
    for a in (5.0, -5.0):
        envs = [CableRobotEnv(scenario="step", duration=1.0, max_rate=0.2) for _ in range(2)]
        for e in envs:
            e.reset(seed=0)
        beyond, at = envs[0].step(np.full(4, a))[0], envs[1].step(np.full(4, np.sign(a) * 0.2))[0]
        np.testing.assert_array_equal(beyond, at)
        assert not np.array_equal(beyond, CableRobotEnv(scenario="step", duration=1.0).reset(seed=0)[0])


def test_torque_winches_take_tensions_and_say_so():
    env = CableRobotEnv(robot="kntu", scenario="step", duration=1.0, winch="torque")
    f = env.cfg.physics.force_limit
    assert env._ep.tensions and env.cfg.physics.winch == "torque"
    np.testing.assert_array_equal(env.action_space.low, [0.0] * 4)
    np.testing.assert_array_equal(env.action_space.high, [f] * 4)
    env.reset(seed=0)
    with pytest.raises(ValueError) as exc:
        env.step(np.zeros(3))
    assert str(exc.value) == "action must be 4 cable tensions (N), got shape (3,)"
    with pytest.raises(ValueError) as exc:
        env.step(np.array([0.0, np.nan, 0.0, 0.0]))
    assert str(exc.value) == "action must be finite cable tensions (N), got [0.0, nan, 0.0, 0.0]"
    _, _, _, _, info = env.step(np.full(4, 2 * f))  # clipped to the force limit: the cables pull at it
    assert np.allclose(env._ep.plant.held()["tension"][-1], f, rtol=1e-9)
    with pytest.raises(ValueError) as exc:
        env.step(np.array([[0.0, np.nan, 0.0, 0.0]]))
    assert str(exc.value) == "action must be finite cable tensions (N), got [0.0, nan, 0.0, 0.0]"
    vel = CableRobotEnv(robot="kntu", scenario="step", duration=1.0)
    vel.reset(seed=0)
    with pytest.raises(ValueError) as exc:
        vel.step(np.zeros(5))
    assert str(exc.value) == "action must be 4 cable rates (m/s), got shape (5,)"
    row = CableRobotEnv(robot="kntu", scenario="step", duration=1.0)
    row.reset(seed=0)
    np.testing.assert_array_equal(row.step(np.full((1, 4), 0.01))[0], vel.step(np.full(4, 0.01))[0])  # (1, n) is n


def test_a_torque_winch_at_t_min_is_inside_the_band():
    env = CableRobotEnv(robot="kntu", scenario="step", duration=1.0, winch="torque", reward_weights=(0.0, 1.0))
    env.reset(seed=0)
    t_min = env.cfg.physics.pretension
    # the cable's own tension passes through the drum (its inertia and friction): pulled at
    # t_min it reads t_min within 2 % (at the 1 mN slack rule, kntu's t_min, 84 % of the
    # period's points read just below it); pulled 5 % above, every point is inside the band
    _, r, _, _, info = env.step(np.full(4, t_min))
    np.testing.assert_allclose(env._ep.plant.held()["tension"][1:], t_min, rtol=0.02)
    env.reset(seed=0)
    _, r, _, _, info = env.step(np.full(4, 1.05 * t_min))
    assert np.all(env._ep.plant.held()["tension"][1:] >= t_min) and info["outside_band"] == 0.0 and r == 0.0


def test_the_band_penalty_counts_slack_cables_and_not_cables_at_t_max():
    """kntu's band starts at 1 mN: a slack cable (0 N) is outside it; a cable pulled to t_max
    (the winch's force limit) is inside it."""
    env = CableRobotEnv(robot="kntu", scenario="step", duration=1.0, reward_weights=(0.0, 1.0))
    env.reset(seed=0)
    assert env.step(np.zeros(4))[4]["outside_band"] == 0.0
    env.step(np.full(4, -1.0))
    _, r, _, _, info = env.step(np.full(4, -1.0))  # reeled in at 1 m/s: every cable at t_max all period
    ten = env._ep.plant.held()["tension"]
    assert np.all(ten[1:] == env.cfg.physics.t_high) and info["outside_band"] == 0.0 and r == 0.0
    _, r, _, _, info = env.step(np.full(4, 1.0))  # paid out at 1 m/s: slack
    ten = env._ep.plant.held()["tension"]
    slack_share = float(np.mean((ten[1:] < 1e-3).any(axis=1)))  # the period's points after its start
    assert slack_share > 0.5 and info["outside_band"] == slack_share and r == -slack_share


def test_the_band_penalty_is_the_share_of_the_period_s_points_after_its_start():
    """suspended4 paid out at 5 cm/s: some of the period's points have a cable below t_min."""
    env = CableRobotEnv(robot="suspended4", scenario="step", duration=1.0, reward_weights=(0.0, 1.0))
    env.reset(seed=0)
    _, r, _, _, info = env.step(np.full(4, 0.05))
    ten, t_min = env._ep.plant.held()["tension"], env.cfg.physics.pretension
    out = (ten < t_min - 1e-3).any(axis=1)
    share = float(np.mean(out[1:]))
    assert 0.0 < share < 1.0 and out[1:].sum() != out[2:].sum()
    assert info["outside_band"] == share and r == -share
    kin = CableRobotEnv(robot="suspended4", scenario="step", plant="kinematic", duration=1.0,
                        reward_weights=(0.0, 1.0))
    kin.reset(seed=0)
    assert kin.step(np.full(4, 0.05))[1] == 0.0  # no tensions: no penalty


def test_the_period_s_ise_is_integrated_at_the_period_s_own_times():
    """On a moving reference every step's ISE is the record's over the same period."""
    from cddr_mj.analysis.metrics import ise
    from cddr_mj.sim.simulation import simulate

    env = CableRobotEnv(robot="tri3", scenario="square", plant="kinematic", duration=1.0, reward_weights=(1.0, 0.0),
                        max_rate=100.0)
    cfg = env.cfg
    rec = simulate(cfg, "pi", "kinematic")
    obs, _ = env.reset(seed=0)
    steps = cfg.steps_per_sample
    for k in range(cfg.n_samples):
        rates = rec.rates_cmd[k]
        _, r, _, _, info = env.step(rates)
        sl = slice(k * steps, (k + 1) * steps + 1)
        want = float(ise(rec.t_dense[sl], rec.error_dense[sl]).sum())
        assert -r == pytest.approx(want, rel=1e-9, abs=1e-18) and info["ise"] == -r


def test_the_frame_is_the_painter_s_of_the_state_and_the_reference_now(monkeypatch):
    from cddr_mj.outputs import rendering
    from cddr_mj.outputs.painter import RobotView

    monkeypatch.setattr(rendering, "_NO_GL", "a test without GL")
    for plant in ("kinematic", "physics"):
        env = CableRobotEnv(robot="tri3", scenario="square", plant=plant, duration=1.0, render_mode="rgb_array",
                            width=160, height=120)
        with pytest.raises(gym.error.ResetNeeded, match=r"call reset\(\) before render\(\)"):
            env.render()
        assert env._renderer is None  # refused before it made a renderer
        env.reset(seed=0)
        for _ in range(5):
            env.step(np.array([0.02, -0.02, 0.0]))
        frame = env.render()
        seen = env._ep.plant.observe().get("tensions")
        view = RobotView(env.cfg.robot, 160, 120)
        pd = env._ep.ref(np.array([0.5]))[0][0]
        want = view.snapshot([env._p], [np.zeros(3) if seen is None else seen], [COLOUR], reference=pd,
                             t_high=float(env.cfg.physics.t_high))
        np.testing.assert_array_equal(frame, want)
        assert not np.array_equal(frame, view.snapshot([env._p], [np.zeros(3)], [COLOUR], t_high=50.0))
        env.close()
        assert env._renderer is None
        np.testing.assert_array_equal(env.render(), want)  # a closed env draws again
        view.close()
        env.close()


@pytest.mark.parametrize("kw, line", [
    (dict(width=0), "width must be a whole number of pixels in 1..8192, got 0"),
    (dict(width=8193), "width must be a whole number of pixels in 1..8192, got 8193"),
    (dict(height=1.5), "height must be a whole number of pixels in 1..8192, got 1.5"),
    (dict(height=True), "height must be a whole number of pixels in 1..8192, got True"),
    (dict(max_rate=0), "max_rate must be a finite number > 0, got 0"),
    (dict(max_rate="x"), "max_rate must be a number > 0, got 'x'"),
    (dict(max_rate=float("inf")), "max_rate must be a finite number > 0, got inf"),
    (dict(reward_weights=(1.0, float("inf"))), "reward_weights must be finite, got (1.0, inf)"),
    (dict(reward_weights=(float("nan"), 1.0)), "reward_weights must be finite, got (nan, 1.0)"),
    (dict(reward_weights=3), "reward_weights must be two numbers (w_e, w_t), got 3"),
    (dict(render_mode="human"), "render_mode must be None or 'rgb_array', got 'human'"),
])
def test_each_bad_argument_is_named_in_its_own_line(kw, line):
    with pytest.raises(ConfigError) as exc:
        CableRobotEnv(**kw)
    assert str(exc.value) == line


def test_the_sizes_at_the_ends_of_the_range_are_accepted():
    assert CableRobotEnv(width=1, height=8192, duration=0.2)._size == (1, 8192)


def test_the_vector_env_seeds_sizes_and_config():
    vec = CableRobotVectorEnv(num_envs=1, scenario="step", duration=0.2, config={"kv": 50.0}, winch="torque",
                              robot="kntu")
    assert vec.action_space.shape == (1, 4) and vec.observation_space.shape == (1, vec.envs[0].observation_space.shape[0])
    e = vec.envs[0]
    assert e.cfg.physics.winch == "torque" and e._ep.tensions and e.cfg.physics.kv == 50.0
    np.testing.assert_array_equal(vec.single_action_space.high, [e.cfg.physics.force_limit] * 4)
    vec.reset()
    assert e._ep.plant.robot.kv == 50.0  # the plant is built from the config's values
    obs = vec.step(np.full((1, 4), 5.0))[0]  # one env: the first is the only one
    assert obs.shape == (1, e.observation_space.shape[0])
    vec = CableRobotVectorEnv(num_envs=3, scenario="step", duration=0.2)
    vec.reset()
    vec.reset(seed=7)
    for i, env in enumerate(vec.envs):  # env i is seeded with seed + i
        alone = CableRobotEnv(scenario="step", duration=0.2)
        alone.reset(seed=7 + i)
        assert env.np_random.bit_generator.state == alone.np_random.bit_generator.state
    for bad in (0, True, 1.0):
        with pytest.raises(ConfigError) as exc:
            CableRobotVectorEnv(num_envs=bad)
        assert str(exc.value) == f"num_envs must be a whole number >= 1, got {bad!r}"
    assert vec.action_space.shape == (3, 4) and vec.observation_space.shape == (3, 16)
    info = vec.reset(seed=1)[1]
    assert info.keys() == {"t"} and np.array_equal(info["t"], np.zeros(3))


def test_a_vector_env_whose_plant_runs_away_ends_that_episode_with_the_penalty():
    vec = CableRobotVectorEnv(num_envs=2, scenario="step", duration=2.0, max_rate=100.0)
    vec.reset(seed=0)
    for _ in range(5):
        _, r, term, trunc, _ = vec.step(np.array([[-50.0, -50.0, 50.0, 50.0], [0.0] * 4]))
        if term[0]:
            break
    assert term.tolist() == [True, False] and r[0] == -1e3 and not trunc.any()


def test_order_errors_are_word_for_word(monkeypatch):
    env = CableRobotEnv(duration=0.1)
    for call, what in ((lambda: env.step(np.zeros(4)), "step"), (env.render, "render")):
        env.render_mode = "rgb_array"
        with pytest.raises(gym.error.ResetNeeded) as exc:
            call()
        assert str(exc.value) == f"CableRobotEnv: call reset() before {what}()"
    vec = CableRobotVectorEnv(num_envs=1, duration=0.1)
    with pytest.raises(gym.error.ResetNeeded) as exc:
        vec.step(np.zeros((1, 4)))
    assert str(exc.value) == "CableRobotVectorEnv: call reset() before step()"


def test_only_an_env_that_renders_chooses_a_gl_backend_and_without_one_draws_in_2d(monkeypatch):
    from cddr_mj.outputs import rendering
    from cddr_mj.outputs.rendering import GLUnavailable
    from cddr_mj.studies import envs

    calls = []

    def no_gl():
        calls.append(1)
        raise GLUnavailable("no GL in this test")

    monkeypatch.setattr(envs, "select_backend", no_gl)
    monkeypatch.setattr(rendering, "_NO_GL", None)
    CableRobotEnv(duration=0.1)
    assert calls == [] and rendering.no_gl() is None
    CableRobotEnv(duration=0.1, render_mode="rgb_array")
    assert calls == [1] and rendering.no_gl() == "no GL in this test"


def test_the_vector_env_clips_and_autoresets_every_env_at_once():
    """All envs truncate on one step; the next step resets all of them (reward 0, the reset
    observation) without stepping a plant, and the one after runs again."""
    vec = CableRobotVectorEnv(num_envs=2, scenario="step", duration=0.2, max_rate=0.2)
    ref = CableRobotVectorEnv(num_envs=2, scenario="step", duration=0.2, max_rate=0.2)
    start, _ = vec.reset(seed=0)
    ref.reset(seed=0)
    o1 = vec.step(np.array([[5.0] * 4, [-5.0] * 4]))[0]
    np.testing.assert_array_equal(o1, ref.step(np.array([[0.2] * 4, [-0.2] * 4]))[0])
    _, _, term, trunc, _ = vec.step(np.zeros((2, 4)))
    assert trunc.all() and not term.any()
    o, r, term, trunc, _ = vec.step(np.zeros((2, 4)))
    np.testing.assert_array_equal(o, start)
    assert (r == 0).all() and not trunc.any() and not term.any()
    o, r, _, trunc, _ = vec.step(np.full((2, 4), 0.01))
    assert not trunc.any() and not np.array_equal(o, start)


def test_a_plant_that_stops_ends_the_episode_terminated_with_the_penalty_and_its_line():
    env = CableRobotEnv(scenario="step", duration=2.0, max_rate=100.0)
    env.reset(seed=0)
    env.step(np.zeros(4))  # one period at rest first: the stop comes at k = 2
    k = 2
    _, r, term, trunc, info = env.step(np.array([-50.0, -50.0, 50.0, 50.0]))
    assert term and not trunc and r == -1e3
    assert set(info) == {"error", "t"} and info["t"] == pytest.approx(0.1 * k, abs=1e-15) and env._ep.k == k
    assert info["error"] == "runaway at t=0.134 s: effector at (0, -0.3553) m left the anchor frame"
    with pytest.raises(gym.error.ResetNeeded) as exc:
        env.step(np.zeros(4))
    assert str(exc.value) == "CableRobotEnv: the episode ended (terminated: the plant stopped); call reset() before step()"
    env.reset(seed=0)
    assert env.step(np.zeros(4))[2] is False  # a new episode runs
