"""Vector output (issue 17): strokes as SVG and PDF, matching the raster render."""
from __future__ import annotations

import os
import re
import warnings

import numpy as np
import pytest
from PIL import Image

from inkgraph import testing
from inkgraph.nodes import FiberRender
from inkgraph.values import StrokeGroup, StrokesData
from inkgraph.vector import simplified, simplify_polylines, write_vector
from inkgraph.vector.check import compare_to_raster, rasterize_svg
from inkgraph.vector.svg import svg_text

from test_cli import _check_error, run
from conftest import ball_graph


def _distance_to_polyline(points, line):
    best = np.full(len(points), np.inf)
    for a, b in zip(line[:-1], line[1:]):
        d = b - a
        q = points - a
        t = np.clip((q @ d) / max(d @ d, 1e-12), 0, 1)
        best = np.minimum(best, np.linalg.norm(q - t[:, None] * d, axis=1))
    return best


def test_simplified_polylines_stay_within_the_tolerance_and_keep_their_ends():
    rng = np.random.default_rng(3)
    lines = [np.c_[np.linspace(0, 50, n), 5 * np.sin(np.linspace(0, 6, n)) + rng.normal(0, 0.05, n)] for n in (2, 3, 40, 400)]
    offsets = np.concatenate([[0], np.cumsum([len(l) for l in lines])])
    pts, off = simplify_polylines(np.concatenate(lines), offsets, 0.25)
    assert len(off) == len(offsets) and len(pts) < 0.5 * offsets[-1]
    for k, line in enumerate(lines):
        s = pts[off[k] : off[k + 1]]
        assert np.array_equal(s[0], line[0]) and np.array_equal(s[-1], line[-1])
        assert _distance_to_polyline(line, s).max() <= 0.25 + 1e-9
    # the 400-point wave keeps its shape: it is not cut down to its chord
    assert off[4] - off[3] > 10


def test_a_written_svg_holds_its_polylines_simplified_within_a_quarter_pixel(tmp_path):
    x = np.linspace(0.0, 100.0, 1001)
    nearly_straight = np.c_[x, 50.0 + 0.1 * np.sin(x)]       # never 0.25 px off its chord
    wave = np.c_[x, 20.0 + 2.0 * np.sin(x / 5.0)]
    path = tmp_path / "s.svg"
    write_vector(path, StrokesData((120, 80), [StrokeGroup.from_polylines("fibers", "lines", [nearly_straight, wave], 1.0)]))
    d = re.search(r'<path id="fibers-ink-1"[^>]* d="([^"]+)"', path.read_text()).group(1)
    subpaths = [np.array(p.split(), float).reshape(-1, 2) for p in d.split("M")[1:]]
    assert [len(p) for p in subpaths][0] == 2 and 10 < len(subpaths[1]) < 100
    assert _distance_to_polyline(wave, subpaths[1]).max() <= 0.25 + 0.01   # two decimals written


def test_svg_holds_one_path_per_style_in_named_layers_at_the_dpi_size():
    lines = [np.array([[10.0, 20.0 + 8 * i], [90.0, 20.0 + 8 * i]]) for i in range(5)]
    strokes = StrokesData((100, 80), [
        StrokeGroup.from_polylines("hatch", "lines", lines, 4.0, color=(0, 0, 0)),
        StrokeGroup("stipple", "dots", np.array([[30.0, 70.0], [60.0, 70.0]]), [0], 6.0, color=(0, 0, 0)),
    ], dpi=300)
    text = svg_text(strokes)
    assert text.count("<path") == 2 and "<image" not in text
    assert re.search(r'<g id="hatch" inkscape:groupmode="layer" inkscape:label="hatch">', text)
    assert 'id="stipple"' in text
    assert 'width="8.467mm" height="6.773mm"' in text     # 100 x 80 px at 300 dpi
    img = rasterize_svg(text, (100, 80))
    ink = img < 128
    # each line is 4 px wide, each dot 6 px across
    col = ink[:60, 50]
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, col, 0])))[::2]
    assert list(runs) == [4] * 5
    assert ink[70, 27:34].sum() == 6 and ink[67:74, 60].sum() == 6 and not ink[70, 45]


def test_pdf_is_a_vector_page_of_the_figure_size(tmp_path):
    line = StrokeGroup.from_polylines("hatch", "lines", [np.array([[0.0, 0.0], [300.0, 150.0]])], 2.0, color=(0, 0, 0))
    path = tmp_path / "f.pdf"
    write_vector(path, StrokesData((300, 150), [line], dpi=150))
    data = path.read_bytes()
    assert data.startswith(b"%PDF-") and b"/Image" not in data
    assert re.search(rb"/MediaBox \[ ?0 0 144 72 ?\]", data)   # 2 x 1 inch


