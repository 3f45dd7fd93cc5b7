"""Irvine's elastic catenary (model.catenary) and sagging cables on a robot (model.sag), by
known answers: the straight elastic cable it tends to, Irvine's tension rise w·Δz, the
symmetric inextensible catenary, the round trip of its two directions, an independent
lumped-mass chain converging as O(1/N²), and a pose's lengths and rest agreeing."""

import numpy as np
import pytest

from cddr_mj.core.lazy import optimize
from cddr_mj.model import catenary, sag
from cddr_mj.model.robot import load_robot


def test_without_weight_the_cable_is_straight_and_elastic():
    x, z = catenary.end(3.0, 4.0, 2.0, 0.0, 1e3)  # |T| = 5 N along (3, 4)/5
    assert x == pytest.approx(0.6 * 2.0 * (1 + 5 / 1e3), rel=1e-15)
    assert z == pytest.approx(0.8 * 2.0 * (1 + 5 / 1e3), rel=1e-15)
    x1, z1 = catenary.end(3.0, 4.0, 2.0, 1e-9, 1e3)
    assert abs(x1 - x) < 1e-9 and abs(z1 - z) < 1e-9  # continuous in w


def test_the_tension_rises_by_the_weight_of_the_height():
    """T(L0) − T(0) = w (z_B − z_A) for an inextensible catenary (Irvine); elastic, the
    height less the stretch's share (V0 L0 + w L0²/2)/EA."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        H, V0, L0, w, EA = rng.uniform(1, 500), rng.uniform(-300, 300), rng.uniform(0.5, 20), rng.uniform(0.1, 50), \
            10 ** rng.uniform(4, 8)
        x, z = catenary.end(H, V0, L0, w, EA)
        c = catenary.Cable(L0, H, V0, w, EA)
        stretch = (V0 * L0 + w * L0 ** 2 / 2) / EA
        assert c.platform_tension - c.anchor_tension == pytest.approx(w * (z - stretch), rel=1e-9, abs=1e-9)


def test_the_symmetric_inextensible_catenary():
    """Ends level, EA → ∞: V0 = −w L0/2 and x = (2H/w) asinh(w L0 / 2H)."""
    L0, w, x = 10.0, 3.0, 9.0
    H, V0 = catenary.solve(x, 0.0, L0, w, 1e15)
    assert V0 == pytest.approx(-w * L0 / 2, rel=1e-9)
    assert x == pytest.approx(2 * H / w * np.arcsinh(w * L0 / (2 * H)), rel=1e-9)


def test_solve_inverts_end_and_for_tension_gives_that_tension():
    rng = np.random.default_rng(1)
    for _ in range(100):
        H, V0, L0, w, EA = rng.uniform(1, 500), rng.uniform(-300, 300), rng.uniform(0.5, 20), rng.uniform(0, 50), \
            10 ** rng.uniform(4, 8)
        x, z = catenary.end(H, V0, L0, w, EA)
        if x <= 0:
            continue
        H2, V2 = catenary.solve(x, z, L0, w, EA)
        assert H2 == pytest.approx(H, rel=1e-8) and V2 == pytest.approx(V0, rel=1e-8, abs=1e-6)
    c = catenary.for_tension(8.0, 6.0, 200.0, 5.0, 1e6)
    assert c.platform_tension == pytest.approx(200.0, rel=1e-12)
    assert np.allclose(catenary.end(c.H, c.V0, c.L0, c.w, c.EA), (8.0, 6.0), atol=1e-10)
    with pytest.raises(catenary.CatenaryError):
        catenary.for_tension(8.0, 6.0, 1.0, 5.0, 1e6)  # its own weight needs more than 1 N


def _chain(x, z, L0, w, EA, N, guess):
    """A lumped cable, independent of the catenary's formulas: N elastic segments (rest L0/N)
    between N − 1 nodes each of weight w L0/N, the ends fixed at (0, 0) and (x, z). Segment j
    carries the tension (H, V + j w L0/N) along itself; (H, V) by shooting (scipy's root) so
    that the segments end at (x, z). The nodes' positions and the segments' tensions."""
    l = L0 / N

    def nodes(p):
        H, V = p
        T = np.stack([np.full(N, H), V + w * l * np.arange(N)], axis=1)
        mag = np.linalg.norm(T, axis=1)
        seg = (l * (1 + mag / EA) / mag)[:, None] * T
        return np.vstack([[0.0, 0.0], np.cumsum(seg, axis=0)]), mag

    sol = optimize.root(lambda p: nodes(p)[0][-1] - (x, z), guess, method="hybr", tol=1e-12)
    P, T = nodes(sol.x)
    assert np.max(np.abs(P[-1] - (x, z))) < 1e-11
    return P, T


def test_a_lumped_chain_converges_to_the_catenary_as_one_over_n_squared():
    x, z, L0, w, EA = 8.0, 3.0, 9.0, 20.0, 2e5  # a heavy, visibly sagging cable
    H, V0 = catenary.solve(x, z, L0, w, EA)
    mid = np.array(catenary.end(H, V0, L0 / 2, w, EA))
    errs, ten = [], []
    for N in (10, 20, 40):
        P, T = _chain(x, z, L0, w, EA, N, (H, V0))
        errs.append(float(np.linalg.norm(P[N // 2] - mid)))
        s = L0 - L0 / (2 * N)  # the last segment's tension is the cable's at its middle
        ten.append(abs(T[-1] - float(np.hypot(H, V0 + w * s))) / T[-1])
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.1) and errs[1] / errs[2] == pytest.approx(4.0, rel=0.1)
    assert errs[-1] < 1e-3 and ten[0] / ten[1] == pytest.approx(4.0, rel=0.1) and ten[-1] < 5e-4


@pytest.mark.parametrize("name, density", [("suspended4", 0.02), ("ipanema1", 0.2), ("caspr_nist_robocrane", 0.05)])
def test_a_pose_s_lengths_and_the_rest_they_give_agree(name, density):
    """hold (each cable solved for its tension, the distribution with the end tangents) and
    settle (the platform's rest for given lengths, Newton on the pose) are inverse: the lengths
    that hold home bring the platform to rest at home; the tensions balance its weight."""
    rob = load_robot(name)
    q = np.array(rob.home, dtype=float)
    st = sag.hold(rob, q, density, 1e6)
    np.testing.assert_allclose(st.W @ st.platform_tension, rob.gravity_wrench(q), atol=1e-6 * rob.mass * 9.81)
    rest = sag.settle(rob, st.L0, density, 1e6, q + np.r_[0.01, -0.01, np.zeros(rob.m - 2)])
    np.testing.assert_allclose(rest, q, atol=1e-9)
    shapes = st.shapes(rob, q)
    np.testing.assert_allclose(shapes[:, 0], rob.A, atol=1e-9)
    np.testing.assert_allclose(shapes[:, -1], rob.attachment_points(q), atol=1e-6)


def test_massless_cables_hold_the_platform_at_home():
    """A density of 0: the sag error is exactly 0 and the lengths are the straight ones."""
    rob = load_robot("suspended4")
    e, st = sag.sag_error(rob, 0.0, 2e6)
    assert np.all(e == 0.0)
    e, st = sag.sag_error(rob, 0.05, 2e6)
    # heavy cables reach less far for the same unstretched length: the platform rises toward
    # its anchors (2.43 mm at 0.05 kg/m), and does not move sideways
    assert e[2] == pytest.approx(2.426e-3, rel=1e-3) and np.all(np.abs(e[:2]) < 1e-9)


def test_for_tension_by_newton_agrees_with_the_bracket():
    """for_tension's Newton step on (θ, L0) and its bracket on L0 (brentq over `cable`) give
    the same taut cable to 1e-9 at 100 random ends, weights, stiffnesses and tensions; from a
    nearby cable (guess) too; and sag.for_tensions at a hold's tensions gives its lengths."""
    rng = np.random.default_rng(7)
    for _ in range(100):
        x, z = rng.uniform(0.2, 30.0), rng.uniform(-30.0, 30.0)
        w, EA = rng.uniform(0.05, 20.0), 10 ** rng.uniform(4, 8)
        t = rng.uniform(1.0, 5.0) * w * np.hypot(x, z)
        fast = catenary._for_tension_newton(x, z, t, w, EA)
        try:
            slow = _bracket(x, z, t, w, EA)
        except catenary.CatenaryError:  # the bracket found none: what Newton found joins the ends
            if fast is not None:
                assert np.allclose(catenary.end(fast.H, fast.V0, fast.L0, w, EA), (x, z), rtol=0, atol=1e-9 * (x + abs(z)))
            continue
        assert fast is not None
        assert abs(fast.L0 / slow.L0 - 1) < 1e-9 and abs(fast.H / slow.H - 1) < 1e-9
        near = catenary.for_tension(x, z, t * 1.01, w, EA, guess=fast)
        again = _bracket(x, z, t * 1.01, w, EA)
        assert abs(near.L0 / again.L0 - 1) < 1e-9
    rob = load_robot("suspended4")
    st = sag.hold(rob, rob.home, 0.1, 2e4)
    again = sag.for_tensions(rob, rob.home, st.platform_tension, 0.1, 2e4)
    assert np.allclose(again.L0, st.L0, rtol=1e-9) and np.allclose(again.W, st.W, atol=1e-9)


def _bracket(x, z, t, w, EA):
    """for_tension with its Newton step turned off: the bracket alone."""
    import unittest.mock

    with unittest.mock.patch.object(catenary, "_for_tension_newton", lambda *a, **k: None):
        return catenary.for_tension(x, z, t, w, EA)
