"""Where the canvas shows nodes: the graph's positions through a display transform,
and the transform that fits a graph into the visible canvas.  Window-free.

Dear PyGui's node editor can neither zoom nor be panned from code, so fitting is
done by placing the nodes: each node is shown at ``scale * pos + offset`` (canvas
grid pixels) while the graph keeps its own positions, so opening or fitting a
graph changes nothing in its file; a node the user drags is stored back through
the inverse.  The nodes themselves keep their size (their widgets must stay
usable), so the scale never goes below what would make two nodes overlap that
did not overlap at scale 1 (keeping room for their pins between them).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

__all__ = ["CanvasTransform", "fit_transform", "MIN_SCALE", "PIN_GAP"]

#: The least scale a fit uses, whatever the gap test allows (a graph too large
#: for the canvas even then is fitted at this scale from its top-left corner).
MIN_SCALE = 0.5
#: Pixels kept between nodes that had at least that much at scale 1: pins stick
#: out of a node's side, and two pins closer than this are hard to tell apart.
PIN_GAP = 16.0


@dataclass(frozen=True)
class CanvasTransform:
    """Graph position to canvas grid position: ``(scale * x, yscale * y) + offset``
    (``yscale`` None: the same as ``scale``)."""

    scale: float = 1.0
    offset: tuple[float, float] = (0.0, 0.0)
    yscale: float | None = None

    @property
    def sy(self) -> float:
        return self.scale if self.yscale is None else self.yscale

    def to_view(self, pos: Sequence[float]) -> list[int]:
        return [int(round(self.scale * float(pos[0]) + self.offset[0])), int(round(self.sy * float(pos[1]) + self.offset[1]))]

    def to_graph(self, pos: Sequence[float]) -> list[int]:
        return [int(round((float(pos[0]) - self.offset[0]) / self.scale)), int(round((float(pos[1]) - self.offset[1]) / self.sy))]


def _extent(xs: list[float], ws: list[float], s: float) -> float:
    return max(s * x + w for x, w in zip(xs, ws)) - min(s * x for x in xs)


def _least_scale_keeping_gaps(rects: list[tuple[float, float, float, float]], gap: float) -> float:
    """The least scale at which two nodes apart at scale 1 stay apart by ``gap`` pixels
    (or by their gap at scale 1, when that is smaller)."""
    least = 0.0
    for i, (xi, yi, wi, hi) in enumerate(rects):
        for xj, yj, wj, hj in rects[i + 1:]:
            need = []
            for d, before, after in ((xj - xi, wi, wj), (yj - yi, hi, hj)):
                first = before if d > 0 else after  # the size of the one nearer the origin
                if d and abs(d) >= first:  # apart along this axis at scale 1
                    need.append((first + min(abs(d) - first, gap)) / abs(d))
            if need:  # apart at scale 1: stays apart along one of the axes it was apart on
                least = max(least, min(need))
    return least


def fit_transform(rects: dict[str, tuple[float, float, float, float]], canvas: tuple[float, float],
                  margin: float = 8.0) -> CanvasTransform:
    """The transform that shows every node inside a canvas of ``canvas`` (w, h) pixels.

    Parameters
    ----------
    rects : dict
        Node id to ``(x, y, w, h)``: its graph position and its size on screen.
    canvas : (float, float)
        The visible canvas's width and height, in grid pixels from the grid origin
        as the nodes are drawn (the canvas's top-left corner is 0, 0).
    margin : float
        Pixels kept free at each edge.

    Returns
    -------
    CanvasTransform
        The largest scale up to 1 at which the graph fits inside the margins (never
        below the scale at which nodes come closer than `PIN_GAP`, nor `MIN_SCALE`), the graph
        centred in the canvas along an axis where it is smaller (the margins
        shrinking where it fits only without them), its top-left corner at the
        margin along one where it does not fit.  Nodes that overlap at their own
        positions are drawn apart vertically (``yscale`` above the scale) as far as
        the canvas's height allows.
    """
    if not rects:
        return CanvasTransform()
    r = list(rects.values())
    xs, ys = [float(a[0]) for a in r], [float(a[1]) for a in r]
    ws, hs = [float(a[2]) for a in r], [float(a[3]) for a in r]
    room_w, room_h = canvas[0] - 2 * margin, canvas[1] - 2 * margin
    s = 1.0
    if _extent(xs, ws, 1.0) > room_w or _extent(ys, hs, 1.0) > room_h:
        lo, hi = 0.0, 1.0
        for _ in range(40):  # the extents grow with the scale: bisect
            mid = (lo + hi) / 2
            if _extent(xs, ws, mid) <= room_w and _extent(ys, hs, mid) <= room_h:
                lo = mid
            else:
                hi = mid
        s = lo
    s = min(1.0, max(s, _least_scale_keeping_gaps(r, PIN_GAP), MIN_SCALE))
    # nodes that overlap at their own positions (one grew taller since the file was
    # laid out) are drawn apart vertically, as far as the canvas's height allows
    sy = s
    spread = _spread_to_separate(r, s, PIN_GAP)
    if spread > s:
        lo, hi = s, spread
        if _extent(ys, hs, hi) <= room_h:
            sy = hi
        else:
            for _ in range(40):
                mid = (lo + hi) / 2
                lo, hi = (mid, hi) if _extent(ys, hs, mid) <= room_h else (lo, mid)
            sy = lo
    ext_w, ext_h = _extent(xs, ws, s), _extent(ys, hs, sy)
    x0, y0 = min(s * x for x in xs), min(sy * y for y in ys)
    # centred; when it fits only without the margins, the margins shrink; when it does
    # not fit at all, its top-left corner stays in view
    free_w, free_h = canvas[0] - ext_w, canvas[1] - ext_h
    ox = (free_w / 2 if free_w >= 0 else margin) - x0
    oy = (free_h / 2 if free_h >= 0 else margin) - y0
    return CanvasTransform(s, (ox, oy), None if sy == s else sy)


def _spread_to_separate(rects: list[tuple[float, float, float, float]], sx: float, gap: float) -> float:
    """The vertical scale that parts every pair of nodes that overlap when drawn at
    horizontal scale ``sx``, one above the other with ``gap`` between them."""
    need = 0.0
    for i, (xi, yi, wi, hi) in enumerate(rects):
        for xj, yj, wj, hj in rects[i + 1:]:
            dx, dy = sx * (xj - xi), yj - yi
            apart_x = dx >= wi if dx > 0 else -dx >= wj
            if apart_x or not dy:
                continue
            top_h = hi if dy > 0 else hj
            if abs(dy) < top_h + gap:
                need = max(need, (top_h + gap) / abs(dy))
    return need
