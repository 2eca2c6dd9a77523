"""inkgraph's built-in nodes, one technique per module (installed as ``inkgraph.nodes``)."""
from .activation import ActivationContours
from .annotate import Annotate
from .brain_mask import BrainMask
from .composite import Composite
from .cutting_planes import CuttingPlanes
from .fiber_render import FiberRender
from .gbuffer import GBuffer
from .halo import Halo
from .hatch import HatchLayer
from .iso_extract import IsoExtract
from .plane_grid import PlaneGrid
from .plane_mask import PlaneMask
from .plane_slice import PlaneSlice
from .select import StreamlineSelect
from .ssao import SSAO
from .stipple import Stipple
from .streamlines_source import StreamlinesSource
from .surface_source import SurfaceSource
from .tissue import TissueClasses
from .track_density import TrackDensity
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
    "CuttingPlanes",
    "PlaneMask",
    "Stipple",
    "PlaneSlice",
    "PlaneGrid",
    "ActivationContours",
    "TissueClasses",
    "TrackDensity",
    "BrainMask",
    "StreamlineSelect",
    "Annotate",
]
