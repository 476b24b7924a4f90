#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
# Cuts the test crops in data/crops from the suite renders, keeping every channel's pixel
# type (half or float) and the header: python3-openimageio (Debian) only.
import sys
import OpenImageIO as oiio

def crop(src, dst, x, y, w, h):
    inp = oiio.ImageInput.open(src)
    spec = inp.spec()
    formats = [spec.channelformat(c) for c in range(spec.nchannels)]
    px = inp.read_image(oiio.FLOAT)  # floats convert back to half losslessly
    inp.close()
    out_spec = oiio.ImageSpec(spec)
    out_spec.width, out_spec.height = w, h
    out_spec.full_width, out_spec.full_height = w, h
    out_spec.x = out_spec.y = out_spec.full_x = out_spec.full_y = 0
    out_spec.channelformats = tuple(formats)
    out = oiio.ImageOutput.create(dst)
    out.open(dst, out_spec)
    out.write_image(px[y:y + h, x:x + w, :].copy())
    out.close()

if __name__ == "__main__":
    if sys.argv[1] == "--frames":  # make_crops.py --frames DIR COUNT OUTDIR: room frames 0..COUNT-1
        frames, count, outdir = sys.argv[2], int(sys.argv[3]), sys.argv[4]
        for k in range(count):
            crop(f"{frames}/1spp_s{k}.exr", f"{outdir}/room_frame_s{k}.exr", 260, 150, 96, 96)
        sys.exit(0)
    suite, outdir = sys.argv[1], sys.argv[2]
    cuts = {"room": (260, 150, "ref1024"), "cornell-box": (208, 60, "ref1024"),
            "veach-mis": (272, 100, "ref8192")}
    for scene, (x, y, ref) in cuts.items():
        for name in ("1spp_s0", ref):
            crop(f"{suite}/{scene}/{name}.exr", f"{outdir}/{scene}_{name}.exr", x, y, 96, 96)
