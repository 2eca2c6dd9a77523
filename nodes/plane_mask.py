"""`PlaneMask`: where the cutting planes cut the brain, white and gray matter apart
(paper §3.3 steps 1-2, and the mask of §3.4, Fig. 9(b))."""
from __future__ import annotations

import numpy as np
from pydantic import Field, field_validator, model_validator

from inkgraph.node import Input, Node, NodeParams, Output
from inkgraph.ports import PlanesData, TextureData, VolumeData
from inkgraph.value_scale import ScaleParam, ValuesOrScaleParam, infer_scale, scale_field

__all__ = ["PlaneMask", "WHITE", "gray_code"]

#: The mask's label of white matter, on any plane (paper §3.4, Fig. 9(b)); 0 is no cut.
WHITE = 255


def gray_code(index: int) -> int:
    """The mask's label of plane ``index``'s gray matter: 40, 72, 104... (one per plane,
    up to `PlanesData.MAX_PLANES`, all below `WHITE`), so later passes (Stipple) treat
    planes apart."""
    return 40 + 32 * int(index)


class PlaneMask(Node):
    """Label the cut faces: white matter, a gray id per plane for gray matter, 0 elsewhere.

    Each plane is drawn over the part of it where the volume can exceed ``threshold``,
    less what the other planes cut away.  A fragment is kept only where the volume
    exceeds ``threshold`` (inside the iso-surface, paper §3.3), where no other plane
    has cut it away and where no surface of the G-buffer lies in front of it; it is
    gray matter where the segmentation says so (a probability map at or above
    ``gray_threshold`` of its full scale, or a label volume with one of ``gray_labels``).
    The full scale is inferred (``gray_scale='auto'``), so a probability map stored as
    0-1, percent, or bytes 0-255 gives the same cut; `inkgraph validate` says what it
    found.  The ``mask``
    holds `WHITE` for white regions and `gray_code` of the plane
    for its gray matter, so later passes treat planes apart (paper §3.4).  ``contour``
    optionally draws the line between gray and white matter (paper Fig. 2(a), (b))
    and the outline of each cut.
    """

    category = "Rendering"
    view_dependent = True
    inputs = {
        "planes": Input("Planes"),
        "volume": Input("Volume", description="The scalar volume whose iso-surface the planes cut (the T1)."),
        "segmentation": Input("Volume", required=False, description="Gray-matter probability map or label volume."),
        "gbuffer": Input("GBuffer", required=False, description="The clipped surfaces of the same view, for the depth test."),
    }
    outputs = {
        "mask": Output("Mask", "R8 labels: 255 white matter, 40 + 32 k plane k's gray matter, 0 no cut."),
        "contour": Output("Mask", "Ink, R8: the gray/white contour and the cut's outline."),
    }

    class Params(NodeParams):
        threshold: float = Field(60.0, description="Iso-value: the cut is kept where the volume exceeds it (as IsoExtract; see scale).")
        scale: ValuesOrScaleParam = scale_field("values", "threshold", allow_values=True)
        smooth: float = Field(0.0, ge=0, le=10, description="Gaussian smoothing of the volume in voxels before the test; set it as IsoExtract's smooth so the cut meets the surface.")
        gray_threshold: float = Field(0.5, ge=0, le=1, description="Fraction of the segmentation's full scale (gray_scale) at and above which a point is gray matter (probability, percent or byte maps).")
        gray_scale: ScaleParam = scale_field("auto", "gray_threshold")
        gray_labels: list[int] = Field(default_factory=list, max_length=16, description="For a label volume: the labels that are gray matter (nearest voxel); empty = a probability map.")
        contour_width: float = Field(0.0, ge=0, le=20, description="Width of the gray/white contour line, output pixels; 0 = none.")
        outline_width: float = Field(0.0, ge=0, le=20, description="Width of the line around each cut face, output pixels; 0 = none.")

        @field_validator("gray_labels")
        @classmethod
        def _labels(cls, v):
            for label in v:
                if not 0 <= label <= 2**24:
                    raise ValueError(f"label {label} is outside 0..16777216")
            return v

        @model_validator(mode="after")
        def _labels_or_scale(self):
            if self.gray_labels and self.gray_scale != "auto":
                raise ValueError(f"gray_scale {self.gray_scale!r} has no meaning with gray_labels {self.gray_labels} (a label volume); leave it 'auto'")
            return self

    def thresholds(self, volume, segmentation=None, warn=None) -> tuple[float, float]:
        """``(iso-value, gray-matter value)`` in the units of ``volume`` and ``segmentation``."""
        p = self.params
        # a view-dependent node runs every frame: each guess is told once per node and volume
        warned = self.__dict__.setdefault("_warned", set())

        def tell(what, vol, found):
            if found.warning and warn is not None and (id(vol), found.warning) not in warned:
                warned.add((id(vol), found.warning))
                warn(f"{what} {vol.source or '(in memory)'}: {found.warning}")

        iso = p.threshold
        if p.scale != "values":
            found = infer_scale(volume, p.scale, param="scale")
            iso = found.of(p.threshold)
            tell("volume", volume, found)
        gray = p.gray_threshold
        if segmentation is not None and not p.gray_labels:
            found = infer_scale(segmentation, p.gray_scale, param="gray_scale")
            gray = found.of(p.gray_threshold)
            tell("segmentation", segmentation, found)
        return iso, gray

    def notes(self, ctx, volume=None, segmentation=None, **_) -> list[str]:
        """How the thresholds read the volumes, for `inkgraph validate`."""
        p = self.params
        lines = []
        if volume is not None and p.scale != "values":
            found = infer_scale(volume, p.scale, param="scale")
            if found.warning:
                ctx.warn(f"volume {volume.source or '(in memory)'}: {found.warning}")
            lines.append(f"volume {volume.source or '(in memory)'}: {found.why}: {found.describe()}; "
                         f"the cut where it exceeds {p.threshold:g} of it ({found.of(p.threshold):g})")
        if segmentation is not None:
            name = segmentation.source or "(in memory)"
            if p.gray_labels:
                lines.append(f"segmentation {name}: a label volume; gray matter where it holds label "
                             + " or ".join(str(x) for x in p.gray_labels))
            else:
                found = infer_scale(segmentation, p.gray_scale, param="gray_scale")
                if found.warning:
                    ctx.warn(f"segmentation {name}: {found.warning}")
                lines.append(f"segmentation {name}: {found.why}: {found.describe()}; "
                             f"gray matter at and above {p.gray_threshold:g} of it ({found.of(p.gray_threshold):g})")
        return lines

    def run(self, ctx, planes, volume, segmentation=None, gbuffer=None):
        import moderngl  # a frame needs GL; listing and validating nodes do not
        p = self.params
        iso, gray = self.thresholds(volume, segmentation, ctx.warn)
        cam = gbuffer.camera if gbuffer is not None else ctx.camera
        size = cam.size
        mask = ctx.texture(size, 1, "f1")
        depth = ctx.gpu.pool.acquire(size, depth=True)
        vol = volume.smoothed(p.smooth)   # as IsoExtract smooths it, shared with it
        prog = ctx.program("plane_mask")
        equations = np.zeros((PlanesData.MAX_PLANES, 4), "f4")
        equations[: len(planes)] = planes.equations()
        polygons, ranges = _polygons(planes, vol, iso)
        # the cut faces lie within the planes' sections: the pixels they can cover
        region = cam.screen_region(polygons)
        vbo = ctx.ctx.buffer(polygons.tobytes() if len(polygons) else bytes(12))
        vao = ctx.ctx.vertex_array(prog, [(vbo, "3f", "a_position")])
        try:
            with ctx.target([mask], depth, clear=(0.0, 0.0, 0.0, 0.0)):
                ctx.ctx.enable(moderngl.DEPTH_TEST)
                ctx.ctx.disable(moderngl.CULL_FACE | moderngl.BLEND)
                prog["u_view"].write(cam.gl(cam.view))
                prog["u_proj"].write(cam.gl(cam.proj))
                ctx.gpu.uploads.texture3d(vol).use(0)   # one copy per context, released with the data
                prog["t_volume"].value = 0
                prog["u_volume_from_world"].write(cam.gl(np.linalg.inv(vol.affine)))
                prog["u_volume_shape"].value = tuple(float(x) for x in vol.array.shape[:3])
                prog["u_threshold"].value = iso
                # each sampler on its own unit even when unused: a sampler2D and a
                # sampler3D on one unit make the draw an invalid operation
                # (set_uniforms skips the ones compiled out, and refuses a name the shader lacks)
                ctx.gpu.set_uniforms(prog, t_segmentation=1, t_position=2, u_has_segmentation=segmentation is not None,
                                     u_has_gbuffer=gbuffer is not None)
                if segmentation is not None:
                    ctx.gpu.uploads.texture3d(segmentation).use(1)
                    labels = np.zeros(16, "f4")
                    labels[: len(p.gray_labels)] = p.gray_labels
                    ctx.gpu.set_uniforms(
                        prog,
                        u_segmentation_from_world=cam.gl(np.linalg.inv(segmentation.affine)),
                        u_segmentation_shape=tuple(float(x) for x in segmentation.array.shape[:3]),
                        u_gray_threshold=gray,
                        u_labels=labels.tobytes(),
                        u_label_count=len(p.gray_labels),
                    )
                if gbuffer is not None:
                    gbuffer.position.use(2)
                prog["u_planes"].write(equations.tobytes())
                prog["u_plane_count"].value = len(planes)
                ctx.gpu.set_uniforms(prog, t_volume_slice=3, t_segmentation_slice=4)
                for k, (first, count) in enumerate(ranges):
                    if not count:
                        continue
                    point, normal = (np.asarray(x, float) for x in planes.planes[k])
                    vslice = _section_texture(ctx.gpu, vol, point, normal, nearest=False)
                    sslice = None
                    if segmentation is not None:
                        sslice = _section_texture(ctx.gpu, segmentation, point, normal, nearest=bool(p.gray_labels))
                    for tex_axes, unit, name in ((vslice, 3, "volume"), (sslice, 4, "segmentation")):
                        if tex_axes is not None:
                            tex_axes[0].use(unit)
                        ctx.gpu.set_uniforms(prog, **{f"u_{name}_sliced": tex_axes is not None,
                                                      f"u_{name}_axes": tex_axes[1] if tex_axes is not None else (0, 1)})
                    prog["u_plane"].value = k
                    prog["u_gray_code"].value = gray_code(k) / 255.0
                    vao.render(moderngl.TRIANGLES, vertices=count, first=first)
                ctx.ctx.disable(moderngl.DEPTH_TEST)
        finally:
            vao.release()
            vbo.release()
            ctx.gpu.pool.release(depth)
        contour = ctx.texture(size, 1, "f1")
        with ctx.target([contour], clear=(0.0, 0.0, 0.0, 0.0)):
            if p.contour_width > 0 or p.outline_width > 0:
                cprog = ctx.program("plane_contour", {"CONTOUR": p.contour_width > 0, "OUTLINE": p.outline_width > 0})
                mask.use(0)
                ctx.gpu.set_uniforms(
                    cprog,
                    t_mask=0,
                    u_size=(float(size[0]), float(size[1])),
                    u_contour_radius=p.contour_width * cam.pixel_scale / 2.0,
                    u_outline_radius=p.outline_width * cam.pixel_scale,
                )
                # the lines lie on the cut faces (the shader discards elsewhere)
                ctx.gpu.draw_fullscreen(cprog, region)
        return {"mask": TextureData(mask, cam, region=region), "contour": TextureData(contour, cam, display="ink", region=region)}


