"""Videos of the physics runs: every controller's robot in one scene, each in its colour
with its own four cables and trail, a translucent ghost at the kinematic-ideal run's
position at the same instant, the reference path, and a caption with time and running
ISE. Frames are rendered once each and streamed to ffmpeg, so memory stays flat."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from .analysis import SLACK_TENSION, running_ise as _running_ise
from .registry import controllers as controller_registry
from .registry import plants as plant_registry
from .rendering import GHOST_ALPHA, REFERENCE_RGBA, SceneDrawer, scene_option, to3
from .report import label


def video_plant(results) -> str | None:
    """The plant whose runs the video shows: the first one with forces (cable tensions)."""
    for plant, d in results.records.items():
        if any(r.tension_dense is not None for r in d.values()):
            return plant
    return None


def ghost_plant(results) -> str | None:
    """The ideal plant whose runs are drawn as ghosts."""
    for plant in results.records:
        if getattr(plant_registry.get(plant), "ideal", False):
            return plant
    return None


def find_ffmpeg() -> str:
    """The system ffmpeg if there is one, else imageio-ffmpeg's bundled binary."""
    exe = shutil.which("ffmpeg")
    if exe:
        return exe
    import imageio_ffmpeg

    return imageio_ffmpeg.get_ffmpeg_exe()


def frame_indices(t_end: float, dt: float, fps: int, speed: float) -> np.ndarray:
    """Dense-grid index shown in each frame: frame f shows simulated time f * speed / fps."""
    n_frames = int(np.floor(t_end * fps / speed + 1e-9)) + 1
    t = np.arange(n_frames) * speed / fps
    return np.minimum(np.rint(t / dt).astype(int), int(round(t_end / dt)))


def running_ise(tr) -> np.ndarray:
    """Cumulative ∫e² dt per axis on the dense grid, shape (M, 2)."""
    return _running_ise(tr.t_dense, tr.error_dense)


def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow without FreeType
        return ImageFont.load_default()


class GlyphText:
    """Text stamped from a cache of glyph masks: the caption changes every frame, and
    drawing it with PIL costs more than rendering the scene's extra geoms."""

    def __init__(self, size: int):
        from PIL import Image, ImageDraw

        self.font = _font(size)
        self.height = int(size * 1.3)
        self._glyphs: dict[str, tuple[np.ndarray, int]] = {}
        self._image, self._draw = Image, ImageDraw

    def _glyph(self, ch: str) -> tuple[np.ndarray, int]:
        g = self._glyphs.get(ch)
        if g is None:
            adv = max(1, int(round(self.font.getlength(ch))))
            img = self._image.new("L", (adv + 2, self.height), 0)
            self._draw.Draw(img).text((0, 0), ch, fill=255, font=self.font)
            g = (np.asarray(img, dtype=np.float32)[..., None] / 255.0, adv)
            self._glyphs[ch] = g
        return g

    def mask(self, text: str) -> np.ndarray:
        """Coverage (h, w, 1) of `text`, glyph masks laid side by side at their advances."""
        parts = [self._glyph(ch) for ch in text]
        width = sum(adv for _, adv in parts) + 2
        out = np.zeros((self.height, width, 1), dtype=np.float32)
        x = 0
        for m, adv in parts:
            np.maximum(out[:, x : x + m.shape[1]], m, out=out[:, x : x + m.shape[1]])
            x += adv
        return out

    def draw(self, frame: np.ndarray, x: int, y: int, text: str, rgb) -> None:
        m = self.mask(text)
        h = min(m.shape[0], frame.shape[0] - y)
        w = min(m.shape[1], frame.shape[1] - x)
        if h <= 0 or w <= 0:
            return
        m = m[:h, :w]
        region = frame[y : y + h, x : x + w]
        region[:] = region + (np.asarray(rgb, dtype=np.float32) - region) * m


