# SPDX-License-Identifier: Apache-2.0
# Run by Blender: reads a multilayer EXR the way a compositor tree does (an Image node set to
# one view layer, its Image output into the Composite node) and writes what Blender sees as
# a plain float EXR, so that it can be compared with the file's channels.
#   blender -b --factory-startup -P bench/blender_reads_output.py -- IN.exr LAYER OUT.exr WxH
import sys

import bpy

path, layer, out = sys.argv[sys.argv.index("--") + 1:][:3]
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
img = bpy.data.images.load(path)
w, h = (int(v) for v in sys.argv[sys.argv.index("--") + 4].split("x"))
scene.render.resolution_x, scene.render.resolution_y = w, h
scene.render.resolution_percentage = 100
scene.use_nodes = True
tree = scene.node_tree
for n in list(tree.nodes):
    tree.nodes.remove(n)
node = tree.nodes.new("CompositorNodeImage")
node.image = img
node.layer = layer
comp = tree.nodes.new("CompositorNodeComposite")
comp.use_alpha = True
sock = node.outputs.get("Combined") or node.outputs.get("Image")
tree.links.new(sock, comp.inputs["Image"])
scene.view_settings.view_transform = "Standard"
s = scene.render.image_settings
s.file_format = "OPEN_EXR"
s.color_depth = "32"
s.color_mode = "RGBA"
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
print("BLENDER_READ", path, layer, "->", out)
