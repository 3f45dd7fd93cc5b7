"""Each layer against an oracle written here, not imported from the code under test:
scipy's solve_ivp with numpy's pinv for the kinematic plant, a plain mj_step loop for the
physics plant, hand-computed numbers for the metrics, the comparison and the report's Δ
columns, and the golden values of round 1's code for the default runs."""

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import cddr_mj
from cddr_mj.analysis import metrics as analysis
from cddr_mj.outputs import tables
from cddr_mj.model.config import Physics, RobotConfig
from cddr_mj.model.mjcf import SCENE_XML
from cddr_mj.sim.plants import KinematicPlant, KinematicParams, PhysicsPlant
from cddr_mj.model.record import RunRecord

ANCHORS = np.array([(-0.35, -0.35), (0.35, -0.35), (0.35, 0.35), (-0.35, 0.35)])
GOLDEN = json.loads((Path(__file__).parent / "data" / "golden.json").read_text())["runs"]


def _j(p):
    d = p - ANCHORS
    return d / np.linalg.norm(d, axis=1)[:, None]


@pytest.mark.parametrize("p0, ldot", [((0.0, 0.0), (0.1, -0.05, -0.1, 0.05)),
                                      ((0.12, -0.2), (-0.3, 0.2, 0.25, -0.1)),
                                      ((-0.2, 0.1), (0.0, 0.0, 0.02, -0.03))])
def test_kinematic_hold_matches_solve_ivp_with_pinv(p0, ldot):
    plant = KinematicPlant(RobotConfig(), 0.1, 2, KinematicParams())
    plant.reset(np.array(p0))
    plant.hold(np.array(ldot))
    p1 = plant.hold(np.array(ldot) * -0.5)
    t = np.arange(0, 201) * 0.001
    sol1 = solve_ivp(lambda _t, p: np.linalg.pinv(_j(p)) @ np.array(ldot), (0, 0.1), p0, method="DOP853",
                     rtol=1e-12, atol=1e-14, t_eval=t[:101])
    sol2 = solve_ivp(lambda _t, p: np.linalg.pinv(_j(p)) @ (np.array(ldot) * -0.5), (0.1, 0.2), sol1.y[:, -1],
                     method="DOP853", rtol=1e-12, atol=1e-14, t_eval=t[100:])
    want = np.vstack([sol1.y.T, sol2.y.T[1:]])
    got = plant.dense()["position"]
    assert got.shape == (201, 2)
    np.testing.assert_allclose(got, want, atol=1e-9)
    np.testing.assert_allclose(p1, want[-1], atol=1e-9)
    np.testing.assert_allclose(plant.dense()["lengths"], np.linalg.norm(want[:, None, :] - ANCHORS, axis=2), atol=1e-9)


def test_physics_hold_matches_a_plain_mj_step_loop():
    """Post-step positions and tensions (−actuator force) of the plant equal a loop of
    mj_step on the MJCF file as written (RK4 at 0.5 ms: two physics steps a 1 ms grid step)."""
    rates = [np.array(r) for r in ((0.1, -0.2, -0.1, 0.05), (-0.3, 0.1, 0.2, -0.2), (0.0, -0.05, 0.0, -0.05))]
    plant = PhysicsPlant(Physics.make(pretension=0.0), 0.1, len(rates))
    plant.reset(np.array([0.05, -0.1]))
    for r in rates:
        plant.hold(r)
    got = plant.dense()
    m = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    assert m.opt.timestep == 0.0005 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert plant.sub == 2 and plant.model.opt.timestep == 0.0005
    d = mujoco.MjData(m)
    d.qpos[:] = (0.05, -0.1)
    mujoco.mj_forward(m, d)
    pos, ten = [d.qpos.copy()], [np.zeros(4)]
    for r in rates:
        d.ctrl[:] = r
        for i in range(200):
            mujoco.mj_step(m, d)
            if i % 2:  # the force that acted over the step ending at the grid point: RK4's first stage
                pos.append(d.qpos.copy())
                ten.append(-d.sensordata[m.sensor("force_1").adr[0]:][:4].copy())
    np.testing.assert_array_equal(got["position"], np.array(pos))
    np.testing.assert_allclose(got["tension"], np.array(ten), atol=1e-12)
    assert np.all(got["tension"] >= 0) and np.max(got["tension"]) > 1.0


def _record(plant="physics", controller="pi", **kw):
    base = dict(
        plant=plant, controller=controller, ts=0.5, dt=0.5,
        t=np.array([0.0, 0.5]),
        position=np.array([[1.0, 0.0], [0.5, 0.0]]),
        reference=np.zeros((2, 2)), reference_rate=np.zeros((2, 2)),
        error=np.array([[-1.0, 0.0], [-0.5, 0.0]]),
        integral=np.zeros((2, 2)), command=np.zeros((2, 2)),
        rates_cmd=np.array([[1.0, 2.0, 3.0, 4.0], [0.0, 2.0, 3.0, 6.0]]),
        t_dense=np.array([0.0, 0.5, 1.0]),
        position_dense=np.array([[1.0, 0.0], [0.5, 0.0], [0.0, 0.0]]),
        reference_dense=np.zeros((3, 2)),
        lengths_dense=np.ones((3, 4)), rates_dense=np.zeros((3, 4)),
        tension_dense=np.array([[1.0, 1.0, 1.0, 1.0], [1.0, 0.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0]]),
    )
    base.update(kw)
    return RunRecord(**base)


def test_metrics_by_hand():
    m = analysis.metrics(_record())
    assert m["ise"] == {"x": 0.375, "y": 0.0}  # 0.5·(1 + 0.25)/2 + 0.5·(0.25 + 0)/2
    assert m["iae"] == {"x": 0.5, "y": 0.0}  # 0.5·(1 + 0.5)/2 + 0.5·(0.5 + 0)/2
    assert m["itae"] == {"x": 0.125, "y": 0.0}  # t|e| = 0, 0.25, 0
    assert m["ise_sampled"] == {"x": 0.625, "y": 0.0}  # 0.5·(1 + 0.25)
    assert m["max_abs_error"] == {"x": 1.0, "y": 0.0} and m["final_error"] == {"x": 0.0, "y": 0.0}
    assert m["rate_cmd_rms"] == pytest.approx(np.sqrt(79 / 8), rel=1e-15)
    assert m["rate_cmd_total_variation"] == 3.0 and m["rate_cmd_max"] == 6.0
    assert m["tension_min"] == 0.0 and m["tension_max"] == 1.0
    assert m["slack_fraction"] == pytest.approx(2 / 3) and m["all_slack_fraction"] == pytest.approx(1 / 3)
    # slack is "below 1 mN", not "above": a record with one slack cable in one of three rows
    m = analysis.metrics(_record(tension_dense=np.array([[1.0, 1.0, 1.0, 1.0], [1.0, 1.0, 1.0, 5e-4], [2.0, 2.0, 2.0, 2.0]])))
    assert m["slack_fraction"] == pytest.approx(1 / 3) and m["all_slack_fraction"] == 0.0
    # a constant reference is a step from (1, 0) to (0, 0): no overshoot, settled at t = 1 s
    assert m["overshoot_pct"] == {"x": 0.0, "y": None}
    assert m["settling_time_s"] == {"x": 1.0, "y": None}
    assert "below_t_min_fraction" not in m and "fuzzy_saturated_samples" not in m  # slack plant, PI


