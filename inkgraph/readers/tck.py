"""MRtrix ``.tck`` streamlines through nibabel (points in world RAS mm)."""
from __future__ import annotations

from pathlib import Path

from ._registry import Reader
from .trk import read_nibabel_streamlines

__all__ = ["TckReader"]


class TckReader(Reader):
    name = "MRtrix"
    kind = "streamlines"
    suffixes = (".tck",)

    def sniff(self, head: bytes) -> bool:
        return head.startswith(b"mrtrix tracks")

    def read(self, path: Path):
        return read_nibabel_streamlines(path, ".tck")
