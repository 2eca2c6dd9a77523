"""inkgraph's built-in nodes, one technique per module (installed as ``inkgraph.nodes``)."""
from .composite import Composite
from .fiber_render import FiberRender
from .gbuffer import GBuffer
from .halo import Halo
from .hatch import HatchLayer
from .iso_extract import IsoExtract
from .ssao import SSAO
from .streamlines_source import StreamlinesSource
from .surface_source import SurfaceSource
from .volume_source import VolumeSource

__all__ = [
    "VolumeSource",
    "StreamlinesSource",
    "SurfaceSource",
    "IsoExtract",
    "GBuffer",
    "SSAO",
    "HatchLayer",
    "FiberRender",
    "Halo",
    "Composite",
]
