"""The parity table of docs/seeing.md: `phrit detect`'s JSON of the photos (or of the video)
against MediaPipe's reference, as a markdown table. Distances are scaled to a 640 px image;
MediaPipe's handedness labels assume a mirrored image, so its "Left" is phrit's right.

    phrit detect tests/data/detector --out all.json
    python3 tests/data/detector/compare.py tests/data/detector/reference.json all.json
    phrit detect tests/data/detector/pan.mp4 --out pan.json
    python3 tests/data/detector/compare.py tests/data/detector/reference_video.json pan.json
"""
import json
import math
import statistics
import sys


def rows(ref, ours):
    """Per image or frame: (name, size, hands, found, same side, px distances, mm distances)."""
    key = "frames" if "frames" in ref else "images"
    theirs = ref[key]
    if key == "images":
        by_name = {e["image"]: e for e in ours["images"]}
        mine = [by_name[e["image"]] for e in theirs]
    else:
        mine = ours["frames"]
    for i, (t, o) in enumerate(zip(theirs, mine)):
        scale = 640 / max(t["width"], t["height"])
        px, mm, same = [], [], True
        for h in t["hands"]:
            # The hand of ours whose wrist is nearest.
            mh = min(o["hands"], key=lambda x: math.dist(x["keypoints"][0], h["landmarks"][0][:2]))
            same &= mh["hand"] == ("right" if h["label"] == "Left" else "left")
            px += [math.dist(a[:2], b) * scale for a, b in zip(h["landmarks"], mh["keypoints"])]
            mm += [math.dist(a, b) * 1000 for a, b in zip(h["world"], mh["world"])]
        name = t["image"].split("-")[0] if key == "images" else f"frame {i}"
        yield name, (t["width"], t["height"]), len(t["hands"]), len(o["hands"]), same, px, mm


def main():
    ref, ours = (json.load(open(p)) for p in sys.argv[1:3])
    print("| image | size | hands (MediaPipe) | hands (phrit) | same handedness | median px | worst px | world median mm |")
    print("|---|---|---|---|---|---|---|---|")
    all_px, all_mm, n_ref, n_ours = [], [], 0, 0
    for name, (w, h), n, m, same, px, mm in rows(ref, ours):
        n_ref, n_ours = n_ref + n, n_ours + m
        all_px += px
        all_mm += mm
        if px:
            print(f"| `{name}` | {w}×{h} | {n} | {m} | {'yes' if same else 'NO'} | "
                  f"{statistics.median(px):.2f} | {max(px):.2f} | {statistics.median(mm):.2f} |")
        else:
            print(f"| `{name}` | {w}×{h} | {n} | {m} | — | — | — | — |")
    print(f"| all | | {n_ref} | {n_ours} | | **{statistics.median(all_px):.2f}** | "
          f"{max(all_px):.2f} | {statistics.median(all_mm):.2f} |")


if __name__ == "__main__":
    main()
