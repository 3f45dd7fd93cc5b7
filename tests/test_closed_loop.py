"""Properties of every controller on every scenario and plant."""

import numpy as np
import pytest

import cddr_mj
from cddr_mj.control.controllers import Integral
from cddr_mj.pipeline.experiment import run_all
from cddr_mj.sim.simulation import SimulationError, simulate

CONTROLLERS = ("pi", "smc", "fuzzy_smc")
SCENARIOS = {
    "step": dict(scenario="step", duration=6.0),
    "square": dict(scenario="square", duration=12.0),
    "waypoints": dict(scenario="waypoints", duration=6.0, points=((0.1, 0.1), (-0.1, 0.15), (0.0, -0.2)), path_speed=0.1),
}


def cfg_for(scenario, **kw):
    return cddr_mj.config(**{**scenario, **kw}, enabled=False, figures=False)


@pytest.mark.parametrize("plant", ["kinematic", "physics"])
@pytest.mark.parametrize("scenario", list(SCENARIOS))
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_every_run_is_finite_and_well_shaped(controller, scenario, plant):
    cfg = cfg_for(SCENARIOS[scenario])
    tr = simulate(cfg, controller, plant)
    n = cfg.n_samples
    m = n * cfg.steps_per_sample + 1
    assert tr.t.shape == (n,) and tr.position.shape == (n, 2) and tr.rates_cmd.shape == (n, 4)
    assert tr.position_dense.shape == (m, 2) and tr.lengths_dense.shape == (m, 4)
    for name in ("position", "error", "integral", "command", "rates_cmd", "position_dense", "lengths_dense", "rates_dense"):
        assert np.all(np.isfinite(getattr(tr, name))), name
    # the dense record agrees with the samples at the sample times
    np.testing.assert_array_equal(tr.position_dense[:: cfg.steps_per_sample][:n], tr.position)
    if plant == "physics":
        assert np.all(tr.tension_dense >= 0.0) and np.all(tr.tension_dense <= cfg.physics.force_limit + 1e-9)
    else:
        assert tr.tension_dense is None
    # every controller moves the effector towards the reference
    assert np.linalg.norm(tr.error_dense[-1]) < np.linalg.norm(tr.error_dense[0])


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["step", "square"])
def test_full_length_runs_are_finite_and_deterministic(kind):
    cfg = cfg_for(dict(scenario=kind))  # 110 s, the paper's length
    a = run_all(cfg)
    b = run_all(cfg)
    assert a.metrics == b.metrics
    for plant in cfg.plants:
        for c in CONTROLLERS:
            np.testing.assert_array_equal(a.records[plant][c].position_dense, b.records[plant][c].position_dense)
            assert all(np.isfinite(v) for v in a.metrics[plant][c]["ise"].values())
    assert a.metrics["physics"]["fuzzy_smc"]["fuzzy_saturated_samples"] == 0


@pytest.mark.parametrize("kind", ["step", "square"])
def test_stiff_servo_physics_matches_kinematic_ise(kind):
    """With a stiff servo (kv 500, 10 g: m/kv = 20 µs, stepped at 10 µs), a 0.2 ms grid and
    Ts = 10 ms the physics run is the kinematic model: ISE within 1 % for every controller."""
    cfg = cfg_for(dict(scenario=kind, duration=4.0), kv=500.0, mass=0.01, force_limit=1e4, timestep=0.0002, ts=0.01)
    assert cfg.physics.physics_substeps == 20
    r = run_all(cfg)
    for c in CONTROLLERS:
        for a in ("x", "y"):
            k, p = r.metrics["kinematic"][c]["ise"][a], r.metrics["physics"][c]["ise"][a]
            assert abs(p / k - 1) < 0.01, (c, a, p, k)
        assert r.comparisons[("kinematic", "physics")][c]["max_deviation"] < 1e-3


def test_softer_servo_lags_more():
    """With a force limit that does not bind, the deviation from the kinematic run falls as
    kv rises. (With the 50 N limit binding at 1 ms steps it rises again past kv ~ 200: see
    the kv sweep of the paper report.)"""
    base = dict(scenario="square", duration=10.0)
    dev = []
    for kv in (2000.0, 100.0, 20.0):
        r = run_all(cfg_for(base, kv=kv, force_limit=1e4, controllers=("smc",)))
        dev.append(r.comparisons[("kinematic", "physics")]["smc"]["rms_deviation"])
    assert dev[0] < dev[1] < dev[2]


def test_kinematic_plant_is_converged():
    """The RK45 tolerance is far below what the ISE resolves (measured: ~1e-10 relative)."""
    sc = dict(scenario="square", duration=10.0)
    a = simulate(cfg_for(sc, rtol=1e-10, atol=1e-12), "smc", "kinematic")
    b = simulate(cfg_for(sc, rtol=1e-12, atol=1e-14), "smc", "kinematic")
    ia = np.trapezoid(a.error_dense**2, a.t_dense, axis=0)
    ib = np.trapezoid(b.error_dense**2, b.t_dense, axis=0)
    np.testing.assert_allclose(ia, ib, rtol=1e-8)
    assert np.max(np.abs(a.position_dense - b.position_dense)) < 1e-9


def test_pi_first_sample_is_deadbeat_on_the_kinematic_plant():
    """Kp Ts = 1 with Ki = 0: the first held command v = e0 / Ts would reach the target in
    one period if J stayed constant; along an axis of symmetry it nearly does."""
    cfg = cfg_for(dict(scenario="step", duration=0.2, target=(0.1, 0.0)), ki=0.0)
    tr = simulate(cfg, "pi", "kinematic")
    np.testing.assert_allclose(tr.command[0], [1.0, 0.0])
    assert abs(tr.position[1, 1]) < 1e-12  # symmetry keeps y at 0
    assert abs(tr.position[1, 0] - 0.1) < 0.01


@pytest.mark.parametrize("rule, want", [
    ("forward", [0.0, 0.02, 0.03]),
    ("backward", [0.02, 0.03, 0.035]),
    ("trapezoid", [0.0, 0.015, 0.0225]),
])
def test_integral_rules_by_hand(rule, want):
    integ = Integral(rule, 0.1)
    got = []
    for e in (0.2, 0.1, 0.05):
        e = np.array([e, -e])
        i = integ.value(e)
        got.append(i[0])
        np.testing.assert_allclose(i[1], -i[0])
        integ.commit(e, i)
    np.testing.assert_allclose(got, want, atol=1e-15)


