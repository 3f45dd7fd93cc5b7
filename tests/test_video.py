"""Headless video and figures: they decode, show what they should, and fail cleanly."""

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import cddr_mj
from cddr_mj.pipeline.experiment import run_all
from cddr_mj.core.registry import controllers
from cddr_mj.outputs.rendering import GHOST_ALPHA, REFERENCE_RGBA, to3, world_to_pixel
from cddr_mj.cli.run import main
from cddr_mj.outputs.video import Composer, frame_indices

FIGURES = [
    "xy_path.png", "xy_zoom.png", "position_time.png", "position_time_start.png", "error_time.png",
    "error_time_start.png", "cables_kinematic.png",
    "cables_physics.png", "tensions.png", "kinematic_vs_physics.png", "fuzzy_surface_3d.png",
    "fuzzy_surface_heatmap.png", "fuzzy_membership.png",
]


def rgb(c):
    return np.array(controllers.color(c)[:3]) * 255


def read_video(path):
    import mediapy

    from conftest import needs

    exe = shutil.which("ffmpeg")
    needs("system ffmpeg", bool(exe), "mediapy.read_video needs a system ffmpeg 5-7 (Debian's ffmpeg; ./dev test "
          "installs it)")
    mediapy.set_ffmpeg(exe)  # imageio-ffmpeg's ffmpeg 9 cannot read_video
    return mediapy.read_video(path)


@pytest.fixture(scope="module")
def gl_module():
    from conftest import GL_ERROR, needs

    needs("GL backend", not GL_ERROR, str(GL_ERROR))


@pytest.fixture(scope="module")
def short_run(tmp_path_factory, gl_module):
    out = tmp_path_factory.mktemp("runs")
    code = main(["step", "--target", "0.1,0.2", "--duration", "2", "--fps", "10", "--size", "320x240",
                 "--video-per-controller", "--quiet", "--out", str(out)])
    assert code == 0
    (d,) = [p for p in out.iterdir() if not p.name.startswith(".")]
    return d


def test_video_decodes_with_expected_frames_and_size(short_run):
    v = read_video(short_run / "video.mp4")
    assert v.shape == (21, 240, 320, 3)  # 2 s at 10 fps, both ends included
    for c in ("pi", "smc", "fuzzy_smc"):
        assert read_video(short_run / f"video_{c}.mp4").shape == (21, 240, 320, 3)


def _patch(frame, model, data, p):
    u, w = (int(round(x)) for x in world_to_pixel(model, data, "top", 320, 240, to3(np.asarray(p))))
    return np.median(frame[w - 1 : w + 2, u - 1 : u + 2].reshape(-1, 3), axis=0)


def _nearest_controller(colour, controllers=("smc",)):
    return min(np.linalg.norm(colour - rgb(c)) for c in controllers)


def test_effector_moves_between_first_and_last_frame(short_run):
    import mujoco

    from cddr_mj.model.mjcf import scene_model

    v = read_video(short_run / "video_smc.mp4").astype(float)  # one robot: no overlaps
    m = scene_model()  # the model the video's backdrop is drawn from
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    start = (0.0, 0.0)
    with np.load(short_run / "trajectories.npz") as z:
        end = z["physics__smc__position_dense"][-1]
    assert np.linalg.norm(end - (0.1, 0.2)) < 0.01
    # frame 0: the effectors sit at the start; last frame: they are at the target
    assert _nearest_controller(_patch(v[0], m, d, start)) < 45
    assert _nearest_controller(_patch(v[-1], m, d, start)) > 80
    assert _nearest_controller(_patch(v[-1], m, d, end)) < 45
    assert _nearest_controller(_patch(v[0], m, d, end)) > 80


def test_every_figure_is_a_valid_png(short_run):
    from PIL import Image

    for name in FIGURES:
        p = short_run / name
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        with Image.open(p) as im:
            im.verify()
        with Image.open(p) as im:
            assert im.size[0] > 300 and im.size[1] > 200
            assert np.asarray(im.convert("L")).std() > 5  # not blank
    with np.load(short_run / "fuzzy_surface.npz") as s:
        assert s["s"].shape == (len(s["integral"]), len(s["e"]))


