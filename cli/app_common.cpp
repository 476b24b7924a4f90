// SPDX-License-Identifier: Apache-2.0
// Loading files into AOV stacks with their roles, and comparing images.
#include <OpenImageIO/filesystem.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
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

// The library's error categories as exit codes (BSD sysexits.h, docs/cli.md).
int exitCodeOf(ErrorCode code) {
  switch (code) {
    case ErrorCode::InvalidArgument:
      return 64;
    case ErrorCode::BadInput:
      return 65;
    case ErrorCode::NoInput:
      return 66;
    case ErrorCode::UnsupportedDevice:
      return 69;
    case ErrorCode::KernelBuild:
      return 70;
    case ErrorCode::Internal:
      return 70;
    case ErrorCode::OutOfMemory:
      return 71;
    case ErrorCode::CannotCreate:
      return 73;
    case ErrorCode::Cancelled:
      return 130;
  }
  return 70;
}

// The library names parameters by their fields (Params::tauD); the command line by the
// options that set them (--tau-d).
std::string asOptions(std::string m) {
  m = io::withOptionNames(m, "--", '-');
  if (m.rfind("device ", 0) == 0) m = "--" + m + " (see fhdenoise devices)";
  return m;
}

std::map<std::string, std::string> parseMaps(const std::vector<std::string>& maps) {
  std::map<std::string, std::string> out;
  for (const auto& m : maps) {
    auto eq = m.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == m.size())
      throw Error(ErrorCode::InvalidArgument, "--map " + m + ": expected ROLE=LAYER");
    out[m.substr(0, eq)] = m.substr(eq + 1);
  }
  return out;
}

Loaded load(const std::string& path, const Options& o) {
  io::LoadOptions lo;
  lo.layout = o.layout;
  lo.maps = parseMaps(o.maps);
  lo.guides = o.guides == "primary" ? io::Guides::Primary : io::Guides::Denoising;
  lo.viewLayers = o.viewLayers;
  return io::loadFile(path, lo);
}

Params effectiveParams(const Options& o, const io::Binding& b) {
  return io::paramsFor(o.params, b);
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