def test_metrics_add_the_band_and_the_controllers_own_indices():
    """The band indices come with a taut record (t_min > 0) only; a controller class's
    record_metrics adds its own (Fuzzy-SMC's saturation); a name outside the registry adds
    none; the step response starts where the effector starts."""
    taut = analysis.metrics(_record(t_min=0.5, t_max=50.0))
    assert taut["below_t_min_fraction"] == pytest.approx(2 / 3) and taut["t_min"] == 0.5
    assert "below_t_min_fraction" not in analysis.metrics(_record(t_min=0.5, t_max=50.0, tension_dense=None))
    fz = analysis.metrics(_record(controller="fuzzy_smc"))
    assert fz["fuzzy_saturated_samples"] == 0 and fz["fuzzy_saturated_fraction"] == 0.0
    assert "fuzzy_saturated_samples" not in analysis.metrics(_record(controller="not_registered"))
    # the effector starts at (1, 0) and the reference is (0, 0): no step along y, even though
    # the second grid point has moved along y
    m = analysis.metrics(_record(position_dense=np.array([[1.0, 0.0], [0.5, 0.3], [0.0, 0.0]])))
    assert m["overshoot_pct"]["y"] is None and m["settling_time_s"]["y"] is None


def test_step_response_by_hand():
    t = np.arange(6) * 1.0
    p = np.array([[0.0], [0.12], [0.21], [0.203], [0.1995], [0.2]]) * np.array([[1.0, 0.0]])
    r = analysis.step_response(t, p, (0.0, 0.0), (0.2, 0.0))
    assert r["overshoot_pct"]["x"] == pytest.approx(5.0)  # 0.21 against a 0.2 step
    assert r["settling_time_s"]["x"] == 3.0  # |p - 0.2| <= 0.004 from t = 3 s on
    assert r["overshoot_pct"]["y"] is None
    # one sample outside the band (the first): settled from the second; none outside: at 0
    one = analysis.step_response(t, np.array([[0.0, 0.0], [0.2, 0.0], [0.2, 0.0], [0.2, 0.0], [0.2, 0.0], [0.2, 0.0]]),
                                 (0.0, 0.0), (0.2, 0.0))
    assert one["settling_time_s"]["x"] == 1.0 and one["overshoot_pct"]["x"] == 0.0
    none = analysis.step_response(t, np.full((6, 2), 0.2), (0.19, 0.0), (0.2, 0.2))
    assert none["settling_time_s"] == {"x": 0.0, "y": 0.0}


def test_plant_comparison_by_hand():
    a = _record(plant="kinematic", tension_dense=None)
    b = _record(position_dense=np.array([[1.0, 0.0], [0.5, 0.3], [0.4, 0.0]]))
    c = analysis.compare_plants(a, b)
    assert c["max_deviation"] == pytest.approx(0.4)
    assert c["rms_deviation"] == pytest.approx(np.sqrt((0 + 0.09 + 0.16) / 3))


def test_report_delta_columns_by_hand():
    runs = {c: {"ise": {"x": v, "y": v}} for c, v in (("pi", 0.0080), ("smc", 0.0039), ("fuzzy_smc", 0.0017))}
    table = tables.ise_table(runs)
    header, _, row_x, _ = table.splitlines()
    cols = [c.strip() for c in header.strip("|").split("|")]
    vals = [c.strip() for c in row_x.strip("|").split("|")]
    assert cols == ["", "PI", "SMC", "Fuzzy-SMC", "Δ1 %", "Δ2 %"]
    assert vals == ["X", "0.008000", "0.003900", "0.001700", "78.57", "129.90"]  # Tables 4's printed Δ values
    runs["fuzzy_smc"]["ise"] = {"x": 0.0039, "y": 0.0039}
    assert tables.ise_table(runs).splitlines()[2].endswith("| 0.00 | 68.91 |")


def _close(got, want, path="", abs_=1e-15):
    if isinstance(want, dict):
        assert set(got) >= set(want), path
        for k in want:
            _close(got[k], want[k], f"{path}/{k}", abs_)
    else:
        assert got == pytest.approx(want, rel=1e-9, abs=abs_), path


# The kinematic-vs-physics deviations are differences of positions, so they carry the
# kinematic plant's own error absolutely: its integrator (sim/ode.py, round 1's tolerances,
# other steps than scipy's RK45) moves them by up to 1.2e-10 m, inside the plant's stated
# accuracy of 1e-9 m (test_kinematic_plant_is_converged); the other numbers stay within 1e-9
DEVIATION_ABS = 1e-9  # m


@pytest.mark.parametrize("kind", ["step", "square"])
def test_short_default_runs_give_the_golden_numbers(kind):
    """5 s of the default step and square, every controller, both plants: the numbers of
    round 1's code (tests/data/golden.json). A dependency or default that moves them fails here."""
    r = cddr_mj.run(cddr_mj.config(kind, duration=5.0, pretension=0.0))  # round 1's plant, bit for bit
    want = GOLDEN[f"{kind}_5s"]
    for plant in ("kinematic", "physics"):
        _close(r.metrics[plant], want[plant], plant)
    _close(r.metrics_json()["kinematic_vs_physics"], want["kinematic_vs_physics"], "kinematic_vs_physics", DEVIATION_ABS)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["step", "square"])
def test_paper_length_runs_give_the_golden_numbers(kind):
    r = cddr_mj.run(cddr_mj.config(kind, pretension=0.0), workers=2)
    want = GOLDEN[f"{kind}_110s"]
    for plant in ("kinematic", "physics"):
        _close(r.metrics[plant], want[plant], plant)
    _close(r.metrics_json()["kinematic_vs_physics"], want["kinematic_vs_physics"], "kinematic_vs_physics", DEVIATION_ABS)


@pytest.mark.parametrize("kind", ["step", "square"])
def test_taut_default_physics_runs_give_the_golden_numbers(kind):
    want = json.loads((Path(__file__).parent / "data" / "golden.json").read_text())["taut_physics"][f"{kind}_5s"]
    r = cddr_mj.run(cddr_mj.config(kind, duration=5.0, plants=("physics",)))
    _close(r.metrics["physics"], want, "physics")


