"""A study's spec: what it varies (grids, distributions), over which scenarios, controllers and
plants; its checks, its hash, and the numbering of its rows (sample, scenario, controller,
plant)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cddr_mj.model.config import DEFAULT_CONTROLLERS, DEFAULT_PLANTS, DEFAULT_SCENARIO
from cddr_mj.core.documents import read_document
from cddr_mj.core.errors import ConfigError
from cddr_mj.core.paperdata import ROBUSTNESS


PROG = "python -m cddr_mj.study"


DISTS = ("uniform", "normal", "lognormal")


# each distribution's parameters: (required, accepted)
DIST_PARAMS = {"uniform": (("low", "high"), ("low", "high")),
               "normal": (("std",), ("mean", "std", "low", "high")),
               "lognormal": (("mean", "sigma"), ("mean", "sigma", "low", "high"))}


METRIC_COLUMNS = ("ise_x", "ise_y", "ise", "iae_x", "iae_y", "max_deviation", "final_error", "rate_cmd_rms",
                  "tension_min", "tension_max", "slack_fraction", "push_peak_deviation", "push_recovery_time_s")


BUILTIN = {"robustness": ROBUSTNESS}


@dataclass(frozen=True)
class Spec:
    name: str
    scenarios: tuple[str, ...]
    controllers: tuple[str, ...]
    plants: tuple[str, ...]
    duration: float | None
    samples: int
    seed: int
    base: dict = field(default_factory=dict)
    robot: str = "cddr4"  # a library robot or a robot file (robot.load_robot)
    grid: dict = field(default_factory=dict)
    uncertain: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @property
    def grid_points(self) -> list[dict]:
        keys = list(self.grid)
        pts = [{}]
        for k in keys:
            pts = [{**p, k: v} for p in pts for v in self.grid[k]]
        return pts

    @property
    def n_samples(self) -> int:
        """Samples: every grid point times `samples` Monte Carlo draws (1 draw without uncertainty)."""
        return len(self.grid_points) * (self.samples if self.uncertain else 1)


def _number(x, what):
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not np.isfinite(x):
        raise ConfigError(f"{what} must be a finite number, got {x!r}")
    return float(x)


def read_spec(d: dict) -> Spec:
    """Validate a spec dictionary's keys, field names, distributions and values (draws.parse_spec
    also builds every sample's config)."""
    known = {"name", "scenarios", "controllers", "plants", "duration", "samples", "seed", "base", "grid", "uncertain",
             "robot"}
    if not isinstance(d, dict):
        raise ConfigError("a study spec is a table of keys (scenarios, controllers, ...)")
    bad = sorted(set(d) - known)
    if bad:
        raise ConfigError(f"study spec has no key {bad[0]!r}; it has {', '.join(sorted(known))}")
    for key in ("base", "grid", "uncertain"):
        if key in d and not isinstance(d[key], dict):
            raise ConfigError(f"study spec: {key} must be a table of fields, got {type(d[key]).__name__}")
    for key in ("scenarios", "controllers", "plants"):
        if key in d and (not isinstance(d[key], (list, tuple)) or not all(isinstance(v, str) for v in d[key])):
            raise ConfigError(f"study spec: {key} must be a list of names")
    for key in ("samples", "seed"):
        v = d.get(key, 0)
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ConfigError(f"--{key} must be a whole number >= 0, got {v!r}")
    for k, v in dict(d.get("grid", {})).items():
        if not isinstance(v, (list, tuple)):
            raise ConfigError(f"grid field {k!r} must be a list of values")
    for k, v in dict(d.get("uncertain", {})).items():
        if not isinstance(v, dict):
            raise ConfigError(f"uncertain field {k!r} must be a table (dist, and its parameters)")
    both = sorted(set(d.get("grid", {})) & set(d.get("uncertain", {})))
    if both:
        raise ConfigError(f"field {both[0]!r} is both on the grid and uncertain: the draws would overwrite the grid's "
                          "values; keep it in one")
    spec = Spec(
        name=str(d.get("name", "study")),
        scenarios=tuple(d.get("scenarios", (DEFAULT_SCENARIO,))),
        controllers=tuple(d.get("controllers", DEFAULT_CONTROLLERS)),
        plants=tuple(d.get("plants", DEFAULT_PLANTS)),
        duration=None if d.get("duration") is None else _number(d["duration"], "duration"),
        samples=int(d.get("samples", 1)),
        seed=int(d.get("seed", 0)),
        base=dict(d.get("base", {})),
        robot=str(d.get("robot", "cddr4")),
        grid={k: list(v) for k, v in dict(d.get("grid", {})).items()},
        uncertain={k: dict(v) for k, v in dict(d.get("uncertain", {})).items()},
    )
    if spec.samples < 1:
        raise ConfigError(f"--samples must be >= 1, got {spec.samples}")
    if spec.n_samples > MAX_SAMPLES:
        raise ConfigError(f"the study has {spec.n_samples} samples (grid × --samples), more than the {MAX_SAMPLES} this "
                          "tool runs; lower --samples or the grid")
    for k, v in spec.grid.items():
        if not v:
            raise ConfigError(f"grid field {k!r} has no values")
    for k, u in spec.uncertain.items():
        dist = u.get("dist")
        if dist not in DISTS:
            raise ConfigError(f"uncertain field {k!r}: dist must be one of {', '.join(DISTS)}, got {dist!r}")
        need, takes = DIST_PARAMS[dist]
        for n in need:
            if n not in u:
                raise ConfigError(f"uncertain field {k!r}: a {dist} distribution needs {', '.join(need)}")
        extra = sorted(set(u) - {"dist", *takes})
        if extra:
            raise ConfigError(f"uncertain field {k!r}: a {dist} distribution takes {', '.join(takes)}, not {extra[0]!r}")
        for n, x in u.items():
            if n != "dist":
                _number(x, f"uncertain field {k!r} {n}")
        if "low" in u and "high" in u and not u["low"] <= u["high"]:
            raise ConfigError(f"uncertain field {k!r}: low ({u['low']:g}) must not exceed high ({u['high']:g})")
        for n in ("std", "sigma"):
            if n in u and u[n] < 0:
                raise ConfigError(f"uncertain field {k!r}: {n} must be >= 0, got {u[n]:g}")
        if dist == "lognormal" and u["mean"] <= 0:
            raise ConfigError(f"uncertain field {k!r}: a lognormal's mean (its median) must be > 0, got {u['mean']:g}")
    if not spec.scenarios or not spec.controllers or not spec.plants:
        empty = next(k for k in ("scenarios", "controllers", "plants") if not getattr(spec, k))
        raise ConfigError(f"study spec: {empty} is empty; name at least one")
    return spec


