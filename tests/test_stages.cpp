// SPDX-License-Identifier: Apache-2.0
// Exact answers of the reference's stages around the filter (kernels/stages.cl): the coarse
// level's grid and its way back, and the colour planes' pixel filter.
#include <catch2/catch.hpp>
#include <cmath>
#include <fhd/denoiser.hpp>
#include <random>

#include "reference/reference.hpp"
#include "synthetic.hpp"

using namespace fhd;
using namespace fhd::test;
using detail::F4;

namespace {
// A Blender-like stack on a plane facing the camera: direct and indirect diffuse light and
// their colour, beauty = (direct + indirect) * colour. depth(x) gives a step where wanted.
template <class L, class I, class C, class Z>
AovStack lightStack(int w, int h, L direct, I indirect, C colour, Z depth) {
  AovStack s = planeStack(
      w, h, [](int, int, int) { return 0.0f; }, depth);
  Plane& d = s.set(Role::DiffuseLight, 3);
  Plane& i = s.set(Role::DiffuseIndirect, 3);
  Plane& c = s.set(Role::DiffuseColor, 3);
  Plane& b = s.planes[Role::Beauty];
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int k = 0; k < 3; ++k) {
        const std::size_t j = 3 * (std::size_t(y) * w + x) + k;
        d.data[j] = direct(x, y), i.data[j] = indirect(x, y), c.data[j] = colour(x, y);
        b.data[j] = (d.data[j] + i.data[j]) * c.data[j];
      }
  return s;
}
float flat(int, int) { return 1.0f; }

// Index of the first plane of `role` in the plan.
std::size_t planeOf(const detail::Prepared& p, Role role) {
  for (std::size_t c = 0; c < p.plan.entries.size(); ++c)
    if (p.plan.entries[c].role == role) return c;
  FAIL("no plane for " << roleName(role));
  return 0;
}
}  // namespace

TEST_CASE("The coarse grid is the mean of each block: no energy lost, guides of the block",
          "[reference][stages]") {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 2.0f);
  std::vector<float> v(23 * 18);
  for (auto& x : v) x = u(rng);
  // 23 x 18 at factor 4: the last column and row of blocks are clipped (3 and 2 pixels).
  const AovStack s = lightStack(
      23, 18, flat, [&](int x, int y) { return v[std::size_t(y) * 23 + x]; }, flat,
      [](int x, int) { return x < 2 ? 1e10f : 2.0f; });  // two columns of background
  const detail::Prepared prep = detail::prepare(s, Params{});
  const detail::Prepared low = reference::downsample(prep, 4);
  REQUIRE(low.width == 6);
  REQUIRE(low.height == 5);
  CHECK(low.level == 1);
  const std::size_t c = planeOf(prep, Role::DiffuseIndirect), m = 30, n = 23 * 18;
  double fine = 0, coarse = 0;
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 6; ++x) {
      const int bw = std::min(4, 23 - 4 * x), bh = std::min(4, 18 - 4 * y);
      double sum = 0;
      for (int yy = 4 * y; yy < 4 * y + bh; ++yy)
        for (int xx = 4 * x; xx < 4 * x + bw; ++xx) sum += v[std::size_t(yy) * 23 + xx];
      const F4 q = low.planes[c * m + std::size_t(y) * 6 + x];
      CHECK(q.w == 1.0f);
      CHECK(q.x == Approx(sum / (bw * bh)).epsilon(1e-6));
      coarse += double(q.x) * bw * bh;
      // Half the block background (x = 0..1 of 4) is still a hit; its normal stays unit.
      const F4 g0 = low.geo0[std::size_t(y) * 6 + x], g1 = low.geo1[std::size_t(y) * 6 + x];
      CHECK(g0.w == 1.0f);
      CHECK(g0.z == Approx(1.0f));
      // The footprint of a coarse pixel is 4 fine pixels at the block's mean depth.
      CHECK(g1.w == Approx(4.0f * prep.geo1[std::size_t(4 * y) * 23 + 3].w).epsilon(1e-5));
    }
  for (std::size_t i = 0; i < n; ++i) fine += prep.planes[c * n + i].x;
  CHECK(coarse == Approx(fine).epsilon(1e-5));

  // Three of four pixels of background make a background block.
  const AovStack t =
      lightStack(8, 4, flat, flat, flat, [](int x, int) { return x < 3 ? 1e10f : 2.0f; });
  const detail::Prepared low2 = reference::downsample(detail::prepare(t, Params{}), 4);
  CHECK(low2.geo0[0].w == 0.0f);  // 3 columns of 4 are background
  CHECK(low2.geo0[1].w == 1.0f);
}

