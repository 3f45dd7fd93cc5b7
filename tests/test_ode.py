"""The kinematic plant's Dormand-Prince integrator (sim/ode.py) against known answers and
scipy's RK45."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cddr_mj.sim import ode


def test_the_continuous_extension_is_fourth_order():
    """One step of y' = y from 1 (tolerances that accept it whole): the interpolant inside
    the step errs as h⁵ (halving h divides it by about 32), the step's end as h⁶."""
    errs = []
    for h in (0.2, 0.1, 0.05):
        grid = np.array([h / 3, h / 2, h])
        y, _, steps = ode.hold(lambda y: y.copy(), np.array([1.0]), grid, h, 1.0, 1.0, 10)
        assert steps == 1
        errs.append(np.abs(y[:, 0] - np.exp(grid)))
    inside = [e[1] for e in errs]
    assert 24 < inside[0] / inside[1] < 40 and 24 < inside[1] / inside[2] < 40, inside
    ends = [e[2] for e in errs]
    assert ends[0] / ends[1] > 48 and ends[1] / ends[2] > 48, ends


def test_a_pendulum_matches_scipy_rk45_at_the_same_tolerances():
    """θ'' = −sin θ over 5 s read at 500 points: as close to DOP853 at 1e-13 as scipy's
    RK45 at the same tolerances is, in about as many steps."""
    f = lambda y: np.array([y[1], -np.sin(y[0])])  # noqa: E731
    grid = np.linspace(0.01, 5.0, 500)
    y, h, steps = ode.hold(f, np.array([1.0, 0.0]), grid, 0.0, 1e-10, 1e-12, 10_000)
    theirs = solve_ivp(lambda t, y: f(y), (0, 5), [1.0, 0.0], method="RK45", rtol=1e-10, atol=1e-12, t_eval=grid)
    exact = solve_ivp(lambda t, y: f(y), (0, 5), [1.0, 0.0], method="DOP853", rtol=1e-13, atol=1e-14, t_eval=grid)
    ours_err = np.abs(y - exact.y.T).max()
    their_err = np.abs(theirs.y.T - exact.y.T).max()
    assert ours_err < 2 * their_err and ours_err < 3e-10, (ours_err, their_err)
    their_steps = len(solve_ivp(lambda t, y: f(y), (0, 5), [1.0, 0.0], method="RK45", rtol=1e-10, atol=1e-12).t) - 1
    assert abs(steps - their_steps) <= 3, (steps, their_steps)
    assert h > 0


def test_holds_in_turn_equal_one_long_integration():
    """Ten holds of 0.1 s, each from the last one's end and step, land where one 1 s
    integration does, to the tolerance."""
    f = lambda y: np.array([y[1], -np.sin(y[0])])  # noqa: E731
    y, h = np.array([1.0, 0.0]), 0.0
    for _ in range(10):
        path, h, _ = ode.hold(f, y, np.linspace(0.01, 0.1, 10), h, 1e-10, 1e-12, 1000)
        y = path[-1]
    exact = solve_ivp(lambda t, y: f(y), (0, 1), [1.0, 0.0], method="DOP853", rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(y, exact.y[:, -1], rtol=0, atol=1e-9)


def test_failures_are_raised_not_looped():
    """A right-hand side that turns non-finite, and more steps than allowed, each raise."""
    with pytest.raises(ode.StepFailure, match="not finite"):
        ode.hold(lambda y: np.array([np.nan]), np.array([1.0]), np.array([0.1]), 0.01, 1e-10, 1e-12, 100)
    with pytest.raises(ode.StepLimit):
        ode.hold(lambda y: np.array([y[1], -1e4 * y[0]]), np.array([1.0, 0.0]), np.array([1.0]), 0.0, 1e-10, 1e-12, 5)
    seen = []
    ode.hold(lambda y: -y, np.array([1.0]), np.array([0.5, 1.0]), 0.0, 1e-8, 1e-10, 100,
             check=lambda t, y: seen.append(t))
    assert seen == sorted(seen) and seen[-1] == 1.0