@pytest.mark.parametrize("rule, want", [
    ("forward", [0.0, 0.02, 0.03]),
    ("backward", [0.02, 0.03, 0.035]),
    ("trapezoid", [0.0, 0.015, 0.0225]),
])
def test_a_law_controller_applies_its_integral_rule(rule, want):
    """PI with Kp = 0, Ki = 1 through reset/step: its command and last_integral are ∫e by the
    rule (the same hand values as above)."""
    from cddr_mj.control.controllers import Observation, PIParams, make_controller

    pi = make_controller("pi", PIParams(kp=0.0, ki=1.0, integral_rule=rule))
    got = []
    for k, e in enumerate((0.2, 0.1, 0.05)):
        err = np.array([e, -e])
        obs = Observation(k=k, t=0.1 * k, ts=0.1, position=-err, reference=np.zeros(2), reference_rate=np.zeros(2),
                          error=err, anchors=np.zeros((4, 2)))
        if k == 0:
            pi.reset(obs)
        v = pi.step(obs)
        np.testing.assert_array_equal(v, pi.last_integral)
        got.append(v[0])
        assert v[1] == -v[0]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)


def test_sign_switch_chatters_more_than_sigmoid():
    sc = dict(scenario="step", duration=10.0)
    tv = {}
    for sw in ("sigmoid", "sign"):
        r = run_all(cfg_for(sc, switch=sw, controllers=("smc",), plants=("kinematic",)))
        tv[sw] = r.metrics["kinematic"]["smc"]["rate_cmd_total_variation"]
    assert tv["sign"] > 5 * tv["sigmoid"]


def test_runaway_names_controller_plant_and_time():
    # a huge gain at a long sample period overshoots out of the frame
    cfg = cfg_for(dict(scenario="step", duration=5.0), kp=40.0, controllers=("pi",))
    with pytest.raises(SimulationError, match=r"pi on the kinematic plant stopped at t=\d+\.\d+ s: runaway"):
        simulate(cfg, "pi", "kinematic")
    with pytest.raises(SimulationError, match=r"pi on the physics plant stopped at t="):
        simulate(cfg, "pi", "physics")


def test_controller_laws_by_hand():
    from cddr_mj.control.controllers import FuzzySMCParams, PIParams, SMCParams, make_controller

    e, i, pd = np.array([0.2, -0.1]), np.array([0.05, 0.0]), np.array([0.01, 0.0])
    np.testing.assert_allclose(make_controller("pi").law(e, i, pd), 10 * e + 0.08 * i)
    sigma = e + 0.5 * i
    np.testing.assert_allclose(make_controller("smc").law(e, i, pd), pd + 0.5 * e + sigma / (np.abs(sigma) + 0.1))
    sign = make_controller("smc", SMCParams(switch="sign"))
    np.testing.assert_allclose(sign.law(e, i, pd), pd + 0.5 * e + np.sign(sigma))
    np.testing.assert_array_equal(sign.law(np.zeros(2), np.zeros(2), pd), pd)  # sign(0) = 0: no switching on the surface
    fz = make_controller("fuzzy_smc")
    s = fz.surface(e, i)
    np.testing.assert_allclose(fz.law(e, i, pd), pd + 0.5 * e + s / (np.abs(s) + 0.1))
    direct = make_controller("fuzzy_smc", FuzzySMCParams(law="direct"))
    np.testing.assert_allclose(direct.law(e, i, pd), pd + 0.5 * e + s)
    pi = make_controller("pi", PIParams(kp=2.0, ki=3.0))
    np.testing.assert_allclose(pi.law(e, i, pd), 2 * e + 3 * i)


USER_PARTS = '''
import numpy as np

SEEN = []


def _j(p, anchors):
    d = p - anchors
    return d / np.linalg.norm(d, axis=1, keepdims=True)  # rows: unit vectors anchor -> effector


class VelocityP:
    name = "velocity_p"

    def reset(self, obs):
        pass

    def step(self, obs):
        SEEN.append((obs.k, obs.t, obs.position.copy(), obs.lengths, obs.tensions, obs.reference, obs.reference_rate,
                     obs.error, obs.ts, obs.anchors))
        return 2.0 * obs.error


class BarePlant:
    """The least a plant needs (no observe, no Params): Euler steps of Pdot = J* L_dot."""

    name = "bare"

    def __init__(self, robot, ts, n_samples):
        self.anchors, self.ts, self.p = np.asarray(robot.anchors, dtype=float), ts, []

    def reset(self, p0):
        self.p = [np.asarray(p0, dtype=float)]
        return self.p[0].copy()

    def hold(self, ldot):
        self.p.append(self.p[-1] + self.ts * np.linalg.pinv(_j(self.p[-1], self.anchors)) @ ldot)
        return self.p[-1].copy()

    def dense(self):
        p = np.array(self.p)
        return {"position": p, "lengths": np.linalg.norm(p[:, None] - self.anchors, axis=2), "rates": np.zeros((len(p), 4))}


class CableRateP(VelocityP):
    """The same law, returned as cable rates L_dot = J v."""

    name = "cable_rate_p"
    output = "cable_rates"

    def step(self, obs):
        return _j(obs.position, obs.anchors) @ (2.0 * obs.error)
'''


@pytest.fixture
def user_parts(tmp_path, clean_registry):
    f = tmp_path / "user_parts.py"
    f.write_text(USER_PARTS)
    return str(f)


@pytest.mark.parametrize("plant", ["kinematic", "physics"])
def test_a_cable_rate_controller_equals_its_velocity_twin(user_parts, plant):
    specs = (f"{user_parts}:VelocityP", f"{user_parts}:CableRateP")
    cfg = cddr_mj.config("step", duration=2.0, target=(0.1, -0.05), controllers=specs, enabled=False, figures=False)
    a, b = (simulate(cfg, s, plant) for s in specs)
    np.testing.assert_allclose(b.position_dense, a.position_dense, atol=1e-12)
    np.testing.assert_allclose(b.command, a.command, atol=1e-12)  # the loop recovers v = J* L_dot
    np.testing.assert_allclose(b.rates_cmd, a.rates_cmd, atol=1e-12)
    assert np.abs(a.position_dense[-1] - (0.1, -0.05)).max() < 3e-3  # it moved to the target (0.8^20 of 0.1 m left)


