// SPDX-License-Identifier: Apache-2.0
// Host-side preparation: component plan, validity flags, guides, tolerance block, defines.
#include "prepare.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <fhd/error.hpp>
#include <limits>
#include <optional>
#include <sstream>
#include <thread>

namespace fhd {

ComponentPlan planComponents(const AovStack& stack, bool splitIndirect) {
  return planComponents(stack.view(), splitIndirect);
}

ComponentPlan planComponents(const StackView& stack, bool splitIndirect) {
  ComponentPlan plan;
  // Lights that share one colour (direct and indirect diffuse), then the colour.
  auto addLights = [&](std::initializer_list<Role> lights, Role colour) {
    std::vector<Role> present;
    for (Role r : lights)
      if (stack.has(r)) present.push_back(r);
    if (present.empty()) return;
    const int col = stack.has(colour) ? int(plan.entries.size() + present.size()) : -1;
    for (Role r : present) plan.entries.push_back({r, col, false});
    if (col >= 0) plan.entries.push_back({colour, -1, true});
  };
  if (stack.has(Role::DiffuseLight) || stack.has(Role::DiffuseIndirect) ||
      stack.has(Role::GlossyLight) || stack.has(Role::TransmissionLight)) {
    if (splitIndirect || !stack.has(Role::DiffuseLight))
      addLights({Role::DiffuseLight, Role::DiffuseIndirect}, Role::DiffuseColor);
    else
      addLights({Role::DiffuseLight}, Role::DiffuseColor);  // prepare() adds the indirect
    addLights({Role::GlossyLight}, Role::GlossyColor);
    addLights({Role::TransmissionLight}, Role::TransmissionColor);
    if (stack.has(Role::Emission)) plan.entries.push_back({Role::Emission, -1, false});
  } else if (stack.has(Role::Albedo)) {
    // beauty = E * albedo: the diffuse light is the beauty demodulated by the albedo.
    plan.demodulateBeauty = true;
    plan.entries.push_back({Role::DiffuseLight, 1, false});
    plan.entries.push_back({Role::Albedo, -1, true});
  } else {
    plan.entries.push_back({Role::Beauty, -1, false});
  }
  return plan;
}

std::string ComponentPlan::summary() const {
  std::ostringstream s;
  bool first = true;
  for (const Entry& e : entries) {
    if (e.isColour) continue;
    s << (first ? "" : " + ");
    first = false;
    if (demodulateBeauty)
      s << "F(beauty / albedo) * F(albedo)";
    else if (e.colour >= 0)
      s << "F(" << roleName(e.role) << ") * F(" << roleName(entries[e.colour].role) << ")";
    else
      s << "F(" << roleName(e.role) << ")";
  }
  return s.str();
}

long long Result::nonFiniteTotal() const {
  long long n = 0;
  for (const auto& kv : inputStats) n += kv.second.nonFinite;
  return n;
}

namespace detail {
namespace {

// Reads one plane of a StackView: channel c of pixel i, as float.
struct Reader {
  const unsigned char* base = nullptr;
  std::ptrdiff_t ps = 0, rs = 0;
  std::size_t width = 0;
  bool half = false;
  bool dense = false;  // rows one after another: pixel i at i * ps
  Reader(const StackView& s, Role r) {
    const ImageView& v = s.planes.at(r);
    const std::size_t size = v.type == PixelType::Float16 ? 2 : 4;
    base = static_cast<const unsigned char*>(v.data);
    ps = v.pixelStride ? v.pixelStride : std::ptrdiff_t(v.channels * size);
    rs = v.rowStride ? v.rowStride : ps * s.width;
    width = std::size_t(s.width);
    half = v.type == PixelType::Float16;
    dense = rs == ps * std::ptrdiff_t(width);
  }
  // Pixel i's first channel.
  const unsigned char* at(std::size_t i) const {
    if (dense) return base + std::ptrdiff_t(i) * ps;
    const std::size_t y = i / width, x = i - y * width;
    return base + std::ptrdiff_t(y) * rs + std::ptrdiff_t(x) * ps;
  }
  // Channel c of the pixel at p.
  float channel(const unsigned char* p, int c) const {
    if (half) {
      std::uint16_t h;
      std::memcpy(&h, p + 2 * c, 2);
      return halfToFloat(h);
    }
    float f;
    std::memcpy(&f, p + 4 * c, 4);
    return f;
  }
  float operator()(std::size_t i, int c) const { return channel(at(i), c); }
};

// A sample is usable when every channel is finite and none is negative.
F4 sanitize(float c[3], InputStats& st) {
  F4 out;
  const bool finite = std::isfinite(c[0]) && std::isfinite(c[1]) && std::isfinite(c[2]);
  if (!finite) {
    ++st.nonFinite;
    return out;
  }
  // Round-off below zero (a pass written as a difference of two others: -3e-9) is zero, not
  // a negative sample: within 1e-6 of the sample's largest channel, or of 1.
  const float tol = -1e-6f * std::max(1.0f, std::max(std::fabs(c[0]),
                                                     std::max(std::fabs(c[1]), std::fabs(c[2]))));
  for (int k = 0; k < 3; ++k)
    if (c[k] < 0.0f && c[k] >= tol) c[k] = 0.0f;
  if (c[0] < 0 || c[1] < 0 || c[2] < 0) {
    ++st.negative;
    return out;
  }
  out.x = c[0], out.y = c[1], out.z = c[2], out.w = 1.0f;
  return out;
}

void uploadPlane(const StackView& s, Role r, F4* dst, std::map<Role, InputStats>& stats) {
  const Reader read(s, r);
  const int nc = std::min(s.planes.at(r).channels, 3);
  std::vector<InputStats> part(hostThreads(s.pixels()));
  parallelRanges(s.pixels(), [&](std::size_t i0, std::size_t i1, unsigned t) {
    for (std::size_t i = i0; i < i1; ++i) {
      const unsigned char* p = read.at(i);
      float c[3];
      c[0] = read.channel(p, 0);
      c[1] = nc > 1 ? read.channel(p, 1) : c[0];
      c[2] = nc > 2 ? read.channel(p, 2) : c[0];
      // The common case first: every channel finite and none negative (NaN fails each test).
      constexpr float big = std::numeric_limits<float>::max();
      if (c[0] >= 0.0f && c[1] >= 0.0f && c[2] >= 0.0f && c[0] <= big && c[1] <= big && c[2] <= big)
        dst[i] = F4{c[0], c[1], c[2], 1.0f};
      else
        dst[i] = sanitize(c, part[t]);
    }
  });
  InputStats& st = stats[r];
  for (const InputStats& q : part) st.nonFinite += q.nonFinite, st.negative += q.negative;
}

// Adds plane r to dst: a sum is usable where both terms are.
void addPlane(const StackView& s, Role r, F4* dst, std::map<Role, InputStats>& stats) {
  std::vector<F4> term(s.pixels());
  uploadPlane(s, r, term.data(), stats);
  parallelRanges(s.pixels(), [&](std::size_t i0, std::size_t i1, unsigned) {
    for (std::size_t i = i0; i < i1; ++i) {
      const F4 a = dst[i], b = term[i];
      dst[i] = a.w != 0.0f && b.w != 0.0f ? F4{a.x + b.x, a.y + b.y, a.z + b.z, 1.0f} : F4{};
    }
  });
}

bool isHitDepth(float z) { return std::isfinite(z) && z > 0.0f && z < 1e9f; }

// f(y0, y1) over contiguous ranges of the rows [0, H) of a W-pixel-wide image, on the host's
// threads as parallelRanges shares its pixels.
template <class F>
void parallelRows(int W, int H, F&& f) {
  const std::size_t w = std::size_t(std::max(W, 1));
  parallelRanges(std::size_t(H) * w, [&](std::size_t i0, std::size_t i1, unsigned) {
    f(int((i0 + w - 1) / w), int((i1 + w - 1) / w));
  });
}

// A box mean of radius r over src (W x H), the window clipped to the frame.
std::vector<float> boxMean(const std::vector<float>& src, int W, int H, int r) {
  std::vector<float> tmp(src.size()), out(src.size());
  parallelRows(W, H, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < W; ++x) {
        float s = 0.0f;
        const int x0 = std::max(x - r, 0), x1 = std::min(x + r, W - 1);
        for (int xx = x0; xx <= x1; ++xx) s += src[std::size_t(y) * W + xx];
        tmp[std::size_t(y) * W + x] = s / float(x1 - x0 + 1);
      }
  });
  parallelRows(W, H, [&](int ya, int yb) {
    for (int y = ya; y < yb; ++y) {
      const int y0 = std::max(y - r, 0), y1 = std::min(y + r, H - 1);
      for (int x = 0; x < W; ++x) {
        float s = 0.0f;
        for (int yy = y0; yy <= y1; ++yy) s += tmp[std::size_t(yy) * W + x];
        out[std::size_t(y) * W + x] = s / float(y1 - y0 + 1);
      }
    }
  });
  return out;
}

// The local variation of a luminance image: the 5x5 mean of its distance from its 3x3 mean,
// over its 5x5 mean (Params::seenAlbedo).
std::vector<float> localVariation(const std::vector<float>& l, int W, int H) {
  const std::vector<float> m3 = boxMean(l, W, H, 1);
  std::vector<float> d(l.size());
  for (std::size_t i = 0; i < l.size(); ++i) d[i] = std::fabs(l[i] - m3[i]);
  std::vector<float> v = boxMean(d, W, H, 2);
  const std::vector<float> m5 = boxMean(l, W, H, 2);
  for (std::size_t i = 0; i < l.size(); ++i) v[i] /= m5[i] + kSeenVariationFloor;
  return v;
}

// A pixel rectangle [x0, x1] x [y0, y1].
struct Box {
  int x0, y0, x1, y1;
};

// A Gaussian blur of standard deviation sigma of src, truncated at 3 sigma and normalised over
// the taps inside the frame, at the pixels where `need` is set (0 elsewhere), all of which lie
// in the box `at`.
std::vector<float> gaussianAt(const std::vector<float>& src, const std::vector<char>& need, int W,
                              int H, float sigma, Box at) {
  const int r = int(std::ceil(3.0f * sigma));
  std::vector<float> k(std::size_t(2 * r + 1));
  for (int i = -r; i <= r; ++i)
    k[std::size_t(i + r)] = std::exp(-0.5f * float(i * i) / (sigma * sigma));
  std::vector<float> tmp(src.size(), 0.0f), out(src.size(), 0.0f);
  // The horizontal pass where the vertical one reads it: the box's columns, r rows around it.
  const int ya = std::max(at.y0 - r, 0), yb = std::min(at.y1 + r, H - 1);
  parallelRows(W, yb - ya + 1, [&](int r0, int r1) {
    for (int y = ya + r0; y < ya + r1; ++y) {
      const float* row = src.data() + std::size_t(y) * W;
      if (std::none_of(row, row + W, [](float v) { return v != 0.0f; })) continue;
      for (int x = at.x0; x <= at.x1; ++x) {
        float s = 0.0f, ws = 0.0f;
        for (int xx = std::max(x - r, 0); xx <= std::min(x + r, W - 1); ++xx)
          s += k[std::size_t(xx - x + r)] * row[xx], ws += k[std::size_t(xx - x + r)];
        tmp[std::size_t(y) * W + x] = s / ws;
      }
    }
  });
  parallelRows(W, at.y1 - at.y0 + 1, [&](int r0, int r1) {
    for (int y = at.y0 + r0; y < at.y0 + r1; ++y)
      for (int x = at.x0; x <= at.x1; ++x) {
        if (!need[std::size_t(y) * W + x]) continue;
        float s = 0.0f, ws = 0.0f;
        for (int yy = std::max(y - r, 0); yy <= std::min(y + r, H - 1); ++yy)
          s += k[std::size_t(yy - y + r)] * tmp[std::size_t(yy) * W + x],
              ws += k[std::size_t(yy - y + r)];
        out[std::size_t(y) * W + x] = s / ws;
      }
  });
  return out;
}

// Mirrors and glass from kSeenAlbedoSamples (Params::seenAlbedo; docs/algorithm.md, Mirrors
// and glass at 8 spp and above). On a pixel with no diffuse colour, the glossy or the
// transmission component, whichever has the larger colour, shows another surface: its light is
// that surface's albedo times the light there, and the window filter, which sees one smooth
// mirror, averages the texture away. The albedo seen, A = Denoising Albedo + (1 - h) C (the
// share 1 - h of the samples that escaped keeps the component's own colour C), takes a weight
// w of the colour, C' = C + w (A - C), and the light becomes light C / C', so that the product
// is kept. w is 1 where dividing by A leaves the light's local variation below seenAlbedo
// times its own (the albedo explains the light's texture), 0 elsewhere (a rough plate's
// highlight, which dividing makes noisier), blurred by a Gaussian of kSeenAlbedoSigma pixels
// so that the light's scale changes smoothly along a surface: the window averages lights of
// one scale.
void seeThroughMirrors(const StackView& stack, const Params& params, Prepared& prep) {
  if (!(params.seenAlbedo > 0.0f) || prep.samples < kSeenAlbedoSamples ||
      prep.plan.demodulateBeauty || params.similarity != Similarity::Full ||
      !stack.has(Role::Albedo))
    return;
  const auto& entries = prep.plan.entries;
  int diffuse = -1;
  std::vector<std::pair<int, int>> specular;  // (light, colour) planes
  for (std::size_t c = 0; c < entries.size(); ++c) {
    const auto& e = entries[c];
    if (e.isColour && e.role == Role::DiffuseColor) diffuse = int(c);
    if (!e.isColour && e.colour >= 0 &&
        (e.role == Role::GlossyLight || e.role == Role::TransmissionLight))
      specular.emplace_back(int(c), e.colour);
  }
  if (specular.empty()) return;
  const int W = prep.width, H = prep.height;
  const std::size_t n = stack.pixels();
  std::vector<F4> albedo(n);
  std::map<Role, InputStats> unused;  // its non-finite samples are unusable, and not counted
  uploadPlane(stack, Role::Albedo, albedo.data(), unused);
  F4* planes = prep.planes.data();
  // The component each pixel may take the albedo for: no diffuse colour, a usable albedo
  // above kMinColour in every channel, and the larger specular colour, the first on a tie.
  std::vector<int> owner(n, -1);
  parallelRanges(n, [&](std::size_t i0, std::size_t i1, unsigned) {
    for (std::size_t i = i0; i < i1; ++i) {
      if (diffuse >= 0 && planes[std::size_t(diffuse) * n + i].w != 0.0f &&
          luminance(planes[std::size_t(diffuse) * n + i]) >= kSeenNoDiffuse)
        continue;
      const F4 a = albedo[i];
      if (a.w == 0.0f || std::min({a.x, a.y, a.z}) <= kMinColour) continue;
      float best = kSeenMinColour;
      for (std::size_t s = 0; s < specular.size(); ++s) {
        const F4 c = planes[std::size_t(specular[s].second) * n + i];
        const F4 l = planes[std::size_t(specular[s].first) * n + i];
        if (c.w != 0.0f && l.w != 0.0f && luminance(c) > best)
          best = luminance(c), owner[i] = int(s);
      }
    }
  });
  if (std::all_of(owner.begin(), owner.end(), [](int o) { return o < 0; })) return;
  // The share of each pixel's samples that hit a surface (1 without a denoising normal).
  std::vector<float> hit(n, 1.0f);
  if (stack.has(Role::DenoisingNormal)) {
    const Reader D(stack, Role::DenoisingNormal);
    parallelRanges(n, [&](std::size_t i0, std::size_t i1, unsigned) {
      for (std::size_t i = i0; i < i1; ++i) {
        const float x = D(i, 0), y = D(i, 1), z = D(i, 2);
        const float h = std::sqrt(x * x + y * y + z * z);
        hit[i] = std::isfinite(h) ? std::min(h, 1.0f) : 0.0f;
      }
    });
  }
  for (std::size_t s = 0; s < specular.size(); ++s) {
    F4* light = planes + std::size_t(specular[s].first) * n;
    F4* colour = planes + std::size_t(specular[s].second) * n;
    auto seen = [&](std::size_t i) {
      const F4 a = albedo[i], c = colour[i];
      const float e = 1.0f - hit[i];
      return F4{a.x + e * c.x, a.y + e * c.y, a.z + e * c.z, 1.0f};
    };
    // The light's luminance, the same divided by A, and A's (0 where either is unusable).
    const bool loose = params.seenLoose > 0.0f;
    std::vector<float> l(n, 0.0f), l2(n, 0.0f), la(loose ? n : 0, 0.0f);
    std::vector<char> mine(n, 0);
    parallelRanges(n, [&](std::size_t i0, std::size_t i1, unsigned) {
      for (std::size_t i = i0; i < i1; ++i) {
        if (light[i].w == 0.0f) continue;
        l[i] = luminance(light[i]);
        if (colour[i].w == 0.0f || albedo[i].w == 0.0f) continue;
        const float a = luminance(seen(i));
        l2[i] = l[i] * luminance(colour[i]) / std::max(a, kMinColour);
        if (loose) la[i] = a;
        mine[i] = owner[i] == int(s);
      }
    });
    // The pixels it may apply to lie in `box`; the local variation there reads the light 3
    // pixels around them at most, so it is computed on the box grown by 3 (the same values:
    // the windows are clipped only where the frame clips them).
    Box box{W, H, -1, -1};
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        if (mine[std::size_t(y) * W + x])
          box = Box{std::min(box.x0, x), std::min(box.y0, y), std::max(box.x1, x),
                    std::max(box.y1, y)};
    if (box.x1 < 0) continue;
    const Box grown{std::max(box.x0 - 3, 0), std::max(box.y0 - 3, 0), std::min(box.x1 + 3, W - 1),
                    std::min(box.y1 + 3, H - 1)};
    const int gw = grown.x1 - grown.x0 + 1, gh = grown.y1 - grown.y0 + 1;
    auto crop = [&](const std::vector<float>& v) {
      std::vector<float> c(std::size_t(gw) * gh);
      for (int y = 0; y < gh; ++y)
        std::copy_n(v.begin() + std::ptrdiff_t(std::size_t(grown.y0 + y) * W + grown.x0), gw,
                    c.begin() + std::ptrdiff_t(std::size_t(y) * gw));
      return c;
    };
    const std::vector<float> vl = localVariation(crop(l), gw, gh);
    const std::vector<float> vl2 = localVariation(crop(l2), gw, gh);
    const std::vector<float> va = loose ? localVariation(crop(la), gw, gh) : std::vector<float>{};
    // The votes: w the first, wl the loose one, wc the clean albedo's (Params::seenLoose).
    std::vector<float> w(n, 0.0f), wl(loose ? n : 0, 0.0f), wc(loose ? n : 0, 0.0f);
    for (int y = box.y0; y <= box.y1; ++y)
      for (int x = box.x0; x <= box.x1; ++x) {
        const std::size_t i = std::size_t(y) * W + x;
        const std::size_t j = std::size_t(y - grown.y0) * gw + std::size_t(x - grown.x0);
        if (!mine[i]) continue;
        w[i] = vl2[j] < params.seenAlbedo * vl[j] ? 1.0f : 0.0f;
        if (!loose) continue;
        wl[i] = vl2[j] < params.seenLoose * vl[j] ? 1.0f : 0.0f;
        wc[i] = va[j] < kSeenClean ? 1.0f : 0.0f;
      }
    w = gaussianAt(w, mine, W, H, kSeenAlbedoSigma, box);
    if (loose) {
      wl = gaussianAt(wl, mine, W, H, kSeenAlbedoSigma, box);
      wc = gaussianAt(wc, mine, W, H, kSeenAlbedoSigma, box);
      const float ramp = 1.0f / (kSeenCleanShare1 - kSeenCleanShare0);
      for (int y = box.y0; y <= box.y1; ++y)
        for (int x = box.x0; x <= box.x1; ++x) {
          const std::size_t i = std::size_t(y) * W + x;
          const float t = std::clamp((wc[i] - kSeenCleanShare0) * ramp, 0.0f, 1.0f);
          w[i] = std::max(w[i], wl[i] * t);
        }
    }
    parallelRanges(n, [&](std::size_t i0, std::size_t i1, unsigned) {
      for (std::size_t i = i0; i < i1; ++i) {
        if (!mine[i] || !(w[i] > 0.0f)) continue;
        const F4 a = seen(i);
        F4& c = colour[i];
        F4& v = light[i];
        auto take = [&](float& cc, float& vv, float aa) {
          const float cn = cc + w[i] * (aa - cc);
          if (!(cn > kSeenMinChannel)) return;
          vv = vv * cc / cn;
          cc = cn;
        };
        take(c.x, v.x, a.x), take(c.y, v.y, a.y), take(c.z, v.z, a.z);
      }
    });
  }
}

// The median of v[0..k), 1 <= k <= 9 (reordering v): 9 by a network of 19 exchanges.
float median9(float* v, int k) {
  if (k == 9) {
    auto cx = [&](int a, int b) {
      const float lo = std::min(v[a], v[b]);
      v[b] = std::max(v[a], v[b]), v[a] = lo;
    };
    cx(1, 2), cx(4, 5), cx(7, 8), cx(0, 1), cx(3, 4), cx(6, 7), cx(1, 2), cx(4, 5), cx(7, 8);
    cx(0, 3), cx(5, 8), cx(4, 7), cx(3, 6), cx(1, 4), cx(2, 5), cx(4, 7), cx(4, 2), cx(6, 4);
    cx(4, 2);
    return v[4];
  }
  for (int j = 1; j < k; ++j)
    for (int l = j; l > 0 && v[l - 1] > v[l]; --l) std::swap(v[l - 1], v[l]);
  return k % 2 ? v[k / 2] : 0.5f * (v[k / 2 - 1] + v[k / 2]);
}

// Mirrors and glass below kSeenAlbedoSamples (Params::seenGuide; docs/algorithm.md, Mirrors
// and glass below 8 spp). To the primary guides a mirror is one flat surface, and the window
// averages what it shows: the window's frame reflected beside the wall, a picture on it. The
// albedo seen through the mirror (Denoising Albedo) tells them apart, and below 8 spp it is
// a guide rather than a colour to divide by (one sample's albedo, too noisy to divide by).
// On a plain surface pixel with no diffuse colour whose specular component has a colour
// (the larger of glossy and transmission), r = log(lum(albedo seen) / lum(colour)), its 3x3
// median over such pixels (a rough plate's albedo is a coin toss per sample, which the median
// evens out to the plate's own), moves the pixel's vertex along its normal by seenGuide
// footprints per unit of r: the plane test (Params::tauP) then refuses a sample whose albedo
// seen is more than a factor of about exp(tauP / seenGuide) off. With the vertex from the
// position pass only (the plane test's), in the full filter.
void seenGuide(const StackView& stack, const Params& params, Prepared& prep) {
  if (!(params.seenGuide > 0.0f) || prep.samples >= kSeenAlbedoSamples ||
      params.similarity != Similarity::Full || !planeTest(params, prep) || !stack.has(Role::Albedo))
    return;
  const auto& entries = prep.plan.entries;
  int diffuse = -1;
  std::vector<int> specular;  // colour planes
  for (std::size_t c = 0; c < entries.size(); ++c) {
    const auto& e = entries[c];
    if (e.isColour && e.role == Role::DiffuseColor) diffuse = int(c);
    if (!e.isColour && e.colour >= 0 &&
        (e.role == Role::GlossyLight || e.role == Role::TransmissionLight))
      specular.push_back(e.colour);
  }
  if (specular.empty()) return;
  const int W = prep.width, H = prep.height;
  const std::size_t n = stack.pixels();
  const Reader A(stack, Role::Albedo);
  const F4* planes = prep.planes.data();
  // r where it applies, NaN elsewhere; the pixels it applies to, per thread in order.
  std::vector<float> r(n, NAN);
  std::vector<std::vector<std::size_t>> mine(hostThreads(n));
  parallelRanges(n, [&](std::size_t i0, std::size_t i1, unsigned t) {
    for (std::size_t i = i0; i < i1; ++i) {
      if (prep.geo0[i].w != 1.0f || !(prep.geo1[i].w > 0.0f)) continue;
      if (diffuse >= 0) {
        const F4 d = planes[std::size_t(diffuse) * n + i];
        if (d.w != 0.0f && !(luminance(d) <= kSeenGuideNoDiffuse)) continue;
      }
      float c = 0.0f;
      for (int s : specular) {
        const F4 v = planes[std::size_t(s) * n + i];
        if (v.w != 0.0f) c = std::max(c, luminance(v));
      }
      const float a = 0.2126f * A(i, 0) + 0.7152f * A(i, 1) + 0.0722f * A(i, 2);
      if (!(c > 0.0f) || !std::isfinite(a)) continue;
      r[i] = std::log(std::max(a, kMinColour) / std::max(c, kMinColour));
      mine[t].push_back(i);
    }
  });
  // The same ranges again (parallelRanges splits n alike), each thread its own pixels.
  parallelRanges(n, [&](std::size_t, std::size_t, unsigned t) {
    for (const std::size_t i : mine[t]) {
      const int x = int(i % std::size_t(W)), y = int(i / std::size_t(W));
      float v[9] = {};
      int k = 0;
      for (int yy = std::max(y - 1, 0); yy <= std::min(y + 1, H - 1); ++yy)
        for (int xx = std::max(x - 1, 0); xx <= std::min(x + 1, W - 1); ++xx) {
          const float q = r[std::size_t(yy) * W + std::size_t(xx)];
          if (!std::isnan(q)) v[k++] = q;
        }
      const float m = median9(v, k);
      const F4& g0 = prep.geo0[i];
      F4& g1 = prep.geo1[i];
      const float off = params.seenGuide * g1.w * m;
      g1.x += g0.x * off, g1.y += g0.y * off, g1.z += g0.z * off;
    }
  });
}

}  // namespace

