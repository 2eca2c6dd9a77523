"""FreeSurfer surfaces (``lh.pial``, ``rh.white``...: no suffix, recognised by their
magic number) through nibabel, placed in scanner RAS mm.

FreeSurfer writes vertices in "tkregister" RAS, the space of its conformed volume
centred on the volume; the surface's volume geometry (its ``vox2ras``) brings them to
the scanner RAS in which NIfTI and MGZ volumes are placed:
``scanner = vox2ras @ inv(vox2ras_tkr) @ tkr``, which for the usual conformed (LIA)
volume is ``tkr + c_ras``.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..errors import DataError, DataWarning
from ._common import nibabel_messages, reason
from ._registry import Reader
from ._surface import checked_surface

__all__ = ["FreeSurferReader", "tkr_to_scanner"]

_TRIANGLE_MAGIC = b"\xff\xff\xfe"


def tkr_to_scanner(meta: dict) -> np.ndarray | None:
    """``(4, 4)`` tkr-RAS to scanner-RAS of a surface's volume geometry (nibabel's
    ``read_geometry(..., read_metadata=True)`` metadata); None when it has none."""
    try:
        dims = np.asarray(meta["volume"], np.float64)
        zooms = np.asarray(meta["voxelsize"], np.float64)
        mdc = np.column_stack([meta["xras"], meta["yras"], meta["zras"]]).astype(np.float64)
        c_ras = np.asarray(meta["cras"], np.float64)
    except (KeyError, TypeError, ValueError):
        return None
    if dims.shape != (3,) or zooms.shape != (3,) or mdc.shape != (3, 3) or c_ras.shape != (3,):
        return None
    # as FreeSurfer (and nibabel's MGHHeader): the centre voxel dims / 2 sits at c_ras ...
    vox2ras = np.eye(4)
    vox2ras[:3, :3] = mdc * zooms
    vox2ras[:3, 3] = c_ras - vox2ras[:3, :3] @ (dims / 2)
    # ... and at 0 in tkr-RAS, whose axes are always those of a conformed LIA volume
    tkr = np.array([[-zooms[0], 0, 0, zooms[0] * dims[0] / 2],
                    [0, 0, zooms[2], -zooms[2] * dims[2] / 2],
                    [0, -zooms[1], 0, zooms[1] * dims[1] / 2],
                    [0, 0, 0, 1.0]])
    return vox2ras @ np.linalg.inv(tkr)


class FreeSurferReader(Reader):
    name = "FreeSurfer"
    kind = "surface"
    suffixes = (".pial", ".white", ".inflated", ".sphere", ".orig", ".smoothwm", ".midthickness")

    def sniff(self, head: bytes) -> bool:
        return head[:3] == _TRIANGLE_MAGIC

    def read(self, path: Path):
        import nibabel as nib

        with nibabel_messages(path), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                verts, faces, meta = nib.freesurfer.read_geometry(str(path), read_metadata=True)
            except Exception as e:
                raise DataError(f"{path}: not a readable FreeSurfer surface ({reason(e)})") from None
        xform = tkr_to_scanner(meta) if meta else None
        verts = np.asarray(verts, np.float64)
        if xform is None:
            warnings.warn(
                f"{path}: has no volume geometry, so its vertices stay in FreeSurfer's tkr-RAS "
                "(c_ras away from the scanner RAS of the subject's volumes)", DataWarning, stacklevel=3)
        else:
            verts = verts @ xform[:3, :3].T + xform[:3, 3]
        return checked_surface(path, verts, faces)
