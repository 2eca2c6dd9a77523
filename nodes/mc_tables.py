"""Marching-cubes triangle table, generated rather than transcribed.

For each of the 256 inside/outside patterns of a cube's corners the surface crosses
some of the 12 edges.  On every face, each maximal run of consecutive inside corners
(in counter-clockwise order seen from outside) yields one segment from the edge where
the run starts to the edge where it ends; so ambiguous faces (two diagonal inside
corners) separate the inside corners, a rule that depends only on the face and so
leaves no cracks between neighbouring cubes.  Chaining the directed segments gives
closed loops, fanned into triangles.  The result has the classic table's layout:
up to five triangles (fifteen edge indices) per case, ``-1`` padded to 16.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

__all__ = ["CORNERS", "EDGES", "triangle_table", "triangle_counts"]

CORNERS = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)])
EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]
# faces as corner cycles, counter-clockwise seen from outside the cube
FACES = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (3, 7, 6, 2), (0, 4, 7, 3), (1, 2, 6, 5)]
_EDGE_INDEX = {frozenset(e): i for i, e in enumerate(EDGES)}


def _segments(case: int) -> list[tuple[int, int]]:
    inside = [(case >> i) & 1 == 1 for i in range(8)]
    segs = []
    for face in FACES:
        flags = [inside[c] for c in face]
        if all(flags) or not any(flags):
            continue
        n = len(face)
        for i in range(n):
            if flags[i] and not flags[i - 1]:  # a run of inside corners starts at i
                j = i
                while flags[(j + 1) % n]:
                    j = (j + 1) % n
                enter = _EDGE_INDEX[frozenset((face[i - 1], face[i]))]
                leave = _EDGE_INDEX[frozenset((face[j], face[(j + 1) % n]))]
                segs.append((enter, leave))
    return segs


def _loops(segs: list[tuple[int, int]]) -> list[list[int]]:
    # each crossed edge belongs to two faces; the segment on one face ends where the
    # segment on the other begins, so the surface loops are chains of "leave -> enter"
    nxt = {}
    for a, b in segs:
        if b in nxt:
            raise AssertionError("inconsistent segment orientation")
        nxt[b] = a
    loops, seen = [], set()
    for start in nxt:
        if start in seen:
            continue
        loop, e = [], start
        while e not in seen:
            seen.add(e)
            loop.append(e)
            e = nxt[e]
        loops.append(loop)
    return loops


@lru_cache(maxsize=1)
def triangle_table() -> np.ndarray:
    """``(256, 16)`` int32: edge indices, three per triangle, ``-1`` after the last."""
    table = np.full((256, 16), -1, np.int32)
    for case in range(256):
        tris = []
        for loop in _loops(_segments(case)):
            for k in range(1, len(loop) - 1):
                tris += [loop[0], loop[k], loop[k + 1]]
        if len(tris) > 15:
            raise AssertionError(f"case {case} needs {len(tris) // 3} triangles")
        table[case, : len(tris)] = tris
    return table


def triangle_counts() -> np.ndarray:
    """``(256,)`` int32: triangles per case."""
    return ((triangle_table() >= 0).sum(axis=1) // 3).astype(np.int32)
