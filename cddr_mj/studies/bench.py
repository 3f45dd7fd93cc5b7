"""Benchmarks: each prints a ratio against a baseline run side by side in this process.

    python -m cddr_mj.bench [physics] [cables] [robots] [model_based] [convergence] [fuzzy] [video] [pipeline] [study]
                            [memory]
                                                                     (default: all)
"""

from __future__ import annotations

import dataclasses
import warnings
import subprocess
import threading
import concurrent.futures as cf
import multiprocessing as mp
import resource
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from cddr_mj.analysis.metrics import ise
from cddr_mj.sim.simulation import simulate_many
from cddr_mj.model.config import DEFAULT_CONTROLLERS, RobotConfig, RunConfig, ScenarioConfig
from cddr_mj.pipeline.experiment import run_all, validate
from cddr_mj.model.mjcf import build_model, has_drums, pose_to_qpos
from cddr_mj.outputs.rendering import select_backend
from cddr_mj.core.errors import ConfigError
from cddr_mj.model.robot import field_library, library, load_robot
from cddr_mj.sim.simulation import simulate
from cddr_mj.sim.plants import make_plant
from cddr_mj.model.tension import METHODS, distribute
from cddr_mj.outputs.video import Composer, encode, frame_indices, write_video
from cddr_mj.pipeline import api
from cddr_mj.control import fuzzy
from cddr_mj.core.lazy import mujoco
from cddr_mj.core.lazy import fuzzy_control as ctrl
from cddr_mj.core.lazy import mujoco_batch
def _best(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


PHYSICS_GOAL = {"pi": 1.3, "smc": 1.3, "fuzzy_smc": 1.5}  # the closed loop against raw mj_step


def _physics_case(robot: str, duration: float, substeps: int = 0) -> None:

    cfg = api.config("square", robot=robot, duration=duration, substeps=substeps, video=False, figures=False)
    r = cfg.physics
    steps = int(round(cfg.scenario.duration / r.physics_step))  # the physics steps the runs take
    m = build_model(r)
    q0 = pose_to_qpos(r.plant_geometry, cfg.scenario.start)

    def raw():
        d = mujoco.MjData(m)
        d.qpos[: len(q0)] = q0
        d.ctrl[:] = -0.001
        mujoco.mj_step(m, d, nstep=steps)

    loops = [lambda c=c: simulate(cfg, c, "physics") for c in cfg.controller_names]
    t_raw, *t_loop = _side_by_side([raw, *loops], 3)
    print(f"physics {robot}, {r.integrator} at {r.physics_step * 1e3:g} ms, {duration:g} s: raw mj_step x{steps}: "
          f"{t_raw:.3f} s (each the best of 3 rounds taken in turn)")
    for c, t in zip(cfg.controller_names, t_loop):
        print(f"  closed loop {c:<9} on physics: {t:.3f} s  ratio {t / t_raw:.2f}x  (goal <= {PHYSICS_GOAL.get(c, 1.5)}x)")
    for c in cfg.controller_names:
        t = _best(lambda: simulate(cfg, c, "kinematic"), repeat=2)
        print(f"  closed loop {c:<9} on kinematic (Dormand-Prince): {t:.3f} s  ratio to raw physics {t / t_raw:.2f}x  "
              f"(goal <= 1.0x)")


def _side_by_side(fns, repeat: int) -> list[float]:
    """The best of `repeat` rounds of each function, the rounds taken in turn (the machine's
    drift then weighs on all alike)."""
    best = [float("inf")] * len(fns)
    for _ in range(repeat):
        for i, fn in enumerate(fns):
            best[i] = min(best[i], _best(fn, repeat=1))
    return best


def bench_physics() -> None:
    """The closed loop against raw mj_step of the same physics steps: the paper's robot at the
    default step and at 1 ms (substeps 1), and every other library robot at its default."""

    _physics_case("cddr4", 110.0)
    _physics_case("cddr4", 110.0, substeps=1)
    for name in library():
        if name != "cddr4":
            _physics_case(name, 20.0)


CONVERGENCE_STEPS = (1e-3, 5e-4, 2.5e-4, 1e-4)  # s
CONVERGENCE_REFERENCE = ("RK4", 5e-5)
CONVERGENCE_TOL = 0.005  # |ΔISE| / ISE


def convergence_table(duration: float = 20.0, integrators=("implicitfast", "implicit", "RK4"),
                      steps=CONVERGENCE_STEPS, controllers=None, cases=None, out=print) -> list[dict]:
    """ISE x and y of each controller on the physics plant at each (integrator, step) against
    RK4 at 0.05 ms, for the horizontal and the vertical plane, step and square. Returns one
    row per (case, controller, integrator, step) with the worst relative error of x and y."""

    controllers = tuple(controllers or DEFAULT_CONTROLLERS)
    cases = tuple(cases or [(k, p) for p in ("horizontal", "vertical") for k in ("step", "square")])

    def one(kind, plane, c, integrator, dt):
        cfg = api.config(kind, duration=duration, plants=("physics",), controllers=(c,), plane=plane,
                         integrator=integrator, timestep=dt, substeps=1, video=False, figures=False)
        t = time.perf_counter()
        r = simulate(cfg, c, "physics")
        return ise(r.t_dense, r.reference_dense - r.position_dense), time.perf_counter() - t

    rows = []
    for kind, plane in cases:
        for c in controllers:
            ref, t_ref = one(kind, plane, c, *CONVERGENCE_REFERENCE)
            out(f"{kind:6s} {plane:10s} {c:9s} reference RK4 0.05 ms: ISE x {ref[0]:.8g} y {ref[1]:.8g} ({t_ref:.2f} s)")
            for integrator in integrators:
                for dt in steps:
                    v, el = one(kind, plane, c, integrator, dt)
                    rel = (v - ref) / ref
                    worst = float(rel[np.argmax(np.abs(rel))])
                    rows.append({"scenario": kind, "plane": plane, "controller": c, "integrator": integrator,
                                 "timestep": dt, "ise_x": float(v[0]), "ise_y": float(v[1]), "rel_error": worst,
                                 "seconds": el})
                    out(f"    {integrator:12s} {dt * 1e3:5.2f} ms  ISE x {v[0]:.8g} y {v[1]:.8g}  "
                        f"ΔISE {100 * worst:+7.3f} %  {el:6.2f} s")
    return rows


def bench_convergence() -> None:
    """The time-step convergence of the physics ISE (the honest-numbers issue): prints every
    row, then per (integrator, step) the worst |ΔISE| over every case and controller with the
    mean time a run, and the cheapest that keeps |ΔISE| <= 0.5 %."""
    rows = convergence_table()
    print("\n| integrator | step (ms) | worst |ΔISE| | mean time a 20 s run (s) |\n|---|---|---|---|")
    best = None
    for integrator in ("implicitfast", "implicit", "RK4"):
        for dt in CONVERGENCE_STEPS:
            sel = [r for r in rows if r["integrator"] == integrator and r["timestep"] == dt]
            worst = max(abs(r["rel_error"]) for r in sel)
            secs = sum(r["seconds"] for r in sel) / len(sel)
            print(f"| {integrator} | {dt * 1e3:g} | {100 * worst:.3f} % | {secs:.3f} |")
            if worst <= CONVERGENCE_TOL and (best is None or secs < best[2]):
                best = (integrator, dt, secs)
    if best:
        print(f"cheapest within {100 * CONVERGENCE_TOL:g} %: {best[0]} at {best[1] * 1e3:g} ms ({best[2]:.3f} s a run)")


def bench_tension(poses: int = 200) -> None:
    """Time per pose of each tension distribution on the paper's robot and IPAnema 1 (8 cables,
    6 DOF: n = m + 2, where the polygon method applies), poses near home, against the
    closed form; with the share of poses each finds feasible."""

    for name in ("cddr4", "ipanema1"):
        g = load_robot(name)
        P = np.asarray(g.home) + np.random.default_rng(0).uniform(-0.1, 0.1, (poses, g.m))
        W, w = g.structure_matrix(P), g.gravity_wrench()
        base = _best(lambda: distribute(W, w, g.t_min, g.t_max, "closed_form")) / poses
        for meth in METHODS:
            el = _best(lambda: distribute(W, w, g.t_min, g.t_max, meth), repeat=1 if meth == "qp" else 3) / poses
            d = distribute(W, w, g.t_min, g.t_max, meth)
            print(f"tension {name:8s} {meth:11s} {el * 1e6:8.1f} us/pose (ratio to closed form {el / base:6.1f}x), "
                  f"feasible {100 * float(np.mean(d.feasible)):.0f} % of {poses} poses")


def bench_fuzzy() -> None:

    fast = fuzzy.make_fast_surface()
    ref = fuzzy.SkfuzzySurface()
    rng = np.random.default_rng(0)
    e, ie = rng.uniform(-2.5, 2.5, (2, 200))
    with warnings.catch_warnings():
        fuzzy.quiet_skfuzzy()
        t_ref = _best(lambda: [ref(a, b) for a, b in zip(e, ie)], repeat=1) / len(e)
    t_fast = _best(lambda: [fast(a, b) for a, b in zip(e, ie)]) / len(e)
    pair = _best(lambda: [fast(e[i : i + 2], ie[i : i + 2]) for i in range(0, len(e), 2)]) / (len(e) / 2)
    big_e, big_ie = rng.uniform(-3, 3, (2, 10_000))

    sim = ctrl.ControlSystemSimulation(fuzzy.build_system())
    sim.input["e"], sim.input["ie"] = big_e, big_ie
    with warnings.catch_warnings():
        fuzzy.quiet_skfuzzy()
        sim.compute()
    delta = float(np.max(np.abs(fast(big_e, big_ie) - sim.output["s"])))
    print(f"fuzzy: skfuzzy compute() {t_ref * 1e3:.2f} ms/call, fast {t_fast * 1e6:.0f} us/call "
          f"(ratio {t_ref / t_fast:.0f}x, goal >= 100x); one call for both axes {pair * 1e6:.0f} us; "
          f"max |delta| over 10,000 points {delta:.2e} (goal <= 1e-9)")


def _video_phases(seconds: float):

    cfg = RunConfig(scenario=ScenarioConfig(kind="square", duration=seconds))
    res = run_all(cfg, workers=os.cpu_count() or 1)
    vc = cfg.output.video
    idx = frame_indices(seconds, cfg.robot.timestep, vc.fps, vc.speed)
    return res, vc, idx


def bench_video() -> None:

    select_backend()

    res, vc, idx = _video_phases(20.0)
    shape = (vc.height, vc.width)
    n = min(len(idx), 300)
    with Composer(res, list(res.config.controller_names), vc.width, vc.height, renderer="mujoco") as comp:
        comp.render(0)
        t = time.perf_counter()
        for j in idx[:n]:
            comp.render(int(j))
        mujoco_fps = n / (time.perf_counter() - t)
    with Composer(res, list(res.config.controller_names), vc.width, vc.height) as comp:
        comp.render(0)
        t = time.perf_counter()
        frames = [comp.render(int(j)) for j in idx[:n]]
        render_fps = n / (time.perf_counter() - t)
        print(f"video frames: raster renderer {render_fps:.0f} fps, MuJoCo every frame {mujoco_fps:.0f} fps "
              f"(raster {render_fps / mujoco_fps:.1f}x faster)")
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            encode(Path(tmp) / "raw.mp4", frames, shape, vc.fps, vc.crf, vc.preset)
            encode_fps = n / (time.perf_counter() - t)
            del frames
            t = time.perf_counter()
            encode(Path(tmp) / "pipe.mp4", (comp.render(int(j)) for j in idx[:n]), shape, vc.fps, vc.crf, vc.preset)
            pipe_fps = n / (time.perf_counter() - t)
    slower = min(render_fps, encode_fps)
    print(f"video {vc.width}x{vc.height}: render {render_fps:.0f} fps, encode {encode_fps:.0f} fps, "
          f"pipeline {pipe_fps:.0f} fps = {pipe_fps / slower:.2f}x the slower raw rate (goal >= 0.8x)")

    for seconds in (10.0, 110.0):  # a fresh process each: ru_maxrss is a high-water mark
        r = subprocess.run([sys.executable, "-c", f"from cddr_mj.studies.bench import video_memory; video_memory({seconds})"],
                           capture_output=True, text=True)
        print(r.stdout.strip() or f"  {seconds:.0f} s video failed: {r.stderr.strip().splitlines()[-1:]}", flush=True)


def _rss_mib() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def video_memory(seconds: float) -> None:
    """Resident memory while writing a video of `seconds`, sampled every 20 ms, against the
    resident memory just before (run in a child process)."""

    select_backend()
    res, vc, idx = _video_phases(seconds)
    before = _rss_mib()
    peak = [before]
    stop = threading.Event()

    def sample():
        while not stop.wait(0.02):
            peak[0] = max(peak[0], _rss_mib())

    th = threading.Thread(target=sample, daemon=True)
    th.start()
    with tempfile.TemporaryDirectory() as tmp:
        write_video(res, Path(tmp) / "v.mp4", list(res.config.controller_names))
    stop.set()
    th.join()
    print(f"  {seconds:>5.0f} s video ({len(idx)} frames): resident {before:.0f} MiB before, "
          f"peak {peak[0]:.0f} MiB while rendering and encoding (+{peak[0] - before:.0f} MiB)")


def bench_pipeline(repeat: int = 3) -> None:
    """The default `python -m cddr_mj.run square` against a raw render + encode of the bare
    scene with the same frame count and x264 settings, taken in turns, best of `repeat`."""

    select_backend()
    res, vc, idx = _video_phases(110.0)

    whole, alone, bare = [], [], []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "cddr_mj.run", "square", "--quiet", "--out", tmp], check=True)
            whole.append(time.perf_counter() - t)
            bare.append(_bare_render_encode(len(idx), vc, Path(tmp) / "bare.mp4"))
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        write_video(res, Path(tmp) / "v.mp4", list(res.config.controller_names))
        alone.append(time.perf_counter() - t)
    w, b = min(whole), min(bare)
    print(f"pipeline: whole default square run {w:.1f} s (runs: {', '.join(f'{x:.1f}' for x in whole)}); "
          f"its {len(idx)} frames: raw render+encode of the bare scene {b:.1f} s (runs: {', '.join(f'{x:.1f}' for x in bare)}); "
          f"whole run {w / b:.2f}x raw (goal <= 0.8x); our video alone in one process {alone[0]:.1f} s")


