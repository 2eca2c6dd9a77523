"""Named bundles: read from TRX groups, files, label fields and sidecars; styled one by one
on FiberRender (width, core, halo, pattern, gray, emphasis, colour by orientation)."""
from __future__ import annotations

import numpy as np
import pytest

from inkgraph import testing
from inkgraph.errors import DataError, ParamError
from inkgraph.node import CheckContext
from inkgraph.nodes import Composite, FiberRender, StreamlinesSource
from inkgraph.ports import StreamlinesData
from inkgraph.readers.trx import groups_as_bundles

SIZE = (160, 160)


def bundled(lines: list, bundle: list, names: tuple) -> StreamlinesData:
    s = testing.make_streamlines(lines)
    return StreamlinesData(s.points, s.offsets, s.lengths, bundle=np.asarray(bundle, np.int32), bundle_names=names)


def _vertical(y: float, x: float = 0.0, n: int = 41) -> np.ndarray:
    """A line up the image (z) at image column -y (the default view looks along +x)."""
    t = np.linspace(-40, 40, n)
    return np.stack([np.full_like(t, x), np.full_like(t, y), t], 1)


def _render(node, s, cam=None):
    cam = cam or testing.camera([np.array([[-40, -40, -40], [40, 40, 40.0]])], SIZE, {"projection": "orthographic"})
    out = testing.run_node(node, camera=cam, streamlines=s)
    return {k: testing.read(v) for k, v in out.items()}, out


# ------------------------------------------------------------------ reading bundles
def test_trx_groups_become_bundles_first_group_wins_and_the_rest_is_ungrouped():
    bundle, names = groups_as_bundles({"af_l": np.array([0, 1]), "cst_r": np.array([1, 3])}, 5)
    assert names == ("af_l", "cst_r", "ungrouped")
    assert list(bundle) == [0, 0, 2, 1, 2]
    assert groups_as_bundles({}, 4) == (None, ())


def _trk(path, lines, **per_streamline):
    import nibabel as nib
    from nibabel.streamlines import Tractogram

    tg = Tractogram([np.asarray(l, np.float32) for l in lines], affine_to_rasmm=np.eye(4),
                    data_per_streamline={k: np.asarray(v).reshape(-1, 1) for k, v in per_streamline.items()})
    nib.streamlines.save(tg, str(path))


def test_one_file_per_bundle_named_by_the_file(tmp_path):
    _trk(tmp_path / "af_l.trk", [_vertical(0), _vertical(5)])
    _trk(tmp_path / "cst_r.trk", [_vertical(10)])
    node = StreamlinesSource({"path": str(tmp_path / "af_l.trk"), "more_paths": [str(tmp_path / "cst_r.trk")]})
    s = node.run(CheckContext(tmp_path))["streamlines"]
    assert s.names == ("af_l", "cst_r")
    assert list(s.bundle_ids) == [0, 0, 1]
    assert np.allclose(s.points[s.offsets[2]], _vertical(10)[0])


def test_an_integer_label_field_names_bundles(tmp_path):
    _trk(tmp_path / "t.trk", [_vertical(0), _vertical(5), _vertical(10)], bundle=[7, 3, 7])
    node = StreamlinesSource({"path": str(tmp_path / "t.trk"), "labels": "bundle", "label_names": {"7": "af_l"}})
    s = node.run(CheckContext(tmp_path))["streamlines"]
    assert s.names == ("label_3", "af_l")
    assert [s.names[b] for b in s.bundle_ids] == ["af_l", "label_3", "af_l"]


def test_a_sidecar_of_names(tmp_path):
    _trk(tmp_path / "t.trk", [_vertical(0), _vertical(5), _vertical(10)])
    (tmp_path / "t.txt").write_text("cst_r\naf_l\ncst_r\n")
    s = StreamlinesSource({"path": str(tmp_path / "t.trk"), "labels": "t.txt"}).run(CheckContext(tmp_path))["streamlines"]
    assert s.names == ("cst_r", "af_l") and list(s.bundle_ids) == [0, 1, 0]
    (tmp_path / "short.txt").write_text("1\n2\n")
    with pytest.raises(DataError, match=r"parameter 'labels' = 'short.txt': the sidecar 'short.txt' has 2 labels for 3 streamlines"):
        StreamlinesSource({"path": str(tmp_path / "t.trk"), "labels": "short.txt"}).run(CheckContext(tmp_path))


