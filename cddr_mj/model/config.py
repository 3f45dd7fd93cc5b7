"""Every configuration of a run, as frozen dataclasses split by component: the reference
(scenario), the robot and its model, the timing of the controller, each controller's own
parameters, each plant's own options, and the output. The defaults live here (and, for a
part's own parameters, in that part's `Params`) and only there; `option(...)` names the
command-line flag of a field, so the CLI is derived from these classes."""

from __future__ import annotations

import json
import dataclasses as dc
import math
from pathlib import Path
import dataclasses
from dataclasses import dataclass, field, fields
from typing import Any, Callable

import numpy as np

from cddr_mj.core.errors import ConfigError, check_number
from cddr_mj.core.paperdata import PAPER_ANCHORS  # Table 2 (its home: the paper's data)
from cddr_mj.core import registry
from cddr_mj.model.robot import (CABLE_DAMPING, CABLE_SEGMENTS, DEFAULT_ROBOT, Drive, check_geometry, default_bounds,
                                 load_robot, robot_of_copy)
from cddr_mj.model import catenary, sag
from cddr_mj.model.tension import METHODS

__all__ = ["ConfigError", "RobotConfig", "PhysicsParams", "Physics", "TimingConfig", "ScenarioConfig", "VideoConfig", "OutputConfig",
           "RunConfig", "PAPER_ANCHORS", "option", "pair", "points"]

DEFAULT_CONTROLLERS: tuple[str, ...] = ("pi", "smc", "fuzzy_smc")
DEFAULT_PLANTS: tuple[str, ...] = ("kinematic", "physics")
DEFAULT_SCENARIO = "square"
PLANES = ("horizontal", "vertical")
TENSION_METHODS = METHODS  # tension.py is their home
WINCHES = ("velocity", "intvelocity", "torque")
INTEGRATORS = ("RK4", "implicit", "implicitfast")
PROFILES = ("linear", "quintic", "scurve")  # how a reference moves along its segments (references.Profiled)
# The physics step that resolves the winch servos, as a fraction of their time constant
# m/kv (python -m cddr_mj.bench convergence, README "Converged physics"): the servo damping
# kv·JᵀJ/m has its fastest rate at most n·kv/m (JᵀJ's trace is n for unit rows), RK4 is
# stable on the real axis to h·rate = 2.785, and at h = m/kv it measured +1.9 % at kv 130 and
# +14 % at kv 200 (20 s step, PI): RK4 steps at most 2/n of m/kv (0.5 m/kv for four cables,
# 72 % of its stability bound; ΔISE <= 0.002 % at the default). The implicit integrators are
# stable at any step but their error grows with h: implicit −0.34 % at m/kv / 4 and
# implicitfast (which drops the servo damping's cross terms on the two slide joints)
# +0.76 % at m/kv / 10, so these take m/kv / 4 and m/kv / 16.
SERVO_RESOLUTION = {"RK4": 2.0, "implicit": 0.25, "implicitfast": 1.0 / 16.0}  # RK4: times 1/n


# Cables with mass (mjcf.add_cables): a chain of N equal nodes m = μ l_s on springs k = EA/l_s
# has its highest mode at ω_max = 2√(k/m) = 2ω_s, ω_s = √(EA/μ)/l_s, and its axial damping c
# adds a real rate 4c/m at most. The step keeps h (ω_max + 4c/m) <= 1: a third of RK4's
# stability bound (2.8) and half of semi-implicit Euler's (2). It does not resolve the chain's
# highest modes (they are damped, and carry no load); the low modes that move the platform and
# the statics converge in h (tests/test_cables.py). With ζ = 0.02 and N = 20 (4c/m =
# 8ζNω_s/π ≈ ω_s), h = 1/(3ω_s); Physics.segment_frequency is that sum.
CABLE_STEP = 1.0


def resolving_substeps(timestep: float, time_constant: float, integrator: str, n_cables: int,
                       winch: str = "velocity", mass: float = 0.0, winch_kp: float = 0.0,
                       cable_stiffness: float = 0.0, segment_frequency: float = 0.0) -> int:
    """The physics step rule: the fewest physics steps per record step (`timestep`, s) whose
    step h resolves the servos' time constant m/kv (`time_constant`, s) for the integrator,
    h <= SERVO_RESOLUTION[integrator]·m/kv (RK4: also over the n cables, each a stiff
    servo), and with intvelocity winches 20 steps a period 2π·sqrt(m/k) of their stiffness
    k = max(winch_kp, EA/0.05 m); with cables of mass, h <= CABLE_STEP / `segment_frequency`
    (rad/s: Physics.segment_frequency). A ratio within 1e-12 of a whole
    number rounds down (1 ms over 0.5 ms is 2 steps, not 3)."""
    h = SERVO_RESOLUTION[integrator] * time_constant
    if integrator == "RK4":
        h /= n_cables
    if winch == "intvelocity":
        k = max(winch_kp, cable_stiffness / 0.05)  # EA/L0 with L0 >= 5 cm
        h = min(h, 2 * math.pi * math.sqrt(mass / k) / 20)
    if segment_frequency > 0:  # cables with mass: h (ω_max + rate) <= 1 (CABLE_STEP)
        h = min(h, CABLE_STEP / segment_frequency)
    return max(1, math.ceil(timestep / h * (1 - 1e-12)))


GRAVITY = 9.81  # m/s²


def pair(text: str) -> tuple[float, float]:
    """'X,Y' -> (x, y)."""
    try:
        x, y = (float(v) for v in str(text).replace(",", " ").split())
    except ValueError:
        raise ValueError(f"expected 'X,Y', got {text!r}") from None
    return (x, y)


def coords(text: str) -> tuple[float, ...]:
    """'X,Y[,...]' -> a point in a motion's coordinates: 2, 3 or 6 numbers."""
    try:
        vals = tuple(float(v) for v in str(text).replace(",", " ").split())
    except ValueError:
        vals = ()
    if len(vals) not in (2, 3, 6):
        raise ValueError(f"expected 'X,Y' (or x,y,theta | x,y,z | x,y,z,rx,ry,rz), got {text!r}")
    return vals


def points(text: str) -> tuple[tuple[float, ...], ...]:
    """'X,Y;X,Y;...' -> ((x, y), ...); each point may have 3 or 6 coordinates too."""
    return tuple(coords(p) for p in str(text).split(";") if p.strip())


