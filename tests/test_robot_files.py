"""A robot file's every refusal by its exact line, what a file may leave out and what it gets
for it, the thresholds of the geometry checks on both sides, and the robot maths of a batch
of poses row by row: the cases that mutation testing of model/robot.py found untested."""

import copy
import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest

from cddr_mj.core.errors import ConfigError
from cddr_mj.model.robot import (Drive, Robot, _from_dict, copy_robot_file, default_bounds, field_library,
                                 foreign_stamp, inertia_tensor, library, load_robot, pose_error, robot_of_copy)

TRI = {"motion": "planar_point", "mass": 0.1,
       "cables": [{"anchor": [0.0, 0.5, 0.0]}, {"anchor": [-0.4, -0.25, 0.0]}, {"anchor": [0.4, -0.25, 0.0]}]}
BOX = {"motion": "planar_rigid", "mass": 1.0, "inertia": [0.01],
       "cables": [{"anchor": [-1, 1], "attachment": [0.1, 0.1]}, {"anchor": [1, 1], "attachment": [0.1, -0.1]},
                  {"anchor": [1, -1], "attachment": [-0.1, -0.1]}, {"anchor": [-1, -1], "attachment": [-0.1, 0.1]}]}
CORNERS = [(sx, sy, sz) for sz in (0.0, 2.0) for sy in (-1.0, 1.0) for sx in (-1.0, 1.0)]
CUBE = {"motion": "spatial_rigid", "mass": 2.0, "inertia": [0.1, 0.1, 0.1], "gravity": [0, 0, -9.81],
        "cables": [{"anchor": [x, y, z], "attachment": [0.1 * y, -0.1 * x, 0.1 * (z - 1)]} for x, y, z in CORNERS]}
TET = {"motion": "spatial_point", "mass": 0.5,
       "cables": [{"anchor": [1, 0, 0]}, {"anchor": [-0.5, 0.8, 0]}, {"anchor": [-0.5, -0.8, 0]}, {"anchor": [0, 0, 1.5]}]}


def w(base, **keys):
    """A copy of `base` with keys set (... removes one)."""
    d = copy.deepcopy(base)
    for k, v in keys.items():
        if v is ...:
            d.pop(k)
        else:
            d[k] = v
    return d


def cab(base, i, **keys):
    """A copy of `base` with cable i's keys set (... removes one)."""
    d = copy.deepcopy(base)
    for k, v in keys.items():
        if v is ...:
            d["cables"][i].pop(k)
        else:
            d["cables"][i][k] = v
    return d


