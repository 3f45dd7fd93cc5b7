"""Batched physics: B runs of one controller on the physics plant stepped in lock-step,
one `mujoco.rollout` call per sample period for all B (several models built from one
MjSpec, any number of threads), with the controllers vectorised over B where they are
laws (the built-ins, the fast fuzzy surface included). Each run's numbers equal those of
`simulate` for the same config (tested); a run that fails makes the batch fall back to
one `simulate` per run, so that the failure is named as usual."""

from __future__ import annotations

import zlib

import numpy as np

from .config import RunConfig
from .controllers import Observation, make_controller
from .plants import PhysicsPlant, PlantError
from .record import RunRecord
from .references import make_reference
from .registry import controllers as controller_registry
from .simulation import simulate
from .tension import distribute, structure_matrix


class BatchError(RuntimeError):
    pass


def _same(cfgs, what, get):
    v0 = get(cfgs[0])
    for c in cfgs[1:]:
        if get(c) != v0:
            raise BatchError(f"a batch needs one {what}")


def simulate_batch(cfgs: list[RunConfig], controller: str, nthread: int = 0) -> list[RunRecord]:
    """`simulate(cfg, controller, "physics")` for every cfg, stepped together."""

    groups: dict[int, list[int]] = {}  # runs with equal physics substeps step together
    for i, c in enumerate(cfgs):
        groups.setdefault(c.robot.physics_substeps, []).append(i)
    out: list = [None] * len(cfgs)
    for idx in groups.values():
        part = [cfgs[i] for i in idx]
        try:
            recs = _lockstep(part, controller, nthread)
        except PlantError:
            recs = [simulate(c, controller, PhysicsPlant.name) for c in part]
        for i, r in zip(idx, recs):
            out[i] = r
    return out


