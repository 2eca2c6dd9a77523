"""TRX streamlines (``.trx``, a zip file or a folder) through trx-python."""
from __future__ import annotations

from pathlib import Path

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
            finally:
                trx.close()
        except Exception as e:
            raise DataError(f"{path}: not a readable .trx file ({reason(e)})") from None
        return streamlines_data(path, points, lengths)
