"""Source nodes and readers: NIfTI/MGZ, TRK/TCK/TRX, GIFTI/FreeSurfer, label volumes."""
from __future__ import annotations

import nibabel as nib
import numpy as np
import pytest
from nibabel.streamlines import ArraySequence, Tractogram

from inkgraph import DataError, testing
from inkgraph.nodes import GBuffer, IsoExtract, StreamlinesSource, SurfaceSource, VolumeSource
from inkgraph.readers import read_streamlines, read_volume

from conftest import sphere_volume


def _lines(n=5, points=12, seed=0):
    rng = np.random.default_rng(seed)
    return [np.cumsum(rng.normal(size=(points, 3)), 0).astype(np.float32) + 10 * i for i in range(n)]


@pytest.mark.parametrize("fmt", ["trk", "tck", "trx"])
def test_streamline_formats_read_in_world_mm(tmp_path, fmt, gl):
    lines = _lines()
    path = tmp_path / f"s.{fmt}"
    if fmt == "trx":
        import trx.trx_file_memmap as tmm

        ref = nib.Nifti1Image(np.zeros((10, 10, 10), np.float32), np.eye(4))
        trx = tmm.TrxFile(nb_vertices=sum(len(l) for l in lines), nb_streamlines=len(lines), init_as=None, reference=ref)
        trx.streamlines._data[:] = np.concatenate(lines)
        trx.streamlines._offsets[:] = np.concatenate([[0], np.cumsum([len(l) for l in lines])[:-1]])
        trx.streamlines._lengths[:] = [len(l) for l in lines]
        tmm.save(trx, str(path))
        trx.close()
    else:
        t = Tractogram(ArraySequence(lines), affine_to_rasmm=np.eye(4))
        nib.streamlines.save(t, str(path)) if fmt == "tck" else nib.streamlines.save(
            nib.streamlines.TrkFile(t, header={"dimensions": (10, 10, 10), "voxel_sizes": (1, 1, 1), "voxel_to_rasmm": np.eye(4)}), str(path)
        )
    s = read_streamlines(path)
    assert s.n_streamlines == 5
    # TRX stores positions as float16 by default
    np.testing.assert_allclose(s.points, np.concatenate(lines), atol=0.02 if fmt == "trx" else 1e-4)
    out = testing.run_node(StreamlinesSource({"path": str(path)}))
    assert out["streamlines"] is s                        # the read value itself: plain numpy
    assert testing.runtime().uploads.streamlines(s).points.size == s.points.nbytes   # its GPU copy


def test_bundled_bundles_read():
    from inkgraph.resources import data_root

    for name in ("all_bundles.trx", "all_bundles.tck", "af_l.trk", "cst_r.trk", "cc_forceps_major.trk"):
        s = read_streamlines(data_root() / "bundles" / name)
        assert s.n_streamlines > 0 and np.isfinite(s.points).all()


def test_unsupported_streamline_format(tmp_path):
    p = tmp_path / "x.xyz"
    p.write_text("nope")
    with pytest.raises(DataError, match=r"x.xyz: unsupported streamline format '.xyz' \(use .trk, .tck, .trx or .vtk\)"):
        read_streamlines(p)


def test_volume_any_orientation_same_world_geometry(tmp_path):
    img = sphere_volume()
    data, aff = img.get_fdata(), img.affine
    flipped = nib.Nifti1Image(data[::-1, :, ::-1].copy(), aff @ np.array([[-1, 0, 0, data.shape[0] - 1], [0, 1, 0, 0], [0, 0, -1, data.shape[2] - 1], [0, 0, 0, 1]]))
    nib.save(img, tmp_path / "ras.nii.gz")
    nib.save(flipped, tmp_path / "lps.nii.gz")
    a, b = read_volume(tmp_path / "ras.nii.gz"), read_volume(tmp_path / "lps.nii.gz")
    np.testing.assert_allclose(a.bounds, b.bounds)


def test_mgz_reads(tmp_path):
    img = sphere_volume()
    nib.save(nib.MGHImage(img.get_fdata().astype(np.float32), img.affine), tmp_path / "ball.mgz")
    v = read_volume(tmp_path / "ball.mgz")
    assert v.array.shape == (40, 40, 40)


