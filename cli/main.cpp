// SPDX-License-Identifier: Apache-2.0
// fhdenoise command line: an options struct filled by CLI11, library calls, an exit code.
#include <OpenImageIO/filesystem.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <unistd.h>
#include <fstream>
#include <csignal>
#include <chrono>
#include <cstdio>
#include <fhd/denoiser.hpp>
#include <fhd/device.hpp>
#include <fhd/error.hpp>
#include <fhd/progressive.hpp>
#include <iostream>
#include <map>
#include <sstream>

#include "exr_io.hpp"
#include "json.hpp"
#include "layouts.hpp"
#include "metrics.hpp"
#include "sequence.hpp"

namespace {
using namespace fhd;

const char* kExitCodes =
    "Exit codes: 0 ok, 1 --max-error exceeded, 64 usage, 65 bad input data, 66 cannot open input, 69 no OpenCL device,\n"
    "70 internal or kernel error, 73 cannot create output, 130/143 interrupted (SIGINT/SIGTERM).\n"
    "`fhdenoise INPUT -o OUTPUT` is short for `fhdenoise denoise INPUT -o OUTPUT`.";

struct Options {
  std::vector<std::string> inputs;
  std::string output;
  std::string device;
  std::string layout = "auto";
  std::vector<std::string> maps;
  std::string guides = "primary";
  bool passthrough = true;
  bool writeComponents = false;
  bool failOnNonFinite = false;
  bool verbose = false;
  bool json = false;
  Params params;
  bool useProgressive = false;
  ProgressiveParams progressive;
  std::string writeAccumulated;
  std::string writeDoublings;
  std::string frames;
  std::string jsonReport;  // --json FILE or - for a frame sequence
  bool skipExisting = false;
  bool continueOnError = false;
  std::string refPath;   // --ref: regression check against this reference
  double maxError = -1;  // --max-error on relMSE; < 0 = no check
};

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

struct Loaded {
  io::ExrFile file;
  io::Binding binding;
  AovStack stack;
};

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

std::string defaultOutput(const std::string& input) {
  std::string stem = OIIO::Filesystem::filename(input);
  const std::string ext = OIIO::Filesystem::extension(input);
  if (!ext.empty() && stem.size() > ext.size()) stem.resize(stem.size() - ext.size());
  return stem + ".denoised.exr";
}

void reportNonFinite(const std::string& path, const Result& r) {
  std::ostringstream s;
  long long total = 0, neg = 0;
  for (const auto& [role, st] : r.inputStats) {
    if (st.nonFinite) s << " " << roleName(role) << ": " << st.nonFinite;
    total += st.nonFinite;
    neg += st.negative;
  }
  if (total > 0)
    std::cerr << "fhdenoise: warning: " << path << ": " << total << " non-finite input samples ("
              << s.str().substr(1) << ") were excluded from every average\n";
  if (neg > 0)
    std::cerr << "fhdenoise: warning: " << path << ": " << neg
              << " negative input samples were excluded from every average\n";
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
    throw Error(ErrorCode::BadInput, test + " is " + std::to_string(w) + "x" +
                                         std::to_string(h) + " but the reference " + ref +
                                         " is " + std::to_string(r.width) + "x" +
                                         std::to_string(r.height));
  return io::computeMetrics(x, r.at(Role::Beauty).data, w, h);
}

std::string metricsJson(const io::Metrics& m) {
  std::ostringstream j;
  j << "{\"ssim\": " << io::jsonNumber(m.ssim) << ", \"psnr\": " << io::jsonNumber(m.psnr)
    << ", \"relmse\": " << io::jsonNumber(m.relmse) << ", \"smape\": " << io::jsonNumber(m.smape)
    << ", \"nonfinite\": " << m.nonFinite << "}";
  return j.str();
}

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
    std::printf("%s vs %s (%dx%d): SSIM %.4f  PSNR %.2f dB  relMSE %.5g  SMAPE %.5g  non-finite %lld\n",
                test.c_str(), ref.c_str(), x.width, x.height, m.ssim, m.psnr, m.relmse, m.smape,
                m.nonFinite);
  }
  return 0;
}

