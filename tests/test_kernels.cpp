// SPDX-License-Identifier: Apache-2.0
// Kernels against the scalar reference, and every kernel file built on the test device.
#include <Imath/half.h>
#include <OpenImageIO/filesystem.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <fhd/denoiser.hpp>
#include <fhd/error.hpp>
#include <fhd/io/layouts.hpp>
#include <filesystem>
#include <fstream>

#include "cl/runtime.hpp"
#include "helpers.hpp"
#include "reference/reference.hpp"
#include "synthetic.hpp"

using namespace fhd;
using namespace fhd::test;

TEST_CASE("Every kernel file builds on the test device", "[kernels]") {
  cl_detail::Runtime rt(testDevice());
  const auto files = cl_detail::kernelFiles();
  REQUIRE(files.size() >= 3);
  for (const auto& f : files) {
    INFO(f);
    try {
      rt.program(f, "");
    } catch (const fhd::Error& e) {
      FAIL(e.what() << "\n" << e.detail());
    }
  }
}

TEST_CASE("A kernel build failure carries the build log", "[kernels]") {
  const std::string dir = tmpDir() + "/broken-kernels";
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/common.cl") << "// empty\n";
  std::ofstream(dir + "/filter.cl")
      << "__kernel void filter(__global float* a) { a[0] = undeclared_name; }\n";
  ::setenv("FHD_KERNEL_DIR", dir.c_str(), 1);
  cl_detail::Runtime rt(testDevice());
  try {
    rt.program("filter.cl", "");
    ::unsetenv("FHD_KERNEL_DIR");
    FAIL("a broken kernel must not build");
  } catch (const fhd::Error& e) {
    ::unsetenv("FHD_KERNEL_DIR");
    CHECK(e.code() == ErrorCode::KernelBuild);
    CHECK(std::string(e.what()).find("filter.cl") != std::string::npos);
    CHECK(e.detail().find("undeclared_name") != std::string::npos);
  }
}

namespace {
// How far a kernel's result is from the reference's outside the pixels the reference flags
// (reference::Flags: a decision there sat within 1e-6 of its threshold and may go either way
// with the last bits of a sincos or a fused multiply-add).
struct Diff {
  double worst = 0;         // the largest error outside flagged pixels, over max(|ref|, 1)
  std::size_t worstAt = 0;  // its pixel
  std::size_t over = 0;     // values outside flagged pixels off by more than kAgree
};
constexpr double kAgree = 1e-5;
void compare(const std::vector<float>& k, const std::vector<float>& r, int channels,
             const reference::Flags& flags, Diff& d) {
  REQUIRE(k.size() == r.size());
  for (std::size_t i = 0; i < k.size(); ++i) {
    const std::size_t px = i / std::size_t(channels);
    if (flags[px]) continue;
    const double e = std::fabs(double(k[i]) - r[i]) / std::max(1.0, std::fabs(double(r[i])));
    if (e > d.worst) d.worst = e, d.worstAt = px;
    d.over += e > kAgree;
  }
}

// Every kernel set agrees with the reference to kAgree (absolute up to 1, relative above) on
// every value of every pixel the reference does not flag, and it flags few (at most
// maxFlagged of the pixels; the suite crops flag up to 1.8%, the edge blend spreading each
// flag over the 3x3 whose values it mixes). Binary weights give equal
// results to the bit: the same tests, and sums, in the same order; smooth ones differ by the
// last bits of exp.
void agree(const AovStack& s, const Params& params, const std::string& what,
           double maxFlagged = 0.025) {
  reference::Flags flags;
  const Result r = reference::denoise(s, params, &flags);
  REQUIRE(flags.size() == s.pixels());
  const auto nflagged = std::count(flags.begin(), flags.end(), 1);
  INFO(what << ": the reference flags " << nflagged << " of " << flags.size() << " pixels");
  CHECK(double(nflagged) <= maxFlagged * double(flags.size()));
  for (KernelSet set : {KernelSet::Fast, KernelSet::Tiled, KernelSet::Naive}) {
    Params p = params;
    p.kernels = set;
    Denoiser dn(testDevice());
    dn.setParams(p);
    dn.commit();
    const Result k = dn.execute(s);
    Diff d;
    compare(k.beauty.data, r.beauty.data, r.beauty.channels, flags, d);
    for (const auto& [role, plane] : r.components)
      compare(k.components.at(role).data, plane.data, plane.channels, flags, d);
    INFO(nameOf(set) << " kernels: worst error " << d.worst << " at pixel ("
                     << d.worstAt % std::size_t(s.width) << ", " << d.worstAt / std::size_t(s.width)
                     << "), " << d.over << " values over " << kAgree);
    CHECK(d.over == 0);
    for (float v : k.beauty.data) REQUIRE(std::isfinite(v));
  }
}

AovStack crop(const std::string& name) {
  const io::ExrFile f = io::readExr(dataDir() + "/crops/" + name);
  return io::buildStack(f, io::bindRoles(f, "auto", {}, io::Guides::Denoising));
}
}  // namespace