float estimatePixelAngle(const StackView& stack, float fovDegrees) {
  const float kPi = 3.14159265358979f;
  int span = stack.width;  // --fov spans the image as given
  if (fovDegrees <= 0) {
    fovDegrees = stack.fovDegrees;
    if (stack.fovWidth > 0) span = stack.fovWidth;  // a header's spans its display window
  }
  if (fovDegrees > 0 && fovDegrees < 180)
    return 2.0f * std::tan(0.5f * fovDegrees * kPi / 180.0f) / float(span);
  if (stack.has(Role::Position) && stack.has(Role::Depth)) {
    // Neighbours on a surface facing the camera are z * angle apart; tilted surfaces are
    // farther apart, so a low percentile of |x(p+1) - x(p)| / z is the pixel angle.
    const Reader P(stack, Role::Position), Z(stack, Role::Depth);
    std::vector<float> ratios;
    for (int y = 0; y < stack.height; y += 2)
      for (int x = 0; x + 1 < stack.width; x += 2) {
        std::size_t i = std::size_t(y) * stack.width + x;
        float z0 = Z(i, 0), z1 = Z(i + 1, 0);
        if (!isHitDepth(z0) || !isHitDepth(z1) || std::fabs(z1 - z0) > 0.01f * z0) continue;
        float dx = P(i + 1, 0) - P(i, 0);
        float dy = P(i + 1, 1) - P(i, 1);
        float dz = P(i + 1, 2) - P(i, 2);
        float d = std::sqrt(dx * dx + dy * dy + dz * dz);
        if (d > 0 && std::isfinite(d)) ratios.push_back(d / z0);
      }
    if (ratios.size() >= 16) {
      std::size_t k = ratios.size() / 20;
      std::nth_element(ratios.begin(), ratios.begin() + k, ratios.end());
      return ratios[k];
    }
  }
  return 2.0f * std::tan(0.5f * 39.6f * kPi / 180.0f) / float(std::max(stack.width, 1));
}

