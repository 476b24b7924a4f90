# SPDX-License-Identifier: Apache-2.0
# A small Blender scene rendered with two view layers, for fhdenoise's view-layer tests
# (data/crops/two_view_layers_1spp.exr): "ViewLayer" sees everything, "BG" the room without
# the spheres. Every pass fhdenoise reads is on in both; 1 sample per pixel, half float.
#
#   blender -b --factory-startup -P tools/blender/two_view_layers.py -- --out two.exr
#
# Options (after "--"): --out PATH, --res WxH (default 96x64), --spp N (1), --seed S (0).
import argparse
import sys

import bpy

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
ap = argparse.ArgumentParser()
ap.add_argument("--out", required=True)
ap.add_argument("--res", default="96x64")
ap.add_argument("--spp", type=int, default=1)
ap.add_argument("--seed", type=int, default=0)
args = ap.parse_args(argv)
W, H = (int(v) for v in args.res.lower().split("x"))

bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene


def material(name, colour, roughness=0.6, metallic=0.0, emission=0.0):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    b = m.node_tree.nodes["Principled BSDF"]
    b.inputs["Base Color"].default_value = (*colour, 1.0)
    b.inputs["Roughness"].default_value = roughness
    b.inputs["Metallic"].default_value = metallic
    if emission:
        b.inputs["Emission"].default_value = (1.0, 0.9, 0.8, 1.0)
        b.inputs["Emission Strength"].default_value = emission
    return m


def add(obj, mat, collection):
    obj.data.materials.append(mat)
    for c in obj.users_collection:
        c.objects.unlink(obj)
    collection.objects.link(obj)
    return obj


room = bpy.data.collections.new("Room")
props = bpy.data.collections.new("Spheres")
scene.collection.children.link(room)
scene.collection.children.link(props)

bpy.ops.mesh.primitive_plane_add(size=8, location=(0, 0, 0))
add(bpy.context.object, material("floor", (0.6, 0.55, 0.5)), room)
bpy.ops.mesh.primitive_plane_add(size=8, location=(0, 3, 2), rotation=(1.5708, 0, 0))
add(bpy.context.object, material("wall", (0.3, 0.4, 0.6)), room)
bpy.ops.mesh.primitive_plane_add(size=1.2, location=(0, 0, 3.5))
add(bpy.context.object, material("lamp", (0, 0, 0), emission=40.0), room)
bpy.ops.mesh.primitive_uv_sphere_add(radius=0.7, location=(-0.8, 0.5, 0.7))
add(bpy.context.object, material("gold", (0.9, 0.6, 0.2), roughness=0.25, metallic=1.0), props)
bpy.ops.object.shade_smooth()
bpy.ops.mesh.primitive_uv_sphere_add(radius=0.5, location=(0.9, -0.2, 0.5))
add(bpy.context.object, material("white", (0.8, 0.8, 0.8)), props)
bpy.ops.object.shade_smooth()

cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(cam)
cam.location = (0, -6, 2.2)
cam.rotation_euler = (1.35, 0, 0)
scene.camera = cam

r = scene.render
r.engine = "CYCLES"
r.resolution_x, r.resolution_y, r.resolution_percentage = W, H, 100
r.threads_mode = "FIXED"
r.threads = 2
c = scene.cycles
c.device = "CPU"
c.samples = args.spp
c.use_adaptive_sampling = False
c.use_denoising = False
c.seed = args.seed
c.sample_offset = 1 if args.spp == 1 else 0
c.sample_clamp_direct = 0.0
c.sample_clamp_indirect = 0.0
c.blur_glossy = 0.0

scene.view_layers[0].name = "ViewLayer"
bg = scene.view_layers.new("BG")
bg.layer_collection.children["Spheres"].exclude = True
for vl in scene.view_layers:
    for p in ["combined", "z", "normal", "position", "diffuse_direct", "diffuse_indirect",
              "diffuse_color", "glossy_direct", "glossy_indirect", "glossy_color",
              "transmission_direct", "transmission_indirect", "transmission_color", "emit",
              "environment"]:
        setattr(vl, "use_pass_" + p, True)
    vl.cycles.denoising_store_passes = True

s = r.image_settings
s.file_format = "OPEN_EXR_MULTILAYER"
s.color_depth = "16"
s.exr_codec = "ZIP"
r.use_compositing = False
r.use_sequencer = False
r.filepath = args.out
bpy.ops.render.render(write_still=True)
print("RENDER_DONE", args.out)
