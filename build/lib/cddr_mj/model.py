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


def apply_robot(spec, robot: RobotConfig):
    """Write the robot's anchors, mass, servo gain, force limit and timestep into `spec`."""
    spec.option.timestep = robot.timestep
    anchors = robot.anchors
    for i, (x, y) in enumerate(anchors, start=1):
        spec.site(f"anchor_{i}").pos = [x, y, 0.0]
        x2, y2 = anchors[i % N_CABLES]
        spec.geom(f"frame_{i}").fromto = [x, y, 0.0, x2, y2, 0.0]
    spec.geom("effector").mass = robot.mass
    for i in range(1, N_CABLES + 1):
        act = spec.actuator(f"winch_{i}")
        gain = list(act.gainprm)
        bias = list(act.biasprm)
        gain[0] = robot.kv
        bias[2] = -robot.kv
        act.gainprm = gain
        act.biasprm = bias
        act.forcerange = [-robot.force_limit, 0.0]
    return spec


def build_model(robot: RobotConfig | None = None, path: Path = SCENE_XML):
    """Compile the scene with `robot`'s parameters; returns an MjModel."""
    spec = apply_robot(load_spec(path), robot or RobotConfig())
    return spec.compile()
