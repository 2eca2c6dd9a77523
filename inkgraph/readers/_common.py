"""What every reader shares: the process-wide read cache, file checks, the reason of
a failure, and nibabel's console messages turned into warnings."""
from __future__ import annotations

import logging
import threading
import warnings
from collections import OrderedDict
from contextlib import contextmanager
from pathlib import Path

from ..errors import DataError, DataWarning

#: Reads, keyed by ``(kind, file_token(path), options...)``: validating a graph and then
#: rendering it reads each file once.  At most `_CACHE_SIZE` values, least recently used out.
_CACHE: "OrderedDict[tuple, object]" = OrderedDict()
_CACHE_SIZE = 8
_CACHE_LOCK = threading.Lock()


def file_token(path: Path) -> tuple:
    """``(path, size, mtime_ns)``: changes whenever the file does."""
    try:
        st = Path(path).stat()
    except OSError:
        return (str(path), None, None)
    return (str(path), st.st_size, st.st_mtime_ns)


def cached(key: tuple, load):
    """``load()``, once per ``key`` while it stays among the last `_CACHE_SIZE` reads."""
    with _CACHE_LOCK:
        if key in _CACHE:
            _CACHE.move_to_end(key)
            return _CACHE[key]
    value = load()
    with _CACHE_LOCK:
        _CACHE[key] = value
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    return value


def require_file(path: Path) -> None:
    """Raise `DataError` unless ``path`` is an existing file (a .trx may be a folder)."""
    if not path.exists():
        raise DataError(f"{path}: no such file")
    if path.is_dir() and not path.name.lower().endswith(".trx"):
        raise DataError(f"{path}: is a folder, not a data file")


def reason(e: BaseException) -> str:
    """The first line of an exception's message (at most 200 characters)."""
    msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
    return msg[:200]


# nibabel reports header fixes ("pixdim[1,2,3] should be non-zero; setting 0 dims to 1")
# through a logger that prints to the console.  While a reader runs, this thread's
# messages are collected instead: dropped when the read fails (the error says what is
# wrong, in one line), a DataWarning naming the file when it succeeds.
_LOCAL = threading.local()


class _NibabelLogRouter(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        sink = getattr(_LOCAL, "sink", None)
        if sink is None:
            return True
        sink.append(record.getMessage())
        return False


_ROUTER = _NibabelLogRouter()


@contextmanager
def nibabel_messages(path: Path):
    """Collect what nibabel logs while reading ``path``; warn with it if the read succeeds."""
    import nibabel.imageglobals

    logger = nibabel.imageglobals.logger
    if _ROUTER not in logger.filters:
        logger.addFilter(_ROUTER)
    outer = getattr(_LOCAL, "sink", None)
    _LOCAL.sink = []
    try:
        yield
    except BaseException:
        _LOCAL.sink = outer
        raise
    messages, _LOCAL.sink = _LOCAL.sink, outer
    for m in dict.fromkeys(messages):
        warnings.warn(f"{path}: {m}", DataWarning, stacklevel=4)
