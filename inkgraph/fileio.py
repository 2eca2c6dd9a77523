"""Atomic file writing: a temporary file beside the target, fsync, then rename.

A failed or killed write leaves either the old file or the complete new one.
"""
from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from .errors import DataError

__all__ = ["atomic_write", "check_writable"]


def check_writable(path: Path) -> None:
    """Fail early, before any work, when ``path``'s folder does not exist or is a file."""
    parent = Path(path).resolve().parent
    if not parent.is_dir():
        raise DataError(f"{str(path)!r}: folder {str(parent)!r} does not exist")
    if Path(path).is_dir():
        raise DataError(f"{str(path)!r} is a folder, not a file")
    if not os.access(parent, os.W_OK):
        raise DataError(f"{str(path)!r}: folder {str(parent)!r} is not writable")


@contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "wb") -> Iterator:
    """Open a temporary file for writing that replaces ``path`` only when complete.

    Yields
    ------
    file object
        Write to it; on normal exit it is flushed, synced and renamed onto ``path``.
        On an exception the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    check_writable(path)
    fd, tmp = tempfile.mkstemp(dir=path.resolve().parent, prefix=f".{path.name}.", suffix=".part")
    try:
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        if path.exists():
            try:
                os.chmod(tmp, path.stat().st_mode & 0o777)
            except OSError:
                pass
        else:
            os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
