# SPDX-License-Identifier: GPL-3.0-or-later
"""Compressed outputs (issue 20) read back bit-exact by the field's readers, and theirs by fovea.

usage: compressed_readers.py BIN DATA_DIR WORK

fovea deflates in chunks on several threads (docs/methods.md 2, compression); each file must still be one standard stream:
SimpleITK (ITK's NRRD, MetaImage and NIfTI readers, zlib-ng), pynrrd, nibabel, Python's zlib and gunzip must read
exactly the samples of fovea's uncompressed output of the same volume, in every format, type and level, with
the chunk index fovea puts in the gzip header skipped as RFC 1952 allows. fovea must read what SimpleITK
compresses (no index: one thread) to SimpleITK's own samples, and refuse a corrupted file with one line.
Files at the default level are at most 15 % larger than SimpleITK's of the same volume.
"""
import gzip
import os
import shutil
import subprocess
import zlib

import nibabel as nib
import nrrd
import numpy as np
import SimpleITK as sitk

from format_checks import DATA, WORK, check, finish, run

shutil.rmtree(WORK, ignore_errors=True)
os.makedirs(WORK)


def path(name):
    return os.path.join(WORK, name)


def raw_payload(nrrd_path):
    data = open(nrrd_path, "rb").read()
    return data[data.index(b"\n\n") + 2:]


def same_grid(a, b):
    return (a.GetSize() == b.GetSize() and np.allclose(a.GetSpacing(), b.GetSpacing(), rtol=1e-6, atol=1e-6)
            and np.allclose(a.GetOrigin(), b.GetOrigin(), atol=1e-4) and np.allclose(a.GetDirection(), b.GetDirection(), atol=1e-6))


# A real CT (int16), and a phantom large enough for three 4 MiB chunks as float (and two as int16).
sources = {"ct": os.path.join(DATA, "ct_head_promed0051.nrrd"), "head": path("head.nrrd")}
r = run("fovea-phantom", "head", "--size", "160,150,48", "--spacing", "0.9,1.1,2.5", "-o", sources["head"], "--quiet")
check(r.returncode == 0, "phantom written " + r.stderr.strip())

