"""Model-based controllers: they command the cable tensions (`output = "tensions"`), for
torque-driven winches (`--winch torque`), from the robot's dynamics (model.dynamics) and a
tension distribution (model.tension), at their own sample period (1 ms by default).

- `ctc`: computed torque in task space, q̈_cmd = q̈_d + Kd ė + Kp e, w = M̂ q̈_cmd + ĥ;
- `pdg`: PD with gravity compensation, w = M̂ (ωn² e + 2ζωn ė) + ĝ: its gains are a natural
  frequency and a damping ratio, scaled by the platform's mass matrix, so one setting suits
  a 0.1 kg point mass and a 25 kg rigid body alike (raw N/m gains do not: what is stiff for
  the one is unstable or sluggish for the other);
- `lqr`: a discrete LQR of the dynamics linearised at the pose, x = (q − q_d, ẋ − ẋ_d),
  input the wrench w (B = B₀ M̂⁻¹); R weighs M̂⁻¹w, so the optimal gain is K_w = M̂ K_a with
  K_a that of the double integrator, the same at every pose (scipy's solve_discrete_are).

Each then distributes w over the cables within [t_min, t_max] (its `tension_method`) and
compensates the drive it believes (reflected inertia and viscous damping): the motor pull is
τ = t − Â l̈_cmd − D̂ l̇. Where no distribution exists (the sample is counted:
`infeasible_samples` in its metrics) its `unserved` policy acts: "nearest" (the default)
commands the feasible tensions whose wrench is nearest to the demanded one in the inverse
mass metric, (W t − w)ᵀ M̂⁻¹ (W t − w) (tension.nearest), so that the feedback keeps acting;
"hold" holds the last feasible tensions (CASPR's choice), which freezes the loop while the
demand stays out of reach. The model it believes can differ
from the plant: `mass_scale`, `inertia_scale`, `winch_inertia_scale` (and the plant's anchor
offsets, which no controller knows). With ė and q̈_d, an angular part is the world-frame ω
(a rotation vector's rate turned into ω by J_l(r)); the reference's angular acceleration is
J_l(r_d) r̈_d, without the J̇_l ṙ_d term (second order in the rotation's rate)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from cddr_mj.control.controllers import Controller
from cddr_mj.core.errors import ConfigError, check_number
from cddr_mj.core.lazy import linalg
from cddr_mj.core.registry import controllers
from cddr_mj.model import dynamics, lean, sag
from cddr_mj.model.tension import METHODS, closed_form, distribute, held_within, nearest

UNSERVED = ("nearest", "hold")  # what a model-based controller commands where no distribution exists
CABLE_MODELS = ("straight", "catenary")  # the cables a model-based controller believes


def _gain(name: str, v):
    vals = v if isinstance(v, (tuple, list)) else (v,)
    for x in vals:
        check_number(name, x, nonnegative=True)
    return tuple(float(x) for x in vals) if isinstance(v, (tuple, list)) else float(v)


@dataclass(frozen=True)
class ModelParams:
    """What a model-based controller believes and how it distributes the tensions."""

    mass_scale: float = 1.0  # the model's mass over the robot's
    inertia_scale: float = 1.0  # the model's inertia over the robot's
    winch_inertia_scale: float = 1.0  # the model's drive (inertia, damping, friction) over the plant's
    tension_method: str = "closed_form"  # one of tension.METHODS
    t_min: float | None = None  # N (None: the run's band)
    t_max: float | None = None
    sample_period: float = 0.001  # s: model-based control runs at 1 ms, not the paper's 0.1 s
    predict: bool = True  # distribute with W half a sample ahead (the hold's mean), else W at the sample
    friction_band: float = 1e-3  # m/s: dry friction compensated as F tanh(l̇_d / band) (0: not compensated)
    unserved: str = "nearest"  # where no distribution exists: one of UNSERVED (see the module)
    pulleys: bool = True  # the model knows the robot's caster pulleys (False: straight cables from their fixed points)
    cable_model: str = "straight"  # one of CABLE_MODELS: "catenary" knows the plant's cables with mass (model.sag)

    def __post_init__(self):
        for n in ("mass_scale", "inertia_scale", "sample_period"):
            check_number(n, getattr(self, n), positive=True)
        check_number("winch_inertia_scale", self.winch_inertia_scale, nonnegative=True)
        check_number("friction_band", self.friction_band, nonnegative=True)
        for n in ("t_min", "t_max"):
            if getattr(self, n) is not None:
                check_number(n, getattr(self, n), nonnegative=True)
        if self.tension_method not in METHODS:
            raise ConfigError(f"tension_method must be one of {', '.join(METHODS)}, got {self.tension_method!r}")
        if self.cable_model not in CABLE_MODELS:
            raise ConfigError(f"cable_model must be one of {', '.join(CABLE_MODELS)}, got {self.cable_model!r}")
        if self.unserved not in UNSERVED:
            raise ConfigError(f"unserved must be one of {', '.join(UNSERVED)}, got {self.unserved!r}")


class ModelBased(Controller):
    """The shared part: the believed robot and drive, the reference's twist and its rate,
    the tension distribution with its hold, the drive compensation."""

    output = "tensions"
    batched = True
    observes = ("velocity",)  # the measured twist (the cables' lengths and tensions go unread)

    def __init__(self, params):
        self.params = params
        self.infeasible = 0
        self._last = None
        self._model_of = None
        self._law_of = None  # the robot of self._law (model.lean.Law)
        self._drive_of = None  # the drive of self._drive

    def reset(self, obs):
        self.infeasible = 0
        self._last = None
        self._sag: dict = {}  # cable_model "catenary": each run's cables at its last sample (model.sag.SagState)
        if self.params.cable_model == "catenary" and not getattr(obs, "cables", ()):
            raise ConfigError(f"{self.name}.cable_model=catenary needs cables with mass on the physics plant "
                              "(--cable-density and --cable-ea, or the robot file's [cable] table)")

    def model(self, robot):
        """The robot the controller believes (cached per robot object)."""
        if self._model_of is not robot:
            p = self.params
            self._model = dataclasses.replace(robot, mass=robot.mass * p.mass_scale,
                                              inertia=tuple(i * p.inertia_scale for i in robot.inertia),
                                              pulleys=robot.pulleys if p.pulleys else ())
            self._model_of = robot
        return self._model

    def _reference_twist(self, geo, obs):
        rate = np.asarray(obs.reference_rate, dtype=float)
        acc = rate * 0.0 if obs.reference_acceleration is None else obs.reference_acceleration
        return geo.twist_of_pose_rate(obs.reference, rate), geo.twist_of_pose_rate(obs.reference, acc)

    def _state(self, obs):
        if obs.velocity is None:
            raise ConfigError(f"{self.name} needs the measured velocity: run it on the physics plant (--plant physics "
                              "--winch torque)")
        geo = self.model(obs.robot)
        q, v = np.asarray(obs.position, dtype=float), np.asarray(obs.velocity, dtype=float)
        vd, ad = self._reference_twist(geo, obs)
        return geo, q, v, np.asarray(obs.error, dtype=float), vd - v, vd, ad

    def through_model(self, obs, geo, q, v, acc, vd, v_bias=None):
        """The tensions of the commanded acceleration: w = M̂ acc + ĥ(q, v_bias; default the
        measured twist), then `tensions`. Straight cables distributed in closed form on a
        robot model.lean covers take its component form (the same numbers to rounding, a
        tenth of the time), else model.dynamics and `tensions`."""
        p = self.params
        if self._law_of is not geo:  # the component form and the band of this robot (None: not covered)
            covered = p.tension_method == "closed_form" and p.cable_model == "straight" and lean.applies(geo)
            self._law, self._law_of, self._law_band = lean.Law(geo) if covered else None, geo, self._band(geo)
        if self._law is not None:
            if self._drive_of is not obs.drive:  # the drive believed, of the one seen
                self._drive, self._drive_of = tuple(x * p.winch_inertia_scale for x in obs.drive), obs.drive
            return self._law.tensions(q, v, acc, vd, v if v_bias is None else v_bias, float(getattr(obs, "ts", 0.0)),
                                      *self._law_band, self._drive, p.friction_band, p.predict,
                                      lambda t, ok, arrays: self._settle(geo, q, t, ok, arrays))
        h = dynamics.bias(geo, q, v if v_bias is None else v_bias)
        w = np.einsum("...ij,...j->...i", dynamics.mass_matrix(geo, q), acc) + h
        return self.tensions(obs, geo, q, v, w, acc, vd)

    def _band(self, geo) -> tuple[float, float]:
        p = self.params
        return (geo.t_min if p.t_min is None else p.t_min), (geo.t_max if p.t_max is None else p.t_max)

    def _settle(self, geo, q, t, ok, arrays):
        """The tensions to command of a distribution t (…, n) and its verdict `ok` (per run):
        where it failed, the sample is counted and the `unserved` policy acts (the nearest
        feasible wrench's tensions, with W ahead and w from `arrays()`, or the last feasible
        tensions); they become the last ones."""
        if ok is True:  # one run, served (model.lean's verdict: a bool)
            self._last = t
            return t
        ok = np.asarray(ok, dtype=bool)
        if not np.all(ok):
            p = self.params
            lo, hi = self._band(geo)
            self.infeasible = self.infeasible + (~ok).astype(int)  # per run of a batch
            if p.unserved == "nearest":
                bad = ~ok
                W_ahead, w = arrays()
                M = dynamics.mass_matrix(geo, q)
                t = np.array(t, dtype=float)
                if t.ndim == 1:
                    t = nearest(W_ahead, w, lo, hi, M)
                else:
                    t[bad] = nearest(W_ahead[bad], np.broadcast_to(w, t.shape[:-1] + w.shape[-1:])[bad], lo, hi,
                                     np.broadcast_to(M, t.shape[:-1] + M.shape[-2:])[bad])
            else:
                last = self._last if self._last is not None else np.clip(np.nan_to_num(t, nan=lo), lo, hi)
                t = np.where(ok[..., None], t, last)
        self._last = t
        return t

    def tensions(self, obs, geo, q, v, w, acc, vd=None):
        """Distribute w within the band (where none exists: the nearest feasible wrench's
        tensions, or the last feasible ones, by `unserved`), and compensate the believed drive for the commanded motion `acc`: its inertia and
        damping, and its dry friction as F tanh(l̇_d / friction_band) with l̇_d the reference's
        cable rates (smooth through l̇_d = 0, where the measured rate would chatter)."""
        p = self.params
        lo, hi = self._band(geo)
        # the tensions are held for one sample while the cables turn: they are distributed with
        # the structure matrix of the pose half a sample ahead (q + ½ Ts ẋ, to first order)
        ts = float(getattr(obs, "ts", 0.0))
        A, D, F = (x * p.winch_inertia_scale for x in obs.drive)
        ahead = q + 0.5 * ts * geo.pose_rate(q, v) if p.predict else q
        if (A or D or F) and p.predict:  # W ahead and W at the pose (the drive's J = −Wᵀ) in one call
            W_ahead, W_here = geo.structure_matrix(np.array([ahead, q]))
        else:
            W_ahead = W_here = geo.structure_matrix(ahead)
        sagging = p.cable_model == "catenary"
        if p.tension_method == "closed_form":  # distribute's tensions and verdict, without its report
            t = np.asarray(closed_form(W_ahead, w, lo, hi), dtype=float)
            ok = held_within(t, lo, hi)
        else:
            d = distribute(W_ahead, w, lo, hi, p.tension_method)
            t = np.asarray(d.t, dtype=float)
            ok = np.asarray(d.feasible, dtype=bool)
        ok = ok & np.all(np.isfinite(t), axis=-1)
        t = self._settle(geo, q, t, ok, lambda: (W_ahead, w))
        if sagging:  # sagging cables that carry w: the winches pull their anchor ends
            t = self._sag_pulls(obs, geo, ahead, t, w, lo, hi)
        if A or D or F:
            J = -np.swapaxes(W_here, -1, -2)  # L̇ = J ẋ, once for both rates
            if A or D:
                ldot = np.einsum("...ij,...j->...i", J, v)
                t = t - A * dynamics.cable_accelerations(geo, q, v, acc) - D * ldot
            if F and p.friction_band > 0 and vd is not None:
                t = t - F * np.tanh(np.einsum("...ij,...j->...i", J, vd) / p.friction_band)
        return t

    def _sag_pulls(self, obs, geo, ahead, t, w, lo, hi):
        """cable_model "catenary": the winch-end tensions (per run of a batch) of sagging cables
        that exert the wrench w at the pose `ahead` (model.sag.carry). The straight cables'
        tensions t are corrected by the least change that makes the end tangents' matrix W_c carry w,
        t_c = t + W_c⁺ (w − W_c t), within [lo, hi]: W_c is that of the cables solved at the
        run's last sample (a lag of one sample; at its first, iterated to convergence), so the
        null space keeps the straight distribution's choice (where t_c re-chosen the tensions
        from W_c alone, the sag fed back and the tensions split apart: 9.3/1.3 N within 0.4 s
        on suspended4). The cables of t_c (model.sag.for_tensions, each from its last solution)
        give the anchor tensions and the next sample's W_c. A run with a cable of no solution
        (its own weight needs more than the band gives) keeps t, and its sample is counted
        with infeasible_samples."""
        density, ea = obs.cables
        rows = [None] if np.ndim(t) == 1 else range(len(t))
        out = np.array(t, dtype=float)
        wb = np.broadcast_to(w, np.shape(t)[:-1] + np.shape(w)[-1:])
        failed = []
        for r in rows:
            at = (lambda a: a) if r is None else (lambda a: a[r])
            q, tr, wr = at(ahead), np.asarray(at(t), dtype=float), at(wb)
            prev = self._sag.get(r)
            try:
                first = prev is None
                if first:
                    prev = sag.for_tensions(geo, q, np.maximum(tr, 1e-9), density, ea)
                _, prev = sag.carry(geo, q, tr, wr, density, ea, prev, passes=30 if first else 1,
                                    clip=(max(lo, 1e-9), hi))
            except ValueError:
                self._sag.pop(r, None)
                failed.append(r)
                continue
            self._sag[r] = prev
            if r is None:
                out = np.array(prev.anchor_tension, dtype=float)
            else:
                out[r] = prev.anchor_tension
        if failed:  # counted with the samples that had no distribution (infeasible_samples)
            if failed[0] is None:
                self.infeasible = self.infeasible + 1
            else:
                inc = np.zeros(len(out), dtype=int)
                inc[failed] = 1
                self.infeasible = self.infeasible + inc
        return out

    def infeasible_counts(self, rows: int) -> np.ndarray:
        """Per run of the batch (rows of the observation): the samples with no distribution
        of the demanded wrench (the record's infeasible_samples)."""
        return np.broadcast_to(np.asarray(self.infeasible), (rows,)).astype(int)


@dataclass(frozen=True)
class CTCParams(ModelParams):
    kp: float | tuple = 400.0  # 1/s², per coordinate (a number: every coordinate)
    kd: float | tuple = 40.0  # 1/s

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "kp", _gain("kp", self.kp))
        object.__setattr__(self, "kd", _gain("kd", self.kd))


