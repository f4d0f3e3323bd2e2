# SPDX-License-Identifier: GPL-3.0-or-later
"""NIfTI read and write checked against nibabel (issue 19), on real volumes saved with oblique affines.

usage: nifti_nibabel.py BIN DATA_DIR WORK

NIfTI files are made here by nibabel from the repository's real NRRD volumes (read with pynrrd), with every
way of stating the grid (sform, qform only, neither, the two disagreeing, a sheared sform), a scaling, the
other byte order, .nii and .nii.gz. fovea must read the grid nibabel's get_best_affine gives (in LPS), the
voxels nibabel's get_fdata gives, and write NIfTI whose affine nibabel reads back as resampled (centre kept,
spacing as asked, axes unchanged), sform and qform equal, units mm, the pixel type asked for. Hostile files
must give one line and exit 1 with nothing written.
"""
import json
import os
import shutil
import struct

import nibabel as nib
import nrrd
import numpy as np

from format_checks import DATA, WORK, check, finish, lps_affine, run


LPS = np.diag([-1.0, -1.0, 1.0])


def lps_affine_of_nrrd(header):
    """The 3x4 index -> LPS mm affine of a NRRD (space directions are columns: direction x spacing)."""
    a = np.zeros((3, 4))
    a[:, :3] = np.asarray(header["space directions"], dtype=float).T
    a[:, 3] = np.asarray(header["space origin"], dtype=float)
    return a


def ras4(lps34):
    a = np.eye(4)
    a[:3, :] = LPS @ lps34
    return a


def volume_info(path):
    r = run("fovea-volume-info", path, "--json")
    if r.returncode != 0:
        return None, r.stderr.strip()
    return json.loads(r.stdout), r.stderr.strip()


def read_back(path, work_name):
    """fovea's voxels of a file: converted to float NRRD by fovea, read by pynrrd."""
    out = os.path.join(WORK, work_name)
    r = run("fovea-volume-convert", path, "-o", out, "--type", "float")
    if r.returncode != 0:
        return None
    data, _ = nrrd.read(out)
    return np.asarray(data, dtype=np.float64)


shutil.rmtree(WORK, ignore_errors=True)
os.makedirs(WORK)
sources = {"pd": "mr_brain_pd_oblique_series.nrrd", "epi": "mr_epi_oblique_aniso_vox.nrrd"}
volumes = {}
for name, file in sources.items():
    data, header = nrrd.read(os.path.join(DATA, file))
    volumes[name] = (data, lps_affine_of_nrrd(header))

