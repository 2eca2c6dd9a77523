"""Pixel regions of a frame and voxel-index boxes: the geometry helpers nodes share.

A `Region` is a box of framebuffer pixels; the helpers combine, widen and rescale
them without knowing what the pixels hold.  GL-free.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["Region", "union_regions", "grow_region", "resize_region", "index_box_corners"]


Region = tuple[int, int, int, int]
"""Framebuffer pixels ``(x0, y0, x1, y1)``: GL's lower-left origin, ``x1`` and ``y1`` exclusive.

A view-dependent result with a region holds, outside it, exactly what its node gives a
background pixel (its clear value), so a later screen pass can draw that region alone
(a scissor) and clear the rest: on a software rasteriser each pass costs in proportion
to the pixels it shades.  None stands for the whole frame.
"""


def union_regions(regions, size: tuple[int, int]) -> Region | None:
    """The smallest region of a ``size`` frame holding all of ``regions`` (None if any is None)."""
    regions = list(regions)
    if any(r is None for r in regions):
        return None
    boxes = [r for r in regions if r[2] > r[0] and r[3] > r[1]]
    if not boxes:
        return (0, 0, 0, 0)
    x0, y0 = min(r[0] for r in boxes), min(r[1] for r in boxes)
    x1, y1 = max(r[2] for r in boxes), max(r[3] for r in boxes)
    return (max(0, x0), max(0, y0), min(size[0], x1), min(size[1], y1))


def grow_region(region: Region | None, margin: float, size: tuple[int, int]) -> Region | None:
    """``region`` widened by ``margin`` pixels each side (rounded up), within a ``size`` frame.

    For a pass whose marks reach past what it reads (strips drawn around lines, a
    neighbourhood's samples).  An empty region stays empty.
    """
    if region is None or region[2] <= region[0] or region[3] <= region[1]:
        return region
    m = math.ceil(margin)
    return (max(0, region[0] - m), max(0, region[1] - m), min(size[0], region[2] + m), min(size[1], region[3] + m))


def resize_region(region: Region | None, src: tuple[int, int], dst: tuple[int, int]) -> Region | None:
    """``region`` of a ``src``-sized frame, widened to whole pixels of a ``dst``-sized one.

    One pixel of slack each side, for the rounding of a pass that reads the other size.
    """
    if region is None or tuple(src) == tuple(dst):
        return region
    if region[2] <= region[0] or region[3] <= region[1]:
        return (0, 0, 0, 0)
    sx, sy = dst[0] / src[0], dst[1] / src[1]
    return (
        max(0, math.floor(region[0] * sx) - 1),
        max(0, math.floor(region[1] * sy) - 1),
        min(dst[0], math.ceil(region[2] * sx) + 1),
        min(dst[1], math.ceil(region[3] * sy) + 1),
    )


def index_box_corners(affine: np.ndarray, lo, hi) -> np.ndarray:
    """(8, 3) world positions of the corners of the voxel-index box ``[lo, hi]``.

    Corner ``k`` takes ``hi`` on the axes whose bit is set: 4 for i, 2 for j, 1 for k,
    so two corners differing in one bit share an edge.
    """
    ijk = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], float)
    return ijk @ np.asarray(affine)[:3, :3].T + np.asarray(affine)[:3, 3]