#: Sample each axis-aligned plane's section of a grid from a 2D texture resampled once
#: (`_section_texture`) instead of the 3D texture every frame.  False: the 3D lookups
#: everywhere (benchmarks/plane_mask_bench.py times the two in one run).
SECTION_TEXTURES = True

# A plane is axis-aligned in a grid's index space when the other components of its
# normal there are below this fraction of the largest.
_ALIGNED = 1e-9


def _fixed_index(volume: VolumeData, point: np.ndarray, n: np.ndarray) -> tuple[int, float] | None:
    """``(m, c)`` when index ``m`` of ``volume`` is ``c`` all over the plane ``(point, n)``, else None."""
    a = volume.affine[:3, :3]
    g = a.T @ n                                   # the plane's function in index space
    m = int(np.argmax(np.abs(g)))
    if g[m] == 0 or any(abs(g[j]) > _ALIGNED * abs(g[m]) for j in range(3) if j != m):
        return None
    return m, float(n @ point - n @ volume.affine[:3, 3]) / float(g[m])


def _section_array(volume: VolumeData, m: int, c: float, nearest: bool) -> np.ndarray | None:
    """The grid's values on its index plane ``ijk[m] = c`` as the 3D texture would give
    them there: linear between the two slices around ``c`` (edges clamped, as the
    texture's clamping does), or the nearest slice for labels (the caller keeps the 3D
    lookup where that is ambiguous, ``c`` halfway between two slices).
    ``(shape[p], shape[q])`` float32 for the other two axes ``p < q``."""
    arr = volume.array
    last = arr.shape[m] - 1
    k0 = int(np.floor(c))
    t = c - k0
    if nearest:
        return np.take(arr, min(max(k0 + (t > 0.5), 0), last), axis=m).astype("f4")
    if t < 1e-6 or t > 1 - 1e-6:                  # on a slice (every preset's planes)
        return np.take(arr, min(max(k0 + (t > 0.5), 0), last), axis=m).astype("f4")
    lo = np.take(arr, min(max(k0, 0), last), axis=m).astype("f4")
    hi = np.take(arr, min(max(k0 + 1, 0), last), axis=m).astype("f4")
    return lo + np.float32(t) * (hi - lo)


