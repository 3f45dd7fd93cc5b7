"""The closed loop, one for every plant and controller: a discrete controller sampled
every Ts with a zero-order hold on the cable-rate command, J evaluated at the sampled
pose. The controller owns its state (∫e among it); the loop owns time and the record."""

from __future__ import annotations

import dataclasses
import math
import zlib
from typing import Callable

import numpy as np

from cddr_mj.model.config import RunConfig
from cddr_mj.control.controllers import Observation, make_controller
from cddr_mj.model.kinematics import cable_lengths, cable_rates
from cddr_mj.sim.plants import PlantError, make_plant
from cddr_mj.model.record import RunRecord
from cddr_mj.control.references import make_reference, reference_acceleration, run_reference
from cddr_mj.core.registry import commands_tensions, controllers as controller_registry, ideal_plant, plants as plant_registry
from cddr_mj.core.lazy import integrate


class SimulationError(RuntimeError):
    """A run stopped; the message names controller, plant and time."""


class PartError(RuntimeError):
    """A part (a user's controller or plant) raised inside its method: the message names its
    class and method."""


def call(method, *args):
    """A part's bound method called with args, any exception it raises (SystemExit too: a
    part may not end the process) turned into a PartError naming its class and method; the
    plant's own PlantError, numbers leaving floating point and interruptions pass as they are."""
    try:
        return method(*args)
    except (PlantError, FloatingPointError, ZeroDivisionError, OverflowError):
        raise
    except (Exception, SystemExit) as exc:
        what = f"exited ({exc.code!r})" if isinstance(exc, SystemExit) else f"raised {type(exc).__name__}: {exc}"
        owner = type(getattr(method, "__self__", None)).__name__
        raise PartError(f"{owner}.{getattr(method, '__name__', 'call')} {what}") from None


def simulate(
    cfg: RunConfig,
    controller: str,
    plant: str,
    progress: Callable[[int], None] | None = None,
    reference=None,
) -> RunRecord:
    """Run `controller` on `plant` (registered names or class specs) for the scenario of
    `cfg`: the loop of `simulate_many` with one run (`reference`: the run's, when the caller
    has built it already). A run that stops raises SimulationError."""
    out = simulate_many([cfg], controller, plant, progress, None if reference is None else [reference])[0]
    if isinstance(out, SimulationError):
        raise out
    return out


