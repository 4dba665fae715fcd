"""The Prism Effect operators and the presets menu: *Load scene file* fills the properties from a TOML
scene file (*Presets*: from one of the presets shipped with prismlab), *Save scene file* writes them back
(round trip), *Build scene* builds the 'before' or 'after' exposure in the current Blender scene, *Render
exposures* renders both into a folder.  Bad input reaches the user through the operator's report.
"""
from __future__ import annotations

from pathlib import Path

import bpy
from bpy.props import EnumProperty, StringProperty

from ...optics import checks
from ...outputs.atomic import write_text
from ...outputs.commit import default_out_dir
from ...scene import presets
from ...scene.errors import InputError
from ...scene.reader import dumps_toml, load
from .. import render, scene as builder
from .props import scene_from_props, set_props

class _Reporting:
    """Run ``act`` and turn bad input into the operator's error report."""

    def run(self, context) -> set[str]:
        try:
            message = self.act(context)
        except (InputError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, message)
        return {"FINISHED"}


class _SceneFileBrowser:
    """An operator on a scene file (TOML) chosen in Blender's file browser: the path, the filter, the browser."""

    filepath: StringProperty(subtype="FILE_PATH")
    filter_glob: StringProperty(default="*.toml", options={"HIDDEN"})

    def suggest_path(self, context) -> None:
        """Fill in ``filepath`` before the browser opens (nothing by default)."""

    def invoke(self, context, event):
        self.suggest_path(context)
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}


class PRISMLAB_OT_load_scene(_Reporting, _SceneFileBrowser, bpy.types.Operator):
    """Load a scene file (TOML) into the Prism Effect properties"""

    bl_idname = "prismlab.load_scene"
    bl_label = "Load scene file"

    def act(self, context) -> str:
        scene = load(self.filepath)
        set_props(context.scene.prismlab, scene, self.filepath)
        return f"Loaded {self.filepath}"

    execute = _Reporting.run


class PRISMLAB_OT_load_preset(_Reporting, bpy.types.Operator):
    """Load one of the preset scenes shipped with prismlab into the Prism Effect properties"""

    bl_idname = "prismlab.load_preset"
    bl_label = "Load preset"
    name: StringProperty(name="Preset", description="The preset's name (prismlab scenes)")

    def act(self, context) -> str:
        path = presets.preset_path(self.name)
        if not self.name or not path.is_file():
            raise InputError(f"{self.name}: no such preset (presets: {', '.join(presets.preset_names())})")
        set_props(context.scene.prismlab, load(path), str(path))
        return f"Loaded preset {self.name}"

    execute = _Reporting.run


class PRISMLAB_MT_presets(bpy.types.Menu):
    """The preset scenes, one entry each"""

    bl_idname = "PRISMLAB_MT_presets"
    bl_label = "Presets"

    def draw(self, context):
        for name in presets.preset_names(boards=False):  # the panel edits plate and collimator scenes
            self.layout.operator(PRISMLAB_OT_load_preset.bl_idname, text=name).name = name


class PRISMLAB_OT_save_scene(_Reporting, _SceneFileBrowser, bpy.types.Operator):
    """Save the Prism Effect properties as a scene file (TOML)"""

    bl_idname = "prismlab.save_scene"
    bl_label = "Save scene file"

    def suggest_path(self, context) -> None:
        if not self.filepath:
            self.filepath = context.scene.prismlab.scene_file or "scene.toml"

    def act(self, context) -> str:
        if not self.filepath:
            raise InputError("Save scene file: no file name given")
        props = context.scene.prismlab
        scene = scene_from_props(props)
        write_text(self.filepath, dumps_toml(scene))
        props.scene_file = self.filepath
        return f"Saved {self.filepath}"

    execute = _Reporting.run


class PRISMLAB_OT_build_scene(_Reporting, bpy.types.Operator):
    """Build the plate or collimators, the camera and the prism in the collection 'prismlab'"""

    bl_idname = "prismlab.build_scene"
    bl_label = "Build scene"
    bl_options = {"REGISTER", "UNDO"}
    exposure: EnumProperty(name="Exposure", items=[
        ("after", "After", "The scene as written: prism in place, camera tipped"),
        ("before", "Before", "No prism, no tipping"),
    ])

    def act(self, context) -> str:
        scene = scene_from_props(context.scene.prismlab)
        checks.check_scene(scene)
        builder.build(scene, self.exposure, context.scene)
        return f"Built the {self.exposure} exposure"

    execute = _Reporting.run


class PRISMLAB_OT_render_exposures(_Reporting, bpy.types.Operator):
    """Render the before and after exposures (EXR) and scene.json into the output folder"""

    bl_idname = "prismlab.render_exposures"
    bl_label = "Render exposures"

    def act(self, context) -> str:
        props = context.scene.prismlab
        scene = scene_from_props(props)
        if props.output_dir:
            out = Path(bpy.path.abspath(props.output_dir))
        else:
            out = default_out_dir(props.scene_file or "untitled.toml")
        done = render.render_scene(scene, out, props.force, props.scene_file, context.scene)
        return f"Rendered {done}"

    execute = _Reporting.run


CLASSES = (
    PRISMLAB_OT_load_scene,
    PRISMLAB_OT_load_preset,
    PRISMLAB_MT_presets,
    PRISMLAB_OT_save_scene,
    PRISMLAB_OT_build_scene,
    PRISMLAB_OT_render_exposures,
)
