"""Imports a kinanim .glb into Blender and prints what it made, as one JSON line:

    blender -b --factory-startup --python-exit-code 3 --python count_glb.py -- FILE.glb

    count_glb {"armatures": N, "materials": [names of the materials the meshes use], "fps": F}
"""

import json
import sys
import warnings

import numpy

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    if not hasattr(numpy, "bool"):
        numpy.bool = bool

import bpy  # noqa: E402

path = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
armatures = [o for o in bpy.data.objects if o.type == "ARMATURE"]
used = sorted({s.material.name for o in bpy.data.objects if o.type == "MESH" for s in o.material_slots if s.material})
print("count_glb " + json.dumps({"armatures": len(armatures), "materials": used}), flush=True)
