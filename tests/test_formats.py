"""The field's robot files as they are: small CASPR and WireX files written here (their
formats, our numbers), read into robots, refused where they hold what we do not model,
converted to our TOML and back, and run through --robot."""

import json
import math

import numpy as np
import pytest

import cddr_mj
from cddr_mj.core.errors import ConfigError
from cddr_mj.model import formats
from cddr_mj.model.robot import load_robot, rotvec_to_matrix

BODIES = """<?xml version="1.0" encoding="utf-8"?>
<bodies_system>
  <links display_range="-1 1 -1 1 -1 1" view_angle="0 90">
    <link_rigid num="1" name="Link 1">
      <joint type="{joint}" q_initial="{q0}" q_min="{qmin}" q_max="{qmax}"/>
      <physical>
        <mass>2.5</mass>
        <com_location>{com}</com_location>
        <end_location>0.0 0.0 0.0</end_location>
        <inertia ref="com">
          <Ixx>{ixx}</Ixx><Iyy>{iyy}</Iyy><Izz>{izz}</Izz><Ixy>{ixy}</Ixy><Ixz>0.0</Ixz><Iyz>0.0</Iyz>
        </inertia>
      </physical>
      <parent><num>0</num><location>0.0 0.0 0.0</location></parent>
    </link_rigid>{extra_link}
  </links>
</bodies_system>
"""


def _cable(name, ref, a, b, fmin=1.0, fmax=40.0, tag="cable_ideal"):
    return (f'<{tag} name="{name}" attachment_reference="{ref}"><properties><force_min>{fmin}</force_min>'
            f"<force_max>{fmax}</force_max></properties><attachments>"
            f"<attachment><link>0</link><location>{a}</location></attachment>"
            f"<attachment><link>1</link><location>{b}</location></attachment></attachments></{tag}>")


def _caspr(tmp_path, joint="PLANAR_XY", ref="com", sets=None, extra_link="", com="0.02 -0.01 0.0", q0="0.1 0 0.2",
           ixy="0.0"):
    d = tmp_path / "MINI"
    d.mkdir(exist_ok=True)
    planar = joint == "PLANAR_XY"
    (d / "MINI_bodies.xml").write_text(BODIES.format(
        joint=joint, q0=q0, qmin="-1 -1 -3.1416" if planar else "-1 -1 0 -3 -3 -3",
        qmax="1 1 3.1416" if planar else "1 1 2 3 3 3", com=com, ixx="0.0" if planar else "0.3",
        iyy="0.0" if planar else "0.4", izz="0.05" if planar else "0.5", ixy=ixy, extra_link=extra_link))
    if sets is None:
        anchors = [(-1, -1), (-1, 1), (1, -1), (1, 1)]
        cab = "".join(_cable(f"cable {i + 1}", ref, f"{x} {y} 0.0", f"{0.1 * x} 0.0 0.0")
                      for i, (x, y) in enumerate(anchors))
        sets = {"original": cab}
    body = "".join(f'<cable_set id="{k}">{v}</cable_set>' for k, v in sets.items())
    (d / "MINI_cables.xml").write_text(f'<?xml version="1.0"?><cables default_cable_set="{next(iter(sets))}">{body}'
                                       "</cables>")
    return d


def test_a_caspr_planar_model_maps_its_frames_exactly(tmp_path):
    """attachment_reference="com": attachments at the centre of mass plus their location;
    com_location becomes com; q_initial the home; q_min/q_max the bounds; force limits the band."""
    d = _caspr(tmp_path)
    rob = load_robot(f"caspr:{d}")
    assert rob.motion == "planar_rigid" and rob.mass == 2.5 and rob.inertia == (0.05,)
    assert rob.com == (0.02, -0.01, 0.0) and rob.home == (0.1, 0.0, 0.2)
    np.testing.assert_allclose(rob.B[0], (-0.1 + 0.02, -0.01, 0.0))  # (-0.1, 0, 0) from the centre of mass
    assert (rob.t_min, rob.t_max) == (1.0, 40.0) and rob.bounds == ((-1.0, -1.0), (1.0, 1.0))
    (tmp_path / "j").mkdir()
    joint = load_robot(f"caspr:{_caspr(tmp_path / 'j', ref='joint')}")
    np.testing.assert_allclose(joint.B[0], (-0.1, 0.0, 0.0))  # in the joint frame as written