// --ref/--max-error: exit 1 when the result is further from the reference than allowed.
int regressionCheck(const Options& o, const std::string& out, const Result& r) {
  if (o.refPath.empty()) return 0;
  const io::Metrics m = compareFiles(out, r.beauty.data, r.width, r.height, o.refPath, "", o);
  std::printf("fhdenoise: against %s: SSIM %.4f  PSNR %.2f dB  relMSE %.5g\n", o.refPath.c_str(),
              m.ssim, m.psnr, m.relmse);
  if (o.maxError >= 0 && !(m.relmse <= o.maxError)) {
    std::fprintf(stderr, "fhdenoise: %s: relMSE %.5g against %s exceeds --max-error %g\n",
                 out.c_str(), m.relmse, o.refPath.c_str(), o.maxError);
    return 1;
  }
  return 0;
}

// Writes `beauty` (and, with --write-components, the components of `r`) into a copy of the
// loaded file's layers.
void writeOutput(const Loaded& l, const Options& o, const Plane& beauty, const Result* r,
                 const std::string& paramText, const DeviceInfo& dev, const std::string& out) {
  for (float v : beauty.data)
    if (!std::isfinite(v))
      throw Error(ErrorCode::Internal, "the filter produced a non-finite value; nothing written");
  io::WriteSpec ws;
  ws.beautyPart = l.binding.beautyPart;
  ws.dropChannels = l.binding.beautyChannels;
  ws.alphaFrom = l.binding.alphaChannel;
  ws.passthrough = o.passthrough;
  const auto& bs = l.file.parts[ws.beautyPart].spec;
  const OIIO::TypeDesc btype = bs.channelformat(l.binding.beautyChannels[0]);
  ws.add.push_back({"", &beauty.data, btype});
  if (o.writeComponents && r) {
    for (const auto& [role, plane] : r->components)
      ws.add.push_back(
          {std::string("fhdenoise.") + roleName(role), &plane.data, OIIO::TypeDesc::FLOAT});
    ws.add.push_back({"fhdenoise.residual", &r->residual.data, OIIO::TypeDesc::FLOAT});
  }
  ws.attributes["fhdenoise:version"] = version();
  ws.attributes["fhdenoise:params"] = paramText;
  ws.attributes["fhdenoise:device"] = dev.name;
  io::writeExr(l.file, ws, out);
}

void printVerboseSetup(const Options& o, const DeviceInfo& dev, const Loaded& l) {
  if (!o.verbose) return;
  std::cerr << "fhdenoise: device " << dev.index << ": " << dev.name << " (" << dev.platform
            << ", " << dev.computeUnits << " compute units)\n"
            << "fhdenoise: layout " << l.binding.layout << ", "
            << planComponents(l.stack).summary() << "\n";
}

void printStages(const Options& o, const Result& r) {
  if (!o.verbose) return;
  for (const auto& [stage, ms] : r.stageMs)
    std::fprintf(stderr, "fhdenoise:   %-11s %8.2f ms\n", stage.c_str(), ms);
}

void checkNonFinite(const Options& o, const std::string& path, const Result& r) {
  reportNonFinite(path, r);
  if (o.failOnNonFinite && r.nonFiniteTotal() > 0)
    throw Error(ErrorCode::BadInput,
                path + ": non-finite samples in the input (--fail-on-nonfinite)");
}

