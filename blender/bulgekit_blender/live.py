"""Live bulges: a driver on each bulge shape key that computes its value from the driver
bone's rotation with the deformer's formula (the runtime record, docs/runtime.md), using
only driver variables and Blender's simple expressions, so that it runs in files whose
Python scripts Blender does not trust (docs/blender.md, "Live")."""

import ast
import math

import bpy
from mathutils import Matrix, Vector

RECORD = "bulgekit"              # mesh data custom property: the record, as the importer puts it
NODE_NAMES = "bulgekit_nodes"    # mesh data: the glTF node names the record's indices refer to
BAKED_ACTION = "bulgekit_baked_action"  # shape key datablock: the baked action, kept, unassigned
MODE = "bulgekit_mode"           # shape key datablock: "LIVE" or "BAKED"
VERSION = 1

# glTF is Y-up, Blender Z-up: the importer maps glTF (x, y, z) to Blender (x, -z, y).
GLTF_TO_BLENDER = Matrix(((1, 0, 0), (0, 0, -1), (0, 1, 0)))


def read_record(mesh):
    """The record of a mesh data block as a plain dict, or None. The importer stores the
    mesh's glTF extras as custom properties; a value it could not store as one (it would be
    a null) it stores as its Python text, which is read back here."""
    value = mesh.get(RECORD)
    if value is None:
        return None
    if hasattr(value, "to_dict"):
        value = value.to_dict()
    elif isinstance(value, str):
        value = ast.literal_eval(value)
    if not isinstance(value, dict) or value.get("version") != VERSION:
        raise ValueError("mesh %r: bulgekit record version %r, this add-on reads version %d"
                         % (mesh.name, value.get("version") if isinstance(value, dict) else None,
                            VERSION))
    return value


# Blender keeps at most 255 characters of a driver's expression (and silently cuts the
# rest); ten significant digits are far beyond the float32 the variables arrive in.
MAX_EXPRESSION = 255


def _number(value):
    return "%.10g" % float(value)


def _term(coefficient, variable):
    if coefficient == 0.0:
        return None
    if coefficient == 1.0:
        return variable
    if coefficient == -1.0:
        return "-" + variable
    return "%s*%s" % (_number(coefficient), variable)


def bend_expression(axis):
    """φ / 2 of the deformer, from the driver bone's local rotation quaternion (w, x, y, z),
    the driver variables `w`, `x`, `y`, `z`.

    The deformer's Q = inverse(S_P)·S_D is, in Blender, rest_D · basis_D · rest_D⁻¹ (the
    armature's pose and rest matrices cancel), so φ is the angle through which the local
    rotation q = (w, v) turns the bone-local axis b = rest_D⁻¹·a_D. For a unit quaternion
    and a unit b, sin(φ/2) = |v × b| and |v × b|² = |v|² − (v·b)², so
    φ / 2 = asin(sqrt(|v|² − (v·b)²)): exact near 0 degrees (computed in double from the
    quaternion as Blender reports it, with no cancellation against 1), and b appears only
    in v·b, which keeps the expression short. Without an axis (whole-angle mode),
    φ / 2 = asin(|v|)."""
    squares = "x*x+y*y+z*z"
    if axis is not None:
        terms = [t for t in (_term(axis[0], "x"), _term(axis[1], "y"), _term(axis[2], "z"))
                 if t]
        along = terms[0] + "".join(t if t.startswith("-") else "+" + t for t in terms[1:])
        squares += "-(%s)*(%s)" % (along, along)
    return "asin(sqrt(clamp(%s,0,1)))" % squares


def amount_expression(axis, factor, angle_degrees, scale):
    """The morph weight A·scale, A = factor·clamp(φ / angle, 0, 1) (factor when angle is 0),
    as a simple expression (docs/deformer.md, "The amount"): φ / angle is written
    (2 / angle) · (φ / 2), the constant folded."""
    weight = float(factor) * float(scale)
    if angle_degrees == 0:
        return _number(weight)
    return "%s*clamp(%s*%s,0,1)" % (_number(weight), _number(2.0 / math.radians(angle_degrees)),
                                    bend_expression(axis))


