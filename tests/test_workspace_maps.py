"""The workspace maps and the check of a run's poses, case by case: the grid, a slice's
refusal, the anchors' neighbourhood, the tension method the map uses, a centre of mass off the
platform's origin, and each refusal of check_robot_points word for word (the cases that
mutation testing of model/feasibility.py found untested)."""

import numpy as np
import pytest

import cddr_mj
from cddr_mj.core.errors import ConfigError
from cddr_mj.model.feasibility import check_robot_points, feasibility_map, robot_map

# a planar point mass in a 2 m square with a fifth anchor inside it, on a grid point of the
# default 61-point map (y = −1 + 45·2/60 = 0.5)
INSIDE = ('motion = "planar_point"\nmass = 0.1\nt_min = 0.5\nt_max = 50.0\nbounds = [[-1.0, -1.0], [1.0, 1.0]]\n'
          + "".join(f"[[cables]]\nanchor = [{x}, {y}]\n" for x, y in ((-1, -1), (1, -1), (1, 1), (-1, 1), (0.0, 0.5))))
def _robot(tmp_path, text, name, **kw):
    f = tmp_path / f"{name}.toml"
    f.write_text(text)
    return cddr_mj.config("step", robot=str(f), **kw).physics


def test_the_default_grids_and_the_slice_of_a_rigid_robot():
    cfg = cddr_mj.config("step")
    ws = robot_map(cfg.physics)
    assert ws.x.shape == (59,) and ws.y.shape == (59,) and ws.feasible.shape == (59, 59) and ws.at == ()
    assert feasibility_map(cfg.physics).x.shape == (119,)
    kntu = cddr_mj.config("step", robot="kntu").physics
    ws = robot_map(kntu, 11, at={"theta": 0.2})
    assert ws.at == (("theta", 0.2),) and ws.x.shape == (9,)
    assert ws.x[0] == pytest.approx(np.linspace(*np.asarray(kntu.geometry.bounds)[:, 0], 11)[1], abs=0)
    with pytest.raises(ConfigError) as exc:
        robot_map(kntu, 11, at={"z": 1.0})
    assert str(exc.value) == "--at z: robot kntu slices x-y at its other coordinates (theta)"
    with pytest.raises(ConfigError) as exc:
        robot_map(cfg.physics, 11, at={"theta": 1.0})
    assert str(exc.value) == "--at theta: robot cddr4 slices x-y at its other coordinates (none)"
    with pytest.raises(ConfigError) as exc:
        robot_map(cddr_mj.config("step", robot="ipanema1").physics, 5, at={"theta": 1.0})
    assert str(exc.value) == "--at theta: robot ipanema1 slices x-y at its other coordinates (z, rx, ry, rz)"
    assert robot_map(cfg.physics, 11, closure=False).closure is None
    assert robot_map(cfg.physics, 11).closure.shape == (9, 9)


def test_grid_points_at_an_anchor_are_neither_feasible_nor_closed_and_have_no_margin(tmp_path):
    ws = robot_map(_robot(tmp_path, INSIDE, "inside"), 61)
    j, i = int(np.argmin(np.abs(ws.y - 0.5))), int(np.argmin(np.abs(ws.x)))
    assert abs(ws.y[j] - 0.5) < 1e-12 and abs(ws.x[i]) < 1e-12
    assert np.isnan(ws.margin[j, i]) and not ws.feasible[j, i] and not ws.closure[j, i]
    assert np.isfinite(ws.margin[j, i + 3]) and ws.feasible[j, i + 3]  # 0.1 m away: a point like any other
    assert np.isnan(ws.margin).sum() == 1


def test_the_map_uses_the_plant_s_tension_method():
    """The paper's robot upright: improved holds the weight at more points than closed_form."""
    counts = {m: int(robot_map(cddr_mj.config("step", plane="vertical", tension_method=m).physics, 61).feasible.sum())
              for m in ("closed_form", "improved")}
    assert counts["improved"] > counts["closed_form"] > 0


def test_a_centre_of_mass_off_the_origin_is_held_at_each_pose(tmp_path):
    """kntu with its centre of mass 1 cm off the frame's origin: its weight's moment depends
    on the pose, so the map and the check take each pose's (and hold it)."""
    from cddr_mj.model.robot import library_file

    text = library_file("kntu").read_text().replace("\n[[cables]]", "\ncom = [0.01, 0.0]\n\n[[cables]]", 1)
    rob = _robot(tmp_path, text, "kntu_com")
    assert rob.geometry.com == (0.01, 0.0, 0.0)
    ws = robot_map(rob, 21)
    assert ws.feasible.mean() == robot_map(cddr_mj.config("step", robot="kntu").physics, 21).feasible.mean()
    check_robot_points([list(rob.geometry.home)], rob)


def test_check_robot_points_word_for_word(tmp_path):
    tri = cddr_mj.config("step", robot="tri3").physics
    check_robot_points([[0.0, 0.0], [0.05, 0.05]], tri)
    with pytest.raises(ConfigError) as exc:
        check_robot_points([[0.0, 0.0], [0.0, 0.49]], tri)  # the second point, 1 cm from anchor 1
    assert str(exc.value) == ("reference pose: pose (0, 0.49) is within 0.02 m of anchor_1; keep it farther away")
    with pytest.raises(ConfigError) as exc:
        check_robot_points([[0.0, 0.0], [0.5, 0.0]], tri, what="start")
    assert str(exc.value).startswith("start: pose (0.5, 0.0) is outside the workspace")
    upright = cddr_mj.config("step", plane="vertical", t_max=1.5).physics
    far = [[0.0, 0.0], [-0.315, -0.315]]
    with pytest.raises(ConfigError) as exc:  # taut by default: the band is checked
        check_robot_points(far, upright)
    assert str(exc.value).startswith("reference pose (-0.315, -0.315) of robot cddr4 is outside the wrench-feasible "
                                     "workspace: ")
    assert str(exc.value).endswith("(t in [0.5, 1.5] N)")
    check_robot_points(far, upright, taut=False)  # without a tension distribution: bounds and anchors alone
    improved = cddr_mj.config("step", plane="vertical", tension_method="improved").physics
    closed = cddr_mj.config("step", plane="vertical").physics
    ws = robot_map(closed, 61)
    wi = robot_map(improved, 61)
    j, i = np.argwhere(wi.feasible & ~ws.feasible)[0]
    pose = [[float(wi.x[i]), float(wi.y[j])]]
    check_robot_points(pose, improved)  # the check distributes by the plant's method too
    with pytest.raises(ConfigError):
        check_robot_points(pose, closed)
