"""Stipples from recursive Wang tiles (paper §3.3, Kopf et al. 2006): only on their
plane's gray matter, zoom-coherent, even in tone, blue noise, deterministic."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial import cKDTree

from inkgraph import ParamError, testing
from inkgraph.nodes import CuttingPlanes, Stipple, wang_tiles
from inkgraph.nodes.stipple import stipple_points
from inkgraph.nodes.plane_mask import WHITE, gray_code
from inkgraph.ports import PlanesData

SIZE = (160, 160)
BOUNDS = [np.array([[-60.0, -60, -60], [60, 60, 60]])]
GRAY0, GRAY1 = gray_code(0), gray_code(1)


def planes(n=1) -> PlanesData:
    pl = [{"point": [0, 0, 0], "normal": [-1, 0, 0]}, {"point": [0, 0, 10], "normal": [0, 0, 1]}][:n]
    return CuttingPlanes({"planes": pl}).run(None)["planes"]


def render(zoom=1.0, tone=0.2, dot_size=2.0, mask=None, n_planes=1, seed=1, pixel_scale=1.0, size=SIZE):
    cam = testing.camera(BOUNDS, size, {"zoom": zoom}, pixel_scale)
    if mask is None:
        mask = np.full(size[::-1], GRAY0, np.uint8)
    m = testing.texture(mask)
    m.camera = cam
    node = Stipple({"tone": tone, "dot_size": dot_size, "seed": seed})
    ink = testing.read(testing.run_node(node, camera=cam, planes=planes(n_planes), mask=m)["ink"])[..., 0]
    return ink.astype(np.float64) / 255.0, cam


def dots(ink: np.ndarray) -> np.ndarray:
    """Centres (x, y in pixels, top row first) of the dots of an ink image."""
    lab, n = ndimage.label(ink > 0.5)
    c = ndimage.center_of_mass(ink, lab, range(1, n + 1))
    return np.array([(x + 0.5, y + 0.5) for y, x in c]).reshape(-1, 2)


def test_no_stipple_outside_its_planes_gray_matter(gl):
    h, w = SIZE[::-1]
    yy, xx = np.mgrid[0:h, 0:w]
    r = np.hypot(xx - w / 2, yy - h / 2)
    mask = np.zeros((h, w), np.uint8)
    mask[r < 70] = WHITE
    mask[(r < 70) & (xx < w / 2)] = GRAY0
    mask[(r < 70) & (xx >= w / 2) & (yy < h / 2)] = GRAY1
    ink, _ = render(mask=mask, n_planes=2)
    assert ink[mask == GRAY0].mean() > 0.1 and ink[mask == GRAY1].mean() > 0.1
    assert ink[(mask != GRAY0) & (mask != GRAY1)].max() == 0      # white matter and the rest stay white
    one, _ = render(mask=mask, n_planes=1)
    assert one[mask == GRAY0].mean() > 0.1
    assert one[mask != GRAY0].max() == 0                          # plane 0's dots never land on plane 1


def test_zoom_coherence(gl):
    """Dots of zoom 1 stay where they are at zoom 2; new ones come in between."""
    one, _ = render(zoom=1.0, tone=0.15, dot_size=3.0)
    two, _ = render(zoom=2.0, tone=0.15, dot_size=3.0)
    d1, d2 = dots(one), dots(two)
    centre = np.array(SIZE) / 2.0
    mapped = centre + 2.0 * (d1 - centre)
    inside = np.all((mapped > 3) & (mapped < np.array(SIZE) - 3), axis=1)
    assert inside.sum() > 50
    dist, _ = cKDTree(d2).query(mapped[inside])
    assert (dist <= 1.5).mean() >= 0.95
    assert len(d2) > 3 * inside.sum()                             # ... and many were added


@pytest.mark.parametrize("zoom", [0.5, 1.0, 2.0, 4.0])
@pytest.mark.parametrize("tone", [0.12, 0.3])
def test_tone_stays_at_the_target_at_every_zoom(gl, zoom, tone):
    ink, _ = render(zoom=zoom, tone=tone)
    assert ink.mean() == pytest.approx(tone, rel=0.10)


def test_dot_size_scales_with_the_pixel_scale(gl):
    """Supersampling 2: dots twice as wide, a quarter as many per pixel, the same tone."""
    a, _ = render(dot_size=3.0, tone=0.15)
    b, _ = render(dot_size=3.0, tone=0.15, pixel_scale=2.0, size=(320, 320))
    na, nb = len(dots(a)) / a.size, len(dots(b)) / b.size
    assert nb == pytest.approx(na / 4, rel=0.15)
    assert b.mean() == pytest.approx(a.mean(), rel=0.1)
    lab, n = ndimage.label(b > 0.5)
    area = np.bincount(lab.ravel())[1:]
    assert np.median(area) == pytest.approx(np.pi * 3.0**2, rel=0.25)


def _radial_spectrum(p: np.ndarray, side: float, k_max: int = 48) -> np.ndarray:
    """Radially averaged periodogram |sum exp(-2 pi i k.p / side)|^2 / n, rings k = 0..k_max-1."""
    k = np.arange(-k_max, k_max + 1)
    ex = np.exp(-2j * np.pi * np.outer(k, p[:, 0]) / side)     # separable in x and y
    ey = np.exp(-2j * np.pi * np.outer(k, p[:, 1]) / side)
    power = (np.abs(ey @ ex.T) ** 2 / len(p)).ravel()           # [ky, kx]
    ky, kx = np.meshgrid(k, k, indexing="ij")
    ring = np.hypot(kx.ravel(), ky.ravel()).round().astype(int)
    return (np.bincount(ring, power) / np.bincount(ring))[:k_max]


def _blue_noise(p: np.ndarray, side: float):
    nn = cKDTree(p).query(p, k=2)[0][:, 1]
    assert nn.min() >= 0.5 * nn.mean()
    spec = _radial_spectrum(p, side)
    peak = int(np.argmax(spec[1:])) + 1
    uniform = _radial_spectrum(np.random.default_rng(0).uniform(0, side, p.shape), side)
    assert peak > 3
    assert spec[1:peak].sum() < uniform[1:peak].sum()             # the criterion ...
    low = slice(1, max(2, peak // 2))
    assert spec[low].mean() < 0.5 * uniform[low].mean()            # ... and low frequencies well below


def test_drawn_stipples_are_blue_noise(gl):
    cam = testing.camera(BOUNDS, (240, 240), {"zoom": 1.0})
    pts = stipple_points(cam, planes(), tone=0.2, dot_size=2.5, seed=1)[0]
    _blue_noise(pts[np.all((pts >= 0) & (pts < 240), axis=1)], 240.0)
    pts = stipple_points(cam, planes(), tone=0.15, dot_size=3.0, seed=1)[0]
    pts = pts[np.all((pts >= 0) & (pts < 240), axis=1)]
    ink, _ = render(tone=0.15, dot_size=3.0, size=(240, 240))
    drawn = dots(ink)
    assert len(drawn) == pytest.approx(len(pts), rel=0.05)       # the image shows these points


@pytest.mark.parametrize("tau", [0.4, 1.0, 3.0, 10.0, 40.0])
def test_the_point_set_is_blue_noise_on_every_level(tau):
    ts = wang_tiles.tile_set(1)
    side = float(np.sqrt(1500 / (wang_tiles.N_POINTS * tau * 0.6)))
    p, t = wang_tiles.select_points(ts, (0.3, 0.2, 0.3 + side, 0.2 + side), tau, salt=5)
    assert len(p) > 800 and t.max() <= tau * (1 + 1e-6)
    _blue_noise(p - (0.3, 0.2), side)


def test_more_density_only_adds_points():
    ts = wang_tiles.tile_set(1)
    rect = (-0.7, 0.4, 0.9, 1.6)
    prev = None
    for tau in (0.3, 0.9, 2.5, 6.0, 20.0):
        p, _ = wang_tiles.select_points(ts, rect, tau, salt=9)
        here = {tuple(x) for x in np.round(p, 9)}
        if prev is not None:
            assert prev <= here
        prev = here


def test_points_do_not_depend_on_the_view():
    ts = wang_tiles.tile_set(1)
    small, _ = wang_tiles.select_points(ts, (0.2, 0.2, 0.8, 0.8), 5.0, salt=2)
    big, _ = wang_tiles.select_points(ts, (-2.0, -2.0, 3.0, 3.0), 5.0, salt=2)
    inside = np.all((big >= 0.2) & (big < 0.8), axis=1)
    assert {tuple(x) for x in np.round(small, 9)} == {tuple(x) for x in np.round(big[inside], 9)}


def test_wang_tilings_match_along_every_edge():
    ts = wang_tiles.tile_set(1)
    i, j = np.meshgrid(np.arange(-8, 8), np.arange(-8, 8), indexing="ij")
    for level in (0, 1, 3):
        types = ts.tile_types(i.ravel(), j.ravel(), level, salt=4).reshape(i.shape)
        n, e, s, w = (ts.colours[types][..., k] for k in range(4))
        assert (e[:-1, :] == w[1:, :]).all()       # left tile's east edge = right tile's west edge
        assert (n[:, :-1] == s[:, 1:]).all()       # lower tile's north edge = upper tile's south edge
        assert len(np.unique(types)) > 8           # not one tile over and over


def test_tile_set_is_built_deterministically_and_cached(tmp_path, monkeypatch):
    a = wang_tiles.build_tile_set(3)
    b = wang_tiles.build_tile_set(3)
    for name in ("points", "t", "children", "table_tau", "table_density"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True)
    assert not np.array_equal(a.points, wang_tiles.tile_set(1).points)     # another seed, other tiles
    monkeypatch.setenv("INKGRAPH_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(wang_tiles, "_MEMORY", {})
    wang_tiles._save(a, tmp_path / f"wang_tiles_{wang_tiles._build_key()}_seed3.npz")
    loaded = wang_tiles.tile_set(3)                                         # from the disk cache
    assert np.array_equal(loaded.points, a.points) and np.array_equal(loaded.t, a.t, equal_nan=True)
    assert wang_tiles.tile_set(3) is loaded                                 # then from memory


def test_same_graph_and_view_give_the_same_stipples(gl):
    a, _ = render(zoom=1.7, tone=0.25)
    b, _ = render(zoom=1.7, tone=0.25)
    assert np.array_equal(a, b) and a.sum() > 0
    c, _ = render(zoom=1.7, tone=0.25, seed=2)
    assert not np.array_equal(a, c)


def test_impossible_dot_counts_are_refused():
    cam = testing.camera(BOUNDS, (2000, 2000), {"zoom": 1.0})
    with pytest.raises(ParamError, match=r"tone 0.6 with dot_size 0.5 needs about \d+ dots on a 2000x2000 frame"):
        stipple_points(cam, planes(), tone=0.6, dot_size=0.5, seed=1)


def test_culling_by_the_mask_changes_no_dot(gl):
    w, h = size = (320, 240)
    yy, xx = np.mgrid[0:h, 0:w]
    mask = np.zeros((h, w), np.uint8)
    mask[(np.hypot(xx - 80, yy - 90) < 30) | ((xx > 290) & (yy > 210))] = GRAY0
    for zoom, most in ((0.7, 1.0), (6.0, 0.7)):          # zoomed out the tiles are too big to skip any
        cam = testing.camera(BOUNDS, size, {"zoom": zoom})
        all_pts = stipple_points(cam, planes(), 0.2, 1.5, 1)[0]
        culled = stipple_points(cam, planes(), 0.2, 1.5, 1, mask[::-1])[0]
        assert len(culled) <= most * len(all_pts)
        m = testing.texture(mask)
        m.camera = cam
        runs = [testing.read(testing.run_node(Stipple({"cull": c, "dot_size": 1.5}), camera=cam, planes=planes(), mask=m)["ink"]) for c in (False, True)]
        assert runs[0].any() and np.array_equal(runs[0], runs[1])


def test_a_tile_of_the_frame_gets_the_same_dots():
    from inkgraph.camera import make_camera
    from inkgraph.view import View

    view = View(zoom=2.0, azimuth=20, elevation=10)
    full = make_camera(view, BOUNDS, (200, 160))
    x, y, w, h = 120, 30, 60, 50                      # pixels, origin top left
    part = make_camera(view, BOUNDS, (200, 160), tile=(x, y, w, h))
    a = stipple_points(full, planes(), 0.2, 2.0, 1)[0]
    b = stipple_points(part, planes(), 0.2, 2.0, 1)[0]
    origin = np.array([x, 160 - y - h])                # the tile's lower left corner, GL pixels
    inside = np.all((a >= origin) & (a < origin + (w, h)), axis=1)
    b_in = b[np.all((b >= 0) & (b < (w, h)), axis=1)]
    assert inside.sum() > 20
    assert len(b_in) == inside.sum()
    d, _ = cKDTree(a[inside] - origin).query(b_in)
    assert d.max() < 1e-6


# ------------------------------------------------------------- plane anchoring
def _view_camera(size=(200, 200), **view):
    from inkgraph.camera import make_camera
    from inkgraph.view import View

    return make_camera(View(**view), BOUNDS, size)


def _on_plane(cam, xy, point, normal):
    """The points of the plane ``(point, normal)`` that framebuffer pixels ``xy`` (GL) show."""
    w, h = cam.size
    inv = np.linalg.inv(cam.proj @ cam.view)
    ndc = np.column_stack([xy[:, 0] / w * 2 - 1, xy[:, 1] / h * 2 - 1])
    ends = [np.column_stack([ndc, np.full(len(xy), z), np.ones(len(xy))]) @ inv.T for z in (-1.0, 1.0)]
    a, b = (e[:, :3] / e[:, 3:] for e in ends)
    t = ((point - a) @ normal) / ((b - a) @ normal)
    return a + (b - a) * t[:, None]


@pytest.mark.parametrize("azimuth,elevation,zoom", [(20, 10, 1.0), (-15, 20, 2.0), (5, -10, 1.5)])
def test_plane_anchored_dots_move_with_the_plane(azimuth, elevation, zoom):
    """After a 5 degree orbit, the dots are where the plane's motion (the cameras' own
    projections) carries them; screen anchoring slides them over the plane."""
    from inkgraph.nodes.stipple import project

    point, normal = (np.asarray(x, float) for x in planes().planes[0])
    a = _view_camera(azimuth=azimuth, elevation=elevation, zoom=zoom)
    b = _view_camera(azimuth=azimuth + 5, elevation=elevation, zoom=zoom)
    for anchoring, least, most in (("plane", 0.95, 1.0), ("screen", 0.0, 0.8)):
        pa = stipple_points(a, planes(), 0.2, 2.0, 1, anchoring=anchoring)[0]
        pb = stipple_points(b, planes(), 0.2, 2.0, 1, anchoring=anchoring)[0]
        carried, _ = project(b, _on_plane(a, pa, point, normal))
        inside = np.all((carried > 2) & (carried < 198), axis=1)
        assert inside.sum() > 1000
        d, _ = cKDTree(pb).query(carried[inside])
        assert least <= (d <= 1.0).mean() <= most, anchoring


@pytest.mark.parametrize("azimuth,elevation", [(0, 0), (25, 15), (-30, 5)])
@pytest.mark.parametrize("zoom", [1.0, 2.0, 4.0])
def test_plane_anchored_tone_stays_at_the_target(gl, azimuth, elevation, zoom):
    """The density follows the plane's foreshortening: the same ink on screen."""
    cam = _view_camera((160, 160), azimuth=azimuth, elevation=elevation, zoom=zoom)
    m = testing.texture(np.full((160, 160), GRAY0, np.uint8))
    m.camera = cam
    for tone in (0.12, 0.3):
        node = Stipple({"tone": tone, "dot_size": 2.0, "anchoring": "plane"})
        ink = testing.read(testing.run_node(node, camera=cam, planes=planes(), mask=m)["ink"])[..., 0] / 255.0
        assert ink.mean() == pytest.approx(tone, rel=0.10)


