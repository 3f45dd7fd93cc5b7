"""A user plant: the paper's kinematic model behind winches that reach the commanded cable
rate with a first-order lag (time constant tau), integrated with a fixed RK4 step.

    python -m cddr_mj.run step --plant kinematic,examples/winch_lag.py:WinchLag --set winch_lag.tau=0.05
"""

from dataclasses import dataclass

import numpy as np

from cddr_mj.model.kinematics import cable_lengths, cable_rates, jacobian, pseudo_inverse


@dataclass(frozen=True)
class WinchLagParams:
    tau: float = 0.02  # s, winch time constant


class WinchLag:
    name = "winch_lag"
    label = "kinematic + winch lag"
    Params = WinchLagParams

    def __init__(self, robot, ts, n_samples, params):
        self.anchors = np.asarray(robot.anchors, dtype=float)
        self.dt = robot.timestep
        self.steps = int(round(ts / robot.timestep))
        self.tau = params.tau
        m = n_samples * self.steps + 1
        self.p = np.zeros((m, 2))
        self.rate = np.zeros((m, 4))
        self.j = 0

    def reset(self, p0):
        self.j = 0
        self.p[0] = p0
        self.rate[0] = 0.0
        return self.p[0].copy()

    def _f(self, y, cmd):
        p, r = y[:2], y[2:]
        pdot = pseudo_inverse(jacobian(p, self.anchors)) @ r
        return np.concatenate([pdot, (cmd - r) / self.tau])

    def hold(self, ldot):
        y = np.concatenate([self.p[self.j], self.rate[self.j]])
        h = self.dt
        for _ in range(self.steps):
            k1 = self._f(y, ldot)
            k2 = self._f(y + h / 2 * k1, ldot)
            k3 = self._f(y + h / 2 * k2, ldot)
            k4 = self._f(y + h * k3, ldot)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            self.j += 1
            self.p[self.j], self.rate[self.j] = y[:2], y[2:]
        if not np.all(np.isfinite(y)):
            raise RuntimeError("state became non-finite")
        return self.p[self.j].copy()

    def observe(self):
        return {"lengths": cable_lengths(self.p[self.j], self.anchors)}

    def dense(self):
        p = self.p[: self.j + 1]
        pdot = np.einsum("mij,mj->mi", pseudo_inverse(jacobian(p, self.anchors)), self.rate[: self.j + 1])
        return {"position": p.copy(), "lengths": cable_lengths(p, self.anchors), "rates": cable_rates(p, pdot, self.anchors)}
