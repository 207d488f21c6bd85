#!/usr/bin/env python3
"""Frames per second from Python (B = 1 and B = 64) against the Rust engine's `phrit bench`
figure, measured in the same run and process (`phrit.bench_engine` is the crate's
`phrit::bench::run`, what `phrit bench` prints).

    python examples/bench.py [--resolution 160] [--repeats 20] [--json]
"""

import argparse
import json
import statistics
import time

import numpy as np

import phrit


def median_seconds(f, repeats):
    f()  # warm-up (canonical mesh, caches)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--resolution", type=int, default=160)
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    model = phrit.Model()
    # The frames `phrit bench` alternates between.
    poses = [phrit.preset("fist"), phrit.preset("spread")]
    k = [0]

    def one():
        k[0] += 1
        model.pose(poses[k[0] % 2], resolution=a.resolution)

    batch = np.stack([poses[i % 2] for i in range(64)])
    s1 = median_seconds(one, a.repeats)
    s64 = median_seconds(lambda: model.pose(batch, resolution=a.resolution), max(3, a.repeats // 4))
    rows = json.loads(phrit.bench_engine([a.resolution], frames=a.repeats))
    row = next(r for r in rows if r["resolution"] == a.resolution)
    rust_fps = 1e3 / row["phrit_ms"]
    out = {
        "resolution": a.resolution,
        "vertices": row["vertices"],
        "threads": phrit.threads(),
        "cpu": row.get("cpu"),
        "gemm_simd": row.get("gemm_simd"),
        "activation_simd": row.get("activation_simd"),
        "rust_engine_fps": rust_fps,
        "python_b1_fps": 1.0 / s1,
        "python_b64_fps": 64.0 / s64,
        "b1_vs_rust": (1.0 / s1) / rust_fps,
        "b64_vs_rust": (64.0 / s64) / rust_fps,
    }
    if a.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"resolution {a.resolution} ({row['vertices']} vertices), {out['threads']} threads")
        print(f"  CPU {out['cpu']}; GEMM kernels {out['gemm_simd']}; activation kernels {out['activation_simd']}")
        print(f"  Rust engine (phrit bench): {rust_fps:8.1f} frames/s")
        print(f"  Python, B = 1:             {out['python_b1_fps']:8.1f} frames/s ({out['b1_vs_rust']:.2f}x)")
        print(f"  Python, B = 64:            {out['python_b64_fps']:8.1f} frames/s ({out['b64_vs_rust']:.2f}x)")


if __name__ == "__main__":
    main()
