// SPDX-License-Identifier: Apache-2.0
// `fhdenoise INPUT`: one file, a frame sequence (farm), or progressive accumulation.
#include <OpenImageIO/filesystem.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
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
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include "app.hpp"
#include "json.hpp"

namespace fhd::cli {

namespace {
std::string defaultOutput(const std::string& input) {
  std::string stem = OIIO::Filesystem::filename(input);
  const std::string ext = OIIO::Filesystem::extension(input);
  if (!ext.empty() && stem.size() > ext.size()) stem.resize(stem.size() - ext.size());
  return stem + ".denoised.exr";
}

// Warnings about input samples the filter excluded or could not use, per pass.
void reportExcluded(const std::string& what, const Result& r) {
  std::ostringstream nf, ng, gd, zn;
  long long total = 0, neg = 0, guides = 0, zero = 0;
  for (const auto& [role, st] : r.inputStats) {
    const bool guide = role == Role::Normal || role == Role::Depth || role == Role::Position;
    if (st.nonFinite) (guide ? gd : nf) << ", " << roleName(role) << ": " << st.nonFinite;
    if (st.negative) ng << ", " << roleName(role) << ": " << st.negative;
    (guide ? guides : total) += st.nonFinite;
    neg += st.negative;
    zero += st.zeroNormals;
  }
  if (total > 0)
    std::cerr << "fhdenoise: warning: " << what << ": " << total << " non-finite input samples ("
              << nf.str().substr(2) << ") were excluded from every average\n";
  if (neg > 0)
    std::cerr << "fhdenoise: warning: " << what << ": " << neg << " negative input samples ("
              << ng.str().substr(2) << ") were excluded from every average\n";
  if (guides > 0)
    std::cerr << "fhdenoise: warning: " << what << ": " << guides << " non-finite guide samples ("
              << gd.str().substr(2) << "): those pixels are not guided by them\n";
  if (zero > 0)
    std::cerr << "fhdenoise: warning: " << what << ": " << zero
              << " surface pixels have a zero-length normal: the normal test rejects their "
                 "neighbours, so they stay unfiltered (check the normal pass, or --map normal=)\n";
}

// --ref/--max-error: exit 1 when the result is further from the reference than allowed.
int regressionCheck(const Options& o, const std::string& out, const Result& r) {
  if (o.refPath.empty()) return 0;
  const io::Metrics m = compareFiles(out, r.beauty.data, r.width, r.height, o.refPath, "", o);
  if (!o.quiet)
    std::printf("fhdenoise: against %s: SSIM %.4f  PSNR %.2f dB  relMSE %.5g\n", o.refPath.c_str(),
                m.ssim, m.psnr, m.relmse);
  if (o.maxError >= 0 && !(m.relmse <= o.maxError)) {
    std::fprintf(stderr, "fhdenoise: %s: relMSE %.5g against %s exceeds --max-error %g\n",
                 out.c_str(), m.relmse, o.refPath.c_str(), o.maxError);
    return 1;
  }
  return 0;
}

using Written = io::ViewResult;
using io::layerLabel;

// Writes each view's beauty over its own channels (and, with --write-components, its
// components beside them) into a copy of the loaded file (io::writeDenoised).
void writeOutput(const Loaded& l, const Options& o, const std::vector<Written>& views,
                 const DeviceInfo& dev, const std::string& out) {
  io::OutputOptions oo;
  oo.passthrough = o.passthrough;
  oo.components = o.writeComponents;
  oo.device = dev.name;
  io::writeDenoised(l, views, oo, out);
  if (io::isDisplayFormat(out) && !o.quiet)
    std::printf("fhdenoise: %s holds the beauty alone, 8-bit sRGB (values clipped to 0..1)\n",
                out.c_str());
}

// A file written by fhdenoise may be denoised again (Blender's Noisy Image stays noisy in
// it), but a beauty it already denoised is said to be.
void warnDenoisedBefore(const std::string& path, const Loaded& l) {
  for (const View& v : l.views) {
    const std::string& beauty = v.binding.roles.at(Role::Beauty).names[0];
    if (std::find(l.denoisedBefore.begin(), l.denoisedBefore.end(), layerLabel(beauty)) ==
        l.denoisedBefore.end())
      continue;
    const auto& spec = l.file.parts[v.binding.beautyPart].spec;
    std::cerr << "fhdenoise: warning: " << path << ": " << layerLabel(beauty)
              << " was already denoised by fhdenoise "
              << spec.get_string_attribute("fhdenoise:version", "?") << "; it is filtered again\n";
  }
}

// Options that need one beauty.
void checkViews(const Options& o, const Loaded& l) {
  if (l.views.size() > 1 && !o.passthrough) {
    std::string names;
    for (const View& v : l.views) names += (names.empty() ? "" : ", ") + v.name;
    throw Error(ErrorCode::InvalidArgument,
                l.file.path +
                    ": --no-passthrough writes one beauty, and this file has "
                    "view layers " +
                    names + ": pick one with --view-layer");
  }
}

void printVerboseSetup(const Options& o, const DeviceInfo& dev, const Loaded& l) {
  if (!o.verbose) return;
  std::cerr << "fhdenoise: device " << dev.index << ": " << dev.name << " (" << dev.platform << ", "
            << dev.computeUnits << " compute units)\n";
  for (const View& v : l.views) {
    std::cerr << "fhdenoise: " << viewPrefix(v) << "layout " << v.binding.layout << ", "
              << planComponents(v.stack).summary() << "; result to "
              << layerLabel(v.binding.outputLayer) << "\n";
    std::string src;
    io::headerFovDegrees(l.file.parts[v.binding.beautyPart].spec, &src);
    if (o.params.fovDegrees > 0)
      std::cerr << "fhdenoise: field of view " << o.params.fovDegrees << " degrees (--fov)\n";
    else if (v.stack.fovDegrees > 0)
      std::cerr << "fhdenoise: field of view " << v.stack.fovDegrees << " degrees (header: " << src
                << ")\n";
    else
      std::cerr << "fhdenoise: field of view not in the header: pixel footprint estimated\n";
  }
}

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// -v: where the wall time went, in the order the work ran; the rows add up to the total.
struct Timeline {
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point mark = start;
  std::vector<std::pair<std::string, double>> rows;
  void lap(const std::string& what) {
    const auto now = std::chrono::steady_clock::now();
    rows.emplace_back(what, std::chrono::duration<double, std::milli>(now - mark).count());
    mark = now;
  }
  void print(const Options& o) const {
    if (!o.verbose) return;
    double sum = 0;
    for (const auto& [what, ms] : rows) {
      std::fprintf(stderr, "fhdenoise:   %-28s %9.1f ms\n", what.c_str(), ms);
      sum += ms;
    }
    std::fprintf(stderr, "fhdenoise:   %-28s %9.1f ms (wall %.1f ms)\n", "total", sum,
                 msSince(start));
  }
};

void printStages(const Options& o, const View& v, const Result& r) {
  if (!o.verbose) return;
  std::fprintf(stderr, "fhdenoise: %svertex test on %s, %.6g radians per pixel; device stages:\n",
               viewPrefix(v).c_str(), r.vertexSource.c_str(), r.pixelAngle);
  for (const auto& [stage, ms] : r.stageMs)
    std::fprintf(stderr, "fhdenoise:     %-11s %8.2f ms\n", stage.c_str(), ms);
  std::fprintf(stderr, "fhdenoise: %shost steps of the pass:\n", viewPrefix(v).c_str());
  for (const auto& [step, ms] : r.hostMs)
    std::fprintf(stderr, "fhdenoise:     %-11s %8.2f ms\n", step.c_str(), ms);
}

void checkNonFinite(const Options& o, const std::string& what, const Result& r) {
  reportExcluded(what, r);
  if (o.failOnNonFinite && r.nonFiniteTotal() > 0)
    throw Error(ErrorCode::BadInput,
                what + ": non-finite samples in the input (--fail-on-nonfinite)");
}

std::string where(const std::string& path, const View& v) {
  return v.name.empty() ? path : path + " (view layer " + v.name + ")";
}

// Sets the denoiser's parameters for a view; builds only when they changed.
struct Committer {
  Denoiser& dn;
  std::string last;
  bool any = false;
  std::string use(const Params& p) {
    const std::string d = p.describe();
    if (!any || d != last) {
      dn.setParams(p);
      dn.commit();
      any = true, last = d;
    }
    return d;
  }
};

// Several one-sample frames of one view: the progressive schedule (docs/algorithm.md,
// Progressive accumulation). Each view layer accumulates apart, on one device.
int runProgressive(const Options& o, const std::vector<std::string>& files,
                   const std::string& out) {
  if (!o.writeAccumulated.empty()) io::checkWritable(o.writeAccumulated);
  if (!o.writeDoublings.empty()) {  // the folder is made when it does not exist
    std::error_code ec;
    std::filesystem::create_directories(o.writeDoublings, ec);
    if (ec)
      throw Error(ErrorCode::CannotCreate,
                  o.writeDoublings + ": cannot create the folder (" + ec.message() + ")");
    io::checkWritable(o.writeDoublings + "/progressive_1.exr");
  }
  Loaded first = load(files[0], o);
  checkViews(o, first);
  warnDenoisedBefore(files[0], first);
  const DeviceInfo dev = selectDevice(o.device);
  printVerboseSetup(o, dev, first);
  const std::size_t nv = first.views.size();
  std::vector<Params> params;
  std::vector<std::unique_ptr<Progressive>> progs;  // one per view layer, each its own state
  for (const View& v : first.views) {
    params.push_back(effectiveParams(o, v.binding));
    progs.push_back(std::make_unique<Progressive>(dev, params.back(), o.progressive));
  }
  std::vector<Result> results(nv);
  std::vector<Plane> accumulated(nv);
  auto written = [&](const std::vector<const Plane*>& beauties, bool withComponents,
                     const std::string& tag) {
    std::vector<Written> w;
    for (std::size_t k = 0; k < nv; ++k)
      w.push_back({&first.views[k], beauties[k], withComponents ? &results[k] : nullptr,
                   params[k].describe() + tag});
    return w;
  };
  for (std::size_t i = 0; i < files.size(); ++i) {
    const int n = int(i) + 1;
    try {
      Loaded later;
      if (i > 0) later = load(files[i], o);
      const Loaded& l = i == 0 ? first : later;
      for (std::size_t k = 0; k < nv; ++k) {
        if (l.views.size() != nv || l.views[k].name != first.views[k].name)
          throw Error(ErrorCode::BadInput,
                      files[i] + ": its view layers differ from those of " + files[0]);
        progs[k]->add(l.views[k].stack);
      }
    } catch (const Error& e) {
      const std::string what = e.what();
      if (what.rfind(files[i], 0) == 0) throw;
      throw Error(e.code(), files[i] + ": " + what, e.detail());
    }
    for (View& v : first.views) v.stack = AovStack{};  // accumulated: no longer needed
    if (o.verbose)
      std::fprintf(stderr, "fhdenoise: frame %d %s: tolerance scale %.4f%s\n", n, files[i].c_str(),
                   progs[0]->scale(n), progs[0]->filters(n) ? "" : " (not filtered)");
    if (!o.writeDoublings.empty() && (n & (n - 1)) == 0) {  // n = 1, 2, 4, ...
      const std::string tag = std::to_string(n);
      std::vector<const Plane*> snap, acc;
      for (std::size_t k = 0; k < nv; ++k) {
        results[k] = progs[k]->result();
        accumulated[k] = progs[k]->accumulatedBeauty();
        snap.push_back(&results[k].beauty);
        acc.push_back(&accumulated[k]);
      }
      writeOutput(first, o, written(snap, true, " frames=" + tag), dev,
                  o.writeDoublings + "/progressive_" + tag + ".exr");
      writeOutput(first, o, written(acc, false, " accumulated frames=" + tag), dev,
                  o.writeDoublings + "/accumulated_" + tag + ".exr");
    }
  }
  std::vector<const Plane*> beauties, acc;
  double ms = 0;
  for (std::size_t k = 0; k < nv; ++k) {
    results[k] = progs[k]->result();
    accumulated[k] = progs[k]->accumulatedBeauty();
    beauties.push_back(&results[k].beauty);
    acc.push_back(&accumulated[k]);
    checkNonFinite(o, where(files[0], first.views[k]) + " (and the frames after it)", results[k]);
    ms += results[k].totalMs;
  }
  progs.clear();
  const ProgressiveParams pp = resolved(o.progressive);
  char alpha[32];
  std::snprintf(alpha, sizeof alpha, "%g", pp.alpha);
  const std::string text = " progressive=" + nameOf(pp.mode) + " alpha=" + alpha +
                           " blend_from=" + std::to_string(pp.blendFrom) +
                           " frames=" + std::to_string(files.size());
  writeOutput(first, o, written(beauties, true, text), dev, out);
  if (!o.quiet)
    std::printf("fhdenoise: wrote %s (%zu frames, %dx%d, %.0f ms on %s)\n", out.c_str(),
                files.size(), results[0].width, results[0].height, ms, dev.name.c_str());
  if (!o.writeAccumulated.empty()) {
    writeOutput(
        first, o,
        written(acc, false, " accumulated, unfiltered, frames=" + std::to_string(files.size())),
        dev, o.writeAccumulated);
    if (!o.quiet)
      std::printf("fhdenoise: wrote %s (the unfiltered mean of %zu frames)\n",
                  o.writeAccumulated.c_str(), files.size());
  }
  for (std::size_t k = 0; k < nv; ++k) printStages(o, first.views[k], results[k]);
  return regressionCheck(o, out, results[0]);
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

// Refuses an output that is one of the inputs (by device and inode: through links, "..",
// "./" alike), unless --in-place asks for it; it is then replaced atomically.
void checkNotInput(const Options& o, const std::string& out, const std::vector<std::string>& ins) {
  if (o.inPlace) return;
  for (const std::string& in : ins)
    if (io::sameFile(in, out))
      throw Error(
          ErrorCode::InvalidArgument,
          out + " is the input " + in + ": refusing to overwrite it (--in-place replaces it)");
}

// Outputs are multilayer EXR files. A PNG, JPEG or TIFF holds the beauty alone, for display
// (8-bit sRGB): written with --no-passthrough, which asks for the beauty alone; without it, or
// for any other format, refused before any work.
void checkOutputFormat(const Options& o, const std::string& out) {
  std::string ext = OIIO::Filesystem::extension(out);
  for (char& c : ext) c = char(std::tolower((unsigned char)c));
  if (ext == ".exr") return;
  const std::string what = ext.empty() ? std::string("file without extension") : ext;
  if (!io::isDisplayFormat(out))
    throw Error(ErrorCode::InvalidArgument,
                out +
                    ": fhdenoise writes EXR, or with --no-passthrough the "
                    "beauty alone as PNG, JPEG or TIFF; not a " +
                    what);
  if (o.passthrough || o.writeComponents)
    throw Error(ErrorCode::InvalidArgument,
                out + ": a " + what +
                    " cannot hold the layers that pass through (or --write-components): add "
                    "--no-passthrough to write the beauty alone, 8-bit sRGB, or write EXR");
}

// Frames, each to its own output: one device and one set of built kernels for every frame
// and view layer. `single`: one file named outright (its line is "wrote OUT", not "frame N").
int runFrames(const Options& o, const std::vector<io::Frame>& frames,
              const std::vector<std::string>& outs, bool single) {
  if (!o.jsonReport.empty() && o.jsonReport != "-") io::checkWritable(o.jsonReport);
  for (std::size_t i = 0; i < frames.size(); ++i) checkNotInput(o, outs[i], {frames[i].path});
  Timeline tl;
  const DeviceInfo dev = selectDevice(o.device);
  Denoiser dn(dev);
  Committer commit{dn, "", false};
  tl.lap("device");
  const bool jsonToStdout = o.jsonReport == "-";
  FILE* lines = jsonToStdout ? stderr : stdout;
  const bool bar = !single && !o.quiet && !jsonToStdout && ::isatty(1);
  std::ostringstream js;
  js << "{\"version\": " << io::jsonString(version())
     << ", \"device\": " << io::jsonString(dev.name) << ", \"compute_units\": " << dev.computeUnits
     << ", \"parameters\": " << io::jsonString(o.params.describe()) << ", \"frames\": [";
  std::vector<int> failed;
  int firstCode = 0;
  int regression = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const io::Frame& f = frames[i];
    const std::string& out = outs[i];
    const auto t0 = std::chrono::steady_clock::now();
    std::string status = "ok", error, roles = "{}", views, params;
    long long nonFinite = 0;
    std::map<std::string, double> stages;
    std::string summary;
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
        checkViews(o, l);
        warnDenoisedBefore(f.path, l);
        stages["read"] = msSince(t0);
        tl.lap("read " + OIIO::Filesystem::filename(f.path));
        roles = rolesJson(l.views[0].binding);
        if (l.views.size() > 1 || !l.views[0].name.empty()) {
          views = "{";
          for (const View& v : l.views)
            views += (views.size() > 1 ? ", " : "") + io::jsonString(v.name) + ": " +
                     rolesJson(v.binding);
          views += "}";
        }
        if (o.verbose && i == 0) printVerboseSetup(o, dev, l);
        std::vector<Result> results(l.views.size());
        std::vector<Written> written;
        double engine = 0, build = 0;
        for (std::size_t k = 0; k < l.views.size(); ++k) {
          View& v = l.views[k];
          const auto tb = std::chrono::steady_clock::now();
          const std::string p = commit.use(effectiveParams(o, v.binding));
          build += msSince(tb);
          tl.lap(viewPrefix(v) + "kernel build");
          params += (params.empty() ? "" : "; ") + viewPrefix(v) + p;
          results[k] = dn.execute(v.stack);
          v.stack = AovStack{};
          tl.lap(viewPrefix(v) + "filter");
          const Result& r = results[k];
          nonFinite += r.nonFiniteTotal();
          checkNonFinite(o, where(f.path, v), r);
          for (const auto& kv : r.stageMs) stages[kv.first] += kv.second;
          engine += r.totalMs;
          build += r.buildMs;
          written.push_back({&v, &r.beauty, &r, p});
        }
        stages["engine"] = engine;
        stages["build"] = build;
        const auto tw = std::chrono::steady_clock::now();
        writeOutput(l, o, written, dev, out);
        stages["write"] = msSince(tw);
        tl.lap("write " + OIIO::Filesystem::filename(out));
        if (single) {
          if (!o.quiet)
            std::printf("fhdenoise: wrote %s (%dx%d%s, %.0f ms on %s)\n", out.c_str(),
                        results[0].width, results[0].height,
                        l.views.size() > 1
                            ? (", " + std::to_string(l.views.size()) + " view layers").c_str()
                            : "",
                        engine, dev.name.c_str());
          for (std::size_t k = 0; k < l.views.size(); ++k) printStages(o, l.views[k], results[k]);
          regression = regressionCheck(o, out, results[0]);
        }
      } catch (const Error& e) {
        if (single && o.jsonReport.empty()) throw;
        status = "failed";
        error = asOptions(e.what());
        if (!firstCode) firstCode = exitCodeOf(e.code());
        failed.push_back(f.number);
        if (single)
          std::fprintf(stderr, "fhdenoise: %s\n", error.c_str());
        else
          std::fprintf(stderr, "fhdenoise: frame %d: %s\n", f.number, error.c_str());
      }
    }
    const double ms = msSince(t0);
    if (!single && !o.quiet) {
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
    }
    js << (i ? ", " : "") << "{\"frame\": " << (f.number >= 0 ? std::to_string(f.number) : "null")
       << ", \"input\": " << io::jsonString(f.path) << ", \"output\": " << io::jsonString(out)
       << ", \"status\": " << io::jsonString(status);
    if (!error.empty()) js << ", \"error\": " << io::jsonString(error);
    js << ", \"roles\": " << roles;
    if (!views.empty()) js << ", \"view_layers\": " << views;
    js << ", \"params\": " << io::jsonString(params) << ", \"nonfinite_samples\": " << nonFinite
       << ", \"ms\": " << io::jsonNumber(ms) << ", \"stages_ms\": {";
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
  for (std::size_t i = 0; i < failed.size(); ++i)
    js << (i ? ", " : "") << (failed[i] >= 0 ? std::to_string(failed[i]) : "null");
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
  tl.print(o);
  if (!failed.empty()) {
    if (!single) {
      std::string list;
      for (int n : failed) list += (list.empty() ? "" : " ") + std::to_string(n);
      std::fprintf(stderr, "fhdenoise: %zu frame(s) failed: %s\n", failed.size(), list.c_str());
    }
    return firstCode;
  }
  return regression;
}

}  // namespace

