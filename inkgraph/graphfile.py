"""Graph files (JSON): the versioned contract other tools rely on.

Top level: ``format_version``, ``nodes`` (``id``, ``type``, ``params``, optional
``editor``), ``links`` (``{"from": "NODE.PORT", "to": "NODE.PORT"}``), ``view``,
``output`` and optional ``settings``, ``title`` (one line) and ``description`` (a
paragraph).  Loading never runs code from the file: node types resolve only through
the registry.

Presets are graph files installed with inkgraph (package ``inkgraph.graphs``); a
bare name (``fig01_in_situ``, with or without ``.json``) that is no file names one,
from any folder (`resolve_graph_path`).  ``inkgraph presets`` lists them by title.
"""
from __future__ import annotations

import difflib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from .errors import DataError, GraphError, Problem
from .fileio import atomic_write
from .graph import FORMAT_VERSION, ID_PATTERN, Graph, Link, NodeSpec, RenderSettings
from .view import View

__all__ = [
    "FORMAT_VERSION",
    "load_graph",
    "save_graph",
    "graph_from_dict",
    "graph_to_dict",
    "graph_schema",
    "dumps",
    "Preset",
    "presets",
    "find_preset",
    "resolve_graph_path",
]

MAX_GRAPH_BYTES = 16 * 1024 * 1024
PRESET_SUFFIX = ".json"
_ENDPOINT = r"^[A-Za-z_][A-Za-z0-9_\-]*\.[A-Za-z_][A-Za-z0-9_]*$"


class _NodeEntry(BaseModel):
    model_config = ConfigDict(extra="forbid")
    id: str = Field(pattern=ID_PATTERN, description="Unique node id; links name it.")
    type: str = Field(description="A registered node type (see `inkgraph nodes`).")
    params: dict[str, Any] = Field(default_factory=dict, description="Parameter values; omitted ones take defaults.")
    editor: dict[str, Any] = Field(default_factory=dict, description="Editor data (position...), ignored when rendering.")


class _LinkEntry(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)
    from_: str = Field(alias="from", pattern=_ENDPOINT, description="Output 'NODE.PORT'.")
    to: str = Field(pattern=_ENDPOINT, description="Input 'NODE.PORT'.")


class GraphFile(BaseModel):
    """The JSON document of an inkgraph graph."""

    model_config = ConfigDict(extra="forbid", title="inkgraph graph")
    format_version: Literal[1] = Field(description="Version of this file format.")
    title: str = Field("", description="One line naming the figure (`inkgraph presets` lists it).")
    description: str = Field("", description="What the figure shows, in a paragraph.")
    nodes: list[_NodeEntry]
    links: list[_LinkEntry] = Field(default_factory=list)
    view: View = Field(default_factory=View)
    output: Optional[str] = Field(None, pattern=_ENDPOINT, description="'NODE.PORT' of the figure.")
    settings: RenderSettings = Field(default_factory=RenderSettings)


def graph_schema() -> dict:
    """The JSON Schema (draft 2020-12) of graph files."""
    schema = GraphFile.model_json_schema(by_alias=True)
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    return schema


