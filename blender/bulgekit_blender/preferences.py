"""The add-on's preference: where the `bulge` tool is."""

import os
import shutil

import bpy

ADDON = __package__


class BulgekitPreferences(bpy.types.AddonPreferences):
    bl_idname = ADDON

    bulge_path: bpy.props.StringProperty(
        name="bulge tool",
        description="Path to the bulge binary; empty: bulge on PATH, else build/bin/bulge of "
                    "the project's bulgekit checkout",
        subtype="FILE_PATH",
        default="",
    )

    def draw(self, context):
        self.layout.prop(self, "bulge_path")
        found = find_bulge(context)
        self.layout.label(text="Using: " + (found or "not found"),
                          icon="CHECKMARK" if found else "ERROR")


def find_bulge(context, project=None):
    """The bulge binary: the preference when set, else `bulge` on PATH, else build/bin/bulge
    in the folders at and above the project (a checkout of bulgekit). None if none is found."""
    prefs = context.preferences.addons.get(ADDON)
    path = prefs.preferences.bulge_path if prefs else ""
    if path:
        path = bpy.path.abspath(path)
        return path if os.access(path, os.X_OK) else None
    on_path = shutil.which("bulge")
    if on_path:
        return on_path
    folder = os.path.abspath(project) if project else None
    while folder:
        candidate = os.path.join(folder, "build", "bin", "bulge")
        if os.access(candidate, os.X_OK):
            return candidate
        parent = os.path.dirname(folder)
        folder = parent if parent != folder else None
    return None


register, unregister = bpy.utils.register_classes_factory((BulgekitPreferences,))
