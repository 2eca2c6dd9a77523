"""`StreamlineSelect`: keep or drop streamlines by region, mask, bundle and length; crop to a slab."""
from __future__ import annotations

from typing import Literal, Optional

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from inkgraph.errors import DataError, ParamError
from inkgraph.node import Input, Node, NodeParams, Output
from inkgraph.ports import StreamlinesData
from inkgraph.view import Vec3

__all__ = ["StreamlineSelect", "SelectRegion", "Slab", "select_streamlines"]


class SelectRegion(BaseModel):
    """A sphere or an axis-aligned box in world RAS mm that a streamline passes through
    when one of its points lies inside (on the surface counts)."""

    model_config = ConfigDict(extra="forbid")
    shape: Literal["sphere", "box"] = Field("sphere", description="sphere (center, radius) or box (min, max).")
    mode: Literal["include", "exclude"] = Field("include", description="include: keep only streamlines through it (every include region); exclude: drop those through it.")
    center: Vec3 = Field((0.0, 0.0, 0.0), description="Sphere centre, world RAS mm.")
    radius: float = Field(10.0, gt=0, le=1e5, description="Sphere radius, mm.")
    min: Vec3 = Field((-10.0, -10.0, -10.0), description="Box corner of the smallest coordinates, world RAS mm.")
    max: Vec3 = Field((10.0, 10.0, 10.0), description="Box corner of the largest coordinates, world RAS mm.")

    @model_validator(mode="after")
    def _check(self):
        for name in ("center", "min", "max"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"{name} {tuple(getattr(self, name))!r} is not finite")
        if self.shape == "box" and not np.all(np.asarray(self.min) <= np.asarray(self.max)):
            raise ValueError(f"box min {tuple(self.min)!r} is not below max {tuple(self.max)!r} on every axis")
        return self

    def describe(self) -> str:
        if self.shape == "sphere":
            return f"{self.mode} sphere at {tuple(self.center)} r {self.radius:g} mm"
        return f"{self.mode} box {tuple(self.min)}..{tuple(self.max)}"

    def bounds(self) -> np.ndarray:
        if self.shape == "sphere":
            c = np.asarray(self.center, float)
            return np.stack([c - self.radius, c + self.radius])
        return np.stack([np.asarray(self.min, float), np.asarray(self.max, float)])


class Slab(BaseModel):
    """The slab of ``thickness`` mm centred on a plane (mrview's crop to slab)."""

    model_config = ConfigDict(extra="forbid")
    point: Vec3 = Field((0.0, 0.0, 0.0), description="A point on the slab's middle plane, world RAS mm.")
    normal: Vec3 = Field((1.0, 0.0, 0.0), description="The plane's normal, world RAS.")
    thickness: float = Field(10.0, gt=0, le=1e5, description="Thickness of the slab, mm.")

    @model_validator(mode="after")
    def _check(self):
        if not np.all(np.isfinite(self.point)) or not np.all(np.isfinite(self.normal)) or np.linalg.norm(self.normal) < 1e-9:
            raise ValueError(f"slab point {tuple(self.point)!r} / normal {tuple(self.normal)!r}: not a finite point and direction")
        return self


class StreamlineSelect(Node):
    """Keep or drop streamlines by region (spheres, boxes, a mask volume), bundle and length; crop them to a slab.

    A streamline is kept when it passes through every ``include`` region and the mask (a
    point inside), through no ``exclude`` region, belongs to one of ``bundles`` (when
    given) and its length lies within ``min_length``..``max_length``.  A ``slab`` then
    crops what is kept to the part within the slab (a streamline leaving and re-entering
    it becomes several).  All tests are vectorised over the points: a million
    streamlines take well under a second; the result is cached like every node's.
    An empty selection is an error; a region that lies outside the streamlines (or the
    mask's grid) is warned about.
    """

    category = "Fibers"
    inputs = {
        "streamlines": Input("Streamlines"),
        "mask": Input("Volume", required=False, description="A mask volume (any orientation, through its affine): streamlines through voxels above mask_threshold."),
    }
    outputs = {"streamlines": Output("Streamlines", "The streamlines kept, with their bundles.")}

    class Params(NodeParams):
        regions: list[SelectRegion] = Field(default_factory=list, description="Spheres and boxes, world RAS mm, to include or exclude.")
        mask_mode: Literal["include", "exclude"] = Field("include", description="With a mask linked: keep the streamlines through it, or drop them.")
        mask_threshold: float = Field(0.5, description="Mask voxels above this value are inside.")
        slab: Optional[Slab] = Field(None, description="Crop to the slab of this thickness around a plane (None: no crop).")
        min_length: float = Field(0.0, ge=0, le=1e6, description="Shortest streamline kept, mm (arc length).")
        max_length: float = Field(0.0, ge=0, le=1e6, description="Longest streamline kept, mm; 0 = no limit.")
        bundles: list[str] = Field(default_factory=list, description="Keep only these bundles (by name); empty: all.")

    def run(self, ctx, streamlines, mask=None):
        return {"streamlines": select_streamlines(self.params, streamlines, mask, warn=ctx.warn)}


