"""What ``Graph.render`` returns: an image array that shows itself in Jupyter."""
from __future__ import annotations

import io

import numpy as np

__all__ = ["Rendering"]


class Rendering(np.ndarray):
    """An ``(H, W, 4)`` uint8 RGBA image (a numpy array) with a PNG representation.

    Jupyter displays it inline (``_repr_png_``); ``save`` writes PNG or TIFF atomically.
    Slicing or arithmetic gives plain arrays back.
    """

    def __new__(cls, array: np.ndarray, dpi: float | None = None):
        obj = np.asarray(array).view(cls)
        obj.dpi = dpi
        return obj

    def __array_finalize__(self, obj):
        self.dpi = getattr(obj, "dpi", None)

    def __array_wrap__(self, out, context=None, return_scalar=False):
        return np.asarray(out) if out.shape != self.shape or out.dtype != self.dtype else out

    def _repr_png_(self) -> bytes:
        from PIL import Image

        buf = io.BytesIO()
        Image.fromarray(np.ascontiguousarray(np.asarray(self))).save(buf, format="PNG")
        return buf.getvalue()

    def save(self, path, bits: int | None = None) -> None:
        """Write the image (``.png``, ``.tif``, ``.tiff``) with its DPI."""
        from .imageio import write_image

        write_image(path, np.asarray(self), dpi=self.dpi, bits=bits)
