# Imports a `phrit animate` output in Blender (headless) and checks it: the frame count, and at
# one frame that the joints (skin, bvh) sit on phrit's keypoints or the surface (morph, pc2) on
# phrit's mesh, to 0.1 mm; and, so the check can fail, that the first frame's are elsewhere.
# Usage: blender -b --python .ci/blender-animation.py -- KIND FILE FRAMES FRAME REF [REF0 [CLIP_FPS]]
#   KIND   skin | morph | bvh | pc2 (pc2: FILE is the .pc2, its .obj beside it)
#   FRAMES the clip's frame count; FRAME the frame to check (from 0)
#   REF    skin, bvh: the cleaned clip (`phrit sequence clean`), a phrit sequence JSON;
#          morph, pc2: an OBJ of frame FRAME (`phrit pose --keypoints CLEAN --frame FRAME`)
#   REF0   morph, pc2: an OBJ of frame 0
import json
import sys

import bpy
import numpy

if not hasattr(numpy, "bool"):  # Debian's Blender 3.4 glTF importer uses np.bool.
    numpy.bool = bool
from mathutils import Vector
from mathutils.kdtree import KDTree

args = sys.argv[sys.argv.index("--") + 1 :]
kind, path, frames, frame, ref = args[0], args[1], int(args[2]), int(args[3]), args[4]
ref0 = args[5] if len(args) > 5 else None
TOL = 1e-4  # 0.1 mm
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene


def to_blender(p):
    """glTF, BVH and OBJ are Y-up; Blender's importers turn them Z-up: (x, y, z) -> (x, -z, y)."""
    return Vector((p[0], -p[2], p[1]))


def read_obj(p):
    return [to_blender([float(t) for t in line.split()[1:4]]) for line in open(p) if line.startswith("v ")]


def evaluated(obj):
    dg = bpy.context.evaluated_depsgraph_get()
    e = obj.evaluated_get(dg)
    m = e.to_mesh()
    pts = [obj.matrix_world @ v.co for v in m.vertices]
    e.to_mesh_clear()
    return pts


def farthest(a, b):
    """The largest distance from a point of `a` to the nearest point of `b`, both ways."""
    worst = 0.0
    for x, y in ((a, b), (b, a)):
        tree = KDTree(len(y))
        for i, p in enumerate(y):
            tree.insert(p, i)
        tree.balance()
        worst = max(worst, max(tree.find(p)[2] for p in x))
    return worst


def keypoints_at(clip, f):
    return [to_blender(p) for p in json.load(open(clip))["frames"][f]["keypoints"]]


def check_joints(heads, f_blender):
    """heads: name -> keypoint index; compares pose-bone heads with the clip's keypoints."""
    arm = [o for o in scene.objects if o.type == "ARMATURE"]
    assert len(arm) == 1, f"expected one armature, got {len(arm)}"
    arm = arm[0]
    want = keypoints_at(ref, frame)
    first = keypoints_at(ref, 0)
    scene.frame_set(f_blender)
    worst, moved = 0.0, 0.0
    for name, k in heads.items():
        pb = arm.pose.bones[name]
        head = arm.matrix_world @ pb.head
        worst = max(worst, (head - want[k]).length)
        moved = max(moved, (head - first[k]).length)
    print(f"blender {kind}: {len(heads)} joints at frame {frame}: max error {worst * 1e3:.4f} mm (frame 0 differs by {moved * 1e3:.1f} mm)")
    assert worst < TOL, f"a joint is {worst * 1e3:.4f} mm from phrit's keypoint"
    assert moved > 1e-3, "the checked frame does not differ from frame 0: the check proves nothing"


def check_surface(obj, f_blender):
    want, first = read_obj(ref), read_obj(ref0)
    scene.frame_set(f_blender)
    got = evaluated(obj)
    assert len(got) == len(want), f"{len(got)} vertices in Blender, {len(want)} in phrit's mesh"
    worst, moved = farthest(got, want), farthest(got, first)
    print(f"blender {kind}: {len(got)} vertices at frame {frame}: max error {worst * 1e3:.4f} mm (frame 0 differs by {moved * 1e3:.1f} mm)")
    assert worst < TOL, f"a vertex is {worst * 1e3:.4f} mm from phrit's surface"
    assert moved > 1e-3, "the checked frame does not differ from frame 0: the check proves nothing"