def _packed(s: StreamlinesData) -> StreamlinesData:
    if len(s.lengths) == 0 or np.array_equal(s.offsets, StreamlinesData.offsets_of(s.lengths)):
        return s
    return s.subset(np.arange(len(s.lengths)))


class _Points:
    """The packed points of a value as three contiguous coordinate columns, and which
    streamline each point belongs to (made when first asked)."""

    def __init__(self, s: StreamlinesData):
        self.s = s
        self.cols = np.ascontiguousarray(s.points.T)
        self._sid = None

    def streamline_of(self, idx: np.ndarray) -> np.ndarray:
        """Streamline index of points ``idx`` (increasing)."""
        if len(idx) > len(self.s.lengths):
            if self._sid is None:
                self._sid = np.repeat(np.arange(len(self.s.lengths), dtype=np.int32), self.s.lengths)
            return self._sid[idx]
        return np.searchsorted(self.s.offsets, idx, side="right") - 1

    def hits(self, idx: np.ndarray) -> np.ndarray:
        """``(S,)`` bool: the streamlines with a point among ``idx``."""
        out = np.zeros(len(self.s.lengths), bool)
        if len(idx):
            out[self.streamline_of(idx)] = True
        return out

    def within(self, axis: int, lo: float, hi: float, idx: Optional[np.ndarray]) -> np.ndarray:
        """Those of points ``idx`` (None: all) whose coordinate ``axis`` lies in [lo, hi]."""
        c = self.cols[axis]
        if idx is None:
            return np.flatnonzero((c >= np.float32(lo)) & (c <= np.float32(hi)))
        v = c[idx]
        return idx[(v >= np.float32(lo)) & (v <= np.float32(hi))]

    def in_region(self, r: SelectRegion) -> np.ndarray:
        """Indices of the points inside ``r``: the box of it axis by axis on fewer and
        fewer points, then the sphere's distance on what is left."""
        lo, hi = r.bounds()
        idx = None
        for axis in range(3):
            idx = self.within(axis, lo[axis], hi[axis], idx)
        if r.shape == "sphere" and len(idx):
            d2 = sum(np.square(self.cols[a][idx] - np.float32(r.center[a])) for a in range(3))
            idx = idx[d2 <= np.float32(r.radius) ** 2]
        return idx


def arc_lengths(s: StreamlinesData, pts: Optional[_Points] = None) -> np.ndarray:
    """``(S,)`` float64 arc length of each streamline, mm (packed points)."""
    if len(s.points) < 2:
        return np.zeros(len(s.lengths))
    cols = (pts or _Points(s)).cols
    step = np.zeros(len(s.points), np.float32)
    step[:-1] = np.sqrt(sum(np.square(np.diff(c)) for c in cols))
    ends = s.offsets[s.lengths > 0] + s.lengths[s.lengths > 0] - 1
    step[ends] = 0.0                                 # no step from one streamline to the next
    total = np.add.reduceat(step, np.minimum(s.offsets, len(step) - 1), dtype=np.float64)
    return np.where(s.lengths > 1, total, 0.0)


def _in_mask(pts: _Points, mask, threshold: float) -> np.ndarray:
    """Indices of the points whose nearest voxel of ``mask`` is above ``threshold``
    (outside the grid: none); only points within the grid's world box are transformed."""
    lo, hi = mask.bounds
    pad = np.abs(np.asarray(mask.affine, float)[:3, :3]).sum(1)   # half a voxel and more, each way
    idx = None
    for axis in range(3):
        idx = pts.within(axis, lo[axis] - pad[axis], hi[axis] + pad[axis], idx)
    inv = np.linalg.inv(np.asarray(mask.affine, float))
    xyz = np.stack([pts.cols[a][idx] for a in range(3)], 1).astype(np.float64)
    ijk = np.rint(xyz @ inv[:3, :3].T + inv[:3, 3]).astype(np.int64)
    shape = np.array(mask.array.shape[:3])
    ok = np.all((ijk >= 0) & (ijk < shape), axis=1)
    idx, ijk = idx[ok], ijk[ok]
    return idx[mask.array[ijk[:, 0], ijk[:, 1], ijk[:, 2]] > threshold]


def _overlap(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.all(a[0] <= b[1]) and np.all(b[0] <= a[1]))


