#!/usr/bin/env python3
"""Make "your own data" for the tutorial from the bundled dataset.

    python scripts/make_tutorial_data.py OUTDIR

Writes, in the formats a user brings from other tools:
  t1_lps.nii.gz        T1 in LPS voxel order (as DICOM converters write it), same world geometry
  gm_pve_lps.nii.gz    a gray-matter partial-volume map like FSL FAST's *_pve_1, LPS order
  tracts.tck           all bundled streamlines as MRtrix .tck (world RAS mm)
  tracts.trx           the same as TRX, with one group per bundle
  gm_255.nii.gz        the gray-matter map as floats 0-255 (as nilearn's copy of the ICBM152 map)
  aseg_like.nii.gz     a label volume with FreeSurfer's aseg codes (2/41 white matter, 3/42 cortex)
  brain.pial           the bundled brain surface in FreeSurfer's surface format (as lh.pial):
                       tkr-RAS vertices with the volume geometry (c_ras) that places them
  brain.vtk            the same surface as legacy binary VTK poly data
Only nibabel, numpy and trx-python are needed (inkgraph's own dependencies).
"""
from __future__ import annotations

import sys
from pathlib import Path

import nibabel as nib
import numpy as np

from inkgraph.readers import read_streamlines
from inkgraph.resources import data_root


def to_lps(img: nib.Nifti1Image) -> nib.Nifti1Image:
    """The same image with the first two voxel axes reversed (RAS -> LPS storage)."""
    data = np.asanyarray(img.dataobj)
    flip = np.diag([-1.0, -1.0, 1.0, 1.0])
    flip[0, 3] = data.shape[0] - 1
    flip[1, 3] = data.shape[1] - 1
    affine = img.affine @ flip
    out = nib.Nifti1Image(np.ascontiguousarray(data[::-1, ::-1, :]), affine, header=img.header)
    out.set_qform(affine, code=1)
    out.set_sform(affine, code=1)
    return out


def write_labels(root: Path, path: Path) -> None:
    """White matter and cortex labelled as FreeSurfer's aseg does, by hemisphere."""
    gm = nib.load(root / "icbm152_2009a" / "gm.nii.gz")
    wm = nib.load(root / "icbm152_2009a" / "wm.nii.gz").get_fdata(dtype=np.float32)
    g = gm.get_fdata(dtype=np.float32)
    ijk = np.indices(g.shape).reshape(3, -1).T
    right = ((ijk @ gm.affine[:3, :3].T + gm.affine[:3, 3])[:, 0] > 0).reshape(g.shape)
    labels = np.zeros(g.shape, np.int16)
    labels[wm > 0.5] = np.where(right, 41, 2)[wm > 0.5]
    labels[(g > 0.5) & (wm <= 0.5)] = np.where(right, 42, 3)[(g > 0.5) & (wm <= 0.5)]
    nib.save(nib.Nifti1Image(labels, gm.affine), path)


def write_surfaces(root: Path, out: Path) -> None:
    """The bundled GIFTI surface as FreeSurfer and VTK files."""
    gii = nib.load(root / "icbm152_2009a" / "brain_surface.gii")
    verts = np.asarray(gii.agg_data("NIFTI_INTENT_POINTSET"), np.float64)
    faces = np.asarray(gii.agg_data("NIFTI_INTENT_TRIANGLE"), np.int64)
    # FreeSurfer keeps vertices in tkr-RAS, c_ras away from scanner RAS, and records the
    # conformed (LIA, 256^3, 1 mm) volume geometry that places them
    c_ras = np.array([0.5, -17.0, 13.0])
    info = {"head": np.array([2, 0, 20], np.int32), "valid": "1  # volume info valid", "filename": "orig.mgz",
            "volume": np.array([256, 256, 256]), "voxelsize": np.array([1.0, 1.0, 1.0]),
            "xras": np.array([-1.0, 0.0, 0.0]), "yras": np.array([0.0, 0.0, -1.0]), "zras": np.array([0.0, 1.0, 0.0]),
            "cras": c_ras}
    nib.freesurfer.write_geometry(str(out / "brain.pial"), verts - c_ras, faces, volume_info=info)
    cells = np.column_stack([np.full(len(faces), 3), faces]).astype(">i4")
    (out / "brain.vtk").write_bytes(
        b"# vtk DataFile Version 3.0\nbrain surface\nBINARY\nDATASET POLYDATA\n"
        + f"POINTS {len(verts)} float\n".encode() + verts.astype(">f4").tobytes() + b"\n"
        + f"POLYGONS {len(faces)} {cells.size}\n".encode() + cells.tobytes() + b"\n"
    )


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    root = data_root()
    nib.save(to_lps(nib.load(root / "icbm152_2009a" / "t1.nii.gz")), out / "t1_lps.nii.gz")
    gm = nib.load(root / "icbm152_2009a" / "gm.nii.gz")
    pve = nib.Nifti1Image(gm.get_fdata(dtype=np.float32), gm.affine)
    nib.save(to_lps(pve), out / "gm_pve_lps.nii.gz")
    s = read_streamlines(root / "bundles" / "all_bundles.trx")
    lines = [s.points[o : o + n] for o, n in zip(s.offsets, s.lengths)]
    tract = nib.streamlines.Tractogram(nib.streamlines.ArraySequence(lines), affine_to_rasmm=np.eye(4))
    nib.streamlines.save(tract, str(out / "tracts.tck"))
    import shutil

    shutil.copy(root / "bundles" / "all_bundles.trx", out / "tracts.trx")
    nib.save(nib.Nifti1Image(gm.get_fdata(dtype=np.float32) * 255, gm.affine), out / "gm_255.nii.gz")
    write_labels(root, out / "aseg_like.nii.gz")
    write_surfaces(root, out)
    for f in sorted(out.iterdir()):
        print(f"{f}  {f.stat().st_size} bytes")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: make_tutorial_data.py OUTDIR")
    main(Path(sys.argv[1]))
