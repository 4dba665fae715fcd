"""Blender layer: spec -> bpy scene -> Cycles exposures (the only layer that imports ``bpy``).

``scene`` builds the plate or collimators, the copying camera and the prism;
``render`` renders the before/after exposures into EXR files and ``scene.json``;
``exr`` stamps the EXR headers (pure Python); ``ui`` is the "Prism Effect" panel.
"""
