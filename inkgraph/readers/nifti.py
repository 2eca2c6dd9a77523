"""NIfTI-1/2 and Analyze volumes (``.nii``, ``.nii.gz``, ``.img``/``.hdr``) through nibabel."""
from __future__ import annotations

from pathlib import Path

from ._registry import Reader
from ._volume import read_nibabel_volume

__all__ = ["NiftiReader"]


class NiftiReader(Reader):
    """A 3D volume, or one volume of a 4D series (``volume_index``), in world RAS mm."""

    name = "NIfTI"
    kind = "volume"
    suffixes = (".nii", ".nii.gz", ".img", ".hdr", ".img.gz", ".hdr.gz")

    def sniff(self, head: bytes) -> bool:
        # NIfTI-1 keeps its magic at byte 344, NIfTI-2 at byte 4
        return head[344:348] in (b"n+1\0", b"ni1\0") or head[4:8] in (b"n+2\0", b"ni2\0")

    def read(self, path: Path, volume_index: int | None = None):
        named = path.name.lower().endswith(self.suffixes)
        return read_nibabel_volume(path, volume_index, "NIfTI or MGZ", None if named else _load_single_file)


def _load_single_file(path: str):
    """A one-file NIfTI whose name nibabel does not recognise (found by its magic)."""
    import gzip

    import nibabel as nib

    with open(path, "rb") as f:
        raw = f.read()
    if raw[:2] == b"\x1f\x8b":
        raw = gzip.decompress(raw)
    cls = nib.Nifti2Image if raw[4:8] in (b"n+2\0", b"ni2\0") else nib.Nifti1Image
    return cls.from_bytes(raw)
