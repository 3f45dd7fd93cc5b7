"""What a model-based controller commands where no tension distribution meets the demanded
wrench (issue 42): the nearest feasible wrench's tensions, against an independent solver; each
policy told apart by its result; the counts of unserved samples and clipped pulls in the
metrics and the table; the one warning line."""

import numpy as np
import pytest

import cddr_mj
from cddr_mj.control.controllers import Observation
from cddr_mj.control.model_based import CTC, CTCParams
from cddr_mj.core.lazy import optimize
from cddr_mj.model import dynamics
from cddr_mj.model.robot import load_robot
from cddr_mj.model.tension import closed_form, held_within, nearest
from cddr_mj.sim.simulation import simulate

TORQUE = dict(plants=("physics",), winch="torque", video=False, figures=False)


def _slsqp(A, b, lo, hi):
    """min ‖A t − b‖² within the bounds, by a general solver (not BVLS)."""
    x0 = 0.5 * (lo + hi)
    res = optimize.minimize(lambda t: np.sum((A @ t - b) ** 2), x0, jac=lambda t: 2 * A.T @ (A @ t - b),
                            method="SLSQP", bounds=list(zip(lo, hi)), options={"ftol": 1e-14, "maxiter": 500})
    return res.x


def test_nearest_is_the_bounded_least_squares_optimum_in_the_inverse_mass_metric():
    geo = load_robot("ipanema1")
    rng = np.random.default_rng(4)
    lo, hi = np.full(geo.n, 10.0), np.full(geo.n, 300.0)
    for _ in range(6):
        q = np.array(geo.home, dtype=float) + np.concatenate([rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.05, 0.05, 3)])
        W = geo.structure_matrix(q)
        M = dynamics.mass_matrix(geo, q)
        w = rng.normal(0.0, 2000.0, geo.m)  # far beyond what the band can exert
        t = nearest(W, w, lo, hi, M)
        assert np.all(t >= lo - 1e-12) and np.all(t <= hi + 1e-12)
        assert not held_within(closed_form(W, w, lo, hi), lo, hi)
        L = np.linalg.cholesky(M)
        A, b = np.linalg.solve(L, W), np.linalg.solve(L, w)
        ref = _slsqp(A, b, lo, hi)
        cost = lambda x: float(np.sum((A @ x - b) ** 2))  # noqa: E731
        assert cost(t) <= cost(ref) * (1 + 1e-6) + 1e-9
        r = W @ t - w  # the unserved wrench, by its metric: rᵀ M⁻¹ r
        assert cost(t) == pytest.approx(float(r @ np.linalg.solve(M, r)), rel=1e-9)


def test_nearest_serves_a_feasible_wrench_exactly():
    geo = load_robot("ipanema1")
    q = np.array(geo.home, dtype=float)
    W = geo.structure_matrix(q)
    w = geo.gravity_wrench(q)  # what the cables exert to hold the weight
    assert held_within(closed_form(W, w, 10.0, 300.0), 10.0, 300.0)
    t = nearest(W, w, 10.0, 300.0, dynamics.mass_matrix(geo, q))
    np.testing.assert_allclose(W @ t, w, atol=1e-6)
    assert np.all(t >= 10.0) and np.all(t <= 300.0)


def _obs(geo, q, error):
    z = np.zeros(geo.m)
    return Observation(k=0, t=0.0, ts=0.001, position=q, reference=q + error, reference_rate=z, error=error,
                       anchors=np.asarray(geo.anchors), lengths=None, tensions=None, coords=geo.coords,
                       n_cables=geo.n, velocity=z, reference_acceleration=z, robot=geo, drive=(0.0, 0.0, 0.0))


