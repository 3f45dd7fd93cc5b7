"""The moving parts of a video frame drawn in 2D over a backdrop that MuJoCo renders once.

The camera looks straight down on the plane of the robot, so everything that moves (the
effectors, their cables, trails, ghosts and the reference point) lies in planes parallel
to the image: projecting it is a scale and a shift, and a sphere's image is a disc. MuJoCo
renders the static scene (floor, frame, anchors, the reference path) once; each frame is
that backdrop with the moving parts drawn on it, anti-aliased, with OpenCV. On a CPU
renderer this costs a fraction of a full render per frame (`python -m cddr_mj.bench video`).
`renderer="mujoco"` renders every frame with MuJoCo instead (the two agree to a pixel,
tests/test_video.py)."""

from __future__ import annotations

import numpy as np

SHIFT = 4  # OpenCV fixed-point bits: positions to 1/16 pixel
_ONE = 1 << SHIFT


class Camera:
    """Pixel coordinates (column, row; pixel centres at integers) of world points seen by a
    model's fixed camera."""

    def __init__(self, model, data, camera: str, width: int, height: int):
        cid = model.camera(camera).id
        self.pos = np.array(data.cam_xpos[cid], dtype=float)
        self.rot = np.array(data.cam_xmat[cid], dtype=float).reshape(3, 3)  # columns: camera x, y, z
        self.f = 0.5 * height / np.tan(np.deg2rad(model.cam_fovy[cid]) / 2)
        self.width, self.height = width, height

    def pixels(self, points) -> np.ndarray:
        """(..., 3) world points -> (..., 2) pixel coordinates."""
        v = (np.asarray(points, dtype=float) - self.pos) @ self.rot
        depth = -v[..., 2]
        u = self.width / 2 + self.f * v[..., 0] / depth - 0.5
        w = self.height / 2 - self.f * v[..., 1] / depth - 0.5
        return np.stack([u, w], axis=-1)

    def radius(self, point, r: float) -> float:
        """Pixel radius of a sphere of radius r (m) at a world point."""
        v = (np.asarray(point, dtype=float) - self.pos) @ self.rot
        return float(self.f * r / -v[2])


def _fixed(p) -> tuple[int, int]:
    return int(round(float(p[0]) * _ONE)), int(round(float(p[1]) * _ONE))


def _bgr(rgb) -> tuple[float, float, float]:
    # frames are RGB arrays; OpenCV takes the colour as given, channel by channel
    return tuple(float(c) for c in rgb)


def opencv():
    """OpenCV, single-threaded: its primitives here are far too small for threads to pay
    (and the video's segments already run in parallel processes)."""
    import cv2

    if cv2.getNumThreads() != 0:
        cv2.setNumThreads(0)
    return cv2


def thickness(width: float) -> int:
    """OpenCV's thickness for an anti-aliased line about `width` pixels wide. Its AA line of
    thickness 1 covers about 1.35 px, and of thickness t >= 2 about 2·⌈t/2⌉ + 1.5 px (3.5 px
    for 2, 5.6 for 3 and 4, 7.9 for 6: measured on uint8 frames), so the nearest is chosen."""
    return max(1, 2 * int(round((float(width) - 1.4) / 2)))


def line(frame: np.ndarray, a, b, rgb, width: float = 1.0) -> None:
    """An anti-aliased segment from pixel a to pixel b, about `width` pixels thick."""
    cv2 = opencv()
    cv2.line(frame, _fixed(a), _fixed(b), _bgr(rgb), thickness(width), cv2.LINE_AA, SHIFT)


def polyline(frame: np.ndarray, pts: np.ndarray, rgb, width: float = 1.0) -> None:
    """An open anti-aliased polyline through the pixels pts, about `width` pixels thick."""
    cv2 = opencv()
    if len(pts) < 2:
        return
    p = np.rint(np.asarray(pts, dtype=float) * _ONE).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(frame, [p], False, _bgr(rgb), thickness(width), cv2.LINE_AA, SHIFT)


