"""Drives the real editor window through its own widgets' callbacks (run by
tests/test_editor_e2e.py in a subprocess, with DISPLAY on a private Xvfb).

usage: python editor_driver.py GRAPH OUT_DIR
       python editor_driver.py --fig01 GRAPH OUT_DIR   (a 1920x1080 window: see main_hd)
       python editor_driver.py --bundles GRAPH OUT_DIR (bundle list and handles: see main_bundles)

Opens GRAPH, drags HatchLayer 'hatch' spacing to 10 with its slider's callback,
adds a HatchLayer from the palette, tries a refused link and makes a good one
through the node editor's link callback, saves through the Save As dialog's
callback, and writes into OUT_DIR: saved.json, preview.npy (the figure as
shown), selected.npy (the new node's ink output as shown), screenshot.png and
report.json (status messages, preview request, where the preview sits).
"""
from __future__ import annotations

import inspect
import json
import sys
from pathlib import Path

import numpy as np

import dearpygui.dearpygui as dpg

from inkgraph.editor.app import EditorApp


def call(cb, sender, app_data=None, user_data=None):
    """Call a callback as Dear PyGui does: with as many of its three arguments as it takes."""
    params = inspect.signature(cb).parameters.values()
    if any(p.kind == p.VAR_POSITIONAL for p in params):
        n = 3
    else:
        n = len([p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)])
    return cb(*(sender, app_data, user_data)[:n])


def fire(item, value=None):
    """Do what Dear PyGui does when the user changes ``item``: set it, call its callback."""
    if value is not None:
        dpg.set_value(item, value)
    app_data = dpg.get_value(item) if value is not None else None
    call(dpg.get_item_callback(item), item, app_data, dpg.get_item_user_data(item))


def pointer_or_none(report: dict):
    """An X pointer for real input (XTEST), or None with the reason in ``report["pointer"]``
    (no libXtst: the callback-driven checks still run)."""
    try:
        from inkgraph.editor.xinput import XPointer

        return XPointer()
    except Exception as e:
        report["pointer"] = f"unavailable: {e}"
        return None


