"""Recursive Wang tiles: zoom-coherent blue noise for stippling (paper §3.3, after
Kopf, Cohen-Or, Deussen and Lischinski 2006, "Recursive Wang Tiles for Real-Time Blue
Noise").

The tile set is built here, deterministically from a seed, and cached; no tile data
of anyone else is used.

Tile set
--------
Sixteen Wang tiles: the complete set over two edge colours for the horizontal and two
for the vertical edges.  Each tile holds a *progressive* point set of about
`N_POINTS` points in the unit square: every point has a time ``t`` in (0, 1], and the
points with ``t <= T`` are a blue-noise set of density ``N_POINTS * T``.  Points
within `BAND` of an edge belong to a point set owned by that edge's colour and shared
by the tiles on both sides, so any valid tiling is seamless (Cohen et al. 2003; Kopf
et al. §3).  The interior is filled around them by progressive dart throwing (the
best of a batch of candidates), seeded with the edge sets' points just beyond the
band so that the interior continues them without a seam; a last pass drops the few
points that break the rule below, so no tile ever needs it inside.  Each tile also
has a subdivision into 2x2 child tiles of the same set: a
parent edge of colour ``c`` always splits into the same two child edge colours, so the
children of a valid tiling form a valid tiling (Kopf et al. §4).

Recursion and zoom coherence
----------------------------
A point of a level-``l`` tile (side ``2**-l`` level-0 tiles) with time ``t`` gets the
density time ``tau = t * 4**l``: it appears when the wanted density reaches
``N_POINTS * tau`` points per level-0 tile.  A view that wants density ``tau*`` shows
every point with ``tau <= tau*``: the coarser levels wholly, the finest in part.  As in
Kopf et al., the first quarter of a child tile's points (``t < 1/4``) is never shown:
there, the parent's points stand in for them.

Departure from Kopf et al.: their tile point sets are optimised offline so that a
parent's points and its children's continue each other.  Here the fit is made when
points are generated, by one rule: a point is dropped when a point of *lower* ``tau``
lies within ``r(tau)`` of it, ``r`` the Poisson-disk radius at that density.  The rule
looks only at lower ``tau``, so raising ``tau*`` (zooming in) only adds points: a shown
point never moves and never disappears.  It is applied over the view plus a margin of
one tile per level, so what a point's fate is does not depend on the view either.
The rule drops about 40 % of the candidates of levels below the first; `TileSet`
carries the density measured after it, and `TileSet.tau_for_density` turns a wanted
density into ``tau*`` with it, so the tone is right on every level.
"""
from __future__ import annotations

import math
import os
import threading
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["TileSet", "tile_set", "build_tile_set", "select_points", "select_points_cached", "poisson_radius", "tiling_salt", "N_POINTS", "SUB"]

N_POINTS = 256           # points per tile at full density
SUB = 2                  # children per axis
N_COLOURS = 2            # edge colours per direction
N_TILES = N_COLOURS**4   # the complete set
BAND = 0.11              # width of the edge-owned bands, tile units
_GHOST = 0.08            # extra width the bands are made in
HEX = math.sqrt(2.0 / math.sqrt(3.0))   # hexagonal spacing at unit density
RULE_RADIUS = 0.55       # relative Poisson radius of the generation rule
BUILD_RADIUS = 0.65      # ... and the radius the build aims for
CANDIDATES = 24          # candidates per batch of dart throwing
_TABLE_RECT = (0.0, 0.0, 3.0, 3.0)      # where the tone table is measured, level-0 tiles
_TABLE_TAU = 64.0                        # ... up to this density time (level 3)
_VERSION = 1             # part of the build's random seed
_MEMORY: dict[int, "TileSet"] = {}


def poisson_radius(tau: np.ndarray | float, relative: float = RULE_RADIUS) -> np.ndarray:
    """Poisson-disk radius (level-0 tile units) of a point set of density time ``tau``.

    ``relative`` times the spacing of a hexagonal packing of ``N_POINTS * tau`` points
    per unit area, capped at half a tile.
    """
    tau = np.maximum(np.asarray(tau, float), 1e-12)
    return np.minimum(relative * HEX / np.sqrt(N_POINTS * tau), 0.5)