// Several one-sample frames of one view: the progressive schedule (ALGORITHM.md 6).
int runProgressive(const Options& o, const std::vector<std::string>& files,
                   const std::string& out) {
  if (!o.writeAccumulated.empty()) io::checkWritable(o.writeAccumulated);
  if (!o.writeDoublings.empty()) io::checkWritable(o.writeDoublings + "/progressive_1.exr");
  Loaded first = load(files[0], o);
  const Params params = effectiveParams(o, first.binding);
  const DeviceInfo dev = selectDevice(o.device);
  printVerboseSetup(o, dev, first);
  Denoiser dn(dev);
  dn.setParams(params);
  dn.commit();
  Result r;
  Plane accumulated;
  {
    Progressive prog(dn, o.progressive);
    for (std::size_t i = 0; i < files.size(); ++i) {
      const int n = int(i) + 1;
      try {
        if (i == 0) {
          prog.add(first.stack);
        } else {
          Loaded l = load(files[i], o);
          prog.add(l.stack);
        }
      } catch (const Error& e) {
        const std::string what = e.what();
        if (what.rfind(files[i], 0) == 0) throw;
        throw Error(e.code(), files[i] + ": " + what, e.detail());
      }
      if (o.verbose)
        std::fprintf(stderr, "fhdenoise: frame %d %s: tolerance scale %.4f%s\n", n,
                     files[i].c_str(), prog.scale(n), prog.filters(n) ? "" : " (not filtered)");
      if (!o.writeDoublings.empty() && (n & (n - 1)) == 0) {  // n = 1, 2, 4, ...
        const std::string tag = std::to_string(n);
        const Result snap = prog.result();
        writeOutput(first, o, snap.beauty, &snap, params.describe() + " frames=" + tag, dev,
                    o.writeDoublings + "/progressive_" + tag + ".exr");
        writeOutput(first, o, prog.accumulatedBeauty(), nullptr, "accumulated frames=" + tag,
                    dev, o.writeDoublings + "/accumulated_" + tag + ".exr");
      }
    }
    r = prog.result();
    accumulated = prog.accumulatedBeauty();
  }
  checkNonFinite(o, files[0] + " (and the frames after it)", r);
  const std::string text = params.describe() + " progressive=" +
                           nameOf(o.progressive.mode) + " alpha=" +
                           std::to_string(o.progressive.alpha) + " frames=" +
                           std::to_string(files.size());
  writeOutput(first, o, r.beauty, &r, text, dev, out);
  std::printf("fhdenoise: wrote %s (%zu frames, %dx%d, %.0f ms on %s)\n", out.c_str(),
              files.size(), r.width, r.height, r.totalMs, dev.name.c_str());
  if (!o.writeAccumulated.empty()) {
    writeOutput(first, o, accumulated, nullptr, "accumulated, unfiltered, frames=" +
                std::to_string(files.size()), dev, o.writeAccumulated);
    std::printf("fhdenoise: wrote %s (the unfiltered mean of %zu frames)\n",
                o.writeAccumulated.c_str(), files.size());
  }
  printStages(o, r);
  return regressionCheck(o, out, r);
}

// SIGINT/SIGTERM: remove the temporary file being written, exit 128 + signal.
extern "C" void onSignal(int sig) {
  io::removeActiveTemporary();
  std::_Exit(128 + sig);
}