def main(graph: str, out_dir: str) -> int:
    out = Path(out_dir)
    app = EditorApp(graph, preview_size=(200, 150), preview_ssaa=1, recovery_root=out / "recovery", size=(1600, 960))
    report: dict = {}
    try:
        app.wait_for_preview()
        report["runs_first"] = app.renderer.run_counts()

        # a slider drag on the hatching spacing: three steps, one undo step
        tag, _ = app.panels.widgets[("hatch", "spacing")]
        for v in (8.0, 9.0, 10.0):
            fire(tag, v)
            app.step()
        app.wait_for_preview()
        report["runs_after_drag"] = app.renderer.run_counts()

        # add a node from the palette
        button = next(b for b, name, _, _ in app._palette_items if name == "HatchLayer")
        fire(button)
        app.step()
        new_id = app.preview.inspected
        report["new_id"] = new_id

        # a refused link (a Mesh into a GBuffer input), then the real one, dragged on the canvas
        canvas_cb = dpg.get_item_callback("ig_canvas")
        call(canvas_cb, "ig_canvas", (app.canvas.attrs[("iso", "mesh", "out")], app.canvas.attrs[(new_id, "gbuffer", "in")]))
        app.step()
        call(canvas_cb, "ig_canvas", (app.canvas.attrs[("gbuffer", "gbuffer", "out")], app.canvas.attrs[(new_id, "gbuffer", "in")]))
        app.step()
        result = app.wait_for_preview()
        fig = app.model.graph.output
        np.save(out / "preview.npy", result.images[fig])
        sel = f"{new_id}.ink"
        if sel in result.images:
            np.save(out / "selected.npy", result.images[sel])
        report.update(size=list(result.size), ssaa=result.ssaa, dpi=result.dpi, errors=result.errors,
                      node_errors=result.node_errors, links_shown=len(app.canvas.links))

        # save through the Save As dialog
        dialog_cb = dpg.get_item_callback("ig_save_dialog")
        call(dialog_cb, "ig_save_dialog", {"file_path_name": str(out / "saved.json")})
        app.step()
        report["dirty_after_save"] = app.model.dirty
        report["title"] = dpg.get_viewport_title()

        for _ in range(3):
            app.step()
        shot = app.screenshot(out / "screenshot.png")
        report["screenshot_shape"] = list(shot.shape)
        report["canvas_rect"] = list(app.canvas_rect())
        report["figure_rect"] = [int(c) for c in dpg.get_item_rect_min("ig_fig_img")]
        report["node_rects"] = {n: [int(c) for c in dpg.get_item_rect_min(t)] + [int(c) for c in dpg.get_item_rect_size(t)]
                                for n, t in app.canvas.nodes.items()}
        report["messages"] = app.messages

        # delete the G-buffer node, whose output has three links, then undo (the
        # view deletes links before nodes: Dear PyGui 2.3 can crash otherwise)
        app.model.delete_nodes(["gbuffer"])
        app.step()
        report["after_delete"] = {"nodes": sorted(app.canvas.nodes), "links": len(app.canvas.links)}
        call(dpg.get_item_callback("ig_menu_undo"), "ig_menu_undo")
        app.step()
        report["after_undo"] = {"nodes": sorted(app.canvas.nodes), "links": len(app.canvas.links),
                                "dpg_links": len(dpg.get_item_children("ig_canvas", 0))}

        # real pointer input (XTEST): orbit by dragging the figure, zoom with the wheel,
        # drag a hatching slider; each gesture is one undo step
        pointer = pointer_or_none(report)
        if pointer is not None:
            vx, vy = dpg.get_viewport_pos()

            def at(item, fx=0.5, fy=0.5):
                (x, y), (w, h) = dpg.get_item_rect_min(item), dpg.get_item_rect_size(item)
                return vx + x + w * fx, vy + y + h * fy

            def drag(start, end, button=1, steps=10):
                pointer.move(*start)
                app.step()
                pointer.button(button, True)
                app.step()
                for i in range(1, steps + 1):
                    pointer.move(start[0] + (end[0] - start[0]) * i / steps, start[1] + (end[1] - start[1]) * i / steps)
                    app.step()
                pointer.button(button, False)
                for _ in range(3):
                    app.step()

            undo_before = len(app.model._undo)
            x, y = at("ig_fig_img")
            drag((x, y), (x + 50, y + 25))
            v = app.model.graph.view
            report["after_orbit"] = {"azimuth": v.azimuth, "elevation": v.elevation, "undo_label": app.model.undo_label,
                                     "undo_steps": len(app.model._undo) - undo_before}
            pointer.move(x, y)
            app.step()
            pointer.button(4, True)
            pointer.button(4, False)
            for _ in range(3):
                app.step()
            report["after_wheel"] = {"zoom": app.model.graph.view.zoom}
            app.wait_for_preview()
            runs = app.renderer.run_counts()
            undo_before = len(app.model._undo)
            slider = app.panels.widgets[(new_id, "width")][0]
            sx, sy = at(slider, 0.1)
            drag((sx, sy), (sx + 60, sy))
            app.wait_for_preview()
            after = app.renderer.run_counts()
            report["after_slider"] = {"width": app.model.graph.nodes[new_id].params.get("width"),
                                      "undo_label": app.model.undo_label, "undo_steps": len(app.model._undo) - undo_before,
                                      "reran": {n: after[n] - runs.get(n, 0) for n in after}}

            # drag links pin to pin: a refused one (Mesh into GBuffer), then a good one
            def pin(nid, port, kind):
                text = dpg.get_item_children(app.canvas.attrs[(nid, port, kind)], 1)[0]
                (tx, ty), (tw, th) = dpg.get_item_rect_min(text), dpg.get_item_rect_size(text)
                (nx, _), (nw, _) = dpg.get_item_rect_min(app.canvas.nodes[nid]), dpg.get_item_rect_size(app.canvas.nodes[nid])
                return vx + (nx + nw if kind == "out" else nx), vy + ty + th / 2

            seen = len(app.messages)
            drag(pin("iso", "mesh", "out"), pin(new_id, "gbuffer", "in"))
            # the status bar also confirms frames as they come back: the refusal is the error
            report["pointer_refused"] = next((m for m in app.messages[seen:] if m[0] == "error"), None)
            drag(pin("ssao", "ao", "out"), pin(new_id, "ao", "in"))
            report["pointer_link"] = {"undo_label": app.model.undo_label,
                                      "linked": any(l.from_str == "ssao.ao" and l.to_str == f"{new_id}.ao" for l in app.model.graph.links),
                                      "shown": len(app.canvas.links)}

            # keyboard shortcuts: Ctrl+Z undoes the link just made, Ctrl+Y redoes it
            def chord(*keys):
                seen = len(app.messages)
                for k in keys:
                    pointer.key(k, True)
                    app.step()
                for k in reversed(keys):
                    pointer.key(k, False)
                    app.step()
                for _ in range(30):  # X events reach the window a frame or two later
                    if len(app.messages) > seen:
                        break
                    app.step()

            pointer.move(*at("ig_fig_img"))
            app.step()
            chord("Control_L", "z")
            undone = not any(l.to_str == f"{new_id}.ao" for l in app.model.graph.links)
            chord("Control_L", "y")
            redone = any(l.to_str == f"{new_id}.ao" for l in app.model.graph.links)
            report["keys"] = {"undone": undone, "redone": redone, "links_shown": len(app.canvas.links)}
            pointer.close()

        # the quit guard: an unsaved edit, a close request, Cancel, then Discard
        app.running = True
        fire(app.panels.widgets[("hatch", "lit")][0], 0.7)
        app.step()
        app.model.autosave()
        recovery = app.model.recovery_path
        report["recovery_written"] = recovery.exists()
        app.files.close_request()
        app.step()
        report["guard_shown"] = bool(dpg.is_item_shown("ig_guard"))
        report["guard_text"] = dpg.get_value("ig_guard_text")
        fire("ig_guard_cancel")
        app.step()
        report["running_after_cancel"] = app.running
        app.files.close_request()
        fire("ig_guard_discard")
        app.step()
        report["running_after_discard"] = app.running
        report["recovery_after_discard"] = recovery.exists()
    finally:
        (out / "report.json").write_text(json.dumps(report, indent=2))
        app.close()
    return 0