@dataclass
class TileSet:
    """A recursive Wang tile set.

    Attributes
    ----------
    points : (16, P, 2) float64
        Point positions in the unit square of each tile (y up); rows past a tile's
        count hold ``t = inf``.
    t : (16, P) float64
        Each point's time, ascending within a tile.
    children : (16, 2, 2) int64
        ``children[tile, cy, cx]``: the child tile in column ``cx``, row ``cy``.
    colours : (16, 4) int64
        Edge colours ``(north, east, south, west)`` of each tile.
    table_tau, table_density : (M,) float64
        Measured density (points per level-0 tile, after the rule) reached at each
        density time, for turning a wanted tone into ``tau*``.
    seed : int
    """

    points: np.ndarray
    t: np.ndarray
    children: np.ndarray
    colours: np.ndarray
    table_tau: np.ndarray
    table_density: np.ndarray
    seed: int

    # --------------------------------------------------------------- tilings
    def tile_types(self, i: np.ndarray, j: np.ndarray, level: int, salt: int = 0) -> np.ndarray:
        """Tile index at integer position ``(i, j)`` of the level-``level`` grid.

        Level 0 is an aperiodic Wang tiling whose edge colours come from a hash of the
        edge's position (and ``salt``); deeper levels follow the subdivision.
        """
        i = np.asarray(i, np.int64)
        j = np.asarray(j, np.int64)
        i0, j0 = i >> level, j >> level
        s = _edge_colour(i0, j0, salt, 0)
        n = _edge_colour(i0, j0 + 1, salt, 0)
        w = _edge_colour(i0, j0, salt, 1)
        e = _edge_colour(i0 + 1, j0, salt, 1)
        tile = _tile_index(n, e, s, w)
        for k in range(level - 1, -1, -1):
            tile = self.children[tile, (j >> k) & 1, (i >> k) & 1]
        return tile

    # ------------------------------------------------------------------ tone
    def tau_for_density(self, density: float) -> float:
        """The density time at which the shown points reach ``density`` per level-0 tile.

        Beyond the measured range the hierarchy is self-similar: four times the density
        one level deeper.
        """
        if density <= 0:
            return 0.0
        top = float(self.table_density[-1])
        scale = 1.0
        while density > top:
            density /= 4.0
            scale *= 4.0
        tau = float(np.interp(density, self.table_density, self.table_tau))
        return tau * scale

    def taus_for_density(self, density: np.ndarray) -> np.ndarray:
        """`tau_for_density` of each entry of an array of densities."""
        d = np.maximum(np.asarray(density, float), 0.0)
        top = float(self.table_density[-1])
        # the number of levels to go down: four times the density each
        steps = np.where(d > top, np.ceil(np.log(np.maximum(d, 1e-300) / top) / math.log(4.0) - 1e-12), 0.0)
        steps = np.maximum(steps, 0.0)
        scale = 4.0**steps
        tau = np.interp(d / scale, self.table_density, self.table_tau) * scale
        return np.where(d > 0, tau, 0.0)


def _tile_index(n, e, s, w):
    return n + N_COLOURS * e + N_COLOURS**2 * s + N_COLOURS**3 * w