REFUSED = [
    ("notdict", [],
     'expected a table of keys'),
    ("unknown", w(TRI, colour=1),
     "unknown key 'colour'; keys are bounds, cable, cables, com, gravity, home, inertia, kv, mass, motion, name, scenarios, source, t_max, t_min, unmapped, winch"),
    ("motion", w(TRI, motion="planar"),
     "motion must be one of planar_point, planar_rigid, spatial_point, spatial_rigid, got 'planar'"),
    ("mass-", w(TRI, mass=-1),
     'mass must be > 0, got -1'),
    ("mass0", w(TRI, mass=0),
     'mass must be > 0, got 0'),
    ("massx", w(TRI, mass="x"),
     "mass must be a finite number, got 'x'"),
    ("inertia-missing", w(BOX, inertia=...),
     'inertia must be a list of 1 number, got None'),
    ("inertia0", w(BOX, inertia=[0.0]),
     'inertia must be > 0, got 0.0'),
    ("inertia-len", w(CUBE, inertia=[1.0, 1.0]),
     'inertia must be a list of 3 or 6 numbers, got [1.0, 1.0]'),
    ("inertia-neg", w(CUBE, inertia=[-1.0, 1.0, 1.0]),
     'inertia must be > 0, got -1.0'),
    ("inertia-point", w(TRI, inertia=[1.0]),
     'inertia: a point mass has none; remove it or choose a rigid motion'),
    ("triangle", w(CUBE, inertia=[1.0, 1.0, 2.5]),
     "inertia [1.0, 1.0, 2.5] is not a rigid body's: Izz (2.5) exceeds the sum of the other two (2; the triangle inequality of principal moments)"),
    ("triangle-x", w(CUBE, inertia=[2.5, 1.0, 1.0]),
     "inertia [2.5, 1.0, 1.0] is not a rigid body's: Ixx (2.5) exceeds the sum of the other two (2; the triangle inequality of principal moments)"),
    ("triangle-y", w(CUBE, inertia=[1.0, 2.5, 1.0]),
     "inertia [1.0, 2.5, 1.0] is not a rigid body's: Iyy (2.5) exceeds the sum of the other two (2; the triangle inequality of principal moments)"),
    ("notpd", w(CUBE, inertia=[1.0, 1.0, 1.0, 2.0, 0.0, 0.0]),
     'inertia [1.0, 1.0, 1.0, 2.0, 0.0, 0.0] is not positive definite (principal moments -1, 1, 3)'),
    ("com-point", w(TRI, com=[0.0, 0.0]),
     'com: a point mass is its centre of mass; remove it or choose a rigid motion'),
    ("com-z", w(BOX, com=[0.0, 0.0, 0.1]),
     "com: a planar platform's centre of mass lies in the x-y plane (z = 0)"),
    ("com-len", w(BOX, com=[0.0]),
     'com must be a list of 2 or 3 numbers, got [0.0]'),
    ("com-len3", w(CUBE, com=[0.0, 0.0]),
     'com must be a list of 3 numbers, got [0.0, 0.0]'),
    ("gravity-z", w(TRI, gravity=[0.0, 0.0, -9.81]),
     'gravity: a planar robot moves in the x-y plane; its gravity has no z'),
    ("gravity-len", w(TRI, gravity=[0.0, -9.81]),
     'gravity must be a list of 3 numbers, got [0.0, -9.81]'),
    ("tmin-", w(TRI, t_min=-1),
     't_min must be >= 0, got -1'),
    ("tmax0", w(TRI, t_max=0),
     't_max must be > 0, got 0'),
    ("tmin=tmax", w(TRI, t_min=5, t_max=5),
     't_min (5 N) must be below t_max (5 N)'),
    ("tmin>tmax", w(TRI, t_min=60),
     't_min (60 N) must be below t_max (50 N)'),
    ("kv0", w(TRI, kv=0),
     'kv must be > 0, got 0'),
    ("kvx", w(TRI, kv="x"),
     "kv must be a finite number, got 'x'"),
    ("cables-missing", w(TRI, cables=...),
     'cables: needs [[cables]] tables, each with an anchor'),
    ("cables-empty", w(TRI, cables=[]),
     'cables: needs [[cables]] tables, each with an anchor'),
    ("cables-notdict", w(TRI, cables=[1, 2, 3]),
     'cables: needs [[cables]] tables, each with an anchor'),
    ("cable-extra", cab(TRI, 1, colour="red"),
     "cable 2 has unknown key 'colour' (anchor, attachment, pulley, density, ea)"),
    ("anchor-missing", cab(TRI, 2, anchor=...),
     'cable 3 anchor must be a list of 2 or 3 numbers, got None'),
    ("anchor-2-spatial", cab(TET, 1, anchor=[1.0, 2.0]),
     'cable 2 anchor must be a list of 3 numbers, got [1.0, 2.0]'),
    ("anchor-nan", cab(TRI, 0, anchor=[0.0, float("nan")]),
     'cable 1 anchor must be a finite number, got nan'),
    ("attach-2-spatial", cab(CUBE, 3, attachment=[0.1, 0.1]),
     'cable 4 attachment must be a list of 3 numbers, got [0.1, 0.1]'),
    ("anchor-z-planar", cab(TRI, 1, anchor=[-0.4, -0.25, 0.1]),
     'cable 2 leaves the x-y plane of a planar robot (z != 0)'),
    ("attach-z-planar", cab(BOX, 1, attachment=[0.1, 0.1, 0.1]),
     'cable 2 leaves the x-y plane of a planar robot (z != 0)'),
    ("attach-point", cab(TRI, 1, attachment=[0.1, 0.0]),
     'cable 2 attachment: a point mass has no attachment offsets'),
    ("too-few", w(TRI, cables=TRI["cables"][:2]),
     'cables: planar_point needs at least 3 cables (n >= m + 1), or 2 under gravity (a crane, n = m: its weight '
     'keeps them taut), got 2'),
    ("too-few-rigid", w(BOX, cables=BOX["cables"][:3]),
     'cables: planar_rigid needs at least 4 cables (n >= m + 1), or 3 under gravity (a crane, n = m: its weight '
     'keeps them taut), got 3'),
    ("home-len", w(TRI, home=[0.0]),
     'home must be a list of 2 numbers, got [0.0]'),
    ("home-out", w(TRI, home=[0.0, 0.6]),
     "home: the home pose (0.0, 0.6) is outside the workspace (the robot's bounds) x in (-0.4, 0.4), y in (-0.25, 0.5) m"),
    ("home-on-bound", w(TRI, home=[0.0, 0.5]),
     "home: the home pose (0.0, 0.5) is outside the workspace (the robot's bounds) x in (-0.4, 0.4), y in (-0.25, 0.5) m"),
    ("bounds-notlist", w(TRI, bounds="box"),
     'bounds is [[lo...], [hi...]] of the position coordinates'),
    ("bounds-len", w(TRI, bounds=[[0, 0]]),
     'bounds is [[lo...], [hi...]] of the position coordinates'),
    ("bounds-vec", w(TRI, bounds=[[0], [1, 1]]),
     'bounds must be a list of 2 numbers, got [0]'),
    ("bounds-hi", w(TRI, bounds=[[0, 0], [1]]),
     'bounds must be a list of 2 numbers, got [1]'),
    ("bounds-lohi", w(TRI, bounds=[[-1, 1], [1, 1]]),
     'bounds must have lo < hi in every coordinate'),
    ("winch-notdict", w(TRI, winch=3),
     'winch is a table (inertia, gear, radius, viscous, coulomb)'),
    ("winch-key", w(TRI, winch={"inertia": 1, "gear": 1, "radius": 1, "motor": 2}),
     "winch has no key 'motor'; it has inertia, gear, radius, viscous, coulomb"),
    ("winch-missing", w(TRI, winch={"inertia": 1, "radius": 1}),
     'winch needs gear (inertia kg m², gear, radius m; viscous and coulomb are optional)'),
    ("winch-gear0", w(TRI, winch={"inertia": 1, "gear": 0, "radius": 1}),
     'winch gear must be > 0, got 0'),
    ("winch-visc-", w(TRI, winch={"inertia": 1, "gear": 1, "radius": 1, "viscous": -1}),
     'winch viscous must be >= 0, got -1'),
    ("winch-coul-", w(TRI, winch={"inertia": 1, "gear": 1, "radius": 1, "coulomb": -0.1}),
     'winch coulomb must be >= 0, got -0.1'),
    ("unmapped", w(TRI, unmapped="x"),
     'unmapped is a list of strings (what a converted file could not map)'),
    ("unmapped-int", w(TRI, unmapped=[1]),
     'unmapped is a list of strings (what a converted file could not map)'),
    ("scen", w(TRI, scenarios=[1]),
     "[scenarios.NAME] tables hold a reference's parameters"),
    ("scen-val", w(TRI, scenarios={"step": 1}),
     "[scenarios.NAME] tables hold a reference's parameters"),
    ("same-cable", w(TRI, cables=TRI["cables"] + [{"anchor": [0.0, 0.5]}]),
     'cables 1 and 4 have the same anchor: they are one cable'),
    ("same-cable-rigid", w(BOX, cables=BOX["cables"] + [{"anchor": [-1, 1], "attachment": [0.1, 0.1]}]),
     'cables 1 and 5 have the same anchor and attachment: they are one cable'),
    ("zero-length", w(TRI, home=[0.4 - 3e-7, -0.25 + 3e-7]),
     'cable 3 has zero length at the pose (0.4, -0.25) (its anchor is where its attachment is)'),
    ("collinear", w(TRI, cables=[{"anchor": [-1, 0]}, {"anchor": [1, 0]}, {"anchor": [0.5, 0]}], bounds=[[-2, -1], [2, 1]]),
     "cables: the structure matrix at the pose (0.166667, 0.0) has rank 1 < 2: the anchors are coincident, collinear or coplanar, so the cables cannot move the platform in every coordinate ('x', 'y')"),
    ("heavy", w(TRI, gravity=[0, -9.81, 0], mass=15.3),
     'mass: its weight 150.1 N exceeds what all 3 cables pull at t_max (3 x 50 N): check the units of mass (kg) and t_max (N)'),
]


