// SPDX-License-Identifier: Apache-2.0
// Links fhdenoise::io: reads a Blender EXR, binds its roles, denoises the first view layer and
// writes the result back under its own names. Usage: read_and_denoise IN.exr OUT.exr
#include <cstdio>
#include <fhd/denoiser.hpp>
#include <fhd/io/exr.hpp>
#include <fhd/io/layouts.hpp>

int main(int argc, char** argv) {
  if (argc != 3) return 64;
  try {
    const fhd::io::ExrFile file = fhd::io::readExr(argv[1]);
    const auto views = fhd::io::viewLayers(file, "auto");
    const fhd::io::Binding b =
        fhd::io::bindRoles(file, "auto", {}, fhd::io::Guides::Primary, views[0]);
    const fhd::AovStack stack = fhd::io::buildStack(file, b);
    fhd::Denoiser dn(fhd::selectDevice("cpu"));
    dn.setParams(fhd::io::paramsFor(fhd::Params{}, b));
    dn.commit();
    const fhd::Result r = dn.execute(stack);
    fhd::io::WriteSpec ws;
    ws.replace.push_back({b.outputPart, b.outputChannels, &r.beauty.data});
    fhd::io::writeExr(file, ws, argv[2]);
    std::printf("wrote %s: %s denoised (%dx%d)\n", argv[2], b.outputLayer.c_str(), r.width,
                r.height);
    return 0;
  } catch (const fhd::Error& e) {
    std::fprintf(stderr, "read_and_denoise: %s\n", e.what());
    return 1;
  }
}
