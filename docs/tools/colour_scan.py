"""Colours a phrit point-cloud PLY (binary little-endian x y z nx ny nz float, part uchar, as
`phrit data export-scan` writes it) with a smooth colour field of position, for trying the
personal model's texture transfer on a scan whose true colours are known everywhere:

    python3 docs/tools/colour_scan.py scan.ply coloured.ply

The field, in metres (`field` below), is the one `docs/tools/texture_check.py` compares with.
"""
import sys

import numpy as np


def field(p):
    """sRGB 0-1 colours of points `p` (N, 3), metres."""
    return np.stack([0.5 + 0.4 * np.sin(p[:, 0] * 40.0), 0.5 + 0.4 * np.cos(p[:, 1] * 30.0),
                     0.5 + 0.4 * np.sin(p[:, 2] * 50.0)], axis=1)


def main(src, dst):
    data = open(src, "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode()
    n = int(next(l.split()[2] for l in header.splitlines() if l.startswith("element vertex")))
    if "property uchar part" not in header or "element face" in header:
        sys.exit(f"{src}: not a phrit point cloud (x y z nx ny nz part)")
    dt = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("nx", "<f4"), ("ny", "<f4"),
                   ("nz", "<f4"), ("part", "u1")])
    v = np.frombuffer(data, dtype=dt, count=n, offset=end)
    p = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64)
    rgb = np.round(field(p) * 255).astype(np.uint8)
    out_dt = np.dtype(dt.descr + [("red", "u1"), ("green", "u1"), ("blue", "u1")])
    out = np.empty(n, dtype=out_dt)
    for name in dt.names:
        out[name] = v[name]
    out["red"], out["green"], out["blue"] = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    header = header.replace("property uchar part\n",
                            "property uchar part\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n")
    with open(dst, "wb") as f:
        f.write(header.encode())
        f.write(out.tobytes())
    print(f"wrote {dst}: {n} points coloured")


if __name__ == "__main__":
    main(*sys.argv[1:3])
