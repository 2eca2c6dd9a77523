"""The headless GPU runtime: one moderngl context, its programs, its texture pool,
its uploads of CPU data and its sampler objects.

EGL by default, so the same code runs on a GPU server and on Mesa's llvmpipe;
``INKGRAPH_GL_BACKEND`` overrides it (``egl``, ``x11``) and ``INKGRAPH_EGL_DEVICE``
picks an EGL device.  The thread that creates a runtime owns it.
"""
from __future__ import annotations

import os
import threading
from contextlib import contextmanager
from pathlib import Path

import moderngl
import numpy as np

from ..errors import GPUError, ShaderError
from ..resources import shader_root
from .pool import TexturePool
from .uploads import UploadCache
from .shaders import ShaderSource, program_label

__all__ = ["GPURuntime", "get_runtime", "GL_REQUIRE"]

GL_REQUIRE = 430
_HINT = (
    "install Debian's libegl1 and libgl1-mesa-dri (Mesa llvmpipe) or a GPU driver with EGL, "
    "or set INKGRAPH_GL_BACKEND=x11 with a running X display"
)

_GL_ERRORS = {
    0x0500: "GL_INVALID_ENUM",
    0x0501: "GL_INVALID_VALUE",
    0x0502: "GL_INVALID_OPERATION",
    0x0505: "GL_OUT_OF_MEMORY",
    0x0506: "GL_INVALID_FRAMEBUFFER_OPERATION",
}


