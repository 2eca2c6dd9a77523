"""An example inkgraph plugin: the `Landmarks` port type and two nodes that pass it."""
from .landmarks import LANDMARKS, LandmarkDots, LandmarkSet, LandmarkSource

__all__ = ["LANDMARKS", "LandmarkSet", "LandmarkSource", "LandmarkDots"]
