"""IsoExtract: the compute-shader and scikit-image paths agree (surface, area, outward
normals), and the marching-cubes table is complete and symmetric."""
from __future__ import annotations

import itertools

import nibabel as nib
import numpy as np
import pytest
from scipy.ndimage import map_coordinates
from scipy.spatial import cKDTree

from inkgraph import testing
from inkgraph.nodes import IsoExtract, VolumeSource
from inkgraph.nodes.iso_extract import prefers_gpu
from inkgraph.nodes.mc_tables import CORNERS, EDGES, triangle_counts, triangle_table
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
    # normals: finite, unit, pointing outward (from the inside, above the threshold, to
    # the outside) on both paths, and the same direction at the same place
    normals = {}
    for b, t in tris.items():
        pts, nrm = t[:, :, :3].reshape(-1, 3), t[:, :, 3:].reshape(-1, 3)
        assert np.isfinite(nrm).all()
        length = np.linalg.norm(nrm, axis=1)
        assert np.allclose(length, 1.0, atol=1e-3), (b, length.min(), length.max())
        inner, outer = _sample(vol, pts - 0.5 * voxel * nrm), _sample(vol, pts + 0.5 * voxel * nrm)
        assert (inner > outer).mean() > 0.97, (b, (inner > outer).mean())
        normals[b] = (pts, nrm)
    (p_cpu, n_cpu), (p_gpu, n_gpu) = normals["cpu"], normals["gpu"]
    nearest = cKDTree(p_cpu).query(p_gpu)[1]
    agree = (n_gpu * n_cpu[nearest]).sum(1)
    assert np.median(agree) > 0.98 and (agree > 0.7).mean() > 0.95, (np.median(agree), (agree > 0.7).mean())
    np.testing.assert_allclose(meshes["gpu"].bounds, meshes["cpu"].bounds, atol=2 * voxel)
    return meshes


def _sample(vol, points: np.ndarray) -> np.ndarray:
    """Trilinear values of ``vol`` at world points ``(N, 3)`` mm."""
    ijk = np.linalg.inv(vol.affine) @ np.c_[points, np.ones(len(points))].T
    return map_coordinates(np.asarray(vol.array, np.float32), ijk[:3], order=1, mode="nearest")


def _rotations() -> list[np.ndarray]:
    """The cube's 24 rotations, as integer matrices."""
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            r = np.zeros((3, 3), int)
            r[range(3), perm] = signs
            if round(np.linalg.det(r)) == 1:
                out.append(r)
    return out


def test_the_table_is_complete_and_symmetric():
    t, n = triangle_table(), triangle_counts()
    assert n[0] == n[255] == 0 and n.max() <= 5
    assert (n[1:255] > 0).all()
    assert ((t >= -1) & (t < 12)).all()
    cut = [set(row[row >= 0].tolist()) for row in t]
    for case in range(256):
        inside = [(case >> i) & 1 for i in range(8)]
        # exactly the edges whose corners lie on different sides are cut...
        assert cut[case] == {e for e, (a, b) in enumerate(EDGES) if inside[a] != inside[b]}, case
        # ...so a case and its complement (inside and outside swapped) cut the same edges
        assert cut[case] == cut[255 - case]
    # rotating the cube rotates its case: the same number of triangles on the rotated edges
    corner = {tuple(c): i for i, c in enumerate(CORNERS.tolist())}
    edge = {frozenset(e): i for i, e in enumerate(EDGES)}
    rotations = _rotations()
    assert len(rotations) == 24
    for r in rotations:
        cmap = [corner[tuple((r @ (2 * c - 1) + 1) // 2)] for c in CORNERS]
        emap = [edge[frozenset((cmap[a], cmap[b]))] for a, b in EDGES]
        for case in range(256):
            turned = sum(1 << cmap[i] for i in range(8) if (case >> i) & 1)
            assert n[turned] == n[case] and cut[turned] == {emap[e] for e in cut[case]}, (case, turned)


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
