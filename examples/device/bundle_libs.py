#!/usr/bin/env python3
"""Copies the shared libraries that programs need, except those a GPU machine
brings itself, into one folder; libraries of code paths that never run there
are replaced by stubs.

  bundle_libs.py OUT_LIB_DIR PROGRAM...

Kept out (the GPU machine has them): the C library, libstdc++, libgcc_s,
LibTorch and its CUDA libraries (the machine's own PyTorch, the version the
programs were built against), the wheel's libgomp. Stubbed (a library with
the same soname whose functions all return 0: OpenCV registers the GDAL
codec and builds EXR globals at start-up, and a codec whose library answers
0 finds no image of its kind): OpenCV's GDAL, GDCM
and OpenEXR codecs (image formats the project never reads) and BLAS/LAPACK
(OpenCV's linear algebra, unused; Debian's is OpenBLAS, 36 MB), which cuts
the closure from ~140 libraries (~220 MB) to ~30. Debian links these with
BIND_NOW, so every function a kept library imports from a stubbed one is
defined in the stub (collected with nm); a kept library that imports data
(not functions) from one is an error here, not a crash there.
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile

SYSTEM = re.compile(r"^(libc|libm|libdl|librt|libpthread|libstdc\+\+|libgcc_s|ld-linux[^ ]*)\.so")
PROVIDED = re.compile(r"^(libtorch|libc10|libcaffe2|libshm|libgomp|libcu|libnv|libcudnn|libnccl)")
STUBBED = re.compile(r"^(libgdal|libgdcm|libOpenEXR|libIex|libIlmThread|libImath|libblas|liblapack)")
SEARCH = ["/usr/lib/x86_64-linux-gnu", "/lib/x86_64-linux-gnu", "/usr/lib", "/lib"]


def run(*args):
    return subprocess.run(args, check=True, capture_output=True, text=True).stdout


def needed(path):
    return re.findall(r"\(NEEDED\)\s+Shared library: \[(.*)\]", run("readelf", "-d", path))


def resolve(soname):
    for folder in SEARCH:
        path = os.path.join(folder, soname)
        if os.path.exists(path):
            return path
    sys.exit(f"bundle_libs: {soname} not found in {SEARCH}")


def dynamic_symbols(path, defined):
    flag = "--defined-only" if defined else "--undefined-only"
    out = run("nm", "-D", flag, path)
    symbols = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 2:
            symbols[parts[-1].split("@")[0]] = parts[-2]
    return symbols


def closure(programs):
    kept, stubs, todo = {}, {}, list(programs)
    while todo:
        for soname in needed(todo.pop()):
            if SYSTEM.match(soname) or PROVIDED.match(soname) or soname in kept or soname in stubs:
                continue
            if STUBBED.match(soname):
                stubs[soname] = resolve(soname)
                continue
            kept[soname] = resolve(soname)
            todo.append(kept[soname])
    return kept, stubs


def write_stub(soname, real, imports, out_dir):
    """imports: {symbol: an importing file}, the undefined symbols of every kept file."""
    exported = dynamic_symbols(real, defined=True)
    wanted = set()
    for name, path in imports.items():
        if name in exported:
            if exported[name] not in ("T", "W", "i"):
                sys.exit(f"bundle_libs: {path} imports data symbol {name} from {soname}: cannot stub it")
            wanted.add(name)
    with tempfile.TemporaryDirectory() as tmp:
        source = os.path.join(tmp, "stub.c")
        with open(source, "w") as f:
            # Every function returns 0: OpenCV's codec table registers GDAL and
            # builds EXR globals at start-up, and a decoder whose library
            # answers 0 (null handle, false) finds no image of its kind.
            for name in sorted(wanted):
                f.write(f"long {name}(void) {{ return 0; }}\n")
        run("gcc", "-shared", "-fPIC", "-O1", "-o", os.path.join(out_dir, soname), f"-Wl,-soname,{soname}", source)
    return len(wanted)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out_dir, programs = sys.argv[1], sys.argv[2:]
    os.makedirs(out_dir, exist_ok=True)
    kept, stubs = closure(programs)
    total = 0
    for soname, path in sorted(kept.items()):
        shutil.copy2(os.path.realpath(path), os.path.join(out_dir, soname))
        total += os.path.getsize(os.path.join(out_dir, soname))
    imports = {}
    for path in list(kept.values()) + programs:
        for name in dynamic_symbols(path, defined=False):
            imports.setdefault(name, path)
    for soname, real in sorted(stubs.items()):
        count = write_stub(soname, real, imports, out_dir)
        print(f"stub {soname}: {count} functions")
    print(f"{len(kept)} libraries, {total / 1e6:.1f} MB, {len(stubs)} stubs")


if __name__ == "__main__":
    main()
