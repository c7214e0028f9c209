"""Recovers the weights of committed TorchScript encoders by name (see reexport.rs).

usage: python reexport.py MODELS MARKERS OUT.safetensors

For each of image_encoder.pt and map_encoder.pt, the committed module (in MODELS) and the marker
module (in MARKERS, every variable filled with k + 1 for the k-th name of MARKERS/names.json) are
traced from the same code: their code uses constants in the same places. Walking both codes'
constant uses in order pairs each committed constant with a marker constant, whose value names the
variable. Constants that are not variables (none are expected) or a mismatch stop the script.
"""

import json
import re
import struct
import sys

import torch


def uses(module):
    code, consts = module.code_with_constants
    names = re.findall(r"CONSTANTS\.(c\d+)", code)
    return names, consts.const_mapping


def main():
    models, markers, out = sys.argv[1:4]
    names = json.load(open(f"{markers}/names.json"))
    weights = {}
    prefix = {"image_encoder.pt": "image.", "map_encoder.pt": "map."}
    for file, pre in prefix.items():
        ours, ours_c = uses(torch.jit.load(f"{models}/{file}"))
        mark, mark_c = uses(torch.jit.load(f"{markers}/{file}"))
        if len(ours) != len(mark):
            sys.exit(f"{file}: the codes differ ({len(ours)} against {len(mark)} constant uses)")
        for a, b in zip(ours, mark):
            m = mark_c[b]
            k = int(round(float(m.flatten()[0])))
            if not bool((m == k).all()) or not 1 <= k <= len(names):
                sys.exit(f"{file}: marker constant {b} is not a variable's marker")
            name = names[k - 1]
            if not name.startswith(pre):
                sys.exit(f"{file}: {name} is not under {pre}")
            t = ours_c[a]
            if tuple(t.shape) != tuple(m.shape):
                sys.exit(f"{file}: {name} has shape {tuple(t.shape)} against {tuple(m.shape)}")
            if name in weights and not torch.equal(weights[name], t):
                sys.exit(f"{file}: {name} used with two different values")
            weights[name] = t.detach().float().contiguous()
    missing = [n for n in names if n not in weights]
    if missing:
        sys.exit(f"variables the traced code never uses: {missing}")
    # safetensors: 8-byte little-endian header length, JSON header, raw little-endian data.
    header, blobs, offset = {}, [], 0
    for n in sorted(weights):
        t = weights[n]
        data = bytes(t.flatten().view(torch.uint8).tolist())
        header[n] = {"dtype": "F32", "shape": list(t.shape), "data_offsets": [offset, offset + len(data)]}
        blobs.append(data)
        offset += len(data)
    h = json.dumps(header).encode()
    h += b" " * (-len(h) % 8)
    with open(out, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)
    print(f"{len(weights)} variables -> {out}")


if __name__ == "__main__":
    main()
