#!/usr/bin/env python3
"""Object coverage of OpenMVS depth maps (.dmap), by the temple rule of
examples/temple/make_workspace.py: the share of the object's pixels (image
grey > 30; the temple lies on black) that hold a depth.

  dmap_coverage.py OPENMVS_WORK_DIR IMAGES_DIR

OPENMVS_WORK_DIR is where DensifyPointCloud left depthNNNN.dmap (its final,
filtered maps; examples/openmvs/compare.sh's OUT/openmvs). The .dmap layout
is OpenMVS's HeaderDepthDataRaw (libs/MVS/Interface.h): a 28-byte header,
the image file name, the view ids, K, R, C as doubles, then float depths.
"""
import glob
import os
import struct
import sys

import imageio
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "temple"))
from make_workspace import object_mask  # noqa: E402  (the temple's object rule, one place)


def read_dmap(path):
    with open(path, "rb") as f:
        data = f.read()
    name, kind, _, iw, ih, dw, dh, dmin, dmax = struct.unpack_from("<HBBIIIIff", data, 0)
    if name != struct.unpack("<H", b"DR")[0] or not kind & 1:
        raise ValueError(f"{path}: not an OpenMVS depth map")
    at = 28
    (name_len,) = struct.unpack_from("<H", data, at)
    image = data[at + 2:at + 2 + name_len].decode()
    at += 2 + name_len
    (num_ids,) = struct.unpack_from("<I", data, at)
    at += 4 + 4 * num_ids + 8 * (9 + 9 + 3)
    depth = np.frombuffer(data, np.float32, dw * dh, at).reshape(dh, dw)
    return image, depth


def main():
    work, images = sys.argv[1], sys.argv[2]
    total = covered = 0
    for path in sorted(glob.glob(os.path.join(work, "depth*.dmap"))):
        image_name, depth = read_dmap(path)
        obj = object_mask(imageio.imread(os.path.join(images, os.path.basename(image_name))), depth.shape)
        total += obj.sum()
        covered += (obj & np.isfinite(depth) & (depth > 0)).sum()
    print(f"openmvs depth maps: object coverage {100 * covered / max(1, total):.1f}%")


if __name__ == "__main__":
    main()
