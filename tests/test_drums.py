"""Torque winches' drums (mjcf.add_drum): each its own body, whose inertia reaches the platform
only through a taut cable. A slack cable lets its drum go (no recorded tension below 0, the
drum free to overrun); taut, the drum and platform move as the tendon-armature model did."""

import mujoco
import numpy as np

import cddr_mj
from cddr_mj.model.mjcf import build_model, pose_to_qpos
from cddr_mj.sim.simulation import simulate

TORQUE = dict(plants=("physics",), winch="torque", video=False, figures=False)


def test_no_run_records_a_pushing_cable():
    """ipanema1's default step jumps: ctc cannot serve its first samples and cables go slack
    (their tension read −5.4 N through the tendon armature); through drums, never below 0."""
    cfg = cddr_mj.config("step", robot="ipanema1", duration=1.0, controllers=("ctc",), **TORQUE)
    r = simulate(cfg, "ctc", "physics")
    assert r.tension_dense.min() >= 0.0
    assert (r.tension_dense < 1e-3).any()  # some cable did go slack


def test_a_slack_cable_lets_its_drum_go():
    """kntu (its drive without dry friction), the motors off, the platform thrown toward
    anchor 1 at 0.5 m/s: cable 1 goes slack at once, and its drum stays where it was (the
    tendon-armature model made the drum's inertia push the platform back through it); the
    opposite cable jerks its drum into turning and unreels it."""
    cfg = cddr_mj.config("step", robot="kntu", duration=0.2, controllers=("ctc",), winch_friction=0.0, **TORQUE)
    m = build_model(cfg.physics)
    d = mujoco.MjData(m)
    geo = cfg.robot.geometry
    q0 = pose_to_qpos(geo, np.array(geo.home, dtype=float))
    d.qpos[: len(q0)] = q0
    toward = geo.A[0, :2] - np.array(geo.home[:2])
    d.qvel[:2] = 0.5 * toward / np.linalg.norm(toward)
    m.actuator_gainprm[:, 0] = 1.0
    m.actuator_biasprm[:, :3] = 0.0
    d.ctrl[:] = 0.0
    mujoco.mj_forward(m, d)
    jerk = 0.0
    for _ in range(int(0.05 / m.opt.timestep)):
        mujoco.mj_step(m, d)
        assert d.sensordata[0] == 0.0 and d.sensordata[:4].min() >= 0.0
        jerk = max(jerk, float(d.sensordata[3]))
    drums = d.qvel[geo.m:]  # each drum's reeled-in rate
    assert drums[0] == 0.0  # let go: nothing turned it
    assert drums[3] < -0.1 and jerk > 1.0  # the opposite cable set its drum turning (a pull), then runs with it


def test_taut_drums_move_as_the_tendon_armature_did():
    """IPAnema 1 (no drive friction) on a quintic step: ctc's error and the cables' tensions as
    with the drive as tendon armature (0.00068 mm RMS in x; tensions 86.93–563.38 N)."""
    cfg = cddr_mj.config("step", robot="ipanema1", profile="quintic", duration=2.5, controllers=("ctc",), **TORQUE)
    r = simulate(cfg, "ctc", "physics")
    e = cfg.robot.geometry.pose_error(r.reference_dense, r.position_dense)
    rms = np.sqrt(np.mean(e ** 2, axis=0))
    assert abs(rms[0] - 0.000679e-3) < 0.000005e-3 and abs(rms[1] - 0.000685e-3) < 0.000005e-3, rms
    assert abs(r.tension_dense.min() - 86.93) < 0.01 and abs(r.tension_dense.max() - 563.38) < 0.01
