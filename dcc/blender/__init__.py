"""celwater stages in Blender, as an add-on (a Blender 4.2+ extension: blender_manifest.toml):
File > Import > "celwater stage (.usda)" runs celwater_blender.import_stage on the stage chosen,
with its options, reports what it did in the info bar, and is one undo step. A stage the helper
refuses (ImportError naming the fix) or an import that fails is reported as an error and leaves
the scene as it was.

Install: Edit > Preferences > Get Extensions > Install from Disk… with the zip that
scripts/build-blender-addon.py makes (or drop the zip onto Blender's window)."""

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from . import celwater_blender


def summary(path, result):
    """One line for the info bar: what import_stage did."""
    import os
    cel = ", ".join(f"{c['material']} ({c['model']})" for c in result["cel"]) or "none"
    return (f"celwater: {os.path.basename(path)}: {len(result['objects'])} objects, "
            f"{len(result['sequences'])} image sequences, {len(result['placements'])} keyed placements, "
            f"{len(result['converted'])} colours converted, cel look: {cel}")


class IMPORT_SCENE_OT_celwater_stage(bpy.types.Operator, ImportHelper):
    """Import a celwater stage (NAME.usda) with its cel look, texture sequences and placements"""
    bl_idname = "import_scene.celwater_stage"
    bl_label = "Import celwater stage"
    bl_options = {"REGISTER", "UNDO", "PRESET"}

    filename_ext = ".usda"
    filter_glob: StringProperty(default="*.usda", options={"HIDDEN"})
    frame_range: BoolProperty(name="Set Frame Range", default=True,
                              description="Make the scene's frame range the stage's")
    set_camera: BoolProperty(name="Set Scene Camera", default=True,
                             description="Make the stage's ShotCam the scene camera")
    look: EnumProperty(name="Look", default="cel",
                       items=[("cel", "Cel look", "celwater's own shading, as in its preview"),
                              ("preview_surface", "UsdPreviewSurface",
                               "The stage's UsdPreviewSurface as Blender imports it")],
                       description="The materials' active output (the other stays in the material)")
    scale: FloatProperty(name="Scale", default=1.0, min=1e-4, max=1e4,
                         description="Scale of the imported scene")

    def execute(self, context):
        try:
            result = celwater_blender.import_stage(self.filepath, scale=self.scale,
                                                   frame_range=self.frame_range,
                                                   set_camera=self.set_camera, look=self.look)
        except (ImportError, OSError, RuntimeError, ValueError) as e:
            self.report({"ERROR"}, f"celwater: {e}")
            return {"CANCELLED"}
        self.report({"INFO"}, summary(self.filepath, result))
        return {"FINISHED"}


def menu_import(self, context):
    self.layout.operator(IMPORT_SCENE_OT_celwater_stage.bl_idname, text="celwater stage (.usda)")


def register():
    bpy.utils.register_class(IMPORT_SCENE_OT_celwater_stage)
    bpy.types.TOPBAR_MT_file_import.append(menu_import)


def unregister():
    bpy.types.TOPBAR_MT_file_import.remove(menu_import)
    bpy.utils.unregister_class(IMPORT_SCENE_OT_celwater_stage)
