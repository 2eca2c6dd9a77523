"""TissueClasses (paper §4.3's first limitation: figures from a bare T1): the derived gray
matter against the bundled ICBM map (Dice >= 0.7 at 0.5, in under 60 s), the in-situ
figure's stipples from it within 20 % of those from the bundled map, a synthetic
three-tissue phantom, the smoothing, a mask on another grid, and the errors."""
from __future__ import annotations

import time

import nibabel as nib
import numpy as np
import pytest

import inkgraph
from inkgraph.errors import DataError
from inkgraph.nodes import TissueClasses
from inkgraph.nodes.tissue import tissue_probabilities
from inkgraph.ports import VolumeData
from inkgraph.resources import data_root, presets_root


def dice(a: np.ndarray, b: np.ndarray) -> float:
    return 2.0 * (a & b).sum() / (a.sum() + b.sum())


def test_gray_matter_of_the_bundled_t1_agrees_with_the_icbm_map():
    t1 = nib.load(data_root() / "icbm152_2009a" / "t1.nii.gz")
    gm = nib.load(data_root() / "icbm152_2009a" / "gm.nii.gz").get_fdata() >= 0.5
    volume = VolumeData(t1.get_fdata().astype(np.float32), t1.affine, "t1")
    start = time.perf_counter()
    out = TissueClasses().run(None, t1=volume)
    seconds = time.perf_counter() - start
    derived = out["gm"].array >= 0.5
    score = dice(derived, gm)
    assert score >= 0.7, score                     # 0.885 measured
    assert seconds < 60, seconds                   # 4 s measured on the 2-core machine
    total = out["gm"].array + out["wm"].array + out["csf"].array
    inside = volume.array > 0
    assert np.allclose(total[inside], 1.0, atol=1e-4) and not total[~inside].any()
    assert dice(out["wm"].array >= 0.5, nib.load(data_root() / "icbm152_2009a" / "wm.nii.gz").get_fdata() >= 0.5) >= 0.7
    # again: the cached result, the same arrays
    assert TissueClasses().run(None, t1=volume)["gm"] is out["gm"]
    volume.release()


def phantom(noise: float, seed: int = 0):
    """Nested spheres: WM (110) inside GM (70) inside CSF (30), in a zero background."""
    n = 48
    g = np.indices((n, n, n)).astype(np.float32) - (n - 1) / 2
    r = np.sqrt((g**2).sum(0))
    truth = np.select([r < 10, r < 15, r < 20], [2, 1, 0], -1)
    t1 = np.select([truth == 2, truth == 1, truth == 0], [110.0, 70.0, 30.0], 0.0).astype(np.float32)
    rng = np.random.default_rng(seed)
    t1[truth >= 0] += rng.normal(0, noise, (truth >= 0).sum()).astype(np.float32)
    t1[truth >= 0] = np.maximum(t1[truth >= 0], 1.0)
    return t1, truth


def test_a_three_tissue_phantom_is_classified_and_smoothing_removes_noise():
    t1, truth = phantom(noise=16.0)
    mask = truth >= 0
    flat = tissue_probabilities(t1, mask, beta=0.0)
    smooth = tissue_probabilities(t1, mask, beta=1.0)
    for k in range(3):
        assert dice(smooth[..., k] >= 0.5, truth == k) > 0.85
    wrong = lambda p: (np.argmax(p, -1) != truth)[mask].mean()
    assert wrong(smooth) < 0.5 * wrong(flat)       # the random field cleans up the noise
    assert wrong(flat) > 0.05                      # (there is noise to clean)


def test_a_mask_on_another_grid_bounds_the_brain():
    t1, truth = phantom(noise=4.0)
    aff = np.eye(4)
    aff[:3, 3] = -23.5
    # a 2 mm mask grid in LPS order, holding the inner 15 mm only
    m_aff = np.diag([-2.0, -2.0, 2.0, 1.0])
    m_aff[:3, 3] = [30.0, 30.0, -30.0]
    ijk = np.indices((31, 31, 31)).reshape(3, -1).T
    world = ijk @ m_aff[:3, :3].T + m_aff[:3, 3]
    inner = (np.linalg.norm(world, axis=1) < 15.0).reshape(31, 31, 31).astype(np.float32)
    out = TissueClasses().run(None, t1=VolumeData(t1, aff, "phantom"), mask=VolumeData(inner, m_aff, "mask"))
    g = np.indices(t1.shape).astype(np.float32) - 23.5
    r = np.sqrt((g**2).sum(0))
    assert not (out["csf"].array[r > 16.5] > 0).any()            # nothing outside the mask
    assert (out["gm"].array[(r > 11) & (r < 14)] >= 0.5).mean() > 0.9


def test_errors_name_the_problem():
    with pytest.raises(DataError, match=r"flat: only 0 voxels in the brain \(above background 0\); a skull-stripped T1 or a brain mask is needed"):
        TissueClasses().run(None, t1=VolumeData(np.zeros((20, 20, 20), np.float32), np.eye(4), "flat"))
    with pytest.raises(DataError, match=r"the T1 within the brain mask is flat \(5\): no tissue contrast to classify"):
        TissueClasses().run(None, t1=VolumeData(np.full((20, 20, 20), 5.0, np.float32), np.eye(4), "const"))


def test_the_figure_from_the_t1_alone_stipples_like_the_one_from_the_bundled_map(gl):
    size = (240, 228)
    derived = inkgraph.load(presets_root() / "fig_from_t1.json")
    bundled = inkgraph.load(presets_root() / "fig01_in_situ.json")
    assert not any(n.params.get("path", "").endswith("gm.nii.gz") for n in derived.nodes.values())
    ink = lambda g: (np.asarray(g.render(size=size, ssaa=1, output="stipple.ink"))[..., 0] / 255.0).sum()
    a, b = ink(derived), ink(bundled)
    assert b > 100 and abs(a - b) <= 0.2 * b, (a, b)


@pytest.mark.parametrize("flips", [[0], [0, 1]])
def test_las_and_lps_copies_give_the_same_classes(flips):
    t1, _ = phantom(noise=8.0)
    aff = np.eye(4)
    aff[:3, 3] = -23.5
    ras = TissueClasses().run(None, t1=VolumeData(t1, aff, "ras"))["gm"].array
    flipped_aff = aff.copy()
    for ax in flips:
        flipped_aff[:3, 3] += flipped_aff[:3, ax] * (t1.shape[ax] - 1)
        flipped_aff[:3, ax] *= -1
    other = TissueClasses().run(None, t1=VolumeData(np.flip(t1, flips).copy(), flipped_aff, "flipped"))["gm"]
    assert np.allclose(np.flip(other.array, flips), ras, atol=1e-5)
    assert np.allclose(other.affine, flipped_aff)