Prepared prepare(const AovStack& stack, const Params& params, Prepared* reuse) {
  return prepare(stack.view(), params, reuse);
}

namespace {
// The escaped kind (2) where it draws an image, not where it is noise. On a mirror it is
// clean: the sky or a lamp in one region, a window frame's reflection a line through it. On a
// rough plate at one sample per pixel whether a path escaped is a coin toss per pixel, and
// splitting there leaves each pixel too few neighbours. A surface pixel whose kind agrees with
// both neighbours in its row or both in its column (the image's edge agreeing with any) keeps
// it; any other takes the kind of most of its four neighbours (its own on a tie). Background
// pixels and lights seen directly (kind 3) are left alone, and count as neither kind: at a
// light's silhouette a pixel's kind is whether its one sample hit the light, and the light is
// brighter than anything around it.
//
// A settled pixel's sample still belongs to its first kind's image. Where the kinds draw an
// image (at most kCleanEdgePairs unlike 4-neighbour pairs of surface and escaped pixels in its
// 5x5, and at least 2 of its 8 neighbours of its first kind: it sits on the jagged edge of a
// region of that kind, as a mirrored window frame's sky samples do) it gives that sample to
// no pixel of its new kind: kind K + 0.5 (kindTakes in prepare.hpp). Elsewhere (a coin toss
// on a rough plate, a lone sample) it gives as one of its new kind, and so does every settled
// pixel with Escaped::SplitGiving. A light's sample settled on a surface never gives, and
// where none of its 8 neighbours is a light it is a lone sample: K + 0.75, its emission
// spread after the filter (Params::loneLightSigma, spreadLoneLights).
constexpr int kCleanEdgePairs = 14;

void settleEscaped(Prepared& prep, bool giving) {
  const int W = prep.width, H = prep.height;
  std::vector<float> kind(prep.geo0.size());
  for (std::size_t i = 0; i < kind.size(); ++i) kind[i] = prep.geo0[i].w;
  auto at = [&](int x, int y) {
    return x < 0 || y < 0 || x >= W || y >= H ? -1.0f : kind[std::size_t(y) * W + x];
  };
  // Each pixel reads the kinds as they were (`kind`) and writes its own: rows in parallel.
  parallelRows(W, H, [&](int ya, int yb) {
    for (int y = ya; y < yb; ++y)
      for (int x = 0; x < W; ++x) {
        const float k = at(x, y);
        if (k == 0.0f) continue;
        const float l = at(x - 1, y), r = at(x + 1, y), u = at(x, y - 1), d = at(x, y + 1);
        auto same = [k](float v) { return v == k || v < 0.0f; };
        if ((same(l) && same(r)) || (same(u) && same(d))) continue;
        int esc = 0, hit = 0, other = 0;  // other: background or light neighbours
        for (float v : {l, r, u, d}) esc += v == 2.0f, hit += v == 1.0f, other += v == 0 || v == 3;
        float& out = prep.geo0[std::size_t(y) * W + x].w;
        if (k == 3.0f) {  // a light only where every neighbour is a surface or escaped
          if (other != 0) continue;
          // Lone where no diagonal neighbour is a light either (K + 0.75, spreadLoneLights).
          const bool lone = at(x - 1, y - 1) != 3.0f && at(x + 1, y - 1) != 3.0f &&
                            at(x - 1, y + 1) != 3.0f && at(x + 1, y + 1) != 3.0f;
          out = (esc > hit ? 2.0f : 1.0f) + (lone ? 0.75f : 0.5f);
          continue;
        }
        const float to = esc > hit ? 2.0f : hit > esc ? 1.0f : k;
        if (to == k) continue;
        int pairs = 0, first = 0;  // unlike surface pairs in the 5x5; first-kind 8-neighbours
        auto surface = [](float v) { return v == 1.0f || v == 2.0f; };
        for (int yy = y - 2; yy <= y + 2; ++yy)
          for (int xx = x - 2; xx <= x + 2; ++xx) {
            const float a = at(xx, yy);
            if (std::abs(xx - x) <= 1 && std::abs(yy - y) <= 1 && (xx != x || yy != y))
              first += a == k;
            if (!surface(a)) continue;
            const float b = xx < x + 2 ? at(xx + 1, yy) : -1.0f;
            const float c = yy < y + 2 ? at(xx, yy + 1) : -1.0f;
            pairs += (surface(b) && b != a) + (surface(c) && c != a);
          }
        out = to + (!giving && pairs <= kCleanEdgePairs && first >= 2 ? 0.5f : 0.0f);
      }
  });
}
}  // namespace

Prepared prepare(const StackView& stack, const Params& params, Prepared* reuse) {
  if (stack.width <= 0 || stack.height <= 0)
    throw Error(ErrorCode::BadInput, "the AOV stack is empty");
  if (!stack.has(Role::Beauty)) throw Error(ErrorCode::BadInput, "the AOV stack has no beauty");
  for (const auto& [role, v] : stack.planes) {
    const std::ptrdiff_t size = v.type == PixelType::Float16 ? 2 : 4;
    if (!v.data || v.channels < roleChannels(role) ||
        (v.pixelStride != 0 && v.pixelStride < v.channels * size))
      throw Error(ErrorCode::InvalidArgument,
                  std::string("the ") + roleName(role) + " view needs data and at least " +
                      std::to_string(roleChannels(role)) + " channel(s) per pixel");
  }

  Prepared prep;
  if (reuse) {  // every element below is written, so the old contents do not matter
    prep.beauty.swap(reuse->beauty), prep.planes.swap(reuse->planes);
    prep.geo0.swap(reuse->geo0), prep.geo1.swap(reuse->geo1);
  }
  prep.width = stack.width;
  prep.height = stack.height;
  prep.samples = params.samples > 0 ? params.samples : std::max(stack.samples, 1);
  prep.plan = planComponents(stack, params.indirect != Indirect::Summed);
  const bool coarse = params.indirect == Indirect::Coarse ||
                      (params.indirect == Indirect::Auto && prep.samples <= kAutoCoarseSamples);
  for (auto& e : prep.plan.entries) {
    // Emission is sharp and deterministic (a lamp seen directly): never the coarse level's.
    // Its only noise is where the pixel's samples hit a light's silhouette, which is what the
    // pixel filter stands in for (level 3, without the geometric tests).
    if (e.role == Role::Emission)
      e.level = pixelFilter(params) && params.emissionSigma > 0.0f ? 3 : 2;
    if (e.role == Role::DiffuseIndirect && coarse && params.coarseScale >= 2 && params.radius > 0 &&
        params.similarity == Similarity::Full)
      e.level = 1;
  }
  const std::size_t n = stack.pixels();
  prep.beauty.resize(n);
  uploadPlane(stack, Role::Beauty, prep.beauty.data(), prep.stats);
  prep.planes.resize(n * prep.plan.entries.size());
  if (prep.plan.demodulateBeauty) {
    std::copy(prep.beauty.begin(), prep.beauty.end(), prep.planes.begin());
    uploadPlane(stack, Role::Albedo, prep.planes.data() + n, prep.stats);
  } else {
    for (std::size_t c = 0; c < prep.plan.entries.size(); ++c) {
      Role r = prep.plan.entries[c].role;
      if (r == Role::Beauty)
        std::copy(prep.beauty.begin(), prep.beauty.end(), prep.planes.begin() + c * n);
      else
        uploadPlane(stack, r, prep.planes.data() + c * n, prep.stats);
      if (r == Role::DiffuseLight && params.indirect == Indirect::Summed &&
          stack.has(Role::DiffuseIndirect))
        addPlane(stack, Role::DiffuseIndirect, prep.planes.data() + c * n, prep.stats);
    }
  }
  seeThroughMirrors(stack, params, prep);

  // Guides. A pixel is a hit when its depth is finite and short of the far plane; without
  // depth, when its position or normal is non-zero.
  prep.geo0.resize(n);
  prep.geo1.resize(n);
  const std::optional<Reader> N =
      stack.has(Role::Normal) ? std::optional<Reader>(Reader(stack, Role::Normal)) : std::nullopt;
  const std::optional<Reader> Z =
      stack.has(Role::Depth) ? std::optional<Reader>(Reader(stack, Role::Depth)) : std::nullopt;
  // A zero denoising normal on a surface pixel: the path left the scene after mirror or
  // glass bounces (kind 2), or it ended on a light seen directly, which emits there (kind 3).
  // Each is a kind of its own for every geometric test.
  const std::optional<Reader> E =
      stack.has(Role::DenoisingNormal) && params.escaped != Escaped::Ignore
          ? std::optional<Reader>(Reader(stack, Role::DenoisingNormal))
          : std::nullopt;
  const std::optional<Reader> L = E && stack.has(Role::Emission)
                                      ? std::optional<Reader>(Reader(stack, Role::Emission))
                                      : std::nullopt;
  const std::optional<Reader> P = stack.has(Role::Position)
                                      ? std::optional<Reader>(Reader(stack, Role::Position))
                                      : std::nullopt;
  Vertex vx = params.vertex;
  if (vx == Vertex::Auto) vx = P && Z ? Vertex::Position : Vertex::Depth;
  if (vx == Vertex::Position && !(P && Z))
    throw Error(ErrorCode::InvalidArgument,
                "Params::vertex position needs both a position and a depth plane");
  if (vx == Vertex::Depth && !Z && P) vx = Vertex::Position;  // handled below without depth
  prep.hasNormal = N.has_value();
  prep.hasVertex = Z.has_value();
  prep.vertexSource = !Z ? "none" : (vx == Vertex::Position ? "position" : "depth");
  prep.pixelAngle = estimatePixelAngle(stack, params.fovDegrees);
  // Guide samples that cannot guide: counted (a non-finite normal, depth or position; a
  // zero-length normal on a surface, which the normal test then rejects, leaving the pixel
  // unfiltered), so that the caller can say so.
  struct GuideCounts {
    long long normal = 0, depth = 0, position = 0, zeroNormal = 0;
  };
  std::vector<GuideCounts> counts(hostThreads(n));
  parallelRanges(n, [&](std::size_t i0, std::size_t i1, unsigned t) {
    GuideCounts& gc = counts[t];
    for (std::size_t i = i0; i < i1; ++i) {
      F4 g0, g1;
      bool hit = true;
      const float z = Z ? (*Z)(i, 0) : 0.0f;
      float px = 0, py = 0, pz = 0, nx = 0, ny = 0, nz = 0;
      if (P) px = (*P)(i, 0), py = (*P)(i, 1), pz = (*P)(i, 2);
      if (N) nx = (*N)(i, 0), ny = (*N)(i, 1), nz = (*N)(i, 2);
      if (N && !std::isfinite(nx + ny + nz)) ++gc.normal;
      if (P && !std::isfinite(px + py + pz)) ++gc.position;
      if (Z && std::isnan(z)) ++gc.depth;  // +inf depth is the background, not an error
      if (Z)
        hit = isHitDepth(z);
      else if (P)
        hit = px != 0 || py != 0 || pz != 0;
      else if (N)
        hit = nx != 0 || ny != 0 || nz != 0;
      if (N) {
        float len = std::sqrt(nx * nx + ny * ny + nz * nz);
        if (std::isfinite(len) && len > 1e-6f)
          g0.x = nx / len, g0.y = ny / len, g0.z = nz / len;
        else if (hit && std::isfinite(len))
          ++gc.zeroNormal;
      }
      g0.w = hit ? 1.0f : 0.0f;
      if (hit && E && (*E)(i, 0) == 0.0f && (*E)(i, 1) == 0.0f && (*E)(i, 2) == 0.0f) {
        const bool light = L && (*L)(i, 0) + (*L)(i, 1) + (*L)(i, 2) > 0.0f;
        g0.w = light ? 3.0f : 2.0f;
      }
      if (Z && hit) {
        g1.w = prep.pixelAngle * z;  // world size of one pixel at this vertex
        if (vx == Vertex::Position) {
          g1.x = px, g1.y = py, g1.z = pz;
        } else {
          g1.x = z;
        }
        if (!std::isfinite(g1.x + g1.y + g1.z)) g1 = F4{};
      }
      prep.geo0[i] = g0;
      prep.geo1[i] = g1;
    }
  });
  // From kHitFractionSamples the hit fraction separates a mirrored edge's pixels, and settled
  // pixels give as before (withholding them there cost room's mirror sphere 0.0006 SSIM).
  if (E)
    settleEscaped(prep,
                  params.escaped == Escaped::SplitGiving || prep.samples >= kHitFractionSamples);
  if (E && prep.samples >= kHitFractionSamples && params.tauH > 0.0f) {
    // With n samples a surface pixel's Denoising Normal is the mean over its samples, zero on
    // those that escaped, so its length is the fraction of samples that hit: 1 + 0.25 (1 - h)
    // carries it in the kind, and the kinds of two such pixels agree within 0.25 tau_h.
    for (std::size_t i = 0; i < n; ++i) {
      F4& g = prep.geo0[i];
      if (g.w != 1.0f) continue;  // the fraction only where the kind is a plain surface
      const float ex = (*E)(i, 0), ey = (*E)(i, 1), ez = (*E)(i, 2);
      const float h = std::min(std::sqrt(ex * ex + ey * ey + ez * ez), 1.0f);
      if (std::isfinite(h) && 1.0f - h > kHitFractionFloor) g.w = 1.0f + 0.25f * (1.0f - h);
    }
    prep.kindTol = 0.25f * std::min(params.tauH, 0.9f);
  }
  seenGuide(stack, params, prep);
  // A light's lone sample (settled with K + 0.75): out of the emission and the beauty (the
  // residual stays as it was), to be spread after the filter (spreadLoneLights).
  prep.loneLights.clear();
  if (E && params.loneLightSigma > 0.0f)
    for (std::size_t c = 0; c < prep.plan.entries.size(); ++c) {
      if (prep.plan.entries[c].role != Role::Emission || prep.plan.entries[c].level != 3) continue;
      for (std::size_t i = 0; i < n; ++i) {
        F4& v = prep.planes[c * n + i];
        if (prep.geo0[i].w - std::floor(prep.geo0[i].w) != 0.75f || v.w == 0.0f) continue;
        prep.loneLights.emplace_back(i, v);
        F4& b = prep.beauty[i];
        b.x -= v.x, b.y -= v.y, b.z -= v.z;
        v.x = v.y = v.z = 0.0f;
      }
    }
  for (const GuideCounts& gc : counts) {
    if (N) prep.stats[Role::Normal].nonFinite += gc.normal;
    if (N) prep.stats[Role::Normal].zeroNormals += gc.zeroNormal;
    if (Z) prep.stats[Role::Depth].nonFinite += gc.depth;
    if (P) prep.stats[Role::Position].nonFinite += gc.position;
  }
  return prep;
}