TEST_CASE("Kernels match the reference on synthetic stacks", "[kernels]") {
  agree(noisyFlat(70, 45, 1.0f, 0.3f), Params{}, "noisy flat, defaults");
  const AovStack steps = planeStack(
      50, 40,
      [](int x, int y, int c) {
        return (x < 25 ? 0.2f : 2.0f) + 0.05f * ((x * 3 + y * 5 + c) % 7);
      },
      [](int x, int) { return x < 25 ? 1.0f : 1.3f; });
  agree(steps, Params{}, "depth step");
  Params geo;
  geo.similarity = Similarity::Geometry;
  agree(steps, geo, "depth step, geometry only");
  // The geometric tests alone have no descriptor, shared or not (the fast kernels once
  // wrote the shared one's luminance into a buffer sized for none).
  geo.descriptorSource = DescriptorSource::Shared;
  agree(steps, geo, "depth step, geometry only, shared descriptor");
  agree(noisyFlat(70, 45, 1.0f, 0.3f), geo, "noisy flat, geometry only, shared descriptor");
  // Blender-like planes on a size no coarse grid divides: the coarse level's clipped blocks.
  AovStack lights = noisyFlat(37, 29, 1.0f, 0.3f);
  for (Role r : {Role::DiffuseLight, Role::DiffuseIndirect, Role::DiffuseColor}) {
    Plane& pl = lights.set(r, 3);
    for (std::size_t i = 0; i < pl.data.size(); ++i)
      pl.data[i] = r == Role::DiffuseColor
                       ? 0.5f + 0.4f * float((i / 3) % 5 == 0)
                       : lights.at(Role::Beauty).data[i] * (r == Role::DiffuseLight ? 0.3f : 0.7f);
  }
  agree(lights, Params{}, "direct and indirect diffuse light, 37 x 29");
  // The direct light's oriented estimate: stripes of sun at 1 spp, where it applies (checked
  // on the host's weights), on binary and smooth weights and beside a geometric step.
  {
    const StripeWall sw = stripeWall(64, 40, 0.3f, 10.0f);
    const detail::Prepared prep = detail::prepare(sw.stack, Params{});
    const std::vector<detail::F4> o = detail::orientation(Params{}, prep);
    REQUIRE(std::count_if(o.begin(), o.end(), [](const detail::F4& v) { return v.z > 0.5f; }) >
            int(o.size() / 4));
    agree(sw.stack, Params{}, "stripes of sun, the oriented estimate");
    Params smooth;
    smooth.weights = Weights::Smooth;
    agree(sw.stack, smooth, "stripes of sun, the oriented estimate, smooth weights");
    agree(stripeWall(64, 40, 1.2f, 8.0f, 0.5f, 0.4f).stack, Params{},
          "stripes of sun across a depth step, the oriented estimate");
  }
  // The fast kernels' second pass reads the first pass's geometric tests of its taps where
  // they fit (radius 3 at most, within the first pass's window), and tests again elsewhere.
  Params wide, narrow;
  wide.refineRadius = 5;
  agree(lights, wide, "direct and indirect diffuse light, second pass of radius 5");
  narrow.radius = 2;
  agree(lights, narrow, "direct and indirect diffuse light, radius 2 and a second pass of 3");
  // A second pass wider than the first: the padded arrays' margin is the wider radius (a
  // margin of the first's read outside them, and could crash).
  narrow.radius = 1;
  agree(lights, narrow, "direct and indirect diffuse light, radius 1 and a second pass of 3");
  // At 16 spp: the second pass over the indirect light alone.
  lights.samples = 16;
  agree(lights, Params{}, "direct and indirect diffuse light at 16 spp");
  // And fireflies in pairs and in threes in the direct light: its bound less the two largest.
  {
    AovStack pairs = lights;
    float* d = pairs.planes[Role::DiffuseLight].data.data();
    for (int k = 0; k < 12; ++k) {
      const int x = 3 + (k * 7) % 31, y = 2 + (k * 5) % 25;
      for (int j = 0; j < (k % 3 == 2 ? 3 : 2); ++j)
        for (int ch = 0; ch < 3; ++ch) d[3 * (std::size_t(y + j) * 37 + x + j) + ch] = 40.0f;
    }
    agree(pairs, Params{}, "fireflies in pairs at 16 spp, the direct light's bound less two");
    Params one;
    one.leaveOutDirect = 1;
    agree(pairs, one, "fireflies in pairs at 16 spp, the direct light's bound less one");
    const Result r2 = referenceDenoise(pairs, Params{}), r1 = referenceDenoise(pairs, one);
    double apart = 0;  // the two bounds differ on this stack
    for (std::size_t i = 0; i < r2.beauty.data.size(); ++i)
      apart = std::max(apart, double(std::fabs(r2.beauty.data[i] - r1.beauty.data[i])));
    CHECK(apart > 0.01);
  }
  lights.samples = 1;
  // Escaped paths: a third kind of pixel in every geometric test, the coarse grid's included.
  AovStack mirror = planeStack(
      45, 38, [](int x, int y, int) { return x == 20 || (x + y) % 11 == 0 ? 0.0f : 30.0f; },
      [](int x, int) { return 2.0f + 0.01f * float(x); });
  Plane& e = mirror.set(Role::DenoisingNormal, 3);
  for (int y = 0; y < 38; ++y)
    for (int x = 0; x < 45; ++x)
      if (x == 20 || (x + y) % 11 == 0 || y > 30) e.data[3 * (std::size_t(y) * 45 + x) + 1] = 1.0f;
  agree(mirror, Params{}, "escaped paths");
  Params escapedOff;
  escapedOff.kOutEscaped = -1.0f;
  agree(mirror, escapedOff, "escaped paths, the escaped kind's own bound off");
  Params escapedShared;
  escapedShared.descriptorSource = DescriptorSource::Shared;
  escapedShared.kOutEscaped = 1.0f;
  agree(mirror, escapedShared, "escaped paths, the escaped kind's bound at 1, shared descriptor");
  agree(escapedLineStack(), Params{}, "a bright line one pixel wide in a mirror");
  agree(mirroredBarStack(), Params{}, "a mirrored bar across the sky, statistics by kind");
  Params kindOff;
  kindOff.kindStats = 0;
  agree(mirroredBarStack(), kindOff, "a mirrored bar across the sky, statistics of every kind");
  Params giving;
  giving.escaped = Escaped::SplitGiving;
  agree(mirror, giving, "escaped paths, settled pixels giving");
  agree(jaggedEdgeStack(), Params{}, "settled pixels at a mirrored frame's jagged edge");
  // From 8 spp the hit fraction in the kind; at 16 spp the same mirror, on every plane.
  AovStack mirror16 = mirror;
  mirror16.samples = 16;
  for (int y = 0; y < 38; ++y)
    for (int x = 0; x < 45; ++x)
      e.data[3 * (std::size_t(y) * 45 + x) + 1] = 0.2f + 0.8f * float((x * 7 + y * 3) % 5) / 4.0f;
  mirror16.planes[Role::DenoisingNormal] = mirror.planes[Role::DenoisingNormal];
  agree(mirror16, Params{}, "hit fractions at 16 spp");
  agree(hitFractionStack(16), Params{}, "a frame one pixel wide at 16 spp");
  // The covered-share test on the glossy light: the bars of coverEdgeStack, then the same
  // with uneven light and hit fractions (stripes of coherent ones beside coin tosses), on
  // per-plane descriptors and on the shared one (the fast kernels' fused tests).
  const AovStack cover = coverEdgeStack(16);
  agree(cover, Params{}, "bars in a mirror at 16 spp");
  Params noLines;
  noLines.darkRun = 0;
  agree(cover, noLines, "bars in a mirror at 16 spp, the edge's test alone");
  agree(coverEdgeStack(16, 0.95f), Params{}, "bars across a fully hit window at 16 spp");
  AovStack uneven = cover;
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) {
      const std::size_t i = std::size_t(y) * 40 + x;
      const float f = 0.3f + 0.7f * float((x * 5 + y * 3) % 7) / 6.0f;
      for (int c = 0; c < 3; ++c) {
        uneven.planes[Role::GlossyLight].data[3 * i + c] *= f * (c == 1 ? 0.8f : 1.0f);
        uneven.planes[Role::Beauty].data[3 * i + c] =
            uneven.planes[Role::GlossyLight].data[3 * i + c];
      }
      if (x % 9 == 4)
        uneven.planes[Role::DenoisingNormal].data[3 * i + 2] =
            0.85f + 0.01f * float((x + y * 7) % 5);
    }
  agree(uneven, Params{}, "uneven bars in a mirror at 16 spp");
  Params sharedDesc;
  sharedDesc.descriptorSource = DescriptorSource::Shared;
  agree(uneven, sharedDesc, "uneven bars in a mirror at 16 spp, shared descriptor");
  // From 8 spp the direct light scaled back to the input's energy (prepare.cpp
  // restoreLight, after the filter): below the ratio's cap and at it.
  agree(rareLampStack(16, 97, 20.0f), Params{}, "rare bright samples of direct light at 16 spp");
  agree(rareLampStack(16, 41, 100.0f), Params{}, "rarer, brighter samples at 16 spp (the cap)");
  // Below 8 spp the glossy light's too (Params::restoreGlossy).
  agree(rareLampStack(1, 41, 100.0f, 96, 64, Role::GlossyLight, Role::GlossyColor), Params{},
        "rare bright samples of glossy light at 1 spp");
  // The glossy light's rare highlight samples, blended towards the coarse level (restoreGlossy).
  agree(glossyWall(16, [](int x, int y) { return (x * 7 + y * 13) % 41 == 0 ? 40.0f : 0.1f; }),
        Params{}, "rare glossy highlight samples at 16 spp");
  // Lights seen directly: the emission through its own pixel filter, or the window filter.
  const AovStack lights2 = lightSilhouetteStack();
  agree(lights2, Params{}, "a light's silhouette");
  Params wf;
  wf.emissionSigma = 0.0f;
  agree(lights2, wf, "a light's silhouette, emission through the window filter");
  Params lit;
  lit.emissionSigmaLight = 1.0f;
  agree(lights2, lit, "a light's silhouette, the lit pixels' own Gaussian");
  for (bool transposed : {false, true}) {
    const std::string along = transposed ? "row" : "column";
    agree(straightLightStack(transposed), Params{}, "a light's straight edge along a " + along);
    Params three;
    three.emissionEdge = 1;
    agree(straightLightStack(transposed), three, "a light's straight edge, runs of 3, " + along);
    agree(straightLightStack(transposed, 2.0f), Params{}, "an even light's edge along a " + along);
    agree(straightLightStack(transposed, 4.0f), Params{},
          "an uneven light's edge along a " + along);
    AovStack s16 = straightLightStack(transposed);  // at 16 spp its runs are no one share
    s16.samples = 16;
    agree(s16, Params{}, "a light's straight edge at 16 spp along a " + along);
  }
  // The plane test: a ledge that only it keeps apart, and a pixel off the wall's plane
  // (its own bound widened by its neighbours' residual), under the full filter's tests.
  Params plane;
  plane.tauP = 0.5f;
  agree(ledgeStack(0.1f, 1.0f, 9.0f), plane, "a ledge in front of a wall, plane test");
  agree(ledgeStack(0.0f, 1.0f, 1.0f, 0.05f, 10.0f), plane, "a pixel off the wall, plane test");
  AovStack ledgeNoisy = ledgeStack(0.1f, 1.0f, 9.0f);
  {
    const AovStack n = noisyFlat(40, 30, 1.0f, 0.4f);
    for (std::size_t i = 0; i < ledgeNoisy.planes[Role::Beauty].data.size(); ++i)
      ledgeNoisy.planes[Role::Beauty].data[i] *= n.planes.at(Role::Beauty).data[i];
  }
  agree(ledgeNoisy, plane, "a noisy ledge, plane test");
  const AovStack fire = fireflyStack();
  for (auto b : {OutlierBound::Interval, OutlierBound::LeaveOneOut, OutlierBound::Near}) {
    Params fp;
    fp.outlierBound = b;
    agree(fire, fp, "a firefly on a flat field, outlier bound " + nameOf(b));
  }
}

