"""Data readers: volumes, streamlines and surfaces, one small module per format.

A file goes to the reader whose suffix its name ends with, else to the one that
recognises its first bytes (FreeSurfer's ``lh.pial`` has no suffix); see
`inkgraph.readers._registry`.  Built in:

=============  ===========  =====================================================
kind           module       formats
=============  ===========  =====================================================
volume         nifti        NIfTI-1/2, Analyze (.nii, .nii.gz, .img/.hdr)
volume         mgh          FreeSurfer MGH (.mgz, .mgh)
streamlines    trk, tck     TrackVis .trk, MRtrix .tck (nibabel)
streamlines    trx          TRX .trx (trx-python)
streamlines    vtk          legacy VTK poly data lines (.vtk)
surface        gifti        GIFTI (.gii, .surf.gii)
surface        freesurfer   FreeSurfer surfaces (lh.pial, rh.white ...)
surface        vtk          legacy VTK poly data polygons (.vtk)
=============  ===========  =====================================================

Adding a format is one module with a `Reader` subclass and one entry under the
``inkgraph.readers`` entry-point group.  Every failure is a
:class:`~inkgraph.errors.DataError` naming the file; a file of another kind (a
surface given as a volume) raises its subclass `WrongKindError`.

Reads are cached by kind, path, size and modification time (and the options, such as
a 4D file's volume index), at most eight at a time, so validating a graph and then
rendering it reads each file once.
"""
from __future__ import annotations

from pathlib import Path

from ..errors import DataError
from ..ports import StreamlinesData, VolumeData
from ._common import _CACHE, cached, file_token, require_file
from ._registry import ENTRY_POINT_GROUP, KINDS, Reader, ReaderRegistry, WrongKindError, default_readers
from ._volume import StoredValues, stored_values

__all__ = [
    "read_volume",
    "read_streamlines",
    "read_surface",
    "file_token",
    "looks_like_volume",
    "stored_values",
    "StoredValues",
    "Reader",
    "ReaderRegistry",
    "WrongKindError",
    "default_readers",
    "KINDS",
    "ENTRY_POINT_GROUP",
    "VOLUME_SUFFIXES",
    "STREAMLINE_SUFFIXES",
    "SURFACE_SUFFIXES",
]


def _read(kind: str, path: str | Path, **options):
    path = Path(path)
    require_file(path)
    key = (kind, file_token(path)) + tuple(v for _, v in sorted(options.items()))
    return cached(key, lambda: default_readers().find(path, kind).read(path, **options))


def read_volume(path: str | Path, volume_index: int | None = None) -> VolumeData:
    """Read a 3D volume (or one volume of a 4D file) placed in world RAS mm.

    Raises
    ------
    DataError
        Missing, corrupt or truncated file; a 4D file without ``volume_index``; an
        index out of range; a singular or non-finite affine.
    WrongKindError
        A surface or streamline file.
    """
    return _read("volume", path, volume_index=volume_index)


def read_streamlines(path: str | Path) -> StreamlinesData:
    """Read streamlines (.trk, .tck, .trx, .vtk lines) in world RAS mm.

    Streamlines with non-finite points are dropped with a warning; single-point
    streamlines are kept (they draw as dots).
    """
    return _read("streamlines", path)


def read_surface(path: str | Path):
    """Read a surface (GIFTI, FreeSurfer, VTK polygons): ``(vertices (N, 3) mm, faces (M, 3) int)``."""
    return _read("surface", path)


def looks_like_volume(path: str | Path) -> bool:
    """Whether a volume reader takes ``path`` (by its suffix, else by its first bytes)."""
    try:
        default_readers().find(Path(path), "volume")
    except DataError:
        return False
    return True


def __getattr__(name: str):
    # the suffix lists follow the registry, plugins included
    kinds = {"VOLUME_SUFFIXES": "volume", "STREAMLINE_SUFFIXES": "streamlines", "SURFACE_SUFFIXES": "surface"}
    if name in kinds:
        return default_readers().suffixes(kinds[name])
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
