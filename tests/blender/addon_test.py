"""Headless test of the Blender add-on (tests/cli/blender_addon_test.sh runs it):

    blender -b --factory-startup --python-exit-code 1 --python addon_test.py -- \
        ZIP BULGE WORK ARM_PROJECT [BCN_PROJECT]

Installs the add-on from its zip into the user scripts folder the environment names. For
each character (the demo arm of `bulge demo`; BCN_Epileptic of assimp-testmodels when its
project is given): assigns bulges through the add-on's operators, bakes with the Bake
operator, checks the live drivers (one per bulge shape key, simple expressions, Python
auto-run off), then poses the bones by hand, with no action, and compares every evaluated
mesh with `bulge deform` of the same poses (the posed armature exported with the poses as
keyed frames), within 0.1 % of the largest bulge displacement. Last, the drivers are checked
under each bone orientation the glTF importer offers (bone_heuristic)."""

import math
import os
import subprocess
import sys

import bpy
from mathutils import Matrix, Quaternion, Vector, kdtree

ARGS = sys.argv[sys.argv.index("--") + 1:]
ZIP, BULGE, WORK, ARM_PROJECT = ARGS[:4]
BCN_PROJECT = ARGS[4] if len(ARGS) > 4 else None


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
prefs.addons["bulgekit_blender"].preferences.bulge_path = BULGE


def clear_scene():
    for o in list(bpy.data.objects):  # the default cube, camera and light, or a character
        bpy.data.objects.remove(o)
    for a in list(bpy.data.actions):
        bpy.data.actions.remove(a)


def on_bone(arm, name):
    bone = arm.data.bones[name]
    arm.data.bones.active = bone
    return bpy.context.temp_override(object=arm, active_object=arm, active_bone=bone)


