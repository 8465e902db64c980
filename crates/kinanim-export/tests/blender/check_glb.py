"""Imports a kinanim .glb into Blender and compares bones and objects with expected positions.

    blender -b --factory-startup --python-exit-code 3 --python check_glb.py -- FILE.glb EXPECTED.json

EXPECTED.json (written by the Rust test, glTF coordinates: metres, Y up):
    {"fps": 30.0, "frames": N, "tolerance_m": 0.001,
     "bones": {"hip": [[x, y, z] per frame], ...},        # bone heads (the last: the end joint)
     "objects": {"ball": [[x, y, z] per frame], ...}}     # object origins

Blender's importer turns glTF's Y up into Z up: glTF (x, y, z) is Blender (x, -z, y). It puts a
key at time t on frame t * scene fps, so with the scene at the trial's rate sample i (t = i / rate)
lands on frame i: the first sample on frame 0, not on Blender's default start frame 1.

Prints one line per check and the maximum error, prefixed `check_glb`; exits with code 3 on any
failure.
"""

import json
import sys
import warnings

# Blender 3.4's glTF importer (mesh import) uses numpy.bool, an alias numpy 1.24 removed (numpy 2
# brought the name back): restore it when missing.
import numpy

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    if not hasattr(numpy, "bool"):
        numpy.bool = bool

import bpy  # noqa: E402
from mathutils import Vector  # noqa: E402


def fail(message):
    print(f"check_glb FAIL: {message}", flush=True)
    sys.exit(3)


def to_blender(p):
    return Vector((p[0], -p[2], p[1]))


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) != 2:
        fail("usage: ... -- FILE.glb EXPECTED.json")
    glb_path, expected_path = argv
    with open(expected_path) as f:
        expected = json.load(f)
    fps = expected["fps"]
    frames = expected["frames"]
    tolerance = expected.get("tolerance_m", 1e-3)

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    if abs(fps - round(fps)) > 1e-9:
        fail(f"the importer keys frames at t * scene.render.fps (an integer); {fps} Hz is not")
    scene.render.fps = int(round(fps))
    scene.render.fps_base = 1.0

    result = bpy.ops.import_scene.gltf(filepath=glb_path)
    if "FINISHED" not in result:
        fail(f"import returned {result}")

    armatures = [o for o in scene.objects if o.type == "ARMATURE"]
    if len(armatures) != 1:
        fail(f"expected one armature, found {[o.name for o in armatures]}")
    arm = armatures[0]
    action = arm.animation_data.action if arm.animation_data else None
    if action is None:
        fail("the armature has no action")
    first_key, last_key = action.frame_range
    print(f"check_glb action {action.name!r}: keys on frames {first_key:g}..{last_key:g} "
          f"({frames} samples at {fps:g} Hz)", flush=True)
    if abs(first_key) > 1e-3 or abs(last_key - (frames - 1)) > 1e-3:
        fail(f"keys on frames {first_key}..{last_key}, expected 0..{frames - 1}")

    bone_names = list(expected["bones"])
    missing = [b for b in bone_names if b not in arm.pose.bones]
    if missing:
        fail(f"bones {missing} missing; the armature has {[b.name for b in arm.pose.bones]}")
    objects = {}
    for name in expected["objects"]:
        matches = [o for o in scene.objects if o.name == name]
        if not matches:
            fail(f"object {name!r} missing; objects: {sorted(o.name for o in scene.objects)}")
        objects[name] = matches[0]
    if not any("ball" in name for name in objects):
        fail("no ball object checked")

    worst = {}
    for i in range(frames):
        scene.frame_set(i)
        for name in bone_names:
            head = arm.matrix_world @ arm.pose.bones[name].head
            err = (head - to_blender(expected["bones"][name][i])).length
            worst[name] = max(worst.get(name, 0.0), err)
        for name, obj in objects.items():
            err = (obj.matrix_world.translation - to_blender(expected["objects"][name][i])).length
            worst[name] = max(worst.get(name, 0.0), err)

    for name, err in worst.items():
        print(f"check_glb {name}: max error {err * 1000:.4f} mm", flush=True)
    overall = max(worst.values())
    print(f"check_glb max error {overall * 1000:.4f} mm over {frames} frames "
          f"({len(bone_names)} bones, {len(objects)} objects)", flush=True)
    bad = [name for name, err in worst.items() if err > tolerance]
    if bad:
        fail(f"beyond {tolerance * 1000:g} mm: {bad}")
    print("check_glb OK", flush=True)


try:
    main()
except SystemExit:
    raise
except Exception as e:  # any failure is a test failure, with exit code 3
    import traceback

    traceback.print_exc()
    fail(f"{type(e).__name__}: {e}")
