"""Which source node reads which kind of file: the hint added to an error when a file
of one kind (a GIFTI surface) is given to the source of another (a VolumeSource)."""
from __future__ import annotations

from inkgraph.errors import DataError
from inkgraph.readers import WrongKindError

__all__ = ["SOURCE_OF_KIND", "with_source_hint"]

SOURCE_OF_KIND = {"volume": "VolumeSource", "streamlines": "StreamlinesSource", "surface": "SurfaceSource"}


def with_source_hint(error: WrongKindError) -> DataError:
    """``error`` with the node that reads its file's kind named."""
    node = SOURCE_OF_KIND.get(error.kind)
    return DataError(f"{error}; read it with a {node} node" if node else str(error))
