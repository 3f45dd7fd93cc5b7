"""Videos of the physics runs: every controller's robot in one scene, each in its colour
with its own four cables and trail, a translucent ghost at the kinematic-ideal run's
position at the same instant, the reference path, and a caption with time and running
ISE. Frames are rendered once each and streamed to ffmpeg, so memory stays flat."""

from __future__ import annotations

import dataclasses
import subprocess
import tempfile
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cddr_mj.analysis.metrics import SLACK_TENSION, ghost_plant, video_plant  # noqa: F401  (video_plant: part of this module's API)
from cddr_mj.analysis.metrics import running_ise as _running_ise
from cddr_mj.core.resources import find_ffmpeg
from cddr_mj.outputs.raster import Camera, disc, fill, line, polyline, ring, opencv
from cddr_mj.core.registry import controllers as controller_registry
from cddr_mj.outputs.rendering import (
    GHOST_ALPHA,
    REFERENCE_RGBA,
    GLUnavailable,
    SceneDrawer,
    mark_gl_used,
    no_gl,
    scene_option,
    to3,
    gl_in_process,
    world_to_pixel,
)
from cddr_mj.outputs.tables import label
from cddr_mj.core.jobs import run_jobs
from cddr_mj.model.mjcf import build_model, pose_to_qpos, scene_model
from cddr_mj.control.references import make_reference, path_points, run_reference
from PIL import Image, ImageDraw, ImageFont
from cddr_mj.core.lazy import mujoco


def frame_indices(t_end: float, dt: float, fps: int, speed: float) -> np.ndarray:
    """Dense-grid index shown in each frame: frame f shows simulated time f * speed / fps."""
    n_frames = int(np.floor(t_end * fps / speed + 1e-9)) + 1
    t = np.arange(n_frames) * speed / fps
    return np.minimum(np.rint(t / dt).astype(int), int(round(t_end / dt)))


def running_ise(tr) -> np.ndarray:
    """Cumulative ∫e² dt per axis on the dense grid, shape (M, 2)."""
    return _running_ise(tr.t_dense, tr.error_dense)


def _font(size: int):

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow without FreeType
        return ImageFont.load_default()


class GlyphText:
    """Text stamped from a cache of glyph masks: the caption changes every frame, and
    drawing it with PIL costs more than rendering the scene's moving parts. Each glyph is
    kept as the pixels it covers (rows, columns, coverage); a text is its glyphs' pixels
    side by side at their advances, blended into the frame in one step."""

    def __init__(self, size: int):

        self.font = _font(size)
        self.height = int(size * 1.3)
        self._glyphs: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, int]] = {}
        self._texts: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._image, self._draw = Image, ImageDraw

    def _glyph(self, ch: str):
        g = self._glyphs.get(ch)
        if g is None:
            adv = max(1, int(round(self.font.getlength(ch))))
            img = self._image.new("L", (adv + 2, self.height), 0)
            self._draw.Draw(img).text((0, 0), ch, fill=255, font=self.font)
            m = np.asarray(img, dtype=np.float32) / 255.0
            ys, xs = np.nonzero(m)
            g = (ys, xs, m[ys, xs][:, None], adv)
            self._glyphs[ch] = g
        return g

    def width(self, text: str) -> int:
        """Pixels from the start of `text` to the start of what would follow it."""
        return sum(self._glyph(ch)[3] for ch in text)

    def _stamp(self, text: str):
        """The pixels `text` covers (rows, columns, coverage (n, 1)); those of texts that
        repeat are kept. Where two glyphs' edges meet, the later one's coverage counts."""
        hit = self._texts.get(text)
        if hit is not None:
            return hit
        ys, xs, a, x = [], [], [], 0
        for ch in text:
            gy, gx, ga, adv = self._glyph(ch)
            ys.append(gy)
            xs.append(gx + x)
            a.append(ga)
            x += adv
        out = (np.concatenate(ys), np.concatenate(xs), np.concatenate(a)) if ys else (
            np.zeros(0, int), np.zeros(0, int), np.zeros((0, 1), np.float32))
        if len(self._texts) < 64:
            self._texts[text] = out
        return out

    def draw(self, frame: np.ndarray, x: int, y: int, text: str, rgb) -> None:
        """Blend `text` in colour rgb (0-255) into the frame, top-left at (x, y): only the
        pixels its glyphs cover are touched."""
        ys, xs, a = self._stamp(text)
        x, y = max(0, int(x)), max(0, int(y))
        h, w = frame.shape[0] - y, frame.shape[1] - x
        if h <= 0 or w <= 0:
            return
        ok = (ys < h) & (xs < w)
        if not ok.all():
            ys, xs, a = ys[ok], xs[ok], a[ok]
        ys, xs = ys + y, xs + x
        px = frame[ys, xs].astype(np.float32)
        frame[ys, xs] = px + (np.asarray(rgb, dtype=np.float32) - px) * a