std::string rolesJson(const io::Binding& b) {
  std::string j = "{";
  for (const auto& [role, src] : b.roles)
    j += (j.size() > 1 ? ", " : "") + io::jsonString(roleName(role)) + ": " +
         io::jsonString(src.describe());
  return j + "}";
}

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// A frame sequence: one device and one set of built kernels for every frame.
int runBatch(const Options& o, const std::vector<io::Frame>& frames) {
  const std::vector<std::string> outs = io::outputsFor(o.output, frames);
  io::checkWritable(outs[0]);
  const DeviceInfo dev = selectDevice(o.device);
  Denoiser dn(dev);
  bool committed = false;
  std::string lastParams;
  const bool jsonToStdout = o.jsonReport == "-";
  FILE* lines = jsonToStdout ? stderr : stdout;
  const bool bar = !jsonToStdout && ::isatty(1);
  std::ostringstream js;
  js << "{\"version\": " << io::jsonString(version()) << ", \"device\": "
     << io::jsonString(dev.name) << ", \"frames\": [";
  std::vector<int> failed;
  int firstCode = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const io::Frame& f = frames[i];
    const std::string& out = outs[i];
    const auto t0 = std::chrono::steady_clock::now();
    std::string status = "ok", error, roles = "{}", params;
    long long nonFinite = 0;
    std::map<std::string, double> stages;
    if (o.skipExisting && OIIO::Filesystem::exists(out)) {
      status = "skipped";
    } else {
      try {
        Loaded l = load(f.path, o);
        stages["read"] = msSince(t0);
        roles = rolesJson(l.binding);
        const Params p = effectiveParams(o, l.binding);
        params = p.describe();
        if (!committed || params != lastParams) {
          dn.setParams(p);
          dn.commit();
          committed = true, lastParams = params;
        }
        if (o.verbose && i == 0) printVerboseSetup(o, dev, l);
        const Result r = dn.execute(l.stack);
        nonFinite = r.nonFiniteTotal();
        checkNonFinite(o, f.path, r);
        for (const auto& kv : r.stageMs) stages[kv.first] = kv.second;
        stages["engine"] = r.totalMs;
        stages["build"] = r.buildMs;
        const auto tw = std::chrono::steady_clock::now();
        writeOutput(l, o, r.beauty, &r, params, dev, out);
        stages["write"] = msSince(tw);
      } catch (const Error& e) {
        status = "failed";
        error = e.what();
        if (!firstCode) firstCode = int(e.code());
        failed.push_back(f.number);
        std::fprintf(stderr, "fhdenoise: frame %d: %s\n", f.number, e.what());
      }
    }
    const double ms = msSince(t0);
    if (bar) std::printf("\r\033[K");
    if (status == "ok")
      std::fprintf(lines, "frame %d: ok %.0f ms\n", f.number, ms);
    else
      std::fprintf(lines, "frame %d: %s\n", f.number, status.c_str());
    if (bar) {
      const int w = 30, done = int(w * (i + 1) / frames.size());
      std::printf("[%s%s] %zu/%zu", std::string(done, '#').c_str(),
                  std::string(w - done, '.').c_str(), i + 1, frames.size());
    }
    std::fflush(lines);
    js << (i ? ", " : "") << "{\"frame\": " << f.number << ", \"input\": " << io::jsonString(f.path)
       << ", \"output\": " << io::jsonString(out) << ", \"status\": " << io::jsonString(status);
    if (!error.empty()) js << ", \"error\": " << io::jsonString(error);
    js << ", \"roles\": " << roles << ", \"params\": " << io::jsonString(params)
       << ", \"nonfinite_samples\": " << nonFinite << ", \"ms\": " << io::jsonNumber(ms)
       << ", \"stages_ms\": {";
    bool first = true;
    for (const auto& [k, v] : stages) {
      js << (first ? "" : ", ") << io::jsonString(k) << ": " << io::jsonNumber(v);
      first = false;
    }
    js << "}}";
    if (status == "failed" && !o.continueOnError) break;
  }
  if (bar) std::printf("\r\033[K");
  js << "], \"failed\": [";
  for (std::size_t i = 0; i < failed.size(); ++i) js << (i ? ", " : "") << failed[i];
  js << "]}\n";
  if (!o.jsonReport.empty()) {
    if (jsonToStdout) {
      std::cout << js.str();
    } else {
      std::ofstream(o.jsonReport) << js.str();
    }
  }
  if (!failed.empty()) {
    std::string list;
    for (int n : failed) list += (list.empty() ? "" : " ") + std::to_string(n);
    std::fprintf(stderr, "fhdenoise: %zu frame(s) failed: %s\n", failed.size(), list.c_str());
    return firstCode;
  }
  return 0;
}

