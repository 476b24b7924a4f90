// SPDX-License-Identifier: Apache-2.0
// fhdenoise command line: an options struct filled by CLI11, library calls, an exit code.
#include <OpenEXR/OpenEXRConfig.h>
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
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include "app.hpp"
#include "fhd_commit.hpp"
#include "json.hpp"

namespace {
using namespace fhd;
using namespace fhd::cli;

const char* kExitCodes =
    "Exit codes: 0 ok, 1 --max-error exceeded, 64 usage, 65 bad input data, 66 cannot open input, "
    "69 no OpenCL device,\n"
    "70 internal or kernel error, 71 out of memory, 73 cannot create output, 130/143 "
    "interrupted (SIGINT/SIGTERM).\n"
    "`fhdenoise INPUT -o OUTPUT` is short for `fhdenoise denoise INPUT -o OUTPUT`.";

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
  app.add_option("--radius", p.radius, "filter window radius, 0..64: (2r+1)^2 pixels; 0 = identity")
      ->group(g);
  app.add_option("--tau-d", p.tauD, "descriptor distance tolerance, >= 0")->group(g);
  app.add_option("--tau-n", p.tauN, "normal divergence tolerance, sqrt(1 - n.n'), >= 0")->group(g);
  app.add_option("--tau-x", p.tauX, "vertex distance tolerance in pixel footprints, >= 0")
      ->group(g);
  app.add_option("--tau-p", p.tauP,
                 "with a Position pass: plane tolerance, q's distance from p's tangent plane in "
                 "pixel footprints (plus 4 times p's own neighbours' distance from it), >= 0; "
                 "0 = off")
      ->group(g);
  app.add_option("--kind-stats", p.kindStats,
                 "below 8 spp: the glossy and transmission light's 5x5 interval and descriptor "
                 "over the neighbours of the pixel's own kind (surface, escaped after a mirror, "
                 "light), as its window's samples, 0 or 1; 0 = off")
      ->group(g);
  app.add_option("--tau-h", p.tauH,
                 "from 8 spp: hit-fraction tolerance (|Denoising Normal|, the share of a pixel's "
                 "samples that did not escape after a mirror), >= 0; 0 = off")
      ->group(g);
  app.add_option("--cover-ratio", p.coverRatio,
                 "from 8 spp, on the glossy light: a partly covered pixel at an edge refuses a "
                 "sample of lower hit fraction brighter than this times its own, >= 0; 0 = off")
      ->group(g);
  app.add_option("--dark-run", p.darkRun,
                 "with --cover-ratio: a pixel on a thin dark line of the glossy light (this "
                 "many neighbours each way along it as dark, two across brighter and of a lower "
                 "hit fraction) refuses samples that bright too, 0..2; 0 = off")
      ->group(g);
  app.add_option("--restore-sigma", p.restoreSigma,
                 "from 8 spp: the direct diffuse light scaled back to the input's energy, "
                 "blurred by a Gaussian of this many pixels, >= 0; 0 = off")
      ->group(g);
  app.add_option("--restore-margin", p.restoreMargin,
                 "below 8 spp: the same over a Gaussian three times as wide, putting back only "
                 "the share the clamp took beyond this (0.2: what is more than 1.2 times the "
                 "output's light); negative = off below 8 spp")
      ->group(g);
  app.add_option("--restore-glossy", p.restoreGlossy,
                 "below 8 spp: the glossy and transmission light scaled back to the input's "
                 "energy as the direct light is, with this margin; negative = off")
      ->group(g);
  app.add_option("--seen-albedo", p.seenAlbedo,
                 "from 8 spp, mirrors and glass: on a pixel with no diffuse colour the glossy or "
                 "transmission light is divided by the albedo seen through it (Denoising Albedo) "
                 "where that leaves its local variation below this times its own, >= 0; 0 = off")
      ->group(g);
  app.add_option("--seen-loose", p.seenLoose,
                 "with --seen-albedo: where the albedo seen is clean (a mirror, not a rough "
                 "plate's coin toss of albedos), the division is taken where it leaves the "
                 "light's local variation below this times its own, >= 0; 0 = off")
      ->group(g);
  app.add_option("--seen-guide", p.seenGuide,
                 "below 8 spp, mirrors and glass, with a Position pass: on a pixel with no "
                 "diffuse colour the albedo seen through it (Denoising Albedo) is a guide, its "
                 "log's 3x3 median moving the vertex along the normal by this many footprints, "
                 "so that the plane test refuses a sample whose albedo seen is a factor of about "
                 "exp(tau-p / this) off, >= 0; 0 = off")
      ->group(g);
  app.add_option("--kappa", p.kappa, "interval floor kappa*IQR/2; 0 = the literal |median-mean|")
      ->group(g);
  app.add_option("--eps-rel", p.epsRel, "interval floor relative to |median|")->group(g);
  app.add_option("--eps-abs", p.epsAbs, "interval floor relative to the frame-mean luminance")
      ->group(g);
  app.add_option("--k-out", p.kOut, "outlier bound: hi + k_out*(hi - lo)")->group(g);
  app.add_option("--k-out-escaped", p.kOutEscaped,
                 "on a pixel whose path escaped after mirror or glass bounces, the outlier bound "
                 "is at most hi + this*(hi - lo); negative = off")
      ->group(g);
  addEnum(app, "--similarity", p.similarity, "full, or geometry (the classical baseline)", g);
  addEnum(app, "--descriptor", p.descriptor, "mass (7 floats) or literal (6, scale-divided)", g);
  addEnum(app, "--weights", p.weights, "binary or smooth exp(-(d/tau_d)^2)", g);
  addEnum(app, "--outliers", p.outliers, "none, reject or clamp samples above the bound", g);
  addEnum(app, "--outlier-bound", p.outlierBound,
          "the bound's interval: the pixel's 5x5 (interval), the same less its largest sample, "
          "so that a lone firefly cannot raise it (loo), the latter for the samples within the "
          "pixel's 5x5 and the former beyond it (near), or auto (near at 1 spp, loo from 2)",
          g);
  addEnum(app, "--color-filter", p.colorFilter,
          "colour planes: none (unfiltered), descriptor (own tests) or pixel (3x3 Gaussian "
          "over the geometry)",
          g);
  app.add_option("--pixel-sigma", p.pixelSigma,
                 "with --color-filter pixel: the Gaussian's standard deviation in pixels")
      ->group(g);
  app.add_option("--emission-sigma", p.emissionSigma,
                 "with --color-filter pixel: the emission's own 3x3 Gaussian, across edges; 0 = "
                 "the window filter, as the light planes")
      ->group(g);
  app.add_option("--emission-sigma-light", p.emissionSigmaLight,
                 "with --emission-sigma: the emission's Gaussian where the pixel's own sample "
                 "hit a light (its share of a light's edge from more neighbours); 0 = "
                 "--emission-sigma")
      ->group(g);
  app.add_option("--emission-edge", p.emissionEdge,
                 "with --emission-sigma: at a light's straight edge (a partly lit run of 2n+1 "
                 "pixels along a column or row, all unlit within 2 on one side, all lit and even "
                 "on the other) the emission is the run's mean, 0..2; 0 = off")
      ->group(g);
  app.add_option("--lone-light-sigma", p.loneLightSigma,
                 "with --emission-sigma: a light's lone sample (no neighbour's sample hit it) "
                 "spread over its 5x5 by a Gaussian of this deviation, its energy kept; 0 = "
                 "through the emission's filter")
      ->group(g);
  app.add_option("--emission-unlit", p.emissionUnlit,
                 "with --emission-sigma: a pixel none of whose samples hit a light, with at most "
                 "one lit 4-neighbour, keeps this share of the emission its filter gave it, the "
                 "rest going back to the lit pixels beside it (energy kept), 0..1; 1 = off")
      ->group(g);
  app.add_option("--edge-sigma", p.edgeSigma,
                 "with --color-filter pixel: last, the light and colour planes (not the "
                 "emission) through a 3x3 Gaussian of this deviation across edges, the "
                 "renderer's pixel filter mixing an edge's two sides; / sqrt(spp / 8) above 8 "
                 "spp; 0 = none")
      ->group(g);
  app.add_option("--edge-sigma-indirect", p.edgeSigmaIndirect,
                 "with --edge-sigma: the diffuse indirect light's own deviation where it is "
                 "filtered at full resolution (above 4 spp with --indirect auto); / sqrt(spp / "
                 "8) above 8 spp alike; 0 = --edge-sigma")
      ->group(g);
  app.add_option("--spp", p.samples,
                 "samples per pixel of the input; 0 = from the header (Blender's "
                 "cycles.<layer>.samples, spp), else 1")
      ->group(g);
  app.add_option("--coarse-scale", p.coarseScale,
                 "the coarse level's grid, N times coarser, 1..16 (1 = no coarse level)")
      ->group(g);
  addEnum(app, "--indirect", p.indirect,
          "diffuse indirect light: auto (coarse up to 4 spp, else fine), coarse (on the "
          "coarse level), fine (apart, full resolution) or summed (with the direct light)",
          g);
  app.add_option("--starved", p.starved,
                 "windows accepting fewer samples than this (accepted pixels x samples per pixel) "
                 "blend towards the coarse level (0 = never)")
      ->group(g);
  app.add_option("--leave-out-direct", p.leaveOutDirect,
                 "from 8 spp, the direct diffuse light's outlier bound leaves its 5x5's N largest "
                 "samples out (2: where the third is under that bound), 1 or 2")
      ->group(g);
  app.add_option("--glossy-share", p.glossyShare,
                 "from 16 spp: where the clamp took more than this share of the glossy light's "
                 "energy, it blends towards the coarse level's (wholly at X + 0.4); negative = off")
      ->group(g);
  app.add_option("--coarse-direct", p.coarseDirect,
                 "0 or 1; 1 = the coarse level filters the direct diffuse light too, 0 = its "
                 "starved windows fall back to the coarse grid's block means")
      ->group(g);
  app.add_option("--refine-radius", p.refineRadius,
                 "up to 2 spp, a second pass over the diffuse light on the first pass's result "
                 "(the geometric tests alone), with this radius, 0..16 (0 = none)")
      ->group(g);
  app.add_option("--refine-indirect-radius", p.refineIndirectRadius,
                 "above 2 spp, the second pass over the diffuse indirect light alone, with this "
                 "radius, 0..16 (0 = none)")
      ->group(g);
  app.add_option("--orient-sigma", p.orientSigma,
                 "the direct diffuse light's oriented estimate where its structure is coherent "
                 "within a surface (sun through blinds, a shadow's edge): the accepted samples "
                 "weighted by a Gaussian of this deviation in pixels along it, blended in where "
                 "the window's mean is off it by more than its noise, >= 0; 0 = off")
      ->group(g);
  app.add_option("--orient-across", p.orientAcross,
                 "with --orient-sigma: the oriented Gaussian's deviation across the structure, > 0")
      ->group(g);
  addEnum(app, "--descriptor-source", p.descriptorSource,
          "component (one descriptor per component) or shared (beauty luminance)", g);
  addEnum(app, "--vertex", p.vertex, "vertex test: auto, position or depth", g);
  addEnum(app, "--escaped", p.escaped,
          "pixels that see the sky or a lamp through a mirror or glass (zero denoising normal): "
          "split (averaged only with each other; a pixel settled into the other kind at a "
          "clean edge gives its sample to neither), split-giving (a settled pixel gives as "
          "one of its new kind) or ignore",
          g);
  app.add_option("--fov", p.fovDegrees, "horizontal field of view in degrees; 0 = estimate")
      ->group(g);
  const std::string d = "Device";
  addEnum(app, "--kernels", p.kernels,
          "auto (fast on CPUs, tiled on GPUs), fast, tiled, or naive (the first correct kernels)",
          d);
  app.add_option("--tile-rows", p.tileRows,
                 "filter in bands of N rows (0 = only when over --device-memory or the device's "
                 "largest allocation)")
      ->group(d);
  app.add_option("--device-memory", p.deviceMemoryMB,
                 "device memory budget in MiB; larger frames are filtered in bands (0 = 3/4 of "
                 "the device, at most 4096)")
      ->check(CLI::NonNegativeNumber)
      ->group(d);
}

