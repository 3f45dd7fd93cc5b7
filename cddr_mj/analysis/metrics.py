"""Performance indices of a trajectory record: ISE (paper's index) and the others a
control engineer asks for. Integrals are taken on the dense grid (every physics step)
with the trapezoid rule; `ise_sampled` is Ts * sum of e_k^2 over the controller samples."""

from __future__ import annotations

import math

import numpy as np

from cddr_mj.model.record import RunRecord
from cddr_mj.core.registry import controllers, is_ideal

AXES = ("x", "y")  # the paper's robot; a record names its own (RunRecord.coords)
SLACK_TENSION = 1e-3  # N: a cable pulling less than this counts as slack
RECOVERY_BAND = 0.002  # m: back within 2 mm of the reference counts as recovered from a push
SETTLING_BAND = 0.02  # fraction of the step size
LEAD_IN_FRACTION = 0.1  # the lead-in ends where the error first falls to this fraction of its start
UNSERVED_SHARE = 0.05  # a run whose demanded wrench went unserved in more of its samples than this says so


def _axes(v, names=AXES) -> dict[str, float]:
    return {a: float(x) for a, x in zip(names, np.asarray(v, dtype=float))}


def position_deviation(d: np.ndarray, coords=AXES) -> np.ndarray:
    """|d| over the position coordinates (x, y or x, y, z) of pose differences d (M, m)."""
    if "z" not in coords:
        return np.hypot(d[:, 0], d[:, 1])
    return np.linalg.norm(d[:, :3], axis=1)