def test_observations_carry_what_each_plant_measures(user_parts):
    from cddr_mj.model.kinematics import cable_lengths

    spec = f"{user_parts}:VelocityP"
    cfg = cddr_mj.config("step", duration=0.5, target=(0.1, -0.05), controllers=(spec,), enabled=False, figures=False)
    for plant in ("kinematic", "physics"):
        tr = simulate(cfg, spec, plant)
        from cddr_mj.core.registry import controllers as reg

        seen = reg.get(reg.resolve(spec)).step.__globals__["SEEN"]
        assert [s[0] for s in seen] == list(range(5))
        for k, t, p, lengths, tensions, ref, ref_rate, err, ts, anchors in seen:
            assert t == pytest.approx(0.1 * k) and ts == 0.1
            np.testing.assert_array_equal(ref, tr.reference[k])
            np.testing.assert_array_equal(ref_rate, tr.reference_rate[k])
            np.testing.assert_allclose(err, tr.reference[k] - p, atol=0)
            np.testing.assert_array_equal(anchors, np.array(cfg.robot.anchors))
            np.testing.assert_allclose(p, tr.position[k], atol=0)
            np.testing.assert_allclose(lengths, cable_lengths(p, np.array(cfg.robot.anchors)), atol=1e-12)
            if plant == "physics":  # the tensions at that instant, as the record has them
                np.testing.assert_allclose(tensions, tr.tension_dense[k * 100], atol=1e-12)
                assert np.all(tensions >= 0.0)
            else:
                assert tensions is None
        seen.clear()


FP_PARTS = '''
import numpy as np


class _Bad:
    def reset(self, obs):
        pass

    def step(self, obs):
        if obs.k < 3:
            return 0.1 * obs.error
        return self.bad() * obs.error


class Overflow(_Bad):
    name = "fp_overflow"

    def bad(self):
        return np.float64(1e300) * np.float64(1e300)


class Invalid(_Bad):
    name = "fp_invalid"

    def bad(self):
        return np.float64(0.0) / np.float64(0.0)


class Divide(_Bad):
    name = "fp_divide"

    def bad(self):
        return np.float64(1.0) / np.float64(0.0)
'''


@pytest.mark.parametrize("cls, what", [("Overflow", "overflow"), ("Invalid", "invalid value"),
                                       ("Divide", "divide by zero")])
def test_numbers_leaving_floating_point_end_the_run_by_name(tmp_path, clean_registry, cls, what):
    f = tmp_path / "fp_parts.py"
    f.write_text(FP_PARTS)
    spec = f"{f}:{cls}"
    cfg = cddr_mj.config("step", duration=1.0, controllers=(spec,), enabled=False, figures=False)
    with pytest.raises(SimulationError, match=rf"stopped at t=0\.30 s: FloatingPointError: {what}"):
        simulate(cfg, spec, "kinematic")
    assert np.geterr()["over"] == "warn"  # and the caller's numpy settings are back


def test_cable_rates_use_the_configured_anchors():
    # a 0.9 x 0.6 m frame, not the paper's: L_dot = J(P) v with J from these anchors, formed here
    anchors = ((-0.45, -0.3), (0.45, -0.3), (0.45, 0.3), (-0.45, 0.3))
    cfg = cddr_mj.config("step", duration=1.0, target=(0.1, 0.05), anchors=anchors, controllers=("pi",),
                         enabled=False, figures=False)
    tr = simulate(cfg, "pi", "kinematic")
    a = np.array(anchors)
    d = tr.position[:, None, :] - a
    u = d / np.linalg.norm(d, axis=2, keepdims=True)
    np.testing.assert_allclose(tr.rates_cmd, np.einsum("kij,kj->ki", u, tr.command), atol=1e-12)
    np.testing.assert_allclose(tr.lengths_dense, np.linalg.norm(tr.position_dense[:, None, :] - a, axis=2), atol=1e-12)


def test_a_taut_physics_record_carries_its_band_and_setpoints():
    cfg = cddr_mj.config("step", duration=1.0, target=(0.1, 0.05), controllers=("smc",), enabled=False, figures=False)
    phys = simulate(cfg, "smc", "physics")
    kin = simulate(cfg, "smc", "kinematic")
    r = cfg.physics
    assert (phys.t_min, phys.t_max) == (r.pretension, r.t_high) == (0.5, 50.0)
    assert (kin.t_min, kin.t_max) == (0.0, 0.0) and kin.tension_setpoint is None and kin.tension_dense is None
    sp = phys.tension_setpoint
    assert sp.shape == (cfg.n_samples, 4)
    assert np.all(sp >= r.pretension - 1e-9) and np.all(sp <= r.t_high + 1e-9)
    assert phys.infeasible_samples == 0


def test_a_plant_without_observe_gives_no_lengths_or_tensions(user_parts):
    from cddr_mj.core.registry import plants as plant_reg

    entries, specs = dict(plant_reg._entries), dict(plant_reg._specs)
    try:
        spec, plant = f"{user_parts}:VelocityP", f"{user_parts}:BarePlant"
        cfg = cddr_mj.config("step", duration=0.5, target=(0.1, -0.05), controllers=(spec,), plants=(plant,),
                             enabled=False, figures=False)
        tr = simulate(cfg, spec, plant)
        from cddr_mj.core.registry import controllers as reg

        seen = reg.get(reg.resolve(spec)).step.__globals__["SEEN"]
        assert [s[0] for s in seen] == list(range(5))
        assert all(s[3] is None and s[4] is None for s in seen)  # neither lengths nor tensions
        np.testing.assert_allclose(tr.position[1], 0.8 * 0.0 + 0.2 * np.array([0.1, -0.05]), atol=1e-12)
        assert tr.tension_dense is None and tr.tension_setpoint is None and tr.infeasible_samples == 0
        seen.clear()
    finally:
        plant_reg._entries.clear()
        plant_reg._entries.update(entries)
        plant_reg._specs.clear()
        plant_reg._specs.update(specs)


