"""Linear analysis: the closed-loop poles of a law controller on the sampled kinematic
plant, per axis. Between samples the plant integrates the held rates, J⁺(P) J(P_k) v ≈ v
near the sample, so each axis is P_{k+1} = P_k + Ts·v_k; the controller sees P_{k−d} (d
samples of delay) and keeps ∫e by its integral rule; its law, linearised about e = ∫e = 0
(numerical derivatives of `law`: the sigmoid's k1/δ slope, the fuzzy surface's slopes),
gives v_k = Kp·e_k + Ki·I_k. The state (P_k … P_{k−d}, the integral's accumulator, the
previous error) then moves by one matrix, whose eigenvalues are the poles: stable when
every |z| < 1, a pole at angle φ oscillates with period 2π/φ samples."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from cddr_mj.control.controllers import make_controller


@dataclass(frozen=True)
class Poles:
    controller: str
    delay: int  # samples
    ts: float  # s
    kp: float  # the linearised gains: v = kp·e + ki·∫e
    ki: float
    poles: tuple  # complex

    @property
    def radius(self) -> float:
        """The largest |z|: below 1 stable, above 1 unstable (as a linear loop)."""
        return float(max(abs(z) for z in self.poles))

    @property
    def dominant(self) -> complex:
        return max(self.poles, key=lambda z: (abs(z), abs(np.angle(z))))

    @property
    def period_s(self) -> float | None:
        """The dominant pole's oscillation period, s (None: a real pole)."""
        phi = abs(float(np.angle(self.dominant)))
        return None if phi < 1e-9 else 2 * np.pi / phi * self.ts

    @property
    def time_constant_s(self) -> float | None:
        """−Ts / ln|z| of the dominant pole, s (None: |z| >= 1 or 0)."""
        r = abs(self.dominant)
        return None if r >= 1 or r == 0 else -self.ts / np.log(r)


def linear_gains(ctrl, h: float = 1e-8) -> tuple[float, float]:
    """(∂v/∂e, ∂v/∂∫e) of a law controller at e = ∫e = Ṗd = 0, by central differences."""
    z = np.zeros(1)
    one = np.ones(1)
    kp = float((ctrl.law(h * one, z, z) - ctrl.law(-h * one, z, z))[0] / (2 * h))
    ki = float((ctrl.law(z, h * one, z) - ctrl.law(z, -h * one, z))[0] / (2 * h))
    return kp, ki


def loop_matrix(kp: float, ki: float, ts: float, delay: int, rule: str = "forward") -> np.ndarray:
    """The closed loop's state matrix on x = (P_k, …, P_{k−d}, A_k, E_k): A the integral's
    accumulator (controllers.Integral), E the previous error (the trapezoid rule's)."""
    d = int(delay)
    n = d + 3

    def step(x):
        p, acc, prev = x[: d + 1], x[d + 1], x[d + 2]
        e = -p[d]
        if rule == "forward":
            integ, acc1 = acc, acc + ts * e
        elif rule == "backward":
            integ = acc + ts * e
            acc1 = integ
        else:  # trapezoid
            integ = acc + 0.5 * ts * (prev + e)
            acc1 = integ
        v = kp * e + ki * integ
        out = np.empty(n)
        out[0] = p[0] + ts * v
        out[1 : d + 1] = p[:d]
        out[d + 1], out[d + 2] = acc1, e
        return out

    return np.column_stack([step(col) for col in np.eye(n)])


def closed_loop_poles(controller: str, params, ts: float, delay: int = 0) -> Poles:
    """The poles of a registered law controller with `params` at sample period `ts`."""

    ctrl = make_controller(controller, params)
    if not hasattr(ctrl, "law"):
        raise ValueError(f"{controller} has no law(e, integral, pd_dot) to linearise")
    kp, ki = linear_gains(ctrl)
    rule = getattr(params, "integral_rule", "forward")
    ev = np.linalg.eigvals(loop_matrix(kp, ki, ts, delay, rule))
    ev = ev[np.abs(ev) > 1e-12]  # the trapezoid's and the shift register's exact zeros carry nothing
    return Poles(controller, int(delay), float(ts), kp, ki, tuple(complex(z) for z in sorted(ev, key=abs)[::-1]))


def linearisable(controller: str, params) -> bool:
    """Whether the law is smooth at 0 (the sign switch is not)."""
    return getattr(params, "switch", "sigmoid") != "sign"


def poles_table(cfg, delays=(0, 1, 2)) -> list[Poles]:
    """Every law controller of `cfg` at each delay."""

    out = []
    for c, p in cfg.controller_params.items():
        if not hasattr(make_controller(c, p), "law") or not linearisable(c, p):
            continue
        out += [closed_loop_poles(c, p, cfg.timing.ts, d) for d in delays]
    return out
