"""GIFTI surfaces (``.gii``, ``.surf.gii``) through nibabel: the first point set and
the first triangle array, coordinates taken as world RAS mm."""
from __future__ import annotations

from pathlib import Path

from ..errors import DataError
from ._common import nibabel_messages, reason
from ._registry import Reader
from ._surface import checked_surface

__all__ = ["GiftiReader"]


class GiftiReader(Reader):
    name = "GIFTI"
    kind = "surface"
    suffixes = (".gii", ".surf.gii")

    def sniff(self, head: bytes) -> bool:
        return head.lstrip().startswith(b"<?xml") and b"<GIFTI" in head

    def read(self, path: Path):
        import nibabel as nib

        with nibabel_messages(path):
            try:
                img = nib.load(str(path))
                darrays = img.darrays
            except Exception as e:
                raise DataError(f"{path}: not a readable GIFTI surface ({reason(e)})") from None
            pts = [d for d in darrays if d.intent == nib.nifti1.intent_codes["NIFTI_INTENT_POINTSET"]]
            tris = [d for d in darrays if d.intent == nib.nifti1.intent_codes["NIFTI_INTENT_TRIANGLE"]]
            if not pts:
                raise DataError(f"{path}: GIFTI file has no point set (NIFTI_INTENT_POINTSET)")
            if not tris:
                raise DataError(f"{path}: GIFTI file has no triangles (NIFTI_INTENT_TRIANGLE); it is not a surface")
            return checked_surface(path, pts[0].data, tris[0].data)