MAX_SAMPLES = 100_000  # a study beyond this is surely a typo (it would validate for minutes)


def row_id(spec: Spec, sample: int, scenario: str, controller: str, plant: str) -> int:
    """A row's stable id: its place in (sample, scenario, controller, plant) order of the spec."""
    ns, nc, npl = len(spec.scenarios), len(spec.controllers), len(spec.plants)
    return ((sample * ns + spec.scenarios.index(scenario)) * nc + list(spec.controllers).index(controller)) * npl + \
        list(spec.plants).index(plant)


def row_of(spec: Spec, row: int) -> tuple[int, str, str, str]:
    """(sample, scenario, controller, plant) of a row id (the inverse of row_id)."""
    ns, nc, npl = len(spec.scenarios), len(spec.controllers), len(spec.plants)
    total = spec.n_samples * ns * nc * npl
    if not 0 <= row < total:
        raise ConfigError(f"row {row} is not in this study (rows 0..{total - 1})")
    row, p = divmod(row, npl)
    row, c = divmod(row, nc)
    sample, s = divmod(row, ns)
    return sample, spec.scenarios[s], spec.controllers[c], spec.plants[p]


def parse_spec_light(d: dict) -> Spec:
    return Spec(**{**d, "scenarios": tuple(d["scenarios"]), "controllers": tuple(d["controllers"]),
                   "plants": tuple(d["plants"])})


def spec_hash(spec: Spec) -> str:
    return hashlib.sha256(json.dumps(spec.to_dict(), sort_keys=True).encode()).hexdigest()[:16]


def batches(spec: Spec, size: int) -> list[list[int]]:
    n = spec.n_samples
    return [list(range(s, min(n, s + size))) for s in range(0, n, size)]


def load_spec(arg: str) -> dict:
    if arg in BUILTIN:
        return json.loads(json.dumps(BUILTIN[arg]))
    p = Path(arg)
    d = read_document(p, "study spec", unreadable=lambda exc: f"no built-in study {arg!r} (built-ins: "
                      f"{', '.join(BUILTIN)}) and cannot read it as a file: {exc.strerror}")
    if not isinstance(d, dict):
        raise ConfigError(f"study spec {p} must be a table of keys (scenarios, controllers, ...), not a "
                          f"{type(d).__name__}")
    return d
