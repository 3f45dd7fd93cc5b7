"""The Python API for notebooks and scripts (exported from `cddr_mj`):

    cfg = cddr_mj.config(scenario="step", duration=10, controllers=("pi", MySTSMC), kp=5)
    res = cddr_mj.simulate(cfg, "pi", "physics")      # one controller on one plant
    res.metrics(); res.to_dataframe(); fig = res.plot()  # saving a figure is fig.savefig(...)
    results = cddr_mj.run(cfg)                          # every controller on every plant
    results.save("runs")                                # a complete run directory
    again = cddr_mj.load_run("runs/step-...")           # read one back

Controllers, references and plants may be registered names, user classes (registered on
the way) or "path/to/file.py:ClassName" strings."""

from __future__ import annotations

import sys
import zipfile
import zlib
import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cddr_mj.model.config import (
    DEFAULT_CONTROLLERS,
    DEFAULT_PLANTS,
    DEFAULT_SCENARIO,
    OutputConfig,
    RobotConfig,
    RunConfig,
    ScenarioConfig,
    TimingConfig,
    VideoConfig,
    robot_reference_defaults,
)
from cddr_mj.model.robot import DEFAULT_ROBOT
from cddr_mj.core.errors import ConfigError
from cddr_mj.model.record import DENSE_FIELDS, OPTIONAL_SAMPLE_FIELDS, SAMPLE_FIELDS, SHAPE_FIELDS, RunRecord
from cddr_mj.core.registry import controllers, ideal_plant, plants, references
from cddr_mj.analysis.metrics import metrics
from cddr_mj.pipeline.experiment import Results, analyse, record_frame, run_all, validate
from cddr_mj.outputs.plots import figure
from cddr_mj.outputs.tables import comparison_pairs
from cddr_mj.sim.simulation import simulate as _simulate
from cddr_mj.core.lazy import pandas as pd


def _spec(reg, x) -> str:
    """A name for a registry from a name, a spec string or a class (registered here)."""
    if isinstance(x, str):
        reg.resolve(x)
        return x
    if isinstance(x, type):
        reg.register(x, replace=True)
        return x.name
    raise ConfigError(f"expected a {reg.kind} name, 'file.py:Class' or a class, got {x!r}")


def config(scenario: str | type = DEFAULT_SCENARIO, **kw) -> RunConfig:
    """A RunConfig from keyword arguments: `scenario` (a reference name, spec or class),
    `controllers`, `plants` (names, specs or classes), any field of ScenarioConfig,
    RobotConfig, TimingConfig, VideoConfig or OutputConfig by name, any reference
    parameter (target=..., side=...), and controller parameters: a name shared by several
    controllers' Params (kp, lam, ...) sets it in each; `params={"smc": {"lam": 0.7}}` sets
    one controller's (or plant's) own."""
    kw = dict(kw)
    if "robot" in kw:  # config(robot="kntu" | "my_robot.toml"): RobotConfig.name
        if "name" in kw:
            raise ConfigError("give the robot once: robot=... (name= is the same field)")
        kw["name"] = kw.pop("robot")
    ctrl = kw.pop("controllers", None)
    ctrl_specs = tuple(_spec(controllers, c) for c in (ctrl or DEFAULT_CONTROLLERS))
    pl_specs = tuple(_spec(plants, p) for p in kw.pop("plants", DEFAULT_PLANTS))
    kind = _spec(references, scenario)
    own = kw.pop("params", {}) or {}
    ref_name = references.resolve(kind)

    def take(cls):
        names = {f.name for f in dataclasses.fields(cls)} if cls is not None else set()
        return {k: kw.pop(k) for k in list(kw) if k in names}

    ref_cls = references.params_class(ref_name)
    ref_vals = {**robot_reference_defaults(kw.get("name", DEFAULT_ROBOT), ref_name), **take(ref_cls)}
    ref_vals.update(own.pop(ref_name, {}))
    sc = ScenarioConfig(kind=kind, params=references.make_params(ref_name, ref_vals), **take(ScenarioConfig))
    robot = RobotConfig(**take(RobotConfig))
    timing = TimingConfig(**take(TimingConfig))
    vid = take(VideoConfig)
    out = take(OutputConfig)
    if "video" in out:  # video=False: no video (OutputConfig's `video` is the VideoConfig itself)
        flag = out.pop("video")
        if not isinstance(flag, bool):
            raise ConfigError(f"video must be True or False, got {flag!r}")
        vid.setdefault("enabled", flag)
    output = OutputConfig(video=VideoConfig(**vid), **out)
    cnames = [controllers.resolve(c) for c in ctrl_specs]
    pnames = [plants.resolve(p) for p in pl_specs]
    shared = dict(kw)
    used = set()

    def params(reg, name):
        cls = reg.params_class(name)
        fields = {f.name for f in dataclasses.fields(cls)} if cls is not None else set()
        vals = {k: v for k, v in shared.items() if k in fields}
        used.update(vals)
        vals.update(own.pop(name, {}))
        return reg.make_params(name, vals)

    cp = {n: params(controllers, n) for n in cnames}
    pp = {n: params(plants, n) for n in pnames}
    unknown = sorted(set(shared) - used)
    if unknown:
        raise ConfigError(f"no chosen part or config has a field {unknown[0]!r}")
    if own:
        raise ConfigError(f"params given for {', '.join(own)}, which is not a chosen controller, plant or reference")
    return RunConfig(scenario=sc, robot=robot, timing=timing, output=output, controllers=ctrl_specs, plants=pl_specs,
                     controller_params=cp, plant_params=pp)


