"""PlaneSlice (paper §5, the experts' MRI slices on the cutting planes): the gray values
against a CPU resampling of the volume at each pixel's plane point, any voxel order and
grid, the stipple halftone's tone, the choice of planes, and its errors."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import map_coordinates

from inkgraph import testing
from inkgraph.errors import ParamError
from inkgraph.nodes import CuttingPlanes, PlaneMask, PlaneSlice
from inkgraph.nodes.plane_mask import WHITE, gray_code
from inkgraph.ports import VolumeData

from conftest import sphere_volume

SIZE = (128, 112)
VIEW = {"projection": "orthographic", "zoom": 2.2, "azimuth": 25, "elevation": 10}


@pytest.fixture
def ball():
    """The test ball as a T1-like volume (100 inside); the plane-node tests share it."""
    img = sphere_volume()
    t1 = VolumeData(np.asarray(img.dataobj, np.float32), img.affine, "ball")
    yield t1
    t1.release()


def planes(*pairs):
    return CuttingPlanes({"planes": [{"point": p, "normal": n} for p, n in pairs]}).run(None)["planes"]


def plane_points(camera, planes_data):
    """Per pixel (GL rows), the plane index and world point a person would name: the
    nearest plane point along the pixel's ray that no other plane cuts away."""
    w, h = camera.size
    inv = np.linalg.inv(camera.view_proj)
    X, Y = np.meshgrid((np.arange(w) + 0.5) / w * 2 - 1, (np.arange(h) + 0.5) / h * 2 - 1)

    def unproject(z):
        c = np.stack([X, Y, np.full_like(X, z), np.ones_like(X)], -1) @ inv.T
        return c[..., :3] / c[..., 3:]

    o = unproject(-1.0)
    d = unproject(1.0) - o
    eq = planes_data.equations().astype(float)
    best = np.full((h, w), np.inf)
    index = np.full((h, w), -1)
    world = np.zeros((h, w, 3))
    for k in range(len(eq)):
        s = (eq[k, 3] - o @ eq[k, :3]) / (d @ eq[k, :3])
        p = o + s[..., None] * d
        ok = (s > 0) & (s < best)
        for j in range(len(eq)):
            if j != k:
                ok &= p @ eq[j, :3] <= eq[j, 3]
        best = np.where(ok, s, best)
        index = np.where(ok, k, index)
        world = np.where(ok[..., None], p, world)
    return index, world


def sample(volume, world):
    """Trilinear samples of ``volume`` at world points ``(..., 3)``; NaN off the grid."""
    ijk = (world.reshape(-1, 3) - volume.affine[:3, 3]) @ np.linalg.inv(volume.affine[:3, :3]).T
    inside = np.all((ijk >= -0.5) & (ijk <= np.array(volume.array.shape) - 0.5), 1)
    v = map_coordinates(volume.array, ijk.T, order=1, mode="nearest")
    return np.where(inside, v, np.nan).reshape(world.shape[:-1])


def render(t1, shown, planes_data, view=VIEW, **params):
    camera = testing.camera([t1.bounds], SIZE, view)
    m = testing.run_node(PlaneMask({"threshold": 50.0}), camera=camera, planes=planes_data, volume=t1)
    out = testing.run_node(PlaneSlice(params), camera=camera, planes=planes_data, mask=m["mask"], volume=shown)
    gl_rows = lambda a: a[::-1]  # read back top row first; the CPU reference is in GL rows
    return (camera, gl_rows(testing.read(m["mask"])[..., 0]), gl_rows(testing.read(out["ink"])[..., 0]),
            gl_rows(testing.read(out["rest"])[..., 0]))


def gradient(t1, axis=1):
    """A volume on the ball's grid that rises along world ``axis`` from 0 to 100 across the ball."""
    n = t1.array.shape[0]
    ijk = np.mgrid[0:n, 0:n, 0:n].reshape(3, -1).T
    world = ijk @ t1.affine[:3, :3].T + t1.affine[:3, 3]
    v = np.clip((world[:, axis] + 28.0) / 56.0 * 100.0, 0, 100).reshape(n, n, n)
    return VolumeData(v.astype(np.float32), t1.affine, "gradient")


