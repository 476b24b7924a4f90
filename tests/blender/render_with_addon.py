# SPDX-License-Identifier: Apache-2.0
# Run by Blender: a tiny scene rendered to OpenEXR MultiLayer with the fhdenoise add-on on;
# the saved frame must come out denoised. Arguments after "--": OUT_DIR [module|cli FHDENOISE]
import sys

import bpy

args = sys.argv[sys.argv.index("--") + 1:]
out_dir, how = args[0], args[1]
bpy.ops.wm.read_factory_settings(use_empty=True)
import fhdenoise_addon  # noqa: E402  (on PYTHONPATH)

fhdenoise_addon.register()
scene = bpy.context.scene
bpy.ops.mesh.primitive_plane_add(size=6)
bpy.ops.mesh.primitive_uv_sphere_add(radius=0.8, location=(0, 0, 0.8))
light = bpy.data.objects.new("Light", bpy.data.lights.new("Light", "AREA"))
light.data.energy = 300
light.location = (1, -1, 3)
scene.collection.objects.link(light)
cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
cam.location, cam.rotation_euler = (0, -5, 2), (1.2, 0, 0)
scene.collection.objects.link(cam)
scene.camera = cam
r = scene.render
r.engine = "CYCLES"
r.resolution_x, r.resolution_y, r.resolution_percentage = 64, 48, 100
scene.cycles.samples = 1
scene.cycles.use_denoising = False
vl = scene.view_layers[0]
for p in ("normal", "position", "z", "diffuse_direct", "diffuse_indirect", "diffuse_color"):
    setattr(vl, "use_pass_" + p, True)
vl.cycles.denoising_store_passes = True
r.image_settings.file_format = "OPEN_EXR_MULTILAYER"
r.filepath = out_dir + "/frame_"
scene.frame_start = scene.frame_end = 1
scene.fhdenoise.radius = 6
if how == "cli":
    scene.fhdenoise.executable = args[2]
    sys.modules["fhdenoise"] = None  # no module: the add-on falls back to the command line
bpy.ops.render.render(animation=True)
print("ADDON_RENDER_DONE")
