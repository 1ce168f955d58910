"""Headless test of the Blender add-on (tests/cli/blender_addon_test.sh runs it):

    blender -b --factory-startup --python-exit-code 1 --python addon_test.py -- \
        ZIP BULGE_FOR_BAKE BULGE PROJECT WORK

Installs the add-on from its zip into the user scripts folder the environment names,
assigns bulges through its operators on the demo arm, bakes with the Bake operator, checks
the live drivers (one per bulge shape key, simple expressions, Python auto-run off), then
poses the driver bones by hand, with no action, and compares the evaluated mesh with
`bulge deform` of the same poses (the posed armature exported with the poses as keyed
frames), within 0.1 % of the largest bulge displacement."""

import math
import os
import subprocess
import sys

import bpy
from mathutils import Quaternion, Vector, kdtree

ZIP, BULGE_FOR_BAKE, BULGE, PROJECT, WORK = sys.argv[sys.argv.index("--") + 1:]


def check(condition, message):
    if not condition:
        raise AssertionError(message)


# --- the add-on, installed from the zip into the temporary user scripts folder ---------------
user_scripts = os.environ["BLENDER_USER_SCRIPTS"]
bpy.ops.preferences.addon_install(filepath=ZIP)
bpy.ops.preferences.addon_enable(module="bulgekit_blender")
import bulgekit_blender  # noqa: E402
from bulgekit_blender import live  # noqa: E402

check(os.path.realpath(bulgekit_blender.__file__).startswith(os.path.realpath(user_scripts)),
      "the add-on was loaded from %s, not from the zip installed into %s"
      % (bulgekit_blender.__file__, user_scripts))
prefs = bpy.context.preferences
check(not prefs.filepaths.use_scripts_auto_execute, "Auto Run Python Scripts is on")
prefs.addons["bulgekit_blender"].preferences.bulge_path = BULGE_FOR_BAKE

# --- the character: the demo arm, its bulge taken off, assigned again through the panel ----
for o in list(bpy.data.objects):  # the default cube, camera and light
    bpy.data.objects.remove(o)
bulgekit_blender.gltf_io.import_gltf(os.path.join(PROJECT, "wire", "arm.gltf"))
arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
bpy.context.view_layer.objects.active = arm
bpy.context.scene.bulgekit_project = PROJECT

ASSIGNMENTS = {  # bone: (code, factor, angle); wrist is driven by hand, which has no child
    "shoulder": (2, 0.75, 100.0),  # values a float32 operator property holds exactly
    "wrist": (5, 1.5, 60.0),
}


def on_bone(name):
    bone = arm.data.bones[name]
    arm.data.bones.active = bone
    return bpy.context.temp_override(object=arm, active_object=arm, active_bone=bone)


with on_bone("shoulder"):
    check(bpy.ops.bulgekit.unassign() == {"FINISHED"}, "unassign failed")
check("bulge_code" not in arm.data.bones["shoulder"], "unassign left bulge_code")
for name, (code, factor, angle) in ASSIGNMENTS.items():
    with on_bone(name):
        check(bpy.ops.bulgekit.assign(code=code, factor=factor, angle=angle) == {"FINISHED"},
              "assign failed on " + name)
    for holder in (arm.data.bones[name], arm.pose.bones[name]):
        check(holder["bulge_code"] == code and type(holder["bulge_code"]) is int, "bulge_code")
        check(holder["bulge_factor"] == factor and type(holder["bulge_factor"]) is float,
              "bulge_factor")
        check(holder["bulge_angle"] == angle, "bulge_angle")
        check(holder["bulge_mirror"] == 0, "bulge_mirror")
        check("bulge_driver" not in holder, "bulge_driver written though empty")

# --- Bake: export, bulge bake, import, live drivers -----------------------------------------
with bpy.context.temp_override(object=arm, active_object=arm):
    check(bpy.ops.bulgekit.bake(folder=WORK) == {"FINISHED"}, "the Bake operator failed")
baked_mesh = next(o for o in bpy.data.objects if o.type == "MESH" and live.RECORD in o.data
                  and o.visible_get())
rig = live._mesh_armature(baked_mesh)
check(rig is not arm and rig.visible_get() and not arm.visible_get(),
      "the bake's armature should replace the source")
record = live.read_record(baked_mesh.data)
check(len(record["targets"]) == len(ASSIGNMENTS), "one target per bulge: %r" % record)
keys = baked_mesh.data.shape_keys
drivers = {d.data_path: d for d in live.bulge_drivers(keys)}
whole_angle = 0
for target in record["targets"]:
    check(target["name"] in keys.key_blocks, "no shape key " + target["name"])
    path = 'key_blocks["%s"].value' % target["name"]
    check(path in drivers, "no driver on " + target["name"])
    driver = drivers[path].driver
    check(driver.is_simple_expression, "not a simple expression: " + driver.expression)
    check(driver.is_valid and not drivers[path].mute, "driver invalid or muted")
    whole_angle += target["axis"] is None
    print("driver of %s (axis %s): %s" % (target["name"], target["axis"], driver.expression))
