"""inkgraph: pen-and-ink illustration of brain fiber tracts in context, as a typed GPU node graph.

>>> import inkgraph
>>> g = inkgraph.load("graphs/hatched_brain.json")
>>> img = g.render(size=(320, 240))      # (240, 320, 4) uint8
"""
from __future__ import annotations

from . import _source_tree

_source_tree.install()  # imported from a checkout: inkgraph.nodes & co. are the folders beside it

from .errors import DataError, GPUError, GraphError, InkgraphError, ParamError, Problem, ShaderError
from .executor import Executor, FrameRequest
from .graph import Graph, Link, NodeSpec
from .graphfile import graph_schema, load_graph, save_graph
from .node import Input, Node, NodeParams, Output
from .registry import NodeRegistry, default_registry
from .view import View
from .batch import run_batch

__version__ = "0.1.0"

load = load_graph
save = save_graph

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
