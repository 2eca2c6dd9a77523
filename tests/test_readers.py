"""The reader registry (issue 16 item 5): suffix or first bytes -> reader, per kind; one
module per format; a file of the wrong kind names the source node that reads it
(issue 15 item 7); nibabel's console messages become one error line (item 9)."""
from __future__ import annotations

import json
import re
from pathlib import Path

import nibabel as nib
import numpy as np
import pytest

from inkgraph import DataError, testing
from inkgraph.cli import main
from inkgraph.errors import DataWarning
from inkgraph.nodes import StreamlinesSource, SurfaceSource, VolumeSource
from inkgraph.readers import (
    Reader,
    ReaderRegistry,
    WrongKindError,
    default_readers,
    read_streamlines,
    read_surface,
    read_volume,
)
from inkgraph.readers.freesurfer import tkr_to_scanner

from conftest import ball_graph, sphere_volume

REPO = Path(__file__).resolve().parent.parent

_OCTA_V = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], np.float64) * 20
_OCTA_F = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]], np.int64)


def _gifti(path):
    nib.save(nib.gifti.GiftiImage(darrays=[
        nib.gifti.GiftiDataArray(_OCTA_V.astype(np.float32), intent="NIFTI_INTENT_POINTSET"),
        nib.gifti.GiftiDataArray(_OCTA_F.astype(np.int32), intent="NIFTI_INTENT_TRIANGLE"),
    ]), path)
    return path


def _vtk_ascii(path, version="4.2", quads=False, lines=None):
    out = [f"# vtk DataFile Version {version}", "an octahedron", "ASCII", "DATASET POLYDATA", f"POINTS {len(_OCTA_V)} float"]
    out += [" ".join(f"{x:g}" for x in p) for p in _OCTA_V]
    if lines is not None:
        out.append(f"LINES {len(lines)} {sum(len(l) + 1 for l in lines)}")
        out += [" ".join(str(i) for i in [len(l), *l]) for l in lines]
    elif version.startswith("5"):
        offsets = np.arange(0, 3 * len(_OCTA_F) + 1, 3)
        out += [f"POLYGONS {len(offsets)} {_OCTA_F.size}", "OFFSETS vtktypeint64", " ".join(map(str, offsets)),
                "CONNECTIVITY vtktypeint64", " ".join(map(str, _OCTA_F.ravel()))]
    elif quads:   # the bottom four triangles as two quads, fanned back into the same triangles
        out += ["POLYGONS 6 26", "3 0 2 4", "3 2 1 4", "3 1 3 4", "3 3 0 4", "4 5 2 0 3", "4 5 3 1 2"]
    else:
        out.append(f"POLYGONS {len(_OCTA_F)} {4 * len(_OCTA_F)}")
        out += [f"3 {a} {b} {c}" for a, b, c in _OCTA_F]
    out += ["POINT_DATA 6", "SCALARS s float 1", "LOOKUP_TABLE default", "1 2 3 4 5 6"]
    Path(path).write_text("\n".join(out) + "\n")
    return path


def _vtk_binary(path):
    head = b"# vtk DataFile Version 3.0\nbinary octahedron\nBINARY\nDATASET POLYDATA\n"
    body = f"POINTS {len(_OCTA_V)} float\n".encode() + _OCTA_V.astype(">f4").tobytes() + b"\n"
    cells = np.column_stack([np.full(len(_OCTA_F), 3), _OCTA_F]).astype(">i4")
    body += f"POLYGONS {len(_OCTA_F)} {cells.size}\n".encode() + cells.tobytes() + b"\n"
    Path(path).write_bytes(head + body)
    return path


def _faces_as_sets(faces):
    return sorted(tuple(sorted(f)) for f in np.asarray(faces).tolist())