def test_plane_anchored_zoom_coherence():
    one = stipple_points(_view_camera((160, 160), azimuth=20, elevation=10, zoom=1.0), planes(), 0.15, 3.0, 1, anchoring="plane")[0]
    two = stipple_points(_view_camera((160, 160), azimuth=20, elevation=10, zoom=2.0), planes(), 0.15, 3.0, 1, anchoring="plane")[0]
    centre = np.array([80.0, 80.0])
    mapped = centre + 2.0 * (one - centre)
    inside = np.all((mapped > 3) & (mapped < 157), axis=1)
    assert inside.sum() > 50
    dist, _ = cKDTree(two).query(mapped[inside])
    assert (dist <= 1.0).mean() >= 0.95
    assert len(two) > 3 * inside.sum()


def test_plane_anchored_stipples_are_blue_noise_on_screen():
    cam = _view_camera((240, 240), azimuth=20, elevation=10, zoom=1.5)
    pts = stipple_points(cam, planes(), tone=0.2, dot_size=2.5, seed=1, anchoring="plane")[0]
    _blue_noise(pts[np.all((pts >= 0) & (pts < 240), axis=1)], 240.0)


def test_plane_anchored_tiles_and_culling_change_no_dot():
    from inkgraph.camera import make_camera
    from inkgraph.view import View

    view = View(zoom=2.0, azimuth=20, elevation=10)
    full = make_camera(view, BOUNDS, (200, 160))
    x, y, w, h = 120, 30, 60, 50
    part = make_camera(view, BOUNDS, (200, 160), tile=(x, y, w, h))
    a = stipple_points(full, planes(), 0.2, 2.0, 1, anchoring="plane")[0]
    b = stipple_points(part, planes(), 0.2, 2.0, 1, anchoring="plane")[0]
    origin = np.array([x, 160 - y - h])
    inside = np.all((a >= origin) & (a < origin + (w, h)), axis=1)
    b_in = b[np.all((b >= 0) & (b < (w, h)), axis=1)]
    assert inside.sum() > 20 and len(b_in) == inside.sum()
    assert cKDTree(a[inside] - origin).query(b_in)[0].max() < 1e-6
    # culling by a mask (bottom row first) keeps exactly the dots that land on it
    mask = np.zeros((160, 200), np.uint8)
    mask[20:70, 30:90] = GRAY0
    culled = stipple_points(full, planes(), 0.2, 2.0, 1, mask, anchoring="plane")[0]
    on = (a[:, 0] >= 30) & (a[:, 0] < 90) & (a[:, 1] >= 20) & (a[:, 1] < 70)
    assert on.sum() > 20 and len(culled) < len(a)
    assert cKDTree(culled).query(a[on])[0].max() < 1e-6