int runDenoise(Options& o) {
  validateParams(o.params);
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  const std::vector<io::Frame> frames = io::expandFrames(o.inputs, o.frames);
  if (frames.empty()) throw Error(ErrorCode::Usage, "no INPUT given");
  std::vector<std::string> files;
  for (const auto& f : frames) files.push_back(f.path);
  if (o.maxError >= 0 && o.refPath.empty()) throw Error(ErrorCode::Usage, "--max-error needs --ref");
  if (!o.refPath.empty() && !OIIO::Filesystem::exists(o.refPath))
    throw Error(ErrorCode::NoInput, o.refPath + ": no such file (--ref)");
  const bool sequence = !o.useProgressive && (io::isFramePattern(o.output) ||
                                              (frames.size() > 1 && frames[0].number >= 0));
  if (sequence) {
    if (!o.refPath.empty()) throw Error(ErrorCode::Usage, "--ref takes one INPUT, not a sequence");
    return runBatch(o, frames);
  }
  if (!o.jsonReport.empty() || o.skipExisting || o.continueOnError)
    throw Error(ErrorCode::Usage, "--json, --skip-existing and --continue-on-error are for frame sequences");
  const std::string out = o.output.empty() ? defaultOutput(files[0]) : o.output;
  io::checkWritable(out);
  if (o.useProgressive) return runProgressive(o, files, out);
  if (!o.writeAccumulated.empty() || !o.writeDoublings.empty())
    throw Error(ErrorCode::Usage, "--write-accumulated and --write-doublings need --progressive");
  if (files.size() != 1)
    throw Error(ErrorCode::Usage, "expected one INPUT (got " + std::to_string(files.size()) +
                                      "); several frames of one view need --progressive");
  const std::string& in = files[0];
  Loaded l = load(in, o);
  const Params params = effectiveParams(o, l.binding);
  const DeviceInfo dev = selectDevice(o.device);
  printVerboseSetup(o, dev, l);
  Denoiser dn(dev);
  dn.setParams(params);
  dn.commit();
  Result r = dn.execute(l.stack);
  checkNonFinite(o, in, r);
  writeOutput(l, o, r.beauty, &r, params.describe(), dev, out);
  std::printf("fhdenoise: wrote %s (%dx%d, %.0f ms on %s)\n", out.c_str(), r.width, r.height,
              r.totalMs, dev.name.c_str());
  printStages(o, r);
  return regressionCheck(o, out, r);
}

int runInfo(const std::string& path, Options& o) {
  Loaded l = load(path, o);
  const Params p = effectiveParams(o, l.binding);
  const ComponentPlan plan = planComponents(l.stack);
  const auto& f = l.file;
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
    j << "], \"filter\": " << io::jsonString(plan.summary())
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
                << ", \"global_memory\": " << d.globalMemory << "}";
    }
    std::cout << "]\n";
    return 0;
  }
  for (const auto& d : devs)
    std::printf("%d: %s [%s] %s, %s, %u compute units, %.1f GiB (%s)\n", d.index, d.name.c_str(),
                d.gpu   ? "gpu"
                : d.cpu ? "cpu"
                        : "other",
                d.vendor.c_str(), d.version.c_str(), d.computeUnits,
                double(d.globalMemory) / (1 << 30), d.platform.c_str());
  return 0;
}

// An option spelled by the engine's names for a variant; its default is the current value.
template <class E>
void addEnum(CLI::App& app, const std::string& flag, E& target, const std::string& help,
             const std::string& group) {
  std::vector<std::string> names;
  for (const auto& kv : enumNames<E>()) names.push_back(kv.first);
  app.add_option_function<std::string>(
         flag, [&target](const std::string& s) { target = *parseName<E>(s); }, help)
      ->check(CLI::IsMember(names))
      ->default_str(nameOf(target))
      ->group(group);
}

