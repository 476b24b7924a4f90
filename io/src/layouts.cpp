// SPDX-License-Identifier: Apache-2.0
// Role detection from renderer channel names (docs/aov-layouts.md) and stack building.
#include <Imath/ImathMatrix.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fhd/error.hpp>
#include <fhd/io/layouts.hpp>
#include <sstream>

namespace fhd::io {
namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = char(std::tolower((unsigned char)c));
  return s;
}

// A candidate is "Name", "VL:Name" (any view layer prefix, "ViewLayer.Name"), terms joined
// by '+' are summed (each optional, at least one present), and "#c" picks one channel.
using Candidates = std::vector<std::string>;
struct Preset {
  std::string name;
  std::map<Role, Candidates> roles;
};

std::vector<Preset> presets(Guides g) {
  const bool den = g == Guides::Denoising;
  Candidates bNormal = den ? Candidates{"VL:Denoising Normal", "VL:Normal"}
                           : Candidates{"VL:Normal", "VL:Denoising Normal"};
  Candidates bDepth = den ? Candidates{"VL:Denoising Depth", "VL:Depth"}
                          : Candidates{"VL:Depth", "VL:Denoising Depth"};
  return {
      {"blender",
       {{Role::Beauty, {"VL:Noisy Image", "VL:Combined"}},
        {Role::Albedo, {"VL:Denoising Albedo", "VL:DiffCol", "VL:Diffuse Color"}},
        {Role::Normal, bNormal},
        {Role::Depth, bDepth},
        {Role::Position, {"VL:Position"}},
        {Role::DenoisingNormal, den ? Candidates{} : Candidates{"VL:Denoising Normal"}},
        {Role::DiffuseLight, {"VL:DiffDir", "VL:Diffuse Direct"}},
        {Role::DiffuseIndirect, {"VL:DiffInd", "VL:Diffuse Indirect"}},
        {Role::DiffuseColor, {"VL:DiffCol", "VL:Diffuse Color"}},
        {Role::GlossyLight, {"VL:GlossDir+VL:GlossInd", "VL:Glossy Direct+VL:Glossy Indirect"}},
        {Role::GlossyColor, {"VL:GlossCol", "VL:Glossy Color"}},
        {Role::TransmissionLight,
         {"VL:TransDir+VL:TransInd", "VL:Transmission Direct+VL:Transmission Indirect"}},
        {Role::TransmissionColor, {"VL:TransCol", "VL:Transmission Color"}},
        {Role::Emission,
         {"VL:Emit+VL:Env+VL:VolumeDir+VL:VolumeInd",
          "VL:Emission+VL:Environment+VL:Volume Direct+VL:Volume Indirect"}}}},
      {"pbrt",
       {{Role::Beauty, {""}},
        {Role::Albedo, {"Albedo"}},
        {Role::Normal, {"Ns", "N"}},
        {Role::Depth, {"P#z"}},  // camera-space position: planar depth is its z
        {Role::Position, {"P"}}}},
      {"arnold",
       {{Role::Beauty, {"", "RGBA"}},
        {Role::Albedo, {"denoise_albedo", "diffuse_albedo"}},
        {Role::Normal, {"N"}},
        {Role::Depth, {"Z"}},
        {Role::Position, {"P"}}}},
      {"mitsuba",
       {{Role::Beauty, {""}},
        {Role::Albedo, {"albedo", "alb"}},
        {Role::Normal, {"sh_normal", "nn", "normal", "normals", "n", "geo_normal"}},
        {Role::Depth, {"*#t", "depth", "dd"}},
        {Role::Position, {"position", "pos", "p"}}}},
      {"plain",
       {{Role::Beauty, {"", "RGBA", "rgba", "beauty", "Ci", "C", "Combined"}},
        {Role::Albedo,
         {"albedo", "Albedo", "denoise_albedo", "diffuse_albedo", "VRayDiffuseFilter", "a"}},
        {Role::Normal, {"N", "normal", "Ns", "sh_normal", "VRayNormals", "Normal"}},
        {Role::Depth, {"Z", "zfiltered", "depth", "Depth", "VRayZDepth"}},
        {Role::Position, {"P", "position", "VRayPosition", "Position"}}}},
  };
}

