"""inkgraph: pen-and-ink illustration of brain fiber tracts in context, as a typed GPU node graph.

>>> import inkgraph
>>> g = inkgraph.load("graphs/hatched_brain.json")
>>> img = g.render(size=(320, 240))      # (240, 320, 4) uint8
"""
from __future__ import annotations

from . import _source_tree

_source_tree.install()  # imported from a checkout: inkgraph.nodes & co. are the folders beside it

from .errors import DataError, GPUError, GraphError, InkgraphError, ParamError, Problem, ShaderError
from .planner import FrameRequest
from .graph import Graph, Link, NodeSpec
from .graphfile import graph_schema, load_graph, save_graph
from .node import Input, Node, NodeParams, Output
from .registry import NodeRegistry, default_registry
from .view import View
from ._version import __version__

load = load_graph
save = save_graph


# The executor and batch need OpenGL (moderngl); loading, validating and listing
# nodes do not, so these two are imported on first use.
def __getattr__(name: str):
    if name == "Executor":
        from .executor import Executor as value
    elif name == "run_batch":
        from .batch import run_batch as value
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "load",
    "save",
    "load_graph",
    "save_graph",
    "graph_schema",
    "Graph",
    "NodeSpec",
    "Link",
    "View",
    "Executor",
    "FrameRequest",
    "Node",
    "NodeParams",
    "Input",
    "Output",
    "NodeRegistry",
    "default_registry",
    "InkgraphError",
    "GraphError",
    "ParamError",
    "DataError",
    "ShaderError",
    "GPUError",
    "Problem",
    "run_batch",
    "__version__",
]
