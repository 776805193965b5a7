#!/usr/bin/python3
"""A Middlebury stereo pair with GT disparity as a two-view COLMAP dense
workspace, and scoring of the depth maps colmap-wtmvs writes for it.

  stereo_pair.py make  WORKSPACE [motorcycle|aloe]   # images/, sparse/ (TXT), gt/
  stereo_pair.py score WORKSPACE [photometric|geometric] [motorcycle|aloe]

motorcycle: Middlebury 2014 Motorcycle, quarter size (741x500), as Debian's
python3-skimage ships it. Calibration: f = 994.978, cx0 = 311.193,
cy = 254.877, doffs = 31.086 (cx1 = cx0 + doffs), baseline = 193.001 mm.
Depth in metres: Z = f * B / (d + doffs).

aloe: Middlebury 2006 Aloe as Debian's opencv-doc ships it (full size
1282x1110, GT disparity in pixels, 0 = unknown), used at half size (641x555,
images area-averaged, disparity halved at every second pixel). The 2006 data
has no calibration: f = 1000, cx = cy = image centre, baseline = 0.1 and
doffs = 0, so Z = 100 / d; scores are in disparity, which does not depend on
that choice.

The sparse points stand in for SfM tracks: 2000 pixels sampled from the GT
disparity, each seen by both views; they only set the depth range (COLMAP's
rule) and the view pair.
"""
import os
import sys

import imageio
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from colmap_maps import read_mat, write_mat  # noqa: E402

SKIMAGE = "/usr/lib/python3/dist-packages/skimage/data"
OPENCV = "/usr/share/doc/opencv-doc/examples/data"
# name -> (files, package, title, f, cx0, cy, doffs, baseline); cx/cy None = centre
PAIRS = {
    "motorcycle": ((SKIMAGE, "motorcycle_left.png", "motorcycle_right.png", "motorcycle_disp.npz"),
                   "python3-skimage", "Middlebury 2014 Motorcycle (quarter size)",
                   994.978, 311.193, 254.877, 31.086, 0.193001),
    "aloe": ((OPENCV, "aloeL.jpg", "aloeR.jpg", "aloeGT.png"), "opencv-doc",
             "Middlebury 2006 Aloe (half size)", 1000.0, None, None, 0.0, 0.1),
}


def half(image):
    """Area average of 2x2 blocks (odd last row/column dropped)."""
    h, w = image.shape[0] // 2 * 2, image.shape[1] // 2 * 2
    a = image[:h, :w].astype(np.float64)
    return (a[0::2, 0::2] + a[1::2, 0::2] + a[0::2, 1::2] + a[1::2, 1::2]) / 4


def calibration(pair, w, h):
    _, _, _, f, cx0, cy, doffs, baseline = PAIRS[pair]
    return f, (w / 2 if cx0 is None else cx0), (h / 2 if cy is None else cy), doffs, baseline


