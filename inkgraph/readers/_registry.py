"""Which reader reads a file: by its name's suffix, else by sniffing its first bytes.

A reader declares its kind (``volume``, ``streamlines`` or ``surface``), the suffixes it
claims and, optionally, how to recognise its content.  The built-in readers are
registered here; other packages add theirs under the ``inkgraph.readers`` entry-point
group (an entry names a `Reader` subclass, an instance, or a module whose ``__all__``
lists them).  A second reader of one name is refused.
"""
from __future__ import annotations

import abc
import gzip
import importlib
import inspect
import threading
import warnings
from importlib.metadata import entry_points
from pathlib import Path
from types import ModuleType
from typing import Any, ClassVar, Iterable

from ..errors import DataError, InkgraphError, InkgraphWarning

__all__ = ["Reader", "ReaderRegistry", "WrongKindError", "default_readers", "KINDS", "ENTRY_POINT_GROUP"]

ENTRY_POINT_GROUP = "inkgraph.readers"

#: What a reader of each kind returns.
KINDS = {
    "volume": "a VolumeData",
    "streamlines": "a StreamlinesData",
    "surface": "(vertices (N, 3) float64 mm, faces (M, 3) int64)",
}
_KIND_WORDS = {"volume": "a volume", "streamlines": "streamlines", "surface": "a surface"}

# the built-in readers, one module each
_BUILTIN = ("nifti", "mgh", "trk", "tck", "trx", "gifti", "freesurfer", "vtk")

# enough of a file's start to recognise every built-in format (NIfTI-1's magic is at 344)
_SNIFF_BYTES = 512


class Reader(abc.ABC):
    """Base of a file reader: one format, one kind of data.

    Class attributes
    ----------------
    name : str
        The format's name in messages (``"NIfTI"``, ``"GIFTI"``...); unique.
    kind : str
        ``"volume"``, ``"streamlines"`` or ``"surface"`` (see `KINDS` for what `read`
        returns).
    suffixes : tuple of str
        Lower-case name endings claimed (``".nii.gz"``); may be empty for formats
        recognised by content only (FreeSurfer's ``lh.pial``).
    """

    name: ClassVar[str] = ""
    kind: ClassVar[str] = ""
    suffixes: ClassVar[tuple[str, ...]] = ()

    def sniff(self, head: bytes) -> bool:
        """Whether a file starting with ``head`` (at most 512 bytes, un-gzipped) is of
        this format.  Consulted only for a name no reader's suffix claims."""
        return False

    @abc.abstractmethod
    def read(self, path: Path, **options: Any) -> Any:
        """The file's data, of the type `KINDS` names for ``kind``."""


class WrongKindError(DataError):
    """A file of one kind given where another is read (a surface to a volume source).

    Attributes
    ----------
    kind : str
        The kind the file holds.
    """

    def __init__(self, message: str, kind: str):
        super().__init__(message)
        self.kind = kind


