"""Geometry helpers shared by nodes: marching cubes in world space, mesh and streamline upload."""
from __future__ import annotations

import numpy as np

from .ports import MeshData, StreamlinesData

__all__ = ["marching_cubes_world", "vertex_normals", "mesh_to_gpu", "hull_points", "winding", "upload_streamlines", "add_preview_lod"]


def marching_cubes_world(array: np.ndarray, affine: np.ndarray, level: float, step: int = 1):
    """Iso-surface of ``array`` at ``level`` in world coordinates (scikit-image).

    Returns
    -------
    verts : (N, 3) float64
    faces : (M, 3) int64
    normals : (N, 3) float64
        Unit normals pointing towards lower values (outwards for a bright object).
    Empty arrays when the level lies outside the data's range.
    """
    from skimage.measure import marching_cubes

    lo, hi = float(np.min(array)), float(np.max(array))
    if not (lo < level < hi):
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 3))
    verts, faces, normals, _ = marching_cubes(array, level=level, step_size=step, allow_degenerate=False)
    m = affine[:3, :3]
    world = verts @ m.T + affine[:3, 3]
    # normals transform with the inverse transpose of the linear part
    n = normals @ np.linalg.inv(m)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    if np.linalg.det(m) < 0:  # a mirrored voxel order flips the winding, not the normals' meaning
        faces = faces[:, ::-1]
    return world, faces.astype(np.int64), n


def vertex_normals(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals of an indexed triangle mesh."""
    tri = verts[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n = np.zeros_like(verts)
    for k in range(3):
        np.add.at(n, faces[:, k], fn)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def mesh_to_gpu(ctx, verts: np.ndarray, faces: np.ndarray, normals: np.ndarray | None, object_id: int, name: str = "") -> MeshData:
    """Upload an indexed mesh, kept indexed, into buffers owned by ``ctx`` (a RunContext)."""
    if normals is None:
        normals = vertex_normals(verts, faces)
    if len(faces) == 0:
        return MeshData(ctx.buffer(reserve=24), 0, np.full((2, 3), np.nan), object_id, name)
    data = np.hstack([verts, normals]).astype(np.float32)
    index = np.ascontiguousarray(faces, np.uint32)
    bounds = np.stack([verts.min(0), verts.max(0)])
    return MeshData(ctx.buffer(data.tobytes()), len(data), bounds, object_id, name,
                    index=ctx.buffer(index.tobytes()), n_indices=index.size, hull=hull_points(verts),
                    winding=winding(verts, faces))


def winding(verts: np.ndarray, faces: np.ndarray) -> int:
    """+1 when the triangles turn counter-clockwise seen from outside (positive signed
    volume), -1 when clockwise, 0 when the mesh encloses no volume (flat or open)."""
    v, f = np.asarray(verts, float), np.asarray(faces, np.int64)
    if not len(f):
        return 0
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    # the sum of det[a, b, c] written out: np.cross on 260 000 rows costs three times as much
    det = (a[:, 0] * (b[:, 1] * c[:, 2] - b[:, 2] * c[:, 1])
           - a[:, 1] * (b[:, 0] * c[:, 2] - b[:, 2] * c[:, 0])
           + a[:, 2] * (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0]))
    volume = float(det.sum()) / 6.0
    used = np.zeros(len(v), bool)
    used[f.ravel()] = True
    extent = float(np.prod(np.ptp(v[used], axis=0)))
    if extent <= 0 or abs(volume) < 1e-3 * extent:
        return 0
    return 1 if volume > 0 else -1


def hull_points(verts: np.ndarray) -> np.ndarray | None:
    """The vertices of the convex hull of ``(N, 3)`` points, or None when it is flat.

    A few hundred points that project, in any view, to the same screen box as the
    whole mesh (qhull takes some 25 ms for 130 000 points, once per mesh).
    """
    from scipy.spatial import ConvexHull, QhullError

    v = np.asarray(verts, float)
    if len(v) < 4:
        return None
    try:
        return v[ConvexHull(v).vertices]
    except (QhullError, ValueError):   # coplanar or degenerate: the bounds' corners serve
        return None


def upload_streamlines(gl, lines: StreamlinesData) -> tuple:
    """Points and segment starts of ``lines`` as two buffers of the moderngl context ``gl``.

    The copy holds the streamlines one after the other in `StreamlinesData.preview_order`,
    points and segments alike, so a preview's prefix of whole streamlines reads one
    contiguous stretch of memory (scattered reads over a million streamlines' points cost
    a CPU rasteriser more than drawing them).  For the runtime's upload cache
    (`inkgraph.gpu.uploads.UploadCache.streamlines`), which owns and releases them.

    Returns
    -------
    points : moderngl.Buffer
        float32 xyz, tightly packed (one zero point when there are none).
    segments : moderngl.Buffer
        uint32 index into ``points`` of the first point of every segment, streamline by
        streamline (`StreamlinesData.segment_cuts` counts them).
    nbytes : int
        The two buffers' size.
    """
    order = lines.preview_order()
    lengths = lines.lengths[order].astype(np.int64)
    offsets = StreamlinesData.offsets_of(lengths)
    total = int(lengths.sum())
    if total:
        src = np.repeat(lines.offsets[order].astype(np.int64) - offsets, lengths) + np.arange(total, dtype=np.int64)
        pts = np.ascontiguousarray(lines.points[src], np.float32)
        del src
    else:
        pts = np.zeros((1, 3), np.float32)
    buf = gl.buffer(pts.tobytes())
    nbytes = pts.nbytes
    del pts   # a million streamlines' points: gone before the segment starts are made
    starts, _ = StreamlinesData(np.zeros((0, 3), np.float32), offsets, lengths).segment_starts()
    if not len(starts):
        starts = np.zeros(1, np.uint32)
    seg = gl.buffer(starts.tobytes())
    return buf, seg, nbytes + starts.nbytes


def add_preview_lod(ctx, mesh: MeshData, array: np.ndarray, affine: np.ndarray, level: float, budget: int) -> MeshData:
    """Give ``mesh`` (the iso-surface of ``array`` at ``level``) a level of detail for previews.

    When the mesh has more than ``budget`` triangles (and ``budget`` > 0), the same
    iso-surface is extracted again every ``k`` voxels (scikit-image's step size), the
    smallest ``k`` >= 2 that brings it about under the budget: a true surface of the
    data, about ``k**2`` times fewer triangles, which `MeshData.for_frame` hands to
    preview frames.  Returns ``mesh``.
    """
    if budget <= 0 or mesh.n_triangles <= budget:
        return mesh
    k = max(2, int(np.ceil(np.sqrt(mesh.n_triangles / budget))))
    verts, faces, normals = marching_cubes_world(array, affine, level, step=k)
    if len(faces):
        mesh.lod = mesh_to_gpu(ctx, verts, faces, normals, mesh.object_id, mesh.name)
    return mesh