def test_the_pdfs_paths_paint_what_the_svg_shows():
    """The PDF's drawing (its paths handed to cairo as whole arrays) paints the SVG's ink:
    polylines of 2 and 3 points each in its place, an outline filled, dots as discs."""
    import cairocffi

    from inkgraph.vector.pdf import draw_strokes

    lines = [np.array([[10.0, 10.0 + 12 * i], [70.0, 10.0 + 12 * i], [70.0, 14.0 + 12 * i]])[: 2 + i % 2] for i in range(4)]
    square = np.array([[85.0, 10.0], [110.0, 10.0], [110.0, 35.0], [85.0, 35.0], [85.0, 10.0]])
    dots = np.array([[15.0 + 20 * i, 70.0] for i in range(5)])
    strokes = StrokesData((120, 80), [
        StrokeGroup.from_polylines("hatch", "lines", lines, 3.0, color=(0, 0, 0)),
        StrokeGroup.from_polylines("cut", "fills", [square], 0.0, color=(0, 0, 0)),
        StrokeGroup("stipple", "dots", dots, [0], 6.0, color=(0, 0, 0)),
    ])
    surface = cairocffi.ImageSurface(cairocffi.FORMAT_RGB24, 120, 80)
    draw_strokes(cairocffi.Context(surface), strokes)
    pdf = np.frombuffer(bytes(surface.get_data()), np.uint8).reshape(80, 120, 4)[..., 1] < 128
    svg = rasterize_svg(svg_text(strokes), (120, 80)) < 128
    assert pdf.sum() > 900 and (pdf != svg).sum() <= 0.02 * svg.sum()
    assert [pdf[70, 10 + 20 * i : 21 + 20 * i].sum() for i in range(5)] == [6] * 5   # each dot 6 px across
    assert pdf[10 + 12 * 3 : 15 + 12 * 3, 70].sum() >= 4 and not pdf[10 + 12 * 2 + 3, 70]   # only the 3-point lines turn down


def _cross_marks(gl, depth_gap):
    """Two crossing fibers, a horizontal one ``depth_gap`` mm in front of a vertical one."""
    t = np.linspace(-40, 40, 41)
    front = np.stack([np.full_like(t, -depth_gap), t, np.zeros_like(t)], 1)
    back = np.stack([np.zeros_like(t), np.zeros_like(t), t], 1)
    s = testing.make_streamlines([front, back])
    cam = testing.camera([s.bounds, np.array([[-20, -40, -40], [20, 40, 40.0]])], (160, 160), {"projection": "orthographic"})
    from inkgraph.nodes._vector_marks import fiber_marks

    node = FiberRender({"width": 6, "core": 0.34, "halo_depth": 6.0, "depth_cue": 0})
    out = testing.run_node(node, camera=cam, streamlines=s)
    groups = fiber_marks(node, gl, "fibers", {"streamlines": s}, out, None)
    for g in groups:
        g.color = (1.0, 1.0, 1.0) if g.paint == "paper" else (0.0, 0.0, 0.0)
    vector = rasterize_svg(svg_text(StrokesData((160, 160), groups)), (160, 160)) < 128
    raster = testing.read(out["fibers"])[..., 0] > 127
    return vector, raster


@pytest.mark.parametrize("depth_gap,gap", [(15.0, True), (0.5, False)])
def test_a_fiber_cuts_a_gap_into_a_fiber_behind_it_as_in_the_raster(gl, depth_gap, gap):
    vector, raster = _cross_marks(gl, depth_gap)
    col = int(np.argmax(vector.sum(axis=0)))   # the vertical (back) line
    row = int(np.argmax(vector.sum(axis=1)))   # the horizontal (front) line
    assert vector[row, col - 3 : col + 4].any()    # the front line is whole
    # the back line in the two pixels above and below the front line's 2-pixel core:
    # gapped (as in the raster) only when it lies far behind
    beside = np.r_[vector[row - 2 : row, col], vector[row + 2 : row + 4, col]]
    assert (not beside.any()) if gap else beside.all()
    assert np.array_equal(beside, np.r_[raster[row - 2 : row, col], raster[row + 2 : row + 4, col]])
    assert vector[row - 20, col] and vector[row + 20, col]
    assert (vector != raster).mean() < 0.01


