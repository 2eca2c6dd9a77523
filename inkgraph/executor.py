"""Runs a validated graph for one frame request, with an output cache.

A node's cache key is its type, its parameters, the keys of its inputs, any extra
token it declares (a file's modification time) and, only for view-dependent nodes,
the camera.  So a parameter change re-runs that node and what is downstream, and a
camera move re-runs only view-dependent nodes (paper §3.2.1: the iso-surface is
re-extracted only when the threshold changes; this is that idea for every node).

Frames run in two phases: first the nodes that do not depend on the view (sources,
extraction), whose geometry gives the scene's bounds; then the camera is built and
the view-dependent nodes run.  Only the requested output is read back, once.
"""
from __future__ import annotations

import hashlib
import json
import time
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import moderngl
import networkx as nx
import numpy as np

from .camera import make_camera
from .errors import DataWarning, GPUError, GraphError, InkgraphError, ParamError
from .graph import Graph, parse_endpoint
from .gpu.runtime import GPURuntime, get_runtime
from .node import Node
from .ports import Camera, GBufferData, MeshData, StreamlinesData, TextureData, VolumeData
from .registry import NodeRegistry, default_registry
from .resources import resolve_path
from .view import View

__all__ = ["Executor", "FrameRequest", "NodeStats", "RunContext", "to_image", "parse_size"]

REFERENCE_DPI = 96.0
MAX_PIXELS = 400_000_000  # beyond this a single frame's buffers would not fit any machine


def parse_size(text: str) -> tuple[int, int]:
    """``"935x888"`` to ``(935, 888)``.

    Raises
    ------
    ParamError
        For anything but two positive integers.
    """
    parts = str(text).lower().split("x")
    try:
        if len(parts) != 2:
            raise ValueError
        w, h = int(parts[0]), int(parts[1])
    except ValueError:
        raise ParamError(f"--size {text!r}: expected WIDTHxHEIGHT in pixels, such as 935x888") from None
    if w < 1 or h < 1:
        raise ParamError(f"--size {text!r}: width and height must be at least 1 pixel")
    return w, h


@dataclass(frozen=True)
class FrameRequest:
    """What to render: output size, view, supersampling, resolution and tile."""

    size: tuple[int, int]
    view: View
    ssaa: int = 1
    dpi: float = REFERENCE_DPI
    tile: tuple[int, int, int, int] | None = None
    stereo: str = "none"
    eye_separation: float = 0.0
    max_tile: int | None = None
    threshold: float | None = None
    preview: bool = False   # an interactive frame: nodes may draw a level of detail
    eye: int = 0            # stereo: -1 the left eye, 1 the right, 0 mono (see make_camera)

    def __post_init__(self):
        w, h = self.size
        if not (isinstance(w, (int, np.integer)) and isinstance(h, (int, np.integer))) or w < 1 or h < 1:
            raise ParamError(f"size {self.size!r}: width and height must be whole numbers of at least 1 pixel")
        if not (1 <= int(self.ssaa) <= 8):
            raise ParamError(f"ssaa {self.ssaa!r}: must be between 1 and 8")
        if not (0 < self.dpi <= 9600):
            raise ParamError(f"dpi {self.dpi!r}: must be above 0 and at most 9600")
        if w * h > MAX_PIXELS:
            raise ParamError(f"size {w}x{h} is {w * h} pixels; the limit is {MAX_PIXELS} pixels")
        if self.stereo not in ("none", "anaglyph"):
            raise ParamError(f"stereo {self.stereo!r}: must be 'none' or 'anaglyph'")
        if not (0 <= self.eye_separation <= 1000):
            raise ParamError(f"eye separation {self.eye_separation!r}: must be between 0 (automatic) and 1000 mm")
        if self.eye not in (-1, 0, 1):
            raise ParamError(f"eye {self.eye!r}: must be -1 (left), 0 (mono) or 1 (right)")

    @classmethod
    def make(cls, graph: Graph, size=None, view=None, ssaa=None, dpi=None, tile=None, stereo=None, max_tile=None, preview: bool = False,
             eye_separation=None) -> "FrameRequest":
        s = graph.settings
        return cls(
            tuple(size if size is not None else s.size),
            view if view is not None else graph.view,
            int(ssaa if ssaa is not None else s.ssaa),
            float(dpi if dpi is not None else s.dpi),
            tile,
            stereo if stereo is not None else s.stereo,
            float(eye_separation if eye_separation is not None else s.eye_separation),
            max_tile if max_tile is not None else s.max_tile,
            s.threshold,
            preview,
        )

    @property
    def framebuffer_size(self) -> tuple[int, int]:
        return self.size[0] * self.ssaa, self.size[1] * self.ssaa

    @property
    def pixel_scale(self) -> float:
        """Framebuffer pixels per output pixel at 96 dpi (mark sizes scale by it)."""
        return self.ssaa * self.dpi / REFERENCE_DPI


