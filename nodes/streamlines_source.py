"""`StreamlinesSource`: fiber tracts from .trk, .tck (nibabel), .trx (trx-python) or .vtk lines."""
from __future__ import annotations

from pydantic import Field

from inkgraph.errors import DataError
from inkgraph.node import Node, NodeParams, Output
from inkgraph.readers import WrongKindError, file_token, read_streamlines

from ._source_kinds import with_source_hint

__all__ = ["StreamlinesSource"]


class StreamlinesSource(Node):
    """Read streamlines (TrackVis .trk, MRtrix .tck, TRX .trx, VTK .vtk lines) in world RAS millimetres.

    The value is plain numpy; the runtime uploads it once per GL context when FiberRender
    draws it, and keeps it for every frame.
    """

    category = "Sources"
    outputs = {"streamlines": Output("Streamlines", "Polylines in world mm.")}

    class Params(NodeParams):
        path: str = Field("builtin:bundles/all_bundles.trx", min_length=1, description="A .trk, .tck, .trx or .vtk (poly data lines) file.", json_schema_extra={"format": "path", "file_kinds": "streamlines"})

    def _read(self, ctx):
        try:
            return read_streamlines(ctx.resolve_path(self.params.path))
        except WrongKindError as e:
            raise with_source_hint(e) from None

    def check(self, ctx) -> list[str]:
        try:
            self._read(ctx)
        except DataError as e:
            return [str(e)]
        return []

    def cache_token(self, ctx):
        return file_token(ctx.resolve_path(self.params.path))

    def run(self, ctx):
        return {"streamlines": self._read(ctx)}