def test_fig01_small_svg_matches_the_raster_render(capsys, tmp_path, gl):
    svg, png = tmp_path / "fig.svg", tmp_path / "fig.png"
    for out in (svg, png):
        code, _, err = run(capsys, "render", "fig01_in_situ", "-o", out, "--size", "320x304")
        assert code == 0, err
    text = svg.read_text()
    assert "<image" not in text
    assert text.count("<use") > text.count("<defs>") == 1    # a fiber slab's halos and core share one path
    layers = re.findall(r'<g id="([^"]+)" inkscape:groupmode="layer"', text)
    assert layers == ["hatch", "cut-mask", "stipple", "cut-contour", "fibers"]
    m = compare_to_raster(rasterize_svg(svg, (320, 304)), np.asarray(Image.open(png).convert("L")))
    assert m["blocks"] > 30
    assert m["blocks_within"] >= 0.9, m
    assert m["vector_near"] >= 0.85 and m["raster_near"] >= 0.85, m


def test_bad_vector_requests_are_one_error_line_and_no_file(capsys, write_graph, tmp_path):
    g = write_graph(ball_graph())
    _check_error(capsys, ["render", g, "-o", tmp_path / "fig.eps"], "unsupported image extension '.eps' (use .png, .tif, .tiff, .svg or .pdf)",
                 tmp_path / "fig.eps")
    _check_error(capsys, ["render", g, "-o", tmp_path / "fig.svg", "--stereo", "anaglyph"],
                 "vector output does not support --stereo anaglyph", tmp_path / "fig.svg")
    _check_error(capsys, ["render", g, "-o", tmp_path / "missing" / "fig.pdf"], "fig.pdf", tmp_path / "missing" / "fig.pdf")
    _check_error(capsys, ["render", g, "-o", tmp_path / "fig.pdf", "--plotter"], "--plotter writes an .svg file", tmp_path / "fig.pdf")


def test_plotter_svg_holds_only_visible_ink_pen_by_pen(tmp_path):
    pytest.importorskip("vpype")
    from inkgraph.vector.plotter import plotter_document

    hatch = StrokeGroup.from_polylines("hatch", "lines", [np.array([[10.0, 50.0], [190.0, 50.0]]),
                                                           np.array([[190.0, 60.0], [10.0, 60.0]])], 1.0, color=(0.55,) * 3)
    vertical = [np.array([[100.0, 10.0], [100.0, 90.0]])]
    halo = StrokeGroup.from_polylines("fibers", "lines", vertical, 10.0, paint="paper", color=(1.0, 1.0, 1.0))
    core = StrokeGroup.from_polylines("fibers", "lines", vertical, 2.0, paint="fiber_ink", color=(0.0, 0.0, 0.0))
    dots = StrokeGroup("stipple", "dots", np.array([[20.0, 20.0], [100.0, 50.0]]), [0], 3.0, color=(0.0, 0.0, 0.0))
    strokes = StrokesData((200, 100), [hatch, dots, halo, core], dpi=96)
    doc, travel = plotter_document(strokes)
    assert len(doc.layers) == 2                       # the gray pen and the black pen
    gray = [np.c_[l.real, l.imag] for l in doc.layers[1]]
    # the halo cut both hatch lines where the fiber crosses them: four pieces, none within 5 px of x = 100
    assert len(gray) == 4 and all(np.abs(g[:, 0] - 100).min() >= 4.5 for g in gray)
    black = [np.c_[l.real, l.imag] for l in doc.layers[2]]
    # the fiber's core and one stipple circle (the other dot lies under the halo)
    assert len(black) == 2 and travel["pen_up_after_px"] <= travel["pen_up_before_px"]
    path = tmp_path / "p.svg"
    write_vector(path, strokes, plotter=True)
    text = path.read_text()
    assert "<image" not in text and 'inkscape:label="pen 1 (#8c8c8c)"' in text


def test_a_graded_mask_keeps_its_gray_levels_and_a_thin_line_stays_one_fill():
    from inkgraph.vector import mask_outlines

    ramp = np.tile(np.linspace(0.0, 1.0, 64, dtype=np.float32), (40, 1))   # gray values, as on a sliced plane
    groups = mask_outlines(ramp, 0.5, "slice")
    assert [g.coverage for g in groups] == [0.25, 0.5, 0.75, 1.0]
    for g in groups:   # each band's fill starts where the ramp passes its level
        lo = g.coverage - 0.125
        assert abs(g.points[:, 0].min() - lo * 63) <= 1.0
    line = np.zeros((40, 64), np.float32)
    line[19, :] = 0.6
    line[20, :] = 1.0
    line[21, :] = 0.4                                                        # an anti-aliased contour line
    groups = mask_outlines(line, 0.5, "contour")
    assert len(groups) == 1 and groups[0].coverage == 1.0
    # rows 19 and 20 are ink: their pixels span y = 19 .. 21
    assert groups[0].points[:, 1].min() == 19.0 and groups[0].points[:, 1].max() == 21.0