class _Run:
    """One run's part of the loop: its plant, its reference on the samples, what the
    controller sees (delay, noise) and the arrays the record is assembled from."""

    def __init__(self, cfg: RunConfig, cname: str, pname: str, ref):
        self.cfg, self.ref = cfg, ref
        n, ts = cfg.n_samples, cfg.timing.ts
        self.geo = geo = cfg.robot.geometry  # the robot the controller knows
        m, nc = geo.m, geo.n
        self.anchors = np.asarray(cfg.robot.anchors, dtype=float)
        self.plant = make_plant(pname, cfg.robot, ts, n, cfg.plant_params[pname])
        self.observe = getattr(self.plant, "observe", None)
        # the twist alone where the plant gives it (a method) without the rest of its observation
        given = getattr(self.plant, "velocity", None)
        self.velocity = given if callable(given) else (
            (lambda: self.observe().get("velocity")) if self.observe is not None else (lambda: None))
        sc = cfg.scenario
        if sc.disturbances and hasattr(self.plant, "set_disturbances"):
            self.plant.set_disturbances(sc.disturbances)
        self.delay = sc.delay
        self.sensing = sc.sensor_noise > 0 or sc.delay > 0
        if self.sensing:  # the noise of a run depends only on (seed, controller, plant): same numbers in any order
            rng = np.random.default_rng([sc.seed, zlib.crc32(f"{cname}/{pname}".encode())])
            self.noise = rng.normal(0.0, sc.sensor_noise, (n, m)) if sc.sensor_noise > 0 else np.zeros((n, m))
            self.measured = np.zeros((n, m))
            self.history: list = []
        self.t = np.arange(n) * ts
        pd, pd_dot = ref(self.t)
        self.pd, self.pd_dot = np.asarray(pd, dtype=float), np.asarray(pd_dot, dtype=float)
        self.pd_ddot = reference_acceleration(ref, self.t)
        self.drive = cfg.physics.drive
        ph = cfg.physics  # what a model-based law may know of the plant's cables with mass (ctc.cable_model)
        self.cables = (ph.densities, ph.eas) if pname == "physics" and ph.sag else ()  # per cable
        self.rec = {k: np.zeros((n, m)) for k in ("position", "error", "command")}
        self.rec["integral"] = np.full((n, m), np.nan)
        self.rates_cmd = np.zeros((n, nc))
        self.tensions_cmd = None  # a tension controller's commands (n, nc): its record's wrench W t comes of them
        self.p = self.plant.reset(np.asarray(sc.start, dtype=float))
        self.error: SimulationError | None = None
        # the observation's fields that stay the same from sample to sample
        self._fixed = dict(ts=ts, anchors=self.anchors, coords=geo.coords, n_cables=nc, robot=geo, drive=self.drive,
                           cables=self.cables)
        self._t = self.t.tolist()
        self._seen_for, self._twist_only = (), True  # observation's: a controller's `observes` and what it asks

    def sense(self, k: int):
        """The pose the controller sees at sample k (`delay` samples ago, plus noise) and its error."""
        if self.sensing:
            self.history.append(self.p)
            seen = self.history[max(0, k - self.delay)] + self.noise[k]
            self.measured[k] = seen
        else:
            seen = self.p
        return seen, self.geo.pose_error(self.pd[k], seen)

    def observation(self, k: int, seen, e, observes: tuple | None = None) -> Observation:
        """Sample k's observation; of the plant's own, those the controller `observes` (None:
        all that it gives)."""
        if observes is not self._seen_for:  # what the plant is asked: decided once for the controller's `observes`
            self._seen_for, self._twist_only = observes, observes is not None and set(observes) <= {"velocity"}
        if self._twist_only:
            extra = {"velocity": self.velocity()} if observes else {}
        else:
            extra = self.observe() if self.observe is not None else {}
        return Observation.of({**self._fixed, "k": k, "t": self._t[k], "position": seen, "reference": self.pd[k],
                               "reference_rate": self.pd_dot[k], "error": e, "lengths": extra.get("lengths"),
                               "tensions": extra.get("tensions"), "velocity": extra.get("velocity"),
                               "reference_acceleration": self.pd_ddot[k]})

    def command(self, k: int, seen, out, cable_out: bool, integral, tensions_out: bool = False,
                error=None) -> np.ndarray:
        """Record sample k (the command `out` of the controller) and return what the plant
        holds: the cable rates, or (a tension controller) the tensions, its `command` the
        wrench W·t they exert at the measured pose (made for all samples at once by `record`;
        `error`: the true error pd − p, where a batch computed it)."""
        geo = self.geo
        out = np.asarray(out, dtype=float)
        want = (geo.n,) if cable_out or tensions_out else (geo.m,)
        if out.shape != want:
            raise PlantError(f"controller returned shape {out.shape}, expected {want}" + (" tensions" if tensions_out
                                                                                           else ""))
        if not all(map(math.isfinite, out.tolist())):  # a few numbers: Python's test, a third of numpy's cost
            raise PlantError(f"controller output is not finite at t={self.t[k]:.3f} s")
        if tensions_out:  # held as they are; no cable rates commanded
            if self.tensions_cmd is None:
                self.tensions_cmd = np.zeros_like(self.rates_cmd)
            held, v = out, None
            self.tensions_cmd[k] = out
        elif cable_out:
            held, v = out, geo.twist_of_rates(seen, out)
        else:
            v, held = out, geo.cable_rates(seen, out)  # J(P_k) v, at the measured pose
        rec = self.rec
        rec["position"][k] = self.p
        if v is not None:
            rec["command"][k] = v
        # the true error (the controller's is pd - measured)
        rec["error"][k] = geo.pose_error(self.pd[k], self.p) if error is None else error
        if integral is not None:
            rec["integral"][k] = integral
        if not tensions_out:
            self.rates_cmd[k] = held
        return held

    def record(self, cname: str, pname: str) -> RunRecord:
        cfg, geo = self.cfg, self.geo
        if self.tensions_cmd is not None:  # the wrench W t of each sample's tensions at its measured pose
            seen = self.measured if self.sensing else self.rec["position"]
            self.rec["command"][:] = wrench_of(geo.structure_matrix(seen), self.tensions_cmd)
        dense = self.plant.dense()
        t_dense = np.arange(len(dense["position"])) * cfg.robot.timestep
        return RunRecord(
            plant=pname, controller=cname, ts=cfg.timing.ts, dt=cfg.robot.timestep, t=self.t,
            reference=self.pd, reference_rate=self.pd_dot, rates_cmd=self.rates_cmd, t_dense=t_dense,
            position_dense=dense["position"], reference_dense=np.asarray(self.ref(t_dense)[0], dtype=float),
            lengths_dense=dense["lengths"], rates_dense=dense["rates"], tension_dense=dense.get("tension"),
            t_min=float(dense.get("t_min", 0.0)), t_max=float(dense.get("t_max", 0.0)),
            infeasible_samples=int(dense.get("infeasible_samples", 0)) + getattr(self, "controller_infeasible", 0),
            clipped_samples=int(dense.get("clipped_samples", 0)),
            tension_setpoint=dense.get("tension_setpoint"),
            disturbances=tuple(cfg.scenario.disturbances) if dense.get("tension") is not None else (),
            measured=self.measured if self.sensing else None, coords=geo.coords, motion=geo.motion,
            platform_tension_dense=dense.get("platform_tension"), rest_length_dense=dense.get("rest_length"),
            cable_shape=dense.get("cable_shape"), t_shape=dense.get("t_shape"),
            **self.rec,
        )


