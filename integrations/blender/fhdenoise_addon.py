# SPDX-License-Identifier: Apache-2.0
# fhdenoise for Blender: after each rendered frame is saved as an OpenEXR MultiLayer file,
# it is denoised in place (every view layer, each under its own Combined; every other pass
# kept), through the fhdenoise Python module when Blender's Python can import it, else
# through the fhdenoise command line. Settings: Render Properties > fhdenoise.
#
# Install: Edit > Preferences > Add-ons > Install... and pick this file, or run Blender with
#   blender -b scene.blend --python-expr "import fhdenoise_addon; fhdenoise_addon.register()"
# with this folder on PYTHONPATH.
bl_info = {
    "name": "fhdenoise",
    "author": "fhdenoise",
    "version": (0, 1, 0),
    "blender": (3, 0, 0),
    "location": "Properties > Render > fhdenoise",
    "description": "Denoise every saved multilayer EXR frame with fhdenoise",
    "category": "Render",
}

import os
import shutil
import subprocess

import bpy
from bpy.app.handlers import persistent


class FhdenoiseSettings(bpy.types.PropertyGroup):
    enabled: bpy.props.BoolProperty(
        name="Denoise saved frames", default=True,
        description="Denoise each frame after it is saved as OpenEXR MultiLayer, in place")
    device: bpy.props.StringProperty(
        name="Device", default="",
        description="OpenCL device: an index, cpu, gpu or part of its name (empty: first GPU, "
                    "else the CPU)")
    radius: bpy.props.IntProperty(name="Radius", default=10, min=0, max=64,
                                  description="Filter window radius: (2r+1)^2 pixels")
    write_components: bpy.props.BoolProperty(
        name="Write components", default=False,
        description="Also write the filtered light components as <view layer>.fhdenoise_* passes")
    executable: bpy.props.StringProperty(
        name="Command line", default="fhdenoise", subtype="FILE_PATH",
        description="The fhdenoise program, used when the Python module cannot be imported")


def _module():
    try:
        import fhdenoise  # the Python module, when it is on Blender's Python path
        return fhdenoise if hasattr(fhdenoise, "denoise_file") else None
    except ImportError:
        return None


def denoise_in_place(path, settings):
    """Denoises `path` in place; returns how it was done ("module" or "command line")."""
    mod = _module()
    if mod is not None:
        kw = {"radius": settings.radius, "write_components": settings.write_components,
              "in_place": True}
        if settings.device:
            kw["device"] = settings.device
        mod.denoise_file(path, path, **kw)
        return "module"
    exe = shutil.which(bpy.path.abspath(settings.executable)) or bpy.path.abspath(settings.executable)
    cmd = [exe, path, "-o", path, "--in-place", "-q", "--radius", str(settings.radius)]
    if settings.device:
        cmd += ["--device", settings.device]
    if settings.write_components:
        cmd.append("--write-components")
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(p.stderr.strip() or f"fhdenoise exited {p.returncode}")
    return "command line"


@persistent
def _after_write(scene, *args):
    settings = scene.fhdenoise
    if not settings.enabled or scene.render.image_settings.file_format != "OPEN_EXR_MULTILAYER":
        return
    path = bpy.path.abspath(scene.render.frame_path(frame=scene.frame_current))
    if not os.path.exists(path):
        return
    try:
        how = denoise_in_place(path, settings)
        print(f"fhdenoise: denoised {path} ({how})")
    except Exception as e:  # a failed denoise leaves the frame as rendered
        print(f"fhdenoise: {path}: not denoised: {e}")


class RENDER_PT_fhdenoise(bpy.types.Panel):
    bl_label = "fhdenoise"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "render"
    bl_options = {"DEFAULT_CLOSED"}

    def draw_header(self, context):
        self.layout.prop(context.scene.fhdenoise, "enabled", text="")

    def draw(self, context):
        s = context.scene.fhdenoise
        col = self.layout.column()
        col.active = s.enabled
        col.prop(s, "device")
        col.prop(s, "radius")
        col.prop(s, "write_components")
        col.prop(s, "executable")
        col.label(text="Python module found" if _module() else "Using the command line")
        if context.scene.render.image_settings.file_format != "OPEN_EXR_MULTILAYER":
            col.label(text="Output format must be OpenEXR MultiLayer", icon="ERROR")


_classes = (FhdenoiseSettings, RENDER_PT_fhdenoise)


def register():
    for c in _classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.fhdenoise = bpy.props.PointerProperty(type=FhdenoiseSettings)
    if _after_write not in bpy.app.handlers.render_write:
        bpy.app.handlers.render_write.append(_after_write)


def unregister():
    if _after_write in bpy.app.handlers.render_write:
        bpy.app.handlers.render_write.remove(_after_write)
    del bpy.types.Scene.fhdenoise
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)


if __name__ == "__main__":
    register()
