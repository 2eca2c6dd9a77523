"""Display mapping: any texture-like port value as an RGBA8 image for looking at.

Kept apart from the output stage (:mod:`inkgraph.output`) so that the port-type
registry can use it for previews without importing the stage that plans and runs
frames (which imports the registry).  Needs a GPU runtime only to read textures.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ParamError
from .values import GBufferData, TextureData

if TYPE_CHECKING:
    from .gpu.runtime import GPURuntime

__all__ = ["to_image"]


def to_image(value: Any, runtime: "GPURuntime", name: str = "output") -> np.ndarray:
    """Any texture-like output as an ``(H, W, 4)`` uint8 image for looking at.

    Single-channel textures show their value as gray (``display='ink'`` ones as ink on
    white); float ones are scaled to their range; a G-buffer shows its normals.
    """
    if isinstance(value, GBufferData):
        n = runtime.read_texture(value.normal)[..., :3].astype(np.float32)
        obj = runtime.read_texture(value.position)[..., 3]
        rgb = np.where((obj > 0)[..., None], 0.5 + 0.5 * n, 1.0)
        return _rgba(rgb)
    if not isinstance(value, TextureData):
        raise ParamError(
            f"output {name!r} is a {type(value).__name__.replace('Data', '')}, not an image; "
            "pick an Image, Mask, Texture or GBuffer port"
        )
    a = runtime.read_texture(value.texture)
    if a.shape[2] == 4 and a.dtype == np.uint8 and getattr(value, "display", "value") != "ink":
        return a  # an RGBA8 image already
    if a.dtype == np.uint8:
        f = a.astype(np.float32) / 255.0
    else:
        f = a.astype(np.float32)
        finite = np.isfinite(f)
        lo, hi = (f[finite].min(), f[finite].max()) if finite.any() else (0.0, 1.0)
        if lo < 0 or hi > 1:
            f = (f - lo) / max(hi - lo, 1e-12)
        f = np.where(finite, f, 0)
    if getattr(value, "display", "value") == "ink":
        f = 1.0 - f
    c = f.shape[2]
    if c == 1:
        rgb = np.repeat(f, 3, axis=2)
    elif c == 2:
        rgb = np.concatenate([f, np.zeros_like(f[..., :1])], axis=2)
    else:
        rgb = f[..., :3]
    if c == 4 and a.dtype == np.uint8:
        return (np.clip(f, 0, 1) * 255 + 0.5).astype(np.uint8)
    return _rgba(rgb)


def _rgba(rgb: np.ndarray) -> np.ndarray:
    out = np.empty(rgb.shape[:2] + (4,), np.uint8)
    out[..., :3] = np.clip(rgb * 255 + 0.5, 0, 255).astype(np.uint8)
    out[..., 3] = 255
    return out
