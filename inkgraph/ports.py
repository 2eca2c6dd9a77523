"""Port types and the values that travel along links.

A port type is a name plus the Python class of the value a node must put on such a
port.  Values keep their payload on the GPU (moderngl buffers and textures); the only
CPU-side parts are small metadata (bounds, affines, camera matrices) and, for the
CPU-born source types `Volume` and `Streamlines`, the arrays they were read from.

Compatibility is by subtype: a ``Mask`` or ``Image`` output may feed a ``Texture``
input, never the other way round.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

__all__ = [
    "PortType",
    "PORT_TYPES",
    "port_type",
    "VolumeData",
    "index_box_corners",
    "Region",
    "union_regions",
    "resize_region",
    "grow_region",
    "MeshData",
    "StreamlinesData",
    "GBufferData",
    "TextureData",
    "PlanesData",
    "Camera",
]


@dataclass
class Camera:
    """The camera a view-dependent result was made with.

    Attributes
    ----------
    view : (4, 4) ndarray
        World (RAS mm) to eye space.
    proj : (4, 4) ndarray
        Eye to clip space (already restricted to a tile, when tiled).
    size : (int, int)
        Framebuffer width and height in pixels (after supersampling).
    px_per_mm : float
        Pixels per millimetre at the scene centre's depth.
    pixel_scale : float
        Output-pixel to framebuffer-pixel factor (supersampling times DPI scale);
        mark sizes given in output pixels are multiplied by it.
    eye : (3,) ndarray
        Camera position in world space.
    center : (3,) ndarray
        Scene centre.
    orthographic : bool
    tile_origin : (int, int)
        Where this framebuffer's lower-left pixel lies in the full frame (tiled renders):
        screen-space patterns anchor to the full frame so tiles join seamlessly.
    frame_size : (int, int)
        Size of the full frame (equal to ``size`` unless tiled).
    """

    view: np.ndarray
    proj: np.ndarray
    size: tuple[int, int]
    px_per_mm: float
    pixel_scale: float
    eye: np.ndarray
    center: np.ndarray
    near: float
    far: float
    orthographic: bool = False
    tile_origin: tuple[int, int] = (0, 0)
    frame_size: tuple[int, int] | None = None

    @property
    def view_proj(self) -> np.ndarray:
        return self.proj @ self.view

    def gl(self, matrix: np.ndarray) -> bytes:
        """A matrix as the column-major float32 bytes a GLSL ``mat4`` uniform takes."""
        return np.ascontiguousarray(matrix.T, dtype="f4").tobytes()

    def screen_region(self, points: np.ndarray) -> "Region | None":
        """Framebuffer pixels that can show anything inside the convex hull of ``points``.

        Parameters
        ----------
        points : (N, 3) ndarray
            World positions (the vertices of a mesh's convex hull, or its box's corners).

        Returns
        -------
        region : (x0, y0, x1, y1) or None
            A `Region` of this framebuffer (one pixel of slack), empty when the hull
            projects off the frame; None when the hull reaches behind the eye, where a
            projection is unbounded, or a point is not finite.  A projective map keeps
            the hull of points in front of the eye convex, so whatever lies inside it,
            clipped or not, lands within the projected points' box.
        """
        p = np.asarray(points, float).reshape(-1, 3)
        if not len(p):
            return (0, 0, 0, 0)
        if not np.isfinite(p).all():
            return None
        clip = np.c_[p, np.ones(len(p))] @ self.view_proj.T
        w = clip[:, 3]
        if not np.all(w > 1e-6 * np.abs(w).max()):
            return None
        ndc = clip[:, :2] / w[:, None]
        if not np.isfinite(ndc).all():
            return None
        width, height = self.size
        x = (ndc[:, 0] * 0.5 + 0.5) * width
        y = (ndc[:, 1] * 0.5 + 0.5) * height
        x0, x1 = max(0, math.floor(x.min()) - 1), min(width, math.ceil(x.max()) + 1)
        y0, y1 = max(0, math.floor(y.min()) - 1), min(height, math.ceil(y.max()) + 1)
        if x1 <= x0 or y1 <= y0:
            return (0, 0, 0, 0)
        return (x0, y0, x1, y1)


Region = tuple[int, int, int, int]
"""Framebuffer pixels ``(x0, y0, x1, y1)``: GL's lower-left origin, ``x1`` and ``y1`` exclusive.