def option(default, flag: str | None = None, help: str = "", *, parse: Callable | None = None,
           choices: tuple[str, ...] | None = None, negate: bool = False, metavar: str | None = None,
           repeat: bool = False):
    """A dataclass field with the command-line flag that sets it. `negate`: a boolean
    field set False by the flag (e.g. --no-video); `repeat`: the flag may be given several
    times, each value parsed by `parse`, the field a tuple of them."""
    meta = {"flag": flag, "help": help, "parse": parse, "choices": choices, "negate": negate, "metavar": metavar,
            "repeat": repeat}
    return field(default=default, metadata=meta)


def check_choices(obj) -> None:
    """Refuse a field outside the choices its `option` declares (the one place those values
    are written), naming its flag."""
    for f in fields(obj):
        choices = f.metadata.get("choices")
        v = getattr(obj, f.name)
        if choices and v not in choices:
            raise ConfigError(f"{f.metadata.get('flag') or f.name} must be one of {', '.join(choices)}, got {v!r}")


def disturbance(text: str) -> tuple[float, float, float, float]:
    """'T0,DURATION,FX,FY' -> a push of (FX, FY) N on the effector from T0 for DURATION s."""
    try:
        vals = tuple(float(v) for v in str(text).replace(",", " ").split())
    except ValueError:
        vals = ()
    if len(vals) != 4:
        raise ValueError(f"expected T0,DURATION,FX,FY (s, s, N, N), got {text!r}")
    return vals


def _json_offsets(text: str) -> tuple:
    """'[[dx, dy], ...]' -> ((dx, dy), ...)."""

    try:
        v = json.loads(text)
        out = tuple(tuple(float(x) for x in o) for o in v)
    except (ValueError, TypeError, RecursionError):
        raise ValueError(f"expected a JSON list of [dx, dy] (or [dx, dy, dz]) per anchor, got {text!r}") from None
    return out


@dataclass(frozen=True)
class RobotConfig:
    """The robot: which one (a library name or a file), where its anchors are (the ones the
    controller knows, and the plant's offsets from them), the effector's mass, the plane of
    the paper's robot, and the record grid's step both plants step on. The physics plant's
    own options (winches, cables, integrator, tension band) are its Params, PhysicsParams."""

    # the robot: "cddr4" (the paper's, models/cddr4.xml), another library robot or a robot
    # file; the fields left None take the robot's own values (its file's)
    name: str = option("cddr4", "--robot", "the robot: a library name (models/robots: cddr4, kntu, tri3, suspended4, "
                       "ipanema1; the field's caspr_* and wirex_*: python -m cddr_mj.robots list), a robot file "
                       "FILE.toml, caspr:PATH[#SET] or wirex:FILE.wcrfx", metavar="NAME|FILE.toml")
    anchors: tuple | None = None  # cddr4: the paper's Table 2, (x, y) pairs; other robots: their file's (x, y, z)
    mass: float | None = option(None, "--mass", "effector (platform) mass, kg (default: the robot's; cddr4 0.1)",
                                parse=float, metavar="MASS")
    timestep: float = option(0.001, "--timestep", "record step, s: the dense grid both plants are read on (the "
                             "physics plant steps it in --substeps)")
    anchor_margin: float = 0.02  # m, refuse points closer than this to an anchor
    plane: str = option("horizontal", "--plane", "horizontal, or vertical: gravity 9.81 m/s² along -y in the robot's plane",
                        choices=PLANES)
    # m: where the plant's anchors really are, relative to `anchors` (which the controller
    # uses); four (dx, dy) pairs (any robot: n offsets of its anchors' dimension), or () for none
    anchor_offsets: tuple = option((), "--anchor-offsets", "where the plant's anchors really are, relative to the "
                                   "ones the controller knows: a JSON list of (dx, dy[, dz]) per anchor, m",
                                   parse=_json_offsets, metavar="'[[DX,DY],...]'")

    def __post_init__(self) -> None:

        rob = load_robot(self.name)
        if self.anchors is None:
            object.__setattr__(self, "anchors", tuple(tuple(a[: 2 if rob.planar else 3]) for a in rob.anchors))
        if self.mass is None:
            object.__setattr__(self, "mass", rob.mass)
        dim = 2 if rob.planar else 3
        object.__setattr__(self, "anchors", tuple(tuple(a) for a in self.anchors))
        if len(self.anchors) != rob.n or any(len(a) != dim for a in self.anchors):
            raise ConfigError(f"anchors must be {rob.n} ({', '.join('xyz'[:dim])}) tuples for robot {rob.name}")
        for i, a in enumerate(self.anchors):
            for v in a:
                check_number(f"anchor_{i + 1} coordinate", v)
        if self.plane != "horizontal" and (not rob.planar or any(rob.gravity)):
            raise ConfigError(f"--plane vertical turns a planar robot without gravity upright; robot {rob.name} "
                              f"has its gravity in its file ({', '.join(f'{v:g}' for v in rob.gravity)} m/s²)")
        check_number("mass", self.mass, positive=True)
        check_number("timestep", self.timestep, positive=True)
        check_number("anchor_margin", self.anchor_margin, nonnegative=True)
        if self.anchor_offsets and (len(self.anchor_offsets) != rob.n or any(len(o) != dim for o in self.anchor_offsets)):
            raise ConfigError(f"anchor_offsets must be {rob.n} ({', '.join('xyz'[:dim])}) offsets for robot {rob.name}")
        for o in self.anchor_offsets:
            for v in o:
                check_number("anchor offset", v)
        if self.anchor_offsets:  # the plant's anchor errors: within the frame's own size
            A = np.asarray(self.anchors, dtype=float)
            span = float(np.linalg.norm(A.max(axis=0) - A.min(axis=0)))
            big = max(max(abs(float(v)) for v in o) for o in self.anchor_offsets)
            if not big <= span:
                raise ConfigError(f"--anchor-offsets: an offset of {big:.3g} m in one coordinate exceeds the frame's own size "
                                  f"({span:.3g} m, its anchors' diagonal): the offsets are the plant's anchor errors, m")
        check_choices(self)  # --plane
        if self.anchors != tuple(tuple(a[:dim]) for a in rob.anchors):
            check_geometry(self.geometry, f"robot {rob.name}: anchors {list(map(list, self.anchors))}")
        if self.anchor_offsets:
            check_geometry(self.plant_geometry, f"robot {rob.name}: --anchor-offsets (the plant's anchors "
                           f"{[[round(v, 6) for v in a] for a in self.plant_anchors]})")

    @property
    def plant_anchors(self) -> tuple[tuple[float, ...], ...]:
        """The anchors the plant has: nominal plus the offsets the controller does not know."""
        if not self.anchor_offsets:
            return self.anchors
        return tuple(tuple(x + d for x, d in zip(a, o)) for a, o in zip(self.anchors, self.anchor_offsets))

    @property
    def geometry(self):
        """The robot the controller knows (robot.Robot): its file with these anchors, mass,
        its file's tension band and, for the paper's robot, the plane's gravity."""
        return self.geometry_with(self.anchors)

    @property
    def plant_geometry(self):
        """The robot the plant is: the nominal one with the anchor offsets applied."""
        return self.geometry_with(self.plant_anchors)

    def geometry_with(self, anchors, band: tuple[float, float] | None = None):
        """The robot file with these anchors, this mass and gravity, and a tension band
        (t_min, t_max) in N (None: the file's)."""
        rob = load_robot(self.name)
        a3 = tuple(tuple(a) + (0.0,) * (3 - len(a)) for a in anchors)
        g = (0.0, -GRAVITY, 0.0) if self.plane == "vertical" else rob.gravity
        bounds = rob.bounds if rob.bounds_given else default_bounds(a3, rob.npos)
        t_min, t_max = band if band is not None else (rob.t_min, rob.t_max)
        return dc.replace(rob, anchors=a3, mass=self.mass, t_min=t_min, t_max=t_max, gravity=g, bounds=bounds)

    @property
    def gravity(self) -> tuple[float, float]:
        """In-plane gravity, m/s²."""
        return (0.0, -GRAVITY) if self.plane == "vertical" else (0.0, 0.0)


