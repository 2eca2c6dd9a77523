"""The command line: renders, listings, and one `error:` line with status 2 per mistake."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from inkgraph.cli import main
from inkgraph.resources import presets_root

from conftest import ball_graph


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_render_writes_the_image(capsys, write_graph, tmp_path, gl):
    g = write_graph(ball_graph())
    out = tmp_path / "fig.png"
    code, stdout, err = run(capsys, "render", g, "-o", out, "--size", "96x80")
    assert code == 0, err
    img = np.asarray(Image.open(out))
    assert img.shape[:2] == (80, 96)


def test_render_tiff_with_dpi(capsys, write_graph, tmp_path, gl):
    g = write_graph(ball_graph())
    out = tmp_path / "fig.tif"
    code, _, err = run(capsys, "render", g, "-o", out, "--size", "64x64", "--dpi", "300")
    assert code == 0, err
    im = Image.open(out)
    assert im.size == (64, 64)
    assert round(im.info["dpi"][0]) == 300


def test_render_any_node_output(capsys, write_graph, tmp_path, gl):
    g = write_graph(ball_graph())
    out = tmp_path / "ao.png"
    code, _, err = run(capsys, "render", g, "-o", out, "--output", "ao.ao", "--size", "64x48")
    assert code == 0, err
    ao = np.asarray(Image.open(out).convert("L"))
    assert ao.shape == (48, 64)
    assert ao.min() < 250  # occlusion somewhere on the ball's rim


@pytest.mark.parametrize("tiled", [False, True])
def test_a_half_resolution_output_is_written_at_the_requested_size(capsys, write_graph, tmp_path, gl, tiled):
    doc = ball_graph()
    doc["nodes"][3]["params"]["half_resolution"] = True
    g = write_graph(doc)
    whole, out = tmp_path / "whole.png", tmp_path / "ao.png"
    assert run(capsys, "render", g, "-o", whole, "--output", "ao.ao", "--size", "150x110", "--ssaa", "2")[0] == 0
    extra = ["--max-tile", "160"] if tiled else []
    code, _, err = run(capsys, "render", g, "-o", out, "--output", "ao.ao", "--size", "150x110", "--ssaa", "2", *extra)
    assert code == 0, err
    ao = np.asarray(Image.open(out).convert("L")).astype(int)
    assert ao.shape == (110, 150)
    # each half-resolution pixel covers one output pixel at ssaa 2: the ball's rim is dark
    assert ao.min() < 200 and (ao == 255).mean() > 0.3
    assert (np.abs(ao - np.asarray(Image.open(whole).convert("L")).astype(int)) <= 8).mean() >= 0.99


def test_set_overrides_params_and_view(capsys, write_graph, tmp_path, gl):
    g = write_graph(ball_graph())
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert run(capsys, "render", g, "-o", a, "--size", "64x64")[0] == 0
    code, _, err = run(capsys, "render", g, "-o", b, "--size", "64x64", "--set", "hatch.spacing=12", "--set", "view.azimuth=120")
    assert code == 0, err
    assert not np.array_equal(np.asarray(Image.open(a)), np.asarray(Image.open(b)))


def _check_error(capsys, args, expected, out_file):
    code, stdout, err = run(capsys, *args)
    assert code == 2
    lines = err.strip().splitlines()
    assert lines and all(l.startswith("error: ") for l in lines), err
    assert any(expected in l for l in lines), err
    assert "Traceback" not in err
    assert not out_file.exists()


@pytest.mark.parametrize(
    "change,expected",
    [
        (lambda d: d["nodes"][4].update(type="Hatch"), "node 'hatch': unknown node type 'Hatch'"),
        (lambda d: d["nodes"][4]["params"].update(colour=1), "node 'hatch' (HatchLayer): unknown parameter 'colour'"),
        (lambda d: d["nodes"][4]["params"].update(width="x"), "node 'hatch' (HatchLayer): parameter 'width' = 'x'"),
        (lambda d: d["nodes"][4]["params"].update(width=99), "parameter 'width' = 99: Input should be less than or equal to 40"),
        (lambda d: d["links"].append({"from": "ghost.mesh", "to": "gb.meshes"}), "link 'ghost.mesh' -> 'gb.meshes': no node 'ghost'"),
        (lambda d: d["links"].append({"from": "iso.nope", "to": "gb.meshes"}), "node 'iso' (IsoExtract) has no output 'nope'"),
        (lambda d: d["links"].append({"from": "iso.mesh", "to": "hatch.ao"}), "output type Mesh does not fit input 'ao' of type Texture"),
        (lambda d: d["links"].pop(3), "node 'hatch' (HatchLayer): required input 'gbuffer' (GBuffer) is not connected"),
        (lambda d: (d["nodes"].append({"id": "g2", "type": "GBuffer"}), d["links"].append({"from": "iso.mesh", "to": "g2.meshes"}), d["links"].append({"from": "g2.gbuffer", "to": "ao.gbuffer"})), "node 'ao' (SSAO): input 'gbuffer' has 2 links"),
        (lambda d: (d["nodes"].append({"id": "c2", "type": "Composite"}), d["links"].append({"from": "hatch.ink", "to": "c2.layers"}), d["links"].append({"from": "c2.image", "to": "hatch.ao"})), "graph: cycle through nodes"),
        (lambda d: d["nodes"][0]["params"].update(path="missing.nii.gz"), "node 'vol' (VolumeSource): "),
        (lambda d: d["nodes"][0]["params"].update(path="corrupt.nii.gz"), "truncated or corrupt voxel data"),
        (lambda d: d["nodes"][0]["params"].update(path="garbage.nii"), "not a readable NIfTI or MGZ volume"),
        (lambda d: d["nodes"][0]["params"].update(path="series.nii.gz"), "is a 4D series of 3 volumes; set 'volume_index' (0 to 2)"),
    ],
)
@pytest.mark.parametrize("command", ["validate", "render"])
def test_invalid_graphs(capsys, write_graph, tmp_path, change, expected, command):
    doc = ball_graph()
    change(doc)
    g = write_graph(doc)
    out = tmp_path / "out.png"
    args = [command, g] + (["-o", out] if command == "render" else [])
    _check_error(capsys, args, expected, out)


def test_a_4d_volume_with_an_index_renders(capsys, write_graph, tmp_path, gl):
    doc = ball_graph()
    doc["nodes"][0]["params"] = {"path": "series.nii.gz", "volume_index": 2}
    out = tmp_path / "o.png"
    code, _, err = run(capsys, "render", write_graph(doc), "-o", out, "--size", "48x48")
    assert code == 0, err


@pytest.mark.parametrize(
    "extra,expected",
    [
        (["--size", "0x0"], "--size '0x0': width and height must be at least 1 pixel"),
        (["--size=-5x10"], "--size '-5x10': width and height must be at least 1 pixel"),
        (["--size", "big"], "--size 'big': expected WIDTHxHEIGHT in pixels"),
        (["--size", "100000x100000"], "the limit is 400000000 pixels"),
        (["--output", "iso.mesh"], "output 'iso.mesh' is a Mesh, not an image"),
        (["--output", "ghost.image"], "output 'ghost.image': no node 'ghost'"),
        (["--set", "hatch.width=-3"], "parameter 'width' = -3"),
        (["--set", "nobody.width=3"], "--set 'nobody.width': no node 'nobody'"),
        (["--set", "view.zoom=0"], "view.zoom: Input should be greater than 0"),
        (["--set", "view.azimut=30"], "view: no view setting 'azimut' (did you mean 'azimuth'?)"),
        (["--ssaa", "0"], "ssaa 0: must be between 1 and 8"),
    ],
)
def test_bad_options(capsys, write_graph, tmp_path, extra, expected):
    out = tmp_path / "out.png"
    _check_error(capsys, ["render", write_graph(ball_graph()), "-o", out] + extra, expected, out)


def test_bad_output_paths(capsys, write_graph, tmp_path):
    g = write_graph(ball_graph())
    _check_error(capsys, ["render", g, "-o", tmp_path / "fig.jpg"], "unsupported image extension '.jpg'", tmp_path / "fig.jpg")
    _check_error(capsys, ["render", g, "-o", tmp_path / "no" / "fig.png"], "does not exist", tmp_path / "no" / "fig.png")


def test_a_failed_render_keeps_an_existing_file(capsys, write_graph, tmp_path):
    doc = ball_graph()
    doc["nodes"][0]["params"]["path"] = "missing.nii.gz"
    out = tmp_path / "keep.png"
    out.write_bytes(b"old figure")
    code, _, err = run(capsys, "render", write_graph(doc), "-o", out)
    assert code == 2
    assert out.read_bytes() == b"old figure"


def test_validate_ok(capsys, write_graph):
    code, out, err = run(capsys, "validate", write_graph(ball_graph()))
    assert code == 0 and "ok (6 nodes, 6 links)" in out


def test_nodes_json_lists_every_node_with_its_schema(capsys):
    code, out, _ = run(capsys, "nodes", "--json")
    assert code == 0
    nodes = {n["type"]: n for n in json.loads(out)}
    for t in ("VolumeSource", "StreamlinesSource", "SurfaceSource", "IsoExtract", "GBuffer", "SSAO", "HatchLayer", "Composite"):
        assert t in nodes
    hatch = nodes["HatchLayer"]
    assert [i["name"] for i in hatch["inputs"]] == ["gbuffer", "ao", "halo"]
    assert hatch["inputs"][0]["type"] == "GBuffer" and hatch["outputs"][0] == {"name": "ink", "type": "Mask", "description": "Ink coverage, R8: 1 = ink."}
    width = hatch["params"]["properties"]["width"]
    assert width["minimum"] == 0.5 and width["maximum"] == 40 and width["default"] == 1.25


def test_nodes_show_list_defaults_as_json_lists(capsys):
    """Defaults made by a factory (lists) are shown as what they are: [] and the lists."""
    from pydantic_core import to_jsonable_python

    from inkgraph.registry import default_registry

    hatch = default_registry().get("HatchLayer").Params()
    code, out, _ = run(capsys, "nodes")
    assert code == 0
    lines = out.splitlines()
    assert "    - objects = []: Object ids to hatch; empty = all." in lines  # old: objects = ""
    directions = json.dumps(to_jsonable_python(hatch.directions))
    assert any(l.startswith(f"    - directions = {directions}: ") for l in lines)
    assert not any(' = "": ' in l for l in lines)
    code, out, _ = run(capsys, "nodes", "--json")
    props = {n["type"]: n for n in json.loads(out)}["HatchLayer"]["params"]["properties"]
    assert props["objects"]["default"] == [] and props["directions"]["default"] == json.loads(directions)
    code, out, _ = run(capsys, "nodes", "--markdown")
    assert f" | `{directions}` | Plane normal of each layer" in out and " | `[]` | Object ids to hatch" in out


def test_schema_command(capsys):
    code, out, _ = run(capsys, "schema")
    schema = json.loads(out)
    assert code == 0 and "format_version" in schema["properties"]


def test_bench_json(capsys, write_graph, gl):
    code, out, err = run(capsys, "bench", write_graph(ball_graph()), "--size", "64x48", "--frames", "3", "--json")
    assert code == 0, err
    r = json.loads(out)
    assert r["cold"]["seconds"] > 0 and r["orbit"]["frames"] == 3
    assert set(r["orbit"]["nodes"]) == {"gb", "ao", "hatch", "out"}
    assert r["param_change"]["param"] == "hatch.spacing"
    assert set(r["param_change"]["nodes"]) == {"hatch", "out"}
    assert "llvmpipe" in r["gl_renderer"] or r["gl_renderer"]
    assert r["preview"] is False


def test_bench_times_preview_frames_on_request(capsys, write_graph, gl):
    code, out, err = run(capsys, "bench", write_graph(ball_graph()), "--size", "64x48", "--frames", "2", "--preview")
    assert code == 0, err
    assert out.splitlines()[0].startswith("graph ") and "(ssaa 1, preview frames)" in out.splitlines()[0]


def test_the_process_exits_2_without_a_traceback(tmp_path):
    """The real console script, in a subprocess: one line, status 2."""
    out = tmp_path / "o.png"
    p = subprocess.run(
        [sys.executable, "-m", "inkgraph.cli", "render", str(presets_root() / "hatched_brain.json"), "-o", str(out), "--size", "0x0"],
        capture_output=True, text=True, cwd=tmp_path,  # not the checkout: test the installed package
    )
    assert p.returncode == 2
    assert p.stderr == "error: --size '0x0': width and height must be at least 1 pixel\n"
    assert not out.exists()


def test_default_preset_renders(tmp_path):
    """The README's figure: white background, black hatching on the brain only."""
    out = tmp_path / "brain.png"
    mask = tmp_path / "mask.png"
    preset = presets_root() / "hatched_brain.json"
    for args in ([], ["--output", "gbuffer.gbuffer"]):
        target = out if not args else mask
        p = subprocess.run([sys.executable, "-m", "inkgraph.cli", "render", str(preset), "-o", str(target), "--size", "234x222", "--ssaa", "1"] + args,
                           capture_output=True, text=True, cwd=tmp_path)
        assert p.returncode == 0, p.stderr
    img = np.asarray(Image.open(out).convert("L"))
    obj = ~(np.asarray(Image.open(mask).convert("RGB")) == 255).all(-1)
    assert img.shape == (222, 234)
    ink = img < 128
    assert (img[~obj] == 255).all()
    assert ink[obj].mean() > 0.03


