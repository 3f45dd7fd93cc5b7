import numpy as np
import pytest

from cddr_mj.analysis import metrics as analysis
def test_ise_of_first_order_decay():
    # e(t) = e0 exp(-t / tau): ISE = e0^2 tau / 2 (1 - exp(-2T / tau))
    e0, tau, T = 0.2, 0.5, 10.0
    t = np.linspace(0.0, T, 200_001)
    e = e0 * np.exp(-t / tau)
    want = e0**2 * tau / 2 * (1 - np.exp(-2 * T / tau))
    np.testing.assert_allclose(analysis.ise(t, e[:, None]), [want], rtol=1e-8)


def test_ise_of_linear_ramp_is_exact_enough():
    # e(t) = 1 - t on [0, 1]: ∫ e^2 = 1/3; the trapezoid error is h^2/6
    t = np.linspace(0, 1, 1001)
    got = analysis.ise(t, (1 - t)[:, None])[0]
    assert got == pytest.approx(1 / 3 + (1e-3) ** 2 / 6, rel=1e-12)


def test_ise_sampled_by_hand():
    # samples 0.2, 0.1, 0.05 held for Ts = 0.1: 0.1 * (0.04 + 0.01 + 0.0025) = 0.00525
    e = np.array([[0.2, -0.2], [0.1, -0.1], [0.05, -0.05]])
    np.testing.assert_allclose(analysis.ise_sampled(e, 0.1), [0.00525, 0.00525], rtol=1e-14)


def test_delta_reproduces_the_papers_table_4():
    # Table 4: PI 0.0080, SMC 0.0039, Fuzzy-SMC 0.0017 -> Δ1 = 78.57, Δ2 = 129.89
    assert analysis.delta_pct(0.0039, 0.0017) == pytest.approx(78.57, abs=0.005)
    assert analysis.delta_pct(0.0080, 0.0017) == pytest.approx(129.90, abs=0.01)


def test_delta_of_the_papers_table_5_is_not_its_printed_value():
    # Table 5 prints Δ1 = 78.57 but its ISE values give 71.43; Δ2 = 133.33 does follow
    assert analysis.delta_pct(0.0038, 0.0018) == pytest.approx(71.43, abs=0.005)
    assert analysis.delta_pct(0.0090, 0.0018) == pytest.approx(133.33, abs=0.005)


def test_step_response_overshoot_and_settling():
    t = np.linspace(0, 10, 10_001)
    target = np.array([0.2, -0.2])
    # under-damped response: 1 - exp(-t) cos(2t) scaled to the step
    shape = 1 - np.exp(-t) * np.cos(2 * t)
    p = target[None, :] * shape[:, None]
    r = analysis.step_response(t, p, (0.0, 0.0), target)
    over = 100 * (shape.max() - 1)
    assert r["overshoot_pct"]["x"] == pytest.approx(over, rel=1e-9)
    assert r["overshoot_pct"]["y"] == pytest.approx(over, rel=1e-9)
    settle = r["settling_time_s"]["x"]
    assert np.all(np.abs(shape[t >= settle] - 1) <= 0.02)
    assert np.abs(shape[t < settle][-1] - 1) > 0.02


def test_step_response_without_a_step_on_an_axis():
    t = np.linspace(0, 1, 11)
    p = np.zeros((11, 2))
    r = analysis.step_response(t, p, (0.0, 0.0), (0.0, 0.1))
    assert r["overshoot_pct"]["x"] is None
    assert r["settling_time_s"]["y"] is None  # never reaches the band


def test_run_report_is_exactly_the_expected_markdown():
    # written by hand: the tables' layout is what users paste into papers
    from cddr_mj.outputs.tables import run_report

    def m(x, y, xs, ys, **extra):
        return {"ise": {"x": x, "y": y}, "ise_sampled": {"x": xs, "y": ys}, **extra}

    runs = {
        "kinematic": {"pi": m(0.001, 0.002, 0.003, 0.004), "my_ctrl": m(0.5, 0.25, 1.0, 2.0)},
        "physics": {"pi": m(0.0011, 0.0021, 0.0031, 0.0041, tension_min=0.5, tension_max=49.875, slack_fraction=0.0125),
                    "my_ctrl": m(0.6, 0.3, 1.5, 2.5)},
    }
    comparisons = {("kinematic", "physics"): {"pi": {"max_deviation": 0.0123456, "rms_deviation": 0.0004},
                                              "my_ctrl": {"max_deviation": 0.1, "rms_deviation": 0.05}}}
    want = """# step: ISE by plant and controller

## kinematic plant: ISE (dense trajectory)

|  | PI | my_ctrl | Δ1 % | Δ2 % |
|---|---|---|---|---|
| X | 0.001000 | 0.500000 | — | — |
| Y | 0.002000 | 0.250000 | — | — |

kinematic plant: ISE of the samples (Ts·Σe²)

|  | PI | my_ctrl | Δ1 % | Δ2 % |
|---|---|---|---|---|
| X | 0.003000 | 1.000000 | — | — |
| Y | 0.004000 | 2.000000 | — | — |

## physics plant: ISE (dense trajectory)

|  | PI | my_ctrl | Δ1 % | Δ2 % |
|---|---|---|---|---|
| X | 0.001100 | 0.600000 | — | — |
| Y | 0.002100 | 0.300000 | — | — |

physics plant: ISE of the samples (Ts·Σe²)

|  | PI | my_ctrl | Δ1 % | Δ2 % |
|---|---|---|---|---|
| X | 0.003100 | 1.500000 | — | — |
| Y | 0.004100 | 2.500000 | — | — |

## kinematic vs physics

| controller | ISE x kinematic | ISE y kinematic | ISE x physics | ISE y physics | max dev mm | RMS dev mm | tension N after 1 s | slack % |
|---|---|---|---|---|---|---|---|---|
| PI | 0.001000 | 0.002000 | 0.001100 | 0.002100 | 12.346 | 0.400 | 0.50 … 49.88 | 1.2 |
| my_ctrl | 0.500000 | 0.250000 | 0.600000 | 0.300000 | 100.000 | 50.000 | — | — |

Δ1 = SMC vs Fuzzy-SMC, Δ2 = PI vs Fuzzy-SMC, (a − b)/((a + b)/2)·100 (Eq. 26-27).
"""
    assert run_report("step", runs, comparisons) == want


def test_running_ise_by_hand():
    """Trapezoid ∫e² dt accumulated per column on an uneven grid, from 0; its last row is ise."""
    t = np.array([0.0, 0.5, 1.5, 2.0])
    e = np.array([[1.0, 0.0], [3.0, -2.0], [-1.0, 1.0], [0.0, 0.5]])
    want = np.array([[0.0, 0.0],
                     [0.5 * (1 + 9) * 0.5, 0.5 * (0 + 4) * 0.5],
                     [2.5 + 0.5 * (9 + 1) * 1.0, 1.0 + 0.5 * (4 + 1) * 1.0],
                     [7.5 + 0.5 * (1 + 0) * 0.5, 3.5 + 0.5 * (1 + 0.25) * 0.5]])
    got = analysis.running_ise(t, e)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    np.testing.assert_allclose(got[-1], analysis.ise(t, e), rtol=0, atol=1e-15)
