"""The bundled dataset (``data/``, made by scripts/derive_data.py) is what a figure needs:
an outer brain surface for SurfaceSource, and fiber bundles that lie inside the bundled
brain, each one coherent tract (not five subjects' bundles laid over each other)."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import nibabel as nib
import numpy as np
import pytest
from scipy import ndimage as ndi

from inkgraph.meshes import winding
from inkgraph.readers import read_streamlines, read_surface
from inkgraph.resources import data_root

DATA = data_root()
BUNDLES = ("af_l", "cst_r", "cc_forceps_major")
GROWN_MM = 2.0        # the brain mask grown by 2 mm ...
MIN_INSIDE = 0.99     # ... holds at least 99 % of all points
MAX_OUTSIDE = 0.10    # no streamline has more than 10 % of its points outside the mask
MAX_SPREAD_MM = 12.0  # mean distance of a bundle's streamlines to its medoid streamline


@lru_cache(maxsize=4)
def _mask(root: Path = DATA):
    img = nib.load(root / "icbm152_2009a" / "brain_mask.nii.gz")
    return np.asanyarray(img.dataobj) > 0, img.affine


@lru_cache(maxsize=4)
def _grown(root: Path = DATA):
    mask, _ = _mask(root)
    return ndi.distance_transform_edt(~mask) <= GROWN_MM


def _vox(aff, pts):
    inv = np.linalg.inv(aff)
    return np.rint(pts @ inv[:3, :3].T + inv[:3, 3]).astype(int)


def _lookup(mask, ijk):
    ok = np.all((ijk >= 0) & (ijk < np.array(mask.shape)), axis=1)
    out = np.zeros(len(ijk), bool)
    out[ok] = mask[tuple(ijk[ok].T)]
    return out


def test_the_bundled_brain_surface_is_a_small_closed_outer_surface_of_the_brain():
    verts, faces = read_surface(DATA / "icbm152_2009a" / "brain_surface.gii")
    assert (DATA / "icbm152_2009a" / "brain_surface.gii").stat().st_size < 2_000_000
    assert 20_000 < len(faces) < 80_000
    assert winding(verts, faces) == 1  # counter-clockwise seen from outside
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert (counts == 2).all()  # closed: every edge between exactly two triangles
    # in world mm it wraps the bundled brain mask: no vertex more than 2 mm outside the
    # mask, most within 3 mm of its boundary (the rest line the sulci and the medial
    # faces of the hemispheres), and the mask's extent is the surface's to within 4 mm
    mask, aff = _mask()
    ijk = _vox(aff, verts)
    assert _lookup(ndi.binary_dilation(mask, iterations=2), ijk).all()
    shell = ndi.binary_dilation(mask, iterations=3) & ~ndi.binary_erosion(mask, iterations=3)
    assert _lookup(shell, ijk).mean() > 0.75
    ijk = np.argwhere(mask)
    world = ijk @ aff[:3, :3].T + aff[:3, 3]
    lo, hi = world.min(0), world.max(0)
    assert np.abs(verts.min(0) - lo).max() < 4 and np.abs(verts.max(0) - hi).max() < 4


def _lines(path):
    s = read_streamlines(path)
    return [np.asarray(s.points[o:o + n], np.float64) for o, n in zip(s.offsets, s.lengths)]


def bundles_as_read(root: Path, fmt: str) -> dict[str, list[np.ndarray]]:
    """The bundled streamlines of one format, through inkgraph's reader, per bundle.

    .trk has a file per bundle; .trx and .tck hold all three, in the order af_l, cst_r,
    cc_forceps_major (the TRX groups say which are which)."""
    per_trk = {b: _lines(root / "bundles" / f"{b}.trk") for b in BUNDLES}
    if fmt == "trk":
        return per_trk
    lines = _lines(root / "bundles" / f"all_bundles.{fmt}")
    counts = [len(per_trk[b]) for b in BUNDLES]
    assert len(lines) == sum(counts)
    if fmt == "trx":
        from trx.trx_file_memmap import load

        trx = load(str(root / "bundles" / "all_bundles.trx"))
        try:
            groups = {k: np.asarray(v).tolist() for k, v in trx.groups.items()}
        finally:
            trx.close()
        starts = np.cumsum([0] + counts)
        assert groups == {b: list(range(starts[i], starts[i + 1])) for i, b in enumerate(BUNDLES)}
    out, i = {}, 0
    for b, n in zip(BUNDLES, counts):
        out[b] = lines[i:i + n]
        i += n
    return out


def inside_measures(root: Path, bundles) -> tuple[float, float]:
    """(fraction of all points within the brain mask grown by 2 mm, the largest fraction
    of one streamline's points outside the mask); nearest voxel."""
    mask, aff = _mask(root)
    grown = _grown(root)
    lines = [s for sl in bundles.values() for s in sl]
    pts = np.concatenate(lines)
    in_grown = _lookup(grown, _vox(aff, pts)).mean()
    worst = max(1.0 - _lookup(mask, _vox(aff, s)).mean() for s in lines)
    return float(in_grown), float(worst)


def _resample(line, n=20):
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    t = np.concatenate([[0.0], np.cumsum(seg)])
    u = np.linspace(0.0, t[-1], n)
    return np.stack([np.interp(u, t, line[:, a]) for a in range(3)], 1)


def spread_mm(lines) -> float:
    """Mean minimum-direct-flip distance (dipy's MDF, written out) of a bundle's
    streamlines to its medoid: a few mm for one tract, some 20 mm for five subjects'
    tracts laid over each other unregistered."""
    r = np.stack([_resample(s) for s in lines])  # (S, 20, 3)
    direct = np.linalg.norm(r[:, None] - r[None], axis=-1).mean(-1)
    flipped = np.linalg.norm(r[:, None] - r[None, :, ::-1], axis=-1).mean(-1)
    mdf = np.minimum(direct, flipped)
    return float(mdf[np.argmin(mdf.sum(1))].mean())


@pytest.mark.parametrize("fmt", ["trk", "tck", "trx"])
def test_the_bundled_streamlines_lie_inside_the_bundled_brain(fmt):
    bundles = bundles_as_read(DATA, fmt)
    in_grown, worst = inside_measures(DATA, bundles)
    assert in_grown >= MIN_INSIDE, f"{in_grown:.2%} of the points within the mask grown by 2 mm"
    assert worst <= MAX_OUTSIDE, f"a streamline has {worst:.0%} of its points outside the brain mask"


@pytest.mark.parametrize("fmt", ["trk", "tck", "trx"])
def test_each_bundled_bundle_is_one_coherent_tract(fmt):
    bundles = bundles_as_read(DATA, fmt)
    for name, lines in bundles.items():
        assert len(lines) >= 100, name  # five subjects registered, few dropped
        assert spread_mm(lines) <= MAX_SPREAD_MM, (name, spread_mm(lines))


def test_the_three_formats_hold_the_same_streamlines():
    trk = bundles_as_read(DATA, "trk")
    for fmt in ("tck", "trx"):
        other = bundles_as_read(DATA, fmt)
        for b in BUNDLES:
            assert len(other[b]) == len(trk[b])
            assert all(np.allclose(x, y, atol=1e-3) for x, y in zip(other[b], trk[b]))