RENDERERS = ("raster", "mujoco")


def nice(x: float) -> float:
    """The largest of 1, 2, 5 × 10^k not above x."""
    if not np.isfinite(x) or x <= 0:
        return 1.0
    k = np.floor(np.log10(x))
    for m in (5.0, 2.0, 1.0):
        if m * 10**k <= x:
            return float(m * 10**k)
    return float(10**k)


def params_text(results) -> str:
    """The caption's gains: each controller's numeric parameters."""

    parts = []
    for c, p in results.config.controller_params.items():
        if p is None:
            continue
        nums = [f"{f.name} {getattr(p, f.name):g}" for f in dataclasses.fields(p) if isinstance(getattr(p, f.name), float)]
        parts.append(f"{label(c)}: {', '.join(nums)}")
    return "; ".join(parts)


def clip_segment(c, q, box) -> tuple[float, float]:
    """The end of the segment from c (inside box = (x0, y0, x1, y1)) towards q, cut at the
    box's edge: q itself when q is inside."""
    (cx, cy), (qx, qy) = (float(c[0]), float(c[1])), (float(q[0]), float(q[1]))
    x0, y0, x1, y1 = box
    t = 1.0
    for d, lo, hi, o in ((qx - cx, x0, x1, cx), (qy - cy, y0, y1, cy)):
        if d > 0:
            t = min(t, (hi - o) / d)
        elif d < 0:
            t = min(t, (lo - o) / d)
    t = max(0.0, t)
    return (qx, qy) if t >= 1.0 else (cx + t * (qx - cx), cy + t * (qy - cy))


