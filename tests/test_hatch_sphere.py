"""HatchLayer on a sphere: constant stroke width to the silhouette, zoom-stable tone."""
from __future__ import annotations

import numpy as np
import pytest
from skimage.morphology import skeletonize

from inkgraph import testing
from inkgraph.nodes import GBuffer, HatchLayer, SSAO

SIZE = (256, 256)


def _render(width, spacing=9.0, zoom=1.0, **params):
    sphere = testing.uv_sphere(50.0)
    cam = testing.camera([sphere.bounds], SIZE, {"zoom": zoom})
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[sphere])["gbuffer"]
    node = HatchLayer({"spacing": spacing, "width": width, "directions": [(0, 0, 1)], "ao_guided": False, **params})
    ink = testing.read(testing.run_node(node, camera=cam, gbuffer=gb)["ink"])[..., 0] > 127
    obj = testing.read(gb.position)[..., 3] > 0
    return ink, obj


def _stroke_width(ink: np.ndarray, region: np.ndarray) -> float:
    """Ink area divided by centre-line length (true width at any line angle)."""
    skel = skeletonize(ink)
    ys, xs = np.nonzero(skel & region)
    length = 0.0
    s = skel & region
    # length of the skeleton: axial steps count 1, diagonal ones sqrt(2), halved (each counted twice)
    for dy, dx, w in ((0, 1, 1.0), (1, 0, 1.0), (1, 1, np.sqrt(2)), (1, -1, np.sqrt(2))):
        a = s[max(0, -dy) : s.shape[0] - max(0, dy), max(0, -dx) : s.shape[1] - max(0, dx)]
        b = s[max(0, dy) :, max(0, dx) :][: a.shape[0], : a.shape[1]] if dx >= 0 else s[dy:, : s.shape[1] + dx][: a.shape[0], : a.shape[1]]
        length += w * (a & b).sum()
    return (ink & region).sum() / max(length, 1)


@pytest.mark.parametrize("width", [1.5, 2.0, 3.0])
def test_stroke_width_is_constant_from_centre_to_silhouette(gl, width):
    ink, obj = _render(width)
    ys, xs = np.nonzero(obj)
    cy, cx = ys.mean(), xs.mean()
    radius = np.sqrt(obj.sum() / np.pi)
    yy, xx = np.mgrid[: SIZE[1], : SIZE[0]]
    r = np.hypot(yy - cy, xx - cx)
    centre = r < 0.5 * radius
    rim = (r > 0.9 * radius) & (r < radius - 1) & (np.abs(yy - cy) < 0.4 * radius)
    assert abs(_stroke_width(ink, centre) - width) <= 0.5
    # near the silhouette the lines are short (they end at it), which biases the
    # skeleton measure; there the lines run horizontally, so measure their vertical
    # extent: ink runs down each column
    runs = []
    for x in np.flatnonzero(rim.any(axis=0)):
        col = ink[:, x] & rim[:, x]
        d = np.diff(np.concatenate([[0], col.astype(int), [0]]))
        starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
        for s0, e0 in zip(starts, ends):
            if rim[s0 - 1, x] and rim[e0, x]:  # runs not cut by the region's edge
                runs.append(e0 - s0)
    assert len(runs) > 20
    assert abs(np.mean(runs) - width) <= 0.5


@pytest.mark.parametrize("zoom", [0.5, 2.0, 4.0])
@pytest.mark.parametrize("adapt", ["octaves", "continuous"])
def test_tone_inside_the_silhouette_is_zoom_stable(gl, zoom, adapt):
    """Coverage of the same stretch of surface at zoom 1 and at another zoom.

    Zooming in shows less of the sphere (its foreshortened rim leaves the frame), so
    the zoom-1 image is measured over the part the zoomed frame shows: the central
    1/zoom of the frame (zoom is a magnification about the centre)."""
    ink1, obj1 = _render(1.5, spacing=6.0, zoom=1.0, zoom_adapt=adapt)
    inkz, objz = _render(1.5, spacing=6.0, zoom=zoom, zoom_adapt=adapt)
    window = np.zeros_like(obj1)
    if zoom > 1:
        h, w = obj1.shape
        hh, hw = int(round(h / zoom / 2)), int(round(w / zoom / 2))
        window[h // 2 - hh : h // 2 + hh, w // 2 - hw : w // 2 + hw] = True
    else:
        window[:] = True
    c1 = ink1[obj1 & window].mean()
    cz = inkz[objz].mean()
    assert cz == pytest.approx(c1, rel=0.1)


def test_same_graph_same_pixels(gl):
    a, _ = _render(2.0, wobble=0.2)
    b, _ = _render(2.0, wobble=0.2)
    assert np.array_equal(a, b)


def test_ssao_guides_where_the_sphere_is_hatched(gl):
    """A ball in a bowl-like crease: occluded pixels get ink, lit ones none, and
    the coverage rises monotonically as the occlusion darkens.  (A line the occlusion
    selects may run on up to ``hysteresis`` above ``lit``: lit means above both.)"""
    sphere = testing.uv_sphere(40.0)
    floor = testing.quad(center=(0, 0, -40), normal=(0, 0, 1), half=120, object_id=2)
    cam = testing.camera([sphere.bounds, floor.bounds], SIZE, {"elevation": 25, "zoom": 1.6})
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[sphere, floor])["gbuffer"]
    ao = testing.run_node(SSAO({"radius": 25, "samples": 32, "rim": 0.0}), camera=cam, gbuffer=gb)["ao"]
    a = testing.read(ao)[..., 0] / 255.0
    node = HatchLayer({"spacing": 6, "width": 1.5, "directions": [(0, 0, 1), (1, 1, 0)], "lit": 0.85, "step": 0.2, "dark": 0.0})
    ink = testing.read(testing.run_node(node, camera=cam, gbuffer=gb, ao=ao)["ink"])[..., 0] > 0
    obj = testing.read(gb.position)[..., 3] > 0
    lit = obj & (a >= 0.85 + node.params.hysteresis)
    assert lit.sum() > 1000 and not ink[lit].any()
    bins = [(0.85, 0.7), (0.7, 0.5), (0.5, 0.0)]
    cov = [ink[obj & (a < hi) & (a >= lo)].mean() for hi, lo in bins]
    assert cov[0] < cov[1] < cov[2] + 1e-9