@pytest.mark.parametrize("renderer", ["raster", "mujoco"])
def test_frame_shows_effector_ghost_and_path(requires_gl, renderer):
    # a heavy effector lags its kinematic ghost; the square's path runs along x = 0.2
    cfg = cddr_mj.config("step", duration=1.0, target=(0.2, 0.05), mass=5.0, controllers=("pi",), figures=False)
    r = run_all(cfg)
    with Composer(r, ["pi"], 320, 240, renderer=renderer) as comp:
        j = 50  # t = 0.05 s: the ghost is half way, clear of the target marker
        frame = comp.render(j).astype(float)
        px = lambda p: tuple(int(round(x)) for x in world_to_pixel(comp.model, comp.data, "top", 320, 240, to3(p)))
        bg = frame[230, 300]  # a corner of the floor
        eff = r.records["physics"]["pi"].position_dense[j]
        ghost = r.records["kinematic"]["pi"].position_dense[j]
        assert np.linalg.norm(ghost - eff) > 0.05
        u, w = px(eff)
        assert np.linalg.norm(frame[w, u] - rgb("pi")) < 30
        u, w = px(ghost)
        # translucent: on the line from the floor's colour to the controller's, part way
        # (the sphere's front and back faces blend twice: 1 - (1 - alpha)^2)
        d = rgb("pi") - bg
        a = float((frame[w, u] - bg) @ d / (d @ d))
        assert a == pytest.approx(1 - (1 - GHOST_ALPHA) ** 2, abs=0.1)
        assert np.linalg.norm(frame[w, u] - (bg + a * d)) < 10

    sq = cddr_mj.config("square", duration=4.0, controllers=("smc",), figures=False)
    r = run_all(sq)
    with Composer(r, ["smc"], 320, 240, renderer=renderer) as comp:
        frame = comp.render(0).astype(float)
        u, w = (int(round(x)) for x in world_to_pixel(comp.model, comp.data, "top", 320, 240, (0.2, 0.0, 0.001)))
        patch = frame[w - 1 : w + 2, u - 1 : u + 2].reshape(-1, 3)
        purple = np.array(REFERENCE_RGBA[:3]) * 255
        assert min(np.linalg.norm(p - purple) for p in patch) < 60


def test_frame_indices_cover_the_run():
    idx = frame_indices(110.0, 0.001, 30, 1.0)
    assert len(idx) == 3301 and idx[0] == 0 and idx[-1] == 110_000
    fast = frame_indices(110.0, 0.001, 30, 10.0)
    assert len(fast) == 331 and fast[-1] == 110_000


