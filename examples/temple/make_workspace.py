#!/usr/bin/python3
"""The Middlebury templeSparseRing capture (16 photographs on a ring, GT
cameras, no GT geometry) as a COLMAP sparse model with the GT poses, and its
scoring without GT geometry.

  make_workspace.py model  DATA_DIR OUT_DIR DATABASE  # OUT_DIR/images, OUT_DIR/sparse_gt (TXT)
  make_workspace.py score  WORKSPACE [sfm]            # object coverage, bbox agreement, fused points
                                                      # (sfm: a frame of its own, no bbox)

`model` writes the GT cameras (PINHOLE, one per image, cx/cy + 0.5 for COLMAP's
SfM convention: the data set's K takes integer pixels as centres, as MVS does)
and poses with the image ids that `colmap feature_extractor` gave them in
DATABASE, so that `colmap point_triangulator` can add the sparse points.

`score` measures on the geometric maps (falling back to photometric):
  - object coverage: share of object pixels (grey value > 30 of 255: the
    temple is on a black background) with depth > 0;
  - in-box share: share of depth pixels whose 3D point lies inside the data
    set's tight bounding box, enlarged by 10 % of its diagonal (a precision
    proxy; only for the GT-camera workspace, whose frame is the data set's);
  - the fused point count and in-box share of WORKSPACE/fused.ply if present.
"""
import os
import sqlite3
import struct
import sys

import imageio
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from colmap_maps import read_mat, read_sparse_cameras  # noqa: E402

BBOX = np.array([[-0.073568, 0.021728, -0.012445], [0.028855, 0.181892, 0.062736]])


def read_par(data_dir):
    lines = open(os.path.join(data_dir, "templeSR_par.txt")).read().split("\n")
    cams = {}
    for line in lines[1:]:
        f = line.split()
        if len(f) != 22:
            continue
        v = np.array([float(x) for x in f[1:]])
        cams[f[0]] = (v[0:9].reshape(3, 3), v[9:18].reshape(3, 3), v[18:21])
    return cams


def quaternion(R):
    """Rotation matrix -> (w, x, y, z), COLMAP's order."""
    w = np.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = np.sqrt(max(0.0, 1 + R[0, 0] - R[1, 1] - R[2, 2])) / 2
    y = np.sqrt(max(0.0, 1 - R[0, 0] + R[1, 1] - R[2, 2])) / 2
    z = np.sqrt(max(0.0, 1 - R[0, 0] - R[1, 1] + R[2, 2])) / 2
    x = np.copysign(x, R[2, 1] - R[1, 2])
    y = np.copysign(y, R[0, 2] - R[2, 0])
    z = np.copysign(z, R[1, 0] - R[0, 1])
    q = np.array([w, x, y, z])
    return q / np.linalg.norm(q)


def make_model(data_dir, out_dir, database):
    cams = read_par(data_dir)
    db = sqlite3.connect(database)
    rows = db.execute("SELECT image_id, name, camera_id FROM images").fetchall()
    cam_rows = {c: (w, h) for c, w, h in db.execute("SELECT camera_id, width, height FROM cameras")}
    db.close()
    sparse = os.path.join(out_dir, "sparse_gt")
    os.makedirs(sparse, exist_ok=True)
    with open(os.path.join(sparse, "cameras.txt"), "w") as fc, open(os.path.join(sparse, "images.txt"), "w") as fi:
        for image_id, name, camera_id in sorted(rows):
            K, R, t = cams[name]
            w, h = cam_rows[camera_id]
            fc.write(f"{camera_id} PINHOLE {w} {h} {K[0, 0]!r} {K[1, 1]!r} {K[0, 2] + 0.5!r} {K[1, 2] + 0.5!r}\n")
            q = quaternion(R)
            fi.write(f"{image_id} {q[0]!r} {q[1]!r} {q[2]!r} {q[3]!r} {t[0]!r} {t[1]!r} {t[2]!r} {camera_id} {name}\n\n")
    open(os.path.join(sparse, "points3D.txt"), "w").close()
    print(f"GT model of {len(rows)} images in {sparse}")


