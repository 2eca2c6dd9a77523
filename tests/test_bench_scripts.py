"""The benchmark scripts' non-timed parts: the scale tractogram and the VTK camera,
and the shape of the GPU suite's document (its quick mode runs; its timings are
only checked for being there and consistent).

Nothing here runs VTK.
"""
from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from inkgraph.camera import make_camera
from inkgraph.errors import ParamError
from inkgraph.readers import _CACHE, read_streamlines
from inkgraph.resources import data_root, presets_root
from inkgraph.view import View

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"
BUNDLED = data_root() / "bundles" / "all_bundles.trx"


def _module(name: str):
    key = f"_bench_{name}"
    if key in sys.modules:
        return sys.modules[key]
    sys.path.insert(0, str(BENCH))
    try:
        spec = importlib.util.spec_from_file_location(key, BENCH / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[key] = mod  # dataclasses look their module up
        spec.loader.exec_module(mod)
        return mod
    finally:
        sys.path.remove(str(BENCH))


@pytest.fixture(scope="module")
def make():
    return _module("make_tractogram").make_tractogram


@pytest.fixture(scope="module")
def t2000(make, tmp_path_factory):
    return make(2000, tmp_path_factory.mktemp("trx") / "t2000.trx")


def _read(path):
    _CACHE.clear()
    return read_streamlines(path)


def test_tractogram_has_the_count_and_the_bundled_lengths(t2000):
    src, s = _read(BUNDLED), _read(t2000)
    assert s.n_streamlines == 2000
    # 2 whole copies of the 750, then the first 500 again
    want = np.concatenate([src.lengths, src.lengths, src.lengths[:500]])
    assert np.array_equal(s.lengths, want)
    assert len(s.points) == int(want.sum())
    assert np.array_equal(s.offsets, np.concatenate([[0], np.cumsum(want)[:-1]]))


def test_copy_zero_is_the_bundled_file_and_later_copies_are_jittered(t2000):
    src, s = _read(BUNDLED), _read(t2000)
    p = len(src.points)
    # float16 positions: within 1/16 mm of the source inside a brain
    assert np.abs(s.points[:p] - src.points).max() < 0.07
    moved = np.linalg.norm(s.points[p : 2 * p] - src.points, axis=1)
    assert 1.0 < moved.mean() < 5.0  # a shift of 1.5 mm per axis is ~2.4 mm on average
    # the shift is per streamline: its points move together (spread well below the shift)
    per = moved.reshape(src.n_streamlines, -1)
    assert np.median(per.std(axis=1)) < 0.5


def test_jitter_is_deterministic(make, t2000, tmp_path):
    again = make(2000, tmp_path / "again.trx")
    first = make(1000, tmp_path / "first.trx")
    other = make(2000, tmp_path / "other.trx", seed=1)
    a, b, c, d = _read(t2000), _read(again), _read(first), _read(other)
    assert np.array_equal(a.points, b.points)
    # a smaller file is the start of a larger one with the same seed
    assert np.array_equal(c.points, a.points[: len(c.points)])
    p = int(_read(BUNDLED).lengths.sum())
    assert np.array_equal(d.points[:p], a.points[:p])  # copy 0 is never jittered
    assert not np.allclose(d.points[p:], a.points[p:])


def test_tractogram_rejects_bad_arguments(make, tmp_path):
    with pytest.raises(ParamError, match=r"N 0: must be at least 1"):
        make(0, tmp_path / "x.trx")
    with pytest.raises(ParamError, match=r"x\.tck: the output must end in \.trx"):
        make(10, tmp_path / "x.tck")


def test_make_tractogram_command_line(tmp_path):
    out = tmp_path / "cli.trx"
    r = subprocess.run([sys.executable, str(BENCH / "make_tractogram.py"), "800", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert _read(out).n_streamlines == 800
    bad = subprocess.run([sys.executable, str(BENCH / "make_tractogram.py"), "0", str(tmp_path / "x.trx")], capture_output=True, text=True)
    assert (bad.returncode, bad.stderr.strip()) == (2, "error: N 0: must be at least 1")


def _look_at(eye, center, up):
    f = np.asarray(center) - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def _perspective(angle_deg, aspect, near, far):
    f = 1 / math.tan(math.radians(angle_deg) / 2)
    p = np.zeros((4, 4))
    p[0, 0], p[1, 1] = f / aspect, f
    p[2, 2], p[2, 3], p[3, 2] = -(far + near) / (far - near), -2 * far * near / (far - near), -1
    return p


@pytest.mark.parametrize("size", [(935, 888), (320, 480)])
@pytest.mark.parametrize("view", [View(azimuth=-30, elevation=15, zoom=1.3), View(azimuth=200, elevation=-60, zoom=0.7)])
def test_vtk_camera_projects_like_inkgraphs(size, view):
    """VTK's camera (look-at, vertical view angle, clipping range) from the settings
    gives the same clip-space matrix as inkgraph's camera, so corners land on the same pixels."""
    scene = _module("_scene")
    bounds = [np.array([[-70.0, -100, -50], [70, 70, 80]])]
    v = scene.vtk_camera_of(view, bounds, size)
    cam = make_camera(view, bounds, size)
    mine = _perspective(v["view_angle"], size[0] / size[1], *v["clipping_range"]) @ _look_at(np.array(v["position"]), v["focal_point"], v["view_up"])
    theirs = cam.proj @ cam.view
    assert np.allclose(mine, theirs, atol=1e-9 * np.abs(theirs).max())


def test_scene_reads_the_iso_surface_settings_from_the_graph():
    scene = _module("_scene")
    s = scene.scene_of(presets_root() / "hatched_brain.json")
    assert (s.threshold, s.smooth) == (60.0, 0.6)
    assert s.volume == data_root().resolve() / "icbm152_2009a" / "t1.nii.gz"
    assert s.streamlines == data_root().resolve() / "bundles" / "all_bundles.trx"
    assert s.size == (935, 888)
    assert (s.view.azimuth, s.view.zoom) == (0.0, 1.25)


def test_gpu_suite_quick_prints_one_document_with_every_measurement():
    """benchmarks/gpu_suite.py --quick: every section runs (small sizes) and the one JSON
    document on stdout carries the renderer, the driver and each figure's timings."""
    import json

    r = subprocess.run([sys.executable, str(BENCH / "gpu_suite.py"), "--quick", "--budget", "400"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    doc = json.loads(r.stdout)  # the whole stdout is one document
    assert doc["bench"] == "gpu_suite" and doc["quick"] is True
    assert doc["renderer"] and doc["driver"] and doc["machine"]["cores"] >= 1
    s = doc["sections"]
    assert set(s) == {"fig01", "quality", "print", "big_print", "streamlines", "editor", "steady"}
    for name, sec in s.items():
        assert "error" not in sec and "skipped" not in sec, (name, sec)
        assert sec["seconds"] > 0
    for size in ("200x190", "256x144"):
        f = s["fig01"][size]
        assert f["frames"] == 2 and 0 < f["min_s"] <= f["median_s"] and f["fps"] == pytest.approx(1 / f["median_s"])
        # every node of fig01 ran and was timed
        assert {"gbuffer", "hatch", "cut", "stipple", "fibers", "composite"} <= set(f["gpu_ms_per_node"])
    assert s["fig01"]["ssaa"] == 1   # the preset's analytic anti-aliasing at ssaa 1 (was 2x2 supersampling)
    for name in ("fig01_in_situ.json", "fig06_ssao_hatching.json"):
        q = s["quality"][name]
        # the default (analytic, ssaa 1) render is close to the 4x4 one, but not the same image
        assert (q["ssaa"], q["antialias"]) == (1, "analytic")
        assert 0 < q["mean_abs_gray_diff"] < 0.1 and q["met"] is None  # limits hold at 935x888 only
        assert 0 < q["ssaa2_mean_abs_gray_diff"] < 0.1
        assert q["ssaa1_analytic_mean_abs_gray_diff"] == q["mean_abs_gray_diff"]
    q = s["quality"]["fig11b_print.json"]
    assert q["ssaa"] == 1 and q["size"] == [152, 152] and 0 < q["mean_abs_gray_diff"] < 0.2
    assert q["limit"] == pytest.approx(1.15 * q["ssaa2_mean_abs_gray_diff"]) and q["met"] == (q["mean_abs_gray_diff"] <= q["limit"])
    p = s["print"]
    # the yardstick stays the G-buffer at twice the print's side, whatever ssaa the print takes (1 now)
    assert p["ssaa"] == 1 and p["bare_gbuffer"] == [256, 256] and p["ratio"] == pytest.approx(p["print_warm_s"] / p["bare_s"])
    assert p["file_bytes"] > 0
    b = s["big_print"]
    assert b["size"] == [512, 512] and b["framebuffer"] == [512, 512] and b["file_bytes"] > 0 and b["warm_s"] > 0
    for n in ("1000", "5000"):
        sl = s["streamlines"][n]
        assert sl["streamlines"] == int(n) and sl["median_s"] > 0 and sl["peak_rss_mb"] > 0
        assert sl["inked_fraction"] > 0.01  # the fibers and the brain were drawn
    assert s["streamlines"]["5000"]["met_memory"] is True
    e = s["editor"]
    assert e["change_to_preview_ms"] > 0 and e["orbit_previews_per_s"] > 0 and e["orbit_previews_per_s_at_preview_size"] > 0
    assert e["orbit_drawn_size"] == [100, 95]   # the drag frames of the 200x190 preview: half its size
    assert e["runs_during_changes"]["gbuffer (GBuffer)"] == 0  # a hatch change re-ran no geometry
    st = s["steady"]
    assert st["frames"] == 20 and st["gl_objects_same"] is True and st["deterministic"] is True


def test_inkgraph_vs_vtk_measures_a_baseline_side_with_its_own_options():
    """``--baseline "OPTIONS"`` measures the graph a second time with those options in
    every round (here without VTK: ``--scenes none``) and reports the ratio of the two."""
    import json

    r = subprocess.run([sys.executable, str(BENCH / "inkgraph_vs_vtk.py"), str(presets_root() / "fig06_ssao_hatching.json"),
                        "--size", "64x60", "--frames", "1", "--rounds", "1", "--scenes", "none", "--ssaa", "1",
                        "--antialias", "analytic", "--set", "hatch.spacing=9", "--baseline", "--ssaa 2 --antialias ssaa"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = [json.loads(x) for x in r.stdout.splitlines()]
    base, ink = (x for x in lines if x.get("bench") == "inkgraph_orbit")
    assert (base["side"], base["ssaa"], base["antialias"], base["sets"]) == ("baseline", 2, "ssaa", [])
    assert (ink["ssaa"], ink["antialias"], ink["sets"]) == (1, "analytic", ["hatch.spacing=9"])
    summary = lines[-1]
    assert summary["bench"] == "inkgraph_vs_baseline" and summary["ratio"] == pytest.approx(ink["fps"] / base["fps"])
    assert not any(x.get("bench") == "vtk_compare" for x in lines)
