"""Writes a PyTorch state dict for the state_dict_import test.

Usage: make_state_dict.py NAMES_TXT OUT_PT

NAMES_TXT lists "name d0 d1 ..." lines (our parameter names and shapes). The
script renames them to TransMVSNet's names where they differ, fills tensor k
with arange values + k, adds two keys we do not have, and saves a plain dict
with torch.save (zip format), as users are told to export.
"""
import sys

import torch

RENAME = [
    ("reduce1.", "FMT_with_pathway.dim_reduction_1."),
    ("reduce2.", "FMT_with_pathway.dim_reduction_2."),
    ("smooth1.", "FMT_with_pathway.smooth_1."),
    ("smooth2.", "FMT_with_pathway.smooth_2."),
    ("regularizers.", "cost_regularization."),
    ("cost_volume.pixelwise.", "DepthNet.pixel_wise_net."),
]


def reference_name(name):
    for ours, theirs in RENAME:
        if name.startswith(ours):
            return theirs + name[len(ours):]
    return name


def main():
    state = {}
    with open(sys.argv[1]) as f:
        for k, line in enumerate(f):
            parts = line.split()
            shape = [int(d) for d in parts[1:]]
            numel = 1
            for d in shape:
                numel *= d
            value = (torch.arange(numel, dtype=torch.float32) * 1e-3 + k).reshape(shape)
            state["module." + reference_name(parts[0])] = value
    state["FMT_with_pathway.FMT.layers.0.attention.query_projection.weight"] = torch.zeros(32, 32)
    state["feature.out1.0.conv_offset_mask.weight"] = torch.zeros(27, 32, 3, 3)
    torch.save({k: v for k, v in state.items()}, sys.argv[2])


if __name__ == "__main__":
    main()