def _lockstep(cfgs, controller, nthread):
    from mujoco import rollout

    if not cfgs:
        return []
    _same(cfgs, "reference and timing", lambda c: (c.scenario.kind, c.scenario.params, c.scenario.duration,
                                                   c.scenario.start, c.timing, c.robot.timestep))
    _same(cfgs, "winch kind", lambda c: c.robot.winch)
    cname = controller_registry.resolve(controller)
    c0 = cfgs[0]
    B, n, ts = len(cfgs), c0.n_samples, c0.timing.ts
    ref = make_reference(c0.scenario)
    t = np.arange(n) * ts
    pd_all, pd_dot_all = (np.asarray(a, dtype=float) for a in ref(t))
    plants = [PhysicsPlant(c.robot, ts, n) for c in cfgs]
    any_push = any(c.scenario.disturbances for c in cfgs)
    for pl, c in zip(plants, cfgs):
        if any_push:
            pl.set_disturbances(c.scenario.disturbances or ((0.0, 1e-9, 0.0, 0.0),))
    specs = {pl._control_spec for pl in plants}
    if len(specs) != 1:
        raise BatchError("mixed control specs")
    control_spec = specs.pop()
    # controllers: one vectorised law per group of equal parameters, else one object per run
    params = [c.controller_params[cname] for c in cfgs]
    groups: dict = {}
    for b, p in enumerate(params):
        groups.setdefault(repr(p), []).append(b)
    ctrls = []
    for key, idx in groups.items():
        obj = make_controller(cname, params[idx[0]])
        if hasattr(obj, "law") and getattr(obj, "output", "velocity") == "velocity":
            ctrls.append((np.array(idx), obj, True))
        else:
            ctrls += [(np.array([b]), make_controller(cname, params[b]), False) for b in idx]
    anchors = np.array([c.robot.anchors for c in cfgs], dtype=float)  # (B, 4, 2) what the controllers know
    # sensing, as simulate draws it
    noise = np.zeros((B, n, 2))
    delay = np.array([c.scenario.delay for c in cfgs])
    sensing = np.array([c.scenario.sensor_noise > 0 or c.scenario.delay > 0 for c in cfgs])
    for b, c in enumerate(cfgs):
        if c.scenario.sensor_noise > 0:
            rng = np.random.default_rng([c.scenario.seed, zlib.crc32(f"{cname}/{PhysicsPlant.name}".encode())])
            noise[b] = rng.normal(0.0, c.scenario.sensor_noise, (n, 2))
    history = np.zeros((n, B, 2))
    measured = np.zeros((B, n, 2))
    p = np.array([pl.reset(np.asarray(c.scenario.start, dtype=float)) for pl, c in zip(plants, cfgs)])
    models = [pl.model for pl in plants]

    taut = np.array([c.robot.taut for c in cfgs])
    w_ff = np.array([pl.w_ff for pl in plants])
    t_lo = np.array([[pl.t_min] for pl in plants])
    t_hi = np.array([[pl.t_max] for pl in plants])
    one_method = len({c.robot.tension_method for c in cfgs}) == 1
    method = cfgs[0].robot.tension_method
    datas = [plants[i].data for i in range(max(1, min(nthread or 1, B)))]
    runner = rollout.Rollout(nthread=nthread)
    nstate = plants[0]._state0.shape[1]
    s = plants[0].nstep  # physics steps per sample (equal in the batch: simulate_batch groups by substeps)
    state0 = np.zeros((B, nstate))
    ctrl = np.zeros((B, s, plants[0]._ctrl.shape[2]))
    states = np.zeros((B, s, nstate))
    sens = np.zeros((B, s, models[0].nsensordata))
    rec = {k: np.zeros((B, n, 2)) for k in ("position", "error", "command")}
    rec["integral"] = np.full((B, n, 2), np.nan)
    rates_cmd = np.zeros((B, n, 4))
    err = np.seterr(over="raise", invalid="raise", divide="raise")
    try:
        for k in range(n):
            history[k] = p
            seen = np.where(sensing[:, None], history[np.maximum(0, k - delay), np.arange(B)] + noise[:, k], p)
            measured[:, k] = seen
            e = pd_all[k] - seen
            v = np.zeros((B, 2))
            for idx, obj, vec in ctrls:
                obs = Observation(k=k, t=float(t[k]), ts=ts, position=seen[idx] if vec else seen[idx[0]],
                                  reference=pd_all[k], reference_rate=pd_dot_all[k] if not vec else
                                  np.broadcast_to(pd_dot_all[k], (len(idx), 2)),
                                  error=e[idx] if vec else e[idx[0]], anchors=anchors[idx[0]])
                if k == 0:
                    obj.reset(obs)
                out = np.asarray(obj.step(obs), dtype=float)
                v[idx] = out
                used = getattr(obj, "last_integral", None)
                if used is not None:
                    rec["integral"][idx, k] = used
            if not np.isfinite(v).all():
                raise PlantError("controller output is not finite")
            d = seen[:, None, :] - anchors  # (B, 4, 2)
            ldot = (d[..., 0] * v[:, None, 0] + d[..., 1] * v[:, None, 1]) / np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2)
            rec["position"][:, k], rec["command"][:, k] = p, v
            rec["error"][:, k] = pd_all[k] - p
            rates_cmd[:, k] = ldot
            t_des = [None] * B
            if taut.any():  # every run's tension setpoint in one call
                d = distribute(structure_matrix(anchors, p), w_ff, t_lo, t_hi, method) if one_method else None
                if d is not None:
                    t_all = np.clip(np.nan_to_num(d.t, nan=0.0), t_lo, t_hi)
                    for b in np.flatnonzero(taut):
                        if not bool(d.feasible[b]):
                            plants[b].infeasible += 1
                        t_des[b] = t_all[b]
            for b, pl in enumerate(plants):
                ctrl[b] = pl.prepare(ldot[b], t_des[b])
                state0[b] = pl._state0[0]
            runner.rollout(models, datas, state0, ctrl, control_spec=control_spec,
                           nstep=s, skip_checks=True, state=states, sensordata=sens)
            for dat in datas:
                if dat.warning.number.any():
                    raise PlantError("MuJoCo warning in the batch")
            p = np.array([pl.absorb(states[b], sens[b]) for b, pl in enumerate(plants)])
    except (FloatingPointError, ZeroDivisionError, OverflowError, ValueError) as exc:
        raise PlantError(f"{type(exc).__name__}: {exc}") from None  # the per-run fallback names the run
    finally:
        np.seterr(**err)
        if hasattr(runner, "close"):
            runner.close()
    out = []
    for b, (pl, c) in enumerate(zip(plants, cfgs)):
        dense = pl.dense()
        t_dense = np.arange(len(dense["position"])) * c.robot.timestep
        out.append(RunRecord(
            plant=PhysicsPlant.name, controller=cname, ts=ts, dt=c.robot.timestep, t=t,
            reference=pd_all, reference_rate=pd_dot_all, rates_cmd=rates_cmd[b], t_dense=t_dense,
            position_dense=dense["position"], reference_dense=np.asarray(ref(t_dense)[0], dtype=float),
            lengths_dense=dense["lengths"], rates_dense=dense["rates"], tension_dense=dense.get("tension"),
            t_min=float(dense.get("t_min", 0.0)), t_max=float(dense.get("t_max", 0.0)),
            infeasible_samples=int(dense.get("infeasible_samples", 0)),
            tension_setpoint=dense.get("tension_setpoint"),
            disturbances=tuple(c.scenario.disturbances),
            measured=measured[b] if sensing[b] else None,
            position=rec["position"][b], error=rec["error"][b], integral=rec["integral"][b], command=rec["command"][b],
        ))
    return out
