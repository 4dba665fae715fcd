"""The small scenes the Blender tests build and render: a tipped camera, a few holes, a 5-dioptre prism
(PLATE); the camera and prism of the collimator scenes (COLLIMATORS, each test adds its [collimators]); the
same camera untipped before the same holes, all open, with no optic (CAMERA_AND_HOLES: a test adds its part).

240 x 200 px, holes ~8 px across; each test file adds its own title and [render] block.
"""

PLATE = """
[camera]
focal_length_mm = 50.0
reduction = 2.0
sensor_mm = 24.0
resolution_px = [240, 200]
tip_deg = 1.5
tip_azimuth_deg = 30.0
[plate]
pitch_mm = 4.0
holes_per_semidiagonal = 3
hole_diameter_mm = 1.6
keep_every = { III = 3 }
[prism]
power_prism_dioptres = 5.0
refractive_index = 1.5
base_azimuth_deg = 200.0
distance_mm = 10.0
axial_thickness_mm = 3.0
"""

CAMERA_AND_HOLES = """
[camera]
focal_length_mm = 50.0
reduction = 2.0
sensor_mm = 24.0
resolution_px = [240, 200]
[plate]
pitch_mm = 4.0
holes_per_semidiagonal = 3
hole_diameter_mm = 1.6
"""

COLLIMATORS = """
[camera]
focal_length_mm = 50.0
sensor_mm = 24.0
resolution_px = [240, 200]
tip_deg = 1.0
tip_azimuth_deg = 120.0
[prism]
apex_deg = 2.0
refractive_index = 1.5
base_azimuth_deg = 100.0
distance_mm = 10.0
axial_thickness_mm = 3.0
"""
