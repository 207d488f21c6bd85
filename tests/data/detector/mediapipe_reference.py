"""Reference landmarks from MediaPipe's own Python package, for phrit's detector parity test.

Runs `mediapipe.solutions.hands` (the palm detector and the full hand-landmark model shipped in
the wheel, static-image mode, at most two hands, detection and presence thresholds 0.5) on each
image given and writes one JSON file: per image its size and, per hand in MediaPipe's order, the
21 image landmarks in pixels (z in MediaPipe's units, scaled like x), the 21 world landmarks in
metres, MediaPipe's handedness label and score.

    pip install mediapipe==0.10.21
    python mediapipe_reference.py OUT.json IMAGE [IMAGE ...]
"""
import json
import os
import sys

import mediapipe as mp
import numpy as np
from PIL import Image, ImageOps


def main():
    out, paths = sys.argv[1], sys.argv[2:]
    result = {"mediapipe": mp.__version__, "model_complexity": 1, "images": []}
    with mp.solutions.hands.Hands(
        static_image_mode=True,
        max_num_hands=2,
        model_complexity=1,
        min_detection_confidence=0.5,
        min_tracking_confidence=0.5,
    ) as hands:
        for path in paths:
            rgb = np.asarray(ImageOps.exif_transpose(Image.open(path)).convert("RGB"))
            h, w = rgb.shape[:2]
            found = hands.process(rgb)
            entry = {"image": os.path.basename(path), "width": w, "height": h, "hands": []}
            for i, lms in enumerate(found.multi_hand_landmarks or []):
                cls = found.multi_handedness[i].classification[0]
                world = found.multi_hand_world_landmarks[i]
                entry["hands"].append(
                    {
                        "label": cls.label,
                        "score": cls.score,
                        "landmarks": [[p.x * w, p.y * h, p.z * w] for p in lms.landmark],
                        "world": [[p.x, p.y, p.z] for p in world.landmark],
                    }
                )
            result["images"].append(entry)
    with open(out, "w") as f:
        json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
