"""One gray-matter map in every scaling tools store it in gives the same cut (issue 15
item 2): probability 0-1, bytes with scl_slope 1/255, bytes 0-255, floats 0-255,
percent, and a label volume; a guess comes with a warning (what `inkgraph validate`
says of it: tests/test_validate_notes.py)."""
from __future__ import annotations

import warnings

import nibabel as nib
import numpy as np
import pytest

from inkgraph import ParamError, testing
from inkgraph.errors import DataWarning
from inkgraph.nodes import CuttingPlanes, IsoExtract, PlaneMask
from inkgraph.nodes.plane_mask import WHITE, gray_code
from inkgraph.ports import VolumeData
from inkgraph.readers import read_volume
from inkgraph.value_scale import infer_scale

from conftest import sphere_volume

SIZE = (96, 88)
GRAY0 = gray_code(0)


def _gray_fraction(img) -> np.ndarray:
    """0 or 1 per voxel: a 5 mm rind of the ball plus its +y half above z = 12 (binary,
    so that every encoding below holds the very same fractions)."""
    n = img.shape[0]
    ijk = np.mgrid[0:n, 0:n, 0:n].reshape(3, -1).T
    world = (ijk @ img.affine[:3, :3].T + img.affine[:3, 3]).reshape(n, n, n, 3)
    r = np.linalg.norm(world, axis=-1)
    return ((r > 23) | ((world[..., 1] > 0) & (world[..., 2] > 12))).astype(np.float32)


def _encodings(tmp_path):
    """The map written by nibabel in five scalings, and as labels (2 gray, 3 white)."""
    ball = sphere_volume()
    frac = _gray_fraction(ball)
    files = {}

    def save(name, data, slope=None, dtype=None):
        img = nib.Nifti1Image(data, ball.affine)
        if dtype is not None:
            img.set_data_dtype(dtype)
        if slope is not None:
            img.header.set_slope_inter(slope, 0.0)
        nib.save(img, tmp_path / name)
        files[name] = tmp_path / name

    save("probability.nii.gz", frac)
    # the bundled map's way: byte codes 0-255 with scl_slope 1/255 (nibabel writes the codes as given)
    save("byte_scaled.nii.gz", (frac * 255).astype(np.uint8), slope=1 / 255, dtype=np.uint8)
    save("byte.nii.gz", (frac * 255).astype(np.uint8))
    save("float255.nii.gz", frac * 255)                     # nilearn's copy of the ICBM152 map
    save("percent.nii.gz", (frac * 100).astype(np.uint8))
    save("labels.nii.gz", np.where(frac > 0.5, 2, 3).astype(np.int16))
    nib.save(ball, tmp_path / "t1.nii.gz")
    return files, tmp_path / "t1.nii.gz"


def _cut(t1, seg, **params):
    plane = CuttingPlanes({"planes": [{"point": (3.0, 0.0, 0.0), "normal": (-1.0, 0.0, 0.0)}]}).run(None)["planes"]
    camera = testing.camera([t1.bounds], SIZE, {"projection": "orthographic", "zoom": 2.2})
    out = testing.run_node(PlaneMask({"threshold": 50.0, **params}), camera=camera, planes=plane, volume=t1, segmentation=seg)
    return testing.read(out["mask"])[..., 0]


def test_every_scaling_of_one_map_gives_the_same_cut(gl, tmp_path):
    files, t1_path = _encodings(tmp_path)
    t1 = read_volume(t1_path)
    reference = _cut(t1, read_volume(files["probability.nii.gz"]))
    gray = reference == GRAY0
    assert 0.1 < gray.mean() < 0.6 and (reference == WHITE).mean() > 0.1
    for name in ("byte_scaled.nii.gz", "byte.nii.gz", "float255.nii.gz", "percent.nii.gz"):
        mask = _cut(t1, read_volume(files[name]))          # the defaults: gray_scale 'auto'
        assert np.array_equal(mask, reference), f"{name}: {(mask != reference).sum()} pixels differ"
    # labels are looked up at the nearest voxel, the maps interpolated: the edges may move by a pixel
    labels = _cut(t1, read_volume(files["labels.nii.gz"]), gray_labels=[2])
    assert (labels == reference).mean() > 0.98
    assert abs((labels == GRAY0).mean() - gray.mean()) < 0.02


def test_an_explicit_scale_overrides_the_inference(gl, tmp_path):
    files, t1_path = _encodings(tmp_path)
    t1 = read_volume(t1_path)
    reference = _cut(t1, read_volume(files["probability.nii.gz"]))
    byte = read_volume(files["byte.nii.gz"])
    assert np.array_equal(_cut(t1, byte, gray_scale="byte"), reference)
    assert np.array_equal(_cut(t1, byte, gray_scale=255), reference)
    # read as a probability map, any gray matter at all passes 0.5: the wrong figure of before
    with pytest.warns(DataWarning, match="values reach 255, above the full scale 1 of gray_scale 'probability'"):
        wide = _cut(t1, byte, gray_scale="probability")
    assert (wide == GRAY0).sum() > (reference == GRAY0).sum()


