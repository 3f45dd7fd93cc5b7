"""Cables with mass in the physics plant (mjcf.add_cables): chains of segments that sag,
checked against Irvine's elastic catenary (model.catenary, model.sag) and the string's
first transverse frequency; a density of 0 is the massless plant, bit for bit."""

import dataclasses
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

import cddr_mj
from cddr_mj.core.errors import ConfigError
from cddr_mj.model import sag
from cddr_mj.model.config import PhysicsParams, RobotConfig
from cddr_mj.model.robot import load_robot
from cddr_mj.sim.plants import PhysicsPlant

ROOT = Path(__file__).resolve().parents[1]


def _plant(robot: str, T: float, zeta=None, **cable) -> PhysicsPlant:
    pl = PhysicsPlant(RobotConfig(name=robot), 0.01, 1, PhysicsParams(**cable))
    phys = pl.robot if zeta is None else dataclasses.replace(pl.robot, cable_damping=zeta)
    return PhysicsPlant(phys, 0.01, int(round(T / 0.01)))


def _hold(pl: PhysicsPlant, T: float) -> np.ndarray:
    p = pl.reset(np.asarray(pl.geo.home, dtype=float))
    for _ in range(int(round(T / 0.01))):
        p = pl.hold(np.zeros(pl.n))
    return p


def _settled(N: int):
    """suspended4 with 0.1 kg/m cables (each 17 % of the platform's weight), EA 2e4 N, the
    winch's kv lowered to 10 N s/m so that it settles in a second, held at home."""
    mu, ea = 0.1, 2e4
    pl = _plant("suspended4", 1.6, zeta=0.1, cable_density=mu, cable_ea=ea, cable_segments=N, kv=10.0)
    p = _hold(pl, 1.6)
    d = pl.dense()
    L0 = d["rest_length"][-1]
    rest = sag.settle(pl.geo, L0, mu, ea, p)
    _, cables = sag._pulls(pl.geo, rest, L0, np.full(pl.n, mu * 9.81), np.full(pl.n, ea))
    anchor = np.array([c.anchor_tension for c in cables])
    moving = float(np.ptp(d["position"][-30:], axis=0).max())
    return float(np.linalg.norm(p - rest)), np.abs(d["tension"][-1] / anchor - 1), moving


@pytest.mark.slow
def test_the_settled_platform_sits_where_the_catenary_puts_it():
    """The lumped chain converges to Irvine's elastic catenary as O(1/N²): the platform's
    distance from where the catenaries of the recorded unstretched lengths hold it, and the
    winch-end tensions against the catenary's anchor tension (measured: 0.074 mm and 0.66 %
    at 10 segments, 0.019 mm and 0.19 % at 20)."""
    e10, t10, m10 = _settled(10)
    e20, t20, m20 = _settled(20)
    assert max(m10, m20) < 1e-3 * 1e-3  # at rest: under 1 µm over the last 0.3 s
    assert e10 < 0.35e-3 and e20 < 0.09e-3
    assert t10.max() < 0.010 and t20.max() < 0.005
    assert 3.0 < e10 / e20 < 5.5  # second order