@pytest.mark.parametrize("case, d, line", REFUSED, ids=[c[0] for c in REFUSED])
def test_each_refusal_of_a_robot_file_is_its_own_exact_line(case, d, line):
    with pytest.raises(ConfigError) as exc:
        _from_dict(d, "t")
    assert str(exc.value) == f"robot file t: {line}"


def test_a_refusal_names_the_file_it_read(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('motion = "planar_point"\nmass = -1\n')
    with pytest.raises(ConfigError) as exc:
        load_robot(str(f))
    assert str(exc.value) == f"robot file {f}: mass must be > 0, got -1"


def test_what_a_file_leaves_out_gets_the_documented_defaults():
    rob = _from_dict(TRI, "tri")
    assert (rob.name, rob.source, rob.path, rob.kv, rob.winch, rob.bounds_given) == ("tri", "", "", None, (), False)
    assert (rob.t_min, rob.t_max, rob.gravity, rob.com, rob.inertia) == (0.5, 50.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), ())
    assert rob.anchors[1] == (-0.4, -0.25, 0.0) and rob.attachments == ((0.0, 0.0, 0.0),) * 3  # z and b default to 0
    assert rob.home == pytest.approx((0.0, 0.0), abs=1e-15)  # the anchors' centroid
    assert rob.bounds == ((-0.4, -0.25), (0.4, 0.5))  # the anchors' box
    named = _from_dict(w(TRI, name="other", source="here", kv=80, bounds=[[-1, -1], [1, 1]]), "tri", "p.toml")
    assert (named.name, named.source, named.path, named.kv, named.bounds_given) == ("other", "here", "p.toml", 80.0, True)
    assert _from_dict(BOX, "box").home == (0.0, 0.0, 0.0)  # the anchors' centre, the angle 0
    scen = {"step": {"target": [0.1, 0.0]}}
    assert _from_dict(w(TRI, scenarios=scen), "tri").scenarios == scen
    box = _from_dict(w(BOX, com=[0.01, -0.02]), "box")
    assert box.com == (0.01, -0.02, 0.0) and _from_dict(BOX, "box").com == (0.0, 0.0, 0.0)
    cube = _from_dict(w(CUBE, winch={"inertia": 2e-3, "gear": 3, "radius": 0.05}), "cube")
    assert cube.winch == (2e-3, 3.0, 0.05, 0.0, 0.0)  # viscous and coulomb default to 0
    assert cube.drive == Drive(armature=2e-3 * 60 * 60, damping=0.0, friction=0.0)
    assert Drive.of_winch(1.0, 2.0, 0.5) == Drive(16.0, 0.0, 0.0)
    assert Drive.of_winch(1.0, 2.0, 0.5, viscous=0.1, coulomb=0.2) == Drive(16.0, 1.6, 0.8)


