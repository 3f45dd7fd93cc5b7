"""Task-space position controllers (paper §2.2). Each maps the error e, its integral and
the reference velocity to a task-space velocity v; the loop turns v into cable rates
Ldot = J(P) v (Eq. 9, 16-17, 24). Controllers are stateless: the loop owns the integral."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .config import GainsConfig


class Controller:
    """Interface: `name` and `__call__(e, integral, pd_dot) -> v`, all arrays of shape (2,)
    (or (..., 2): the laws are elementwise per axis)."""

    name: str = ""

    def __call__(self, e: np.ndarray, integral: np.ndarray, pd_dot: np.ndarray) -> np.ndarray:
        raise NotImplementedError


def sigmoid_switch(s, k1: float, delta: float):
    """Eq. 24's smooth switch k1 * s / (|s| + delta)."""
    return k1 * s / (np.abs(s) + delta)


@dataclass(frozen=True)
class PI(Controller):
    """Eq. 8-9: v = Kp e + Ki ∫e."""

    kp: float
    ki: float
    name: str = "pi"

    def __call__(self, e, integral, pd_dot):
        return self.kp * e + self.ki * integral


class SlidingMode(Controller):
    """The SMC law of Eq. 16 plus a switching term: v = Pd_dot + lam e + u_d(sigma).
    Subclasses give the sliding variable sigma and the switching term u_d."""

    lam: float

    def sigma(self, e, integral):
        raise NotImplementedError

    def switching(self, sigma):
        raise NotImplementedError

    def __call__(self, e, integral, pd_dot):
        return pd_dot + self.lam * e + self.switching(self.sigma(e, integral))


@dataclass(frozen=True)
class SMC(SlidingMode):
    """Eq. 12, 16, 17/24: sigma = e + lam ∫e, u_d = k1 sign(sigma) or k1 sigma/(|sigma| + delta)."""

    lam: float
    k1: float
    delta: float
    switch: str = "sigmoid"
    name: str = "smc"

    def sigma(self, e, integral):
        return e + self.lam * integral

    def switching(self, sigma):
        if self.switch == "sign":
            return self.k1 * np.sign(sigma)
        return sigmoid_switch(sigma, self.k1, self.delta)


@dataclass(frozen=True)
class FuzzySMC(SlidingMode):
    """Eq. 25 in the SMC law: sigma = s_F(e, ∫e) per axis;
    law "sigmoid": u_d = k1 sigma / (|sigma| + delta) (Eq. 24); law "direct": u_d = sigma."""

    surface: Callable[[np.ndarray, np.ndarray], np.ndarray]
    lam: float
    k1: float
    delta: float
    law: str = "sigmoid"
    name: str = "fuzzy_smc"

    def sigma(self, e, integral):
        return self.surface(e, integral)

    def switching(self, sigma):
        return sigma if self.law == "direct" else sigmoid_switch(sigma, self.k1, self.delta)


def make_controller(name: str, gains: GainsConfig) -> Controller:
    if name == "pi":
        return PI(gains.kp, gains.ki)
    if name == "smc":
        return SMC(gains.lam, gains.k1, gains.delta, gains.smc_switch)
    if name == "fuzzy_smc":
        from .fuzzy import make_surface

        surface = make_surface(gains.fuzzy_backend, gains.fuzzy_output_points)
        return FuzzySMC(surface, gains.lam, gains.k1, gains.delta, gains.fuzzy_law)
    raise ValueError(f"unknown controller {name!r}")
