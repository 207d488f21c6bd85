"""How far a fit's scores move when its scan moves by one float step (docs/fitting.md).

    phrit data synth --out synth_s --identities 8 --poses 12
    python3 docs/tools/ulp_sensitivity.py perturb synth_s synth_p   # copies, then moves every point by 1 ulp
    phrit eval-fit --data synth_s --split train --max-scans 16 --json > docs/eval-ulp-base.json
    phrit eval-fit --data synth_p --split train --max-scans 16 --json > docs/eval-ulp-perturbed.json
    python3 docs/tools/ulp_sensitivity.py compare docs/eval-ulp-base.json docs/eval-ulp-perturbed.json

`perturb` moves each coordinate of each scan's points.ply one unit in the last place up or
down (a fixed random choice, seed 1), the size of a change in float summation order; the
normals and parts are kept. Needs NumPy.
"""
import json
import shutil
import sys
from pathlib import Path

import numpy as np

ROW = np.dtype([("p", "<f4", (3,)), ("n", "<f4", (3,)), ("part", "u1")])


def perturb(src, dst):
    shutil.copytree(src, dst)
    rng = np.random.default_rng(1)
    for ply in sorted(Path(dst).glob("scans/*/points.ply")):
        data = ply.read_bytes()
        start = data.index(b"end_header\n") + len(b"end_header\n")
        header = data[:start].decode()
        if "property float nx" not in header or "property uchar part" not in header:
            sys.exit(f"{ply}: not a points.ply of `phrit data synth`")
        rows = np.frombuffer(data[start:], ROW).copy()
        up = rng.choice([True, False], size=rows["p"].shape)
        toward = np.where(up, np.float32(np.inf), np.float32(-np.inf)).astype(np.float32)
        rows["p"] = np.nextafter(rows["p"], toward)
        ply.write_bytes(data[:start] + rows.tobytes())


def compare(a_path, b_path):
    a, b = json.load(open(a_path)), json.load(open(b_path))
    print("| fit | scans | mean keypoint error, change | per scan keypoint error, median / worst change | a finger, worst change | per scan V2S, median / worst change |")
    print("|---|---|---|---|---|---|")
    for m in ("phrit", "lbs"):
        pairs = list(zip(a["scans"], b["scans"]))
        kp = np.array([abs(x[m]["keypoint_error_mm"] - y[m]["keypoint_error_mm"]) for x, y in pairs])
        v2s = np.array([abs(x[m][k] - y[m][k]) for x, y in pairs for k in ("v2s_fit_to_scan_mm", "v2s_scan_to_fit_mm")])
        finger = max(abs(p - q) for x, y in pairs for p, q in zip(x[m]["finger_error_mm"], y[m]["finger_error_mm"]))
        mean = abs(a[m]["keypoint_error_mm"] - b[m]["keypoint_error_mm"])
        name = "PHRIT" if m == "phrit" else "LBS"
        print(f"| {name} | {len(pairs)} | {mean:.4f} mm | {np.median(kp):.3f} / {kp.max():.3f} mm | {finger:.2f} mm | {np.median(v2s):.4f} / {v2s.max():.4f} mm |")


if __name__ == "__main__":
    {"perturb": perturb, "compare": compare}[sys.argv[1]](*sys.argv[2:4])
