"""The canvas: nodes with their pins, links, problems on the nodes, selection, moving
and fitting the graph to the visible canvas.

It mirrors the model: :meth:`CanvasView.sync` brings the nodes and links in line
with :attr:`EditorModel.graph` after any change; what the user does on the canvas
(moving, selecting, linking) goes back to the model.  The widgets inside a node
are the parameter panels' (:mod:`.panels`).  Positions pass through a
:class:`~.layout.CanvasTransform`, so a fitted graph keeps its own positions.
"""
from __future__ import annotations

import time
from typing import TYPE_CHECKING

import dearpygui.dearpygui as dpg

from ..graph import Link
from .layout import CanvasTransform, fit_transform
from .model import _snake, auto_layout
from .params import format_text_value, widget_specs
from .style import ERROR_RED, INFO_GRAY, WARN_AMBER, pin_shape, port_style

if TYPE_CHECKING:
    from .app import EditorApp

__all__ = ["CanvasView", "NODE_W", "LABEL_W"]

NODE_W = 100  # widget width inside nodes (presets space nodes 220 px apart)
LABEL_W = 76  # room for a parameter's name right of its widget
FIT_MARGIN = 8
ITEM_SPACING = 6  # the theme's mvStyleVar_ItemSpacing
_FIT_FRAMES = 30  # frames to wait for every node to have a size before fitting anyway