void addFilterOptions(CLI::App& app, Options& o) {
  Params& p = o.params;
  const std::string g = "Filter";
  app.add_option("--radius", p.radius, "filter window radius: (2r+1)^2 pixels; 0 = identity")
      ->group(g);
  app.add_option("--tau-d", p.tauD, "descriptor distance tolerance")->group(g);
  app.add_option("--tau-n", p.tauN, "normal divergence tolerance, sqrt(1 - n.n')")->group(g);
  app.add_option("--tau-x", p.tauX, "vertex distance tolerance, in pixel footprints")->group(g);
  app.add_option("--kappa", p.kappa, "interval floor kappa*IQR/2; 0 = the literal |median-mean|")
      ->group(g);
  app.add_option("--eps-rel", p.epsRel, "interval floor relative to |median|")->group(g);
  app.add_option("--eps-abs", p.epsAbs, "interval floor relative to the frame-mean luminance")
      ->group(g);
  app.add_option("--k-out", p.kOut, "outlier bound: hi + k_out*(hi - lo)")->group(g);
  addEnum(app, "--similarity", p.similarity, "full, or geometry (the classical baseline)", g);
  addEnum(app, "--descriptor", p.descriptor, "mass (7 floats) or literal (6, scale-divided)", g);
  addEnum(app, "--weights", p.weights, "binary or smooth exp(-(d/tau_d)^2)", g);
  addEnum(app, "--outliers", p.outliers, "none, reject or clamp samples above the bound", g);
  addEnum(app, "--color-filter", p.colorFilter,
          "colour planes: none (unfiltered) or descriptor (own tests)", g);
  addEnum(app, "--descriptor-source", p.descriptorSource,
          "component (one descriptor per component) or shared (beauty luminance)", g);
  addEnum(app, "--vertex", p.vertex, "vertex test: auto, position or depth", g);
  app.add_option("--fov", p.fovDegrees, "horizontal field of view in degrees; 0 = estimate")
      ->group(g);
}

void addInputOptions(CLI::App& app, Options& o) {
  const std::string g = "Input";
  app.add_option("--layout", o.layout,
                 "AOV naming preset: auto, blender, pbrt, arnold, mitsuba, plain")
      ->check(CLI::IsMember(io::layoutNames()))
      ->group(g);
  app.add_option("--map", o.maps, "override a role: ROLE=LAYER (repeatable; '+' sums layers)")
      ->group(g);
  app.add_option("--guides", o.guides, "denoising (first non-specular hit) or primary passes")
      ->check(CLI::IsMember({"denoising", "primary"}))
      ->group(g);
}