bool hasRGB(const Layer& l) {
  return (l.suffix.count("r") && l.suffix.count("g") && l.suffix.count("b")) ||
         (l.suffix.count("x") && l.suffix.count("y") && l.suffix.count("z"));
}

// The channel of a 1-channel role in this layer, or "" when it has none.
std::string singleChannel(const Layer& l, const std::string& want) {
  if (!want.empty()) return l.suffix.count(want) ? want : "";
  if (l.suffix.size() == 1) return l.suffix.begin()->first;
  for (const char* s : {"z", "t", "r", "y"})
    if (l.suffix.count(s)) return s;
  return "";
}

// The channels a layer has, for messages: "R,G,B,A".
std::string channelList(const ExrFile& file, const Layer& l) {
  std::string s;
  const OIIO::ImageSpec& spec = file.parts[l.part].spec;
  for (int c : l.channels) {
    const std::string& n = spec.channelnames[c];
    const auto d = n.rfind('.');
    s += (s.empty() ? "" : ",") + (d == std::string::npos ? n : n.substr(d + 1));
  }
  return s;
}

struct Matcher {
  const ExrFile& file;
  std::string viewLayer;  // "ViewLayer." once given or fixed by the beauty

  const Layer* byName(const std::string& name, bool vl, bool nocase) const {
    auto eq = [&](const std::string& a, const std::string& b) {
      return nocase ? lower(a) == lower(b) : a == b;
    };
    // Within a known view layer, its own passes only: another view layer's never stand in.
    if (vl && !viewLayer.empty()) {
      for (const Layer& l : file.layers)
        if (eq(l.name, viewLayer + name)) return &l;
      return nullptr;
    }
    for (const Layer& l : file.layers) {
      if (eq(l.name, name)) return &l;
      if (vl && l.name.size() > name.size() + 1 &&
          eq(l.name.substr(l.name.size() - name.size() - 1), "." + name))
        return &l;
    }
    return nullptr;
  }

  // A layer a user named (--map): the full name, else the name within the view layer
  // ("DiffCol" in "ViewLayer."), else the one layer whose name ends with ".name".
  const Layer* byUserName(const std::string& name) const {
    if (const Layer* l = byName(name, false, false)) return l;
    if (!viewLayer.empty())
      if (const Layer* l = byName(viewLayer + name, false, false)) return l;
    const Layer* only = nullptr;
    int count = 0;
    if (viewLayer.empty())
      for (const Layer& l : file.layers)
        if (l.name.size() > name.size() + 1 &&
            l.name.compare(l.name.size() - name.size() - 1, std::string::npos, "." + name) == 0)
          only = &l, ++count;
    return count == 1 ? only : nullptr;
  }

  // One candidate: every '+' term that exists; fails when none does or a shape is wrong.
  // With `missing` (a user's --map), terms that match no layer are listed there, and
  // layers without the channels the role needs in `wrongShape`: a sum must not drop one.
  bool match(const std::string& cand, Role role, bool nocase, RoleSource& out,
             std::vector<std::string>* missing = nullptr,
             std::vector<const Layer*>* wrongShape = nullptr) const {
    std::string chan;
    std::string body = cand;
    if (auto h = body.find('#'); h != std::string::npos) chan = body.substr(h + 1), body.resize(h);
    const bool single = roleChannels(role) == 1;
    RoleSource rs;
    std::stringstream ss(body);
    std::string term;
    std::vector<std::string> terms;
    while (std::getline(ss, term, '+')) terms.push_back(term);
    if (terms.empty()) terms.push_back("");
    for (const std::string& t0 : terms) {
      const bool vl = t0.rfind("VL:", 0) == 0;
      const std::string t = vl ? t0.substr(3) : t0;
      const Layer* l = nullptr;
      if (t == "*") {  // any layer with that single channel
        for (const Layer& c : file.layers)
          if (c.suffix.size() == 1 && c.suffix.count(chan)) l = &c;
      } else if (missing && !vl) {
        l = byUserName(t);
      } else {
        l = byName(t, vl, nocase);
      }
      if (!l) {
        if (missing) missing->push_back(t);
        continue;
      }
      if (single) {
        std::string c = singleChannel(*l, chan);
        if (c.empty()) {
          if (wrongShape) wrongShape->push_back(l);
          continue;
        }
        rs.channel = c;
      } else if (!hasRGB(*l)) {
        if (wrongShape) wrongShape->push_back(l);
        continue;
      }
      rs.fromDenoisingPass |= l->name.find("Denoising") != std::string::npos;
      rs.layers.push_back(int(l - file.layers.data()));
      rs.names.push_back(l->name);
      if (single) break;
    }
    if (rs.layers.empty()) return false;
    out = rs;
    return true;
  }