namespace {
// prep with a coarse level whose every light plane holds value(cx, cy) at coarse pixel (cx, cy).
template <class V>
void setCoarse(detail::Prepared& prep, int factor, V value) {
  const detail::Prepared low = reference::downsample(prep, factor);
  auto co = std::make_shared<detail::Coarse>();
  co->width = low.width, co->height = low.height, co->factor = factor;
  co->geo0 = low.geo0, co->geo1 = low.geo1;
  const std::size_t m = std::size_t(low.width) * low.height;
  co->filt.assign(m * prep.plan.entries.size(), F4{});
  for (std::size_t c = 0; c < prep.plan.entries.size(); ++c)
    for (int y = 0; y < low.height; ++y)
      for (int x = 0; x < low.width; ++x)
        co->filt[c * m + std::size_t(y) * low.width + x] = F4{value(x, y), 0.0f, 0.0f, 1.0f};
  prep.coarse = co;
}
}  // namespace

TEST_CASE("The coarse level passes the direct light as its block means, unless coarseDirect",
          "[reference][stages]") {
  // One plane facing the camera, direct and indirect light ramps: on the coarse grid of 4 (8 x
  // 4 pixels) a geometry-only window of radius 10 holds the whole grid, so a filtered plane is
  // the grid's mean at every coarse pixel, and a plane passed through keeps its block means.
  auto ramp = [](int x, int y) { return float(x + 32 * y); };
  const AovStack s = lightStack(32, 16, ramp, ramp, flat, [](int, int) { return 2.0f; });
  for (int on : {0, 1}) {
    INFO("coarseDirect " << on);
    Params p;
    p.similarity = Similarity::Geometry;
    p.coarseDirect = on;
    const detail::Prepared prep = detail::prepare(s, p);
    const detail::Prepared low = reference::downsample(prep, 4);
    const std::size_t cd = planeOf(low, Role::DiffuseLight),
                      ci = planeOf(low, Role::DiffuseIndirect);
    CHECK(detail::planeActive(p, low, cd) == (on == 1));
    CHECK(detail::planeActive(p, low, ci));
    const std::vector<F4> f = reference::filter(low, detail::coarseParams(p), {}, {});
    const std::size_t m = std::size_t(low.width) * low.height;
    REQUIRE(m == 32);
    double mean = 0;
    for (std::size_t i = 0; i < m; ++i) mean += low.planes[ci * m + i].x / double(m);
    CHECK(mean == Approx(ramp(0, 0) + 15.5 + 32 * 7.5));  // the frame's mean
    for (std::size_t i = 0; i < m; ++i) {
      INFO("coarse pixel " << i);
      CHECK(f[ci * m + i].x == Approx(mean).epsilon(1e-6));
      if (on)
        CHECK(f[cd * m + i].x == Approx(mean).epsilon(1e-6));
      else  // the block's mean itself: (x + 1.5 + 32 (y + 1.5)) at block (x / 4, y / 4)
        CHECK(f[cd * m + i].x == low.planes[cd * m + i].x);
    }
    CHECK(low.planes[cd * m + 9].x == Approx(4 + 1.5 + 32 * (4 + 1.5)));  // block (1, 1)
  }
  // With the indirect light summed into it, the diffuse light is the coarse level's to filter.
  Params sum;
  sum.indirect = Indirect::Summed;
  sum.starved = 16.0f;
  const detail::Prepared ps = detail::prepare(s, sum);
  const detail::Prepared lows = reference::downsample(ps, 4);
  CHECK(detail::planeActive(sum, lows, planeOf(lows, Role::DiffuseLight)));
}