def test_fuzzy_smc_params_and_saturation_metrics():
    from types import SimpleNamespace

    from cddr_mj.control.controllers import FuzzySMC, FuzzySMCParams
    from cddr_mj.core.errors import ConfigError

    assert FuzzySMCParams(backend="skfuzzy", output_points=3).backend == "skfuzzy"  # 3 is the fewest
    for bad in (2, 5.0, True, "101"):
        with pytest.raises(ConfigError, match="--fuzzy-points must be an integer >= 3"):
            FuzzySMCParams(output_points=bad)
    # surface evaluations (one per axis and sample) whose e or ∫e lies beyond the universe
    # [-2, 2] (the edge itself is inside): 2 of 8
    rec = SimpleNamespace(error=np.array([[0.1, 0.0], [2.5, 0.0], [0.0, 0.0], [2.0, -2.0]]),
                          integral=np.array([[0.0, 0.0], [0.0, 0.0], [0.0, -3.0], [0.0, 0.0]]))
    assert FuzzySMC.record_metrics(rec) == {"fuzzy_saturated_samples": 2, "fuzzy_saturated_fraction": 0.25}


@pytest.mark.parametrize("cls, field", [("PIParams", "kp"), ("PIParams", "ki"), ("SMCParams", "lam"),
                                        ("SMCParams", "k1"), ("SMCParams", "delta"), ("FuzzySMCParams", "lam")])
def test_negative_gains_are_refused_by_name(cls, field):
    import importlib

    from cddr_mj.core.errors import ConfigError

    params = getattr(importlib.import_module("cddr_mj.control.controllers"), cls)
    with pytest.raises(ConfigError, match=rf"^{field} must be >= 0, got -0\.1$"):
        params(**{field: -0.1})
    with pytest.raises(ConfigError, match=rf"^{field} must be a finite number, got nan$"):
        params(**{field: float("nan")})
    assert getattr(params(**{field: 0.0}), field) == 0.0  # zero is a gain


def test_the_sensed_position_is_the_delayed_one_plus_seeded_noise():
    """delay = 2 samples, noise 1 mm: the controller sees P(k - 2) (P(0) before that) plus
    normal noise from numpy's generator seeded by (seed, crc32 of 'controller/plant')."""
    import zlib

    cfg = cddr_mj.config("step", duration=1.0, target=(0.1, -0.05), controllers=("pi",), enabled=False, figures=False,
                         sensor_noise=1e-3, delay=2, seed=7)
    tr = simulate(cfg, "pi", "kinematic")
    noise = np.random.default_rng([7, zlib.crc32(b"pi/kinematic")]).normal(0.0, 1e-3, (10, 2))
    seen = np.array([tr.position[max(0, k - 2)] for k in range(10)]) + noise
    np.testing.assert_array_equal(tr.measured, seen)
    np.testing.assert_allclose(tr.command[:, 0], 10.0 * (0.1 - seen[:, 0]) + 0.08 * 0.1 * np.r_[0, np.cumsum(0.1 - seen[:-1, 0])],
                               rtol=0, atol=1e-12)  # PI on the sensed error, forward integral
    np.testing.assert_array_equal(tr.error, tr.reference - tr.position)  # the record keeps the true error
    assert tr.plant == "kinematic" and tr.controller == "pi" and tr.dt == 0.001 and tr.ts == 0.1


def test_the_loop_passes_the_plant_its_params_and_the_frame_to_cable_rate_controllers(user_parts):
    """The kinematic plant's tolerances reach it (loose ones change the record); a controller
    returning cable rates in another frame equals its velocity twin there."""
    base = cddr_mj.config("step", duration=1.0, target=(0.1, -0.05), controllers=("pi",), enabled=False, figures=False)
    loose = cddr_mj.config("step", duration=1.0, target=(0.1, -0.05), controllers=("pi",), enabled=False, figures=False,
                           params={"kinematic": {"rtol": 1e-3, "atol": 1e-3}})
    assert np.abs(simulate(loose, "pi", "kinematic").position_dense - simulate(base, "pi", "kinematic").position_dense).max() > 1e-9
    frame = ((-0.45, -0.3), (0.45, -0.3), (0.45, 0.3), (-0.45, 0.3))
    specs = (f"{user_parts}:VelocityP", f"{user_parts}:CableRateP")
    cfg = cddr_mj.config("step", duration=1.0, target=(0.1, -0.05), anchors=frame, controllers=specs, enabled=False,
                         figures=False)
    a, b = (simulate(cfg, s, "kinematic") for s in specs)
    np.testing.assert_allclose(b.command, a.command, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.position_dense, a.position_dense, rtol=0, atol=1e-12)


def test_the_record_carries_the_infeasible_count_and_the_pushes_of_a_physics_run():
    """3 kg held vertically within [1, 25] N at (-0.35, -0.4) of a 1 x 1 m frame: the closed
    form cannot hold it (cable 4 would need 25.7 N), at each of the 5 samples; pushes are in
    the physics record, not in the kinematic one (which cannot be pushed)."""
    sq = ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5))
    cfg = cddr_mj.config("step", duration=0.5, anchors=sq, plane="vertical", mass=3.0, pretension=1.0, t_max=25.0,
                         force_limit=25.0, start=(-0.35, -0.4), target=(-0.35, -0.4), controllers=("pi",), enabled=False,
                         figures=False)
    assert simulate(cfg, "pi", "physics").infeasible_samples == 5
    push = (0.1, 0.05, 1.0, 0.0)
    cfg = cddr_mj.config("step", duration=0.5, controllers=("pi",), enabled=False, figures=False, disturbances=(push,))
    assert simulate(cfg, "pi", "physics").disturbances == (push,)
    assert simulate(cfg, "pi", "kinematic").disturbances == ()


