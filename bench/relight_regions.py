#!/usr/bin/env python3
"""Where two renders differ from a reference: RMSE and mean ratio of luminance on a 4x4 grid of
image regions (needs OpenImageIO's Python module, python3-openimageio).

  python3 bench/relight_regions.py TRUTH.exr A.exr B.exr
"""
import sys

import numpy as np
import OpenImageIO as oiio


def luminance(path):
    inp = oiio.ImageInput.open(path)
    if inp is None:
        sys.exit(f"{path}: {oiio.geterror()}")
    a = np.asarray(inp.read_image(0, 0, 0, 3, "float"), dtype=np.float64)
    inp.close()
    return a[..., 0] * 0.2126 + a[..., 1] * 0.7152 + a[..., 2] * 0.0722


def main():
    t, a, b = (luminance(p) for p in sys.argv[1:4])
    if not (t.shape == a.shape == b.shape):
        sys.exit("the three images differ in size")
    H, W = t.shape
    print("whole image RMSE / mean: A %.4f  B %.4f" % (np.sqrt(np.mean((a - t) ** 2)) / t.mean(),
                                                       np.sqrt(np.mean((b - t) ** 2)) / t.mean()))
    print("per region: RMSE A/B, mean ratio A/B (rows top to bottom)")
    for gy in range(4):
        cells = []
        for gx in range(4):
            sl = (slice(gy * H // 4, (gy + 1) * H // 4), slice(gx * W // 4, (gx + 1) * W // 4))
            ea, eb = np.sqrt(np.mean((a[sl] - t[sl]) ** 2)), np.sqrt(np.mean((b[sl] - t[sl]) ** 2))
            cells.append("%.3f/%.3f m%.2f/%.2f" % (ea, eb, a[sl].mean() / t[sl].mean(), b[sl].mean() / t[sl].mean()))
        print("  ".join(cells))


if __name__ == "__main__":
    main()
