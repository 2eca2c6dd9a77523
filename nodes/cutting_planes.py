"""`CuttingPlanes`: planes that cut the context surfaces open (paper §3.3)."""
from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from inkgraph.node import Node, NodeParams, Output
from inkgraph.ports import PlanesData
from inkgraph.view import Vec3

__all__ = ["CuttingPlanes", "Plane"]


class Plane(BaseModel):
    """One cutting plane: what lies on the side its normal points to is cut away."""

    model_config = ConfigDict(extra="forbid")

    point: Vec3 = Field((0.0, 0.0, 0.0), description="A point on the plane, world RAS mm.")
    normal: Vec3 = Field((-1.0, 0.0, 0.0), description="Normal, world RAS; points towards the part that is removed.")

    @field_validator("normal")
    @classmethod
    def _nonzero(cls, v):
        if not np.all(np.isfinite(v)) or np.linalg.norm(v) < 1e-9:
            raise ValueError(f"normal {tuple(v)!r} is not a direction")
        return v

    @field_validator("point")
    @classmethod
    def _finite(cls, v):
        if not np.all(np.isfinite(v)):
            raise ValueError(f"point {tuple(v)!r} is not finite")
        return v


class CuttingPlanes(Node):
    """One to six planes that cut the surfaces open and carry the stippled gray matter.

    Feed ``planes`` to `GBuffer` (``clip``) to remove each plane's positive side from
    the surfaces, and to `PlaneMask` and `Stipple` to draw the cut faces.  A point is
    removed when it lies on the positive side of any plane.
    """

    category = "Geometry"
    outputs = {"planes": Output("Planes", "The planes, unit normals.")}

    class Params(NodeParams):
        planes: list[Plane] = Field(
            default_factory=lambda: [Plane()],
            min_length=1,
            max_length=PlanesData.MAX_PLANES,
            description="Each plane's point and normal (world RAS mm); the side the normal points to is cut away.",
        )

    def run(self, ctx):
        planes = []
        for p in self.params.planes:
            n = np.asarray(p.normal, float)
            planes.append((np.asarray(p.point, float), n / np.linalg.norm(n)))
        return {"planes": PlanesData(planes)}
