"""The video's frames, read back pixel by pixel on the 2-D path (no GL: the same on every
machine): each part where the camera's projection puts it (`world_to_pixel`, MuJoCo's own
camera, not the raster's), in its own colour, its size from the rule it is drawn by."""

from types import SimpleNamespace

import numpy as np
import pytest

import cddr_mj
from cddr_mj.core.registry import controllers
from cddr_mj.outputs import rendering
from cddr_mj.outputs.rendering import REFERENCE_RGBA, to3, world_to_pixel
from cddr_mj.outputs.video import SLACK_TENSION, Composer, GridComposer, clip_segment, nice
from cddr_mj.pipeline.experiment import run_all

W, H = 480, 360
J = 300  # 0.3 s into the step: the effector well away from the reference and the anchors


@pytest.fixture(scope="module")
def results():
    return run_all(cddr_mj.config("step", duration=1.0, target=(0.1, 0.05), controllers=("pi", "smc"), figures=False))


@pytest.fixture
def no_gl():
    before = rendering.no_gl()
    rendering.set_no_gl("a test of the 2-D path")
    yield
    rendering.set_no_gl(before)


def rgb(c):
    return np.array(controllers.color(c)[:3]) * 255


def px(comp, p):
    p = np.asarray(p, dtype=float)
    return np.array(world_to_pixel(comp.model, comp.data, "top", comp.width, comp.height, tuple(p if len(p) == 3 else to3(p))))


def at(frame, p):
    return frame[int(round(p[1])), int(round(p[0]))].astype(float)


def test_the_moving_parts_are_where_and_of_the_colour_they_belong(results, no_gl):
    """The effector's centre in its controller's colour, the reference dot in purple, each
    cable between its anchor and the effector of its style: the darkness summed over a 9 × 9
    window at the cable's middle ≈ its drawn width × its length in the window × (floor −
    colour), the colour darker and the line wider the higher its tension."""
    with Composer(results, ["pi"], W, H) as comp:
        frame = comp.render(J).astype(float)
        tr = comp.runs[0]
        p = px(comp, tr.position_dense[J])
        assert at(frame, p) == pytest.approx(rgb("pi"), abs=3)
        early = comp.render(50).astype(float)  # 0.05 s: halfway through the first held command
        ref = px(comp, tr.reference_dense[50])
        assert np.linalg.norm(ref - px(comp, tr.position_dense[50])) > 10
        assert at(early, ref) == pytest.approx(np.array(REFERENCE_RGBA[:3]) * 255, abs=3)
        floor = np.array(comp.floor)
        assert floor == pytest.approx(comp.BACKDROP_2D["floor"])
        for a, t in zip(comp.anchors, tr.tension_dense[J]):
            assert t > SLACK_TENSION
            k = min(1.0, t / tr.t_max)
            colour = rgb("pi") * (1 - 0.6 * k)  # taut: opaque
            assert round((1.5 + 2.0 * k) / 2) == 1  # MuJoCo's GL line of width w shows about w / 2 px wide: 1 px here,
            width = 1.3  # which OpenCV's anti-aliased line covers as about 1.3 px
            pa = px(comp, a)
            mid, d = (pa + p) / 2, p - pa
            cx, cy = (int(round(v)) for v in mid)
            win = frame[cy - 4: cy + 5, cx - 4: cx + 5].reshape(-1, 3)
            length = 9 / max(abs(d[0]), abs(d[1])) * np.linalg.norm(d)
            want = width * length * (floor - colour)
            assert (floor - win).sum(axis=0) == pytest.approx(want, rel=0.2), (t, (floor - win).sum(axis=0), want)
        # a slack cable (its tension zeroed here): 45 % of the colour over the floor, 1 px
        slack = SimpleNamespace(**{k: getattr(tr, k) for k in ("position_dense", "reference_dense", "controller",
                                                                "t_max")}, tension_dense=np.zeros_like(tr.tension_dense))
        comp.runs = [slack]
        f_slack = comp.render(J).astype(float)
        a = comp.anchors[1]
        pa = px(comp, a)
        mid, d = (pa + p) / 2, p - pa
        cx, cy = (int(round(v)) for v in mid)
        win = f_slack[cy - 4: cy + 5, cx - 4: cx + 5].reshape(-1, 3)
        want = 1.3 * 9 / max(abs(d[0]), abs(d[1])) * np.linalg.norm(d) * (floor - (0.45 * rgb("pi") + 0.55 * floor))
        assert (floor - win).sum(axis=0) == pytest.approx(want, rel=0.25)
        comp.runs = [tr]
        style = [comp._cable_style(tr, t) for t in (0.0, 10.0, 40.0, 100.0)]
        assert style[0] == (1.0, pytest.approx(comp.rgba["pi"][:3]), 0.45)  # slack: thin and faint
        assert [s[0] for s in style[1:]] == pytest.approx([1.5 + 2.0 * 0.2, 1.5 + 2.0 * 0.8, 3.5])
        assert style[2][1] == pytest.approx(comp.rgba["pi"][:3] * (1 - 0.6 * 0.8)) and style[3][2] == 1.0


