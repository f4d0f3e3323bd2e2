# SPDX-License-Identifier: GPL-3.0-or-later
"""DICOM series folders (issue 19), made here with pydicom from the repository's real oblique MR volume, read
by fovea and by dcm2niix (the field's reference converter), compared on geometry and voxels.

usage: dicom_series.py BIN DATA_DIR WORK

Series written: the real MR series' grid (oblique, 7 mm slices) with shuffled file names and InstanceNumbers
that run backwards, a rescale (slope 1, intercept -1024 on stored unsigned values), SliceThickness; the same
as RLE Lossless (a compressed transfer syntax GDCM decodes); a folder with a second series; a missing slice;
a gantry tilt; mixed image sizes; a folder of non-DICOM files; a slice with a short pixel buffer; an empty
folder. fovea must read the good ones with the geometry written (and dcm2niix's), and refuse the others with
one line naming the folder and the problem, exit 1, nothing written.
"""
import glob
import json
import os
import random
import shutil
import subprocess
import sys

import nibabel as nib
import nrrd
import numpy as np
from pydicom.dataset import Dataset, FileMetaDataset
from pydicom.uid import ExplicitVRLittleEndian, RLELossless, generate_uid

from format_checks import DATA, WORK, check, finish, lps_affine, run


data, header = nrrd.read(os.path.join(DATA, "mr_brain_pd_oblique_series.nrrd"))  # x, y, z; int16
D = np.asarray(header["space directions"], float).T  # columns: axis vectors (direction x spacing), LPS
origin = np.asarray(header["space origin"], float)
spacing = np.linalg.norm(D, axis=0)
axes = D / spacing
data = data[:, :, :12]  # 12 slices keep the test quick
rng = random.Random(7)