// The indirect light takes the coarse level's value at every pixel (level 1), from the 2 x 2
// coarse pixels around it that pass the geometric test: across a depth step and a turn of
// the normal at x = 18, inside a coarse block of 4, the coarse pixels across it refuse.
TEST_CASE("The coarse level's merge tests each coarse pixel's geometry", "[kernels]") {
  const int w = 37, h = 29;
  AovStack s = noisyFlat(w, h, 1.0f, 0.3f);
  for (Role r : {Role::DiffuseLight, Role::DiffuseIndirect, Role::DiffuseColor}) {
    Plane& pl = s.set(r, 3);
    for (std::size_t i = 0; i < pl.data.size(); ++i) {
      const bool far = (i / 3) % std::size_t(w) >= 18;
      const float v = s.at(Role::Beauty).data[i];
      pl.data[i] = r == Role::DiffuseColor   ? 0.5f
                   : r == Role::DiffuseLight ? 0.3f * v
                                             : (far ? 2.8f : 0.7f) * v;
    }
  }
  for (int y = 0; y < h; ++y)
    for (int x = 18; x < w; ++x) {
      const std::size_t i = std::size_t(y) * w + x;
      s.planes[Role::Depth].data[i] = 3.0f;
      s.planes[Role::Normal].data[3 * i] = 0.6f;
      s.planes[Role::Normal].data[3 * i + 2] = 0.8f;
    }
  agree(s, Params{}, "direct and indirect diffuse light across a depth step");
  Params three;
  three.coarseScale = 3;  // the step inside a block of 3 too, and a grid that does not divide
  agree(s, three, "the same on a coarse grid of 3");
}

