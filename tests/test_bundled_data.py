"""The bundled dataset (``data/``, made by scripts/derive_data.py) is what a figure needs:
an outer brain surface for SurfaceSource, and fiber bundles that lie inside the bundled
brain, each one coherent tract (not five subjects' bundles laid over each other)."""
from __future__ import annotations

import nibabel as nib
import numpy as np
from scipy import ndimage as ndi

from inkgraph.meshes import winding
from inkgraph.readers import read_surface
from inkgraph.resources import data_root

DATA = data_root()


def _mask():
    img = nib.load(DATA / "icbm152_2009a" / "brain_mask.nii.gz")
    return np.asanyarray(img.dataobj) > 0, img.affine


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