class Composer:
    """Renders frames of a set of physics runs (and their kinematic ghosts)."""

    def __init__(self, results, controllers, width: int, height: int, trail_seconds: float = 3.0):
        import mujoco

        from .model import build_model
        from .references import make_reference, path_points

        cfg = results.config
        self.model = build_model(cfg.robot)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        self.renderer = mujoco.Renderer(self.model, height=height, width=width)
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self.opt = scene_option()
        self.width, self.height = width, height
        self.controllers = list(controllers)
        phys = results.records[video_plant(results)]
        ghost = ghost_plant(results)
        kin = results.records.get(ghost, {}) if ghost else {}
        self.plant, self.ghost = video_plant(results), (f"{ghost}-ideal" if ghost else None)
        self.runs = [phys[c] for c in self.controllers]
        self.ghosts = [kin.get(c) for c in self.controllers]
        self.ise = [running_ise(tr) for tr in self.runs]
        self.anchors = to3(np.asarray(cfg.robot.plant_anchors, dtype=float))
        self.dt = cfg.robot.timestep
        self.force_limit = cfg.robot.force_limit
        self.trail = max(2, int(round(trail_seconds / self.dt)))
        ref = make_reference(cfg.scenario)
        self.path = to3(path_points(ref, cfg.scenario.duration, cfg.timing.ts), 0.001)
        self.ref_dense = phys[self.controllers[0]].reference_dense
        self.rgba = {c: np.array(controller_registry.color(c)) for c in self.controllers}
        self.text = GlyphText(max(10, height // 36))
        self.radius = 0.015

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _draw(self, j: int) -> None:
        draw = SceneDrawer(self.renderer.scene)
        ref_rgba = np.array(REFERENCE_RGBA)
        if len(self.path) > 1:
            draw.polyline(self.path, 2.0, ref_rgba)
        draw.sphere(to3(self.ref_dense[j], 0.001), 0.006, ref_rgba)  # where the reference is now
        for tr, ghost in zip(self.runs, self.ghosts):
            rgba = self.rgba[tr.controller]
            if ghost is not None:  # larger and lower: a ring around the effector when they coincide
                draw.sphere(to3(ghost.position_dense[j], -0.4 * self.radius), 1.25 * self.radius,
                            np.r_[rgba[:3], GHOST_ALPHA])
        for tr in self.runs:
            rgba = self.rgba[tr.controller]
            p = to3(tr.position_dense[j])
            lo = max(0, j - self.trail)
            step = max(1, (j - lo) // 20)
            trail = to3(tr.position_dense[lo : j + 1 : step], 0.0005)
            if len(trail) > 1:
                draw.polyline(np.vstack([trail, p]), 2.0, np.r_[rgba[:3], 0.8])
            hi = max(tr.t_max, 1e-9) if tr.t_max > 0 else self.force_limit
            for a, t in zip(self.anchors, tr.tension_dense[j]):
                slack = t < SLACK_TENSION  # slack cables thin and faint; taut ones darker the more they pull
                shade = 1.0 - 0.6 * min(1.0, float(t) / hi)
                draw.segment(a, p, 1.0 if slack else 1.5 + 2.0 * min(1.0, float(t) / hi),
                             np.r_[rgba[:3] * (1.0 if slack else shade), 0.45 if slack else 1.0], line=True)
            draw.sphere(p, self.radius, rgba)

    def _caption(self, frame: np.ndarray, j: int) -> np.ndarray:
        """Time, and each controller's running ISE in its colour."""
        x0, y0, line = 8, 4, self.text.height
        self.text.draw(frame, x0, y0, f"t = {j * self.dt:6.2f} s   {self.plant} runs, ghosts: {self.ghost or 'none'}", (20, 20, 20))
        for i, (tr, ise) in enumerate(zip(self.runs, self.ise)):
            col = tuple(int(255 * c) for c in self.rgba[tr.controller][:3])
            y = y0 + line * (i + 1)
            self.text.draw(frame, x0, y, label(tr.controller), col)
            self.text.draw(frame, x0 + 6 * line, y, f"ISE x {ise[j, 0]:.3e}   y {ise[j, 1]:.3e}", col)
        return frame

    def render(self, j: int) -> np.ndarray:
        self.renderer.update_scene(self.data, camera="top", scene_option=self.opt)
        self._draw(j)
        return self._caption(self.renderer.render(), j)


def encode(path: Path, frames, shape: tuple[int, int], fps: int, crf: int = 23, preset: str = "veryfast",
           progress=None) -> int:
    """Stream frames (an iterable of HxWx3 uint8) into an H.264 MP4; returns the count."""
    import mediapy

    mediapy.set_ffmpeg(find_ffmpeg())
    n = 0
    with mediapy.VideoWriter(
        path, shape, fps=fps, crf=crf, ffmpeg_args=["-preset", preset, "-pix_fmt", "yuv420p"]
    ) as w:
        for frame in frames:
            w.add_image(frame)
            n += 1
            if progress is not None:
                progress(1)
    return n


def write_video(results, path: Path, controllers, quiet: bool = True) -> int:
    import sys

    vc = results.config.output.video
    some = results.records[video_plant(results)][controllers[0]]
    idx = frame_indices(some.t_dense[-1], some.dt, vc.fps, vc.speed)
    bar = None
    if not quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(idx), desc=f"render+encode {path.name}", unit="frame", leave=False)
    try:
        with Composer(results, controllers, vc.width, vc.height, vc.trail_seconds) as comp:
            return encode(path, (comp.render(int(j)) for j in idx), (vc.height, vc.width), vc.fps,
                          vc.crf, vc.preset, bar.update if bar else None)
    finally:
        if bar:
            bar.close()


def write_videos(results, out: Path, quiet: bool = True) -> list[Path]:
    ctrls = list(results.records[video_plant(results)])
    paths = [out / "video.mp4"]
    write_video(results, paths[0], ctrls, quiet)
    if results.config.output.video.per_controller:
        for c in ctrls:
            paths.append(out / f"video_{c}.mp4")
            write_video(results, paths[-1], [c], quiet)
    return paths