class CanvasView:
    """The node editor widget and what it shows.

    Attributes
    ----------
    nodes : dict
        Node id to its Dear PyGui node.
    attrs : dict
        ``(node, port, "in" | "out")`` to the pin's attribute.
    links : dict
        :class:`~inkgraph.graph.Link` to its Dear PyGui link.
    transform : CanvasTransform
        Graph positions to the canvas's (see :mod:`.layout`).
    """

    def __init__(self, app: "EditorApp"):
        self.app = app
        self.model = app.model
        self.nodes: dict[str, int] = {}
        self.attrs: dict[tuple[str, str, str], int] = {}
        self.links: dict[Link, int] = {}
        self.transform = CanvasTransform()
        self._node_types: dict[str, str] = {}
        self._attr_owner: dict[int, tuple[str, str, str]] = {}
        self._link_of: dict[int, Link] = {}
        self._error_text: dict[str, int] = {}
        self._warn_text: dict[str, int] = {}
        self._shown_pos: dict[str, list[int]] = {}  # where each node is shown (canvas grid px)
        self._selection: list[str] = []
        self._mouse_up_since: float | None = None
        self._mouse_up_frames = 0
        self._fit_wait: int | None = None  # frames left before a requested fit is done anyway
        self.structural: dict[str, list[str]] = {}
        self.general_problems: list[str] = []
        self.render_errors: dict[str, list[str]] = {}
        self.render_warnings: dict[str, list[str]] = {}

    def build(self, width: int, height: int) -> None:
        with dpg.node_editor(tag="ig_canvas", callback=self._on_link, delink_callback=self._on_delink,
                             minimap=True, minimap_location=dpg.mvNodeMiniMap_Location_BottomRight,
                             width=width, height=height):
            pass

    # ------------------------------------------------------------ syncing
    def reset(self) -> None:
        """Forget every node view (a new graph); the next sync rebuilds them, then fits."""
        for link_tag in list(self._link_of):
            dpg.delete_item(link_tag)
        self.links.clear()  # before the nodes: deleting a node deletes the links it still knows
        self._link_of.clear()
        for nid in list(self.nodes):
            self._delete_node_view(nid)
        self._selection = []
        self.render_errors = {}
        self.render_warnings = {}
        self.transform = CanvasTransform()
        self.request_fit()

    def _delete_node_view(self, nid: str) -> None:
        # Dear PyGui 2.3 can crash deleting a node whose output has several links
        # (it deletes them while iterating over them): remove its links first.
        for link, tag in list(self.links.items()):
            if nid in (link.src, link.dst):
                dpg.delete_item(tag)
                del self.links[link]
                del self._link_of[tag]
        dpg.delete_item(self.nodes.pop(nid))
        self._node_types.pop(nid, None)
        self._error_text.pop(nid, None)
        self._warn_text.pop(nid, None)
        self._shown_pos.pop(nid, None)
        for key in [k for k in self.attrs if k[0] == nid]:
            self._attr_owner.pop(self.attrs.pop(key), None)
        self.app.panels.forget_node(nid)

    def sync(self) -> None:
        """Bring nodes and links in line with the model (after any edit, undo or load)."""
        g = self.model.graph
        for nid in list(self.nodes):
            if nid not in g.nodes or g.nodes[nid].type != self._node_types.get(nid):
                self._delete_node_view(nid)
        for link, tag in list(self.links.items()):
            if link not in g.links:
                dpg.delete_item(tag)
                del self.links[link]
                del self._link_of[tag]
        layout = auto_layout(g)
        for nid, spec in g.nodes.items():
            if nid not in self.nodes:
                self._create_node_view(nid, spec, layout.get(nid))
            else:
                self._update_node_view(nid, spec)
        for link in g.links:
            if link not in self.links:
                a = self.attrs.get((link.src, link.src_port, "out"))
                b = self.attrs.get((link.dst, link.dst_port, "in"))
                if a is None or b is None:
                    continue
                tag = dpg.add_node_link(a, b, parent="ig_canvas")
                cls = self.model.node_class(link.src)
                ptype = cls.outputs[link.src_port].type if cls and link.src_port in cls.outputs else None
                if ptype is not None:
                    dpg.bind_item_theme(tag, self.app.themes.link(ptype))
                self.links[link] = tag
                self._link_of[tag] = link
        self.structural, self.general_problems = self.model.problems_by_node()
        self.show_problems()

    def _node_label(self, nid: str, type_name: str) -> str:
        return f"{type_name}   {nid}" if _snake(type_name) != nid else type_name

    def _create_node_view(self, nid: str, spec, auto_pos) -> None:
        cls = self.model.node_class(nid)
        pos = self.transform.to_view(spec.editor.get("pos") or auto_pos or [40, 40])
        label = self._node_label(nid, spec.type) + ("" if cls else "  (not installed)")
        with dpg.node(label=label, parent="ig_canvas", pos=pos, user_data=nid) as node:
            self.nodes[nid] = node
            self._node_types[nid] = spec.type
            self._shown_pos[nid] = list(pos)
            if cls is None:
                ins = sorted({l.dst_port for l in self.model.graph.links if l.dst == nid})
                outs = sorted({l.src_port for l in self.model.graph.links if l.src == nid})
                for p in ins:
                    self._add_pin(nid, p, "in", "Texture", False)
                for p in outs:
                    self._add_pin(nid, p, "out", "Texture", False)
                with dpg.node_attribute(attribute_type=dpg.mvNode_Attr_Static):
                    dpg.add_text(format_text_value(spec.params), wrap=NODE_W + LABEL_W, color=INFO_GRAY)
            else:
                for p, inp in cls.inputs.items():
                    self._add_pin(nid, p, "in", inp.type, inp.multiple, inp.required, inp.description)
                for p, out in cls.outputs.items():
                    self._add_pin(nid, p, "out", out.type, False, True, out.description)
                for ws in widget_specs(cls.Params):
                    with dpg.node_attribute(attribute_type=dpg.mvNode_Attr_Static):
                        self.app.panels.add_widget(nid, ws)
            with dpg.node_attribute(attribute_type=dpg.mvNode_Attr_Static):
                self._error_text[nid] = dpg.add_text("", color=ERROR_RED, wrap=NODE_W + LABEL_W, show=False)
                self._warn_text[nid] = dpg.add_text("", color=WARN_AMBER, wrap=NODE_W + LABEL_W, show=False)
        dpg.bind_item_theme(node, self.app.themes.title(cls.category if cls else None, error=cls is None))

    def _update_node_view(self, nid: str, spec) -> None:
        pos = spec.editor.get("pos")
        if pos is not None:
            shown = self.transform.to_view(pos)
            # a node the user dragged is where the pointer left it, not one rounding away
            if shown != self._shown_pos.get(nid) and self.transform.to_graph(self._shown_pos.get(nid, shown)) != list(pos):
                dpg.set_item_pos(self.nodes[nid], shown)
                self._shown_pos[nid] = shown
        self.app.panels.refresh_node(nid)

    def _add_pin(self, nid, port, kind, ptype, multiple, required=True, description="") -> None:
        rgb, shape = port_style(ptype)
        attr_type = dpg.mvNode_Attr_Input if kind == "in" else dpg.mvNode_Attr_Output
        with dpg.node_attribute(attribute_type=attr_type, shape=pin_shape(shape, not multiple)) as attr:
            text = f"{port}  {ptype}{'[]' if multiple else ''}{'' if required else '?'}"
            if kind == "out":
                size = dpg.get_text_size(text, font=self.app.font or 0) if self.app.glyphs else None
                tw = size[0] if size and size[0] > 0 else len(text) * 7.0
                dpg.add_text(text, color=rgb, indent=max(0, int(NODE_W + LABEL_W - tw)))
            else:
                dpg.add_text(text, color=rgb)
            if description:
                with dpg.tooltip(dpg.last_item()):
                    dpg.add_text(description, wrap=300)
        dpg.bind_item_theme(attr, self.app.themes.pin(ptype))
        self.attrs[(nid, port, kind)] = attr
        self._attr_owner[attr] = (nid, port, kind)

    def show_problems(self) -> None:
        """Each node's problems (structural and from its last run) in red, warnings in amber."""
        for nid, text_tag in self._error_text.items():
            msgs = list(self.structural.get(nid, []))
            for m in self.render_errors.get(nid, []):
                if m not in msgs:
                    msgs.append(m)
            dpg.set_value(text_tag, "\n".join(f"! {m}" for m in msgs))
            dpg.configure_item(text_tag, show=bool(msgs))
            warns = self.render_warnings.get(nid, [])
            dpg.set_value(self._warn_text[nid], "\n".join(f"warning: {m}" for m in warns))
            dpg.configure_item(self._warn_text[nid], show=bool(warns))
            cls = self.model.node_class(nid)
            dpg.bind_item_theme(self.nodes[nid], self.app.themes.title(cls.category if cls else None, error=bool(msgs) or cls is None))

    # ------------------------------------------------------- user actions
    def poll(self) -> None:
        """Read what the user did on the canvas: moved nodes, changed the selection."""
        if not dpg.is_mouse_button_down(dpg.mvMouseButton_Left):
            moved = {}
            for nid, tag in self.nodes.items():
                p = [int(round(c)) for c in dpg.get_item_pos(tag)]
                if p != self._shown_pos.get(nid):
                    self._shown_pos[nid] = p
                    moved[nid] = self.transform.to_graph(p)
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
        sel = [n for n, t in self.nodes.items() if t in sel_tags]
        if sel != self._selection:
            self._selection = sel
            self.model.select(sel)
            if sel:
                self.app.preview.inspect(sel[0])
        if self._fit_wait is not None:
            self._fit_when_drawn()

    def selected(self) -> tuple[list[str], list[Link]]:
        """The nodes and links selected on the canvas."""
        links = [self._link_of[l] for l in dpg.get_selected_links("ig_canvas") if l in self._link_of]
        tags = set(dpg.get_selected_nodes("ig_canvas"))
        return [n for n, tag in self.nodes.items() if tag in tags], links

    def clear_selection(self) -> None:
        dpg.clear_selected_links("ig_canvas")
        dpg.clear_selected_nodes("ig_canvas")

    def _on_link(self, sender, app_data, user_data=None) -> None:
        a, b = app_data
        ea, eb = self._attr_owner.get(a), self._attr_owner.get(b)
        if ea is None or eb is None:
            return
        if ea[2] == "in" and eb[2] == "out":
            ea, eb = eb, ea
        if not (ea[2] == "out" and eb[2] == "in"):
            self.app.status("refused: link an output pin (right side) to an input pin (left side)", "error")
            return
        self.app.link(f"{ea[0]}.{ea[1]}", f"{eb[0]}.{eb[1]}")

    def _on_delink(self, sender, app_data, user_data=None) -> None:
        link = self._link_of.get(app_data)
        if link is not None:
            self.model.disconnect(link)
            self.app.status(f"unlinked {link.from_str} -> {link.to_str}")

    # ------------------------------------------------------------ fitting
    def request_fit(self) -> None:
        """Fit the graph to the canvas once its nodes have been drawn (they need a size)."""
        self._fit_wait = _FIT_FRAMES

    def _fit_when_drawn(self) -> None:
        if not self.nodes:  # not synced yet (or an empty graph)
            if not self.model.graph.nodes:
                self._fit_wait = None
            return
        sizes = [dpg.get_item_rect_size(t) for t in self.nodes.values()]
        self._fit_wait -= 1
        drawn = self._grid_origin() is not None and all(s and s[0] > 0 and s[1] > 0 for s in sizes)
        if drawn or self._fit_wait <= 0:
            self._fit_wait = None
            self.fit()

    def fit(self) -> None:
        """Show every node inside the visible canvas (View > Fit graph, key F)."""
        origin = self._grid_origin()
        cx, cy, cw, ch = self.rect()
        if origin is None or not cw or not ch:
            return
        g = self.model.graph
        rects = {}
        for nid, tag in self.nodes.items():
            pos = g.nodes[nid].editor.get("pos") or self.transform.to_graph(self._shown_pos[nid])
            w, h = dpg.get_item_rect_size(tag)
            rects[nid] = (pos[0], pos[1], w, h)
        t = fit_transform(rects, (cw, ch), FIT_MARGIN)
        # fit_transform places the graph from the canvas's corner; the grid's origin
        # is where the user panned it
        self.transform = CanvasTransform(t.scale, (t.offset[0] + cx - origin[0], t.offset[1] + cy - origin[1]), t.yscale)
        for nid, (x, y, _, _) in rects.items():
            shown = self.transform.to_view((x, y))
            dpg.set_item_pos(self.nodes[nid], shown)
            self._shown_pos[nid] = shown

    # ----------------------------------------------------------- geometry
    def hovered(self) -> bool:
        return bool(dpg.is_item_hovered("ig_canvas"))

    def any_node_hovered(self) -> bool:
        return any(dpg.is_item_hovered(t) for t in self.nodes.values())

    def _grid_origin(self) -> tuple[float, float] | None:
        """Screen position of the canvas's grid origin (from a node drawn last frame)."""
        for tag in self.nodes.values():
            st = dpg.get_item_state(tag)
            if st.get("rect_min") and st.get("pos") is not None and st.get("visible", True):
                (sx, sy), (gx, gy) = st["rect_min"], st["pos"]
                return sx - gx, sy - gy
        return None

    def rect(self) -> tuple[int, int, int, int]:
        """Screen rectangle ``(x, y, w, h)`` of the canvas."""
        # Dear PyGui 2.3 reports no rect_min for a node editor: it sits right of the
        # palette, one item spacing apart, in the same row
        px, py = dpg.get_item_pos("ig_palette")
        pw = dpg.get_item_rect_size("ig_palette")[0]
        w, h = dpg.get_item_rect_size("ig_canvas")
        return int(px + pw + ITEM_SPACING), int(py), int(w), int(h)

    def mouse_graph_pos(self) -> list[int]:
        """The pointer in graph coordinates."""
        mx, my = dpg.get_mouse_pos(local=False)
        origin = self._grid_origin()
        if origin is None:
            x, y, _, _ = self.rect()
            origin = (x, y)
        return self.transform.to_graph((mx - origin[0], my - origin[1]))

    def center_graph_pos(self, size: tuple[int, int] = (210, 200)) -> list[int]:
        """Graph coordinates for a new node's top-left corner: the free place nearest the
        middle of the visible canvas where a node of about ``size`` pixels covers no
        other node (the middle itself when there is none)."""
        x, y, w, h = self.rect()
        origin = self._grid_origin() or (x, y)
        taken = []
        for nid, tag in self.nodes.items():
            (sx, sy), (sw, sh) = self._shown_pos[nid], dpg.get_item_rect_size(tag)
            taken.append((sx, sy, sx + (sw or size[0]), sy + (sh or size[1])))
        # candidates in canvas grid pixels, over the visible canvas, nearest the middle first
        gx0, gy0 = x - origin[0], y - origin[1]
        mid = (gx0 + w / 2 - size[0] / 2, gy0 + h / 2 - size[1] / 2)
        step = 20
        cands = [(gx0 + i, gy0 + j) for i in range(8, max(9, w - size[0]), step) for j in range(8, max(9, h - min(size[1], h // 2)), step)]
        cands.sort(key=lambda c: (c[0] - mid[0]) ** 2 + (c[1] - mid[1]) ** 2)
        pad = 10
        for cx, cy in cands:
            if all(cx + size[0] + pad <= a or cx >= c + pad or cy + size[1] + pad <= b or cy >= d + pad for a, b, c, d in taken):
                return self.transform.to_graph((cx, cy))
        pos = self.transform.to_graph(mid)
        used = {tuple(s.editor.get("pos", ())) for s in self.model.graph.nodes.values()}
        while tuple(pos) in used:
            pos = [pos[0] + 30, pos[1] + 30]
        return pos