TEST_CASE("The coarse result comes back along the geometry, never across a step",
          "[reference][stages]") {
  // Left of x = 16 depth 1, right depth 1.5: blocks of 4 never straddle the step.
  const AovStack s =
      lightStack(32, 16, flat, flat, flat, [](int x, int) { return x < 16 ? 1.0f : 1.5f; });
  Params p;
  p.fovDegrees = 2.5f;  // small footprints: the vertex test separates the two depths
  detail::Prepared prep = detail::prepare(s, p);
  setCoarse(prep, 4, [](int x, int) { return x < 4 ? 1.0f : 10.0f; });
  const std::size_t n = 32 * 16, ci = planeOf(prep, Role::DiffuseIndirect);
  std::vector<F4> filt(prep.planes.size(), F4{0.5f, 0.0f, 0.0f, 100.0f});  // well supported
  reference::merge(prep, p, filt);
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 32; ++x) {
      INFO("pixel " << x << ", " << y);
      // The indirect plane (level 1) takes the coarse value, on its own side of the step.
      CHECK(filt[ci * n + std::size_t(y) * 32 + x].x == Approx(x < 16 ? 1.0f : 10.0f));
      CHECK(filt[ci * n + std::size_t(y) * 32 + x].w == 1.0f);
    }
  // Without the geometric test the same result is interpolated across the step.
  p.tauX = 1e9f;
  std::vector<F4> across(prep.planes.size(), F4{0.5f, 0.0f, 0.0f, 100.0f});
  reference::merge(prep, p, across);
  CHECK(across[ci * n + 8 * 32 + 15].x > 2.0f);
}

TEST_CASE("A starved window blends towards the coarse level by its accepted weight",
          "[reference][stages]") {
  const AovStack s = lightStack(16, 8, flat, flat, flat, [](int, int) { return 2.0f; });
  Params p;
  p.starved = 8.0f;
  detail::Prepared prep = detail::prepare(s, p);
  setCoarse(prep, 4, [](int, int) { return 3.0f; });
  const std::size_t n = 16 * 8, cd = planeOf(prep, Role::DiffuseLight);
  const std::size_t cc = planeOf(prep, Role::DiffuseColor);
  std::vector<F4> filt(prep.planes.size(), F4{1.0f, 1.0f, 1.0f, 8.0f});
  filt[cd * n + 0] = F4{1.0f, 1.0f, 1.0f, 2.0f};     // 2 of 8: a quarter of the fine value
  filt[cd * n + 1] = F4{1.0f, 1.0f, 1.0f, 1.0f};     // a lone sample: 1/8 of it
  filt[cd * n + 2] = F4{0.0f, 0.0f, 0.0f, 1.0f};     // an exact zero is kept
  filt[cd * n + 3] = F4{};                           // nothing usable: the coarse value
  filt[cd * n + 4] = F4{1.0f, 1.0f, 1.0f, 30.0f};    // well supported: kept
  filt[cc * n + 0] = F4{0.25f, 0.25f, 0.25f, 1.0f};  // a colour plane passes
  reference::merge(prep, p, filt);
  CHECK(filt[cd * n + 0].x == Approx(0.25 * 1.0 + 0.75 * 3.0));
  CHECK(filt[cd * n + 0].y == Approx(0.25 * 1.0));  // the coarse value is (3, 0, 0)
  CHECK(filt[cd * n + 1].x == Approx(1.0 / 8 + 7.0 / 8 * 3.0));
  CHECK(filt[cd * n + 2].x == 0.0f);
  CHECK(filt[cd * n + 3].x == Approx(3.0f));
  CHECK(filt[cd * n + 3].w == 1.0f);
  CHECK(filt[cd * n + 4].x == 1.0f);
  CHECK(filt[cc * n + 0].x == 0.25f);
  // starved 0: no blend at all.
  p.starved = 0.0f;
  std::vector<F4> kept(prep.planes.size(), F4{1.0f, 1.0f, 1.0f, 1.0f});
  reference::merge(prep, p, kept);
  CHECK(kept[cd * n + 0].x == 1.0f);
  // starved counts samples: at 4 spp a window of k accepted pixels holds 4k, so 8 samples
  // are 2 pixels' weight.
  p.starved = 8.0f, p.samples = 4;
  detail::Prepared prep4 = detail::prepare(s, p);
  REQUIRE(prep4.samples == 4);
  setCoarse(prep4, 4, [](int, int) { return 3.0f; });
  std::vector<F4> f4(prep4.planes.size(), F4{1.0f, 1.0f, 1.0f, 2.0f});
  f4[cd * n + 0] = F4{1.0f, 1.0f, 1.0f, 1.0f};  // 4 samples of 8: half the fine value
  f4[cd * n + 1] = F4{1.0f, 1.0f, 1.0f, 0.5f};  // 2 of 8: a quarter
  reference::merge(prep4, p, f4);
  CHECK(f4[cd * n + 0].x == Approx(0.5 * 1.0 + 0.5 * 3.0));
  CHECK(f4[cd * n + 1].x == Approx(0.25 * 1.0 + 0.75 * 3.0));
  CHECK(f4[cd * n + 2].x == 1.0f);  // 2 pixels, 8 samples: kept
}