def wrench_of(W, t) -> np.ndarray:
    """W t (..., m) of structure matrices (..., m, n) and tensions (..., n): one stacked
    product, the same for a run alone and for each row of a batch (bitwise)."""
    return np.matmul(W, np.asarray(t)[..., None])[..., 0]


class _Group:
    """A batched controller's group of runs: their references and records stacked, each
    run's arrays views of a row of these (so that a sample reads and writes them in one
    operation each, and each run's record is what it would be alone)."""

    def __init__(self, idx: tuple, runs: list, tensions: bool):
        self.members, self.runs = set(idx), runs
        self.plants = [r.plant for r in runs]
        # the robot the group's controller knows: one mass per row where the rows' masses differ
        self.robot = _batch_robot([r.geo for r in runs])
        if tensions:
            for r in runs:
                r.tensions_cmd = np.zeros_like(r.rates_cmd)
        for name in ("pd", "pd_dot", "pd_ddot", "rates_cmd") + (("tensions_cmd",) if tensions else ()):
            block = np.stack([getattr(r, name) for r in runs])
            setattr(self, name, block)
            for j, r in enumerate(runs):
                setattr(r, name, block[j])
        self.rec = {}
        for key in runs[0].rec:
            self.rec[key] = block = np.stack([r.rec[key] for r in runs])
            for j, r in enumerate(runs):
                r.rec[key] = block[j]
        self.plant_type = type(runs[0].plant)
        self.sensing = any(r.sensing for r in runs)


def _velocities(rows: list, grp: _Group):
    """The measured twists (B, m) of a group's runs: the plant class's `velocities(plants)`
    where it has one (one read of the group's record; None where it cannot), else each
    run's; None where a plant gives none."""
    many = getattr(grp.plant_type, "velocities", None)
    v = many(grp.plants if rows is grp.runs else [r.plant for r in rows]) if many is not None else None
    if v is not None:
        return v
    vel = [r.velocity() for r in rows]
    return None if any(x is None for x in vel) else np.array(vel)


def _batch_robot(geos):
    """The robot of a batch's rows (equal but for the mass): the first, with one mass per row
    where the masses differ."""
    masses = [g.mass for g in geos]
    if all(m == masses[0] for m in masses):
        return geos[0]
    return dataclasses.replace(geos[0], mass=np.array(masses, dtype=float))


class _GroupFault(Exception):
    """A batched controller group failed as a whole: its runs are redone one by one, so
    that the failure is named for the run that caused it."""


_STOPS = (PlantError, PartError, FloatingPointError, ZeroDivisionError, OverflowError, ValueError, RuntimeWarning)


def _stopped(cname: str, pname: str, t: float, exc: BaseException) -> SimulationError:
    # ZeroDivision/Overflow/Value: numbers that left floating point (e.g. --kp 1e308)
    why = exc if isinstance(exc, (PlantError, PartError)) else f"{type(exc).__name__}: {exc}"
    return SimulationError(f"{cname} on the {pname} plant stopped at t={t:.2f} s: {why}")


