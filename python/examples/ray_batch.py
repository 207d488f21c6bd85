#!/usr/bin/env python3
"""Pose (or, with --fit, fit) every frame of a dataset across a Ray cluster with Ray Data.

    python ray_batch.py --input DIR_OR_SEQUENCE --out DIR [--fit] [--workers N] [--address ADDR]

--input is a keypoint file holding a sequence (any format `phrit.read_keypoints` reads), or a
folder of such files (each file's frames in turn, files in name order). With --fit, --input is
a scan (.ply or .obj, as `phrit fit --points` reads) or a folder of scans, each fitted as
`phrit fit` does.

Frames become rows of a Ray Dataset; `map_batches` runs a class that loads one `phrit.Model`
per worker (an actor) and poses each batch in one call (Rust, in parallel, GIL released).
Every batch is written as `DIR/shard-<first frame>.npz` (atomically) holding `index` and `id`
(the frames' positions and ids), `hand`, `keypoints` and `vertices` (B, V, 3) float32 (with
--fit also `gamma` and the scores). `DIR/mesh.npz` holds the shared `faces_right`,
`faces_left` and `uv`. A rerun skips every frame already in a shard (resumable).

Needs Ray Data: `pip install './python[ray]'` (or `pip install 'ray[data]'`).

Without --address it starts a local Ray runtime with --num-cpus CPUs; with it, it joins that
cluster (`ray://HEAD:10001` or `auto`; every node needs phrit installed and the input and
output folders on a shared filesystem).
"""

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

try:  # Ray Data needs more than `pip install ray` brings (pandas, pyarrow, ...).
    import ray
    import ray.data
except ImportError as e:
    sys.exit(f"ray_batch.py needs Ray Data ({e}): pip install './python[ray]' (or pip install 'ray[data]')")


def frame_table(inp, fit):
    """(ids, hands, keypoints or scan paths) of every frame under `inp`."""
    import phrit

    inp = Path(inp)
    files = sorted(p for p in inp.iterdir() if p.is_file()) if inp.is_dir() else [inp]
    ids, hands, items = [], [], []
    for f in files:
        if fit:
            if f.suffix.lower() in (".ply", ".obj"):
                ids.append(f.stem)
                hands.append("right")
                items.append(str(f))
            continue
        rec = phrit.read_keypoints(f)
        for side, track in rec["hands"].items():
            kp = track["keypoints"]
            for i in range(len(kp)):
                name = f.stem if len(kp) == 1 else f"{f.stem}:{i:06d}"
                ids.append(name if len(rec["hands"]) == 1 else f"{name}:{side}")
                hands.append(side)
                items.append(kp[i])
    if not ids:
        sys.exit(f"{inp}: no {'scans' if fit else 'frames'} found")
    return ids, hands, items


def done_frames(out):
    """The frame indices already written (the `index` arrays of the shards)."""
    done = set()
    for s in Path(out).glob("shard-*.npz"):
        try:
            with np.load(s) as z:
                done.update(int(i) for i in z["index"])
        except Exception:  # a damaged shard is recomputed
            s.unlink()
    return done