TEST_CASE("The pixel filter is a 3x3 Gaussian of the colour over the geometry alone",
          "[reference][stages]") {
  const AovStack s = lightStack(
      40, 20, flat, flat,
      [](int x, int y) { return (x == 10 || x == 19) && y == 10 ? 1.0f : 0.0f; },
      [](int x, int) { return x < 20 ? 1.0f : 1.5f; });
  Params p;
  p.fovDegrees = 2.5f;
  p.pixelSigma = 0.6f;
  const detail::Prepared prep = detail::prepare(s, p);
  const std::vector<F4> out = reference::pixelFilter(prep, p);
  const std::size_t c = planeOf(prep, Role::DiffuseColor), n = 40 * 20;
  const double e1 = std::exp(-1.0 / (2 * 0.36)), e2 = std::exp(-2.0 / (2 * 0.36));
  const double norm = 1 + 4 * e1 + 4 * e2;
  auto at = [&](int x, int y) { return out[c * n + std::size_t(y) * 40 + x].x; };
  CHECK(at(10, 10) == Approx(1 / norm).epsilon(1e-5));
  CHECK(at(11, 10) == Approx(e1 / norm).epsilon(1e-5));
  CHECK(at(11, 11) == Approx(e2 / norm).epsilon(1e-5));
  CHECK(at(12, 10) == 0.0f);
  // The impulse at x = 19 stays left of the depth step at x = 20.
  CHECK(at(20, 10) == 0.0f);
  CHECK(at(18, 10) > 0.0f);
  // The light planes are not touched.
  const std::size_t l = planeOf(prep, Role::DiffuseLight);
  for (std::size_t i = 0; i < n; ++i) REQUIRE(out[l * n + i].x == prep.planes[l * n + i].x);
}

TEST_CASE("The coarse level keeps the indirect light's energy, where the clamp drops it",
          "[reference][stages]") {
  // Indirect light as one bright sample in 64, the rest black: the 1 spp interior case.
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> pick(0, 63);
  std::vector<float> ind(64 * 48);
  for (auto& x : ind) x = pick(rng) == 0 ? 40.0f : 0.0f;
  const AovStack s = lightStack(
      64, 48, [](int, int) { return 0.2f; },
      [&](int x, int y) { return ind[std::size_t(y) * 64 + x]; }, [](int, int) { return 0.8f; },
      [](int, int) { return 2.0f; });
  double in = 0;
  for (float v : s.at(Role::Beauty).data) in += v;
  auto energy = [&](Indirect mode) {
    Params p;
    p.indirect = mode;
    p.starved = 0.0f;  // the indirect light's own rule alone
    const Result r = referenceDenoise(s, p);
    double out = 0;
    for (float v : r.beauty.data) out += v;
    return out / in;
  };
  const double coarse = energy(Indirect::Coarse), clamped = energy(Indirect::Fine);
  INFO("output over input energy: coarse level " << coarse << ", full resolution " << clamped);
  CHECK(coarse == Approx(1.0).epsilon(0.02));
  CHECK(clamped < 0.5);
}

