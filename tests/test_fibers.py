"""FiberRender's depth-dependent halos, and the Halo that thins the context near fibers."""
from __future__ import annotations

import numpy as np
import pytest

from inkgraph import testing
from inkgraph.nodes import FiberRender, GBuffer, Halo, HatchLayer
from inkgraph.ports import StreamlinesData

SIZE = (160, 160)


def _lines(lines: list[np.ndarray]) -> StreamlinesData:
    return testing.make_streamlines(lines)


def _cross(depth_gap: float, halo_depth=6.0):
    """A horizontal line in front (x = -depth_gap) and a vertical one behind (x = 0).

    The default view looks along +x, image right is -y, up is +z."""
    t = np.linspace(-40, 40, 41)
    front = np.stack([np.full_like(t, -depth_gap), t, np.zeros_like(t)], 1)
    back = np.stack([np.zeros_like(t), np.zeros_like(t), t], 1)
    s = _lines([front, back])
    cam = testing.camera([s.bounds, np.array([[-20, -40, -40], [20, 40, 40.0]])], SIZE, {"projection": "orthographic"})
    out = testing.run_node(FiberRender({"width": 6, "core": 0.34, "halo_depth": halo_depth, "depth_cue": 0}), camera=cam, streamlines=s)
    return testing.read(out["fibers"]), testing.read(out["depth"])


def _centre_lines(ink):
    col = int(np.argmax(ink.sum(axis=0)))   # the vertical (back) line
    row = int(np.argmax(ink.sum(axis=1)))   # the horizontal (front) line
    return row, col


def test_a_line_cuts_a_gap_into_a_line_behind_it(gl):
    img, _ = _cross(depth_gap=15.0)
    ink = img[..., 0] > 127
    row, col = _centre_lines(ink)
    vertical = ink[:, col - 1 : col + 2].any(axis=1)
    assert vertical[row - 30 : row - 5].all() and vertical[row + 5 : row + 30].all()
    core = np.flatnonzero(ink[:, col - 20])          # the front line's core rows
    top, bottom = core.min(), core.max()
    # next to the crossing the back line is cut by the front line's halo (2 px each side)
    assert not vertical[top - 2 : top].any() and not vertical[bottom + 1 : bottom + 3].any()
    assert ink[row - 1 : row + 1, col - 30 : col + 30].any(axis=0).all()   # the front line is whole


def test_lines_at_about_the_same_depth_do_not_cut_each_other(gl):
    img, _ = _cross(depth_gap=0.5)
    ink = img[..., 0] > 127
    row, col = _centre_lines(ink)
    vertical = ink[:, col - 1 : col + 2].any(axis=1)
    assert vertical[row - 30 : row + 30].all()    # unbroken through the crossing


def test_depth_output_holds_the_line_depth(gl):
    img, depth = _cross(depth_gap=15.0)
    row, col = _centre_lines(img[..., 0] > 127)
    d = depth[..., 0]
    assert d[row, col - 30] == pytest.approx(d[row - 30, col] - 15.0, abs=0.5)   # front 15 mm nearer
    assert d[2, 2] == 0


def test_no_streamlines_draw_nothing(gl):
    s = _lines([np.zeros((1, 3)), np.ones((1, 3))])   # single-point streamlines: no segments
    cam = testing.camera([np.array([[-1, -1, -1], [1, 1, 1.0]])], (32, 32))
    out = testing.run_node(FiberRender(), camera=cam, streamlines=s)
    assert testing.read(out["fibers"]).max() == 0


def test_segments_are_ordered_by_whole_streamlines_in_a_fixed_shuffle():
    rng = np.random.default_rng(3)
    lengths = rng.integers(1, 7, 30)
    offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    s = StreamlinesData(rng.normal(size=(lengths.sum(), 3)).astype(np.float32), offsets, lengths)
    plain, _ = s.segment_starts()
    order = s.preview_order()
    assert sorted(order) == list(range(30)) and list(order) != list(range(30))
    assert list(order) == list(s.preview_order())                        # the same every time
    starts, cuts = s.segment_starts(order)
    assert sorted(starts) == sorted(plain)
    expected = []
    for k, j in enumerate(order):                                         # each prefix: whole streamlines
        expected += list(range(offsets[j], offsets[j] + lengths[j] - 1))
        assert list(starts[: cuts[k]]) == expected


def test_the_gpu_copy_holds_whole_streamlines_one_after_the_other_in_the_shuffle(gl):
    rng = np.random.default_rng(5)
    lines = [rng.normal(size=(int(n), 3)) * 10 for n in rng.integers(1, 6, 25)]
    s = _lines(lines)
    gpu = gl.uploads.streamlines(s)
    assert gl.uploads.streamlines(s) is gpu                                # uploaded once per context
    pts = np.frombuffer(gpu.points.read(), np.float32).reshape(-1, 3)
    seg = np.frombuffer(gpu.segments.read(), np.uint32)[: s.n_segments]
    order = s.preview_order()
    expected = np.concatenate([np.asarray(lines[j], np.float32) for j in order])
    assert np.array_equal(pts[: len(expected)], expected)                  # points in the shuffle's order
    pairs = np.concatenate([np.stack([l[:-1], l[1:]], 1) for l in (np.asarray(lines[j], np.float32) for j in order) if len(l) > 1])
    assert np.array_equal(np.stack([pts[seg], pts[seg + 1]], 1), pairs)   # every segment, in that order
    assert list(s.segment_cuts) == list(np.cumsum([max(len(lines[j]) - 1, 0) for j in order]))


