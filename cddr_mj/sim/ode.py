"""The kinematic plant's integrator: the Dormand–Prince 5(4) pair (MATLAB's ode45, scipy's
RK45) with its free fourth-order continuous extension (Hairer, Nørsett and Wanner, Solving
Ordinary Differential Equations I, §II.6), for an autonomous right-hand side over one hold,
read at the grid points inside it.

Against scipy's RK45 object it keeps the same local error control (an RMS norm of the error
over atol + rtol·|y|, safety 0.9, step factors within [0.2, 10]) and drops what a hold of a
sampled loop does not need: the solver object, the initial-step heuristic (each hold starts
from the step the last one ended with) and the per-step interpolant object (the grid points
of a step are read at once). Same tolerances, so the same accuracy; the step sequences
differ, so the numbers agree to the tolerance, not bitwise.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

# the Butcher tableau (c, A), the fifth-order weights b and the error weights e = b − b̂
C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0)
A = (
    (),
    (1 / 5,),
    (3 / 40, 9 / 40),
    (44 / 45, -56 / 15, 32 / 9),
    (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
    (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
)
B = (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84)
E = (71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40)
# the continuous extension's fifth coefficient (k1, k3 … k7)
D = (-12715105075 / 11282082432, 0.0, 87487479700 / 32700410799, -10690763975 / 1880347072,
     701980252875 / 199316789632, -1453857185 / 822651844, 69997945 / 29380423)

SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0


class StepLimit(RuntimeError):
    """More steps than allowed in one call."""


class StepFailure(RuntimeError):
    """No step is accepted: the error is not finite, or the step fell below the spacing of
    the numbers at t. Its args: (message, t)."""


def dense_point(y0, y1, k1, k7, r5, theta):
    """y(t0 + θh) of one step: y0, y1 its ends, k1, k7 the slopes there (times h), r5 the
    extension's fifth term (times h); θ an array (q,) gives (q, m)."""
    d = y1 - y0
    r3 = k1 - d
    r4 = d - k7 - r3
    th = np.asarray(theta, dtype=float)[:, None]
    return y0 + th * (d + (1 - th) * (r3 + th * (r4 + (1 - th) * r5)))


def _rms(v) -> float:
    return math.sqrt(float(v @ v) / len(v))


def first_step(f, y, f0, rtol: float, atol: float, t_end: float) -> float:
    """The first step of a run (Hairer, Nørsett and Wanner's starting-step rule, order 5): a
    step whose first-order change is 1 % of y, bounded by the second derivative's estimate
    from one Euler step; at most t_end."""
    scale = atol + rtol * np.abs(y)
    d0, d1 = _rms(y / scale), _rms(f0 / scale)
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    h0 = min(h0, t_end)
    d2 = _rms((np.asarray(f(y + h0 * f0)) - f0) / scale) / h0
    h1 = max(1e-6, h0 * 1e-3) if max(d1, d2) <= 1e-15 else (0.01 / max(d1, d2)) ** 0.2
    return min(100 * h0, h1, t_end)


def hold(f: Callable[[np.ndarray], np.ndarray], y0: np.ndarray, grid: np.ndarray, h: float, rtol: float,
         atol: float, max_steps: int, check: Callable[[float, np.ndarray], None] | None = None):
    """Integrate y' = f(y) from y0 at t = 0 to grid[-1], reading y at every grid point
    (increasing, > 0). h is the first step to try (the last hold's; 0: a run's first hold,
    which starts from `first_step`); check(t, y) sees every accepted step's end (it may
    raise). Returns (Y (len(grid), m), the next step to try,
    the accepted steps). StepLimit past max_steps accepted steps."""
    y = np.array(y0, dtype=float)
    t_end = float(grid[-1])
    out = np.empty((len(grid), len(y)))
    k1 = np.asarray(f(y), dtype=float)
    t, done, steps = 0.0, 0, 0
    h = min(h, t_end) if h > 0 else first_step(f, y, k1, rtol, atol, t_end)
    a2, a3, a4, a5, a6 = A[1:]
    while done < len(grid):
        rejected = False
        want = h  # the controller's step, before a cut to the hold's end
        while True:
            last = t + h > t_end or t_end - (t + h) < 1e-12 * t_end
            if last:
                h = t_end - t
            k2 = f(y + h * (a2[0] * k1))
            k3 = f(y + h * (a3[0] * k1 + a3[1] * k2))
            k4 = f(y + h * (a4[0] * k1 + a4[1] * k2 + a4[2] * k3))
            k5 = f(y + h * (a5[0] * k1 + a5[1] * k2 + a5[2] * k3 + a5[3] * k4))
            k6 = f(y + h * (a6[0] * k1 + a6[1] * k2 + a6[2] * k3 + a6[3] * k4 + a6[4] * k5))
            y1 = y + h * (B[0] * k1 + B[2] * k3 + B[3] * k4 + B[4] * k5 + B[5] * k6)
            k7 = f(y1)
            err = h * (E[0] * k1 + E[2] * k3 + E[3] * k4 + E[4] * k5 + E[5] * k6 + E[6] * k7)
            scale = atol + rtol * np.maximum(np.abs(y), np.abs(y1))
            r = err / scale
            norm = _rms(r)
            if norm <= 1.0:
                break
            if not math.isfinite(norm):
                raise StepFailure("the right-hand side is not finite", t)
            if h < 10 * np.spacing(max(t, t_end)):
                raise StepFailure("required step size is less than spacing between numbers", t)
            h *= max(MIN_FACTOR, SAFETY * norm ** -0.2)
            rejected = True
        t1 = t_end if last else t + h  # the hold's end exactly, whatever t + h rounds to
        steps += 1
        if steps > max_steps:
            raise StepLimit(max_steps)
        if check is not None:
            check(t1, y1)
        upto = len(grid) if t1 >= t_end else int(np.searchsorted(grid, t1, side="right"))
        if upto > done:
            r5 = h * (D[0] * k1 + D[2] * k3 + D[3] * k4 + D[4] * k5 + D[5] * k6 + D[6] * k7)
            theta = (grid[done:upto] - t) / h
            out[done:upto] = dense_point(y, y1, h * k1, h * k7, r5, theta)
            if t1 >= t_end:
                out[-1] = y1
            done = upto
        factor = MAX_FACTOR if norm == 0 else min(MAX_FACTOR, SAFETY * norm ** -0.2)
        h_next = h * (min(1.0, factor) if rejected else factor)
        t, y, k1 = t1, y1, k7
        # the next hold starts from the controller's step, not from a step cut to this one's end
        h = h_next if t1 < t_end else max(h_next, want if not rejected else h_next)
    return out, h, steps
