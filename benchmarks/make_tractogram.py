"""A large tractogram for scale tests: the bundled streamlines replicated with jitter.

    python benchmarks/make_tractogram.py N OUT.trx [--seed 0] [--shift 1.5] [--noise 0.15]

Copy 0 is the bundled file itself (750 streamlines); every further copy moves each
streamline by a random offset (normal, ``shift`` mm per axis) and each point by a
little more (normal, ``noise`` mm), so the bundles thicken instead of overlapping
exactly.  Copy ``k`` draws from its own generator seeded with ``(seed, k)``, so a
file of N streamlines is the first N of any larger one with the same seed.  The
last copy is cut to reach exactly N.  Written as TRX with trx-python (float16
positions, TRX's own default: 1/16 mm or better inside a brain), streaming copy by
copy into the file's memory map, so 1 000 000 streamlines need little memory.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

SOURCE = "builtin:bundles/all_bundles.trx"


def _copy_points(points: np.ndarray, lengths: np.ndarray, k: int, seed: int, shift: float, noise: float) -> np.ndarray:
    """Points of copy ``k``: float32 ``(P, 3)``; copy 0 is unchanged."""
    if k == 0:
        return points
    rng = np.random.default_rng([seed, k])
    offsets = rng.normal(0.0, shift, size=(len(lengths), 3)).astype(np.float32)
    moved = points + np.repeat(offsets, lengths, axis=0)
    moved += rng.normal(0.0, noise, size=points.shape).astype(np.float32)
    return moved


def make_tractogram(
    n: int,
    out: str | Path,
    *,
    seed: int = 0,
    shift: float = 1.5,
    noise: float = 0.15,
    source: str = SOURCE,
) -> Path:
    """Write ``n`` streamlines, the ``source`` file's replicated with jitter, to ``out`` (.trx).

    Parameters
    ----------
    n : int
        Number of streamlines, at least 1.
    out : path
        Output file, ending in ``.trx``.
    seed : int
        Seed of the jitter; the same seed gives the same file.
    shift, noise : float
        Standard deviations (mm) of each streamline's offset and of each point's.
    source : str
        Streamlines to replicate (a path or ``builtin:``).

    Returns
    -------
    Path
        ``out``.
    """
    import trx.trx_file_memmap as tmm

    from inkgraph.errors import DataError, ParamError
    from inkgraph.readers import read_streamlines
    from inkgraph.resources import resolve_path

    if n < 1:
        raise ParamError(f"N {n!r}: must be at least 1")
    out = Path(out)
    if out.suffix.lower() != ".trx":
        raise ParamError(f"{out}: the output must end in .trx")
    src = read_streamlines(resolve_path(source, None))
    if src.n_streamlines == 0:
        raise DataError(f"{source}: holds no streamlines")
    # points in streamline order, whatever the source's layout
    order = np.concatenate([np.arange(o, o + m) for o, m in zip(src.offsets, src.lengths)])
    points = np.ascontiguousarray(src.points[order], np.float32)
    lengths = src.lengths.astype(np.int64)
    per = len(lengths)
    copies, rest = divmod(n, per)
    n_vertices = copies * int(lengths.sum()) + int(lengths[:rest].sum())

    header = tmm.load(str(resolve_path(source, None))).header if str(source).endswith(".trx") else None
    trx = tmm.TrxFile(nb_vertices=n_vertices, nb_streamlines=n)
    if header is not None:
        trx.header["VOXEL_TO_RASMM"] = header["VOXEL_TO_RASMM"]
        trx.header["DIMENSIONS"] = header["DIMENSIONS"]
    data, offs, lens = trx.streamlines._data, trx.streamlines._offsets, trx.streamlines._lengths
    first = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    s = v = 0
    for k in range(copies + (1 if rest else 0)):
        m = per if k < copies else rest
        pts = _copy_points(points, lengths, k, seed, shift, noise)
        nv = int(lengths[:m].sum())
        data[v : v + nv] = pts[:nv]
        offs[s : s + m] = first[:m] + v
        lens[s : s + m] = lengths[:m]
        s += m
        v += nv
    out.parent.mkdir(parents=True, exist_ok=True)
    tmm.save(trx, str(out))
    trx.close()
    return out


def main(argv: list[str]) -> int:
    from _common import arg

    args = [a for i, a in enumerate(argv) if not a.startswith("--") and (i == 0 or not argv[i - 1].startswith("--"))]
    if len(args) != 2:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    from inkgraph.errors import InkgraphError

    try:
        n = int(args[0])
    except ValueError:
        print(f"error: N {args[0]!r}: expected a whole number of streamlines", file=sys.stderr)
        return 2
    try:
        make_tractogram(n, args[1], seed=arg("seed", 0), shift=arg("shift", 1.5), noise=arg("noise", 0.15))
    except InkgraphError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    sys.exit(main(sys.argv[1:]))