TEST_CASE("Kernels match the reference on suite crops, every variant", "[kernels]") {
  for (const char* name :
       {"room_1spp_s0.exr", "cornell-box_1spp_s0.exr", "veach-mis_1spp_s0.exr"}) {
    const AovStack s = crop(name);
    std::vector<std::pair<std::string, Params>> variants;
    variants.push_back({"defaults", Params{}});
    Params v;
    v.similarity = Similarity::Geometry;
    variants.push_back({"geometry", v});
    v.weights = Weights::Smooth;  // no photometric weights to smooth: every sample weighs 1
    variants.push_back({"geometry, smooth weights", v});
    v = Params{};
    v.descriptor = DescriptorVariant::Literal;
    v.kappa = 0.0f;
    variants.push_back({"literal descriptor, literal interval", v});
    v = Params{};
    v.weights = Weights::Smooth;
    v.outliers = Outliers::Clamp;
    variants.push_back({"smooth weights, clamp", v});
    v = Params{};
    v.outliers = Outliers::None;
    v.colorFilter = ColorFilter::None;
    v.descriptorSource = DescriptorSource::Shared;
    v.radius = 4;
    variants.push_back({"shared descriptor, no colour filter, radius 4", v});
    // One descriptor with binary weights: the fast kernels test it with the geometry.
    v = Params{};
    v.descriptorSource = DescriptorSource::Shared;
    variants.push_back({"shared descriptor, clamp", v});
    v.colorFilter = ColorFilter::Descriptor;
    v.outliers = Outliers::Reject;
    v.kOut = 3.0f;
    variants.push_back({"shared descriptor, colour planes filtered, reject at k_out 3", v});
    v = Params{};
    v.descriptorSource = DescriptorSource::Shared;
    v.weights = Weights::Smooth;  // per plane in the fast kernels, as with per-plane descriptors
    variants.push_back({"shared descriptor, smooth weights", v});
    v = Params{};
    v.colorFilter = ColorFilter::Descriptor;
    v.outliers = Outliers::Reject;
    v.kOut = 3.0f;
    variants.push_back({"colour planes filtered, reject at k_out 3", v});
    v = Params{};
    v.vertex = Vertex::Depth;
    variants.push_back({"depth vertex", v});
    v = Params{};
    v.indirect = Indirect::Summed;
    v.coarseScale = 1;
    v.colorFilter = ColorFilter::None;
    variants.push_back({"no coarse level, indirect summed, colour planes unfiltered", v});
    v = Params{};
    v.indirect = Indirect::Fine;
    v.pixelSigma = 1.2f;
    v.starved = 40.0f;
    variants.push_back({"indirect at full resolution, starved below 40, pixel sigma 1.2", v});
    v = Params{};
    v.coarseDirect = 1;
    variants.push_back({"the coarse level filters the direct light too", v});
    v = Params{};
    v.coarseScale = 3;  // a grid that does not divide 96
    v.similarity = Similarity::Geometry;
    variants.push_back({"coarse level at 3, geometry only", v});
    v = Params{};
    v.starved = 0.0f;
    v.descriptorSource = DescriptorSource::Shared;
    variants.push_back({"coarse level for the indirect light alone, shared descriptor", v});
    v = Params{};
    v.outlierBound = OutlierBound::LeaveOneOut;
    variants.push_back({"outlier bound leaving the largest sample out", v});
    v.descriptorSource = DescriptorSource::Shared;  // the fast kernels' fused tests
    variants.push_back({"outlier bound leaving the largest sample out, shared descriptor", v});
    v = Params{};
    v.outlierBound = OutlierBound::Near;
    v.descriptorSource = DescriptorSource::Shared;  // the fused tests, with the near bound
    variants.push_back({"near outlier bound, shared descriptor", v});
    v.outlierBound = OutlierBound::Interval;
    v.descriptorSource = DescriptorSource::PerComponent;
    variants.push_back({"outlier bound of the whole window", v});
    v = Params{};
    v.tauP = 0.5f;
    variants.push_back({"plane test", v});
    v.descriptorSource = DescriptorSource::Shared;  // the fast kernels' fused tests
    v.vertex = Vertex::Position;
    variants.push_back({"plane test, shared descriptor", v});
    for (const auto& [what, p] : variants) agree(s, p, std::string(name) + ", " + what);
  }
}

