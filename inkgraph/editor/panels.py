"""Parameter panels: the widgets inside each node, made from its ``Params`` model
(:mod:`.params` chooses them), and what a change of one does to the model.

Cutting planes get widgets of their own: one row per plane with its axis
(``x``, ``y``, ``z`` or ``free``), where it crosses that axis in mm, *flip* (cut
the other side), *x* (remove) and a marker choosing the plane that a Shift+drag
in the preview moves; a free plane shows its point and normal; *+ plane* adds one.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import dearpygui.dearpygui as dpg

from . import planes as pl
from .params import WidgetSpec, format_text_value, parse_text_value

if TYPE_CHECKING:
    from .app import EditorApp

__all__ = ["ParamPanels", "clean_float"]

NODE_W = 100
_FREE = "free"


def clean_float(v: float) -> float:
    """A widget's float32 value as the shortest float that reads back the same (7.3, not 7.300000190734863)."""
    return float(str(np.float32(v)))


class ParamPanels:
    """Every parameter widget of every node, and their callbacks.

    Attributes
    ----------
    widgets : dict
        ``(node, param)`` to ``(tag, WidgetSpec)``; for a plane list the tag is a list
        of per-plane dicts of tags.
    drag_plane : (str, str, int) or None
        The plane a Shift+drag in the preview moves, ``(node, param, index)``, when the
        user picked one.
    """

    def __init__(self, app: "EditorApp"):
        self.app = app
        self.model = app.model
        self.widgets: dict[tuple[str, str], tuple[Any, WidgetSpec]] = {}
        self.drag_plane: tuple[str, str, int] | None = None
        self._groups: dict[tuple[str, str], int] = {}  # list-valued params: the group holding their rows
        self._plane_shape: dict[tuple[str, str], tuple] = {}  # what the plane rows show (rebuilt when it changes)
        self._free: set[tuple[str, str, int]] = set()  # axis planes the user chose to edit as free
        self._file_dialogs: dict[tuple, int] = {}
        self._path_target: tuple[str, str] | None = None

    # ------------------------------------------------------------ building
    def add_widget(self, nid: str, ws: WidgetSpec) -> None:
        """The widget of one parameter, inside the node's attribute being built."""
        value = self.model.param_value(nid, ws.name)
        ud = (nid, ws.name, ws)
        kw = dict(label=ws.name, width=NODE_W, user_data=ud, callback=self._on_param)
        tag: Any
        if ws.kind == "slider_float":
            wide = ws.hi - ws.lo > 100
            fmt = "%.3g" if wide else "%.3f"
            if wide:
                tag = dpg.add_drag_float(default_value=float(value), min_value=ws.lo, max_value=ws.hi, speed=(ws.hi - ws.lo) / 4000,
                                         format=fmt, clamped=True, **kw)
            else:
                tag = dpg.add_slider_float(default_value=float(value), min_value=ws.lo, max_value=ws.hi, format=fmt, **kw)
        elif ws.kind == "input_float":
            tag = dpg.add_input_float(default_value=float(value), format="%.4g", step=0, on_enter=True, **kw)
        elif ws.kind == "slider_int":
            tag = dpg.add_slider_int(default_value=int(value), min_value=int(ws.lo), max_value=int(ws.hi), **kw)
        elif ws.kind == "input_int":
            tag = dpg.add_input_int(default_value=int(value), on_enter=True, **kw)
        elif ws.kind == "checkbox":
            kw.pop("width")
            tag = dpg.add_checkbox(default_value=bool(value), **kw)
        elif ws.kind == "combo":
            tag = dpg.add_combo([str(c) for c in ws.choices], default_value=str(value), **kw)
        elif ws.kind == "color":
            tag = dpg.add_color_edit([int(round(c * 255)) for c in value] + [255], no_alpha=True, no_inputs=True,
                                     display_type=dpg.mvColorEdit_float, **kw)
        elif ws.kind == "vec3":
            tag = dpg.add_input_floatx(default_value=[float(c) for c in value], size=3, format="%.3g", on_enter=True, **kw)
        elif ws.kind in ("vec3_list", "planes"):
            tag = []
            with dpg.group() as grp:
                self._groups[(nid, ws.name)] = grp
                self.widgets[(nid, ws.name)] = (tag, ws)
                (self._fill_vec_list if ws.kind == "vec3_list" else self._fill_planes)(nid, ws, value)
            return
        elif ws.kind == "path":
            with dpg.group(horizontal=True):
                tag = dpg.add_input_text(default_value=str(value), on_enter=True, label="", width=NODE_W - 26, user_data=ud, callback=self._on_param)
                dpg.add_button(label="...", width=22, callback=lambda: self._path_dialog(nid, ws.name, ws))
                dpg.add_text(ws.name)
            self.app.text_widgets.add(tag)
        else:  # text and json
            tag = dpg.add_input_text(default_value=format_text_value(value) if ws.kind == "json" else str(value), on_enter=True,
                                     hint="none" if ws.optional else "", **kw)
            self.app.text_widgets.add(tag)
        self.widgets[(nid, ws.name)] = (tag, ws)
        self._tooltip(tag, ws)

    def _tooltip(self, tag, ws: WidgetSpec) -> None:
        rng = ""
        if ws.lo is not None or ws.hi is not None:
            rng = f"\nrange: {ws.lo if ws.lo is not None else '-inf'} .. {ws.hi if ws.hi is not None else 'inf'}"
        with dpg.tooltip(tag):
            dpg.add_text(f"{ws.name}: {ws.description}{rng}\ndefault: {format_text_value(ws.default) or 'none'}"
                         + ("\nCtrl+click to type a value" if ws.kind.startswith("slider") else ""), wrap=320)

    def _fill_vec_list(self, nid, ws, value) -> None:
        grp = self._groups[(nid, ws.name)]
        tags = self.widgets[(nid, ws.name)][0]
        tags.clear()
        for i, v in enumerate(value):
            with dpg.group(horizontal=True, parent=grp):
                t = dpg.add_input_floatx(default_value=[float(c) for c in v], size=3, width=NODE_W - 26, format="%.3g", on_enter=True,
                                         label="", user_data=(nid, ws.name, ws, i), callback=self._on_param)
                tags.append(t)
                dpg.add_button(label="x", width=20, user_data=(nid, ws.name, ws, "del", i), callback=self._on_vec_list,
                               enabled=len(value) > (ws.min_len or 0))
                if i == 0:
                    dpg.add_text(ws.name)
                    self._tooltip(dpg.last_item(), ws)
        if ws.max_len is None or len(value) < ws.max_len:
            dpg.add_button(label=f"+ {ws.name[:-1] if ws.name.endswith('s') else ws.name}", parent=grp,
                           user_data=(nid, ws.name, ws, "add", -1), callback=self._on_vec_list)

    # -------------------------------------------------------------- planes
    def _plane_rows_shape(self, nid: str, name: str, value: list) -> tuple:
        axes = tuple(_FREE if (nid, name, i) in self._free else (pl.plane_axis(p)[0] or _FREE) for i, p in enumerate(value))
        target = self.plane_target()
        return axes, target if target and target[:2] == (nid, name) else None

    def _fill_planes(self, nid: str, ws: WidgetSpec, value: list) -> None:
        grp = self._groups[(nid, ws.name)]
        rows = self.widgets[(nid, ws.name)][0]
        rows.clear()
        shape = self._plane_rows_shape(nid, ws.name, value)
        self._plane_shape[(nid, ws.name)] = shape
        axes, target = shape
        glyphs = self.app.glyphs
        for i, plane in enumerate(value):
            row: dict[str, int] = {}
            ud = lambda op: (nid, ws.name, ws, op, i)  # noqa: E731
            with dpg.group(horizontal=True, parent=grp):
                mark = ("●" if glyphs else "*") if target and target[2] == i else ("○" if glyphs else "-")
                row["pick"] = dpg.add_button(label=f"{mark}{i + 1}", width=24, user_data=ud("pick"), callback=self._on_plane)
                with dpg.tooltip(row["pick"]):
                    dpg.add_text("Shift+drag the figure to move this plane along its normal", wrap=260)
                row["axis"] = dpg.add_combo([*pl.AXES, _FREE], default_value=axes[i], width=36, no_arrow_button=True,
                                            user_data=ud("axis"), callback=self._on_plane)
                if axes[i] != _FREE:
                    row["offset"] = dpg.add_drag_float(default_value=pl.axis_offset(plane), speed=0.25, width=62, format="%.1f mm",
                                                       user_data=ud("offset"), callback=self._on_plane)
                    with dpg.tooltip(row["offset"]):
                        dpg.add_text(f"where the plane crosses the {axes[i]} axis (world mm); drag, or Ctrl+click to type", wrap=260)
                _, sign = pl.plane_axis(plane)
                row["flip"] = dpg.add_button(label="flip", width=28, user_data=ud("flip"), callback=self._on_plane)
                with dpg.tooltip(row["flip"]):
                    dpg.add_text(f"{pl.describe(plane)}: flip cuts away the other side", wrap=260)
                row["remove"] = dpg.add_button(label="x", width=18, user_data=ud("remove"), callback=self._on_plane,
                                               enabled=len(value) > (ws.min_len or 0))
            if axes[i] == _FREE:
                for field in ("point", "normal"):
                    with dpg.group(horizontal=True, parent=grp):
                        row[field] = dpg.add_input_floatx(default_value=[float(c) for c in plane[field]], size=3, width=NODE_W + 36,
                                                          format="%.3g", on_enter=True, label="", user_data=ud(field),
                                                          callback=self._on_plane)
                        dpg.add_text(field)
            rows.append(row)
        with dpg.group(horizontal=True, parent=grp):
            if ws.max_len is None or len(value) < ws.max_len:
                dpg.add_button(label="+ plane", user_data=(nid, ws.name, ws, "add", -1), callback=self._on_plane)
            t = dpg.add_text(ws.name)
            self._tooltip(t, ws)

    def plane_target(self) -> tuple[str, str, int] | None:
        """The plane a Shift+drag in the preview moves: the one picked, else the first
        plane of the first node with a plane list."""
        g = self.model.graph
        if self.drag_plane is not None:
            nid, name, i = self.drag_plane
            if nid in g.nodes and i < len(self.model.param_value(nid, name)):
                return self.drag_plane
        for (nid, name), (_, ws) in self.widgets.items():
            if ws.kind == "planes" and nid in g.nodes and self.model.param_value(nid, name):
                return nid, name, 0
        return None

    def _on_plane(self, sender, app_data, user_data) -> None:
        nid, name, ws, op, i = user_data
        value = [dict(point=list(p["point"]), normal=list(p["normal"])) for p in self.model.param_value(nid, name)]
        coalesce = False
        if op == "pick":
            self.drag_plane = (nid, name, i)
            self.app.status(f"Shift+drag the figure to move plane {i + 1} of {nid!r} ({pl.describe(value[i])})")
            self.refresh(nid, name, force=True)
            return
        if op == "add":
            c = self.app.preview.scene_center()
            value.append(pl.new_plane(value, c if c is not None else (0.0, 0.0, 0.0)))
        elif op == "remove":
            del value[i]
            self._free = {(n, m, j - (j > i)) for n, m, j in self._free if (n, m) != (nid, name) or j != i}
            if self.drag_plane and self.drag_plane[:2] == (nid, name) and self.drag_plane[2] >= i:
                self.drag_plane = None if self.drag_plane[2] == i else (nid, name, self.drag_plane[2] - 1)
        elif op == "flip":
            value[i] = pl.flip(value[i])
        elif op == "axis":
            if app_data == _FREE:
                self._free.add((nid, name, i))
                self.refresh(nid, name, force=True)
                return
            self._free.discard((nid, name, i))
            value[i] = pl.set_axis(value[i], app_data)
        elif op == "offset":
            value[i] = pl.set_axis_offset(value[i], clean_float(app_data))
            coalesce = True
        elif op in ("point", "normal"):
            value[i][op] = [clean_float(c) for c in list(app_data)[:3]]
            coalesce = True
        self.app.set_param(nid, name, value, coalesce=coalesce)
        if op in ("add", "remove", "axis"):
            self.refresh(nid, name, force=True)

    def editing(self) -> bool:
        """Whether a parameter widget has the keyboard (a slider typed into, a number field)."""
        for tag, _ in self.widgets.values():
            for t in tag if isinstance(tag, list) else [tag]:
                for tt in t.values() if isinstance(t, dict) else [t]:
                    if dpg.does_item_exist(tt) and dpg.is_item_active(tt):
                        return True
        return False

    # ----------------------------------------------------------- refreshing
    def forget_node(self, nid: str) -> None:
        for key in [k for k in self.widgets if k[0] == nid]:
            tag = self.widgets.pop(key)[0]
            for t in tag if isinstance(tag, list) else [tag]:
                for tt in t.values() if isinstance(t, dict) else [t]:
                    self.app.text_widgets.discard(tt)
            self._groups.pop(key, None)
            self._plane_shape.pop(key, None)
        self._free = {f for f in self._free if f[0] != nid}

    def refresh_node(self, nid: str) -> None:
        for n, name in [k for k in self.widgets if k[0] == nid]:
            self.refresh(n, name)

    def refresh(self, nid: str, name: str, force: bool = False) -> None:
        """Show the model's value in the widget (after an edit elsewhere, undo, a refusal)."""
        if (nid, name) not in self.widgets:
            return
        tag, ws = self.widgets[(nid, name)]
        value = self.model.param_value(nid, name)
        if ws.kind == "planes":
            if force or self._plane_rows_shape(nid, name, value) != self._plane_shape.get((nid, name)):
                dpg.delete_item(self._groups[(nid, name)], children_only=True)
                self._fill_planes(nid, ws, value)
                return
            for row, plane in zip(tag, value):
                if "offset" in row:
                    dpg.set_value(row["offset"], pl.axis_offset(plane))
                for field in ("point", "normal"):
                    if field in row:
                        dpg.set_value(row[field], [float(c) for c in plane[field]])
            return
        if ws.kind == "vec3_list":
            if len(tag) != len(value):
                dpg.delete_item(self._groups[(nid, name)], children_only=True)
                self._fill_vec_list(nid, ws, value)
            else:
                for t, v in zip(tag, value):
                    dpg.set_value(t, [float(c) for c in v])
            return
        if ws.kind == "color":
            shown = [int(round(c * 255)) for c in value] + [255]
        elif ws.kind == "json":
            shown = format_text_value(value)
        elif ws.kind == "combo":
            shown = str(value)
        elif ws.kind == "vec3":
            shown = [float(c) for c in value]
        else:
            shown = value
        dpg.set_value(tag, shown)

    # ----------------------------------------------------------- callbacks
    def _on_param(self, sender, app_data, user_data) -> None:
        nid, name, spec = user_data[:3]
        kind = spec.kind
        if kind in ("slider_float", "input_float", "drag_float"):
            value = clean_float(app_data)
        elif kind in ("slider_int", "input_int"):
            value = int(app_data)
        elif kind == "checkbox":
            value = bool(app_data)
        elif kind == "color":
            value = [round(float(c) / 255.0, 4) for c in list(app_data)[:3]]
        elif kind == "vec3":
            value = [clean_float(c) for c in list(app_data)[:3]]
        elif kind == "vec3_list":
            index = user_data[3]
            value = [list(v) for v in self.model.param_value(nid, name)]
            value[index] = [clean_float(c) for c in list(app_data)[:3]]
        elif kind == "json":
            value = parse_text_value(app_data, spec.optional)
        else:
            value = app_data
        self.app.set_param(nid, name, value, coalesce=kind in ("slider_float", "slider_int", "input_float", "input_int", "drag_float",
                                                                "color", "vec3", "vec3_list"))

    def _on_vec_list(self, sender, app_data, user_data) -> None:
        nid, name, spec, op, index = user_data
        value = [list(v) for v in self.model.param_value(nid, name)]
        if op == "add":
            value.append(list(value[-1]) if value else [0.0, 0.0, 1.0])
        else:
            del value[index]
        self.app.set_param(nid, name, value)

    # --------------------------------------------------------- path dialogs
    def _path_dialog(self, node_id: str, name: str, spec: WidgetSpec) -> None:
        exts = spec.extensions or (".*",)
        key = tuple(exts)
        if key not in self._file_dialogs:
            with dpg.file_dialog(show=False, modal=True, width=720, height=460, callback=lambda s, a: self._on_path_dialog(a)) as d:
                dpg.add_file_extension("{" + ",".join(exts) + "}" if len(exts) > 1 else exts[0], color=(178, 122, 255))
                dpg.add_file_extension(".*")
            self._file_dialogs[key] = d
        self._path_target = (node_id, name)
        base = self.model.graph.base_dir or Path.cwd()
        dpg.configure_item(self._file_dialogs[key], default_path=str(base))
        dpg.show_item(self._file_dialogs[key])

    def _on_path_dialog(self, app_data: dict) -> None:
        path = app_data.get("file_path_name") if isinstance(app_data, dict) else None
        if path and self._path_target:
            nid, name = self._path_target
            base = self.model.graph.base_dir
            value = os.path.relpath(path, base) if base and Path(path).is_absolute() and Path(path).resolve().is_relative_to(Path(base).resolve()) else path
            self.app.set_param(nid, name, value)
