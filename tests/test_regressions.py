"""Oracles for the bugs that were seeded by hand into round 3's code and passed the fast suite
(tests/seeded_bugs.py applies them): each test below fails with its bug in place."""

import json

import mujoco
import numpy as np
import pytest

import cddr_mj
from cddr_mj.sim.plants import make_plant
from cddr_mj.sim.simulation import simulate, simulate_many

TILT = (0.1, -0.05, 1.05, 0.1, -0.08, 0.15)  # an IPAnema 1 pose, tilted about every axis
RATES = np.array([0.05, -0.03, 0.02, 0.0, -0.04, 0.03, 0.01, -0.02])  # m/s, held cable rates


def _tilted_plant():
    cfg = cddr_mj.config("step", robot="ipanema1", target=TILT, duration=1.0, controllers=("smc",), plants=("physics",))
    pl = make_plant("physics", cfg.robot, cfg.timing.ts, cfg.n_samples, cfg.plant_params["physics"])
    pl.reset(np.asarray(cfg.scenario.start, dtype=float))
    for _ in range(5):
        pl.hold(RATES)
    return cfg, pl


def _mujoco_ten_velocity(pl) -> np.ndarray:
    d = mujoco.MjData(pl.model)
    mujoco.mj_setState(pl.model, d, pl._state0[0], pl._spec)
    mujoco.mj_forward(pl.model, d)
    return d.ten_velocity.copy()


def test_a_spatial_platform_s_recorded_cable_rates_are_mujoco_s():
    """The free joint's ω is in the body frame; the record's twist has it in the world frame,
    so J·twist is MuJoCo's own tendon velocity (a body-frame ω was off by 0.1 mm/s here)."""
    cfg, pl = _tilted_plant()
    dense = pl.dense()
    assert np.linalg.norm(dense["position"][-1][3:]) > 0.1  # tilted
    np.testing.assert_allclose(dense["rates"][-1], _mujoco_ten_velocity(pl), rtol=0, atol=1e-12)


def test_the_env_s_velocity_is_the_world_frame_twist():
    gym = pytest.importorskip("gymnasium")
    import cddr_mj.envs  # noqa: F401

    env = gym.make("cddr_mj/CableRobot-v0", robot="ipanema1", scenario="step", duration=1.0,
                   config={"target": TILT}).unwrapped
    env.reset(seed=0)
    for _ in range(5):
        obs, *_ = env.step(RATES)
    lay = env.layout
    geo = env.cfg.robot.geometry
    rates = geo.cable_rates(obs[lay["pose"]], obs[lay["velocity"]])
    np.testing.assert_allclose(rates, _mujoco_ten_velocity(env._ep.plant), rtol=0, atol=1e-12)


@pytest.mark.parametrize("motion, head, cables, home", [
    ("planar_rigid", "inertia = [0.1]\n",
     [((-1.0, -0.5, 0.0), (-0.1, 0.0, 0.0)), ((1.4, -0.5, 0.0), (0.1, 0.0, 0.0)), ((1.4, 1.3, 0.0), (0.1, 0.0, 0.0)),
      ((-0.2, 1.3, 0.0), (-0.1, 0.0, 0.0))], (0.4, 0.4, 0.0)),
    ("spatial_rigid", "inertia = [1.0, 1.0, 1.0]\n",
     [((x, y, z), (-y / 10, x / 10, (z - 1) / 10)) for x, y, z in ((-1, -1, 0), (1.4, -1, 0), (1.4, 1, 0), (-0.2, 1, 0),
                                                         (-1, -1, 2), (1.4, -1, 2), (1.4, 1, 2), (-1, 1, 2))],
     (0.3, 0.0, 1.0, 0.0, 0.0, 0.0)),
    ("spatial_point", "",
     [((x, y, z), (0.0, 0.0, 0.0)) for x, y, z in ((-1, -1, 0.5), (1.4, -1, 2.5), (1.4, 1, 0.5), (-0.2, 1, 2.5))],
     (0.4, 0.0, 1.5)),
])
def test_a_robot_file_without_home_starts_at_its_anchors_centre(tmp_path, motion, head, cables, home):
    """README: home defaults to the anchors' centre (their mean; the anchors are not symmetric,
    so the centre of their box differs), angles 0."""
    body = "".join(f"[[cables]]\nanchor = {list(a)}\n" + (f"attachment = {list(b)}\n" if any(b) else "")
                   for a, b in cables)
    f = tmp_path / "nohome.toml"
    f.write_text(f'motion = "{motion}"\nmass = 1.0\nt_min = 1.0\nt_max = 100.0\n{head}{body}')
    cfg = cddr_mj.config("step", robot=str(f))
    assert cfg.robot.geometry.home == pytest.approx(home, abs=1e-15)
    assert cfg.scenario.start == pytest.approx(home, abs=1e-15)