TEST_CASE(
    "The sample count narrows the pixel filter and moves the indirect light to full "
    "resolution",
    "[reference][stages]") {
  AovStack s = lightStack(
      24, 12, flat, flat, [](int x, int y) { return x == 10 && y == 6 ? 1.0f : 0.0f; },
      [](int, int) { return 2.0f; });
  for (int spp : {1, 4, 16}) {
    Params p;
    p.samples = spp;
    const detail::Prepared prep = detail::prepare(s, p);
    // Indirect::Auto: the coarse level up to kAutoCoarseSamples, full resolution above.
    CHECK(prep.plan.entries[planeOf(prep, Role::DiffuseIndirect)].level ==
          (spp <= kAutoCoarseSamples ? 1 : 0));
    // The pixel filter's weight at distance 1 is exp(-spp / (2 sigma^2)).
    const std::vector<F4> out = reference::pixelFilter(prep, p);
    const std::size_t c = planeOf(prep, Role::DiffuseColor), n = 24 * 12;
    const double e1 = std::exp(-spp / (2 * 0.36)), e2 = std::exp(-2.0 * spp / (2 * 0.36));
    INFO(spp << " samples per pixel");
    CHECK(out[c * n + 6 * 24 + 11].x == Approx(e1 / (1 + 4 * e1 + 4 * e2)).epsilon(1e-4));
  }
  // The stack's own count stands when the parameters give none.
  s.samples = 16;
  CHECK(detail::prepare(s, Params{}).samples == 16);
}

TEST_CASE(
    "The oriented estimate's direction lies across the light's stripes, also beside a "
    "geometric step, its weight 0 on flat light and where no surface was hit",
    "[reference][stages]") {
  const float angle = 0.3f;
  const StripeWall sw = stripeWall(96, 64, angle, 10.0f);
  const Params p;
  const detail::Prepared prep = detail::prepare(sw.stack, p);
  const std::vector<F4> o = detail::orientation(p, prep);
  REQUIRE(o.size() == std::size_t(96 * 64));
  int coherent = 0, inner = 0;
  for (int y = 16; y < 48; ++y)
    for (int x = 16; x < 80; ++x, ++inner) {
      const F4 v = o[std::size_t(y) * 96 + x];
      if (v.z < 0.9f) continue;
      ++coherent;
      // Unit length, and along (cos angle, sin angle) within 5 degrees (either sign).
      CHECK(v.x * v.x + v.y * v.y == Approx(1.0f).epsilon(1e-4));
      CHECK(std::fabs(v.x * std::cos(angle) + v.y * std::sin(angle)) > std::cos(0.0873f));
    }
  CHECK(coherent > inner * 9 / 10);
  // Flat light: no structure, no weight.
  const AovStack flatLight = lightStack(48, 32, flat, flat, flat, [](int, int) { return 2.0f; });
  const detail::Prepared pf = detail::prepare(flatLight, p);
  for (const F4& v : detail::orientation(p, pf)) CHECK(v.z == 0.0f);
  // A depth step at x = 48: its gradients are left out of the tensor, so within
  // kOrientEdge pixels of its two sides the direction is still the stripes' and the weight
  // stands (the filter's tests keep the sums to each side).
  const StripeWall stepped = stripeWall(96, 64, angle, 10.0f, 0.5f, 0.5f);
  detail::Prepared ps = detail::prepare(stepped.stack, p);
  const std::vector<F4> os = detail::orientation(p, ps);
  int near = 0, nearCoherent = 0;
  for (int y = 16; y < 48; ++y)
    for (int x = 47 - detail::kOrientEdge; x <= 48 + detail::kOrientEdge; ++x, ++near) {
      const F4 v = os[std::size_t(y) * 96 + x];
      if (v.z < 0.9f) continue;
      ++nearCoherent;
      CHECK(std::fabs(v.x * std::cos(angle) + v.y * std::sin(angle)) > std::cos(0.0873f));
    }
  CHECK(nearCoherent > near * 9 / 10);
  // A column of pixels without a hit (x = 20) gets no weight; its neighbours keep theirs.
  for (int y = 0; y < 64; ++y) ps.geo0[std::size_t(y) * 96 + 20].w = 0.0f;
  const std::vector<F4> oh = detail::orientation(p, ps);
  int beside = 0;
  for (int y = 16; y < 48; ++y) {
    CHECK(oh[std::size_t(y) * 96 + 20].z == 0.0f);
    beside += oh[std::size_t(y) * 96 + 19].z > 0.9f && oh[std::size_t(y) * 96 + 21].z > 0.9f;
  }
  CHECK(beside > 32 * 9 / 10);
  // Off (orientSigma 0): nothing to compute.
  Params off;
  off.orientSigma = 0.0f;
  CHECK(detail::orientation(off, prep).empty());
  CHECK(detail::orientPlane(off, prep) == -1);
}