void addInputOptions(CLI::App& app, Options& o) {
  const std::string g = "Input";
  app.add_option("--layout", o.layout,
                 "AOV naming preset: auto, blender, pbrt, arnold, mitsuba, plain")
      ->check(CLI::IsMember(io::layoutNames()))
      ->group(g);
  app.add_option("--map", o.maps,
                 "override a role: ROLE=LAYER, the layer's full name or its name within the "
                 "view layer (albedo=DiffCol); repeatable; '+' sums layers")
      ->option_text("ROLE=LAYER")
      ->group(g);
  app.add_option("--view-layer", o.viewLayers,
                 "denoise this view layer only (repeatable; default: every view layer)")
      ->option_text("NAME")
      ->group(g);
  app.add_option("--guides", o.guides, "denoising (first non-specular hit) or primary passes")
      ->check(CLI::IsMember({"denoising", "primary"}))
      ->group(g);
}

int exitCode(const Error& e) { return exitCodeOf(e.code()); }

// --version: this build and what it runs on.
std::string versionText() {
  std::ostringstream s;
  const int v = OIIO::openimageio_version();
  s << "fhdenoise " << fhd::version() << " (commit " << FHD_COMMIT << ")\n"
    << "OpenImageIO " << v / 10000 << "." << v / 100 % 100 << "." << v % 100 << ", OpenEXR "
    << OPENEXR_VERSION_STRING << ", CLI11 " << CLI11_VERSION << "\n";
  try {
    std::vector<std::string> seen;
    for (const auto& d : fhd::listDevices()) {
      const std::string line = d.platform + ": " + d.platformVersion;
      if (std::find(seen.begin(), seen.end(), line) != seen.end()) continue;
      seen.push_back(line);
      s << "OpenCL platform " << line << "\n";
    }
    if (seen.empty()) s << "OpenCL: no platform with a device\n";
  } catch (const fhd::Error& e) {
    s << "OpenCL: " << e.what() << "\n";
  }
  std::string t = s.str();
  t.pop_back();  // CLI11 ends the text with a newline
  return t;
}