A view-dependent result with a region holds, outside it, exactly what its node gives a
background pixel (its clear value), so a later screen pass can draw that region alone
(a scissor) and clear the rest: on a software rasteriser each pass costs in proportion
to the pixels it shades.  None stands for the whole frame.
"""


def union_regions(regions, size: tuple[int, int]) -> Region | None:
    """The smallest region of a ``size`` frame holding all of ``regions`` (None if any is None)."""
    regions = list(regions)
    if any(r is None for r in regions):
        return None
    boxes = [r for r in regions if r[2] > r[0] and r[3] > r[1]]
    if not boxes:
        return (0, 0, 0, 0)
    x0, y0 = min(r[0] for r in boxes), min(r[1] for r in boxes)
    x1, y1 = max(r[2] for r in boxes), max(r[3] for r in boxes)
    return (max(0, x0), max(0, y0), min(size[0], x1), min(size[1], y1))


def grow_region(region: Region | None, margin: float, size: tuple[int, int]) -> Region | None:
    """``region`` widened by ``margin`` pixels each side (rounded up), within a ``size`` frame.

    For a pass whose marks reach past what it reads (strips drawn around lines, a
    neighbourhood's samples).  An empty region stays empty.
    """
    if region is None or region[2] <= region[0] or region[3] <= region[1]:
        return region
    m = math.ceil(margin)
    return (max(0, region[0] - m), max(0, region[1] - m), min(size[0], region[2] + m), min(size[1], region[3] + m))


def resize_region(region: Region | None, src: tuple[int, int], dst: tuple[int, int]) -> Region | None:
    """``region`` of a ``src``-sized frame, widened to whole pixels of a ``dst``-sized one.

    One pixel of slack each side, for the rounding of a pass that reads the other size.
    """
    if region is None or tuple(src) == tuple(dst):
        return region
    if region[2] <= region[0] or region[3] <= region[1]:
        return (0, 0, 0, 0)
    sx, sy = dst[0] / src[0], dst[1] / src[1]
    return (
        max(0, math.floor(region[0] * sx) - 1),
        max(0, math.floor(region[1] * sy) - 1),
        min(dst[0], math.ceil(region[2] * sx) + 1),
        min(dst[1], math.ceil(region[3] * sy) + 1),
    )


def index_box_corners(affine: np.ndarray, lo, hi) -> np.ndarray:
    """(8, 3) world positions of the corners of the voxel-index box ``[lo, hi]``.

    Corner ``k`` takes ``hi`` on the axes whose bit is set: 4 for i, 2 for j, 1 for k,
    so two corners differing in one bit share an edge.
    """
    ijk = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], float)
    return ijk @ np.asarray(affine)[:3, :3].T + np.asarray(affine)[:3, 3]


@dataclass
class VolumeData:
    """A scalar 3D volume placed in world RAS millimetres.

    Attributes
    ----------
    array : (I, J, K) float32 ndarray
        Voxel values in the file's voxel order.
    affine : (4, 4) ndarray
        Voxel indices to world RAS mm.
    source : str
        Where it came from (a file path), for messages.
    """

    array: np.ndarray
    affine: np.ndarray
    source: str = ""
    _texture: Any = field(default=None, repr=False)
    _derived: dict = field(default_factory=dict, repr=False)   # smoothed copies, boxes: computed once

    def smoothed(self, sigma: float) -> "VolumeData":
        """This volume Gaussian-smoothed by ``sigma`` voxels, computed once per sigma.

        Kept with the volume, so nodes that smooth it alike (IsoExtract, PlaneMask)
        share one result, and a node re-made by a parameter change finds it again.
        """
        if sigma <= 0:
            return self

        def smooth():
            from scipy.ndimage import gaussian_filter

            array = gaussian_filter(self.array, float(sigma), mode="nearest").astype(np.float32)
            return VolumeData(array, self.affine, self.source)

        return self.cached(("smoothed", float(sigma)), smooth)

    def cached(self, key, compute):
        """``compute()``, computed once per ``key`` and kept with this volume.

        For what a node derives from the voxels alone (not from the view), so that every
        frame, and a node re-made by a parameter change, finds it again.
        """
        if key not in self._derived:
            self._derived[key] = compute()
        return self._derived[key]

    def index_box_above(self, threshold: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Voxel-index box ``(lo, hi)`` holding every point where the trilinear
        interpolation of the volume exceeds ``threshold`` (the voxels above it, widened
        by one voxel), clipped to the grid; None when no voxel exceeds it.  Computed
        once per threshold."""

        def box():
            idx = np.argwhere(self.array > threshold)
            if len(idx) == 0:
                return None
            shape = np.array(self.array.shape[:3], float)
            return np.maximum(idx.min(0) - 1.0, -0.5), np.minimum(idx.max(0) + 1.0, shape - 0.5)

        return self.cached(("above", float(threshold)), box)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) world-space axis-aligned bounds of the voxel grid's corners."""
        world = index_box_corners(self.affine, np.zeros(3), np.array(self.array.shape[:3]) - 1)
        return np.stack([world.min(0), world.max(0)])

    def texture(self, ctx):
        """The volume as a single-channel float 3D texture, uploaded once."""
        if self._texture is None:
            data = np.asfortranarray(self.array, dtype="f4")
            tex = ctx.texture3d(self.array.shape[:3], 1, data.tobytes(order="F"), dtype="f4")
            tex.filter = (0x2601, 0x2601)  # GL_LINEAR
            tex.repeat_x = tex.repeat_y = tex.repeat_z = False
            self._texture = tex
        return self._texture

    def release(self) -> None:
        if self._texture is not None:
            self._texture.release()
            self._texture = None
        for v in self._derived.values():
            if isinstance(v, VolumeData):
                v.release()
        self._derived.clear()


