"""Assign: the Bulge panel on pose bones (Properties › Bone) lists the project's definitions
and sets the bulge_* custom properties the scene reader expects (docs/scenes.md, "Joint
attributes") on the bone."""

import os

import bpy

from . import catalogue

# The keys, types and defaults of docs/scenes.md. Blender 3.4 has no boolean custom
# property: bulge_mirror is an integer 0 or 1, which the scene reader accepts.
KEYS = ("bulge_code", "bulge_factor", "bulge_angle", "bulge_mirror", "bulge_driver")
DEFAULT_FACTOR = 1.0
DEFAULT_ANGLE = 90.0

_cache = {}  # catalogue path -> (mtime_ns, size, ReadResult)


def project_folder(context):
    """The project: the panel's folder when set, else the nearest folder at or above the
    .blend file's that holds misc_data/ (docs/projects.md, "Finding the project").
    Returns (folder or None, how it was found)."""
    chosen = context.scene.bulgekit_project
    if chosen:
        folder = os.path.normpath(bpy.path.abspath(chosen))
        if os.path.isdir(os.path.join(folder, "misc_data")):
            return folder, "chosen"
        return None, "%s holds no misc_data/" % folder
    if bpy.data.filepath:
        found = catalogue.find_project(os.path.dirname(bpy.data.filepath))
        if found:
            return found, "found above the .blend file"
        return None, "no misc_data/ at or above the .blend file; choose the project folder"
    return None, "the .blend file is not saved; choose the project folder"


def load_catalogue(folder):
    """The project's catalogue, read again only when the file changed. Returns (result or
    None, error text or None)."""
    path = catalogue.catalogue_path(folder)
    try:
        stat = os.stat(path)
    except OSError as error:
        return None, "cannot read %s: %s" % (path, error.strerror)
    cached = _cache.get(path)
    if cached and cached[0] == stat.st_mtime_ns and cached[1] == stat.st_size:
        return cached[2], None
    try:
        result = catalogue.read_catalogue_file(path)
    except OSError as error:
        return None, "cannot read %s: %s" % (path, error.strerror)
    _cache[path] = (stat.st_mtime_ns, stat.st_size, result)
    return result, None


def set_bulge(armature, bone_name, code, factor, angle, mirror, driver):
    """Writes the five keys on the Bone (what the glTF exporter writes as the joint's
    extras) and, the same, on the pose bone (where the importer also puts them), so that the
    two never disagree. An empty driver removes bulge_driver (the first child drives)."""
    targets = [armature.data.bones[bone_name], armature.pose.bones[bone_name]]
    for target in targets:
        target["bulge_code"] = int(code)
        target["bulge_factor"] = float(factor)
        target["bulge_angle"] = float(angle)
        target["bulge_mirror"] = 1 if mirror else 0
        if driver:
            target["bulge_driver"] = str(driver)
        elif "bulge_driver" in target:
            del target["bulge_driver"]


def clear_bulge(armature, bone_name):
    for target in (armature.data.bones[bone_name], armature.pose.bones[bone_name]):
        for key in KEYS:
            if key in target:
                del target[key]


def _active_bone(context):
    # Not in edit mode: leaving it writes the edit bones' properties over the bones'.
    o = context.object
    if o is None or o.type != "ARMATURE" or o.mode == "EDIT" or context.active_bone is None:
        return None, None
    if context.active_bone.name not in o.data.bones:
        return None, None
    return o, context.active_bone.name


class BULGEKIT_OT_assign(bpy.types.Operator):
    """Assign this bulge definition to the active bone"""
    bl_idname = "bulgekit.assign"
    bl_label = "Assign bulge"
    bl_options = {"REGISTER", "UNDO"}

    code: bpy.props.IntProperty(name="Code", min=0, max=catalogue.MAX_CODE)
    factor: bpy.props.FloatProperty(name="Factor", default=DEFAULT_FACTOR,
                                    description="bulge_factor: the amount at full bend")
    angle: bpy.props.FloatProperty(name="Angle", default=DEFAULT_ANGLE, min=0.0,
                                   description="bulge_angle: the bend, in degrees, at which "
                                               "the bulge is full")
    mirror: bpy.props.BoolProperty(name="Mirror", default=False)
    driver: bpy.props.StringProperty(name="Driver", default="",
                                     description="bulge_driver: the bone whose bend drives "
                                                 "the bulge; empty: the first child")

    @classmethod
    def poll(cls, context):
        return _active_bone(context)[0] is not None

    def invoke(self, context, event):
        # Keep the bone's own settings when it has a bulge already; only the code changes.
        armature, name = _active_bone(context)
        bone = armature.data.bones[name]
        if "bulge_code" in bone:
            self.factor = float(bone.get("bulge_factor", DEFAULT_FACTOR))
            self.angle = float(bone.get("bulge_angle", DEFAULT_ANGLE))
            self.mirror = bool(bone.get("bulge_mirror", 0))
            self.driver = str(bone.get("bulge_driver", ""))
        return self.execute(context)

    def execute(self, context):
        armature, name = _active_bone(context)
        if self.driver and self.driver not in armature.data.bones:
            self.report({"ERROR"}, "driver %r is not a bone of %s" % (self.driver,
                                                                     armature.name))
            return {"CANCELLED"}
        folder, how = project_folder(context)
        if folder:
            result, error = load_catalogue(folder)
            if result is not None and result.find(self.code) is None:
                self.report({"WARNING"}, "code %d is not in %s's catalogue"
                            % (self.code, folder))
        set_bulge(armature, name, self.code, self.factor, self.angle, self.mirror,
                  self.driver)
        self.report({"INFO"}, "%s: bulge code %d" % (name, self.code))
        return {"FINISHED"}