@pytest.mark.parametrize("d", [
    w(CUBE, inertia=[1.0, 1.0, 2.0]),  # Izz = Ixx + Iyy: a flat plate, the triangle's edge
    w(CUBE, inertia=[2.0, 1.0, 1.0]),
    w(TRI, t_min=0),
    w(TRI, t_min=0.0, t_max=1e-3),
    w(TRI, gravity=[0.0, -10.0, 0.0], mass=15.0),  # a weight of exactly n t_max
    w(TRI, winch={"inertia": 1, "gear": 1, "radius": 1, "viscous": 0, "coulomb": 0}),
    w(TRI, cables=TRI["cables"] + [{"anchor": [5e-9, 0.5]}]),  # 5 nm apart: two cables
    w(BOX, cables=BOX["cables"] + [{"anchor": [-1, 1], "attachment": [0.1, 0.1 + 5e-9]}]),
    w(BOX, cables=BOX["cables"] + [{"anchor": [-1, 1], "attachment": [0.1, 0.1 + 1e-7]}]),
    w(BOX, cables=BOX["cables"] + [{"anchor": [-1, 1], "attachment": [0.1, 0.11]}]),  # one anchor, two eyelets
    w(TRI, cables=[{"anchor": [0.0, 100.0]}, {"anchor": [-86.6, -50.0]}, {"anchor": [86.6, -50.0]},
                   {"anchor": [0.0, 100.0001]}]),  # 0.1 mm apart on a 200 m frame: two cables
    w(CUBE, inertia=[1.0, 1.0, 1.0, -0.1, 0.05, -0.02]),  # products of inertia may be negative
    cab(TRI, 0, name="top"),  # a cable may be named
], ids=["triangle-edge", "triangle-edge-x", "t_min-0", "narrow-band", "weight-at-limit", "winch-zeros", "anchors-5nm",
        "eyelets-5nm", "eyelets-100nm", "eyelets-1cm", "anchors-0.1mm-at-100m",
        "negative-products", "named-cable"])