@dataclass(frozen=True)
class SimulationResult:
    """One controller on one plant: the record and the config that made it."""

    config: RunConfig
    record: RunRecord

    @property
    def controller(self) -> str:
        return self.record.controller

    @property
    def plant(self) -> str:
        return self.record.plant

    @property
    def params(self):
        return self.config.controller_params[self.record.controller]

    def metrics(self) -> dict:

        return metrics(self.record)

    def to_dataframe(self):
        """The samples as a pandas DataFrame (one row per sample time)."""

        return record_frame(self.record)

    def dense_dataframe(self):
        """The dense record (every physics step) as a pandas DataFrame."""

        r = self.record
        cols = {"t": r.t_dense}
        for name in ("position_dense", "reference_dense"):
            a = getattr(r, name)
            for j, c in enumerate(r.coords):
                cols[f"{name[:-6]}_{c}"] = a[:, j]
        for i in range(r.lengths_dense.shape[1]):
            cols[f"length_{i + 1}"] = r.lengths_dense[:, i]
            if r.tension_dense is not None:
                cols[f"tension_{i + 1}"] = r.tension_dense[:, i]
        return pd.DataFrame(cols)

    def plot(self, kind: str = "xy"):
        """A matplotlib Figure: 'xy' (path), 'time' (x, y against time) or 'error'."""

        return figure(analyse(self.config, {self.plant: {self.controller: self.record}}), kind)


def simulate(cfg: RunConfig | None = None, controller: Any = None, plant: Any = None, **kw) -> SimulationResult:
    """One controller on one plant (default: cfg's first controller, the ideal plant).
    `cfg` defaults to `config(**kw)`; the controller and plant need not be among cfg's
    (their registered default parameters are then used)."""

    if controller is None:
        controller = cfg.controllers[0] if cfg is not None else DEFAULT_CONTROLLERS[0]
    c, p = _spec(controllers, controller), _spec(plants, plant if plant is not None else ideal_plant())
    if cfg is None:
        cfg = config(controllers=(c,), plants=(p,), **kw)
    elif kw:
        raise ConfigError("give either a config or keyword arguments, not both")
    cn, pn = controllers.resolve(c), plants.resolve(p)
    if cn not in cfg.controller_params or pn not in cfg.plant_params:
        cfg = dataclasses.replace(cfg, controllers=tuple(dict.fromkeys((*cfg.controllers, c))),
                                  plants=tuple(dict.fromkeys((*cfg.plants, p))))
    validate(cfg)
    return SimulationResult(cfg, _simulate(cfg, c, p))


