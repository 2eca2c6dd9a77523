"""The same anatomy stored in other voxel orders or on other grids renders the same figure."""
from __future__ import annotations

import nibabel as nib
import numpy as np
import pytest

import inkgraph
from inkgraph import Executor, FrameRequest

from conftest import ball_graph, sphere_volume


def _reorder(img: nib.Nifti1Image, flips: tuple[bool, bool, bool]) -> nib.Nifti1Image:
    """The same world geometry with the chosen voxel axes reversed (RAS -> LPS, LAS...)."""
    data = np.asanyarray(img.dataobj)
    m = np.eye(4)
    for ax, f in enumerate(flips):
        if f:
            m[ax, ax] = -1
            m[ax, 3] = data.shape[ax] - 1
    index = tuple(slice(None, None, -1) if f else slice(None) for f in flips)
    return nib.Nifti1Image(np.ascontiguousarray(data[index]), img.affine @ m)


def _lumpy():
    """An asymmetric blob, so a wrong flip would show."""
    img = sphere_volume(n=40, radius=12.0)
    d = img.get_fdata().astype(np.float32)
    d[24:34, 18:30, 14:28] = 100.0     # a bump on one side
    return nib.Nifti1Image(d, img.affine)


def _render(write_graph, tmp_path, img, name):
    nib.save(img, tmp_path / name)
    doc = ball_graph(name)
    doc["nodes"][1]["params"]["smooth"] = 0.0
    g = inkgraph.load(write_graph(doc, name + ".json"))
    return Executor(g).render_array(FrameRequest.make(g, size=(128, 112)))


@pytest.mark.parametrize("order,flips", [("LPS", (True, True, False)), ("LAS", (True, False, False)), ("RPI", (False, True, True))])
def test_voxel_order_does_not_change_the_figure(write_graph, tmp_path, gl, order, flips):
    ras = _render(write_graph, tmp_path, _lumpy(), "ras.nii.gz")
    other = _render(write_graph, tmp_path, _reorder(_lumpy(), flips), f"{order}.nii.gz")
    assert nib.aff2axcodes(_reorder(_lumpy(), flips).affine) == tuple(order)
    same = (ras == other).all(axis=-1).mean()
    assert same > 0.99, same


def test_anisotropic_and_oblique_grids_are_placed_in_world_space(write_graph, tmp_path, gl):
    """A ball sampled on a 1 x 2 x 3 mm grid, rotated 30 degrees, still renders round."""
    n = (80, 40, 27)
    vox = np.array([1.0, 2.0, 3.0])
    c = (np.array(n) - 1) / 2
    g = np.stack(np.meshgrid(*[np.arange(k) for k in n], indexing="ij"), -1).astype(np.float32)
    r = np.linalg.norm((g - c) * vox, axis=-1)
    data = np.clip((28 - r) * 25 + 50, 0, 100).astype(np.float32)
    t = np.radians(30)
    rot = np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])
    affine = np.eye(4)
    affine[:3, :3] = rot @ np.diag(vox)
    affine[:3, 3] = -(affine[:3, :3] @ c)
    img = _render(write_graph, tmp_path, nib.Nifti1Image(data, affine), "oblique.nii.gz")
    obj = (img[..., :3] < 255).any(-1) | (img[..., 0] < 255)
    ys, xs = np.nonzero(obj)
    h, w = ys.max() - ys.min() + 1, xs.max() - xs.min() + 1
    assert abs(h - w) <= 3            # round in the image, not stretched 1:2:3
