#!/usr/bin/python3
"""Where a synthesized workspace's depth errors lie: the share of its GT
pixels within 1 % of each image's depth range, split by
  - how many of the reference's sources see the pixel (its GT point projects
    inside the source and the source's GT depth there is within 1 % of the
    projected depth),
  - texture: the grey standard deviation of its 7x7 window (images in [0, 1],
    the refinement's window),
  - depth: where in the image's depth range its GT depth lies.
Sources and depth ranges are `colmap-wtmvs view_selection`'s (the ones
`dense` and `eval` use); "errors" is each bin's share of all GT pixels that
are off by more than 1 % of the range.

  error_breakdown.py COLMAP_WTMVS WORKSPACE [photometric|geometric] [view_selection options...]
"""
import os
import re
import subprocess
import sys

import imageio
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from colmap_maps import read_mat, read_sparse_cameras  # noqa: E402

TEXTURE_BINS = [(0, 0.005), (0.005, 0.01), (0.01, 0.02), (0.02, 0.05), (0.05, np.inf)]
DEPTH_BINS = [(-np.inf, 0), (0, 0.25), (0.25, 0.5), (0.5, 0.75), (0.75, 1), (1, np.inf)]


def problems(cli, ws, options):
    """{reference: (depth_min, depth_max, [sources])} from view_selection's lines."""
    out = subprocess.run([cli, "view_selection", "--workspace_path", ws, *options], check=True,
                         capture_output=True, text=True).stdout
    found = {}
    for line in out.splitlines():
        m = re.match(r"(\S+)\s+depth \[([^,]+), ([^\]]+)\].*sources:(.*)", line)
        if m:
            found[m.group(1)] = (float(m.group(2)), float(m.group(3)), re.sub(r"\([^)]*\)", "", m.group(4)).split())
    if not found:
        sys.exit(f"{ws}: view_selection listed no reference images")
    return found


def window_stddev(grey, radius=3):
    padded = np.pad(grey, radius, mode="edge")
    return sliding_window_view(padded, (2 * radius + 1, 2 * radius + 1)).std(axis=(-1, -2))


def num_seeing(points, sources, cams, ws):
    """How many sources see each world point [3, N] unoccluded (GT depth within 1 %)."""
    count = np.zeros(points.shape[1], int)
    for s in sources:
        K, R, t, _, _ = cams[s]
        gt = read_mat(os.path.join(ws, "gt/depth_maps", s + ".bin"))
        q = R @ points + t[:, None]
        z = q[2]
        uv = (K @ q)[:2] / np.maximum(z, 1e-12)
        u, v = np.rint(uv[0]).astype(int), np.rint(uv[1]).astype(int)
        inside = (z > 0) & (u >= 0) & (v >= 0) & (u < gt.shape[1]) & (v < gt.shape[0])
        seen = np.zeros(points.shape[1], bool)
        d = gt[v[inside], u[inside]]
        seen[inside] = (d > 0) & (np.abs(d - z[inside]) <= 0.01 * z[inside])
        count += seen
    return count


def main(cli, ws, kind="photometric", *options):
    cams = read_sparse_cameras(os.path.join(ws, "sparse"))
    bins = {}

    def add(key, ok):
        b = bins.setdefault(key, [0, 0])
        b[0] += ok.size
        b[1] += int(ok.sum())

    for ref, (dmin, dmax, sources) in sorted(problems(cli, ws, options).items()):
        K, R, t, _, _ = cams[ref]
        gt = read_mat(os.path.join(ws, "gt/depth_maps", ref + ".bin"))
        depth = read_mat(os.path.join(ws, "stereo/depth_maps", f"{ref}.{kind}.bin"))
        rgb = imageio.imread(os.path.join(ws, "images", ref))[:, :, :3].astype(np.float64)
        grey = (rgb @ np.array([0.299, 0.587, 0.114])) / 255
        rows, cols = np.nonzero(gt > 0)
        z = gt[rows, cols]
        camera_points = np.linalg.inv(K) @ np.stack([cols, rows, np.ones_like(cols)]) * z
        seeing = num_seeing(R.T @ (camera_points - t[:, None]), sources, cams, ws)
        ok = np.abs(depth[rows, cols] - z) <= 0.01 * (dmax - dmin)
        add("all", ok)
        for n in range(len(sources) + 1):
            add(f"seen by {n} of {len(sources)}", ok[seeing == n])
        texture = window_stddev(grey)[rows, cols]
        for lo, hi in TEXTURE_BINS:
            add(f"texture {lo:g}-{hi:g}", ok[(texture >= lo) & (texture < hi)])
        position = (z - dmin) / (dmax - dmin)
        for lo, hi in DEPTH_BINS:
            add(f"depth {lo:g}-{hi:g} of range", ok[(position >= lo) & (position < hi)])
    total = bins["all"][0]
    print(f"{'bin':24s} {'share':>7s} {'<1 %':>7s} {'errors':>7s}")
    for key, (n, good) in bins.items():
        if n:
            print(f"{key:24s} {100 * n / total:6.1f}% {100 * good / n:6.1f}% {100 * (n - good) / total:6.1f}%")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(*sys.argv[1:])
