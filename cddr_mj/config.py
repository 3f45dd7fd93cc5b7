"""Every configuration of a run, as frozen dataclasses. The defaults live here and only here."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

# Table 2 of the paper: motor (anchor) positions, metres, in the order A1..A4.
PAPER_ANCHORS: tuple[tuple[float, float], ...] = (
    (-0.35, -0.35),
    (0.35, -0.35),
    (0.35, 0.35),
    (-0.35, 0.35),
)

CONTROLLERS: tuple[str, ...] = ("pi", "smc", "fuzzy_smc")
PLANTS: tuple[str, ...] = ("kinematic", "physics")
SCENARIOS: tuple[str, ...] = ("step", "square", "waypoints")
INTEGRAL_RULES: tuple[str, ...] = ("forward", "backward", "trapezoid")


class ConfigError(ValueError):
    """A configuration value a user can fix; its message says what to change."""


def _finite(name: str, value: float, *, positive: bool = False, nonnegative: bool = False) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{name} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise ConfigError(f"{name} must be > 0, got {value!r}")
    if nonnegative and value < 0:
        raise ConfigError(f"{name} must be >= 0, got {value!r}")


@dataclass(frozen=True)
class RobotConfig:
    """Geometry and physics of the robot. The MJCF file holds the same defaults; the
    physics plant writes these into the model through mujoco.MjSpec."""

    anchors: tuple[tuple[float, float], ...] = PAPER_ANCHORS
    mass: float = 0.1  # kg, effector point mass
    kv: float = 100.0  # N/(m/s), winch velocity-servo gain
    force_limit: float = 50.0  # N, largest pull a winch can give
    timestep: float = 0.001  # s, physics step
    anchor_margin: float = 0.02  # m, refuse points closer than this to an anchor

    def __post_init__(self) -> None:
        if len(self.anchors) != 4 or any(len(a) != 2 for a in self.anchors):
            raise ConfigError("anchors must be four (x, y) pairs")
        for i, a in enumerate(self.anchors):
            for v in a:
                _finite(f"anchor_{i + 1} coordinate", v)
        _finite("mass", self.mass, positive=True)
        _finite("kv", self.kv, positive=True)
        _finite("force_limit", self.force_limit, positive=True)
        _finite("timestep", self.timestep, positive=True)
        _finite("anchor_margin", self.anchor_margin, nonnegative=True)


@dataclass(frozen=True)
class GainsConfig:
    """Controller gains; defaults are the paper's Table 3."""

    kp: float = 10.0
    ki: float = 0.08
    lam: float = 0.5  # lambda of the sliding surface
    k1: float = 1.0
    delta: float = 0.1
    smc_switch: str = "sigmoid"  # "sigmoid" (Eq. 24) or "sign" (Eq. 17)
    fuzzy_law: str = "sigmoid"  # "sigmoid": k1*s/(|s|+delta) with s = s_F; "direct": s_F itself
    fuzzy_backend: str = "fast"  # "fast" (numpy) or "skfuzzy" (reference, slow)
    fuzzy_output_points: int = 101  # samples of the output universe

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "lam", "k1", "delta"):
            _finite(name, getattr(self, name), nonnegative=True)
        if self.smc_switch not in ("sigmoid", "sign"):
            raise ConfigError(f"smc_switch must be 'sigmoid' or 'sign', got {self.smc_switch!r}")
        if self.fuzzy_law not in ("sigmoid", "direct"):
            raise ConfigError(f"fuzzy_law must be 'sigmoid' or 'direct', got {self.fuzzy_law!r}")
        if self.fuzzy_backend not in ("fast", "skfuzzy"):
            raise ConfigError(f"fuzzy_backend must be 'fast' or 'skfuzzy', got {self.fuzzy_backend!r}")
        if not isinstance(self.fuzzy_output_points, int) or self.fuzzy_output_points < 3:
            raise ConfigError("fuzzy_output_points must be an integer >= 3")


@dataclass(frozen=True)
class TimingConfig:
    """How the discrete controller is sampled. The paper's Simulink setup: Ts = 0.1 s,
    zero-order hold, forward-Euler integral of the error."""

    ts: float = 0.1  # s, controller sample period
    integral_rule: str = "forward"  # forward | backward | trapezoid
    rtol: float = 1e-10  # kinematic plant's RK45 tolerances
    atol: float = 1e-12

    def __post_init__(self) -> None:
        _finite("ts", self.ts, positive=True)
        if self.integral_rule not in INTEGRAL_RULES:
            raise ConfigError(f"integral_rule must be one of {', '.join(INTEGRAL_RULES)}")
        _finite("rtol", self.rtol, positive=True)
        _finite("atol", self.atol, positive=True)


