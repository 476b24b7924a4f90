// SPDX-License-Identifier: Apache-2.0
// Loading files into AOV stacks with their roles, and comparing images.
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

std::map<std::string, std::string> parseMaps(const std::vector<std::string>& maps) {
  std::map<std::string, std::string> out;
  for (const auto& m : maps) {
    auto eq = m.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == m.size())
      throw Error(ErrorCode::Usage, "--map " + m + ": expected ROLE=LAYER");
    out[m.substr(0, eq)] = m.substr(eq + 1);
  }
  return out;
}

Loaded load(const std::string& path, const Options& o) {
  Loaded l;
  l.file = io::readExr(path);
  l.binding = io::bindRoles(l.file, o.layout, parseMaps(o.maps),
                            o.guides == "primary" ? io::Guides::Primary : io::Guides::Denoising);
  l.stack = io::buildStack(l.file, l.binding);
  return l;
}

// Blender's denoising normal follows mirrors while Position stops at them: comparing the
// two would mix vertices, so the vertex test then compares the denoising depth alone.
Params effectiveParams(const Options& o, const io::Binding& b) {
  Params p = o.params;
  auto n = b.roles.find(Role::Normal), x = b.roles.find(Role::Position);
  if (p.vertex == Vertex::Auto && n != b.roles.end() && x != b.roles.end() &&
      n->second.fromDenoisingPass && !x->second.fromDenoisingPass)
    p.vertex = Vertex::Depth;
  return p;
}

// The beauty (or `layer`) of an EXR file as RGB floats.
AovStack loadBeauty(const std::string& path, const std::string& layer, const Options& o) {
  Options q = o;
  q.maps.clear();
  if (!layer.empty()) q.maps.push_back("beauty=" + layer);
  const io::ExrFile f = io::readExr(path);
  const io::Binding b = io::bindRoles(f, "auto", parseMaps(q.maps), io::Guides::Primary);
  io::Binding only = b;
  only.roles = {{Role::Beauty, b.roles.at(Role::Beauty)}};
  return io::buildStack(f, only);
}

io::Metrics compareFiles(const std::string& test, const std::vector<float>& x, int w, int h,
                         const std::string& ref, const std::string& refLayer, const Options& o) {
  const AovStack r = loadBeauty(ref, refLayer, o);
  if (r.width != w || r.height != h)
    throw Error(ErrorCode::BadInput, test + " is " + std::to_string(w) + "x" + std::to_string(h) +
                                         " but the reference " + ref + " is " +
                                         std::to_string(r.width) + "x" + std::to_string(r.height));
  return io::computeMetrics(x, r.at(Role::Beauty).data, w, h);
}

std::string metricsJson(const io::Metrics& m) {
  std::ostringstream j;
  j << "{\"ssim\": " << io::jsonNumber(m.ssim) << ", \"psnr\": " << io::jsonNumber(m.psnr)
    << ", \"relmse\": " << io::jsonNumber(m.relmse) << ", \"smape\": " << io::jsonNumber(m.smape)
    << ", \"nonfinite\": " << m.nonFinite << "}";
  return j.str();
}

}  // namespace fhd::cli