@pytest.mark.parametrize("maker", ["gifti", "vtk4", "vtk5", "vtk_binary", "vtk_quads", "freesurfer"])
def test_every_surface_format_reads_the_same_octahedron(tmp_path, maker):
    path = {
        "gifti": lambda: _gifti(tmp_path / "octa.surf.gii"),
        "vtk4": lambda: _vtk_ascii(tmp_path / "octa.vtk"),
        "vtk5": lambda: _vtk_ascii(tmp_path / "octa.vtk", version="5.1"),
        "vtk_binary": lambda: _vtk_binary(tmp_path / "octa.vtk"),
        "vtk_quads": lambda: _vtk_ascii(tmp_path / "octa.vtk", quads=True),
        "freesurfer": lambda: (nib.freesurfer.write_geometry(str(tmp_path / "lh.octa"), _OCTA_V, _OCTA_F) or tmp_path / "lh.octa"),
    }[maker]()
    with pytest.warns(DataWarning, match="no volume geometry") if maker == "freesurfer" else _no_warning():
        verts, faces = read_surface(path)
    np.testing.assert_allclose(verts, _OCTA_V, atol=1e-5)
    assert len(faces) == 8 and _faces_as_sets(faces) == _faces_as_sets(_OCTA_F)
    mesh = testing.run_node(SurfaceSource({"path": str(path)}))["mesh"] if maker == "vtk5" else None
    if mesh is not None:
        assert mesh.n_triangles == 8


class _no_warning:
    def __enter__(self):
        import warnings

        self._c = warnings.catch_warnings(record=True)
        self.caught = self._c.__enter__()
        warnings.simplefilter("always")

    def __exit__(self, *exc):
        self._c.__exit__(*exc)
        assert not [w for w in self.caught if issubclass(w.category, DataWarning)], [str(w.message) for w in self.caught]


def test_vtk_lines_are_streamlines(tmp_path):
    path = _vtk_ascii(tmp_path / "tracts.vtk", lines=[[0, 2, 1], [3, 4], [5]])
    s = read_streamlines(path)
    assert s.lengths.tolist() == [3, 2, 1] and s.offsets.tolist() == [0, 3, 5]
    np.testing.assert_allclose(s.points, _OCTA_V[[0, 2, 1, 3, 4, 5]])
    with pytest.raises(WrongKindError, match=r"tracts.vtk: VTK file holds lines \(streamlines\), not polygons"):
        read_surface(path)
    with pytest.raises(DataError, match=r"tracts.vtk: VTK file holds lines \(streamlines\), not polygons; read it with a StreamlinesSource node"):
        testing.run_node(SurfaceSource({"path": str(path)}))


def test_freesurfer_surfaces_are_placed_in_scanner_ras(tmp_path):
    # a conformed (LIA, 256^3, 1 mm) geometry: scanner RAS is tkr-RAS + c_ras
    c_ras = np.array([3.5, -17.25, 22.0])
    info = {"head": np.array([2, 0, 20], np.int32), "valid": "1  # volume info valid", "filename": "orig.mgz",
            "volume": np.array([256, 256, 256]), "voxelsize": np.array([1.0, 1.0, 1.0]),
            "xras": np.array([-1.0, 0, 0]), "yras": np.array([0, 0, -1.0]), "zras": np.array([0, 1.0, 0]), "cras": c_ras}
    nib.freesurfer.write_geometry(str(tmp_path / "lh.pial"), _OCTA_V, _OCTA_F, volume_info=info)
    verts, _ = read_surface(tmp_path / "lh.pial")
    np.testing.assert_allclose(verts, _OCTA_V + c_ras, atol=1e-4)
    # another geometry (RAS axes, 0.8 x 1 x 1.2 mm, 100 x 120 x 90): nibabel's MGH header
    # computes the same vox2ras and tkr vox2ras independently
    affine = np.diag([0.8, 1.0, 1.2, 1.0])
    affine[:3, 3] = (-40.0, 10.0, -55.0)
    hdr = nib.MGHImage(np.zeros((100, 120, 90), np.float32), affine).header
    expect = hdr.get_vox2ras() @ np.linalg.inv(hdr.get_vox2ras_tkr())
    mdc = affine[:3, :3] / np.array([0.8, 1.0, 1.2])
    got = tkr_to_scanner({"volume": [100, 120, 90], "voxelsize": [0.8, 1.0, 1.2], "xras": mdc[:, 0], "yras": mdc[:, 1],
                          "zras": mdc[:, 2], "cras": hdr.get_vox2ras()[:3, :3] @ np.array([50, 60, 45]) + hdr.get_vox2ras()[:3, 3]})
    np.testing.assert_allclose(got, expect, atol=1e-4)   # the MGH header holds float32


