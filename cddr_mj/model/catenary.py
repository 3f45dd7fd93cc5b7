"""Irvine's elastic catenary: one cable of unstretched length L0, weight per length w = ρ g
and axial stiffness EA, pure numpy (Irvine, *Cable Structures*, 1981; NOTES.md).

In the vertical plane through the anchor A (s = 0) and the platform end B (s = L0), with x
horizontal toward B and z up (against gravity), the tension that the cable beyond s exerts is
T(s) = (H, V0 + w s): H > 0 is the horizontal part, V0 the vertical part at A. B then lies at

    x = H L0/EA + (H/w) [asinh((V0 + w L0)/H) − asinh(V0/H)]
    z = (V0 L0 + w L0²/2)/EA + (1/w) [√(H² + (V0 + w L0)²) − √(H² + V0²)]

The cable pulls the anchor with T(0) and the platform with −T(L0). With w → 0 this is a
straight elastic cable, L = L0 (1 + |T|/EA). `end` evaluates these (in forms that stay exact
as w → 0); `solve` finds (H, V0) for given ends; `for_tension` finds L0 and (H, V0) for a
given tension at the platform end (the taut solution: the shortest such cable); `shape`
gives points along the cable."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cddr_mj.core.lazy import optimize


def _asinhc(q: float) -> float:
    """asinh(q)/q, 1 at q = 0."""
    return 1.0 - q * q / 6.0 if abs(q) < 1e-4 else float(np.arcsinh(q) / q)


def _dasinh(a: float, b: float, dw: float) -> float:
    """(asinh(b) − asinh(a)) / (b − a), with dw = H (b − a), without cancellation: for a and b
    of one sign as asinh(q)/(b − a), q = b√(1+a²) − a√(1+b²) = (b − a)(b + a)/(b√(1+a²) + a√(1+b²))."""
    sa, sb = np.sqrt(1.0 + a * a), np.sqrt(1.0 + b * b)
    if a * b >= 0.0:
        den = b * sa + a * sb
        r = 1.0 / sa if abs(a) + abs(b) < 1e-300 else (b + a) / den  # (b² − a²)/den = (b − a) r
        q = (b - a) * r
        return r * _asinhc(q)  # asinh(q)/(b − a)
    return float((np.arcsinh(b) - np.arcsinh(a)) / (b - a))


def end(H: float, V0: float, L0: float, w: float, EA: float) -> tuple[float, float]:
    """(x, z) of the platform end relative to the anchor (module doc); w = 0: straight."""
    V1 = V0 + w * L0
    S0, S1 = np.hypot(H, V0), np.hypot(H, V1)
    elastic = L0 / EA if EA > 0 else 0.0
    # (H/w)(asinh(V1/H) − asinh(V0/H)) = L0 · (asinh b − asinh a)/(b − a) with b − a = w L0/H
    x = H * elastic + L0 * _dasinh(V0 / H, V1 / H, w * L0 / H)
    # (1/w)(S1 − S0) = L0 (V1 + V0)/(S1 + S0)
    z = (V0 + 0.5 * w * L0) * elastic + L0 * (V1 + V0) / (S1 + S0)
    return float(x), float(z)


def _jacobian(H, V0, L0, w, EA, h=1e-7):
    """∂(x, z)/∂(H, V0) by central differences, relative steps."""
    J = np.empty((2, 2))
    for k, (dH, dV) in enumerate(((1.0, 0.0), (0.0, 1.0))):
        s = h * max(abs(H), abs(V0), abs(w * L0), 1e-12)
        xp = end(H + dH * s, V0 + dV * s, L0, w, EA)
        xm = end(H - dH * s, V0 - dV * s, L0, w, EA)
        J[:, k] = (np.array(xp) - np.array(xm)) / (2 * s)
    return J


class CatenaryError(ValueError):
    """No catenary of these data joins the two ends."""


def solve(x: float, z: float, L0: float, w: float, EA: float, guess=None, tol: float = 1e-12) -> tuple[float, float]:
    """(H, V0) of the cable whose platform end lies at (x, z) from its anchor (x > 0):
    Newton's method on `end`, damped, from the straight elastic cable (taut) or a sagging
    guess (slack chord)."""
    if not x > 0:
        raise CatenaryError(f"the ends must be apart horizontally (x = {x!r}); a vertical cable has no catenary")
    c = float(np.hypot(x, z))
    if guess is not None:
        H, V0 = guess
    else:
        stretch = c / L0 - 1.0
        tau = EA * stretch if stretch > 1e-9 and EA > 0 else max(w * L0, 1e-9)
        if L0 > c * 1.0001 and w > 0:  # slack chord: a sagging guess (the inextensible parabola)
            lam = np.sqrt(max(3.0 * (L0 * L0 - z * z) / (x * x) - 1.0, 1e-6))
            H = w * x / (2.0 * lam)
        else:
            H = tau * x / c
        V0 = H * z / x - 0.5 * w * L0
    scale = max(c, 1e-12)
    for _ in range(200):
        ex, ez = end(H, V0, L0, w, EA)
        r = np.array([ex - x, ez - z])
        if np.max(np.abs(r)) < tol * scale:
            return float(H), float(V0)
        J = _jacobian(H, V0, L0, w, EA)
        try:
            step = np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            break
        t = 1.0
        norm = np.max(np.abs(r))
        while t > 1e-8:
            Hn, Vn = H - t * step[0], V0 - t * step[1]
            if Hn > 0:
                en = end(Hn, Vn, L0, w, EA)
                if max(abs(en[0] - x), abs(en[1] - z)) < norm:
                    break
            t *= 0.5
        else:
            break
        H, V0 = Hn, Vn
    raise CatenaryError(f"no catenary of L0 = {L0:.6g} m, w = {w:.6g} N/m, EA = {EA:.6g} N joins ends "
                        f"{x:.6g} m apart and {z:.6g} m up")


@dataclass(frozen=True)
class Cable:
    """A solved cable: unstretched length L0 (m), H and V0 (N, module doc), its weight per
    length w (N/m); the tensions at both ends (N) and the unit tangent at the platform end
    (the direction, in (x, z), in which the cable pulls the platform)."""

    L0: float
    H: float
    V0: float
    w: float
    EA: float

    @property
    def anchor_tension(self) -> float:
        return float(np.hypot(self.H, self.V0))

    @property
    def platform_tension(self) -> float:
        return float(np.hypot(self.H, self.V0 + self.w * self.L0))

    @property
    def platform_pull(self) -> np.ndarray:
        """The force (x, z) the cable exerts on the platform: −T(L0)."""
        return -np.array([self.H, self.V0 + self.w * self.L0])

    def shape(self, k: int = 21) -> np.ndarray:
        """(k, 2) points (x, z) at k unstretched arc lengths 0 … L0."""
        return np.array([end(self.H, self.V0, s, self.w, self.EA) if s > 0 else (0.0, 0.0)
                         for s in np.linspace(0.0, self.L0, k)])


def cable(x: float, z: float, L0: float, w: float, EA: float) -> Cable:
    """The cable of unstretched length L0 between ends (x, z) apart."""
    H, V0 = solve(x, z, L0, w, EA)
    return Cable(L0, H, V0, w, EA)


def _for_tension_newton(x: float, z: float, t: float, w: float, EA: float, guess=None, tol: float = 1e-12):
    """for_tension by Newton's method on (θ, L0), the platform end's tension t (cos θ, sin θ)
    = (H, V0 + w L0), from the straight elastic cable (or `guess`, a Cable): the Cable, or
    None where it does not converge within 30 steps to H > 0, L0 > 0."""
    c = float(np.hypot(x, z))
    if guess is not None:
        th, L0 = float(np.arctan2(guess.V0 + guess.w * guess.L0, guess.H)), float(guess.L0)
    else:
        th, L0 = float(np.arctan2(z, x)), c / (1.0 + t / EA) if EA > 0 else c

    def res(th, L0):
        ex, ez = end(t * np.cos(th), t * np.sin(th) - w * L0, L0, w, EA)
        return np.array([ex - x, ez - z])

    r = res(th, L0)
    for _ in range(30):
        if np.max(np.abs(r)) < tol * c:
            H = t * np.cos(th)
            if H > 0 and L0 > 0:
                return Cable(float(L0), float(H), float(t * np.sin(th) - w * L0), w, EA)
            return None
        J = np.empty((2, 2))
        hth, hL = 1e-7, 1e-7 * L0
        J[:, 0] = (res(th + hth, L0) - res(th - hth, L0)) / (2 * hth)
        J[:, 1] = (res(th, L0 + hL) - res(th, L0 - hL)) / (2 * hL)
        try:
            dth, dL = np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            return None
        th, L0 = th - float(dth), L0 - float(dL)
        if not (abs(th) < np.pi / 2 and L0 > 0):
            return None
        r = res(th, L0)
    return None


def for_tension(x: float, z: float, t: float, w: float, EA: float, guess=None) -> Cable:
    """The taut cable (the shortest L0) between ends (x, z) apart whose tension at the
    platform end is t; CatenaryError where none is (its own weight needs more). Newton's
    method on (θ, L0) from the straight cable (or `guess`, a nearby Cable); where it fails,
    or its L0 is not the shortest, a bracket on L0 (brentq, each L0 solved by `cable`)."""
    c = float(np.hypot(x, z))
    if not t > 0:
        raise CatenaryError(f"a cable's tension must be > 0, got {t!r}")
    if EA > 0 and x > 0:
        fast = _for_tension_newton(x, z, t, w, EA, guess)
        if fast is not None and guess is not None:  # a step from a taut cable stays on its branch
            return fast
        # the taut branch: a shorter cable of this tension would pull harder (dT/dL0 < 0 there)
        if fast is not None:
            shorter = fast.L0 * (1 - 1e-7)
            H, V0 = solve(x, z, shorter, w, EA, guess=(fast.H, fast.V0))
            if np.hypot(H, V0 + w * shorter) > t:
                return fast
    lo = c / (1.0 + t / EA) * (1.0 - 1e-6) if EA > 0 else c * (1.0 - 1e-9)

    def f(L0):
        return cable(x, z, L0, w, EA).platform_tension - t

    if f(lo) <= 0:  # even shorter than straight: refine down (a heavy cable pulled up hard)
        for _ in range(60):
            lo *= 0.999
            if f(lo) > 0:
                break
        else:
            raise CatenaryError(f"no cable between ends {c:.6g} m apart has {t:.6g} N at the platform")
    hi, step = lo, 1e-4
    for _ in range(200):
        hi = hi * (1.0 + step)
        if f(hi) < 0:
            break
        step *= 1.5
        if hi > 10 * c + 10:
            raise CatenaryError(f"a cable {c:.6g} m long weighing {w:.6g} N/m cannot carry only {t:.6g} N at the "
                                "platform end")
    L0 = optimize.brentq(f, lo, hi, xtol=1e-15 * c, rtol=1e-14, maxiter=200)
    return cable(x, z, L0, w, EA)


def plane(anchor, point, gravity) -> tuple[float, float, np.ndarray, np.ndarray]:
    """The cable's vertical plane: (x, z) of `point` from `anchor` and the plane's unit
    vectors e_x (horizontal, toward the point) and e_z (up, against `gravity`) in 3-D."""
    g = np.asarray(gravity, dtype=float)
    up = -g / np.linalg.norm(g)
    d = np.asarray(point, dtype=float) - np.asarray(anchor, dtype=float)
    z = float(d @ up)
    h = d - z * up
    x = float(np.linalg.norm(h))
    if x < 1e-12:
        raise CatenaryError("the cable is vertical: its ends are not apart horizontally")
    return x, z, h / x, up


def hang(anchor, point, gravity, t: float, mu: float, EA: float, segments: int) -> tuple[float, np.ndarray]:
    """A cable of mass per length `mu` (kg/m) hung from `anchor` to `point` (3-D) with
    tension `t` (N) at the point: its unstretched length L0 and the N − 1 points at the
    unstretched arc lengths s = j L0/N, j = 1 … N − 1, (N − 1, 3). Without gravity, or
    for a vertical cable, it is straight and evenly stretched: L0 = c/(1 + t/EA)."""
    a, b = np.asarray(anchor, dtype=float), np.asarray(point, dtype=float)
    g = float(np.linalg.norm(np.asarray(gravity, dtype=float)))
    frac = np.arange(1, segments) / segments
    try:
        if not (g > 0 and mu > 0):
            raise CatenaryError("no weight")
        x, z, ex, ez = plane(a, b, gravity)
        c = for_tension(x, z, t, mu * g, EA)
        pts = [end(c.H, c.V0, c.L0 * f, c.w, c.EA) for f in frac]
        return c.L0, np.array([a + px * ex + pz * ez for px, pz in pts]).reshape(-1, 3)
    except CatenaryError:
        chord = float(np.linalg.norm(b - a))
        return chord / (1.0 + max(t, 0.0) / EA), a + np.outer(frac, b - a)
