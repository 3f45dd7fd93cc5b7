"""The closed-loop poles of the built-in controllers, against hand numbers and against the
simulated response of the sampled kinematic plant (period, decay per sample)."""

import numpy as np
import pytest

import cddr_mj
from cddr_mj.analysis.linear import closed_loop_poles, loop_matrix, poles_table
from cddr_mj.sim.simulation import simulate


def test_pi_with_one_sample_of_delay_is_marginal():
    """PI at Kp·Ts = 1 with one sample of delay (the issue's independent numbers): poles
    0.5004 ± 0.8658j (|z| = 1.0000003) and 0.9992."""
    cfg = cddr_mj.config("step")
    p = closed_loop_poles("pi", cfg.params_of("pi"), 0.1, 1)
    assert (p.kp, p.ki) == pytest.approx((10.0, 0.08))
    z = sorted(p.poles, key=lambda v: (abs(v.imag), v.real))
    assert z[0] == pytest.approx(0.9992, abs=1e-4)
    assert z[1].real == pytest.approx(0.5004, abs=1e-4) and abs(z[1].imag) == pytest.approx(0.8658, abs=1e-4)
    assert p.radius == pytest.approx(1.0000003, abs=1e-7) and p.period_s == pytest.approx(0.6, abs=1e-3)


def test_loop_matrix_by_hand_without_delay():
    """d = 0, forward rule: P' = P − Ts·Kp·P + Ts·Ki·A, A' = A − Ts·P (the previous error is stored too)."""
    M = loop_matrix(2.0, 3.0, 0.1, 0, "forward")
    np.testing.assert_allclose(M[:2, :2], [[1 - 0.2, 0.3], [-0.1, 1.0]], atol=1e-15)
    # the sigmoid SMC linearised: v = (lam + k1/delta) e + (k1 lam / delta) ∫e
    p = closed_loop_poles("smc", cddr_mj.config("step").params_of("smc"), 0.1, 0)
    assert (p.kp, p.ki) == pytest.approx((0.5 + 1 / 0.1, 1 / 0.1 * 0.5), rel=1e-6)
    assert p.radius == pytest.approx(0.95, abs=1e-6)  # [[1 − 1.05, 0.5], [−0.1, 1]]: trace 0.95, det 0


def _sampled_error(controller, delay, target, duration=20.0):
    cfg = cddr_mj.config("step", target=target, delay=delay, duration=duration, controllers=(controller,),
                         plants=("kinematic",))
    return cfg, simulate(cfg, controller, "kinematic").error[:, 0]


def test_the_simulated_response_has_the_poles_period_and_decay():
    """A 1 mm step, so that the sigmoid and the fuzzy surface stay in their linear range:
    PI with one sample of delay oscillates with the dominant pole's period (0.6 s, by its
    zero crossings), SMC and Fuzzy-SMC without delay decay by the dominant pole's |z| per sample."""
    cfg, e = _sampled_error("pi", 1, (0.001, 0.0))
    p = closed_loop_poles("pi", cfg.params_of("pi"), 0.1, 1)
    osc = e[20:] - np.mean(e[20:])
    crossings = np.flatnonzero(np.diff(np.sign(osc)) != 0)
    period = 2 * np.mean(np.diff(crossings)) * 0.1
    assert period == pytest.approx(p.period_s, rel=0.02)
    for c in ("smc", "fuzzy_smc"):
        cfg, e = _sampled_error(c, 0, (0.001, 0.0), duration=6.0)
        p = closed_loop_poles(c, cfg.params_of(c), 0.1, 0)
        ratio = e[11:41] / e[10:40]
        assert np.median(ratio) == pytest.approx(p.radius, abs=2e-3), c


def test_every_law_controller_is_tabled_at_each_delay_and_the_sign_switch_is_not():
    cfg = cddr_mj.config("step")
    rows = poles_table(cfg, delays=(0, 1))
    assert [(r.controller, r.delay) for r in rows] == [(c, d) for c in ("pi", "smc", "fuzzy_smc") for d in (0, 1)]
    assert all(r.radius < 1 for r in rows if r.delay == 0)
    sign = cddr_mj.config("step", switch="sign", controllers=("smc",))
    assert poles_table(sign) == []


