#!/usr/bin/env python3
"""Turn a folder of videos into clips of fitted hands across a Ray cluster, with Ray Data.

    python ray_videos.py --input DIR --out DIR [--workers N] [--address ADDR] [--json]

Every video in --input (.mp4, .mov, .avi, .mkv, .webm) becomes a row of a Ray Dataset; each is
tracked as `phrit track VIDEO --out CLIP.json` does (`phrit.track`: the detector following
each hand, every frame fitted from the last, the clean-up into one skeleton per hand), and the
clip is written to `--out/<video name>.json` (phrit's sequence file, camera coordinates in
metres, the frame times), atomically. A video whose clip already exists is skipped
(resumable); one that fails is reported with its error and does not stop the others.

Needs Ray Data (`pip install './python[ray]'`) and ffmpeg (which decodes the videos). Without
--address it starts a local Ray runtime with --num-cpus CPUs; with it, it joins that cluster
(every node needs phrit and ffmpeg, and the folders on a shared filesystem).
"""

import argparse
import json
import sys
import time
from pathlib import Path

try:
    import ray
    import ray.data
except ImportError as e:
    sys.exit(f"ray_videos.py needs Ray Data ({e}): pip install './python[ray]' (or pip install 'ray[data]')")

VIDEO = {".mp4", ".mov", ".avi", ".mkv", ".webm"}


def track_one(row, out, options):
    """Tracks one video into `out/<stem>.json` (phrit writes it atomically); the row gains
    `frames`, `hands` and `error`."""
    import phrit

    src = Path(row["video"])
    try:
        clip = phrit.track(str(src), out=str(Path(out) / f"{src.stem}.json"), **options)
        row.update(frames=int(clip["frames"]), hands=",".join(sorted(clip["hands"])), error="")
    except Exception as e:  # one bad video does not stop the others
        row.update(frames=0, hands="", error=f"{type(e).__name__}: {e}")
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--input", required=True, help="a folder of videos")
    ap.add_argument("--out", required=True, help="where the clips go (created)")
    ap.add_argument("--workers", type=int, default=2, help="videos tracked at once")
    ap.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local runtime")
    ap.add_argument("--address", default=None, help="join this Ray cluster")
    ap.add_argument("--max-hands", type=int, default=2)
    ap.add_argument("--palm-interval", type=int, default=5)
    ap.add_argument("--frames", type=int, default=None, help="only the first N frames of each")
    ap.add_argument("--json", action="store_true", help="print a JSON summary last")
    a = ap.parse_args()

    inp, out = Path(a.input), Path(a.out)
    videos = sorted(p for p in inp.iterdir() if p.suffix.lower() in VIDEO) if inp.is_dir() else []
    if not videos:
        sys.exit(f"{inp}: no videos ({', '.join(sorted(VIDEO))})")
    out.mkdir(parents=True, exist_ok=True)
    todo = [str(v) for v in videos if not (out / f"{v.stem}.json").exists()]
    skipped = len(videos) - len(todo)
    start = time.time()
    rows = []
    if todo:
        if a.address:
            ray.init(address=a.address, ignore_reinit_error=True)
        else:
            ray.init(num_cpus=a.num_cpus, ignore_reinit_error=True, include_dashboard=False)
        options = dict(max_hands=a.max_hands, palm_interval=a.palm_interval, frames=a.frames)
        ds = ray.data.from_items([{"video": v} for v in todo], override_num_blocks=len(todo))
        ds = ds.map(track_one, fn_args=(str(out), options), concurrency=a.workers, num_cpus=1)
        rows = ds.take_all()
    failed = [r for r in rows if r["error"]]
    for r in failed:
        print(f"{r['video']}: {r['error']}", file=sys.stderr)
    summary = {
        "videos": len(videos),
        "done": len(rows) - len(failed),
        "failed": len(failed),
        "skipped": skipped,
        "frames": sum(r["frames"] for r in rows),
        "seconds": round(time.time() - start, 3),
    }
    if a.json:
        print(json.dumps(summary))
    else:
        print(f"{summary['done']} clips written to {out}, {skipped} skipped, {len(failed)} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
