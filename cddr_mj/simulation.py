"""The closed loop, one for every plant and controller: a discrete controller sampled
every Ts with a zero-order hold on the cable-rate command, J evaluated at the sampled
pose, and the integral of the error kept by the chosen rule."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .config import RunConfig
from .controllers import make_controller
from .kinematics import cable_lengths, cable_rates
from .plants import PlantError, make_plant
from .trajectories import make_reference


class SimulationError(RuntimeError):
    """A run stopped; the message names controller, plant and time."""


@dataclass(frozen=True)
class Trajectory:
    """The record of one closed-loop run. Sample arrays have n rows (t_k = k Ts, k < n);
    dense arrays have n * Ts / dt + 1 rows on the physics-step grid."""

    plant: str
    controller: str
    ts: float
    dt: float
    t: np.ndarray  # (n,)
    position: np.ndarray  # (n, 2) P at the samples
    reference: np.ndarray  # (n, 2) Pd
    reference_rate: np.ndarray  # (n, 2) Pd_dot
    error: np.ndarray  # (n, 2)
    integral: np.ndarray  # (n, 2) the ∫e the controller used
    command: np.ndarray  # (n, 2) task-space v
    rates_cmd: np.ndarray  # (n, 4) commanded cable rates Ldot = J(P_k) v
    t_dense: np.ndarray  # (M,)
    position_dense: np.ndarray  # (M, 2)
    reference_dense: np.ndarray  # (M, 2)
    lengths_dense: np.ndarray  # (M, 4)
    rates_dense: np.ndarray  # (M, 4) actual cable rates
    tension_dense: np.ndarray | None  # (M, 4), physics only

    @property
    def error_dense(self) -> np.ndarray:
        return self.reference_dense - self.position_dense


class Integral:
    """∫e as the controller sees it at sample k, by rule:
    forward:   I_k = Ts * sum_{j<k} e_j            (Simulink's default)
    backward:  I_k = Ts * sum_{j<=k} e_j
    trapezoid: I_k = Ts/2 * sum_{j<k} (e_j + e_{j+1})"""

    def __init__(self, rule: str, ts: float):
        self.rule, self.ts = rule, ts
        self.acc = np.zeros(2)
        self.prev: np.ndarray | None = None

    def value(self, e: np.ndarray) -> np.ndarray:
        if self.rule == "forward":
            return self.acc.copy()
        if self.rule == "backward":
            return self.acc + self.ts * e
        if self.prev is None:
            return self.acc.copy()
        return self.acc + 0.5 * self.ts * (self.prev + e)

    def commit(self, e: np.ndarray, used: np.ndarray) -> None:
        if self.rule == "trapezoid":
            self.acc, self.prev = used, e.copy()
        else:
            self.acc = self.acc + self.ts * e


def n_samples(cfg: RunConfig) -> int:
    return int(round(cfg.scenario.duration / cfg.timing.ts))


def simulate(
    cfg: RunConfig,
    controller: str,
    plant: str,
    progress: Callable[[int], None] | None = None,
) -> Trajectory:
    """Run `controller` on `plant` for the scenario of `cfg`."""
    ts = cfg.timing.ts
    n = n_samples(cfg)
    anchors = np.asarray(cfg.robot.anchors, dtype=float)
    ref = make_reference(cfg.scenario)
    ctrl = make_controller(controller, cfg.gains)
    pl = make_plant(plant, cfg, n)
    integ = Integral(cfg.timing.integral_rule, ts)

    t = np.arange(n) * ts
    pd_all, pd_dot_all = ref(t)
    rec = {k: np.zeros((n, 2)) for k in ("position", "error", "integral", "command")}
    rates_cmd = np.zeros((n, 4))
    p = pl.reset(np.asarray(cfg.scenario.start, dtype=float))
    k = 0
    try:
        for k in range(n):
            e = pd_all[k] - p
            i_k = integ.value(e)
            v = np.asarray(ctrl(e, i_k, pd_dot_all[k]), dtype=float)
            if not np.isfinite(v).all():
                raise PlantError(f"controller output is not finite at t={t[k]:.3f} s")
            ldot = cable_rates(p, v, anchors)  # J(P_k) v
            rec["position"][k], rec["error"][k], rec["integral"][k], rec["command"][k] = p, e, i_k, v
            rates_cmd[k] = ldot
            p = pl.hold(ldot)
            integ.commit(e, i_k)
            if progress is not None:
                progress(1)
    except (PlantError, FloatingPointError) as exc:
        raise SimulationError(f"{controller} on the {plant} plant stopped at t={t[k]:.2f} s: {exc}") from None

    dense = pl.dense()
    t_dense = np.arange(len(dense["position"])) * cfg.robot.timestep
    return Trajectory(
        plant=plant,
        controller=controller,
        ts=ts,
        dt=cfg.robot.timestep,
        t=t,
        reference=pd_all,
        reference_rate=pd_dot_all,
        rates_cmd=rates_cmd,
        t_dense=t_dense,
        position_dense=dense["position"],
        reference_dense=ref(t_dense)[0],
        lengths_dense=dense["lengths"],
        rates_dense=dense["rates"],
        tension_dense=dense.get("tension"),
        **rec,
    )


def simulate_continuous(cfg: RunConfig, controller: str) -> Trajectory:
    """The kinematic plant under continuous control (no sampling, no hold): with J taken at
    the current pose, J* J = I and the closed loop is Pdot = v(e, ∫e, Pd_dot), d∫e/dt = e,
    integrated with RK45 at the configured tolerances and read on the dense grid. For the
    assumption study: what the paper's numbers would be without the 0.1 s sample."""
    from scipy.integrate import solve_ivp

    dt = cfg.robot.timestep
    steps = cfg.steps_per_sample
    n = n_samples(cfg)
    t_dense = np.arange(n * steps + 1) * dt
    ref = make_reference(cfg.scenario)
    ctrl = make_controller(controller, cfg.gains)
    knots = ref.knots_t
    bounds = sorted({0.0, float(t_dense[-1]), *[float(k) for k in knots if 0.0 < k < t_dense[-1]]})

    def rhs(t, y):
        pd, pd_dot = ref(t)
        e = pd - y[:2]
        return np.concatenate([ctrl(e, y[2:], pd_dot), e])

    y = np.concatenate([np.asarray(cfg.scenario.start, dtype=float), np.zeros(2)])
    out = np.zeros((len(t_dense), 4))
    out[0] = y
    # integrate piece by piece between the reference's knots, where Pd_dot jumps
    for t0, t1 in zip(bounds[:-1], bounds[1:]):
        sel = (t_dense > t0) & (t_dense <= t1)
        sol = solve_ivp(rhs, (t0, t1), y, method="RK45", rtol=cfg.timing.rtol, atol=cfg.timing.atol,
                        t_eval=t_dense[sel])
        if sol.status != 0:
            raise SimulationError(f"{controller} under continuous control failed at t={sol.t[-1]:.2f} s: {sol.message}")
        out[sel] = sol.y.T
        y = sol.y[:, -1]
    p, integ = out[:, :2], out[:, 2:]
    pd_dense, pd_dot_dense = ref(t_dense)
    e = pd_dense - p
    v = np.asarray(ctrl(e, integ, pd_dot_dense), dtype=float)
    idx = np.arange(n) * steps
    anchors = np.asarray(cfg.robot.anchors, dtype=float)
    rates = cable_rates(p, v, anchors)
    return Trajectory(
        plant="kinematic-continuous", controller=controller, ts=dt, dt=dt,
        t=t_dense[idx], position=p[idx], reference=pd_dense[idx], reference_rate=pd_dot_dense[idx],
        error=e[idx], integral=integ[idx], command=v[idx],
        rates_cmd=rates[idx],
        t_dense=t_dense, position_dense=p, reference_dense=pd_dense,
        lengths_dense=cable_lengths(p, anchors), rates_dense=rates,
        tension_dense=None,
    )