def _rows(ink: np.ndarray) -> int:
    """Separate horizontal lines in an ink image."""
    inked = ink.any(axis=1)
    return int((inked[1:] & ~inked[:-1]).sum() + inked[0])


def test_a_preview_draws_a_budget_of_whole_streamlines_spread_over_the_bundle(gl):
    t = np.linspace(-40, 40, 10)                                          # 9 segments a line
    lines = [np.stack([np.zeros_like(t), t, np.full_like(t, z)], 1) for z in np.linspace(-38, 38, 20)]
    s = _lines(lines)
    cam = testing.camera([s.bounds], (200, 200), {"projection": "orthographic"})
    node = FiberRender({"width": 3.0, "lod_segments": 45})
    final = testing.read(testing.run_node(node, camera=cam, streamlines=s)["fibers"])[..., 0] > 127
    preview = testing.read(testing.run_node(node, camera=cam, preview=True, streamlines=s)["fibers"])[..., 0] > 127
    assert node.drawn_segments(s, preview=True) == 45 and node.drawn_segments(s, preview=False) == 180
    assert _rows(final) == 20 and _rows(preview) == 5
    rows = np.flatnonzero(preview.any(axis=1))
    assert rows.max() - rows.min() > 0.6 * (200 - 20)                      # spread, not the first five
    # every drawn line is whole: as long as the full lines
    assert preview.any(axis=0).sum() == final.any(axis=0).sum()
    unlimited = FiberRender({"width": 3.0, "lod_segments": 0})
    assert unlimited.drawn_segments(s, preview=True) == 180


def test_a_preview_frame_is_never_reused_for_a_final_one(gl):
    from inkgraph import Executor, FrameRequest, Graph

    g = Graph(output="fibers.fibers")
    g.add_node("tracts", "StreamlinesSource", {})
    g.add_node("fibers", "FiberRender", {"lod_segments": 2000})
    g.connect("tracts.streamlines", "fibers.streamlines")
    ex = Executor(g)
    final = ex.render_array(FrameRequest((128, 128), g.view))
    preview = ex.render_array(FrameRequest((128, 128), g.view, preview=True))
    again = ex.render_array(FrameRequest((128, 128), g.view))
    assert ex.run_counts()["fibers"] == 3
    assert np.array_equal(final, again)
    assert 0 < (preview[..., 0] > 127).sum() < (final[..., 0] > 127).sum()
    ex.release()


def test_halo_thins_the_hatching_near_fibers(gl):
    mesh = testing.quad(center=(20, 0, 0), normal=(-1, 0, 0), half=60)
    t = np.linspace(-60, 60, 61)
    fiber = _lines([np.stack([np.zeros_like(t), np.zeros_like(t), t], 1)])   # vertical, in front of the quad
    cam = testing.camera([mesh.bounds], SIZE, {"projection": "orthographic", "zoom": 1.4})
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[mesh])["gbuffer"]
    fibers = testing.run_node(FiberRender({"width": 12, "depth_cue": 0}), camera=cam, streamlines=fiber)["fibers"]
    halo = testing.run_node(Halo({"width": 16}), camera=cam, fibers=fibers)["halo"]
    params = {"spacing": 5, "width": 2, "directions": [(0, 0.3, 1)], "ao_guided": False, "zoom_adapt": "continuous"}
    plain = testing.read(testing.run_node(HatchLayer(params), camera=cam, gbuffer=gb)["ink"])[..., 0] > 0
    thinned = testing.read(testing.run_node(HatchLayer({**params, "halo_thin": 0.9}), camera=cam, gbuffer=gb, halo=halo)["ink"])[..., 0] > 0
    h = testing.read(halo)[..., 0] / 255.0
    near = h >= 0.35           # lines there keep at most 1 - 0.9 * 0.35 = 69 % of their width
    far = h == 0
    assert near.sum() > 200 and far.sum() > 2000
    assert thinned[near].mean() < 0.8 * plain[near].mean()
    assert thinned[far].mean() == pytest.approx(plain[far].mean(), abs=1e-9)


@pytest.mark.parametrize("width", [8.0, 14.0, 30.0])
def test_halo_is_the_fiber_fraction_of_its_5x5_grid(gl, width):
    h, w = 96, 120
    rng = np.random.default_rng(int(width))
    cover = np.zeros((h, w), bool)
    for _ in range(12):                                  # blobs and strokes of "fiber"
        y, x = rng.integers(0, h), rng.integers(0, w)
        cover[max(0, y - 3): y + 4, max(0, x - 8): x + 9] = True
    img = np.zeros((h, w, 4), np.uint8)
    img[..., 1] = cover * 255
    cam = testing.camera([np.array([[-50, -50, -50], [50, 50, 50.0]])], (w, h))
    halo = testing.read(testing.run_node(Halo({"width": width}), camera=cam, fibers=testing.texture(img))["halo"])[..., 0]
    # CPU reference: a grid step of width / 2 pixels, nearest texel, clamped at the frame
    step = width * cam.pixel_scale / 2.0
    rows = np.flipud(cover)                              # GL rows: bottom first
    ys, xs = np.mgrid[0:h, 0:w] + 0.5
    hits = np.zeros((h, w))
    for dy in range(-2, 3):
        for dx in range(-2, 3):
            yi = np.clip(np.floor(ys + dy * step), 0, h - 1).astype(int)
            xi = np.clip(np.floor(xs + dx * step), 0, w - 1).astype(int)
            hits += rows[yi, xi]
    expected = np.flipud(np.round(hits / 25.0 * 255.0))
    assert np.abs(halo.astype(int) - expected).max() <= 1
