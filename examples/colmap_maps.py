"""COLMAP dense maps ("W&H&C&" + float32 planar) and a workspace's binary
sparse cameras for the example scripts, with numpy (Debian's /usr/bin/python3)."""
import os
import struct
import sys

import numpy as np


def write_mat(path, array):
    """Writes [H, W] or [H, W, C] atomically (temporary name + rename)."""
    h, w = array.shape[:2]
    c = 1 if array.ndim == 2 else array.shape[2]
    planar = array.reshape(h, w, c).transpose(2, 0, 1).astype("<f4")
    with open(path + ".tmp", "wb") as f:
        f.write(f"{w}&{h}&{c}&".encode())
        f.write(planar.tobytes())
    os.replace(path + ".tmp", path)


def read_mat(path):
    """[H, W] for one channel, else [H, W, C]; exits naming the file if truncated."""
    with open(path, "rb") as f:
        data = f.read()
    amps = [i for i, ch in enumerate(data[:64]) if ch == ord("&")][:3]
    w, h, c = (int(x) for x in data[: amps[2]].decode().split("&")[:3])
    values = np.frombuffer(data[amps[2] + 1:], dtype="<f4")
    if values.size != w * h * c:
        sys.exit(f"{path}: expected {w * h * c} values, found {values.size}")
    planes = values.reshape(c, h, w).transpose(1, 2, 0)
    return planes[:, :, 0] if c == 1 else planes


def read_sparse_cameras(sparse):
    """cameras.bin / images.bin of the workspace -> {name: (K, R, t, w, h)}."""
    with open(os.path.join(sparse, "cameras.bin"), "rb") as f:
        n = struct.unpack("<Q", f.read(8))[0]
        cameras = {}
        for _ in range(n):
            cid, model, w, h = struct.unpack("<iiQQ", f.read(24))
            num = {0: 3, 1: 4}.get(model)
            if num is None:
                sys.exit(f"{sparse}/cameras.bin: camera model {model} is not SIMPLE_PINHOLE/PINHOLE")
            p = struct.unpack(f"<{num}d", f.read(8 * num))
            fx, fy, cx, cy = (p[0], p[0], p[1], p[2]) if num == 3 else p
            cameras[cid] = (np.array([[fx, 0, cx - 0.5], [0, fy, cy - 0.5], [0, 0, 1]]), w, h)
    out = {}
    with open(os.path.join(sparse, "images.bin"), "rb") as f:
        n = struct.unpack("<Q", f.read(8))[0]
        for _ in range(n):
            iid, qw, qx, qy, qz, tx, ty, tz, cid = struct.unpack("<i7di", f.read(64))
            name = b""
            while (ch := f.read(1)) != b"\0":
                name += ch
            npts = struct.unpack("<Q", f.read(8))[0]
            f.read(24 * npts)
            q = np.array([qw, qx, qy, qz])
            w_, x, y, z = q / np.linalg.norm(q)
            R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w_ * z), 2 * (x * z + w_ * y)],
                          [2 * (x * y + w_ * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w_ * x)],
                          [2 * (x * z - w_ * y), 2 * (y * z + w_ * x), 1 - 2 * (x * x + y * y)]])
            K, w, h = cameras[cid]
            out[name.decode()] = (K, R, np.array([tx, ty, tz]), w, h)
    return out
