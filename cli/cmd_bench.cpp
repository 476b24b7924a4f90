// SPDX-License-Identifier: Apache-2.0
// `fhdenoise bench`: times the engine pass (upload to download, kernel builds excluded) and
// each stage from OpenCL profiling events: one warm-up, then N runs; min, median and max.
#include <algorithm>
#include <cstdio>
#include <fhd/error.hpp>
#include <fstream>
#include <iostream>
#include <sstream>

#include "app.hpp"
#include "json.hpp"

namespace fhd::cli {
namespace {

// Nearest-neighbour resampling of every plane: a stack of any size with real statistics.
AovStack resample(const AovStack& s, int w, int h) {
  AovStack o;
  o.width = w, o.height = h, o.fovDegrees = s.fovDegrees;
  for (const auto& [role, p] : s.planes) {
    Plane& q = o.set(role, p.channels);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const std::size_t src = std::size_t(y * s.height / h) * s.width + x * s.width / w;
        for (int c = 0; c < p.channels; ++c)
          q.data[(std::size_t(y) * w + x) * p.channels + c] = p.data[src * p.channels + c];
      }
  }
  return o;
}

struct Stats {
  double min, median, max;
};
Stats stats(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return {v.front(), v[v.size() / 2], v.back()};
}

}  // namespace

int runBench(const BenchOptions& b, Options& o) {
  if (b.runs < 1) throw Error(ErrorCode::Usage, "--runs must be at least 1");
  Loaded l = load(b.input, o);
  AovStack stack = l.stack;
  if (!b.size.empty()) {
    int w = 0, h = 0;
    char x = 0;
    std::istringstream in(b.size);
    if (!(in >> w >> x >> h) || (x != 'x' && x != 'X') || w < 8 || h < 8 || w > 16384 || h > 16384)
      throw Error(ErrorCode::Usage, "--size " + b.size + ": expected WxH, e.g. 1280x720");
    stack = resample(l.stack, w, h);
  }
  const Params params = effectiveParams(o, l.binding);
  validateParams(params);
  const DeviceInfo dev = selectDevice(o.device);
  Denoiser dn(dev);
  dn.setParams(params);
  dn.commit();
  dn.execute(stack);  // warm-up: builds the kernels, allocates the buffers
  std::vector<double> total;
  std::map<std::string, std::vector<double>> stages;
  for (int i = 0; i < b.runs; ++i) {
    const Result r = dn.execute(stack);
    total.push_back(r.totalMs);
    for (const auto& [k, v] : r.stageMs) stages[k].push_back(v);
  }
  const std::size_t planes = planComponents(stack).entries.size();
  const Stats t = stats(total);
  std::ostringstream j;
  j << "{\"version\": " << io::jsonString(version()) << ", \"device\": " << io::jsonString(dev.name)
    << ", \"platform\": " << io::jsonString(dev.platform)
    << ", \"compute_units\": " << dev.computeUnits << ", \"input\": " << io::jsonString(b.input)
    << ", \"width\": " << stack.width << ", \"height\": " << stack.height
    << ", \"planes\": " << planes << ", \"params\": " << io::jsonString(params.describe())
    << ", \"runs\": " << b.runs << ", \"engine_ms\": {\"min\": " << io::jsonNumber(t.min)
    << ", \"median\": " << io::jsonNumber(t.median) << ", \"max\": " << io::jsonNumber(t.max)
    << "}, \"stages_ms\": {";
  std::printf("fhdenoise bench: %dx%d, %zu planes, device %d: %s (%s, %u compute units)\n",
              stack.width, stack.height, planes, dev.index, dev.name.c_str(), dev.platform.c_str(),
              dev.computeUnits);
  std::printf("params: %s\nruns: %d after one warm-up\n\n%-12s %10s %10s %10s\n",
              params.describe().c_str(), b.runs, "ms", "min", "median", "max");
  std::printf("%-12s %10.2f %10.2f %10.2f\n", "engine pass", t.min, t.median, t.max);
  bool first = true;
  for (const auto& [k, v] : stages) {
    const Stats s = stats(v);
    std::printf("  %-10s %10.2f %10.2f %10.2f\n", k.c_str(), s.min, s.median, s.max);
    j << (first ? "" : ", ") << io::jsonString(k) << ": {\"min\": " << io::jsonNumber(s.min)
      << ", \"median\": " << io::jsonNumber(s.median) << ", \"max\": " << io::jsonNumber(s.max)
      << "}";
    first = false;
  }
  j << "}}\n";
  if (b.json == "-")
    std::cout << j.str();
  else if (!b.json.empty() && !(std::ofstream(b.json) << j.str()))
    throw Error(ErrorCode::CannotCreate, b.json + ": cannot write the JSON report");
  return 0;
}

}  // namespace fhd::cli
