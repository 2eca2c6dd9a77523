"""The node editor: ``inkgraph edit [GRAPH]``.

Three layers, each tested on its own: :mod:`.model` (the graph being edited, undo,
selection, validation, files; no window, no GL), :mod:`.render_thread` (a thread
owning its GL context that renders previews through the executor's cache) and
:mod:`.app` (the Dear PyGui window, a thin view over the other two, in parts:
:mod:`.canvas`, :mod:`.panels`, :mod:`.preview`, :mod:`.files`).  The view's logic
that needs no window is in :mod:`.policy` (when to ask for a frame, at which level of
detail), :mod:`.layout` (fitting the graph to the canvas) and :mod:`.planes` (plane
edits, a drag in the preview to millimetres along a plane's normal).
"""
from __future__ import annotations

from .model import Command, EditorModel, Recovery, auto_layout, recovery_dir

__all__ = ["EditorModel", "Command", "Recovery", "auto_layout", "recovery_dir", "RenderThread", "run_editor"]


def __getattr__(name):  # the render thread and the window load on first use
    if name == "RenderThread":
        from .render_thread import RenderThread

        return RenderThread
    if name == "run_editor":
        from .app import run_editor

        return run_editor
    raise AttributeError(name)