namespace {}  // namespace

namespace {
// The result's fields but its planes' pixels.
void resultShape(Result& r, const Prepared& prep) {
  r.width = prep.width;
  r.height = prep.height;
  r.beauty = Plane{}, r.residual = Plane{};
  r.beauty.channels = r.residual.channels = 3;
  for (const auto& e : prep.plan.entries)
    r.components[e.role] = Plane{}, r.components[e.role].channels = 3;
  r.inputStats = prep.stats;
  r.pixelAngle = prep.pixelAngle;
  r.vertexSource = prep.vertexSource;
}

// A Plane's data built from a run of F4 pixels in one pass (no zero fill first).
void assignRgb(Plane& p, const F4* src, std::size_t n) {
  std::vector<float>& d = p.data;
  d.clear();
  d.reserve(3 * n);
  for (std::size_t i = 0; i < n; ++i)
    d.push_back(src[i].x), d.push_back(src[i].y), d.push_back(src[i].z);
}
}  // namespace

void beginResult(Result& r, const Prepared& prep) {
  const std::size_t n = std::size_t(prep.width) * prep.height;
  resultShape(r, prep);
  r.beauty.data.assign(n * 3, 0.0f);
  r.residual.data.assign(n * 3, 0.0f);
  for (const auto& e : prep.plan.entries) r.components[e.role].data.assign(n * 3, 0.0f);
}

void putRows(Result& r, const Prepared& prep, int y0, int rows, const F4* filtered,
             const F4* residual, const F4* out, std::size_t planeStride, std::size_t skip) {
  const std::size_t W = std::size_t(prep.width), dst = W * y0, len = W * rows;
  auto put = [&](Plane& p, const F4* src) {
    for (std::size_t i = 0; i < len; ++i) {
      const F4& v = src[skip + i];
      float* d = &p.data[3 * (dst + i)];
      d[0] = v.x, d[1] = v.y, d[2] = v.z;
    }
  };
  put(r.beauty, out);
  put(r.residual, residual);
  for (std::size_t c = 0; c < prep.plan.entries.size(); ++c)
    put(r.components[prep.plan.entries[c].role], filtered + c * planeStride);
}

void fillResult(Result& r, const Prepared& prep, const std::vector<F4>& filtered,
                const std::vector<F4>& residual, const std::vector<F4>& out) {
  // Each plane built straight from its source in one pass, the planes shared among the
  // host's threads: at 1280x720 the planes are 11 MB each, and a zero fill before the copy
  // (beginResult's) faults every page in on one thread and writes it twice.
  resultShape(r, prep);
  const std::size_t n = std::size_t(prep.width) * prep.height;
  std::vector<std::pair<Plane*, const F4*>> jobs = {{&r.beauty, out.data()},
                                                    {&r.residual, residual.data()}};
  for (std::size_t c = 0; c < prep.plan.entries.size(); ++c)
    jobs.emplace_back(&r.components[prep.plan.entries[c].role], filtered.data() + c * n);
  const unsigned t = std::min<unsigned>(hostThreads(n), unsigned(jobs.size()));
  std::vector<std::exception_ptr> failed(t);  // an allocation that fails, for this thread
  auto build = [&](unsigned first) {
    try {
      for (std::size_t j = first; j < jobs.size(); j += t)
        assignRgb(*jobs[j].first, jobs[j].second, n);
    } catch (...) {
      failed[first] = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (unsigned i = 1; i < t; ++i) pool.emplace_back(build, i);
  build(0);
  for (auto& th : pool) th.join();
  for (const auto& e : failed)
    if (e) std::rethrow_exception(e);
}

void spreadLoneLights(Result& r, const Prepared& prep, const Params& params) {
  if (prep.loneLights.empty()) return;
  const int W = prep.width, H = prep.height;
  const float s = params.loneLightSigma / std::sqrt(float(std::max(prep.samples, 1)));
  float w[3][3];  // by |dx| and |dy|
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) w[a][b] = std::exp(-float(a * a + b * b) / (2.0f * s * s));
  float* e = r.components.at(Role::Emission).data.data();
  float* o = r.beauty.data.data();
  for (const auto& [i, v] : prep.loneLights) {
    const int x = int(i % std::size_t(W)), y = int(i / std::size_t(W));
    float sum = 0.0f;
    for (int yy = std::max(y - 2, 0); yy <= std::min(y + 2, H - 1); ++yy)
      for (int xx = std::max(x - 2, 0); xx <= std::min(x + 2, W - 1); ++xx)
        sum += w[std::abs(xx - x)][std::abs(yy - y)];
    for (int yy = std::max(y - 2, 0); yy <= std::min(y + 2, H - 1); ++yy)
      for (int xx = std::max(x - 2, 0); xx <= std::min(x + 2, W - 1); ++xx) {
        const float a = w[std::abs(xx - x)][std::abs(yy - y)] / sum;
        const std::size_t q = 3 * (std::size_t(yy) * W + xx);
        e[q] += a * v.x, e[q + 1] += a * v.y, e[q + 2] += a * v.z;
        o[q] += a * v.x, o[q + 1] += a * v.y, o[q + 2] += a * v.z;
      }
  }
}

namespace {
// The emission plane with its own pixel filter (level 3), else -1.
int emissionPlane(const Prepared& prep) {
  for (std::size_t c = 0; c < prep.plan.entries.size(); ++c)
    if (prep.plan.entries[c].role == Role::Emission && prep.plan.entries[c].level == 3)
      return int(c);
  return -1;
}
}  // namespace

std::vector<std::uint8_t> emissionLit(const Params& p, const Prepared& prep) {
  const int c = emissionPlane(prep);
  if (c < 0 || !(p.emissionUnlit < 1.0f) || prep.planes.empty()) return {};
  const std::size_t n = std::size_t(prep.width) * prep.height;
  std::vector<std::uint8_t> lit(n);
  const F4* v = prep.planes.data() + std::size_t(c) * n;
  for (std::size_t i = 0; i < n; ++i)
    lit[i] = v[i].w == 0.0f ? 2 : v[i].x > 0.0f || v[i].y > 0.0f || v[i].z > 0.0f ? 1 : 0;
  if (prep.samples < kWeakLightSamples) return lit;
  // Lit by about one sample of its 5x5's brightest light: at 16 spp a leaf's edge before a
  // window, where one of the pixel's 16 samples hit the window (1.9 of a light of 30) and the
  // reference has 0.1.
  const int W = prep.width, H = prep.height;
  const float share = kWeakLightShare / float(prep.samples);
  std::vector<std::uint8_t> out = lit;
  parallelRows(W, H, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < W; ++x) {
        const std::size_t i = std::size_t(y) * W + x;
        if (lit[i] != 1) continue;
        float brightest = 0.0f;
        for (int yy = std::max(y - 2, 0); yy <= std::min(y + 2, H - 1); ++yy)
          for (int xx = std::max(x - 2, 0); xx <= std::min(x + 2, W - 1); ++xx) {
            const std::size_t j = std::size_t(yy) * W + xx;
            if (lit[j] == 1) brightest = std::max(brightest, luminance(v[j]));
          }
        if (luminance(v[i]) <= share * brightest) out[i] = 3;
      }
  });
  return out;
}

void shareUnlitEmission(Result& r, const Prepared& prep, const Params& p,
                        const std::vector<std::uint8_t>& lit) {
  if (lit.empty()) return;
  const int W = prep.width, H = prep.height;
  float* e = r.components.at(Role::Emission).data.data();
  float* o = r.beauty.data.data();
  auto state = [&](int x, int y) {
    if (x < 0 || y < 0 || x >= W || y >= H) return 2;
    const int v = int(lit[std::size_t(y) * W + x]);
    return v == 3 ? 1 : v;  // lit by one sample: lit to its neighbours
  };
  float w[3][3];  // by |dx| and |dy|
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      w[a][b] = std::exp(-float(a * a + b * b) / (2.0f * kUnlitShareSigma * kUnlitShareSigma));
  // The givers, in raster order: what each gives, from the filter's result.
  std::vector<std::pair<std::size_t, F4>> given;
  const float k = 1.0f - p.emissionUnlit;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const std::size_t i = std::size_t(y) * W + x, q = 3 * i;
      if ((lit[i] != 0 && lit[i] != 3) || !(e[q] > 0.0f || e[q + 1] > 0.0f || e[q + 2] > 0.0f))
        continue;
      const int litNeighbours = (state(x - 1, y) == 1) + (state(x + 1, y) == 1) +
                                (state(x, y - 1) == 1) + (state(x, y + 1) == 1);
      if (litNeighbours <= 1) given.emplace_back(i, F4{k * e[q], k * e[q + 1], k * e[q + 2], 0.0f});
    }
  // Every giver's shares of its 5x5, from the filter's result before any pixel receives.
  std::vector<float> shares(25 * given.size(), 0.0f);
  for (std::size_t g = 0; g < given.size(); ++g) {
    const std::size_t i = given[g].first;
    const int x = int(i % std::size_t(W)), y = int(i / std::size_t(W));
    float* s = shares.data() + 25 * g;
    float sum = 0.0f;
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -2; dx <= 2; ++dx) {
        // A pixel lit by one sample takes no share of what it gives itself.
        if (state(x + dx, y + dy) != 1 || (dx == 0 && dy == 0)) continue;
        const std::size_t q = 3 * (std::size_t(y + dy) * W + x + dx);
        const float l = std::max(luminance(F4{e[q], e[q + 1], e[q + 2], 0.0f}), 0.0f);
        s[(dy + 2) * 5 + dx + 2] = w[std::abs(dx)][std::abs(dy)] * l;
        sum += s[(dy + 2) * 5 + dx + 2];
      }
    const bool none = !(sum > 0.0f) || !std::isfinite(sum);  // no lit pixel to take it: kept
    for (int t = 0; t < 25; ++t) s[t] = none ? 0.0f : s[t] / sum;
    if (none) given[g].second = F4{};
  }
  for (std::size_t g = 0; g < given.size(); ++g) {
    const auto& [i, v] = given[g];
    const int x = int(i % std::size_t(W)), y = int(i / std::size_t(W));
    const std::size_t p3 = 3 * i;
    e[p3] -= v.x, e[p3 + 1] -= v.y, e[p3 + 2] -= v.z;
    o[p3] -= v.x, o[p3 + 1] -= v.y, o[p3 + 2] -= v.z;
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -2; dx <= 2; ++dx) {
        const float a = shares[25 * g + std::size_t((dy + 2) * 5 + dx + 2)];
        if (a == 0.0f) continue;
        const std::size_t q = 3 * (std::size_t(y + dy) * W + x + dx);
        e[q] += a * v.x, e[q + 1] += a * v.y, e[q + 2] += a * v.z;
        o[q] += a * v.x, o[q + 1] += a * v.y, o[q + 2] += a * v.z;
      }
  }
}