TEST_CASE("Non-finite input samples are excluded, counted, and never reach the output",
          "[kernels]") {
  AovStack s = noisyFlat(30, 20, 1.0f, 0.2f);
  auto& b = s.planes[Role::Beauty].data;
  b[3 * 47] = std::nanf("");
  b[3 * 200 + 1] = INFINITY;
  b[3 * 300 + 2] = -1.0f;
  b[3 * 400 + 1] = -3e-9f;  // round-off: zero, not a negative sample
  Denoiser dn(testDevice());
  dn.setParams(Params{});
  dn.commit();
  const Result r = dn.execute(s);
  CHECK(r.inputStats.at(Role::Beauty).nonFinite == 2);
  CHECK(r.inputStats.at(Role::Beauty).negative == 1);
  for (float v : r.beauty.data) REQUIRE(std::isfinite(v));
  CHECK(r.beauty.data[3 * 400 + 1] >= 0.0f);
  // The repaired pixel is an average of its neighbours, close to the mean.
  CHECK(r.beauty.data[3 * 47] == Approx(1.0).margin(0.3));
  const Result id = [&] {
    Params p;
    p.radius = 0;
    dn.setParams(p);
    dn.commit();
    return dn.execute(s);
  }();
  for (float v : id.beauty.data) REQUIRE(std::isfinite(v));
}

