#!/usr/bin/python3
"""Preview montage of synthesized validation workspaces: one row per
workspace (its middle view): image | depth | confidence | error, with depth
coloured over the GT's 2-98 % percentiles (black: no depth), confidence
0..1, and |depth - GT| from 0 (blue) to 2 % of the depth range (red and
above); black where GT is empty.

  montage.py OUT.png WORKSPACE [WORKSPACE ...]
"""
import os
import sys

import imageio
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from colmap_maps import read_mat  # noqa: E402


def colour(v):
    """[0, 1] -> RGB uint8 (a turbo-like ramp: blue, cyan, green, yellow, red)."""
    v = np.clip(v, 0, 1)
    stops = np.array([[48, 18, 59], [40, 120, 240], [30, 210, 200], [120, 250, 80], [240, 210, 40],
                      [250, 110, 20], [122, 4, 3]], dtype=np.float64)
    x = v * (len(stops) - 1)
    i = np.minimum(len(stops) - 2, np.floor(x).astype(int))
    f = (x - i)[..., None]
    return ((1 - f) * stops[i] + f * stops[i + 1]).astype(np.uint8)


def nearest(a, h, w):
    rr = np.minimum(a.shape[0] - 1, np.rint(np.arange(h) * a.shape[0] / h).astype(int))
    cc = np.minimum(a.shape[1] - 1, np.rint(np.arange(w) * a.shape[1] / w).astype(int))
    return a[np.ix_(rr, cc)]


def row(ws):
    names = sorted(os.listdir(os.path.join(ws, "images")))
    name = names[len(names) // 2]
    image = imageio.imread(os.path.join(ws, "images", name))[:, :, :3]
    depth = read_mat(os.path.join(ws, "stereo/depth_maps", name + ".photometric.bin"))
    h, w = depth.shape
    conf_path = os.path.join(ws, "stereo/confidence_maps", name + ".bin")
    conf = read_mat(conf_path) if os.path.exists(conf_path) else np.zeros_like(depth)
    gt = nearest(read_mat(os.path.join(ws, "gt/depth_maps", name + ".bin")), h, w)
    image = nearest(image, h, w)
    valid = gt > 0
    lo, hi = np.percentile(gt[valid], [2, 98]) if valid.any() else (0, 1)
    d = colour((depth - lo) / max(1e-9, hi - lo))
    d[depth <= 0] = 0
    err = colour(np.abs(depth - gt) / (0.02 * max(1e-9, hi - lo)))
    err[~valid | (depth <= 0)] = 0
    gap = np.full((h, 4, 3), 255, np.uint8)
    return np.concatenate([image, gap, d, gap, colour(conf), gap, err], axis=1)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    rows = [row(ws) for ws in sys.argv[2:]]
    width = max(r.shape[1] for r in rows)
    rows = [np.pad(r, ((0, 4), (0, width - r.shape[1]), (0, 0)), constant_values=255) for r in rows]
    imageio.imwrite(sys.argv[1], np.concatenate(rows, axis=0))
    print(f"montage of {len(rows)} workspaces: {sys.argv[1]}")


if __name__ == "__main__":
    main()
