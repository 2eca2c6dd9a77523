"""Image files: PNG and TIFF through Pillow, written atomically with their DPI."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import ParamError
from .fileio import atomic_write

__all__ = ["write_image", "IMAGE_SUFFIXES", "check_image_path"]

IMAGE_SUFFIXES = {".png": "PNG", ".tif": "TIFF", ".tiff": "TIFF"}


def check_image_path(path: str | Path) -> str:
    """The Pillow format for ``path``'s extension.

    Raises
    ------
    ParamError
        For an extension other than .png, .tif, .tiff.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in IMAGE_SUFFIXES:
        raise ParamError(f"{str(path)!r}: unsupported image extension {suffix or '(none)'!r} (use .png, .tif or .tiff)")
    return IMAGE_SUFFIXES[suffix]


def write_image(path: str | Path, image: np.ndarray, dpi: float | None = None) -> None:
    """Write an ``(H, W, 4)`` or ``(H, W, 3)`` uint8 image atomically.

    An opaque RGBA image is stored as RGB.  The old file, if any, is replaced only
    once the new one is complete.
    """
    from PIL import Image

    fmt = check_image_path(path)
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 4 and np.all(img[..., 3] == 255):
        img = img[..., :3]
    pil = Image.fromarray(np.ascontiguousarray(img))
    kwargs = {}
    if dpi:
        kwargs["dpi"] = (float(dpi), float(dpi))
    if fmt == "TIFF":
        kwargs["compression"] = "tiff_deflate"
    with atomic_write(path, "wb") as f:
        pil.save(f, format=fmt, **kwargs)
