"""What the streamline readers share: an ``ArraySequence`` taken apart through its
public API, and streamlines with NaN or infinite points dropped."""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..errors import DataWarning
from ..ports import StreamlinesData

__all__ = ["from_array_sequence", "streamlines_data"]


def from_array_sequence(seq) -> tuple[np.ndarray, np.ndarray]:
    """``(points (N, 3) float32, lengths (S,) int64)`` of a nibabel ``ArraySequence``
    (as nibabel's and trx-python's readers return), streamline after streamline."""
    lengths = np.fromiter(map(len, seq), np.int64, count=len(seq))
    points = np.asarray(seq.get_data(), dtype=np.float32) if len(seq) else np.zeros((0, 3), np.float32)
    return points, lengths


def streamlines_data(path: Path, points: np.ndarray, lengths: np.ndarray, bundle=None, bundle_names=()) -> StreamlinesData:
    """The streamlines read from ``path``, less those with a NaN or infinite point
    (with a warning); single-point streamlines are kept (they draw as dots).
    ``bundle`` (one index into ``bundle_names`` per streamline) follows the streamlines kept."""
    points = np.asarray(points, np.float32).reshape(-1, 3)
    lengths = np.asarray(lengths, np.int64)
    bundle = None if bundle is None else np.asarray(bundle, np.int32)
    offsets = StreamlinesData.offsets_of(lengths)
    if len(lengths) and not np.all(np.isfinite(points)):
        bad = ~np.isfinite(points).all(axis=1)
        per = np.add.reduceat(bad.astype(np.int64), offsets) if len(points) else np.zeros(0)
        keep = per == 0
        warnings.warn(f"{path}: dropped {int((~keep).sum())} streamlines with NaN or infinite points", DataWarning, stacklevel=4)
        parts = [points[o : o + n] for o, n, k in zip(offsets, lengths, keep) if k]
        lengths = lengths[keep]
        bundle = None if bundle is None else bundle[keep]
        points = np.concatenate(parts) if parts else np.zeros((0, 3), np.float32)
        offsets = StreamlinesData.offsets_of(lengths)
    if len(lengths) == 0:
        warnings.warn(f"{path}: holds no streamlines", DataWarning, stacklevel=4)
    return StreamlinesData(np.ascontiguousarray(points), offsets, lengths, source=str(path),
                           bundle=bundle, bundle_names=tuple(bundle_names))