@dataclass(frozen=True)
class PhysicsParams:
    """The physics plant's own parameters (PhysicsPlant.Params; `--set physics.kv=200` or
    the flags below): the winches, the cables, MuJoCo's integrator and the tension band its
    feed-forward keeps. None: the robot's own value (its file's). `resolve(robot)` gives
    the values a robot runs with."""

    kv: float | None = option(None, "--kv", "winch velocity-servo gain, N/(m/s) (default: the robot's; cddr4 100)",
                              parse=float, metavar="KV")
    force_limit: float | None = option(None, "--force-limit", "largest winch pull, N (default: the robot's t_max; "
                                       "cddr4 50)", parse=float, metavar="FORCE_LIMIT")
    integrator: str = option("RK4", "--integrator", "MuJoCo's integrator of the physics plant (it steps "
                             "--timestep / physics_substeps, chosen to resolve the servos' time constant m/kv)",
                             choices=INTEGRATORS)
    substeps: int = option(0, "--substeps", "physics steps per --timestep (0: the fewest that resolve the servos' "
                           "time constant m/kv; more is allowed, fewer is refused)")
    # t_min: CASPR's point-mass example holds 5 kg within [5, 50] N; scaled to this 0.1 kg
    # tabletop effector, 0.5 N (the [0.5, 50] N band of a 0.2 kg tabletop robot)
    pretension: float | None = option(None, "--pretension", "t_min, N: the least tension the distribution keeps in "
                                      "every cable (0: pure velocity servos, version 0.1's plant; default: the robot's "
                                      "t_min, cddr4 0.5)", parse=float, metavar="T_MIN")
    t_max: float | None = option(None, "--t-max", "t_max, N: the most the distribution asks of a cable (<= "
                                 "--force-limit; default: the robot's, cddr4 50)", parse=float, metavar="T_MAX")
    tension_method: str = option("closed_form", "--tension-method", "tension distribution", choices=TENSION_METHODS)
    winch: str = option("velocity", "--winch", "velocity servo on the cable rate; intvelocity: the rate integrated "
                        "into a length setpoint held by a stiffness; torque: a force source on the cable, its drive's "
                        "inertia, damping and friction (the robot file's [winch]) acting, commanded in tension by a "
                        "model-based controller or through the drive's velocity loop (gain --kv) by a rate controller",
                        choices=WINCHES)
    winch_kp: float = option(2000.0, "--winch-kp", "intvelocity winch stiffness, N/m (when --cable-stiffness is 0)")
    cable_stiffness: float = option(0.0, "--cable-stiffness", "EA, N: elastic cables of stiffness EA/L0 "
                                    "(with --winch intvelocity; 0: the winch stiffness alone)")
    winch_armature: float | None = option(None, "--winch-armature", "winch inertia seen at the cable, J·(G/r)², kg, as "
                                          "tendon armature (default: --winch torque, the robot file's [winch]; else 0)",
                                          parse=float, metavar="KG")
    winch_friction: float | None = option(None, "--winch-friction", "winch dry friction at the cable, c·G/r, N, as tendon "
                                          "frictionloss (default: as --winch-armature)", parse=float, metavar="N")
    winch_damping: float | None = option(None, "--winch-damping", "winch viscous damping at the cable, b·(G/r)², N s/m, "
                                         "as tendon damping (default: as --winch-armature)", parse=float, metavar="NS_M")
    cable_density: float | None = option(None, "--cable-density", "cable mass per length, kg/m: each cable a chain of "
                                         "segments that sags (any winch; default: the robot file's "
                                         "[cable] table, else 0: straight and massless)", parse=float, metavar="KG_M")
    cable_ea: float | None = option(None, "--cable-ea", "a sagging cable's axial stiffness EA, N (default: the robot "
                                    "file's [cable] table)", parse=float, metavar="N")
    cable_segments: int | None = option(None, "--cable-segments", "segments of a sagging cable (default: the robot "
                                        "file's [cable] table, else 20)", parse=int, metavar="N")

    def __post_init__(self) -> None:
        for n in ("kv", "force_limit", "t_max"):
            if getattr(self, n) is not None:
                check_number("--" + n.replace("_", "-"), getattr(self, n), positive=True)
        if self.pretension is not None:
            check_number("--pretension", self.pretension, nonnegative=True)
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) or self.substeps < 0:
            raise ConfigError(f"--substeps must be a whole number >= 0, got {self.substeps!r}")
        check_choices(self)  # --tension-method, --integrator, --winch
        for n in ("winch_kp", "cable_stiffness", "winch_armature", "winch_friction", "winch_damping"):
            if getattr(self, n) is not None:
                check_number("--" + n.replace("_", "-"), getattr(self, n), nonnegative=True)
        for n in ("cable_density", "cable_ea"):
            if getattr(self, n) is not None:
                check_number("--" + n.replace("_", "-"), getattr(self, n), nonnegative=True)
        if self.cable_segments is not None and (isinstance(self.cable_segments, bool) or not isinstance(
                self.cable_segments, int) or self.cable_segments < 2):
            raise ConfigError(f"--cable-segments must be a whole number >= 2, got {self.cable_segments!r}")
        if self.cable_stiffness > 0 and self.winch != "intvelocity":
            raise ConfigError("--cable-stiffness needs --winch intvelocity: the elastic cable is the spring between "
                              "the winch's paid-out length and the cable's length")
        if self.winch == "intvelocity" and self.winch_kp <= 0 and self.cable_stiffness <= 0:
            raise ConfigError("--winch intvelocity needs --winch-kp > 0 or --cable-stiffness > 0")

    def resolve(self, robot: RobotConfig) -> "Physics":
        """These parameters on `robot`, the robot's own values where they are None."""
        rob = load_robot(robot.name)
        # the drive's inertia, damping and friction act on torque winches; a velocity servo is
        # the ideal one of earlier versions unless they are given
        drive = rob.drive if self.winch == "torque" else Drive()
        own = {"kv": rob.kv if rob.kv is not None else 100.0, "force_limit": rob.t_max, "pretension": rob.t_min,
               "t_max": rob.t_max, "winch_armature": drive.armature, "winch_damping": drive.damping,
               "winch_friction": drive.friction}
        vals = {f.name: getattr(self, f.name) for f in fields(self)}
        # a robot file whose band starts at 0 (CASPR's force_min 0) but that hangs under gravity:
        # its cables still hold the weight, with a distribution in [0, t_max] (an explicit
        # --pretension 0 is version 0.1's untensioned plant)
        holds = self.pretension is None and rob.t_min == 0 and any(rob.gravity)
        density, ea, damping, segments, sags = rob.cable or (0.0, 0.0, CABLE_DAMPING, CABLE_SEGMENTS, False)
        # a table with sag = false: the cables stay massless unless --cable-density is given
        on = sags or bool(self.cable_density)
        own.update(cable_density=density if sags else 0.0, cable_ea=ea if on else 0.0,
                   cable_segments=segments if on else CABLE_SEGMENTS)
        # the [[cables]] entries' own density and EA, where the flags set neither for every cable
        per = rob.cable_per if on and self.cable_density is None and self.cable_ea is None else ()
        vals.update({k: v for k, v in own.items() if vals[k] is None})
        return Physics(robot=robot, **vals, holds_weight=holds, cable_damping=damping, cable_per=per)


