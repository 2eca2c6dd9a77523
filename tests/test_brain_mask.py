"""BrainMask (paper §4.3: the method needs a skull-stripped T1): the bundled T1 given a
synthetic skull (dark bone) and scalp (bright fat) is stripped back to the bundled brain
mask; then TissueClasses on the T1 with its skull, through that mask, still finds the
gray matter."""
from __future__ import annotations

import nibabel as nib
import numpy as np
import pytest
from scipy import ndimage as ndi

from inkgraph.errors import DataError
from inkgraph.nodes import BrainMask, TissueClasses
from inkgraph.ports import VolumeData
from inkgraph.resources import data_root


def dice(a, b):
    return 2.0 * (a & b).sum() / (a.sum() + b.sum())


@pytest.fixture(scope="module")
def head():
    """The bundled T1 inside the bundled synthetic skull (bone 30, a 4 mm scalp 190), on the skull's larger grid."""
    t1 = nib.load(data_root() / "icbm152_2009a" / "t1.nii.gz")
    sk = nib.load(data_root() / "synthetic" / "skull_synthetic.nii.gz")
    skull = np.asanyarray(sk.dataobj) > 0
    off = np.rint(np.linalg.inv(sk.affine) @ t1.affine[:, 3]).astype(int)[:3]
    assert np.allclose(sk.affine[:3, :3], t1.affine[:3, :3])
    data = np.zeros(skull.shape, np.float32)
    inner = tuple(slice(o, o + n) for o, n in zip(off, t1.shape))
    data[inner] = t1.get_fdata()
    data[skull] = 30.0
    data[ndi.binary_dilation(skull, iterations=4) & ~ndi.binary_fill_holes(skull)] = 190.0
    return VolumeData(data, sk.affine, "head"), inner


def test_the_skull_and_scalp_are_stripped_to_the_brain(head):
    volume, inner = head
    out = BrainMask().run(None, t1=volume)["mask"]
    truth = nib.load(data_root() / "icbm152_2009a" / "brain_mask.nii.gz").get_fdata() > 0
    got = out.array > 0.5
    assert dice(got[inner], truth) > 0.95                      # 0.99 measured, 4.6 s
    outside = np.ones(got.shape, bool)
    outside[inner] = False
    assert not got[outside].any()                               # nothing of the scalp
    assert np.allclose(out.affine, volume.affine)


def test_tissue_classes_through_the_mask_find_the_gray_matter(head):
    volume, inner = head
    mask = BrainMask().run(None, t1=volume)["mask"]
    gm = TissueClasses().run(None, t1=volume, mask=mask)["gm"].array[inner] >= 0.5
    truth = nib.load(data_root() / "icbm152_2009a" / "gm.nii.gz").get_fdata() >= 0.5
    assert dice(gm, truth) >= 0.7


def test_an_opening_wider_than_the_head_is_an_error():
    blob = np.zeros((30, 30, 30), np.float32)
    blob[10:20, 10:20, 10:20] = 100.0
    with pytest.raises(DataError, match="nothing is left of the head after an opening of 20 mm; lower opening_mm"):
        BrainMask({"opening_mm": 20.0, "median_radius": 0}).run(None, t1=VolumeData(blob, np.diag([4.0, 4.0, 4.0, 1.0]), "blob"))
