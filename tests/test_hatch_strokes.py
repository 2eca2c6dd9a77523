"""Hatch lines drawn like pen strokes: unbroken across zoom levels, no crumbs."""
from __future__ import annotations

import numpy as np
import pytest

from inkgraph import testing
from inkgraph.nodes import GBuffer, HatchLayer
from inkgraph.nodes.hatch import growth_for_fraction

from _stroke_metrics import crumb_fraction, disc, line_ends_per_1000px

SIZE = (256, 256)


def _sphere_ink(zoom, **params):
    sphere = testing.uv_sphere(50.0)
    cam = testing.camera([sphere.bounds], SIZE, {"zoom": zoom})
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[sphere])["gbuffer"]
    node = HatchLayer({"spacing": 8, "width": 1.5, "directions": [(0, 0, 1)], "ao_guided": False, **params})
    ink = testing.read(testing.run_node(node, camera=cam, gbuffer=gb)["ink"])[..., 0] > 127
    obj = testing.read(gb.position)[..., 3] > 0
    return ink, obj


@pytest.mark.parametrize("zoom", [1.0, 1.5, 2.0])
def test_slice_lines_run_unbroken_across_the_sphere(gl, zoom):
    """Slices of a sphere are whole circles: inside 80 % of its radius almost no line
    ends, whatever zoom level the octave adaptation is at (the lines it adds grow in one
    at a time instead of piece by piece on a grid of cells)."""
    ink, obj = _sphere_ink(zoom)
    per_1000, ends, length = line_ends_per_1000px(ink, disc(obj, 0.8))
    assert length > 800
    assert per_1000 <= 1.0, (ends, length)


def test_the_growth_keeps_the_drawn_fraction():
    """The new lines' drawn share is the octave blend's, so the tone is unchanged."""
    ranks = np.array([int(f"{m:08b}"[::-1], 2) for m in range(256)]) / 256.0
    for f in (0.0, 0.01, 0.2, 0.5, 0.77, 0.99, 1.0):
        g = growth_for_fraction(f)
        drawn = np.clip((g - ranks * (1 - 1 / 32)) * 32, 0, 1).mean()
        assert drawn == pytest.approx(f, abs=1e-6)


def test_metrics_see_seams_and_crumbs():
    """The measures themselves: a broken line has ends, dots are crumbs."""
    ink = np.zeros((40, 100), bool)
    ink[10:12, 5:95] = True                      # one line: 2 ends
    ink[25:27, 5:45] = ink[25:27, 50:95] = True  # one line broken once: 4 ends
    region = np.ones_like(ink)
    assert line_ends_per_1000px(ink, region)[1] == 6
    ink[35, 10] = ink[35, 20] = True              # two dots
    assert crumb_fraction(ink) == pytest.approx(2 / ink.sum())


def _quad_ink(ao, **params):
    mesh = testing.quad(normal=(-1, 0, 0), half=50)
    cam = testing.camera([mesh.bounds], (128, 128), {"projection": "orthographic", "zoom": 2.0})
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[mesh])["gbuffer"]
    base = {"spacing": 8, "width": 1.5, "directions": [(0, 0, 1)], "lit": 0.8, "dark": 0.0, "zoom_adapt": "continuous"}
    node = HatchLayer({**base, **params})
    return testing.read(testing.run_node(node, camera=cam, gbuffer=gb, ao=testing.texture(ao))["ink"])[..., 0] > 127


def _hovering_ao(seed=3):
    """Occlusion well below `lit` on the left quarter; on the rest it hovers within
    +-0.015 of it in blotches a few pixels wide."""
    rng = np.random.default_rng(seed)
    from scipy.ndimage import zoom as upsample

    noise = upsample(rng.uniform(-1, 1, (32, 32)), 4, order=1)[:128, :128]
    ao = 0.8 + 0.015 * noise / np.abs(noise).max()
    ao[:, :32] = 0.6
    return (np.clip(ao, 0, 1) * 255).round().astype(np.uint8)[..., None]


def test_a_line_keeps_going_where_the_occlusion_hovers_at_the_threshold(gl):
    """Hysteresis along the line: once started in the dark, a line runs on through
    occlusion within the band around `lit` instead of breaking into crumbs."""
    ao = _hovering_ao()
    hard = _quad_ink(ao, hysteresis=0.0, min_length=0.0)
    assert crumb_fraction(hard[4:-4, 36:-4]) > 0.1                   # a hard threshold leaves crumbs
    pen = _quad_ink(ao)
    assert crumb_fraction(pen[4:-4, 4:-4]) == 0.0
    # every line that starts on the left runs to the right edge unbroken
    rows = np.flatnonzero(pen[:, 16])
    assert len(rows) > 20
    assert all(pen[r - 1 : r + 2, 16:124].any(axis=0).all() for r in rows[1:-1])


def test_strokes_shorter_than_the_minimum_length_are_not_drawn(gl):
    """Small dark spots (a few pixels) on a lit quad would each get a stub of line."""
    ao = np.full((128, 128, 1), 255, np.uint8)
    for cy, cx in ((30, 30), (70, 90), (100, 40), (50, 64)):
        ao[cy - 2 : cy + 2, cx - 2 : cx + 2] = 100            # 4x4 px spots
    ao[110:118, 10:118] = 100                                   # and one long dark strip
    stubs = _quad_ink(ao, min_length=0.0)
    assert stubs[:100].sum() > 10                               # the spots get stubs
    pen = _quad_ink(ao)
    assert pen[:100].sum() == 0                                 # shorter than 4 widths: gone
    assert pen[108:120].sum() == stubs[108:120].sum() > 100      # the long stroke stays


