"""The port type registry: what may travel along a link, and how it looks.

A port type declares the Python class of its values, where it sits in the subtype
tree (a ``Mask`` output fits a ``Texture`` input), its colour and pin shape in the
editor, a one-line summary of a value, an optional image preview, and whether a
value may cross to another process (batch workers: plain numpy data may, GPU
handles may not).  The editor, the docs and the executor's output checks all read
this registry; plugins add types through the same ``inkgraph.nodes`` entry points
as nodes (a module whose ``__all__`` lists `PortType` objects next to its nodes).
GL-free.

>>> port_type("Mesh").color, port_type("Mesh").pin_shape
((255, 158, 64), 'triangle')
"""
from __future__ import annotations

import re
import threading
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Callable, Iterator

import numpy as np

from .values import GBufferData, MeshData, PlanesData, StreamlinesData, StrokesData, TextureData, VolumeData
from .errors import GraphError

__all__ = [
    "PortType",
    "PortTypeRegistry",
    "PORT_TYPES",
    "PIN_SHAPES",
    "port_type",
    "port_type_of",
    "register_port_type",
]

#: The pin shapes the editor draws (hollow variants mark inputs that take several links).
PIN_SHAPES = ("circle", "triangle", "quad")
_NAME = re.compile(r"^[A-Z][A-Za-z0-9]*$")


@dataclass(frozen=True)
class PortType:
    """A port type.

    Parameters
    ----------
    name : str
        PascalCase, as graph files and node declarations spell it.
    value_class : type
        The class of the values a node puts on such a port (checked after each run).
    description : str
    parent : PortType, optional
        Its supertype: an output of this type may feed an input of the parent's.
    color : (int, int, int)
        The editor's pin and link colour, RGB 0..255.
    pin_shape : {"circle", "triangle", "quad"}
    summarizer : callable, optional
        ``summarizer(value) -> str``: one line about a value (the editor shows it for
        types without a preview).  Default: the type's name.
    previewer : callable, optional
        ``previewer(value, runtime) -> (H, W, 4) uint8`` array: how the editor and
        ``inkgraph render --output NODE.PORT`` show a value as an image; None: the
        type has no image (a summary is shown instead).
    crosses_processes : bool
        Whether a value is plain data that may be sent to another process (batch
        workers); False for values that hold GL handles of one context.
    """

    name: str
    value_class: type
    description: str
    parent: "PortType | None" = None
    color: tuple[int, int, int] = (190, 190, 190)
    pin_shape: str = "circle"
    summarizer: Callable[[Any], str] | None = None
    previewer: Callable[[Any, Any], np.ndarray] | None = None
    crosses_processes: bool = False

    def accepts(self, other: "PortType") -> bool:
        """Whether an output of type ``other`` may be linked into an input of this type."""
        t: PortType | None = other
        while t is not None:
            if t.name == self.name:
                return True
            t = t.parent
        return False

    def summary(self, value: Any) -> str:
        """One line about ``value`` (a list of values, for inputs with several links)."""
        if isinstance(value, list):
            return f"{len(value)} values"
        if self.summarizer is None:
            return self.name
        return self.summarizer(value)

    @property
    def previewable(self) -> bool:
        """Whether values of this type can be shown as an image."""
        return self.previewer is not None

    def preview(self, value: Any, runtime: Any) -> np.ndarray:
        """``value`` as an ``(H, W, 4)`` uint8 image, top row first.

        Raises
        ------
        GraphError
            For a type without a preview.
        """
        if self.previewer is None:
            raise GraphError(f"port type {self.name!r} has no image preview")
        return self.previewer(value, runtime)

    def problems(self) -> list[str]:
        """What is wrong with this declaration (empty when nothing is)."""
        out = []
        if not isinstance(self.name, str) or not _NAME.match(self.name):
            out.append(f"name {self.name!r} is not a PascalCase identifier")
        if not isinstance(self.value_class, type):
            out.append(f"value_class {self.value_class!r} is not a class")
        c = self.color
        if not (isinstance(c, tuple) and len(c) == 3 and all(isinstance(x, int) and 0 <= x <= 255 for x in c)):
            out.append(f"color {c!r} is not three integers 0..255")
        if self.pin_shape not in PIN_SHAPES:
            out.append(f"pin_shape {self.pin_shape!r} is not one of {', '.join(PIN_SHAPES)}")
        for attr in ("summarizer", "previewer"):
            f = getattr(self, attr)
            if f is not None and not callable(f):
                out.append(f"{attr} {f!r} is not callable")
        return out

    def __str__(self) -> str:
        return self.name