@pytest.mark.parametrize(
    "source, make, message",
    [
        (VolumeSource, lambda d: _gifti(d / "brain.gii"), "brain.gii: is a surface file (GIFTI), not a volume; read it with a SurfaceSource node"),
        (VolumeSource, lambda d: _vtk_ascii(d / "brain.vtk"), "brain.vtk: is a surface file (VTK surface), not a volume; read it with a SurfaceSource node"),
        (VolumeSource, lambda d: (nib.freesurfer.write_geometry(str(d / "lh.pial"), _OCTA_V, _OCTA_F) or d / "lh.pial"),
         "lh.pial: is a surface file (FreeSurfer), not a volume; read it with a SurfaceSource node"),
        (StreamlinesSource, lambda d: _gifti(d / "brain.gii"), "brain.gii: is a surface file (GIFTI), not streamlines; read it with a SurfaceSource node"),
        (StreamlinesSource, lambda d: (nib.save(sphere_volume(), d / "t1.nii.gz") or d / "t1.nii.gz"),
         "t1.nii.gz: is a volume file (NIfTI), not streamlines; read it with a VolumeSource node"),
        (SurfaceSource, lambda d: (nib.save(sphere_volume(), d / "t1.nii.gz") or d / "t1.nii.gz"),
         "t1.nii.gz: is a scalar volume (5000 voxels of non-integer value, 0 to 100), not a label or mask volume; "
         "for its iso-surface read it with a VolumeSource node and extract it with an IsoExtract node "
         "(a probability map: IsoExtract with 'scale' auto), or set 'label'"),
    ],
)
def test_a_file_of_another_kind_names_the_source_that_reads_it(capsys, tmp_path, source, make, message):
    path = make(tmp_path)
    node_type = source.type_name
    doc = {"format_version": 1, "nodes": [{"id": "src", "type": node_type, "params": {"path": str(path)}}], "links": []}
    (tmp_path / "g.json").write_text(json.dumps(doc))
    assert main(["validate", str(tmp_path / "g.json")]) == 2
    out, err = capsys.readouterr()
    assert err == f"error: node 'src' ({node_type}): {tmp_path}/{message}\n" and out == ""


def test_a_singular_affine_is_one_error_line(capsys, tmp_path):
    # pixdim 0 and a singular sform: nibabel logs "pixdim[1,2,3] should be non-zero" to the console
    nib.save(sphere_volume(), tmp_path / "flat.nii")
    raw = bytearray((tmp_path / "flat.nii").read_bytes())
    raw[80:84] = np.zeros(1, "<f4").tobytes()                  # pixdim[1] = 0
    raw[252:256] = np.array([0, 1], "<i2").tobytes()            # qform_code 0, sform_code 1
    raw[280:296] = np.zeros(4, "<f4").tobytes()                 # srow_x = 0
    (tmp_path / "flat.nii").write_bytes(bytes(raw))
    doc = ball_graph(str(tmp_path / "flat.nii"))
    (tmp_path / "g.json").write_text(json.dumps(doc))
    for cmd in (["validate"], ["render", "-o", str(tmp_path / "o.png")]):
        assert main([cmd[0], str(tmp_path / "g.json"), *cmd[1:]]) == 2
        out, err = capsys.readouterr()
        vol = next(n["id"] for n in doc["nodes"] if n["type"] == "VolumeSource")
        assert err == f"error: node '{vol}' (VolumeSource): {tmp_path / 'flat.nii'}: affine is singular (voxel sizes of zero?)\n"
    assert not (tmp_path / "o.png").exists()


def test_a_header_fix_of_a_readable_file_is_a_warning_naming_it(tmp_path, capfd):
    nib.save(sphere_volume(), tmp_path / "pz.nii")
    raw = bytearray((tmp_path / "pz.nii").read_bytes())
    raw[80:84] = np.zeros(1, "<f4").tobytes()                  # pixdim[1] = 0, the qform still decides
    raw[252:256] = np.array([1, 0], "<i2").tobytes()
    (tmp_path / "pz.nii").write_bytes(bytes(raw))
    with pytest.warns(DataWarning, match=re.escape(f"{tmp_path / 'pz.nii'}: pixdim[1,2,3] should be non-zero; setting 0 dims to 1")):
        read_volume(tmp_path / "pz.nii")
    assert capfd.readouterr().err == ""                         # nothing printed past the warning


