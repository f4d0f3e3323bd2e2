#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Every documented example runs as written: the ```sh blocks of a Markdown document, line by line.

usage: docs_examples.py DOCUMENT --root REPO --bin BIN_DIR --work SCRATCH [--keep-going]

Each command (continuation lines joined) runs in order in one fresh scratch folder per document, so
an example may use what an earlier example of the same document made; it runs as
`bash -e -o pipefail -c COMMAND` with BIN_DIR first on PATH. It fails on a non-zero exit, and on any
stderr line containing "warning:" unless the example says it warns (a trailing `# warns: ...`
comment; such an example must then warn). The file names the examples use for the reader's own
volumes are given bundled files by PLACEHOLDERS below (also documented in README.md, "Tests and
golden files"); a name is filled in only if the file is not there yet, so files an earlier example
made are used as made. Python 3 standard library only.
"""
import argparse
import glob
import os
import re
import shlex
import shutil
import subprocess
import sys
import time

# The one definition of the placeholder table: name in the examples -> what the test puts there.
# ("copy", [repository files or glob patterns]) copies them (for a glob name, into its folder, keeping
# the path of files already under that folder's name in the repository); ("make", command) runs a
# command in the scratch folder, with the tools on PATH, when no bundled file can stand for the name.
PLACEHOLDERS = {
    "ct.nrrd": ("copy", ["tests/data/ct_head_promed0051.nrrd"]),        # CT head in HU, air -1024
    "ct.mha": ("copy", ["tests/data/ct_chest_ctchest4.mha"]),           # CT chest, 10 mm slices
    "scan.mha": ("copy", ["tests/data/ct_chest_ctchest4.mha"]),         # int32: converted to int16
    "mr.nrrd": ("copy", ["tests/data/mr_brain_pd_oblique_series.nrrd"]),  # MR, oblique, 7 mm slices
    # No two bundled volumes share an oblique direction, so --like's reference grid is made from mr.nrrd.
    "reference.nrrd": ("make", "resample-iso mr.nrrd -o reference.nrrd --spacing 1.5 --type int16 --quiet"),
    "vol.nrrd": ("copy", ["tests/data/mr_epi_oblique_aniso_vox.nrrd"]),  # small oblique MR EPI
    # Registration: the shipped registration spec's default moving volume, its transform and reference.
    "moving.nrrd": ("make", "fovea-phantom head --size 128,128,64 --spacing 1.5,1.5,3 -o moving.nrrd --quiet"),
    "fixed.nrrd": ("copy", ["pipelines/data/head-reference.nrrd"]),
    # NIfTI: the bundled volumes converted by fovea itself (tests/cli/nifti_nibabel.py checks that against nibabel).
    "t1.nii.gz": ("make", "fovea-volume-convert vol.nrrd -o t1.nii.gz --quiet"),
    "ct.nii.gz": ("make", "fovea-volume-convert ct.mha -o ct.nii.gz --type int16 --quiet"),
    # No segmentation is bundled: the head phantom on the chest CT's grid size, rounded to integer labels.
    "ct_seg.nii.gz": ("make", "fovea-phantom head --size 128,128,34 --spacing 3.046876,3.046876,10 -o seg.nrrd --quiet"
                              " && fovea-volume-convert seg.nrrd -o ct_seg.nii.gz --type uint8 --quiet"),
    "reg.tfm": ("copy", ["pipelines/data/example-rigid.tfm"]),
    # Batches: MR (air is 0, no offset needed) and CT in HU (air -1024, with --set *.offset=1024).
    "scans/*.nrrd": ("copy", ["tests/data/mr_brain_pd_oblique_series.nrrd",
                              "tests/data/mr_epi_oblique_aniso_vox.nrrd"]),
    "ct/*.nrrd": ("copy", ["tests/data/ct_head_promed0051.nrrd"]),
    # What `git show HEAD:golden/head_iso.nrrd` gives a reader (git lines are not run): the golden as made.
    "old.nrrd": ("make", "cp golden/head_iso.nrrd old.nrrd"),
    # The examples run from a clone's root: the shipped specs with the data beside them.
    "pipelines/*.json": ("copy", ["pipelines/*.json", "pipelines/data/*"]),
}

# Commands this test does not run (a regex on the joined command), and why. Keep it short.
SKIP = [
    (r"^\./dev\b", "./dev installs packages and builds the tree; `./dev test` is the suite this test is part of"),
    (r"^cmake\s+--(install|build)\b", "builds and installs fovea; the test 'install: cmake --install ...' covers that"),
    (r"^git\s", "needs the reader's own repository and its history (see old.nrrd in PLACEHOLDERS)"),
    (r"^tests/bench/run\b", "the benchmarks take minutes and build a PyPI venv; CI runs `tests/bench/run --smoke`"),
    (r"build/bench-venv/", "needs the Python environment that tests/bench/run creates"),
    (r"(^|[\s/])snakemake\s|pip install", "needs Snakemake from PyPI (and a SLURM cluster for profiles/slurm); the tests 'pipeline: exported Snakemake workflow ...' run it"),
    (r"\bdicom/", "no DICOM series is bundled; tests/cli/dicom_series.py makes series with pydicom and checks them"),
]

# What an example says about itself, in its trailing comment: "warns: ..." (it must warn), "exit N"
# (it must exit N, e.g. fovea-volume-compare's 3 for "different"; otherwise 0).
WARNS = re.compile(r"^\s*warns:")
EXIT = re.compile(r"\bexit (\d+)\b")
WARNING = re.compile(r"warning:", re.IGNORECASE)
TIMEOUT = 300  # seconds per command


SHELLS = ("sh", "bash", "shell")


def examples(path):
    """The document's examples in order: ("run", line, command) for every command of every ```sh
    block (continuation lines joined), ("file", line, NAME, text) for a block fenced as
    ```LANG file=NAME (a file the following examples use, such as a CMakeLists.txt)."""
    out, block, body, pending, start = [], None, [], None, 0
    with open(path, encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            line = line.rstrip("\n")
            fence = re.match(r"^\s*```(.*)$", line)
            if fence:
                if block is None:  # opening: the info string
                    info = fence.group(1).split()
                    target = next((w[5:] for w in info[1:] if w.startswith("file=")), None)
                    block = ("file", target, number) if target else ("sh" if info and info[0] in SHELLS else "other",)
                    body = []
                    continue
                if pending is not None:
                    raise SystemExit(f"{path}:{start}: a continuation line ends the block: {pending}")
                if block[0] == "file":
                    out.append(("file", block[2], block[1], "".join(l + "\n" for l in body)))
                block = None
                continue
            if block is None or block[0] == "other":
                continue
            if block[0] == "file":
                body.append(line)
                continue
            if pending is None:
                if not line.strip() or line.lstrip().startswith("#"):
                    continue
                pending, start = "", number
            part = line.strip() if pending else line
            if line.endswith("\\"):
                pending += part[:-1].rstrip() + " "
                continue
            out.append(("run", start, (pending + part).strip()))
            pending = None
    if block is not None:
        raise SystemExit(f"{path}: a ``` block is not closed")
    return out


def comment(command):
    """The shell comment that ends a command line ('' if none): what the example says about itself."""
    quote, escaped = None, False
    for i, c in enumerate(command):
        if escaped:
            escaped = False
        elif c == "\\" and quote != "'":
            escaped = True
        elif quote:
            quote = None if c == quote else quote
        elif c in "'\"":
            quote = c
        elif c == "#" and (i == 0 or command[i - 1].isspace()):
            return command[i + 1:]
    return ""


def words(command):
    """The words of a command and, for NAME=VALUE words, the values (placeholders hide in both)."""
    try:
        tokens = shlex.split(command, comments=True)
    except ValueError:
        tokens = command.split()
    found = set()
    for t in tokens:
        found.add(t)
        if "=" in t:
            found.add(t.split("=", 1)[1])
    return found


def fill_placeholders(command, root, work, env, log, making=()):
    for w in sorted(words(command)):
        name = w
        if w.startswith("pipelines/") and w.endswith(".json"):
            name = "pipelines/*.json"
        if name not in PLACEHOLDERS or name in making:
            continue
        kind, what = PLACEHOLDERS[name]
        if "*" in name:
            folder = os.path.join(work, os.path.dirname(name))
            if os.path.isdir(folder):
                continue
            prefix = os.path.dirname(name) + "/"
            for pattern in what:
                sources = sorted(glob.glob(os.path.join(root, pattern)))
                if not sources:
                    raise RuntimeError(f"placeholder {name}: {pattern} matches nothing in {root}")
                for path in sources:
                    src = os.path.relpath(path, root)
                    dst = os.path.join(work, src if src.startswith(prefix) else prefix + os.path.basename(src))
                    os.makedirs(os.path.dirname(dst), exist_ok=True)
                    shutil.copyfile(path, dst)
            log(f"  placeholder {name} <- {', '.join(what)}")
            continue
        if os.path.exists(os.path.join(work, name)):
            continue  # made by an earlier example: used as made
        if kind == "copy":
            shutil.copyfile(os.path.join(root, what[0]), os.path.join(work, name))
            log(f"  placeholder {name} <- {what[0]}")
        else:
            fill_placeholders(what, root, work, env, log, making + (name,))  # what the command itself reads
            r = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", what], cwd=work, env=env,
                               capture_output=True, text=True, timeout=TIMEOUT)
            if r.returncode != 0:
                raise RuntimeError(f"making placeholder {name} with `{what}` failed (exit {r.returncode}):\n{r.stderr}")
            log(f"  placeholder {name} <- `{what}`")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("document", help="Markdown file, relative to --root")
    p.add_argument("--root", required=True, help="the repository root")
    p.add_argument("--bin", required=True, help="the build's bin folder (first on PATH)")
    p.add_argument("--work", required=True, help="scratch folder, emptied first")
    p.add_argument("--keep-going", action="store_true", help="run the remaining examples after a failure")
    a = p.parse_args()
    root, doc = os.path.abspath(a.root), a.document
    work = os.path.abspath(a.work)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    env = dict(os.environ)
    env["PATH"] = os.path.abspath(a.bin) + os.pathsep + env.get("PATH", "")
    env["FOVEA_WISDOM"] = os.path.join(work, ".fftwf.wisdom")  # not the user's cache
    if not shutil.which("make", path=env["PATH"]) and shutil.which("ninja", path=env["PATH"]):
        env.setdefault("CMAKE_GENERATOR", "Ninja")  # examples that configure a project: ./dev installs ninja, not make

    def log(text):
        print(text, flush=True)

    def fail(number, command, why, r=None):
        msg = [f"FAIL {doc}:{number}: {why}", f"  command: {command}"]
        if r is not None:
            if r.stderr.strip():
                msg.append("  stderr:\n" + "".join("    " + l + "\n" for l in r.stderr.rstrip().splitlines()))
            if r.stdout.strip():
                tail = r.stdout.rstrip().splitlines()[-10:]
                msg.append("  stdout (last lines):\n" + "".join("    " + l + "\n" for l in tail))
        print("\n".join(msg), file=sys.stderr, flush=True)

    # The table is documented once for readers, in README.md: every name must appear there.
    with open(os.path.join(root, "README.md"), encoding="utf-8") as f:
        readme = f.read()
    undocumented = [name for name in PLACEHOLDERS if f"`{name}`" not in readme]
    if undocumented:
        print(f"FAIL README.md does not document the placeholder(s) {', '.join(undocumented)} "
              "(tests/cli/docs_examples.py, PLACEHOLDERS)", file=sys.stderr)
        return 1

    ran = skipped = failed = 0
    t0 = time.monotonic()
    for kind, number, command, *text in examples(os.path.join(root, doc)):
        if kind == "file":
            with open(os.path.join(work, command), "w", encoding="utf-8") as f:
                f.write(text[0])
            log(f"file {doc}:{number}: {command} written from the block")
            continue
        reason = next((why for pattern, why in SKIP if re.search(pattern, command)), None)
        if reason:
            log(f"skip {doc}:{number}: {command}\n  ({reason})")
            skipped += 1
            continue
        try:
            fill_placeholders(command, root, work, env, log)
        except (RuntimeError, OSError, subprocess.TimeoutExpired) as e:
            fail(number, command, str(e))
            failed += 1
            if not a.keep_going:
                break
            continue
        start = time.monotonic()
        try:
            r = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", command], cwd=work, env=env,
                               stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            fail(number, command, f"still running after {TIMEOUT} s")
            failed += 1
            if not a.keep_going:
                break
            continue
        seconds = time.monotonic() - start
        ran += 1
        warnings = [l for l in r.stderr.splitlines() if WARNING.search(l)]
        said = comment(command)
        expects_warning = bool(WARNS.search(said))
        status = EXIT.search(said)
        expected = int(status.group(1)) if status else 0
        why = None
        if r.returncode != expected:
            why = f"exit {r.returncode}" + (f", the example says exit {expected}" if status else "")
        elif warnings and not expects_warning:
            why = "unexpected warning (an example that warns on purpose says so: `# warns: ...`): " + warnings[0]
        elif expects_warning and not warnings:
            why = "the example says it warns (# warns:), but it printed no warning"
        if why:
            fail(number, command, why, r)
            failed += 1
            if not a.keep_going:
                break
        else:
            log(f"ok   {doc}:{number} ({seconds:.1f} s): {command}")
    total = time.monotonic() - t0
    log(f"{doc}: {ran} examples ran, {skipped} skipped, {failed} failed, {total:.1f} s (scratch folder {work})")
    if ran == 0 and failed == 0:
        print(f"FAIL {doc}: no shell example found", file=sys.stderr)
        return 1
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
