// SPDX-License-Identifier: Apache-2.0
// A whole EXR file through the filter: load every view layer's AOV stack with its roles, and
// write the denoised beauties back into a copy of the file. The command line, the Python
// module and add-ons all go through these two calls.
#pragma once
#include <fhd/denoiser.hpp>
#include <fhd/io/exr.hpp>
#include <fhd/io/layouts.hpp>
#include <map>
#include <string>
#include <vector>

namespace fhd::io {

struct LoadOptions {
  std::string layout = "auto";              // or a preset (layoutNames())
  std::map<std::string, std::string> maps;  // role name -> layer (--map)
  Guides guides = Guides::Primary;          // Blender: first-hit or denoising guides
  std::vector<std::string> viewLayers;      // these only; empty: every one
};

// One beauty with its own AOVs: a Blender view layer, or the file's only beauty.
struct View {
  std::string name;  // "ViewLayer"; "" for a file with one beauty
  Binding binding;
  AovStack stack;
};

struct LoadedFile {
  ExrFile file;
  std::vector<View> views;
  // The layers an earlier fhdenoise run wrote (the header's fhdenoise:denoised).
  std::vector<std::string> denoisedBefore;
};

// Reads `path` and binds the roles of each view layer (or those of options.viewLayers; a
// --map beauty named in full picks its view layer). Throws Error(NoInput), Error(BadInput)
// (naming a view layer the file lacks) or Error(InvalidArgument).
LoadedFile loadFile(const std::string& path, const LoadOptions& options);

// "ViewLayer: " for a named view layer, "" otherwise: a prefix for messages.
std::string viewPrefix(const View& v);
// A layer's name for messages and headers: "R,G,B" for the bare layer.
std::string layerLabel(const std::string& name);

// A library message with its Params fields named as the front ends name the options that set
// them: withOptionNames("Params::tauD ...", "--", '-') is "--tau-d ..." (the command line),
// with "" and '_' "tau_d ..." (Python's keywords). ProgressiveParams fields too.
std::string withOptionNames(std::string message, const std::string& prefix, char separator);

// One view's result.
struct ViewResult {
  const View* view = nullptr;
  const Plane* beauty = nullptr;   // RGB, width*height*3
  const Result* result = nullptr;  // its components, for OutputOptions::components; may be null
  std::string params;              // Params::describe() of the run, for the header
};

struct OutputOptions {
  bool passthrough = true;  // false: a plain R,G,B(,A) file of one view
  bool components = false;  // also the filtered components and residual
  std::string device;       // the device's name, for the header
};

// Writes each view's beauty over its own channels, under their own names and part
// (docs/aov-layouts.md): every other channel and header attribute passes through, and
// fhdenoise:version, :params, :device and :denoised are added. A PNG, JPEG or TIFF `out`
// (isDisplayFormat()) holds the first view's beauty alone, 8-bit sRGB. Atomic (temporary file,
// then rename). Throws Error(Internal) for a non-finite result (nothing is written),
// Error(InvalidArgument) for several views without passthrough, Error(CannotCreate).
void writeDenoised(const LoadedFile& file, const std::vector<ViewResult>& views,
                   const OutputOptions& options, const std::string& out);

}  // namespace fhd::io