def write_series(folder, volume, *, uid=None, description="fovea test PD", compress=False, drop=None, tilt=0.0,
                 short=None, resize=None):
    os.makedirs(folder, exist_ok=True)
    uid = uid or generate_uid()
    study = generate_uid()
    frame = generate_uid()
    nz = volume.shape[2]
    order = list(range(nz))
    rng.shuffle(order)  # file names in no particular order
    for name_index, k in enumerate(order):
        if drop is not None and k == drop:
            continue
        img = volume[:, :, k]
        if resize is not None and k == resize:
            img = img[:-2, :]
        rows, cols = img.shape[1], img.shape[0]
        ds = Dataset()
        ds.file_meta = FileMetaDataset()
        ds.file_meta.MediaStorageSOPClassUID = "1.2.840.10008.5.1.4.1.1.4"
        ds.file_meta.MediaStorageSOPInstanceUID = generate_uid()
        ds.file_meta.TransferSyntaxUID = ExplicitVRLittleEndian
        ds.SOPClassUID = ds.file_meta.MediaStorageSOPClassUID
        ds.SOPInstanceUID = ds.file_meta.MediaStorageSOPInstanceUID
        ds.Modality = "MR"
        ds.PatientName = "Fovea^Test"
        ds.PatientID = "fovea"
        ds.StudyInstanceUID = study
        ds.SeriesInstanceUID = uid
        ds.FrameOfReferenceUID = frame
        ds.SeriesDescription = description
        ds.SeriesNumber = 1
        ds.InstanceNumber = nz - k  # backwards: sorting by it would flip the stack
        position = origin + D[:, 2] * k + tilt * k * axes[:, 1] * spacing[2]
        ds.ImagePositionPatient = [f"{v:.6f}" for v in position]
        ds.ImageOrientationPatient = [f"{v:.8f}" for v in np.concatenate([axes[:, 0], axes[:, 1]])]
        ds.PixelSpacing = [f"{spacing[1]:.6f}", f"{spacing[0]:.6f}"]  # between rows, between columns
        ds.SliceThickness = f"{spacing[2]:.4f}"
        ds.Rows, ds.Columns = rows, cols
        ds.SamplesPerPixel = 1
        ds.PhotometricInterpretation = "MONOCHROME2"
        ds.BitsAllocated = 16
        ds.BitsStored = 16
        ds.HighBit = 15
        ds.PixelRepresentation = 0  # unsigned stored values ...
        ds.RescaleIntercept = "-1024"  # ... that the rescale makes signed
        ds.RescaleSlope = "1"
        stored = (img.T.astype(np.int32) + 1024).astype(np.uint16)  # rows are y, columns x
        ds.PixelData = stored.tobytes()
        if short is not None and k == short:
            ds.PixelData = stored.tobytes()[: stored.nbytes // 2]
        if compress:
            ds.compress(RLELossless, stored)
        ds.save_as(os.path.join(folder, f"{uid[-6:]}-{name_index * 37 % 101:03d}"), enforce_file_format=True)
    return uid


def fovea_read(folder, *extra):
    r = run("fovea-volume-info", folder, "--json", *extra)
    if r.returncode != 0:
        return None, None, r.stderr.strip()
    info = json.loads(r.stdout)
    out = os.path.join(WORK, os.path.basename(folder) + ".nrrd")
    c = run("fovea-volume-convert", folder, "-o", out, "--type", "float", *extra)
    voxels = nrrd.read(out)[0] if c.returncode == 0 else None
    return info, voxels, (r.stderr + c.stderr).strip()


shutil.rmtree(WORK, ignore_errors=True)
os.makedirs(WORK)
expected = np.zeros((3, 4))
expected[:, :3] = D
expected[:, 3] = origin

# --- good series: fovea's geometry and voxels are the ones written, and dcm2niix's ----------------------
for name, kwargs in (("plain", {}), ("rle", {"compress": True})):
    folder = os.path.join(WORK, name)
    write_series(folder, data, **kwargs)
    info, voxels, stderr = fovea_read(folder)
    check(info is not None, f"{name}: fovea reads the folder ({stderr[:150]})")
    if info is None:
        continue
    err = np.abs(lps_affine(info) - expected).max()
    check(err < 1e-4, f"{name}: geometry is the written one (sorted along the normal, not by name or InstanceNumber; {err:.2g})")
    check(info["format"] == "DICOM" and info["size"] == list(data.shape), f"{name}: DICOM, size {info['size']}")
    check(voxels is not None and np.array_equal(voxels, data.astype(np.float32)), f"{name}: voxels are the written ones, rescale applied")
    # The slice thickness reaches resample-iso --method auto as the header's.
    rep = os.path.join(WORK, name + "-auto.json")
    r = run("resample-iso", folder, "-o", os.path.join(WORK, name + "-iso.nrrd"), "--spacing", "3.5", "--report", rep)
    ok = r.returncode == 0 and "SliceThickness" not in r.stderr
    if ok:
        auto = json.load(open(rep))["results"]["auto"]
        ok = any(str(v.get("slice_thickness_source", "")).startswith("header") for v in auto.values())
    check(ok, f"{name}: resample-iso's auto takes SliceThickness as the slice profile ({r.stderr.strip()[:120]})")
    # Converted to NRRD it keeps it (the `thicknesses` field), so auto reads the same profile from the copy;
    # resampled, it has none (the input's profile does not describe the output's slices).
    converted = os.path.join(WORK, os.path.basename(folder) + ".nrrd")
    thick = nrrd.read_header(converted).get("thicknesses")
    check(thick is not None and np.isnan(thick[:2]).all() and abs(thick[2] - float(f"{spacing[2]:.4f}")) < 1e-9,
          f"{name}: the NRRD copy records SliceThickness as its thicknesses ({thick})")
    r = run("resample-iso", converted, "-o", os.path.join(WORK, name + "-copy-iso.nrrd"), "--spacing", "3.5", "--report", rep)
    ok = r.returncode == 0
    if ok:
        auto = json.load(open(rep))["results"]["auto"]
        ok = any(str(v.get("slice_thickness_source", "")).startswith("header") for v in auto.values())
    check(ok, f"{name}: resample-iso's auto takes the copy's thicknesses as the slice profile ({r.stderr.strip()[:120]})")
    check("thicknesses" not in nrrd.read_header(os.path.join(WORK, name + "-copy-iso.nrrd")),
          f"{name}: resample-iso's output records no slice thickness")
    rotated = os.path.join(WORK, name + "-copy-rotated.nrrd")
    r = run("rotate-scaled", converted, "-o", rotated, "--rotate", "0,0,10")
    check(r.returncode == 0 and "thicknesses" not in nrrd.read_header(rotated),
          f"{name}: rotate-scaled's output records no slice thickness ({r.stderr.strip()[:120]})")
    # dcm2niix, the field's reference converter: the same grid and the same voxels (compared in world space).
    d2n = shutil.which("dcm2niix", path=os.path.dirname(sys.executable)) or shutil.which("dcm2niix")
    out_dir = os.path.join(WORK, name + "-dcm2niix")
    os.makedirs(out_dir)
    r = subprocess.run([d2n, "-z", "n", "-f", "vol", "-o", out_dir, folder], capture_output=True, text=True)
    nii = glob.glob(os.path.join(out_dir, "*.nii"))
    check(r.returncode == 0 and len(nii) == 1, f"{name}: dcm2niix converts it ({r.stdout.strip()[-120:]})")
    if nii:
        theirs = nib.as_closest_canonical(nib.load(nii[0]))
        mine_path = os.path.join(WORK, name + "-fovea.nii")
        run("fovea-volume-convert", folder, "-o", mine_path)
        mine = nib.as_closest_canonical(nib.load(mine_path))
        aff = np.abs(theirs.affine - mine.affine).max()
        same = theirs.shape == mine.shape and np.abs(np.asanyarray(theirs.dataobj, np.float64) - mine.get_fdata()).max() == 0
        check(aff < 1e-3 and same, f"{name}: fovea and dcm2niix agree on the affine ({aff:.2g} mm) and the voxels")
        # dcm2niix's BIDS sidecar (vol.json) carries SliceThickness, which NIfTI has no field for: auto reads it.
        sidecar = os.path.splitext(nii[0])[0] + ".json"
        said = json.load(open(sidecar)).get("SliceThickness") if os.path.exists(sidecar) else None
        check(said is not None and abs(said - float(f"{spacing[2]:.4f}")) < 1e-9,
              f"{name}: dcm2niix's sidecar holds SliceThickness ({said})")
        r = run("resample-iso", nii[0], "-o", os.path.join(WORK, name + "-nii-iso.nrrd"), "--spacing", "3.5", "--report", rep)
        auto = json.load(open(rep))["results"]["auto"] if r.returncode == 0 else {}
        used = [v.get("slice_thickness_mm") for v in auto.values() if "sidecar" in str(v.get("slice_thickness_source", ""))]
        check(used and abs(used[0] - float(f"{spacing[2]:.4f}")) < 1e-9,
              f"{name}: resample-iso's auto takes the NIfTI's sidecar SliceThickness as the slice profile ({used}; {r.stderr.strip()[:120]})")
        # A sidecar that says nothing usable is named in a warning and ignored (the profile is then estimated).
        with open(sidecar, "w") as f:
            json.dump({"SliceThickness": "thin"}, f)
        r = run("resample-iso", nii[0], "-o", os.path.join(WORK, name + "-nii-iso2.nrrd"), "--spacing", "3.5", "--report", rep)
        auto = json.load(open(rep))["results"]["auto"] if r.returncode == 0 else {}
        check(r.returncode == 0 and "vol.json: SliceThickness \"thin\" is not a number > 0" in r.stderr
              and all("sidecar" not in str(v.get("slice_thickness_source", "")) for v in auto.values()),
              f"{name}: a sidecar's unusable SliceThickness is named and ignored ({r.stderr.strip()[:160]})")

# --- a pipeline takes a DICOM folder as an input; its stem is the folder's name -------------------------------
spec = os.path.join(os.path.dirname(__file__), "..", "..", "pipelines", "slice-interpolation.json")
pipe_out = os.path.join(WORK, "pipeline")
r = run("fovea-pipeline", "run", spec, "--input", os.path.join(WORK, "plain") + "/", "--set", f"output_dir={pipe_out}", "--quiet")
made = sorted(os.listdir(pipe_out)) if os.path.isdir(pipe_out) else []
check(r.returncode == 0 and [f for f in made if not f.startswith(".")] == ["plain_iso.nrrd"], f"pipeline on a DICOM folder: {made} ({r.stderr.strip()[:100]})")

# --- two series in one folder -----------------------------------------------------------------------------
folder = os.path.join(WORK, "two")
first = write_series(folder, data, description="first")
second = write_series(folder, data[:, :, :5], description="second")
r = run("fovea-volume-convert", folder, "-o", os.path.join(WORK, "two.nrrd"))
lines = [l for l in r.stderr.splitlines() if l.strip()]
check(r.returncode == 1 and len(lines) == 1 and first in lines[0] and second in lines[0] and "--series" in lines[0]
      and "12 files" in lines[0] and "5 files" in lines[0], f"two series: refused with one line listing both ({lines[:1]})")
r = run("fovea-volume-info", folder)
check(r.returncode == 0 and first in r.stdout and second in r.stdout, "two series: volume-info lists them")
info, voxels, stderr = fovea_read(folder, "--series", second)
check(info is not None and info["size"] == [data.shape[0], data.shape[1], 5], f"two series: --series picks one ({stderr[:100]})")

# --- refused: one line naming the folder and the problem, exit 1, nothing written -----------------------
bad = {
    "missing-slice": ({"drop": 5}, "non-uniform slice spacing"),
    "tilt": ({"tilt": 0.1}, "gantry tilt"),
    "mixed-sizes": ({"resize": 3}, "mixed image sizes"),
    "short-pixels": ({"short": 4}, "a short pixel buffer"),
}
for name, (kwargs, message) in bad.items():
    folder = os.path.join(WORK, name)
    write_series(folder, data, **kwargs)
    bad[name] = (folder, message)
os.makedirs(os.path.join(WORK, "not-dicom"))
for i in range(3):
    open(os.path.join(WORK, "not-dicom", f"file{i}.dcm"), "w").write("not a DICOM file\n" * 50)
bad["not-dicom"] = (os.path.join(WORK, "not-dicom"), "a folder with no DICOM images")
os.makedirs(os.path.join(WORK, "empty"))
bad["empty"] = (os.path.join(WORK, "empty"), "a folder with no DICOM images")
for name, (folder, message) in bad.items():
    out = os.path.join(WORK, name + "-out.nrrd")
    r = run("resample-iso", folder, "-o", out, "--spacing", "2")
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    check(r.returncode == 1 and len(lines) == 1 and lines[0].startswith("resample-iso: " + folder) and message in lines[0]
          and not os.path.exists(out), f"{name}: one line naming the folder and '{message}', exit 1, no output ({r.returncode}: {lines[:2]})")

finish()