def _section_texture(gpu, volume: VolumeData, point: np.ndarray, n: np.ndarray, nearest: bool):
    """``(texture, axes)``: the plane's section of ``volume`` as a float32 2D texture with
    linear filtering (texel ``(x, y)`` = index ``(ijk[axes[0]], ijk[axes[1]])``), built
    once per plane and volume and kept with the volume's other GPU copies; None where
    the plane is not axis-aligned in the volume's grid (the 3D texture serves)."""
    if not SECTION_TEXTURES:
        return None
    fixed = _fixed_index(volume, point, n)
    if fixed is None:
        return None
    m, c = fixed
    axes = tuple(j for j in range(3) if j != m)
    if volume.array.ndim != 3 or (nearest and abs(c - np.floor(c) - 0.5) < 1e-4):
        return None

    def make():
        section = _section_array(volume, m, c, nearest)
        data = np.ascontiguousarray(section.T)    # rows along axes[1], texels along axes[0]
        tex = gpu.ctx.texture((section.shape[0], section.shape[1]), 1, data.tobytes(), dtype="f4")
        tex.filter = (gpu.ctx.LINEAR, gpu.ctx.LINEAR)
        tex.repeat_x = tex.repeat_y = False
        return tex, data.nbytes

    return gpu.uploads.get(volume, ("plane section", m, c, nearest), make), axes