namespace {
// The full-resolution light plane of `role` (not a colour plane), else -1.
int lightPlane(const Prepared& prep, Role role) {
  for (std::size_t c = 0; c < prep.plan.entries.size(); ++c) {
    const auto& e = prep.plan.entries[c];
    if (e.role == role && !e.isColour && e.level == 0) return int(c);
  }
  return -1;
}
}  // namespace

namespace {
// The conditions of an energy restore with this margin: the filter with the clamp, on light
// and colour planes, and below kRestoreSamples a margin (negative: off there).
bool restoreOn(const Params& p, const Prepared& prep, float margin) {
  return p.restoreSigma > 0.0f && (prep.samples >= kRestoreSamples || margin >= 0.0f) &&
         !prep.plan.demodulateBeauty && p.radius != 0 && p.similarity == Similarity::Full &&
         p.outliers == Outliers::Clamp;
}
}  // namespace

int restorePlane(const Params& p, const Prepared& prep) {
  return restoreOn(p, prep, p.restoreMargin) ? lightPlane(prep, Role::DiffuseLight) : -1;
}

std::vector<RestoreEntry> restorePlanes(const Params& p, const Prepared& prep) {
  std::vector<RestoreEntry> v;
  const bool low = prep.samples < kRestoreSamples;
  const int c = restorePlane(p, prep);
  if (c >= 0) v.push_back({c, low ? double(p.restoreMargin) : 0.0});
  if (low && restoreOn(p, prep, p.restoreGlossy))
    for (Role role : {Role::GlossyLight, Role::TransmissionLight}) {
      const int g = lightPlane(prep, role);
      if (g >= 0) v.push_back({g, double(p.restoreGlossy)});
    }
  return v;
}

int orientPlane(const Params& p, const Prepared& prep) {
  if (!(p.orientSigma > 0.0f) || prep.level != 0 || prep.plan.demodulateBeauty || p.radius == 0 ||
      p.similarity != Similarity::Full || p.descriptorSource != DescriptorSource::PerComponent)
    return -1;
  return lightPlane(prep, Role::DiffuseLight);
}

namespace {
// A Gaussian blur of deviation sigma along rows and columns, truncated at 3 sigma and
// normalised over the taps inside the frame.
std::vector<float> gaussBlur(const std::vector<float>& src, int W, int H, float sigma) {
  const int r = std::max(1, int(std::ceil(3.0f * sigma)));
  std::vector<float> k(2 * r + 1);
  for (int i = -r; i <= r; ++i) k[i + r] = std::exp(-0.5f * float(i * i) / (sigma * sigma));
  std::vector<float> tmp(src.size()), out(src.size());
  float ksum = 0.0f;
  for (float v : k) ksum += v;
  parallelRows(W, H, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      const float* a = src.data() + std::size_t(y) * W;
      float* t = tmp.data() + std::size_t(y) * W;
      auto edgePixel = [&](int x) {
        float s = 0.0f, w = 0.0f;
        for (int i = std::max(-r, -x); i <= std::min(r, W - 1 - x); ++i)
          s += k[i + r] * a[x + i], w += k[i + r];
        t[x] = s / w;
      };
      const int xa = std::min(r, W), xb = std::max(xa, W - r);
      for (int x = 0; x < xa; ++x) edgePixel(x);
      for (int x = xb; x < W; ++x) edgePixel(x);
      std::fill(t + xa, t + xb, 0.0f);
      for (int i = -r; i <= r; ++i) {  // tap by tap, so that the inner loop runs along x
        const float ki = k[i + r] / ksum;
        for (int x = xa; x < xb; ++x) t[x] += ki * a[x + i];
      }
    }
  });
  parallelRows(W, H, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      const int a = std::max(-r, -y), b = std::min(r, H - 1 - y);
      float w = 0.0f;
      for (int i = a; i <= b; ++i) w += k[i + r];
      float* o = out.data() + std::size_t(y) * W;
      std::fill(o, o + W, 0.0f);
      for (int i = a; i <= b; ++i) {  // row by row, so that the inner loop runs along x
        const float* t = tmp.data() + std::size_t(y + i) * W;
        const float ki = k[i + r];
        for (int x = 0; x < W; ++x) o[x] += ki * t[x];
      }
      for (int x = 0; x < W; ++x) o[x] /= w;
    }
  });
  return out;
}

inline float ramp(float v, float a, float b) { return std::clamp((v - a) / (b - a), 0.0f, 1.0f); }
}  // namespace

std::vector<F4> orientation(const Params& p, const Prepared& prep, std::vector<F4>* reuse) {
  const int c = orientPlane(p, prep);
  if (c < 0) return {};
  const int W = prep.width, H = prep.height;
  const std::size_t n = std::size_t(W) * H;
  const F4* pl = prep.planes.data() + std::size_t(c) * n;
  std::vector<float> lum(n);
  parallelRanges(n, [&](std::size_t i0, std::size_t i1, unsigned) {
    for (std::size_t i = i0; i < i1; ++i)
      lum[i] = pl[i].w != 0.0f ? std::max(luminance(pl[i]), 0.0f) : 0.0f;
  });
  // Geometric edges: a pixel without a hit, or one of whose 4-neighbours fails the kind,
  // normal or plane test; widened by kOrientEdge pixels.
  const float cosN = 1.0f - p.tauN * p.tauN;
  const bool planeDist = prep.hasNormal && prep.vertexSource == "position";
  auto agrees = [&](std::size_t a, std::size_t b) {
    const F4 &g0a = prep.geo0[a], &g0b = prep.geo0[b], &g1a = prep.geo1[a], &g1b = prep.geo1[b];
    if (!kindTakes(g0a.w, g0b.w, prep.kindTol)) return false;
    if (prep.hasNormal && g0a.x * g0b.x + g0a.y * g0b.y + g0a.z * g0b.z < cosN) return false;
    if (prep.hasVertex) {
      const float ex = g1b.x - g1a.x, ey = g1b.y - g1a.y, ez = g1b.z - g1a.z;
      const float d = planeDist ? std::fabs(g0a.x * ex + g0a.y * ey + g0a.z * ez)
                                : std::sqrt(ex * ex + ey * ey + ez * ez) / p.tauX;
      if (!(d <= g1a.w)) return false;
    }
    return true;
  };
  // Each pair of 4-neighbours tested once, from its left or upper pixel.
  std::vector<char> cut(2 * n), edge(n), wide(n), tmp(n);
  parallelRows(W, H, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < W; ++x) {
        const std::size_t i = std::size_t(y) * W + x;
        cut[2 * i] = x + 1 < W && !agrees(i, i + 1);
        cut[2 * i + 1] = y + 1 < H && !agrees(i, i + W);
      }
  });
  parallelRows(W, H, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < W; ++x) {
        const std::size_t i = std::size_t(y) * W + x;
        edge[i] = prep.geo0[i].w == 0.0f || cut[2 * i] || cut[2 * i + 1] ||
                  (x > 0 && cut[2 * (i - 1)]) || (y > 0 && cut[2 * (i - W) + 1]);
      }
  });
  // Widened by kOrientEdge pixels along rows, then columns (a pixel is within reach of an
  // edge where the nearest edge pixel of its row or column run is).
  const int r = kOrientEdge;
  parallelRows(W, H, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      const char* e = edge.data() + std::size_t(y) * W;
      // The nearest edge pixel on either side, within r.
      int prev = -1 - r;
      for (int x = 0; x < W; ++x) {
        if (e[x]) prev = x;
        tmp[std::size_t(y) * W + x] = x - prev <= r;
      }
      int next = W + r;
      for (int x = W - 1; x >= 0; --x) {
        if (e[x]) next = x;
        if (next - x <= r) tmp[std::size_t(y) * W + x] = 1;
      }
    }
  });
  // Columns, row by row within each thread's range of columns: the nearest marked row above
  // and below each pixel.
  parallelRanges(n, [&](std::size_t i0, std::size_t i1, unsigned) {
    const int xa = int(i0 / std::size_t(H)), xb = i1 >= n ? W : int(i1 / std::size_t(H));
    if (xa >= xb) return;
    std::vector<int> near(std::size_t(xb - xa), -1 - r);
    for (int y = 0; y < H; ++y)
      for (int x = xa; x < xb; ++x) {
        const std::size_t i = std::size_t(y) * W + x;
        if (tmp[i]) near[std::size_t(x - xa)] = y;
        wide[i] = y - near[std::size_t(x - xa)] <= r;
      }
    std::fill(near.begin(), near.end(), H + r);
    for (int y = H - 1; y >= 0; --y)
      for (int x = xa; x < xb; ++x) {
        const std::size_t i = std::size_t(y) * W + x;
        if (tmp[i]) near[std::size_t(x - xa)] = y;
        wide[i] = wide[i] || near[std::size_t(x - xa)] - y <= r;
      }
  });
  // The gradients of the blurred luminance (central differences, one-sided at the border).
  const std::vector<float> S = gaussBlur(lum, W, H, kOrientPreSigma);
  auto at = [&](int x, int y) { return S[std::size_t(y) * W + x]; };
  // The tensor's products and the luminance, summed over kOrientCell cells and blurred there.
  const int F = kOrientCell, cw = (W + F - 1) / F, ch = (H + F - 1) / F;
  std::vector<float> cell[5];
  for (auto& v : cell) v.assign(std::size_t(cw) * ch, 0.0f);
  parallelRows(cw, ch, [&](int c0, int c1) {  // rows of cells
    for (int y = c0 * F; y < std::min(H, c1 * F); ++y)
      for (int x = 0; x < W; ++x) {
        const std::size_t i = std::size_t(y) * W + x, k = std::size_t(y / F) * cw + x / F;
        const float gx = (at(std::min(x + 1, W - 1), y) - at(std::max(x - 1, 0), y)) /
                         float(std::max(std::min(x + 1, W - 1) - std::max(x - 1, 0), 1));
        const float gy = (at(x, std::min(y + 1, H - 1)) - at(x, std::max(y - 1, 0))) /
                         float(std::max(std::min(y + 1, H - 1) - std::max(y - 1, 0), 1));
        const float m = wide[i] ? 0.0f : 1.0f;
        cell[0][k] += m * gx * gx, cell[1][k] += m * gx * gy, cell[2][k] += m * gy * gy;
        cell[3][k] += m, cell[4][k] += lum[i];
      }
  });
  for (auto& v : cell) v = gaussBlur(v, cw, ch, kOrientRho / float(F));
  // Per cell: the tensor's major eigenvector (cos th, sin th), th = atan2(2 jxy, jxx - jyy) / 2
  // (the half-angle formulas), as (cos 2th, sin 2th) for the interpolation, and the weight.
  std::vector<F4> g(std::size_t(cw) * ch);
  for (std::size_t k = 0; k < g.size(); ++k) {
    if (!(cell[3][k] > 0.0f)) continue;
    const float jxx = cell[0][k] / cell[3][k], jxy = cell[1][k] / cell[3][k],
                jyy = cell[2][k] / cell[3][k];
    const float mean = cell[4][k] / float(F * F);
    const float d = jxx - jyy, h = std::sqrt(d * d + 4.0f * jxy * jxy);  // l1 - l2
    const float tr = jxx + jyy;
    const float coh = h / (tr + 1e-12f);
    const float grel = std::sqrt(h) / (mean + 1e-6f);
    const float t = ramp(coh * coh, kOrientCoherence0, kOrientCoherence1) *
                    ramp(grel, kOrientGradient0, kOrientGradient1);
    g[k] = h > 0.0f ? F4{d / h, 2.0f * jxy / h, t, 0.0f} : F4{1.0f, 0.0f, t, 0.0f};
  }
  // Every pixel is written below (0 where the weight is), so a reused buffer needs no fill.
  std::vector<F4> o;
  if (reuse) o.swap(*reuse);
  o.resize(n);
  parallelRows(W, H, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      const float fy = std::clamp((y + 0.5f) / F - 0.5f, 0.0f, float(ch - 1));
      const int iy = std::min(int(fy), ch - 1), jy = std::min(iy + 1, ch - 1);
      const float ay = fy - float(iy);
      for (int x = 0; x < W; ++x) {
        const std::size_t i = std::size_t(y) * W + x;
        // Near a geometric edge the weight stands: the edge's gradients are out of the
        // tensor, and the filter's tests keep the oriented sums to the pixel's own side
        // (a sill's top a few pixels high is all edge pixels, yet its shadow runs along it).
        if (prep.geo0[i].w == 0.0f) {  // no hit: t = 0
          o[i] = F4{};
          continue;
        }
        // Bilinear between the cells' centres.
        const float fx = std::clamp((x + 0.5f) / F - 0.5f, 0.0f, float(cw - 1));
        const int ix = std::min(int(fx), cw - 1), jx = std::min(ix + 1, cw - 1);
        const float ax = fx - float(ix);
        const F4 &a = g[std::size_t(iy) * cw + ix], &b = g[std::size_t(iy) * cw + jx],
                 &c = g[std::size_t(jy) * cw + ix], &e = g[std::size_t(jy) * cw + jx];
        auto mix = [&](float va, float vb, float vc, float ve) {
          return (1 - ay) * ((1 - ax) * va + ax * vb) + ay * ((1 - ax) * vc + ax * ve);
        };
        const float t = mix(a.z, b.z, c.z, e.z);
        if (!(t > 0.0f)) {
          o[i] = F4{};
          continue;
        }
        const float c2r = mix(a.x, b.x, c.x, e.x), s2r = mix(a.y, b.y, c.y, e.y);
        const float len = std::sqrt(c2r * c2r + s2r * s2r);
        const float c2 = len > 0.0f ? c2r / len : 1.0f;
        const float cs = std::sqrt(std::max(0.5f * (1.0f + c2), 0.0f));
        const float sn = std::copysign(std::sqrt(std::max(0.5f * (1.0f - c2), 0.0f)), s2r);
        o[i] = F4{cs, sn, t, 0.0f};
      }
    }
  });
  return o;
}