def test_a_node_without_marks_hands_on_its_inputs_marks_with_a_warning(capsys, tmp_path, monkeypatch):
    from inkgraph.nodes import Annotate

    # Annotate has its marks (tests/test_vector_annotations.py): without them it stands for a plugin's node
    monkeypatch.delattr(Annotate, "marks")
    svg = tmp_path / "fig.svg"
    code, _, err = run(capsys, "render", "fig_bundles", "-o", svg, "--size", "160x152")
    assert code == 0, err
    assert "warning: node 'annotate' (Annotate) has no vector marks" in err
    text = svg.read_text()
    assert 'id="fibers"' in text and 'id="hatch"' in text


def test_a_montage_preset_in_vector_output_is_its_own_view_with_a_warning(capsys, tmp_path):
    svg = tmp_path / "m.svg"
    code, _, err = run(capsys, "render", "fig_montage", "-o", svg, "--size", "96x90")
    assert code == 0, err
    assert "settings.views 'lateral,posterior,superior' (a montage) is not drawn in vector output" in err
    assert 'viewBox="0 0 96 90"' in svg.read_text()


def test_a_context_bundle_is_drawn_thinner_lighter_and_without_halos(gl):
    from inkgraph.nodes._vector_marks import fiber_marks
    from inkgraph.values import StreamlinesData

    t = np.linspace(-40, 40, 41)
    a = np.stack([np.zeros_like(t), t, np.zeros_like(t)], 1)
    b = a + [0.0, 0.0, 20.0]
    s = StreamlinesData(np.concatenate([a, b]).astype(np.float32), np.array([0, 41]), np.array([41, 41]),
                        bundle=np.array([0, 1], np.int32), bundle_names=("focus", "ctx"))
    cam = testing.camera([s.bounds], (160, 160), {"projection": "orthographic"})
    node = FiberRender({"width": 6, "core": 0.5, "halo_depth": 6.0, "depth_cue": 0, "context_gray": 0.55,
                        "bundles": {"ctx": {"emphasis": "context"}}})
    out = testing.run_node(node, camera=cam, streamlines=s)
    groups = fiber_marks(node, gl, "fibers", {"streamlines": s}, out, None)
    cores = [g for g in groups if g.paint == "fiber_ink"]
    halos = [g for g in groups if g.paint == "paper"]
    by_y = {round(float(g.points[:, 1].mean())): g for g in cores}
    focus, ctx = by_y[max(by_y)], by_y[min(by_y)]          # the context bundle lies higher (smaller y)
    assert focus.width == pytest.approx(3.0) and focus.coverage == 1.0
    assert ctx.width == pytest.approx(6 * 0.5 * 0.75) and ctx.coverage == pytest.approx(0.45)
    assert halos and all(h.points is focus.points for h in halos)   # only the focus bundle has halos


def test_the_cli_writes_a_pdf_page_and_a_plotter_svg_of_a_hatched_ball(capsys, write_graph, tmp_path):
    g = write_graph(ball_graph())
    pdf, plot, png = tmp_path / "ball.pdf", tmp_path / "ball.svg", tmp_path / "ball.png"
    for out, extra in ((pdf, ["--dpi", "192"]), (png, ["--dpi", "192"])):
        code, _, err = run(capsys, "render", g, "-o", out, "--size", "160x128", *extra)
        assert code == 0, err
    data = pdf.read_bytes()
    assert data.startswith(b"%PDF-") and b"/Image" not in data
    assert re.search(rb"/MediaBox \[ ?0 0 60 48 ?\]", data)   # 160 x 128 px at 192 dpi: 60 x 48 pt
    pytest.importorskip("vpype")
    code, _, err = run(capsys, "render", g, "-o", plot, "--size", "160x128", "--plotter")
    assert code == 0, err
    text = plot.read_text()
    assert 'inkscape:label="pen 1 (#000000)"' in text and "<image" not in text and "fill=\"#" not in text
    # the pen (1 px) draws the hatching where the raster has it
    from scipy import ndimage

    assert run(capsys, "render", g, "-o", png, "--size", "160x128")[0] == 0
    raster_ink = np.asarray(Image.open(png).convert("L")) < 128
    drawn = rasterize_svg(text.encode(), (160, 128)) < 200
    near = ndimage.distance_transform_edt(~raster_ink)[drawn] <= 2
    assert drawn.sum() > 200 and near.mean() >= 0.85, (drawn.sum(), near.mean())