class ReaderRegistry:
    """Readers by name; finds the one for a path and a kind."""

    def __init__(self) -> None:
        self._readers: dict[str, Reader] = {}
        self._origin: dict[str, str] = {}
        self._lock = threading.Lock()

    def register(self, reader: Reader | type[Reader], origin: str = "") -> Reader:
        """Add a reader (a class is instantiated).

        Raises
        ------
        InkgraphError
            When the name is taken, the kind unknown or a suffix not lower-case with a dot.
        """
        if isinstance(reader, type) and issubclass(reader, Reader):
            if inspect.isabstract(reader):
                raise InkgraphError(f"readers: {reader.__name__} from {origin or reader.__module__!r} defines no read method")
            reader = reader()
        if not isinstance(reader, Reader):
            raise InkgraphError(f"readers: {reader!r} is not a Reader")
        where = f"reader {reader.name!r} from {origin or type(reader).__module__!r}"
        if not reader.name:
            raise InkgraphError(f"readers: {type(reader).__name__} has no name")
        if reader.kind not in KINDS:
            raise InkgraphError(f"readers: {where}: unknown kind {reader.kind!r} (kinds: {', '.join(KINDS)})")
        for s in reader.suffixes:
            if not (s.startswith(".") and s == s.lower()):
                raise InkgraphError(f"readers: {where}: suffix {s!r} must be lower case and start with '.'")
        existing = self._readers.get(reader.name)
        if existing is not None:
            if type(existing) is type(reader):
                return existing
            raise InkgraphError(f"readers: {where} is already registered by {self._origin[reader.name]!r}")
        self._readers[reader.name] = reader
        self._origin[reader.name] = origin or type(reader).__module__
        return reader

    def register_from(self, obj: object, origin: str = "") -> None:
        """Register a reader, a reader class, an iterable of them, or a module's ``__all__``."""
        if isinstance(obj, ModuleType):
            for n in getattr(obj, "__all__", [n for n in dir(obj) if not n.startswith("_")]):
                value = getattr(obj, n)
                if isinstance(value, Reader) or (isinstance(value, type) and issubclass(value, Reader) and not inspect.isabstract(value)):
                    self.register(value, origin)
        elif isinstance(obj, (Reader, type)):
            self.register(obj, origin)
        elif isinstance(obj, Iterable):
            for r in obj:
                self.register(r, origin)
        else:
            raise InkgraphError(f"readers: entry point {origin!r} gave {obj!r}, not a reader or module")

    def load_entry_points(self) -> None:
        """Register the readers installed packages declare; a broken one warns."""
        for ep in entry_points(group=ENTRY_POINT_GROUP):
            try:
                self.register_from(ep.load(), origin=f"{ep.name} = {ep.value}")
            except InkgraphError:
                raise
            except Exception as e:  # a broken plugin must not take the tool down
                warnings.warn(f"reader plugin {ep.name!r} ({ep.value}) failed to load: {e}", InkgraphWarning)

    def readers(self, kind: str | None = None) -> list[Reader]:
        """The registered readers (of ``kind``), in registration order."""
        return [r for r in self._readers.values() if kind is None or r.kind == kind]

    def suffixes(self, kind: str) -> tuple[str, ...]:
        """Every suffix the readers of ``kind`` claim, in registration order."""
        return tuple(dict.fromkeys(s for r in self.readers(kind) for s in r.suffixes))

    def by_suffix(self, path: Path) -> list[Reader]:
        """The readers whose longest matching suffix is the longest of all (any kind)."""
        name = Path(path).name.lower()
        best, found = 0, []
        for r in self._readers.values():
            n = max((len(s) for s in r.suffixes if name.endswith(s)), default=0)
            if n > best:
                best, found = n, [r]
            elif n == best and n:
                found.append(r)
        return found

    def find(self, path: Path, kind: str) -> Reader:
        """The reader of ``kind`` for ``path`` (an existing file).

        Raises
        ------
        WrongKindError
            The file is of a format that holds another kind of data.
        DataError
            No reader recognises it.
        """
        path = Path(path)
        candidates = self.by_suffix(path)
        if not candidates and path.is_file():
            head = _head(path)
            candidates = [r for r in self._readers.values() if head and r.sniff(head)]
        for r in candidates:
            if r.kind == kind:
                return r
        if candidates:
            other = candidates[0]
            raise WrongKindError(f"{path}: is {_KIND_WORDS[other.kind]} file ({other.name}), not {_KIND_WORDS[kind]}", other.kind)
        suffix = _suffix_of(path)
        readers = self.readers(kind)
        choices = list(dict.fromkeys(s for r in readers for s in r.suffixes))
        choices += [f"{r.name} files" for r in readers if not r.suffixes]
        what = {"volume": "volume", "streamlines": "streamline", "surface": "surface"}[kind]
        raise DataError(f"{path}: unsupported {what} format {suffix!r} (use {_or(choices)})")


def _or(items: list[str]) -> str:
    """``"a, b or c"``."""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " or " + items[-1]


def _suffix_of(path: Path) -> str:
    name = path.name.lower()
    if name.endswith(".gz"):
        return "".join(Path(name).suffixes[-2:])
    return path.suffix.lower()


def _head(path: Path) -> bytes:
    try:
        with open(path, "rb") as f:
            head = f.read(_SNIFF_BYTES)
        if head[:2] == b"\x1f\x8b":
            with gzip.open(path, "rb") as f:
                head = f.read(_SNIFF_BYTES)
        return head
    except (OSError, EOFError):
        return b""


_DEFAULT: ReaderRegistry | None = None
_BUILDING: ReaderRegistry | None = None
_DEFAULT_LOCK = threading.RLock()


def default_readers() -> ReaderRegistry:
    """The process-wide reader registry: the built-in readers, then entry-point plugins."""
    global _DEFAULT, _BUILDING
    with _DEFAULT_LOCK:
        if _DEFAULT is not None:
            return _DEFAULT
        if _BUILDING is not None:   # a plugin module asking for the registry while it loads
            return _BUILDING
        reg = _BUILDING = ReaderRegistry()
        try:
            for module in _BUILTIN:
                reg.register_from(importlib.import_module(f"{__package__}.{module}"), origin="inkgraph")
            reg.load_entry_points()
            _DEFAULT = reg
        finally:
            _BUILDING = None
    return _DEFAULT