  bool find(const Candidates& cands, Role role, RoleSource& out) const {
    for (bool nocase : {false, true})
      for (const auto& c : cands)
        if (match(c, role, nocase, out)) return true;
    return false;
  }
};

// The name before ".Combined" or ".Noisy Image" (Blender's beauty passes), if `name` is one.
bool blenderBeauty(const std::string& name, std::string* viewLayer) {
  for (const char* b : {"Combined", "Noisy Image"}) {
    const std::string s = b;
    if (name == s) {
      if (viewLayer) *viewLayer = "";
      return true;
    }
    if (name.size() > s.size() + 1 &&
        name.compare(name.size() - s.size() - 1, std::string::npos, "." + s) == 0) {
      if (viewLayer) *viewLayer = name.substr(0, name.size() - s.size() - 1);
      return true;
    }
  }
  return false;
}

}  // namespace

std::string detectLayout(const ExrFile& f) {
  for (const Layer& l : f.layers)
    if (blenderBeauty(l.name, nullptr)) return "blender";
  auto has = [&](const char* n) { return f.findLayer(n) != nullptr; };
  if (has("Albedo") && (has("Ns") || has("P"))) return "pbrt";
  if (has("denoise_albedo") || has("diffuse_albedo") || has("diffuse_direct") ||
      has("specular_direct"))
    return "arnold";
  for (const Layer& l : f.layers)
    if (l.suffix.size() == 1 && l.suffix.count("t")) return "mitsuba";
  return "plain";
}

std::vector<std::string> viewLayers(const ExrFile& f, const std::string& layout) {
  const std::string lay = layout == "auto" || layout.empty() ? detectLayout(f) : layout;
  std::vector<std::string> out;
  if (lay == "blender")
    for (const Layer& l : f.layers) {
      std::string vl;
      if (blenderBeauty(l.name, &vl) && std::find(out.begin(), out.end(), vl) == out.end())
        out.push_back(vl);
    }
  if (out.empty()) out.push_back("");
  return out;
}

namespace {
std::string layerList(const ExrFile& f) {
  std::string s;
  for (const Layer& l : f.layers)
    s += (s.empty() ? "" : ", ") + (l.name.empty() ? "(bare)" : l.name);
  return s;
}
}  // namespace

std::string RoleSource::describe() const {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : " + ") + (n.empty() ? "R,G,B" : n);
  if (!channel.empty()) s += " (" + channel + ")";
  return s;
}

std::vector<std::string> layoutNames() {
  std::vector<std::string> n{"auto"};
  for (const auto& p : presets(Guides::Denoising)) n.push_back(p.name);
  return n;
}

