#!/usr/bin/env python3
"""Writes truth.json, phrit's photo set with 3D truth, from InterHand2.6M's released files.

Standard library only. Reads, beside this script, `test_interhand2.6m_data.json` (the images),
`test_interhand2.6m_camera.json` (each camera's position, rotation, focal length and
principal point) and `../formats/interhand2.6m_joint_3d.json` (the joints in the capture's
world frame, mm), as open-mmlab/mmpose commits them. Writes, per image, its pinhole camera
and each hand whose 21 joints are all valid, in camera coordinates (OpenCV axes: x right,
y down, z forward; metres), in MediaPipe's keypoint order.

    python3 tests/data/photos3d/make_truth.py   # rewrites tests/data/photos3d/truth.json
"""

import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))

# InterHand2.6M's order per hand: thumb tip..CMC (0-3), index tip..MCP (4-7), middle, ring,
# pinky (16-19), wrist (20); MediaPipe's: wrist, then each finger from its base to its tip.
MEDIAPIPE_FROM_INTERHAND = [20] + [
    base + 3 - k for base in (0, 4, 8, 12, 16) for k in range(4)
]


def load(name):
    with open(os.path.join(HERE, name), encoding="utf-8") as f:
        return json.load(f)


def main():
    data = load("test_interhand2.6m_data.json")
    cameras = load("test_interhand2.6m_camera.json")
    joints = load(os.path.join("..", "formats", "interhand2.6m_joint_3d.json"))
    images = []
    for im in sorted(data["images"], key=lambda i: i["file_name"]):
        capture, cam, frame = str(im["capture"]), im["camera"], str(im["frame_idx"])
        c = cameras[capture]
        rot, pos = c["camrot"][cam], c["campos"][cam]
        (fx, fy), (cx, cy) = c["focal"][cam], c["princpt"][cam]
        j = joints[capture][frame]
        valid = [bool(v[0]) if isinstance(v, list) else bool(v) for v in j["joint_valid"]]
        hands = []
        for side, offset in (("right", 0), ("left", 21)):
            ids = [offset + k for k in MEDIAPIPE_FROM_INTERHAND]
            if not all(valid[i] for i in ids):
                continue
            points = []
            for i in ids:
                d = [j["world_coord"][i][a] - pos[a] for a in range(3)]
                # Camera coordinates: R (X - C), in metres.
                points.append(
                    [round(sum(rot[r][a] * d[a] for a in range(3)) / 1000.0, 6) for r in range(3)]
                )
            hands.append({"hand": side, "keypoints": points})
        images.append(
            {
                "image": im["file_name"],
                "source": f"InterHand2.6M capture {capture}, {im['seq_name']}, camera {cam}, frame {frame}",
                "camera": {"fx": fx, "fy": fy, "cx": cx, "cy": cy,
                           "width": im["width"], "height": im["height"]},
                "hands": hands,
            }
        )
    out = {
        "description": "real photos with 3D hand keypoints in camera coordinates (m, OpenCV axes, mediapipe order)",
        "images": images,
    }
    path = os.path.join(HERE, "truth.json")
    with open(path + ".tmp", "w", encoding="utf-8") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    os.replace(path + ".tmp", path)
    print(f"wrote {path}: {len(images)} images, {sum(len(i['hands']) for i in images)} hands")


if __name__ == "__main__":
    main()
