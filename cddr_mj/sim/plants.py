"""The plants and the plant contract. A plant is any class with
    name, and a constructor cls(robot, ts, n_samples, params) (without `Params`:
        cls(robot, ts, n_samples)); robot is a RobotConfig, ts the sample period
    reset(p0) -> p          put the effector at rest at pose p0 (m,), return its pose
    hold(ldot) -> p         apply cable rates ldot (n,) for one sample period
    dense() -> dict         the record on the dense grid t_j = j * robot.timestep:
                            position (M, m), lengths (M, n), rates (M, n) and, where the
                            plant has forces, tension (M, n)
(m: the robot's coordinates, n its cables; the paper's robot: m = 2, n = 4)
and optionally `observe() -> dict` (lengths, tensions at the current sample, passed to
the controller), `label`, `Params`, `ideal = True` for a plant that is the ideal
model the others are compared with (at most one per run; the kinematic plant), `forces =
True` for a plant that records tensions, and a classmethod `hold_many(plants, ldots) ->
list` (each plant's new pose, or the PlantError that stopped it) that advances several
runs at once where that is faster than one `hold` each, and a classmethod
`velocities(plants) -> (B, m) or None` that reads their twists at once (the physics plant).
The built-ins:

- KinematicPlant: the paper's model, Pdot = J*(P) Ldot (Eq. 6), integrated by the adaptive
  Dormand-Prince 5(4) pair (ODE45's, scipy's RK45; sim/ode.py) and read on the grid from its
  continuous extension.
- PhysicsPlant: MuJoCo, a velocity servo on each cable (ctrl = Ldot), one-sided forces,
  an effector (any robot: a platform) with mass; stepped by mujoco.batch (one simulation per
  run, its state the solver's warm start included: a held run steps as one mj_step loop) and
  recorded on the grid. Any robot: the KinematicPlant integrates the pose rate of J⁺ L̇.
"""

from __future__ import annotations

import math
import operator

import numpy as np

from dataclasses import dataclass
from typing import ClassVar

from cddr_mj.model.config import Physics, PhysicsParams, RobotConfig, as_physics
from cddr_mj.core.errors import check_number
from cddr_mj.model.kinematics import jacobian, pseudo_inverse, unit_gram
from cddr_mj.core.registry import plants
from cddr_mj.model.mjcf import build_model, fork_quats, has_drums, pose_to_qpos
from cddr_mj.model.robot import quat_to_rotvec, rotvec_to_matrix
from cddr_mj.model.tension import closed_form_one, closed_form_planar_point, distribute
from cddr_mj.sim import ode
from cddr_mj.core.lazy import mujoco
from cddr_mj.core.lazy import mujoco_batch as mjbatch

REMESH_TIME = 0.05  # s: a drum's cable with mass re-meshes its segments to L0/N with this time constant (_remesh)
SHAPE_PERIOD = 0.01  # s: cables with mass keep their shape every 10 ms (the video's frames take the nearest)


# a lone simulation with at most this many physics steps a sample steps through mj_step on its
# own MjData (the batch rollout's fixed cost per call is that of ~20 such steps; same numbers)
DIRECT_STEPS = 16
MAX_RK_STEPS = 20000  # per hold: far beyond any well-posed hold (tens of steps), well before a hang


def _quiet_warning(msg) -> None:
    pass


class PlantError(RuntimeError):
    """The plant's state became unusable (NaN, a MuJoCo warning, a runaway)."""


class Plant:
    """Base class of the built-in plants (nothing requires it)."""

    kind: ClassVar[str] = "plant"
    name: ClassVar[str] = ""
    Params: ClassVar[type | None] = None
    ideal: ClassVar[bool] = False
    forces: ClassVar[bool] = False

    def observe(self) -> dict[str, np.ndarray]:
        return {}

    def reset(self, p0: np.ndarray) -> np.ndarray:
        """Put the effector at rest at p0; returns its position."""
        raise NotImplementedError

    def hold(self, ldot: np.ndarray) -> np.ndarray:
        """Apply cable rates `ldot` (4,) for one sample period; returns the new position."""
        raise NotImplementedError

    def dense(self) -> dict[str, np.ndarray]:
        """Arrays on the dense grid: position (M, 2), lengths (M, 4), rates (M, 4) and,
        where the plant has forces, tension (M, 4)."""
        raise NotImplementedError


class _Grid:
    """Shared bookkeeping of the dense grid, and the robot the plant is (`geo`: the
    nominal one with the anchor offsets applied)."""

    def __init__(self, robot: RobotConfig, ts: float, n_samples: int):
        self.anchors = np.asarray(robot.plant_anchors, dtype=float)
        self.geo = robot.plant_geometry
        self.m, self.n, self.npos = self.geo.m, self.geo.n, self.geo.npos
        self.lo, self.hi = (np.asarray(b, dtype=float) for b in self.geo.bounds)
        self._lo, self._hi = self.lo.tolist(), self.hi.tolist()  # absorb's tests on one row
        self.dt = robot.timestep
        self.steps = int(round(ts / robot.timestep))
        self.n_samples = n_samples
        self.size = n_samples * self.steps + 1
        self.k = 0  # samples held so far

    def check(self, p: np.ndarray, t: float) -> None:
        if self.npos == 2 and self.m == 2:
            x, y = float(p[0]), float(p[1])  # scalar tests: this runs every sample
            if not (math.isfinite(x) and math.isfinite(y)):
                raise PlantError(f"position became non-finite at t={t:.3f} s")
            if not (self.lo[0] < x < self.hi[0] and self.lo[1] < y < self.hi[1]):
                raise PlantError(
                    f"runaway at t={t:.3f} s: effector at ({p[0]:.4g}, {p[1]:.4g}) m left the anchor frame"
                )
            return
        if not np.isfinite(p).all():
            raise PlantError(f"pose became non-finite at t={t:.3f} s")
        q = p[: self.npos]
        if not ((self.lo < q) & (q < self.hi)).all():
            where = ", ".join(f"{v:.4g}" for v in q)
            raise PlantError(f"runaway at t={t:.3f} s: platform at ({where}) m left the robot's bounds")

    def inside(self, p) -> bool:
        q = p[: self.npos]
        return bool(((self.lo < q) & (q < self.hi)).all())


@dataclass(frozen=True)
class KinematicParams:
    rtol: float = 1e-10  # the Dormand-Prince (RK45) tolerances
    atol: float = 1e-12

    def __post_init__(self):
        check_number("rtol", self.rtol, positive=True)
        check_number("atol", self.atol, positive=True)


