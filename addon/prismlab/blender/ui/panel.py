"""The "Prism Effect" sidebar panel of the 3D viewport: the scene's properties and the operators' buttons."""
from __future__ import annotations

import bpy

from ...scene.model import SEMIDIAGONALS
from .ops import PRISMLAB_MT_presets, PRISMLAB_OT_build_scene, PRISMLAB_OT_load_scene, PRISMLAB_OT_render_exposures, PRISMLAB_OT_save_scene

class PRISMLAB_PT_panel(bpy.types.Panel):
    bl_idname = "PRISMLAB_PT_panel"
    bl_label = "Prism Effect"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Prism Effect"

    def draw(self, context):
        props = context.scene.prismlab
        layout = self.layout
        row = layout.row(align=True)
        row.operator(PRISMLAB_OT_load_scene.bl_idname, icon="FILE_FOLDER")
        row.operator(PRISMLAB_OT_save_scene.bl_idname, icon="FILE_TICK")
        layout.menu(PRISMLAB_MT_presets.bl_idname, icon="PRESET")
        layout.prop(props, "title")
        box = layout.box()
        box.label(text="Camera")
        for name in ("focal_length_mm", "sensor_mm", "resolution_px", "tip_deg", "tip_azimuth_deg"):
            box.prop(props, name)
        box = layout.box()
        box.prop(props, "targets", expand=True)
        if props.targets == "PLATE":
            for name in ("reduction", "pitch_mm", "holes_per_semidiagonal", "hole_diameter_mm", "thickness_mm"):
                box.prop(props, name)
            row = box.row(align=True)
            for s in SEMIDIAGONALS:
                row.prop(props, f"keep_every_{s}", text=s)
        else:
            box.prop(props, "angles_deg")
            box.prop(props, "diameter_arcmin")
            row = box.row(align=True)
            for s in SEMIDIAGONALS:
                row.prop(props, f"use_{s}", toggle=True)
        box = layout.box()
        box.prop(props, "use_prism")
        if props.use_prism:
            box.prop(props, "prism_by", expand=True)
            box.prop(props, "power_prism_dioptres" if props.prism_by == "POWER" else "apex_deg")
            for name in ("refractive_index", "base_azimuth_deg", "distance_mm", "axial_thickness_mm", "fresnel"):
                box.prop(props, name)
        box = layout.box()
        box.label(text="Render")
        for name in ("samples", "seed", "threads", "backlight_strength", "hole_segments", "regions", "output_dir", "force"):
            box.prop(props, name)
        row = layout.row(align=True)
        row.operator(PRISMLAB_OT_build_scene.bl_idname, text="Build before").exposure = "before"
        row.operator(PRISMLAB_OT_build_scene.bl_idname, text="Build after").exposure = "after"
        layout.operator(PRISMLAB_OT_render_exposures.bl_idname, icon="RENDER_STILL")


CLASSES = (PRISMLAB_PT_panel,)
