"""Where installed resources live: shaders, preset graphs and bundled data.

``builtin:`` paths in graph files name files of the bundled dataset
(``builtin:icbm152_2009a/t1.nii.gz``).
"""
from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from .errors import DataError

__all__ = ["BUILTIN_PREFIX", "data_root", "shader_root", "presets_root", "resolve_path"]

BUILTIN_PREFIX = "builtin:"


def _package_dir(package: str) -> Path:
    return Path(str(files(package)))


def data_root() -> Path:
    """Folder of the bundled dataset (package ``inkgraph.data``)."""
    return _package_dir("inkgraph.data")


def shader_root() -> Path:
    """Folder of the built-in GLSL files (package ``inkgraph.shaders``)."""
    return _package_dir("inkgraph.shaders")


def presets_root() -> Path:
    """Folder of the preset graphs (package ``inkgraph.graphs``)."""
    return _package_dir("inkgraph.graphs")


def resolve_path(path: str, base_dir: Path | None) -> Path:
    """Turn a path from a graph file into a filesystem path.

    ``builtin:REL`` resolves into the bundled dataset; a relative path against the
    graph file's folder (or the working directory for a graph not read from a file);
    ``~`` expands.
    """
    if path.startswith(BUILTIN_PREFIX):
        rel = path[len(BUILTIN_PREFIX):].lstrip("/")
        root = data_root().resolve()
        p = (root / rel).resolve()
        if root not in p.parents and p != root:
            raise DataError(f"{path!r}: builtin paths must stay inside the bundled data")
        return p
    p = Path(path).expanduser()
    if not p.is_absolute():
        p = (base_dir or Path.cwd()) / p
    return p
