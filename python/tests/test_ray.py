"""The Ray example on a local runtime (ray.init(num_cpus=2)): results equal a plain loop,
and a rerun resumes (skips finished shards)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import phrit

ray = pytest.importorskip("ray.data", reason="the Ray example needs ray[data] (pip install 'ray[data]')")

EXAMPLE = Path(__file__).parents[1] / "examples" / "ray_batch.py"
RES = 48


def run(inp, out, *extra):
    r = subprocess.run(
        [sys.executable, str(EXAMPLE), "--input", str(inp), "--out", str(out), "--workers", "2",
         "--num-cpus", "2", "--batch", "4", "--resolution", str(RES), "--json", *extra],
        capture_output=True, text=True, timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_ray_batch_equals_loop_and_resumes(tmp_path, model):
    inp, out = tmp_path / "in", tmp_path / "out"
    inp.mkdir()
    rng = np.random.default_rng(0)
    seq = phrit.preset("fist")[None] + rng.normal(0, 0.002, (10, 21, 3)).astype(np.float32)
    phrit.write_pose(inp / "a-seq.npz", seq, fps=30.0)
    phrit.write_pose(inp / "b-one.json", phrit.preset("ok"))
    phrit.write_pose(inp / "c-left.json", phrit.preset("pinch", "left"), hand="left")

    s = run(inp, out)
    assert s["frames"] == 12 and s["done"] == 12 and s["skipped"] == 0

    # Every frame once, equal to a plain loop over the same files.
    expect = {}
    for f in sorted(inp.iterdir()):
        r = phrit.read_keypoints(f)
        kp = r["keypoints"]
        for i in range(len(kp)):
            name = f.stem if len(kp) == 1 else f"{f.stem}:{i:06d}"
            expect[name] = model.pose(kp[i], hand=r["hand"], resolution=RES).vertices
    seen = {}
    shards = sorted(out.glob("shard-*.npz"))
    assert len(shards) == 3
    for sh in shards:
        with np.load(sh) as z:
            for j, fid in enumerate(z["id"]):
                assert fid not in seen
                seen[str(fid)] = z["vertices"][j]
    assert sorted(seen) == sorted(expect)
    for k, v in expect.items():
        assert np.array_equal(seen[k], v), k
    mesh = np.load(out / "mesh.npz")
    assert np.array_equal(mesh["faces_left"], mesh["faces_right"][:, [0, 2, 1]])

    # Resumable: nothing left to do; a lost shard is the only work of the next run.
    s = run(inp, out)
    assert s["skipped"] == 12 and s["done"] == 0
    shards[1].unlink()
    s = run(inp, out)
    assert s["skipped"] == 8 and s["done"] == 4
    assert len(list(out.glob("shard-*.npz"))) == 3
