"""TrackVis ``.trk`` streamlines through nibabel (points in world RAS mm)."""
from __future__ import annotations

from pathlib import Path

from ..errors import DataError
from ._common import nibabel_messages, reason
from ._registry import Reader
from ._streamlines import from_array_sequence, streamlines_data

__all__ = ["TrkReader", "read_nibabel_streamlines"]


def read_nibabel_streamlines(path: Path, suffix: str):
    """Streamlines of a file nibabel's ``streamlines.load`` reads, in world RAS mm."""
    import nibabel as nib

    with nibabel_messages(path):
        try:
            points, lengths = from_array_sequence(nib.streamlines.load(str(path)).streamlines)
        except Exception as e:
            raise DataError(f"{path}: not a readable {suffix} file ({reason(e)})") from None
    return streamlines_data(path, points, lengths)


class TrkReader(Reader):
    name = "TrackVis"
    kind = "streamlines"
    suffixes = (".trk",)

    def sniff(self, head: bytes) -> bool:
        return head[:6] == b"TRACK\0"

    def read(self, path: Path):
        return read_nibabel_streamlines(path, ".trk")
