#!/usr/bin/python3
"""Checks the layering of the libraries: no file includes a folder above its own (issue 10).

Usage: scripts/check_layering.py --source-dir SRC --cxx COMPILER [--jobs N] [--isystem DIR]...
                                 [--flag FLAG]... [--verbose] [LAYER...]

The rule, as data (LAYERS below): core/ sees itself only; nn/ and mocap/ see core/ (and never each
other); infer/ sees core/, mocap/ and nn/, never train/. For each layer (all, or the LAYERs named),
every C and C++ file of its folder (.cpp, .c, .h, .inc, subfolders included) is run through the
compiler's preprocessor alone (-E: an include that cannot be found is a fatal error there, and
preprocessing costs a fraction of a syntax check) with one include folder: a temporary folder
holding links to the folders the layer may see, so the spelling `#include "nn/layers.h"` resolves
exactly as in the build and an upward one does not. Third-party headers come from --isystem
folders (Eigen, HDF5, the generated revision header) and the compiler's own; --flag adds a
compiler flag (-fopenmp, a definition). Each file is checked on its own, so a header that is
never included by its layer's sources is checked too.

Before the files, a probe per layer includes one header of each folder the layer may not see and
must fail: if it compiles (a flag that adds the source folder, say), the check cannot fail and
says so instead of passing.

A file fails when the preprocessor cannot find one of its includes (GCC's "No such file or
directory", clang's "file not found"). Other preprocessor errors are not about layering: an
`#error` guarding a definition the build passes (infer/default_model.cpp's install folder) stops
nothing (GCC and clang go on preprocessing after it), so they are left to the build (--verbose
prints them as notes).

Prints each failing file with the compiler's message and the folders its layer may see; exits 1
if any file (or probe) fails, 0 otherwise.
"""
import argparse
import concurrent.futures
import os
import re
import subprocess
import sys
import tempfile

# The folders each layer may include from (besides third-party headers), lowest first.
LAYERS = {
    "core": ("core",),
    "nn": ("core", "nn"),
    "mocap": ("core", "mocap"),
    "infer": ("core", "mocap", "nn", "infer"),
}
# Every project folder with headers a layer could reach for.
PROJECT_FOLDERS = ("core", "nn", "mocap", "infer", "train", "cli")
EXTENSIONS = (".cpp", ".c", ".h", ".inc")
# An include the preprocessor could not find (GCC; clang).
MISSING_INCLUDE = re.compile(r"fatal error: .*(No such file or directory|file not found)")


def layer_files(source_dir, folder):
    """The C and C++ files under SRC/folder, project-relative, sorted."""
    found = []
    for dirpath, dirnames, filenames in os.walk(os.path.join(source_dir, folder)):
        dirnames[:] = sorted(d for d in dirnames if d not in ("node_modules", "__pycache__"))
        for name in filenames:
            if name.endswith(EXTENSIONS):
                found.append(os.path.relpath(os.path.join(dirpath, name), source_dir))
    return sorted(found)


def make_root(source_dir, parent, layer):
    """A folder of links to the folders `layer` may see."""
    root = os.path.join(parent, layer)
    os.mkdir(root)
    for folder in LAYERS[layer]:
        os.symlink(os.path.join(source_dir, folder), os.path.join(root, folder), target_is_directory=True)
    return root


def preprocess(args, root, path, language=None):
    """(returncode, stderr) of the preprocessor over `path` with only `root` as project folder."""
    cmd = [args.cxx]
    if language:
        cmd += ["-x", language]
    elif path.endswith((".h", ".inc", ".cpp")):
        cmd += ["-x", "c++"]
    if not path.endswith(".c"):
        cmd += ["-std=c++20"]
    cmd += ["-E", "-o", os.devnull, "-I", root]
    for d in args.isystem:
        cmd += ["-isystem", d]
    cmd += args.flag + [path]
    done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    return done.returncode, done.stderr


def first_header(source_dir, folder):
    for rel in layer_files(source_dir, folder):
        if rel.endswith(".h"):
            return rel
    return None


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source-dir", required=True)
    parser.add_argument("--cxx", required=True)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--isystem", action="append", default=[])
    parser.add_argument("--flag", action="append", default=[])
    parser.add_argument("--verbose", action="store_true")
    parser.add_argument("layers", nargs="*", default=list(LAYERS))
    args = parser.parse_args()
    source_dir = os.path.realpath(args.source_dir)
    unknown = [layer for layer in args.layers if layer not in LAYERS]
    if unknown:
        print(f"check_layering: unknown layer(s) {', '.join(unknown)}; expected {', '.join(LAYERS)}", file=sys.stderr)
        return 2

    failures = 0
    with tempfile.TemporaryDirectory(prefix="posemend-layering-") as tmp, \
            concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        roots = {layer: make_root(source_dir, tmp, layer) for layer in args.layers}
        jobs = []
        for layer in args.layers:
            # The probe: one header of each folder the layer may not see.
            forbidden = [f for f in PROJECT_FOLDERS if f not in LAYERS[layer]]
            probe = os.path.join(tmp, f"probe_{layer}.cpp")
            with open(probe, "w") as out:
                for folder in forbidden:
                    header = first_header(source_dir, folder)
                    if header:
                        out.write(f'#if __has_include("{header}")\n#error "{layer} can see {header}"\n#endif\n')
            jobs.append((layer, None, pool.submit(preprocess, args, roots[layer], probe)))
            for rel in layer_files(source_dir, layer):
                jobs.append((layer, rel, pool.submit(preprocess, args, roots[layer], os.path.join(source_dir, rel))))
        checked = {}
        for layer, rel, future in jobs:
            code, err = future.result()
            if rel is None:
                if code != 0:
                    failures += 1
                    print(f"check_layering: the check itself is broken for layer {layer}: it can see a folder "
                          f"it may not (compiler flags adding the source folder?):\n{err}", file=sys.stderr)
                continue
            checked[layer] = checked.get(layer, 0) + 1
            if code != 0 and not MISSING_INCLUDE.search(err):
                if args.verbose:
                        print(f"{rel}: note: preprocessor errors that are not about includes (left to the build):\n{err}",
                          file=sys.stderr)
            elif code != 0:
                failures += 1
                allowed = ", ".join(f + "/" for f in LAYERS[layer])
                print(f"{rel}: error: {layer}/ may include only {allowed} and third-party headers:\n{err}",
                      file=sys.stderr)
    summary = ", ".join(f"{layer} {checked.get(layer, 0)}" for layer in args.layers)
    print(f"check_layering: {summary} files preprocessed, {failures} failing")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