def evaluated_world(objects):
    """Every vertex of the objects, evaluated, in world space, in glTF's axes: Blender is
    Z-up, glTF Y-up, so Blender (x, y, z) is glTF (x, z, -y)."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    depsgraph.update()
    points = []
    for o in objects:
        evaluated = o.evaluated_get(depsgraph)
        mesh = evaluated.to_mesh()
        world = evaluated.matrix_world
        points += [(p.x, p.z, -p.y) for p in (world @ v.co for v in mesh.vertices)]
        evaluated.to_mesh_clear()
    return points


def read_obj(path):
    with open(path) as f:
        return [tuple(float(v) for v in line.split()[1:4]) for line in f
                if line.startswith("v ")]


def run_character(name, project, scene_path, assignments, poses):
    """Assign, bake, check the drivers, pose and compare with bulge deform. Returns the
    baked meshes' shape key values per pose, in record order."""
    clear_scene()
    bulgekit_blender.gltf_io.import_gltf(scene_path)
    arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    bpy.context.view_layer.objects.active = arm
    bpy.context.scene.bulgekit_project = project

    for bone_name in [b.name for b in arm.data.bones if "bulge_code" in b]:
        with on_bone(arm, bone_name):
            check(bpy.ops.bulgekit.unassign() == {"FINISHED"}, "unassign failed")
        check("bulge_code" not in arm.data.bones[bone_name], "unassign left bulge_code")
    for bone_name, (code, factor, angle, mirror) in assignments.items():
        with on_bone(arm, bone_name):
            check(bpy.ops.bulgekit.assign(code=code, factor=factor, angle=angle,
                                          mirror=mirror) == {"FINISHED"},
                  "assign failed on " + bone_name)
        for holder in (arm.data.bones[bone_name], arm.pose.bones[bone_name]):
            check(holder["bulge_code"] == code and type(holder["bulge_code"]) is int,
                  "bulge_code")
            check(holder["bulge_factor"] == factor and type(holder["bulge_factor"]) is float,
                  "bulge_factor")
            check(holder["bulge_angle"] == angle, "bulge_angle")
            check(holder["bulge_mirror"] == int(mirror), "bulge_mirror")
            check("bulge_driver" not in holder, "bulge_driver written though empty")

    # Bake: export, bulge bake, import, live drivers.
    folder = os.path.join(WORK, name)
    with bpy.context.temp_override(object=arm, active_object=arm):
        check(bpy.ops.bulgekit.bake(folder=folder) == {"FINISHED"}, "the Bake operator failed")
    baked = [o for o in bpy.data.objects if o.type == "MESH" and live.RECORD in o.data
             and o.visible_get()]
    check(baked, "no baked mesh with a bulgekit record")
    rig = live._mesh_armature(baked[0])
    check(rig is not arm and rig.visible_get() and not arm.visible_get(),
          "the bake's armature should replace the source")
    everything = [o for o in bpy.data.objects if o.type == "MESH" and o.visible_get()]
    targets = []  # (mesh object, record target)
    for o in baked:
        record = live.read_record(o.data)
        keys = o.data.shape_keys
        drivers = {d.data_path: d for d in live.bulge_drivers(keys)}
        for target in record["targets"]:
            check(target["name"] in keys.key_blocks, "no shape key " + target["name"])
            path = 'key_blocks["%s"].value' % target["name"]
            check(path in drivers, "no driver on " + target["name"])
            driver = drivers[path].driver
            check(driver.is_simple_expression, "not a simple expression: " + driver.expression)
            check(driver.is_valid and not drivers[path].mute, "driver invalid or muted")
            print("%s: driver of %s (axis %s): %s" % (name, target["name"], target["axis"],
                                                     driver.expression))
            targets.append((o, target))
        check(keys.animation_data.action is None, "the baked action is still assigned")
        baked_action = bpy.data.actions.get(keys.get(live.BAKED_ACTION, ""))
        check(baked_action is not None and baked_action.use_fake_user,
              "the baked action was not kept")
        with bpy.context.temp_override(object=o, active_object=o):
            bpy.ops.bulgekit.set_mode(mode="BAKED")
            check(keys.animation_data.action == baked_action,
                  "baked mode assigns the baked action")
            check(all(d.mute for d in live.bulge_drivers(keys)), "baked mode mutes the drivers")
            bpy.ops.bulgekit.set_mode(mode="LIVE")
        check(keys.animation_data.action is None
              and not any(d.mute for d in live.bulge_drivers(keys)), "live mode")
    bulged_joints = {t["joint"] for _, t in targets}
    check(len(bulged_joints) == len(assignments),
          "a target per bulged joint: %d joints for %d bulges" % (len(bulged_joints),
                                                                 len(assignments)))
    check(not prefs.filepaths.use_scripts_auto_execute, "Auto Run Python Scripts is on")

    # Poses by hand, no action: the rig's action unassigned and its NLA muted.
    rig.animation_data.action = None
    for track in rig.animation_data.nla_tracks:
        track.mute = True
    scene = bpy.context.scene
    scene.render.fps = 1  # frame k is time k in the glTF
    scene.frame_start = 0
    scene.frame_end = len(poses) - 1
    action = bpy.data.actions.new("bulgekit_poses")
    blender_poses, displacement, values = [], 0.0, []
    for index, pose in enumerate(poses):
        for bone in rig.pose.bones:
            bone.rotation_mode = "QUATERNION"
            axis, degrees = pose.get(bone.name, ((1, 0, 0), 0.0))
            bone.rotation_quaternion = Quaternion(Vector(axis).normalized(),
                                                  math.radians(degrees))
            bone.location = (0, 0, 0)
            bone.scale = (1, 1, 1)
        with_bulge = evaluated_world(everything)
        values.append([round(o.data.shape_keys.key_blocks[t["name"]].value, 4)
                       for o, t in targets])
        for o, t in targets:
            o.data.shape_keys.key_blocks[t["name"]].mute = True
        without = evaluated_world(everything)
        for o, t in targets:
            o.data.shape_keys.key_blocks[t["name"]].mute = False
        displacement = max([displacement] + [(Vector(a) - Vector(b)).length
                                             for a, b in zip(with_bulge, without)])
        blender_poses.append(with_bulge)
        rig.animation_data.action = action  # the same pose as a keyed frame, for bulge deform
        for bone in rig.pose.bones:
            for channel in ("rotation_quaternion", "location", "scale"):
                bone.keyframe_insert(channel, frame=index)
        rig.animation_data.action = None
    print("%s: shape key values per pose: %s" % (name, values))
    check(displacement > 0.005, "the bulges barely move the mesh: %g" % displacement)

    rig.animation_data.action = action
    for track in list(rig.animation_data.nla_tracks):
        rig.animation_data.nla_tracks.remove(track)
    for other in list(bpy.data.actions):  # only the poses are exported (and quickly)
        if other != action:
            bpy.data.actions.remove(other)
    posed = os.path.join(folder, "posed.glb")
    with bulgekit_blender.gltf_io.selection([rig] + everything):
        bpy.ops.export_scene.gltf(filepath=posed, export_format="GLB", use_selection=True,
                                  export_extras=True, export_morph=False,
                                  export_animations=True, export_force_sampling=True,
                                  export_frame_range=False)
    frames = os.path.join(folder, "pose_#.obj")
    command = [BULGE, "deform", posed, "--project", project, "--animation", "bulgekit_poses",
               "-o", frames]
    for k in range(len(poses)):
        command += ["--time", str(k)]
    run = subprocess.run(command, capture_output=True, text=True)
    check(run.returncode == 0, "bulge deform failed: " + run.stdout + run.stderr)

    reference = [read_obj(frames.replace("#", str(k))) for k in range(len(poses))]
    # Match vertices at rest: the exporter may split a vertex where its normals or UVs differ.
    tree = kdtree.KDTree(len(blender_poses[0]))
    for i, p in enumerate(blender_poses[0]):
        tree.insert(p, i)
    tree.balance()
    match = []
    for p in reference[0]:
        _, i, distance = tree.find(p)
        check(distance < 1e-5, "a vertex of bulge deform's rest pose is %g from Blender's"
              % distance)
        match.append(i)
    worst = 0.0
    for k in range(1, len(poses)):
        for p, i in zip(reference[k], match):
            worst = max(worst, (Vector(p) - Vector(blender_poses[k][i])).length)
    print("%s: largest difference from bulge deform: %.3g over a largest bulge displacement "
          "of %.4g (%.4f %%), %d vertices in %d poses" % (
              name, worst, displacement, 100 * worst / displacement, len(reference[0]),
              len(poses) - 1))
    check(worst <= 1e-3 * displacement, "%s: Blender's live bulge differs from bulge deform by "
          "%.4f %% of the largest bulge displacement (at most 0.1 %%)"
          % (name, 100 * worst / displacement))
    return targets, values


