#!/usr/bin/env python3
"""Where a field's held-out indirect error comes from, by elevation band, and a noise estimate of the
held-out truth (docs/indirect.md, section 7).

  PYTHONPATH=build/python python3 bench/indirect_regions.py DATA_DIR NAME=SOURCE[:FIELD] ...

DATA_DIR holds heldout.json; SOURCE is a .pfield or a manifest (FIELD: single|nearest|uniform|
nonuniform). The error is the `eval` indirect metric (4x4 blocks of solid-angle-weighted luminance,
blocks touching direct pixels left out; pooled over the probes where `eval` averages per-probe values), split by the rows the blocks cover. The noise estimate
compares every block of the truth with the mean of its four neighbours on the table rows (smooth
radiance there), an upper bound of the truth's own block noise.
"""
import json
import sys

import numpy as np
import probefield as pf

BANDS = [(0, 32), (32, 56), (56, 64), (64, 72), (72, 96), (96, 128)]  # rows of a 256x128 probe


def lum(img):
    return img[..., 0] * 0.2126 + img[..., 1] * 0.7152 + img[..., 2] * 0.0722


def main():
    data, specs = sys.argv[1], sys.argv[2:]
    heldout = json.load(open(f"{data}/heldout.json"))
    fields = {}
    for spec in specs:
        name, src = spec.split("=", 1)
        path, _, kind = src.partition(":")
        fields[name] = pf.load(path, field=kind) if kind else pf.load(path)
    W, H = 256, 128
    theta = np.pi * (np.arange(H) + 0.5) / H
    weight = np.sin(theta)[:, None] * np.ones((1, W))
    err = {k: np.zeros(len(BANDS)) for k in fields}
    den = {k: np.zeros(len(BANDS)) for k in fields}
    noise_num = noise_den = 0.0
    blocks = lambda a: (a * weight).reshape(H // 4, 4, W // 4, 4).sum(axis=(1, 3))
    for p in heldout["probes"]:
        truth = lum(pf.probe(f"{data}/heldout.json", at=p["position"], field="single", probe_id=p["id"], spp=1))
        if truth.shape != (H, W):
            sys.exit(f"{p['id']}: expected {W}x{H} probes")
        preds = {k: lum(pf.probe(f, at=p["position"])) for k, f in fields.items()}
        level = 50 * np.median(truth)
        bt = blocks(truth)
        for k, q in preds.items():
            clean = blocks(((truth > level) | (q > level)).astype(float)) == 0  # as `eval`, per field
            bq = blocks(q)
            for i, (a, b) in enumerate(BANDS):
                rows, m = slice(a // 4, b // 4), clean[a // 4:b // 4]
                err[k][i] += np.abs(bq[rows][m] - bt[rows][m]).sum()
                den[k][i] += bt[rows][m].sum()
        for i in range(19, 31):  # table rows 76..124
            for j in range(W // 4):
                nb = (bt[i - 1, j] + bt[i + 1, j] + bt[i, (j - 1) % (W // 4)] + bt[i, (j + 1) % (W // 4)]) / 4
                noise_num += abs(bt[i, j] - nb) / np.sqrt(1.25)
                noise_den += bt[i, j]
    print("rows            " + " ".join(f"{a:>3}-{b:<4}" for a, b in BANDS) + "   all")
    first = next(iter(fields))
    print("truth share     " + " ".join(f"{v:8.3f}" for v in den[first] / den[first].sum()) + f"   ({first}'s blocks)")
    for k in fields:
        print(f"{k:<15} " + " ".join(f"{v:8.4f}" for v in err[k] / den[k]) + f"  {err[k].sum() / den[k].sum():.4f}")
    print(f"truth block noise on the table (rows 76-124), upper bound: {noise_num / noise_den:.4f}")


if __name__ == "__main__":
    main()
