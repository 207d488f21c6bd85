"""Compares a posed, textured OBJ (as `phrit pose --model MYHAND --out posed.obj` writes it,
with `posed_albedo.png` beside) with the colour field `colour_scan.py` painted on the scan:
at every face corner, the texture read through the corner's `vt` against the field at its
vertex. Prints the mean and 95th-percentile error (8-bit levels, the largest of the three
channels), and the same with the texture read upside down (v not flipped), which must be far
worse for the check to mean anything. Needs phrit's Python package (for `phrit.read_image`).

    python docs/tools/texture_check.py posed.obj posed_albedo.png
"""
import sys

import numpy as np
import phrit

from colour_scan import field


def main(obj, png):
    v, vt, corners = [], [], []
    for line in open(obj):
        w = line.split()
        if not w:
            continue
        if w[0] == "v":
            v.append([float(x) for x in w[1:4]])
        elif w[0] == "vt":
            vt.append([float(x) for x in w[1:3]])
        elif w[0] == "f":
            for c in w[1:]:
                i, t = c.split("/")[:2]
                corners.append((int(i) - 1, int(t) - 1))
    v, vt, corners = np.array(v), np.array(vt), np.array(corners)
    img = phrit.read_image(png).astype(np.float64) / 255.0
    h, w = img.shape[:2]

    def sample(uv):
        x = np.clip(uv[:, 0], 0, 1) * w - 0.5
        y = np.clip(uv[:, 1], 0, 1) * h - 0.5
        x0, y0 = np.floor(x), np.floor(y)
        fx, fy = (x - x0)[:, None], (y - y0)[:, None]
        xi = lambda d: np.clip(x0 + d, 0, w - 1).astype(int)
        yi = lambda d: np.clip(y0 + d, 0, h - 1).astype(int)
        top = img[yi(0), xi(0)] * (1 - fx) + img[yi(0), xi(1)] * fx
        bottom = img[yi(1), xi(0)] * (1 - fx) + img[yi(1), xi(1)] * fx
        return top * (1 - fy) + bottom * fy

    truth = field(v[corners[:, 0]])
    uv = vt[corners[:, 1]]
    for name, rows in [("texture", 1.0 - uv[:, 1]), ("upside down", uv[:, 1])]:
        err = np.abs(sample(np.stack([uv[:, 0], rows], axis=1)) - truth).max(axis=1) * 255
        print(f"{name}: {len(err)} corners, error mean {err.mean():.1f}, 95th percentile "
              f"{np.percentile(err, 95):.1f} (8-bit levels)")


if __name__ == "__main__":
    main(*sys.argv[1:3])