check(whole_angle == 1, "the wrist bulge (driven by the childless hand) is whole-angle")
check(keys.animation_data.action is None, "the baked action is still assigned")
baked_action = bpy.data.actions.get(keys.get(live.BAKED_ACTION, ""))
check(baked_action is not None and baked_action.use_fake_user, "the baked action was not kept")

with bpy.context.temp_override(object=baked_mesh, active_object=baked_mesh):
    bpy.ops.bulgekit.set_mode(mode="BAKED")
    check(keys.animation_data.action == baked_action, "baked mode assigns the baked action")
    check(all(d.mute for d in live.bulge_drivers(keys)), "baked mode mutes the drivers")
    bpy.ops.bulgekit.set_mode(mode="LIVE")
check(keys.animation_data.action is None and not any(d.mute for d in live.bulge_drivers(keys)),
      "live mode")
check(not prefs.filepaths.use_scripts_auto_execute, "Auto Run Python Scripts is on")

# --- poses by hand, no action ---------------------------------------------------------------
rig.animation_data.action = None
for track in rig.animation_data.nla_tracks:
    track.mute = True
POSES = [  # bone: (axis, degrees); applied in the bone's local space
    {},  # the rest pose, to match vertices with bulge deform's output
    {"elbow": ((0, 0, 1), 35.0), "hand": ((1, 0, 0), 20.0)},
    {"shoulder": ((1, 0, 0), 50.0), "elbow": ((1, 0.3, 0.2), 70.0), "hand": ((0, 1, 1), 40.0)},
    {"shoulder": ((0, 1, 0), -30.0), "elbow": ((0.2, 1, 0.9), 135.0), "hand": ((1, 0, 1), 75.0)},
]
scene = bpy.context.scene
scene.render.fps = 1  # frame k is time k in the glTF
scene.frame_start = 0
scene.frame_end = len(POSES) - 1
action = bpy.data.actions.new("bulgekit_poses")
rig.animation_data.action = None


def apply_pose(pose):
    for bone in rig.pose.bones:
        bone.rotation_mode = "QUATERNION"
        axis, degrees = pose.get(bone.name, ((1, 0, 0), 0.0))
        bone.rotation_quaternion = Quaternion(Vector(axis).normalized(), math.radians(degrees))
        bone.location = (0, 0, 0)
        bone.scale = (1, 1, 1)


def evaluated_world():
    depsgraph = bpy.context.evaluated_depsgraph_get()
    depsgraph.update()
    evaluated = baked_mesh.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    world = evaluated.matrix_world
    # Blender is Z-up, glTF Y-up: Blender (x, y, z) is glTF (x, z, -y).
    points = [(p.x, p.z, -p.y) for p in (world @ v.co for v in mesh.vertices)]
    evaluated.to_mesh_clear()
    return points


blender_poses, displacement, values = [], 0.0, []
for index, pose in enumerate(POSES):
    apply_pose(pose)
    with_bulge = evaluated_world()
    values.append([round(keys.key_blocks[t["name"]].value, 4) for t in record["targets"]])
    for t in record["targets"]:
        keys.key_blocks[t["name"]].mute = True
    without = evaluated_world()
    for t in record["targets"]:
        keys.key_blocks[t["name"]].mute = False
    displacement = max([displacement] + [(Vector(a) - Vector(b)).length
                                         for a, b in zip(with_bulge, without)])
    blender_poses.append(with_bulge)
    # The same pose as a keyed frame, for bulge deform.
    rig.animation_data.action = action
    for bone in rig.pose.bones:
        bone.keyframe_insert("rotation_quaternion", frame=index)
        bone.keyframe_insert("location", frame=index)
        bone.keyframe_insert("scale", frame=index)
    rig.animation_data.action = None
print("shape key values per pose:", values)
check(all(0 < v[0] < 0.75 for v in values[1:3]), "the shoulder bulge is partial in poses 1, 2")
check(all(v == [0.0, 0.0] for v in values[:1]), "no bulge at rest")
check(displacement > 0.005, "the bulge barely moves the mesh: %g" % displacement)

rig.animation_data.action = action
for track in list(rig.animation_data.nla_tracks):
    rig.animation_data.nla_tracks.remove(track)
for other in list(bpy.data.actions):  # only the poses are exported (and the export is quick)
    if other != action:
        bpy.data.actions.remove(other)
posed = os.path.join(WORK, "posed.glb")
with bulgekit_blender.gltf_io.selection([rig, baked_mesh]):
    bpy.ops.export_scene.gltf(filepath=posed, export_format="GLB", use_selection=True,
                              export_extras=True, export_morph=False, export_animations=True,
                              export_force_sampling=True, export_frame_range=False)