def test_a_turntable_anchors_the_stipples_on_their_planes():
    from inkgraph.animate import turntable_sets
    from inkgraph.graphfile import load_graph
    from inkgraph.resources import presets_root

    g = load_graph(str(presets_root() / "fig01_in_situ.json"))
    assert turntable_sets(g) == ['stipple.anchoring="plane"']
    g.nodes["stipple"].params["anchoring"] = "screen"          # the graph's own choice stays
    assert turntable_sets(g) == []
    assert turntable_sets(load_graph(str(presets_root() / "hatched_brain.json"))) == []


def test_plane_anchored_dots_of_both_eyes_lie_on_the_plane():
    """Stereo: each dot of the left eye's image is the same point of the plane in the
    right eye's (so the dots are seen on the plane, in depth); with screen anchoring
    both eyes share one screen-parallel pattern that the plane's tilt does not follow."""
    from inkgraph.camera import make_camera
    from inkgraph.nodes.stipple import project
    from inkgraph.view import View

    point, normal = (np.asarray(x, float) for x in planes().planes[0])
    view = View(zoom=1.5, azimuth=35, elevation=10)
    left, right = (make_camera(view, BOUNDS, (200, 200), eye=e) for e in (-1, 1))
    share = {}
    for anchoring in ("plane", "screen"):
        pl = stipple_points(left, planes(), 0.2, 2.0, 1, anchoring=anchoring)[0]
        pr = stipple_points(right, planes(), 0.2, 2.0, 1, anchoring=anchoring)[0]
        carried, _ = project(right, _on_plane(left, pl, point, normal))
        inside = np.all((carried > 2) & (carried < 198), axis=1)
        share[anchoring] = (cKDTree(pr).query(carried[inside])[0] <= 1.0).mean()
    assert share["plane"] >= 0.95 and share["screen"] < 0.8, share


