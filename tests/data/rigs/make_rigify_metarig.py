# Writes Blender Rigify's human metarig as a GLB with Blender's own glTF exporter.
# Usage: blender -b --factory-startup --python make_rigify_metarig.py -- OUT.glb
# (made tests/data/rigs/rigify_human_metarig.glb with Blender 3.4.1; CI re-makes it).
import sys

import addon_utils
import bpy

for o in list(bpy.data.objects):
    bpy.data.objects.remove(o)
addon_utils.enable("rigify", default_set=True)
bpy.ops.object.armature_human_metarig_add()
bpy.ops.export_scene.gltf(filepath=sys.argv[-1], export_format="GLB")