@plants.register
class KinematicPlant(Plant, _Grid):
    name = "kinematic"
    label = "kinematic"
    Params = KinematicParams
    ideal = True

    def __init__(self, robot: RobotConfig, ts: float, n_samples: int, params: KinematicParams):
        _Grid.__init__(self, robot, ts, n_samples)
        self.rtol = params.rtol
        self.atol = params.atol
        self._p = np.zeros((self.size, self.m))
        self._ldot = np.zeros((n_samples, self.n))
        self.rk_steps = 0
        self._h = 0.0  # the step the next hold tries first (0: the first hold's, by ode.first_step)
        self._point2 = self.geo.motion == "planar_point"
        self._anchor_list = [tuple(map(float, a[:2])) for a in self.anchors]

    def _rhs(self, p, ldot):
        """Pdot = J*(P) Ldot with (J^T J)^-1 written out; scalar code (a planar point mass),
        which is several times faster than numpy for arrays this small. Other motions: the
        pose rate of the twist J⁺ L̇ (robot.Robot)."""
        if not self._point2:
            return self.geo.pose_rate_of_rates(p, ldot)
        us, a, b, c = unit_gram(self._anchor_list, float(p[0]), float(p[1]))
        gx = gy = 0.0
        for (ux, uy), l in zip(us, ldot):
            gx += ux * l
            gy += uy * l
        det = a * c - b * b
        return np.array([(c * gx - b * gy) / det, (a * gy - b * gx) / det])

    def reset(self, p0):
        self.k = 0
        self.rk_steps = 0
        self._h = 0.0
        self._p[0] = p0
        return self._p[0].copy()

    def hold(self, ldot):
        ldot = np.array(ldot, dtype=float)
        k, s = self.k, self.steps
        base = k * s
        t0 = base * self.dt
        grid = self.dt * np.arange(1, s + 1)  # local times of the grid points in this period
        ldot_list = [float(v) for v in ldot]
        lo, hi, npos = self.lo, self.hi, self.npos

        def check(t, y):  # the effector leaves the frame inside the hold: stop here, before J turns singular
            if not (lo[0] < y[0] < hi[0] and lo[1] < y[1] < hi[1] and (npos == 2 or self.inside(y))):
                self.check(y, t0 + t)

        try:
            path, self._h, steps = ode.hold(lambda y: self._rhs(y, ldot_list), self._p[base], grid, self._h,
                                            self.rtol, self.atol, MAX_RK_STEPS, check)
        except ode.StepLimit:
            raise PlantError(f"RK45 needed more than {MAX_RK_STEPS} steps in one hold at t={t0:.3f} s") from None
        except ode.StepFailure as exc:
            raise PlantError(f"RK45 failed at t={t0 + exc.args[1]:.3f} s: {exc.args[0]}") from None
        self.rk_steps += steps
        self._p[base + 1 : base + 1 + s] = path
        self._ldot[k] = ldot
        self.k += 1
        p = self._p[base + s]
        self.check(p, (base + s) * self.dt)
        return p.copy()

    def observe(self):
        return {"lengths": self.geo.lengths(self._p[self.k * self.steps])}

    def held(self) -> dict:
        """The last sample period on the dense grid: position (steps + 1, m) from its start to
        its end, and the velocity (twist) at its end."""
        base = (self.k - 1) * self.steps
        p = self._p[base : base + self.steps + 1]
        v = self.geo.twist_of_rates(p[-1], self._ldot[self.k - 1]) if self.k else np.zeros(self.m)
        return {"position": p.copy(), "velocity": np.asarray(v, dtype=float)}

    def dense(self):
        m = self.k * self.steps + 1
        p = self._p[:m]
        # the rate held over (t_{j-1}, t_j] is that of sample (j-1) // steps
        held = self._ldot[np.maximum(np.arange(m) - 1, 0) // self.steps]
        if self._point2:
            pdot = np.einsum("mij,mj->mi", pseudo_inverse(jacobian(p, self.anchors)), held)
        else:
            pdot = self.geo.twist_of_rates(p, held)
        return {"position": p.copy(), "lengths": self.geo.lengths(p), "rates": self.geo.cable_rates(p, pdot)}


@plants.register
class PhysicsPlant(Plant, _Grid):
    name = "physics"
    label = "physics"
    forces = True  # records cable tensions: drawn in the video and the tension figure
    Params = PhysicsParams

    def __init__(self, robot: RobotConfig | Physics, ts: float, n_samples: int, params: PhysicsParams | None = None):

        # the robot with these winches, cables and tension band (None: a Physics as given, or the defaults)
        if params is None:
            robot = as_physics(robot)
        else:
            robot = params.resolve(robot.robot if isinstance(robot, Physics) else robot)
        _Grid.__init__(self, robot, ts, n_samples)
        self._mj = mujoco
        # MuJoCo's own warnings would print and write MUJOCO_LOG.TXT into the working directory;
        # the plant reads the warning counters instead and ends the run with one line
        mujoco.set_mju_user_warning(_quiet_warning)
        self.robot = robot
        self.model = build_model(robot)
        self.data = mujoco.MjData(self.model)
        self.taut = robot.taut
        self.nominal = np.asarray(robot.anchors, dtype=float)  # what the tension feed-forward knows
        self.known = robot.geometry  # the robot the feed-forward knows (nominal anchors)
        self.t_min, self.t_max = robot.pretension, robot.t_high
        # the cables hold the platform against gravity
        # (a centre of mass off the platform frame's origin: gravity's moment depends on the pose)
        self._com = self.known.rigid and any(self.known.com)
        self.w_ff = self.known.gravity_wrench(np.asarray(self.known.home, dtype=float))
        self.infeasible = 0
        self.clipped = 0  # samples where a commanded pull left [0, force limit] and was clipped
        # the paper's kind of robot with the closed form: the setpoint in scalar code
        self._scalar_tension = self.known.motion == "planar_point" and robot.tension_method == "closed_form"
        self._known_anchors = [tuple(map(float, a[:2])) for a in self.nominal]
        self._wx, self._wy = float(self.w_ff[0]), float(self.w_ff[1])
        n = self.n
        self._t_prev = np.zeros(n)
        self._setpoints = np.zeros((n_samples, n))
        self._free = self.geo.motion == "spatial_rigid"  # a free joint: qpos (p, quaternion), local ω
        # torque winches with drums (mjcf.add_drum): their coordinates follow the platform's in
        # qpos and qvel; the motor turns the drum (a force along the reeled-in length u, u̇ = −l̇
        # while taut), the tension is the cable's own (its limit force), never a push
        self.drums = has_drums(robot)
        self._nq = 7 if self._free else self.m  # the platform's part of qpos and qvel
        self._nv = self.m
        self._csign = -1.0 if self.drums else 1.0  # the controls in the drum's direction: reel in = +
        # the force sensors: a drum's cable limit reads +t, an actuator's pull −t (cables with mass: the first segment's)
        self._fsign = -1.0 if self.drums and not robot.sag else 1.0
        # torque winches on cables with mass (mjcf.add_cables): the motors first, then the segments,
        # whose unstretched lengths the plant re-meshes at every sample (_remesh)
        self._remesh_on = self.drums and bool(robot.sag)
        self._seg0 = self.n if self._remesh_on else 0
        self._pushes: tuple = ()
        # the state a step needs (mjSTATE_INTEGRATION: the solver's warm start included, so that
        # a run held sample by sample steps as one unbroken mj_step loop does)
        self._spec = mujoco.mjtState.mjSTATE_INTEGRATION
        self._state0 = np.zeros((1, mujoco.mj_stateSize(self.model, self._spec)))
        # the model steps `sub` times per grid step (robot.physics_substeps); the record keeps
        # the grid's points
        self.sub = robot.physics_substeps
        self.nstep = self.steps * self.sub
        # the recorded states are those after each step, the sensordata is computed inside each
        # step, before integration: positions come from the states, forces from the sensors
        # (the force that acted over the step ending at the grid point).
        self._qpos = mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_TIME)
        self._qvel = self._qpos + self.model.nq
        self._act = self._qvel + self.model.nv  # intvelocity winches: the paid-out lengths
        # intvelocity winches, and every cable with mass (mjcf.add_cables: its segments' lengths paid out)
        self._kp = (np.array(self.model.actuator_gainprm[self._seg0 :, 0]) if robot.winch == "intvelocity" or robot.sag
                    else None)
        # caster pulleys (mjcf.add_pulley): mocap forks, turned at every step through the controls
        pg = self.geo
        self._forks = [i for i, p in enumerate(pg.pulleys) if p[0] > 0] if pg.pulleys else []
        if self._forks:
            _, _, C = pg.pulley_wrap(np.asarray(pg.home, dtype=float))
            r_u = np.asarray(pg.pulleys, dtype=float)[self._forks]
            self._fork_e0 = (C[self._forks] - pg.A[self._forks]) / r_u[:, :1]
        self._set_control_spec(int(mujoco.mjtState.mjSTATE_CTRL))
        self._force = self.model.sensor("force_1").adr[0]
        self._pforce = self.model.sensor("pforce_1").adr[0] if robot.sag else None
        # cables with mass (mjcf.add_cables): N segments a cable, each an intvelocity actuator
        self.sag = bool(robot.sag)
        self.segments = robot.cable_segments if self.sag else 1
        if self.sag:  # each node's qpos addresses (n, N − 1, coords) and body position (n, N − 1, 3)
            mdl, N = self.model, self.segments
            nc = 2 if self.geo.planar else 3
            self._node_q = np.array([[[mdl.joint(f"node_{i}_{j}_{c}").qposadr[0] for c in "xyz"[:nc]]
                                      for j in range(1, N)] for i in range(1, n + 1)], dtype=int)
            self._node_p0 = np.array([[mdl.body(f"node_{i}_{j}").pos for j in range(1, N)]
                                      for i in range(1, n + 1)], dtype=float)
            self._dforce = mdl.sensor("dforce_1").adr[0]
            self._kp = self._kp[: n * N]  # the segments' stiffnesses (the dampers after them have none)
            self._shape_every = max(1, round(SHAPE_PERIOD / self.dt))
            if self._remesh_on:  # the drums' coordinates (reeled in: u) and the spool's run at u = 0
                self._drum_q = np.array([mdl.joint(f"drum_{i}").qposadr[0] for i in range(1, n + 1)], dtype=int)
                self._drum_v = np.array([mdl.joint(f"drum_{i}").dofadr[0] for i in range(1, n + 1)], dtype=int)
                self._spool_run = np.array([np.linalg.norm(mdl.body(f"drum_{i}").pos - self.geo.A[i - 1])
                                            for i in range(1, n + 1)], dtype=float)
        self._shapes: list = []
        # pose (m), twist (m), force (n); with cables of mass also the platform end's tension
        # (n) and the unstretched length (n)
        self._out = np.zeros((self.size, 2 * self.m + (3 if self.sag else 1) * n))
        self.tension_input = False  # torque winches commanded in tension (set_input), else in rate
        self._layout_key = None  # see _layout
        self._sims: tuple | None = None  # (_Sims, row): the batch that steps this plant, made at its first hold

    def set_input(self, kind: str) -> None:
        """What the controller commands: "rates" (the default: every winch kind; torque winches
        through their drive's velocity loop, gain kv) or "tensions" (torque winches only: each
        winch pulls the commanded tension, within [0, force limit], its drive's inertia and
        friction acting). Called before reset."""
        if kind == "rates":
            return
        if kind != "tensions" or self.robot.winch != "torque":
            raise PlantError(f"a controller that commands {kind} needs --winch torque on the physics plant "
                             f"(this one has --winch {self.robot.winch})")
        self.tension_input = True
        n = self.n  # the winches' actuators (cables with mass: the motors before the segments)
        self.model.actuator_gainprm[:n, 0] = 1.0  # force = ctrl, clamped to [-F, 0]: a pull
        self.model.actuator_biasprm[:n, :3] = 0.0

    def _warnings(self) -> list[str]:
        """MuJoCo's warnings of this plant's simulation since its reset, each with its count."""
        if self._sims is None:
            return []
        number = self._sims[0].warning[self._sims[1], :, 1]
        if number.tobytes() == bytes(number.nbytes):  # all zero (bytes: a tenth of numpy's cost)
            return []
        return [
            f"{name} ({number[int(w)]}x)"
            for name, w in self._mj.mjtWarning.__members__.items()
            if name != "mjNWARNING" and number[int(w)] > 0
        ]

    def _set_control_spec(self, bits: int) -> None:
        """The rollout's controls: `bits` (mjSTATE_CTRL, with pushes XFRC_APPLIED), and with
        caster pulleys MOCAP_QUAT (the forks); the control array and its offsets (_fx: the
        platform's xfrc_applied, _fq: the forks' quaternions)."""
        mj = self._mj
        if self._forks:
            bits |= int(mj.mjtState.mjSTATE_MOCAP_QUAT)
        self._control_spec = bits
        self._ctrl = np.zeros((1, self.nstep, mj.mj_stateSize(self.model, bits)))
        below = bits & ~int(mj.mjtState.mjSTATE_MOCAP_QUAT)
        self._fq = mj.mj_stateSize(self.model, below)
        if bits & int(mj.mjtState.mjSTATE_XFRC_APPLIED):
            self._fx = self.model.nu + 6 * self.model.body("platform").id

    def _turn_forks(self, pose, twist) -> None:
        """Caster pulleys: each fork's orientation at every physics step of the next sample
        (mjcf.fork_quats, from the pose and twist at its start), into the controls."""
        t = np.arange(self.nstep) * (self.dt / self.sub)
        q = fork_quats(self.geo, self._fork_e0, pose, twist, t)
        self._ctrl[0, :, self._fq : self._fq + q.shape[1] * 4] = q.reshape(self.nstep, -1)

    def set_disturbances(self, pushes) -> None:
        """Pushes (t0, duration, fx, fy) on the effector, applied through xfrc_applied."""
        mj = self._mj
        self._pushes = tuple(pushes)
        self._layout_key = None
        if self._pushes and not self._control_spec & int(mj.mjtState.mjSTATE_XFRC_APPLIED):
            self._set_control_spec(int(mj.mjtState.mjSTATE_CTRL) | int(mj.mjtState.mjSTATE_XFRC_APPLIED))

    def wrench_ff(self, p) -> np.ndarray:
        """The wrench the feed-forward holds at pose p: the platform's weight (and its moment
        about the origin where the centre of mass lies elsewhere)."""
        return self.known.gravity_wrench(p) if self._com else self.w_ff

    def tension_setpoint(self, p) -> np.ndarray:
        """t_des at pose p: the distribution of the gravity-compensating wrench within
        [t_min, t_max]; where infeasible, the method's tensions clipped to the band (counted)."""

        if self._scalar_tension:
            t, ok = closed_form_planar_point(self._known_anchors, float(p[0]), float(p[1]), self._wx, self._wy,
                                             self.t_min, self.t_max)
            return self._setpoint(ok, np.array(t))
        if self.robot.tension_method == "closed_form":  # any robot, one pose: the lean form
            t, ok = closed_form_one(self.known.structure_matrix(p), self.wrench_ff(p), self.t_min, self.t_max)
            return self._setpoint(ok, t)
        d = distribute(self.known.structure_matrix(p), self.wrench_ff(p), self.t_min, self.t_max,
                       self.robot.tension_method)
        return self._setpoint(bool(d.feasible), d.t)

    def _setpoint(self, feasible: bool, t: np.ndarray) -> np.ndarray:
        if not feasible:
            self.infeasible += 1
        return np.clip(np.nan_to_num(t, nan=self.t_min), self.t_min, self.t_max)

    def _pose(self, qpos: np.ndarray) -> np.ndarray:
        """Poses (..., m) of qpos rows (a free joint: position and rotation vector)."""
        if not self._free:
            return qpos

        return np.concatenate([qpos[..., :3], quat_to_rotvec(qpos[..., 3:7])], axis=-1)

    def _twist(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Twists (..., m) of qvel rows (a free joint's ω is in the body frame: rotated to the world)."""
        if not self._free:
            return qvel

        R = rotvec_to_matrix(quat_to_rotvec(qpos[..., 3:7]))
        return np.concatenate([qvel[..., :3], np.einsum("...ij,...j->...i", R, qvel[..., 3:6])], axis=-1)

    def reset(self, p0):
        mj = self._mj
        if self._sims is not None:  # a fresh run: its own arrays again, and a batch of its own at its first hold
            self._sims = None
            self._state0, self._ctrl = np.zeros_like(self._state0), np.zeros_like(self._ctrl)
            self._out, self._setpoints = np.zeros_like(self._out), np.zeros_like(self._setpoints)
        mj.mj_resetData(self.model, self.data)
        if self._free:

            self.data.qpos[: self._nq] = pose_to_qpos(self.geo, p0)
        else:
            self.data.qpos[: self._nq] = p0
        if self._forks:  # each wheel turned into its cable's plane
            self.data.mocap_quat[:] = fork_quats(self.geo, self._fork_e0, p0, np.zeros(self.m), [0.0])[0]
        mj.mj_forward(self.model, self.data)
        if self._kp is not None:  # the winches have paid out the cables' lengths, less any pretension stretch
            t0 = self.tension_setpoint(np.asarray(p0, dtype=float)) if self.taut else np.zeros(self.n)
            if self.sag:
                self._hang(np.asarray(p0, dtype=float))
            else:
                self.data.act[:] = self.data.ten_length - t0 / self._kp
            self._t_prev = t0
            mj.mj_forward(self.model, self.data)
        mj.mj_getState(self.model, self.data, self._state0[0], self._spec)
        self._out[0] = 0.0
        self._out[0, : self.m] = self._pose(np.array(self.data.qpos[: self._nq]))
        if self.taut:  # at rest at t = 0 each cable already holds its setpoint (force kv·0 − t_des)
            self._out[0, 2 * self.m : 2 * self.m + self.n] = -self.tension_setpoint(np.asarray(p0, dtype=float))
        if self.sag:  # both ends' tensions and the unstretched lengths as hung
            self._out[0, 2 * self.m : 2 * self.m + self.n] = -self._hung_anchor
            self._out[0, 2 * self.m + self.n :] = self._hung
            self._shapes = []
            self._keep_shape(0, self._state0[0])
        self.k = 0
        self.infeasible = 0
        self.clipped = 0
        return self._out[0, : self.m].copy()

    def _hang(self, p0: np.ndarray) -> None:
        """Cables with mass at the start: the winches have paid out the unstretched lengths
        that hold p0 at rest with sagging cables (sag.hold: the band's distribution over the
        end tangents, each cable an elastic catenary), each cable's N − 1 nodes at its points
        s = j L0/N, every segment's unstretched length L0/N. ConfigError where none holds p0."""
        geo, N = self.geo, self.segments
        st = self.robot.hung(p0)  # ConfigError where none holds p0
        nodes = st.shapes(geo, p0, N + 1)[:, 1:-1]  # (n, N − 1, 3): the points s = j L0/N
        d = self.data
        for i in range(self.n):
            d.qpos[self._node_q[i]] = (nodes[i] - self._node_p0[i])[:, : self._node_q.shape[2]]
        d.act[:] = np.tile(st.L0 / N, N)
        if self._remesh_on:  # the first segment's activation holds the spool's run too
            d.act[: self.n] += self._spool_run
        # the platform end's tension and the unstretched length; the winch end's tension
        self._hung = np.concatenate([st.platform_tension, st.L0])
        self._hung_anchor = np.array(st.anchor_tension, dtype=float)

    def _keep_shapes(self, base: int, states: np.ndarray) -> None:
        """_keep_shape for the grid rows every SHAPE_PERIOD s among one sample period's
        post-step states (nstep, ·) from grid row base."""
        every = self._shape_every
        for row in range(-(-(base + 1) // every) * every, base + self.steps + 1, every):
            self._keep_shape(row, states[(row - base) * self.sub - 1])

    def _keep_shape(self, row: int, state: np.ndarray) -> None:
        """Cables with mass: the nodes' positions (n, N − 1, 3) of a post-step state, kept
        with its grid row (the video's cable shapes)."""
        q = state[self._qpos + self._node_q]
        pts = self._node_p0.copy()
        pts[..., : q.shape[-1]] += q
        self._shapes.append((row, pts))

    def _remesh(self) -> None:
        """Torque winches on cables with mass: the segments' rates over the next sample that
        keep each of a cable's N segments near L0/N while its drum reels (L0 the unstretched
        length past the anchor: the activations' sum less the spool's run, reach + u). Each
        segment past the first closes its gap to L0/N with the time constant REMESH_TIME; the
        first segment gives what they take (the sum stays, so only the drum changes L0). The
        drum's own rate is not fed forward: read one sample late, it would feed the axial
        mode (k·Ts·u̇ on the drum, a negative damping that grew to slack in 0.1 s on
        suspended4); the lag leaves segment 1 longer by about u̇·REMESH_TIME while reeling."""
        n, N, s = self.n, self.segments, self._state0[0]
        u = s[self._qpos + self._drum_q]
        a = s[self._act : self._act + n * N].reshape(N, n)
        L0 = a.sum(axis=0) - self._spool_run - u
        rate = (L0 / N - a[1:]) / max(REMESH_TIME, self.dt * self.steps)  # (N − 1, n)
        c = self._ctrl[0, :, self._seg0 : self._seg0 + n * N]
        c[:, n:] = rate.reshape(-1)
        c[:, :n] = -rate.sum(axis=0)

    def _rate_controls(self, ldot, sign: float) -> None:
        """The winches' rates into the controls (sign: the drums' direction): each of a cable's
        N segments pays out L̇/N (N = 1 without mass), and with cables of mass the stretch
        dampers take the payout L̇ (mjcf.add_cables)."""
        n, N = self.n, self.segments
        ldot = np.asarray(ldot, dtype=float)
        self._ctrl[0, :, : n * N] = sign * (np.tile(ldot / N, N) if N > 1 else ldot)
        if self.sag:
            self._ctrl[0, :, n * N : n * N + n] = ldot

    def prepare(self, ldot, t_des=None) -> np.ndarray:
        """The controls (steps, ncontrol) that hold `ldot` for one sample period, with the
        tension feed-forward (t_des: given by a batch, else computed here) and the pushes;
        also moves intvelocity setpoints in the state."""
        k, s, n = self.k, self.steps, self.n
        if self.tension_input:  # `ldot` is the commanded pulls
            want = np.asarray(ldot, dtype=float)
            lim = self.robot.force_limit
            if all(0.0 < x <= lim for x in want.tolist()):  # inside the band (0 excluded: its sign): as they are
                pull = want
            else:
                pull = np.minimum(np.maximum(want, 0.0), lim)  # a clip
                self.clipped += bool((pull != want).any())
            self._setpoints[k] = pull
            self._ctrl[0, :, :n] = -self._csign * pull
        elif self.taut:
            if t_des is None:
                t_des = self.tension_setpoint(self._out[k * s, : self.m])
            self._setpoints[k] = t_des
            if self._kp is None or self._remesh_on:  # velocity servo: force kv (c - Ldot) = kv (Ldot_cmd - Ldot) - t_des
                self._ctrl[0, :, :n] = self._csign * (ldot - t_des / self.robot.kv)
            else:  # intvelocity: move the length setpoints by the change of t_des (every segment's)
                self._rate_controls(ldot, 1.0)
                N = self.segments
                self._state0[0, self._act : self._act + n * N] -= np.tile(t_des - self._t_prev, N) / self._kp
                self._t_prev = t_des
        elif self._remesh_on:  # the drums' velocity servos
            self._ctrl[0, :, :n] = self._csign * np.asarray(ldot, dtype=float)
        else:
            self._rate_controls(ldot, self._csign)
        if self._remesh_on:
            self._remesh()
        if self._forks:
            row = self._out[k * s]
            self._turn_forks(row[: self.m], row[self.m : 2 * self.m])
        if self._pushes:
            t = (k * self.nstep + np.arange(self.nstep)) * (self.dt / self.sub)
            f = np.zeros((self.nstep, 2))
            for t0, dur, fx, fy in self._pushes:
                on = (t >= t0 - 1e-12) & (t < t0 + dur - 1e-12)
                f[on] += (fx, fy)
            self._ctrl[0, :, self._fx : self._fx + 2] = f
        return self._ctrl[0]

    def absorb(self, states: np.ndarray, sens: np.ndarray) -> np.ndarray:
        """Record one sample period's post-step states and sensors (every physics step);
        returns the new position."""
        k, s = self.k, self.steps
        base = k * s
        m = self.m
        rows = self._out[base + 1 : base + 1 + s]
        self._grid_rows(states, sens, rows)
        if self.sag:
            self._keep_shapes(base, states)
        self.k += 1
        t = (base + s) * self.dt
        warn = self._warnings()
        if warn:
            raise PlantError(f"MuJoCo warning by t={t:.3f} s: {', '.join(warn)}")
        if s == 1:  # one row: the same tests on its floats (numpy's cost is per call, on these few numbers)
            row = rows[0].tolist()
            finite = all(map(math.isfinite, row))
            if finite and all(map(operator.lt, self._lo, row)) and all(map(operator.lt, row[: self.npos], self._hi)):
                return self._out[base + s, :m].copy()
        if not np.isfinite(rows).all():
            raise PlantError(f"state became non-finite by t={t:.3f} s")
        pos = rows[:, 0 : self.npos]
        out = ((pos <= self.lo) | (pos >= self.hi)).any(axis=1)
        if out.any():  # left the frame inside the hold (and may have come back by its end)
            j = int(np.argmax(out))
            self.check(pos[j], (base + 1 + j) * self.dt)
        # the last row is among them: finite and inside, as `check` would find it
        return self._out[base + s, :m].copy()

    def _grid_rows(self, states: np.ndarray, sens: np.ndarray, out: np.ndarray) -> None:
        """The record's rows (..., steps, 2m + n) of one sample period's post-step states and
        sensors (..., nstep, ·), written into `out`: the state after each sub-th step, the force
        over it (leading axes: the runs of a group, which share this plant's layout)."""
        sub, m, n = self.sub, self.m, self.n
        if sub > 1:
            states, sens = states[..., sub - 1 :: sub, :], sens[..., sub - 1 :: sub, :]
        qpos = states[..., self._qpos : self._qpos + self._nq]
        qvel = states[..., self._qvel : self._qvel + self._nv]
        out[..., 0:m] = self._pose(qpos)
        out[..., m : 2 * m] = self._twist(qpos, qvel)
        # the record keeps −t (a pulling winch's actuator force); drums' sensors read +t
        out[..., 2 * m : 2 * m + n] = self._fsign * sens[..., self._force : self._force + n]
        if self.sag:  # the platform end's tension, the unstretched length (the segments' activations summed);
            # both ends also carry the cable's stretch damping (mjcf.add_cables: damper_i, a pull)
            damp = sens[..., self._dforce : self._dforce + n]  # <= 0: a pull
            out[..., 2 * m : 2 * m + n] += damp
            out[..., 2 * m + n : 2 * m + 2 * n] = -damp - sens[..., self._pforce : self._pforce + n]  # +t
            act = states[..., self._act : self._act + n * self.segments]
            out[..., 2 * m + 2 * n :] = act.reshape(act.shape[:-1] + (self.segments, n)).sum(axis=-2)
            if self._remesh_on:  # less the spool's run (reach + u)
                out[..., 2 * m + 2 * n :] -= self._spool_run + states[..., self._qpos + self._drum_q]

    @classmethod
    def hold_many(cls, plants: list, ldots: list) -> list:
        """`hold` for several physics plants at once: their tension setpoints (the closed
        form per plant, other methods in one `distribute` call per group of equal method
        and shape), their steps in one `mujoco.batch` rollout per group of equal layout
        (`_Sims`: from a group's first call on, its plants' states, controls, setpoints and
        records are rows of one array each, read and written in one operation each). Each
        entry is the plant's new pose or the PlantError that stopped it; the numbers equal
        those of `hold`, bitwise."""
        t_des: list = [None] * len(plants)
        same: dict = {}
        for i, pl in enumerate(plants):
            if pl.tension_input or not pl.taut:  # commanded tensions, or no feed-forward
                continue
            if pl.robot.tension_method == "closed_form":  # per plant: scalar or lean code
                t_des[i] = pl.tension_setpoint(pl._out[pl.k * pl.steps, : pl.m])
            else:
                same.setdefault((pl.robot.tension_method, pl.m, pl.n), []).append(i)
        for (method, _, _), idx in same.items():
            ps = [plants[i] for i in idx]
            W = np.stack([pl.known.structure_matrix(pl._out[pl.k * pl.steps, : pl.m]) for pl in ps])
            d = distribute(W, np.stack([pl.wrench_ff(pl._out[pl.k * pl.steps, : pl.m]) for pl in ps]),
                           np.array([[pl.t_min] for pl in ps]),
                           np.array([[pl.t_max] for pl in ps]), method)
            for j, (i, pl) in enumerate(zip(idx, ps)):
                t_des[i] = pl._setpoint(bool(d.feasible[j]), d.t[j])
        out: list = [None] * len(plants)
        for grp in _Plan.of(plants).groups:
            ps, sims, rows = grp.ps, grp.sims, grp.rows
            k0 = ps[0].k
            if grp.pulls and all(pl.k == k0 for pl in ps):
                # the commanded pulls of all in one clip (prepare's, row by row)
                want = np.array([ldots[i] for i in grp.idx], dtype=float)
                pull = np.minimum(np.maximum(want, 0.0), grp.flim)
                for pl, c in zip(ps, (pull != want).any(axis=1)):
                    pl.clipped += bool(c)
                sims.setpoints[rows, k0] = pull
                sims.ctrl[rows, :, : ps[0].n] = (-ps[0]._csign) * pull[:, None, :]
            else:
                for i, pl in zip(grp.idx, ps):
                    pl.prepare(ldots[i], t_des[i])
            for nstep, spec, js, sub, at, bounds in grp.calls:
                states, sens = sims.run(at, nstep, spec)
                for j, p in zip(js, cls._absorb_group(sub, states, sens, sims, at, bounds)):
                    out[grp.idx[j]] = p
        return out

    @classmethod
    def velocities(cls, plants: list):
        """The twists now (B, m) of plants that are rows of one batch at one sample, in one
        read (each row what `velocity()` gives); None where they are not."""
        sims, rows = _Sims.rows_of(plants, ordered=False)
        p0 = plants[0]
        if sims is None or not all(pl.k == p0.k for pl in plants):
            return None
        return sims.out[rows, p0.k * p0.steps, p0.m : 2 * p0.m].copy()

    @classmethod
    def _absorb_group(cls, ps: list, states: np.ndarray, sens: np.ndarray, sims: "_Sims", rows, bounds=None) -> list:
        """`absorb` for a group's runs (states (B, nstep, nstate), the rows `rows` of `sims`):
        the poses, twists and checks of all in one array where their layouts agree, written
        into the group's record in one operation (the same operations on the same numbers as
        `absorb`); a run whose rows fail a check or whose simulation warned, and every run of
        a group whose layouts differ, goes through `absorb` itself, for its error. Each entry
        is the run's new position or the PlantError that stopped it (`bounds`: the runs' lo
        and hi (B, 1, npos) stacked, where their layouts agree)."""
        p0 = ps[0]
        k0, lay = p0.k, p0._layout()[1]
        fast = (all([pl.k == k0 for pl in ps]) if bounds is not None
                else all(pl.k == k0 and pl._layout()[1] == lay for pl in ps))
        if fast:
            s, m = p0.steps, p0.m
            block = np.empty((len(ps), s, p0._out.shape[1]))
            p0._grid_rows(states, sens, block)
            pos = block[..., : p0.npos]
            lo, hi = bounds if bounds is not None else _bounds(ps)
            ok = (np.isfinite(block).all(axis=(1, 2)) & ((pos > lo) & (pos < hi)).all(axis=(1, 2))
                  & ~sims.warning[rows, :, 1].any(axis=1))
            if ok.all():
                base = k0 * s
                sims.out[rows, base + 1 : base + 1 + s] = block
                for j, pl in enumerate(ps):
                    if pl.sag:
                        pl._keep_shapes(base, states[j])
                    pl.k += 1
                return list(block[:, -1, :m].copy())
        out: list = []
        for j, pl in enumerate(ps):
            if not fast or not ok[j]:
                try:
                    out.append(pl.absorb(states[j], sens[j]))
                except PlantError as exc:
                    out.append(exc)
                continue
            base = pl.k * s
            pl._out[base + 1 : base + 1 + s] = block[j]
            if pl.sag:
                pl._keep_shapes(base, states[j])
            pl.k += 1
            out.append(pl._out[base + s, :m].copy())
        return out

    def _layout(self) -> tuple:
        """What a group of plants must share: to step in one rollout call (the steps, the
        control and state layout, the model's sizes), and to have their rows absorbed as one
        array (the grid, the pose layout, the state's and sensors' offsets). Kept once made
        (set_disturbances, which changes the control layout, clears it)."""
        if self._layout_key is None:
            mdl = self.model
            self._layout_key = (
                (self.nstep, self._control_spec, self._ctrl.shape[2], self._state0.shape[1], mdl.nq, mdl.nv, mdl.na,
                 mdl.nsensordata),
                (self.sub, self.steps, self.m, self.n, self.npos, self._free, self._qpos, self._qvel, self._force))
        return self._layout_key

    def _sims_key(self) -> tuple:
        """What plants must share to be rows of one batch (`_Sims`): the model's sizes and the
        shapes of the arrays stacked (the controls' width; the steps a sample may differ)."""
        mdl = self.model
        return (self._ctrl.shape[2], self._state0.shape[1], mdl.nq, mdl.nv, mdl.na, mdl.nu, mdl.nsensordata,
                self._out.shape, self._setpoints.shape, self.steps, self.m)

    def hold(self, ldot):
        self.prepare(ldot)
        sims, j = self._sims if self._sims is not None else (_Sims([self]), 0)
        states, sens = sims.run(np.array([j], dtype=np.int32) if sims.size > 1 else slice(None), self.nstep,
                                self._control_spec)
        return self.absorb(states[0], sens[0])

    def _tension(self, lo: int, hi: int) -> np.ndarray:
        """The cables' tension on the grid rows lo..hi−1, as a sensor on the cable reads it: the
        winch's pull (its actuator force sensor) plus what the drive's reflected inertia and
        viscous damping pass between winch and platform, t = τ + A l̈ + D l̇ (MuJoCo's tendon
        armature and damping; l̈ over each grid step, backward, 0 at the start). The drive's
        dry friction (a constraint force) is not in it. Torque winches with drums: the cable's
        own tension, its limit force (a slack cable reads 0, never a push)."""
        m = self.m
        t = 0.0 - self._out[lo:hi, 2 * m : 2 * m + self.n]
        A, D = self.robot.winch_armature, self.robot.winch_damping
        if self.drums or not (A or D):  # drums: the cable's own tension, read as it is
            return t
        first = max(lo - 1, 0)
        rows = self._out[first:hi]
        ldot = self.geo.cable_rates(rows[:, :m], rows[:, m : 2 * m])
        lddot = np.diff(ldot, axis=0, prepend=ldot[:1]) / self.dt
        k = lo - first
        return t + A * lddot[k:] + D * ldot[k:]

    def observe(self):
        k = self.k * self.steps
        row = self._out[k]
        m = self.m
        return {"lengths": self.geo.lengths(row[0:m]), "tensions": self._tension(k, k + 1)[0],
                "velocity": row[m : 2 * m].copy()}

    def velocity(self) -> np.ndarray:
        """The twist now: observe()'s "velocity" alone (what a batched model-based law reads)."""
        row = self._out[self.k * self.steps]
        return row[self.m : 2 * self.m].copy()

    def held(self) -> dict:
        """The last sample period on the dense grid: position (steps + 1, m) and tension
        (steps + 1, n) from its start to its end, and the twist at its end."""
        base, m = (self.k - 1) * self.steps, self.m
        rows = self._out[base : base + self.steps + 1]
        return {"position": rows[:, :m].copy(), "velocity": rows[-1, m : 2 * m].copy(),
                "tension": self._tension(base, base + self.steps + 1)}

    def dense(self):
        out = self._out[: self.k * self.steps + 1]
        m = self.m
        p, v = out[:, 0:m], out[:, m : 2 * m]
        return {
            "position": p.copy(),
            "lengths": self.geo.lengths(p),
            "rates": self.geo.cable_rates(p, v),
            "tension": self._tension(0, len(out)),  # +0.0 where slack
            "t_min": self.t_min if self.taut else 0.0,
            "t_max": self.t_max,
            "infeasible_samples": self.infeasible,
            "clipped_samples": self.clipped,
            "tension_setpoint": self._setpoints[: self.k].copy(),
            **(self._sag_dense(out) if self.sag else {}),
        }

    def _sag_dense(self, out: np.ndarray) -> dict:
        """Cables with mass: the platform end's tension and the unstretched length on the
        dense grid (M, n), and the cables' shapes (S, n, N + 1, 3) anchor to attachment at the
        kept rows' times t_shape (S,)."""
        m, n = self.m, self.n
        kept = [(r, p) for r, p in self._shapes if r < len(out)]
        rows = np.array([r for r, _ in kept], dtype=int)
        B = self.geo.attachment_points(out[rows, :m]).reshape(len(rows), n, 1, 3)
        A = np.broadcast_to(self.geo.A[None, :, None, :], (len(rows), n, 1, 3))
        nodes = np.array([p for _, p in kept]).reshape(len(rows), n, self.segments - 1, 3)
        return {"platform_tension": out[:, 2 * m + n : 2 * m + 2 * n].copy(),
                "rest_length": out[:, 2 * m + 2 * n :].copy(),
                "cable_shape": np.concatenate([A, nodes, B], axis=2), "t_shape": rows * self.dt}


def _bounds(ps: list) -> tuple:
    """The plants' position bounds stacked: lo and hi (B, 1, npos)."""
    return np.array([pl.lo for pl in ps])[:, None, :], np.array([pl.hi for pl in ps])[:, None, :]


class _Plan:
    """How `hold_many` steps a list of plants: its groups of one batch each (`_Sims`; plants of
    one `_sims_key`), each with the rollout calls of its rows (one per number of steps and
    control layout). Made for a list of plants and kept on its first plant while the list
    and their batches stay the same (a loop's every sample, until a run stops)."""

    class Group:
        def __init__(self, plants: list, idx: list):
            self.idx, self.ps = idx, [plants[i] for i in idx]
            self.sims, self.rows = _Sims.of(self.ps)
            # commanded pulls, no pushes: prepare's clip for all in one operation
            # (prepare's other work: caster pulleys' forks, a drum's re-meshing)
            self.pulls = all(pl.tension_input and not pl._pushes and not pl._forks and not pl._remesh_on
                             for pl in self.ps)
            self.flim = self.sims.flim[self.rows]
            by: dict = {}
            for j, pl in enumerate(self.ps):
                by.setdefault(pl._layout()[0], []).append(j)
            self.calls = []
            for (nstep, spec, *_), js in by.items():
                sub = self.ps if len(js) == len(self.ps) else [self.ps[j] for j in js]
                at = self.rows if len(js) == len(self.ps) else np.array([pl._sims[1] for pl in sub], dtype=np.int32)
                one = len({pl._layout()[1] for pl in sub}) == 1
                self.calls.append((nstep, spec, js, sub, at, _bounds(sub) if one else None))

    def __init__(self, plants: list):
        groups: dict = {}
        for i, pl in enumerate(plants):
            groups.setdefault(pl._sims_key(), []).append(i)
        self.groups = [_Plan.Group(plants, idx) for idx in groups.values()]
        self.plants = list(plants)
        self.sims = [pl._sims for pl in plants]
        self.layouts = [pl._layout_key for pl in plants]

    @staticmethod
    def of(plants: list) -> "_Plan":
        """The plan made for this list of plants while it still holds (the same plants in the
        same order, their batches and layouts unchanged), else a new one."""
        plan = getattr(plants[0], "_plan", None)
        if (plan is None or len(plan.plants) != len(plants) or not all(map(operator.is_, plan.plants, plants))
                or not all(map(operator.is_, plan.sims, (pl._sims for pl in plants)))
                or not all(map(operator.is_, plan.layouts, (pl._layout_key for pl in plants)))):
            plan = _Plan(plants)
            plants[0]._plan = plan
        return plan


class _Sims:
    """Physics plants stepped by one `mujoco.batch.Batch`, one simulation each, on the
    calling thread, on one MjData (a persistent batch keeps one per simulation, 13 MB of
    arena each for kntu, and was no faster). A plant's state is its simulation's row of the batch's states
    (mjSTATE_INTEGRATION: the solver's warm start goes on from one hold to the next, as in
    one mj_step loop), and its warnings are its own (the batch counts them per simulation).
    Its controls (1, nstep, ncontrol), record (size, 2m + n) and setpoints (n_samples, n)
    are views of a row of one array each, so that a group's call reads and writes each in
    one operation; every method of a plant works on its views as on its own arrays."""

    def __init__(self, ps: list):
        mj = ps[0]._mj
        self.batch = mjbatch.Batch(ps[0].model, len(ps), nthread=1)
        self.batch.set_models([pl.model for pl in ps])
        self.state, self.warning = self.batch.state, self.batch.warning
        self.state[:] = np.concatenate([pl._state0 for pl in ps])
        # the controls of the most steps a sample among them; each plant's view its own steps
        self.ctrl = np.zeros((len(ps), max(pl.nstep for pl in ps), ps[0]._ctrl.shape[2]))
        for j, pl in enumerate(ps):
            self.ctrl[j, : pl.nstep] = pl._ctrl[0]
        self.out = np.stack([pl._out for pl in ps])
        self.setpoints = np.stack([pl._setpoints for pl in ps])
        self.flim = np.array([[pl.robot.force_limit] for pl in ps], dtype=float)
        self.size = len(ps)
        self._record = int(mj.mjtState.mjSTATE_FULLPHYSICS)  # recorded after each step: the grid's poses
        self._buffers: dict = {}
        self._mj, self._model, self._data, self._sub = mj, ps[0].model, None, ps[0].sub  # _step_one's
        for j, pl in enumerate(ps):
            pl._state0, pl._ctrl = self.state[j : j + 1], self.ctrl[j : j + 1, : pl.nstep]
            pl._out, pl._setpoints = self.out[j], self.setpoints[j]
            pl._sims = (self, j)

    @staticmethod
    def of(ps: list) -> tuple:
        """(the _Sims of a group of plants of one `_sims_key`, the rows of `ps` in it: a slice
        where they are all its rows in order, else the rows' indices). A group whose plants
        are not rows of one _Sims in order (its first call, a plant reset since) gets a new
        one, their states and records carried over."""
        sims, rows = _Sims.rows_of(ps)
        return (sims, rows) if sims is not None else (_Sims(ps), slice(None))

    @staticmethod
    def rows_of(ps: list, ordered: bool = True) -> tuple:
        """(the _Sims whose rows `ps` are, their rows: a slice where they are all its rows in
        order, else their indices), or (None, None) where they are not rows of one _Sims (in
        increasing order, where `ordered`: a batch rollout's ids). One batch's plants share
        their steps a sample and coordinates (`_sims_key`)."""
        first = ps[0]._sims
        if first is None:
            return None, None
        sims, at = first[0], []
        for pl in ps:
            if pl._sims is None or pl._sims[0] is not sims or (ordered and at and pl._sims[1] <= at[-1]):
                return None, None
            at.append(pl._sims[1])
        return sims, slice(None) if at == list(range(sims.size)) else np.array(at, dtype=np.int32)

    def run(self, rows, nstep: int, spec: int) -> tuple:
        """Step the simulations `rows` (a slice of all, or sorted indices) `nstep` times under
        their controls; (states (B, nstep, nstate), sensordata (B, nstep, nsensordata)) after
        each step (a simulation that warns stops stepping: its later rows repeat its last)."""
        if self.size == 1 and nstep <= DIRECT_STEPS:
            return self._step_one(nstep, spec)
        ids = None if isinstance(rows, slice) else rows
        n = self.size if ids is None else len(ids)
        buf = self._buffers.get((n, nstep))
        ctrl = self.ctrl[:, :nstep] if ids is None else self.ctrl[ids, :nstep]
        got = self.batch.rollout(nstep, ctrl, control_spec=spec,
                                 record=(self._record, "sensordata"), ids=ids, out=buf)
        self._buffers[(n, nstep)] = got
        return got[self._record], got["sensordata"]

    def _step_one(self, nstep: int, spec: int) -> tuple:
        """`run` for a lone simulation of few steps a sample: what the rollout does, in
        mj_step calls on one MjData: the state set from the batch's row, each step's controls
        set before it, the state and sensors recorded after it (where the controls stay the
        same over the sample, mj_step(nstep=sub) between the grid's points, which are all that
        the plant reads: the rows between them stay zero), the state and the warning counters
        written back. Where a warning counter rose, the sample is stepped again one step at a
        time from its start, as the rollout steps it: the simulation stops at that step and its
        later records repeat its last. The same numbers, bitwise (tested), without the
        rollout's fixed cost per call."""
        mj, m = self._mj, self._model
        if self._data is None:
            self._data = d = mj.MjData(m)
            self._integration = int(mj.mjtState.mjSTATE_INTEGRATION)
            self._ctrl_only = int(mj.mjtState.mjSTATE_CTRL)
            # views of the MjData's arrays (valid while it lives): its warning counters, controls, sensors
            self._wnum, self._dctrl, self._dsens = d.warning.number, d.ctrl, d.sensordata
            self._written = None  # the state row as this MjData last wrote it (bytes)
        d, wnum, dsens = self._data, self._wnum, self._dsens
        buf = self._buffers.get((1, nstep))
        if buf is None:
            buf = self._buffers[(1, nstep)] = (np.zeros((1, nstep, mj.mj_stateSize(m, self._record))),
                                               np.zeros((1, nstep, m.nsensordata)))
        states, sens = buf[0][0], buf[1][0]
        row = self.state[0]
        # the checks below compare bytes: bitwise equal is what they ask, at a tenth of numpy's cost
        if row.tobytes() != self._written:  # the row moved since this MjData wrote it (a reset, a setpoint)
            mj.mj_setState(m, d, row, self._integration)
        before = self.warning[0, :, 1].tobytes()  # the MjData's counters: written back whenever they rise
        ctrl, record, sub = self.ctrl[0], self._record, self._sub
        steady = nstep == 1
        if not steady and nstep % sub == 0:
            c = ctrl.tobytes()
            w = len(c) // nstep
            steady = c == c[:w] * nstep  # every step's controls the first's, bit for bit
        if steady:
            if spec == self._ctrl_only:
                self._dctrl[:] = ctrl[0]
            else:
                mj.mj_setState(m, d, ctrl[0], spec)
            for j in range(sub - 1, nstep, sub):
                mj.mj_step(m, d, nstep=sub)
                mj.mj_getState(m, d, states[j], record)
                sens[j] = dsens
            if wnum.tobytes() != before:  # step it again as the rollout does
                wnum[:] = self.warning[0, :, 1]
                mj.mj_setState(m, d, row, self._integration)
                self._each_step(d, nstep, ctrl, spec, states, sens, before)
        else:
            self._each_step(d, nstep, ctrl, spec, states, sens, before)
        mj.mj_getState(m, d, row, self._integration)
        self._written = row.tobytes()
        if wnum.tobytes() != before:
            self.warning[0, :, 0], self.warning[0, :, 1] = d.warning.lastinfo, wnum
        return buf

    def _each_step(self, d, nstep: int, ctrl, spec: int, states, sens, before: bytes) -> None:
        mj, m, wnum = self._mj, self._model, self._wnum
        for j in range(nstep):
            mj.mj_setState(m, d, ctrl[j], spec)
            mj.mj_step(m, d)
            mj.mj_getState(m, d, states[j], self._record)
            sens[j] = self._dsens
            if wnum.tobytes() != before:
                states[j + 1 :], sens[j + 1 :] = states[j], sens[j]
                break


def make_plant(spec: str, robot: RobotConfig, ts: float, n_samples: int, params=None):
    """A fresh plant for a registered name or a user class spec."""
    name = plants.resolve(spec)
    cls = plants.get(name)
    if getattr(cls, "Params", None) is None:
        return plants.make(name, robot, ts, n_samples)
    return plants.make(name, robot, ts, n_samples, params if params is not None else plants.default_params(name))
