"""`StreamlinesSource`: fiber tracts from .trk, .tck (nibabel), .trx (trx-python) or .vtk lines,
as named bundles."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
from pydantic import Field

from inkgraph.errors import DataError
from inkgraph.node import Node, NodeParams, Output
from inkgraph.ports import StreamlinesData
from inkgraph.readers import WrongKindError, file_token, read_streamlines

from ._source_kinds import with_source_hint

__all__ = ["StreamlinesSource", "SIDECAR_SUFFIXES"]

SIDECAR_SUFFIXES = (".txt", ".csv", ".npy")


class StreamlinesSource(Node):
    """Read streamlines (TrackVis .trk, MRtrix .tck, TRX .trx, VTK .vtk lines) in world RAS millimetres, as named bundles.

    The bundles are a TRX file's groups, one bundle a file (``path`` and ``more_paths``,
    named by their file names), or a label per streamline (``labels``: an integer
    data-per-streamline field of a .trk or .trx file, or a sidecar text/.npy file with one
    integer or name a line).  FiberRender styles each bundle by its name.

    The value is plain numpy; the runtime uploads it once per GL context when FiberRender
    draws it, and keeps it for every frame.
    """

    category = "Sources"
    outputs = {"streamlines": Output("Streamlines", "Polylines in world mm, with their bundles.")}

    class Params(NodeParams):
        path: str = Field("builtin:bundles/all_bundles.trx", min_length=1, description="A .trk, .tck, .trx or .vtk (poly data lines) file.", json_schema_extra={"format": "path", "file_kinds": "streamlines"})
        more_paths: list[str] = Field(default_factory=list, description="More streamline files, one bundle each (a TRX file: its groups), named by their file names.")
        labels: Optional[str] = Field(None, min_length=1, description="Bundles from a label per streamline: the name of an integer data-per-streamline field "
                            "of the file, or a sidecar file (.txt/.csv: one integer or name a line; .npy: integers). None: TRX groups or one bundle a file.")
        label_names: dict[str, str] = Field(default_factory=dict, description="Names of integer labels (\"3\": \"af_l\"); unnamed labels are called label_N.")

    def _files(self, ctx) -> list[Path]:
        return [ctx.resolve_path(p) for p in [self.params.path, *self.params.more_paths]]

    def _read_one(self, path: Path) -> StreamlinesData:
        try:
            return read_streamlines(path)
        except WrongKindError as e:
            raise with_source_hint(e) from None

    def _read(self, ctx) -> StreamlinesData:
        files = self._files(ctx)
        parts = [self._read_one(f) for f in files]
        data = parts[0] if len(parts) == 1 else _concatenate(parts, files)
        if self.params.labels:
            data = self._labelled(ctx, data, files[0])
        return data

    def _labelled(self, ctx, data: StreamlinesData, path: Path) -> StreamlinesData:
        spec = self.params.labels
        if self.params.more_paths:
            raise DataError(f"parameter 'labels' = {spec!r}: labels come from one file; give no 'more_paths' with them")
        if Path(spec).suffix.lower() in SIDECAR_SUFFIXES:
            raw = _read_sidecar(ctx.resolve_path(spec), spec)
            what = f"sidecar {spec!r}"
        else:
            raw = _read_field(path, spec)
            what = f"field {spec!r}"
        if len(raw) != data.n_streamlines:
            raise DataError(f"parameter 'labels' = {spec!r}: the {what} has {len(raw)} labels for {data.n_streamlines} streamlines of {path}")
        if raw.dtype.kind in "iu":
            values = np.unique(raw)
            names = tuple(self.params.label_names.get(str(int(v)), f"label_{int(v)}") for v in values)
            bundle = np.searchsorted(values, raw).astype(np.int32)
        else:
            if self.params.label_names:
                raw = np.array([self.params.label_names.get(v, v) for v in raw])
            names, first = np.unique(raw, return_index=True)
            order = np.argsort(first)                       # names in the order they first appear
            rank = np.empty(len(order), np.int64)
            rank[order] = np.arange(len(order))
            bundle = rank[np.searchsorted(names, raw)].astype(np.int32)
            names = tuple(str(n) for n in names[order])
        return StreamlinesData(data.points, data.offsets, data.lengths, source=data.source, bundle=bundle, bundle_names=names)

    def check(self, ctx) -> list[str]:
        try:
            self._read(ctx)
        except DataError as e:
            return [str(e)]
        return []

    def inspect(self, ctx):
        """The streamlines and their bundles, for `inkgraph validate` (FiberRender checks
        its styles' bundle names against them)."""
        try:
            return {"streamlines": self._read(ctx)}
        except DataError:
            return None      # check() tells

    def cache_token(self, ctx):
        tokens = [file_token(f) for f in self._files(ctx)]
        spec = self.params.labels
        if spec and Path(spec).suffix.lower() in SIDECAR_SUFFIXES:
            tokens.append(file_token(ctx.resolve_path(spec)))
        return tuple(tokens)

    def run(self, ctx):
        return {"streamlines": self._read(ctx)}


def _concatenate(parts: list[StreamlinesData], files: list[Path]) -> StreamlinesData:
    """Several files' streamlines one after the other, a bundle per file (a TRX file's
    groups for its own); bundles of the same name are one."""
    names: list[str] = []
    bundles = []
    for part, f in zip(parts, files):
        own = part.names if part.bundle_names else (f.name.split(".")[0],)
        index = []
        for n in own:
            if n not in names:
                names.append(n)
            index.append(names.index(n))
        bundles.append(np.asarray(index, np.int32)[part.bundle_ids])
    lengths = np.concatenate([p.lengths for p in parts]).astype(np.int64)
    points = np.concatenate([_packed(p) for p in parts])
    return StreamlinesData(np.ascontiguousarray(points, np.float32), StreamlinesData.offsets_of(lengths), lengths,
                           source=str(files[0]), bundle=np.concatenate(bundles), bundle_names=tuple(names))


def _packed(part: StreamlinesData) -> np.ndarray:
    """A value's points streamline after streamline (as its offsets give them)."""
    if len(part.lengths) and np.array_equal(part.offsets, StreamlinesData.offsets_of(part.lengths)):
        return part.points[: int(part.lengths.sum())]
    return part.subset(np.ones(len(part.lengths), bool)).points


def _read_field(path: Path, field: str) -> np.ndarray:
    """The data-per-streamline field ``field`` of a .trk or .trx file, one value a streamline."""
    suffix = path.suffix.lower()
    try:
        if suffix == ".trx":
            import trx.trx_file_memmap as tmm

            trx = tmm.load(str(path))
            try:
                fields = {k: np.array(v) for k, v in trx.data_per_streamline.items()}
            finally:
                trx.close()
        elif suffix in (".trk", ".tck"):
            import nibabel as nib

            tg = nib.streamlines.load(str(path)).tractogram
            fields = {k: np.asarray(v) for k, v in tg.data_per_streamline.items()}
        else:
            fields = {}
    except Exception as e:   # the reader already read it: a field it cannot give is no field
        raise DataError(f"{path}: cannot read its data-per-streamline fields ({e})") from None
    if field not in fields:
        have = ", ".join(repr(k) for k in fields) or "none"
        raise DataError(f"parameter 'labels' = {field!r}: {path} has no data-per-streamline field {field!r} (fields: {have}); "
                        f"a sidecar file ends in {', '.join(SIDECAR_SUFFIXES)}")
    values = fields[field].reshape(len(fields[field]), -1)
    if values.shape[1] != 1:
        raise DataError(f"parameter 'labels' = {field!r}: field {field!r} of {path} has {values.shape[1]} values a streamline, not one label")
    values = values[:, 0]
    if values.dtype.kind == "f":
        if not np.all(np.isfinite(values)) or not np.all(values == np.round(values)):
            raise DataError(f"parameter 'labels' = {field!r}: field {field!r} of {path} holds values that are not whole numbers")
        values = values.astype(np.int64)
    return values


def _read_sidecar(path: Path, spec: str) -> np.ndarray:
    """Labels from a sidecar: .npy integers, or a text file with one integer or name a line."""
    if not path.is_file():
        raise DataError(f"parameter 'labels' = {spec!r}: no such file {path}")
    if path.suffix.lower() == ".npy":
        try:
            values = np.load(path, allow_pickle=False).ravel()
        except Exception as e:
            raise DataError(f"parameter 'labels' = {spec!r}: {path} is not a readable .npy file ({e})") from None
        if values.dtype.kind not in "iu":
            raise DataError(f"parameter 'labels' = {spec!r}: {path} holds {values.dtype} values, not integer labels")
        return values.astype(np.int64)
    try:
        lines = [line.strip() for line in path.read_text(encoding="utf-8").splitlines()]
    except (OSError, UnicodeDecodeError) as e:
        raise DataError(f"parameter 'labels' = {spec!r}: cannot read {path} ({e})") from None
    lines = [line.split(",")[0].strip() for line in lines if line and not line.startswith("#")]
    try:
        return np.array([int(v) for v in lines], np.int64)
    except ValueError:
        return np.array(lines, dtype=str)