# --- the demo arm ---------------------------------------------------------------------------
# The shoulder (code 2); the wrist (code 5) is driven by the childless hand: whole-angle.
# Factors a float32 operator property holds exactly.
targets, values = run_character(
    "arm", ARM_PROJECT, os.path.join(ARM_PROJECT, "wire", "arm.gltf"),
    {"shoulder": (2, 0.75, 100.0, False), "wrist": (5, 1.5, 60.0, False)},
    [{},  # the rest pose, to match vertices with bulge deform's output
     {"elbow": ((0, 0, 1), 35.0), "hand": ((1, 0, 0), 20.0)},
     {"shoulder": ((1, 0, 0), 50.0), "elbow": ((1, 0.3, 0.2), 70.0), "hand": ((0, 1, 1), 40.0)},
     {"shoulder": ((0, 1, 0), -30.0), "elbow": ((0.2, 1, 0.9), 135.0),
      "hand": ((1, 0, 1), 75.0)}])
check([t["axis"] is None for _, t in targets] == [False, True],
      "the shoulder bulge has an axis, the wrist's (driven by the childless hand) none")
check(values[0] == [0.0, 0.0], "no bulge at rest")
check(all(0 < v[0] < 0.75 for v in values[1:3]), "the shoulder bulge is partial in poses 1, 2")

# --- BCN_Epileptic (assimp-testmodels, converted by assimp) ---------------------------------
if BCN_PROJECT:
    bcn_targets, bcn_values = run_character(
        "BCN_Epileptic", BCN_PROJECT, os.path.join(BCN_PROJECT, "wire", "BCN_Epileptic.glb"),
        {"B_UpperArm_Left": (2, 1.5, 90.0, False), "B_UpperArm_Right": (2, 1.5, 90.0, True),
         "B_Hip_Left": (7, 1.5, 90.0, False), "B_Hip_Right": (1, 1.5, 120.0, True)},
        [{},
         {"B_ForeArm_Left": ((1, 0, 0), 40.0), "B_ForeArm_Right": ((0, 0, 1), -60.0),
          "B_Knee_Left": ((1, 0.2, 0), 30.0), "B_Knee_Right": ((0, 1, 1), 50.0)},
         {"B_UpperArm_Left": ((0, 1, 0), 30.0), "B_ForeArm_Left": ((0.3, 1, 0.5), 110.0),
          "B_ForeArm_Right": ((1, 1, 0), 25.0), "B_Knee_Left": ((1, 0, 0), 80.0),
          "B_Hip_Right": ((0, 0, 1), 20.0), "B_Knee_Right": ((1, 0, 0), -95.0)}])
    check(any(0 < abs(v) < 1.5 for v in sum(bcn_values[1:], [])),
          "some BCN_Epileptic bulge is partial")

# --- the importer's bone orientations: the drivers hold for each bone_heuristic -------------
# `bulge bake` of the demo arm as bulge demo wrote it (its joints are not oriented along the
# bone, so the heuristics disagree on the bones' Y axes), imported three ways, the elbow
# turned by the same armature-space rotation; the shoulder's bulge must be the deformer's A
# computed here from that rotation (factor 1, angle 90, the elbow's bone along +X).
demo_bake = os.path.join(WORK, "demo_bulged.glb")
run = subprocess.run([BULGE, "bake", os.path.join(ARM_PROJECT, "wire", "arm.gltf"),
                      "-o", demo_bake, "--project", ARM_PROJECT], capture_output=True,
                     text=True)
check(run.returncode == 0, "bulge bake of the demo arm failed: " + run.stdout + run.stderr)
turn = Matrix.Rotation(math.radians(62.0), 4, Vector((0.3, 0.2, 1.0)).normalized())
bone_y_axes, amounts = [], []
for heuristic in ("BLENDER", "TEMPERANCE", "FORTUNE"):
    clear_scene()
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

# File › Import › bulgekit bake: the same drivers from the operator.
clear_scene()
check(bpy.ops.bulgekit.import_bake(filepath=demo_bake) == {"FINISHED"}, "import_bake failed")
imported = [o for o in bpy.data.objects if o.type == "MESH" and live.RECORD in o.data]
check(len(imported) == 1 and len(live.bulge_drivers(imported[0].data.shape_keys)) == 1
      and all(d.driver.is_simple_expression
              for d in live.bulge_drivers(imported[0].data.shape_keys)),
      "File › Import › bulgekit bake gives one simple driver")
print("blender add-on test passed")
