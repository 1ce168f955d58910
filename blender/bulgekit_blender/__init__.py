"""bulgekit for Blender: assign bulges to bones, bake them with `bulge bake`, and drive the
baked shape keys live from the bones (docs/blender.md)."""

bl_info = {
    "name": "bulgekit",
    "author": "bulgekit",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "Properties › Bone › Bulge; Properties › Mesh Data › Bulge (live); "
                "File › Import › bulgekit bake (.glb)",
    "description": "Alias-style muscle bulges: assign definitions of a project's "
                   "misc_data/bulge_types to bones, bake with the bulge tool, drive the "
                   "bulges live from the bones",
    "doc_url": "https://github.com/bulgekit/bulgekit/blob/main/docs/blender.md",
    "category": "Rigging",
}

if "bpy" in locals():
    import importlib
    for _module in (catalogue, preferences, gltf_io, live, assign, bake):  # noqa: F821
        importlib.reload(_module)
else:
    from . import catalogue, preferences, gltf_io, live, assign, bake

import bpy  # noqa: E402

_modules = (preferences, assign, live, bake)


def register():
    for module in _modules:
        module.register()


def unregister():
    for module in reversed(_modules):
        module.unregister()