def run(cfg: RunConfig | None = None, *, workers: int = 1, **kw):
    """Every controller of `cfg` on every plant -> Results (`.save(dir)`, `.metrics`,
    `.to_dataframe()`, `.metrics_frame()`, `.plot(kind)`)."""

    if cfg is None:
        cfg = config(**kw)
    elif kw:
        raise ConfigError("give either a config or keyword arguments, not both")
    return run_all(cfg, workers=workers)


def _is_spec(x) -> bool:
    """A class spec (path/to/file.py:Class or module:Class), not a registered name."""
    return isinstance(x, str) and ":" in x


def _is_name(x) -> bool:
    return isinstance(x, str) and x.isidentifier()


def _stand_in(kind: str, name: str, spec: str, forces: bool = False, recorded=None) -> type:
    """A registered stand-in for a plug-in that load_run did not load: its name, no Params,
    nothing of its code (a controller or plant that refuses to run; a reference that
    replays the recorded one)."""
    def refuse(self, *a, **k):
        raise ConfigError(f"the {kind} {spec} was not loaded (its code was not run): load_run(DIR, plugins=True) "
                          "runs it")

    attrs = {"name": name, "label": name, "kind": kind, "Params": None, "__module__": __name__}
    if kind == "controller":
        attrs.update(step=refuse, reset=refuse, __init__=lambda self, *a: None)
    elif kind == "plant":
        attrs.update(forces=forces, ideal=False, reset=refuse, hold=refuse, dense=refuse,
                     __init__=lambda self, *a: None)
    else:
        t, pd, pd_dot = recorded

        def call(self, tt):
            tt = np.asarray(tt, dtype=float)
            cols = lambda a: np.stack([np.interp(tt, t, a[:, i]) for i in range(a.shape[1])], axis=-1)  # noqa: E731
            return cols(pd), cols(pd_dot)

        attrs.update(__init__=lambda self, *a: None, __call__=call)
    return type(f"Unloaded{kind.title()}", (), attrs)


def _without_plugins(d: Path, doc: dict, met: dict, npz: dict) -> dict:
    """config.json's config with each plug-in it names that this process has not loaded
    replaced by a stand-in of the name the run recorded (no code from the directory runs),
    and one line on stderr saying so."""
    cfg = dict(doc["config"])
    runs = met.get("runs", {})
    names = doc.get("names") if isinstance(doc.get("names"), dict) else {}
    given_c, given_p = list(cfg.get("controllers", ())), list(cfg.get("plants", ()))

    def recorded(given, found):
        """Each given part's recorded name where config.json has no `names` (before 0.5): the
        names in the records that no plain name takes, in the order found."""
        rest = iter([n for n in found if n not in given])
        return [g if not _is_spec(g) else next(rest, g) for g in given]

    found_c = list(dict.fromkeys(c for r in runs.values() for c in r))
    ctrl_names = names.get("controllers") if len(names.get("controllers") or ()) == len(given_c) \
        else recorded(given_c, found_c)
    plant_names = names.get("plants") if len(names.get("plants") or ()) == len(given_p) else recorded(given_p, list(runs))
    said = []
    regs = {"controller": controllers, "plant": plants, "reference": references}

    def known(kind, spec):
        return spec in regs[kind]._specs

    ctrls = list(cfg.get("controllers", ()))
    params = dict(cfg.get("controller_params") or {})
    for i, spec in enumerate(ctrls):
        if _is_spec(spec) and not known("controller", spec) and _is_name(ctrl_names[i]):
            name = ctrl_names[i]
            controllers.register(_stand_in("controller", name, spec), replace=True)
            ctrls[i] = name
            params.pop(name, None)
            said.append(f"controller {spec}")
    pls = list(cfg.get("plants", ()))
    pparams = dict(cfg.get("plant_params") or {})
    for i, spec in enumerate(pls):
        if _is_spec(spec) and not known("plant", spec) and _is_name(plant_names[i]):
            name = plant_names[i]
            forces = any(f"{name}__{c}__tension_dense" in npz for c in ctrl_names)
            plants.register(_stand_in("plant", name, spec, forces), replace=True)
            pls[i] = name
            pparams.pop(name, None)
            said.append(f"plant {spec}")
    sc = dict(cfg.get("scenario") or {})
    kind = sc.get("kind")
    if _is_spec(kind) and not known("reference", kind) and runs:
        p0 = next(iter(runs))
        pre = f"{p0}__{next(iter(runs[p0]))}__"
        rec = (npz[pre + "t"], npz[pre + "reference"], npz[pre + "reference_rate"]) if pre + "reference_rate" in npz \
            else (npz[pre + "t"], npz[pre + "reference"], np.zeros_like(npz[pre + "reference"]))
        name = names.get("reference") if _is_name(names.get("reference")) else \
            "recorded_" + "".join(ch if ch.isalnum() else "_" for ch in kind.rpartition(":")[2]).lower()
        references.register(_stand_in("reference", name, kind, recorded=rec), replace=True)
        sc["kind"], sc["params"] = name, {}
        said.append(f"reference {kind}")
    if said:
        print(f"load_run: {d} names the plug-in {', '.join(said)}; its code was not run (the stand-in replays the "
              "records; load_run(DIR, plugins=True) runs it)", file=sys.stderr)
    return {**doc, "config": {**cfg, "controllers": ctrls, "controller_params": params, "plants": pls,
                              "plant_params": pparams, "scenario": sc}}