def test_the_trail_and_the_ghost_follow_their_runs(results, no_gl):
    """The trail (80 % of the colour over the floor) passes through the run's position a
    tenth of a second earlier; the kinematic ghost is a disc of its colour blended over the
    floor at the ghost's own position."""
    with Composer(results, ["pi"], W, H) as comp:
        tr, ghost = comp.runs[0], comp.ghosts[0]
        j = 150
        frame = comp.render(j).astype(float)
        floor = np.array(comp.floor)
        back = px(comp, tr.position_dense[j - 100])
        assert np.linalg.norm(back - px(comp, tr.position_dense[j])) > 12
        trail = 0.8 * rgb("pi") + 0.2 * floor
        near = frame[int(round(back[1])) - 1: int(round(back[1])) + 2, int(round(back[0])) - 1: int(round(back[0])) + 2]
        assert np.linalg.norm(near.reshape(-1, 3) - trail, axis=1).min() < 25
        d = px(comp, tr.position_dense[j - 99]) - px(comp, tr.position_dense[j - 101])  # the trail's direction there
        u, v = (int(round(x)) for x in back)
        win = frame[v - 3: v + 4, u - 3: u + 4].reshape(-1, 3)
        ink = (floor - win).sum(axis=0) / (floor - trail) / (7 / max(abs(d[0]), abs(d[1])) * np.linalg.norm(d))
        assert np.all(np.abs(ink - 2.0) < 1.1), ink  # about 2 px wide
        alpha = comp._px["ghost_alpha"]
        assert alpha == pytest.approx(1 - (1 - rendering.GHOST_ALPHA) ** 2)  # a sphere's two faces, blended
        # the ghost moved 5 cm aside (its own record is what the frame reads): a disc of the blend there
        shifted = SimpleNamespace(position_dense=ghost.position_dense + (0.05, 0.0),
                                  reference_dense=ghost.reference_dense)
        comp.ghosts = [shifted]
        frame = comp.render(j).astype(float)
        g = px(comp, shifted.position_dense[j] + 0.0)
        assert at(frame, g) == pytest.approx(alpha * rgb("pi") + (1 - alpha) * floor, abs=3)
        edge = comp._px["ghost"] + 2
        assert at(frame, g + (0, edge)) == pytest.approx(floor, abs=3)  # and only within its radius


