"""FreeSurfer's MGH volumes (``.mgz``, ``.mgh``) through nibabel."""
from __future__ import annotations

from pathlib import Path

from ._registry import Reader
from ._volume import read_nibabel_volume

__all__ = ["MghReader"]


class MghReader(Reader):
    """A 3D volume, or one frame of a 4D file (``volume_index``), in world (scanner) RAS mm."""

    name = "MGH"
    kind = "volume"
    suffixes = (".mgz", ".mgh")

    def read(self, path: Path, volume_index: int | None = None):
        return read_nibabel_volume(path, volume_index, "NIfTI or MGZ")
