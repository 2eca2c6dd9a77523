"""Shared fixtures: one headless GL runtime per session, a GL-error check around
every test that uses it, and small data files made on the fly."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import nibabel as nib
import numpy as np
import pytest

import inkgraph
from inkgraph import testing

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def runtime():
    return testing.runtime()


@pytest.fixture
def gl(runtime):
    """The shared runtime; fails the test if it leaves a GL error behind."""
    before = runtime.ctx.error
    assert before == "GL_NO_ERROR", f"GL error pending before the test: {before}"
    yield runtime
    testing.release_all()
    after = runtime.ctx.error
    assert after == "GL_NO_ERROR", f"test left a GL error behind: {after}"


def sphere_volume(n: int = 40, radius: float = 14.0, voxel: float = 2.0) -> nib.Nifti1Image:
    """A bright ball (100 inside, 0 outside, smooth edge) in a RAS grid."""
    c = (n - 1) / 2
    g = np.mgrid[0:n, 0:n, 0:n].astype(np.float32)
    r = np.sqrt(((g - c) ** 2).sum(0))
    data = np.clip((radius - r) * 50 + 50, 0, 100).astype(np.float32)
    affine = np.diag([voxel, voxel, voxel, 1.0])
    affine[:3, 3] = -c * voxel
    return nib.Nifti1Image(data, affine)


@pytest.fixture(scope="session")
def data_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("data")
    img = sphere_volume()
    nib.save(img, d / "ball.nii.gz")
    four = nib.Nifti1Image(np.stack([img.get_fdata()] * 3, -1).astype(np.float32), img.affine)
    nib.save(four, d / "series.nii.gz")
    raw = (d / "ball.nii.gz").read_bytes()
    (d / "corrupt.nii.gz").write_bytes(raw[: len(raw) // 3])
    (d / "garbage.nii").write_bytes(b"this is not a nifti file at all" * 20)
    return d


def ball_graph(volume: str = "ball.nii.gz") -> dict:
    """The hatched-surface chain over the test ball, as a graph document."""
    return {
        "format_version": 1,
        "title": "ball",
        "nodes": [
            {"id": "vol", "type": "VolumeSource", "params": {"path": volume}},
            {"id": "iso", "type": "IsoExtract", "params": {"threshold": 50.0, "smooth": 0.0}},
            {"id": "gb", "type": "GBuffer", "params": {}},
            {"id": "ao", "type": "SSAO", "params": {"radius": 6.0, "samples": 8}},
            {"id": "hatch", "type": "HatchLayer", "params": {"spacing": 6.0, "width": 1.5}},
            {"id": "out", "type": "Composite", "params": {}},
        ],
        "links": [
            {"from": "vol.volume", "to": "iso.volume"},
            {"from": "iso.mesh", "to": "gb.meshes"},
            {"from": "gb.gbuffer", "to": "ao.gbuffer"},
            {"from": "gb.gbuffer", "to": "hatch.gbuffer"},
            {"from": "ao.ao", "to": "hatch.ao"},
            {"from": "hatch.ink", "to": "out.layers"},
        ],
        "view": {"azimuth": 30.0, "elevation": 20.0, "zoom": 1.2},
        "output": "out.image",
        "settings": {"size": [160, 128], "ssaa": 1},
    }


@pytest.fixture
def write_graph(data_dir, tmp_path):
    """Write a graph document next to the test data; returns its path."""

    def write(doc: dict, name: str = "graph.json") -> Path:
        for f in data_dir.iterdir():
            target = tmp_path / f.name
            if not target.exists():
                shutil.copy(f, target)
        p = tmp_path / name
        p.write_text(json.dumps(doc, indent=2))
        return p

    return write