@dataclass
class NodeStats:
    """How often a node ran and how long it took (seconds)."""

    runs: int = 0
    hits: int = 0
    cpu_time: float = 0.0
    gpu_time: float = 0.0
    last_cpu: float = 0.0
    last_gpu: float = 0.0


@dataclass
class _Entry:
    key: str
    outputs: dict[str, Any]
    owned: list = field(default_factory=list)


class RunContext:
    """What a node's ``run`` may use: the GPU, the camera, owned allocations, paths.

    Everything allocated through `texture` and `buffer` belongs to the node's cache
    entry and is released (textures back to the pool) when the entry is replaced.
    """

    def __init__(self, runtime: GPURuntime, node_id: str, camera: Camera | None, frame: FrameRequest, base_dir=None):
        self.gpu: GPURuntime = runtime
        self.ctx = runtime.ctx
        self.node_id = node_id
        self.camera = camera
        self.frame = frame
        self.base_dir = base_dir
        self._owned: list = []

    @property
    def preview(self) -> bool:
        """An interactive frame (the editor's preview): a node may draw a level of detail."""
        return self.frame.preview

    @property
    def size(self) -> tuple[int, int]:
        """Framebuffer size of this frame (or tile)."""
        return self.camera.size if self.camera is not None else self.frame.framebuffer_size

    def texture(self, size=None, components: int = 4, dtype: str = "f1", depth: bool = False):
        tex = self.gpu.pool.acquire(size or self.size, components, dtype, depth)
        self._owned.append(("tex", tex))
        return tex

    @contextmanager
    def scratch(self, size=None, components: int = 4, dtype: str = "f1", depth: bool = False):
        """A pooled texture for use within this run only; back to the pool on exit."""
        tex = self.gpu.pool.acquire(size or self.size, components, dtype, depth)
        try:
            yield tex
        finally:
            self.gpu.pool.release(tex)

    def buffer(self, data=None, reserve: int = 0):
        buf = self.ctx.buffer(data) if data is not None else self.ctx.buffer(reserve=max(reserve, 4))
        self._owned.append(("obj", buf))
        return buf

    def own(self, obj):
        """Hand any releasable GL object (or VolumeData) to the cache entry."""
        self._owned.append(("obj", obj))
        return obj

    def program(self, name: str, defines: dict | None = None, root=None):
        """A compiled program of ``shaders/NAME.glsl``; plugins pass their own shader ``root``."""
        return self.gpu.program(name, defines, root)

    def target(self, color: list, depth=None, clear: tuple | None = None):
        """Bind a temporary framebuffer over ``color`` textures (and ``depth``) for drawing."""
        return self.gpu.target(color, depth, clear)

    def resolve_path(self, path: str):
        return resolve_path(path, self.base_dir)

    def warn(self, message: str) -> None:
        warnings.warn(f"node {self.node_id!r}: {message}", DataWarning, stacklevel=2)


def _release_owned(pool, owned: list) -> None:
    for kind, obj in owned:
        if kind == "tex":
            pool.release(obj)
        else:
            obj.release()


