"""TRX streamlines (``.trx``, a zip file or a folder) through trx-python."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import DataError
from ._common import reason
from ._registry import Reader
from ._streamlines import from_array_sequence, streamlines_data

__all__ = ["TrxReader"]


class TrxReader(Reader):
    name = "TRX"
    kind = "streamlines"
    suffixes = (".trx",)

    def read(self, path: Path):
        try:
            import trx.trx_file_memmap as tmm

            trx = tmm.load(str(path))
            try:
                points, lengths = from_array_sequence(trx.streamlines)
                bundle, names = groups_as_bundles(trx.groups, len(lengths))
            finally:
                trx.close()
        except Exception as e:
            raise DataError(f"{path}: not a readable .trx file ({reason(e)})") from None
        return streamlines_data(path, points, lengths, bundle, names)


def groups_as_bundles(groups, n: int):
    """TRX groups (name to streamline indices) as ``(bundle per streamline, names)``, in
    the file's group order; a streamline in several groups goes to the first, one in none
    to a bundle "ungrouped".  No groups: ``(None, ())`` (one bundle)."""
    if not groups:
        return None, ()
    names = [str(k) for k in groups]
    bundle = np.full(n, -1, np.int32)
    for i, name in reversed(list(enumerate(names))):   # the first group wins
        idx = np.asarray(groups[name], np.int64).ravel()
        bundle[idx[(idx >= 0) & (idx < n)]] = i
    if (bundle < 0).any():
        bundle[bundle < 0] = len(names)
        names.append("ungrouped")
    return bundle, tuple(names)
