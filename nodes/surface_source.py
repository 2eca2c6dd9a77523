"""`SurfaceSource`: a segmented surface from GIFTI, FreeSurfer, or a label volume."""
from __future__ import annotations

from typing import Optional

import numpy as np
from pydantic import Field

from inkgraph.errors import DataError
from inkgraph.meshes import add_preview_lod, marching_cubes_world, mesh_to_gpu
from inkgraph.node import Node, NodeParams, Output
from inkgraph.readers import WrongKindError, file_token, looks_like_volume, read_surface, read_volume

from ._source_kinds import with_source_hint

__all__ = ["SurfaceSource"]


class SurfaceSource(Node):
    """Read a surface: GIFTI (.gii), FreeSurfer (lh.pial...), VTK (.vtk), or a label/mask volume.

    A volume is turned into a surface by marching cubes around the voxels equal to
    ``label`` (or all non-zero voxels), optionally smoothed first (the paper smoothed
    its tumour, §4.2).  A volume of non-integer values (a float T1, a probability map) is
    refused unless ``label`` is set: its iso-surface is VolumeSource plus IsoExtract.
    FreeSurfer surfaces are placed in scanner RAS by their volume geometry.
    """

    category = "Sources"
    outputs = {"mesh": Output("Mesh", "Indexed triangles in world mm.")}

    class Params(NodeParams):
        path: str = Field("builtin:synthetic/skull_synthetic.nii.gz", min_length=1, description="GIFTI (.gii), FreeSurfer surface (lh.pial), VTK poly data (.vtk), or NIfTI/MGZ label or mask volume.", json_schema_extra={"format": "path", "file_kinds": "surface"})
        label: Optional[int] = Field(None, description="For a label volume: the label to extract (default: every non-zero voxel).")
        smooth: float = Field(1.0, ge=0, le=10, description="For a volume: Gaussian smoothing of the mask before extraction, in voxels.")
        object_id: int = Field(2, ge=1, le=255, description="Object id written into the G-buffer.")
        lod_triangles: int = Field(
            150_000, ge=0, le=100_000_000,
            description="For a volume: level of detail, as IsoExtract's (interactive previews draw a surface "
            "extracted every few voxels when the full one has more triangles); 0 = always full detail.",
        )

    def _mask(self, path):
        vol = read_volume(path)
        if self.params.label is None:
            fractional = vol.cached(("fractional voxels",), lambda: int(np.count_nonzero(vol.array != np.round(vol.array))))
            if fractional:
                lo, hi = float(vol.array.min()), float(vol.array.max())
                raise DataError(
                    f"{path}: is a scalar volume ({fractional} voxels of non-integer value, {lo:g} to {hi:g}), "
                    "not a label or mask volume; for its iso-surface read it with a VolumeSource node and "
                    "extract it with an IsoExtract node (a probability map: IsoExtract with 'scale' auto), "
                    "or set 'label'"
                )
        mask = (vol.array == self.params.label) if self.params.label is not None else (vol.array != 0)
        if not mask.any():
            what = f"label {self.params.label}" if self.params.label is not None else "non-zero voxels"
            raise DataError(f"{path}: has no {what}")
        return vol, mask

    def check(self, ctx) -> list[str]:
        path = ctx.resolve_path(self.params.path)
        try:
            if looks_like_volume(path):
                self._mask(path)
            else:
                self._surface(path)
        except DataError as e:
            return [str(e)]
        return []

    @staticmethod
    def _surface(path):
        try:
            return read_surface(path)
        except WrongKindError as e:
            raise with_source_hint(e) from None

    def cache_token(self, ctx):
        return file_token(ctx.resolve_path(self.params.path))

    def run(self, ctx):
        path = ctx.resolve_path(self.params.path)
        if looks_like_volume(path):
            vol, mask = self._mask(path)
            field = mask.astype(np.float32)
            if self.params.smooth > 0:
                from scipy.ndimage import gaussian_filter

                field = gaussian_filter(field, self.params.smooth)
            field = np.pad(field, 1)  # close the surface where the mask touches the grid's edge
            affine = vol.affine.copy()
            affine[:3, 3] -= affine[:3, :3] @ np.ones(3)
            verts, faces, normals = marching_cubes_world(field, affine, 0.5)
            mesh = mesh_to_gpu(ctx, verts, faces, normals, self.params.object_id, self.id)
            return {"mesh": add_preview_lod(ctx, mesh, field, affine, 0.5, self.params.lod_triangles)}
        verts, faces = self._surface(path)
        return {"mesh": mesh_to_gpu(ctx, verts, faces, None, self.params.object_id, self.id)}
