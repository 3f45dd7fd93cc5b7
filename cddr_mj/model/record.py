"""The record of one closed-loop run: what the loop wrote, nothing computed from it."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from cddr_mj.core.spill import to_file
from cddr_mj.model.robot import pose_error

SAMPLE_FIELDS = ("t", "position", "reference", "reference_rate", "error", "integral", "command", "rates_cmd")
OPTIONAL_SAMPLE_FIELDS = ("tension_setpoint", "measured")
# cables with mass: their shapes (S, n, N + 1, 3) at the times t_shape (S,), saved whole
SHAPE_FIELDS = ("cable_shape", "t_shape")
DENSE_FIELDS = ("t_dense", "position_dense", "reference_dense", "lengths_dense", "rates_dense", "tension_dense",
                "platform_tension_dense", "rest_length_dense")


@dataclass(frozen=True)
class RunRecord:
    """Sample arrays have n rows (t_k = k Ts, k < n); dense arrays have n * Ts / dt + 1 rows
    on the physics-step grid (or every `dense_every`-th of them, when read back)."""

    plant: str
    controller: str
    ts: float
    dt: float
    t: np.ndarray  # (n,)
    position: np.ndarray  # (n, 2) P at the samples
    reference: np.ndarray  # (n, 2) Pd
    reference_rate: np.ndarray  # (n, 2) Pd_dot
    error: np.ndarray  # (n, 2)
    integral: np.ndarray  # (n, 2) the ∫e the controller used (NaN: it reports none)
    command: np.ndarray  # (n, 2) task-space v
    rates_cmd: np.ndarray  # (n, 4) commanded cable rates Ldot = J(P_k) v
    t_dense: np.ndarray  # (M,)
    position_dense: np.ndarray  # (M, 2)
    reference_dense: np.ndarray  # (M, 2)
    lengths_dense: np.ndarray  # (M, 4)
    rates_dense: np.ndarray  # (M, 4) actual cable rates
    tension_dense: np.ndarray | None  # (M, 4), plants with forces only
    t_min: float = 0.0  # N, the tension band the plant kept (0: no tension distribution)
    t_max: float = 0.0
    infeasible_samples: int = 0  # samples whose tension distribution was infeasible
    clipped_samples: int = 0  # samples where a commanded pull left [0, force limit] and was clipped
    tension_setpoint: np.ndarray | None = None  # (n, 4) t_des per sample, taut plants only
    disturbances: tuple = ()  # pushes (t0, duration, fx, fy) applied to the effector
    measured: np.ndarray | None = None  # (n, 2) the position the controller saw, when noise or delay
    # the robot's coordinates (the paper's robot: x, y; the arrays above then have m columns
    # for the pose and n for the cables) and its motion (robot.MOTIONS)
    coords: tuple = ("x", "y")
    motion: str = "planar_point"
    # cables with mass: the tension at the platform end (tension_dense is the winch end's) and
    # the unstretched length between the winch exit and the platform, (M, n); None otherwise
    platform_tension_dense: np.ndarray | None = None
    rest_length_dense: np.ndarray | None = None
    cable_shape: np.ndarray | None = None
    t_shape: np.ndarray | None = None

    @cached_property
    def error_dense(self) -> np.ndarray:
        """pd ⊖ p on the dense grid, computed once (a video reads it every frame)."""
        if self.motion in ("planar_point", "spatial_point"):
            return self.reference_dense - self.position_dense

        return pose_error(self.motion, self.reference_dense, self.position_dense)


def record_on_disk(r: RunRecord, folder: Path | str | None = None) -> RunRecord:
    """The record with its arrays (and error_dense where it was computed) moved into an
    unlinked file in `folder` (core.spill; arrays already there stay where they are): equal
    bit for bit, read-only, shared by forked workers without counting in each one's memory."""
    names = ([f.name for f in dataclasses.fields(r) if isinstance(getattr(r, f.name), np.ndarray)]
             + (["error_dense"] if "error_dense" in vars(r) else []))
    arrays = dict(zip(names, to_file([getattr(r, n) for n in names], folder)))
    error = arrays.pop("error_dense", None)
    out = dataclasses.replace(r, **arrays)
    if error is not None:
        vars(out)["error_dense"] = error  # cached_property's own slot
    return out


def on_disk(records: dict, folder: Path | str | None = None) -> dict:
    """The records {plant: {controller: RunRecord}}, each moved as `record_on_disk` moves it."""
    return {p: {c: record_on_disk(r, folder) for c, r in d.items()} for p, d in records.items()}