class GPURuntime:
    """Owns a headless OpenGL context and everything allocated on it.

    Parameters
    ----------
    backend : str, optional
        ``"egl"`` (default, or ``$INKGRAPH_GL_BACKEND``) or ``"x11"``.
    """

    def __init__(self, backend: str | None = None, device: int | None = None):
        backend = (backend or os.environ.get("INKGRAPH_GL_BACKEND") or "egl").lower()
        kwargs = {"standalone": True, "require": GL_REQUIRE}
        if backend != "x11":
            kwargs["backend"] = backend
        dev = device if device is not None else os.environ.get("INKGRAPH_EGL_DEVICE")
        if dev not in (None, "") and backend == "egl":
            kwargs["device_index"] = int(dev)
        try:
            self.ctx = moderngl.create_context(**kwargs)
        except Exception as e:  # glcontext raises plain Exceptions with the loader's words
            msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise GPUError(f"no OpenGL {GL_REQUIRE // 100}.{GL_REQUIRE % 100 // 10} context through {backend.upper()} ({msg}); {_HINT}") from None
        self.backend = backend
        self.thread = threading.get_ident()
        self.pool = TexturePool(self.ctx)
        self.uploads = UploadCache(self.ctx)
        self._samplers: dict[tuple[str, bool], moderngl.Sampler] = {}
        self._programs: dict[tuple, moderngl.Program] = {}
        # program object -> (its source, its label): set_uniforms tells a uniform the
        # variant compiled out (declared in the source) from one that does not exist
        self._program_sources: dict[int, tuple[ShaderSource, str]] = {}
        self._shader_roots: list[Path] = [shader_root()]
        self._empty_vao: dict[int, moderngl.VertexArray] = {}
        # A standalone context has no default framebuffer; moderngl re-binds "the
        # current" one after creating another, so keep a live 1x1 one to return to.
        self._home_tex = self.ctx.texture((1, 1), 4)
        self._home = self.ctx.framebuffer(color_attachments=[self._home_tex])
        self._home.use()

    # ----------------------------------------------------------------- info
    @property
    def renderer(self) -> str:
        return self.ctx.info.get("GL_RENDERER", "?")

    @property
    def max_texture_size(self) -> int:
        return int(self.ctx.info["GL_MAX_TEXTURE_SIZE"])

    @property
    def max_viewport(self) -> tuple[int, int]:
        v = self.ctx.info.get("GL_MAX_VIEWPORT_DIMS", (self.max_texture_size, self.max_texture_size))
        return int(v[0]), int(v[1])

    def add_shader_root(self, path: str | os.PathLike) -> None:
        """Let plugins ship their own shader folder (searched after the built-in one)."""
        p = Path(path)
        if p not in self._shader_roots:
            self._shader_roots.append(p)

    # -------------------------------------------------------------- programs
    def program(self, name: str, defines: dict | None = None, root: str | os.PathLike | None = None) -> moderngl.Program:
        """The program of shader file ``name``, compiled once per set of ``defines``.

        Raises
        ------
        ShaderError
            Naming the shader file and line of the first error; or a define the
            shader never mentions (a misspelt one would fall back to its default).
        """
        defines = dict(defines or {})
        key = (name, tuple(sorted(defines.items())), str(root or ""))
        prog = self._programs.get(key)
        if prog is not None:
            return prog
        roots = ([Path(root)] if root else []) + self._shader_roots
        src = ShaderSource.load(name, roots)
        label = program_label(name, defines)
        src.check_defines(defines, label)
        stages = src.stages()
        if not stages:
            raise ShaderError(f"{src.name}: no '#if defined VERTEX_SHADER' / FRAGMENT_SHADER / COMPUTE_SHADER section")
        try:
            if stages == ["COMPUTE_SHADER"]:
                prog = self.ctx.compute_shader(src.stage_source("COMPUTE_SHADER", defines))
            else:
                kw = {}
                for stage, arg in (("VERTEX_SHADER", "vertex_shader"), ("GEOMETRY_SHADER", "geometry_shader"), ("FRAGMENT_SHADER", "fragment_shader")):
                    if stage in stages:
                        kw[arg] = src.stage_source(stage, defines)
                prog = self.ctx.program(**kw)
        except moderngl.Error as e:
            text = str(e)
            stage = next((s for s in STAGE_NAMES if STAGE_NAMES[s] in text.lower()), "VERTEX_SHADER")
            raise ShaderError(src.explain(text, stage)) from None
        self._programs[key] = prog
        self._program_sources[id(prog)] = (src, label)
        return prog

    def set_uniforms(self, program: moderngl.Program, **values) -> None:
        """Set uniforms by name; bytes are written raw (arrays, matrices).

        A uniform the shader declares but this variant compiled out (the compiler drops
        unused ones) is skipped.

        Raises
        ------
        ShaderError
            For a name the shader file declares nowhere (a misspelt uniform would
            otherwise be skipped without a word), naming the file, uniform and program;
            or a program this runtime did not make, whose source it cannot check.
        """
        for name, value in values.items():
            if name not in program:
                known = self._program_sources.get(id(program))
                if known is None:
                    raise ShaderError(f"uniform {name!r} is not active in a program this runtime did not compile; "
                                      "make programs with GPURuntime.program")
                src, label = known
                src.check_uniform(name, label)
                continue
            if isinstance(value, (bytes, bytearray)):
                program[name].write(value)
            else:
                program[name].value = value

    def fullscreen(self, program: moderngl.Program) -> moderngl.VertexArray:
        """A VAO that draws one screen-covering triangle from ``gl_VertexID`` alone."""
        vao = self._empty_vao.get(program.glo)
        if vao is None:
            vao = self.ctx.vertex_array(program, [])
            self._empty_vao[program.glo] = vao
        return vao

    @contextmanager
    def target(self, color: list, depth=None, clear: tuple | None = None):
        """Bind a temporary framebuffer over ``color`` textures (and ``depth``).

        On exit the default framebuffer is bound again and this one released, so no
        dangling binding is left behind.
        """
        fbo = self.ctx.framebuffer(color_attachments=color, depth_attachment=depth)
        try:
            fbo.use()
            fbo.viewport = (0, 0, *fbo.size)
            if clear is not None:
                fbo.clear(*clear, depth=1.0)
            yield fbo
        finally:
            self.bind_default()
            fbo.release()

    def bind_default(self) -> None:
        """Bind the context's default framebuffer (never leave a released one bound)."""
        self._home.use()

    def draw_fullscreen(self, program: moderngl.Program, region: tuple[int, int, int, int] | None = None) -> None:
        """Run ``program`` over the bound framebuffer, or over its ``region`` alone.

        ``region`` is ``(x0, y0, x1, y1)`` pixels (GL's lower-left origin, exclusive
        ends), drawn through a scissor; the pixels outside keep what they held.  An
        empty region draws nothing.
        """
        if region is None:
            self.fullscreen(program).render(moderngl.TRIANGLES, vertices=3)
            return
        x0, y0, x1, y1 = region
        if x1 <= x0 or y1 <= y0:
            return
        self.ctx.scissor = (x0, y0, x1 - x0, y1 - y0)
        try:
            self.fullscreen(program).render(moderngl.TRIANGLES, vertices=3)
        finally:
            self.ctx.scissor = None

    # -------------------------------------------------------------- sampling
    def sampler(self, filter: str = "nearest", repeat: bool = False) -> moderngl.Sampler:
        """The context's sampler object for ``filter`` (``"nearest"`` or ``"linear"``),
        clamping at the edges unless ``repeat``; made once (at most four exist)."""
        if filter not in _FILTERS:
            raise GPUError(f"sampler filter {filter!r}: must be one of {', '.join(_FILTERS)}")
        key = (filter, bool(repeat))
        s = self._samplers.get(key)
        if s is None:
            f = _FILTERS[filter]
            s = self.ctx.sampler(repeat_x=repeat, repeat_y=repeat, repeat_z=repeat, filter=(f, f))
            self._samplers[key] = s
        return s

    @contextmanager
    def sampling(self, *bindings):
        """Bind textures to units, each read through a sampler object, for a draw.

        ``bindings`` are ``(unit, texture, filter)`` triples (``filter`` as in
        `sampler`).  The sampler decides how the texture is read, whatever state the
        texture itself holds, so a node never changes the filter of a texture it did
        not create; on exit the units' samplers are unbound again, so a later pass
        reads its textures by their own state.
        """
        units = []
        try:
            for unit, texture, filter in bindings:
                texture.use(unit)
                self.sampler(filter).use(unit)
                units.append((unit, filter))
            yield
        finally:
            for unit, filter in units:
                self.sampler(filter).clear(unit)

    def gl_objects(self) -> dict[str, int]:
        """A census of the GL objects this runtime holds beyond the context itself."""
        return {
            "pooled_textures": self.pool.allocated,
            "textures_in_use": self.pool.live,
            "programs": len(self._programs),
            "uploads": len(self.uploads),
            "samplers": len(self._samplers),
        }

    # ---------------------------------------------------------------- errors
    def check_error(self, where: str) -> None:
        """Raise :class:`GPUError` when GL has an error pending."""
        err = self.ctx.error
        if err and err != "GL_NO_ERROR":
            if "OUT_OF_MEMORY" in err:
                raise GPUError(f"{where}: the GPU ran out of memory ({err})")
            raise GPUError(f"{where}: OpenGL reported {err}")

    # -------------------------------------------------------------- readback
    def read_texture(self, tex: moderngl.Texture, region: tuple[int, int, int, int] | None = None) -> np.ndarray:
        """A 2D texture as an ``(H, W, C)`` array, top row first (GL stores bottom-up).

        ``region`` ``(x0, y0, x1, y1)`` (GL pixels, exclusive ends) reads that box alone.
        """
        dtype = {"f1": np.uint8, "f2": np.float16, "f4": np.float32, "u1": np.uint8, "u4": np.uint32, "i4": np.int32}[tex.dtype]
        if region is not None and not tex.depth:
            x0, y0, x1, y1 = region
            w, h = max(0, x1 - x0), max(0, y1 - y0)
            if w == 0 or h == 0:
                return np.zeros((h, w, tex.components), dtype)
            with self.target([tex]) as fbo:
                raw = fbo.read(viewport=(x0, y0, w, h), components=tex.components, alignment=1, dtype=tex.dtype)
            return np.ascontiguousarray(np.frombuffer(raw, dtype).reshape(h, w, tex.components)[::-1])
        if tex.depth:
            data = np.frombuffer(tex.read(), dtype=np.float32).reshape(tex.height, tex.width, 1)
        else:
            data = np.frombuffer(tex.read(alignment=1), dtype=dtype).reshape(tex.height, tex.width, tex.components)
        return np.ascontiguousarray(data[::-1])

    def upload_texture(self, array: np.ndarray, dtype: str | None = None) -> moderngl.Texture:
        """An ``(H, W[, C])`` array (top row first) as a pooled 2D texture."""
        a = np.asarray(array)
        if a.ndim == 2:
            a = a[..., None]
        if dtype is None:
            dtype = {np.dtype(np.uint8): "f1", np.dtype(np.float16): "f2"}.get(a.dtype, "f4")
        np_dtype = {"f1": np.uint8, "f2": np.float16, "f4": np.float32}[dtype]
        tex = self.pool.acquire((a.shape[1], a.shape[0]), a.shape[2], dtype)
        tex.write(np.ascontiguousarray(a[::-1], dtype=np_dtype).tobytes(), alignment=1)
        return tex

    def reset_caches(self) -> None:
        """Drop compiled programs, pooled textures and uploads (a cold start, for benchmarks)."""
        for vao in self._empty_vao.values():
            vao.release()
        for p in self._programs.values():
            p.release()
        self._programs.clear()
        self._program_sources.clear()
        self._empty_vao.clear()
        self.pool.clear()
        self.uploads.release()

    def release(self) -> None:
        """Release every program, pooled texture, upload and sampler, then the context."""
        for vao in self._empty_vao.values():
            vao.release()
        for p in self._programs.values():
            p.release()
        self._programs.clear()
        self._program_sources.clear()
        self._empty_vao.clear()
        self.pool.clear()
        self.uploads.release()
        for smp in self._samplers.values():
            smp.release()
        self._samplers.clear()
        self._home.release()
        self._home_tex.release()
        self.ctx.release()


_FILTERS = {"nearest": moderngl.NEAREST, "linear": moderngl.LINEAR}
STAGE_NAMES = {"FRAGMENT_SHADER": "fragment", "GEOMETRY_SHADER": "geometry", "VERTEX_SHADER": "vertex", "COMPUTE_SHADER": "compute"}

_RUNTIMES: dict[int, GPURuntime] = {}
_LOCK = threading.Lock()


def get_runtime() -> GPURuntime:
    """The calling thread's shared runtime, created on first use.

    One per thread, because a GL context belongs to the thread that made it current.
    """
    tid = threading.get_ident()
    with _LOCK:
        rt = _RUNTIMES.get(tid)
        if rt is None:
            rt = GPURuntime()
            _RUNTIMES[tid] = rt
        return rt