def simulate_many(
    cfgs: list[RunConfig],
    controller: str,
    plant: str,
    progress: Callable[[int], None] | None = None,
    references: list | None = None,
) -> list[RunRecord | SimulationError]:
    """The closed loop, for B >= 1 runs of one controller on one plant advanced together,
    sample by sample: each run has its own config (gains, plant parameters, robot, noise,
    pushes, reference); they share the sample period and the number of samples. Each
    entry is the run's record, or the SimulationError that stopped it (the others go on).

    Controllers whose class declares `batched = True` (step takes an Observation whose
    arrays have a leading batch axis; the built-in laws) step once per group of runs with
    equal parameters; a plant class with `hold_many(plants, ldots)` advances its runs in one
    call (the physics plant: one `mujoco.batch` rollout for all). Each run's numbers equal those
    of the same config run alone, bitwise (tested): batching changes the grouping of the
    work, not one operation on a run's numbers."""
    if not cfgs:
        return []
    cname, pname = controller_registry.resolve(controller), plant_registry.resolve(plant)
    cfgs = [at_own_period(c, cname) for c in cfgs]
    c0 = cfgs[0]
    ts, n = c0.timing.ts, c0.n_samples
    for c in cfgs[1:]:
        if c.timing.ts != ts or c.n_samples != n:
            raise ValueError("the runs of one loop share the sample period and the number of samples")
    refs = references if references is not None else [run_reference(c) for c in cfgs]
    try:
        return _loop(cfgs, cname, pname, progress, refs)
    except _GroupFault:
        return [_loop([c], cname, pname, progress, [r])[0] for c, r in zip(cfgs, refs)]


def at_own_period(cfg: RunConfig, cname: str) -> RunConfig:
    """The config a controller runs with: at its own sample period where its Params has a
    `sample_period` (the model-based controllers: 1 ms), else the run's --ts."""
    period = getattr(cfg.controller_params.get(cname), "sample_period", None)
    if period is None or period == cfg.timing.ts:
        return cfg
    return dataclasses.replace(cfg, timing=dataclasses.replace(cfg.timing, ts=float(period)))


def _sample(run: _Run, obj, k: int, observes, cable_out: bool, tensions_out: bool):
    """Sample k of a run with a controller of its own: what it sees, the controller's step
    (its reset first at k = 0), the sample's record; returns what the plant holds."""
    seen, e = run.sense(k)
    obs = run.observation(k, seen, e, observes)
    if k == 0:
        call(obj.reset, obs)
    out = call(obj.step, obs)
    return run.command(k, seen, out, cable_out, getattr(obj, "last_integral", None), tensions_out,
                       None if run.sensing else e)  # e: pd − p as it is