def _independent_rk4_pi(duration: float, h: float) -> float:
    """The default taut physics plant under PI (20 s step to (0.2, -0.2)), written from the
    model's equations alone: a 0.1 kg point mass pulled by four cables, each a velocity servo
    kv·(c − L̇) clamped to [−50, 0] N, c = L̇_cmd − t_des/kv with Pott's closed-form setpoint
    in [0.5, 50] N; PI sampled every 0.1 s with forward-Euler ∫e; classical RK4 at step h.
    Returns ISE x by the trapezoid rule on the 1 ms grid."""
    A = np.array([(-0.35, -0.35), (0.35, -0.35), (0.35, 0.35), (-0.35, 0.35)])
    m, kv, fmax, lo, hi, kp, ki, ts = 0.1, 100.0, 50.0, 0.5, 50.0, 10.0, 0.08, 0.1
    target = np.array([0.2, -0.2])

    def acc(p, v, c):
        d = p - A
        u = d / np.sqrt((d ** 2).sum(1))[:, None]  # rows of J
        force = np.clip(kv * (c - u @ v), -fmax, 0.0)  # actuator force; tension = -force
        return (u.T @ force) / m  # J^T f: a negative force shortens the cable, pulling toward the anchor

    p, v, integ = np.zeros(2), np.zeros(2), np.zeros(2)
    per_sample, per_grid = int(round(ts / h)), int(round(1e-3 / h))
    xs = [p[0]]
    for _k in range(int(round(duration / ts))):
        e = target - p
        vc = kp * e + ki * integ
        integ = integ + ts * e
        d = p - A
        u = d / np.sqrt((d ** 2).sum(1))[:, None]
        W = -u.T  # columns: unit vectors effector -> anchor
        tm = np.full(4, (lo + hi) / 2)
        t_des = np.clip(tm + np.linalg.pinv(W) @ (0.0 - W @ tm), lo, hi)
        c = u @ vc - t_des / kv
        for j in range(per_sample):
            k1p, k1v = v, acc(p, v, c)
            k2p, k2v = v + h / 2 * k1v, acc(p + h / 2 * k1p, v + h / 2 * k1v, c)
            k3p, k3v = v + h / 2 * k2v, acc(p + h / 2 * k2p, v + h / 2 * k2v, c)
            k4p, k4v = v + h * k3v, acc(p + h * k3p, v + h * k3v, c)
            p = p + h / 6 * (k1p + 2 * k2p + 2 * k3p + k4p)
            v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
            if (j + 1) % per_grid == 0:
                xs.append(p[0])
    ex = target[0] - np.array(xs)
    ex[0] = target[0]
    return float(np.trapezoid(ex ** 2, dx=1e-3))


@pytest.mark.slow
def test_default_physics_step_is_converged_against_an_independent_rk4_loop():
    """The honest-numbers issue: the default physics (RK4 at 0.5 ms) gives PI's ISE within
    0.5 % of a fine-step RK4 loop written here (0.1 ms). The loop itself agrees with the
    issue's independent check (RK4 at 0.05 ms: 0.00148346) and the default of round 2
    (implicitfast at 1 ms, 0.0015787) was 6.4 % above it."""
    want = _independent_rk4_pi(20.0, 1e-4)
    assert want == pytest.approx(0.00148346, rel=1e-5)
    cfg = cddr_mj.config("step", duration=20.0, plants=("physics",), controllers=("pi",))
    assert cfg.physics.integrator == "RK4" and cfg.physics.physics_step == 0.0005
    got = simulate(cfg, "pi", "physics")
    ise_x = float(np.trapezoid((got.reference_dense - got.position_dense)[:, 0] ** 2, got.t_dense))
    assert abs(ise_x / want - 1) <= 0.005


def test_physics_substeps_resolve_the_servo_time_constant():
    """The rule of config.SERVO_RESOLUTION by hand: RK4 steps at most (2/n)·m/kv, implicit
    m/kv / 4, implicitfast m/kv / 16, on the 1 ms grid; what resolves it is refined, and a
    run too fine to finish is refused in one line naming the physics step."""
    from cddr_mj.core import resources
    from cddr_mj.core.errors import ConfigError

    def sub(**kw):
        return cddr_mj.config("step", **kw).physics.physics_substeps

    assert sub() == 2 and cddr_mj.config("step").physics.physics_step == 0.0005  # τ = 1 ms, h <= 0.5 ms
    assert sub(kv=50) == 1 and sub(kv=200) == 4 and sub(kv=1000) == 20 and sub(mass=0.02) == 10
    assert sub(kv=150) == 3  # h <= 0.333 ms
    assert sub(integrator="implicit") == 4 and sub(integrator="implicitfast") == 16
    assert sub(timestep=0.0005) == 1 and sub(timestep=0.002, ts=0.1) == 4
    assert sub(winch="intvelocity", cable_stiffness=1e5, kv=50) == 15  # 2π·sqrt(0.1 kg / 2e6 N/m)/20 = 0.0703 ms
    with pytest.raises(ConfigError, match=r"physics steps per run \(the physics step is --timestep / 2000"):
        resources.check(cddr_mj.config("step", kv=1e5, duration=110.0))


def test_the_physics_step_rule_by_hand():
    """config.resolving_substeps, case by case: RK4 takes h <= 2·(m/kv)/n, implicit (m/kv)/4
    and implicitfast (m/kv)/16 whatever n; intvelocity winches also 20 steps a period of
    sqrt(m/k), k the stiffer of the servo and EA/5 cm; a ratio that rounding puts a hair
    above a whole number is that number."""
    from cddr_mj.model.config import resolving_substeps as rule

    assert rule(0.001, 0.001, "RK4", 4) == 2 and rule(0.001, 0.001, "RK4", 3) == 2 and rule(0.001, 0.001, "RK4", 8) == 4
    assert rule(0.001, 0.001, "implicit", 8) == 4 and rule(0.001, 0.001, "implicitfast", 4) == 16
    assert rule(0.002, 0.001, "implicit", 4) == 8 and rule(0.001, 0.05, "RK4", 4) == 1
    assert rule(0.001, 0.002, "RK4", 4, "intvelocity", 0.1, 1e3, 1e5) == 15  # k = EA/0.05 = 2e6 N/m: h 70.2 µs
    assert rule(0.001, 0.002, "RK4", 4, "intvelocity", 0.1, 1e7, 1e5) == 32  # k = kp = 1e7 N/m: h 31.4 µs
    assert rule(0.001, 0.002, "RK4", 4, "velocity", 0.1, 1e7, 1e5) == 1  # a velocity servo has no stiffness
    assert 0.001 / (2 * (0.3 / 750) / 4) == 5.000000000000001 and rule(0.001, 0.3 / 750, "RK4", 4) == 5


def test_explicit_substeps_more_are_allowed_fewer_refused():
    from cddr_mj.core import resources
    from cddr_mj.core.errors import ConfigError

    assert cddr_mj.config("step", substeps=5).physics.physics_step == 0.0002
    resources.check(cddr_mj.config("step", substeps=5, duration=1.0))
    with pytest.raises(ConfigError, match=r"--substeps 1 steps the physics at 0.001 s, which does not resolve the servos' "
                                          r"time constant m/kv = 0.001 s with RK4: use --substeps 2 or more"):
        resources.check(cddr_mj.config("step", substeps=1, duration=1.0))
    with pytest.raises(ConfigError, match="--substeps must be a whole number"):
        cddr_mj.config("step", substeps=-1)