Binding bindRoles(const ExrFile& file, const std::string& layoutIn,
                  const std::map<std::string, std::string>& overrides, Guides guides,
                  const std::string& viewLayer) {
  const auto all = presets(guides);
  const std::string layout = layoutIn == "auto" || layoutIn.empty() ? detectLayout(file) : layoutIn;
  const Preset* preset = nullptr;
  for (const auto& p : all)
    if (p.name == layout) preset = &p;
  if (!preset) {
    std::string names;
    for (const auto& n : layoutNames()) names += (names.empty() ? "" : ", ") + n;
    throw Error(ErrorCode::InvalidArgument,
                "--layout " + layoutIn + ": unknown layout (one of " + names + ")");
  }
  const Preset& plain = all.back();
  Binding b;
  b.layout = layout;
  b.viewLayer = viewLayer;
  Matcher m{file, viewLayer.empty() ? "" : viewLayer + "."};

  for (const auto& kv : overrides)
    if (!roleFromName(kv.first))
      throw Error(
          ErrorCode::InvalidArgument,
          "--map " + kv.first + "=" + kv.second +
              ": unknown role (beauty, albedo, normal, depth, position, diffuse_light, "
              "diffuse_indirect, diffuse_color, glossy_light, glossy_color, transmission_light, "
              "transmission_color, emission, denoising_normal)");
  for (Role r : kAllRoles) {
    RoleSource rs;
    auto ov = overrides.find(roleName(r));
    if (ov != overrides.end()) {
      std::vector<std::string> missing;
      std::vector<const Layer*> wrong;
      const bool found = m.match(ov->second, r, false, rs, &missing, &wrong);
      const std::string what = file.path + ": --map " + ov->first + "=" + ov->second + ": ";
      const std::string in = viewLayer.empty() ? "" : " in view layer " + viewLayer;
      if (!missing.empty())
        throw Error(ErrorCode::BadInput,
                    what + "no layer " + missing[0] + in + " (layers: " + layerList(file) + ")");
      if (!wrong.empty() || !found) {
        const std::string need =
            roleChannels(r) == 1 ? "one channel (Z, T, R or Y)" : "R,G,B or X,Y,Z channels";
        const Layer* w = wrong.empty() ? nullptr : wrong[0];
        throw Error(ErrorCode::BadInput,
                    what +
                        (w ? "the layer " + (w->name.empty() ? "(bare)" : w->name) +
                                 " has channels " + channelList(file, *w)
                           : std::string("no usable layer")) +
                        "; a " + roleName(r) + " needs " + need);
      }
    } else {
      auto it = preset->roles.find(r);
      bool found = it != preset->roles.end() && m.find(it->second, r, rs);
      if (!found && preset != &plain) {
        auto pt = plain.roles.find(r);
        found = pt != plain.roles.end() && m.find(pt->second, r, rs);
      }
      if (!found) continue;
    }
    if (r == Role::Beauty) {
      const std::string& n = rs.names[0];
      if (auto d = n.rfind('.'); d != std::string::npos) m.viewLayer = n.substr(0, d + 1);
    }
    b.roles[r] = rs;
  }
  auto bi = b.roles.find(Role::Beauty);
  if (bi == b.roles.end())
    throw Error(ErrorCode::BadInput, file.path + ": no beauty layer found (layers: " +
                                         layerList(file) + "); name one with --map beauty=LAYER");
  const Layer& beauty = file.layers[bi->second.layers[0]];
  b.beautyPart = beauty.part;
  for (const char* s : {"r", "g", "b", "a"})
    if (beauty.suffix.count(s)) b.beautyChannels.push_back(beauty.suffix.at(s));
  if (!beauty.suffix.count("r") || !beauty.suffix.count("g") || !beauty.suffix.count("b"))
    throw Error(ErrorCode::BadInput,
                file.path + ": the beauty layer " + (beauty.name.empty() ? "(bare)" : beauty.name) +
                    " has no R, G and B channels; name an RGB layer with --map beauty=LAYER");
  if (beauty.suffix.count("a")) b.alphaChannel = beauty.suffix.at("a");
  if (b.viewLayer.empty() && layout == "blender") blenderBeauty(beauty.name, &b.viewLayer);
  // The result goes to the beauty's own channels; Blender's Noisy Image is the noisy copy of
  // Combined, so with both the result goes to Combined and the noisy input stays.
  const Layer* target = &beauty;
  if (layout == "blender" && beauty.name.size() >= 11 &&
      beauty.name.compare(beauty.name.size() - 11, 11, "Noisy Image") == 0) {
    const std::string combined = beauty.name.substr(0, beauty.name.size() - 11) + "Combined";
    const Layer* c = file.findLayer(combined);
    if (c && c->part == beauty.part && c->suffix.count("r") && c->suffix.count("g") &&
        c->suffix.count("b"))
      target = c;
  }
  b.outputPart = target->part;
  b.outputLayer = target->name;
  for (const char* s : {"r", "g", "b"}) b.outputChannels.push_back(target->suffix.at(s));
  b.outputAlpha = target->suffix.count("a") ? target->suffix.at("a") : b.alphaChannel;

  auto has = [&](Role r) { return b.roles.count(r) != 0; };
  const bool lights = has(Role::DiffuseLight) || has(Role::DiffuseIndirect) ||
                      has(Role::GlossyLight) || has(Role::TransmissionLight);
  if (!lights && has(Role::Albedo))
    b.notes.push_back("no light passes: the diffuse light is beauty / albedo");
  if (!lights && !has(Role::Albedo))
    b.notes.push_back("no albedo and no light passes: the beauty is filtered as one component");
  if (!has(Role::Normal)) b.notes.push_back("no normal: the normal test is off");
  if (!has(Role::Depth))
    b.notes.push_back("no depth: the vertex-distance test is off");
  else if (!has(Role::Position))
    b.notes.push_back("no position: the vertex test compares depth");
  if (layout == "arnold")
    b.notes.push_back("Arnold light AOVs are not demodulated: beauty / albedo is used");
  return b;
}