class Composer:
    """Renders frames of a set of physics runs (and their kinematic ghosts), with the error
    magnifier, the tension bars, a legend and a caption drawn over the scene."""

    def __init__(self, results, controllers, width: int, height: int, trail_seconds: float = 3.0,
                 renderer: str = "raster"):

        if renderer not in RENDERERS:
            raise ValueError(f"renderer must be one of {', '.join(RENDERERS)}, got {renderer!r}")
        self.renderer_kind = renderer
        cfg = results.config
        self.model = scene_model(cfg.robot, offscreen=(width, height))
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        if no_gl():  # no GL here: the 2-D path draws the backdrop too (raster renderer only)
            if renderer != "raster":
                raise GLUnavailable(f"--video-renderer {renderer} needs GL ({no_gl()})")
            self.renderer = None
        else:
            mark_gl_used()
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
        self.force_limit = cfg.physics.force_limit
        self.trail = max(2, int(round(trail_seconds / self.dt)))
        ref = make_reference(cfg.scenario)
        self.path = to3(path_points(ref, cfg.scenario.duration, cfg.timing.ts), 0.001)
        self.ref_dense = phys[self.controllers[0]].reference_dense
        self.rgba = {c: np.array(controller_registry.color(c)) for c in self.controllers}
        self.text = GlyphText(max(10, height // 36))
        self.small = GlyphText(max(9, height // 44))
        self.radius = 0.015
        r = cfg.physics
        self.t_band = (r.pretension, r.t_high) if r.taut else None
        self.caption = (f"{cfg.scenario.name}, {self.plant}: {r.mass:g} kg, kv {r.kv:g}, {r.plane}, {r.winch} winch, "
                        + (f"t in [{r.pretension:g}, {r.t_high:g}] N ({r.tension_method})" if r.taut else "no pretension"))
        self.gains = params_text(results)
        # the magnifier: P - Pd of every run, scaled so that the runs' 95th percentile after the first
        # second fills 40 % of the inset's half-width
        self.inset = max(60, min(width, height) // 3)
        self.camera = Camera(self.model, self.data, "top", width, height)
        self._layout()
        mm = []
        for tr in self.runs:
            d = np.hypot(*(tr.position_dense - tr.reference_dense).T)
            late = d[tr.t_dense > min(1.0, 0.5 * tr.t_dense[-1])]
            mm.append(np.percentile(late if len(late) else d, 95))
        self.px_per_m = self._px_per_m()
        want = 0.4 * (self.inset / 2) / max(max(mm), 1e-6) / self.px_per_m
        self.magnify = max(1.0, nice(want))
        bar_m = nice(0.25 * self.inset / (self.px_per_m * self.magnify))
        self.bar_m = bar_m
        self.backdrop = None  # the raster renderer's, made at the first frame (after a grid sets magnify)
        self._px_cache = None

    def _px_per_m(self) -> float:

        a = world_to_pixel(self.model, self.data, "top", self.width, self.height, (0.0, 0.0, 0.0))
        b = world_to_pixel(self.model, self.data, "top", self.width, self.height, (0.1, 0.0, 0.0))
        return float(np.hypot(b[0] - a[0], b[1] - a[1]) / 0.1)

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _layout(self) -> None:
        """Where the panels go: the magnifier in the free margin right of the frame when
        there is room for one at least 60 pixels wide (else over the scene, bottom right),
        the tension bars bottom left. `static_clear` says whether every fixed part of the
        overlay lies outside the region the moving parts can reach (the anchors' hull)."""
        cam = self.camera
        a = cam.pixels(self.anchors)
        pad = cam.radius(self.anchors[0], 1.25 * self.radius) + 3
        self.hull = (a[:, 0].min() - pad, a[:, 1].min() - pad, a[:, 0].max() + pad, a[:, 1].max() + pad)
        free = self.width - 6 - int(np.ceil(self.hull[2]))
        if 60 <= free < self.inset:
            self.inset = free
        s, h = self.inset, self.small.height
        self.inset_xy = (self.width - s - 6, self.height - s - 8 - 2 * h)  # above the two caption lines
        bars_w = 6 + len(self.runs) * 30 + 4
        self.bars_box = (2, self.inset_xy[1] - 2, bars_w, self.inset_xy[1] + s + 2)
        lines = 1 + len(self.runs)
        boxes = [
            (self.inset_xy[0], self.inset_xy[1], self.inset_xy[0] + s, self.inset_xy[1] + s), self.bars_box,
            (0, 0, 8 + 6 * self.text.height + self.text.width("ISE x 0.000e+00   y 0.000e+00"), 4 + lines * self.text.height),
            (max(0, self.width - 170), 0, self.width, 4 + 3 * h), (0, self.height - 2 * h - 2, self.width, self.height),
        ]
        hx0, hy0, hx1, hy1 = self.hull
        self.static_clear = all(x1 <= hx0 or x0 >= hx1 or y1 <= hy0 or y0 >= hy1 for x0, y0, x1, y1 in boxes)

    def _backdrop(self) -> np.ndarray:
        """The static scene (floor, frame, anchors, reference path) rendered once by MuJoCo,
        with the fixed part of the overlay on it when nothing that moves can pass under it;
        without GL, drawn by the same 2-D path as the moving parts."""
        if self.renderer is None:
            img = self._backdrop_2d()
        else:
            self.renderer.update_scene(self.data, camera="top", scene_option=self.opt)
            self._draw_path(SceneDrawer(self.renderer.scene))
            img = self.renderer.render()
        self.floor = np.median(np.concatenate([img[:4, :4], img[-4:, -4:]]).reshape(-1, 3), axis=0)
        if self.static_clear:
            self._static_overlay(img)
        return img

    BACKDROP_2D = {"floor": (240, 240, 235), "frame": (115, 115, 128), "anchor": (191, 38, 38)}

    def _backdrop_2d(self) -> np.ndarray:
        """The static scene without GL: the floor's colour, the frame's edges, the anchors
        and the reference path, through the camera's projection (the model's sizes)."""
        cam, c = self.camera, self.BACKDROP_2D
        img = np.empty((self.height, self.width, 3), dtype=np.uint8)
        img[:] = c["floor"]
        a = cam.pixels(self.anchors)
        edge = max(1.0, 2 * cam.radius(self.anchors[0], 0.004))
        polyline(img, np.vstack([a, a[:1]]), c["frame"], edge)
        for p in a:
            disc(img, p, cam.radius(self.anchors[0], 0.012), c["anchor"])
        if len(self.path) > 1:
            polyline(img, cam.pixels(self.path), np.array(REFERENCE_RGBA[:3]) * 255, 2.0)
        return img

    def _draw_path(self, draw) -> None:
        if len(self.path) > 1:
            draw.polyline(self.path, 2.0, np.array(REFERENCE_RGBA))

    def _trail(self, tr, j: int) -> np.ndarray:
        """World points of the last trail_seconds of a run, about 20 of them, ending at j."""
        lo = max(0, j - self.trail)
        step = max(1, (j - lo) // 20)
        return np.vstack([tr.position_dense[lo : j + 1 : step], tr.position_dense[j]])

    def _cable_style(self, tr, t: float) -> tuple[float, np.ndarray, float]:
        """Width (pixels), rgb (0-1) and opacity of a cable at tension t: slack cables thin
        and faint, taut ones darker and wider the more they pull."""
        hi = max(tr.t_max, 1e-9) if tr.t_max > 0 else self.force_limit
        rgb = self.rgba[tr.controller][:3]
        if t < SLACK_TENSION:
            return 1.0, rgb, 0.45
        k = min(1.0, float(t) / hi)
        return 1.5 + 2.0 * k, rgb * (1.0 - 0.6 * k), 1.0

    def _raster(self, j: int, out: np.ndarray | None = None) -> np.ndarray:
        """The backdrop with the moving parts drawn on it, in the order MuJoCo's depth
        test gives them: ghosts (below), trails, cables, the reference point, effectors."""
        if out is None:
            frame = self.backdrop.copy()
        else:
            frame = out
            np.copyto(frame, self.backdrop)
        cam, floor, px = self.camera, self.floor, self._px
        for tr, ghost in zip(self.runs, self.ghosts):
            if ghost is not None:
                g = cam.pixels(to3(ghost.position_dense[j], -0.4 * self.radius))
                disc(frame, g, px["ghost"], self.rgba[tr.controller][:3] * 255, px["ghost_alpha"])
        for tr in self.runs:
            rgb = self.rgba[tr.controller][:3] * 255
            trail = cam.pixels(to3(self._trail(tr, j), 0.0005))
            polyline(frame, trail, 0.8 * rgb + 0.2 * floor, 2.0)
        here = cam.pixels(to3(np.array([tr.position_dense[j] for tr in self.runs])))
        for tr, p in zip(self.runs, here):
            for a, t in zip(px["anchors"], tr.tension_dense[j]):
                width, rgb, alpha = self._cable_style(tr, float(t))
                # MuJoCo draws a GL line of width w about w / 2 pixels wide here
                line(frame, a, p, alpha * rgb * 255 + (1 - alpha) * floor, width / 2)
        disc(frame, cam.pixels(to3(self.ref_dense[j], 0.001)), px["ref"], np.array(REFERENCE_RGBA[:3]) * 255)
        for tr, p in zip(self.runs, here):
            rgb = self.rgba[tr.controller][:3] * 255
            disc(frame, p, px["effector"], rgb, outline=0.6 * rgb)
        return frame

    @property
    def _px(self) -> dict:
        """Pixel sizes and positions that do not change: anchors, radii."""
        if self._px_cache is None:
            cam, o = self.camera, np.zeros(3)
            self._px_cache = {
                "anchors": cam.pixels(self.anchors),
                "ghost": cam.radius(to3(o[:2], -0.4 * self.radius), 1.25 * self.radius),
                "ghost_alpha": 1 - (1 - GHOST_ALPHA) ** 2,  # as MuJoCo shows it: a sphere's two faces blend
                "ref": cam.radius(to3(o[:2], 0.001), 0.006),
                "effector": cam.radius(o, self.radius),
            }
        return self._px_cache

    def _mujoco(self, j: int) -> np.ndarray:
        self.renderer.update_scene(self.data, camera="top", scene_option=self.opt)
        self._draw(j)
        return self.renderer.render()

    def _draw(self, j: int) -> None:
        draw = SceneDrawer(self.renderer.scene)
        ref_rgba = np.array(REFERENCE_RGBA)
        self._draw_path(draw)
        draw.sphere(to3(self.ref_dense[j], 0.001), 0.006, ref_rgba)  # where the reference is now
        for tr, ghost in zip(self.runs, self.ghosts):
            rgba = self.rgba[tr.controller]
            if ghost is not None:  # larger and lower: a ring around the effector when they coincide
                draw.sphere(to3(ghost.position_dense[j], -0.4 * self.radius), 1.25 * self.radius,
                            np.r_[rgba[:3], GHOST_ALPHA])
        for tr in self.runs:
            rgba = self.rgba[tr.controller]
            p = to3(tr.position_dense[j])
            trail = to3(self._trail(tr, j), 0.0005)
            if len(trail) > 1:
                draw.polyline(trail, 2.0, np.r_[rgba[:3], 0.8])
            for a, t in zip(self.anchors, tr.tension_dense[j]):
                width, rgb, alpha = self._cable_style(tr, float(t))
                draw.segment(a, p, width, np.r_[rgb, alpha], line=True)
            draw.sphere(p, self.radius, rgba)

    def _static_overlay(self, frame: np.ndarray) -> None:
        """What does not change from frame to frame: texts, the panels' backgrounds, the
        magnifier's frame, cross and scale bar, the legend and the caption."""
        dark = (30, 30, 30)
        x0, y0, lh = 8, 4, self.text.height
        t_w = self.text.width("t = ")
        self.text.draw(frame, x0, y0, "t = ", (20, 20, 20))
        self.text.draw(frame, x0 + t_w + self.text.width("000.00"),
                       y0, f" s   {self.plant} runs, ghosts: {self.ghost or 'none'}", (20, 20, 20))
        for i, tr in enumerate(self.runs):
            col = tuple(int(255 * c) for c in self.rgba[tr.controller][:3])
            y = y0 + lh * (i + 1)
            self.text.draw(frame, x0, y, label(tr.controller), col)
            self.text.draw(frame, x0 + 6 * lh, y, "ISE x", col)
            self.text.draw(frame, self._ise_x()[1] - self.text.width("y "), y, "y", col)
        # magnifier
        ix, iy = self.inset_xy
        s = self.inset
        fill(frame, ix, iy, ix + s, iy + s, (255, 255, 255), 0.85)
        for e in ((ix, iy, ix + s, iy + 1), (ix, iy + s - 1, ix + s, iy + s), (ix, iy, ix + 1, iy + s),
                  (ix + s - 1, iy, ix + s, iy + s)):
            fill(frame, *e, (90, 90, 90))
        c = self.inset_point((0.0, 0.0))
        purple = np.array(REFERENCE_RGBA[:3]) * 255
        line(frame, (c[0] - 6, c[1]), (c[0] + 6, c[1]), purple, 1)
        line(frame, (c[0], c[1] - 6), (c[0], c[1] + 6), purple, 1)
        bar = self.bar_m * self.px_per_m * self.magnify
        line(frame, (ix + 6, iy + s - 8), (ix + 6 + bar, iy + s - 8), dark, 2)
        self.small.draw(frame, ix + 4, iy + 2, f"error x{self.magnify:g}", dark)
        self.small.draw(frame, ix + 8 + int(bar), iy + s - 8 - self.small.height // 2, f"{self.bar_m * 1000:g} mm", dark)
        # tension panel
        fill(frame, *self.bars_box, (255, 255, 255), 0.7)
        self.small.draw(frame, 4, iy + s - self.small.height + 1, f"tension 0-{self.force_limit:g} N", dark)
        # legend, caption
        x = max(0, self.width - 170)
        purple_t = tuple(int(255 * c) for c in REFERENCE_RGBA[:3])
        self.small.draw(frame, x, 4, "purple: reference path, dot: Pd(t)", purple_t)
        self.small.draw(frame, x, 4 + self.small.height, "rings: kinematic-ideal ghost", (40, 40, 40))
        self.small.draw(frame, x, 4 + 2 * self.small.height, "dark cable: high tension", (40, 40, 40))
        y = self.height - self.small.height - 2
        self.small.draw(frame, 4, y - self.small.height, self.caption, dark)
        self.small.draw(frame, 4, y, self.gains[: 2 * self.width // max(1, self.small.height // 2)], dark)

    def _ise_x(self) -> tuple[int, int]:
        """Columns of the two running-ISE numbers of a caption line."""
        x = 8 + 6 * self.text.height + self.text.width("ISE x ")
        return x, x + self.text.width("0.000e+00   y ")

    def _dynamic_overlay(self, frame: np.ndarray, j: int) -> None:
        """What changes: the time, each controller's running ISE, the error vectors, the
        tension bars."""
        x0, y0, lh = 8, 4, self.text.height
        t = f"{j * self.dt:.2f}"  # right-aligned in its field
        self.text.draw(frame, x0 + self.text.width("t = 000.00") - self.text.width(t), y0, t, (20, 20, 20))
        xa, xb = self._ise_x()
        for i, (tr, ise) in enumerate(zip(self.runs, self.ise)):
            col = tuple(int(255 * c) for c in self.rgba[tr.controller][:3])
            y = y0 + lh * (i + 1)
            self.text.draw(frame, xa, y, f"{ise[j, 0]:.3e}", col)
            self.text.draw(frame, xb, y, f"{ise[j, 1]:.3e}", col)
        c = self.inset_point((0.0, 0.0))
        box = (self.inset_xy[0] + 1, self.inset_xy[1] + 1, self.inset_xy[0] + self.inset - 2,
               self.inset_xy[1] + self.inset - 2)
        for tr, ghost in zip(self.runs, self.ghosts):
            col = self.rgba[tr.controller][:3] * 255
            if ghost is not None:
                g = self.inset_point(ghost.position_dense[j] - ghost.reference_dense[j])
                if clip_segment(c, g, box) == g:  # a ghost beyond the inset is not drawn
                    ring(frame, g, 4, col, 1)
            q = self.inset_point(tr.position_dense[j] - tr.reference_dense[j])
            end = clip_segment(c, q, box)  # an error larger than the inset ends at its edge, unmarked
            line(frame, c, end, col, 2)
            if end == q:
                fill(frame, int(q[0]) - 2, int(q[1]) - 2, int(q[0]) + 3, int(q[1]) + 3, col)
        top = self.inset_xy[1]
        hb = self.inset - self.small.height
        fmax = self.force_limit
        y_of = lambda t: top + hb - int(round(hb * min(1.0, max(0.0, t / fmax))))  # noqa: E731
        x = 6
        for tr in self.runs:
            col = self.rgba[tr.controller][:3] * 255
            for i, t in enumerate(tr.tension_dense[j]):
                fill(frame, x + 6 * i, y_of(float(t)), x + 6 * i + 5, top + hb, col)
            if self.t_band:
                for t in self.t_band:
                    line(frame, (x - 1, y_of(t)), (x + 24, y_of(t)), (40, 140, 40), 1)
            x += 30

    def inset_origin(self) -> tuple[int, int]:
        """Top-left pixel of the magnifier inset (bottom right: in the margin right of the
        frame when it is wide enough)."""
        return self.inset_xy

    def inset_point(self, d) -> tuple[float, float]:
        """Pixel in the inset of an offset d = P - Pd (m, world x right, y up)."""
        x0, y0 = self.inset_origin()
        c = (x0 + self.inset / 2, y0 + self.inset / 2)
        k = self.px_per_m * self.magnify
        return (c[0] + k * float(d[0]), c[1] - k * float(d[1]))

    def render(self, j: int, out: np.ndarray | None = None) -> np.ndarray:
        """Frame j (an index of the dense grid); with the raster renderer drawn into `out`
        when given (a buffer the caller reuses from frame to frame)."""
        if self.renderer_kind == "raster":
            if self.backdrop is None:
                self.backdrop = self._backdrop()
            frame = self._raster(j, out)
            if not self.static_clear:
                self._static_overlay(frame)
        else:
            frame = self._mujoco(j)
            self._static_overlay(frame)
        self._dynamic_overlay(frame, j)
        return frame


class GridComposer:
    """One panel per controller side by side (the 'grid' layout), each a Composer."""

    def __init__(self, results, controllers, width: int, height: int, trail_seconds: float = 3.0,
                 renderer: str = "raster"):
        """Each panel has the --size of the overlay video (so that it sees the whole frame),
        shrunk where n panels side by side would pass 1920 pixels."""
        n = len(controllers)
        pw = min(width, 1920 // n) // 2 * 2
        ph = max(16, int(round(height * pw / width / 2)) * 2)
        self.panels = [Composer(results, [c], pw, ph, trail_seconds, renderer) for c in controllers]
        self.width, self.height = pw * n, ph
        mag = min(p.magnify for p in self.panels)  # one magnification, so that the panels compare
        for p in self.panels:
            p.magnify = mag
            p.bar_m = nice(0.25 * p.inset / (p.px_per_m * mag))

    def render(self, j: int, out: np.ndarray | None = None) -> np.ndarray:
        return np.concatenate([p.render(j) for p in self.panels], axis=1)

    def close(self) -> None:
        for p in self.panels:
            p.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def encode(path: Path, frames, shape: tuple[int, int], fps: int, crf: int = 23, preset: str = "veryfast",
           progress=None, threads: int = 0) -> int:
    """Stream frames (an iterable of HxWx3 uint8 RGB, H and W even) into an H.264 MP4 that
    browsers play (yuv420p, moov atom first); returns the count. threads 0: x264 chooses.

    OpenCV converts each frame to I420 (BT.601, limited range: what ffmpeg's own RGB
    conversion gives) before the pipe: half the bytes of RGB, and no conversion in
    ffmpeg (`python -m cddr_mj.bench video`)."""

    cv2 = opencv()
    h, w = shape
    cmd = [find_ffmpeg(), "-v", "error", "-y", "-f", "rawvideo", "-pix_fmt", "yuv420p", "-s", f"{w}x{h}", "-r", str(fps),
           "-i", "-", "-an", "-c:v", "libx264", "-preset", preset, "-crf", str(crf), "-pix_fmt", "yuv420p",
           "-color_range", "tv", "-colorspace", "smpte170m", "-color_primaries", "smpte170m", "-color_trc", "smpte170m",
           "-movflags", "+faststart"]
    if threads:
        cmd += ["-threads", str(int(threads))]
    n = 0
    with tempfile.TemporaryFile() as err:
        proc = subprocess.Popen([*cmd, str(path)], stdin=subprocess.PIPE, stderr=err)
        try:
            for frame in frames:
                if frame.shape != (h, w, 3):
                    raise ValueError(f"frame {n} has shape {frame.shape}, expected {(h, w, 3)}")
                proc.stdin.write(cv2.cvtColor(np.ascontiguousarray(frame), cv2.COLOR_RGB2YUV_I420).data)
                n += 1
                if progress is not None:
                    progress(1)
        except BrokenPipeError:
            pass  # ffmpeg stopped: its message follows
        except BaseException:
            proc.kill()
            proc.wait()
            raise
        finally:
            if proc.stdin and not proc.stdin.closed:
                try:
                    proc.stdin.close()
                except BrokenPipeError:
                    pass
        code = proc.wait()
        if code != 0:
            err.seek(0)
            lines = err.read().decode(errors="replace").strip().splitlines()
            raise RuntimeError(f"ffmpeg failed writing {Path(path).name} (exit code {code}): {lines[-1] if lines else ''}")
    return n


_COMPOSERS: dict = {}  # this process's: one Composer (and GL context) per video, kept across its chunks


def _composer(results, controllers: tuple[str, ...]):
    key = (id(results), controllers)
    comp = _COMPOSERS.get(key)
    if comp is None:
        vc = results.config.output.video
        if not results.config.robot.paper_robot:
            kind = RobotComposer  # any robot: MuJoCo renders each frame
        else:
            kind = GridComposer if (vc.layout == "grid" and len(controllers) > 1) else Composer
        comp = _COMPOSERS[key] = kind(results, list(controllers), vc.width, vc.height, vc.trail_seconds, vc.renderer)
    return comp


def close_composers() -> None:
    """Release this process's renderers (after its last video chunk)."""
    while _COMPOSERS:
        _COMPOSERS.popitem()[1].close()


@dataclass(frozen=True)
class VideoPlan:
    """One video: its frames in chunks, each chunk encoded into its own part file by a
    job; `finish` joins the parts without re-encoding."""

    path: Path
    controllers: tuple[str, ...]
    chunks: tuple[np.ndarray, ...]
    parts: tuple[Path, ...]

    @property
    def frames(self) -> int:
        return sum(len(c) for c in self.chunks)

    def finish(self) -> None:
        if len(self.parts) == 1:
            self.parts[0].replace(self.path)
        else:
            concat(list(self.parts), self.path)


def plan_video(results, path: Path, controllers, workers: int = 1) -> VideoPlan:
    """With workers > 1, about four chunks a worker (at least 60 frames each), so that the
    workers stay busy to the end; one chunk otherwise."""
    vc = results.config.output.video
    some = results.records[video_plant(results)][controllers[0]]
    idx = frame_indices(some.t_dense[-1], some.dt, vc.fps, vc.speed)
    n = 1 if workers <= 1 else max(1, min(4 * workers, len(idx) // 60))
    chunks = tuple(c for c in np.array_split(idx, n) if len(c))
    parts = tuple(path.with_name(f".{path.stem}.part{i}.mp4") for i in range(len(chunks)))
    return VideoPlan(Path(path), tuple(controllers), chunks, parts)


def video_jobs(results, plan: VideoPlan, workers: int = 1) -> list:
    """One job per chunk: render its frames and encode them into its part file."""

    vc = results.config.output.video
    # x264's own threads would only compete with the other workers
    threads = max(1, (os.cpu_count() or 1) // workers) if workers > 1 else 0

    def job(idx, part):
        def run():
            comp = _composer(results, plan.controllers)
            buf = np.empty((comp.height, comp.width, 3), dtype=np.uint8)  # encode reads each frame before the next
            encode(part, (comp.render(int(j), buf) for j in idx), (comp.height, comp.width), vc.fps, vc.crf,
                   vc.preset, threads=threads)
        return run

    return [job(c, p) for c, p in zip(plan.chunks, plan.parts)]


def concat(parts: list[Path], path: Path) -> None:
    """Join H.264 segments without re-encoding (ffmpeg's concat demuxer), faststart."""

    listing = path.with_suffix(".segments.txt")
    listing.write_text("".join(f"file '{p.resolve()}'\n" for p in parts))
    r = subprocess.run([find_ffmpeg(), "-v", "error", "-y", "-f", "concat", "-safe", "0", "-i", str(listing), "-c", "copy",
                        "-movflags", "+faststart", str(path)], capture_output=True, text=True)
    listing.unlink()
    for p in parts:
        p.unlink()
    if r.returncode != 0:
        raise RuntimeError(f"joining the video segments failed: {r.stderr.strip().splitlines()[-1:]}")


def video_plans(results, out: Path, workers: int = 1) -> list[VideoPlan]:
    """video.mp4 with every controller, and with --video-per-controller one video each."""
    ctrls = list(results.records[video_plant(results)])
    plans = [plan_video(results, out / "video.mp4", ctrls, workers)]
    if results.config.output.video.per_controller:
        plans += [plan_video(results, out / f"video_{c}.mp4", [c], workers) for c in ctrls]
    return plans


def gl_jobs(jobs: list, others: list = ()) -> dict:
    """run_jobs' arguments for rendering jobs: the workers' queue, or, in a process that
    already has a GL context (a test, a notebook), this process (forked renderers would
    hang); `others` go to the workers either way."""

    if gl_in_process():
        return {"jobs": list(others), "here": list(jobs)}
    return {"jobs": list(jobs) + list(others), "here": []}


def write_video(results, path: Path, controllers, workers: int = 1) -> int:
    """Render and encode one video; returns its frame count."""

    plan = plan_video(results, path, controllers, workers)
    run_jobs(**gl_jobs(video_jobs(results, plan, workers)), workers=workers, finish=[close_composers],
             what="a video chunk")
    plan.finish()
    return plan.frames


class RobotComposer:
    """Frames of any robot (robot files): MuJoCo renders every frame from the robot's camera
    ("top" for planar robots, "view" for spatial ones): each controller's platform and cables
    in its colour, each cable shaded by its tension (faint when slack), the reference path,
    time and running ISE per controller. Several controllers share one scene."""

    def __init__(self, results, controllers, width: int, height: int, trail_seconds: float = 3.0,
                 renderer: str = "mujoco"):

        cfg = results.config
        self._mj = mujoco
        self.geo = cfg.robot.plant_geometry
        self.model = build_model(cfg.robot, offscreen=(width, height))
        self.datas = {c: mujoco.MjData(self.model) for c in controllers}
        mark_gl_used()
        self.renderer = mujoco.Renderer(self.model, height=height, width=width)
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self.opt = mujoco.MjvOption()  # the model's own platform and cables, drawn by MuJoCo
        self.pert = mujoco.MjvPerturb()
        self.camera = "top" if self.geo.planar else "view"
        self.width, self.height = width, height
        self.controllers = list(controllers)
        self.plant = video_plant(results)
        phys = results.records[self.plant]
        self.runs = [phys[c] for c in self.controllers]
        self.qpos = [pose_to_qpos(self.geo, tr.position_dense) for tr in self.runs]
        self.ise = [running_ise(tr) for tr in self.runs]
        self.rgba = {c: np.array(controller_registry.color(c)) for c in self.controllers}
        self.t_high = cfg.physics.t_high
        pts = np.asarray(path_points(run_reference(cfg), cfg.scenario.duration, cfg.timing.ts), dtype=float)
        self.path = np.zeros((len(pts), 3))
        self.path[:, : self.geo.npos] = pts[:, : self.geo.npos]
        self.text = GlyphText(max(10, height // 36))
        self.small = GlyphText(max(9, height // 44))
        r = cfg.physics
        self.caption = (f"{self.geo.name} ({self.geo.motion}, {self.geo.n} cables), {cfg.scenario.name}, {self.plant}: "
                        f"{r.mass:g} kg, kv {r.kv:g}, t in [{r.pretension:g}, {r.t_high:g}] N")
        self.gains = params_text(results)
        self.size = float(np.max(np.ptp(self.geo.A[:, :2], axis=0)))

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def cable_rgba(self, c: str, tension: np.ndarray) -> np.ndarray:
        """(n, 4): the controller's colour, darker with tension, faint where slack."""
        base = self.rgba[c][:3]
        frac = np.clip(tension / max(self.t_high, 1e-9), 0.0, 1.0)[:, None]
        rgb = base * (1.0 - 0.6 * frac)
        alpha = np.where(tension < SLACK_TENSION, 0.25, 1.0)[:, None]
        return np.hstack([rgb, alpha])

    def render(self, j: int, out: np.ndarray | None = None) -> np.ndarray:
        mj, m = self._mj, self.model
        scn = self.renderer.scene
        first = True
        for c, tr, q in zip(self.controllers, self.runs, self.qpos):
            d = self.datas[c]
            d.qpos[:] = q[j]
            mj.mj_fwdPosition(m, d)  # bodies, cameras, lights and tendons at this pose
            m.tendon_rgba[:] = self.cable_rgba(c, tr.tension_dense[j] if tr.tension_dense is not None else
                                               np.full(self.geo.n, self.t_high / 2))
            m.geom_rgba[m.geom("platform").id] = self.rgba[c]
            if first:
                self.renderer.update_scene(d, camera=self.camera, scene_option=self.opt)
                first = False
            else:
                mj.mjv_addGeoms(m, d, self.opt, self.pert, mj.mjtCatBit.mjCAT_DYNAMIC, scn)
        drawer = SceneDrawer(scn)
        drawer.polyline(self.path, 2, REFERENCE_RGBA)
        frame = self.renderer.render()
        if out is not None:
            out[...] = frame
            frame = out
        t = self.runs[0].t_dense[j]
        y = 6
        self.text.draw(frame, 8, y, f"t = {t:6.2f} s", (20, 20, 20))
        for c, ise in zip(self.controllers, self.ise):
            y += self.text.height + 2
            rgb = tuple(int(255 * v) for v in self.rgba[c][:3])
            self.text.draw(frame, 8, y, f"{label(c)}  ISE {float(ise[j].sum()):.3g}", rgb)
        self.small.draw(frame, 8, self.height - 2 * (self.small.height + 2), self.caption, (40, 40, 40))
        self.small.draw(frame, 8, self.height - (self.small.height + 2), self.gains, (40, 40, 40))
        return frame