def test_findings_sentences_from_hand_made_poles():
    from cddr_mj.analysis.linear import Poles
    from cddr_mj.outputs.tables import poles_findings

    rows = [Poles("pi", 0, 0.1, 10, 0.08, (0.9,)), Poles("pi", 1, 0.1, 10, 0.08, (0.5 + 0.8661j, 0.5 - 0.8661j)),
            Poles("smc", 0, 0.1, 10, 5, (0.95,)), Poles("smc", 1, 0.1, 10, 5, (0.97,))]
    pi, smc = poles_findings(rows)
    assert pi.startswith("- PI: stable with 0 sample(s) of delay or fewer; with 1 the largest |z| is 1.0000")
    assert "period of 0.6 s" in pi
    assert smc == "- SMC: stable at every delay tabled (largest |z| 0.9700)."


def test_every_rule_s_loop_matrix_by_hand_with_delay():
    """d = 1 (x = P_k, P_{k−1}, A, E), e = −P_{k−1}: forward v = Kp e + Ki A, A' = A + Ts e;
    backward v = Kp e + Ki (A + Ts e), A' = A + Ts e; trapezoid v = Kp e + Ki (A + Ts (E + e)/2),
    A' = A + Ts (E + e)/2; E' = e. The default rule is forward."""
    kp, ki, ts = 2.0, 3.0, 0.1
    want = {
        "forward": [[1, -ts * kp, ts * ki, 0], [1, 0, 0, 0], [0, -ts, 1, 0], [0, -1, 0, 0]],
        "backward": [[1, -ts * (kp + ki * ts), ts * ki, 0], [1, 0, 0, 0], [0, -ts, 1, 0], [0, -1, 0, 0]],
        "trapezoid": [[1, -ts * (kp + ki * ts / 2), ts * ki, ts * ki * ts / 2], [1, 0, 0, 0],
                      [0, -ts / 2, 1, ts / 2], [0, -1, 0, 0]],
    }
    for rule, m in want.items():
        np.testing.assert_allclose(loop_matrix(kp, ki, ts, 1, rule), m, rtol=0, atol=1e-15, err_msg=rule)
    assert np.array_equal(loop_matrix(kp, ki, ts, 1), loop_matrix(kp, ki, ts, 1, "forward"))
    np.testing.assert_allclose(loop_matrix(kp, ki, ts, 0, "trapezoid"),
                               [[1 - ts * (kp + ki * ts / 2), ts * ki, ts * ki * ts / 2], [-ts / 2, 1, ts / 2],
                                [-1, 0, 0]], rtol=0, atol=1e-15)


def test_the_poles_are_of_the_params_given_sorted_by_radius():
    """A PI of Kp 25, Ki 2 at 0.1 s without delay: its poles are those of the loop matrix of
    these gains and the params' integral rule, largest |z| first (one is real and below −1)."""
    cfg = cddr_mj.config("step", kp=25.0, ki=2.0, integral_rule="backward", controllers=("smc", "pi"),
                         switch="sign")
    params = cfg.params_of("pi")
    p = closed_loop_poles("pi", params, 0.1)
    assert p.delay == 0 and (p.kp, p.ki) == pytest.approx((25.0, 2.0))
    ev = np.linalg.eigvals(loop_matrix(25.0, 2.0, 0.1, 0, "backward"))
    ev = sorted(ev[np.abs(ev) > 1e-12], key=abs)[::-1]
    np.testing.assert_allclose(p.poles, ev, rtol=0, atol=1e-15)
    assert np.real(p.poles[0]) < -1 and abs(p.poles[0]) > abs(p.poles[-1])
    assert [abs(z) for z in p.poles] == sorted((abs(z) for z in p.poles), reverse=True)
    # the table: the sign-switched SMC is left out, the PI after it is not, with these gains
    rows = poles_table(cfg, delays=(0, 2))
    assert [(r.controller, r.delay) for r in rows] == [("pi", 0), ("pi", 2)] and rows[0] == p
    smc = closed_loop_poles("smc", cddr_mj.config("step", lam=2.0).params_of("smc"), 0.1)
    assert smc.kp == pytest.approx(2.0 + 1 / 0.1, rel=1e-6) and smc.radius == pytest.approx(0.8, abs=1e-6)  # its own lam