float headerFovDegrees(const OIIO::ImageSpec& spec, std::string* source) {
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  for (const char* name : {"fov", "fieldOfView", "cameraFov"}) {
    const OIIO::ParamValue* p = spec.find_attribute(name, OIIO::TypeFloat, false);
    if (!p) continue;
    const float v = p->get_float();
    if (v > 0 && v < 180) {
      if (source) *source = name;
      return v;
    }
  }
  auto matrix = [&](std::initializer_list<const char*> names, const char** found, Imath::M44d& m) {
    for (const char* name : names) {
      const OIIO::ParamValue* p = spec.find_attribute(name, OIIO::TypeMatrix44, false);
      if (!p) continue;
      const float* f = static_cast<const float*>(p->data());
      for (int i = 0; i < 16; ++i) m[i / 4][i % 4] = f[i];
      *found = name;
      return true;
    }
    return false;
  };
  Imath::M44d toCam, toNdc;
  const char *camName = nullptr, *ndcName = nullptr;
  if (!matrix({"worldToCamera", "worldtocamera"}, &camName, toCam) ||
      !matrix({"worldToNDC", "worldtoNDC", "worldtondc", "worldtoscreen"}, &ndcName, toNdc))
    return 0.0f;
  // The projection P with p_ndc ~ p_cam * P (row vectors, OpenEXR's convention), or its
  // transpose when the matrices were written for column vectors. A perspective divides by
  // camera z: column 3 of P is (0, 0, w, 0) with w != 0, which tells the conventions apart.
  auto perspective = [](const Imath::M44d& P) {
    double big = 0;
    for (int i = 0; i < 16; ++i) big = std::max(big, std::fabs(P[i / 4][i % 4]));
    const double eps = 1e-6 * big;
    return big > 0 && std::fabs(P[2][3]) > eps && std::fabs(P[0][3]) <= eps &&
           std::fabs(P[1][3]) <= eps && std::fabs(P[3][3]) <= eps;
  };
  Imath::M44d P = toCam.inverse() * toNdc;
  if (!perspective(P)) {
    P = (toNdc * toCam.inverse()).transposed();
    if (!perspective(P)) return 0.0f;
  }
  const double sx = std::fabs(P[0][0] / P[2][3]), sy = std::fabs(P[1][1] / P[2][3]);
  // NDC in [0, 1] adds half of w to x: x_ndc = 0.5 + 0.5 x / (z tan(fov / 2)).
  const bool unit = std::fabs(std::fabs(P[2][0] / P[2][3]) - 0.5) < 1e-3;
  double tanHalf = (unit ? 0.5 : 1.0) / sx;
  // NDC spans the display window on each axis (OpenEXR's definition), so that sy / sx is the
  // aspect ratio; equal scales on a non-square image mean the unit range spans the shorter
  // axis instead (pbrt-v4's fov is that of the shorter axis): widen to the full width.
  const int w = spec.full_width > 0 ? spec.full_width : spec.width;
  const int h = spec.full_height > 0 ? spec.full_height : spec.height;
  if (w != h && std::fabs(sx - sy) <= 1e-4 * sx) tanHalf *= double(w) / double(std::min(w, h));
  const double fov = 2.0 * std::atan(tanHalf) * kDeg;
  if (!(fov > 0 && fov < 180)) return 0.0f;
  if (source) *source = std::string(camName) + " and " + ndcName;
  return float(fov);
}