def _polygons(planes: PlanesData, volume: VolumeData, threshold: float) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Each plane's cross-section of the part of the volume that can pass the test, as triangles.

    That part is a convex polygon around the plane's points whose value can exceed
    ``threshold`` (`_section_outline`, computed once per plane and volume), clipped
    by the other planes and fanned into triangles, so few fragments are drawn where the
    volume test must fail (a quad over the whole grid covered up to four times the
    brain's section on screen).

    Returns
    -------
    vertices : (V, 3) float32
    ranges : list of (first, count) per plane; count 0 where the plane misses the volume.
    """
    vertices, ranges, first = [], [], 0
    for k_plane, (point, n) in enumerate(planes.planes):
        key = ("plane section", float(threshold), tuple(float(x) for x in point), tuple(float(x) for x in n))
        ring = volume.cached(key, lambda: _section_outline(volume, threshold, np.asarray(point, float), np.asarray(n, float)))
        if ring is None:
            ranges.append((first, 0))
            continue
        # what the other planes cut away is never drawn (the shader discards it anyway)
        for j, (other, m) in enumerate(planes.planes):
            if j != k_plane:
                ring = _clip_ring(ring, np.asarray(m, float), float(np.dot(other, m)) + _CLIP_SLACK_MM)
        if len(ring) < 3:
            ranges.append((first, 0))
            continue
        tris = [x for k in range(1, len(ring) - 1) for x in (ring[0], ring[k], ring[k + 1])]
        vertices.extend(tris)
        ranges.append((first, len(tris)))
        first += len(tris)
    return np.asarray(vertices, "f4").reshape(-1, 3), ranges


def _plane_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors spanning the plane of unit normal ``n``."""
    u = np.cross(n, [0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.cross(n, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


def _section_outline(volume: VolumeData, threshold: float, point: np.ndarray, n: np.ndarray) -> np.ndarray | None:
    """A convex polygon ``(K, 3)`` (world, in order) on the plane ``(point, n)`` holding every
    point of it where the trilinear interpolation of ``volume`` exceeds ``threshold``.

    Such a point's value is a mean of its voxel cell's corners, so one corner exceeds the
    threshold, within a cell of the plane (``|f| <= sum |grad f|`` in index space, f the
    plane's signed distance function), and within one cell diagonal of the point.  The
    polygon is the convex hull of those corners projected onto the plane, widened by the
    diagonal.  None where no point of the plane can pass.
    """
    from scipy.spatial import ConvexHull, QhullError

    box = volume.index_box_above(threshold)
    if box is None:
        return None
    lo = np.maximum(np.floor(box[0]).astype(int), 0)
    hi = np.minimum(np.ceil(box[1]).astype(int), np.array(volume.array.shape[:3]) - 1)
    a = volume.affine[:3, :3]
    g = a.T @ n                                   # the plane's function in index space
    c = float(n @ volume.affine[:3, 3] - n @ point)
    reach = float(np.abs(g).sum())
    # the cells within reach form a slab at most 7 voxels thick along the axis where the
    # plane's function changes fastest: look at that slab alone, line by line
    m = int(np.argmax(np.abs(g)))
    p_ax, q_ax = [x for x in range(3) if x != m]
    P, Q = np.meshgrid(np.arange(lo[p_ax], hi[p_ax] + 1), np.arange(lo[q_ax], hi[q_ax] + 1), indexing="ij")
    centre = -(g[p_ax] * P + g[q_ax] * Q + c) / g[m]
    half = reach / abs(g[m])
    K = np.floor(centre - half)[..., None].astype(np.int64) + np.arange(int(np.ceil(2 * half)) + 2)
    ok = (K >= lo[m]) & (K <= hi[m]) & (np.abs(g[m] * (K - centre[..., None])) <= reach)
    index = [None, None, None]
    index[p_ax], index[q_ax], index[m] = np.broadcast_to(P[..., None], K.shape), np.broadcast_to(Q[..., None], K.shape), np.clip(K, 0, volume.array.shape[m] - 1)
    ok &= volume.array[tuple(index)] > threshold
    idx = np.column_stack([along[ok] for along in index])
    if len(idx) == 0:
        return None
    u, v = _plane_basis(n)
    rel = idx @ a.T + volume.affine[:3, 3] - point
    uv = np.column_stack([rel @ u, rel @ v])
    diagonal = float(np.linalg.norm(a, axis=0).sum()) * (1 + 1e-6)
    # the Minkowski sum with a square of half-side `diagonal` holds the discs of that radius
    corners = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]) * diagonal
    try:
        uv = uv[ConvexHull(uv).vertices] if len(uv) >= 3 else uv
    except QhullError:   # collinear corners: their extremes along the line serve
        pass
    wide = (uv[:, None, :] + corners[None]).reshape(-1, 2)
    ring2 = wide[ConvexHull(wide).vertices]       # counter-clockwise in (u, v)
    return point + ring2[:, :1] * u + ring2[:, 1:] * v


# The CPU clip of a section by the other planes stays this far outside them, so that the
# shader's own test decides every pixel at the line where two cuts meet.
_CLIP_SLACK_MM = 0.5


def _clip_ring(ring: np.ndarray, n: np.ndarray, d: float) -> np.ndarray:
    """The part of the convex polygon ``ring`` (K, 3) where ``n . x <= d`` (Sutherland-Hodgman)."""
    out = []
    s = ring @ n - d
    for i in range(len(ring)):
        j = (i + 1) % len(ring)
        if s[i] <= 0:
            out.append(ring[i])
        if (s[i] <= 0) != (s[j] <= 0):
            t = s[i] / (s[i] - s[j])
            out.append(ring[i] + t * (ring[j] - ring[i]))
    return np.asarray(out).reshape(-1, 3)