@pytest.mark.parametrize(
    "name, scale, full",
    [
        ("probability.nii.gz", "probability", 1.0),
        ("byte_scaled.nii.gz", "probability", 1.0),
        ("byte.nii.gz", "byte", 255.0),
        ("float255.nii.gz", "byte", 255.0),
        ("percent.nii.gz", "percent", 100.0),
    ],
)
def test_inferred_scales(tmp_path, name, scale, full):
    files, _ = _encodings(tmp_path)
    found = infer_scale(read_volume(files[name]))
    assert (found.name, found.full, found.warning) == (scale, full, None)


def test_the_bundled_style_map_is_a_probability_map_by_its_stored_scaling(tmp_path):
    # bytes with slope 1/255 whose values reach only 0.3 are still a probability map
    ball = sphere_volume()
    img = nib.Nifti1Image((_gray_fraction(ball) * 0.3 * 255).astype(np.uint8), ball.affine)
    img.set_data_dtype(np.uint8)
    img.header.set_slope_inter(1 / 255, 0.0)
    nib.save(img, tmp_path / "low.nii.gz")
    found = infer_scale(read_volume(tmp_path / "low.nii.gz"))
    assert (found.name, found.warning) == ("probability", None)
    assert "uint8 x 0.00392" in found.why and "largest stored code is 1" in found.why


def test_the_bundled_map_stays_a_probability_map():
    # its figures must not change: uint8 codes with scl_slope 1/255
    from inkgraph.resources import data_root

    found = infer_scale(read_volume(data_root() / "icbm152_2009a" / "gm.nii.gz"))
    assert (found.name, found.full, found.of(0.5), found.warning) == ("probability", 1.0, 0.5, None)


def test_ambiguous_maps_are_guesses_with_a_warning():
    affine = np.eye(4)
    odd = VolumeData(np.linspace(0, 1.7, 64, dtype=np.float32).reshape(4, 4, 4), affine, "odd.nii")
    found = infer_scale(odd, param="gray_scale")
    assert (found.name, found.full) == ("percent", 100.0)
    assert found.warning == (
        "values reach only 1.7: taken as percent (full scale 100), which is a guess; set 'gray_scale' if that is wrong"
    )
    fast = VolumeData(np.arange(64, dtype=np.float32).reshape(4, 4, 4) % 4, affine, "pveseg.nii")
    assert "(its values are 4 integers: a label volume?)" in infer_scale(fast).warning
    aseg = VolumeData(np.arange(64, dtype=np.float32).reshape(4, 4, 4) * 40, affine, "aseg.nii")
    found = infer_scale(aseg)
    assert found.full == 2520.0 and "beyond any standard scale" in found.warning and "64 integers: a label volume?" in found.warning
    assert infer_scale(aseg, "percent", param="gray_scale").warning == "values reach 2520, above the full scale 100 of gray_scale 'percent'"


def test_the_warning_of_a_guess_is_told_once_per_node(gl, tmp_path):
    files, t1_path = _encodings(tmp_path)
    t1 = read_volume(t1_path)
    frac = read_volume(files["probability.nii.gz"])
    odd = VolumeData(frac.array * 1.7, frac.affine, "odd.nii")
    node = PlaneMask({"threshold": 50.0})
    plane = CuttingPlanes({"planes": [{"point": (3.0, 0.0, 0.0), "normal": (-1.0, 0.0, 0.0)}]}).run(None)["planes"]
    camera = testing.camera([t1.bounds], SIZE, {"projection": "orthographic", "zoom": 2.2})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(3):
            testing.run_node(node, camera=camera, planes=plane, volume=t1, segmentation=odd)
    told = [str(w.message) for w in caught if issubclass(w.category, DataWarning)]
    assert len(told) == 1 and "segmentation odd.nii: values reach only 1.7: taken as percent" in told[0]


def test_labels_and_an_explicit_scale_contradict():
    with pytest.raises(ParamError, match="gray_scale 'percent' has no meaning with gray_labels \\[2\\]"):
        PlaneMask({"gray_labels": [2], "gray_scale": "percent"})
    with pytest.raises(ParamError, match="gray_threshold"):
        PlaneMask({"gray_threshold": 127})          # a fraction of the full scale, not a map value


def test_iso_extract_of_a_map_in_any_scaling(gl, tmp_path):
    files, _ = _encodings(tmp_path)
    counts = set()
    for name in ("probability.nii.gz", "byte.nii.gz", "percent.nii.gz"):
        mesh = testing.run_node(IsoExtract({"threshold": 0.5, "scale": "auto", "smooth": 0}), volume=read_volume(files[name]))["mesh"]
        counts.add(mesh.n_triangles)
    assert len(counts) == 1 and counts.pop() > 500
    # the default stays the volume's own units (a T1's iso-value)
    assert IsoExtract().params.scale == "values"
