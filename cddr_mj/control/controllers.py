"""Task-space position controllers (paper §2.2) and the controller contract.

A controller is any class with
    name                     an identifier (its key in metrics.json)
    reset(obs)               called once at t = 0
    step(obs) -> v           every sample: task-space velocity command, m/s, shape (m,)
                             (the robot's coordinates; the paper's robot: (2,))
and, optionally, `label`, `color` (RGBA), `Params` (a frozen dataclass; the class is then
built as cls(params), otherwise as cls()), `tunable` ({gain: (low, high)}), `output`
("velocity", the default, or "cable_rates": step returns the n cable rates L̇ in m/s
itself), `last_integral` (recorded as the run's ∫e) and `batched = True` (one object may
step several runs of equal parameters at once: the Observation's arrays then carry a
leading batch axis, and so do step's output and last_integral). `obs` is an `Observation`.
The loop turns v into cable rates L̇ = J(P_k) v and holds them for one sample period.

The built-ins, PI (Eq. 8-9), SMC (Eq. 10-17, 24) and Fuzzy-SMC (Eq. 25 in Eq. 16),
keep ∫e through `Integral` and register exactly as a user's class would.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from cddr_mj.model.config import check_choices, option
from cddr_mj.core.errors import ConfigError, check_number
from cddr_mj.core.registry import controllers
from cddr_mj.model.robot import Drive
from cddr_mj.control.fuzzy import make_surface, saturated
from cddr_mj.control.fuzzy_plots import write_fuzzy_figures

INTEGRAL_RULES: tuple[str, ...] = ("forward", "backward", "trapezoid")
# The paper's Table 3 gains: the one home of these numbers.
TABLE3 = {"kp": 10.0, "ki": 0.08, "lam": 0.5, "k1": 1.0, "delta": 0.1}


@dataclass(frozen=True)
class Observation:
    """What a controller sees at sample k (SI units). Pose arrays have the robot's m
    coordinates (`coords`; the paper's robot: x, y, shape (2,)); the anchors are (n, 2) for
    planar robots, (n, 3) for spatial ones, and, on plants that have them, `lengths` and
    `tensions` (n,). For rigid platforms the error's angular part is the rotation from the
    pose to the reference (an angle; a world-frame rotation vector), and a command's
    angular part is the angular velocity."""

    k: int
    t: float  # s
    ts: float  # s, sample period
    position: np.ndarray  # m, measured P_k
    reference: np.ndarray  # m, Pd(t_k)
    reference_rate: np.ndarray  # m/s, Pd_dot(t_k)
    error: np.ndarray  # m, Pd - P
    anchors: np.ndarray  # m, the nominal anchors the controller knows
    lengths: np.ndarray | None = None  # m
    tensions: np.ndarray | None = None  # N
    coords: tuple = ("x", "y")  # the pose's coordinates
    n_cables: int = 4
    # for model-based control: the measured twist (plants that have it: the physics plant),
    # the reference's acceleration (zero between a piecewise-linear path's corners), the
    # robot the controller knows (robot.Robot: its nominal anchors, mass, inertia, band) and
    # the drive seen at each cable (robot.Drive: reflected inertia kg, damping N s/m, friction N)
    velocity: np.ndarray | None = None  # m/s and rad/s
    reference_acceleration: np.ndarray | None = None  # m/s², rad/s²
    robot: object = None
    drive: Drive = Drive()
    cables: tuple = ()  # the physics plant's cables with mass: (densities kg/m, EAs N), per cable; () for massless

    @classmethod
    def of(cls, fields: dict) -> "Observation":
        """The Observation of `fields`, a value for every field (the loop's per-sample
        construction: the same object as the constructor's, without its per-field
        object.__setattr__, which costs 9 µs for these seventeen)."""
        obs = object.__new__(cls)
        obs.__dict__.update(fields)
        return obs


class Controller:
    """Base class for convenience; nothing requires it."""

    kind: ClassVar[str] = "controller"
    name: ClassVar[str] = ""
    label: ClassVar[str | None] = None
    color: ClassVar[tuple | None] = None
    Params: ClassVar[type | None] = None
    tunable: ClassVar[dict] = {}
    output: ClassVar[str] = "velocity"
    batched: ClassVar[bool] = False
    # which of the plant's own observations (lengths, tensions, velocity) the controller
    # reads; None: all that the plant gives. Naming fewer spares the plant their work.
    observes: ClassVar[tuple | None] = None

    def __init__(self, params=None):
        self.params = params

    def reset(self, obs: Observation) -> None:
        pass

    def step(self, obs: Observation) -> np.ndarray:
        raise NotImplementedError


class Integral:
    """∫e as the controller sees it at sample k, by rule:
    forward:   I_k = Ts * sum_{j<k} e_j            (Simulink's default)
    backward:  I_k = Ts * sum_{j<=k} e_j
    trapezoid: I_k = Ts/2 * sum_{j<k} (e_j + e_{j+1})"""

    def __init__(self, rule: str, ts: float):
        if rule not in INTEGRAL_RULES:
            raise ConfigError(f"integral rule must be one of {', '.join(INTEGRAL_RULES)}, got {rule!r}")
        self.rule, self.ts = rule, ts
        self.acc: np.ndarray | None = None  # sized by the first error (2 for the paper's robot)
        self.prev: np.ndarray | None = None

    def value(self, e: np.ndarray) -> np.ndarray:
        if self.acc is None:
            self.acc = np.zeros(np.shape(e))
        if self.rule == "forward":
            return self.acc.copy()
        if self.rule == "backward":
            return self.acc + self.ts * e
        if self.prev is None:
            return self.acc.copy()
        return self.acc + 0.5 * self.ts * (self.prev + e)

    def commit(self, e: np.ndarray, used: np.ndarray) -> None:
        if self.acc is None:
            self.acc = np.zeros(np.shape(e))
        if self.rule == "trapezoid":
            self.acc, self.prev = used, e.copy()
        else:
            self.acc = self.acc + self.ts * e


def sigmoid_switch(s, k1: float, delta: float):
    """Eq. 24's smooth switch k1 * s / (|s| + delta)."""
    return k1 * s / (np.abs(s) + delta)


@dataclass(frozen=True)
class IntegralParams:
    integral_rule: str = option("forward", "--integral-rule", "discrete integral of the error", choices=INTEGRAL_RULES)

    def __post_init__(self):
        check_choices(self)


class LawController(Controller):
    """A controller given by a law v = law(e, ∫e, Pd_dot), elementwise per axis, with ∫e
    kept by the `Integral` rule of its params. The law also serves continuous control.
    Batched: one object steps B runs of equal parameters, the observation's arrays then
    (B, m) (simulation.simulate_many)."""

    batched: ClassVar[bool] = True
    observes: ClassVar[tuple | None] = ()  # the pose and its error alone

    def reset(self, obs):
        self.integral = Integral(self.params.integral_rule, obs.ts)
        self.last_integral = np.zeros(2)

    def step(self, obs):
        e = obs.error
        i_k = self.integral.value(e)
        v = self.law(e, i_k, obs.reference_rate)
        self.integral.commit(e, i_k)
        self.last_integral = i_k
        return v

    def law(self, e, integral, pd_dot):
        raise NotImplementedError


@dataclass(frozen=True)
class PIParams(IntegralParams):
    kp: float = option(TABLE3["kp"], "--kp", "proportional gain, 1/s")
    ki: float = option(TABLE3["ki"], "--ki", "integral gain, 1/s²")

    def __post_init__(self):
        super().__post_init__()
        for n in ("kp", "ki"):
            check_number(n, getattr(self, n), nonnegative=True)


@controllers.register
class PI(LawController):
    """Eq. 8-9: v = Kp e + Ki ∫e."""

    name = "pi"
    label = "PI"
    color = (0.12, 0.47, 0.71, 1.0)
    Params = PIParams
    tunable = {"kp": (0.5, 19.0), "ki": (0.0, 10.0)}

    def law(self, e, integral, pd_dot):
        return self.params.kp * e + self.params.ki * integral


@dataclass(frozen=True)
class SlidingParams(IntegralParams):
    lam: float = option(TABLE3["lam"], "--lam", "sliding-surface lambda, 1/s")
    k1: float = option(TABLE3["k1"], "--k1", "switching gain, m/s")
    delta: float = option(TABLE3["delta"], "--delta", "sigmoid boundary width")

    def __post_init__(self):
        super().__post_init__()
        for n in ("lam", "k1", "delta"):
            check_number(n, getattr(self, n), nonnegative=True)


class SlidingMode(LawController):
    """The SMC law of Eq. 16 plus a switching term: v = Pd_dot + lam e + u_d(sigma).
    Subclasses give the sliding variable sigma and the switching term u_d."""

    def sigma(self, e, integral):
        raise NotImplementedError

    def switching(self, sigma):
        raise NotImplementedError

    def law(self, e, integral, pd_dot):
        return pd_dot + self.params.lam * e + self.switching(self.sigma(e, integral))


# the bounds of the sliding-mode gains: with Ts = 0.1 s the discrete loop gain
# lam + k1/delta must stay below 2/Ts = 20, so the search covers all of it
_SLIDING_BOUNDS = {"lam": (0.0, 19.0), "k1": (0.0, 10.0), "delta": (0.01, 2.0)}


@dataclass(frozen=True)
class SMCParams(SlidingParams):
    switch: str = option("sigmoid", "--smc-switch", "SMC switching term: Eq. 24 or Eq. 17", choices=("sigmoid", "sign"))

    def __post_init__(self):
        super().__post_init__()
        check_choices(self)


@controllers.register
class SMC(SlidingMode):
    """Eq. 12, 16, 17/24: sigma = e + lam ∫e, u_d = k1 sign(sigma) or k1 sigma/(|sigma| + delta)."""

    name = "smc"
    label = "SMC"
    color = (0.85, 0.37, 0.01, 1.0)
    Params = SMCParams
    tunable = _SLIDING_BOUNDS

    def sigma(self, e, integral):
        return e + self.params.lam * integral

    def switching(self, sigma):
        if self.params.switch == "sign":
            return self.params.k1 * np.sign(sigma)
        return sigmoid_switch(sigma, self.params.k1, self.params.delta)


@dataclass(frozen=True)
class FuzzySMCParams(SlidingParams):
    law: str = option("sigmoid", "--fuzzy-law", "Fuzzy-SMC switching term: k1*s/(|s|+delta) with s = s_F, or s_F itself",
                      choices=("sigmoid", "direct"))
    backend: str = option("fast", "--fuzzy-backend", "fast numpy evaluator, or scikit-fuzzy's compute() (slow reference)",
                          choices=("fast", "skfuzzy"))
    output_points: int = option(101, "--fuzzy-points", "samples of the output universe")

    def __post_init__(self):
        super().__post_init__()
        check_choices(self)  # --fuzzy-law, --fuzzy-backend
        if isinstance(self.output_points, bool) or not isinstance(self.output_points, int) or self.output_points < 3:
            raise ConfigError(f"--fuzzy-points must be an integer >= 3, got {self.output_points!r}")


@functools.lru_cache(maxsize=8)
def _surface(backend: str, points: int):

    return make_surface(backend, points)


@controllers.register
class FuzzySMC(SlidingMode):
    """Eq. 25 in the SMC law: sigma = s_F(e, ∫e) per axis;
    law "sigmoid": u_d = k1 sigma / (|sigma| + delta) (Eq. 24); law "direct": u_d = sigma."""

    name = "fuzzy_smc"
    label = "Fuzzy-SMC"
    color = (0.17, 0.63, 0.17, 1.0)
    Params = FuzzySMCParams
    tunable = _SLIDING_BOUNDS

    def __init__(self, params):
        super().__init__(params)
        self.surface = _surface(params.backend, params.output_points)

    @staticmethod
    def write_figures(params, out, plt) -> list:
        """The fuzzy surface (3-D, heat map with the rule grid) and the membership functions."""

        return write_fuzzy_figures(params, out, plt)

    @staticmethod
    def record_metrics(record) -> dict:
        """Samples whose input lay beyond the fuzzy universe and was saturated at its edge."""

        sat = saturated(record.error, record.integral)
        return {"fuzzy_saturated_samples": int(np.sum(sat)), "fuzzy_saturated_fraction": float(np.mean(sat))}

    def sigma(self, e, integral):
        return self.surface(e, integral)

    def switching(self, sigma):
        return sigma if self.params.law == "direct" else sigmoid_switch(sigma, self.params.k1, self.params.delta)


def make_controller(spec: str, params=None):
    """A fresh controller object for a registered name or a user class spec."""
    name = controllers.resolve(spec)
    cls = controllers.get(name)
    if params is None:
        params = controllers.default_params(name)
    return controllers.make(name, params) if getattr(cls, "Params", None) is not None else controllers.make(name)