def save_npz(path, **arrays):
    """Writes an .npz atomically: a temporary file in the same folder, then a rename."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
    os.replace(tmp, path)


class Worker:
    """One model per Ray actor; each call poses (or fits) one batch and writes its shard."""

    def __init__(self, out, resolution, fit, iterations, fit_resolution, model):
        import phrit

        self.phrit = phrit
        self.model = phrit.Model(model)
        self.out = Path(out)
        self.resolution = resolution
        self.fit = fit
        self.iterations = iterations
        self.fit_resolution = fit_resolution

    def __call__(self, batch):
        t0 = time.perf_counter()
        index = batch["index"].astype(np.int64)
        hands = batch["hand"].astype(str)
        shard = {"index": index, "id": batch["id"].astype(str), "hand": hands}
        if self.fit:
            fits = []
            for path, hand in zip(batch["scan"].astype(str), hands):
                scan = self.phrit.read_scan(path)
                fits.append(
                    self.model.fit(
                        scan["points"],
                        normals=scan["normals"],
                        hand=hand,
                        iterations=self.iterations,
                        resolution=self.resolution,
                        fit_resolution=self.fit_resolution,
                    )
                )
            shard["keypoints"] = np.stack([r["keypoints"] for r in fits])
            shard["gamma"] = np.stack([r["gamma"] for r in fits])
            shard["vertices"] = np.stack([r["posed"].vertices for r in fits])
            for k in ("v2s_fit_to_scan_mm", "v2s_scan_to_fit_mm", "inliers"):
                shard[k] = np.array([r["scores"][k] for r in fits], dtype=np.float32)
        else:
            kp = np.stack(batch["keypoints"]).astype(np.float32)
            verts = None
            for side in ("right", "left"):
                rows = np.flatnonzero(hands == side)
                if len(rows) == 0:
                    continue
                posed = self.model.pose(kp[rows], hand=side, resolution=self.resolution)
                if verts is None:
                    verts = np.empty((len(kp),) + posed.vertices.shape[1:], np.float32)
                verts[rows] = posed.vertices
            shard["keypoints"] = kp
            shard["vertices"] = verts
        save_npz(self.out / f"shard-{index.min():09d}.npz", **shard)
        return {"index": index, "seconds": np.full(len(index), time.perf_counter() - t0)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--input", required=True, help="a sequence file or a folder of keypoint files (scans with --fit)")
    ap.add_argument("--out", required=True, help="output folder for the .npz shards")
    ap.add_argument("--fit", action="store_true", help="fit scans (.ply/.obj) instead of posing keypoints")
    ap.add_argument("--workers", type=int, default=2, help="actors, each with its own model (default 2)")
    ap.add_argument("--address", help="a Ray cluster to join (ray://HEAD:10001 or auto); default: a local runtime")
    ap.add_argument("--num-cpus", type=int, default=2, help="CPUs of the local runtime (default 2)")
    ap.add_argument("--threads-per-worker", type=int, help="Rust threads per actor (default: CPUs / workers)")
    ap.add_argument("--batch", type=int, default=64, help="frames per batch and shard (default 64)")
    ap.add_argument("--resolution", type=int, default=160, help="canonical-mesh resolution (default 160)")
    ap.add_argument("--iterations", type=int, default=150, help="fit steps per scan with --fit (default 150)")
    ap.add_argument("--fit-resolution", type=int, default=64, help="canonical-mesh resolution the fit deforms (default 64)")
    ap.add_argument("--model", help="a model folder (default: the bundled model)")
    ap.add_argument("--json", action="store_true", help="print the summary as JSON")
    a = ap.parse_args(argv)
    if a.workers < 1 or a.batch < 1:
        ap.error("--workers and --batch must be at least 1")

    import phrit

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    ids, hands, items = frame_table(a.input, a.fit)
    done = done_frames(out)
    todo = [i for i in range(len(ids)) if i not in done]
    m = phrit.Model(a.model)
    if not (out / "mesh.npz").exists():
        rest = phrit.preset("rest")
        r = m.pose(rest, resolution=a.resolution)
        l = m.pose(rest * np.array([-1, 1, 1], np.float32), hand="left", resolution=a.resolution)
        save_npz(out / "mesh.npz", faces_right=r.faces, faces_left=l.faces, uv=r.uv)
    summary = {"frames": len(ids), "skipped": len(ids) - len(todo), "done": 0, "workers": a.workers}
    if todo:
        cpus = a.num_cpus
        if a.address:
            ray.init(address=a.address, log_to_driver=False)
            cpus = int(ray.cluster_resources().get("CPU", a.workers))
        else:
            ray.init(num_cpus=a.num_cpus, include_dashboard=False, log_to_driver=False)
        threads = a.threads_per_worker or max(1, cpus // a.workers)
        key = "scan" if a.fit else "keypoints"
        rows = [{"index": i, "id": ids[i], "hand": hands[i], key: items[i]} for i in todo]
        ds = ray.data.from_items(rows, override_num_blocks=max(1, min(len(rows) // a.batch, 4 * a.workers)))
        ds = ds.map_batches(
            Worker,
            fn_constructor_kwargs=dict(out=str(out), resolution=a.resolution, fit=a.fit, iterations=a.iterations, fit_resolution=a.fit_resolution, model=a.model),
            batch_size=a.batch,
            batch_format="numpy",
            concurrency=a.workers,
            num_cpus=threads,
            runtime_env={"env_vars": {"RAYON_NUM_THREADS": str(threads)}},
        )
        t0 = time.perf_counter()
        n = sum(len(b["index"]) for b in ds.iter_batches(batch_size=None, batch_format="numpy"))
        wall = time.perf_counter() - t0
        ray.shutdown()
        summary.update(done=n, seconds=wall, frames_per_second=n / wall, threads_per_worker=threads)
    if a.json:
        print(json.dumps(summary))
    else:
        print(", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in summary.items()))
    return summary


if __name__ == "__main__":
    main()
