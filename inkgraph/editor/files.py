"""File actions: new, open, save, save as, the quit guard, recovery of autosaves and
the autosave timer, with their dialogs."""
from __future__ import annotations

import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import dearpygui.dearpygui as dpg

from ..errors import InkgraphError

if TYPE_CHECKING:
    from .app import EditorApp

__all__ = ["FileActions", "AUTOSAVE_EVERY"]

AUTOSAVE_EVERY = 3.0


class FileActions:
    """What File ▸ does, and asking before unsaved edits are lost."""

    def __init__(self, app: "EditorApp"):
        self.app = app
        self.model = app.model
        self._after_guard: Callable | None = None
        self._after_save: Callable | None = None
        self._last_autosave = time.monotonic()

    def build_dialogs(self) -> None:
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

    # --------------------------------------------------------------- files
    def open_file(self, path: str | os.PathLike, as_untitled: bool = False) -> bool:
        """Open a graph file (a preset opens untitled: saving asks for a name); it opens
        fitted to the canvas."""
        try:
            self.model.load(path, as_untitled=as_untitled)
        except InkgraphError as e:
            self.app.status(f"cannot open: {e}", "error")
            return False
        self.app.reset_views()
        g = self.model.graph
        self.app.status(f"opened {Path(path).name} ({len(g.nodes)} nodes, {len(g.links)} links)" + (" as an untitled copy" if as_untitled else ""), "ok")
        if self.model.pending_recovery is not None:
            rec = self.model.pending_recovery
            dpg.set_value("ig_recover_text", f"An autosave from {rec.when} holds edits to {self.model.path.name} that were never saved. "
                                             "Recover them (you can still undo), or discard the autosave?")
            dpg.configure_item("ig_recover", show=True)
        return True

    def offer_untitled_recovery(self) -> None:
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
            self.app.status("recovered the autosaved edits (Ctrl+Z undoes the recovery)", "ok")
        else:
            self.model.decline_recovery()
            self.app.status("autosave discarded")

    def new_graph(self) -> None:
        self.model.new()
        self.app.reset_views()
        self.app.status("new graph: add nodes from the palette")

    def save(self, path: str | os.PathLike | None = None) -> bool:
        """Save (to ``path``, or the graph's file; untitled asks for a name)."""
        if path is None and self.model.path is None:
            self.show_save_dialog()
            return False
        try:
            target = self.model.save(path)
        except InkgraphError as e:
            self.app.status(f"not saved: {e}", "error")
            return False
        except OSError as e:
            self.app.status(f"not saved: {path or self.model.path}: {e.strerror or e}", "error")
            return False
        self.app.status(f"saved {target}", "ok")
        return True

    def autosave_tick(self) -> None:
        now = time.monotonic()
        if now - self._last_autosave > AUTOSAVE_EVERY:
            self._last_autosave = now
            try:
                self.model.autosave()
            except (InkgraphError, OSError) as e:
                self.app.status(f"autosave failed: {e}", "error")

    # -------------------------------------------------------------- guards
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
                self.show_save_dialog()
                return
            if not self.save():
                return
        else:
            self.model.discard_recovery_file()
        action()

    def close_request(self, *args) -> None:
        self.guard(self.quit, "quitting")

    def quit(self) -> None:
        if not self.model.dirty:
            self.model.discard_recovery_file()
        self.app.running = False

    # ------------------------------------------------------------- dialogs
    def show_open_dialog(self) -> None:
        if self.model.path is not None:
            dpg.configure_item("ig_open_dialog", default_path=str(self.model.path.parent))
        dpg.show_item("ig_open_dialog")

    def show_save_dialog(self) -> None:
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
            after, self._after_save = self._after_save, None
            if after:
                after()
