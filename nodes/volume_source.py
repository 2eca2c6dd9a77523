"""`VolumeSource`: a NIfTI or MGZ volume placed in world RAS mm by its affine."""
from __future__ import annotations

from typing import Optional

from pydantic import Field

from inkgraph.errors import DataError
from inkgraph.node import Node, NodeParams, Output
from inkgraph.readers import WrongKindError, file_token, read_volume

from ._source_kinds import with_source_hint

__all__ = ["VolumeSource"]


class VolumeSource(Node):
    """Read a scalar volume (NIfTI or MGZ, any voxel order) into world RAS millimetres.

    A 4D file needs ``volume_index``.  ``builtin:`` paths name the bundled dataset.  A
    surface or streamline file is refused with the source node that reads it.
    """

    category = "Sources"
    outputs = {"volume": Output("Volume", "The volume with its voxel-to-world affine.")}

    class Params(NodeParams):
        path: str = Field("builtin:icbm152_2009a/t1.nii.gz", min_length=1, description="NIfTI (.nii, .nii.gz) or MGZ file.", json_schema_extra={"format": "path", "file_kinds": "volume"})
        volume_index: Optional[int] = Field(None, ge=0, description="Which volume of a 4D file to read.")

    def _read(self, ctx):
        try:
            return read_volume(ctx.resolve_path(self.params.path), self.params.volume_index)
        except WrongKindError as e:
            raise with_source_hint(e) from None

    def check(self, ctx) -> list[str]:
        try:
            self._read(ctx)
        except DataError as e:
            return [str(e)]
        return []

    def inspect(self, ctx):
        """The volume, read without a GPU (the read is cached for the run)."""
        try:
            return {"volume": self._read(ctx)}
        except DataError:
            return None

    def cache_token(self, ctx):
        return file_token(ctx.resolve_path(self.params.path))

    def run(self, ctx):
        return {"volume": self._read(ctx)}
