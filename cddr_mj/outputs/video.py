"""Videos of the physics runs of any robot: every controller's platform in one scene, each
in its colour with its own cables and trail, a translucent ghost at the kinematic-ideal
run's pose at the same instant, the reference path, the magnifier of the errors (and of
the orientation errors of rigid platforms), n tension bars with the band, and a caption
with time and running ISE. The scene is drawn by RobotView (outputs/painter.py), with or
without GL. Frames are rendered once each and streamed to ffmpeg, so memory stays flat."""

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
from cddr_mj.outputs.raster import fill, line, polyline, ring, opencv
from cddr_mj.core.registry import controllers as controller_registry
from cddr_mj.outputs.painter import RENDERERS, RobotView  # noqa: F401  (RENDERERS: part of this module's API)
from cddr_mj.outputs.rendering import (
    REFERENCE_RGBA,
    GLUnavailable,  # noqa: F401  (raised by RobotView; callers catch it from here)
    SceneDrawer,
    gl_in_process,
)
from cddr_mj.outputs.tables import label
from cddr_mj.core.jobs import run_jobs
from cddr_mj.core.spill import drop_pages, to_file
from cddr_mj.control.references import path_points, run_reference
from PIL import Image, ImageDraw, ImageFont


def frame_indices(t_end: float, dt: float, fps: int, speed: float) -> np.ndarray:
    """Dense-grid index shown in each frame: frame f shows simulated time f * speed / fps."""
    n_frames = int(np.floor(t_end * fps / speed + 1e-9)) + 1
    t = np.arange(n_frames) * speed / fps
    return np.minimum(np.rint(t / dt).astype(int), int(round(t_end / dt)))


def _on_file(a: np.ndarray) -> np.ndarray:
    """`a` in an unlinked file of the system's temporary folder (core.spill), so that a video
    chunk holds only the pages its frames read; where that folder cannot take it, `a` as it
    is (only this process's memory differs)."""
    try:
        return to_file([a])[0]
    except OSError:
        return a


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