def test_the_hatched_balls_rim_where_lines_merge_is_ink_in_the_svg_too(capsys, write_graph, tmp_path):
    g = write_graph(ball_graph())
    svg, png = tmp_path / "ball.svg", tmp_path / "ball.png"
    for out in (svg, png):
        assert run(capsys, "render", g, "-o", out, "--size", "160x128")[0] == 0
    m = compare_to_raster(rasterize_svg(svg, (160, 128)), np.asarray(Image.open(png).convert("L")))
    # towards the rim the lines lie closer than their width and merge: without that region as a
    # fill only a third of the raster's ink had vector ink near it
    assert m["blocks_within"] >= 0.9 and m["vector_near"] >= 0.85 and m["raster_near"] >= 0.85, m


def test_hatch_strokes_are_judged_whole_as_the_rasters_stroke_pass_judges_them(capsys, tmp_path):
    """HatchLayer drops strokes shorter than min_length widths; its strokes are connected line
    pixels.  Judged per contour piece, the vector file dropped pieces of longer strokes (the
    blocks of fig_experts_activation's hatching within 0.08 of the raster's: 0.82)."""
    svg, png = tmp_path / "h.svg", tmp_path / "h.png"
    for out in (svg, png):
        code, _, err = run(capsys, "render", "fig_experts_activation", "-o", out, "--output", "hatch.ink", "--size", "320x304")
        assert code == 0, err
    m = compare_to_raster(rasterize_svg(svg, (320, 304)), np.asarray(Image.open(png).convert("L")))
    assert m["blocks_within"] >= 0.95 and m["raster_near"] >= 0.93, m


def test_a_halos_fade_lightens_the_hatch_lines_in_gray_steps_as_the_raster_does(gl):
    from inkgraph.nodes import GBuffer, HatchLayer
    from inkgraph.nodes._hatch_curves import FADE_LEVELS, hatch_curves

    mesh = testing.quad(normal=(-1, 0, 0), half=50)
    cam = testing.camera([mesh.bounds], (160, 160), {"projection": "orthographic", "zoom": 2.0})
    gb = testing.run_node(GBuffer(), camera=cam, meshes=[mesh])["gbuffer"]
    halo = np.zeros((160, 160), np.float32)
    halo[:, 80:] = 1.0                     # a full halo over the right half, none on the left
    node = HatchLayer({"spacing": 8.0, "width": 2.0, "directions": [(0.0, 0.0, 1.0)], "ao_guided": False,
                       "zoom_adapt": "continuous", "halo_thin": 0.0, "halo_fade": 0.625})
    raster = testing.read(testing.run_node(node, camera=cam, gbuffer=gb, halo=testing.texture(halo))["ink"])[..., 0] / 255.0
    groups = hatch_curves(node.params, cam, gl.read_texture(gb.position).astype(np.float32), None, halo, node.spacing_mm(cam))
    lines = [g for g in groups if g.kind == "lines"]
    assert sorted(g.coverage for g in lines) == [3 / FADE_LEVELS, 1.0]   # 1 - 0.625 right, full ink left
    for g in lines:
        x = g.points[:, 0]
        side = slice(82, 158) if g.coverage < 1 else slice(2, 78)
        assert ((x > 79) if g.coverage < 1 else (x < 81)).all() and np.ptp(x) > 60   # a piece joins the next at x = 80
        # the raster's lines there are that light: their darkest pixels are the group's ink
        assert raster[20:140, side].max() == pytest.approx(g.coverage, abs=0.01)


def _presets():
    from inkgraph.graphfile import presets

    return [p.name for p in presets()]


@pytest.mark.skipif(not os.environ.get("INKGRAPH_SLOW_TESTS"), reason="slow: every preset rendered twice (INKGRAPH_SLOW_TESTS=1)")
@pytest.mark.parametrize("name", _presets())
def test_every_preset_as_svg_matches_its_raster(tmp_path, name):
    """Each preset's own view at 467x444 (a montage preset's panels are raster-only)."""
    from inkgraph.executor import Executor, FrameRequest
    from inkgraph.graphfile import load_graph
    from inkgraph.output import render_to_file

    graph = load_graph(name)
    if graph.settings.stereo != "none":
        pytest.skip("an anaglyph has no vector output")
    ex = Executor(graph)
    request = FrameRequest.make(graph, size=(467, 444))
    svg, png = tmp_path / "fig.svg", tmp_path / "fig.png"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # a montage preset's views: a warning
        for out in (png, svg):
            render_to_file(ex, request, out)
    m = compare_to_raster(rasterize_svg(svg, request.size), np.asarray(Image.open(png).convert("L")))
    assert m["blocks_within"] >= 0.9 and m["vector_near"] >= 0.85 and m["raster_near"] >= 0.85, m


