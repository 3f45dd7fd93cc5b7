"""A super-twisting sliding-mode controller (Levant's second-order sliding mode), written
as a user would: no edit to cddr_mj, only its public controller contract.

Per axis, with e = Pd - P and the sliding variable s = e:
    v = Pd_dot + lam e + k1 |s|^(1/2) sign(s) + w,     w_{k+1} = w_k + Ts k2 sign(s_k)
The integral state w is this controller's own.

    python -m cddr_mj.run square --controllers pi,smc,examples/super_twisting.py:SuperTwisting
    python -m cddr_mj.run step --controllers examples/super_twisting.py:SuperTwisting --set stsmc.k1=0.4
    python -m cddr_mj.run tune step --controller examples/super_twisting.py:SuperTwisting
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SuperTwistingParams:
    lam: float = 0.5  # 1/s, linear term
    k1: float = 1.0  # m^(1/2)/s, square-root term
    k2: float = 0.1  # m/s², integral of the switching term

    def __post_init__(self):
        for name in ("lam", "k1", "k2"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")


class SuperTwisting:
    name = "stsmc"
    label = "ST-SMC"
    color = (0.58, 0.40, 0.74, 1.0)
    Params = SuperTwistingParams
    tunable = {"k1": (0.0, 2.0), "k2": (0.0, 1.0), "lam": (0.0, 10.0)}

    def __init__(self, params: SuperTwistingParams):
        self.params = params

    def reset(self, obs):
        self.w = np.zeros(np.shape(obs.error))  # one per coordinate: the paper robot's x, y, or any robot's
        self.ts = obs.ts

    def step(self, obs):
        p = self.params
        s = obs.error
        v = obs.reference_rate + p.lam * s + p.k1 * np.sqrt(np.abs(s)) * np.sign(s) + self.w
        self.w = self.w + self.ts * p.k2 * np.sign(s)
        return v