def test_caspr_euler_xyz_angles_become_our_rotation_vector(tmp_path):
    """q_initial (x, y, z, a, b, c) with R = Rx(a) Ry(b) Rz(c): the home's rotation vector is
    that R, and the products of inertia come along."""
    d = _caspr(tmp_path, joint="SPATIAL_EULER_XYZ", q0="0 0 1.0 0.1 -0.2 0.3", com="0 0 0", ixy="0.01",
               sets={"original": "".join(_cable(f"c{i}", "joint", f"{x} {y} {z}", f"{-y / 10} {x / 10} {(z - 1) / 10}")
                                         for i, (x, y, z) in enumerate(
                                             [(-1, -1, 2), (1, -1, 2), (1, 1, 2), (-1, 1, 2), (-1, -1, 0), (1, -1, 0),
                                              (1, 1, 0), (-1, 1, 0)]))})
    rob = load_robot(f"caspr:{d}")
    a, b, c = 0.1, -0.2, 0.3
    Rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    Ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    Rz = np.array([[math.cos(c), -math.sin(c), 0], [math.sin(c), math.cos(c), 0], [0, 0, 1]])
    np.testing.assert_allclose(rotvec_to_matrix(rob.home[3:]), Rx @ Ry @ Rz, atol=1e-12)
    assert rob.inertia == (0.3, 0.4, 0.5, 0.01, 0.0, 0.0) and rob.gravity == (0.0, 0.0, -9.81)


