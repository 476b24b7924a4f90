// SPDX-License-Identifier: Apache-2.0
// `fhdenoise bench`: times the engine pass (upload to download, kernel builds excluded) and
// each stage from OpenCL profiling events: one warm-up, then N runs; min, median and max.
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fhd/error.hpp>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include "app.hpp"
#include "json.hpp"

namespace fhd::cli {
namespace {

// Nearest-neighbour resampling of every plane: a stack of any size with real statistics.
AovStack resample(const AovStack& s, int w, int h) {
  AovStack o;
  o.width = w, o.height = h, o.fovDegrees = s.fovDegrees;  // the same view, resampled
  o.samples = s.samples;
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

// The timings of one kernel set over the runs.
struct Timings {
  std::vector<double> total;
  std::map<std::string, std::vector<double>> stages, host;
  void add(const Result& r) {
    total.push_back(r.totalMs);
    for (const auto& [k, v] : r.stageMs) stages[k].push_back(v);
    for (const auto& [k, v] : r.hostMs) host[k].push_back(v);
  }
};

std::string statsJson(const Stats& s) {
  return "{\"min\": " + io::jsonNumber(s.min) + ", \"median\": " + io::jsonNumber(s.median) +
         ", \"max\": " + io::jsonNumber(s.max) + "}";
}

// Prints the table of one kernel set and returns its JSON object.
std::string report(const Timings& t, const char* title) {
  std::printf("\n%-12s %10s %10s %10s\n", title, "min", "median", "max");
  const Stats e = stats(t.total);
  std::printf("%-12s %10.2f %10.2f %10.2f\n", "engine pass", e.min, e.median, e.max);
  std::string j = "{\"engine_ms\": " + statsJson(e) + ", \"stages_ms\": {";
  bool first = true;
  for (const auto& [k, v] : t.stages) {
    const Stats s = stats(v);
    std::printf("  %-10s %10.2f %10.2f %10.2f\n", k.c_str(), s.min, s.median, s.max);
    j += (first ? "" : ", ") + io::jsonString(k) + ": " + statsJson(s);
    first = false;
  }
  // The host's steps, wall clock, in the same pass (the rest of it is the device's).
  j += "}, \"host_ms\": {";
  first = true;
  for (const auto& [k, v] : t.host) {
    const Stats s = stats(v);
    std::printf("  host %-5s %10.2f %10.2f %10.2f\n", k.c_str(), s.min, s.median, s.max);
    j += (first ? "" : ", ") + io::jsonString(k) + ": " + statsJson(s);
    first = false;
  }
  return j + "}}";
}

// How far two results are apart: the largest absolute difference, and the fraction of values
// (beauty and every component) off by more than 1e-4 relative (1e-7 absolute near zero).
struct Agreement {
  double maxAbs = 0, fractionOver = 0;
  std::size_t over = 0, values = 0;
};
Agreement agreement(const Result& a, const Result& b) {
  Agreement g;
  auto add = [&](const Plane& x, const Plane& y) {
    for (std::size_t i = 0; i < x.data.size() && i < y.data.size(); ++i) {
      const double e = std::fabs(double(x.data[i]) - y.data[i]);
      g.maxAbs = std::max(g.maxAbs, e);
      if (e > 1e-4 * std::max(1e-3, std::fabs(double(y.data[i])))) ++g.over;
      ++g.values;
    }
  };
  add(a.beauty, b.beauty);
  for (const auto& [role, plane] : b.components)
    if (a.components.count(role)) add(a.components.at(role), plane);
  g.fractionOver = g.values ? double(g.over) / double(g.values) : 0.0;
  return g;
}

// Peak resident memory of this process (PoCL's device buffers live in it too).
std::uint64_t peakHostBytes() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return std::uint64_t(u.ru_maxrss) * 1024;
}

// The two kernel sets agree when at most this fraction of values differ by more than 1e-4
// relative: a distance that sits at a tolerance can flip with the last bit of a rounding.
constexpr double kAgreementFraction = 0.002;

}  // namespace

int runBench(const BenchOptions& b, Options& o) {
  if (b.runs < 1) throw Error(ErrorCode::InvalidArgument, "--runs must be at least 1");
  Loaded l = load(b.input, o);
  View& view = l.views[0];  // the first view layer is timed
  AovStack stack = view.stack;
  if (!b.size.empty()) {
    int w = 0, h = 0;
    char x = 0;
    std::istringstream in(b.size);
    if (!(in >> w >> x >> h) || (x != 'x' && x != 'X') || w < 8 || h < 8 || w > 16384 || h > 16384)
      throw Error(ErrorCode::InvalidArgument, "--size " + b.size + ": expected WxH, e.g. 1280x720");
    stack = resample(view.stack, w, h);
    view.stack = AovStack{};  // the resampled copy is all that is needed from here on
  }
  const Params params = effectiveParams(o, view.binding);
  validateParams(params);
  const DeviceInfo dev = selectDevice(o.device);
  Denoiser dn(dev);
  dn.setParams(params);
  dn.commit();
  std::unique_ptr<Denoiser> naive;
  if (b.compareKernels) {
    Params np = params;
    np.kernels = KernelSet::Naive;
    naive = std::make_unique<Denoiser>(dev);
    naive->setParams(np);
    naive->commit();
  }
  // A baseline's parameters: the filter's options as given, with the baseline's changes.
  std::unique_ptr<Denoiser> base;
  Params baseParams = params;
  if (!b.baseline.empty()) {
    if (b.baseline == "previous") {
      baseParams.indirect = Indirect::Summed;
      baseParams.coarseScale = 1;
      baseParams.colorFilter = ColorFilter::None;
      baseParams.escaped = Escaped::Ignore;
      baseParams.refineRadius = 0, baseParams.refineIndirectRadius = 0;
      baseParams.kappa = 1.0f, baseParams.tauN = 0.3f, baseParams.tauX = 2.0f;
      baseParams.tauP = 0.0f, baseParams.kindStats = 0;
      baseParams.restoreMargin = -1.0f, baseParams.restoreGlossy = -1.0f;
      baseParams.emissionUnlit = 1.0f;
      baseParams.outlierBound = OutlierBound::Interval;
      baseParams.orientSigma = 0.0f, baseParams.seenGuide = 0.0f;
    } else {
      baseParams.similarity = Similarity::Geometry;
    }
    base = std::make_unique<Denoiser>(dev);
    base->setParams(baseParams);
    base->commit();
    base->execute(stack);  // its warm-up
  }
  // Warm-up: builds the kernels and allocates the buffers; with --compare-kernels its
  // results are compared (and kept, else dropped: at 8K a result is gigabytes).
  Result first = dn.execute(stack), firstNaive;
  const int tiles = first.tiles;
  const std::string set = nameOf(first.kernels);
  const std::uint64_t deviceBytes = first.deviceBytes;
  if (naive)
    firstNaive = naive->execute(stack);
  else
    first = Result{};
  Timings tf, tn, tb;
  for (int i = 0; i < b.runs; ++i) {  // interleaved, so that all see the same machine
    tf.add(dn.execute(stack));
    if (naive) tn.add(naive->execute(stack));
    if (base) tb.add(base->execute(stack));
    std::fprintf(stderr, "fhdenoise bench: run %d of %d: %.1f ms\n", i + 1, b.runs,
                 tf.total.back());
  }
  const std::size_t planes = planComponents(stack).entries.size();
  const std::uint64_t mib = 1024 * 1024;
  std::printf("fhdenoise bench: %dx%d, %zu planes, device %d: %s (%s, %u compute units)\n",
              stack.width, stack.height, planes, dev.index, dev.name.c_str(), dev.platform.c_str(),
              dev.computeUnits);
  std::printf("params: %s\n", params.describe().c_str());
  std::printf("kernels: %s, %d tile(s), %llu MiB of device buffers; peak host memory %llu MiB\n",
              set.c_str(), tiles, (unsigned long long)((deviceBytes + mib - 1) / mib),
              (unsigned long long)(peakHostBytes() / mib));
  std::printf("runs: %d after one warm-up%s%s\n", b.runs,
              naive ? ", interleaved with the naive kernels" : "",
              base ? (", interleaved with the baseline " + b.baseline).c_str() : "");
  std::ostringstream j;
  j << "{\"version\": " << io::jsonString(version()) << ", \"device\": " << io::jsonString(dev.name)
    << ", \"platform\": " << io::jsonString(dev.platform)
    << ", \"compute_units\": " << dev.computeUnits << ", \"input\": " << io::jsonString(b.input)
    << ", \"width\": " << stack.width << ", \"height\": " << stack.height
    << ", \"planes\": " << planes << ", \"params\": " << io::jsonString(params.describe())
    << ", \"kernels\": " << io::jsonString(set) << ", \"tiles\": " << tiles
    << ", \"device_bytes\": " << deviceBytes << ", \"peak_host_bytes\": " << peakHostBytes()
    << ", \"runs\": " << b.runs << ", ";
  const std::string main = report(tf, (set + " (ms)").c_str());
  j << main.substr(1, main.size() - 2);
  int rc = 0;
  if (base) {
    j << ", \"baseline\": {\"name\": " << io::jsonString(b.baseline)
      << ", \"params\": " << io::jsonString(baseParams.describe()) << ", "
      << report(tb, (b.baseline + " (ms)").c_str()).substr(1);
    const double ratio = stats(tf.total).median / stats(tb.total).median;
    // Each run's ratio to the baseline's run beside it: a machine whose speed drifts moves
    // both runs of a pair together.
    std::vector<double> pairs;
    for (std::size_t i = 0; i < tf.total.size(); ++i) pairs.push_back(tf.total[i] / tb.total[i]);
    const Stats pr = stats(pairs);
    std::printf("\nbaseline %s: %s\n", b.baseline.c_str(), baseParams.describe().c_str());
    std::printf(
        "these parameters take %.2fx the time of the baseline %s (median engine pass "
        "%.2f ms against %.2f ms); run by run, %.2fx (%.2fx to %.2fx)\n",
        ratio, b.baseline.c_str(), stats(tf.total).median, stats(tb.total).median, pr.median,
        pr.min, pr.max);
    j << ", \"ratio_to_baseline\": " << io::jsonNumber(ratio)
      << ", \"paired_ratio\": {\"min\": " << io::jsonNumber(pr.min)
      << ", \"median\": " << io::jsonNumber(pr.median) << ", \"max\": " << io::jsonNumber(pr.max)
      << "}";
  }
  if (naive) {
    j << ", \"naive\": " << report(tn, "naive (ms)");
    const double ratio = stats(tn.total).median / stats(tf.total).median;
    const Agreement g = agreement(first, firstNaive);
    const bool ok = g.fractionOver <= kAgreementFraction;
    std::printf("\n%s vs naive: %.2fx %s (median engine pass %.2f ms against %.2f ms)\n",
                set.c_str(), ratio >= 1.0 ? ratio : 1.0 / ratio, ratio >= 1.0 ? "faster" : "slower",
                stats(tf.total).median, stats(tn.total).median);
    std::printf(
        "agreement: max |difference| %.3g; %zu of %zu values (%.4f%%) differ by more than 1e-4 "
        "relative, at most %.1f%% allowed: %s\n",
        g.maxAbs, g.over, g.values, 100.0 * g.fractionOver, 100.0 * kAgreementFraction,
        ok ? "ok" : "DISAGREE");
    j << ", \"speedup\": " << io::jsonNumber(ratio)
      << ", \"agreement\": {\"max_abs\": " << io::jsonNumber(g.maxAbs)
      << ", \"fraction_over\": " << io::jsonNumber(g.fractionOver)
      << ", \"allowed_fraction\": " << io::jsonNumber(kAgreementFraction)
      << ", \"ok\": " << (ok ? "true" : "false") << "}";
    if (!ok) {
      std::fprintf(stderr, "fhdenoise bench: the %s and naive kernels disagree\n", set.c_str());
      rc = 1;
    }
  }
  j << "}\n";
  if (b.json == "-")
    std::cout << j.str();
  else if (!b.json.empty() && !(std::ofstream(b.json) << j.str()))
    throw Error(ErrorCode::CannotCreate, b.json + ": cannot write the JSON report");
  return rc;
}

}  // namespace fhd::cli