namespace {
// Luminance summed over cells of kRestoreCell x kRestoreCell pixels; lum(i) is pixel i's.
template <class L>
std::vector<double> cellSums(int W, int H, int cell, L lum) {
  const int gw = (W + cell - 1) / cell, gh = (H + cell - 1) / cell;
  std::vector<double> s(std::size_t(gw) * gh, 0.0);
  parallelRows(gw, gh, [&](int c0, int c1) {  // rows of cells, each summed as one thread
    for (int y = c0 * cell; y < std::min(H, c1 * cell); ++y) {
      double* row = s.data() + std::size_t(y / cell) * gw;
      const std::size_t i0 = std::size_t(y) * W;
      for (int x0 = 0; x0 < W; x0 += cell) {  // a cell's run of the row, in float
        float sum = 0.0f;
        for (int x = x0; x < std::min(x0 + cell, W); ++x) sum += lum(i0 + x);
        row[x0 / cell] += double(sum);
      }
    }
  });
  return s;
}
// Bilinear between the centres of cells of `cell` pixels, clamped at the frame's edges:
// pixel i's two cells along one axis and the second one's weight.
void cellTaps(int i, int cells, int cell, int& i0, int& i1, float& t) {
  const float f = (float(i) + 0.5f) / float(cell) - 0.5f;
  i0 = std::clamp(int(std::floor(f)), 0, cells - 1), i1 = std::min(i0 + 1, cells - 1);
  t = std::clamp(f - float(i0), 0.0f, 1.0f);
}
// f(x, y, k) for each pixel of rows [ya, yb) of a frame W pixels wide, k the grid's value
// (gw x gh cells of `cell` pixels) interpolated there; each column's taps computed once.
template <class F>
void forCellValues(const std::vector<float>& grid, int W, int gw, int gh, int cell, int ya, int yb,
                   F f) {
  std::vector<int> cx0(static_cast<std::size_t>(W)), cx1(static_cast<std::size_t>(W));
  std::vector<float> ctx(static_cast<std::size_t>(W));
  for (int x = 0; x < W; ++x)
    cellTaps(x, gw, cell, cx0[std::size_t(x)], cx1[std::size_t(x)], ctx[std::size_t(x)]);
  for (int y = ya; y < yb; ++y) {
    int y0, y1;
    float ty;
    cellTaps(y, gh, cell, y0, y1, ty);
    const float* ra = grid.data() + std::size_t(y0) * gw;
    const float* rb = grid.data() + std::size_t(y1) * gw;
    for (int x = 0; x < W; ++x) {
      const int x0 = cx0[std::size_t(x)], x1 = cx1[std::size_t(x)];
      const float tx = ctx[std::size_t(x)];
      f(x, y,
        (1.0f - ty) * ((1.0f - tx) * ra[x0] + tx * ra[x1]) +
            ty * ((1.0f - tx) * rb[x0] + tx * rb[x1]));
    }
  }
}
// The cells blurred by a Gaussian of sigma cells, truncated at 3 sigma (unnormalised: only
// ratios of two sums blurred alike are read).
std::vector<double> blurCells(const std::vector<double>& s, int gw, int gh, float sigma) {
  const int r = std::max(1, int(std::ceil(3.0f * sigma)));
  std::vector<double> k(std::size_t(2 * r + 1));
  for (int i = -r; i <= r; ++i)
    k[std::size_t(i + r)] = std::exp(-double(i * i) / (2.0 * sigma * sigma));
  std::vector<double> t(s.size(), 0.0), o(s.size(), 0.0);
  for (int y = 0; y < gh; ++y)
    for (int x = 0; x < gw; ++x)
      for (int i = std::max(-r, -x); i <= std::min(r, gw - 1 - x); ++i)
        t[std::size_t(y) * gw + x] += k[std::size_t(i + r)] * s[std::size_t(y) * gw + x + i];
  for (int y = 0; y < gh; ++y)
    for (int x = 0; x < gw; ++x)
      for (int i = std::max(-r, -y); i <= std::min(r, gh - 1 - y); ++i)
        o[std::size_t(y) * gw + x] += k[std::size_t(i + r)] * t[std::size_t(y + i) * gw + x];
  return o;
}
}  // namespace

std::vector<double> restoreInput(const Params& p, const Prepared& prep) {
  if (prep.planes.empty()) return {};
  const std::size_t n = std::size_t(prep.width) * prep.height;
  std::vector<double> all;
  for (const RestoreEntry& e : restorePlanes(p, prep)) {
    const F4* v = prep.planes.data() + std::size_t(e.plane) * n;
    const std::vector<double> s =
        cellSums(prep.width, prep.height, kRestoreCell, [v](std::size_t i) {
          const float l = luminance(v[i]);
          return v[i].w != 0.0f && std::isfinite(l) ? l : 0.0f;
        });
    all.insert(all.end(), s.begin(), s.end());
  }
  return all;
}

void restoreLight(Result& r, const Prepared& prep, const Params& p,
                  const std::vector<double>& input) {
  const int W = prep.width, H = prep.height;
  const int gw = (W + kRestoreCell - 1) / kRestoreCell, gh = (H + kRestoreCell - 1) / kRestoreCell;
  const std::size_t cells = std::size_t(gw) * gh;
  const std::vector<RestoreEntry> planes = restorePlanes(p, prep);
  if (planes.empty() || input.size() != cells * planes.size()) return;
  // Below kRestoreSamples a wider Gaussian, and the factor less the entry's margin.
  const bool low = prep.samples < kRestoreSamples;
  const float sigma = (low ? kRestoreWiden : 1.0f) * p.restoreSigma / float(kRestoreCell);
  float* beauty = r.beauty.data.data();
  for (std::size_t k = 0; k < planes.size(); ++k) {
    const auto& e = prep.plan.entries[std::size_t(planes[k].plane)];
    float* light = r.components.at(e.role).data.data();
    const float* colour =
        e.colour >= 0 ? r.components.at(prep.plan.entries[std::size_t(e.colour)].role).data.data()
                      : nullptr;
    const std::vector<double> out = cellSums(W, H, kRestoreCell, [light](std::size_t i) {
      const float l = luminance(F4{light[3 * i], light[3 * i + 1], light[3 * i + 2], 0.0f});
      return std::isfinite(l) ? l : 0.0f;
    });
    const std::vector<double> in(input.begin() + std::ptrdiff_t(k * cells),
                                 input.begin() + std::ptrdiff_t((k + 1) * cells));
    const std::vector<double> bi = blurCells(in, gw, gh, sigma), bo = blurCells(out, gw, gh, sigma);
    const double margin = planes[k].margin;
    std::vector<float> ratio(bi.size(), 1.0f);
    bool any = false;
    for (std::size_t i = 0; i < ratio.size(); ++i)
      if (bo[i] > 0.0) {
        ratio[i] =
            float(std::max(std::clamp(bi[i] / bo[i], 1.0, double(kRestoreCap)) - margin, 1.0));
        any |= ratio[i] > 1.0f;
      }
    if (!any) continue;  // every factor 1: the plane as it is
    parallelRows(W, H, [&](int ya, int yb) {
      forCellValues(ratio, W, gw, gh, kRestoreCell, ya, yb, [&](int x, int y, float f) {
        if (!(f > 1.0f)) return;
        const std::size_t q = 3 * (std::size_t(y) * W + x);
        for (int ch = 0; ch < 3; ++ch) {
          const float add = (f - 1.0f) * light[q + ch];
          light[q + ch] += add;
          beauty[q + ch] += add * (colour ? colour[q + ch] : 1.0f);
        }
      });
    });
  }
}

int glossyPlane(const Params& p, const Prepared& prep) {
  if (!(p.glossyShare >= 0.0f) || prep.samples < kGlossySamples || !prep.coarse ||
      prep.level != 0 || prep.plan.demodulateBeauty || p.radius == 0 ||
      p.similarity != Similarity::Full || p.outliers != Outliers::Clamp)
    return -1;
  return lightPlane(prep, Role::GlossyLight);
}

std::vector<double> glossyInput(const Params& p, const Prepared& prep) {
  const int c = glossyPlane(p, prep);
  if (c < 0 || prep.planes.empty()) return {};
  const std::size_t n = std::size_t(prep.width) * prep.height;
  const F4* v = prep.planes.data() + std::size_t(c) * n;
  const int k = prep.plan.entries[std::size_t(c)].colour;
  const F4* a = k >= 0 ? prep.planes.data() + std::size_t(k) * n : nullptr;
  return cellSums(prep.width, prep.height, kGlossyCell, [v, a](std::size_t i) {
    const F4 t = a ? F4{v[i].x * a[i].x, v[i].y * a[i].y, v[i].z * a[i].z, 0.0f} : v[i];
    const float l = luminance(t);
    return v[i].w != 0.0f && std::isfinite(l) ? l : 0.0f;
  });
}

namespace {
// stages.cl coarse_merge's value of plane c at pixel (x, y) of the full-resolution frame:
// the 2 x 2 coarse pixels around it, bilinear, over those whose geometry agrees (kind,
// normal, vertex; no plane test: a coarse position is a block's mean), else over all of
// them. False where none has a usable value.
bool coarseAt(const Prepared& fine, std::size_t c, int x, int y, float tauN, float tauX, F4& out) {
  const Coarse& co = *fine.coarse;
  const int w = co.width, h = co.height, F = co.factor;
  const std::size_t m = std::size_t(w) * h, p = std::size_t(y) * fine.width + x;
  const float fx = (float(x) + 0.5f) / float(F) - 0.5f;
  const float fy = (float(y + fine.rowOffset) + 0.5f) / float(F) - 0.5f;
  const int ix = int(std::floor(fx)), iy = int(std::floor(fy));
  const F4 &g0p = fine.geo0[p], &g1p = fine.geo1[p];
  F4 ag, aa;
  float wg = 0.0f, wa = 0.0f;
  for (int t = 0; t < 4; ++t) {
    const int qx = ix + (t & 1), qy = iy + (t >> 1);
    if (qx < 0 || qx >= w || qy < 0 || qy >= h) continue;
    const float ex = std::fabs(fx - float(qx)), ey = std::fabs(fy - float(qy));
    const float wt = (1.0f - ex) * (1.0f - ey);
    const std::size_t q = std::size_t(qy) * w + qx;
    const F4& v = co.filt[c * m + q];
    if (wt == 0.0f || v.w == 0.0f) continue;
    aa.x += wt * v.x, aa.y += wt * v.y, aa.z += wt * v.z, wa += wt;
    const F4 &g0q = co.geo0[q], &g1q = co.geo1[q];
    bool ok = kindTakes(g0p.w, g0q.w, fine.kindTol);
    if (ok && g0p.w != 0.0f) {
      if (fine.hasNormal)
        ok = !(1.0f - (g0p.x * g0q.x + g0p.y * g0q.y + g0p.z * g0q.z) > tauN * tauN);
      if (ok && fine.hasVertex) {
        const float dx = g1q.x - g1p.x, dy = g1q.y - g1p.y, dz = g1q.z - g1p.z;
        const float bound = tauX * g1p.w * (1.0f + float(F) * std::sqrt(ex * ex + ey * ey));
        ok = !(dx * dx + dy * dy + dz * dz > bound * bound);
      }
    }
    if (!ok) continue;
    ag.x += wt * v.x, ag.y += wt * v.y, ag.z += wt * v.z, wg += wt;
  }
  if (wa == 0.0f) return false;
  out = wg > 0.0f ? F4{ag.x / wg, ag.y / wg, ag.z / wg, 0.0f}
                  : F4{aa.x / wa, aa.y / wa, aa.z / wa, 0.0f};
  return true;
}
}  // namespace