def test_a_stroke_cut_by_the_frame_is_kept(gl):
    """A stroke that leaves the frame continues beyond it: its visible part may be
    short, it is not a crumb (and a tile's neighbour draws the rest)."""
    ao = np.full((128, 128, 1), 255, np.uint8)
    ao[:, 124:] = 100
    pen = _quad_ink(ao)
    assert pen[:, 124:].sum() == _quad_ink(ao, min_length=0.0)[:, 124:].sum() > 20


# ------------------------------------------------------------- stroke character
def _column_widths(ink, cols):
    """Mean vertical run length of the lines crossing each of ``cols``."""
    out = []
    for x in cols:
        d = np.diff(np.concatenate([[0], ink[:, x].astype(int), [0]]))
        runs = np.flatnonzero(d == -1) - np.flatnonzero(d == 1)
        out.append(runs.mean() if len(runs) else 0.0)
    return np.array(out)


def test_tapered_ends_thin_the_lines_where_the_occlusion_ends_them(gl):
    """Occlusion rising from 0.5 (left) to 1 (right): the lines stop near lit = 0.8; with
    a taper they thin towards that end instead of stopping at full width."""
    ramp = np.linspace(0.5, 1.0, 128)
    ao = (np.tile(ramp, (128, 1)) * 255).round().astype(np.uint8)[..., None]
    blunt = _quad_ink(ao, width=3.0)
    tapered = _quad_ink(ao, width=3.0, taper=0.1)
    end = int(np.flatnonzero(blunt.any(axis=0)).max())          # the last inked column
    far, near = range(8, 24), range(end - 10, end - 3)
    assert _column_widths(blunt, near).mean() == pytest.approx(_column_widths(blunt, far).mean(), rel=0.2)
    assert _column_widths(tapered, far).mean() == pytest.approx(_column_widths(blunt, far).mean(), rel=0.1)
    assert _column_widths(tapered, near).mean() < 0.6 * _column_widths(tapered, far).mean()


def _wobbly(zoom, azimuth=0.0):
    mesh = testing.quad(normal=(-1, 0, 0), half=50)
    cam = testing.camera([mesh.bounds], (128, 128), {"projection": "orthographic", "zoom": zoom, "azimuth": azimuth})
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[mesh])["gbuffer"]
    node = HatchLayer({"spacing": 8, "width": 1.5, "directions": [(0, 0, 1)], "ao_guided": False, "wobble": 0.4, "wobble_scale": 20.0})
    ink = testing.read(testing.run_node(node, camera=cam, gbuffer=gb)["ink"])[..., 0] > 127
    return ink, cam, node


def test_wobbly_lines_stay_put_on_the_surface_when_zooming_across_an_octave(gl):
    """The wobble is a warp fixed to the surface: zooming in (here past an octave of the
    spacing) keeps every line where it was and adds new ones between them."""
    a, cam_a, node = _wobbly(2.0)
    b, cam_b, _ = _wobbly(3.0)
    assert node.spacing_mm(cam_a)[0] != node.spacing_mm(cam_b)[0]     # another octave
    hits, total = 0, 0
    for col in (40, 64, 88):                                   # map each line pixel of a to b
        z = (63.5 - np.flatnonzero(a[:, col])) / cam_a.px_per_mm     # world z (image up)
        x = (col + 0.5 - 64) / cam_a.px_per_mm                       # across (image right)
        cb = int(round(64 + x * cam_b.px_per_mm - 0.5))
        rows = np.round(63.5 - z * cam_b.px_per_mm).astype(int)
        ok = (rows > 2) & (rows < 125)
        hits += sum(b[max(r - 1, 0) : r + 2, cb - 1 : cb + 2].any() for r in rows[ok])
        total += int(ok.sum())
    assert total > 40 and hits / total > 0.95


def test_the_wobble_is_the_same_at_every_zoom_and_view(gl):
    _, cam_a, node = _wobbly(1.0)
    _, cam_b, _ = _wobbly(3.7, azimuth=40.0)
    assert node.reference_spacing_mm(cam_a) == pytest.approx(node.reference_spacing_mm(cam_b))
    assert node.reference_spacing_mm(cam_a) == pytest.approx(8 / cam_a.px_per_mm, rel=0.06)   # the spacing at zoom 1


def test_supersampled_thin_lines_stay_whole_at_output_size(write_graph):
    """At ssaa 2 a 1.25 px line is 2.5 framebuffer pixels wide; drawn all or nothing per
    framebuffer pixel, where it straddles two output rows each got exactly half and
    the line fell apart into dashes at a 50 % threshold.  With each pixel's area
    coverage the resolved line has its full area and stays one stroke."""
    import inkgraph
    from conftest import ball_graph

    doc = ball_graph()
    for n in doc["nodes"]:
        if n["id"] == "hatch":
            n["params"].update({"ao_guided": False, "directions": [[0, 0, 1]], "spacing": 8, "width": 1.25})
    doc["view"] = {"azimuth": 0.0, "elevation": 0.0, "zoom": 1.0}
    doc["settings"] = {"size": [240, 240], "ssaa": 2}
    img = np.asarray(inkgraph.load(write_graph(doc)).render())[..., 0]
    ink = img < 128
    ys, xs = np.nonzero(img < 255)                       # the ball: the extent of its lines
    yy, xx = np.mgrid[: img.shape[0], : img.shape[1]]
    radius = max(np.ptp(ys), np.ptp(xs)) / 2
    inner = np.hypot(yy - (ys.max() + ys.min()) / 2, xx - (xs.max() + xs.min()) / 2) < 0.8 * radius
    per_1000, ends, length = line_ends_per_1000px(ink, inner)
    assert length > 600
    assert per_1000 <= 1.0, (ends, length)
    assert crumb_fraction(ink) < 0.005, crumb_fraction(ink)