def test_a_missing_label_field_is_one_error_line(tmp_path, capsys):
    from inkgraph.cli import main

    _trk(tmp_path / "t.trk", [_vertical(0)], bundle=[1])
    graph = tmp_path / "g.json"
    graph.write_text('{"format_version": 1, "output": "f.fibers", "nodes": ['
                     '{"id": "tracts", "type": "StreamlinesSource", "params": {"path": "t.trk", "labels": "tract_id"}},'
                     '{"id": "f", "type": "FiberRender", "params": {}}],'
                     '"links": [{"from": "tracts.streamlines", "to": "f.streamlines"}]}')
    code = main(["render", str(graph), "-o", str(tmp_path / "x.png"), "--size", "32x32"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and not (tmp_path / "x.png").exists()
    assert len(err) == 1 and err[0].startswith("error: node 'tracts' (StreamlinesSource): parameter 'labels' = 'tract_id': ")
    assert "has no data-per-streamline field 'tract_id' (fields: 'bundle')" in err[0]


def test_a_style_for_an_unknown_bundle_is_an_error_naming_it(gl):
    from inkgraph import Executor, FrameRequest, Graph

    s = bundled([_vertical(0)], [0], ("af_l",))
    with pytest.raises(ParamError, match=r"^parameter 'bundles': no bundle 'cst_l' in the streamlines \(bundles: 'af_l'\)$"):
        FiberRender({"bundles": {"cst_l": {"width": 3}}}).styles(s.names)
    g = Graph(output="f.fibers")
    g.add_node("tracts", "StreamlinesSource", {})
    g.add_node("f", "FiberRender", {"bundles": {"arcuate": {"emphasis": "context"}}})
    g.connect("tracts.streamlines", "f.streamlines")
    ex = Executor(g)
    with pytest.raises(ParamError) as e:
        ex.render_array(FrameRequest((32, 32), g.view))
    ex.release()
    assert str(e.value).startswith("node 'f' (FiberRender): parameter 'bundles': no bundle 'arcuate' in the streamlines (bundles: ")


def test_a_bundle_style_with_an_unknown_key_is_refused():
    with pytest.raises(ParamError, match="bundles.af_l.widht"):
        FiberRender({"bundles": {"af_l": {"widht": 3}}})


# ------------------------------------------------------------------ per-bundle styles
def test_a_bundle_style_changes_only_that_bundles_pixels(gl):
    s = bundled([_vertical(-20), _vertical(20)], [0, 1], ("a", "b"))
    plain, _ = _render(FiberRender({"width": 4, "depth_cue": 0}), s)
    styled, _ = _render(FiberRender({"width": 4, "depth_cue": 0, "bundles": {"b": {"width": 10, "core": 0.5}}}), s)
    ink0, ink1 = plain["fibers"][..., 0] > 127, styled["fibers"][..., 0] > 127
    cols0, cols1 = np.flatnonzero(ink0.any(0)), np.flatnonzero(ink1.any(0))
    left = slice(0, SIZE[0] // 2)      # y = +20 is image left: bundle b
    right = slice(SIZE[0] // 2, None)
    assert np.array_equal(plain["fibers"][:, right], styled["fibers"][:, right])
    assert not np.array_equal(plain["fibers"][:, left], styled["fibers"][:, left])
    w0 = ink0[:, left].any(0).sum()
    w1 = ink1[:, left].any(0).sum()
    assert w0 == 2 and w1 == 5          # 4 x 0.4 -> 2 px of ink; 10 x 0.5 = 5 px
    assert len(cols0) and len(cols1)


def test_a_context_bundle_is_thinner_lighter_and_has_no_halo(gl):
    s = bundled([_vertical(-20), _vertical(20)], [0, 1], ("focus", "ctx"))
    img, _ = _render(FiberRender({"width": 10, "core": 0.4, "depth_cue": 0, "bundles": {"ctx": {"emphasis": "context"}}}), s)
    f = img["fibers"]
    left, right = f[:, : SIZE[0] // 2], f[:, SIZE[0] // 2:]
    assert (right[..., 1] > 127).any(0).sum() == 10 and (right[..., 0] > 127).any(0).sum() == 4   # focus: 10 px strip, 4 of ink
    covered, ink = (left[..., 1] > 127).any(0).sum(), (left[..., 0] > 127).any(0).sum()
    assert covered == ink == 3                                       # context: 4 x 0.75 px, all ink
    assert np.unique(left[..., 2][left[..., 0] > 127]).tolist() == [round(0.55 * 255)]   # lighter
    assert np.unique(right[..., 2][right[..., 0] > 127]).tolist() == [0]


def test_halos_work_between_bundles_by_depth(gl):
    """A focus line in front of a context line cuts a gap into it; a context line (no halo)
    in front of a focus line only covers it by its core."""
    t = np.linspace(-40, 40, 41)
    horizontal = lambda x: np.stack([np.full_like(t, x), t, np.zeros_like(t)], 1)
    for front, back in (("focus", "ctx"), ("ctx", "focus")):
        s = bundled([horizontal(-15), _vertical(0)], [0, 1], (front, back))
        img, _ = _render(FiberRender({"width": 8, "core": 0.25, "halo_depth": 6, "depth_cue": 0,
                                      "bundles": {"ctx": {"emphasis": "context"}}}), s)
        ink = img["fibers"][..., 0] > 127
        col = int(np.argmax(ink.sum(0)))
        rows_front = np.flatnonzero(ink[:, col - 20])
        vertical = ink[:, col - 1: col + 2].any(1)
        gap = ~vertical[rows_front.min() - 3: rows_front.max() + 4]
        if front == "focus":
            assert gap.sum() >= 4 + len(rows_front) - 2      # the focus halo cuts 3 px each side
        else:
            assert gap.sum() <= len(rows_front)              # a context core, no halo around it


def test_dashed_and_dotted_lines_have_gaps_of_their_period(gl):
    s = bundled([_vertical(-20, n=81), _vertical(0, n=81), _vertical(20, n=81)], [0, 1, 2], ("solid", "dashed", "dotted"))
    node = FiberRender({"width": 5, "depth_cue": 0, "dash_length": 10,
                        "bundles": {"dashed": {"pattern": "dashed"}, "dotted": {"pattern": "dotted"}}})
    img, _ = _render(node, s)
    ink = img["fibers"][..., 0] > 127

    cols = np.flatnonzero(ink.any(0))                    # dotted (y = 20, image left), dashed, solid
    a, b = (cols.min() + cols.mean()) / 2, (cols.max() + cols.mean()) / 2
    left, mid, right = slice(0, int(a)), slice(int(a), int(b)), slice(int(b), None)
    rows = np.flatnonzero(ink[:, right].any(1))
    assert rows.max() - rows.min() > 80                  # the solid line's extent, less its ends

    def runs(column_slice):
        on = ink[:, column_slice].any(1)[rows.min() + 4: rows.max() - 4]
        starts = np.flatnonzero(on[1:] & ~on[:-1])
        return on, np.diff(starts)

    solid, _ = runs(right)
    dashed, dash_period = runs(mid)
    dotted, dot_period = runs(left)
    assert solid.all()
    assert np.all(np.abs(dash_period - 10) <= 1) and 0.5 < dashed.mean() < 0.7
    assert np.all(np.abs(dot_period - 5) <= 1) and 0.3 < dotted.mean() < 0.55


def test_the_resolved_styles_tell_a_legend_how_each_bundle_is_drawn():
    node = FiberRender({"width": 6, "core": 0.5, "bundles": {"b": {"emphasis": "context", "pattern": "dashed"}, "a": {"gray": 0.3}}})
    a, b = node.styles(("a", "b"))
    assert (a.width, a.ink_width, a.gray, a.halo_depth, a.pattern) == (6, 3, 0.3, 4.0, "solid")
    assert (b.width, b.ink_width, b.gray, b.halo_depth, b.pattern, b.emphasis) == (2.25, 2.25, 0.55, 0.0, "dashed", "context")


# ------------------------------------------------------------------ colour by orientation
def _axes_lines():
    t = np.linspace(-30, 30, 31)
    z = np.zeros_like(t)
    return [np.stack([t, z - 30, z + 30], 1), np.stack([z, t, z], 1), np.stack([z + 30, z + 30, t], 1)]


@pytest.mark.parametrize("style", ["screen", "print"])
def test_straight_lines_along_x_y_z_are_red_green_blue_on_screen_and_black_in_print(gl, style):
    s = bundled(_axes_lines(), [0, 1, 2], ("x", "y", "z"))
    cam = testing.camera([s.bounds], SIZE, {"azimuth": 35, "elevation": 25, "projection": "orthographic"})
    out = testing.run_node(FiberRender({"width": 6, "core": 0.6, "color": "orientation", "depth_cue": 0}), camera=cam, streamlines=s)
    img = testing.read(testing.run_node(Composite({"style": style}), camera=cam, layers=[], fibers=out["fibers"], fiber_color=out["color"])["image"])
    rgb = img[..., :3].astype(int)
    inked = rgb.min(-1) < 250
    colours = {tuple(c) for c in rgb[inked]}
    if style == "print":
        assert colours == {(0, 0, 0)}
        return
    red = (rgb[..., 0] > 200) & (rgb[..., 1] < 30) & (rgb[..., 2] < 30)
    green = (rgb[..., 1] > 200) & (rgb[..., 0] < 30) & (rgb[..., 2] < 30)
    blue = (rgb[..., 2] > 200) & (rgb[..., 0] < 30) & (rgb[..., 1] < 30)
    assert red.sum() > 100 and green.sum() > 100 and blue.sum() > 100
    assert (red | green | blue).sum() > 0.97 * inked.sum()
    # each colour lies along its own line: the x line is the one at y = -30, z = 30
    proj = lambda p: cam.screen_region(np.asarray([p]))
    for mask, p in ((red, (0, -30, 30)), (green, (0, 0, 0)), (blue, (30, 30, 0))):
        x0, y0, _, _ = proj(p)
        ys, xs = np.nonzero(mask)
        yy = SIZE[1] - 1 - ys           # rows top first; regions bottom first
        assert np.min(np.hypot(xs - x0 - 1, yy - y0 - 1)) < 4


def test_one_bundle_in_orientation_colour_the_other_in_ink(gl):
    s = bundled(_axes_lines()[:2], [0, 1], ("x", "y"))
    cam = testing.camera([s.bounds], SIZE, {"azimuth": 35, "elevation": 25, "projection": "orthographic"})
    out = testing.run_node(FiberRender({"width": 6, "core": 0.6, "depth_cue": 0, "bundles": {"x": {"color": "orientation"}}}), camera=cam, streamlines=s)
    img = testing.read(testing.run_node(Composite({"style": "screen"}), camera=cam, layers=[], fibers=out["fibers"], fiber_color=out["color"])["image"])
    rgb = img[..., :3].astype(int)
    red = (rgb[..., 0] > 200) & (rgb[..., 1] < 30)
    black = rgb.max(-1) < 30
    assert red.sum() > 100 and black.sum() > 100
    assert not ((rgb[..., 1] > 200) & (rgb[..., 0] < 30)).any()     # the y line is not green


def test_gray_reaches_the_screen_image_without_the_colour_link(gl):
    s = bundled([_vertical(0)], [0], ("a",))
    cam = testing.camera([np.array([[-40, -40, -40], [40, 40, 40.0]])], SIZE, {"projection": "orthographic"})
    out = testing.run_node(FiberRender({"width": 6, "core": 0.6, "gray": 0.5}), camera=cam, streamlines=s)
    img = testing.read(testing.run_node(Composite({"style": "screen"}), camera=cam, layers=[], fibers=out["fibers"])["image"])
    assert set(np.unique(img[..., 0])) == {128, 255}
    img = testing.read(testing.run_node(Composite({"style": "print"}), camera=cam, layers=[], fibers=out["fibers"])["image"])
    assert set(np.unique(img[..., 0])) == {0, 255}


def test_a_trx_file_gives_its_groups_and_its_label_fields(tmp_path):
    import nibabel as nib
    import trx.trx_file_memmap as tmm
    from nibabel.streamlines import Tractogram

    lines = [_vertical(y).astype(np.float32) for y in (0, 5, 10, 15)]
    tg = Tractogram(lines, affine_to_rasmm=np.eye(4), data_per_streamline={"tract_id": np.array([[2], [5], [2], [5]], np.int16)})
    trx = tmm.TrxFile.from_tractogram(tg, reference=nib.Nifti1Image(np.zeros((4, 4, 4), np.float32), np.eye(4)))
    trx.groups = {"af_l": np.array([0, 2], np.uint32), "cst_r": np.array([1], np.uint32)}
    tmm.save(trx, str(tmp_path / "t.trx"))
    trx.close()
    s = StreamlinesSource({"path": str(tmp_path / "t.trx")}).run(CheckContext(tmp_path))["streamlines"]
    assert s.names == ("af_l", "cst_r", "ungrouped") and list(s.bundle_ids) == [0, 1, 0, 2]
    s = StreamlinesSource({"path": str(tmp_path / "t.trx"), "labels": "tract_id", "label_names": {"5": "cst_r"}}).run(CheckContext(tmp_path))["streamlines"]
    assert s.names == ("label_2", "cst_r") and list(s.bundle_ids) == [0, 1, 0, 1]
    with pytest.raises(DataError, match=r"has no data-per-streamline field 'bundle' \(fields: 'tract_id'\)"):
        StreamlinesSource({"path": str(tmp_path / "t.trx"), "labels": "bundle"}).run(CheckContext(tmp_path))


def test_inkgraph_validate_finds_a_style_of_an_unknown_bundle(tmp_path, capsys):
    from inkgraph.cli import main

    graph = tmp_path / "g.json"
    doc = {"format_version": 1, "output": "f.fibers", "nodes": [
        {"id": "tracts", "type": "StreamlinesSource", "params": {}},
        {"id": "f", "type": "FiberRender", "params": {"bundles": {"af_l": {"gray": 0.2}}}}],
        "links": [{"from": "tracts.streamlines", "to": "f.streamlines"}]}
    graph.write_text(__import__("json").dumps(doc))
    assert main(["validate", str(graph)]) == 0
    capsys.readouterr()
    doc["nodes"][1]["params"]["bundles"] = {"arcuate": {"gray": 0.2}}
    graph.write_text(__import__("json").dumps(doc))
    assert main(["validate", str(graph)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: node 'f' (FiberRender): parameter 'bundles': no bundle 'arcuate' in the streamlines "
                   "(bundles: 'af_l', 'cc_forceps_major', 'cst_r')"]


def test_per_segment_data_is_uploaded_only_when_bundles_are_drawn_differently(gl):
    """One style for all (the default): the segments' bundles and arc lengths are not made
    (8 bytes a segment); a patterned or per-bundle style uploads them once."""
    def uploads(params, s):
        before = gl.uploads.uploads
        img, _ = _render(FiberRender(params), s)
        return gl.uploads.uploads - before, img["fibers"]

    two = bundled([_vertical(-20), _vertical(20)], [0, 1], ("a", "b"))
    n, same = uploads({"width": 4}, two)
    assert n == 1                                                        # the streamlines alone
    n, alike = uploads({"width": 4, "bundles": {"a": {"width": 4}}}, two)  # a style that changes nothing
    assert n == 0 and np.array_equal(alike, same)
    n, _ = uploads({"width": 4, "bundles": {"a": {"width": 6}}}, two)
    assert n == 1                                                        # now the segment data
    n, _ = uploads({"width": 4, "pattern": "dashed"}, two)
    assert n == 0                                                        # made once per value
