#!/usr/bin/env python3
"""Compares `probefield lights --json` with a capture's truth.json.

usage: lights_vs_truth.py LIGHTS.json TRUTH.json

Prints, per truth light, the nearest cluster's position error (mm and % of the light's distance from
the stage centre, the issue's measure) and, when the cluster has a fitted normal, the angle between
it and the truth normal; then the light count. Exit status 0 always (a measuring tool, not a test).
"""
import json
import math
import sys


def main():
    lights = json.load(open(sys.argv[1]))["lights"]
    truth = json.load(open(sys.argv[2]))
    x0, x1, y0, y1 = truth["stage"]
    centre = [(x0 + x1) / 2, (y0 + y1) / 2, truth.get("capture_plane_z", 0.0)]
    sub = lambda a, b: [a[i] - b[i] for i in range(3)]
    norm = lambda a: math.sqrt(sum(v * v for v in a))
    used = set()
    print(f"{len(lights)} clusters for {len(truth['lights'])} truth lights")
    for t in truth["lights"]:
        c = t.get("center") or t.get("centre")
        k = min(range(len(lights)), key=lambda i: norm(sub(lights[i]["position"], c))) if lights else None
        if k is None:
            print(f"  {t['name']:>12}: no cluster")
            continue
        used.add(k)
        l = lights[k]
        err = norm(sub(l["position"], c))
        dist = norm(sub(c, centre))
        line = f"  {t['name']:>12}: cluster {k} ({l.get('plane', '?')})  error {err:7.2f} mm = {100 * err / dist:6.3f}% of {dist:.0f}"
        if "normal" in l and "normal" in t:
            d = sum(a * b for a, b in zip(l["normal"], t["normal"])) / norm(t["normal"]) / norm(l["normal"])
            line += f"  normal error {math.degrees(math.acos(max(-1, min(1, d)))):5.2f} deg"
        print(line)
    for i, l in enumerate(lights):
        if i not in used:
            p = l["position"]
            print(f"  extra cluster {i}: position ({p[0]:.1f}, {p[1]:.1f}, {p[2]:.1f}) power {l['power']} rays {l['rays']}")


if __name__ == "__main__":
    main()
