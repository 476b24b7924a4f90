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
#include <fhd/io/exr.hpp>
#include <fhd/io/layouts.hpp>
#include <fhd/io/metrics.hpp>
#include <fhd/io/sequence.hpp>
#include <fhd/progressive.hpp>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "app.hpp"
#include "json.hpp"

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

namespace {
std::string rolesJson(const io::Binding& b) {
  std::ostringstream j;
  j << "{";
  bool first = true;
  for (const auto& [role, src] : b.roles) {
    j << (first ? "" : ", ") << io::jsonString(roleName(role)) << ": "
      << io::jsonString(src.describe());
    first = false;
  }
  j << "}";
  return j.str();
}

// The roles, notes and filter of one view layer, as JSON members (no braces).
std::string viewJson(const View& v, const Options& o) {
  std::ostringstream j;
  j << "\"roles\": " << rolesJson(v.binding) << ", \"missing\": [";
  bool first = true;
  for (Role r : kAllRoles)
    if (!v.binding.roles.count(r)) {
      j << (first ? "" : ", ") << io::jsonString(roleName(r));
      first = false;
    }
  j << "], \"notes\": [";
  for (std::size_t i = 0; i < v.binding.notes.size(); ++i)
    j << (i ? ", " : "") << io::jsonString(v.binding.notes[i]);
  j << "], \"output\": " << io::jsonString(v.binding.outputLayer)
    << ", \"samples\": " << v.stack.samples
    << ", \"filter\": " << io::jsonString(planComponents(v.stack).summary())
    << ", \"params\": " << io::jsonString(effectiveParams(o, v.binding).describe());
  return j.str();
}
}  // namespace

int runInfo(const std::string& path, Options& o) {
  Loaded l = load(path, o);
  const View& v0 = l.views[0];
  const auto& f = l.file;
  std::string fovSource;
  io::headerFovDegrees(f.parts[v0.binding.beautyPart].spec, &fovSource);
  const auto& spec0 = f.parts[v0.binding.outputPart].spec;
  if (o.json) {
    std::ostringstream j;
    j << "{\"file\": " << io::jsonString(path) << ", \"width\": " << v0.stack.width
      << ", \"height\": " << v0.stack.height
      << ", \"layout\": " << io::jsonString(v0.binding.layout) << ", \"parts\": [";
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
    j << "], " << viewJson(v0, o) << ", \"view_layers\": [";
    for (std::size_t i = 0; i < l.views.size(); ++i)
      j << (i ? ", " : "") << "{\"name\": " << io::jsonString(l.views[i].name) << ", "
        << viewJson(l.views[i], o) << "}";
    j << "], \"denoised\": [";
    for (std::size_t i = 0; i < l.denoisedBefore.size(); ++i)
      j << (i ? ", " : "") << io::jsonString(l.denoisedBefore[i]);
    j << "], \"fov_degrees\": " << io::jsonNumber(v0.stack.fovDegrees)
      << ", \"fov_source\": " << io::jsonString(fovSource) << "}\n";
    std::cout << j.str();
    return 0;
  }
  std::printf("%s: %dx%d, %zu part(s), layout %s\n", path.c_str(), v0.stack.width, v0.stack.height,
              f.parts.size(), v0.binding.layout.c_str());
  for (std::size_t i = 0; i < f.parts.size(); ++i) {
    const auto& s = f.parts[i].spec;
    std::printf("  part %zu%s%s: %dx%d at (%d,%d), display %dx%d, %d channels\n", i,
                f.parts[i].name.empty() ? "" : " ", f.parts[i].name.c_str(), s.width, s.height, s.x,
                s.y, s.full_width, s.full_height, s.nchannels);
  }
  if (!l.denoisedBefore.empty())
    std::printf("already denoised by fhdenoise %s: %s\n",
                spec0.get_string_attribute("fhdenoise:version", "?").c_str(),
                spec0.get_string_attribute("fhdenoise:denoised").c_str());
  if (l.views.size() > 1 || !v0.name.empty()) {
    std::string names;
    for (const View& v : l.views) names += (names.empty() ? "" : ", ") + v.name;
    std::printf("view layers: %s\n", names.c_str());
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
    for (const View& v : l.views)
      for (const auto& [r, src] : v.binding.roles)
        for (int x : src.layers)
          if (&f.layers[x] == &L) role += (role.empty() ? "" : ", ") + std::string(roleName(r));
    std::printf("  %-36s %-8s %-6s %s\n", L.name.empty() ? "(bare)" : L.name.c_str(), chans.c_str(),
                s.channelformat(L.channels[0]).c_str(), role.empty() ? "" : ("-> " + role).c_str());
  }
  for (const View& v : l.views) {
    if (v.name.empty())
      std::printf("roles:\n");
    else
      std::printf("view layer %s: roles\n", v.name.c_str());
    for (Role r : kAllRoles) {
      auto it = v.binding.roles.find(r);
      std::printf("  %-19s %s\n", roleName(r),
                  it == v.binding.roles.end() ? "(missing)" : it->second.describe().c_str());
    }
    std::printf("  %-19s %s\n", "(result to)",
                v.binding.outputLayer.empty() ? "R,G,B" : v.binding.outputLayer.c_str());
    std::printf("samples per pixel: %s\n", v.stack.samples > 0
                                               ? std::to_string(v.stack.samples).c_str()
                                               : "not in the header (taken as 1; --spp sets it)");
    std::printf("filter: %s\n", planComponents(v.stack).summary().c_str());
    for (const auto& n : v.binding.notes) std::printf("note: %s\n", n.c_str());
  }
  if (v0.stack.fovDegrees > 0)
    std::printf("field of view: %.4g degrees, from the header's %s\n", v0.stack.fovDegrees,
                fovSource.c_str());
  else
    std::printf("field of view: not in the header; estimated from position and depth\n");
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
