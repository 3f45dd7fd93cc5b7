"""Inverse dynamics along a run's reference: the wrench the cables must exert, the tensions
that exert it (the run's tension method, within its band) and the motor pulls behind them,
on the record grid (`cddr_mj.inverse_dynamics(cfg)`, `python -m cddr_mj.dynamics`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cddr_mj.control.references import reference_acceleration, run_reference
from cddr_mj.core.lazy import pandas as pd
from cddr_mj.model import dynamics
from cddr_mj.model.config import RunConfig


@dataclass(frozen=True)
class InverseDynamicsResult:
    """Per grid time t (N,): the reference pose (N, m), twist and its rate, the wrench (N, m),
    the tensions and the motor pulls (N, n; N at the cable, or N m at the motor where the robot
    file has a [winch] table: `torque_unit`), whether a distribution exists (N,), and the
    intervals where none does [(t0, t1), ...]."""

    config: RunConfig
    t: np.ndarray
    pose: np.ndarray
    twist: np.ndarray
    accel: np.ndarray
    wrench: np.ndarray
    tensions: np.ndarray
    pulls: np.ndarray
    torques: np.ndarray
    torque_unit: str
    feasible: np.ndarray
    band: tuple

    @property
    def intervals(self) -> list[tuple[float, float]]:
        """(first, last) grid time of each run of infeasible samples."""
        bad = ~self.feasible
        out = []
        i = 0
        while i < len(bad):
            if bad[i]:
                j = i
                while j + 1 < len(bad) and bad[j + 1]:
                    j += 1
                out.append((float(self.t[i]), float(self.t[j])))
                i = j + 1
            else:
                i += 1
        return out

    def to_dataframe(self):
        """tensions.csv's columns: t, tension_i, torque_i, feasible."""
        n = self.tensions.shape[1]
        cols = {"t": self.t}
        cols.update({f"tension_{i + 1}": self.tensions[:, i] for i in range(n)})
        cols.update({f"torque_{i + 1}": self.torques[:, i] for i in range(n)})
        cols["feasible"] = self.feasible.astype(int)
        return pd.DataFrame(cols)

    def describe(self) -> str:
        iv = self.intervals
        if not iv:
            return (f"a tension distribution exists at every one of the {len(self.t)} grid points "
                    f"(t in [{self.band[0]:g}, {self.band[1]:g}] N)")
        spans = ", ".join(f"{a:.3f}–{b:.3f} s" for a, b in iv[:5]) + (f" and {len(iv) - 5} more" if len(iv) > 5 else "")
        return (f"no tension distribution within [{self.band[0]:g}, {self.band[1]:g}] N at "
                f"{int(np.sum(~self.feasible))} of {len(self.t)} grid points: {spans}")


def reference_motion(cfg: RunConfig, t=None):
    """The reference's pose, twist (a spatial body's ω in the world frame) and the twist's
    rate on the record grid (or at the times t)."""
    ref = run_reference(cfg)
    if t is None:
        n = cfg.n_samples * cfg.steps_per_sample
        t = np.arange(n + 1) * cfg.robot.timestep
    pose, rate = (np.asarray(a, dtype=float) for a in ref(t))
    acc = reference_acceleration(ref, t)
    geo = cfg.robot.geometry
    return np.asarray(t, dtype=float), pose, geo.twist_of_pose_rate(pose, rate), geo.twist_of_pose_rate(pose, acc)


def inverse_dynamics(cfg: RunConfig) -> InverseDynamicsResult:
    """The inverse dynamics of `cfg`'s reference on its robot with its physics parameters
    (tension band and method; the drive's reflected inertia, damping and friction)."""
    phys = cfg.physics
    geo = phys.geometry
    t, pose, twist, accel = reference_motion(cfg)
    lo, hi = phys.pretension, phys.t_high
    out = dynamics.inverse_dynamics(geo, pose, twist, accel, lo, hi, phys.tension_method, phys.drive)
    if geo.winch:  # the motor's torque: the pull times r/G
        _, gear, radius, _, _ = geo.winch
        torques, unit = out.torques * (radius / gear), "N m (motor)"
    else:
        torques, unit = out.torques, "N (motor-side pull at the cable; the robot file has no [winch] table)"
    return InverseDynamicsResult(cfg, t, pose, twist, accel, out.wrench, out.tensions, out.torques, torques, unit,
                                 np.asarray(out.feasible, dtype=bool) & np.all(np.isfinite(out.tensions), axis=-1),
                                 (lo, hi))