def bone_axis(armature, mesh_object, bone, axis):
    """The record's axis a_D (bind space = the glTF mesh space) as the bone-local b =
    rest_D⁻¹·a_D in Blender: to Blender's axes, from the mesh object's space to the
    armature's, then into the bone's rest frame. Whatever way the importer oriented the bone
    (its bone_heuristic), b follows, so the drivers need no particular import setting."""
    if axis is None:
        return None
    a = GLTF_TO_BLENDER @ Vector(axis)
    a = (armature.matrix_world.inverted() @ mesh_object.matrix_world).to_3x3() @ a
    b = bone.matrix_local.to_3x3().inverted() @ a
    return tuple(b.normalized())


def _mesh_armature(mesh_object):
    for modifier in mesh_object.modifiers:
        if modifier.type == "ARMATURE" and modifier.object:
            return modifier.object
    if mesh_object.parent and mesh_object.parent.type == "ARMATURE":
        return mesh_object.parent
    return None


def make_live(mesh_object, node_names=None):
    """Adds a driver to every bulge shape key of the mesh object, keeps the baked shape-key
    action unassigned (with a fake user), and switches to live. Returns the number of
    drivers. Raises ValueError naming what is missing."""
    mesh = mesh_object.data
    record = read_record(mesh)
    if record is None:
        raise ValueError("mesh %r has no bulgekit record (mesh.extras.bulgekit); bake it with "
                         "a bulge that writes one (docs/runtime.md)" % mesh.name)
    if node_names is None:
        node_names = list(mesh.get(NODE_NAMES, []))
    armature = _mesh_armature(mesh_object)
    if armature is None:
        raise ValueError("mesh object %r is not deformed by an armature" % mesh_object.name)
    keys = mesh.shape_keys
    if keys is None:
        raise ValueError("mesh %r has no shape keys" % mesh.name)
    animation = keys.animation_data or keys.animation_data_create()
    if animation.action is not None:
        animation.action.use_fake_user = True
        keys[BAKED_ACTION] = animation.action.name
    count = 0
    for target in record["targets"]:
        name = target["name"]
        block = keys.key_blocks.get(name)
        if block is None:
            raise ValueError("mesh %r has no shape key %r of its bulgekit record"
                             % (mesh.name, name))
        driver_node = target["driver"]
        if driver_node >= len(node_names):
            raise ValueError("the bulgekit record names node %d, which the file lacks"
                             % driver_node)
        bone_name = node_names[driver_node]
        bone = armature.data.bones.get(bone_name)
        if bone is None:
            raise ValueError("armature %r has no bone %r (node %d of the record)"
                             % (armature.name, bone_name, driver_node))
        weight = float(target["factor"]) * float(target.get("scale", 1.0))
        block.slider_min = max(-10.0, min(0.0, weight))
        block.slider_max = min(10.0, max(1.0, weight))
        path = 'key_blocks["%s"].value' % name
        keys.driver_remove(path)
        curve = keys.driver_add(path)
        for modifier in list(curve.modifiers):
            curve.modifiers.remove(modifier)
        driver = curve.driver
        driver.type = "SCRIPTED"
        for channel in "wxyz":
            variable = driver.variables.new()
            variable.name = channel
            variable.type = "TRANSFORMS"
            variable.targets[0].id = armature
            variable.targets[0].bone_target = bone.name
            variable.targets[0].transform_type = "ROT_" + channel.upper()
            variable.targets[0].rotation_mode = "QUATERNION"
            variable.targets[0].transform_space = "LOCAL_SPACE"
        axis = bone_axis(armature, mesh_object, bone, target.get("axis"))
        expression = amount_expression(axis, target["factor"], target["angle"],
                                       target.get("scale", 1.0))
        if len(expression) > MAX_EXPRESSION:
            raise RuntimeError("driver of %r would be %d characters long; Blender keeps %d"
                               % (name, len(expression), MAX_EXPRESSION))
        driver.expression = expression
        if not driver.is_simple_expression:
            raise RuntimeError("driver of %r is not a simple expression: %s"
                               % (name, driver.expression))
        count += 1
    set_mode(mesh_object, "LIVE")
    return count


