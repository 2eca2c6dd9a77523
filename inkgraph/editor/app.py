"""The editor's window: Dear PyGui, a thin view over the model and the render thread.

Every edit goes through :class:`~inkgraph.editor.model.EditorModel`; whenever its
revision changes the view re-syncs the canvas from the model (nodes, links,
widget values, positions), so undo, redo and recovery need no code of their own
here.  Previews come from :class:`~inkgraph.editor.render_thread.RenderThread`,
which owns the only inkgraph GL context; this thread only uploads the finished
RGBA arrays into Dear PyGui textures.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

import dearpygui.dearpygui as dpg

from ..errors import GPUError, InkgraphError
from ..graph import Link, parse_endpoint
from ..resources import presets_root
from .model import EditorModel, auto_layout
from .params import WidgetSpec, format_text_value, parse_text_value, widget_specs
from .render_thread import RenderThread

__all__ = ["EditorApp", "run_editor", "check_display", "PORT_STYLE"]

#: Pin colour and shape per port type (hollow shapes mark inputs that take several links).
PORT_STYLE: dict[str, tuple[tuple[int, int, int], str]] = {
    "Volume": ((178, 122, 255), "quad"),
    "Mesh": ((255, 158, 64), "triangle"),
    "Streamlines": ((96, 214, 120), "triangle"),
    "GBuffer": ((84, 164, 255), "quad"),
    "Texture": ((190, 190, 190), "circle"),
    "Mask": ((80, 220, 210), "circle"),
    "Image": ((255, 214, 84), "circle"),
}
CATEGORY_COLOR = {
    "Sources": (52, 104, 72),
    "Geometry": (120, 84, 44),
    "Rendering": (44, 78, 130),
    "Shading": (86, 64, 130),
    "Stylisation": (128, 56, 80),
    "Output": (120, 104, 36),
}
_ERROR_RED = (235, 90, 90)
_WARN_AMBER = (235, 180, 80)
_INFO_GRAY = (170, 170, 170)
_OK_GREEN = (120, 200, 120)
PALETTE_W = 200
RIGHT_W = 440
STATUS_H = 28
NODE_W = 100  # widget width inside nodes (presets space nodes 220 px apart)
LABEL_W = 76  # room for a parameter's name right of its widget
AUTOSAVE_EVERY = 3.0
_FONTS = ("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "/usr/share/fonts/dejavu/DejaVuSans.ttf",
          "/usr/share/fonts/TTF/DejaVuSans.ttf", "/Library/Fonts/Arial.ttf", "C:/Windows/Fonts/segoeui.ttf")


def _clean_float(v: float) -> float:
    """A widget's float32 value as the shortest float that reads back the same (7.3, not 7.300000190734863)."""
    return float(str(np.float32(v)))


def _shape(name: str, filled: bool) -> int:
    return {
        ("circle", True): dpg.mvNode_PinShape_CircleFilled, ("circle", False): dpg.mvNode_PinShape_Circle,
        ("quad", True): dpg.mvNode_PinShape_QuadFilled, ("quad", False): dpg.mvNode_PinShape_Quad,
        ("triangle", True): dpg.mvNode_PinShape_TriangleFilled, ("triangle", False): dpg.mvNode_PinShape_Triangle,
    }[(name, filled)]