# ------------------------------------------------------ the cached selection
def _where_disc(cx, cy, rad):
    """A `select_points` ``where``: rectangles that come within ``rad`` of ``(cx, cy)``."""
    def where(x0, y0, x1, y1):
        dx = np.maximum(np.maximum(x0 - cx, cx - x1), 0.0)
        dy = np.maximum(np.maximum(y0 - cy, cy - y1), 0.0)
        return np.hypot(dx, dy) < rad
    return where


@pytest.mark.parametrize("rect,tau", [((-0.9, -0.7, 0.87, 0.94), 44.1), ((1.3, -2.4, 2.1, -1.7), 7.3),
                                      ((-3.2, 0.6, -1.1, 2.9), 0.8), ((0.2, 0.2, 0.55, 0.5), 150.0)])
def test_the_cached_selection_gives_the_points_of_select_points(monkeypatch, rect, tau):
    """Chunks of the plane selected once and cut to the view: the same points, in the
    same order, with the same density times; a bucket caps each chunk above tau."""
    from inkgraph.derived import DerivedCache

    monkeypatch.setattr(wang_tiles, "MAX_MISSES", 1000)   # every chunk at once
    ts = wang_tiles.tile_set(1)
    cache = DerivedCache()
    p, t = wang_tiles.select_points(ts, rect, tau, salt=11)
    q, u = wang_tiles.select_points_cached(ts, rect, tau, salt=11, cache=cache)
    assert len(p) > 50 and len(cache) > 0
    assert np.array_equal(p, q) and np.array_equal(t, u)
    # a lower density in the same bucket takes the same chunks and cuts them further
    misses = cache.misses
    p, t = wang_tiles.select_points(ts, rect, tau * 0.97, salt=11)
    q, u = wang_tiles.select_points_cached(ts, rect, tau * 0.97, salt=11, cache=cache)
    assert cache.misses == misses and np.array_equal(p, q) and np.array_equal(t, u)


