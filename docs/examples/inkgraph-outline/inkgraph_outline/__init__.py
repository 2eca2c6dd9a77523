"""An example inkgraph plugin: `Outline` draws silhouettes and creases from a G-buffer."""
from .outline import Outline

__all__ = ["Outline"]
