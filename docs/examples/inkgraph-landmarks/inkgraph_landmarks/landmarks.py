"""The `Landmarks` port type, `LandmarkSource` (makes them) and `LandmarkDots` (draws them)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydantic import Field

from inkgraph import Input, Node, NodeParams, Output
from inkgraph.ports import PortType, TextureData
from inkgraph.view import Vec3


@dataclass
class LandmarkSet:
    """Named points in world RAS millimetres: plain numpy data, so it may go to a
    batch worker and needs no GPU until a node draws it.

    Attributes
    ----------
    points : (N, 3) float64 ndarray
    names : list of str
    """

    points: np.ndarray
    names: list = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.points)


LANDMARKS = PortType(
    "Landmarks",
    LandmarkSet,
    "Named points in world millimetres.",
    color=(240, 96, 96),
    pin_shape="triangle",
    summarizer=lambda v: f"Landmarks: {len(v)} point" + ("" if len(v) == 1 else "s"),
    crosses_processes=True,
)
"""The port type: its value class, editor colour and pin shape, and a summary."""


class LandmarkSource(Node):
    """Landmarks given as parameters (world RAS millimetres)."""

    category = "Sources"
    outputs = {"landmarks": Output("Landmarks", "The points, in the order given.")}

    class Params(NodeParams):
        points: list[Vec3] = Field(default_factory=lambda: [(0.0, 0.0, 0.0)], min_length=1, max_length=1000,
                                   description="Each landmark's world position (RAS mm).")
        names: list[str] = Field(default_factory=list, description="A name per point (optional).")

    def run(self, ctx):
        return {"landmarks": LandmarkSet(np.array(self.params.points, float).reshape(-1, 3), list(self.params.names))}


class LandmarkDots(Node):
    """Ink a round dot at each landmark in front of the camera.

    The dots are stamped on the CPU (a few hundred pixels) and written into the
    node's own texture; the marks lie on top of everything (annotations).
    """

    category = "Stylisation"
    view_dependent = True
    inputs = {"landmarks": Input("Landmarks")}
    outputs = {"ink": Output("Mask", "Dot ink, R8: 1 = ink.")}

    class Params(NodeParams):
        size: float = Field(6.0, ge=1, le=100, description="Dot diameter in output pixels.")

    def screen_margin(self, camera) -> float:
        return self.params.size * camera.pixel_scale / 2 + 1

    def run(self, ctx, landmarks):
        cam = ctx.camera
        w, h = cam.size
        ink = np.zeros((h, w), np.uint8)          # GL's order: row 0 at the bottom
        r = self.params.size * cam.pixel_scale / 2
        p = np.c_[landmarks.points, np.ones(len(landmarks))] @ cam.view_proj.T
        front = p[:, 3] > 1e-9
        xy = (p[front, :2] / p[front, 3:4] * 0.5 + 0.5) * (w, h)
        ys, xs = np.mgrid[0:h, 0:w]
        for x, y in xy:
            x0, x1 = max(0, int(x - r - 1)), min(w, int(x + r + 2))
            y0, y1 = max(0, int(y - r - 1)), min(h, int(y + r + 2))
            if x0 < x1 and y0 < y1:
                d2 = (xs[y0:y1, x0:x1] + 0.5 - x) ** 2 + (ys[y0:y1, x0:x1] + 0.5 - y) ** 2
                ink[y0:y1, x0:x1][d2 <= r * r] = 255
        tex = ctx.texture(cam.size, 1, "f1")
        tex.write(ink.tobytes(), alignment=1)
        rows, cols = np.nonzero(ink)
        region = (int(cols.min()), int(rows.min()), int(cols.max()) + 1, int(rows.max()) + 1) if len(rows) else (0, 0, 0, 0)
        return {"ink": TextureData(tex, cam, display="ink", region=region)}
