"""PlaneMask's section textures: an axis-aligned plane samples its section of the volume
(and of the segmentation) from a 2D texture resampled once, and labels every pixel as
the 3D texture lookups do."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter, map_coordinates

from inkgraph import testing
from inkgraph.nodes import CuttingPlanes, PlaneMask
from inkgraph.nodes import plane_mask
from inkgraph.ports import VolumeData

SIZE = (120, 104)
_SECTION_TEXTURE = plane_mask._section_texture


@pytest.fixture(scope="module")
def fields():
    """Smooth random fields on an anisotropic grid (1, 1.5, 2 mm voxels), none of them
    symmetric, so a section read along the wrong axes or transposed shows."""
    rng = np.random.default_rng(7)
    shape = (30, 24, 20)
    affine = np.diag([1.0, 1.5, 2.0, 1.0])
    affine[:3, 3] = [-15.0, -18.0, -20.0]
    t1 = gaussian_filter(rng.normal(size=shape), 2.0).astype(np.float32)
    t1 = (t1 - t1.min()) / (t1.max() - t1.min()) * 100
    gm = gaussian_filter(rng.normal(size=shape), 1.5).astype(np.float32)
    gm = (gm - gm.min()) / (gm.max() - gm.min())
    labels = np.where(gm > 0.5, 3.0, 7.0).astype(np.float32)
    out = VolumeData(t1, affine, "t1"), VolumeData(gm, affine, "gm"), VolumeData(labels, affine, "labels")
    yield out
    for v in out:
        v.release()


def _planes(*pairs):
    return CuttingPlanes({"planes": [{"point": p, "normal": n} for p, n in pairs]}).run(None)["planes"]


def _mask(planes, t1, seg, sections: bool, monkeypatch, view, **params):
    monkeypatch.setattr(plane_mask, "SECTION_TEXTURES", sections)
    used = []
    real = _SECTION_TEXTURE

    def spy(*a, **k):
        r = real(*a, **k)
        used.append(r is not None)
        return r

    monkeypatch.setattr(plane_mask, "_section_texture", spy)
    camera = testing.camera([t1.bounds], SIZE, view)
    node = PlaneMask({"threshold": float(np.median(t1.array)), **params})
    out = testing.run_node(node, camera=camera, planes=planes, volume=t1, segmentation=seg)
    return testing.read(out["mask"])[..., 0], used


@pytest.mark.parametrize("pairs", [
    [((0.0, 0.0, 0.0), (-1.0, 0.0, 0.0))],                          # on a slice of x
    [((0.37, 0.0, 0.0), (1.0, 0.0, 0.0))],                          # between two slices of x
    [((0.0, 2.2, 0.0), (0.0, 1.0, 0.0))],                           # between slices of y
    [((0.0, 0.0, 3.1), (0.0, 0.0, -1.0)), ((-2.6, 0.0, 0.0), (-1.0, 0.0, 0.0))],   # two planes cutting each other
])
@pytest.mark.parametrize("labels", [False, True])
def test_axis_aligned_planes_label_every_pixel_as_the_3d_lookups(gl, fields, monkeypatch, pairs, labels):
    t1, gm, lab = fields
    seg, params = (lab, {"gray_labels": [3]}) if labels else (gm, {})
    planes = _planes(*pairs)
    view = {"projection": "perspective", "azimuth": 35, "elevation": 25, "zoom": 1.6}
    old, used_old = _mask(planes, t1, seg, False, monkeypatch, view, **params)
    new, used_new = _mask(planes, t1, seg, True, monkeypatch, view, **params)
    assert used_new and all(used_new) and not any(used_old)      # the sections were sampled
    codes = set(np.unique(new))
    assert {0, plane_mask.WHITE, plane_mask.gray_code(0)} <= codes  # a cut with white and gray matter
    assert np.array_equal(new, old)


def test_an_oblique_plane_keeps_the_3d_lookups(gl, fields, monkeypatch):
    t1, gm, _ = fields
    planes = _planes(((0.0, 0.0, 0.0), (1.0, 0.4, 0.0)))
    mask, used = _mask(planes, t1, gm, True, monkeypatch, {"azimuth": 20})
    assert used and not any(used)
    assert (mask == plane_mask.WHITE).any()


@pytest.mark.parametrize("m,c", [(0, 12.0), (0, 12.37), (1, 0.8), (2, 18.6), (2, -0.3), (1, 23.2)])
def test_a_section_is_the_trilinear_interpolation_on_its_plane(fields, m, c):
    t1 = fields[0]
    sec = plane_mask._section_array(t1, m, c, nearest=False)
    axes = [j for j in range(3) if j != m]
    P, Q = np.meshgrid(np.arange(t1.array.shape[axes[0]]), np.arange(t1.array.shape[axes[1]]), indexing="ij")
    coords = [None, None, None]
    coords[axes[0]], coords[axes[1]], coords[m] = P.ravel(), Q.ravel(), np.full(P.size, c)
    want = map_coordinates(t1.array, coords, order=1, mode="nearest").reshape(P.shape)
    assert sec.shape == P.shape and sec.dtype == np.float32
    assert np.abs(sec - want).max() < 1e-4
    near = plane_mask._section_array(t1, m, c, nearest=True)
    k = min(max(int(np.floor(c + 0.5)), 0), t1.array.shape[m] - 1)
    assert np.array_equal(near, np.take(t1.array, k, axis=m))
