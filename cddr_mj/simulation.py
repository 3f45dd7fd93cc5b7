"""The closed loop, one for every plant and controller: a discrete controller sampled
every Ts with a zero-order hold on the cable-rate command, J evaluated at the sampled
pose, and the integral of the error kept by the chosen rule."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .config import RunConfig
from .controllers import make_controller
from .kinematics import jacobian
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
            if not np.all(np.isfinite(v)):
                raise PlantError(f"controller output is not finite at t={t[k]:.3f} s")
            ldot = jacobian(p, anchors) @ v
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