namespace {
double maxDiff(const Result& a, const Result& b) {
  double m = 0;
  auto add = [&](const Plane& x, const Plane& y) {
    REQUIRE(x.data.size() == y.data.size());
    for (std::size_t i = 0; i < x.data.size(); ++i)
      m = std::max(m, std::fabs(double(x.data[i]) - y.data[i]));
  };
  add(a.beauty, b.beauty);
  for (const auto& [role, plane] : b.components) add(a.components.at(role), plane);
  return m;
}
}  // namespace

TEST_CASE("A pass filtered in bands equals the whole-frame pass", "[kernels][tiles]") {
  const AovStack s = crop("room_1spp_s0.exr");
  for (Similarity sim : {Similarity::Full, Similarity::Geometry}) {
    Params p;
    p.similarity = sim;
    Denoiser dn(testDevice());
    dn.setParams(p);
    dn.commit();
    const Result whole = dn.execute(s);
    REQUIRE(whole.tiles == 1);
    for (int rows : {1, 7, 17, 40}) {
      p.tileRows = rows;
      dn.setParams(p);
      dn.commit();
      const Result banded = dn.execute(s);
      INFO(nameOf(sim) << ", bands of " << rows << " rows");
      CHECK(banded.tiles == (s.height + rows - 1) / rows);
      CHECK(maxDiff(banded, whole) <= 1e-6);
    }
    // A memory budget below the whole frame's needs bands on its own.
    p.tileRows = 0;
    p.deviceMemoryMB = 4;
    dn.setParams(p);
    dn.commit();
    const Result budget = dn.execute(s);
    CHECK(budget.tiles > 1);
    CHECK(budget.deviceBytes <= 4u * 1024 * 1024);
    CHECK(maxDiff(budget, whole) <= 1e-6);
  }
  // The oriented estimate's directions come from the whole frame, whatever the bands.
  {
    const AovStack st = stripeWall(64, 40, 0.3f, 10.0f).stack;
    Params p;
    Denoiser dn(testDevice());
    dn.setParams(p);
    dn.commit();
    const Result whole = dn.execute(st);
    p.tileRows = 7;
    dn.setParams(p);
    dn.commit();
    const Result banded = dn.execute(st);
    CHECK(banded.tiles > 1);
    CHECK(maxDiff(banded, whole) <= 1e-6);
  }
  // At 16 spp, with the covered share and the direct light's energy (which read the whole
  // frame's light, whatever the bands).
  AovStack s16 = s;
  s16.samples = 16;
  Params p;
  REQUIRE(detail::restorePlane(p, detail::prepare(s16, p)) >= 0);
  Denoiser dn(testDevice());
  dn.setParams(p);
  dn.commit();
  const Result whole = dn.execute(s16);
  p.tileRows = 17;
  dn.setParams(p);
  dn.commit();
  const Result banded = dn.execute(s16);
  CHECK(banded.tiles > 1);
  CHECK(maxDiff(banded, whole) <= 1e-6);
  // The glossy light's energy (restoreGlossy): from the whole frame's cells after every band,
  // with the guides kept until it has run.
  {
    const AovStack g =
        glossyWall(16, [](int x, int y) { return (x * 7 + y * 13) % 41 == 0 ? 40.0f : 0.1f; });
    Params q;
    Denoiser dg(testDevice());
    dg.setParams(q);
    dg.commit();
    const Result gw = dg.execute(g);
    q.glossyShare = -1.0f;
    dg.setParams(q);
    dg.commit();
    REQUIRE(maxDiff(dg.execute(g), gw) > 0.1);  // the rule changes this frame
    q.glossyShare = Params{}.glossyShare;
    q.tileRows = 13;
    dg.setParams(q);
    dg.commit();
    const Result gb = dg.execute(g);
    CHECK(gb.tiles > 1);
    CHECK(maxDiff(gb, gw) <= 1e-6);
  }
}

TEST_CASE("A memory budget too small for one band of rows is a clear error", "[kernels][tiles]") {
  Params p;
  p.deviceMemoryMB = 1;
  Denoiser dn(testDevice());
  dn.setParams(p);
  dn.commit();
  try {
    dn.execute(crop("room_1spp_s0.exr"));
    FAIL("a 1 MiB budget cannot hold a band of a 96-pixel-wide stack");
  } catch (const fhd::Error& e) {
    CHECK(e.code() == ErrorCode::InvalidArgument);
    CHECK(std::string(e.what()).find("Params::deviceMemoryMB 1 is too small") != std::string::npos);
  }
}

