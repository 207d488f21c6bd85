#!/usr/bin/env bash
# Makes assets/detector/*.tflite from MediaPipe's own .tflite files, once, at development time:
# float32 copies that tract-tflite reads (to_float32.py: the float16 weights widened, PRELU and
# the global MEAN written as operators tract-tflite runs right; each file checked against
# TensorFlow Lite's interpreter on the original). Needs Python 3.11 and the package index; the
# result is committed, so neither phrit's build nor its users run this.
#
#   bash assets/detector/convert.sh
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install -q "tensorflow-cpu==2.15.1" "numpy==1.26.4"
"$work/venv/bin/pip" download -q --no-deps "mediapipe==0.10.21" --python-version 3.11 \
  --platform manylinux_2_28_x86_64 --only-binary=:all: -d "$work"
cd "$work"
python3 -m zipfile -e mediapipe-0.10.21-*.whl wheel >/dev/null
sha256sum -c - <<'SUMS'
1b14e9422c6ad006cde6581a46c8b90dd573c07ab7f3934b5589e7cea3f89a54  wheel/mediapipe/modules/palm_detection/palm_detection_full.tflite
11c272b891e1a99ab034208e23937a8008388cf11ed2a9d776ed3d01d0ba00e3  wheel/mediapipe/modules/hand_landmark/hand_landmark_full.tflite
SUMS
for m in palm_detection/palm_detection_full hand_landmark/hand_landmark_full; do
  "$work/venv/bin/python" "$here/to_float32.py" "wheel/mediapipe/modules/$m.tflite" \
    "$here/$(basename "$m").tflite"
done
cp wheel/mediapipe-0.10.21.dist-info/LICENSE "$here/LICENSE"
sha256sum "$here"/*.tflite
