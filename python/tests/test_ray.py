"""The Ray example on a local runtime (ray.init(num_cpus=2)): results equal a plain loop,
and a rerun resumes (skips finished shards)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import phrit

ray = pytest.importorskip("ray.data", reason="the Ray example needs Ray Data (pip install './python[ray]')")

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


def test_ray_fit_equals_loop(tmp_path, model):
    inp, out = tmp_path / "scans", tmp_path / "out"
    inp.mkdir()
    # A point cloud (ASCII PLY with normals) of the model's own surface.
    p = model.pose(phrit.preset("ok"), gamma=model.identity(2), resolution=64)
    pick = np.random.default_rng(7).choice(len(p.vertices), 3000, replace=False)
    rows = np.hstack([p.vertices[pick], p.normals[pick]])
    head = "ply\nformat ascii 1.0\nelement vertex %d\n" % len(rows)
    head += "".join(f"property float {c}\n" for c in ["x", "y", "z", "nx", "ny", "nz"]) + "end_header\n"
    (inp / "a.ply").write_text(head + "\n".join(" ".join(f"{x:.9g}" for x in r) for r in rows) + "\n")
    s = run(inp, out, "--fit", "--iterations", "20", "--fit-resolution", "32")
    assert s["frames"] == 1 and s["done"] == 1
    with np.load(next(out.glob("shard-*.npz"))) as z:
        assert list(z["id"]) == ["a"]
        for j, name in enumerate(["a"]):
            scan = phrit.read_scan(inp / f"{name}.ply")
            assert scan["points"].shape == (3000, 3) and scan["oriented"]
            r = model.fit(scan["points"], normals=scan["normals"], iterations=20, resolution=RES, fit_resolution=32)
            assert np.abs(z["keypoints"][j] - r["keypoints"]).max() < 1e-4
            assert np.abs(z["gamma"][j] - r["gamma"]).max() < 1e-3
            assert np.isclose(z["v2s_scan_to_fit_mm"][j], r["scores"]["v2s_scan_to_fit_mm"], rtol=1e-2)
            assert z["vertices"][j].shape == r["posed"].vertices.shape
            assert z["v2s_scan_to_fit_mm"][j] < 2.0


VIDEOS = Path(__file__).parents[1] / "examples" / "ray_videos.py"
PAN = Path(__file__).parents[2] / "tests" / "data" / "detector" / "pan.mp4"


def test_ray_videos_equal_track_and_resume(tmp_path):
    inp, out = tmp_path / "videos", tmp_path / "clips"
    inp.mkdir()
    for name in ["a.mp4", "b.mp4"]:
        (inp / name).write_bytes(PAN.read_bytes())
    (inp / "broken.mp4").write_bytes(b"not a video")

    def run():
        r = subprocess.run(
            [sys.executable, str(VIDEOS), "--input", str(inp), "--out", str(out), "--workers", "2",
             "--num-cpus", "2", "--frames", "8", "--json"],
            capture_output=True, text=True, timeout=600,
        )
        return r.returncode, json.loads(r.stdout.strip().splitlines()[-1]), r.stderr

    code, s, err = run()
    assert code == 1 and s["done"] == 2 and s["failed"] == 1 and s["frames"] == 16, err
    assert "broken.mp4" in err
    assert sorted(p.name for p in out.iterdir()) == ["a.json", "b.json"]
    # Each clip is what phrit.track gives for the same video.
    expect = phrit.track(str(PAN), frames=8)
    for name in ["a.json", "b.json"]:
        got = phrit.read_keypoints(out / name)
        assert got["frames"] == 8 and sorted(got["hands"]) == sorted(expect["hands"])
        for side, t in expect["hands"].items():
            assert np.abs(got["hands"][side]["keypoints"] - t["keypoints"]).max() < 1e-5
    # Resumable: the clips are skipped, the broken video tried again.
    code, s, _ = run()
    assert s["skipped"] == 2 and s["done"] == 0 and s["failed"] == 1
