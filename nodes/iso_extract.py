"""`IsoExtract`: the iso-surface of a volume at a threshold (paper §3.2.1)."""
from __future__ import annotations

from pydantic import Field

from inkgraph.meshes import marching_cubes_world, mesh_to_gpu
from inkgraph.node import Input, Node, NodeParams, Output

__all__ = ["IsoExtract"]


class IsoExtract(Node):
    """Extract the iso-surface of a volume as a GPU triangle soup.

    The result is cached until the threshold (or the volume) changes, as the paper
    caches its geometry-shader output with transform feedback.  This is the
    scikit-image marching-cubes path; a threshold outside the data gives an empty
    mesh and a warning.
    """

    category = "Geometry"
    inputs = {"volume": Input("Volume", description="The scalar volume.")}
    outputs = {"mesh": Output("Mesh", "Triangle soup in world mm with outward normals.")}

    class Params(NodeParams):
        threshold: float = Field(60.0, description="Iso-value: the surface separates values above from below.")
        smooth: float = Field(1.0, ge=0, le=10, description="Gaussian smoothing of the volume before extraction, in voxels (0 = none); removes voxel terraces.")
        step: int = Field(1, ge=1, le=8, description="Voxel step of marching cubes (2 = coarser, 8x fewer triangles).")
        object_id: int = Field(1, ge=1, le=255, description="Object id written into the G-buffer.")

    def run(self, ctx, volume):
        p = self.params
        array = volume.array
        if p.smooth > 0:
            from scipy.ndimage import gaussian_filter

            array = gaussian_filter(array, p.smooth, mode="nearest")
        verts, faces, normals = marching_cubes_world(array, volume.affine, p.threshold, p.step)
        if len(faces) == 0:
            ctx.warn(f"threshold {p.threshold} lies outside the volume's values; the surface is empty")
        return {"mesh": mesh_to_gpu(ctx, verts, faces, normals, p.object_id, self.id)}
