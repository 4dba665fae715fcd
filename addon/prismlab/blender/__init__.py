"""Blender layer: scene -> bpy scene -> Cycles exposures (the only layer that imports ``bpy``).

``scene`` builds the plate or collimators, the copying camera and the prism;
``render`` renders the before/after exposures into EXR files and ``scene.json``;
``settings`` holds the one table of Cycles settings; ``compat`` the differences between Blender versions;
``exr`` stamps the EXR headers (pure Python); ``ui/`` is the "Prism Effect" panel (props, ops, panel).
"""