# --- reading: every way of stating the grid ---------------------------------------------------------------
for name, (data, lps) in volumes.items():
    affine = ras4(lps)
    cases = {}
    img = nib.Nifti1Image(data, affine)
    img.header.set_sform(affine, code=1)
    img.header.set_qform(affine, code=1)
    cases["both.nii.gz"] = img
    cases["both.nii"] = img
    q = nib.Nifti1Image(data, affine)
    q.header.set_sform(None, code=0)
    q.header.set_qform(affine, code=1)
    cases["qform-only.nii.gz"] = q
    none = nib.Nifti1Image(data, None)
    none.header.set_sform(None, code=0)
    none.header.set_qform(None, code=0)
    none.header.set_zooms(tuple(np.linalg.norm(lps[:, :3], axis=0)))
    cases["neither.nii.gz"] = none
    shifted = affine.copy()
    shifted[:3, 3] += [5.0, 0.0, 0.0]
    apart = nib.Nifti1Image(data, affine)
    apart.header.set_sform(affine, code=2)
    apart.header.set_qform(shifted, code=1)
    cases["disagree.nii.gz"] = apart
    sheared = affine.copy()
    sheared[0, 1] += 0.3 * np.linalg.norm(affine[:3, 1])
    # nibabel writes the image's own affine into the sform on save: give it the sheared one.
    shear = nib.Nifti1Image(data, sheared)
    shear.header.set_sform(sheared, code=2)
    shear.header.set_qform(affine, code=1)
    cases["sheared-sform.nii.gz"] = shear
    big = nib.Nifti1Image(data, affine, header=nib.Nifti1Header(endianness=">"))
    big.header.set_sform(affine, code=1)
    big.header.set_qform(affine, code=1)
    cases["big-endian.nii.gz"] = big
    scaled = nib.Nifti1Image(data.astype(np.int16), affine)
    scaled.header.set_data_dtype(np.int16)
    scaled.header.set_sform(affine, code=1)
    scaled.header.set_qform(affine, code=1)
    cases["scaled.nii.gz"] = scaled

    for case, img in cases.items():
        path = os.path.join(WORK, f"{name}-{case}")
        if case == "scaled.nii.gz":
            img.header.set_slope_inter(0.5, -100.0)
            img.to_filename(path)
            raw = np.asanyarray(nib.load(path).dataobj.get_unscaled())
            check(raw.dtype == np.int16, f"{name} {case}: nibabel stored int16 with a slope")
        else:
            img.to_filename(path)
        loaded = nib.load(path)
        info, stderr = volume_info(path)
        check(info is not None, f"{name} {case}: fovea reads it ({stderr})")
        if info is None:
            continue
        got = lps_affine(info)
        if case == "sheared-sform.nii.gz":
            # nibabel keeps the shear, which fovea's grid cannot hold: fovea takes the qform and says so.
            q_lps = LPS @ loaded.header.get_qform()[:3, :]
            errq = np.abs(got - q_lps).max()
            check(errq < 1e-4 and info.get("geometry_source") == "qform" and "qform is used" in stderr,
                  f"{name} {case}: the qform is used, with a warning ({errq:.2g}; {stderr[:90]})")
            continue
        expected = LPS @ loaded.affine[:3, :]  # nibabel's best affine, in LPS
        # float32 header fields: nibabel and fovea both compute in double from them; 1e-4 mm covers float32
        # rounding of offsets of a few hundred mm.
        err = np.abs(got - expected).max()
        check(err < 1e-4, f"{name} {case}: affine equals nibabel's best affine in LPS (max diff {err:.2g})")
        best = "sform" if loaded.header["sform_code"] > 0 else "qform" if loaded.header["qform_code"] > 0 else "pixdim"
        check(info.get("geometry_source") == best, f"{name} {case}: reports the {best} as the grid's source "
              f"({info.get('geometry_source')})")
        if case == "disagree.nii.gz":
            check("disagree by up to 5 mm" in stderr, f"{name} {case}: warns that sform and qform disagree ({stderr[:90]})")
        elif case == "neither.nii.gz":
            check("neither an sform nor a qform" in stderr, f"{name} {case}: warns that the grid is pixdim's")
        else:
            check(stderr == "", f"{name} {case}: no warning ({stderr[:90]})")
        voxels = read_back(path, f"{name}-{case}.nrrd")
        truth = loaded.get_fdata()
        check(voxels is not None and voxels.shape == truth.shape and np.abs(voxels - truth).max() <= 1e-6 * max(1.0, np.abs(truth).max()),
              f"{name} {case}: voxels equal nibabel's get_fdata")

# --- writing: resampled outputs have the affine nibabel expects -----------------------------------------
for name, (data, lps) in volumes.items():
    src = os.path.join(WORK, f"{name}-both.nii.gz")
    for out_name, args in ((f"{name}-iso.nii.gz", ["--spacing", "1.5", "--type", "int16"]),
                           (f"{name}-iso.nii", ["--spacing", "2.5", "--type", "float"])):
        out = os.path.join(WORK, out_name)
        r = run("resample-iso", src, "-o", out, *args)
        check(r.returncode == 0, f"resample-iso {name} -> {out_name} ({r.stderr.strip()[:120]})")
        if r.returncode != 0:
            continue
        a_in, a_out = nib.load(src), nib.load(out)
        h = a_out.header
        spacing = float(args[1])
        zooms = np.linalg.norm(a_out.affine[:3, :3], axis=0)
        check(np.allclose(zooms, spacing, atol=1e-5), f"{out_name}: spacing {spacing} on every axis ({zooms})")
        dirs_in = a_in.affine[:3, :3] / np.linalg.norm(a_in.affine[:3, :3], axis=0)
        dirs_out = a_out.affine[:3, :3] / zooms
        check(np.abs(dirs_in - dirs_out).max() < 1e-5, f"{out_name}: axes unchanged")
        centre_in = a_in.affine @ np.append((np.array(a_in.shape) - 1) / 2.0, 1.0)
        centre_out = a_out.affine @ np.append((np.array(a_out.shape) - 1) / 2.0, 1.0)
        check(np.abs(centre_in - centre_out).max() < 1e-3, f"{out_name}: centre kept ({np.abs(centre_in - centre_out).max():.2g} mm)")
        check(h["sform_code"] > 0 and h["qform_code"] > 0, f"{out_name}: sform and qform codes set ({h['sform_code']}, {h['qform_code']})")
        check(np.abs(h.get_sform() - h.get_qform()).max() < 1e-4, f"{out_name}: sform equals qform")
        check(h.get_xyzt_units()[0] == "mm", f"{out_name}: units mm")
        want = np.int16 if args[-1] == "int16" else np.float32
        check(a_out.get_data_dtype() == want, f"{out_name}: pixel type {want.__name__} as asked ({a_out.get_data_dtype()})")
    # A NIfTI written by fovea reads back through nibabel with fovea's own voxels.
    out = os.path.join(WORK, f"{name}-copy.nii.gz")
    r = run("fovea-volume-convert", os.path.join(DATA, sources[name]), "-o", out)
    ok = r.returncode == 0
    if ok:
        back = nib.load(out)
        ok = np.array_equal(np.asanyarray(back.dataobj), data) and np.abs(LPS @ back.affine[:3, :] - lps).max() < 1e-4
    check(ok, f"{name}: NRRD -> NIfTI by fovea-volume-convert keeps voxels and affine (read by nibabel)")