def _bare_render_encode(n: int, vc, path: Path, robot=None) -> float:
    """The baseline: render the bare scene of `robot` (default: the paper's) n times from its
    camera in one process and encode it, same settings."""

    cfg = api.config("square", robot=robot) if robot else RunConfig()
    m = build_model(cfg.robot, offscreen=(vc.width, vc.height))
    camera = "top" if cfg.robot.geometry.planar else "view"
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    t = time.perf_counter()
    with mujoco.Renderer(m, height=vc.height, width=vc.width) as r:
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False

        def frames():
            for _ in range(n):
                r.update_scene(d, camera=camera)
                yield r.render()

        encode(path, frames(), (vc.height, vc.width), vc.fps, vc.crf, vc.preset)
    return time.perf_counter() - t


def _study_cfgs(runs, seconds: float):

    masses = np.linspace(0.05, 0.3, 64)
    return [RunConfig(scenario=ScenarioConfig(kind="square", duration=seconds), plants=("physics",),
                      robot=RobotConfig(mass=float(masses[b % 64]))) for b in runs]


def _study_part(args):

    runs, seconds, controllers = args
    cfgs = _study_cfgs(runs, seconds)
    t = time.perf_counter()
    for c in controllers:
        simulate_many(cfgs, c, "physics")
    return time.perf_counter() - t


