"""The Gymnasium environment: it passes gymnasium's checker, the paper's PI as a policy
gets the ISE of `simulate`, any robot plugs in, and the vectorised physics equals B single
environments."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="the Gymnasium environment needs gymnasium (pip install '.[rl]')")

import cddr_mj  # noqa: E402
import cddr_mj.envs  # noqa: E402,F401  registers cddr_mj/CableRobot-v0
from cddr_mj.analysis.metrics import ise  # noqa: E402
from cddr_mj.control.controllers import Observation, make_controller  # noqa: E402
from cddr_mj.sim.simulation import simulate  # noqa: E402
from cddr_mj.model.robot import library  # noqa: E402


def test_the_environment_passes_gymnasiums_checker():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("cddr_mj/CableRobot-v0", duration=2.0)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=1)
    assert obs.shape == (4 * 2 + 2 * 4,) and info["coords"] == ("x", "y")
    assert env.action_space.shape == (4,) and env.action_space.high[0] == 1.0


def _pi_policy_episode(env):
    """Drive an env with the paper's PI: the loop of simulate written against the env."""
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    ctrl = make_controller("pi", u.cfg.params_of("pi"))
    geo = u.cfg.robot.geometry
    L = u.layout
    total, k, done = 0.0, 0, False
    while not done:
        p, pd, pd_dot = obs[L["pose"]], obs[L["reference"]], obs[L["reference_rate"]]
        o = Observation(k=k, t=k * u.cfg.timing.ts, ts=u.cfg.timing.ts, position=p, reference=pd, reference_rate=pd_dot,
                        error=geo.pose_error(pd, p), anchors=np.asarray(u.cfg.robot.anchors))
        if k == 0:
            ctrl.reset(o)
        rates = geo.cable_rates(p, np.asarray(ctrl.step(o), dtype=float))
        obs, r, term, trunc, info = env.step(rates)
        total += r
        k += 1
        done = term or trunc
    return total, k, u.cfg


@pytest.mark.parametrize("robot, plant", [("cddr4", "physics"), ("cddr4", "kinematic"), ("kntu", "physics")])
def test_the_papers_pi_as_policy_gets_the_ise_of_simulate(robot, plant):
    env = gym.make("cddr_mj/CableRobot-v0", robot=robot, scenario="step", plant=plant, duration=3.0,
                   reward_weights=(1.0, 0.0), max_rate=100.0)
    total, k, cfg = _pi_policy_episode(env)
    rec = simulate(cfg, "pi", plant)
    assert k == cfg.n_samples == 30
    assert -total == pytest.approx(float(ise(rec.t_dense, rec.error_dense).sum()), rel=1e-12)


def test_the_tension_band_penalty_counts_grid_points_outside_it():
    env = gym.make("cddr_mj/CableRobot-v0", scenario="step", duration=1.0, reward_weights=(0.0, 1.0))
    env.reset(seed=0)
    _, r, *_ = env.step(np.zeros(4))  # at rest: every cable at its setpoint, inside the band
    assert r == 0.0
    _, r, _, _, info = env.step(np.array([1.0, 1.0, 1.0, 1.0]))  # every cable paid out at 1 m/s: slack at once
    assert r == -info["outside_band"] and info["outside_band"] > 0.9


def test_the_vector_environment_equals_single_environments():
    vec = gym.make_vec("cddr_mj/CableRobot-v0", num_envs=3, vectorization_mode="vector_entry_point",
                       scenario="square", duration=1.0)
    singles = [gym.make("cddr_mj/CableRobot-v0", scenario="square", duration=1.0) for _ in range(3)]
    obs, _ = vec.reset(seed=0)
    sobs = np.stack([s.reset(seed=0)[0] for s in singles])
    np.testing.assert_array_equal(obs, sobs)
    rng = np.random.default_rng(0)
    for _ in range(10):
        a = rng.uniform(-0.05, 0.05, (3, 4))
        o, r, term, trunc, _ = vec.step(a)
        so = [s.step(a[i]) for i, s in enumerate(singles)]
        np.testing.assert_array_equal(o, np.stack([x[0] for x in so]))
        np.testing.assert_array_equal(r, [x[1] for x in so])
    assert trunc.all()  # 10 samples of 0.1 s: the episode's end
    vec.close()


def test_render_gives_the_frame_of_the_current_state(requires_gl):
    env = gym.make("cddr_mj/CableRobot-v0", robot="tri3", scenario="step", duration=1.0, render_mode="rgb_array",
                   width=160, height=120)
    env.reset(seed=0)
    a = env.render()
    env.step(np.array([0.05, -0.05, 0.0]))
    b = env.render()
    assert a.shape == (120, 160, 3) and a.dtype == np.uint8 and (a != b).any()
    env.close()


@pytest.mark.parametrize("robot", library())
def test_without_gl_the_checker_passes_with_rgb_array_frames_drawn_as_the_videos_are(robot):
    """On a machine without GL, gymnasium's checker (which re-makes the env with
    render_mode="rgb_array") passes, rendering included; the frame is the video painter's:
    the platform in the env's colour where the camera projects it, each cable's middle
    darker than the floor, and the frame changes as the platform moves."""
    from gymnasium.utils.env_checker import check_env

    from cddr_mj.outputs import rendering
    from cddr_mj.outputs.rendering import world_to_pixel
    from cddr_mj.studies.envs import COLOUR

    before = rendering.no_gl()
    rendering.set_no_gl("a test without GL")
    try:
        env = gym.make("cddr_mj/CableRobot-v0", robot=robot, scenario="step", duration=1.0, render_mode="rgb_array",
                       width=480, height=360)
        check_env(env.unwrapped)
        env.reset(seed=0)
        u = env.unwrapped
        a = env.render()
        view = u._renderer
        assert view.renderer is None and a.shape == (360, 480, 3) and a.dtype == np.uint8
        pose = u._p
        cam = view.camera_name
        centre = np.array(world_to_pixel(view.model, view.data, cam, 480, 360, view.world(pose)))
        if view.shape == "box":  # off the axis line drawn from the centre along the platform's x
            side = view.world(pose) + view.geo.rotation(pose)[:, 0] * -0.5 * view.half[0]
            centre = np.array(world_to_pixel(view.model, view.data, cam, 480, 360, side))
        u_, v_ = (int(round(x - 0.5)) for x in centre)
        assert np.abs(a[v_, u_].astype(float) - np.array(COLOUR) * 255).max() < 40
        floor = np.array(view.BACKDROP_2D["floor"], dtype=float)
        for anchor, b in zip(view.anchors, view.attachments(pose)):
            m = np.array(world_to_pixel(view.model, view.data, cam, 480, 360, (anchor + b) / 2)) - 0.5
            win = a[int(m[1]) - 1: int(m[1]) + 2, int(m[0]) - 1: int(m[0]) + 2].reshape(-1, 3).astype(float)
            assert (floor - win).sum() > 30  # a cable passes there
        env.step(env.action_space.high * 0.5)
        assert (env.render() != a).any()
        env.close()
    finally:
        rendering.set_no_gl(before)
