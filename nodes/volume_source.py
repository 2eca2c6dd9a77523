"""`VolumeSource`: a NIfTI or MGZ volume placed in world RAS mm by its affine."""
from __future__ import annotations

from typing import Optional

from pydantic import Field

from inkgraph.errors import DataError
from inkgraph.node import Node, NodeParams, Output
from inkgraph.readers import file_token, read_volume

__all__ = ["VolumeSource"]


class VolumeSource(Node):
    """Read a scalar volume (NIfTI or MGZ, any voxel order) into world RAS millimetres.

    A 4D file needs ``volume_index``.  ``builtin:`` paths name the bundled dataset.
    """

    category = "Sources"
    outputs = {"volume": Output("Volume", "The volume with its voxel-to-world affine.")}

    class Params(NodeParams):
        path: str = Field("builtin:icbm152_2009a/t1.nii.gz", min_length=1, description="NIfTI (.nii, .nii.gz) or MGZ file.", json_schema_extra={"format": "path", "file_kinds": "volume"})
        volume_index: Optional[int] = Field(None, ge=0, description="Which volume of a 4D file to read.")

    def check(self, ctx) -> list[str]:
        try:
            read_volume(ctx.resolve_path(self.params.path), self.params.volume_index)
        except DataError as e:
            return [str(e)]
        return []

    def cache_token(self, ctx):
        return file_token(ctx.resolve_path(self.params.path))

    def run(self, ctx):
        vol = read_volume(ctx.resolve_path(self.params.path), self.params.volume_index)
        return {"volume": vol}
