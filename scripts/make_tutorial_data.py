#!/usr/bin/env python3
"""Make "your own data" for the tutorial from the bundled dataset.

    python scripts/make_tutorial_data.py OUTDIR

Writes, in the formats a user brings from other tools:
  t1_lps.nii.gz        T1 in LPS voxel order (as DICOM converters write it), same world geometry
  gm_pve_lps.nii.gz    a gray-matter partial-volume map like FSL FAST's *_pve_1, LPS order
  tracts.tck           all bundled streamlines as MRtrix .tck (world RAS mm)
  tracts.trx           the same as TRX, with one group per bundle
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
    for f in sorted(out.iterdir()):
        print(f"{f}  {f.stat().st_size} bytes")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: make_tutorial_data.py OUTDIR")
    main(Path(sys.argv[1]))