def _same_record(a, b):
    """Every field of two RunRecords equal, arrays bitwise."""
    import dataclasses

    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        else:
            assert x == y, f.name


@pytest.mark.parametrize("controller, plant", [("smc", "physics"), ("pi", "physics"), ("pi", "kinematic"),
                                               ("fuzzy_smc", "physics")])
def test_one_loop_many_runs_equal_each_run_alone(controller, plant):
    """simulate_many over runs that differ in gains (two groups of equal gains and a lone
    one), mass and so physics substeps, noise, delay and a push: each run's record equals
    simulate's for its own config, bitwise, every field."""
    import cddr_mj
    from cddr_mj.sim.simulation import simulate_many

    gains = {"smc": [dict(lam=0.5), dict(lam=0.5), dict(lam=0.8, k1=1.4), dict(lam=0.8, k1=1.4), dict(lam=0.3)],
             "pi": [dict(kp=3.0), dict(kp=3.0), dict(kp=4.0, ki=0.5), dict(kp=4.0, ki=0.5), dict(kp=2.0)],
             "fuzzy_smc": [dict(lam=0.5)] * 2 + [dict(lam=0.8)] * 3}[controller]
    extra = [dict(mass=0.1), dict(mass=0.05, sensor_noise=1e-3, seed=3), dict(mass=0.2, delay=1),
             dict(mass=0.1, push=(0.4, 0.1, 0.3, -0.2)), dict(mass=0.1, sensor_noise=5e-4, delay=2)]
    cfgs = []
    for g, x in zip(gains, extra):
        x = dict(x)
        push = x.pop("push", None)
        if push is not None:
            x["disturbances"] = (push,)
        cfgs.append(cddr_mj.config("square", duration=1.2, controllers=(controller,), plants=(plant,), **g, **x))
    if plant == "physics":
        assert len({c.physics.physics_substeps for c in cfgs}) > 1  # the loop groups the rollouts by layout
    for cfg, rec in zip(cfgs, simulate_many(cfgs, controller, plant)):
        _same_record(rec, simulate(cfg, controller, plant))


def test_a_run_that_stops_inside_many_is_named_and_the_others_go_on():
    """One unstable run (Kp·Ts = 30: runaway) among stable ones: its entry is the
    SimulationError a lone run raises, word for word; the others equal their lone runs."""
    import cddr_mj
    from cddr_mj.sim.simulation import simulate_many

    cfgs = [cddr_mj.config("step", duration=3.0, controllers=("pi",), plants=("physics",), kp=kp) for kp in (10.0, 300.0, 8.0)]
    out = simulate_many(cfgs, "pi", "physics")
    assert isinstance(out[1], SimulationError)
    with pytest.raises(SimulationError) as alone:
        simulate(cfgs[1], "pi", "physics")
    assert str(out[1]) == str(alone.value) and "pi on the physics plant stopped at t=" in str(out[1])
    for i in (0, 2):
        _same_record(out[i], simulate(cfgs[i], "pi", "physics"))


@pytest.mark.parametrize("bad", [0, 1, 2])
def test_hold_many_finds_whose_mujoco_warning_it_was(bad):
    """hold_many steps a group in one batch: a MuJoCo warning is the run's whose simulation
    warned, wherever it sits in the group (here a NaN velocity planted in one run's state:
    MuJoCo warns mjWARN_BADQVEL). That run stops with the line it stops with alone; the
    others' poses equal those of hold. (mujoco.rollout, stepping a group on one MjData,
    counted only the group's last run's warnings: the first two cases went unnoticed, the
    run reset to the model's origin.)"""
    import mujoco

    import cddr_mj
    from cddr_mj.sim.plants import PhysicsPlant, PlantError, make_plant

    cfgs = [cddr_mj.config("step", duration=1.0, controllers=("pi",), plants=("physics",), mass=m) for m in (0.1, 0.12, 0.1)]
    assert len({c.physics.physics_substeps for c in cfgs}) == 1  # one group

    def fresh():
        out = []
        for c in cfgs:
            pl = make_plant("physics", c.robot, c.timing.ts, c.n_samples, c.plant_params["physics"])
            pl.reset(np.asarray(c.scenario.start, dtype=float))
            out.append(pl)
        out[bad]._state0[0, out[bad]._qvel] = np.nan
        return out

    ldots = [np.array([0.01, -0.02, 0.01, 0.0])] * 3
    alone = []
    for pl, ld in zip(fresh(), ldots):
        try:
            alone.append(pl.hold(ld))
        except PlantError as exc:
            alone.append(exc)
    got = PhysicsPlant.hold_many(fresh(), ldots)
    assert isinstance(got[bad], PlantError) and isinstance(alone[bad], PlantError)
    assert str(got[bad]) == str(alone[bad]) == "MuJoCo warning by t=0.100 s: mjWARN_BADQVEL (1x)"
    for i in {0, 1, 2} - {bad}:
        np.testing.assert_array_equal(got[i], alone[i])


@pytest.mark.parametrize("robot, method", [("cddr4", "improved"), ("kntu", "closed_form"), ("suspended4", "closed_form"),
                                           ("ipanema1", "closed_form")])  # ipanema1: a free joint's poses in one array
def test_one_loop_many_runs_equal_alone_through_the_array_tension_path(robot, method):
    """The runs whose setpoint goes through `distribute` (not the scalar closed form): one
    call for the batch, each run's record equal to its lone run's, bitwise."""
    import cddr_mj
    from cddr_mj.sim.simulation import simulate_many

    cfgs = [cddr_mj.config("step", robot=robot, duration=1.0, controllers=("smc",), plants=("physics",),
                           tension_method=method, lam=lam) for lam in (0.5, 0.5, 0.8)]
    for cfg, rec in zip(cfgs, simulate_many(cfgs, "smc", "physics")):
        _same_record(rec, simulate(cfg, "smc", "physics"))