frames = os.path.join(WORK, "pose_#.obj")
run = subprocess.run([BULGE, "deform", posed, "--project", PROJECT, "--animation",
                      "bulgekit_poses", "--time", "0", "--time", "1", "--time", "2",
                      "--time", "3", "-o", frames], capture_output=True, text=True)
check(run.returncode == 0, "bulge deform failed: " + run.stdout + run.stderr)


def read_obj(path):
    with open(path) as f:
        return [tuple(float(v) for v in line.split()[1:4]) for line in f
                if line.startswith("v ")]


reference = [read_obj(frames.replace("#", str(i))) for i in range(len(POSES))]
# Match vertices at rest: the exporter may split a vertex where its normals or UVs differ.
tree = kdtree.KDTree(len(blender_poses[0]))
for i, p in enumerate(blender_poses[0]):
    tree.insert(p, i)
tree.balance()
match = []
for p in reference[0]:
    _, i, distance = tree.find(p)
    check(distance < 1e-5, "a vertex of bulge deform's rest pose is %g from Blender's" % distance)
    match.append(i)
worst = 0.0
for k in range(1, len(POSES)):
    for p, i in zip(reference[k], match):
        worst = max(worst, (Vector(p) - Vector(blender_poses[k][i])).length)
print("largest difference from bulge deform: %.3g over a largest bulge displacement of %.4g "
      "(%.4f %%)" % (worst, displacement, 100 * worst / displacement))
check(worst <= 1e-3 * displacement, "Blender's live bulge differs from bulge deform by %.4f %% "
      "of the largest bulge displacement (at most 0.1 %%)" % (100 * worst / displacement))

# --- the importer's bone orientations: the drivers hold for each bone_heuristic -------------
# `bulge bake` of the demo arm as bulge demo wrote it (its joints are not oriented along the
# bone, so the heuristics disagree on the bones' Y axes), imported three ways, the elbow
# turned by the same armature-space rotation; the shoulder's bulge must be the deformer's A
# computed here from that rotation (factor 1, angle 90, the elbow's bone
# along +X).
from mathutils import Matrix  # noqa: E402

demo_bake = os.path.join(WORK, "demo_bulged.glb")
run = subprocess.run([BULGE_FOR_BAKE, "bake", os.path.join(PROJECT, "wire", "arm.gltf"),
                      "-o", demo_bake, "--project", PROJECT], capture_output=True, text=True)
check(run.returncode == 0, "bulge bake of the demo arm failed: " + run.stdout + run.stderr)
turn = Matrix.Rotation(math.radians(62.0), 4, Vector((0.3, 0.2, 1.0)).normalized())
bone_y_axes, amounts = [], []
for heuristic in ("BLENDER", "TEMPERANCE", "FORTUNE"):
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
    before = set(bpy.data.objects)
    with bulgekit_blender.gltf_io.numpy_bool_alias():
        bpy.ops.import_scene.gltf(filepath=demo_bake, bone_heuristic=heuristic)
    mesh_object = next(o for o in bpy.data.objects if o.type == "MESH" and o not in before)
    names = [n.get("name") for n in bulgekit_blender.gltf_io.read_gltf_json(demo_bake)["nodes"]]
    check(live.make_live(mesh_object, names) == 1, "one driver on the demo arm")
    demo_rig = live._mesh_armature(mesh_object)
    demo_rig.animation_data.action = None
    for track in demo_rig.animation_data.nla_tracks:
        track.mute = True
    for bone in demo_rig.pose.bones:  # the rest pose, whatever the animation left
        bone.matrix_basis = Matrix.Identity(4)
    elbow = demo_rig.pose.bones["elbow"]
    bpy.context.view_layer.update()
    head = elbow.matrix.translation.copy()
    elbow.matrix = Matrix.Translation(head) @ turn @ Matrix.Translation(-head) @ elbow.matrix
    bpy.context.evaluated_depsgraph_get().update()
    bone_y_axes.append(tuple(round(v, 3) for v in
                             demo_rig.data.bones["elbow"].matrix_local.to_3x3().col[1]))
    amounts.append(mesh_object.data.shape_keys.key_blocks["bulge_shoulder_2"].value)
along = Vector((1.0, 0.0, 0.0))  # the elbow's bone in the demo arm: glTF +X, Blender +X
bend = along.angle(turn.to_3x3() @ along)
expected = min(max(bend / math.radians(90.0), 0.0), 1.0)
print("bone_heuristic BLENDER, TEMPERANCE, FORTUNE: elbow Y axes %s, shoulder bulge %s, "
      "expected %.5f" % (bone_y_axes, [round(a, 5) for a in amounts], expected))
check(len(set(bone_y_axes)) > 1, "the heuristics should orient the bones differently")
check(all(abs(a - expected) < 1e-5 for a in amounts),
      "the live bulge depends on the importer's bone_heuristic: %s, expected %.5f"
      % (amounts, expected))
print("blender add-on test passed")