def test_no_gl_backend_the_2d_path_draws_every_robot_and_the_mujoco_renderer_stops_before_simulating(tmp_path):
    """MUJOCO_GL=glx without an X display cannot render: the paper robot's run and a robot
    file's (a rigid platform) still write their videos through the 2-D path (and say so);
    --video-renderer mujoco is refused in one line naming what to install, before anything
    is written."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = "glx"  # no X display here: GLX cannot work
    for robot, name in (("cddr4", "a"), ("kntu", "b")):
        r = subprocess.run([sys.executable, "-m", "cddr_mj.run", "step", "--robot", robot, "--duration", "1",
                            "--no-figures", "--out", str(tmp_path / name)], env=env, capture_output=True, text=True,
                           timeout=300)
        assert r.returncode == 0, r.stderr
        assert "[video] no GL backend: the 2-D path (OpenCV) draws the backdrop too" in r.stderr
        (run,) = (tmp_path / name).iterdir()
        assert (run / "video.mp4").stat().st_size > 5_000
    r = subprocess.run([sys.executable, "-m", "cddr_mj.run", "step", "--robot", "kntu", "--video-renderer", "mujoco",
                        "--quiet", "--out", str(tmp_path / "c")], env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "--video-renderer mujoco is drawn by MuJoCo's renderer" in lines[0] and "libegl1" in lines[0]
    assert "--no-video" in lines[0]
    assert not (tmp_path / "c").exists() or list((tmp_path / "c").iterdir()) == []


@pytest.mark.parametrize("renderer", ["raster", "mujoco"])
def test_magnifier_draws_each_error_vector_where_it_belongs(requires_gl, renderer):
    from cddr_mj.outputs.video import GridComposer

    cfg = cddr_mj.config("step", duration=2.0, target=(0.1, 0.05), controllers=("pi", "smc"), figures=False)
    r = run_all(cfg)
    with Composer(r, ["pi", "smc"], 320, 240, renderer=renderer) as comp:
        assert comp.magnify >= 1 and comp.bar_m > 0
        for j in (300, 1500):
            frame = comp.render(j).astype(float)
            for c in ("pi", "smc"):
                tr = r.records["physics"][c]
                u, w = (int(round(v)) for v in comp.inset_point(tr.position_dense[j] - tr.reference_dense[j]))
                x0, y0 = comp.inset_origin()
                assert x0 <= u < x0 + comp.inset and y0 <= w < y0 + comp.inset
                patch = frame[w - 1 : w + 2, u - 1 : u + 2].reshape(-1, 3)
                # the dot of this controller (the other one may sit on top when the errors coincide)
                assert min(np.linalg.norm(patch - rgb(c), axis=1).min(), np.linalg.norm(patch - rgb({"pi": "smc", "smc": "pi"}[c]), axis=1).min()) < 40
            # the centre of the inset is the reference: a purple cross
            cu, cw = (int(round(v)) for v in comp.inset_point((0.0, 0.0)))
            near = frame[cw - 6 : cw + 7, cu - 6 : cu + 7].reshape(-1, 3)
            assert np.min(np.linalg.norm(near - np.array(REFERENCE_RGBA[:3]) * 255, axis=1)) < 40
    with GridComposer(r, ["pi", "smc"], 320, 240, renderer=renderer) as grid:
        frame = grid.render(1000).astype(float)
        assert frame.shape == (240, 640, 3) and len(grid.panels) == 2
        assert grid.panels[0].magnify == grid.panels[1].magnify
        for k, (p, c) in enumerate(zip(grid.panels, ("pi", "smc"))):
            u, w = (int(round(x)) for x in world_to_pixel(p.model, p.data, "top", 320, 240, to3(r.records["physics"][c].position_dense[1000])))
            assert np.linalg.norm(frame[w, u + 320 * k] - rgb(c)) < 40  # each panel shows its own controller


def test_grid_layout_from_the_cli(tmp_path, requires_gl):
    assert main(["step", "--duration", "1", "--fps", "5", "--size", "320x240", "--video-layout", "grid", "--no-figures",
                 "--quiet", "--out", str(tmp_path)]) == 0
    (d,) = [p for p in tmp_path.iterdir()]
    assert read_video(d / "video.mp4").shape == (6, 240, 960, 3)  # three panels side by side
    assert (d / "index.html").exists()


def _disc_centre(frame, colour, around, radius, half=12):
    """Centre (column, row) of the disc of `colour` near the pixel `around`: where a disc
    of about `radius` pixels covers the most pixels of that hue, shaded or not (MuJoCo
    lights its spheres; thin cables of the same hue pass through, covering far fewer)."""
    from scipy.ndimage import convolve

    u0, w0 = (int(round(v)) for v in around)
    win = frame[w0 - half : w0 + half + 1, u0 - half : u0 + half + 1].astype(float)
    c = np.asarray(colour, dtype=float)
    norm = np.linalg.norm(win, axis=2)
    cos = win @ c / np.maximum(norm * np.linalg.norm(c), 1e-9)
    match = ((cos > 0.995) & (norm > 0.55 * np.linalg.norm(c))).astype(float)
    r = max(1, int(np.floor(radius)) - 1)
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    score = convolve(match, (xx**2 + yy**2 <= r * r).astype(float), mode="constant")
    w, u = np.nonzero(score >= score.max() - 0.5)
    assert score.max() > 0.6 * np.pi * r * r, "no disc of that colour there"
    return np.array([u.mean() + u0 - half, w.mean() + w0 - half])


def test_raster_draws_the_moving_parts_where_mujoco_renders_them(requires_gl):
    # the oracle: MuJoCo's own render of the same instant; effector and ghost in both
    cfg = cddr_mj.config("step", duration=1.0, target=(0.2, 0.05), mass=5.0, controllers=("smc",), figures=False)
    r = run_all(cfg)
    j = 60
    frames = {}
    for kind in ("raster", "mujoco"):
        with Composer(r, ["smc"], 320, 240, renderer=kind) as comp:
            frames[kind] = comp.render(j)
            eff = comp.camera.pixels(to3(r.records["physics"]["smc"].position_dense[j]))
            radius = comp.camera.radius(to3(r.records["physics"]["smc"].position_dense[j]), comp.radius)
    blobs = {kind: _disc_centre(f, rgb("smc"), eff, radius) for kind, f in frames.items()}
    for kind, b in blobs.items():
        assert np.linalg.norm(b - eff) < 1.0, kind  # the effector's disc sits on its pixel
    assert np.linalg.norm(blobs["raster"] - blobs["mujoco"]) < 1.0
    # the static scene is MuJoCo's in both: away from the moving parts the frames agree
    a, b = frames["raster"].astype(float), frames["mujoco"].astype(float)
    assert np.abs(a[200:230, 130:180] - b[200:230, 130:180]).max() <= 2  # floor and frame, bottom edge


def test_overlay_is_drawn_over_the_scene_where_the_margin_is_too_narrow(requires_gl):
    # a narrow frame leaves no margin beside the anchors: the panels cannot be baked into the backdrop
    cfg = cddr_mj.config("step", duration=1.0, target=(0.1, 0.05), controllers=("pi",), figures=False)
    r = run_all(cfg)
    with Composer(r, ["pi"], 360, 480) as narrow, Composer(r, ["pi"], 640, 480) as wide:
        assert wide.static_clear and not narrow.static_clear
        for comp in (narrow, wide):
            f = comp.render(500)
            x0, y0 = comp.inset_origin()
            # the inset's frame and background are there in every frame, whichever way they got there
            assert np.abs(f[y0, x0 + 5 : x0 + comp.inset - 5].astype(float) - 90).max() <= 2
            assert f[y0 + 5 : y0 + 15, x0 + 5 : x0 + 15].mean() > 200


def test_encode_keeps_colours_and_frame_count(tmp_path):
    from cddr_mj.outputs.video import encode

    frames = [np.full((48, 64, 3), c, dtype=np.uint8) for c in ((200, 30, 30), (30, 200, 30), (30, 30, 200))]
    assert encode(tmp_path / "c.mp4", frames, (48, 64), 10) == 3
    v = read_video(tmp_path / "c.mp4")
    assert v.shape == (3, 48, 64, 3)
    for got, want in zip(v, frames):
        assert np.abs(got.astype(float).mean(axis=(0, 1)) - want[0, 0]).max() < 4  # BT.601 both ways
    with pytest.raises(ValueError, match="shape"):
        encode(tmp_path / "bad.mp4", [np.zeros((48, 64, 3), np.uint8), np.zeros((40, 64, 3), np.uint8)], (48, 64), 10)


def test_without_gl_the_2d_path_draws_the_backdrop_and_the_run_writes_its_video(tmp_path, monkeypatch, capsys):
    """No GL backend (select_backend refusing, as on a machine with pip alone): the paper
    robot's video and a robot file's are still written, the log says which path drew them, and
    no GL context is made; --video-renderer mujoco is refused in one line naming the fix."""
    from cddr_mj.outputs import rendering
    from cddr_mj.outputs.rendering import GLUnavailable
    from cddr_mj.cli.run import main

    def refuse(meanwhile=None):
        if meanwhile:
            meanwhile()
        raise GLUnavailable("no OpenGL backend works (egl: test; osmesa: test); install Mesa's EGL")

    import importlib

    monkeypatch.setattr(importlib.import_module("cddr_mj.cli.run"), "select_backend", refuse)  # where the CLI calls it
    monkeypatch.setattr(rendering, "_NO_GL", None)
    made = []
    import mujoco

    real = mujoco.Renderer
    monkeypatch.setattr(mujoco, "Renderer", lambda *a, **k: made.append(1) or real(*a, **k))
    assert main(["square", "--duration", "2", "--controllers", "pi", "--no-figures", "--workers", "1",
                 "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert "[video] no GL backend: the 2-D path (OpenCV) draws the backdrop too" in err
    (run,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    assert (run / "video.mp4").stat().st_size > 5_000 and made == []
    monkeypatch.setattr(rendering, "_NO_GL", None)
    assert main(["square", "--robot", "ipanema1", "--duration", "1", "--controllers", "pi", "--no-figures",
                 "--workers", "1", "--quiet", "--out", str(tmp_path / "s")]) == 0
    (run,) = [p for p in (tmp_path / "s").iterdir() if p.is_dir()]
    assert (run / "video.mp4").stat().st_size > 5_000 and made == []
    monkeypatch.setattr(rendering, "_NO_GL", None)
    assert main(["square", "--robot", "kntu", "--duration", "1", "--video-renderer", "mujoco", "--quiet",
                 "--out", str(tmp_path / "k")]) == 2
    line = capsys.readouterr().err.strip().splitlines()
    assert len(line) == 1 and "--video-renderer mujoco is drawn by MuJoCo's renderer, and no OpenGL" in line[0]
    rendering.set_no_gl(None)


def test_the_magnifiers_vectors_end_at_the_insets_edge():
    """An error larger than the inset is drawn to its edge only (frame 0 of every video: the
    whole step): the segment's end is on the box, along the same direction; inside, unchanged."""
    from cddr_mj.outputs.video import clip_segment

    box = (100, 200, 160, 260)  # x0, y0, x1, y1
    c = (130.0, 230.0)
    assert clip_segment(c, (140.0, 220.0), box) == (140.0, 220.0)
    end = clip_segment(c, (430.0, 230.0 - 150.0), box)  # far right and up: leaves through the right edge
    assert end[0] == pytest.approx(160.0) and end[1] == pytest.approx(230.0 - 15.0)
    end = clip_segment(c, (130.0, 1000.0), box)  # straight down
    assert end == pytest.approx((130.0, 260.0))
    end = clip_segment(c, (0.0, 100.0), box)  # left and up at 45°: the corner region, the nearer edge first
    assert end == pytest.approx((100.0, 200.0))


