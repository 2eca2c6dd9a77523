"""Polyline simplification for the vector writers: Douglas-Peucker, all polylines at once."""
from __future__ import annotations

import numpy as np

__all__ = ["simplify_polylines"]


def simplify_polylines(points: np.ndarray, offsets: np.ndarray, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """Drop the points of each polyline that lie within ``tolerance`` of the simplified line.

    The Douglas-Peucker algorithm, run on every polyline at the same time: each round
    splits every open interval at its farthest point with one pass of array operations
    over all points, so 10^6 points over 10^5 polylines take a few rounds of numpy
    rather than a Python loop per polyline.  Every dropped point lies within
    ``tolerance`` of the segment that replaces it; end points are kept.

    Parameters
    ----------
    points : (N, 2) float ndarray
    offsets : (P + 1,) int ndarray
        Polyline ``k`` is ``points[offsets[k]:offsets[k + 1]]``.
    tolerance : float
        In the units of ``points``; 0 keeps every point.

    Returns
    -------
    points : (M, 2) ndarray
    offsets : (P + 1,) int64 ndarray
    """
    points = np.asarray(points, np.float64)
    offsets = np.asarray(offsets, np.int64)
    n = len(points)
    if tolerance <= 0 or n == 0:
        return points, offsets
    keep = np.zeros(n, bool)
    starts, ends = offsets[:-1], offsets[1:] - 1
    ok = ends >= starts
    keep[starts[ok]] = True
    keep[ends[ok]] = True
    # open intervals (a, b): both ends kept, the points strictly between undecided
    a, b = starts[ok & (ends - starts >= 2)], ends[ok & (ends - starts >= 2)]
    tol2 = tolerance * tolerance
    while len(a):
        counts = b - a - 1
        owner = np.repeat(np.arange(len(a)), counts)
        first = np.repeat(a + 1 - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts)
        idx = first + np.arange(len(owner))            # the inner points, interval by interval
        pa, pb = points[a][owner], points[b][owner]
        d = pb - pa
        q = points[idx] - pa
        len2 = (d * d).sum(1)
        t = np.clip(np.where(len2 > 0, (q * d).sum(1) / np.where(len2 > 0, len2, 1.0), 0.0), 0.0, 1.0)
        r = q - t[:, None] * d
        dist2 = (r * r).sum(1)
        # the farthest inner point of each interval (intervals are contiguous runs of idx)
        block = np.concatenate([[0], np.cumsum(counts)[:-1]])
        far_d2 = np.maximum.reduceat(dist2, block)
        at = np.flatnonzero(dist2 >= np.repeat(far_d2, counts))
        first = np.ones(len(at), bool)
        first[1:] = owner[at[1:]] != owner[at[:-1]]
        far = idx[at[first]]
        split = far_d2 > tol2
        keep[far[split]] = True
        na, nb = np.concatenate([a[split], far[split]]), np.concatenate([far[split], b[split]])
        wide = nb - na >= 2
        a, b = na[wide], nb[wide]
    counts = np.add.reduceat(keep.astype(np.int64), starts[ok]) if ok.any() else np.zeros(0, np.int64)
    lengths = np.zeros(len(starts), np.int64)
    lengths[ok] = counts
    return points[keep], np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