@dataclass
class MeshData:
    """A triangle mesh on the GPU, in world millimetres.

    Indexed meshes (the scikit-image path, segmented surfaces, GIFTI) share each vertex
    between its triangles: software rasterisers such as llvmpipe shade vertices on one
    thread, so drawing 130 000 shared vertices instead of 780 000 soup corners halves the
    G-buffer pass.  The compute-shader iso-surface is a soup (``index`` is None).

    Attributes
    ----------
    buffer : moderngl.Buffer
        Interleaved float32 ``(x, y, z, nx, ny, nz)`` per vertex.
    n_vertices : int
        Vertices in ``buffer``.
    bounds : (2, 3) ndarray
        World-space bounds; ``nan`` for an empty mesh.
    object_id : int
        Identifier written into the G-buffer so downstream nodes can treat objects apart.
    index : moderngl.Buffer or None
        uint32 vertex indices, three a triangle; None for a soup (three vertices a triangle).
    n_indices : int
        Indices in ``index`` (0 for a soup).
    lod : MeshData or None
        A coarser version of the same surface that interactive previews draw instead
        (level of detail for large meshes); None: previews draw this one.
    hull : (K, 3) ndarray or None
        Points whose convex hull holds the mesh (the vertices of its convex hull), from
        which `Camera.screen_region` finds the pixels it can cover; None: the corners
        of ``bounds`` serve.
    winding : int
        +1 when its triangles turn counter-clockwise seen from outside, -1 clockwise,
        0 unknown (a soup from the GPU) or enclosing no volume; for back-face culling.
    """

    buffer: Any
    n_vertices: int
    bounds: np.ndarray
    object_id: int = 1
    name: str = ""
    index: Any = None
    n_indices: int = 0
    lod: Optional["MeshData"] = None
    hull: Any = None
    winding: int = 0

    def for_frame(self, preview: bool) -> "MeshData":
        """The mesh a frame draws: the level of detail in a preview, when there is one."""
        return self.lod if preview and self.lod is not None else self

    @property
    def n_triangles(self) -> int:
        return (self.n_indices if self.index is not None else self.n_vertices) // 3

    @property
    def empty(self) -> bool:
        return self.n_triangles == 0

    def triangles(self) -> np.ndarray:
        """Read the mesh back as ``(M, 3, 6)`` float32 corners ``(x, y, z, nx, ny, nz)``."""
        data = np.frombuffer(self.buffer.read(), np.float32)[: self.n_vertices * 6].reshape(-1, 6)
        if self.index is None:
            return data.reshape(-1, 3, 6)
        idx = np.frombuffer(self.index.read(), np.uint32)[: self.n_indices]
        return data[idx].reshape(-1, 3, 6)

    def vertex_array(self, gl, program, *attributes: str):
        """A vertex array drawing this mesh with ``program`` (position and normal attributes)."""
        content = [(self.buffer, "3f 3f", *attributes)]
        if self.index is None:
            return gl.vertex_array(program, content)
        return gl.vertex_array(program, content, index_buffer=self.index, index_element_size=4)

    @property
    def draw_count(self) -> int:
        """Vertices a draw call of this mesh processes (indices when indexed)."""
        return self.n_indices if self.index is not None else self.n_vertices

    def outline_points(self) -> np.ndarray:
        """``(K, 3)`` points whose convex hull holds the mesh: ``hull``, or the bounds' corners."""
        if self.hull is not None:
            return self.hull
        if self.empty:
            return np.zeros((0, 3))
        return index_box_corners(np.eye(4), *self.bounds)