@pytest.mark.parametrize("rect,tau", [((-0.9, -0.7, 0.87, 0.94), 44.1), ((1.3, -2.4, 2.1, -1.7), 9.0)])
def test_chunks_of_a_higher_bucket_serve_a_lower_one_with_its_own_points(monkeypatch, rect, tau):
    """An orbit's density moves down through the buckets and up again: the chunks a
    denser view made give a sparser one exactly select_points' points, selecting nothing."""
    from inkgraph.derived import DerivedCache

    monkeypatch.setattr(wang_tiles, "MAX_MISSES", 1000)
    ts = wang_tiles.tile_set(1)
    denser = tau * 2 ** (2 / wang_tiles.TAU_STEPS)          # two buckets up, chunks of the same side

    def side(t):
        return round(0.5 * math.log2(wang_tiles.CHUNK_POINTS / (wang_tiles.N_POINTS * t)))
    assert side(tau) == side(denser)
    cache = DerivedCache()
    wang_tiles.select_points_cached(ts, rect, denser, salt=11, cache=cache)
    misses, entries = cache.misses, len(cache)
    q, u = wang_tiles.select_points_cached(ts, rect, tau, salt=11, cache=cache)
    assert cache.misses == misses and len(cache) == entries        # nothing selected
    p, t = wang_tiles.select_points(ts, rect, tau, salt=11)
    assert len(p) > 50 and np.array_equal(p, q) and np.array_equal(t, u)
    # without them the sparser view would have selected chunks of its own
    fresh = DerivedCache()
    wang_tiles.select_points_cached(ts, rect, tau, salt=11, cache=fresh)
    assert fresh.misses > 0
    # and a denser view than any cached one is not served by sparser chunks
    wang_tiles.select_points_cached(ts, rect, denser * 2 ** (1 / wang_tiles.TAU_STEPS), salt=11, cache=cache)
    assert cache.misses > misses