def disc(frame: np.ndarray, c, radius: float, rgb, alpha: float = 1.0, outline=None) -> None:
    """A filled anti-aliased disc; with alpha < 1 blended into what is under it."""
    cv2 = opencv()
    if alpha >= 1.0:
        cv2.circle(frame, _fixed(c), int(round(radius * _ONE)), _bgr(rgb), -1, cv2.LINE_AA, SHIFT)
    else:
        h, w = frame.shape[:2]
        x0, y0 = max(0, int(c[0] - radius) - 2), max(0, int(c[1] - radius) - 2)
        x1, y1 = min(w, int(c[0] + radius) + 3), min(h, int(c[1] + radius) + 3)
        if x1 <= x0 or y1 <= y0:
            return
        roi = frame[y0:y1, x0:x1]
        top = roi.copy()
        cv2.circle(top, _fixed((c[0] - x0, c[1] - y0)), int(round(radius * _ONE)), _bgr(rgb), -1, cv2.LINE_AA, SHIFT)
        cv2.addWeighted(top, alpha, roi, 1.0 - alpha, 0.0, dst=roi)
    if outline is not None:
        cv2.circle(frame, _fixed(c), int(round(radius * _ONE)), _bgr(outline), 1, cv2.LINE_AA, SHIFT)


def ring(frame: np.ndarray, c, radius: float, rgb, width: int = 1) -> None:
    cv2 = opencv()
    cv2.circle(frame, _fixed(c), int(round(radius * _ONE)), _bgr(rgb), max(1, int(width)), cv2.LINE_AA, SHIFT)


def fill(frame: np.ndarray, x0: int, y0: int, x1: int, y1: int, rgb, alpha: float = 1.0) -> None:
    """Blend a rectangle [x0, x1) x [y0, y1) of colour rgb (0-255) into the frame."""
    h, w = frame.shape[:2]
    x0, x1, y0, y1 = max(0, int(x0)), min(w, int(x1)), max(0, int(y0)), min(h, int(y1))
    if x1 <= x0 or y1 <= y0:
        return
    region = frame[y0:y1, x0:x1]
    if alpha >= 1.0:
        region[:] = np.asarray(rgb, dtype=np.float64).round().astype(frame.dtype)
        return
    cv2 = opencv()
    solid = np.empty_like(region)
    solid[:] = np.asarray(rgb, dtype=np.float64).round().astype(frame.dtype)
    cv2.addWeighted(solid, alpha, region, 1.0 - alpha, 0.0, dst=region)


def polygon(frame: np.ndarray, pts, rgb, alpha: float = 1.0, outline=None, width: float = 1.0) -> None:
    """The convex hull of the pixels pts, filled and anti-aliased; with alpha < 1 blended
    into what is under it; `outline`: its edges in that colour, about `width` px."""
    cv2 = opencv()
    p = np.rint(np.asarray(pts, dtype=float) * _ONE).astype(np.int32).reshape(-1, 1, 2)
    hull = cv2.convexHull(p)
    if alpha >= 1.0:
        cv2.fillConvexPoly(frame, hull, _bgr(rgb), cv2.LINE_AA, SHIFT)
    else:
        h, w = frame.shape[:2]
        q = np.asarray(pts, dtype=float).reshape(-1, 2)
        x0, y0 = max(0, int(q[:, 0].min()) - 2), max(0, int(q[:, 1].min()) - 2)
        x1, y1 = min(w, int(q[:, 0].max()) + 3), min(h, int(q[:, 1].max()) + 3)
        if x1 > x0 and y1 > y0:
            roi = frame[y0:y1, x0:x1]
            top = roi.copy()
            cv2.fillConvexPoly(top, hull - np.array([x0 * _ONE, y0 * _ONE], dtype=np.int32), _bgr(rgb), cv2.LINE_AA,
                               SHIFT)
            cv2.addWeighted(top, alpha, roi, 1.0 - alpha, 0.0, dst=roi)
    if outline is not None:
        cv2.polylines(frame, [hull], True, _bgr(outline), thickness(width), cv2.LINE_AA, SHIFT)
