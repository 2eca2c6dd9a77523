"""What annotations need of a camera and of text, without a GPU: where a world point
lands in the full frame, how many pixels N mm span at a depth, which anatomical letter
lies at each edge of the frame, and a FreeType font."""
from __future__ import annotations

import functools
import math

import numpy as np

from .errors import DataError

__all__ = ["AXIS_LETTERS", "load_font", "orientation_letters", "project", "scale_bar_pixels"]

#: the letters of world RAS +x, +y, +z and their opposites
AXIS_LETTERS = (("R", "L"), ("A", "P"), ("S", "I"))
FONT_NAMES = ("DejaVuSans.ttf", "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "LiberationSans-Regular.ttf", "Arial.ttf")


@functools.lru_cache(maxsize=32)
def load_font(size_px: int):
    """A FreeType font of ``size_px`` pixels: DejaVu Sans (Debian's fonts-dejavu-core) when
    installed, else Pillow's own FreeType default (Pillow 10.1 and later)."""
    from PIL import ImageFont

    for name in FONT_NAMES:
        try:
            return ImageFont.truetype(name, size_px)
        except OSError:
            continue
    try:
        return ImageFont.load_default(size=size_px)
    except TypeError:   # Pillow before 10.1: only a fixed bitmap font
        raise DataError("no FreeType font found for annotations: install fonts-dejavu-core or Pillow >= 10.1") from None


def _frame(cam) -> tuple[int, int, int, int]:
    """``(W, H, left, top)``: the full frame's size and where this framebuffer's top-left
    pixel lies in it (top-down rows, as Pillow draws)."""
    w, h = cam.frame_size or cam.size
    ox, oy = cam.tile_origin
    return int(w), int(h), int(ox), int(h - (oy + cam.size[1]))


def project(cam, point) -> tuple[float, float, float]:
    """A world point as full-frame pixel coordinates ``(x, y)`` from the top left, and its clip w."""
    clip = cam.view_proj @ np.append(np.asarray(point, float), 1.0)
    ndc = clip[:2] / clip[3]
    w, h, left, top = _frame(cam)
    x = (ndc[0] * 0.5 + 0.5) * cam.size[0] + left
    y = (0.5 - ndc[1] * 0.5) * cam.size[1] + top
    return float(x), float(y), float(clip[3])


def scale_bar_pixels(cam, mm: float, reference) -> float:
    """Framebuffer pixels that ``mm`` millimetres span at the depth of ``reference``,
    across the view (along the screen's x axis)."""
    right = np.asarray(cam.view, float)[0, :3]
    right = right / np.linalg.norm(right)
    x0, y0, _ = project(cam, reference)
    x1, y1, _ = project(cam, np.asarray(reference, float) + mm * right)
    return math.hypot(x1 - x0, y1 - y0)


def orientation_letters(cam) -> dict[str, str]:
    """The anatomical letter at each edge of the frame: where world RAS points on screen
    (the axis nearest each screen direction)."""
    view = np.asarray(cam.view, float)
    out = {}
    for edge, vec in (("right", view[0, :3]), ("left", -view[0, :3]), ("top", view[1, :3]), ("bottom", -view[1, :3])):
        axis = int(np.argmax(np.abs(vec)))
        out[edge] = AXIS_LETTERS[axis][0 if vec[axis] > 0 else 1]
    return out
