// SPDX-License-Identifier: Apache-2.0
// `fhdenoise INPUT`: one file, a frame sequence (farm), or progressive accumulation.
#include <OpenImageIO/filesystem.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cctype>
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

namespace {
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
  // The beauty's own type when it is half or float; an integer beauty (a UINT channel) is
  // written back as float: the filtered values are not integers.
  OIIO::TypeDesc btype = bs.channelformat(l.binding.beautyChannels[0]);
  if (btype != OIIO::TypeDesc::HALF) btype = OIIO::TypeDesc::FLOAT;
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
  std::cerr << "fhdenoise: device " << dev.index << ": " << dev.name << " (" << dev.platform << ", "
            << dev.computeUnits << " compute units)\n"
            << "fhdenoise: layout " << l.binding.layout << ", " << planComponents(l.stack).summary()
            << "\n";
  std::string src;
  io::headerFovDegrees(l.file.parts[l.binding.beautyPart].spec, &src);
  if (o.params.fovDegrees > 0)
    std::cerr << "fhdenoise: field of view " << o.params.fovDegrees << " degrees (--fov)\n";
  else if (l.stack.fovDegrees > 0)
    std::cerr << "fhdenoise: field of view " << l.stack.fovDegrees << " degrees (header: " << src
              << ")\n";
  else
    std::cerr << "fhdenoise: field of view not in the header: pixel footprint estimated\n";
}

