"""Reference landmarks from MediaPipe's own Python package, for phrit's detector parity test.

Runs `mediapipe.solutions.hands` (the palm detector and the full hand-landmark model shipped in
the wheel, at most two hands, detection and presence thresholds 0.5) on each image given, in
static-image mode, or on a video's frames (decoded by ffmpeg to RGB) in its tracking mode, and
writes one JSON file: per image or frame its size and, per hand in MediaPipe's order, the 21
image landmarks in pixels (z in MediaPipe's units, scaled like x), the 21 world landmarks in
metres, MediaPipe's handedness label and score.

    pip install mediapipe==0.10.21
    python mediapipe_reference.py OUT.json IMAGE [IMAGE ...]
    python mediapipe_reference.py --video OUT.json VIDEO
"""
import json
import os
import subprocess
import sys

import mediapipe as mp
import numpy as np
from PIL import Image, ImageOps


def frames(video):
    """The video's frames as RGB arrays, through ffmpeg."""
    probe = subprocess.run(
        ["ffprobe", "-v", "error", "-select_streams", "v:0", "-show_entries",
         "stream=width,height", "-of", "json", video],
        check=True, capture_output=True, text=True,
    )
    s = json.loads(probe.stdout)["streams"][0]
    w, h = s["width"], s["height"]
    raw = subprocess.run(
        ["ffmpeg", "-v", "error", "-i", video, "-map", "0:v:0", "-f", "rawvideo",
         "-pix_fmt", "rgb24", "-"],
        check=True, capture_output=True,
    ).stdout
    n = len(raw) // (w * h * 3)
    return [np.frombuffer(raw, np.uint8, w * h * 3, i * w * h * 3).reshape(h, w, 3) for i in range(n)]


def main():
    video = sys.argv[1] == "--video"
    args = sys.argv[2:] if video else sys.argv[1:]
    out, paths = args[0], args[1:]
    key = "frames" if video else "images"
    result = {"mediapipe": mp.__version__, "model_complexity": 1, key: []}
    if video:
        items = [(os.path.basename(paths[0]), rgb) for rgb in frames(paths[0])]
    else:
        items = [
            (os.path.basename(p), np.asarray(ImageOps.exif_transpose(Image.open(p)).convert("RGB")))
            for p in paths
        ]
    with mp.solutions.hands.Hands(
        static_image_mode=not video,
        max_num_hands=2,
        model_complexity=1,
        min_detection_confidence=0.5,
        min_tracking_confidence=0.5,
    ) as hands:
        for name, rgb in items:
            h, w = rgb.shape[:2]
            found = hands.process(rgb)
            entry = {"image": name, "width": w, "height": h, "hands": []}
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
            result[key].append(entry)
    with open(out, "w") as f:
        json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