def test_gray_values_are_the_volume_resampled_at_each_pixels_plane_point(gl, ball):
    shown = gradient(ball)
    p = planes(((0.0, 0.0, 0.0), (-1.0, 0.0, 0.0)), ((0.0, 0.0, 6.0), (0.0, 0.0, 1.0)))
    view = {**VIEW, "azimuth": 30, "elevation": 35}
    camera, mask, ink, _ = render(ball, shown, p, view, level=50.0, window=100.0, strength=0.8)
    index, world = plane_points(camera, p)
    cut = mask > 0
    assert cut.mean() > 0.2 and set(np.unique(index[cut])) == {0, 1}   # both planes in view
    want = 0.8 * (1.0 - np.clip(sample(shown, world) / 100.0, 0, 1)) * 255.0
    err = np.abs(ink.astype(float) - want)[cut]
    assert np.mean(err <= 3.0) >= 0.97, np.percentile(err, [50, 90, 99])
    assert not ink[~cut].any()                      # nothing off the cut faces
    assert ink[cut].std() > 30                      # the gradient is there, not a flat tone


def test_window_level_and_invert(gl, ball):
    shown = gradient(ball)
    p = planes(((3.0, 0.0, 0.0), (-1.0, 0.0, 0.0)))
    camera, mask, narrow, _ = render(ball, shown, p, level=50.0, window=10.0, strength=1.0)
    cut = mask > 0
    # a 10-wide window about 50: values below 45 full ink, above 55 paper
    _, world = plane_points(camera, p)
    v = sample(shown, world)
    assert (narrow[cut & (v < 44)] == 255).all() and (narrow[cut & (v > 56)] == 0).all()
    _, _, inverted, _ = render(ball, shown, p, level=50.0, window=10.0, strength=1.0, invert=True)
    assert (inverted[cut & (v < 44)] == 0).all() and (inverted[cut & (v > 56)] == 255).all()
    # unset: the 1st to 99th percentile of the non-zero voxels
    lo, hi = np.percentile(shown.array[shown.array != 0], [1, 99])
    _, _, auto, _ = render(ball, shown, p, strength=1.0)
    _, _, manual, _ = render(ball, shown, p, level=(lo + hi) / 2, window=hi - lo, strength=1.0)
    assert np.abs(auto.astype(int) - manual.astype(int)).max() <= 1


@pytest.mark.parametrize("order", ["LPS", "LAS", "oblique"])
def test_any_voxel_order_or_grid_gives_the_same_slice(gl, ball, order):
    """The same image from the volume stored LPS, LAS, or resampled onto a rotated 3 mm grid."""
    shown = gradient(ball, axis=2)
    p = planes(((3.0, 0.0, 0.0), (-1.0, 0.0, 0.0)))
    _, mask, ras, _ = render(ball, shown, p, level=50.0, window=100.0, strength=1.0)
    a, aff = shown.array, shown.affine.copy()
    n = a.shape[0]
    if order in ("LPS", "LAS"):
        flips = [0, 1] if order == "LPS" else [0]
        data = np.flip(a, flips).copy()
        for ax in flips:   # index i' = n-1-i holds what i held
            aff[:3, 3] += aff[:3, ax] * (n - 1)
            aff[:3, ax] *= -1
        other = VolumeData(data, aff, order)
        tol, share = 1, 1.0
    else:
        # a different grid: 3 mm voxels rotated 30 degrees about z, the gradient written afresh
        c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) * 3.0
        m = 30
        aff = np.eye(4)
        aff[:3, :3] = rot
        aff[:3, 3] = -rot @ np.full(3, (m - 1) / 2)
        ijk = np.mgrid[0:m, 0:m, 0:m].reshape(3, -1).T
        z = (ijk @ rot.T + aff[:3, 3])[:, 2]
        other = VolumeData(np.clip((z + 28.0) / 56.0 * 100.0, 0, 100).reshape(m, m, m).astype(np.float32), aff, "oblique")
        tol, share = 3, 0.97                      # trilinear on another grid: a linear ramp, nearly exact
    _, _, same, _ = render(ball, other, p, level=50.0, window=100.0, strength=1.0)
    cut = mask > 0
    assert cut.mean() > 0.2
    assert np.mean(np.abs(same.astype(int) - ras.astype(int))[cut] <= tol) >= share
    other.release()