class EditorApp:
    """The editor window.

    Parameters
    ----------
    path : str or Path, optional
        A graph file to open.
    preview_size : (int, int), optional
        Fixed preview render size; default: fit the panel, keeping the graph's aspect.
    preview_ssaa : int
        Supersampling of the previews (1: draft, fastest).
    recovery_root : Path, optional
        Folder of autosave files (tests use a temporary one).
    size : (int, int)
        Window size.
    """

    def __init__(self, path: str | os.PathLike | None = None, preview_size: tuple[int, int] | None = None,
                 preview_ssaa: int = 2, recovery_root: str | os.PathLike | None = None,
                 size: tuple[int, int] = (1600, 960), as_untitled: bool = False):
        self.model = EditorModel(recovery_root=recovery_root)
        self.renderer = RenderThread(self.model.registry)
        self.size = size
        self.fixed_preview = tuple(preview_size) if preview_size else None
        self.preview_ssaa = int(preview_ssaa)
        self.running = False
        self.frame = 0
        # view state (dpg ids by model names)
        self._nodes: dict[str, int] = {}
        self._node_types: dict[str, str] = {}
        self._attrs: dict[tuple[str, str, str], int] = {}  # (node, port, "in"/"out") -> attribute id
        self._attr_owner: dict[int, tuple[str, str, str]] = {}
        self._links: dict[Link, int] = {}
        self._link_of: dict[int, Link] = {}
        self._widgets: dict[tuple[str, str], tuple[Any, WidgetSpec]] = {}
        self._error_text: dict[str, int] = {}
        self._warn_text: dict[str, int] = {}
        self._render_node_warnings: dict[str, list[str]] = {}
        self._text_widgets: set[int] = set()
        self._positions: dict[str, list[int]] = {}
        self._synced_revision = -1
        self._dpg_selection: list[str] = []
        self._inspected: str | None = None
        self._inspected_port: dict[str, str] = {}
        self._requested: tuple | None = None
        self._last_serial = 0
        self._render_node_errors: dict[str, list[str]] = {}
        self._structural: dict[str, list[str]] = {}
        self._general_problems: list[str] = []
        self.last_result = None
        self._preview_wh = (0, 0)
        self._orbit_from: tuple[float, float] | None = None
        self._wheel_at = 0.0
        self._mouse_up_since: float | None = None
        self._mouse_up_frames = 0
        self._last_autosave = time.monotonic()
        self._after_guard: Callable | None = None
        self._file_dialogs: dict[tuple, int] = {}
        self._path_target: tuple[str, str] | None = None
        self.messages: list[tuple[str, str]] = []  # (level, text): what the status bar showed
        self._build()
        if path is not None:
            self.open_file(path, as_untitled=as_untitled)
        else:
            self._offer_untitled_recovery()

    # ================================================================ building
    def _build(self) -> None:
        dpg.create_context()
        dpg.configure_app(manual_callback_management=True)
        w, h = self.size
        dpg.create_viewport(title="inkgraph editor", width=w, height=h, disable_close=True, clear_color=(30, 30, 34, 255))
        self._build_fonts()
        self._build_themes()
        with dpg.texture_registry(tag="ig_textures"):
            pass
        self._make_textures(*self._preview_size())
        with dpg.window(tag="ig_main", menubar=True, no_scrollbar=True):
            self._build_menus()
            with dpg.group(horizontal=True):
                self._build_palette()
                with dpg.node_editor(tag="ig_canvas", callback=self._on_link, delink_callback=self._on_delink,
                                     minimap=True, minimap_location=dpg.mvNodeMiniMap_Location_BottomRight,
                                     width=-RIGHT_W - 8, height=-STATUS_H):
                    pass
                self._build_preview_panel()
            with dpg.group(horizontal=True, tag="ig_statusbar"):
                dpg.add_text("", tag="ig_status", color=_INFO_GRAY)
        self._build_dialogs()
        with dpg.handler_registry(tag="ig_handlers"):
            dpg.add_key_press_handler(callback=self._on_key)
            dpg.add_mouse_wheel_handler(callback=self._on_wheel)
            dpg.add_mouse_click_handler(button=dpg.mvMouseButton_Right, callback=self._on_right_click)
        dpg.set_exit_callback(self._on_close_request)
        dpg.set_primary_window("ig_main", True)
        dpg.setup_dearpygui()
        dpg.show_viewport()

    def _build_fonts(self) -> None:
        font = os.environ.get("INKGRAPH_EDITOR_FONT") or next((f for f in _FONTS if Path(f).exists()), None)
        if font:
            with dpg.font_registry():
                self._font = dpg.add_font(font, 14)  # glyph ranges load on demand in Dear PyGui 2
            dpg.bind_font(self._font)
            self._glyphs = True
        else:
            self._glyphs = False

    def _build_themes(self) -> None:
        with dpg.theme(tag="ig_theme"):
            with dpg.theme_component(dpg.mvAll):
                dpg.add_theme_style(dpg.mvStyleVar_FrameRounding, 3)
                dpg.add_theme_style(dpg.mvStyleVar_WindowPadding, 8, 6)
                dpg.add_theme_style(dpg.mvStyleVar_ItemSpacing, 6, 4)
                dpg.add_theme_color(dpg.mvThemeCol_WindowBg, (30, 30, 34))
                dpg.add_theme_color(dpg.mvThemeCol_ChildBg, (36, 36, 41))
                dpg.add_theme_color(dpg.mvThemeCol_FrameBg, (52, 54, 62))
                dpg.add_theme_color(dpg.mvThemeCol_Header, (58, 62, 74))
                dpg.add_theme_color(dpg.mvThemeCol_HeaderHovered, (72, 80, 98))
                dpg.add_theme_color(dpg.mvThemeCol_SliderGrab, (120, 150, 210))
                dpg.add_theme_color(dpg.mvNodeCol_GridBackground, (28, 29, 33), category=dpg.mvThemeCat_Nodes)
                dpg.add_theme_color(dpg.mvNodeCol_GridLine, (44, 46, 52), category=dpg.mvThemeCat_Nodes)
                dpg.add_theme_color(dpg.mvNodeCol_NodeBackground, (46, 47, 54), category=dpg.mvThemeCat_Nodes)
                dpg.add_theme_color(dpg.mvNodeCol_NodeBackgroundHovered, (52, 54, 62), category=dpg.mvThemeCat_Nodes)
                dpg.add_theme_color(dpg.mvNodeCol_NodeBackgroundSelected, (56, 60, 72), category=dpg.mvThemeCat_Nodes)
                dpg.add_theme_color(dpg.mvNodeCol_NodeOutline, (90, 94, 110), category=dpg.mvThemeCat_Nodes)
                dpg.add_theme_color(dpg.mvNodeCol_Link, (150, 150, 160), category=dpg.mvThemeCat_Nodes)
                dpg.add_theme_style(dpg.mvNodeStyleVar_NodeCornerRounding, 5, category=dpg.mvThemeCat_Nodes)
                dpg.add_theme_style(dpg.mvNodeStyleVar_PinCircleRadius, 5, category=dpg.mvThemeCat_Nodes)
                dpg.add_theme_style(dpg.mvNodeStyleVar_PinQuadSideLength, 9, category=dpg.mvThemeCat_Nodes)
                dpg.add_theme_style(dpg.mvNodeStyleVar_PinTriangleSideLength, 11, category=dpg.mvThemeCat_Nodes)
                dpg.add_theme_style(dpg.mvNodeStyleVar_LinkThickness, 2.5, category=dpg.mvThemeCat_Nodes)
                dpg.add_theme_style(dpg.mvNodeStyleVar_NodePadding, 8, 5, category=dpg.mvThemeCat_Nodes)
        dpg.bind_theme("ig_theme")
        self._pin_themes: dict[str, int] = {}
        for name, (rgb, _) in PORT_STYLE.items():
            with dpg.theme() as t:
                with dpg.theme_component(dpg.mvAll):
                    dpg.add_theme_color(dpg.mvNodeCol_Pin, rgb, category=dpg.mvThemeCat_Nodes)
                    dpg.add_theme_color(dpg.mvNodeCol_PinHovered, tuple(min(255, c + 50) for c in rgb), category=dpg.mvThemeCat_Nodes)
            self._pin_themes[name] = t
        self._link_themes: dict[str, int] = {}
        for name, (rgb, _) in PORT_STYLE.items():
            with dpg.theme() as t:
                with dpg.theme_component(dpg.mvAll):
                    dpg.add_theme_color(dpg.mvNodeCol_Link, tuple(int(c * 0.8) for c in rgb), category=dpg.mvThemeCat_Nodes)
                    dpg.add_theme_color(dpg.mvNodeCol_LinkHovered, rgb, category=dpg.mvThemeCat_Nodes)
                    dpg.add_theme_color(dpg.mvNodeCol_LinkSelected, (255, 255, 255), category=dpg.mvThemeCat_Nodes)
            self._link_themes[name] = t
        self._title_themes: dict[str, int] = {}
        for cat, rgb in list(CATEGORY_COLOR.items()) + [("_default", (70, 74, 86)), ("_error", (150, 40, 40))]:
            with dpg.theme() as t:
                with dpg.theme_component(dpg.mvAll):
                    dpg.add_theme_color(dpg.mvNodeCol_TitleBar, rgb, category=dpg.mvThemeCat_Nodes)
                    dpg.add_theme_color(dpg.mvNodeCol_TitleBarHovered, tuple(min(255, c + 20) for c in rgb), category=dpg.mvThemeCat_Nodes)
                    dpg.add_theme_color(dpg.mvNodeCol_TitleBarSelected, tuple(min(255, c + 40) for c in rgb), category=dpg.mvThemeCat_Nodes)
                    if cat == "_error":
                        dpg.add_theme_color(dpg.mvNodeCol_NodeOutline, _ERROR_RED, category=dpg.mvThemeCat_Nodes)
            self._title_themes[cat] = t

    def _build_menus(self) -> None:
        with dpg.menu_bar():
            with dpg.menu(label="File"):
                dpg.add_menu_item(label="New", shortcut="Ctrl+N", callback=lambda: self.guard(self.new_graph, "starting a new graph"))
                dpg.add_menu_item(label="Open...", shortcut="Ctrl+O", callback=lambda: self.guard(self._show_open_dialog, "opening another graph"))
                with dpg.menu(label="Open preset"):
                    for p in sorted(presets_root().glob("*.json")):
                        dpg.add_menu_item(label=p.stem, user_data=p,
                                          callback=lambda s, a, u: self.guard(lambda: self.open_file(u, as_untitled=True), "opening a preset"))
                dpg.add_separator()
                dpg.add_menu_item(label="Save", shortcut="Ctrl+S", callback=lambda: self.save())
                dpg.add_menu_item(label="Save As...", shortcut="Ctrl+Shift+S", callback=lambda: self._show_save_dialog())
                dpg.add_separator()
                dpg.add_menu_item(label="Quit", shortcut="Ctrl+Q", callback=self._on_close_request)
            with dpg.menu(label="Edit"):
                dpg.add_menu_item(label="Undo", shortcut="Ctrl+Z", tag="ig_menu_undo", callback=lambda: self.undo())
                dpg.add_menu_item(label="Redo", shortcut="Ctrl+Y", tag="ig_menu_redo", callback=lambda: self.redo())
                dpg.add_separator()
                dpg.add_menu_item(label="Copy", shortcut="Ctrl+C", callback=lambda: self.copy())
                dpg.add_menu_item(label="Paste", shortcut="Ctrl+V", callback=lambda: self.paste())
                dpg.add_menu_item(label="Duplicate", shortcut="Ctrl+D", callback=lambda: self.duplicate())
                dpg.add_menu_item(label="Delete", shortcut="Del", callback=lambda: self.delete_selected())
            with dpg.menu(label="Add"):
                for cat, items in self._categories().items():
                    with dpg.menu(label=cat):
                        for name, cls in items:
                            dpg.add_menu_item(label=name, user_data=name, callback=lambda s, a, u: self.add_node(u))
                            with dpg.tooltip(dpg.last_item()):
                                dpg.add_text(cls.description(), wrap=320)
            with dpg.menu(label="View"):
                dpg.add_menu_item(label="Reset camera", callback=lambda: self._reset_view())
                with dpg.menu(label="Preview quality"):
                    dpg.add_radio_button(["draft (ssaa 1)", "fine (ssaa 2)", "final (graph's ssaa)"], tag="ig_quality",
                                         default_value=["draft (ssaa 1)", "fine (ssaa 2)"][min(self.preview_ssaa, 2) - 1],
                                         callback=self._on_quality)

    def _categories(self) -> dict[str, list]:
        cats: dict[str, list] = {}
        for name, cls in self.model.registry.items():
            cats.setdefault(cls.category, []).append((name, cls))
        order = list(CATEGORY_COLOR)
        return dict(sorted(cats.items(), key=lambda kv: (order.index(kv[0]) if kv[0] in order else 99, kv[0])))

    def _build_palette(self) -> None:
        with dpg.child_window(width=PALETTE_W, height=-STATUS_H, tag="ig_palette"):
            dpg.add_text("Nodes", color=(220, 220, 230))
            dpg.add_input_text(tag="ig_search", hint="search...", width=-1, callback=self._on_search)
            self._text_widgets.add(dpg.get_alias_id("ig_search"))
            dpg.add_spacer(height=2)
            self._palette_items: list[tuple[int, str, str]] = []
            for cat, items in self._categories().items():
                with dpg.collapsing_header(label=cat, default_open=True) as header:
                    for name, cls in items:
                        b = dpg.add_button(label=name, width=-1, user_data=name, callback=lambda s, a, u: self.add_node(u))
                        dpg.bind_item_theme(b, self._palette_button_theme(cat))
                        with dpg.tooltip(b):
                            dpg.add_text(cls.description(), wrap=300)
                            ins = ", ".join(f"{p}: {i.type}" for p, i in cls.inputs.items()) or "none"
                            outs = ", ".join(f"{p}: {o.type}" for p, o in cls.outputs.items())
                            dpg.add_text(f"in: {ins}\nout: {outs}", color=_INFO_GRAY)
                        self._palette_items.append((b, name, cls.description().lower(), header))
            dpg.add_spacer(height=8)
            dpg.add_separator()
            dpg.add_text("Port types", color=(220, 220, 230))
            for name, (rgb, shape) in PORT_STYLE.items():
                mark = {"quad": "■", "triangle": "▶", "circle": "●"}[shape] if self._glyphs else {"quad": "[]", "triangle": "|>", "circle": "()"}[shape]
                dpg.add_text(f"{mark}  {name}", color=rgb)
            dpg.add_text("hollow pin: takes several links", color=_INFO_GRAY, wrap=PALETTE_W - 16)
            dpg.add_spacer(height=6)
            dpg.add_text("Right-click the canvas to add a\nnode there; drag from a pin to\nlink; Ctrl+click a link to cut it.", color=_INFO_GRAY)

    def _palette_button_theme(self, cat: str) -> int:
        key = f"_pal_{cat}"
        if key not in self._title_themes:
            rgb = CATEGORY_COLOR.get(cat, (70, 74, 86))
            with dpg.theme() as t:
                with dpg.theme_component(dpg.mvButton):
                    dpg.add_theme_color(dpg.mvThemeCol_Button, tuple(int(c * 0.75) for c in rgb))
                    dpg.add_theme_color(dpg.mvThemeCol_ButtonHovered, rgb)
                    dpg.add_theme_color(dpg.mvThemeCol_ButtonActive, tuple(min(255, c + 30) for c in rgb))
                    dpg.add_theme_style(dpg.mvStyleVar_ButtonTextAlign, 0.0, 0.5)
            self._title_themes[key] = t
        return self._title_themes[key]

    def _build_preview_panel(self) -> None:
        pw, ph = self._preview_wh
        with dpg.child_window(width=RIGHT_W, height=-STATUS_H, tag="ig_right"):
            dpg.add_text("Figure", tag="ig_fig_title", color=(220, 220, 230))
            dpg.add_image("ig_tex_fig", tag="ig_fig_img", width=pw, height=ph)
            dpg.add_text("", tag="ig_fig_info", color=_INFO_GRAY, wrap=RIGHT_W - 16)
            with dpg.group(horizontal=True):
                for key, lo, hi, speed in (("azimuth", -3600, 3600, 0.5), ("elevation", -90, 90, 0.5), ("zoom", 0.05, 1000, 0.01)):
                    dpg.add_drag_float(tag=f"ig_view_{key}", label=key[:4], width=82, min_value=lo, max_value=hi, speed=speed,
                                       format="%.2f" if key == "zoom" else "%.1f", user_data=key, callback=self._on_view_field)
                dpg.add_button(label="Reset", callback=lambda: self._reset_view())
            dpg.add_text("drag the figure to orbit, wheel to zoom", color=_INFO_GRAY)
            dpg.add_separator()
            dpg.add_text("No node selected", tag="ig_sel_title", color=(220, 220, 230))
            dpg.add_text("", tag="ig_sel_desc", color=_INFO_GRAY, wrap=RIGHT_W - 16)
            with dpg.group(horizontal=True):
                dpg.add_combo([], tag="ig_sel_port", width=200, callback=self._on_inspect_port, show=False)
                dpg.add_button(label="Use as figure", tag="ig_sel_use", show=False, callback=lambda: self._use_as_figure())
            dpg.add_image("ig_tex_sel", tag="ig_sel_img", width=int(pw * 0.75), height=int(ph * 0.75), show=False)
            dpg.add_text("", tag="ig_sel_info", color=_INFO_GRAY, wrap=RIGHT_W - 16)

    def _build_dialogs(self) -> None:
        with dpg.file_dialog(tag="ig_open_dialog", show=False, modal=True, width=720, height=460,
                             callback=lambda s, a: self._on_open_dialog(a)):
            dpg.add_file_extension(".json", color=(255, 214, 84))
            dpg.add_file_extension(".*")
        with dpg.file_dialog(tag="ig_save_dialog", show=False, modal=True, width=720, height=460,
                             default_filename="graph", callback=lambda s, a: self._on_save_dialog(a)):
            dpg.add_file_extension(".json", color=(255, 214, 84))
        with dpg.window(tag="ig_guard", modal=True, show=False, no_title_bar=False, label="Unsaved changes",
                        width=440, autosize=True, no_resize=True):
            dpg.add_text("", tag="ig_guard_text", wrap=420)
            dpg.add_spacer(height=6)
            with dpg.group(horizontal=True):
                dpg.add_button(label="Save", tag="ig_guard_save", width=100, callback=lambda: self._guard_choice("save"))
                dpg.add_button(label="Discard changes", tag="ig_guard_discard", width=140, callback=lambda: self._guard_choice("discard"))
                dpg.add_button(label="Cancel", tag="ig_guard_cancel", width=100, callback=lambda: self._guard_choice("cancel"))
        with dpg.window(tag="ig_recover", modal=True, show=False, label="Recover unsaved edits?", width=480,
                        autosize=True, no_resize=True):
            dpg.add_text("", tag="ig_recover_text", wrap=460)
            dpg.add_spacer(height=6)
            with dpg.group(horizontal=True):
                dpg.add_button(label="Recover", tag="ig_recover_yes", width=110, callback=lambda: self._recover_choice(True))
                dpg.add_button(label="Discard autosave", tag="ig_recover_no", width=150, callback=lambda: self._recover_choice(False))
                dpg.add_button(label="Later", width=80, callback=lambda: dpg.configure_item("ig_recover", show=False))
        with dpg.window(tag="ig_add_popup", popup=True, show=False, no_title_bar=True, min_size=(220, 60)):
            dpg.add_input_text(tag="ig_add_search", hint="add node...", width=200, callback=self._on_add_search)
            self._text_widgets.add(dpg.get_alias_id("ig_add_search"))
            with dpg.group(tag="ig_add_list"):
                pass
        self._add_at: list[int] | None = None

    # ============================================================== textures
    def _preview_size(self) -> tuple[int, int]:
        if self.fixed_preview:
            return self.fixed_preview
        fw, fh = self.model.graph.settings.size
        max_w, max_h = RIGHT_W - 24, 430
        s = min(max_w / fw, max_h / fh)
        return max(16, int(fw * s)), max(16, int(fh * s))

    def _make_textures(self, w: int, h: int) -> None:
        if (w, h) == self._preview_wh:
            return
        for tag in ("ig_tex_fig", "ig_tex_sel"):
            if dpg.does_item_exist(tag):
                dpg.delete_item(tag)
            dpg.add_raw_texture(w, h, np.full(w * h * 4, 0.18, np.float32), format=dpg.mvFormat_Float_rgba, tag=tag, parent="ig_textures")
        self._preview_wh = (w, h)
        if dpg.does_item_exist("ig_fig_img"):
            dpg.configure_item("ig_fig_img", texture_tag="ig_tex_fig", width=w, height=h)
            dpg.configure_item("ig_sel_img", texture_tag="ig_tex_sel", width=int(w * 0.75), height=int(h * 0.75))

    # ================================================================ actions
    def status(self, text: str, level: str = "info") -> None:
        """Show a line in the status bar (``level``: info, ok, error)."""
        self.messages.append((level, text))
        color = {"error": _ERROR_RED, "ok": _OK_GREEN}.get(level, _INFO_GRAY)
        dpg.set_value("ig_status", text)
        dpg.configure_item("ig_status", color=color)

    def _try(self, fn: Callable, *args, **kw):
        try:
            return fn(*args, **kw)
        except InkgraphError as e:
            self.status(str(e), "error")
            return None

    def open_file(self, path: str | os.PathLike, as_untitled: bool = False) -> bool:
        """Open a graph file (a preset opens untitled: saving asks for a name)."""
        try:
            self.model.load(path, as_untitled=as_untitled)
        except InkgraphError as e:
            self.status(f"cannot open: {e}", "error")
            return False
        self._reset_canvas()
        self._make_textures(*self._preview_size())
        g = self.model.graph
        self.status(f"opened {Path(path).name} ({len(g.nodes)} nodes, {len(g.links)} links)" + (" as an untitled copy" if as_untitled else ""), "ok")
        if self.model.pending_recovery is not None:
            rec = self.model.pending_recovery
            dpg.set_value("ig_recover_text", f"An autosave from {rec.when} holds edits to {self.model.path.name} that were never saved. "
                                             "Recover them (you can still undo), or discard the autosave?")
            dpg.configure_item("ig_recover", show=True)
        return True

    def _offer_untitled_recovery(self) -> None:
        recs = self.model.untitled_recoveries()
        if recs:
            self.model.pending_recovery = recs[0]
            dpg.set_value("ig_recover_text", f"An untitled graph autosaved at {recs[0].when} was never saved "
                                             f"({len(recs[0].graph_doc.get('nodes', []))} nodes). Recover it?")
            dpg.configure_item("ig_recover", show=True)

    def _recover_choice(self, take: bool) -> None:
        dpg.configure_item("ig_recover", show=False)
        if take:
            self.model.recover()
            self.status("recovered the autosaved edits (Ctrl+Z undoes the recovery)", "ok")
        else:
            self.model.decline_recovery()
            self.status("autosave discarded")

    def new_graph(self) -> None:
        self.model.new()
        self._reset_canvas()
        self.status("new graph: add nodes from the palette")

    def save(self, path: str | os.PathLike | None = None) -> bool:
        """Save (to ``path``, or the graph's file; untitled asks for a name)."""
        if path is None and self.model.path is None:
            self._show_save_dialog()
            return False
        try:
            target = self.model.save(path)
        except InkgraphError as e:
            self.status(f"not saved: {e}", "error")
            return False
        except OSError as e:
            self.status(f"not saved: {path or self.model.path}: {e.strerror or e}", "error")
            return False
        self.status(f"saved {target}", "ok")
        return True

    def add_node(self, type_name: str, pos: list[int] | None = None) -> str | None:
        """Add a node (at ``pos`` in canvas coordinates, or in the middle of the view)."""
        if pos is None:
            pos = self._canvas_center()
        nid = self._try(self.model.add_node, type_name, pos)
        if nid:
            self._inspected = nid
            self.status(f"added {type_name} {nid!r}")
        return nid

    def link(self, src: str, dst: str) -> bool:
        """Link ``NODE.PORT`` to ``NODE.PORT``; a refusal shows its reason."""
        try:
            self.model.connect(src, dst)
        except InkgraphError as e:
            self.status(f"refused: {e}", "error")
            return False
        self.status(f"linked {src} -> {dst}")
        return True

    def set_param(self, node_id: str, name: str, value: Any, coalesce: bool = False) -> bool:
        try:
            self.model.set_param(node_id, name, value, coalesce=coalesce)
        except InkgraphError as e:
            self.status(str(e), "error")
            self._refresh_widget(node_id, name)
            return False
        return True

    def undo(self) -> None:
        label = self.model.undo_label
        if self.model.undo():
            self.status(f"undid: {label}")

    def redo(self) -> None:
        label = self.model.redo_label
        if self.model.redo():
            self.status(f"redid: {label}")

    def _selected_ids(self) -> list[str]:
        return list(self.model.selection) or ([self._inspected] if self._inspected in self.model.graph.nodes else [])

    def copy(self) -> None:
        ids = self._selected_ids()
        if ids:
            text = self.model.copy(ids)
            self._clipboard = text
            dpg.set_clipboard_text(text)
            self.status(f"copied {len(ids)} node{'s' if len(ids) > 1 else ''}")

    def paste(self) -> None:
        text = dpg.get_clipboard_text() or getattr(self, "_clipboard", "")
        if not text or '"inkgraph_clipboard"' not in text:
            text = getattr(self, "_clipboard", "")
        new = self._try(self.model.paste, text, self._mouse_canvas_pos() if self._canvas_hovered() else None)
        if new:
            self._inspected = new[0]
            self.status(f"pasted {', '.join(new)}")

    def duplicate(self) -> None:
        new = self._try(self.model.duplicate, self._selected_ids())
        if new:
            self._inspected = new[0]
            self.status(f"duplicated as {', '.join(new)}")

    def delete_selected(self) -> None:
        """Delete the selected links, then the selected nodes (with their links)."""
        links = [self._link_of[l] for l in dpg.get_selected_links("ig_canvas") if l in self._link_of]
        nodes = [n for n, tag in self._nodes.items() if tag in set(dpg.get_selected_nodes("ig_canvas"))]
        for link in links:
            self.model.disconnect(link)
        if nodes:
            self.model.delete_nodes(nodes)
        dpg.clear_selected_links("ig_canvas")
        dpg.clear_selected_nodes("ig_canvas")
        if links or nodes:
            self.status(f"deleted {', '.join(nodes + [f'{l.from_str} -> {l.to_str}' for l in links])}")

    def _use_as_figure(self) -> None:
        if self._inspected:
            port = self._inspected_port.get(self._inspected)
            if port:
                self._try(self.model.set_output, f"{self._inspected}.{port}")

    def _reset_view(self) -> None:
        self._try(self.model.set_view, azimuth=0.0, elevation=0.0, zoom=1.0)

    # ---------------------------------------------------------------- guards
    def guard(self, action: Callable, doing: str) -> None:
        """Run ``action``, first asking to save when there are unsaved changes."""
        if not self.model.dirty:
            action()
            return
        self._after_guard = action
        name = self.model.path.name if self.model.path else "the untitled graph"
        dpg.set_value("ig_guard_text", f"{name} has unsaved changes. Save them before {doing}?")
        dpg.configure_item("ig_guard", show=True)

    def _guard_choice(self, choice: str) -> None:
        dpg.configure_item("ig_guard", show=False)
        action, self._after_guard = self._after_guard, None
        if choice == "cancel" or action is None:
            return
        if choice == "save":
            if self.model.path is None:
                self._after_save = action
                self._show_save_dialog()
                return
            if not self.save():
                return
        else:
            self.model.discard_recovery_file()
        action()

    def _on_close_request(self, *args) -> None:
        self.guard(self.quit, "quitting")

    def quit(self) -> None:
        if not self.model.dirty:
            self.model.discard_recovery_file()
        self.running = False

    # ------------------------------------------------------------ file dialogs
    def _show_open_dialog(self) -> None:
        if self.model.path is not None:
            dpg.configure_item("ig_open_dialog", default_path=str(self.model.path.parent))
        dpg.show_item("ig_open_dialog")

    def _show_save_dialog(self) -> None:
        base = self.model.path or (Path.cwd() / "graph.json")
        dpg.configure_item("ig_save_dialog", default_path=str(base.parent), default_filename=base.stem)
        dpg.show_item("ig_save_dialog")

    def _on_open_dialog(self, app_data: dict) -> None:
        path = app_data.get("file_path_name") if isinstance(app_data, dict) else None
        if path:
            self.open_file(path)

    def _on_save_dialog(self, app_data: dict) -> None:
        path = app_data.get("file_path_name") if isinstance(app_data, dict) else None
        if not path:
            return
        p = Path(path)
        if p.suffix.lower() != ".json":
            p = p.with_name(p.name.split(".*")[0].rstrip(".") + ".json") if ".*" in p.name else p.with_suffix(p.suffix + ".json") if p.suffix else p.with_suffix(".json")
        if self.save(p):
            after, self._after_save = getattr(self, "_after_save", None), None
            if after:
                after()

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
            self.set_param(nid, name, value)

    # ============================================================== callbacks
    def _on_link(self, sender, app_data, user_data=None) -> None:
        a, b = app_data
        ea, eb = self._attr_owner.get(a), self._attr_owner.get(b)
        if ea is None or eb is None:
            return
        if ea[2] == "in" and eb[2] == "out":
            ea, eb = eb, ea
        if not (ea[2] == "out" and eb[2] == "in"):
            self.status("refused: link an output pin (right side) to an input pin (left side)", "error")
            return
        self.link(f"{ea[0]}.{ea[1]}", f"{eb[0]}.{eb[1]}")

    def _on_delink(self, sender, app_data, user_data=None) -> None:
        link = self._link_of.get(app_data)
        if link is not None:
            self.model.disconnect(link)
            self.status(f"unlinked {link.from_str} -> {link.to_str}")

    def _on_param(self, sender, app_data, user_data) -> None:
        nid, name, spec = user_data[:3]
        kind = spec.kind
        if kind in ("slider_float", "input_float", "drag_float"):
            value = _clean_float(app_data)
        elif kind in ("slider_int", "input_int"):
            value = int(app_data)
        elif kind == "checkbox":
            value = bool(app_data)
        elif kind == "color":
            value = [round(float(c) / 255.0, 4) for c in list(app_data)[:3]]
        elif kind == "vec3":
            value = [_clean_float(c) for c in list(app_data)[:3]]
        elif kind == "vec3_list":
            index = user_data[3]
            value = [list(v) for v in self.model.param_value(nid, name)]
            value[index] = [_clean_float(c) for c in list(app_data)[:3]]
        elif kind == "json":
            value = parse_text_value(app_data, spec.optional)
        else:
            value = app_data
        self.set_param(nid, name, value, coalesce=kind in ("slider_float", "slider_int", "input_float", "input_int", "drag_float", "color", "vec3", "vec3_list"))

    def _on_vec_list(self, sender, app_data, user_data) -> None:
        nid, name, spec, op, index = user_data
        value = [list(v) for v in self.model.param_value(nid, name)]
        if op == "add":
            value.append(list(value[-1]) if value else [0.0, 0.0, 1.0])
        else:
            del value[index]
        self.set_param(nid, name, value)

    def _on_view_field(self, sender, app_data, user_data) -> None:
        try:
            self.model.set_view(coalesce=True, **{user_data: _clean_float(app_data)})
        except InkgraphError as e:
            self.status(str(e), "error")
            self._sync_view_fields()

    def _on_quality(self, sender, app_data, user_data=None) -> None:
        self.preview_ssaa = {"draft (ssaa 1)": 1, "fine (ssaa 2)": 2}.get(app_data, 0)

    def _on_inspect_port(self, sender, app_data, user_data=None) -> None:
        if self._inspected:
            self._inspected_port[self._inspected] = app_data.split(":")[0].strip()

    def _on_search(self, sender, app_data, user_data=None) -> None:
        q = (app_data or "").strip().lower()
        for item, name, desc, header in self._palette_items:
            dpg.configure_item(item, show=not q or q in name.lower() or q in desc)

    def _on_add_search(self, sender, app_data, user_data=None) -> None:
        self._fill_add_popup((app_data or "").strip().lower())

    def _fill_add_popup(self, q: str = "") -> None:
        dpg.delete_item("ig_add_list", children_only=True)
        for cat, items in self._categories().items():
            hits = [(n, c) for n, c in items if not q or q in n.lower() or q in c.description().lower()]
            if not hits:
                continue
            dpg.add_text(cat, parent="ig_add_list", color=CATEGORY_COLOR.get(cat, _INFO_GRAY))
            for n, c in hits:
                dpg.add_selectable(label=f"  {n}", parent="ig_add_list", user_data=n, callback=self._on_add_popup_pick)

    def _on_add_popup_pick(self, sender, app_data, user_data) -> None:
        dpg.configure_item("ig_add_popup", show=False)
        self.add_node(user_data, self._add_at)

    def _on_right_click(self, sender, app_data, user_data=None) -> None:
        if self._canvas_hovered() and not self._any_node_hovered():
            self._add_at = self._mouse_canvas_pos()
            self._fill_add_popup()
            dpg.set_value("ig_add_search", "")
            dpg.configure_item("ig_add_popup", show=True, pos=dpg.get_mouse_pos(local=False))
            dpg.focus_item("ig_add_search")

    def _typing(self) -> bool:
        return any(dpg.does_item_exist(t) and dpg.is_item_active(t) for t in self._text_widgets)

    def _on_key(self, sender, key, user_data=None) -> None:
        if self._typing():
            return
        ctrl = dpg.is_key_down(dpg.mvKey_LControl) or dpg.is_key_down(dpg.mvKey_RControl)
        shift = dpg.is_key_down(dpg.mvKey_LShift) or dpg.is_key_down(dpg.mvKey_RShift)
        if ctrl:
            actions = {
                dpg.mvKey_Z: (self.redo if shift else self.undo),
                dpg.mvKey_Y: self.redo,
                dpg.mvKey_S: (self._show_save_dialog if shift else self.save),
                dpg.mvKey_O: lambda: self.guard(self._show_open_dialog, "opening another graph"),
                dpg.mvKey_N: lambda: self.guard(self.new_graph, "starting a new graph"),
                dpg.mvKey_Q: self._on_close_request,
                dpg.mvKey_C: self.copy,
                dpg.mvKey_V: self.paste,
                dpg.mvKey_D: self.duplicate,
            }
            fn = actions.get(key)
            if fn is not None:
                fn()
        elif key in (dpg.mvKey_Delete, dpg.mvKey_Back) and (self._canvas_hovered() or self.model.selection):
            self.delete_selected()

    def _on_wheel(self, sender, delta, user_data=None) -> None:
        if dpg.does_item_exist("ig_fig_img") and dpg.is_item_hovered("ig_fig_img"):
            zoom = float(np.clip(self.model.graph.view.zoom * (1.1 ** float(delta)), 0.05, 1000))
            self._try(self.model.set_view, coalesce=True, zoom=round(zoom, 4))
            self._wheel_at = time.monotonic()

    # ======================================================= canvas geometry
    def _canvas_hovered(self) -> bool:
        return bool(dpg.is_item_hovered("ig_canvas"))

    def _any_node_hovered(self) -> bool:
        return any(dpg.is_item_hovered(t) for t in self._nodes.values())

    def _grid_origin(self) -> tuple[float, float] | None:
        """Screen position of the canvas's grid origin (from a node drawn last frame)."""
        for nid, tag in self._nodes.items():
            st = dpg.get_item_state(tag)
            if st.get("rect_min") and st.get("pos") is not None and st.get("visible", True):
                (sx, sy), (gx, gy) = st["rect_min"], st["pos"]
                return sx - gx, sy - gy
        return None

    def canvas_rect(self) -> tuple[int, int, int, int]:
        """Screen rectangle ``(x, y, w, h)`` of the canvas: between the palette and the preview panel."""
        px, py = dpg.get_item_pos("ig_palette")
        pw = dpg.get_item_rect_size("ig_palette")[0] or PALETTE_W
        rx = dpg.get_item_pos("ig_right")[0]
        h = dpg.get_item_rect_size("ig_canvas")[1] or self.size[1] - 60
        left = px + pw
        return int(left), int(py), int(rx - left), int(h)

    def _mouse_canvas_pos(self) -> list[int]:
        mx, my = dpg.get_mouse_pos(local=False)
        origin = self._grid_origin()
        if origin is None:
            x, y, _, _ = self.canvas_rect()
            return [int(mx - x), int(my - y)]
        return [int(mx - origin[0]), int(my - origin[1])]

    def _canvas_center(self) -> list[int]:
        """Canvas coordinates for a new node's top-left corner: a little left and above the
        middle of the visible canvas, stepping aside from nodes already there."""
        x, y, w, h = self.canvas_rect()
        cx, cy = x + w / 2 - 90, y + h / 2 - 120
        origin = self._grid_origin() or (x, y)
        pos = [int(cx - origin[0]), int(cy - origin[1])]
        taken = {tuple(s.editor.get("pos", ())) for s in self.model.graph.nodes.values()}
        while tuple(pos) in taken:
            pos = [pos[0] + 30, pos[1] + 30]
        return pos

    # ================================================================== sync
    def _reset_canvas(self) -> None:
        for link_tag in list(self._link_of):
            dpg.delete_item(link_tag)
        for nid in list(self._nodes):
            self._delete_node_view(nid)
        self._links.clear()
        self._link_of.clear()
        self._inspected = None
        self._dpg_selection = []
        self._render_node_errors = {}
        self._render_node_warnings = {}
        self._synced_revision = -1
        self._requested = None

    def _delete_node_view(self, nid: str) -> None:
        # Dear PyGui 2.3 can crash deleting a node whose output has several links
        # (it deletes them while iterating over them): remove its links first.
        for link, tag in list(self._links.items()):
            if nid in (link.src, link.dst):
                dpg.delete_item(tag)
                del self._links[link]
                del self._link_of[tag]
        dpg.delete_item(self._nodes.pop(nid))
        self._node_types.pop(nid, None)
        self._error_text.pop(nid, None)
        self._warn_text.pop(nid, None)
        self._positions.pop(nid, None)
        for key in [k for k in self._attrs if k[0] == nid]:
            self._attr_owner.pop(self._attrs.pop(key), None)
        for key in [k for k in self._widgets if k[0] == nid]:
            tag = self._widgets.pop(key)[0]
            for t in tag if isinstance(tag, list) else [tag]:
                self._text_widgets.discard(t)

    def sync(self) -> None:
        """Bring the canvas in line with the model (after any edit, undo or load)."""
        g = self.model.graph
        for nid in list(self._nodes):
            if nid not in g.nodes or g.nodes[nid].type != self._node_types.get(nid):
                self._delete_node_view(nid)
        # links that no longer exist, or whose node views are about to be rebuilt
        for link, tag in list(self._links.items()):
            if link not in g.links:
                dpg.delete_item(tag)
                del self._links[link]
                del self._link_of[tag]
        layout = auto_layout(g)
        for nid, spec in g.nodes.items():
            if nid not in self._nodes:
                self._create_node_view(nid, spec, layout.get(nid))
            else:
                self._update_node_view(nid, spec)
        for link in g.links:
            if link not in self._links:
                a = self._attrs.get((link.src, link.src_port, "out"))
                b = self._attrs.get((link.dst, link.dst_port, "in"))
                if a is None or b is None:
                    continue
                tag = dpg.add_node_link(a, b, parent="ig_canvas")
                cls = self.model.node_class(link.src)
                ptype = cls.outputs[link.src_port].type if cls and link.src_port in cls.outputs else None
                if ptype in self._link_themes:
                    dpg.bind_item_theme(tag, self._link_themes[ptype])
                self._links[link] = tag
                self._link_of[tag] = link
        self._structural, self._general_problems = self.model.problems_by_node()
        self._show_problems()
        self._sync_view_fields()
        self._sync_menus()
        self._synced_revision = self.model.revision
        dpg.set_viewport_title(f"{self.model.title} - inkgraph editor")

    def _sync_menus(self) -> None:
        m = self.model
        dpg.configure_item("ig_menu_undo", label=f"Undo {m.undo_label}" if m.can_undo else "Undo", enabled=m.can_undo)
        dpg.configure_item("ig_menu_redo", label=f"Redo {m.redo_label}" if m.can_redo else "Redo", enabled=m.can_redo)

    def _sync_view_fields(self) -> None:
        v = self.model.graph.view
        for key in ("azimuth", "elevation", "zoom"):
            dpg.set_value(f"ig_view_{key}", float(getattr(v, key)))

    def _node_label(self, nid: str, type_name: str) -> str:
        return f"{type_name}   {nid}" if _snake(type_name) != nid else type_name

    def _create_node_view(self, nid: str, spec, auto_pos) -> None:
        cls = self.model.node_class(nid)
        pos = spec.editor.get("pos") or auto_pos or [40, 40]
        label = self._node_label(nid, spec.type) + ("" if cls else "  (not installed)")
        with dpg.node(label=label, parent="ig_canvas", pos=pos, user_data=nid) as node:
            self._nodes[nid] = node
            self._node_types[nid] = spec.type
            self._positions[nid] = list(pos)
            if cls is None:
                ins = sorted({l.dst_port for l in self.model.graph.links if l.dst == nid})
                outs = sorted({l.src_port for l in self.model.graph.links if l.src == nid})
                for p in ins:
                    self._add_pin(nid, p, "in", "Texture", False)
                for p in outs:
                    self._add_pin(nid, p, "out", "Texture", False)
                with dpg.node_attribute(attribute_type=dpg.mvNode_Attr_Static):
                    dpg.add_text(format_text_value(spec.params), wrap=NODE_W + LABEL_W, color=_INFO_GRAY)
            else:
                for p, inp in cls.inputs.items():
                    self._add_pin(nid, p, "in", inp.type, inp.multiple, inp.required, inp.description)
                for p, out in cls.outputs.items():
                    self._add_pin(nid, p, "out", out.type, False, True, out.description)
                for ws in widget_specs(cls.Params):
                    with dpg.node_attribute(attribute_type=dpg.mvNode_Attr_Static):
                        self._add_widget(nid, ws)
            with dpg.node_attribute(attribute_type=dpg.mvNode_Attr_Static):
                self._error_text[nid] = dpg.add_text("", color=_ERROR_RED, wrap=NODE_W + LABEL_W, show=False)
                self._warn_text[nid] = dpg.add_text("", color=_WARN_AMBER, wrap=NODE_W + LABEL_W, show=False)
        cat = cls.category if cls else "_error"
        dpg.bind_item_theme(node, self._title_themes.get(cat, self._title_themes["_default"]))

    def _add_pin(self, nid, port, kind, ptype, multiple, required=True, description="") -> None:
        rgb, shape = PORT_STYLE.get(ptype, ((190, 190, 190), "circle"))
        attr_type = dpg.mvNode_Attr_Input if kind == "in" else dpg.mvNode_Attr_Output
        with dpg.node_attribute(attribute_type=attr_type, shape=_shape(shape, not multiple)) as attr:
            text = f"{port}  {ptype}{'[]' if multiple else ''}{'' if required else '?'}"
            if kind == "out":
                size = dpg.get_text_size(text, font=getattr(self, "_font", 0) or 0) if getattr(self, "_glyphs", False) else None
                tw = size[0] if size and size[0] > 0 else len(text) * 7.0
                dpg.add_text(text, color=rgb, indent=max(0, int(NODE_W + LABEL_W - tw)))
            else:
                dpg.add_text(text, color=rgb)
            if description:
                with dpg.tooltip(dpg.last_item()):
                    dpg.add_text(description, wrap=300)
        dpg.bind_item_theme(attr, self._pin_themes.get(ptype, self._pin_themes["Texture"]))
        self._attrs[(nid, port, kind)] = attr
        self._attr_owner[attr] = (nid, port, kind)

    def _add_widget(self, nid: str, ws: WidgetSpec) -> None:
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
        elif ws.kind == "vec3_list":
            tag = []
            with dpg.group() as grp:
                self._fill_vec_list(nid, ws, grp, value, tag)
            self._widgets[(nid, ws.name)] = (tag, ws)
            self._vec_groups = getattr(self, "_vec_groups", {})
            self._vec_groups[(nid, ws.name)] = grp
            return
        elif ws.kind == "path":
            with dpg.group(horizontal=True):
                tag = dpg.add_input_text(default_value=str(value), on_enter=True, label="", width=NODE_W - 26, user_data=ud, callback=self._on_param)
                dpg.add_button(label="...", width=22, callback=lambda: self._path_dialog(nid, ws.name, ws))
                dpg.add_text(ws.name)
            self._text_widgets.add(tag)
        else:  # text and json
            tag = dpg.add_input_text(default_value=format_text_value(value) if ws.kind == "json" else str(value), on_enter=True,
                                     hint="none" if ws.optional else "", **kw)
            self._text_widgets.add(tag)
        self._widgets[(nid, ws.name)] = (tag, ws)
        self._tooltip(tag, ws)

    def _tooltip(self, tag, ws: WidgetSpec) -> None:
        rng = ""
        if ws.lo is not None or ws.hi is not None:
            rng = f"\nrange: {ws.lo if ws.lo is not None else '-inf'} .. {ws.hi if ws.hi is not None else 'inf'}"
        with dpg.tooltip(tag):
            dpg.add_text(f"{ws.name}: {ws.description}{rng}\ndefault: {format_text_value(ws.default) or 'none'}"
                         + ("\nCtrl+click to type a value" if ws.kind.startswith("slider") else ""), wrap=320)

    def _fill_vec_list(self, nid, ws, grp, value, tags: list) -> None:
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

    def _update_node_view(self, nid: str, spec) -> None:
        tag = self._nodes[nid]
        pos = spec.editor.get("pos")
        if pos is not None and list(pos) != self._positions.get(nid):
            dpg.set_item_pos(tag, list(pos))
            self._positions[nid] = list(pos)
        for (n, name), _ in list(self._widgets.items()):
            if n == nid:
                self._refresh_widget(nid, name)

    def _refresh_widget(self, nid: str, name: str) -> None:
        if (nid, name) not in self._widgets:
            return
        tag, ws = self._widgets[(nid, name)]
        value = self.model.param_value(nid, name)
        if ws.kind == "vec3_list":
            if len(tag) != len(value):
                grp = self._vec_groups[(nid, name)]
                dpg.delete_item(grp, children_only=True)
                self._fill_vec_list(nid, ws, grp, value, tag)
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

    def _show_problems(self) -> None:
        for nid, text_tag in self._error_text.items():
            msgs = list(self._structural.get(nid, []))
            for m in self._render_node_errors.get(nid, []):
                if m not in msgs:
                    msgs.append(m)
            dpg.set_value(text_tag, "\n".join(f"! {m}" for m in msgs))
            dpg.configure_item(text_tag, show=bool(msgs))
            warns = self._render_node_warnings.get(nid, [])
            dpg.set_value(self._warn_text[nid], "\n".join(f"warning: {m}" for m in warns))
            dpg.configure_item(self._warn_text[nid], show=bool(warns))
            cls = self.model.node_class(nid)
            cat = "_error" if msgs or cls is None else cls.category
            dpg.bind_item_theme(self._nodes[nid], self._title_themes.get(cat, self._title_themes["_default"]))

    # ========================================================= per-frame work
    def _poll_canvas(self) -> None:
        """Read what the user did on the canvas: moved nodes, changed the selection."""
        mouse_down = dpg.is_mouse_button_down(dpg.mvMouseButton_Left)
        if not mouse_down:
            moved = {}
            for nid, tag in self._nodes.items():
                p = [int(round(c)) for c in dpg.get_item_pos(tag)]
                if p != self._positions.get(nid):
                    moved[nid] = p
                    self._positions[nid] = p
            if moved:
                self.model.move_nodes(moved)
            # a drag ends once the button has stayed up for a moment: X events can lag
            # a frame behind, and a slider's last value may arrive after the release
            now = time.monotonic()
            if self._mouse_up_since is None:
                self._mouse_up_since, self._mouse_up_frames = now, 0
            self._mouse_up_frames += 1
            if self._mouse_up_frames >= 3 and now - self._mouse_up_since > 0.15:
                self.model.end_gesture()
        else:
            self._mouse_up_since = None
        sel_tags = set(dpg.get_selected_nodes("ig_canvas"))
        sel = [n for n, t in self._nodes.items() if t in sel_tags]
        if sel != self._dpg_selection:
            self._dpg_selection = sel
            self.model.select(sel)
            if sel:
                self._inspected = sel[0]

    def _poll_orbit(self) -> None:
        down = dpg.is_mouse_button_down(dpg.mvMouseButton_Left)
        if not down:
            self._orbit_from = None
            return
        mx, my = dpg.get_mouse_pos(local=False)
        if self._orbit_from is None:
            if dpg.is_item_hovered("ig_fig_img"):
                self._orbit_from = (mx, my)
            return
        dx, dy = mx - self._orbit_from[0], my - self._orbit_from[1]
        if dx or dy:
            v = self.model.graph.view
            self._try(self.model.set_view, coalesce=True, azimuth=round(v.azimuth - 0.4 * dx, 2),
                      elevation=round(float(np.clip(v.elevation + 0.4 * dy, -90, 90)), 2))
            self._orbit_from = (mx, my)

    def _request_render(self) -> None:
        g = self.model.graph
        insp = self._inspected if self._inspected in g.nodes else None
        outputs = [g.output] if g.output else []
        sel_out = None
        if insp is not None:
            cls = self.model.node_class(insp)
            ports = list(cls.outputs) if cls else []
            port = self._inspected_port.get(insp)
            if port not in ports:
                port = ports[0] if ports else None
                if port:
                    self._inspected_port[insp] = port
            if port:
                sel_out = f"{insp}.{port}"
                if sel_out not in outputs:
                    outputs.append(sel_out)
        size = self._preview_size()
        ssaa = self.preview_ssaa or g.settings.ssaa
        dpi = g.settings.dpi * size[0] / g.settings.size[0]
        # while the view is dragged (the G-buffer is redrawn every frame anyway) frames
        # may use each node's level of detail; once the drag ends the key changes and
        # the settled view is rendered in full.  A slider drag keeps full detail: the
        # G-buffer stays cached then.
        preview = self.model.gesture == ("view",)
        key = (self.model.revision, tuple(outputs), size, ssaa, preview)
        if key == self._requested:
            return
        self._requested = key
        self._sel_out = sel_out
        self._update_inspector(insp)
        if not outputs:
            dpg.set_value("ig_fig_info", "no figure output: add a Composite (or pick a node's Image output)")
            return
        self._make_textures(*size)
        self._last_serial = self.renderer.submit(g, size, outputs, ssaa=ssaa, dpi=dpi, preview=preview)
        dpg.set_value("ig_fig_info", "rendering...")

    def _update_inspector(self, insp: str | None) -> None:
        if insp is None:
            dpg.set_value("ig_sel_title", "No node selected")
            dpg.set_value("ig_sel_desc", "Click a node to see its outputs here.")
            for t in ("ig_sel_port", "ig_sel_use", "ig_sel_img"):
                dpg.configure_item(t, show=False)
            dpg.set_value("ig_sel_info", "")
            return
        spec = self.model.graph.nodes[insp]
        cls = self.model.node_class(insp)
        dpg.set_value("ig_sel_title", f"{insp}  ({spec.type})")
        dpg.set_value("ig_sel_desc", cls.description() if cls else "This node type is not installed.")
        ports = [f"{p}: {o.type}" for p, o in cls.outputs.items()] if cls else []
        dpg.configure_item("ig_sel_port", items=ports, show=bool(ports))
        port = self._inspected_port.get(insp)
        if port and cls:
            dpg.set_value("ig_sel_port", f"{port}: {cls.outputs[port].type}")
            is_fig = self.model.graph.output == f"{insp}.{port}"
            dpg.configure_item("ig_sel_use", show=cls.outputs[port].type in ("Image", "Mask", "Texture", "GBuffer") and not is_fig)

    def _apply_result(self, r) -> None:
        self.last_result = r
        self._render_node_errors = r.node_errors
        self._render_node_warnings = r.node_warnings
        self._show_problems()
        g = self.model.graph
        fig = g.output
        info = []
        if fig in r.floats and r.size == self._preview_wh:
            dpg.set_value("ig_tex_fig", r.floats[fig])
            ran = [n for n, c in r.run_counts.items() if c]
            info.append(f"{r.size[0]}x{r.size[1]}, ssaa {r.ssaa}: {1000 * r.seconds:.0f} ms"
                        + (f" (ran {', '.join(ran)})" if ran else " (all cached)"))
            if r.serial != self._last_serial:
                info.append("rendering newer edit...")
        elif fig in r.errors:
            info.append(f"figure not updated: {r.errors[fig]}")
        elif fig in r.summaries:
            info.append(f"the output is not an image: {r.summaries[fig]}")
        dpg.set_value("ig_fig_info", "\n".join(info))
        dpg.configure_item("ig_fig_info", color=_ERROR_RED if fig in r.errors else _INFO_GRAY)
        sel = getattr(self, "_sel_out", None)
        if sel:
            if sel in r.floats and r.size == self._preview_wh:
                dpg.set_value("ig_tex_sel", r.floats[sel])
                dpg.configure_item("ig_sel_img", show=True)
                dpg.set_value("ig_sel_info", "")
            elif sel in r.summaries:
                dpg.configure_item("ig_sel_img", show=False)
                dpg.set_value("ig_sel_info", r.summaries[sel])
                dpg.configure_item("ig_sel_info", color=_INFO_GRAY)
            elif sel in r.errors:
                dpg.set_value("ig_sel_info", r.errors[sel])
                dpg.configure_item("ig_sel_info", color=_ERROR_RED)
        else:
            dpg.configure_item("ig_sel_img", show=False)

    def step(self) -> None:
        """One frame: callbacks, canvas polling, model sync, previews, autosave, draw."""
        dpg.run_callbacks(dpg.get_callback_queue())
        self._poll_canvas()
        self._poll_orbit()
        if self._wheel_at and time.monotonic() - self._wheel_at > 0.4:
            self.model.end_gesture(("view",))
            self._wheel_at = 0.0
        if self.model.revision != self._synced_revision:
            self.sync()
        self._request_render()
        r = self.renderer.poll()
        if r is not None:
            self._apply_result(r)
        now = time.monotonic()
        if now - self._last_autosave > AUTOSAVE_EVERY:
            self._last_autosave = now
            try:
                self.model.autosave()
            except (InkgraphError, OSError) as e:
                self.status(f"autosave failed: {e}", "error")
        dpg.render_dearpygui_frame()
        self.frame += 1

    def wait_for_preview(self, timeout: float = 120.0) -> Any:
        """Step frames until the newest requested preview is shown (for scripts and tests).

        A view drag still going on (a wheel zoom closes 0.4 s after its last notch) is
        waited out, so what is returned is the settled, full-detail frame.
        """
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.step()
            settled = self.model.gesture != ("view",)
            if settled and self.last_result is not None and self.last_result.serial == self._last_serial and not self.renderer.busy:
                return self.last_result
            time.sleep(0.005)
        raise TimeoutError(f"no preview within {timeout} s")

    def screenshot(self, path: str | os.PathLike | None = None, frames: int = 3) -> np.ndarray:
        """The window as an ``(H, W, 4)`` uint8 array (and a PNG at ``path``)."""
        got: dict = {}
        dpg.output_frame_buffer(callback=lambda s, a: got.setdefault("buf", a))
        for _ in range(frames + 50):
            self.step()
            if "buf" in got:
                break
        buf = got["buf"]
        img = (np.clip(np.array(buf, np.float32).reshape(buf.get_height(), buf.get_width(), 4), 0, 1) * 255 + 0.5).astype(np.uint8)
        if path is not None:
            from ..imageio import write_image

            write_image(path, img)
        return img

    def run(self) -> None:
        """Run until the user quits."""
        self.running = True
        while self.running and dpg.is_dearpygui_running():
            self.step()

    def close(self) -> None:
        self.renderer.close()
        dpg.destroy_context()


