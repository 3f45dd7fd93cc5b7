"""A user reference: a circle traced at constant speed, Pd(t) and Pd_dot(t) in closed form.

    python -m cddr_mj.run custom --reference examples/circle.py:Circle --set user_circle.radius=0.15

(The built-in `circle` scenario ramps in from the centre and gives accelerations; this one is
the user's own, named `user_circle` beside it.)
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CircleParams:
    radius: float = 0.1  # m
    center: tuple = (0.0, 0.0)  # m
    period: float = 20.0  # s per lap


class Circle:
    name = "user_circle"
    label = "user circle"
    Params = CircleParams

    def __init__(self, params: CircleParams, duration: float):
        self.p = params
        n = 64  # vertices of the drawn path (and of the workspace check)
        a = np.linspace(0.0, 2 * np.pi, n + 1)
        self.points = np.c_[params.center[0] + params.radius * np.cos(a), params.center[1] + params.radius * np.sin(a)]

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        w = 2 * np.pi / self.p.period
        c, r = self.p.center, self.p.radius
        pd = np.stack([c[0] + r * np.cos(w * t), c[1] + r * np.sin(w * t)], axis=-1)
        pd_dot = np.stack([-r * w * np.sin(w * t), r * w * np.cos(w * t)], axis=-1)
        return pd, pd_dot