def test_a_blob_on_another_grid_lands_where_it_is_in_the_world(gl, ball):
    """A bright 6 mm blob at (3, 8, -5) mm, on an anisotropic 2 x 3 x 4 mm LPI grid: its
    ink (inverted window) sits at the pixels whose plane point is within the blob."""
    centre = np.array([3.0, 8.0, -5.0])
    aff = np.diag([-2.0, -3.0, -4.0, 1.0])
    aff[:3, 3] = [40.0, 45.0, 48.0]
    shape = (41, 31, 25)
    ijk = np.mgrid[0 : shape[0], 0 : shape[1], 0 : shape[2]].reshape(3, -1).T
    world = ijk @ aff[:3, :3].T + aff[:3, 3]
    blob = np.exp(-((world - centre) ** 2).sum(1) / (2 * 6.0**2)).reshape(shape).astype(np.float32) * 10.0
    stat = VolumeData(blob, aff, "blob")
    p = planes(((3.0, 0.0, 0.0), (-1.0, 0.0, 0.0)))
    camera, mask, ink, _ = render(ball, stat, p, level=5.0, window=2.0, strength=1.0, invert=True)
    _, w = plane_points(camera, p)
    r = np.linalg.norm(w - centre, axis=-1)
    cut = mask > 0
    inside, outside = cut & (r < 6.0 * np.sqrt(2 * np.log(10 / 6.0)) - 1.5), cut & (r > 6.0 * np.sqrt(2 * np.log(10 / 4.0)) + 1.5)
    assert inside.sum() > 30 and outside.sum() > 200
    assert (ink[inside] == 255).all() and (ink[outside] == 0).all()
    stat.release()


def test_nan_voxels_read_as_zero_not_spread(gl, ball):
    shown = gradient(ball)
    holed = shown.array.copy()
    holed[25, 20, 20] = np.nan
    nan = VolumeData(holed, shown.affine, "nan")
    zero = VolumeData(np.nan_to_num(holed), shown.affine, "zero")
    p = planes(((3.0, 0.0, 0.0), (-1.0, 0.0, 0.0)))
    _, mask, a, _ = render(ball, nan, p, level=50.0, window=100.0)
    _, _, b, _ = render(ball, zero, p, level=50.0, window=100.0)
    assert (a == b).all() and a[mask > 0].any()
    nan.release()
    zero.release()


def test_stipple_halftone_follows_the_tone(gl, ball):
    """Dots, not gray: the ink per band of the gradient falls as the values rise, close
    to the gray style's coverage, and stays on the cut."""
    shown = gradient(ball)
    p = planes(((3.0, 0.0, 0.0), (-1.0, 0.0, 0.0)))
    params = dict(level=50.0, window=100.0, strength=0.5)
    camera, mask, gray, _ = render(ball, shown, p, **params)
    _, _, dots, _ = render(ball, shown, p, style="stipple", dot_size=3.0, **params)
    cut = mask > 0
    assert not dots[~cut].any()
    assert np.mean((dots[cut] == 0) | (dots[cut] > 200)) > 0.6     # mostly paper or ink: dots
    _, world = plane_points(camera, p)
    y = world[..., 1]
    bands = [cut & (y >= a) & (y < a + 14) for a in (-28, -14, 0, 14)]
    dot_tone = [dots[b].mean() / 255 for b in bands]
    gray_tone = [gray[b].mean() / 255 for b in bands]
    assert all(b.sum() > 150 for b in bands)
    assert dot_tone[0] > dot_tone[1] > dot_tone[2] > dot_tone[3]
    for d, g in zip(dot_tone, gray_tone):
        assert abs(d - g) < 0.06 + 0.25 * g, (dot_tone, gray_tone)
    # the same seed, the same dots
    _, _, again, _ = render(ball, shown, p, style="stipple", dot_size=3.0, **params)
    assert (again == dots).all()