def load(pair):
    (data, left_name, right_name, disp_name), package = PAIRS[pair][:2]
    if not os.path.exists(os.path.join(data, disp_name)):
        sys.exit(f"{data}/{disp_name}: install Debian's {package}")
    left = imageio.imread(os.path.join(data, left_name))
    right = imageio.imread(os.path.join(data, right_name))
    if disp_name.endswith(".npz"):
        disp = np.load(os.path.join(data, disp_name))["arr_0"].astype(np.float64)
    else:
        full = imageio.imread(os.path.join(data, disp_name)).astype(np.float64)
        full[full == 0] = np.nan
        disp = full[0:full.shape[0] // 2 * 2:2, 0:full.shape[1] // 2 * 2:2] / 2
        left = np.rint(half(left)).astype(np.uint8)
        right = np.rint(half(right)).astype(np.uint8)
    valid = np.isfinite(disp) & (disp > 0)
    f, _, _, doffs, baseline = calibration(pair, disp.shape[1], disp.shape[0])
    depth = np.zeros_like(disp)
    depth[valid] = f * baseline / (disp[valid] + doffs)
    disp = np.where(valid, disp, 0)
    return left, right, disp, valid, depth


def make(ws, pair="motorcycle"):
    left, right, disp, valid, depth = load(pair)
    h, w = disp.shape
    F, CX0, CY, DOFFS, BASELINE = calibration(pair, w, h)
    for d in ("images", "sparse", "gt/depth_maps", "stereo/depth_maps", "stereo/normal_maps",
              "stereo/consistency_graphs"):
        os.makedirs(os.path.join(ws, d), exist_ok=True)
    imageio.imwrite(os.path.join(ws, "images/left.png"), left)
    imageio.imwrite(os.path.join(ws, "images/right.png"), right)
    write_mat(os.path.join(ws, "gt/depth_maps/left.png.bin"), depth.astype(np.float32))
    rng = np.random.default_rng(0)
    rows, cols = np.nonzero(valid)
    pick = rng.choice(rows.size, size=2000, replace=False)
    with open(os.path.join(ws, "sparse/cameras.txt"), "w") as f:
        f.write(f"1 PINHOLE {w} {h} {F!r} {F!r} {CX0!r} {CY!r}\n")
        f.write(f"2 PINHOLE {w} {h} {F!r} {F!r} {CX0 + DOFFS!r} {CY!r}\n")
    obs_left, obs_right, points = [], [], []
    for k, i in enumerate(pick):
        r, c = rows[i], cols[i]
        z = depth[r, c]
        x, y = (c - CX0) * z / F, (r - CY) * z / F
        points.append((k + 1, x, y, z))
        obs_left.append((c + 0.5, r + 0.5, k + 1))
        obs_right.append((c - disp[r, c] + 0.5, r + 0.5, k + 1))
    with open(os.path.join(ws, "sparse/images.txt"), "w") as f:
        for image_id, cam, tx, name, obs in ((1, 1, 0.0, "left.png", obs_left),
                                             (2, 2, -BASELINE, "right.png", obs_right)):
            f.write(f"{image_id} 1 0 0 0 {tx!r} 0 0 {cam} {name}\n")
            f.write(" ".join(f"{u!r} {v!r} {pid}" for u, v, pid in obs) + "\n")
    with open(os.path.join(ws, "sparse/points3D.txt"), "w") as f:
        for k, (pid, x, y, z) in enumerate(points):
            f.write(f"{pid} {x!r} {y!r} {z!r} 128 128 128 0 1 {k} 2 {k}\n")
    print(f"{PAIRS[pair][2]} workspace in {ws}: {w}x{h}, 2 views, depth {depth[valid].min():.3f}-"
          f"{depth[valid].max():.3f} m, {valid.sum()} GT pixels")


def score(ws, input_type="photometric", pair="motorcycle"):
    _, _, disp, valid, depth = load(pair)
    h, w = disp.shape
    F, _, _, DOFFS, BASELINE = calibration(pair, w, h)
    est = read_mat(os.path.join(ws, f"stereo/depth_maps/left.png.{input_type}.bin"))
    eh, ew = est.shape
    # At the estimate's pixels; GT at the nearest pixel after scaling (stereo_fusion's convention).
    rr = np.minimum(h - 1, np.rint(np.arange(eh) * h / eh).astype(int))
    cc = np.minimum(w - 1, np.rint(np.arange(ew) * w / ew).astype(int))
    g_disp, g_valid, g_depth = disp[np.ix_(rr, cc)], valid[np.ix_(rr, cc)], depth[np.ix_(rr, cc)]
    have = g_valid & (est > 0)
    est_disp = np.zeros_like(est, dtype=np.float64)
    est_disp[have] = F * BASELINE / est[have] - DOFFS
    err = np.abs(est_disp - g_disp)
    n_gt = g_valid.sum()
    bad1 = ((err > 1) & have).sum() + (g_valid & ~have).sum()
    bad2 = ((err > 2) & have).sum() + (g_valid & ~have).sum()
    abs_rel = np.mean(np.abs(est[have] - g_depth[have]) / g_depth[have])
    print(f"{PAIRS[pair][2]}, {input_type} map {ew}x{eh}:")
    print(f"  coverage {100 * have.sum() / n_gt:.1f}% of GT pixels")
    print(f"  bad-1px {100 * bad1 / n_gt:.1f}%  bad-2px {100 * bad2 / n_gt:.1f}% (missing pixels count as bad)")
    print(f"  bad-1px {100 * ((err > 1) & have).sum() / have.sum():.1f}%  "
          f"bad-2px {100 * ((err > 2) & have).sum() / have.sum():.1f}% (of the estimated pixels)")
    print(f"  abs-rel depth error {abs_rel:.4f}")
    within1 = (np.abs(est[have] - g_depth[have]) < 0.01 * g_depth[have]).sum() / n_gt
    print(f"  within 1 % of the depth {100 * within1:.1f}% of GT pixels")
    print(f"abs_rel={abs_rel:.6f} bad1={bad1 / n_gt:.6f} bad2={bad2 / n_gt:.6f} within1={within1:.6f}")


if __name__ == "__main__":
    if len(sys.argv) < 3 or sys.argv[1] not in ("make", "score"):
        sys.exit(__doc__)
    args = sys.argv[2:]
    pair = args.pop() if len(args) > 1 and args[-1] in PAIRS else "motorcycle"  # the last, optional
    make(args[0], pair) if sys.argv[1] == "make" else score(*args[:2], pair=pair)