class Executor:
    """Runs a graph frame after frame, re-running only what changed.

    Parameters
    ----------
    graph : Graph
        Validated on construction and on each `update` (raises :class:`GraphError`).
    runtime : GPURuntime, optional
        Defaults to the calling thread's shared runtime.
    profile : bool
        Finish the GPU after each node and time it with GL timer queries.
    """

    def __init__(self, graph: Graph, runtime: GPURuntime | None = None, registry: NodeRegistry | None = None, profile: bool = False):
        self.runtime = runtime or get_runtime()
        self.registry = registry or default_registry()
        self.profile = profile
        self.stats: dict[str, NodeStats] = {}
        self._cache: dict[str, _Entry] = {}
        self._nodes: dict[str, Node] = {}
        self._param_keys: dict[str, str] = {}
        self._query = None
        self.graph: Graph = graph
        self.update(graph)

    # ---------------------------------------------------------------- set-up
    def update(self, graph: Graph) -> None:
        """Adopt an edited graph; cached results whose keys still match stay valid."""
        graph.check(self.registry)
        self.graph = graph.copy()
        nodes = {}
        for nid, spec in self.graph.nodes.items():
            cls = self.registry.get(spec.type)
            params = cls.Params.model_validate(spec.params)
            pkey = json.dumps([spec.type, params.model_dump(mode="json")], sort_keys=True)
            old = self._nodes.get(nid)
            nodes[nid] = old if old is not None and self._param_keys.get(nid) == pkey else cls(params, nid)
            self._param_keys[nid] = pkey
            self.stats.setdefault(nid, NodeStats())
        for nid in list(self._cache):
            if nid not in nodes:
                _release_owned(self.runtime.pool, self._cache.pop(nid).owned)
        self._nodes = nodes
        self._order = self.graph.topological_order()
        self._nx = self.graph.to_networkx()
        self._inputs: dict[str, list] = {nid: [] for nid in nodes}
        for link in self.graph.links:
            self._inputs[link.dst].append(link)
        self._dynamic: dict[str, bool] = {}
        for nid in self._order:
            self._dynamic[nid] = type(nodes[nid]).view_dependent or any(self._dynamic[l.src] for l in self._inputs[nid])

    def node(self, node_id: str) -> Node:
        return self._nodes[node_id]

    def run_counts(self) -> dict[str, int]:
        return {nid: s.runs for nid, s in self.stats.items()}

    def reset_stats(self) -> None:
        for s in self.stats.values():
            s.runs = s.hits = 0
            s.cpu_time = s.gpu_time = s.last_cpu = s.last_gpu = 0.0

    # --------------------------------------------------------------- running
    def render(self, request: FrameRequest, outputs: list[str] | None = None) -> dict[str, Any]:
        """Run what the requested ``NODE.PORT`` outputs need; return their values."""
        outputs = outputs or ([self.graph.output] if self.graph.output else [])
        if not outputs:
            raise GraphError("graph has no 'output' and none was asked for")
        targets = []
        for o in outputs:
            nid, port = parse_endpoint(o)
            if nid not in self._nodes:
                raise GraphError(f"output {o!r}: no node {nid!r}")
            if port not in type(self._nodes[nid]).outputs:
                names = ", ".join(type(self._nodes[nid]).outputs)
                raise GraphError(f"output {o!r}: node {nid!r} has no output {port!r} (outputs: {names})")
            targets.append((nid, port))
        self._check_size(request)
        order = self._plan([n for n, _ in targets])
        keys = self._run_static(order, request)
        camera = self.camera_for(request, [n for n in order if not self._dynamic[n]])
        cam_key = _camera_key(camera)
        for nid in order:
            if self._dynamic[nid]:
                keys[nid] = self._run(nid, camera, request, keys, cam_key)
        self.runtime.check_error("after rendering")
        self.runtime.uploads.collect()   # between frames: release evicted uploads and those of dropped data
        return {f"{n}.{p}": self._cache[n].outputs[p] for n, p in targets}

    def _plan(self, node_ids: list[str]) -> list[str]:
        """The nodes the given ones need, in topological order."""

        needed = set(node_ids)
        for nid in node_ids:
            needed |= nx.ancestors(self._nx, nid)
        return [n for n in self._order if n in needed]

    def _run_static(self, order: list[str], request: FrameRequest) -> dict[str, str]:
        keys: dict[str, str] = {}
        for nid in order:
            if not self._dynamic[nid]:
                keys[nid] = self._run(nid, None, request, keys)
        return keys

    def prepare(self, request: FrameRequest, output: str | None = None) -> Camera:
        """Run the view-independent part of what ``output`` needs; return the camera."""
        out = output or self.graph.output
        nid, _ = parse_endpoint(out)
        order = self._plan([nid])
        self._run_static(order, request)
        return self.camera_for(request, [n for n in order if not self._dynamic[n]])

    def camera_for(self, request: FrameRequest, static_nodes: list[str] | None = None) -> Camera:
        """The camera of ``request``, framing the geometry of the static nodes run so far."""
        if static_nodes is None:
            static_nodes = [n for n in self._cache if not self._dynamic.get(n, True)]
        geom, vols = [], []
        for nid in static_nodes:
            entry = self._cache.get(nid)
            if entry is None:
                continue
            for v in entry.outputs.values():
                items = v if isinstance(v, list) else [v]
                for it in items:
                    if isinstance(it, (MeshData, StreamlinesData)) and not (isinstance(it, MeshData) and it.empty):
                        geom.append(it.bounds)
                    elif isinstance(it, VolumeData):
                        vols.append(it.bounds)
        return make_camera(request.view, geom or vols, request.framebuffer_size, request.pixel_scale, request.tile,
                           eye=request.eye, eye_separation=request.eye_separation)

    def _check_size(self, request: FrameRequest) -> None:
        w, h = request.framebuffer_size
        if request.tile is not None:
            w, h = request.tile[2], request.tile[3]
        limit = min(self.runtime.max_texture_size, *self.runtime.max_viewport)
        if w > limit or h > limit:
            raise ParamError(
                f"size {request.size[0]}x{request.size[1]} with ssaa {request.ssaa} needs a {w}x{h} framebuffer; "
                f"this GPU's limit is {limit}x{limit} pixels"
            )

    def _run(self, nid: str, camera: Camera | None, request: FrameRequest, keys: dict[str, str], cam_key: str = "") -> str:
        node = self._nodes[nid]
        cls = type(node)
        spec_inputs: dict[str, list] = {}
        for link in self._inputs[nid]:
            spec_inputs.setdefault(link.dst_port, []).append(link)
        h = hashlib.sha256()
        h.update(self._param_keys[nid].encode())
        for port in sorted(spec_inputs):
            for link in spec_inputs[port]:
                h.update(f"|{port}<{keys[link.src]}.{link.src_port}".encode())
        token = node.cache_token(self._check_ctx())
        if token is not None:
            h.update(f"|token={token!r}".encode())
        if cls.view_dependent:
            h.update(f"|view={cam_key}".encode())
        kwargs = {}
        for port, inp in cls.inputs.items():
            links = spec_inputs.get(port, [])
            values = [self._cache[l.src].outputs[l.src_port] for l in links]
            kwargs[port] = values if inp.multiple else (values[0] if values else None)
        # a preview drawn with less detail never stands in for a final frame (nor the
        # reverse); downstream keys follow through the input keys
        if request.preview and node.preview_differs(**kwargs):
            h.update(b"|preview")
        key = h.hexdigest()
        stats = self.stats[nid]
        entry = self._cache.get(nid)
        if entry is not None and entry.key == key:
            stats.hits += 1
            return key
        ctx = RunContext(self.runtime, nid, camera, request, self.graph.base_dir)
        query = None
        if self.profile:
            if self._query is None:
                self._query = self.runtime.ctx.query(time=True)
            query = self._query
        t0 = time.perf_counter()
        try:
            if query is not None:
                with query:
                    outputs = node.run(ctx, **kwargs)
                self.runtime.ctx.finish()
            else:
                outputs = node.run(ctx, **kwargs)
        except InkgraphError as e:
            _release_owned(self.runtime.pool, ctx._owned)
            raise _with_node(e, nid, cls.type_name) from None
        except moderngl.Error as e:
            # the driver refused an allocation or a call: out of GPU memory, most often
            _release_owned(self.runtime.pool, ctx._owned)
            msg = str(e).strip().splitlines()[0] if str(e).strip() else "OpenGL error"
            raise GPUError(f"node {nid!r} ({cls.type_name}): the GPU refused the work ({msg}); try a smaller --size or --max-tile") from None
        except MemoryError:
            _release_owned(self.runtime.pool, ctx._owned)
            raise GPUError(f"node {nid!r} ({cls.type_name}): out of memory; try a smaller --size or --max-tile") from None
        except BaseException:
            _release_owned(self.runtime.pool, ctx._owned)
            raise
        cpu = time.perf_counter() - t0
        if query is not None:
            gpu = min(query.elapsed / 1e9, cpu)  # the first query can read back garbage
            stats.gpu_time += gpu
            stats.last_gpu = gpu
        stats.runs += 1
        stats.cpu_time += cpu
        stats.last_cpu = cpu
        self._check_outputs(node, outputs)
        if entry is not None:
            _release_owned(self.runtime.pool, entry.owned)
        self._cache[nid] = _Entry(key, outputs, ctx._owned)
        return key

    def _check_ctx(self):
        from .graph import _CheckContext

        return _CheckContext(self.graph.base_dir)

    @staticmethod
    def _check_outputs(node: Node, outputs: dict) -> None:
        cls = type(node)
        if not isinstance(outputs, dict) or set(outputs) != set(cls.outputs):
            raise TypeError(f"node {node.id!r} ({cls.type_name}).run returned {sorted(outputs or {})}, expected outputs {sorted(cls.outputs)}")
        for port, out in cls.outputs.items():
            if not isinstance(outputs[port], out.port_type.value_class):
                raise TypeError(
                    f"node {node.id!r} ({cls.type_name}) put a {type(outputs[port]).__name__} on output {port!r} "
                    f"of type {out.type}"
                )

    def render_array(self, request: FrameRequest, output: str | None = None) -> np.ndarray:
        """Render and read ``output`` back as an ``(H, W, 4)`` uint8 image at output size.

        Frames larger than the GPU allows (or than ``max_tile``) are rendered in tiles
        that overlap by the nodes' screen margins and equal the untiled image; stereo
        requests render both eyes through the same cache and combine them.
        """
        if request.threshold is not None:
            import dataclasses

            img = self.render_array(dataclasses.replace(request, threshold=None), output)
            gray = img[..., :3].astype(np.float32) @ np.array([0.299, 0.587, 0.114], np.float32)
            out = np.full(img.shape[:2] + (4,), 255, np.uint8)
            out[..., :3] = np.where(gray < request.threshold * 255, 0, 255).astype(np.uint8)[..., None]
            return out
        if request.stereo == "anaglyph":
            return self._anaglyph(request, output)
        limit = min(self.runtime.max_texture_size, *self.runtime.max_viewport)
        if request.max_tile:
            limit = min(limit, request.max_tile)
        fw, fh = request.framebuffer_size
        if request.tile is None and (fw > limit or fh > limit):
            return self._tiled(request, output, limit)
        out = output or self.graph.output
        value = self.render(request, [out] if out else None)[out or self.graph.output]
        return self._read_back(value, out, request.ssaa, request.framebuffer_size)

    def _read_back(self, value, name: str, ssaa: int, frame: tuple[int, int]) -> np.ndarray:
        """The one read-back of a frame: RGBA8 images are resolved on the GPU first, so
        only the output-size image crosses to the CPU; other outputs go through `to_image`.

        ``frame`` is the framebuffer's size: an output computed at a lower resolution
        (SSAO's half resolution) is shown at it, each of its pixels as a block.
        """
        if isinstance(value, TextureData) and value.components == 4 and value.dtype == "f1":
            tex = value.texture
            if ssaa == 1:
                return self.runtime.read_texture(tex)
            w, h = tex.width // ssaa, tex.height // ssaa
            prog = self.runtime.program("resolve", {"FACTOR": ssaa})
            small = self.runtime.pool.acquire((w, h), 4, "f1")
            try:
                with self.runtime.target([small]):
                    tex.use(0)
                    self.runtime.set_uniforms(prog, t_image=0)
                    self.runtime.draw_fullscreen(prog)
                return self.runtime.read_texture(small)
            finally:
                self.runtime.pool.release(small)
        return downsample(_fit(to_image(value, self.runtime, name), frame), ssaa)

    def screen_margin(self, request: FrameRequest) -> int:
        """Tile overlap: the sum of every node's screen margin, rounded up to a multiple
        of twice the supersampling (so half-resolution passes and the SSAA resolve align)."""
        cam = self.camera_for(request)
        total = sum(node.screen_margin(cam) for node in self._nodes.values())
        step = 2 * request.ssaa
        return int(np.ceil(total / step) * step)

    def _tiled(self, request: FrameRequest, output: str | None, limit: int) -> np.ndarray:
        import dataclasses

        # the scene's bounds (and so the camera) come from the view-independent nodes
        self.prepare(request, output)
        margin = self.screen_margin(request)
        step = 2 * request.ssaa
        core = (limit - 2 * margin) // step * step
        if core < step:
            raise ParamError(f"tiles of {limit} pixels cannot hold the {margin}-pixel overlap this graph needs; raise max_tile")
        fw, fh = request.framebuffer_size
        s = request.ssaa
        result = np.empty((request.size[1], request.size[0], 4), np.uint8)
        for ty in range(0, fh, core):
            for tx in range(0, fw, core):
                cw, ch = min(core, fw - tx), min(core, fh - ty)
                x0, y0 = max(0, tx - margin), max(0, ty - margin)
                x1, y1 = min(fw, tx + cw + margin), min(fh, ty + ch + margin)
                sub = dataclasses.replace(request, tile=(x0, y0, x1 - x0, y1 - y0))
                out = output or self.graph.output
                img = self._read_back(self.render(sub, [out])[out], out, s, (x1 - x0, y1 - y0))   # at output resolution
                oy, ox = (ty - y0) // s, (tx - x0) // s
                result[ty // s : (ty + ch) // s, tx // s : (tx + cw) // s] = img[oy : oy + ch // s, ox : ox + cw // s]
        return result

    def _anaglyph(self, request: FrameRequest, output: str | None) -> np.ndarray:
        """Red-cyan anaglyph: the left eye's gray levels in red, the right eye's in green and blue."""
        import dataclasses

        # each eye's camera resolves the separation (an automatic one from the viewing
        # distance) inside its frame, once the scene's bounds are known
        eyes = [self.render_array(dataclasses.replace(request, stereo="none", eye=eye), output) for eye in (-1, 1)]
        gray = [e[..., :3].astype(np.float32) @ np.array([0.299, 0.587, 0.114], np.float32) for e in eyes]
        out = np.empty_like(eyes[0])
        out[..., 0] = np.clip(gray[0] + 0.5, 0, 255).astype(np.uint8)
        out[..., 1] = out[..., 2] = np.clip(gray[1] + 0.5, 0, 255).astype(np.uint8)
        out[..., 3] = 255
        return out

    def gl_objects(self) -> dict[str, int]:
        """A census of the GL objects this executor and its runtime hold."""
        owned = sum(len(e.owned) for e in self._cache.values())
        return {"cached_results": owned, **self.runtime.gl_objects()}

    def release(self) -> None:
        """Release every cached result (textures go back to the pool)."""
        for entry in self._cache.values():
            _release_owned(self.runtime.pool, entry.owned)
        self._cache.clear()


def _camera_key(cam: Camera) -> str:
    h = hashlib.sha256()
    for m in (cam.view, cam.proj):
        h.update(np.asarray(m, "f8").tobytes())
    h.update(repr((cam.size, cam.pixel_scale, cam.px_per_mm)).encode())
    return h.hexdigest()[:32]


def _with_node(e: InkgraphError, nid: str, type_name: str) -> InkgraphError:
    prefix = f"node {nid!r}"
    if str(e).startswith(prefix) or isinstance(e, GraphError):
        return e
    new = type(e)(f"{prefix} ({type_name}): {e}")
    return new


def _fit(img: np.ndarray, frame: tuple[int, int]) -> np.ndarray:
    """An ``(H, W, C)`` image of a lower-resolution pass, its pixels repeated up to ``frame`` (w, h)."""
    h, w = img.shape[:2]
    if (w, h) == tuple(frame) or w >= frame[0] or h >= frame[1]:
        return img
    fx, fy = -(-frame[0] // w), -(-frame[1] // h)
    return np.repeat(np.repeat(img, fy, axis=0), fx, axis=1)[: frame[1], : frame[0]]


def downsample(img: np.ndarray, factor: int) -> np.ndarray:
    """Box-filter an ``(H, W, C)`` uint8 image by an integer factor (SSAA resolve)."""
    if factor == 1:
        return img
    h, w, c = img.shape
    h2, w2 = h // factor, w // factor
    a = img[: h2 * factor, : w2 * factor].reshape(h2, factor, w2, factor, c).astype(np.float32)
    return np.clip(a.mean(axis=(1, 3)) + 0.5, 0, 255).astype(np.uint8)


def to_image(value: Any, runtime: GPURuntime, name: str = "output") -> np.ndarray:
    """Any texture-like output as an ``(H, W, 4)`` uint8 image for looking at.

    Single-channel textures show their value as gray (``display='ink'`` ones as ink on
    white); float ones are scaled to their range; a G-buffer shows its normals.
    """
    if isinstance(value, GBufferData):
        n = runtime.read_texture(value.normal)[..., :3].astype(np.float32)
        obj = runtime.read_texture(value.position)[..., 3]
        rgb = np.where((obj > 0)[..., None], 0.5 + 0.5 * n, 1.0)
        return _rgba(rgb)
    if not isinstance(value, TextureData):
        raise ParamError(
            f"output {name!r} is a {type(value).__name__.replace('Data', '')}, not an image; "
            "pick an Image, Mask, Texture or GBuffer port"
        )
    a = runtime.read_texture(value.texture)
    if a.shape[2] == 4 and a.dtype == np.uint8 and getattr(value, "display", "value") != "ink":
        return a  # an RGBA8 image already
    if a.dtype == np.uint8:
        f = a.astype(np.float32) / 255.0
    else:
        f = a.astype(np.float32)
        finite = np.isfinite(f)
        lo, hi = (f[finite].min(), f[finite].max()) if finite.any() else (0.0, 1.0)
        if lo < 0 or hi > 1:
            f = (f - lo) / max(hi - lo, 1e-12)
        f = np.where(finite, f, 0)
    if getattr(value, "display", "value") == "ink":
        f = 1.0 - f
    c = f.shape[2]
    if c == 1:
        rgb = np.repeat(f, 3, axis=2)
    elif c == 2:
        rgb = np.concatenate([f, np.zeros_like(f[..., :1])], axis=2)
    else:
        rgb = f[..., :3]
    if c == 4 and a.dtype == np.uint8:
        return (np.clip(f, 0, 1) * 255 + 0.5).astype(np.uint8)
    return _rgba(rgb)


def _rgba(rgb: np.ndarray) -> np.ndarray:
    out = np.empty(rgb.shape[:2] + (4,), np.uint8)
    out[..., :3] = np.clip(rgb * 255 + 0.5, 0, 255).astype(np.uint8)
    out[..., 3] = 255
    return out
