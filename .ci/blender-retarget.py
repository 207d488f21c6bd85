# Checks a `phrit retarget` result in Blender, independently of phrit's own reader: imports the
# character with its new animation, plays it, and at the first, middle and last frame measures
# each finger bone's direction (node origin to the next bone's, or to the map's tip node) in the
# palm frame, against the clip's bone direction in the clip's palm frame.
#
# Usage: blender -b --python blender-retarget.py -- OUT.glb CLIP.json MAP.json
# CLIP.json: a phrit sequence (the clip as retargeted: no clean-up); MAP.json: `--write-map`.
# Prints "OK retarget ..." and exits 0 when every direction is within 5 degrees (median 1).
import json
import math
import sys

import bpy
import numpy
from mathutils import Vector

# Debian's Blender 3.4 glTF importer still uses `np.bool`, which NumPy 1.24 removed.
if not hasattr(numpy, "bool"):
    numpy.bool = bool

out, clip_path, map_path = sys.argv[sys.argv.index("--") + 1 :][:3]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=out)
clip = json.load(open(clip_path))
bone_map = json.load(open(map_path))
frames = clip["frames"] if "frames" in clip else next(iter(clip["hands"].values()))
fps = clip.get("fps", 30)
scene = bpy.context.scene

actions = [a for a in bpy.data.actions if a.name.startswith("phrit retarget")]
if not actions:
    sys.exit(f"FAIL {out}: no 'phrit retarget' action after import (have {[a.name for a in bpy.data.actions]})")
# Blender's importer makes a file's first animation active (a character's own clips come
# first, phrit's is appended): play phrit's on every object it animates, its other tracks muted.
for ob in bpy.data.objects:
    ad = ob.animation_data
    if ad is None:
        continue
    own = [a for a in actions if a.name in ("phrit retarget", f"phrit retarget_{ob.name}")]
    if own:
        ad.action = own[0]
        for track in ad.nla_tracks:
            track.mute = True
start, end = actions[0].frame_range
if end <= start and len(frames) > 1:
    sys.exit(f"FAIL {out}: the action has no frame range ({start}..{end})")
def positions():
    """World position of every node by name: armature bones' heads and objects' origins."""
    out = {}
    for ob in bpy.data.objects:
        out.setdefault(ob.name, ob.matrix_world.translation.copy())
        if ob.type == "ARMATURE":
            for pb in ob.pose.bones:
                out[pb.name] = (ob.matrix_world @ pb.head).copy()
    return out


def palm(p, left):
    m = lambda v: Vector((-v.x, v.y, v.z)) if left else v
    w, i, mid = m(p[0]), m(p[1]), m(p[2])
    z = (mid - w).normalized()
    y = (mid - w).cross(i - w).normalized()
    x = y.cross(z)
    return lambda v: Vector((m(v).dot(x), m(v).dot(y), m(v).dot(z)))


FINGERS = ["thumb", "index", "middle", "ring", "pinky"]
angles = []
for side in ("right", "left"):
    entry = bone_map.get(side)
    hands = clip.get("hands")
    # The rig hands the clip drives: its own sides (a one-hand clip: its side).
    if entry is None or (side not in hands if hands else side != clip.get("hand", "right")):
        continue
    kp_frames = hands[side] if hands else frames
    for k in sorted({0, len(frames) // 2, len(frames) - 1}):
        t = k / fps
        total = (len(frames) - 1) / fps
        f = start + (end - start) * (t / total if total > 0 else 0)
        scene.frame_set(int(math.floor(f)), subframe=f - math.floor(f))
        bpy.context.view_layer.update()
        pos = positions()
        left = side == "left"
        q = [Vector(v) for v in kp_frames[k]["keypoints"]]
        rig_pts = [pos[entry["wrist"]], pos[entry["index"][0]], pos[entry["middle"][0]]]
        clip_pts = [q[0], q[5], q[9]]
        to_rig, to_clip = palm(rig_pts, left), palm(clip_pts, left)
        for fi, name in enumerate(FINGERS):
            chain = entry[name]
            for level in range(3):
                a = chain[level]
                b = chain[level + 1] if level + 1 < len(chain) else None
                if b is None or a not in pos or b not in pos:
                    continue
                dr = to_rig(pos[b] - pos[a]).normalized()
                ja, jb = 1 + 4 * fi + level, 2 + 4 * fi + level
                dc = to_clip(q[jb] - q[ja]).normalized()
                angles.append(math.degrees(dr.angle(dc)))

if not angles:
    sys.exit(f"FAIL {out}: no bone could be measured")
angles.sort()
median, worst = angles[len(angles) // 2], angles[-1]
print(f"blender {bpy.app.version_string}: {out}: {len(angles)} bone directions, median {median:.2f} deg, worst {worst:.2f} deg")
if median > 1.0 or worst > 5.0:
    sys.exit(f"FAIL {out}: bone directions off the clip's (median {median:.2f}, worst {worst:.2f} deg)")
print(f"OK retarget {out}")