@pytest.mark.parametrize("policy", ["nearest", "hold"])
def test_each_unserved_policy_by_its_result(policy):
    """A reachable demand, then one out of reach: "hold" commands the first sample's tensions
    again; "nearest" the bounded least-squares tensions of the second demand (neither is the
    second demand's distribution clipped into the band)."""
    geo = load_robot("ipanema1")
    q = np.array(geo.home, dtype=float)
    c = CTC(CTCParams(unserved=policy))
    first = c.step(_obs(geo, q, np.zeros(geo.m)))
    assert c.infeasible == 0
    far = np.array([0.3, 0.1, -0.05, 0.0, 0.0, 0.2])  # 0.3 m at kp 400: 3000 N and more
    second = c.step(_obs(geo, q, far))
    assert int(c.infeasible) == 1
    lo, hi = geo.t_min, geo.t_max
    W = geo.structure_matrix(q)
    w = dynamics.mass_matrix(geo, q) @ (400.0 * far) + dynamics.bias(geo, q, np.zeros(geo.m))
    clipped = np.clip(closed_form(W, w, lo, hi), lo, hi)
    assert not np.allclose(second, clipped)
    if policy == "hold":
        np.testing.assert_array_equal(second, first)
    else:
        np.testing.assert_allclose(second, nearest(W, w, lo, hi, dynamics.mass_matrix(geo, q)), atol=1e-9)
        assert (W @ second)[0] > (W @ first)[0] + 100  # it pulls toward the target


def test_an_unservable_step_recovers_says_so_and_counts_it(tmp_path, capsys):
    """The issue's run: ipanema1's default step jumps, so the first samples' demand is out of
    reach. ctc and pdg (other gains than ctc's: with equal gains on this isotropic body, a
    step's two laws are one) recover to within 1 mm, differ, and their unserved samples and
    clipped pulls are in metrics.json, the table and one warning line each."""
    import json

    from cddr_mj.cli.run import main

    rc = main(["step", "--robot", "ipanema1", "--plant", "physics", "--winch", "torque", "--controllers", "ctc,pdg",
               "--duration", "2", "--set", "pdg.wn=15", "--no-video", "--no-figures", "--out", str(tmp_path)])
    out, err = capsys.readouterr()
    assert rc == 0
    run = next(tmp_path.iterdir())
    m = json.loads((run / "metrics.json").read_text())["runs"]["physics"]
    for c in ("ctc", "pdg"):
        final = np.array([m[c]["final_error"][a] for a in ("x", "y", "z")])
        assert np.linalg.norm(final) < 1e-3, (c, final)
        assert 0 < m[c]["infeasible_samples"] < 2000 and m[c]["clipped_samples"] > 0
        assert m[c]["infeasible_fraction"] == pytest.approx(m[c]["infeasible_samples"] / 2000)
    assert m["ctc"]["ise"] != m["pdg"]["ise"]
    assert "| infeasible samples | clipped samples |" in out
    warned = [ln for ln in err.splitlines() if "warning" in ln]
    assert len(warned) == 2 and all("use a smooth --profile" in ln for ln in warned), err
    assert "ctc on the physics plant: no tension distribution met the demanded wrench in" in warned[0]


def test_holding_freezes_the_same_run_where_nearest_recovers():
    kw = dict(robot="ipanema1", duration=1.0, controllers=("ctc",), **TORQUE)
    held = simulate(cddr_mj.config("step", params={"ctc": {"unserved": "hold"}}, **kw), "ctc", "physics")
    near = simulate(cddr_mj.config("step", **kw), "ctc", "physics")
    assert held.infeasible_samples == len(held.t)  # never served: it held the start's tensions throughout
    assert near.infeasible_samples < len(near.t) // 2
    drop = lambda r: r.reference_dense[-1, 2] - r.position_dense[-1, 2]  # noqa: E731
    assert abs(drop(near)) < 0.01 < abs(drop(held))


def test_a_served_run_counts_nothing_and_warns_nothing():
    cfg = cddr_mj.config("step", robot="ipanema1", profile="quintic", duration=1.0, controllers=("ctc",), **TORQUE)
    r = cddr_mj.run(cfg)
    m = r.metrics["physics"]["ctc"]
    assert m["infeasible_samples"] == 0 and m["infeasible_fraction"] == 0.0 and r.warnings() == []
