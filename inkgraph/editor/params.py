"""Which widget edits which parameter: read from a node's pydantic ``Params`` model.

Window-free, so the choice of widget (slider within ``ge``/``le``, combo for a
``Literal``, colour picker for an RGB ``Vec3``...) is tested without Dear PyGui.
"""
from __future__ import annotations

import json
import types
import typing
from dataclasses import dataclass, field
from typing import Any, Literal, Union

import annotated_types as at
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from ..readers import STREAMLINE_SUFFIXES, SURFACE_SUFFIXES, VOLUME_SUFFIXES

__all__ = ["WidgetSpec", "widget_specs", "widget_spec", "parse_text_value", "format_text_value", "FILE_KINDS", "COLOR_NAMES"]

#: Parameter names of an RGB ``Vec3`` that get a colour picker.
COLOR_NAMES = ("paper", "ink", "color", "colour")

#: File-dialog extensions per ``json_schema_extra={"file_kinds": ...}``.
FILE_KINDS: dict[str, tuple[str, ...]] = {
    "volume": VOLUME_SUFFIXES,
    "streamlines": STREAMLINE_SUFFIXES,
    "surface": SURFACE_SUFFIXES + (".nii", ".nii.gz", ".mgz"),
}

_VEC3 = tuple[float, float, float]


@dataclass
class WidgetSpec:
    """How one parameter is edited.

    Attributes
    ----------
    name : str
    kind : str
        ``slider_float``, ``input_float``, ``slider_int``, ``input_int``, ``checkbox``,
        ``combo``, ``color``, ``vec3``, ``vec3_list``, ``planes`` (a list of models with a
        ``point`` and a ``normal``), ``path``, ``text`` or ``json``
        (a text field holding a JSON value; empty means ``None`` when allowed).
    lo, hi : float or None
        The model's bounds (``ge``/``gt`` and ``le``/``lt``).
    choices : list
        For ``combo``.
    extensions : tuple of str
        For ``path``: the file dialog's filters.
    min_len, max_len : int or None
        For ``vec3_list`` and ``planes``.
    optional : bool
        ``None`` is a valid value.
    default : Any
        The default as JSON.
    description : str
    """

    name: str
    kind: str
    lo: float | None = None
    hi: float | None = None
    choices: list = field(default_factory=list)
    extensions: tuple[str, ...] = ()
    min_len: int | None = None
    max_len: int | None = None
    optional: bool = False
    default: Any = None
    description: str = ""


def _strip_optional(tp) -> tuple[Any, bool]:
    origin = typing.get_origin(tp)
    if origin in (Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(args) < len(typing.get_args(tp)):
            return args[0], True
    return tp, False


def _bounds(info: FieldInfo) -> tuple[float | None, float | None, int | None, int | None]:
    lo = hi = min_len = max_len = None
    for m in info.metadata:
        if isinstance(m, (at.Ge, at.Gt)):
            lo = float(getattr(m, "ge", getattr(m, "gt", None)))
        elif isinstance(m, (at.Le, at.Lt)):
            hi = float(getattr(m, "le", getattr(m, "lt", None)))
        elif isinstance(m, at.MinLen):
            min_len = m.min_length
        elif isinstance(m, at.MaxLen):
            max_len = m.max_length
        elif isinstance(m, at.Interval):
            lo = m.ge if m.ge is not None else m.gt
            hi = m.le if m.le is not None else m.lt
    return lo, hi, min_len, max_len


def _default(info: FieldInfo) -> Any:
    value = info.get_default(call_default_factory=True)
    try:
        return json.loads(json.dumps(value))
    except TypeError:
        return None


def _is_plane_model(tp) -> bool:
    """A pydantic model of a plane: a ``point`` and a ``normal``, each a ``Vec3``."""
    if not (isinstance(tp, type) and issubclass(tp, BaseModel)):
        return False
    fields = tp.model_fields
    return set(fields) == {"point", "normal"} and all(fields[f].annotation == _VEC3 for f in fields)


def widget_spec(name: str, info: FieldInfo) -> WidgetSpec:
    """The widget for one field of a ``Params`` model."""
    tp, optional = _strip_optional(info.annotation)
    lo, hi, min_len, max_len = _bounds(info)
    extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
    spec = WidgetSpec(name, "json", lo, hi, optional=optional, default=_default(info), description=info.description or "",
                      min_len=min_len, max_len=max_len)
    origin = typing.get_origin(tp)
    if optional:
        return spec  # a number that may be left unset: a text field, empty = none
    if tp is bool:
        spec.kind = "checkbox"
    elif tp is float:
        spec.kind = "slider_float" if lo is not None and hi is not None else "input_float"
    elif tp is int:
        spec.kind = "slider_int" if lo is not None and hi is not None else "input_int"
    elif origin is Literal:
        spec.kind = "combo"
        spec.choices = list(typing.get_args(tp))
    elif tp is str:
        if extra.get("format") == "path":
            spec.kind = "path"
            spec.extensions = FILE_KINDS.get(extra.get("file_kinds", ""), ())
        else:
            spec.kind = "text"
    elif tp == _VEC3:
        spec.kind = "color" if name.lower() in COLOR_NAMES or name.lower().endswith(("_color", "_colour")) else "vec3"
    elif origin is list and typing.get_args(tp) and typing.get_args(tp)[0] == _VEC3:
        spec.kind = "vec3_list"
    elif origin is list and typing.get_args(tp) and _is_plane_model(typing.get_args(tp)[0]):
        spec.kind = "planes"
    return spec


def widget_specs(params: type[BaseModel]) -> list[WidgetSpec]:
    """One :class:`WidgetSpec` per field of ``params``, in declaration order."""
    return [widget_spec(n, f) for n, f in params.model_fields.items()]


def parse_text_value(text: str, optional: bool = True) -> Any:
    """The value typed into a ``json`` field: JSON where it parses, else the text.

    An empty field is ``None`` (for optional parameters).
    """
    text = text.strip()
    if not text and optional:
        return None
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def format_text_value(value: Any) -> str:
    """The text a ``json`` field shows for ``value`` (``None`` shows empty)."""
    if value is None:
        return ""
    return json.dumps(value)
