"""Legacy VTK poly data (``.vtk``, ASCII or binary): triangles and polygons as a
surface, lines as streamlines (as 3D Slicer, MITK and many tractography tools write
them).  Coordinates are taken as world RAS mm.

Read without VTK itself: the legacy format is a header, ``DATASET POLYDATA``, a
``POINTS`` section and cell sections (``POLYGONS``, ``TRIANGLE_STRIPS``, ``LINES``,
``VERTICES``), each either VTK 4's ``n size`` list of ``count i0 i1 ...`` or VTK 5's
``OFFSETS`` and ``CONNECTIVITY`` arrays; attribute data after them is ignored.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DataError
from ._common import reason
from ._registry import Reader, WrongKindError
from ._streamlines import streamlines_data
from ._surface import checked_surface

__all__ = ["VtkSurfaceReader", "VtkStreamlinesReader", "read_vtk_polydata", "VtkPolyData"]

_TYPES = {
    "float": ">f4", "double": ">f8", "int": ">i4", "unsigned_int": ">u4", "long": ">i8", "unsigned_long": ">u8",
    "short": ">i2", "unsigned_short": ">u2", "char": ">i1", "unsigned_char": ">u1",
    "vtktypeint64": ">i8", "vtktypeint32": ">i4", "vtkidtype": ">i8",
}
_CELLS = ("POLYGONS", "TRIANGLE_STRIPS", "LINES", "VERTICES")
_ATTRIBUTES = ("POINT_DATA", "CELL_DATA", "FIELD", "METADATA")


@dataclass
class VtkPolyData:
    """The points and cells of a legacy VTK poly data file.

    Attributes
    ----------
    points : (N, 3) float64 ndarray
    cells : dict
        Section name (``"POLYGONS"``, ``"LINES"``...) to a list of index arrays, one per cell.
    """

    points: np.ndarray
    cells: dict[str, list[np.ndarray]] = field(default_factory=dict)


class _Tokens:
    """The file as whitespace-separated words (ASCII) or raw big-endian arrays (BINARY)."""

    def __init__(self, raw: bytes, pos: int, binary: bool):
        self.raw, self.pos, self.binary = raw, pos, binary

    def line(self) -> str:
        while True:
            if self.pos >= len(self.raw):
                return ""
            end = self.raw.find(b"\n", self.pos)
            end = len(self.raw) if end < 0 else end
            text = self.raw[self.pos : end].decode("ascii", "replace").strip()
            self.pos = end + 1
            if text:
                return text

    def array(self, count: int, vtk_type: str) -> np.ndarray:
        dtype = np.dtype(_TYPES.get(vtk_type.lower(), ">f4"))
        if self.binary:
            n = count * dtype.itemsize
            if self.pos + n > len(self.raw):
                raise ValueError(f"binary data ends early ({count} {vtk_type} values expected)")
            out = np.frombuffer(self.raw, dtype, count, self.pos)
            self.pos += n
            return out.astype(dtype.newbyteorder("="))
        words: list[bytes] = []
        while len(words) < count:
            if self.pos >= len(self.raw):
                raise ValueError(f"the file ends early ({count} values expected, {len(words)} found)")
            end = self.raw.find(b"\n", self.pos)
            end = len(self.raw) if end < 0 else end
            words.extend(self.raw[self.pos : end].split())
            self.pos = end + 1
        if len(words) > count:
            raise ValueError(f"{len(words) - count} values too many on a line")
        return np.array(words, dtype=dtype.newbyteorder("="))


def read_vtk_polydata(path: Path) -> VtkPolyData:
    """Parse a legacy VTK poly data file.

    Raises
    ------
    DataError
        Not a legacy VTK file, not poly data, or malformed.
    """
    raw = Path(path).read_bytes()
    if not raw.startswith(b"# vtk DataFile"):
        raise DataError(f"{path}: not a legacy VTK file (no '# vtk DataFile' header)")
    try:
        t = _Tokens(raw, raw.find(b"\n") + 1, False)
        t.pos = raw.find(b"\n", t.pos) + 1          # the title line, whatever it holds
        encoding = t.line().upper()
        if encoding not in ("ASCII", "BINARY"):
            raise ValueError(f"encoding {encoding!r} is neither ASCII nor BINARY")
        t.binary = encoding == "BINARY"
        dataset = t.line().split()
        if dataset[:1] != ["DATASET"] or dataset[1:2] != ["POLYDATA"]:
            raise DataError(f"{path}: VTK dataset {' '.join(dataset[1:]) or '?'} is not POLYDATA (only poly data is read)")
        points = None
        cells: dict[str, list[np.ndarray]] = {}
        while True:
            words = t.line().split()
            if not words or words[0].upper() in _ATTRIBUTES:
                break
            key = words[0].upper()
            if key == "POINTS":
                n = int(words[1])
                points = t.array(3 * n, words[2] if len(words) > 2 else "float").reshape(n, 3).astype(np.float64)
            elif key in _CELLS:
                cells[key] = _cell_section(t, int(words[1]), int(words[2]))
            else:
                raise ValueError(f"unexpected section {words[0]!r}")
    except DataError:
        raise
    except (ValueError, IndexError) as e:
        raise DataError(f"{path}: not a readable VTK file ({reason(e)})") from None
    if points is None:
        raise DataError(f"{path}: VTK file has no POINTS")
    return VtkPolyData(points, cells)


def _cell_section(t: _Tokens, a: int, b: int) -> list[np.ndarray]:
    """One cell section: VTK 5 (``OFFSETS`` and ``CONNECTIVITY`` follow) or VTK 4
    (``a`` cells in ``b`` numbers, each cell its count then its indices)."""
    start = t.pos
    nxt = t.line().split()
    if nxt and nxt[0].upper() == "OFFSETS":
        offsets = t.array(a, nxt[1]).astype(np.int64)
        conn_words = t.line().split()
        if not conn_words or conn_words[0].upper() != "CONNECTIVITY":
            raise ValueError("OFFSETS without CONNECTIVITY")
        conn = t.array(b, conn_words[1]).astype(np.int64)
        return [conn[offsets[i] : offsets[i + 1]] for i in range(len(offsets) - 1)]
    t.pos = start
    flat = t.array(b, "int").astype(np.int64)
    out, i = [], 0
    for _ in range(a):
        k = int(flat[i])
        if k < 0 or i + 1 + k > len(flat):
            raise ValueError("a cell runs past its section")
        out.append(flat[i + 1 : i + 1 + k])
        i += 1 + k
    return out


def _triangles(cells: dict[str, list[np.ndarray]]) -> np.ndarray:
    """Polygons fanned and strips split into triangles, ``(M, 3)``."""
    tris = []
    for poly in cells.get("POLYGONS", []):
        tris.extend((poly[0], poly[k], poly[k + 1]) for k in range(1, len(poly) - 1))
    for strip in cells.get("TRIANGLE_STRIPS", []):
        for k in range(len(strip) - 2):   # every other triangle turned to keep the winding
            a, b, c = strip[k], strip[k + 1], strip[k + 2]
            tris.append((a, b, c) if k % 2 == 0 else (b, a, c))
    return np.asarray(tris, np.int64).reshape(-1, 3)


class VtkSurfaceReader(Reader):
    name = "VTK surface"
    kind = "surface"
    suffixes = (".vtk",)

    def sniff(self, head: bytes) -> bool:
        return head.startswith(b"# vtk DataFile")

    def read(self, path: Path):
        poly = read_vtk_polydata(path)
        tris = _triangles(poly.cells)
        if not len(tris) and poly.cells.get("LINES"):
            raise WrongKindError(f"{path}: VTK file holds lines (streamlines), not polygons", "streamlines")
        return checked_surface(path, poly.points, tris)


class VtkStreamlinesReader(Reader):
    name = "VTK streamlines"
    kind = "streamlines"
    suffixes = (".vtk",)

    def sniff(self, head: bytes) -> bool:
        return head.startswith(b"# vtk DataFile")

    def read(self, path: Path):
        poly = read_vtk_polydata(path)
        lines = poly.cells.get("LINES", [])
        if not lines and (poly.cells.get("POLYGONS") or poly.cells.get("TRIANGLE_STRIPS")):
            raise WrongKindError(f"{path}: VTK file holds polygons (a surface), not lines", "surface")
        n = len(poly.points)
        for line in lines:
            if len(line) and (line.min() < 0 or line.max() >= n):
                raise DataError(f"{path}: line point indices out of range (0 to {n - 1})")
        points = poly.points[np.concatenate(lines)] if lines else np.zeros((0, 3))
        return streamlines_data(path, points, np.array([len(l) for l in lines], np.int64))