def test_planes_param_picks_the_planes_and_rest_drops_their_gray_matter(gl, ball):
    shown = gradient(ball)
    p = planes(((0.0, 0.0, 0.0), (-1.0, 0.0, 0.0)), ((0.0, 0.0, 6.0), (0.0, 0.0, 1.0)))
    view = {**VIEW, "azimuth": 30, "elevation": 35}
    camera = testing.camera([ball.bounds], SIZE, view)
    n = ball.array.shape[0]
    ijk = np.mgrid[0:n, 0:n, 0:n].reshape(3, -1).T
    r = np.linalg.norm(ijk @ ball.affine[:3, :3].T + ball.affine[:3, 3], axis=1).reshape(n, n, n)
    seg = VolumeData((r > 20).astype(np.float32), ball.affine, "rind")
    m = testing.run_node(PlaneMask({"threshold": 50.0}), camera=camera, planes=p, volume=ball, segmentation=seg)
    out = testing.run_node(PlaneSlice({"planes": [1], "level": 50.0, "window": 100.0}), camera=camera, planes=p,
                           mask=m["mask"], volume=shown)
    mask = testing.read(m["mask"])[..., 0][::-1]
    ink = testing.read(out["ink"])[..., 0][::-1]
    rest = testing.read(out["rest"])[..., 0][::-1]
    index, _ = plane_points(camera, p)
    cut = mask > 0
    assert (mask == gray_code(0)).sum() > 30 and (mask == gray_code(1)).sum() > 30
    assert not ink[cut & (index == 0)].any() and ink[cut & (index == 1)].mean() > 20
    assert (rest[mask == gray_code(1)] == WHITE).all()                # plane 1 carries the slice
    keep = mask != gray_code(1)
    assert (rest[keep] == mask[keep]).all()                            # plane 0 keeps its gray matter
    seg.release()


def test_errors_name_the_parameter(gl, ball):
    p = planes(((3.0, 0.0, 0.0), (-1.0, 0.0, 0.0)))
    with pytest.raises(ParamError, match=r"planes: plane 2 does not exist; the planes linked number 1 \(0\.\.0\)"):
        render(ball, ball, p, planes=[2])
    with pytest.raises(Exception, match="set both level and window, or neither"):
        PlaneSlice({"level": 40.0})


def test_the_presets_show_gray_values_on_screen_and_dots_in_print(gl):
    import inkgraph
    from inkgraph.resources import presets_root

    screen = inkgraph.load(presets_root() / "fig_experts_mri.json")
    img = np.asarray(screen.render(size=(200, 190), ssaa=1))[..., 0]
    screen.nodes["slice"].params["strength"] = 0.01
    faint = np.asarray(screen.render(size=(200, 190), ssaa=1))[..., 0]
    changed = img != faint
    assert changed.sum() > 2000                                       # the sagittal cut is gray ...
    assert len(np.unique(img[changed])) > 60                          # ... in many gray values
    printed = inkgraph.load(presets_root() / "fig_experts_mri_print.json")
    out = np.asarray(printed.render(size=(200, 190), ssaa=2))[..., :3]
    assert set(np.unique(out)) <= {0, 255}
    # the halftone is there: without the slice the sagittal cut holds far less ink
    printed.nodes["slice"].params["strength"] = 0.01
    fewer = np.asarray(printed.render(size=(200, 190), ssaa=2))[..., :3]
    assert (out == 0).sum() > (fewer == 0).sum() + 300