@controllers.register
class CTC(ModelBased):
    """Computed torque in task space."""

    name = "ctc"
    label = "CTC"
    color = (0.09, 0.75, 0.81, 1.0)
    Params = CTCParams
    tunable = {"kp": (1.0, 4000.0), "kd": (0.1, 400.0)}

    def step(self, obs):
        geo, q, v, e, edot, vd, ad = self._state(obs)
        p = self.params
        return self.through_model(obs, geo, q, v, ad + np.asarray(p.kd) * edot + np.asarray(p.kp) * e, vd)


@dataclass(frozen=True)
class PDGParams(ModelParams):
    wn: float = 20.0  # rad/s: the closed loop's natural frequency, Kp = M̂ ωn²
    zeta: float = 1.0  # damping ratio, Kd = 2 ζ ωn M̂

    def __post_init__(self):
        super().__post_init__()
        check_number("wn", self.wn, positive=True)
        check_number("zeta", self.zeta, nonnegative=True)


@controllers.register
class PDG(ModelBased):
    """PD with gravity compensation, its gains scaled by the mass matrix."""

    name = "pdg"
    label = "PD+G"
    color = (0.74, 0.74, 0.13, 1.0)
    Params = PDGParams
    tunable = {"wn": (1.0, 100.0), "zeta": (0.1, 3.0)}

    def step(self, obs):
        geo, q, v, e, edot, vd, ad = self._state(obs)
        p = self.params
        # gravity alone, not the velocity terms: h at rest is −(gravity's wrench)
        return self.through_model(obs, geo, q, v, p.wn ** 2 * e + 2 * p.zeta * p.wn * edot, vd, np.zeros_like(v))