void printStages(const Options& o, const Result& r) {
  if (!o.verbose) return;
  std::fprintf(stderr, "fhdenoise: vertex test on %s, %.6g radians per pixel\n",
               r.vertexSource.c_str(), r.pixelAngle);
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
        writeOutput(first, o, prog.accumulatedBeauty(), nullptr, "accumulated frames=" + tag, dev,
                    o.writeDoublings + "/accumulated_" + tag + ".exr");
      }
    }
    r = prog.result();
    accumulated = prog.accumulatedBeauty();
  }
  checkNonFinite(o, files[0] + " (and the frames after it)", r);
  const std::string text = params.describe() + " progressive=" + nameOf(o.progressive.mode) +
                           " alpha=" + std::to_string(o.progressive.alpha) +
                           " frames=" + std::to_string(files.size());
  writeOutput(first, o, r.beauty, &r, text, dev, out);
  std::printf("fhdenoise: wrote %s (%zu frames, %dx%d, %.0f ms on %s)\n", out.c_str(), files.size(),
              r.width, r.height, r.totalMs, dev.name.c_str());
  if (!o.writeAccumulated.empty()) {
    writeOutput(first, o, accumulated, nullptr,
                "accumulated, unfiltered, frames=" + std::to_string(files.size()), dev,
                o.writeAccumulated);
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

// Refuses an output that is one of the inputs (by device and inode: through links, "..",
// "./" alike), unless --in-place asks for it; it is then replaced atomically.
void checkNotInput(const Options& o, const std::string& out, const std::vector<std::string>& ins) {
  if (o.inPlace) return;
  for (const std::string& in : ins)
    if (io::sameFile(in, out))
      throw Error(ErrorCode::Usage, out + " is the input " + in +
                                        ": refusing to overwrite it (--in-place replaces it)");
}

// Outputs are multilayer EXR files: another format cannot hold the layers that pass through
// (and an 8-bit one not the linear values), so it is refused before any work.
void checkExrOutput(const std::string& out) {
  std::string ext = OIIO::Filesystem::extension(out);
  for (char& c : ext) c = char(std::tolower((unsigned char)c));
  if (ext != ".exr")
    throw Error(ErrorCode::Usage, out + ": fhdenoise writes EXR files only (a " +
                                      (ext.empty() ? std::string("file without extension") : ext) +
                                      " cannot hold the layers); convert the EXR afterwards, e.g. "
                                      "oiiotool out.exr --ch R,G,B --colorconvert linear sRGB -o "
                                      "out.png");
}

// A frame sequence: one device and one set of built kernels for every frame.
int runBatch(const Options& o, const std::vector<io::Frame>& frames) {
  checkExrOutput(o.output);
  const std::vector<std::string> outs = io::outputsFor(o.output, frames);
  io::checkWritable(outs[0]);
  if (!o.jsonReport.empty() && o.jsonReport != "-") io::checkWritable(o.jsonReport);
  for (std::size_t i = 0; i < frames.size(); ++i) checkNotInput(o, outs[i], {frames[i].path});
  const DeviceInfo dev = selectDevice(o.device);
  Denoiser dn(dev);
  bool committed = false;
  std::string lastParams;
  const bool jsonToStdout = o.jsonReport == "-";
  FILE* lines = jsonToStdout ? stderr : stdout;
  const bool bar = !jsonToStdout && ::isatty(1);
  std::ostringstream js;
  js << "{\"version\": " << io::jsonString(version())
     << ", \"device\": " << io::jsonString(dev.name) << ", \"compute_units\": " << dev.computeUnits
     << ", \"parameters\": " << io::jsonString(o.params.describe()) << ", \"frames\": [";
  std::vector<int> failed;
  int firstCode = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const io::Frame& f = frames[i];
    const std::string& out = outs[i];
    const auto t0 = std::chrono::steady_clock::now();
    std::string status = "ok", error, roles = "{}", params;
    long long nonFinite = 0;
    std::map<std::string, double> stages;
    // An existing output is skipped only when it reads back whole: one cut short or emptied
    // by something else (a full disk on another host, a copy) is computed again.
    bool complete = false;
    if (o.skipExisting && OIIO::Filesystem::exists(out)) {
      try {
        io::readExr(out);
        complete = true;
      } catch (const Error&) {
        std::fprintf(stderr, "fhdenoise: %s exists but does not read back whole: redone\n",
                     out.c_str());
      }
    }
    if (complete) {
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
      std::ofstream f(o.jsonReport);
      if (!(f << js.str()) || !(f.close(), f))
        throw Error(ErrorCode::CannotCreate, o.jsonReport + ": cannot write the JSON report");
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

}  // namespace

int runDenoise(Options& o) {
  validateParams(o.params);
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  const std::vector<io::Frame> frames = io::expandFrames(o.inputs, o.frames);
  if (frames.empty()) throw Error(ErrorCode::Usage, "no INPUT given");
  std::vector<std::string> files;
  for (const auto& f : frames) files.push_back(f.path);
  if (std::isnan(o.maxError)) throw Error(ErrorCode::Usage, "--max-error must be a number >= 0");
  if (!(o.progressive.stopTauD >= 0.0f) || !std::isfinite(o.progressive.stopTauD))
    throw Error(ErrorCode::Usage, "--stop-tau-d must be finite and >= 0");
  if (o.maxError >= 0 && o.refPath.empty())
    throw Error(ErrorCode::Usage, "--max-error needs --ref");
  if (!o.refPath.empty() && !OIIO::Filesystem::exists(o.refPath))
    throw Error(ErrorCode::NoInput, o.refPath + ": no such file (--ref)");
  const bool sequence = !o.useProgressive && (io::isFramePattern(o.output) ||
                                              (frames.size() > 1 && frames[0].number >= 0));
  if (sequence) {
    if (!o.refPath.empty()) throw Error(ErrorCode::Usage, "--ref takes one INPUT, not a sequence");
    return runBatch(o, frames);
  }
  if (!o.jsonReport.empty() || o.skipExisting || o.continueOnError)
    throw Error(ErrorCode::Usage,
                "--json, --skip-existing and --continue-on-error are for frame sequences");
  const std::string out = o.output.empty() ? defaultOutput(files[0]) : o.output;
  checkExrOutput(out);
  io::checkWritable(out);
  checkNotInput(o, out, files);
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

}  // namespace fhd::cli
