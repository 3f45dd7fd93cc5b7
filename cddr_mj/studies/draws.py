"""A study's draws: each sample's values from its own generator seeded by (seed, sample), the
run config they make, and the spec checked by building every sample's config."""

from __future__ import annotations

from typing import Any

import numpy as np

from cddr_mj.model.config import PHYSICS_FIELDS, PhysicsParams, RunConfig
from cddr_mj.core.errors import ConfigError
from cddr_mj.core.registry import plants
from cddr_mj.model.robot import load_robot
from cddr_mj.pipeline import api
from cddr_mj.studies.spec import Spec, read_spec


def parse_spec(d: dict, build: bool = True) -> Spec:
    """Validate a spec dictionary: field names, distributions, values — before anything runs
    (`build`: also every sample's config; a rerun builds only its row's)."""
    spec = read_spec(d)
    if not build:
        return spec
    # every field must name something real and every sample must be a valid config: build
    # them all before anything runs (cheap: no simulation)
    for scenario in spec.scenarios:
        for i in range(spec.n_samples):
            try:
                sample_config(spec, scenario, i)
            except ConfigError as exc:
                raise ConfigError(f"{exc}" if str(exc).startswith(("unknown field", "sample")) else
                                  f"sample {i} ({scenario}): {exc}") from None
    return spec


def draw(u: dict, rng: np.random.Generator, size=None):
    dist = u["dist"]
    if dist == "uniform":
        x = rng.uniform(u["low"], u["high"], size)
    elif dist == "normal":
        x = rng.normal(u.get("mean", 0.0), u["std"], size)
    else:
        x = u["mean"] * np.exp(rng.normal(0.0, u["sigma"], size))
    if "low" in u and dist != "uniform":
        x = np.maximum(x, u["low"])
    if "high" in u and dist != "uniform":
        x = np.minimum(x, u["high"])
    return x


def sample_values(spec: Spec, sample: int) -> dict[str, Any]:
    """The field values of one sample: its grid point, then its own draws."""
    pts = spec.grid_points
    per = spec.samples if spec.uncertain else 1
    values = dict(pts[sample // per])
    rng = np.random.default_rng([spec.seed, sample])
    for k in sorted(spec.uncertain):  # sorted: the draw order is part of the spec, not of dict order
        u = spec.uncertain[k]
        if k == "robot.anchor_error":  # every coordinate of every anchor (the paper's robot: 4 x 2)
            values[k] = [float(v) for v in draw(u, rng, _anchor_coords(spec.robot))]
        elif k == "push.force":
            values[k] = float(draw(u, rng))
            values["push.angle"] = float(rng.uniform(0.0, 2 * np.pi))
        else:
            values[k] = float(draw(u, rng))
    return values


def _anchor_coords(robot: str) -> int:

    geo = load_robot(robot)
    return geo.n * (2 if geo.planar else 3)


def _set(cfg_dict: dict, dotted: str, value) -> None:
    parts = dotted.split(".")
    if parts[0] == "robot" and len(parts) == 2 and parts[1] in PHYSICS_FIELDS:
        # robot.kv, robot.pretension, ...: the physics plant's parameters (version 0.3.0 kept them in robot)
        owner = [n for n in cfg_dict["plant_params"] if plants.params_class(n) is PhysicsParams]
        if not owner:
            raise ConfigError(f"{dotted} is a parameter of the physics plant, which this study does not run "
                              f"(plants: {', '.join(cfg_dict['plant_params'])})")
        parts = ["plant_params", owner[0], parts[1]]
    if parts[0] == "controller" and len(parts) == 3:
        parts = ["controller_params", parts[1], parts[2]]
    elif parts[0] == "plant" and len(parts) == 3:
        parts = ["plant_params", parts[1], parts[2]]
    d = cfg_dict
    for p in parts[:-1]:
        if not isinstance(d, dict) or p not in d or d[p] is None:
            raise ConfigError(f"unknown field {dotted!r}: no {p!r} (fields are robot.*, scenario.*, timing.*, "
                              "controller.<name>.<param>, plant.<name>.<param>)")
        d = d[p]
    if not isinstance(d, dict) or parts[-1] not in d:
        raise ConfigError(f"unknown field {dotted!r}: {'.'.join(parts[:-1]) or 'config'} has no {parts[-1]!r}")
    d[parts[-1]] = value


def sample_config(spec: Spec, scenario: str, sample: int):
    """The RunConfig of one (sample, scenario): every controller and plant of the spec."""

    kw = {"controllers": spec.controllers, "plants": spec.plants, "enabled": False, "figures": False,
          "robot": spec.robot}
    for key in ("plant.physics.winch", "robot.winch"):  # the winch kind decides which controllers a config takes
        if key in spec.base:
            kw["winch"] = spec.base[key]
    if spec.duration is not None:
        kw["duration"] = spec.duration
    base = api.config(scenario, **kw).to_dict()
    values = {**spec.base, **sample_values(spec, sample)}
    base["scenario"]["seed"] = int(np.random.default_rng([spec.seed, sample, 1]).integers(2**31))  # noise per sample
    for k, v in values.items():
        if k == "robot.anchor_error":
            dim = len(base["robot"]["anchors"][0])
            base["robot"]["anchor_offsets"] = [list(v[dim * i: dim * (i + 1)]) for i in range(len(v) // dim)]
        elif k == "push.force":
            dur = base["scenario"]["duration"]
            a = values["push.angle"]
            base["scenario"]["disturbances"] = [[dur / 2, 0.2, v * np.cos(a), v * np.sin(a)]]
        elif k == "push.angle":
            continue
        elif k == "scenario.seed":
            continue
        elif k == "scenario.delay":
            _set(base, k, int(v))
        else:
            _set(base, k, v)
    try:
        return RunConfig.from_dict(base)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"sample {sample}: {exc}") from None


def applied_values(cfg) -> dict:
    """What a row's run applied, every value (not the draws they came from): each anchor
    offset, the integer delay, the noise seed and std, the push's time, duration and force,
    mass and kv."""
    r, sc = cfg.physics, cfg.scenario
    out = {"applied.mass": r.mass, "applied.kv": r.kv, "applied.delay": int(sc.delay), "applied.seed": int(sc.seed),
           "applied.sensor_noise": float(sc.sensor_noise)}
    coords = "xyz"
    for i, off in enumerate(r.anchor_offsets or ()):
        for c, v in zip(coords, off):
            out[f"applied.anchor_{i + 1}_d{c}"] = float(v)
    for k, (t0, dur, fx, fy) in enumerate(sc.disturbances or ()):
        pre = "applied.push" if k == 0 else f"applied.push_{k + 1}"
        out.update({f"{pre}.t0": t0, f"{pre}.duration": dur, f"{pre}.fx": fx, f"{pre}.fy": fy})
    return out