int headerSamples(const OIIO::ImageSpec& spec, const std::string& viewLayer, std::string* source) {
  auto parse = [](const OIIO::ParamValue& p) -> int {
    if (p.type() == OIIO::TypeInt) return p.get_int();
    if (p.type() == OIIO::TypeString) {
      const std::string v = p.get_string();
      char* end = nullptr;
      const long n = std::strtol(v.c_str(), &end, 10);
      return end && *end == '\0' && n > 0 && n < (1L << 30) ? int(n) : 0;
    }
    return 0;
  };
  int any = 0;
  std::string anyName;
  for (const auto& p : spec.extra_attribs) {
    const std::string n = p.name().string();
    const bool cycles =
        n.rfind("cycles.", 0) == 0 && n.size() > 15 && n.compare(n.size() - 8, 8, ".samples") == 0;
    if (!cycles && n != "spp" && n != "samples") continue;
    const int v = parse(p);
    if (v <= 0) continue;
    if (cycles && !viewLayer.empty() && n == "cycles." + viewLayer + ".samples") {
      if (source) *source = n;
      return v;
    }
    if (!any) any = v, anyName = n;
  }
  if (source && any) *source = anyName;
  return any;
}

Params paramsFor(const Params& base, const Binding& b) {
  Params p = base;
  auto n = b.roles.find(Role::Normal), x = b.roles.find(Role::Position);
  if (p.vertex == Vertex::Auto && n != b.roles.end() && x != b.roles.end() &&
      n->second.fromDenoisingPass && !x->second.fromDenoisingPass)
    p.vertex = Vertex::Depth;
  return p;
}

namespace {
std::string layerLabel(const std::string& n) { return n.empty() ? "R,G,B" : n; }
}  // namespace

AovStack buildStack(const ExrFile& file, const Binding& b) {
  const OIIO::ImageSpec& bs = file.parts[b.beautyPart].spec;
  AovStack s;
  s.width = bs.width;
  s.height = bs.height;
  s.fovDegrees = headerFovDegrees(bs);
  if (!b.viewLayer.empty()) {
    s.samples = headerSamples(bs, b.viewLayer);
  } else {
    // The beauty's view layer: "ViewLayer" of "ViewLayer.Combined".
    const std::string& bn = file.layers[b.roles.at(Role::Beauty).layers[0]].name;
    const auto dot = bn.find('.');
    s.samples = headerSamples(bs, dot == std::string::npos ? "" : bn.substr(0, dot));
  }
  s.fovWidth = bs.full_width;
  for (const auto& [role, src] : b.roles) {
    for (int li : src.layers) {
      const Layer* l = &file.layers[li];
      if (!l->caseClashes.empty())
        throw Error(ErrorCode::BadInput,
                    file.path + ": layer " + layerLabel(l->name) + " (" + roleName(role) +
                        ") has channels " + l->caseClashes[0] +
                        ", which differ only in case: which one to read is ambiguous; rename one");
      const OIIO::ImageSpec& ps = file.parts[l->part].spec;
      if (ps.width != bs.width || ps.height != bs.height || ps.x != bs.x || ps.y != bs.y)
        throw Error(ErrorCode::BadInput,
                    file.path + ": layer " + l->name + " (" + roleName(role) + ") is " +
                        std::to_string(ps.width) + "x" + std::to_string(ps.height) + " at (" +
                        std::to_string(ps.x) + "," + std::to_string(ps.y) + ") but the beauty is " +
                        std::to_string(bs.width) + "x" + std::to_string(bs.height) + " at (" +
                        std::to_string(bs.x) + "," + std::to_string(bs.y) +
                        "): every part must share the data window");
    }
    const int nc = roleChannels(role);
    Plane& p = s.set(role, nc);
    for (int li : src.layers) {
      const Layer* l = &file.layers[li];
      const Part& part = file.parts[l->part];
      std::vector<std::string> sufs;
      if (nc == 1)
        sufs = {src.channel};
      else if (l->suffix.count("r") && l->suffix.count("g") && l->suffix.count("b"))
        sufs = {"r", "g", "b"};
      else
        sufs = {"x", "y", "z"};
      for (int k = 0; k < nc; ++k) {
        const std::vector<float> ch = part.channelAsFloat(l->suffix.at(sufs[k]));
        for (std::size_t i = 0; i < ch.size(); ++i) p.data[i * nc + k] += ch[i];
      }
    }
  }
  return s;
}

}  // namespace fhd::io