def bulge_drivers(keys):
    if keys is None or keys.animation_data is None:
        return []
    return [d for d in keys.animation_data.drivers if d.data_path.startswith("key_blocks[")]


def set_mode(mesh_object, mode):
    """LIVE: the drivers set the bulge shape keys, the baked action is unassigned. BAKED:
    the baked action plays them, the drivers are muted."""
    keys = mesh_object.data.shape_keys
    animation = keys.animation_data or keys.animation_data_create()
    for driver in bulge_drivers(keys):
        driver.mute = mode != "LIVE"
    baked = bpy.data.actions.get(keys.get(BAKED_ACTION, ""))
    animation.action = baked if mode == "BAKED" else None
    keys[MODE] = mode


class BULGEKIT_OT_set_mode(bpy.types.Operator):
    """Switch the bulge shape keys of the mesh between the live drivers and the baked action"""
    bl_idname = "bulgekit.set_mode"
    bl_label = "Bulge mode"
    bl_options = {"REGISTER", "UNDO"}

    mode: bpy.props.EnumProperty(items=(("LIVE", "Live", "Drivers follow the bones"),
                                        ("BAKED", "Baked", "The baked action plays")))

    @classmethod
    def poll(cls, context):
        o = context.object
        return o is not None and o.type == "MESH" and o.data.shape_keys is not None

    def execute(self, context):
        set_mode(context.object, self.mode)
        return {"FINISHED"}


class BULGEKIT_OT_make_live(bpy.types.Operator):
    """(Re)build the live drivers of the mesh's bulge shape keys from its bulgekit record"""
    bl_idname = "bulgekit.make_live"
    bl_label = "Build live drivers"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        o = context.object
        return o is not None and o.type == "MESH" and RECORD in o.data

    def execute(self, context):
        try:
            count = make_live(context.object)
        except (ValueError, RuntimeError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self.report({"INFO"}, "%d live bulge driver%s" % (count, "" if count == 1 else "s"))
        return {"FINISHED"}


class BULGEKIT_PT_live(bpy.types.Panel):
    bl_label = "Bulge"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "data"

    @classmethod
    def poll(cls, context):
        o = context.object
        return o is not None and o.type == "MESH" and RECORD in o.data

    def draw(self, context):
        layout = self.layout
        o = context.object
        keys = o.data.shape_keys
        try:
            record = read_record(o.data)
        except (ValueError, SyntaxError) as error:
            layout.label(text=str(error), icon="ERROR")
            return
        mode = keys.get(MODE, "BAKED") if keys else "BAKED"
        row = layout.row(align=True)
        row.operator("bulgekit.set_mode", text="Live", depress=mode == "LIVE").mode = "LIVE"
        row.operator("bulgekit.set_mode", text="Baked", depress=mode == "BAKED").mode = "BAKED"
        drivers = {d.data_path: d for d in bulge_drivers(keys)}
        for target in record["targets"]:
            path = 'key_blocks["%s"].value' % target["name"]
            row = layout.row()
            row.label(text=target["name"], icon="SHAPEKEY_DATA")
            row.label(text="code %d, factor %g, %g°" % (target["code"], target["factor"],
                                                        target["angle"]))
            row.label(text="driver" if path in drivers else "no driver",
                      icon="DRIVER" if path in drivers else "ERROR")
        baked = keys.get(BAKED_ACTION) if keys else None
        layout.label(text="Baked action: " + (baked or "none"))
        layout.operator("bulgekit.make_live")


classes = (BULGEKIT_OT_set_mode, BULGEKIT_OT_make_live, BULGEKIT_PT_live)

register, unregister = bpy.utils.register_classes_factory(classes)
