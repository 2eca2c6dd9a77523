"""PDF writer: the same groups drawn with cairo (cairocffi), one path per group."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import ParamError
from ..fileio import atomic_write
from ..values import StrokeGroup, StrokesData

__all__ = ["write_pdf", "draw_strokes"]

_MOVE_TO, _LINE_TO, _CLOSE_PATH = 0, 1, 3


def _cairo():
    try:
        import cairocffi
    except (ImportError, OSError) as e:   # OSError: the cairo library itself is missing
        raise ParamError(f"PDF output needs cairo (pip install cairocffi; Debian package libcairo2): {e}") from None
    return cairocffi


def _append(ctx, group: StrokeGroup) -> None:
    """Add a group's polylines to the context's path in one call.

    cairo takes a whole path as an array of ``cairo_path_data_t`` (16-byte headers
    and points); building it with numpy and handing it over with ``cairo_append_path``
    avoids one Python call per point (about 1 us each through cffi).
    """
    cairo = _cairo()
    pts = group.points
    starts, ends = group.offsets[:-1], group.offsets[1:]
    lengths = ends - starts
    keep = lengths >= 1
    starts, lengths = starts[keep], lengths[keep]
    close = group.kind == "fills"
    n_pts = int(lengths.sum())
    n_data = 2 * n_pts + (len(starts) if close else 0)
    buf = np.zeros((n_data, 2), np.float64)
    hdr = buf.view(np.int32).reshape(n_data, 4)
    # where each point's header goes: points of polyline k are shifted by k close markers
    idx = np.concatenate([np.arange(s, s + l) for s, l in zip(starts.tolist(), lengths.tolist())]) if n_pts else np.zeros(0, np.int64)
    poly = np.repeat(np.arange(len(starts)), lengths)
    rank = np.arange(n_pts) - np.repeat(np.concatenate([[0], np.cumsum(lengths)[:-1]]), lengths)
    row = 2 * np.arange(n_pts) + (poly if close else 0)
    hdr[row, 0] = np.where(rank == 0, _MOVE_TO, _LINE_TO)
    hdr[row, 1] = 2
    buf[row + 1] = pts[idx]
    if close:
        ends_row = 2 * (np.cumsum(lengths)) + np.arange(len(starts))
        hdr[ends_row, 0] = _CLOSE_PATH
        hdr[ends_row, 1] = 1
    path = cairo.ffi.new("cairo_path_t *")
    path.status = 0
    path.num_data = n_data
    path.data = cairo.ffi.cast("cairo_path_data_t *", cairo.ffi.from_buffer(buf))
    cairo.cairo.cairo_append_path(ctx._pointer, path)


def draw_strokes(ctx, strokes: StrokesData) -> None:
    """Paint ``strokes`` on a cairo context whose user units are the strokes' pixels."""
    w, h = strokes.size
    ctx.set_source_rgb(*strokes.paper)
    ctx.rectangle(0, 0, w, h)
    ctx.fill()
    cairo = _cairo()
    for g in strokes.groups:
        if not len(g.points):
            continue
        ctx.set_source_rgb(*(g.color if g.color is not None else (0.0, 0.0, 0.0)))
        if g.kind == "dots":
            r = g.width / 2.0
            for x, y in g.points.tolist():
                ctx.move_to(x + r, y)
                ctx.arc(x, y, r, 0.0, 2 * math.pi)
                ctx.close_path()
            ctx.set_fill_rule(cairo.FILL_RULE_WINDING)
            ctx.fill()
        elif g.kind == "fills":
            _append(ctx, g)
            ctx.set_fill_rule(cairo.FILL_RULE_EVEN_ODD)
            ctx.fill()
        else:
            _append(ctx, g)
            ctx.set_line_width(g.width)
            ctx.set_line_cap(cairo.LINE_CAP_ROUND)
            ctx.set_line_join(cairo.LINE_JOIN_ROUND)
            ctx.stroke()


def write_pdf(path: str | Path, strokes: StrokesData) -> None:
    """Write ``strokes`` as a one-page PDF of vector paths, atomically; the page is the
    figure's physical size (its pixels at its dpi)."""
    cairo = _cairo()
    w, h = strokes.size
    pt = 72.0 / strokes.dpi
    with atomic_write(path) as f:
        surface = cairo.PDFSurface(f, w * pt, h * pt)
        try:
            ctx = cairo.Context(surface)
            ctx.scale(pt, pt)
            draw_strokes(ctx, strokes)
            surface.show_page()
        finally:
            surface.finish()