def test_the_tension_bars_the_band_and_the_magnifier_by_hand(results, no_gl):
    """Bar i of run b fills x = 6 + 30b + 6i .. +5 from the row top + hb − round(hb·t/F) down
    (hb = inset − text height, F the force limit), the band's lines at t_min and t_high; the
    magnifier's vector ends in a 5 × 5 dot at centre + px/m × magnify × (e_x, −e_y); the scale
    bar is bar_m × px/m × magnify long."""
    with Composer(results, ["pi", "smc"], W, H) as comp:
        frame = comp.render(J).astype(float)
        top, s = comp.inset_xy[1], comp.inset
        hb, fmax = s - comp.small.height, comp.force_limit
        assert fmax == 50.0 and comp.t_band == (0.5, comp.t_band[1])
        for b, c in enumerate(("pi", "smc")):
            for i, t in enumerate(comp.runs[b].tension_dense[J]):
                x = 6 + 30 * b + 6 * i + 2
                y = top + hb - int(round(hb * min(1.0, t / fmax)))
                col = frame[:, x]
                assert y + 2 < top + hb - 4  # (a bar tall enough to read, clear of the t_min line at its foot)
                assert col[y + 2] == pytest.approx(rgb(c), abs=1) and col[(y + top + hb) // 2] == pytest.approx(rgb(c), abs=1)
                assert np.linalg.norm(col[y - 2] - rgb(c)) > 60  # above the bar: the panel
            for t in comp.t_band:
                y = top + hb - int(round(hb * min(1.0, t / fmax)))
                assert frame[y, 6 + 30 * b + 22] == pytest.approx((40, 140, 40), abs=30), (c, t)
        k = comp.px_per_m * comp.magnify
        assert comp.px_per_m == pytest.approx(np.linalg.norm(px(comp, (0.1, 0.0)) - px(comp, (0.0, 0.0))) / 0.1)
        ix, iy = comp.inset_xy
        centre = np.array((ix + s / 2, iy + s / 2))
        tr = comp.runs[1]  # drawn last: on top
        e = tr.position_dense[J] - tr.reference_dense[J]
        q = centre + k * np.array([e[0], -e[1]])
        assert ix + 4 < q[0] < ix + s - 4 and iy + 4 < q[1] < iy + s - 4
        dot = frame[int(q[1]) - 2: int(q[1]) + 3, int(q[0]) - 2: int(q[0]) + 3].reshape(-1, 3)
        assert np.abs(dot - rgb("smc")).max() <= 1
        bar = comp.bar_m * k
        assert comp.bar_m == nice(0.25 * s / k) and 0.1 * s < bar < 0.6 * s
        row = frame[iy + s - 8, ix + 6: ix + s].astype(float)
        dark = np.flatnonzero(np.linalg.norm(row - 30, axis=1) < 60)
        assert dark[0] <= 1 and abs(dark[dark < bar + 3].max() - bar) <= 2  # to the pixel its end covers


def test_the_layout_and_the_overlay_by_hand(results, no_gl):
    """The inset: a third of the frame's smaller side (at least 60 px), narrowed to the free
    margin right of the anchors' hull when that is 60 px or more; it sits 6 px from the right
    edge above the two caption lines; the bars' panel spans the runs. Where no fixed panel can
    be covered by a moving part the overlay is drawn once into the backdrop, else each frame
    over the scene: both frames carry it."""
    for (w, h) in ((W, H), (320, 240)):
        with Composer(results, ["pi", "smc"], w, h) as comp:
            a = np.array([px(comp, p) for p in comp.anchors]) - 0.5  # OpenCV's pixel centres: MuJoCo's − ½
            pad = np.linalg.norm(px(comp, comp.anchors[0] + (1.25 * comp.radius, 0, 0)) - 0.5 - a[0]) + 3  # a sphere's px radius there
            hull = (a[:, 0].min() - pad, a[:, 1].min() - pad, a[:, 0].max() + pad, a[:, 1].max() + pad)
            assert comp.hull == pytest.approx(hull, abs=0.05)
            free = w - 6 - int(np.ceil(hull[2]))
            third = max(60, min(w, h) // 3)
            assert comp.inset == (free if 60 <= free < third else third)
            s = comp.inset
            assert comp.inset_xy == (w - s - 6, h - s - 8 - 2 * comp.small.height)
            assert comp.inset_origin() == comp.inset_xy
            assert comp.bars_box == (2, comp.inset_xy[1] - 2, 6 + 2 * 30 + 4, comp.inset_xy[1] + s + 2)
            frame = comp.render(J)
            again = np.zeros_like(frame)
            assert comp.render(J, out=again) is again and np.array_equal(again, frame)
            ix, iy = comp.inset_xy
            # the inset's grey frame and its white 85 % fill over the floor
            assert frame[iy, ix + s // 2] == pytest.approx((90, 90, 90), abs=1)
            assert frame[iy + s - 1, ix + 3] == pytest.approx((90, 90, 90), abs=1)
            inside = frame[iy + s // 4, ix + s - 4].astype(float)
            assert inside == pytest.approx(0.85 * 255 + 0.15 * np.array(comp.floor), abs=2)
            # the legend's first line is purple text; the caption's grey: pixels of their colours appear
            legend = frame[4: 4 + comp.small.height, max(0, w - 170): w].reshape(-1, 3).astype(float)
            assert np.linalg.norm(legend - np.array(REFERENCE_RGBA[:3]) * 255, axis=1).min() < 40
            later = comp.render(J + 400)
            clock = (slice(4, 4 + comp.text.height), slice(8, 8 + comp.text.width("t = 000.00")))
            assert not np.array_equal(later[clock], frame[clock])  # the time moves on
        expect_clear = (w, h) == (W, H)
        assert comp.static_clear == expect_clear


def test_a_grid_gives_each_controller_a_panel_with_one_magnification(results, no_gl):
    """n panels side by side, each the overlay's size shrunk to fit 1920 px, even sizes; one
    magnification (the smallest), the scale bar recomputed for it."""
    with GridComposer(results, ["pi", "smc"], 640, 480) as grid:
        assert (grid.width, grid.height) == (1280, 480) and [p.controllers for p in grid.panels] == [["pi"], ["smc"]]
        with Composer(results, ["pi"], 640, 480) as alone_pi, Composer(results, ["smc"], 640, 480) as alone_smc:
            mag = min(alone_pi.magnify, alone_smc.magnify)
        assert [p.magnify for p in grid.panels] == [mag, mag]
        for p in grid.panels:
            assert p.bar_m == nice(0.25 * p.inset / (p.px_per_m * mag))
        frame = grid.render(J)
        assert frame.shape == (480, 1280, 3)
        assert np.array_equal(frame[:, 640:], grid.panels[1].render(J))
    with GridComposer(results, ["pi", "smc", "pi", "smc", "pi"], 641, 481) as wide:
        assert (wide.width, wide.height) == (5 * 384, 288)  # 1920 // 5 = 384 px wide each, 481·384/641 → 288


def test_a_grid_of_mujoco_panels_renders_with_mujoco(results, requires_gl):
    with GridComposer(results, ["pi", "smc"], 320, 240, renderer="mujoco") as grid:
        assert [p.renderer_kind for p in grid.panels] == ["mujoco", "mujoco"]
        assert grid.render(J).shape == (240, 640, 3)


def test_the_gl_backdrop_hides_the_models_own_effector_and_cables(results, requires_gl):
    """MuJoCo's backdrop shows the frame and anchors only: where the model's own effector
    sits (the origin) and along its cables, the floor."""
    with Composer(results, ["pi"], W, H, renderer="raster") as comp:
        img = comp._backdrop().astype(float)
        o = px(comp, (0.0, 0.0))
        mid = (o + px(comp, comp.anchors[0])) / 2
        for q in (o, mid):
            assert np.abs(at(img, q) - comp.floor).max() <= 6, q


def test_the_overlays_texts_by_hand(results, no_gl):
    """Every text of the overlay: what it says, where and in which colour — the clock, each
    controller's line of running ISE (∫e² dt by the trapezoid up to the frame, computed here),
    the magnifier's factor and scale, the tension scale, the legend and the caption."""
    with Composer(results, ["pi", "smc"], W, H) as comp:
        calls = []
        for font in ("text", "small"):
            g = getattr(comp, font)
            g.draw = lambda frame, x, y, text, colour, font=font: calls.append((font, x, y, text, tuple(colour)))
        frame = np.zeros((H, W, 3), np.uint8)
        comp._static_overlay(frame)
        lh, sh, tw = comp.text.height, comp.small.height, comp.text.width
        ix, iy, s = *comp.inset_xy, comp.inset
        bar = comp.bar_m * comp.px_per_m * comp.magnify
        (dx, dy), ds = comp.dev_xy, comp.dev_size
        dbar = comp.dev_bar_m * comp.px_per_m * comp.dev_magnify
        assert (dx, dy) == (W - ds - 6, 4 + 3 * sh + 4) and ds == min(s, iy - 4 - dy)
        assert comp.dev_bar_m == nice(0.25 * ds / (comp.px_per_m * comp.dev_magnify))
        dark, ink, grey = (30, 30, 30), (20, 20, 20), (40, 40, 40)
        xb = 8 + 6 * lh + tw("ISE x ") + tw("0.000e+00   y ")
        col = {c: tuple(int(255 * v) for v in controllers.color(c)[:3]) for c in ("pi", "smc")}
        purple = tuple(int(255 * v) for v in REFERENCE_RGBA[:3])
        # the legend right-aligned, its longest line ending 4 px inside the frame
        lx = W - 4 - comp.small.width("purple: reference path, dot: Pd(t)")
        assert lx > W // 2
        assert comp.magnify == 5.0 and comp.bar_m == 0.01
        assert calls == [
            ("text", 8, 4, "t = ", ink),
            ("text", 8 + tw("t = ") + tw("000.00"), 4, " s   physics runs, ghosts: kinematic-ideal", ink),
            ("text", 8, 4 + lh, "PI", col["pi"]), ("text", 8 + 6 * lh, 4 + lh, "ISE x", col["pi"]),
            ("text", xb - tw("y "), 4 + lh, "y", col["pi"]),
            ("text", 8, 4 + 2 * lh, "SMC", col["smc"]), ("text", 8 + 6 * lh, 4 + 2 * lh, "ISE x", col["smc"]),
            ("text", xb - tw("y "), 4 + 2 * lh, "y", col["smc"]),
            ("small", ix + 4, iy + 2, "error x5", dark),
            ("small", ix + 8 + int(bar), iy + s - 8 - sh // 2, "10 mm", dark),
            ("small", dx + 4, dy + 2, f"physics - ideal x{comp.dev_magnify:g}", dark),
            ("small", dx + 8 + int(dbar), dy + ds - 8 - sh // 2, f"{comp.dev_bar_m * 1000:g} mm", dark),
            ("small", 4, iy + s - sh + 1, "tension 0-50 N", dark),
            ("small", lx, 4, "purple: reference path, dot: Pd(t)", purple),
            ("small", lx, 4 + sh, "rings: kinematic-ideal ghost", grey),
            ("small", lx, 4 + 2 * sh, "dark cable: high tension", grey),
            ("small", 4, H - 2 * sh - 2, "cddr4 (4 cables), step, physics: 0.1 kg, kv 100, horizontal, velocity winch, t in [0.5, 50] N "
                                         "(closed_form)", dark),
            ("small", 4, H - sh - 2, "PI: kp 10, ki 0.08; SMC: lam 0.5, k1 1, delta 0.1", dark),
        ]
        calls.clear()
        comp._dynamic_overlay(frame, 437)
        texts = [c for c in calls]
        assert texts[0] == ("text", 8 + tw("t = 000.00") - tw("0.44"), 4, "0.44", ink)
        for i, c in enumerate(("pi", "smc")):
            tr = results.records["physics"][c]
            e2 = (tr.position_dense - tr.reference_dense)[:438] ** 2
            ise = [sum(0.5 * (e2[k, a] + e2[k + 1, a]) * (tr.t_dense[k + 1] - tr.t_dense[k]) for k in range(437))
                   for a in (0, 1)]
            y = 4 + lh * (i + 1)
            assert texts[1 + 2 * i: 3 + 2 * i] == [("text", xb - tw("0.000e+00   y "), y, f"{ise[0]:.3e}", col[c]),
                                                   ("text", xb, y, f"{ise[1]:.3e}", col[c])]
        assert len(texts) == 5
    full = "PI: kp 10, ki 0.08; SMC: lam 0.5, k1 1, delta 0.1"  # every controller of the results
    for w, shown in ((320, full), (120, full[:2 * 120 // 5])):  # small text 11 px high: 2·W/5 characters
        with Composer(results, ["pi"], w, 240) as narrow:
            x = max(0, w - 4 - narrow.small.width("purple: reference path, dot: Pd(t)"))
            calls = []
            narrow.small.draw = lambda frame, x, y, text, colour: calls.append((x, y, text))
            narrow.text.draw = lambda *a: None
            narrow._static_overlay(np.zeros((240, w, 3), np.uint8))
            assert narrow.small.height // 2 == 5 and (x, 4, "purple: reference path, dot: Pd(t)") in calls
            assert [t for x, y, t in calls if y == 240 - narrow.small.height - 2] == [shown]
    assert len(full) > 2 * 120 // 5
    with Composer(results, ["pi"], 1280, 720) as hd:  # a larger font: the legend still ends inside the frame
        widest = max(hd.small.width(t) for t in hd.legend)
        assert widest > 170 and hd.legend_x == 1280 - 4 - widest


def test_mujocos_scene_holds_each_moving_part_as_drawn_by_hand(results, requires_gl):
    """The MuJoCo renderer's frame: the geoms the composer adds to the scene, one by one —
    the reference path (GL lines 2 px, purple, 1 mm up), the reference point (a 6 mm sphere),
    the ghost (1.25 × the effector's radius, 0.4 radius below, GHOST_ALPHA), the trail (every
    ⌊j/20⌋-th sample of the last 3 s and the current one, 0.5 mm up, 80 % opaque), each cable
    from its anchor to the effector in its style, the effector (15 mm)."""
    import mujoco

    sq = run_all(cddr_mj.config("square", duration=1.0, controllers=("pi",), figures=False))
    for res, j in ((results, 60), (results, 0), (sq, 700)):
        with Composer(res, ["pi"], 320, 240, renderer="mujoco") as comp:
            comp.renderer.update_scene(comp.data, camera="top", scene_option=comp.opt)
            n0 = comp.renderer.scene.ngeom
            comp._draw(j)
            scene = comp.renderer.scene
            geoms = [scene.geoms[i] for i in range(n0, scene.ngeom)]
            tr, ghost = comp.runs[0], comp.ghosts[0]
            colour = np.array(controllers.color("pi"))
            want = []  # (type, size, pos, rgba, length)
            path = to3(comp.path[:, :2], 0.001) if comp.path.shape[1] == 3 else to3(comp.path, 0.001)
            assert (len(path) == 1) == (res is results) and (res is results or len(path) > 4)  # a step has no path
            for a, b in zip(path[:-1], path[1:]):
                want.append(("line", 2.0, a, REFERENCE_RGBA, np.linalg.norm(b - a)))
            want.append(("sphere", 0.006, to3(tr.reference_dense[j], 0.001), REFERENCE_RGBA, None))
            want.append(("sphere", 1.25 * 0.015, to3(ghost.position_dense[j], -0.4 * 0.015),
                         (*colour[:3], rendering.GHOST_ALPHA), None))
            step = max(1, j // 20)
            pts = to3(np.vstack([tr.position_dense[0: j + 1: step], tr.position_dense[j]]), 0.0005)
            for a, b in zip(pts[:-1], pts[1:]):
                want.append(("line", 2.0, a, (*colour[:3], 0.8), np.linalg.norm(b - a)))
            p = to3(tr.position_dense[j])
            for a, t in zip(comp.anchors, tr.tension_dense[j]):
                k = min(1.0, t / tr.t_max)
                want.append(("line", 1.5 + 2.0 * k, a, (*(colour[:3] * (1 - 0.6 * k)), 1.0), np.linalg.norm(p - a)))
            want.append(("sphere", 0.015, p, colour, None))
            assert len(geoms) == len(want)
            kinds = {"line": mujoco.mjtGeom.mjGEOM_LINE, "sphere": mujoco.mjtGeom.mjGEOM_SPHERE}
            for g, (kind, size, pos, rgba, length) in zip(geoms, want):
                assert g.type == kinds[kind]
                assert g.size[0] == pytest.approx(size, rel=1e-6) and g.pos == pytest.approx(pos, abs=1e-7)  # float32
                assert g.rgba == pytest.approx(np.asarray(rgba, dtype=np.float32), abs=1e-6)
                if length is not None:
                    assert g.size[2] == pytest.approx(length, abs=1e-7)
            frame = comp._mujoco(j)
            assert frame.shape == (240, 320, 3) and scene.ngeom == n0 + len(want)


def test_the_2d_backdrop_by_hand(no_gl):
    """Without GL the backdrop is drawn too: the floor's colour, each anchor a 12 mm disc,
    the frame's edges 2 × 4 mm wide between them, the reference path 2 px wide in purple
    (darkness summed across a line ≈ its width × (floor − colour))."""
    sq = run_all(cddr_mj.config("square", duration=1.0, controllers=("pi",), figures=False))
    with Composer(sq, ["pi"], W, H) as comp:
        img = comp._backdrop_2d().astype(float)
        c = {k: np.array(v, dtype=float) for k, v in comp.BACKDROP_2D.items()}
        assert img[2, 2] == pytest.approx(c["floor"]) and img[H - 3, W - 3] == pytest.approx(c["floor"])
        a = np.array([px(comp, p) for p in comp.anchors]) - 0.5  # OpenCV's pixel centres
        r_anchor = np.linalg.norm(px(comp, comp.anchors[0] + (0.012, 0, 0)) - 0.5 - a[0])
        edge = 2 * np.linalg.norm(px(comp, comp.anchors[0] + (0.004, 0, 0)) - 0.5 - a[0])  # the frame's 8 mm
        assert r_anchor > 3 and edge > 2
        inward = np.sign(a.mean(axis=0) - a)
        for p, d in zip(a, inward):
            assert at(img, p + 0.5) == pytest.approx(c["anchor"], abs=2)
            assert at(img, p + 0.5 + 0.6 * r_anchor * d / np.sqrt(2)) == pytest.approx(c["anchor"], abs=2)
            assert at(img, p + 0.5 + (r_anchor + edge + 3) * d) == pytest.approx(c["floor"], abs=2)
        for i in range(4):  # the middle of each edge: a profile across it
            m = (a[i] + a[(i + 1) % 4]) / 2
            horizontal = abs(a[i][1] - a[(i + 1) % 4][1]) < 1
            u, v = int(round(m[0])), int(round(m[1]))
            prof = img[v - 6: v + 7, u] if horizontal else img[v, u - 6: u + 7]
            drawn = (c["floor"] - prof).sum(axis=0) / (c["floor"] - c["frame"])  # px of full colour across the line
            assert np.all(np.abs(drawn - edge) < 1.0), (drawn, edge)  # OpenCV's nearest anti-aliased width
        purple = np.array(REFERENCE_RGBA[:3]) * 255
        two = Composer(sq, ["pi"], W, H)
        two.path = to3(np.array([[-0.1, 0.1], [0.1, 0.1]]), 0.001)  # a path of two points is a segment
        mid = px(two, (0.0, 0.1, 0.001)) - 0.5
        u, v = int(round(mid[0])), int(round(mid[1]))
        column = two._backdrop_2d()[v - 1: v + 2, u].astype(float)  # the 1.35 px line, across its rows
        assert np.linalg.norm(column - purple, axis=1).min() < 60
        two.path = two.path[:1]  # one point: no line
        assert two._backdrop_2d()[v - 1: v + 2, u] == pytest.approx(np.tile(c["floor"], (3, 1)))
        side = px(comp, (0.2, 0.0, 0.001)) - 0.5  # the square's right side, x = 0.2
        u, v = int(round(side[0])), int(round(side[1]))
        drawn = (c["floor"] - img[v, u - 6: u + 7]).sum(axis=0) / (c["floor"] - purple)
        assert np.all(np.abs(drawn - 2.0) < 1.0), drawn


def test_raster_lines_are_about_as_wide_as_asked():
    """raster.line and polyline: a line's ink (its pixels summed, in pixels of full colour)
    over its length is within 1.1 px of the width asked for, 1 to 6 px, at any angle (OpenCV's
    anti-aliased lines come about 1.35, 3.5, 5.6, 7.9 px wide: the nearest is chosen)."""
    from cddr_mj.outputs import raster

    for width in (1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0):
        for angle in (0.0, 0.3, np.pi / 4):
            img = np.zeros((101, 101, 3), np.uint8)  # (OpenCV anti-aliases float frames differently)
            d = 40 * np.array([np.cos(angle), np.sin(angle)])
            raster.line(img, 50 - d, 50 + d, (255, 255, 255), width)
            ink = img[..., 0].sum(dtype=float) / 255 / 80
            assert abs(ink - width) < 1.1, (width, angle, ink)  # half the gap between two of its widths
        pl = np.zeros((41, 101, 3), np.uint8)
        raster.polyline(pl, np.array([[10.0, 20.0], [90.0, 20.0]]), (255, 255, 255), width)
        assert abs(pl[..., 0].sum(dtype=float) / 255 / 80 - width) < 1.1
    assert [raster.thickness(w) for w in (0.5, 1, 2, 2.5, 3, 4, 5, 6, 8)] == [1, 1, 1, 2, 2, 2, 4, 4, 6]


def test_the_magnifier_and_the_panels_pixel_by_pixel(results, no_gl):
    """One frame of hand-made runs (errors and tensions chosen here), read pixel by pixel:
    the inset's 1-px grey border and the cross of ±6 px at its centre; an error inside the
    inset ends in its 5 × 5 dot, one beyond it is cut at the box 1 px inside the border and
    has no dot; the ghost's 4-px ring, drawn only inside; the bars 5 px wide every 6 px from
    x = 6 (30 px per run), clipped at the force limit; the band's lines from x − 1 to x + 24."""
    with Composer(results, ["pi", "smc"], W, H) as comp:
        n = len(comp.runs[0].t_dense)
        ref = np.zeros((n, 2))
        k = comp.px_per_m * comp.magnify
        s, (ix, iy) = comp.inset, comp.inset_xy
        inside = np.array([0.25 * s / k, 0.0])  # a quarter of the inset to the right
        t = np.tile([10.0, 25.0, 100.0, 0.0], (n, 1))
        run = lambda c, err: SimpleNamespace(controller=c, t_max=comp.force_limit, reference_dense=ref,  # noqa: E731
                                             position_dense=ref + err, tension_dense=t)
        comp.runs = [run("pi", inside), run("smc", np.array([0.0, -2.0 * s / k]))]  # smc: far below the inset
        comp.ghosts = [run("pi", np.array([0.0, 0.3 * s / k])), run("smc", np.array([5.0 * s / k, 0.0]))]
        comp.ise = [np.zeros((n, 2))] * 2
        frame = comp.render(J).astype(float)
        grey, floor = np.array([90.0] * 3), np.array(comp.floor)
        white = 0.85 * 255 + 0.15 * floor
        near = lambda y, x, colour, tol=3: np.abs(frame[y, x] - colour).max() <= tol  # noqa: E731
        for y, x in ((iy, ix + s // 3), (iy + s - 1, ix + s // 3), (iy + s // 3, ix), (iy + s // 3, ix + s - 1)):
            assert near(y, x, grey), (y, x)
        for y, x in ((iy + 1, ix + s // 3), (iy + s - 2, ix + s // 3), (iy + s // 3, ix + 1), (iy + s // 3, ix + s - 2)):
            assert near(y, x, white), (y, x)
        cx, cy = ix + s / 2, iy + s / 2
        purple = np.array(REFERENCE_RGBA[:3]) * 255
        u, v = int(round(cx)), int(round(cy))
        def cover(x, y, horizontal, colour=purple):  # ink of a colour across a line at (x, y), in pixels
            strip = frame[int(y) - 1: int(y) + 3, int(x)] if horizontal else frame[int(y), int(x) - 1: int(x) + 3]
            return float(((white - strip) @ (white - colour)).sum() / ((white - colour) @ (white - colour)))

        # the cross's arms reach 6 px left and up of the centre (the vectors run right and down)
        assert cover(cx - 5, cy, True) > 0.7 and cover(cx - 8.5, cy, True) < 0.1
        assert cover(cx, cy - 5, False) > 0.7 and cover(cx, cy - 8.5, False) < 0.1
        pi = rgb("pi")
        q = np.array([cx + k * inside[0], cy])
        qx, qy = int(q[0]), int(q[1])
        assert np.abs(frame[qy - 2: qy + 3, qx - 2: qx + 3] - pi).max() <= 1  # the dot, 5 × 5
        assert near(qy, qx + 3, white) and near(qy - 3, qx, white) and near(qy + 3, qx, white)
        smc = rgb("smc")
        assert cover(cx, iy + s - 3, False, smc) > 0.7  # cut at the box's bottom row, iy + s − 2 (exclusive)
        assert near(iy + s - 1, u, grey, 6)  # the border untouched
        g = np.array([cx, cy - k * 0.3 * s / k])  # the pi ghost: up, inside
        assert np.linalg.norm(frame[int(round(g[1])), int(round(g[0])) + 4] - pi) < 120  # its ring, 4 px out
        assert near(int(round(g[1])), int(round(g[0])), white, 6)  # hollow
        assert near(int(round(cy)), ix + s - 6, white, 6)  # the smc ghost far right: not drawn at the edge
        top, hb = iy, s - comp.small.height
        for b, colour in enumerate((pi, smc)):
            x0 = 6 + 30 * b
            for i, tension in enumerate((10.0, 25.0, 100.0)):
                y = top + hb - int(round(hb * min(1.0, tension / comp.force_limit)))
                mid = (y + top + hb) // 2
                assert np.abs(frame[mid, x0 + 6 * i: x0 + 6 * i + 5] - colour).max() <= 1, (b, i)
                assert not np.abs(frame[mid, x0 + 6 * i + 5] - colour).max() <= 1  # the 1-px gap
            assert np.abs(frame[top + 2, x0 + 12] - colour).max() <= 1  # 100 N: the whole bar, not above the panel
            assert np.abs(frame[top - 3, x0 + 12] - colour).max() > 40
            assert not np.abs(frame[top + hb - 5, x0 - 1] - colour).max() <= 1  # nothing left of x0
            for tb in comp.t_band:
                y = top + hb - int(round(hb * min(1.0, tb / comp.force_limit)))
                panel, green = 0.7 * 255 + 0.3 * floor, np.array([40.0, 140.0, 40.0])
                ink = lambda x: float((panel - frame[y, x]) @ (panel - green) / ((panel - green) @ (panel - green)))  # noqa: E731
                assert ink(x0 + 12) > 0.9 and ink(x0 - 1) > 0.3 and ink(x0 + 24) > 0.3, (b, tb)  # to its ends
                assert abs(ink(x0 - 3)) < 0.1 and abs(ink(x0 + 26)) < 0.1, (b, tb)


@pytest.fixture(scope="module")
def library_runs():
    from cddr_mj.model.robot import library

    return {name: run_all(cddr_mj.config("square", robot=name, duration=1.5, controllers=("pi", "smc"),
                                         figures=False)) for name in library()}


def test_every_library_robots_frame_at_its_largest_deviation_shows_ghost_magnifier_and_bars(library_runs, no_gl):
    """For each library robot, the frame at the largest kinematic-vs-physics deviation of PI,
    read back: the platform in its colour where the camera projects it; the ghost's inset
    ring and the run's inset dot apart by the deviation × px/m × magnify (the magnifier
    shows it); each cable's middle darker than the floor; n tension bars per run of the
    colour, each as tall as its tension; a rigid platform's orientation panel with its bar."""
    for name, res in library_runs.items():
        with Composer(res, ["pi", "smc"], W, H) as comp:
            geo, k = comp.geo, comp.geo.npos
            tr, ghost = comp.runs[0], comp.ghosts[0]
            dev = np.linalg.norm((tr.position_dense - ghost.position_dense)[:, :k], axis=1)
            j = int(np.argmax(dev))
            frame = comp.render(j).astype(float)
            cam = comp.camera_name
            wp = lambda p: np.array(world_to_pixel(comp.model, comp.data, cam, W, H, p))  # noqa: E731
            pose = comp.runs[1].position_dense[j]  # smc: drawn last, on top
            inside = comp.world(pose)
            if comp.shape == "box":  # off the axis line from the centre along the platform's x
                inside = inside - comp.geo.rotation(pose)[:, 0] * 0.5 * comp.half[0]
            assert at(frame, wp(inside)) == pytest.approx(rgb("smc"), abs=40), name
            # the magnifier: the ghost's ring and the run's dot, apart by the deviation as the camera shows it
            e_run = tr.position_dense[j][:k] - tr.reference_dense[j][:k]
            e_ghost = ghost.position_dense[j][:k] - ghost.reference_dense[j][:k]
            q, g = np.array(comp.inset_point(e_run)), np.array(comp.inset_point(e_ghost))
            kpx = comp.px_per_m * comp.magnify
            assert np.linalg.norm(q - g) == pytest.approx(kpx * np.linalg.norm(comp.screen(e_run - e_ghost)), rel=1e-9)
            # the deviation inset: P - P_ghost, magnified from its own 95th percentile, shows it plainly
            d = tr.position_dense[j][:k] - ghost.position_dense[j][:k]
            dq, dc = np.array(comp.dev_point(d)), np.array(comp.dev_point(np.zeros(k)))
            assert np.linalg.norm(dq - dc) == pytest.approx(comp.px_per_m * comp.dev_magnify
                                                            * np.linalg.norm(comp.screen(d)), rel=1e-9)
            assert np.linalg.norm(dq - dc) > 8, (name, np.linalg.norm(dq - dc))
            dx, dy, ds = *comp.dev_xy, comp.dev_size
            end = np.array(clip_segment(dc, dq, (dx + 1, dy + 1, dx + ds - 2, dy + ds - 2)))
            mid = (dc + 0.75 * (end - dc)).round().astype(int)  # along PI's vector, off the cross
            near_pi = frame[mid[1] - 1: mid[1] + 2, mid[0] - 1: mid[0] + 2].reshape(-1, 3)
            assert np.linalg.norm(near_pi - rgb("pi"), axis=1).min() < 60 or \
                np.linalg.norm(near_pi - rgb("smc"), axis=1).min() < 60, name
            ix, iy, s = *comp.inset_xy, comp.inset
            if ix + 3 < q[0] < ix + s - 3 and iy + 3 < q[1] < iy + s - 3:
                assert at(frame, q) == pytest.approx(rgb("pi"), abs=60) or at(frame, q) == pytest.approx(rgb("smc"),
                                                                                                        abs=60), name
            floor = np.array(comp.floor)
            for anchor, b in zip(comp.anchors, comp.attachments(tr.position_dense[j])):
                m = wp((anchor + b) / 2) - 0.5
                win = frame[int(m[1]) - 1: int(m[1]) + 2, int(m[0]) - 1: int(m[0]) + 2].reshape(-1, 3)
                assert (floor - win).sum() > 30, name
            top, hb = comp.inset_xy[1], comp.inset - comp.small.height
            for b, c in enumerate(("pi", "smc")):
                for i, t in enumerate(comp.runs[b].tension_dense[j]):
                    x = 6 + 30 * b + comp.bar_step * i + comp.bar_step // 2 - 1
                    y = top + hb - int(round(hb * min(1.0, t / comp.force_limit)))
                    band = [top + hb - int(round(hb * min(1.0, b_ / comp.force_limit))) for b_ in comp.t_band]
                    for row in (y + 2, (y + top + hb) // 2):
                        if row < top + hb - 1 and min(abs(row - r_) for r_ in band) > 1:  # off the band's lines
                            assert frame[row, x] == pytest.approx(rgb(c), abs=1), (name, i, row)
            assert comp.geo.n * comp.bar_step <= 24
            if geo.rigid:
                rx0, ry0, rx1, ry1 = comp.rot_box
                err = np.linalg.norm(tr.error_dense[j][k:])
                end = comp._rot_x(err)
                assert end == pytest.approx(rx0 + 4 + (rx1 - rx0 - 8) * min(1.0, err / comp.rot_full))
                y = ry0 + comp.small.height + 2 + 2
                if end > rx0 + 6:
                    assert frame[y, rx0 + 5] == pytest.approx(rgb("pi"), abs=1), name
            else:
                assert comp.rot_box is None


def test_a_rigid_platforms_box_is_drawn_where_its_corners_project(library_runs, no_gl):
    """kntu's box: its projected corners bound the pixels of its colour (the outline's hull),
    and a translucent ghost box of the same colour blends over the floor by ghost_alpha."""
    res = library_runs["kntu"]
    with Composer(res, ["pi"], W, H) as comp:
        j = 800
        comp.ghosts = [SimpleNamespace(position_dense=comp.runs[0].position_dense + np.array([0.3, 0.0, 0.4]),
                                       reference_dense=comp.runs[0].reference_dense, error_dense=comp.runs[0].error_dense)]
        frame = comp.render(j).astype(float)
        pose = comp.runs[0].position_dense[j]
        corners = comp.camera.pixels(comp.corners(pose))
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        mask = np.all(np.abs(frame - rgb("pi")) <= 2, axis=2)
        ys, xs = np.nonzero(mask[int(lo[1]) - 8: int(hi[1]) + 9, int(lo[0]) - 8: int(hi[0]) + 9])
        assert len(xs) > 20
        assert xs.min() + int(lo[0]) - 8 >= lo[0] - 1 and xs.max() + int(lo[0]) - 8 <= hi[0] + 1
        g = comp.ghosts[0].position_dense[j]
        gc = comp.camera.pixels(comp.world(g) - comp.geo.rotation(g)[:, 0] * 0.5 * comp.half[0])
        alpha = comp._px["ghost_alpha"]
        assert at(frame, gc + 0.5) == pytest.approx(alpha * rgb("pi") + (1 - alpha) * np.array(comp.floor), abs=3)