def _snake(name: str) -> str:
    from .model import _snake as s

    return s(name)


def check_display() -> None:
    """Fail with one clear message when there is no X display to open a window on.

    (Without one, Dear PyGui's GLFW aborts the process.)

    Raises
    ------
    GPUError
    """
    if not sys.platform.startswith("linux"):
        return
    name = os.environ.get("DISPLAY", "")
    if not name:
        raise GPUError("the editor needs a display: DISPLAY is not set (run it in a desktop session, or under xvfb-run)")
    try:
        x11 = ctypes.CDLL(ctypes.util.find_library("X11") or "libX11.so.6")
    except OSError:
        return  # cannot check; let the window try
    x11.XOpenDisplay.restype = ctypes.c_void_p
    x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
    handle = x11.XOpenDisplay(name.encode())
    if not handle:
        raise GPUError(f"the editor cannot open display {name!r} (is the X server running?)")
    x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
    x11.XCloseDisplay(handle)


def run_editor(path: str | None = None, preview_size: tuple[int, int] | None = None, preview_ssaa: int = 2) -> int:
    """Open the editor window (``inkgraph edit``); returns when the user quits."""
    app = EditorApp(path, preview_size=preview_size, preview_ssaa=preview_ssaa)
    try:
        app.run()
    finally:
        app.close()
    return 0
