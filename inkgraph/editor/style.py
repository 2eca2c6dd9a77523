"""The editor's colours and Dear PyGui themes: pins and links by port type (from the
port type registry, :mod:`inkgraph.porttypes`, so a plugin's types have theirs),
title bars by node category."""
from __future__ import annotations

import colorsys
import hashlib

import dearpygui.dearpygui as dpg

from ..porttypes import PORT_TYPES

__all__ = ["CATEGORY_COLOR", "ERROR_RED", "WARN_AMBER", "INFO_GRAY", "OK_GREEN", "Themes", "pin_shape",
           "port_style", "port_styles", "category_color"]

#: Title-bar colour of the built-in node categories, in the order the palette lists
#: them (a plugin's own category gets a colour made from its name).
CATEGORY_COLOR = {
    "Sources": (52, 104, 72),
    "Geometry": (120, 84, 44),
    "Rendering": (44, 78, 130),
    "Shading": (86, 64, 130),
    "Stylisation": (128, 56, 80),
    "Fibers": (40, 110, 100),
    "Output": (120, 104, 36),
}
DEFAULT_PORT = ((190, 190, 190), "circle")
DEFAULT_TITLE = (70, 74, 86)
ERROR_RED = (235, 90, 90)
WARN_AMBER = (235, 180, 80)
INFO_GRAY = (170, 170, 170)
OK_GREEN = (120, 200, 120)


def port_style(type_name: str) -> tuple[tuple[int, int, int], str]:
    """Colour and pin shape of a port type, as its registry entry declares them (grey
    circle for a type that is not registered: a node type not installed)."""
    t = PORT_TYPES.get(type_name)
    return (tuple(t.color), t.pin_shape) if t is not None else DEFAULT_PORT


def port_styles() -> dict[str, tuple[tuple[int, int, int], str]]:
    """Every registered port type's colour and pin shape, in registry order (the
    palette's legend)."""
    return {name: port_style(name) for name in PORT_TYPES}


def category_color(category: str | None) -> tuple[int, int, int]:
    """A category's title-bar colour: the built-in table's, or one made from the name
    (a plugin's categories: stable from run to run, muted like the built-in ones)."""
    if category in CATEGORY_COLOR:
        return CATEGORY_COLOR[category]
    if not category:
        return DEFAULT_TITLE
    hue = int(hashlib.sha256(category.encode()).hexdigest()[:4], 16) / 0xFFFF
    r, g, b = colorsys.hls_to_rgb(hue, 0.33, 0.45)
    return int(r * 255), int(g * 255), int(b * 255)


def pin_shape(name: str, filled: bool) -> int:
    return {
        ("circle", True): dpg.mvNode_PinShape_CircleFilled, ("circle", False): dpg.mvNode_PinShape_Circle,
        ("quad", True): dpg.mvNode_PinShape_QuadFilled, ("quad", False): dpg.mvNode_PinShape_Quad,
        ("triangle", True): dpg.mvNode_PinShape_TriangleFilled, ("triangle", False): dpg.mvNode_PinShape_Triangle,
    }[(name, filled)]


def _lighter(rgb, by: int) -> tuple[int, ...]:
    return tuple(min(255, c + by) for c in rgb)


class Themes:
    """The window theme and one theme per pin, link and title-bar colour (made once, in a
    Dear PyGui context)."""

    def __init__(self):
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
        self._pins: dict[str, int] = {}
        self._links: dict[str, int] = {}
        self._titles: dict[str, int] = {}
        self._buttons: dict[str, int] = {}

    def pin(self, type_name: str) -> int:
        if type_name not in self._pins:
            rgb, _ = port_style(type_name)
            with dpg.theme() as t:
                with dpg.theme_component(dpg.mvAll):
                    dpg.add_theme_color(dpg.mvNodeCol_Pin, rgb, category=dpg.mvThemeCat_Nodes)
                    dpg.add_theme_color(dpg.mvNodeCol_PinHovered, _lighter(rgb, 50), category=dpg.mvThemeCat_Nodes)
            self._pins[type_name] = t
        return self._pins[type_name]

    def link(self, type_name: str) -> int:
        if type_name not in self._links:
            rgb, _ = port_style(type_name)
            with dpg.theme() as t:
                with dpg.theme_component(dpg.mvAll):
                    dpg.add_theme_color(dpg.mvNodeCol_Link, tuple(int(c * 0.8) for c in rgb), category=dpg.mvThemeCat_Nodes)
                    dpg.add_theme_color(dpg.mvNodeCol_LinkHovered, rgb, category=dpg.mvThemeCat_Nodes)
                    dpg.add_theme_color(dpg.mvNodeCol_LinkSelected, (255, 255, 255), category=dpg.mvThemeCat_Nodes)
            self._links[type_name] = t
        return self._links[type_name]

    def title(self, category: str | None, error: bool = False) -> int:
        """A node's theme: its category's title bar, or red with a red outline."""
        key = "_error" if error else (category or "_default")
        if key not in self._titles:
            rgb = (150, 40, 40) if error else category_color(None if key == "_default" else key)
            with dpg.theme() as t:
                with dpg.theme_component(dpg.mvAll):
                    dpg.add_theme_color(dpg.mvNodeCol_TitleBar, rgb, category=dpg.mvThemeCat_Nodes)
                    dpg.add_theme_color(dpg.mvNodeCol_TitleBarHovered, _lighter(rgb, 20), category=dpg.mvThemeCat_Nodes)
                    dpg.add_theme_color(dpg.mvNodeCol_TitleBarSelected, _lighter(rgb, 40), category=dpg.mvThemeCat_Nodes)
                    if error:
                        dpg.add_theme_color(dpg.mvNodeCol_NodeOutline, ERROR_RED, category=dpg.mvThemeCat_Nodes)
            self._titles[key] = t
        return self._titles[key]

    def palette_button(self, category: str) -> int:
        if category not in self._buttons:
            rgb = category_color(category)
            with dpg.theme() as t:
                with dpg.theme_component(dpg.mvButton):
                    dpg.add_theme_color(dpg.mvThemeCol_Button, tuple(int(c * 0.75) for c in rgb))
                    dpg.add_theme_color(dpg.mvThemeCol_ButtonHovered, rgb)
                    dpg.add_theme_color(dpg.mvThemeCol_ButtonActive, _lighter(rgb, 30))
                    dpg.add_theme_style(dpg.mvStyleVar_ButtonTextAlign, 0.0, 0.5)
            self._buttons[category] = t
        return self._buttons[category]