def test_the_cached_selection_keeps_the_points_where_the_mask_wants_them(monkeypatch):
    """With ``where``, every point near where it says yes is select_points' own."""
    from inkgraph.derived import DerivedCache

    monkeypatch.setattr(wang_tiles, "MAX_MISSES", 1000)
    ts = wang_tiles.tile_set(1)
    rect, where = (-3.0, -3.0, 3.0, 3.0), _where_disc(0.1, 0.2, 0.25)
    cache = DerivedCache()
    p, _ = wang_tiles.select_points(ts, rect, 30.0, salt=3, where=where)
    q, _ = wang_tiles.select_points_cached(ts, rect, 30.0, salt=3, where=where, cache=cache)
    e = 0.02
    near = lambda a: a[where(a[:, 0] - e, a[:, 1] - e, a[:, 0] + e, a[:, 1] + e)]  # noqa: E731
    assert len(near(p)) > 500 and np.array_equal(near(p), near(q))
    assert 0 < len(cache) <= 16                     # of 36 chunks of one tile: those far from the disc are never selected


def test_an_orbit_selects_no_tile_again(gl, monkeypatch):
    """Screen anchoring: the anchor slides as the view turns; the chunks stay."""
    from inkgraph.derived import derived_cache

    monkeypatch.setattr(wang_tiles, "MAX_MISSES", 1000)
    cache = derived_cache()
    cache.drop(wang_tiles.tile_set(1))
    first = stipple_points(_view_camera((200, 200), azimuth=20, elevation=10, zoom=1.5), planes(), 0.2, 2.0, 1)[0]
    misses, entries = cache.misses, len(cache)
    for az in (20.5, 21.0, 21.5):
        cam = _view_camera((200, 200), azimuth=az, elevation=10, zoom=1.5)
        got = stipple_points(cam, planes(), 0.2, 2.0, 1)[0]
        assert cache.misses == misses and len(cache) == entries
        assert np.array_equal(got, stipple_points(cam, planes(), 0.2, 2.0, 1, cached=False)[0])
    assert len(first) > 1000