def test_the_api_without_a_gl_library_saves_its_video_through_the_2d_path(tmp_path, monkeypatch):
    """MuJoCo imported without its GL library (a fresh root with pip alone: its placeholder
    context): results.save still writes the paper robot's video, drawn by the 2-D path and
    making no GL context, and so is a robot file's; --video-renderer mujoco is refused in one
    line."""
    import mujoco

    from cddr_mj.pipeline import experiment

    from cddr_mj.outputs import rendering
    monkeypatch.setattr(experiment, "mujoco_gl_error", lambda: "PyOpenGL found no EGL library")
    monkeypatch.setattr(rendering, "_NO_GL", None)
    made = []
    real = mujoco.Renderer
    monkeypatch.setattr(mujoco, "Renderer", lambda *a, **k: made.append(1) or real(*a, **k))
    res = cddr_mj.run(cddr_mj.config("step", duration=1.0, controllers=("pi",), figures=False))
    path = res.save(tmp_path, workers=1)
    assert (path / "video.mp4").stat().st_size > 3_000 and made == [] and rendering.no_gl()
    monkeypatch.setattr(rendering, "_NO_GL", None)
    kntu = cddr_mj.run(cddr_mj.config("step", robot="kntu", duration=0.5, controllers=("pi",), figures=False))
    assert (kntu.save(tmp_path / "k", workers=1) / "video.mp4").stat().st_size > 3_000 and made == []
    monkeypatch.setattr(rendering, "_NO_GL", None)
    gl = cddr_mj.run(cddr_mj.config("step", robot="kntu", duration=0.5, controllers=("pi",), figures=False,
                                    renderer="mujoco"))
    with pytest.raises(rendering.GLUnavailable, match="--video-renderer mujoco is drawn by MuJoCo's renderer"):
        gl.save(tmp_path / "g", workers=1)
    rendering.set_no_gl(None)