TEST_CASE("The oriented estimate counts where the window's mean is off it by its noise",
          "[reference][stages]") {
  using reference::orientResult;
  const F4 b{1.0f, 1.0f, 1.0f, 0.0f}, none{};
  const F4 far{40.0f, 40.0f, 40.0f, 0.0f};  // sum of w (v - b): 40 samples at 2, weight 1
  float t = -1.0f;
  // The box's mean is 1; the oriented one 1 + 40/41, and its samples have no spread (only the
  // floor of 1e-2 of the mean in the error): far off, t is the host's weight.
  F4 m = orientResult(b, none, 41.0f, true, far, 40.0f, 40.0f, 80.0f, 160.0f, 0.7f, 16.0f, &t);
  CHECK(m.x == Approx(1.0 + 40.0 / 41.0));
  CHECK(t == Approx(0.7f));
  // A starved window, or an oriented weight below kOrientMinWeight: none.
  orientResult(b, none, 10.0f, true, far, 40.0f, 40.0f, 80.0f, 160.0f, 0.7f, 16.0f, &t);
  CHECK(t == 0.0f);
  const float below = detail::kOrientMinWeight - 1.0f, half = 1.5f * detail::kOrientMinWeight;
  orientResult(b, none, 41.0f, true, far, below, below, 2 * below, 4 * below, 0.7f, 16.0f, &t);
  CHECK(t == 0.0f);
  // Weight 1.5 kOrientMinWeight: half way up its ramp (kOrientMinWeight to twice that).
  orientResult(b, none, 41.0f, true, far, half, half, 2 * half, 4 * half, 0.7f, 16.0f, &t);
  CHECK(t == Approx(0.35f));
  // The same mean as the box's: nothing to gain.
  orientResult(b, none, 41.0f, true, none, 40.0f, 40.0f, 40.0f, 40.0f, 0.7f, 16.0f, &t);
  CHECK(t == 0.0f);
  // Samples of deviation 0.5 (mean 1, second moment 1.25) over 40: a standard error of
  // sqrt(0.25 / 40) plus the floor; an offset of (Z0 + Z1) / 2 of it is half way up.
  const double se = std::sqrt(0.25 / 40.0) + 1e-2 + 1e-6;
  const double off = 0.5 * (detail::kOrientZ0 + detail::kOrientZ1) * se;
  const float d = float(off * 41.0);
  m = orientResult(b, none, 41.0f, true, F4{d, d, d, 0.0f}, 40.0f, 40.0f, 40.0f, 50.0f, 0.7f, 16.0f,
                   &t);
  CHECK(m.y == Approx(1.0 + off));
  CHECK(t == Approx(0.35f).epsilon(1e-3));
}

