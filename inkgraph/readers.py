"""Data readers: volumes (NIfTI, MGZ) and surfaces through nibabel, streamlines
through nibabel (.trk, .tck) and trx-python (.trx).  Every failure is a
:class:`~inkgraph.errors.DataError` naming the file.

Reads are cached by path, size and modification time, so validating a graph and
then rendering it reads each file once.
"""
from __future__ import annotations

import warnings
import zlib
from collections import OrderedDict
from pathlib import Path

import numpy as np

from .errors import DataError, DataWarning
from .ports import StreamlinesData, VolumeData

__all__ = ["read_volume", "read_streamlines", "read_surface", "file_token", "VOLUME_SUFFIXES", "STREAMLINE_SUFFIXES", "SURFACE_SUFFIXES"]

VOLUME_SUFFIXES = (".nii", ".nii.gz", ".mgz", ".mgh", ".img", ".hdr")
STREAMLINE_SUFFIXES = (".trk", ".tck", ".trx")
SURFACE_SUFFIXES = (".gii", ".surf.gii")
_FREESURFER_NAMES = ("pial", "white", "inflated", "sphere", "orig", "smoothwm", "midthickness")
_CACHE: "OrderedDict[tuple, object]" = OrderedDict()
_CACHE_SIZE = 8


def file_token(path: Path) -> tuple:
    """``(path, size, mtime_ns)``: changes whenever the file does."""
    try:
        st = Path(path).stat()
    except OSError:
        return (str(path), None, None)
    return (str(path), st.st_size, st.st_mtime_ns)


def _cached(key: tuple, load):
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    value = load()
    _CACHE[key] = value
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return value


def _require_file(path: Path) -> None:
    if not path.exists():
        raise DataError(f"{path}: no such file")
    if path.is_dir():
        raise DataError(f"{path}: is a folder, not a data file")


def _suffix(path: Path) -> str:
    name = path.name.lower()
    for s in (".nii.gz", ".surf.gii") + STREAMLINE_SUFFIXES + VOLUME_SUFFIXES + (".gii",):
        if name.endswith(s):
            return s
    return path.suffix.lower()


def read_volume(path: str | Path, volume_index: int | None = None) -> VolumeData:
    """Read a 3D volume (or one volume of a 4D file) placed in world RAS mm.

    Raises
    ------
    DataError
        Missing, corrupt or truncated file; a 4D file without ``volume_index``; an
        index out of range; a singular or non-finite affine.
    """
    path = Path(path)
    _require_file(path)
    return _cached(("volume", file_token(path), volume_index), lambda: _read_volume(path, volume_index))


def _read_volume(path: Path, volume_index: int | None) -> VolumeData:
    import nibabel as nib

    try:
        img = nib.load(str(path))
    except Exception as e:
        raise DataError(f"{path}: not a readable NIfTI or MGZ volume ({_reason(e)})") from None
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
        raise DataError(f"{path}: truncated or corrupt voxel data ({_reason(e)})") from None
    affine = np.asarray(img.affine, dtype=np.float64)
    if not np.all(np.isfinite(affine)):
        raise DataError(f"{path}: affine has non-finite entries")
    if abs(np.linalg.det(affine[:3, :3])) < 1e-9:
        raise DataError(f"{path}: affine is singular (voxel sizes of zero?)")
    bad = ~np.isfinite(data)
    if bad.any():
        warnings.warn(f"{path}: {int(bad.sum())} NaN or infinite voxels are treated as 0", DataWarning, stacklevel=3)
        data = np.where(bad, 0.0, data).astype(np.float32)
    return VolumeData(np.ascontiguousarray(data), affine, str(path))


def read_streamlines(path: str | Path) -> StreamlinesData:
    """Read .trk, .tck or .trx streamlines in world RAS mm.

    Streamlines with non-finite points are dropped with a warning; single-point
    streamlines are kept (they draw as dots).
    """
    path = Path(path)
    _require_file(path)
    return _cached(("streamlines", file_token(path)), lambda: _read_streamlines(path))


