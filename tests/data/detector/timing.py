"""phrit's detector against MediaPipe's Python package on the same photos, in one process,
interleaved (static-image mode, two hands, the full models): the median time per photo and the
mean per hand. Needs both packages in one interpreter:

    pip install mediapipe==0.10.21 ./python
    python tests/data/detector/timing.py
"""
import glob
import os
import statistics
import time

import mediapipe as mp

import phrit


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    images = [phrit.read_image(p) for p in sorted(glob.glob(os.path.join(here, "*.jpg")))]
    hands = mp.solutions.hands.Hands(static_image_mode=True, max_num_hands=2, model_complexity=1)
    for im in images:  # warm-up: the networks load, the caches fill
        phrit.detect(im)
        hands.process(im)
    ours, theirs, reps = [], [], 5
    for _ in range(reps):
        for im in images:
            t = time.perf_counter()
            phrit.detect(im)
            ours.append(time.perf_counter() - t)
            t = time.perf_counter()
            hands.process(im)
            theirs.append(time.perf_counter() - t)
    n = sum(len(phrit.detect(im)) for im in images)
    mo, mt = statistics.median(ours) * 1e3, statistics.median(theirs) * 1e3
    print(f"{len(images)} photos, {n} hands, {reps} rounds, {phrit.threads()} threads")
    print(f"per photo (median): phrit {mo:.1f} ms, MediaPipe {mt:.1f} ms, ratio {mo / mt:.2f}")
    print(f"per hand (mean): phrit {sum(ours) / reps / n * 1e3:.1f} ms, "
          f"MediaPipe {sum(theirs) / reps / n * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