def in_box(points, margin=0.1):
    pad = margin * np.linalg.norm(BBOX[1] - BBOX[0])
    return np.all((points >= BBOX[0] - pad) & (points <= BBOX[1] + pad), axis=1)


def read_ply_xyz(path):
    with open(path, "rb") as f:
        header = b""
        while not header.endswith(b"end_header\n"):
            header += f.readline()
        lines = header.decode().split("\n")
        n = int([l for l in lines if l.startswith("element vertex")][0].split()[2])
        props = [l.split() for l in lines if l.startswith("property")]
        sizes = {"float": 4, "uchar": 1, "double": 8, "int": 4}
        fmt = "<" + "".join({"float": "f", "uchar": "B", "double": "d", "int": "i"}[p[1]] for p in props)
        stride = sum(sizes[p[1]] for p in props)
        data = f.read(n * stride)
    xyz = np.array([struct.unpack_from(fmt, data, i * stride)[:3] for i in range(n)]) if n else np.zeros((0, 3))
    return xyz


def object_mask(image, shape):
    """The temple's pixels (grey > 30: it lies on black), sampled at a map's
    (rows, cols) `shape` by the nearest image pixel."""
    grey = image.max(axis=2) if image.ndim == 3 else image
    h, w = grey.shape
    rr = np.minimum(h - 1, np.rint(np.arange(shape[0]) * h / shape[0]).astype(int))
    cc = np.minimum(w - 1, np.rint(np.arange(shape[1]) * w / shape[1]).astype(int))
    return grey[np.ix_(rr, cc)] > 30


def score(ws, gt_frame=True):
    cams = read_sparse_cameras(os.path.join(ws, "sparse"))
    total_obj = covered = depth_px = boxed = 0
    kind = "geometric"
    if not any(os.path.exists(os.path.join(ws, "stereo/depth_maps", n + ".geometric.bin")) for n in cams):
        kind = "photometric"
    for name, (K, R, t, w, h) in sorted(cams.items()):
        path = os.path.join(ws, "stereo/depth_maps", f"{name}.{kind}.bin")
        if not os.path.exists(path):
            continue
        depth = read_mat(path)
        obj = object_mask(imageio.imread(os.path.join(ws, "images", name)), depth.shape)
        dh, dw = depth.shape
        total_obj += obj.sum()
        covered += (obj & (depth > 0)).sum()
        if gt_frame:
            Ks = K.copy()
            Ks[0] *= dw / w
            Ks[1] *= dh / h
            r, c = np.nonzero(depth > 0)
            z = depth[r, c]
            cam_pts = np.linalg.inv(Ks) @ np.stack([c * z, r * z, z])
            world = (R.T @ (cam_pts - t[:, None])).T
            depth_px += len(z)
            boxed += in_box(world).sum()
    print(f"temple {kind} maps: object coverage {100 * covered / max(1, total_obj):.1f}%"
          + (f", in-box {100 * boxed / max(1, depth_px):.1f}% of {depth_px} depth pixels" if gt_frame else ""))
    fused = os.path.join(ws, "fused.ply")
    if os.path.exists(fused):
        xyz = read_ply_xyz(fused)
        extra = f", in-box {100 * in_box(xyz).mean():.1f}%" if gt_frame and len(xyz) else ""
        print(f"temple fused.ply: {len(xyz)} points{extra}")
    print(f"temple_score coverage={covered / max(1, total_obj):.6f} "
          f"inbox={boxed / max(1, depth_px) if gt_frame else float('nan'):.6f}")


if __name__ == "__main__":
    if len(sys.argv) >= 5 and sys.argv[1] == "model":
        make_model(*sys.argv[2:5])
    elif len(sys.argv) >= 3 and sys.argv[1] == "score":
        score(sys.argv[2], gt_frame=(len(sys.argv) < 4 or sys.argv[3] != "sfm"))
    else:
        sys.exit(__doc__)
