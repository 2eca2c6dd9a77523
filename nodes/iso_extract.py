"""`IsoExtract`: the iso-surface of a volume at a threshold (paper §3.2.1)."""
from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field

from inkgraph.meshes import add_preview_lod, marching_cubes_world, mesh_to_gpu
from inkgraph.node import Input, Node, NodeParams, Output
from inkgraph.ports import MeshData, index_box_corners
from inkgraph.value_scale import ValuesOrScaleParam, infer_scale, scale_field

from .mc_tables import triangle_table

__all__ = ["IsoExtract", "prefers_gpu"]

_SOFTWARE = ("llvmpipe", "softpipe", "swiftshader", "software")


def prefers_gpu(renderer: str) -> bool:
    """Whether the compute-shader path should be the default on this renderer.

    On a software rasteriser (Mesa's llvmpipe) scikit-image's C marching cubes is faster
    than a compute shader emulated on the same CPU cores (benchmarks/iso_extract_bench.py);
    on a hardware GPU the compute shader wins.
    """
    r = renderer.lower()
    return not any(s in r for s in _SOFTWARE)


class IsoExtract(Node):
    """Extract the iso-surface of a volume as a GPU triangle mesh.

    Two paths that agree: marching cubes in a compute shader, or scikit-image's
    marching cubes on the CPU (the reference and fallback).  ``backend='auto'`` picks
    the faster where it runs.  The result is cached until the threshold (or the
    volume) changes, as the paper caches its transform-feedback output.  A threshold
    outside the data gives an empty mesh and a warning.

    The threshold is in the volume's own units (a T1's intensity) unless ``scale``
    says it is a fraction of a map's full scale: with ``scale='auto'`` the surface of a
    probability map at 0.5 is the same whether the file holds 0-1, percent or bytes.
    """

    category = "Geometry"
    inputs = {"volume": Input("Volume", description="The scalar volume.")}
    outputs = {"mesh": Output("Mesh", "Triangles in world mm with outward normals (indexed from scikit-image, a soup from the compute shader).")}

    class Params(NodeParams):
        threshold: float = Field(60.0, description="Iso-value: the surface separates values above from below (in the volume's units, or a fraction of its full scale: see scale).")
        scale: ValuesOrScaleParam = scale_field("values", "threshold", allow_values=True)
        smooth: float = Field(1.0, ge=0, le=10, description="Gaussian smoothing of the volume before extraction, in voxels (0 = none); removes voxel terraces.")
        step: int = Field(1, ge=1, le=8, description="Voxel step (2 = coarser, about 4x fewer triangles).")
        backend: Literal["auto", "gpu", "cpu"] = Field("auto", description="Compute shader, scikit-image, or whichever is faster here.")
        object_id: int = Field(1, ge=1, le=255, description="Object id written into the G-buffer.")
        lod_triangles: int = Field(
            150_000, ge=0, le=100_000_000,
            description="Level of detail: a surface of more triangles is also extracted every few voxels, "
            "to about this many, and interactive previews (the editor) draw that one; 0 = always full detail. "
            "Final renders draw the full surface.",
        )

    def iso_value(self, volume, warn=None) -> float:
        """The iso-value in ``volume``'s units: ``threshold``, or that fraction of its full scale."""
        p = self.params
        if p.scale == "values":
            return p.threshold
        found = infer_scale(volume, p.scale, param="scale")
        if found.warning and warn is not None:
            warn(f"volume {volume.source or '(in memory)'}: {found.warning}")
        return found.of(p.threshold)

    def notes(self, ctx, volume=None) -> list[str]:
        """What ``scale`` made of the threshold, for `inkgraph validate`."""
        p = self.params
        if p.scale == "values" or volume is None:
            return []
        found = infer_scale(volume, p.scale, param="scale")
        if found.warning:
            ctx.warn(f"volume {volume.source or '(in memory)'}: {found.warning}")
        return [f"volume {volume.source or '(in memory)'}: {found.why}: {found.describe()}; "
                f"the iso-surface at {p.threshold:g} of it ({found.of(p.threshold):g})"]

    def run(self, ctx, volume):
        p = self.params
        iso = self.iso_value(volume, ctx.warn)
        array = volume.smoothed(p.smooth).array
        affine = volume.affine
        if p.step > 1:
            array = np.ascontiguousarray(array[:: p.step, :: p.step, :: p.step])
            affine = affine @ np.diag([p.step, p.step, p.step, 1.0])
        lo, hi = float(array.min()), float(array.max())
        if not (lo < iso < hi):
            what = f"threshold {p.threshold}" if p.scale == "values" else f"threshold {p.threshold} of the full scale ({iso:g})"
            ctx.warn(f"{what} lies outside the volume's values ({lo:g} to {hi:g}); the surface is empty")
            return {"mesh": mesh_to_gpu(ctx, np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 3)), p.object_id, self.id)}
        use_gpu = p.backend == "gpu" or (p.backend == "auto" and prefers_gpu(ctx.gpu.renderer))
        if use_gpu:
            mesh = self._gpu(ctx, array, affine, iso)
        else:
            verts, faces, normals = marching_cubes_world(array, affine, iso)
            mesh = mesh_to_gpu(ctx, verts, faces, normals, p.object_id, self.id)
        return {"mesh": add_preview_lod(ctx, mesh, array, affine, iso, p.lod_triangles)}

    def _gpu(self, ctx, array: np.ndarray, affine: np.ndarray, iso: float) -> MeshData:
        p = self.params
        gl = ctx.ctx
        tex = gl.texture3d(array.shape, 1, np.asfortranarray(array, dtype="f4").tobytes(order="F"), dtype="f4")
        prog = ctx.program("marching_cubes")
        table = gl.buffer(triangle_table().tobytes())
        counter = gl.buffer(np.zeros(1, "u4").tobytes())
        try:
            cells = np.array(array.shape) - 1
            tex.use(0)
            prog["t_volume"].value = 0
            prog["u_cells"].value = tuple(int(c) for c in cells)
            prog["u_iso"].value = iso
            prog["u_affine"].write(np.ascontiguousarray(affine.T, "f4").tobytes())
            prog["u_normal_matrix"].write(np.ascontiguousarray(np.linalg.inv(affine[:3, :3]), "f4").tobytes())
            table.bind_to_storage_buffer(0)
            counter.bind_to_storage_buffer(1)
            groups = tuple(int(math.ceil(c / 4)) for c in cells)
            prog["u_pass"].value = 0
            prog.run(*groups)
            # the triangle count sizes the output buffer and the draw call: 4 bytes back
            n = int(np.frombuffer(counter.read(), "u4")[0])
            out = ctx.buffer(reserve=max(n * 3 * 24, 24))
            counter.write(np.zeros(1, "u4").tobytes())
            out.bind_to_storage_buffer(2)
            prog["u_pass"].value = 1
            prog.run(*groups)
            gl.memory_barrier()
        finally:
            tex.release()
            table.release()
            counter.release()
        # bounds from the voxels above the threshold (CPU-born data), one voxel of slack
        idx = np.argwhere(array > iso)
        world = index_box_corners(affine, idx.min(0) - 1, idx.max(0) + 1)
        return MeshData(out, n * 3, np.stack([world.min(0), world.max(0)]), p.object_id, self.id)
