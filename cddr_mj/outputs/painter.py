"""One robot's scene as its model's camera sees it, for any robot file: planar robots from
above ("top"), spatial robots through the "view" camera's perspective. It draws the static
scene once (the backdrop: MuJoCo's render of the floor, frame and anchors, or without GL
the same drawn in 2-D) and the moving parts of each frame over it: platforms (a disc for a
point mass, the box's projected outline with its x axis for a rigid body), their ghosts,
cables shaded by tension, trails and the reference. `renderer="mujoco"` draws the same
parts as geoms in MuJoCo's scene instead. The video's composer and the Gymnasium env's
frames both draw through it."""

from __future__ import annotations

import numpy as np

from cddr_mj.analysis.metrics import SLACK_TENSION
from cddr_mj.core.lazy import mujoco
from cddr_mj.model.mjcf import build_model
from cddr_mj.outputs.raster import Camera, disc, line, polygon, polyline
from cddr_mj.outputs.rendering import (
    GHOST_ALPHA,
    REFERENCE_RGBA,
    GLUnavailable,
    SceneDrawer,
    mark_gl_used,
    no_gl,
    scene_option,
)

RENDERERS = ("raster", "mujoco")
_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)


class RobotView:
    """The model, camera and drawing rules of one robot's frames (width × height)."""

    BACKDROP_2D = {"floor": (240, 240, 235), "frame": (115, 115, 128), "anchor": (191, 38, 38)}

    def __init__(self, robot, width: int, height: int, renderer: str = "raster"):

        if renderer not in RENDERERS:
            raise ValueError(f"renderer must be one of {', '.join(RENDERERS)}, got {renderer!r}")
        self.renderer_kind = renderer
        self.geo = robot.plant_geometry
        self.model = build_model(robot, offscreen=(width, height))
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        self.camera_name = "top" if self.geo.planar else "view"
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
        self.camera = Camera(self.model, self.data, self.camera_name, width, height)
        m = self.model
        self.anchors = np.array(self.geo.A, dtype=float)
        self.radius = 1.25 * float(m.site_size[m.site("anchor_1").id][0])  # the point platform's sphere
        gid = m.geom("platform").id
        self.shape = "box" if m.geom_type[gid] == mujoco.mjtGeom.mjGEOM_BOX else "sphere"
        self.half = np.array(m.geom_size[gid], dtype=float)
        if self.shape == "sphere":
            self.radius = float(self.half[0])
        self.backdrop = None
        self._px_cache = None

    # --- coordinates ----------------------------------------------------------------------
    def world(self, p, dz: float = 0.0) -> np.ndarray:
        """(..., 3) world points of the position part of poses (or positions) p; planar
        robots' drawn `dz` above their plane (what lies on top of what, seen from above)."""
        p = np.asarray(p, dtype=float)
        k = self.geo.npos
        out = np.zeros(p.shape[:-1] + (3,))
        out[..., :k] = p[..., :k]
        if self.geo.planar:
            out[..., 2] += dz
        return out

    def attachments(self, pose) -> np.ndarray:
        """(n, 3) the cables' platform ends at a pose."""
        return self.geo.attachment_points(np.asarray(pose, dtype=float))

    def corners(self, pose) -> np.ndarray:
        """(8, 3) the platform box's corners at a pose."""
        pose = np.asarray(pose, dtype=float)
        return self.world(pose) + (_CORNERS * self.half) @ self.geo.rotation(pose).T

    def screen(self, d) -> np.ndarray:
        """A world offset d (position coordinates) along the image's right and up: the
        camera's x and y axes (for a top view, world x and y)."""
        d3 = self.world(d)
        return np.array([d3 @ self.camera.rot[:, 0], d3 @ self.camera.rot[:, 1]])

    @property
    def _px(self) -> dict:
        """Pixel sizes and positions that do not change: anchors, radii."""
        if self._px_cache is None:
            cam = self.camera
            o = self.world(np.asarray(self.geo.home, dtype=float))
            self._px_cache = {
                "anchors": cam.pixels(self.anchors),
                "ghost": cam.radius(o + (0.0, 0.0, -0.4 * self.radius if self.geo.planar else 0.0), 1.25 * self.radius),
                "ghost_alpha": 1 - (1 - GHOST_ALPHA) ** 2,  # as MuJoCo shows it: a sphere's two faces blend
                "ref": cam.radius(o + (0.0, 0.0, 0.001 if self.geo.planar else 0.0), 0.006),
                "effector": cam.radius(o, self.radius),
            }
        return self._px_cache

    def scale_at_home(self) -> float:
        """Pixels per metre across the image at the robot's home."""
        o = self.world(np.asarray(self.geo.home, dtype=float))
        cam = self.camera
        a, b = cam.pixels(o), cam.pixels(o + 0.1 * cam.rot[:, 0])
        return float(np.hypot(b[0] - a[0], b[1] - a[1]) / 0.1)

    def frame_edges(self) -> np.ndarray:
        """(k, 2, 3) the ends of the model's frame edges (its capsules frame_*)."""
        m, d = self.model, self.data
        ends = []
        for g in range(m.ngeom):
            name = m.geom(g).name
            if name.startswith("frame_"):
                axis = d.geom_xmat[g].reshape(3, 3)[:, 2] * m.geom_size[g][1]
                ends.append((d.geom_xpos[g] - axis, d.geom_xpos[g] + axis))
        return np.array(ends, dtype=float).reshape(-1, 2, 3)

    # --- the static scene -------------------------------------------------------------
    def backdrop_image(self, path=()) -> np.ndarray:
        """The static scene (floor, frame, anchors, the reference path `path`, world
        points): MuJoCo's render with the platform and cables hidden, or the 2-D path's."""
        path = np.asarray(path, dtype=float).reshape(-1, 3)
        if self.renderer is None:
            img = self.backdrop_2d(path)
        else:
            self.renderer.update_scene(self.data, camera=self.camera_name, scene_option=self.opt)
            if len(path) > 1:
                SceneDrawer(self.renderer.scene).polyline(path, 2.0, np.array(REFERENCE_RGBA))
            img = self.renderer.render()
        self.floor = np.median(np.concatenate([img[:4, :4], img[-4:, -4:]]).reshape(-1, 3), axis=0)
        return img

    def backdrop_2d(self, path=()) -> np.ndarray:
        """The static scene without GL: the floor's colour, the frame's edges, the anchors
        and the reference path, through the camera's projection (the model's sizes)."""
        cam, c, m = self.camera, self.BACKDROP_2D, self.model
        img = np.empty((self.height, self.width, 3), dtype=np.uint8)
        img[:] = c["floor"]
        r_edge = float(m.geom_size[m.geom("frame_1").id][0]) if self.frame_edges().size else 0.004
        for a, b in self.frame_edges():
            polyline(img, cam.pixels(np.array([a, b])), c["frame"], max(1.0, 2 * cam.radius((a + b) / 2, r_edge)))
        r_anchor = float(m.site_size[m.site("anchor_1").id][0])
        for a, p in zip(self.anchors, cam.pixels(self.anchors)):
            disc(img, p, cam.radius(a, r_anchor), c["anchor"])
        path = np.asarray(path, dtype=float).reshape(-1, 3)
        if len(path) > 1:
            polyline(img, cam.pixels(path), np.array(REFERENCE_RGBA[:3]) * 255, 2.0)
        return img

    # --- the moving parts, drawn in 2-D -------------------------------------------------
    def cable_style(self, t: float, rgb, t_high: float) -> tuple[float, np.ndarray, float]:
        """Width (pixels), rgb (0-1) and opacity of a cable at tension t: slack cables thin
        and faint, taut ones darker and wider the more they pull (t_high: darkest)."""
        if t < SLACK_TENSION:
            return 1.0, rgb, 0.45
        k = min(1.0, float(t) / max(t_high, 1e-9))
        return 1.5 + 2.0 * k, rgb * (1.0 - 0.6 * k), 1.0

    def draw_ghost(self, frame, pose, rgb) -> None:
        """A translucent platform at a pose (a point mass: a larger disc below it)."""
        if self.shape == "sphere":
            g = self.camera.pixels(self.world(pose, -0.4 * self.radius))
            disc(frame, g, self._px["ghost"], rgb, self._px["ghost_alpha"])
        else:
            polygon(frame, self.camera.pixels(self.corners(pose)), rgb, self._px["ghost_alpha"])

    def cable_points(self, pose, shape=None) -> list:
        """Each cable's points in the world, anchor to attachment: the straight chord, or a
        sagging cable's recorded shape (n, k, 3) (record.cable_shape; moved so that its first
        point is the drawn anchor)."""
        if shape is None:  # the robot's own paths (Robot.cable_paths), moved to the drawn anchors
            return [pts - A + a for pts, A, a in zip(self.geo.cable_paths(pose), self.geo.A, self.anchors)]
        shape = np.asarray(shape, dtype=float)
        return [pts - pts[0] + a for a, pts in zip(self.anchors, shape)]

    def draw_cables(self, frame, pose, tensions, rgb01, t_high: float, shape=None) -> None:
        """Each cable from its anchor to its attachment (or along its sagging shape), in its
        style (rgb01: 0-1)."""
        floor = self.floor
        for pts, t in zip(self.cable_points(pose, shape), tensions):
            width, rgb, alpha = self.cable_style(float(t), rgb01, t_high)
            px = self.camera.pixels(pts)
            # MuJoCo draws a GL line of width w about w / 2 pixels wide here
            for a, b in zip(px[:-1], px[1:]):
                line(frame, a, b, alpha * rgb * 255 + (1 - alpha) * floor, width / 2)

    def draw_platform(self, frame, pose, rgb) -> None:
        """The platform in its colour: a disc (point mass) or the box's outline, with the
        platform's x axis from its centre (its orientation)."""
        if self.shape == "sphere":
            disc(frame, self.camera.pixels(self.world(pose)), self._px["effector"], rgb, outline=0.6 * rgb)
            return
        cam = self.camera
        polygon(frame, cam.pixels(self.corners(pose)), rgb, outline=0.55 * rgb, width=1.5)
        pose = np.asarray(pose, dtype=float)
        c = self.world(pose)
        tip = c + self.geo.rotation(pose)[:, 0] * self.half[0]
        line(frame, cam.pixels(c), cam.pixels(tip), 0.35 * rgb + 0.65 * 255, 2.0)

    def draw_point(self, frame, p, rgb=None) -> None:
        """The reference's position now: a 6 mm dot."""
        rgb = np.array(REFERENCE_RGBA[:3]) * 255 if rgb is None else rgb
        disc(frame, self.camera.pixels(self.world(p, 0.001)), self._px["ref"], rgb)

    # --- the moving parts, as MuJoCo geoms ------------------------------------------------
    def add_ghost(self, draw: SceneDrawer, pose, rgba) -> None:
        if self.shape == "sphere":  # larger and lower: a ring around the effector when they coincide
            draw.sphere(self.world(pose, -0.4 * self.radius), 1.25 * self.radius, np.r_[rgba[:3], GHOST_ALPHA])
        else:
            draw.box(self.world(pose), self.half, self.geo.rotation(np.asarray(pose, dtype=float)),
                     np.r_[rgba[:3], GHOST_ALPHA])

    def add_cables(self, draw: SceneDrawer, pose, tensions, rgba, t_high: float, shape=None) -> None:
        for pts, t in zip(self.cable_points(pose, shape), tensions):
            width, rgb, alpha = self.cable_style(float(t), rgba[:3], t_high)
            draw.polyline(pts, width, np.r_[rgb, alpha], line=True)

    def add_platform(self, draw: SceneDrawer, pose, rgba) -> None:
        if self.shape == "sphere":
            draw.sphere(self.world(pose), self.radius, rgba)
        else:
            draw.box(self.world(pose), self.half, self.geo.rotation(np.asarray(pose, dtype=float)), rgba)

    # --- one state --------------------------------------------------------------------
    def snapshot(self, poses, tensions, colours, reference=None, t_high: float = 1.0, path=()) -> np.ndarray:
        """A frame of platforms at `poses` (one per colour, 0-1 rgb) with their cables at
        `tensions` and the reference's position: what the env's rgb_array shows."""
        if self.renderer_kind == "mujoco":
            self.renderer.update_scene(self.data, camera=self.camera_name, scene_option=self.opt)
            draw = SceneDrawer(self.renderer.scene)
            if reference is not None:
                draw.sphere(self.world(reference, 0.001), 0.006, np.array(REFERENCE_RGBA))
            for p, t, c in zip(poses, tensions, colours):
                rgba = np.r_[np.asarray(c, dtype=float)[:3], 1.0]
                self.add_cables(draw, p, t, rgba, t_high)
                self.add_platform(draw, p, rgba)
            return self.renderer.render()
        if self.backdrop is None:
            self.backdrop = self.backdrop_image(path)
        frame = self.backdrop.copy()
        for p, t, c in zip(poses, tensions, colours):
            self.draw_cables(frame, p, t, np.asarray(c, dtype=float)[:3], t_high)
        if reference is not None:
            self.draw_point(frame, reference)
        for p, c in zip(poses, colours):
            self.draw_platform(frame, p, np.asarray(c, dtype=float)[:3] * 255)
        return frame

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