def test_files_at_the_edge_of_each_check_are_accepted(d):
    rob = _from_dict(d, "t")
    assert rob.n == len(d["cables"])


def test_the_zero_length_check_is_a_millionth_of_the_frame():
    """tri's frame spans 0.8 m in x (its widest coordinate): a cable of 0.85 µm is a cable,
    one of 0.75 µm has zero length."""
    assert _from_dict(w(TRI, home=[0.0, 0.5 - 0.85e-6]), "t").home == (0.0, 0.5 - 0.85e-6)
    with pytest.raises(ConfigError, match="cable 1 has zero length"):
        _from_dict(w(TRI, home=[0.0, 0.5 - 0.75e-6]), "t")


def test_the_rank_check_is_relative_to_the_largest_singular_value():
    """Three anchors on a line, the home pose δ off it: W's smallest singular value is
    proportional to δ; a robot is refused where it is below 1e-9 of the largest."""
    def robot(delta):
        return w(TRI, cables=[{"anchor": [-1, 0]}, {"anchor": [1, 0]}, {"anchor": [0.5, 0]}], home=[0.0, delta],
                 bounds=[[-2, -1], [2, 1]])

    probe = _from_dict(robot(1e-3), "t")
    sv = np.linalg.svd(probe.structure_matrix(probe.home), compute_uv=False)
    per_delta, big = sv[1] / 1e-3, sv[0]
    assert 1.0 < big < 2.0  # so the threshold is big·1e-9, not 1e-9 nor 2e-9
    for ratio, ok in ((1.07, True), (0.7, False)):
        delta = ratio * 1e-9 * big / per_delta
        if ok:
            rob = _from_dict(robot(delta), "t")
            small = np.linalg.svd(rob.structure_matrix(rob.home), compute_uv=False)[1]
            assert 1e-9 * big < small < 2e-9
        else:
            with pytest.raises(ConfigError, match="has rank 1 < 2"):
                _from_dict(robot(delta), "t")


def test_a_robot_built_in_code_needs_m_plus_one_cables():
    tri = load_robot("tri3")
    with pytest.raises(ConfigError) as exc:
        dataclasses.replace(tri, anchors=tri.anchors[:2], attachments=tri.attachments[:2])
    assert str(exc.value) == ("robot tri3: planar_point needs at least 3 cables (n >= m + 1), or 2 under gravity "
                              "(a crane, n = m), got 2")
    with pytest.raises(ConfigError) as exc:
        Robot(name="r", motion="planar", mass=1.0, anchors=(), attachments=())
    assert str(exc.value) == ("robot r: motion must be one of planar_point, planar_rigid, spatial_point, "
                              "spatial_rigid, got 'planar'")


