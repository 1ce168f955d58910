"""Bake: export the armature and its meshes to glTF (bulge_* bone properties as joint
extras), run `bulge bake` on it, import the result and make its bulges live. Also the
import of a bake made elsewhere (File › Import)."""

import os
import subprocess
import tempfile

import bpy
from bpy_extras.io_utils import ImportHelper

from . import assign, gltf_io, live, preferences


def _armature_of(context):
    o = context.object
    if o is None:
        return None
    if o.type == "ARMATURE":
        return o
    return live._mesh_armature(o) if o.type == "MESH" else None


def skinned_meshes(armature):
    return [o for o in bpy.data.objects if o.type == "MESH" and live._mesh_armature(o) is armature]


def import_bake(filepath):
    """Imports a baked glTF and builds the live drivers of every mesh that carries the
    runtime record. Returns (objects added, number of drivers)."""
    document = gltf_io.read_gltf_json(filepath)
    node_names = [node.get("name", "node%d" % i) for i, node in enumerate(document["nodes"])]
    added = gltf_io.import_gltf(filepath)
    drivers = 0
    for o in added:
        if o.type == "MESH" and live.RECORD in o.data:
            o.data[live.NODE_NAMES] = node_names
            drivers += live.make_live(o, node_names)
    return added, drivers


def run_bake(bulge, scene_path, out_path, project):
    """Runs `bulge bake SCENE -o OUT --project DIR`; returns (ok, what it printed)."""
    command = [bulge, "bake", scene_path, "-o", out_path, "--project", project]
    run = subprocess.run(command, capture_output=True, text=True)
    return run.returncode == 0, (run.stdout + run.stderr).strip()


class BULGEKIT_OT_bake(bpy.types.Operator):
    """Export the armature and its meshes to glTF, run bulge bake, and import the baked
    character with live bulge drivers"""
    bl_idname = "bulgekit.bake"
    bl_label = "Bake bulges"
    bl_options = {"REGISTER", "UNDO"}

    folder: bpy.props.StringProperty(
        name="Folder", subtype="DIR_PATH", default="",
        description="Where the exported and the baked glTF go; empty: a new temporary folder")
    hide_source: bpy.props.BoolProperty(
        name="Hide source", default=True,
        description="Hide the armature and meshes that were baked once the result is in")

    @classmethod
    def poll(cls, context):
        return _armature_of(context) is not None

    def execute(self, context):
        armature = _armature_of(context)
        meshes = skinned_meshes(armature)
        if not meshes:
            self.report({"ERROR"}, "no mesh is deformed by %s" % armature.name)
            return {"CANCELLED"}
        project, how = assign.project_folder(context)
        if project is None:
            self.report({"ERROR"}, "no project: " + how)
            return {"CANCELLED"}
        bulge = preferences.find_bulge(context, project)
        if bulge is None:
            self.report({"ERROR"}, "the bulge tool was not found (set it in the add-on's "
                        "preferences, put it on PATH, or build build/bin/bulge)")
            return {"CANCELLED"}
        folder = bpy.path.abspath(self.folder) if self.folder else tempfile.mkdtemp(
            prefix="bulgekit_")
        os.makedirs(folder, exist_ok=True)
        stem = bpy.path.clean_name(armature.name)
        exported = os.path.join(folder, stem + ".glb")
        baked = os.path.join(folder, stem + "_bulged.glb")
        gltf_io.export_gltf(exported, [armature] + meshes)
        ok, output = run_bake(bulge, exported, baked, project)
        if not ok:
            self.report({"ERROR"}, "bulge bake failed: " + output)
            return {"CANCELLED"}
        try:
            added, drivers = import_bake(baked)
        except (ValueError, RuntimeError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        if self.hide_source:
            for o in [armature] + meshes:
                o.hide_set(True)
                o.hide_render = True
        self.report({"INFO"}, "baked %s: %d live bulge driver%s" % (
            baked, drivers, "" if drivers == 1 else "s"))
        return {"FINISHED"}


class BULGEKIT_OT_import_bake(bpy.types.Operator, ImportHelper):
    """Import a glTF baked by bulge bake, with live drivers on its bulge shape keys"""
    bl_idname = "bulgekit.import_bake"
    bl_label = "Import bulgekit bake"
    bl_options = {"REGISTER", "UNDO"}

    filter_glob: bpy.props.StringProperty(default="*.glb;*.gltf", options={"HIDDEN"})

    def execute(self, context):
        try:
            added, drivers = import_bake(self.filepath)
        except (ValueError, RuntimeError, OSError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self.report({"INFO"}, "%d live bulge driver%s" % (drivers, "" if drivers == 1 else "s"))
        return {"FINISHED"}


def _menu_import(self, context):
    self.layout.operator(BULGEKIT_OT_import_bake.bl_idname, text="bulgekit bake (.glb/.gltf)")


classes = (BULGEKIT_OT_bake, BULGEKIT_OT_import_bake)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.types.TOPBAR_MT_file_import.append(_menu_import)


def unregister():
    bpy.types.TOPBAR_MT_file_import.remove(_menu_import)
    _unregister_classes()