TEST_CASE("The kernel set follows the device type, the radius and the local memory", "[kernels]") {
  DeviceInfo cpu, gpu;
  cpu.cpu = true, cpu.name = "a CPU", cpu.localMemory = 4u << 20;
  gpu.gpu = true, gpu.name = "a GPU", gpu.localMemory = 48u << 10;
  Params p;
  CHECK(chooseKernels(p, cpu) == KernelSet::Fast);
  CHECK(chooseKernels(p, gpu) == KernelSet::Tiled);  // 36 x 36 pixels x 28 bytes = 36 KB
  p.radius = 12;                                     // 40 x 40 x 28 = 44.8 KB: still fits 48 KB
  CHECK(chooseKernels(p, gpu) == KernelSet::Tiled);
  p.radius = 13;  // 42 x 42 x 28 = 49.4 KB: does not
  CHECK(chooseKernels(p, gpu) == KernelSet::Naive);
  p.kernels = KernelSet::Tiled;
  try {
    chooseKernels(p, gpu);
    FAIL("a tile beyond the local memory must be refused");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::InvalidArgument);
    CHECK(std::string(e.what()).find("49392 bytes") != std::string::npos);
    CHECK(std::string(e.what()).find("a GPU has 49152") != std::string::npos);
  }
  p.kernels = KernelSet::Auto;
  p.radius = 24;
  CHECK(chooseKernels(p, cpu) == KernelSet::Fast);
  p.radius = 25;
  CHECK(chooseKernels(p, cpu) == KernelSet::Naive);
  p.kernels = KernelSet::Fast;
  CHECK_THROWS_AS(chooseKernels(p, cpu), Error);
  p.kernels = KernelSet::Naive;
  CHECK(chooseKernels(p, gpu) == KernelSet::Naive);
}

TEST_CASE("One denoiser gives every frame of a sequence what a fresh one gives", "[kernels]") {
  // The engine keeps its host planes from one whole-frame pass to the next: frames of other
  // sizes, and other contents, must not see what the last frame left there.
  const AovStack a = crop("room_1spp_s0.exr"), b = noisyFlat(50, 30, 2.0f, 0.5f);
  const AovStack c = crop("cornell-box_1spp_s0.exr");
  for (KernelSet set : {KernelSet::Fast, KernelSet::Naive}) {
    Params p;
    p.kernels = set;
    Denoiser seq(testDevice());
    seq.setParams(p);
    seq.commit();
    for (const AovStack* s : {&a, &b, &c, &a}) {
      Denoiser fresh(testDevice());
      fresh.setParams(p);
      fresh.commit();
      const Result want = fresh.execute(*s), got = seq.execute(*s);
      INFO(nameOf(set) << " kernels, " << s->width << "x" << s->height);
      CHECK(maxDiff(got, want) == 0.0);
    }
  }
}

TEST_CASE("Library errors name the Params field and say their category", "[kernels]") {
  Params p;
  p.radius = 65;
  try {
    validateParams(p);
    FAIL("radius 65 is out of range");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::InvalidArgument);
    CHECK(std::string(e.what()) == "Params::radius must be in 0..64");
  }
  p = Params{};
  p.tauD = -1.0f;
  CHECK_THROWS_WITH(validateParams(p), Catch::Contains("Params::tauD"));
  CHECK(std::string(errorCodeName(ErrorCode::OutOfMemory)) == "out of memory");
  CHECK(std::string(errorCodeName(ErrorCode::KernelBuild)) == "kernel build failed");
  try {
    selectDevice("99999999999999999999");
    FAIL("no machine has that many devices");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::UnsupportedDevice);
    CHECK(std::string(e.what()).find("device 99999999999999999999: no such device index") == 0);
  }
}

TEST_CASE("Image views over caller memory (half, strided RGBA, padded rows) give the same result",
          "[kernels][views]") {
  // The crop's planes rounded to half, so that the half and float inputs hold equal values.
  AovStack s = crop("room_1spp_s0.exr");
  for (auto& [role, plane] : s.planes)
    for (float& v : plane.data) v = float(Imath::half(v));
  Denoiser dn(testDevice());
  dn.setParams(Params{});
  dn.commit();
  const Result want = dn.execute(s);

  const int W = s.width, H = s.height;
  std::map<Role, std::vector<Imath::half>> halves;  // 4 channels a pixel, rows padded by 3 pixels
  std::map<Role, std::vector<float>> floats;        // planar-interleaved as given, rows padded
  StackView v;
  v.width = W, v.height = H, v.samples = s.samples, v.fovDegrees = s.fovDegrees;
  v.fovWidth = s.fovWidth;
  bool useHalf = true;
  for (const auto& [role, plane] : s.planes) {
    const int nc = plane.channels;
    ImageView iv;
    if (useHalf) {
      auto& buf = halves[role];
      const int stride = W + 3;
      buf.assign(std::size_t(stride) * H * 4, Imath::half(-7.0f));  // padding is never read
      for (std::size_t i = 0; i < s.pixels(); ++i)
        for (int c = 0; c < nc; ++c)
          buf[((i / W) * stride + i % W) * 4 + c] = Imath::half(plane.data[i * nc + c]);
      iv = {buf.data(), PixelType::Float16, 4, 8, std::ptrdiff_t(stride) * 8};
    } else {
      auto& buf = floats[role];
      buf.assign(std::size_t(W + 1) * H * nc, -7.0f);
      for (std::size_t i = 0; i < s.pixels(); ++i)
        for (int c = 0; c < nc; ++c)
          buf[((i / W) * (W + 1) + i % W) * nc + c] = plane.data[i * nc + c];
      iv = {buf.data(), PixelType::Float32, nc, 0, std::ptrdiff_t(W + 1) * nc * 4};
    }
    v.planes[role] = iv;
    useHalf = !useHalf;  // half and float planes mixed in one stack
  }
  const Result got = dn.execute(v);
  REQUIRE(got.beauty.data.size() == want.beauty.data.size());
  CHECK(got.beauty.data == want.beauty.data);
  ImageView bad;
  v.planes[Role::Albedo] = bad;  // no data
  CHECK_THROWS_WITH(dn.execute(v), Catch::Contains("albedo view needs data"));
}