# --- pipelines: a .nii.gz input's stem ------------------------------------------------------------------
spec = os.path.join(os.path.dirname(__file__), "..", "..", "pipelines", "slice-interpolation.json")
pipe_out = os.path.join(WORK, "pipeline")
shutil.rmtree(pipe_out, ignore_errors=True)
scan = os.path.join(WORK, "scan.nii.gz")
shutil.copy(os.path.join(WORK, "epi-both.nii.gz"), scan)
r = run("fovea-pipeline", "run", spec, "--input", scan, "--set", f"output_dir={pipe_out}", "--quiet")
made = sorted(os.listdir(pipe_out)) if os.path.isdir(pipe_out) else []
check(r.returncode == 0 and any(f.startswith("scan_") for f in made) and not any(".nii_" in f for f in made),
      f"pipeline on scan.nii.gz: outputs named from the stem 'scan' ({made}; {r.stderr.strip()[:100]})")

# --- hostile files ---------------------------------------------------------------------------------------
data, lps = volumes["epi"]
good = nib.Nifti1Image(data, ras4(lps))
good.to_filename(os.path.join(WORK, "good.nii"))
raw = open(os.path.join(WORK, "good.nii"), "rb").read()
good.to_filename(os.path.join(WORK, "good.nii.gz"))
gz = open(os.path.join(WORK, "good.nii.gz"), "rb").read()


def patched(offset, fmt, *values):
    b = bytearray(raw)
    struct.pack_into(fmt, b, offset, *values)
    return bytes(b)


hostile = {
    "truncated.nii": (raw[: len(raw) // 2], "truncated sample data"),
    "truncated-header.nii": (raw[:200], "truncated NIfTI header: 200 of 348 bytes"),
    "truncated.nii.gz": (gz[: len(gz) // 2], "truncated sample data: the compressed stream holds"),
    "absurd-dims.nii": (patched(42, "<hhh", 32767, 32767, 32767), "truncated sample data"),
    "bad-vox-offset.nii": (patched(108, "<f", 12.0), "bad vox_offset 12"),
    "vox-offset-past-end.nii": (patched(108, "<f", float(len(raw) + 4096)), "truncated sample data"),
    "not-nifti.nii.gz": (b"this is not a NIfTI file at all, just some text" * 10, "not a NIfTI-1 file"),
}
four = nib.Nifti1Image(np.zeros((4, 4, 4, 3), np.int16), np.eye(4))
four.to_filename(os.path.join(WORK, "four.nii"))
hostile["four-d.nii"] = (open(os.path.join(WORK, "four.nii"), "rb").read(), "a 4-D NIfTI (3 volumes)")
for file, (content, message) in hostile.items():
    path = os.path.join(WORK, "hostile-" + file)
    with open(path, "wb") as f:
        f.write(content)
    out = os.path.join(WORK, "hostile-out.nrrd")
    if os.path.exists(out):
        os.remove(out)
    r = run("resample-iso", path, "-o", out, "--spacing", "2")
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    check(r.returncode == 1 and len(lines) == 1 and message in lines[0] and lines[0].startswith("resample-iso: " + path)
          and not os.path.exists(out), f"hostile {file}: one line naming the file and '{message}', exit 1, no output "
          f"({r.returncode}: {lines[:2]})")

finish()