def as_physics(robot: "RobotConfig | Physics") -> "Physics":
    """A Physics as given, or a RobotConfig with the physics plant's default parameters."""
    return robot if isinstance(robot, Physics) else PhysicsParams().resolve(robot)


@dataclass(frozen=True)
class Physics:
    """A robot with the physics plant's parameters resolved (`PhysicsParams.resolve`): what
    the MJCF builder, the physics plant, the workspace maps and the outputs read. The robot's
    own fields read through: `physics.mass` is `physics.robot.mass`."""

    robot: RobotConfig
    kv: float
    force_limit: float
    integrator: str
    substeps: int
    pretension: float
    t_max: float
    tension_method: str
    winch: str
    winch_kp: float
    cable_stiffness: float
    winch_armature: float
    winch_friction: float
    winch_damping: float
    cable_density: float = 0.0  # kg/m: > 0, cables of cable_segments segments that sag (mjcf.add_cable)
    cable_ea: float = 0.0  # N
    cable_segments: int = CABLE_SEGMENTS
    holds_weight: bool = False  # a band from 0 that still distributes the weight (PhysicsParams.resolve)
    cable_damping: float = CABLE_DAMPING  # the damping ratio of a sagging cable's first modes
    cable_per: tuple = ()  # per cable (density, ea) where the robot file's [[cables]] set their own; () uniform

    def __post_init__(self) -> None:
        if self.pretension > 0 and not self.pretension < self.t_high:
            raise ConfigError(f"--pretension ({self.pretension:g} N) must be below --t-max and --force-limit "
                              f"({self.t_high:g} N)")
        if self.sag:
            if not self.cable_ea > 0:
                raise ConfigError("cables with mass need their axial stiffness: --cable-ea N, or ea in the robot "
                                  "file's [cable] table")
            if not np.all(self.densities > 0) or not np.all(self.eas > 0):
                raise ConfigError("cables with mass need every cable's density and EA > 0 (a [[cables]] entry's own "
                                  "density or ea, or the [cable] table's)")
            if self.winch == "torque" and not self.winch_armature > 0:
                raise ConfigError(f"a torque winch on cables with mass (--cable-density {self.cable_density:g} kg/m) "
                                  "turns a drum: give its drive's inertia at the cable, --winch-armature KG > 0 (or "
                                  "the robot file's [winch] table)")
            if self.cable_stiffness > 0:
                raise ConfigError("--cable-stiffness is the massless cable's EA; a cable with mass takes its EA from "
                                  "--cable-ea (or the robot file's [cable] table): give one of them")
        if self.robot.plane == "vertical" and self.pretension <= 0:
            raise ConfigError("--plane vertical needs --pretension > 0: pure velocity servos cannot hold the effector "
                              "against gravity")
        if self.robot.geometry.pulleys and (self.sag or (self.winch == "torque" and self.winch_armature > 0)):
            raise ConfigError("caster pulleys run with massless cables on velocity, intvelocity and torque winches "
                              "without a drive inertia; " + ("cables with mass" if self.sag else
                                                             "a torque winch's drum (--winch-armature > 0)")
                              + " over a pulley is not modelled yet")
        if self.sag:  # the winches can set cables with mass that hold home (else one line, before the run)
            self.hung(self.plant_geometry.home)

    @classmethod
    def make(cls, **kw) -> "Physics":
        """A robot and its physics parameters from one set of keyword arguments: RobotConfig's
        fields and PhysicsParams' (as version 0.3.0's RobotConfig took them)."""
        own = {f.name for f in fields(PhysicsParams)}
        return PhysicsParams(**{k: v for k, v in kw.items() if k in own}).resolve(
            RobotConfig(**{k: v for k, v in kw.items() if k not in own}))

    def __getattr__(self, name: str):
        if name == "robot" or name.startswith("__"):  # unpickling, copying: no robot yet
            raise AttributeError(name)
        return getattr(self.robot, name)

    @property
    def geometry(self):
        """The robot the feed-forward knows (nominal anchors), with this tension band."""
        return self.robot.geometry_with(self.robot.anchors, (self.pretension, self.t_high))

    @property
    def plant_geometry(self):
        """The robot the plant is (the anchor offsets applied), with this tension band."""
        return self.robot.geometry_with(self.robot.plant_anchors, (self.pretension, self.t_high))

    def hung(self, p0):
        """Cables with mass hung at the pose p0, as the winches set them at the start: the
        unstretched lengths and tensions that hold p0 at rest with sagging cables (sag.hold,
        this band and tension method; the band's floor at least 1e-3 of the weight's share).
        ConfigError where none holds p0."""
        key = tuple(float(v) for v in np.asarray(p0, dtype=float))
        cache = self.__dict__.setdefault("_hung", {})  # one solve per pose: the check, the model and the reset ask
        if key in cache:
            return cache[key]
        geo = self.plant_geometry
        share = max(geo.mass * float(np.linalg.norm(geo.gravity)) / geo.n, 1e-3)
        lo = max(self.pretension if self.taut else 0.0, 1e-3 * share)
        try:
            cache[key] = sag.hold(geo, np.asarray(p0, dtype=float), self.densities, self.eas, lo,
                                  self.t_high, self.tension_method)
            return cache[key]
        except (ValueError, catenary.CatenaryError) as exc:
            raise ConfigError(f"cables of {sag.per_cable_text(self.densities, 'kg/m')} cannot hold the pose "
                              f"{np.round(np.asarray(p0, dtype=float), 6).tolist()}: {exc} (lighter cables, a wider "
                              "tension band, or another pose)") from None

    @property
    def sag(self) -> bool:
        """Whether the cables have mass (and sag): a density > 0."""
        return self.cable_density > 0 or any(d > 0 for d, _ in self.cable_per)

    @property
    def densities(self) -> np.ndarray:
        """Each cable's mass per length (n,), kg/m: its [[cables]] entry's own, or cable_density."""
        if self.cable_per:
            return np.array([d for d, _ in self.cable_per], dtype=float)
        return np.full(len(self.robot.anchors), float(self.cable_density))

    @property
    def eas(self) -> np.ndarray:
        """Each cable's axial stiffness EA (n,), N: its [[cables]] entry's own, or cable_ea."""
        if self.cable_per:
            return np.array([e for _, e in self.cable_per], dtype=float)
        return np.full(len(self.robot.anchors), float(self.cable_ea))

    @property
    def segment_lengths(self) -> np.ndarray:
        """Each sagging cable's segment at home (n,), m: its length there over its segments."""
        geo = self.plant_geometry
        return geo.lengths(np.asarray(geo.home, dtype=float)) / self.cable_segments

    @property
    def servo_time_constant(self) -> float:
        """m/kv, s: the winch servos' time constant on the effector (a rigid platform: its
        effective mass, robot.Robot.effective_mass)."""
        return self.robot.geometry.effective_mass / self.kv

    @property
    def physics_substeps(self) -> int:
        """Physics steps per record step (--timestep): --substeps when given, else the
        fewest that resolve the servos (`resolving_substeps`)."""
        return self.substeps if self.substeps > 0 else self.resolving_substeps

    @property
    def resolving_substeps(self) -> int:
        """The fewest physics steps per record step that resolve the servos (the rule:
        `resolving_substeps`)."""
        return resolving_substeps(self.timestep, self.servo_time_constant, self.integrator, len(self.anchors),
                                  self.winch, self.mass, self.winch_kp, self.cable_stiffness, self.segment_frequency)

    @property
    def segment_frequency(self) -> float:
        """The chain's fastest rate, rad/s (0: no mass): its highest mode 2ω_s, ω_s =
        √(EA/μ)/l_s on the shortest segment l_s, plus its axial damping's 4c/m =
        8ζ N ω_s/π (mjcf.add_cables: c = 2ζ k/ω_a, ω_a = (π/L0)√(EA/μ)); torque winches also
        their drum's servo rate kv/(A + μ l_s/2); the fastest cable's (each with its own μ, EA
        and segment at home)."""
        if not self.sag:
            return 0.0
        mu, ls = self.densities, self.segment_lengths
        w_s = np.sqrt(self.eas / mu) / ls
        rate = w_s * (2.0 + 8.0 * self.cable_damping * self.cable_segments / math.pi)
        if self.winch == "torque":  # the drive's velocity servo on its drum: kv / (A + μ l_s/2) (mjcf.add_cables)
            rate = rate + self.kv / (self.winch_armature + 0.5 * mu * ls)
        return float(np.max(rate))  # the fastest cable's

    @property
    def physics_step(self) -> float:
        """The physics plant's step, s: --timestep / physics_substeps."""
        return self.timestep / self.physics_substeps

    @property
    def t_high(self) -> float:
        """The upper tension bound in force: --t-max, or the winch force limit if lower."""
        return min(self.t_max, self.force_limit)

    @property
    def drive(self) -> Drive:
        """The winches' drive as the cable sees it (--winch-armature, --winch-damping,
        --winch-friction as resolved)."""
        return Drive(float(self.winch_armature), float(self.winch_damping), float(self.winch_friction))

    @property
    def taut(self) -> bool:
        """Whether the physics plant adds a tension feed-forward (pretension > 0, or a file's
        band from 0 on a robot that hangs under gravity)."""
        return self.pretension > 0 or self.holds_weight


