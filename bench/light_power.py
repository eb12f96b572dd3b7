#!/usr/bin/env python3
"""Power of each truth light that a field predicts, over the power the truth images hold.

  PYTHONPATH=build/python python3 bench/light_power.py DATA_DIR FIELD.pfield [--training]

For every held-out probe (or, with --training, every third training probe of manifest.json: there
the truth is the probe's own image), the sum of L x solid angle of the pixels within 6 degrees of
each light of truth.json, predicted (probefield.probe with the field's default samples per pixel)
over truth. Prints per probe and the ratio of the sums.
"""
import json
import sys

import numpy as np
import probefield as pf


def lum(img):
    return img[..., 0] * 0.2126 + img[..., 1] * 0.7152 + img[..., 2] * 0.0722


def main():
    data, field_path = sys.argv[1], sys.argv[2]
    training = "--training" in sys.argv[3:]
    truth_doc = json.load(open(f"{data}/truth.json"))
    source = f"{data}/manifest.json" if training else f"{data}/heldout.json"
    probes = json.load(open(source))["probes"]
    if training:
        probes = probes[::3]
    field = pf.load(field_path)
    sums = {l["name"]: [0.0, 0.0] for l in truth_doc["lights"]}
    for p in probes:
        truth = lum(pf.probe(source, at=p["position"], field="single", probe_id=p["id"], spp=1))
        pred = lum(pf.probe(field, at=p["position"]))
        H, W = truth.shape
        th = np.pi * (np.arange(H) + 0.5) / H
        ph = np.pi * (1 - 2 * (np.arange(W) + 0.5) / W)
        TH, PH = np.meshgrid(th, ph, indexing="ij")
        dirs = np.stack([np.sin(TH) * np.cos(PH), np.sin(TH) * np.sin(PH), np.cos(TH)], -1)
        sa = np.sin(TH)
        row = [p["id"]]
        for l in truth_doc["lights"]:
            v = np.array(l["center"], float) - np.array(p["position"], float)
            cone = (dirs @ (v / np.linalg.norm(v))) > np.cos(np.radians(6))
            t, q = (truth * sa * cone).sum(), (pred * sa * cone).sum()
            sums[l["name"]][0] += t
            sums[l["name"]][1] += q
            row.append(f"{l['name']} {q / t:.3f}")
        print(*row)
    print("all  " + "  ".join(f"{k} {v[1] / v[0]:.4f}" for k, v in sums.items()))


if __name__ == "__main__":
    main()
