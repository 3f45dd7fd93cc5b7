"""The MJCF model, varied from Python through mujoco.MjSpec (never by editing XML text)."""

from __future__ import annotations

from pathlib import Path

from .config import RobotConfig


def models_dir() -> Path:
    """The MJCF files: inside the installed package (the wheel ships the repository's
    top-level models/ as cddr_mj/models/, see pyproject.toml), or the checkout's models/."""
    here = Path(__file__).resolve().parent
    for d in (here / "models", here.parent / "models"):
        if (d / "scene.xml").is_file():
            return d
    raise FileNotFoundError(f"models/scene.xml is neither in {here} nor in {here.parent}; reinstall cddr_mj")


MODELS_DIR = models_dir()
SCENE_XML = MODELS_DIR / "scene.xml"
ROBOT_XML = MODELS_DIR / "cddr4.xml"

N_CABLES = 4


def load_spec(path: Path = SCENE_XML):
    import mujoco

    return mujoco.MjSpec.from_file(str(path))


def cable_stiffness(robot: RobotConfig, lengths) -> list[float]:
    """Per cable, the intvelocity winch's stiffness, N/m: EA/L0 for elastic cables (L0 the
    cable's length at the start pose), else the winch stiffness."""
    if robot.cable_stiffness > 0:
        return [robot.cable_stiffness / float(l) for l in lengths]
    return [robot.winch_kp] * len(lengths)


def apply_robot(spec, robot: RobotConfig, start=(0.0, 0.0)):
    """Write the robot's anchors, mass, servo gain, force limit, timestep, plane (gravity),
    winch kind, armature and friction into `spec`. `start`: the pose the cables' rest
    lengths refer to (elastic cables)."""
    import numpy as np

    import mujoco

    spec.option.timestep = robot.physics_step
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{robot.integrator.upper()}")
    if robot.plane == "vertical":  # the plane's second axis points up: gravity along -y
        spec.option.gravity = [0.0, robot.gravity[1], 0.0]
    anchors = robot.plant_anchors
    for i, (x, y) in enumerate(anchors, start=1):
        spec.site(f"anchor_{i}").pos = [x, y, 0.0]
        x2, y2 = anchors[i % N_CABLES]
        spec.geom(f"frame_{i}").fromto = [x, y, 0.0, x2, y2, 0.0]
    spec.geom("effector").mass = robot.mass
    lengths = np.hypot(*(np.asarray(start, dtype=float) - np.asarray(anchors, dtype=float)).T)
    kp = cable_stiffness(robot, lengths)
    for i in range(1, N_CABLES + 1):
        act = spec.actuator(f"winch_{i}")
        if robot.winch == "intvelocity":
            # ctrl (a rate) integrates into a paid-out length; force kp (act - L) - kv Ldot
            act.set_to_intvelocity(kp=kp[i - 1], kv=robot.kv)
            act.actlimited = True
            act.actrange = [0.0, 4.0 * float(lengths.max()) + 1.0]
        else:
            gain = list(act.gainprm)
            bias = list(act.biasprm)
            gain[0] = robot.kv
            bias[2] = -robot.kv
            act.gainprm = gain
            act.biasprm = bias
        act.forcelimited = True
        act.forcerange = [-robot.force_limit, 0.0]
        if robot.winch_armature or robot.winch_friction:
            cable = spec.tendon(f"cable_{i}")
            cable.armature = robot.winch_armature
            cable.frictionloss = robot.winch_friction
    return spec


def build_model(robot: RobotConfig | None = None, path: Path = SCENE_XML, start=(0.0, 0.0), offscreen=None):
    """Compile the scene with `robot`'s parameters; returns an MjModel. `offscreen` (w, h):
    an offscreen buffer at least that large (video frames)."""
    spec = apply_robot(load_spec(path), robot or RobotConfig(), start)
    if offscreen is not None:
        g = spec.visual.global_
        g.offwidth, g.offheight = max(g.offwidth, int(offscreen[0])), max(g.offheight, int(offscreen[1]))
    return spec.compile()