def test_the_magnifiers_scale_and_each_controllers_colour(requires_gl):
    """The inset's pixel offset is scale × error, the scale being the camera's px per metre
    (measured here from two world points) times the magnification printed on the inset
    (chosen by its rule: 95th percentile of |P − Pd| after 1 s at 40 % of the half-inset); at
    a moment when the two controllers' dots lie apart, each dot has its own colour."""
    from cddr_mj.outputs.video import nice

    cfg = cddr_mj.config("step", duration=2.0, target=(0.1, 0.05), controllers=("pi", "smc"), figures=False)
    r = run_all(cfg)
    with Composer(r, ["pi", "smc"], 320, 240, renderer="raster") as comp:
        a = np.array(world_to_pixel(comp.model, comp.data, "top", 320, 240, (0.0, 0.0, 0.0)))
        b = np.array(world_to_pixel(comp.model, comp.data, "top", 320, 240, (0.1, 0.0, 0.0)))
        px_per_m = float(np.linalg.norm(b - a)) / 0.1
        p95 = []
        for c in ("pi", "smc"):
            tr = r.records["physics"][c]
            d = np.hypot(*(tr.position_dense - tr.reference_dense).T)
            p95.append(np.percentile(d[tr.t_dense > 1.0], 95))
        want = max(1.0, nice(0.4 * (comp.inset / 2) / max(p95) / px_per_m))
        assert comp.magnify == pytest.approx(want)
        centre = np.array(comp.inset_point((0.0, 0.0)))
        x0, y0 = comp.inset_origin()
        assert centre == pytest.approx((x0 + comp.inset / 2, y0 + comp.inset / 2))
        for d in ((1e-3, 0.0), (0.0, 2e-3), (-5e-4, 7e-4)):
            off = np.array(comp.inset_point(d)) - centre
            assert off == pytest.approx(px_per_m * comp.magnify * np.array([d[0], -d[1]]), abs=0.05)  # y up on screen
        def dot(c, j):
            tr = r.records["physics"][c]
            return np.array(comp.inset_point(tr.position_dense[j] - tr.reference_dense[j]))

        # the errors of a step lie on one line, so one vector covers the other's dot: each
        # controller is checked where it is drawn last (on top), at a moment the dots are apart
        apart = [j for j in range(200, 2000, 25) if np.linalg.norm(dot("pi", j) - dot("smc", j)) > 6]
        assert apart
    for order in (("smc", "pi"), ("pi", "smc")):
        other, c = order
        with Composer(r, list(order), 320, 240, renderer="raster") as comp:
            frame = comp.render(apart[0]).astype(float)
            tr = r.records["physics"][c]
            u, w = (int(round(v)) for v in comp.inset_point(tr.position_dense[apart[0]] - tr.reference_dense[apart[0]]))
            patch = frame[w - 1 : w + 2, u - 1 : u + 2].reshape(-1, 3)
            own, theirs = (np.linalg.norm(patch - rgb(k), axis=1).max() for k in (c, other))
            assert own < 40 and theirs > 60, (c, own, theirs)  # the whole 3 x 3 centre of the dot
