"""Volumes through nibabel (NIfTI, Analyze, MGH share this), and how the file stored
their values, for telling a probability map from a percent or byte one."""
from __future__ import annotations

import threading
import warnings
import weakref
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataError, DataWarning
from ..ports import VolumeData
from ._common import nibabel_messages, reason

__all__ = ["StoredValues", "stored_values", "read_nibabel_volume"]


@dataclass(frozen=True)
class StoredValues:
    """How a file stored a volume's voxels: ``value = slope * stored + inter``.

    Attributes
    ----------
    dtype : str
        The voxels' type on disk (``"uint8"``, ``"float32"``...).
    slope, inter : float
        The file's scaling (NIfTI's ``scl_slope``, ``scl_inter``; 1 and 0 when none).
    """

    dtype: str
    slope: float = 1.0
    inter: float = 0.0

    @property
    def is_integer(self) -> bool:
        return np.issubdtype(np.dtype(self.dtype), np.integer)

    def describe(self) -> str:
        """``"uint8"``, ``"uint8 x 0.00392"`` or ``"int16 x 0.01 + 5"``."""
        text = self.dtype
        if self.slope != 1.0:
            text += f" x {self.slope:.3g}"
        if self.inter != 0.0:
            text += f" + {self.inter:.3g}"
        return text


# What each volume a reader made was stored as, by the volume's identity (kept apart
# from VolumeData, which holds the values alone); an entry goes with its volume.
_STORED: dict[int, StoredValues] = {}
_STORED_LOCK = threading.Lock()


def _remember(volume: VolumeData, stored: StoredValues) -> None:
    key = id(volume)
    with _STORED_LOCK:
        _STORED[key] = stored
    weakref.finalize(volume, _forget, key)


def _forget(key: int) -> None:
    with _STORED_LOCK:
        _STORED.pop(key, None)


def stored_values(volume: VolumeData) -> StoredValues | None:
    """How the file ``volume`` was read from stored its voxels; None for a volume made
    in memory (or derived, as a smoothed copy)."""
    with _STORED_LOCK:
        return _STORED.get(id(volume))


def read_nibabel_volume(path: Path, volume_index: int | None, what: str, load=None) -> VolumeData:
    """Read a 3D volume (or one volume of a 4D file) placed in world RAS mm.

    ``what`` names the formats in a message (``"NIfTI or MGZ"``); ``load`` opens the
    image (default ``nibabel.load``, which goes by the file name).

    Raises
    ------
    DataError
        Corrupt or truncated file; a 4D file without ``volume_index``; an index out of
        range; a singular or non-finite affine.
    """
    import nibabel as nib

    with nibabel_messages(path):
        try:
            img = (load or nib.load)(str(path))
        except Exception as e:
            raise DataError(f"{path}: not a readable {what} volume ({reason(e)})") from None
        if not hasattr(img, "dataobj") or not hasattr(img, "affine"):
            raise DataError(f"{path}: is not a volume image")
        shape = tuple(int(s) for s in img.shape)
        if len(shape) < 3:
            raise DataError(f"{path}: has {len(shape)} dimensions {shape}; a volume needs 3")
        extra = shape[3:]
        while extra and extra[-1] == 1:
            extra = extra[:-1]
        if len(extra) > 1:
            raise DataError(f"{path}: has shape {shape}; only 3D volumes and 4D series are read")
        affine = np.asarray(img.affine, dtype=np.float64)
        if not np.all(np.isfinite(affine)):
            raise DataError(f"{path}: affine has non-finite entries")
        if abs(np.linalg.det(affine[:3, :3])) < 1e-9:
            raise DataError(f"{path}: affine is singular (voxel sizes of zero?)")
        try:
            if extra:
                n = extra[0]
                if volume_index is None:
                    raise DataError(f"{path}: is a 4D series of {n} volumes; set 'volume_index' (0 to {n - 1})")
                if not 0 <= volume_index < n:
                    raise DataError(f"{path}: volume_index {volume_index} is out of range (0 to {n - 1})")
                data = np.asarray(img.dataobj[..., volume_index], dtype=np.float32)
            else:
                if volume_index not in (None, 0):
                    raise DataError(f"{path}: volume_index {volume_index} given for a 3D volume")
                data = np.asarray(img.dataobj, dtype=np.float32).reshape(shape[:3])
        except DataError:
            raise
        except (EOFError, OSError, zlib.error, ValueError) as e:
            raise DataError(f"{path}: truncated or corrupt voxel data ({reason(e)})") from None
        slope = getattr(img.dataobj, "slope", 1.0)
        inter = getattr(img.dataobj, "inter", 0.0)
        stored = StoredValues(
            np.dtype(img.get_data_dtype()).name,
            float(slope) if slope is not None and np.isfinite(slope) else 1.0,
            float(inter) if inter is not None and np.isfinite(inter) else 0.0,
        )
    bad = ~np.isfinite(data)
    if bad.any():
        warnings.warn(f"{path}: {int(bad.sum())} NaN or infinite voxels are treated as 0", DataWarning, stacklevel=4)
        data = np.where(bad, 0.0, data).astype(np.float32)
    volume = VolumeData(np.ascontiguousarray(data), affine, str(path))
    _remember(volume, stored)
    return volume