@dataclass
class StreamlinesData:
    """Polylines in world RAS millimetres, with their points on the GPU.

    Attributes
    ----------
    points : (N, 3) float32 ndarray
        All points, streamline after streamline (kept: streamlines are CPU-born).
    offsets : (S,) int64 ndarray
        Index of each streamline's first point.
    lengths : (S,) int64 ndarray
        Number of points of each streamline.
    buffer : moderngl.Buffer or None
        ``points`` uploaded once (float32 xyz, tightly packed), for vertex pulling.
    segments : moderngl.Buffer or None
        uint32 index into ``buffer`` of the first point of every segment (a point and
        the next one of the same streamline), uploaded once.  The GPU copies hold the
        streamlines in the order of `preview_order` (see `inkgraph.meshes.streamlines_to_gpu`).
    n_segments : int
    segment_cuts : (S,) int64 ndarray or None
        Segments in ``segments`` up to and including each streamline of that order, so
        that a prefix of the buffer holding whole streamlines can be drawn.
    """

    points: np.ndarray
    offsets: np.ndarray
    lengths: np.ndarray
    buffer: Any = None
    source: str = ""
    segments: Any = None
    n_segments: int = 0
    segment_cuts: Any = None

    @staticmethod
    def offsets_of(lengths: np.ndarray) -> np.ndarray:
        """``(S,)`` int64 start of each streamline in ``points`` when they lie one after the other."""
        lengths = np.asarray(lengths, np.int64)
        return np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64) if len(lengths) else np.zeros(0, np.int64)

    def preview_order(self) -> np.ndarray:
        """A fixed shuffle of the streamline indices (the same for every file of that count).

        Any prefix of it is an evenly spread subset of the bundles, which is what an
        interactive preview with a segment budget draws.
        """
        return np.random.default_rng(0).permutation(len(self.lengths))

    def segment_starts(self, order: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Index of each segment's first point, streamline by streamline in ``order``.

        Returns
        -------
        starts : (n_segments,) uint32
        cuts : (len(order),) int64
            Segments up to and including each streamline of ``order``.
        """
        order = np.arange(len(self.lengths)) if order is None else np.asarray(order)
        counts = np.maximum(self.lengths[order] - 1, 0).astype(np.int64)
        cuts = np.cumsum(counts)
        total = int(cuts[-1]) if len(cuts) else 0
        # the k-th segment of a streamline starts at its offset + k
        first = np.repeat(self.offsets[order].astype(np.int64) - (cuts - counts), counts)
        return (first + np.arange(total, dtype=np.int64)).astype(np.uint32), cuts

    @property
    def n_streamlines(self) -> int:
        return int(len(self.lengths))

    @functools.cached_property
    def bounds(self) -> np.ndarray:
        """(2, 3) world bounds of the points, computed once: every frame's camera asks,
        and a pass over 20 million points takes a second or more."""
        if len(self.points) == 0:
            return np.full((2, 3), np.nan)
        return np.stack([self.points.min(0), self.points.max(0)]).astype(float)


@dataclass
class GBufferData:
    """Deferred-shading buffers of one view (paper §3.2.2).

    Attributes
    ----------
    position : moderngl.Texture
        RGBA32F: world position xyz and the object id in w (0 = background).
    normal : moderngl.Texture
        RGBA16F: world normal xyz, eye-space linear depth in w.
    depth : moderngl.Texture
        The depth attachment (window-space depth, 0..1).
    camera : Camera
    region : Region or None
        The pixels the surfaces may cover; outside it every target holds background.
    object_regions : dict of int to Region or None
        The same for each object id drawn (empty: unknown, ``region`` stands for all).
    """

    position: Any
    normal: Any
    depth: Any
    camera: Camera
    region: Optional[Region] = None
    object_regions: dict = field(default_factory=dict)

    def region_of(self, objects) -> Optional[Region]:
        """The pixels that objects ``objects`` (ids) may cover; all objects when empty."""
        if not objects or self.region is None or not self.object_regions:
            return self.region
        return union_regions((self.object_regions.get(i, (0, 0, 0, 0)) for i in objects), self.size)

    @property
    def size(self) -> tuple[int, int]:
        return self.camera.size


@dataclass
class TextureData:
    """A 2D texture with its format, as carried by ``Texture``, ``Mask`` and ``Image`` ports.

    Attributes
    ----------
    texture : moderngl.Texture
    camera : Camera or None
        The camera of the view it was rendered for, when view-dependent.
    display : str
        "ink": 1 means ink, shown dark on white when looked at; "value" otherwise.
    region : Region or None
        Pixels outside which the texture holds what its node gives background pixels;
        None: it may differ anywhere.
    """

    texture: Any
    camera: Camera | None = None
    display: str = "value"
    region: Optional[Region] = None

    @property
    def size(self) -> tuple[int, int]:
        return self.texture.size

    @property
    def components(self) -> int:
        return self.texture.components

    @property
    def dtype(self) -> str:
        return self.texture.dtype


@dataclass
class PlanesData:
    """Cutting planes in world RAS millimetres (paper §3.3).

    A plane removes what lies on the positive side of its normal.  The plane masks
    that planes give rise to label plane ``k``'s gray matter `gray_code` ``(k)`` and
    every plane's white region `WHITE` (paper §3.4, Fig. 9(b)); 0 is no cut.

    Attributes
    ----------
    planes : list of ((3,) ndarray, (3,) ndarray)
        ``(point, unit normal)`` per plane.
    """

    planes: list
    WHITE = 255
    MAX_PLANES = 6

    @staticmethod
    def gray_code(index: int) -> int:
        """The 8-bit mask value of plane ``index``'s gray matter: 40, 72, 104..."""
        return 40 + 32 * int(index)

    def equations(self) -> np.ndarray:
        """``(n, 4)`` float32 rows ``(nx, ny, nz, d)``: removed where ``dot(n, x) > d``."""
        out = np.zeros((len(self.planes), 4), "f4")
        for i, (p, n) in enumerate(self.planes):
            out[i, :3] = n
            out[i, 3] = float(np.dot(n, p))
        return out

    def __len__(self) -> int:
        return len(self.planes)


@dataclass(frozen=True)
class PortType:
    """A port type: its name, the value class it carries and its supertype."""

    name: str
    value_class: type
    description: str
    parent: "PortType | None" = None

    def accepts(self, other: "PortType") -> bool:
        """Whether an output of type ``other`` may be linked into an input of this type."""
        t: PortType | None = other
        while t is not None:
            if t.name == self.name:
                return True
            t = t.parent
        return False

    def __str__(self) -> str:
        return self.name


_TEXTURE = PortType("Texture", TextureData, "A 2D GPU texture of any format.")
PORT_TYPES: dict[str, PortType] = {
    t.name: t
    for t in (
        PortType("Volume", VolumeData, "A 3D scalar array with its voxel-to-world affine."),
        PortType("Mesh", MeshData, "A GPU triangle mesh (indexed or soup) in world millimetres."),
        PortType("Streamlines", StreamlinesData, "Polylines (fiber tracts) in world millimetres."),
        PortType("GBuffer", GBufferData, "32-bit float world positions, normals, depth and object ids of one view."),
        _TEXTURE,
        PortType("Mask", TextureData, "A single-channel coverage or label texture (0..1).", _TEXTURE),
        PortType("Image", TextureData, "An RGBA8 colour image.", _TEXTURE),
        PortType("Planes", PlanesData, "Cutting planes (point and normal each) in world millimetres."),
    )
}


def port_type(name: str) -> PortType:
    """Look a port type up by name.

    Raises
    ------
    KeyError
        For an unknown name.
    """
    return PORT_TYPES[name]