def _loop(cfgs, cname, pname, progress, refs):
    n = cfgs[0].n_samples
    runs = []
    for c, r in zip(cfgs, refs):
        runs.append(_Run(c, cname, pname, r))
    cls = controller_registry.get(cname)
    cable_out = getattr(cls, "output", "velocity") == "cable_rates"
    observes = getattr(cls, "observes", None)  # the plant's observations the controller reads
    tensions_out = commands_tensions(cname)
    if tensions_out:  # the plant's winches take the controller's tensions
        for r in runs:
            try:
                if not hasattr(r.plant, "set_input"):
                    raise PlantError(f"the {pname} plant takes cable rates, not tensions: a tension controller needs "
                                     "--plant physics --winch torque")
                r.plant.set_input("tensions")
            except PlantError as exc:
                raise SimulationError(f"{cname} on the {pname} plant: {exc}") from None
    # the controllers: one object per group of runs with equal parameters where the class is
    # batched, else one per run
    groups: dict = {}
    for b, c in enumerate(cfgs):
        # equal parameters and an equal robot as the controller knows it (its observation's anchors)
        key = ((repr(c.controller_params[cname]), c.robot.name, c.robot.anchors)
               if getattr(cls, "batched", False) and len(cfgs) > 1 else b)
        if tensions_out and key != b:  # a model-based controller knows the drive too (and each row's mass)
            key = (*key, runs[b].drive)
        groups.setdefault(key, []).append(b)
    ctrls = [(tuple(idx), make_controller(cname, cfgs[idx[0]].controller_params[cname])) for idx in groups.values()]
    stacked = {idx: _Group(idx, [runs[b] for b in idx], tensions_out) for idx, _ in ctrls if len(idx) > 1}
    stopped: set = set()  # the runs that stopped
    hold_many = getattr(type(runs[0].plant), "hold_many", None) if len(runs) > 1 else None
    live = list(range(len(runs)))
    k = 0
    err = np.seterr(over="raise", invalid="raise", divide="raise")  # numbers leaving floating point end the run

    def stop(b, exc):
        runs[b].error = _stopped(cname, pname, float(runs[b].t[k]), exc)
        stopped.add(b)

    try:
        if len(runs) == 1:  # one run: the steps of the loop below, without a batch's bookkeeping
            run, obj = runs[0], ctrls[0][1]
            hold = run.plant.hold
            for k in range(n):
                try:
                    run.p = call(hold, _sample(run, obj, k, observes, cable_out, tensions_out))
                except _STOPS as exc:
                    stop(0, exc)
                if progress is not None:
                    progress(0 if run.error is not None else 1)
                if run.error is not None:
                    break
        else:
            for k in range(n):
                ldots: dict[int, np.ndarray] = {}
                for idx, obj in ctrls:
                    if len(idx) == 1:  # one run, one controller
                        b = idx[0]
                        run = runs[b]
                        if run.error is not None:
                            continue
                        try:
                            ldots[b] = _sample(run, obj, k, observes, cable_out, tensions_out)
                        except _STOPS as exc:
                            stop(b, exc)
                        continue
                    grp = stacked[idx]
                    if grp.members <= stopped:
                        continue
                    # a batched group: the runs' observations stacked (a stopped run keeps its last
                    # row, which the law handles row by row and the loop then ignores)
                    whole = not (grp.members & stopped) and not grp.sensing
                    try:
                        r0 = runs[idx[0]]
                        if whole:
                            # every row sees its pose as it is: the errors of all in one call
                            seen = np.array([runs[b].p for b in idx])
                            errors = r0.geo.pose_error(grp.pd[:, k], seen)
                        else:
                            errors = None
                            for b in idx:
                                r = runs[b]
                                if r.error is None:
                                    r.seen = r.sense(k)
                                elif getattr(r, "seen", None) is None:  # stopped while its group ran whole
                                    r.seen = (r.p, r.geo.pose_error(r.pd[k], r.p))  # a row the loop ignores
                            seen = np.array([runs[b].seen[0] for b in idx])
                        # the measured twist a model-based law needs (the law controllers' batches skip it)
                        vel = _velocities(grp.runs, grp) if tensions_out else None
                        obs = Observation(k=k, t=float(r0.t[k]), ts=r0.cfg.timing.ts, position=seen,
                                          reference=grp.pd[:, k], reference_rate=grp.pd_dot[:, k],
                                          error=errors if errors is not None else np.array([runs[b].seen[1]
                                                                                            for b in idx]),
                                          anchors=r0.anchors,
                                          coords=r0.geo.coords, n_cables=r0.geo.n, velocity=vel,
                                          reference_acceleration=grp.pd_ddot[:, k],
                                          robot=grp.robot, drive=r0.drive, cables=r0.cables)
                        if k == 0:
                            call(obj.reset, obs)
                        out = np.asarray(call(obj.step, obs), dtype=float)
                        used = getattr(obj, "last_integral", None)
                    except _STOPS as exc:
                        raise _GroupFault from exc
                    if out.shape[:1] != (len(idx),):
                        raise _GroupFault
                    if (whole and tensions_out and used is None and out.shape == (len(idx), r0.geo.n)
                            and np.isfinite(out).all()):
                        # `command` for all rows at once: the record's rows in one write each
                        grp.rec["position"][:, k], grp.rec["error"][:, k] = seen, errors
                        grp.tensions_cmd[:, k] = out
                        for j, b in enumerate(idx):
                            ldots[b] = out[j]
                        continue
                    for j, b in enumerate(idx):
                        if runs[b].error is not None:
                            continue
                        try:
                            ldots[b] = runs[b].command(k, seen[j], out[j], cable_out, None if used is None else used[j],
                                                       tensions_out, None if errors is None else errors[j])
                        except _STOPS as exc:
                            stop(b, exc)
                held = [b for b in live if b in ldots]
                if hold_many is not None and len(held) > 1:
                    outs = hold_many([runs[b].plant for b in held], [ldots[b] for b in held])
                else:
                    outs = []
                    for b in held:
                        try:
                            outs.append(call(runs[b].plant.hold, ldots[b]))
                        except _STOPS as exc:
                            outs.append(exc)
                for b, p in zip(held, outs):
                    if isinstance(p, BaseException):
                        stop(b, p)
                    else:
                        runs[b].p = p
                live = [b for b in live if runs[b].error is None]
                if progress is not None:
                    progress(len(live))
                if not live:
                    break
    finally:
        np.seterr(**err)
    for idx, obj in ctrls:  # a tension controller's own count of samples with no distribution
        counts = getattr(obj, "infeasible_counts", None)
        if counts is not None:
            for b, c in zip(idx, counts(len(idx))):
                runs[b].controller_infeasible = int(c)
    return [r.error if r.error is not None else r.record(cname, pname) for r in runs]