for source_name, source in sources.items():
    for pixel in ("float", "int16"):
        reference = path(f"{source_name}-{pixel}-raw.nrrd")
        r = run("fovea-volume-convert", source, "-o", reference, "--type", pixel, "--quiet")
        check(r.returncode == 0, f"{source_name} {pixel}: uncompressed reference written {r.stderr.strip()}")
        ref_image = sitk.ReadImage(reference)
        ref = sitk.GetArrayFromImage(ref_image)
        ref_bytes = raw_payload(reference)
        for ext in (".nrrd", ".nhdr", ".mha", ".mhd", ".nii.gz"):
            levels = ("", "=0", "=2", "=3") if ext == ".nrrd" else ("",)
            for level in levels:
                name = f"{source_name}-{pixel}{level.replace('=', '-L')}{ext}"
                out = path(name)
                r = run("fovea-volume-convert", source, "-o", out, "--type", pixel, "--compress" + level, "--threads", "2", "--quiet")
                if not check(r.returncode == 0, f"{name}: written {r.stderr.strip()}") and r.returncode != 0:
                    continue
                image = sitk.ReadImage(out)
                check(np.array_equal(sitk.GetArrayFromImage(image), ref) and image.GetPixelIDValue() == ref_image.GetPixelIDValue(),
                      f"{name}: SimpleITK reads fovea's samples bit-exact, type {image.GetPixelIDTypeAsString()}")
                check(same_grid(image, ref_image), f"{name}: SimpleITK reads the same grid")
                if ext in (".nrrd", ".nhdr"):
                    data, _ = nrrd.read(out)
                    check(np.array_equal(data.transpose(), ref), f"{name}: pynrrd reads it bit-exact")
                if ext == ".nrrd":
                    unzipped = subprocess.run(["gzip", "-dc"], input=raw_payload(out), capture_output=True)
                    check(unzipped.returncode == 0 and unzipped.stdout == ref_bytes, f"{name}: gunzip inflates the payload to the raw bytes")
                if ext == ".nhdr":
                    data_file = out[:-len(".nhdr")] + ".raw.gz"
                    check(gzip.open(data_file).read() == ref_bytes, f"{name}: Python's gzip reads the data file")
                if ext == ".mha":
                    blob = open(out, "rb").read()
                    start = blob.index(b"ElementDataFile = LOCAL\n") + len(b"ElementDataFile = LOCAL\n")
                    size = int(next(l for l in blob[:start].split(b"\n") if l.startswith(b"CompressedDataSize")).split(b"=")[1])
                    check(size == len(blob) - start and zlib.decompress(blob[start:]) == ref_bytes,
                          f"{name}: CompressedDataSize is the stream's length and zlib inflates it to the raw bytes")
                if ext == ".mhd":
                    check(zlib.decompress(open(out[:-len(".mhd")] + ".zraw", "rb").read()) == ref_bytes, f"{name}: zlib reads the .zraw")
                if ext == ".nii.gz":
                    img = nib.load(out)
                    check(np.array_equal(np.asanyarray(img.dataobj).transpose(), ref), f"{name}: nibabel reads it bit-exact")
                    check(gzip.open(out).read()[352:] == ref_bytes, f"{name}: gunzip gives header + the raw bytes")
                back = path("back-" + name.replace(".nii.gz", ".nrrd").replace(".nhdr", ".nrrd").replace(".mha", ".nrrd").replace(".mhd", ".nrrd"))
                for threads in ("1", "2"):
                    r = run("fovea-volume-convert", out, "-o", back, "--type", pixel, "--threads", threads, "--quiet")
                    check(r.returncode == 0 and raw_payload(back) == ref_bytes, f"{name}: fovea reads it back bit-exact on {threads} thread(s)")

        # What SimpleITK compresses (zlib-ng, no chunk index), fovea reads to SimpleITK's own samples.
        for ext in (".nrrd", ".mha", ".nii.gz"):
            theirs = path(f"sitk-{source_name}-{pixel}{ext}")
            sitk.WriteImage(ref_image, theirs, True)
            back = path(f"sitk-back-{source_name}-{pixel}.nrrd")
            r = run("fovea-volume-convert", theirs, "-o", back, "--type", pixel, "--threads", "2", "--quiet")
            check(r.returncode == 0 and raw_payload(back) == ref_bytes, f"SimpleITK's compressed {source_name} {pixel}{ext}: fovea reads it bit-exact")
            if ext == ".nrrd":
                ours = os.path.getsize(path(f"{source_name}-{pixel}.nrrd"))
                check(ours <= 1.15 * os.path.getsize(theirs),
                      f"{source_name} {pixel}: default level {ours} bytes, SimpleITK's {os.path.getsize(theirs)} (at most 1.15x)")

# A corrupted byte in the middle of the deflate data (indexed: one chunk fails its length or the checksum) and
# a cut file: one line naming the file, exit 1, no output.
good = open(path("head-float.nrrd"), "rb").read()
for what, blob in (("a flipped byte", good[:len(good) // 2] + bytes([good[len(good) // 2] ^ 0x5a]) + good[len(good) // 2 + 1:]),
                   ("a cut file", good[:len(good) * 2 // 3])):
    bad = path("corrupt.nrrd")
    open(bad, "wb").write(blob)
    for threads in ("1", "2"):
        r = run("fovea-volume-convert", bad, "-o", path("corrupt-out.nrrd"), "--threads", threads)
        check(r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1 and "corrupt.nrrd" in r.stderr
              and ("corrupt" in r.stderr or "truncated" in r.stderr) and not os.path.exists(path("corrupt-out.nrrd")),
              f"{what}, {threads} thread(s): refused in one line ({r.stderr.strip()})")
finish()