def test_singular_affine(tmp_path):
    nib.save(sphere_volume(), tmp_path / "flat.nii")
    raw = bytearray((tmp_path / "flat.nii").read_bytes())
    raw[252:256] = np.array([0, 1], "<i2").tobytes()            # qform_code 0, sform_code 1
    raw[296:312] = np.zeros(4, "<f4").tobytes()                 # srow_y = 0: a singular affine
    (tmp_path / "flat.nii").write_bytes(bytes(raw))
    with pytest.raises(DataError, match="flat.nii: affine is singular"):
        read_volume(tmp_path / "flat.nii")


def test_iso_surface_of_a_ball_is_a_sphere(gl, tmp_path):
    nib.save(sphere_volume(), tmp_path / "ball.nii.gz")
    vol = testing.run_node(VolumeSource({"path": str(tmp_path / "ball.nii.gz")}))["volume"]
    mesh = testing.run_node(IsoExtract({"threshold": 50, "smooth": 0}), volume=vol)["mesh"]
    assert mesh.n_triangles > 1000
    data = mesh.triangles().reshape(-1, 6)
    r = np.linalg.norm(data[:, :3], axis=1)
    assert np.allclose(r, 28.0, atol=1.0)                       # 14 voxels of 2 mm
    outward = (data[:, :3] * data[:, 3:]).sum(1) / r
    assert (outward > 0.9).mean() > 0.99


def test_threshold_above_the_data_gives_an_empty_mesh_and_a_warning(gl, tmp_path):
    nib.save(sphere_volume(), tmp_path / "ball.nii.gz")
    vol = testing.run_node(VolumeSource({"path": str(tmp_path / "ball.nii.gz")}))["volume"]
    with pytest.warns(UserWarning, match=r"outside the volume.s values \(0 to 100\); the surface is empty"):
        mesh = testing.run_node(IsoExtract({"threshold": 500}), volume=vol)["mesh"]
    assert mesh.empty


def test_surface_from_a_mask_volume_and_from_gifti(gl, tmp_path):
    img = sphere_volume()
    mask = nib.Nifti1Image((img.get_fdata() > 50).astype(np.uint8) * 3, img.affine)
    nib.save(mask, tmp_path / "labels.nii.gz")
    m1 = testing.run_node(SurfaceSource({"path": str(tmp_path / "labels.nii.gz"), "label": 3, "object_id": 4}))["mesh"]
    assert m1.object_id == 4 and m1.n_triangles > 500
    with pytest.raises(DataError, match="has no label 7"):
        testing.run_node(SurfaceSource({"path": str(tmp_path / "labels.nii.gz"), "label": 7}))
    # GIFTI: an octahedron
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], np.float32) * 20
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]], np.int32)
    gii = nib.gifti.GiftiImage(darrays=[
        nib.gifti.GiftiDataArray(v, intent="NIFTI_INTENT_POINTSET"),
        nib.gifti.GiftiDataArray(f, intent="NIFTI_INTENT_TRIANGLE"),
    ])
    nib.save(gii, tmp_path / "octa.surf.gii")
    m2 = testing.run_node(SurfaceSource({"path": str(tmp_path / "octa.surf.gii")}))["mesh"]
    assert m2.n_triangles == 8
    np.testing.assert_allclose(m2.bounds, [[-20, -20, -20], [20, 20, 20]])
    nib.save(nib.gifti.GiftiImage(darrays=[nib.gifti.GiftiDataArray(v, intent="NIFTI_INTENT_POINTSET")]), tmp_path / "pts.gii")
    with pytest.raises(DataError, match="has no triangles"):
        testing.run_node(SurfaceSource({"path": str(tmp_path / "pts.gii")}))


def test_two_objects_in_one_gbuffer(gl):
    a = testing.quad(center=(0, -30, 0), half=20, object_id=1)
    b = testing.quad(center=(0, 30, 0), half=20, object_id=2)
    cam = testing.camera([a.bounds, b.bounds], (128, 96))
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[a, b])["gbuffer"]
    pos = testing.read(gb.position)
    assert pos.dtype == np.float32
    assert set(np.unique(pos[..., 3])) == {0.0, 1.0, 2.0}
    # world positions are exact: the quads lie in the plane x = 0
    assert np.abs(pos[pos[..., 3] > 0][:, 0]).max() < 1e-3