def simulate_continuous(cfg: RunConfig, controller: str) -> RunRecord:
    """The kinematic model under continuous control (no sampling, no hold): with J taken at
    the current pose, J* J = I and the closed loop is Pdot = v(e, ∫e, Pd_dot), d∫e/dt = e,
    integrated with RK45 at the kinematic plant's tolerances and read on the dense grid.
    Needs a controller with a `law(e, integral, pd_dot)` (the built-ins have one). For the
    assumption study: what the paper's numbers would be without the 0.1 s sample."""

    cname = controller_registry.resolve(controller)
    ctrl = make_controller(cname, cfg.controller_params[cname])
    if not hasattr(ctrl, "law"):
        raise SimulationError(f"{cname} has no law(e, integral, pd_dot), so it cannot run under continuous control")
    ideal = plant_registry.resolve(ideal_plant())
    kin = cfg.plant_params.get(ideal) or plant_registry.default_params(ideal)
    dt = cfg.robot.timestep
    steps = cfg.steps_per_sample
    n = cfg.n_samples
    t_dense = np.arange(n * steps + 1) * dt
    ref = make_reference(cfg.scenario)
    knots = getattr(ref, "knots_t", ())
    bounds = sorted({0.0, float(t_dense[-1]), *[float(k) for k in knots if 0.0 < k < t_dense[-1]]})

    def rhs(t, y):
        pd, pd_dot = ref(t)
        e = pd - y[:2]
        return np.concatenate([ctrl.law(e, y[2:], pd_dot), e])

    y = np.concatenate([np.asarray(cfg.scenario.start, dtype=float), np.zeros(2)])
    out = np.zeros((len(t_dense), 4))
    out[0] = y
    # integrate piece by piece between the reference's knots, where Pd_dot jumps
    for t0, t1 in zip(bounds[:-1], bounds[1:]):
        sel = (t_dense > t0) & (t_dense <= t1)
        # the next piece starts from the state at t1 itself, which need not be a grid point:
        # a 1.2 s square's third corner is at 0.8999999999999999 s, the grid's 0.9 s after it
        grid = t_dense[sel]
        t_eval = grid if len(grid) and grid[-1] == t1 else np.append(grid, t1)
        sol = integrate.solve_ivp(rhs, (t0, t1), y, method="RK45", rtol=kin.rtol, atol=kin.atol, t_eval=t_eval)
        if sol.status != 0:
            raise SimulationError(f"{cname} under continuous control failed at t={sol.t[-1]:.2f} s: {sol.message}")
        out[sel] = sol.y[:, : len(grid)].T
        y = sol.y[:, -1]
    p, integ = out[:, :2], out[:, 2:]
    pd_dense, pd_dot_dense = ref(t_dense)
    e = pd_dense - p
    v = np.asarray(ctrl.law(e, integ, pd_dot_dense), dtype=float)
    idx = np.arange(n) * steps
    anchors = np.asarray(cfg.robot.anchors, dtype=float)
    rates = cable_rates(p, v, anchors)
    return RunRecord(
        plant="kinematic (continuous control)", controller=cname, ts=dt, dt=dt,
        t=t_dense[idx], position=p[idx], reference=pd_dense[idx], reference_rate=pd_dot_dense[idx],
        error=e[idx], integral=integ[idx], command=v[idx],
        rates_cmd=rates[idx],
        t_dense=t_dense, position_dense=p, reference_dense=pd_dense,
        lengths_dense=cable_lengths(p, anchors), rates_dense=rates,
        tension_dense=None,
    )
