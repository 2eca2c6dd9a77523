"""Measures of how hand-drawn ink looks, shared by the hatch and stipple tests.

``line_ends_per_1000px``: a skeleton of the ink; its end points (skeleton pixels with
one 8-neighbour) per 1000 px of skeleton, both counted inside a region.  A perfect
drawing of curves that cross the region from edge to edge scores 0.

``crumb_fraction``: the share of the ink in connected blobs whose longest side is under
``size`` px (isolated dots and short stubs).
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage
from skimage.morphology import skeletonize

__all__ = ["line_ends_per_1000px", "crumb_fraction", "disc"]

_EIGHT = np.ones((3, 3), int)


def disc(mask: np.ndarray, fraction: float) -> np.ndarray:
    """The disc of ``fraction`` of the radius of ``mask``'s equal-area circle, about its centroid."""
    ys, xs = np.nonzero(mask)
    cy, cx = ys.mean(), xs.mean()
    radius = np.sqrt(mask.sum() / np.pi)
    yy, xx = np.mgrid[: mask.shape[0], : mask.shape[1]]
    return np.hypot(yy - cy, xx - cx) < fraction * radius


def line_ends_per_1000px(ink: np.ndarray, region: np.ndarray) -> tuple[float, int, int]:
    """(ends per 1000 px of line, ends, line length in px) of ``ink`` inside ``region``."""
    skel = skeletonize(np.asarray(ink, bool))
    neighbours = ndimage.convolve(skel.astype(int), _EIGHT, mode="constant") - 1
    ends = skel & (neighbours == 1) & region
    length = int((skel & region).sum())
    n = int(ends.sum())
    return 1000.0 * n / max(length, 1), n, length


def crumb_fraction(ink: np.ndarray, size: int = 6) -> float:
    """Fraction of the inked pixels in 8-connected blobs whose bounding box is under ``size`` px on both sides."""
    ink = np.asarray(ink, bool)
    labels, n = ndimage.label(ink, structure=_EIGHT)
    if n == 0:
        return 0.0
    boxes = ndimage.find_objects(labels)
    small = np.zeros(n + 1, bool)
    for i, sl in enumerate(boxes, 1):
        small[i] = max(sl[0].stop - sl[0].start, sl[1].stop - sl[1].start) < size
    return float(small[labels].sum() / ink.sum())