def test_simulate_many_checks_its_runs_share_the_grid_and_reports_progress():
    """Runs of one loop share Ts and the number of samples (any run after the first that
    differs is refused); given references are the ones followed; progress hears the count
    of live runs each sample; what a run senses is recorded only where it senses (noise or
    delay), and then it is the noisy or delayed position."""
    from cddr_mj.control.references import run_reference
    from cddr_mj.sim.simulation import simulate_many

    base = dict(duration=1.0, controllers=("pi",), plants=("kinematic",))
    a, b = cddr_mj.config("step", **base), cddr_mj.config("step", **{**base, "duration": 2.0})
    c = cddr_mj.config("step", ts=0.05, **base)
    for cfgs in ([a, b], [a, a, b], [a, c]):
        with pytest.raises(ValueError, match="share the sample period and the number of samples"):
            simulate_many(cfgs, "pi", "kinematic")
    heard = []
    other = cddr_mj.config("step", target=(0.1, 0.1), **base)
    rec, = simulate_many([a], "pi", "kinematic", progress=heard.append, references=[run_reference(other)])
    assert heard == [1] * a.n_samples
    np.testing.assert_array_equal(rec.reference_dense, simulate(other, "pi", "kinematic").reference_dense)
    plain, noisy, late = (simulate(cddr_mj.config("step", **base, **x), "pi", "kinematic")
                          for x in ({}, {"sensor_noise": 1e-3}, {"delay": 1}))
    assert plain.measured is None and noisy.measured is not None and late.measured is not None
    assert np.abs(noisy.measured - noisy.position).max() > 1e-4
    np.testing.assert_array_equal(late.measured[1:], late.position[:-1])  # one sample late, no noise


@pytest.mark.parametrize("plant", ["kinematic", "physics"])
def test_a_batch_runs_as_one_loop_with_one_controller_per_group_of_equal_gains(plant, monkeypatch):
    """Numbers alone cannot show that a batch ran as a batch (a fault in the group path falls
    back to each run alone, with equal numbers): five runs of two gain groups and a lone one
    go through one loop, never the per-run fallback; three controllers, each stepped once a
    sample with the observations of its runs stacked (k, t, Ts, positions, references, errors,
    anchors, coords, cable count); the physics plant's runs held in one call a sample."""
    from cddr_mj.sim import simulation

    cfgs = [cddr_mj.config("step", duration=0.5, controllers=("pi",), plants=(plant,), kp=kp, sensor_noise=1e-4 * i)
            for i, kp in enumerate((3.0, 3.0, 4.0, 4.0, 2.0))]
    loops, steps = [], []
    real_loop, real_make = simulation._loop, simulation.make_controller
    monkeypatch.setattr(simulation, "_loop", lambda cfgs, *a: loops.append(len(cfgs)) or real_loop(cfgs, *a))

    def make(name, params):
        obj = real_make(name, params)
        step = obj.step

        def spy(obs):
            steps.append((id(obj), obs))
            return step(obs)
        obj.step = spy
        return obj

    monkeypatch.setattr(simulation, "make_controller", make)
    held = []
    if plant == "physics":
        cls = type(simulation._Run(cfgs[0], "pi", plant, simulation.run_reference(cfgs[0])).plant)
        real_hold = cls.hold_many
        monkeypatch.setattr(cls, "hold_many", staticmethod(lambda ps, ls: held.append(len(ps)) or real_hold(ps, ls)))
    out = simulation.simulate_many(cfgs, "pi", plant)
    assert loops == [5] and all(not isinstance(r, Exception) for r in out)
    n = cfgs[0].n_samples
    assert len(steps) == 3 * n and len({i for i, _ in steps}) == 3
    first = [obs for _, obs in steps[:3]]
    assert sorted(o.position.shape for o in first) == [(2,), (2, 2), (2, 2)]  # the lone run: its own observation
    for o in first:
        assert o.k == 0 and o.t == 0.0 and o.ts == cfgs[0].timing.ts and o.n_cables == 4 and o.coords == ("x", "y")
        assert o.reference.shape == o.error.shape == o.reference_rate.shape == o.position.shape
        np.testing.assert_array_equal(o.anchors, np.asarray(cfgs[0].robot.anchors, dtype=float))
    assert held == ([5] * n if plant == "physics" else [])


@pytest.mark.parametrize("robot, controller, kw", [
    ("kntu", "ctc", dict(profile="quintic", winch="torque")),  # tension input, 1 ms samples, 5 steps a sample
    ("cddr4", "pi", dict()),  # velocity servos with the tension feed-forward, 0.1 s samples
])
def test_the_physics_plant_steps_as_one_mj_step_loop(robot, controller, kw):
    """Held sample by sample, the physics is one unbroken mj_step loop under the same controls,
    bitwise: the plant carries the solver's warm start from one hold to the next (mujoco.rollout
    started each hold cold, and kntu's drive friction then took a different solver path)."""
    import mujoco

    from cddr_mj.sim.plants import make_plant

    cfg = cddr_mj.config("step", robot=robot, duration=0.4, controllers=(controller,), plants=("physics",), **kw)
    rec = simulate(cfg, controller, "physics")
    ts = cfg.controller_params[controller].sample_period if controller == "ctc" else cfg.timing.ts
    pl = make_plant("physics", cfg.robot, ts, len(rec.t), cfg.plant_params["physics"])
    if controller == "ctc":
        pl.set_input("tensions")
    pl.reset(np.asarray(cfg.scenario.start, dtype=float))
    m, d = pl.model, mujoco.MjData(pl.model)
    mujoco.mj_setState(m, d, pl._state0[0], pl._spec)
    kv = pl.robot.kv
    got = [d.qpos[:3].copy()]
    for k in range(len(rec.t)):
        # the controls the plant holds: the pulls, or kv (L̇_cmd − L̇) − t_des as ctrl = L̇_cmd − t_des / kv
        # (kntu's torque winches have drums: their motors reel in with +)
        sign = -1.0 if cfg.physics.winch == "torque" and cfg.physics.winch_armature > 0 else 1.0
        d.ctrl[:] = (sign * -rec.tension_setpoint[k] if controller == "ctc"
                     else sign * (rec.rates_cmd[k] - rec.tension_setpoint[k] / kv))
        for _ in range(pl.steps):
            mujoco.mj_step(m, d, nstep=pl.sub)
            got.append(d.qpos[:3].copy())
    got = np.array(got)[:, : rec.position_dense.shape[1]]
    assert pl.steps * pl.sub > 1 and len(got) == len(rec.position_dense)
    np.testing.assert_array_equal(got, rec.position_dense)