// Help text without CLI11's type annotations: "--radius N  ... (default 10)" instead of
// "--radius INT=10", "--similarity full|geometry" instead of "TEXT:{full,geometry}".
class Help : public CLI::Formatter {
 public:
  Help() { column_width(34); }
  std::string make_option_opts(const CLI::Option* opt) const override {
    if (opt->get_type_size() == 0) return "";  // a flag
    if (!opt->get_option_text().empty()) return " " + opt->get_option_text();
    std::string t = opt->get_type_name();
    if (const auto b = t.find(":{"); b != std::string::npos) {  // a choice: a|b|c
      std::string c = t.substr(b + 2, t.find('}', b) - b - 2);
      for (char& ch : c)
        if (ch == ',') ch = '|';
      return " " + c;
    }
    t = t.substr(0, t.find(':'));
    if (t == "INT" || t == "UINT") t = "N";
    if (t == "FLOAT") t = "X";
    if (t == "TEXT") t = "VALUE";
    return " " + t + (opt->get_expected_max() > 1 ? " ..." : "");
  }
  std::string make_option_name(const CLI::Option* opt, bool positional) const override {
    std::string n = CLI::Formatter::make_option_name(opt, positional);
    for (auto b = n.find('{'); b != std::string::npos; b = n.find('{'))  // "{false}"
      n.erase(b, n.find('}', b) - b + 1);
    return n;
  }
  std::string make_option_desc(const CLI::Option* opt) const override {
    std::string d = opt->get_description();
    const std::string def = opt->get_default_str();
    if (opt->get_type_size() != 0 && !def.empty() && def != "[]" && def != "\"\"")
      d += " (default " + def + ")";
    return d;
  }
};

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
  app.formatter(std::make_shared<Help>());
  app.set_version_flag("--version", std::function<std::string()>(versionText),
                       "print the version, the commit, and the OpenImageIO and OpenCL platform "
                       "versions");
  app.add_option("input", o.inputs, "input EXR file (multilayer or multi-part), or a frame pattern")
      ->option_text("FILE ...");
  app.add_option("-o,--output", o.output, "output EXR; default: INPUT.denoised.exr here")
      ->option_text("FILE");
  app.add_option("-d,--device", o.device,
                 "OpenCL device: index, name substring, cpu or gpu (env FHD_DEVICE)")
      ->option_text("DEVICE");
  app.add_flag("!--no-passthrough", o.passthrough, "write only the filtered beauty (and A)");
  app.add_flag("--write-components", o.writeComponents,
               "also write the filtered components and the residual: layers fhdenoise.<role>, or "
               "<view layer>.fhdenoise_<role> in a Blender file");
  app.add_flag("--fail-on-nonfinite", o.failOnNonFinite,
               "exit 65 instead of repairing non-finite input samples");
  app.add_flag("-v,--verbose", o.verbose,
               "print the device, the roles, and where the time went: each step in the order "
               "it ran (read, kernel build, filter, write), adding up to the wall time");
  app.add_flag("-q,--quiet", o.quiet, "print nothing but warnings and errors");
  app.add_flag("--in-place", o.inPlace,
               "allow an output that is its own input: it is replaced atomically (temporary + "
               "rename); without it such an output is refused");
  app.add_option_function<std::uint64_t>(
         "--max-pixels", [](std::uint64_t n) { fhd::io::setMaxPixels(n); },
         "refuse inputs whose data window holds more pixels (default 268435456 = 16384^2)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--ref", o.refPath, "reference EXR: print SSIM, PSNR and relMSE of the result")
      ->option_text("FILE");
  app.add_option("--max-error", o.maxError,
                 "with --ref: exit 1 when relMSE exceeds this (a regression check)");
  const std::string sg = "Frame sequences (INPUT and -o as patterns: in.####.exr -o out.####.exr)";
  app.add_flag("--skip-existing", o.skipExisting, "skip frames whose output exists (resume)")
      ->group(sg);
  app.add_flag("--continue-on-error", o.continueOnError,
               "go on past a failed frame; exit non-zero at the end, listing the failed frames")
      ->group(sg);
  app.add_option("--json", o.jsonReport,
                 "write a JSON report of every frame (or the one file) to FILE (- for stdout)")
      ->option_text("FILE")
      ->group(sg);
  app.add_option("--frames", o.frames,
                 "frames of an INPUT pattern (beauty.####.exr): 1-100, 1-100x2, 3,7,10-20")
      ->option_text("LIST");
  const std::string pg = "Progressive (several 1 spp frames of one view)";
  app.add_flag("--progressive", o.useProgressive,
               "accumulate the INPUT frames with tolerances tau(n) = tau(1) n^-alpha")
      ->group(pg);
  // "auto" for the engine's automatic value (a negative alpha, blendFrom 0), else a number
  // in [lo, hi].
  auto autoOr = [](const char* automatic, double lo, double hi) {
    return CLI::Validator(
        [=](std::string& v) -> std::string {
          if (v == "auto") {
            v = automatic;
            return {};
          }
          char* end = nullptr;
          const double x = std::strtod(v.c_str(), &end);
          if (v.empty() || *end != '\0' || !(x >= lo && x <= hi))
            return "'" + v + "' is not auto or a number in [" + CLI::detail::to_string(lo) + ", " +
                   CLI::detail::to_string(hi) + "]";
          return {};
        },
        "");
  };
  app.add_option("--alpha", o.progressive.alpha,
                 "schedule exponent alpha, >= 0; auto = 0 with --progressive-mode mean, 0.25 "
                 "with frames")
      ->transform(autoOr("-1", 0, 8))
      ->default_str("auto")
      ->group(pg);
  app.add_option("--blend-tile", o.progressive.blendTile,
                 "blend towards the running mean per NxN tile by the estimated error "
                 "(0 = off)")
      ->check(CLI::Range(0, 4096))
      ->group(pg);
  app.add_option("--blend-from", o.progressive.blendFrom,
                 "the blend from this many frames on, >= 2; auto = 16 with --progressive-mode "
                 "mean, 2 with frames")
      ->transform(autoOr("0", 2, 100000))
      ->default_str("auto")
      ->group(pg);
  app.add_option("--stop-tau-d", o.progressive.stopTauD,
                 "filtering switches off once tau_d(n) falls below this")
      ->group(pg);
  app.add_flag("--schedule-geometry", o.progressive.scheduleGeometry,
               "also tighten tau_n and tau_x with n (default: tau_d alone)")
      ->group(pg);
  app.add_option(
         "--write-doublings", o.writeDoublings,
         "write progressive_N.exr and accumulated_N.exr into this folder at N = 1, 2, 4, ...")
      ->option_text("FOLDER")
      ->group(pg);
  addEnum(app, "--progressive-mode", o.progressive.mode,
          "mean: filter the running mean of every plane; frames: filter each frame, average", pg);
  app.add_option("--write-accumulated", o.writeAccumulated,
                 "also write the unfiltered running mean to this EXR")
      ->option_text("FILE")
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
  BenchOptions bench;
  // The bundled 1280x720 stack, in the working directory's data/ (the source tree's root):
  // an installed binary holds no path into the tree it was built from.
  bench.input = "data/bench/room_1280x720.exr";
  auto* benchCmd = app.add_subcommand("bench", "time the engine pass and each kernel");
  benchCmd->add_option(
      "input", bench.input,
      "AOV stack to time (default: data/bench/room_1280x720.exr, from the source tree's root)");
  benchCmd->add_option("--size", bench.size, "resample the stack to WxH first (e.g. 1280x720)");
  benchCmd->add_option("--runs", bench.runs, "timed runs after one warm-up");
  benchCmd->add_option("--json", bench.json,
                       "also write the figures as JSON to FILE (- for stdout)");
  benchCmd->add_option("-d,--device", o.device, "OpenCL device: index, name substring, cpu or gpu");
  benchCmd->add_flag("--compare-kernels", bench.compareKernels,
                     "also time the naive kernels in the same runs, print the ratio and check "
                     "that both agree (exit 1 if not)");
  benchCmd
      ->add_option(
          "--baseline", bench.baseline,
          "also time a baseline in the same runs and print the ratio: previous (the "
          "defaults before the coarse level: indirect light summed, colour planes unfiltered) "
          "or geometry")
      ->check(CLI::IsMember({"previous", "geometry"}));
  addInputOptions(*benchCmd, o);
  addFilterOptions(*benchCmd, o);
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
    fhd::prepareOpenCLEnvironment();
    if (*info) return runInfo(infoPath, o);
    if (*devices) return runDevices(o.json);
    if (*benchCmd) return runBench(bench, o);
    if (*compare) return runCompare(cmpTest, cmpRef, cmpLayer, cmpRefLayer, o);
    if (o.inputs.empty()) {
      std::cerr << "fhdenoise: no INPUT given (see fhdenoise --help)\n";
      return 64;
    }
    // Options this run ignores are said to be ignored.
    if (!o.useProgressive)
      for (const char* opt : {"--alpha", "--blend-tile", "--blend-from", "--stop-tau-d",
                              "--schedule-geometry", "--progressive-mode"})
        if (app.count(opt))
          std::cerr << "fhdenoise: warning: " << opt << " has no effect without --progressive\n";
    if (!o.frames.empty() &&
        std::none_of(o.inputs.begin(), o.inputs.end(), fhd::io::isFramePattern))
      std::cerr << "fhdenoise: warning: --frames has no effect: no INPUT is a frame pattern "
                   "(in.####.exr)\n";
    return runDenoise(o);
  } catch (const fhd::Error& e) {
    std::cerr << "fhdenoise: " << asOptions(e.what()) << "\n";
    if (!e.detail().empty()) std::cerr << e.detail() << "\n";
    return exitCode(e);
  } catch (const std::bad_alloc&) {
    std::cerr << "fhdenoise: out of memory (the input, or the filter's planes for it, do not fit "
                 "this machine's memory; --device-memory filters large frames in bands)\n";
    return 71;
  } catch (const std::exception& e) {
    std::cerr << "fhdenoise: internal error: " << e.what() << "\n";
    return 70;
  }
}