# ------------------------------------------------- per-bundle fiber styles (patterns, gray, orientation)
def _line_marks(gl, node, lines, cam, bundle=None, names=None, composite=None):
    """FiberRender's marks of ``lines`` (and, with ``composite`` params, a Composite's colours
    for them and its raster image); the raster's fibers texture too."""
    from inkgraph.nodes import Composite
    from inkgraph.nodes._vector_marks import composite_marks, fiber_marks
    from inkgraph.values import StreamlinesData

    s = testing.make_streamlines(lines)
    if bundle is not None:
        s = StreamlinesData(s.points, s.offsets, s.lengths, bundle=np.asarray(bundle, np.int32), bundle_names=tuple(names))
    out = testing.run_node(node, camera=cam, streamlines=s)
    groups = fiber_marks(node, gl, "fibers", {"streamlines": s}, out, None)
    if composite is None:
        for g in groups:
            g.color = (1.0, 1.0, 1.0) if g.paint == "paper" else (0.0, 0.0, 0.0)
        return groups, out, None
    comp = Composite(composite)
    inputs = {"layers": [], "fibers": out["fibers"], "fiber_depth": out["depth"], "fiber_color": out["color"]}
    groups = composite_marks(comp, gl, "image", inputs, {}, lambda v, **kw: groups if v is out["fibers"] else [])
    image = testing.run_node(comp, camera=cam, **inputs)["image"]
    return groups, out, testing.read(image)[..., :3]


def _rgb(groups, size):
    import io
    import cairosvg

    png = cairosvg.svg2png(bytestring=svg_text(StrokesData(size, groups)).encode(), output_width=size[0], output_height=size[1])
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


@pytest.mark.parametrize("pattern", ["dashed", "dotted"])
def test_a_patterned_bundle_has_the_rasters_gaps_along_its_line(gl, pattern):
    t = np.linspace(-40, 40, 41)
    line = np.stack([np.zeros_like(t), t, np.zeros_like(t) + 0.3], 1)   # off the pixel grid's edges
    cam = testing.camera([np.array([[-20, -40, -40], [20, 40, 40.0]])], (160, 160), {"projection": "orthographic"})
    node = FiberRender({"width": 6, "core": 0.5, "halo_depth": 0, "depth_cue": 0, "pattern": pattern, "dash_length": 8})
    groups, out, _ = _line_marks(gl, node, [line], cam)
    vector = rasterize_svg(svg_text(StrokesData((160, 160), groups)), (160, 160)) < 128
    raster = testing.read(out["fibers"])[..., 0] > 127
    row = int(np.argmax(raster.sum(axis=1)))
    on = raster[row]
    # the raster's pattern: dashes 4.8 of 8 px, dots 1.6 of 4 px, along the line
    assert 0.2 < on[30:130].mean() < 0.7 and np.count_nonzero(np.diff(on[30:130].astype(int)) == 1) >= 12
    assert (vector[row] != on).sum() <= 2, (vector[row].astype(int), on.astype(int))
    assert abs(int(vector.sum()) - int(raster.sum())) <= 0.1 * raster.sum()
    assert (vector != raster).sum() <= 0.15 * raster.sum()


def test_an_oblique_dashed_lines_dashes_end_square_as_the_rasters(gl):
    t = np.linspace(-40, 40, 41)
    line = np.stack([np.zeros_like(t), t, 0.6 * t + 0.3], 1)
    cam = testing.camera([np.array([[-20, -40, -40], [20, 40, 40.0]])], (160, 160), {"projection": "orthographic"})
    node = FiberRender({"width": 6, "core": 0.5, "halo_depth": 0, "depth_cue": 0, "pattern": "dashed", "dash_length": 8})
    groups, out, _ = _line_marks(gl, node, [line], cam)
    cores = [g for g in groups if g.paint == "fiber_ink"]
    assert [g.cap for g in cores] == ["butt"] and len(cores[0].offsets) - 1 >= 15   # one path of 15+ dashes
    assert 'stroke-linecap="butt"' in svg_text(StrokesData((160, 160), groups))
    vector = rasterize_svg(svg_text(StrokesData((160, 160), groups)), (160, 160)) < 128
    raster = testing.read(out["fibers"])[..., 0] > 127
    # the corners of each dash: round caps (drawn short to end at the cut) missed 32 pixels
    assert raster.sum() > 200 and (vector != raster).sum() <= 12, (vector != raster).sum()