@pytest.mark.parametrize("kw, words", [
    (dict(sets={"springs": _cable("s", "com", "-1 -1 0", "0 0 0", tag="cable_linear_spring")}),
     "springs, muscles and pulleys are not cables"),
    (dict(extra_link='<link_rigid num="2" name="L2"><joint type="PLANAR_XY" q_initial="0 0 0" q_min="0 0 0" '
                     'q_max="0 0 0"/></link_rigid>'), "2 links; only single-body models"),
    (dict(joint="S_EULER_XYZ"), "joint type 'S_EULER_XYZ' is not modelled"),
    (dict(sets={"pulley": _cable("p", "com", "-1 -1 0", "0 0 0").replace(
        "</attachments>", "<attachment><link>1</link><location>0 0 0</location></attachment></attachments>")}),
     "has 3 attachments: pulleys between two attachments are not modelled"),
])
def test_what_caspr_holds_and_we_do_not_model_is_refused_by_name(tmp_path, capsys, kw, words):
    from cddr_mj.cli.run import main

    d = _caspr(tmp_path, **kw)
    with pytest.raises(ConfigError, match=words):
        load_robot(f"caspr:{d}")
    assert main(["step", "--robot", f"caspr:{d}", "--no-video", "--out", str(tmp_path / "runs")]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1


def test_a_caspr_cable_set_is_chosen_by_name(tmp_path):
    four = "".join(_cable(f"c{i}", "com", f"{x} {y} 0", f"{0.1 * x} 0 0", fmax=fm) for i, ((x, y), fm) in
                   enumerate(zip([(-1, -1), (-1, 1), (1, -1), (1, 1)], (40, 40, 40, 40))))
    strong = four.replace("<force_max>40", "<force_max>90")
    d = _caspr(tmp_path, sets={"original": four, "strong": strong})
    assert load_robot(f"caspr:{d}").t_max == 40.0 and load_robot(f"caspr:{d}#strong").t_max == 90.0
    with pytest.raises(ConfigError, match="no cable set 'weak'"):
        load_robot(f"caspr:{d}#weak")


WCRFX = """<models version="0.31">
  <robot name="Mini" author="us" motionpattern="3R3T">
    <geometry>{chains}</geometry>
    <platform name="p" mass="{mass}">
      <inertiatensor {inertia} />
      <centerofgravity x="0.0" y="0.01" z="0.02" />
    </platform>
  </robot>
  <cable name="c" minimum_load="{fmin}" />
  <winch name="W">
    <cable f_max="300.0" />
    <motor inertia="0.002" gear_ratio="4.0" />
    <drum r_drum="0.04" dfriction="0.001" sfriction="0.05" />
  </winch>
</models>
"""


def _wirex(tmp_path, inertia='Ixx="0.3" Iyx="0" Izx="0" Ixy="0" Iyy="0.4" Izy="0" Ixz="0" Iyz="0" Izz="0.5"', mass=3.0,
           fmin=5.0, pattern="3R3T"):
    chains = "".join(f'<chain id="{i}" winchtype="W"><base x="{x}" y="{y}" z="{z}" />'
                     f'<platform x="{-y / 10}" y="{x / 10}" z="{(z - 1) / 10}" /></chain>'
                     for i, (x, y, z) in enumerate([(-1, -1, 2), (1, -1, 2), (1, 1, 2), (-1, 1, 2), (-1, -1, 0),
                                                    (1, -1, 0), (1, 1, 0), (-1, 1, 0)], start=1))
    f = tmp_path / "Mini.wcrfx"
    f.write_text(WCRFX.format(chains=chains, inertia=inertia, mass=mass, fmin=fmin).replace('"3R3T"', f'"{pattern}"'))
    return f


def test_a_wirex_file_maps_its_platform_winch_and_band(tmp_path):
    rob = load_robot(f"wirex:{_wirex(tmp_path)}")
    assert rob.motion == "spatial_rigid" and rob.n == 8 and rob.mass == 3.0
    assert rob.inertia == (0.3, 0.4, 0.5) and rob.com == (0.0, 0.01, 0.02)
    assert (rob.t_min, rob.t_max) == (5.0, 300.0)
    assert rob.winch == (0.002, 4.0, 0.04, 0.001, 0.05)
    A, D, F = rob.drive  # J (G/r)², b (G/r)², c G/r with G/r = 100
    assert A == pytest.approx(20.0) and D == pytest.approx(10.0) and F == pytest.approx(5.0)
    np.testing.assert_allclose(rob.A[0], (-1, -1, 2)) and np.testing.assert_allclose(rob.B[0], (0.1, -0.1, 0.1))


def test_wirex_keeps_its_default_inertia_unless_all_nine_are_given(tmp_path):
    """WireLib reads the tensor only when all nine entries are there; else diag(2, 3, 4) stays
    (IPAnema's file gives Ixx alone), and the file says so in `unmapped`."""
    d = formats.read_wirex(str(_wirex(tmp_path, inertia='Ixx="14"')))
    assert d["inertia"] == [2.0, 3.0, 4.0] and any("incomplete" in u for u in d["unmapped"])
    with pytest.raises(ConfigError, match="motion pattern '2R3T' is not modelled"):
        load_robot(f"wirex:{_wirex(tmp_path, pattern='2R3T')}")


def test_convert_writes_our_toml_that_reads_back_as_the_same_robot(tmp_path, capsys):
    from cddr_mj.cli.robots import main

    for spec, out in ((f"caspr:{_caspr(tmp_path)}", tmp_path / "mini.toml"),
                      (f"wirex:{_wirex(tmp_path)}", tmp_path / "miniw.toml")):
        assert main(["convert", spec, "--out", str(out)]) == 0
        a, b = load_robot(spec), load_robot(str(out))
        for f in ("motion", "mass", "inertia", "com", "gravity", "t_min", "t_max", "home", "bounds", "anchors",
                  "attachments", "winch"):
            assert getattr(a, f) == getattr(b, f), f
        assert "source = " in out.read_text()
    assert main(["convert", "kntu", "--out", str(tmp_path / "x.toml")]) == 2
    assert main(["list"]) == 0 and "| kntu | planar_rigid | 4 |" in capsys.readouterr().out


def test_a_run_on_a_foreign_file_keeps_our_toml_of_it(tmp_path):
    d = _caspr(tmp_path)
    cfg = cddr_mj.config("step", robot=f"caspr:{d}", duration=0.5, controllers=("pi",), video=False, figures=False,
                         target=(0.15, 0.05, 0.2))
    path = cddr_mj.run(cfg).save(tmp_path / "runs")
    rec = json.loads((path / "config.json").read_text())
    assert rec["robot_file"]["copy"] == "robot/MINI.toml" and rec["robot_file"]["given"] == f"caspr:{d}"
    (d / "MINI_bodies.xml").unlink()  # the run reads its copy, not the files
    again = cddr_mj.load_run(path)
    assert again.config.robot.geometry.com == (0.02, -0.01, 0.0)


def test_a_file_whose_band_starts_at_zero_still_holds_its_weight_with_the_closed_form(tmp_path):
    """CASPR's force_min 0 (most of its files): the band is [0, t_max] as written, and the
    platform hanging under gravity still gets its distribution; at rest its cables carry
    the closed-form statics of the file. An explicit --pretension 0 stays untensioned."""
    from cddr_mj.model.tension import closed_form
    from cddr_mj.sim.simulation import simulate

    # the shape of IPAnema 1 (anchors on a 4 x 3 x 2 m box, attachments on a small square), our numbers
    cab = "".join(_cable(f"c{i}", "joint", f"{2 * x} {1.5 * y} {z}", f"{0.05 * x} {0.05 * y} 0.0", fmin=0.0, fmax=300.0)
                  for i, (x, y, z) in enumerate([(-1, 1, 2), (1, 1, 2), (1, -1, 2), (-1, -1, 2), (-1, 1, 0),
                                                 (1, 1, 0), (1, -1, 0), (-1, -1, 0)]))
    d = _caspr(tmp_path, joint="SPATIAL_EULER_XYZ", q0="0 0 1.0 0 0 0", com="0 0 0", sets={"original": cab})
    spec = f"caspr:{d}"
    cfg = cddr_mj.config("step", robot=spec, target=(0.0, 0.0, 1.0, 0.0, 0.0, 0.0), duration=0.5, controllers=("pi",),
                         plants=("physics",), video=False, figures=False)
    assert cfg.physics.pretension == 0.0 and cfg.physics.taut
    r = simulate(cfg, "pi", "physics")
    geo = cfg.robot.geometry
    home = np.asarray(geo.home, dtype=float)
    want = closed_form(geo.structure_matrix(home), geo.gravity_wrench(home), 0.0, 300.0)
    np.testing.assert_allclose(r.tension_dense[-1], want, rtol=1e-6)
    assert np.abs(r.position_dense[-1] - home).max() < 1e-6
    loose = cddr_mj.config("step", robot=spec, pretension=0.0, duration=0.5, controllers=("pi",), plants=("physics",))
    assert not loose.physics.taut


TRAJ = """<?xml version="1.0" encoding="utf-8"?>
<trajectories>
  <joint_trajectories>
    <linear_spline_trajectory id="lin" time_definition="absolute" time_step="0.05">
      <points><point><q>0.0 0.1 0.0</q></point><point time="2.0"><q>0.2 -0.1 0.4</q></point></points>
    </linear_spline_trajectory>
    <cubic_spline_trajectory id="cub" time_definition="relative" time_step="0.05">
      <points>
        <point><q>0.0 0.0 0.0</q><q_dot>0.0 0.0 0.0</q_dot></point>
        <point time="2.0"><q>0.2 0.1 0.3</q><q_dot>0.0 0.0 0.0</q_dot></point>
      </points>
    </cubic_spline_trajectory>
    <quintic_spline_trajectory id="quin" time_definition="relative" time_step="0.01">
      <points>
        <point><q>0.0 0.0 0.0</q><q_dot>0.0 0.0 0.0</q_dot><q_ddot>0.0 0.0 0.0</q_ddot></point>
        <point time="1.0"><q>0.1 0.0 0.2</q><q_dot>0.0 0.0 0.0</q_dot><q_ddot>0.0 0.0 0.0</q_ddot></point>
        <point time="1.0"><q>0.1 -0.1 0.2</q><q_dot>0.0 0.0 0.0</q_dot><q_ddot>0.0 0.0 0.0</q_ddot></point>
      </points>
    </quintic_spline_trajectory>
    <cubic_spline_average_velocity_trajectory id="avg" time_definition="absolute" time_step="0.01">
      <points>
        <point><q>0.0 0.0 0.0</q><q_dot>0.0 0.0 0.0</q_dot></point>
        <point time="1.0"><q>0.1 0.1 0.0</q></point>
        <point time="3.0"><q>0.5 0.0 0.0</q><q_dot>0.0 0.0 0.0</q_dot></point>
      </points>
    </cubic_spline_average_velocity_trajectory>
    <quintic_spline_trajectory id="roll" time_definition="relative" time_step="0.01">
      <points>
        <point><q>0.0 0.0 1.0 0.0 0.0 0.0</q><q_dot>0 0 0 0 0 0</q_dot><q_ddot>0 0 0 0 0 0</q_ddot></point>
        <point time="1.0"><q>0.0 0.0 1.0 0.3 0.2 -0.1</q><q_dot>0 0 0 0 0 0</q_dot><q_ddot>0 0 0 0 0 0</q_ddot></point>
      </points>
    </quintic_spline_trajectory>
    <parabolic_blend_trajectory id="blend" time_definition="absolute" time_step="0.01">
      <points><point><q>0 0 0</q></point><point time="1.0"><q>0.1 0 0</q></point></points>
    </parabolic_blend_trajectory>
  </joint_trajectories>
</trajectories>
"""


def _timed(tmp_path, tid):
    from cddr_mj.control.references import TimedPoints, TimedPointsParams

    f = tmp_path / "MINI_trajectories.xml"
    f.write_text(TRAJ)
    return TimedPoints(TimedPointsParams(file=f"{f}#{tid}"), 10.0)


def test_caspr_trajectories_give_q_and_its_rates_as_the_file_defines_them(tmp_path):
    """Each spline kind at times of known value: linear (straight, constant rate), cubic
    (3s² − 2s³ rest to rest), quintic (10s³ − 15s⁴ + 6s⁵, two relative segments), the cubic
    of average velocities (an interior knot's rate the mean of its two slopes, 0 where they
    differ in sign); every end held at rest."""
    lin = _timed(tmp_path, "lin")
    p, v = lin(np.array([1.0, 3.0]))
    np.testing.assert_allclose(p, [[0.1, 0.0, 0.2], [0.2, -0.1, 0.4]], atol=1e-15)
    np.testing.assert_allclose(v, [[0.1, -0.1, 0.2], [0.0, 0.0, 0.0]], atol=1e-15)
    cub = _timed(tmp_path, "cub")
    s = 0.25
    np.testing.assert_allclose(cub(np.array([0.5]))[0][0], np.array([0.2, 0.1, 0.3]) * (3 * s ** 2 - 2 * s ** 3),
                               atol=1e-15)
    np.testing.assert_allclose(cub.acceleration(np.array([0.0]))[0], np.array([0.2, 0.1, 0.3]) * 6 / 4, atol=1e-14)
    quin = _timed(tmp_path, "quin")
    s = 0.3
    blend = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    np.testing.assert_allclose(quin(np.array([0.3]))[0][0], np.array([0.1, 0.0, 0.2]) * blend, atol=1e-15)
    np.testing.assert_allclose(quin(np.array([1.3]))[0][0], [0.1, -0.1 * blend, 0.2], atol=1e-15)  # relative times
    avg = _timed(tmp_path, "avg")
    # interior knot at t = 1: slopes (0.1, 0.1, 0) then (0.2, -0.05, 0): x averages, y changes sign
    np.testing.assert_allclose(avg(np.array([1.0]))[1][0], [0.15, 0.0, 0.0], atol=1e-14)
    np.testing.assert_allclose(avg(np.array([1.0, 3.0, 4.0]))[0], [[0.1, 0.1, 0.0], [0.5, 0.0, 0.0], [0.5, 0, 0]],
                               atol=1e-15)


def test_a_caspr_euler_trajectory_becomes_our_rotation_vector_with_its_rates(tmp_path):
    """Six coordinates: the angles as our rotation vector (equal to converting each sample),
    the rate whose ω is the Euler angles' (rotvec_omega), and the acceleration the derivative
    of that rate (a central difference of its own, checked against one of the poses)."""
    from cddr_mj.model.rotations import euler_xyz_matrix, euler_xyz_omega, rotvec_omega

    roll = _timed(tmp_path, "roll")
    t = np.array([0.2, 0.5, 0.8])
    pose, rate = roll(t)
    acc = roll.acceleration(t)
    s = t / 1.0
    blend = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    dblend = 30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4
    ang = np.outer(blend, [0.3, 0.2, -0.1])
    for k in range(3):
        np.testing.assert_allclose(pose[k, 3:], formats.euler_xyz_to_rotvec(*ang[k]), atol=1e-14)
        R = rotvec_to_matrix(pose[k, 3:])
        np.testing.assert_allclose(R, euler_xyz_matrix(ang[k]), atol=1e-14)
        w = euler_xyz_omega(ang[k], np.array([0.3, 0.2, -0.1]) * dblend[k])
        np.testing.assert_allclose(rotvec_omega(pose[k, 3:], rate[k, 3:]), w, atol=1e-12)
    np.testing.assert_allclose(pose[:, :3], [[0.0, 0.0, 1.0]] * 3, atol=0)
    h = 1e-4
    fd = (roll(t + h)[1] - roll(t - h)[1]) / (2 * h)
    np.testing.assert_allclose(acc, fd, atol=1e-6)


@pytest.mark.parametrize("spec, words", [
    ("#nope", "no trajectory 'nope'; the file has lin, cub, quin, avg, roll, blend"),
    ("#blend", "a parabolic_blend_trajectory is not read"),
    ("", "name the trajectory, FILE.xml#ID"),
])
def test_a_caspr_trajectory_we_do_not_read_is_refused_in_one_line(tmp_path, capsys, spec, words):
    from cddr_mj.cli.run import main

    f = tmp_path / "MINI_trajectories.xml"
    f.write_text(TRAJ)
    assert main(["timed", "--robot", "kntu", "--reference-file", f"{f}{spec}", "--no-video", "--quiet",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err


def test_ctc_follows_a_caspr_trajectory_from_its_first_point(tmp_path):
    """timed --reference-file FILE.xml#ID on kntu: the run starts at the trajectory's first
    point (CASPR's q at t = 0), and ctc on torque winches follows the quintic within 0.05 mm
    and 0.1 mrad RMS, taut."""
    f = tmp_path / "MINI_trajectories.xml"
    f.write_text(TRAJ)
    cfg = cddr_mj.config("timed", robot="kntu", file=f"{f}#quin", controllers=("ctc",), plants=("physics",),
                         winch="torque", duration=2.5, video=False, figures=False)
    assert cfg.scenario.start == (0.0, 0.0, 0.0)
    tr = cddr_mj.run(cfg).records["physics"]["ctc"]
    late = tr.t_dense > 0.0
    e = tr.error_dense[late]
    rms = np.sqrt(np.mean(e ** 2, axis=0))
    assert rms[0] < 5e-5 and rms[1] < 5e-5 and rms[2] < 1e-4, rms
    assert tr.tension_dense.min() >= cfg.physics.pretension - 1e-6
