"""Precision against coverage of photometric depth for confidence thresholds.

    /usr/bin/python3 examples/ood/confidence_curve.py WORKSPACE [WORKSPACE ...]

Each WORKSPACE is a synthesized one (`synth`, GT in gt/depth_maps/) on which
`dense --WTMVS.min_confidence 0 --WTMVS.fusion none` has run (as
examples/validate_model.sh leaves them). For each threshold t it prints, over
all images of all workspaces:
  coverage   share of GT pixels (GT depth > 0) with confidence >= t
  precision  share of those kept whose depth is within 1 % of the GT depth
  abs_rel    their mean |d - g| / g
  empty_kept share of pixels without a surface (GT 0: sky, background) kept,
             i.e. depth a user would get where there is nothing
and the same figures for the geometric maps (NAME.geometric.bin, dense's
consistency filter over the unfiltered photometric maps) as the last row.
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from colmap_maps import read_mat  # noqa: E402

THRESHOLDS = [0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6]


def load(workspace):
    """(photometric depth, geometric depth, confidence, gt) of every image with
    all four maps; GT (full size) sampled at the maps' (network-size) pixels."""
    stereo = os.path.join(workspace, "stereo")
    for name in sorted(os.listdir(os.path.join(workspace, "gt", "depth_maps"))):
        image = name[: -len(".bin")]
        paths = (os.path.join(stereo, "depth_maps", image + ".photometric.bin"),
                 os.path.join(stereo, "depth_maps", image + ".geometric.bin"),
                 os.path.join(stereo, "confidence_maps", image + ".bin"),
                 os.path.join(workspace, "gt", "depth_maps", name))
        if all(os.path.exists(p) for p in paths):
            photometric, geometric, conf, gt = (read_mat(p) for p in paths)
            if gt.shape != photometric.shape:
                h, w = photometric.shape
                rows = np.minimum(np.round(np.arange(h) * gt.shape[0] / h).astype(int), gt.shape[0] - 1)
                cols = np.minimum(np.round(np.arange(w) * gt.shape[1] / w).astype(int), gt.shape[1] - 1)
                gt = gt[rows][:, cols]
            yield photometric, geometric, conf, gt


def stack(workspaces):
    """The four maps of every image, each flattened and concatenated."""
    maps = [m for ws in workspaces for m in load(ws)]
    if not maps:
        sys.exit("no image with photometric and geometric depth, confidence and GT maps in " + " ".join(workspaces))
    return len(maps), [np.concatenate([m[i].ravel() for m in maps]) for i in range(4)]


def row(label, kept, depth, gt):
    surface, empty = gt > 0, gt <= 0
    k = kept & surface
    rel = np.abs(depth[k] - gt[k]) / gt[k]
    precision = (rel <= 0.01).mean() if k.any() else float("nan")
    abs_rel = rel.mean() if k.any() else float("nan")
    print(f"| {label} | {k.sum() / surface.sum():.1%} | {precision:.1%} | {abs_rel:.4f} | "
          f"{(kept & empty).sum() / max(1, empty.sum()):.1%} |")


def main(workspaces):
    n, (photometric, geometric, conf, gt) = stack(workspaces)
    print(f"{n} images, {(gt > 0).sum()} GT pixels, {(gt <= 0).sum()} without a surface")
    print("| min_confidence | coverage | precision (<1 %) | abs_rel | empty kept |")
    print("|---|---|---|---|---|")
    for t in THRESHOLDS:
        row(f"{t:.2f}", (conf >= t) & (photometric > 0), photometric, gt)
    row("geometric maps", geometric > 0, geometric, gt)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
