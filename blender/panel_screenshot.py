"""Draws the README's picture of the Bulge panel (docs/images/blender_panel.png); see
docs/blender.md, "The picture", for the command (Blender under xvfb-run, the add-on
installed from its zip into an empty user scripts folder, a .blend saved in the project's
wire/ folder so that the panel finds the project above it).

    blender --factory-startup --window-geometry 0 0 W H PROJECT/wire/scene.blend \
        --python blender/panel_screenshot.py -- ZIP OUT.png

The demo arm (`bulge demo`) is imported, its shoulder made the active bone in pose mode, the
large editor turned into the Properties editor on the Bone tab, and the window saved once
it is drawn."""

import os
import sys

import bpy

ZIP, OUT = sys.argv[sys.argv.index("--") + 1:]


def setup():
    bpy.ops.preferences.addon_install(filepath=os.path.abspath(ZIP))
    bpy.ops.preferences.addon_enable(module="bulgekit_blender")
    import bulgekit_blender
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
    wire = os.path.dirname(bpy.data.filepath)
    bulgekit_blender.gltf_io.import_gltf(os.path.join(wire, "arm.gltf"))
    arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    bpy.context.view_layer.objects.active = arm
    arm.data.bones.active = arm.data.bones["shoulder"]
    with bpy.context.temp_override(active_object=arm, object=arm):
        bpy.ops.object.mode_set(mode="POSE")
    for area in bpy.context.window.screen.areas:
        if area.type == "VIEW_3D":
            area.type = "PROPERTIES"
        elif area.type == "OUTLINER":
            area.type = "VIEW_3D"
    return None


def show_bone_tab():
    # The Bone tab exists once the editors have been drawn with the armature active.
    bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)
    for area in bpy.context.window.screen.areas:
        if area.type == "PROPERTIES":
            area.spaces.active.context = "BONE"
        elif area.type == "VIEW_3D":
            area.spaces.active.region_3d.view_perspective = "ORTHO"
            area.spaces.active.overlay.show_overlays = True
            window_region = next(r for r in area.regions if r.type == "WINDOW")
            with bpy.context.temp_override(area=area, region=window_region):
                bpy.ops.view3d.view_all()
    return None


def shoot():
    bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)
    bpy.ops.screen.screenshot(filepath=os.path.abspath(OUT))
    bpy.ops.wm.quit_blender()
    return None


bpy.app.timers.register(setup, first_interval=0.5)
bpy.app.timers.register(show_bone_tab, first_interval=2.0)
bpy.app.timers.register(shoot, first_interval=4.0)
