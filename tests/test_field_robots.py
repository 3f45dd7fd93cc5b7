"""The field's robots (models/robots/field/: CASPR's and WireX's single-body models, converted
as published), held in one loop: each loads with its source named, its statics at home are
finite, and a short run of each either is refused before simulating in one line that names
the cause, or runs finite, deterministic, with its tensions inside the winches' range."""

import numpy as np
import pytest

import cddr_mj
from cddr_mj.cli.robots import statics, summary_rows
from cddr_mj.core.errors import ConfigError
from cddr_mj.model.robot import field_library, library, load_robot
from cddr_mj.sim.simulation import SimulationError

# what the public repositories hold and what converts (tests/test_formats.py reads their formats)
CASPR = {"caspr_acrobot", "caspr_caroca", "caspr_cogiro", "caspr_ipanema_1", "caspr_ipanema_2", "caspr_kntu_planar",
         "caspr_macarm", "caspr_segesta", "caspr_the_cable_robot_simulator",
         "caspr_fast", "caspr_nist_robocrane",  # the cranes: n = m
         "caspr_caroca_with_rotating_pulleys"}  # CAROCA's other cable set: caster pulleys
WIREX = {"wirex_cablemasterrobot", "wirex_cogiro", "wirex_copacabana_handling", "wirex_copacabana_inspection",
         "wirex_endlessz_paperiak2013", "wirex_expo2015_lucia", "wirex_expo2015_roberto", "wirex_expoleft",
         "wirex_exporight", "wirex_hrpcables", "wirex_ipanema", "wirex_ipanema2", "wirex_macarm", "wirex_segesta",
         "wirex_wdpss"}


def test_the_field_library_holds_every_model_that_converts_each_naming_its_source():
    assert set(field_library()) == CASPR | WIREX and not set(field_library()) & set(library())
    for name in field_library():
        rob = load_robot(name)
        repo = "darwinlau/CASPR data/model_config/models/SCDM/" if name.startswith("caspr_") else \
            "gldkhoward/WireX wirex-master/config/robots/"
        assert rob.name == name and rob.source.startswith(repo), (name, rob.source)


def test_every_field_robot_runs_or_is_refused_in_one_line():
    """A 1 s step of PI on both plants: refused (the home pose or the target outside the
    wrench-feasible workspace, or outside the bounds: one line), stopped by the plant in one
    line (a runaway: a finding of the robot as published), or finite and the same twice, its
    tensions in [0, the force limit]. The statics row of every robot is finite where it holds."""
    rows = {r[0]: r for r in summary_rows(field_library())}
    ran, refused = [], []
    for name in field_library():
        rob = load_robot(name)
        s = statics(rob)
        assert np.all(np.isfinite(s["tensions"])) and rows[name][5] == ("yes" if s["taut"] else "no")
        try:
            cfg = cddr_mj.config("step", robot=name, duration=1.0, controllers=("pi",), video=False, figures=False)
            a = cddr_mj.run(cfg)
        except ConfigError as exc:
            msg = str(exc)
            assert len(msg.splitlines()) == 1 and ("wrench-feasible" in msg or "bounds" in msg), (name, msg)
            assert s["taut"] or "start" in msg, (name, msg)  # a home that cannot be held is named as the start
            refused.append(name)
            continue
        except SimulationError as exc:
            assert len(str(exc).splitlines()) == 1 and "stopped" in str(exc), (name, str(exc))
            continue
        b = cddr_mj.run(cfg)
        for plant in ("kinematic", "physics"):
            ta, tb = a.records[plant]["pi"], b.records[plant]["pi"]
            assert np.all(np.isfinite(ta.position_dense)) and np.array_equal(ta.position_dense, tb.position_dense)
        ten = a.records["physics"]["pi"].tension_dense
        assert np.all(ten >= 0.0) and np.all(ten <= cfg.physics.force_limit + 1e-9), name
        ran.append(name)
    # the home poses WireX's files cannot hold (their platforms' centre of gravity as written) are refused
    assert {n for n in WIREX if not statics(load_robot(n))["taut"]} <= set(refused)
    assert len(ran) >= 8, ran


@pytest.mark.parametrize("name", ["caspr_kntu_planar", "caspr_ipanema_1"])
def test_the_field_copies_of_our_caspr_robots_agree_with_the_library(name):
    """kntu and ipanema1 came from the same CASPR files: the converted ones have the same
    anchors, attachments, mass and inertia (ipanema1's t_min is ours: CASPR's is 0)."""
    ours = load_robot({"caspr_kntu_planar": "kntu", "caspr_ipanema_1": "ipanema1"}[name])
    theirs = load_robot(name)
    np.testing.assert_allclose(theirs.A, ours.A, atol=1e-12)
    np.testing.assert_allclose(theirs.B, ours.B, atol=1e-12)
    assert theirs.mass == ours.mass and theirs.t_max == ours.t_max
    np.testing.assert_allclose(theirs.inertia_matrix, ours.inertia_matrix, atol=1e-12)


