"""Measure a render folder like a calibration laboratory measures a negative.

``inputs`` reads and checks ``before.exr``, ``after.exr`` and ``scene.json``;
``blobs`` finds the hole images and their sub-pixel intensity centroids;
``labels`` names the before images from their own geometry and matches each
to its after image; ``distortion`` turns the matched positions into Washer's
quantities (r_m, r_p, D_r, t, D_t, f tan eps0); ``measure`` runs the chain and
sets the exact trace's truth beside every measurement; ``opencv_fit`` fits
OpenCV's distortion models to the measured before/after centroids;
``synthetic`` paints exact-area-coverage hole images for tests without Blender;
``truth`` tabulates the exact trace's truth of every target (``prismlab truth``).

This layer never imports ``bpy`` or ``prismlab.blender``: it meets the
renderer only through the files on disk.  Pixel coordinates follow OpenCV
(``prismlab.scene.frames``).
"""