@dataclass(frozen=True)
class LQRParams(ModelParams):
    q_pos: float = 1.6e5  # weight of the pose error (per coordinate, 1/m² or 1/rad²)
    q_vel: float = 800.0  # weight of the velocity error
    r: float = 1.0  # weight of M̂⁻¹ w, the acceleration the wrench gives
    # with these, the continuous-time limit is Kp 400, Kd 40 (ctc's defaults)

    def __post_init__(self):
        super().__post_init__()
        for n in ("q_pos", "q_vel", "r"):
            check_number(n, getattr(self, n), positive=True)


@controllers.register
class LQR(ModelBased):
    """A discrete LQR on the dynamics linearised at the pose (see the module)."""

    name = "lqr"
    label = "LQR"
    color = (0.50, 0.50, 0.50, 1.0)
    Params = LQRParams
    tunable = {"q_pos": (1e2, 1e7), "q_vel": (1.0, 1e5)}

    def gains(self, ts: float) -> np.ndarray:
        """(k_pos, k_vel) of the double integrator's discrete LQR at the sample period `ts`."""
        p = self.params
        A = np.array([[1.0, ts], [0.0, 1.0]])
        B = np.array([[ts * ts / 2], [ts]])
        Q, R = np.diag([p.q_pos, p.q_vel]), np.array([[p.r]])
        P = linalg.solve_discrete_are(A, B, Q, R)
        return (np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A))[0]

    def reset(self, obs):
        super().reset(obs)
        self.k = self.gains(obs.ts)

    def step(self, obs):
        geo, q, v, e, edot, vd, ad = self._state(obs)
        # −K x with x = (q − q_d, ẋ − ẋ_d)
        return self.through_model(obs, geo, q, v, ad + self.k[0] * e + self.k[1] * edot, vd)
