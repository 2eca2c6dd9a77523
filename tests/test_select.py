"""StreamlineSelect: regions, mask volume, slab crop, length limits and bundles, against numpy references."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from inkgraph.errors import DataError, DataWarning, ParamError
from inkgraph.nodes import StreamlineSelect
from inkgraph.nodes.select import arc_lengths, select_streamlines
from inkgraph.ports import StreamlinesData, VolumeData


def _random(n=3000, seed=0, bundles=("a", "b", "c")):
    rng = np.random.default_rng(seed)
    lengths = rng.integers(1, 30, n)
    lines = []
    for m in lengths:
        start = rng.uniform(-50, 50, 3)
        d = rng.normal(size=3)
        lines.append(start + np.cumsum(rng.normal(size=(m, 3)) + d, 0))
    pts = np.concatenate(lines).astype(np.float32)
    s = StreamlinesData(pts, StreamlinesData.offsets_of(lengths), lengths.astype(np.int64),
                        bundle=rng.integers(0, len(bundles), n).astype(np.int32), bundle_names=bundles)
    return s, [l.astype(np.float32) for l in lines]


def _select(params, s, mask=None):
    return select_streamlines(StreamlineSelect(params).params, s, mask)


def _as_lists(s: StreamlinesData):
    return [s.points[o:o + n] for o, n in zip(s.offsets, s.lengths)]


def test_sphere_box_and_length_keep_exactly_the_numpy_reference():
    s, lines = _random()
    params = {"regions": [{"shape": "sphere", "center": [5, -3, 2], "radius": 25},
                          {"shape": "box", "mode": "exclude", "min": [10, 0, -40], "max": [40, 30, 0]}],
              "min_length": 20, "max_length": 90}
    out = _select(params, s)
    expect = []
    for i, l in enumerate(lines):
        through_sphere = np.any(np.linalg.norm(l - np.float32([5, -3, 2]), axis=1) <= 25)
        through_box = np.any(np.all((l >= [10, 0, -40]) & (l <= [40, 30, 0]), axis=1))
        length = np.linalg.norm(np.diff(l.astype(np.float64), axis=0), axis=1).sum()
        if through_sphere and not through_box and 20 <= length <= 90:
            expect.append(i)
    assert 50 < len(expect) < 2000
    assert out.n_streamlines == len(expect)
    for got, i in zip(_as_lists(out), expect):
        assert np.array_equal(got, lines[i])
    assert np.array_equal(out.bundle_ids, s.bundle_ids[expect]) and out.names == s.names


def test_arc_lengths_match_a_loop():
    s, lines = _random(500, seed=2)
    ref = [np.linalg.norm(np.diff(l.astype(np.float64), axis=0), axis=1).sum() for l in lines]
    assert np.allclose(arc_lengths(s), ref, rtol=1e-5)


def test_a_mask_volume_in_any_orientation_selects_through_its_affine():
    s, lines = _random(2000, seed=1)
    rng = np.random.default_rng(4)
    mask = (rng.uniform(size=(20, 16, 12)) > 0.995).astype(np.float32)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))                 # an oblique grid of 4 x 5 x 6 mm voxels
    affine = np.eye(4)
    affine[:3, :3] = q @ np.diag([4.0, 5.0, 6.0])
    affine[:3, 3] = -affine[:3, :3] @ (np.array(mask.shape) - 1) / 2      # the grid's centre at the origin
    vol = VolumeData(mask, affine)
    out = _select({"mask_mode": "include"}, s, vol)
    inv = np.linalg.inv(affine)
    expect = []
    for i, l in enumerate(lines):
        ijk = np.rint(l.astype(np.float64) @ inv[:3, :3].T + inv[:3, 3]).astype(int)
        ok = np.all((ijk >= 0) & (ijk < mask.shape), axis=1)
        if np.any(mask[tuple(ijk[ok].T)] > 0.5):
            expect.append(i)
    assert 20 < len(expect) < 1900
    assert [len(l) for l in _as_lists(out)] == [len(lines[i]) for i in expect]
    dropped = _select({"mask_mode": "exclude"}, s, vol)
    assert dropped.n_streamlines == s.n_streamlines - len(expect)


def test_a_slab_crops_streamlines_to_its_pieces_in_their_bundles():
    t = np.linspace(-30, 30, 61)
    wave = np.stack([t, np.zeros_like(t), 20 * np.sin(t / 6)], 1)     # leaves and re-enters |z| <= 5
    line = np.stack([t, np.ones_like(t), np.zeros_like(t)], 1)        # inside all along
    s = StreamlinesData(np.concatenate([wave, line]).astype(np.float32), np.array([0, 61]), np.array([61, 61]),
                        bundle=np.array([1, 0], np.int32), bundle_names=("flat", "wave"))
    out = _select({"slab": {"point": [0, 0, 0], "normal": [0, 0, 2], "thickness": 10}}, s)
    inside = np.abs(wave[:, 2]) <= 5
    runs = np.flatnonzero(np.diff(np.concatenate([[0], inside.astype(int), [0]])) == 1)
    assert out.n_streamlines == len(runs) + 1 and len(runs) >= 3
    assert np.all(np.abs(out.points[:, 2]) <= 5)
    assert [out.names[b] for b in out.bundle_ids] == ["wave"] * len(runs) + ["flat"]
    assert out.lengths[-1] == 61


def test_bundles_keep_only_those_named():
    s, _ = _random(300)
    out = _select({"bundles": ["b"]}, s)
    assert out.n_streamlines == int((s.bundle_ids == 1).sum()) and set(out.bundle_ids) == {1}
    with pytest.raises(ParamError, match=r"parameter 'bundles': no bundle 'd' in the streamlines \(bundles: 'a', 'b', 'c'\)"):
        _select({"bundles": ["d"]}, s)


def test_an_empty_selection_is_an_error_and_a_region_outside_is_a_warning():
    s, _ = _random(300)
    with pytest.raises(DataError, match=r"^the selection keeps none of the 300 streamlines \(regions\[0\] 0 pass each test\)$"):
        _select({"regions": [{"center": [500, 0, 0], "radius": 5}]}, s)
    seen = []
    out = select_streamlines(StreamlineSelect({"regions": [{"mode": "exclude", "center": [500, 0, 0], "radius": 5}]}).params, s, warn=seen.append)
    assert out.n_streamlines == 300
    assert len(seen) == 1 and seen[0].startswith("regions[0] (exclude sphere at (500.0, 0.0, 0.0) r 5 mm) lies outside the streamlines (")
    with pytest.raises(ParamError, match="max_length"):
        _select({"min_length": 50, "max_length": 10}, s)


def test_the_node_in_a_graph_warns_naming_itself_and_is_cached(gl):
    from inkgraph import Executor, FrameRequest, Graph

    g = Graph(output="f.fibers")
    g.add_node("tracts", "StreamlinesSource", {})
    g.add_node("sel", "StreamlineSelect", {"regions": [{"shape": "box", "mode": "exclude", "min": [900, 900, 900], "max": [950, 950, 950]}]})
    g.add_node("f", "FiberRender", {})
    g.connect("tracts.streamlines", "sel.streamlines")
    g.connect("sel.streamlines", "f.streamlines")
    ex = Executor(g)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        ex.render_array(FrameRequest((48, 48), g.view))
    assert any(isinstance(x.message, DataWarning) and str(x.message).startswith("node 'sel': regions[0] (exclude box") for x in w)
    g.nodes["f"].params["width"] = 2.0
    ex.update(g)
    ex.render_array(FrameRequest((48, 48), g.view))
    assert ex.run_counts()["sel"] == 1 and ex.run_counts()["f"] == 2
    g.nodes["sel"].params["regions"] = [{"center": [500, 0, 0], "radius": 1}]
    ex.update(g)
    with pytest.warns(DataWarning, match="selects nothing"), \
            pytest.raises(DataError, match=r"^node 'sel' \(StreamlineSelect\): the selection keeps none of the "):
        ex.render_array(FrameRequest((48, 48), g.view))
    ex.release()


def _many(n, m=10, seed=0):
    rng = np.random.default_rng(seed)
    start = rng.uniform(-60, 60, (n, 1, 3)).astype(np.float32)
    step = rng.normal(size=(n, 1, 3)).astype(np.float32) * 3
    pts = (start + step * np.arange(m, dtype=np.float32)[None, :, None]).reshape(-1, 3)
    lengths = np.full(n, m, np.int64)
    return StreamlinesData(pts, StreamlinesData.offsets_of(lengths), lengths)


MANY_PARAMS = {"regions": [{"center": [0, 0, 0], "radius": 30},
                           {"shape": "box", "mode": "exclude", "min": [10, 10, 10], "max": [30, 30, 30]}],
               "min_length": 10, "max_length": 60,
               "slab": {"point": [0, 0, 0], "normal": [0, 0, 1], "thickness": 40}}


def test_many_streamlines_select_as_a_few_do():
    """The vectorised path on 200 000 streamlines keeps what it keeps of each one alone
    (its speed on 10^6 is measured in benchmarks/select_bench.py, not here)."""
    s = _many(200_000)
    params = StreamlineSelect(MANY_PARAMS).params
    out = select_streamlines(params, s)
    assert 2_000 < out.n_streamlines < s.n_streamlines
    # the first 2 000 streamlines on their own give the same pieces as the start of the whole
    head = StreamlinesData(s.points[:20_000], s.offsets[:2_000], s.lengths[:2_000])
    part = select_streamlines(params, head)
    k = part.n_streamlines
    assert k > 0
    assert np.array_equal(out.lengths[:k], part.lengths)
    assert np.array_equal(out.points[:int(part.lengths.sum())], part.points)
