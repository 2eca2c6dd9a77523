"""Unusual and broken data files: a clear error naming the file, or a correct render."""
from __future__ import annotations

import gzip

import nibabel as nib
import numpy as np
import pytest
from nibabel.streamlines import ArraySequence, Tractogram

from inkgraph.cli import main

from conftest import ball_graph, sphere_volume


def _fiber_graph(path: str) -> dict:
    doc = ball_graph()
    doc["nodes"] += [
        {"id": "tracts", "type": "StreamlinesSource", "params": {"path": path}},
        {"id": "fibers", "type": "FiberRender", "params": {}},
    ]
    doc["links"] += [
        {"from": "tracts.streamlines", "to": "fibers.streamlines"},
        {"from": "fibers.fibers", "to": "out.fibers"},
        {"from": "fibers.depth", "to": "out.fiber_depth"},
        {"from": "gb.gbuffer", "to": "out.gbuffer"},
    ]
    return doc


def _run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, err


def _trk(path, lines):
    t = Tractogram(ArraySequence(lines), affine_to_rasmm=np.eye(4))
    nib.streamlines.save(nib.streamlines.TrkFile(t, header={"dimensions": (10, 10, 10), "voxel_sizes": (1, 1, 1), "voxel_to_rasmm": np.eye(4)}), str(path))


@pytest.mark.parametrize("fmt", ["trk", "tck"])
def test_zero_streamlines_render_with_a_warning(capsys, write_graph, tmp_path, gl, fmt):
    g = write_graph(_fiber_graph(f"empty.{fmt}"))
    path = tmp_path / f"empty.{fmt}"
    if fmt == "trk":
        _trk(path, [])
    else:
        nib.streamlines.save(Tractogram(ArraySequence([]), affine_to_rasmm=np.eye(4)), str(path))
    code, err = _run(capsys, "render", g, "-o", tmp_path / "o.png", "--size", "64x48")
    assert code == 0, err
    assert f"warning: {path}: holds no streamlines" in err


def test_nan_streamlines_are_dropped_with_a_warning(capsys, write_graph, tmp_path, gl):
    lines = [np.zeros((5, 3), np.float32) + i for i in range(3)]
    lines[1][2, 0] = np.nan
    _trk(tmp_path / "nan.trk", lines)
    g = write_graph(_fiber_graph("nan.trk"))
    code, err = _run(capsys, "render", g, "-o", tmp_path / "o.png", "--size", "64x48")
    assert code == 0, err
    assert "dropped 1 streamlines with NaN or infinite points" in err


def test_single_point_streamlines_render(capsys, write_graph, tmp_path, gl):
    _trk(tmp_path / "dots.trk", [np.zeros((1, 3), np.float32), np.ones((1, 3), np.float32)])
    g = write_graph(_fiber_graph("dots.trk"))
    code, err = _run(capsys, "render", g, "-o", tmp_path / "o.png", "--size", "64x48")
    assert code == 0, err


@pytest.mark.parametrize(
    "name,content,message",
    [
        ("bad.trk", b"TRACK" + b"\0" * 50, "bad.trk: not a readable .trk file"),
        ("bad.tck", b"mrtrix tracks\nnonsense\n", "bad.tck: not a readable .tck file"),
        ("bad.trx", b"PK\x03\x04 not a zip", "bad.trx: not a readable .trx file"),
        ("tracts.vtk", b"# vtk DataFile", "tracts.vtk: not a readable VTK file"),
        ("tracts.xyz", b"x y z\n", "tracts.xyz: unsupported streamline format '.xyz' (use .trk, .tck, .trx or .vtk)"),
        ("lh.pial", b"\xff\xff\xfe" + b"\0" * 60, "lh.pial: is a surface file (FreeSurfer), not streamlines; read it with a SurfaceSource node"),
    ],
)
def test_corrupt_streamline_files(capsys, write_graph, tmp_path, name, content, message):
    (tmp_path / name).write_bytes(content)
    g = write_graph(_fiber_graph(name))
    for cmd in ("validate", "render"):
        args = [cmd, g] + (["-o", tmp_path / "o.png"] if cmd == "render" else [])
        code, err = _run(capsys, *args)
        assert code == 2 and err.startswith("error: node 'tracts' (StreamlinesSource): ") and message in err, err
        assert "Traceback" not in err and not (tmp_path / "o.png").exists()


def test_nan_and_inf_voxels_are_ignored_with_a_warning(capsys, write_graph, tmp_path, gl):
    img = sphere_volume()
    d = img.get_fdata().astype(np.float32)
    d[0, 0, 0], d[1, 0, 0] = np.nan, np.inf
    nib.save(nib.Nifti1Image(d, img.affine), tmp_path / "nan.nii.gz")
    code, err = _run(capsys, "render", write_graph(ball_graph("nan.nii.gz")), "-o", tmp_path / "o.png", "--size", "64x48")
    assert code == 0, err
    assert "2 NaN or infinite voxels are treated as 0" in err


def test_an_all_zero_volume_gives_an_empty_surface_and_a_warning(capsys, write_graph, tmp_path, gl):
    img = sphere_volume()
    nib.save(nib.Nifti1Image(np.zeros(img.shape, np.float32), img.affine), tmp_path / "zero.nii.gz")
    code, err = _run(capsys, "render", write_graph(ball_graph("zero.nii.gz")), "-o", tmp_path / "o.png", "--size", "64x48")
    assert code == 0, err
    assert "lies outside the volume's values (0 to 0); the surface is empty" in err


def test_truncated_mgz(capsys, write_graph, tmp_path):
    img = sphere_volume()
    nib.save(nib.MGHImage(img.get_fdata().astype(np.float32), img.affine), tmp_path / "ball.mgz")
    raw = (tmp_path / "ball.mgz").read_bytes()
    (tmp_path / "cut.mgz").write_bytes(raw[: len(raw) // 2])
    code, err = _run(capsys, "validate", write_graph(ball_graph("cut.mgz")))
    assert code == 2 and "node 'vol' (VolumeSource): " in err and "cut.mgz" in err, err