TEST_CASE("At 1 spp the oriented estimate keeps the stripes of sun through blinds",
          "[reference][stages]") {
  const StripeWall sw = stripeWall(96, 64, 0.3f, 10.0f);
  Params off;
  off.orientSigma = 0.0f;
  auto error = [&](const Params& p, double* contrast) {
    const Result r = reference::denoise(sw.stack, p, nullptr);
    const std::vector<float>& d = r.components.at(Role::DiffuseLight).data;
    double e = 0, lit = 0, dark = 0;
    int nl = 0, nd = 0, n = 0;
    for (int y = 12; y < 52; ++y)
      for (int x = 12; x < 84; ++x) {
        const float v = d[3 * (std::size_t(y) * 96 + x)];
        const bool on = sw.lit(x, y);
        e += (v - (on ? 1.0 : 0.0)) * (v - (on ? 1.0 : 0.0)), ++n;
        (on ? lit : dark) += v, ++(on ? nl : nd);
      }
    *contrast = lit / nl - dark / nd;
    return std::sqrt(e / n);
  };
  double cOn = 0, cOff = 0;
  const double eOn = error(Params{}, &cOn), eOff = error(off, &cOff);
  INFO("RMS error " << eOn << " with the oriented estimate, " << eOff << " without; contrast "
                    << cOn << " against " << cOff << " (1 exact)");
  CHECK(eOn < 0.8 * eOff);
  CHECK(cOn > cOff + 0.1);
}

