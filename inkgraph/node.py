"""How a technique is declared: typed ports, a pydantic ``Params`` model and ``run``.

A node never reaches into the graph, the editor or another node.  It receives its
validated parameters, its input values and a :class:`RunContext`, and returns a
dict with one value per declared output.

Example
-------
>>> class Invert(Node):
...     '''Invert a mask.'''
...     category = "Filters"
...     inputs = {"mask": Input("Mask")}
...     outputs = {"mask": Output("Mask")}
...     view_dependent = True
...     class Params(NodeParams):
...         amount: float = Field(1.0, ge=0, le=1, description="Blend towards the inverse.")
...     def run(self, ctx, mask):
...         ...
"""
from __future__ import annotations

import inspect
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Optional

from pydantic import BaseModel, ConfigDict, ValidationError

from .errors import ParamError
from .ports import PORT_TYPES, PortType
from .resources import resolve_path

__all__ = ["Node", "NodeParams", "Input", "Output", "CheckContext"]


class NodeParams(BaseModel):
    """Base of every node's ``Params`` model: unknown keys are refused."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False)


@dataclass(frozen=True)
class Input:
    """An input port.

    Parameters
    ----------
    type : str
        A port type name (``"Mesh"``, ``"GBuffer"``, ``"Texture"``...).
    required : bool
        Whether validation refuses the graph when it is not connected.
    multiple : bool
        Whether several links may end here; the node then receives a list, in link order.
    description : str
    """

    type: str
    required: bool = True
    multiple: bool = False
    description: str = ""

    @property
    def port_type(self) -> PortType:
        return PORT_TYPES[self.type]


@dataclass(frozen=True)
class Output:
    """An output port of a given port type."""

    type: str
    description: str = ""

    @property
    def port_type(self) -> PortType:
        return PORT_TYPES[self.type]


class CheckContext:
    """What a node's `check`, `cache_token`, `inspect` and `notes` may use: path
    resolution and a warning naming the node, nothing of the GPU."""

    def __init__(self, base_dir: Optional[Path], node_id: str = ""):
        self.base_dir = base_dir
        self.node_id = node_id

    def resolve_path(self, path: str) -> Path:
        return resolve_path(path, self.base_dir)

    def warn(self, message: str) -> None:
        from .errors import DataWarning

        warnings.warn(f"node {self.node_id!r}: {message}", DataWarning, stacklevel=2)


class Node:
    """Base class of every node type.

    Class attributes
    ----------------
    type_name : str
        The name used in graph files; defaults to the class name.
    category : str
        Palette group in the editor.
    inputs, outputs : dict
        Port name to :class:`Input` / :class:`Output`.
    view_dependent : bool
        Whether the result depends on the camera (and frame size).  Only such nodes
        re-run when the view changes.
    Params : type[NodeParams]
        The parameter model; its ``Field`` constraints drive validation, the docs and
        the editor's widgets.
    """

    type_name: ClassVar[str] = ""
    category: ClassVar[str] = "General"
    inputs: ClassVar[dict[str, Input]] = {}
    outputs: ClassVar[dict[str, Output]] = {}
    view_dependent: ClassVar[bool] = False

    class Params(NodeParams):
        pass

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        if not cls.__dict__.get("type_name"):
            cls.type_name = cls.__name__

    def __init__(self, params: NodeParams | dict | None = None, node_id: str = ""):
        if params is None:
            params = {}
        self.id = node_id or self.type_name
        if isinstance(params, dict):
            params = self.validate_params(params, self.id)
        self.params = params

    @classmethod
    def validate_params(cls, params: dict, node_id: str = "") -> NodeParams:
        """``params`` checked against the ``Params`` model.

        Raises
        ------
        ParamError
            Naming the node, each bad parameter and its value (never pydantic's own
            ``ValidationError``).
        """
        try:
            return cls.Params.model_validate(params)
        except ValidationError as e:
            bad = []
            for err in e.errors():
                name = ".".join(str(x) for x in err["loc"])
                if err["loc"] and err["loc"][0] in params:
                    bad.append(f"parameter {name!r} = {params[err['loc'][0]]!r}: {err['msg']}")
                else:
                    bad.append(f"parameter {name!r}: {err['msg']}")
            raise ParamError(f"node {node_id or cls.type_name!r} ({cls.type_name}): " + "; ".join(bad)) from None

    @classmethod
    def path_params(cls) -> tuple[str, ...]:
        """Names of the parameters that hold data file paths (``format: path`` in their schema)."""
        return tuple(
            name
            for name, f in cls.Params.model_fields.items()
            if isinstance(f.json_schema_extra, dict) and f.json_schema_extra.get("format") == "path"
        )

    @classmethod
    def description(cls) -> str:
        """The first paragraph of the class docstring."""
        doc = inspect.getdoc(cls) or ""
        return doc.split("\n\n")[0].replace("\n", " ").strip()

    def check(self, ctx: "Any") -> list[str]:
        """Problems found without running (a missing file, say); one message each.

        ``ctx`` offers ``resolve_path``.  The default finds none.
        """
        return []

    def inspect(self, ctx: "Any") -> dict[str, Any] | None:
        """Output values to be had without a GPU when the graph is checked (a source's
        data), or None.  `Graph.notes` hands them to the nodes they feed.  Default: None."""
        return None

    def notes(self, ctx: "Any", **inputs: Any) -> list[str]:
        """What `inkgraph validate` should tell about how this node reads its inputs (a
        scale it inferred), one line each.  ``inputs`` holds the values that upstream
        nodes' `inspect` gave; a guess is told with ``ctx.warn``.  Default: none."""
        return []

    def screen_margin(self, camera: "Any") -> float:
        """How far (framebuffer pixels) this node looks around a pixel.

        Tiled renders overlap tiles by the sum of the margins of a graph's nodes, so
        screen-space neighbourhoods (SSAO radius, hatching taps, halo grid) join
        seamlessly.  Default: 0 (purely per-pixel or geometric).
        """
        return 0.0

    def preview_differs(self, **inputs: Any) -> bool:
        """Whether a preview frame (`FrameRequest.preview`) draws these inputs with less detail.

        Only then are preview and final results of this node kept apart in the cache,
        so starting or ending a drag re-runs only what a level of detail changes.
        Default: False.
        """
        return False

    def cache_token(self, ctx: "Any") -> Any:
        """Extra state the result depends on beyond params and inputs (a file's mtime)."""
        return None

    def run(self, ctx: "Any", **inputs: Any) -> dict[str, Any]:  # pragma: no cover - abstract
        raise TypeError(f"{type(self).__name__} does not define run()")
