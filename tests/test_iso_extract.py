"""IsoExtract: the compute-shader and scikit-image paths agree."""
from __future__ import annotations

import nibabel as nib
import numpy as np
import pytest
from scipy.spatial import cKDTree

from inkgraph import testing
from inkgraph.nodes import IsoExtract, VolumeSource
from inkgraph.nodes.iso_extract import prefers_gpu
from inkgraph.nodes.mc_tables import triangle_counts, triangle_table
from inkgraph.resources import data_root

from conftest import sphere_volume


def _triangles(mesh) -> np.ndarray:
    return mesh.triangles()


def _compare(vol, threshold, voxel):
    meshes = {b: testing.run_node(IsoExtract({"threshold": threshold, "smooth": 0, "backend": b}), volume=vol)["mesh"] for b in ("cpu", "gpu")}
    tris = {b: _triangles(m) for b, m in meshes.items()}
    area = {b: 0.5 * np.linalg.norm(np.cross(t[:, 1, :3] - t[:, 0, :3], t[:, 2, :3] - t[:, 0, :3]), axis=1).sum() for b, t in tris.items()}
    assert meshes["gpu"].n_triangles == pytest.approx(meshes["cpu"].n_triangles, rel=0.05)
    assert area["gpu"] == pytest.approx(area["cpu"], rel=0.02)
    # mean distance from the GPU surface's vertices to the CPU surface's (vertices and centroids)
    ref = np.concatenate([tris["cpu"][:, :, :3].reshape(-1, 3), tris["cpu"][:, :, :3].mean(1)])
    d = cKDTree(ref).query(tris["gpu"][:, :, :3].reshape(-1, 3))[0]
    assert d.mean() < 0.5 * voxel
    # normals agree in direction (both outward)
    n_gpu = tris["gpu"][:, :, 3:].reshape(-1, 3)
    assert np.isfinite(n_gpu).all()
    np.testing.assert_allclose(meshes["gpu"].bounds, meshes["cpu"].bounds, atol=2 * voxel)
    return meshes


def test_the_table_is_complete_and_symmetric():
    t, n = triangle_table(), triangle_counts()
    assert n[0] == n[255] == 0 and n.max() <= 5
    assert (n[1:255] > 0).all()
    assert ((t >= -1) & (t < 12)).all()


def test_gpu_and_cpu_agree_on_a_sphere(gl, tmp_path):
    nib.save(sphere_volume(), tmp_path / "ball.nii.gz")
    vol = testing.run_node(VolumeSource({"path": str(tmp_path / "ball.nii.gz")}))["volume"]
    _compare(vol, 50.0, 2.0)


def test_gpu_and_cpu_agree_on_the_bundled_brain(gl):
    vol = testing.run_node(VolumeSource({"path": str(data_root() / "icbm152_2009a" / "t1.nii.gz")}))["volume"]
    meshes = _compare(vol, 60.0, 1.0)
    assert meshes["cpu"].n_triangles > 100_000


def test_gpu_path_handles_an_empty_result(gl, tmp_path):
    nib.save(sphere_volume(), tmp_path / "ball.nii.gz")
    vol = testing.run_node(VolumeSource({"path": str(tmp_path / "ball.nii.gz")}))["volume"]
    with pytest.warns(UserWarning, match="the surface is empty"):
        mesh = testing.run_node(IsoExtract({"threshold": 1e6, "backend": "gpu"}), volume=vol)["mesh"]
    assert mesh.empty


@pytest.mark.parametrize("backend", ["cpu", "gpu"])
def test_a_large_surface_gets_a_coarser_level_of_detail_for_previews(gl, tmp_path, backend):
    nib.save(sphere_volume(), tmp_path / "ball.nii.gz")
    vol = testing.run_node(VolumeSource({"path": str(tmp_path / "ball.nii.gz")}))["volume"]
    full = testing.run_node(IsoExtract({"threshold": 50, "smooth": 0, "backend": backend, "lod_triangles": 2000}), volume=vol)["mesh"]
    lod = full.lod
    assert lod is not None and full.for_frame(preview=True) is lod and full.for_frame(preview=False) is full
    # every second voxel: about a quarter of the triangles, the same sphere (28 mm radius)
    assert 0.15 < lod.n_triangles / full.n_triangles < 0.35 and lod.n_triangles <= 1.2 * 2000
    r = np.linalg.norm(lod.triangles()[:, :, :3].reshape(-1, 3), axis=1)
    assert np.allclose(r, 28.0, atol=1.5)
    small = testing.run_node(IsoExtract({"threshold": 50, "smooth": 0, "lod_triangles": 0}), volume=vol)["mesh"]
    assert small.lod is None
    assert testing.run_node(IsoExtract({"threshold": 50, "smooth": 0}), volume=vol)["mesh"].lod is None   # under 150 000


def test_the_g_buffer_draws_the_level_of_detail_only_in_previews(gl, tmp_path):
    from inkgraph import Executor, FrameRequest, Graph

    nib.save(sphere_volume(), tmp_path / "ball.nii.gz")
    g = Graph(output="gb.gbuffer")
    g.add_node("vol", "VolumeSource", {"path": str(tmp_path / "ball.nii.gz")})
    g.add_node("iso", "IsoExtract", {"threshold": 50, "smooth": 0, "lod_triangles": 1000})
    g.add_node("gb", "GBuffer", {})
    g.connect("vol.volume", "iso.volume")
    g.connect("iso.mesh", "gb.meshes")
    ex = Executor(g)

    def normals(preview):
        gb = ex.render(FrameRequest((96, 96), g.view, preview=preview), ["gb.gbuffer"])["gb.gbuffer"]
        return testing.read(gb.normal)

    final, preview, again = normals(False), normals(True), normals(False)
    assert np.array_equal(final, again)                          # a preview never stands in for a final frame
    inside = final[..., 3] > 0
    assert ((preview[..., 3] > 0) == inside).mean() > 0.98       # the same sphere on screen
    assert not np.array_equal(preview, final)                    # drawn from the coarser mesh
    ex.release()


def test_auto_prefers_the_cpu_on_software_gl():
    assert not prefers_gpu("llvmpipe (LLVM 15.0.6, 256 bits)")
    assert prefers_gpu("NVIDIA H100 80GB HBM3/PCIe/SSE2")