def test_bounds_errors_and_descriptions_word_for_word():
    tri = _from_dict(TRI, "tri")
    assert tri.bounds_error((0.0, 0.0)) is None
    box = "x in (-0.4, 0.4), y in (-0.25, 0.5) m"
    assert tri.bounds_error((-0.4, 0.0)) == f"pose (-0.4, 0.0) is outside the workspace (the robot's bounds) {box}"
    assert tri.bounds_error((0.0, 0.5)) == f"pose (0.0, 0.5) is outside the workspace (the robot's bounds) {box}"
    assert tri.bounds_error((0.0, float("nan"))) == "pose (0.0, nan) is not finite"
    assert tri.bounds_error((0.1234567, float("inf"))) == "pose (0.123457, inf) is not finite"
    assert tri.describe() == "tri: planar_point ('x', 'y'), 3 cables, 0.1 kg, no gravity, tensions [0.5, 50] N"
    cube = _from_dict(CUBE, "cube")
    assert cube.describe() == ("cube: spatial_rigid ('x', 'y', 'z', 'rx', 'ry', 'rz'), 8 cables, 2 kg, inertia "
                               "(0.1, 0.1, 0.1), gravity (0.0, 0.0, -9.81), tensions [0.5, 50] N")


def test_default_bounds_reach_the_floor_only_in_a_flat_direction():
    flat = [[0.2, 1.0, 2.0], [0.7, -1.0, 2.0], [0.5, 0.0, 2.0]]
    assert default_bounds(flat, 3) == ((0.2, -1.0, 0.0), (0.7, 1.0, 2.0))
    assert default_bounds([[0.2, 1.0, -1.0], [0.7, -1.0, -1.0]], 3) == ((0.2, -1.0, -1.0), (0.7, 1.0, -1.0))
    assert default_bounds(flat, 2) == ((0.2, -1.0), (0.7, 1.0))


def test_inertia_tensors_of_each_form():
    assert np.array_equal(inertia_tensor(()), np.zeros((3, 3)))
    assert np.array_equal(inertia_tensor((0.3,)), np.diag([0.0, 0.0, 0.3]))
    assert np.array_equal(inertia_tensor((1.0, 2.0, 3.0)), np.diag([1.0, 2.0, 3.0]))
    assert np.array_equal(inertia_tensor((1.0, 2.0, 3.0, 0.1, 0.2, 0.3)),
                          [[1.0, 0.1, 0.2], [0.1, 2.0, 0.3], [0.2, 0.3, 3.0]])


def test_pose_errors_wrap_angles_and_compose_rotations():
    e = pose_error("planar_rigid", [0.0, 0.0, 5.0], [0.0, 0.0, 0.0])
    assert e[2] == pytest.approx(5.0 - 2 * np.pi, abs=1e-15)
    assert pose_error("planar_rigid", [0.0, 0.0, -4.0], [0.0, 0.0, 0.0])[2] == pytest.approx(2 * np.pi - 4.0, abs=1e-15)
    assert np.array_equal(pose_error("planar_point", [1.0, 2.0], [0.5, 0.5]), [0.5, 1.5])
    kntu = load_robot("kntu")
    assert kntu.pose_error([0.0, 0.0, np.pi - 0.1], [0.0, 0.0, -np.pi + 0.1])[2] == pytest.approx(-0.2, abs=1e-14)


def test_a_spatial_pose_error_is_the_rotation_vector_of_rd_times_r_transposed():
    Rotation = pytest.importorskip("scipy.spatial.transform").Rotation
    rng = np.random.default_rng(5)
    cube = _from_dict(CUBE, "cube")
    for _ in range(5):
        pd, p = rng.normal(size=6) * 0.7, rng.normal(size=6) * 0.7
        want = (Rotation.from_rotvec(pd[3:]) * Rotation.from_rotvec(p[3:]).inv()).as_rotvec()
        e = cube.pose_error(pd, p)
        np.testing.assert_allclose(e[:3], pd[:3] - p[:3], rtol=0, atol=1e-15)
        np.testing.assert_allclose(e[3:], want, rtol=0, atol=1e-12)
        assert np.abs(e[3:] - (pd[3:] - p[3:])).max() > 1e-3  # not the difference of the vectors