def select_streamlines(p, streamlines: StreamlinesData, mask=None, warn=None) -> StreamlinesData:
    """The streamlines ``p`` (`StreamlineSelect.Params`) keeps; see `StreamlineSelect`."""
    warn = warn or (lambda m: None)
    s = _packed(streamlines)
    n = s.n_streamlines
    keep = np.ones(n, bool)
    counts = []                        # what each criterion keeps, for the empty selection's message
    names = s.names
    if p.bundles:
        unknown = [b for b in p.bundles if b not in names]
        if unknown:
            have = ", ".join(repr(x) for x in names)
            raise ParamError(f"parameter 'bundles': no bundle {unknown[0]!r} in the streamlines (bundles: {have})")
        wanted = np.isin(s.bundle_ids, [names.index(b) for b in p.bundles])
        keep &= wanted
        counts.append(f"bundles {int(wanted.sum())}")
    bounds = s.bounds if n else None
    pts = _Points(s)
    for i, r in enumerate(p.regions):
        if bounds is not None and not _overlap(r.bounds(), bounds):
            warn(f"regions[{i}] ({r.describe()}) lies outside the streamlines ({_box(bounds)}): it selects nothing")
        if mask is not None and not _overlap(r.bounds(), mask.bounds):
            warn(f"regions[{i}] ({r.describe()}) lies outside the mask volume's grid ({_box(mask.bounds)})")
        hit = pts.hits(pts.in_region(r))
        keep &= hit if r.mode == "include" else ~hit
        counts.append(f"regions[{i}] {int(hit.sum()) if r.mode == 'include' else int((~hit).sum())}")
    if mask is not None:
        if bounds is not None and not _overlap(mask.bounds, bounds):
            warn(f"the mask volume ({_box(mask.bounds)}) lies outside the streamlines ({_box(bounds)})")
        hit = pts.hits(_in_mask(pts, mask, p.mask_threshold))
        keep &= hit if p.mask_mode == "include" else ~hit
        counts.append(f"mask {int(hit.sum()) if p.mask_mode == 'include' else int((~hit).sum())}")
    if p.max_length and p.max_length < p.min_length:
        raise ParamError(f"parameter 'max_length' = {p.max_length!r} is below min_length {p.min_length!r}")
    if p.min_length > 0 or p.max_length > 0:
        # measured on the streamlines the regions kept (all of them when they kept most)
        idx = np.flatnonzero(keep)
        if len(idx) < n // 2:
            length = np.zeros(n)
            length[idx] = arc_lengths(s.subset(idx))
        else:
            length = arc_lengths(s, pts)
        ok = length >= p.min_length
        if p.max_length > 0:
            ok &= length <= p.max_length
        counts.append(f"length {int((ok & keep).sum())}")
        keep &= ok
    out = s if keep.all() else s.subset(keep)
    if p.slab is not None:
        out = crop_to_slab(out, p.slab)
        counts.append("slab")
    if out.n_streamlines == 0:
        raise DataError(f"the selection keeps none of the {n} streamlines ({', '.join(counts) or 'nothing to select by'} pass each test)")
    return out


def _box(b: np.ndarray) -> str:
    lo, hi = np.round(b[0], 1), np.round(b[1], 1)
    return f"{tuple(float(x) for x in lo)}..{tuple(float(x) for x in hi)} mm"


def crop_to_slab(s: StreamlinesData, slab: Slab) -> StreamlinesData:
    """The parts of the streamlines within ``slab``, each run of two points or more inside
    it a streamline of its own, in the bundle of the streamline it came from."""
    n = np.asarray(slab.normal, np.float64)
    n /= np.linalg.norm(n)
    d = s.points @ n.astype(np.float32) - np.float32(np.dot(n, slab.point))
    inside = np.abs(d) <= np.float32(0.5 * slab.thickness)
    first = np.zeros(len(inside), bool)
    first[s.offsets[s.lengths > 0]] = True
    prev = np.concatenate([[False], inside[:-1]])
    start = inside & (first | ~prev)
    run = np.cumsum(start) - 1                                  # run index of each point
    kept = np.flatnonzero(inside)
    lengths = np.bincount(run[kept], minlength=int(start.sum())).astype(np.int64)
    owner = np.repeat(np.arange(len(s.lengths)), s.lengths)[np.flatnonzero(start)]
    pts = s.points[kept]
    long = lengths >= 2
    cropped = StreamlinesData(np.ascontiguousarray(pts, np.float32), StreamlinesData.offsets_of(lengths), lengths,
                              source=s.source, bundle=s.bundle_ids[owner], bundle_names=s.names)
    return cropped if long.all() else cropped.subset(long)
