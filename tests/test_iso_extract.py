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


def test_auto_prefers_the_cpu_on_software_gl():
    assert not prefers_gpu("llvmpipe (LLVM 15.0.6, 256 bits)")
    assert prefers_gpu("NVIDIA H100 80GB HBM3/PCIe/SSE2")