def test_orientation_colours_straight_x_y_z_lines_red_green_blue_as_the_raster(gl):
    t = np.linspace(-30, 30, 31)
    z = np.zeros_like(t)
    lines = [np.stack([t, z - 20, z], 1), np.stack([z + 20, t, z], 1), np.stack([z, z + 20, t], 1)]
    cam = testing.camera([np.array([[-40, -40, -40], [40, 40, 40.0]])], (160, 160),
                         {"projection": "orthographic", "azimuth": 40, "elevation": 25})
    node = FiberRender({"width": 6, "core": 0.5, "halo_depth": 0, "depth_cue": 0, "color": "orientation"})
    groups, out, image = _line_marks(gl, node, lines, cam, composite={"style": "screen"})
    cores = [g for g in groups if g.paint == "fiber_ink"]
    assert sorted(g.color for g in cores) == [(0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0)]   # one path per colour
    svg = _rgb(groups, (160, 160))
    # where the raster's line is one pure colour, the SVG has that colour
    for k, c in enumerate(np.eye(3)):
        want = np.all(np.abs(image.astype(int) - c * 255) <= 8, axis=2)
        assert want.sum() > 50
        px = svg[want].astype(int)
        others = np.delete(px, k, axis=1).max(axis=1)
        got = px[:, k] - others >= 100                 # that channel, not the others (edges blend with paper)
        assert got.mean() >= 0.95, (k, got.mean())
        assert (svg[..., k].astype(int) - np.delete(svg, k, axis=2).max(axis=2) >= 100).sum() >= 0.8 * want.sum()
    # print stays black
    groups, _, _ = _line_marks(gl, node, lines, cam, composite={"style": "print"})
    assert {g.color for g in groups if g.paint == "fiber_ink"} == {(0.0, 0.0, 0.0)}


def test_fiber_renders_colour_output_as_vector_colours_each_segment_of_a_turning_line(gl):
    """FiberRender.color linked straight to the output: one streamline running along x, then y,
    then z is red, green and blue segment by segment where the raster's colour texture is.
    Before: no marks for that port (an empty file), and with the port's marks each depth
    slab's round-capped halo cut a white gap into the line's own continuation in the slab
    behind (40 % of the red segment's pixels red)."""
    from inkgraph.nodes._vector_marks import fiber_marks

    t = np.linspace(0.0, 30.0, 16)
    z = np.zeros_like(t)
    line = np.concatenate([np.stack([t - 30, z - 30, z - 20], 1), np.stack([z, t - 30, z - 20], 1)[1:],
                           np.stack([z, z, t - 20], 1)[1:]])
    cam = testing.camera([np.array([[-40, -40, -40], [40, 40, 40.0]])], (160, 160),
                         {"projection": "orthographic", "azimuth": 40, "elevation": 25})
    node = FiberRender({"width": 6, "core": 0.5, "halo_depth": 2.0, "depth_cue": 0, "color": "orientation"})
    s = testing.make_streamlines([line])
    out = testing.run_node(node, camera=cam, streamlines=s)
    groups = fiber_marks(node, gl, "color", {"streamlines": s}, out, None)
    cores = [g for g in groups if g.paint == "fiber_ink"]
    assert sorted({g.color for g in cores}) == [(0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0)]
    for g in groups:   # as collect_strokes colours what has no colour of its own
        g.color = g.color if g.color is not None else (1.0, 1.0, 1.0)
    svg = _rgb(groups, (160, 160)).astype(int)
    raster = testing.read(out["color"]).astype(int)
    for k, c in enumerate(np.eye(3)):
        want = (raster[..., 3] == 255) & np.all(np.abs(raster[..., :3] - c * 255) <= 8, axis=2)
        assert want.sum() > 40, k
        px = svg[want]
        got = px[:, k] - np.delete(px, k, axis=1).max(axis=1) >= 100
        assert got.mean() >= 0.9, (k, got.mean())


def test_a_dense_tractograms_vector_lines_are_the_segments_its_raster_draws(gl):
    """FiberRender thins a dense tractogram's final frame (dense_segments): the vector file
    draws the very segments the raster draws, not every one (before: all 30 010)."""
    from inkgraph.nodes._vector_marks import fiber_marks
    from test_fibers import _dense_bundle

    s = _dense_bundle(n=3000, spread=4.0)
    cam = testing.camera([s.bounds], (200, 200), {"projection": "orthographic", "elevation": 30})
    node = FiberRender({"width": 3.0, "halo_depth": 0, "depth_cue": 0, "dense_segments": 1000, "dense_coverage": 1.0})
    kept = node.final_segments(s, node.styles(s.names), cam)
    assert kept is not None and len(kept) < 0.5 * s.n_segments
    out = testing.run_node(node, camera=cam, streamlines=s)
    groups = fiber_marks(node, gl, "fibers", {"streamlines": s}, out, None)
    cores = [g for g in groups if g.paint == "fiber_ink"]
    # a run of k segments is k + 1 of the line's points and the two prolonged ends
    assert sum(int(np.diff(g.offsets).sum()) - 3 * (len(g.offsets) - 1) for g in cores) == len(kept)
    for g in groups:
        g.color = (0.0, 0.0, 0.0)
    from scipy import ndimage

    vector = rasterize_svg(svg_text(StrokesData((200, 200), groups)), (200, 200)) < 128
    raster = testing.read(out["fibers"])[..., 0] > 127
    near = ndimage.distance_transform_edt(~raster)[vector] <= 1.0
    # the raster's lines, no others (every segment drawn: 0.92 of the vector's ink near the raster's)
    assert raster.sum() > 2000 and vector.sum() > 2000 and near.mean() >= 0.95, near.mean()