TEST_CASE("Progress is reported in order, a callback can cancel, the Denoiser stays usable",
          "[kernels][api]") {
  const AovStack s = crop("room_1spp_s0.exr");
  Params p;
  p.tileRows = 32;  // three bands: progress between them
  Denoiser dn(testDevice());
  dn.setParams(p);
  dn.commit();
  const Result want = dn.execute(s);
  std::vector<double> seen;
  dn.setProgress([&](double f) {
    seen.push_back(f);
    return true;
  });
  const Result r = dn.execute(s);
  CHECK(r.beauty.data == want.beauty.data);
  REQUIRE(seen.size() >= 4);  // after preparing, the coarse level, each band; then done
  CHECK(std::is_sorted(seen.begin(), seen.end()));
  CHECK(seen.back() == 1.0);
  int calls = 0;
  dn.setProgress([&](double) { return ++calls < 2; });  // stop at the second report
  try {
    dn.execute(s);
    FAIL("the callback asked to stop");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::Cancelled);
  }
  CHECK(calls == 2);
  dn.setProgress({});
  CHECK(dn.execute(s).beauty.data == want.beauty.data);
}

TEST_CASE("A Denoiser adopts the caller's OpenCL context and queue", "[kernels][api]") {
  const AovStack s = crop("room_1spp_s0.exr");
  Denoiser own(testDevice());
  own.setParams(Params{});
  own.commit();
  const Result want = own.execute(s);
  const cl_device_id dev = cl_detail::deviceAt(testDevice().index)();
  cl_int err = 0;
  cl_context ctx = clCreateContext(nullptr, 1, &dev, nullptr, nullptr, &err);
  REQUIRE(err == CL_SUCCESS);
  for (cl_command_queue_properties props :
       {cl_command_queue_properties(CL_QUEUE_PROFILING_ENABLE), cl_command_queue_properties(0)}) {
    cl_command_queue q = clCreateCommandQueue(ctx, dev, props, &err);
    REQUIRE(err == CL_SUCCESS);
    {
      Denoiser dn(ctx, q);
      CHECK(dn.device().name == testDevice().name);
      dn.setParams(Params{});
      dn.commit();
      const Result r = dn.execute(s);
      CHECK(r.beauty.data == want.beauty.data);
      CHECK(r.stageMs.empty() == (props == 0));  // stage times need a profiling queue
    }
    clReleaseCommandQueue(q);  // the Denoiser retained and released its own reference
  }
  clReleaseContext(ctx);
  CHECK_THROWS_AS(Denoiser(nullptr, nullptr), Error);
}

TEST_CASE("Every kernel set is banded within the device's memory and largest allocation",
          "[kernels][tiles]") {
  const AovStack s = crop("room_1spp_s0.exr");
  for (KernelSet set : {KernelSet::Naive, KernelSet::Tiled, KernelSet::Fast}) {
    Params p;
    p.kernels = set;
    DeviceInfo real = testDevice();
    Denoiser whole(real);
    whole.setParams(p);
    whole.commit();
    const Result want = whole.execute(s);
    REQUIRE(want.tiles == 1);
    // The same device, said to allocate at most 1.5 MiB at once (the naive set's descriptor
    // buffer for the crop is 2.9 MiB): the planner bands the frame.
    DeviceInfo small = real;
    small.maxAlloc = 3u << 19;
    Denoiser banded(small);
    banded.setParams(p);
    banded.commit();
    const Result got = banded.execute(s);
    INFO("kernel set " << nameOf(set));
    CHECK(got.tiles > 1);
    REQUIRE(got.beauty.data.size() == want.beauty.data.size());
    double worst = 0;
    for (std::size_t i = 0; i < got.beauty.data.size(); ++i)
      worst = std::max(worst, double(std::fabs(got.beauty.data[i] - want.beauty.data[i])));
    CHECK(worst <= 1e-5);
    // --tile-rows bands every set too.
    p.tileRows = 40;
    whole.setParams(p);
    whole.commit();
    CHECK(whole.execute(s).tiles == 3);
  }
  DeviceInfo tiny = testDevice();
  tiny.maxAlloc = 1024;  // no band fits: a clear error, not a failed allocation
  Denoiser dn(tiny);
  dn.setParams(Params{});
  dn.commit();
  CHECK_THROWS_WITH(dn.execute(s), Catch::Contains("allocates at most 0 MiB at once"));
}
