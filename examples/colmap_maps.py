"""COLMAP dense maps ("W&H&C&" + float32 planar) for the example scripts,
read and written with numpy (Debian's /usr/bin/python3)."""
import os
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
