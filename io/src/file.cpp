// SPDX-License-Identifier: Apache-2.0
// Loading a file's view layers and writing the denoised result back (docs/aov-layouts.md).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fhd/error.hpp>
#include <fhd/io/file.hpp>

namespace fhd::io {
namespace {
std::vector<std::string> splitList(const std::string& s, const std::string& sep) {
  std::vector<std::string> out;
  std::size_t at = 0;
  while (!s.empty() && at <= s.size()) {
    const std::size_t e = s.find(sep, at);
    out.push_back(s.substr(at, e == std::string::npos ? std::string::npos : e - at));
    if (e == std::string::npos) break;
    at = e + sep.size();
  }
  return out;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}
}  // namespace

std::string withOptionNames(std::string m, const std::string& prefix, char separator) {
  static const std::pair<const char*, const char*> names[] = {
      {"Params::radius", "radius"},
      {"Params::kappa", "kappa"},
      {"Params::epsRel", "eps-rel"},
      {"Params::epsAbs", "eps-abs"},
      {"Params::tauD", "tau-d"},
      {"Params::tauN", "tau-n"},
      {"Params::tauX", "tau-x"},
      {"Params::tauP", "tau-p"},
      {"Params::kindStats", "kind-stats"},
      {"Params::kOutEscaped", "k-out-escaped"},
      {"Params::kOut", "k-out"},
      {"Params::fovDegrees", "fov"},
      {"Params::tileRows", "tile-rows"},
      {"Params::coarseScale", "coarse-scale"},
      {"Params::samples", "spp"},
      {"Params::starved", "starved"},
      {"Params::coarseDirect", "coarse-direct"},
      {"Params::leaveOutDirect", "leave-out-direct"},
      {"Params::glossyShare", "glossy-share"},
      {"Params::refineRadius", "refine-radius"},
      {"Params::refineIndirectRadius", "refine-indirect-radius"},
      {"Params::pixelSigma", "pixel-sigma"},
      {"Params::emissionSigma", "emission-sigma"},
      {"Params::emissionSigmaLight", "emission-sigma-light"},
      {"Params::emissionEdge", "emission-edge"},
      {"Params::loneLightSigma", "lone-light-sigma"},
      {"Params::emissionUnlit", "emission-unlit"},
      {"Params::edgeSigma", "edge-sigma"},
      {"Params::edgeSigmaIndirect", "edge-sigma-indirect"},
      {"Params::tauH", "tau-h"},
      {"Params::coverRatio", "cover-ratio"},
      {"Params::darkRun", "dark-run"},
      {"Params::restoreSigma", "restore-sigma"},
      {"Params::restoreMargin", "restore-margin"},
      {"Params::restoreGlossy", "restore-glossy"},
      {"Params::seenAlbedo", "seen-albedo"},
      {"Params::seenLoose", "seen-loose"},
      {"Params::seenGuide", "seen-guide"},
      {"Params::kernels", "kernels"},
      {"Params::deviceMemoryMB", "device-memory"},
      {"Params::vertex", "vertex"},
      {"Params::escaped", "escaped"},
      {"Params::outlierBound", "outlier-bound"},
      {"ProgressiveParams::alpha", "alpha"},
      {"ProgressiveParams::stopTauD", "stop-tau-d"},
      {"ProgressiveParams::blendTile", "blend-tile"}};
  for (const auto& [field, option] : names) {
    std::string name = prefix + option;
    std::replace(name.begin() + std::ptrdiff_t(prefix.size()), name.end(), '-', separator);
    const std::size_t len = std::strlen(field);
    for (auto at = m.find(field); at != std::string::npos; at = m.find(field, at)) {
      if (at + len < m.size() && std::isalnum((unsigned char)m[at + len])) {  // a longer name
        at += len;
        continue;
      }
      m.replace(at, len, name);
      at += name.size();
    }
  }
  return m;
}

std::string viewPrefix(const View& v) { return v.name.empty() ? "" : v.name + ": "; }
std::string layerLabel(const std::string& name) { return name.empty() ? "R,G,B" : name; }

LoadedFile loadFile(const std::string& path, const LoadOptions& o) {
  LoadedFile l;
  l.file = readExr(path);
  const std::vector<std::string> all = viewLayers(l.file, o.layout);
  std::vector<std::string> names;
  if (!o.viewLayers.empty()) {
    for (const std::string& want : o.viewLayers) {
      if (std::find(all.begin(), all.end(), want) == all.end() || want.empty())
        throw Error(ErrorCode::BadInput,
                    path + ": --view-layer " + want + ": no such view layer (" +
                        (all.size() == 1 && all[0].empty()
                             ? std::string("the file has none: it holds one beauty")
                             : "view layers: " + joined(all)) +
                        ")");
      if (std::find(names.begin(), names.end(), want) == names.end()) names.push_back(want);
    }
  } else if (auto mb = o.maps.find("beauty"); mb != o.maps.end() && all.size() > 1) {
    // A beauty named in full ("BG.Combined") picks its view layer.
    for (const std::string& v : all)
      if (mb->second.rfind(v + ".", 0) == 0 && l.file.findLayer(mb->second)) names = {v};
    if (names.empty()) names = all;
  } else {
    names = all;
  }
  for (const std::string& name : names) {
    View v;
    v.name = name;
    v.binding = bindRoles(l.file, o.layout, o.maps, o.guides, name);
    v.stack = buildStack(l.file, v.binding);
    l.views.push_back(std::move(v));
  }
  const auto& spec = l.file.parts[l.views[0].binding.outputPart].spec;
  l.denoisedBefore = splitList(spec.get_string_attribute("fhdenoise:denoised"), "; ");
  return l;
}

void writeDenoised(const LoadedFile& l, const std::vector<ViewResult>& views,
                   const OutputOptions& o, const std::string& out) {
  if (views.empty()) throw Error(ErrorCode::InvalidArgument, out + ": no view to write");
  if (views.size() > 1 && !o.passthrough)
    throw Error(ErrorCode::InvalidArgument,
                out + ": a plain file (no pass-through) holds one view layer's beauty");
  WriteSpec ws;
  ws.passthrough = o.passthrough;
  std::vector<std::string> denoised = o.passthrough ? l.denoisedBefore : std::vector<std::string>{};
  std::string params;
  for (const ViewResult& w : views) {
    for (float v : w.beauty->data)
      if (!std::isfinite(v))
        throw Error(ErrorCode::Internal, "the filter produced a non-finite value; nothing written");
    const Binding& b = w.view->binding;
    ws.replace.push_back({b.outputPart, b.outputChannels, &w.beauty->data});
    if (o.components && w.result) {
      // Blender reads "ViewLayer.fhdenoise_diffuse_light.R" as a pass of that view layer.
      const std::string pre = w.view->name.empty() ? "fhdenoise." : w.view->name + ".fhdenoise_";
      for (const auto& [role, plane] : w.result->components)
        ws.add.push_back({pre + roleName(role), &plane.data, OIIO::TypeDesc::FLOAT, b.outputPart});
      ws.add.push_back(
          {pre + "residual", &w.result->residual.data, OIIO::TypeDesc::FLOAT, b.outputPart});
    }
    const std::string label = o.passthrough ? layerLabel(b.outputLayer) : "R,G,B";
    if (std::find(denoised.begin(), denoised.end(), label) == denoised.end())
      denoised.push_back(label);
    params += (params.empty() ? "" : "; ") + viewPrefix(*w.view) + w.params;
  }
  ws.alphaFrom = views[0].view->binding.outputAlpha;
  if (isDisplayFormat(out)) {
    const Binding& b = views[0].view->binding;
    const Part& part = l.file.parts[b.outputPart];
    std::vector<float> alpha;
    if (b.outputAlpha >= 0) alpha = part.channelAsFloat(b.outputAlpha);
    writeDisplay(views[0].beauty->data, alpha.empty() ? nullptr : &alpha, part.spec.width,
                 part.spec.height, out);
    return;
  }
  std::string list;
  for (const auto& d : denoised) list += (list.empty() ? "" : "; ") + d;
  ws.attributes["fhdenoise:version"] = version();
  ws.attributes["fhdenoise:params"] = params;
  ws.attributes["fhdenoise:device"] = o.device;
  ws.attributes["fhdenoise:denoised"] = list;
  writeExr(l.file, ws, out);
}

}  // namespace fhd::io
