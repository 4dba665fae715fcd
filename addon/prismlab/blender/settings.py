"""The metrology settings of Cycles in one table: ``prismlab.blender.scene.configure_cycles`` applies it,
``render_settings`` records it in scene.json.  Blender-free.

CPU, box filter of 1 px, fixed sample count and seed, no adaptive sampling, no denoiser, no clamping,
no light-path filtering, linear 32-bit float EXR.  The scene's own numbers (resolution, samples, seed,
threads) are set beside the table.
"""
from __future__ import annotations

from typing import Any

from ..scene.model import Scene

MAX_BOUNCES = 8
SAMPLING_PATTERN = "TABULATED_SOBOL"

# Blender data block (reached from a bpy Scene, see configure_cycles) -> attribute -> value, applied in
# this order (the image format before its colour depth).
SETTINGS: dict[str, dict[str, Any]] = {
    "render": {
        "engine": "CYCLES",
        "resolution_percentage": 100,
        "pixel_aspect_x": 1.0,
        "pixel_aspect_y": 1.0,
        "use_border": False,
        "film_transparent": False,
        "use_motion_blur": False,
        "use_persistent_data": False,
        "use_compositing": False,
        "use_sequencer": False,
        "dither_intensity": 0.0,
        "use_file_extension": False,
    },
    "image_settings": {
        "file_format": "OPEN_EXR",
        "color_mode": "RGB",
        "color_depth": "32",
        "exr_codec": "ZIP",
        "use_preview": False,
    },
    "cycles": {
        "device": "CPU",
        "use_animated_seed": False,
        "sample_offset": 0,
        "use_sample_subset": False,
        "sampling_pattern": SAMPLING_PATTERN,
        "scrambling_distance": 1.0,          # 1 = off: every pixel keeps its own full Owen scrambling
        "auto_scrambling_distance": False,
        "use_adaptive_sampling": False,
        "use_denoising": False,
        "use_preview_denoising": False,
        "pixel_filter_type": "BOX",
        "filter_width": 1.0,
        "use_light_tree": False,
        "use_guiding": False,
        "sample_clamp_direct": 0.0,
        "sample_clamp_indirect": 0.0,
        "blur_glossy": 0.0,
        "caustics_reflective": True,
        "caustics_refractive": True,
        "max_bounces": MAX_BOUNCES,
        "transmission_bounces": MAX_BOUNCES,
        "glossy_bounces": MAX_BOUNCES,
        "transparent_max_bounces": MAX_BOUNCES,
        "min_light_bounces": MAX_BOUNCES,
        "min_transparent_bounces": MAX_BOUNCES,
        "diffuse_bounces": 0,
        "volume_bounces": 0,
        "film_exposure": 1.0,
    },
    "view_layer_cycles": {
        "denoising_store_passes": False,
    },
    "view_settings": {
        "view_transform": "Standard",
        "look": "None",
        "exposure": 0.0,
        "gamma": 1.0,
        "use_curve_mapping": False,
    },
    "unit_settings": {
        "system": "METRIC",
        "scale_length": 1.0,
    },
}


def render_settings(scene: Scene, hole_segments: int,
                    windows: dict[str, int] | None = None) -> dict[str, Any]:
    """The Cycles settings that matter for metrology, as recorded in scene.json
    (``windows``: the number of windows of each exposure of a region render)."""
    r = scene.render
    cycles, image = SETTINGS["cycles"], SETTINGS["image_settings"]
    prism_shader = None
    if scene.prism is not None:
        prism_shader = "Glass BSDF (Fresnel)" if scene.prism.fresnel else "Refraction BSDF"
    return {
        "engine": SETTINGS["render"]["engine"],
        "device": cycles["device"],
        "samples": r.samples,
        "seed": r.seed,
        "threads": r.threads,
        "sampling_pattern": cycles["sampling_pattern"],
        "pixel_filter": cycles["pixel_filter_type"],
        "filter_width_px": cycles["filter_width"],
        "adaptive_sampling": cycles["use_adaptive_sampling"],
        "denoising": cycles["use_denoising"],
        "clamping": bool(cycles["sample_clamp_direct"] or cycles["sample_clamp_indirect"]),
        "max_bounces": cycles["max_bounces"],
        "diffuse_bounces": cycles["diffuse_bounces"],
        "view_transform": SETTINGS["view_settings"]["view_transform"],
        "exr": f"single-part scanline, channels {' '.join(image['color_mode'])} float{image['color_depth']}, "
               f"{image['exr_codec']} (lossless)",
        "units": "1 Blender unit = 1 m",
        "backlight_strength": r.backlight_strength,
        "hole_segments": hole_segments or None,
        "targets": "plate with polygonal holes, backlit" if scene.plate is not None
        else "World shader emitting within each collimator's cone (targets at infinity)",
        "prism_shader": prism_shader,
        "regions": r.regions,
        "windows": windows,
    }