def _loc(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def graph_from_dict(doc: Any, source: str = "graph", base_dir: Path | None = None) -> Graph:
    """Build a graph from a parsed JSON document.

    Raises
    ------
    GraphError
        Naming each key at fault (``nodes[2].id``...).
    """
    if not isinstance(doc, dict):
        raise GraphError(Problem(source, f"top level must be a JSON object, not {type(doc).__name__}"))
    version = doc.get("format_version", None)
    if "format_version" not in doc:
        raise GraphError(Problem(source, "missing 'format_version' (this inkgraph reads version 1)"))
    if version != FORMAT_VERSION:
        if isinstance(version, int) and not isinstance(version, bool) and version > FORMAT_VERSION:
            msg = f"format_version {version!r} is newer than this inkgraph reads ({FORMAT_VERSION}); upgrade inkgraph"
        else:
            msg = f"unsupported format_version {version!r} (this inkgraph reads version {FORMAT_VERSION})"
        raise GraphError(Problem(source, msg))
    try:
        f = GraphFile.model_validate(doc)
    except ValidationError as e:
        problems = []
        for err in e.errors():
            loc = _loc(err["loc"])
            where = f"{source}: {loc}" if loc else source
            node_hint = ""
            if len(err["loc"]) >= 2 and err["loc"][0] == "nodes" and isinstance(err["loc"][1], int):
                try:
                    node_hint = f" (node {doc['nodes'][err['loc'][1]].get('id')!r})"
                except Exception:
                    node_hint = ""
            problems.append(Problem(where + node_hint, err["msg"]))
        raise GraphError(problems)
    problems = []
    seen = set()
    for n in f.nodes:
        if n.id in seen:
            problems.append(Problem(f"{source}: node {n.id!r}", "duplicate node id"))
        seen.add(n.id)
    if problems:
        raise GraphError(problems)
    return Graph(
        [NodeSpec(n.id, n.type, dict(n.params), dict(n.editor)) for n in f.nodes],
        [Link.parse(l.from_, l.to) for l in f.links],
        f.view,
        f.output,
        f.settings,
        base_dir,
        f.title,
        f.description,
    )


def graph_to_dict(graph: Graph) -> dict:
    """The JSON document of ``graph`` (params as set, not with defaults filled in)."""
    return graph.to_dict()


def dumps(graph: Graph) -> str:
    return json.dumps(graph_to_dict(graph), indent=2) + "\n"


@dataclass(frozen=True)
class Preset:
    """A preset graph installed with inkgraph (package ``inkgraph.graphs``)."""

    name: str
    path: Path
    title: str
    description: str


def presets() -> list[Preset]:
    """The installed presets, by name.  One that cannot be read as JSON is listed with
    the reason as its title (a broken install shows, rather than hides, it)."""
    from .resources import presets_root

    out = []
    for p in sorted(presets_root().glob("*" + PRESET_SUFFIX)):
        try:
            doc = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            doc = {"title": f"(cannot read {p}: {e})"}
        if not isinstance(doc, dict):
            doc = {"title": f"(not a graph: {p} holds a JSON {type(doc).__name__})"}
        out.append(Preset(p.stem, p, str(doc.get("title") or ""), str(doc.get("description") or "")))
    return out


def _preset_name(text: str) -> str | None:
    """``"fig01_in_situ"`` or ``"fig01_in_situ.json"`` to ``"fig01_in_situ"``; None for
    anything with a folder in it or another extension."""
    p = Path(text)
    if not text or p.parent != Path(".") or p.name in (".", ".."):
        return None
    if p.suffix == PRESET_SUFFIX:
        return p.stem
    return None if p.suffix else p.name


def find_preset(name: str) -> Path | None:
    """The file of the installed preset ``name`` (with or without ``.json``), or None."""
    from .resources import presets_root

    stem = _preset_name(str(name))
    if stem is None:
        return None
    p = presets_root() / (stem + PRESET_SUFFIX)
    return p if p.is_file() else None


def resolve_graph_path(path: str | Path, base_dir: Path | None = None) -> Path:
    """Where the graph ``path`` names: the file itself (relative to ``base_dir``, default
    the working directory) when it exists, else the installed preset of that name when
    ``path`` is a bare name (``fig01_in_situ``, with or without ``.json``), else the
    file as given (reading it then says there is no such file).
    """
    p = Path(path).expanduser()
    candidate = p if p.is_absolute() or base_dir is None else Path(base_dir) / p
    if candidate.exists():
        return candidate
    return find_preset(str(path)) or candidate


def _missing_graph(name: str, text: str) -> DataError:
    stem = _preset_name(text)
    hint = ""
    if stem is not None:
        names = [p.name for p in presets()]
        close = [n for n in names if n.startswith(stem)] or difflib.get_close_matches(stem, names, n=1)
        if close:
            hint = f" (did you mean the preset {close[0]!r}? `inkgraph presets` lists them)"
    return DataError(f"{name}: no such file{hint}")


def load_graph(path: str | Path) -> Graph:
    """Read a graph file, or an installed preset by name (see `resolve_graph_path`).

    Relative data paths in it resolve against its folder (a preset's: the installed
    presets' folder).

    Raises
    ------
    DataError
        The file is missing, unreadable, too large, not UTF-8 or not JSON.
    GraphError
        The JSON is not a valid graph document.
    """
    given = Path(path)
    path = resolve_graph_path(given)
    name = str(given) if path == given.expanduser() else str(path)  # a preset: its file
    if not path.exists():
        raise _missing_graph(name, str(given))
    if path.is_dir():
        raise DataError(f"{name}: is a folder, not a graph file")
    size = path.stat().st_size
    if size > MAX_GRAPH_BYTES:
        raise DataError(f"{name}: {size} bytes is too large for a graph file (limit {MAX_GRAPH_BYTES})")
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise DataError(f"{name}: cannot read: {e.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise DataError(f"{name}: not UTF-8 text (byte 0x{raw[e.start]:02x} at offset {e.start})") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise DataError(f"{name}: line {e.lineno} column {e.colno}: invalid JSON: {e.msg}") from None
    except RecursionError:
        raise DataError(f"{name}: JSON nested too deeply") from None
    try:
        return graph_from_dict(doc, source=name, base_dir=path.resolve().parent)
    except RecursionError:
        raise DataError(f"{name}: JSON nested too deeply") from None


def save_graph(graph: Graph, path: str | Path) -> None:
    """Write ``graph`` atomically: the old file stays until the new one is complete."""
    text = dumps(graph)
    with atomic_write(path, "w") as f:
        f.write(text)