void restoreGlossy(Result& r, const Prepared& prep, const Params& p,
                   const std::vector<double>& input) {
  const int c = glossyPlane(p, prep);
  if (c < 0 || input.empty() || prep.geo0.empty()) return;
  const int W = prep.width, H = prep.height;
  const int gw = (W + kGlossyCell - 1) / kGlossyCell, gh = (H + kGlossyCell - 1) / kGlossyCell;
  const auto& e = prep.plan.entries[std::size_t(c)];
  float* light = r.components.at(e.role).data.data();
  const float* colour =
      e.colour >= 0 ? r.components.at(prep.plan.entries[std::size_t(e.colour)].role).data.data()
                    : nullptr;
  // The shares are of the light times its colour, as the beauty holds it: where a glossy
  // colour is low the light is brightest (a grazing reflection), and the light alone would
  // count that as a share taken.
  const std::vector<double> out = cellSums(W, H, kGlossyCell, [light, colour](std::size_t i) {
    const std::size_t q = 3 * i;
    const float a = colour ? colour[q] : 1.0f, b = colour ? colour[q + 1] : 1.0f,
                d = colour ? colour[q + 2] : 1.0f;
    const float l = luminance(F4{light[q] * a, light[q + 1] * b, light[q + 2] * d, 0.0f});
    return std::isfinite(l) ? l : 0.0f;
  });
  // The share the clamp took, over the wide Gaussian and over the narrow one: the wide one
  // holds enough of the rare samples; the narrow one keeps the share from spilling past a
  // highlight the filter kept whole onto the dark plate around it.
  std::vector<float> weight(out.size(), 0.0f);
  const float sw = kGlossyWide / float(kGlossyCell), sn = kGlossyNarrow / float(kGlossyCell);
  const std::vector<double> iw = blurCells(input, gw, gh, sw), ow = blurCells(out, gw, gh, sw);
  const std::vector<double> in = blurCells(input, gw, gh, sn), on = blurCells(out, gw, gh, sn);
  bool any = false;
  for (std::size_t i = 0; i < weight.size(); ++i) {
    if (!(iw[i] > 0.0) || !(in[i] > 0.0)) continue;
    const double share = std::min(1.0 - ow[i] / iw[i], 1.0 - on[i] / in[i]);
    weight[i] = float(std::clamp((share - double(p.glossyShare)) / double(kGlossyRamp), 0.0, 1.0));
    any |= weight[i] > 0.0f;
  }
  if (!any) return;
  const std::vector<float> tb = toleranceBlock(p, prep);
  const float tauN = tb[1], tauX = tb[2];
  float* beauty = r.beauty.data.data();
  parallelRows(W, H, [&](int ya, int yb) {
    forCellValues(weight, W, gw, gh, kGlossyCell, ya, yb, [&](int x, int y, float k) {
      F4 up;
      if (!(k > 0.0f) || !coarseAt(prep, std::size_t(c), x, y, tauN, tauX, up)) return;
      const std::size_t q = 3 * (std::size_t(y) * W + x);
      const float u[3] = {up.x, up.y, up.z};
      for (int ch = 0; ch < 3; ++ch) {
        const float add = k * (u[ch] - light[q + ch]);
        light[q + ch] += add;
        beauty[q + ch] += add * (colour ? colour[q + ch] : 1.0f);
      }
    });
  });
}

std::vector<float> frameMeans(const Prepared& prep, const Params& params) {
  return frameMeans(prep, params, descriptorSlots(params, prep));
}

std::vector<float> frameMeans(const Prepared& prep, const Params& params,
                              const std::vector<int>& slot) {
  const int W = prep.width, H = prep.height;
  const std::size_t n = std::size_t(W) * H;
  const bool shared = params.descriptorSource == DescriptorSource::Shared;
  const std::size_t nd = shared ? 1 : prep.plan.entries.size();
  std::vector<float> means(nd, 0.0f);
  // Only planes whose descriptors the filter reads need a mean (none when geometry-only).
  if (std::none_of(slot.begin(), slot.end(), [](int k) { return k >= 0; })) return means;
  for (std::size_t c = 0; c < nd; ++c) {
    if (!shared && slot[c] < 0) continue;
    // The plane as the descriptor kernel sees it: demodulate (combine.cl) rewrites planes 0
    // and 1 of a beauty-and-albedo stack.
    auto sample = [&](std::size_t i) -> F4 {
      if (shared) return prep.beauty[i];
      if (!prep.plan.demodulateBeauty || c > 1) return prep.planes[c * n + i];
      const F4 b = prep.planes[i], a = prep.planes[n + i];
      F4 m{a.x >= kMinColour ? a.x : 1.0f, a.y >= kMinColour ? a.y : 1.0f,
           a.z >= kMinColour ? a.z : 1.0f, 1.0f};
      if (a.w == 0.0f) m = F4{1.0f, 1.0f, 1.0f, 1.0f};
      if (c == 1) return m;
      return b.w != 0.0f ? F4{b.x / m.x, b.y / m.y, b.z / m.z, 1.0f} : F4{};
    };
    double s = 0, cnt = 0;
    for (int y = 0; y < H; ++y) {
      float rs = 0, rn = 0;
      for (int x = 0; x < W; ++x) {
        const F4 v = sample(std::size_t(y) * W + x);
        if (v.w != 0.0f) rs += luminance(v), rn += 1.0f;
      }
      s += rs, cnt += rn;
    }
    means[c] = cnt > 0 ? float(s / cnt) : 0.0f;
  }
  return means;
}

Prepared rowsOf(const Prepared& prep, int y0, int y1) {
  Prepared t;
  t.width = prep.width;
  t.height = y1 - y0;
  t.plan = prep.plan;
  t.hasNormal = prep.hasNormal, t.hasVertex = prep.hasVertex;
  t.pixelAngle = prep.pixelAngle, t.vertexSource = prep.vertexSource;
  const std::size_t W = std::size_t(prep.width), n = W * prep.height, m = W * t.height;
  const std::size_t off = W * y0;
  auto rows = [&](const std::vector<F4>& src, std::size_t planes) {
    std::vector<F4> out(m * planes);
    for (std::size_t c = 0; c < planes; ++c)
      std::copy(src.begin() + c * n + off, src.begin() + c * n + off + m, out.begin() + c * m);
    return out;
  };
  t.level = prep.level, t.coarse = prep.coarse, t.rowOffset = prep.rowOffset + y0;
  t.samples = prep.samples, t.kindTol = prep.kindTol;
  t.beauty = rows(prep.beauty, 1);
  t.planes = rows(prep.planes, prep.plan.entries.size());
  t.geo0 = rows(prep.geo0, 1);
  t.geo1 = rows(prep.geo1, 1);
  if (!prep.orient.empty()) t.orient = rows(prep.orient, 1);
  return t;
}

std::vector<float> toleranceBlock(const Params& p, const Prepared& prep) {
  // k_out stays fixed: loosening it with n let fireflies back in and raised relMSE on room
  // at every n from 4 to 64 (docs/quality.md).
  const float s = p.scheduleScale, g = p.scheduleGeometry ? s : 1.0f;
  // At n samples per pixel the colour is already the mean of n samples over the pixel.
  const float inv = float(std::max(prep.samples, 1)) / (2.0f * p.pixelSigma * p.pixelSigma);
  const float es = std::max(p.emissionSigma, 1e-3f);
  const float einv = float(std::max(prep.samples, 1)) / (2.0f * es * es);
  const float ls = p.emissionSigmaLight > 0.0f ? p.emissionSigmaLight : es;
  const float linv = float(std::max(prep.samples, 1)) / (2.0f * ls * ls);
  // The edge blend at full width up to kEdgeSamples samples per pixel, then as 1/sqrt(n); the
  // diffuse indirect light's own (edgePlane 2) after the others'.
  const float narrow =
      std::min(1.0f, std::sqrt(float(kEdgeSamples) / float(std::max(prep.samples, 1))));
  auto edgeWeights = [](float xs, float& w1, float& w2) {
    const float xinv = xs > 0.0f ? 1.0f / (2.0f * xs * xs) : 0.0f;
    w1 = xs > 0.0f ? std::exp(-xinv) : 0.0f, w2 = xs > 0.0f ? std::exp(-2.0f * xinv) : 0.0f;
  };
  float x1, x2, xi1, xi2;
  edgeWeights(p.edgeSigma * narrow, x1, x2);
  edgeWeights((p.edgeSigmaIndirect > 0.0f ? p.edgeSigmaIndirect : p.edgeSigma) * narrow, xi1, xi2);
  return {p.tauD * s,
          p.tauN * g,
          p.tauX * g,
          p.kOut,
          p.kappa,
          p.epsRel,
          p.epsAbs,
          std::exp(-inv),
          std::exp(-2.0f * inv),
          starvedWeight(p, prep),
          std::exp(-einv),
          std::exp(-2.0f * einv),
          std::exp(-linv),
          std::exp(-2.0f * linv),
          x1,
          x2,
          p.kOutEscaped,
          p.tauP * g,
          0.5f / (p.orientAcross * p.orientAcross),
          p.orientSigma > 0.0f ? 0.5f / (p.orientSigma * p.orientSigma) : 0.0f,
          float(std::max(prep.samples, 1)),
          xi1,
          xi2};
}

bool planeTest(const Params& p, const Prepared& prep) {
  return p.tauP > 0.0f && prep.hasNormal && prep.hasVertex && prep.vertexSource == "position";
}

bool planeActive(const Params& p, const Prepared& prep, std::size_t c) {
  const auto& e = prep.plan.entries[c];
  if (prep.level == 1) {
    // The direct diffuse light, beside its own indirect plane, only with Params::coarseDirect:
    // else it passes as the grid's block means.
    if (e.role == Role::DiffuseLight && p.coarseDirect == 0 &&
        std::any_of(prep.plan.entries.begin(), prep.plan.entries.end(),
                    [](const ComponentPlan::Entry& f) { return f.role == Role::DiffuseIndirect; }))
      return false;
    return !e.isColour && e.level < 2;
  }
  if (prep.level == 2)
    return !e.isColour && (prep.samples > kRefineSamples
                               ? e.role == Role::DiffuseIndirect
                               : (e.role == Role::DiffuseLight || e.role == Role::DiffuseIndirect ||
                                  e.role == Role::Beauty));
  if (e.level == 1 || e.level == 3) return false;
  if (e.isColour)
    return p.colorFilter == ColorFilter::Descriptor && p.similarity == Similarity::Full;
  return true;
}

bool kindStats(const Params& p, const Prepared& prep, std::size_t c) {
  const Role r = prep.plan.entries[c].role;
  return p.kindStats > 0 && p.descriptorSource == DescriptorSource::PerComponent &&
         prep.samples < kHitFractionSamples &&
         (r == Role::GlossyLight || r == Role::TransmissionLight);
}

bool coarseLevel(const Params& p, const Prepared& prep) {
  if (p.coarseScale < 2 || p.radius == 0 || p.similarity != Similarity::Full) return false;
  bool light = false, alone = false;
  for (const auto& e : prep.plan.entries)
    light |= !e.isColour && e.level < 2, alone |= e.level == 1;
  return light && (alone || p.starved > 0.0f);
}

bool pixelFilter(const Params& p) {
  return p.colorFilter == ColorFilter::Pixel && p.radius > 0 && p.similarity == Similarity::Full;
}

bool edgeBlend(const Params& p, const Prepared& prep) {
  return pixelFilter(p) && p.edgeSigma > 0.0f && prep.level == 0;
}

int edgePlane(const Prepared& prep, std::size_t c) {
  const auto& e = prep.plan.entries[c];
  if (e.role == Role::Emission) return 0;
  return e.role == Role::DiffuseIndirect && e.level != 1 ? 2 : 1;
}

