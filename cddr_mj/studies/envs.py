"""Gymnasium environments: `import cddr_mj.envs` registers `cddr_mj/CableRobot-v0`.

    env = gymnasium.make("cddr_mj/CableRobot-v0", robot="kntu", scenario="square", plant="physics")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

One step is one controller sample period (Ts): the action, the n cable rates L̇ (m/s,
within ±max_rate, the winch limit), is held for it, as the loop of `simulate` holds a
controller's command. The observation is one flat vector: the pose (m), its velocity
(m), the cable lengths (n), the tensions (n; zeros on the kinematic plant), the reference
and its rate (m each); `info["layout"]` names its slices. The reward of a step is
−w_e·∫ e² dt over the period (the ISE of its dense grid, every coordinate) − w_t·(the
fraction of the period's grid points with a cable outside [t_min, t_max], a slack one
included, by analysis.metrics' 1 mN rules); summed over an
episode, the first term is −w_e times the run's ISE. An episode is the scenario's
duration (truncated), ended early (terminated) when the plant stops (runaway, NaN).
`render_mode="rgb_array"` gives a frame of the current state from the robot's camera, drawn
as the videos are (outputs/painter.py): the platform, its cables shaded by tension and the
reference's position; without GL it is drawn by the 2-D path.
`gymnasium.make_vec(..., vectorization_mode="vector_entry_point")` gives
`CableRobotVectorEnv`: B physics plants stepped together by one `mujoco.batch` rollout per
sample period (the batched physics of the studies)."""

from __future__ import annotations

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as exc:  # pragma: no cover - the message is the point
    raise ImportError("cddr_mj.envs needs gymnasium: pip install 'cddr_mj[rl]' (or pip install gymnasium)") from exc

from cddr_mj.analysis.metrics import SLACK_TENSION, slack
from cddr_mj.model.config import DEFAULT_CONTROLLERS, DEFAULT_SCENARIO
from cddr_mj.core.errors import ConfigError
from cddr_mj.core.registry import force_plant
from cddr_mj.sim.plants import PlantError, make_plant
from cddr_mj.control.references import run_reference
from cddr_mj.pipeline import api
from cddr_mj.outputs.painter import RobotView
from cddr_mj.outputs.rendering import GLUnavailable, select_backend, set_no_gl

ENV_ID = "cddr_mj/CableRobot-v0"


def _config(robot, scenario, plant, duration, config, winch=None):

    kw = dict(config or {})
    if duration is not None:
        kw["duration"] = duration
    if winch is not None:
        kw["winch"] = winch
    # the controllers do not run (the agent is the controller); the config needs one
    return api.config(scenario, robot=robot, plants=(plant or force_plant(),), controllers=DEFAULT_CONTROLLERS[:1],
                      video=False, figures=False, **kw)


def _weights(w) -> tuple[float, float]:
    try:
        w_e, w_t = (float(x) for x in w)
    except (TypeError, ValueError):
        raise ConfigError(f"reward_weights must be two numbers (w_e, w_t), got {w!r}") from None
    if not (np.isfinite(w_e) and np.isfinite(w_t)):
        raise ConfigError(f"reward_weights must be finite, got ({w_e!r}, {w_t!r})")
    return w_e, w_t


def _positive(name: str, v) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number > 0, got {v!r}") from None
    if not (np.isfinite(x) and x > 0):
        raise ConfigError(f"{name} must be a finite number > 0, got {v!r}")
    return x


def _size(name: str, v) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= 8192:
        raise ConfigError(f"{name} must be a whole number of pixels in 1..8192, got {v!r}")
    return int(v)


