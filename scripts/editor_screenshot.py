"""Take the editor screenshot of the docs (docs/editor.png): a preset loaded, a node
selected, the preview rendered.

usage: python scripts/editor_screenshot.py [GRAPH] [-o docs/editor.png] [--select NODE]
       [--size WxH] [--pan DX,DY]

Needs an X display (``xvfb-run -s "-screen 0 1920x1080x24" python scripts/...``).
With ``--pan`` the canvas is panned by a real middle-button drag sent through the
XTEST extension (libXtst), as a user would.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import dearpygui.dearpygui as dpg

from inkgraph.editor.app import EditorApp
from inkgraph.editor.xinput import XPointer
from inkgraph.executor import parse_size
from inkgraph.resources import presets_root


def _frames(app, n):
    for _ in range(n):
        app.step()
        time.sleep(0.01)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("graph", nargs="?", default=str(presets_root() / "hatched_brain.json"))
    p.add_argument("-o", dest="out", default="docs/editor.png")
    p.add_argument("--select", default="hatch", help="node whose outputs the side panel shows")
    p.add_argument("--size", default="1920x1080", help="window size")
    p.add_argument("--pan", default="", help="pan the canvas by DX,DY pixels (middle-button drag)")
    a = p.parse_args(argv)
    w, h = parse_size(a.size)
    app = EditorApp(a.graph, preview_ssaa=2, recovery_root=Path(tempfile.mkdtemp(prefix="inkgraph-shot-")), size=(w, h))
    try:
        _frames(app, 5)
        if a.pan:
            dx, dy = (int(v) for v in a.pan.split(","))
            vx, vy = dpg.get_viewport_pos()
            cx, cy, cw, ch = app.canvas_rect()
            x0, y0 = vx + cx + cw * 0.6, vy + cy + ch * 0.75
            xt = XPointer()
            xt.move(x0, y0)
            _frames(app, 3)
            xt.button(2, True)
            _frames(app, 3)
            for i in range(1, 21):
                xt.move(x0 + dx * i / 20, y0 + dy * i / 20)
                _frames(app, 1)
            xt.button(2, False)
            _frames(app, 3)
        if a.select in app.model.graph.nodes:
            app.preview.inspect(a.select)
        app.wait_for_preview(300)
        _frames(app, 5)
        app.screenshot(a.out)
        print(f"wrote {a.out}")
    finally:
        app.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
