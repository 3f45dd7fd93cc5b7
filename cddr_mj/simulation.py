"""The closed loop, one for every plant and controller: a discrete controller sampled
every Ts with a zero-order hold on the cable-rate command, J evaluated at the sampled
pose. The controller owns its state (∫e among it); the loop owns time and the record."""

from __future__ import annotations

from typing import Callable

import numpy as np

from .config import RunConfig
from .controllers import Observation, make_controller
from .kinematics import cable_lengths, cable_rates
from .plants import PlantError, make_plant
from .record import RunRecord
from .references import make_reference, run_reference
from .registry import controllers as controller_registry, ideal_plant, plants as plant_registry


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
) -> RunRecord:
    """Run `controller` on `plant` (registered names or class specs) for the scenario of `cfg`."""
    cname, pname = controller_registry.resolve(controller), plant_registry.resolve(plant)
    ts = cfg.timing.ts
    n = cfg.n_samples
    anchors = np.asarray(cfg.robot.anchors, dtype=float)
    geo = cfg.robot.geometry  # the robot the controller knows
    m, nc = geo.m, geo.n
    ref = run_reference(cfg)
    ctrl = make_controller(cname, cfg.controller_params[cname])
    pl = make_plant(pname, cfg.robot, ts, n, cfg.plant_params[pname])
    cable_out = getattr(ctrl, "output", "velocity") == "cable_rates"
    observe = getattr(pl, "observe", None)
    sc = cfg.scenario
    if sc.disturbances and hasattr(pl, "set_disturbances"):
        pl.set_disturbances(sc.disturbances)
    sensing = sc.sensor_noise > 0 or sc.delay > 0
    if sensing:  # the noise of a run depends only on (seed, controller, plant): same numbers in any order
        import zlib

        rng = np.random.default_rng([sc.seed, zlib.crc32(f"{cname}/{pname}".encode())])
        noise = rng.normal(0.0, sc.sensor_noise, (n, m)) if sc.sensor_noise > 0 else np.zeros((n, m))
        measured = np.zeros((n, m))
        history = []

    t = np.arange(n) * ts
    pd_all, pd_dot_all = ref(t)
    pd_all, pd_dot_all = np.asarray(pd_all, dtype=float), np.asarray(pd_dot_all, dtype=float)
    rec = {k: np.zeros((n, m)) for k in ("position", "error", "command")}
    rec["integral"] = np.full((n, m), np.nan)
    rates_cmd = np.zeros((n, nc))
    err_of = geo.pose_error
    p = pl.reset(np.asarray(cfg.scenario.start, dtype=float))
    k = 0
    err = np.seterr(over="raise", invalid="raise", divide="raise")  # numbers leaving floating point end the run
    try:
        for k in range(n):
            if sensing:  # the controller sees the position of `delay` samples ago, plus noise
                history.append(p)
                p_seen = history[max(0, k - sc.delay)] + noise[k]
                measured[k] = p_seen
                e = err_of(pd_all[k], p_seen)
            else:
                p_seen = p
                e = err_of(pd_all[k], p)
            extra = observe() if observe is not None else {}
            obs = Observation(k=k, t=float(t[k]), ts=ts, position=p_seen, reference=pd_all[k],
                              reference_rate=pd_dot_all[k], error=e, anchors=anchors,
                              lengths=extra.get("lengths"), tensions=extra.get("tensions"), coords=geo.coords,
                              n_cables=nc)
            if k == 0:
                call(ctrl.reset, obs)
            out = np.asarray(call(ctrl.step, obs), dtype=float)
            if out.shape != ((nc,) if cable_out else (m,)):
                raise PlantError(f"controller returned shape {out.shape}, expected {(nc,) if cable_out else (m,)}")
            if not np.isfinite(out).all():
                raise PlantError(f"controller output is not finite at t={t[k]:.3f} s")
            if cable_out:
                ldot = out
                v = geo.twist_of_rates(p_seen, ldot)
            else:
                v = out
                ldot = geo.cable_rates(p_seen, v)  # J(P_k) v, at the measured pose
            rec["position"][k], rec["command"][k] = p, v
            rec["error"][k] = err_of(pd_all[k], p)  # the true error (the controller's is pd - measured)
            used = getattr(ctrl, "last_integral", None)
            if used is not None:
                rec["integral"][k] = used
            rates_cmd[k] = ldot
            p = call(pl.hold, ldot)
            if progress is not None:
                progress(1)
    except (PlantError, PartError, FloatingPointError, ZeroDivisionError, OverflowError, ValueError,
            RuntimeWarning) as exc:
        # ZeroDivision/Overflow/Value: numbers that left floating point (e.g. --kp 1e308)
        raise SimulationError(f"{cname} on the {pname} plant stopped at t={t[k]:.2f} s: "
                              f"{exc if isinstance(exc, (PlantError, PartError)) else type(exc).__name__ + ': ' + str(exc)}") from None
    finally:
        np.seterr(**err)

    dense = pl.dense()
    t_dense = np.arange(len(dense["position"])) * cfg.robot.timestep
    return RunRecord(
        plant=pname,
        controller=cname,
        ts=ts,
        dt=cfg.robot.timestep,
        t=t,
        reference=pd_all,
        reference_rate=pd_dot_all,
        rates_cmd=rates_cmd,
        t_dense=t_dense,
        position_dense=dense["position"],
        reference_dense=np.asarray(ref(t_dense)[0], dtype=float),
        lengths_dense=dense["lengths"],
        rates_dense=dense["rates"],
        tension_dense=dense.get("tension"),
        t_min=float(dense.get("t_min", 0.0)),
        t_max=float(dense.get("t_max", 0.0)),
        infeasible_samples=int(dense.get("infeasible_samples", 0)),
        tension_setpoint=dense.get("tension_setpoint"),
        disturbances=tuple(sc.disturbances) if dense.get("tension") is not None else (),
        measured=measured if sensing else None,
        coords=geo.coords,
        motion=geo.motion,
        **rec,
    )


def simulate_continuous(cfg: RunConfig, controller: str) -> RunRecord:
    """The kinematic model under continuous control (no sampling, no hold): with J taken at
    the current pose, J* J = I and the closed loop is Pdot = v(e, ∫e, Pd_dot), d∫e/dt = e,
    integrated with RK45 at the kinematic plant's tolerances and read on the dense grid.
    Needs a controller with a `law(e, integral, pd_dot)` (the built-ins have one). For the
    assumption study: what the paper's numbers would be without the 0.1 s sample."""
    from scipy.integrate import solve_ivp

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
        sol = solve_ivp(rhs, (t0, t1), y, method="RK45", rtol=kin.rtol, atol=kin.atol, t_eval=t_eval)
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
