"""`inkgraph validate` says how each thresholding node reads its map (issue 15 item 2):
one `note:` line per node with what was inferred, a `warning:` line for a guess."""
from __future__ import annotations

import json

import nibabel as nib
import pytest

from inkgraph.cli import main

from conftest import sphere_volume
from test_value_scale import _encodings, _gray_fraction


def _graph(tmp_path, seg: str, **cut) -> str:
    doc = {
        "format_version": 1,
        "nodes": [
            {"id": "t1", "type": "VolumeSource", "params": {"path": "t1.nii.gz"}},
            {"id": "gm", "type": "VolumeSource", "params": {"path": seg}},
            {"id": "planes", "type": "CuttingPlanes", "params": {}},
            {"id": "cut", "type": "PlaneMask", "params": {"threshold": 50.0, **cut}},
        ],
        "links": [
            {"from": "planes.planes", "to": "cut.planes"},
            {"from": "t1.volume", "to": "cut.volume"},
            {"from": "gm.volume", "to": "cut.segmentation"},
        ],
        "output": "cut.mask",
    }
    path = tmp_path / "g.json"
    path.write_text(json.dumps(doc))
    return str(path)


@pytest.mark.parametrize(
    "seg, params, note",
    [
        ("byte_scaled.nii.gz", {}, "uint8 x 0.00392, values 0 to 1; its largest stored code is 1: a probability map (full scale 1); gray matter at and above 0.5 of it (0.5)"),
        ("float255.nii.gz", {}, "float32, values 0 to 255: a byte map (full scale 255); gray matter at and above 0.5 of it (127.5)"),
        ("percent.nii.gz", {"gray_threshold": 0.4}, "uint8, values 0 to 100: a percent map (full scale 100); gray matter at and above 0.4 of it (40)"),
        ("byte.nii.gz", {"gray_scale": 255}, "gray_scale 255.0; uint8, values 0 to 255: a map (full scale 255); gray matter at and above 0.5 of it (127.5)"),
        ("labels.nii.gz", {"gray_labels": [2]}, "a label volume; gray matter where it holds label 2"),
    ],
)
def test_validate_says_what_was_inferred(capsys, tmp_path, seg, params, note):
    _encodings(tmp_path)
    g = _graph(tmp_path, seg, **params)
    assert main(["validate", g]) == 0
    out, err = capsys.readouterr()
    assert out.splitlines() == [f"note: node 'cut' (PlaneMask): segmentation {tmp_path / seg}: {note}", f"{g}: ok (4 nodes, 3 links)"]
    assert err == ""


def test_validate_warns_of_a_guess(capsys, tmp_path):
    _encodings(tmp_path)
    ball = sphere_volume()
    nib.save(nib.Nifti1Image(_gray_fraction(ball) * 1.7, ball.affine), tmp_path / "odd.nii.gz")
    g = _graph(tmp_path, "odd.nii.gz")
    assert main(["validate", g]) == 0
    out, err = capsys.readouterr()
    assert err == (
        f"warning: node 'cut': segmentation {tmp_path / 'odd.nii.gz'}: values reach only 1.7: taken as percent "
        "(full scale 100), which is a guess; set 'gray_scale' if that is wrong\n"
    )
    assert "a percent map (full scale 100)" in out