def find_button(parent, label):
    """The button labelled ``label`` among ``parent``'s descendants."""
    for kids in dpg.get_item_children(parent).values():
        for k in kids:
            if dpg.get_item_type(k).endswith("mvButton") and dpg.get_item_label(k) == label:
                return k
            found = find_button(k, label)
            if found is not None:
                return found
    return None


def main_hd(graph: str, out_dir: str) -> int:
    """fig01 in a 1920x1080 window: opened fitted, the fit key, plane widgets, the
    status bar's confirmations and a Shift+drag of a plane on the figure."""
    from inkgraph.editor import planes as pl

    out = Path(out_dir)
    app = EditorApp(graph, preview_size=(200, 190), preview_ssaa=1, recovery_root=out / "recovery", size=(1920, 1080))
    report: dict = {}

    def rects():
        return {n: [int(c) for c in dpg.get_item_rect_min(t)] + [int(c) for c in dpg.get_item_rect_size(t)]
                for n, t in app.canvas.nodes.items()}

    try:
        app.wait_for_preview(300)
        for _ in range(3):
            app.step()
        report["canvas_rect"] = list(app.canvas_rect())
        report["node_rects"] = rects()
        report["dirty_after_open"] = app.model.dirty

        # a slider change: the status bar names what re-ran and how long
        fire(app.panels.widgets[("hatch", "spacing")][0], 9.0)
        app.step()
        app.wait_for_preview(120)
        report["status_after_slider"] = app.messages[-1]

        # the plane widgets, through their callbacks
        rows = app.panels.widgets[("planes", "planes")][0]
        steps = {}
        fire(rows[0]["offset"], -10.0)
        app.step()
        steps["offset"] = app.model.param_value("planes", "planes")
        fire(app.panels.widgets[("planes", "planes")][0][1]["flip"])
        app.step()
        steps["flip"] = app.model.param_value("planes", "planes")
        app.model.end_gesture()
        fire(find_button(app.panels._groups[("planes", "planes")], "+ plane"))
        app.step()
        steps["add"] = app.model.param_value("planes", "planes")
        steps["rows_after_add"] = len(app.panels.widgets[("planes", "planes")][0])
        fire(app.panels.widgets[("planes", "planes")][0][2]["remove"])
        app.step()
        steps["remove"] = app.model.param_value("planes", "planes")
        steps["rows_after_remove"] = len(app.panels.widgets[("planes", "planes")][0])
        # plane 2 edited as a free plane (point and normal rows), then put back on the z axis
        fire(app.panels.widgets[("planes", "planes")][0][1]["axis"], "free")
        app.step()
        row = app.panels.widgets[("planes", "planes")][0][1]
        steps["free_rows"] = sorted(k for k in row if k in ("point", "normal", "offset"))
        fire(row["normal"], [0.0, 0.6, -0.8])
        app.step()
        steps["free_normal"] = app.model.param_value("planes", "planes")[1]
        app.model.end_gesture()
        fire(app.panels.widgets[("planes", "planes")][0][1]["axis"], "z")
        app.step()
        steps["back_to_z"] = app.model.param_value("planes", "planes")[1]
        steps["rows_back_to_z"] = sorted(k for k in app.panels.widgets[("planes", "planes")][0][1] if k in ("point", "normal", "offset"))
        report["plane_steps"] = steps
        app.wait_for_preview(120)
        report["status_after_planes"] = app.messages[-1]
        call(dpg.get_item_callback("ig_save_dialog"), "ig_save_dialog", {"file_path_name": str(out / "fig01_saved.json")})
        app.step()

        pointer = pointer_or_none(report)
        if pointer is None:
            return 0
        vx, vy = dpg.get_viewport_pos()

        # Shift+drag on the figure, along the picked plane's normal as drawn on screen
        fire(app.panels.widgets[("planes", "planes")][0][0]["pick"])
        app.step()
        result = app.last_result
        cam = result.camera
        plane = app.model.param_value("planes", "planes")[0]
        n = np.asarray(plane["normal"], float) / np.linalg.norm(plane["normal"])
        p0 = cam.center - ((cam.center - np.asarray(plane["point"], float)) @ n) * n

        def project(p):
            c = cam.proj @ cam.view @ np.append(p, 1.0)
            return np.array([(c[0] / c[3] + 1) / 2 * 200, (1 - c[1] / c[3]) / 2 * 190])

        along = project(p0 + n) - project(p0)
        along /= np.linalg.norm(along)
        drag_px = (along * 24).round().tolist()
        (ix, iy), (iw, ih) = dpg.get_item_rect_min("ig_fig_img"), dpg.get_item_rect_size("ig_fig_img")
        x0, y0 = vx + ix + iw / 2, vy + iy + ih / 2
        undo_before = len(app.model._undo)
        pointer.move(x0, y0)
        app.step()
        pointer.key("Shift_L", True)
        for _ in range(3):
            app.step()
        pointer.button(1, True)
        app.step()
        for i in (1, 2, 3):
            pointer.move(x0 + drag_px[0] * i / 3, y0 + drag_px[1] * i / 3)
            for _ in range(2):
                app.step()
        lod_during = app.preview.policy.asked.preview if app.preview.policy.asked else None
        pointer.button(1, False)
        pointer.key("Shift_L", False)
        for _ in range(5):
            app.step()
        app.wait_for_preview(120)
        after = app.model.param_value("planes", "planes")[0]
        expected_mm = pl.drag_to_mm(cam.view, cam.proj, (200, 190), plane, tuple(drag_px), center=cam.center)
        report["plane_drag"] = {"before": plane, "after": after, "drag_px": drag_px, "expected_mm": expected_mm,
                                "expected": pl.move_along_normal(plane, round(expected_mm, 1)),
                                "undo_steps": len(app.model._undo) - undo_before, "undo_label": app.model.undo_label,
                                "lod_during": lod_during, "settled_preview": app.last_result is not None and
                                app.preview.policy.asked.preview, "status": app.messages[-1]}

        # pan the canvas away with a middle drag, then F brings every node back
        cx, cy, cw, ch = app.canvas_rect()
        sx, sy = vx + cx + cw * 0.5, vy + cy + 12
        pointer.move(sx, sy)
        for _ in range(3):  # the X server delivers XTEST events asynchronously: let a frame see the
            app.step()      # pointer over the empty canvas before the press (it raced under load)
        pointer.button(2, True)
        for _ in range(3):
            app.step()
        for i in range(1, 11):
            pointer.move(sx - 60 * i, sy + 20 * i)
            app.step()
        pointer.button(2, False)
        for _ in range(3):
            app.step()
        report["rects_panned"] = rects()
        pointer.move(vx + cx + cw / 2, vy + cy + ch / 2)
        app.step()
        seen = len(app.messages)
        pointer.key("f", True)
        app.step()
        pointer.key("f", False)
        for _ in range(30):
            app.step()
            if len(app.messages) > seen:
                break
        for _ in range(2):
            app.step()
        report["rects_after_fit_key"] = rects()
        report["fit_message"] = app.messages[-1]
        report["dirty_after_fit"] = app.model.undo_label
        pointer.close()

        # another graph in the same window: the canvas is rebuilt (it crashed deleting
        # the old links twice) and fitted again
        from inkgraph.resources import presets_root

        opened = app.open_file(presets_root() / "hatched_brain.json", as_untitled=True)
        for _ in range(6):
            app.step()
        report["second_open"] = {"opened": opened, "nodes": sorted(app.canvas.nodes), "links": len(app.canvas.links),
                                 "rects": rects(), "message": app.messages[-1]}
    finally:
        report.setdefault("messages", app.messages)
        (out / "report_hd.json").write_text(json.dumps(report, indent=2))
        app.close()
    return 0