def test_the_published_ipanema_1_at_rest_carries_its_closed_form_statics():
    """CASPR's IPAnema 1 as published (the library's copy, `caspr:` of the same folder): held
    at its home on the physics plant, its cables carry the closed-form distribution of its
    weight within its own band [0, 720] N, and W t balances the weight."""
    from cddr_mj.model.tension import closed_form
    from cddr_mj.sim.simulation import simulate

    rob = load_robot("caspr_ipanema_1")
    home = tuple(float(v) for v in rob.home)
    cfg = cddr_mj.config("step", robot="caspr_ipanema_1", target=home, duration=0.5, controllers=("pi",),
                         plants=("physics",), video=False, figures=False)
    r = simulate(cfg, "pi", "physics")
    geo = cfg.robot.geometry
    W, g = geo.structure_matrix(np.asarray(home)), geo.gravity_wrench(np.asarray(home))
    want = closed_form(W, g, rob.t_min, rob.t_max)
    assert want.min() > 100.0  # taut, well inside the band
    np.testing.assert_allclose(r.tension_dense[-1], want, rtol=1e-6)
    np.testing.assert_allclose(W @ r.tension_dense[-1], g, atol=1e-6 * np.abs(g).max())
    assert np.abs(r.position_dense[-1] - np.asarray(home)).max() < 1e-6


def test_a_crane_s_tensions_are_unique_and_hold_its_home():
    """NIST RoboCrane (n = m = 6, 1 kg): every distribution gives t = W⁻¹ w, 3.7759 N a cable
    at home (NOTES.md), and the physics plant holds the platform there with them."""
    from cddr_mj.model import tension
    from cddr_mj.sim.simulation import simulate

    rob = load_robot("caspr_nist_robocrane")
    q = np.array(rob.home)
    W, w = rob.structure_matrix(q), rob.gravity_wrench(q)
    unique = np.linalg.solve(W, w)
    np.testing.assert_allclose(unique, 3.7759, atol=1e-3)
    for method in ("closed_form", "improved", "qp"):
        d = tension.distribute(W, w, rob.t_min, rob.t_max, method)
        assert bool(d.feasible) and np.allclose(d.t, unique, atol=1e-6), method
    cfg = cddr_mj.config("step", robot="caspr_nist_robocrane", target=tuple(q[:3]), duration=1.0, controllers=("pi",),
                         plants=("physics",), video=False, figures=False)
    r = simulate(cfg, "pi", "physics")
    assert np.abs(r.position_dense - q).max() < 1e-6
    np.testing.assert_allclose(r.tension_dense[1:], np.broadcast_to(unique, r.tension_dense[1:].shape), rtol=1e-4)


def test_fast_is_refused_at_its_published_home_and_runs_where_its_band_holds():
    """FAST's cabin (30.09 t) at its published home (z = 100 m) needs 98.4 kN a cable against
    its own 120 kN minimum: refused in one line. At z = 160 m (140.6 kN) ctc moves it 2 m on
    its torque winches with every cable inside the band."""
    rob = load_robot("caspr_fast")
    q = np.array(rob.home)
    np.testing.assert_allclose(np.linalg.solve(rob.structure_matrix(q), rob.gravity_wrench(q)), 98385, rtol=1e-4)
    with pytest.raises(ConfigError, match=r"start \(0, 0, 100, 0, 0, 0\) of robot caspr_fast is outside the "
                                          r"wrench-feasible workspace: cable_1 would need 9.84e\+04 N"):
        cddr_mj.config("step", robot="caspr_fast", duration=1.0, controllers=("pi",), video=False, figures=False) \
            and cddr_mj.run(cddr_mj.config("step", robot="caspr_fast", duration=1.0, controllers=("pi",), video=False,
                                           figures=False))
    cfg = cddr_mj.config("step", robot="caspr_fast", start=(0, 0, 160, 0, 0, 0), target=(2.0, -2.0), profile="quintic",
                         move_time=10.0, duration=11.0, controllers=("ctc",), plants=("physics",), winch="torque",
                         video=False, figures=False)
    m = cddr_mj.run(cfg).metrics["physics"]["ctc"]
    assert m["infeasible_samples"] == 0 and m["tension_min"] >= 120000 and m["tension_max"] <= 1.2e6
    assert max(m["rms_error"][a] for a in ("x", "y", "z")) < 1e-4