def test_a_bundles_gray_is_on_that_bundles_path_only(gl):
    t = np.linspace(-40, 40, 41)
    a = np.stack([np.zeros_like(t), t, np.zeros_like(t) - 15], 1)
    b = a + [0.0, 0.0, 30.0]
    cam = testing.camera([np.array([[-20, -40, -40], [20, 40, 40.0]])], (160, 160), {"projection": "orthographic"})
    node = FiberRender({"width": 6, "core": 0.5, "halo_depth": 2.0, "depth_cue": 0, "bundles": {"gray": {"gray": 0.5}}})
    groups, _, image = _line_marks(gl, node, [a, b], cam, bundle=[0, 1], names=["black", "gray"], composite={"style": "screen"})
    text = svg_text(StrokesData((160, 160), groups))
    strokes = re.findall(r'stroke="(#[0-9a-f]{6})" stroke-width="3"', text)
    assert sorted(strokes) == ["#000000", "#808080"]
    svg = np.asarray(_rgb(groups, (160, 160)))[..., 0].astype(int)
    gray_row = int(np.argmin(np.abs(image[..., 0].astype(int) - 128).min(axis=1)))   # the raster's gray line
    black_row = int(np.argmin(image[..., 0].min(axis=1)))
    assert abs(gray_row - black_row) > 20
    # darkest pixel across each line, along it: the gray line 50 % gray, the other black
    assert np.abs(svg[gray_row - 3 : gray_row + 4, 40:120].min(axis=0) - 128).max() <= 3
    assert svg[black_row - 3 : black_row + 4, 40:120].min(axis=0).max() <= 3
    groups, _, _ = _line_marks(gl, node, [a, b], cam, bundle=[0, 1], names=["black", "gray"], composite={"style": "print"})
    assert {g.color for g in groups if g.paint == "fiber_ink"} == {(0.0, 0.0, 0.0)}


@pytest.mark.parametrize("ssaa", [1, 2])
def test_a_print_figures_stipple_discs_have_the_area_of_its_raster_dots(capsys, tmp_path, ssaa):
    # a print Composite makes each framebuffer pixel and then each output pixel (2x2 at
    # ssaa 2) all ink or paper, a block half ink going to paper: fig11b_print's dots of
    # 4.4 output px (1.4 px at 300 dpi) keep 85 % of a 4.4 px disc's area in the raster
    # at ssaa 2; at one sample a pixel (the preset's) a pixel is ink where its centre is
    # within sqrt(r^2 - 1/12) of the dot's, about the nominal disc
    from scipy import ndimage

    svg, png = tmp_path / "fig.svg", tmp_path / "fig.png"
    for out in (svg, png):
        code, _, err = run(capsys, "render", "fig11b_print", "-o", out, "--size", "512x512", "--ssaa", str(ssaa))
        assert code == 0, err
    text = svg.read_text()
    layer = text[text.index('<g id="stipple"'):]
    layer = layer[: layer.index("</g>")]
    dots = [(float(x) + float(r), float(y), float(r)) for x, y, r in re.findall(r"M([\d.]+) ([\d.]+)a([\d.]+) ", layer)]
    assert len(dots) > 300
    xy, radius = np.array([d[:2] for d in dots]), {d[2] for d in dots}
    nominal = 0.5 * 1.4 * 300 / 96
    assert len(radius) == 1
    r = radius.pop()
    if ssaa == 2:
        assert r < nominal - 0.1   # smaller than the nominal disc
    else:
        assert nominal - 0.1 < r < nominal
    disc = np.pi * dots[0][2] ** 2
    ink = np.asarray(Image.open(png).convert("L")) < 128
    labels, n = ndimage.label(ink)
    area = np.bincount(labels.ravel())
    at = labels[xy[:, 1].astype(int), xy[:, 0].astype(int)]
    centres = np.bincount(at[at > 0], minlength=n + 1)
    single = [k for k in np.unique(at[at > 0]) if centres[k] == 1 and area[k] < 4 * disc]   # a dot alone
    assert len(single) > 150
    mean = float(area[single].mean())
    assert 0.92 * disc <= mean <= 1.08 * disc, (mean, disc)