def main_bundles(graph: str, out_dir: str) -> int:
    """Streamlines through a selection sphere, FiberRender and an Annotate scale bar: the
    bundle list (a row's pattern edited through its combo), the handles drawn over the
    figure, the selection sphere's and the scale reference's handles dragged with the
    real pointer, and a ruler Ctrl+dragged on the graph's cutting plane."""
    from inkgraph.editor import handles as hd

    out = Path(out_dir)
    app = EditorApp(graph, preview_size=(200, 190), preview_ssaa=1, recovery_root=out / "recovery", size=(1600, 960))
    report: dict = {}
    try:
        app.wait_for_preview()
        for _ in range(3):
            app.step()
        panel = app.bundles
        report["bundles"] = {"target": panel.target, "rows": list(panel.rows),
                             "shown": {n: {f: dpg.get_value(t[f]) for f in ("emphasis", "pattern", "width", "gray", "color")}
                                       for n, t in panel.rows.items()},
                             "drawn": {n: dpg.get_value(t["drawn"]) for n, t in panel.rows.items()}}
        fire(panel.rows["af_l"]["pattern"], "dashed")
        app.step()
        report["after_pattern"] = {"bundles": app.model.param_value("fibers", "bundles"), "undo_label": app.model.undo_label,
                                   "dirty": app.model.dirty}
        app.wait_for_preview()
        for _ in range(3):
            app.step()
        report["after_pattern"]["status"] = app.messages[-1]
        report["after_pattern"]["drawn"] = dpg.get_value(panel.rows["af_l"]["drawn"])

        cam = app.last_result.camera
        report["camera"] = {"view": cam.view.tolist(), "proj": cam.proj.tolist(), "center": cam.center.tolist()}
        report["handles"] = [dict(d, xy=list(d["xy"]) if d["xy"] else None) for d in app.preview.overlay.drawn]
        shot = app.screenshot(out / "bundles_screenshot.png")
        report["figure_rect"] = [int(c) for c in dpg.get_item_rect_min("ig_fig_img")]
        np.save(out / "bundles_preview.npy", app.last_result.images[app.model.graph.output])
        report["screenshot_shape"] = list(shot.shape)

        pointer = pointer_or_none(report)
        if pointer is None:
            return 0
        vx, vy = dpg.get_viewport_pos()
        fx, fy = dpg.get_item_rect_min("ig_fig_img")

        def drag_handle(label, delta, along=hd.drag_point):
            app.wait_for_preview()
            for _ in range(3):
                app.step()
            cam = app.last_result.camera
            d = next(d for d in app.preview.overlay.drawn if d["label"].startswith(label))
            h = next(h for h in app.preview.overlay.handles if h.label == d["label"])
            view_before = app.model.graph.view.model_dump()
            undo_before = len(app.model._undo)
            x0, y0 = vx + fx + d["xy"][0], vy + fy + d["xy"][1]
            pointer.move(x0, y0)
            app.step()
            pointer.button(1, True)
            app.step()
            for i in (1, 2, 3, 4):
                pointer.move(x0 + delta[0] * i / 4, y0 + delta[1] * i / 4)
                for _ in range(2):
                    app.step()
            pointer.button(1, False)
            for _ in range(6):
                app.step()
            app.wait_for_preview()
            return {"start": list(h.world), "xy": list(d["xy"]),
                    "expected": hd._rounded(along(cam.view, cam.proj, (200, 190), h.world if along is hd.drag_point else h, delta)),
                    "px_per_mm": cam.px_per_mm, "view_unchanged": app.model.graph.view.model_dump() == view_before,
                    "undo_steps": len(app.model._undo) - undo_before, "undo_label": app.model.undo_label,
                    "status": app.messages[-1]}

        sphere = drag_handle("select.regions[0]", (24.0, -12.0))
        sphere["after"] = app.model.param_value("select", "regions")[0]["center"]
        report["sphere_drag"] = sphere

        # its outline, grabbed below the centre and dragged 10 px further out: a larger sphere
        app.wait_for_preview()
        for _ in range(3):
            app.step()
        cam = app.last_result.camera
        d = next(d for d in app.preview.overlay.drawn if d["label"].startswith("select.regions[0]"))
        h = next(h for h in app.preview.overlay.handles if h.label == d["label"])
        press = (d["xy"][0], d["xy"][1] + d["radius"])
        undo_before = len(app.model._undo)
        x0, y0 = vx + fx + press[0], vy + fy + press[1]
        pointer.move(x0, y0)
        app.step()
        pointer.button(1, True)
        app.step()
        for i in (1, 2, 3, 4):
            pointer.move(x0, y0 + 10 * i / 4)
            for _ in range(2):
                app.step()
        pointer.button(1, False)
        for _ in range(6):
            app.step()
        app.wait_for_preview()
        # the pointer lands on whole screen pixels: expect the drag the window saw
        press_seen = (round(x0) - vx - fx, round(y0) - vy - fy)
        r = hd.drag_radius(cam.view, cam.proj, (200, 190), h, press_seen, (press_seen[0], press_seen[1] + 10))
        report["rim_drag"] = {"before": h.radius, "after": app.model.param_value("select", "regions")[0]["radius"],
                              "expected": hd.resized_value([{"radius": h.radius}], h, r)[0]["radius"],
                              "screen_radius_after": hd.screen_radius(cam.view, cam.proj, (200, 190), h.world, r),
                              "radius_px": d["radius"], "center": app.model.param_value("select", "regions")[0]["center"],
                              "undo_steps": len(app.model._undo) - undo_before, "undo_label": app.model.undo_label,
                              "status": app.messages[-1]}
        ref = drag_handle("annotate.scale_reference", (-20.0, 0.0))
        ref["after"] = app.model.param_value("annotate", "scale_reference")
        report["reference_drag"] = ref

        # a 30 mm slab (crop to slab) across the sphere, normal anterior (+y: to the left on
        # screen from this side), its point 40 mm below the sphere's centre (z does not move
        # the slab): its handle dragged 10 px to the left moves the slab anterior
        c = app.model.param_value("select", "regions")[0]["center"]
        app.set_param("select", "slab", {"point": [c[0], c[1], c[2] - 40.0], "normal": [0.0, 1.0, 0.0], "thickness": 30.0})
        app.model.end_gesture()
        slab = drag_handle("select.slab", (-10.0, 0.0), along=hd.drag_slab)
        slab["after"] = app.model.param_value("select", "slab")
        report["slab_drag"] = slab

        # the ruler: Ctrl+drag from (40, 60) to (70, 80) of the figure, on the sagittal plane
        app.wait_for_preview()
        cam = app.last_result.camera
        undo_before = len(app.model._undo)
        x0, y0 = vx + fx + 40, vy + fy + 60
        pointer.move(x0, y0)
        app.step()
        pointer.key("Control_L", True)
        for _ in range(3):
            app.step()
        pointer.button(1, True)
        app.step()
        for i in (1, 2, 3):
            pointer.move(x0 + 10 * i, y0 + 20 * i / 3)
            for _ in range(2):
                app.step()
        pointer.button(1, False)
        pointer.key("Control_L", False)
        for _ in range(4):
            app.step()
        report["ruler"] = {"ruler": app.preview.overlay.ruler, "drawn": app.preview.overlay.ruler_drawn,
                           "status": app.messages[-1], "camera": {"view": cam.view.tolist(), "proj": cam.proj.tolist()},
                           "view_unchanged": app.model.graph.view.azimuth == 0.0, "undo_steps": len(app.model._undo) - undo_before}
        app.screenshot(out / "ruler_screenshot.png")
        pointer.close()
    finally:
        report.setdefault("messages", app.messages)
        (out / "report_bundles.json").write_text(json.dumps(report, indent=2))
        app.close()
    return 0


if __name__ == "__main__":
    if sys.argv[1] == "--fig01":
        sys.exit(main_hd(sys.argv[2], sys.argv[3]))
    if sys.argv[1] == "--bundles":
        sys.exit(main_bundles(sys.argv[2], sys.argv[3]))
    sys.exit(main(sys.argv[1], sys.argv[2]))