@dataclass(frozen=True)
class TimingConfig:
    """How the discrete controller is sampled: the paper's Simulink setup read as Ts = 0.1 s
    with a zero-order hold on the command."""

    ts: float = option(0.1, "--ts", "controller sample period, s (a whole multiple of --timestep)")

    def __post_init__(self) -> None:
        check_number("ts", self.ts, positive=True)


@dataclass(frozen=True)
class ScenarioConfig:
    """The reference: `kind` names a registered reference, `params` is its own Params
    (the registered default when left None)."""

    kind: str = DEFAULT_SCENARIO
    duration: float = option(110.0, "--duration", "simulated time, s (rounded to whole sample periods)")
    # None: the robot's home pose (the paper's robot: (0, 0))
    start: tuple | None = option(None, "--start", "initial pose in the robot's coordinates, m and rad (default: the "
                                 "robot's home; cddr4 0,0)", parse=coords, metavar="X,Y[,...]")
    params: Any = None
    # None: the reference's own default pushes (the disturbance scenario has one), else none
    disturbances: tuple | None = option(None, "--disturbance", "a push on the effector, T0,DURATION,FX,FY in s, s, N, N "
                                        "(repeatable; plants with forces)", parse=disturbance, metavar="T0,DUR,FX,FY",
                                        repeat=True)
    profile: str = option("linear", "--profile", "how step, square, waypoints and timed move along each segment: "
                          "linear (constant speed, today's references), quintic (rest to rest, 10τ³ − 15τ⁴ + 6τ⁵), "
                          "scurve (time-optimal under --v-max --a-max --j-max)", choices=PROFILES)
    move_time: float | None = option(None, "--move-time", "quintic: seconds per segment (default: the segment's own "
                                     "time; a step's 2 s)", parse=float, metavar="S")
    v_max: float = option(0.1, "--v-max", "scurve: the largest speed along the path, m/s")
    a_max: float = option(0.5, "--a-max", "scurve: the largest acceleration, m/s²")
    j_max: float = option(5.0, "--j-max", "scurve: the largest jerk, m/s³")
    sensor_noise: float = option(0.0, "--sensor-noise", "std of the measured position, m (seeded by --seed)")
    delay: int = option(0, "--delay", "measurement delay, whole samples")
    seed: int = option(0, "--seed", "seed of the sensor noise")

    def __post_init__(self) -> None:
        check_number("duration", self.duration, positive=True)
        if self.start is not None:
            if not isinstance(self.start, (tuple, list)) or len(self.start) not in (2, 3, 6):
                raise ConfigError("start must have 2, 3 or 6 coordinates (x,y | x,y,theta | x,y,z | x,y,z,rx,ry,rz)")
            for v in self.start:
                check_number("start", v)
            object.__setattr__(self, "start", tuple(float(v) for v in self.start))
        check_choices(self)  # --profile
        if self.move_time is not None:
            check_number("--move-time", self.move_time, positive=True)
            if self.profile != "quintic":
                raise ConfigError("--move-time is the quintic profile's; add --profile quintic or drop it")
        for n in ("v_max", "a_max", "j_max"):
            check_number("--" + n.replace("_", "-"), getattr(self, n), positive=True)
        check_number("--sensor-noise", self.sensor_noise, nonnegative=True)
        if isinstance(self.delay, bool) or not isinstance(self.delay, int) or self.delay < 0:
            raise ConfigError(f"--delay must be a whole number of samples >= 0, got {self.delay!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"--seed must be a whole number >= 0, got {self.seed!r}")
        name = registry.references.resolve(self.kind)
        if self.disturbances is None:
            object.__setattr__(self, "disturbances", tuple(getattr(registry.references.get(name), "disturbances", ())))
        pushes = tuple(tuple(float(v) for v in d) for d in self.disturbances)
        for d in pushes:
            if len(d) != 4:
                raise ConfigError("every disturbance is T0,DURATION,FX,FY")
            for v in d:
                check_number("--disturbance value", v)
            if d[0] < 0 or d[1] <= 0:
                raise ConfigError(f"--disturbance {','.join(f'{v:g}' for v in d)}: T0 must be >= 0 and DURATION > 0")
        object.__setattr__(self, "disturbances", pushes)
        if self.params is None:
            object.__setattr__(self, "params", registry.references.default_params(name))
        elif isinstance(self.params, dict):
            object.__setattr__(self, "params", registry.references.make_params(name, self.params))

    @property
    def name(self) -> str:
        """The registered name of the reference (what metrics.json calls the scenario)."""
        return registry.references.resolve(self.kind)


@dataclass(frozen=True)
class VideoConfig:
    enabled: bool = option(True, "--no-video", "skip the video", negate=True)
    fps: int = option(30, "--fps", "video frames per second")
    speed: float = option(1.0, "--speed", "video playback speed-up")
    width: int = 640  # --size WxH sets width and height
    height: int = 480
    per_controller: bool = option(False, "--video-per-controller", "also write video_<controller>.mp4")
    layout: str = option("overlay", "--video-layout", "overlay: every controller in one scene; grid: one panel each",
                         choices=("overlay", "grid"))
    renderer: str = option("raster", "--video-renderer",
                           "raster: MuJoCo renders the static scene once, the moving parts are drawn on it "
                           "(fast); mujoco: MuJoCo renders every frame", choices=("raster", "mujoco"))
    trail_seconds: float = 3.0
    crf: int = 23
    preset: str = "superfast"

    def __post_init__(self) -> None:
        if isinstance(self.fps, bool) or not isinstance(self.fps, int) or self.fps <= 0:
            raise ConfigError(f"fps must be a positive integer, got {self.fps!r}")
        check_number("video speed", self.speed, positive=True)
        check_choices(self)  # --video-layout, --video-renderer
        for name in ("width", "height"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 16 or v > 1920 or v % 2:
                raise ConfigError(f"video {name} must be an even integer in 16..1920, got {v!r}")


@dataclass(frozen=True)
class OutputConfig:
    video: VideoConfig = field(default_factory=VideoConfig)
    figures: bool = option(True, "--no-figures", "skip the PNG figures", negate=True)
    dense_every: int = option(10, "--dense-every", "keep every Nth physics step in trajectories.npz")

    def __post_init__(self) -> None:
        if isinstance(self.dense_every, bool) or not isinstance(self.dense_every, int) or self.dense_every < 1:
            raise ConfigError(f"--dense-every must be a positive integer, got {self.dense_every!r}")


def _params_map(reg: registry.Registry, names: tuple[str, ...], given) -> dict:
    given = dict(given or {})
    out = {}
    for n in names:
        p = given.pop(n, None)
        if p is None:
            p = reg.default_params(n)
        elif isinstance(p, dict):
            p = reg.make_params(n, p)
        out[n] = p
    if given:
        raise ConfigError(f"parameters given for {', '.join(sorted(given))}, which is not a chosen {reg.kind}")
    return out


def robot_reference_defaults(robot: str, reference: str) -> dict:
    """The reference parameters a robot file gives (its [scenarios.NAME] table), as tuples; for a
    reference the file does not name, the step, square and circle sized to its bounds."""

    def tup(x):
        return tuple(tup(v) for v in x) if isinstance(x, list) else x

    rob = load_robot(robot)
    if reference in rob.scenarios:
        return {k: tup(v) for k, v in rob.scenarios[reference].items()}
    lo, hi = (np.asarray(b, dtype=float)[:2] for b in rob.bounds)
    half, home = (hi - lo) / 2, np.asarray(rob.home, dtype=float)[:2]
    if reference in ("step", "disturbance"):  # a file without its own: sized to the robot's bounds
        return {"target": tuple(float(v) for v in home + (0.25 * half[0], -0.25 * half[1]))}
    if reference == "square":
        return {"side": float(0.5 * min(half)), "center": tuple(float(v) for v in home)}
    if reference == "circle":
        return {"radius": float(0.25 * min(half)), "center": tuple(float(v) for v in home)}
    return {}


@dataclass(frozen=True)
class RunConfig:
    """Everything needed to rerun: written to config.json in every run directory.
    `controllers` and `plants` are registered names or user classes (file.py:Class,
    package.module:Class); `controller_params` and `plant_params` map each one's
    registered name to its Params (registered defaults for those left out)."""

    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    timing: TimingConfig = field(default_factory=TimingConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS
    plants: tuple[str, ...] = DEFAULT_PLANTS
    controller_params: dict = field(default_factory=dict)
    plant_params: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.controllers:
            raise ConfigError("choose at least one controller")
        if not self.plants:
            raise ConfigError("choose at least one plant")
        geo = self.robot.geometry
        start = self.scenario.start
        if start is None:  # the reference's own start where it has one (a CASPR trajectory's first point), else home
            ref = registry.references.get(registry.references.resolve(self.scenario.kind))
            own = getattr(ref, "start_pose", None)
            own = own(self.scenario.params) if own is not None else None
            start = tuple(float(v) for v in own) if own is not None and len(own) == geo.m else tuple(geo.home)
            object.__setattr__(self, "scenario", dataclasses.replace(self.scenario, start=start))
        elif len(start) != geo.m:
            if not (len(start) == 2 and geo.m > 2):
                raise ConfigError(f"--start has {len(start)} coordinates; robot {geo.name} has {geo.m} "
                                  f"({','.join(geo.coords)})")
            object.__setattr__(self, "scenario", dataclasses.replace(self.scenario, start=tuple(start) +
                                                                     tuple(geo.home[2:])))
        cn = tuple(registry.controllers.resolve(c) for c in self.controllers)
        pn = tuple(registry.plants.resolve(p) for p in self.plants)
        if len(set(cn)) != len(cn):
            raise ConfigError("a controller is named twice")
        if len(set(pn)) != len(pn):
            raise ConfigError("a plant is named twice")
        object.__setattr__(self, "controller_params", _params_map(registry.controllers, cn, self.controller_params))
        object.__setattr__(self, "plant_params", _params_map(registry.plants, pn, self.plant_params))
        # the physics parameters resolved on this robot, once (refused here if they cannot be);
        # `physics` reads it, so the outputs and the environment's step pay no robot-file lookup
        prm = next((v for v in self.plant_params.values() if isinstance(v, PhysicsParams)), None)
        object.__setattr__(self, "_physics", (prm or PhysicsParams()).resolve(self.robot))
        for c in cn:  # a controller that commands tensions needs winches that take them
            if not registry.commands_tensions(c):
                continue
            for p in pn:
                pp = self.plant_params[p]
                if not isinstance(pp, PhysicsParams):
                    raise ConfigError(f"controller {c} commands cable tensions; the {p} plant takes cable rates: "
                                      "choose --plant physics --winch torque")
                if pp.winch != "torque":
                    raise ConfigError(f"controller {c} commands cable tensions; --winch {pp.winch} winches take cable "
                                      "rates: add --winch torque")
            cp = self.controller_params.get(c)
            if getattr(cp, "cable_model", "straight") == "catenary" and not self._physics.sag:
                raise ConfigError(f"{c}.cable_model=catenary needs cables with mass on the physics plant "
                                  "(--cable-density and --cable-ea, or the robot file's [cable] table)")
        steps = self.timing.ts / self.robot.timestep
        if abs(steps - round(steps)) > 1e-9 * steps or round(steps) < 1:
            raise ConfigError(
                f"ts ({self.timing.ts:g} s) must be a whole multiple of the physics step "
                f"({self.robot.timestep:g} s)"
            )
        if self.scenario.duration < self.timing.ts * (1 - 1e-9):
            raise ConfigError(
                f"duration ({self.scenario.duration:g} s) must be at least one sample period ts ({self.timing.ts:g} s)"
            )

    @property
    def controller_names(self) -> tuple[str, ...]:
        return tuple(self.controller_params)

    @property
    def plant_names(self) -> tuple[str, ...]:
        return tuple(self.plant_params)

    @property
    def physics(self) -> Physics:
        """The robot with the physics plant's parameters: this run's PhysicsParams, or the
        defaults when no chosen plant takes them (what the workspace checks and the outputs
        read)."""
        return self._physics

    @property
    def steps_per_sample(self) -> int:
        return int(round(self.timing.ts / self.robot.timestep))

    @property
    def n_samples(self) -> int:
        return int(round(self.scenario.duration / self.timing.ts))

    def params_of(self, controller: str):
        return self.controller_params[registry.controllers.resolve(controller)]

    def replace_params(self, controller: str, **changes) -> "RunConfig":
        """A copy with some of one controller's parameters changed."""
        name = registry.controllers.resolve(controller)
        new = dict(self.controller_params)
        new[name] = dataclasses.replace(new[name], **changes)
        return dataclasses.replace(self, controller_params=new)

    def with_physics(self, **changes) -> "RunConfig":
        """This config with the physics plant's parameters changed (kv=..., pretension=...)."""
        if not any(isinstance(p, PhysicsParams) for p in self.plant_params.values()):
            raise ConfigError(f"no chosen plant ({', '.join(self.plant_params)}) takes physics parameters "
                              f"({', '.join(sorted(changes))})")
        new = {n: dataclasses.replace(p, **changes) if isinstance(p, PhysicsParams) else p
               for n, p in self.plant_params.items()}
        return dataclasses.replace(self, plant_params=new)

    def with_all_params(self, **changes) -> "RunConfig":
        """A copy with each named field changed in every controller whose Params has it."""
        new = {}
        for n, p in self.controller_params.items():
            fields = {f.name for f in dataclasses.fields(p)} if p is not None else set()
            mine = {k: v for k, v in changes.items() if k in fields}
            new[n] = dataclasses.replace(p, **mine) if mine else p
        return dataclasses.replace(self, controller_params=new)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_record(cls, doc: dict[str, Any], directory: Path) -> "RunConfig":
        """The config of a run directory's config.json (`doc`), on the robot file's copy
        the directory keeps (robot.robot_of_copy), never on the file the user gave."""
        if not isinstance(doc, dict) or not isinstance(doc.get("config"), dict):
            raise ConfigError(f"{directory}: config.json has no config")
        d = dict(doc["config"])
        rob = dict(d.get("robot") or {})
        rob["name"] = robot_of_copy(str(rob.get("name", DEFAULT_ROBOT)), directory, doc.get("robot_file"))
        d["robot"] = rob
        return cls.from_dict(d)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "RunConfig":
        """Inverse of to_dict; also reads round 1's layout (`gains`, top-level video)."""
        if not isinstance(d, dict):
            raise ConfigError(f"a run's config is a table of sections, got {type(d).__name__}")
        d = _physics_into_plant_params(_migrate(dict(d)))
        unknown = sorted(set(d) - {f.name for f in fields(cls)})
        if unknown:
            raise ConfigError(f"config: unknown section {unknown[0]!r}; sections are "
                              f"{', '.join(f.name for f in fields(cls))}")

        def tup(x):
            if isinstance(x, list):
                return tuple(tup(v) for v in x)
            if isinstance(x, dict):
                return {k: tup(v) for k, v in x.items()}
            return x

        def part(kind, section, value):
            if not isinstance(value, dict):
                raise ConfigError(f"config: {section} is a table of fields, got {value!r}")
            unknown = sorted(set(value) - {f.name for f in fields(kind)})
            if unknown:
                raise ConfigError(f"config: {section} has no field {unknown[0]!r}; its fields are "
                                  f"{', '.join(f.name for f in fields(kind))}")
            return kind(**value)

        sc = tup(d.get("scenario", {}))
        out = tup(d.get("output", {}))
        video = part(VideoConfig, "output.video", out.pop("video", {}) if isinstance(out, dict) else {})
        return cls(
            scenario=part(ScenarioConfig, "scenario", sc),
            robot=part(RobotConfig, "robot", tup(d.get("robot", {}))),
            timing=part(TimingConfig, "timing", tup(d.get("timing", {}))),
            output=part(OutputConfig, "output", {"video": video, **out} if isinstance(out, dict) else out),
            controllers=tup(d.get("controllers", DEFAULT_CONTROLLERS)),
            plants=tup(d.get("plants", DEFAULT_PLANTS)),
            controller_params=tup(d.get("controller_params", {})),
            plant_params=tup(d.get("plant_params", {})),
        )


PHYSICS_FIELDS = tuple(f.name for f in fields(PhysicsParams))


def _physics_into_plant_params(d: dict) -> dict:
    """Version 0.3.0 kept the physics plant's parameters (kv, winch, tension band, ...) in
    `robot`: they move to the Params of the chosen plant that takes them, or are dropped
    where no chosen plant does (they changed nothing there)."""
    robot = dict(d.get("robot") or {})
    moved = {k: robot.pop(k) for k in PHYSICS_FIELDS if k in robot}
    if not moved:
        return d
    d = {**d, "robot": robot}
    for spec in d.get("plants", DEFAULT_PLANTS):
        name = registry.plants.resolve(spec)
        if registry.plants.params_class(name) is PhysicsParams:
            pp = dict(d.get("plant_params") or {})
            pp[name] = {**moved, **(pp.get(name) or {})}
            d["plant_params"] = pp
            break
    return d


def _migrate(d: dict) -> dict:
    """Round 1 wrote one shared `gains` block, scenario fields flat, the integral rule and
    RK45 tolerances under timing, and video/figures/dense_every at the top level."""
    if "gains" not in d:
        return d
    g = d.pop("gains")
    timing = dict(d.get("timing", {}))
    rule = timing.pop("integral_rule", "forward")
    kin = {k: timing.pop(k) for k in ("rtol", "atol") if k in timing}
    d["timing"] = timing
    share = {"lam": g["lam"], "k1": g["k1"], "delta": g["delta"], "integral_rule": rule}
    per = {"pi": {"kp": g["kp"], "ki": g["ki"], "integral_rule": rule},
           "smc": {**share, "switch": g["smc_switch"]},
           "fuzzy_smc": {**share, "law": g["fuzzy_law"], "backend": g["fuzzy_backend"], "output_points": g["fuzzy_output_points"]}}
    d["controller_params"] = {c: per[c] for c in d.get("controllers", DEFAULT_CONTROLLERS) if c in per}
    if kin and "kinematic" in d.get("plants", DEFAULT_PLANTS):
        d["plant_params"] = {"kinematic": kin}
    sc = dict(d.get("scenario", {}))
    kind = sc.get("kind", DEFAULT_SCENARIO)
    own = {"step": ("target",), "square": ("side", "center", "direction"), "waypoints": ("waypoints", "speed")}
    flat = {k: sc.pop(k) for k in ("target", "side", "center", "direction", "waypoints", "speed") if k in sc}
    rename = {"waypoints": "points", "speed": "path_speed"}
    sc["params"] = {rename.get(k, k): v for k, v in flat.items() if k in own.get(kind, ())}
    d["scenario"] = sc
    d["output"] = {"video": d.pop("video", {}), "figures": d.pop("figures", True), "dense_every": d.pop("dense_every", 10)}
    d["robot"] = {"pretension": 0.0, **d.get("robot", {})}  # round 1's plant had no tension distribution
    return d
