"""What the surface readers share: the checks every triangle mesh passes."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import DataError

__all__ = ["checked_surface"]


def checked_surface(path: Path, verts, faces) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (N, 3) float64, faces (M, 3) int64)``, or a `DataError` naming ``path``
    for a mesh without triangles, with indices out of range or non-finite vertices."""
    verts = np.asarray(verts, np.float64)
    faces = np.asarray(faces, np.int64)
    if verts.ndim != 2 or verts.shape[1] != 3:
        raise DataError(f"{path}: vertices have shape {verts.shape}, expected (N, 3)")
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
        raise DataError(f"{path}: has no triangles")
    if faces.min() < 0 or faces.max() >= len(verts):
        raise DataError(f"{path}: triangle indices out of range (0 to {len(verts) - 1})")
    if not np.all(np.isfinite(verts)):
        raise DataError(f"{path}: vertices have NaN or infinite coordinates")
    return verts, faces
