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


def is_line_art(img: np.ndarray) -> bool:
    """Pure black and white, gray (R = G = B), opaque."""
    if img.ndim != 3 or img.shape[2] < 3:
        return False
    if img.shape[2] == 4 and not np.all(img[..., 3] == 255):
        return False
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return bool(np.array_equal(r, g) and np.array_equal(g, b) and np.isin(r, (0, 255)).all())


def write_image(path: str | Path, image: np.ndarray, dpi: float | None = None, bits: int | None = None) -> None:
    """Write an ``(H, W, 4)`` or ``(H, W, 3)`` uint8 image atomically.

    An opaque RGBA image is stored as RGB, a gray one as 8-bit gray.  TIFF line art
    (pure black and white) is stored as 1 bit per pixel with CCITT Group 4
    compression, as journals ask for at 1000-1200 dpi; ``bits`` forces 1 or 8.  The
    old file, if any, is replaced only once the new one is complete.
    """
    from PIL import Image

    fmt = check_image_path(path)
    img = np.asarray(image)
    if bits not in (None, 1, 8):
        raise ParamError(f"bits {bits!r}: must be 1 or 8")
    if bits == 1 and fmt != "TIFF":
        raise ParamError(f"{str(path)!r}: 1-bit output is written as TIFF (use .tif)")
    one_bit = fmt == "TIFF" and (bits == 1 or (bits is None and is_line_art(img)))
    gray = img.ndim == 3 and img.shape[2] >= 3 and np.array_equal(img[..., 0], img[..., 1]) and np.array_equal(img[..., 1], img[..., 2])
    opaque = img.ndim == 3 and (img.shape[2] == 3 or np.all(img[..., 3] == 255))
    if one_bit:
        pil = Image.fromarray(img[..., 0] >= 128)
    elif gray and opaque:
        pil = Image.fromarray(np.ascontiguousarray(img[..., 0]))
    else:
        if opaque and img.shape[2] == 4:
            img = img[..., :3]
        pil = Image.fromarray(np.ascontiguousarray(img))
    kwargs = {}
    if dpi:
        kwargs["dpi"] = (float(dpi), float(dpi))
    if fmt == "TIFF":
        kwargs["compression"] = "group4" if one_bit else "tiff_deflate"
    with atomic_write(path, "wb") as f:
        pil.save(f, format=fmt, **kwargs)