def test_sniffing_finds_formats_whatever_their_name(tmp_path):
    nib.save(sphere_volume(), tmp_path / "ball.nii.gz")
    (tmp_path / "ball.volume").write_bytes((tmp_path / "ball.nii.gz").read_bytes())
    assert read_volume(tmp_path / "ball.volume").array.shape == (40, 40, 40)
    _vtk_ascii(tmp_path / "octa.polydata")
    assert len(read_surface(tmp_path / "octa.polydata")[1]) == 8
    nib.freesurfer.write_geometry(str(tmp_path / "rh.pial_semi_inflated"), _OCTA_V, _OCTA_F)
    with pytest.warns(DataWarning):
        assert len(read_surface(tmp_path / "rh.pial_semi_inflated")[1]) == 8


class _XyzReader(Reader):
    name = "XYZ points"
    kind = "streamlines"
    suffixes = (".xyz",)

    def read(self, path):
        from inkgraph.readers._streamlines import streamlines_data

        pts = np.loadtxt(path, ndmin=2)
        return streamlines_data(path, pts, np.array([len(pts)]))


def test_a_format_is_one_reader_class_and_one_registration(tmp_path):
    reg = ReaderRegistry()
    for r in default_readers().readers():
        reg.register(type(r))
    reg.register(_XyzReader)
    (tmp_path / "a.xyz").write_text("0 0 0\n1 2 3\n")
    assert reg.find(tmp_path / "a.xyz", "streamlines").read(tmp_path / "a.xyz").lengths.tolist() == [2]
    assert ".xyz" in reg.suffixes("streamlines") and ".xyz" not in default_readers().suffixes("streamlines")

    class Other(_XyzReader):
        pass

    with pytest.raises(Exception, match="reader 'XYZ points' .* is already registered by"):
        reg.register(Other)


def test_a_reader_class_without_read_is_refused_when_registered():
    from inkgraph.errors import InkgraphError
    from inkgraph.readers._registry import Reader

    class Half(Reader):             # a format that forgot its read method
        name, kind, suffixes = "half", "volume", (".half",)

    with pytest.raises(InkgraphError, match=r"^readers: Half from 'test_readers' defines no read method$"):
        ReaderRegistry().register(Half)


def test_readers_use_no_private_attributes_of_other_libraries():
    sources = "\n".join(p.read_text() for p in (REPO / "inkgraph" / "readers").glob("*.py"))
    assert not re.findall(r"\.(_data|_offsets|_lengths)\b", sources)


def test_the_read_cache_keys_and_size_are_kept(tmp_path):
    from inkgraph import readers

    nib.save(sphere_volume(), tmp_path / "ball.nii.gz")
    a = read_volume(tmp_path / "ball.nii.gz")
    assert read_volume(tmp_path / "ball.nii.gz") is a
    assert ("volume", readers.file_token(tmp_path / "ball.nii.gz"), None) in readers._CACHE
    for k in range(10):
        nib.save(sphere_volume(n=8), tmp_path / f"v{k}.nii.gz")
        read_volume(tmp_path / f"v{k}.nii.gz")
    assert len(readers._CACHE) == 8 and read_volume(tmp_path / "ball.nii.gz") is not a


class _EntryPoint:
    def __init__(self, name, value, load):
        self.name, self.value, self._load = name, value, load

    def load(self):
        return self._load()


def test_readers_come_from_the_entry_point_group(monkeypatch, tmp_path):
    from inkgraph.readers import _registry

    def broken():
        raise ImportError("no module named 'missing'")

    groups = []
    monkeypatch.setattr(_registry, "entry_points", lambda group: groups.append(group) or [
        _EntryPoint("xyz", "my_formats.xyz:_XyzReader", lambda: _XyzReader),
        _EntryPoint("gone", "missing.reader", broken),
    ])
    reg = ReaderRegistry()
    with pytest.warns(UserWarning, match=r"reader plugin 'gone' \(missing.reader\) failed to load: no module named 'missing'"):
        reg.load_entry_points()
    assert groups == ["inkgraph.readers"] and [r.name for r in reg.readers()] == ["XYZ points"]
