# Imports a skinned phrit GLB in Blender (headless), checks the mesh and armature, bends the
# index finger through the armature and checks that the index tip moves while the pinky stays.
# Usage: blender -b --python .ci/blender-import.py -- hand.glb
import sys

import bpy
import numpy

# Debian's Blender 3.4 glTF importer still uses `np.bool`, which NumPy 1.24 removed.
if not hasattr(numpy, "bool"):
    numpy.bool = bool
from mathutils import Quaternion

path = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
meshes = [o for o in bpy.context.scene.objects if o.type == "MESH"]
arms = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
assert len(meshes) == 1, f"expected one mesh, got {len(meshes)}"
assert len(arms) == 1, f"expected one armature, got {len(arms)}"
mesh, arm = meshes[0], arms[0]
bones = {b.name for b in arm.data.bones}
assert len(bones) == 21, f"expected 21 bones, got {len(bones)}"
for name in ["wrist", "index1", "index3", "pinky4"]:
    assert name in bones, f"missing bone {name}"
groups = {g.name for g in mesh.vertex_groups}
assert "index1" in groups, "no vertex group for index1"


def evaluated():
    dg = bpy.context.evaluated_depsgraph_get()
    m = mesh.evaluated_get(dg).to_mesh()
    pts = [mesh.matrix_world @ v.co for v in m.vertices]
    mesh.evaluated_get(dg).to_mesh_clear()
    return pts


before = evaluated()
pb = arm.pose.bones["index1"]
pb.rotation_mode = "QUATERNION"
pb.rotation_quaternion = Quaternion((1, 0, 0), 0.8) @ pb.rotation_quaternion
bpy.context.view_layer.update()
after = evaluated()
idx_group = mesh.vertex_groups["index3"].index
pinky_group = mesh.vertex_groups["pinky3"].index


def moved(group):
    best = 0.0
    for v, a, b in zip(mesh.data.vertices, before, after):
        if any(g.group == group and g.weight > 0.99 for g in v.groups):
            best = max(best, (a - b).length)
    return best


im, pm = moved(idx_group), moved(pinky_group)
print(f"blender: {len(mesh.data.vertices)} vertices, {len(bones)} bones; index tip moved {im*1000:.1f} mm, pinky {pm*1000:.3f} mm")
assert im > 0.01, "bending index1 must move the index tip"
assert pm < 1e-5, "bending index1 must not move the pinky"
print("blender import OK")
