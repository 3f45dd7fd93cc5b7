"""The MJCF model, varied from Python through mujoco.MjSpec (never by editing XML text)."""

from __future__ import annotations

import numpy as np
from pathlib import Path

from cddr_mj.model.config import Physics, RobotConfig, as_physics
from cddr_mj.model import catenary, pulleys
from cddr_mj.core.errors import ConfigError
from cddr_mj.model.robot import models_dir, rotvec_to_quat
from cddr_mj.core.lazy import mujoco


MODELS_DIR = models_dir()
SCENE_XML = MODELS_DIR / "scene.xml"
ROBOT_XML = MODELS_DIR / "cddr4.xml"

N_CABLES = 4


def load_spec(path: Path = SCENE_XML):

    return mujoco.MjSpec.from_file(str(path))


def cable_stiffness(robot: RobotConfig | Physics, lengths) -> list[float]:
    """Per cable, the intvelocity winch's stiffness, N/m: EA/L0 for elastic cables (L0 the
    cable's length at the start pose), else the winch stiffness."""
    if robot.cable_stiffness > 0:
        return [robot.cable_stiffness / float(l) for l in lengths]
    return [robot.winch_kp] * len(lengths)


def apply_robot(spec, robot: RobotConfig | Physics, start=(0.0, 0.0)):
    """Write the robot's anchors, mass, servo gain, force limit, timestep, plane (gravity),
    winch kind, armature and friction into `spec`. `start`: the pose the cables' rest
    lengths refer to (elastic cables)."""
    robot = as_physics(robot)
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
        if robot.winch_armature or robot.winch_friction or robot.winch_damping:
            cable = spec.tendon(f"cable_{i}")
            cable.armature = robot.winch_armature
            cable.frictionloss = robot.winch_friction
            cable.damping = [robot.winch_damping, 0.0, 0.0]
    return spec


def build_model(robot: RobotConfig | Physics | None = None, start=None, offscreen=None):
    """Compile `robot_spec` of `robot`, every robot's model (the paper's too: the physics of
    models/scene.xml, bitwise, tests/test_model.py); returns an MjModel. `offscreen` (w, h):
    an offscreen buffer at least that large (video frames)."""
    return _compiled(robot_spec(as_physics(robot or RobotConfig()), start), offscreen)


def scene_model(robot: RobotConfig | Physics | None = None, offscreen=None, path: Path = SCENE_XML):
    """models/scene.xml (the paper's robot in hand-written MJCF, for MuJoCo's own viewer)
    with `robot`'s parameters: tests/test_model.py checks that it steps bitwise as the
    generated model of cddr4.toml, which every run and video uses."""
    robot = as_physics(robot or RobotConfig())
    return _compiled(apply_robot(load_spec(path), robot, (0.0, 0.0)), offscreen)


def _compiled(spec, offscreen):
    if offscreen is not None:
        g = spec.visual.global_
        g.offwidth, g.offheight = max(g.offwidth, int(offscreen[0])), max(g.offheight, int(offscreen[1]))
    return spec.compile()


def _look_at(eye, target, up=(0.0, 0.0, 1.0)) -> list[float]:
    """A camera's xyaxes looking from `eye` at `target` (MuJoCo cameras look along −z)."""

    f = np.asarray(target, dtype=float) - np.asarray(eye, dtype=float)
    f /= np.linalg.norm(f)
    x = np.cross(f, up)
    x /= np.linalg.norm(x)
    y = np.cross(x, f)
    return [*x.tolist(), *y.tolist()]


