"""Blender imports a kinanim BVH; every frame, the joints' world positions must match the
expected forward kinematics. Run: blender -b --factory-startup --python-exit-code 3 --python
check_bvh.py -- FILE.bvh EXPECTED.json. Exits 3 on a mismatch or an import failure."""
import builtins
import json
import sys

argv = sys.argv[sys.argv.index("--") + 1:]
bvh_path, expected_path = argv[0], argv[1]

# Blender 3.4's BVH importer opens files with mode 'rU', which Python 3.11 no longer accepts.
_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    if isinstance(mode, str) and "U" in mode:
        mode = mode.replace("U", "")
    return _open(file, mode, *args, **kwargs)


builtins.open = _open_without_u

import bpy  # noqa: E402

with _open(expected_path) as f:
    expected = json.load(f)

scene = bpy.context.scene
scene.render.fps = int(round(expected["fps"]))
scene.render.fps_base = scene.render.fps / expected["fps"]
result = bpy.ops.import_anim.bvh(
    filepath=bvh_path,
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
names = expected["joints"]  # root … last joint with channels, then the end marker
worst = 0.0
for i, frame in enumerate(expected["positions"]):
    scene.frame_set(i + 1)
    got = []
    for name in names[:-1]:
        got.append(armature.matrix_world @ armature.pose.bones[name].head)
    got.append(armature.matrix_world @ armature.pose.bones[names[-2]].tail)
    for g, want in zip(got, frame):
        # Blender is Z up: the importer maps BVH (x, y, z) to (x, -z, y).
        ours = (g.x, g.z, -g.y)
        err = max(abs(a - b) for a, b in zip(ours, want))
        worst = max(worst, err)
print(f"kinanim-check: {len(expected['positions'])} frames, {len(names)} joints, worst error {worst * 1000:.6f} mm")
if worst > expected["tolerance_m"]:
    print("kinanim-check: FAILED")
    sys.exit(3)