def _read_streamlines(path: Path) -> StreamlinesData:
    suffix = _suffix(path)
    if suffix not in STREAMLINE_SUFFIXES:
        raise DataError(f"{path}: unsupported streamline format {suffix!r} (use .trk, .tck or .trx)")
    try:
        if suffix == ".trx":
            import trx.trx_file_memmap as tmm

            trx = tmm.load(str(path))
            try:
                seq = trx.streamlines
                points = np.array(seq._data, dtype=np.float32)
                offsets = np.array(seq._offsets, dtype=np.int64)
                lengths = np.array(seq._lengths, dtype=np.int64)
            finally:
                trx.close()
        else:
            import nibabel as nib

            tract = nib.streamlines.load(str(path))
            seq = tract.streamlines
            points = np.asarray(seq.get_data(), dtype=np.float32)
            lengths = np.asarray(seq._lengths, dtype=np.int64)
            offsets = StreamlinesData.offsets_of(lengths)
    except DataError:
        raise
    except Exception as e:
        raise DataError(f"{path}: not a readable {suffix} file ({_reason(e)})") from None
    points = points.reshape(-1, 3)
    if len(lengths) and not np.all(np.isfinite(points)):
        bad = ~np.isfinite(points).all(axis=1)
        per = np.add.reduceat(bad.astype(np.int64), offsets) if len(points) else np.zeros(0)
        keep = per == 0
        warnings.warn(f"{path}: dropped {int((~keep).sum())} streamlines with NaN or infinite points", DataWarning, stacklevel=3)
        parts = [points[o : o + n] for o, n, k in zip(offsets, lengths, keep) if k]
        lengths = lengths[keep]
        points = np.concatenate(parts) if parts else np.zeros((0, 3), np.float32)
        offsets = StreamlinesData.offsets_of(lengths)
    if len(lengths) == 0:
        warnings.warn(f"{path}: holds no streamlines", DataWarning, stacklevel=3)
    return StreamlinesData(np.ascontiguousarray(points), offsets, lengths, None, str(path))


def read_surface(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a GIFTI or FreeSurfer surface: ``(vertices (N, 3) mm, faces (M, 3) int)``."""
    path = Path(path)
    _require_file(path)
    return _cached(("surface", file_token(path)), lambda: _read_surface(path))


def _read_surface(path: Path) -> tuple[np.ndarray, np.ndarray]:
    import nibabel as nib

    suffix = _suffix(path)
    try:
        if suffix in (".gii", ".surf.gii"):
            img = nib.load(str(path))
            pts = [d for d in img.darrays if d.intent == nib.nifti1.intent_codes["NIFTI_INTENT_POINTSET"]]
            tris = [d for d in img.darrays if d.intent == nib.nifti1.intent_codes["NIFTI_INTENT_TRIANGLE"]]
            if not pts:
                raise DataError(f"{path}: GIFTI file has no point set (NIFTI_INTENT_POINTSET)")
            if not tris:
                raise DataError(f"{path}: GIFTI file has no triangles (NIFTI_INTENT_TRIANGLE); it is not a surface")
            verts = np.asarray(pts[0].data, dtype=np.float64)
            faces = np.asarray(tris[0].data, dtype=np.int64)
        else:
            verts, faces, meta = nib.freesurfer.read_geometry(str(path), read_metadata=True)
            verts = np.asarray(verts, np.float64)
            if meta and "cras" in meta:  # FreeSurfer stores tkr-RAS; c_ras brings it to scanner RAS
                verts = verts + np.asarray(meta["cras"], np.float64)
            faces = np.asarray(faces, np.int64)
    except DataError:
        raise
    except Exception as e:
        raise DataError(f"{path}: not a readable GIFTI or FreeSurfer surface ({_reason(e)})") from None
    if verts.ndim != 2 or verts.shape[1] != 3:
        raise DataError(f"{path}: vertices have shape {verts.shape}, expected (N, 3)")
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
        raise DataError(f"{path}: has no triangles")
    if faces.min() < 0 or faces.max() >= len(verts):
        raise DataError(f"{path}: triangle indices out of range (0 to {len(verts) - 1})")
    if not np.all(np.isfinite(verts)):
        raise DataError(f"{path}: vertices have NaN or infinite coordinates")
    return verts, faces


def looks_like_volume(path: Path) -> bool:
    return _suffix(Path(path)) in VOLUME_SUFFIXES


def _reason(e: Exception) -> str:
    msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
    return msg[:200]