def robot_spec(robot: RobotConfig | Physics, start=None):
    """The MJCF of any robot file, generated with MjSpec: anchor sites, a frame, the platform
    body (its joints for the motion, mass and inertia, attachment sites), one spatial tendon
    and one winch (velocity servo, or intvelocity) per cable, force sensors, a floor, a
    light and cameras fitted to the frame ("top" straight down; "view", spatial robots, from
    the side). `start`: the pose the elastic cables' rest lengths refer to."""
    robot = as_physics(robot)

    geo = robot.plant_geometry
    A, B = geo.A, geo.B
    lo, hi = A.min(axis=0), A.max(axis=0)
    if not geo.planar:  # the box the platform moves in: the anchors' and the robot's bounds
        lo, hi = np.minimum(lo, geo.bounds[0]), np.maximum(hi, geo.bounds[1])
    centre = (lo + hi) / 2
    size = float(np.max(hi[:2] - lo[:2]))
    r = 0.012 * size / 0.7  # the paper robot's sizes, scaled to the frame
    spec = mujoco.MjSpec()
    spec.modelname = geo.name
    spec.compiler.degree = False
    spec.option.timestep = robot.physics_step
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{robot.integrator.upper()}")
    spec.option.gravity = list(geo.gravity)
    spec.visual.quality.offsamples = 0
    spec.visual.quality.shadowsize = 0
    spec.visual.global_.offwidth, spec.visual.global_.offheight = 1280, 960
    spec.visual.headlight.diffuse = [0.4, 0.4, 0.4]
    spec.visual.headlight.ambient = [0.3, 0.3, 0.3]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                     rgb1=[0.98, 0.98, 0.97], rgb2=[0.85, 0.87, 0.9], width=64, height=64)
    spec.stat.center = centre.tolist()
    spec.stat.extent = size
    w = spec.worldbody
    floor_z = (lo[2] - 0.05 * size) if not geo.planar else -0.03 * size / 0.7
    w.add_light(name="top", pos=[centre[0], centre[1], hi[2] + 2 * size], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                castshadow=False, diffuse=[0.3, 0.3, 0.3], specular=[0, 0, 0])
    w.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1.5 * size, 1.5 * size, 0.1 * size],
               pos=[centre[0], centre[1], floor_z], rgba=[0.94, 0.94, 0.92, 1], contype=0, conaffinity=0)
    for i, a in enumerate(A, start=1):
        w.add_site(name=f"anchor_{i}", pos=a.tolist(), size=[r, r, r], rgba=[0.75, 0.15, 0.15, 1],
                   type=mujoco.mjtGeom.mjGEOM_SPHERE, group=2)
    frame = {"rgba": [0.45, 0.45, 0.5, 1], "contype": 0, "conaffinity": 0, "group": 2,
             "type": mujoco.mjtGeom.mjGEOM_CAPSULE, "size": [r / 3, 0, 0]}
    if geo.planar:  # the polygon through the anchors, by angle about their centre
        order = np.argsort(np.arctan2(A[:, 1] - centre[1], A[:, 0] - centre[0]))
        for k, (i, j) in enumerate(zip(order, np.roll(order, -1)), start=1):
            if np.linalg.norm(A[i] - A[j]) > 1e-9:
                w.add_geom(name=f"frame_{k}", fromto=[*A[i], *A[j]], **frame)
    else:  # the anchors' box: its 12 edges
        c = [np.array([x, y, z]) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
        k = 0
        for i in range(8):
            for j in range(i + 1, 8):
                if int(np.sum(np.abs(c[i] - c[j]) > 1e-9)) == 1:
                    k += 1
                    w.add_geom(name=f"frame_{k}", fromto=[*c[i], *c[j]], **frame)
    body = w.add_body(name="platform")
    axes = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1]}
    if geo.motion == "spatial_rigid":
        body.add_freejoint(name="pose")
    else:
        for c_ in geo.coords[: geo.npos]:
            body.add_joint(name=c_, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axes[c_])
        if geo.motion == "planar_rigid":
            body.add_joint(name="theta", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    body.explicitinertial = True
    body.mass = geo.mass
    if geo.rigid:
        body.ipos = list(geo.com)
        if len(geo.inertia) == 6:  # with products of inertia: MuJoCo's fullinertia (xx, yy, zz, xy, xz, yz)
            body.fullinertia = list(geo.inertia)
        else:
            body.inertia = list(geo.inertia) * 3 if len(geo.inertia) == 1 else list(geo.inertia)
    else:
        body.inertia = [0.4 * geo.mass * r * r] * 3
    vis = {"contype": 0, "conaffinity": 0, "group": 1, "rgba": [0.1, 0.35, 0.8, 1], "mass": 0.0}
    if geo.rigid:
        half = np.maximum(np.abs(B).max(axis=0), r)
        if geo.planar:
            half[2] = r
        body.add_geom(name="platform", type=mujoco.mjtGeom.mjGEOM_BOX, size=np.maximum(half, 2 * r).tolist(), **vis)
    else:
        body.add_geom(name="platform", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[1.25 * r, 0, 0], **vis)
    for i, b in enumerate(B, start=1):
        body.add_site(name=f"attach_{i}", pos=b.tolist(), size=[r / 3, r / 3, r / 3], group=3)
    p0 = np.asarray(geo.home if start is None else start, dtype=float)
    lengths = geo.lengths(p0)
    kp = cable_stiffness(robot, lengths)
    drums = has_drums(robot)
    if drums:  # each drum a body of its own, sliding on a line out of the frame (see add_drum)
        reach = 2.0 * float(np.linalg.norm(hi - lo)) + 1.0  # longer than any cable the frame holds
        mid = (A.min(axis=0) + A.max(axis=0)) / 2
    if robot.sag:  # cables with mass: chains of segments (add_cables), on drums where the winches are torque's
        add_cables(spec, robot, geo, lengths, p0, r, body, (mid, reach) if drums else None)
    for i in range(1, geo.n + 1) if not robot.sag else ():
        t = spec.add_tendon(name=f"cable_{i}", width=r / 4, rgba=[0.9, 0.55, 0.1, 1])
        if drums:
            add_drum(spec, i, A[i - 1], mid, reach, robot, r)
            t.wrap_site(f"spool_{i}")
        if geo.pulleys and geo.pulleys[i - 1][0] > 0:  # over a caster pulley (add_pulley)
            add_pulley(spec, t, i, geo, p0, robot, r)
        else:
            t.wrap_site(f"anchor_{i}")
        t.wrap_site(f"attach_{i}")
        if drums:
            # the cable: at most its length, spool to platform (a tendon limit: it pulls, never pushes)
            t.limited = True
            t.range = [0.0, reach + float(lengths[i - 1])]
            t.solref_limit = [2.0 * robot.physics_step, 1.0]
            t.solimp_limit = [0.9999, 0.9999, 0.001, 0.5, 2.0]
            act = spec.add_actuator(name=f"winch_{i}", target=f"drum_{i}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_velocity(kv=robot.kv)
            act.forcelimited = True
            act.forcerange = [0.0, robot.force_limit]  # the motor reels in: a pull
            continue
        if robot.winch_armature or robot.winch_friction or robot.winch_damping:
            t.armature = robot.winch_armature
            t.frictionloss = robot.winch_friction
            t.damping = [robot.winch_damping, 0.0, 0.0]
        act = spec.add_actuator(name=f"winch_{i}", target=f"cable_{i}", trntype=mujoco.mjtTrn.mjTRN_TENDON)
        if robot.winch == "intvelocity":
            act.set_to_intvelocity(kp=kp[i - 1], kv=robot.kv)
            act.actlimited = True
            act.actrange = [0.0, 4.0 * float(lengths.max()) + 1.0]
        else:
            act.set_to_velocity(kv=robot.kv)
        act.forcelimited = True
        act.forcerange = [-robot.force_limit, 0.0]
    for i in range(1, geo.n + 1):
        if robot.sag:  # the winch end's segment, and the platform end's
            spec.add_sensor(name=f"force_{i}", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                            objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=f"winch_{i}")
            continue
        if drums:  # the cable's own tension: the force of its limit
            spec.add_sensor(name=f"force_{i}", type=mujoco.mjtSensor.mjSENS_TENDONLIMITFRC,
                            objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=f"cable_{i}")
        else:
            spec.add_sensor(name=f"force_{i}", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                            objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=f"winch_{i}")
    if robot.sag:
        for i in range(1, geo.n + 1):
            spec.add_sensor(name=f"pforce_{i}", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                            objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=f"winch_{i}_{robot.cable_segments}")
        for i in range(1, geo.n + 1):  # the winch's damping on the chord
            spec.add_sensor(name=f"dforce_{i}", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                            objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=f"damper_{i}")
    fovy = 30.0
    if geo.planar:  # models/scene.xml's framing of the paper's frame (0.35 m: 1.9 m up, 0.06 m north), scaled
        s = max((hi[1] - lo[1]) / 2, 0.75 * (hi[0] - lo[0]) / 2) / 0.35
        w.add_camera(name="top", pos=[centre[0], centre[1] + 0.06 * s, 1.9 * s], xyaxes=[1, 0, 0, 0, 1, 0], fovy=fovy)
    else:
        rad = 0.5 * float(np.linalg.norm(hi - lo))
        eye = centre + np.array([0.55, -1.0, 0.55]) / np.linalg.norm([0.55, -1.0, 0.55]) * 1.1 * rad / np.sin(
            np.radians(fovy / 2))
        w.add_camera(name="view", pos=eye.tolist(), xyaxes=_look_at(eye, centre), fovy=fovy)
        h = 1.15 * max(hi[0] - lo[0], hi[1] - lo[1]) / 2 / np.tan(np.radians(fovy / 2))
        w.add_camera(name="top", pos=[centre[0], centre[1], hi[2] + h], xyaxes=[1, 0, 0, 0, 1, 0], fovy=fovy)
    return spec


def has_drums(robot: RobotConfig | Physics) -> bool:
    """Torque winches with a drive inertia, or on cables with mass: each drum a body of its
    own, whose inertia reaches the platform only through a taut cable (massless cables
    without a drive inertia: a torque winch is a force on the cable, as before)."""
    robot = as_physics(robot)
    return robot.winch == "torque" and (robot.winch_armature > 0 or robot.sag)


def add_drum(spec, i: int, anchor, mid, reach: float, robot, r: float, mass: float | None = None) -> None:
    """Drum i: a body on a slide joint along the line from the frame's middle out through
    anchor i, `reach` beyond it, whose coordinate u is the cable reeled in (u̇ = −l̇ while
    the cable is taut). Its mass is the drive's inertia at the cable (gravity compensated:
    the drum is not hanging), its joint carries the drive's viscous damping and dry friction,
    and the cable runs from its spool site over the anchor to the platform. The motor turns
    the drum: a force along u, 0 to the force limit."""
    e = np.asarray(anchor, dtype=float) - mid
    e = e / np.linalg.norm(e) if np.linalg.norm(e) > 1e-9 else np.array([0.0, 0.0, 1.0])
    body = spec.worldbody.add_body(name=f"drum_{i}", pos=(np.asarray(anchor, dtype=float) + reach * e).tolist())
    body.gravcomp = 1.0
    body.explicitinertial = True
    body.mass = robot.winch_armature if mass is None else mass
    body.inertia = [body.mass * r * r] * 3
    body.add_joint(name=f"drum_{i}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=e.tolist(),
                   damping=robot.winch_damping, frictionloss=robot.winch_friction)
    body.add_site(name=f"spool_{i}", pos=[0.0, 0.0, 0.0], size=[r / 3] * 3, group=4)


ENTRY = 0.1  # m: the incoming cable's straight run into the wheel, along its axis (a constant in MuJoCo's length)


def add_pulley(spec, tendon, i: int, geo, p0, robot, r: float) -> None:
    """Cable i over a caster pulley (model.pulleys): a fork fork_i at the fixed point A, a
    mocap body that the plant turns about the axis u so that the wheel's plane holds the
    attachment point (at every physics step, from the platform's pose and twist at each
    sample's start: PhysicsPlant._turn_forks), carrying the wheel wheel_i (a cylinder of the
    pulley's radius, its centre r e from A, e across u toward the attachment at p0) and a
    side site above the wheel's arc, so that the tendon runs from entry_i (ENTRY m up the
    incoming cable, at A − ENTRY·u) over the wheel and leaves it tangentially to the
    attachment. The fork is kinematic, an ideal swivel (no inertia, no friction, as CASPR's
    and WireLib's models have it): MuJoCo's wrap is an infinite cylinder, on which a fork
    free to turn would let the cable shorten by slipping along the wheel's axis (the aligned
    wheel is a maximum of its length, 0.38 mm down at 0.1 rad on CAROCA), where a real
    wheel's groove holds it. MuJoCo's tendon length is ENTRY plus the cable's length from A
    (r β + l_f); a fork's lag δ costs O(δ²)."""
    rad, u = geo.pulleys[i - 1][0], np.asarray(geo.pulleys[i - 1][1:], dtype=float)
    A = geo.A[i - 1]
    B = geo.attachment_points(np.asarray(p0, dtype=float))[i - 1]
    _, wrapped, C = pulleys.wrap(A[None], u[None], np.array([rad]), B[None])
    e = (C[0] - A) / rad
    normal = np.cross(u, e)
    beta = float(wrapped[0]) / rad
    mid = np.pi - beta / 2  # the arc's middle, in (e, u) about the centre
    spec.worldbody.add_site(name=f"entry_{i}", pos=(A - ENTRY * u).tolist(), size=[r / 3] * 3, group=4)
    fork = spec.worldbody.add_body(name=f"fork_{i}", pos=A.tolist(), mocap=True)
    z = np.array([0.0, 0.0, 1.0])  # the cylinder's axis: the wheel's normal
    axis = np.cross(z, normal)
    ang = float(np.arctan2(np.linalg.norm(axis), z @ normal))
    rv = axis / np.linalg.norm(axis) * ang if np.linalg.norm(axis) > 1e-12 else (np.zeros(3) if ang < 1 else
                                                                                   np.array([np.pi, 0.0, 0.0]))
    fork.add_geom(name=f"wheel_{i}", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[rad, rad / 4, 0.0],
                  pos=(rad * e).tolist(), quat=rotvec_to_quat(rv).tolist(), contype=0, conaffinity=0, group=1,
                  rgba=[0.55, 0.55, 0.6, 1.0])
    side = rad * e + 2 * rad * (np.cos(mid) * e + np.sin(mid) * u)
    fork.add_site(name=f"side_{i}", pos=side.tolist(), size=[r / 4] * 3, group=4)
    tendon.wrap_site(f"entry_{i}")
    tendon.wrap_geom(f"wheel_{i}", f"side_{i}")


def fork_quats(geo, e0, pose, twist, times) -> np.ndarray:
    """The caster pulleys' fork orientations (len(times), n_pulleys, 4), quaternions w x y z
    about each axis u from its wheel's direction e0 (n_pulleys, 3) at the build pose, so that
    each wheel's plane holds its attachment point B + Ḃ t at the times t (s) from `pose`
    moving at `twist` (the world-frame twist; a rigid platform: Ḃ = v + ω × R b)."""
    idx = [i for i, p in enumerate(geo.pulleys) if p[0] > 0]
    u = np.asarray([geo.pulleys[i][1:] for i in idx], dtype=float)
    A = geo.A[idx]
    pose, twist = np.asarray(pose, dtype=float), np.asarray(twist, dtype=float)
    B = geo.attachment_points(pose)[idx]
    Bd = np.broadcast_to(twist[:3], B.shape).copy()
    if geo.rigid:  # pulleys are on spatial robots (robot._pulley): ω is the twist's last three
        Bd += np.cross(twist[3:6], geo.rotated_attachments(pose)[idx])
    Bt = B[None] + np.asarray(times, dtype=float)[:, None, None] * Bd[None]
    d = Bt - A
    perp = d - (d * u).sum(-1, keepdims=True) * u
    gam = np.arctan2((np.cross(e0, perp) * u).sum(-1), (e0 * perp).sum(-1))
    return np.concatenate([np.cos(gam / 2)[..., None], np.sin(gam / 2)[..., None] * u], axis=-1)


def add_cables(spec, robot, geo, lengths, p0, r: float, platform, drums=None) -> None:
    """Cables with mass (robot.sag): cable i is N = cable_segments segments, spatial tendons
    cable_i, cable_i_2 … cable_i_N between the anchor, N − 1 point masses node_i_j (slide
    joints along the robot's position coordinates, gravity acting) and the attachment, hung
    on the elastic catenaries whose platform ends pull the tensions T that
    holds p0 (Physics.hung, as the plant's reset hangs them). Each segment is an intvelocity
    actuator winch_i[_j]: its activation is its unstretched length, its force
    k (act − length) − c l̇ with k = EA/l_s, a pull only (winch_i, the winch end's, within the
    force limit). The winch pays out every segment alike (ctrl L̇/N each), so the nodes stay
    evenly spread along the cable while its length changes; a node weighs μ l_s with
    l_s = L0/N of the cable as hung: the node masses and k stay while the cable is reeled (a
    stated approximation: a length change of ΔL changes the cable's true mass and EA/L0 by
    ΔL/L0). The platform carries half a segment of each cable.
    Damping, as damping ratios ζ = cable_damping of the cable's first modes: axial,
    stiffness-proportional, c = 2ζ k/ω_a with ω_a = (π/L0)√(EA/μ) (the fixed-fixed cable's
    first axial mode; a higher mode's ratio grows as its frequency); transverse, on each
    node's joints, 2ζ m ω_t with ω_t = (π/L0)√(T/μ) (the first string mode; a higher mode's
    ratio falls as its frequency); and the first axial mode of the cable carrying the
    platform, its share M/n bouncing on k = EA/L0, c_p = 2ζ√(k M/n). The winch's servo acts
    as on a massless cable, on the chord from anchor to attachment (tendon chord_i, not
    drawn): damper_i, a velocity servo (kv + c_p)(L̇ − ċ) between the payout L̇ and the
    chord's rate ċ, a pull only, so the platform keeps its servo time constant m/kv while
    the chain carries the load (at rest the servo pulls nothing: the statics are the
    chain's). On the first segment alone kv would need steps below m_node/kv. Actuators run
    segment by segment, winch_1 … winch_n first, then damper_1 … damper_n.
    Torque winches (`drums` = (the frame's middle, reach): add_drum): the winch is drum_i, a
    body carrying the drive's inertia and the cable's half segment at the winch end, turned by
    its motor motor_i (a velocity servo kv, or in tension the commanded pull: the first
    actuators, motor_1 … motor_n); the first segment runs from the drum's spool over the
    anchor, so the drum reels the cable and a slack cable lets it go. Its activation holds
    the spool's run too (reach at the start); the plant moves unstretched length between the
    first segment and the others at every sample so that they stay L0/N each while the drum
    reels (PhysicsPlant._remesh). The stretch damper acts between the drum and the platform
    (chord_i from the spool: its rate is ċ − L̇), c_p alone (the drive's kv is the motor's)."""
    N, zeta = robot.cable_segments, robot.cable_damping
    mus, EAs = robot.densities, robot.eas  # each cable's own
    A, B = geo.A, geo.attachment_points(np.asarray(p0, dtype=float))
    axes = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1]}
    coords = ("x", "y") if geo.planar else ("x", "y", "z")
    try:  # as the plant's reset hangs them (else at the weight's share, and the reset says why not)
        st = robot.hung(p0)
        hung = [(float(st.platform_tension[i]), float(st.L0[i]), pts[1:-1])
                for i, pts in enumerate(st.shapes(geo, np.asarray(p0, dtype=float), N + 1))]
    except ConfigError:
        t_ref = cable_reference_tension(robot)
        hung = [(t_ref, *catenary.hang(A[i], B[i], geo.gravity, t_ref, float(mus[i]), float(EAs[i]), N))
                for i in range(geo.n)]
    segs = []
    for i in range(1, geo.n + 1):
        t_ref, L, nodes = hung[i - 1]
        mu, EA = float(mus[i - 1]), float(EAs[i - 1])
        seg = L / N
        m = mu * seg
        if drums is not None:  # its drum and motor (the motors are the first actuators: the segments' come after)
            add_drum(spec, i, A[i - 1], *drums, robot, r, mass=robot.winch_armature + 0.5 * m)
            act = spec.add_actuator(name=f"motor_{i}", target=f"drum_{i}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_velocity(kv=robot.kv)
            act.forcelimited = True
            act.forcerange = [0.0, robot.force_limit]  # the motor reels in: a pull
        w_t = np.pi / L * np.sqrt(t_ref / mu)
        w_a = np.pi / L * np.sqrt(EA / mu)
        for j, pos in enumerate(nodes, start=1):
            node = spec.worldbody.add_body(name=f"node_{i}_{j}", pos=pos.tolist())
            node.explicitinertial = True
            node.mass = m
            node.inertia = [m * r * r * 1e-2] * 3
            for c in coords:
                node.add_joint(name=f"node_{i}_{j}_{c}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axes[c],
                               damping=2 * zeta * m * w_t)
            node.add_site(name=f"node_{i}_{j}", pos=[0, 0, 0], size=[r / 4] * 3, group=4)
        segs.append((seg, 2 * zeta * (EA / seg) / w_a, EA))
        platform.mass = platform.mass + 0.5 * m
        sites = [f"anchor_{i}"] + [f"node_{i}_{j}" for j in range(1, N)] + [f"attach_{i}"]
        for j in range(1, N + 1):
            t = spec.add_tendon(name=f"cable_{i}" if j == 1 else f"cable_{i}_{j}", width=r / 4,
                                rgba=[0.9, 0.55, 0.1, 1])
            if j == 1 and drums is not None:
                t.wrap_site(f"spool_{i}")
            t.wrap_site(sites[j - 1])
            t.wrap_site(sites[j])
        chord = spec.add_tendon(name=f"chord_{i}", width=r / 8, rgba=[0.0, 0.0, 0.0, 0.0])
        if drums is not None:
            chord.wrap_site(f"spool_{i}")
        chord.wrap_site(f"anchor_{i}")
        chord.wrap_site(f"attach_{i}")
    for j in range(1, N + 1):
        for i in range(1, geo.n + 1):
            seg, c, EA = segs[i - 1]
            act = spec.add_actuator(name=f"winch_{i}" if j == 1 else f"winch_{i}_{j}",
                                    target=f"cable_{i}" if j == 1 else f"cable_{i}_{j}",
                                    trntype=mujoco.mjtTrn.mjTRN_TENDON)
            act.set_to_intvelocity(kp=EA / seg, kv=c)
            act.actlimited = True
            act.actrange = [0.0, 4.0 * seg + 1.0 + (2.0 * drums[1] if j == 1 and drums is not None else 0.0)]
            act.forcelimited = True
            # the winch's force limit on its end's segment (a drum's is its motor's)
            act.forcerange = [-(robot.force_limit if j == 1 and drums is None else 1e3 * robot.force_limit), 0.0]
    for i in range(1, geo.n + 1):  # the cable's stretch damping: its chord's rate against the payout, a pull only
        seg, _, EA = segs[i - 1]
        k = EA / (seg * N)
        act = spec.add_actuator(name=f"damper_{i}", target=f"chord_{i}", trntype=mujoco.mjtTrn.mjTRN_TENDON)
        act.set_to_velocity(kv=(0.0 if drums is not None else robot.kv) + 2 * zeta * np.sqrt(k * geo.mass / geo.n))
        act.forcelimited = True
        act.forcerange = [-robot.force_limit, 0.0]


def cable_reference_tension(robot) -> float:
    """The tension a cable with mass is hung with where the plant sets none (no pretension):
    its share of the weight, N (at least 1 mN)."""
    geo = robot.geometry
    return max(robot.pretension, geo.mass * float(np.linalg.norm(geo.gravity)) / geo.n, 1e-3)


def pose_to_qpos(geo, pose):
    """MuJoCo's qpos of the generated model for a pose (a free joint: position, quaternion)."""

    pose = np.asarray(pose, dtype=float)
    if geo.motion == "spatial_rigid":
        return np.concatenate([pose[..., :3], rotvec_to_quat(pose[..., 3:6])], axis=-1)
    return pose