class _Episode:
    """One run's plant, reference and grid, driven a sample period at a time."""

    def __init__(self, cfg, plant_name: str):

        self.cfg = cfg
        self.geo = cfg.robot.geometry
        self.ref = run_reference(cfg)
        self.plant_name = plant_name
        self.make = lambda: make_plant(plant_name, cfg.robot, cfg.timing.ts, cfg.n_samples, cfg.plant_params[plant_name])
        self.steps = cfg.steps_per_sample
        self.dt = cfg.robot.timestep
        self.plant = None
        self.tensions = cfg.physics.winch == "torque" and force_plant() == plant_name  # the action: tensions

    def reset(self):
        self.plant = self.make()
        if self.tensions:
            self.plant.set_input("tensions")
        p = self.plant.reset(np.asarray(self.cfg.scenario.start, dtype=float))
        self.k = 0
        return p


COLOUR = (0.1, 0.35, 0.8)  # the platform in the env's frames: the model's own colour


class CableRobotEnv(gym.Env):
    """Any robot (library name or robot file), any scenario, the kinematic or the physics plant."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, robot: str = "cddr4", scenario: str = DEFAULT_SCENARIO, plant: str | None = None,
                 duration: float | None = 20.0, reward_weights=(1.0, 1.0), max_rate: float = 1.0,
                 render_mode: str | None = None, width: int = 480, height: int = 360, config: dict | None = None,
                 winch: str | None = None):
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.w_e, self.w_t = _weights(reward_weights)
        self.max_rate = _positive("max_rate", max_rate)
        width, height = _size("width", width), _size("height", height)
        if render_mode == "rgb_array":
            try:
                select_backend()  # before MuJoCo is imported
            except GLUnavailable as exc:  # no GL: the frames' 2-D path draws the backdrop too
                set_no_gl(str(exc))
        self.cfg = _config(robot, scenario, plant, duration, config, winch)
        self.render_mode = render_mode
        self._ep = _Episode(self.cfg, self.cfg.plant_names[0])
        geo = self._ep.geo
        self.m, self.n = geo.m, geo.n
        if self._ep.tensions:  # torque winches: the action is the n cable tensions, N, within [0, force limit]
            self.action_lo, self.action_hi = 0.0, float(self.cfg.physics.force_limit)
        else:
            self.action_lo, self.action_hi = -self.max_rate, self.max_rate
        self.action_space = spaces.Box(self.action_lo, self.action_hi, (self.n,), dtype=np.float64)
        # finite bounds: the robot's box (1 m beyond it), angles to ±4π, 100 m/s, the frame's
        # diagonal twice, the winch force limit
        lo, hi = (np.asarray(b, dtype=float) for b in geo.bounds)
        pose_lo = np.concatenate([lo - 1.0, np.full(self.m - geo.npos, -4 * np.pi)])
        pose_hi = np.concatenate([hi + 1.0, np.full(self.m - geo.npos, 4 * np.pi)])
        vel = np.full(self.m, 100.0)
        reach = 2.0 * float(np.linalg.norm(np.ptp(geo.A, axis=0))) + 2.0
        force = float(self.cfg.physics.force_limit)
        self.observation_space = spaces.Box(
            np.concatenate([pose_lo, -vel, np.zeros(self.n), np.zeros(self.n), pose_lo, -vel]),
            np.concatenate([pose_hi, vel, np.full(self.n, reach), np.full(self.n, force), pose_hi, vel]),
            dtype=np.float64)
        m, n = self.m, self.n
        self.layout = {"pose": slice(0, m), "velocity": slice(m, 2 * m), "lengths": slice(2 * m, 2 * m + n),
                       "tensions": slice(2 * m + n, 2 * m + 2 * n), "reference": slice(2 * m + 2 * n, 3 * m + 2 * n),
                       "reference_rate": slice(3 * m + 2 * n, 4 * m + 2 * n)}
        self.coords = geo.coords
        self._size = (width, height)
        self._renderer = None

    # --- the loop -------------------------------------------------------------------------
    def _obs(self, p, v):
        ep = self._ep
        extra = ep.plant.observe()
        t = ep.k * self.cfg.timing.ts
        pd, pd_dot = (np.asarray(a, dtype=float) for a in ep.ref(np.array([t])))
        ten = extra.get("tensions")
        return np.concatenate([p, v, extra["lengths"], np.zeros(self.n) if ten is None else ten, pd[0], pd_dot[0]])

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        p = self._ep.reset()
        self._terminated = False
        self._p, self._v = p, np.zeros(self.m)
        return self._obs(p, self._v), {"layout": dict(self.layout), "coords": self.coords, "t": 0.0}

    def _check_running(self) -> None:
        ep = self._ep
        if ep.plant is None:
            raise gym.error.ResetNeeded("CableRobotEnv: call reset() before step()")
        if ep.k >= self.cfg.n_samples:
            raise gym.error.ResetNeeded(f"CableRobotEnv: the episode ended at t = {ep.k * self.cfg.timing.ts:g} s "
                                        "(truncated); call reset() before step()")
        if self._terminated:
            raise gym.error.ResetNeeded("CableRobotEnv: the episode ended (terminated: the plant stopped); "
                                        "call reset() before step()")

    def _action(self, action) -> np.ndarray:
        """The action as n finite cable rates (or, on torque winches, tensions), clipped to the
        action space."""
        what = "tensions (N)" if self._ep.tensions else "rates (m/s)"
        try:
            a = np.asarray(action, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"action must be {self.n} cable {what}, got {action!r}") from None
        if a.size != self.n:
            raise ValueError(f"action must be {self.n} cable {what}, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite cable {what}, got {a.reshape(-1).tolist()}")
        return np.clip(a.reshape(self.n), self.action_lo, self.action_hi)

    def step(self, action):

        self._check_running()
        ep = self._ep
        a = self._action(action)
        try:
            ep.plant.hold(a)
        except PlantError as exc:
            return self._stopped(exc)
        return self._after_hold()

    def _stopped(self, exc):
        """The plant stopped inside the period: the episode ends (terminated) with a penalty."""
        self._ep.k += 1
        self._terminated = True
        return self._obs(self._p, self._v), -1e3, True, False, {"error": str(exc), "t": self._ep.k * self.cfg.timing.ts}

    def _after_hold(self):
        """The step's result once the plant has held the action for one period (the env's
        and the vector env's)."""
        ep = self._ep
        held = ep.plant.held()
        k0 = ep.k
        ep.k += 1
        t = (k0 * ep.steps + np.arange(ep.steps + 1)) * ep.dt
        pd = np.asarray(ep.ref(t)[0], dtype=float)
        e = ep.geo.pose_error(pd, held["position"])
        ise = float(np.sum(np.trapezoid(e ** 2, t, axis=0)))
        band = 0.0
        ten = held.get("tension")
        if ten is not None and self.cfg.physics.taut:
            # outside the band: below t_min (or slack, where t_min is within the 1 mN rule of 0, as
            # kntu's 1 mN is) or above t_high, by metrics' rules
            out = ((ten < self.cfg.physics.pretension - SLACK_TENSION) | slack(ten)
                   | (ten > self.cfg.physics.t_high + SLACK_TENSION))
            band = float(np.mean(out[1:].any(axis=1)))
        self._p, self._v = held["position"][-1].copy(), held["velocity"]
        reward = -self.w_e * ise - self.w_t * band
        truncated = ep.k >= self.cfg.n_samples
        info = {"ise": ise, "outside_band": band, "t": ep.k * self.cfg.timing.ts}
        return self._obs(self._p, self._v), reward, False, truncated, info

    # --- frames ---------------------------------------------------------------------------
    def render(self):
        if self.render_mode != "rgb_array":
            return None

        if self._ep.plant is None:
            raise gym.error.ResetNeeded("CableRobotEnv: call reset() before render()")
        if self._renderer is None:  # the video's painter: with GL its backdrop is MuJoCo's, without it 2-D
            w, h = self._size
            self._renderer = RobotView(self.cfg.robot, w, h)
        ten = self._ep.plant.observe().get("tensions")
        t = self._ep.k * self.cfg.timing.ts
        pd = np.asarray(self._ep.ref(np.array([t]))[0], dtype=float)[0]
        tensions = np.zeros(self.n) if ten is None else np.asarray(ten, dtype=float)
        return self._renderer.snapshot([self._p], [tensions], [COLOUR], reference=pd,
                                       t_high=float(self.cfg.physics.t_high))

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class CableRobotVectorEnv(gym.vector.VectorEnv):
    """B copies of the physics environment stepped together: each step advances all B with
    the physics plant's `hold_many` (one `mujoco.batch` rollout, as in the studies' loop).
    Autoreset: an episode that ends is reset at the next step (gymnasium's next-step mode)."""

    metadata = {"autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 2, robot: str = "cddr4", scenario: str = DEFAULT_SCENARIO,
                 plant: str | None = None, duration: float | None = 20.0, reward_weights=(1.0, 1.0),
                 max_rate: float = 1.0, config: dict | None = None, render_mode=None, winch: str | None = None):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ConfigError(f"num_envs must be a whole number >= 1, got {num_envs!r}")
        plant = plant or force_plant()
        if plant != force_plant():
            raise ConfigError("the vectorised environment steps the physics plant (mujoco.batch); "
                              "use gymnasium.make_vec(..., vectorization_mode='sync') for others")
        self.envs = [CableRobotEnv(robot, scenario, plant, duration, reward_weights, max_rate, None, config=config,
                                   winch=winch) for _ in range(num_envs)]
        e0 = self.envs[0]
        self.num_envs = num_envs
        self.single_action_space, self.single_observation_space = e0.action_space, e0.observation_space
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, num_envs)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, num_envs)
        self._done = np.zeros(num_envs, dtype=bool)
        self.render_mode = None

    def reset(self, *, seed=None, options=None):
        seeds = [None] * self.num_envs if seed is None else [seed + i for i in range(self.num_envs)]
        out = [e.reset(seed=s) for e, s in zip(self.envs, seeds)]
        self._done[:] = False
        return np.stack([o for o, _ in out]), {"t": np.zeros(self.num_envs)}

    def step(self, actions):

        if any(e._ep.plant is None for e in self.envs):
            raise gym.error.ResetNeeded("CableRobotVectorEnv: call reset() before step()")
        actions = np.asarray(actions, dtype=float)
        n = self.envs[0].n
        if actions.size != self.num_envs * n:
            raise ValueError(f"actions must be ({self.num_envs}, {n}): {n} cable rates per environment, "
                             f"got shape {actions.shape}")
        if not np.all(np.isfinite(actions)):
            raise ValueError("actions must be finite cable rates (m/s)")
        actions = actions.reshape(self.num_envs, n)
        obs, rew = [], np.zeros(self.num_envs)
        term, trunc = np.zeros(self.num_envs, dtype=bool), np.zeros(self.num_envs, dtype=bool)
        live = [i for i in range(self.num_envs) if not self._done[i]]
        for i in range(self.num_envs):
            if self._done[i]:
                self.envs[i].reset()
        plants = [self.envs[i]._ep.plant for i in live]
        held = type(plants[0]).hold_many(plants, [np.clip(actions[i], self.envs[i].action_lo, self.envs[i].action_hi)
                                                  for i in live]) if plants else []
        results = {}
        for i, p in zip(live, held):
            env = self.envs[i]
            results[i] = env._stopped(p) if isinstance(p, PlantError) else env._after_hold()
        for i in range(self.num_envs):
            if i in results:
                o, r, te, tr, _ = results[i]
            else:
                o, r, te, tr = self.envs[i]._obs(self.envs[i]._p, self.envs[i]._v), 0.0, False, False
            obs.append(o)
            rew[i], term[i], trunc[i] = r, te, tr
        self._done = term | trunc
        return np.stack(obs), rew, term, trunc, {}

    def close(self, **kwargs):
        for e in self.envs:
            e.close()


gym.register(id=ENV_ID, entry_point="cddr_mj.studies.envs:CableRobotEnv", vector_entry_point="cddr_mj.studies.envs:CableRobotVectorEnv")