class Composer(RobotView):
    """Renders frames of a set of physics runs of any robot (and their kinematic ghosts),
    with the error magnifier (and for rigid platforms the orientation error), the tension
    bars with the band, a legend and a caption drawn over the scene (RobotView's)."""

    def __init__(self, results, controllers, width: int, height: int, trail_seconds: float = 3.0,
                 renderer: str = "raster"):

        cfg = results.config
        super().__init__(cfg.robot, width, height, renderer)
        geo = self.geo
        self.controllers = list(controllers)
        phys = results.records[video_plant(results)]
        ghost = ghost_plant(results)
        kin = results.records.get(ghost, {}) if ghost else {}
        self.plant, self.ghost = video_plant(results), (f"{ghost}-ideal" if ghost else None)
        self.runs = [phys[c] for c in self.controllers]
        self.ghosts = [kin.get(c) for c in self.controllers]
        if geo.m <= 3:  # the running ISE per coordinate, else of the position and of the orientation
            self.ise_columns = [(c, [i]) for i, c in enumerate(geo.coords)]
        else:
            self.ise_columns = [("pos", list(range(geo.npos))), ("rot", list(range(geo.npos, geo.m)))]
        self.dt = cfg.robot.timestep
        self.force_limit = cfg.physics.force_limit
        self.trail = max(2, int(round(trail_seconds / self.dt)))
        self.path = self.world(path_points(run_reference(cfg), cfg.scenario.duration, cfg.timing.ts), 0.001)
        self.ref_dense = phys[self.controllers[0]].reference_dense
        self.rgba = {c: np.array(controller_registry.color(c)) for c in self.controllers}
        self.text = GlyphText(max(10, height // 36))
        self.small = GlyphText(max(9, height // 44))
        r = cfg.physics
        self.t_band = (r.pretension, r.t_high) if r.taut else None
        self.caption = (f"{geo.name} ({geo.n} cables), {cfg.scenario.name}, {self.plant}: {r.mass:g} kg, kv {r.kv:g}, "
                        f"{r.plane}, {r.winch} winch, "
                        + (f"t in [{r.pretension:g}, {r.t_high:g}] N ({r.tension_method})" if r.taut else "no pretension"))
        self.gains = params_text(results)
        # the magnifier: P - Pd of every run, scaled so that the runs' 95th percentile after the first
        # second fills 40 % of the inset's half-width
        self.inset = max(60, min(width, height) // 3)
        self.rotation = geo.rigid
        self._layout()
        k = geo.npos
        mm, rot, self.ise = [], [], []
        for tr in self.runs:  # one run at a time, the pages of records on disk it read let go after it
            late = tr.t_dense > min(1.0, 0.5 * tr.t_dense[-1])
            d = np.linalg.norm((tr.position_dense - tr.reference_dense)[:, :k], axis=1)
            mm.append(np.percentile(d[late] if late.any() else d, 95))
            if self.rotation:
                a = np.linalg.norm(tr.error_dense[:, k:], axis=1)
                rot.append(np.percentile(a[late] if late.any() else a, 95))
            self.ise.append(_on_file(running_ise(tr)))
            del d, late
            drop_pages()
        self.px_per_m = self.scale_at_home()
        want = 0.4 * (self.inset / 2) / max(max(mm), 1e-6) / self.px_per_m
        self.magnify = max(1.0, nice(want))
        self.bar_m = nice(0.25 * self.inset / (self.px_per_m * self.magnify))
        # the deviation inset: P - P_ghost (physics against its kinematic-ideal run), its 95th percentile
        # over the run at 40 % of the inset's half-width
        dev = []
        for tr, g in zip(self.runs, self.ghosts):
            if g is not None:
                dev.append(np.percentile(np.linalg.norm((tr.position_dense - g.position_dense)[:, :k], axis=1), 95))
                drop_pages()
        d95 = max(dev, default=0.0)
        self.dev_magnify = max(1.0, nice(0.4 * (self.dev_size / 2) / max(d95, 1e-6) / self.px_per_m)) if dev else 1.0
        self.dev_bar_m = nice(0.25 * self.dev_size / (self.px_per_m * self.dev_magnify))
        # the orientation bars' full width: the runs' 95th percentile at 40 % of it, a round number of mrad
        self.rot_full = nice(max(rot) / 0.4 * 1000) / 1000 if rot and max(rot) > 0 else 0.01
        self.backdrop = None  # the raster renderer's, made at the first frame (after a grid sets magnify)

    def _layout(self) -> None:
        """Where the panels go: the magnifier in the free margin right of the frame when
        there is room for one at least 60 pixels wide (else over the scene, bottom right),
        above it the orientation panel (rigid platforms), the tension bars bottom left.
        `static_clear` says whether every fixed part of the overlay lies outside the region
        the moving parts can reach (the hull of the anchors and the frame)."""
        cam = self.camera
        edges = self.frame_edges().reshape(-1, 3)
        a = cam.pixels(np.vstack([self.anchors, edges]) if len(edges) else self.anchors)
        pad = cam.radius(self.anchors[0], 1.25 * self.radius) + 3
        self.hull = (a[:, 0].min() - pad, a[:, 1].min() - pad, a[:, 0].max() + pad, a[:, 1].max() + pad)
        free = self.width - 6 - int(np.ceil(self.hull[2]))
        if 60 <= free < self.inset:
            self.inset = free
        s, h = self.inset, self.small.height
        self.inset_xy = (self.width - s - 6, self.height - s - 8 - 2 * h)  # above the two caption lines
        n = self.geo.n
        self.bar_step = 6 if n <= 4 else max(2, 24 // n)  # n bars of a run in 24 px, 30 px per run
        bars_w = 6 + len(self.runs) * 30 + 4
        self.bars_box = (2, self.inset_xy[1] - 2, bars_w, self.inset_xy[1] + s + 2)
        self.rot_box = None
        if self.rotation:
            oh = h + 7 * len(self.runs) + 4
            self.rot_box = (self.inset_xy[0], self.inset_xy[1] - oh - 3, self.inset_xy[0] + s, self.inset_xy[1] - 3)
        # the deviation inset, under the legend at the right: as large as the magnifier where there is room
        top = 4 + 3 * h + 4
        bottom = (self.rot_box[1] if self.rot_box else self.inset_xy[1]) - 4
        self.dev_size = int(min(s, bottom - top))
        self.dev_xy = (self.width - self.dev_size - 6, top) if (self.dev_size >= 40 and
                                                                 any(g is not None for g in self.ghosts)) else None
        ghost_is = "rings" if self.shape == "sphere" else "faint boxes"
        self.legend = ("purple: reference path, dot: Pd(t)", f"{ghost_is}: kinematic-ideal ghost",
                       "dark cable: high tension")
        self.legend_x = max(0, self.width - 4 - max(self.small.width(t) for t in self.legend))  # right-aligned, whole
        lines = 1 + len(self.runs)
        cols = self._ise_cols()
        boxes = [
            (self.inset_xy[0], self.inset_xy[1], self.inset_xy[0] + s, self.inset_xy[1] + s), self.bars_box,
            (0, 0, cols[-1] + self.text.width("0.000e+00"), 4 + lines * self.text.height),
            (self.legend_x, 0, self.width, 4 + 3 * h), (0, self.height - 2 * h - 2, self.width, self.height),
        ] + ([self.rot_box] if self.rot_box else []) + (
            [(*self.dev_xy, self.dev_xy[0] + self.dev_size, self.dev_xy[1] + self.dev_size)] if self.dev_xy else [])
        hx0, hy0, hx1, hy1 = self.hull
        self.static_clear = all(x1 <= hx0 or x0 >= hx1 or y1 <= hy0 or y0 >= hy1 for x0, y0, x1, y1 in boxes)

    def _ise_cols(self) -> list[int]:
        """Columns of the running-ISE numbers of a caption line, one per ise column."""
        w = self.text.width
        x = [8 + 6 * self.text.height + w(f"ISE {self.ise_columns[0][0]} ")]
        for name, _ in self.ise_columns[1:]:
            x.append(x[-1] + w("0.000e+00   ") + w(f"{name} "))
        return x

    def _backdrop(self) -> np.ndarray:
        """The static scene with the reference path, and the fixed part of the overlay on
        it when nothing that moves can pass under it."""
        img = self.backdrop_image(self.path)
        if self.static_clear:
            self._static_overlay(img)
        return img

    def _backdrop_2d(self) -> np.ndarray:
        return self.backdrop_2d(self.path)

    def _trail(self, tr, j: int) -> np.ndarray:
        """World points of the last trail_seconds of a run, about 20 of them, ending at j."""
        lo = max(0, j - self.trail)
        step = max(1, (j - lo) // 20)
        return np.vstack([tr.position_dense[lo : j + 1 : step], tr.position_dense[j]])

    def _t_high(self, tr) -> float:
        return max(tr.t_max, 1e-9) if tr.t_max > 0 else self.force_limit

    @staticmethod
    def _shape(tr, j: int):
        """A run with cables of mass: their shape kept nearest the dense sample j (None: straight)."""
        shape = getattr(tr, "cable_shape", None)  # (a stand-in record may carry none)
        if shape is None or not len(shape):
            return None
        k = int(np.argmin(np.abs(np.asarray(tr.t_shape) - tr.t_dense[j])))
        return shape[k]

    def _cable_style(self, tr, t: float) -> tuple[float, np.ndarray, float]:
        """Width (pixels), rgb (0-1) and opacity of a run's cable at tension t."""
        return self.cable_style(t, self.rgba[tr.controller][:3], self._t_high(tr))

    def _raster(self, j: int, out: np.ndarray | None = None) -> np.ndarray:
        """The backdrop with the moving parts drawn on it, in the order MuJoCo's depth
        test gives them: ghosts (below), trails, cables, the reference point, platforms."""
        if out is None:
            frame = self.backdrop.copy()
        else:
            frame = out
            np.copyto(frame, self.backdrop)
        cam, floor = self.camera, self.floor
        for tr, ghost in zip(self.runs, self.ghosts):
            if ghost is not None:
                self.draw_ghost(frame, ghost.position_dense[j], self.rgba[tr.controller][:3] * 255)
        for tr in self.runs:
            rgb = self.rgba[tr.controller][:3] * 255
            polyline(frame, cam.pixels(self.world(self._trail(tr, j), 0.0005)), 0.8 * rgb + 0.2 * floor, 2.0)
        for tr in self.runs:
            self.draw_cables(frame, tr.position_dense[j], tr.tension_dense[j], self.rgba[tr.controller][:3],
                             self._t_high(tr), self._shape(tr, j))
        self.draw_point(frame, self.ref_dense[j])
        for tr in self.runs:
            self.draw_platform(frame, tr.position_dense[j], self.rgba[tr.controller][:3] * 255)
        return frame

    def _mujoco(self, j: int) -> np.ndarray:
        self.renderer.update_scene(self.data, camera=self.camera_name, scene_option=self.opt)
        self._draw(j)
        return self.renderer.render()

    def _draw(self, j: int) -> None:
        draw = SceneDrawer(self.renderer.scene)
        if len(self.path) > 1:
            draw.polyline(self.path, 2.0, np.array(REFERENCE_RGBA))
        draw.sphere(self.world(self.ref_dense[j], 0.001), 0.006, np.array(REFERENCE_RGBA))  # where the reference is now
        for tr, ghost in zip(self.runs, self.ghosts):
            if ghost is not None:
                self.add_ghost(draw, ghost.position_dense[j], self.rgba[tr.controller])
        for tr in self.runs:
            rgba = self.rgba[tr.controller]
            trail = self.world(self._trail(tr, j), 0.0005)
            if len(trail) > 1:
                draw.polyline(trail, 2.0, np.r_[rgba[:3], 0.8])
            self.add_cables(draw, tr.position_dense[j], tr.tension_dense[j], rgba, self._t_high(tr), self._shape(tr, j))
            self.add_platform(draw, tr.position_dense[j], rgba)

    def _static_overlay(self, frame: np.ndarray) -> None:
        """What does not change from frame to frame: texts, the panels' backgrounds, the
        magnifier's frame, cross and scale bar, the legend and the caption."""
        dark = (30, 30, 30)
        x0, y0, lh = 8, 4, self.text.height
        t_w = self.text.width("t = ")
        self.text.draw(frame, x0, y0, "t = ", (20, 20, 20))
        self.text.draw(frame, x0 + t_w + self.text.width("000.00"),
                       y0, f" s   {self.plant} runs, ghosts: {self.ghost or 'none'}", (20, 20, 20))
        cols = self._ise_cols()
        for i, tr in enumerate(self.runs):
            col = tuple(int(255 * c) for c in self.rgba[tr.controller][:3])
            y = y0 + lh * (i + 1)
            self.text.draw(frame, x0, y, label(tr.controller), col)
            self.text.draw(frame, x0 + 6 * lh, y, f"ISE {self.ise_columns[0][0]}", col)
            for (name, _), x in zip(self.ise_columns[1:], cols[1:]):
                self.text.draw(frame, x - self.text.width(f"{name} "), y, name, col)
        # magnifier
        ix, iy = self.inset_xy
        s = self.inset
        fill(frame, ix, iy, ix + s, iy + s, (255, 255, 255), 0.85)
        for e in ((ix, iy, ix + s, iy + 1), (ix, iy + s - 1, ix + s, iy + s), (ix, iy, ix + 1, iy + s),
                  (ix + s - 1, iy, ix + s, iy + s)):
            fill(frame, *e, (90, 90, 90))
        c = self.inset_point((0.0, 0.0, 0.0)[: self.geo.npos])
        purple = np.array(REFERENCE_RGBA[:3]) * 255
        line(frame, (c[0] - 6, c[1]), (c[0] + 6, c[1]), purple, 1)
        line(frame, (c[0], c[1] - 6), (c[0], c[1] + 6), purple, 1)
        bar = self.bar_m * self.px_per_m * self.magnify
        line(frame, (ix + 6, iy + s - 8), (ix + 6 + bar, iy + s - 8), dark, 2)
        self.small.draw(frame, ix + 4, iy + 2, f"error x{self.magnify:g}", dark)
        self.small.draw(frame, ix + 8 + int(bar), iy + s - 8 - self.small.height // 2, f"{self.bar_m * 1000:g} mm", dark)
        if self.dev_xy:  # the deviation inset: its frame, cross, scale bar and title
            dx, dy, ds = *self.dev_xy, self.dev_size
            fill(frame, dx, dy, dx + ds, dy + ds, (255, 255, 255), 0.85)
            for e in ((dx, dy, dx + ds, dy + 1), (dx, dy + ds - 1, dx + ds, dy + ds), (dx, dy, dx + 1, dy + ds),
                      (dx + ds - 1, dy, dx + ds, dy + ds)):
                fill(frame, *e, (90, 90, 90))
            c = self.dev_point(np.zeros(self.geo.npos))
            line(frame, (c[0] - 6, c[1]), (c[0] + 6, c[1]), (40, 40, 40), 1)
            line(frame, (c[0], c[1] - 6), (c[0], c[1] + 6), (40, 40, 40), 1)
            bar = self.dev_bar_m * self.px_per_m * self.dev_magnify
            line(frame, (dx + 6, dy + ds - 8), (dx + 6 + bar, dy + ds - 8), dark, 2)
            self.small.draw(frame, dx + 4, dy + 2, f"physics - ideal x{self.dev_magnify:g}", dark)
            self.small.draw(frame, dx + 8 + int(bar), dy + ds - 8 - self.small.height // 2,
                            f"{self.dev_bar_m * 1000:g} mm", dark)
        if self.rot_box:  # the orientation error: one bar per run, the panel's width = rot_full
            rx0, ry0, rx1, ry1 = self.rot_box
            fill(frame, rx0, ry0, rx1, ry1, (255, 255, 255), 0.85)
            fill(frame, rx0, ry0, rx1, ry0 + 1, (90, 90, 90))
            fill(frame, rx0, ry1 - 1, rx1, ry1, (90, 90, 90))
            self.small.draw(frame, rx0 + 4, ry0 + 1, f"rotation 0-{self.rot_full * 1000:g} mrad", dark)
        # tension panel
        fill(frame, *self.bars_box, (255, 255, 255), 0.7)
        self.small.draw(frame, 4, iy + s - self.small.height + 1, f"tension 0-{self.force_limit:g} N", dark)
        # legend, caption
        purple_t = tuple(int(255 * c) for c in REFERENCE_RGBA[:3])
        for i, (words, rgb) in enumerate(zip(self.legend, (purple_t, (40, 40, 40), (40, 40, 40)))):
            self.small.draw(frame, self.legend_x, 4 + i * self.small.height, words, rgb)
        y = self.height - self.small.height - 2
        self.small.draw(frame, 4, y - self.small.height, self.caption, dark)
        self.small.draw(frame, 4, y, self.gains[: 2 * self.width // max(1, self.small.height // 2)], dark)

    def _rot_x(self, angle: float) -> float:
        """The orientation panel's column of an error angle (rad), clipped to the panel."""
        rx0, _, rx1, _ = self.rot_box
        return rx0 + 4 + (rx1 - rx0 - 8) * min(1.0, max(0.0, float(angle) / self.rot_full))

    def _dynamic_overlay(self, frame: np.ndarray, j: int) -> None:
        """What changes: the time, each controller's running ISE, the error vectors, the
        orientation errors, the tension bars."""
        x0, y0, lh = 8, 4, self.text.height
        t = f"{j * self.dt:.2f}"  # right-aligned in its field
        self.text.draw(frame, x0 + self.text.width("t = 000.00") - self.text.width(t), y0, t, (20, 20, 20))
        cols = self._ise_cols()
        for i, (tr, ise) in enumerate(zip(self.runs, self.ise)):
            col = tuple(int(255 * c) for c in self.rgba[tr.controller][:3])
            y = y0 + lh * (i + 1)
            for (_, idx), x in zip(self.ise_columns, cols):
                self.text.draw(frame, x, y, f"{ise[j, idx].sum():.3e}", col)
        k = self.geo.npos
        c = self.inset_point(np.zeros(k))
        box = (self.inset_xy[0] + 1, self.inset_xy[1] + 1, self.inset_xy[0] + self.inset - 2,
               self.inset_xy[1] + self.inset - 2)
        for tr, ghost in zip(self.runs, self.ghosts):
            col = self.rgba[tr.controller][:3] * 255
            if ghost is not None:
                g = self.inset_point(ghost.position_dense[j][:k] - ghost.reference_dense[j][:k])
                if clip_segment(c, g, box) == g:  # a ghost beyond the inset is not drawn
                    ring(frame, g, 4, col, 1)
            q = self.inset_point(tr.position_dense[j][:k] - tr.reference_dense[j][:k])
            end = clip_segment(c, q, box)  # an error larger than the inset ends at its edge, unmarked
            line(frame, c, end, col, 2)
            if end == q:
                fill(frame, int(q[0]) - 2, int(q[1]) - 2, int(q[0]) + 3, int(q[1]) + 3, col)
        if self.dev_xy:
            c = self.dev_point(np.zeros(k))
            dx, dy, ds = *self.dev_xy, self.dev_size
            box = (dx + 1, dy + 1, dx + ds - 2, dy + ds - 2)
            for tr, ghost in zip(self.runs, self.ghosts):
                if ghost is None:
                    continue
                col = self.rgba[tr.controller][:3] * 255
                q = self.dev_point(tr.position_dense[j][:k] - ghost.position_dense[j][:k])
                end = clip_segment(c, q, box)
                line(frame, c, end, col, 2)
                if end == q:
                    fill(frame, int(q[0]) - 2, int(q[1]) - 2, int(q[0]) + 3, int(q[1]) + 3, col)
        if self.rot_box:
            rx0, ry0 = self.rot_box[0], self.rot_box[1] + self.small.height + 2
            for i, (tr, ghost) in enumerate(zip(self.runs, self.ghosts)):
                col = self.rgba[tr.controller][:3] * 255
                y = ry0 + 7 * i
                fill(frame, rx0 + 4, y, int(round(self._rot_x(np.linalg.norm(tr.error_dense[j][k:])))), y + 5, col)
                if ghost is not None:  # the ghost's: a tick
                    gx = int(round(self._rot_x(np.linalg.norm(ghost.error_dense[j][k:]))))
                    fill(frame, gx, y - 1, gx + 2, y + 6, 0.5 * col)
        top = self.inset_xy[1]
        hb = self.inset - self.small.height
        fmax = self.force_limit
        y_of = lambda t: top + hb - int(round(hb * min(1.0, max(0.0, t / fmax))))  # noqa: E731
        x, step = 6, self.bar_step
        for tr in self.runs:
            col = self.rgba[tr.controller][:3] * 255
            for i, t in enumerate(tr.tension_dense[j]):
                fill(frame, x + step * i, y_of(float(t)), x + step * i + step - 1, top + hb, col)
            if self.t_band:
                for t in self.t_band:
                    line(frame, (x - 1, y_of(t)), (x + 24, y_of(t)), (40, 140, 40), 1)
            x += 30

    def inset_origin(self) -> tuple[int, int]:
        """Top-left pixel of the magnifier inset (bottom right: in the margin right of the
        frame when it is wide enough)."""
        return self.inset_xy

    def inset_point(self, d) -> tuple[float, float]:
        """Pixel in the inset of an offset d = P - Pd (m, the position coordinates), as the
        camera sees it: along the image's right and up."""
        x0, y0 = self.inset_origin()
        c = (x0 + self.inset / 2, y0 + self.inset / 2)
        k = self.px_per_m * self.magnify
        u, v = self.screen(d)
        return (c[0] + k * float(u), c[1] - k * float(v))

    def dev_point(self, d) -> tuple[float, float]:
        """Pixel in the deviation inset of an offset d = P - P_ghost (m, the position
        coordinates), along the image's right and up."""
        x0, y0 = self.dev_xy
        c = (x0 + self.dev_size / 2, y0 + self.dev_size / 2)
        k = self.px_per_m * self.dev_magnify
        u, v = self.screen(d)
        return (c[0] + k * float(u), c[1] - k * float(v))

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
        dev = min(p.dev_magnify for p in self.panels)
        for p in self.panels:
            p.magnify, p.dev_magnify = mag, dev
            p.bar_m = nice(0.25 * p.inset / (p.px_per_m * mag))
            p.dev_bar_m = nice(0.25 * p.dev_size / (p.px_per_m * dev))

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
        kind = GridComposer if (vc.layout == "grid" and len(controllers) > 1) else Composer
        comp = _COMPOSERS[key] = kind(results, list(controllers), vc.width, vc.height, vc.trail_seconds, vc.renderer)
        drop_pages()  # the whole runs it read to scale its insets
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
            encode(part, _frames(comp, idx, buf), (comp.height, comp.width), vc.fps, vc.crf, vc.preset,
                   threads=threads)
        return run

    return [job(c, p) for c, p in zip(plan.chunks, plan.parts)]


DROP_EVERY = 64  # frames: a chunk lets go of the record pages it read every so many (core.spill.drop_pages)


def _frames(comp, idx, buf):
    """The chunk's frames, rendered into `buf` one after another; every DROP_EVERY frames the
    pages of records on disk read so far are let go, so that a chunk's memory does not grow
    with the run's length."""
    for n, j in enumerate(idx, 1):
        yield comp.render(int(j), buf)
        if n % DROP_EVERY == 0:
            drop_pages()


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
