#!/usr/bin/env python3
"""Uniform average of colmap-wtmvs checkpoints of one architecture ("model
soup"): every floating-point model.* tensor is averaged, everything else
(options, state, integer buffers) is taken from the last file.

  python3 examples/average_checkpoints.py OUT.ckpt A.ckpt B.ckpt [C.ckpt ...]

Needs Python torch (Debian's python3-torch or the build's .venv).
"""
import sys

import torch


def main(out, paths):
    if len(paths) < 2:
        sys.exit("give an output and at least two checkpoints")
    checkpoints = [torch.load(p, weights_only=False) for p in paths]
    keys = set(checkpoints[0])
    for path, c in zip(paths, checkpoints):
        if set(c) != keys:
            sys.exit(f"{path}: its tensors differ from {paths[0]}'s (another architecture?)")
    averaged = dict(checkpoints[-1])
    for key, value in averaged.items():
        if key.startswith("model.") and value.is_floating_point():
            averaged[key] = sum(c[key].float() for c in checkpoints) / len(checkpoints)
    torch.save(averaged, out)
    print(f"averaged {len(paths)} checkpoints into {out}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
