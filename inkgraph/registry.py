"""The node registry: built-in nodes plus those declared under ``inkgraph.nodes``.

An entry point may name a :class:`~inkgraph.node.Node` subclass, a sequence of them,
or a module whose ``__all__`` lists them.  The same entry points add port types: a
:class:`~inkgraph.porttypes.PortType` in such a module's ``__all__`` (or in the
sequence) goes into `inkgraph.porttypes.PORT_TYPES`, before any node is registered,
so a plugin's nodes (and another plugin's) may use its types.  A duplicate node or
port type name is refused.
"""
from __future__ import annotations

import importlib
import warnings
from importlib.metadata import entry_points
from types import ModuleType
from typing import Iterable, Iterator

from pydantic import BaseModel

from .errors import GraphError, InkgraphWarning
from .node import Node
from .porttypes import PORT_TYPES, PortType

__all__ = ["NodeRegistry", "default_registry", "register_port_types", "ENTRY_POINT_GROUP"]

ENTRY_POINT_GROUP = "inkgraph.nodes"


class NodeRegistry:
    """Node type name to class; refuses duplicates and malformed declarations."""

    def __init__(self) -> None:
        self._types: dict[str, type[Node]] = {}
        self._origin: dict[str, str] = {}

    def register(self, cls: type[Node], origin: str = "") -> type[Node]:
        """Add a node class.

        Raises
        ------
        GraphError
            When the name is taken or the declaration is malformed.
        """
        if not (isinstance(cls, type) and issubclass(cls, Node)):
            raise GraphError(f"registry: {cls!r} is not a Node subclass")
        name = cls.type_name
        if name in self._types:
            if self._types[name] is cls:
                return cls
            raise GraphError(
                f"registry: node type {name!r} from {origin or cls.__module__!r} is already "
                f"registered by {self._origin[name]!r}"
            )
        problems = []
        for kind, ports in (("input", cls.inputs), ("output", cls.outputs)):
            for pname, port in ports.items():
                if port.type not in PORT_TYPES:
                    problems.append(f"{kind} {pname!r} has unknown port type {port.type!r}")
        if not (isinstance(cls.Params, type) and issubclass(cls.Params, BaseModel)):
            problems.append("Params is not a pydantic model")
        if problems:
            raise GraphError([f"registry: node type {name!r}: {p}" for p in problems])
        self._types[name] = cls
        self._origin[name] = origin or cls.__module__
        return cls

    def register_from(self, obj: object, origin: str = "") -> None:
        """Register a class, an iterable of classes and port types, or a module's
        ``__all__`` nodes and port types (the port types first)."""
        register_port_types(obj, origin)
        if isinstance(obj, PortType):
            return
        if isinstance(obj, ModuleType):
            for value in _exported(obj):
                if isinstance(value, type) and issubclass(value, Node) and value is not Node:
                    self.register(value, origin)
        elif isinstance(obj, type):
            self.register(obj, origin)
        elif isinstance(obj, Iterable):
            for c in obj:
                if not isinstance(c, PortType):
                    self.register(c, origin)
        else:
            raise GraphError(f"registry: entry point {origin!r} gave {obj!r}, not a node class or module")

    def load_entry_points(self) -> None:
        """Register the port types, then the nodes, other installed packages declare;
        a plugin that fails to import warns."""
        loaded = []
        for ep in entry_points(group=ENTRY_POINT_GROUP):
            try:
                loaded.append((ep.load(), f"{ep.name} = {ep.value}"))
            except Exception as e:  # a broken plugin must not take the tool down
                warnings.warn(f"plugin {ep.name!r} ({ep.value}) failed to load: {e}", InkgraphWarning)
        for obj, origin in loaded:       # every plugin's types before any plugin's nodes
            register_port_types(obj, origin)
        for obj, origin in loaded:
            self.register_from(obj, origin)

    def get(self, name: str) -> type[Node]:
        return self._types[name]

    def __contains__(self, name: object) -> bool:
        return name in self._types

    def __iter__(self) -> Iterator[str]:
        return iter(sorted(self._types))

    def __len__(self) -> int:
        return len(self._types)

    def items(self) -> list[tuple[str, type[Node]]]:
        return [(n, self._types[n]) for n in self]

    def origin(self, name: str) -> str:
        return self._origin[name]


def _exported(module: ModuleType) -> list:
    names = getattr(module, "__all__", [n for n in dir(module) if not n.startswith("_")])
    return [getattr(module, n) for n in names]


def register_port_types(obj: object, origin: str = "") -> None:
    """Add the `PortType` objects of an entry point's value (a module's ``__all__``,
    a sequence, or a port type itself) to `inkgraph.porttypes.PORT_TYPES`."""
    if isinstance(obj, ModuleType):
        items = _exported(obj)
    elif isinstance(obj, PortType):
        items = [obj]
    elif isinstance(obj, Iterable) and not isinstance(obj, (str, bytes, type)):
        items = list(obj)
    else:
        items = []
    for item in items:
        if isinstance(item, PortType):
            PORT_TYPES.register(item, origin)


_DEFAULT: NodeRegistry | None = None


def default_registry() -> NodeRegistry:
    """The process-wide registry: built-in nodes, then entry-point plugins (loaded once)."""
    global _DEFAULT
    if _DEFAULT is None:
        reg = NodeRegistry()
        reg.register_from(importlib.import_module("inkgraph.nodes"), origin="inkgraph")
        reg.load_entry_points()
        _DEFAULT = reg
    return _DEFAULT