@pytest.mark.parametrize("name", ["ipanema1", "cube"])
def test_a_pose_rate_and_its_twist_are_each_other_s_inverse(name):
    """ṙ = J_l(r)⁻¹ ω and back: the rotation vector's rate is not ω where r is not 0."""
    rob = load_robot(name) if name != "cube" else _from_dict(CUBE, "cube")
    rng = np.random.default_rng(6)
    pose = np.asarray(rob.home, dtype=float) + np.r_[0.0, 0.0, 0.0, rng.normal(size=3) * 0.4]
    twist = rng.normal(size=6)
    rate = rob.pose_rate(pose, twist)
    assert np.abs(rate[3:] - twist[3:]).max() > 1e-2 and np.array_equal(rate[:3], twist[:3])
    np.testing.assert_allclose(rob.twist_of_pose_rate(pose, rate), twist, rtol=0, atol=1e-13)


SPATIAL_POINT = _from_dict(TET, "tet")


@pytest.mark.parametrize("name", library() + ("tet", "cube-com"))
def test_every_robot_function_on_a_batch_of_poses_is_the_function_on_each_row(name):
    """(k, m) poses in, (k, ...) out, row i the single pose's answer: every axis a batch adds
    is the leading one."""
    rob = {"tet": SPATIAL_POINT, "cube-com": _from_dict(w(CUBE, com=[0.01, 0.0, -0.02]), "cube")}.get(name) \
        or load_robot(name)
    rng = np.random.default_rng(3)
    home = np.asarray(rob.home, dtype=float)
    span = 0.05 * np.ptp(np.asarray(rob.bounds, dtype=float), axis=0)
    poses = np.repeat(home[None], 4, axis=0)
    poses[:, : rob.npos] += rng.uniform(-1, 1, (4, rob.npos)) * span
    poses[:, rob.npos:] += rng.uniform(-0.2, 0.2, (4, rob.m - rob.npos))
    twists = rng.normal(size=(4, rob.m))
    rates = rng.normal(size=(4, rob.n))
    calls = {
        "gravity_wrench": lambda p: rob.gravity_wrench(p),
        "rotation": lambda p: rob.rotation(p),
        "attachment_points": lambda p: rob.attachment_points(p),
        "lengths": lambda p: rob.lengths(p),
        "structure_matrix": lambda p: rob.structure_matrix(p),
        "jacobian": lambda p: rob.jacobian(p),
    }
    for fname, f in calls.items():
        batch = f(poses)
        assert batch.shape[0] == 4, fname
        for i in range(4):
            np.testing.assert_allclose(batch[i], f(poses[i]), rtol=1e-13, atol=1e-15, err_msg=fname)
    for fname, f, arg in (("cable_rates", rob.cable_rates, twists), ("twist_of_rates", rob.twist_of_rates, rates),
                          ("pose_rate", rob.pose_rate, twists), ("twist_of_pose_rate", rob.twist_of_pose_rate, twists),
                          ("pose_error", rob.pose_error, poses[::-1])):
        batch = f(poses, arg)
        assert batch.shape == (4, rob.n if fname == "cable_rates" else rob.m), fname
        for i in range(4):
            np.testing.assert_allclose(batch[i], f(poses[i], arg[i]), rtol=1e-13, atol=1e-15, err_msg=fname)
    lengths = rob.lengths(poses)
    fk = rob.forward_kinematics(lengths)
    assert fk.shape == poses.shape
    np.testing.assert_allclose(fk, poses, atol=1e-9)
    np.testing.assert_allclose(rob.forward_kinematics(lengths[0], guess=poses[0], iterations=0), poses[0], rtol=0)
    if not any(rob.com):
        assert np.array_equal(rob.gravity_wrench(poses), np.broadcast_to(rob.gravity_wrench(), (4, rob.m)))
        assert rob.gravity_wrench().shape == (rob.m,)
    else:
        with pytest.raises(ValueError, match="gravity_wrench needs the pose"):
            rob.gravity_wrench()


def test_the_field_library_lists_the_converted_robots():
    names = field_library()
    assert len(names) == 27 and "caspr_ipanema_1" in names and names == tuple(sorted(names))
    assert not set(names) & set(library())


