// SPDX-License-Identifier: Apache-2.0
// AOV layouts: which layers of a file play which role (docs/aov-layouts.md), and the AOV
// stack built from them.
#pragma once
#include <fhd/aov.hpp>
#include <fhd/denoiser.hpp>
#include <fhd/io/exr.hpp>
#include <map>
#include <string>
#include <vector>

namespace fhd::io {

// Which vertex the guides describe when a file has both (Blender): the first non-specular
// hit (the denoising passes, docs/aov-layouts.md) or the first hit.
enum class Guides { Denoising, Primary };

struct RoleSource {
  std::vector<int> layers;         // indices into ExrFile::layers, summed
  std::vector<std::string> names;  // their names
  std::string channel;             // for a 1-channel role: the suffix read ("z", "t")
  bool fromDenoisingPass = false;
  std::string describe() const;  // "ViewLayer.DiffDir + ViewLayer.DiffInd"
};

struct Binding {
  std::string layout;     // the preset that matched: blender, pbrt, mitsuba, arnold, plain
  std::string viewLayer;  // Blender's view layer ("ViewLayer"), "" for a file with one beauty
  std::map<Role, RoleSource> roles;
  int beautyPart = 0;
  std::vector<int> beautyChannels;  // R,G,B (and A) of the beauty layer
  int alphaChannel = -1;
  // Where the result goes: the R,G,B channels of the beauty layer, or of the view layer's
  // Combined when the beauty is Blender's Noisy Image (Combined then holds the result, the
  // noisy input stays in Noisy Image). Written under their own names and part.
  int outputPart = 0;
  std::vector<int> outputChannels;  // R, G, B
  int outputAlpha = -1;             // that layer's A, or the beauty's
  std::string outputLayer;          // its name, "" for bare R,G,B
  std::vector<std::string> notes;   // what is missing and what the filter does instead
};

// The names of the presets --layout accepts.
std::vector<std::string> layoutNames();

// The layout a file's channel names follow ("blender", "pbrt", ...): what "auto" picks.
std::string detectLayout(const ExrFile& file);

// The beauties of a file that carry their own AOVs: Blender's view layers ("ViewLayer",
// "BG", each with a Combined or Noisy Image), in file order; {""} for every other file.
std::vector<std::string> viewLayers(const ExrFile& file, const std::string& layout);

// Finds the roles of one view layer (one of viewLayers(); "" for the file's only beauty).
// layout: "auto" or a preset; overrides: role name -> layer name (--map), a full name or one
// within the view layer ("DiffCol" for "ViewLayer.DiffCol").
// Throws Error(BadInput) naming the file when there is no beauty or a --map layer is absent,
// and Error(Usage) for an unknown role or layout.
Binding bindRoles(const ExrFile& file, const std::string& layout,
                  const std::map<std::string, std::string>& overrides, Guides guides,
                  const std::string& viewLayer = "");

// The parameters for a binding: `base`, with the guide policy every caller shares. Blender's
// denoising normal follows mirrors while Position stops at them: comparing the two would mix
// vertices, so with Vertex::Auto the vertex test then compares the denoising depth alone.
Params paramsFor(const Params& base, const Binding& binding);

// The AOV stack of those roles, as floats. Throws Error(BadInput) when a part's size differs.
AovStack buildStack(const ExrFile& file, const Binding& binding);

// The horizontal field of view, in degrees, that a header records, or 0 when it records none.
// Read, in this order: a float attribute fov, fieldOfView or cameraFov (degrees, horizontal);
// or the standard worldToCamera and worldToNDC matrices (also as OIIO's worldtoscreen),
// whose product gives the projection, with NDC spanning [-1, 1] or [0, 1] (pbrt-v4), in row-
// or column-vector convention, over each axis of the display window or (equal scales, as
// pbrt-v4 writes them) over its shorter axis. `source` receives the attribute's name.
float headerFovDegrees(const OIIO::ImageSpec& spec, std::string* source = nullptr);

// Samples per pixel that a header records, or 0 when it records none: Blender's
// cycles.<view layer>.samples (the view layer of `viewLayer` when given, else any), or an
// integer attribute spp or samples. `source` receives the attribute's name.
int headerSamples(const OIIO::ImageSpec& spec, const std::string& viewLayer = "",
                  std::string* source = nullptr);

}  // namespace fhd::io
