// SPDX-License-Identifier: Apache-2.0
// The command line's shared pieces: the options struct CLI11 fills, loading a file into an
// AOV stack with its roles, and the commands main() dispatches to.
#pragma once
#include <fhd/denoiser.hpp>
#include <fhd/io/exr.hpp>
#include <fhd/io/file.hpp>
#include <fhd/io/layouts.hpp>
#include <fhd/io/metrics.hpp>
#include <fhd/progressive.hpp>
#include <map>
#include <string>
#include <vector>

namespace fhd::cli {

struct Options {
  std::vector<std::string> inputs;
  std::string output;
  std::string device;
  std::string layout = "auto";
  std::vector<std::string> maps;
  std::vector<std::string> viewLayers;  // --view-layer: these only (default: every one)
  std::string guides = "primary";
  bool passthrough = true;
  bool writeComponents = false;
  bool failOnNonFinite = false;
  bool verbose = false;
  bool quiet = false;  // -q: warnings and errors only
  bool json = false;
  Params params;
  bool useProgressive = false;
  ProgressiveParams progressive;
  std::string writeAccumulated;
  std::string writeDoublings;
  std::string frames;
  std::string jsonReport;  // --json FILE or - for a frame sequence
  bool skipExisting = false;
  bool inPlace = false;  // an output may be its own input (replaced atomically)
  bool continueOnError = false;
  std::string refPath;   // --ref: regression check against this reference
  double maxError = -1;  // --max-error on relMSE; < 0 = no check
};

using View = io::View;
using Loaded = io::LoadedFile;
using io::viewPrefix;

// The exit code of an error category (BSD sysexits.h, docs/cli.md).
int exitCodeOf(ErrorCode code);
// A library message with the options that set the parameters it names (Params::tauD is
// --tau-d).
std::string asOptions(std::string message);

// "role=layer" pairs of --map. Throws Error(Usage).
std::map<std::string, std::string> parseMaps(const std::vector<std::string>& maps);
// Reads an EXR and finds the roles of each view layer with the options' layout, maps,
// guides and --view-layer (io::loadFile). Throws Error(BadInput) naming a view layer the file
// lacks.
Loaded load(const std::string& path, const Options& o);
// The parameters for this file: the options', with the vertex test adapted to its guides.
Params effectiveParams(const Options& o, const io::Binding& b);
// The beauty (or `layer`) of an EXR file as RGB floats.
AovStack loadBeauty(const std::string& path, const std::string& layer, const Options& o);
// Metrics of x (width*height RGB) against the beauty (or refLayer) of `ref`.
io::Metrics compareFiles(const std::string& test, const std::vector<float>& x, int w, int h,
                         const std::string& ref, const std::string& refLayer, const Options& o);
std::string metricsJson(const io::Metrics& m);

struct BenchOptions {
  std::string input;  // an AOV stack; default: the bundled room frame
  std::string size;   // WxH: resample the stack to this size
  int runs = 7;
  std::string json;             // FILE or -
  bool compareKernels = false;  // also run the naive kernels; compare speed and results
  std::string baseline;         // also time these parameters in the same runs: "previous"
};

int runDenoise(Options& o);  // one file, a frame sequence, or --progressive
int runInfo(const std::string& path, Options& o);
int runDevices(bool json);
int runBench(const BenchOptions& b, Options& o);
int runCompare(const std::string& test, const std::string& ref, const std::string& layer,
               const std::string& refLayer, const Options& o);

}  // namespace fhd::cli
