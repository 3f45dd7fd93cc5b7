"""Headless video and figures: they decode, show what they should, and fail cleanly."""

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import cddr_mj
from cddr_mj.experiment import run_all
from cddr_mj.registry import controllers
from cddr_mj.rendering import GHOST_ALPHA, REFERENCE_RGBA, to3, world_to_pixel
from cddr_mj.run import main
from cddr_mj.video import Composer, frame_indices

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

    exe = shutil.which("ffmpeg")
    assert exe, "Debian's ffmpeg must be installed (./dev installs it)"
    mediapy.set_ffmpeg(exe)  # imageio-ffmpeg's ffmpeg 9 cannot read_video
    return mediapy.read_video(path)


@pytest.fixture(scope="module")
def gl_module():
    from conftest import GL_ERROR

    if GL_ERROR:
        pytest.fail(f"no GL backend: {GL_ERROR}")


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

    from cddr_mj.model import build_model

    v = read_video(short_run / "video_smc.mp4").astype(float)  # one robot: no overlaps
    m = build_model()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    start = (0.0, 0.0)
    end = np.load(short_run / "trajectories.npz")["physics__smc__position_dense"][-1]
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
    s = np.load(short_run / "fuzzy_surface.npz")
    assert s["s"].shape == (len(s["integral"]), len(s["e"]))


def test_frame_shows_effector_ghost_and_path(requires_gl):
    # a heavy effector lags its kinematic ghost; the square's path runs along x = 0.2
    cfg = cddr_mj.config("step", duration=1.0, target=(0.2, 0.05), mass=5.0, controllers=("pi",), figures=False)
    r = run_all(cfg)
    with Composer(r, ["pi"], 320, 240) as comp:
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
    with Composer(r, ["smc"], 320, 240) as comp:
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


def test_no_gl_backend_stops_before_simulating(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = "glx"  # no X display here: GLX cannot work
    r = subprocess.run([sys.executable, "-m", "cddr_mj.run", "step", "--quiet", "--out", str(tmp_path)],
                       env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "libegl1" in lines[0] and "libosmesa6" in lines[0] and "--no-video" in lines[0]
    assert list(tmp_path.iterdir()) == []