def test_disturbance_metrics_by_hand():
    """Six pushes, given out of order: the peak deviation over each push's window (its start
    to the next push's), the recovery time into the 2 mm band after its end; a push that never
    recovers, one inside the band from its end on, one back in it at the last sample, two after
    the run's end."""
    from cddr_mj.analysis.metrics import disturbance_metrics

    t = np.arange(21) * 0.5
    dev = np.array([0, 0, 0, 0, 0.01, 0.03, 0.02, 0.001, 0.001, 0.002, 0.003, 0, 0.005, 0.01, 0.01, 0.008, 0.006,
                    0.004, 0.003, 0.0025, 0.001])
    a, c, b = (2.0, 1.0, 3.0, 0.0), (5.0, 0.25, 0.0, 1.0), (6.0, 0.5, 0.0, -1.0)
    f, d, e = (8.0, 0.5, 2.0, 2.0), (12.0, 0.5, 1.0, 1.0), (15.0, 0.5, -1.0, 0.0)
    rec = _record(t_dense=t, position_dense=np.stack([-dev, np.zeros(21)], axis=1), reference_dense=np.zeros((21, 2)),
                  lengths_dense=np.ones((21, 4)), rates_dense=np.zeros((21, 4)), tension_dense=np.ones((21, 4)),
                  disturbances=(b, e, f, d, a, c))
    assert disturbance_metrics(rec) == [
        # window [2, 5): peak 0.03; from its end (3 s) on the last sample outside the band is
        # the one at 3 s (0.002 is inside)
        {"t0": 2.0, "duration": 1.0, "force": [3.0, 0.0], "peak_deviation": 0.03, "recovery_time_s": 0.5},
        # window [5, 6): its peak is at its first sample, outside the band; inside from its end on
        {"t0": 5.0, "duration": 0.25, "force": [0.0, 1.0], "peak_deviation": 0.003, "recovery_time_s": 0.0},
        # window [6, 8): never back inside the band
        {"t0": 6.0, "duration": 0.5, "force": [0.0, -1.0], "peak_deviation": 0.01, "recovery_time_s": None},
        # window [8, end]: outside the band until 9.5 s, inside at the last sample
        {"t0": 8.0, "duration": 0.5, "force": [2.0, 2.0], "peak_deviation": 0.006, "recovery_time_s": 1.5},
        {"t0": 12.0, "force": [1.0, 1.0], "peak_deviation": None, "recovery_time_s": None},  # after the end
        {"t0": 15.0, "force": [-1.0, 0.0], "peak_deviation": None, "recovery_time_s": None},
    ]


def _holds(plant, ldots):
    counts = []
    for ld in ldots:
        before = plant.rk_steps
        plant.hold(np.array(ld))
        counts.append(plant.rk_steps - before)
    return counts


LDOTS = [(0.1, -0.05, -0.1, 0.05), (-0.2, 0.1, 0.15, -0.05), (0.05, 0.05, -0.05, -0.05)]


def test_kinematic_hold_counts_its_rk45_steps_and_caps_them_per_hold(monkeypatch):
    """rk_steps counts the Dormand-Prince steps: the first hold about as many as solve_ivp's
    RK45 takes (the same starting rule and error control), a later one no more than it plus
    one (each hold starts from the step the last ended with, where solve_ivp starts afresh),
    to the same end point; MAX_RK_STEPS caps one hold, not the run: a hold that needs
    exactly the cap passes."""
    import importlib

    plants = importlib.import_module("cddr_mj.sim.plants")  # the module (cddr_mj.plants is the registry)
    from cddr_mj.sim.plants import PlantError

    robot = RobotConfig()
    plant = KinematicPlant(robot, 0.1, len(LDOTS), KinematicParams())
    p = np.array([0.05, -0.1])
    plant.reset(p)
    counts = _holds(plant, LDOTS)
    dense = plant.dense()["position"]
    for j, ld in enumerate(LDOTS):
        sol = solve_ivp(lambda t, q: np.linalg.pinv(_j(q)) @ np.array(ld), (0.0, 0.1), dense[100 * j], method="RK45",
                        rtol=1e-10, atol=1e-12)
        theirs = len(sol.t) - 1
        assert (abs(counts[j] - theirs) <= 1 if j == 0 else 1 <= counts[j] <= theirs + 1), (counts, theirs)
        np.testing.assert_allclose(dense[100 * (j + 1)], sol.y[:, -1], rtol=0, atol=1e-10)
    assert plant.rk_steps == sum(counts)
    monkeypatch.setattr(plants, "MAX_RK_STEPS", max(counts))
    again = KinematicPlant(robot, 0.1, len(LDOTS), KinematicParams())
    again.reset(p)
    assert _holds(again, LDOTS) == counts  # every hold within the cap, the run far beyond it
    monkeypatch.setattr(plants, "MAX_RK_STEPS", max(counts) - 1)
    again.reset(p)
    k = counts.index(max(counts))
    with pytest.raises(PlantError, match=rf"RK45 needed more than {max(counts) - 1} steps in one hold at t={0.1 * k:.3f} s"):
        _holds(again, LDOTS)


def test_kinematic_runaway_is_caught_inside_the_hold():
    """Leaving a 0.9 x 0.6 m frame along x only, in the second hold: the plant stops at the
    first RK45 step outside (after the exit time from solve_ivp's event, before the hold's end)."""
    from cddr_mj.sim.plants import PlantError

    anchors = ((-0.45, -0.3), (0.45, -0.3), (0.45, 0.3), (-0.45, 0.3))
    robot = RobotConfig(anchors=anchors)
    a = np.array(anchors)
    plant = KinematicPlant(robot, 0.1, 2, KinematicParams())
    p0 = np.array([0.3, 0.0])
    plant.reset(p0)
    plant.hold(np.zeros(4))
    ld = _j_of(p0, a) @ np.array([3.0, 0.0])  # 3 m/s along +x: out at x = 0.45 after about 0.05 s
    exit_ = solve_ivp(lambda t, q: np.linalg.pinv(_j_of(q, a)) @ ld, (0.0, 0.1), p0, method="RK45", rtol=1e-10,
                      atol=1e-12, events=lambda t, q: q[0] - 0.45)
    t_exit = 0.1 + exit_.t_events[0][0]
    with pytest.raises(PlantError, match=r"runaway at t=(\d\.\d{3}) s: effector at \(0\.4[5-9]\d*, ") as err:
        plant.hold(ld)
    t = float(err.value.args[0].split("t=")[1].split(" s")[0])
    assert t_exit - 5e-4 <= t < 0.2 - 1e-3, (t, t_exit)


def _j_of(p, a):
    d = p - a
    return d / np.linalg.norm(d, axis=1)[:, None]


