"""Vector output (issue 17): a figure's marks as SVG or PDF line art.

`collect_strokes` renders the frame and gathers the marks of the graph's nodes as
geometry (`inkgraph.values.StrokesData`); the writers, one module per format and
registered by suffix in `VECTOR_WRITERS`, turn them into files, atomically.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

from ..errors import ParamError
from ..values import StrokesData
from .compose import check_vector_request, collect_strokes, mask_outlines, register_marks
from .simplify import simplify_polylines

__all__ = ["VECTOR_WRITERS", "write_vector", "is_vector_path", "collect_strokes", "check_vector_request", "mask_outlines", "register_marks",
           "simplify_polylines", "simplified", "SIMPLIFY_PX"]

#: Polylines are simplified within this many output pixels before they are written.
SIMPLIFY_PX = 0.25
#: Filled outlines (traced along a mask's pixels) within this many.
FILL_SIMPLIFY_PX = 0.3


def _svg(path, strokes):
    from .svg import write_svg

    write_svg(path, strokes)


def _pdf(path, strokes):
    from .pdf import write_pdf

    write_pdf(path, strokes)


#: Output suffix to writer ``writer(path, strokes)``.
VECTOR_WRITERS: dict[str, Callable[[str | Path, StrokesData], None]] = {".svg": _svg, ".pdf": _pdf}


def is_vector_path(path: str | Path) -> bool:
    """Whether ``path``'s extension is one of the vector formats."""
    return Path(path).suffix.lower() in VECTOR_WRITERS


def simplified(strokes: StrokesData, tolerance: float = SIMPLIFY_PX) -> StrokesData:
    """``strokes`` with each polyline simplified within ``tolerance``, each filled outline
    within `FILL_SIMPLIFY_PX` (dots are kept)."""
    import dataclasses

    groups, done = [], {}
    for g in strokes.groups:
        if g.kind in ("lines", "fills") and len(g.points):
            key = (id(g.points), id(g.offsets))   # groups sharing a geometry keep sharing it
            if key not in done:
                # outlines of pixel masks are staircases: a little more tolerance drops their steps
                tol = tolerance if g.kind == "lines" else max(tolerance, FILL_SIMPLIFY_PX)
                done[key] = simplify_polylines(g.points, g.offsets, tol)
            pts, off = done[key]
            g = dataclasses.replace(g, points=pts, offsets=off)
        groups.append(g)
    return dataclasses.replace(strokes, groups=groups)


def write_vector(path: str | Path, strokes: StrokesData, plotter: bool = False) -> dict | None:
    """Write ``strokes`` to ``path`` with the writer of its suffix, simplified within `SIMPLIFY_PX`.

    ``plotter``: an SVG of the visible ink alone for a pen plotter (`inkgraph.vector.plotter`);
    returns its pen-up travel before and after ordering.

    Raises
    ------
    ParamError
        For a suffix without a vector writer, or ``plotter`` with another suffix than .svg.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in VECTOR_WRITERS:
        raise ParamError(f"{str(path)!r}: unsupported vector extension {suffix or '(none)'!r} (use .svg or .pdf)")
    if plotter:
        if suffix != ".svg":
            raise ParamError(f"{str(path)!r}: plotter output is an .svg file")
        from .plotter import write_plotter_svg

        return write_plotter_svg(path, simplified(strokes))
    VECTOR_WRITERS[suffix](path, simplified(strokes))
    return None