bool leaveOneOut(const Params& p, const Prepared& prep) {
  return p.outlierBound == OutlierBound::LeaveOneOut ||
         (p.outlierBound == OutlierBound::Auto && prep.samples >= kLeaveOneOutSamples);
}

bool nearBound(const Params& p, const Prepared& prep) {
  return p.outlierBound == OutlierBound::Near ||
         (p.outlierBound == OutlierBound::Auto && prep.samples < kLeaveOneOutSamples);
}

int leaveOut(const Params& p, const Prepared& prep, std::size_t c) {
  if (!leaveOneOut(p, prep)) return 0;
  return p.leaveOutDirect == 2 && prep.level == 0 && prep.samples >= kRestoreSamples &&
                 p.descriptorSource == DescriptorSource::PerComponent &&
                 int(c) == restorePlane(p, prep)
             ? 2
             : 1;
}

bool refinePass(const Params& p, const Prepared& prep) {
  // Above kRefineSamples samples per pixel the first pass is smooth already, and a second
  // one over the direct light blurs its shadows (dining-room at 16 spp: 0.844 to 0.812 SSIM,
  // docs/quality.md); the indirect light alone still gains from a 3x3.
  if (refineParams(p, prep).radius == 0 || p.radius == 0 || p.similarity != Similarity::Full ||
      prep.level != 0)
    return false;
  const Prepared s = shapeOf(prep, 2);
  for (std::size_t c = 0; c < prep.plan.entries.size(); ++c)
    if (planeActive(p, s, c)) return true;
  return false;
}

Params refineParams(const Params& p, const Prepared& prep) {
  Params r = p;
  r.radius = prep.samples > kRefineSamples ? p.refineIndirectRadius : p.refineRadius;
  // The geometric tests alone: on the first pass's result they scored higher than its
  // photometric tests again, at a fraction of the cost (docs/quality.md).
  r.similarity = Similarity::Geometry;
  r.weights = Weights::Binary;  // (the geometric tests weigh every sample 1 either way)
  r.descriptorSource = DescriptorSource::PerComponent;
  r.outliers = Outliers::None;
  r.colorFilter = ColorFilter::None;
  return r;
}

Prepared downsample(const Prepared& prep, int F, std::vector<float>* normalLength) {
  const int W = prep.width, H = prep.height;
  Prepared low;
  low.width = (W + F - 1) / F, low.height = (H + F - 1) / F;
  low.plan = prep.plan;
  low.hasNormal = prep.hasNormal, low.hasVertex = prep.hasVertex;
  low.pixelAngle = prep.pixelAngle * float(F), low.vertexSource = prep.vertexSource;
  low.stats = prep.stats;
  low.level = 1, low.samples = prep.samples, low.kindTol = prep.kindTol;
  const std::size_t n = std::size_t(W) * H, m = std::size_t(low.width) * low.height;
  const std::size_t np = prep.plan.entries.size();
  low.planes.resize(m * np), low.beauty.resize(m), low.geo0.resize(m), low.geo1.resize(m);
  if (normalLength) normalLength->assign(m, 0.0f);
  // The planes that go down: the light planes of levels 0 and 1, and the albedo of a
  // demodulated beauty (the coarse pass demodulates by it).
  std::vector<char> down(np);
  for (std::size_t c = 0; c < np; ++c)
    down[c] = !(prep.plan.entries[c].isColour && !prep.plan.demodulateBeauty) &&
              prep.plan.entries[c].level < 2;
  auto band = [&](int cy0, int cy1) {
    for (int y = cy0; y < cy1; ++y)
      for (int x = 0; x < low.width; ++x) {
        const std::size_t p = std::size_t(y) * low.width + x;
        const int x0 = x * F, y0 = y * F, x1 = std::min(x0 + F, W), y1 = std::min(y0 + F, H);
        int hits = 0, escaped = 0, lights = 0, total = 0;
        F4 ns, xs;
        for (int yy = y0; yy < y1; ++yy)
          for (int xx = x0; xx < x1; ++xx) {
            const std::size_t q = std::size_t(yy) * W + xx;
            ++total;
            if (prep.geo0[q].w == 0.0f) continue;
            ++hits;
            escaped += std::floor(prep.geo0[q].w) == 2.0f;
            lights += std::floor(prep.geo0[q].w) == 3.0f;
            const F4 &a = prep.geo0[q], &b = prep.geo1[q];
            ns.x += a.x, ns.y += a.y, ns.z += a.z;
            xs.x += b.x, xs.y += b.y, xs.z += b.z, xs.w += b.w;
          }
        F4 c0, c1;
        if (hits > 0 && 2 * hits >= total) {
          const float len = std::sqrt(ns.x * ns.x + ns.y * ns.y + ns.z * ns.z);
          if (normalLength) (*normalLength)[p] = len;
          if (len > 1e-6f) c0 = F4{ns.x / len, ns.y / len, ns.z / len, 0.0f};
          // The kind of most hits (settleEscaped's kinds), the lower one on a tie.
          const int surfaces = hits - escaped - lights;
          c0.w = escaped > surfaces ? 2.0f : 1.0f;
          if (lights > std::max(surfaces, escaped)) c0.w = 3.0f;
          const float inv = 1.0f / float(hits);
          c1 = F4{xs.x * inv, xs.y * inv, xs.z * inv, xs.w * inv * float(F)};
        }
        low.geo0[p] = c0, low.geo1[p] = c1;
        for (std::size_t c = 0; c <= np; ++c) {  // the planes, then the beauty
          if (c < np && !down[c]) continue;      // unusable (F4{}): that pass skips it
          const F4* src = c < np ? prep.planes.data() + c * n : prep.beauty.data();
          F4 acc;
          float cnt = 0.0f;
          for (int yy = y0; yy < y1; ++yy)
            for (int xx = x0; xx < x1; ++xx) {
              const F4& v = src[std::size_t(yy) * W + xx];
              const bool use = v.w != 0.0f;  // without a branch: adding 0 changes no sum
              acc.x += use ? v.x : 0.0f, acc.y += use ? v.y : 0.0f, acc.z += use ? v.z : 0.0f;
              cnt += use ? 1.0f : 0.0f;
            }
          (c < np ? low.planes[c * m + p] : low.beauty[p]) =
              cnt > 0.0f ? F4{acc.x / cnt, acc.y / cnt, acc.z / cnt, 1.0f} : F4{};
        }
      }
  };
  // Rows of blocks on the host's threads, as many as the fine pixels (F rows of W each) call for.
  parallelRows(W * F, low.height, band);
  return low;
}

std::size_t preparedBytes(const Prepared& prep) {
  return sizeof(F4) * (prep.planes.size() + prep.beauty.size() + prep.geo0.size() +
                       prep.geo1.size() + prep.orient.size());
}

Prepared shapeOf(const Prepared& prep, int level) {
  Prepared s;
  s.width = prep.width, s.height = prep.height;
  s.plan = prep.plan, s.level = level;
  s.hasNormal = prep.hasNormal, s.hasVertex = prep.hasVertex, s.vertexSource = prep.vertexSource;
  s.samples = prep.samples, s.kindTol = prep.kindTol;
  return s;
}

int maskRadius(const Params& p, const Prepared& prep) {
  if (!refinePass(p, prep)) return 0;
  const int r = refineParams(p, prep).radius;
  return r <= 3 && r <= p.radius ? r : 0;
}

std::string secondDefines(const Params& p, const Prepared& prep) {
  return kernelDefines(refineParams(p, prep), shapeOf(prep, 2)) +
         (maskRadius(p, prep) > 0 ? " -DMASK_IN=1" : "");
}

int coverPlane(const Params& p, const Prepared& prep) {
  if (!(p.coverRatio > 0.0f) || !(prep.kindTol > 0.0f) || prep.level != 0 || p.radius == 0 ||
      p.similarity != Similarity::Full)
    return -1;
  for (std::size_t c = 0; c < prep.plan.entries.size(); ++c) {
    const auto& e = prep.plan.entries[c];
    if (e.role == Role::GlossyLight && !e.isColour && planeActive(p, prep, c)) return int(c);
  }
  return -1;
}

int darkRun(const Params& p, const Prepared& prep) {
  return coverPlane(p, prep) >= 0 && p.radius >= 2 ? p.darkRun : 0;
}

Params coarseParams(const Params& p) {
  Params c = p;
  c.outliers = Outliers::None;
  c.colorFilter = ColorFilter::None;
  return c;
}

std::vector<int> descriptorSlots(const Params& p, const Prepared& prep) {
  const auto& e = prep.plan.entries;
  std::vector<int> slot(e.size(), -1);
  if (p.similarity != Similarity::Full || p.radius == 0) return slot;
  int k = 0;
  for (std::size_t c = 0; c < e.size(); ++c) {
    if (!planeActive(p, prep, c)) continue;
    slot[c] = p.descriptorSource == DescriptorSource::Shared ? 0 : k++;
  }
  return slot;
}

std::string kernelDefines(const Params& p, const Prepared& prep) {
  // One descriptor for every plane, where there are descriptors at all (descriptorSlots):
  // the geometric tests alone have none, and no buffer for one.
  const bool sharedDesc = p.descriptorSource == DescriptorSource::Shared &&
                          p.similarity == Similarity::Full && p.radius > 0;
  std::ostringstream d;
  const auto& e = prep.plan.entries;
  d << " -DRADIUS=" << p.radius << " -DNPLANES=" << e.size()
    << " -DSIM_GEOMETRY=" << (p.similarity == Similarity::Geometry ? 1 : 0)
    << " -DDESC_LITERAL=" << (p.descriptor == DescriptorVariant::Literal ? 1 : 0)
    << " -DWEIGHTS_SMOOTH=" << (p.weights == Weights::Smooth ? 1 : 0)
    << " -DOUTLIERS=" << int(p.outliers) << " -DOUTLIER_LOO=" << (leaveOneOut(p, prep) ? 1 : 0)
    << " -DOUTLIER_NEAR=" << (nearBound(p, prep) ? 1 : 0) << " -DNEAR_REACH=" << kNearBoundReach
    << " -DSHARED_DESC=" << (sharedDesc ? 1 : 0) << " -DHAS_NORMAL=" << (prep.hasNormal ? 1 : 0)
    << " -DHAS_VERTEX=" << (prep.hasVertex ? 1 : 0) << " -DHAS_PLANE="
    << (planeTest(p, prep) ? 1 : 0)
    // The second pass writes its planes alone: the others already hold the first's result.
    << " -DKEEP_INACTIVE="
    << (prep.level == 2 ? 1 : 0)
    // The fast filter runs the colour planes' pixel filter itself (the others' stages.cl).
    << " -DPIXEL_FILTER=" << (pixelFilter(p) && prep.level == 0 ? 1 : 0)
    << " -DMASK_OUT=" << (prep.level == 0 ? maskRadius(p, prep) : 0);
  d << " -DORIENT_PLANE=" << orientPlane(p, prep);
  {
    char tk[32];
    std::snprintf(tk, sizeof tk, "%.9ef", double(prep.kindTol));
    d << " -DTAU_K=" << tk;
    std::snprintf(tk, sizeof tk, "%.9ef", double(p.coverRatio));
    d << " -DCOVER_PLANE=" << coverPlane(p, prep) << " -DCOVER_RATIO=" << tk
      << " -DDARK_RUN=" << darkRun(p, prep)
      << " -DEMIT_EDGE=" << (pixelFilter(p) && prep.level == 0 ? p.emissionEdge : 0);
  }
  // Per-plane tables as initialiser lists, e.g. -DPLANE_IS_COLOUR={0,1}.
  d << " -DPLANE_IS_COLOUR={";
  for (std::size_t i = 0; i < e.size(); ++i) d << (i ? "," : "") << (e[i].isColour ? 1 : 0);
  d << "} -DPLANE_COLOUR_OF={";
  for (std::size_t i = 0; i < e.size(); ++i) d << (i ? "," : "") << e[i].colour;
  d << "} -DPLANE_ACTIVE={";
  for (std::size_t i = 0; i < e.size(); ++i)
    d << (i ? "," : "") << (planeActive(p, prep, i) ? 1 : 0);
  d << "} -DPLANE_EDGE={";
  for (std::size_t i = 0; i < e.size(); ++i) d << (i ? "," : "") << edgePlane(prep, i);
  d << "} -DPLANE_LEVEL={";
  for (std::size_t i = 0; i < e.size(); ++i) d << (i ? "," : "") << e[i].level;
  d << "}";
  const std::vector<int> slot = descriptorSlots(p, prep);
  int nd = 0;
  for (int s : slot) nd = std::max(nd, s + 1);
  d << " -DNDESC=" << std::max(nd, 1) << " -DDESC_SLOT={";
  for (std::size_t i = 0; i < slot.size(); ++i) d << (i ? "," : "") << slot[i];
  d << "}";
  return d.str();
}

}  // namespace detail
}  // namespace fhd
