import mujoco
import numpy as np
import pytest

from cddr_mj.model.config import PAPER_ANCHORS, Physics, RobotConfig
from cddr_mj.model.mjcf import ROBOT_XML, SCENE_XML, build_model, scene_model


@pytest.fixture(scope="module")
def model():
    return build_model()


def test_both_files_compile():
    mujoco.MjModel.from_xml_path(str(ROBOT_XML))
    m = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert m.opt.timestep == 0.0005
    assert m.vis.quality.offsamples == 0


def test_everything_is_named(model):
    m = model
    kinds = {
        mujoco.mjtObj.mjOBJ_BODY: m.nbody, mujoco.mjtObj.mjOBJ_JOINT: m.njnt,
        mujoco.mjtObj.mjOBJ_GEOM: m.ngeom, mujoco.mjtObj.mjOBJ_SITE: m.nsite,
        mujoco.mjtObj.mjOBJ_TENDON: m.ntendon, mujoco.mjtObj.mjOBJ_ACTUATOR: m.nu,
        mujoco.mjtObj.mjOBJ_SENSOR: m.nsensor, mujoco.mjtObj.mjOBJ_CAMERA: m.ncam,
        mujoco.mjtObj.mjOBJ_LIGHT: m.nlight,
    }
    for kind, n in kinds.items():
        for i in range(1 if kind == mujoco.mjtObj.mjOBJ_BODY else 0, n):  # body 0 is the world
            assert mujoco.mj_id2name(m, kind, i), f"unnamed {kind.name} {i}"


def test_anchors_cables_winches(model):
    m = model
    for i, (x, y) in enumerate(PAPER_ANCHORS, start=1):
        np.testing.assert_array_equal(m.site(f"anchor_{i}").pos, [x, y, 0.0])
        assert m.actuator(f"winch_{i}").trnid[0] == m.tendon(f"cable_{i}").id
        np.testing.assert_array_equal(m.actuator(f"winch_{i}").forcerange, [-50.0, 0.0])
    assert m.body("platform").mass[0] == pytest.approx(0.1)
    assert [m.joint(j).type for j in ("x", "y")] == [mujoco.mjtJoint.mjJNT_SLIDE] * 2
    assert all(m.site(f"attach_{i}").bodyid[0] == m.body("platform").id for i in range(1, 5))


def test_the_paper_s_files_are_the_generated_model_s_physics():
    """models/scene.xml + cddr4.xml (the video's backdrop, and the robot a Menagerie user
    reads) and robot_spec's model of models/robots/cddr4.toml (what every run steps): the same
    anchors, mass, servos and options, and the same states bitwise after 2 s of random rates."""
    gen, paper = build_model(), scene_model()
    for attr in ("nq", "nv", "nu", "ntendon"):
        assert getattr(gen, attr) == getattr(paper, attr)
    for attr in ("actuator_gainprm", "actuator_biasprm", "actuator_forcerange", "tendon_armature",
                 "tendon_frictionloss"):
        np.testing.assert_array_equal(getattr(gen, attr), getattr(paper, attr))
    assert (gen.opt.timestep, gen.opt.integrator) == (paper.opt.timestep, paper.opt.integrator)
    for i in range(1, 5):
        np.testing.assert_array_equal(gen.site(f"anchor_{i}").pos, paper.site(f"anchor_{i}").pos)
    assert gen.body("platform").mass[0] == paper.body("effector").mass[0]
    rng = np.random.default_rng(3)
    dg, dp = mujoco.MjData(gen), mujoco.MjData(paper)
    for _ in range(200):  # 2 s in 10 ms chunks
        dg.ctrl[:] = dp.ctrl[:] = rng.uniform(-0.05, 0.05, size=4)
        mujoco.mj_step(gen, dg, nstep=20)
        mujoco.mj_step(paper, dp, nstep=20)
    np.testing.assert_array_equal(dg.qpos, dp.qpos)
    np.testing.assert_array_equal(dg.qvel, dp.qvel)
    np.testing.assert_array_equal(dg.actuator_force, dp.actuator_force)


def test_mjspec_changes_parameters():
    anchors = ((-0.4, -0.3), (0.4, -0.3), (0.4, 0.3), (-0.4, 0.3))
    robot = Physics.make(anchors=anchors, mass=0.5, kv=321.0, force_limit=12.5, timestep=0.002, integrator="implicit")
    m = build_model(robot)
    assert robot.physics_substeps == 6  # m/kv = 1.56 ms: implicit steps at most 0.389 ms, 2 ms / 6
    assert m.opt.timestep == 0.002 / 6 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICIT
    assert m.body("platform").mass[0] == pytest.approx(0.5)
    np.testing.assert_array_equal(m.actuator_gainprm[:, 0], 321.0)
    np.testing.assert_array_equal(m.actuator_biasprm[:, 2], -321.0)
    np.testing.assert_array_equal(m.actuator_forcerange, [[-12.5, 0.0]] * 4)
    np.testing.assert_array_equal(m.site("anchor_3").pos, [0.4, 0.3, 0.0])
    np.testing.assert_array_equal(m.geom("frame_1").size[1] * 2, 0.8)  # frame follows the anchors


def test_random_controls_raise_no_warning(model):
    d = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(100):  # 1 s in 10 ms chunks
        d.ctrl[:] = rng.uniform(-0.05, 0.05, size=4)
        mujoco.mj_step(model, d, nstep=10)
        assert np.all(np.abs(d.qpos) < 0.35)
    assert all(d.warning[i].number == 0 for i in range(len(d.warning)))
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))


def test_negative_command_shortens_its_cable(model):
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    l0 = d.ten_length.copy()
    d.ctrl[:] = [-0.05, 0.0, 0.0, 0.0]
    mujoco.mj_step(model, d, nstep=100)
    assert d.ten_length[0] < l0[0] - 1e-3
    assert d.actuator_force[0] <= 0.0
    # the effector moves towards anchor_1
    assert d.qpos[0] < 0 and d.qpos[1] < 0


def test_positive_command_cannot_push(model):
    d = mujoco.MjData(model)
    d.ctrl[:] = [0.05, 0.05, 0.05, 0.05]
    for _ in range(100):
        mujoco.mj_step(model, d)
        np.testing.assert_array_equal(d.actuator_force, 0.0)
    np.testing.assert_array_equal(d.qpos, 0.0)


def test_force_limit_caps_the_pull(model):
    d = mujoco.MjData(model)
    d.ctrl[:] = [-10.0, 0.0, 0.0, 0.0]  # asks for far more than 50 N
    mujoco.mj_step(model, d)
    assert d.actuator_force[0] == pytest.approx(-50.0)


def test_servo_tracks_consistent_rates():
    """Cable rates J v, held, move the effector at v once the servo has settled."""
    from cddr_mj.model.kinematics import jacobian

    m = build_model(Physics.make(kv=300.0))
    d = mujoco.MjData(m)
    v = np.array([0.05, -0.02])
    for _ in range(200):
        d.ctrl[:] = jacobian(d.qpos.copy()) @ v
        mujoco.mj_step(m, d)
    np.testing.assert_allclose(d.qvel, v, rtol=2e-3)
