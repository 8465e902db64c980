"""Blender imports a BVH file and prints every bone's head (world, in the file's own axes and
units) at the frames asked, as one JSON line:

    blender -b --factory-startup --python-exit-code 3 --python bvh_heads.py -- FILE.bvh 0,22,100

    bvh_heads {"0": {"Hips": [x, y, z], ...}, "22": {...}}
"""
import builtins
import json
import sys

argv = sys.argv[sys.argv.index("--") + 1:]
path, frames = argv[0], [int(f) for f in argv[1].split(",")]

# Blender 3.4's BVH importer opens files with mode 'rU', which Python 3.11 no longer accepts.
_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    if isinstance(mode, str) and "U" in mode:
        mode = mode.replace("U", "")
    return _open(file, mode, *args, **kwargs)


builtins.open = _open_without_u

import bpy  # noqa: E402

bpy.ops.wm.read_factory_settings(use_empty=True)
result = bpy.ops.import_anim.bvh(
    filepath=path,
    global_scale=1.0,
    frame_start=1,
    use_fps_scale=False,
    update_scene_fps=False,
    update_scene_duration=True,
    rotate_mode="NATIVE",
    axis_forward="-Z",
    axis_up="Y",
)
if result != {"FINISHED"}:
    raise SystemExit(f"import failed: {result}")
armature = [o for o in bpy.data.objects if o.type == "ARMATURE"][0]
out = {}
for f in frames:
    bpy.context.scene.frame_set(f + 1)
    heads = {}
    for b in armature.pose.bones:
        g = armature.matrix_world @ b.head
        # Blender is Z up: the importer maps BVH (x, y, z) to (x, -z, y).
        heads[b.name] = [g.x, g.z, -g.y]
    out[str(f)] = heads
print("bvh_heads " + json.dumps(out), flush=True)