def test_a_group_s_twists_in_one_read_and_its_arrays_rows_of_one():
    """After hold_many, a group's plants are rows of one batch: `velocities` gives each
    plant's `velocity()` in one read, in any order, and None for plants that are not rows of
    one batch (a fresh plant among them); a plant reset leaves the group."""
    from cddr_mj.sim.plants import PhysicsPlant, make_plant

    cfgs = [cddr_mj.config("step", duration=1.0, controllers=("pi",), plants=("physics",), mass=m) for m in (0.1, 0.12, 0.1)]

    def fresh(c):
        pl = make_plant("physics", c.robot, c.timing.ts, c.n_samples, c.plant_params["physics"])
        pl.reset(np.asarray(c.scenario.start, dtype=float))
        return pl

    plants = [fresh(c) for c in cfgs]
    assert PhysicsPlant.velocities(plants) is None  # not stepped yet: no batch
    for _ in range(2):
        PhysicsPlant.hold_many(plants, [np.array([0.01, -0.02, 0.01, 0.0])] * 3)
    v = PhysicsPlant.velocities(plants)
    np.testing.assert_array_equal(v, np.array([pl.velocity() for pl in plants]))
    assert np.abs(v).max() > 0
    np.testing.assert_array_equal(PhysicsPlant.velocities(plants[1:]), v[1:])
    np.testing.assert_array_equal(PhysicsPlant.velocities(plants[::-1]), v[::-1])
    assert PhysicsPlant.velocities(plants[:2] + [fresh(cfgs[2])]) is None
    sims = plants[0]._sims[0]
    assert all(pl._sims[0] is sims for pl in plants) and sims.out.shape[0] == 3
    plants[2].reset(np.asarray(cfgs[2].scenario.start, dtype=float))
    assert plants[2]._sims is None and PhysicsPlant.velocities(plants) is None


@pytest.mark.parametrize("tensions", [True, False])
def test_hold_many_on_part_of_a_group_equals_each_held_alone(tensions):
    """A group held together, then without its first run (a run that stopped): the rest are
    rows 1 and 2 of the batch (the pulls' clip and the rollout by index), and every plant's
    record equals that of the same holds one by one, bitwise (torque winches commanded in
    tension on kntu, whose masses take 4 and 5 physics steps a sample: two rollouts a call)."""
    from cddr_mj.sim.plants import PhysicsPlant, make_plant

    kw = dict(robot="kntu", winch="torque") if tensions else dict(robot="cddr4")
    cfgs = [cddr_mj.config("step", duration=1.0, controllers=("pi",), plants=("physics",), mass=m, **kw)
            for m in ((4.0, 6.0, 5.0) if tensions else (0.1, 0.12, 0.1))]

    def fresh():
        out = []
        for c in cfgs:
            pl = make_plant("physics", c.robot, 0.001, 20, c.plant_params["physics"])
            if tensions:
                pl.set_input("tensions")
            pl.reset(np.asarray(c.scenario.start, dtype=float))
            out.append(pl)
        return out

    u = [np.array([12.0, 9.0, 11.0, 70.0]), np.array([10.0, -1.0, 10.0, 10.0]), np.array([8.0, 12.0, 9.0, 10.0])]
    if not tensions:
        u = [x * 1e-3 for x in u]
    together, alone = fresh(), fresh()
    if tensions:
        assert len({pl.nstep for pl in together}) == 2
    for k in range(2):
        PhysicsPlant.hold_many(together, [u[(k + i) % 3] for i in range(3)])
        for i, pl in enumerate(alone):
            pl.hold(u[(k + i) % 3])
    got = PhysicsPlant.hold_many(together[1:], [u[0], u[1]])
    want = [pl.hold(x) for pl, x in zip(alone[1:], [u[0], u[1]])]
    for g, w in zip(got, want):
        np.testing.assert_array_equal(g, w)
    for a, b in zip(together, alone):
        da, db = a.dense(), b.dense()
        for key in ("position", "tension", "tension_setpoint"):
            np.testing.assert_array_equal(da[key], db[key])


def test_a_controller_sees_the_plant_observations_it_names(monkeypatch):
    """Controller.observes: the built-in laws name none (the physics plant then works out no
    lengths or tensions for them), the model-based ones the twist alone; a subclass that sets
    observes = None sees all that the plant has again."""
    from cddr_mj.control.controllers import PI
    from cddr_mj.control.model_based import CTC

    seen = []
    for cls in (PI, CTC):
        step = cls.step
        monkeypatch.setattr(cls, "step", lambda self, obs, step=step: seen.append(obs) or step(self, obs))
    run = dict(plants=("physics",), video=False, figures=False)
    simulate(cddr_mj.config("step", duration=0.3, controllers=("pi",), **run), "pi", "physics")
    assert seen and all(o.lengths is None and o.tensions is None and o.velocity is None for o in seen)
    seen.clear()
    cfg = cddr_mj.config("step", robot="kntu", winch="torque", duration=0.1, controllers=("ctc",), **run)
    simulate(cfg, "ctc", "physics")
    assert seen and all(o.lengths is None and o.tensions is None and o.velocity is not None for o in seen)
    seen.clear()
    monkeypatch.setattr(PI, "observes", None)
    simulate(cddr_mj.config("step", duration=0.3, controllers=("pi",), **run), "pi", "physics")
    assert seen and all(o.lengths is not None and o.tensions is not None for o in seen)


def test_the_loops_observation_is_the_one_the_constructor_makes(monkeypatch):
    """The loop builds each sample's Observation with Observation.of (no per-field
    __setattr__): every field set, each the value the constructor would hold, still frozen."""
    import dataclasses

    from cddr_mj.control.controllers import Observation
    from cddr_mj.control.model_based import CTC

    seen = []
    step = CTC.step
    monkeypatch.setattr(CTC, "step", lambda self, obs: seen.append(obs) or step(self, obs))
    cfg = cddr_mj.config("step", robot="kntu", winch="torque", duration=0.1, controllers=("ctc",),
                         plants=("physics",), video=False, figures=False)
    simulate(cfg, "ctc", "physics")
    names = [f.name for f in dataclasses.fields(Observation)]
    assert len(seen) == 100 and [o.k for o in seen] == list(range(100))
    for o in seen:
        assert set(o.__dict__) == set(names)
        made = Observation(**{n: getattr(o, n) for n in names})
        assert all(getattr(made, n) is getattr(o, n) for n in names)
        assert o.t == float(np.arange(100)[o.k] * 0.001) and o.ts == 0.001 and o.velocity is not None and o.lengths is None
        with pytest.raises(dataclasses.FrozenInstanceError):
            o.k = 99