def action_frame_range():
    actions = list(bpy.data.actions)
    assert actions, "no animation imported"
    lo = min(a.frame_range[0] for a in actions)
    hi = max(a.frame_range[1] for a in actions)
    return lo, hi


if kind in ("skin", "morph"):
    bpy.ops.import_scene.gltf(filepath=path)
    lo, hi = action_frame_range()
    # The glTF importer keys time t at frame t * fps (the scene's fps, 24 unless set).
    fps = scene.render.fps / scene.render.fps_base
    print(f"blender {kind}: keys from frame {lo} to {hi} at {fps} fps")
    meshes = [o for o in scene.objects if o.type == "MESH"]
    assert len(meshes) == 1, f"expected one mesh, got {len(meshes)}"
    if kind == "morph":
        keys = meshes[0].data.shape_keys
        assert keys is not None, "no shape keys imported"
        assert len(keys.key_blocks) == frames, f"{len(keys.key_blocks)} shape keys (basis included), expected {frames}"
    # Frame f of the clip is at time f / CLIP_FPS (the clip's fps, 30 unless given).
    clip_fps = float(args[6]) if len(args) > 6 else 30.0
    span = (frames - 1) / clip_fps * fps
    assert abs((hi - lo) - span) < 1e-3, f"the animation spans {hi - lo} frames, expected {span}"
    f_blender = frame / clip_fps * fps
    f_int = int(round(f_blender))
    assert abs(f_blender - f_int) < 1e-4, "pick a frame that lands on a Blender frame"
    if kind == "skin":
        heads = {"wrist": 0}
        for f, finger in enumerate(["thumb", "index", "middle", "ring", "pinky"]):
            for level in range(1, 5):
                heads[f"{finger}{level}"] = 1 + 4 * f + level - 1
        check_joints(heads, f_int)
    else:
        check_surface(meshes[0], f_int)
elif kind == "bvh":
    # Debian's Blender 3.4 runs on Python 3.11, where the BVH importer's open(path, "rU") fails.
    import io_anim_bvh.import_bvh as import_bvh

    def open_without_u(file, mode="r", *a, **k):
        return open(file, mode.replace("U", ""), *a, **k)

    import_bvh.open = open_without_u
    bpy.ops.import_anim.bvh(filepath=path, update_scene_fps=True, update_scene_duration=True)
    lo, hi = action_frame_range()
    assert hi - lo + 1 == frames, f"keys on {hi - lo + 1} frames, expected {frames}"
    names = ["wrist"]
    for finger in ["thumb", "index", "middle", "ring", "pinky"]:
        names += [f"{finger}_{j}" for j in (["cmc", "mcp", "ip", "tip"] if finger == "thumb" else ["mcp", "pip", "dip", "tip"])]
    check_joints({n: k for k, n in enumerate(names)}, int(lo) + frame)
elif kind == "pc2":
    obj_path = path[: -len(".pc2")] + ".obj"
    bpy.ops.wm.obj_import(filepath=obj_path)
    meshes = [o for o in scene.objects if o.type == "MESH"]
    assert len(meshes) == 1, f"expected one mesh, got {len(meshes)}"
    obj = meshes[0]
    mod = obj.modifiers.new("cache", "MESH_CACHE")
    mod.cache_format = "PC2"
    mod.filepath = path
    # The OBJ importer keeps the file's coordinates in the mesh and turns the object Z-up, so
    # the cache (in the file's coordinates too) needs no axis change.
    import struct

    head = open(path, "rb").read(32)
    count = struct.unpack("<i", head[28:32])[0]
    assert count == frames, f"the cache holds {count} frames, expected {frames}"
    check_surface(obj, frame)
else:
    raise SystemExit(f"unknown kind {kind}")
print(f"blender animation OK ({kind})")