def test_a_taut_cables_first_transverse_frequency():
    """cddr4 (no gravity: straight cables), pretension 5 N, 0.05 kg/m, 20 segments: the first
    string mode of cable 1, plucked, rings at f₁ = (1/2L)·√(T/μ) (μ per stretched length)
    within 2 %."""
    pl = _plant("cddr4", 0.01, cable_density=0.05, cable_ea=1e4, cable_segments=20, pretension=5.0)
    pl.reset(np.asarray(pl.geo.home, dtype=float))
    m, d = pl.model, pl.data
    N = pl.segments
    A, B = pl.geo.A[0, :2], pl.geo.attachment_points(np.asarray(pl.geo.home, dtype=float))[0, :2]
    L = float(np.linalg.norm(B - A))
    T = float(-d.actuator_force[m.actuator(f"winch_1_{N // 2}").id])  # the cable's tension in its middle
    L0 = float(sum(d.act[m.actuator("winch_1" if j == 1 else f"winch_1_{j}").actadr[0]] for j in range(1, N + 1)))
    mu = 0.05 * L0 / L
    normal = np.array([-(B - A)[1], (B - A)[0]]) / L
    for j in range(1, N):  # the first mode's shape, 0.2 mm at the middle
        q = pl._node_q[0, j - 1]
        d.qpos[q] += 2e-4 * math.sin(math.pi * j / N) * normal
    mujoco.mj_forward(m, d)
    q_mid = pl._node_q[0, N // 2 - 1]
    h, steps = m.opt.timestep, int(0.25 / m.opt.timestep)
    y = np.empty(steps)
    for k in range(steps):
        mujoco.mj_step(m, d)
        y[k] = d.qpos[q_mid] @ normal
    y -= y.mean()
    up = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    f = (len(up) - 1) / ((up[-1] - up[0]) * h)
    f1 = 1 / (2 * L) * math.sqrt(T / mu)
    assert len(up) >= 5
    assert abs(f / f1 - 1) < 0.02, (f, f1)


def test_a_density_of_zero_is_the_massless_plant():
    """A [cable] table with density 0 builds and runs the massless plant, bit for bit."""
    base = cddr_mj.config("step", robot="suspended4", duration=0.3, controllers=("pi",), plants=("physics",),
                          video=False, figures=False, winch="intvelocity")
    zero = cddr_mj.config("step", robot="suspended4", duration=0.3, controllers=("pi",), plants=("physics",),
                          video=False, figures=False, winch="intvelocity", cable_density=0.0, cable_ea=2e5)
    assert not zero.physics.sag
    a, b = cddr_mj.simulate(base, "pi", "physics").record, cddr_mj.simulate(zero, "pi", "physics").record
    for name in ("position_dense", "tension_dense", "position", "command"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert b.rest_length_dense is None and b.cable_shape is None


def test_a_hold_comes_to_rest_and_the_record_has_both_ends():
    """suspended4 with the default damping (ζ 0.02) and segments (20), 0.05 kg/m, EA 2e4 N:
    hung where the catenaries hold home, a 2 s hold stays within 0.05 mm of home and at
    rest; the record carries the winch end's tension (the anchor's: the larger, by about the
    cable's weight over its vertical reach), the platform end's, the unstretched length and
    the shapes (anchor to attachment, sagging below the chord)."""
    cfg = cddr_mj.config("step", robot="suspended4", duration=2.0, controllers=("pi",), plants=("physics",),
                         video=False, figures=False, cable_density=0.05, cable_ea=2e4)
    assert cfg.physics.cable_segments == 20 and cfg.physics.cable_damping == 0.02
    pl = PhysicsPlant(cfg.physics, 0.01, 200)
    p = _hold(pl, 2.0)
    d = pl.dense()
    assert np.abs(p - pl.geo.home).max() < 0.05e-3
    assert np.ptp(d["position"][-50:], axis=0).max() < 0.02e-3
    t_w, t_p = d["tension"][-1], d["platform_tension"][-1]
    weight = 0.05 * 9.81 * d["rest_length"][-1]
    assert np.all(t_w > t_p) and np.allclose(t_w - t_p, weight * (1.0 / math.sqrt(3)), rtol=0.1)
    shape = d["cable_shape"]
    assert shape.shape[1:] == (4, 21, 3) and np.allclose(np.diff(d["t_shape"]), 0.01)
    assert np.allclose(shape[:, :, 0], pl.geo.A) and np.allclose(shape[-1, :, -1], pl.geo.attachment_points(p))
    mid = shape[-1, 0, 10]
    chord_mid = (shape[-1, 0, 0] + shape[-1, 0, -1]) / 2
    assert mid[2] < chord_mid[2] - 1e-4  # it sags


def test_the_cable_table_and_flags(tmp_path):
    """A robot file's [cable] table is read (density, ea, damping, segments); the flags
    override it; a bad table and a torque winch on a cable with mass without a drum inertia
    are refused in one line."""
    text = (ROOT / "models/robots/suspended4.toml").read_text()
    f = tmp_path / "heavy.toml"
    f.write_text(text + "\n[cable]\ndensity = 0.05\nea = 2.0e4\ndamping = 0.05\nsegments = 8\n")
    rob = load_robot(str(f))
    assert rob.cable == (0.05, 2.0e4, 0.05, 8, True)
    phys = PhysicsParams().resolve(RobotConfig(name=str(f)))
    assert (phys.cable_density, phys.cable_ea, phys.cable_damping, phys.cable_segments) == (0.05, 2e4, 0.05, 8)
    phys = PhysicsParams(cable_segments=12, cable_density=0.1).resolve(RobotConfig(name=str(f)))
    assert (phys.cable_density, phys.cable_segments) == (0.1, 12)
    assert phys.physics_substeps > PhysicsParams().resolve(RobotConfig(name="suspended4")).physics_substeps
    f.write_text(text + "\n[cable]\ndensity = 0.05\nea = 2.0e4\nsag = false\n")  # cited data, massless runs
    phys = PhysicsParams().resolve(RobotConfig(name=str(f)))
    assert (phys.cable_density, phys.cable_ea, phys.sag) == (0.0, 0.0, False)  # the massless config, as before
    phys = PhysicsParams(cable_density=0.05).resolve(RobotConfig(name=str(f)))
    assert (phys.cable_density, phys.cable_ea, phys.sag) == (0.05, 2e4, True)
    for bad, says in (("[cable]\ndensity = 0.05\n", "cable needs ea"), ("[cable]\ndensity = 0.05\nea = 1e4\nsag = 1\n",
                                                                        "cable sag is true or false"), ("[cable]\ndensity = 0.05\nea = 1e4\nlength = 2\n",
                                                                        "cable has no key 'length'"),
                      ("[cable]\ndensity = 0.05\nea = 1e4\nsegments = 1\n", "segments must be a whole number >= 2")):
        f.write_text(text + "\n" + bad)
        with pytest.raises(ConfigError, match=says):
            load_robot(str(f))
    with pytest.raises(ConfigError, match="turns a drum: give its drive's inertia"):
        PhysicsParams(winch="torque", cable_density=0.05, cable_ea=1e4).resolve(RobotConfig(name="suspended4"))


def test_a_run_with_cables_of_mass_writes_them(tmp_path, capsys):
    """`run step --cable-density --cable-ea --cable-segments` writes both ends' tensions, the
    unstretched lengths and the shapes into trajectories.npz, and its config the cables."""
    from cddr_mj.cli.run import main

    rc = main(["step", "--robot", "suspended4", "--plant", "physics", "--controllers", "pi", "--duration", "0.3",
               "--cable-density", "0.05", "--cable-ea", "2e4", "--cable-segments", "6", "--no-video", "--no-figures",
               "--out", str(tmp_path)])
    assert rc == 0, capsys.readouterr().err
    run = next(tmp_path.glob("step-*"))
    z = np.load(run / "trajectories.npz")
    assert z["physics__pi__cable_shape"].shape[1:] == (4, 7, 3)
    assert z["physics__pi__platform_tension_dense"].shape == z["physics__pi__tension_dense"].shape
    assert np.all(np.abs(z["physics__pi__rest_length_dense"][0] - 1.733) < 1e-3)  # hung at home
    loaded = cddr_mj.load_run(run)
    assert loaded.records["physics"]["pi"].cable_shape.shape[1:] == (4, 7, 3)


@pytest.mark.parametrize("flags, says", [
    (["--cable-density", "0.5", "--cable-ea", "1e5"], "cables of 0.5 kg/m cannot hold the pose [0.0, 0.0, 1.0]"),
    (["--cable-density", "0.01", "--cable-ea", "1e9"], "lower --cable-ea or --cable-segments"),
])
def test_cables_that_cannot_run_are_refused_before_the_run(tmp_path, capsys, flags, says):
    """Cables too heavy to hold home, or too stiff for the step this tool accepts: one line,
    exit 2, nothing written."""
    from cddr_mj.cli.run import main

    rc = main(["step", "--robot", "suspended4", "--plant", "physics", "--duration", "1", "--no-video",
               "--out", str(tmp_path), *flags])
    err = capsys.readouterr().err
    assert rc == 2 and says in err and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())


def test_the_largest_sag_and_its_figure(tmp_path):
    """plots.largest_sag: the kept shape farthest from its chord (a known answer), and a run
    with cables of mass draws cable_sag.png (its chain against the catenary)."""
    from types import SimpleNamespace

    from cddr_mj.outputs.plots import cable_sag, largest_sag
    from cddr_mj.core.figstyle import pyplot

    straight = np.array([[[0.0, 0, 0], [0.5, 0, 0], [1.0, 0, 0]]])
    bent = np.array([[[0.0, 0, 0], [0.5, 0, -0.1], [1.0, 0, 0]]])
    k, off = largest_sag(SimpleNamespace(cable_shape=np.stack([straight, bent, straight * 0.5])))
    assert k == 1 and np.allclose(off, [0.1])
    cfg = cddr_mj.config("step", robot="suspended4", duration=0.2, controllers=("pi",), plants=("physics",),
                         video=False, cable_density=0.05, cable_ea=2e4, cable_segments=6)
    res = cddr_mj.run(cfg)
    path = cable_sag(res, tmp_path, pyplot())
    assert path.name == "cable_sag.png" and path.stat().st_size > 10_000


def _drum_plant(T: float, **kw) -> PhysicsPlant:
    """suspended4 on torque winches (drum 0.05 kg at the cable), 0.05 kg/m cables, EA 2e5 N,
    10 segments, commanded in tension."""
    cable = dict(winch="torque", winch_armature=0.05, cable_density=0.05, cable_ea=2e5, cable_segments=10,
                 pretension=1.0, **kw)
    pl = _plant("suspended4", T, **cable)
    pl.set_input("tensions")
    return pl


def test_a_torque_winch_reels_a_cable_with_mass_and_keeps_its_segments_even():
    """Torque winches on cables with mass (mjcf.add_cables with drums): pulling each winch
    end's hung tension holds the platform (it drifts as a force-driven platform does, the
    chain settling O(1/N²) off the catenary: under 1 % of g); pulling cable 1 harder
    reels it in (48 mm), and the re-meshing keeps its segments past the first within 0.5 % of
    L0/N (the first within 5 %: it gives what the others lag); the recorded
    unstretched length is the activations' sum less the spool's run, and no tension pushes."""
    T = 0.5
    pl = _drum_plant(T)
    p0 = np.asarray(pl.geo.home, dtype=float)
    pl.reset(p0)
    pulls = pl._hung_anchor.copy()
    for _ in range(int(round(T / 0.01))):
        p = pl.hold(pulls)
    assert 2 * np.abs(p - p0).max() / T ** 2 < 0.01 * 9.81  # (measured: 0.45 % of g, 5.5 mm in 0.5 s)
    d = pl.dense()
    assert np.abs(d["tension"][-1] / pulls - 1).max() < 0.01
    L_start = d["rest_length"][0].copy()
    pl = _drum_plant(T)
    pl.reset(p0)
    more = pulls.copy()
    more[0] += 0.5
    for _ in range(int(round(T / 0.01))):
        pl.hold(more)
    d = pl.dense()
    assert d["rest_length"][-1][0] < L_start[0] - 1e-3  # reeled in
    assert (d["tension"] >= 0).all() and (d["platform_tension"] >= 0).all()
    m, st = pl.model, pl.data
    mujoco.mj_setState(m, st, pl._state0[0], pl._spec)
    N, n = pl.segments, pl.n
    a = np.array(st.act[: n * N]).reshape(N, n)
    u = np.array([st.qpos[m.joint(f"drum_{i}").qposadr[0]] for i in range(1, n + 1)])
    L0 = a.sum(axis=0) - pl._spool_run - u
    assert np.allclose(L0, d["rest_length"][-1], rtol=0, atol=1e-12)
    assert np.abs(a[1:] / (L0 / N) - 1).max() < 0.005
    # the first segment gives what the others lag (REMESH_TIME): measured 4.2 % after reeling 48 mm
    assert np.abs((a[0] - pl._spool_run - u) / (L0 / N) - 1).max() < 0.05


@pytest.mark.slow
def test_ctc_with_the_catenary_model_carries_the_cables_weight(tmp_path):
    """ctc on suspended4's torque winches (drum 0.05 kg), 0.05 kg/m cables, a 2 s quintic
    step: its straight model lets the cables' weight pull the platform down (measured:
    5.0 mm RMS in z); `ctc.cable_model=catenary` pulls each winch end's tension for the
    sagging cables (measured: 0.093 mm)."""
    import dataclasses as dc

    def rms(model):
        cfg = cddr_mj.config("step", robot="suspended4", profile="quintic", duration=2.0, controllers=("ctc",),
                             plants=("physics",), winch="torque", winch_armature=0.05, cable_density=0.05,
                             cable_ea=2e5, cable_segments=10, video=False, figures=False)
        cfg = dc.replace(cfg, controller_params={"ctc": dc.replace(cfg.controller_params["ctc"], cable_model=model)})
        r = cddr_mj.simulate(cfg, "ctc", "physics").record
        return np.sqrt(np.mean(r.error ** 2, axis=0)), r

    straight, _ = rms("straight")
    cat, r = rms("catenary")
    assert straight[2] > 3e-3
    assert cat[2] < 0.2e-3 and cat[2] < straight[2] / 20
    assert r.infeasible_samples == 0


def test_the_catenary_model_needs_cables_with_mass():
    """ctc.cable_model=catenary on massless cables is refused in one line."""
    import dataclasses as dc

    cfg = cddr_mj.config("step", robot="suspended4", profile="quintic", duration=0.2, controllers=("ctc",),
                         plants=("physics",), winch="torque", winch_armature=0.05, video=False, figures=False)
    with pytest.raises(ConfigError, match="cable_model=catenary needs cables with mass"):
        dc.replace(cfg, controller_params={"ctc": dc.replace(cfg.controller_params["ctc"], cable_model="catenary")})


def test_a_cable_may_carry_its_own_density_and_ea(tmp_path):
    """A [[cables]] entry's density and ea override the [cable] table's for that cable: its
    nodes weigh μ_i l_s, its segments pull EA_i/l_s, and the unequal cables hang the platform
    at home (sag.hold keeps the straight distribution's null-space choice: re-distributing
    over the end tangents alone split these tensions apart, cable 2 at 0.19 N); the flags set
    every cable alike; an override without the table is refused in one line."""
    text = (ROOT / "models/robots/suspended4.toml").read_text()
    i = text.index("[[cables]]")
    j = text.index("\n", text.index("anchor", i))
    f = tmp_path / "own.toml"
    f.write_text(text[: j + 1] + "density = 0.052\nea = 4.0e4\n" + text[j + 1 :]
                 + "\n[cable]\ndensity = 0.05\nea = 2.0e4\nsegments = 10\n")
    phys = PhysicsParams(pretension=1.0).resolve(RobotConfig(name=str(f)))
    assert np.array_equal(phys.densities, [0.052, 0.05, 0.05, 0.05]) and np.array_equal(phys.eas, [4e4, 2e4, 2e4, 2e4])
    pl = PhysicsPlant(phys, 0.01, 30)
    m, N = pl.model, pl.segments
    st = phys.hung(pl.geo.home)
    for i in (1, 2):
        seg = st.L0[i - 1] / N
        assert math.isclose(float(m.body(f"node_{i}_1").mass[0]), phys.densities[i - 1] * seg, rel_tol=1e-12)
        assert math.isclose(m.actuator_gainprm[m.actuator(f"winch_{i}_2").id, 0], phys.eas[i - 1] / seg, rel_tol=1e-12)
    assert np.abs(sag.residual(pl.geo, np.asarray(pl.geo.home, dtype=float), st.L0, phys.densities * 9.81,
                               phys.eas)).max() < 1e-6
    p0 = np.asarray(pl.geo.home, dtype=float)
    p = _hold(pl, 0.3)
    assert np.abs(p - p0).max() < 0.05e-3
    flat = PhysicsParams(pretension=1.0, cable_density=0.05).resolve(RobotConfig(name=str(f)))
    assert flat.cable_per == () and np.array_equal(flat.densities, [0.05] * 4)
    f.write_text(text[: j + 1] + "density = 0.052\n" + text[j + 1 :])
    with pytest.raises(ConfigError, match="overrides the \\[cable\\] table's: give the table"):
        load_robot(str(f))
