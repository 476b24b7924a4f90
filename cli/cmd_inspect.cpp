// SPDX-License-Identifier: Apache-2.0
// `fhdenoise info`, `devices` and `compare`.
#include <OpenImageIO/filesystem.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fhd/denoiser.hpp>
#include <fhd/device.hpp>
#include <fhd/error.hpp>
#include <fhd/progressive.hpp>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "app.hpp"
#include "exr_io.hpp"
#include "json.hpp"
#include "layouts.hpp"
#include "metrics.hpp"
#include "sequence.hpp"

namespace fhd::cli {

int runCompare(const std::string& test, const std::string& ref, const std::string& layer,
               const std::string& refLayer, const Options& o) {
  const AovStack x = loadBeauty(test, layer, o);
  const io::Metrics m = compareFiles(test, x.at(Role::Beauty).data, x.width, x.height, ref,
                                     refLayer.empty() ? layer : refLayer, o);
  if (o.json) {
    std::cout << "{\"test\": " << io::jsonString(test) << ", \"ref\": " << io::jsonString(ref)
              << ", \"width\": " << x.width << ", \"height\": " << x.height
              << ", \"metrics\": " << metricsJson(m) << "}\n";
  } else {
    std::printf(
        "%s vs %s (%dx%d): SSIM %.4f  PSNR %.2f dB  relMSE %.5g  SMAPE %.5g  non-finite %lld\n",
        test.c_str(), ref.c_str(), x.width, x.height, m.ssim, m.psnr, m.relmse, m.smape,
        m.nonFinite);
  }
  return 0;
}

int runInfo(const std::string& path, Options& o) {
  Loaded l = load(path, o);
  const Params p = effectiveParams(o, l.binding);
  const ComponentPlan plan = planComponents(l.stack);
  const auto& f = l.file;
  std::string fovSource;
  io::headerFovDegrees(f.parts[l.binding.beautyPart].spec, &fovSource);
  if (o.json) {
    std::ostringstream j;
    j << "{\"file\": " << io::jsonString(path) << ", \"width\": " << l.stack.width
      << ", \"height\": " << l.stack.height << ", \"layout\": " << io::jsonString(l.binding.layout)
      << ", \"parts\": [";
    for (std::size_t i = 0; i < f.parts.size(); ++i) {
      const auto& s = f.parts[i].spec;
      j << (i ? ", " : "") << "{\"name\": " << io::jsonString(f.parts[i].name)
        << ", \"width\": " << s.width << ", \"height\": " << s.height << ", \"x\": " << s.x
        << ", \"y\": " << s.y << ", \"channels\": [";
      for (int c = 0; c < s.nchannels; ++c)
        j << (c ? ", " : "") << "{\"name\": " << io::jsonString(s.channelnames[c])
          << ", \"type\": " << io::jsonString(s.channelformat(c).c_str()) << "}";
      j << "]}";
    }
    j << "], \"roles\": {";
    bool first = true;
    for (const auto& [role, src] : l.binding.roles) {
      j << (first ? "" : ", ") << io::jsonString(roleName(role)) << ": "
        << io::jsonString(src.describe());
      first = false;
    }
    j << "}, \"missing\": [";
    first = true;
    for (Role r : kAllRoles)
      if (!l.binding.roles.count(r)) {
        j << (first ? "" : ", ") << io::jsonString(roleName(r));
        first = false;
      }
    j << "], \"notes\": [";
    for (std::size_t i = 0; i < l.binding.notes.size(); ++i)
      j << (i ? ", " : "") << io::jsonString(l.binding.notes[i]);
    j << "], \"samples\": " << l.stack.samples
      << ", \"fov_degrees\": " << io::jsonNumber(l.stack.fovDegrees)
      << ", \"fov_source\": " << io::jsonString(fovSource)
      << ", \"filter\": " << io::jsonString(plan.summary())
      << ", \"params\": " << io::jsonString(p.describe()) << "}\n";
    std::cout << j.str();
    return 0;
  }
  std::printf("%s: %dx%d, %zu part(s), layout %s\n", path.c_str(), l.stack.width, l.stack.height,
              f.parts.size(), l.binding.layout.c_str());
  for (std::size_t i = 0; i < f.parts.size(); ++i) {
    const auto& s = f.parts[i].spec;
    std::printf("  part %zu%s%s: %dx%d at (%d,%d), display %dx%d, %d channels\n", i,
                f.parts[i].name.empty() ? "" : " ", f.parts[i].name.c_str(), s.width, s.height, s.x,
                s.y, s.full_width, s.full_height, s.nchannels);
  }
  std::printf("layers:\n");
  for (const auto& L : f.layers) {
    const auto& s = f.parts[L.part].spec;
    std::string chans;
    for (int c : L.channels) {
      const std::string& n = s.channelnames[c];
      auto d = n.rfind('.');
      chans += (chans.empty() ? "" : ",") + (d == std::string::npos ? n : n.substr(d + 1));
    }
    std::string role;
    for (const auto& [r, src] : l.binding.roles)
      for (int x : src.layers)
        if (&f.layers[x] == &L) role += (role.empty() ? "" : ", ") + std::string(roleName(r));
    std::printf("  %-36s %-8s %-6s %s\n", L.name.empty() ? "(bare)" : L.name.c_str(), chans.c_str(),
                s.channelformat(L.channels[0]).c_str(), role.empty() ? "" : ("-> " + role).c_str());
  }
  std::printf("roles:\n");
  for (Role r : kAllRoles) {
    auto it = l.binding.roles.find(r);
    std::printf("  %-19s %s\n", roleName(r),
                it == l.binding.roles.end() ? "(missing)" : it->second.describe().c_str());
  }
  if (l.stack.fovDegrees > 0)
    std::printf("field of view: %.4g degrees, from the header's %s\n", l.stack.fovDegrees,
                fovSource.c_str());
  else
    std::printf("field of view: not in the header; estimated from position and depth\n");
  std::printf("samples per pixel: %s\n", l.stack.samples > 0
                                             ? std::to_string(l.stack.samples).c_str()
                                             : "not in the header (taken as 1; --spp sets it)");
  std::printf("filter: %s\n", plan.summary().c_str());
  for (const auto& n : l.binding.notes) std::printf("note: %s\n", n.c_str());
  return 0;
}

int runDevices(bool json) {
  const auto devs = listDevices();
  if (json) {
    std::cout << "[";
    for (std::size_t i = 0; i < devs.size(); ++i) {
      const auto& d = devs[i];
      std::cout << (i ? ", " : "") << "{\"index\": " << d.index
                << ", \"platform\": " << io::jsonString(d.platform)
                << ", \"name\": " << io::jsonString(d.name)
                << ", \"vendor\": " << io::jsonString(d.vendor)
                << ", \"version\": " << io::jsonString(d.version) << ", \"type\": "
                << io::jsonString(d.gpu   ? "gpu"
                                  : d.cpu ? "cpu"
                                          : "other")
                << ", \"compute_units\": " << d.computeUnits
                << ", \"global_memory\": " << d.globalMemory
                << ", \"local_memory\": " << d.localMemory << "}";
    }
    std::cout << "]\n";
    return 0;
  }
  for (const auto& d : devs)
    std::printf("%d: %s [%s] %s, %s, %u compute units, %.1f GiB, %llu KiB local (%s)\n", d.index,
                d.name.c_str(),
                d.gpu   ? "gpu"
                : d.cpu ? "cpu"
                        : "other",
                d.vendor.c_str(), d.version.c_str(), d.computeUnits,
                double(d.globalMemory) / (1 << 30), (unsigned long long)(d.localMemory / 1024),
                d.platform.c_str());
  return 0;
}

}  // namespace fhd::cli
