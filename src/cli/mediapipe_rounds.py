"""`phrit bench --detector DIR --mediapipe PYTHON` runs this in PYTHON (with mediapipe 0.10.x
installed): MediaPipe's hand solution (static-image mode, two hands, the full models) on the
photos named on the command line, one timed round each time phrit writes "round" to its
standard input; a round's answer is one JSON line of milliseconds per photo and hands found."""
import json
import sys
import time

import mediapipe as mp
import numpy as np
from PIL import Image, ImageOps


def main():
    images = [np.asarray(ImageOps.exif_transpose(Image.open(p)).convert("RGB")) for p in sys.argv[1:]]
    hands = mp.solutions.hands.Hands(static_image_mode=True, max_num_hands=2, model_complexity=1)
    for im in images:  # warm-up
        hands.process(im)
    print(json.dumps({"ready": mp.__version__}), flush=True)
    for line in sys.stdin:
        if line.strip() != "round":
            break
        ms, found = [], 0
        for im in images:
            t = time.perf_counter()
            r = hands.process(im)
            ms.append((time.perf_counter() - t) * 1e3)
            found += len(r.multi_hand_landmarks or [])
        print(json.dumps({"ms": ms, "hands": found}), flush=True)


if __name__ == "__main__":
    main()
