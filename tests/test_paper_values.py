"""The paper's parameters and the documented defaults, pinned literally: a change to any of
them must be deliberate (and then this file changes with it)."""

import mujoco
import numpy as np

import cddr_mj
from cddr_mj.model.mjcf import ROBOT_XML, build_model


def test_table_2_anchors():
    cfg = cddr_mj.config()
    assert cfg.robot.anchors == ((-0.35, -0.35), (0.35, -0.35), (0.35, 0.35), (-0.35, 0.35))
    m = mujoco.MjModel.from_xml_path(str(ROBOT_XML))  # the MJCF file itself, not MjSpec's edit
    for i, a in enumerate(((-0.35, -0.35), (0.35, -0.35), (0.35, 0.35), (-0.35, 0.35)), start=1):
        np.testing.assert_array_equal(m.site(f"anchor_{i}").pos, [a[0], a[1], 0.0])


def test_table_3_gains():
    cfg = cddr_mj.config()
    pi, smc, fz = (cfg.params_of(c) for c in ("pi", "smc", "fuzzy_smc"))
    assert (pi.kp, pi.ki) == (10.0, 0.08)
    assert (smc.lam, smc.k1, smc.delta) == (0.5, 1.0, 0.1)
    assert (fz.lam, fz.k1, fz.delta) == (0.5, 1.0, 0.1)
    assert smc.switch == "sigmoid" and fz.law == "sigmoid" and fz.backend == "fast" and fz.output_points == 101
    assert pi.integral_rule == smc.integral_rule == fz.integral_rule == "forward"


def test_default_scenarios_and_timing():
    cfg = cddr_mj.config()
    assert cfg.scenario.kind == "square" and cfg.scenario.duration == 110.0 and cfg.scenario.start == (0.0, 0.0)
    assert cfg.timing.ts == 0.1
    sq = cfg.scenario.params
    assert (sq.side, sq.center, sq.direction) == (0.4, (0.0, 0.0), "ccw")
    assert cddr_mj.config("step").scenario.params.target == (0.2, -0.2)
    wp = cddr_mj.config("waypoints", points=((0.1, 0.1),)).scenario.params
    assert wp.path_speed == 0.01
    assert cfg.controllers == ("pi", "smc", "fuzzy_smc") and cfg.plants == ("kinematic", "physics")
    kin = cfg.plant_params["kinematic"]
    assert (kin.rtol, kin.atol) == (1e-10, 1e-12)


def test_square_visits_its_corners_on_time():
    cfg = cddr_mj.config("square")
    from cddr_mj.control.references import make_reference

    ref = make_reference(cfg.scenario)
    pd, pd_dot = ref(np.array([0.0, 27.5, 55.0, 82.5, 110.0, 13.75]))
    np.testing.assert_allclose(pd[:5], [[0.2, -0.2], [0.2, 0.2], [-0.2, 0.2], [-0.2, -0.2], [0.2, -0.2]], atol=1e-15)
    np.testing.assert_allclose(pd_dot[5], [0.0, 0.4 / 27.5])


def test_model_values():
    cfg = cddr_mj.config()
    r = cfg.physics
    assert (r.mass, r.kv, r.force_limit, r.timestep, r.anchor_margin) == (0.1, 100.0, 50.0, 0.001, 0.02)
    for m in (mujoco.MjModel.from_xml_path(str(ROBOT_XML).replace("cddr4", "scene")), build_model()):
        assert m.opt.timestep == 0.0005 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
        assert abs(m.body("effector" if m.nbody and "effector" in [m.body(i).name for i in range(m.nbody)]
                          else "platform").mass[0] - 0.1) < 1e-12
        for i in range(1, 5):
            a = m.actuator(f"winch_{i}")
            assert a.gainprm[0] == 100.0 and a.biasprm[2] == -100.0
            np.testing.assert_array_equal(a.forcerange, [-50.0, 0.0])
    v = cfg.output.video
    assert (v.fps, v.speed, v.width, v.height, v.crf, v.preset) == (30, 1.0, 640, 480, 23, "superfast")
    assert cfg.output.dense_every == 10