def test_every_study_sample_draws_its_own_noise_seed(tmp_path):
    """The noise seed of sample s is default_rng([seed, s, 1]).integers(2**31) (studies/draws.py),
    distinct per sample: the same seed everywhere would make every sample's noise one draw."""
    from cddr_mj.core.lazy import pandas as pd
    from cddr_mj.cli.study import main

    spec = tmp_path / "noise.json"
    spec.write_text(json.dumps({"name": "noise", "scenarios": ["step"], "controllers": ["pi"], "plants": ["kinematic"],
                                "duration": 0.3, "samples": 4, "seed": 11, "base": {"scenario.sensor_noise": 0.001},
                                "uncertain": {"robot.mass": {"dist": "uniform", "low": 0.09, "high": 0.11}}}))
    assert main([str(spec), "--workers", "1", "--quiet", "--out", str(tmp_path / "out")]) == 0
    (d,) = [p for p in (tmp_path / "out").iterdir() if p.is_dir()]
    rows = pd.concat([pd.read_parquet(p) for p in sorted((d / "rows").glob("part-*.parquet"))]).sort_values("sample")
    want = [int(np.random.default_rng([11, s, 1]).integers(2**31)) for s in range(4)]
    assert rows["applied.seed"].tolist() == want and len(set(want)) == 4
    assert rows["ise_x"].nunique() == 4  # the noise differs, and so does each run


def test_the_env_s_band_penalty_counts_grid_points_not_cables():
    """Only cable 1 paid out: the share of the period's grid points with any cable outside
    the band, computed here from the held tensions (per cable it would be about a quarter)."""
    gym = pytest.importorskip("gymnasium")
    import cddr_mj.envs  # noqa: F401

    env = gym.make("cddr_mj/CableRobot-v0", scenario="step", duration=1.0, reward_weights=(0.0, 1.0)).unwrapped
    env.reset(seed=0)
    env.step(np.zeros(4))
    _, r, _, _, info = env.step(np.array([1.0, 0.0, 0.0, 0.0]))
    ten = env._ep.plant.held()["tension"][1:]
    phys = env.cfg.physics
    out = (ten < phys.pretension - 1e-3) | (ten > phys.t_high + 1e-3)
    assert out[:, 1:].sum() < out[:, 0].sum() / 2  # mostly cable 1's
    assert info["outside_band"] == pytest.approx(float(np.mean(out.any(axis=1))), abs=1e-15)
    assert info["outside_band"] > 0.5 and r == -info["outside_band"]


@pytest.mark.parametrize("method", ["improved", "polygon", "qp"])
def test_a_batch_counts_each_run_s_infeasible_tension_samples_as_alone(method):
    """3 kg held vertically within [1, 25] N at (-0.45, -0.4) of a 1 x 1 m frame: no
    distribution exists; beside a run at the centre (always feasible) the batch counts the
    same samples as each run alone."""
    sq = ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5))
    kw = dict(duration=0.5, anchors=sq, plane="vertical", mass=3.0, pretension=1.0, t_max=25.0, force_limit=25.0,
              controllers=("pi",), plants=("physics",), enabled=False, figures=False, tension_method=method)
    bad = cddr_mj.config("step", start=(-0.45, -0.4), target=(-0.45, -0.4), **kw)
    good = cddr_mj.config("step", start=(0.0, 0.0), target=(0.0, 0.0), **kw)
    alone = [simulate(c, "pi", "physics").infeasible_samples for c in (bad, good)]
    assert alone[0] > 0 and alone[1] == 0
    together = simulate_many([bad, good], "pi", "physics")
    assert [r.infeasible_samples for r in together] == alone


def test_the_sampled_ise_table_s_deltas_come_from_the_sampled_ise():
    """run_report's second table per plant: Δ1 and Δ2 of Ts·Σe², by hand; the dense ISE
    differs, so Δ columns taken from it would show other numbers."""
    from cddr_mj.outputs.tables import run_report

    def m(dense, sampled):
        return {"ise": {"x": dense, "y": 1.0}, "ise_sampled": {"x": sampled, "y": 1.0}}

    runs = {"kinematic": {"pi": m(0.3, 0.6), "smc": m(0.2, 0.1), "fuzzy_smc": m(0.1, 0.3)}}
    text = run_report("step", runs, {})
    dense, sampled = (t.split("\n\n")[0] for t in text.split("|  | PI | SMC | Fuzzy-SMC | Δ1 % | Δ2 % |")[1:3])
    # dense: Δ1 = (0.2 - 0.1)/0.15 = 66.67 %, Δ2 = (0.3 - 0.1)/0.2 = 100 %;
    # sampled: Δ1 = (0.1 - 0.3)/0.2 = -100 %, Δ2 = (0.6 - 0.3)/0.45 = 66.67 %
    assert "| X | 0.300000 | 0.200000 | 0.100000 | 66.67 | 100.00 |" in dense
    assert "| X | 0.600000 | 0.100000 | 0.300000 | -100.00 | 66.67 |" in sampled