int exitCode(const Error& e) { return int(e.code()); }

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (!args.empty() && args[0] == "denoise") args.erase(args.begin());
  Options o;
  CLI::App app{"fhdenoise " + fhd::version() +
               ": path-space similarity denoiser for path-traced AOV stacks (OpenCL)"};
  app.name("fhdenoise");
  app.footer(kExitCodes);
  app.option_defaults()->always_capture_default();
  app.set_version_flag("--version", "fhdenoise " + fhd::version());
  app.add_option("input", o.inputs, "input EXR file (multilayer or multi-part)");
  app.add_option("-o,--output", o.output, "output EXR; default: INPUT.denoised.exr here");
  app.add_option("-d,--device", o.device,
                 "OpenCL device: index, name substring, cpu or gpu (env FHD_DEVICE)");
  app.add_flag("!--no-passthrough", o.passthrough, "write only the filtered beauty (and A)");
  app.add_flag("--write-components", o.writeComponents,
               "also write the filtered components as fhdenoise.<role> layers");
  app.add_flag("--fail-on-nonfinite", o.failOnNonFinite,
               "exit 65 instead of repairing non-finite input samples");
  app.add_flag("-v,--verbose", o.verbose, "print the device, roles and per-stage times");
  app.add_option("--ref", o.refPath, "reference EXR: print SSIM, PSNR and relMSE of the result");
  app.add_option("--max-error", o.maxError,
                 "with --ref: exit 1 when relMSE exceeds this (a regression check)");
  const std::string sg = "Frame sequences (INPUT and -o as patterns: in.####.exr -o out.####.exr)";
  app.add_flag("--skip-existing", o.skipExisting, "skip frames whose output exists (resume)")->group(sg);
  app.add_flag("--continue-on-error", o.continueOnError,
               "go on past a failed frame; exit non-zero at the end, listing the failed frames")
      ->group(sg);
  app.add_option("--json", o.jsonReport, "write a JSON report of every frame to FILE (- for stdout)")
      ->group(sg);
  app.add_option("--frames", o.frames, "frames of an INPUT pattern (beauty.####.exr): 1-100, 1-100x2, 3,7,10-20");
  const std::string pg = "Progressive (several 1 spp frames of one view)";
  app.add_flag("--progressive", o.useProgressive,
               "accumulate the INPUT frames with tolerances tau(n) = tau(1) n^-alpha")
      ->group(pg);
  app.add_option("--alpha", o.progressive.alpha, "schedule exponent alpha")->group(pg);
  app.add_option("--stop-tau-d", o.progressive.stopTauD,
                 "filtering switches off once tau_d(n) falls below this")
      ->group(pg);
  app.add_flag("!--schedule-tau-d-only", o.params.scheduleGeometry,
               "tighten only tau_d with n, keep tau_n and tau_x")
      ->group(pg);
  app.add_option("--write-doublings", o.writeDoublings,
                 "write progressive_N.exr and accumulated_N.exr into this folder at N = 1, 2, 4, ...")
      ->group(pg);
  addEnum(app, "--progressive-mode", o.progressive.mode,
          "frames: filter each frame, average; mean: filter the running mean", pg);
  app.add_option("--write-accumulated", o.writeAccumulated,
                 "also write the unfiltered running mean to this EXR")
      ->group(pg);
  addInputOptions(app, o);
  addFilterOptions(app, o);

  std::string infoPath;
  auto* info = app.add_subcommand("info", "show the parts, layers and roles of an EXR file");
  info->add_option("file", infoPath, "EXR file")->required();
  info->add_flag("--json", o.json, "machine-readable output");
  addInputOptions(*info, o);
  std::string cmpTest, cmpRef, cmpLayer, cmpRefLayer;
  auto* compare = app.add_subcommand("compare", "SSIM, PSNR, relMSE and SMAPE of TEST against REF");
  compare->add_option("test", cmpTest, "EXR under test")->required();
  compare->add_option("ref", cmpRef, "reference EXR")->required();
  compare->add_option("--layer", cmpLayer, "layer to compare (default: each file's beauty)");
  compare->add_option("--ref-layer", cmpRefLayer, "layer of REF, when it differs from --layer");
  compare->add_flag("--json", o.json, "machine-readable output");
  auto* devices = app.add_subcommand("devices", "list every OpenCL platform and device");
  devices->add_flag("--json", o.json, "machine-readable output");
  app.require_subcommand(0, 1);

  try {
    std::reverse(args.begin(), args.end());  // CLI11 takes a vector last-argument first
    app.parse(args);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::cerr << "fhdenoise: " << e.what() << " (see fhdenoise --help)\n";
    return 64;
  }
  try {
    if (*info) return runInfo(infoPath, o);
    if (*devices) return runDevices(o.json);
    if (*compare) return runCompare(cmpTest, cmpRef, cmpLayer, cmpRefLayer, o);
    if (o.inputs.empty()) {
      std::cerr << "fhdenoise: no INPUT given (see fhdenoise --help)\n";
      return 64;
    }
    return runDenoise(o);
  } catch (const fhd::Error& e) {
    std::cerr << "fhdenoise: " << e.what() << "\n";
    if (!e.detail().empty()) std::cerr << e.detail() << "\n";
    return exitCode(e);
  } catch (const std::exception& e) {
    std::cerr << "fhdenoise: internal error: " << e.what() << "\n";
    return 70;
  }
}