TEST_CASE(
    "From 16 spp the glossy light blends towards the coarse level where the clamp took most "
    "of it",
    "[reference][stages]") {
  // The input's glossy light is 2 (times the colour 0.5: 1) everywhere; the filter's output
  // is set by hand to `out`, the coarse level's red to 3 on the left half and 5 on the right.
  const AovStack s = glossyWall(16, [](int, int) { return 2.0f; });
  const Params P;
  REQUIRE(P.glossyShare == 0.5f);
  detail::Prepared prep = detail::prepare(s, P);
  const std::size_t c = planeOf(prep, Role::GlossyLight), k = planeOf(prep, Role::GlossyColor);
  CHECK(detail::glossyPlane(P, prep) == -1);  // no coarse level yet
  setCoarse(prep, 4, [](int cx, int) { return cx < 8 ? 3.0f : 5.0f; });
  REQUIRE(detail::glossyPlane(P, prep) == int(c));
  const std::vector<double> in = detail::glossyInput(P, prep);
  REQUIRE(in.size() == 8u * 6u);  // cells of 8 x 8
  const int W = prep.width, H = prep.height;
  const std::size_t n = std::size_t(W) * H;
  auto resultWith = [&](float out) {
    std::vector<F4> filt(prep.plan.entries.size() * n, F4{0.0f, 0.0f, 0.0f, 1.0f});
    for (std::size_t i = 0; i < n; ++i)
      filt[c * n + i] = F4{out, out, out, 1.0f}, filt[k * n + i] = F4{0.5f, 0.5f, 0.5f, 1.0f};
    const std::vector<F4> beauty(n, F4{0.5f * out, 0.5f * out, 0.5f * out, 1.0f}), resid(n, F4{});
    Result r;
    detail::fillResult(r, prep, filt, resid, beauty);
    return r;
  };
  // The clamp kept 0.4 of 2: a share of 0.8 in every cell (the fields are even, so both
  // Gaussians give it exactly), a weight of (0.8 - 0.5) / 0.4 = 0.75. Each pixel takes its own
  // half's coarse value, beside the edge too (x = 31 and 32 read a coarse pixel of each half,
  // and the geometric test keeps their own).
  {
    Result r = resultWith(0.4f);
    detail::restoreGlossy(r, prep, P, in);
    const auto& l = r.components.at(Role::GlossyLight).data;
    const auto& b = r.beauty.data;
    double worstL = 0, worstB = 0;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const std::size_t i = 3 * (std::size_t(y) * W + x);
        for (int ch = 0; ch < 3; ++ch) {  // setCoarse's values are red (x) alone
          const float up = ch > 0 ? 0.0f : x < W / 2 ? 3.0f : 5.0f;
          const float want = 0.4f + 0.75f * (up - 0.4f);
          worstL = std::max(worstL, double(std::fabs(l[i + ch] - want)));
          worstB = std::max(worstB, double(std::fabs(b[i + ch] - 0.5f * want)));
        }
      }
    INFO("largest error: light " << worstL << ", beauty " << worstB);
    CHECK(worstL <= 2e-5);
    CHECK(worstB <= 2e-5);
    CHECK(r.components.at(Role::GlossyColor).data ==
          resultWith(0.4f).components.at(Role::GlossyColor).data);
  }
  // A share of 0.5 (the output keeps 1 of 2) is the threshold: nothing changes, to the bit.
  {
    Result r = resultWith(1.0f);
    const Result before = resultWith(1.0f);
    detail::restoreGlossy(r, prep, P, in);
    CHECK(r.components.at(Role::GlossyLight).data == before.components.at(Role::GlossyLight).data);
    CHECK(r.beauty.data == before.beauty.data);
  }
  // Half the share or more past it (0.9 and above): the coarse value whole.
  {
    Result r = resultWith(0.2f);
    detail::restoreGlossy(r, prep, P, in);
    const auto& l = r.components.at(Role::GlossyLight).data;
    CHECK(l[0] == Approx(3.0f).epsilon(1e-6));
    CHECK(l[3 * (n - 1)] == Approx(5.0f).epsilon(1e-6));
  }
  // Off below 16 spp (at 8 the coarse level's blocks still hold fireflies), with a negative
  // share, without the clamp, in the geometry-only mode.
  for (int spp : {4, 8, 15}) {
    AovStack sn = s;
    sn.samples = spp;
    detail::Prepared pn = detail::prepare(sn, P);
    setCoarse(pn, 4, [](int, int) { return 1.0f; });
    CHECK(detail::glossyPlane(P, pn) == -1);
  }
  Params off = P;
  off.glossyShare = -1.0f;
  CHECK(detail::glossyPlane(off, prep) == -1);
  Params none = P;
  none.outliers = Outliers::None;
  CHECK(detail::glossyPlane(none, prep) == -1);
  Params geo = P;
  geo.similarity = Similarity::Geometry;
  CHECK(detail::glossyPlane(geo, prep) == -1);
}

TEST_CASE("At 16 spp a rough plate's rare highlight samples keep their energy", "[reference]") {
  // Every 41st pixel's glossy light at 40 on a plate lit 0.1 (80% of the light in 2.4% of the
  // pixels, as a small lamp's highlight on a rough plate at 16 spp): the clamp takes most of
  // it, and the coarse level's block means hold it.
  auto light = [](int x, int y) { return (x * 7 + y * 13) % 41 == 0 ? 40.0f : 0.1f; };
  const AovStack s = glossyWall(16, light);
  Params on;
  Params off = on;
  off.glossyShare = -1.0f;
  auto mean = [](const std::vector<float>& v) {
    double m = 0;
    for (std::size_t i = 0; i < v.size(); i += 3) m += v[i];
    return m / double(v.size() / 3);
  };
  const double in = mean(s.at(Role::GlossyLight).data);
  const double l0 = mean(referenceDenoise(s, off).components.at(Role::GlossyLight).data);
  const double l1 = mean(referenceDenoise(s, on).components.at(Role::GlossyLight).data);
  INFO("input " << in << ", clamped " << l0 << ", with the coarse level's " << l1);
  CHECK(l0 < 0.5 * in);
  CHECK(std::fabs(l1 - in) < 0.5 * std::fabs(l0 - in));
}