def test_the_cached_chunks_stay_within_the_caches_budget(monkeypatch):
    """Chunks count by their arrays' bytes; past the budget the oldest go, and a chunk
    selected again after it went is the same."""
    from inkgraph.derived import DerivedCache, nbytes_of

    monkeypatch.setattr(wang_tiles, "MAX_MISSES", 1000)
    ts = wang_tiles.tile_set(1)
    probe = DerivedCache()
    rect = (0.0, 0.0, 0.9, 0.9)
    wang_tiles.select_points_cached(ts, rect, 40.0, salt=5, cache=probe)
    assert len(probe) == 1
    one = probe.nbytes
    chunk = next(iter(probe._entries.values()))[0]
    assert one == nbytes_of(chunk) > 6000 * 40           # positions, times and tiles of ~6000 points
    cache = DerivedCache(budget=int(2.5 * one))
    want = wang_tiles.select_points(ts, rect, 40.0, salt=5)
    for x in range(6):                                   # a pan over six chunks
        wang_tiles.select_points_cached(ts, (x + 0.05, 0.05, x + 0.9, 0.9), 40.0, salt=5, cache=cache)
        assert cache.nbytes <= cache.budget
    assert len(cache) == 2 and cache.evictions == 4
    again = wang_tiles.select_points_cached(ts, rect, 40.0, salt=5, cache=cache)
    assert np.array_equal(again[0], want[0]) and np.array_equal(again[1], want[1])


@pytest.mark.parametrize("azimuth,elevation,zoom", [(20, 10, 1.0), (-35, 25, 2.5)])
def test_plane_anchored_dots_from_the_chunks_are_the_same(monkeypatch, azimuth, elevation, zoom):
    """Plane anchoring selects in the plane's own coordinates: the chunks are the same
    for every view, and the dots are those of select_points."""
    from inkgraph.derived import derived_cache

    monkeypatch.setattr(wang_tiles, "MAX_MISSES", 1000)
    cam = _view_camera((200, 180), azimuth=azimuth, elevation=elevation, zoom=zoom)
    hits = derived_cache().hits
    a = stipple_points(cam, planes(2), 0.2, 2.0, 1, anchoring="plane", cached=True)
    b = stipple_points(cam, planes(2), 0.2, 2.0, 1, anchoring="plane", cached=False)
    assert sum(len(x) for x in a) > 1000
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    stipple_points(cam, planes(2), 0.2, 2.0, 1, anchoring="plane", cached=True)
    assert derived_cache().hits > hits


def test_a_view_over_too_many_chunks_is_selected_directly(monkeypatch):
    from inkgraph.derived import DerivedCache

    ts = wang_tiles.tile_set(1)
    rect = (-0.8, -0.3, 1.4, 0.8)                        # 3x2 chunks of one tile at tau 40
    monkeypatch.setattr(wang_tiles, "MAX_MISSES", 1000)
    monkeypatch.setattr(wang_tiles, "MAX_CHUNKS", 5)
    cache = DerivedCache()
    got = wang_tiles.select_points_cached(ts, rect, 40.0, salt=8, cache=cache)
    assert len(cache) == 0 and np.array_equal(got[0], wang_tiles.select_points(ts, rect, 40.0, salt=8)[0])
    monkeypatch.setattr(wang_tiles, "MAX_CHUNKS", 6)
    wang_tiles.select_points_cached(ts, rect, 40.0, salt=8, cache=cache)
    assert len(cache) == 6