@dataclass(frozen=True)
class ScenarioConfig:
    """A reference trajectory. `kind` is step, square or waypoints."""

    kind: str = "square"
    duration: float = 110.0  # s
    start: tuple[float, float] = (0.0, 0.0)  # effector's initial position, m
    target: tuple[float, float] = (0.2, -0.2)  # step target, m
    side: float = 0.4  # square side, m, centred at `center`
    center: tuple[float, float] = (0.0, 0.0)
    direction: str = "ccw"  # square direction: ccw | cw
    waypoints: tuple[tuple[float, float], ...] = ()
    speed: float = 0.01  # m/s, waypoint path speed

    def __post_init__(self) -> None:
        if self.kind not in SCENARIOS:
            raise ConfigError(f"unknown scenario {self.kind!r}; choose one of {', '.join(SCENARIOS)}")
        _finite("duration", self.duration, positive=True)
        _finite("side", self.side, positive=True)
        _finite("path speed", self.speed, positive=True)
        for name in ("start", "target", "center"):
            p = getattr(self, name)
            if len(p) != 2:
                raise ConfigError(f"{name} must be an (x, y) pair")
            for v in p:
                _finite(name, v)
        if self.direction not in ("ccw", "cw"):
            raise ConfigError(f"direction must be 'ccw' or 'cw', got {self.direction!r}")
        for p in self.waypoints:
            if len(p) != 2:
                raise ConfigError("every waypoint must be an (x, y) pair")
            for v in p:
                _finite("waypoint", v)
        if self.kind == "waypoints" and len(self.waypoints) < 1:
            raise ConfigError("the waypoints scenario needs at least one point (--points or --points-file)")


@dataclass(frozen=True)
class VideoConfig:
    enabled: bool = True
    fps: int = 30
    speed: float = 1.0  # playback speed-up
    width: int = 640
    height: int = 480
    per_controller: bool = False
    trail_seconds: float = 3.0
    crf: int = 23
    preset: str = "veryfast"

    def __post_init__(self) -> None:
        if not isinstance(self.fps, int) or self.fps <= 0:
            raise ConfigError(f"fps must be a positive integer, got {self.fps!r}")
        _finite("video speed", self.speed, positive=True)
        for name in ("width", "height"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 16 or v > 1920 or v % 2:
                raise ConfigError(f"video {name} must be an even integer in 16..1920, got {v!r}")


@dataclass(frozen=True)
class RunConfig:
    """Everything needed to rerun: written to config.json in every run directory."""

    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    gains: GainsConfig = field(default_factory=GainsConfig)
    timing: TimingConfig = field(default_factory=TimingConfig)
    video: VideoConfig = field(default_factory=VideoConfig)
    controllers: tuple[str, ...] = CONTROLLERS
    plants: tuple[str, ...] = PLANTS
    figures: bool = True
    dense_every: int = 10  # keep every Nth physics-step sample in trajectories.npz

    def __post_init__(self) -> None:
        if not self.controllers:
            raise ConfigError("choose at least one controller")
        for c in self.controllers:
            if c not in CONTROLLERS:
                raise ConfigError(f"unknown controller {c!r}; choose from {','.join(CONTROLLERS)}")
        if len(set(self.controllers)) != len(self.controllers):
            raise ConfigError("a controller is named twice")
        for p in self.plants:
            if p not in PLANTS:
                raise ConfigError(f"unknown plant {p!r}; choose kinematic, physics or both")
        if not self.plants:
            raise ConfigError("choose at least one plant")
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
        if not isinstance(self.dense_every, int) or self.dense_every < 1:
            raise ConfigError("dense_every must be a positive integer")

    @property
    def steps_per_sample(self) -> int:
        return int(round(self.timing.ts / self.robot.timestep))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "RunConfig":
        def tup(x):
            return tuple(tup(v) for v in x) if isinstance(x, list) else x

        parts = {
            "scenario": ScenarioConfig,
            "robot": RobotConfig,
            "gains": GainsConfig,
            "timing": TimingConfig,
            "video": VideoConfig,
        }
        kwargs = {}
        for k, v in d.items():
            if k in parts:
                kwargs[k] = parts[k](**{kk: tup(vv) for kk, vv in v.items()})
            else:
                kwargs[k] = tup(v)
        return cls(**kwargs)