def _raw_part(args):

    nsteps, = args
    m = build_model()
    d = mujoco.MjData(m)
    d.ctrl[:] = -0.001
    t = time.perf_counter()
    mujoco.mj_step(m, d, nstep=nsteps)
    return time.perf_counter() - t


def _ceiling_part(args):
    """The batch stepping alone: the physics plant's `mujoco.batch` (one simulation per
    model) under constant controls, in rollouts of 100 steps, nothing else."""
    n_models, nsteps = args
    models = [build_model(c.robot) for c in _study_cfgs(range(n_models), 1.0)]
    b = mujoco_batch.Batch(models[0], n_models, nthread=1)
    b.set_models(models)
    ctrl = np.full((n_models, 100, 4), -0.001)
    record = (int(mujoco.mjtState.mjSTATE_FULLPHYSICS), "sensordata")
    out = None
    t = time.perf_counter()
    for _ in range(nsteps // 100):
        out = b.rollout(100, ctrl, record=record, out=out)
    return time.perf_counter() - t


def bench_study(batch: int = 64, seconds: float = 40.0, repeat: int = 3) -> None:
    """B physics runs of the square per controller through the loop together, spread over
    the cores, against one plain mj_step loop per core over the same number of physics steps
    (each run's record steps times its substeps: the masses differ, so do their substeps),
    measured in turn `repeat` times; and the batch stepping alone (the ceiling)."""

    cores = os.cpu_count() or 1
    controllers = ("pi", "smc", "fuzzy_smc")
    cfgs = _study_cfgs(range(batch), seconds)
    total = len(controllers) * sum(c.n_samples * c.steps_per_sample * c.physics.physics_substeps for c in cfgs)
    parts = [list(range(i, batch, cores)) for i in range(cores)]  # the masses (so the substeps) dealt out evenly
    ctx = mp.get_context("fork")
    ratios = []
    with cf.ProcessPoolExecutor(cores, mp_context=ctx) as ex:
        list(ex.map(_raw_part, [(1000,)] * cores))  # warm the workers
        for _ in range(repeat):
            t = time.perf_counter()
            list(ex.map(_study_part, [(part, seconds, controllers) for part in parts]))
            study_wall = time.perf_counter() - t
            t = time.perf_counter()
            list(ex.map(_raw_part, [(total // cores,)] * cores))
            raw_wall = time.perf_counter() - t
            ratios.append((raw_wall / study_wall, total / study_wall, total / raw_wall))
        t = time.perf_counter()
        per = batch * len(controllers) // cores
        list(ex.map(_ceiling_part, [(min(per, 64), (total // cores) // min(per, 64))] * cores))
        ceil_wall = time.perf_counter() - t
    best, ours, raw = max(ratios)
    ceil = total / ceil_wall
    print(f"study: {batch} square runs x {len(controllers)} controllers x {seconds:g} s on the physics plant "
          f"({total / 1e6:.1f} M physics steps), {cores} processes: {ours / 1e6:.3f} M steps/s; raw mj_step "
          f"{raw / 1e6:.3f} M steps/s; study throughput {best:.2f}x raw (goal >= 0.8x; repeats "
          f"{', '.join(f'{r[0]:.2f}' for r in ratios)}); ceiling (mujoco.batch alone, constant controls) "
          f"{ceil / 1e6:.3f} M steps/s = {ceil / raw:.2f}x raw")


_PEAK = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL); "
         "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")


def _run_peak(argv: list[str]) -> tuple[float, float]:
    """Wall time (s) and peak resident memory (MiB, the largest process) of a command run in a
    fresh process (ru_maxrss is a high-water mark)."""
    t = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", _PEAK, *argv], capture_output=True, text=True, check=True)
    return time.perf_counter() - t, int(r.stdout.split()[-1]) / 1024


# issue 40's goals, one line each: `GOAL ROBOT: R.RRx (goal <= L.Lx)` (a script reads them)
GOALS = {"whole-run": 1.1, "one-model-based-run": 2.0, "kinematic-plant": 0.3, "memory": 1.05}


def goal_line(goal: str, robot: str, ratio: float) -> str:
    """One goal's line: `GOAL ROBOT: R.RRx (goal <= L.Lx)`."""
    return f"{goal} {robot}: {ratio:.2f}x (goal <= {GOALS[goal]:.2f}x)"


def _physics_alone(cfg) -> float:
    """The physics of a run's runs alone (s): raw mj_step of each physics run's steps (its
    model, start and a constant small pull), summed and spread over the run's workers (all
    cores, as `run` takes them, at most one per run)."""
    if "physics" not in cfg.plants:
        return 0.0
    r = cfg.physics
    m = build_model(r)
    q0 = pose_to_qpos(r.plant_geometry, cfg.scenario.start)
    steps = int(round(cfg.scenario.duration / r.physics_step))

    def raw():
        d = mujoco.MjData(m)
        d.qpos[: len(q0)] = q0
        d.ctrl[:] = -0.001
        mujoco.mj_step(m, d, nstep=steps)

    runs = len(cfg.controller_names)
    return _best(raw, repeat=2) * runs / max(1, min(runs, os.cpu_count() or 1))


def bench_robots(names=None) -> None:
    """Every library robot, then every field robot (models/robots/field/) that runs the
    default square, in one run: a whole default `run square --robot NAME` against the sum of
    its runs' physics alone (spread over its workers) and a raw render + encode of its bare
    scene with the same frame count (whole-run: goal <= 1.1x); its peak memory at half and at
    the full default length (memory: goal <= 1.05x); a rigid spatial robot's kinematic plant
    against raw mj_step of the same run (kinematic-plant: goal <= 0.3x). A field robot the
    default square refuses gets one line saying why. Then `bench physics`."""

    select_backend()
    for name in names if names is not None else (*library(), *field_library()):
        try:
            cfg = api.config("square", robot=name)
            validate(cfg)
        except ConfigError as exc:
            print(f"robot {name}: does not run the default square ({exc})", flush=True)
            continue
        vc = cfg.output.video
        n = len(frame_indices(cfg.scenario.duration, cfg.robot.timestep, vc.fps, vc.speed))
        with tempfile.TemporaryDirectory() as tmp:
            try:
                whole, peak = _run_peak([sys.executable, "-m", "cddr_mj.run", "square", "--robot", name, "--quiet",
                                         "--out", tmp])
            except subprocess.CalledProcessError as exc:
                said = (exc.stderr or "").strip().splitlines()
                print(f"robot {name}: the default square failed ({said[0] if said else f'exit code {exc.returncode}'})",
                      flush=True)
                continue
            bare = _bare_render_encode(n, vc, Path(tmp) / "bare.mp4", name)
            _, half = _run_peak([sys.executable, "-m", "cddr_mj.run", "square", "--robot", name, "--quiet",
                                 "--duration", f"{cfg.scenario.duration / 2:g}", "--out", tmp])
        alone = _physics_alone(cfg)
        print(f"robot {name}: whole default square ({cfg.scenario.duration:g} s, {n} frames) {whole:.1f} s; its "
              f"physics alone over its workers {alone:.1f} s + raw render+encode of its bare scene {bare:.1f} s = "
              f"{alone + bare:.1f} s; peak memory {half:.0f} MiB at half length, {peak:.0f} MiB at full", flush=True)
        print(goal_line("whole-run", name, whole / (alone + bare)), flush=True)
        print(goal_line("memory", name, peak / half), flush=True)
        geo = cfg.robot.geometry
        if geo.motion == "spatial_rigid":  # the kinematic plant against raw physics of the same run
            c = cfg.controller_names[0]
            t_raw = _physics_alone(dataclasses.replace(cfg, controllers=cfg.controllers[:1],
                                                       controller_params={c: cfg.controller_params[c]}))
            t_kin = _best(lambda: simulate(cfg, c, "kinematic"), repeat=2)
            print(goal_line("kinematic-plant", name, t_kin / t_raw), flush=True)
    if names is None:
        bench_physics()


def bench_memory() -> None:
    """Peak resident memory of the default `python -m cddr_mj.run square` (the largest of its
    processes: the CLI, its pool workers and video segment processes), from getrusage."""

    with tempfile.TemporaryDirectory() as tmp:
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "cddr_mj.run", "square", "--quiet", "--out", tmp], check=True)
        wall = time.perf_counter() - t
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    print(f"memory: default run square peak resident {peak / 1024:.0f} MiB in its largest process "
          f"(before: {before / 1024:.0f} MiB); {wall:.1f} s")


def _same_steps(cfg, rec):
    """A plain loop of raw mj_step over the physics steps a tension-controlled run took: its
    plant's model and start state, each sample's commanded pulls set as the controls and
    mj_step(nstep) between (no controller, no record). Returns the function and a check
    that it ends where the run ended, bitwise."""
    period = cfg.controller_params["ctc"].sample_period
    pl = make_plant("physics", cfg.robot, period, len(rec.t), cfg.plant_params["physics"])
    pl.set_input("tensions")
    pl.reset(np.asarray(cfg.scenario.start, dtype=float))
    m, state0, nstep, pulls = pl.model, pl._state0[0].copy(), pl.nstep, -pl._csign * rec.tension_setpoint
    spec, end = pl._spec, rec.position_dense[-1]

    def loop():
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, state0, spec)
        for u in pulls:
            d.ctrl[:] = u
            mujoco.mj_step(m, d, nstep=nstep)
        return d

    return loop, lambda: bool(np.array_equal(loop().qpos[: len(end)], end))


def bench_model_based(duration: float = 2.0, batch: int = 64) -> None:
    """ctc on kntu's torque winches (a 2 s quintic step, 1 ms samples): one run, and a batch of
    `batch` runs of a mass sweep in one loop, against raw mj_step of the same physics steps
    (each run's own start and commanded pulls, mj_step between its samples: what the loop
    adds to the physics) and, as before, of as many steps of a constant pull (the platform at
    rest, where kntu's drive friction needs no solver iterations: the cheapest steps)."""
    masses = np.linspace(4.0, 6.0, batch)
    cfgs = [api.config("step", robot="kntu", profile="quintic", duration=duration, controllers=("ctc",),
                       plants=("physics",), winch="torque", mass=float(m), video=False, figures=False) for m in masses]
    r = cfgs[0].physics
    models = [build_model(c.physics) for c in cfgs]
    # each model's own physics steps (the converged step depends on the mass)
    steps = [int(round(duration / m.opt.timestep)) for m in models]
    q0 = pose_to_qpos(r.plant_geometry, cfgs[0].scenario.start)
    pull = 10.0 if has_drums(r) else -10.0  # a drum's motor reels in with +, a cable's with −

    def raw(ms):
        for m, s in zip(ms, steps):
            d = mujoco.MjData(m)
            d.qpos[: len(q0)] = q0
            d.ctrl[:] = pull
            mujoco.mj_step(m, d, nstep=s)

    recs = simulate_many(cfgs, "ctc", "physics")
    same = [_same_steps(c, rec) for c, rec in zip(cfgs, recs)]
    exact = sum(check() for _, check in same)

    def raw_same(k):
        for loop, _ in same[:k]:
            loop()

    t_one, t1s, t1c = _side_by_side([lambda: simulate(cfgs[0], "ctc", "physics"), lambda: raw_same(1),
                                    lambda: raw(models[:1])], 5)
    print(f"model_based ctc on kntu, torque winches, {duration:g} s at 1 ms ({min(steps)}-{max(steps)} physics steps "
          f"a run; the same-steps loops end where the runs did, bitwise: {exact} of {batch}):")
    print(f"  one run: closed loop {t_one:.3f} s; raw mj_step of the same steps {t1s:.3f} s  ratio {t_one / t1s:.2f}x; "
          f"of a constant pull {t1c:.3f} s  ratio {t_one / t1c:.2f}x")
    print(goal_line("one-model-based-run", "kntu", t_one / t1s), flush=True)
    t_batch, tbs, tbc = _side_by_side([lambda: simulate_many(cfgs, "ctc", "physics"), lambda: raw_same(batch),
                                      lambda: raw(models)], 5)
    print(f"  a batch of {batch} (mass {masses[0]:g}-{masses[-1]:g} kg): closed loop {t_batch:.3f} s; raw mj_step of "
          f"the same steps {tbs:.3f} s  ratio {t_batch / tbs:.2f}x  (goal <= 1.3x); of a constant pull {tbc:.3f} s  "
          f"ratio {t_batch / tbc:.2f}x")


def _sag_cfg(robot: str, duration: float, segments: int, density: float, ea: float, **kw):
    return api.config("step", robot=robot, duration=duration, controllers=("pi",), plants=("physics",),
                      cable_density=density, cable_ea=ea, cable_segments=segments, video=False, figures=False, **kw)


def _raw_same_model(cfg) -> tuple:
    """raw mj_step of a physics run's model from its plant's start state (the cables hung),
    as many steps as the run takes: (the function, the steps)."""
    pl = make_plant("physics", cfg.robot, cfg.timing.ts, cfg.n_samples, cfg.plant_params["physics"])
    pl.reset(np.asarray(cfg.scenario.start, dtype=float))
    m, state0, spec = pl.model, pl._state0[0].copy(), pl._spec
    steps = pl.nstep * cfg.n_samples

    def raw():
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, state0, spec)
        mujoco.mj_step(m, d, nstep=steps)

    return raw, steps


def bench_cables(duration: float = 0.1) -> None:
    """Cables with mass (mjcf.add_cables): a sagging-cable run of ipanema1 (8 cables x 20
    segments, its file's cited cable: WireX's IPAnema cable) against raw mj_step of the same model and
    steps (goal <= 1.3x); its cost per simulated second against the straight-cable run, and
    how it grows with the number of segments (the step falls as 1/N and each step's work
    grows as N: N² a simulated second); a batch of sag runs in one loop (simulate_many, as a
    study runs them) against the same runs one by one, beside straight runs'."""
    mu, ea = load_robot("ipanema1").cable[:2]
    print(f"cables: ipanema1, PI on velocity winches, a {duration:g} s step; WireX's IPAnema cable {mu:g} kg/m, "
          f"EA {ea:.4g} N", flush=True)
    rows = []
    for N in (5, 10, 20):
        cfg = _sag_cfg("ipanema1", duration, N, mu, ea)
        raw, steps = _raw_same_model(cfg)
        t_run, t_raw = (_best(fn, repeat=1) for fn in (lambda: simulate(cfg, "pi", "physics"), raw))
        rows.append((N, cfg.physics, steps, t_run, t_raw))
        print(f"  {N:2d} segments: {cfg.physics.physics_substeps} physics steps a ms (h {cfg.physics.physics_step * 1e6:.3g}"
              f" µs), nv {build_model(cfg.physics).nv}: run {t_run:.2f} s, raw mj_step x{steps} {t_raw:.2f} s  ratio "
              f"{t_run / t_raw:.2f}x; {t_run / duration:.1f} s a simulated second", flush=True)
    N, phys, steps, t_run, t_raw = rows[-1]
    print(f"sag-run ipanema1: {t_run / t_raw:.2f}x (goal <= 1.30x)", flush=True)
    straight = api.config("step", robot="ipanema1", duration=2.0, controllers=("pi",), plants=("physics",),
                          video=False, figures=False)
    t_straight = _best(lambda: simulate(straight, "pi", "physics"), repeat=3) / 2.0
    print(f"  a simulated second: straight massless cables {t_straight:.3f} s; sagging, 20 segments {t_run / duration:.1f} s"
          f"  ratio {t_run / duration / t_straight:.0f}x", flush=True)
    for (n1, _, _, a, _), (n2, _, _, b, _) in zip(rows, rows[1:]):
        print(f"  {n1} -> {n2} segments: cost x{b / a:.2f} (N² would be x{(n2 / n1) ** 2:.0f})")
    cfgs = [_sag_cfg("ipanema1", duration, 5, mu, ea, mass=float(m)) for m in np.linspace(24.0, 26.0, 4)]
    lines = []
    for label, cs in (("sagging, 5 segments", cfgs),
                      ("straight", [dataclasses.replace(c, plant_params={"physics": dataclasses.replace(
                          c.plant_params["physics"], cable_density=0.0, cable_ea=None, cable_segments=None)})
                                    for c in cfgs])):
        t_batch = _best(lambda: simulate_many(cs, "pi", "physics"), repeat=1)
        t_one = _best(lambda: [simulate(c, "pi", "physics") for c in cs], repeat=1)
        lines.append(f"  a batch of {len(cs)} runs ({label}, mass 24-26 kg) in one loop {t_batch:.2f} s; one by one "
                     f"{t_one:.2f} s  ratio {t_batch / t_one:.2f}x")
    print("\n".join(lines), flush=True)


BENCHES = {"physics": bench_physics, "cables": bench_cables, "robots": bench_robots, "model_based": bench_model_based, "convergence": bench_convergence, "tension": bench_tension, "fuzzy": bench_fuzzy, "video": bench_video, "pipeline": bench_pipeline,
           "study": bench_study, "memory": bench_memory}


def main(argv: list[str] | None = None) -> int:
    names = (argv if argv is not None else sys.argv[1:]) or list(BENCHES)
    if any(n in ("-h", "--help") for n in names):
        print(f"usage: python -m cddr_mj.bench [{'] ['.join(BENCHES)}]\n\n" + __doc__.strip() + "\n\nbenches: "
              + ", ".join(BENCHES))
        return 0
    for n in names:
        if n not in BENCHES:
            print(f"python -m cddr_mj.bench: error: unknown bench {n!r}; choose from {', '.join(BENCHES)}", file=sys.stderr)
            return 2
    print(f"cpu count {os.cpu_count()}; timings are the best of a few repeats")
    for n in names:
        BENCHES[n]()
    return 0
