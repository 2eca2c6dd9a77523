"""`StreamlinesSource`: fiber tracts from .trk, .tck (nibabel) or .trx (trx-python)."""
from __future__ import annotations

from pydantic import Field

from inkgraph.errors import DataError
from inkgraph.meshes import streamlines_to_gpu
from inkgraph.node import Node, NodeParams, Output
from inkgraph.readers import file_token, read_streamlines

__all__ = ["StreamlinesSource"]


class StreamlinesSource(Node):
    """Read streamlines (TrackVis .trk, MRtrix .tck, TRX .trx) in world RAS millimetres.

    The points are uploaded to the GPU once; they stay there for every frame.
    """

    category = "Sources"
    outputs = {"streamlines": Output("Streamlines", "Polylines in world mm, points on the GPU.")}

    class Params(NodeParams):
        path: str = Field("builtin:bundles/all_bundles.trx", min_length=1, description="A .trk, .tck or .trx file.", json_schema_extra={"format": "path", "file_kinds": "streamlines"})

    def check(self, ctx) -> list[str]:
        try:
            read_streamlines(ctx.resolve_path(self.params.path))
        except DataError as e:
            return [str(e)]
        return []

    def cache_token(self, ctx):
        return file_token(ctx.resolve_path(self.params.path))

    def run(self, ctx):
        return {"streamlines": streamlines_to_gpu(ctx, read_streamlines(ctx.resolve_path(self.params.path)))}