def test_a_cold_view_is_selected_directly_then_its_chunks_at_once(monkeypatch):
    """Too many chunks missing: the first frame is selected as before (no chunk); the
    next at the same density selects them all, the ones after take them from the cache;
    a zoom through the buckets selects none."""
    from inkgraph.derived import DerivedCache

    monkeypatch.setattr(wang_tiles, "_LAST_CAP", wang_tiles.OrderedDict())
    ts, cache = wang_tiles.tile_set(1), DerivedCache()
    rect = (-0.8, -0.3, 1.4, 0.8)                         # 6 chunks of one tile at tau 40
    want = wang_tiles.select_points(ts, rect, 40.0, salt=21)
    sizes = []
    for _ in range(4):
        got = wang_tiles.select_points_cached(ts, rect, 40.0, salt=21, cache=cache)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
        sizes.append(len(cache))
    assert sizes == [0, 6, 6, 6]
    misses = cache.misses
    wang_tiles.select_points_cached(ts, rect, 40.0, salt=21, cache=cache)
    assert cache.misses == misses
    zoom = DerivedCache()
    for tau in (50.0, 60.0, 72.0, 85.0):                  # a new bucket every call
        got = wang_tiles.select_points_cached(ts, rect, tau, salt=22, cache=zoom)
        assert np.array_equal(got[0], wang_tiles.select_points(ts, rect, tau, salt=22)[0])
    assert len(zoom) == 0


def test_dots_that_cover_none_of_their_planes_pixels_are_not_drawn(gl):
    """Culling by the mask reads it back; then only the dots whose point covers a pixel
    of their plane are drawn: far fewer, and the image is the same to the pixel."""
    w, h = size = (200, 160)
    yy, xx = np.mgrid[0:h, 0:w]
    mask = np.zeros((h, w), np.uint8)
    mask[np.hypot(xx - 60, yy - 70) < 12] = GRAY0
    mask[(xx > 150) & (yy > 40) & (yy < 44)] = GRAY0      # a 4-px band: dots beside it only touch it
    cam = testing.camera(BOUNDS, size, {"zoom": 1.0})
    m = testing.texture(mask)
    m.camera = cam
    images, runs = [], []
    for cull in (False, True):
        node = Stipple({"cull": cull, "dot_size": 2.0})
        images.append(testing.read(testing.run_node(node, camera=cam, planes=planes(), mask=m)["ink"]))
        runs.append(node.last_run)
    assert images[0].any() and np.array_equal(images[0], images[1])
    assert runs[0]["dots"] == runs[0]["selected"]          # no mask read back: every dot selected is drawn
    assert 0 < runs[1]["dots"] < 0.25 * runs[1]["selected"]


@pytest.mark.parametrize("preset,size", [("fig01_in_situ", (187, 178)), ("fig07_stipple_gray_matter", (180, 180))])
def test_final_images_do_not_change_with_the_cached_selection(gl, monkeypatch, preset, size):
    """fig. 1 and fig. 7, drag frames first (they fill the cache), then settled frames:
    pixel for pixel the images of `select_points` run for every frame."""
    import inkgraph
    from inkgraph.derived import derived_cache
    from inkgraph.executor import Executor, FrameRequest
    from inkgraph.nodes import stipple
    from inkgraph.resources import presets_root

    monkeypatch.setattr(wang_tiles, "MAX_MISSES", 1000)   # the settled frames from chunks too
    g = inkgraph.load(presets_root() / f"{preset}.json")
    base = g.view.model_dump()
    views = [inkgraph.View(**{**base, "azimuth": base["azimuth"] + d}) for d in (0.0, 4.0)]
    ssaa, dpi = g.settings.ssaa, g.settings.dpi * size[0] / g.settings.size[0]
    images = {}
    for cached in (False, True):
        monkeypatch.setattr(stipple, "CACHE_SELECTION", cached)
        derived_cache().drop(wang_tiles.tile_set(1))
        ex = Executor(g)
        try:
            if cached:
                for d in (1.0, 2.0, 3.0):
                    v = inkgraph.View(**{**base, "azimuth": base["azimuth"] + d})
                    ex.render(FrameRequest(size, v, 1, dpi / 2**0.5, preview=True))
                hits = derived_cache().hits
            images[cached] = [ex.render_array(FrameRequest(size, v, ssaa, dpi)) for v in views]
            assert ex.node("stipple").last_run["dots"] > 200
        finally:
            ex.release()
    assert derived_cache().hits > hits                   # the settled frames took chunks from the cache
    for old, new in zip(images[False], images[True]):
        assert np.array_equal(old, new)