def integral(t: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Trapezoid integral of f (M, ...) over t (M,) along axis 0."""
    return np.trapezoid(f, t, axis=0)


def ise(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """∫ e^2 dt per column."""
    return integral(t, np.asarray(e) ** 2)


def ise_sampled(e: np.ndarray, ts: float) -> np.ndarray:
    """Ts * sum_k e_k^2 per column: the ISE of a sampled error held over each period."""
    return ts * np.sum(np.asarray(e) ** 2, axis=0)


def delta_pct(a: float, b: float) -> float:
    """Eq. 26-27: (a - b) / ((a + b) / 2) * 100; positive when b is smaller."""
    return (a - b) / ((a + b) / 2.0) * 100.0


def step_response(t, p, start, target, names=AXES) -> dict[str, dict[str, float | None]]:
    """Overshoot (% of the step) and 2 % settling time per axis (None: no step on the
    axis, or never settles)."""
    over, settle = {}, {}
    for i, a in enumerate(names):
        size = float(target[i] - start[i])
        if size == 0.0:
            over[a] = settle[a] = None
            continue
        s = math.copysign(1.0, size)
        over[a] = max(0.0, float(np.max(s * (p[:, i] - target[i])))) / abs(size) * 100.0
        outside = np.flatnonzero(np.abs(p[:, i] - target[i]) > SETTLING_BAND * abs(size))
        if len(outside) == 0:
            settle[a] = 0.0
        elif outside[-1] == len(t) - 1:
            settle[a] = None
        else:
            settle[a] = float(t[outside[-1] + 1])
    return {"overshoot_pct": over, "settling_time_s": settle}


def lead_in(t, e, names=AXES) -> dict:
    """The lead-in: from the start until the position error first comes within
    max(LEAD_IN_FRACTION × its value at the start, RECOVERY_BAND) (a run that starts off its
    path, as the paper's square does 200 mm from its first corner, first has to reach it;
    one that starts on it has none). `lead_in_s` is its length and
    `max_abs_error_after_lead_in` the largest error per coordinate after it (None: the run
    never came within the band)."""
    dev = position_deviation(e, names)
    band = max(LEAD_IN_FRACTION * float(dev[0]), RECOVERY_BAND)
    inside = np.flatnonzero(dev <= band)
    if len(inside) == 0:
        return {"lead_in_s": None, "max_abs_error_after_lead_in": None}
    k = int(inside[0])
    return {"lead_in_s": float(t[k]), "max_abs_error_after_lead_in": _axes(np.max(np.abs(e[k:]), axis=0), names)}


def running_ise(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Cumulative ∫e² dt per column on the grid t (trapezoid), starting at 0; its last row
    is `ise(t, e)`."""
    e2 = np.asarray(e) ** 2
    inc = 0.5 * (e2[1:] + e2[:-1]) * np.diff(t)[:, None]
    return np.vstack([np.zeros((1, e2.shape[1])), np.cumsum(inc, axis=0)])


def is_step(tr: RunRecord) -> bool:
    """A constant reference: the run is a step response from its start."""
    return bool(np.all(tr.reference_dense == tr.reference_dense[0]))


def slack(tension: np.ndarray) -> np.ndarray:
    """Per cable and time: pulling less than SLACK_TENSION."""
    return np.asarray(tension) < SLACK_TENSION


def metrics(tr: RunRecord) -> dict:
    """Every index of one run, as plain JSON-ready numbers. A constant reference adds the
    step response; a controller class may add its own indices through
    `record_metrics(record) -> dict`."""
    t, e = tr.t_dense, tr.error_dense
    rates = tr.rates_cmd
    names = tr.coords
    out: dict = {
        "ise": _axes(ise(t, e), names),
        "ise_sampled": _axes(ise_sampled(tr.error, tr.ts), names),
        "iae": _axes(integral(t, np.abs(e)), names),
        "itae": _axes(integral(t, t[:, None] * np.abs(e)), names),
        "max_abs_error": _axes(np.max(np.abs(e), axis=0), names),
        "rms_error": _axes(np.sqrt(np.mean(e ** 2, axis=0)), names),
        "final_error": _axes(e[-1], names),
        "rate_cmd_rms": float(np.sqrt(np.mean(rates**2))),
        "rate_cmd_total_variation": float(np.sum(np.abs(np.diff(rates, axis=0)))),
        "rate_cmd_max": float(np.max(np.abs(rates))),
    }
    out.update(lead_in(t, e, names))
    if is_step(tr):
        out.update(step_response(t, tr.position_dense, tr.position_dense[0], tr.reference_dense[0], names))
    if tr.tension_dense is not None:
        ten = tr.tension_dense
        out["tension_min"] = float(ten.min())
        out["tension_max"] = float(ten.max())
        late = tr.t_dense > 1.0  # past the start's transient (the first step and the force cap)
        if late.any():
            out["tension_min_after_1s"] = float(ten[late].min())
            out["tension_max_after_1s"] = float(ten[late].max())
        out["slack_fraction"] = float(np.mean(slack(ten).any(axis=1)))
        if tr.rates_dense is not None and len(t) > 1:  # the winches' work: ∫ Σ|t_i l̇_i| dt, J
            out["energy"] = float(integral(t, np.sum(np.abs(ten * tr.rates_dense), axis=1)[:, None])[0])
        out["all_slack_fraction"] = float(np.mean(slack(ten).all(axis=1)))
        # what the tension side could not do: samples with no distribution of the demanded
        # wrench, and samples where a commanded pull left [0, force limit] and was clipped
        out["infeasible_samples"] = int(tr.infeasible_samples)
        out["infeasible_fraction"] = float(tr.infeasible_samples / max(len(tr.t), 1))
        out["clipped_samples"] = int(tr.clipped_samples)
    if tr.tension_dense is not None and tr.t_min > 0:
        out.update(band_metrics(tr))
    if tr.disturbances:
        out["pushes"] = disturbance_metrics(tr)
    hook = getattr(controllers.get(tr.controller), "record_metrics", None) if tr.controller in controllers else None
    if hook is not None:
        out.update(hook(tr))
    return out


def unserved_warning(plant: str, controller: str, m: dict) -> str | None:
    """One line where a run's demanded wrench went unserved in more than UNSERVED_SHARE of
    its samples (metrics `m`), naming what to change; else None."""
    share = m.get("infeasible_fraction", 0.0)
    if share <= UNSERVED_SHARE:
        return None
    return (f"{controller} on the {plant} plant: no tension distribution met the demanded wrench in "
            f"{100 * share:.1f} % of the samples (over {100 * UNSERVED_SHARE:g} %): use a smooth --profile "
            "(quintic), lower gains, or a wider tension band")


def band_metrics(tr: RunRecord) -> dict:
    """How a taut plant kept its cables within [t_min, t_max]. Rules: a cable is slack below
    SLACK_TENSION (1 mN) and below the band under t_min − 1 mN; at t_max within 1 mN."""
    ten, t = tr.tension_dense, tr.t_dense
    sl = slack(ten)
    below = ten < tr.t_min - SLACK_TENSION
    at_max = ten > tr.t_max - SLACK_TENSION
    after = t > 1.0
    first = None
    if sl.any():
        j = int(np.argmax(sl.any(axis=1)))
        first = {"cable": int(np.argmax(sl[j])) + 1, "t": float(t[j])}
    last = None
    if sl.any():
        j = len(t) - 1 - int(np.argmax(sl.any(axis=1)[::-1]))
        last = {"cable": int(np.argmax(sl[j])) + 1, "t": float(t[j])}
    return {
        "t_min": tr.t_min,
        "t_max": tr.t_max,
        "below_t_min_fraction": float(np.mean(below.any(axis=1))),
        "below_t_min_after_1s_fraction": float(np.mean(below[after].any(axis=1))) if after.any() else 0.0,
        "slack_after_1s_fraction": float(np.mean(sl[after].any(axis=1))) if after.any() else 0.0,
        "slack_per_cable_fraction": [float(v) for v in sl.mean(axis=0)],
        "first_slack": first,
        "last_slack": last,
        "time_at_t_max_s": float(np.sum(at_max.any(axis=1)) * (t[1] - t[0])) if len(t) > 1 else 0.0,
        "infeasible_samples": int(tr.infeasible_samples),
    }


def disturbance_metrics(tr: RunRecord) -> list[dict]:
    """Per push: the peak deviation from the reference from its start to the next push (or
    the end), and the time from its end until the error stays within RECOVERY_BAND."""
    t, dev = tr.t_dense, position_deviation(tr.error_dense, tr.coords)
    out = []
    starts = sorted(d[0] for d in tr.disturbances) + [np.inf]
    for t0, dur, fx, fy in sorted(tr.disturbances):
        nxt = min(s for s in starts if s > t0)
        win = (t >= t0) & (t < nxt)
        if not win.any():
            out.append({"t0": t0, "force": [fx, fy], "peak_deviation": None, "recovery_time_s": None})
            continue
        peak = float(dev[win].max())
        after = win & (t >= t0 + dur)
        rec = None
        if after.any():
            idx = np.flatnonzero(after)
            outside = idx[dev[idx] > RECOVERY_BAND]
            if len(outside) == 0:
                rec = 0.0
            elif outside[-1] < idx[-1]:
                rec = float(t[outside[-1] + 1] - (t0 + dur))
        out.append({"t0": t0, "duration": dur, "force": [fx, fy], "peak_deviation": peak, "recovery_time_s": rec})
    return out


def compare_plants(kin: RunRecord, phys: RunRecord) -> dict[str, float]:
    """How far the physics run strays from the kinematic-ideal one, on the dense grid."""
    if kin.t_dense.shape != phys.t_dense.shape:
        raise ValueError("trajectories are on different grids")
    dev = position_deviation(phys.position_dense - kin.position_dense, kin.coords)
    return {"max_deviation": float(dev.max()), "rms_deviation": float(np.sqrt(np.mean(dev**2)))}


def video_plant(results) -> str | None:
    """The plant whose runs the video shows: the first one with forces (cable tensions)."""
    for plant, d in results.records.items():
        if any(r.tension_dense is not None for r in d.values()):
            return plant
    return None


def ghost_plant(results) -> str | None:
    """The ideal plant whose runs are drawn as ghosts."""
    for plant in results.records:
        if is_ideal(plant):
            return plant
    return None