class BULGEKIT_OT_unassign(bpy.types.Operator):
    """Remove the bulge of the active bone"""
    bl_idname = "bulgekit.unassign"
    bl_label = "Remove bulge"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        armature, name = _active_bone(context)
        return armature is not None and "bulge_code" in armature.data.bones[name]

    def execute(self, context):
        armature, name = _active_bone(context)
        clear_bulge(armature, name)
        return {"FINISHED"}


class BULGEKIT_OT_reload(bpy.types.Operator):
    """Read the project's misc_data/bulge_types again"""
    bl_idname = "bulgekit.reload"
    bl_label = "Reload catalogue"

    def execute(self, context):
        _cache.clear()
        return {"FINISHED"}


class BULGEKIT_PT_bone(bpy.types.Panel):
    bl_label = "Bulge"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "bone"

    @classmethod
    def poll(cls, context):
        return _active_bone(context)[0] is not None

    def draw(self, context):
        layout = self.layout
        armature, name = _active_bone(context)
        bone = armature.data.bones[name]
        row = layout.row(align=True)
        row.prop(context.scene, "bulgekit_project", text="Project")
        row.operator("bulgekit.reload", text="", icon="FILE_REFRESH")
        folder, how = project_folder(context)
        if folder is None:
            layout.label(text=how, icon="ERROR")
            result = None
        else:
            layout.label(text="%s (%s)" % (folder, how), icon="FILE_FOLDER")
            result, error = load_catalogue(folder)
            if error:
                layout.label(text=error, icon="ERROR")

        assigned = bone.get("bulge_code")
        box = layout.box()
        if assigned is None:
            box.label(text="%s: no bulge" % name, icon="BONE_DATA")
        else:
            definition = result.find(int(assigned)) if result else None
            box.label(text="%s: code %d, %s" % (name, int(assigned), '"%s"' % definition.name
                                                if definition else "not in the catalogue"),
                      icon="BONE_DATA" if definition else "ERROR")
            column = box.column(align=True)
            column.prop(bone, '["bulge_factor"]', text="Factor")
            column.prop(bone, '["bulge_angle"]', text="Angle")
            column.prop(bone, '["bulge_mirror"]', text="Mirror")
            if "bulge_driver" in bone:
                column.prop(bone, '["bulge_driver"]', text="Driver")
            else:
                column.label(text="Driver: first child")
            box.operator("bulgekit.unassign", icon="X")

        if result is not None:
            column = layout.column(align=True)
            column.label(text="Definitions (%d)" % len(result.definitions))
            for definition in result.definitions:
                row = column.row(align=True)
                row.label(text="%d" % definition.code)
                row.label(text=definition.name)
                row.label(text="%d section%s" % (len(definition.sections),
                                                 "" if len(definition.sections) == 1 else "s"))
                is_current = assigned is not None and int(assigned) == definition.code
                op = row.operator("bulgekit.assign", text="Assigned" if is_current else "Assign",
                                  depress=is_current)
                op.code = definition.code
            for skipped in result.skipped:
                reason = skipped.reason
                what = '"%s"' % reason.bulge if reason.bulge is not None else "text"
                column.label(text="skipped %s, line %d, column %d: %s"
                             % (what, reason.line, reason.column, reason.message),
                             icon="ERROR")
            for d in result.diagnostics:
                if d.severity == "warning":
                    column.label(text="line %d, column %d: %s" % (d.line, d.column, d.message),
                                 icon="INFO")

        layout.separator()
        layout.operator("bulgekit.bake", icon="MOD_ARMATURE")


classes = (BULGEKIT_OT_assign, BULGEKIT_OT_unassign, BULGEKIT_OT_reload, BULGEKIT_PT_bone)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    bpy.types.Scene.bulgekit_project = bpy.props.StringProperty(
        name="Project", subtype="DIR_PATH", default="",
        description="The bulgekit project (the folder holding misc_data/bulge_types); "
                    "empty: found at or above the .blend file")
    _register_classes()


def unregister():
    _unregister_classes()
    del bpy.types.Scene.bulgekit_project
