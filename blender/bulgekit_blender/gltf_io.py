"""Blender's glTF importer and exporter, called the way the add-on needs them."""

import contextlib
import json
import struct

import bpy


@contextlib.contextmanager
def numpy_bool_alias():
    """Debian 12's Blender 3.4 importer uses `numpy.bool`, which numpy 1.24 removed
    (`module 'numpy' has no attribute 'bool'`). For the importer call only, the name is
    given back as the builtin `bool` (what it meant), and taken away again afterwards."""
    import numpy
    added = "bool" not in numpy.__dict__
    if added:
        numpy.bool = bool
    try:
        yield
    finally:
        if added:
            del numpy.bool


def import_gltf(filepath):
    """Imports a glTF file; returns the objects it added. Rest pose = the bind pose of the
    inverse bind matrices (guess_original_bind_pose), which the live drivers assume."""
    before = set(bpy.data.objects)
    with numpy_bool_alias():
        result = bpy.ops.import_scene.gltf(filepath=filepath, guess_original_bind_pose=True)
    if "FINISHED" not in result:
        raise RuntimeError("the glTF importer failed on " + filepath)
    return [o for o in bpy.data.objects if o not in before]


def export_gltf(filepath, objects):
    """Exports `objects` (an armature and its meshes) to GLB with custom properties as
    extras: the bones' bulge_* properties become the joints' extras (the exporter reads the
    custom properties of the Bone, not the pose bone)."""
    with selection(objects):
        result = bpy.ops.export_scene.gltf(
            filepath=filepath, export_format="GLB", use_selection=True, export_extras=True,
            export_skins=True, export_animations=True, export_apply=False)
    if "FINISHED" not in result:
        raise RuntimeError("the glTF exporter failed on " + filepath)


@contextlib.contextmanager
def selection(objects):
    view_layer = bpy.context.view_layer
    previous = [o for o in view_layer.objects if o.select_get()]
    active = view_layer.objects.active
    for o in previous:
        o.select_set(False)
    for o in objects:
        o.select_set(True)
    view_layer.objects.active = objects[0] if objects else active
    try:
        yield
    finally:
        for o in objects:
            o.select_set(False)
        for o in previous:
            if o.name in view_layer.objects:
                o.select_set(True)
        view_layer.objects.active = active


def read_gltf_json(filepath):
    """The JSON part of a .glb or .gltf file."""
    with open(filepath, "rb") as f:
        data = f.read()
    if data[:4] == b"glTF":
        length, kind = struct.unpack_from("<II", data, 12)
        if kind != 0x4E4F534A:
            raise ValueError(filepath + ": the first chunk of a GLB is not JSON")
        return json.loads(data[20:20 + length])
    return json.loads(data)