def load_run(path: str | Path, plugins: bool = False):
    """Read a run directory back into Results: its config, metrics and records (the dense
    arrays as stored, every `dense_every`-th physics step). A run directory may come from
    someone else: the plug-in files its config names (a controller, plant or reference given
    as path/to/file.py:Class) are not imported unless `plugins=True`; stand-ins of their
    recorded names take their place (one line on stderr says so), enough for the records,
    metrics, tables, figures and replay."""


    d = Path(path)
    try:
        cfg_doc = json.loads((d / "config.json").read_text(encoding="utf-8"))
        met = json.loads((d / "metrics.json").read_text(encoding="utf-8"))
        if not zipfile.is_zipfile(d / "trajectories.npz"):  # truncated or foreign: np.load would leave it open
            raise ValueError("trajectories.npz is not a complete .npz file")
        if not isinstance(met, dict) or "runs" not in met or not isinstance(cfg_doc, dict) or "config" not in cfg_doc:
            raise ValueError("metrics.json has no runs, or config.json no config")
        with np.load(d / "trajectories.npz") as z:  # read whole, the file closed again
            npz = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, zlib.error) as exc:
        raise ConfigError(f"{d} is not a complete run directory: {exc}") from None
    if not plugins:
        cfg_doc = _without_plugins(d, cfg_doc, met, npz)
    cfg = RunConfig.from_record(cfg_doc, d)
    every = cfg.output.dense_every
    records: dict[str, dict[str, RunRecord]] = {}
    for plant, runs in met["runs"].items():
        for c in runs:
            pre = f"{plant}__{c}__"
            arrays = {k: npz[pre + k] for k in SAMPLE_FIELDS if pre + k in npz}
            arrays.update({k: (npz[pre + k] if pre + k in npz else None) for k in (*DENSE_FIELDS, *OPTIONAL_SAMPLE_FIELDS, *SHAPE_FIELDS)})
            if "reference_rate" not in arrays:  # round 1 did not store it
                arrays["reference_rate"] = np.full_like(arrays["reference"], np.nan)
            geo = cfg.robot.geometry
            records.setdefault(plant, {})[c] = RunRecord(plant=plant, controller=c, ts=cfg.timing.ts,
                                                         dt=cfg.robot.timestep * every, coords=geo.coords,
                                                         motion=geo.motion, **arrays)
    comparisons = {}
    for ideal, other in comparison_pairs(list(records)):
        key = f"{ideal}_vs_{other}"
        if key in met:
            comparisons[(ideal, other)] = met[key]
    return Results(cfg, records, met["runs"], comparisons)