@pytest.mark.parametrize("ts", [0.1, 0.001])  # 100 grid steps per sample, and one
def test_kinematic_plant_record_and_observation_in_another_frame(ts):
    """reset returns the start; observe gives the lengths to the configured anchors; on the
    dense grid the rate over (t_j-1, t_j] is J J* of the rates held in that sample, at P_j."""
    frame = np.array([(-0.45, -0.3), (0.45, -0.3), (0.45, 0.3), (-0.45, 0.3)])
    plant = KinematicPlant(RobotConfig(anchors=tuple(map(tuple, frame))), ts, len(LDOTS), KinematicParams())
    p0 = np.array([0.1, -0.05])
    np.testing.assert_array_equal(plant.reset(p0), p0)
    np.testing.assert_allclose(plant.observe()["lengths"], np.linalg.norm(p0 - frame, axis=1), rtol=0, atol=1e-15)
    for ld in LDOTS:
        end = plant.hold(np.array(ld) * 0.1 / ts)
    np.testing.assert_allclose(plant.observe()["lengths"], np.linalg.norm(end - frame, axis=1), rtol=0, atol=1e-15)
    d = plant.dense()
    p, s = d["position"], int(round(ts / 0.001))
    assert len(p) == len(LDOTS) * s + 1
    want = [_j_of(q, frame) @ np.linalg.pinv(_j_of(q, frame)) @ (np.array(LDOTS[max(j - 1, 0) // s]) * 0.1 / ts)
            for j, q in enumerate(p)]
    np.testing.assert_allclose(d["rates"], want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d["lengths"], np.linalg.norm(p[:, None] - frame, axis=2), rtol=0, atol=1e-15)
    assert plant.reset(p0 + 0.01) == pytest.approx(p0 + 0.01) and plant.rk_steps == 0  # a second run starts afresh


def test_band_metrics_by_hand():
    """Nine samples 0.25 s apart, band [1, 10] N: a cable below t_min but pulling, cables slack
    (under 1 mN; exactly 1 mN is not), at t_max within 1 mN, before and after the first second."""
    from cddr_mj.analysis.metrics import band_metrics

    ten = np.array([[2, 2, 2, 2],
                    [0.5, 2, 2, 2],  # below t_min, not slack
                    [2, 0.0, 2, 10.0],  # cable 2 slack, cable 4 at t_max
                    [0.001, 2, 2, 2],  # 1 mN: below the band, not slack
                    [2, 2, 0.0005, 2],  # cable 3 slack, at t = 1 s (not after it)
                    [2, 2, 2, 10.0 - 1e-3],  # exactly 1 mN under t_max: not at it
                    [1.0 - 1e-3, 2, 2, 9.9995],  # exactly 1 mN under t_min (not below); at t_max
                    [2, 0.0, 0.0, 2],  # cables 2 and 3 slack: the last slack sample, cable 2 first
                    [2, 2, 2, 2]], dtype=float)
    t = np.arange(9) * 0.25
    rec = _record(t_dense=t, tension_dense=ten, position_dense=np.zeros((9, 2)), reference_dense=np.zeros((9, 2)),
                  lengths_dense=np.ones((9, 4)), rates_dense=np.zeros((9, 4)), t_min=1.0, t_max=10.0,
                  infeasible_samples=3)
    assert band_metrics(rec) == {
        "t_min": 1.0, "t_max": 10.0,
        "below_t_min_fraction": 5 / 9,  # samples 1, 2, 3, 4, 7
        "below_t_min_after_1s_fraction": 1 / 4,  # of 5..8: sample 7
        "slack_after_1s_fraction": 1 / 4,
        "slack_per_cable_fraction": [0.0, 2 / 9, 2 / 9, 0.0],
        "first_slack": {"cable": 2, "t": 0.5},
        "last_slack": {"cable": 2, "t": 1.75},
        "time_at_t_max_s": 0.5,  # samples 2 and 6
        "infeasible_samples": 3,
    }
    short = _record(t_dense=t[:3], tension_dense=np.full((3, 4), 2.0), position_dense=np.zeros((3, 2)),
                    reference_dense=np.zeros((3, 2)), lengths_dense=np.ones((3, 4)), rates_dense=np.zeros((3, 4)),
                    t_min=1.0, t_max=10.0)
    m = band_metrics(short)  # nothing after the first second, nothing slack, nothing at t_max
    assert (m["below_t_min_after_1s_fraction"], m["slack_after_1s_fraction"], m["first_slack"], m["last_slack"],
            m["time_at_t_max_s"], m["below_t_min_fraction"]) == (0.0, 0.0, None, None, 0.0, 0.0)
    one = _record(t=np.array([0.0]), t_dense=np.array([0.0]), tension_dense=np.full((1, 4), 20.0),
                  position_dense=np.zeros((1, 2)), reference_dense=np.zeros((1, 2)), lengths_dense=np.ones((1, 4)),
                  rates_dense=np.zeros((1, 4)), t_min=1.0, t_max=10.0)
    assert band_metrics(one)["time_at_t_max_s"] == 0.0  # one sample: no duration
    two = _record(t=np.array([0.0]), t_dense=np.array([0.0, 0.25]), tension_dense=np.full((2, 4), 20.0),
                  position_dense=np.zeros((2, 2)), reference_dense=np.zeros((2, 2)), lengths_dense=np.ones((2, 4)),
                  rates_dense=np.zeros((2, 4)), t_min=1.0, t_max=10.0)
    assert band_metrics(two)["time_at_t_max_s"] == 0.5


def test_comparison_pairs_by_hand(tmp_path):
    """Each other plant against the ideal one; a plant class without `ideal` is not ideal;
    no ideal plant, no pairs."""
    from cddr_mj.core.registry import plants as reg

    f = tmp_path / "bare.py"
    f.write_text("class Bare:\n    name = 'bare_plant'\n")
    entries, specs = dict(reg._entries), dict(reg._specs)
    try:
        bare = reg.resolve(f"{f}:Bare")
        assert tables.comparison_pairs(["kinematic", "physics", bare]) == [("kinematic", "physics"), ("kinematic", bare)]
        assert tables.comparison_pairs(["physics", bare]) == []
        assert tables.comparison_pairs([bare, "kinematic"]) == [("kinematic", bare)]
    finally:
        reg._entries.clear()
        reg._entries.update(entries)
        reg._specs.clear()
        reg._specs.update(specs)


def test_the_frame_check_by_hand():
    """A 0.9 x 0.6 m frame: inside passes (also where a square frame's bounds would not);
    leaving along x or y (on the frame's edge counts as out), or a non-finite coordinate, is a
    one-line PlantError with the pose."""
    from cddr_mj.sim.plants import PlantError, _Grid

    g = _Grid(RobotConfig(anchors=((-0.45, -0.3), (0.45, -0.3), (0.45, 0.3), (-0.45, 0.3))), 0.1, 1)
    for p in ((0.4, 0.25), (-0.4, 0.0), (0.0, -0.29)):
        g.check(np.array(p), 1.0)
    for p, words in (((0.5, 0.1), "runaway at t=1.250 s: effector at (0.5, 0.1) m left the anchor frame"),
                     ((0.1, -0.35), "runaway at t=1.250 s: effector at (0.1, -0.35) m left the anchor frame"),
                     ((0.45, 0.0), "runaway at t=1.250 s: effector at (0.45, 0) m left the anchor frame"),
                     ((-0.45, 0.0), "runaway at t=1.250 s: effector at (-0.45, 0) m left the anchor frame"),
                     ((0.0, 0.3), "runaway at t=1.250 s: effector at (0, 0.3) m left the anchor frame"),
                     ((0.0, -0.3), "runaway at t=1.250 s: effector at (0, -0.3) m left the anchor frame"),
                     ((np.nan, 0.0), "position became non-finite at t=1.250 s"),
                     ((0.0, np.inf), "position became non-finite at t=1.250 s")):
        with pytest.raises(PlantError) as err:
            g.check(np.array(p), 1.25)
        assert str(err.value) == words


def test_pushes_match_a_plain_mj_step_loop_with_xfrc_applied():
    """Three pushes on grid times, (t0, duration, fx, fy): the force acts on the physics steps
    that start in [t0, t0 + duration), the same as setting xfrc_applied in a plain loop."""
    rates = [np.array(r) for r in ((0.1, -0.2, -0.1, 0.05), (-0.3, 0.1, 0.2, -0.2), (0.0, -0.05, 0.0, -0.05))]
    pushes = [(0.05, 0.02, 3.0, -1.0), (0.2, 0.1, -2.0, 2.0), (0.25, 0.1, 1.0, 0.5)]  # the last two overlap: forces add
    plant = PhysicsPlant(Physics.make(pretension=0.0), 0.1, len(rates))
    plant.set_disturbances(pushes)
    plant.reset(np.array([0.05, -0.1]))
    for r in rates:
        plant.hold(r)
    got = plant.dense()
    m = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    d = mujoco.MjData(m)
    d.qpos[:] = (0.05, -0.1)
    mujoco.mj_forward(m, d)
    body = m.body("effector").id
    pos = [d.qpos.copy()]
    for k, r in enumerate(rates):
        d.ctrl[:] = r
        for j in range(200):
            step = 200 * k + j  # this step starts at t = step * 0.5 ms
            d.xfrc_applied[body, :2] = 0.0
            for t0, dur, fx, fy in pushes:
                if round(t0 * 2000) <= step < round((t0 + dur) * 2000):
                    d.xfrc_applied[body, :2] += (fx, fy)
            mujoco.mj_step(m, d)
            if j % 2:
                pos.append(d.qpos.copy())
    np.testing.assert_allclose(got["position"], np.array(pos), rtol=0, atol=1e-13)


def test_kinematic_params_and_make_plant_defaults():
    from cddr_mj.core.errors import ConfigError
    from cddr_mj.sim.plants import make_plant

    for field in ("rtol", "atol"):
        with pytest.raises(ConfigError, match=rf"^{field} must be > 0, got 0\.0$"):
            KinematicParams(**{field: 0.0})
        with pytest.raises(ConfigError, match=rf"^{field} must be a finite number, got inf$"):
            KinematicParams(**{field: float("inf")})
    plant = make_plant("kinematic", RobotConfig(), 0.1, 3)  # no params given: the defaults
    assert (plant.rtol, plant.atol) == (1e-10, 1e-12)
    assert make_plant("kinematic", RobotConfig(), 0.1, 3, KinematicParams(rtol=1e-6)).rtol == 1e-6


def test_delta_columns_of_a_coordinate_no_controller_moved_are_blank():
    """Both ISE exactly 0 (the kinematic plant's z on a planar path): Δ has no value, '—'."""
    runs = {c: {"ise": {"x": v, "z": 0.0}} for c, v in (("pi", 0.008), ("smc", 0.0039), ("fuzzy_smc", 0.0017))}
    rows = tables.ise_table(runs).splitlines()
    assert rows[0].startswith("|  | PI |") and rows[2].startswith("| X |") and rows[3].startswith("| Z |")
    assert rows[3].endswith("| — | — |") and rows[2].endswith("| 78.57 | 129.90 |")


def test_tension_range_after_the_first_second_and_a_short_repr():
    """The kinematic-vs-physics table shows the tensions after the first second (the start's
    step and force cap left out); a Results prints as one short line."""
    t = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    ten = np.array([[0.0, 50.0], [1.0, 2.0], [3.0, 4.0], [2.5, 6.0], [3.5, 4.5]])
    rec = _record(t_dense=t, position_dense=np.zeros((5, 2)), reference_dense=np.zeros((5, 2)),
                  lengths_dense=np.ones((5, 2)), rates_dense=np.zeros((5, 2)), tension_dense=ten)
    m = analysis.metrics(rec)
    assert (m["tension_min"], m["tension_max"]) == (0.0, 50.0)
    assert (m["tension_min_after_1s"], m["tension_max_after_1s"]) == (2.5, 6.0)
    r = cddr_mj.run(cddr_mj.config("step", duration=0.5, controllers=("pi",)))
    text = repr(r)
    assert text.startswith("Results(step, robot cddr4, 0.5 s, 1 controllers x 2 plants; ISE kinematic/pi ")
    assert len(text) < 200 and "\n" not in text


def test_index_title_is_the_final_name_not_the_partial_one(tmp_path):
    from cddr_mj.outputs.html import final_name, write_index

    assert final_name(".square-20261215T000000Z.partial") == "square-20261215T000000Z"
    assert final_name("square-1") == "square-1" and final_name(".hidden") == ".hidden"
    d = tmp_path / ".step-1.partial"
    d.mkdir()
    (d / "report.md").write_text("# hello\n")
    text = write_index(d).read_text()
    assert "<title>step-1</title>" in text and "<h1>step-1</h1>" in text and "partial" not in text


def test_table_cells_keep_four_significant_digits_below_a_thousandth():
    from cddr_mj.outputs.tables import fmt

    assert fmt(0.008) == "0.008000" and fmt(0.0014946) == "0.001495" and fmt(0.0) == "0.000000"
    assert fmt(2.9e-8) == "2.9e-08" and fmt(0.000123456) == "0.0001235" and fmt(-5e-5) == "-5e-05"
    assert fmt(None) == "—" and fmt(12.3456, ".2f") == "12.35"
    runs = {c: {"ise": {"x": v, "theta": w}} for c, v, w in (("pi", 0.008, 2.9e-8), ("smc", 0.0039, 4e-8),
                                                              ("fuzzy_smc", 0.0017, 2.1e-8))}
    assert "| THETA | 2.9e-08 | 4e-08 | 2.1e-08 |" in tables.ise_table(runs)


def test_markdown_to_html_by_hand():
    """Every construct the reports use, each to the HTML written here by hand."""
    from cddr_mj.outputs.html import markdown

    md = ("# Title **bold**\n\n| a | `b` |\n|---|:---:|\n| 1 | x<y |\n\n- one\n- `two`\n\n![a plot](figs/p.png)\n"
          "text & more\n###### six\n####### seven")
    assert markdown(md) == (
        "<h2>Title <b>bold</b></h2>\n"
        "<table><thead><tr><th>a</th><th><code>b</code></th></tr></thead><tbody><tr><td>1</td><td>x&lt;y</td></tr>"
        "</tbody></table>\n"
        "<ul><li>one</li><li><code>two</code></li></ul>\n"
        '<img src="figs/p.png" alt="a plot">\n'
        "<p>text &amp; more</p>\n"
        "<h6>six</h6>\n"
        "<h6>seven</h6>")
    assert markdown("") == "" and markdown("|a|\n|b|") == "<table><thead><tr><th>a</th></tr></thead><tbody><tr><td>b</td></tr></tbody></table>"


def test_index_html_by_hand(tmp_path):
    """The page of a directory: title, report, each video, each figure (sub-folders too),
    versions, the configuration, and every file but itself and hidden ones, with sizes."""
    import json

    from cddr_mj.outputs.html import STYLE, write_index

    d = tmp_path / "run-1"
    (d / "sub").mkdir(parents=True)
    (d / "report.md").write_text("# R\n")
    (d / "video.mp4").write_bytes(b"v" * 1234)
    (d / "video_grid.mp4").write_bytes(b"g")
    (d / "b.png").write_bytes(b"p")
    (d / "sub" / "a.png").write_bytes(b"pp")
    (d / ".hidden").write_text("x")
    doc = {"config": {"k": 1}, "versions": {"mujoco": "4.0.1", "numpy": "2"}}
    (d / "config.json").write_text(json.dumps(doc))
    page = write_index(d).read_text()
    body = page.split("<body>\n", 1)[1]
    pre = json.dumps(doc, indent=1, sort_keys=True).replace('"', "&quot;")
    cfg_size = (d / "config.json").stat().st_size
    assert page.startswith('<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>run-1</title><style>'
                           + STYLE + "</style></head><body>\n")
    assert body == (
        "<h1>run-1</h1>\n<h2>R</h2>\n"
        '<h2>Video: video.mp4</h2><video controls preload="metadata" src="video.mp4"></video>\n'
        '<h2>Video: video_grid.mp4</h2><video controls preload="metadata" src="video_grid.mp4"></video>\n'
        "<h2>Figures</h2>\n"
        '<figure><a href="b.png"><img src="b.png" alt="b.png" loading="eager"></a><figcaption>b.png</figcaption></figure>\n'
        '<figure><a href="sub/a.png"><img src="sub/a.png" alt="sub/a.png" loading="eager"></a>'
        "<figcaption>sub/a.png</figcaption></figure>\n"
        "<h2>Versions</h2><table><tbody><tr><td>mujoco</td><td>4.0.1</td></tr><tr><td>numpy</td><td>2</td></tr>"
        "</tbody></table>\n"
        f"<h2>Configuration (config.json)</h2><pre>{pre}</pre>\n"
        "<h2>Files</h2><ul>"
        '<li><a href="b.png">b.png</a> (1 bytes)</li>'
        f'<li><a href="config.json">config.json</a> ({cfg_size:,} bytes)</li>'
        '<li><a href="report.md">report.md</a> (4 bytes)</li>'
        '<li><a href="sub/a.png">sub/a.png</a> (2 bytes)</li>'
        '<li><a href="video.mp4">video.mp4</a> (1,234 bytes)</li>'
        '<li><a href="video_grid.mp4">video_grid.mp4</a> (1 bytes)</li>'
        "</ul>\n</body></html>\n")
    # a study directory: spec.json, no versions table; nothing else
    s = tmp_path / "study-1"
    s.mkdir()
    (s / "spec.json").write_text('{"a": [1]}')
    text = write_index(s).read_text()
    assert "<h2>Configuration (spec.json)</h2>" in text and "Versions" not in text and "Figures" not in text
    assert "Video" not in text and "<h2>Files</h2>" in text


class _Cam:
    """A model and data with one camera: at (0, 0, 1) looking straight down (identity
    frame: camera x right, y up, looking along -z), fovy 90°."""

    def __init__(self):
        self.cam_fovy = np.array([90.0])
        self.cam_xpos = np.array([[0.0, 0.0, 1.0]])
        self.cam_xmat = np.eye(3).reshape(1, 9)

    def camera(self, name):
        assert name == "top"
        return type("C", (), {"id": 0})()


def test_raster_camera_projects_by_hand():
    from cddr_mj.outputs.raster import Camera

    m = _Cam()
    cam = Camera(m, m, "top", 200, 100)
    assert cam.f == pytest.approx(50.0)  # 0.5·H / tan(45°)
    np.testing.assert_allclose(cam.pixels([[0.0, 0.0, 0.0], [0.1, 0.2, 0.0], [0.2, -0.4, 0.5]]),
                               [[99.5, 49.5], [104.5, 39.5], [119.5, 89.5]])  # depth 1, 1, 0.5
    assert cam.radius([0.0, 0.0, 0.0], 0.1) == pytest.approx(5.0) and cam.radius([0, 0, 0.5], 0.1) == pytest.approx(10.0)


def test_raster_primitives_draw_where_and_what_they_are_told():
    from cddr_mj.outputs import raster

    assert raster._fixed((1.5, 2.25)) == (24, 36) and raster._bgr((1, 2, 3)) == (1.0, 2.0, 3.0)
    assert raster.opencv().getNumThreads() in (0, 1)
    f = np.zeros((21, 31, 3), np.uint8)
    raster.fill(f, 2, 3, 6, 5, (10, 20, 30))
    assert (f[3:5, 2:6] == (10, 20, 30)).all() and f[3:5].sum() == 4 * 2 * 60 and f.sum() == 8 * 60
    raster.fill(f, 2, 3, 6, 5, (110, 20, 230), alpha=0.5)  # the average, rounded
    assert (f[3:5, 2:6] == (60, 20, 130)).all() and f[:3].sum() == 0 and f[5:].sum() == 0
    raster.fill(f, -5, -5, 1, 1, (255, 255, 255))  # clipped at the corner
    assert (f[0, 0] == 255).all() and f[1:, :].sum() + f[0, 1:].sum() == 8 * 210
    raster.fill(f, 40, 0, 50, 5, (1, 1, 1))  # outside: nothing
    g = np.zeros((21, 31, 3), np.uint8)
    raster.disc(g, (15, 10), 5, (255, 0, 0))
    assert tuple(g[10, 15]) == (255, 0, 0) and tuple(g[10, 12]) == (255, 0, 0) and g[10, 23].sum() == 0
    assert g[1, 15].sum() == 0 and g[10, :, 1:].sum() == 0
    h = np.zeros((21, 31, 3), np.uint8)
    raster.disc(h, (15, 10), 5, (200, 100, 0), alpha=0.5)
    assert tuple(h[10, 15]) == (100, 50, 0) and h[10, 23].sum() == 0
    raster.disc(h, (100, 100), 3, (1, 1, 1), alpha=0.5)  # off the frame: nothing
    o = np.zeros((21, 31, 3), np.uint8)
    raster.disc(o, (15, 10), 6, (0, 0, 0), outline=(0, 255, 0))
    assert o[10, 21, 1] > 100 and o[10, 15].sum() == 0  # the outline at the radius, the inside black
    r = np.zeros((21, 31, 3), np.uint8)
    raster.ring(r, (15, 10), 6, (0, 0, 255), width=1)
    assert r[10, 21, 2] > 100 and r[10, 15].sum() == 0 and r[10, 9, 2] > 100
    ln = np.zeros((21, 31, 3), np.uint8)
    raster.line(ln, (2, 5), (28, 5), (0, 255, 0))
    assert (ln[5, 3:28, 1] > 200).all() and ln[8].sum() == 0 and ln[2].sum() == 0
    wide = np.zeros((21, 31, 3), np.uint8)
    raster.line(wide, (2, 10), (28, 10), (0, 255, 0), width=5)
    assert wide[12, 15, 1] > 200 and wide[8, 15, 1] > 200 and ln[12].sum() == 0
    pl = np.zeros((21, 31, 3), np.uint8)
    raster.polyline(pl, np.array([[2.0, 2.0]]), (9, 9, 9))
    assert pl.sum() == 0  # one point: nothing
    raster.polyline(pl, np.array([[2.0, 2.0], [2.0, 18.0], [28.0, 18.0]]), (255, 255, 255))
    assert (pl[3:17, 2] > 200).all() and (pl[18, 3:28] > 200).all() and pl[10, 15].sum() == 0
    pw = np.zeros((21, 31, 3), np.uint8)
    raster.polyline(pw, np.array([[2.0, 2.0], [2.0, 18.0]]), (255, 255, 255), width=5)
    assert (pw[10, 0:5] > 200).all()


def test_video_helpers_by_hand():
    """Frame times, the scale bar's rounding, the magnifier's clipping and point, the caption's gains."""
    import types

    from cddr_mj.outputs import video

    np.testing.assert_array_equal(video.frame_indices(1.0, 0.001, 4, 1.0), [0, 250, 500, 750, 1000])
    np.testing.assert_array_equal(video.frame_indices(1.0, 0.001, 4, 2.0), [0, 500, 1000])  # twice as fast
    np.testing.assert_array_equal(video.frame_indices(0.9, 0.001, 2, 1.0), [0, 500])  # no frame past the end
    np.testing.assert_array_equal(video.frame_indices(0.3, 0.1, 10, 1.0), [0, 1, 2, 3])
    assert [video.nice(x) for x in (7.3, 5.0, 4.99, 2.0, 1.9, 0.034, 0.045, 52.0, 1e-4, 0.0, -1.0, np.inf, np.nan)] == \
        [5.0, 5.0, 2.0, 2.0, 1.0, 0.02, 0.02, 50.0, 1e-4, 1.0, 1.0, 1.0, 1.0]
    box = (0.0, 0.0, 10.0, 10.0)
    assert video.clip_segment((5, 5), (7, 8), box) == (7.0, 8.0)  # inside: q itself
    assert video.clip_segment((5, 5), (15, 5), box) == (10.0, 5.0)
    assert video.clip_segment((5, 5), (5, -15), box) == (5.0, 0.0)
    assert video.clip_segment((5, 5), (-5, 25), box) == (2.5, 10.0)  # y leaves first
    assert video.clip_segment((5, 5), (25, -5), box) == (10.0, 2.5)
    assert video.clip_segment((10, 5), (20, 5), box) == (10.0, 5.0)  # on the edge, going out: stays
    c = types.SimpleNamespace(inset_xy=(100, 40), inset=60, px_per_m=200.0, magnify=5.0)
    c.inset_origin = lambda: video.Composer.inset_origin(c)
    c.screen = lambda d: np.asarray(d, dtype=float)  # a top view: the image's right and up are world x and y
    assert video.Composer.inset_point(c, (0.0, 0.0)) == (130.0, 70.0)  # the inset's centre
    assert video.Composer.inset_point(c, (0.01, 0.02)) == (140.0, 50.0)  # pixel offset = px/m · magnify · error, y up
    cfg = cddr_mj.config("step", controllers=("pi", "smc"), kp=3.0)
    text = video.params_text(types.SimpleNamespace(config=cfg))
    assert text.startswith("PI: kp 3, ki ") and "; SMC: lam 0.5, k1 1, delta 0.1" in text
    assert text.count(";") == 1


def test_glyph_text_stamps_each_glyph_at_its_advance():
    from cddr_mj.outputs.video import GlyphText

    g = GlyphText(12)
    assert g.height == 15 and g.width("") == 0
    assert g.width("ab") == g.width("a") + g.width("b") > 0
    a, b = g._stamp("a"), g._stamp("b")
    ab = g._stamp("ab")
    np.testing.assert_array_equal(ab[0], np.concatenate([a[0], b[0]]))
    np.testing.assert_array_equal(ab[1], np.concatenate([a[1], b[1] + g.width("a")]))
    assert g._stamp("ab") is ab  # kept
    f = np.zeros((20, 40, 3), np.uint8)
    g.draw(f, 3, 2, "ab", (255, 0, 0))
    ys, xs = np.nonzero(f[..., 0])
    assert f[..., 1:].sum() == 0 and ys.min() >= 2 and xs.min() >= 3 and xs.max() < 3 + g.width("ab") + 2
    full = np.nonzero(ab[2][:, 0] >= 1.0)[0]
    assert (f[ab[0][full] + 2, ab[1][full] + 3, 0] == 255).all()  # fully covered pixels take the colour
    edge = np.zeros((20, 40, 3), np.uint8)
    g.draw(edge, 35, 10, "ab", (0, 255, 0))  # cut at the frame's edge, nothing wraps
    assert edge[:, :35].sum() == 0 and edge[:10].sum() == 0
    g.draw(edge, 50, 50, "ab", (0, 0, 255))  # outside: nothing
    assert edge[..., 2].sum() == 0


def test_raster_primitives_are_anti_aliased_of_their_width_and_blend_where_they_draw():
    """Each primitive anti-aliases (partial pixels) at the width it is given; a blended disc
    covers the pixels the opaque one does, at half the colour, wherever it sits; the outline
    is the ring; primitives off the frame draw nothing and raise nothing."""
    from cddr_mj.outputs import raster

    ln = np.zeros((21, 31, 3), np.uint8)
    raster.line(ln, (2, 5), (28, 5), (0, 255, 0))
    assert ln[5, 15, 1] > 200 and ln[4, 15, 1] < 128 and ln[6, 15, 1] < 128  # one pixel wide
    diag = np.zeros((21, 31, 3), np.uint8)
    raster.line(diag, (2, 3), (28, 17), (0, 255, 0))
    assert ((diag[..., 1] > 0) & (diag[..., 1] < 255)).sum() > 20  # anti-aliased
    pl = np.zeros((21, 31, 3), np.uint8)
    raster.polyline(pl, np.array([[2, 5], [28, 5], [28, 17]]), (0, 255, 0))
    assert pl[5, 15, 1] > 200 and pl[4, 15, 1] < 128 and ((pl[..., 1] > 0) & (pl[..., 1] < 255)).any()
    assert pl[17, 2:26, 1].sum() == 0  # open: the last point is not joined to the first
    r1, r3 = np.zeros((21, 31, 3), np.uint8), np.zeros((21, 31, 3), np.uint8)
    raster.ring(r1, (15, 10), 6, (0, 0, 255))
    raster.ring(r3, (15, 10), 6, (0, 0, 255), width=3)
    assert ((r1[..., 2] > 0) & (r1[..., 2] < 255)).sum() > 20 and (r3[..., 2] > 0).sum() > 2 * (r1[..., 2] > 0).sum()
    o = np.zeros((21, 31, 3), np.uint8)
    raster.disc(o, (15, 10), 6, (0, 0, 0), outline=(0, 0, 255))
    np.testing.assert_array_equal(o, r1)
    for c in ((15, 10), (8, 15), (2, 10), (28, 18), (15.5, 2.0)):
        solid, half = np.zeros((25, 31, 3), np.uint8), np.zeros((25, 31, 3), np.uint8)
        raster.disc(solid, c, 5, (200, 100, 0))
        raster.disc(half, c, 5, (200, 100, 0), alpha=0.5)
        np.testing.assert_array_equal(half > 0, solid > 0)
        assert np.abs(half.astype(int) - solid // 2).max() <= 1
        assert ((solid[..., 0] > 0) & (solid[..., 0] < 200)).any()  # anti-aliased edge
    off = np.zeros((21, 31, 3), np.uint8)
    for c in ((100, 10), (38, 10), (10, 40), (10, 28)):
        raster.disc(off, c, 5, (9, 9, 9), alpha=0.5)
    for x0, y0, x1, y1 in ((40, 0, 50, 5), (31, 0, 40, 5), (0, 21, 5, 30), (5, 5, 5, 9)):
        raster.fill(off, x0, y0, x1, y1, (9, 9, 9), alpha=0.5)
        raster.fill(off, x0, y0, x1, y1, (9, 9, 9))
    assert off.sum() == 0


def test_glyph_text_blends_toward_its_colour_and_crops_like_a_larger_frame():
    from cddr_mj.outputs.video import GlyphText, frame_indices, clip_segment

    assert frame_indices(1.0, 0.001, 4, 1.0).dtype.kind == "i"
    assert clip_segment((9.5, 5), (10.4, 5), (0, 0, 10, 10)) == (10.0, 5.0)  # a short step out is cut too
    assert clip_segment((0.5, 5), (-0.4, 5), (0, 0, 10, 10)) == (0.0, 5.0)
    g = GlyphText(12)
    assert GlyphText(30).width("abc") > g.width("abc")  # the size is the font's
    ys, xs, a = g._stamp("a")
    gy, gx, ga, adv = g._glyph("a")
    np.testing.assert_array_equal(xs, gx)  # the first glyph at x = 0
    assert a.max() == 1.0 and len(ys) < 0.5 * (adv + 2) * g.height  # full coverage exists; the box is mostly empty
    assert all(len(v) == 0 for v in g._stamp(""))
    f = np.full((20, 40, 3), 100, np.uint8)
    g.draw(f, 2, 2, "ab", (255, 0, 0))
    assert f[..., 0].min() >= 100 and f[..., 1].max() <= 100  # between the background and the colour
    assert abs(int((f[..., 1] < 100).sum()) - int((f[..., 0] > 100).sum())) <= 3 and (f[..., 0] > 100).sum() > 20
    big = np.zeros((80, 120, 3), np.uint8)
    g.draw(big, 50, 30, "Ay", (0, 255, 0))
    for x, y in ((0, 0), (39 - 3, 5), (10, 19 - 5), (39, 19)):  # at the origin, and cut at the right and bottom edges
        small = np.zeros((20, 40, 3), np.uint8)
        g.draw(small, x, y, "Ay", (0, 255, 0))
        np.testing.assert_array_equal(small, big[30 - y: 50 - y, 50 - x: 90 - x])


def test_index_html_lists_itself_never_and_keeps_the_config_sorted(tmp_path):
    import json

    from cddr_mj.outputs.html import markdown, write_index

    assert markdown("| a |\n|---|\n| 1 |\n| 2 |\n- last") == (
        "<table><thead><tr><th>a</th></tr></thead><tbody><tr><td>1</td></tr><tr><td>2</td></tr></tbody></table>\n"
        "<ul><li>last</li></ul>")
    d = tmp_path / "r"
    d.mkdir()
    (d / "config.json").write_text(json.dumps({"versions": {"b": "1"}, "config": {"z": 1, "a": 2}}))
    first = write_index(d)
    assert first == d / "index.html"
    text = write_index(d).read_text()  # again, with index.html there
    assert text == first.read_text() and "index.html<" not in text
    assert text.index("&quot;a&quot;: 2") < text.index("&quot;z&quot;: 1") and text.index("&quot;config&quot;") < text.index("&quot;versions&quot;")


def test_rms_error_and_the_winches_work_by_hand():
    """e = (-1, -0.5, 0) on x: RMS sqrt((1 + 0.25 + 0)/3); work ∫ Σ|t l̇| dt with |t l̇| summed
    over the cables (1·1 + 1·2, 0 + 0 + 1·1, 0) = (3, 1, 0) on t = (0, 0.5, 1): 0.5·(3 + 1)/2
    + 0.5·(1 + 0)/2 = 1.25 J; the tracking table gives them in mm."""
    from cddr_mj.outputs.tables import tracking_table

    rates = np.array([[1.0, 2.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [5.0, 5.0, 5.0, 5.0]])
    m = analysis.metrics(_record(rates_dense=rates))
    assert m["rms_error"]["x"] == pytest.approx(np.sqrt(1.25 / 3), rel=1e-15) and m["rms_error"]["y"] == 0.0
    assert m["energy"] == pytest.approx(1.25, rel=1e-15)
    # the lead-in: e = 1 at the start, within 10 % of it (0.1 m) first at t = 1 s; after it, no error
    assert m["lead_in_s"] == 1.0 and m["max_abs_error_after_lead_in"] == {"x": 0.0, "y": 0.0}
    table = tracking_table({"pi": m}).splitlines()
    assert "| lead-in s | max x mm after lead-in | max y mm after lead-in |" in table[0]
    row = table[2]
    assert row.startswith(f"| PI | {1000 * np.sqrt(1.25 / 3):.4g} | 0 | 1 | 0 | 0 | 0.375000 |") and row.endswith("| 1.25 |")