class PortTypeRegistry(Mapping):
    """Port type name to `PortType`; refuses duplicates and malformed declarations.

    A read-only mapping (``PORT_TYPES["Mesh"]``, ``"Mesh" in PORT_TYPES``) plus
    `register`.
    """

    def __init__(self) -> None:
        self._types: dict[str, PortType] = {}
        self._origin: dict[str, str] = {}
        self._lock = threading.Lock()

    def register(self, ptype: PortType, origin: str = "") -> PortType:
        """Add a port type (registering the same object again is a no-op).

        Raises
        ------
        GraphError
            When the name is taken by another declaration, the parent is not
            registered, or the declaration is malformed.
        """
        if not isinstance(ptype, PortType):
            raise GraphError(f"port types: {ptype!r} is not a PortType")
        origin = origin or getattr(ptype.value_class, "__module__", "?")
        with self._lock:
            have = self._types.get(ptype.name)
            if have is not None:
                if have == ptype:
                    return have
                raise GraphError(
                    f"port types: port type {ptype.name!r} from {origin!r} is already registered by {self._origin[ptype.name]!r}"
                )
            problems = ptype.problems()
            if ptype.parent is not None and self._types.get(ptype.parent.name) != ptype.parent:
                problems.append(f"parent {ptype.parent.name!r} is not a registered port type")
            if problems:
                raise GraphError([f"port types: port type {ptype.name!r}: {p}" for p in problems])
            self._types[ptype.name] = ptype
            self._origin[ptype.name] = origin
        return ptype

    def origin(self, name: str) -> str:
        """Who registered ``name`` (``"inkgraph"`` or a plugin's entry point)."""
        return self._origin[name]

    def of_value(self, value: Any) -> PortType | None:
        """The most specific registered type whose value class ``value`` is an instance of."""
        best = None
        for t in self._types.values():
            if isinstance(value, t.value_class) and (best is None or issubclass(t.value_class, best.value_class) and t.value_class is not best.value_class):
                best = t
        return best

    def __getitem__(self, name: str) -> PortType:
        return self._types[name]

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._types))

    def __len__(self) -> int:
        return len(self._types)


# ------------------------------------------------------------- built-in types
def _volume_summary(v: VolumeData) -> str:
    shape = "x".join(str(s) for s in v.array.shape)
    vox = np.sqrt((v.affine[:3, :3] ** 2).sum(0))
    return (f"Volume: {shape} voxels of {vox[0]:.2g}x{vox[1]:.2g}x{vox[2]:.2g} mm, "
            f"values {float(v.array.min()):.4g}..{float(v.array.max()):.4g}")


def _mesh_summary(m: MeshData) -> str:
    return f"Mesh: {m.n_triangles:,} triangles" + (" (empty)" if m.empty else "")


def _streamlines_summary(s: StreamlinesData) -> str:
    return f"Streamlines: {s.n_streamlines:,} streamlines, {len(s.points):,} points"


def _planes_summary(p: PlanesData) -> str:
    return f"Planes: {len(p)} cutting plane" + ("" if len(p) == 1 else "s")


def _strokes_summary(s: StrokesData) -> str:
    return f"Strokes: {len(s.groups)} groups in {len(s.layers())} layers, {s.n_points:,} points"


def _gbuffer_summary(g: GBufferData) -> str:
    return f"GBuffer: {g.size[0]}x{g.size[1]} pixels"


def _texture_summary(t: TextureData) -> str:
    return f"Texture: {t.size[0]}x{t.size[1]}, {t.components} x {t.dtype}"


def _image_preview(value, runtime) -> np.ndarray:
    from .display import to_image   # the display mapping (reading textures needs the runtime)

    return to_image(value, runtime)


_TEXTURE = PortType("Texture", TextureData, "A 2D GPU texture of any format.", color=(190, 190, 190), pin_shape="circle",
                    summarizer=_texture_summary, previewer=_image_preview)
_BUILTIN = (
    PortType("Volume", VolumeData, "A 3D scalar array with its voxel-to-world affine.", color=(178, 122, 255),
             pin_shape="quad", summarizer=_volume_summary, crosses_processes=True),
    PortType("Mesh", MeshData, "A GPU triangle mesh (indexed or soup) in world millimetres.", color=(255, 158, 64),
             pin_shape="triangle", summarizer=_mesh_summary),
    PortType("Streamlines", StreamlinesData, "Polylines (fiber tracts) in world millimetres.", color=(96, 214, 120),
             pin_shape="triangle", summarizer=_streamlines_summary, crosses_processes=True),
    PortType("GBuffer", GBufferData, "32-bit float world positions, normals, depth and object ids of one view.",
             color=(84, 164, 255), pin_shape="quad", summarizer=_gbuffer_summary, previewer=_image_preview),
    _TEXTURE,
    PortType("Mask", TextureData, "A single-channel coverage or label texture (0..1).", _TEXTURE, color=(80, 220, 210),
             pin_shape="circle", summarizer=_texture_summary, previewer=_image_preview),
    PortType("Image", TextureData, "An RGBA8 colour image.", _TEXTURE, color=(255, 214, 84), pin_shape="circle",
             summarizer=_texture_summary, previewer=_image_preview),
    PortType("Planes", PlanesData, "Cutting planes (point and normal each) in world millimetres.", color=(230, 130, 190),
             pin_shape="triangle", summarizer=_planes_summary, crosses_processes=True),
    PortType("Strokes", StrokesData, "Marks as geometry (polylines, outlines and dots with widths, paints, depth and "
             "layer) for the vector writers.", color=(40, 40, 40), pin_shape="triangle", summarizer=_strokes_summary,
             crosses_processes=True),
)

PORT_TYPES = PortTypeRegistry()
"""The process-wide port type registry: the built-in types, then plugins' (loaded with
the node registry, `inkgraph.registry.default_registry`)."""
for _t in _BUILTIN:
    PORT_TYPES.register(_t, origin="inkgraph")


def register_port_type(ptype: PortType, origin: str = "") -> PortType:
    """Add ``ptype`` to `PORT_TYPES` (see `PortTypeRegistry.register`)."""
    return PORT_TYPES.register(ptype, origin)


def port_type(name: str) -> PortType:
    """Look a port type up by name.

    Raises
    ------
    KeyError
        For an unknown name.
    """
    return PORT_TYPES[name]


def port_type_of(value: Any) -> PortType | None:
    """The registered type a value belongs to (``Texture`` for every `TextureData`)."""
    return PORT_TYPES.of_value(value)