def test_a_robot_file_edited_between_loads_is_read_again(tmp_path, monkeypatch):
    f = tmp_path / "mine.toml"
    text = 'motion = "planar_point"\nmass = 0.1\n' + "".join(
        f"[[cables]]\nanchor = {c['anchor']}\n" for c in TRI["cables"])
    f.write_text(text)
    assert load_robot(str(f)).mass == 0.1
    f.write_text(text.replace("mass = 0.1", "mass = 0.2"))
    os.utime(f, (1e9, 1e9))  # a different mtime even on a coarse clock
    assert load_robot(str(f)).mass == 0.2
    monkeypatch.chdir(tmp_path)
    assert load_robot("mine.toml").mass == 0.2  # a bare file name in the working directory
    (tmp_path / "mine.robot").write_text(text)
    assert load_robot(str(tmp_path / "mine.robot")).mass == 0.1  # a path is a file, whatever its suffix
    with pytest.raises(ConfigError) as exc:
        load_robot("")
    assert str(exc.value).startswith("--robot must be a library name (cddr4, ")
    with pytest.raises(ConfigError) as exc:
        load_robot("nope")
    assert str(exc.value) == ("--robot 'nope' is not in the library (cddr4, ipanema1, kntu, suspended4, tri3, and the "
                              "field's robots that python -m cddr_mj.robots list shows); or give a FILE.toml")
    with pytest.raises(ConfigError, match=r"--robot gone\.toml: no such robot file"):
        load_robot("gone.toml")


def test_foreign_stamps_name_each_file_and_mark_a_missing_one(tmp_path):
    f = tmp_path / "a:b.wcrfx"  # a colon in the path is the path's
    f.write_text("x")
    assert foreign_stamp(f"wirex:{f}") == ((str(f.resolve()), f.stat().st_mtime),)
    assert foreign_stamp(f"wirex:{tmp_path}/gone.wcrfx") == ((str((tmp_path / "gone.wcrfx").resolve()), -1.0),)


def test_another_tool_s_files_are_stamped_read_again_when_edited_and_copied_as_our_toml(tmp_path):
    import hashlib

    from test_formats import _caspr, _wirex

    d = _caspr(tmp_path)
    files = foreign_stamp(f"caspr:{d}")
    assert [Path(f).name for f, _ in files] == ["MINI_bodies.xml", "MINI_cables.xml"] and all(t > 0 for _, t in files)
    f = _wirex(tmp_path)
    assert load_robot(f"wirex:{f}").mass == 3.0
    f.write_text(f.read_text().replace('mass="3.0"', 'mass="4.0"'))
    os.utime(f, (1e9, 1e9))
    assert load_robot(f"wirex:{f}").mass == 4.0
    run = tmp_path / "run"
    run.mkdir()
    rec = copy_robot_file(f"wirex:{f}", run)
    copy = run / rec["copy"]
    assert copy.suffix == ".toml" and rec["given"] == f"wirex:{f}"
    assert rec["sha256"] == hashlib.sha256(copy.read_bytes()).hexdigest()
    assert load_robot(str(copy)).mass == 4.0


def test_a_run_directory_s_copy_of_its_robot(tmp_path):
    import hashlib

    run = tmp_path / "run"
    run.mkdir()
    rec = copy_robot_file("tri3", run)
    assert copy_robot_file("tri3", run) == rec  # copied again into the same directory
    assert rec["copy"] == "robot/tri3.toml" and rec["given"] == "tri3"
    assert rec["sha256"] == hashlib.sha256((run / rec["copy"]).read_bytes()).hexdigest()
    assert robot_of_copy("tri3", run, rec) == "tri3"  # the library's file is still the copy, byte for byte
    (run / rec["copy"]).write_text((run / rec["copy"]).read_text().replace("mass = 0.1", "mass = 0.2"))
    assert robot_of_copy("tri3", run, rec) == str((run / rec["copy"]).resolve())
    assert robot_of_copy("tri3", run, None) == "tri3"
    (run / "robot" / "tri3.txt").write_text("x")
    for bad in ({"copy": "robot/gone.toml"}, {"copy": "robot/tri3.txt"}, {}):
        with pytest.raises(ConfigError) as exc:
            robot_of_copy("tri3", run, bad | {"given": "tri3"})
        assert str(exc.value) == (f"{run}: its copy of the robot file ({bad.get('copy')!r}) is missing; the run "
                                  "directory is incomplete")