int runDenoise(Options& o) {
  validateParams(o.params);
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  const std::vector<io::Frame> frames = io::expandFrames(o.inputs, o.frames);
  if (frames.empty()) throw Error(ErrorCode::InvalidArgument, "no INPUT given");
  std::vector<std::string> files;
  for (const auto& f : frames) files.push_back(f.path);
  if (std::isnan(o.maxError))
    throw Error(ErrorCode::InvalidArgument, "--max-error must be a number >= 0");
  if (!(o.progressive.stopTauD >= 0.0f) || !std::isfinite(o.progressive.stopTauD))
    throw Error(ErrorCode::InvalidArgument, "--stop-tau-d must be finite and >= 0");
  if (o.maxError >= 0 && o.refPath.empty())
    throw Error(ErrorCode::InvalidArgument, "--max-error needs --ref");
  if (!o.refPath.empty()) loadBeauty(o.refPath, "", o);  // an unusable --ref fails before work
  // A sequence: frames expanded from a pattern. A file named outright writes the output
  // named outright, '#' or '@' in its name or not.
  const bool sequence = !o.useProgressive && frames[0].number >= 0;
  if (sequence) {
    if (!o.refPath.empty())
      throw Error(ErrorCode::InvalidArgument, "--ref takes one INPUT, not a sequence");
    checkOutputFormat(o, o.output);
    const std::vector<std::string> outs = io::outputsFor(o.output, frames);
    io::checkWritable(outs[0]);
    return runFrames(o, frames, outs, false);
  }
  if (o.skipExisting || o.continueOnError)
    throw Error(ErrorCode::InvalidArgument,
                "--skip-existing and --continue-on-error are for frame sequences");
  const std::string out = o.output.empty() ? defaultOutput(files[0]) : o.output;
  checkOutputFormat(o, out);
  if (!o.writeAccumulated.empty()) checkOutputFormat(o, o.writeAccumulated);
  io::checkWritable(out);
  checkNotInput(o, out, files);
  if (o.useProgressive) {
    if (!o.jsonReport.empty())
      throw Error(ErrorCode::InvalidArgument,
                  "--json reports frames denoised apart, not --progressive");
    return runProgressive(o, files, out);
  }
  if (!o.writeAccumulated.empty() || !o.writeDoublings.empty())
    throw Error(ErrorCode::InvalidArgument,
                "--write-accumulated and --write-doublings need --progressive");
  if (files.size() != 1)
    throw Error(ErrorCode::InvalidArgument, "expected one INPUT (got " +
                                                std::to_string(files.size()) +
                                                "); several frames of one view need --progressive");
  return runFrames(o, {frames[0]}, {out}, true);
}

}  // namespace fhd::cli