def _mix(x: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser on uint64 arrays."""
    with np.errstate(over="ignore"):
        x = x ^ (x >> np.uint64(30))
        x = x * np.uint64(0xBF58476D1CE4E5B9)
        x = x ^ (x >> np.uint64(27))
        x = x * np.uint64(0x94D049BB133111EB)
        return x ^ (x >> np.uint64(31))


def _hash(i: np.ndarray, j: np.ndarray, salt: int, kind: int) -> np.ndarray:
    iu = np.atleast_1d(np.asarray(i, np.int64)).view(np.uint64)
    ju = np.atleast_1d(np.asarray(j, np.int64)).view(np.uint64)
    with np.errstate(over="ignore"):
        x = _mix(iu * np.uint64(0x9E3779B97F4A7C15) + np.uint64((salt * 4 + kind) & 0xFFFFFFFFFFFFFFFF))
        return _mix(x ^ (ju * np.uint64(0xC2B2AE3D27D4EB4F)))


def tiling_salt(seed: int, index: int) -> int:
    """The ``salt`` of `select_points` for plane ``index`` of a stipple layer of ``seed``."""
    return int(_hash(np.int64(seed), np.int64(index), 0x571991, 2)[0] >> np.uint64(16))


def _edge_colour(i, j, salt, kind):
    return (_hash(i, j, salt, kind) >> np.uint64(40)).astype(np.int64) % N_COLOURS


# ------------------------------------------------------------------ the build
def build_tile_set(seed: int = 1) -> TileSet:
    """Build the tile set from ``seed`` (deterministic; about a second)."""
    rng = np.random.default_rng([seed, _VERSION])
    strips = [[_strip(rng) for _ in range(N_COLOURS)] for _ in range(2)]  # [horizontal, vertical][colour]
    colours = np.array([[n, e, s, w] for w in range(2) for s in range(2) for e in range(2) for n in range(2)], np.int64)
    order = np.argsort([_tile_index(*c) for c in colours])
    colours = colours[order]
    tiles = [_tile(rng, strips, *c) for c in colours]
    size = max(len(t) for _, t in tiles)
    points = np.zeros((N_TILES, size, 2))
    times = np.full((N_TILES, size), np.inf)
    for k, (p, t) in enumerate(tiles):
        points[k, : len(t)], times[k, : len(t)] = p, t
    children = _subdivision(rng, colours)
    ts = TileSet(points, times, children, colours, np.zeros(1), np.zeros(1), int(seed))
    ts.table_tau, ts.table_density = _tone_table(ts)
    return ts


def _strip(rng) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Progressive points owned by one edge: ``x`` along it in [0, 1], ``y`` across.

    The region is the part of the two triangles beside the edge within ``BAND +
    _GHOST`` of it, ``|y| <= min(x, 1 - x, BAND + _GHOST)``; ``y >= 0`` goes to the tile
    above (right of) the edge.  Only the points within `BAND` are shared by the two
    tiles; the ones farther out (*ghosts*) seed each tile's interior, so that the
    interior continues the band without a seam.  The points are made in a still wider
    rectangle and cut, so that they do not pile up along the region's border, as
    best-candidate points do along any border.

    Returns
    -------
    points : (M, 2), t : (M,), ghost : (M,) bool
    """
    wide = BAND + _GHOST

    def sample(k):
        return np.stack([rng.uniform(-wide, 1 + wide, k), rng.uniform(-wide - _GHOST, wide + _GHOST, k)], 1)

    area = (1 + 2 * wide) * 2 * (wide + _GHOST)
    p, t = _progressive(sample, int(round(N_POINTS * area)), np.zeros((0, 2)), np.zeros(0), rng)
    keep = _enforce_rule(p, t)
    p, t = p[keep], t[keep]
    inside = np.abs(p[:, 1]) <= np.minimum(np.minimum(p[:, 0], 1 - p[:, 0]), wide)
    p, t = p[inside], t[inside]
    # re-time by rank, so that the region holds N * t points per unit area at any t
    t = (np.argsort(np.argsort(t)) + 0.5) / (N_POINTS * (2 * wide - 2 * wide * wide))
    return p, t, np.abs(p[:, 1]) > BAND


def _tile(rng, strips, n, e, s, w):
    """One tile's points: its four edges' bands and ghosts, then the interior filled around them."""
    parts = []
    for (sp, st, sg), pick, place in (
        (strips[0][s], lambda y: y >= 0, lambda x, y: (x, y)),
        (strips[0][n], lambda y: y < 0, lambda x, y: (x, 1 + y)),
        (strips[1][w], lambda y: y >= 0, lambda x, y: (y, x)),
        (strips[1][e], lambda y: y < 0, lambda x, y: (1 + y, x)),
    ):
        m = pick(sp[:, 1])
        parts.append((np.stack(place(sp[m, 0], sp[m, 1]), 1), st[m], sg[m]))
    fixed_p = np.concatenate([q[0] for q in parts])
    fixed_t = np.concatenate([q[1] for q in parts])
    ghost = np.concatenate([q[2] for q in parts])
    # ghosts of two edges overlap near the inner corners: the earlier one stays
    keep = _enforce_rule(fixed_p, fixed_t)
    keep = np.union1d(keep, np.nonzero(~ghost)[0])
    fixed_p, fixed_t, ghost = fixed_p[keep], fixed_t[keep], ghost[keep]

    def sample(k):
        return rng.uniform(BAND, 1 - BAND, (k, 2))

    wide = BAND + _GHOST
    ghost_area = 4 * (_GHOST * (1 - BAND - wide))   # four trapezoids beyond the bands
    count = int(round(N_POINTS * ((1 - 2 * BAND) ** 2 - ghost_area)))
    ip, it = _progressive(sample, count, fixed_p, fixed_t, rng, guard=~ghost)
    p, t = np.concatenate([fixed_p, ip]), np.concatenate([fixed_t, it])
    keep = _enforce_rule(p, t)
    return p[keep], t[keep]


def _progressive(sample, count, fixed_p, fixed_t, rng, guard=None):
    """``count`` points by progressive dart throwing in time order, around fixed points.

    The ``i``-th new point gets time ``(i + 0.5) / count`` (so each region holds
    ``N * t`` points per unit area at time ``t``).  It is the first batch's best
    candidate that keeps `BUILD_RADIUS` from the points present at that time, else the
    best of all tries; candidates that would crowd a ``guard``-ed fixed point due later
    lose.
    """
    pts = np.zeros((count, 2))
    times = (np.arange(count) + 0.5) / count
    guard = np.ones(len(fixed_t), bool) if guard is None else guard
    for i in range(count):
        need = _tile_radius(times[i], BUILD_RADIUS)
        now = fixed_t <= times[i]
        present = np.concatenate([fixed_p[now], pts[:i]])
        later = ~now & guard
        later_p, later_r = fixed_p[later], _tile_radius(fixed_t[later])
        best, best_score = None, -np.inf
        for _ in range(4):
            cand = sample(CANDIDATES * 3)[:CANDIDATES]
            if len(cand) == 0:
                continue
            score = np.full(len(cand), 10.0)
            if len(present):
                score = np.sqrt(((cand[:, None, :] - present[None]) ** 2).sum(-1)).min(1)
            if len(later_p):
                d = np.sqrt(((cand[:, None, :] - later_p[None]) ** 2).sum(-1))
                score = np.where((d < later_r[None]).any(1), score - 10.0, score)
            k = int(np.argmax(score))
            if score[k] > best_score:
                best, best_score = cand[k], score[k]
            if best_score >= need:
                break
        pts[i] = best
    return pts, times


def _enforce_rule(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Indices of the points to keep so that no point has a lower-time one within ``r(t)``.

    Greedy in time order; the build's few misses (fallback candidates, where two edge
    bands meet at a tile's diagonal) are dropped here, so the run-time rule never has
    to look inside a tile.
    """
    order = np.argsort(t, kind="stable")
    kept: list[int] = []
    for k in order:
        if kept:
            d = np.sqrt(((p[kept] - p[k]) ** 2).sum(-1))
            if (d < _tile_radius(t[k])).any():
                continue
        kept.append(int(k))
    return np.array(sorted(kept, key=lambda k: t[k]), np.int64)


def _tile_radius(t, relative: float = RULE_RADIUS):
    return relative * HEX / np.sqrt(N_POINTS * np.maximum(t, 1e-12))


def _subdivision(rng, colours):
    """``children[tile, cy, cx]``: outer child edges follow the parent's edge colours."""
    seq_h = rng.integers(0, N_COLOURS, (N_COLOURS, SUB))   # child colours along a horizontal edge
    seq_v = rng.integers(0, N_COLOURS, (N_COLOURS, SUB))
    seq_h[1] = 1 - seq_h[0]   # the two colours must split differently, or the tiling loses them
    seq_v[1] = 1 - seq_v[0]
    children = np.zeros((N_TILES, SUB, SUB), np.int64)
    for k, (n, e, s, w) in enumerate(colours):
        inner_h = rng.integers(0, N_COLOURS, SUB)   # the horizontal inner edge, per column
        inner_v = rng.integers(0, N_COLOURS, SUB)   # the vertical inner edge, per row
        for cy in range(SUB):
            for cx in range(SUB):
                cs = seq_h[s][cx] if cy == 0 else inner_h[cx]
                cn = seq_h[n][cx] if cy == 1 else inner_h[cx]
                cw = seq_v[w][cy] if cx == 0 else inner_v[cy]
                ce = seq_v[e][cy] if cx == 1 else inner_v[cy]
                children[k, cy, cx] = _tile_index(cn, ce, cs, cw)
    return children


def _tone_table(ts: TileSet) -> tuple[np.ndarray, np.ndarray]:
    x0, y0, x1, y1 = _TABLE_RECT
    _, tau = select_points(ts, _TABLE_RECT, _TABLE_TAU, salt=0x5EED)
    tau = np.sort(tau)
    density = np.arange(1, len(tau) + 1) / ((x1 - x0) * (y1 - y0))
    return np.concatenate([[0.0], tau]), np.concatenate([[0.0], density])


# ------------------------------------------------------------ run-time choice
def select_points(ts: TileSet, rect, tau_star: float, salt: int = 0, where=None) -> tuple[np.ndarray, np.ndarray]:
    """The points with density time up to ``tau_star`` inside ``rect``.

    Parameters
    ----------
    ts : TileSet
    rect : (x0, y0, x1, y1)
        In level-0 tile units.
    tau_star : float
        The density time of the view (see `TileSet.tau_for_density`).
    salt : int
        Picks one of many level-0 tilings (one per cutting plane).
    where : callable, optional
        ``where(x0, y0, x1, y1)`` (arrays, level-0 units) says which rectangles may
        hold wanted points; tiles are skipped unless theirs, widened by 1.5 tiles,
        does.  The points returned where it says yes are the same as without it.

    Returns
    -------
    points : (M, 2) float64
        Level-0 tile units.
    tau : (M,) float64
        Each point's density time: a larger ``tau_star`` returns a superset.
    """
    x0, y0, x1, y1 = (float(v) for v in rect)
    if tau_star <= 0 or x1 <= x0 or y1 <= y0:
        return np.zeros((0, 2)), np.zeros(0)
    sel = _select(ts, (x0, y0, x1, y1), tau_star, salt, where)
    inside = _inside(sel.pos, (x0, y0, x1, y1))
    return sel.pos[inside], sel.tau[inside]


@dataclass
class _Selection:
    """What `_select` keeps, in its order (level, then tile ``(i, j)``, then rank in the tile).

    ``pos`` (M, 2) level-0 units; ``tau`` (M,) density time; ``t`` (M,) the time in its
    tile (``tau`` is ``t * 4**level`` with a tie-breaking jitter); ``level``, ``i``,
    ``j``, ``k`` (M,) its tile on its level's grid and its column in the tile set.
    """

    pos: np.ndarray
    tau: np.ndarray
    t: np.ndarray
    level: np.ndarray
    i: np.ndarray
    j: np.ndarray
    k: np.ndarray

    def take(self, m) -> "_Selection":
        return _Selection(*(getattr(self, f)[m] for f in ("pos", "tau", "t", "level", "i", "j", "k")))

    @staticmethod
    def join(parts: list["_Selection"]) -> "_Selection":
        if not parts:
            z = np.zeros(0, np.int64)
            return _Selection(np.zeros((0, 2)), np.zeros(0), np.zeros(0), z, z, z, z)
        return _Selection(*(np.concatenate([getattr(p, f) for p in parts]) for f in ("pos", "tau", "t", "level", "i", "j", "k")))


def _inside(pos: np.ndarray, rect) -> np.ndarray:
    x0, y0, x1, y1 = rect
    return (pos[:, 0] >= x0) & (pos[:, 0] < x1) & (pos[:, 1] >= y0) & (pos[:, 1] < y1)


def _select(ts: TileSet, rect, tau_star: float, salt: int, where) -> _Selection:
    """`select_points`' accepted points over ``rect`` plus its margin (not cut to ``rect``)."""
    x0, y0, x1, y1 = rect
    top = 0 if tau_star <= 1 else int(math.ceil(math.log(tau_star, 4) - 1e-9))
    parts = []
    acc_p = np.zeros((0, 2))
    for level in range(top + 1):
        size = 0.5**level
        t_lo = 0.0 if level == 0 else 1.0 / SUB**2
        t_hi = min(1.0, tau_star / 4.0**level)
        margin = size   # one tile: far more than the rule's reach (see poisson_radius)
        ii = np.arange(math.floor((x0 - margin) / size), math.floor((x1 + margin) / size) + 1)
        jj = np.arange(math.floor((y0 - margin) / size), math.floor((y1 + margin) / size) + 1)
        I, J = (a.ravel() for a in np.meshgrid(ii, jj, indexing="ij"))
        if where is not None:
            # a point's fate depends on the candidates within r of it (its own tile and
            # the next ones) and on accepted coarser points within r, whose fates depend
            # on theirs: one tile plus the sum of those radii, well under half a tile
            use = where((I - 1.5) * size, (J - 1.5) * size, (I + 2.5) * size, (J + 2.5) * size)
            I, J = I[use], J[use]
            if len(I) == 0:
                continue
        types = ts.tile_types(I, J, level, salt)
        # times ascend within a tile: only the columns some tile needs are gathered
        k0 = int(((ts.t < t_lo).sum(1)).min())
        k1 = int(((ts.t <= t_hi).sum(1)).max())
        t = ts.t[types, k0:k1]
        sel = (t >= t_lo) & (t <= t_hi)
        tile_of, col = np.nonzero(sel)
        if len(tile_of) == 0:
            continue
        local = ts.points[types, k0:k1][sel]
        pos = (np.stack([I[tile_of], J[tile_of]], 1) + local) * size
        # ties (the same point of the same tile type in two places) are broken by position
        u = (_hash(I[tile_of], J[tile_of], salt + level, 3) >> np.uint64(11)).astype(np.float64) / 2.0**53
        tau = t[sel] * 4.0**level * (1.0 + 1e-9 * u)
        keep = _rule(level, acc_p, pos, tau, local)
        acc_p = np.concatenate([acc_p, pos[keep]])
        parts.append(_Selection(pos[keep], tau[keep], t[sel][keep], np.full(int(keep.sum()), level, np.int64),
                                I[tile_of][keep], J[tile_of][keep], (col + k0)[keep]))
    return _Selection.join(parts)


#: Candidates a cached chunk of `select_points_cached` aims to hold; its side is a power
#: of two level-0 tiles chosen from the density (1 at fig. 1's drag frames, tau ~44).
#: Each chunk pays the rule's margin of one tile per level around it: at tau 45 a chunk
#: of side 0.5 took 22 ms on the 2-core llvmpipe machine, of side 1 29 ms, of side 2 84.
CHUNK_POINTS = 16384
#: Density-time buckets per doubling: a chunk holds the points up to the bucket's top,
#: so a view whose ``tau_star`` moves within the bucket (an orbit, a small zoom) finds
#: it again; it holds at most 2**(1/4) - 1 = 19 % more points than the view shows.
TAU_STEPS = 4
#: A view over more chunks than this (a plane seen nearly edge-on, a huge print) is
#: selected directly: each chunk pays its margin, a cold frame would take far longer.
MAX_CHUNKS = 64
#: Chunks a call may select without condition.  With more missing, the view is
#: selected directly (as select_points: the cost of a frame before the cache) unless
#: its density bucket is the one of the previous call of its tiling (an orbit, a pan;
#: not a zoom running through the buckets, whose chunks would serve a frame or two),
#: and then all its missing chunks are selected in one call over their bounding box
#: (one margin for all; fig. 1's cold drag frame: ~60 ms a plane, against ~30 ms a
#: chunk selected alone, four chunks a plane).
MAX_MISSES = 2
#: Buckets above a view's own whose cached chunks serve it (one doubling of density time)
HIGHER_BUCKETS = TAU_STEPS
_LAST_CAP: "OrderedDict[tuple, float]" = OrderedDict()   # (seed, salt) -> the bucket of its last call; 64 at most
_LAST_CAP_LOCK = threading.Lock()


def select_points_cached(ts: TileSet, rect, tau_star: float, salt: int = 0, where=None, cache=None) -> tuple[np.ndarray, np.ndarray]:
    """`select_points` from chunks of the plane kept in a bounded cache.

    The selection is a property of the plane (the tiling of ``salt`` and the density),
    not of the view: a point's fate depends only on the candidates and coarser points
    within its radius (see the module docstring), so the plane is cut into square
    chunks, each chunk selected once for a density bucket at or above ``tau_star``
    (`TAU_STEPS` per doubling) and cached, and a view takes from the chunks it
    overlaps the points of ``rect`` with tile time up to its own ``tau_star`` on its own
    levels and in the tiles ``where`` allows, in `select_points`' order.  A view that
    moves over the plane (an orbit, a pan) or zooms a little finds the chunks again.

    Without ``where`` the result is `select_points`' (the rule reaches no further than
    a chunk's margin of one tile per level).  With ``where`` it is the same near where
    ``where`` says yes; farther out, in a tile kept only for its widened rectangle, a
    point may differ by one: `select_points` leaves the candidates of skipped tiles out
    of the rule, the chunks do not.  Such a point lies beyond the stipple mask, whose
    test drops its dot, so the images are the same (tests: fig. 1, fig. 7).

    Parameters
    ----------
    ts, rect, tau_star, salt, where
        As `select_points`.
    cache : inkgraph.derived.DerivedCache, optional
        Where the chunks live, keyed by ``ts``, ``salt``, the bucket, the chunk's side
        and position (default: the process-wide `derived_cache`, bounded by its byte
        budget, least recently used out first).

    Returns
    -------
    points : (M, 2) float64, tau : (M,) float64
    """
    x0, y0, x1, y1 = (float(v) for v in rect)
    if tau_star <= 0 or x1 <= x0 or y1 <= y0:
        return np.zeros((0, 2)), np.zeros(0)
    if cache is None:
        from inkgraph.derived import derived_cache

        cache = derived_cache()
    step = math.ceil(math.log2(tau_star) * TAU_STEPS - 1e-9)      # the bucket's index
    cap = max(2.0 ** (step / TAU_STEPS), float(tau_star))
    side = 2.0 ** round(0.5 * math.log2(CHUNK_POINTS / (N_POINTS * cap)))
    top = 0 if tau_star <= 1 else int(math.ceil(math.log(tau_star, 4) - 1e-9))
    ci = np.arange(math.floor(x0 / side), math.ceil(x1 / side))
    cj = np.arange(math.floor(y0 / side), math.ceil(y1 / side))
    CI, CJ = (a.ravel() for a in np.meshgrid(ci, cj, indexing="ij"))
    if where is not None:
        # a chunk none of whose tiles (the level-0 ones holding it, widened as
        # select_points widens them) may hold wanted points is not even selected
        use = where(np.floor(CI * side) - 1.5, np.floor(CJ * side) - 1.5,
                    np.ceil((CI + 1) * side) + 1.5, np.ceil((CJ + 1) * side) + 1.5)
        CI, CJ = CI[use], CJ[use]
    with _LAST_CAP_LOCK:      # the editor's render thread and a batch of frames may both ask
        stable = _LAST_CAP.get((ts.seed, int(salt))) == cap
        _LAST_CAP[(ts.seed, int(salt))] = cap
        _LAST_CAP.move_to_end((ts.seed, int(salt)))
        while len(_LAST_CAP) > 64:
            _LAST_CAP.popitem(last=False)
    if len(CI) > MAX_CHUNKS:
        return select_points(ts, rect, tau_star, salt, where)

    def key(cell, bucket=cap):
        return ("wang_tiles.chunk", int(salt), bucket, side, *cell)

    # a chunk of a higher bucket (same side) holds this bucket's points and more: a
    # point's fate depends only on the points of lower density time, so the points up to
    # `cap` are the same (the filter below drops the rest); an orbit, whose density at the
    # plane's point moves up and down through the buckets, finds the chunks it made
    higher = [b for b in (2.0 ** ((step + m) / TAU_STEPS) for m in range(1, HIGHER_BUCKETS + 1))
              if 2.0 ** round(0.5 * math.log2(CHUNK_POINTS / (N_POINTS * b))) == side]

    def peek(cell):
        for bucket in (cap, *higher):
            part = cache.peek(ts, key(cell, bucket))
            if part is not None:
                return part
        return None

    cells = list(zip(CI.tolist(), CJ.tolist()))
    parts = [peek(c) for c in cells]
    missing = [c for c, p in zip(cells, parts) if p is None]
    if len(missing) > MAX_MISSES and not stable:
        return select_points(ts, rect, tau_star, salt, where)
    if missing:
        new = _chunks(ts, missing, side, cap, salt)
        for c in missing:
            cache.get(ts, key(c), lambda c=c: new[c])
        parts = [p if p is not None else new[c] for c, p in zip(cells, parts)]
    sel = _Selection.join(parts)
    level = sel.level.astype(np.int64)
    keep = _inside(sel.pos, (x0, y0, x1, y1)) & (level <= top) & (sel.t <= np.minimum(1.0, tau_star / 4.0**level))
    if where is not None and keep.any():
        size = 0.5**level[keep]
        i, j = sel.i[keep].astype(np.int64), sel.j[keep].astype(np.int64)
        keep[keep] = where((i - 1.5) * size, (j - 1.5) * size, (i + 2.5) * size, (j + 2.5) * size)
    sel = sel.take(keep)
    order = _order(sel)
    return sel.pos[order], sel.tau[order]


def _order(sel: _Selection) -> np.ndarray:
    """`select_points`' order of a selection: by level, tile ``(i, j)``, column ``k``.

    One int64 key per point (unique: a tile's column is one point) sorts in a quarter
    of the time of a four-key lexsort (0.3 against 1.2 ms for fig. 1's 18 600 points).
    """
    if len(sel.k) == 0:
        return np.zeros(0, np.int64)
    i, j = sel.i.astype(np.int64), sel.j.astype(np.int64)
    i0, j0 = int(i.min()), int(j.min())
    ri, rj = int(i.max()) - i0 + 1, int(j.max()) - j0 + 1
    if (int(sel.level.max()) + 1) * ri * rj * (1 << 16) >= 1 << 62:
        return np.lexsort((sel.k, sel.j, sel.i, sel.level))
    key = ((sel.level.astype(np.int64) * ri + (i - i0)) * rj + (j - j0)) * (1 << 16) + sel.k.astype(np.int64)
    return np.argsort(key)


def _chunks(ts: TileSet, cells: list[tuple[int, int]], side: float, cap: float, salt: int) -> dict[tuple[int, int], _Selection]:
    """Chunks ``cells`` of `select_points_cached`: the points of each up to ``cap``, in
    compact types, from one selection over the cells' bounding box (the rule's result
    does not depend on how far the selection reaches: see the module docstring)."""
    ci = [c[0] for c in cells]
    cj = [c[1] for c in cells]
    s = _select(ts, (min(ci) * side, min(cj) * side, (max(ci) + 1) * side, (max(cj) + 1) * side), cap, salt, None)
    a = np.floor(s.pos[:, 0] / side).astype(np.int64)
    b = np.floor(s.pos[:, 1] / side).astype(np.int64)
    out = {}
    for c in cells:
        m = (a == c[0]) & (b == c[1])
        out[c] = _Selection(s.pos[m], s.tau[m], s.t[m], s.level[m].astype(np.int8), s.i[m].astype(np.int32),
                            s.j[m].astype(np.int32), s.k[m].astype(np.int16))
    return out


def _rule(level: int, acc_p, pos, tau, local) -> np.ndarray:
    """Which of one level's candidates survive: none with a lower-``tau`` point within ``r(tau)``.

    The build already keeps the rule inside each tile and along each edge band, so
    what is left to look at is (1) the coarser levels' points, every one of which has a
    lower ``tau``; (2) pairs of tiles meeting at a corner, where bands of different
    edges touch; (3) on level 0, points so sparse that their radius reaches past the
    edge bands.
    """
    keep = np.ones(len(tau), bool)
    r = poisson_radius(tau)
    size = 0.5**level
    if len(acc_p):
        keep &= ~_near_coarse(acc_p, pos, r)
    rt = r / size
    dx = np.minimum(local[:, 0], 1 - local[:, 0])
    dy = np.minimum(local[:, 1], 1 - local[:, 1])
    corner = np.hypot(dx, dy)
    sparse = rt >= BAND
    query = np.nonzero(sparse | (corner < 2.5 * rt))[0]
    if len(query) == 0:
        return keep
    pool = np.arange(len(tau)) if sparse.any() else np.nonzero(corner < 3.0 * rt.max())[0]
    keep[query] &= ~_blocked(pos, tau, r, query, pool)
    return keep


def _near_coarse(acc_p, pos, r) -> np.ndarray:
    """Whether each candidate has an accepted coarser point within ``r``.

    The coarser points keep at least ``r.max()`` apart (the rule, at their lower
    ``tau``), so a grid of cells of diagonal ``r.max()`` holds at most one of them per
    cell and a 5x5 block of cells around a candidate covers its reach.
    """
    h = float(r.max()) / math.sqrt(2.0) * (1 - 1e-6)
    lo = pos.min(0) - 3 * h
    hi = pos.max(0) + 3 * h
    inside = np.all((acc_p >= lo) & (acc_p < hi), axis=1)
    coarse = acc_p[inside]
    if len(coarse) == 0:
        return np.zeros(len(pos), bool)
    shape = np.ceil((hi - lo) / h).astype(np.int64) + 1
    cells = np.floor((coarse - lo) / h).astype(np.int64)
    flat = cells[:, 0] * shape[1] + cells[:, 1]
    grid = np.full(int(shape[0] * shape[1]), -1, np.int32)
    grid[flat] = np.arange(len(coarse), dtype=np.int32)
    if not np.array_equal(grid[flat], np.arange(len(coarse))):   # two in a cell: cannot happen
        from scipy.spatial import cKDTree                         # while the rule holds; stay exact anyway

        d, _ = cKDTree(coarse).query(pos, k=1)
        return d < r
    c = np.floor((pos - lo) / h).astype(np.int64)
    base = c[:, 0] * shape[1] + c[:, 1]
    r2 = r * r
    hit = np.zeros(len(pos), bool)
    for ox in range(-2, 3):
        for oy in range(-2, 3):
            if abs(ox) == 2 and abs(oy) == 2:
                continue   # those cells lie at least r.max() away
            q = grid[base + (ox * shape[1] + oy)]
            m = np.flatnonzero(q >= 0)
            if len(m):
                d = coarse[q[m]] - pos[m]
                hit[m[d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] < r2[m]]] = True
    return hit


def _blocked(pos, tau, r, query, pool, k: int = 16) -> np.ndarray:
    """For candidates ``query``: is a lower-``tau`` candidate of ``pool`` within ``r``?

    Taken in octaves of ``tau``, so that the ``k`` nearest neighbours among the pool's
    points below the octave's top always include every one that could be in the way.
    """
    from scipy.spatial import cKDTree

    out = np.zeros(len(query), bool)
    qt = tau[query]
    edges = [float(qt.min())]
    while edges[-1] <= qt.max():
        edges.append(edges[-1] * 2.0)
    for a, b in zip(edges[:-1], edges[1:]):
        band = np.nonzero((qt >= a) & (qt < b))[0]
        members = pool[tau[pool] < b]
        if len(band) == 0 or len(members) < 2:
            continue
        kk = min(k, len(members))
        qi = query[band]
        d, idx = cKDTree(pos[members]).query(pos[qi], k=kk, distance_upper_bound=float(r[qi].max()))
        d, idx = d.reshape(len(band), kk), idx.reshape(len(band), kk)
        valid = idx < len(members)
        q_tau = np.where(valid, tau[members[np.minimum(idx, len(members) - 1)]], np.inf)
        out[band] = (valid & (d < r[qi][:, None]) & (q_tau < qt[band][:, None])).any(1)
    return out


# --------------------------------------------------------------------- cache
def _cache_dir() -> Path:
    root = os.environ.get("INKGRAPH_CACHE_DIR")
    if root:
        return Path(root)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "inkgraph"


def tile_set(seed: int = 1) -> TileSet:
    """The tile set of ``seed``: from memory, else from the disk cache, else built.

    The disk cache (``$INKGRAPH_CACHE_DIR`` or ``~/.cache/inkgraph``) is a convenience:
    when it cannot be read or written the set is simply built.
    """
    ts = _MEMORY.get(seed)
    if ts is not None:
        return ts
    path = _cache_dir() / f"wang_tiles_{_build_key()}_seed{seed}.npz"
    try:
        with np.load(path) as f:
            ts = TileSet(f["points"], f["t"], f["children"], f["colours"], f["table_tau"], f["table_density"], int(f["seed"]))
    except (OSError, KeyError, ValueError):
        ts = build_tile_set(seed)
        _save(ts, path)
    _MEMORY[seed] = ts
    return ts


def _build_key() -> str:
    """Changes whenever this module (hence possibly the build) does."""
    import hashlib

    return hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:12]


def _save(ts: TileSet, path: Path) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
        np.savez(tmp, points=ts.points, t=ts.t, children=ts.children, colours=ts.colours,
                 table_tau=ts.table_tau, table_density=ts.table_density, seed=ts.seed)
        os.replace(tmp, path)
    except OSError:
        pass