def test_line_art_tiff_is_one_bit_group4(capsys, write_graph, tmp_path, gl):
    g = write_graph(ball_graph())
    out = tmp_path / "print.tif"
    code, _, err = run(capsys, "render", g, "-o", out, "--size", "96x80", "--dpi", "1200")
    assert code == 0, err
    im = Image.open(out)
    assert im.mode == "1" and im.info["compression"] == "group4"
    assert round(im.info["dpi"][0]) == 1200
    out8 = tmp_path / "gray.tif"
    assert run(capsys, "render", g, "-o", out8, "--size", "96x80", "--bits", "8")[0] == 0
    assert Image.open(out8).mode == "L"


def test_stereo_and_tiles_from_the_cli(capsys, write_graph, tmp_path, gl):
    g = write_graph(ball_graph())
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert run(capsys, "render", g, "-o", a, "--size", "96x80", "--stereo", "anaglyph")[0] == 0
    rgb = np.asarray(Image.open(a).convert("RGB"))
    assert not np.array_equal(rgb[..., 0], rgb[..., 1])      # red and cyan eyes differ
    assert run(capsys, "render", g, "-o", b, "--size", "200x160", "--max-tile", "128")[0] == 0
    _check_error(capsys, ["render", g, "-o", tmp_path / "c.png", "--max-tile", "10"], "--max-tile 10: must be at least 64", tmp_path / "c.png")


def test_the_committed_node_reference_is_current(capsys):
    from pathlib import Path

    committed = Path(__file__).resolve().parent.parent / "docs" / "nodes.md"
    code, out, _ = run(capsys, "nodes", "--markdown")
    assert code == 0
    assert committed.read_text() == out, "docs/nodes.md is stale: run `inkgraph nodes --markdown > docs/nodes.md`"
